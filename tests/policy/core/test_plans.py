import numpy as np
import pytest

from forecast import ARXForecaster, GBMForecaster, KNNForecaster
from policy import (
    SyntheticConfig,
    TARIOraclePolicy,
    make_agents,
    make_policy,
    simulate,
    simulate_agents,
    tari_index,
)
from policy.core.plan_policy import PlanOraclePolicy, PlanPolicy
from policy.core.plans import (
    PlanSet,
    oracle_plan_values,
    plan_index,
    plan_values,
    price_index,
)
from policy.synthetic.agents import FEATURES

from ..oracles import plan_rollouts


@pytest.fixture(scope="module")
def training():
    return simulate_agents(make_agents(240, random_state=0), random_state=0)


def test_plan_set_actions_by_hand():
    plans = PlanSet(max_wait=2, max_calls=3, gap=2)
    assert len(plans) == 10
    acts = plans.actions(7)
    # (d, m) = (1, 3): calls at 1, 3, 5; (2, 3): at 2, 4, 6; never: none
    np.testing.assert_array_equal(acts[0], np.zeros(7))
    np.testing.assert_array_equal(np.flatnonzero(acts[6]), [1, 3, 5])
    np.testing.assert_array_equal(np.flatnonzero(acts[9]), [2, 4, 6])
    # calls past the horizon are not made
    assert PlanSet(max_wait=1, max_calls=3).actions(2)[6].tolist() == [0, 1]


@pytest.mark.parametrize("model", [ARXForecaster(features=FEATURES),
                                   KNNForecaster(history=5, features=FEATURES),
                                   GBMForecaster(history=3, max_iter=30, step_index=True)])
def test_plan_values_equal_one_arm_at_a_time(model, training):
    f = model.fit(training)
    now = simulate_agents(make_agents(12, SyntheticConfig.test(), random_state=4), n_steps=12,
                          random_state=4)
    plans = PlanSet(max_wait=1, max_calls=3)
    H = 15
    passage, engaged = plan_rollouts(f, now, list(plans.actions(H)), 0.25, H)
    np.testing.assert_array_equal(plan_values(f, now, plans, 0.25, H, "passage"), passage)
    np.testing.assert_array_equal(plan_values(f, now, plans, 0.25, H, "engaged"), engaged)
    assert (engaged[:, 1:] != engaged[:, :1]).any()     # the plans do change the forecasts


def test_engaged_values_in_blocks_equal_one_batch(training, monkeypatch):
    import policy.core.plans as plans_module

    f = ARXForecaster().fit(training)
    now = simulate_agents(make_agents(30, random_state=5), n_steps=10, random_state=5)
    plans = PlanSet(max_calls=3)
    whole = plan_values(f, now, plans, 0.25, 20, "engaged")
    monkeypatch.setattr(plans_module, "CHUNK", 9)      # 2 arms x 4 plans a block
    np.testing.assert_array_equal(plan_values(f, now, plans, 0.25, 20, "engaged"), whole)


def test_once_is_tari(training):
    f = ARXForecaster(features=FEATURES).fit(training)
    now = simulate_agents(make_agents(20, random_state=6), n_steps=10, random_state=6)
    res = tari_index(f, now, 0.25, 30)
    E = plan_values(f, now, PlanSet(), 0.25, 30)
    np.testing.assert_array_equal(plan_index(E, PlanSet(), "once"), res.index)
    np.testing.assert_array_equal(plan_index(E, PlanSet(), "gain"), res.u - res.v)


def _by_hand(agents, left, states, acts, threshold):
    """Step one agent at a time through one action sequence."""
    rng = np.random.default_rng(0)
    s, lf = np.array([states]), np.array([left])
    engaged, first = 0, len(acts) + 1
    for j, a in enumerate(acts):
        s, lf = agents.step(s, np.array([a], dtype=np.int8), lf, rng)
        if agents.types[0] == "random":
            s = np.array([0.5])
        if s[0] < threshold and first > len(acts):
            first = j + 1
        engaged += s[0] >= threshold
    return first, engaged


def test_oracle_values_equal_stepping_the_agents_by_hand():
    agents = make_agents(9, SyntheticConfig.test(), random_state=3)
    rng = np.random.default_rng(1)
    states = rng.uniform(0, 1, 9)
    left = np.array([0, 0, 0, 4, 0, 0, 0, 0, 0])     # agent 3 holds a habit
    plans = PlanSet(max_wait=2, max_calls=4)
    H = 25
    got = {v: oracle_plan_values(agents, left, states, plans, 0.25, H, v)
           for v in ("passage", "engaged")}
    for i in range(9):
        one = agents.take(np.array([i]))
        for p, acts in enumerate(plans.actions(H).astype(np.int8)):
            first, engaged = _by_hand(one, left[i], states[i], acts, 0.25)
            assert got["passage"][i, p] == first
            assert got["engaged"][i, p] == engaged
    assert (got["engaged"][0::3, 4] > got["engaged"][0::3, 1]).any()   # a run of calls pays


def test_oracle_once_is_tari_oracle():
    agents = make_agents(12, SyntheticConfig.test(), random_state=2)
    states = np.random.default_rng(2).uniform(0, 1, 12)
    left = np.zeros(12, dtype=int)
    ref = TARIOraclePolicy(horizon=30)
    ref.bind(agents, left)
    pol = PlanOraclePolicy(form="once", value="passage", max_calls=1, horizon=30)
    pol.bind(agents, left)
    np.testing.assert_array_equal(pol.index(states), ref.index(states).index)


def _margin(E, d, m, prices):
    """Best plan calling now less the best plan not calling now, at each price."""
    net = E[None, :] - prices[:, None] * m[None, :]
    now = (d == 0) & (m > 0)
    return net[:, now].max(axis=1) - net[:, ~now].max(axis=1)


def test_price_index_equals_a_search_over_a_price_grid():
    rng = np.random.default_rng(7)
    plans = PlanSet(max_wait=2, max_calls=3)
    d, m = plans.waits, plans.calls
    E = rng.integers(0, 25, (60, len(plans))).astype(float)
    E[:20, 0] = 0          # some arms gain from every plan
    got = price_index(E, d, m)
    grid = np.arange(-60 * 60, 60 * 60 + 1) / 60     # every crossing is a multiple of 1/6
    for i in range(len(E)):
        ok = grid[_margin(E[i], d, m, grid) >= 0]
        if not ok.size:
            assert got[i] == -np.inf
        else:
            assert got[i] == pytest.approx(ok.max(), abs=1e-9)
    assert np.isfinite(got).sum() > 30 and (got == -np.inf).any()


def test_repeat_and_wait_by_hand():
    plans = PlanSet(max_wait=1, max_calls=2)          # never, (0,1), (0,2), (1,1), (1,2)
    E = np.array([[2.0, 5.0, 12.0, 4.0, 15.0]])
    assert plan_index(E, plans, "repeat").tolist() == [5.0]            # (12 - 2) / 2
    assert plan_index(E, plans, "wait").tolist() == [5.0 - 6.5]        # later: (15 - 2) / 2
    # no plan waiting: the price is the best gain per call of a run starting now
    E0 = np.array([[2.0, 5.0, 12.0], [1.0, 9.0, 10.0]])
    np.testing.assert_array_equal(price_index(E0, PlanSet(max_calls=2).waits,
                                              PlanSet(max_calls=2).calls),
                                  plan_index(E0, PlanSet(max_calls=2), "repeat"))


def test_plan_policy_in_the_simulation_and_by_name():
    res = simulate(["tari-plan", "tari-plan-oracle", "control"], n_arms=30, budget=3,
                   horizon=8, runs=2, n_train=300, forecaster="arx")
    assert list(res.engagement) == ["TARI-plan", "TARI-plan-oracle", "control"]
    pol = make_policy("tari-plan", "arx", plan_form="repeat", plan_value="passage",
                      max_calls=3, cooldown=2)
    assert isinstance(pol, PlanPolicy) and pol.plans_.gap == 3 and pol.form == "repeat"


def test_plan_policy_respects_the_cooldown(training):
    pol = PlanPolicy(ARXForecaster(), cooldown=3, horizon=10).fit(training)
    now = simulate_agents(make_agents(6, random_state=1), n_steps=10, random_state=1)
    acts = now.actions.copy()
    acts[:, -3:] = 0
    acts[:3, -2] = 1
    from markovtest import Panel

    now = Panel(now.states, acts, features=now.features)
    chosen = pol.choose(now, 3, np.random.default_rng(0))
    assert sorted(chosen.tolist()) == [3, 4, 5]


@pytest.mark.parametrize("kwargs, match", [
    ({"form": "best"}, "form must be one of"),
    ({"value": "steps"}, "value must be 'passage' or 'engaged'"),
    ({"form": "once", "value": "engaged"}, "form 'once'"),
    ({"form": "wait", "max_wait": 0}, "form 'wait' needs max_wait >= 1"),
    ({"max_calls": 0}, "max_calls must be an integer >= 1"),
    ({"max_wait": -1}, "max_wait must be an integer >= 0"),
    ({"max_calls": True}, "max_calls must be an integer"),
])
def test_bad_plans(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PlanPolicy(ARXForecaster(), **kwargs)
    with pytest.raises(ValueError, match=match):
        PlanOraclePolicy(**kwargs)


def test_bad_values_and_unbound_oracle(training):
    with pytest.raises(ValueError, match=r"values must have shape \(n_arms, 5\)"):
        plan_index(np.zeros((3, 4)), PlanSet(max_calls=4), "repeat")
    with pytest.raises(ValueError, match="some that call now and some that do not"):
        price_index(np.zeros((2, 2)), np.array([0, 0]), np.array([1, 2]))
    with pytest.raises(ValueError, match="needs the true simulator"):
        PlanOraclePolicy().index(np.zeros(3))
    f = ARXForecaster().fit(training)
    now = simulate_agents(make_agents(3, random_state=1), n_steps=10, random_state=1)
    with pytest.raises(ValueError, match="threshold must be in"):
        plan_values(f, now, PlanSet(), threshold=2.0)
    with pytest.raises(ValueError, match="horizon must be a positive integer"):
        plan_values(f, now, PlanSet(), horizon=0)


def test_price_form_puts_arms_that_should_wait_after_the_rest():
    rng = np.random.default_rng(8)
    plans = PlanSet(max_wait=1, max_calls=3)
    E = rng.integers(0, 20, (200, len(plans))).astype(float)
    price = price_index(E, plans.waits, plans.calls)
    got = plan_index(E, plans, "price")
    pos = price > 0
    assert pos.any() and (~pos).any()
    np.testing.assert_array_equal(got[pos], price[pos])
    assert got[~pos].max() < 0 <= got[pos].min()
    # among the rest, a larger gain of one call now ranks higher
    gain = np.maximum(E[~pos, 1] - E[~pos, 0], 0)
    order = np.argsort(gain, kind="stable")
    assert (np.diff(got[~pos][order]) >= 0).all()
    np.testing.assert_array_equal(plan_index(E, plans, "strict-price"), price)


def test_score_arms_with_a_plan_is_the_plan_policy_index(training):
    from policy import score_arms

    f = ARXForecaster().fit(training)
    now = simulate_agents(make_agents(15, SyntheticConfig.test(), random_state=9), n_steps=10,
                          random_state=9)
    spec = {"form": "price", "max_calls": 3}
    scores = score_arms(f, now, horizon=20, plan=spec)
    pol = PlanPolicy(f, max_calls=3, horizon=20, refit=False)
    np.testing.assert_array_equal(scores["tari_index"].to_numpy(), pol.index(now))
    E = plan_values(f, now, pol.plans_, 0.25, 20, "engaged")
    np.testing.assert_array_equal(scores["steps_if_called"].to_numpy(int), E[:, 1])
    np.testing.assert_array_equal(scores["steps_if_not"].to_numpy(int), E[:, 0])


@pytest.mark.parametrize("kw, word", [({"max_calls": 1_000_000}, "max_calls=1000000"),
                                      ({"max_calls": 11}, "max_calls=11"),
                                      ({"max_wait": 10}, "max_wait=10")])
def test_plans_longer_than_the_horizon_are_refused_at_once(kw, word):
    from policy.core.plan_policy import check_plan

    args = {"max_wait": 1, "max_calls": 4, **kw}
    with pytest.raises(ValueError, match=word + " is more than"):
        check_plan("price", "engaged", args["max_wait"], args["max_calls"], 0, horizon=10)
    assert len(check_plan("price", "engaged", 9, 10, 0, horizon=10)) == 1 + 10 * 10
