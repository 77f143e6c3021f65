"""Numba kernels of the exact k-nearest-neighbour search: a forest of k-d trees and its query.

The result of a query is defined without reference to the trees: the k training points with
the smallest ``(squared distance, training index)`` pairs, in that order (equal distances:
the lower training index first). The squared distance is ``sum_j (q_j - x_j)**2`` summed
over the columns in order, as scikit-learn's k-d tree computes it. Everything else only
prunes, with lower bounds on that distance, so the answer is the brute-force one bit for
bit:

* **Groups.** The rows may be grouped by their values in some columns (0/1 actions): each
  group has its own tree over the other columns, and a group is searched only while its own
  part of the distance (the grouped columns) is below the current k-th pair. In a query's
  own group those columns differ by exactly zero, so its rows' distances are summed over
  the other columns only: the same bits, since adding ``0.0`` changes nothing.
* **Tree coordinates.** A tree may be built in coordinates that bound the distance from
  below (a block of correlated columns folded into its leading principal component and the
  length of the rest, :func:`tree_coords`); a node is skipped when its bounding box is
  farther than the current k-th pair.
* **Leaf filter.** At a leaf, each row's distance over the other columns is first computed
  from a float32 copy of the rows (``rows``): a row is kept when that bound is within a
  margin far above float32's rounding of the k-th pair, and kept rows get their exact
  distance.

Kernels take contiguous arrays and scalars, do no validation and draw no random numbers;
the twin is ``tests/forecast/test_knn.py::brute_knn``.
"""

from __future__ import annotations

import numpy as np

from markovtest.jit import inner, njit

jit = njit(cache=True, nogil=True)


@inner
def _select(a, k):  # pragma: no cover - jitted
    """The (k+1)-th smallest value of a (k from 0), partially reordering a in place.

    Quickselect with a median-of-three pivot and two-sided scans that stop at equal values,
    so that many ties (0/1 columns) still split evenly. The values must not be NaN.
    """
    lo = 0
    hi = a.shape[0] - 1
    while hi > lo + 1:
        mid = (lo + hi) // 2
        a[mid], a[lo + 1] = a[lo + 1], a[mid]
        if a[lo] > a[hi]:       # order a[lo] <= a[lo + 1] <= a[hi]: sentinels for the scans
            a[lo], a[hi] = a[hi], a[lo]
        if a[lo + 1] > a[hi]:
            a[lo + 1], a[hi] = a[hi], a[lo + 1]
        if a[lo] > a[lo + 1]:
            a[lo], a[lo + 1] = a[lo + 1], a[lo]
        pivot = a[lo + 1]
        i = lo + 1
        j = hi
        while True:
            i += 1
            while a[i] < pivot:
                i += 1
            j -= 1
            while a[j] > pivot:
                j -= 1
            if j < i:
                break
            a[i], a[j] = a[j], a[i]
        a[lo + 1] = a[j]        # the pivot to its place j: a[:j] <= pivot <= a[j + 1:]
        a[j] = pivot
        if j >= k:
            hi = j - 1
        if j <= k:
            lo = i
    if hi == lo + 1 and a[hi] < a[lo]:
        a[lo], a[hi] = a[hi], a[lo]
    return a[k]


@inner
def _median(vals, work):  # pragma: no cover - jitted
    """The median of vals (the mean of the two middle values when their number is even),
    selected in the scratch array work of the same length."""
    n = vals.shape[0]
    for p in range(n):
        work[p] = vals[p]
    upper = _select(work, n // 2)
    if n % 2 == 1:
        return upper
    lower = work[0]         # the largest of work[:n // 2], all at most the upper middle
    for p in range(1, n // 2):
        if work[p] > lower:
            lower = work[p]
    return (lower + upper) / 2


@inner
def _best_split(X, perm, start, end):  # pragma: no cover - jitted
    """The column and threshold of the split of perm[start:end] that removes the most variance.

    Each column is cut at its median (``x <= median`` left, or ``x < median`` when that
    leaves the right side empty); the cut kept is the one with the largest between-halves
    sum of squares ``nL nR / n (mean_L - mean_R)**2``, so a 0/1 column (an action) is cut
    between its two values while it still separates much. Returns (-1, 0, False) when
    every column is constant.
    """
    n = end - start
    d = X.shape[1]
    vals = np.empty(n)
    work = np.empty(n)
    best_gain = -1.0
    best_col = -1
    best_thr = 0.0
    best_strict = False
    for j in range(d):
        lo = np.inf
        hi = -np.inf
        for p in range(n):
            v = X[perm[start + p], j]
            vals[p] = v
            lo = min(lo, v)
            hi = max(hi, v)
        if lo == hi:
            continue
        med = _median(vals, work)
        strict = False
        if med >= hi:   # x <= median would hold everywhere: cut below it instead
            strict = True
        s_left = 0.0
        s_right = 0.0
        n_left = 0
        for p in range(n):
            v = vals[p]
            if v < med or (not strict and v == med):
                s_left += v
                n_left += 1
            else:
                s_right += v
        n_right = n - n_left
        if n_left == 0 or n_right == 0:
            continue
        diff = s_left / n_left - s_right / n_right
        gain = n_left * n_right / n * diff * diff
        if gain > best_gain:
            best_gain = gain
            best_col = j
            best_thr = med
            best_strict = strict
    return best_col, best_thr, best_strict


@jit
def build_tree(X, leaf_size):  # pragma: no cover - jitted
    """A k-d tree over the rows of X.

    Returns ``perm`` (row order: each node holds ``perm[start:end]``), the node arrays
    ``start, end, left, right`` (children -1 at a leaf), the tight bounding boxes ``lo, hi``
    of each node's points, and the depth of the tree.
    """
    n, d = X.shape
    cap = 2 * n + 1
    start = np.empty(cap, dtype=np.int64)
    end = np.empty(cap, dtype=np.int64)
    left = np.full(cap, -1, dtype=np.int64)
    right = np.full(cap, -1, dtype=np.int64)
    depth = np.zeros(cap, dtype=np.int64)
    perm = np.arange(n)
    start[0] = 0
    end[0] = n
    n_nodes = 1
    todo = np.empty(cap, dtype=np.int64)
    todo[0] = 0
    n_todo = 1
    while n_todo > 0:
        n_todo -= 1
        node = todo[n_todo]
        s = start[node]
        e = end[node]
        if e - s <= leaf_size:
            continue
        col, thr, strict = _best_split(X, perm, s, e)
        if col < 0:     # all rows equal: a leaf whatever its size
            continue
        i = s           # partition perm[s:e] in place: left side first
        k = e - 1
        while i <= k:
            v = X[perm[i], col]
            if v < thr or (not strict and v == thr):
                i += 1
            else:
                tmp = perm[i]
                perm[i] = perm[k]
                perm[k] = tmp
                k -= 1
        for child, cs, ce in ((0, s, i), (1, i, e)):
            c = n_nodes
            n_nodes += 1
            start[c] = cs
            end[c] = ce
            depth[c] = depth[node] + 1
            if child == 0:
                left[node] = c
            else:
                right[node] = c
            todo[n_todo] = c
            n_todo += 1
    lo = np.empty((n_nodes, d))
    hi = np.empty((n_nodes, d))
    max_depth = 0
    for node in range(n_nodes):
        max_depth = max(max_depth, depth[node])
        for j in range(d):
            lo[node, j] = np.inf
            hi[node, j] = -np.inf
        for p in range(start[node], end[node]):
            for j in range(d):
                v = X[perm[p], j]
                if v < lo[node, j]:
                    lo[node, j] = v
                if v > hi[node, j]:
                    hi[node, j] = v
    return (perm, start[:n_nodes].copy(), end[:n_nodes].copy(), left[:n_nodes].copy(),
            right[:n_nodes].copy(), lo, hi, max_depth)


@inner(refcounts=False)
def _worse(d_a, i_a, d_b, i_b):  # pragma: no cover - jitted
    """Whether pair a comes after pair b in (distance, index) order."""
    return d_a > d_b or (d_a == d_b and i_a > i_b)


@inner(refcounts=False)
def _sift_down(hd, hi_, k):  # pragma: no cover - jitted
    """Restore the max-heap (by (distance, index)) from the root."""
    p = 0
    while True:
        c = 2 * p + 1
        if c >= k:
            break
        if c + 1 < k and _worse(hd[c + 1], hi_[c + 1], hd[c], hi_[c]):
            c += 1
        if _worse(hd[c], hi_[c], hd[p], hi_[p]):
            td = hd[p]
            ti = hi_[p]
            hd[p] = hd[c]
            hi_[p] = hi_[c]
            hd[c] = td
            hi_[c] = ti
            p = c
        else:
            break


@inner(refcounts=False)
def _offer(r, i, hd, hi_, k, unique):  # pragma: no cover - jitted
    """Put the pair (r, i) into the heap if it beats the worst pair there (with ``unique``:
    and row i is not there already, as when the heap was seeded)."""
    if r < hd[0] or (r == hd[0] and i < hi_[0]):
        if unique:
            for m in range(k):
                if hi_[m] == i:
                    return
        hd[0] = r
        hi_[0] = i
        _sift_down(hd, hi_, k)


@inner(refcounts=False)
def coords(x, cols, rest, mean, axes, out):  # pragma: no cover - jitted
    """The tree coordinates of a row: see :func:`tree_coords`; ``cols`` empty: x itself."""
    m = cols.shape[0]
    if m == 0:
        for j in range(x.shape[0]):
            out[j] = x[j]
        return
    lead = 0.0
    rest2 = 0.0
    for a in range(m):
        z = 0.0
        for j in range(m):
            z += (x[cols[j]] - mean[j]) * axes[a, j]
        if a == 0:
            lead = z
        else:
            rest2 += z * z
    out[0] = lead
    out[1] = np.sqrt(rest2)
    for j in range(rest.shape[0]):
        out[2 + j] = x[rest[j]]


@jit
def tree_coords(X, cols, rest, mean, axes):  # pragma: no cover - jitted
    """Rows in the tree's coordinates: (z_0, |z_1..|, the other columns in order).

    ``z = axes @ (x[cols] - mean)`` are the coordinates of the correlated columns on their
    principal axes (``axes`` orthonormal, leading axis first): ``z_0`` and the length of
    the rest. A rotation keeps distances and ``|a - b| >= ||a| - |b||``, so the squared
    distance of two rows in these coordinates is at most theirs in the original ones (up to
    rounding, which the search's margin covers).
    """
    n = X.shape[0]
    width = 2 + rest.shape[0] if cols.shape[0] > 0 else X.shape[1]
    out = np.empty((n, width))
    for i in range(n):
        coords(X[i], cols, rest, mean, axes, out[i])
    return out


@inner(refcounts=False)
def _rdist(q, XR, p):  # pragma: no cover - jitted
    """Squared distance from q to training row p, summed over the columns in order."""
    r = 0.0
    for j in range(q.shape[0]):
        g = q[j] - XR[p, j]
        r += g * g
    return r


@inner(refcounts=False)
def _exact(q, XR, idx, cand, n_cand, hd, hi_, k, unique):  # pragma: no cover - jitted
    """Offer the training rows cand[:n_cand] with their exact squared distances.

    Four rows at a time (four independent sums, each over the columns in order: the same
    bits as one row at a time, with the additions' latency hidden).
    """
    d = q.shape[0]
    c = 0
    while c + 4 <= n_cand:
        p0 = cand[c]
        p1 = cand[c + 1]
        p2 = cand[c + 2]
        p3 = cand[c + 3]
        r0 = 0.0
        r1 = 0.0
        r2 = 0.0
        r3 = 0.0
        for j in range(d):
            qj = q[j]
            g0 = qj - XR[p0, j]
            g1 = qj - XR[p1, j]
            g2 = qj - XR[p2, j]
            g3 = qj - XR[p3, j]
            r0 += g0 * g0
            r1 += g1 * g1
            r2 += g2 * g2
            r3 += g3 * g3
        _offer(r0, idx[p0], hd, hi_, k, unique)
        _offer(r1, idx[p1], hd, hi_, k, unique)
        _offer(r2, idx[p2], hd, hi_, k, unique)
        _offer(r3, idx[p3], hd, hi_, k, unique)
        c += 4
    while c < n_cand:
        _offer(_rdist(q, XR, cand[c]), idx[cand[c]], hd, hi_, k, unique)
        c += 1


@inner(refcounts=False)
def _leaf(q, qs, qf, XR, XS, RT, idx, p, e, limit, same, filt, unique, buf, cand, hd, hi_,
          k):  # pragma: no cover - jitted
    """Offer the rows p..e-1 of a leaf: those the filter keeps, with their exact distances.

    With ``filt`` a row is kept when its distance over the other columns, computed from
    ``RT`` (one column per row, float32 or float64) and ``qf``, is at most ``limit``;
    without it every row is. Kept rows are summed over ``qs`` and ``XS`` (the other
    columns; ``same``: the query's own group) or over ``q`` and ``XR`` (every column).
    """
    n = e - p
    n_cand = 0
    if filt:
        q0 = qf[0]
        row = RT[0, p:e]
        for t in range(n):
            g = q0 - row[t]
            buf[t] = g * g
        for j in range(1, RT.shape[0]):
            qj = qf[j]
            row = RT[j, p:e]
            for t in range(n):
                g = qj - row[t]
                buf[t] += g * g
        kept = 0
        for t in range(n):     # a count numba vectorises: most leaves keep no row
            kept += not buf[t] > limit
        if kept > 0:
            for t in range(n):     # branch-free: the slot is overwritten unless it is kept
                cand[n_cand] = p + t
                n_cand += not buf[t] > limit
    else:
        for t in range(n):
            cand[t] = p + t
        n_cand = n
    if n_cand > 0:
        qq = qs if same else q      # one call site: the kernels compile one copy of _exact
        XX = XS if same else XR
        _exact(qq, XX, idx, cand, n_cand, hd, hi_, k, unique)


@inner(refcounts=False)
def _search(q, qs, qc, qf, XR, XS, RT, idx, start, end, left, right, lo, hi, root, base, same,
            filt, unique, k, grow, eps, stack, bound, buf, cand, hd,
            hi_):  # pragma: no cover - jitted
    """Search one group's tree (from ``root``) into the heap of k pairs ``hd``, ``hi_``.

    ``base`` is a lower bound on the group's part of every distance. A node is skipped when
    ``base`` plus its box's distance exceeds the k-th squared distance by more than the
    margin (relative ``grow``, absolute ``eps``); nearer children are searched first.
    """
    stack[0] = root
    bound[0] = base            # (the root's box holds every row of the group)
    top = 1
    while top > 0:
        top -= 1
        node = stack[top]
        if bound[top] > hd[0] * grow + eps:
            continue
        if left[node] < 0:
            _leaf(q, qs, qf, XR, XS, RT, idx, start[node], end[node],
                  hd[0] * grow + eps - base, same, filt, unique, buf, cand, hd, hi_, k)
            continue
        a = left[node]
        b = right[node]
        ra = 0.0        # the squared distances from qc to the children's boxes (both in one
        rb = 0.0        # loop: a helper's call cost more than its arithmetic)
        for j in range(qc.shape[0]):
            x = qc[j]
            ga = max(lo[a, j] - x, 0.0) + max(x - hi[a, j], 0.0)
            gb = max(lo[b, j] - x, 0.0) + max(x - hi[b, j], 0.0)
            ra += ga * ga
            rb += gb * gb
        ra = base + ra * (1.0 - 1e-12)      # shrunk by a relative 1e-12: a lower bound on
        rb = base + rb * (1.0 - 1e-12)      # every row's distance however its sum is ordered
        if ra > rb:         # push the farther child first so the nearer one is searched first
            a, b = b, a
            ra, rb = rb, ra
        limit = hd[0] * grow + eps
        if not rb > limit:  # (written so that a NaN bound prunes nothing)
            stack[top] = b
            bound[top] = rb
            top += 1
        if not ra > limit:
            stack[top] = a
            bound[top] = ra
            top += 1


@inner(refcounts=False)
def _own_group(q, gcols, gvals):  # pragma: no cover - jitted
    """The group whose values q has exactly in the grouped columns (binary search over the
    groups in ascending order), or -1."""
    lo = 0
    hi = gvals.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        c = 0
        for j in range(gcols.shape[0]):
            v = q[gcols[j]]
            if gvals[mid, j] < v:
                c = -1
                break
            if gvals[mid, j] > v:
                c = 1
                break
        if c == 0:
            return mid
        if c < 0:
            lo = mid + 1
        else:
            hi = mid
    return -1


@inner
def scratch(model):  # pragma: no cover - jitted
    """Work arrays of one thread's queries (see :func:`query_one`)."""
    XR, XS, RT, idx, start, end, left, right, lo, hi, depth, roots = model[:12]
    n_leaf = 1
    for node in range(start.shape[0]):
        if left[node] < 0:
            n_leaf = max(n_leaf, end[node] - start[node])
    n_other = XS.shape[1]
    n_groups = roots.shape[0]
    return (np.empty(depth + 2, dtype=np.int64), np.empty(depth + 2),
            np.empty(n_leaf, dtype=np.int64), np.empty(n_leaf, dtype=RT.dtype),
            np.empty(n_other), np.empty(n_other, dtype=RT.dtype), np.empty(lo.shape[1]),
            np.empty(n_groups), np.zeros(n_groups, dtype=np.bool_))


@inner(refcounts=False)
def query_one(q, model, k, seeds, work, hd, hi_):  # pragma: no cover - jitted
    """The k smallest (squared distance, index) pairs of one query, sorted, into hd and hi_.

    ``model`` is the tuple of :func:`query_serial`; ``work`` is :func:`scratch`'s.
    ``seeds``: tree positions of rows to offer first (-1: none), so that the search starts
    from their k-th distance (the query's neighbours one step before, in a rollout); the
    answer does not depend on them.
    """
    (XR, XS, RT, idx, start, end, left, right, lo, hi, depth, roots, gvals, gcols, scols,
     sep, cols, rest, mean, axes, fold_max, scale, rel, tiny, big) = model
    stack, bound, cand, buf, qs, qf, qc, dg, done = work
    filt = RT.shape[0] > 0
    for j in range(scols.shape[0]):
        qs[j] = q[scols[j]]
        qf[j] = qs[j]
        if abs(qs[j]) > big:    # beyond what the filter's copy can hold: no filter
            filt = False
    coords(qs, cols, rest, mean, axes, qc)
    for j in range(qs.shape[0]):
        if abs(qs[j]) > fold_max:  # its folded coordinates may overflow: no bound holds
            for c in range(qc.shape[0]):
                qc[c] = np.nan
            break
    q2 = 0.0
    for j in range(q.shape[0]):
        q2 += q[j] * q[j]
    eps = rel * (q2 + scale) + tiny
    grow = 1.0 + rel
    for m in range(k):      # heap of k "infinitely far" pairs: every real point beats them
        hd[m] = np.inf
        hi_[m] = np.iinfo(np.int64).max
    n_seeded = 0
    for s in range(seeds.shape[0]):
        p = seeds[s]
        if p >= 0:
            _offer(_rdist(q, XR, p), idx[p], hd, hi_, k, True)
            n_seeded += 1
    unique = n_seeded > 0   # (not a literal False: one compiled copy of the search)
    n_groups = roots.shape[0]
    for g in range(n_groups):
        done[g] = False
    own = _own_group(q, gcols, gvals)
    g = own                 # the query's own group first, then the others nearest first
    base = 0.0
    ranked = False
    while True:
        if g < 0:
            if not ranked:  # the others only if one could be near enough
                if own >= 0 and sep[own] * (1.0 - 1e-12) > hd[0] * grow + eps:
                    break
                for h in range(n_groups):
                    s = 0.0
                    for j in range(gcols.shape[0]):
                        t = q[gcols[j]] - gvals[h, j]
                        s += t * t
                    dg[h] = s
                ranked = True
            best = np.inf
            for h in range(n_groups):   # (a group at an infinite distance is still a group)
                if not done[h] and (g < 0 or dg[h] < best):
                    best = dg[h]
                    g = h
            if g < 0:
                break
            base = best * (1.0 - 1e-12)
            if base > hd[0] * grow + eps:
                break
        done[g] = True
        _search(q, qs, qc, qf, XR, XS, RT, idx, start, end, left, right, lo, hi, roots[g],
                base, g == own or dg[g] == 0.0, filt, unique, k, grow, eps, stack, bound, buf,
                cand, hd, hi_)
        g = -1
    for m in range(1, k):   # sort the k pairs ascending (insertion sort: k is small)
        dm = hd[m]
        im = hi_[m]
        p = m - 1
        while p >= 0 and _worse(hd[p], hi_[p], dm, im):
            hd[p + 1] = hd[p]
            hi_[p + 1] = hi_[p]
            p -= 1
        hd[p + 1] = dm
        hi_[p + 1] = im


@inner
def _query_rows(Q, lo_row, hi_row, model, k, out_d, out_i):  # pragma: no cover - jitted
    """query_one for rows lo_row..hi_row-1 of Q, without seeds."""
    _query_each(Q, lo_row, hi_row, model, k, np.empty(0, dtype=np.int64), scratch(model),
                out_d, out_i)


@inner(refcounts=False)
def _query_each(Q, lo_row, hi_row, model, k, none, work, out_d, out_i):  # pragma: no cover
    """The loop of :func:`_query_rows` (its views of the rows, uncounted)."""
    for i in range(lo_row, hi_row):
        query_one(Q[i], model, k, none, work, out_d[i], out_i[i])


@jit
def query_serial(Q, model, k, out_d, out_i):  # pragma: no cover - jitted
    """The k nearest training rows of every row of Q, one query after the other.

    ``model`` is the tuple ``(XR, XS, RT, idx, start, end, left, right, lo, hi, depth,
    roots, gvals, gcols, scols, sep, cols, rest, mean, axes, fold_max, scale, rel, tiny,
    big)``. The training rows, in tree order: ``XR`` (every column), ``XS`` (the columns
    ``scols`` that are not grouped) and ``RT`` (the same, one column per row, float32 or
    float64: the leaf filter), with training indices ``idx``. The forest: node arrays
    ``start, end, left, right`` (children -1 at a leaf), boxes ``lo, hi`` in tree
    coordinates (the columns ``scols`` folded by ``cols, rest, mean, axes``;
    :func:`tree_coords`), the largest ``depth``, and each group's root node ``roots``,
    values ``gvals`` in the grouped columns ``gcols`` (rows in ascending order) and squared
    distance ``sep`` to the nearest other group there. A query with a column beyond
    ``fold_max`` in magnitude (its folded coordinates could overflow) gets NaN tree
    coordinates, which prune nothing. Margins: relative ``rel`` and absolute ``rel * (|q|^2
    + scale) + tiny``; a query with a column beyond ``big`` in magnitude is not filtered.
    Writes the sorted squared distances and training indices into ``out_d`` and ``out_i``.
    """
    _query_rows(Q, 0, Q.shape[0], model, k, out_d, out_i)
