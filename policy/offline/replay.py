"""Counterfactual replay of a policy on recorded trajectories (the paper's Methods 1 and 2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from forecast import NextStateForecaster, StartWindows, rollout
from forecast.windows import feature_matrix
from markovtest import Panel
from policy.core._typing import Deviation, Gaps
from policy.core.base import Policy

#: The paper's number of each deviation rule (its Methods 1 and 2).
DEVIATIONS = {"fill": 1, "exit": 2}

__all__ = ["DEVIATIONS", "ReplayTrace", "check_deviation", "check_replayable", "record_end",
           "replay"]


def check_deviation(deviation: Any) -> None:
    """Refuse a ``deviation`` that is neither ``"fill"`` (Method 1) nor ``"exit"`` (Method 2).

    Examples
    --------
    >>> from policy.offline.replay import check_deviation
    >>> check_deviation("exit")
    >>> check_deviation(2)
    Traceback (most recent call last):
    ...
    ValueError: deviation must be 'fill' (Method 1) or 'exit' (Method 2); got 2
    """
    if deviation not in DEVIATIONS:
        raise ValueError(f"deviation must be 'fill' (Method 1) or 'exit' (Method 2); got "
                         f"{deviation!r}")



@dataclass(frozen=True)
class ReplayTrace:
    """One policy's replayed trajectories.

    Attributes
    ----------
    states : numpy.ndarray, shape (n_arms, n_steps)
        Replayed states on [0, 1]; NaN after an arm left (Method 2).
    actions : numpy.ndarray of int8, shape (n_arms, n_steps)
        The policy's actions (-1 before ``start - 1`` is copied from the record, after an
        arm left, and at the last step).
    deviated_at : numpy.ndarray of int, shape (n_arms,)
        The step at which the policy's action first differed from the record (-1: never).
    modelled : numpy.ndarray of bool, shape (n_arms, n_steps)
        States supplied by the counterfactual model (after a deviation, or filling a gap
        in the record when ``gaps="model"``).
    start : int
        First replayed state (the first ``start`` states are the recorded input).

    Examples
    --------
    See :func:`replay`.
    """

    states: np.ndarray
    actions: np.ndarray
    deviated_at: np.ndarray
    modelled: np.ndarray
    start: int


def check_replayable(truth: Panel, start: int, gaps: Gaps) -> np.ndarray:
    """Arms whose record allows a replay: positions of the usable ones.

    An arm's record runs from step 0 to its last recorded row (trajectories may end at
    different times). With ``gaps="exclude"`` an arm needs every state and action recorded
    over its record; with ``gaps="model"`` it needs only its first ``start`` states and
    actions (the model fills any later gap while the arm follows the record).

    Examples
    --------
    >>> from markovtest import as_panel
    >>> from policy.offline.replay import check_replayable
    >>> p = as_panel([[0.9, 0.8, 0.7], [0.9, None, 0.7]], actions=[[0, 0, 0], [0, 0, 0]])
    >>> check_replayable(p, 1, "exclude").tolist(), check_replayable(p, 1, "model").tolist()
    ([0], [0, 1])
    """
    if gaps not in ("exclude", "model"):
        raise ValueError(f"gaps must be 'exclude' or 'model'; got {gaps!r}")
    if truth.actions is None:
        raise ValueError("the data have no actions; a replay compares them with the policy's")
    end = record_end(truth)
    cols = np.arange(truth.n_steps)[None, :]
    s_ok = ~np.isnan(truth.states) | (cols > end[:, None])
    a_ok = (truth.actions >= 0) | (cols >= end[:, None])
    if gaps == "exclude":
        ok = s_ok.all(axis=1) & a_ok.all(axis=1) & (end >= start)
    else:
        ok = s_ok[:, :start].all(axis=1) & a_ok[:, : start - 1].all(axis=1) & (end >= start)
    return np.flatnonzero(ok)


def record_end(truth: Panel) -> np.ndarray:
    """Each arm's last recorded step (its last row in the input)."""
    present = truth.present
    return np.where(present.any(axis=1),
                    truth.n_steps - 1 - np.argmax(present[:, ::-1], axis=1), -1)


def _window(states: np.ndarray, actions: np.ndarray, rows: np.ndarray, t: int,
            h: int) -> tuple[np.ndarray, np.ndarray]:
    cols = t - np.arange(h)
    return states[np.ix_(rows, cols)], actions[np.ix_(rows, cols[1:])].astype(float)


def replay(policy: Policy, truth: Panel, counterfactual: NextStateForecaster, budget: int,
           start: int, deviation: Deviation = "fill", gaps: Gaps = "exclude",
           rng: np.random.Generator | None = None) -> ReplayTrace:
    """Replay a fitted policy on recorded trajectories, with counterfactual states where needed.

    From step ``start - 1`` on, the policy chooses ``budget`` arms each step from the
    replayed trajectories so far. An arm whose chosen action equals its recorded one, and
    that never deviated before, takes its recorded next state. Otherwise:

    - ``deviation="fill"`` (the paper's Method 1): the counterfactual model supplies its
      next state from the replayed window, and every later one (the arm stays deviated);
    - ``deviation="exit"`` (the paper's Method 2): the model supplies one next state, then
      the arm leaves the replay (its later states are NaN; the budget is capped at the arms
      left).

    An arm leaves the replay when its record ends (its last row in the input).

    A gap in the record of an arm that follows it (``gaps="model"``) is either a missing
    next state or a missing recorded action. A missing action is not a deviation (the
    record does not say what was done, so nothing can differ from it): the arm stays on
    the record, and its next state comes from the counterfactual model under the policy's
    action (marked in ``modelled``), as for a missing state. From the next recorded
    action on, the arm is compared with the record again.

    Parameters
    ----------
    policy : Policy
        A fitted policy.
    truth : markovtest.Panel
        Recorded states on [0, 1] and actions, all arms replayable (see
        :func:`check_replayable`).
    counterfactual : NextStateForecaster
        A fitted forecaster (the paper trains it on all the data).
    budget : int
        Actions per step.
    start : int
        Steps of recorded input before the first decision (at least the history of the
        policy's and the counterfactual model's windows).
    deviation : {"fill", "exit"}, default="fill"
        What happens to an arm once the policy deviates from its record (above).
    gaps : {"exclude", "model"}, default="exclude"
        How a gap in the record (a missing state or action) of an arm that follows it is
        treated: ``"model"`` fills it with the counterfactual model (marked in
        ``modelled``); ``"exclude"`` assumes :func:`check_replayable` removed such arms
        (and raises if one is met).
    rng : numpy.random.Generator, optional
        Breaks the policy's ties.

    Returns
    -------
    ReplayTrace

    Raises
    ------
    ValueError
        If ``deviation`` is not "fill" or "exit", ``start`` is too short for the models or
        the record,
        or an arm has a gap it may not have.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import as_panel
    >>> from forecast import ARXForecaster
    >>> from policy import ControlPolicy
    >>> from policy.offline.replay import replay
    >>> rec = as_panel([[0.9, 0.8, 0.7, 0.6], [0.9, 0.9, 0.9, 0.9]],
    ...                actions=[[0, 0, 0, 0], [0, 1, 0, 0]])
    >>> cf = ARXForecaster(history=1).fit(rec)
    >>> tr = replay(ControlPolicy(), rec, cf, budget=0, start=1)
    >>> tr.deviated_at.tolist(), tr.modelled[1].tolist()
    ([-1, 1], [False, False, True, True])
    """
    check_deviation(deviation)
    if truth.actions is None:
        raise ValueError("the data have no actions; a replay compares them with the policy's")
    rng = rng if rng is not None else np.random.default_rng(0)
    h = counterfactual.layout_.history
    n, T = truth.states.shape
    if start < h or start < 1:
        raise ValueError(f"start ({start}) must be at least the counterfactual model's "
                         f"history ({h})")
    if start >= T:
        raise ValueError(f"start ({start}) leaves no step to replay in {T} steps")
    feats = feature_matrix(truth, counterfactual.layout_)
    rec_s, rec_a = truth.states, truth.actions
    states = np.full((n, T), np.nan)
    actions = np.full((n, T), -1, dtype=np.int8)
    states[:, :start] = rec_s[:, :start]
    actions[:, : start - 1] = rec_a[:, : start - 1]
    if np.isnan(states[:, :start]).any() or (actions[:, : start - 1] < 0).any():
        raise ValueError(f"every arm needs its first {start} states and actions recorded")
    modelled = np.zeros((n, T), dtype=bool)
    deviated_at = np.full(n, -1, dtype=np.int64)
    end = record_end(truth)
    inside = end > start - 1
    for t in range(start - 1, T - 1):
        inside &= end > t        # an arm whose record has ended leaves the replay
        rows = np.flatnonzero(inside)
        if rows.size == 0:
            break
        view = Panel(states[rows, : t + 1], actions[rows, : t + 1], arms=truth.arms[rows],
                     times=truth.times[: t + 1],
                     features=None if truth.features is None else truth.features.iloc[rows])
        acts = np.zeros(n, dtype=np.int8)
        acts[rows[policy.choose(view, min(budget, rows.size), rng)]] = 1
        actions[rows, t] = acts[rows]
        on_record = inside & (deviated_at < 0)
        unknown = on_record & (rec_a[:, t] < 0)     # the record does not say what was done
        new_dev = on_record & ~unknown & (acts != rec_a[:, t])
        deviated_at[new_dev] = t
        follow = on_record & ~new_dev
        gap = follow & (unknown | np.isnan(rec_s[:, t + 1]))
        if gap.any() and gaps == "exclude":
            i = np.flatnonzero(gap)[0]
            what, when = (("action", t) if unknown[i] else ("state", t + 1))
            raise ValueError(f"arm {truth.arms[i]!r} has no recorded {what} at "
                             f"{truth.times[when]!r}; exclude it or fill gaps by the model")
        states[follow & ~gap, t + 1] = rec_s[follow & ~gap, t + 1]
        need = np.flatnonzero(inside & ((deviated_at >= 0) | gap))
        if need.size:
            S, A = _window(states, actions, need, t, h)
            hist = StartWindows(S, A, None if feats is None else feats[need],
                           np.full(need.size, t), truth.arms[need])
            res = rollout(counterfactual, hist, acts[need, None].astype(float), horizon=1)
            states[need, t + 1] = res.paths[:, 0]
            modelled[need, t + 1] = True
        if deviation == "exit":
            inside &= deviated_at < 0
    return ReplayTrace(states, actions, deviated_at, modelled, start)
