"""The policies that rank arms by forecasts: TARI, myopic, and TARI on the true simulator."""

from __future__ import annotations

from typing import Any

import numpy as np

from forecast import NextStateForecaster, start_windows
from markovtest import Panel
from policy.core._typing import TARICompare
from policy.core.base import Policy, cooldown_eligible
from policy.core.budget import check_budget
from policy.core.plans import PlanSet, oracle_plan_values
from policy.core.tari import select_top, tari_index

__all__ = ["TARIPolicy", "TARI_COMPARE", "MyopicPolicy", "TARIOraclePolicy"]


class _ForecastingPolicy(Policy):
    """A policy that ranks arms with a next-state forecaster fitted on the history."""

    def __init__(self, forecaster: NextStateForecaster, cooldown: int = 0,
                 refit: bool = True) -> None:
        self.forecaster = forecaster
        self.cooldown = cooldown
        self.refit = refit

    def fit(self, data: Panel) -> Policy:
        """Fit the forecaster on historical trajectories (unless fitted and ``refit=False``)."""
        if self.refit or not hasattr(self.forecaster, "layout_"):
            self.forecaster.fit(data)
        return self


class TARIPolicy(_ForecastingPolicy):
    """Act on the arms with the largest TARI index (Algorithm 1), ties at random.

    Parameters
    ----------
    forecaster : NextStateForecaster
        Fitted by ``fit`` on the historical trajectories (unless already fitted and
        ``refit=False``).
    threshold : float, default=0.25
        Engagement threshold s*.
    horizon : int, default=52
        Forecast horizon H.
    cooldown : int, default=0
        An arm called within the last ``cooldown`` steps is not called again (real
        programmes call a person at most once in a while).
    refit : bool, default=True
    compare : {"ratio", "difference"}, default="ratio"
        How u and v make the index: ``u / v``, the paper's Equation 2, or ``u - v``, the
        steps of engagement a call is forecast to add (not the paper's; a diagnostic of
        the reproduction page).

    Examples
    --------
    >>> import numpy as np
    >>> from forecast import KNNForecaster
    >>> from policy import FEATURES, TARIPolicy, make_agents, simulate_agents
    >>> hist = simulate_agents(make_agents(300, random_state=0), random_state=0)
    >>> pol = TARIPolicy(KNNForecaster(features=FEATURES), horizon=20).fit(hist)
    >>> now = simulate_agents(make_agents(9, random_state=1), n_steps=10, random_state=1)
    >>> pol.choose(now, budget=2, rng=np.random.default_rng(0)).tolist()
    [7, 4]
    """

    name = "TARI"

    def __init__(self, forecaster: NextStateForecaster, threshold: float = 0.25,
                 horizon: int = 52, cooldown: int = 0, refit: bool = True,
                 compare: TARICompare = "ratio") -> None:
        super().__init__(forecaster, cooldown, refit)
        self.threshold = threshold
        self.horizon = horizon
        self.compare = _check_compare(compare)

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """The ``budget`` arms with the largest TARI index."""
        check_budget(budget, panel.n_arms)
        idx = tari_index(self.forecaster, panel, self.threshold, self.horizon)
        return select_top(_score(idx, self.compare), budget, rng,
                          cooldown_eligible(panel, self.cooldown))


#: How TARI's u and v make the index: the paper's ratio, or the forecast steps gained.
TARI_COMPARE = ("ratio", "difference")


def _check_compare(compare: str) -> str:
    if compare not in TARI_COMPARE:
        raise ValueError(f"compare must be 'ratio' or 'difference'; got {compare!r}")
    return compare


def _score(idx: Any, compare: str) -> np.ndarray:
    """``u / v`` (the paper's index) or ``u - v``."""
    return idx.index if compare == "ratio" else (idx.u - idx.v).astype(float)


class MyopicPolicy(_ForecastingPolicy):
    """Act on the arms whose one-step forecast gains most from acting now.

    Parameters
    ----------
    forecaster : NextStateForecaster
    cooldown : int, default=0
    refit : bool, default=True

    Examples
    --------
    >>> import numpy as np
    >>> from forecast import ARXForecaster
    >>> from policy import MyopicPolicy, make_agents, simulate_agents
    >>> hist = simulate_agents(make_agents(90, random_state=0), random_state=0)
    >>> pol = MyopicPolicy(ARXForecaster()).fit(hist)
    >>> now = simulate_agents(make_agents(9, random_state=1), n_steps=10, random_state=1)
    >>> len(pol.choose(now, budget=3, rng=np.random.default_rng(0)))
    3
    """

    name = "myopic"

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """The ``budget`` arms with the largest one-step gain."""
        check_budget(budget, panel.n_arms)
        f = self.forecaster
        hist = start_windows(f, panel)
        n = panel.n_arms

        def one_step(a: float) -> np.ndarray:
            X = f.layout_.assemble(hist.states, hist.actions, np.full(n, a), hist.features,
                                   hist.step)
            return f.predict_next(X)

        gain = one_step(1.0) - one_step(0.0)
        return select_top(gain, budget, rng, cooldown_eligible(panel, self.cooldown))


class _SimulatorPolicy(Policy):
    """A policy that reads the true simulator: :func:`policy.simulate` binds it every step."""

    uses_simulator = True

    def bind(self, agents: Any, habit_left: np.ndarray) -> None:
        """Give the policy the true agents and their hidden habit counters for this step."""
        self.agents_ = agents
        self.habit_left_ = np.asarray(habit_left)

    def _check_bound(self) -> None:
        if not hasattr(self, "agents_"):
            raise ValueError(f"{self.name} needs the true simulator: run it with "
                             "policy.simulate (it binds the agents every step)")


class TARIOraclePolicy(_SimulatorPolicy):
    """Algorithm 1 with the true simulator in place of the forecaster (a diagnostic bound).

    Each step, u and v of every arm are the steps until its *true* state falls below the
    threshold if acted on now and never again, and if never acted on, simulated with the
    agents' own parameters and the hidden habit counter; random agents are forecast at
    their mean 0.5 (so u = v = H + 1 and their index is 1). The gap between TARI and this
    policy is the price of the learned dynamics. Only :func:`policy.simulate` can run it:
    it binds the agents and their hidden state before every decision (``bind``).

    Parameters
    ----------
    threshold : float, default=0.25
    horizon : int, default=52
    compare : {"ratio", "difference"}, default="ratio"
        As for :class:`TARIPolicy`.

    Examples
    --------
    >>> import numpy as np
    >>> from policy import make_agents
    >>> from policy.core.forecasting import TARIOraclePolicy
    >>> agents = make_agents(3, random_state=0)
    >>> pol = TARIOraclePolicy(horizon=20)
    >>> pol.bind(agents, np.zeros(3, dtype=int))
    >>> res = pol.index(np.array([0.3, 0.3, 0.5]))    # habit, motivation, random
    >>> res.u.tolist(), res.v.tolist()
    ([4, 11, 21], [1, 1, 21])
    """

    name = "TARI-oracle"

    def __init__(self, threshold: float = 0.25, horizon: int = 52,
                 compare: TARICompare = "ratio") -> None:
        self.threshold = threshold
        self.horizon = horizon
        self.compare = _check_compare(compare)

    def index(self, states: np.ndarray) -> Any:
        """The true TARI index (u, v as in :func:`policy.tari_index`) from current states."""
        from policy.core.tari import TARIIndex

        self._check_bound()
        values = oracle_plan_values(self.agents_, self.habit_left_, states, PlanSet(),
                                    self.threshold, self.horizon, "passage")
        u, v = values[:, 1], values[:, 0]
        return TARIIndex(u / v, u, v, np.arange(len(u)))

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """The ``budget`` arms with the largest true TARI index."""
        check_budget(budget, panel.n_arms)
        return select_top(_score(self.index(panel.states[:, -1]), self.compare), budget, rng)
