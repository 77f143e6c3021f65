"""tari fit --forecaster auto: the table it chose from, the model file, bad grids."""

import numpy as np
import pytest

from forecast import StateScale, make_forecaster
from policy.cli import main
from policy.deploy.deployment import Columns, load_deployment, read_panel

from .programme import COLS, history_frame

AUTO = ["--forecaster", "auto", "--forecasters", "arx,knn", "--histories", "1,3",
        "--horizon", "4", "--folds", "3"]


@pytest.fixture(scope="module")
def history(tmp_path_factory):
    path = tmp_path_factory.mktemp("auto") / "history.csv"
    history_frame(n_arms=12, n_steps=14).to_csv(path, index=False)
    return path


def table_start(lines):
    """The line of the table's column names."""
    return next(i for i, ln in enumerate(lines)
                if ln.split() == ["error", "se", "gap", "gap_se", "fit_s"])


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_auto_prints_its_table_and_saves_the_chosen_model(history, capsys, tmp_path):
    code, out, err = run(["fit", str(history), *COLS, *AUTO, "--output",
                          str(tmp_path / "m.skops")], capsys)
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("Held-out rollout errors: 3 folds of whole arms (12 arms), up "
                               "to 4 steps ahead")
    assert all(len(ln) <= 100 for ln in lines)
    lines = lines[table_start(lines) - 1:]
    assert lines[1].split() == ["error", "se", "gap", "gap_se", "fit_s"]
    assert lines[2].split() == ["kind", "history"]
    assert [ln.split()[0] for ln in lines[3:7]] == ["arx", "3", "knn", "3"]
    assert lines[3].split()[1] == lines[5].split()[1] == "1"
    chose = next(ln for ln in lines if ln.startswith("chose "))
    f, dep = load_deployment(tmp_path / "m.skops")
    assert chose.startswith(f"chose {dep.forecaster}, history {f.history}:")
    assert f"fitted {dep.forecaster} (history {f.history}) on {dep.info['windows']}" in out
    # the saved model is the chosen kind fitted on every arm, as tari fit fits it
    panel = read_panel(history, Columns("id", "week", "secs", "called"), StateScale(0, 120))
    ref = make_forecaster(dep.forecaster, f.history).fit(panel)
    X = np.random.default_rng(0).random((20, len(f.layout_.names)))
    np.testing.assert_array_equal(f.predict_next(X), ref.predict_next(X))


def test_auto_folds_follow_the_seed(history, capsys, tmp_path):
    tables = []
    for seed in ("0", "0", "1"):
        code, out, err = run(["fit", str(history), *COLS, *AUTO[:5], "1", "--horizon", "4",
                              "--seed", seed, "--output", str(tmp_path / f"m{seed}.skops")],
                             capsys)
        assert code == 0, err
        lines = out.splitlines()
        rows = lines[table_start(lines) + 2: table_start(lines) + 4]
        tables.append([ln.split()[2:4] for ln in rows])   # error, se
    assert tables[0] == tables[1] != tables[2]


@pytest.mark.parametrize("args, message", [
    (["--forecaster", "auto", "--histories", "2,x"],
     "--histories must be comma-separated positive integers; got '2,x'"),
    (["--forecaster", "auto", "--histories", "0,2"],
     "--histories must be comma-separated positive integers; got '0,2'"),
    (["--forecaster", "auto", "--histories", "2,2"], "--histories names a value twice"),
    (["--forecaster", "auto", "--forecasters", "arx,lstm"],
     "--forecasters: unknown forecaster 'lstm'; choose from arx, gbm, knn"),
    (["--forecaster", "auto", "--history", "3"],
     "--history is chosen by --forecaster auto; give the candidates with --histories"),
    (["--histories", "2,3"], "--histories is for --forecaster auto only"),
    (["--forecaster", "knn", "--folds", "4"], "--folds is for --forecaster auto only"),
    (["--forecaster", "auto", "--folds", "1"], "--folds: must be at least 2"),
    (["--forecaster", "auto", "--horizon", "0"], "--horizon: must be at least 1"),
    (["--forecaster", "auto", "--folds", "13"], "cv=13 folds need at least 13 arms"),
])
def test_bad_grids_exit_2_with_one_line(args, message, history, capsys, tmp_path):
    code, out, err = run(["fit", str(history), *COLS, *args, "--output",
                          str(tmp_path / "m.skops")], capsys)
    assert code == 2 and message in err and err.count("\n") == 1, err
    assert not (tmp_path / "m.skops").exists()
