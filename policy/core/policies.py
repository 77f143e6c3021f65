"""Scheduling policies behind one interface: TARI, Whittle, myopic and the simple baselines."""

from __future__ import annotations

from typing import Any

from forecast import NextStateForecaster, make_forecaster
from markovtest.seeds import RandomState
from policy.core._typing import PlanForm, PlanValue, PolicyName
from policy.core.base import Policy
from policy.core.baselines import ControlPolicy, RandomPolicy, RoundRobinPolicy
from policy.core.forecasting import MyopicPolicy, TARIOraclePolicy, TARIPolicy
from policy.core.plan_policy import PLAN_DEFAULTS, PlanOraclePolicy, PlanPolicy
from policy.core.whittle_policy import WhittlePolicy

__all__ = ["POLICY_NAMES", "make_policy"]


#: Names :func:`make_policy` knows.
POLICY_NAMES = ("tari", "tari-oracle", "tari-plan", "tari-plan-oracle", "whittle", "myopic",
                "round-robin", "random", "control")


def make_policy(name: PolicyName | str, forecaster: Any = "knn", *, history: int = 7,
                features: tuple[str, ...] = (), threshold: float = 0.25, horizon: int = 52,
                bins: int | None = None, whittle_order: int = 1, cooldown: int = 0,
                random_state: RandomState = 0, plan_form: PlanForm = PLAN_DEFAULTS["form"],
                plan_value: PlanValue = PLAN_DEFAULTS["value"],
                max_wait: int = PLAN_DEFAULTS["max_wait"],
                max_calls: int = PLAN_DEFAULTS["max_calls"]) -> Policy:
    """A policy by name: the one factory of the command line, the evaluation and the
    reproduction.

    Parameters
    ----------
    name : str
        One of ``policy.core.policies.POLICY_NAMES`` (case-insensitive).
    forecaster : {"arx", "gbm", "knn"} or NextStateForecaster, default="knn"
        TARI's and myopic's forecaster: a model name (built with ``history``, ``features``
        and ``random_state``) or an unfitted forecaster (cloned, so policies never share one).
    history : int, default=7
        The forecaster's history (when given by name).
    features : tuple of str, default=()
        Static feature columns, for the forecaster (by name) and the Whittle clusters.
    threshold, horizon : float, int
        Engagement threshold and TARI's horizon.
    bins, whittle_order : int
        The Whittle baseline's state space (binary at ``threshold`` when ``bins`` is None).
    cooldown : int, default=0
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the gbm model and of the Whittle k-means.
    plan_form, plan_value, max_wait, max_calls
        The plans of ``tari-plan`` and ``tari-plan-oracle`` (:class:`PlanPolicy`'s
        ``form``, ``value``, ``max_wait``, ``max_calls``; default its defaults).

    Returns
    -------
    Policy

    Raises
    ------
    ValueError
        If the name or the model name is unknown.

    Examples
    --------
    >>> from policy import make_policy
    >>> make_policy("round-robin").name
    'round-robin'
    >>> make_policy("whittle", bins=5, features=("x",)).bins
    5
    >>> make_policy("tari", "arx", history=3).forecaster
    ARXForecaster(history=3)
    """
    from sklearn.base import clone

    key = str(name).strip().lower()
    feats = (features,) if isinstance(features, str) else tuple(features)

    def model() -> NextStateForecaster:
        if isinstance(forecaster, str):
            return make_forecaster(forecaster, history, feats, random_state)
        return clone(forecaster)

    if key == "tari":
        return TARIPolicy(model(), threshold=threshold, horizon=horizon, cooldown=cooldown)
    if key == "tari-oracle":
        return TARIOraclePolicy(threshold=threshold, horizon=horizon)
    plan: dict[str, Any] = {"form": plan_form, "value": plan_value, "max_wait": max_wait,
                            "max_calls": max_calls, "threshold": threshold,
                            "horizon": horizon, "cooldown": cooldown}
    if key == "tari-plan":
        return PlanPolicy(model(), **plan)
    if key == "tari-plan-oracle":
        return PlanOraclePolicy(**plan)
    if key == "myopic":
        return MyopicPolicy(model(), cooldown=cooldown)
    if key == "whittle":
        return WhittlePolicy(threshold=threshold, bins=bins, order=whittle_order,
                             features=feats, cooldown=cooldown, random_state=random_state)
    simple = {"round-robin": RoundRobinPolicy, "random": RandomPolicy,
              "control": ControlPolicy}
    if key not in simple:
        raise ValueError(f"unknown policy {name!r}; choose from {', '.join(POLICY_NAMES)}")
    return simple[key]()
