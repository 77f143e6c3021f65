import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import stats

from markovtest import fit_chain, markov_test, select_order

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
    res_g = markov_test(seqs, order, actions=acts, action_context=mode)
    res_x = markov_test(seqs, order, method="pearson", actions=acts, action_context=mode)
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


def test_df_conventions_differ_on_sparse_tables():
    # three symbols but only a few transitions observed
    x = [0, 1, 2, 0, 1, 2, 0, 2, 1, 0, 1, 2, 0, 1, 2]
    dfs = {p: markov_test(x, order=1, parameters=p).df for p in ("full", "observed", "nonzero")}
    assert dfs["full"] == (9 - 3) * 2
    assert dfs["observed"] < dfs["full"]
    assert dfs["nonzero"] == dfs["nonzero"]  # defined
    g2 = brute.nested_test([x], None, 1)[2]
    assert dfs["observed"] == g2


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
        ({"method": "chi"}, "method must be 'g2', 'pearson' or 'bootstrap'"),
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


def test_continuous_states_are_refused_with_advice():
    with pytest.raises(ValueError, match=r"states are continuous \(e.g. 0.3.*discretize"):
        select_order([0.3, 0.5, 0.1], max_order=1)


def test_results_types():
    res = markov_test([0, 1, 1, 0, 0, 1, 0, 1], order=1)
    assert {"statistic", "df", "pvalue"} <= set(res.__dataclass_fields__)
    sel = select_order([0, 1, 1, 0, 0, 1, 0, 1], max_order=2)
    assert isinstance(sel.table, pd.DataFrame)
    assert "OrderSelectionResults" in repr(sel)
