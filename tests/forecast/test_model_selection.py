import numpy as np
import pytest
import statsmodels.api as sm
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, cross_validate
from sklearn.utils.estimator_checks import (
    check_do_not_raise_errors_in_init_or_set_params,
    check_estimator_cloneable,
    check_estimator_repr,
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_set_params,
)

from forecast import (
    FORECASTERS,
    ArmKFold,
    ARXForecaster,
    KNNForecaster,
    RolloutScorer,
    make_forecaster,
    select_forecaster,
    sliding_windows,
    walk_forward,
)
from forecast.model_selection import rollout_errors
from markovtest import as_panel
from markovtest.heldout import folds_by_arm

PHI = (0.3, 0.2, 0.35)      # AR(3) on the deviation from 0.5; stationary (sum < 1)


def ar_panel(n_arms=40, n_steps=40, seed=0):
    """States 0.5 + x, x[t+1] = sum_j PHI[j] x[t-j] + 0.06 a[t] + noise: the true history is 3."""
    rng = np.random.default_rng(seed)
    a = (rng.random((n_arms, n_steps)) < 0.3).astype(int)
    x = np.zeros((n_arms, n_steps + 20))
    x[:, :3] = rng.normal(0, 0.1, (n_arms, 3))
    acts = np.hstack([np.zeros((n_arms, 20), dtype=int), a])
    for t in range(2, n_steps + 19):
        x[:, t + 1] = (PHI[0] * x[:, t] + PHI[1] * x[:, t - 1] + PHI[2] * x[:, t - 2]
                       + 0.06 * acts[:, t] + rng.normal(0, 0.05, n_arms))
    return as_panel(np.clip(0.5 + x[:, 20:], 0, 1), actions=a)


@pytest.fixture(scope="module")
def ar():
    return ar_panel()


def brute_errors(f, panel, horizon, origin_history=None):
    """Every scored rollout forecast, (arm, error), by a per-origin loop on predict_next."""
    h = f.layout_.history
    need = origin_history or h
    s, a = panel.states, panel.actions
    out = []
    for i in range(panel.n_arms):
        for t in range(need - 1, panel.n_steps - 1):
            window = s[i, t - need + 1: t + 1]
            past = a[i, t - need + 1: t]
            if np.isnan(window).any() or np.isnan(s[i, t + 1]) or a[i, t] < 0 or \
                    (f.layout_.action_history or origin_history) and (past < 0).any():
                continue
            states = [s[i, t - k] for k in range(h)]
            acts = [a[i, t - k] for k in range(1, h)]
            for j in range(horizon):
                step = t + j
                if step + 1 > panel.n_steps - 1 or a[i, step] < 0:
                    break
                row = states + (acts if f.layout_.action_history else []) + [a[i, step]]
                nxt = f.predict_next([row])[0]
                if not np.isnan(s[i, step + 1]):
                    out.append((i, abs(nxt - s[i, step + 1])))
                states = [nxt] + states[:-1]
                acts = ([a[i, step]] + acts[:-1]) if acts else acts
    return np.array(out)


def gappy_panel():
    rng = np.random.default_rng(5)
    s = rng.uniform(0.2, 0.9, (6, 14))
    s[1, 4] = np.nan
    s[3, 9:] = np.nan
    a = (rng.random((6, 14)) < 0.3).astype(float)
    a[2, 6] = np.nan                   # a missing action stops the rollouts that reach it
    return as_panel(s, actions=a)


@pytest.mark.parametrize("model", [ARXForecaster(history=2),
                                   ARXForecaster(history=3, action_history=False),
                                   KNNForecaster(history=2, n_neighbors=3)])
@pytest.mark.parametrize("origin_history", [None, 4])
def test_rollout_errors_match_a_per_origin_loop(model, origin_history):
    panel = gappy_panel()
    f = model.fit(ar_panel(10, 20))
    sums, counts = rollout_errors(f, panel, horizon=4, origin_history=origin_history)
    ref = brute_errors(f, panel, 4, origin_history)
    arm = ref[:, 0].astype(int)
    np.testing.assert_array_equal(counts, np.bincount(arm, minlength=6))
    np.testing.assert_allclose(sums, np.bincount(arm, weights=ref[:, 1], minlength=6),
                               rtol=0, atol=1e-12)
    score = RolloutScorer(4, origin_history)(f, panel)
    assert score == pytest.approx(-ref[:, 1].mean(), abs=1e-12)


def test_a_horizon_past_the_panel_scores_to_its_end():
    panel = gappy_panel()
    f = ARXForecaster(history=2).fit(ar_panel(10, 20))
    ref = brute_errors(f, panel, 100)
    sums, counts = rollout_errors(f, panel, horizon=100)
    assert counts.sum() == len(ref)
    assert sums.sum() == pytest.approx(ref[:, 1].sum(), abs=1e-12)


def test_one_step_score_is_walk_forwards_mae_1(ar):
    f = ARXForecaster(history=3).fit(ar[np.arange(20)])
    held = ar[np.arange(20, 40)]
    assert RolloutScorer(horizon=1)(f, held) == pytest.approx(-walk_forward(f, held).mae_1,
                                                              abs=1e-12)


def test_grid_search_picks_the_true_history(ar):
    search = GridSearchCV(ARXForecaster(interactions=False), {"history": [1, 2, 3]},
                          cv=ArmKFold(4), scoring=RolloutScorer(horizon=10, origin_history=3))
    search.fit(ar)
    assert search.best_params_ == {"history": 3}
    assert search.best_estimator_.n_train_ == sliding_windows(ar, search.best_estimator_
                                                              .layout_).X.shape[0]
    scores = search.cv_results_["mean_test_score"]
    assert scores[2] > scores[1] > scores[0]


class RecordingARX(ARXForecaster):
    def fit(self, X, y=None):
        super().fit(X, y)
        self.fitted_arms_ = np.asarray(X.arms)
        self.fitted_window_arms_ = X.arms[sliding_windows(X, self.layout_).arm]
        return self


def test_no_arm_has_windows_in_both_train_and_test_folds(ar):
    seen = []
    scorer = RolloutScorer(horizon=3)

    def recording(est, X, y=None):
        seen.append((est.fitted_window_arms_, np.asarray(X.arms)))
        return scorer(est, X, y)

    groups = np.arange(ar.n_arms) // 2          # pairs of arms held out together
    search = GridSearchCV(RecordingARX(), {"history": [2, 3]}, cv=ArmKFold(5),
                          scoring=recording, refit=False).fit(ar, groups=groups)
    assert len(seen) == 2 * 5 == len(search.cv_results_["params"]) * 5
    for train_windows, test_arms in seen:
        assert np.intersect1d(train_windows, test_arms).size == 0
        assert set(groups[test_arms]).isdisjoint(groups[np.unique(train_windows)])
    tested = np.concatenate([t for _, t in seen[:5]])
    assert sorted(tested.tolist()) == list(range(ar.n_arms))   # each arm held out once


def test_arm_folds_partition_the_arms_and_follow_the_seed(ar):
    folds = list(ArmKFold(4, random_state=3).split(ar))
    tests = np.concatenate([t for _, t in folds])
    assert sorted(tests.tolist()) == list(range(ar.n_arms))
    for train, test in folds:
        assert np.intersect1d(train, test).size == 0 and len(train) + len(test) == ar.n_arms
    again = list(ArmKFold(4, random_state=3).split(ar))
    assert all(np.array_equal(t, u) for (_, t), (_, u) in zip(folds, again, strict=True))
    other = list(ArmKFold(4, random_state=4).split(ar))
    assert not all(np.array_equal(t, u) for (_, t), (_, u) in zip(folds, other, strict=True))
    assert ArmKFold(4).get_n_splits() == 4
    # the folds of markovtest's held-out log-likelihood for the same seed
    same = [np.sort(f) for f in folds_by_arm(ar.n_arms, 4, 3)]
    assert all(np.array_equal(t, u) for (_, t), u in zip(folds, same, strict=True))


def test_cross_validate_takes_a_panel(ar):
    res = cross_validate(make_forecaster("knn", 2), ar, cv=ArmKFold(3),
                         scoring=RolloutScorer(horizon=2))
    assert res["test_score"].shape == (3,) and (res["test_score"] < 0).all()


@pytest.mark.parametrize("kind", list(FORECASTERS))
def test_every_kind_clones_and_sets_params(kind):
    est = make_forecaster(kind, 3)
    name = type(est).__name__
    check_parameters_default_constructible(name, est)
    check_no_attributes_set_in_init(name, est)
    check_get_params_invariance(name, est)
    check_set_params(name, est)
    check_estimator_cloneable(name, est)
    check_estimator_repr(name, est)
    check_do_not_raise_errors_in_init_or_set_params(name, est)
    twin = clone(est).set_params(history=5)
    assert twin.history == 5 and est.history == 3
    assert clone(twin).get_params() == twin.get_params()
    assert not hasattr(clone(est.fit(ar_panel(6, 12))), "layout_")


def test_select_forecaster_chooses_the_true_history_within_one_se(ar):
    sel = select_forecaster(ar, kinds=["arx"], histories=[1, 2, 3, 6], cv=4, horizon=10)
    assert sel.chosen == ("arx", 3)
    assert sel.table.loc[("arx", 1), "gap"] > sel.table.loc[("arx", 1), "gap_se"]
    assert "chose arx, history 3" in sel.summary() and "longest" not in sel.reason()
    edge = select_forecaster(ar, kinds=["arx"], histories=[1, 3], cv=4, horizon=10)
    assert edge.chosen == ("arx", 3)
    assert edge.reason().endswith("; it is the longest history tried, and a longer one may "
                                  "do better")


def test_selection_errors_and_se_match_statsmodels_cluster_se():
    panel = ar_panel(9, 20, seed=1)
    sel = select_forecaster(panel, kinds=["arx", "knn"], histories=[1, 2], cv=3, horizon=4,
                            random_state=7)
    for kind in ("arx", "knn"):
        for h in (1, 2):
            rows = []
            for train, test in ArmKFold(3, random_state=7).split(panel):
                f = make_forecaster(kind, h).fit(panel[train])
                ref = brute_errors(f, panel[test], 4, origin_history=2)
                rows.append(np.column_stack([test[ref[:, 0].astype(int)], ref[:, 1]]))
            arm, err = np.vstack(rows).T
            ols = sm.OLS(err, np.ones_like(err)).fit(cov_type="cluster",
                                                     cov_kwds={"groups": arm.astype(int)})
            row = sel.table.loc[(kind, h)]
            assert row["error"] == pytest.approx(err.mean(), abs=1e-12)
            assert row["se"] == pytest.approx(ols.bse[0], rel=1e-9)
    best = sel.table["error"].idxmin()
    assert sel.best == best
    np.testing.assert_allclose(sel.table["gap"], sel.table["error"] - sel.table["error"].min(),
                               atol=1e-12)


@pytest.mark.parametrize("call, message", [
    (lambda p: ArmKFold(1), r"n_splits must be an integer >= 2; got 1"),
    (lambda p: list(ArmKFold(5).split(p[np.arange(3)])), r"n_splits=5 folds need at least 5 "
                                                          r"arms; X has 3"),
    (lambda p: list(ArmKFold(2).split(p, groups=[0, 1])), r"groups must have one label per "
                                                          r"arm \(40\)"),
    (lambda p: list(ArmKFold(3).split(p, groups=[0, 1] * 20)), r"at least 3 groups; X has 2"),
    (lambda p: select_forecaster(p, kinds=["lstm"]), r"unknown forecaster 'lstm'"),
    (lambda p: select_forecaster(p, histories=[2, 2]), r"histories must be non-empty without "
                                                       r"repeats; got \[2, 2\]"),
    (lambda p: select_forecaster(p, histories=[]), r"histories must be non-empty"),
    (lambda p: select_forecaster(p, histories=[0]), r"each history must be an integer >= 1"),
    (lambda p: select_forecaster(p, cv=1), r"cv must be an integer >= 2; got 1"),
    (lambda p: select_forecaster(p, cv=41), r"cv=41 folds need at least 41 arms \(each fold "
                                            r"holds out whole arms\); the data have 40"),
    (lambda p: select_forecaster(p, horizon=0), r"horizon must be a positive integer"),
    (lambda p: RolloutScorer(3, origin_history=2)(ARXForecaster(history=3).fit(p), p),
     r"origin_history must be at least the forecaster's history 3; got 2"),
    (lambda p: RolloutScorer(3)(ARXForecaster(history=3).fit(p), p, np.zeros(3)),
     r"y must be None"),
])
def test_errors_name_the_bad_value(call, message, ar):
    with pytest.raises(ValueError, match=message):
        call(ar)


def test_scorer_refuses_an_array():
    f = ARXForecaster(history=1).fit(ar_panel(5, 10))
    with pytest.raises(TypeError, match="X must be a markovtest.Panel of held-out arms; got "
                                        "ndarray"):
        RolloutScorer(2)(f, np.zeros((3, 3)))
