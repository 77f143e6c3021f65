"""`tari rank` on crafted model files: exit 2, one line on stderr, no call list."""

import re

import pytest

from forecast import StateScale
from policy import Columns, fit_deployment
from policy.cli import main

from ...forecast.crafted import CASES, craft
from ..programme import history_frame


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """The history file and a fitted (forecaster, deployment) per model kind."""
    d = tmp_path_factory.mktemp("trust")
    history_frame().to_csv(d / "history.csv", index=False)
    cols = Columns("id", "week", "secs", "called")
    return d, {kind: fit_deployment(d / "history.csv", cols, StateScale(0, 120), kind,
                                    history=4, threshold=30)
               for kind in ("arx", "knn")}


def rank(d, model, out, capsys):
    code = main(["rank", str(d / "history.csv"), "--model", str(model), "--budget", "2",
                 "--output", str(out)])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("case", list(CASES))
def test_rank_refuses_crafted_files(fitted, case, capsys, tmp_path):
    d, models = fitted
    kind, change, message = CASES[case]
    forecaster, dep = models[kind]
    meta = {"deployment": dep.to_dict()}
    craft(tmp_path / "crafted.skops", change(forecaster), meta)
    out = tmp_path / "calls.csv"
    code, err = rank(d, tmp_path / "crafted.skops", out, capsys)
    assert code == 2 and err.count("\n") == 1 and re.search(message, err), err
    assert not out.exists() and not (tmp_path / "calls_skipped.csv").exists()
    craft(tmp_path / "plain.skops", forecaster, meta)     # unchanged, the same file ranks
    code, err = rank(d, tmp_path / "plain.skops", out, capsys)
    assert code == 0 and out.exists(), err


@pytest.mark.parametrize("model", ["arx", "gbm", "knn"])
def test_tari_fit_files_hold_only_trusted_types(model, capsys, tmp_path):
    """What `tari fit` wraps around the forecaster (the column description) is trusted."""
    from forecast import persistence
    from policy import load_deployment

    from ..programme import COLS

    df = history_frame(n_arms=20, n_steps=10)
    df["age"] = df["id"].str[1:].astype(int) % 7
    df.to_csv(tmp_path / "h.csv", index=False)
    path = tmp_path / "m.skops"
    assert main(["fit", str(tmp_path / "h.csv"), *COLS, "--features", "age", "--forecaster", model,
                 "--history", "3", "--threshold", "30", "--output", str(path)]) == 0
    nodes = set(persistence._node_types(persistence._read_schema(path.read_bytes())))
    assert nodes <= persistence.trusted_types()
    forecaster, dep = load_deployment(path)
    assert dep.forecaster == model and forecaster.layout_.features == ("age",)
