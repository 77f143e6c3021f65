"""The synthetic experiment's readings: warm-up, metric, calls on random agents, oracle."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from forecast import ARXForecaster
from policy import (
    FEATURES,
    Policy,
    SimulationResults,
    SyntheticConfig,
    TARIOraclePolicy,
    make_agents,
    make_policy,
    simulate,
)
from policy.synthetic.agents import simulate_agents
from policy.synthetic.simulation import _run_env


class _Recorder(Policy):
    name = "recorder"

    def __init__(self):
        self.seen = []

    def choose(self, panel, budget, rng):
        self.seen.append((panel.states.copy(), panel.actions.copy()))
        return np.empty(0, dtype=np.int64)


def test_passive_warmup_is_a_real_history():
    agents = make_agents(9, config=SyntheticConfig.test(), random_state=0)
    rec = _Recorder()
    _run_env(rec, agents, "passive", 7, 3, 0, 0.25, 11, np.random.default_rng(0))
    states, actions = rec.seen[0]
    assert states.shape == (9, 8) and (actions[:, :7] == 0).all() and (actions[:, 7] == -1).all()
    # the same as the agents' own trajectory under 7 passive steps (same random draws)
    truth = simulate_agents(agents, n_steps=8, actions=np.zeros((9, 8), np.int8),
                            random_state=11)
    np.testing.assert_allclose(states, truth.states)
    assert not np.allclose(states[:, -1], agents.start)       # they have dropped
    pad = _Recorder()
    _run_env(pad, agents, "pad", 7, 3, 0, 0.25, 11, np.random.default_rng(0))
    np.testing.assert_allclose(pad.seen[0][0], np.repeat(agents.start[:, None], 8, axis=1))


def test_passive_warmup_lowers_control():
    kw = {"n_arms": 30, "budget": 3, "horizon": 10, "runs": 2, "n_train": 60}
    real = simulate(["control"], **kw).engagement["control"].mean()
    padded = simulate(["control"], warmup="pad", **kw).engagement["control"].mean()
    assert real < padded
    with pytest.raises(ValueError, match="warmup must be 'passive' or 'pad'; got 'zero'"):
        simulate(["control"], warmup="zero", **kw)
    with pytest.raises(ValueError, match="the training agents carry feature 'index'"):
        simulate(["control"], train_config=SyntheticConfig(feature="index"), **kw)


def _results(rng, runs=6, steps=8):
    ref = rng.uniform(0.3, 0.6, (runs, steps))
    other = rng.uniform(0.0, 0.3, (runs, steps))
    other[:, -1] = 0.0                                   # a step where the other is 0
    other[0, 2] = 0.0
    return SimulationResults({"TARI": ref, "other": other}, {"horizon": steps}), ref, other


def test_improvement_runs_matches_scipy_t_interval():
    res, ref, other = _results(np.random.default_rng(0))
    per_run = (ref.mean(1) - other.mean(1)) / other.mean(1)
    lo, hi = stats.t.interval(0.95, len(per_run) - 1, loc=per_run.mean(),
                              scale=stats.sem(per_run))
    row = res.improvement(how="runs").loc["other"]
    assert row["mean"] == pytest.approx(100 * per_run.mean())
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((100 * lo, 100 * hi))
    # 1.96 would be too narrow with 6 runs
    assert row["ci_high"] - row["mean"] > 100 * 1.96 * stats.sem(per_run) * 1.2


def test_improvement_steps_is_the_curve_average_with_a_jackknife_interval():
    res, ref, other = _results(np.random.default_rng(1))
    n = len(ref)

    def stat(r, o):
        cr, co = r.mean(0), o.mean(0)
        return np.mean([(a - b) / b for a, b in zip(cr, co, strict=True) if b > 0])

    curve = [(a - b) / b for a, b in zip(ref.mean(0), other.mean(0), strict=True) if b > 0]
    loo = np.array([stat(np.delete(ref, i, 0), np.delete(other, i, 0)) for i in range(n)])
    se = np.sqrt((n - 1) / n * ((loo - loo.mean()) ** 2).sum())
    q = stats.t.ppf(0.975, n - 1)
    row = res.improvement().loc["other"]
    assert row["steps"] == 7                              # the last step's 0 is left out
    assert row["mean"] == pytest.approx(100 * np.mean(curve))
    assert row["max"] == pytest.approx(100 * np.max(curve))
    assert row["ci_low"] == pytest.approx(100 * (np.mean(curve) - q * se))
    assert row["ci_high"] == pytest.approx(100 * (np.mean(curve) + q * se))


def test_improvement_run_steps_cells():
    res, ref, other = _results(np.random.default_rng(2))
    pos = other > 0
    cells = (ref[pos] - other[pos]) / other[pos]
    per_run = np.array([np.mean((r[o > 0] - o[o > 0]) / o[o > 0]) for r, o in
                        zip(ref, other, strict=True)])
    lo, hi = stats.t.interval(0.95, len(per_run) - 1, loc=np.mean(cells),
                              scale=stats.sem(per_run))
    row = res.improvement(how="run-steps").loc["other"]
    assert row["steps"] == pos.sum()
    assert row["mean"] == pytest.approx(100 * cells.mean())
    assert row["max"] == pytest.approx(100 * cells.max())
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((100 * lo, 100 * hi))
    with pytest.raises(ValueError, match="how must be one of steps, run-steps, runs"):
        res.improvement(how="mean")
    with pytest.raises(ValueError, match="unknown reference policy 'TAR'"):
        res.improvement("TAR")


def _control_like(rng, runs=6, steps=10):
    """A baseline that engages nobody after step 4 and, at step 4, in one run only."""
    ref = rng.uniform(0.3, 0.6, (runs, steps))
    other = np.zeros((runs, steps))
    other[:, :3] = rng.uniform(0.05, 0.3, (runs, 3))
    other[2, 3] = 1 / 60                                # one arm engaged, in one run
    return SimulationResults({"TARI": ref, "control": other}, {"horizon": steps}), ref, other


def test_difference_is_the_paired_t_interval_over_runs():
    res, ref, other = _control_like(np.random.default_rng(3))
    runs, steps = ref.shape
    # brute force: per run, the mean over steps of the difference, by loops
    per_run = [sum(ref[r, t] - other[r, t] for t in range(steps)) / steps for r in range(runs)]
    lo, hi = stats.t.interval(0.95, runs - 1, loc=np.mean(per_run), scale=stats.sem(per_run))
    curve = [np.mean(ref[:, t]) - np.mean(other[:, t]) for t in range(steps)]
    row = res.difference().loc["control"]
    assert row["mean"] == pytest.approx(100 * np.mean(curve))     # = the mean of per_run
    assert row["mean"] == pytest.approx(100 * np.mean(per_run))
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((100 * lo, 100 * hi))
    assert row["max"] == pytest.approx(100 * max(curve))
    assert row["steps"] == steps and row["ci_low"] > 0
    lo90 = res.difference(level=0.9).loc["control", "ci_low"]
    assert row["ci_low"] < lo90 < row["mean"]
    with pytest.raises(ValueError, match="unknown reference policy 'TAR'"):
        res.difference("TAR")
    with pytest.raises(ValueError, match="level must be in"):
        res.difference(level=95)


def test_relative_steps_has_no_interval_when_a_left_out_run_empties_a_step():
    res, ref, other = _control_like(np.random.default_rng(4))
    row = res.improvement().loc["control"]
    # the steps where control's run-averaged curve is positive: 1 to 4 (step 4: one run)
    assert row["steps"] == 4
    want = [(ref[:, t].mean() - other[:, t].mean()) / other[:, t].mean() for t in range(4)]
    assert row["mean"] == pytest.approx(100 * np.mean(want))
    assert row["max"] == pytest.approx(100 * np.max(want))
    assert np.isnan(row["ci_low"]) and np.isnan(row["ci_high"])
    # without that run's lone arm the steps are 1 to 3 in every leave-one-out sample, and
    # the jackknife holds them fixed: the interval is the brute-force one
    other[2, 3] = 0.0
    res = SimulationResults({"TARI": ref, "control": other}, {"horizon": ref.shape[1]})
    row = res.improvement().loc["control"]
    n = len(ref)

    def stat(r, o):
        return np.mean([(r[:, t].mean() - o[:, t].mean()) / o[:, t].mean() for t in range(3)])

    loo = np.array([stat(np.delete(ref, i, 0), np.delete(other, i, 0)) for i in range(n)])
    se = np.sqrt((n - 1) / n * ((loo - loo.mean()) ** 2).sum())
    q = stats.t.ppf(0.975, n - 1)
    est = stat(ref, other)
    assert row["steps"] == 3
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((100 * (est - q * se),
                                                             100 * (est + q * se)))


def test_relative_runs_is_undefined_when_a_run_engages_nobody():
    res, ref, other = _control_like(np.random.default_rng(5))
    other[1] = 0.0
    res = SimulationResults({"TARI": ref, "control": other}, {"horizon": ref.shape[1]})
    row = res.improvement(how="runs").loc["control"]
    assert np.isnan(row["mean"]) and np.isnan(row["ci_low"])
    assert np.isfinite(res.difference().loc["control", "ci_low"])


def test_calls_on_random_agents_are_counted():
    kw = {"n_arms": 30, "budget": 3, "horizon": 12, "runs": 2, "n_train": 60}
    res = simulate(["random", "control", "round-robin"], **kw)
    tab = res.calls_on_random()
    assert tab.loc["control", "calls"] == 0 and tab.loc["control", "on random"] == 0
    assert tab.loc["random", "calls"] == 36
    assert tab.loc["round-robin", "on random"] == 12    # every third arm, in turn
    assert 10 < tab.loc["random", "share (%)"] < 60


def test_oracle_index_against_a_per_arm_loop():
    agents = make_agents(12, config=SyntheticConfig.test(), random_state=4)
    rng = np.random.default_rng(0)
    states = rng.uniform(0.2, 1.0, 12)
    left = np.where(agents.types == "habit", rng.integers(0, 3, 12), 0)
    pol = TARIOraclePolicy(horizon=15)
    pol.bind(agents, left)
    res = pol.index(states)
    for i in range(12):
        if agents.types[i] == "random":
            assert res.u[i] == res.v[i] == 16
            continue
        for plan, got in (("once", res.u[i]), ("never", res.v[i])):
            s, lft = states[i], int(left[i])
            want = 16
            for j in range(15):            # the appendix's rules, written out for one arm
                a = plan == "once" and j == 0
                if agents.types[i] == "habit":
                    if lft > 0:
                        s, lft = 1.0, lft - 1
                    elif a:
                        s = min(1.0, (1 + agents.gain[i]) * s)
                        if s >= 1.0:
                            lft = agents.duration[i] - 1
                    else:
                        s = max(0.0, s - agents.drop[i])
                else:
                    s = agents.start[i] if a else max(0.0, s - agents.drop[i])
                if s < 0.25:
                    want = j + 1
                    break
            assert got == want, (i, plan)


def test_oracle_runs_in_simulate_and_leaves_random_agents_alone():
    kw = {"n_arms": 30, "budget": 3, "horizon": 15, "runs": 2, "n_train": 60}
    res = simulate(["tari-oracle", "control"], **kw)
    assert "TARI-oracle" in res.engagement
    assert res.engagement["TARI-oracle"].mean() > res.engagement["control"].mean()
    assert res.calls_on_random().loc["TARI-oracle", "share (%)"] < 5
    with pytest.raises(ValueError, match="needs the true simulator"):
        TARIOraclePolicy().choose(simulate_agents(make_agents(3), n_steps=3), 1,
                                  np.random.default_rng(0))


def test_one_policy_factory():
    for name in ("tari", "tari-oracle", "whittle", "myopic", "round-robin", "random",
                 "control"):
        assert make_policy(name).name.lower().startswith(name.split("-")[0][:5])
    f = ARXForecaster(history=3, features=FEATURES)
    a, b = make_policy("tari", f), make_policy("myopic", f)
    assert a.forecaster is not f and a.forecaster is not b.forecaster
    assert make_policy("Whittle", bins=5, whittle_order=2, features=FEATURES).order == 2
    with pytest.raises(ValueError, match="unknown policy 'best'; choose from tari, tari-oracle"):
        make_policy("best")
    with pytest.raises(ValueError, match="unknown forecaster 'lstm'"):
        make_policy("tari", "lstm")


def test_grid_cells_equal_separate_simulations():
    from policy.synthetic.simulation import simulate_grid

    f = ARXForecaster(history=3, features=FEATURES)

    def pols():
        tari = make_policy("tari", f, horizon=10)
        from policy import MyopicPolicy
        return {"TARI": tari, "myopic": MyopicPolicy(tari.forecaster),
                "random": make_policy("random")}

    kw = {"runs": 2, "random_state": 5, "n_train": 60, "horizon": 6}
    grid = simulate_grid(pols(), [(15, 2, None), (30, 4, ("TARI",))], **kw)
    for (n, k) in [(15, 2), (30, 4)]:
        alone = simulate(pols(), n_arms=n, budget=k, **kw)
        for name, eng in grid[(n, k)].engagement.items():
            np.testing.assert_array_equal(eng, alone.engagement[name])
            np.testing.assert_array_equal(grid[(n, k)].random_calls[name],
                                          alone.random_calls[name])
    assert list(grid[(30, 4)].engagement) == ["TARI"]


@pytest.mark.parametrize("bad", [-1, 2.5, True, "0"])
def test_random_state_must_be_an_integer_seed_or_a_generator(bad):
    from policy import evaluate, make_agents, simulate_agents

    with pytest.raises(TypeError, match="random_state must be a non-negative integer seed"):
        simulate(["random", "control"], n_arms=10, budget=1, horizon=3, runs=1, n_train=20,
                 random_state=bad, progress=False)
    rec = simulate_agents(make_agents(20, random_state=0), n_steps=12, random_state=0)
    with pytest.raises(TypeError, match="random_state must be a non-negative integer seed"):
        evaluate(rec, budget=1, history=4, runs=1, policies=["tari", "random"], random_state=bad)


def test_a_generator_is_a_seed_too():
    def run(seed):
        return simulate(["random", "control"], n_arms=10, budget=1, horizon=3, runs=2,
                        n_train=20, random_state=seed, progress=False).engagement["random"]

    np.testing.assert_array_equal(run(np.random.default_rng(5)), run(np.random.default_rng(5)))
    assert not np.array_equal(run(np.random.default_rng(5)), run(np.random.default_rng(6)))


def test_tari_compare_ratio_or_difference():
    from markovtest import as_panel
    from policy import TARIPolicy

    agents = make_agents(30, config=SyntheticConfig.test(), random_state=6)
    states = np.random.default_rng(1).uniform(0.0, 1.0, 30)
    panel = as_panel(states[:, None])
    for compare in ("ratio", "difference"):
        pol = TARIOraclePolicy(horizon=20, compare=compare)
        pol.bind(agents, np.zeros(30, dtype=int))
        idx = pol.index(states)
        score = idx.u / idx.v if compare == "ratio" else idx.u - idx.v
        chosen = pol.choose(panel, 5, np.random.default_rng(0))
        # the chosen arms hold the five largest scores (ties broken at random)
        np.testing.assert_allclose(np.sort(score[chosen]), np.sort(score)[-5:])
    with pytest.raises(ValueError, match="compare must be 'ratio' or 'difference'; got 'sum'"):
        TARIPolicy(ARXForecaster(), compare="sum")


def test_summary_and_frame():
    res, ref, other = _results(np.random.default_rng(5))
    res.settings.update(n_arms=20, budget=2, runs=6, seed=3, warmup="pad", feature="index",
                        forecaster="knn")
    res.calls.update(TARI=np.array([4, 6]), other=np.array([5, 5]))
    res.random_calls.update(TARI=np.array([1, 1]), other=np.array([0, 2]))
    frame = res.to_frame()
    pd.testing.assert_frame_equal(frame, res.curves())
    np.testing.assert_allclose(frame["TARI"], 100 * ref.mean(axis=0))
    assert frame.columns.tolist() == ["TARI", "other"] and frame.index.name == "step"
    text = res.summary(metric="runs")
    assert text.startswith("mean engagement (% of non-random arms), N=20, k=2, 6 runs, seed 3, "
                           "warm-up pad, feature index, forecaster knn:\n")
    first = text.splitlines()[1].split()
    assert first == ["TARI", f"{100 * ref.mean():.1f}"]
    assert "metric 'runs'" in text
    assert res.improvement(how="runs").round(1).to_string() in text
    assert res.difference().round(1).to_string() in text
    assert res.calls_on_random().round(1).to_string() in text
    alone = SimulationResults({"other": other}, dict(res.settings))
    assert "relative improvement" not in alone.summary()


def test_the_engagement_plot_has_integer_steps_and_its_legend_beside_the_curves():
    import matplotlib
    import matplotlib.pyplot

    matplotlib.use("Agg")
    res = simulate(["random", "control"], n_arms=10, budget=1, horizon=6, runs=1, n_train=20,
                   progress=False)
    ax = res.plot()
    ax.figure.canvas.draw()
    assert ax.get_xlabel() == "step"
    assert all(float(t).is_integer() for t in ax.get_xticks())
    legend, axes_box = ax.get_legend().get_window_extent(), ax.get_window_extent()
    matplotlib.pyplot.close(ax.figure)
    assert legend.x0 >= axes_box.x1      # covers no curve
