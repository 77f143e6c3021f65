"""The results of a counterfactual evaluation: the paper's metrics with bootstrap intervals,
drops prevented, critical arms reached, the report and its files."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from forecast import StateScale
from markovtest import Panel
from markovtest.files import atomic_write
from markovtest.seeds import RandomState
from policy.core.report import markdown_table
from policy.offline.explain import (
    METHOD_NAMES,
    disagreements,
    glossary,
    pct,
    replay_against_record,
    share,
)
from policy.offline.replay import ReplayTrace

__all__ = ["METRICS", "METRIC_UNITS", "OUTPUTS", "CriticalRule", "EvaluationResults"]


#: Rows of the metric table, in the paper's order (appendix, "real data" tables).
METRICS = (
    "Mean weekly engagement improvement",
    "Mean relative engagement improvement (%)",
    "Cumulative additional engagement",
    "Cumulative additional duration",
    "Relative inc. cumulative additional engagement (%)",
)


#: The unit of each metric (``{state}``: the state's own unit, the column's name).
METRIC_UNITS = (
    "engaged arms per step",
    "%",
    "engaged arm-steps",
    "{state}, summed over arms and steps",
    "%",
)


#: Files :meth:`EvaluationResults.write` writes.
OUTPUTS = ("report.md", "metrics.csv", "engagement.csv", "drops_prevented.csv",
           "critical_reached.csv", "deviated.csv", "excluded.csv", "evaluation.png")


@dataclass(frozen=True)
class CriticalRule:
    """High dropout-risk ("critical") arms, the paper's definition with its numbers exposed.

    An arm is critical if in its *recorded* trajectory it (i) was engaged at least once in
    the first ``first`` steps, (ii) was never acted on (when ``untreated``), and (iii) was
    recorded and not engaged at each of the last ``last`` steps.

    Parameters
    ----------
    first : int, default=6
    last : int, default=6
    untreated : bool, default=True

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import as_panel
    >>> from policy import CriticalRule
    >>> p = as_panel([[0.9, 0.1, 0.1], [0.9, 0.9, 0.1]], actions=[[0, 0, 0], [0, 0, 0]])
    >>> CriticalRule(first=1, last=2).mask(p, 0.25).tolist()
    [True, False]
    """

    first: int = 6
    last: int = 6
    untreated: bool = True

    def mask(self, truth: Panel, threshold: float) -> np.ndarray:
        """Which arms of ``truth`` are critical."""
        s = truth.states
        if self.first < 1 or self.last < 1 or self.first + self.last > s.shape[1]:
            raise ValueError(f"critical-arm windows (first {self.first}, last {self.last}) "
                             f"do not fit in {s.shape[1]} steps")
        early = (s[:, : self.first] >= threshold).any(axis=1)
        tail = s[:, -self.last:]
        stopped = (~np.isnan(tail) & (tail < threshold)).all(axis=1)
        crit = early & stopped
        if self.untreated and truth.actions is not None:
            crit &= ~(truth.actions == 1).any(axis=1)
        return np.asarray(crit)


@dataclass
class EvaluationResults:
    """Replayed engagement of every policy over the evaluation steps, and its metrics.

    Attributes
    ----------
    traces : dict of str to list of ReplayTrace
        Per policy, one trace per run.
    threshold : float
        Engagement threshold on [0, 1].
    scale : StateScale
        Turns states back into raw units for the duration metric.
    critical : numpy.ndarray of bool
        Critical arms (see :class:`CriticalRule`).
    arms : numpy.ndarray
        The evaluated arms.
    times : numpy.ndarray
        Time labels of the steps.
    settings : dict
        How the evaluation was run.
    excluded : pandas.DataFrame
        Arms left out of the evaluation, with the reason.
    record : markovtest.Panel, optional
        The evaluated arms' record (states on [0, 1] and actions), for the report's
        comparison of the replay with it.

    Examples
    --------
    See :func:`evaluate`.
    """

    traces: dict[str, list[ReplayTrace]]
    threshold: float
    scale: StateScale
    critical: np.ndarray
    arms: np.ndarray
    times: np.ndarray
    settings: dict[str, Any] = field(default_factory=dict)
    excluded: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=["arm",
                                                                                 "reason"]))
    record: Panel | None = None

    @property
    def start(self) -> int:
        return next(iter(self.traces.values()))[0].start

    def _steps(self) -> pd.Index:
        return pd.Index(self.times[self.start:], name="time")

    def _curves(self, per_trace: Any) -> pd.DataFrame:
        """``per_trace(trace)`` (one value per evaluation step), mean over runs, per policy."""
        return pd.DataFrame({name: np.mean([per_trace(tr) for tr in runs], axis=0)
                             for name, runs in self.traces.items()}, index=self._steps())

    def engagement(self, share: bool = False) -> pd.DataFrame:
        """Engaged arms at each evaluation step, mean over runs (one column per policy).

        With ``share=True``: the percentage of the arms still in the replay (under
        Method 2 a policy that leaves the record more often keeps fewer arms, so its
        count falls even if the share does not).
        """
        def one(tr: ReplayTrace) -> np.ndarray:
            s = tr.states[:, tr.start:]
            n = (s >= self.threshold).sum(axis=0)
            if not share:
                return n
            inside = (~np.isnan(s)).sum(axis=0)
            return np.where(inside > 0, n / np.maximum(inside, 1) * 100, np.nan)

        return self._curves(one)

    def drops(self) -> pd.DataFrame:
        """Arms in the replay below the threshold at each step, mean over runs."""
        return self._curves(lambda tr: (tr.states[:, tr.start:] < self.threshold).sum(axis=0))

    def drops_prevented(self, reference: str = "control") -> pd.DataFrame:
        """Cumulative engagement drops (``s < s*``) prevented compared with ``reference``."""
        d = self.drops()
        if reference not in d:
            raise ValueError(f"no policy {reference!r} in the results")
        return (d[reference].to_numpy()[:, None] - d).cumsum().drop(columns=reference)

    def critical_reached(self) -> pd.DataFrame:
        """Cumulative share (%) of critical arms acted on at least once by each step."""
        n = int(self.critical.sum())

        def one(tr: ReplayTrace) -> np.ndarray:
            acted = np.maximum.accumulate(tr.actions[:, tr.start - 1:-1] == 1, axis=1)
            return (acted[self.critical].sum(axis=0) / n * 100 if n
                    else np.full(acted.shape[1], np.nan))

        return self._curves(one)

    def deviated(self) -> pd.DataFrame:
        """Share (%) of arms whose replay has left the record by each step, mean over runs."""
        steps = np.arange(self.start, len(self.times))[None, :]
        return self._curves(lambda tr: ((tr.deviated_at[:, None] >= 0)
                                        & (tr.deviated_at[:, None] < steps)).mean(axis=0) * 100)

    def metrics(self, reference: str = "TARI") -> pd.DataFrame:
        """The paper's metric table: ``reference`` against every other policy.

        With ``E_p(t)`` the engaged arms of policy p at step t (mean over runs) and
        ``x_p(i, t)`` the replayed states in raw units:

        - mean weekly engagement improvement: ``mean_t (E_ref - E_p)``;
        - mean relative engagement improvement: ``mean_t (E_ref - E_p) / E_p``, in %;
        - cumulative additional engagement: ``sum_t (E_ref - E_p)``;
        - cumulative additional duration: ``sum_t sum_i (x_ref - x_p)`` (in the state's
          own units, for instance seconds listened);
        - relative increase in cumulative additional engagement:
          ``sum_t (E_ref - E_p) / sum_t E_p``, in %.

        The units are ``METRIC_UNITS``; :meth:`metric_intervals` gives intervals.

        Returns
        -------
        pandas.DataFrame
            Rows ``METRICS``, one column per other policy.
        """
        eng, raw = self._per_arm(reference)
        ones = np.ones((1, len(self.arms)))
        return self._frame(self._metric_values(ones, eng, raw, reference)[0], reference)

    def metric_intervals(self, reference: str = "TARI", level: float = 0.95,
                         n_boot: int = 1000, random_state: RandomState = 0
                         ) -> tuple[pd.DataFrame, pd.DataFrame]:
        """Percentile bootstrap intervals of :meth:`metrics` over the test arms.

        The test arms are resampled with replacement (``n_boot`` times, the same
        resample for every policy: the comparison is paired), each arm keeping its
        replayed trajectories averaged over the runs; the metrics are recomputed on each
        resample. The intervals measure how much the numbers depend on which arms were
        evaluated (arms as draws from the programme's population); they do not cover a
        different training split or counterfactual model.

        Parameters
        ----------
        reference : str, default="TARI"
        level : float, default=0.95
        n_boot : int, default=1000
        random_state : int, numpy.random.Generator or None, default=0
            Seed of the resampling.

        Returns
        -------
        tuple of pandas.DataFrame
            The lower and upper limits, laid out as :meth:`metrics`.
        """
        if not 0 < level < 1:
            raise ValueError(f"level must be in (0, 1); got {level!r}")
        eng, raw = self._per_arm(reference)
        n = len(self.arms)
        rng = np.random.default_rng(random_state)
        weights = rng.multinomial(n, np.full(n, 1 / n), size=n_boot).astype(float)
        values = self._metric_values(weights, eng, raw, reference)   # (n_boot, metric, policy)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)         # an all-NaN cell stays NaN
            lo, hi = np.nanquantile(values, [(1 - level) / 2, (1 + level) / 2], axis=0)
        return self._frame(lo, reference), self._frame(hi, reference)

    def _per_arm(self, reference: str) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Per arm, mean over runs: engaged at each step (n, T), raw states summed (n,)."""
        if reference not in self.traces:
            raise ValueError(f"no policy {reference!r} in the results")
        eng = {name: np.mean([tr.states[:, tr.start:] >= self.threshold for tr in runs], axis=0)
               for name, runs in self.traces.items()}
        raw = {name: np.mean([np.nansum(self.scale.to_raw(tr.states[:, tr.start:]), axis=1)
                              for tr in runs], axis=0) for name, runs in self.traces.items()}
        return eng, raw

    @staticmethod
    def _metric_values(weights: np.ndarray, eng: dict[str, np.ndarray],
                       raw: dict[str, np.ndarray], reference: str) -> np.ndarray:
        """The metrics for each row of arm weights (B, n): shape (B, metric, other policy)."""
        e = {name: weights @ v for name, v in eng.items()}              # (B, T)
        ref, raw_ref = e[reference], weights @ raw[reference]
        cols = []
        for name in (k for k in eng if k != reference):
            b = e[name]
            diff = ref - b
            with np.errstate(divide="ignore", invalid="ignore"):
                rel = np.where(b > 0, diff / b, np.nan)
                n_rel = np.isfinite(rel).sum(axis=1)
                mean_rel = np.where(n_rel > 0, np.nansum(rel, axis=1) / np.maximum(n_rel, 1),
                                    np.nan)
                total = b.sum(axis=1)
                cum_rel = np.where(total > 0, diff.sum(axis=1) / total * 100, np.nan)
            cols.append(np.stack([diff.mean(axis=1), mean_rel * 100, diff.sum(axis=1),
                                  raw_ref - weights @ raw[name], cum_rel], axis=1))
        return np.stack(cols, axis=2)

    def _frame(self, values: np.ndarray, reference: str) -> pd.DataFrame:
        return pd.DataFrame(values, index=pd.Index(METRICS, name="metric"),
                            columns=[k for k in self.traces if k != reference])

    def plot(self) -> Any:
        """Engagement, drops prevented vs control, and critical arms reached (3 axes).

        Returns
        -------
        numpy.ndarray of matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), constrained_layout=True)
        n = len(self.arms)
        (self.engagement() / n * 100).plot(ax=axes[0])
        axes[0].set_ylabel("engaged arms (%)")
        axes[0].set_title("engagement")
        if "control" in self.traces:
            self.drops_prevented().plot(ax=axes[1])
        axes[1].set_ylabel("cumulative drops prevented")
        axes[1].set_title("drops prevented vs control")
        crit = self.critical_reached().drop(columns=["control"], errors="ignore")
        crit.plot(ax=axes[2], legend=False)
        axes[2].set_ylabel("critical arms reached (%)")
        axes[2].set_title(f"high dropout-risk arms ({int(self.critical.sum())})")
        for a in axes:
            a.set_xlabel("time")
        return axes

    def output_files(self) -> list[str]:
        """The names of the files :meth:`write` writes (``drops_prevented.csv`` needs control)."""
        return [f for f in OUTPUTS if f != "drops_prevented.csv" or "control" in self.traces]

    def write(self, out_dir: str | Path, reference: str = "TARI", state_unit: str = "state units",
              n_boot: int = 1000) -> str:
        """Write the report, metrics, curves and plot to ``out_dir``; return the report.

        Every file is written complete or not at all (``markovtest.files.atomic_write``);
        ``out_dir`` is created if needed.

        Parameters
        ----------
        out_dir : str or path-like
        reference : str, default="TARI"
        state_unit : str, default="state units"
            The unit of the raw states (the duration metric's unit), e.g. the column name.
        n_boot : int, default=1000
            Bootstrap resamples of the test arms for the intervals (:meth:`metric_intervals`).

        Returns
        -------
        str
            The Markdown report (``report.md``).
        """
        import matplotlib.pyplot as plt

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        text, long = self._report(reference, state_unit, n_boot)
        tables = {"engagement": self.engagement(), "drops_prevented":
                  self.drops_prevented() if "control" in self.traces else None,
                  "critical_reached": self.critical_reached(), "deviated": self.deviated()}
        names = self.output_files()
        axes = self.plot()
        try:
            with atomic_write(*(out / f for f in names)) as tmps:
                tmp = dict(zip(names, tmps, strict=True))
                tmp["report.md"].write_text(text)
                long.to_csv(tmp["metrics.csv"], index=False)
                for name, table in tables.items():
                    if table is not None:
                        table.to_csv(tmp[f"{name}.csv"])
                self.excluded.to_csv(tmp["excluded.csv"], index=False)
                axes[0].figure.savefig(tmp["evaluation.png"], dpi=100, format="png")
        finally:
            plt.close(axes[0].figure)
        return text

    def to_frame(self, reference: str = "TARI") -> pd.DataFrame:
        """The paper's metric table, ``reference`` against every other policy: :meth:`metrics`.

        Parameters
        ----------
        reference : str, default="TARI"

        Returns
        -------
        pandas.DataFrame
            Rows ``METRICS``, one column per other policy.

        Examples
        --------
        >>> import numpy as np
        >>> from forecast import StateScale
        >>> from policy import EvaluationResults
        >>> from policy.offline.replay import ReplayTrace
        >>> def trace(states, acted):
        ...     s = np.asarray(states, float)
        ...     a = np.where(np.arange(s.shape[1]) < s.shape[1] - 1, acted, -1).astype(np.int8)
        ...     return ReplayTrace(s, a, np.full(len(s), -1), np.zeros(s.shape, bool), 1)
        >>> res = EvaluationResults(
        ...     {"TARI": [trace([[1, .6, .6], [1, .6, .4]], [[0, 1, 0], [0, 0, 0]])],
        ...      "control": [trace([[1, .6, .4], [1, .4, .4]], [[0, 0, 0], [0, 0, 0]])]},
        ...     0.5, StateScale(0, 120), np.array([False, True]), np.arange(2), np.arange(3))
        >>> res.to_frame().round(1)
                                                            control
        metric
        Mean weekly engagement improvement                      1.0
        Mean relative engagement improvement (%)              100.0
        Cumulative additional engagement                        2.0
        Cumulative additional duration                         48.0
        Relative inc. cumulative additional engagement (%)    200.0
        """
        return self.metrics(reference)

    def summary(self, reference: str = "TARI", state_unit: str = "state units",
                n_boot: int = 1000) -> str:
        """The Markdown report, as :meth:`write` writes it to ``report.md`` and ``tari
        evaluate`` prints it: the metric table with bootstrap intervals, then engagement,
        drops prevented, critical arms reached and arms off the record per policy; the
        share of replayed states from the model and (with ``record``) the record's own
        engagement and calls, with a warning when the replay is far less engaged; a
        sentence per policy the metrics disagree on; a glossary.

        Parameters
        ----------
        reference : str, default="TARI"
        state_unit : str, default="state units"
            The unit of the raw states (the duration metric's unit).
        n_boot : int, default=1000
            Bootstrap resamples of the test arms for the intervals (:meth:`metric_intervals`).

        Returns
        -------
        str

        Examples
        --------
        >>> import numpy as np
        >>> from forecast import StateScale
        >>> from policy import EvaluationResults
        >>> from policy.offline.replay import ReplayTrace
        >>> def trace(states, acted):
        ...     s = np.asarray(states, float)
        ...     a = np.where(np.arange(s.shape[1]) < s.shape[1] - 1, acted, -1).astype(np.int8)
        ...     return ReplayTrace(s, a, np.full(len(s), -1), np.zeros(s.shape, bool), 1)
        >>> res = EvaluationResults(
        ...     {"TARI": [trace([[1, .6, .6], [1, .6, .4]], [[0, 1, 0], [0, 0, 0]])],
        ...      "control": [trace([[1, .6, .4], [1, .4, .4]], [[0, 0, 0], [0, 0, 0]])]},
        ...     0.5, StateScale(0, 120), np.array([False, True]), np.arange(2), np.arange(3),
        ...     settings={"deviation": "fill", "budget": 1, "runs": 1, "seed": 0})
        >>> print(res.summary(n_boot=50))  # doctest: +ELLIPSIS
        # Evaluation by counterfactual fill (the paper's Method 1): 2 test arms, budget 1 ...
        <BLANKLINE>
        TARI against each policy (TARI minus the other; in brackets a 95 % bootstrap ...
        <BLANKLINE>
        | metric | unit | control |
        |---|---|---|
        | Mean weekly engagement improvement | engaged arms per step | 1.00 [...] |
        ...
        Mean engaged arms per step: TARI 1.50, control 0.50
        Mean share engaged of the arms in the replay (%): TARI 75.0, control 25.0
        Drops prevented vs control by the end (arm-steps): TARI 2.0
        Critical arms: 1; reached by the end (%): TARI 0.0, control 0.0
        Arms off the record by the end (%): TARI 0.0, control 0.0
        <BLANKLINE>
        Replayed states from the model (%): TARI 0.0, control 0.0
        <BLANKLINE>
        Glossary:
        - engaged: an arm whose state is at or above the threshold at a step
        ...
        """
        return self._report(reference, state_unit, n_boot)[0]

    def _report(self, reference: str, state_unit: str, n_boot: int
                ) -> tuple[str, pd.DataFrame]:
        """The Markdown report and the long metric table (``metrics.csv``)."""
        m = self.metrics(reference)
        lo, hi = self.metric_intervals(reference, n_boot=n_boot,
                                       random_state=self.settings.get("seed", 0))
        units = [u.format(state=state_unit) for u in METRIC_UNITS]
        long = pd.DataFrame([{"metric": metric, "unit": unit, "vs": name,
                              "estimate": m.at[metric, name], "ci_low": lo.at[metric, name],
                              "ci_high": hi.at[metric, name]}
                             for metric, unit in zip(METRICS, units, strict=True)
                             for name in m.columns])
        shown = pd.DataFrame({name: [f"{m.at[k, name]:.2f} [{lo.at[k, name]:.2f}, "
                                     f"{hi.at[k, name]:.2f}]" for k in METRICS]
                              for name in m.columns}, index=m.index)
        shown.insert(0, "unit", units)
        s = self.settings
        final = self.drops_prevented() if "control" in self.traces else None
        n = len(self.arms)
        deviation = str(s.get("deviation"))
        lines = [
            f"# Evaluation by {METHOD_NAMES.get(deviation, deviation)}: {n} test arms, budget "
            f"{s.get('budget')} a step, {len(self._steps())} steps after {self.start} of "
            f"input, {s.get('runs')} run(s), seed {s.get('seed')}",
            "",
            f"{reference} against each policy ({reference} minus the other; in brackets a "
            f"95 % bootstrap interval over the {n} test arms, {n_boot} resamples):",
            "",
            markdown_table(shown, decimals=2),
            "",
            "Mean engaged arms per step: " + ", ".join(
                f"{k} {v:.2f}" for k, v in self.engagement().mean().items()),
            "Mean share engaged of the arms in the replay (%): " + ", ".join(
                f"{k} {pct(v)}" for k, v in self.engagement(share=True).mean().items()),
        ]
        if final is not None:
            lines.append("Drops prevented vs control by the end (arm-steps): " + ", ".join(
                f"{k} {v:.1f}" for k, v in final.iloc[-1].items()))
        crit = self.critical_reached().iloc[-1]
        lines.append(f"Critical arms: {int(self.critical.sum())}; reached by the end (%): "
                     + ", ".join(f"{k} {v:.1f}" for k, v in crit.items())
                     if self.critical.any() else "Critical arms: none in the test arms"
                     + self._why_no_critical())
        lines.append("Arms off the record by the end (%): " + ", ".join(
            f"{k} {v:.1f}" for k, v in self.deviated().iloc[-1].items()))
        if len(self.excluded):
            lines.append(f"Excluded arms: {len(self.excluded)} (excluded.csv)")
        lines += self._explanations(m, reference, state_unit)
        text = "\n".join(lines) + "\n"
        return text, long

    def _why_no_critical(self) -> str:
        """Why no test arm is critical, when the record says: all were called."""
        acts = None if self.record is None else self.record.actions
        if not self.settings.get("critical_untreated", False) or acts is None \
                or not (acts == 1).any(axis=1).all():
            return ""
        return (" (every test arm was called in the record, and only arms never called "
                "count: --critical-any-action, or CriticalRule(untreated=False), counts "
                "them all)")

    def _explanations(self, m: pd.DataFrame, reference: str, state_unit: str) -> list[str]:
        """The report's words below the numbers: replay against record, where the metrics
        disagree, and the glossary."""
        thr, start = self.threshold, self.start
        modelled = {k: [tr.modelled[:, start:] & ~np.isnan(tr.states[:, start:])
                        for tr in runs] for k, runs in self.traces.items()}
        from_model = {k: float(np.mean([share(mk, ~np.isnan(tr.states[:, start:]))
                                        for mk, tr in zip(modelled[k], runs, strict=True)]))
                      for k, runs in self.traces.items()}
        forecasts = np.concatenate([tr.states[:, start:][mk] for k, runs in self.traces.items()
                                    for mk, tr in zip(modelled[k], runs, strict=True)])
        lines = ["", "Replayed states from the model (%): " + ", ".join(
            f"{k} {v:.1f}" for k, v in from_model.items())]
        if self.record is not None:
            rec = self.record.states[:, start:]
            seen = ~np.isnan(rec)
            called = self.record.actions[:, start - 1:-1] if self.record.actions is not None \
                else np.full(rec.shape, -1)
            recorded = share(rec >= thr, seen)
            budget = float(self.settings.get("budget", np.nan))
            rate, allowed = share(called == 1, called >= 0), budget / len(self.arms) * 100
            text = (f"The record over the same steps: {recorded:.1f} % of the observed "
                    f"arm-steps engaged; calls at {rate:.1f} % of the recorded decisions, "
                    f"where the budget allows {allowed:.1f} %")
            if rate > allowed and self.deviated().iloc[-1].min() >= 90:
                text += (": a policy that calls fewer arms than the record did must depart "
                         "from it, which is why almost every arm is off the record")
            lines.append(text)
            if forecasts.size:
                lines += replay_against_record(
                    self.engagement(share=True).mean().to_dict(), recorded, from_model,
                    share(forecasts >= thr, np.ones(forecasts.size, bool)),
                    float(self.scale.to_raw(forecasts.max())), float(self.scale.to_raw(thr)),
                    state_unit)
        shares = self.engagement(share=True).mean()
        lead = pd.DataFrame({"engagement": m.loc["Cumulative additional engagement"],
                             "share": shares[reference] - shares[m.columns],
                             "duration": m.loc["Cumulative additional duration"]}).T
        if "control" in self.traces:
            final = self.drops_prevented().iloc[-1]     # control's own is 0
            lead.loc["drops"] = final[reference] - final.reindex(m.columns, fill_value=0.0)
        if self.critical.any():
            crit = self.critical_reached().iloc[-1]
            lead.loc["critical"] = crit[reference] - crit[m.columns]
        differ = disagreements(lead, reference, state_unit, str(self.settings.get("deviation")))
        return [*lines, *([""] if differ else []), *differ, "", "Glossary:",
                *glossary(state_unit)]
