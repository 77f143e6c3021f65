"""Numba kernels for the batched rollout of a linear (ARX) or gradient-boosted forecaster.

Kernels take contiguous arrays and scalars and do no validation. Each arm's path is computed
on its own (arms never interact), row by row through all steps, with the arithmetic of the
regressor's own ``predict`` to the last bit: the design row in
:class:`forecast.WindowLayout`'s column order; for :class:`forecast.ARXRegressor` the
interactions appended and the products summed in numpy's pairwise order
(``numpy.add.reduce`` over a row of at most 128 terms) plus the intercept; for
scikit-learn's ``HistGradientBoostingRegressor`` (squared error, numeric features) the
baseline plus each tree's leaf in tree order, as its predictors add them; then the change
target and the clip. The plain-numpy twin is :func:`forecast.rollout`'s loop on the
regressor's ``predict`` (``tests/forecast/test_rollout_kernels.py``).
"""

from __future__ import annotations

import numpy as np

from markovtest._numba import njit

from ._tree_kernels import tree_row

# the one place that sets the kernels' options (no fastmath: the sums must be numpy's)
jit = njit(cache=True, nogil=True)

#: Longest row the pairwise sum below reproduces (numpy's unrolled block, PW_BLOCKSIZE).
MAX_TERMS = 128


@jit
def pairwise_sum(a, n):  # pragma: no cover - jitted
    """numpy's pairwise sum of ``a[:n]`` for ``n <= 128``: eight accumulators, then a tree."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[0], a[1], a[2], a[3]
    r4, r5, r6, r7 = a[4], a[5], a[6], a[7]
    i = 8
    stop = n - n % 8
    while i < stop:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i]
        i += 1
    return res


@jit
def _linear_row(x, width, coef, intercept, inter_cols, action_col, prod):  # pragma: no cover
    """ARXRegressor.predict of one design row (interactions appended to ``x`` in place)."""
    ni = inter_cols.shape[0]
    for k in range(ni):
        x[width + k] = x[inter_cols[k]] * x[action_col]
    for k in range(width + ni):
        prod[k] = x[k] * coef[k]
    return pairwise_sum(prod, width + ni) + intercept


@jit
def rollout_rows(states, actions, plan, features, step, action_history, step_index, change,
                 clip, stop_below, paths, stopped, kind, coef, intercept, inter_cols,
                 action_col, roots, feature, threshold, left, right, leaf, value,
                 missing_left):  # pragma: no cover - jitted
    """Forecast every arm's path under its plan; fill ``paths`` and ``stopped`` in place.

    ``states`` (n, h) and ``actions`` (n, h - 1) most recent first; ``plan`` (n, H);
    ``features`` (n, f); ``step`` (n,); ``stop_below`` NaN for no early stop. ``paths``
    (n, H) must be NaN-filled, or (n, 0) to keep none, and ``stopped`` set to ``H + 1``
    by the caller. ``kind`` 0: the linear model (``coef`` ... ``action_col``); 1: the
    trees (``roots`` ... ``missing_left``, node arrays of all trees end to end, ``intercept``
    the baseline).
    """
    n, h = states.shape
    ha = actions.shape[1]
    horizon = plan.shape[1]
    nf = features.shape[1]
    width = h + (ha if action_history else 0) + 1 + nf + (1 if step_index else 0)
    x = np.empty(width + inter_cols.shape[0])
    prod = np.empty(width + inter_cols.shape[0])
    s = np.empty(h)
    a = np.empty(max(ha, 1))
    early = not np.isnan(stop_below)
    keep = paths.shape[1] > 0
    for i in range(n):
        for k in range(h):
            s[k] = states[i, k]
        for k in range(ha):
            a[k] = actions[i, k]
        t = step[i]
        for j in range(horizon):
            a_now = plan[i, j]
            c = 0
            for k in range(h):
                x[c] = s[k]
                c += 1
            if action_history:
                for k in range(ha):
                    x[c] = a[k]
                    c += 1
            x[c] = a_now
            c += 1
            for k in range(nf):
                x[c] = features[i, k]
                c += 1
            if step_index:
                x[c] = t
            if kind == 0:
                pred = _linear_row(x, width, coef, intercept, inter_cols, action_col, prod)
            else:
                pred = tree_row(x, feature, threshold, left, right, leaf, missing_left,
                                value, roots, intercept)
            if change:
                pred = pred + x[0]
            if clip:
                pred = min(max(pred, 0.0), 1.0)
            if keep:
                paths[i, j] = pred
            for k in range(h - 1, 0, -1):
                s[k] = s[k - 1]
            s[0] = pred
            for k in range(ha - 1, 0, -1):
                a[k] = a[k - 1]
            if ha > 0:
                a[0] = a_now
            t += 1.0
            if early and pred < stop_below:
                stopped[i] = j + 1
                break
