"""The policy interface: what every policy does, its seeds and cool-down."""

from __future__ import annotations

import numpy as np

from markovtest import Panel

__all__ = ["Policy", "acted_within", "cooldown_eligible"]


class Policy:
    """A scheduling policy: learn from history (``fit``), then pick arms each step (``choose``).

    ``choose(panel, budget, rng)`` gets every arm's trajectory up to now (the current
    state observed, its action not yet taken) and returns the positions of the arms to act
    on, at most ``budget`` of them.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import as_panel
    >>> from policy import Policy
    >>> class FirstArms(Policy):
    ...     def choose(self, panel, budget, rng):
    ...         return np.arange(budget)
    >>> FirstArms().fit(as_panel([[0.5]] * 3)).choose(as_panel([[0.5]] * 3), 2, None).tolist()
    [0, 1]
    """

    name = "policy"

    def fit(self, data: Panel) -> Policy:
        """Learn from historical trajectories (no-op for the simple baselines)."""
        return self

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """Positions of the arms to act on now."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def acted_within(actions: np.ndarray, last: np.ndarray, cooldown: int) -> np.ndarray:
    """Arms acted on in the ``cooldown`` steps before their step ``last`` (per arm).

    The action at ``last`` itself is the decision being made and does not count.

    Examples
    --------
    >>> import numpy as np
    >>> from policy.core.base import acted_within
    >>> acted_within(np.array([[1, 0, 0], [0, 0, 1]]), np.array([2, 2]), 2).tolist()
    [True, False]
    """
    cols = np.asarray(last)[:, None] - 1 - np.arange(max(cooldown, 0))[None, :]
    rows = np.arange(len(actions))[:, None]
    return ((cols >= 0) & (actions[rows, np.clip(cols, 0, None)] == 1)).any(axis=1)


def cooldown_eligible(panel: Panel, cooldown: int) -> np.ndarray | None:
    """Arms not acted on within the last ``cooldown`` steps (None when there is no cool-down).

    Examples
    --------
    >>> from markovtest import as_panel
    >>> from policy.core.base import cooldown_eligible
    >>> panel = as_panel([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]], [[1, 0, 0], [0, 0, 0]])
    >>> cooldown_eligible(panel, 2).tolist(), cooldown_eligible(panel, 0)
    ([False, True], None)
    """
    if cooldown <= 0 or panel.actions is None:
        return None
    return ~acted_within(panel.actions, np.full(panel.n_arms, panel.n_steps - 1), cooldown)
