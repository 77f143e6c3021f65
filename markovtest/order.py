"""Tests of Markov order (h against h+1) and order selection over 0..max_order."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import pandas as pd
from scipy import special, stats

from . import _count_kernels as kern
from ._typing import (
    ActionContext,
    BootstrapStatistic,
    CVRule,
    LevelRule,
    Parameters,
    TestMethod,
)
from .chain import check_parameters
from .counts import (
    _MODES,
    Encoded,
    TransitionCounts,
    check_order,
    check_start,
    context_width,
    count,
    encode,
)
from .exceptions import SparseTableWarning
from .heldout import check_alpha, check_cv_rule, cv_loglik_by_arm, cv_select

__all__ = ["MarkovTestResults", "OrderSelectionResults", "markov_test", "select_order"]


METHODS = ("auto", "g2", "pearson", "conditional", "bootstrap")
#: Methods that warn on tables failing Cochran's rule (their size is off on sparse panels).
WARNED = ("g2", "pearson", "bootstrap")
#: Cochran's (1954) rule for asymptotic chi-square tests of contingency tables: at most
#: this share of the expected counts below 5 ...
COCHRAN_SHARE = 0.2
#: ... and none below 1.
COCHRAN_MIN = 1.0
#: Rules for the level of select_order's test criterion (see ``markovtest.order.criterion_level``).
LEVEL_RULES = ("fixed", "sqrt_n")
#: Good's (1982) reference sample: with ``level_rule="sqrt_n"`` the criterion tests at
#: ``level`` when there are this many targets and at ``level * sqrt(GOOD_N / n)`` above.
GOOD_N = 100
#: Pseudo-count of the null chain simulated by the parametric bootstrap: each order-j row
#: is shrunk toward its order-(j-1) row with this weight (hierarchical Dirichlet prior).
BOOT_PRIOR = 10.0


@dataclass(frozen=True)
class NestedStatistics:
    g2: float
    x2: float
    df: int
    nobs: int
    small_expected: float
    min_expected: float

    @property
    def sparse(self) -> bool:
        """Whether Cochran's rule fails: asymptotic chi-square p-values are unreliable."""
        return self.small_expected > COCHRAN_SHARE or self.min_expected < COCHRAN_MIN


def _tables(high: TransitionCounts, low_order: int) -> tuple[
        TransitionCounts, np.ndarray, np.ndarray, np.ndarray]:
    """The order-``low_order`` margin, each high context's parent, observed and expected."""
    low = high.marginalize(low_order)
    width = context_width(high.k, low_order, high.action_context)
    parent = np.searchsorted(low.contexts, high.contexts % width)
    p_low = low.counts / low.counts.sum(axis=1, keepdims=True)
    obs = high.counts
    exp = obs.sum(axis=1, keepdims=True) * p_low[parent]
    return low, parent, obs, exp


def nested_statistics(high: TransitionCounts, parameters: str,
                      low_order: int | None = None) -> NestedStatistics:
    """G², Pearson X², df and Cochran diagnostics of order ``low_order`` against ``high.order``.

    Both orders are scored on the targets of ``high`` (``low_order`` defaults to
    ``high.order - 1``). For each order-``low_order`` context c the order-h contexts
    extending it form a contingency table (extension x next state); the expected count is
    ``N(c') N(c, x) / N(c)``. The Cochran diagnostics look at the cells of the tables that
    carry information (at least two observed extensions and two observed next states).
    """
    low_order = high.order - 1 if low_order is None else low_order
    low, parent, obs, exp = _tables(high, low_order)
    pos = obs > 0
    g2 = 2.0 * float(np.sum(obs[pos] * np.log(obs[pos] / exp[pos])))
    epos = exp > 0
    x2 = float(np.sum((obs[epos] - exp[epos]) ** 2 / exp[epos]))
    rows = np.bincount(parent, minlength=len(low.contexts))
    cols = np.count_nonzero(low.counts, axis=1)
    observed_df = int(np.sum((rows - 1) * (cols - 1)))
    if parameters == "observed":
        df = observed_df
    else:
        df = high.n_params(parameters) - low.n_params(parameters)
        if parameters == "nonzero" and df < 1:
            # The larger model has no more non-zero probabilities than the smaller one: its
            # zeros are sampling zeros, not structural ones, so test on the observed tables.
            df = observed_df
    informative = ((rows >= 2) & (cols >= 2))[parent][:, None] & epos
    e = exp[informative]
    small = float(np.mean(e < 5)) if e.size else 0.0
    min_e = float(e.min()) if e.size else float("inf")
    return NestedStatistics(max(g2, 0.0), x2, df, high.n_targets, small, min_e)


def chi2_sf(statistic: float, df: int) -> float:
    """Upper-tail chi-square probability; NaN when df is 0 (nothing to test)."""
    return float(stats.chi2.sf(statistic, df)) if df > 0 else float("nan")


def _table_statistic(obs: np.ndarray, exp: np.ndarray, statistic: str) -> np.ndarray:
    """G² or X² of tables ``obs`` (..., r, s) against expected counts ``exp`` (r, s)."""
    if statistic == "g2":
        return 2.0 * np.sum(special.xlogy(obs, obs / exp), axis=(-2, -1))
    return np.sum((obs - exp) ** 2 / exp, axis=(-2, -1))


def conditional_statistics(
    high: TransitionCounts, low_order: int, statistic: str, n_boot: int,
    rng: np.random.Generator,
) -> tuple[float, np.ndarray]:
    """Observed statistic and ``n_boot`` draws of it given every table's margins.

    For every order-``low_order`` context the (extension x next state) table is redrawn
    from the multivariate hypergeometric distribution with its observed margins
    (Patefield 1981, ``scipy.stats.random_table``); tables are independent given their
    margins and the statistic is the sum over tables.
    """
    _, parent, obs, _ = _tables(high, low_order)
    t_obs, boot = 0.0, np.zeros(n_boot)
    order = np.argsort(parent, kind="stable")
    for idx in np.split(order, np.flatnonzero(np.diff(parent[order])) + 1):
        tab = obs[idx]
        tab = tab[:, tab.sum(axis=0) > 0]
        if tab.shape[0] < 2 or tab.shape[1] < 2:
            continue  # one extension or one next state: the table contributes 0
        r, c = tab.sum(axis=1), tab.sum(axis=0)
        exp = np.outer(r, c) / r.sum()
        t_obs += float(_table_statistic(tab, exp, statistic))
        draws = stats.random_table.rvs(r, c, size=n_boot, method="patefield",
                                       random_state=rng)
        boot += _table_statistic(draws, exp, statistic)
    return t_obs, boot


def _fitted_blocks(low: TransitionCounts, prior: float = 0.0) -> tuple[
        np.ndarray, np.ndarray, np.ndarray]:
    """Contexts and cumulative probabilities of orders h, h-1, ..., 0 for the simulator.

    With ``prior > 0`` every order-j row is ``(N(c, x) + prior p(x | c-)) / (N(c) + prior)``
    with ``p(. | c-)`` the smoothed row of its order-(j-1) suffix (uniform below order 0),
    so a transition that is possible at a lower order is never impossible in the null.
    """
    blocks, smooth = [], None
    for j in range(low.order + 1):
        c = low.marginalize(j)
        counts = c.counts.astype(float)
        if smooth is None:
            base = np.full((len(c.contexts), c.k), 1.0 / c.k)
        else:
            width = context_width(c.k, j - 1, c.action_context)
            base = smooth[1][np.searchsorted(smooth[0], c.contexts % width)]
        rows = (counts + prior * base) / (counts.sum(axis=1, keepdims=True) + prior)
        smooth = (c.contexts, rows)
        blocks.append(smooth)
    blocks.reverse()
    offsets = np.cumsum([0] + [len(b[0]) for b in blocks])
    cum = np.ascontiguousarray(np.vstack([np.cumsum(b[1], axis=1) for b in blocks]))
    return np.concatenate([b[0] for b in blocks]), cum, offsets


def bootstrap_statistics(
    enc: Encoded, high: TransitionCounts, start: int, parameters: str, statistic: str,
    n_boot: int, rng: np.random.Generator, low_order: int | None = None,
) -> np.ndarray:
    """Statistics of ``n_boot`` panels simulated from the fitted order-``low_order`` chain.

    Every target of the test sample is redrawn sequentially from the fitted chain (shrunk
    toward lower orders with weight :data:`BOOT_PRIOR`, see :func:`_fitted_blocks`) given
    the simulated past; all other observations (the first states of each run, states
    before a gap) and all actions stay as observed.
    """
    h = high.order - 1 if low_order is None else low_order
    ctx, cum, offsets = _fitted_blocks(high.marginalize(h), BOOT_PRIOR)
    out = np.empty(n_boot)
    for b in range(n_boot):
        sim = kern.simulate_chain(enc.codes, enc.acts, enc.k, high.order, _MODES[enc.mode],
                                  start, h, ctx, cum, offsets, rng.random(high.n_targets))
        sim_enc = Encoded(sim, enc.acts, enc.k, enc.labels, enc.mode, enc.n_arms)
        st = nested_statistics(count(sim_enc, high.order, start), parameters, h)
        out[b] = st.g2 if statistic == "g2" else st.x2
    return out


def mc_pvalue(t_obs: float, boot: np.ndarray) -> float:
    """``(1 + #{T_b >= T}) / (B + 1)``; a relative tolerance counts ties as >=."""
    return (1 + int(np.sum(boot >= t_obs * (1 - 1e-10) - 1e-12))) / (len(boot) + 1)


@dataclass(frozen=True)
class _Outcome:
    statistic: float
    pvalue: float
    method: str
    boot: np.ndarray | None


def run_test(
    enc: Encoded, high: TransitionCounts, start: int, st: NestedStatistics, low_order: int,
    method: str, statistic: str, parameters: str, n_boot: int, rng: np.random.Generator,
) -> _Outcome:
    """The p-value of order ``low_order`` against ``high.order`` by ``method``."""
    if method == "auto":
        method = "conditional" if st.sparse else "g2"
    if method in ("g2", "pearson"):
        value = st.g2 if method == "g2" else st.x2
        return _Outcome(value, chi2_sf(value, st.df), method, None)
    t_obs = st.g2 if statistic == "g2" else st.x2
    if method == "conditional":
        t_tab, boot = conditional_statistics(high, low_order, statistic, n_boot, rng)
        return _Outcome(t_obs, mc_pvalue(t_tab, boot), method, boot)
    boot = bootstrap_statistics(enc, high, start, parameters, statistic, n_boot, rng,
                                low_order)
    return _Outcome(t_obs, mc_pvalue(t_obs, boot), method, boot)


def sparse_message(orders: list[str], method: str) -> str:
    """The warning of a test whose tables fail Cochran's rule."""
    why = ("the parametric bootstrap plugs in a fitted chain whose rare contexts are poorly "
           "estimated and rejects too often" if method == "bootstrap" else
           "the asymptotic chi-square p-values are unreliable (G2 rejects too often)")
    return (
        f"sparse tables in the test of {', '.join(orders)}: more than "
        f"{COCHRAN_SHARE:.0%} of the expected counts are below 5 or one is below 1 "
        f"(Cochran's rule), so {why}; use method='conditional' "
        "(markovtest --method conditional) or 'auto'"
    )


@dataclass(frozen=True)
class MarkovTestResults:
    """Result of a test of Markov order h against order h+1.

    Attributes
    ----------
    statistic : float
        G² (likelihood ratio) or Pearson X² statistic.
    df : int
        Degrees of freedom of the asymptotic chi-square distribution.
    pvalue : float
        Asymptotic chi-square p-value, or the Monte-Carlo p-value of the conditional test
        or the parametric bootstrap.
    method : str
        The method that made ``pvalue``: ``"g2"``, ``"pearson"``, ``"conditional"`` or
        ``"bootstrap"`` (``method="auto"`` resolves to ``"g2"`` or ``"conditional"``).
    order : int
        Order h of the null hypothesis.
    nobs : int
        Number of targets (every (h+2)-window of every trajectory).
    parameters : str
        Degrees-of-freedom convention.
    n_boot : int
        Number of Monte-Carlo replicates (0 for an asymptotic p-value).
    small_expected : float
        Share of the expected counts below 5 in the informative tables (Cochran's rule
        asks for at most 0.2).
    min_expected : float
        Smallest expected count in the informative tables (Cochran's rule: at least 1).
    sparse : bool
        Whether Cochran's rule fails, so that asymptotic p-values are unreliable.
    boot_statistics : numpy.ndarray or None
        The replicated statistics of a Monte-Carlo p-value.

    Examples
    --------
    >>> from markovtest import markov_test
    >>> res = markov_test([0, 1, 0, 1, 1, 0, 1, 0, 0, 1], order=0, random_state=0)
    >>> res.df, res.method, res.sparse
    (1, 'conditional', True)
    """

    statistic: float
    df: int
    pvalue: float
    method: str
    order: int
    nobs: int
    parameters: str
    n_boot: int = 0
    small_expected: float = 0.0
    min_expected: float = float("inf")
    sparse: bool = False
    boot_statistics: np.ndarray | None = field(default=None, repr=False, compare=False)


def _check_n_boot(n_boot: Any) -> int:
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 1:
        raise ValueError(f"n_boot must be a positive integer; got {n_boot!r}")
    return int(n_boot)


def _check_method(method: Any) -> TestMethod:
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}; "
                         f"got {method!r}")
    return cast(TestMethod, method)


def mc_generator(random_state: Any) -> np.random.Generator:
    """The generator of Monte-Carlo p-values: ``random_state`` itself if it is one,
    otherwise a stream of its seed independent of the fold assignment's."""
    if isinstance(random_state, np.random.Generator):
        return random_state
    if random_state is None:
        return np.random.default_rng()
    return np.random.default_rng(np.random.SeedSequence(random_state).spawn(1)[0])


def criterion_level(level: float, level_rule: str, n: int) -> float:
    """The level at which ``select_order``'s test criterion rejects, for ``n`` targets.

    ``"fixed"``: ``level``. ``"sqrt_n"``: ``level * min(1, sqrt(100 / n))``, Good's (1982)
    standardisation of a tail area to a sample of 100: a level that shrinks with the
    sample size, as consistent order selection by sequential tests requires (Poetscher
    1983: the level must go to 0, and more slowly than exponentially in n).

    Examples
    --------
    >>> from markovtest.order import criterion_level
    >>> criterion_level(0.05, "fixed", 10_000), criterion_level(0.05, "sqrt_n", 10_000)
    (0.05, 0.005)
    >>> criterion_level(0.05, "sqrt_n", 50)    # never above level
    0.05
    """
    if level_rule == "fixed":
        return level
    return level * min(1.0, float(np.sqrt(GOOD_N / n)))


def _check_level_rule(level_rule: Any) -> LevelRule:
    if level_rule not in LEVEL_RULES:
        raise ValueError(f"level_rule must be one of {', '.join(map(repr, LEVEL_RULES))}; "
                         f"got {level_rule!r}")
    return cast(LevelRule, level_rule)


def markov_test(
    data: Any,
    order: int = 1,
    method: TestMethod = "auto",
    actions: Any = None,
    action_context: ActionContext = "auto",
    parameters: Parameters = "observed",
    start: int | None = None,
    n_boot: int = 999,
    statistic: BootstrapStatistic = "g2",
    random_state: Any = None,
) -> MarkovTestResults:
    """Test a Markov chain of order h against order h+1 (Anderson & Goodman 1957).

    Both orders are fitted on the same targets: every (h+2)-window of every trajectory
    (windows never cross arms or missing values). For each order-h context ``c`` the
    counts ``N(c', x)`` of the order-(h+1) contexts ``c'`` extending it and the next
    state ``x`` form a contingency table; under the null ``c'`` and ``x`` are independent
    given ``c``, with expected counts ``N(c') N(c, x) / N(c)``.

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Discrete states.
    order : int, default=1
        Order h of the null hypothesis (0 tests independence against order 1).
    method : {"auto", "g2", "pearson", "conditional", "bootstrap"}, default="auto"
        ``"g2"``: likelihood-ratio statistic ``2 sum O log(O/E)``; ``"pearson"``:
        ``sum (O - E)^2 / E`` over cells with ``E > 0``; both with asymptotic chi-square
        p-values, and a :class:`~markovtest.SparseTableWarning` when the tables fail
        Cochran's rule (more than 20 % of the expected counts below 5, or one below 1).
        ``"conditional"``: the Monte-Carlo conditional test: every context's table is
        redrawn ``n_boot`` times with its margins fixed, and the p-value is
        ``(1 + #{T_b >= T}) / (n_boot + 1)``; it needs no df and keeps its level on
        sparse panels. ``"bootstrap"``: the parametric bootstrap p-value, simulating from
        the fitted order-h chain (shrunk toward lower orders, so that no transition
        observed at a lower order is impossible) with the same trajectory lengths, gaps,
        first states and actions. ``"auto"``: ``"g2"`` when Cochran's rule holds,
        ``"conditional"`` otherwise.
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel).
    action_context : {"auto", "none", "current", "history"}, default="auto"
        See :func:`markovtest.transition_counts`.
    parameters : {"full", "observed", "nonzero"}, default="observed"
        Degrees of freedom: ``"observed"`` sums ``(r_c - 1)(s_c - 1)`` over the order-h
        contexts, with ``r_c`` the observed extensions and ``s_c`` the observed next
        states of ``c`` (as R markovchain 0.11 ``verifyMarkovProperty`` and PyDTMC);
        ``"full"`` is ``(n_ctx(h+1) - n_ctx(h)) (k - 1)`` (every context possible);
        ``"nonzero"`` is the difference in non-zero estimated probabilities minus
        contexts (Berchtold & Raftery 2002); when that difference is below 1 (the larger
        model has no more non-zero probabilities: its zeros are sampling zeros) the
        ``"observed"`` df is used instead.
    start : int, optional
        First target index of every trajectory; default ``order + 1``.
    n_boot : int, default=999
        Monte-Carlo replicates of ``"conditional"`` and ``"bootstrap"``.
    statistic : {"g2", "pearson"}, default="g2"
        Statistic of the Monte-Carlo methods.
    random_state : int or numpy.random.Generator, optional
        Seed of the Monte-Carlo methods.

    Returns
    -------
    MarkovTestResults

    Raises
    ------
    ValueError
        If there is no (h+2)-window, or an argument is invalid.

    Warns
    -----
    SparseTableWarning
        With ``method`` ``"g2"``, ``"pearson"`` or ``"bootstrap"`` on tables that fail
        Cochran's rule.

    See Also
    --------
    select_order : Tests of every order, information criteria and held-out likelihood.

    Notes
    -----
    For ``order=1`` on one sequence with ``parameters="observed"`` the statistics, df and
    p-values of ``"g2"`` and ``"pearson"`` equal those of R markovchain 0.11
    ``verifyMarkovProperty(x, method="G")`` and ``method="Pearson"``; the test suite
    checks this on four data sets. On sparse tables G² is larger than its chi-square
    reference (the user guide's page "How far can you trust the tests?" measures it);
    the conditional test is the contingency-table form of the exact conditional tests
    for Markov chains (Besag & Mondal 2013), with the tables of different contexts
    treated as independent given their margins, as in Anderson & Goodman's asymptotics.

    Examples
    --------
    >>> from markovtest import markov_test
    >>> x = [0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 1, 0, 0, 1, 1, 1, 0]
    >>> res = markov_test(x, order=1, random_state=0)   # sparse: the conditional test
    >>> round(res.statistic, 3), res.df, res.method, res.pvalue
    (9.941, 2, 'conditional', 0.036)
    >>> round(res.small_expected, 2), res.sparse         # Cochran's rule fails
    (1.0, True)
    >>> import numpy as np
    >>> y = np.random.default_rng(0).integers(0, 2, size=500)
    >>> res = markov_test(y, order=1)                    # dense: asymptotic G2
    >>> res.method, round(res.pvalue, 3)
    ('g2', 0.329)
    >>> markov_test(y, order=1, method="bootstrap", n_boot=199, random_state=1).pvalue
    0.38
    """
    order = check_order(order)
    parameters = check_parameters(parameters)
    method = _check_method(method)
    if statistic not in ("g2", "pearson"):
        raise ValueError(f"statistic must be 'g2' or 'pearson'; got {statistic!r}")
    start = check_start(start, order + 1, "order + 1")
    n_boot = _check_n_boot(n_boot)
    enc = encode(data, actions, action_context)
    high = count(enc, order + 1, start)
    if high.n_targets == 0:
        raise ValueError(
            f"no {order + 2}-windows of consecutive observed states: the trajectories are "
            f"too short to test order {order} against {order + 1}"
        )
    st = nested_statistics(high, parameters)
    if method in WARNED and st.sparse:
        warnings.warn(sparse_message([f"{order} against {order + 1}"], method),
                      SparseTableWarning, stacklevel=2)
    out = run_test(enc, high, start, st, order, method, statistic, parameters, n_boot,
                   mc_generator(random_state))
    return MarkovTestResults(out.statistic, st.df, out.pvalue, out.method, order, st.nobs,
                            parameters, 0 if out.boot is None else n_boot,
                            st.small_expected, st.min_expected, st.sparse, out.boot)


#: Short headers of the summary table, and how each column is written (fixed point only).
_HEADERS = {
    "n_contexts": "contexts", "n_params": "params", "llf": "llf", "aic": "AIC", "bic": "BIC",
    "rel_nll_improvement": "rel NLL %", "cv_llf": "cv llf", "cv_nll_mean": "cv NLL/obs",
    "cv_rel_nll_improvement": "cv rel %", "g2": "G2", "x2": "X2", "df": "df",
    "p_g2": "p(G2)", "p_x2": "p(X2)", "small_expected": "E<5 %", "pvalue": "p",
    "p_vs_max": "p vs max", "n_groups": "groups", "p_mc": "p(MC)", "cv_se": "cv SE",
}
_PERCENT = ("rel_nll_improvement", "cv_rel_nll_improvement", "small_expected")
#: The summary's first block: the fit of each order; the tests of h-1 against h follow.
_FIT_COLUMNS = ("n_contexts", "n_params", "llf", "aic", "bic", "rel_nll_improvement",
                "cv_llf", "cv_nll_mean", "cv_rel_nll_improvement", "cv_se")


def _cell(name: str, value: Any) -> str:
    """One value in the summary's single number format: fixed point, never exponents."""
    if value is None or value is pd.NA or (isinstance(value, float) and np.isnan(value)):
        return ""
    if isinstance(value, str):
        return value
    if name in ("n_contexts", "n_params", "df") or isinstance(value, (int, np.integer)):
        return f"{int(value):d}"
    v = float(value)
    if name.startswith("p_") or name == "pvalue":
        return "<0.0001" if v < 1e-4 else f"{v:.4f}"
    if name in _PERCENT:
        return f"{100 * v:.2f}"
    if name == "cv_nll_mean":
        return f"{v:.4f}"
    return f"{v:.1f}"


def format_table(table: pd.DataFrame, width: int = 100) -> str:
    """The order table as text no wider than ``width``: fit columns, then test columns.

    Every number is fixed point (p-values to 4 decimals, ``<0.0001`` below; percentages to
    2; likelihoods and statistics to 1); a missing value is blank. Columns that do not fit
    continue in a further block, each block led by the order.

    Examples
    --------
    >>> from markovtest import select_order
    >>> from markovtest.order import format_table
    >>> res = select_order([0, 0, 1, 1] * 10, max_order=2, random_state=0)
    >>> print(format_table(res.table))
    order  contexts  params    llf   AIC   BIC  rel NLL %
        0         1       1  -26.3  54.6  56.2       0.00
        1         2       2  -26.3  56.6  59.8       0.00
        2         4       4    0.0   8.0  14.6     100.00
    <BLANKLINE>
    order    G2    X2  df    p(G2)    p(X2)  E<5 %       method       p  p vs max
        0                                                                  0.0010
        1   0.0   0.0   1   1.0000   1.0000   0.00           g2  1.0000    0.0010
        2  52.6  38.0   2  <0.0001  <0.0001  75.00  conditional  0.0010
    """
    names = [str(c) for c in table.columns]
    names = ([n for n in names if n in _FIT_COLUMNS]
             + [n for n in names if n not in _FIT_COLUMNS])
    cols = []
    for name in names:
        cells = [_cell(name, v) for v in table[name].tolist()]
        head = _HEADERS.get(name, name)
        w = max(len(head), *(len(c) for c in cells))
        cols.append((name, [head.rjust(w)] + [c.rjust(w) for c in cells]))
    index = [str(table.index.name or "")] + [str(i) for i in table.index]
    iw = max(len(i) for i in index)
    index = [i.rjust(iw) for i in index]
    blocks: list[list[list[str]]] = [[]]
    used = iw
    first_test = next((n for n in names if n not in _FIT_COLUMNS), None)
    for name, col in cols:
        if blocks[-1] and (used + 2 + len(col[0]) > width or name == first_test):
            blocks.append([])
            used = iw
        blocks[-1].append(col)
        used += 2 + len(col[0])
    out = []
    for block in blocks:
        lines = ["  ".join([index[r], *(c[r] for c in block)]).rstrip()
                 for r in range(len(index))]
        out.append("\n".join(lines))
    return "\n\n".join(out)


class OrderSelectionResults:
    """Orders 0..max_order of a Markov chain scored on a common sample.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per order: ``n_contexts`` (observed), ``n_params``, ``llf``, ``aic``,
        ``bic``, ``rel_nll_improvement`` (in-sample, relative to order 1), the test of
        order h-1 against h (``g2``, ``x2``, ``df``, their asymptotic ``p_g2`` and
        ``p_x2``, ``small_expected`` the share of expected counts below 5, ``method`` the
        method of ``pvalue``), ``p_vs_max`` the p-value of order h against ``max_order``,
        and with cross-validation ``cv_llf``, ``cv_nll_mean``,
        ``cv_rel_nll_improvement`` and ``cv_se`` (standard error of ``cv_llf`` of the
        best order minus that of h, paired over arms; 0 at the best order).
    selected : dict
        Order chosen by ``"aic"``, ``"bic"``, ``"test"`` (the smallest h whose test
        against ``max_order`` is not rejected at ``test_level``; ``max_order`` if every
        one is) and ``"cv"`` when cross-validation was run (by ``cv_rule``: the
        smallest order within one standard error of the best held-out log-likelihood,
        or the best).
    cv, cv_rule : int or None, str
        The arguments of :func:`select_order` (``cv_rule`` is None without ``cv``).
    level, level_rule : float, str
        The arguments of :func:`select_order`.
    test_level : float
        The level of the test criterion: ``markovtest.order.criterion_level`` of ``level``,
        ``level_rule`` and ``nobs``.
    method : str
        Test method asked for (``"auto"`` by default).
    n_boot : int
        Monte-Carlo replicates of the conditional and bootstrap tests.
    warnings : list of str
        Sparse-table warnings of asymptotic or bootstrap tests (also issued as
        :class:`~markovtest.SparseTableWarning`), printed by :meth:`summary`.
    nobs : int
        Number of targets, the same for every order.
    start : int
        Index of the first target of every trajectory.
    parameters : str
        Parameter-counting convention.
    counts : TransitionCounts
        Counts at ``max_order``; lower orders are its margins.

    Examples
    --------
    >>> from markovtest import select_order
    >>> res = select_order([0, 0, 1, 1] * 10, max_order=2)
    >>> res.nobs, res.selected["bic"]
    (38, 2)
    """

    def __init__(self, table: pd.DataFrame, selected: dict[str, int], counts: TransitionCounts,
                 start: int, parameters: str, cv: int | None, level: float,
                 method: str = "auto", n_boot: int = 0,
                 warnings: list[str] | None = None, level_rule: str = "fixed",
                 test_level: float | None = None, cv_rule: str | None = None) -> None:
        self.table = table
        self.selected = selected
        self.counts = counts
        self.nobs = counts.n_targets
        self.start = start
        self.parameters = parameters
        self.cv = cv
        self.cv_rule = cv_rule if cv else None
        self.level = level
        self.level_rule = level_rule
        self.test_level = level if test_level is None else test_level
        self.method = method
        self.n_boot = n_boot
        self.warnings = list(warnings or [])

    def __repr__(self) -> str:
        return (f"OrderSelectionResults(max_order={self.counts.order}, nobs={self.nobs}, "
                f"selected={self.selected})")

    def summary(self) -> str:
        """A printable report: the sample, the table and the selected orders.

        Examples
        --------
        >>> from markovtest import select_order
        >>> x = [0, 0, 1, 1] * 10
        >>> print(select_order(x, max_order=2).summary())  # doctest: +ELLIPSIS
        Markov order selection: 2 states, actions none, orders 0..2
        common sample: 38 targets from 1 arms, after the first 2 observations of each
        parameters: observed
        ...
        selected order: aic 2, bic 2, test 2
        """
        c = self.counts
        t = self.table
        head = [
            f"Markov order selection: {c.k} states, actions {c.action_context}, "
            f"orders 0..{c.order}",
            f"common sample: {self.nobs} targets from {c.n_arms} arms, after the first "
            f"{self.start} observations of each",
            f"parameters: {self.parameters}",
        ]
        if self.cv:
            head.append(f"held-out: {self.cv}-fold by arm, additive smoothing with back-off")
        head.append(self.test_description())
        head.append(self.criterion_description())
        if self.cv:
            head.append(self.cv_description())
        head += [f"warning: {w}" for w in self.warnings]
        sel = ", ".join(f"{k} {v}" for k, v in self.selected.items())
        return "\n".join([*head, format_table(t), f"selected order: {sel}"])

    def test_description(self) -> str:
        """One line: which method made the p-values of the ``pvalue`` and ``p_vs_max`` columns.

        Examples
        --------
        >>> from markovtest import select_order
        >>> select_order([0, 0, 1, 1] * 10, max_order=2, random_state=0).test_description()
        'tests (method auto): asymptotic G2 at order 1; conditional Monte-Carlo (B=999) at order 2'
        """
        used = self.table["method"].iloc[1:]
        parts = []
        for m in ("g2", "pearson", "conditional", "bootstrap"):
            orders = [str(h) for h, v in used.items() if v == m]
            if orders:
                name = {"g2": "asymptotic G2", "pearson": "asymptotic X2",
                        "conditional": f"conditional Monte-Carlo (B={self.n_boot})",
                        "bootstrap": f"parametric bootstrap (B={self.n_boot})"}[m]
                plural = "s" if len(orders) > 1 else ""
                parts.append(f"{name} at order{plural} {', '.join(orders)}")
        return f"tests (method {self.method}): " + "; ".join(parts or ["none"])

    def criterion_description(self) -> str:
        """One line: the rule and the level of ``selected["test"]``.

        Examples
        --------
        >>> import numpy as np
        >>> from markovtest import select_order
        >>> x = np.random.default_rng(0).integers(0, 2, size=2502)
        >>> select_order(x, max_order=2).criterion_description()
        'test criterion: smallest h not rejected vs H=2 at level 0.01 = 0.05 x sqrt(100/2500)'
        >>> select_order(x, max_order=2, level_rule="fixed").criterion_description()
        'test criterion: smallest h not rejected vs H=2 at level 0.05 (level_rule fixed)'
        """
        head = (f"test criterion: smallest h not rejected vs H={self.counts.order} at level "
                f"{self.test_level:.3g}")
        if self.level_rule == "fixed":
            return f"{head} (level_rule fixed)"
        if self.nobs <= GOOD_N:
            return f"{head} (level_rule sqrt_n: n <= {GOOD_N})"
        return f"{head} = {self.level:g} x sqrt(100/{self.nobs})"

    def cv_description(self) -> str:
        """One line: the rule of ``selected["cv"]`` (empty without cross-validation).

        Examples
        --------
        >>> from markovtest import select_order
        >>> x = [[0, 0, 1, 1] * 5] * 4
        >>> select_order(x, max_order=2, cv=2, random_state=0).cv_description()
        'cv criterion (cv_rule 1se): smallest h within one SE of the best (SE paired over arms)'
        >>> select_order(x, max_order=2, cv=2, cv_rule="max").cv_description()
        'cv criterion (cv_rule max): largest cv llf'
        """
        if not self.cv:
            return ""
        if self.cv_rule == "max":
            return "cv criterion (cv_rule max): largest cv llf"
        return ("cv criterion (cv_rule 1se): smallest h within one SE of the best "
                "(SE paired over arms)")

    def plot(self, ax: Any = None) -> Any:
        """Relative NLL improvement over order 1, in-sample and held-out (paper Figure 3).

        Orders 0..max_order on the x axis; the order chosen by each criterion is marked
        (AIC, BIC and the test on the in-sample curve, CV on the held-out one).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on; a new figure is made otherwise.

        Returns
        -------
        matplotlib.axes.Axes

        Examples
        --------
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> from markovtest import select_order
        >>> res = select_order([[0, 0, 1, 1] * 5] * 4, max_order=3, cv=2, random_state=0)
        >>> ax = res.plot()
        >>> ax.get_ylabel()
        'relative NLL improvement vs order 1 (%)'
        >>> ax.get_legend_handles_labels()[1][2:]
        ['AIC choice (h=2)', 'BIC choice (h=2)', 'test choice (h=2)', 'CV choice (h=2)']
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 3.8), layout="constrained")
        t = self.table   # every order, 0 included: a criterion may choose it
        curves = {"in-sample": 100 * t["rel_nll_improvement"]}
        ax.plot(t.index, curves["in-sample"], "o-", label="in-sample")
        if "cv_rel_nll_improvement" in t:
            curves["held-out"] = 100 * t["cv_rel_nll_improvement"]
            ax.plot(t.index, curves["held-out"], "s--",
                    label=f"held-out ({self.cv}-fold by arm)")
        # each criterion's choice on the curve it is read from: CV on the held-out one
        markers = {"aic": "^", "bic": "v", "test": "D", "cv": "*"}
        for name, h in self.selected.items():
            curve = curves["held-out" if name == "cv" else "in-sample"]
            ax.plot([h], [curve.loc[h]], markers.get(name, "X"), ms=12, mfc="none", mew=1.5,
                    label=f"{name.upper() if name != 'test' else 'test'} choice (h={h})")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_xlabel("order h")
        ax.set_ylabel("relative NLL improvement vs order 1 (%)")
        ax.set_xticks(list(t.index))
        ax.legend(fontsize="small", markerscale=0.7)
        return ax


def select_order(
    data: Any,
    max_order: int = 7,
    actions: Any = None,
    action_context: ActionContext = "auto",
    parameters: Parameters = "observed",
    start: int | None = None,
    cv: int | None = None,
    alpha: float = 0.5,
    level: float = 0.05,
    method: TestMethod = "auto",
    n_boot: int = 999,
    random_state: Any = None,
    level_rule: LevelRule = "sqrt_n",
    cv_rule: CVRule = "1se",
) -> OrderSelectionResults:
    """Score Markov chains of orders 0..max_order on a common sample and select one.

    **Common sample.** The first ``start`` observations of every trajectory (default
    ``max_order``) are conditioned on and never scored, and a target is scored only when
    the ``max_order`` states before it are observed, so every order is scored on the same
    targets and the likelihoods are comparable. ``AIC = -2 llf + 2 p``,
    ``BIC = -2 llf + p log(n)`` with ``n`` the number of targets.

    **Parameters and degrees of freedom.** ``"observed"`` (default) counts ``k - 1``
    parameters per observed context, and the test of h-1 against h uses
    ``sum_c (r_c - 1)(s_c - 1)`` over the observed tables (as R markovchain 0.11);
    ``"full"`` counts every possible context, ``n_ctx(h) (k - 1)``, with df
    ``(n_ctx(h) - n_ctx(h-1)) (k - 1)``; ``"nonzero"`` counts the non-zero estimated
    probabilities minus the observed contexts (Berchtold & Raftery 2002); a test whose
    "nonzero" df would be below 1 uses the "observed" df. On sparse tables the conventions
    can flip a conclusion; they agree when every context and transition is observed. The
    default ``method="auto"`` needs no df where the tables are sparse.

    **The test criterion.** ``selected["test"]`` is the smallest h whose test against
    ``max_order`` (Anderson & Goodman 1957, section 3.4: order h against order H on the
    tables of the order-h contexts, with ``G² = 2 (llf(H) - llf(h))``) is not rejected.
    The hypotheses "order <= h" are nested, so this fixed sequence needs no multiplicity
    correction: it selects an order above the true one p only when the test of the true
    null p against H rejects, with probability at most its level. Testing against
    ``max_order`` rather than h+1 keeps a dependence that skips a lag (s[t] on s[t-2]
    only) from stopping the search early. At a fixed level the criterion overshoots on a
    share ``level`` of data sets however large they are; by default
    (``level_rule="sqrt_n"``) the level shrinks with the number of targets n, to
    ``level * sqrt(100 / n)`` (Good 1982; 0.0071 at n = 5,000), which makes the
    criterion consistent (Poetscher 1983) while its critical values grow far more
    slowly than BIC's ``df log n``, so it keeps its power on sparse panels with many
    contexts. ``markovtest.order.criterion_level`` gives the level, ``summary()`` prints it.

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Discrete states.
    max_order : int, default=7
        Highest order.
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel).
    action_context : {"auto", "none", "current", "history"}, default="auto"
        See :func:`markovtest.transition_counts`.
    parameters : {"full", "observed", "nonzero"}, default="observed"
        Parameter-counting convention.
    start : int, optional
        First target index of every trajectory; default ``max_order``, at least that.
    cv : int, optional
        Number of folds over arms for the held-out log-likelihood (see
        :func:`markovtest.heldout_loglik` for the rule on unseen contexts).
    alpha : float, default=0.5
        Additive smoothing of the held-out predictions.
    level : float, default=0.05
        Significance level of the test criterion: with ``level_rule="fixed"`` order h is
        rejected against ``max_order`` when ``p_vs_max <= level``; with ``"sqrt_n"`` when
        ``p_vs_max <= level * min(1, sqrt(100 / n))`` (``level`` at 100 targets).
    method : {"auto", "g2", "pearson", "conditional", "bootstrap"}, default="auto"
        Method of the ``pvalue`` and ``p_vs_max`` columns (see
        :func:`markov_test`): ``"auto"`` is the asymptotic G² where the tables meet
        Cochran's rule and the Monte-Carlo conditional test elsewhere. ``"g2"``,
        ``"pearson"`` and ``"bootstrap"`` warn on sparse tables.
    n_boot : int, default=999
        Monte-Carlo replicates per test of the conditional and bootstrap methods. When a
        Monte-Carlo test enters the test criterion, ``1 / (n_boot + 1)`` must not exceed
        its level (999 resolves ``level_rule="sqrt_n"`` up to 250,000 targets).
    random_state : int or numpy.random.Generator, optional
        Seed of the fold assignment and of the Monte-Carlo tests (separate streams).
    level_rule : {"sqrt_n", "fixed"}, default="sqrt_n"
        How the test criterion's level follows from ``level`` and the number of targets
        (see ``markovtest.order.criterion_level``). On the simulated panels of the user guide's page
        "How far can you trust the tests?", ``"sqrt_n"`` finds the true order as often as
        BIC where BIC is right and keeps the test's power where BIC's penalty is too
        heavy; ``"fixed"`` overshoots on about ``level`` of the data sets.
    cv_rule : {"1se", "max"}, default="1se"
        How ``selected["cv"]`` follows from the held-out log-likelihoods (with ``cv``).
        ``"1se"``: the one-standard-error rule (Breiman, Friedman, Olshen & Stone 1984,
        section 3.4.3; Hastie, Tibshirani & Friedman 2009, section 7.10): with b the
        order of the largest ``cv_llf``, the smallest h with ``cv_llf[b] - cv_llf[h] <=
        cv_se[h]``, where ``cv_se[h] = sqrt(m) sd_i(l_i(b) - l_i(h))`` over the m arms
        with targets and ``l_i`` is arm i's held-out log-likelihood (the paired standard
        error of the difference, as for the pointwise ``elpd`` differences of Vehtari,
        Gelman & Gabry 2017; arms, not the few folds, are the independent units).
        ``"max"``: the order of the largest ``cv_llf``. On the simulated panels of
        "How far can you trust the tests?", ``"max"`` overshoots on 9.5-24.5 % of the
        two-symbol panels of order 1 and ``"1se"`` finds the true order at least as often
        as BIC on every sparse design.

    Returns
    -------
    OrderSelectionResults

    Raises
    ------
    ValueError
        If no trajectory is longer than ``start``, an argument is invalid, or ``n_boot``
        is too small for the level of a Monte-Carlo test in the criterion.

    Warns
    -----
    SparseTableWarning
        With ``method`` ``"g2"``, ``"pearson"`` or ``"bootstrap"`` when a test's tables
        fail Cochran's rule.

    See Also
    --------
    markov_test : One test of order h against h+1.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import select_order
    >>> rng = np.random.default_rng(0)
    >>> x = [0, 1]
    >>> for _ in range(3000):   # an order-2 chain: repeat s[t-1] with probability 0.9
    ...     x.append(x[-2] if rng.random() < 0.9 else 1 - x[-2])
    >>> res = select_order(x, max_order=4, random_state=0)
    >>> res.selected
    {'aic': 2, 'bic': 2, 'test': 2}
    >>> res.table[["llf", "n_params", "bic", "df", "method", "pvalue", "p_vs_max"]].round(3)
                llf  n_params       bic    df       method  pvalue  p_vs_max
    order
    0     -2075.811         1  4159.627  <NA>          NaN     NaN     0.001
    1     -2075.478         2  4166.968     1           g2   0.415     0.001
    2      -959.317         4  1950.658     2           g2   0.000     0.713
    3      -956.374         8  1976.794     4           g2   0.208     0.949
    4      -954.522        16  2037.134     8  conditional   0.949       NaN

    Order 0 against 1 is not rejected (``s[t]`` depends on ``s[t-2]`` only), but order 0
    and order 1 against order 4 are: the test criterion selects 2.
    """
    max_order = check_order(max_order, "max_order")
    parameters = check_parameters(parameters)
    start = check_start(start, max_order, "max_order")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1); got {level!r}")
    alpha = check_alpha(alpha)
    method = _check_method(method)
    n_boot = _check_n_boot(n_boot)
    level_rule = _check_level_rule(level_rule)
    rule = check_cv_rule(cv_rule)

    def check_n_boot(test_level: float, n: int, methods: tuple[str, ...]) -> None:
        if method in methods and 1 / (n_boot + 1) > test_level:
            scaled = "" if test_level == level else (
                f" (level_rule='sqrt_n' tests at {test_level:.3g} on {n} targets)")
            raise ValueError(
                f"n_boot={n_boot} (markovtest --n-boot) is too small for level={level}"
                f"{scaled}: the smallest Monte-Carlo p-value is 1/(n_boot + 1) = "
                f"{1 / (n_boot + 1):.3g}, so no test could reject; use n_boot >= "
                f"{int(np.ceil(1 / test_level)) - 1}"
            )

    # before reading the data (the level can only shrink), then at the level for n targets
    check_n_boot(level, 0, ("auto", "conditional", "bootstrap"))
    enc = encode(data, actions, action_context)
    top = count(enc, max_order, start)
    if top.n_targets == 0:
        raise ValueError(
            f"no targets: no trajectory has {max_order + 1} consecutive observed states at or "
            f"after index {start}; lower max_order or start"
        )
    test_level = criterion_level(level, level_rule, top.n_targets)
    check_n_boot(test_level, top.n_targets, ("conditional", "bootstrap"))
    rng = mc_generator(random_state)
    rows, sparse = [], []

    def test(high: TransitionCounts, low_order: int) -> tuple[NestedStatistics, _Outcome]:
        st = nested_statistics(high, parameters, low_order)
        if st.sparse and method in WARNED:
            sparse.append(f"{low_order} against {high.order}")
        return st, run_test(enc, high, start, st, low_order, method, "g2", parameters,
                            n_boot, rng)

    for h in range(max_order + 1):
        c = top.marginalize(h)
        llf = c.loglik()
        p = c.n_params(parameters)
        row: dict[str, Any] = {
            "n_contexts": len(c.contexts), "n_params": p, "llf": llf,
            "aic": -2 * llf + 2 * p, "bic": -2 * llf + p * np.log(c.n_targets),
        }
        if h >= 1:
            st, out = test(c, h - 1)
            row.update(g2=st.g2, x2=st.x2, df=st.df, p_g2=chi2_sf(st.g2, st.df),
                       p_x2=chi2_sf(st.x2, st.df), small_expected=st.small_expected,
                       method=out.method, pvalue=out.pvalue)
        rows.append(row)
    criterion_methods: set[str] = set()
    for h in range(max_order - 1):  # h = max_order - 1 against max_order is the last row's
        out = test(top, h)[1]
        rows[h]["p_vs_max"] = out.pvalue
        criterion_methods.add(out.method)
    if max_order >= 1:
        rows[max_order - 1]["p_vs_max"] = rows[max_order]["pvalue"]
        criterion_methods.add(rows[max_order]["method"])
    if criterion_methods & {"conditional", "bootstrap"}:  # "auto" chose a Monte-Carlo test
        check_n_boot(test_level, top.n_targets, ("auto",))
    table = pd.DataFrame(rows, index=pd.RangeIndex(max_order + 1, name="order"))
    table["df"] = table["df"].astype("Int64") if "df" in table else pd.NA
    for col in ("g2", "x2", "p_g2", "p_x2", "small_expected", "pvalue", "p_vs_max"):
        if col not in table:
            table[col] = np.nan
    if "method" not in table:
        table["method"] = None
    table = table[["n_contexts", "n_params", "llf", "aic", "bic", "g2", "x2", "df", "p_g2",
                   "p_x2", "small_expected", "method", "pvalue", "p_vs_max"]]
    if max_order >= 1:
        base = table.loc[1, "llf"]
        table["rel_nll_improvement"] = (table["llf"] - base) / -base if base else np.nan
    selected = {"aic": int(table["aic"].idxmin()), "bic": int(table["bic"].idxmin())}
    # the smallest order whose test against max_order is not rejected (Anderson & Goodman's
    # test of order h against order H): P(selected > true order) <= test_level
    kept = [h for h in range(max_order) if not table.loc[h, "p_vs_max"] <= test_level]
    selected["test"] = min(kept, default=max_order)
    notes = [sparse_message(sorted(set(sparse)), method)] if sparse else []
    if sparse:
        warnings.warn(notes[0], SparseTableWarning, stacklevel=2)
    if cv is not None:
        by_arm, n_arm = cv_loglik_by_arm(enc, max_order, start, cv, alpha, random_state)
        cv_llf = by_arm.sum(axis=0)
        table["cv_llf"] = cv_llf
        table["cv_nll_mean"] = -cv_llf / max(int(n_arm.sum()), 1)
        if max_order >= 1:
            with np.errstate(invalid="ignore"):  # -inf - -inf with alpha=0: NaN
                table["cv_rel_nll_improvement"] = (cv_llf - cv_llf[1]) / -cv_llf[1]
        selected["cv"], table["cv_se"] = cv_select(by_arm, n_arm, rule)
    return OrderSelectionResults(table, selected, top, start, parameters, cv, level, method,
                                 n_boot, notes, level_rule, test_level, rule)
