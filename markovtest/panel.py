"""Trajectories of many arms: the :class:`Panel` and the conversion of user input to one."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from ._typing import StateType
from .parse import (
    ADVICE,
    MAX_INTEGER_SYMBOLS,
    arm_time,
    check_frame,
    is_missing,
    nested_rows,
    odd_ones_out,
    parse_actions,
    parse_states,
    show,
    static_features,
    time_grid,
    where_first,
)
from .tables import read_table

__all__ = ["Panel", "as_panel"]

# A dense panel above this many cells is refused rather than allocated (integer time gaps).
_MAX_CELLS = 500_000_000


class Panel:
    """Trajectories of many arms on a common time grid.

    A panel holds the state and action of every arm at every step as dense arrays padded
    with missing values: ragged trajectories and gaps stay missing, they are never
    truncated, concatenated or filled.

    Parameters
    ----------
    states : array-like of shape (n_arms, n_steps)
        States as floats, ``NaN`` for missing. For categorical states these are the
        integer codes ``0 .. len(categories) - 1``.
    actions : array-like of shape (n_arms, n_steps), optional
        Actions in {0, 1}, ``-1`` (or ``NaN``) for missing.
    arms : array-like of shape (n_arms,), optional
        Arm identifiers; default ``0 .. n_arms - 1``.
    times : array-like of shape (n_steps,), optional
        Time labels of the columns; default ``0 .. n_steps - 1``.
    features : pandas.DataFrame, optional
        Static features, one row per arm, in the order of ``arms``.
    categories : sequence, optional
        Labels of the states when they are categorical (codes index into it); this also
        fixes the alphabet of the chain, including labels that never occur.
    present : array-like of bool of shape (n_arms, n_steps), optional
        Which (arm, time) rows existed in the input (used by :meth:`to_frame`); default:
        where the state or the action is observed.
    names : dict, optional
        Column names for :meth:`to_frame`, keys ``"arm"``, ``"time"``, ``"state"``,
        ``"action"``.

    Attributes
    ----------
    n_arms, n_steps : int
        Shape of the panel.

    See Also
    --------
    as_panel : Build a panel from a sequence, a list of sequences or a 2-D array.

    Examples
    --------
    >>> import pandas as pd
    >>> from markovtest import Panel
    >>> df = pd.DataFrame({"id": [1, 1, 1, 2, 2], "week": [0, 1, 3, 0, 1],
    ...                    "secs": [0.9, 0.2, 0.4, 0.1, 0.0], "called": [0, 1, 0, 0, 0]})
    >>> panel = Panel.from_frame(df, arm="id", time="week", state="secs", action="called")
    >>> panel
    Panel(n_arms=2, n_steps=4, observed states=5, actions=yes, features=none)
    >>> panel.states
    array([[0.9, 0.2, nan, 0.4],
           [0.1, 0. , nan, nan]])
    >>> panel.to_frame().shape
    (5, 4)
    """

    def __init__(
        self,
        states: Any,
        actions: Any = None,
        arms: Any = None,
        times: Any = None,
        features: pd.DataFrame | None = None,
        categories: Sequence[Any] | None = None,
        present: Any = None,
        names: dict[str, str] | None = None,
    ) -> None:
        states = np.atleast_2d(np.asarray(states, dtype=float))
        if states.ndim != 2:
            raise ValueError(f"states must be 2-D (n_arms, n_steps); got shape {states.shape}")
        if states.size == 0:
            raise ValueError("the panel is empty: no arms or no steps")
        if np.isinf(states).any():
            raise ValueError("states contain infinite values")
        n_arms, n_steps = states.shape
        if actions is not None:
            actions = np.asarray(actions)
            if actions.shape != states.shape:
                raise ValueError(
                    f"actions have shape {actions.shape} but states have shape {states.shape}"
                )
            if actions.dtype.kind in "iuf":  # -1 is the panel's code for missing
                actions = np.where(actions == -1, np.nan, actions)
            actions = parse_actions(actions, "actions")
        self.states: np.ndarray = states
        self.actions: np.ndarray | None = actions
        self.arms: np.ndarray = np.arange(n_arms) if arms is None else np.asarray(arms)
        self.times: np.ndarray = np.arange(n_steps) if times is None else np.asarray(times)
        if self.arms.shape != (n_arms,):
            raise ValueError(f"arms must have length {n_arms}; got shape {self.arms.shape}")
        if len(pd.unique(self.arms)) != n_arms:
            raise ValueError("arms must be unique")
        if self.times.shape != (n_steps,):
            raise ValueError(f"times must have length {n_steps}; got shape {self.times.shape}")
        if features is not None:
            features = pd.DataFrame(features)
            if len(features) != n_arms:
                raise ValueError(f"features must have {n_arms} rows; got {len(features)}")
            features.index = pd.Index(self.arms, name=(names or {}).get("arm", "arm"))
        self.features: pd.DataFrame | None = features
        self.categories: tuple[Any, ...] | None = None
        if categories is not None:
            self.categories = tuple(categories)
            obs = states[~np.isnan(states)]
            k = len(self.categories)
            if obs.size and (np.any(obs != np.round(obs)) or obs.min() < 0 or obs.max() >= k):
                raise ValueError(f"categorical states must be integer codes in 0..{k - 1}")
        if present is None:
            present = ~np.isnan(states)
            if actions is not None:
                present |= actions >= 0
        self.present: np.ndarray = np.asarray(present, dtype=bool)
        self.names: dict[str, str] = {
            "arm": "arm", "time": "time", "state": "state", "action": "action", **(names or {})
        }

    @property
    def n_arms(self) -> int:
        """Number of arms (rows)."""
        return int(self.states.shape[0])

    @property
    def n_steps(self) -> int:
        """Number of steps on the time grid (columns)."""
        return int(self.states.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        """``(n_arms, n_steps)``: the arms are the panel's samples.

        With ``len(panel)`` and ``panel[rows]`` this lets scikit-learn's model
        selection (``GridSearchCV``, ``cross_validate``, ``train_test_split``) index a
        panel by arm, so that a split never cuts an arm's trajectory.

        Examples
        --------
        >>> from markovtest import as_panel
        >>> as_panel([[0, 1, 1], [1, 0]]).shape
        (2, 3)
        """
        return self.n_arms, self.n_steps

    def __len__(self) -> int:
        """Number of arms (the samples scikit-learn counts)."""
        return self.n_arms

    def __getitem__(self, key: Any) -> Panel:
        """The arms at positions ``key`` (integers, a boolean mask or a slice): :meth:`subset`.

        ``panel[rows, ...]``, the form scikit-learn uses, is the same. A single integer is
        refused (a panel of one arm is ``panel[[i]]``), so that a panel never passes for a
        sequence of arms.

        Raises
        ------
        TypeError
            If ``key`` is an integer or indexes the time axis.

        Examples
        --------
        >>> from markovtest import as_panel
        >>> as_panel([[0, 1], [1, 1], [0, 0]])[[0, 2]].arms
        array([0, 2])
        >>> as_panel([[0, 1], [1, 1], [0, 0]])[1:].arms
        array([1, 2])
        """
        if isinstance(key, tuple):
            if len(key) != 2 or key[1] is not Ellipsis:
                raise TypeError("a panel is indexed by its arms only: panel[rows] or "
                                f"panel[rows, ...]; got {key!r}")
            key = key[0]
        if isinstance(key, slice):
            key = np.arange(self.n_arms)[key]
        if isinstance(key, (int, np.integer)):
            raise TypeError(f"a panel is indexed by a sequence of arm positions; got the "
                            f"integer {key!r} (one arm is panel[[{key}]])")
        return self.subset(key)

    def __repr__(self) -> str:
        feats = "none" if self.features is None else ", ".join(map(str, self.features.columns))
        return (
            f"Panel(n_arms={self.n_arms}, n_steps={self.n_steps}, "
            f"observed states={int(np.sum(~np.isnan(self.states)))}, "
            f"actions={'no' if self.actions is None else 'yes'}, features={feats})"
        )

    @classmethod
    def from_frame(
        cls,
        df: pd.DataFrame,
        arm: str,
        time: str,
        state: str,
        action: str | None = None,
        features: Sequence[str] | None = None,
        state_type: StateType = "auto",
        time_step: Any = None,
    ) -> Panel:
        """Build a panel from a long-format frame, one row per (arm, time).

        Parameters
        ----------
        df : pandas.DataFrame
            Long-format data.
        arm, time, state : str
            Column names of the arm identifier, the time step and the state.
        action : str, optional
            Column name of the action (0/1, True/False; missing allowed).
        features : sequence of str, optional
            Columns of static per-arm features; each must be constant within an arm.
        state_type : {"auto", "numeric", "categorical"}, default="auto"
            ``"auto"`` reads numbers (also numbers written as text) as numeric states,
            a column of text as labels, and refuses a column that mixes the two.
        time_step : str or pandas.DateOffset, optional
            The step between consecutive times when the time column holds dates (a
            pandas frequency: ``"1D"``, ``"7D"``, ``"W-MON"``, ``"MS"``, ...); required for
            dates, refused for integer times.

        Returns
        -------
        Panel

        Raises
        ------
        ValueError
            If a column is missing, (arm, time) rows are duplicated, time or actions are
            invalid, a feature varies within an arm, or the frame is empty.

        Notes
        -----
        The time column holds integers (numbers or numbers written as text) or dates
        (datetimes, or ISO text such as ``2024-01-31``) with a stated ``time_step``.
        For integers the grid is every integer from the smallest to the largest time, for
        dates every ``time_step`` from the earliest: a skipped week is a missing step.
        Anything else -- a text value among integers, a fractional time, a date off the
        grid -- is an error naming the first bad row (data rows counted from 0, the header
        not counted) and its arm; times are never sorted as text.

        Examples
        --------
        >>> import pandas as pd
        >>> from markovtest import Panel
        >>> df = pd.DataFrame({"arm": ["a", "a", "b"], "t": [0, 1, 0],
        ...                    "s": ["low", "high", "low"]})
        >>> p = Panel.from_frame(df, arm="arm", time="t", state="s")
        >>> p.categories, p.states.tolist()
        (('high', 'low'), [[1.0, 0.0], [1.0, nan]])
        >>> days = pd.DataFrame({"arm": [1, 1, 1], "day": ["2024-01-01", "2024-01-02",
        ...                      "2024-01-04"], "s": [0, 1, 1]})
        >>> Panel.from_frame(days, arm="arm", time="day", state="s", time_step="1D").states
        array([[ 0.,  1., nan,  1.]])
        """
        check_frame(df, arm, time, state, action, features)
        arm_codes, arm_ids = pd.factorize(df[arm], sort=True)
        step_codes, times = time_grid(df[time], time, time_step, df[arm])
        n_arms, n_steps = len(arm_ids), len(times)
        if n_arms * n_steps > _MAX_CELLS:
            raise ValueError(
                f"the time grid of {time!r} spans {n_steps} steps for {n_arms} arms; "
                "re-index time to consecutive steps"
            )
        where = np.asarray(arm_ids), np.asarray(times)

        def locate(mask: np.ndarray) -> str:
            i = int(np.flatnonzero(mask)[0])
            return arm_time(where[0][arm_codes[i]], time, df[time].iloc[i])

        s_values, categories = parse_states(df[state].to_numpy(), f"state column {state!r}",
                                             state_type, locate)
        states = np.full((n_arms, n_steps), np.nan)
        states[arm_codes, step_codes] = s_values
        acts = None
        if action:
            a_values = parse_actions(df[action].to_numpy(), f"action column {action!r}", locate)
            acts = np.full((n_arms, n_steps), -1, dtype=np.int8)
            acts[arm_codes, step_codes] = a_values
        present = np.zeros((n_arms, n_steps), dtype=bool)
        present[arm_codes, step_codes] = True
        feats = static_features(df, features, arm_codes, arm_ids, arm) if features else None
        return cls(
            states, acts, arms=np.asarray(arm_ids), times=times, features=feats,
            categories=categories, present=present,
            names={"arm": arm, "time": time, "state": state, "action": action or "action"},
        )

    @classmethod
    def read(cls, path: str | os.PathLike[str], **kwargs: Any) -> Panel:
        """Read a long-format CSV or Parquet file into a panel.

        Parameters
        ----------
        path : str or path-like
            A ``.csv`` (or ``.csv.gz``/``.txt``) or ``.parquet`` file.
        **kwargs
            Passed to :meth:`from_frame` (``arm``, ``time``, ``state``, ...).

        Returns
        -------
        Panel

        Raises
        ------
        ValueError
            If the file cannot be read as a table or the columns are wrong.

        Examples
        --------
        >>> from markovtest import Panel
        >>> from markovtest.datasets import heartsteps_path
        >>> Panel.read(heartsteps_path(), arm="user.index", time="decision.index",
        ...            state="jbsteps30", action="send")
        Panel(n_arms=37, n_steps=309, observed states=7233, actions=yes, features=none)
        """
        df = read_table(path)
        return cls.from_frame(df, **kwargs)

    def to_frame(self) -> pd.DataFrame:
        """Return the panel in long format, one row per (arm, time) present in the input.

        Returns
        -------
        pandas.DataFrame
            Columns arm, time, state (labels for categorical panels), action (if any,
            nullable integer) and the features.

        Examples
        --------
        >>> from markovtest import as_panel
        >>> as_panel([[0, 1, 1], [1, 0]]).to_frame()
           arm  time  state
        0    0     0    0.0
        1    0     1    1.0
        2    0     2    1.0
        3    1     0    1.0
        4    1     1    0.0
        """
        ii, jj = np.nonzero(self.present)
        n = self.names
        out = pd.DataFrame({n["arm"]: self.arms[ii], n["time"]: self.times[jj]})
        svals = self.states[ii, jj]
        if self.categories is not None:
            labels = np.asarray(self.categories, dtype=object)
            col = np.full(len(svals), None, dtype=object)
            ok = ~np.isnan(svals)
            col[ok] = labels[svals[ok].astype(int)]
            out[n["state"]] = col
        else:
            out[n["state"]] = svals
        if self.actions is not None:
            a = self.actions[ii, jj]
            out[n["action"]] = pd.array(np.where(a >= 0, a, 0), dtype="Int8")
            out.loc[a < 0, n["action"]] = pd.NA
        if self.features is not None:
            f = self.features.iloc[ii].reset_index(drop=True)
            out = pd.concat([out, f], axis=1)
        return out

    def where(self, row: int, col: int) -> str:
        """Describe a cell for messages: ``"arm <id>, <time column>=<time>"``.

        Examples
        --------
        >>> from markovtest import as_panel
        >>> as_panel([[0, 1], [1, 1]]).where(1, 0)
        'arm 1, time=0'
        """
        return f"arm {show(self.arms[row])!r}, {self.names['time']}={show(self.times[col])!r}"

    def subset(self, rows: Any) -> Panel:
        """Return the panel restricted to the arms at positions ``rows``.

        Parameters
        ----------
        rows : array-like of int or bool
            Positions (or a mask) of the arms to keep.

        Returns
        -------
        Panel

        Examples
        --------
        >>> from markovtest import as_panel
        >>> as_panel([[0, 1], [1, 1], [0, 0]]).subset([0, 2]).arms
        array([0, 2])
        """
        rows = np.asarray(rows)
        if rows.dtype == bool:
            rows = np.flatnonzero(rows)
        return Panel(
            self.states[rows], None if self.actions is None else self.actions[rows],
            arms=self.arms[rows], times=self.times,
            features=None if self.features is None else self.features.iloc[rows],
            categories=self.categories, present=self.present[rows], names=self.names,
        )

    def symbols(self) -> tuple[np.ndarray, tuple[Any, ...]]:
        """Integer codes of discrete states and their labels.

        Returns
        -------
        codes : numpy.ndarray of int64, shape (n_arms, n_steps)
            ``0 .. k - 1``, ``-1`` for missing.
        labels : tuple
            The k symbols: the panel's categories, or the sorted distinct observed values.

        Raises
        ------
        ValueError
            If the states are continuous (not all integer-valued), or whole numbers with
            more than ``MAX_INTEGER_SYMBOLS`` (20) distinct values (counts such as steps or
            seconds): discretise them first.

        Examples
        --------
        >>> from markovtest import as_panel
        >>> codes, labels = as_panel([3, 5, 5, 3]).symbols()
        >>> codes.tolist(), labels
        ([[0, 1, 1, 0]], (3, 5))
        """
        from ._count_kernels import integer_range, lookup_codes, mark_seen

        states = np.ascontiguousarray(self.states)
        if self.categories is not None:
            codes = np.where(np.isnan(states), -1, states).astype(np.int64)
            return codes, self.categories
        integer, lo, hi, n_obs = integer_range(states)
        if n_obs == 0:
            raise ValueError("the panel has no observed states")
        if not integer:
            frac = ~np.isnan(states) & (states != np.round(states))
            raise ValueError(
                f"states are continuous (e.g. {show(states[frac][0])!r} at "
                f"{where_first(self.arms, self.times, frac)}); {ADVICE['discretize']}"
            )
        if hi - lo <= 1_000_000:  # small integer range: a lookup table instead of a sort
            seen = np.zeros(int(hi - lo) + 1, dtype=bool)
            mark_seen(states, lo, seen)
            codes = lookup_codes(states, lo, np.cumsum(seen) - 1)
            values = np.flatnonzero(seen) + lo
        else:
            miss = np.isnan(states)
            values = np.unique(states[~miss])
            codes = np.full(states.shape, -1, dtype=np.int64)
            codes[~miss] = np.searchsorted(values, states[~miss])
        if len(values) > MAX_INTEGER_SYMBOLS:
            raise ValueError(
                f"states take {len(values)} distinct whole-number values (from "
                f"{int(values[0])} to {int(values[-1])}), more than the "
                f"{MAX_INTEGER_SYMBOLS} symbols a chain is read with: counts or measurements "
                f"to discretise, not symbols; {ADVICE['discretize']}, or "
                f"{ADVICE['categorical']} if they really are {len(values)} symbols"
            )
        labels = tuple(int(v) for v in values)
        return codes, labels


#: The symbols :func:`as_panel` reads as numbers.
_NUMBERS = (int, float, np.integer, np.floating, bool, np.bool_)


def as_panel(data: Any, actions: Any = None) -> Panel:
    """Turn any accepted input into a :class:`Panel`.

    Parameters
    ----------
    data : Panel, 1-D sequence, list of sequences, or 2-D array
        A 1-D sequence is one arm; a list of sequences (ragged allowed) or a 2-D array has
        one arm per row. Missing values (``None``/``NaN``) stay missing. Symbols may be
        numbers or labels (strings).
    actions : same layout as ``data``, optional
        Actions in {0, 1}; only allowed when ``data`` is not already a panel.

    Returns
    -------
    Panel

    Raises
    ------
    ValueError
        If the input is empty, the actions do not match the states, or an action is not
        0/1.

    Examples
    --------
    >>> from markovtest import as_panel
    >>> as_panel(["a", "b", "b"])
    Panel(n_arms=1, n_steps=3, observed states=3, actions=no, features=none)
    >>> as_panel([[0, 1, 1], [1]], actions=[[1, 0, 0], [0]]).actions
    array([[ 1,  0,  0],
           [ 0, -1, -1]], dtype=int8)
    """
    if isinstance(data, Panel):
        if actions is not None:
            raise ValueError("actions must not be given separately when data is a Panel")
        return data
    if isinstance(data, pd.DataFrame):
        raise TypeError(
            "a DataFrame must be converted with Panel.from_frame(df, arm=..., time=..., "
            "state=...)"
        )
    if isinstance(data, pd.Series):
        data = data.to_numpy()
    if isinstance(data, np.ndarray) and data.dtype.kind in "biuf" and data.ndim in (1, 2):
        if data.size == 0:
            raise ValueError("data are empty: no observations")
        states2d = np.atleast_2d(data).astype(float)
        acts2d = None
        if actions is not None:
            acts2d = np.atleast_2d(np.asarray(actions, dtype=float))
            if acts2d.shape != states2d.shape:
                raise ValueError(
                    "actions must have the same layout (arms and lengths) as data; got shape "
                    f"{acts2d.shape} for states of shape {states2d.shape}"
                )
        return Panel(states2d, acts2d, present=np.ones(states2d.shape, dtype=bool))
    rows = nested_rows(data, "data")
    width = max(len(r) for r in rows)
    if width == 0:
        raise ValueError("data are empty: no observations")
    padded = np.full((len(rows), width), np.nan, dtype=object)
    for i, r in enumerate(rows):
        padded[i, : len(r)] = r
    missing = is_missing(padded)
    padded[missing] = np.nan
    flat = padded[~missing]
    if flat.size and all(isinstance(v, _NUMBERS) for v in flat.tolist()):
        states, categories = padded.astype(float), None
    elif all(isinstance(v, str) for v in flat.tolist()):
        states, categories = parse_states(padded, "states", "categorical")
    else:
        numbers = np.array([isinstance(v, _NUMBERS) for v in flat.tolist()], dtype=bool)

        def locate(mask: np.ndarray) -> str:
            arm, step = np.argwhere(mask)[0]
            return f"arm {arm}, position {step}"

        raise ValueError("states mix numbers and text: " + odd_ones_out(
            flat, numbers, np.flatnonzero(~missing.ravel()), padded.shape, locate,
            labels="give every symbol as a label (a string)"))
    acts = None
    if actions is not None:
        arows = nested_rows(actions, "actions")
        same = len(arows) == len(rows) and all(
            len(a) == len(r) for a, r in zip(arows, rows, strict=True)
        )
        if not same:
            raise ValueError("actions must have the same layout (arms and lengths) as data")
        acts_obj = np.full((len(rows), width), np.nan, dtype=object)
        for i, r in enumerate(arows):
            acts_obj[i, : len(r)] = r
        acts = parse_actions(acts_obj, "actions")
    present = np.zeros(states.shape, dtype=bool)
    for i, r in enumerate(rows):
        present[i, : len(r)] = True
    return Panel(states, acts, categories=categories, present=present)

