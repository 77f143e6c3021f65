"""The ``markovtest`` command's tests of one chain: over time (``--stationarity``), against a
saved chain (``--gof``), and the chain file it saves (``--save-chain``)."""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Callable
from typing import Any

import pandas as pd

from .chain import fit_chain, read_chain
from .exceptions import SparseTableWarning
from .files import write_file
from .goodness_of_fit import gof_test
from .nested import COCHRAN_MIN, COCHRAN_SHARE
from .panel import Panel
from .selection import OrderSelectionResults
from .stationarity import stationarity_test

__all__ = ["order_table"]


def _periods(args: argparse.Namespace, path: str, cols: dict[str, Any]) -> Panel | None:
    """The ``--stationarity-by`` column on the panel's grid, as a panel of period labels."""
    if args.stationarity_by is None:
        return None
    return Panel.read(path, arm=cols["arm"], time=cols["time"], state=args.stationarity_by,
                      time_step=args.time_step, state_type="categorical")


def order_table(max_order: int, pair: Callable[[int], tuple[Any, Any]],
                count_field: str) -> pd.DataFrame:
    """One row per order 0..max_order of an asymptotic and a Monte-Carlo test ``pair(h)``:
    ``count_field`` (groups or blocks compared), G², df, both p-values, Cochran's rule.

    Parameters
    ----------
    max_order : int
    pair : callable
        ``pair(h)`` returns the asymptotic and the Monte-Carlo result at order ``h``; a
        ``ValueError`` saying "nothing to compare" makes a row with one group.
    count_field : str
        The result's attribute counting what is compared (``"n_groups"``, ``"n_blocks"``).

    Returns
    -------
    pandas.DataFrame

    Examples
    --------
    >>> from markovtest import stationarity_test
    >>> from markovtest.cli_chain import order_table
    >>> x = [[0, 1, 1, 0, 0, 1, 0, 1, 1, 1] * 20]
    >>> order_table(1, lambda h: (stationarity_test(x, h, method="g2"),
    ...                           stationarity_test(x, h, n_boot=99)), "n_blocks")
           n_blocks        g2  df      p_g2      p_mc  small_expected  sparse
    order
    0             2  0.000000   1  1.000000  1.000000             0.0   False
    1             2  0.008547   2  0.995736  0.995736             0.0   False
    """
    rows: list[dict[str, Any]] = []
    for h in range(max_order + 1):
        try:
            asy, mc = pair(h)
        except ValueError as exc:
            if "nothing to compare" not in str(exc):
                raise
            rows.append({count_field: 1})
            continue
        rows.append({count_field: getattr(asy, count_field), "g2": asy.statistic,
                     "df": asy.df, "p_g2": asy.pvalue, "p_mc": mc.pvalue,
                     "small_expected": asy.small_expected,
                     "sparse": asy.small_expected > COCHRAN_SHARE
                     or asy.min_expected < COCHRAN_MIN})
    table = pd.DataFrame(rows, index=pd.RangeIndex(len(rows), name="order"))
    table["df"] = table["df"].astype("Int64")
    return table


def _stationarity_section(panel: Panel, res: OrderSelectionResults, args: argparse.Namespace,
                         by: Any) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The stationarity test at every order on the order table's sample: G² and the
    conditional Monte-Carlo p-value."""
    n_boot = args.n_boot
    kw: dict[str, Any] = {"action_context": args.action_context, "start": res.start,
                          "blocks": None if by is not None else args.stationarity, "by": by}
    blocks: list[str] = []

    def pair(h: int) -> tuple[Any, Any]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SparseTableWarning)   # reported as E<5 %
            asy = stationarity_test(panel, h, method="g2", **kw)
        blocks[:] = asy.blocks
        return asy, stationarity_test(panel, h, method="conditional", n_boot=n_boot,
                                      random_state=args.seed, **kw)

    table = order_table(res.counts.order, pair, "n_blocks")
    what = (f"the periods of {args.stationarity_by!r}" if by is not None
            else f"{args.stationarity} equal blocks of the time grid")
    info = {"blocks": blocks, "by": args.stationarity_by,
            "n_boot": n_boot, "seed": args.seed,
            "description": f"p(MC): {n_boot} conditional redraws of each context's block x "
                           f"next table (seed {args.seed})",
            "claim": f"the order-h chain is the same in {what}",
            "heading": f"stationarity: is the order-h chain the same in {what}?\n"
                       "G2 (df observed)"}
    return table, info


def _gof_section(panel: Panel, args: argparse.Namespace) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The goodness-of-fit test of the data against the chain file ``--gof``: G² and the
    Monte-Carlo p-value, one row at the chain's order."""
    chain = read_chain(args.gof)
    labels = panel.symbols()[1]
    by_text = {str(v): v for v in labels}
    # a chain file's states are JSON values: match them to the data's labels by their text
    chain.columns = pd.Index([by_text.get(str(v), v) for v in chain.columns], name="s[t+1]")
    names = [str(n) for n in chain.index.names]
    if names != ["context"]:
        keys = [k if isinstance(k, tuple) else (k,) for k in chain.index]
        keys = [tuple(by_text.get(str(v), v) if n.startswith("s") else v
                      for v, n in zip(k, names, strict=True)) for k in keys]
        chain.index = (pd.MultiIndex.from_tuples(keys, names=names) if len(names) > 1
                       else pd.Index([k[0] for k in keys], name=names[0]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SparseTableWarning)   # reported as E<5 %
        asy = gof_test(panel, chain, method="g2")
    mc = gof_test(panel, chain, method="montecarlo", n_boot=args.n_boot,
                  random_state=args.seed)
    table = pd.DataFrame([{"nobs": asy.nobs, "g2": asy.statistic, "df": asy.df,
                           "p_g2": asy.pvalue, "p_mc": mc.pvalue,
                           "small_expected": asy.small_expected, "sparse": asy.sparse}],
                         index=pd.Index([asy.order], name="order"))
    info = {"chain": args.gof, "order": asy.order, "action_context": asy.action_context,
            "claim": f"the transitions come from the chain of {args.gof}",
            "n_boot": args.n_boot, "seed": args.seed,
            "description": f"p(MC): {args.n_boot} draws of the next states from the chain, "
                           f"contexts as observed (seed {args.seed})",
            "heading": f"goodness of fit: do the transitions come from the order-{asy.order} "
                       f"chain of {args.gof}?\nG2 (df: allowed next states - 1, summed over "
                       "contexts)"}
    return table, info


def _save_chain(panel: Panel, res: OrderSelectionResults, args: argparse.Namespace) -> str:
    """Write the chain of order ``--chain-order`` (default: the order the test criterion
    selects) fitted on the panel, in the chain file format of ``MarkovChainResults.to_json``."""
    order = res.selected["test"] if args.chain_order is None else args.chain_order
    chain = fit_chain(panel, order, action_context=args.action_context)
    text = chain.to_json()
    write_file(args.save_chain, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return (f"written: {args.save_chain}, the order-{order} chain fitted on all {chain.nobs} "
            f"targets with {order} observed state{'s' if order != 1 else ''} before them (the "
            f"tables above use the {res.nobs} targets of the common sample, so their "
            "probabilities can differ)")


def section_verdict(table: pd.DataFrame, order: int, level: float, what: str) -> str:
    """One sentence: the section's test at ``order`` (its Monte-Carlo p-value) at ``level``.

    Examples
    --------
    >>> import pandas as pd
    >>> from markovtest.cli_chain import section_verdict
    >>> t = pd.DataFrame({"p_mc": [0.005, 0.299]}, index=pd.Index([0, 1], name="order"))
    >>> section_verdict(t, 1, 0.05, "the chain is the same in every block")
    'verdict at order 1: p(MC) = 0.2990 > 0.05, not rejected, no evidence against: the chain...'
    """
    if order not in table.index or pd.isna(table.loc[order, "p_mc"]):
        return f"verdict at order {order}: no test (nothing to compare)"
    p = float(table.loc[order, "p_mc"])
    if p <= level:
        return (f"verdict at order {order}: p(MC) = {p:.4f} <= {level:g}, rejected, evidence "
                f"against: {what}")
    return (f"verdict at order {order}: p(MC) = {p:.4f} > {level:g}, not rejected, no evidence "
            f"against: {what}")
