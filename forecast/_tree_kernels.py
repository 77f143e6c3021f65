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
def predict_trees(X, feature, threshold, left, right, is_leaf, missing_left, value, roots,
                  baseline, out):  # pragma: no cover - jitted
    """Sum of the leaf values of every tree (rooted at ``roots``) plus ``baseline``.

    Node arrays are the trees' nodes concatenated (child indices global); a row goes
    left when its value is NaN and ``missing_left``, or when it is ``<= threshold``.
    Writes into ``out`` (n_rows,).
    """
    n = X.shape[0]
    for i in range(n):
        out[i] = baseline
    for t in range(roots.shape[0]):
        for i in range(n):
            node = roots[t]
            while not is_leaf[node]:
                x = X[i, feature[node]]
                if np.isnan(x):
                    go_left = missing_left[node]
                else:
                    go_left = x <= threshold[node]
                node = left[node] if go_left else right[node]
            out[i] += value[node]
