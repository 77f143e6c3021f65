"""Call lists that do not depend on how the file is cut (issue 13 item 3).

The population is cut across Parquet files and row groups so that whole files (and, on
Dask, whole partitions) hold only arms whose last state is stale, arms start at different
weeks (so a block's own first week is not the file's), and the model uses the step index.
The reference is the one-process ranking of the same rows read as one table.
"""

import itertools

import numpy as np
import pandas as pd
import pytest

from forecast import ARXForecaster, StateScale
from policy import Columns, Deployment, rank_arms
from policy.cli import main
from policy.deploy.deployment import read_panel, save_deployment

from ..programme import history_frame

COLS = Columns("id", "week", "secs", "called")
SCALE = StateScale(0, 120)
RANK = ["--budget", "4", "--horizon", "15", "--max-age", "1", "--cooldown", "2"]


def population(n_arms=36, n_steps=14, seed=7):
    """Arms with ragged starts; the first third end three weeks early (stale)."""
    df = history_frame(n_arms=n_arms, n_steps=n_steps, seed=seed)
    rng = np.random.default_rng(seed)
    arm = df.id.str[1:].astype(int)
    start = rng.integers(0, 4, n_arms)[arm]
    stale = arm < n_arms // 3
    keep = (df.week >= start) & ~(stale & (df.week > n_steps - 4))
    return df[keep].reset_index(drop=True), sorted(df.id[stale].unique())


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("partitions")
    df, stale = population()
    df.to_csv(d / "all.csv", index=False)
    df = pd.read_csv(d / "all.csv")  # the parts hold exactly what the CSV reads as
    parts = d / "parts"
    parts.mkdir()
    # file 0 and 1: stale arms only; then files cut inside arms, in row groups of 7 rows
    bounds = [0, int((df.id.isin(stale[:6])).sum()), int(df.id.isin(stale).sum())]
    bounds += [bounds[-1] + 45, bounds[-1] + 130, len(df)]
    for j, (lo, hi) in enumerate(itertools.pairwise(bounds)):
        df.iloc[lo:hi].to_parquet(parts / f"part-{j}.parquet", index=False, row_group_size=7)
    train = history_frame(n_arms=80, n_steps=16, seed=3)
    model = ARXForecaster(history=3, step_index=True).fit(read_panel(train, COLS, SCALE))
    save_deployment(model, Deployment(COLS, SCALE, 30.0), d / "m.skops")
    return d, stale


def dep_of(d):
    from policy.deploy.deployment import load_deployment

    return load_deployment(d / "m.skops")[1]


def one_process(d):
    """The reference: the whole file in one panel, scored and ranked in memory."""
    from policy.deploy.deployment import load_deployment

    model, dep = load_deployment(d / "m.skops")
    return rank_arms(model, dep.read(d / "all.csv"), 4, dep.unit_threshold(), 15, 2, 1)


def test_the_population_has_stale_only_files_and_stale_arms_are_skipped(files):
    d, stale = files
    first = pd.read_parquet(d / "parts" / "part-0.parquet")
    assert first.id.isin(stale).all()
    ref = one_process(d)
    reasons = ref.skipped.set_index("arm").reason
    assert set(stale) <= set(reasons.index)
    assert all("more than 1 steps before the latest" in reasons[a] for a in stale)
    assert reasons.str.contains("cool-down").any()


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    pytest.importorskip("dask.dataframe")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=":0", processes=True) as c:
        yield c


@pytest.mark.parametrize("engine", ["local", "dask"])
@pytest.mark.parametrize("source", ["parts", "all.csv"])
def test_call_and_skipped_lists_equal_one_process(files, tmp_path, capsys, request, engine,
                                                   source):
    d, _ = files
    extra = ["--block-rows", "10"]  # blocks cut inside arms, files and row groups
    if engine == "dask":
        extra = ["--engine", "dask", "--scheduler",
                 request.getfixturevalue("cluster").scheduler_address]
    ref = one_process(d)
    out = tmp_path / "calls.csv"
    assert main(["rank", str(d / source), "--model", str(d / "m.skops"), *RANK,
                 "--output", str(out), *extra]) == 0, \
        capsys.readouterr().err
    capsys.readouterr()
    calls = pd.read_csv(out)
    skipped = pd.read_csv(tmp_path / "calls_skipped.csv")
    ref = dep_of(d).in_own_terms(ref, 15)
    pd.testing.assert_frame_equal(calls, ref.calls.astype({"week": int}), check_dtype=False)
    pd.testing.assert_frame_equal(skipped, ref.skipped, check_dtype=False)
