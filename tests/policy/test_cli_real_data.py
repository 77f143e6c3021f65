"""tari fit / rank / evaluate as a new user runs them, good and bad input."""

import pandas as pd
import pytest

from policy.cli import main

from .programme import COLS, history_frame


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("real")
    df = history_frame()
    df.to_csv(d / "history.csv", index=False)
    assert main(["fit", str(d / "history.csv"), *COLS, "--threshold", "30", "--history", "4",
                 "--output", str(d / "m.skops")]) == 0
    return d, df


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_fit_rank_evaluate(files, capsys, tmp_path):
    d, df = files
    code, out, err = run(["rank", str(d / "history.csv"), "--model", str(d / "m.skops"),
                          "--budget", "0.1", "--horizon", "12",
                          "--output", str(tmp_path / "calls.csv")], capsys)
    assert code == 0, err
    calls = pd.read_csv(tmp_path / "calls.csv")
    assert len(calls) == 3 and calls["rank"].tolist() == [1, 2, 3]
    assert calls.columns.tolist() == ["rank", "id", "week", "secs", "tari_index",
                                      "steps_if_called", "steps_if_not", "reason"]
    last = df.sort_values("week").groupby("id")[["week", "secs"]].last()
    assert calls.secs.to_numpy() == pytest.approx(last.secs.loc[calls.id].to_numpy(),
                                                  rel=1e-11)   # the recorded values
    assert calls.week.tolist() == last.week.loc[calls.id].tolist()
    assert (calls.tari_index == calls.steps_if_called / calls.steps_if_not).all()
    for row in calls.itertuples():
        assert row.reason.startswith("forecast engaged for ")
        assert f"rank {row.rank} of 30 ranked arms" in row.reason
    assert pd.read_csv(tmp_path / "calls_skipped.csv").columns.tolist() == ["id", "reason"]
    assert pd.read_csv(tmp_path / "calls_skipped.csv").empty
    assert "reason of rank 1: forecast engaged for" in out
    code, out, err = run(["evaluate", str(d / "history.csv"), *COLS, "--threshold", "30",
                          "--budget", "2", "--history", "4", "--runs", "2", "--horizon", "8",
                          "--test-fraction", "0.5", "--no-progress",
                          "--output-dir", str(tmp_path / "ev")], capsys)
    assert code == 0, err
    m = pd.read_csv(tmp_path / "ev" / "metrics.csv")
    assert m.columns.tolist() == ["metric", "unit", "vs", "estimate", "ci_low", "ci_high"]
    assert m.vs.unique().tolist() == ["Whittle", "round-robin", "random", "control"]
    assert len(m) == 20 and "Method 1" in out
    assert (m.ci_low <= m.estimate + 1e-9).all() and (m.estimate <= m.ci_high + 1e-9).all()
    assert m.unit[m.metric == "Cumulative additional duration"].str.startswith("secs").all()
    report = (tmp_path / "ev" / "report.md").read_text()
    assert "| Cumulative additional duration | secs, summed over arms and steps |" in report
    assert "95 % bootstrap interval over the" in report
    assert report.startswith("# Evaluation by counterfactual fill (the paper's Method 1): ")
    assert "\nGlossary:\n- engaged: " in report and "\nThe record over the same steps: " in report
    assert f"written: {tmp_path / 'ev'}/ (report.md, metrics.csv," in out
    for f in ("report.md", "engagement.csv", "drops_prevented.csv", "critical_reached.csv",
              "deviated.csv", "excluded.csv", "evaluation.png"):
        assert (tmp_path / "ev" / f).exists(), f


def test_short_histories_are_listed_not_dropped(files, capsys, tmp_path):
    d, df = files
    cur = df[~((df.id == "m003") & (df.week > 1))]
    cur.to_csv(tmp_path / "cur.csv", index=False)
    code, out, err = run(["rank", str(tmp_path / "cur.csv"), "--model", str(d / "m.skops"),
                          "--budget", "2", "--output", str(tmp_path / "c.csv")], capsys)
    assert code == 0, err
    sk = pd.read_csv(tmp_path / "c_skipped.csv")
    assert sk.id.tolist() == ["m003"] and "fewer than 4" in sk.reason[0]
    assert "m003" not in pd.read_csv(tmp_path / "c.csv").id.tolist()


def test_an_arm_behind_the_latest_time_is_named_or_skipped(files, capsys, tmp_path):
    d, df = files
    last = df.week.max()
    df[~((df.id == "m005") & (df.week > last - 3))].to_csv(tmp_path / "cur.csv", index=False)
    args = ["rank", str(tmp_path / "cur.csv"), "--model", str(d / "m.skops"), "--budget", "2",
            "--output", str(tmp_path / "c.csv"), "--no-progress"]
    code, out, err = run(args, capsys)
    assert code == 0, err
    assert (f"note: 1 ranked arm has no state at the latest time {last} (the oldest last state "
            f"is at {last - 3})") in out
    code, out, err = run([*args, "--max-age", "0"], capsys)
    assert code == 0, err
    assert "note: " not in out
    sk = pd.read_csv(tmp_path / "c_skipped.csv")
    assert sk.id.tolist() == ["m005"]
    assert sk.reason[0] == (f"last state more than 0 steps before the latest time {last} "
                            f"(at time {last - 3})")


def test_nothing_rankable_writes_the_skipped_list_and_exits_3(files, capsys, tmp_path):
    d, df = files
    df[df.week >= df.week.max() - 1].to_csv(tmp_path / "cur.csv", index=False)  # 2 weeks
    code, out, err = run(["rank", str(tmp_path / "cur.csv"), "--model", str(d / "m.skops"),
                          "--budget", "2", "--output", str(tmp_path / "c.csv"),
                          "--no-progress"], capsys)
    n = df.id.nunique()
    assert code == 3 and err.count("\n") == 1
    assert err == (f"tari rank: error: budget 2 but none of the {n} arms can be called ({n} arms: "
                   f"fewer than 4 consecutive observed states ending at the last one); "
                   f"{tmp_path / 'c.csv'} is empty (its header only), "
                   f"{tmp_path / 'c_skipped.csv'} says why each other arm cannot be called\n")
    calls, sk = pd.read_csv(tmp_path / "c.csv"), pd.read_csv(tmp_path / "c_skipped.csv")
    assert calls.empty and calls.columns.tolist()[:4] == ["rank", "id", "week", "secs"]
    assert sorted(sk.id) == sorted(df.id.unique()) and len(sk) == n
    assert f"{n} arms, 0 calls, {n} not rankable" in out


def test_fewer_callable_than_the_budget_writes_those_that_are(files, capsys, tmp_path):
    d, df = files
    keep = df.id.isin(sorted(df.id.unique())[:3]) | (df.week >= df.week.max() - 1)
    df[keep].to_csv(tmp_path / "cur.csv", index=False)
    code, out, err = run(["rank", str(tmp_path / "cur.csv"), "--model", str(d / "m.skops"),
                          "--budget", "5", "--output", str(tmp_path / "c.csv")], capsys)
    assert code == 3 and "budget 5 but only 3 of the" in err and "holds the 3 that can" in err
    assert sorted(pd.read_csv(tmp_path / "c.csv").id) == sorted(df.id.unique())[:3]


def bad_files(d, df):
    """(name, writer) pairs: each writes a broken input file a new user might have."""
    def csv(name, frame, **kw):
        def write():
            p = d / name
            frame.to_csv(p, index=False, **kw)
            return p
        return write

    def raw(name, data):
        def write():
            p = d / name
            p.write_bytes(data)
            return p
        return write

    wrong = df.copy()
    wrong.loc[5, "secs"] = 150.0
    text = df.copy().astype({"called": object})
    text.loc[3, "called"] = "twice"
    dup = pd.concat([df, df.iloc[[7]]])
    latin = df.copy().astype({"id": object})
    latin.loc[0, "id"] = "mère"
    week_text = df.copy().astype({"week": object})
    week_text.loc[20, "week"] = "w5"
    fractional = df.copy().astype({"week": float})
    fractional.loc[9, "week"] = 2.5
    dates = df.assign(week=(pd.Timestamp("2024-01-01")
                            + pd.to_timedelta(7 * df["week"], unit="D")).dt.strftime("%Y-%m-%d"))
    state_text = df.copy().astype({"secs": object})
    state_text.loc[6, "secs"] = "unknown"
    return {
        "semicolons": (csv("semi.csv", df, sep=";"), "is it comma-separated?"),
        "latin-1": (lambda: (d / "latin.csv").write_bytes(
            latin.to_csv(index=False).encode("latin-1")) and d / "latin.csv",
            "is not UTF-8 text"),
        "misspelt": (csv("miss.csv", df.rename(columns={"secs": "sec"})), "'secs'"),
        "outside": (csv("out.csv", wrong), "outside the declared scale [0, 120]: 150"),
        "text action": (csv("text.csv", text), "action column 'called'"),
        "duplicate": (csv("dup.csv", dup), "duplicate (arm, time) rows"),
        "empty": (raw("empty.csv", b""), "is empty"),
        "text time": (csv("wtext.csv", week_text),
                      "time column 'week' must hold integers (or dates) only; arm 'm001' has "
                      "'w5' at row 21 of the data (line 22 of a CSV file"),
        "fractional time": (csv("frac.csv", fractional),
                            "must hold whole numbers (integer steps); arm 'm000' has 2.5 at "
                            "row 10 of the data (line 11 of a CSV file"),
        "dates": (csv("dates.csv", dates), "time column 'week' holds dates; tari reads integer "
                  "time steps: number the dates 0, 1, 2, ... first"),
        "text state": (csv("stext.csv", state_text),
                       f"state column 'secs' must be numeric: 1 of {df.secs.notna().sum()} "
                       "values is text, 'unknown' (arm 'm000', week=6); fix these values\n"),
    }


@pytest.mark.parametrize("case", ["semicolons", "latin-1", "misspelt", "outside",
                                  "text action", "duplicate", "empty", "text time",
                                  "fractional time", "dates", "text state"])
@pytest.mark.parametrize("command", ["fit", "rank", "evaluate"])
def test_bad_input_one_line_exit_2_no_output(files, case, command, capsys, tmp_path):
    d, df = files
    writer, message = bad_files(tmp_path, df)[case]
    path = str(writer())
    out = tmp_path / ("out.skops" if command == "fit" else "out")
    args = {
        "fit": ["fit", path, *COLS, "--output", str(out)],
        "rank": ["rank", path, "--model", str(d / "m.skops"), "--budget", "2",
                 "--output", str(out)],
        "evaluate": ["evaluate", path, *COLS, "--threshold", "30", "--budget", "1",
                     "--history", "4", "--runs", "1", "--output-dir", str(out)],
    }[command]
    code, _, err = run(args, capsys)
    assert code == 2 and err.count("\n") == 1 and message in err, err
    line = err.split("\r")[-1]                 # what the terminal shows: the bar erased
    assert line.startswith(f"tari {command}: error: "), err   # as argparse's errors begin
    assert "state_type" not in err and "time_step" not in err, err   # no Python names
    assert not out.exists() and not (tmp_path / "out_skipped.csv").exists()


def test_model_file_problems(files, capsys, tmp_path):
    d, df = files
    good = (d / "m.skops").read_bytes()
    (tmp_path / "trunc.skops").write_bytes(good[: len(good) // 2])
    (tmp_path / "junk.skops").write_bytes(b"not a model at all")
    other = df.rename(columns={"secs": "seconds"})
    other.to_csv(tmp_path / "other.csv", index=False)
    cases = [
        (str(tmp_path / "trunc.skops"), str(d / "history.csv"), "corrupt"),
        (str(tmp_path / "junk.skops"), str(d / "history.csv"), "corrupt"),
        (str(tmp_path / "none.skops"), str(d / "history.csv"), "does not exist"),
        (str(d / "m.skops"), str(tmp_path / "other.csv"), "fitted on columns"),
    ]
    for model, data, message in cases:
        out = tmp_path / "c.csv"
        code, _, err = run(["rank", data, "--model", model, "--budget", "2",
                            "--output", str(out)], capsys)
        assert code == 2 and err.count("\n") == 1 and message in err, (model, err)
        assert not out.exists()


@pytest.mark.parametrize("budget, message", [("0", "at least 1 call"),
                                             ("31", "larger than the population (30 arms)"),
                                             ("1.0001", "whole number"),
                                             ("ten", "must be a number")])
def test_bad_budgets(files, budget, message, capsys, tmp_path):
    d, _ = files
    out = tmp_path / "c.csv"
    code, _, err = run(["rank", str(d / "history.csv"), "--model", str(d / "m.skops"),
                        "--budget", budget, "--output", str(out)], capsys)
    assert code == 2 and message in err and err.count("\n") == 1, err
    assert not out.exists()
    code, _, err = run(["evaluate", str(d / "history.csv"), *COLS, "--threshold", "30",
                        "--budget", budget, "--test-fraction", "0.5", "--history", "4",
                        "--output-dir", str(tmp_path / "ev")], capsys)
    assert code == 2 and err.count("\n") == 1, err
    assert not (tmp_path / "ev").exists()


def test_threshold_needed_and_in_scale(files, capsys, tmp_path):
    d, df = files
    code, _, err = run(["fit", str(d / "history.csv"), *COLS, "--output",
                        str(tmp_path / "n.skops")], capsys)
    assert code == 0
    code, _, err = run(["rank", str(d / "history.csv"), "--model", str(tmp_path / "n.skops"),
                        "--budget", "2", "--output", str(tmp_path / "c.csv")], capsys)
    assert code == 2 and "no engagement threshold" in err
    code, _, err = run(["rank", str(d / "history.csv"), "--model", str(d / "m.skops"),
                        "--budget", "2", "--threshold", "500",
                        "--output", str(tmp_path / "c.csv")], capsys)
    assert code == 2 and "outside the state scale" in err


@pytest.mark.parametrize("name", ["m.pkl", "m.joblib", "m", "m.skops.bak"])
def test_fit_refuses_a_model_file_name_that_is_not_skops(files, capsys, tmp_path, name):
    d, _ = files
    code, out, err = run(["fit", str(d / "history.csv"), *COLS, "--output",
                          str(tmp_path / name)], capsys)
    assert code == 2 and out == "" and err == (
        f"tari fit: error: --output {str(tmp_path / name)!r}: tari fit writes a skops model file "
        "(no code runs when it is loaded, unlike a pickle); give a name ending in .skops\n")
    assert list(tmp_path.iterdir()) == []
