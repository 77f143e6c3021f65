"""Numba kernels of the Whittle index: the exact parametric sweep and bisection + value iteration.

Model of one arm: transition matrices P0 (passive) and P1 (active), reward R on the current
state, discount gamma, passive subsidy m:

    Q_m(s, 0) = R(s) + m + gamma P0[s] . V,     Q_m(s, 1) = R(s) + gamma P1[s] . V.

Kernels take contiguous float64 arrays and scalars, do no validation and draw no random
numbers; each is tested against a plain numpy twin in tests/policy.
"""

from __future__ import annotations

import numpy as np

from markovtest.jit import inner, njit

jit = njit(cache=True, nogil=True)


@inner
def _tmatvec(T, x, c, out):  # pragma: no cover - jitted
    """out = c (T^T x), as a sum of rows of T scaled by x (contiguous, so numba vectorises
    it; ``@`` would cost a second of compiling per signature)."""
    n = out.shape[0]
    for i in range(n):
        out[i] = 0.0
    for j in range(T.shape[0]):
        xj = x[j]
        for i in range(n):
            out[i] += T[j, i] * xj
    for i in range(n):
        out[i] *= c


@inner
def exact_one(P0, P1, R, gamma, tol, out):  # pragma: no cover - jitted
    """Exact Whittle indices of one arm by a parametric sweep in the subsidy m.

    Start with every state active (m very low). Under a fixed policy the values are affine
    in m, V = A + m B, so each state's passive-minus-active advantage is affine too:
    delta(s, m) = alpha_s + beta_s m, alpha = gamma (P0 - P1) A, beta = 1 + gamma (P0 - P1) B.
    The active state whose advantage reaches zero first (smallest root) turns passive at
    that m, which is its index; its row of the policy's transition matrix changes, and
    (I - gamma P_pi)^-1 is updated by Sherman-Morrison in O(n^2). Indexability is checked on
    the way: every policy of the sweep must be optimal at its switch points (passive states
    with delta >= 0, active ones with delta <= 0) and the roots must not decrease.
    Writes the indices into ``out`` (NaN for states that never turn passive) and returns
    whether the arm is indexable (False too if an update's denominator is exactly zero, where
    the sweep stops: it never raises, as a kernel run on several threads must not).
    """
    n = R.shape[0]
    DT = np.empty((n, n))   # (P0 - P1) transposed: its products are sums of rows
    Z = np.empty((n, n))
    r_max = 0.0
    for i in range(n):
        r_max = max(r_max, abs(R[i]))
        for j in range(n):
            DT[j, i] = P0[i, j] - P1[i, j]
            Z[i, j] = (1.0 if i == j else 0.0) - gamma * P1[i, j]
    M = np.ascontiguousarray(np.linalg.inv(Z))  # LAPACK returns F order
    passive = np.zeros(n, dtype=np.bool_)
    pas_f = np.zeros(n)
    A = np.empty(n)
    for i in range(n):
        t = 0.0
        for j in range(n):
            t += M[i, j] * R[j]
        A[i] = t
    B = np.zeros(n)
    DA = np.empty(n)
    _tmatvec(DT, A, gamma, DA)
    DB = np.zeros(n)
    scale = 1.0 + r_max / (1.0 - gamma)
    eps = tol * scale
    m_prev = -np.inf
    indexable = True
    col = np.empty(n)
    row = np.empty(n)
    Dcol = np.empty(n)
    for s in range(n):
        out[s] = np.nan
    for _ in range(n):
        best = np.inf
        best_s = -1
        for s in range(n):
            if not passive[s]:
                beta = 1.0 + DB[s]
                if beta > tol:
                    root = -DA[s] / beta
                    if root < best:
                        best = root
                        best_s = s
        if best_s < 0:
            indexable = False
            break
        if best < m_prev - eps:
            indexable = False
        for s in range(n):  # the policy before the switch must be optimal at m = best
            delta = DA[s] + (1.0 + DB[s]) * best
            if passive[s] and delta < -eps:
                indexable = False
            if not passive[s] and delta > eps:
                indexable = False
        out[best_s] = best
        # switch s to passive: row s of P_pi goes from P1[s] to P0[s], so
        # M' = M + c col row with col = M[:, s], row = d M, c = gamma / (1 - gamma row[s]).
        # A = M R and B = M 1_passive then change along col only, and so do D A and D B:
        # one vector-matrix product, one matrix-vector product and one rank-one update.
        s = best_s
        for i in range(n):
            col[i] = M[i, s]
            row[i] = 0.0
        for i in range(n):      # row = D[s] M
            d = DT[i, s]
            for j in range(n):
                row[j] += d * M[i, j]
        den = 1.0 - gamma * row[s]
        if den == 0.0:  # (I - gamma P_pi) singular in floating point: the sweep stops here
            indexable = False
            break
        c = gamma / den
        r_dot = 0.0
        p_dot = 0.0
        for j in range(n):
            r_dot += row[j] * R[j]
            p_dot += row[j] * pas_f[j]
        k_b = c * p_dot + 1.0 + c * row[s]   # B' = B + c col (row . 1_pi) + M'[:, s]
        _tmatvec(DT, col, gamma, Dcol)
        for i in range(n):
            A[i] += c * r_dot * col[i]
            B[i] += k_b * col[i]
            DA[i] += c * r_dot * Dcol[i]
            DB[i] += k_b * Dcol[i]
            ci = c * col[i]
            for j in range(n):
                M[i, j] += ci * row[j]
        passive[s] = True
        pas_f[s] = 1.0
        m_prev = best
    return indexable


@jit
def exact_batch(P0, P1, R, gamma, tol, out, ok):  # pragma: no cover - jitted
    """exact_one over arms, one after the other."""
    for i in range(P0.shape[0]):
        ok[i] = exact_one(P0[i], P1[i], R[i], gamma, tol, out[i])


@inner
def value_iteration(P0, P1, R, gamma, m, tol, V):  # pragma: no cover - jitted
    """Optimal values with passive subsidy m (in place in V); returns Q0 - Q1."""
    n = R.shape[0]
    for _ in range(100_000):
        q0 = R + m + gamma * (P0 @ V)
        q1 = R + gamma * (P1 @ V)
        new = np.maximum(q0, q1)
        diff = np.max(np.abs(new - V))
        V[:] = new
        if diff < tol * (1.0 - gamma):
            break
    out = np.empty(n)
    q0 = R + m + gamma * (P0 @ V)
    q1 = R + gamma * (P1 @ V)
    for s in range(n):
        out[s] = q0[s] - q1[s]
    return out


@inner
def bisection_one(P0, P1, R, gamma, tol, out):  # pragma: no cover - jitted
    """Textbook index: for each state, bisection on m for the smallest m making passive optimal.

    Returns whether the passive sets at the computed indices grow with m (indexability as
    far as these points show).
    """
    n = R.shape[0]
    span = np.max(R) - np.min(R)
    V = np.zeros(n)
    for s in range(n):
        lo = -span / (1.0 - gamma) - 1.0
        hi = span / (1.0 - gamma) + 1.0
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            adv = value_iteration(P0, P1, R, gamma, mid, tol * 1e-2, V)
            if adv[s] >= 0.0:
                hi = mid
            else:
                lo = mid
        out[s] = 0.5 * (lo + hi)
    indexable = True
    for s in range(n):  # just above each index, every state with a lower index is passive
        adv = value_iteration(P0, P1, R, gamma, out[s] + 10 * tol, tol * 1e-2, V)
        for j in range(n):
            if out[j] <= out[s] and adv[j] < -10 * tol:
                indexable = False
    return indexable


@jit
def bisection_batch(P0, P1, R, gamma, tol, out, ok):  # pragma: no cover - jitted
    """bisection_one over arms, one after the other."""
    for i in range(P0.shape[0]):
        ok[i] = bisection_one(P0[i], P1[i], R[i], gamma, tol, out[i])
