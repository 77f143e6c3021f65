"""Plans of repeat calls and the indices made from their values (shared by the forecast
version and the true-simulator version of TARI's index).

A plan ``(d, m)`` waits ``d`` steps, then calls ``m`` times, ``gap`` steps apart (``gap =
cooldown + 1``), then never again; ``(0, 0)`` is "never" (TARI's v) and ``(0, 1)`` "act
once now" (TARI's u). ``E_p``, the value of plan ``p`` to an arm over the horizon ``H``,
is read one of two ways: ``"passage"``, the steps until the arm's state first falls below
the threshold (``H + 1`` if it does not; TARI's u and v), or ``"engaged"``, the number of
the ``H`` steps at which it is at or above the threshold (an arm that has fallen can be
revived and count again). The index forms turn the values of every plan into one number
per arm; the policy calls the arms with the largest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from sklearn.utils.validation import check_is_fitted

from forecast import NextStateForecaster, StartWindows, rollout, start_windows
from forecast.rollout import check_horizon
from markovtest import Panel

__all__ = ["PLAN_FORMS", "PLAN_VALUES", "PlanSet", "check_value", "oracle_plan_values",
           "plan_index", "plan_values", "price_index"]

#: The index forms of :func:`plan_index`.
PLAN_FORMS = ("once", "gain", "repeat", "wait", "price", "strict-price")
#: The readings of a plan's value.
PLAN_VALUES = ("passage", "engaged")


def _check_count(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")
    return int(value)


@dataclass(frozen=True)
class PlanSet:
    """The plans ``(d, m)``: never, and every wait ``d <= max_wait`` then ``m <= max_calls``
    calls ``gap`` steps apart.

    Attributes
    ----------
    max_wait : int, default=0
        Longest wait D before the first call.
    max_calls : int, default=1
        Most calls M in a plan.
    gap : int, default=1
        Steps between a plan's calls (``cooldown + 1``: 1 calls on consecutive steps).

    Examples
    --------
    >>> from policy.core.plans import PlanSet
    >>> plans = PlanSet(max_wait=1, max_calls=2)
    >>> plans.waits.tolist(), plans.calls.tolist()
    ([0, 0, 0, 1, 1], [0, 1, 2, 1, 2])
    >>> plans.actions(4).astype(int).tolist()
    [[0, 0, 0, 0], [1, 0, 0, 0], [1, 1, 0, 0], [0, 1, 0, 0], [0, 1, 1, 0]]
    """

    max_wait: int = 0
    max_calls: int = 1
    gap: int = 1

    def __post_init__(self) -> None:
        _check_count("max_wait", self.max_wait, 0)
        _check_count("max_calls", self.max_calls, 1)
        _check_count("gap", self.gap, 1)

    @property
    def waits(self) -> np.ndarray:
        """Each plan's wait ``d`` (plan 0 is never)."""
        d = np.repeat(np.arange(self.max_wait + 1), self.max_calls)
        return np.concatenate([[0], d])

    @property
    def calls(self) -> np.ndarray:
        """Each plan's number of calls ``m``."""
        m = np.tile(np.arange(1, self.max_calls + 1), self.max_wait + 1)
        return np.concatenate([[0], m])

    def __len__(self) -> int:
        return 1 + (self.max_wait + 1) * self.max_calls

    def actions(self, horizon: int) -> np.ndarray:
        """The plans' actions over ``horizon`` steps, shape (n_plans, horizon), 0 or 1.

        Calls that fall past the horizon are not made.
        """
        out = np.zeros((len(self), horizon))
        for p, (d, m) in enumerate(zip(self.waits, self.calls, strict=True)):
            t = d + self.gap * np.arange(m)
            out[p, t[t < horizon]] = 1
        return out


def price_index(values: np.ndarray, waits: np.ndarray, calls: np.ndarray) -> np.ndarray:
    """The largest price per call at which a plan that calls now is still among the best.

    For each arm, ``max over plans calling now of (E_p - price * m_p)`` against the same
    over the plans that do not call now (never, or a first call later); the index is the
    largest ``price`` at which the first is at least the second (``-inf`` if it never is),
    the Whittle index's definition on the plans' values. Computed exactly: it is where two
    plans' lines ``E_p - price * m_p`` cross, so every crossing is tried.

    Parameters
    ----------
    values : numpy.ndarray, shape (n_arms, n_plans)
        ``E_p`` of every arm and plan.
    waits, calls : numpy.ndarray of int, shape (n_plans,)
        Each plan's ``d`` and ``m``; at least one plan calls now and one does not.

    Returns
    -------
    numpy.ndarray, shape (n_arms,)

    Examples
    --------
    >>> import numpy as np
    >>> from policy.core.plans import price_index
    >>> # never: 3 steps; call once now: 5; call twice now: 9
    >>> price_index(np.array([[3.0, 5.0, 9.0]]), np.array([0, 0, 0]), np.array([0, 1, 2])).tolist()
    [3.0]
    """
    E = np.asarray(values, dtype=float)
    now = (np.asarray(waits) == 0) & (np.asarray(calls) > 0)
    if not now.any() or now.all():
        raise ValueError("the plans must include some that call now and some that do not")
    m = np.asarray(calls, dtype=float)

    def margin(price: np.ndarray) -> np.ndarray:
        net = E - price[:, None] * m[None, :]
        return net[:, now].max(axis=1) - net[:, ~now].max(axis=1)

    best = np.full(len(E), -np.inf)
    for a in np.flatnonzero(now):
        for b in np.flatnonzero(~now):
            if m[a] == m[b]:
                continue
            price = (E[:, a] - E[:, b]) / (m[a] - m[b])
            ok = margin(price) >= -1e-9 * np.maximum(1.0, np.abs(price))
            best = np.where(ok & (price > best), price, best)
    return best


def plan_index(values: np.ndarray, plans: PlanSet, form: str) -> np.ndarray:
    """One index per arm from the values of every plan.

    Parameters
    ----------
    values : numpy.ndarray, shape (n_arms, len(plans))
        ``E_p`` of every arm and plan, in the order of ``plans``.
    plans : PlanSet
    form : {"once", "gain", "repeat", "wait", "price", "strict-price"}
        ``"once"``: ``E_(0,1) / E_never``, TARI's u / v (Equation 2; the ``"passage"``
        values, which are at least 1); ``"gain"``: ``E_(0,1) - E_never``; ``"repeat"``:
        the best gain per call of a run of calls starting now, ``max_m (E_(0,m) -
        E_never) / m``; ``"wait"``: that gain starting now less the best of it starting
        later (``d = 1..D``); ``"strict-price"``: :func:`price_index`; ``"price"``: the
        same where it is positive, and after those the arms whose best plan at every
        positive price does not call now (better called later, or never), ordered by the
        gain of one call now, ``-1 / (1 + max(E_(0,1) - E_never, 0))`` in [-1, 0) (with a
        budget to spend this step, a call on such an arm still beats a call that changes
        nothing).

    Returns
    -------
    numpy.ndarray, shape (n_arms,)

    Raises
    ------
    ValueError
        If the form is unknown or the values do not fit the plans.

    Examples
    --------
    >>> import numpy as np
    >>> from policy.core.plans import PlanSet, plan_index
    >>> E = np.array([[3.0, 5.0, 9.0], [3.0, 6.0, 7.0]])   # never, once, twice
    >>> plans = PlanSet(max_calls=2)
    >>> plan_index(E, plans, "once").round(2).tolist(), plan_index(E, plans, "repeat").tolist()
    ([1.67, 2.0], [3.0, 3.0])
    """
    E = np.asarray(values, dtype=float)
    if E.ndim != 2 or E.shape[1] != len(plans):
        raise ValueError(f"values must have shape (n_arms, {len(plans)}); got {E.shape}")
    if form not in PLAN_FORMS:
        raise ValueError(f"form must be one of {', '.join(PLAN_FORMS)}; got {form!r}")
    d, m = plans.waits, plans.calls
    if form == "once":
        return E[:, 1] / E[:, 0]
    if form == "gain":
        return E[:, 1] - E[:, 0]
    if form in ("price", "strict-price"):
        price = price_index(E, d, m)
        if form == "strict-price":
            return price
        # calling now is not in the best plan at any positive price: after every arm whose
        # is, ordered by the gain of one call now, in [-1, 0)
        return np.where(price > 0, price, -1.0 / (1.0 + np.maximum(E[:, 1] - E[:, 0], 0)))
    per_call = (E[:, 1:] - E[:, :1]) / m[None, 1:]
    start = per_call.reshape(len(E), plans.max_wait + 1, plans.max_calls).max(axis=2)
    if form == "repeat":
        return start[:, 0]
    if plans.max_wait == 0:
        raise ValueError("form 'wait' needs plans with max_wait >= 1")
    return start[:, 0] - start[:, 1:].max(axis=1)


def check_value(value: str) -> str:
    """A plan value's reading must be one of ``PLAN_VALUES`` ("passage", "engaged").

    Examples
    --------
    >>> from policy.core.plans import check_value
    >>> check_value("engaged")
    'engaged'
    """
    if value not in PLAN_VALUES:
        raise ValueError(f"value must be 'passage' or 'engaged'; got {value!r}")
    return value


#: Arms rolled out at once for the "engaged" values (their paths are kept, plans x horizon).
CHUNK = 1 << 15


def plan_values(forecaster: NextStateForecaster, data: Panel | StartWindows, plans: PlanSet,
                threshold: float = 0.25, horizon: int = 52,
                value: str = "passage") -> np.ndarray:
    """``E_p`` of every arm and plan from the forecaster: one batched rollout of all plans.

    Every arm's window is repeated once per plan, each copy rolled out under its plan's
    actions (:func:`forecast.rollout`, compiled for every bundled forecaster kind). With
    ``"passage"`` a copy leaves the batch at its first forecast below ``threshold``; with
    ``"engaged"`` every path runs the whole horizon (arms go in blocks of ``CHUNK``
    to bound the paths' memory).

    Parameters
    ----------
    forecaster : NextStateForecaster
        A fitted next-state forecaster.
    data : markovtest.Panel or forecast.StartWindows
        Each arm's trajectory up to now (or the windows its forecasts start from).
    plans : PlanSet
    threshold : float, default=0.25
    horizon : int, default=52
    value : {"passage", "engaged"}, default="passage"

    Returns
    -------
    numpy.ndarray of int, shape (n_arms, len(plans))

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from policy import SyntheticConfig, make_agents, simulate_agents
    >>> from policy.core.plans import PlanSet, plan_values
    >>> train = simulate_agents(make_agents(90, random_state=0), random_state=0)
    >>> f = ARXForecaster().fit(train)
    >>> now = simulate_agents(make_agents(6, SyntheticConfig.test(), random_state=1), n_steps=10,
    ...                       random_state=1)
    >>> plan_values(f, now, PlanSet(max_calls=2), horizon=20, value="engaged")[:2].tolist()
    [[0, 12, 20], [4, 20, 20]]
    >>> plan_values(f, now, PlanSet(max_calls=2), horizon=20)[:2].tolist()  # TARI's v, u first
    [[1, 7, 21], [5, 21, 21]]
    """
    if not 0 <= threshold <= 1:
        raise ValueError(f"threshold must be in [0, 1]; got {threshold!r}")
    check_value(value)
    horizon = check_horizon(horizon)
    check_is_fitted(forecaster, "layout_")
    hist = start_windows(forecaster, data) if isinstance(data, Panel) else data
    n, P = len(hist.states), len(plans)
    acts = plans.actions(horizon)
    out = np.empty((n, P), dtype=np.int64)
    step = n if value == "passage" else max(1, CHUNK // P)
    for lo in range(0, max(n, 1), step):
        rows = np.arange(lo, min(n, lo + step))
        rep = np.tile(rows, P)         # plan p's copies are rows p*len(rows) ...
        batch = StartWindows(
            hist.states[rep], hist.actions[rep],
            None if hist.features is None else hist.features[rep], hist.step[rep],
            np.asarray(hist.arms)[rep])
        plan = np.repeat(acts, len(rows), axis=0)
        if value == "passage":
            res = rollout(forecaster, batch, plan, horizon=horizon, stop_below=threshold,
                          keep_paths=False)
            got = res.stopped_at
        else:
            res = rollout(forecaster, batch, plan, horizon=horizon)
            got = (res.paths >= threshold).sum(axis=1)
        out[rows] = got.reshape(P, len(rows)).T
    return out


def oracle_plan_values(agents: Any, habit_left: np.ndarray, states: np.ndarray,
                       plans: PlanSet, threshold: float = 0.25, horizon: int = 52,
                       value: str = "passage") -> np.ndarray:
    """``E_p`` of every arm and plan on the true simulator (the hidden habit counters known).

    Each plan is stepped with the agents' own dynamics (``agents.step``) from the current
    states; random agents are forecast at their mean 0.5, as
    :class:`policy.TARIOraclePolicy` does.

    Parameters
    ----------
    agents : policy.SyntheticAgents
        The true agents.
    habit_left : numpy.ndarray of int, shape (n_arms,)
        Their hidden habit counters now.
    states : numpy.ndarray, shape (n_arms,)
        Their current states.
    plans : PlanSet
    threshold, horizon, value
        As for :func:`plan_values`.

    Returns
    -------
    numpy.ndarray of int, shape (n_arms, len(plans))

    Examples
    --------
    >>> import numpy as np
    >>> from policy import make_agents
    >>> from policy.core.plans import PlanSet, oracle_plan_values
    >>> agents = make_agents(3, random_state=0)       # habit, motivation, random
    >>> oracle_plan_values(agents, np.zeros(3, int), np.array([0.3, 0.3, 0.5]),
    ...                    PlanSet(max_calls=2), horizon=20, value="engaged").tolist()
    [[0, 3, 7], [0, 10, 11], [20, 20, 20]]
    """
    check_value(value)
    horizon = check_horizon(horizon)
    n, P = len(agents), len(plans)
    rep = np.tile(np.arange(n), P)
    tiled = agents.take(rep)
    rnd = tiled.types == "random"
    acts = np.repeat(plans.actions(horizon), n, axis=0).astype(np.int8)
    s = np.where(rnd, 0.5, np.asarray(states, dtype=float)[rep])
    left = np.asarray(habit_left)[rep]
    passage = np.full(n * P, horizon + 1, dtype=np.int64)
    engaged = np.zeros(n * P, dtype=np.int64)
    alive = np.ones(n * P, dtype=bool)
    dummy = np.random.default_rng(0)   # random agents' draws are replaced by 0.5
    for j in range(horizon):
        s, left = tiled.step(s, acts[:, j], left, dummy)
        s = np.where(rnd, 0.5, s)
        below = s < threshold
        engaged += ~below
        passage[alive & below] = j + 1
        alive &= ~below
        if value == "passage" and not alive.any():
            break
    got = passage if value == "passage" else engaged
    return got.reshape(P, n).T
