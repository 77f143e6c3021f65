import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf
from scipy import stats

from markovtest import Panel, arx_order_test, as_panel


def ols_loglik(y, x):
    beta, *_ = np.linalg.lstsq(x, y, rcond=None)
    rss = float(np.sum((y - x @ beta) ** 2))
    n = len(y)
    return -n / 2 * (np.log(2 * np.pi * rss / n) + 1), rss


def test_matches_direct_least_squares_with_actions_and_gaps():
    rng = np.random.default_rng(1)
    n_arms, n = 20, 40
    s = rng.random((n_arms, n))
    a = rng.integers(0, 2, size=(n_arms, n))
    s[3, 10] = np.nan
    a[5, 7] = -1
    res = arx_order_test(as_panel(s, actions=np.where(a < 0, np.nan, a).tolist()), max_lag=3,
                         interaction=True, cov_type="nonrobust")
    # brute force: build the common sample by hand
    ys, xs = [], []
    for i in range(n_arms):
        for t in range(3, n):
            window = s[i, t - 3: t + 1]
            if np.isnan(window).any() or a[i, t - 1] < 0:
                continue
            ys.append(s[i, t])
            xs.append([1, s[i, t - 1], s[i, t - 2], s[i, t - 3], a[i, t - 1],
                       a[i, t - 1] * s[i, t - 1]])
    y, x = np.array(ys), np.array(xs)
    assert res.table["nobs"].unique().tolist() == [len(y)]
    for p in range(4):
        cols = [0, *range(1, p + 1), 4, 5]
        llf, rss = ols_loglik(y, x[:, cols])
        assert res.table.loc[p, "llf"] == pytest.approx(llf)
        if p:
            _, rss0 = ols_loglik(y, x[:, [0, *range(1, p), 4, 5]])
            f = (rss0 - rss) / (rss / (len(y) - len(cols)))
            assert res.table.loc[p, "f"] == pytest.approx(f)
            assert res.table.loc[p, "p_f"] == pytest.approx(stats.f.sf(f, 1, len(y) - len(cols)))


def test_selects_order_one_for_ar1_with_action_effect():
    rng = np.random.default_rng(2)
    s = np.zeros((40, 50))
    a = rng.integers(0, 2, size=(40, 50))
    for t in range(1, 50):
        s[:, t] = 0.6 * s[:, t - 1] + 0.2 * a[:, t - 1] + rng.normal(0, 0.05, 40)
    res = arx_order_test(s, actions=a, max_lag=3)
    assert res.selected["bic"] == 1
    assert res.models[1].params[-1] == pytest.approx(0.2, abs=0.02)


def test_bad_input():
    with pytest.raises(ValueError, match="needs numeric states"):
        arx_order_test(["a", "b", "a", "b"], max_lag=1)
    with pytest.raises(ValueError, match="too few targets"):
        arx_order_test([0.1, 0.2, 0.3], max_lag=2)
    with pytest.raises(ValueError, match="max_lag must be a non-negative integer"):
        arx_order_test([0.1, 0.2, 0.3], max_lag=-1)


def _arms_with_own_levels(n_arms=12, n=30, seed=3):
    """Arms with their own level and AR(1) dynamics: a pooled lag-2 can look significant."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n_arms):
        level, phi = rng.normal(0, 1), rng.uniform(0.2, 0.9)
        x = level
        for t in range(n):
            x = level + phi * (x - level) + rng.normal(0, 0.3)
            s = np.nan if (i == 4 and t == 11) else x
            rows.append({"arm": f"u{i}", "t": t, "s": s, "a": int(rng.random() < 0.5)})
    return pd.DataFrame(rows)


def test_cluster_robust_tests_equal_statsmodels_formula_fits():
    df = _arms_with_own_levels()
    panel = Panel.from_frame(df, arm="arm", time="t", state="s", action="a")
    res = arx_order_test(panel, max_lag=3)
    assert res.cov_type == "cluster" and res.n_clusters == 12
    # independent reference: lags by groupby-shift, statsmodels formulas, cluster by arm
    d = df.sort_values(["arm", "t"]).copy()
    for j in range(1, 4):
        d[f"l{j}"] = d.groupby("arm")["s"].shift(j)
    d["a1"] = d.groupby("arm")["a"].shift(1)
    d = d[d["t"] >= 3].dropna(subset=["s", "l1", "l2", "l3", "a1"])
    assert res.table["nobs"].unique().tolist() == [len(d)]
    for p in range(1, 4):
        formula = "s ~ " + " + ".join([f"l{j}" for j in range(1, p + 1)] + ["a1"])
        fit = smf.ols(formula, d).fit(cov_type="cluster",
                                      cov_kwds={"groups": pd.factorize(d["arm"])[0]},
                                      use_t=True)
        t = fit.tvalues[f"l{p}"]
        assert res.table.loc[p, "f"] == pytest.approx(t**2, rel=1e-9)
        assert res.table.loc[p, "p_f"] == pytest.approx(fit.pvalues[f"l{p}"], rel=1e-9)
        assert res.models[p].bse[p] == pytest.approx(fit.bse[f"l{p}"], rel=1e-9)
    plain = arx_order_test(panel, max_lag=3, cov_type="nonrobust")
    assert plain.cov_type == "nonrobust"
    assert plain.table["llf"].tolist() == pytest.approx(res.table["llf"].tolist())


def test_one_arm_defaults_to_ordinary_standard_errors():
    x = np.cumsum(np.random.default_rng(0).normal(size=80)) * 0.1
    assert arx_order_test(x, max_lag=2).cov_type == "nonrobust"
    with pytest.raises(ValueError, match="cov_type='cluster' needs targets from at least two"):
        arx_order_test(x, max_lag=2, cov_type="cluster")
    with pytest.raises(ValueError, match="cov_type must be 'auto', 'cluster' or 'nonrobust'"):
        arx_order_test(x, max_lag=2, cov_type="HC3")


def test_summary_and_frame():
    rng = np.random.default_rng(2)
    s = np.zeros((20, 30))
    for t in range(1, 30):
        s[:, t] = 0.6 * s[:, t - 1] + rng.normal(0, 0.05, 20)
    res = arx_order_test(s, max_lag=2)
    assert res.to_frame() is res.table
    assert res.to_frame().columns.tolist() == ["nobs", "n_params", "llf", "aic", "bic", "r2",
                                               "f", "p_f", "lr", "p_lr"]
    text = res.summary()
    lines = text.splitlines()
    assert lines[0] == ("ARX order test: nested autoregressions of lags 0..2 on "
                        f"{res.table['nobs'].iloc[0]} targets")
    assert lines[1] == "F tests: cluster-robust by arm (20 arms)"
    assert lines[-1] == (f"selected lag: aic {res.selected['aic']}, bic "
                         f"{res.selected['bic']}, test {res.selected['test']}")
    fit = [line.split() for line in lines if line.startswith("  2       3")][0]
    assert fit[2] == f"{res.table.loc[2, 'llf']:.1f}"
    tests = [line.split() for line in lines if line.startswith("  2  ")][-1]
    assert tests[2] == f"{res.table.loc[2, 'r2']:.4f}"
    assert tests[4] == f"{res.table.loc[2, 'p_f']:.4f}"
    one = arx_order_test(s[:1], max_lag=1)
    assert "F tests: ordinary OLS standard errors" in one.summary()
