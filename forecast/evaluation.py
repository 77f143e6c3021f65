"""Walk-forward evaluation: re-create held-out trajectories from their first observations."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from sklearn.utils.validation import check_is_fitted

from markovtest import Panel

from .forecasters import NextStateForecaster
from .rollout import StartWindows, rollout
from .windows import (
    Windows,
    check_unit_states,
    feature_matrix,
    require_actions,
    sliding_windows,
)

__all__ = ["WalkForwardResults", "walk_forward"]


class WalkForwardResults:
    """One-step and whole-trajectory errors of a forecaster on a panel.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per arm: ``n_1``, ``mae_1`` (one step ahead from the true history),
        ``start`` (step the recursion starts from), ``n_end``, ``mae_end`` (mean absolute
        error over the recursive trajectory).
    mae_1, mae_end : float
        Pooled over all arms and steps (the paper's MAE@1step and MAE@end).
    paths : numpy.ndarray, shape (n_arms, n_steps)
        The recursive forecasts (NaN where none was made).
    panel : markovtest.Panel
        The evaluated panel.

    Examples
    --------
    See :func:`walk_forward` and :meth:`plot`.
    """

    def __init__(self, table: pd.DataFrame, mae_1: float, mae_end: float, paths: np.ndarray,
                 panel: Panel) -> None:
        self.table = table
        self.mae_1 = mae_1
        self.mae_end = mae_end
        self.paths = paths
        self.panel = panel

    def __repr__(self) -> str:
        return (f"WalkForwardResults(n_arms={len(self.table)}, mae_1={self.mae_1:.4f}, "
                f"mae_end={self.mae_end:.4f})")

    def headline(self) -> str:
        """The two pooled errors in one phrase, as :meth:`summary` and ``tari demo`` print them.

        Returns
        -------
        str

        Examples
        --------
        >>> import numpy as np
        >>> import pandas as pd
        >>> from forecast import WalkForwardResults
        >>> res = WalkForwardResults(pd.DataFrame(), 0.12345, 0.25, np.empty((0, 0)), None)
        >>> res.headline()
        'MAE@1 0.1235, MAE@end 0.2500'
        """
        return f"MAE@1 {self.mae_1:.4f}, MAE@end {self.mae_end:.4f}"

    def summary(self) -> str:
        """A printable report: the pooled errors, how many forecasts they pool, the arms.

        Returns
        -------
        str

        Examples
        --------
        >>> import numpy as np
        >>> import pandas as pd
        >>> from forecast import WalkForwardResults
        >>> table = pd.DataFrame({"n_1": [5, 4], "mae_1": [0.1, 0.2], "start": [2, 3],
        ...                       "n_end": [5, 4], "mae_end": [0.2, 0.3]},
        ...                      index=pd.Index(["a", "b"], name="arm"))
        >>> res = WalkForwardResults(table, 0.1444, 0.2444, np.empty((2, 8)), None)
        >>> print(res.summary())
        Walk-forward errors on 2 arms: MAE@1 0.1444, MAE@end 0.2444
        one step ahead from the true history: 9 forecasts
        recursive from each arm's first window under its real actions: 9 steps scored
        MAE@end per arm: median 0.2500, largest 0.3000 (arm b)
        """
        t = self.table
        worst = t["mae_end"].idxmax() if t["mae_end"].notna().any() else None
        per_arm = ("" if worst is None else
                   f"MAE@end per arm: median {t['mae_end'].median():.4f}, largest "
                   f"{t['mae_end'].max():.4f} ({t.index.name or 'arm'} {worst})")
        return "\n".join(line for line in [
            f"Walk-forward errors on {len(t)} arms: {self.headline()}",
            f"one step ahead from the true history: {int(t['n_1'].sum())} forecasts",
            "recursive from each arm's first window under its real actions: "
            f"{int(t['n_end'].sum())} steps scored",
            per_arm,
        ] if line)

    def to_frame(self) -> pd.DataFrame:
        """The errors of each arm, one row per arm: ``table`` itself.

        Returns
        -------
        pandas.DataFrame
            ``n_1``, ``mae_1``, ``start``, ``n_end``, ``mae_end``.

        Examples
        --------
        >>> import numpy as np
        >>> import pandas as pd
        >>> from forecast import WalkForwardResults
        >>> table = pd.DataFrame({"n_1": [5], "mae_1": [0.1], "start": [2], "n_end": [5],
        ...                       "mae_end": [0.2]}, index=pd.Index(["a"], name="arm"))
        >>> WalkForwardResults(table, 0.1, 0.2, np.empty((1, 8)), None).to_frame()
             n_1  mae_1  start  n_end  mae_end
        arm
        a      5    0.1      2      5      0.2
        """
        return self.table

    def plot(self, arms: Any = None, n_arms: int = 6, threshold: float | None = None,
             axes: Any = None) -> Any:
        """True against forecast trajectories, one panel per arm.

        Parameters
        ----------
        arms : sequence of int, optional
            Rows of the arms to show; default the first ``n_arms``.
        n_arms : int, default=6
        threshold : float, optional
            Draw the engagement threshold.
        axes : array of matplotlib.axes.Axes, optional

        Returns
        -------
        numpy.ndarray of matplotlib.axes.Axes

        Examples
        --------
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> from forecast import ARXForecaster, walk_forward
        >>> from policy.synthetic.agents import make_agents, simulate_agents
        >>> panel = simulate_agents(make_agents(30, random_state=0), random_state=0)
        >>> res = walk_forward(ARXForecaster(history=3).fit(panel), panel)
        >>> res.plot(n_arms=2).shape
        (2,)
        """
        import matplotlib.pyplot as plt
        from matplotlib.ticker import MaxNLocator

        rows = list(range(min(n_arms, self.panel.n_arms))) if arms is None else list(arms)
        own = axes is None
        if own:
            ncol = min(3, len(rows))
            nrow = int(np.ceil(len(rows) / ncol))
            fig, ax = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.6 * nrow + 0.4),
                                   squeeze=False, sharey=True, layout="constrained")
            axes = ax.ravel()[: len(rows)]
            for extra in ax.ravel()[len(rows):]:
                extra.remove()
        t = np.arange(self.panel.n_steps)
        for a, i in zip(axes, rows, strict=True):
            a.plot(t, self.panel.states[i], "-", color="0.2", lw=1.2, label="observed state")
            a.plot(t, self.paths[i], "--", color="C1", lw=1.2,
                   label="forecast (fed back, under the recorded actions)")
            acts = np.flatnonzero(require_actions(self.panel)[i] == 1)
            a.plot(acts, np.full(acts.size, 1.02), "v", color="C2", ms=4, label="action (a call)")
            if threshold is not None:
                a.axhline(threshold, color="C3", lw=0.8, ls=":",
                          label=f"engagement threshold {threshold:g}")
            a.set_title(f"arm {self.panel.arms[i]}: MAE@end "
                        f"{self.table['mae_end'].iloc[i]:.3f}", fontsize="small")
            a.set_ylim(-0.05, 1.08)
            a.xaxis.set_major_locator(MaxNLocator(integer=True))
            a.set_xlabel("step", fontsize="small")
            a.set_ylabel("state (0 to 1)", fontsize="small")
        if own:   # below the panels: no trajectory under the legend
            axes[0].figure.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center",
                                  ncol=4, fontsize="x-small", frameon=False)
        else:
            axes[0].legend(fontsize="x-small", loc="best")
        return np.asarray(axes)


def _one_step(forecaster: NextStateForecaster, w: Windows, arms: np.ndarray) -> np.ndarray:
    """``forecaster._predict(w.X)``: the forecast from each window, one step of :func:`rollout`.

    The same forecasts to the last bit, through the compiled rollout where the forecaster
    has one, so that a walk forward compiles no batched ``predict`` kernel beside it (for
    kNN a second copy of the search: seconds on the first run). ``arms``: the panel's arm
    identifiers (for the error of a forecast that is not a number).
    """
    layout, X = w.layout, w.X
    if len(X) == 0:
        return np.empty(0)
    h, a = layout.history, layout.action_column
    past = X[:, h:a] if layout.action_history else np.zeros((len(X), h - 1))
    feats = X[:, a + 1:a + 1 + len(layout.features)] if layout.features else None
    hist = StartWindows(X[:, :h], past, feats, w.t, arms[w.arm])
    return rollout(forecaster, hist, X[:, [a]], horizon=1).paths[:, 0]


def walk_forward(forecaster: NextStateForecaster, panel: Panel) -> WalkForwardResults:
    """Re-create each trajectory from its first ``history`` observations under its real actions.

    * **MAE@1**: every window of the panel (true history), one step ahead.
    * **MAE@end**: from the first window of ``history`` observed states (and actions) of
      each arm, the forecasts are fed back recursively with the arm's real actions to the
      end of its trajectory; the error is the mean over that whole path, at the steps
      whose true state is observed.

    Parameters
    ----------
    forecaster : NextStateForecaster
        A fitted forecaster.
    panel : markovtest.Panel
        Held-out trajectories (states in [0, 1], with actions).

    Returns
    -------
    WalkForwardResults

    Raises
    ------
    ValueError
        If an action is missing after the start of an arm's recursion (the recursion
        cannot go on; say what the missing action means and fill it first), or no arm has
        a full first window.

    Examples
    --------
    >>> from forecast import ARXForecaster, walk_forward
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> train = simulate_agents(make_agents(90, random_state=0), random_state=0)
    >>> test = simulate_agents(make_agents(30, random_state=1), random_state=1)
    >>> walk_forward(ARXForecaster(history=3).fit(train), test)
    WalkForwardResults(n_arms=30, mae_1=0.1252, mae_end=0.2361)
    """
    check_is_fitted(forecaster, "layout_")
    layout = forecaster.layout_
    check_unit_states(panel)
    acts = require_actions(panel)
    feats = feature_matrix(panel, layout)
    s = panel.states
    n, T = s.shape
    h = layout.history

    w = sliding_windows(panel, layout)
    err1 = np.abs(_one_step(forecaster, w, panel.arms) - w.y)
    n1 = np.bincount(w.arm, minlength=n)
    mae1_arm = np.bincount(w.arm, weights=err1, minlength=n) / np.maximum(n1, 1)

    # start of each recursion: the first step t with a full window ending at t
    ok = ~np.isnan(s)
    valid = np.zeros((n, T), dtype=bool)
    for t in range(h - 1, T - 1):
        valid[:, t] = ok[:, t - h + 1: t + 1].all(axis=1)
        if layout.action_history:
            valid[:, t] &= (acts[:, t - h + 1: t] >= 0).all(axis=1)
    start = np.where(valid.any(axis=1), np.argmax(valid, axis=1), -1)
    present_end = np.where(panel.present.any(axis=1),
                           T - 1 - np.argmax(panel.present[:, ::-1], axis=1), -1)
    if (start < 0).all():
        raise ValueError(f"no arm has {h} consecutive observed states to start from")
    paths = np.full((n, T), np.nan)
    # each arm's recursion is one rollout from its first window under its real actions,
    # to its last recorded step: all arms in one batch (shorter ones padded, then dropped)
    length = np.where(start >= 0, present_end - start, 0)
    rows = np.flatnonzero(length > 0)
    if rows.size:
        t0 = start[rows]
        lags = t0[:, None] - np.arange(h)[None, :]                 # t, t-1, ..., t-h+1
        cols = t0[:, None] + np.arange(length.max())[None, :]     # the steps acted at
        inside = cols < present_end[rows][:, None]
        plan = np.where(inside, acts[rows[:, None], np.minimum(cols, T - 1)], 0)
        missing = np.argwhere(inside & (plan < 0))
        if missing.size:
            r, j = missing[np.lexsort((missing[:, 0], cols[missing[:, 0], missing[:, 1]]))[0]]
            raise ValueError(
                f"{panel.where(rows[r], cols[r, j])}: no action after the start of the "
                "recursion; fill the missing actions (say what they mean) first"
            )
        hist = StartWindows(s[rows[:, None], lags], acts[rows[:, None], lags[:, 1:]].astype(float),
                       None if feats is None else feats[rows], t0, panel.arms[rows])
        res = rollout(forecaster, hist, plan.astype(float), horizon=int(length.max()))
        r, j = np.nonzero(inside)
        paths[rows[r], cols[r, j] + 1] = res.paths[r, j]
    err_end = np.abs(paths - s)
    scored = ~np.isnan(err_end)
    n_end = scored.sum(axis=1)
    mae_end_arm = np.where(n_end > 0, np.nansum(err_end, axis=1) / np.maximum(n_end, 1), np.nan)
    table = pd.DataFrame({
        "n_1": n1, "mae_1": np.where(n1 > 0, mae1_arm, np.nan),
        "start": start, "n_end": n_end, "mae_end": mae_end_arm,
    }, index=pd.Index(panel.arms, name=panel.names["arm"]))
    return WalkForwardResults(table, float(err1.mean()), float(err_end[scored].mean()), paths,
                              panel)
