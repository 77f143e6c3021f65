import numpy as np
import pytest

from forecast import ARXForecaster, GBMForecaster, KNNForecaster, sliding_windows, walk_forward
from forecast.evaluation import _one_step
from markovtest import as_panel
from policy.synthetic.agents import FEATURES


def brute_walk_forward(f, panel):
    h = f.layout_.history
    err1, err_end = [], []
    for i in range(panel.n_arms):
        s, a = panel.states[i], panel.actions[i]
        for t in range(h - 1, panel.n_steps - 1):
            row = [s[t - k] for k in range(h)] + [a[t - k] for k in range(1, h)] + [a[t]]
            row += [float(v) for v in panel.features[list(FEATURES)].iloc[i]]
            err1.append(abs(f.predict_next([row])[0] - s[t + 1]))
        hist = list(s[:h])
        for t in range(h - 1, panel.n_steps - 1):
            row = [hist[-1 - k] for k in range(h)] + [a[t - k] for k in range(1, h)] + [a[t]]
            row += [float(v) for v in panel.features[list(FEATURES)].iloc[i]]
            nxt = f.predict_next([row])[0]
            hist.append(nxt)
            err_end.append(abs(nxt - s[t + 1]))
    return np.mean(err1), np.mean(err_end)


@pytest.mark.parametrize("model", [ARXForecaster(history=3, features=FEATURES),
                                   KNNForecaster(history=4, features=FEATURES)])
def test_walk_forward_matches_per_arm_loop(model, synthetic_train, synthetic_test):
    f = model.fit(synthetic_train)
    test = synthetic_test.subset(np.arange(10))
    res = walk_forward(f, test)
    mae1, mae_end = brute_walk_forward(f, test)
    assert res.mae_1 == pytest.approx(mae1, abs=1e-12)
    assert res.mae_end == pytest.approx(mae_end, abs=1e-12)
    assert (res.table["start"] == f.layout_.history - 1).all()
    assert "WalkForwardResults" in repr(res)


@pytest.mark.parametrize("model", [
    ARXForecaster(history=3, features=FEATURES, step_index=True),
    ARXForecaster(history=2, action_history=False, target="level", clip=False),
    GBMForecaster(history=3, features=FEATURES, max_iter=10),
    KNNForecaster(history=4, features=FEATURES), KNNForecaster(history=1, weights="uniform"),
    KNNForecaster(history=3, action_history=False, step_index=True)])
def test_one_step_is_predict_to_the_last_bit(model, synthetic_train, synthetic_test):
    """MAE@1's forecasts, one rollout step from each window, against predict on the windows."""
    f = model.fit(synthetic_train)
    w = sliding_windows(synthetic_test, f.layout_)
    got = _one_step(f, w, synthetic_test.arms)
    assert len(got) == len(w.y) > 100
    np.testing.assert_array_equal(got, f.predict_next(w.X))


def test_walk_forward_gaps_and_missing_actions(synthetic_train):
    f = ARXForecaster(history=2).fit(synthetic_train)
    p = as_panel([[0.9, None, 0.8, 0.7, 0.6, None, 0.5]], actions=[[0, 0, 0, 1, 0, 0, 0]])
    res = walk_forward(f, p)
    assert res.table["start"].iloc[0] == 3          # first full window ends at step 3
    assert np.isnan(res.paths[0, :4]).all() and not np.isnan(res.paths[0, 4:]).any()
    assert res.table["n_end"].iloc[0] == 2          # steps 4 and 6 have a true state
    q = as_panel([[0.9, 0.8, 0.7, 0.6]], actions=[[0, 0, None, 0]])
    with pytest.raises(ValueError, match="arm 0, time=2: no action after the start"):
        walk_forward(f, q)


def test_plot(synthetic_train, synthetic_test):
    import matplotlib

    matplotlib.use("Agg")
    f = ARXForecaster(history=3).fit(synthetic_train)
    axes = walk_forward(f, synthetic_test).plot(n_arms=4, threshold=0.25)
    assert len(axes) == 4 and len(axes[0].get_lines()) >= 3


def test_summary_and_frame(synthetic_train, synthetic_test):
    res = walk_forward(ARXForecaster(history=3, features=FEATURES).fit(synthetic_train),
                       synthetic_test)
    frame = res.to_frame()
    assert frame is res.table
    assert frame.columns.tolist() == ["n_1", "mae_1", "start", "n_end", "mae_end"]
    assert len(frame) == synthetic_test.n_arms
    text = res.summary()
    lines = text.splitlines()
    assert lines[0] == (f"Walk-forward errors on {synthetic_test.n_arms} arms: "
                        f"MAE@1 {res.mae_1:.4f}, MAE@end {res.mae_end:.4f}")
    assert f"{int(frame['n_1'].sum())} forecasts" in lines[1]
    assert f"{int(frame['n_end'].sum())} steps scored" in lines[2]
    worst = frame["mae_end"].idxmax()
    assert lines[3] == (f"MAE@end per arm: median {frame['mae_end'].median():.4f}, largest "
                        f"{frame['mae_end'].max():.4f} (arm {worst})")
    assert res.headline() == f"MAE@1 {res.mae_1:.4f}, MAE@end {res.mae_end:.4f}"


def test_the_forecast_plot_labels_its_axes_and_explains_every_line():
    import matplotlib
    import matplotlib.pyplot

    matplotlib.use("Agg")
    from forecast import ARXForecaster, walk_forward
    from policy.synthetic.agents import make_agents, simulate_agents

    panel = simulate_agents(make_agents(20, random_state=0), n_steps=20, random_state=0)
    axes = walk_forward(ARXForecaster(history=3).fit(panel), panel).plot(n_arms=3,
                                                                         threshold=0.25)
    for a in axes:
        assert a.get_xlabel() == "step" and a.get_ylabel().startswith("state")
        assert all(float(t).is_integer() for t in a.get_xticks())
        assert a.get_legend() is None           # the legend is the figure's, below the panels
    labels = [t.get_text() for t in axes[0].figure.legends[0].get_texts()]
    matplotlib.pyplot.close(axes[0].figure)
    assert labels == ["observed state", "forecast (fed back, under the recorded actions)",
                      "action (a call)", "engagement threshold 0.25"]
