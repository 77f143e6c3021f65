import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from forecast import ARXForecaster, StateScale, save_model
from policy import Columns, fit_deployment, load_deployment, read_panel
from policy.deploy.deployment import save_deployment

COLS = Columns("id", "week", "secs", "called")


def frame(n_arms=4, n_steps=10, seed=0):
    rng = np.random.default_rng(seed)
    rows = [{"id": i, "week": t, "secs": float(rng.integers(0, 121)),
             "called": int(rng.random() < 0.1)} for i in range(n_arms) for t in range(n_steps)]
    return pd.DataFrame(rows)


@given(st.floats(-1e3, 1e3), st.floats(1e-3, 1e3), st.booleans(), st.floats(0, 1))
def test_scale_round_trip(low, width, log, u):
    sc = StateScale(low, low + width, log)
    x = sc.to_raw(u)
    assert sc.to_unit(min(max(x, low), low + width)) == pytest.approx(u, abs=1e-9)


def test_scale_refuses_outside_and_bad_ranges():
    with pytest.raises(ValueError, match="outside the declared scale"):
        StateScale(0, 120).to_unit([130])
    with pytest.raises(ValueError, match="high > low"):
        StateScale(5, 5)
    with pytest.raises(ValueError, match="finite"):
        StateScale(0, float("inf"))


def test_read_panel_names_the_state_outside_the_scale():
    df = frame()
    df.loc[7, "secs"] = 500
    with pytest.raises(ValueError, match=r"1 state\(s\) outside the declared scale \[0, 120\]: "
                                         r"500 at arm 0, week=7"):
        read_panel(df, COLS, StateScale(0, 120))


def test_missing_action_is_kept_unless_asked():
    df = frame()
    df["called"] = df["called"].astype(object)
    df.loc[3, "called"] = None
    assert read_panel(df, COLS, StateScale(0, 120)).actions[0, 3] == -1
    assert read_panel(df, COLS, StateScale(0, 120), missing_action="0").actions[0, 3] == 0


def test_fit_save_load_round_trip(tmp_path):
    f, dep = fit_deployment(frame(), COLS, StateScale(0, 120), "arx", 3, threshold=30)
    path = tmp_path / "m.skops"
    save_deployment(f, dep, path)
    f2, dep2 = load_deployment(path)
    assert dep2 == dep and dep2.unit_threshold() == 0.25
    X = np.random.default_rng(0).random((5, len(f.layout_.names)))
    np.testing.assert_array_equal(f.predict_next(X), f2.predict_next(X))


def test_plain_forecaster_file_is_not_a_deployment(tmp_path):
    f, _ = fit_deployment(frame(), COLS, StateScale(0, 120), "arx", 3)
    save_model(f, tmp_path / "plain.skops")
    with pytest.raises(ValueError, match="no column and scale description"):
        load_deployment(tmp_path / "plain.skops")


def test_model_for_other_columns():
    f, dep = fit_deployment(frame(), COLS, StateScale(0, 120), "arx", 3)
    other = frame().rename(columns={"secs": "seconds"})
    with pytest.raises(ValueError, match="fitted on columns .* lack 'secs'"):
        dep.read(other)


def test_threshold_outside_scale_and_unknown_model():
    with pytest.raises(ValueError, match="outside the state scale"):
        fit_deployment(frame(), COLS, StateScale(0, 120), "arx", 3, threshold=200)
    with pytest.raises(ValueError, match="unknown forecaster"):
        fit_deployment(frame(), COLS, StateScale(0, 120), "lstm", 3)


def test_fit_uses_every_complete_window():
    f, dep = fit_deployment(frame(4, 10), COLS, StateScale(0, 120), "arx", 3)
    assert dep.info["windows"] == 4 * (10 - 3) and isinstance(f, ARXForecaster)


def test_call_list_in_own_terms_refuses_a_column_named_like_one_of_tari_s():
    from policy import CallList, Deployment

    dep = Deployment(Columns("id", "reason", "secs", "called"), StateScale(0, 120))
    empty = CallList(pd.DataFrame(columns=["rank", "arm", "time", "state", "tari_index",
                                           "steps_if_called", "steps_if_not"]),
                     pd.DataFrame(columns=["arm", "reason"]), 0, 0)
    with pytest.raises(ValueError, match=r"column 'reason' of the data has the name of a "
                                         r"column tari rank writes"):
        dep.in_own_terms(empty, 52)
