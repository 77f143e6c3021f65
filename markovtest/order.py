"""Tests of Markov order (h against h+1) and order selection over 0..max_order."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from . import _count_kernels as kern
from ._typing import ActionContext, BootstrapStatistic, Parameters, TestMethod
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
from .heldout import check_alpha, cv_loglik

__all__ = ["MarkovTestResult", "OrderSelectionResults", "markov_test", "select_order"]


@dataclass(frozen=True)
class NestedStatistics:
    g2: float
    x2: float
    df: int
    nobs: int


def nested_statistics(high: TransitionCounts, parameters: str) -> NestedStatistics:
    """G², Pearson X² and df of order ``high.order - 1`` against ``high.order``.

    Both orders are scored on the targets of ``high``. For each order-(h-1) context c the
    order-h contexts extending it form a contingency table (extension x next state); the
    expected count is ``N(c') N(c, x) / N(c)``.
    """
    h = high.order
    low = high.marginalize(h - 1)
    parent = np.searchsorted(low.contexts, high.contexts % context_width(high.k, h - 1,
                                                                          high.action_context))
    p_low = low.counts / low.counts.sum(axis=1, keepdims=True)
    obs = high.counts
    exp = obs.sum(axis=1, keepdims=True) * p_low[parent]
    pos = obs > 0
    g2 = 2.0 * float(np.sum(obs[pos] * np.log(obs[pos] / exp[pos])))
    epos = exp > 0
    x2 = float(np.sum((obs[epos] - exp[epos]) ** 2 / exp[epos]))
    if parameters == "observed":
        rows = np.bincount(parent, minlength=len(low.contexts))
        cols = np.count_nonzero(low.counts, axis=1)
        df = int(np.sum((rows - 1) * (cols - 1)))
    else:
        df = high.n_params(parameters) - low.n_params(parameters)
    return NestedStatistics(max(g2, 0.0), x2, df, high.n_targets)


def chi2_sf(statistic: float, df: int) -> float:
    """Upper-tail chi-square probability; NaN when df is 0 (nothing to test)."""
    return float(stats.chi2.sf(statistic, df)) if df > 0 else float("nan")


@dataclass(frozen=True)
class MarkovTestResult:
    """Result of a test of Markov order h against order h+1.

    Attributes
    ----------
    statistic : float
        G² (likelihood ratio) or Pearson X² statistic.
    df : int
        Degrees of freedom of the asymptotic chi-square distribution.
    pvalue : float
        Asymptotic chi-square p-value, or the parametric bootstrap p-value.
    method : str
        ``"g2"``, ``"pearson"`` or ``"bootstrap"``.
    order : int
        Order h of the null hypothesis.
    nobs : int
        Number of targets (every (h+2)-window of every trajectory).
    parameters : str
        Degrees-of-freedom convention.
    n_boot : int
        Number of bootstrap replicates (0 unless ``method="bootstrap"``).

    Examples
    --------
    >>> from markovtest import markov_test
    >>> res = markov_test([0, 1, 0, 1, 1, 0, 1, 0, 0, 1], order=0)
    >>> res.df, res.method
    (1, 'g2')
    """

    statistic: float
    df: int
    pvalue: float
    method: str
    order: int
    nobs: int
    parameters: str
    n_boot: int = 0
    boot_statistics: np.ndarray | None = field(default=None, repr=False, compare=False)


def _fitted_blocks(low: TransitionCounts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contexts and cumulative probabilities of orders h, h-1, ..., 0 for the simulator."""
    ctx, cum, offsets = [], [], [0]
    for j in range(low.order, -1, -1):
        c = low.marginalize(j)
        ctx.append(c.contexts)
        cum.append(np.cumsum(c.counts / c.counts.sum(axis=1, keepdims=True), axis=1))
        offsets.append(offsets[-1] + len(c.contexts))
    return np.concatenate(ctx), np.ascontiguousarray(np.vstack(cum)), np.asarray(offsets)


def bootstrap_statistics(
    enc: Encoded, high: TransitionCounts, start: int, parameters: str, statistic: str,
    n_boot: int, rng: np.random.Generator,
) -> np.ndarray:
    """Statistics of ``n_boot`` panels simulated from the fitted order-(h) chain.

    Every target of the test sample is redrawn sequentially from the fitted chain given
    the simulated past; all other observations (the first states of each run, states
    before a gap) and all actions stay as observed.
    """
    h = high.order - 1
    low = high.marginalize(h)
    ctx, cum, offsets = _fitted_blocks(low)
    out = np.empty(n_boot)
    for b in range(n_boot):
        sim = kern.simulate_chain(enc.codes, enc.acts, enc.k, high.order, _MODES[enc.mode],
                                  start, h, ctx, cum, offsets, rng.random(high.n_targets))
        sim_enc = Encoded(sim, enc.acts, enc.k, enc.labels, enc.mode, enc.n_arms)
        st = nested_statistics(count(sim_enc, high.order, start), parameters)
        out[b] = st.g2 if statistic == "g2" else st.x2
    return out


def _check_n_boot(n_boot: Any) -> int:
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 1:
        raise ValueError(f"n_boot must be a positive integer; got {n_boot!r}")
    return int(n_boot)


def markov_test(
    data: Any,
    order: int = 1,
    method: TestMethod = "g2",
    actions: Any = None,
    action_context: ActionContext = "auto",
    parameters: Parameters = "observed",
    start: int | None = None,
    n_boot: int = 999,
    statistic: BootstrapStatistic = "g2",
    random_state: Any = None,
) -> MarkovTestResult:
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
    method : {"g2", "pearson", "bootstrap"}, default="g2"
        ``"g2"``: likelihood-ratio statistic ``2 sum O log(O/E)``; ``"pearson"``:
        ``sum (O - E)^2 / E`` over cells with ``E > 0``; both with asymptotic chi-square
        p-values. ``"bootstrap"``: the parametric bootstrap p-value of ``statistic``,
        ``(1 + #{T_b >= T}) / (n_boot + 1)``, simulating from the fitted order-h chain with
        the same trajectory lengths, gaps and actions; use it for sparse tables.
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
        contexts (Berchtold & Raftery 2002).
    start : int, optional
        First target index of every trajectory; default ``order + 1``.
    n_boot : int, default=999
        Bootstrap replicates.
    statistic : {"g2", "pearson"}, default="g2"
        Statistic used by the bootstrap.
    random_state : int or numpy.random.Generator, optional
        Seed of the bootstrap.

    Returns
    -------
    MarkovTestResult

    Raises
    ------
    ValueError
        If there is no (h+2)-window, or an argument is invalid.

    See Also
    --------
    select_order : Tests of every order, information criteria and held-out likelihood.

    Notes
    -----
    For ``order=1`` on one sequence with ``parameters="observed"`` the statistics, df and
    p-values equal those of R markovchain 0.11 ``verifyMarkovProperty(x, method="G")`` and
    ``method="Pearson"``; the test suite checks this on four data sets.

    Examples
    --------
    >>> from markovtest import markov_test
    >>> x = [0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 1, 0, 0, 1, 1, 1, 0]
    >>> res = markov_test(x, order=1)
    >>> round(res.statistic, 3), res.df, round(res.pvalue, 4)
    (9.941, 2, 0.0069)
    >>> markov_test(x, order=1, method="bootstrap", n_boot=199, random_state=1).pvalue
    0.025
    """
    order = check_order(order)
    parameters = check_parameters(parameters)
    if method not in ("g2", "pearson", "bootstrap"):
        raise ValueError(f"method must be 'g2', 'pearson' or 'bootstrap'; got {method!r}")
    if statistic not in ("g2", "pearson"):
        raise ValueError(f"statistic must be 'g2' or 'pearson'; got {statistic!r}")
    start = check_start(start, order + 1, "order + 1")
    enc = encode(data, actions, action_context)
    high = count(enc, order + 1, start)
    if high.n_targets == 0:
        raise ValueError(
            f"no {order + 2}-windows of consecutive observed states: the trajectories are "
            f"too short to test order {order} against {order + 1}"
        )
    st = nested_statistics(high, parameters)
    if method == "bootstrap":
        n_boot = _check_n_boot(n_boot)
        t_obs = st.g2 if statistic == "g2" else st.x2
        boot = bootstrap_statistics(enc, high, start, parameters, statistic, n_boot,
                                    np.random.default_rng(random_state))
        # a relative tolerance keeps replicates equal to the observed value counted as >=
        pval = (1 + int(np.sum(boot >= t_obs * (1 - 1e-10)))) / (n_boot + 1)
        return MarkovTestResult(t_obs, st.df, pval, method, order, st.nobs, parameters,
                                n_boot, boot)
    value = st.g2 if method == "g2" else st.x2
    return MarkovTestResult(value, st.df, chi2_sf(value, st.df), method, order, st.nobs,
                            parameters)


#: Short headers of the summary table, and how each column is written (fixed point only).
_HEADERS = {
    "n_contexts": "contexts", "n_params": "params", "llf": "llf", "aic": "AIC", "bic": "BIC",
    "rel_nll_improvement": "rel NLL %", "cv_llf": "cv llf", "cv_nll_mean": "cv NLL/obs",
    "cv_rel_nll_improvement": "cv rel %", "g2": "G2", "x2": "X2", "df": "df",
    "p_g2": "p(G2)", "p_x2": "p(X2)", "small_expected": "E<5 %", "pvalue": "p",
    "p_vs_max": "p vs max", "n_groups": "groups", "p_mc": "p(MC)",
}
_PERCENT = ("rel_nll_improvement", "cv_rel_nll_improvement", "small_expected")
#: The summary's first block: the fit of each order; the tests of h-1 against h follow.
_FIT_COLUMNS = ("n_contexts", "n_params", "llf", "aic", "bic", "rel_nll_improvement",
                "cv_llf", "cv_nll_mean", "cv_rel_nll_improvement")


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
    >>> print(format_table(select_order([0, 0, 1, 1] * 10, max_order=2).table))
    order  contexts  params    llf   AIC   BIC  rel NLL %
        0         1       1  -26.3  54.6  56.2       0.00
        1         2       2  -26.3  56.6  59.8       0.00
        2         4       4    0.0   8.0  14.6     100.00
    <BLANKLINE>
    order    G2    X2  df    p(G2)    p(X2)
        0
        1   0.0   0.0   1   1.0000   1.0000
        2  52.6  38.0   2  <0.0001  <0.0001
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
        order h-1 against h (``g2``, ``x2``, ``df``, ``p_g2``, ``p_x2``), and with
        cross-validation ``cv_llf``, ``cv_nll_mean`` and ``cv_rel_nll_improvement``.
    selected : dict
        Order chosen by ``"aic"``, ``"bic"``, ``"test"`` (the highest h whose test
        against h-1 is rejected at ``level``; 0 if none is) and ``"cv"`` (largest held-out
        log-likelihood) when cross-validation was run.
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
                 start: int, parameters: str, cv: int | None, level: float) -> None:
        self.table = table
        self.selected = selected
        self.counts = counts
        self.nobs = counts.n_targets
        self.start = start
        self.parameters = parameters
        self.cv = cv
        self.level = level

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
        sel = ", ".join(f"{k} {v}" for k, v in self.selected.items())
        return "\n".join([*head, format_table(t), f"selected order: {sel}"])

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
    random_state: Any = None,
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
    probabilities minus the observed contexts (Berchtold & Raftery 2002). On sparse tables
    they can flip a conclusion; they agree when every context and transition is observed.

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
        Significance level of the sequential test choice.
    random_state : int or numpy.random.Generator, optional
        Seed of the fold assignment.

    Returns
    -------
    OrderSelectionResults

    Raises
    ------
    ValueError
        If no trajectory is longer than ``start``, or an argument is invalid.

    See Also
    --------
    markov_test : One test of order h against h+1, with a bootstrap option.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import select_order
    >>> rng = np.random.default_rng(0)
    >>> x = [0, 1]
    >>> for _ in range(3000):   # an order-2 chain: repeat s[t-1] with probability 0.9
    ...     x.append(x[-2] if rng.random() < 0.9 else 1 - x[-2])
    >>> res = select_order(x, max_order=4)
    >>> res.selected
    {'aic': 2, 'bic': 2, 'test': 2}
    >>> res.table[["llf", "n_params", "bic", "df", "p_g2"]].round(3)
                llf  n_params       bic    df   p_g2
    order
    0     -2075.811         1  4159.627  <NA>    NaN
    1     -2075.478         2  4166.968     1  0.415
    2      -959.317         4  1950.658     2  0.000
    3      -956.374         8  1976.794     4  0.208
    4      -954.522        16  2037.134     8  0.883
    """
    max_order = check_order(max_order, "max_order")
    parameters = check_parameters(parameters)
    start = check_start(start, max_order, "max_order")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1); got {level!r}")
    alpha = check_alpha(alpha)
    enc = encode(data, actions, action_context)
    top = count(enc, max_order, start)
    if top.n_targets == 0:
        raise ValueError(
            f"no targets: no trajectory has {max_order + 1} consecutive observed states at or "
            f"after index {start}; lower max_order or start"
        )
    rows = []
    for h in range(max_order + 1):
        c = top.marginalize(h)
        llf = c.loglik()
        p = c.n_params(parameters)
        row: dict[str, Any] = {
            "n_contexts": len(c.contexts), "n_params": p, "llf": llf,
            "aic": -2 * llf + 2 * p, "bic": -2 * llf + p * np.log(c.n_targets),
        }
        if h >= 1:
            st = nested_statistics(c, parameters)
            row.update(g2=st.g2, x2=st.x2, df=st.df, p_g2=chi2_sf(st.g2, st.df),
                       p_x2=chi2_sf(st.x2, st.df))
        rows.append(row)
    table = pd.DataFrame(rows, index=pd.RangeIndex(max_order + 1, name="order"))
    table["df"] = table["df"].astype("Int64") if "df" in table else pd.NA
    for col in ("g2", "x2", "p_g2", "p_x2"):
        if col not in table:
            table[col] = np.nan
    table = table[["n_contexts", "n_params", "llf", "aic", "bic", "g2", "x2", "df", "p_g2",
                   "p_x2"]]
    if max_order >= 1:
        base = table.loc[1, "llf"]
        table["rel_nll_improvement"] = (table["llf"] - base) / -base if base else np.nan
    selected = {"aic": int(table["aic"].idxmin()), "bic": int(table["bic"].idxmin())}
    rejected = [h for h in range(1, max_order + 1) if table.loc[h, "p_g2"] < level]
    selected["test"] = max(rejected, default=0)
    if cv is not None:
        cv_llf, n_cv = cv_loglik(enc, max_order, start, cv, alpha, random_state)
        table["cv_llf"] = cv_llf
        table["cv_nll_mean"] = -cv_llf / max(n_cv, 1)
        if max_order >= 1:
            table["cv_rel_nll_improvement"] = (cv_llf - cv_llf[1]) / -cv_llf[1]
        selected["cv"] = int(np.argmax(cv_llf))
    return OrderSelectionResults(table, selected, top, start, parameters, cv, level)
