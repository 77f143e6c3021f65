"""The ``tari`` command: simulate and compare policies, reproduce the paper, run the demo."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from forecast import FORECASTERS, StateScale
from markovtest.cli import command_message, reader_gone
from markovtest.files import atomic_write, check_output, write_file
from policy.cli_args import build_parser

__all__ = ["build_parser", "main"]


def _configs(args: argparse.Namespace) -> dict[str, Any]:
    from policy.synthetic.agents import SyntheticConfig

    kw: dict[str, Any] = {"feature": args.feature}
    if args.feature_noise is not None:
        if not args.feature_noise >= 0:
            raise ValueError(f"--feature-noise must be >= 0; got {args.feature_noise}")
        kw["feature_noise"] = args.feature_noise
    return {"train_config": SyntheticConfig(**kw), "test_config": SyntheticConfig.test(**kw),
            "warmup": args.warmup, "forecaster": args.forecaster}


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _written(folder: str | Path, names: Sequence[str]) -> str:
    """``written: DIR/ (a, b, c)``, the folder as the user gave it."""
    return f"written: {Path(folder)}/ ({', '.join(names)})"


#: tari-plan's options on the command line, by the name make_policy gives them.
PLAN_OPTIONS = {"plan_form": "form", "plan_value": "value", "max_wait": "max_wait",
                "max_calls": "max_calls"}


def _plan(args: argparse.Namespace, used: bool) -> dict[str, Any]:
    """tari-plan's plans from the command line, as make_policy takes them (the defaults
    where an option is not given); an option given where no plan index is used
    (``used``: tari-plan among the policies, or ``rank --index plan``) is an error."""
    from policy.core.plan_policy import PLAN_DEFAULTS

    given = [k for k in PLAN_OPTIONS if getattr(args, k) is not None]
    if given and not used:
        flag = "--" + given[0].replace("_", "-")
        where = "--index plan" if args.command == "rank" else "tari-plan in --policies"
        raise ValueError(f"{flag} applies only to the plan index: it needs {where}")
    return {k: PLAN_DEFAULTS[v] if getattr(args, k) is None else getattr(args, k)
            for k, v in PLAN_OPTIONS.items()}


def _uses_plan(policies: str) -> bool:
    """Whether a --policies list holds tari-plan or tari-plan-oracle."""
    return any(p.strip().startswith("tari-plan") for p in policies.split(","))


def _simulate(args: argparse.Namespace) -> int:
    from policy.synthetic.simulation import simulate

    names = [s.strip() for s in args.policies.split(",") if s.strip()]
    res = simulate(names, n_arms=args.arms, budget=args.budget, horizon=args.horizon,
                   runs=args.runs, random_state=args.seed, n_train=args.train,
                   progress=not args.no_progress, plan=_plan(args, _uses_plan(args.policies)),
                   **_configs(args))
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    with_tari = "TARI" in res.engagement and len(res.engagement) > 1
    imp = res.improvement(how=args.metric).round(1) if with_tari else None
    diff = res.difference().round(1) if with_tari else None
    names = ["engagement.csv", "engagement.png"] + (["improvement.csv", "difference.csv"]
                                                    if with_tari else [])
    with atomic_write(*(out / n for n in names)) as tmps:
        res.curves().to_csv(tmps[0])
        res.plot().figure.savefig(tmps[1], dpi=110, format="png")
        if imp is not None and diff is not None:
            imp.to_csv(tmps[2])
            diff.to_csv(tmps[3])
    _say(res.summary(args.metric))
    _say("\n" + _written(out, names))
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from contextlib import ExitStack

    from policy.synthetic.reproduce import (
        reproduction,
        sensitivity,
        write_grid,
        write_report,
        write_sensitivity,
    )

    t0 = time.perf_counter()
    n_jobs = args.n_jobs
    if args.which == "map":
        return _reading_map(args, t0)
    args.runs = args.runs or 10
    with ExitStack() as stack:
        extra: dict[str, Any] = {}
        if args.engine == "dask":  # the runs become tasks on the cluster
            from policy.deploy.engine import dask_client

            extra["client"] = stack.enter_context(dask_client(args.scheduler))
        res, grid = reproduction(runs=args.runs, random_state=args.seed, grid=not args.no_grid,
                                 progress=not args.no_progress, n_jobs=n_jobs, **extra)
        out = Path(args.output_dir)
        text = write_report(res, out)
        if grid:
            text += "\n" + write_grid(grid, out)
        if args.sensitivity:
            tab = sensitivity(runs=args.sensitivity_runs or args.runs, random_state=args.seed,
                              progress=not args.no_progress, n_jobs=n_jobs, **extra)
            text += "\n" + write_sensitivity(tab, out)
        write_file(out / "report.md", lambda tmp: tmp.write_text(text))
    _say(text)
    where = "on Dask" if args.engine == "dask" else f"with {args.n_jobs} process(es)"
    _say(f"{time.perf_counter() - t0:.0f} s {where}")
    return 0


def _reading_map(args: argparse.Namespace, t0: float) -> int:
    from policy.synthetic.reading_map import reading_map, write_reading_map

    given = [flag for flag, on in (("--no-grid", args.no_grid),
                                   ("--sensitivity", args.sensitivity),
                                   ("--sensitivity-runs", args.sensitivity_runs),
                                   ("--engine dask", args.engine == "dask")) if on]
    if given:
        raise ValueError(f"map does not take {', '.join(given)} (synthetic only)")
    tab = reading_map(runs=args.runs or 3, random_state=args.seed, n_jobs=args.n_jobs,
                      progress=not args.no_progress)
    _say(write_reading_map(tab, Path(args.output_dir)))
    _say(f"{time.perf_counter() - t0:.0f} s with {args.n_jobs} process(es)")
    return 0


def _scale(args: argparse.Namespace) -> StateScale:
    return StateScale(args.state_scale[0], args.state_scale[1], args.log_scale)


def _list_arg(text: str | None, flag: str, kind: type) -> list[Any] | None:
    """A comma-separated flag's values (None if not given); one line naming a bad one."""
    if text is None:
        return None
    items = [x.strip() for x in text.split(",")]
    if len(set(items)) != len(items):
        raise ValueError(f"{flag} names a value twice; got {text!r}")
    if kind is int:
        bad = [x for x in items if not x.isdigit() or int(x) < 1]
        if bad or not items:
            raise ValueError(f"{flag} must be comma-separated positive integers; got {text!r}")
        return [int(x) for x in items]
    bad = [x for x in items if x not in FORECASTERS]
    if bad:
        raise ValueError(f"{flag}: unknown forecaster {bad[0]!r}; choose from "
                         f"{', '.join(FORECASTERS)}")
    return items


def _fit(args: argparse.Namespace) -> int:
    from policy.deploy.deployment import (
        Columns,
        fit_deployment,
        save_deployment,
        select_deployment,
    )

    if Path(args.output).suffix.lower() != ".skops":
        raise ValueError(f"--output {args.output!r}: tari fit writes a skops model file (no "
                         "code runs when it is loaded, unlike a pickle); give a name ending "
                         "in .skops")
    check_output(args.output)
    cols = Columns(args.arm, args.time, args.state, args.action,
                   tuple(c.strip() for c in args.features.split(",") if c.strip()))
    if args.forecaster == "auto":
        if args.history is not None:
            raise ValueError("--history is chosen by --forecaster auto; give the candidates "
                             "with --histories")
        f, dep, sel = select_deployment(
            args.data, cols, _scale(args), _list_arg(args.forecasters, "--forecasters", str),
            _list_arg(args.histories, "--histories", int) or (2, 4, 8), args.folds or 3,
            args.horizon or 52, args.threshold, args.missing_action, args.seed,
            not args.no_progress)
        _say(sel.summary() + "\n")
    else:
        given = [flag for flag in ("histories", "forecasters", "folds", "horizon")
                 if getattr(args, flag) is not None]
        if given:
            raise ValueError(f"--{given[0]} is for --forecaster auto only")
        f, dep = fit_deployment(args.data, cols, _scale(args), args.forecaster,
                                args.history or 8, args.threshold, args.missing_action,
                                args.seed)
    save_deployment(f, dep, args.output)
    _say(f"fitted {dep.forecaster} (history {f.history}) on {dep.info['windows']} "
         f"windows of {dep.info['arms']} arms; states {dep.scale} -> [0, 1]"
         + ("" if dep.threshold is None else f", threshold {dep.threshold:g}"))
    _say(f"written: {args.output}")
    return 0


def _rank(args: argparse.Namespace) -> int:
    from policy.deploy.calls import TooFewCallable, reason_counts, select_calls, skipped_path
    from policy.deploy.deployment import load_deployment
    from policy.deploy.stream import rank_file

    out = Path(args.output)
    check_output(out, skipped_path(out))
    model, dep = load_deployment(args.model)
    s_star = dep.unit_threshold(args.threshold)
    plan = None
    given = _plan(args, args.index == "plan")
    if args.index == "plan":
        from policy.core.plan_policy import check_plan

        plan = {PLAN_OPTIONS[k]: v for k, v in given.items()}
        check_plan(plan["form"], plan["value"], plan["max_wait"], plan["max_calls"],
                   args.cooldown, args.horizon)
    t0 = time.perf_counter()
    short = None
    try:
        if args.engine == "dask":
            from policy.deploy.engine import dask_client, score_arms_dask

            with dask_client(args.scheduler) as client:
                scores = score_arms_dask(args.current, model, dep, client, s_star,
                                         args.horizon, args.cooldown, args.max_age, plan)
            calls = select_calls(scores, args.budget, args.seed, plan)
        else:
            calls = rank_file(args.current, model, dep, args.budget, s_star, args.horizon,
                              args.cooldown, args.max_age, args.seed, args.block_rows,
                              progress=not args.no_progress, plan=plan)
    except TooFewCallable as exc:
        short, calls = exc, exc.calls
    calls = dep.in_own_terms(calls, args.horizon)
    calls.write(out)
    _say(f"{calls.n_arms} arms, {calls.budget} call{'' if calls.budget == 1 else 's'}, "
         f"{len(calls.skipped)} not rankable or "
         f"in cool-down; read, scored and ranked in {time.perf_counter() - t0:.1f} s "
         f"({args.engine} engine; start-up and loading the model not counted)")
    if len(calls.calls):
        with pd.option_context("display.width", 100, "display.max_colwidth", 60):
            _say(calls.calls.drop(columns="reason").head(10).to_string(index=False))
        _say(f"reason of rank 1: {calls.calls['reason'].iloc[0]}")
        drawn, tied, index = calls.drawn()
        if drawn:
            which = (f"all {drawn:,} calls were" if drawn == calls.budget else
                     f"the last {drawn:,} of the {calls.budget:,} calls were")
            _say(f"note: {which} drawn by the seed (--seed {args.seed}) among the {tied:,} "
                 f"arms tied at index {index:.3g}; another seed calls others among them")
    if len(calls.skipped):
        counts = reason_counts(calls.skipped)
        rest = (f"; {counts.iloc[3:].sum()} x other reasons ({skipped_path(out)})"
                if len(counts) > 3 else "")
        _say("not ranked: " + "; ".join(f"{n} x {r}" for r, n in counts.head(3).items()) + rest)
    behind, latest, oldest = calls.behind()
    if behind and args.max_age is None:
        _say(f"note: {behind} ranked arm{'s have' if behind > 1 else ' has'} no state at the "
             f"latest time {latest} (the oldest last state is at {oldest}), scored as if "
             f"{'their' if behind > 1 else 'its'} last state were now; --max-age N skips arms "
             "more than N steps behind")
    _say(f"written: {out}, {skipped_path(out)}")
    if short is not None:
        held = (f"{out} holds the {calls.budget} that can be made" if calls.budget
                else f"{out} is empty (its header only)")
        sys.stderr.write(f"{args.prog}: error: {short}; {held}, {skipped_path(out)} says why "
                         "each other arm cannot be called\n")
        return 3
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from policy.deploy.deployment import Columns, Deployment, read_panel
    from policy.offline.evaluation import CriticalRule, evaluate

    cols = Columns(args.arm, args.time, args.state, args.action,
                   tuple(c.strip() for c in args.features.split(",") if c.strip()))
    dep = Deployment(cols, _scale(args), args.threshold, args.missing_action)
    s_star = dep.unit_threshold()
    panel = read_panel(args.data, cols, dep.scale, args.missing_action)  # no model here
    t0 = time.perf_counter()
    res = evaluate(panel, [p for p in args.policies.split(",") if p.strip()], args.budget,
                   args.deviation, args.forecaster, args.history, cols.features, s_star,
                   args.horizon, args.test_fraction, None, args.runs, args.seed, args.gaps,
                   CriticalRule(args.critical_first, args.critical_last,
                                not args.critical_any_action), dep.scale,
                   progress=not args.no_progress, n_jobs=args.n_jobs,
                   plan=_plan(args, _uses_plan(args.policies)))
    text = res.write(args.output_dir, state_unit=cols.state)
    _say(text)
    _say(f"{_written(args.output_dir, res.output_files())}; {time.perf_counter() - t0:.0f} s")
    return 0


def _p_text(value: float) -> str:
    """A p-value as markovtest's tables print it (blank where there is none)."""
    return "" if pd.isna(value) else "<0.0001" if value < 1e-4 else f"{value:.4f}"


def _save_plot(ax: Any, path: Path, dpi: int) -> None:
    import matplotlib.pyplot as plt

    write_file(path, lambda tmp: ax.figure.savefig(tmp, dpi=dpi, format="png"))
    plt.close(ax.figure)


#: The demo's first step as the ``markovtest`` command runs it, given ``--max-order``: the
#: verdict's way to test orders above the demo's 5.
DEMO_MARKOVTEST = "markovtest --dataset heartsteps --threshold 100 --cv 5 --max-order {}"
DEMO_MAX_ORDER = 5


def _demo_markov_order() -> Any:
    """The demo's first step: Markov order selection on HeartSteps (an OrderSelectionResults)."""
    from markovtest import discretize, select_order
    from markovtest.datasets import load_heartsteps

    return select_order(discretize(load_heartsteps(), threshold=100),
                        max_order=DEMO_MAX_ORDER, cv=5, random_state=0)


def _demo_verdict(res: Any) -> str:
    """The verdict of the demo's first step, its advice in a command the user can run."""
    from markovtest.explain import verdict

    further = f"run {DEMO_MARKOVTEST.format(DEMO_MAX_ORDER + 2)} to test higher orders"
    return verdict(res, further)


def _demo(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from forecast import split_arms, walk_forward
    from markovtest.explain import wrap
    from policy.synthetic.agents import FEATURES, SyntheticConfig, make_agents, simulate_agents
    from policy.synthetic.simulation import simulate, synthetic_forecaster

    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    _say("1. Is walking Markovian? HeartSteps (37 people, 5 decisions a day), 1 = at least "
         "100 steps in 30 minutes, the suggestion as context:")
    res = _demo_markov_order()
    t = res.table
    _say(pd.DataFrame({"llf": t["llf"].round(1), "BIC": t["bic"].round(1),
                       "p(G2)": t["p_g2"].map(_p_text), "p vs max": t["p_vs_max"].map(_p_text),
                       "rel NLL %": (100 * t["rel_nll_improvement"]).round(2),
                       "cv rel %": (100 * t["cv_rel_nll_improvement"]).round(2)}).to_string())
    _say("\n".join(wrap("p(G2): order h-1 against h; p vs max: order h against "
                        f"{DEMO_MAX_ORDER}, the p-value the test reads; rel NLL %: improvement "
                        "of the log-likelihood over order 1, in-sample and (cv) on held-out "
                        "people",
                        100, "   ", "   ")))
    names = {"aic": "AIC", "bic": "BIC", "test": "LR tests", "cv": "held-out"}
    _say("   selected order: " + ", ".join(f"{names.get(k, k)} {v}"
                                             for k, v in res.selected.items()))
    _say("\n".join(wrap(_demo_verdict(res), 100, "   ", "   ")))
    _save_plot(res.plot(), out / "markov_order.png", 110)

    _say("\n2. Forecasting engagement: TARI's forecaster (gradient boosting, h = 7) on "
         "synthetic agents, test agents with the higher test noise, random agents excluded:")
    train, _ = split_arms(simulate_agents(make_agents(1000, random_state=1), random_state=2),
                          (0.8, 0.2), random_state=0)
    test = simulate_agents(make_agents(150, config=SyntheticConfig.test(), random_state=3),
                    random_state=4)
    types = test.features["type"].to_numpy() if test.features is not None else None
    test = test.subset(types != "random")
    f = synthetic_forecaster("gbm", FEATURES).fit(train)     # the one TARI rides on in 3.
    wf = walk_forward(f, test)
    _say(f"   {wf.headline()} (paper's best deep models: 0.0254 and 0.1473)")
    _save_plot(wf.plot(n_arms=6, threshold=0.25)[0], out / "forecasts.png", 100)

    _say("\n3. Whom to call: N = 60 synthetic arms, k = 6 calls a step, 20 steps, 2 runs:")
    sim = simulate(["tari", "whittle", "round-robin", "random", "control"],
                           n_arms=60, budget=6, horizon=20, runs=2, n_train=400)
    _say(sim.curves().mean().round(1).to_frame("mean engagement (%)").to_string())
    _say("   relative improvement of TARI (%):")
    gain = sim.improvement()
    _say(gain.round(1).to_string())
    short = [f"{name} at {int(n)} of {sim.settings['horizon']}" for name, n in
             gain["steps"].items() if n < sim.settings["horizon"]]
    if short:
        _say("\n".join(wrap("steps: the steps where the other policy engaged anyone, the "
                            "only ones where a relative improvement exists "
                            f"({', '.join(short)}); in percentage points of engaged arms, "
                            "TARI minus each:", 100, "   ", "   ")))
        _say(sim.difference()[["mean", "ci_low", "ci_high"]].round(1).to_string())
    _save_plot(sim.plot(), out / "engagement.png", 110)
    _say(f"\nplots in {out}/ (markov_order.png, forecasts.png, engagement.png); "
         f"{time.perf_counter() - t0:.0f} s after start-up")
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "simulate": _simulate, "reproduce": _reproduce, "demo": _demo, "fit": _fit,
    "rank": _rank, "evaluate": _evaluate,
}


#: Python argument names in library errors, as ``tari``'s flags.
TARI_NAMES = ((r"\bmax_calls=(\d+)", r"--max-calls \1"), (r"\bmax_wait=(\d+)", r"--max-wait \1"))


#: How ``tari`` words the data reader's advice: it reads numeric states and integer times.
TARI_ADVICE = {
    "categorical": "",
    "time_step": "tari reads integer time steps: number the dates 0, 1, 2, ... first",
}


#: Flags renamed in 0.4.0, by command: the new name and what the old one meant.
RENAMED = {
    ("fit", "--model"): "--forecaster (the forecaster kind: arx, gbm, knn); --model is the "
                        "model file of tari rank",
    ("evaluate", "--model"): "--forecaster (the forecaster kind: arx, gbm, knn)",
    ("evaluate", "--method"): "--deviation fill|exit (the paper's Method 1|2)",
}


def _renamed_flag(argv: list[str]) -> str | None:
    """The message for a flag renamed in 0.4.0, or None."""
    command = next((a for a in argv if not a.startswith("-")), None)
    for arg in argv:
        new = RENAMED.get((command or "", arg.split("=")[0]))
        if new:
            return f"{arg.split('=')[0]} was renamed in tari 0.4.0: use {new}"
    return None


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
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    renamed = _renamed_flag(argv)
    if renamed:     # a usage error of the command: argparse's prefix, "tari fit: error:"
        command = next(a for a in argv if not a.startswith("-"))
        sys.stderr.write(f"{parser.prog} {command}: error: {renamed}\n")
        return 2
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        code = COMMANDS[args.command](args)
        sys.stdout.flush()      # a reader gone shows here, not at exit
        return code
    except BrokenPipeError:
        return reader_gone()
    except (ValueError, TypeError, OSError) as exc:
        sys.stderr.write(f"{args.prog}: error: "
                         f"{command_message(exc, TARI_ADVICE, TARI_NAMES)}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

