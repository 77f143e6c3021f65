"""`tari rank` block by block: the file read in pieces, only the running top-k kept in memory.

Two passes over the file. The first reads the arm, time and state columns block by block
and keeps what the ranking needs of the whole population: the sorted arm identifiers
(their number fixes a fractional budget and the tie-breaking permutation), the block in
which each arm's rows end, and the time grid with its latest observed time (so that
``--max-age`` and a step-index model judge every arm against the whole file). The second
reads all the model's columns block by block, scores every arm whose rows are complete and
feeds :class:`policy.deploy.calls.TopCalls`, which keeps the best ``budget`` arms and the skipped
ones.

An arm's rows may lie anywhere in the file: the rows of an arm that continues in a later
block wait (and only they) until the block where its last row is, so a boundary inside an
arm, an arm cut across files or row groups, and an arm whose rows are scattered all give
the call list of the whole file read at once. Memory stays bounded by the block size when
each arm's rows are together (the usual layout, one arm after another); a file sorted by
time instead holds most rows back until its last block, which costs the memory of reading
it whole, never a different answer.
"""

from __future__ import annotations

import os
import sys
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from forecast import NextStateForecaster
from forecast.rollout import compile_ahead
from markovtest import Panel
from markovtest.parse import (
    arm_time,
    check_keys,
    duplicate_message,
    mixed_message,
    show,
    time_grid,
)
from markovtest.seeds import RandomState
from markovtest.tables import is_parquet, read_blocks, read_columns
from policy.deploy.calls import CallList, TopCalls, resolve_budget, score_arms
from policy.deploy.deployment import Deployment

__all__ = ["FileIndex", "index_file", "on_grid", "rank_file", "population_grid",
           "refuse_text_states", "text_states"]

#: Rows per block when ``tari rank`` reads a file.
BLOCK_ROWS = 500_000


def population_grid(distinct: Any, observed: Any, time: str) -> tuple[np.ndarray, int]:
    """The time grid of a whole population, and the position of its latest observed time.

    The grid follows :meth:`markovtest.Panel.from_frame`'s rule (every integer between
    the first and last integer time; otherwise the sorted distinct values), built from the
    distinct time values alone, so it can be computed block by block or partition by
    partition.

    Parameters
    ----------
    distinct : array-like
        The distinct values of the time column (repeats allowed).
    observed : array-like
        The distinct times of rows whose state is not missing.
    time : str
        The time column's name, for messages.

    Returns
    -------
    times : numpy.ndarray
        The grid.
    latest : int
        Position of the latest observed time on it (the last position if none is observed).

    Examples
    --------
    >>> from policy.deploy.stream import population_grid
    >>> times, latest = population_grid([3, 7, 4], [3, 4], "week")
    >>> times.tolist(), latest
    ([3, 4, 5, 6, 7], 1)
    """
    def grid(values: Any) -> np.ndarray:
        values = pd.unique(pd.Series(values))
        frame = pd.DataFrame({"arm": 0, time: values, "state": 0.0})
        return Panel.from_frame(frame, arm="arm", time=time, state="state",
                                state_type="numeric").times

    times = grid(distinct)
    if len(pd.unique(pd.Series(observed))) == 0:
        return times, len(times) - 1
    pos = pd.Index(times).get_indexer(grid(observed))
    return times, int(pos.max())


def on_grid(panel: Panel, times: np.ndarray) -> Panel:
    """``panel`` (a part of a population) put on the population's time grid ``times``.

    Parameters
    ----------
    panel : markovtest.Panel
        Arms read from a block or partition of the file (their own grid).
    times : numpy.ndarray
        The whole file's grid (:func:`policy.deploy.stream.population_grid`).

    Returns
    -------
    markovtest.Panel
        The same arms and rows on ``times``, missing elsewhere.

    Raises
    ------
    ValueError
        If a time of the part is not on the grid (the time column is read as numbers in
        one part of the file and as text in another).

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import Panel
    >>> from policy.deploy.stream import on_grid
    >>> p = Panel([[0.5, 0.4]], times=[3, 4])
    >>> on_grid(p, np.arange(2, 6)).states.tolist()
    [[nan, 0.5, 0.4, nan]]
    """
    pos = pd.Index(times).get_indexer(panel.times)
    if (pos < 0).any():
        words = pd.to_numeric(pd.Series(times), errors="coerce").isna().to_numpy()
        text = times[words] if words.any() else times
        raise ValueError(f"column {panel.names['time']!r} mixes numbers and text (times "
                         f"such as {text[0]!r} in the file): give every row a number or "
                         "every row a label")
    if len(pos) == len(times) and (pos == np.arange(len(times))).all():
        return panel
    shape = (panel.n_arms, len(times))
    states = np.full(shape, np.nan)
    states[:, pos] = panel.states
    actions = None
    if panel.actions is not None:
        actions = np.full(shape, -1, dtype=np.int8)
        actions[:, pos] = panel.actions
    present = np.zeros(shape, dtype=bool)
    present[:, pos] = panel.present
    return Panel(states, actions, arms=panel.arms, times=times, features=panel.features,
                 categories=panel.categories, present=present, names=panel.names)


@dataclass(frozen=True)
class FileIndex:
    """What the ranking needs to know of the whole file before scoring any block.

    Attributes
    ----------
    arms : pandas.Index
        The distinct arms, sorted.
    last_block : numpy.ndarray of int
        For each arm, the block holding its last row.
    times : numpy.ndarray
        The file's time grid.
    latest : int
        Position on ``times`` of the latest time with an observed state.
    dtype : dict
        Column types every CSV chunk is read with.
    n_rows : int

    Examples
    --------
    See :func:`policy.deploy.stream.index_file`.
    """

    arms: pd.Index
    last_block: np.ndarray
    times: np.ndarray
    latest: int
    dtype: dict[str, Any]
    n_rows: int


def _common_dtype(kinds: set[Any]) -> Any:
    """One type for a CSV column that chunks read differently (text wins, then float)."""
    if len(kinds) <= 1:
        return None
    if any(not (pd.api.types.is_numeric_dtype(k) or pd.api.types.is_bool_dtype(k))
           for k in kinds):
        return str
    return float


def index_file(source: str | os.PathLike[str], deployment: Deployment,
               block_rows: int = BLOCK_ROWS) -> FileIndex:
    """The first pass of :func:`~policy.deploy.stream.rank_file`: arms, their last blocks and
    the time grid.

    Parameters
    ----------
    source : str or path-like
        A CSV or Parquet file, or a directory of Parquet files.
    deployment : Deployment
        Columns of the file.
    block_rows : int, default=500000
        Rows per block.

    Returns
    -------
    FileIndex

    Raises
    ------
    ValueError
        If the file cannot be read, lacks the model's columns, is empty, has a row
        without an arm or a time (the row is named by its position in the file), or a state
        that is not a number (counted over the whole file).

    Examples
    --------
    >>> import os, tempfile
    >>> import pandas as pd
    >>> from forecast import StateScale
    >>> from policy import Columns, Deployment
    >>> from policy.deploy.stream import index_file
    >>> path = os.path.join(tempfile.mkdtemp(), "now.csv")
    >>> pd.DataFrame({"id": [2, 1, 2, 1], "week": [0, 0, 1, 1], "secs": [9, 8, 7, None],
    ...               "called": 0}).to_csv(path, index=False)
    >>> dep = Deployment(Columns("id", "week", "secs", "called"), StateScale(0, 120))
    >>> ix = index_file(path, dep, block_rows=3)
    >>> ix.arms.tolist(), ix.last_block.tolist(), ix.times.tolist(), ix.latest
    ([1, 2], [1, 0], [0, 1], 1)
    """
    path = os.fspath(source)
    if not os.path.exists(path):
        raise ValueError(f"file {path!r} does not exist")
    c = deployment.columns
    deployment.check_columns(read_columns(path))
    dtype: dict[str, Any] = {}
    for _ in range(2):  # a second pass only if CSV chunks read the arm or time differently
        arms, blocks, times, observed = [], [], [], []
        kinds: dict[str, set[Any]] = {c.arm: set(), c.time: set()}
        n_rows = 0
        states: list[tuple[int, int, list[str]]] = []
        for b, df in enumerate(read_blocks(path, [c.arm, c.time, c.state], block_rows,
                                           dtype or None)):
            for col in (c.arm, c.time):
                kinds[col].add(df[col].dtype)
            check_keys(df, (c.arm, c.time), n_rows)
            time_grid(df[c.time], c.time, None, df[c.arm], n_rows)
            states.append(text_states(df, deployment))
            uniq = pd.unique(df[c.arm])
            arms.append(pd.Series(uniq))
            blocks.append(np.full(len(uniq), b))
            times.append(pd.Series(pd.unique(df[c.time])))
            observed.append(pd.Series(pd.unique(df.loc[df[c.state].notna(), c.time])))
            n_rows += len(df)
        common = {col: t for col, k in kinds.items() if (t := _common_dtype(k)) is not None}
        if not common or is_parquet(path):
            break
        dtype = common
    if n_rows == 0:
        raise ValueError("the data are empty: no rows")
    refuse_text_states(states, deployment)
    codes, uniq_arms = pd.factorize(pd.concat(arms, ignore_index=True), sort=True)
    last_block = np.zeros(len(uniq_arms), dtype=np.int64)
    np.maximum.at(last_block, codes, np.concatenate(blocks))
    grid, latest = population_grid(pd.concat(times), pd.concat(observed), c.time)
    return FileIndex(pd.Index(uniq_arms), last_block, grid, latest, dtype, n_rows)


def text_states(df: pd.DataFrame, deployment: Deployment,
                 most: int = 3) -> tuple[int, int, list[str]]:
    """A block's states that are not missing, those that do not read as numbers (the rule
    of :meth:`policy.Deployment.read`), and the first ``most`` of these with their arm and
    time: one block's share of the count over a whole file
    (:func:`~policy.deploy.stream.refuse_text_states`).

    Parameters
    ----------
    df : pandas.DataFrame
        A block of the file, with the deployment's columns.
    deployment : Deployment
    most : int, default=3
        Text values to show.

    Returns
    -------
    tuple of (int, int, list of str)
        The states present, those that are text, and the first ``most`` of those shown.

    Examples
    --------
    >>> import pandas as pd
    >>> from forecast import StateScale
    >>> from policy import Columns, Deployment
    >>> from policy.deploy.stream import text_states
    >>> dep = Deployment(Columns("arm", "week", "secs", "called"), StateScale(0, 120))
    >>> df = pd.DataFrame({"arm": ["a", "a", "b"], "week": [1, 2, 1],
    ...                    "secs": ["30", "4O", None], "called": [0, 0, 1]})
    >>> text_states(df, dep)
    (2, 1, ["'4O' (arm 'a', week=2)"])
    """
    c = deployment.columns
    s = df[c.state]
    present = s.notna().to_numpy()
    if pd.api.types.is_numeric_dtype(s) or pd.api.types.is_bool_dtype(s):
        return int(present.sum()), 0, []
    text = present & pd.to_numeric(s, errors="coerce").isna().to_numpy()
    shown = [f"{show(s.iloc[i])!r} ({arm_time(df[c.arm].iloc[i], c.time, df[c.time].iloc[i])})"
             for i in np.flatnonzero(text)[:most]]
    return int(present.sum()), int(text.sum()), shown


def refuse_text_states(blocks: Sequence[tuple[int, int, list[str]]], deployment: Deployment,
                        most: int = 3) -> None:
    """Refuse text among the states, counted over all ``blocks`` (in file order) of
    :func:`~policy.deploy.stream.text_states`, not the block it is in.

    Parameters
    ----------
    blocks : sequence of tuple
        :func:`~policy.deploy.stream.text_states` of each block, in file order.
    deployment : Deployment
    most : int, default=3
        Text values to name.

    Raises
    ------
    ValueError
        If a block holds a state that is text, with the count over all blocks.

    Examples
    --------
    >>> from forecast import StateScale
    >>> from policy import Columns, Deployment
    >>> from policy.deploy.stream import refuse_text_states
    >>> dep = Deployment(Columns("arm", "week", "secs", "called"), StateScale(0, 120))
    >>> refuse_text_states([(2, 0, []), (3, 0, [])], dep)    # numbers only: no error
    >>> refuse_text_states([(2, 0, []), (3, 1, ["'4O' (arm 'a', week=2)"])], dep)
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: state column 'secs' must be numeric: 1 of 5 values is text, '4O' (arm 'a', ...
    """
    n_text = sum(b[1] for b in blocks)
    if n_text:
        shown = [s for b in blocks for s in b[2]][:most]
        raise ValueError(f"state column {deployment.columns.state!r} must be numeric: "
                         + mixed_message(n_text, sum(b[0] for b in blocks), shown,
                                         numeric=True))


def _check_duplicates(df: pd.DataFrame, arm: str, time: str) -> None:
    """Refuse repeated (arm, time) rows, named by their rows in the whole file."""
    t = df[time].to_numpy()
    if t.dtype.kind in "iu" and len(t):     # the usual case, without pandas' two factorisations
        lo, span = int(t.min()), int(t.max()) - int(t.min()) + 1
        codes = df["_code"].to_numpy()
        first = int(codes.min())
        cells = span * (int(codes.max()) - first + 1)
        if cells < 2**62:
            key = (codes - first) * span + (t.astype(np.int64) - lo)
            # one count per cell where the cells are few (arms x times of a block), else a sort
            repeated = np.bincount(key, minlength=cells).max() > 1 if cells <= 4 * len(key) \
                else (np.diff(np.sort(key)) == 0).any()
            if not repeated:
                return
    dup = df.duplicated([arm, time], keep=False).to_numpy()
    if dup.any():
        rows = df["_row"].to_numpy()
        i = int(np.flatnonzero(dup)[np.argmin(rows[dup])])
        a, t = (df[col].to_numpy()[i] for col in (arm, time))
        same = np.sort(rows[(df[arm] == a).to_numpy() & (df[time] == t).to_numpy()])
        raise ValueError(duplicate_message(arm, time, a, t, same))


def rank_file(source: str | os.PathLike[str], model: NextStateForecaster,
              deployment: Deployment, budget: Any, threshold: float, horizon: int = 52,
              cooldown: int = 0, max_age: int | None = None,
              random_state: RandomState = 0,
              block_rows: int = BLOCK_ROWS, n_threads: int | None = None,
              progress: bool = False, plan: Mapping[str, Any] | None = None) -> CallList:
    """:func:`policy.rank_arms` on a file, read and scored block by block.

    The same call list and skipped arms as reading the whole file into one panel and
    calling :func:`policy.rank_arms`, in memory bounded by the block size when each arm's
    rows are together in the file (see the module's notes).

    Parameters
    ----------
    source : str or path-like
        A CSV or Parquet file, or a directory of Parquet files.
    model : NextStateForecaster
    deployment : Deployment
        Columns and scale of the file.
    budget : int, float or str
        Calls, or a fraction of all arms in the file.
    threshold : float
        On [0, 1].
    horizon, cooldown, max_age
        See :func:`policy.score_arms`.
    random_state : int, numpy.random.Generator or None, default=0
        Breaks ties.
    block_rows : int, default=500000
        Rows per block.
    n_threads : int, optional
        Blocks scored at once, each in a thread (default: the cores this process may
        use). The result does not depend on it.
    progress : bool, default=False
        Show a progress bar on stderr (tqdm) of the arms scored, with their rate, once the
        first pass has counted them.
    plan : dict, optional
        Rank by :class:`policy.PlanPolicy`'s index (see :func:`policy.score_arms`).

    Returns
    -------
    CallList

    Raises
    ------
    ValueError
        As :meth:`policy.Deployment.read` and :func:`policy.select_calls`; a repeated
        (arm, time) row is an error wherever its copies lie.

    Examples
    --------
    >>> import os, tempfile
    >>> from forecast import ARXForecaster, StateScale
    >>> from policy import Columns, Deployment, make_agents, simulate_agents
    >>> from policy.deploy.stream import rank_file
    >>> f = ARXForecaster(history=3).fit(simulate_agents(make_agents(50, random_state=0),
    ...                                                  random_state=0))
    >>> now = simulate_agents(make_agents(20, random_state=1), n_steps=6, random_state=1)
    >>> path = os.path.join(tempfile.mkdtemp(), "now.csv")
    >>> now.to_frame().to_csv(path, index=False)
    >>> dep = Deployment(Columns("arm", "step", "state", "action"), StateScale(0, 1))
    >>> rank_file(path, f, dep, 0.1, 0.25, horizon=20, block_rows=7).calls.arm.tolist()
    [2, 4]
    """
    if isinstance(block_rows, bool) or not isinstance(block_rows, (int, np.integer)) \
            or block_rows < 1:
        raise ValueError(f"block_rows must be a positive integer; got {block_rows!r}")
    compile_ahead(model)    # beside the first pass: the first block's scoring then waits less
    ix = index_file(source, deployment, block_rows)
    top = TopCalls(len(ix.arms), resolve_budget(budget, len(ix.arms)), random_state, plan)

    def score(df: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray]:
        panel = on_grid(deployment.read(df), ix.times)
        scores = score_arms(model, panel, threshold, horizon, cooldown, max_age,
                            latest=ix.latest, plan=plan)
        return scores, ix.arms.get_indexer(scores["arm"])

    def take(block: tuple[pd.DataFrame, np.ndarray]) -> None:
        top.add(*block)
        bar.update(len(block[0]))

    workers = n_threads or len(os.sched_getaffinity(0))
    pending: deque[Future[tuple[pd.DataFrame, np.ndarray]]] = deque()
    pool = ThreadPoolExecutor(max_workers=workers)
    bar = _arms_bar(len(ix.arms), progress)
    try:
        for df in _complete_arms(source, deployment, ix, block_rows):
            pending.append(pool.submit(score, df))
            if len(pending) > workers:
                take(pending.popleft().result())
        while pending:
            take(pending.popleft().result())
    except BaseException:
        bar.leave = False       # an error leaves only its own line on stderr
        raise
    finally:
        bar.close()
        pool.shutdown(wait=True, cancel_futures=True)
    return top.result()


#: The bar's text: whole arms with thousands separators ("61/61 arms", "1,000,000/1,000,000
#: arms"), the rate scaled by tqdm ("2.5k arms/s").
_BAR_FORMAT = ("{l_bar}{bar}| {n:,}/{total:,}{unit} [{elapsed}<{remaining}, "
               "{rate_fmt}{postfix}]")


def _arms_bar(total: int, progress: bool) -> tqdm:
    """:func:`rank_file`'s progress bar on stderr: arms scored out of ``total``."""
    return tqdm(total=total, desc="scoring", unit=" arms", unit_scale=True,
                bar_format=_BAR_FORMAT, disable=not progress, file=sys.stderr)


def _complete_arms(source: str | os.PathLike[str], deployment: Deployment, ix: FileIndex,
                   block_rows: int) -> Iterator[pd.DataFrame]:
    """The file's rows in blocks of whole arms, in file order: an arm continuing in a later
    block waits there (its rows only), checked for repeated (arm, time) rows."""
    c = deployment.columns
    waiting: pd.DataFrame | None = None
    start = 0
    for b, df in enumerate(read_blocks(source, c.names(), block_rows, ix.dtype or None)):
        code = ix.arms.get_indexer(df[c.arm])
        if (code < 0).any():
            raise ValueError(f"the file changed while it was read (arm "
                             f"{df[c.arm].iloc[int(np.flatnonzero(code < 0)[0])]!r} is new)")
        df = df.assign(_row=np.arange(start, start + len(df)), _code=code)
        start += len(df)
        if waiting is not None:
            df = pd.concat([waiting, df], ignore_index=True)
        done = ix.last_block[df["_code"].to_numpy()] <= b
        waiting = None if done.all() else df[~done]
        df = df[done]
        if len(df):
            _check_duplicates(df, c.arm, c.time)
            yield df[c.names()].reset_index(drop=True)
    if waiting is not None:
        raise ValueError("the file changed while it was read (rows of "
                         f"{waiting[c.arm].iloc[0]!r} are missing)")
