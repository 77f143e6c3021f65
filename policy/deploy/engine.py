"""Scale-out on Dask: rank arms partition by partition, run simulation grids on a cluster.

Nothing here is a scheduler of its own: ranking is embarrassingly parallel across arms
once the model is fitted (``dask.dataframe`` partitions, each arm whole in one of them),
and the simulation runs are independent jobs handed to joblib's Dask backend. Without
``scheduler`` a :class:`distributed.LocalCluster` is started for the call and closed after.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import numpy as np
import pandas as pd

from forecast import NextStateForecaster
from markovtest.tables import read_dask
from policy.deploy.calls import SCORE_COLUMNS, score_arms
from policy.deploy.deployment import Deployment
from policy.deploy.stream import on_grid, population_grid, refuse_text_states, text_states

__all__ = ["dask_client", "score_arms_dask"]


def _require_dask() -> None:
    try:
        import dask.dataframe  # noqa: F401
        import distributed  # noqa: F401
    except ImportError:
        raise ValueError("the Dask engine needs dask and distributed: "
                         "pip install 'tari[dask]'") from None


@contextmanager
def dask_client(scheduler: str | None = None, n_workers: int | None = None) -> Iterator[Any]:
    """A ``distributed.Client`` on ``scheduler``, or on a local cluster made for the block.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``). Default: start a
        ``LocalCluster`` on loopback, one single-threaded worker process per core.
    n_workers : int, optional
        Workers of the local cluster (default: the number of cores).

    Yields
    ------
    distributed.Client

    Raises
    ------
    ValueError
        If dask is not installed or the scheduler cannot be reached.

    Examples
    --------
    >>> from policy.deploy.engine import dask_client
    >>> with dask_client(n_workers=1) as client:                   # doctest: +SKIP
    ...     client.submit(sum, [1, 2]).result()
    3
    """
    _require_dask()
    from distributed import Client, LocalCluster

    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout="10s")
        else:
            cluster = LocalCluster(n_workers=n_workers or os.cpu_count() or 1,
                                   threads_per_worker=1, host="127.0.0.1",
                                   dashboard_address=":0", processes=True)
            client = Client(cluster)
    except OSError as exc:
        if cluster is not None:
            cluster.close()
        raise ValueError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from None
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _score_partition(df: pd.DataFrame, model: NextStateForecaster, deployment: Deployment,
                     threshold: float, horizon: int, cooldown: int,
                     max_age: int | None, times: np.ndarray, latest: int,
                     plan: Mapping[str, Any] | None = None) -> pd.DataFrame:
    if len(df) == 0:
        return _meta(df, deployment)
    panel = on_grid(deployment.read(df.reset_index(drop=True)), times)
    return score_arms(model, panel, threshold, horizon, cooldown, max_age, latest=latest,
                      plan=plan)


def _partition_text_states(df: pd.DataFrame, deployment: Deployment) -> pd.DataFrame:
    """One row: the partition's :func:`policy.deploy.stream.text_states`."""
    return pd.DataFrame({"counts": [text_states(df, deployment)]})


def _meta(df: Any, deployment: Deployment) -> pd.DataFrame:
    c = deployment.columns
    return pd.DataFrame({
        "arm": pd.Series([], dtype=df[c.arm].dtype), "time": pd.Series([], dtype=object),
        "state": pd.Series([], dtype=float), "tari_index": pd.Series([], dtype=float),
        "steps_if_called": pd.Series([], dtype="Int64"),
        "steps_if_not": pd.Series([], dtype="Int64"), "reason": pd.Series([], dtype=object),
    })[SCORE_COLUMNS]


def score_arms_dask(source: str | os.PathLike[str], model: NextStateForecaster,
                    deployment: Deployment, client: Any, threshold: float,
                    horizon: int = 52, cooldown: int = 0,
                    max_age: int | None = None,
                    plan: Mapping[str, Any] | None = None) -> pd.DataFrame:
    """:func:`policy.score_arms` over the partitions of a file or directory, on a cluster.

    The rows are shuffled so that every arm lies whole in one partition, each partition is
    read and validated like a single file, put on the whole file's time grid (so that
    ``max_age`` and a step-index model judge its arms as in one piece), scored, and the
    tables are concatenated.
    :func:`policy.select_calls` on the result gives the same call list as the
    single-process :func:`policy.rank_arms`.

    Parameters
    ----------
    source : str or path-like
        A CSV or Parquet file, or a directory of Parquet files.
    model : NextStateForecaster
    deployment : Deployment
        Columns and scale of the file.
    client : distributed.Client
    threshold : float
        On [0, 1].
    horizon, cooldown, max_age, plan
        See :func:`policy.score_arms`.

    Returns
    -------
    pandas.DataFrame
        :func:`policy.score_arms`' table for all arms.

    Raises
    ------
    ValueError
        If the source cannot be read, lacks the model's columns, or holds invalid rows.

    Examples
    --------
    See the user guide, "Scaling out with Dask".
    """
    _require_dask()

    ddf = read_dask(source)
    deployment.check_columns(ddf.columns)
    c = deployment.columns
    ddf = ddf[c.names()]
    distinct, observed, states = client.compute(
        [ddf[c.time].drop_duplicates(), ddf[c.time][~ddf[c.state].isna()].drop_duplicates(),
         ddf.map_partitions(_partition_text_states, deployment,
                            meta=pd.DataFrame({"counts": pd.Series([], dtype=object)}))],
        sync=True)
    if len(distinct) == 0:
        raise ValueError("the data are empty: no rows")
    refuse_text_states(states["counts"].tolist(), deployment)   # the partitions in file order
    times, latest = population_grid(distinct, observed, c.time)
    ddf = ddf.shuffle(on=c.arm)
    [model_f] = client.scatter([model], broadcast=True)
    parts = ddf.map_partitions(_score_partition, model_f, deployment, threshold, horizon,
                               cooldown, max_age, times, latest, plan,
                               meta=_meta(ddf._meta, deployment))
    out = client.compute(parts).result()
    dup = out["arm"].duplicated()
    if dup.any():  # cannot happen after the shuffle; a guard, not a fallback
        raise ValueError(f"arm {out['arm'][dup].iloc[0]!r} was split across partitions")
    return out.reset_index(drop=True)
