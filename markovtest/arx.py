"""Markov order of continuous states without discretising: nested ARX regressions."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from .counts import check_level, check_order, check_start
from .panel import as_panel
from .report import format_selected, format_table

__all__ = ["ARXOrderResults", "arx_order_test"]


class ARXOrderResults:
    """Nested autoregressions of lags 0..max_lag on a common sample.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per lag p: ``nobs``, ``n_params``, ``llf``, ``aic``, ``bic``, ``r2``, and
        the test of lag p-1 against p: ``f``, ``p_f`` (Wald F test of the lag-p
        coefficient with the ``cov_type`` covariance) and ``lr``, ``p_lr`` (likelihood
        ratio, chi-square with 1 df; it assumes independent targets).
    selected : dict
        Lag chosen by ``"aic"``, ``"bic"`` and ``"test"`` (the highest p whose F test against
        p-1 is rejected at ``level``; 0 if none is).
    models : list of statsmodels RegressionResults
        The fitted regressions, one per lag.
    cov_type : str
        ``"cluster"`` (by arm) or ``"nonrobust"``: the covariance of the F tests.
    n_clusters : int
        Number of arms with targets.

    Examples
    --------
    >>> from markovtest import arx_order_test
    >>> res = arx_order_test([[0.1, 0.3, 0.2, 0.4, 0.3, 0.5, 0.4, 0.6]] * 3, max_lag=1)
    >>> list(res.table.index), len(res.models)
    ([0, 1], 2)
    """

    def __init__(self, table: pd.DataFrame, selected: dict[str, int], models: list[Any],
                 cov_type: str = "nonrobust", n_clusters: int = 1) -> None:
        self.table = table
        self.selected = selected
        self.models = models
        self.cov_type = cov_type
        self.n_clusters = n_clusters

    def __repr__(self) -> str:
        return f"ARXOrderResults(max_lag={len(self.models) - 1}, selected={self.selected})"

    def summary(self) -> str:
        """A printable report: the sample, the covariance of the F tests, the table of lags
        and the lag each criterion selects.

        Returns
        -------
        str

        Examples
        --------
        >>> import numpy as np
        >>> from markovtest import arx_order_test
        >>> s = np.random.default_rng(0).normal(0, 1, (10, 30)).cumsum(axis=1) * 0.1
        >>> print(arx_order_test(s, max_lag=2).summary())   # a random walk: lag 1
        ARX order test: nested autoregressions of lags 0..2 on 280 targets
        F tests: cluster-robust by arm (10 arms)
        lag  params     llf     AIC     BIC
          0       1  -132.5   267.0   270.6
          1       2   244.3  -484.7  -477.4
          2       3   244.5  -483.1  -472.2
        <BLANKLINE>
        lag  targets      R2       F     p(F)     LR    p(LR)
          0      280  0.0000
          1      280  0.9322  7061.6  <0.0001  753.6  <0.0001
          2      280  0.9323     0.5   0.4773    0.4   0.5244
        selected lag: aic 1, bic 1, test 1
        """
        cov = (f"cluster-robust by arm ({self.n_clusters} arms)" if self.cov_type == "cluster"
               else "ordinary OLS standard errors")
        return "\n".join([
            f"ARX order test: nested autoregressions of lags 0..{len(self.models) - 1} on "
            f"{int(self.table['nobs'].iloc[0])} targets",
            f"F tests: {cov}",
            format_table(self.table),
            format_selected(self.selected, "lag"),
        ])

    def to_frame(self) -> pd.DataFrame:
        """The table of lags, one row per lag: ``table`` itself.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> from markovtest import arx_order_test
        >>> res = arx_order_test([[0.1, 0.3, 0.2, 0.4, 0.3, 0.5, 0.4, 0.6]] * 3, max_lag=1)
        >>> res.to_frame().columns.tolist()
        ['nobs', 'n_params', 'llf', 'aic', 'bic', 'r2', 'f', 'p_f', 'lr', 'p_lr']
        """
        return self.table


def _design(states: np.ndarray, acts: np.ndarray | None, max_lag: int, start: int,
            interaction: bool) -> tuple[np.ndarray, np.ndarray, list[str], np.ndarray]:
    n_arms, n_steps = states.shape
    ys, cols, rows = [], [], []
    for t in range(max(start, 1), n_steps):
        window = states[:, t - max_lag: t + 1] if max_lag else states[:, t:t + 1]
        if max_lag > t:
            continue
        ok = ~np.isnan(window).any(axis=1)
        if acts is not None:
            ok &= acts[:, t - 1] >= 0
        if not ok.any():
            continue
        lags = [states[ok, t - 1 - j] for j in range(max_lag)]
        extra = []
        if acts is not None:
            a = acts[ok, t - 1].astype(float)
            extra.append(a)
            if interaction:
                extra.append(a * states[ok, t - 1])
        ys.append(states[ok, t])
        rows.append(np.flatnonzero(ok))
        cols.append(np.column_stack(lags + extra) if lags + extra else np.empty((ok.sum(), 0)))
    names = [f"s[t-{j}]" if j else "s[t]" for j in range(max_lag)]
    if acts is not None:
        names.append("a[t]")
        if interaction:
            names.append("a[t]*s[t]")
    if not ys:
        return np.empty(0), np.empty((0, len(names))), names, np.empty(0, dtype=np.int64)
    return np.concatenate(ys), np.vstack(cols), names, np.concatenate(rows)


def arx_order_test(
    data: Any,
    actions: Any = None,
    max_lag: int = 4,
    interaction: bool = False,
    start: int | None = None,
    level: float = 0.05,
    cov_type: str = "auto",
) -> ARXOrderResults:
    """Test the Markov order of continuous states with nested linear autoregressions.

    For lags p = 0..max_lag, the pooled regression (all arms)
    ``s[t+1] = c + b_1 s[t] + ... + b_p s[t-p+1] + g a[t] (+ d a[t] s[t]) + e`` is fitted
    by OLS (statsmodels) on a common sample: targets at index ``>= start`` whose
    ``max_lag`` previous states (and ``a[t]``) are observed. Adding lag p is tested by a
    Wald F test of its coefficient (with the covariance ``cov_type`` says) and a
    likelihood-ratio test; AIC and BIC are reported per lag. A Markov process of order h
    in this linear-Gaussian sense has no significant lag beyond h.

    The targets of one arm are not independent draws: an arm's level, its own dynamics
    and its residuals persist. With several arms the default is therefore cluster-robust
    inference by arm (statsmodels ``cov_type="cluster"``, t/F reference distributions
    with ``n_arms - 1`` denominator df, Cameron & Miller 2015); ordinary OLS standard
    errors assume every target independent and can make a lag look significant that only
    separates arms.

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Numeric (continuous) states.
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel);
        a panel's own actions are used when it has them.
    max_lag : int, default=4
        Largest number of state lags.
    interaction : bool, default=False
        Add the ``a[t] * s[t]`` interaction (an action effect that depends on the state).
    start : int, optional
        First target index of every trajectory; default ``max_lag`` (at least 1 when
        actions are used).
    level : float, default=0.05
        Significance level of the sequential F-test choice.
    cov_type : {"auto", "cluster", "nonrobust"}, default="auto"
        Covariance of the coefficients for the F tests: ``"cluster"`` by arm,
        ``"nonrobust"`` the classical OLS one (then ``f`` is the textbook nested F test);
        ``"auto"``: cluster when the data have more than one arm with targets.

    Returns
    -------
    ARXOrderResults

    Raises
    ------
    ValueError
        If the states are categorical, there are too few targets for the largest model,
        ``cov_type="cluster"`` with fewer than two arms, or an argument is invalid.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import arx_order_test
    >>> rng = np.random.default_rng(0)
    >>> s = np.zeros((50, 60))
    >>> for t in range(2, 60):  # an AR(2) process
    ...     s[:, t] = 0.5 * s[:, t - 1] + 0.3 * s[:, t - 2] + rng.normal(0, 0.1, 50)
    >>> res = arx_order_test(s, max_lag=4)
    >>> res.selected
    {'aic': 2, 'bic': 2, 'test': 2}
    >>> res.cov_type, res.n_clusters   # 50 arms: F tests cluster-robust by arm
    ('cluster', 50)
    >>> res.table[["nobs", "bic", "p_f"]].round(3)
         nobs       bic    p_f
    lag
    0    2800 -2862.533    NaN
    1    2800 -4758.847  0.000
    2    2800 -4944.302  0.000
    3    2800 -4936.382  0.898
    4    2800 -4928.609  0.748
    >>> res.models[2].params.round(2)  # const, s[t], s[t-1]
    array([-0.  ,  0.53,  0.26])
    """
    max_lag = check_order(max_lag, "max_lag")
    panel = as_panel(data, actions)
    if panel.categories is not None:
        raise ValueError("arx_order_test needs numeric states; got categorical labels")
    start = check_start(start, max_lag, "max_lag")
    level = check_level(level)
    if cov_type not in ("auto", "cluster", "nonrobust"):
        raise ValueError(f"cov_type must be 'auto', 'cluster' or 'nonrobust'; got {cov_type!r}")
    y, x, names, arm = _design(panel.states, panel.actions, max_lag, start, interaction)
    cov_type, n_clusters, fit_kw = _covariance(cov_type, arm)
    models, table = _fit_lags(y, x, names, max_lag, fit_kw)
    rejected = [p for p in range(1, max_lag + 1) if table.loc[p, "p_f"] < level]
    selected = {"aic": int(table["aic"].idxmin()), "bic": int(table["bic"].idxmin()),
                "test": max(rejected, default=0)}
    return ARXOrderResults(table, selected, models, cov_type, n_clusters)


def _covariance(cov_type: str, arm: np.ndarray) -> tuple[str, int, dict[str, Any]]:
    """The covariance of the fits (``"auto"`` resolved), the arms and the OLS fit keywords."""
    n_clusters = len(np.unique(arm))
    if cov_type == "auto":
        cov_type = "cluster" if n_clusters > 1 else "nonrobust"
    if cov_type == "cluster" and n_clusters < 2:
        raise ValueError("cov_type='cluster' needs targets from at least two arms; got "
                         f"{n_clusters}")
    fit_kw: dict[str, Any] = (
        {"cov_type": "cluster", "cov_kwds": {"groups": arm}, "use_t": True}
        if cov_type == "cluster" else {})
    return cov_type, n_clusters, fit_kw


def _fit_lags(y: np.ndarray, x: np.ndarray, names: list[str], max_lag: int,
              fit_kw: dict[str, Any]) -> tuple[list[Any], pd.DataFrame]:
    """The OLS fits of lags 0..max_lag and their table, with the test of p-1 against p."""
    n_exog = len(names) - max_lag
    if len(y) <= len(names) + 1:
        raise ValueError(
            f"too few targets ({len(y)}) with {max_lag} observed lags for "
            f"{len(names) + 1} coefficients; lower max_lag"
        )
    # here, not at the top: statsmodels.api takes about a second to import, which every
    # tari command (even tari rank) would otherwise pay
    from statsmodels.regression.linear_model import OLS
    from statsmodels.tools.tools import add_constant

    models: list[Any] = []
    rows: list[dict[str, Any]] = []
    for p in range(max_lag + 1):
        cols = list(range(p)) + list(range(max_lag, max_lag + n_exog))
        exog = add_constant(x[:, cols], has_constant="add")
        fit = OLS(y, exog).fit(**fit_kw)
        row: dict[str, Any] = {
            "nobs": int(fit.nobs), "n_params": int(fit.df_model + 1), "llf": fit.llf,
            "aic": fit.aic, "bic": fit.bic, "r2": fit.rsquared,
            "f": np.nan, "p_f": np.nan, "lr": np.nan, "p_lr": np.nan,
        }
        if p:
            restriction = np.zeros((1, exog.shape[1]))
            restriction[0, p] = 1.0   # the coefficient of lag p (after the constant)
            wald = fit.wald_test(restriction, use_f=True, scalar=True)
            lr = max(2.0 * (fit.llf - models[-1].llf), 0.0)
            row.update(f=float(wald.statistic), p_f=float(wald.pvalue), lr=lr,
                       p_lr=float(stats.chi2.sf(lr, 1)))
        models.append(fit)
        rows.append(row)
    return models, pd.DataFrame(rows, index=pd.RangeIndex(max_lag + 1, name="lag"))
