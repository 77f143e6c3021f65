import numpy as np
import pandas as pd
import pytest

from markovtest import Panel, as_panel
from markovtest.datasets import load_heartsteps
from markovtest.tables import read_table


def frame(**cols):
    base = {"id": [1, 1, 1, 2, 2], "week": [0, 1, 2, 0, 1],
            "secs": [0.5, 0.2, 0.9, 0.1, 0.0], "called": [0, 1, 0, 0, 1]}
    base.update(cols)
    return pd.DataFrame(base)


def test_from_frame_ragged_and_roundtrip():
    df = frame(week=[0, 1, 3, 0, 1])
    p = Panel.from_frame(df, arm="id", time="week", state="secs", action="called")
    assert p.states.shape == (2, 4)
    assert np.isnan(p.states[0, 2]) and np.isnan(p.states[1, 2:]).all()
    assert p.actions.tolist() == [[0, 1, -1, 0], [0, 1, -1, -1]]
    back = p.to_frame()
    pd.testing.assert_frame_equal(back[["id", "week", "secs"]], df[["id", "week", "secs"]],
                                  check_dtype=False)
    assert back["called"].tolist() == df["called"].tolist()


def test_from_frame_missing_values_and_true_false_text():
    df = frame(called=["True", "False", None, "true", "0"], secs=[0.5, None, 0.9, 0.1, 0.0])
    p = Panel.from_frame(df, arm="id", time="week", state="secs", action="called")
    assert p.actions.tolist() == [[1, 0, -1], [1, 0, -1]]
    assert np.isnan(p.states[0, 1])
    rt = Panel.from_frame(p.to_frame(), arm="id", time="week", state="secs", action="called")
    np.testing.assert_array_equal(rt.actions, p.actions)
    np.testing.assert_array_equal(rt.states, p.states)


def test_from_frame_features_and_labels():
    df = frame(secs=["lo", "hi", "hi", "lo", "lo"], group=["a", "a", "a", "b", "b"])
    p = Panel.from_frame(df, arm="id", time="week", state="secs", features=["group"])
    assert p.categories == ("hi", "lo")
    assert p.features["group"].tolist() == ["a", "b"]
    assert p.to_frame()["secs"].tolist() == df["secs"].tolist()


def test_numbers_written_as_text_are_numeric():
    p = Panel.from_frame(frame(secs=["0.5", "0.2", "0.9", "0.1", "0"]), arm="id", time="week",
                         state="secs")
    assert p.categories is None and p.states[0, 0] == 0.5


@pytest.mark.parametrize(
    ("df", "kwargs", "match"),
    [
        (frame(), {"state": "sec"}, r"column\(s\) 'sec' not found; the data has columns 'id'"),
        (frame(), {"action": "call"}, r"column\(s\) 'call' not found"),
        (frame(id=[1, 1, 1, 2, 1], week=[0, 1, 2, 0, 1]), {},
         r"duplicate \(arm, time\) rows: id=1, week=1 appears 2 times: rows 2, 5 of the data "
         r"\(lines 3, 6 of a CSV file, its header being line 1\)$"),
        (frame(id=[2, 1, 1, 2, 1], week=[0, 1, 0, 0, 1]), {},   # the first pair's own rows
         r"id=2, week=0 appears 2 times: rows 1, 4 of the data \(lines 2, 5 of"),
        (frame(called=[0, 1, 2, 0, 1]), {}, r"action column 'called' must be 0 or 1 .*found 2 "
         r"\(arm 1, week=2\)"),
        (frame(called=["no call", 1, 0, 0, 1]), {}, "must be 0 or 1 .*found 'no call'"),
        (frame(secs=[0.5, "fast", 0.9, 0.1, 0.0]), {},
         r"state column 'secs' mixes numbers and text: 1 of 5 values is text, 'fast' \(arm 1, "
         r"week=1\); fix these values$"),
        (frame(id=[1, None, 1, 2, 2]), {}, "column 'id' has a missing value at row 2 of the data"),
        (frame().iloc[:0], {}, "the data are empty"),
        (frame(group=[1, 2, 1, 3, 3]), {"features": ["group"]},
         r"feature column 'group' varies within arm 1 \(1 and 2\); features must be static"),
        (frame(age=[30, 30, 30, 41, "unknown"]), {"features": ["age"]},   # a typo in one row
         r"feature column 'age' varies within arm 2 \(41 and 'unknown'\)"),
        # the time column: integers, or dates with a stated step; never text sorted as text
        (frame(week=[0, 1, "w5", 0, 1]), {},
         r"time column 'week' must hold integers \(or dates\) only; arm 1 has 'w5' at row 3 of "
         r"the data \(line 4 of a CSV file, its header being line 1\)$"),
        (frame(week=["0", "1", "w5", "0", "1"]), {}, r"arm 1 has 'w5' at row 3 of the data"),
        (frame(week=[0, 1, 2.5, 0, 1]), {},
         r"time column 'week' must hold whole numbers \(integer steps\); arm 1 has 2.5 at row "
         r"3 of"),
        (frame(week=["mon", "tue", "wed", "mon", "tue"]), {},
         r"must hold integers or dates; arm 1 has 'mon' at row 1 of"),
        (frame(week=[False, True, False, True, False], id=[1, 1, 2, 2, 3]), {},
         "must hold integers or dates; arm 1 has False at row 1 of"),
        (frame(week=["2024-01-01", "2024-01-08", "x", "2024-01-01", "2024-01-08"]), {},
         r"must hold dates only \(ISO format, e.g. 2024-01-31\); arm 1 has 'x' at row 3 of"),
        (frame(week=pd.to_datetime(["2024-01-01", "2024-01-08", "2024-01-15"] * 2)[:5]), {},
         r"time column 'week' holds dates; give time_step \(a pandas frequency"),
        (frame(week=pd.to_datetime(["2024-01-01", "2024-01-08", "2024-01-10", "2024-01-01",
                                    "2024-01-08"])), {"time_step": "7D"},
         r"must hold dates every '7D' from '2024-01-01 00:00:00'; arm 1 has "
         r"Timestamp\('2024-01-10 00:00:00'\) at row 3 of"),
        (frame(week=pd.to_datetime(["2024-01-02"] * 3 + ["2024-01-09"] * 2)),
         {"time_step": "W-MON", "id": None}, r"is not on the 'W-MON' grid"),
        (frame(), {"time_step": "7D"}, "time_step is for dates; time column 'week' holds "
         "integers"),
        (frame(week=pd.to_datetime(["2024-01-01"] * 5)), {"time_step": "weekly", "id": None},
         r"time_step 'weekly' is not a pandas frequency"),
    ],
)
def test_from_frame_bad_input(df, kwargs, match):
    args = {"arm": "id", "time": "week", "state": "secs", "action": "called", **kwargs}
    if args.get("id", "") is None:          # one arm per row: dates repeat across arms
        df = df.assign(id=range(len(df)))
        del args["id"]
    with pytest.raises(ValueError, match=match):
        Panel.from_frame(df, **args)


def test_dates_with_a_step_are_a_grid_with_gaps():
    days = pd.to_datetime(["2024-01-01", "2024-01-08", "2024-01-22", "2024-01-08"])
    df = pd.DataFrame({"id": [1, 1, 1, 2], "week": days, "secs": [0.5, 0.2, 0.9, 0.1]})
    p = Panel.from_frame(df, arm="id", time="week", state="secs", time_step="7D")
    assert pd.DatetimeIndex(p.times).equals(pd.date_range("2024-01-01", periods=4, freq="7D"))
    assert p.where(0, 2) == "arm 1, week=Timestamp('2024-01-15 00:00:00')"
    assert np.isnan(p.states[0, 2]) and p.states[1, 1] == 0.1
    text = Panel.from_frame(df.assign(week=days.strftime("%Y-%m-%d")), arm="id", time="week",
                            state="secs", time_step="W-MON")
    np.testing.assert_array_equal(text.states, p.states)
    months = df.assign(week=pd.to_datetime(["2024-01-01", "2024-02-01", "2024-04-01",
                                            "2024-02-01"]))
    assert Panel.from_frame(months, arm="id", time="week", state="secs",
                            time_step="MS").n_steps == 4


def test_integer_times_in_any_order_and_as_text_sort_as_numbers():
    df = frame(week=["10", "2", "1", "0", "1"])
    p = Panel.from_frame(df, arm="id", time="week", state="secs")
    assert p.times.tolist() == list(range(11))
    assert p.states[0, 10] == 0.5 and p.states[0, 2] == 0.2


def test_whole_number_states_with_many_values_are_refused_as_symbols():
    from markovtest import discretize, select_order

    rng = np.random.default_rng(0)
    secs = rng.integers(0, 121, size=(20, 15)).astype(float)   # seconds, whole numbers
    with pytest.raises(ValueError, match=r"states take 11[0-9] distinct whole-number values "
                       r"\(from 0 to 120\).*markovtest.discretize \(threshold, bins or "
                       r"quantiles\), or pass state_type='categorical'"):
        select_order(secs, max_order=7)
    assert select_order(discretize(secs, threshold=30), max_order=2).nobs == 20 * 13
    # up to 20 whole-number symbols are a chain's alphabet
    assert select_order(secs % 20, max_order=1).counts.k == 20


def test_numeric_state_type_refuses_text():
    with pytest.raises(ValueError, match=r"must be numeric: 5 of 5 values are text, 'x' \(arm 1, "
                       r"week=0\), 'y' \(arm 1, week=1\), 'x' \(arm 1, week=2\), \.\.\.; pass "
                       r"state_type='categorical' to treat every value as a label$"):
        Panel.from_frame(frame(secs=["x", "y", "x", "y", "x"]), arm="id", time="week",
                         state="secs", state_type="numeric")
    with pytest.raises(ValueError, match=r"must be numeric: 1 of 5 values is text, 'x' \(arm 2, "
                       r"week=1\); fix these values$"):
        Panel.from_frame(frame(secs=["1", 2, 3, 4, "x"]), arm="id", time="week",
                         state="secs", state_type="numeric")


def _steps(n_arms=50, n_steps=20):
    """Whole-number states of ``n_arms`` arms over ``n_steps`` weeks, as a CSV reads them."""
    rng = np.random.default_rng(3)
    return pd.DataFrame({"id": np.repeat([f"a{i:02d}" for i in range(n_arms)], n_steps),
                         "week": np.tile(np.arange(n_steps), n_arms),
                         "steps": rng.integers(0, 60, n_arms * n_steps)}).astype(object)


@pytest.mark.parametrize("where", [[417], [5, 417, 808], [5, 9, 417, 808, 999]])
def test_a_typo_among_numbers_is_named_with_its_arm_and_time(where):
    """Not the first text value nor the advice to read labels: the typos, where they are."""
    df = _steps()
    df.loc[where, "steps"] = [f"4O{i}" for i in range(len(where))]
    df.loc[3, "steps"] = None                  # a missing state is neither kind
    shown = ", ".join(f"'4O{i}' \\(arm '{df.id[r]}', week={df.week[r]}\\)"
                      for i, r in enumerate(where[:3]))
    more = ", \\.\\.\\." if len(where) > 3 else ""
    verb = "is" if len(where) == 1 else "are"
    with pytest.raises(ValueError, match=f"^state column 'steps' mixes numbers and text: "
                       f"{len(where)} of 999 values {verb} text, {shown}{more}; fix these "
                       "values$"):
        Panel.from_frame(df, arm="id", time="week", state="steps")


@pytest.mark.parametrize("n_numbers", [1, 2])
def test_a_number_among_labels_is_named_and_labels_are_advised(n_numbers):
    df = _steps().assign(steps=lambda d: np.where(d.steps.astype(int) % 2, "low", "high"))
    df = df.astype({"steps": object})
    rows = [333, 650][:n_numbers]
    df.loc[rows, "steps"] = 7
    what = "is a number, 7" if n_numbers == 1 else "are numbers, 7"
    with pytest.raises(ValueError, match=f"^state column 'steps' mixes numbers and text: "
                       f"{n_numbers} of 1,000 values {what} \\(arm '{df.id[333]}', week="
                       f"{df.week[333]}\\).*; pass state_type='categorical' to treat every "
                       "value as a label$"):
        Panel.from_frame(df, arm="id", time="week", state="steps")
    labels = Panel.from_frame(df, arm="id", time="week", state="steps",
                              state_type="categorical").categories
    assert labels == (7, "high", "low")


@pytest.mark.slow
def test_one_text_value_in_a_large_csv_is_an_error_not_a_warning(tmp_path):
    # pandas reads a large file in pieces and warns (DtypeWarning) when one piece of a
    # column holds text; the reader must leave that to the error (one line on stderr)
    n = 400_000
    rows = pd.DataFrame({"id": np.arange(n) // 10, "week": np.arange(n) % 10,
                         "secs": (np.arange(n) % 120).astype(object)})
    rows.loc[n - 7, "secs"] = "abc"
    rows.to_csv(tmp_path / "big.csv", index=False)
    with pytest.raises(ValueError, match=r"state column 'secs' mixes numbers and text: 1 of "
                       r"400,000 values is text, 'abc' \(arm 39999, week=3\); fix these values"):
        Panel.read(tmp_path / "big.csv", arm="id", time="week", state="secs")
    from markovtest.tables import read_blocks
    blocks = read_blocks(str(tmp_path / "big.csv"), ["id", "week", "secs"], 350_000)
    assert sum(len(b) for b in blocks) == n        # and the block reader does not warn


def test_as_panel_inputs():
    assert as_panel(np.array([[0, 1], [1, 1]])).n_arms == 2
    assert as_panel(pd.Series([0, 1, 1])).n_arms == 1
    assert as_panel([np.array([0, 1]), [1]]).states.shape == (2, 2)
    with pytest.raises(ValueError, match="data are empty"):
        as_panel([])
    with pytest.raises(ValueError, match="mixes sequences and single symbols"):
        as_panel([[0, 1], 1])
    with pytest.raises(ValueError, match=r"^states mix numbers and text: 1 of 3 values is "
                       r"text, 'a' \(arm 0, position 1\); fix these values$"):
        as_panel([0, "a", 1])
    with pytest.raises(ValueError, match=r"^states mix numbers and text: 2 of 6 values are "
                       r"numbers, 1 \(arm 1, position 0\), 0 \(arm 1, position 2\); give every "
                       r"symbol as a label \(a string\)$"):
        as_panel([["a", "b", None, "a"], [1, "b", 0]])
    with pytest.raises(ValueError, match="actions must be 0 or 1"):
        as_panel([0, 1, 1], actions=[0, 1, 5])
    with pytest.raises(ValueError, match="same layout"):
        as_panel([0, 1, 1], actions=[0, 1])
    with pytest.raises(TypeError, match="Panel.from_frame"):
        as_panel(frame())
    with pytest.raises(ValueError, match="must not be given separately"):
        as_panel(as_panel([0, 1]), actions=[0, 1])
    with pytest.raises(ValueError, match="states contain infinite values"):
        Panel([[0.0, np.inf]])
    with pytest.raises(ValueError, match=r"categorical states must be integer codes in 0..1"):
        Panel([[0.0, 2.0]], categories=["a", "b"])


def test_read_table_errors(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        read_table(tmp_path / "nope.csv")
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(ValueError, match="is empty"):
        read_table(empty)
    semi = tmp_path / "semi.csv"
    semi.write_text("id;week;secs\n1;0;0.5\n")
    with pytest.raises(ValueError, match="single column 'id;week;secs': is it comma-separated"):
        read_table(semi)
    latin = tmp_path / "latin.csv"
    latin.write_bytes("id,s\n1,caf\xe9\n".encode("latin-1"))
    with pytest.raises(ValueError, match="is not UTF-8 text"):
        read_table(latin)
    pq = tmp_path / "bad.parquet"
    pq.write_bytes(b"not parquet")
    with pytest.raises(ValueError, match="cannot read .* as a table"):
        read_table(pq)


def test_parquet_roundtrip(tmp_path):
    pytest.importorskip("pyarrow")
    frame().to_parquet(tmp_path / "x.parquet")
    p = Panel.read(tmp_path / "x.parquet", arm="id", time="week", state="secs", action="called")
    assert p.n_arms == 2


def test_heartsteps_panel_facts():
    p = load_heartsteps()
    df = load_heartsteps(as_frame=True)
    assert p.n_arms == 37 and int(p.present.sum()) == len(df) == 8274
    assert int(np.isnan(p.states[p.present]).sum()) == int(df["jbsteps30"].isna().sum())
    assert int((p.actions[p.present] < 0).sum()) == int(df["send"].isna().sum()) == 735


def test_panel_is_indexed_by_arm_for_scikit_learn():
    from sklearn.model_selection import train_test_split

    p = as_panel(np.arange(24, dtype=float).reshape(6, 4) / 24, actions=np.zeros((6, 4)))
    assert p.shape == (6, 4) and len(p) == 6
    assert isinstance(p[[1, 3]], Panel)
    np.testing.assert_array_equal(p[[1, 3], ...].states, p.states[[1, 3]])
    np.testing.assert_array_equal(p[p.arms > 3].arms, [4, 5])
    np.testing.assert_array_equal(p[1:3].arms, [1, 2])
    train, test = train_test_split(p, test_size=2, random_state=0)
    assert isinstance(test, Panel) and test.n_arms == 2
    assert sorted([*train.arms, *test.arms]) == list(range(6))
    np.testing.assert_array_equal(test.states, p.states[test.arms])
    with pytest.raises(TypeError, match=r"got the integer 2 \(one arm is panel\[\[2\]\]\)"):
        p[2]
    with pytest.raises(TypeError, match=r"indexed by its arms only"):
        p[:, 3]
