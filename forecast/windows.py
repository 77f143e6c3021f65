"""Sliding-window training data (paper Section 5.1.2) and the split of arms."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from markovtest import Panel
from markovtest.seeds import RandomState

__all__ = ["WindowLayout", "Windows", "sliding_windows", "split_arms"]


@dataclass(frozen=True)
class WindowLayout:
    """The input columns of a next-state forecaster, most recent first.

    For a forecast of ``s[t+1]`` made at step ``t`` the columns are
    ``s[t], s[t-1], ..., s[t-h+1]``; then ``a[t-1], ..., a[t-h+1]`` (with
    ``action_history``); then the candidate action ``a[t]``; then the static features; then
    the step index ``t`` (with ``step_index``).

    Parameters
    ----------
    history : int
        Number of past states h (at least 1).
    action_history : bool, default=True
        Include the h-1 past actions.
    features : tuple of str, default=()
        Names of static per-arm features (columns of ``Panel.features``).
    step_index : bool, default=False
        Include the step index t.

    Examples
    --------
    >>> from forecast import WindowLayout
    >>> WindowLayout(3, features=("age",)).names
    ['s[t]', 's[t-1]', 's[t-2]', 'a[t-1]', 'a[t-2]', 'a[t]', 'age']
    """

    history: int
    action_history: bool = True
    features: tuple[str, ...] = ()
    step_index: bool = False

    def __post_init__(self) -> None:
        h = self.history
        if isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1:
            raise ValueError(f"history must be an integer >= 1; got {h!r}")

    @property
    def names(self) -> list[str]:
        """Column names of the design matrix."""
        lag = ["t" if j == 0 else f"t-{j}" for j in range(self.history)]
        cols = [f"s[{x}]" for x in lag]
        if self.action_history:
            cols += [f"a[{x}]" for x in lag[1:]]
        cols.append("a[t]")
        cols += list(self.features)
        if self.step_index:
            cols.append("t")
        return cols

    @property
    def action_column(self) -> int:
        """Position of the candidate action ``a[t]``."""
        return self.history + (self.history - 1 if self.action_history else 0)

    def assemble(self, state_lags: np.ndarray, action_lags: np.ndarray | None,
                 action: np.ndarray, features: np.ndarray | None,
                 step: np.ndarray | None) -> np.ndarray:
        """Stack the blocks into a design matrix (all blocks most recent first).

        Parameters
        ----------
        state_lags : numpy.ndarray, shape (n, history)
        action_lags : numpy.ndarray, shape (n, history - 1), optional
        action : numpy.ndarray, shape (n,)
        features : numpy.ndarray, shape (n, n_features), optional
        step : numpy.ndarray, shape (n,), optional

        Returns
        -------
        numpy.ndarray, shape (n, len(names))
        """
        blocks = [state_lags]
        if self.action_history:
            blocks.append(action_lags if action_lags is not None
                          else np.empty((len(action), 0)))
        blocks.append(np.asarray(action, dtype=float)[:, None])
        if self.features:
            blocks.append(features)  # type: ignore[arg-type]
        if self.step_index:
            blocks.append(np.asarray(step, dtype=float)[:, None])
        return np.hstack(blocks).astype(float, copy=False)


def feature_matrix(panel: Panel, layout: WindowLayout) -> np.ndarray | None:
    """The panel's static features named by the layout, as floats; clear errors otherwise."""
    if not layout.features:
        return None
    if panel.features is None:
        raise ValueError(
            f"feature column(s) {', '.join(map(repr, layout.features))} requested but the "
            "panel has no features"
        )
    unknown = [f for f in layout.features if f not in panel.features.columns]
    if unknown:
        raise ValueError(
            f"unknown feature column(s) {', '.join(map(repr, unknown))}; the panel has "
            f"{', '.join(map(repr, map(str, panel.features.columns)))}"
        )
    out = np.empty((panel.n_arms, len(layout.features)))
    for j, name in enumerate(layout.features):
        col = panel.features[name]
        try:
            out[:, j] = col.to_numpy(dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"feature column {name!r} is not numeric") from None
        if np.isnan(out[:, j]).any():
            row = int(np.flatnonzero(np.isnan(out[:, j]))[0])
            raise ValueError(f"feature column {name!r} is missing for "
                             f"{panel.where(row, 0).split(',')[0]}")
    return out


def require_actions(panel: Panel) -> np.ndarray:
    """The panel's actions; forecasters of engagement under calls need them."""
    if panel.actions is None:
        raise ValueError("the panel has no actions; next-state forecasters need them")
    return panel.actions


@dataclass(frozen=True)
class Windows:
    """Training windows of a panel.

    Attributes
    ----------
    X : numpy.ndarray, shape (n_windows, n_columns)
        Design matrix (see :class:`WindowLayout`).
    y : numpy.ndarray, shape (n_windows,)
        Target ``s[t+1]``.
    arm : numpy.ndarray of int, shape (n_windows,)
        Row of the arm in the panel.
    t : numpy.ndarray of int, shape (n_windows,)
        Step t at which the forecast is made.
    layout : WindowLayout

    Examples
    --------
    See :func:`sliding_windows`.
    """

    X: np.ndarray
    y: np.ndarray
    arm: np.ndarray
    t: np.ndarray
    layout: WindowLayout


def sliding_windows(panel: Panel, layout: WindowLayout) -> Windows:
    """Every (history, next state) window of every arm; windows never cross arms or gaps.

    A window at step t needs ``s[t-h+1] .. s[t+1]`` and ``a[t-h+1] .. a[t]`` observed (only
    ``a[t]`` without ``action_history``).

    Parameters
    ----------
    panel : markovtest.Panel
        Continuous states in [0, 1] with actions.
    layout : WindowLayout
        The input columns.

    Returns
    -------
    Windows

    Raises
    ------
    ValueError
        If the panel has no actions, a feature is unknown, non-numeric or missing, states
        lie outside [0, 1], or no window fits (trajectories shorter than history + 1).

    Examples
    --------
    >>> from markovtest import as_panel
    >>> from forecast import WindowLayout, sliding_windows
    >>> p = as_panel([[0.9, 0.8, 0.7, 0.6], [None, 0.5, 0.4, 0.3]],
    ...              actions=[[0, 1, 0, 0], [0, 1, 0, 0]])
    >>> w = sliding_windows(p, WindowLayout(2))   # columns s[t], s[t-1], a[t-1], a[t]
    >>> w.X.tolist(), w.y.tolist(), w.arm.tolist()
    ([[0.8, 0.9, 0.0, 1.0], [0.7, 0.8, 1.0, 0.0], [0.4, 0.5, 1.0, 0.0]], [0.7, 0.6, 0.3], [0, 0, 1])
    """
    check_unit_states(panel)
    acts = require_actions(panel)
    feats = feature_matrix(panel, layout)
    h = layout.history
    s, a = panel.states, acts
    xs, ys, arms, ts = [], [], [], []
    for t in range(h - 1, panel.n_steps - 1):
        lags = s[:, t - h + 1: t + 1][:, ::-1]
        ok = ~np.isnan(lags).any(axis=1) & ~np.isnan(s[:, t + 1]) & (a[:, t] >= 0)
        alags = None
        if layout.action_history:
            alags = a[:, t - h + 1: t][:, ::-1].astype(float)
            ok &= (alags >= 0).all(axis=1)
        rows = np.flatnonzero(ok)
        if rows.size == 0:
            continue
        xs.append(layout.assemble(lags[rows], None if alags is None else alags[rows],
                                  a[rows, t], None if feats is None else feats[rows],
                                  np.full(rows.size, t)))
        ys.append(s[rows, t + 1])
        arms.append(rows)
        ts.append(np.full(rows.size, t))
    if not xs:
        raise ValueError(
            f"no training window: no arm has {h + 1} consecutive observed states with their "
            "actions; lower history or check the data"
        )
    order = np.lexsort((np.concatenate(ts), np.concatenate(arms)))
    return Windows(np.vstack(xs)[order], np.concatenate(ys)[order],
                   np.concatenate(arms)[order], np.concatenate(ts)[order], layout)


def check_unit_states(panel: Panel) -> None:
    """States must be numeric and in [0, 1] (the toolkit's engagement scale)."""
    if panel.categories is not None:
        raise ValueError("forecasters need numeric states in [0, 1]; got categorical labels")
    s = panel.states
    bad = ~np.isnan(s) & ((s < 0) | (s > 1))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ValueError(
            f"states must lie in [0, 1]; found {float(s[i, j])!r} ({panel.where(i, j)}); "
            "rescale them first"
        )


def split_arms(panel: Panel, fractions: tuple[float, ...] = (0.64, 0.16, 0.20),
               random_state: RandomState = 0) -> tuple[Panel, ...]:
    """Split the arms at random into parts, by default train, validation and test (64/16/20).

    Parameters
    ----------
    panel : markovtest.Panel
    fractions : tuple of float, default=(0.64, 0.16, 0.20)
        Positive shares of the arms, two or more, summing to 1; the first part takes the
        arms left over by rounding down.
    random_state : int, numpy.random.Generator or None, default=0
        Seed.

    Returns
    -------
    tuple of markovtest.Panel
        One panel per share (train, validation, test with the default).

    Raises
    ------
    ValueError
        If the fractions are not two or more positive numbers summing to 1, or a part
        would be empty.

    Examples
    --------
    >>> from markovtest import as_panel
    >>> from forecast import split_arms
    >>> parts = split_arms(as_panel([[0.5, 0.4]] * 25), random_state=0)
    >>> [p.n_arms for p in parts]
    [16, 4, 5]
    """
    f = np.asarray(fractions, dtype=float)
    if f.ndim != 1 or len(f) < 2 or (f <= 0).any() or not np.isclose(f.sum(), 1.0):
        raise ValueError(
            f"fractions must be two or more positive shares summing to 1; got {fractions!r}"
        )
    n = panel.n_arms
    sizes = np.floor(f * n).astype(int)
    sizes[0] += n - sizes.sum()
    if (sizes == 0).any():
        raise ValueError(f"{n} arms are too few to split {fractions!r}: a part would be empty")
    perm = np.random.default_rng(random_state).permutation(n)
    cuts = np.cumsum(sizes)[:-1]
    parts = np.split(perm, cuts)
    return tuple(panel.subset(np.sort(p)) for p in parts)
