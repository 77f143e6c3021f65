"""Markov order given covariates: nested multinomial logistic regressions of the next state.

The order-h model here is a logistic regression of ``s[t+1]`` on the full set of order-h
context indicators (so that without covariates it is the saturated order-h chain) plus
covariates: static arm features, actions, a time trend, time-varying arrays. Order h
against h+1 is a likelihood-ratio test and a Wald test with standard errors clustered by
arm; :func:`covariate_select_order` scores orders 0..max_order on a common sample.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, cast

import numpy as np
import pandas as pd
from scipy import stats

from ._typing import ActionContext
from .counts import check_level, check_order
from .logit_design import build_sample, fit_order
from .report import format_selected, format_table

__all__ = ["CovariateOrderResult", "CovariateSelectionResults", "covariate_order_test",
           "covariate_select_order"]

CovType = Literal["auto", "cluster", "nonrobust"]


@dataclass(frozen=True)
class CovariateOrderResult:
    """Test of Markov order h against h+1 given covariates (nested logistic regressions).

    Attributes
    ----------
    statistic : float
        Likelihood-ratio statistic ``2 (llf(h+1) - llf(h))``.
    pvalue : float
        Its asymptotic chi-square p-value.
    df : int
        Its degrees of freedom: the extra context parameters of order h+1.
    wald, wald_pvalue : float
        Wald statistic of the extra context coefficients with the ``cov_type`` covariance
        and its chi-square p-value (NaN when the covariance cannot test them, see
        ``note``).
    wald_df : int
        Degrees of freedom of the Wald test.
    order : int
        Order h of the null hypothesis.
    nobs : int
        Targets scored by both models.
    n_dropped : int
        Targets of the sample left out because a covariate is missing there.
    covariates : tuple of str
        The covariates' columns in the regressions.
    llf_null, llf_alt : float
        Log-likelihoods of orders h and h+1.
    cov_type : str
        ``"cluster"`` (by arm) or ``"nonrobust"``.
    n_clusters : int
        Arms with targets.
    note : str
        Why the Wald test is missing, or empty.

    Examples
    --------
    >>> from markovtest import covariate_order_test
    >>> x = [[0, 1, 1, 0, 1, 0, 0, 1, 1, 0], [1, 1, 0, 0, 1, 0, 1, 1, 0, 1],
    ...      [0, 0, 1, 1, 1, 0, 1, 0, 0, 1], [1, 0, 1, 1, 0, 0, 1, 0, 1, 1]]
    >>> res = covariate_order_test(x, order=0)
    >>> res.df, res.nobs, res.cov_type
    (1, 36, 'cluster')
    """

    statistic: float
    pvalue: float
    df: int
    wald: float
    wald_pvalue: float
    wald_df: int
    order: int
    nobs: int
    n_dropped: int
    covariates: tuple[str, ...]
    llf_null: float
    llf_alt: float
    cov_type: str
    n_clusters: int
    note: str = ""

    def summary(self) -> str:
        """A printable report: the models, the sample and both tests.

        Examples
        --------
        >>> from markovtest import covariate_order_test
        >>> x = [[0, 1, 1, 0, 1, 0, 0, 1, 1, 0], [1, 1, 0, 0, 1, 0, 1, 1, 0, 1],
        ...      [0, 0, 1, 1, 1, 0, 1, 0, 0, 1], [1, 0, 1, 1, 0, 0, 1, 0, 1, 1]]
        >>> print(covariate_order_test(x, order=0, covariates=["trend"]).summary())
        Markov order test given covariates: order 0 against order 1
        covariates: trend
        targets: 36 (0 left out for a missing covariate), 4 arms
        log-likelihood: order 0 -24.7222, order 1 -23.2288
        LR: 2.9867   df: 1   p-value: 0.08395
        Wald (cluster-robust by arm): 16.3960   df: 1   p-value: 5.139e-05
        """
        cov = ("cluster-robust by arm" if self.cov_type == "cluster"
               else "model-based standard errors")
        wald = (f"Wald ({cov}): {self.wald:.4f}   df: {self.wald_df}   p-value: "
                f"{self.wald_pvalue:.4g}" if np.isfinite(self.wald) else
                f"Wald ({cov}): not available: {self.note}")
        return "\n".join([
            f"Markov order test given covariates: order {self.order} against order "
            f"{self.order + 1}",
            f"covariates: {', '.join(self.covariates) or 'none'}",
            f"targets: {self.nobs} ({self.n_dropped} left out for a missing covariate), "
            f"{self.n_clusters} arms",
            f"log-likelihood: order {self.order} {self.llf_null:.4f}, order "
            f"{self.order + 1} {self.llf_alt:.4f}",
            f"LR: {self.statistic:.4f}   df: {self.df}   p-value: {self.pvalue:.4g}",
            wald,
        ])

    def to_frame(self) -> pd.DataFrame:
        """The test as a one-row table (the covariates joined by commas).

        Examples
        --------
        >>> from markovtest import covariate_order_test
        >>> x = [[0, 1, 1, 0, 1, 0, 0, 1, 1, 0], [1, 1, 0, 0, 1, 0, 1, 1, 0, 1],
        ...      [0, 0, 1, 1, 1, 0, 1, 0, 0, 1], [1, 0, 1, 1, 0, 0, 1, 0, 1, 1]]
        >>> res = covariate_order_test(x, order=0)
        >>> res.to_frame()[["statistic", "pvalue", "df", "wald_pvalue"]].round(3)
           statistic  pvalue  df  wald_pvalue
        0        3.0   0.083   1          0.0
        """
        row = dict(self.__dict__)
        row["covariates"] = ", ".join(self.covariates)
        return pd.DataFrame([row])


class CovariateSelectionResults:
    """Orders 0..max_order of the covariate-adjusted chain on a common sample.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per order: ``nobs``, ``n_params``, ``llf``, ``aic``, ``bic``, the test of
        h-1 against h (``lr``, ``df``, ``p_lr``; ``wald``, ``wald_df``, ``p_wald``) and
        ``note`` (why an order or a Wald test could not be estimated).
    selected : dict
        Order chosen by ``"aic"``, ``"bic"``, ``"lr"`` and ``"wald"`` (the highest h
        whose test against h-1 rejects at ``level``; 0 if none does). Orders that could
        not be estimated are not candidates.
    covariates : tuple of str
        The covariates' columns.
    cov_type : str
        Covariance of the Wald tests.
    n_dropped : int
        Targets left out because a covariate is missing.

    Examples
    --------
    >>> from markovtest import covariate_select_order
    >>> x = [[0, 1, 1, 0, 1, 0, 0, 1, 1, 0], [1, 1, 0, 0, 1, 0, 1, 1, 0, 1],
    ...      [0, 0, 1, 1, 1, 0, 1, 0, 0, 1], [1, 0, 1, 1, 0, 0, 1, 0, 1, 1]]
    >>> res = covariate_select_order(x, max_order=1)
    >>> res.table["nobs"].tolist()
    [36, 36]
    """

    def __init__(self, table: pd.DataFrame, selected: dict[str, int],
                 covariates: tuple[str, ...], cov_type: str, n_clusters: int,
                 n_dropped: int, start: int) -> None:
        self.table = table
        self.selected = selected
        self.covariates = covariates
        self.cov_type = cov_type
        self.n_clusters = n_clusters
        self.n_dropped = n_dropped
        self.start = start

    def __repr__(self) -> str:
        return (f"CovariateSelectionResults(max_order={len(self.table) - 1}, "
                f"covariates={list(self.covariates)}, selected={self.selected})")

    def summary(self) -> str:
        """A printable report: the sample, the covariates, the table and the choices.

        Examples
        --------
        >>> from markovtest import covariate_select_order
        >>> x = [[0, 1, 1, 0, 1, 0, 0, 1, 1, 0], [1, 1, 0, 0, 1, 0, 1, 1, 0, 1],
        ...      [0, 0, 1, 1, 1, 0, 1, 0, 0, 1], [1, 0, 1, 1, 0, 0, 1, 0, 1, 1]]
        >>> print(covariate_select_order(x, max_order=1).summary())  # doctest: +ELLIPSIS
        Markov order selection given covariates: orders 0..1, covariates none
        common sample: 36 targets from 4 arms after the first 1 observations of each ...
        Wald tests: cluster-robust by arm (4 arms)
        order  params    llf   AIC   BIC
            0       1  -24.7  51.5  53.0
            1       2  -23.2  50.5  53.6
        <BLANKLINE>
        order  targets   LR  df   p(LR)  Wald  Wald df  p(Wald)
            0       36
            1       36  3.0   1  0.0833  16.4        1  <0.0001
        selected order: aic 1, bic 0, lr 0, wald 1
        """
        cov = (f"cluster-robust by arm ({self.n_clusters} arms)" if self.cov_type == "cluster"
               else "model-based standard errors")
        t = self.table
        notes = [f"order {h}: {n}" for h, n in t["note"].items() if n]
        return "\n".join([
            f"Markov order selection given covariates: orders 0..{len(t) - 1}, covariates "
            f"{', '.join(self.covariates) or 'none'}",
            f"common sample: {int(t['nobs'].iloc[0])} targets from {self.n_clusters} arms "
            f"after the first {self.start} observations of each ({self.n_dropped} left out "
            "for a missing covariate)",
            f"Wald tests: {cov}",
            format_table(t.drop(columns="note")),
            *notes,
            format_selected(self.selected),
        ])

    def to_frame(self) -> pd.DataFrame:
        """The order table: ``table`` itself.

        Examples
        --------
        >>> from markovtest import covariate_select_order
        >>> x = [[0, 1, 1, 0, 1, 0, 0, 1, 1, 0], [1, 1, 0, 0, 1, 0, 1, 1, 0, 1],
        ...      [0, 0, 1, 1, 1, 0, 1, 0, 0, 1], [1, 0, 1, 1, 0, 0, 1, 0, 1, 1]]
        >>> covariate_select_order(x, max_order=1).to_frame().columns.tolist()[:5]
        ['nobs', 'n_params', 'llf', 'aic', 'bic']
        """
        return self.table


def _check_cov_type(cov_type: Any, arm: np.ndarray) -> tuple[str, int]:
    if cov_type not in ("auto", "cluster", "nonrobust"):
        raise ValueError(f"cov_type must be 'auto', 'cluster' or 'nonrobust'; got {cov_type!r}")
    n_clusters = len(np.unique(arm))
    if cov_type == "auto":
        cov_type = "cluster" if n_clusters > 1 else "nonrobust"
    if cov_type == "cluster" and n_clusters < 2:
        raise ValueError("cov_type='cluster' needs targets from at least two arms; got "
                         f"{n_clusters}")
    return cast(str, cov_type), n_clusters


def covariate_order_test(
    data: Any,
    order: int = 1,
    covariates: Sequence[str] = (),
    actions: Any = None,
    action_context: ActionContext = "auto",
    start: int | None = None,
    covariate_data: Mapping[str, Any] | None = None,
    cov_type: CovType = "auto",
) -> CovariateOrderResult:
    """Test Markov order h against h+1 given covariates, by nested logistic regressions.

    Both models regress the next state ``s[t+1]`` (multinomial logit, statsmodels
    ``MNLogit``; ``Logit`` for two states) on indicators of every observed context and on
    the covariates: order h on the order-h contexts, order h+1 on the order-(h+1)
    contexts, written as the order-h indicators plus one indicator per further extension
    of each order-h context, so that order h is order h+1 with those coefficients zero.
    Without covariates both models are saturated and their log-likelihoods are the
    counts-based chains' (:func:`markovtest.fit_chain`): the likelihood-ratio test is
    then :func:`markovtest.markov_test`'s G² on the same targets. With covariates, the
    test asks whether s[t-h] helps predict s[t+1] once the covariates are known: a
    covariate that moves every arm's transitions (a trend, a treatment) is otherwise
    read as memory.

    An arm's transitions are not independent draws, so besides the likelihood ratio
    (which treats targets as independent given the model) the extra context coefficients
    get a Wald test with standard errors clustered by arm (statsmodels
    ``cov_type="cluster"``); it needs more arms than restrictions.

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Discrete states.
    order : int, default=1
        Order h of the null hypothesis.
    covariates : sequence of str, default=()
        Names of the covariates added to both models: a column of the panel's static
        ``features`` (numeric as is, other columns as indicators of all but the first
        level), ``"a[t]"`` (the action taken before ``s[t+1]``) or ``"a[t-j]"`` (j steps
        earlier) as a main effect, ``"trend"`` (the target's step divided by
        ``n_steps - 1``), or a key of ``covariate_data``. A target where a covariate is
        missing is left out of both models and counted in ``n_dropped``.
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel).
    action_context : {"auto", "none", "current", "history"}, default="auto"
        How actions enter the *context* (interacting with the states, as in
        :func:`markovtest.transition_counts`); use ``"none"`` with the covariate
        ``"a[t]"`` for an additive action effect instead.
    start : int, optional
        First target index of every trajectory; default ``order + 1``.
    covariate_data : mapping of str to array-like of shape (n_arms, n_steps), optional
        Time-varying covariates; the value at step t enters the model of ``s[t+1]``.
    cov_type : {"auto", "cluster", "nonrobust"}, default="auto"
        Covariance of the Wald test: ``"cluster"`` by arm or the model-based one;
        ``"auto"`` clusters when more than one arm has targets.

    Returns
    -------
    CovariateOrderResult

    Raises
    ------
    ValueError
        If a covariate is unknown, there are no targets, a model cannot be estimated (an
        empty (context, next state) cell, perfect prediction by a covariate, a covariate
        collinear with the contexts; the message says which), or an argument is invalid.

    See Also
    --------
    covariate_select_order : Orders 0..max_order given covariates.
    markov_test : The counts-based test without covariates.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import covariate_order_test, markov_test
    >>> from scipy.special import expit
    >>> rng = np.random.default_rng(1)   # independent draws whose log-odds rise in time
    >>> x = (rng.random((40, 30)) < expit(np.linspace(-2, 2, 30))).astype(int)
    >>> round(markov_test(x, order=0).pvalue, 4)      # without it, the trend looks like memory
    0.0
    >>> res = covariate_order_test(x, order=0, covariates=["trend"])
    >>> round(res.pvalue, 3), round(res.wald_pvalue, 3)
    (0.316, 0.373)
    """
    order = check_order(order)
    s = build_sample(data, order + 1, covariates, actions, action_context, start,
                     covariate_data)
    cov, n_clusters = _check_cov_type(cov_type, s.arm)
    null = fit_order(s, order, cov)
    alt = fit_order(s, order + 1, cov)
    for h, f in ((order, null), (order + 1, alt)):
        if not np.isfinite(f.llf):
            raise ValueError(f"order {h} cannot be estimated: {f.note}")
    lr = 2 * (alt.llf - null.llf)
    df = alt.n_params - null.n_params
    return CovariateOrderResult(
        lr, float(stats.chi2.sf(lr, df)), df, alt.wald,
        float(stats.chi2.sf(alt.wald, alt.wald_df)) if np.isfinite(alt.wald) else np.nan,
        alt.wald_df, order, len(s.y), s.n_dropped, tuple(s.names), null.llf, alt.llf,
        cov, n_clusters, alt.note)


def covariate_select_order(
    data: Any,
    max_order: int = 3,
    covariates: Sequence[str] = (),
    actions: Any = None,
    action_context: ActionContext = "auto",
    start: int | None = None,
    covariate_data: Mapping[str, Any] | None = None,
    cov_type: CovType = "auto",
    level: float = 0.05,
) -> CovariateSelectionResults:
    """Score orders 0..max_order given covariates on a common sample and select one.

    Every order is the logistic regression of :func:`covariate_order_test` on the same
    targets (the first ``start`` observations of every trajectory, default
    ``max_order``, are conditioned on; a target needs ``max_order`` observed states
    before it and every covariate), so the likelihoods compare: ``AIC = -2 llf + 2 p``,
    ``BIC = -2 llf + p log(n)``. Without covariates the ``llf`` column is
    :func:`markovtest.select_order`'s. This is a separate function, not a ``covariates=``
    argument of ``select_order``: the regressions have no held-out, Monte-Carlo or
    parameter-convention options, and an order whose contexts have an empty cell cannot
    be fitted (its row is NaN with a note) where the counts have no such limit.

    Parameters
    ----------
    data, covariates, actions, action_context, covariate_data, cov_type
        As in :func:`covariate_order_test`.
    max_order : int, default=3
        Highest order.
    start : int, optional
        First target index of every trajectory; default ``max_order``.
    level : float, default=0.05
        Level of the ``"lr"`` and ``"wald"`` choices.

    Returns
    -------
    CovariateSelectionResults

    Raises
    ------
    ValueError
        If a covariate is unknown, there are no targets, or an argument is invalid.

    See Also
    --------
    covariate_order_test : One test, h against h+1.
    select_order : The counts-based selection, with held-out likelihood.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import covariate_select_order
    >>> from scipy.special import expit
    >>> rng = np.random.default_rng(1)   # independent draws whose log-odds rise in time
    >>> x = (rng.random((40, 30)) < expit(np.linspace(-2, 2, 30))).astype(int)
    >>> covariate_select_order(x, max_order=2).selected
    {'aic': 2, 'bic': 2, 'lr': 2, 'wald': 2}
    >>> covariate_select_order(x, max_order=2, covariates=["trend"]).selected
    {'aic': 0, 'bic': 0, 'lr': 0, 'wald': 0}
    """
    max_order = check_order(max_order, "max_order")
    level = check_level(level)
    s = build_sample(data, max_order, covariates, actions, action_context, start,
                     covariate_data)
    cov, n_clusters = _check_cov_type(cov_type, s.arm)
    rows: list[dict[str, Any]] = []
    for h in range(max_order + 1):
        f = fit_order(s, h, cov)
        n = len(s.y)
        row: dict[str, Any] = {"nobs": n, "n_params": f.n_params or np.nan, "llf": f.llf,
                               "aic": -2 * f.llf + 2 * f.n_params,
                               "bic": -2 * f.llf + f.n_params * np.log(n)}
        if h and rows and np.isfinite(f.llf) and np.isfinite(rows[-1]["llf"]):
            row["lr"] = 2 * (f.llf - rows[-1]["llf"])
            row["df"] = f.n_params - rows[-1]["n_params"]
            row["p_lr"] = stats.chi2.sf(row["lr"], row["df"])
        if np.isfinite(f.wald):
            row.update(wald=f.wald, wald_df=f.wald_df, p_wald=stats.chi2.sf(f.wald, f.wald_df))
        row["note"] = f.note
        rows.append(row)
    table = pd.DataFrame(rows, index=pd.RangeIndex(max_order + 1, name="order"))
    for col in ("lr", "df", "p_lr", "wald", "wald_df", "p_wald"):
        if col not in table:
            table[col] = np.nan
    for col in ("n_params", "df", "wald_df"):
        table[col] = table[col].astype("Int64")
    table = table[["nobs", "n_params", "llf", "aic", "bic", "lr", "df", "p_lr", "wald",
                   "wald_df", "p_wald", "note"]]
    ok = table["llf"].notna()
    selected = {"aic": int(table.loc[ok, "aic"].idxmin()),
                "bic": int(table.loc[ok, "bic"].idxmin())}
    for name in ("lr", "wald"):
        p = table[f"p_{name}" if name == "wald" else "p_lr"]
        selected[name] = max([h for h in table.index if p[h] < level], default=0)
    return CovariateSelectionResults(table, selected, tuple(s.names), cov, n_clusters,
                                     s.n_dropped, s.start)
