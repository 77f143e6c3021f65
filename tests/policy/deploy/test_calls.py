import numpy as np
import pandas as pd
import pytest

from forecast import ARXForecaster, GBMForecaster
from markovtest import Panel, as_panel
from policy import make_agents, rank_arms, resolve_budget, score_arms, select_calls, simulate_agents
from policy.deploy.calls import TooFewCallable, reason_counts

from ..oracles import algorithm1


@pytest.fixture(scope="module")
def model():
    return ARXForecaster(history=3).fit(simulate_agents(make_agents(200, random_state=0),
                                                        random_state=0))


@pytest.fixture(scope="module")
def now():
    return simulate_agents(make_agents(40, random_state=1), n_steps=8, random_state=1)


@pytest.mark.parametrize("budget, n, k", [(5, 10, 5), ("5", 10, 5), (0.02, 2290, 46),
                                          ("0.5", 3, 2), (0.25, 2, 1), (10, 10, 10)])
def test_resolve_budget(budget, n, k):
    assert resolve_budget(budget, n) == k


@pytest.mark.parametrize("budget, match", [(0, "at least 1"), (-1, "at least 1"),
                                           ("abc", "number"), (11, "larger than"),
                                           (1.5, "whole"), (0.01, "rounds to 0"),
                                           ("nan", "at least 1")])
def test_resolve_budget_refuses(budget, match):
    with pytest.raises(ValueError, match=match):
        resolve_budget(budget, 10)


@pytest.mark.parametrize("make", [lambda: ARXForecaster(history=3),
                                  lambda: GBMForecaster(history=3, max_iter=20)])
def test_scores_equal_algorithm1(make, now):
    f = make().fit(simulate_agents(make_agents(120, random_state=2), random_state=2))
    sc = score_arms(f, now, threshold=0.25, horizon=15)
    u, v = algorithm1(f, now, 0.25, 15)
    assert (sc.reason == "").all()
    np.testing.assert_array_equal(sc.steps_if_called.to_numpy(dtype=int), u)
    np.testing.assert_array_equal(sc.steps_if_not.to_numpy(dtype=int), v)
    np.testing.assert_allclose(sc.tari_index, u / v)


def test_call_list_is_the_top_k_by_brute_force(model, now):
    calls = rank_arms(model, now, budget=6, horizon=15, random_state=3)
    u, v = algorithm1(model, now, 0.25, 15)
    idx = u / v
    # every called arm's index is at least every uncalled arm's
    called = np.isin(now.arms, calls.calls.arm)
    assert called.sum() == 6
    assert idx[called].min() >= idx[~called].max()
    assert list(calls.calls["rank"]) == [1, 2, 3, 4, 5, 6]
    assert (np.diff(calls.calls.tari_index) <= 0).all()
    assert len(calls.skipped) == 0


def test_partition_order_does_not_matter(model, now):
    sc = score_arms(model, now, horizon=15)
    a = select_calls(sc, 7, random_state=5)
    parts = [score_arms(model, now.subset(r), horizon=15)
             for r in (np.arange(25, 40), np.arange(0, 25))]
    b = select_calls(pd.concat(parts).sample(frac=1, random_state=1), 7, random_state=5)
    pd.testing.assert_frame_equal(a.calls, b.calls)


def test_skipped_arms_are_listed_with_reasons(model):
    s = [[0.9, 0.8, 0.7, 0.6, 0.5],          # fine
         [0.9, 0.8, None, 0.6, 0.5],         # gap inside the window
         [None, None, None, 0.6, 0.5],       # too short
         [0.9, 0.8, 0.7, 0.6, 0.5],          # missing action
         [None] * 5,                          # nothing observed
         [0.9, 0.8, 0.7, None, None],         # stale
         [0.9, 0.8, 0.7, 0.6, 0.5]]           # called last step (cool-down)
    a = [[0] * 5, [0] * 5, [0] * 5, [0, 0, None, 0, 0], [0] * 5, [0] * 5, [0, 0, 0, 1, 0]]
    p = as_panel(s, actions=a)
    sc = score_arms(model, p, horizon=10, cooldown=1, max_age=1)
    r = sc.reason.tolist()
    assert r[0] == "" and "consecutive" in r[1] and "consecutive" in r[2]
    assert "missing action" in r[3] and r[4] == "no observed state"
    assert r[5] == "last state more than 1 steps before the latest time 4 (at time 2)"
    assert "cool-down" in r[6]
    out = select_calls(sc, 1)
    assert out.calls.arm.tolist() == [0]
    assert out.skipped.arm.tolist() == [1, 2, 3, 4, 5, 6]
    with pytest.raises(TooFewCallable, match=r"^budget 2 but only 1 of the 7 arms can be "
                       r"called \(2 arms: fewer than 3 consecutive observed states ending at "
                       r"the last one; 1 arm: a missing action among .*; 1 arm: no observed "
                       r"state; 2 for other reasons\)$") as info:
        select_calls(sc, 2)
    short = info.value.calls    # the one call that can be made, and every skipped arm
    assert short.calls.arm.tolist() == [0] and short.budget == 1
    assert short.skipped.arm.tolist() == [1, 2, 3, 4, 5, 6]


def test_cooldown_counts_only_steps_before_the_last_state(model):
    p = as_panel([[0.9, 0.8, 0.7, 0.6, 0.5]] * 3,
                 actions=[[0, 1, 0, 0, 0], [0, 0, 0, 0, 1], [0, 0, 1, 0, 0]])
    r = score_arms(model, p, horizon=5, cooldown=2).reason.tolist()
    assert r[0] == "" and r[1] == "" and "cool-down" in r[2]


def test_write_puts_both_files_and_no_temporaries(tmp_path, model, now):
    calls = rank_arms(model, now, budget=3, horizon=10)
    a, b = calls.write(tmp_path / "calls.csv")
    assert a.name == "calls.csv" and b.name == "calls_skipped.csv"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["calls.csv", "calls_skipped.csv"]
    back = pd.read_csv(a)
    assert back.columns.tolist() == ["rank", "arm", "time", "state", "tari_index",
                                     "steps_if_called", "steps_if_not"]


def test_unit_states_are_required(model):
    p = Panel([[5.0, 6.0, 7.0]], actions=[[0, 0, 0]])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        score_arms(model, p)


def test_score_arms_refuses_an_unfitted_forecaster(now):
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError, match="not fitted"):
        score_arms(ARXForecaster(history=3), now, horizon=10)


@pytest.mark.parametrize("budget", [1, 7, 40, 150])
def test_top_calls_in_blocks_is_the_brute_force_pick_with_ties(budget):
    # many equal indices, blocks smaller and larger than the budget, skipped arms among them:
    # the pick is the brute-force order (index down, then the seed's permutation), whatever
    # the cut into blocks
    from policy.deploy.calls import SCORE_COLUMNS, TopCalls

    rng = np.random.default_rng(budget)
    n = 400
    scores = pd.DataFrame({"arm": np.arange(n), "time": 7, "state": rng.random(n),
                           "tari_index": rng.choice([0.5, 1.0, 2.0, 4.0], n),
                           "steps_if_called": 3, "steps_if_not": 3, "reason": ""})
    scores.loc[rng.random(n) < 0.1, "reason"] = "no observed state"
    scores = scores[SCORE_COLUMNS]
    ok = (scores.reason == "").to_numpy()
    perm = np.random.default_rng(9).permutation(n)
    tie = np.empty(n, dtype=np.int64)
    tie[perm] = np.arange(n)
    want = sorted(np.flatnonzero(ok), key=lambda i: (-scores.tari_index[i], tie[i]))[:budget]
    for cuts in ([], [13, 200], list(range(5, n, 37))):
        top = TopCalls(n, budget, random_state=9)
        for part in np.split(np.arange(n), cuts):
            top.add(scores.iloc[part].reset_index(drop=True), part)
        res = top.result()
        assert res.calls.arm.tolist() == want
        assert res.skipped.arm.tolist() == np.flatnonzero(~ok).tolist()


def test_reasons_count_rank_and_ties_among_the_ranked_arms():
    # indices with ties, cut into blocks; the expected sentence is counted by hand here
    from policy.deploy.calls import TopCalls

    index = np.array([2.0, 1.0, 2.0, 0.5, 2.0, 1.0, np.nan])
    u = np.array([5, 3, 5, 2, 11, 3, 0])
    v = np.array([3, 3, 3, 4, 6, 3, 0])
    scores = pd.DataFrame({"arm": list("abcdefg"), "time": 9, "state": 0.5,
                           "tari_index": index, "steps_if_called": u, "steps_if_not": v,
                           "reason": [""] * 6 + ["no observed state"]})
    top = TopCalls(7, 4, random_state=0)
    for rows in (np.arange(3), np.arange(3, 7)):
        top.add(scores.iloc[rows], rows)
    out = top.result()
    assert sorted(out.ranked.tolist()) == [0.5, 1.0, 1.0, 2.0, 2.0, 2.0]
    text = dict(zip(out.calls.arm, out.reasons(horizon=10), strict=True))
    assert text["e"] == ("forecast engaged for all 10 steps of the horizon if called now, "
                         "5 if not; index 2 (11/6), rank "
                         f"{out.calls.set_index('arm').at['e', 'rank']} of 6 ranked arms, "
                         "tied with 2 others (ties broken at random by the seed)")
    called_b_or_f = [a for a in out.calls.arm if a in "bf"][0]
    assert text[called_b_or_f] == ("forecast engaged for 2 more steps if called now, 2 if "
                                   "not; index 1 (3/3), rank 4 of 6 ranked arms, tied with "
                                   "1 other (ties broken at random by the seed)")
    solo = TopCalls(2, 1)
    solo.add(scores.iloc[[3, 6]], np.array([0, 1]))
    assert solo.result().reasons(horizon=10).tolist() == [
        "forecast engaged for 1 more step if called now, 3 if not; index 0.5 (2/4), rank 1 "
        "of 1 ranked arms"]


def test_reason_counts_group_arms_by_the_cause_not_their_times():
    sk = pd.DataFrame({"arm": [1, 2, 3, 4], "reason": [
        "last state more than 2 steps before the latest time 9 (at time 3)",
        "no observed state",
        "last state more than 2 steps before the latest time 9 (at time 5)",
        "called within the 1 step(s) before its last state (cool-down)"]})
    assert reason_counts(sk).to_dict() == {
        "last state more than 2 steps before the latest time 9": 2, "no observed state": 1,
        "called within the 1 step(s) before its last state": 1}


def test_nothing_callable_is_an_empty_call_list_with_every_arm_skipped(model):
    p = as_panel([[None, None, 0.6, 0.5], [None] * 4], actions=[[0] * 4, [0] * 4])
    with pytest.raises(TooFewCallable, match=r"^budget 1 but none of the 2 arms can be "
                       r"called \(1 arm: fewer than 3 .*; 1 arm: no observed state\)$") as info:
        rank_arms(model, p, budget=1, horizon=5)
    got = info.value.calls
    assert got.calls.empty and got.budget == 0 and got.n_arms == 2
    assert got.calls.columns.tolist()[:3] == ["rank", "arm", "time"]
    assert got.skipped.arm.tolist() == [0, 1]
