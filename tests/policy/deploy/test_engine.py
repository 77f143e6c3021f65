"""The Dask engine on a real distributed.LocalCluster on loopback: same results as one process."""

import numpy as np
import pandas as pd
import pytest

distributed = pytest.importorskip("distributed")
pytest.importorskip("dask.dataframe")

from policy import rank_arms, select_calls, simulate  # noqa: E402
from policy.cli import main  # noqa: E402
from policy.deploy.deployment import load_deployment  # noqa: E402
from policy.deploy.engine import score_arms_dask  # noqa: E402

from ..programme import COLS, history_frame  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=":0", processes=True) as c:
        with distributed.Client(c) as client:
            yield c, client


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("dask")
    df = history_frame(n_arms=60, n_steps=12, seed=4)
    df.to_csv(d / "all.csv", index=False)
    parts = d / "parts"
    parts.mkdir()
    # files cut across arms on purpose: an arm's rows lie in two files
    # the parts hold exactly what the CSV reads as (CSV float parsing is not bit-exact)
    shuffled = pd.read_csv(d / "all.csv").sample(frac=1, random_state=0).reset_index(drop=True)
    for j, rows in enumerate(np.array_split(np.arange(len(shuffled)), 3)):
        shuffled.iloc[rows].to_parquet(parts / f"part-{j}.parquet", index=False)
    assert main(["fit", str(d / "all.csv"), *COLS, "--threshold", "30", "--history", "4",
                 "--forecaster", "gbm", "--output", str(d / "m.skops")]) == 0
    return d


def test_scores_equal_single_process(cluster, data):
    _, client = cluster
    model, dep = load_deployment(data / "m.skops")
    thr = dep.unit_threshold()
    local = rank_arms(model, dep.read(data / "all.csv"), 6, thr, 20, random_state=2)
    scores = score_arms_dask(data / "parts", model, dep, client, thr, 20)
    assert len(scores) == 60 and not scores.arm.duplicated().any()
    far = select_calls(scores, 6, random_state=2)
    pd.testing.assert_frame_equal(local.calls, far.calls)


@pytest.mark.parametrize("source, budget", [("parts", "0.1"), ("all.csv", "5")])
def test_cli_rank_on_dask_writes_the_same_file(cluster, data, tmp_path, capsys, source, budget):
    """A Parquet directory cut across arms, and a CSV file read in blocks by dask."""
    c, _ = cluster
    common = [str(data / source), "--model", str(data / "m.skops"), "--budget", budget,
              "--horizon", "20"]
    assert main(["rank", *common, "--output", str(tmp_path / "local.csv")]) == 0
    assert main(["rank", *common, "--engine", "dask", "--scheduler", c.scheduler_address,
                 "--output", str(tmp_path / "dask.csv")]) == 0
    capsys.readouterr()
    assert (tmp_path / "local.csv").read_bytes() == (tmp_path / "dask.csv").read_bytes()
    assert (tmp_path / "local_skipped.csv").read_bytes() == \
        (tmp_path / "dask_skipped.csv").read_bytes()


def test_bad_rows_on_a_worker_are_one_line(cluster, data, tmp_path, capsys):
    c, _ = cluster
    df = pd.read_csv(data / "all.csv")
    pd.concat([df, df.iloc[[3]]]).to_parquet(tmp_path / "dup.parquet", index=False)
    code = main(["rank", str(tmp_path / "dup.parquet"), "--model", str(data / "m.skops"),
                 "--budget", "2", "--engine", "dask", "--scheduler", c.scheduler_address,
                 "--output", str(tmp_path / "c.csv")])
    err = capsys.readouterr().err
    assert code == 2 and "duplicate (arm, time) rows" in err and err.count("\n") == 1
    assert not (tmp_path / "c.csv").exists()


def test_unreachable_scheduler(data, tmp_path, capsys):
    code = main(["rank", str(data / "all.csv"), "--model", str(data / "m.skops"),
                 "--budget", "2", "--engine", "dask", "--scheduler", "tcp://127.0.0.1:9",
                 "--output", str(tmp_path / "c.csv")])
    err = capsys.readouterr().err
    assert code == 2 and "cannot reach the Dask scheduler" in err and err.count("\n") == 1


@pytest.mark.slow
def test_simulation_runs_on_dask_equal_one_process(cluster):
    _, client = cluster
    kw = dict(policies=["tari", "random", "control"], n_arms=12, budget=2, horizon=4,
              runs=3, n_train=100, random_state=3)
    one = simulate(**kw, n_jobs=1)
    far = simulate(**kw, client=client)
    for name in one.engagement:
        np.testing.assert_array_equal(one.engagement[name], far.engagement[name])



def test_a_typo_in_a_state_is_counted_over_all_partitions(cluster, data, tmp_path, capsys):
    """The message of one process, not of the partition the typo is in."""
    c, _ = cluster
    parts = tmp_path / "parts"
    parts.mkdir()
    for j, f in enumerate(sorted((data / "parts").glob("*.parquet"))):
        df = pd.read_parquet(f)
        df["secs"] = df.secs.map(lambda v: None if pd.isna(v) else str(v))   # text, as CSV
        df.loc[[5, 9][: j + 1], "secs"] = "n/a"
        df.to_parquet(parts / f.name, index=False)
    args = ["rank", str(parts), "--model", str(data / "m.skops"), "--budget", "2",
            "--output", str(tmp_path / "c.csv")]
    errs = []
    for engine in (["--no-progress"], ["--engine", "dask", "--scheduler", c.scheduler_address]):
        assert main([*args, *engine]) == 2
        errs.append(capsys.readouterr().err)
    local, far = errs
    assert local.startswith("tari rank: error: state column 'secs' must be numeric: 5 of 720 "
                            "values are text, 'n/a' (arm "), local
    assert far == local and far.count("\n") == 1
    assert not (tmp_path / "c.csv").exists()
