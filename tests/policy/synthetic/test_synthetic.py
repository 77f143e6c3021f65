import numpy as np
import pytest

from policy.synthetic.agents import SyntheticConfig, make_agents, schedule_actions, simulate_agents


def test_parameters_follow_the_appendix():
    a = make_agents(3000, random_state=0)
    t = make_agents(3000, config=SyntheticConfig.test(), random_state=0)
    habit, mot = a.types == "habit", a.types == "motivation"
    assert habit.sum() == mot.sum() == 1000
    assert a.start[habit].min() >= 0.55 and a.start[habit].max() <= 0.95
    assert a.start[mot].min() >= 0.8 and a.start[mot].max() <= 1.0
    assert a.drop[habit].min() >= 0.01 and a.drop[habit].max() <= 0.06
    assert a.drop[mot].min() >= 0.01 and a.drop[mot].max() <= 0.10
    assert np.isclose(a.drop[habit].min(), 0.01)          # the floor binds
    assert a.gain[habit].min() >= 0.2 and a.gain[habit].max() <= 0.4
    assert set(np.unique(a.duration[habit])) == set(range(8, 13))
    assert t.drop[t.types == "habit"].min() >= 0.05 and t.drop[t.types == "habit"].max() <= 0.15
    assert t.gain[t.types == "habit"].max() <= 0.3
    assert t.drop[t.types == "motivation"].min() >= 0.05
    assert a.feature.shape == (3000, 3)                    # one-hot of the type + noise
    onehot = np.eye(3)[[("habit", "motivation", "random").index(x) for x in a.types]]
    assert np.std(a.feature - onehot) == pytest.approx(0.25, rel=0.05)
    idx = make_agents(3000, config=SyntheticConfig(feature="index", feature_noise=0.5),
                      random_state=0)
    corr = np.corrcoef(idx.feature[:, 0], [("habit", "motivation", "random").index(x)
                                           for x in idx.types])
    assert 0.7 < corr[0, 1] < 0.95                         # noisy, but related to the type


def test_type_is_recoverable_from_the_default_feature():
    """"for each type of agent": a classifier and the Whittle k-means recover the type."""
    from sklearn.cluster import KMeans
    from sklearn.linear_model import LogisticRegression
    from sklearn.preprocessing import StandardScaler

    train, test = make_agents(3000, random_state=0), make_agents(3000, random_state=1)
    clf = LogisticRegression().fit(train.feature, train.types)
    assert np.mean(clf.predict(test.feature) == test.types) > 0.99     # measured 0.995
    X = StandardScaler().fit_transform(train.feature)
    labels = KMeans(3, n_init=10, random_state=0).fit_predict(X)
    agree = max(np.mean(labels[train.types == t] == np.bincount(
        labels[train.types == t]).argmax()) for t in ("habit", "motivation", "random"))
    majority = [np.bincount(labels[train.types == t]).argmax()
                for t in ("habit", "motivation", "random")]
    assert len(set(majority)) == 3 and agree > 0.99
    # the one-number reading at sd 0.5 confuses a fifth of the agents
    old = SyntheticConfig(feature="index", feature_noise=0.5)
    tr, te = make_agents(3000, config=old, random_state=0), make_agents(3000, config=old,
                                                                          random_state=1)
    acc = np.mean(LogisticRegression().fit(tr.feature, tr.types).predict(te.feature)
                  == te.types)
    assert 0.74 < acc < 0.84                                        # 1 - 0.21


def test_panel_carries_the_feature_columns():
    from policy.synthetic.agents import FEATURES, feature_columns

    p = simulate_agents(make_agents(6, random_state=0), random_state=0)
    assert p.features.columns.tolist() == ["type", *FEATURES]
    c = SyntheticConfig(feature="index")
    q = simulate_agents(make_agents(6, config=c, random_state=0), random_state=0)
    assert q.features.columns.tolist() == ["type", *feature_columns(c)] == ["type", "feature"]
    with pytest.raises(ValueError, match="feature must be 'type' or 'index'; got 'onehot'"):
        SyntheticConfig(feature="onehot")
    with pytest.raises(ValueError, match="feature_noise must be >= 0"):
        SyntheticConfig(feature_noise=-1)


def test_dynamics_rules():
    a = make_agents(3, random_state=1)
    rng = np.random.default_rng(0)
    s = np.array([0.5, 0.7, 0.3])
    left = np.zeros(3, dtype=int)
    nxt, _ = a.step(s, np.array([0, 0, 0]), left, rng)
    assert nxt[0] == pytest.approx(0.5 - a.drop[0])        # additive drop
    assert nxt[1] == pytest.approx(0.7 - a.drop[1])
    nxt, _ = a.step(s, np.array([1, 1, 1]), left, rng)
    assert nxt[0] == pytest.approx(0.5 * (1 + a.gain[0]))  # multiplicative growth
    assert nxt[1] == pytest.approx(a.start[1])             # back to baseline
    # a habit at 1 holds for its duration whatever the action, then drops
    s = np.array([0.99, 0.7, 0.3])
    nxt, left = a.step(s, np.array([1, 0, 0]), np.zeros(3, int), rng)
    assert nxt[0] == 1.0 and left[0] == a.duration[0] - 1
    for _ in range(a.duration[0] - 1):
        nxt, left = a.step(nxt, np.array([0, 0, 0]), left, rng)
        assert nxt[0] == 1.0
    nxt, left = a.step(nxt, np.array([0, 0, 0]), left, rng)
    assert nxt[0] == pytest.approx(1 - a.drop[0])


def test_habit_duration_against_a_hand_computed_trace():
    """The appendix: once at 1 the state "stays there ... for a duration" d: d steps at 1."""
    from policy.synthetic.agents import SyntheticAgents

    one = SyntheticAgents(types=np.array(["habit"]), start=np.array([0.9]),
                          drop=np.array([0.05]), gain=np.array([0.25]),
                          duration=np.array([8]), feature=np.zeros((1, 3)))
    acts = np.zeros((1, 14), dtype=np.int8)
    acts[0, 0] = 1                      # 0.9 * 1.25 >= 1: the habit forms at step 1
    acts[0, 3] = 1                      # acting during the habit changes nothing
    states = simulate_agents(one, n_steps=14, actions=acts, random_state=0).states[0]
    # step:      0    1..8 (8 steps at 1)    9     10    11    12    13
    expected = [0.9] + [1.0] * 8 + [0.95, 0.90, 0.85, 0.80, 0.75]
    np.testing.assert_allclose(states, expected)


def test_random_agents_ignore_actions():
    a = make_agents(30, random_state=2)
    acts = np.ones((30, 52), dtype=np.int8)
    p1 = simulate_agents(a, actions=acts, random_state=5)
    p0 = simulate_agents(a, actions=np.zeros_like(acts), random_state=5)
    rnd = a.types == "random"
    np.testing.assert_array_equal(p1.states[rnd], p0.states[rnd])
    assert not np.allclose(p1.states[~rnd], p0.states[~rnd])


def test_schedules():
    rng = np.random.default_rng(0)
    acts = schedule_actions(2000, 52, rng)
    counts = acts.sum(axis=1)
    assert counts.min() >= 3 and counts.max() <= 24   # 14 apart from offset 13: 13, 27, 41
    for row in acts[:200]:
        gaps = np.diff(np.flatnonzero(row))
        assert len(set(gaps.tolist())) <= 1 and (gaps.size == 0 or 1 <= gaps[0] <= 14)


def test_reproducible_and_bad_input():
    a = simulate_agents(make_agents(12, random_state=3), random_state=4)
    b = simulate_agents(make_agents(12, random_state=3), random_state=4)
    np.testing.assert_array_equal(a.states, b.states)
    with pytest.raises(ValueError, match="n_agents must be a positive integer"):
        make_agents(0)
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 52\)"):
        simulate_agents(make_agents(3), actions=np.zeros((3, 10)))
