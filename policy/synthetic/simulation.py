"""Policy comparison on the paper's synthetic agents (Sections 5.2 and 6)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from forecast import NextStateForecaster, make_forecaster
from markovtest import Panel
from policy.core._typing import Warmup
from policy.core.budget import check_budget
from policy.core.policies import Policy, check_seed, make_policy
from policy.core.runs import run_jobs
from policy.synthetic.agents import SyntheticConfig, feature_columns, make_agents, simulate_agents

__all__ = ["IMPROVEMENT_METRICS", "WARMUPS", "SimulationResults", "simulate", "simulate_grid",
           "synthetic_forecaster"]

#: Readings of "relative improvement" (:meth:`SimulationResults.improvement`).
IMPROVEMENT_METRICS = ("steps", "run-steps", "runs")
#: How the history before the first decision is made (:func:`~policy.simulate`).
WARMUPS = ("passive", "pad")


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
        ax.set_xlabel("step")
        ax.set_ylabel("engaging arms, random agents excluded (%)")
        ax.set_title(f"N = {s['n_arms']}, k = {s['budget']}, {s['runs']} runs", fontsize="medium")
        ax.legend(fontsize="small")
        return ax


def synthetic_forecaster(model: str = "gbm", features: tuple[str, ...] = ()) -> Any:
    """The forecaster TARI and myopic ride on in the synthetic experiment, by name.

    ``"gbm"`` (default): gradient boosting on the change ``s[t+1] - s[t]``, h = 7, tuned on
    the paper's protocol (see the reproduction page); ``"knn"``: k nearest neighbours on
    the change; ``"arx"``: the linear model. Any other forecaster can be passed to
    :func:`~policy.simulate` directly.

    Examples
    --------
    >>> from policy.synthetic.simulation import synthetic_forecaster
    >>> synthetic_forecaster("knn").target
    'change'
    """
    return make_forecaster(model, features=tuple(features), **SYNTHETIC_SETTINGS.get(model, {}))


#: The synthetic experiment's settings of each forecaster kind (chosen on the validation arms).
SYNTHETIC_SETTINGS: dict[str, dict[str, Any]] = {
    "gbm": {"target": "change", "max_leaf_nodes": 127},
    "knn": {"target": "change"},
}


def _run_env(policy: Policy, agents: Any, warmup: str, pad: int, horizon: int, budget: int,
             threshold: float, seed: int, rng: np.random.Generator
             ) -> tuple[np.ndarray, int, int]:
    n = len(agents)
    T = pad + horizon + 1
    states = np.full((n, T), np.nan)
    actions = np.full((n, T), -1, dtype=np.int8)
    env_rng = np.random.default_rng(seed)   # the same random-agent draws for every policy
    left = np.zeros(n, dtype=np.int64)
    states[:, 0] = agents.start
    actions[:, :pad] = 0
    if warmup == "passive":
        # pad real passive steps from the start state: the first decision sees a real history
        for t in range(pad):
            states[:, t + 1], left = agents.step(states[:, t], actions[:, t], left, env_rng)
    else:
        # the window before the first decision is padded with the start state
        states[:, : pad + 1] = agents.start[:, None]
    keep = agents.types != "random"
    feats = agents.features_frame()
    out = np.empty(horizon)
    bind = getattr(policy, "uses_simulator", False)
    n_calls = n_random = 0
    for t in range(pad, T - 1):
        acts = np.zeros(n, dtype=np.int8)
        view = Panel(states[:, : t + 1], actions[:, : t + 1], features=feats)
        if bind:
            policy.bind(agents, left)  # type: ignore[attr-defined]
        acts[policy.choose(view, budget, rng)] = 1
        n_calls += int(acts.sum())
        n_random += int(acts[~keep].sum())
        actions[:, t] = acts
        states[:, t + 1], left = agents.step(states[:, t], acts, left, env_rng)
        out[t - pad] = np.mean(states[keep, t + 1] >= threshold)
    return out, n_calls, n_random


Cell = tuple[int, int, "tuple[str, ...] | None"]


def _one_run(r: int, named: dict[str, Policy], seed: int, n_train: int,
             cells: Sequence[Cell], train_config: SyntheticConfig,
             test_config: SyntheticConfig, warmup: str, pad: int, horizon: int,
             threshold: float) -> list[dict[str, tuple[np.ndarray, int, int]]]:
    """One independent run: its own training population, test agents and seeds.

    The seeds depend on (seed, r) only, so every cell (N, k) of a run sees the same
    training population and the policies are fitted once per run; policies that share
    one forecaster object fit it once. Each cell's test agents are the first draws of
    the same seed, as separate calls of :func:`~policy.simulate` would make them.
    """
    ss = np.random.SeedSequence([seed, r])
    s_train, s_hist, s_test, s_env, s_pol = (int(x) for x in ss.generate_state(5))
    history = simulate_agents(make_agents(n_train, config=train_config, random_state=s_train),
                              random_state=s_hist)
    wanted = {name for _, _, only in cells for name in (named if only is None else only)}
    fitted: set[int] = set()
    for name, pol in named.items():
        if name not in wanted:
            continue
        shared = getattr(pol, "forecaster", None)
        if shared is not None and id(shared) in fitted:
            continue
        pol.fit(history)
        if shared is not None:
            fitted.add(id(shared))
    out = []
    for n_arms, budget, only in cells:
        agents = make_agents(n_arms, config=test_config, random_state=s_test)
        out.append({name: _run_env(pol, agents, warmup, pad, horizon, budget, threshold,
                                   s_env, np.random.default_rng(s_pol))
                    for name, pol in named.items() if only is None or name in only})
    return out


def _one_run_of(job: tuple[Any, ...], r: int) -> list[dict[str, tuple[np.ndarray, int, int]]]:
    return _one_run(r, *job)


def simulate(
    policies: Sequence[str] | dict[str, Policy] = ("tari", "whittle", "round-robin", "random",
                                                    "control"),
    n_arms: int = 90,
    budget: int = 9,
    horizon: int = 52,
    runs: int = 10,
    random_state: int = 0,
    n_train: int = 1000,
    pad: int = 7,
    threshold: float = 0.25,
    test_config: SyntheticConfig | None = None,
    progress: bool = False,
    n_jobs: int = 1,
    client: Any = None,
    warmup: Warmup = "passive",
    train_config: SyntheticConfig | None = None,
    forecaster: str | NextStateForecaster = "gbm",
) -> SimulationResults:
    """Simulate policies on the paper's synthetic agents and record engagement.

    Each run draws a training population (training noise) with historical schedules, on
    which every policy is fitted, and a test population of ``n_arms`` agents (test noise).
    Every policy then schedules the same test agents (same random-agent draws) for
    ``horizon`` steps with ``budget`` actions each. Before the first decision the agents
    live ``pad`` real passive steps from their start state (``warmup="passive"``), so the
    first decision sees a real history, as Algorithm 1 takes one; ``warmup="pad"`` instead
    fills that window with copies of the start state (all arms start engaged).

    Parameters
    ----------
    policies : list of str or dict of str to Policy
        Names (``tari``, ``tari-oracle``, ``whittle``, ``myopic``, ``round-robin``,
        ``random``, ``control``; built by :func:`policy.make_policy` with the agents'
        feature columns) or ready policies (refitted every run).
    n_arms, budget, horizon, runs : int
        Population, actions per step, steps, independent runs.
    random_state : int, default=0
        Seed of every run's populations, histories and policies.
    n_train : int, default=1000
        Agents in the training population.
    pad : int, default=7
        Steps of history before the first decision (at least the policies' history).
    threshold : float, default=0.25
        Engagement threshold.
    test_config, train_config : SyntheticConfig, optional
        Test and training agents' parameters; default the paper's test and training noise.
        Both must carry the same kind of feature.
    progress : bool, default=False
        Show a progress bar (tqdm).
    n_jobs : int, default=1
        Runs in parallel processes (joblib); the results do not depend on it (each run
        has its own seeds).
    client : distributed.Client, optional
        Run the runs as tasks on this Dask cluster instead (same results).
    warmup : {"passive", "pad"}, default="passive"
        The history before the first decision (see above).
    forecaster : {"gbm", "knn", "arx"} or NextStateForecaster, default="gbm"
        TARI's and myopic's forecaster when policies are given by name
        (:func:`~policy.synthetic.simulation.synthetic_forecaster`).

    Returns
    -------
    SimulationResults

    Raises
    ------
    ValueError
        If the budget is negative or larger than the population, a policy name, warm-up
        or forecaster is unknown, a count is not positive, or the two configurations
        carry different features.

    Examples
    --------
    >>> from policy import simulate
    >>> res = simulate(["tari", "random", "control"], n_arms=30, budget=3,
    ...                horizon=8, runs=2, n_train=300)
    >>> res.curves().shape
    (8, 3)
    """
    for name, value in (("n_arms", n_arms), ("horizon", horizon), ("runs", runs),
                        ("n_train", n_train), ("pad", pad)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive integer; got {value!r}")
    check_budget(budget, n_arms)
    if warmup not in WARMUPS:
        raise ValueError(f"warmup must be 'passive' or 'pad'; got {warmup!r}")
    train_config = train_config or SyntheticConfig()
    test_config = test_config or SyntheticConfig.test()
    if feature_columns(train_config) != feature_columns(test_config):
        raise ValueError(f"the training agents carry feature {train_config.feature!r}, the "
                         f"test agents {test_config.feature!r}; they must be the same")
    feats = feature_columns(train_config)
    if isinstance(policies, dict):
        named = dict(policies)
    else:
        model = synthetic_forecaster(forecaster, feats) if isinstance(forecaster, str) \
            else forecaster
        named = {}
        for p in policies:
            pol = make_policy(p, model, features=feats, threshold=threshold)
            named[pol.name] = pol
    cell = (int(n_arms), int(budget), None)
    label = "given policies" if isinstance(policies, dict) else forecaster
    return _simulate_cells(named, [cell], runs, random_state, n_train, train_config, test_config,
                           warmup, pad, horizon, threshold, progress, n_jobs, client,
                           label)[(cell[0], cell[1])]


def _simulate_cells(named: dict[str, Policy], cells: Sequence[Cell], runs: int, seed: int,
                    n_train: int, train_config: SyntheticConfig,
                    test_config: SyntheticConfig, warmup: str, pad: int, horizon: int,
                    threshold: float, progress: bool, n_jobs: int, client: Any,
                    forecaster: Any) -> dict[tuple[int, int], SimulationResults]:
    seed = check_seed(seed)
    job = (named, seed, n_train, list(cells), train_config, test_config, warmup, pad,
           horizon, threshold)
    if client is not None:
        futures = client.map(partial(_one_run_of, job), range(runs), pure=False)
        per_run = client.gather(futures)
    else:
        per_run = run_jobs(_one_run, [(r, *job) for r in range(runs)], n_jobs=n_jobs,
                           progress=progress)
    out = {}
    for i, (n_arms, budget, _) in enumerate(cells):
        runs_i = [run[i] for run in per_run]
        names = list(runs_i[0])
        engagement = {name: np.stack([run[name][0] for run in runs_i]) for name in names}
        calls = {name: np.array([run[name][1] for run in runs_i]) for name in names}
        on_random = {name: np.array([run[name][2] for run in runs_i]) for name in names}
        settings = {"n_arms": n_arms, "budget": budget, "horizon": horizon, "runs": runs,
                    "seed": seed, "threshold": threshold, "n_train": n_train, "pad": pad,
                    "warmup": warmup, "feature": train_config.feature,
                    "feature_noise": train_config.feature_noise,
                    "forecaster": forecaster if isinstance(forecaster, str)
                    else repr(forecaster)}
        out[(n_arms, budget)] = SimulationResults(engagement, settings, calls, on_random)
    return out


def simulate_grid(policies: dict[str, Policy], cells: Sequence[Cell], runs: int = 10,
                  random_state: int = 0, n_train: int = 1000, pad: int = 7,
                  threshold: float = 0.25,
                  horizon: int = 52, train_config: SyntheticConfig | None = None,
                  test_config: SyntheticConfig | None = None, warmup: Warmup = "passive",
                  progress: bool = False, n_jobs: int = 1, client: Any = None
                  ) -> dict[tuple[int, int], SimulationResults]:
    """:func:`~policy.simulate` for several (N, k) cells at once, fitting the policies once per run.

    Each cell ``(n_arms, budget, names)`` runs the policies ``names`` (all when None);
    every cell's results equal those of a separate :func:`~policy.simulate` call with the same
    ``random_state``, which would refit the same policies on the same training population.

    Examples
    --------
    >>> from policy import make_policy
    >>> from policy.synthetic.simulation import simulate_grid
    >>> pols = {"random": make_policy("random"), "control": make_policy("control")}
    >>> out = simulate_grid(pols, [(12, 2, None), (24, 3, ("control",))], runs=2,
    ...                     horizon=4, n_train=30)
    >>> sorted(out), list(out[(24, 3)].engagement)
    ([(12, 2), (24, 3)], ['control'])
    """
    for n_arms, budget, _ in cells:
        check_budget(budget, n_arms)
    train_config = train_config or SyntheticConfig()
    test_config = test_config or SyntheticConfig.test()
    return _simulate_cells(dict(policies), cells, runs, random_state, n_train, train_config,
                           test_config, warmup, pad, horizon, threshold, progress, n_jobs,
                           client, "given policies")
