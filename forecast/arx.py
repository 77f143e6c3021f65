"""The ARX forecaster: its class, its compiled rollout and the checks of its model files."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._rollout_kernels import MAX_TERMS, rollout_linear
from .checks import expect, fitted_array, short
from .forecasters import ForecasterKind, NextStateForecaster, Target
from .regressors import ARXRegressor
from .windows import WindowLayout

__all__ = ["ARXForecaster"]


class ARXForecaster(NextStateForecaster):
    """Linear autoregression with the action, features and state x action interactions.

    The regressor is :class:`~forecast.ARXRegressor` with every state lag interacted with
    the candidate action ``a[t]`` (``interactions=True``): the action's effect may depend
    on the current level.

    Parameters
    ----------
    history : int, default=7
    action_history : bool, default=True
    features : tuple of str, default=()
    step_index : bool, default=False
    target : {"level", "change"}, default="level"
    interactions : bool, default=True
        Add ``s[t-j] * a[t]`` for every state lag.
    alpha : float, default=0.0
        Ridge penalty.
    clip : bool, default=True

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> panel = simulate_agents(make_agents(60, random_state=0), random_state=0)
    >>> f = ARXForecaster(history=2).fit(panel)
    >>> f.regressor_.coef_.shape   # 2 states, 1 past action, a[t], 2 interactions
    (6,)
    """

    def __init__(self, history: int = 7, action_history: bool = True,
                 features: tuple[str, ...] = (), step_index: bool = False,
                 target: Target = "level", interactions: bool = True, alpha: float = 0.0,
                 clip: bool = True) -> None:
        self._set_window(history, action_history, features, step_index, target, clip)
        self.interactions = interactions
        self.alpha = alpha

    def _make_regressor(self, layout: WindowLayout) -> Any:
        cols = tuple(range(layout.history)) if self.interactions else ()
        return ARXRegressor(action_column=layout.action_column, interaction_columns=cols,
                            alpha=self.alpha)


def _check_arx(reg: ARXRegressor, n: int) -> None:
    cols = reg.interaction_columns
    expect(all(isinstance(c, (int, np.integer)) and 0 <= c < n
                for c in (*cols, reg.action_column))
            and reg.alpha >= 0, "its ARXRegressor has columns outside the window")
    fitted_array(reg, "coef_", (n + len(cols),))
    b = reg.__dict__.get("intercept_")
    expect(isinstance(b, float) and math.isfinite(b), "its ARXRegressor.intercept_ is "
            f"{short(b)}")


def _compile_rollout(forecaster: NextStateForecaster, reg: Any,
                    width: int) -> tuple[Any, ...] | None:
    """The linear rollout kernel and the coefficients of a fitted :class:`ARXRegressor`
    (at most ``MAX_TERMS`` terms, the stock prediction), or None."""
    if not isinstance(reg, ARXRegressor) or \
            type(forecaster)._regress is not NextStateForecaster._regress:
        return None
    inter = np.asarray([c % width for c in reg.interaction_columns], dtype=np.int64)
    if width + len(inter) > MAX_TERMS:
        return None
    return (rollout_linear, np.ascontiguousarray(reg.coef_, dtype=float),
            float(reg.intercept_), inter, int(reg.action_column or 0) % width)


#: The ARX kind (:data:`forecast.FORECASTERS`).
KIND = ForecasterKind(ARXForecaster, _compile_rollout, {ARXRegressor: _check_arx})
