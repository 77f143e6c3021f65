import math
import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import stats

from markovtest import SparseTableWarning, fit_chain, markov_test, select_order

from . import brute
from .strategies import panels

MODES = ["none", "current", "history"]


@settings(max_examples=150, deadline=None)
@given(panels(), st.integers(0, 2), st.sampled_from(MODES))
def test_markov_test_matches_brute_force(data, order, mode):
    seqs, acts = data
    n = sum(sum(r.values()) for r in brute.counts(seqs, acts, order + 1, mode).values())
    assume(n > 0)
    g2, x2, df = brute.nested_test(seqs, acts, order, mode)
    share, smallest = brute.cochran(seqs, acts, order, mode)
    sparse = share > 0.2 or smallest < 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res_g = markov_test(seqs, order, method="g2", actions=acts, action_context=mode)
        res_x = markov_test(seqs, order, method="pearson", actions=acts, action_context=mode)
    assert len(caught) == 2 * sparse
    assert all(issubclass(w.category, SparseTableWarning) for w in caught)
    assert res_g.small_expected == pytest.approx(share)
    assert res_g.min_expected == pytest.approx(smallest)
    assert res_g.sparse == sparse
    assert res_g.statistic == pytest.approx(max(g2, 0.0), abs=1e-8)
    assert res_x.statistic == pytest.approx(x2, abs=1e-8)
    assert res_g.df == res_x.df == df
    assert res_g.nobs == n
    if df > 0:
        assert res_g.pvalue == pytest.approx(stats.chi2.sf(res_g.statistic, df))
    else:
        assert math.isnan(res_g.pvalue)


@settings(max_examples=100, deadline=None)
@given(panels(), st.integers(1, 4), st.sampled_from(MODES))
def test_in_sample_llf_never_decreases_with_order(data, max_order, mode):
    seqs, acts = data
    try:
        res = select_order(seqs, max_order, actions=acts, action_context=mode)
    except ValueError as exc:
        assert "no targets" in str(exc)
        return
    llf = res.table["llf"].to_numpy()
    assert np.all(np.diff(llf) >= -1e-9)
    # every order scored on the same targets as a standalone fit with the same start
    for h in range(max_order + 1):
        ref = brute.counts(seqs, acts, h, mode, max_order, sample_order=max_order)
        assert llf[h] == pytest.approx(brute.loglik(ref), abs=1e-9)


def test_select_order_table_matches_fit_chain_on_common_sample():
    rng = np.random.default_rng(3)
    x = rng.integers(0, 3, size=(6, 80))
    res = select_order(x, max_order=3, parameters="full")
    for h in range(4):
        fit = fit_chain(x, order=h, parameters="full", start=3)
        row = res.table.loc[h]
        assert row["llf"] == pytest.approx(fit.llf)
        assert row["aic"] == pytest.approx(fit.aic)
        assert row["bic"] == pytest.approx(fit.bic)
        assert row["n_params"] == 3**h * 2
    assert res.nobs == 6 * 77
    # full-convention df of h-1 vs h: (k^h - k^(h-1)) (k - 1)
    assert res.table["df"].tolist()[1:] == [(3**h - 3 ** (h - 1)) * 2 for h in (1, 2, 3)]


def test_g2_is_twice_llf_difference():
    rng = np.random.default_rng(1)
    x = rng.integers(0, 2, size=500)
    res = select_order(x, max_order=3)
    for h in (1, 2, 3):
        diff = 2 * (res.table.loc[h, "llf"] - res.table.loc[h - 1, "llf"])
        assert res.table.loc[h, "g2"] == pytest.approx(diff)


def order2_chain(n, rng, p=0.85):
    x = [0, 1]
    for _ in range(n - 2):
        x.append(x[-2] if rng.random() < p else 1 - x[-2])
    return x


def test_selection_finds_order_two():
    x = order2_chain(4000, np.random.default_rng(7))
    res = select_order([x[:2000], x[2000:]], max_order=5, cv=2, random_state=0)
    assert res.selected == {"aic": 2, "bic": 2, "test": 2, "cv": 2}
    assert res.table.loc[2, "rel_nll_improvement"] > 0.3
    assert res.table["cv_llf"].notna().all()


def nonzero_df(seqs, order):
    """Brute-force nonzero df: difference of non-zero probabilities minus contexts."""
    high = brute.counts(seqs, None, order + 1)
    low = brute.counts(seqs, None, order, sample_order=order + 1)
    return brute.nonzero_params(high) - brute.nonzero_params(low)


def test_df_conventions_differ_on_sparse_tables():
    # three symbols but only a few transitions observed
    x = [0, 1, 2, 0, 1, 2, 0, 2, 1, 0, 1, 2, 0, 1, 2]
    with pytest.warns(SparseTableWarning):
        dfs = {p: markov_test(x, order=1, method="g2", parameters=p).df
               for p in ("full", "observed", "nonzero")}
    assert dfs["full"] == (9 - 3) * 2
    observed = brute.nested_test([x], None, 1)[2]
    assert dfs["observed"] == observed == 3
    # nonzero: 7 non-zero probabilities in 6 order-2 contexts (1) minus 6 in 3 order-1
    # contexts (3) = -2, below 1, so the documented rule falls back to the observed df
    assert nonzero_df([x], 1) == -2
    assert dfs["nonzero"] == observed


@pytest.mark.parametrize(
    ("x", "order", "raw", "observed"),
    [
        ([0, 1] * 10, 0, -1, 1),                    # alternating: the most non-Markov data
        ([0, 0, 1, 1] * 10, 1, -2, 2),
        ([0, 1, 2, 0, 1, 2, 0, 2, 1, 0, 1, 2, 0, 1, 2], 1, -2, 3),
        ([0, 0, 1, 0, 1, 1, 1, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 1, 0, 1] * 3, 0, 1, 1),
        ([0, 0, 1, 0, 1, 1, 1, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 1, 0, 1] * 3, 2, 2, 4),
    ],
)
@pytest.mark.filterwarnings("ignore::markovtest.SparseTableWarning")
def test_nonzero_df_is_never_below_one(x, order, raw, observed):
    assert nonzero_df([x], order) == raw
    assert brute.nested_test([x], None, order)[2] == observed
    res = markov_test(x, order=order, method="g2", parameters="nonzero")
    assert res.df == (raw if raw >= 1 else observed)
    assert res.df >= 1 and 0 <= res.pvalue <= 1
    if order == 0 and raw < 1:  # the alternating sequence is rejected, not NaN
        assert res.pvalue < 1e-4


def test_conditional_test_matches_exact_enumeration():
    # two small tables (order 1 against 2, binary): the exact conditional p-value by
    # enumerating every table with the observed margins, against B = 20,000 draws
    x = [0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 1, 1, 0, 1, 0, 0, 1, 1, 0, 1, 1, 0, 0, 1]
    exact = brute.exact_conditional_pvalue([x], None, 1)
    res = markov_test(x, order=1, method="conditional", n_boot=20_000, random_state=3)
    se = math.sqrt(exact * (1 - exact) / 20_000)
    assert 0.05 < exact < 0.95
    assert abs(res.pvalue - exact) < 4 * se + 1e-4
    assert res.method == "conditional" and res.n_boot == 20_000
    assert res.statistic == pytest.approx(brute.nested_test([x], None, 1)[0])
    again = markov_test(x, order=1, method="conditional", n_boot=999, random_state=3)
    assert again.pvalue == markov_test(x, order=1, method="conditional", n_boot=999,
                                       random_state=3).pvalue


def test_auto_uses_g2_on_dense_and_conditional_on_sparse_tables():
    rng = np.random.default_rng(0)
    dense = rng.integers(0, 2, size=2000)
    res = markov_test(dense, order=1)
    assert res.method == "g2" and not res.sparse and res.n_boot == 0
    assert res.pvalue == markov_test(dense, order=1, method="g2").pvalue
    sparse = rng.integers(0, 3, size=60)
    res = markov_test(sparse, order=2, random_state=0)
    assert res.method == "conditional" and res.sparse and res.n_boot == 999
    with pytest.warns(SparseTableWarning, match="method='conditional'"):
        markov_test(sparse, order=2, method="pearson")
    with pytest.warns(SparseTableWarning, match="parametric bootstrap"):
        markov_test(sparse, order=2, method="bootstrap", n_boot=9, random_state=0)


def test_selection_tests_against_max_order():
    rng = np.random.default_rng(5)
    x = rng.integers(0, 2, size=(4, 400))
    res = select_order(x, max_order=3, random_state=0)
    llf = res.table["llf"]
    for h in range(3):  # dense tables: auto is the asymptotic G2 of h against max_order
        rows = brute.nested_tables(list(x), None, h, high_order=3)
        df = 0
        for tab in rows.values():
            nxt = {s for row in tab.values() for s, v in row.items() if v}
            df += (len(tab) - 1) * (len(nxt) - 1)
        assert res.table.loc[h, "p_vs_max"] == pytest.approx(
            stats.chi2.sf(2 * (llf[3] - llf[h]), df))
    assert math.isnan(res.table.loc[3, "p_vs_max"])
    assert res.table["method"].tolist()[1:] == ["g2"] * 3
    assert res.warnings == [] and res.selected["test"] == 0


def test_selection_rule_finds_a_skipped_lag():
    # s[t] repeats s[t-2]: order 0 against 1 has no power at all, order 2 is the truth
    x = order2_chain(3000, np.random.default_rng(1), p=0.9)
    res = select_order(x, max_order=4, random_state=0)
    assert res.table.loc[1, "pvalue"] > 0.05          # a forward rule would stop at 0
    assert res.table.loc[0, "p_vs_max"] <= 0.05
    assert res.selected["test"] == 2


def test_select_order_warns_on_sparse_asymptotic_tests():
    rng = np.random.default_rng(2)
    x = rng.integers(0, 3, size=(20, 12))
    with pytest.warns(SparseTableWarning, match="sparse tables in the test of"):
        res = select_order(x, max_order=3, method="g2")
    assert res.warnings and "Cochran" in res.warnings[0]
    assert any(line.startswith("warning: sparse tables") for line in res.summary().splitlines())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = select_order(x, max_order=3, random_state=0, n_boot=99)
    assert quiet.warnings == [] and "conditional Monte-Carlo (B=99)" in quiet.summary()
    assert set(quiet.table["method"].iloc[1:]) <= {"g2", "conditional"}


def test_bootstrap_is_seeded_and_calibrated():
    rng = np.random.default_rng(11)
    x = (rng.random(300) < 0.4).astype(int)  # order 0 truth
    a = markov_test(x, order=1, method="bootstrap", n_boot=99, random_state=5)
    b = markov_test(x, order=1, method="bootstrap", n_boot=99, random_state=5)
    assert a.pvalue == b.pvalue and 0 < a.pvalue <= 1
    assert a.statistic == markov_test(x, order=1).statistic
    # the simulated statistics have about the mean of the chi-square df under the null
    assert abs(np.mean(a.boot_statistics) - a.df) < 1.0
    # and a true order-2 chain is rejected
    y = order2_chain(400, np.random.default_rng(2))
    assert markov_test(y, order=1, method="bootstrap", n_boot=99, random_state=0).pvalue == 0.01


def test_bootstrap_keeps_gaps_actions_and_lengths():
    rng = np.random.default_rng(4)
    x = rng.integers(0, 2, size=(5, 30)).astype(float)
    x[:, 10] = np.nan
    acts = rng.integers(0, 2, size=(5, 30))
    res = markov_test(x, order=1, actions=acts, method="bootstrap", n_boot=49,
                      statistic="pearson", random_state=1)
    assert res.n_boot == 49 and len(res.boot_statistics) == 49
    assert res.statistic == pytest.approx(markov_test(x, order=1, actions=acts,
                                                      method="pearson").statistic)


def test_summary_and_plot(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    x = order2_chain(600, np.random.default_rng(0))
    res = select_order([x[:300], x[300:]], max_order=3, cv=2, random_state=1)
    text = res.summary()
    assert "common sample: 594 targets from 2 arms" in text
    assert "selected order: aic 2" in text
    ax = res.plot()
    assert len(ax.get_lines()) >= 3
    ax.figure.savefig(tmp_path / "plot.png")
    assert (tmp_path / "plot.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"order": -1}, "order must be a non-negative integer"),
        ({"order": 1.5}, "order must be a non-negative integer"),
        ({"method": "chi"}, "method must be one of 'auto', 'g2', 'pearson'"),
        ({"parameters": "all"}, "parameters must be 'full', 'observed' or 'nonzero'"),
        ({"start": 1}, r"start \(1\) must be at least order \+ 1 \(2\)"),
        ({"method": "bootstrap", "n_boot": 0}, "n_boot must be a positive integer"),
        ({"action_context": "current"}, "needs actions"),
        ({"action_context": "past"}, "action_context must be"),
    ],
)
def test_markov_test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        markov_test([0, 1, 0, 1, 1, 0], **kwargs)


def test_too_short_histories():
    with pytest.raises(ValueError, match="too short to test order 2 against 3"):
        markov_test([0, 1, 0], order=2)
    with pytest.raises(ValueError, match="no targets: no trajectory has 8 consecutive"):
        select_order([[0, 1, 1, 0, 1], [1, 0]], max_order=7)
    with pytest.raises(ValueError, match="no transitions to fit"):
        fit_chain([0, None, 1, None], order=1)


def test_select_order_bad_arguments():
    x = [0, 1, 1, 0, 1, 0, 0, 1]
    with pytest.raises(ValueError, match=r"start \(1\) must be at least max_order \(2\)"):
        select_order(x, max_order=2, start=1)
    with pytest.raises(ValueError, match="cv=5 folds need at least 5 arms; the data have 1"):
        select_order(x, max_order=2, cv=5)
    with pytest.raises(ValueError, match="cv must be an integer >= 2"):
        select_order([x, x], max_order=2, cv=1)
    with pytest.raises(ValueError, match="level must be in"):
        select_order(x, max_order=2, level=1.5)
    with pytest.raises(ValueError, match="alpha must be a number >= 0"):
        select_order(x, max_order=2, alpha=-1)
    with pytest.raises(ValueError,
                       match=r"n_boot=9 \(markovtest --n-boot\) is too small for level=0.05"
                             r".*n_boot >= 19"):
        select_order(x, max_order=2, n_boot=9)
    with pytest.raises(ValueError, match="method must be one of"):
        select_order(x, max_order=2, method="exact")
    with pytest.warns(SparseTableWarning):  # no Monte-Carlo: n_boot does not matter
        select_order(x, max_order=2, n_boot=9, method="g2", level=0.2)


def test_continuous_states_are_refused_with_advice():
    with pytest.raises(ValueError, match=r"states are continuous \(e.g. 0.3.*discretize"):
        select_order([0.3, 0.5, 0.1], max_order=1)


def test_results_types():
    res = markov_test([0, 1, 1, 0, 0, 1, 0, 1], order=1)
    assert {"statistic", "df", "pvalue"} <= set(res.__dataclass_fields__)
    sel = select_order([0, 1, 1, 0, 0, 1, 0, 1], max_order=2)
    assert isinstance(sel.table, pd.DataFrame)
    assert "OrderSelectionResults" in repr(sel)


def test_level_rule_sets_the_criterion_level():
    # independent symbols: orders 0 and 1 are rejected against 2 at 0.05 but not at the
    # sqrt_n level 0.05 * sqrt(100 / 2500) = 0.01
    x = np.random.default_rng(27).integers(0, 2, size=2502)
    fixed = select_order(x, max_order=2, level_rule="fixed")
    shrunk = select_order(x, max_order=2)
    p = fixed.table["p_vs_max"]
    assert 0.01 < p[0] <= 0.05 and 0.01 < p[1] <= 0.05
    assert (fixed.test_level, fixed.selected["test"]) == (0.05, 2)
    assert shrunk.level_rule == "sqrt_n" and shrunk.nobs == 2500
    assert shrunk.test_level == pytest.approx(0.05 * math.sqrt(100 / 2500))
    assert shrunk.selected["test"] == 0
    assert shrunk.table.equals(fixed.table)   # the rule changes the level, not the tests
    assert "at level 0.01 = 0.05 x sqrt(100/2500)" in shrunk.summary()
    # at most 100 targets the level is the given one
    assert select_order(x[:102], max_order=2).test_level == 0.05
    with pytest.raises(ValueError, match="level_rule must be one of 'fixed', 'sqrt_n'"):
        select_order(x, max_order=2, level_rule="bic")


def test_n_boot_must_resolve_the_scaled_level():
    x = np.random.default_rng(27).integers(0, 2, size=2502)
    with pytest.raises(ValueError, match=r"n_boot=49 \(markovtest --n-boot\) is too small for "
                       r"level=0.05 \(level_rule='sqrt_n' tests at 0.01 on 2500 targets\).*"
                       r"n_boot >= 99"):
        select_order(x, max_order=2, method="conditional", n_boot=49, random_state=0)
    # auto on dense tables runs no Monte-Carlo test: B does not matter
    assert select_order(x, max_order=2, n_boot=49).table["method"].tolist()[1:] == ["g2"] * 2
    assert select_order(x, max_order=2, method="conditional", n_boot=49, random_state=0,
                        level_rule="fixed").n_boot == 49


def test_markov_test_summary_and_frame():
    y = np.random.default_rng(0).integers(0, 2, size=500)
    res = markov_test(y, order=1)                          # dense: asymptotic G2
    frame = res.to_frame()
    assert frame.columns.tolist() == ["statistic", "pvalue", "df", "method", "order", "nobs",
                                      "parameters", "n_boot", "small_expected",
                                      "min_expected", "sparse"]
    assert len(frame) == 1
    for col in frame.columns:
        assert frame.at[0, col] == getattr(res, col), col
    text = res.summary()
    assert text.splitlines()[0] == "Markov order test: order 1 against order 2 (method g2)"
    assert (f"G2: {res.statistic:.4f}   df: {res.df}   p-value: {res.pvalue:.4f} "
            "(asymptotic chi-square)") in text
    assert f"targets: {res.nobs}   parameters: observed" in text
    assert "(Cochran's rule holds)" in text
    x = [0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 1, 0, 0, 1, 1, 1, 0]
    sparse = markov_test(x, order=1, n_boot=199, random_state=0)   # the conditional test
    text = sparse.summary()
    assert f"p-value: {sparse.pvalue:.4f} (conditional Monte-Carlo, B=199)" in text
    assert f"{100 * sparse.small_expected:.1f} %" in text and "rule fails" in text
    assert sparse.to_frame().at[0, "n_boot"] == 199
