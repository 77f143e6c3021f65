import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from markovtest.cli import main

# Python argument names that a command-line message must not mention
PYTHON_NAMES = ("state_type", "time_step", "markovtest.discretize", "max_order", "cv=",
                "action_context")


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def csv(tmp_path):
    df = pd.DataFrame({
        "id": [1] * 6 + [2] * 6, "week": list(range(6)) * 2,
        "secs": [0.9, 0.1, 0.8, 0.2, 0.7, 0.1, 0.3, 0.6, 0.2, 0.9, 0.1, 0.8],
        "called": [0, 1, 0, 0, 1, 0, 1, 0, 0, 1, 0, 0],
    })
    path = tmp_path / "data.csv"
    df.to_csv(path, index=False)
    return path


def test_heartsteps_table(capsys):
    code, out, err = run(["--dataset", "heartsteps", "--threshold", "100", "--max-order", "3",
                          "--cv", "3"], capsys)
    assert code == 0 and err == ""
    assert "common sample: 5926 targets from 37 arms" in out
    assert "selected order:" in out and "cv" in out


def test_csv_json_output_and_plot(csv, tmp_path, capsys):
    base = [str(csv), "--arm", "id", "--time", "week", "--state", "secs", "--action", "called",
            "--threshold", "0.5", "--max-order", "2"]
    code, out, _ = run(base + ["--format", "csv"], capsys)
    table = pd.read_csv(pd.io.common.StringIO(out), index_col="order")
    assert code == 0 and list(table.index) == [0, 1, 2]
    code, out, _ = run(base + ["--format", "json", "--plot", str(tmp_path / "p.png")], capsys)
    doc = json.loads(out)
    assert doc["nobs"] == 8 and doc["action_context"] == "current"
    assert doc["table"][1]["n_params"] == 4
    assert (tmp_path / "p.png").stat().st_size > 1000
    code, out, _ = run(base + ["--output", str(tmp_path / "o.txt")], capsys)
    assert out == "" and "Markov order selection" in (tmp_path / "o.txt").read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--arm", "id", "--time", "week", "--state", "sec"], "column(s) 'sec' not found"),
        (["--arm", "id", "--time", "week", "--state", "secs"],
         "states are continuous (e.g. 0.9 at arm 1, time 0); discretise them with --threshold, "
         "--bins or --quantiles"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--max-order", "9"], "no targets"),
        (["--arm", "id", "--state", "secs"], "missing required option(s) --time"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "abc"],
         "invalid threshold 'abc'"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--bins", "2", "--threshold",
          "1"], "not allowed with argument"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5", "--cv",
          "5", "--max-order", "2"], "--cv 5 folds need at least 5 arms"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--start", "1", "--max-order", "2"], "--start (1) must be at least --max-order (2)"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--action-context", "current"], "--action-context current needs --action"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--time-step", "7D"], "--time-step is for dates; time column 'week' holds integers"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--method", "exact"], "argument --method: invalid choice: 'exact'"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--n-boot", "0"], "argument --n-boot: must be at least 1; got 0"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--seed", "x"], "argument --seed: invalid int value: 'x'"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--level", "2"], "level must be in (0, 1); got 2.0"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--n-boot", "9"], "--n-boot 9 is too small for --level 0.05"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--cv-rule", "1-se"], "argument --cv-rule: invalid choice: '1-se'"),
    ],
)
def test_errors_are_one_line_exit_2(csv, tmp_path, args, message, capsys):
    out_file = tmp_path / "out.csv"
    code = main([str(csv), *args, "--output", str(out_file)])
    out, err = capsys.readouterr()
    assert code == 2
    assert message in err and err.count("\n") == 1 and out == ""
    assert not any(name in err for name in PYTHON_NAMES), err
    assert not out_file.exists()
    assert list(tmp_path.iterdir()) == [csv]   # no partial or temporary file left


def _weeks(tmp_path, name, **changes):
    """A 3-arm panel of whole-number seconds; ``changes`` maps (row, column) to a value."""
    rng = np.random.default_rng(0)
    df = pd.DataFrame({"id": np.repeat([1, 2, 3], 12), "week": np.tile(range(12), 3),
                       "secs": rng.integers(0, 121, 36), "called": rng.integers(0, 2, 36),
                       "site": np.repeat(["a", "b", "a"], 12)}).astype(object)
    for key, value in changes.items():
        row, col = key.split("__")
        df.loc[int(row.lstrip("r")), col] = value
    path = tmp_path / name
    df.to_csv(path, index=False)
    return path


COLS = ["--arm", "id", "--time", "week", "--state", "secs", "--action", "called"]


@pytest.mark.parametrize(("changes", "args", "message"), [
    ({"r13__week": "w5"}, ["--threshold", "30"],
     "time column 'week' must hold integers (or dates) only; arm 2 has 'w5' at row 14 of the "
     "data (line 15 of a CSV file, its header being line 1)"),
    ({"r4__week": 3.5}, ["--threshold", "30"],
     "time column 'week' must hold whole numbers (integer steps); arm 1 has 3.5 at row 5 of "
     "the data (line 6 of a CSV file, its header being line 1)"),
    ({f"r{i}__week": f"2024-01-{i % 12 + 1:02d}" for i in range(36)}, ["--threshold", "30"],
     "time column 'week' holds dates; give --time-step (a pandas frequency such as 1D, 7D, "
     "W-MON or MS)"),
    ({f"r{i}__week": f"2024-01-{i % 12 + 1:02d}" for i in range(36)},
     ["--threshold", "30", "--time-step", "2D"],
     "must hold dates every '2D' from '2024-01-01 00:00:00'; arm 1 has '2024-01-02' at row 2 "
     "of the data (line 3 of a CSV file, its header being line 1)"),
    ({}, ["--max-order", "2"], "states take 29 distinct whole-number values (from 0 to 117), "
     "more than the 20 symbols a chain is read with: counts or measurements to discretise, "
     "not symbols; discretise them with --threshold, --bins or --quantiles, or pass "
     "--state-type categorical"),
    ({}, ["--max-order", "7"], "discretise them with --threshold, --bins or --quantiles"),
    ({"r5__secs": "unknown"}, ["--threshold", "30"],
     "state column 'secs' mixes numbers and text: 1 of 36 values is text, 'unknown' (arm 1, "
     "week=5); fix these values\n"),
    ({f"r{i}__secs": "low" if i % 3 else "high" for i in range(1, 36)}, ["--max-order", "1"],
     "state column 'secs' mixes numbers and text: 1 of 36 values is a number, "),
    ({f"r{i}__secs": "low" if i % 3 else "high" for i in range(1, 36)}, ["--max-order", "1"],
     " (arm 1, week=0); pass --state-type categorical to treat every value as a label\n"),
    ({}, ["--threshold", "30", "--groups", "clinic"], "column(s) 'clinic' not found"),
    ({"r3__site": "b"}, ["--threshold", "30", "--groups", "site"],
     "--groups column 'site' varies within arm 1 ('a' and 'b'); each arm must belong to "
     "one group"),
])
def test_data_errors_name_the_row_and_the_flags(tmp_path, capsys, changes, args, message):
    path = _weeks(tmp_path, "data.csv", **changes)
    out_file = tmp_path / "out.txt"
    code, out, err = run([str(path), *COLS, *args, "--output", str(out_file)], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert err.startswith("markovtest: error: ") and message in err, err
    assert not any(name in err for name in PYTHON_NAMES), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.csv"]


def test_dates_with_time_step_equal_integer_weeks(tmp_path, capsys):
    weeks = _weeks(tmp_path, "weeks.csv")
    days = _weeks(tmp_path, "days.csv", **{f"r{i}__week": str(pd.Timestamp("2024-01-01")
                                                         + pd.Timedelta(weeks=i % 12))[:10]
                                          for i in range(36)})
    args = [*COLS, "--threshold", "30", "--max-order", "2", "--format", "csv"]
    _, by_week, _ = run([str(weeks), *args], capsys)
    code, by_day, err = run([str(days), *args, "--time-step", "7D"], capsys)
    assert code == 0 and by_day == by_week, err


def test_groups_homogeneity_table_csv_json(tmp_path, capsys):
    path = _weeks(tmp_path, "data.csv")
    base = [str(path), *COLS, "--threshold", "30", "--max-order", "2", "--groups", "site"]
    code, out, err = run(base, capsys)
    assert code == 0 and err == "", err
    assert "homogeneity: do the groups of 'site' share one order-h chain?" in out
    assert "permutations of the group labels across arms (seed 0)" in out
    assert max(len(line) for line in out.splitlines()) <= 100
    code, out, _ = run(base + ["--format", "csv"], capsys)
    table = pd.read_csv(pd.io.common.StringIO(out), index_col="order")
    assert {"hom_g2", "hom_df", "hom_p_g2", "hom_p_mc"} <= set(table.columns)
    assert table["hom_n_groups"].tolist() == [2, 2, 2]
    code, out, _ = run(base[:-1] + ["id", "--format", "json"], capsys)   # every arm a group
    doc = json.loads(out)["homogeneity"]
    assert doc["groups"] == "arm" and doc["monte_carlo"] == "bootstrap"
    assert [r["n_groups"] for r in doc["table"]] == [3, 3, 3]


def test_bad_files(tmp_path, capsys):
    bad = tmp_path / "x.csv"
    bad.write_bytes(b"\xff\xfe\x00garbage")
    code, _, err = run([str(bad), "--arm", "a", "--time", "t", "--state", "s"], capsys)
    assert code == 2 and err.startswith("markovtest: error:") and err.count("\n") == 1
    code, _, err = run(["--dataset", "heartsteps", str(bad)], capsys)
    assert code == 2 and "not both" in err
    dup = tmp_path / "dup.csv"
    dup.write_text("id,week,secs,called\n1,0,0.5,0\n1,0,0.7,1\n")
    code, _, err = run([str(dup), "--arm", "id", "--time", "week", "--state", "secs",
                        "--threshold", "0.5"], capsys)
    assert code == 2 and "duplicate (arm, time) rows: id=1, week=0" in err
    text = tmp_path / "text.csv"
    text.write_text("id,week,secs,called\n1,0,0.5,yes please\n1,1,0.7,1\n")
    code, _, err = run([str(text), "--arm", "id", "--time", "week", "--state", "secs",
                        "--action", "called", "--threshold", "0.5"], capsys)
    assert code == 2 and "action column 'called' must be 0 or 1" in err
    assert "'yes please'" in err


def test_console_script_runs():
    proc = subprocess.run([sys.executable, "-m", "markovtest.cli", "--help"],
                          capture_output=True, text=True, check=True)
    assert "Is a panel of trajectories Markovian" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "markovtest.cli", "--max-order", "x"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1


def sparse_csv(tmp_path):
    import numpy as np

    rng = np.random.default_rng(0)
    n_arms, n = 60, 10
    df = pd.DataFrame({"id": np.repeat(np.arange(n_arms), n), "week": np.tile(np.arange(n), n_arms),
                       "s": rng.integers(0, 3, n_arms * n), "a": rng.integers(0, 2, n_arms * n)})
    path = tmp_path / "sparse.csv"
    df.to_csv(path, index=False)
    return [str(path), "--arm", "id", "--time", "week", "--state", "s", "--action", "a",
            "--max-order", "3"]


def test_method_seed_and_sparse_warning(tmp_path, capsys):
    base = sparse_csv(tmp_path)
    # asymptotic g2 on sparse tables: a warning line in the text, the same in JSON
    code, out, err = run(base + ["--method", "g2"], capsys)
    assert code == 0 and err == ""
    assert "tests (method g2): asymptotic G2 at orders 1, 2, 3" in out
    warn = [line for line in out.splitlines() if line.startswith("warning: sparse tables")]
    assert len(warn) == 1 and "--method conditional" in warn[0]
    code, out, err = run(base + ["--method", "g2", "--format", "json"], capsys)
    doc = json.loads(out)
    assert doc["method"] == "g2" and doc["warnings"] == [warn[0][len("warning: "):]]
    # the default (auto) switches to the conditional test and does not warn
    code, out, _ = run(base + ["--format", "json", "--n-boot", "99", "--seed", "4"], capsys)
    doc = json.loads(out)
    assert doc["method"] == "auto" and doc["n_boot"] == 99 and doc["warnings"] == []
    assert "conditional Monte-Carlo (B=99)" in doc["tests"]
    assert {row["method"] for row in doc["table"][1:]} <= {"g2", "conditional"}
    pvals = [row["pvalue"] for row in doc["table"][1:]]
    assert all(p >= 0.01 for p in pvals if p is not None)   # resolution 1/(B+1)
    again = json.loads(run(base + ["--format", "json", "--n-boot", "99", "--seed", "4"],
                           capsys)[1])
    assert again["table"] == doc["table"]            # the seed fixes the Monte-Carlo draws
    code, out, _ = run(base + ["--method", "bootstrap", "--n-boot", "19", "--level-rule",
                               "fixed"], capsys)
    assert code == 0 and "parametric bootstrap (B=19)" in out and "warning: sparse" in out


def test_level_rule_flag_json_and_message(tmp_path, capsys):
    x = np.random.default_rng(27).integers(0, 2, size=2502)
    path = tmp_path / "long.csv"
    pd.DataFrame({"id": 1, "t": range(x.size), "s": x}).to_csv(path, index=False)
    base = [str(path), "--arm", "id", "--time", "t", "--state", "s", "--max-order", "2"]
    code, out, err = run(base + ["--format", "json"], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["level"] == 0.05 and doc["level_rule"] == "sqrt_n"
    assert doc["test_level"] == pytest.approx(0.01) and doc["selected"]["test"] == 0
    assert doc["criterion"].endswith("at level 0.01 = 0.05 x sqrt(100/2500)")
    code, out, err = run(base + ["--format", "json", "--level-rule", "fixed"], capsys)
    assert json.loads(out)["selected"]["test"] == 2
    code, out, err = run(base + ["--method", "conditional", "--n-boot", "49"], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert ("--n-boot 49 is too small for --level 0.05 (--level-rule sqrt_n tests at 0.01 on "
            "2500 targets)") in err and "use --n-boot >= 99" in err
