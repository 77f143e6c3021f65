"""TARI: the Time-series Arm Ranking Index (Algorithm 1 of the paper), batched over arms."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from forecast import NextStateForecaster, StartWindows
from markovtest import Panel
from policy.core.budget import check_budget
from policy.core.plans import PlanSet, plan_values

__all__ = ["TARIIndex", "select_top", "tari_index"]


@dataclass(frozen=True)
class TARIIndex:
    """TARI indices of a batch of arms.

    Attributes
    ----------
    index : numpy.ndarray, shape (n_arms,)
        ``u / v``.
    u : numpy.ndarray of int
        Steps until the forecast falls below the threshold if we act now and never again
        (``horizon + 1`` if it never does within the horizon).
    v : numpy.ndarray of int
        The same if we never act.
    arms : numpy.ndarray
        Arm identifiers.

    Examples
    --------
    See :func:`tari_index`.
    """

    index: np.ndarray
    u: np.ndarray
    v: np.ndarray
    arms: np.ndarray

    def to_frame(self) -> pd.DataFrame:
        """One row per arm, in the arms' order: ``u``, ``v`` and ``index``.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``arm``.

        Examples
        --------
        >>> import numpy as np
        >>> from policy import TARIIndex
        >>> res = TARIIndex(np.array([1.5, 0.5]), np.array([6, 2]), np.array([4, 4]),
        ...                 np.array(["a", "b"]))
        >>> res.to_frame()
             u  v  index
        arm
        a    6  4    1.5
        b    2  4    0.5
        """
        return pd.DataFrame({"u": self.u, "v": self.v, "index": self.index},
                            index=pd.Index(self.arms, name="arm"))

    def summary(self, max_rows: int = 10) -> str:
        """A printable report: the arms ranked by index, best first (ties in the arms' order).

        Parameters
        ----------
        max_rows : int, default=10
            Arms shown; the rest are counted.

        Returns
        -------
        str

        Examples
        --------
        >>> import numpy as np
        >>> from policy import TARIIndex
        >>> res = TARIIndex(np.array([1.5, 0.5, 1.0]), np.array([6, 2, 3]),
        ...                 np.array([4, 4, 3]), np.array(["a", "b", "c"]))
        >>> print(res.summary(max_rows=2))
        TARI index of 3 arms (u: steps engaged if acted on now, v: if never; index u / v)
        highest first:
             u  v  index
        arm
        a    6  4    1.5
        c    3  3    1.0
        ... and 1 more arm(s)
        """
        ranked = self.to_frame().sort_values("index", ascending=False, kind="stable")
        lines = [f"TARI index of {len(ranked)} arms (u: steps engaged if acted on now, v: if "
                 "never; index u / v)", "highest first:",
                 ranked.head(max_rows).round(4).to_string()]
        if len(ranked) > max_rows:
            lines.append(f"... and {len(ranked) - max_rows} more arm(s)")
        return "\n".join(lines)


def tari_index(forecaster: NextStateForecaster, data: Panel | StartWindows,
               threshold: float = 0.25, horizon: int = 52) -> TARIIndex:
    """TARI index of every arm: steps engaged if called once now, over steps if never called.

    Algorithm 1 of the paper for all arms at once: one batched rollout of the two plans
    (act now then never; never; :func:`policy.core.plans.plan_values`), each arm leaving
    the batch at its first forecast below ``threshold``.
    ``u`` and ``v`` start at 1 and stop at ``horizon + 1``, as in the algorithm.

    Parameters
    ----------
    forecaster : NextStateForecaster
        A fitted next-state forecaster.
    data : markovtest.Panel or forecast.StartWindows
        Each arm's trajectory up to now (or the windows its forecasts start from).
    threshold : float, default=0.25
        Engagement threshold s*.
    horizon : int, default=52
        Forecast at most this far (H).

    Returns
    -------
    TARIIndex

    Raises
    ------
    ValueError
        If an arm's history is too short, or the threshold is not in [0, 1].

    Examples
    --------
    >>> from forecast import KNNForecaster
    >>> from policy import FEATURES, make_agents, simulate_agents, tari_index
    >>> train = simulate_agents(make_agents(300, random_state=0), random_state=0)
    >>> f = KNNForecaster(history=7, features=FEATURES).fit(train)
    >>> now = simulate_agents(make_agents(6, random_state=1), n_steps=10, random_state=1)
    >>> res = tari_index(f, now, threshold=0.25, horizon=20)
    >>> res.u.tolist(), res.v.tolist()
    ([21, 18, 4, 21, 12, 21], [16, 6, 21, 21, 10, 21])
    """
    # one batch of both plans (never, act once now), each arm leaving at its first fall
    values = plan_values(forecaster, data, PlanSet(), threshold, horizon, "passage")
    u, v = values[:, 1], values[:, 0]
    return TARIIndex(u / v, u, v, np.asarray(data.arms))


def select_top(index: np.ndarray, budget: int, rng: np.random.Generator,
               eligible: np.ndarray | None = None) -> np.ndarray:
    """Positions of the ``budget`` largest indices, ties broken at random.

    Parameters
    ----------
    index : numpy.ndarray, shape (n_arms,)
    budget : int
        Number of arms to act on (at most the number of eligible arms).
    rng : numpy.random.Generator
        Breaks ties.
    eligible : numpy.ndarray of bool, optional
        Arms that may be chosen (e.g. outside a cool-down); others never are.

    Returns
    -------
    numpy.ndarray of int
        Chosen positions, best first.

    Raises
    ------
    ValueError
        If the budget is negative or larger than the number of arms.

    Examples
    --------
    >>> import numpy as np
    >>> from policy.core.tari import select_top
    >>> select_top(np.array([1.0, 3.0, 2.0, 3.0]), 2, np.random.default_rng(0)).tolist()
    [1, 3]
    """
    n = len(index)
    check_budget(budget, n)
    order = rng.permutation(n)
    score = np.asarray(index, dtype=float)[order]
    if eligible is not None:
        score = np.where(np.asarray(eligible)[order], score, -np.inf)
    ranked = order[np.argsort(-score, kind="stable")]
    if eligible is not None:
        ranked = ranked[np.asarray(eligible)[ranked]]
    return ranked[:budget]

