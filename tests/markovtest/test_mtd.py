"""fit_mtd and mtd_table against brute-force references: a direct maximisation by scipy
over the simplex parameters, the likelihood evaluated target by target from the raw
sequences, and the order-1 chain."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.special import log_softmax

from markovtest import fit_chain, fit_mtd, mtd_table, select_order
from markovtest.exceptions import ConvergenceWarning

from .brute import window_ok


def simulate_mtd(lambdas, q, n_steps, rng, n_arms=1):
    """MTD trajectories: lag g speaks with probability lambdas[g-1], then Q_g's row."""
    q = np.asarray(q)
    q = np.broadcast_to(q, (len(lambdas), *q.shape[-2:]))
    h, k = len(lambdas), q.shape[-1]
    arms = []
    for _ in range(n_arms):
        x = list(rng.integers(0, k, size=h))
        for _ in range(n_steps - h):
            g = rng.choice(h, p=lambdas)
            x.append(int(rng.choice(k, p=q[g, x[-1 - g]])))
        arms.append(x)
    return arms


def targets(seqs, order, start):
    """(lag states, next) of every target, by a loop over the raw sequences."""
    lags, nxt = [], []
    for x in seqs:
        for t in range(start, len(x)):
            if window_ok(x, None, t, order, "none"):
                lags.append([x[t - g] for g in range(1, order + 1)])
                nxt.append(x[t])
    return np.array(lags), np.array(nxt)


def brute_llf(lags, nxt, lambdas, q):
    probs = sum(lambdas[g] * q[g][lags[:, g], nxt] for g in range(lags.shape[1]))
    return float(np.log(probs).sum())


def brute_fit(lags, nxt, k, tied, n_starts=8, seed=0):
    """Maximise the MTD likelihood by L-BFGS over softmax parameters (several starts)."""
    h = lags.shape[1]
    n_q = (1 if tied else h) * k * k
    rng = np.random.default_rng(seed)

    def unpack(theta):
        lam = np.exp(log_softmax(theta[:h]))
        q = np.exp(log_softmax(theta[h:].reshape(-1, k, k), axis=2))
        return lam, np.broadcast_to(q, (h, k, k))

    best = -np.inf
    for _ in range(n_starts):
        res = minimize(lambda th: -brute_llf(lags, nxt, *unpack(th)),
                       rng.normal(0, 1, h + n_q), method="L-BFGS-B",
                       options={"maxiter": 20000, "maxfun": 200000, "ftol": 1e-15,
                                "gtol": 1e-9})
        best = max(best, -res.fun)
    return best


@pytest.mark.parametrize("kind", ["mtd", "mtdg"])
def test_em_matches_direct_maximisation(kind):
    rng = np.random.default_rng(3)
    q = [[0.7, 0.2, 0.1], [0.2, 0.5, 0.3], [0.3, 0.3, 0.4]]
    seqs = simulate_mtd([0.6, 0.4], q, 150, rng, n_arms=2)
    res = fit_mtd(seqs, order=2, kind=kind, n_starts=5, tol=1e-14, max_iter=100_000)
    lags, nxt = targets(seqs, 2, 2)
    assert res.nobs == len(nxt)
    # the EM's own parameters give its llf when scored target by target
    assert brute_llf(lags, nxt, res.lambdas, res.transitions) == pytest.approx(res.llf, abs=1e-9)
    ref = brute_fit(lags, nxt, 3, tied=kind == "mtd")
    assert abs(res.llf - ref) < 1e-8   # measured: 5e-13 (mtd), 9e-13 (mtdg)
    assert res.lambdas.sum() == pytest.approx(1) and (res.lambdas >= 0).all()
    assert np.allclose(res.transitions.sum(axis=2), 1)


@pytest.mark.parametrize("start", [1, 3])
@pytest.mark.parametrize("kind", ["mtd", "mtdg"])
def test_order_one_is_the_order_one_chain(kind, start):
    seqs = simulate_mtd([1.0], [[0.8, 0.2], [0.4, 0.6]], 60, np.random.default_rng(1), 3)
    res = fit_mtd(seqs, order=1, kind=kind, start=start)
    chain = fit_chain(seqs, order=1, start=start)
    assert res.llf == pytest.approx(chain.llf, abs=1e-10)
    assert res.nobs == chain.nobs
    assert res.n_params == chain.n_params == 2
    assert np.allclose(res.transitions[0], chain.params.to_numpy())


def test_nested_in_the_full_chain_and_mtd_in_mtdg():
    rng = np.random.default_rng(5)
    seqs = simulate_mtd([0.5, 0.3, 0.2], [[0.6, 0.4], [0.3, 0.7]], 80, rng, n_arms=5)
    full = fit_chain(seqs, order=3)
    mtd = fit_mtd(seqs, order=3)
    mtdg = fit_mtd(seqs, order=3, kind="mtdg")
    assert mtd.llf <= mtdg.llf + 1e-6 <= full.llf + 2e-6
    assert (mtd.n_params, mtdg.n_params, full.n_params) == (4, 8, 8)


def test_mtd_table_scores_the_selection_sample_with_gaps():
    rng = np.random.default_rng(7)
    seqs = simulate_mtd([0.5, 0.5], [[0.9, 0.1], [0.2, 0.8]], 40, rng, n_arms=6)
    seqs[0][10] = None   # a gap: the common sample needs max_order observed states
    seqs[3][25] = None
    sel = select_order(seqs, max_order=3, random_state=0)
    tab = mtd_table(sel, n_starts=2)
    assert list(tab.index) == [("chain", h) for h in range(4)] + [
        (k, h) for k in ("mtd", "mtdg") for h in (2, 3)]
    assert (tab["nobs"] == sel.nobs).all()
    assert np.allclose(tab.loc["chain", "bic"], sel.table["bic"])
    lags, nxt = targets(seqs, 3, 3)   # the selection's targets, scored by lags 1..2 only
    assert len(nxt) == sel.nobs
    direct = fit_mtd(seqs, order=2, start=3)
    assert direct.nobs > sel.nobs   # order 2 alone would use targets next to the gaps
    row = tab.loc[("mtd", 2)]
    assert row["llf"] != pytest.approx(direct.llf)
    best = brute_fit(lags[:, :2], nxt, 2, tied=True, n_starts=4)
    assert row["llf"] == pytest.approx(best, abs=1e-5)
    assert tab["best_bic"].sum() == 1


def test_convergence_warning():
    seqs = simulate_mtd([0.5, 0.5], [[0.9, 0.1], [0.2, 0.8]], 200, np.random.default_rng(0))
    with pytest.warns(ConvergenceWarning, match="did not converge in 2 iterations"):
        res = fit_mtd(seqs, order=2, max_iter=2)
    assert not res.converged


def test_summary_repr_and_frame():
    res = fit_mtd([[0, 1, 1, 0, 1, 0, 0, 1, 1, 1]] * 3, order=2, kind="mtdg")
    assert "MTDG model of order 2" in res.summary()
    assert repr(res).startswith("MTDResults(kind='mtdg', order=2")
    frame = res.to_frame()
    assert frame.shape == (4, 3) and list(frame.columns) == ["lambda", 0, 1]


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"order": 0}, "order must be at least 1"),
    ({"order": -1}, "order must be a non-negative integer"),
    ({"kind": "mtdx"}, "kind must be 'mtd' or 'mtdg'; got 'mtdx'"),
    ({"n_starts": 0}, "n_starts must be a positive integer; got 0"),
    ({"max_iter": 1.5}, "max_iter must be a positive integer"),
    ({"tol": 0}, r"tol must be in \(0, 1\); got 0"),
    ({"order": 9}, "no targets"),
])
def test_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        fit_mtd([0, 1, 1, 0, 1], **kwargs)


def test_mtd_table_errors():
    x = [[0, 1, 1, 0, 1, 0, 0]] * 4
    a = [[0, 1, 0, 1, 0, 1, 0]] * 4
    with pytest.raises(ValueError, match="action_context='none'"):
        mtd_table(select_order(x, actions=a, max_order=2, random_state=0))
    with pytest.raises(ValueError, match="must be a result of markovtest.select_order"):
        mtd_table(fit_chain(x, order=1))
    with pytest.raises(ValueError, match="kind must be"):
        mtd_table(select_order(x, max_order=2, random_state=0), kinds=("mtd", "bad"))
