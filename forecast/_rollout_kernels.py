"""Numba kernels for the batched rollout of a linear (ARX), gradient-boosted or kNN forecaster.

Kernels take contiguous arrays and scalars and do no validation. Each arm's path is computed
on its own (arms never interact) with the arithmetic of the regressor's own ``predict`` to
the last bit: the design row in :class:`forecast.WindowLayout`'s column order; for
:class:`forecast.ARXRegressor` the interactions appended and the products summed in numpy's
pairwise order (``numpy.add.reduce`` over a row of at most 128 terms: eight accumulators,
then a tree) plus the intercept; for scikit-learn's ``HistGradientBoostingRegressor``
(squared error, numeric features) the baseline plus each tree's leaf in tree order, as its
predictors add them; for :class:`forecast.KNNRegressor` behind a ``StandardScaler`` the
scaled row ``(x - mean) / scale``, the same neighbours (``forecast._knn_kernels``) and the
mean or inverse-distance weighted mean of their targets in numpy's pairwise order; then the
change target and the clip.

The arms go through a block of ``BLOCK`` slots that advance together, one step per round:
the linear model computes all slots' sums at once across SIMD lanes, the trees are walked
tree by tree over the block (``forecast._tree_kernels``); a slot whose arm stops takes the
next arm, so the block stays full. The plain-numpy twin is :func:`forecast.rollout`'s loop
on the regressor's ``predict`` (``tests/forecast/test_rollout_kernels.py``, which also
compares the trees with scikit-learn's own ``predict``).
"""

from __future__ import annotations

import numpy as np

from markovtest.jit import inner, njit

from ._knn_kernels import query_one, scratch
from ._tree_kernels import BLOCK, bin_row, walk_trees

# the one place that sets the kernels' options (no fastmath: the sums must be numpy's)
jit = njit(cache=True, nogil=True)

#: Longest row the pairwise sum reproduces (numpy's unrolled block, PW_BLOCKSIZE).
MAX_TERMS = 128


@inner(refcounts=False)
def _finish(raw, s0, change, clip):  # pragma: no cover - jitted
    """The forecast from the regressor's output: the change target, then the clip."""
    pred = raw + s0 if change else raw
    if clip:
        pred = min(max(pred, 0.0), 1.0)
    return pred


@inner(refcounts=False)
def _shape(states, actions, features, action_history, step_index):  # pragma: no cover
    """State lags, action lags, features, width of the design row, its columns of the current
    action and of the step index, and the number of slots."""
    h = states.shape[1]
    ha = actions.shape[1] if action_history else 0
    nf = features.shape[1]
    col_now = h + ha
    col_t = col_now + 1 + nf
    width = col_t + (1 if step_index else 0)
    return h, ha, nf, width, col_now, col_t, min(BLOCK, states.shape[0])


@inner(refcounts=False)
def _pairwise_columns(X, coef, n, nb, acc, out):  # pragma: no cover - jitted
    """numpy's pairwise sum of ``X[:n, b] * coef[:n]`` for every column ``b < nb`` at once
    (the same operations in the same order for each column; the loops over the columns
    are the inner ones, so they run in SIMD lanes)."""
    if n < 8:
        for b in range(nb):
            out[b] = 0.0
        for i in range(n):
            c = coef[i]
            for b in range(nb):
                out[b] += X[i, b] * c
        return
    for j in range(8):
        c = coef[j]
        for b in range(nb):
            acc[j, b] = X[j, b] * c
    i = 8
    stop = n - n % 8
    while i < stop:
        for j in range(8):
            c = coef[i + j]
            for b in range(nb):
                acc[j, b] += X[i + j, b] * c
        i += 8
    for b in range(nb):
        out[b] = ((acc[0, b] + acc[1, b]) + (acc[2, b] + acc[3, b])) \
            + ((acc[4, b] + acc[5, b]) + (acc[6, b] + acc[7, b]))
    while i < n:
        c = coef[i]
        for b in range(nb):
            out[b] += X[i, b] * c
        i += 1


@inner
def _start(states, actions, features, step, rows, nb, h, ha, nf, col_now, col_t,
           step_index):  # pragma: no cover - jitted
    """The slots: the design matrix (``rows`` terms by ``nb`` slots) holding the first
    ``nb`` arms, the regressor's outputs, each slot's step and arm."""
    X = np.empty((rows, nb))
    out = np.empty(nb)
    J = np.zeros(nb, dtype=np.int64)
    R = np.zeros(nb, dtype=np.int64)
    for b in range(nb):
        _load_column(states, actions, features, step, b, X, J, R, b, h, ha, nf, col_now,
                     col_t, step_index)
    return X, out, J, R


@inner(refcounts=False)
def _load_column(states, actions, features, step, i, X, J, R, b, h, ha, nf, col_now, col_t,
                 step_index):  # pragma: no cover - jitted
    """Arm ``i``'s window into column ``b`` of the design matrix ``X``."""
    for k in range(h):
        X[k, b] = states[i, k]
    for k in range(ha):
        X[h + k, b] = actions[i, k]
    for k in range(nf):
        X[col_now + 1 + k, b] = features[i, k]
    if step_index:
        X[col_t, b] = step[i]
    J[b] = 0
    R[b] = i


@inner(refcounts=False)
def _step_columns(X, out, active, h, ha, col_now, col_t, step_index, change,
                  clip):  # pragma: no cover - jitted
    """Every slot's forecast from the regressor's output ``out`` (in place), and its window
    one step on: the forecast the newest state, the current action the newest action."""
    for b in range(active):
        out[b] = _finish(out[b], X[0, b], change, clip)
    for k in range(h - 1, 0, -1):
        for b in range(active):
            X[k, b] = X[k - 1, b]
    for b in range(active):
        X[0, b] = out[b]
    for k in range(ha - 1, 0, -1):
        for b in range(active):
            X[h + k, b] = X[h + k - 1, b]
    if ha > 0:
        for b in range(active):
            X[h, b] = X[col_now, b]
    if step_index:
        for b in range(active):
            X[col_t, b] += 1.0


@inner(refcounts=False)
def _settle(states, actions, features, step, X, out, J, R, active, nxt, horizon, stop_below,
            paths, stopped, h, ha, nf, col_now, col_t, step_index):  # pragma: no cover
    """Record each slot's forecast; a slot whose arm stopped or reached the horizon takes the
    next arm, or the last occupied slot if none is left. Returns (active, next arm).

    A forecast that is not a number ends its arm with ``stopped`` at minus its step (the
    caller raises; kernels run on several threads must not raise)."""
    n = states.shape[0]
    early = not np.isnan(stop_below)
    keep = paths.shape[1] > 0
    b = 0
    while b < active:
        i, j = R[b], J[b]
        pred = out[b]
        if keep:
            paths[i, j] = pred
        J[b] = j + 1
        done = j + 1 == horizon
        if early and pred < stop_below:
            stopped[i] = j + 1
            done = True
        if np.isnan(pred):
            stopped[i] = -(j + 1)
            done = True
        if not done:
            b += 1
        elif nxt < n:                   # the next arm takes the slot
            _load_column(states, actions, features, step, nxt, X, J, R, b, h, ha, nf,
                         col_now, col_t, step_index)
            nxt += 1
            b += 1
        else:                           # the last occupied slot moves here, still to record
            active -= 1
            if b < active:
                for r in range(X.shape[0]):    # (a loop: a slice copy compiles numba's
                    X[r, b] = X[r, active]      # shape-mismatch error path, ~1.7 s)
                J[b], R[b], out[b] = J[active], R[active], out[active]
    return active, nxt


@jit
def rollout_linear(states, actions, plan, features, step, action_history, step_index, change,
                   clip, stop_below, paths, stopped, coef, intercept, inter_cols,
                   action_col):  # pragma: no cover - jitted
    """Forecast every arm's path under its plan with the linear model; fill ``paths`` and
    ``stopped`` in place.

    ``states`` (n, h) and ``actions`` (n, h - 1) most recent first; ``plan`` (n, H);
    ``features`` (n, f); ``step`` (n,); ``stop_below`` NaN for no early stop. ``paths``
    (n, H) must be NaN-filled, or (n, 0) to keep none, and ``stopped`` set to ``H + 1``
    by the caller. Each slot is a column of the design matrix ``X`` (terms by slots); a
    round computes every occupied slot's sum at once (:func:`_pairwise_columns`).
    """
    h, ha, nf, width, col_now, col_t, nb = _shape(states, actions, features, action_history,
                                                  step_index)
    ni = inter_cols.shape[0]
    X, out, J, R = _start(states, actions, features, step, width + ni, nb, h, ha, nf, col_now,
                          col_t, step_index)
    acc = np.empty((8, nb))
    active = nxt = nb
    while active > 0:
        for b in range(active):
            X[col_now, b] = plan[R[b], J[b]]
        for k in range(ni):
            src = inter_cols[k]
            for b in range(active):
                X[width + k, b] = X[src, b] * X[action_col, b]
        _pairwise_columns(X, coef, width + ni, active, acc, out)
        for b in range(active):
            out[b] += intercept
        _step_columns(X, out, active, h, ha, col_now, col_t, step_index, change, clip)
        active, nxt = _settle(states, actions, features, step, X, out, J, R, active, nxt,
                              plan.shape[1], stop_below, paths, stopped, h, ha, nf, col_now,
                              col_t, step_index)


@jit
def rollout_trees(states, actions, plan, features, step, action_history, step_index, change,
                  clip, stop_below, paths, stopped, thresholds, n_thresholds, nodes, values,
                  roots, baseline):  # pragma: no cover - jitted
    """:func:`rollout_linear` with the trees of :func:`forecast._trees.pack_hgb`: a round
    bins every occupied slot's design row and walks the block through the trees together
    (:func:`forecast._tree_kernels.walk_trees`)."""
    h, ha, nf, width, col_now, col_t, nb = _shape(states, actions, features, action_history,
                                                  step_index)
    X, out, J, R = _start(states, actions, features, step, width, nb, h, ha, nf, col_now,
                          col_t, step_index)
    xb = np.empty((nb, width), dtype=np.uint8)
    active = nxt = nb
    while active > 0:
        for b in range(active):
            X[col_now, b] = plan[R[b], J[b]]
            bin_row(X[:, b], thresholds, n_thresholds, xb[b])
            out[b] = 0.0 + baseline
        walk_trees(xb, active, nodes, values, roots, out)
        _step_columns(X, out, active, h, ha, col_now, col_t, step_index, change, clip)
        active, nxt = _settle(states, actions, features, step, X, out, J, R, active, nxt,
                              plan.shape[1], stop_below, paths, stopped, h, ha, nf, col_now,
                              col_t, step_index)


@inner(refcounts=False)
def _knn_output(hd, hi_, y, k, distance, yk, w, acc, out):  # pragma: no cover - jitted
    """:meth:`forecast.KNNRegressor.predict` of one query from its k sorted pairs.

    ``uniform``: ``mean(y[ind])``; ``distance``: ``sum(y[ind] * w) / sum(w)`` with ``w =
    1 / dist``, or where a weight is infinite (the query on a training row) 1 there and 0
    elsewhere; each sum numpy's pairwise one over the k terms. Both sums come from one
    pass: column 0 of ``yk`` holds the targets and column 1 ones, so that ``yk[:, b] * w``
    is ``y * w`` and ``w`` (and with unit weights the targets alone).
    """
    coincident = False
    for m in range(k):
        yk[m, 0] = y[hi_[m]]
        yk[m, 1] = 1.0
        if distance:
            d = np.sqrt(hd[m])
            w[m] = np.inf if d == 0.0 else 1.0 / d     # numpy's 1 / 0 (numba would raise)
            if np.isinf(w[m]):
                coincident = True
        else:
            w[m] = 1.0
    if coincident:
        for m in range(k):
            w[m] = 1.0 if np.isinf(w[m]) else 0.0
    _pairwise_columns(yk, w, k, 2, acc, out)
    if not distance:
        return out[0] / k
    if out[1] == 0.0:       # every neighbour infinitely far: numpy's 0 / 0, without raising
        return np.nan
    return out[0] / out[1]


@inner
def _rollout_knn_arms(states, actions, plan, features, step, action_history, step_index, change,
                      clip, stop_below, paths, stopped, smean, sscale, model, y, k, distance,
                      position, seeds):  # pragma: no cover - jitted
    """:func:`rollout_linear` with the kNN regressor; ``seeds`` (n, k) the tree positions of
    each arm's neighbours at its last step (-1: none)."""
    h, ha, nf, width, col_now, col_t, nb = _shape(states, actions, features, action_history,
                                                  step_index)
    X, out, J, R = _start(states, actions, features, step, width, nb, h, ha, nf, col_now,
                          col_t, step_index)
    dims = (h, ha, nf, width, col_now, col_t, nb)
    bufs = (scratch(model), np.empty(width), np.empty(k), np.empty(k, dtype=np.int64),
            np.empty((k, 2)), np.empty(k), np.empty((8, 2)), np.empty(2))
    _knn_rounds(states, actions, plan, features, step, step_index, change, clip, stop_below,
                paths, stopped, smean, sscale, model, y, k, distance, position, seeds, dims,
                (X, out, J, R), bufs)


@inner(refcounts=False)
def _knn_rounds(states, actions, plan, features, step, step_index, change, clip, stop_below,
                paths, stopped, smean, sscale, model, y, k, distance, position, seeds, dims,
                slots, bufs):  # pragma: no cover - jitted
    """The loop of :func:`_rollout_knn_arms` over its slots' steps, on the arrays it made
    (``dims`` from ``_shape``, ``slots`` from ``_start``, ``bufs`` the query's work arrays):
    apart from it, so that the loop counts no references."""
    h, ha, nf, width, col_now, col_t, nb = dims
    X, out, J, R = slots
    work, q, hd, hi_, yk, w, acc, res = bufs
    active = nxt = nb
    while active > 0:
        for b in range(active):
            X[col_now, b] = plan[R[b], J[b]]
            for j in range(width):
                q[j] = (X[j, b] - smean[j]) / sscale[j]
            arm = R[b]
            query_one(q, model, k, seeds[arm], work, hd, hi_)
            for m in range(k):      # next step's seeds: these neighbours
                seeds[arm, m] = position[hi_[m]]
            out[b] = _knn_output(hd, hi_, y, k, distance, yk, w, acc, res)
        _step_columns(X, out, active, h, ha, col_now, col_t, step_index, change, clip)
        active, nxt = _settle(states, actions, features, step, X, out, J, R, active, nxt,
                              plan.shape[1], stop_below, paths, stopped, h, ha, nf, col_now,
                              col_t, step_index)


@jit
def rollout_knn(states, actions, plan, features, step, action_history, step_index, change, clip,
                stop_below, paths, stopped, smean, sscale, model, y, k, distance,
                position):  # pragma: no cover - jitted
    """Forecast every arm's path with the kNN regressor (see :func:`rollout_linear`), one
    arm after the other (``forecast.knn`` runs parts of a large batch on several threads).

    ``smean``, ``sscale``: the scaler's ``mean_`` and ``scale_``; ``model``: the
    regressor's search structure (``forecast._knn_kernels.query_serial``); ``y`` its
    targets; ``distance``: inverse-distance weights; ``position``: the tree position of
    each training row. Each query starts from the arm's neighbours at its last step
    (``seeds``), which never changes an answer, only the search's length (on
    ``benchmarks/bench_tari.py``'s 400 arms they save a tenth of its time; seeding also the
    training rows after those neighbours was 3 % slower).
    """
    seeds = np.full((states.shape[0], k), -1, dtype=np.int64)
    _rollout_knn_arms(states, actions, plan, features, step, action_history, step_index, change,
                      clip, stop_below, paths, stopped, smean, sscale, model, y, k, distance,
                      position, seeds)
