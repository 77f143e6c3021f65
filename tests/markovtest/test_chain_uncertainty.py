"""Intervals, simulation, prediction and the stationary law of a fitted chain.

References: R markovchain 0.9.1 (``reference/chain_uncertainty_reference.R``, values in
``reference/chain_uncertainty_reference.csv``: ``multinomialConfidenceIntervals``, ``mc^3``,
``steadyStates``), statsmodels' Goodman intervals, exact enumeration of small multinomials,
and brute-force twins built on ``brute.counts`` (k-step laws by enumerating paths, the
stationary law by powering the chain on explicit tuples of states).
"""

import itertools
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from statsmodels.stats.proportion import multinomial_proportions_confint

from markovtest import Panel, ReducibleChainWarning, fit_chain
from markovtest.intervals import goodman, sison_glaz

from . import brute

HERE = Path(__file__).parent / "reference"
REF = pd.read_csv(HERE / "chain_uncertainty_reference.csv", dtype={"from": str, "to": str})
TABLES = {  # the count tables the R script defines itself
    "small": (["a", "b", "c"], [[5, 3, 2], [1, 0, 4], [0, 2, 1]]),
    "two": (["a", "b", "c", "d"], [[1, 1, 0, 0], [3, 7, 0, 0], [0, 0, 1, 4], [0, 0, 3, 2]]),
}


def _reference_fit(dataset):
    if dataset in TABLES:  # one arm of two states per transition: exactly these counts
        labels, table = TABLES[dataset]
        arms = [[labels[i], labels[j]] for i, row in enumerate(table)
                for j, n in enumerate(row) for _ in range(n)]
        return fit_chain(arms, order=1)
    return fit_chain(pd.read_csv(HERE / f"{dataset}.csv", dtype=str)["x"].tolist(), order=1)


def _ref(dataset, quantity):
    part = REF[(REF.dataset == dataset) & (REF.quantity == quantity)]
    return part.pivot(index="from", columns="to", values="value")


@pytest.mark.parametrize("dataset", sorted(REF.dataset.unique()))
def test_sison_glaz_equals_r_markovchain(dataset):
    res = _reference_fit(dataset)
    ci = res.conf_int(0.95, method="sison-glaz").astype({"s[t]": str, "s[t+1]": str})
    for side in ("lower", "upper"):
        got = ci.pivot(index="s[t]", columns="s[t+1]", values=side)
        want = _ref(dataset, side).loc[got.index, got.columns]
        np.testing.assert_allclose(got.to_numpy(), want.to_numpy(), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("dataset", sorted(set(REF.dataset[REF.quantity == "step3"])))
def test_three_step_prediction_equals_r_matrix_power(dataset):
    res = _reference_fit(dataset)
    want = _ref(dataset, "step3")
    labels = [str(v) for v in res.counts.labels]
    pred = res.predict([[lab] for lab in res.counts.labels], steps=3).xs(3, level="step")
    np.testing.assert_allclose(pred.to_numpy(), want.loc[labels, labels].to_numpy(),
                               rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("dataset", sorted(set(REF.dataset[REF.quantity == "steady"])))
def test_stationary_distribution_equals_r_steady_states(dataset):
    res = _reference_fit(dataset)
    want = _ref(dataset, "steady")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = res.stationary_distribution()
    assert (len(caught) == 1) == (len(want) > 1)
    assert all(w.category is ReducibleChainWarning for w in caught)
    labels = [str(v) for v in res.counts.labels]
    rows = lambda m: sorted(map(tuple, np.round(m, 10)))  # noqa: E731 - class order is free
    assert rows(got.to_numpy()) == rows(want[labels].to_numpy())


@pytest.mark.parametrize("x", [[5, 3, 2], [56, 72, 73, 59], [0, 2, 1], [9, 1], [40, 1, 0, 3]])
@pytest.mark.parametrize("level", [0.9, 0.95])
def test_goodman_equals_statsmodels(x, level):
    want = multinomial_proportions_confint(x, 1 - level, method="goodman")
    np.testing.assert_allclose(goodman(x, level), want, rtol=1e-12)


def _exact_coverage(n, p, rule):
    """P(all k intervals cover p) under Multinomial(n, p), by enumerating every outcome."""
    p, total = np.asarray(p), 0.0
    for head in itertools.product(range(n + 1), repeat=len(p) - 1):
        if sum(head) <= n:
            x = [*head, n - sum(head)]
            lim = rule(x)
            if np.all((lim[:, 0] <= p) & (p <= lim[:, 1])):
                total += stats.multinomial.pmf(x, n, p)
    return total


@pytest.mark.parametrize(("n", "p", "sg", "gm"), [
    (10, [0.5, 0.3, 0.2], 0.8627, 0.9653),
    (20, [0.5, 0.3, 0.2], 0.8992, 0.9583),
    (40, [0.5, 0.5], None, None),
])
def test_exact_coverage_of_small_multinomials(n, p, sg, gm):
    """Exact coverage: Goodman's at least nominal here, Sison-Glaz's below it at small n
    (the numbers the user guide's table reports)."""
    got_sg, got_gm = _exact_coverage(n, p, sison_glaz), _exact_coverage(n, p, goodman)
    assert got_gm >= 0.95
    if sg is not None:
        assert got_sg == pytest.approx(sg, abs=1e-4)
        assert got_gm == pytest.approx(gm, abs=1e-4)
    else:
        assert got_sg > 0.9


def _brute_probs(seqs, acts, order, mode):
    table = brute.counts(seqs, acts, order, mode)
    return {c: {s: n / sum(row.values()) for s, n in row.items()} for c, row in table.items()}


def _brute_kstep(probs, last, future, order, mode, k, steps):
    """{step: Counter(state -> probability)} by enumerating every path of ``steps`` states;
    ``last`` is the arm's states and actions, ``future[j]`` replaces the last action."""
    out = {s: Counter() for s in range(1, steps + 1)}
    for n in range(1, steps + 1):
        for path in itertools.product(range(k), repeat=n):
            x, a, p = list(last[0]), list(last[1]), 1.0
            for j, s in enumerate(path):
                a[-1] = future[j]
                ctx = brute.context(x + [None], a + [None], len(x), order, mode)
                p *= probs.get(ctx, {}).get(s, 0.0)
                x, a = x + [s], a + [None]
            out[n][path[-1]] += p
    return out


def _panel(seed, n_arms=30, n_steps=25, k=3):
    rng = np.random.default_rng(seed)
    return rng.integers(0, k, (n_arms, n_steps)), rng.integers(0, 2, (n_arms, n_steps))


@pytest.mark.parametrize(("order", "mode"), [(0, "current"), (1, "none"), (2, "none"),
                                             (2, "current"), (2, "history"), (1, "history")])
def test_predict_equals_enumeration_of_paths(order, mode):
    x, a = _panel(1)
    res = fit_chain(x, order=order, actions=a, action_context=mode)
    probs = _brute_probs(x.tolist(), a.tolist(), order, mode)
    steps, arms = 3, [0, 5, 7]
    future = np.random.default_rng(2).integers(0, 2, (len(arms), steps))
    acts = None if mode == "none" else future
    got = res.predict(Panel(x[arms], a[arms]), steps=steps, actions=acts)
    for r, i in enumerate(arms):
        want = _brute_kstep(probs, (x[i].tolist(), a[i].tolist()), future[r], order, mode, 3,
                            steps)
        for s in range(1, steps + 1):
            np.testing.assert_allclose(got.loc[(r, s)].to_numpy(),
                                       [want[s][j] for j in range(3)], atol=1e-12)


def _brute_stationary(seqs, order, k):
    """Marginal of the most recent state under the chain on explicit h-tuples, powered."""
    probs = _brute_probs(seqs, None, order, "none")
    tuples = list(itertools.product(range(k), repeat=order))
    pos = {t: i for i, t in enumerate(tuples)}
    m = np.zeros((len(tuples), len(tuples)))
    for t in tuples:
        for s, p in probs.get(t, {}).items():
            m[pos[t], pos[t[1:] + (s,)]] = p
    pi = np.linalg.matrix_power(m, 2000)[0]
    return [sum(pi[pos[t]] for t in tuples if t[-1] == s) for s in range(k)]


@pytest.mark.parametrize("order", [1, 2, 3])
def test_stationary_distribution_equals_powered_tuple_chain(order):
    x, _ = _panel(3, n_arms=40, n_steps=40)
    got = fit_chain(x, order=order).stationary_distribution()
    assert got.shape == (1, 3)
    np.testing.assert_allclose(got.iloc[0].to_numpy(), _brute_stationary(x.tolist(), order, 3),
                               atol=1e-9)


def test_stationary_distribution_with_a_fixed_action():
    x, a = _panel(4)
    res = fit_chain(x, order=1, actions=a)
    for action in (0, 1):
        p = res.params.xs(action, level="a[t]").to_numpy()
        pi = res.stationary_distribution(action=action).iloc[0].to_numpy()
        np.testing.assert_allclose(pi @ p, pi, atol=1e-12)
    with pytest.raises(ValueError, match=r"action_context='current'\): give action, 0 or 1$"):
        res.stationary_distribution()
    with pytest.raises(ValueError, match="action was given but the chain has no action"):
        fit_chain(x, order=1).stationary_distribution(action=1)


def _boot_by_hand(x, n_boot, seed, k):
    """Order-1 probabilities (n_boot, context, next) of arms resampled by hand with the
    generator's draws in the package's order (NaN where a replicate lacks the context)."""
    rng, out = np.random.default_rng(seed), np.full((n_boot, k, k), np.nan)
    for b in range(n_boot):
        table = brute.counts(x[rng.integers(0, len(x), len(x))].tolist(), None, 1)
        for (c,), row in table.items():
            out[b, c] = [row[j] / sum(row.values()) for j in range(k)]
    return out


def test_bootstrap_of_two_states_equals_resampling_arms_by_hand():
    """For two states the joint widening never applies: percentile intervals of the
    refitted probabilities, the replicates drawn with the same generator."""
    x, _ = _panel(5, k=2)
    got = fit_chain(x, order=1).conf_int(0.9, method="bootstrap", n_boot=200, random_state=7)
    low, up = np.quantile(_boot_by_hand(x, 200, 7, 2)[:, :, 1], [0.05, 0.95], axis=0)
    row = got[got["s[t+1]"] == 1]
    np.testing.assert_allclose(row["lower"], low, atol=1e-12)
    np.testing.assert_allclose(row["upper"], up, atol=1e-12)
    assert (got["n_boot"] == 200).all()


def test_bootstrap_intervals_are_simultaneous_over_the_next_states():
    """Four states: 90 % of the replicates inside all four intervals of a context, which
    are at least the pointwise 90 % percentile intervals (wider where those fall short)."""
    x, _ = _panel(6, n_arms=12, k=4)
    ci = fit_chain(x, order=1).conf_int(0.9, method="bootstrap", n_boot=300, random_state=2)
    boot = _boot_by_hand(x, 300, 2, 4)
    low, up = ci["lower"].to_numpy().reshape(4, 4), ci["upper"].to_numpy().reshape(4, 4)
    widened = 0
    for c in range(4):
        rep = boot[:, c][~np.isnan(boot[:, c, 0])]
        assert np.mean(np.all((rep >= low[c]) & (rep <= up[c]), axis=1)) >= 0.9
        p_low, p_up = np.quantile(rep, [0.05, 0.95], axis=0)
        assert np.all(low[c] <= p_low + 1e-12) and np.all(up[c] >= p_up - 1e-12)
        widened += np.any(up[c] - low[c] > p_up - p_low + 1e-9)
    assert widened > 0  # pointwise 90 % intervals cover fewer than 90 % jointly


def test_conf_int_layout_with_actions_and_a_rare_context():
    x, a = _panel(7)
    res = fit_chain(x, order=2, actions=a, action_context="history")
    ci = res.conf_int()
    assert list(ci.columns) == ["s[t-1]", "s[t]", "a[t-1]", "a[t]", "s[t+1]", "n", "count",
                                "estimate", "lower", "upper"]
    assert len(ci) == len(res.params) * 3
    np.testing.assert_allclose(ci["estimate"], res.params.to_numpy().ravel())
    assert ci.attrs == {"level": 0.95, "method": "goodman"}


def test_order_zero_chain():
    res = fit_chain([[0, 1, 1, 2], [1, 1, 0]], order=0)
    ci = res.conf_int()
    assert ci["context"].tolist() == ["(none)"] * 3 and ci["n"].tolist() == [7] * 3
    np.testing.assert_allclose(ci[["lower", "upper"]], goodman([2, 4, 1]))
    assert "(none)" in res.summary(level=0.95)
    np.testing.assert_allclose(res.stationary_distribution().iloc[0], [2 / 7, 4 / 7, 1 / 7])
    pred = res.predict([[2], [0, 1]], steps=2)
    np.testing.assert_allclose(pred.to_numpy(), [[2 / 7, 4 / 7, 1 / 7]] * 4)
    assert res.simulate(3, 4).n_steps == 4


def test_summary_and_to_frame_show_the_intervals():
    res = fit_chain([[0, 1, 1, 0, 1, 1, 0, 1], [1, 1, 0, 0, 1, 0]], order=1)
    ci = res.conf_int(0.9)
    text = res.summary(level=0.9)
    first = ci.iloc[0]
    assert f"{first.estimate:.2f} [{first.lower:.2f}, {first.upper:.2f}]" in text
    assert "[90% goodman intervals]" in text
    wide = res.to_frame(level=0.9)
    assert wide.loc[0, (1, "upper")] == ci.iloc[1]["upper"]
    assert res.to_frame().equals(res.params)


def test_simulated_panel_has_the_fitted_transition_law():
    x, a = _panel(8)
    res = fit_chain(x, order=1, actions=a)
    sim = res.simulate(400, 60, random_state=1, actions=np.tile([0, 1], (400, 30)))
    assert isinstance(sim, Panel) and sim.categories == (0, 1, 2)
    refit = fit_chain(sim, order=1)  # actions come with the panel
    for ctx in res.params.index:
        n = refit.counts.table.loc[ctx].to_numpy()
        p = res.params.loc[ctx].to_numpy()
        assert stats.chisquare(n, n.sum() * p).pvalue > 1e-3
    frame = sim.to_frame()
    assert list(frame.columns) == ["arm", "time", "state", "action"] and len(frame) == 24000


def test_simulate_initial_states():
    res = fit_chain([[0, 1, 2, 2, 1], [2, 2, 1, 0, 1]], order=2)
    firsts = {(0, 1), (2, 2)}  # the first context of each arm
    sim = res.simulate(50, 3, random_state=3)
    assert {tuple(r) for r in sim.states[:, :2].astype(int).tolist()} == firsts
    fixed = res.simulate(3, 3, initial=[2, 2])
    assert fixed.states[:, :2].tolist() == [[2, 2]] * 3
    assert res.simulate(4, 3).states.tolist() == res.simulate(4, 3).states.tolist()
    with pytest.raises(ValueError, match="initial holds 7, not a state of the chain"):
        res.simulate(2, 4, initial=[7, 1])
    with pytest.raises(ValueError, match=r"initial must be 'empirical', 2 states"):
        res.simulate(2, 4, initial=[1])


def test_unseen_context_is_an_error_naming_it():
    res = fit_chain([0, 0, 1, 0, 0, 1, 2], order=1)  # 2 is never left
    with pytest.raises(ValueError, match=r"reaches the context \(s\[t\]=2\) at step \d+ of "
                                         r"simulated arm \d.*never occurs"):
        res.simulate(20, 30)
    with pytest.raises(ValueError, match=r"context \(s\[t\]=2\) from arm 0 at step 2"):
        res.predict([[1]], steps=2)
    res.predict([[0]], steps=1)  # 0 goes to 0 or 1 only: fine
    with pytest.raises(ValueError, match=r"context \(s\[t\]=2\)"):
        res.stationary_distribution()


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"level": 1.5}, r"level must be a confidence level in \(0, 1\); got 1.5"),
    ({"method": "wald"}, "method must be one of 'goodman', 'sison-glaz', 'bootstrap'"),
    ({"method": "bootstrap", "n_boot": 0}, "n_boot must be a positive integer"),
])
def test_conf_int_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        fit_chain([0, 1, 1, 0], order=1).conf_int(**kwargs)


def test_action_errors():
    x, a = _panel(9)
    plain, acting = fit_chain(x, order=1), fit_chain(x, order=1, actions=a)
    with pytest.raises(ValueError, match="actions was given but the chain has no action"):
        plain.simulate(2, 5, actions=1)
    with pytest.raises(ValueError, match=r"action_context='current'\): give actions"):
        acting.predict(x[:2])
    with pytest.raises(ValueError, match=r"shape \(2, 3\); got shape \(2, 2\)"):
        acting.predict(x[:2], steps=3, actions=[[0, 1], [1, 1]])
    with pytest.raises(ValueError, match="actions must be 0 or 1"):
        acting.simulate(2, 5, actions=2)
    with pytest.raises(ValueError, match="steps must be a positive integer"):
        plain.predict(x[:2], steps=0)
    with pytest.raises(ValueError, match="n_steps more than the order"):
        plain.simulate(2, 1)
    with pytest.raises(ValueError, match="order-0 chain with an action context"):
        fit_chain(x, order=0, actions=a).simulate(2, 3, actions=0)


def test_predict_needs_the_last_states_and_known_labels():
    res = fit_chain([["a", "b", "b", "a"]], order=2)
    with pytest.raises(ValueError, match="arm 1 has no 2 consecutive observed states"):
        res.predict([["a", "b"], ["a", None, "b"]])
    with pytest.raises(ValueError, match="data holds 'z', not a state of the chain"):
        res.predict([["a", "z"]])
    history = fit_chain([[0, 1, 1, 0, 1]], order=2, actions=[[0, 1, 0, 1, 1]],
                        action_context="history")
    with pytest.raises(ValueError, match="lack an action of the 1 before its last"):
        history.predict([[0, 1]], actions=[[1]])
