import pandas as pd
import pytest

from policy import make_agents, simulate_agents
from policy.cli import main

COLS = ["--arm", "arm", "--time", "step", "--state", "state", "--action", "action"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("plan")
    simulate_agents(make_agents(60, random_state=0), n_steps=20,
                    random_state=0).to_frame().to_csv(d / "history.csv", index=False)
    simulate_agents(make_agents(30, random_state=1), n_steps=10,
                    random_state=1).to_frame().to_csv(d / "now.csv", index=False)
    assert main(["fit", str(d / "history.csv"), *COLS, "--history", "3", "--threshold", "0.25",
                 "--output", str(d / "m.skops")]) == 0
    return d


def test_rank_by_the_plan_index(files, capsys):
    out = files / "calls.csv"
    code = main(["rank", str(files / "now.csv"), "--model", str(files / "m.skops"),
                 "--budget", "4", "--horizon", "12", "--index", "plan", "--plan-form",
                 "repeat", "--max-calls", "3", "--no-progress", "--output", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    calls = pd.read_csv(out)
    assert len(calls) == 4 and calls["plan_index"].is_monotonic_decreasing
    assert list(calls.columns) == ["rank", "arm", "step", "state", "plan_index",
                                   "value_if_called", "value_if_never", "reason"]
    assert calls["reason"].str.startswith("repeat index").all()
    assert "over plans of up to 3 calls (engaged value" in text


def test_simulate_with_the_plan_policy(tmp_path, capsys):
    code = main(["simulate", "--arms", "12", "--budget", "2", "--horizon", "5", "--runs", "2",
                 "--train", "60", "--policies", "tari,tari-plan,tari-plan-oracle,control",
                 "--forecaster", "arx", "--max-calls", "3", "--no-progress",
                 "--output-dir", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert list(pd.read_csv(tmp_path / "engagement.csv", index_col="step").columns) == [
        "TARI", "TARI-plan", "TARI-plan-oracle", "control"]


@pytest.mark.parametrize(("args", "message"), [
    (["--plan-form", "once"], "form 'once' (u / v) needs value='passage'"),
    (["--plan-form", "wait", "--max-wait", "0"], "form 'wait' needs max_wait >= 1"),
    (["--plan-form", "best"], "invalid choice: 'best'"),
    (["--max-calls", "0"], "--max-calls: must be at least 1"),
])
def test_bad_plans_exit_2_with_one_line(files, args, message, capsys, tmp_path):
    out = tmp_path / "calls.csv"
    code = main(["rank", str(files / "now.csv"), "--model", str(files / "m.skops"),
                 "--budget", "2", "--index", "plan", *args, "--output", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1, err
    assert not out.exists()
    code = main(["simulate", "--policies", "tari-plan", *args, "--output-dir",
                 str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_evaluate_refuses_the_plan_oracle():
    from policy import evaluate

    rec = simulate_agents(make_agents(30, random_state=0), n_steps=12, random_state=0)
    with pytest.raises(ValueError, match="tari-plan-oracle needs the true simulator"):
        evaluate(rec, ["tari", "tari-plan-oracle"], budget=2)


@pytest.mark.parametrize("argv, flag", [
    (["--plan-form", "wait"], "--plan-form"), (["--max-calls", "2"], "--max-calls")])
def test_plan_options_without_the_plan_index_are_refused(files, capsys, argv, flag):
    code = main(["rank", str(files / "now.csv"), "--model", str(files / "m.skops"),
                 "--budget", "4", *argv, "--no-progress", "--output",
                 str(files / "unused.csv")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert f"{flag} applies only to the plan index: it needs --index plan" in err
    assert not (files / "unused.csv").exists()
    code = main(["simulate", "--arms", "12", "--budget", "2", "--horizon", "3", "--runs", "1",
                 "--train", "60", "--policies", "tari,control", "--forecaster", "arx",
                 *argv, "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "it needs tari-plan in --policies" in err


def test_a_plan_longer_than_the_horizon_is_refused_before_it_is_rolled_out(files, capsys):
    code = main(["rank", str(files / "now.csv"), "--model", str(files / "m.skops"),
                 "--budget", "4", "--horizon", "12", "--index", "plan", "--max-calls",
                 "1000000", "--no-progress", "--output", str(files / "unused.csv")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip() == ("tari rank: error: --max-calls 1000000 is more than 12, for a horizon "
                           "of 12 steps: a plan's calls must fall within the forecast")


@pytest.mark.parametrize("index", ["tari", "plan"])
def test_rank_says_how_many_calls_the_seed_drew(files, capsys, index):
    """The note counts the calls at the lowest index called and the ranked arms tied there
    (every arm's index from the scores of all arms, counted here), only when the seed chose."""
    from policy import score_arms
    from policy.core.plan_policy import PLAN_DEFAULTS
    from policy.deploy.deployment import load_deployment

    out = files / f"calls_{index}.csv"
    args = ["rank", str(files / "now.csv"), "--model", str(files / "m.skops"), "--budget",
            "12", "--horizon", "10", "--index", index, "--no-progress", "--output", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    calls = pd.read_csv(out)
    model, dep = load_deployment(files / "m.skops")
    plan = dict(PLAN_DEFAULTS) if index == "plan" else None
    scores = score_arms(model, dep.read(pd.read_csv(files / "now.csv")),
                        dep.unit_threshold(0.25), 10, plan=plan)
    ranked = scores["tari_index"].dropna()
    col = "plan_index" if index == "plan" else "tari_index"
    last = calls[col].iloc[-1]
    drawn, tied = int((calls[col] == last).sum()), int((ranked == last).sum())
    line = [x for x in text.splitlines() if x.startswith("note: the last")]
    if tied > drawn:
        which = "all 12 calls were" if drawn == 12 else f"the last {drawn} of the 12 calls were"
        assert line == [f"note: {which} drawn by the seed (--seed 0) among the {tied} arms "
                        f"tied at index {last:.3g}; another seed calls others among them"]
    else:
        assert line == []
    assert index == "tari" or tied > drawn      # the plan index ties here; TARI need not


def test_a_plan_list_in_its_files_terms_still_reads_itself():
    """in_own_terms renames a plan-ranked list's columns (PLAN_COLUMNS); its reasons and the
    seed's draw read the same from the renamed list as from the list before."""
    import numpy as np

    from forecast import StateScale
    from policy import CallList, Columns, Deployment
    from policy.core.plan_policy import PLAN_DEFAULTS

    calls = pd.DataFrame({"rank": [1, 2], "arm": ["a", "b"], "time": [5, 5],
                          "state": [0.5, 0.25], "tari_index": [3.0, 1.0],
                          "steps_if_called": [4, 2], "steps_if_not": [1, 1]})
    cl = CallList(calls, pd.DataFrame(columns=["arm", "reason"]), 2, 5,
                  ranked=np.array([3.0, 1.0, 1.0, 1.0, 0.0]), plan=dict(PLAN_DEFAULTS))
    dep = Deployment(Columns("id", "week", "secs", "called"), StateScale(0, 120))
    own = dep.in_own_terms(cl, horizon=10)
    assert list(own.calls.columns) == ["rank", "id", "week", "secs", "plan_index",
                                       "value_if_called", "value_if_never", "reason"]
    assert own.drawn() == cl.drawn() == (1, 3, 1.0)
    assert own.reasons(10).tolist() == cl.reasons(10).tolist() == own.calls["reason"].tolist()
