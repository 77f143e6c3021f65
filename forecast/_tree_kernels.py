"""Numba kernels of a fitted gradient-boosting ensemble's prediction on raw (numeric) data.

scikit-learn's ``HistGradientBoostingRegressor.predict`` walks its trees one Python call
per tree, each with an OpenMP region; on the small batches of a rollout (tens to hundreds
of rows, hundreds of trees) that overhead dominates, and the threads stall when the
machine is busy. These kernels walk every tree for every row in one serial compiled loop
and add the leaves in the same order as scikit-learn (so the sums are identical to the
bit).

The walk is on pre-binned rows and packed nodes (:func:`forecast._trees.pack_hgb`): each
feature's distinct split thresholds ``T`` sorted, a value ``x`` is replaced by its bin
``#{T < x}`` (255 for NaN), and ``x <= T[b]`` exactly when ``bin(x) <= b``, so the walk
compares small integers and reaches the same leaf. A node is one 32-bit word (feature,
bin threshold, missing-goes-left flag, offset of its left child, whose right sibling
follows it), 71 KiB for 300 trees of 31 leaves against 1,000 KiB of scikit-learn's node
records; and the trees are walked tree by tree over a block of rows, so one tree's nodes
stay in the first-level cache while the block goes through it.

Kernels take contiguous arrays, do no validation and draw no random numbers; each is
tested against a plain numpy twin on scikit-learn's own node arrays in tests/forecast.
"""

from __future__ import annotations

import numpy as np

from markovtest.jit import inner, njit

jit = njit(cache=True, nogil=True)

#: The bin of a missing value, and the feature field of a leaf.
NAN_BIN = 255
LEAF = 255
#: Rows walked through a tree together.
BLOCK = 256


@inner
def bin_row(x, thresholds, n_thresholds, out):  # pragma: no cover - jitted
    """Each ``x[k]`` as ``#{thresholds[k, :n_thresholds[k]] < x[k]}`` (``NAN_BIN`` if NaN)."""
    for k in range(x.shape[0]):
        v = x[k]
        if np.isnan(v):
            out[k] = NAN_BIN
            continue
        lo, hi = 0, n_thresholds[k]
        while lo < hi:
            mid = (lo + hi) >> 1
            if thresholds[k, mid] < v:
                lo = mid + 1
            else:
                hi = mid
        out[k] = lo


@inner
def walk_trees(xb, nb, nodes, values, roots, raw):  # pragma: no cover - jitted
    """Add each tree's leaf, in tree order, to ``raw[b]`` for the binned rows ``xb[:nb]``.

    A node word: bits 24-31 the feature (``LEAF`` for a leaf), 16-23 the bin threshold,
    bit 15 missing goes left, 0-14 the offset of the left child from the tree's root (the
    right child follows it). ``values`` holds the leaves' values at the same positions.
    """
    for t in range(roots.shape[0]):
        root = roots[t]
        for b in range(nb):
            node = root
            word = nodes[node]
            while (word >> 24) != LEAF:
                v = xb[b, word >> 24]
                child = root + (word & 0x7FFF)
                if v == NAN_BIN:
                    node = child if (word & 0x8000) != 0 else child + 1
                elif v > ((word >> 16) & 0xFF):
                    node = child + 1
                else:
                    node = child
                word = nodes[node]
            raw[b] += values[node]


@jit
def predict_trees(X, thresholds, n_thresholds, nodes, values, roots, baseline,
                  out):  # pragma: no cover - jitted
    """The ensemble's prediction of every row of ``X``, written into ``out`` (n_rows,)."""
    n, width = X.shape
    xb = np.empty((BLOCK, width), dtype=np.uint8)
    raw = np.empty(BLOCK)
    for start in range(0, n, BLOCK):
        nb = min(BLOCK, n - start)
        for b in range(nb):
            bin_row(X[start + b], thresholds, n_thresholds, xb[b])
            raw[b] = 0.0 + baseline
        walk_trees(xb, nb, nodes, values, roots, raw)
        for b in range(nb):
            out[start + b] = raw[b]
