"""covariate_order_test and covariate_select_order against the counts (the saturated
model's likelihood is the chain's), statsmodels' own Wald test, and their errors."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
import statsmodels.api as sm
from scipy.special import expit

from markovtest import (
    Panel,
    SparseTableWarning,
    covariate_order_test,
    covariate_select_order,
    markov_test,
    select_order,
    transition_counts,
)

from .brute import counts as brute_counts


def chain_panel(k, n_arms, n_steps, seed, missing=0.0):
    """An order-2 chain on k states, with some missing states."""
    rng = np.random.default_rng(seed)
    p = rng.dirichlet(np.ones(k) * 2, size=(k, k))
    x = np.zeros((n_arms, n_steps), dtype=float)
    x[:, :2] = rng.integers(0, k, size=(n_arms, 2))
    for t in range(2, n_steps):
        for i in range(n_arms):
            x[i, t] = rng.choice(k, p=p[int(x[i, t - 2]), int(x[i, t - 1])])
    x[rng.random(x.shape) < missing] = np.nan
    return x


def brute_loglik(cnt):
    return sum(n * np.log(n / sum(row.values())) for row in cnt.values()
               for n in row.values() if n)


@pytest.mark.parametrize("k", [2, 3])
@pytest.mark.parametrize("order", [0, 1])
def test_no_covariates_is_the_chain(k, order):
    x = chain_panel(k, 30, 25, seed=k + order, missing=0.03)
    res = covariate_order_test(x, order=order, cov_type="nonrobust")
    high = transition_counts(x, order=order + 1, start=order + 1)
    assert res.llf_alt == pytest.approx(high.loglik(), abs=1e-8, rel=1e-12)
    assert res.llf_null == pytest.approx(high.marginalize(order).loglik(), abs=1e-8, rel=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SparseTableWarning)
        g2 = markov_test(x, order=order, method="g2")
    assert res.statistic == pytest.approx(g2.statistic, abs=1e-7)
    assert res.df == g2.df and res.nobs == g2.nobs
    # an independent count by plain loops over the trajectories
    seqs = [[None if np.isnan(v) else int(v) for v in row] for row in x]
    ref = brute_loglik(brute_counts(seqs, None, order + 1, start=order + 1))
    assert res.llf_alt == pytest.approx(ref, abs=1e-8)


def test_selection_without_covariates_is_select_order():
    x = chain_panel(2, 40, 30, seed=4, missing=0.02)
    res = covariate_select_order(x, max_order=3)
    counts = select_order(x, max_order=3, random_state=0)
    assert np.allclose(res.table["llf"], counts.table["llf"], atol=1e-8, rtol=1e-12)
    assert (res.table["nobs"] == counts.nobs).all()
    assert np.allclose(res.table["lr"].iloc[1:], counts.table["g2"].iloc[1:], atol=1e-6)


@pytest.mark.parametrize("mode", ["current", "history"])
def test_actions_in_the_context_with_gaps_is_the_chain(mode):
    rng = np.random.default_rng(8)
    x = chain_panel(2, 40, 30, seed=12, missing=0.03)
    a = rng.integers(0, 2, size=x.shape).astype(float)
    a[rng.random(a.shape) < 0.03] = np.nan
    res = covariate_order_test(x, order=1, actions=a, action_context=mode,
                               cov_type="nonrobust")
    high = transition_counts(x, order=2, actions=a, action_context=mode, start=2)
    assert res.nobs == high.n_targets
    assert res.llf_alt == pytest.approx(high.loglik(), abs=1e-8)
    assert res.llf_null == pytest.approx(high.marginalize(1).loglik(), abs=1e-8)


def test_action_context_and_additive_action():
    rng = np.random.default_rng(2)
    x = chain_panel(2, 40, 30, seed=9)
    a = rng.integers(0, 2, size=x.shape)
    res = covariate_order_test(x, order=1, actions=a, action_context="current",
                               cov_type="nonrobust")
    high = transition_counts(x, order=2, actions=a, action_context="current", start=2)
    assert res.llf_alt == pytest.approx(high.loglik(), abs=1e-8)
    add = covariate_order_test(x, order=1, actions=a, action_context="none",
                               covariates=["a[t]", "a[t-1]"])
    assert add.covariates == ("a[t]", "a[t-1]")
    assert add.n_dropped == 0 and add.df == 2


def test_wald_matches_statsmodels_cluster_wald():
    x = chain_panel(3, 30, 20, seed=11)
    trend = np.tile(np.linspace(0, 1, 20), (30, 1))
    res = covariate_order_test(x, order=0, covariates=["z"], covariate_data={"z": trend})
    # the same model written directly: order-0 intercept, s[t] indicators but the first, z
    ys, xs, arms = [], [], []
    for i in range(30):
        for t in range(1, 20):
            ys.append(int(x[i, t]))
            prev = int(x[i, t - 1])
            xs.append([1.0, prev == 1, prev == 2, trend[i, t - 1]])
            arms.append(i)
    fit = sm.MNLogit(np.array(ys), np.array(xs, dtype=float)).fit(
        disp=0, method="newton", cov_type="cluster", cov_kwds={"groups": np.array(arms)})
    r = np.zeros((4, 8))
    for row, col in enumerate([1, 2, 5, 6]):   # equation-major: eq 0 cols 0..3, eq 1 4..7
        r[row, col] = 1
    wald = fit.wald_test(r, scalar=True, use_f=False)
    assert res.wald == pytest.approx(float(wald.statistic), rel=1e-6)
    assert res.wald_df == 4 and res.llf_alt == pytest.approx(fit.llf, abs=1e-8)


def test_trend_explains_spurious_memory():
    rng = np.random.default_rng(1)
    x = (rng.random((40, 30)) < expit(np.linspace(-2, 2, 30))).astype(int)
    assert markov_test(x, order=0).pvalue < 1e-6
    res = covariate_order_test(x, order=0, covariates=["trend"])
    assert res.pvalue > 0.05 and res.wald_pvalue > 0.05
    assert "covariates: trend" in res.summary()
    assert res.to_frame().loc[0, "covariates"] == "trend"


def test_static_features_numeric_and_categorical():
    x = chain_panel(2, 24, 20, seed=3)
    feats = pd.DataFrame({"age": np.arange(24.0), "site": list("abc") * 8})
    panel = Panel(x, features=feats)
    res = covariate_order_test(panel, order=1, covariates=["age", "site"])
    assert res.covariates == ("age", "site=b", "site=c")
    assert res.df == 2
    plain = covariate_order_test(x, order=1)
    assert res.llf_null > plain.llf_null   # the features explain something in sample


def test_missing_covariate_is_counted_not_hidden():
    x = chain_panel(2, 20, 20, seed=6)
    z = np.ones_like(x) * np.linspace(0, 1, 20)
    z[0, 5] = np.nan
    full = covariate_order_test(x, order=1)
    res = covariate_order_test(x, order=1, covariates=["z"], covariate_data={"z": z})
    assert res.n_dropped == 1 and res.nobs == full.nobs - 1
    assert "1 left out for a missing covariate" in res.summary()


def test_empty_cell_is_refused():
    x = [[0, 0, 1, 0, 0, 1, 0, 0, 1, 1, 0], [0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0]]
    with pytest.raises(ValueError, match="order 2 cannot be estimated: .* empty cell"):
        covariate_order_test(x, order=1)
    sel = covariate_select_order(x, max_order=2)
    assert np.isnan(sel.table.loc[2, "llf"]) and "empty cell" in sel.table.loc[2, "note"]
    assert "order 2: " in sel.summary()
    assert sel.selected["aic"] in (0, 1)


def test_separation_is_refused():
    rng = np.random.default_rng(0)
    x = rng.integers(0, 2, size=(20, 15))
    z = np.where(np.roll(x, -1, axis=1) == 1, 1.0, -1.0)   # z at t says s[t+1]
    with pytest.raises(ValueError, match="perfect or quasi-perfect prediction"):
        covariate_order_test(x, order=0, covariates=["z"], covariate_data={"z": z})


def test_too_many_restrictions_for_the_clusters():
    x = np.random.default_rng(1).integers(0, 3, size=(4, 200))
    res = covariate_order_test(x, order=1)   # 2 x 6 restrictions, 4 arms
    assert np.isnan(res.wald) and "restrictions but 4 arms" in res.note
    assert "not available" in res.summary()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"covariates": ["nope"]}, "unknown covariate 'nope'"),
    ({"covariates": "trend"}, "covariates must be a sequence of names"),
    ({"covariates": ["a[t]"]}, "covariate 'a\\[t\\]' needs actions"),
    ({"cov_type": "hc0"}, "cov_type must be 'auto', 'cluster' or 'nonrobust'; got 'hc0'"),
    ({"covariates": ["z"], "covariate_data": {"z": np.zeros(3)}},
     r"covariate_data\['z'\] must have shape"),
    ({"order": 30}, "no targets"),
    ({"order": -1}, "order must be a non-negative integer"),
])
def test_errors(kwargs, match):
    x = chain_panel(2, 5, 12, seed=0)
    with pytest.raises(ValueError, match=match):
        covariate_order_test(x, **kwargs)


def test_selection_errors():
    with pytest.raises(ValueError, match="level must be in"):
        covariate_select_order([[0, 1, 1, 0, 1]] * 3, max_order=1, level=2)
    with pytest.raises(ValueError, match="needs targets from at least two arms"):
        covariate_select_order([0, 1, 1, 0, 1, 0, 0, 1], max_order=1, cov_type="cluster")
