"""Does my chain fit? The data's transitions tested against a given order-h chain."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import pandas as pd
from scipy import special

from ._typing import ActionContext, BootstrapStatistic, FitMethod
from .chain import MarkovChainResults
from .counts import (
    TransitionCounts,
    check_method,
    check_order,
    check_start,
    context_width,
    count,
    encode,
)
from .exceptions import SparseTableWarning
from .nested import COCHRAN_MIN, COCHRAN_SHARE, chi2_sf, mc_pvalue
from .order import _check_n_boot, _check_statistic, mc_generator
from .panel import as_panel
from .parse import show
from .report import format_test, result_frame
from .seeds import RandomState

__all__ = ["GoodnessOfFitResults", "gof_test"]

_METHODS = ("auto", "g2", "pearson", "montecarlo")
#: How far a row of the chain may sum from 1 (chains written with rounded probabilities).
ROW_TOLERANCE = 1e-6


@dataclass(frozen=True)
class GoodnessOfFitResults:
    """Result of a test that the data's transitions come from a given chain.

    Attributes
    ----------
    statistic : float
        ``G2 = 2 sum n log(n / (N_c p))`` or Pearson ``X2 = sum (n - N_c p)^2 / (N_c p)``
        over the observed contexts ``c`` and the next states the chain allows there.
    df : int
        ``sum_c (number of next states with p > 0 - 1)`` over the observed contexts.
    pvalue : float
        Asymptotic chi-square p-value, or the Monte-Carlo p-value
        ``(1 + #{T_b >= T}) / (n_boot + 1)``.
    method : str
        ``"g2"``, ``"pearson"`` or ``"montecarlo"`` (``"auto"`` resolved).
    order : int
        Order h of the chain.
    nobs : int
        Number of targets (transitions) of the data.
    n_contexts : int
        Number of contexts observed in the data.
    action_context : str
        How the chain's contexts hold the action (``"none"``, ``"current"``, ``"history"``).
    parameters : str
        ``"none (chain given)"``: no parameter is estimated from the data.
    statistic_name : str
        ``"g2"`` or ``"pearson"``.
    n_boot : int
        Monte-Carlo replicates (0 for the asymptotic methods).
    small_expected : float
        Share of the expected counts ``N_c p`` (``p > 0``) below 5.
    min_expected : float
        Smallest expected count.
    sparse : bool
        Whether Cochran's rule fails (more than 20 % of the expected counts below 5, or
        one below 1), so that asymptotic p-values are unreliable.
    contexts : pandas.DataFrame
        One row per observed context: ``n`` (targets), ``statistic`` (its share of G² or
        X²) and ``df``.

    Examples
    --------
    >>> from markovtest import gof_test
    >>> res = gof_test([0, 1, 1, 0, 1, 0, 0, 1] * 10, [[0.25, 0.75], [0.75, 0.25]])
    >>> res.df, res.n_contexts, res.method
    (2, 2, 'g2')
    """

    statistic: float
    df: int
    pvalue: float
    method: str
    order: int
    nobs: int
    n_contexts: int
    action_context: str
    parameters: str = "none (chain given)"
    statistic_name: str = "g2"
    n_boot: int = 0
    small_expected: float = 0.0
    min_expected: float = 0.0
    sparse: bool = False
    contexts: pd.DataFrame | None = field(default=None, repr=False, compare=False)
    boot_statistics: np.ndarray | None = field(default=None, repr=False, compare=False)

    def summary(self) -> str:
        """A printable report: the chain's order, the statistic and its p-value.

        Returns
        -------
        str

        Examples
        --------
        >>> from markovtest import gof_test
        >>> res = gof_test([0, 1, 1, 0, 1, 0, 0, 1] * 10, [[0.25, 0.75], [0.75, 0.25]])
        >>> print(res.summary())
        Goodness of fit: do the transitions come from the given order-1 chain? (method g2)
        contexts observed: 2   actions: none
        targets: 79   parameters: none (chain given)
        G2: 0.0085   df: 2   p-value: 0.9958 (asymptotic chi-square)
        expected counts below 5: 0.0 %, smallest 9.75 (Cochran's rule holds)
        """
        name = "X2" if self.statistic_name == "pearson" else "G2"
        return "\n".join([
            f"Goodness of fit: do the transitions come from the given order-{self.order} "
            f"chain? (method {self.method})",
            f"contexts observed: {self.n_contexts}   actions: {self.action_context}",
            *format_test(self, name),
        ])

    def to_frame(self) -> pd.DataFrame:
        """The test as a one-row table: ``statistic``, ``pvalue``, ``df``, then the other
        attributes (the per-context table and the replicates left out).

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> from markovtest import gof_test
        >>> res = gof_test([0, 1, 1, 0, 1, 0, 0, 1] * 10, [[0.25, 0.75], [0.75, 0.25]])
        >>> res.to_frame()[["statistic", "pvalue", "df", "nobs"]].round(4)
           statistic  pvalue  df  nobs
        0     0.0085  0.9958   2    79
        """
        return result_frame(self)


def _check_method(method: Any) -> str:
    return check_method(method, _METHODS)


def _layout(names: list[str]) -> tuple[int, str]:
    """Order and action context of a chain from the names of its context columns."""
    if names == ["context"]:
        return 0, "none"
    states = [n for n in names if n.startswith("s[")]
    acts = [n for n in names if n.startswith("a[")]
    if len(states) + len(acts) != len(names):
        raise ValueError(
            "the chain's context columns must be named s[t-h+1]..s[t] and a[...] as in "
            f"MarkovChainResults.params; got {names}")
    if not acts:
        return len(states), "none"
    return len(states), "current" if acts == ["a[t]"] else "history"


def _array_chain(chain: Any, has_actions: bool, order: int | None) -> pd.DataFrame:
    """A transition array (every context, in context-id order) as a params frame."""
    arr = np.asarray(chain, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 1:
        raise ValueError(f"a chain array must be 2-D (contexts x next states); got shape "
                         f"{arr.shape}")
    k = arr.shape[1]
    mode = "current" if has_actions else "none"
    orders = [h for h in range(64) if context_width(k, h, mode) >= arr.shape[0]]
    h = orders[0] if orders else -1
    if context_width(k, h, mode) != arr.shape[0] or (order is not None and order != h):
        what = f"2 k^h (k={k} states and the current action)" if has_actions else (
            f"k^h (k={k} states)")
        raise ValueError(f"a chain array of order {order if order is not None else 'h'} "
                         f"has {what} rows; got {arr.shape[0]}")
    ids = np.arange(arr.shape[0], dtype=np.int64)
    frame = TransitionCounts(h, k, tuple(range(k)), mode, ids, ids[:, None], 0, 0)
    return frame._frame(arr)


def _chain_frame(chain: Any, has_actions: bool, order: int | None) -> tuple[
        pd.DataFrame, int, str]:
    """The chain as a params frame, with its order and action context."""
    if isinstance(chain, MarkovChainResults):
        frame = chain.params
    elif isinstance(chain, pd.DataFrame):
        frame = chain
    else:
        frame = _array_chain(chain, has_actions, order)
    h, mode = _layout([str(n) for n in frame.index.names])
    if order is not None and order != h:
        raise ValueError(f"order={order} but the chain is of order {h}")
    p = frame.to_numpy(dtype=float)
    bad = ~np.isfinite(p) | (p < 0)
    if np.any(bad) or np.any(np.abs(p.sum(axis=1) - 1) > ROW_TOLERANCE):
        row = int(np.flatnonzero(bad.any(axis=1) | (np.abs(p.sum(axis=1) - 1)
                                                    > ROW_TOLERANCE))[0])
        raise ValueError(f"the chain's row for context {_key(frame.index[row])} is not a "
                         f"probability distribution: {p[row].tolist()}")
    if mode != "none" and not has_actions:
        raise ValueError(f"the chain's contexts hold actions ({mode} action); the data "
                         "have none")
    return frame, h, mode


def _key(value: Any) -> str:
    """A context as text: its labels joined by commas."""
    return "(" + ", ".join(str(show(v)) for v in (value if isinstance(value, tuple)
                                              else (value,))) + ")"


def _aligned(frame: pd.DataFrame, counts: TransitionCounts) -> tuple[np.ndarray, np.ndarray,
                                                                       list[str]]:
    """The data's counts and the chain's rows on the chain's next states, per context."""
    states = list(frame.columns)
    seen = counts.counts.sum(axis=0) > 0
    extra = [s for s, v in zip(counts.labels, seen, strict=True) if v and s not in states]
    if extra:
        raise ValueError(f"state {show(extra[0])!r} of the data is not a state of the chain "
                         f"({', '.join(str(show(s)) for s in states)})")
    col = [states.index(s) if s in states else -1 for s in counts.labels]
    ctx = counts.context_frame()
    keys = [tuple(r) for r in ctx.itertuples(index=False)] if ctx.shape[1] else [("(none)",)]
    rows = {k if isinstance(k, tuple) else (k,): i for i, k in enumerate(frame.index)}
    missing = [k for k in keys if k not in rows]
    if missing:
        raise ValueError(f"the data have context {_key(missing[0])} "
                         f"({', '.join(map(str, ctx.columns))}) that the chain does not have")
    p = frame.to_numpy(dtype=float)[[rows[k] for k in keys]]
    obs = np.zeros_like(p)
    for j, c in enumerate(col):
        if c >= 0:
            obs[:, c] += counts.counts[:, j]
    impossible = (obs > 0) & (p == 0)
    if np.any(impossible):
        i, j = (int(v[0]) for v in np.nonzero(impossible))
        raise ValueError(f"the data show the transition {_key(keys[i])} -> "
                         f"{show(states[j])!r} ({int(obs[i, j])} times) that the chain gives "
                         "probability 0")
    return obs, p, [_key(k) for k in keys]


def _statistic(obs: np.ndarray, exp: np.ndarray, statistic: str) -> np.ndarray:
    """Per-context G² or X² of counts ``obs`` (..., contexts, states) against ``exp``."""
    pos = exp > 0
    if statistic == "g2":
        return 2.0 * np.sum(special.xlogy(obs, np.where(pos, obs, 1) / np.where(pos, exp, 1)),
                            axis=-1)
    return np.sum(np.where(pos, (obs - exp) ** 2 / np.where(pos, exp, 1), 0.0), axis=-1)


def _simulate(n_c: np.ndarray, p: np.ndarray, statistic: str, n_boot: int,
              rng: np.random.Generator) -> np.ndarray:
    """The statistic of ``n_boot`` draws of every context's next states from the chain."""
    exp = n_c[:, None] * p
    boot = np.zeros(n_boot)
    for i in range(len(n_c)):
        draws = rng.multinomial(int(n_c[i]), p[i] / p[i].sum(), size=n_boot).astype(float)
        boot += _statistic(draws, exp[i], statistic)
    return boot


def gof_test(
    data: Any,
    chain: Any,
    order: int | None = None,
    actions: Any = None,
    method: FitMethod = "auto",
    start: int | None = None,
    n_boot: int = 999,
    statistic: BootstrapStatistic = "g2",
    random_state: RandomState = 0,
) -> GoodnessOfFitResults:
    """Test that the data's transitions come from a given Markov chain.

    For every context ``c`` observed in the data, with ``N_c`` targets of which ``n_cj``
    go to state ``j``, the chain's ``p(j | c)`` gives the expected counts ``N_c p``;
    ``G2 = 2 sum n log(n / (N_c p))`` has asymptotically a chi-square distribution with
    ``sum_c (#{j : p(j | c) > 0} - 1)`` degrees of freedom over the observed contexts.
    Nothing is estimated from the data: the chain is fixed (fitted on other arms, another
    district, last year).

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Discrete states.
    chain : MarkovChainResults, pandas.DataFrame or array-like
        A chain fitted on other data (:func:`fit_chain`); or its transition
        probabilities in the layout of :attr:`MarkovChainResults.params` (one row per
        context, index levels ``s[t-h+1] .. s[t]`` and ``a[t]`` or ``a[t-h+1] .. a[t]``
        for an action context, one column per next state; it may leave out contexts the
        data do not visit); or a 2-D array with a row for every context in context-id
        order (lexicographic in ``s[t-h+1], ..., s[t]``, then ``a[t]`` when the data have
        actions) and a column for each state ``0 .. k-1``.
    order : int, optional
        The chain's order: read from the chain (a frame's index, an array's number of
        rows); when given, it must agree.
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel). The
        chain's contexts say how the action enters (none, current or history); a chain
        without actions ignores the data's.
    method : {"auto", "g2", "pearson", "montecarlo"}, default="auto"
        ``"g2"`` and ``"pearson"``: asymptotic chi-square p-values, with a
        :class:`~markovtest.SparseTableWarning` when the expected counts fail Cochran's
        rule. ``"montecarlo"``: ``n_boot`` draws of every context's next states from the
        chain, given the observed contexts (``N_c`` fixed: multinomial), and the p-value
        ``(1 + #{T_b >= T}) / (n_boot + 1)``; no chi-square approximation, whatever the
        counts. ``"auto"``: ``"g2"`` when Cochran's rule holds, ``"montecarlo"``
        otherwise.
    start : int, optional
        First target index of every trajectory; default the chain's order.
    n_boot : int, default=999
        Monte-Carlo replicates.
    statistic : {"g2", "pearson"}, default="g2"
        Statistic of the Monte-Carlo method.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the Monte-Carlo method.

    Returns
    -------
    GoodnessOfFitResults

    Raises
    ------
    ValueError
        If the data show a transition that the chain gives probability 0, a context
        or a state that the chain does not have, a row of the chain is not a probability
        distribution, the chain conditions on actions the data do not have, there are no
        targets, or an argument is invalid.

    See Also
    --------
    fit_chain : Fit the chain to test against.
    stationarity_test : Is it the same chain over time?

    Notes
    -----
    The Monte-Carlo null is the multinomial model of the next states given the observed
    contexts. Along trajectories the counts also obey the path's own constraint (a state
    entered is left again, except at the ends), which independent multinomials ignore:
    the simulated statistics vary a little more than they can, so the test is slightly
    conservative on Markov data (about 3-4 % at the 5 % level in the user guide's
    calibration).

    The chain is taken as known. A chain fitted on a sample no larger than the data
    carries its own estimation error, which this test counts as misfit: to ask whether
    two samples share one chain, pool them and use :func:`homogeneity_test` with the
    sample as the group.

    Examples
    --------
    Arms that stay in their state with probability 0.7, tested against that chain and
    against a chain fitted on other arms that switch more often:

    >>> import numpy as np
    >>> from markovtest import fit_chain, gof_test
    >>> rng = np.random.default_rng(0)
    >>> def arm(stay):
    ...     x = [int(rng.integers(2))]
    ...     for _ in range(29):
    ...         x.append(x[-1] if rng.random() < stay else 1 - x[-1])
    ...     return x
    >>> arms = [arm(0.7) for _ in range(40)]
    >>> res = gof_test(arms, [[0.7, 0.3], [0.3, 0.7]])
    >>> res.df, round(res.pvalue, 3)
    (2, 0.347)
    >>> other = fit_chain([arm(0.5) for _ in range(40)], order=1)
    >>> gof_test(arms, other).pvalue < 1e-10
    True
    >>> gof_test([0, 1, 0, 0, 1, 1, 0, 1], [[0.7, 0.3], [0.3, 0.7]]).method   # few counts
    'montecarlo'
    """
    how = _check_method(method)
    statistic = _check_statistic(statistic)
    n_boot = _check_n_boot(n_boot)
    if order is not None:
        order = check_order(order)
    panel = as_panel(data, actions)
    frame, h, mode = _chain_frame(chain, panel.actions is not None, order)
    start = check_start(start, h, "the chain's order")
    counts = count(encode(panel, None, cast(ActionContext, mode)), h, start)
    if counts.n_targets == 0:
        raise ValueError(f"no targets: no trajectory has {h + 1} consecutive observed "
                         f"states at or after index {start}")
    obs, p, keys = _aligned(frame, counts)
    n_c = obs.sum(axis=1)
    exp = n_c[:, None] * p
    e = exp[p > 0]
    small, e_min = float(np.mean(e < 5)), float(e.min())
    sparse = small > COCHRAN_SHARE or e_min < COCHRAN_MIN
    if how == "auto":
        how = "montecarlo" if sparse else "g2"
    pick = "pearson" if how == "pearson" or (how == "montecarlo"
                                                 and statistic == "pearson") else "g2"
    per = _statistic(obs, exp, pick)
    df_c = np.count_nonzero(p > 0, axis=1) - 1
    table = pd.DataFrame({"n": n_c.astype(np.int64), "statistic": per, "df": df_c},
                         index=pd.Index(keys, name="context"))
    t_obs, df = float(per.sum()), int(df_c.sum())
    common = (h, counts.n_targets, len(keys), mode, "none (chain given)", pick)
    if how != "montecarlo":
        if sparse:
            warnings.warn(
                f"sparse tables in the goodness-of-fit test: {small:.0%} of the expected "
                f"counts are below 5 (smallest {e_min:.2g}), failing Cochran's rule, so the "
                f"asymptotic p-value of {how!r} is unreliable; use method='montecarlo' or "
                "'auto'", SparseTableWarning, stacklevel=2)
        return GoodnessOfFitResults(t_obs, df, chi2_sf(t_obs, df), how, *common, 0, small,
                                    e_min, sparse, table)
    boot = _simulate(n_c, p, pick, n_boot, mc_generator(random_state))
    return GoodnessOfFitResults(t_obs, df, mc_pvalue(t_obs, boot), how, *common, n_boot,
                                small, e_min, sparse, table, boot)
