"""stationarity_test against a brute-force twin, exact enumeration and R markovchain.

The brute-force twin (``brute.stationarity``) counts every transition in the block of its
target with plain loops, at any order, with gaps and actions; the conditional p-value is
checked against full enumeration of the block x next-state tables (``brute``); the R
comparison is in ``test_r_stationarity.py``.
"""

import warnings
from collections import defaultdict

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings

from markovtest import Panel, SparseTableWarning, homogeneity_test, stationarity_test

from . import brute
from .strategies import panels


def _block_of_steps(width, blocks):
    parts = np.array_split(np.arange(width), blocks)
    of = {int(t): b for b, p in enumerate(parts) for t in p}
    return lambda i, t: of[t]


@settings(max_examples=60, deadline=None)
@given(panels(max_arms=5, max_len=20, max_k=3))
def test_equals_brute_force_with_gaps_and_actions(data):
    seqs, acts = data
    width = max(len(x) for x in seqs)
    for order, mode, blocks in ((0, "none", 2), (1, "current", 3), (2, "history", 2)):
        if blocks > width:
            continue
        g2, x2, df = brute.stationarity(seqs, acts, _block_of_steps(width, blocks), order, mode)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SparseTableWarning)
                res = stationarity_test(seqs, order=order, blocks=blocks, actions=acts,
                                        action_context=mode, method="g2")
                pearson = stationarity_test(seqs, order=order, blocks=blocks, actions=acts,
                                            action_context=mode, method="pearson")
        except ValueError as exc:   # fewer than two blocks with targets, or none at all
            assert "nothing to compare" in str(exc) or "no targets" in str(exc)
            continue
        assert res.statistic == pytest.approx(g2, abs=1e-9)
        assert pearson.statistic == pytest.approx(x2, abs=1e-9)
        assert res.df == df


def _drifting(n_arms=30, length=24, seed=0, late=0.8, k=2):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_arms):
        x = [int(rng.integers(k))]
        for t in range(1, length):
            stay = 0.5 if t < length // 2 else late
            x.append(x[-1] if rng.random() < stay else int((x[-1] + 1 + rng.integers(k - 1)) % k))
        out.append(x)
    return out


@pytest.mark.filterwarnings("ignore::markovtest.SparseTableWarning")
def test_per_block_tables_equal_brute_force_counts():
    seqs = _drifting(n_arms=6, length=15, seed=3, k=3)
    seqs[2][4] = None
    res = stationarity_test(seqs, order=1, blocks=3, method="g2")
    tables = brute.block_tables(seqs, None, _block_of_steps(15, 3), 1)
    assert res.blocks == ("t=0..4", "t=5..9", "t=10..14")
    assert int(res.tables.to_numpy().sum()) == res.nobs
    for b, label in enumerate(res.blocks):
        got = res.tables.loc[label]
        for ctx, row in tables[b].items():
            for nxt, n in row.items():
                assert got.loc[ctx[0], nxt] == n


@pytest.mark.filterwarnings("ignore::markovtest.SparseTableWarning")
def test_by_periods_per_step_per_cell_and_panel_agree():
    seqs = _drifting(n_arms=10, length=20, seed=1)
    weeks = np.repeat(["w1", "w2", "w3", "w4"], 5)
    a = stationarity_test(seqs, by=weeks, method="g2")
    b = stationarity_test(seqs, by=np.tile(weeks, (10, 1)), method="g2")
    frame = pd.DataFrame([{"arm": i, "t": t, "x": v, "week": weeks[t]}
                          for i, x in enumerate(seqs) for t, v in enumerate(x)])
    panel = Panel.from_frame(frame, arm="arm", time="t", state="x")
    periods = Panel.from_frame(frame, arm="arm", time="t", state="week",
                               state_type="categorical")
    c = stationarity_test(panel, by=periods, method="g2")
    g2, _, df = brute.stationarity(seqs, None, lambda i, t: weeks[t], 1)
    for res in (a, b, c):
        assert res.blocks == ("w1", "w2", "w3", "w4")
        assert res.statistic == pytest.approx(g2, rel=1e-12)
        assert res.df == df
    # the same test as blocks=4 on this grid of 20 steps
    assert stationarity_test(seqs, blocks=4, method="g2").statistic == pytest.approx(g2)


@pytest.mark.filterwarnings("ignore::markovtest.SparseTableWarning")
def test_is_homogeneity_test_with_blocks_as_groups():
    """Each arm cut at the block boundary into two arms of the two groups: the same test."""
    seqs = _drifting(n_arms=8, length=20, seed=2)
    res = stationarity_test(seqs, order=1, blocks=2, method="g2")
    halves = [x[:10] for x in seqs] + [x[9:] for x in seqs]   # x[9] is the last context
    hom = homogeneity_test(halves, order=1, groups=[0] * 8 + [1] * 8)
    assert res.statistic == pytest.approx(hom.statistic, rel=1e-12)
    assert res.df == hom.df


def test_conditional_pvalue_matches_exact_enumeration():
    seqs = [[0, 1, 1, 0, 1, 1, 1, 1], [1, 0, 0, 1, 0, 1, 1, 1]]
    of = _block_of_steps(8, 2)
    tables = defaultdict(dict)
    for b, tab in brute.block_tables(seqs, None, of, 1).items():
        for ctx, row in tab.items():
            tables[ctx][b] = row
    exact = brute.exact_tables_pvalue(tables)
    res = stationarity_test(seqs, order=1, blocks=2, method="conditional", n_boot=20_000,
                            random_state=1)
    assert res.method == "conditional" and res.n_boot == 20_000
    assert res.pvalue == pytest.approx(exact, abs=3 * np.sqrt(exact * (1 - exact) / 20_000))


def test_auto_is_conditional_on_sparse_tables_and_g2_on_dense():
    sparse = stationarity_test(_drifting(n_arms=3, length=10), random_state=0)
    assert sparse.sparse and sparse.method == "conditional" and sparse.n_boot == 999
    dense = stationarity_test(_drifting(n_arms=200, length=24))
    assert not dense.sparse and dense.method == "g2" and dense.pvalue < 1e-6
    with pytest.warns(SparseTableWarning, match="stationarity test at order 1"):
        stationarity_test(_drifting(n_arms=3, length=10), method="g2")


def test_random_state_fixes_the_conditional_pvalue():
    seqs = _drifting(n_arms=4, length=12)
    a = stationarity_test(seqs, method="conditional", n_boot=99, random_state=5)
    b = stationarity_test(seqs, method="conditional", n_boot=99, random_state=5)
    assert a.pvalue == b.pvalue
    np.testing.assert_array_equal(a.boot_statistics, b.boot_statistics)


def test_summary_and_frame():
    res = stationarity_test(_drifting(n_arms=40), blocks=2)
    text = res.summary()
    assert "2 time blocks" in text and "t=0..11" in text and "t=12..23" in text
    frame = res.to_frame()
    assert list(frame.columns[:3]) == ["statistic", "pvalue", "df"]
    assert "block_counts" not in frame.columns and frame.loc[0, "n_blocks"] == 2
    x2 = stationarity_test(_drifting(n_arms=4), method="conditional", statistic="pearson",
                           n_boot=19)
    assert x2.statistic_name == "pearson" and "\nX2: " in x2.summary()


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"blocks": 2, "by": [0] * 10}, ValueError, "give blocks or by, not both"),
    ({"blocks": 1}, ValueError, "blocks must be an integer of at least 2; got 1"),
    ({"blocks": 11}, ValueError, "blocks=11 is more than the 10 steps"),
    ({"by": [0, 1]}, ValueError, r"one period per step \(10\) or per \(arm, step\)"),
    ({"by": "week"}, TypeError, "by='week': a column name needs the table"),
    ({"by": [0] * 10}, ValueError, r"only one time block \(0\) has targets"),
    ({"by": [0] * 5 + [None] + [1] * 4}, ValueError, "by has no period for the target at "
     "arm 0, time 5"),
    ({"method": "bootstrap"}, ValueError, "method must be one of 'auto', 'g2'"),
    ({"order": -1}, ValueError, "order must be a non-negative integer"),
])
def test_errors_name_the_argument(kwargs, error, match):
    with pytest.raises(error, match=match):
        stationarity_test([[0, 1, 1, 0, 1, 0, 0, 1, 1, 0]] * 2, **kwargs)
