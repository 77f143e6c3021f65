"""The ``markovtest`` command: Markov-order selection on a long-format CSV or Parquet file."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

import pandas as pd

from . import __version__, explain
from .cli_chain import (
    _gof_section,
    _periods,
    _save_chain,
    _stationarity_section,
    order_table,
    section_verdict,
)
from .datasets import HEARTSTEPS_COLUMNS, heartsteps_path
from .discretize import discretize
from .exceptions import SparseTableWarning
from .files import check_output, write_file
from .heldout import CV_RULES
from .homogeneity import homogeneity_test
from .nested import LEVEL_RULES, METHODS
from .panel import Panel
from .parse import ACTION_SPELLINGS, ADVICE
from .report import format_table
from .selection import OrderSelectionResults, select_order

__all__ = ["OneLineParser", "at_least", "build_parser", "command_message", "main"]

#: How the ``markovtest`` command words the library's advice: its own flags.
MARKOVTEST_ADVICE = {
    "categorical": "pass --state-type categorical to treat every value as a label",
    "discretize": "discretise them with --threshold, --bins or --quantiles",
    "time_step": "give --time-step (a pandas frequency such as 1D, 7D, W-MON or MS) to state "
                 "the step between consecutive times",
}
#: Python argument names in library messages, as the ``markovtest`` command's flags.
MARKOVTEST_NAMES = (
    (r"\bcv=(\d+) folds", r"--cv \1 folds"),
    (r"action_context='(\w+)' needs actions; none were given",
     r"--action-context \1 needs --action (a column of actions)"),
    (r"\bstart \((\d+)\) must be at least max_order \((\d+)\)",
     r"--start (\1) must be at least --max-order (\2)"),
    (r"lower max_order or start", "lower --max-order or --start"),
    (r"\btime_step\b", "--time-step"),
    (r"\bn_boot=(\d+) \(markovtest --n-boot\) is too small for level=",
     r"--n-boot \1 is too small for --level "),
    (r"use n_boot >= ", "use --n-boot >= "),
    (r"\blevel_rule='(\w+)'", r"--level-rule \1"),
    (r"^by has no period", "--stationarity-by has no period"),
    (r"\bblocks=(\d+) is more than", r"--stationarity \1 is more than"),
    (r"\border=(\d+) but the chain is of order", r"--chain-order \1 but the chain is of order"),
    (r"feature column ('[^']*') varies within arm (.*); features must be static per arm",
     r"--groups column \1 varies within arm \2; each arm must belong to one group"),
)


def reader_gone() -> int:
    """What a command does when the program reading its output stops early (``| head``).

    Output still buffered would fail again at exit, so standard output goes to the null
    device; nothing is said on stderr, and the status is the shell's for a command ended by
    SIGPIPE, 141, as ``cat`` or ``grep`` give.

    Returns
    -------
    int
        141.

    Examples
    --------
    >>> from markovtest.cli import reader_gone
    >>> reader_gone.__name__       # used as ``except BrokenPipeError: return reader_gone()``
    'reader_gone'
    """
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):   # no file descriptor (a test's captured stdout)
        pass
    return 141


def command_message(message: Any, advice: Mapping[str, str],
                    names: Sequence[tuple[str, str]] = ()) -> str:
    """A library error as one line for a command: its advice in the command's own flags.

    Parameters
    ----------
    message : str or Exception
    advice : mapping
        Replacement of each ``markovtest.parse.ADVICE`` text by key (``""`` drops it).
    names : sequence of (pattern, replacement)
        Regular expressions rewriting Python argument names to flags.

    Returns
    -------
    str

    Examples
    --------
    >>> from markovtest.cli import MARKOVTEST_ADVICE, command_message
    >>> from markovtest.parse import ADVICE
    >>> command_message(f"states are continuous; {ADVICE['discretize']}", MARKOVTEST_ADVICE)
    'states are continuous; discretise them with --threshold, --bins or --quantiles'
    >>> command_message(f"must be numeric: found 'x'; {ADVICE['categorical']}",
    ...                 {"categorical": ""})
    "must be numeric: found 'x'"
    """
    msg = " ".join(str(message).split())
    for key, text in ADVICE.items():
        if key in advice:
            msg = msg.replace(f"; {text}" if not advice[key] else text, advice[key])
    for pattern, repl in names:
        msg = re.sub(pattern, repl, msg)
    return msg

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
  markovtest --dataset heartsteps --threshold 100 --max-order 2 --stationarity 6 \\
      --save-chain chain.json
  markovtest other.csv --arm id --time t --state steps --action sent --threshold 100 \\
      --max-order 1 --gof chain.json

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
    p.add_argument("--version", action="version", version=f"markovtest (tari) {__version__}")
    src = p.add_argument_group("input")
    src.add_argument("file", nargs="?", help="long-format .csv or .parquet file")
    src.add_argument("--dataset", choices=["heartsteps"],
                     help="use a bundled data set instead of FILE (columns preset)")
    src.add_argument("--arm", help="column of arm identifiers")
    src.add_argument("--time", help="column of time steps (integers: gaps are missing steps)")
    src.add_argument("--state", help="column of states (numbers or labels)")
    src.add_argument("--action", help="column of actions, optional: 1 = acted, 0 = not "
                     f"({ACTION_SPELLINGS}); an empty cell is a missing action")
    src.add_argument("--time-step", metavar="STEP",
                     help="step between consecutive times when --time holds dates (a pandas "
                          "frequency: 1D, 7D, W-MON, MS); integer times need none")
    src.add_argument("--state-type", choices=["auto", "numeric", "categorical"],
                     default="auto",
                     help="read --state as numbers or as labels (default auto: numbers if "
                          "every value is one)")
    src.add_argument("--groups", metavar="COLUMN",
                     help="also test that the groups of arms given by this per-arm column "
                          "(or by the arm column: every arm) share one chain, at each order")
    chain = p.add_argument_group("one chain: over time, against a saved chain")
    when = chain.add_mutually_exclusive_group()
    when.add_argument("--stationarity", type=at_least(int, 2), metavar="K",
                      help="also test that the order-h chain is the same in K equal "
                           "consecutive blocks of the time grid (a transition belongs to the "
                           "block of its target time), at each order")
    when.add_argument("--stationarity-by", metavar="COLUMN",
                      help="the same, with the blocks given by this column (the period of "
                           "each row, e.g. a week number)")
    chain.add_argument("--gof", metavar="CHAIN.json",
                       help="also test that the transitions come from the chain in this file "
                            "(written by --save-chain), at the chain's order")
    chain.add_argument("--save-chain", metavar="PATH",
                       help="write the chain fitted on this data to PATH (JSON: order, "
                            "action_context, states, and per context its states s, actions "
                            "a, targets n and next-state probabilities p)")
    chain.add_argument("--chain-order", type=at_least(int, 0), metavar="H",
                       help="order of the chain --save-chain writes (default: the order the "
                            "test criterion selects)")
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
    m.add_argument("--cv-rule", choices=list(CV_RULES), default="1se",
                   help="how --cv selects: 1se (default), the smallest order whose held-out "
                        "log-likelihood is within one standard error (paired over arms) of "
                        "the best; max, the best")
    m.add_argument("--method", choices=list(METHODS), default="auto",
                   help="test of h-1 against h and of h against H: asymptotic g2 or pearson, "
                        "the Monte-Carlo conditional test, the parametric bootstrap, or auto "
                        "(g2 where Cochran's rule holds, conditional otherwise; default)")
    m.add_argument("--level", type=float, default=0.05, metavar="A",
                   help="level of the test criterion: the smallest order not rejected against "
                        "H at level A (default 0.05), scaled by --level-rule")
    m.add_argument("--level-rule", choices=list(LEVEL_RULES), default="sqrt_n",
                   help="sqrt_n (default): test at A x sqrt(100 / n) with n targets (A up to "
                        "100 targets; Good 1982), so that the criterion is consistent; "
                        "fixed: test at A whatever n")
    m.add_argument("--n-boot", type=at_least(int, 1), default=999, metavar="B",
                   help="Monte-Carlo replicates of conditional and bootstrap (default 999)")
    m.add_argument("--seed", type=int, default=0,
                   help="seed of the fold assignment and the Monte-Carlo tests (default 0)")
    o = p.add_argument_group("output")
    o.add_argument("--format", choices=["table", "csv", "json"], default="table",
                   help="human table (default), CSV or JSON")
    o.add_argument("--output", metavar="PATH", help="write the result here instead of stdout")
    o.add_argument("--plot", metavar="FILE", type=plot_file,
                   help="write the relative NLL improvement plot (paper Figure 3); "
                        ".png, .pdf or .svg by the suffix")
    return p


def _load(args: argparse.Namespace) -> tuple[Panel, Panel | None]:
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
    feats = [args.groups] if args.groups and args.groups != cols["arm"] else None
    panel = Panel.read(path, **cols, features=feats, time_step=args.time_step,
                       state_type=args.state_type)
    if args.threshold or args.bins or args.quantiles:
        panel = discretize(panel, threshold=args.threshold, bins=args.bins,
                           quantiles=args.quantiles)
    return panel, _periods(args, path, cols)


def _homogeneity(panel: Panel, res: OrderSelectionResults,
                 args: argparse.Namespace) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The homogeneity test of ``--groups`` at every order, on the order table's sample."""
    arms = args.groups == panel.names["arm"]
    groups = None if arms else args.groups
    method = "bootstrap" if arms else "permutation"
    n_boot = getattr(args, "n_boot", None) or 199
    kw: dict[str, Any] = {
        "groups": groups, "action_context": args.action_context, "start": res.start,
        "parameters": "full" if args.parameters == "full" else "observed",
    }
    def pair(h: int) -> tuple[Any, Any]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SparseTableWarning)   # reported as E<5 %
            asy = homogeneity_test(panel, h, **kw)
        return asy, homogeneity_test(panel, h, method=method, n_boot=n_boot,
                                     random_state=args.seed, **kw)

    table = order_table(res.counts.order, pair, "n_groups")
    how = ("panels simulated from the pooled chain" if arms
           else "permutations of the group labels across arms")
    what = "arm (every arm its own group)" if arms else repr(args.groups)
    info = {"groups": "arm" if arms else args.groups, "monte_carlo": method,
            "claim": f"the groups of {what} share one order-h chain",
            "heading": f"homogeneity: do the groups of {what} share one order-h chain?\n"
                       f"Anderson-Goodman G2 (df {kw['parameters']})",
            "n_boot": n_boot, "seed": args.seed, "parameters": kw["parameters"],
            "description": f"p(MC): {n_boot} {how} (seed {args.seed})"}
    return table, info


#: The sections the command can add to the order table, by key: their CSV column prefix.
SECTIONS = {"homogeneity": "hom_", "stationarity": "stat_", "gof": "gof_"}


def _render(res: OrderSelectionResults, fmt: str,
            extra: dict[str, tuple[pd.DataFrame, dict[str, Any]]] | None = None,
            written: Sequence[str] = ()) -> str:
    extra = extra or {}
    if fmt == "table":
        text = res.summary("markovtest") + "\n"
        for table, info in extra.values():
            sparse = [str(h) for h, v in table["sparse"].items() if v is True]
            text += (f"\n{info['heading']}; {info['description']}\n"
                     + format_table(table.drop(columns="sparse")) + "\n")
            if sparse:
                text += (f"warning: sparse tables at orders {', '.join(sparse)} (Cochran's "
                         "rule fails): read p(MC), not p(G2)\n")
            if info.get("claim"):
                h = int(info.get("order", res.selected["test"]))
                line = section_verdict(table, h, res.level,
                                       info["claim"].replace("order-h", f"order-{h}"))
                text += "\n".join(explain.wrap(line)) + "\n"
        return text + "".join("\n".join(explain.wrap(line)) + "\n" for line in written)
    if fmt == "csv":
        out = res.table
        for key, (table, _) in extra.items():
            out = out.join(table.add_prefix(SECTIONS[key]))
        return str(out.to_csv())
    table = json.loads(res.table.reset_index().to_json(orient="records"))
    doc = {
        "nobs": res.nobs, "start": res.start, "parameters": res.parameters,
        "n_arms": res.counts.n_arms, "states": [str(s) for s in res.counts.labels],
        "action_context": res.counts.action_context, "selected": res.selected,
        "method": res.method, "n_boot": res.n_boot, "tests": res.test_description(),
        "level": res.level, "level_rule": res.level_rule, "test_level": res.test_level,
        "criterion": res.criterion_description(),
        "cv": res.cv, "cv_rule": res.cv_rule, "cv_criterion": res.cv_description() or None,
        "warnings": res.warnings, "table": table,
        "sample": dataclasses.asdict(res.facts) if res.facts else None,
        "notes": explain.notes(res, explain.WORDINGS["markovtest"]) if res.facts else [],
        "verdict": explain.verdict(res, explain.WORDINGS["markovtest"].further),
        "chains": {str(h): _chain_records(res, h) for h in sorted(set(res.selected.values()))},
        "written": list(written),
    }
    for key, (table, info) in extra.items():
        fields = {k: v for k, v in info.items() if k != "heading"}
        doc[key] = {**fields, "table": json.loads(table.reset_index().to_json(orient="records"))}
    return json.dumps(doc, indent=2) + "\n"


def _chain_records(res: OrderSelectionResults, h: int) -> list[dict[str, Any]]:
    """The fitted order-h chain of the common sample: one record per observed context."""
    probs = res.counts.marginalize(h).probabilities
    probs.columns = [f"p({lab})" for lab in probs.columns]
    frame = probs.reset_index()
    return json.loads(frame.astype({c: str for c in frame.columns[:probs.index.nlevels]})
                      .to_json(orient="records"))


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
    check_output(*(p for p in (args.output, args.plot, args.save_chain) if p))
    panel, by = _load(args)
    with warnings.catch_warnings():  # reported in the output (a "warning:" line, JSON field)
        warnings.simplefilter("ignore", SparseTableWarning)
        res = select_order(panel, max_order=args.max_order,
                           action_context=args.action_context, parameters=args.parameters,
                           start=args.start, cv=args.cv, alpha=args.alpha,
                           level=args.level, method=args.method, n_boot=args.n_boot,
                           random_state=args.seed, level_rule=args.level_rule,
                           cv_rule=args.cv_rule)
    extra = {}
    if args.groups:
        extra["homogeneity"] = _homogeneity(panel, res, args)
    if args.stationarity or args.stationarity_by:
        extra["stationarity"] = _stationarity_section(panel, res, args, by)
    if args.gof:
        extra["gof"] = _gof_section(panel, args)
    written = [_save_chain(panel, res, args)] if args.save_chain else []
    text = _render(res, args.format, extra, written)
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
    order,n_contexts,n_params,llf,aic,bic,g2,x2,df,p_g2,p_x2,small_expected,method,pvalue,p_vs_max,rel_nll_improvement
    0,2,2,...
    0
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # usage errors (one line, status 2) and --help (status 0)
        return int(exc.code or 0)
    try:
        code = run(args)
        sys.stdout.flush()      # a reader gone shows here, not at exit
        return code
    except BrokenPipeError:
        return reader_gone()
    except (ValueError, TypeError, OSError) as exc:
        msg = command_message(exc, MARKOVTEST_ADVICE, MARKOVTEST_NAMES)
        sys.stderr.write(f"markovtest: error: {msg}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
