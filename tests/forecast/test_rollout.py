import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.linear_model import LinearRegression

from forecast import (
    ARXForecaster,
    GBMForecaster,
    KNNForecaster,
    NextStateForecaster,
    rollout,
    start_windows,
)
from markovtest import as_panel
from policy.synthetic.agents import FEATURES


def literal_rollout(forecaster, panel, plan, horizon, stop_below):
    """Per-arm, per-step loop: build each input row by hand in the documented column order."""
    h = forecaster.layout_.history
    feats = forecaster.layout_.features
    paths = np.full((panel.n_arms, horizon), np.nan)
    stopped = np.full(panel.n_arms, horizon + 1)
    for i in range(panel.n_arms):
        obs = np.flatnonzero(~np.isnan(panel.states[i]))
        t = obs[-1]
        states = list(panel.states[i, : t + 1])
        actions = list(panel.actions[i, :t].astype(float))
        for j in range(horizon):
            a_now = plan[i, j]
            row = [states[-1 - k] for k in range(h)]
            if forecaster.layout_.action_history:
                row += [actions[-1 - k] for k in range(h - 1)]
            row.append(a_now)
            row += [float(panel.features[f].iloc[i]) for f in feats]
            if forecaster.layout_.step_index:
                row.append(t + j)
            s_next = float(forecaster.predict_next(np.array([row]))[0])
            paths[i, j] = s_next
            states.append(s_next)
            actions.append(a_now)
            if stop_below is not None and s_next < stop_below:
                stopped[i] = j + 1
                break
    return paths, stopped


@pytest.mark.parametrize("model", [ARXForecaster(history=4, features=FEATURES),
                                   GBMForecaster(history=3, max_iter=30, step_index=True),
                                   KNNForecaster(history=5, action_history=False)])
@pytest.mark.parametrize("stop_below", [None, 0.25])
def test_batched_rollout_equals_literal_loop(model, stop_below, synthetic_train,
                                             synthetic_test):
    f = model.fit(synthetic_train)
    hist = synthetic_test.subset(np.arange(12))
    hist.states[3, -2:] = np.nan   # a ragged arm: its history ends earlier
    rng = np.random.default_rng(0)
    plan = rng.integers(0, 2, size=(12, 15)).astype(float)
    res = rollout(f, hist, plan, horizon=15, stop_below=stop_below)
    paths, stopped = literal_rollout(f, hist, plan, 15, stop_below)
    np.testing.assert_array_equal(res.paths, paths)
    np.testing.assert_array_equal(res.stopped_at, stopped)


def test_named_plans(synthetic_train, synthetic_test):
    f = ARXForecaster(history=3).fit(synthetic_train)
    once = rollout(f, synthetic_test, "act-once", horizon=5)
    plan = np.zeros((synthetic_test.n_arms, 5))
    plan[:, 0] = 1
    np.testing.assert_array_equal(once.paths, rollout(f, synthetic_test, plan, 5).paths)
    assert (rollout(f, synthetic_test, "never", 5).stopped_at == 6).all()


# skforecast fits its estimator on a DataFrame; ours passes the same columns as an array
@pytest.mark.filterwarnings("ignore:X does not have valid feature names:UserWarning")
def test_rollout_equals_skforecast_recursive_multiseries(synthetic_train):
    sk = pytest.importorskip(
        "skforecast.recursive",
        reason="skforecast (the reference, in the bench extra: it pins pandas < 3) is not "
               "installed; pip install -e '.[test,bench]' runs this comparison")
    h, horizon = 4, 10
    panel = synthetic_train.subset(np.arange(40))
    names = [f"arm{i}" for i in range(panel.n_arms)]
    T = panel.n_steps
    series = pd.DataFrame(panel.states.T, columns=names)
    # skforecast puts exog x[tau] beside y[tau]; ours drives s[t+1] with a[t]: shift by one
    shifted = np.vstack([np.zeros((1, panel.n_arms)), panel.actions.T[:-1]])
    exog = {n: pd.DataFrame({"act": shifted[:, i]}) for i, n in enumerate(names)}
    with warnings.catch_warnings():  # its advice to scale the series; ours are in [0, 1]
        warnings.simplefilter("ignore")
        fc = sk.ForecasterRecursiveMultiSeries(LinearRegression(), lags=h, encoding=None)
        fc.fit(series=series, exog=exog, suppress_warnings=True)
    rng = np.random.default_rng(1)
    plan = rng.integers(0, 2, size=(panel.n_arms, horizon)).astype(float)
    future = {n: pd.DataFrame({"act": plan[i]}, index=pd.RangeIndex(T, T + horizon))
              for i, n in enumerate(names)}
    theirs = fc.predict(steps=horizon, exog=future, suppress_warnings=True)
    if "level" in theirs.columns:   # long format: one row per (step, series)
        theirs = theirs.pivot(columns="level", values="pred")[names]
    ours_f = NextStateForecaster(LinearRegression(), history=h, action_history=False,
                                 clip=False).fit(panel)
    ours_f.regressor_ = fc.estimator   # the same fitted estimator
    ours = rollout(ours_f, panel, plan, horizon=horizon)
    np.testing.assert_allclose(ours.paths, theirs.to_numpy().T, rtol=0, atol=1e-12)


def test_rollout_bad_input(synthetic_train):
    f = ARXForecaster(history=3).fit(synthetic_train)
    short = as_panel([[0.5, 0.4], [0.3, 0.3]], actions=[[0, 0], [0, 0]])
    with pytest.raises(ValueError, match="2 arm.* lack 3 consecutive observed states"):
        rollout(f, short)
    with pytest.raises(ValueError, match="horizon must be a positive integer"):
        rollout(f, synthetic_train, horizon=0)
    with pytest.raises(ValueError, match="plan must be 'act-once', 'never' or an array"):
        rollout(f, synthetic_train, plan="sometimes")
    with pytest.raises(ValueError, match="plan actions must be 0 or 1"):
        rollout(f, synthetic_train, plan=np.full(3, 2), horizon=3)
    with pytest.raises(ValueError, match="not fitted"):
        rollout(ARXForecaster(), synthetic_train)
    h = start_windows(f, synthetic_train)
    assert h.states.shape == (synthetic_train.n_arms, 3)
