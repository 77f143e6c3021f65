import numpy as np
import pytest
from scipy import stats

from markovtest import arx_order_test, as_panel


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
                         interaction=True)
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
