"""The paper's synthetic agents (appendix "Synthetic Data") and their historical trajectories.

Three agent types in equal numbers:

* **habit former** -- starts at ``0.75 ± U(0.2)``; under ``a = 0`` the state drops by the
  agent's drop rate ``0.03 ± U(0.03)`` (at least 0.01; test noise ``0.1 ± U(0.05)``);
  under ``a = 1`` it grows to ``(1 + g) s`` with ``g = 0.2 + U(0.2)`` (test
  ``0.2 + U(0.1)``); once it reaches 1 (a habit) it stays there, whatever the action, for a
  duration drawn uniformly from {8, ..., 12}, then drops again.
* **motivation based** -- starts at its baseline ``1 - U(0.2)``; drops by
  ``0.05 ± U(0.05)`` under ``a = 0`` (at least 0.01; test ``0.1 ± U(0.05)``); acting returns
  it to the baseline.
* **random** -- a uniform state in [0, 1] at every step, whatever the action.

Every agent carries a noisy "demographic" feature related to its type. The default
(``feature="type"``) is one number per type: the one-hot code of the agent's type plus
Gaussian noise of sd ``feature_noise`` (0.25) in each of the three columns
``feature_habit``, ``feature_motivation``, ``feature_random``. At that noise a classifier
recovers the type of 99.5 % of agents (a logistic regression on 3 x 10^4 held-out agents:
99.48 %; the largest column is the type's for all but 0.46 % of 10^6 draws; the k-means
clusters of the Whittle baseline match the types for 99.54 %), as the paper's Whittle
baseline, which "learns ... transition probabilities for each type of agent", needs.
``feature="index"`` is the one-number reading (the type's index 0, 1, 2 plus noise,
column ``feature``; with ``feature_noise=0.5`` the same classifier recovers 78.7 % of the
types, k-means 78.4 %).

``U(x)`` is uniform noise in ``[0, x]``, drawn once per agent. Where the paper is silent
the choice is a parameter of :class:`SyntheticConfig` with a stated default: ``±`` is
symmetric (``c ± U(x)`` is uniform on ``[c - x, c + x]``), the drop is additive, states
are clipped to [0, 1], and the timing is the toolkit's (``a[t]`` drives ``s[t+1]``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd

from markovtest import Panel
from markovtest.seeds import RandomState

__all__ = ["AGENT_TYPES", "FEATURES", "SyntheticAgents", "SyntheticConfig", "feature_columns",
           "make_agents", "simulate_agents"]

AGENT_TYPES = ("habit", "motivation", "random")
#: The feature columns of the default per-type feature (``SyntheticConfig(feature="type")``).
FEATURES = tuple(f"feature_{t}" for t in AGENT_TYPES)
_FEATURE_KINDS = ("type", "index")


@dataclass(frozen=True)
class SyntheticConfig:
    """Parameters of the synthetic agents; the defaults are the paper's training noise.

    Attributes
    ----------
    habit_start, habit_start_noise : float
        Habit formers start at ``habit_start ± U(habit_start_noise)`` (0.75, 0.2).
    habit_drop, habit_drop_noise : float
        Drop rate ``habit_drop ± U(habit_drop_noise)`` (0.03, 0.03; test 0.1, 0.05).
    habit_gain, habit_gain_noise : float
        Growth ``s' = (1 + habit_gain + U(habit_gain_noise)) s`` (0.2, 0.2; test 0.2, 0.1).
    habit_duration : (int, int)
        Steps a formed habit lasts, drawn uniformly from this closed range (8, 12).
    motivation_noise : float
        Motivation-based agents' baseline is ``1 - U(motivation_noise)`` (0.2).
    motivation_drop, motivation_drop_noise : float
        Their drop rate ``motivation_drop ± U(motivation_drop_noise)`` (0.05, 0.05; test
        0.1, 0.05).
    min_drop : float
        Smallest drop rate (0.01).
    symmetric_noise : bool
        True (default): ``c ± U(x)`` is uniform on ``[c - x, c + x]``; False reads ``±`` as
        ``+`` only, uniform on ``[c, c + x]``.
    multiplicative_drop : bool
        Drop ``s' = (1 - r) s`` instead of the default additive ``s' = s - r``.
    feature : {"type", "index"}
        The "demographic" feature: ``"type"`` (default) the one-hot code of the type plus
        noise, three columns (``policy.FEATURES``); ``"index"`` the type index (0, 1, 2) plus
        noise, one column ``feature``.
    feature_noise : float
        Standard deviation of the feature's Gaussian noise (0.25; the "index" reading was
        used with 0.5).

    Examples
    --------
    >>> from policy import SyntheticConfig
    >>> SyntheticConfig().habit_drop, SyntheticConfig(multiplicative_drop=True).multiplicative_drop
    (0.03, True)
    """

    habit_start: float = 0.75
    habit_start_noise: float = 0.2
    habit_drop: float = 0.03
    habit_drop_noise: float = 0.03
    habit_gain: float = 0.2
    habit_gain_noise: float = 0.2
    habit_duration: tuple[int, int] = (8, 12)
    motivation_noise: float = 0.2
    motivation_drop: float = 0.05
    motivation_drop_noise: float = 0.05
    min_drop: float = 0.01
    symmetric_noise: bool = True
    multiplicative_drop: bool = False
    feature: str = "type"
    feature_noise: float = 0.25

    def __post_init__(self) -> None:
        if self.feature not in _FEATURE_KINDS:
            raise ValueError(f"feature must be 'type' or 'index'; got {self.feature!r}")
        if not self.feature_noise >= 0:
            raise ValueError(f"feature_noise must be >= 0; got {self.feature_noise!r}")
        lo, hi = self.habit_duration
        if not 1 <= lo <= hi:
            raise ValueError(f"habit_duration must be (lo, hi) with 1 <= lo <= hi; got "
                             f"{self.habit_duration!r}")

    @classmethod
    def test(cls, **changes: Any) -> SyntheticConfig:
        """The paper's higher test noise: drops ``0.1 ± U(0.05)``, habit gain ``0.2 + U(0.1)``.

        Examples
        --------
        >>> from policy.synthetic.agents import SyntheticConfig
        >>> SyntheticConfig.test().habit_drop
        0.1
        """
        base = cls(habit_drop=0.1, habit_drop_noise=0.05, habit_gain_noise=0.1,
                   motivation_drop=0.1, motivation_drop_noise=0.05)
        return replace(base, **changes)


@dataclass
class SyntheticAgents:
    """A population of synthetic agents with their per-agent parameters.

    Attributes
    ----------
    types : numpy.ndarray of str, shape (n,)
        ``"habit"``, ``"motivation"`` or ``"random"``.
    start, drop, gain, duration : numpy.ndarray, shape (n,)
        Initial state, drop rate, habit growth and habit duration of each agent (unused
        entries are NaN or 0).
    feature : numpy.ndarray, shape (n, n_features)
        The noisy type feature (columns named by :func:`~policy.feature_columns`).
    config : SyntheticConfig
        The parameters they were drawn with.

    Examples
    --------
    >>> from policy import make_agents
    >>> agents = make_agents(3, random_state=0)
    >>> len(agents), agents.types.tolist()
    (3, ['habit', 'motivation', 'random'])
    """

    types: np.ndarray
    start: np.ndarray
    drop: np.ndarray
    gain: np.ndarray
    duration: np.ndarray
    feature: np.ndarray
    config: SyntheticConfig = field(default_factory=SyntheticConfig)

    def __len__(self) -> int:
        return len(self.types)

    def take(self, rows: np.ndarray) -> SyntheticAgents:
        """The agents at positions ``rows`` (repeats allowed), same configuration.

        Examples
        --------
        >>> import numpy as np
        >>> from policy import make_agents
        >>> make_agents(3, random_state=0).take(np.array([2, 0, 2])).types.tolist()
        ['random', 'habit', 'random']
        """
        rows = np.asarray(rows)
        return SyntheticAgents(self.types[rows], self.start[rows], self.drop[rows],
                               self.gain[rows], self.duration[rows], self.feature[rows],
                               self.config)

    def features_frame(self) -> pd.DataFrame:
        """The true type (column ``type``, for evaluation) and the noisy feature columns.

        Examples
        --------
        >>> from policy import make_agents
        >>> make_agents(3, random_state=0).features_frame().columns.tolist()
        ['type', 'feature_habit', 'feature_motivation', 'feature_random']
        """
        frame = pd.DataFrame(self.feature, columns=list(feature_columns(self.config)))
        frame.insert(0, "type", self.types)
        return frame

    def step(self, states: np.ndarray, actions: np.ndarray, habit_left: np.ndarray,
             rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Next states of all agents given current states and actions.

        Parameters
        ----------
        states : numpy.ndarray, shape (n,)
            Current states.
        actions : numpy.ndarray of int, shape (n,)
            Actions in {0, 1}.
        habit_left : numpy.ndarray of int, shape (n,)
            Remaining steps of a formed habit after this one (0 if none); updated copy
        returned. A habit of duration d holds the state at 1 for d steps: the step it
        reaches 1 and ``d - 1`` more, whatever the action.
        rng : numpy.random.Generator
            Draws the random agents' states.

        Returns
        -------
        next_states, habit_left : numpy.ndarray

        Examples
        --------
        >>> import numpy as np
        >>> from policy.synthetic.agents import make_agents
        >>> agents = make_agents(3, random_state=0)
        >>> s = agents.start.copy()
        >>> nxt, left = agents.step(s, np.array([1, 1, 0]), np.zeros(3, int),
        ...                         np.random.default_rng(0))
        >>> bool(nxt[0] > s[0]), bool(nxt[1] == agents.start[1])
        (True, True)
        """
        c = self.config
        act = np.asarray(actions) == 1
        out = states.copy()
        left = habit_left.copy()
        if c.multiplicative_drop:
            dropped = states * (1 - self.drop)
        else:
            dropped = states - self.drop
        habit = self.types == "habit"
        holding = habit & (left > 0)
        grow = habit & ~holding & act
        fall = habit & ~holding & ~act
        out[grow] = np.minimum(1.0, (1 + self.gain[grow]) * states[grow])
        out[fall] = dropped[fall]
        out[holding] = 1.0
        left[holding] -= 1
        formed = grow & (out >= 1.0)
        left[formed] = self.duration[formed] - 1
        mot = self.types == "motivation"
        out[mot & act] = self.start[mot & act]
        out[mot & ~act] = dropped[mot & ~act]
        rnd = self.types == "random"
        out[rnd] = rng.random(int(rnd.sum()))
        return np.clip(out, 0.0, 1.0), left


def _noisy(rng: np.random.Generator, centre: float, width: float, n: int,
           symmetric: bool) -> np.ndarray:
    if symmetric:
        return centre + rng.uniform(-width, width, n)
    return centre + rng.uniform(0.0, width, n)


def make_agents(n_agents: int, config: SyntheticConfig | None = None,
                random_state: RandomState = 0) -> SyntheticAgents:
    """Draw ``n_agents`` agents, the three types in equal numbers (habit, motivation, random).

    Parameters
    ----------
    n_agents : int
        Number of agents (positive).
    config : SyntheticConfig, optional
        Parameters; default the training noise, ``SyntheticConfig.test()`` for test agents.
    random_state : int, numpy.random.Generator or None, default=0
        Seed.

    Returns
    -------
    SyntheticAgents

    Raises
    ------
    ValueError
        If ``n_agents`` is not a positive integer.

    Examples
    --------
    >>> from policy.synthetic.agents import make_agents
    >>> make_agents(6, random_state=0).types.tolist()
    ['habit', 'motivation', 'random', 'habit', 'motivation', 'random']
    """
    if isinstance(n_agents, bool) or not isinstance(n_agents, (int, np.integer)) or n_agents < 1:
        raise ValueError(f"n_agents must be a positive integer; got {n_agents!r}")
    c = config or SyntheticConfig()
    rng = np.random.default_rng(random_state)
    n = int(n_agents)
    types = np.array([AGENT_TYPES[i % 3] for i in range(n)])
    habit, mot = types == "habit", types == "motivation"
    start = rng.random(n)  # random agents: a first uniform state
    start[habit] = np.clip(_noisy(rng, c.habit_start, c.habit_start_noise, int(habit.sum()),
                                  c.symmetric_noise), 0, 1)
    start[mot] = 1 - rng.uniform(0, c.motivation_noise, int(mot.sum()))
    drop = np.full(n, np.nan)
    drop[habit] = _noisy(rng, c.habit_drop, c.habit_drop_noise, int(habit.sum()),
                         c.symmetric_noise)
    drop[mot] = _noisy(rng, c.motivation_drop, c.motivation_drop_noise, int(mot.sum()),
                       c.symmetric_noise)
    drop = np.where(np.isnan(drop), np.nan, np.maximum(drop, c.min_drop))
    gain = np.full(n, np.nan)
    gain[habit] = c.habit_gain + rng.uniform(0, c.habit_gain_noise, int(habit.sum()))
    lo, hi = c.habit_duration
    duration = np.where(habit, rng.integers(lo, hi + 1, n), 0)
    type_index = np.array([AGENT_TYPES.index(t) for t in types])
    if c.feature == "type":
        feature = np.eye(len(AGENT_TYPES))[type_index] + rng.normal(0, c.feature_noise,
                                                                     (n, len(AGENT_TYPES)))
    else:
        feature = (type_index + rng.normal(0, c.feature_noise, n))[:, None]
    return SyntheticAgents(types, start, drop, gain, duration, feature, c)


def feature_columns(config: SyntheticConfig | None = None) -> tuple[str, ...]:
    """Names of the noisy feature columns the agents of ``config`` carry.

    Examples
    --------
    >>> from policy.synthetic.agents import SyntheticConfig, feature_columns
    >>> feature_columns(), feature_columns(SyntheticConfig(feature="index"))
    (('feature_habit', 'feature_motivation', 'feature_random'), ('feature',))
    """
    c = config or SyntheticConfig()
    return FEATURES if c.feature == "type" else ("feature",)


def schedule_actions(n_agents: int, n_steps: int, rng: np.random.Generator,
                     times: tuple[int, int] = (6, 24),
                     every: tuple[int, int] = (1, 14)) -> np.ndarray:
    """Historical actions: act ``i ~ U{times}`` times every ``j ~ U{every}`` steps.

    The first act is at a uniformly drawn offset in ``[0, j)``; acts past the end are
    dropped (a 52-step trajectory cannot hold 24 acts 14 steps apart).
    """
    acts = np.zeros((n_agents, n_steps), dtype=np.int8)
    i = rng.integers(times[0], times[1] + 1, n_agents)
    j = rng.integers(every[0], every[1] + 1, n_agents)
    offset = rng.integers(0, j)
    for a in range(n_agents):
        t = offset[a] + j[a] * np.arange(i[a])
        acts[a, t[t < n_steps]] = 1
    return acts


def simulate_agents(agents: SyntheticAgents, n_steps: int = 52, actions: np.ndarray | None = None,
             random_state: RandomState = 0) -> Panel:
    """Trajectories of the agents under a historical schedule (or given actions).

    Parameters
    ----------
    agents : SyntheticAgents
        The population.
    n_steps : int, default=52
        Trajectory length (a year of weekly steps).
    actions : numpy.ndarray of int, shape (n_agents, n_steps), optional
        Actions to take; default the paper's simple schedules (act ``i ∈ [6, 24]`` times every
        ``j ∈ [1, 14]`` steps, drawn per agent).
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the schedules and the random agents.

    Returns
    -------
    Panel
        States, actions, and features ``type`` (true type, for evaluation) and the noisy
        feature columns a model may use (:func:`~policy.feature_columns`).

    Examples
    --------
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> p = simulate_agents(make_agents(30, random_state=1), random_state=2)
    >>> p.states.shape, p.features.columns.tolist()
    ((30, 52), ['type', 'feature_habit', 'feature_motivation', 'feature_random'])
    >>> bool(((p.states >= 0) & (p.states <= 1)).all())
    True
    """
    rng = np.random.default_rng(random_state)
    n = len(agents)
    if actions is None:
        actions = schedule_actions(n, n_steps, rng)
    actions = np.asarray(actions)
    if actions.shape != (n, n_steps):
        raise ValueError(f"actions must have shape ({n}, {n_steps}); got {actions.shape}")
    states = np.empty((n, n_steps))
    states[:, 0] = agents.start
    left = np.zeros(n, dtype=np.int64)
    for t in range(n_steps - 1):
        states[:, t + 1], left = agents.step(states[:, t], actions[:, t], left, rng)
    return Panel(states, actions, features=agents.features_frame(),
                 names={"arm": "arm", "time": "step", "state": "state", "action": "action"})
