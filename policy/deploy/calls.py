"""The weekly call list: rank every arm by its TARI index and pick whom to call."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from sklearn.utils.validation import check_is_fitted

from forecast import NextStateForecaster
from forecast.rollout import StartWindows, window_rows
from forecast.windows import feature_matrix
from markovtest import Panel
from markovtest.files import atomic_write
from markovtest.seeds import RandomState
from policy.core.base import acted_within
from policy.core.budget import resolve_budget
from policy.core.plan_policy import PLAN_DEFAULTS, check_plan
from policy.core.plans import plan_index, plan_values
from policy.core.tari import tari_index

__all__ = ["CallList", "TooFewCallable", "TopCalls", "rank_arms", "reason_counts",
           "resolve_budget", "score_arms", "select_calls"]

#: Columns of :func:`score_arms`' table, in order.
SCORE_COLUMNS = ["arm", "time", "state", "tari_index", "steps_if_called", "steps_if_not",
                 "reason"]

#: The names ``tari rank --index plan`` writes for the index and its two values (the plan
#: index, and the values of calling once now and of never calling, in the plan's terms).
PLAN_COLUMNS = {"tari_index": "plan_index", "steps_if_called": "value_if_called",
                "steps_if_not": "value_if_never"}


@dataclass(frozen=True)
class CallList:
    """Whom to call at this step, and the arms that could not be ranked or called.

    Attributes
    ----------
    calls : pandas.DataFrame
        One row per arm to call, best first: ``rank``, ``arm``, ``time`` (of the arm's
        last state), ``state`` (that state, on [0, 1]), ``tari_index``,
        ``steps_if_called`` and ``steps_if_not`` (Algorithm 1's u and v: forecast steps
        until disengagement if called once now / if never called; ``horizon + 1`` when the
        forecast stays engaged throughout).
    skipped : pandas.DataFrame
        ``arm`` and ``reason`` of every arm that was not ranked (history too short, a
        missing action, a stale last state) or may not be called (cool-down).
    budget : int
        Number of calls.
    n_arms : int
        Arms in the input.
    ranked : numpy.ndarray
        The TARI index of every arm that was ranked (could be called), in no order: what
        :meth:`reasons` counts ranks and ties in.
    last_times : numpy.ndarray
        The time of the last state of every ranked arm, aligned with ``ranked``: what
        :meth:`behind` reads.
    plan : dict, optional
        The plans the arms were ranked by (:func:`score_arms`' ``plan``); None: TARI's
        index.

    Examples
    --------
    See :func:`rank_arms`.
    """

    calls: pd.DataFrame
    skipped: pd.DataFrame
    budget: int
    n_arms: int
    ranked: np.ndarray = field(default_factory=lambda: np.empty(0))
    last_times: np.ndarray = field(default_factory=lambda: np.empty(0))
    plan: Mapping[str, Any] | None = None

    def behind(self) -> tuple[int, Any, Any]:
        """Ranked arms whose last state is older than the latest: their number, the latest
        time and the oldest last time (``(0, None, None)`` when none is behind).

        Such an arm is scored as if its last state were now; ``max_age`` skips it.

        Examples
        --------
        >>> import numpy as np
        >>> import pandas as pd
        >>> from policy import CallList
        >>> CallList(pd.DataFrame(), pd.DataFrame(), 1, 3, np.array([1.0, 2.0, 1.0]),
        ...          np.array([24, 24, 18])).behind()
        (1, 24, 18)
        """
        if not len(self.last_times):
            return 0, None, None
        t = np.asarray(self.last_times)
        latest, oldest = t.max(), t.min()
        n = int((t < latest).sum())
        return (n, _plain(latest), _plain(oldest)) if n else (0, None, None)

    def _column(self, name: str) -> str:
        """Where ``calls`` holds the column ``name``: under ``PLAN_COLUMNS``'s name once a
        plan-ranked list is in its file's terms (:meth:`policy.Deployment.in_own_terms`)."""
        return name if name in self.calls or self.plan is None else PLAN_COLUMNS[name]

    def drawn(self) -> tuple[int, int, float | None]:
        """The calls the seed chose: those at the lowest index called, when more ranked arms
        share that index than the budget has calls left for them.

        Returns
        -------
        tuple of (int, int, float or None)
            The calls drawn, the ranked arms they were drawn among, and their index;
            ``(0, 0, None)`` when no call was left to the seed (every arm tied with the
            last call is called, or there is no call).

        Examples
        --------
        >>> import numpy as np, pandas as pd
        >>> from policy import CallList
        >>> calls = pd.DataFrame({"rank": [1, 2, 3], "tari_index": [3.0, 1.0, 1.0]})
        >>> CallList(calls, pd.DataFrame(), 3, 6, ranked=np.array([3, 1, 1, 1, 1, 0.5])).drawn()
        (2, 4, 1.0)
        """
        if not len(self.calls):
            return 0, 0, None
        idx = self.calls[self._column("tari_index")].to_numpy(float)
        last = idx[-1]
        n_calls = int((idx == last).sum())
        n_tied = int((np.asarray(self.ranked, dtype=float) == last).sum())
        return (n_calls, n_tied, float(last)) if n_tied > n_calls else (0, 0, None)

    def reasons(self, horizon: int) -> pd.Series:
        """Why each arm is called, in plain words: its two forecasts, index, rank and ties.

        Parameters
        ----------
        horizon : int
            The forecast horizon the index was computed with (``steps_if_called`` or
            ``steps_if_not`` of ``horizon + 1`` means engaged throughout).

        Returns
        -------
        pandas.Series of str
            One sentence per row of ``calls``, e.g. ``forecast engaged for 2 more
            steps if called now, 0 if not; index 3 (3/1), rank 1 of 40 ranked arms``.

        Examples
        --------
        >>> import numpy as np, pandas as pd
        >>> from policy import CallList
        >>> calls = pd.DataFrame({"rank": [1, 2], "arm": ["a", "b"], "tari_index": [3.0, 1.0],
        ...                       "steps_if_called": [3, 11], "steps_if_not": [1, 11]})
        >>> cl = CallList(calls, pd.DataFrame(columns=["arm", "reason"]), 2, 4,
        ...               ranked=np.array([3.0, 1.0, 1.0, 0.5]))
        >>> for r in cl.reasons(horizon=10):
        ...     print(r)
        forecast engaged for 2 more steps if called now, 0 if not; index 3 (3/1),
        rank 1 of 4 ranked arms
        forecast engaged for all 10 steps of the horizon if called now, all 10 if not;
        index 1 (11/11), rank 2 of 4 ranked arms, tied with 1 other (ties broken at
        random by the seed)
        """
        ranked = np.sort(np.asarray(self.ranked, dtype=float))

        def engaged(steps: int, unit: bool) -> str:
            if steps > horizon:
                return f"all {horizon} steps of the horizon" if unit else f"all {horizon}"
            return f"{steps - 1} more step{'' if steps == 2 else 's'}" if unit \
                else str(steps - 1)

        spec = None if self.plan is None else {**PLAN_DEFAULTS, **self.plan}
        ours = ["tari_index", "steps_if_called", "steps_if_not"]
        cols = self.calls[["rank", *map(self._column, ours)]].set_axis(["rank", *ours], axis=1)
        idx = cols["tari_index"].to_numpy(float)
        # every call's ties at once (two searches of the sorted indices, not two a call)
        n_ties = (np.searchsorted(ranked, idx, "right")
                  - np.searchsorted(ranked, idx, "left") - 1)
        out = []
        for (rank, index, u, v), ties in zip(cols.itertuples(index=False), n_ties.tolist(),
                                             strict=True):
            if spec is None:
                text = (f"forecast engaged for {engaged(int(u), True)} if called now, "
                        f"{engaged(int(v), False)} if not; index {index:.3g} ({u}/{v}), "
                        f"rank {rank} of {len(ranked):,} ranked arms")
            else:
                text = (f"{spec['form']} index {index:.3g} over plans of up to "
                        f"{spec['max_calls']} calls ({spec['value']} value {u} if called "
                        f"once now, {v} if never), rank {rank} of {len(ranked):,} ranked "
                        "arms")
            if ties > 0:
                text += (f", tied with {ties:,} other{'s' if ties > 1 else ''} (ties broken "
                         "at random by the seed)")
            out.append(text)
        return pd.Series(out, index=self.calls.index, dtype=object, name="reason")

    def write(self, path: str | os.PathLike[str]) -> tuple[Path, Path]:
        """Write the calls to ``path`` and the skipped arms beside it (``*_skipped.csv``).

        Both files are written to temporary names first, so a failure leaves neither.

        Returns
        -------
        tuple of pathlib.Path
            The calls file and the skipped-arms file.
        """
        out = Path(path)
        skipped = skipped_path(out)
        with atomic_write(out, skipped) as (tmp_calls, tmp_skipped):
            self.calls.to_csv(tmp_calls, index=False)
            self.skipped.to_csv(tmp_skipped, index=False)
        return out, skipped


def skipped_path(calls: Path) -> Path:
    """Where the skipped arms of a call list written to ``calls`` go."""
    stem = calls.name[:-4] if calls.name.endswith(".csv") else calls.name
    return calls.with_name(stem + "_skipped.csv")




def score_arms(model: NextStateForecaster, panel: Panel, threshold: float = 0.25,
               horizon: int = 52, cooldown: int = 0,
               max_age: int | None = None, *, latest: int | None = None,
               plan: Mapping[str, Any] | None = None) -> pd.DataFrame:
    """TARI index of every arm that can be ranked, and the reason for every one that cannot.

    This is the part of :func:`rank_arms` that runs arm by arm; it can run on any
    partition of the arms (``tari rank --engine dask``) and the tables concatenated.

    Parameters
    ----------
    model : NextStateForecaster
        A fitted forecaster.
    panel : markovtest.Panel
        States on [0, 1] and actions up to now. Each arm is forecast from its last
        observed state; the action recorded at that row, if any, is the decision being
        made and is not used.
    threshold : float, default=0.25
        Engagement threshold s* on [0, 1].
    horizon : int, default=52
        Forecast horizon H.
    cooldown : int, default=0
        Arms acted on in the ``cooldown`` steps before their last state may not be called.
    max_age : int, optional
        Arms whose last state is more than ``max_age`` steps older than the latest time
        are not ranked (default: no limit; the ``time`` column shows it).
    latest : int, optional
        Position on ``panel.times`` of the latest time with an observed state in the
        whole population. Default: the latest in ``panel``. A part of the population
        (a block of a file, a Dask partition) must be put on the population's time grid
        and given the population's ``latest``, so that its arms are judged stale, and its
        step index counted, as in one piece (:func:`policy.deploy.stream.on_grid`).
    plan : dict, optional
        Rank by :class:`policy.PlanPolicy`'s index instead (keys ``form``, ``value``,
        ``max_wait``, ``max_calls``, each defaulting to its own): ``tari_index`` then
        holds that index, ``steps_if_called`` and ``steps_if_not`` the values of calling
        once now and of never calling in the plan's ``value`` terms.

    Returns
    -------
    pandas.DataFrame
        Columns ``arm, time, state, tari_index, steps_if_called, steps_if_not, reason``;
        one row per arm in panel order; ``reason`` is empty for an arm that may be called.

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from policy import make_agents, score_arms, simulate_agents
    >>> f = ARXForecaster(history=3).fit(simulate_agents(make_agents(50, random_state=0),
    ...                                                  random_state=0))
    >>> now = simulate_agents(make_agents(4, random_state=1), n_steps=2, random_state=1)
    >>> score_arms(f, now, horizon=10)[["arm", "reason"]]
       arm                                             reason
    0    0  fewer than 3 consecutive observed states endin...
    1    1  fewer than 3 consecutive observed states endin...
    2    2  fewer than 3 consecutive observed states endin...
    3    3  fewer than 3 consecutive observed states endin...
    """
    check_is_fitted(model, "layout_")
    states, actions, last, reason, arms = window_rows(model, panel)
    reason = reason.copy()
    if max_age is not None:
        if latest is None:
            latest = int(panel.n_steps - 1
                         - np.argmax((~np.isnan(panel.states)).any(axis=0)[::-1]))
        stale = (reason == "") & (latest - last > max_age)
        for i in np.flatnonzero(stale):
            reason[i] = (f"last state more than {max_age} steps before the latest time "
                         f"{_plain(panel.times[latest])!r} (at time "
                         f"{_plain(panel.times[last[i]])!r})")
    ok = reason == ""
    times: Any = panel.times[np.clip(last, 0, None)]
    if (last < 0).any():
        times = np.where(last >= 0, times.astype(object), None)
    n = len(arms)
    index, u, v = np.full(n, np.nan), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    if ok.any():
        rows = np.flatnonzero(ok)
        feats = feature_matrix(panel.subset(rows), model.layout_) if model.layout_.features \
            else None
        hist = StartWindows(states[rows], actions[rows], feats, last[rows], arms[rows])
        if plan is None:
            res = tari_index(model, hist, threshold=threshold, horizon=horizon)
            index[rows], u[rows], v[rows] = res.index, res.u, res.v
        else:
            spec = {**PLAN_DEFAULTS, **plan}
            plans = check_plan(spec["form"], spec["value"], spec["max_wait"],
                               spec["max_calls"], cooldown, horizon)
            E = plan_values(model, hist, plans, threshold, horizon, spec["value"])
            index[rows], u[rows], v[rows] = plan_index(E, plans, spec["form"]), E[:, 1], E[:, 0]
    out = pd.DataFrame({
        "arm": arms,
        "time": times,
        "state": np.where(last >= 0, states[:, 0], np.nan),
        "tari_index": index,
        "steps_if_called": pd.arrays.IntegerArray(u, ~ok),
        "steps_if_not": pd.arrays.IntegerArray(v, ~ok),
    })
    if cooldown > 0 and panel.actions is not None:
        cooling = ok & acted_within(panel.actions, last, cooldown)
        reason[cooling] = f"called within the {cooldown} step(s) before its last state " \
                          "(cool-down)"
    out["reason"] = reason.astype(str)
    return out[SCORE_COLUMNS]


def select_calls(scores: pd.DataFrame, budget: Any,
                 random_state: RandomState = 0,
                 plan: Mapping[str, Any] | None = None) -> CallList:
    """Pick the ``budget`` arms with the largest TARI index from :func:`score_arms`' table.

    Parameters
    ----------
    scores : pandas.DataFrame
        :func:`score_arms`' table (or the concatenation of its tables over partitions
        of the arms, in any order: rows are put in arm order first, so the result does not
        depend on the partitioning).
    budget : int, float or str
        Calls, or a fraction of all arms in ``scores`` (see :func:`resolve_budget`).
    random_state : int, numpy.random.Generator or None, default=0
        Breaks ties.
    plan : dict, optional
        The plans the scores were computed with (:func:`score_arms`), for the reasons.

    Returns
    -------
    CallList

    Raises
    ------
    ValueError
        If the budget is invalid or larger than the population; a
        :class:`~policy.deploy.calls.TooFewCallable` (holding the calls that can be
        made) if it is larger than the number of arms that may be called.

    Examples
    --------
    See :func:`rank_arms`.
    """
    missing = [c for c in SCORE_COLUMNS if c not in scores.columns]
    if missing:
        raise ValueError(f"scores lack the column(s) {missing}")
    scores = scores.sort_values("arm", kind="stable").reset_index(drop=True)
    n = len(scores)
    if n == 0:
        raise ValueError("there are no arms to rank")
    top = TopCalls(n, resolve_budget(budget, n), random_state, plan)
    top.add(scores, np.arange(n))
    return top.result()


class TopCalls:
    """The running top ``budget`` of scored arms, and the skipped ones, block by block.

    The same pick as :func:`policy.select_calls` on all the scores at once (ties broken by the
    same random permutation of the arms in arm order), holding only the best ``budget``
    candidates and the skipped arms, so a population can be scored one block at a time.

    Parameters
    ----------
    n_arms : int
        Arms in the whole population.
    budget : int
        Calls.
    random_state : int or numpy.random.Generator
        Breaks ties.
    plan : dict, optional
        The plans the scores were computed with, for the reasons.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from policy.deploy.calls import TopCalls
    >>> top = TopCalls(3, 1, random_state=0)
    >>> block = pd.DataFrame({"arm": ["a", "b"], "time": [5, 5], "state": [0.5, 0.6],
    ...                       "tari_index": [2.0, 1.0], "steps_if_called": [4, 3],
    ...                       "steps_if_not": [2, 3], "reason": ["", ""]})
    >>> top.add(block, np.array([0, 1]))
    >>> top.add(block.iloc[:1].assign(arm="c", tari_index=3.0), np.array([2]))
    >>> top.result().calls.arm.tolist()
    ['c']
    """

    def __init__(self, n_arms: int, budget: int,
                 random_state: RandomState = 0,
                 plan: Mapping[str, Any] | None = None) -> None:
        self.n_arms, self.budget, self.plan = n_arms, budget, plan
        order = np.random.default_rng(random_state).permutation(n_arms)
        self._tie = np.empty(n_arms, dtype=np.int64)
        self._tie[order] = np.arange(n_arms)
        self._best: pd.DataFrame | None = None
        self._skipped: list[pd.DataFrame] = []
        self._ranked: list[np.ndarray] = []
        self._times: list[np.ndarray] = []
        self.n_ok = 0

    def add(self, scores: pd.DataFrame, codes: np.ndarray) -> None:
        """Take a block of :func:`policy.score_arms`' table (``codes``: arm-order positions)."""
        codes = np.asarray(codes)
        ok = (scores["reason"] == "").to_numpy()
        self.n_ok += int(ok.sum())
        self._skipped.append(scores.loc[~ok, ["arm", "reason"]].assign(_code=codes[~ok]))
        # only the block's own best `budget` can be among the best of all (the order is
        # total: the tie-breaking positions are distinct)
        pos = np.flatnonzero(ok)
        index, tie = scores["tari_index"].to_numpy(float)[pos], self._tie[codes[pos]]
        self._ranked.append(index)
        self._times.append(scores["time"].to_numpy()[pos])
        if len(pos) > self.budget:
            # sort only the block's best `budget` and the arms tied with the last of them
            neg = -index
            near = np.flatnonzero(~(neg > np.partition(neg, self.budget - 1)[self.budget - 1]))
            best = near[np.lexsort((tie[near], neg[near]))[:self.budget]]
            pos, tie = pos[best], tie[best]
        cand = scores.iloc[pos][SCORE_COLUMNS[:-1]].assign(_code=codes[pos], _tie=tie)
        if self._best is not None:
            cand = pd.concat([self._best, cand], ignore_index=True)
        order = np.lexsort((cand["_tie"].to_numpy(), -cand["tari_index"].to_numpy(float)))
        self._best = cand.iloc[order[:self.budget]].reset_index(drop=True)

    def result(self) -> CallList:
        """The call list of everything added.

        Raises
        ------
        TooFewCallable
            If fewer arms may be called than the budget (it holds the call list of those
            that may).
        """
        skipped = pd.concat(self._skipped, ignore_index=True).sort_values("_code",
                                                                          kind="stable")
        skipped = skipped.drop(columns="_code").reset_index(drop=True)
        k, n = min(self.budget, self.n_ok), self.n_arms
        if self._best is None:
            calls = pd.DataFrame({c: pd.Series(dtype=float if c == "tari_index" else object)
                                  for c in SCORE_COLUMNS[:-1]})
        else:
            calls = self._best.drop(columns=["_code", "_tie"])
        calls["time"] = calls["time"].infer_objects()  # one dtype, however the arms were cut
        calls.insert(0, "rank", np.arange(1, k + 1))
        ranked = np.concatenate(self._ranked) if self._ranked else np.empty(0)
        times = np.concatenate(self._times) if self._times else np.empty(0)
        out = CallList(calls, skipped, k, n, ranked, times, self.plan)
        if self.budget > self.n_ok:
            counts = reason_counts(skipped)
            why = "; ".join(f"{v:,} arm{'s' if v > 1 else ''}: {r}"
                            for r, v in counts.head(3).items())
            if len(counts) > 3:
                why += f"; {counts.iloc[3:].sum():,} for other reasons"
            some = (f"only {self.n_ok:,} of the {n:,} arms" if self.n_ok
                    else f"none of the {n:,} arms")
            raise TooFewCallable(f"budget {self.budget:,} but {some} can be called ({why})",
                                 out)
        return out


class TooFewCallable(ValueError):
    """Fewer arms may be called than the budget: the error, with the calls that can be made.

    Parameters
    ----------
    message : str
    calls : CallList
        The arms that may be called (fewer than the budget, possibly none), ranked, and
        every skipped arm with its reason.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from policy.deploy.calls import TooFewCallable, TopCalls
    >>> top = TopCalls(2, 1)
    >>> top.add(pd.DataFrame({"arm": ["a", "b"], "time": [5, None], "state": [0.5, None],
    ...                       "tari_index": [np.nan, np.nan], "steps_if_called": [0, 0],
    ...                       "steps_if_not": [0, 0],
    ...                       "reason": ["no observed state", "no observed state"]}),
    ...         np.array([0, 1]))
    >>> try:
    ...     top.result()
    ... except TooFewCallable as exc:
    ...     print(exc); print(exc.calls.skipped)
    budget 1 but none of the 2 arms can be called (2 arms: no observed state)
      arm             reason
    0   a  no observed state
    1   b  no observed state
    """

    def __init__(self, message: str, calls: CallList) -> None:
        super().__init__(message)
        self.calls = calls


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python value it holds (its repr is what a user reads)."""
    return value.item() if isinstance(value, np.generic) else value


def reason_counts(skipped: pd.DataFrame) -> pd.Series:
    """How many skipped arms share each kind of reason, commonest first.

    The kind is the reason up to its first bracket: the arm's own details (a time) are
    given in brackets, so arms skipped for the same cause count together.

    Examples
    --------
    >>> import pandas as pd
    >>> from policy.deploy.calls import reason_counts
    >>> reason_counts(pd.DataFrame({"arm": [1, 2, 3], "reason": [
    ...     "no observed state", "stale (last at 3)", "stale (last at 4)"]})).to_dict()
    {'stale': 2, 'no observed state': 1}
    """
    kinds = skipped["reason"].astype(str).str.split(" (", n=1, regex=False).str[0]
    return kinds.value_counts(sort=True).rename("arms")


def rank_arms(model: NextStateForecaster, current: Panel, budget: Any,
              threshold: float = 0.25, horizon: int = 52, cooldown: int = 0,
              max_age: int | None = None,
              random_state: RandomState = 0) -> CallList:
    """The weekly job: whom to call now, by the TARI index of each arm's forecast.

    Parameters
    ----------
    model : NextStateForecaster
        A fitted forecaster (for instance from :func:`forecast.load_model`).
    current : markovtest.Panel
        Every arm's states (on [0, 1]) and actions up to now.
    budget : int, float or str
        Calls to make, or a fraction of the arms (``0.02``).
    threshold, horizon, cooldown, max_age
        See :func:`score_arms`.
    random_state : int, numpy.random.Generator or None, default=0
        Breaks ties between equal indices.

    Returns
    -------
    CallList

    Raises
    ------
    ValueError
        If the states are outside [0, 1] or the budget is invalid; a
        :class:`~policy.deploy.calls.TooFewCallable` if it is larger than the number
        of arms that can be called.

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from policy import make_agents, rank_arms, simulate_agents
    >>> f = ARXForecaster(history=3).fit(simulate_agents(make_agents(50, random_state=0),
    ...                                                  random_state=0))
    >>> now = simulate_agents(make_agents(20, random_state=1), n_steps=6, random_state=1)
    >>> calls = rank_arms(f, now, budget=0.1, horizon=20)
    >>> calls.calls[["rank", "arm", "steps_if_called", "steps_if_not"]]
       rank  arm  steps_if_called  steps_if_not
    0     1    2               21             2
    1     2    4               21            21
    >>> len(calls.skipped)
    0
    """
    return select_calls(score_arms(model, current, threshold, horizon, cooldown, max_age),
                        budget, random_state)
