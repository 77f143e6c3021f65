import json

import numpy as np
import pandas as pd
import pytest

from policy.cli import main


@pytest.mark.slow
def test_simulate_writes_outputs(tmp_path, capsys):
    code = main(["simulate", "--arms", "12", "--budget", "2", "--horizon", "5", "--runs", "2",
                 "--train", "120", "--policies", "tari,random,control", "--no-progress",
                 "--output-dir", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "relative improvement of TARI" in out
    curves = pd.read_csv(tmp_path / "engagement.csv", index_col="step")
    assert list(curves.columns) == ["TARI", "random", "control"] and len(curves) == 5
    assert (tmp_path / "engagement.png").stat().st_size > 1000
    assert pd.read_csv(tmp_path / "improvement.csv")["vs"].tolist() == ["random", "control"]
    diff = pd.read_csv(tmp_path / "difference.csv", index_col="vs")
    assert diff.index.tolist() == ["random", "control"] and "absolute difference" in out
    assert diff.loc["control", "mean"] == pytest.approx(
        (curves["TARI"] - curves["control"]).mean(), abs=0.06)


def test_simulate_readings_and_oracle(tmp_path, capsys):
    code = main(["simulate", "--arms", "12", "--budget", "2", "--horizon", "5", "--runs", "2",
                 "--train", "60", "--policies", "tari,tari-oracle,control", "--no-progress",
                 "--warmup", "pad", "--feature", "index", "--feature-noise", "0.5",
                 "--forecaster", "arx", "--metric", "runs", "--output-dir", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "warm-up pad, feature index, forecaster arx" in out
    assert "on random" in out and "TARI-oracle" in out and "metric 'runs'" in out
    assert "improvement.csv" in out.splitlines()[-1]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "--arms", "5", "--budget", "9"], "budget (9) is larger than the population"),
        (["simulate", "--budget", "-1"], "budget must be >= 0"),
        (["simulate", "--policies", "tari,best"], "unknown policy 'best'"),
        (["simulate", "--runs", "0"], "must be at least 1"),
        (["reproduce", "everything"], "invalid choice"),
        (["simulate", "--feature-noise", "-1"], "--feature-noise must be >= 0"),
        (["simulate", "--warmup", "zeros"], "invalid choice"),
        (["fly"], "invalid choice"),
    ],
)
def test_errors_one_line_exit_2(args, message, capsys, tmp_path):
    code = main([*args, "--output-dir", str(tmp_path / "o")] if args[0] == "simulate"
                else args)
    out, err = capsys.readouterr()
    assert code == 2 and message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_reproduce_report_roundtrip(tmp_path):
    import warnings

    from policy.core.exceptions import NonIndexableWarning
    from policy.synthetic.reproduce import load_results, main_comparison, write_report

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonIndexableWarning)
        res = main_comparison(runs=2, n_arms=12, budget=2, horizon=4, n_train=120)
    text = write_report(res, tmp_path)
    assert "| Whittle h=5 |" in text and "paper mean" in text
    assert "Absolute difference of TARI" in text
    assert sorted(p.name for p in tmp_path.iterdir()) == [   # no temporary file left behind
        "calls_on_random.csv", "calls_runs.npz", "difference.csv", "engagement.csv",
        "engagement.png",
        "engagement_runs.npz", "improvement.csv", "mean_engagement.csv",
        "paper_comparison.csv", "report.md", "settings.json"]
    back = load_results(tmp_path)
    assert back.settings == res.settings
    for k, v in res.engagement.items():
        assert (back.engagement[k] == v).all()
        assert (back.random_calls[k] == res.random_calls[k]).all()
    assert "| TARI-oracle |" in text and "on random" in text
    side = pd.read_csv(tmp_path / "paper_comparison.csv", index_col=0)
    assert side.loc["random", "paper mean"] == 128.6
    assert side.loc["Whittle h=5", "paper max"] == 467.3


@pytest.mark.parametrize("argv, new", [
    (["fit", "h.csv", "--model", "arx"], "use --forecaster"),
    (["evaluate", "h.csv", "--model=gbm"], "use --forecaster"),
    (["evaluate", "h.csv", "--method", "1"], "use --deviation fill|exit"),
])
def test_flags_renamed_in_0_4_say_their_new_name(argv, new, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "renamed in tari 0.4.0" in err and new in err


def test_version(capsys):
    from markovtest import __version__
    from markovtest.cli import main as markovtest_main

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"tari {__version__}"
    assert markovtest_main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"markovtest (tari) {__version__}"


def test_evaluate_names_a_misspelt_column_without_speaking_of_a_model(tmp_path, capsys):
    from .programme import COLS, history_frame

    history_frame(6, 10).to_csv(tmp_path / "h.csv", index=False)
    cols = [c if c != "secs" else "sec" for c in COLS]
    assert main(["evaluate", str(tmp_path / "h.csv"), *cols, "--threshold", "30",
                 "--budget", "1"]) == 2
    err = capsys.readouterr().err
    assert "column(s) 'sec' not found" in err and "model" not in err


@pytest.mark.slow
def test_demo_explains_its_tables(tmp_path, capsys):
    assert main(["demo", "--output-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    markov = out.split("\n2.")[0]
    assert "rel NLL %" in markov and "cv rel %" in markov and "verdict: " in markov
    assert "-0.0011" not in markov   # percentages, as markovtest prints them
    gain = out.split("relative improvement of TARI (%):")[1]
    rows = [line.split() for line in gain.splitlines()]
    steps = [int(r[5]) for r in rows if len(r) == 6 and r[0] in ("Whittle", "round-robin",
                                                               "random", "control")]
    assert len(steps) == 4
    words = " ".join(gain.split())
    assert ("the only ones where a relative improvement exists" in words) == (min(steps) < 20)
    assert {p.name for p in tmp_path.glob("*.png")} == {"markov_order.png", "forecasts.png",
                                                       "engagement.png"}


def test_the_demo_verdict_names_a_command_that_tests_higher_orders(capsys):
    """HeartSteps rejects every order below the demo's 5: the advice is a markovtest command
    (which the demo cannot change), and that command is the demo's own step."""
    from markovtest.cli import build_parser
    from markovtest.cli import main as markovtest_main
    from policy.cli import DEMO_MARKOVTEST, _demo_markov_order, _demo_verdict

    res = _demo_markov_order()
    text = " ".join(_demo_verdict(res).split())
    assert ("the dependence may reach beyond order 5; run markovtest --dataset heartsteps "
            "--threshold 100 --cv 5 --max-order 7 to test higher orders.") in text, text
    assert "max_order" not in text
    assert build_parser().parse_args(DEMO_MARKOVTEST.format(7).split()[1:]).max_order == 7
    assert markovtest_main([*DEMO_MARKOVTEST.format(5).split()[1:], "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["selected"] == res.selected
    np.testing.assert_allclose([r["llf"] for r in doc["table"]], res.table["llf"], rtol=1e-12)


@pytest.mark.parametrize(("command", "usage", "data"), [
    ("rank", ["--budget", "x"], ["--budget", "2", "--output", "calls.csv"]),
    ("fit", ["--history", "x"], ["--arm", "id", "--time", "week", "--state", "secs",
                                 "--action", "called", "--output", "m.skops"]),
])
def test_errors_from_data_begin_as_the_subcommands_argument_errors(tmp_path, capsys, command,
                                                                   usage, data):
    """One prefix per subcommand, argparse's own ("tari rank: error: "), one line, exit 2."""
    missing = str(tmp_path / "none.csv")
    first = [command, missing, *(["--model", str(tmp_path / "m.skops")] if command == "rank"
                                 else [])]
    assert main([*first, *usage]) == 2
    argparse_err = capsys.readouterr().err
    prefix = argparse_err.split("error: ")[0] + "error: "
    assert prefix == f"tari {command}: error: " and argparse_err.count("\n") == 1
    assert main([*first, *data]) == 2                   # the file does not exist: a data error
    err = capsys.readouterr().err
    assert err.startswith(prefix) and "does not exist" in err and err.count("\n") == 1, err
    if command == "fit":                                # a flag renamed in 0.4.0
        assert main([command, "--model", "x"]) == 2
        assert capsys.readouterr().err.startswith(prefix)


def test_markovtest_errors_from_data_and_arguments_share_its_prefix(tmp_path, capsys):
    from markovtest.cli import main as markovtest_main

    assert markovtest_main(["--max-order", "x"]) == 2
    usage = capsys.readouterr().err
    assert markovtest_main([str(tmp_path / "none.csv"), "--arm", "id", "--time", "t",
                            "--state", "s"]) == 2
    data = capsys.readouterr().err
    assert usage.startswith("markovtest: error: argument --max-order"), usage
    assert data.startswith("markovtest: error: ") and data.count("\n") == 1, data
