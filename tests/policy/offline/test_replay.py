import numpy as np
import pytest

from forecast import ARXForecaster, StateScale
from markovtest import Panel, as_panel
from policy import (
    ControlPolicy,
    CriticalRule,
    EvaluationResults,
    Policy,
    evaluate,
    make_agents,
    simulate_agents,
)
from policy.offline.replay import ReplayTrace, check_replayable, replay
from policy.synthetic.agents import FEATURES

from ..oracles import replay_loop

DEV = {1: "fill", 2: "exit"}  # the paper's Method numbers


class Scheduled(Policy):
    """Acts on fixed arms at each step (by arm id), whatever the states."""

    name = "scheduled"

    def __init__(self, schedule):
        self.schedule = schedule

    def choose(self, panel, budget, rng):
        t = panel.n_steps - 1
        want = self.schedule.get(t, set())
        return np.flatnonzero(np.isin(panel.arms, list(want)))[:budget]


@pytest.fixture(scope="module")
def record():
    rng = np.random.default_rng(0)
    n, T = 12, 15
    s = np.clip(0.8 - np.cumsum(rng.random((n, T)) * 0.08, axis=1), 0, 1)
    a = (rng.random((n, T)) < 0.1).astype(int)
    return as_panel(s, actions=a)


@pytest.fixture(scope="module")
def cf(record):
    return ARXForecaster(history=3).fit(record)


@pytest.mark.parametrize("method", [1, 2])
def test_replay_equals_arm_by_arm_loop(record, cf, method):
    rng = np.random.default_rng(1)
    schedule = {t: set(rng.choice(12, 2, replace=False).tolist()) for t in range(15)}
    tr = replay(Scheduled(schedule), record, cf, budget=2, start=4, deviation=DEV[method])
    want_s, want_dev = replay_loop(record, schedule, cf, 4, method)
    np.testing.assert_allclose(tr.states, want_s, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(tr.deviated_at, want_dev)
    steps = np.arange(15)[None, :]
    dev = tr.deviated_at[:, None]
    np.testing.assert_array_equal(tr.modelled, (dev >= 0) & (steps > dev) & ~np.isnan(tr.states))


@pytest.mark.parametrize("method", [1, 2])
def test_replay_with_gaps_equals_arm_by_arm_loop(record, cf, method):
    # gaps after the recorded input: missing states, and missing actions where the state
    # was recorded (the record does not say what was done: not a deviation, modelled)
    rng = np.random.default_rng(5)
    s, a = record.states.copy(), record.actions.copy()
    late = np.arange(15)[None, :] >= 4
    s[late & (rng.random(s.shape) < 0.1)] = np.nan
    a[late[:, :] & (rng.random(a.shape) < 0.15)] = -1
    s[:, -1], a[:, -1] = record.states[:, -1], record.actions[:, -1]   # records end at 14
    gappy = Panel(s, a.astype(np.int8), arms=record.arms, times=record.times)
    assert (a[:, :-1] < 0).any() and np.isnan(s).any()
    assert check_replayable(gappy, 4, "model").size == 12
    schedule = {t: set(rng.choice(12, 2, replace=False).tolist()) for t in range(15)}
    tr = replay(Scheduled(schedule), gappy, cf, budget=2, start=4, deviation=DEV[method],
                gaps="model")
    want_s, want_dev, want_mod = replay_loop(gappy, schedule, cf, 4, method,
                                             with_modelled=True)
    np.testing.assert_array_equal(tr.deviated_at, want_dev)
    np.testing.assert_allclose(tr.states, want_s, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(tr.modelled, want_mod)
    # a policy that repeats every recorded action never leaves the record, gaps or not
    same = {t: set(np.flatnonzero(a[:, t] == 1).tolist()) for t in range(15)}
    tr = replay(Scheduled(same), gappy, cf, budget=12, start=4, gaps="model")
    assert (tr.deviated_at == -1).all()
    with pytest.raises(ValueError, match="no recorded action"):
        replay(Scheduled(same), Panel(record.states, a.astype(np.int8), arms=record.arms,
                                      times=record.times), cf, budget=12, start=4)


def test_policy_that_repeats_the_record_never_leaves_it(record, cf):
    schedule = {t: set(np.flatnonzero(record.actions[:, t] == 1).tolist()) for t in range(15)}
    tr = replay(Scheduled(schedule), record, cf, budget=12, start=3)
    np.testing.assert_array_equal(tr.states, record.states)
    assert not tr.modelled.any() and (tr.deviated_at == -1).all()


def test_ragged_records_end_the_replay_and_gaps(cf):
    rec = as_panel([[0.9, 0.8, 0.7, 0.6, 0.5, 0.4], [0.9, 0.8, 0.7, None, 0.5]],
                   actions=[[0] * 6, [0] * 5])
    assert check_replayable(rec, 3, "exclude").tolist() == [0]
    assert check_replayable(rec, 3, "model").tolist() == [0, 1]
    tr = replay(ControlPolicy(), rec, cf, budget=0, start=3, gaps="model")
    assert tr.modelled[1].tolist() == [False, False, False, True, False, False]
    assert np.isnan(tr.states[1, 5])      # its record ended at step 4
    with pytest.raises(ValueError, match="no recorded state"):
        replay(ControlPolicy(), rec, cf, budget=0, start=3, gaps="exclude")


def test_bad_replay_arguments(record, cf):
    with pytest.raises(ValueError, match=r"deviation must be .fill. \(Method 1\) or .exit."):
        replay(ControlPolicy(), record, cf, 1, 4, deviation=3)
    with pytest.raises(ValueError, match="at least the counterfactual model's history"):
        replay(ControlPolicy(), record, cf, 1, 2)
    with pytest.raises(ValueError, match="no step to replay"):
        replay(ControlPolicy(), record, cf, 1, 15)


def trace(states, actions, start):
    states = np.asarray(states, float)
    return ReplayTrace(states, np.asarray(actions, np.int8), np.full(len(states), -1),
                       np.zeros(states.shape, bool), start)


def test_metrics_by_hand():
    # 3 arms, 4 steps, start 1; threshold 0.5; raw = 120 x state
    tari = trace([[1, .6, .6, .6], [1, .6, .4, .6], [1, .2, .2, .2]],
                 [[0, 1, 0, -1], [0, 0, 0, -1], [1, 0, 0, -1]], 1)
    ctrl = trace([[1, .6, .4, .4], [1, .4, .4, .4], [1, .2, .2, .2]],
                 [[0, 0, 0, -1]] * 3, 1)
    res = EvaluationResults({"TARI": [tari], "control": [ctrl]}, 0.5, StateScale(0, 120),
                            np.array([False, False, True]), np.arange(3), np.arange(4))
    e = res.engagement()
    assert e["TARI"].tolist() == [2, 1, 2] and e["control"].tolist() == [1, 0, 0]
    m = res.metrics()["control"]
    diff = np.array([1, 1, 2])
    assert m.iloc[0] == pytest.approx(diff.mean())
    assert m.iloc[1] == pytest.approx(100.0)       # only step 1 has E_control > 0: 1/1
    assert m.iloc[2] == pytest.approx(4)
    assert m.iloc[3] == pytest.approx(120 * (tari.states[:, 1:].sum() - ctrl.states[:, 1:].sum()))
    assert m.iloc[4] == pytest.approx(4 / 1 * 100)
    np.testing.assert_array_equal(res.drops_prevented()["TARI"], [1, 2, 4])
    # critical arm 2 acted on at the first decision (t = 0)
    assert res.critical_reached()["TARI"].tolist() == [100, 100, 100]
    assert res.critical_reached()["control"].tolist() == [0, 0, 0]


def test_metric_intervals_equal_a_loop_over_resampled_arms():
    rec = simulate_agents(make_agents(40, random_state=0), n_steps=14, random_state=0)
    res = evaluate(rec, budget=2, history=4, features=FEATURES, test_fraction=0.5,
                   runs=2, horizon=8, policies=["tari", "random", "control"])
    lo, hi = res.metric_intervals(n_boot=200, random_state=3)
    # the same resamples, one at a time: each a results object of the drawn arms
    n = len(res.arms)
    weights = np.random.default_rng(3).multinomial(n, np.full(n, 1 / n), size=200)
    draws = []
    for w in weights:
        rows = np.repeat(np.arange(n), w)
        sub = {k: [ReplayTrace(tr.states[rows], tr.actions[rows], tr.deviated_at[rows],
                               tr.modelled[rows], tr.start) for tr in runs]
               for k, runs in res.traces.items()}
        draws.append(EvaluationResults(sub, res.threshold, res.scale, res.critical[rows],
                                       res.arms[rows], res.times).metrics().to_numpy())
    want_lo, want_hi = np.nanquantile(np.stack(draws), [0.025, 0.975], axis=0)
    np.testing.assert_allclose(lo.to_numpy(), want_lo, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(hi.to_numpy(), want_hi, rtol=1e-10, atol=1e-10)
    m = res.metrics()
    assert ((lo <= m + 1e-9) & (m <= hi + 1e-9)).to_numpy().all()
    with pytest.raises(ValueError, match="level"):
        res.metric_intervals(level=1.5)


def critical_loop(s, a, thr, first, last, untreated):
    out = []
    for i in range(len(s)):
        early = any(x >= thr for x in s[i][:first])
        tail = s[i][-last:]
        stop = all(not np.isnan(x) and x < thr for x in tail)
        never = not any(x == 1 for x in a[i])
        out.append(early and stop and (never or not untreated))
    return out


@pytest.mark.parametrize("untreated", [True, False])
def test_critical_rule_equals_loop(untreated):
    rng = np.random.default_rng(3)
    s = rng.random((40, 12)) ** 2
    s[rng.random(s.shape) < 0.05] = np.nan
    a = (rng.random((40, 12)) < 0.05).astype(int)
    got = CriticalRule(3, 4, untreated).mask(as_panel(s, actions=a), 0.3)
    assert got.tolist() == critical_loop(s, a, 0.3, 3, 4, untreated)
    with pytest.raises(ValueError, match="do not fit"):
        CriticalRule(8, 8).mask(as_panel(s, actions=a), 0.3)


def test_evaluate_is_reproducible_and_checks_input():
    rec = simulate_agents(make_agents(40, random_state=0), n_steps=14, random_state=0)
    kw = dict(budget=2, history=4, features=FEATURES, test_fraction=0.5, runs=2,
              horizon=8)
    a, b = evaluate(rec, **kw), evaluate(rec, **kw)
    for name in a.traces:
        for x, y in zip(a.traces[name], b.traces[name], strict=True):
            np.testing.assert_array_equal(x.states, y.states)
    assert a.settings["test_arms"] == 20 and a.excluded.empty
    c = evaluate(rec, **kw, n_jobs=2)
    for name in a.traces:
        for x, y in zip(a.traces[name], c.traces[name], strict=True):
            np.testing.assert_array_equal(x.states, y.states)
            np.testing.assert_array_equal(x.actions, y.actions)
    # a deterministic policy with state gives the same replay in every run (budget 3: the
    # round-robin turn does not come back to the first arm after one run)
    rr = evaluate(rec, **{**kw, "budget": 3}, policies=["tari", "round-robin"])
    rr = rr.traces["round-robin"]
    np.testing.assert_array_equal(rr[0].actions, rr[1].actions)
    with pytest.raises(ValueError, match="start with 'tari'"):
        evaluate(rec, policies=["random", "tari"], **kw)
    with pytest.raises(ValueError, match="larger than the population"):
        evaluate(rec, **{**kw, "budget": 21})
    with pytest.raises(ValueError, match="unknown policy"):
        evaluate(rec, policies=["tari", "oracle"], **kw)


def test_method_2_arms_leave_after_one_modelled_step():
    rec = simulate_agents(make_agents(40, random_state=0), n_steps=14, random_state=0)
    res = evaluate(rec, budget=2, history=4, features=FEATURES, test_fraction=0.5,
                   runs=1, horizon=8, deviation="exit")
    for runs in res.traces.values():
        tr = runs[0]
        for i in np.flatnonzero(tr.deviated_at >= 0):
            t = tr.deviated_at[i]
            assert not np.isnan(tr.states[i, t + 1]) and np.isnan(tr.states[i, t + 2:]).all()


def test_summary_is_the_report_and_to_frame_the_metrics(tmp_path):
    tari = trace([[1, .6, .6, .6], [1, .6, .4, .6], [1, .2, .2, .2]],
                 [[0, 1, 0, -1], [0, 0, 0, -1], [1, 0, 0, -1]], 1)
    ctrl = trace([[1, .6, .4, .4], [1, .4, .4, .4], [1, .2, .2, .2]],
                 [[0, 0, 0, -1]] * 3, 1)
    res = EvaluationResults({"TARI": [tari], "control": [ctrl]}, 0.5, StateScale(0, 120),
                            np.array([False, False, True]), np.arange(3), np.arange(4),
                            settings={"deviation": "exit", "budget": 1, "runs": 1, "seed": 7})
    frame = res.to_frame()
    assert frame.columns.tolist() == ["control"] and frame.index.name == "metric"
    assert frame.loc["Cumulative additional engagement", "control"] == pytest.approx(4)
    assert frame.equals(res.metrics())
    text = res.summary(state_unit="secs", n_boot=30)
    assert text.startswith("# Evaluation by exit at the first deviation (the paper's Method "
                           "2): 3 test arms, budget 1 a step, 3 steps after 1 of input, 1 "
                           "run(s), seed 7\n")
    assert "| Cumulative additional engagement | engaged arm-steps | 4.00 [" in text
    assert "| secs, summed over arms and steps |" in text
    assert "Mean engaged arms per step: TARI 1.67, control 0.33" in text
    assert "Drops prevented vs control by the end (arm-steps): TARI 4.0" in text
    assert "Critical arms: 1; reached by the end (%): TARI 100.0, control 0.0" in text
    written = res.write(tmp_path, state_unit="secs", n_boot=30)
    assert written == text == (tmp_path / "report.md").read_text()


@pytest.mark.parametrize("kw, message", [
    ({"forecaster": "lstm"}, "unknown forecaster 'lstm'; choose from arx, gbm, knn"),
    ({"deviation": 1}, r"deviation must be 'fill' \(Method 1\) or 'exit' \(Method 2\); got 1"),
])
def test_evaluate_names_an_unknown_forecaster_or_deviation(record, kw, message):
    with pytest.raises(ValueError, match=message):
        evaluate(record, budget=1, history=4, runs=1, policies=["tari", "random"], **kw)
