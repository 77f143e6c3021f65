"""One test of Markov order: h against h+1 (or any lower order), with its p-value."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import pandas as pd

from ._typing import (
    ActionContext,
    BootstrapStatistic,
    LevelRule,
    Parameters,
    TestMethod,
)
from .chain import check_parameters
from .counts import (
    check_method,
    check_order,
    check_start,
    count,
    encode,
)
from .exceptions import SparseTableWarning
from .nested import (
    GOOD_N,
    LEVEL_RULES,
    METHODS,
    WARNED,
    nested_statistics,
    run_test,
    sparse_message,
)
from .report import format_test, result_frame
from .seeds import RandomState

__all__ = ["MarkovTestResults", "markov_test"]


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

    def summary(self) -> str:
        """A printable report: the hypotheses, the sample, the statistic and its p-value.

        Returns
        -------
        str

        Examples
        --------
        >>> from markovtest import markov_test
        >>> x = [0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 1, 0, 0, 1, 1, 1, 0]
        >>> print(markov_test(x, order=1, random_state=0).summary())
        Markov order test: order 1 against order 2 (method conditional)
        targets: 18   parameters: observed
        statistic: 9.9412   df: 2   p-value: 0.0360 (conditional Monte-Carlo, B=999)
        expected counts below 5: 100.0 %, smallest 1.5 (Cochran's rule fails)
        """
        return "\n".join([
            f"Markov order test: order {self.order} against order {self.order + 1} "
            f"(method {self.method})",
            *format_test(self, {"g2": "G2", "pearson": "X2"}.get(self.method, "statistic")),
        ])

    def to_frame(self) -> pd.DataFrame:
        """The test as a one-row table: ``statistic``, ``pvalue``, ``df``, then ``method``,
        ``order``, ``nobs``, ``parameters``, ``n_boot``, ``small_expected``,
        ``min_expected`` and ``sparse`` (the replicates are left out).

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> from markovtest import markov_test
        >>> res = markov_test([0, 1, 0, 1, 1, 0, 1, 0, 0, 1], order=0, random_state=0)
        >>> res.to_frame()[["statistic", "pvalue", "df", "method", "nobs"]].round(3)
           statistic  pvalue  df       method  nobs
        0      2.863   0.199   1  conditional     9
        """
        return result_frame(self)


def _check_n_boot(n_boot: Any) -> int:
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 1:
        raise ValueError(f"n_boot must be a positive integer; got {n_boot!r}")
    return int(n_boot)


def _check_method(method: Any) -> TestMethod:
    return cast(TestMethod, check_method(method, METHODS))


def _check_statistic(statistic: Any) -> BootstrapStatistic:
    """Validate the statistic of the Monte-Carlo methods: ``"g2"`` or ``"pearson"``."""
    if statistic not in ("g2", "pearson"):
        raise ValueError(f"statistic must be 'g2' or 'pearson'; got {statistic!r}")
    return cast(BootstrapStatistic, statistic)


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
    random_state: RandomState = 0,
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
        states of ``c`` (as R markovchain 0.11 ``verifyMarkovProperty``);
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
    random_state : int, numpy.random.Generator or None, default=0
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
    statistic = _check_statistic(statistic)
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
