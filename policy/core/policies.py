"""Scheduling policies behind one interface: TARI, Whittle, myopic and the simple baselines."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from sklearn.cluster import KMeans
from sklearn.preprocessing import StandardScaler

from forecast import NextStateForecaster, make_forecaster, start_windows
from markovtest import Panel, discretize, transition_counts
from policy.core._typing import PolicyName, TARICompare
from policy.core.budget import check_budget
from policy.core.exceptions import NonIndexableWarning
from policy.core.tari import select_top, tari_index
from policy.core.whittle import whittle_index

__all__ = [
    "ControlPolicy",
    "MyopicPolicy",
    "Policy",
    "RandomPolicy",
    "RoundRobinPolicy",
    "POLICY_NAMES",
    "TARIOraclePolicy",
    "TARIPolicy",
    "WhittlePolicy",
    "make_policy",
]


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
    >>> from policy.core.policies import acted_within
    >>> acted_within(np.array([[1, 0, 0], [0, 0, 1]]), np.array([2, 2]), 2).tolist()
    [True, False]
    """
    cols = np.asarray(last)[:, None] - 1 - np.arange(max(cooldown, 0))[None, :]
    rows = np.arange(len(actions))[:, None]
    return ((cols >= 0) & (actions[rows, np.clip(cols, 0, None)] == 1)).any(axis=1)


def _cooldown_eligible(panel: Panel, cooldown: int) -> np.ndarray | None:
    """Arms not acted on within the last ``cooldown`` steps (None when there is no cool-down)."""
    if cooldown <= 0 or panel.actions is None:
        return None
    return ~acted_within(panel.actions, np.full(panel.n_arms, panel.n_steps - 1), cooldown)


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
                          _cooldown_eligible(panel, self.cooldown))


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
        return select_top(gain, budget, rng, _cooldown_eligible(panel, self.cooldown))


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


class WhittlePolicy(Policy):
    """The two-stage Whittle baseline: estimate transitions per cluster of arms, then plan.

    1. Discretise the states: binary at ``threshold`` (``bins=None``) or ``bins`` equal
       bins of [0, 1]; the reward of a bin is the share of its training observations at or
       above the threshold.
    2. With ``order = h``, the state is the last h symbols (``bins^h`` states, a shift
       register); transitions come from :func:`markovtest.transition_counts` of order h
       with the current action, per cluster of arms.
    3. Arms are clustered by k-means on their standardised ``features`` (one cluster
       without features); a new arm goes to the nearest centroid.
    4. Unseen (context, action) pairs of a cluster are filled by the pooled estimate of all
       arms: ``p = (N_cluster + alpha p_pool) / (N_cluster_total + alpha)``, with
       ``p_pool`` additively smoothed (uniform if never seen at all).
    5. Whittle indices per cluster by :func:`policy.whittle_index` (exact); each step the
       arms with the largest index of their current state are acted on, ties at random.
       Non-indexable clusters are reported by a
       :class:`~policy.core.exceptions.NonIndexableWarning` at ``fit`` and in ``nonindexable_``;
       their arms are ranked by the sweep's values.

    Parameters
    ----------
    threshold : float, default=0.25
    bins : int, optional
    order : int, default=1
    features : tuple of str, default=()
    n_clusters : int, default=3
    discount : float, default=0.95
    alpha : float, default=1.0
    cooldown : int, default=0
    random_state : int, default=0
        Seed of k-means.

    Examples
    --------
    >>> import numpy as np
    >>> from policy import FEATURES, WhittlePolicy, make_agents, simulate_agents
    >>> hist = simulate_agents(make_agents(300, random_state=0), random_state=0)
    >>> pol = WhittlePolicy(features=FEATURES).fit(hist)
    >>> pol.indices_.shape            # 3 clusters x 2 states
    (3, 2)
    >>> now = simulate_agents(make_agents(9, random_state=1), n_steps=10, random_state=1)
    >>> len(pol.choose(now, budget=2, rng=np.random.default_rng(0)))
    2
    """

    name = "Whittle"

    def __init__(self, threshold: float = 0.25, bins: int | None = None, order: int = 1,
                 features: tuple[str, ...] = (), n_clusters: int = 3, discount: float = 0.95,
                 alpha: float = 1.0, cooldown: int = 0, random_state: int = 0) -> None:
        self.threshold = threshold
        self.bins = bins
        self.order = order
        self.features = features
        self.n_clusters = n_clusters
        self.discount = discount
        self.alpha = alpha
        self.cooldown = cooldown
        self.random_state = random_state

    def _symbols(self, panel: Panel) -> Panel:
        if self.bins is None:
            return discretize(panel, threshold=self.threshold)
        return discretize(panel, bins=self.bins, value_range=(0.0, 1.0))

    def _features(self, panel: Panel) -> np.ndarray:
        if not self.features:
            return np.zeros((panel.n_arms, 1))
        if panel.features is None or any(f not in panel.features for f in self.features):
            raise ValueError(f"the panel lacks the feature column(s) {self.features!r}")
        return panel.features[list(self.features)].to_numpy(dtype=float)

    def fit(self, data: Panel) -> WhittlePolicy:
        """Estimate transitions and rewards per cluster and compute the indices."""
        sym = self._symbols(data)
        k = len(sym.categories or ())
        h = self.order
        codes, _ = sym.symbols()
        obs = ~np.isnan(data.states)
        engaged = data.states >= self.threshold
        reward = np.array([engaged[obs & (codes == b)].mean() if (obs & (codes == b)).any()
                           else (b + 0.5) / k for b in range(k)])
        X = self._features(data)
        n_clusters = min(self.n_clusters, data.n_arms) if self.features else 1
        self.scaler_ = StandardScaler().fit(X)
        self.kmeans_ = KMeans(n_clusters=n_clusters, n_init=10,
                              random_state=self.random_state).fit(self.scaler_.transform(X))
        labels = self.kmeans_.labels_
        n_states = k**h

        def dense(panel: Panel) -> np.ndarray:
            c = transition_counts(panel, order=h, action_context="current")
            N = np.zeros((2, n_states, k))
            N[c.contexts % 2, c.contexts // 2] = c.counts
            return N

        pooled = dense(sym)
        p_pool = (pooled + 1.0 / k) / (pooled.sum(axis=2, keepdims=True) + 1.0)
        nxt = (np.arange(n_states)[:, None] * k + np.arange(k)[None, :]) % n_states
        P = np.zeros((n_clusters, 2, n_states, n_states))
        for c in range(n_clusters):
            rows = np.flatnonzero(labels == c)
            N = dense(sym.subset(rows)) if rows.size else np.zeros_like(pooled)
            p = (N + self.alpha * p_pool) / (N.sum(axis=2, keepdims=True) + self.alpha)
            for a in range(2):
                for x in range(k):
                    np.add.at(P[c, a], (np.arange(n_states), nxt[:, x]), p[a, :, x])
        R = reward[np.arange(n_states) % k]
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", NonIndexableWarning)
            res = whittle_index(P, R, discount=self.discount)
        self.indices_ = res.indices
        self.nonindexable_ = np.flatnonzero(~np.asarray(res.indexable))
        if caught:
            warnings.warn(
                f"{len(self.nonindexable_)} of {n_clusters} cluster(s) are not indexable "
                f"(clusters {self.nonindexable_.tolist()}); their arms are ranked by the "
                "sweep's values", NonIndexableWarning, stacklevel=2)
        self.transitions_, self.rewards_ = P, R
        self.n_symbols_ = k
        return self

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """The ``budget`` arms with the largest Whittle index of their current state."""
        check_budget(budget, panel.n_arms)
        codes, _ = self._symbols(panel).symbols()
        h, k = self.order, self.n_symbols_
        last = panel.n_steps - 1 - np.argmax((codes >= 0)[:, ::-1], axis=1)
        state = np.zeros(panel.n_arms, dtype=np.int64)
        for j in range(h):
            col = np.clip(last - j, 0, None)
            digit = codes[np.arange(panel.n_arms), col]
            if (digit < 0).any() or (last - j < 0).any():
                raise ValueError(f"arms need {h} observed states for the Whittle state")
            state += digit * k**j
        cluster = self.kmeans_.predict(self.scaler_.transform(self._features(panel)))
        idx = self.indices_[cluster, state]
        idx = np.where(np.isnan(idx), -np.inf, idx)
        return select_top(idx, budget, rng, _cooldown_eligible(panel, self.cooldown))


class TARIOraclePolicy(Policy):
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
    >>> from policy.core.policies import TARIOraclePolicy
    >>> agents = make_agents(3, random_state=0)
    >>> pol = TARIOraclePolicy(horizon=20)
    >>> pol.bind(agents, np.zeros(3, dtype=int))
    >>> res = pol.index(np.array([0.3, 0.3, 0.5]))    # habit, motivation, random
    >>> res.u.tolist(), res.v.tolist()
    ([4, 11, 21], [1, 1, 21])
    """

    name = "TARI-oracle"
    uses_simulator = True

    def __init__(self, threshold: float = 0.25, horizon: int = 52,
                 compare: TARICompare = "ratio") -> None:
        self.threshold = threshold
        self.horizon = horizon
        self.compare = _check_compare(compare)

    def bind(self, agents: Any, habit_left: np.ndarray) -> None:
        """Give the policy the true agents and their hidden habit counters for this step."""
        self.agents_ = agents
        self.habit_left_ = np.asarray(habit_left)

    def index(self, states: np.ndarray) -> Any:
        """The true TARI index (u, v as in :func:`policy.tari_index`) from current states."""
        from policy.core.tari import TARIIndex

        if not hasattr(self, "agents_"):
            raise ValueError("TARI-oracle needs the true simulator: run it with "
                             "policy.simulate (it binds the agents every step)")
        agents, H = self.agents_, self.horizon
        n = len(agents)
        rnd = agents.types == "random"
        stopped = {}
        for plan in ("once", "never"):
            s = np.where(rnd, 0.5, np.asarray(states, dtype=float))
            left = self.habit_left_.copy()
            out = np.full(n, H + 1, dtype=np.int64)
            alive = np.ones(n, dtype=bool)
            dummy = np.random.default_rng(0)   # random agents' draws are replaced by 0.5
            for j in range(H):
                act = np.full(n, int(plan == "once" and j == 0), dtype=np.int8)
                s, left = agents.step(s, act, left, dummy)
                s = np.where(rnd, 0.5, s)
                below = alive & (s < self.threshold)
                out[below] = j + 1
                alive &= ~below
                if not alive.any():
                    break
            stopped[plan] = out
        u, v = stopped["once"], stopped["never"]
        return TARIIndex(u / v, u, v, np.arange(n))

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        """The ``budget`` arms with the largest true TARI index."""
        check_budget(budget, panel.n_arms)
        return select_top(_score(self.index(panel.states[:, -1]), self.compare), budget, rng)


#: Names :func:`make_policy` knows.
POLICY_NAMES = ("tari", "tari-oracle", "whittle", "myopic", "round-robin", "random", "control")


def check_seed(value: Any, name: str = "random_state") -> int:
    """An integer seed from an int or a ``numpy.random.Generator``, or a clear error.

    Runs derive one stream each from the seed; a Generator gives the seed by drawing it
    (so it advances), which keeps the runs reproducible from the Generator's own seed.

    Examples
    --------
    >>> import numpy as np
    >>> from policy.core.policies import check_seed
    >>> check_seed(3)
    3
    >>> check_seed(np.random.default_rng(0)) == check_seed(np.random.default_rng(0))
    True
    """
    if isinstance(value, np.random.Generator):
        return int(value.integers(2**63 - 1))
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise TypeError(f"{name} must be a non-negative integer seed or a "
                        f"numpy.random.Generator (each run draws its own stream from it); "
                        f"got {type(value).__name__} {value!r}")
    return int(value)


def make_policy(name: PolicyName | str, forecaster: Any = "knn", *, history: int = 7,
                features: tuple[str, ...] = (), threshold: float = 0.25, horizon: int = 52,
                bins: int | None = None, whittle_order: int = 1, cooldown: int = 0,
                random_state: int = 0) -> Policy:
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
    random_state : int, default=0
        Seed of the gbm model and of the Whittle k-means.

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
