"""Reproduction of the paper's synthetic experiments (appendix tables), with its numbers beside."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from markovtest.files import write_file
from markovtest.seeds import RandomState
from policy.core.base import Policy
from policy.core.forecasting import MyopicPolicy
from policy.core.policies import make_policy
from policy.core.report import markdown_table
from policy.synthetic.agents import FEATURES, SyntheticConfig, feature_columns
from policy.synthetic.simulation import (
    SimulationResults,
    simulate,
    simulate_grid,
    synthetic_forecaster,
)

__all__ = ["GRID", "PAPER", "PAPER_FORECASTS", "PAPER_GRID", "PROTOCOL", "SENSITIVITY",
           "effect_error", "forecast_protocol", "forecaster_models", "forecaster_table",
           "grid_comparison", "load_results", "main_comparison", "policies", "reproduction",
           "sensitivity",
           "write_grid", "write_report", "write_sensitivity"]

#: The paper's appendix, synthetic data, N = 90, k = 9: relative improvement of TARI (%).
PAPER = {
    "algorithms": pd.DataFrame(
        {"mean": [44.2, 102.5, 128.6], "max": [107.3, 174.6, 186.6]},
        index=pd.Index(["Whittle", "round-robin", "random"], name="vs"),
    ),
    "bins": pd.DataFrame({"mean": [44.2, 114.8, 138.1], "max": [107.3, 248.8, 345.8]},
                         index=pd.Index(["Whittle", "Whittle 5 bins", "Whittle 9 bins"],
                                        name="vs")),
    "history": pd.DataFrame({"mean": [44.2, 67.0, 69.6, 144.2],
                             "max": [107.3, 322.7, 145.7, 467.3]},
                            index=pd.Index(["Whittle", "Whittle h=2", "Whittle h=3",
                                            "Whittle h=5"], name="vs")),
}
#: The appendix tables varying N (k = 0.1 N) and k (N = 90): TARI vs the binary Whittle.
PAPER_GRID = {
    "arms": pd.DataFrame({"mean": [48.2, 44.2, 47.3, 48.2], "max": [158.7, 107.3, 141.8, 114.9]},
                         index=pd.Index(["N=30, k=3", "N=90, k=9", "N=120, k=12", "N=600, k=60"],
                                        name="setting")),
    "budget": pd.DataFrame({"mean": [37.8, 44.2, 88.7], "max": [94.6, 107.3, 221.3]},
                           index=pd.Index(["N=90, k=1", "N=90, k=9", "N=90, k=18"],
                                          name="setting")),
}
GRID = {"arms": [(30, 3), (90, 9), (120, 12), (600, 60)], "budget": [(90, 1), (90, 9), (90, 18)]}
PAPER_NOTE = (
    "Paper: appendix tables 'synthetic algos', 'synthetic bins' and 'synthetic history' "
    "(N = 90, k = 9): 'higher engagement on average (across timesteps and independent "
    "runs), and up to', read as the mean and max over steps of the run-averaged curves' "
    "relative difference."
)


RELATIVE_NOTE = (
    "steps: the steps where the other policy's run-averaged engagement is positive, over "
    "which the relative difference is averaged. No interval (NaN) where leaving one run "
    "out would leave the other policy engaging nobody at one of those steps: the relative "
    "difference is then undefined in that sample, and the absolute difference below is "
    "the comparison with an interval."
)


def policies(features: tuple[str, ...] = FEATURES, horizon: int = 52,
             forecaster: Any = "gbm", oracle: bool = True) -> dict[str, Policy]:
    """TARI, the baselines and the Whittle variants of the appendix, by display name.

    Every policy comes from :func:`policy.make_policy`; ``forecaster`` is TARI's and
    myopic's (a name for :func:`policy.synthetic.simulation.synthetic_forecaster`, or a forecaster),
    ``oracle`` adds ``TARI-oracle``.

    Examples
    --------
    >>> from policy.synthetic.reproduce import policies
    >>> list(policies())[:3]
    ['TARI', 'TARI-oracle', 'Whittle']
    """
    model = synthetic_forecaster(forecaster, features) if isinstance(forecaster, str) \
        else forecaster
    kw: dict[str, Any] = {"features": features, "horizon": horizon}
    specs: dict[str, tuple[str, dict[str, Any]]] = {
        "TARI": ("tari", {}),
        "TARI-oracle": ("tari-oracle", {}),
        "Whittle": ("whittle", {}),
        "Whittle 5 bins": ("whittle", {"bins": 5}),
        "Whittle 9 bins": ("whittle", {"bins": 9}),
        "Whittle h=2": ("whittle", {"whittle_order": 2}),
        "Whittle h=3": ("whittle", {"whittle_order": 3}),
        "Whittle h=5": ("whittle", {"whittle_order": 5}),
        "myopic": ("myopic", {}),
        "round-robin": ("round-robin", {}),
        "random": ("random", {}),
        "control": ("control", {}),
    }
    if not oracle:
        del specs["TARI-oracle"]
    out = {label: make_policy(name, model, **kw, **extra)
           for label, (name, extra) in specs.items()}
    # myopic ranks with TARI's forecaster (one object: the simulation fits it once a run)
    out["myopic"] = MyopicPolicy(out["TARI"].forecaster)  # type: ignore[attr-defined]
    return out


def main_comparison(runs: int = 10, random_state: RandomState = 0, n_arms: int = 90,
                    budget: int = 9,
                    progress: bool = False, n_jobs: int = 1, forecaster: Any = "gbm",
                    **kwargs: Any) -> SimulationResults:
    """The N = 90, k = 9 experiment with every baseline and Whittle variant in one run.

    Examples
    --------
    >>> from policy.synthetic.reproduce import main_comparison
    >>> res = main_comparison(runs=1, n_arms=12, budget=2, horizon=4, n_train=120)
    >>> sorted(res.engagement)[:3]
    ['TARI', 'TARI-oracle', 'Whittle']
    """
    main, _ = reproduction(runs, random_state, progress=progress, n_jobs=n_jobs, grid=False,
                           main_cell=(n_arms, budget), forecaster=forecaster, **kwargs)
    return main


def reproduction(runs: int = 10, random_state: RandomState = 0, progress: bool = False,
                 n_jobs: int = 1,
                 grid: bool = True, main_cell: tuple[int, int] = (90, 9),
                 forecaster: Any = "gbm", **kwargs: Any
                 ) -> tuple[SimulationResults, dict[str, pd.DataFrame]]:
    """The main comparison and the N and k grids, every cell in the same runs.

    One simulation fits every policy once per run and runs each cell on it: the main cell
    with every policy, the grid's other cells with TARI and the binary Whittle policy.
    Each cell's numbers are those a separate :func:`policy.simulate` call with the same
    ``random_state`` gives.

    Returns
    -------
    main : SimulationResults
    grid : dict of str to pandas.DataFrame
        TARI vs the binary Whittle per cell of ``GRID``, with the paper's (empty when
        ``grid=False``).

    Examples
    --------
    >>> from policy.synthetic.reproduce import reproduction
    >>> main, grid = reproduction(runs=1, grid=False, main_cell=(12, 2), horizon=4,
    ...                           n_train=60)
    >>> main.settings["n_arms"], grid
    (12, {})
    """
    pols = policies(horizon=kwargs.get("horizon", 52), forecaster=forecaster)
    cells: list[tuple[int, int, tuple[str, ...] | None]] = [(*main_cell, None)]
    if grid:
        cells += [(n, k, ("TARI", "Whittle")) for n, k in dict.fromkeys(GRID["arms"]
                                                                        + GRID["budget"])
                  if (n, k) != main_cell]
    out = simulate_grid(pols, cells, runs=runs, random_state=random_state, progress=progress,
                        n_jobs=n_jobs, **kwargs)
    name = forecaster if isinstance(forecaster, str) else repr(forecaster)
    for res in out.values():
        res.settings["forecaster"] = name
    main = out[main_cell]
    tables: dict[str, pd.DataFrame] = {}
    if grid:
        tables = grid_comparison(runs, random_state, cells=out)
    return main, tables


def grid_comparison(runs: int = 10, random_state: RandomState = 0, progress: bool = False,
                    n_jobs: int = 1,
                    main: SimulationResults | None = None,
                    cells: dict[tuple[int, int], SimulationResults] | None = None,
                    **kwargs: Any) -> dict[str, pd.DataFrame]:
    """TARI against the binary Whittle baseline for the paper's N and k grids.

    ``cells`` (results per (N, k), as :func:`reproduction` makes them) and ``main`` (the
    N = 90, k = 9 comparison) are reused when given; missing cells are simulated.

    Examples
    --------
    >>> from policy.synthetic.reproduce import GRID, grid_comparison
    >>> GRID["arms"][:1]
    [(30, 3)]
    """
    have = dict(cells or {})
    if main is not None:
        have[(main.settings["n_arms"], main.settings["budget"])] = main
    missing = [(n, k, None) for n, k in dict.fromkeys(GRID["arms"] + GRID["budget"])
               if (n, k) not in have]
    if missing:
        pols = {name: p for name, p in policies(oracle=False).items()
                if name in ("TARI", "Whittle")}
        have.update(simulate_grid(pols, missing, runs=runs, random_state=random_state,
                                  progress=progress,
                                  n_jobs=n_jobs, **kwargs))
    out = {}
    for name, grid in GRID.items():
        index = pd.Index([f"N={n}, k={k}" for n, k in grid], name="setting")
        ours = pd.DataFrame([have[c].improvement("TARI").loc["Whittle"] for c in grid],
                            index=index)
        ours["steps"] = ours["steps"].astype(int)
        points = pd.DataFrame([have[c].difference("TARI").loc["Whittle"] for c in grid],
                              index=index)[["mean", "ci_low", "ci_high"]]
        points.columns = ["points", "points low", "points high"]
        out[name] = ours.join(points).join(PAPER_GRID[name].add_prefix("paper "))
    return out


#: The readings the sensitivity table toggles one at a time (simulate's keyword arguments;
#: the metric readings re-read the default's runs).
SENSITIVITY: dict[str, dict[str, Any]] = {
    "as the text reads (defaults)": {},
    "warm-up: padded with the start state": {"warmup": "pad"},
    "feature: one number, sd 0.5": {
        "train_config": SyntheticConfig(feature="index", feature_noise=0.5),
        "test_config": SyntheticConfig.test(feature="index", feature_noise=0.5)},
    "metric: per-run time average": {"how": "runs"},
    "metric: per (run, step)": {"how": "run-steps"},
    "forecaster: kNN (change)": {"forecaster": "knn"},
    "training population: 300 agents": {"n_train": 300},
    "training population: 3000 agents": {"n_train": 3000},
}
SENSITIVITY_POLICIES = ("TARI", "Whittle", "myopic", "round-robin", "random", "control")


def sensitivity(runs: int = 10, random_state: RandomState = 0, n_arms: int = 90, budget: int = 9,
                progress: bool = False, n_jobs: int = 1, readings: dict[str, dict[str, Any]]
                | None = None, **kwargs: Any) -> pd.DataFrame:
    """The main table under each reading of ``SENSITIVITY`` toggled one at a time.

    One row per reading: TARI's relative improvement over every baseline (mean and 95 %
    interval, %), the mean engagement of every policy (%), and the share of TARI's calls
    spent on random agents (%).

    Examples
    --------
    >>> from policy.synthetic.reproduce import sensitivity
    >>> tab = sensitivity(runs=2, n_arms=12, budget=2, horizon=4, n_train=60,
    ...                   readings={"defaults": {}, "pad": {"warmup": "pad"}})
    >>> tab.index.tolist(), "TARI vs Whittle" in tab.columns
    (['defaults', 'pad'], True)
    """
    readings = SENSITIVITY if readings is None else readings
    rows = {}
    base: SimulationResults | None = None
    for label, change in readings.items():
        change = dict(change)
        how = change.pop("how", "steps")
        if not change and base is not None:
            res = base
        else:
            forecaster = change.pop("forecaster", "gbm")
            feats = feature_columns(change.get("train_config"))
            pols = policies(feats, forecaster=forecaster, oracle=False)
            pols = {k: pols[k] for k in SENSITIVITY_POLICIES}
            res = simulate(pols, n_arms=n_arms, budget=budget, runs=runs,
                           random_state=random_state, progress=progress, n_jobs=n_jobs,
                           **kwargs, **change)
            if not change and forecaster == "gbm":
                base = res
        imp = res.improvement("TARI", how=how)
        row: dict[str, Any] = {}
        for other in SENSITIVITY_POLICIES[1:]:
            row[f"TARI vs {other}"] = _with_interval(imp.loc[other])
        row["TARI vs control (points)"] = _with_interval(res.difference("TARI").loc["control"])
        means = res.curves().mean()
        for name in SENSITIVITY_POLICIES:
            row[f"{name} (%)"] = round(float(means[name]), 1)
        row["TARI calls on random (%)"] = round(
            float(res.calls_on_random().loc["TARI", "share (%)"]), 1)
        rows[label] = row
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index.name = "reading"
    return out


def _with_interval(r: pd.Series) -> str:
    """``+12.3 [+10.0, +14.6]``, or ``+12.3 [no interval]`` when the interval is undefined."""
    if np.isfinite(r["ci_low"]) and np.isfinite(r["ci_high"]):
        return f"{r['mean']:+.1f} [{r['ci_low']:+.1f}, {r['ci_high']:+.1f}]"
    return f"{r['mean']:+.1f} [no interval]"


#: The paper's synthetic forecast protocol: agents with the training noise split 80/20 into
#: training and validation arms, agents with the test noise for testing (seeds fixed).
PROTOCOL: dict[str, Any] = {"n_agents": 5000, "train_share": 0.8, "seeds": {
    "train_agents": 1, "train_history": 2, "test_agents": 3, "test_history": 4, "split": 5}}
#: The paper's deep models on this protocol (appendix, synthetic forecast table).
PAPER_FORECASTS = pd.DataFrame(
    {"MAE@1": [0.034262, 0.035208, 0.041949, 0.109652, 0.025425, 0.057951, 0.054733],
     "MAE@end": [0.228129, 0.147303, 0.193646, 0.355122, 0.150013, 0.220191, 0.219718]},
    index=pd.Index(["LSTM", "BiLSTM", "AttentionBiLSTM", "Seq2SeqAttention", "Time2VecBiLSTM",
                    "Time2VecTransformer", "TSTransformer"], name="model"))


def forecast_protocol(config: SyntheticConfig | None = None) -> dict[str, Any]:
    """Training, validation and test panels (and the test agents) of ``PROTOCOL``.

    Examples
    --------
    >>> from policy.synthetic.reproduce import forecast_protocol
    >>> data = forecast_protocol()
    >>> data["train"].n_arms, data["val"].n_arms, data["test"].n_arms
    (3200, 800, 1000)
    """
    from forecast import split_arms
    from policy.synthetic.agents import make_agents, simulate_agents

    seeds, n = PROTOCOL["seeds"], PROTOCOL["n_agents"]
    n_train = int(PROTOCOL["train_share"] * n)
    train_config = config or SyntheticConfig()
    test_config = SyntheticConfig.test(feature=train_config.feature,
                                       feature_noise=train_config.feature_noise)
    history = simulate_agents(make_agents(n_train, train_config, seeds["train_agents"]),
                              random_state=seeds["train_history"])
    train, val = split_arms(history, (0.8, 0.2), random_state=seeds["split"])
    agents = make_agents(n - n_train, config=test_config, random_state=seeds["test_agents"])
    test = simulate_agents(agents, random_state=seeds["test_history"])
    return {"train": train, "val": val, "test": test, "test_agents": agents}


#: The seed of the effect errors in the forecaster table (the documented protocol's).
EFFECT_SEED = 4


def effect_error(forecaster: Any, agents: Any, panel: Any, t: int = 20,
                 horizon: int = 10, random_state: RandomState = 0) -> float:
    """Mean absolute error of the forecast effect of acting once at step t (act-once minus never).

    For every non-random agent the forecaster's two rollouts from its history up to t are
    compared with the simulator's two true paths (same random draws), step by step over
    ``horizon`` steps: this is what TARI's u / v is built from.

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from policy import make_agents, simulate_agents
    >>> from policy.synthetic.reproduce import effect_error
    >>> agents = make_agents(30, random_state=0)
    >>> panel = simulate_agents(agents, random_state=4)
    >>> f = ARXForecaster(history=3).fit(panel)
    >>> 0 < effect_error(f, agents, panel) < 1
    True
    """
    from forecast import rollout
    from policy.synthetic.agents import simulate_agents

    n = len(agents)
    paths = {}
    for name, a_t in (("once", 1), ("never", 0)):
        acts = np.zeros((n, t + horizon + 1), dtype=np.int8)
        acts[:, :t] = panel.actions[:, :t]
        acts[:, t] = a_t
        true = simulate_agents(agents, n_steps=t + horizon + 1, actions=acts,
                               random_state=random_state)
        paths[name] = true.states[:, t + 1: t + 1 + horizon]
    hist = panel.subset(np.arange(n))
    hist.states = hist.states[:, : t + 1].copy()
    hist.actions = hist.actions[:, : t + 1].copy()
    f_once = rollout(forecaster, hist, "act-once", horizon=horizon).paths
    f_never = rollout(forecaster, hist, "never", horizon=horizon).paths
    keep = agents.types != "random"
    true_gap = (paths["once"] - paths["never"])[keep]
    return float(np.mean(np.abs((f_once - f_never)[keep] - true_gap)))


def forecaster_table(models: dict[str, Any] | None = None, runs: int = 3,
                     random_state: RandomState = 0,
                     n_jobs: int = 1, simulate_calls: bool = True) -> pd.DataFrame:
    """Accuracy and decision quality of each forecaster on the paper's protocol.

    MAE@1 and MAE@end (walk-forward, random agents excluded) on the validation and test
    arms of :func:`forecast_protocol`; the effect error (:func:`effect_error`); and, with
    ``simulate_calls``, TARI with that forecaster in the main experiment (N = 90, k = 9,
    ``runs`` runs): its mean engagement and the share of its calls on random agents.

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from policy.synthetic.reproduce import forecaster_table
    >>> tab = forecaster_table({"ARX": ARXForecaster()}, simulate_calls=False)
    >>> tab.columns.tolist()[:4]
    ['val MAE@1', 'val MAE@end', 'test MAE@1', 'test MAE@end']
    """
    from forecast import walk_forward

    data = forecast_protocol()
    models = forecaster_models() if models is None else models

    def not_random(p: Any) -> Any:
        return p.subset(p.features["type"].to_numpy() != "random")

    rows = {}
    for name, f in models.items():
        f.fit(data["train"])
        r_val, r_test = walk_forward(f, not_random(data["val"])), \
            walk_forward(f, not_random(data["test"]))
        row = {"val MAE@1": r_val.mae_1, "val MAE@end": r_val.mae_end,
               "test MAE@1": r_test.mae_1, "test MAE@end": r_test.mae_end,
               "effect error": effect_error(f, data["test_agents"], data["test"],
                                            random_state=EFFECT_SEED)}
        if simulate_calls:
            res = simulate({"TARI": make_policy("tari", f)}, runs=runs,
                           random_state=random_state,
                           n_jobs=n_jobs)
            row["TARI engagement (%)"] = float(res.curves()["TARI"].mean())
            row["TARI calls on random (%)"] = float(
                res.calls_on_random().loc["TARI", "share (%)"])
        rows[name] = row
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index.name = "model"
    return out


def forecaster_models(features: tuple[str, ...] = FEATURES) -> dict[str, Any]:
    """The classical forecasters compared on the paper's protocol, by display name.

    Examples
    --------
    >>> from policy.synthetic.reproduce import forecaster_models
    >>> list(forecaster_models())[:2]
    ['ARX (level, interactions)', 'GBM (change, 31 leaves)']
    """
    from forecast import ARXForecaster, GBMForecaster

    return {
        "ARX (level, interactions)": ARXForecaster(features=features),
        "GBM (change, 31 leaves)": GBMForecaster(features=features),
        "GBM (level, 31 leaves)": GBMForecaster(features=features, target="level"),
        "GBM (change, 127 leaves): TARI's": synthetic_forecaster("gbm", features),
        "kNN (change, k=10)": synthetic_forecaster("knn", features),
    }


def load_results(folder: Path) -> SimulationResults:
    """Read back the simulation results a report was written from (npz + settings.json).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from policy import SimulationResults
    >>> from policy.synthetic.reproduce import load_results, write_report
    >>> folder = Path(tempfile.mkdtemp())
    >>> res = SimulationResults({"TARI": np.array([[0.5, 0.4]]),
    ...                          "control": np.array([[0.25, 0.2]])},
    ...                         {"n_arms": 3, "budget": 1, "horizon": 2, "runs": 1, "seed": 0,
    ...                          "n_train": 10})
    >>> _ = write_report(res, folder)
    >>> load_results(folder).engagement["control"].tolist()
    [[0.25, 0.2]]
    """
    with np.load(folder / "engagement_runs.npz") as data:
        engagement = {k: data[k] for k in data.files}
    settings = json.loads((folder / "settings.json").read_text())
    calls: dict[str, np.ndarray] = {}
    on_random: dict[str, np.ndarray] = {}
    if (folder / "calls_runs.npz").exists():
        with np.load(folder / "calls_runs.npz") as data:
            for key in data.files:
                kind, name = key.split("/", 1)
                (calls if kind == "calls" else on_random)[name] = data[key]
    return SimulationResults(engagement, settings, calls, on_random)


def write_grid(tables: dict[str, pd.DataFrame], out: Path) -> str:
    """Write the N and k tables (CSV) and return them as Markdown.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import pandas as pd
    >>> from policy.synthetic.reproduce import write_grid
    >>> t = pd.DataFrame({"mean": [40.0]}, index=pd.Index(["N=90, k=1"], name="setting"))
    >>> print(write_grid({"budget": t}, Path(tempfile.mkdtemp())).splitlines()[-1])
    | N=90, k=1 | 40.0 |
    """
    out.mkdir(parents=True, exist_ok=True)
    lines = ["## TARI against the binary Whittle baseline, varying N and k (%)", ""]
    for name, table in tables.items():
        write_file(out / f"grid_{name}.csv", table.round(1).to_csv)
        lines += [f"### {name}", "", markdown_table(table), ""]
    return "\n".join(lines)


def write_sensitivity(table: pd.DataFrame, out: Path) -> str:
    """Write the sensitivity table (CSV) and return it as Markdown.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import pandas as pd
    >>> from policy.synthetic.reproduce import write_sensitivity
    >>> t = pd.DataFrame({"TARI (%)": [40.0]}, index=pd.Index(["defaults"], name="reading"))
    >>> print(write_sensitivity(t, Path(tempfile.mkdtemp())).splitlines()[-1])
    | defaults | 40.0 |
    """
    out.mkdir(parents=True, exist_ok=True)
    write_file(out / "sensitivity.csv", table.to_csv)
    return "\n".join(["## Sensitivity: the main table under each reading, one at a time", "",
                      markdown_table(table)])


def write_report(res: SimulationResults, out: Path) -> str:
    """Write the Markdown report, the CSV tables and the engagement figure; return the text.

    Examples
    --------
    See ``load_results``.
    """
    out.mkdir(parents=True, exist_ok=True)
    write_file(out / "engagement_runs.npz",
               lambda tmp: np.savez(str(tmp), **res.engagement))  # type: ignore[arg-type]
    if res.calls:
        arrays = {**{f"calls/{k}": v for k, v in res.calls.items()},
                  **{f"random/{k}": v for k, v in res.random_calls.items()}}
        write_file(out / "calls_runs.npz",
                   lambda tmp: np.savez(str(tmp), **arrays))  # type: ignore[arg-type]
    settings = json.dumps(res.settings, indent=2) + "\n"
    write_file(out / "settings.json", lambda tmp: tmp.write_text(settings))
    imp = res.improvement("TARI")
    diff = res.difference("TARI")
    curves = res.curves()
    write_file(out / "engagement.csv", curves.to_csv)
    write_file(out / "improvement.csv", imp.round(1).to_csv)
    write_file(out / "difference.csv", diff.round(1).to_csv)
    write_file(out / "mean_engagement.csv",
               curves.mean().round(1).to_frame("mean engagement (%)").to_csv)
    calls = res.calls_on_random().round(1)
    write_file(out / "calls_on_random.csv", calls.to_csv)
    side = pd.concat([imp.reindex(t.index).join(t.add_prefix("paper "))
                      for t in PAPER.values()])
    write_file(out / "paper_comparison.csv", side[~side.index.duplicated()].round(1).to_csv)
    ax = res.plot()
    write_file(out / "engagement.png",
               lambda tmp: ax.figure.savefig(tmp, dpi=110, format="png"))
    s = res.settings
    lines = [
        "# Synthetic experiments",
        "",
        f"N = {s['n_arms']} arms, budget k = {s['budget']}, horizon {s['horizon']}, "
        f"{s['runs']} runs, seed {s['seed']}, training population {s['n_train']} agents; "
        "engagement = share of non-random arms with s >= 0.25; warm-up "
        f"{s.get('warmup', 'pad')!r}, feature {s.get('feature', 'index')!r} (noise sd "
        f"{s.get('feature_noise', 0.5)}), forecaster {s.get('forecaster', 'knn')!r}.",
        "",
        "## Mean engagement (%)",
        "",
        markdown_table(curves.mean().to_frame("mean engagement (%)")),
        "",
        "## Actions per run, and on random agents",
        "",
        markdown_table(calls) if len(calls) else "(not recorded)",
        "",
        "## Relative improvement of TARI (%), with the paper's",
        "",
        "Mean over steps of the relative difference of the run-averaged curves, with a "
        "jackknife 95 % t interval over runs; max over steps (SimulationResults.improvement, "
        "how='steps').",
        "",
    ]
    for name, paper in PAPER.items():
        rows = imp.reindex(paper.index)
        table = rows.join(paper.add_prefix("paper "), how="left")
        lines += [f"### {name}", "", markdown_table(table), ""]
    lines += ["All comparisons:", "", markdown_table(imp), "", PAPER_NOTE, "",
              RELATIVE_NOTE, "",
              "## Absolute difference of TARI (percentage points of engaged arms)", "",
              "Mean over steps of the difference of the run-averaged curves, with a paired "
              "95 % t interval over runs of the per-run time-averaged differences; max over "
              "steps (SimulationResults.difference). Defined for every baseline.", "",
              markdown_table(diff), "",
              "![engagement](engagement.png)", ""]
    text = "\n".join(lines)
    write_file(out / "report.md", lambda tmp: tmp.write_text(text))
    return text
