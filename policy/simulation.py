"""Policy comparison on the paper's synthetic agents (Sections 5.2 and 6)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import pandas as pd

from markovtest import Panel

from .policies import Policy, make_policy
from .synthetic import SyntheticConfig, make_agents, simulate_agents
from .tari import check_budget

__all__ = ["SimulationResults", "simulate"]


@dataclass
class SimulationResults:
    """Engagement under each policy, per run and step.

    Attributes
    ----------
    engagement : dict of str to numpy.ndarray, shape (runs, horizon)
        Share of the non-random arms at or above the threshold after each step's actions.
    settings : dict
        Arms, budget, horizon, runs, seed, threshold.

    Examples
    --------
    >>> import numpy as np
    >>> from policy import SimulationResults
    >>> res = SimulationResults({"TARI": np.array([[0.5, 0.4]]),
    ...                          "control": np.array([[0.25, 0.2]])}, {"horizon": 2})
    >>> res.improvement().round(1)
             mean  ci_low  ci_high    max
    vs
    control 100.0     NaN      NaN  100.0
    """

    engagement: dict[str, np.ndarray]
    settings: dict[str, Any]

    def curves(self) -> pd.DataFrame:
        """Mean engagement per step and policy (across runs), in percent."""
        return pd.DataFrame({k: 100 * v.mean(axis=0) for k, v in self.engagement.items()},
                            index=pd.RangeIndex(1, self.settings["horizon"] + 1, name="step"))

    def improvement(self, reference: str = "TARI") -> pd.DataFrame:
        """Relative improvement of ``reference`` over every other policy, in percent.

        ``mean``: per run, the relative difference of the time-averaged engagement, then the
        mean over runs with a normal 95 % interval (``ci_low``, ``ci_high``); ``max``: the
        largest relative difference of the run-averaged curves over the steps where the
        other policy's engagement is positive.
        """
        ref = self.engagement[reference]
        rows = []
        for name, eng in self.engagement.items():
            if name == reference:
                continue
            per_run = (ref.mean(axis=1) - eng.mean(axis=1)) / eng.mean(axis=1)
            curve_ref, curve = ref.mean(axis=0), eng.mean(axis=0)
            pos = curve > 0
            half = 1.96 * per_run.std(ddof=1) / np.sqrt(len(per_run)) if len(per_run) > 1 \
                else np.nan
            rows.append({
                "vs": name, "mean": 100 * per_run.mean(), "ci_low": 100 * (per_run.mean() - half),
                "ci_high": 100 * (per_run.mean() + half),
                "max": 100 * np.max((curve_ref[pos] - curve[pos]) / curve[pos]),
            })
        return pd.DataFrame(rows).set_index("vs")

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


def _run_env(policy: Policy, agents: Any, pad: int, horizon: int, budget: int,
             threshold: float, seed: int, rng: np.random.Generator) -> np.ndarray:
    n = len(agents)
    T = pad + horizon + 1
    states = np.full((n, T), np.nan)
    actions = np.full((n, T), -1, dtype=np.int8)
    env_rng = np.random.default_rng(seed)   # the same random-agent draws for every policy
    # arms start at their initial state; the forecasters' window before it is padded with
    # that state and passive actions
    states[:, : pad + 1] = agents.start[:, None]
    actions[:, :pad] = 0
    left = np.zeros(n, dtype=np.int64)
    keep = agents.types != "random"
    feats = pd.DataFrame({"type": agents.types, "feature": agents.feature})
    out = np.empty(horizon)
    for t in range(pad, T - 1):
        acts = np.zeros(n, dtype=np.int8)
        view = Panel(states[:, : t + 1], actions[:, : t + 1], features=feats)
        acts[policy.choose(view, budget, rng)] = 1
        actions[:, t] = acts
        states[:, t + 1], left = agents.step(states[:, t], acts, left, env_rng)
        out[t - pad] = np.mean(states[keep, t + 1] >= threshold)
    return out


def _one_run(r: int, named: dict[str, Policy], seed: int, n_train: int, n_arms: int,
             test_config: SyntheticConfig, pad: int, horizon: int, budget: int,
             threshold: float) -> dict[str, np.ndarray]:
    """One independent run: its own training population, test agents and seeds."""
    ss = np.random.SeedSequence([seed, r])
    s_train, s_hist, s_test, s_env, s_pol = (int(x) for x in ss.generate_state(5))
    history = simulate_agents(make_agents(n_train, random_state=s_train), random_state=s_hist)
    agents = make_agents(n_arms, config=test_config, random_state=s_test)
    out = {}
    for name, pol in named.items():
        pol.fit(history)
        out[name] = _run_env(pol, agents, pad, horizon, budget, threshold, s_env,
                             np.random.default_rng(s_pol))
    return out


def _one_run_of(job: tuple[Any, ...], r: int) -> dict[str, np.ndarray]:
    return _one_run(r, *job)


def simulate(
    policies: Sequence[str] | dict[str, Policy] = ("tari", "whittle", "round-robin", "random",
                                                    "control"),
    n_arms: int = 90,
    budget: int = 9,
    horizon: int = 52,
    runs: int = 10,
    seed: int = 0,
    n_train: int = 1000,
    pad: int = 7,
    threshold: float = 0.25,
    test_config: SyntheticConfig | None = None,
    progress: bool = False,
    n_jobs: int = 1,
    client: Any = None,
) -> SimulationResults:
    """Simulate policies on the paper's synthetic agents and record engagement.

    Each run draws a training population (training noise) with historical schedules, on
    which every policy is fitted, and a test population of ``n_arms`` agents (test noise).
    Every policy then schedules the same test agents (same random-agent draws) for
    ``horizon`` steps with ``budget`` actions each, from their initial states; the history
    window before the first step is padded with the initial state and passive actions.

    Parameters
    ----------
    policies : list of str or dict of str to Policy
        Names (``tari``, ``whittle``, ``myopic``, ``round-robin``, ``random``,
        ``control``) or ready policies (refitted every run).
    n_arms, budget, horizon, runs, seed : int
        Population, actions per step, steps, independent runs, seed.
    n_train : int, default=1000
        Agents in the training population.
    pad : int, default=7
        Steps of padded history before the first decision (at least the policies' history).
    threshold : float, default=0.25
        Engagement threshold.
    test_config : SyntheticConfig, optional
        Test agents' parameters; default the paper's test noise.
    progress : bool, default=False
        Show a progress bar (tqdm).
    n_jobs : int, default=1
        Runs in parallel processes (joblib); the results do not depend on it (each run
        has its own seeds).
    client : distributed.Client, optional
        Run the runs as tasks on this Dask cluster instead (same results).

    Returns
    -------
    SimulationResults

    Raises
    ------
    ValueError
        If the budget is negative or larger than the population, a policy name is
        unknown, or a count is not positive.

    Examples
    --------
    >>> from policy import simulate
    >>> res = simulate(["tari", "random", "control"], n_arms=30, budget=3,
    ...                        horizon=8, runs=2, n_train=300)
    >>> res.curves().shape
    (8, 3)
    """
    for name, value in (("n_arms", n_arms), ("horizon", horizon), ("runs", runs),
                        ("n_train", n_train)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive integer; got {value!r}")
    check_budget(budget, n_arms)
    if isinstance(policies, dict):
        named = dict(policies)
    else:
        named = {}
        for p in policies:
            pol = make_policy(p)
            named[pol.name] = pol
    test_config = test_config or SyntheticConfig.test()
    iterator: Any = range(runs)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc="runs", unit="run")
    job = (named, seed, n_train, n_arms, test_config, pad, horizon, budget, threshold)
    if client is not None:
        futures = client.map(partial(_one_run_of, job), range(runs), pure=False)
        per_run = client.gather(futures)
    elif n_jobs == 1:
        per_run = [_one_run(r, *job) for r in iterator]
    else:
        from joblib import Parallel, delayed

        per_run = Parallel(n_jobs=n_jobs)(delayed(_one_run)(r, *job) for r in iterator)
    engagement = {name: np.stack([run[name] for run in per_run]) for name in named}
    settings = {"n_arms": n_arms, "budget": budget, "horizon": horizon, "runs": runs,
                "seed": seed, "threshold": threshold, "n_train": n_train, "pad": pad}
    return SimulationResults(engagement, settings)
