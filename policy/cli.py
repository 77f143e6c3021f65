"""The ``tari`` command: simulate and compare policies, reproduce the paper, run the demo."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from markovtest.cli import OneLineParser, at_least

__all__ = ["build_parser", "main"]

DESCRIPTION = """\
TARI: whom to call when calls are scarce and behaviour is not Markovian.

  tari demo                     a one-minute tour on built-in data
  tari simulate ...             compare policies on the paper's synthetic agents
  tari reproduce synthetic ...  the paper's synthetic experiment (N = 90, k = 9) as a report
"""


_positive = at_least(int, 1)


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
    sub = p.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    sim = sub.add_parser("simulate", help="compare policies on synthetic agents",
                         description="Simulate scheduling policies on the paper's synthetic "
                         "agents (test noise) and report engagement and TARI's relative "
                         "improvement with 95 % intervals over runs.")
    sim.add_argument("--arms", type=_positive, default=90, help="N arms (default 90)")
    sim.add_argument("--budget", type=int, default=9, help="k actions a step (default 9)")
    sim.add_argument("--horizon", type=_positive, default=52, help="steps (default 52)")
    sim.add_argument("--runs", type=_positive, default=10, help="independent runs (default 10)")
    sim.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    sim.add_argument("--train", type=_positive, default=1000,
                     help="agents in the training population (default 1000)")
    sim.add_argument("--policies", default="tari,whittle,round-robin,random,control",
                     help="comma-separated: tari, whittle, myopic, round-robin, random, "
                          "control (default: all but myopic)")
    sim.add_argument("--output-dir", default="tari-simulation", metavar="DIR",
                     help="where engagement.csv/png and improvement.csv go")
    sim.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep = sub.add_parser("reproduce", help="the paper's synthetic experiment as a report",
                         description="N = 90, k = 9: TARI against Whittle (2, 5, 9 bins; "
                         "history 1, 2, 3, 5), myopic, round-robin, random and control, with "
                         "the paper's numbers beside ours, as Markdown + CSV + PNG.")
    rep.add_argument("which", choices=["synthetic"])
    rep.add_argument("--runs", type=_positive, default=10)
    rep.add_argument("--seed", type=int, default=0)
    rep.add_argument("--output-dir", default="tari-report", metavar="DIR")
    rep.add_argument("--no-progress", action="store_true")
    rep.add_argument("--n-jobs", type=_positive, default=2,
                     help="runs in parallel processes (default 2; results do not depend on it)")
    rep.add_argument("--no-grid", action="store_true",
                     help="skip the tables varying N (30, 90, 120, 600) and k (1, 9, 18)")
    demo = sub.add_parser("demo", help="a one-minute tour on built-in data")
    demo.add_argument("--output-dir", default="tari-demo", metavar="DIR")
    return p


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _simulate(args: argparse.Namespace) -> int:
    from .simulation import simulate

    names = [s.strip() for s in args.policies.split(",") if s.strip()]
    res = simulate(names, n_arms=args.arms, budget=args.budget, horizon=args.horizon,
                           runs=args.runs, seed=args.seed, n_train=args.train,
                           progress=not args.no_progress)
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    res.curves().to_csv(out / "engagement.csv")
    res.plot().figure.savefig(out / "engagement.png", dpi=110)
    _say(f"mean engagement (% of non-random arms), N={args.arms}, k={args.budget}, "
         f"{args.runs} runs, seed {args.seed}:")
    _say(res.curves().mean().round(1).to_string())
    if "TARI" in res.engagement and len(res.engagement) > 1:
        imp = res.improvement().round(1)
        imp.to_csv(out / "improvement.csv")
        _say("\nrelative improvement of TARI (%):")
        _say(imp.to_string())
    _say(f"\nwritten: {out / 'engagement.csv'}, {out / 'engagement.png'}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import grid_comparison, main_comparison, write_grid, write_report

    t0 = time.perf_counter()
    res = main_comparison(runs=args.runs, seed=args.seed, progress=not args.no_progress,
                          n_jobs=args.n_jobs)
    out = Path(args.output_dir)
    text = write_report(res, out)
    if not args.no_grid:
        grid = grid_comparison(runs=args.runs, seed=args.seed, progress=not args.no_progress,
                               n_jobs=args.n_jobs, main=res)
        text += "\n" + write_grid(grid, out)
        (out / "report.md").write_text(text)
    _say(text)
    _say(f"{time.perf_counter() - t0:.0f} s with {args.n_jobs} process(es)")
    return 0


def _demo(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from forecast import KNNForecaster, split_arms, walk_forward
    from markovtest import discretize, select_order
    from markovtest.datasets import load_heartsteps

    from .simulation import simulate
    from .synthetic import SyntheticConfig, make_agents, simulate_agents

    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    _say("1. Is walking Markovian? HeartSteps (37 people, 5 decisions a day), 1 = at least "
         "100 steps in 30 minutes, the suggestion as context:")
    res = select_order(discretize(load_heartsteps(), threshold=100), max_order=5, cv=5,
                       random_state=0)
    _say(res.table[["llf", "bic", "p_g2", "rel_nll_improvement",
                    "cv_rel_nll_improvement"]].round(4).to_string())
    _say(f"   selected orders: {res.selected}")
    res.plot().figure.savefig(out / "markov_order.png", dpi=110)

    _say("\n2. Forecasting engagement: kNN forecaster on synthetic agents, h = 7, test agents "
         "with the higher test noise, random agents excluded:")
    train, _ = split_arms(simulate_agents(make_agents(1000, random_state=1), random_state=2),
                          (0.8, 0.2), random_state=0)
    test = simulate_agents(make_agents(150, config=SyntheticConfig.test(), random_state=3),
                    random_state=4)
    types = test.features["type"].to_numpy() if test.features is not None else None
    test = test.subset(types != "random")
    f = KNNForecaster(features=("feature",)).fit(train)
    wf = walk_forward(f, test)
    _say(f"   MAE@1 {wf.mae_1:.4f}, MAE@end {wf.mae_end:.4f} (paper's best deep models: "
         "0.0254 and 0.1473)")
    wf.plot(n_arms=6, threshold=0.25)[0].figure.savefig(out / "forecasts.png", dpi=100)

    _say("\n3. Whom to call: N = 60 synthetic arms, k = 6 calls a step, 20 steps, 2 runs:")
    sim = simulate(["tari", "whittle", "round-robin", "random", "control"],
                           n_arms=60, budget=6, horizon=20, runs=2, n_train=400)
    _say(sim.curves().mean().round(1).to_frame("mean engagement (%)").to_string())
    _say("   relative improvement of TARI (%):")
    _say(sim.improvement().round(1).to_string())
    sim.plot().figure.savefig(out / "engagement.png", dpi=110)
    _say(f"\nplots in {out}/ (markov_order.png, forecasts.png, engagement.png); "
         f"{time.perf_counter() - t0:.0f} s")
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "simulate": _simulate, "reproduce": _reproduce, "demo": _demo,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tari`` command.

    Parameters
    ----------
    argv : sequence of str, optional

    Returns
    -------
    int
        0 on success, 2 on a usage or data error (one line on stderr).

    Examples
    --------
    >>> from policy.cli import main
    >>> main(["simulate", "--arms", "5", "--budget", "9"])
    2
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        return COMMANDS[args.command](args)
    except (ValueError, TypeError, OSError) as exc:
        sys.stderr.write(f"tari: error: {' '.join(str(exc).split())}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

