"""Numba kernels against plain numpy / Python twins."""

import numpy as np
import pytest

from markovtest import _count_kernels as kern
from markovtest import transition_counts
from markovtest.nested import _fitted_blocks

from . import brute


def test_integer_range_and_codes_match_numpy():
    rng = np.random.default_rng(0)
    s = rng.integers(-3, 7, size=(4, 50)).astype(float)
    s[rng.random(s.shape) < 0.2] = np.nan
    integer, lo, hi, n = kern.integer_range(s)
    obs = s[~np.isnan(s)]
    assert integer and (lo, hi, n) == (obs.min(), obs.max(), obs.size)
    seen = np.zeros(int(hi - lo) + 1, dtype=bool)
    kern.mark_seen(s, lo, seen)
    values = np.unique(obs)
    np.testing.assert_array_equal(np.flatnonzero(seen) + lo, values)
    codes = kern.lookup_codes(s, lo, np.cumsum(seen) - 1)
    expect = np.where(np.isnan(s), -1, np.searchsorted(values, np.nan_to_num(s)))
    np.testing.assert_array_equal(codes, expect)
    s[1, 1] = 0.5
    assert not kern.integer_range(s)[0]


def simulate_twin(seqs, acts, order, mode, sim_order, tables, k, uniforms):
    """Python twin of simulate_chain: redraw every order-``order`` target sequentially."""
    out = [list(x) for x in seqs]
    it = iter(uniforms)
    for i, x in enumerate(seqs):
        a = acts[i]
        for t in range(order, len(x)):
            if not brute.window_ok(x, a, t, order, mode):   # validity from the data's gaps
                continue
            u = next(it)
            drawn = None
            for j in range(sim_order, -1, -1):
                row = tables[j].get(brute.context(out[i], a, t, j, mode))
                if row:
                    n = sum(row.values())
                    cum = np.cumsum([row.get(s, 0) / n for s in range(k)])
                    drawn = min(int(np.searchsorted(cum, u, side="right")), k - 1)
                    break
            out[i][t] = drawn if drawn is not None else min(int(u * k), k - 1)
    return out


@pytest.mark.parametrize("mode", ["none", "current", "history"])
def test_simulate_chain_matches_python_twin(mode):
    rng = np.random.default_rng(1)
    seqs = [[int(v) for v in rng.integers(0, 3, size=n)] for n in (30, 25, 12)]
    seqs[0][7] = None
    acts = [[int(v) for v in rng.integers(0, 2, size=len(x))] for x in seqs]
    order, sim_order = 2, 1
    tc = transition_counts(seqs, order, actions=acts, action_context=mode)
    low = tc.marginalize(sim_order)
    ctx, cum, offsets = _fitted_blocks(low)
    codes = np.full((3, 30), -1, dtype=np.int64)
    a_arr = np.zeros((3, 30), dtype=np.int64)
    for i, x in enumerate(seqs):
        codes[i, : len(x)] = [-1 if v is None else v for v in x]
        a_arr[i, : len(x)] = acts[i]
    u = rng.random(tc.n_targets)
    mode_id = {"none": 0, "current": 1, "history": 2}[mode]
    sim = kern.simulate_chain(codes, a_arr, 3, order, mode_id, order, sim_order, ctx, cum,
                              offsets, u)
    tables = [brute.counts(seqs, acts, j, mode, order, sample_order=order)
              for j in range(sim_order + 1)]
    twin = simulate_twin(seqs, acts, order, mode, sim_order, tables, 3, u)
    for i, x in enumerate(twin):
        assert sim[i, : len(x)].tolist() == [-1 if v is None else v for v in x]


@pytest.mark.parametrize("mode", ["none", "current", "history"])
def test_window_targets_match_python_twin(mode):
    """Every target's arm and time: the positions brute.window_ok accepts, in order."""
    from markovtest.counts import encode, target_positions

    rng = np.random.default_rng(4)
    seqs = [[int(v) for v in rng.integers(0, 3, size=n)] for n in (20, 14, 9)]
    seqs[1][5] = None
    acts = [[int(v) for v in rng.integers(0, 2, size=len(x))] for x in seqs]
    acts[0][3] = None
    for order in (0, 1, 2):
        cells, arm, time = target_positions(encode(seqs, acts, mode), order, order)
        expect = [(i, t) for i, x in enumerate(seqs) for t in range(order, len(x))
                  if brute.window_ok(x, acts[i], t, order, mode)]
        assert list(zip(arm.tolist(), time.tolist(), strict=True)) == expect
        counted = transition_counts(seqs, order, actions=acts, action_context=mode)
        ids = (counted.contexts[:, None] * 3 + np.arange(3)[None, :]).ravel()
        np.testing.assert_array_equal(np.sort(cells), np.repeat(ids, counted.counts.ravel()))
        np.testing.assert_array_equal(np.sort(cells % 3),
                                      np.sort([seqs[i][t] for i, t in expect]))
