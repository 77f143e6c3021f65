"""The ``tari`` command line's arguments: the parser of every subcommand and its help texts."""

from __future__ import annotations

import argparse

from forecast import FORECASTERS
from markovtest import __version__
from markovtest.cli import OneLineParser, at_least
from markovtest.parse import ACTION_SPELLINGS
from policy.offline.replay import DEVIATIONS

__all__ = ["DESCRIPTION", "RANK_EPILOG", "build_parser"]

_positive = at_least(int, 1)
_nonnegative = at_least(int, 0)


DESCRIPTION = """\
TARI: whom to call when calls are scarce and behaviour is not Markovian.

  tari demo                     a one-minute tour on built-in data
  tari fit HISTORY ...          train a forecaster on your own long-format file
  tari rank CURRENT ...         the weekly call list from a fitted model
  tari evaluate HISTORY ...     compare policies on your data by counterfactual replay
  tari simulate ...             compare policies on the paper's synthetic agents
  tari reproduce synthetic ...  the paper's synthetic experiment (N = 90, k = 9) as a report
  tari reproduce map ...        TARI's lead over Whittle across the experiment's readings
"""


RANK_EPILOG = """\
CALLS.csv, one row per call, best first, in the model's own column names:
  rank             1 = call first
  ARM, TIME        the arm and the time of its last recorded state (your --arm, --time)
  STATE            that state, in your units (your --state)
  tari_index       steps_if_called / steps_if_not: how many times longer a call now keeps
                   the arm engaged (1: the call changes nothing in the forecast)
  steps_if_called  forecast step at which the arm drops below the threshold if called
                   once now (horizon + 1: engaged throughout the horizon)
  steps_if_not     the same if never called
  reason           the above in words, with the rank among the ranked arms and any ties
CALLS_skipped.csv: ARM, reason (too short a history, a missing action, a stale last
state, or cool-down).

exit status: 0 the call list is complete; 2 a usage or data error (one line on stderr,
nothing written); 3 fewer arms can be called than --budget: CALLS.csv holds those that
can (possibly none), CALLS_skipped.csv why the others cannot, one line on stderr.
"""


def _columns_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--arm", required=True, help="column of the arm (person) identifier")
    p.add_argument("--time", required=True, help="column of the time step (week)")
    p.add_argument("--state", required=True, help="column of the state (engagement)")
    p.add_argument("--action", required=True,
                   help=f"column of the action: 1 = called, 0 = not ({ACTION_SPELLINGS})")
    p.add_argument("--features", default="", metavar="COLS",
                   help="comma-separated static per-arm feature columns")
    p.add_argument("--state-scale", nargs=2, type=float, default=(0.0, 1.0),
                   metavar=("LOW", "HIGH"),
                   help="declared range of the raw states, mapped to [0, 1] (default 0 1); "
                        "a state outside it is an error")
    p.add_argument("--log-scale", action="store_true",
                   help="map log(1 + x - LOW) / log(1 + HIGH - LOW) (for counts)")
    p.add_argument("--missing-action", choices=["keep", "0"], default="keep",
                   help="keep a missing action missing (default) or read it as 0 where the "
                        "state was recorded")


def _engine_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--engine", choices=["local", "dask"], default="local",
                   help="local: this process (default); dask: a Dask cluster")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (default with --engine dask: a local "
                        "cluster on this machine)")


def _plan_args(p: argparse.ArgumentParser) -> None:
    from policy.core.plan_policy import PLAN_DEFAULTS
    from policy.core.plans import PLAN_FORMS, PLAN_VALUES

    d = PLAN_DEFAULTS
    p.add_argument("--plan-form", choices=list(PLAN_FORMS), default=None,
                   help="tari-plan's index over its call plans (wait D, then M calls, then "
                        "never): price = the largest price per call at which calling now "
                        "is part of the arm's best plan; repeat = the best forecast gain "
                        "per call of a run of calls starting now; wait = that gain now less "
                        "its best later start; gain = u - v; once = u / v, TARI's "
                        f"(default {d['form']})")
    p.add_argument("--plan-value", choices=list(PLAN_VALUES), default=None,
                   help="what a plan is worth: engaged = forecast steps at or above the "
                        "threshold; passage = steps until the forecast first falls below "
                        f"it, TARI's u and v (default {d['value']})")
    p.add_argument("--max-wait", type=_nonnegative, default=None, metavar="D",
                   help=f"tari-plan: longest wait before a plan's first call (default "
                        f"{d['max_wait']})")
    p.add_argument("--max-calls", type=_positive, default=None, metavar="M",
                   help=f"tari-plan: most calls in a plan (default {d['max_calls']})")


def _reading_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--warmup", choices=["passive", "pad"], default="passive",
                   help="history before the first decision: 7 real passive steps (default) "
                        "or padded with the start state")
    p.add_argument("--feature", choices=["type", "index"], default="type",
                   help="the agents' noisy feature: one-hot of the type (default) or the "
                        "type index as one number")
    p.add_argument("--feature-noise", type=float, default=None, metavar="SD",
                   help="sd of the feature's noise (default 0.25)")
    p.add_argument("--forecaster", choices=["gbm", "knn", "arx"], default="gbm",
                   help="TARI's and myopic's forecaster (default gbm on the change)")
    p.add_argument("--metric", choices=["steps", "run-steps", "runs"], default="steps",
                   help="relative improvement: of the run-averaged curves per step "
                        "(default), per (run, step), or of per-run time averages")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``tari`` command.

    Returns
    -------
    argparse.ArgumentParser

    Examples
    --------
    >>> from policy.cli import build_parser
    >>> build_parser().parse_args(["simulate", "--budget", "3"]).budget
    3
    """
    p = OneLineParser(prog="tari", description=DESCRIPTION,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"tari {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    sim = sub.add_parser("simulate", help="compare policies on synthetic agents",
                         description="Simulate scheduling policies on the paper's synthetic "
                         "agents (test noise) and report engagement and TARI's lead, relative "
                         "(%) and absolute (points), with 95 % intervals over runs.")
    sim.add_argument("--arms", type=_positive, default=90, help="N arms (default 90)")
    sim.add_argument("--budget", type=int, default=9, help="k actions a step (default 9)")
    sim.add_argument("--horizon", type=_positive, default=52, help="steps (default 52)")
    sim.add_argument("--runs", type=_positive, default=10, help="independent runs (default 10)")
    sim.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    sim.add_argument("--train", type=_positive, default=1000,
                     help="agents in the training population (default 1000)")
    sim.add_argument("--policies", default="tari,whittle,round-robin,random,control",
                     help="comma-separated: tari, tari-oracle (Algorithm 1 with the true "
                          "simulator), tari-plan (TARI's index over plans of repeat calls, "
                          "see --plan-form), tari-plan-oracle (the same on the true "
                          "simulator), whittle, myopic, round-robin, random, control "
                          "(default: tari, whittle, round-robin, random, control)")
    _plan_args(sim)
    _reading_args(sim)
    sim.add_argument("--output-dir", default="tari-simulation", metavar="DIR",
                     help="where engagement.csv/png, improvement.csv and difference.csv go")
    sim.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep = sub.add_parser("reproduce", help="the paper's synthetic experiment as a report, "
                         "or the map of its readings",
                         description="synthetic: N = 90, k = 9, TARI against Whittle (2, 5, "
                         "9 bins; history 1, 2, 3, 5), myopic, round-robin, random and "
                         "control, with the paper's numbers beside ours, as Markdown + CSV + "
                         "PNG. map: TARI's lead over every Whittle variant, round-robin and "
                         "random at each reading of what the text leaves open (28 points, 3 "
                         "runs each). --no-grid, --sensitivity, --sensitivity-runs and "
                         "--engine dask are for synthetic only.")
    rep.add_argument("which", choices=["synthetic", "map"],
                     help="synthetic: the paper's synthetic experiment; map: TARI's lead over "
                          "the Whittle variants across the experiment's unknown readings "
                          "(reading_map.csv and reading_map.png)")
    rep.add_argument("--runs", type=_positive,
                     help="independent runs per policy (default 10; per point of the map, 3)")
    rep.add_argument("--seed", type=int, default=0,
                     help="seed of every run (default 0: the report is reproducible)")
    rep.add_argument("--output-dir", default="tari-report", metavar="DIR",
                     help="folder of the report, tables and plots (default tari-report)")
    rep.add_argument("--no-progress", action="store_true",
                     help="no progress bar on stderr")
    rep.add_argument("--n-jobs", type=_positive, default=2,
                     help="runs in parallel processes (default 2; results do not depend on it)")
    rep.add_argument("--no-grid", action="store_true",
                     help="synthetic: skip the tables varying N (30, 90, 120, 600) and k (1, 9, "
                          "18)")
    rep.add_argument("--sensitivity", action="store_true",
                     help="synthetic: also the main table under each reading toggled one at "
                          "a time "
                          "(warm-up, feature, metric, forecaster, training population)")
    rep.add_argument("--sensitivity-runs", type=_positive, metavar="N",
                     help="runs per reading of the sensitivity table (default --runs)")
    _engine_args(rep)
    fit = sub.add_parser("fit", help="train a forecaster on your own history file",
                         description="Train a next-state forecaster on a long-format CSV or "
                         "Parquet file (one row per arm and time) and write a safe model file "
                         "(skops: no code runs on load) that remembers the columns, the state "
                         "scale, the threshold and the versions.")
    fit.add_argument("data", metavar="HISTORY",
                     help="the programme's history: CSV or Parquet file, or directory")
    _columns_args(fit)
    fit.add_argument("--forecaster", choices=[*FORECASTERS, "auto"], default="arx",
                     help="forecaster kind: arx (linear), gbm (gradient boosting), knn "
                          "(nearest neighbours), or auto: the kind and history whose "
                          "rollouts err least on arms held out of the fit (the smallest "
                          "history within one standard error of the best; the table is "
                          "printed) (default arx)")
    fit.add_argument("--history", type=_positive, metavar="H",
                     help="past states in a window (default 8; not with auto)")
    fit.add_argument("--histories", metavar="LIST",
                     help="auto: comma-separated histories compared (default 2,4,8)")
    fit.add_argument("--forecasters", metavar="LIST",
                     help=f"auto: comma-separated kinds compared (default {','.join(FORECASTERS)})")
    fit.add_argument("--folds", type=at_least(int, 2), metavar="K",
                     help="auto: folds of whole arms, each held out once (default 3)")
    fit.add_argument("--horizon", type=_positive, metavar="N",
                     help="auto: steps of each scored rollout, from every complete window of "
                          "a held-out arm under its recorded actions (default 52, rank's)")
    fit.add_argument("--threshold", type=float,
                     help="engagement threshold in the state's own units, stored for rank")
    fit.add_argument("--no-progress", action="store_true",
                     help="auto: no progress bar on stderr")
    fit.add_argument("--seed", type=int, default=0,
                     help="seed of the gbm model and of auto's folds (default 0)")
    fit.add_argument("--output", required=True, metavar="MODEL.skops",
                     help="model file to write; its name must end in .skops (a skops file, "
                          "not a pickle)")
    rank = sub.add_parser("rank", help="the weekly call list",
                          description="Rank every arm of CURRENT by its TARI index under a "
                          "model from `tari fit` and write the calls, best first, with the "
                          "index and the two forecasts behind it. Arms that cannot be ranked "
                          "or called are written beside it (*_skipped.csv) with the reason.",
                          epilog=RANK_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    rank.add_argument("current", metavar="CURRENT",
                      help="CSV or Parquet file, or directory of Parquet files")
    rank.add_argument("--model", required=True, metavar="MODEL",
                      help="the model file tari fit wrote (.skops); it names the columns CURRENT "
                           "must have")
    rank.add_argument("--budget", required=True, metavar="K|FRACTION",
                      help="calls to make, or a fraction of the arms (0.02)")
    rank.add_argument("--threshold", type=float,
                      help="engagement threshold in the state's units (default: the model's)")
    rank.add_argument("--horizon", type=_positive, default=52,
                      help="forecast horizon H (default 52)")
    rank.add_argument("--cooldown", type=_nonnegative, default=0, metavar="W",
                      help="do not call arms called in the W steps before now (default 0)")
    rank.add_argument("--max-age", type=_nonnegative, metavar="N",
                      help="skip arms whose last state is over N steps older than the "
                           "latest (default: no limit)")
    rank.add_argument("--index", choices=["tari", "plan"], default="tari",
                      help="tari: the paper's u / v (default); plan: tari-plan's index over "
                           "plans of repeat calls (--plan-form; CALLS.csv then has plan_index, "
                           "value_if_called and value_if_never, the values of calling once "
                           "now and of never calling in --plan-value's terms, in place of "
                           "tari_index, steps_if_called and steps_if_not)")
    _plan_args(rank)
    rank.add_argument("--seed", type=int, default=0, help="breaks ties (default 0)")
    rank.add_argument("--output", required=True, metavar="CALLS.csv",
                      help="the call list (columns below); the arms not ranked and why go "
                           "to CALLS_skipped.csv")
    rank.add_argument("--block-rows", type=_positive, default=500_000, metavar="N",
                      help="local engine: read and score the file N rows at a time "
                           "(default 500000)")
    rank.add_argument("--no-progress", action="store_true",
                      help="local engine: no progress bar on stderr (by default one counts "
                           "the arms scored, with their rate, after a first pass over the "
                           "file; the dask engine shows none)")
    _engine_args(rank)
    ev = sub.add_parser("evaluate", help="compare policies on your data by replay",
                        description="The paper's real-data evaluation: policies learn from "
                        "training arms and schedule the test arms; where a policy's action "
                        "differs from the record a counterfactual forecaster trained on all "
                        "arms supplies the states (Method 1), or one state before the arm "
                        "leaves (Method 2). Writes the paper's metric table, drops prevented "
                        "vs control and high dropout-risk arms reached (Markdown, CSV, PNG).")
    ev.add_argument("data", metavar="HISTORY",
                    help="the programme's history: CSV or Parquet file, or directory")
    _columns_args(ev)
    ev.add_argument("--threshold", type=float, required=True,
                    help="engagement threshold in the state's own units")
    ev.add_argument("--deviation", choices=list(DEVIATIONS), default="fill",
                    help="what happens to an arm once a policy's call differs from its "
                         "record: fill (counterfactual fill, the paper's Method 1; default) "
                         "= the counterfactual forecaster supplies the arm's states from "
                         "then on; exit (exit at the first deviation, Method 2) = it "
                         "supplies one state, then the arm leaves the replay")
    ev.add_argument("--budget", required=True, metavar="K|FRACTION",
                    help="actions a step, or a fraction of the test arms")
    ev.add_argument("--policies", default="tari,whittle,round-robin,random,control",
                    help="comma-separated, tari first: tari, tari-plan (TARI's index over "
                         "plans of repeat calls, see --plan-form), whittle, myopic, "
                         "round-robin, random, control (control always runs)")
    _plan_args(ev)
    ev.add_argument("--forecaster", choices=list(FORECASTERS), default="arx",
                    help="kind of TARI's and the counterfactual forecaster (default arx)")
    ev.add_argument("--history", type=_positive, default=8,
                    metavar="H", help="past states in a forecaster's window; the replay starts "
                                      "after the first H steps of each record (default 8)")
    ev.add_argument("--horizon", type=_positive, default=52, help="TARI's horizon (default 52)")
    ev.add_argument("--test-fraction", type=float, default=0.2,
                    help="share of arms evaluated; the rest train the policies (default 0.2)")
    ev.add_argument("--runs", type=_positive, default=10, help="replays (default 10)")
    ev.add_argument("--seed", type=int, default=0,
                    help="seed of the split, the forecasters and the replays (default 0)")
    ev.add_argument("--gaps", choices=["exclude", "model"], default="exclude",
                    help="test arms with a gap in the record: leave out (default, listed in "
                         "excluded.csv) or fill by the counterfactual model")
    ev.add_argument("--critical-first", type=_positive, default=6, metavar="N",
                    help="critical arm: engaged at least once in the first N steps (default 6)")
    ev.add_argument("--critical-last", type=_positive, default=6, metavar="N",
                    help="... and not engaged in each of the last N steps (default 6)")
    ev.add_argument("--critical-any-action", action="store_true",
                    help="... also arms acted on in the record (default: never acted on)")
    ev.add_argument("--n-jobs", type=_positive, default=1,
                    help="replays in parallel processes (default 1; results do not depend "
                         "on it)")
    ev.add_argument("--output-dir", default="tari-evaluation", metavar="DIR",
                    help="folder of report.md, the metric tables and the plot "
                         "(default tari-evaluation)")
    ev.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    demo = sub.add_parser("demo", help="a one-minute tour on built-in data",
                          description="The Markov test on the bundled HeartSteps data, a "
                                      "forecaster's walk-forward errors on the paper's agents, "
                                      "and TARI against its baselines on 60 arms, with plots.")
    demo.add_argument("--output-dir", default="tari-demo", metavar="DIR",
                      help="folder of the three plots (default tari-demo)")
    for command in sub.choices.values():     # errors from data begin as argparse's do
        command.set_defaults(prog=command.prog)
    return p
