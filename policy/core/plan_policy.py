"""TARI with plans of repeat calls: the policy on a forecaster and on the true simulator."""

from __future__ import annotations

from typing import Any

import numpy as np

from markovtest import Panel
from policy.core._typing import PlanForm, PlanValue
from policy.core.base import cooldown_eligible
from policy.core.budget import check_budget
from policy.core.forecasting import _ForecastingPolicy, _SimulatorPolicy
from policy.core.plans import (
    PLAN_FORMS,
    PlanSet,
    check_value,
    oracle_plan_values,
    plan_index,
    plan_values,
)
from policy.core.tari import select_top

__all__ = ["PLAN_DEFAULTS", "PlanOraclePolicy", "PlanPolicy", "check_plan"]

#: The plans and index form of :class:`PlanPolicy` by default (the best on the true
#: simulator; docs/user_guide/repeat_calls.rst).
PLAN_DEFAULTS: dict[str, Any] = {"form": "price", "value": "engaged", "max_wait": 1,
                                 "max_calls": 8}


def check_plan(form: str, value: str, max_wait: int, max_calls: int,
               cooldown: int = 0, horizon: int | None = None) -> PlanSet:
    """The plans of a form, after checking that the form, the value and the plans fit.

    With ``horizon``, ``max_calls`` must be at most the horizon and ``max_wait`` below it:
    a plan of more calls than the forecast has steps cannot be made, only rolled out at a
    cost that grows with it.

    Examples
    --------
    >>> from policy.core.plan_policy import check_plan
    >>> len(check_plan("price", "engaged", 0, 4))
    5
    """
    if form not in PLAN_FORMS:
        raise ValueError(f"form must be one of {', '.join(PLAN_FORMS)}; got {form!r}")
    check_value(value)
    if form == "once" and value != "passage":
        raise ValueError("form 'once' (u / v) needs value='passage'; the engaged counts "
                         "can be 0")
    if form == "wait" and max_wait < 1:
        raise ValueError(f"form 'wait' needs max_wait >= 1; got {max_wait!r}")
    if isinstance(cooldown, bool) or not isinstance(cooldown, (int, np.integer)):
        raise ValueError(f"cooldown must be an integer; got {cooldown!r}")
    if horizon is not None:   # before the plans are made: a huge M would take minutes
        for name, n, most in (("max_calls", max_calls, horizon),
                              ("max_wait", max_wait, horizon - 1)):
            if isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n > most:
                raise ValueError(f"{name}={n} is more than {most}, for a horizon of "
                                 f"{horizon} steps: a plan's calls must fall within the "
                                 "forecast")
    plans = PlanSet(max_wait, max_calls, gap=max(int(cooldown), 0) + 1)
    return plans


class PlanPolicy(_ForecastingPolicy):
    """TARI with repeat calls: rank arms by an index of the forecast values of call plans.

    Each step every arm's plans (wait ``d <= max_wait``, then ``m <= max_calls`` calls
    ``cooldown + 1`` steps apart, then never; and never) are rolled out with the forecaster
    in one batch (:func:`policy.core.plans.plan_values`), and the index ``form`` turns
    their values into one number (:func:`policy.core.plans.plan_index`); the ``budget``
    arms with the largest are called. ``form="once", value="passage", max_calls=1`` is
    :class:`TARIPolicy`.

    Parameters
    ----------
    forecaster : NextStateForecaster
        Fitted by ``fit`` (unless already fitted and ``refit=False``).
    form : {"price", "strict-price", "repeat", "wait", "gain", "once"}, default="price"
        ``"price"``: the largest price per call at which calling now belongs to the arm's
        best plan (a Whittle index on the forecast values of the plans), the arms whose
        best plan at every positive price waits after those
        (:func:`policy.core.plans.plan_index`).
    value : {"engaged", "passage"}, default="engaged"
        A plan's value: the forecast steps at or above the threshold, or the steps until
        the forecast first falls below it (TARI's u and v).
    max_wait : int, default=1
        Longest wait D before a plan's first call (0: every plan but never calls now).
    max_calls : int, default=8
        Most calls M in a plan.
    threshold : float, default=0.25
    horizon : int, default=52
    cooldown : int, default=0
        An arm called within the last ``cooldown`` steps is not called; the plans space
        their calls ``cooldown + 1`` apart.
    refit : bool, default=True

    Examples
    --------
    >>> import numpy as np
    >>> from forecast import ARXForecaster
    >>> from policy import make_agents, simulate_agents
    >>> from policy.core.plan_policy import PlanPolicy
    >>> hist = simulate_agents(make_agents(90, random_state=0), random_state=0)
    >>> pol = PlanPolicy(ARXForecaster(), horizon=20).fit(hist)
    >>> now = simulate_agents(make_agents(9, random_state=1), n_steps=10, random_state=1)
    >>> pol.choose(now, budget=2, rng=np.random.default_rng(0)).tolist()
    [5, 4]
    """

    name = "TARI-plan"

    def __init__(self, forecaster: Any, form: PlanForm = PLAN_DEFAULTS["form"],
                 value: PlanValue = PLAN_DEFAULTS["value"],
                 max_wait: int = PLAN_DEFAULTS["max_wait"],
                 max_calls: int = PLAN_DEFAULTS["max_calls"],
                 threshold: float = 0.25, horizon: int = 52, cooldown: int = 0,
                 refit: bool = True) -> None:
        super().__init__(forecaster, cooldown, refit)
        self.form, self.value = form, value
        self.max_wait, self.max_calls = max_wait, max_calls
        self.threshold, self.horizon = threshold, horizon
        self.plans_ = check_plan(form, value, max_wait, max_calls, cooldown, horizon)

    def index(self, panel: Panel) -> np.ndarray:
        """Every arm's index now (larger: call sooner)."""
        E = plan_values(self.forecaster, panel, self.plans_, self.threshold, self.horizon,
                        self.value)
        return plan_index(E, self.plans_, self.form)

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """The ``budget`` arms with the largest index."""
        check_budget(budget, panel.n_arms)
        return select_top(self.index(panel), budget, rng,
                          cooldown_eligible(panel, self.cooldown))

    def __repr__(self) -> str:
        return (f"PlanPolicy({self.forecaster!r}, form={self.form!r}, value={self.value!r}, "
                f"max_wait={self.max_wait}, max_calls={self.max_calls})")


class PlanOraclePolicy(_SimulatorPolicy):
    """:class:`PlanPolicy` with the true simulator in place of the forecaster (a diagnostic).

    The plans' values come from stepping the true agents with their hidden habit counters
    (:func:`policy.core.plans.oracle_plan_values`); only :func:`policy.simulate` can run
    it (it binds the agents before every decision). ``form="once", value="passage",
    max_calls=1`` is :class:`TARIOraclePolicy`.

    Parameters
    ----------
    form, value, max_wait, max_calls, threshold, horizon, cooldown
        As for :class:`PlanPolicy`.

    Examples
    --------
    >>> import numpy as np
    >>> from policy import make_agents
    >>> from policy.core.plan_policy import PlanOraclePolicy
    >>> pol = PlanOraclePolicy(max_calls=2, horizon=20)
    >>> pol.bind(make_agents(3, random_state=0), np.zeros(3, dtype=int))
    >>> pol.index(np.array([0.3, 0.3, 0.5])).tolist()     # habit, motivation, random
    [3.5, 10.0, -1.0]
    """

    name = "TARI-plan-oracle"

    def __init__(self, form: PlanForm = PLAN_DEFAULTS["form"],
                 value: PlanValue = PLAN_DEFAULTS["value"],
                 max_wait: int = PLAN_DEFAULTS["max_wait"],
                 max_calls: int = PLAN_DEFAULTS["max_calls"], threshold: float = 0.25,
                 horizon: int = 52, cooldown: int = 0) -> None:
        self.form, self.value = form, value
        self.max_wait, self.max_calls = max_wait, max_calls
        self.threshold, self.horizon, self.cooldown = threshold, horizon, cooldown
        self.plans_ = check_plan(form, value, max_wait, max_calls, cooldown, horizon)

    def index(self, states: np.ndarray) -> np.ndarray:
        """Every arm's index on the true simulator from its current state."""
        self._check_bound()
        E = oracle_plan_values(self.agents_, self.habit_left_, states, self.plans_,
                               self.threshold, self.horizon, self.value)
        return plan_index(E, self.plans_, self.form)

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """The ``budget`` arms with the largest index on the true simulator."""
        check_budget(budget, panel.n_arms)
        return select_top(self.index(panel.states[:, -1]), budget, rng,
                          cooldown_eligible(panel, self.cooldown))
