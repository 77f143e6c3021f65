"""The synthetic experiment's results: engagement curves, improvements with confidence
intervals, reports and plots."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["IMPROVEMENT_METRICS", "SimulationResults"]


#: Readings of "relative improvement" (:meth:`SimulationResults.improvement`).
IMPROVEMENT_METRICS = ("steps", "run-steps", "runs")


def _t_interval(mean: float, se: float, n: int, level: float) -> tuple[float, float]:
    """``mean ± t_{n-1} se`` (NaN with fewer than two runs)."""
    if n < 2 or not np.isfinite(se):
        return np.nan, np.nan
    half = stats.t.ppf(0.5 + level / 2, n - 1) * se
    return mean - half, mean + half


def _mean(x: np.ndarray) -> float:
    """Mean, NaN for an empty array (no step where the other policy engages anyone)."""
    return float(np.mean(x)) if np.size(x) else np.nan


def _rel_curve(ref: np.ndarray, other: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Relative difference of the run-averaged curves at ``steps`` (inf/NaN where other is 0)."""
    c_ref, c = ref.mean(axis=0)[steps], other.mean(axis=0)[steps]
    with np.errstate(divide="ignore", invalid="ignore"):
        return (c_ref - c) / c


def _runs_interval(per_run: np.ndarray, level: float) -> tuple[float, float, float]:
    """Mean of per-run values and its t interval over runs (NaN if a run's value is undefined)."""
    n = len(per_run)
    if n == 0 or not np.isfinite(per_run).all():
        return (float(np.mean(per_run)) if n else np.nan), np.nan, np.nan
    est = float(np.mean(per_run))
    se = float(np.std(per_run, ddof=1) / np.sqrt(n)) if n > 1 else np.nan
    return (est, *_t_interval(est, se, n, level))


@dataclass
class SimulationResults:
    """Engagement under each policy, per run and step.

    Attributes
    ----------
    engagement : dict of str to numpy.ndarray, shape (runs, horizon)
        Share of the non-random arms at or above the threshold after each step's actions.
    settings : dict
        Arms, budget, horizon, runs, seed, threshold, and the readings used.
    calls, random_calls : dict of str to numpy.ndarray, shape (runs,)
        Actions taken per run, in all and on random agents.

    Examples
    --------
    >>> import numpy as np
    >>> from policy import SimulationResults
    >>> res = SimulationResults({"TARI": np.array([[0.5, 0.4]]),
    ...                          "control": np.array([[0.25, 0.2]])}, {"horizon": 2})
    >>> res.improvement().round(1)
             mean  ci_low  ci_high    max  steps
    vs
    control 100.0     NaN      NaN  100.0      2
    """

    engagement: dict[str, np.ndarray]
    settings: dict[str, Any]
    calls: dict[str, np.ndarray] = field(default_factory=dict)
    random_calls: dict[str, np.ndarray] = field(default_factory=dict)

    def curves(self) -> pd.DataFrame:
        """Mean engagement per step and policy (across runs), in percent."""
        return pd.DataFrame({k: 100 * v.mean(axis=0) for k, v in self.engagement.items()},
                            index=pd.RangeIndex(1, self.settings["horizon"] + 1, name="step"))

    def to_frame(self) -> pd.DataFrame:
        """Mean engagement per step (rows) and policy (columns), in percent: :meth:`curves`.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> import numpy as np
        >>> from policy import SimulationResults
        >>> res = SimulationResults({"TARI": np.array([[0.5, 0.4]]),
        ...                          "control": np.array([[0.25, 0.2]])}, {"horizon": 2})
        >>> res.to_frame()
              TARI  control
        step
        1     50.0     25.0
        2     40.0     20.0
        """
        return self.curves()

    def summary(self, metric: str = "steps") -> str:
        """A printable report, as ``tari simulate`` prints it: mean engagement, actions on
        random agents and, with TARI and another policy, TARI's lead relative and absolute.

        Parameters
        ----------
        metric : {"steps", "run-steps", "runs"}, default="steps"
            The reading of the relative improvement (:meth:`improvement`).

        Returns
        -------
        str

        Examples
        --------
        >>> import numpy as np
        >>> from policy import SimulationResults
        >>> res = SimulationResults(
        ...     {"TARI": np.array([[0.5, 0.4], [0.3, 0.5]]),
        ...      "control": np.array([[0.2, 0.2], [0.2, 0.1]])},
        ...     {"n_arms": 10, "budget": 1, "horizon": 2, "runs": 2, "seed": 0,
        ...      "warmup": "passive", "feature": "type", "forecaster": "gbm"},
        ...     calls={"TARI": np.array([2, 2]), "control": np.array([0, 0])},
        ...     random_calls={"TARI": np.array([1, 0]), "control": np.array([0, 0])})
        >>> print(res.summary())
        mean engagement (% of non-random arms), N=10, k=1, 2 runs, seed 0, warm-up passive, ...
        TARI       42.5
        control    17.5
        <BLANKLINE>
        actions per run, and on random agents:
                 calls  on random  share (%)
        policy
        TARI       2.0        0.5       25.0
        control    0.0        0.0        0.0
        <BLANKLINE>
        relative improvement of TARI (%, metric 'steps', 95 % t interval over runs; ...):
                  mean  ci_low  ci_high    max  steps
        vs
        control  150.0  -485.3    785.3  200.0      2
        <BLANKLINE>
        absolute difference of TARI (percentage points of engaged arms, mean over steps, ...):
                 mean  ci_low  ci_high   max  steps
        vs
        control  25.0    25.0     25.0  30.0      2
        """
        s = self.settings
        lines = [
            f"mean engagement (% of non-random arms), N={s.get('n_arms')}, k={s.get('budget')}, "
            f"{s.get('runs')} runs, seed {s.get('seed')}, warm-up {s.get('warmup')}, feature "
            f"{s.get('feature')}, forecaster {s.get('forecaster')}:",
            self.curves().mean().round(1).to_string(),
            "\nactions per run, and on random agents:",
            self.calls_on_random().round(1).to_string(),
        ]
        if "TARI" in self.engagement and len(self.engagement) > 1:
            lines += [
                f"\nrelative improvement of TARI (%, metric {metric!r}, 95 % t interval "
                "over runs; 'steps' used, NaN interval where undefined):",
                self.improvement(how=metric).round(1).to_string(),
                "\nabsolute difference of TARI (percentage points of engaged arms, mean over "
                "steps, paired 95 % t interval over runs):",
                self.difference().round(1).to_string(),
            ]
        return "\n".join(lines)

    def improvement(self, reference: str = "TARI", how: str = "steps",
                    level: float = 0.95) -> pd.DataFrame:
        """Relative improvement of ``reference`` over every other policy, in percent.

        Parameters
        ----------
        reference : str, default="TARI"
        how : {"steps", "run-steps", "runs"}, default="steps"
            ``"steps"`` (the paper's "on average (across timesteps and independent runs)"):
            the relative difference of the run-averaged engagement curves at every step
            where the other policy's run-averaged engagement is positive (``steps``
            counts them: fewer than the horizon means the mean covers those steps only);
            ``mean`` is its mean over those steps, ``max`` its largest value ("up to"),
            and the interval a jackknife over runs with the steps held fixed (leave one
            run out, standard error ``sqrt((n-1)/n Σ (θ_(i) - θ_(.))²)``, Student t with
            n - 1 df). When leaving some run out leaves the other policy engaging nobody
            at one of those steps, the statistic is undefined for that sample and no
            interval is given (NaN): the relative difference is then driven by a handful
            of engaged arms (control, once every arm has dropped), and
            :meth:`difference` is the comparison with an interval.
            ``"run-steps"``: the relative difference per (run, step) where the other is
            positive, averaged over all such cells; ``max`` the largest cell; interval a
            t interval over the runs' own means. ``"runs"``: per run, the relative
            difference of the time-averaged engagement, its mean over runs with a t
            interval (NaN when the other policy engages nobody in some run); ``max`` as
            for ``"steps"``.
        level : float, default=0.95
            Coverage of the interval (``scipy.stats.t`` quantiles).

        Returns
        -------
        pandas.DataFrame
            One row per other policy: ``mean``, ``ci_low``, ``ci_high``, ``max`` (%) and
            ``steps`` (steps, or cells, averaged).

        Raises
        ------
        ValueError
            If ``how`` or ``reference`` is unknown, or ``level`` is not in (0, 1).

        Examples
        --------
        >>> import numpy as np
        >>> from policy import SimulationResults
        >>> res = SimulationResults({"TARI": np.array([[0.5, 0.4], [0.3, 0.4]]),
        ...                          "control": np.array([[0.2, 0.2], [0.2, 0.0]])},
        ...                         {"horizon": 2})
        >>> res.improvement().round(1)[["mean", "max", "steps"]]
                  mean    max  steps
        vs
        control  200.0  300.0      2
        >>> float(res.improvement(how="runs")["mean"].iloc[0].round(1))
        187.5
        """
        if how not in IMPROVEMENT_METRICS:
            raise ValueError(f"how must be one of {', '.join(IMPROVEMENT_METRICS)}; got {how!r}")
        self._check(reference, level)
        ref = self.engagement[reference]
        n = len(ref)
        rows = []
        for name, eng in self.engagement.items():
            if name == reference:
                continue
            used = eng.mean(axis=0) > 0
            rel = _rel_curve(ref, eng, used)
            top = rel.max() if rel.size else np.nan
            if how == "steps":
                est = _mean(rel)
                # jackknife with the steps held fixed: undefined (no interval) when leaving
                # a run out leaves the other policy engaging nobody at one of those steps
                loo = np.array([_mean(_rel_curve(np.delete(ref, i, 0), np.delete(eng, i, 0),
                                                 used)) for i in range(n)]) if n > 1 \
                    else np.array([np.nan])
                se = np.sqrt((n - 1) / n * np.sum((loo - loo.mean()) ** 2)) \
                    if n > 1 and np.isfinite(loo).all() else np.nan
                lo, hi = _t_interval(est, se, n, level)
                steps = int(rel.size)
            elif how == "run-steps":
                pos = eng > 0
                cells = np.where(pos, (ref - eng) / np.where(pos, eng, 1.0), np.nan)
                est = float(np.nanmean(cells)) if pos.any() else np.nan
                top = float(np.nanmax(cells)) if pos.any() else np.nan
                per_run = np.array([np.mean(c[~np.isnan(c)]) for c in cells
                                    if (~np.isnan(c)).any()])
                k = len(per_run)
                se = per_run.std(ddof=1) / np.sqrt(k) if k > 1 else np.nan
                lo, hi = _t_interval(est, se, k, level)
                steps = int(pos.sum())
            else:
                base = eng.mean(axis=1)
                per_run = (ref.mean(axis=1) - base) / np.where(base > 0, base, np.nan)
                est, lo, hi = _runs_interval(per_run, level)
                steps = int(ref.shape[1])
            rows.append({"vs": name, "mean": 100 * est, "ci_low": 100 * lo,
                         "ci_high": 100 * hi, "max": 100 * top, "steps": steps})
        return pd.DataFrame(rows).set_index("vs")

    def difference(self, reference: str = "TARI", level: float = 0.95) -> pd.DataFrame:
        """Absolute difference in engaged share of ``reference`` over every other policy (points).

        The difference of the run-averaged engagement curves, in percentage points of the
        non-random arms, averaged over every step (``mean``; it equals the mean over runs
        of each run's time-averaged difference) and its largest value over the steps
        (``max``). The interval is a Student t interval over runs of the per-run
        time-averaged differences (n - 1 df): runs are independent, and within a run
        every policy schedules the same agents with the same random draws, so this is a
        paired comparison. Unlike the relative difference it is defined for every
        baseline, control included.

        Parameters
        ----------
        reference : str, default="TARI"
        level : float, default=0.95
            Coverage of the interval.

        Returns
        -------
        pandas.DataFrame
            One row per other policy: ``mean``, ``ci_low``, ``ci_high``, ``max``
            (percentage points) and ``steps`` (all of them).

        Raises
        ------
        ValueError
            If ``reference`` is unknown, or ``level`` is not in (0, 1).

        Examples
        --------
        >>> import numpy as np
        >>> from policy import SimulationResults
        >>> res = SimulationResults({"TARI": np.array([[0.5, 0.4], [0.3, 0.5]]),
        ...                          "control": np.array([[0.2, 0.2], [0.2, 0.0]])},
        ...                         {"horizon": 2})
        >>> res.difference().round(1)
                 mean  ci_low  ci_high   max  steps
        vs
        control  27.5    -4.3     59.3  35.0      2

        The relative difference has no interval here: leaving the first run out leaves
        control engaging nobody at step 2.

        >>> res.improvement().round(1)
                  mean  ci_low  ci_high    max  steps
        vs
        control  225.0     NaN      NaN  350.0      2
        """
        self._check(reference, level)
        ref = self.engagement[reference]
        rows = []
        for name, eng in self.engagement.items():
            if name == reference:
                continue
            est, lo, hi = _runs_interval((ref - eng).mean(axis=1), level)
            top = float(np.max(ref.mean(axis=0) - eng.mean(axis=0)))
            rows.append({"vs": name, "mean": 100 * est, "ci_low": 100 * lo,
                         "ci_high": 100 * hi, "max": 100 * top, "steps": int(ref.shape[1])})
        return pd.DataFrame(rows).set_index("vs")

    def _check(self, reference: str, level: float) -> None:
        if reference not in self.engagement:
            raise ValueError(f"unknown reference policy {reference!r}; the results hold "
                             f"{', '.join(self.engagement)}")
        if not 0 < level < 1:
            raise ValueError(f"level must be in (0, 1); got {level!r}")

    def calls_on_random(self) -> pd.DataFrame:
        """Actions per run spent on random agents, per policy (mean over runs).

        Returns
        -------
        pandas.DataFrame
            ``calls`` (all actions per run), ``on random`` (per run) and ``share (%)``.

        Examples
        --------
        >>> import numpy as np
        >>> from policy import SimulationResults
        >>> res = SimulationResults({"TARI": np.zeros((1, 2))}, {"horizon": 2},
        ...                         calls={"TARI": np.array([4])},
        ...                         random_calls={"TARI": np.array([1])})
        >>> res.calls_on_random()["share (%)"].tolist()
        [25.0]
        """
        rows = {name: {"calls": float(np.mean(self.calls[name])),
                       "on random": float(np.mean(self.random_calls[name]))}
                for name in self.engagement if name in self.calls}
        out = pd.DataFrame.from_dict(rows, orient="index")
        if out.empty:
            return pd.DataFrame(columns=["calls", "on random", "share (%)"])
        out["share (%)"] = np.where(out["calls"] > 0, 100 * out["on random"]
                                    / out["calls"].where(out["calls"] > 0, 1.0), 0.0)
        out.index.name = "policy"
        return out

    def plot(self, ax: Any = None) -> Any:
        """Engagement curves (percent of non-random arms engaging) per policy.

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6.5, 3.8), layout="constrained")
        for name, col in self.curves().items():
            ax.plot(col.index, col.to_numpy(), label=name, lw=2 if name == "TARI" else 1.2)
        s = self.settings
        from matplotlib.ticker import MaxNLocator

        ax.set_xlabel("step")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("engaging arms, random agents excluded (%)")
        ax.set_title(f"N = {s['n_arms']}, k = {s['budget']}, {s['runs']} runs", fontsize="medium")
        # beside the axes, so that no curve (control's falls to 0) is hidden under it
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  borderaxespad=0.0)
        return ax
