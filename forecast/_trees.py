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
    """The trees of a fitted single-output HistGradientBoostingRegressor, binned and packed.

    Returns ``(thresholds, n_thresholds, nodes, values, roots, baseline)`` in the layout of
    :mod:`forecast._tree_kernels`: ``thresholds[k, :n_thresholds[k]]`` the sorted distinct
    split thresholds of feature ``k``; one ``uint32`` word per node (each tree renumbered
    breadth first, so that a right child follows its left sibling); the leaves' values at
    their nodes' positions; each tree's first node; the baseline.

    None when the kernels cannot serve the model (categorical splits, several outputs, a
    loss whose link is not the identity, more than 255 features or 254 thresholds of one
    feature, a tree of more than 32,767 nodes or one whose nodes are shared): the caller
    falls back to ``est.predict``.
    """
    predictors = getattr(est, "_predictors", None)
    loss = getattr(est, "loss", None)
    if predictors is None or loss not in ("squared_error", "absolute_error", "quantile"):
        return None
    if getattr(est, "n_trees_per_iteration_", 1) != 1 or getattr(est, "is_categorical_", None) \
            is not None:
        return None
    trees = [p[0].nodes for p in predictors]
    n_features = int(getattr(est, "n_features_in_", 0))
    if any(t["is_categorical"].any() for t in trees) or not 0 < n_features <= kern.LEAF \
            or any(len(t) > 0x7FFF for t in trees):
        return None
    inner = [t[t["is_leaf"] == 0] for t in trees]
    feats = np.concatenate([t["feature_idx"] for t in inner]).astype(np.int64)
    thr = np.concatenate([t["num_threshold"] for t in inner]).astype(np.float64)
    per = [np.unique(thr[feats == k]) for k in range(n_features)]
    if max(len(p) for p in per) >= kern.NAN_BIN:
        return None
    thresholds = np.full((n_features, max(1, max(len(p) for p in per))), np.inf)
    for k, p in enumerate(per):
        thresholds[k, :len(p)] = p
    n_thresholds = np.array([len(p) for p in per], dtype=np.int64)
    words, values, roots = [], [], []
    start = 0
    for t in trees:
        order = _breadth_first(t)
        if order is None:
            return None
        new = np.empty(len(t), dtype=np.int64)
        new[order] = np.arange(len(order))
        nodes = t[order]
        leaf = nodes["is_leaf"] != 0
        f = nodes["feature_idx"].astype(np.int64)
        b = np.zeros(len(nodes), dtype=np.int64)
        for k in np.unique(f[~leaf]):
            sel = ~leaf & (f == k)
            b[sel] = np.searchsorted(per[k], nodes["num_threshold"][sel])
        left = np.where(leaf, 0, new[np.where(leaf, 0, nodes["left"])])
        word = np.where(leaf, kern.LEAF << 24,
                        (f << 24) | (b << 16) | (nodes["missing_go_to_left"].astype(np.int64)
                                                 << 15) | left)
        words.append(word.astype(np.uint32))
        values.append(np.where(leaf, nodes["value"], 0.0).astype(np.float64))
        roots.append(start)
        start += len(nodes)
    return (thresholds, n_thresholds, np.concatenate(words), np.concatenate(values),
            np.array(roots, dtype=np.int64), float(np.ravel(est._baseline_prediction)[0]))


def _breadth_first(nodes: np.ndarray) -> np.ndarray | None:
    """A tree's node positions in breadth-first order, each right child after its left
    sibling; None if a node is reached twice (not a tree) or a child lies outside."""
    order, seen = [0], np.zeros(len(nodes), dtype=bool)
    seen[0] = True
    i = 0
    while i < len(order):
        node = nodes[order[i]]
        i += 1
        if node["is_leaf"]:
            continue
        for child in (int(node["left"]), int(node["right"])):
            if not 0 <= child < len(nodes) or seen[child]:
                return None
            seen[child] = True
            order.append(child)
    return np.array(order, dtype=np.int64)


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
    packed = packed_trees(est)
    Xc = np.ascontiguousarray(X, dtype=np.float64)
    if packed is None or Xc.ndim != 2 or Xc.shape[1] != packed[0].shape[0]:
        return np.asarray(est.predict(X), dtype=float)
    out = np.empty(len(Xc))
    kern.predict_trees(Xc, *packed, out)
    return out


def packed_trees(est: Any) -> tuple[Any, ...] | None:
    """:func:`pack_hgb` of ``est``, packed once per fitted model (repacked after a refit)."""
    cached = _PACKED.get(est)
    trees = getattr(est, "_predictors", None)
    if cached is None or cached[0] is not trees:      # first use, or refitted since
        cached = _PACKED[est] = (trees, pack_hgb(est))
    return cached[1]
