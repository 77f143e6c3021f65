import numpy as np
import pytest

from forecast import ARXForecaster, GBMForecaster, KNNForecaster
from markovtest import as_panel
from policy import (
    ControlPolicy,
    MyopicPolicy,
    RandomPolicy,
    RoundRobinPolicy,
    TARIPolicy,
    WhittlePolicy,
    make_agents,
    make_policy,
    select_top,
    simulate,
    simulate_agents,
    tari_index,
    whittle_index,
)
from policy.synthetic.agents import FEATURES

from ..oracles import algorithm1


@pytest.fixture(scope="module")
def training():
    return simulate_agents(make_agents(240, random_state=0), random_state=0)


@pytest.mark.parametrize("model", [ARXForecaster(features=FEATURES),
                                   KNNForecaster(history=5, features=FEATURES),
                                   GBMForecaster(history=3, max_iter=30, step_index=True)])
def test_batched_tari_equals_literal_algorithm_1(model, training):
    f = model.fit(training)
    now = simulate_agents(make_agents(25, random_state=4), n_steps=12, random_state=4)
    res = tari_index(f, now, threshold=0.25, horizon=15)
    u, v = algorithm1(f, now, 0.25, 15)
    np.testing.assert_array_equal(res.u, u)
    np.testing.assert_array_equal(res.v, v)
    np.testing.assert_array_equal(res.index, u / v)
    assert res.u.max() <= 16 and res.v.min() >= 1


def test_select_top_ties_at_random_and_seeded():
    idx = np.array([2.0, 1.0, 2.0, 2.0, 0.5])
    picks = {tuple(select_top(idx, 2, np.random.default_rng(s)).tolist()) for s in range(40)}
    assert all(set(p) <= {0, 2, 3} for p in picks) and len(picks) > 1
    a = select_top(idx, 3, np.random.default_rng(9))
    b = select_top(idx, 3, np.random.default_rng(9))
    assert a.tolist() == b.tolist()
    eligible = np.array([False, True, True, True, True])
    assert 0 not in select_top(idx, 4, np.random.default_rng(0), eligible).tolist()
    assert len(select_top(idx, 5, np.random.default_rng(0), eligible)) == 4


@pytest.mark.parametrize(("budget", "match"), [(-1, "budget must be >= 0"),
                                               (6, r"budget \(6\) is larger than the population"),
                                               (1.5, "budget must be an integer")])
def test_budget_errors(budget, match):
    with pytest.raises(ValueError, match=match):
        select_top(np.zeros(5), budget, np.random.default_rng(0))
    with pytest.raises(ValueError, match=match):
        RandomPolicy().choose(as_panel([[0.5]] * 5), budget, np.random.default_rng(0))


def test_cooldown_blocks_recent_calls(training):
    pol = TARIPolicy(ARXForecaster(), cooldown=3, horizon=10).fit(training)
    now = simulate_agents(make_agents(10, random_state=2), n_steps=10, random_state=2)
    now.actions[:, -4:] = 0
    now.actions[[1, 4], -3] = 1            # called two steps ago
    chosen = pol.choose(now, 8, np.random.default_rng(0))
    assert not {1, 4} & set(chosen.tolist()) and len(chosen) == 8


def test_simple_baselines():
    p = as_panel([[0.5]] * 6)
    rng = np.random.default_rng(0)
    rr = RoundRobinPolicy()
    seen = np.concatenate([rr.choose(p, 4, rng) for _ in range(3)])
    assert np.bincount(seen, minlength=6).tolist() == [2] * 6
    assert len(set(RandomPolicy().choose(p, 4, rng).tolist())) == 4
    assert ControlPolicy().choose(p, 4, rng).size == 0
    with pytest.raises(ValueError, match="unknown policy 'best'"):
        make_policy("best")


def test_myopic_picks_the_largest_one_step_gain(training):
    f = ARXForecaster().fit(training)
    pol = MyopicPolicy(f, refit=False)
    now = simulate_agents(make_agents(12, random_state=3), n_steps=10, random_state=3)
    chosen = pol.choose(now, 3, np.random.default_rng(0))
    from forecast import start_windows

    h = start_windows(f, now)
    gain = [f.predict_next(f.layout_.assemble(h.states, h.actions, np.full(12, a), h.features,
                                              h.step)) for a in (1.0, 0.0)]
    assert set(chosen.tolist()) == set(np.argsort(-(gain[0] - gain[1]))[:3].tolist())


@pytest.mark.parametrize(("bins", "history"), [(None, 1), (5, 1), (None, 3)])
def test_whittle_policy_model(bins, history, training):
    pol = WhittlePolicy(bins=bins, order=history, features=FEATURES).fit(training)
    k = 2 if bins is None else bins
    n = k**history
    P = pol.transitions_
    assert P.shape == (3, 2, n, n)
    np.testing.assert_allclose(P.sum(axis=3), 1.0)
    # shift register: from state e only states (e * k + x) % n are reachable
    for e in range(n):
        reach = set(np.flatnonzero(P[0, 0, e]).tolist())
        assert reach <= {(e * k + x) % n for x in range(k)}
    res = whittle_index(P, pol.rewards_, discount=0.95)
    np.testing.assert_allclose(pol.indices_, res.indices)
    now = simulate_agents(make_agents(9, random_state=5), n_steps=8, random_state=5)
    assert len(pol.choose(now, 3, np.random.default_rng(0))) == 3


@pytest.mark.slow
def test_compare_policies_is_reproducible():
    kw = {"n_arms": 12, "budget": 2, "horizon": 6, "runs": 2, "n_train": 120, "random_state": 3}
    a = simulate(["tari", "round-robin", "control"], **kw)
    b = simulate(["tari", "round-robin", "control"], **kw)
    for name in a.engagement:
        np.testing.assert_array_equal(a.engagement[name], b.engagement[name])
    imp = a.improvement()
    assert list(imp.index) == ["round-robin", "control"]
    assert {"mean", "ci_low", "ci_high", "max"} <= set(imp.columns)
    with pytest.raises(ValueError, match=r"budget \(20\) is larger than the population"):
        simulate(["control"], n_arms=12, budget=20)


def test_tari_index_bad_input(training):
    f = ARXForecaster().fit(training)
    now = simulate_agents(make_agents(3, random_state=1), n_steps=10, random_state=1)
    with pytest.raises(ValueError, match="horizon must be a positive integer; got 0"):
        tari_index(f, now, horizon=0)
    with pytest.raises(ValueError, match=r"threshold must be in \[0, 1\]"):
        tari_index(f, now, threshold=25)
    with pytest.raises(ValueError, match="not fitted"):
        tari_index(ARXForecaster(), now)


def test_index_summary_and_frame(training):
    f = ARXForecaster(features=FEATURES).fit(training)
    now = simulate_agents(make_agents(12, random_state=4), n_steps=12, random_state=4)
    res = tari_index(f, now, threshold=0.25, horizon=15)
    frame = res.to_frame()
    assert frame.columns.tolist() == ["u", "v", "index"] and frame.index.name == "arm"
    np.testing.assert_array_equal(frame.index, res.arms)
    np.testing.assert_array_equal(frame["u"], res.u)
    np.testing.assert_array_equal(frame["v"], res.v)
    np.testing.assert_array_equal(frame["index"], res.index)
    text = res.summary(max_rows=3)
    lines = text.splitlines()
    assert lines[0].startswith("TARI index of 12 arms")
    best = int(np.argmax(res.index))     # the first of the largest, as the stable sort keeps
    row = lines[4].split()
    assert row[:3] == [str(res.arms[best]), str(res.u[best]), str(res.v[best])]
    assert float(row[3]) == pytest.approx(round(res.index[best], 4))
    assert lines[-1] == "... and 9 more arm(s)"
    assert len(lines) == 2 + 2 + 3 + 1
