"""Policy comparison on the paper's synthetic agents (Sections 5.2 and 6)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import partial
from typing import Any

import numpy as np

from forecast import NextStateForecaster, make_forecaster
from markovtest import Panel
from markovtest.seeds import RandomState, as_seed
from policy.core._typing import Warmup
from policy.core.base import Policy
from policy.core.budget import check_budget
from policy.core.policies import make_policy
from policy.core.runs import run_jobs
from policy.synthetic.agents import SyntheticConfig, feature_columns, make_agents, simulate_agents
from policy.synthetic.results import SimulationResults

__all__ = ["WARMUPS", "simulate", "simulate_grid",
           "synthetic_forecaster"]

#: How the history before the first decision is made (:func:`~policy.simulate`).
WARMUPS = ("passive", "pad")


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
    n_arms: int = 90, budget: int = 9, horizon: int = 52, runs: int = 10,
    random_state: RandomState = 0, n_train: int = 1000, pad: int = 7, threshold: float = 0.25,
    test_config: SyntheticConfig | None = None, progress: bool = False, n_jobs: int = 1,
    client: Any = None, warmup: Warmup = "passive", train_config: SyntheticConfig | None = None,
    forecaster: str | NextStateForecaster = "gbm", plan: Mapping[str, Any] | None = None,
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
        Names (``tari``, ``tari-oracle``, ``tari-plan``, ``tari-plan-oracle``, ``whittle``,
        ``myopic``, ``round-robin``, ``random``, ``control``; built by
        :func:`policy.make_policy` with the agents' feature columns) or ready policies
        (refitted every run).
    n_arms, budget, horizon, runs : int
        Population, actions per step, steps, independent runs.
    random_state : int, numpy.random.Generator or None, default=0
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
    plan : dict, optional
        The plans of ``tari-plan`` and ``tari-plan-oracle`` when given by name, as
        :func:`policy.make_policy` takes them (``plan_form``, ``plan_value``,
        ``max_wait``, ``max_calls``).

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
            pol = make_policy(p, model, features=feats, threshold=threshold,
                              **dict(plan or {}))
            named[pol.name] = pol
    cell = (int(n_arms), int(budget), None)
    label = "given policies" if isinstance(policies, dict) else forecaster
    return _simulate_cells(named, [cell], runs, random_state, n_train, train_config, test_config,
                           warmup, pad, horizon, threshold, progress, n_jobs, client,
                           label)[(cell[0], cell[1])]


def _simulate_cells(named: dict[str, Policy], cells: Sequence[Cell], runs: int, seed: Any,
                    n_train: int, train_config: SyntheticConfig,
                    test_config: SyntheticConfig, warmup: str, pad: int, horizon: int,
                    threshold: float, progress: bool, n_jobs: int, client: Any,
                    forecaster: Any) -> dict[tuple[int, int], SimulationResults]:
    seed = as_seed(seed)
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
                  random_state: RandomState = 0, n_train: int = 1000, pad: int = 7,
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
