"""The simple baselines: round-robin, random and control (never act)."""

from __future__ import annotations

import numpy as np

from markovtest import Panel
from policy.core.base import Policy
from policy.core.budget import check_budget

__all__ = ["RoundRobinPolicy", "RandomPolicy", "ControlPolicy"]


class RoundRobinPolicy(Policy):
    """Act on arms in turn, ``budget`` a step, in the order of the panel.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import as_panel
    >>> from policy import RoundRobinPolicy
    >>> pol, p, rng = RoundRobinPolicy(), as_panel([[0.5]] * 5), np.random.default_rng(0)
    >>> [pol.choose(p, 2, rng).tolist() for _ in range(3)]
    [[0, 1], [2, 3], [4, 0]]
    """

    name = "round-robin"

    def __init__(self) -> None:
        self._next = 0

    def fit(self, data: Panel) -> RoundRobinPolicy:
        """Reset the turn."""
        self._next = 0
        return self

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """The next ``budget`` arms in turn."""
        check_budget(budget, panel.n_arms)
        out = (self._next + np.arange(budget)) % panel.n_arms
        self._next = (self._next + budget) % panel.n_arms
        return out


class RandomPolicy(Policy):
    """Act on ``budget`` arms drawn uniformly at random.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import as_panel
    >>> from policy import RandomPolicy
    >>> RandomPolicy().choose(as_panel([[0.5]] * 5), 2, np.random.default_rng(0)).tolist()
    [3, 4]
    """

    name = "random"

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """``budget`` arms at random."""
        check_budget(budget, panel.n_arms)
        return rng.choice(panel.n_arms, size=budget, replace=False)


class ControlPolicy(Policy):
    """Never act (the control arm of a trial).

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import as_panel
    >>> from policy import ControlPolicy
    >>> ControlPolicy().choose(as_panel([[0.5]] * 5), 2, np.random.default_rng(0)).tolist()
    []
    """

    name = "control"

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """No arm."""
        check_budget(budget, panel.n_arms)
        return np.empty(0, dtype=np.int64)
