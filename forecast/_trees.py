"""Fast prediction of a fitted HistGradientBoostingRegressor (see ``_tree_kernels``)."""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np

from . import _tree_kernels as kern

# packed node arrays per fitted regressor; weak keys: nothing is added to the estimator
# (its pickled or skops form is unchanged) and a refitted or dropped model is repacked
_PACKED: weakref.WeakKeyDictionary[Any, tuple[Any, Any]] = weakref.WeakKeyDictionary()


def pack_hgb(est: Any) -> tuple[Any, ...] | None:
    """The trees of a fitted single-output HistGradientBoostingRegressor as flat arrays.

    None when the model is not of that kind (categorical splits, several outputs, a loss
    whose link is not the identity): the caller falls back to ``est.predict``.
    """
    predictors = getattr(est, "_predictors", None)
    loss = getattr(est, "loss", None)
    if predictors is None or loss not in ("squared_error", "absolute_error", "quantile"):
        return None
    if getattr(est, "n_trees_per_iteration_", 1) != 1 or getattr(est, "is_categorical_", None) \
            is not None:
        return None
    nodes = [p[0].nodes for p in predictors]
    if any(n["is_categorical"].any() for n in nodes):
        return None
    sizes = np.array([len(n) for n in nodes], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    allnodes = np.concatenate(nodes)
    shift = np.repeat(offsets, sizes)
    leaf = allnodes["is_leaf"].astype(np.bool_)
    left = np.where(leaf, 0, allnodes["left"].astype(np.int64) + shift)
    right = np.where(leaf, 0, allnodes["right"].astype(np.int64) + shift)
    return (np.ascontiguousarray(allnodes["feature_idx"], dtype=np.int64),
            np.ascontiguousarray(allnodes["num_threshold"], dtype=np.float64),
            np.ascontiguousarray(left), np.ascontiguousarray(right), np.ascontiguousarray(leaf),
            np.ascontiguousarray(allnodes["missing_go_to_left"].astype(np.bool_)),
            np.ascontiguousarray(allnodes["value"], dtype=np.float64), offsets,
            float(np.ravel(est._baseline_prediction)[0]))


def hgb_predict(est: Any, X: np.ndarray) -> np.ndarray:
    """``est.predict(X)`` for a fitted HistGradientBoostingRegressor, in one compiled loop.

    Identical to scikit-learn's result (same nodes, same order of the sums); models the
    kernel does not cover are passed to ``est.predict``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.ensemble import HistGradientBoostingRegressor
    >>> from forecast._trees import hgb_predict
    >>> rng = np.random.default_rng(0)
    >>> X, y = rng.random((200, 3)), rng.random(200)
    >>> est = HistGradientBoostingRegressor(max_iter=20).fit(X, y)
    >>> bool((hgb_predict(est, X) == est.predict(X)).all())
    True
    """
    cached = _PACKED.get(est)
    trees = getattr(est, "_predictors", None)
    if cached is None or cached[0] is not trees:      # first use, or refitted since
        cached = _PACKED[est] = (trees, pack_hgb(est))
    packed = cached[1]
    if packed is None:
        return np.asarray(est.predict(X), dtype=float)
    Xc = np.ascontiguousarray(X, dtype=np.float64)
    out = np.empty(len(Xc))
    kern.predict_trees(Xc, *packed, out)
    return out
