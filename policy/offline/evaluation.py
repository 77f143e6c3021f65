"""The paper's real-data evaluation on a programme's own data: policies, replay, metrics."""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from forecast import NextStateForecaster, StateScale, make_forecaster, split_arms
from markovtest import Panel
from markovtest.seeds import RandomState, as_seed
from policy.core._typing import Deviation, ForecasterKind, Gaps
from policy.core.base import Policy
from policy.core.budget import resolve_budget
from policy.core.policies import make_policy
from policy.core.runs import run_jobs
from policy.offline.replay import ReplayTrace, check_deviation, check_replayable, replay
from policy.offline.results import CriticalRule, EvaluationResults

__all__ = ["evaluate"]


def _replay_run(pol: Policy, r: int, test: Panel, counterfactual: NextStateForecaster,
                k: int, start: int, deviation: Deviation, gaps: Gaps, seed: int) -> ReplayTrace:
    """One replay of a fresh copy of the fitted policy; run ``r`` has its own seed.

    The copy keeps runs independent: a policy with state (round-robin's turn) starts every
    run where ``fit`` left it, in this process or another.
    """
    rng = np.random.default_rng(np.random.SeedSequence([seed, r]))
    return replay(copy.deepcopy(pol), test, counterfactual, k, start, deviation, gaps, rng)


def _policy_names(policies: Sequence[str]) -> list[str]:
    """The policies to replay: TARI first, each once, control always."""
    names = [p.strip().lower() for p in policies]
    if not names or names[0] != "tari":
        raise ValueError("policies must start with 'tari' (the reference of the metrics)")
    if len(set(names)) != len(names):
        raise ValueError(f"a policy is listed twice: {names}")
    for oracle in ("tari-oracle", "tari-plan-oracle"):
        if oracle in names:
            raise ValueError(f"{oracle} needs the true simulator; it runs only in simulate")
    return names if "control" in names else [*names, "control"]


def _replayable(test: Panel, start: int, gaps: Gaps) -> tuple[Panel, pd.DataFrame]:
    """The test arms a replay can follow, and the excluded ones with the reason."""
    usable = check_replayable(test, start, gaps)
    mask = np.zeros(test.n_arms, dtype=bool)
    mask[usable] = True
    excluded = pd.DataFrame({"arm": test.arms[~mask], "reason": "gap in the record" if
                             gaps == "exclude" else f"gap in the first {start} steps"})
    if usable.size == 0:
        raise ValueError(f"none of the {test.n_arms} test arms has a complete record "
                         "(use gaps='model' to fill gaps with the counterfactual model)")
    return test.subset(usable), excluded


def evaluate(
    panel: Panel,
    policies: Sequence[str] = ("tari", "whittle", "round-robin", "random", "control"),
    budget: Any = 0.02,
    deviation: Deviation = "fill",
    forecaster: ForecasterKind = "arx",
    history: int = 8,
    features: Sequence[str] = (),
    threshold: float = 0.25,
    horizon: int = 52,
    test_fraction: float = 0.2,
    start: int | None = None,
    runs: int = 10,
    random_state: RandomState = 0,
    gaps: Gaps = "exclude",
    critical: CriticalRule | None = None,
    scale: StateScale | None = None,
    progress: bool = False,
    n_jobs: int = 1,
    plan: Mapping[str, Any] | None = None,
) -> EvaluationResults:
    """Compare policies on recorded trajectories by counterfactual replay (paper Sec. 5.3).

    1. The arms are split at random into training arms and ``test_fraction`` test arms.
       The policies (TARI's forecaster, Whittle's transitions) learn from the training
       arms; a *separate* counterfactual forecaster of the same kind learns from all arms.
    2. Each policy schedules ``budget`` actions a step on the test arms from step
       ``start - 1``, replayed by :func:`policy.offline.replay.replay` (``deviation``); ``runs``
       replays differ in tie-breaking (and the random policy).
    3. :class:`EvaluationResults` gives the paper's metrics, drops prevented and critical
       arms reached. Control always runs (drops are counted against it).

    Parameters
    ----------
    panel : markovtest.Panel
        States on [0, 1] and actions.
    policies : sequence of str
        ``tari`` first (it is the reference of the metrics); also ``tari-plan``
        (:class:`policy.PlanPolicy`), ``whittle``, ``myopic``, ``round-robin``, ``random``,
        ``control``.
    budget : int, float or str, default=0.02
        Actions a step: a number, or a fraction of the test arms.
    deviation : {"fill", "exit"}, default="fill"
        Once a policy deviates from an arm's record: the counterfactual forecaster fills
        in its states (the paper's Method 1), or the arm exits after one counterfactual
        step (Method 2).
    forecaster : {"arx", "gbm", "knn"}, default="arx"
        The kind of TARI's and the counterfactual forecaster.
    history : int, default=8
        Forecaster window (the paper: 8 weeks on real data).
    features : sequence of str, default=()
        Static features of the panel for the forecasters and Whittle's clusters.
    threshold : float, default=0.25
        Engagement threshold on [0, 1].
    horizon : int, default=52
        TARI's forecast horizon.
    test_fraction : float, default=0.2
    start : int, optional
        Recorded steps given as input (default ``history``).
    runs : int
        Independent replays.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the split, the forecasters and the replays.
    gaps : {"exclude", "model"}, default="exclude"
        Test arms with a gap in their record are left out (listed in ``excluded``), or
        their gaps are filled by the counterfactual model.
    critical : CriticalRule, optional
    scale : StateScale, optional
        For the duration metric in raw units (default: the [0, 1] states themselves).
    progress : bool, default=False
    n_jobs : int, default=1
        Replays in parallel processes (joblib); the results do not depend on it (each run
        has its own seed).
    plan : dict, optional
        ``tari-plan``'s plans, as :func:`policy.make_policy` takes them (keys
        ``plan_form``, ``plan_value``, ``max_wait``, ``max_calls``; default its defaults).

    Returns
    -------
    EvaluationResults

    Raises
    ------
    ValueError
        If a policy is unknown, the budget is invalid for the test arms, no test arm is
        replayable, or the data are too short.

    Examples
    --------
    >>> from policy import FEATURES, evaluate, make_agents, simulate_agents
    >>> rec = simulate_agents(make_agents(60, random_state=0), n_steps=20, random_state=0)
    >>> res = evaluate(rec, budget=3, history=4, features=FEATURES, test_fraction=0.5,
    ...                runs=2, horizon=10)
    >>> res.metrics().columns.tolist()
    ['Whittle', 'round-robin', 'random', 'control']
    >>> res.engagement().mean().round(2).tolist()
    [29.41, 29.56, 29.56, 29.31, 29.38]
    """
    names = _policy_names(policies)
    check_deviation(deviation)   # before any fitting; make_policy checks the forecaster
    if not 0 < test_fraction < 1:
        raise ValueError(f"test_fraction must be in (0, 1); got {test_fraction!r}")
    random_state = as_seed(random_state)
    start = history if start is None else start
    feats = (features,) if isinstance(features, str) else tuple(features)
    built = [make_policy(n, forecaster, history=history, features=feats, threshold=threshold,
                         horizon=horizon, random_state=random_state, **dict(plan or {}))
             for n in names]
    train, test = split_arms(panel, (1 - test_fraction, test_fraction),
                             random_state=random_state)
    if start < history:
        raise ValueError(f"start ({start}) must be at least the history ({history})")
    test, excluded = _replayable(test, start, gaps)
    k = resolve_budget(budget, test.n_arms)
    counterfactual = make_forecaster(forecaster, history, feats, random_state).fit(panel)
    for pol in built:
        pol.fit(train)
    jobs = [(pol, r, test, counterfactual, k, start, deviation, gaps, random_state)
            for r in range(runs) for pol in built]
    done = run_jobs(_replay_run, jobs, n_jobs=n_jobs, progress=progress, unit="replay",
                    desc=f"replays ({runs} runs x {len(built)} policies)")
    traces: dict[str, list[ReplayTrace]] = {pol.name: [] for pol in built}
    for job, trace in zip(jobs, done, strict=True):
        traces[job[0].name].append(trace)
    settings = {"deviation": deviation, "budget": k, "runs": runs, "seed": random_state,
                "forecaster": forecaster, "history": history, "threshold": threshold,
                "train_arms": train.n_arms, "test_arms": test.n_arms, "gaps": gaps,
                "critical_untreated": (critical or CriticalRule()).untreated}
    return EvaluationResults(traces, threshold, scale or StateScale(),
                             (critical or CriticalRule()).mask(test, threshold), test.arms,
                             test.times, settings, excluded, test)
