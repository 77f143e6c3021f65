"""The nearest-neighbour forecaster: its class, its compiled rollout and the checks of its
model files."""

from __future__ import annotations

import math
from functools import partial
from typing import Any

import numpy as np
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler

from markovtest.threads import in_parts

from ._rollout_kernels import MAX_TERMS, rollout_knn
from .checks import expect, fitted_array, short
from .forecasters import ForecasterKind, NextStateForecaster, Target
from .regressors import PARALLEL_MIN_WORK, KNNRegressor, _group_separation
from .windows import WindowLayout

__all__ = ["KNNForecaster"]


class KNNForecaster(NextStateForecaster):
    """k nearest neighbours on standardised windows (scaler + exact k-d tree search).

    The regressor is ``make_pipeline(StandardScaler(), KNNRegressor(...))``: the same
    neighbours and predictions as scikit-learn's ``KNeighborsRegressor`` on the scaled
    windows, found by numba k-d trees (see :class:`~forecast.KNNRegressor`, which also
    says how equally distant windows are chosen): one tree per pattern of the window's
    actions (``grouped_columns``), in coordinates that fold the state lags, which move
    together, into their level and the length of the rest (``correlated_columns``).

    Parameters
    ----------
    history : int, default=7
    action_history : bool, default=True
    features : tuple of str, default=()
    step_index : bool, default=False
    target : {"level", "change"}, default="change"
    n_neighbors : int, default=10
    weights : {"uniform", "distance"}, default="distance"
    clip : bool, default=True

    Examples
    --------
    >>> from forecast import KNNForecaster
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> panel = simulate_agents(make_agents(30, random_state=0), random_state=0)
    >>> KNNForecaster(history=3).fit(panel).predict_next([[0.5, 0.52, 0.54, 0, 0, 0]]).round(2)
    array([0.48])
    """

    def __init__(self, history: int = 7, action_history: bool = True,
                 features: tuple[str, ...] = (), step_index: bool = False,
                 target: Target = "change", n_neighbors: int = 10, weights: str = "distance",
                 clip: bool = True) -> None:
        self._set_window(history, action_history, features, step_index, target, clip)
        self.n_neighbors = n_neighbors
        self.weights = weights

    def _make_regressor(self, layout: WindowLayout) -> Any:
        # speed only, never the result: the rows are grouped by their 0/1 actions (past and
        # candidate), and the state lags, which move together, are indexed by their level
        # and the length of the rest
        return make_pipeline(StandardScaler(), KNNRegressor(
            n_neighbors=self.n_neighbors, weights=self.weights, leaf_size=192,
            correlated_columns=tuple(range(layout.history)) if layout.history > 1 else (),
            grouped_columns=tuple(range(layout.history, layout.action_column + 1))))


def _check_scaler(scaler: StandardScaler, n: int) -> None:
    for attr in ("mean_", "var_", "scale_"):
        fitted_array(scaler, attr, (n,))
    expect((scaler.scale_ > 0).all(), "its StandardScaler.scale_ is not positive")


def _check_knn(knn: KNNRegressor, n: int) -> None:
    held = knn.__dict__.get("n_samples_fit_")
    expect(isinstance(held, int) and held >= knn.n_neighbors, "its KNNRegressor has "
            f"{short(held)} samples for {knn.n_neighbors} neighbours")
    m = int(knn.n_samples_fit_)
    fitted_array(knn, "y_", (m,))
    fitted_array(knn, "tree_X_", (m, n))
    # the search reads a query's grouped columns and other columns, folds coords_columns_
    # of the latter and keeps as many tree coordinates as tree_lo_ has, without bounds
    # checks: the columns must partition the window's as the parameters say
    gcols = fitted_array(knn, "group_columns_", (None,), np.int64)
    other = fitted_array(knn, "other_columns_", (None,), np.int64)
    cols = fitted_array(knn, "coords_columns_", (None,), np.int64)
    rest = fitted_array(knn, "coords_rest_", (None,), np.int64)
    c, g, o = len(cols), len(gcols), len(other)
    width = 2 + len(rest) if c else o
    grouped = np.asarray(knn.grouped_columns, dtype=np.int64).reshape(-1)
    expect(np.array_equal(np.sort(np.concatenate([gcols, other])), np.arange(n))
            and (g == 0 or np.array_equal(gcols, np.unique(grouped)))
            and c != 1 and np.array_equal(np.sort(np.concatenate([cols, rest])), np.arange(o))
            and (c == 0 or np.array_equal(other[cols], np.asarray(
                knn.correlated_columns, dtype=np.int64).reshape(-1))),
            "its KNNRegressor's columns do not partition the window's as its grouped_columns "
            "and correlated_columns say")
    fitted_array(knn, "coords_mean_", (c,))
    fitted_array(knn, "coords_axes_", (c, c))
    scale = knn.__dict__.get("coords_scale_")
    expect(isinstance(scale, float) and math.isfinite(scale) and scale >= 0,
            f"its KNNRegressor.coords_scale_ is {short(scale)}")
    fitted_array(knn, "tree_other_", (m, o))
    rows = knn.__dict__.get("tree_rows_")
    expect(isinstance(rows, np.ndarray) and rows.dtype in (np.float32, np.float64)
            and rows.shape == (o, m) and rows.flags.c_contiguous
            and bool(np.isfinite(rows).all()),
            "its KNNRegressor.tree_rows_ is not a finite float32 or float64 array of shape "
            f"{(o, m)}")
    idx = fitted_array(knn, "tree_index_", (m,), np.int64)
    nodes = fitted_array(knn, "tree_nodes_", (None, 4), np.int64)
    k = len(nodes)
    fitted_array(knn, "tree_lo_", (k, width), finite=False)
    fitted_array(knn, "tree_hi_", (k, width), finite=False)
    n_groups = knn.__dict__.get("n_groups_")
    expect(type(n_groups) is int and n_groups >= 1 and (g == 0) == (n_groups == 1),
            f"its KNNRegressor.n_groups_ is {short(n_groups)}")
    values = fitted_array(knn, "group_values_", (n_groups, g))
    sep = fitted_array(knn, "group_separation_", (n_groups,), finite=False)
    # the search skips the other groups when the nearest is farther than this
    expect(np.array_equal(sep, _group_separation(values)),
            "its KNNRegressor.group_separation_ is not its groups' separation")
    roots = fitted_array(knn, "group_roots_", (n_groups,), np.int64)
    start, end, left, right = nodes.T
    inner = np.flatnonzero(left >= 0)
    children = np.concatenate([left[inner], right[inner]])
    # the numba search reads tree_rows_[:, start:end] and those rows of tree_X_ and
    # tree_other_ at a leaf, visits left and right of an inner node from each group's root
    # and keeps a stack of tree_depth_ + 2 nodes, all without bounds checks: children come
    # after their parent (every path ends), each node but the roots has one parent, leaves
    # stay inside the data, and the depth is the deepest tree's
    expect(k >= 1 and np.array_equal(np.sort(idx), np.arange(m))
            and ((left >= 0) == (right >= 0)).all()
            and (left[inner] > inner).all() and (right[inner] > inner).all()
            and (left[inner] < k).all() and (right[inner] < k).all()
            and np.array_equal(np.sort(np.concatenate([children, roots])), np.arange(k))
            and (start >= 0).all() and (start <= end).all() and (end <= m).all(),
            "its KNNRegressor's k-d trees point outside themselves or their data")
    depth = np.zeros(k, dtype=np.int64)
    for i in inner:  # parents before children
        depth[left[i]] = depth[right[i]] = depth[i] + 1
    expect(type(knn.__dict__.get("tree_depth_")) is int
            and knn.__dict__.get("tree_depth_") == int(depth.max()),
            f"its KNNRegressor's tree_depth_ is {short(knn.__dict__.get('tree_depth_'))}, "
            f"but its deepest tree is {int(depth.max())} deep")


def _compile_rollout(forecaster: NextStateForecaster, reg: Any,
                    width: int) -> tuple[Any, ...] | None:
    """The kNN rollout kernel and the arrays of a fitted ``StandardScaler`` then
    :class:`KNNRegressor` pipeline (at most ``MAX_TERMS`` neighbours), or None."""
    if not isinstance(reg, Pipeline) or \
            type(forecaster)._regress is not NextStateForecaster._regress or len(reg.steps) != 2:
        return None
    scaler, knn = reg.steps[0][1], reg.steps[1][1]
    if (type(scaler) is not StandardScaler or type(knn) is not KNNRegressor
            or not (scaler.with_mean and scaler.with_std) or knn.n_neighbors > MAX_TERMS
            or knn.n_neighbors > knn.n_samples_fit_          # the loop says why not
            or getattr(knn, "n_features_in_", None) != width):
        return None
    position = np.empty(knn.n_samples_fit_, dtype=np.int64)
    position[knn.tree_index_] = np.arange(knn.n_samples_fit_)
    return (partial(_knn_kernel, n_train=int(knn.n_samples_fit_)),
            np.ascontiguousarray(scaler.mean_, dtype=float),
            np.ascontiguousarray(scaler.scale_, dtype=float), knn._model(), knn.y_,
            int(knn.n_neighbors), knn.weights == "distance", position)


#: Arms the kNN rollout kernel takes in one call: each round of its loop moves every
#: slot's window, which is faster while the slots stay in the processor's cache (20,000
#: rollouts on one thread took 7.5 s in one call, 4.8 s in parts of 128; 800 took 0.33 s
#: and 0.29 s: benchmarks/bench_tari.py's setting).
KNN_PART_ROWS = 128


def _knn_kernel(states: np.ndarray, actions: np.ndarray, plan: np.ndarray,
                features: np.ndarray, step: np.ndarray, action_history: bool, step_index: bool,
                change: bool, clip: bool, stop_below: float, paths: np.ndarray,
                stopped: np.ndarray, *model: Any, n_train: int) -> None:
    """rollout_knn on parts of at most ``KNN_PART_ROWS`` arms, on several threads for a
    large batch (queries x ``n_train`` training rows, :func:`markovtest.threads.in_parts`),
    on one for a small one; each arm's path is the same either way."""
    def run(lo: int, hi: int) -> None:
        rollout_knn(states[lo:hi], actions[lo:hi], plan[lo:hi], features[lo:hi], step[lo:hi],
                    action_history, step_index, change, clip, stop_below, paths[lo:hi],
                    stopped[lo:hi], *model)

    n = states.shape[0]
    in_parts(n, run, threads=None if n * n_train >= PARALLEL_MIN_WORK else 1,
             max_rows=KNN_PART_ROWS)


#: The nearest-neighbour kind (:data:`forecast.FORECASTERS`).
KIND = ForecasterKind(KNNForecaster, _compile_rollout,
                      {StandardScaler: _check_scaler, KNNRegressor: _check_knn})
