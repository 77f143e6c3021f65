"""Numba kernels for order-h window counts and chain simulation.

Kernels take contiguous arrays and scalars, do no validation and draw no random numbers.
Each has a plain-numpy twin in the tests (``tests/markovtest/reference.py``).

Context encoding (shared with :mod:`markovtest.counts`): the most recent symbol is the
least significant digit, so the order-j context of an order-h id is ``id % width(j)``.

* mode 0 (no action):  id = sum_j x[t-1-j] * k**j
* mode 1 (current a):  id = a[t-1] + 2 * sum_j x[t-1-j] * k**j
* mode 2 (history):    id = sum_j (2 * x[t-1-j] + a[t-1-j]) * (2k)**j
"""

from __future__ import annotations

import numpy as np

from .jit import inner, njit

# the one place that sets the kernels' options (no fastmath: log-likelihoods meet log 0)
jit = njit(cache=True, nogil=True)


@inner
def _target_ok(codes, acts, i, t, run, order, mode, start):  # pragma: no cover - jitted
    """Whether position t of arm i is a target with a complete context."""
    if t < start or codes[i, t] < 0 or run < order:
        return False
    if mode == 1 and (t < 1 or acts[i, t - 1] < 0):
        return False
    return True


@inner
def _context(acts, i, t, roll, mode):  # pragma: no cover - jitted
    """Context id of target t from the rolling state digits."""
    if mode == 1:
        return acts[i, t - 1] + 2 * roll
    return roll


@inner
def _advance(x, a, run, roll, base, width, mode):  # pragma: no cover - jitted
    """Push position (x, a) into the rolling context; a missing value resets it."""
    if x < 0 or (mode == 2 and a < 0):
        return 0, 0
    digit = 2 * x + a if mode == 2 else x
    return run + 1, (roll * base + digit) % width


@inner
def _width(k, order, mode):  # pragma: no cover - jitted
    base = 2 * k if mode == 2 else k
    width = 1
    for _ in range(order):
        width *= base
    return base, width


@jit
def window_cells(codes, acts, k, order, mode, start, dense, table, cells):  # pragma: no cover
    """Count (context, next) cells over all arms; contexts never cross arms or gaps.

    With ``dense`` the counts are added into ``table`` (length n_contexts * k); otherwise
    the cell ids ``context * k + next`` are written to ``cells``. Returns the number of
    targets.
    """
    n_arms, n_steps = codes.shape
    base, width = _width(k, order, mode)
    n = 0
    for i in range(n_arms):
        run = 0
        roll = 0
        for t in range(n_steps):
            if _target_ok(codes, acts, i, t, run, order, mode, start):
                cell = _context(acts, i, t, roll, mode) * k + codes[i, t]
                if dense:
                    table[cell] += 1
                else:
                    cells[n] = cell
                n += 1
            run, roll = _advance(codes[i, t], acts[i, t], run, roll, base, width, mode)
    return n


@jit
def window_targets(codes, acts, k, order, mode, start, cells, arms, times):  # pragma: no cover
    """Write the cell id, arm and time index of every target, in arm-major time order.

    The targets and cell ids are those of :func:`window_cells`. Returns the number of
    targets.
    """
    n_arms, n_steps = codes.shape
    base, width = _width(k, order, mode)
    n = 0
    for i in range(n_arms):
        run = 0
        roll = 0
        for t in range(n_steps):
            if _target_ok(codes, acts, i, t, run, order, mode, start):
                cells[n] = _context(acts, i, t, roll, mode) * k + codes[i, t]
                arms[n] = i
                times[n] = t
                n += 1
            run, roll = _advance(codes[i, t], acts[i, t], run, roll, base, width, mode)
    return n


@jit
def simulate_chain(codes, acts, k, order, mode, start, sim_order, ctx_sorted, cum_probs,
                   offsets, uniforms):  # pragma: no cover - jitted
    """Redraw every target of the order-``order`` sample from a fitted order-``sim_order`` chain.

    Positions that are not targets keep their observed symbols. ``ctx_sorted`` holds the
    observed contexts of orders ``sim_order, sim_order - 1, ..., 0`` one block after the
    other (block j between ``offsets[j]`` and ``offsets[j + 1]``, sorted), ``cum_probs``
    their cumulative next-symbol probabilities; a context unseen at one order backs off to
    the next lower order (uniform if unseen at order 0). ``uniforms`` has one draw per
    target in arm-major order. Returns the simulated codes.
    """
    out = codes.copy()
    n_arms, n_steps = codes.shape
    base, width = _width(k, order, mode)
    top = _width(k, sim_order, mode)[1] * (2 if mode == 1 else 1)
    n = 0
    for i in range(n_arms):
        run = 0
        roll = 0
        for t in range(n_steps):
            if _target_ok(codes, acts, i, t, run, order, mode, start):
                ctx = _context(acts, i, t, roll, mode)
                u = uniforms[n]
                n += 1
                drawn = -1
                w = top
                for j in range(sim_order + 1):
                    c = ctx % w
                    lo = offsets[j]
                    hi = offsets[j + 1]
                    pos = lo + np.searchsorted(ctx_sorted[lo:hi], c)
                    if pos < hi and ctx_sorted[pos] == c:
                        drawn = 0
                        while drawn < k - 1 and cum_probs[pos, drawn] <= u:
                            drawn += 1
                        break
                    w //= base
                if drawn < 0:
                    drawn = min(int(u * k), k - 1)
                out[i, t] = drawn
            run, roll = _advance(out[i, t], acts[i, t], run, roll, base, width, mode)
    return out


@jit
def integer_range(states):  # pragma: no cover - jitted
    """One pass over observed (non-NaN) states: (all integer-valued, min, max, n observed)."""
    lo = np.inf
    hi = -np.inf
    n = 0
    integer = True
    for v in states.ravel():
        if v == v:
            n += 1
            if v != np.floor(v):
                integer = False
            lo = min(lo, v)
            hi = max(hi, v)
    return integer, lo, hi, n


@jit
def lookup_codes(states, lo, lookup):  # pragma: no cover - jitted
    """Integer codes ``lookup[state - lo]`` of integer-valued states, -1 for NaN."""
    flat = states.ravel()
    out = np.empty(flat.size, dtype=np.int64)
    for i in range(flat.size):
        v = flat[i]
        out[i] = lookup[int(v - lo)] if v == v else -1
    return out.reshape(states.shape)


@jit
def mark_seen(states, lo, seen):  # pragma: no cover - jitted
    """Set ``seen[state - lo]`` for every observed integer-valued state."""
    for v in states.ravel():
        if v == v:
            seen[int(v - lo)] = True
