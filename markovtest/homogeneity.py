"""Do arms, or groups of arms, share one order-h transition matrix? (Anderson & Goodman 1957)"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from . import _count_kernels as kern
from ._typing import ActionContext
from .counts import (
    _MODES,
    Encoded,
    check_order,
    check_start,
    context_width,
    count,
    encode,
    target_cells,
)
from .exceptions import SparseTableWarning
from .nested import COCHRAN_MIN, COCHRAN_SHARE
from .order import _check_n_boot, _check_statistic
from .panel import as_panel
from .parse import show
from .report import format_test, result_frame
from .seeds import RandomState

__all__ = ["HomogeneityResults", "homogeneity_test"]

_METHODS = ("g2", "pearson", "permutation", "bootstrap")


@dataclass(frozen=True)
class HomogeneityResults:
    """Result of a test that several groups of arms share one order-h chain.

    Attributes
    ----------
    statistic : float
        G² (likelihood ratio) or Pearson X² of the group x next-state tables.
    df : int
        Degrees of freedom of the asymptotic chi-square distribution.
    pvalue : float
        Asymptotic chi-square p-value, or the Monte-Carlo p-value
        ``(1 + #{T_b >= T}) / (n_boot + 1)``.
    method : str
        ``"g2"``, ``"pearson"``, ``"permutation"`` or ``"bootstrap"``.
    order : int
        Order h of the chains compared.
    nobs : int
        Number of targets (transitions) counted.
    n_groups : int
        Number of groups with at least one target.
    parameters : str
        Degrees-of-freedom convention (``"observed"`` or ``"full"``).
    statistic_name : str
        ``"g2"`` or ``"pearson"``.
    n_boot : int
        Monte-Carlo replicates (0 for the asymptotic methods).
    small_expected : float
        Share of the expected counts (cells of groups and next states with positive
        margins) below 5; with ``min_expected``, Cochran's rule for the asymptotic tests.
    min_expected : float
        Smallest expected count.

    Examples
    --------
    >>> from markovtest import homogeneity_test
    >>> res = homogeneity_test([[0, 1] * 20, [0, 0, 1, 1] * 10], order=1)
    >>> res.n_groups, res.df, res.method
    (2, 2, 'g2')
    """

    statistic: float
    df: int
    pvalue: float
    method: str
    order: int
    nobs: int
    n_groups: int
    parameters: str
    statistic_name: str = "g2"
    n_boot: int = 0
    small_expected: float = 0.0
    min_expected: float = 0.0
    boot_statistics: np.ndarray | None = field(default=None, repr=False, compare=False)

    def summary(self) -> str:
        """A printable report: the groups compared, the statistic and its p-value.

        Returns
        -------
        str

        Examples
        --------
        >>> from markovtest import homogeneity_test
        >>> res = homogeneity_test([[0, 1] * 20, [0, 0, 1, 1] * 10], order=1)
        >>> print(res.summary())
        Homogeneity test: do 2 groups of arms share one order-1 chain? (method g2)
        targets: 78   parameters: observed
        G2: 34.7754   df: 2   p-value: <0.0001 (asymptotic chi-square)
        expected counts below 5: 0.0 %, smallest 5 (Cochran's rule holds)
        """
        return "\n".join([
            f"Homogeneity test: do {self.n_groups} groups of arms share one order-{self.order} "
            f"chain? (method {self.method})",
            *format_test(self, "G2" if self.statistic_name == "g2" else "X2"),
        ])

    def to_frame(self) -> pd.DataFrame:
        """The test as a one-row table: ``statistic``, ``pvalue``, ``df``, then ``method``,
        ``order``, ``nobs``, ``n_groups``, ``parameters``, ``statistic_name``, ``n_boot``,
        ``small_expected`` and ``min_expected`` (the replicates are left out).

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> from markovtest import homogeneity_test
        >>> res = homogeneity_test([[0, 1] * 20, [0, 0, 1, 1] * 10], order=1)
        >>> res.to_frame()[["statistic", "pvalue", "df", "n_groups"]].round(4)
           statistic  pvalue  df  n_groups
        0    34.7754     0.0   2         2
        """
        return result_frame(self)


def _statistics(group: np.ndarray, cells: np.ndarray, k: int,
                expected: bool = False) -> tuple[float, ...]:
    """G², X² and the observed-cells df of the group x next-state table of every context.

    For context c, group g and next symbol j the expected count is
    ``N(g, c) N(c, j) / N(c)``; df is ``sum_c (r_c - 1)(s_c - 1)`` with ``r_c`` the groups
    in which c occurs and ``s_c`` the next symbols observed after c (pooled).
    """
    ctx_ids, ctx = np.unique(cells // k, return_inverse=True)
    n_ctx = len(ctx_ids)
    nxt = cells % k
    n_c = np.bincount(ctx, minlength=n_ctx)
    n_cj = np.bincount(ctx * k + nxt, minlength=n_ctx * k)
    gc_ids, gc_counts = np.unique(group * n_ctx + ctx, return_counts=True)
    gcj_ids, obs = np.unique((group * n_ctx + ctx) * k + nxt, return_counts=True)
    gc = gcj_ids // k
    c = gc % n_ctx
    n_gc = gc_counts[np.searchsorted(gc_ids, gc)]
    exp = n_gc * n_cj[c * k + gcj_ids % k] / n_c[c]
    g2 = 2.0 * float(np.sum(obs * np.log(obs / exp)))
    # sum over all cells with positive margins of (O - E)^2 / E = sum O^2 / E - N
    x2 = float(np.sum(obs.astype(float) ** 2 / exp)) - len(cells)
    r_c = np.bincount(gc_ids % n_ctx, minlength=n_ctx)
    s_c = np.count_nonzero(n_cj.reshape(n_ctx, k), axis=1)
    df = int(np.sum((r_c - 1) * (s_c - 1)))
    if not expected:
        return max(g2, 0.0), max(x2, 0.0), df
    # every (group, context, next) cell with positive margins, observed or not
    c_of = gc_ids % n_ctx
    e_all = gc_counts[:, None] * n_cj.reshape(n_ctx, k)[c_of] / n_c[c_of, None]
    e_all = e_all[n_cj.reshape(n_ctx, k)[c_of] > 0]
    return max(g2, 0.0), max(x2, 0.0), df, float(np.mean(e_all < 5)), float(e_all.min())


def _group_codes(panel: Any, groups: Any) -> tuple[np.ndarray, str]:
    """Integer group code per arm and a description of the grouping."""
    if groups is None:
        return np.arange(panel.n_arms), "arm"
    if isinstance(groups, str):
        if panel.features is None or groups not in panel.features.columns:
            have = [] if panel.features is None else list(map(str, panel.features.columns))
            raise ValueError(
                f"groups={groups!r} is not a feature column of the panel (features: "
                f"{', '.join(map(repr, have)) or 'none'}); read it with features=[{groups!r}]"
            )
        labels = panel.features[groups].to_numpy()
        what = groups
    else:
        labels = np.asarray(groups)
        what = "groups"
        if labels.shape != (panel.n_arms,):
            raise ValueError(
                f"groups must be a feature column name or one label per arm ({panel.n_arms}); "
                f"got shape {labels.shape}"
            )
    missing = pd.isna(labels)
    if np.any(missing):
        i = int(np.flatnonzero(missing)[0])
        raise ValueError(f"{what} is missing for arm {show(panel.arms[i])!r}")
    codes, _ = pd.factorize(pd.Series(labels), sort=True)
    return np.asarray(codes, dtype=np.int64), what


def homogeneity_test(
    data: Any,
    order: int = 1,
    groups: Any = None,
    method: str = "g2",
    actions: Any = None,
    action_context: ActionContext = "auto",
    parameters: str = "observed",
    start: int | None = None,
    n_boot: int = 999,
    statistic: str = "g2",
    random_state: RandomState = 0,
) -> HomogeneityResults:
    """Test that groups of arms follow one order-h Markov chain (Anderson & Goodman 1957).

    For every order-h context ``c`` (with the action, as ``action_context`` says) the
    counts ``N(g, c, j)`` of group ``g`` and next state ``j`` form a contingency table;
    under the null every group has the same transition probabilities ``P(j | c)`` and the
    expected counts are ``N(g, c) N(c, j) / N(c)``. Only the transition probabilities are
    compared, not how often each group visits a context or how its trajectories begin.
    Run it before pooling arms: arms that each follow their own chain make the pool look
    of higher order than any of them (see the Markov-assumption page of the user guide).

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Discrete states.
    order : int, default=1
        Order h of the chains compared.
    groups : str or array-like, optional
        ``None``: every arm is its own group. A string: a feature column of the panel
        (read with ``Panel.from_frame(..., features=[...])``). An array: one label per arm.
    method : {"g2", "pearson", "permutation", "bootstrap"}, default="g2"
        ``"g2"`` and ``"pearson"``: asymptotic chi-square p-values of G² and X².
        ``"permutation"``: Monte-Carlo p-value of ``statistic`` over ``n_boot`` random
        reassignments of the group labels to the arms (each arm keeps its whole
        trajectory, gaps and actions); needs ``groups``. ``"bootstrap"``: Monte-Carlo
        p-value over panels simulated from the pooled order-h chain (every target redrawn
        given the simulated past; first states, gaps and actions as observed); works with
        ``groups=None``.
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel).
    action_context : {"auto", "none", "current", "history"}, default="auto"
        See :func:`markovtest.transition_counts`.
    parameters : {"observed", "full"}, default="observed"
        Degrees of freedom. ``"observed"``: ``sum_c (r_c - 1)(s_c - 1)`` with ``r_c`` the
        groups in which context ``c`` occurs and ``s_c`` the next states observed after it
        (pooled), the convention of :func:`markovtest.markov_test` and of R markovchain
        0.11 ``verifyHomogeneity``. ``"full"``: ``(G - 1) n_ctx (k - 1)`` with ``G`` the
        groups with a target and ``n_ctx`` every possible context (Anderson & Goodman's
        ``(s - 1) m (m - 1)`` for order 1 without actions). ``"nonzero"`` is refused: the
        difference of non-zero probabilities can be negative here.
    start : int, optional
        First target index of every trajectory; default ``order``.
    n_boot : int, default=999
        Monte-Carlo replicates.
    statistic : {"g2", "pearson"}, default="g2"
        Statistic of the Monte-Carlo methods.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the Monte-Carlo methods.

    Returns
    -------
    HomogeneityResults

    Raises
    ------
    ValueError
        If there are fewer than two groups with targets, no targets, ``groups`` is not a
        feature column or has the wrong length, or an argument is invalid.

    See Also
    --------
    markov_test : The order test on the pooled arms.

    Notes
    -----
    The permutation p-value is exact when, under the null, the arms are exchangeable
    (the grouping says nothing about an arm's trajectory); it needs no fitted chain, so
    sparse tables and transitions unseen in one group do not bias it. With
    ``groups=None`` there is nothing to permute (each arm is its own group), hence the
    parametric bootstrap. On many short arms (``groups=None``) the tables are sparse and
    the asymptotic p-values unreliable (they reject a true null far too often): the
    asymptotic methods then warn (:class:`~markovtest.SparseTableWarning`, Cochran's rule:
    more than 20 % of the expected counts below 5 or one below 1); use ``"bootstrap"``.

    Examples
    --------
    Two groups of arms, each an order-1 chain of its own (one sticky, one switching):

    >>> import numpy as np
    >>> from markovtest import homogeneity_test, markov_test
    >>> rng = np.random.default_rng(0)
    >>> def arm(stay):
    ...     x = [int(rng.integers(2))]
    ...     for _ in range(39):
    ...         x.append(x[-1] if rng.random() < stay else 1 - x[-1])
    ...     return x
    >>> arms = [arm(0.85) for _ in range(30)] + [arm(0.35) for _ in range(30)]
    >>> kind = ["sticky"] * 30 + ["switching"] * 30
    >>> res = homogeneity_test(arms, order=1, groups=kind)
    >>> res.df, res.pvalue < 1e-10
    (2, True)
    >>> markov_test(arms, order=1).pvalue < 0.01    # the pool looks like order 2 or more
    True
    >>> [round(markov_test(arms[i:i + 30], order=1).pvalue, 3) for i in (0, 30)]
    [0.922, 0.115]
    >>> homogeneity_test(arms, order=1, groups=kind, method="permutation", n_boot=199,
    ...                  random_state=1).pvalue
    0.005
    """
    order = check_order(order)
    _check_arguments(method, statistic, parameters)
    start = check_start(start, order, "order")
    panel = as_panel(data, actions)
    arm_group, what = _group_codes(panel, groups)
    if method == "permutation" and groups is None:
        raise ValueError("method='permutation' needs groups: with groups=None every arm is "
                         "its own group and there is nothing to permute; use "
                         "method='bootstrap'")
    enc = encode(panel, None, action_context)
    cells, target_arm, group, n_groups = _targets(enc, order, start, arm_group, what)
    g2, x2, df_obs, small, e_min = _statistics(group, cells, enc.k, expected=True)
    df = int(df_obs)
    if parameters == "full":
        df = (n_groups - 1) * context_width(enc.k, order, enc.mode) * (enc.k - 1)
    if method in ("g2", "pearson"):
        value = g2 if method == "g2" else x2
        pval = float(stats.chi2.sf(value, df)) if df > 0 else float("nan")
        if small > COCHRAN_SHARE or e_min < COCHRAN_MIN:
            _warn_sparse(order, small, e_min, method, groups is not None)
        return HomogeneityResults(value, df, pval, method, order, len(cells), n_groups,
                                 parameters, method, 0, small, e_min)
    _check_n_boot(n_boot)
    pick = 0 if statistic == "g2" else 1
    t_obs = (g2, x2)[pick]
    boot = _replicates(enc, order, start, method, n_boot, np.random.default_rng(random_state),
                       pick, arm_group, target_arm, group, cells)
    # a relative tolerance keeps replicates equal to the observed value counted as >=
    pval = (1 + int(np.sum(boot >= t_obs * (1 - 1e-10)))) / (n_boot + 1)
    return HomogeneityResults(t_obs, df, pval, method, order, len(cells), n_groups, parameters,
                             statistic, int(n_boot), small, e_min, boot)


def _targets(enc: Encoded, order: int, start: int, arm_group: np.ndarray,
             what: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Every target's cell, arm and group, and the number of groups (at least two)."""
    cells, target_arm = target_cells(enc, order, start)
    if len(cells) == 0:
        raise ValueError(f"no targets: no trajectory has {order + 1} consecutive observed "
                         f"states at or after index {start}")
    group = arm_group[target_arm]
    n_groups = len(np.unique(group))
    if n_groups < 2:
        raise ValueError(f"only one group (of {what}) has targets at order {order}: "
                         "nothing to compare")
    return cells, target_arm, group, n_groups


def _check_arguments(method: Any, statistic: Any, parameters: Any) -> None:
    """Validate ``homogeneity_test``'s method, statistic and parameters, in that order."""
    if method not in _METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, _METHODS))}; "
                         f"got {method!r}")
    _check_statistic(statistic)
    if parameters not in ("observed", "full"):
        raise ValueError(f"parameters must be 'observed' or 'full' for the homogeneity test; "
                         f"got {parameters!r}")


def _warn_sparse(order: int, small: float, e_min: float, method: str, grouped: bool) -> None:
    """Warn that the tables fail Cochran's rule, naming the Monte-Carlo method to use."""
    alternative = "'permutation'" if grouped else "'bootstrap'"
    warnings.warn(
        f"sparse tables in the homogeneity test at order {order}: {small:.0%} of the "
        f"expected counts are below 5 (smallest {e_min:.2g}), failing Cochran's rule, "
        f"so the asymptotic p-value of {method!r} is unreliable; use "
        f"method={alternative}", SparseTableWarning, stacklevel=3)


def _replicates(enc: Encoded, order: int, start: int, method: str, n_boot: int,
                rng: np.random.Generator, pick: int, arm_group: np.ndarray,
                target_arm: np.ndarray, group: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """The statistic of ``n_boot`` permutations of the groups or parametric bootstraps."""
    boot = np.empty(int(n_boot))
    if method == "permutation":
        for b in range(n_boot):
            boot[b] = _statistics(rng.permutation(arm_group)[target_arm], cells, enc.k)[pick]
    else:
        from .nested import _fitted_blocks

        pooled = count(enc, order, start)
        ctx, cum, offsets = _fitted_blocks(pooled)
        buf = np.empty(enc.codes.size, dtype=np.int64)
        table = np.zeros(1, dtype=np.int64)
        mode = _MODES[enc.mode]
        for b in range(n_boot):
            sim = kern.simulate_chain(enc.codes, enc.acts, enc.k, order, mode, start, order,
                                      ctx, cum, offsets, rng.random(len(cells)))
            n = kern.window_cells(sim, enc.acts, enc.k, order, mode, start, False, table, buf)
            boot[b] = _statistics(group, buf[:n], enc.k)[pick]
    return boot
