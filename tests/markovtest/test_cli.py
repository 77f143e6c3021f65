import json
import subprocess
import sys

import pandas as pd
import pytest

from markovtest.cli import main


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
        (["--arm", "id", "--time", "week", "--state", "secs"], "states are continuous"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--max-order", "9"], "no targets"),
        (["--arm", "id", "--state", "secs"], "missing required option(s) --time"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "abc"],
         "invalid threshold 'abc'"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--bins", "2", "--threshold",
          "1"], "not allowed with argument"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5", "--cv",
          "5", "--max-order", "2"], "cv=5 folds need at least 5 arms"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--method", "exact"], "argument --method: invalid choice: 'exact'"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--n-boot", "0"], "argument --n-boot: must be at least 1; got 0"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--seed", "x"], "argument --seed: invalid int value: 'x'"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--level", "2"], "level must be in (0, 1); got 2.0"),
        (["--arm", "id", "--time", "week", "--state", "secs", "--threshold", "0.5",
          "--n-boot", "9"], "n_boot=9 (markovtest --n-boot) is too small"),
    ],
)
def test_errors_are_one_line_exit_2(csv, tmp_path, args, message, capsys):
    out_file = tmp_path / "out.csv"
    code = main([str(csv), *args, "--output", str(out_file)])
    out, err = capsys.readouterr()
    assert code == 2
    assert message in err and err.count("\n") == 1 and out == ""
    assert not out_file.exists()
    assert list(tmp_path.iterdir()) == [csv]   # no partial or temporary file left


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
    code, out, _ = run(base + ["--method", "bootstrap", "--n-boot", "19"], capsys)
    assert code == 0 and "parametric bootstrap (B=19)" in out and "warning: sparse" in out
