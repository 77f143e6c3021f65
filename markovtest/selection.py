"""Order selection over 0..max_order on a common sample: criteria, tests and held-out fit."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pandas as pd

from . import explain
from ._typing import (
    ActionContext,
    CVRule,
    LevelRule,
    Parameters,
    TestMethod,
)
from .chain import check_parameters
from .counts import (
    Encoded,
    TransitionCounts,
    check_level,
    check_order,
    check_start,
    count,
    encode,
)
from .exceptions import SparseTableWarning
from .explain import SampleFacts
from .heldout import check_alpha, check_cv_rule, cv_loglik_by_arm, cv_select
from .nested import (
    GOOD_N,
    WARNED,
    NestedStatistics,
    _Outcome,
    chi2_sf,
    nested_statistics,
    run_test,
    sparse_message,
)
from .order import (
    _check_level_rule,
    _check_method,
    _check_n_boot,
    criterion_level,
    mc_generator,
)
from .report import format_table
from .seeds import RandomState

__all__ = ["OrderSelectionResults", "select_order"]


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
    facts : markovtest.explain.SampleFacts
        What the data held and the common sample kept: transitions, gaps, idle arms.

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
                 test_level: float | None = None, cv_rule: str | None = None,
                 facts: SampleFacts | None = None) -> None:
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
        self.facts = facts

    def __repr__(self) -> str:
        return (f"OrderSelectionResults(max_order={self.counts.order}, nobs={self.nobs}, "
                f"selected={self.selected})")

    def summary(self, wording: str | explain.Wording = "python") -> str:
        """A printable report: the sample, the table, the selected orders and a verdict.

        After the sample's description come notes on what the common sample dropped, gaps,
        sparse tables and orders fitted from few targets; under the table a legend of its
        columns (each test row's hypotheses in words), the selected orders, the fitted
        transition probabilities of each chosen order and a verdict that reconciles the
        criteria (:func:`markovtest.explain.verdict`).

        Parameters
        ----------
        wording : {"python", "markovtest"} or markovtest.explain.Wording, default="python"
            The advice of the notes and the verdict as its reader acts on it (in Python, or
            from the ``markovtest`` command: ``markovtest.explain.WORDINGS``).

        Returns
        -------
        str

        Examples
        --------
        >>> from markovtest import select_order
        >>> x = [0, 0, 1, 1] * 10
        >>> print(select_order(x, max_order=2).summary())  # doctest: +ELLIPSIS
        Markov order selection: 2 states, actions none, orders 0..2
        common sample: 38 targets from 1 arm, after the first 2 observations of each
        parameters: observed
        ...
        selected order: aic 2, bic 2, test 2
        ...
        verdict: every criterion chooses order 2: the next state depends on the last 2 states: not
        first-order Markov.
        """
        if isinstance(wording, explain.Wording):
            words = wording
        elif isinstance(wording, str) and wording in explain.WORDINGS:
            words = explain.WORDINGS[wording]
        else:
            raise ValueError(f"wording must be one of {', '.join(map(repr, explain.WORDINGS))} "
                             f"or a markovtest.explain.Wording; got {wording!r}")
        c = self.counts
        t = self.table
        head = [
            f"Markov order selection: {c.k} states, actions {c.action_context}, "
            f"orders 0..{c.order}",
            f"common sample: {self.nobs} targets from {c.n_arms} "
            f"arm{'s' if c.n_arms != 1 else ''}, after the first {self.start} observations of "
            "each",
            f"parameters: {self.parameters}",
        ]
        if self.cv:
            head.append(f"held-out: {self.cv}-fold by arm, additive smoothing with back-off")
        head.append(self.test_description())
        head.append(self.criterion_description())
        if self.cv:
            head.append(self.cv_description())
        head += [f"warning: {w}" for w in self.warnings]
        if self.facts is not None:
            head += [line for note in explain.notes(self, words) for line in explain.wrap(note)]
        sel = ", ".join(f"{k} {v}" for k, v in self.selected.items())
        return "\n".join([*head, format_table(t), "", *explain.legend(self), "",
                          f"selected order: {sel}", *explain.probability_blocks(self, words), "",
                          *explain.wrap(explain.verdict(self, words.further), indent="")])

    def to_frame(self) -> pd.DataFrame:
        """The order table, one row per order 0..max_order: ``table`` itself.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> from markovtest import select_order
        >>> res = select_order([0, 0, 1, 1] * 10, max_order=2, random_state=0)
        >>> res.to_frame()[["n_params", "bic", "df", "pvalue"]].round(3)
               n_params     bic    df  pvalue
        order
        0             1  56.211  <NA>     NaN
        1             2  59.849     1   1.000
        2             4  14.550     2   0.001
        """
        return self.table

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
    random_state: RandomState = 0,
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
    random_state : int, numpy.random.Generator or None, default=0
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
    level = check_level(level)
    alpha = check_alpha(alpha)
    method = _check_method(method)
    n_boot = _check_n_boot(n_boot)
    level_rule = _check_level_rule(level_rule)
    rule = check_cv_rule(cv_rule)
    # before reading the data (the level can only shrink), then at the level for n targets
    _check_mc_level(method, n_boot, level, level, 0, ("auto", "conditional", "bootstrap"))
    enc = encode(data, actions, action_context)
    top = count(enc, max_order, start)
    if top.n_targets == 0:
        raise ValueError(
            f"no targets: no trajectory has {max_order + 1} consecutive observed states at or "
            f"after index {start}; lower max_order or start"
        )
    test_level = criterion_level(level, level_rule, top.n_targets)
    _check_mc_level(method, n_boot, level, test_level, top.n_targets, ("conditional", "bootstrap"))
    rows, sparse, criterion_methods = _order_rows(enc, top, start, parameters, method, n_boot,
                                                  mc_generator(random_state))
    if criterion_methods & {"conditional", "bootstrap"}:  # "auto" chose a Monte-Carlo test
        _check_mc_level(method, n_boot, level, test_level, top.n_targets, ("auto",))
    table = _order_table(rows, max_order)
    selected = _selected(table, max_order, test_level)
    notes = [sparse_message(sorted(set(sparse)), method)] if sparse else []
    if sparse:
        warnings.warn(notes[0], SparseTableWarning, stacklevel=2)
    if cv is not None:
        selected["cv"] = _add_cv(table, enc, max_order, start, cv, alpha, random_state, rule)
    return OrderSelectionResults(table, selected, top, start, parameters, cv, level, method,
                                 n_boot, notes, level_rule, test_level, rule,
                                 explain.sample_facts(enc, top, start))


def _check_mc_level(method: str, n_boot: int, level: float, test_level: float, n: int,
                    methods: tuple[str, ...]) -> None:
    """Refuse an ``n_boot`` whose smallest Monte-Carlo p-value is above ``test_level``."""
    if method in methods and 1 / (n_boot + 1) > test_level:
        scaled = "" if test_level == level else (
            f" (level_rule='sqrt_n' tests at {test_level:.3g} on {n} targets)")
        raise ValueError(
            f"n_boot={n_boot} (markovtest --n-boot) is too small for level={level}"
            f"{scaled}: the smallest Monte-Carlo p-value is 1/(n_boot + 1) = "
            f"{1 / (n_boot + 1):.3g}, so no test could reject; use n_boot >= "
            f"{int(np.ceil(1 / test_level)) - 1}"
        )


def _order_rows(enc: Encoded, top: TransitionCounts, start: int, parameters: str, method: str,
                n_boot: int, rng: np.random.Generator,
                ) -> tuple[list[dict[str, Any]], list[str], set[str]]:
    """The table rows of orders 0..max_order, the sparse tests and the criterion's methods."""
    max_order = top.order
    rows: list[dict[str, Any]] = []
    sparse: list[str] = []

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
    return rows, sparse, criterion_methods


def _order_table(rows: list[dict[str, Any]], max_order: int) -> pd.DataFrame:
    """The frame of ``_order_rows``: every column, in order, with the in-sample improvement."""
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
    return table


def _selected(table: pd.DataFrame, max_order: int, test_level: float) -> dict[str, int]:
    """The orders chosen by AIC, BIC and the test criterion at ``test_level``."""
    selected = {"aic": int(table["aic"].idxmin()), "bic": int(table["bic"].idxmin())}
    # the smallest order whose test against max_order is not rejected (Anderson & Goodman's
    # test of order h against order H): P(selected > true order) <= test_level
    kept = [h for h in range(max_order) if not table.loc[h, "p_vs_max"] <= test_level]
    selected["test"] = min(kept, default=max_order)
    return selected


def _add_cv(table: pd.DataFrame, enc: Encoded, max_order: int, start: int, cv: int,
            alpha: float, random_state: Any, rule: str) -> int:
    """Add the held-out columns to ``table`` and return the order ``cv_rule`` selects."""
    by_arm, n_arm = cv_loglik_by_arm(enc, max_order, start, cv, alpha, random_state)
    cv_llf = by_arm.sum(axis=0)
    table["cv_llf"] = cv_llf
    table["cv_nll_mean"] = -cv_llf / max(int(n_arm.sum()), 1)
    if max_order >= 1:
        with np.errstate(invalid="ignore"):  # -inf - -inf with alpha=0: NaN
            table["cv_rel_nll_improvement"] = (cv_llf - cv_llf[1]) / -cv_llf[1]
    selected, table["cv_se"] = cv_select(by_arm, n_arm, rule)
    return selected
