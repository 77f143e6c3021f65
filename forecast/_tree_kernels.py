"""Numba kernel of a fitted gradient-boosting ensemble's prediction on raw (numeric) data.

scikit-learn's ``HistGradientBoostingRegressor.predict`` walks its trees one Python call
per tree, each with an OpenMP region; on the small batches of a rollout (tens to hundreds
of rows, hundreds of trees) that overhead dominates, and the threads stall when the
machine is busy. The kernel walks every tree for every row in one serial compiled loop
over the same node arrays, adding the leaves in the same order as scikit-learn (so the
sums are identical to the bit).

Kernels take contiguous arrays, do no validation and draw no random numbers; each is
tested against a plain numpy twin in tests/forecast.
"""

from __future__ import annotations

import numpy as np

from markovtest._numba import njit

jit = njit(cache=True, nogil=True)


@jit
def tree_row(x, feature, threshold, left, right, is_leaf, missing_left, value, roots,
             baseline):  # pragma: no cover - jitted
    """One row's prediction: ``baseline``, then each tree's leaf value, in tree order.

    Node arrays are the trees' nodes concatenated (child indices global); a row goes
    left when its value is NaN and ``missing_left``, or when it is ``<= threshold``.
    """
    raw = 0.0 + baseline
    for t in range(roots.shape[0]):
        node = roots[t]
        while not is_leaf[node]:
            v = x[feature[node]]
            if np.isnan(v):
                node = left[node] if missing_left[node] else right[node]
            elif v <= threshold[node]:
                node = left[node]
            else:
                node = right[node]
        raw += value[node]
    return raw


@jit
def predict_trees(X, feature, threshold, left, right, is_leaf, missing_left, value, roots,
                  baseline, out):  # pragma: no cover - jitted
    """:func:`tree_row` of every row of ``X``, written into ``out`` (n_rows,)."""
    for i in range(X.shape[0]):
        out[i] = tree_row(X[i], feature, threshold, left, right, is_leaf, missing_left,
                          value, roots, baseline)
