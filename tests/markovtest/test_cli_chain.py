"""The command's --stationarity, --stationarity-by, --gof and --save-chain."""

import json
import re

import numpy as np
import pandas as pd
import pytest

from markovtest import Panel, fit_chain, gof_test, read_chain, stationarity_test
from markovtest.cli import main


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def _panel_file(tmp_path, n_arms=8, length=24, seed=0):
    rng = np.random.default_rng(seed)
    df = pd.DataFrame({"id": np.repeat(np.arange(n_arms), length),
                       "t": np.tile(np.arange(length), n_arms),
                       "x": rng.integers(0, 2, n_arms * length),
                       "a": rng.integers(0, 2, n_arms * length)})
    df["month"] = np.where(df["t"] < 10, "jan", "feb")
    path = tmp_path / "data.csv"
    df.to_csv(path, index=False)
    return path, df


COLS = ["--arm", "id", "--time", "t", "--state", "x", "--action", "a", "--max-order", "1"]


def test_stationarity_table_equals_the_library(tmp_path, capsys):
    path, df = _panel_file(tmp_path)
    code, out, err = run([str(path), *COLS, "--stationarity", "3", "--n-boot", "99",
                          "--format", "csv"], capsys)
    assert code == 0 and err == "", err
    table = pd.read_csv(pd.io.common.StringIO(out), index_col="order")
    panel = Panel.from_frame(df, arm="id", time="t", state="x", action="a")
    for h in (0, 1):
        res = stationarity_test(panel, h, blocks=3, start=1, method="conditional", n_boot=99)
        assert table.loc[h, "stat_g2"] == pytest.approx(res.statistic)
        assert table.loc[h, "stat_df"] == res.df
        assert table.loc[h, "stat_p_mc"] == pytest.approx(res.pvalue)
    code, out, _ = run([str(path), *COLS, "--stationarity", "3", "--n-boot", "99"], capsys)
    assert "stationarity: is the order-h chain the same in 3 equal blocks" in out
    assert max(len(line) for line in out.splitlines()) <= 100
    h = int(re.search(r"selected order: .*test (\d)", out).group(1))
    p_h = table.loc[h, "stat_p_mc"]   # the verdict reads the order the test criterion selects
    verdict = (f"no evidence against: the order-{h} chain is the same in 3 equal blocks"
               if p_h > 0.05 else f"rejected, evidence against: the order-{h} chain is the same")
    words = " ".join(out.split())
    assert f"verdict at order {h}: p(MC) = {p_h:.4f}" in words and verdict in words


def test_stationarity_by_column(tmp_path, capsys):
    path, df = _panel_file(tmp_path)
    code, out, err = run([str(path), *COLS, "--stationarity-by", "month", "--n-boot", "99",
                          "--format", "json"], capsys)
    assert code == 0, err
    doc = json.loads(out)["stationarity"]
    assert doc["by"] == "month" and doc["blocks"] == ["feb", "jan"]
    panel = Panel.from_frame(df, arm="id", time="t", state="x", action="a")
    res = stationarity_test(panel, 1, by=np.where(np.arange(24) < 10, "jan", "feb"), start=1,
                            method="g2")
    assert doc["table"][1]["g2"] == pytest.approx(res.statistic)


def test_save_chain_then_gof(tmp_path, capsys):
    path, df = _panel_file(tmp_path)
    chain_path = tmp_path / "chain.json"
    code, out, err = run([str(path), *COLS, "--save-chain", str(chain_path), "--chain-order",
                          "1"], capsys)
    assert code == 0, err
    panel = Panel.from_frame(df, arm="id", time="t", state="x", action="a")
    fitted = fit_chain(panel, 1)
    assert (f"written: {chain_path}, the order-1 chain fitted on all {fitted.nobs} targets"
            in " ".join(out.split()))
    pd.testing.assert_frame_equal(read_chain(chain_path), fitted.params)
    other, odf = _panel_file(tmp_path / ".." / tmp_path.name, seed=1)
    code, out, err = run([str(other), *COLS, "--gof", str(chain_path), "--n-boot", "99",
                          "--format", "json"], capsys)
    assert code == 0, err
    doc = json.loads(out)["gof"]
    res = gof_test(Panel.from_frame(odf, arm="id", time="t", state="x", action="a"), fitted,
                   method="montecarlo", n_boot=99)
    assert doc["order"] == 1 and doc["action_context"] == "current"
    assert doc["table"][0]["g2"] == pytest.approx(res.statistic)
    assert doc["table"][0]["p_mc"] == pytest.approx(res.pvalue)


def test_gof_with_labelled_states_from_a_discretised_panel(tmp_path, capsys):
    """States written as text in the chain file match the data's labels."""
    path, _ = _panel_file(tmp_path)
    chain_path = tmp_path / "chain.json"
    args = [str(path), *COLS, "--threshold", "1", "--max-order", "1"]
    assert run(args + ["--save-chain", str(chain_path)], capsys)[0] == 0
    assert json.loads(chain_path.read_text())["states"] == ["(-inf, 1)", "[1, inf)"]
    code, out, err = run(args + ["--gof", str(chain_path), "--n-boot", "19"], capsys)
    assert code == 0, err
    assert "goodness of fit: do the transitions come from the order-" in out


@pytest.mark.parametrize(("extra", "message"), [
    (["--stationarity", "1"], "argument --stationarity: must be at least 2; got 1"),
    (["--stationarity", "99"], "--stationarity 99 is more than the 24 steps"),
    (["--stationarity", "2", "--stationarity-by", "month"], "not allowed with argument"),
    (["--stationarity-by", "nope"], "'nope'"),
    (["--gof", "missing.json"], "missing.json"),
])
def test_errors_are_one_line(tmp_path, capsys, extra, message):
    path, _ = _panel_file(tmp_path)
    code, _, err = run([str(path), *COLS, *extra], capsys)
    assert code == 2 and err.count("\n") == 1 and message in err, err


def test_gof_file_errors(tmp_path, capsys):
    path, _ = _panel_file(tmp_path)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    code, _, err = run([str(path), *COLS, "--gof", str(bad)], capsys)
    assert code == 2 and "is not JSON" in err
    wrong = tmp_path / "wrong.json"
    doc = json.loads(fit_chain([[0, 0, 1, 1, 0]], order=1).to_json())
    wrong.write_text(json.dumps(doc))    # a chain without actions: the data's are ignored
    assert run([str(path), *COLS, "--gof", str(wrong)], capsys)[0] == 0
    doc["contexts"][0]["p"] = [0.5]
    wrong.write_text(json.dumps(doc))
    code, _, err = run([str(path), *COLS, "--gof", str(wrong)], capsys)
    assert code == 2 and "context entry 0 must have 1 states (s), 0 actions (a) and 2 " \
        "probabilities (p)" in err
