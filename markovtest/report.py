"""Text tables of the order statistics, as the summaries and the command line print them."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pandas as pd

from .nested import COCHRAN_MIN, COCHRAN_SHARE

__all__ = ["format_selected", "format_table", "format_test", "result_frame"]


#: Short headers of the summary table, and how each column is written (fixed point only).
_HEADERS = {
    "n_contexts": "contexts", "n_params": "params", "llf": "llf", "aic": "AIC", "bic": "BIC",
    "rel_nll_improvement": "rel NLL %", "cv_llf": "cv llf", "cv_nll_mean": "cv NLL/obs",
    "cv_rel_nll_improvement": "cv rel %", "g2": "G2", "x2": "X2", "df": "df",
    "p_g2": "p(G2)", "p_x2": "p(X2)", "small_expected": "E<5 %", "pvalue": "p",
    "p_vs_max": "p vs max", "n_groups": "groups", "p_mc": "p(MC)", "cv_se": "cv SE",
    "nobs": "targets", "r2": "R2", "f": "F", "p_f": "p(F)", "lr": "LR", "p_lr": "p(LR)",
    "wald": "Wald", "wald_df": "Wald df", "p_wald": "p(Wald)",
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
    if name in ("cv_nll_mean", "r2"):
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
    >>> from markovtest.report import format_table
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


#: How :func:`format_test` names the method that made a p-value.
_METHOD_NAMES = {
    "g2": "asymptotic chi-square", "pearson": "asymptotic chi-square",
    "conditional": "conditional Monte-Carlo", "bootstrap": "parametric bootstrap",
    "permutation": "permutation of the group labels",
}


def result_frame(result: Any) -> pd.DataFrame:
    """One test result (a dataclass) as a one-row frame: ``statistic``, ``pvalue``, ``df``,
    then its other fields in their order (the Monte-Carlo replicates left out).

    Examples
    --------
    >>> from markovtest import markov_test
    >>> from markovtest.report import result_frame
    >>> res = markov_test([0, 1, 1, 0, 1, 0, 0, 1] * 20, order=1)
    >>> result_frame(res).columns.tolist()[:5]
    ['statistic', 'pvalue', 'df', 'method', 'order']
    """
    row = {f.name: getattr(result, f.name) for f in dataclasses.fields(result) if f.repr}
    first = {k: row.pop(k) for k in ("statistic", "pvalue", "df")}
    return pd.DataFrame([{**first, **row}])


def format_test(result: Any, statistic: str = "G2") -> list[str]:
    """The lines of a test's summary after its title: sample, statistic and p-value, and
    Cochran's rule on the expected counts.

    Examples
    --------
    >>> from markovtest import markov_test
    >>> from markovtest.report import format_test
    >>> res = markov_test([0, 1, 1, 0, 1, 0, 0, 1] * 20, order=1)
    >>> for line in format_test(res):
    ...     print(line)
    targets: 158   parameters: observed
    G2: 27.6635   df: 2   p-value: <0.0001 (asymptotic chi-square)
    expected counts below 5: 0.0 %, smallest 5.063 (Cochran's rule holds)
    """
    how = _METHOD_NAMES.get(result.method, result.method)
    if result.n_boot:
        how += f", B={result.n_boot}"
    sparse = result.small_expected > COCHRAN_SHARE or result.min_expected < COCHRAN_MIN
    return [
        f"targets: {result.nobs}   parameters: {result.parameters}",
        f"{statistic}: {result.statistic:.4f}   df: {result.df}   p-value: "
        f"{_cell('pvalue', result.pvalue)} ({how})",
        f"expected counts below 5: {100 * result.small_expected:.1f} %, smallest "
        f"{result.min_expected:.4g} (Cochran's rule {'fails' if sparse else 'holds'})",
    ]


def format_selected(selected: dict[str, int], what: str = "order") -> str:
    """The line of the orders (or lags) chosen by each criterion.

    Examples
    --------
    >>> from markovtest.report import format_selected
    >>> format_selected({"aic": 2, "bic": 1}, "lag")
    'selected lag: aic 2, bic 1'
    """
    return f"selected {what}: " + ", ".join(f"{k} {v}" for k, v in selected.items())
