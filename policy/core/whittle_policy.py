"""The two-stage Whittle baseline: transitions estimated per cluster of arms, exact indices."""

from __future__ import annotations

import warnings

import numpy as np
from sklearn.cluster import KMeans
from sklearn.preprocessing import StandardScaler

from markovtest import Panel, discretize, transition_counts
from markovtest.seeds import RandomState, as_seed
from policy.core._typing import WhittleReward, WhittleUnseen
from policy.core.base import Policy, cooldown_eligible
from policy.core.budget import check_budget
from policy.core.exceptions import NonIndexableWarning
from policy.core.tari import select_top
from policy.core.whittle import whittle_index

__all__ = ["WHITTLE_REWARDS", "WHITTLE_UNSEEN", "WhittlePolicy"]

#: The rewards of a bin :class:`WhittlePolicy` knows (its ``reward``).
WHITTLE_REWARDS = ("share", "centre", "lower", "indicator")
#: How :class:`WhittlePolicy` fills unseen transitions (its ``unseen``).
WHITTLE_UNSEEN = ("pooled", "uniform", "stay")


class WhittlePolicy(Policy):
    """The two-stage Whittle baseline: estimate transitions per cluster of arms, then plan.

    1. Discretise the states: binary at ``threshold`` (``bins=None``) or ``bins`` equal
       bins of [0, 1]; the reward of a bin is set by ``reward`` (default the share of its
       training observations at or above the threshold).
    2. With ``order = h``, the state is the last h symbols (``bins^h`` states, a shift
       register); transitions come from :func:`markovtest.transition_counts` of order h
       with the current action, per cluster of arms.
    3. Arms are clustered by k-means on their standardised ``features`` (one cluster
       without features); a new arm goes to the nearest centroid.
    4. Each cluster's counts are shrunk toward a prior row ``q`` set by ``unseen``:
       ``p = (N_cluster + alpha q) / (N_cluster_total + alpha)``, so an unseen (context,
       action) pair of a cluster gets ``q`` itself. By default ``q`` is the pooled
       estimate of all arms, ``p_pool = (N_pool + 1/k) / (N_pool_total + 1)`` with k
       symbols (uniform if never seen at all).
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
        Weight of the prior row ``q`` in step 4 (pseudo-transitions).
    reward : {"share", "centre", "lower", "indicator"}, default="share"
        The reward of a bin (of the state's last symbol): ``"share"`` the share of the
        bin's training observations at or above ``threshold`` (the bin's centre when it
        has none); ``"centre"`` the bin's centre and ``"lower"`` its lower edge, on the
        state scale; ``"indicator"`` 1 when the bin's centre is at or above
        ``threshold``, else 0. The binary bins are [0, threshold) and [threshold, 1].
    unseen : {"pooled", "uniform", "stay"}, default="pooled"
        The prior row ``q`` of step 4, which fills unseen transitions: ``"pooled"`` the
        estimate pooled over all arms (clusters), ``"uniform"`` ``1/k`` for every next
        symbol, ``"stay"`` all its mass on the current (last) symbol.
    cooldown : int, default=0
    random_state : int, numpy.random.Generator or None, default=0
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
    >>> WhittlePolicy(bins=5, reward="centre", unseen="uniform").fit(hist).rewards_.round(2)
    array([0.1, 0.3, 0.5, 0.7, 0.9])
    """

    name = "Whittle"

    def __init__(self, threshold: float = 0.25, bins: int | None = None, order: int = 1,
                 features: tuple[str, ...] = (), n_clusters: int = 3, discount: float = 0.95,
                 alpha: float = 1.0, cooldown: int = 0, random_state: RandomState = 0,
                 reward: WhittleReward = "share", unseen: WhittleUnseen = "pooled") -> None:
        self.threshold = threshold
        self.bins = bins
        self.order = order
        self.features = features
        self.n_clusters = n_clusters
        self.discount = discount
        self.alpha = alpha
        self.cooldown = cooldown
        self.random_state = random_state
        self.reward = reward
        self.unseen = unseen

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
        for name, value, allowed in (("reward", self.reward, WHITTLE_REWARDS),
                                     ("unseen", self.unseen, WHITTLE_UNSEEN)):
            if value not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}; "
                                 f"got {value!r}")
        sym = self._symbols(data)
        k = len(sym.categories or ())
        h = self.order
        reward = self._bin_rewards(data, sym, k)
        X = self._features(data)
        n_clusters = min(self.n_clusters, data.n_arms) if self.features else 1
        self.scaler_ = StandardScaler().fit(X)
        self.kmeans_ = KMeans(n_clusters=n_clusters, n_init=10,
                              random_state=as_seed(self.random_state)
                              ).fit(self.scaler_.transform(X))
        labels = self.kmeans_.labels_
        n_states = k**h

        def dense(panel: Panel) -> np.ndarray:
            c = transition_counts(panel, order=h, action_context="current")
            N = np.zeros((2, n_states, k))
            N[c.contexts % 2, c.contexts // 2] = c.counts
            return N

        pooled = dense(sym)
        prior = self._prior(pooled, n_states, k)
        nxt = (np.arange(n_states)[:, None] * k + np.arange(k)[None, :]) % n_states
        P = np.zeros((n_clusters, 2, n_states, n_states))
        for c in range(n_clusters):
            rows = np.flatnonzero(labels == c)
            N = dense(sym.subset(rows)) if rows.size else np.zeros_like(pooled)
            p = (N + self.alpha * prior) / (N.sum(axis=2, keepdims=True) + self.alpha)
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

    def _bin_rewards(self, data: Panel, sym: Panel, k: int) -> np.ndarray:
        """The reward of each of the k bins, as ``reward`` says (see the class docstring)."""
        edges = (np.array([0.0, self.threshold, 1.0]) if self.bins is None
                 else np.linspace(0.0, 1.0, k + 1))
        centre = (edges[:-1] + edges[1:]) / 2
        if self.reward == "centre":
            return centre
        if self.reward == "lower":
            return edges[:-1].copy()
        if self.reward == "indicator":
            return (centre >= self.threshold).astype(float)
        codes, _ = sym.symbols()
        obs = ~np.isnan(data.states)
        engaged = data.states >= self.threshold
        return np.array([engaged[obs & (codes == b)].mean() if (obs & (codes == b)).any()
                         else centre[b] for b in range(k)])

    def _prior(self, pooled: np.ndarray, n_states: int, k: int) -> np.ndarray:
        """The prior row ``q`` of every (action, state), shape (2, n_states, k)."""
        if self.unseen == "uniform":
            return np.full(pooled.shape, 1.0 / k)
        if self.unseen == "stay":
            return np.broadcast_to(np.eye(k)[np.arange(n_states) % k], pooled.shape).copy()
        return (pooled + 1.0 / k) / (pooled.sum(axis=2, keepdims=True) + 1.0)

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
        return select_top(idx, budget, rng, cooldown_eligible(panel, self.cooldown))
