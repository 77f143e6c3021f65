"""The ``markovtest`` command: Markov-order selection on a long-format CSV or Parquet file."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from ._files import check_output, write_file
from .datasets import HEARTSTEPS_COLUMNS, heartsteps_path
from .discretize import discretize
from .order import OrderSelectionResults, select_order
from .panel import Panel

__all__ = ["OneLineParser", "at_least", "build_parser", "main"]

DESCRIPTION = """\
Is a panel of trajectories Markovian, and of which order?

Reads one row per (arm, time) from a CSV or Parquet file, discretises the state if asked,
and scores Markov chains of orders 0..H on a common sample (the first H observations of
every trajectory are conditioned on): log-likelihood, parameters, AIC, BIC, the test of
order h-1 against h (G2, X2, df, p-values), the in-sample relative NLL improvement over
order 1 and, with --cv, the held-out log-likelihood by K-fold over arms. Prints the table
and the order selected by each criterion.
"""

EPILOG = """\
examples:
  markovtest --dataset heartsteps --threshold 100 --max-order 7 --cv 5 --plot order.png
  markovtest calls.csv --arm id --time week --state secs --action called \\
      --threshold 30 --max-order 7 --format csv --output orders.csv

exit status: 0 on success, 2 on a usage or data error (one line on stderr).
"""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2.

    Shared by the toolkit's commands (``markovtest``, ``tari``).

    Examples
    --------
    >>> from markovtest.cli import OneLineParser
    >>> p = OneLineParser(prog="demo")
    >>> _ = p.add_argument("--n", type=int)
    >>> try:
    ...     p.parse_args(["--n", "x"])
    ... except SystemExit as exc:
    ...     print(exc.code)
    2
    """

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _thresholds(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"invalid threshold {text!r}: expected a number or comma-separated numbers"
        ) from None


def at_least(kind: Callable[[str], Any], minimum: int) -> Callable[[str], Any]:
    """An argparse type: ``kind(text)``, refused below ``minimum`` with a clear message.

    Examples
    --------
    >>> from markovtest.cli import at_least
    >>> at_least(int, 2)("5")
    5
    """

    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid value {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}; got {text}")
        return value

    return parse


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``markovtest`` command.

    Returns
    -------
    argparse.ArgumentParser

    Examples
    --------
    >>> from markovtest.cli import build_parser
    >>> args = build_parser().parse_args(["--dataset", "heartsteps", "--threshold", "100"])
    >>> args.threshold, args.max_order
    ([100.0], 7)
    """
    p = OneLineParser(prog="markovtest", description=DESCRIPTION, epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_argument_group("input")
    src.add_argument("file", nargs="?", help="long-format .csv or .parquet file")
    src.add_argument("--dataset", choices=["heartsteps"],
                     help="use a bundled data set instead of FILE (columns preset)")
    src.add_argument("--arm", help="column of arm identifiers")
    src.add_argument("--time", help="column of time steps (integers: gaps are missing steps)")
    src.add_argument("--state", help="column of states (numbers or labels)")
    src.add_argument("--action", help="column of actions 0/1 (True/False); optional")
    disc = p.add_argument_group("discretisation of continuous states (choose one)")
    g = disc.add_mutually_exclusive_group()
    g.add_argument("--threshold", type=_thresholds, metavar="X[,X2...]",
                   help="engaging if state >= X (several cut points: more symbols)")
    g.add_argument("--bins", type=at_least(int, 2), metavar="B", help="B equal-width bins")
    g.add_argument("--quantiles", type=at_least(int, 2), metavar="Q",
                   help="Q bins of about equal counts")
    m = p.add_argument_group("model")
    m.add_argument("--max-order", type=at_least(int, 0), default=7, metavar="H",
                   help="highest order scored (default 7)")
    m.add_argument("--action-context", choices=["auto", "none", "current", "history"],
                   default="auto",
                   help="condition on the current action a[t], on the context's actions, or "
                        "not at all (auto: current if --action is given)")
    m.add_argument("--parameters", choices=["observed", "full", "nonzero"], default="observed",
                   help="parameter and df convention (default observed)")
    m.add_argument("--start", type=at_least(int, 0), metavar="N",
                   help="first scored index of every trajectory (default H)")
    m.add_argument("--cv", type=at_least(int, 2), metavar="K",
                   help="held-out log-likelihood by K-fold over arms")
    m.add_argument("--alpha", type=float, default=0.5,
                   help="additive smoothing of held-out predictions (default 0.5)")
    m.add_argument("--seed", type=int, default=0, help="seed of the fold assignment (default 0)")
    o = p.add_argument_group("output")
    o.add_argument("--format", choices=["table", "csv", "json"], default="table",
                   help="human table (default), CSV or JSON")
    o.add_argument("--output", metavar="PATH", help="write the result here instead of stdout")
    o.add_argument("--plot", metavar="FILE", type=plot_file,
                   help="write the relative NLL improvement plot (paper Figure 3); "
                        ".png, .pdf or .svg by the suffix")
    return p


def _load(args: argparse.Namespace) -> Panel:
    if (args.file is None) == (args.dataset is None):
        raise ValueError("give a FILE or --dataset, not both or neither")
    if args.dataset:
        path: str = str(heartsteps_path())
        cols = {k: getattr(args, k) or v for k, v in HEARTSTEPS_COLUMNS.items()}
    else:
        path = args.file
        missing = [f"--{k}" for k in ("arm", "time", "state") if getattr(args, k) is None]
        if missing:
            raise ValueError(f"missing required option(s) {', '.join(missing)}")
        cols = {k: getattr(args, k) for k in ("arm", "time", "state", "action")}
    panel = Panel.read(path, **cols)
    if args.threshold or args.bins or args.quantiles:
        panel = discretize(panel, threshold=args.threshold, bins=args.bins,
                           quantiles=args.quantiles)
    return panel


def _render(res: OrderSelectionResults, fmt: str) -> str:
    if fmt == "table":
        return res.summary() + "\n"
    if fmt == "csv":
        return str(res.table.to_csv())
    table = json.loads(res.table.reset_index().to_json(orient="records"))
    doc = {
        "nobs": res.nobs, "start": res.start, "parameters": res.parameters,
        "n_arms": res.counts.n_arms, "states": [str(s) for s in res.counts.labels],
        "action_context": res.counts.action_context, "selected": res.selected,
        "table": table,
    }
    return json.dumps(doc, indent=2) + "\n"


PLOT_FORMATS = (".png", ".pdf", ".svg")


def plot_file(path: str) -> str:
    """A ``--plot`` file name: its suffix chooses the format (.png, .pdf or .svg)."""
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in PLOT_FORMATS:
        raise argparse.ArgumentTypeError(
            f"the file's suffix chooses the format: .png, .pdf or .svg; got {path!r}")
    return path


def run(args: argparse.Namespace) -> int:
    """Run the command on parsed arguments; errors propagate as exceptions."""
    check_output(*(p for p in (args.output, args.plot) if p))
    panel = _load(args)
    res = select_order(panel, max_order=args.max_order, action_context=args.action_context,
                       parameters=args.parameters, start=args.start, cv=args.cv,
                       alpha=args.alpha, random_state=args.seed)
    text = _render(res, args.format)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        ax = res.plot()
        ax.set_title(f"{args.dataset or os.path.basename(args.file)}: "
                     f"{res.nobs} targets, {res.counts.n_arms} arms", fontsize="medium")

        def save(tmp: Path) -> None:
            ax.figure.savefig(tmp, dpi=120, format=tmp.suffix[1:].lower())

        write_file(args.plot, save)
    if args.output:
        write_file(args.output, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    else:
        sys.stdout.write(text)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``markovtest`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success, 2 on a usage or data error (one line on stderr).

    Examples
    --------
    >>> from markovtest.cli import main
    >>> main(["--dataset", "heartsteps", "--threshold", "100", "--max-order", "2",
    ...       "--format", "csv"])  # doctest: +ELLIPSIS
    order,n_contexts,n_params,llf,aic,bic,g2,x2,df,p_g2,p_x2,rel_nll_improvement
    0,2,2,...
    0
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # usage errors (one line, status 2) and --help (status 0)
        return int(exc.code or 0)
    try:
        return run(args)
    except (ValueError, TypeError, OSError) as exc:
        msg = " ".join(str(exc).split())
        sys.stderr.write(f"markovtest: error: {msg}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
