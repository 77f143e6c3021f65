"""Reproduction of the paper's synthetic experiments (appendix tables), with its numbers beside."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .policies import Policy, make_policy
from .simulation import SimulationResults, simulate, synthetic_forecaster
from .synthetic import FEATURES

__all__ = ["GRID", "PAPER", "PAPER_GRID", "grid_comparison", "load_results", "main_comparison",
           "write_grid", "write_report"]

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
    "(N = 90, k = 9). The paper does not define its mean and max precisely; ours are "
    "defined in SimulationResults.improvement."
)


def policies(features: tuple[str, ...] = FEATURES, horizon: int = 52,
             forecaster: Any = "gbm", oracle: bool = True) -> dict[str, Policy]:
    """TARI, the baselines and the Whittle variants of the appendix, by display name.

    Every policy comes from :func:`policy.make_policy`; ``forecaster`` is TARI's and
    myopic's (a name for :func:`policy.simulation.synthetic_forecaster`, or a forecaster),
    ``oracle`` adds ``TARI-oracle``.

    Examples
    --------
    >>> from policy.reproduce import policies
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
        "Whittle h=2": ("whittle", {"whittle_history": 2}),
        "Whittle h=3": ("whittle", {"whittle_history": 3}),
        "Whittle h=5": ("whittle", {"whittle_history": 5}),
        "myopic": ("myopic", {}),
        "round-robin": ("round-robin", {}),
        "random": ("random", {}),
        "control": ("control", {}),
    }
    if not oracle:
        del specs["TARI-oracle"]
    return {label: make_policy(name, model, **kw, **extra)
            for label, (name, extra) in specs.items()}


def main_comparison(runs: int = 10, seed: int = 0, n_arms: int = 90, budget: int = 9,
                    progress: bool = False, n_jobs: int = 1,
                    **kwargs: Any) -> SimulationResults:
    """The N = 90, k = 9 experiment with every baseline and Whittle variant in one run.

    Examples
    --------
    >>> from policy.reproduce import main_comparison
    >>> res = main_comparison(runs=1, n_arms=12, budget=2, horizon=4, n_train=120)
    >>> sorted(res.engagement)[:3]
    ['TARI', 'TARI-oracle', 'Whittle']
    """
    return simulate(policies(), n_arms=n_arms, budget=budget, runs=runs, seed=seed,
                            progress=progress, n_jobs=n_jobs, **kwargs)


def grid_comparison(runs: int = 10, seed: int = 0, progress: bool = False, n_jobs: int = 1,
                    main: SimulationResults | None = None,
                    **kwargs: Any) -> dict[str, pd.DataFrame]:
    """TARI against the binary Whittle baseline for the paper's N and k grids.

    ``main`` (the N = 90, k = 9 comparison) is reused for that cell when given.

    Examples
    --------
    >>> from policy.reproduce import GRID, grid_comparison
    >>> GRID["arms"][:1]
    [(30, 3)]
    """
    cells: dict[tuple[int, int], pd.Series] = {}
    for n, k in dict.fromkeys(GRID["arms"] + GRID["budget"]):
        if main is not None and (n, k) == (main.settings["n_arms"], main.settings["budget"]):
            res = main
        else:
            pols = {name: p for name, p in policies().items() if name in ("TARI", "Whittle")}
            res = simulate(pols, n_arms=n, budget=k, runs=runs, seed=seed,
                                   progress=progress, n_jobs=n_jobs, **kwargs)
        cells[(n, k)] = res.improvement("TARI").loc["Whittle"]
    out = {}
    for name, grid in GRID.items():
        ours = pd.DataFrame([cells[c] for c in grid],
                            index=pd.Index([f"N={n}, k={k}" for n, k in grid], name="setting"))
        out[name] = ours.join(PAPER_GRID[name].add_prefix("paper "))
    return out


def markdown_table(df: pd.DataFrame) -> str:
    """A DataFrame as a GitHub Markdown table (numbers to one decimal, blanks for NaN).

    Examples
    --------
    >>> import pandas as pd
    >>> from policy.reproduce import markdown_table
    >>> print(markdown_table(pd.DataFrame({"mean": [44.2]}, index=["Whittle"])))
    |  | mean |
    |---|---|
    | Whittle | 44.2 |
    """
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return "" if pd.isna(v) else f"{v:.1f}"
        return str(v)

    head = "| " + (df.index.name or "") + " | " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "---|" * (len(df.columns) + 1)
    body = ["| " + str(i) + " | " + " | ".join(cell(v) for v in row) + " |"
            for i, row in zip(df.index, df.itertuples(index=False), strict=True)]
    return "\n".join([head, rule, *body])


def load_results(folder: Path) -> SimulationResults:
    """Read back the simulation results a report was written from (npz + settings.json).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from policy import SimulationResults
    >>> from policy.reproduce import load_results, write_report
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
    return SimulationResults(engagement, settings)


def write_grid(tables: dict[str, pd.DataFrame], out: Path) -> str:
    """Write the N and k tables (CSV) and return them as Markdown.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import pandas as pd
    >>> from policy.reproduce import write_grid
    >>> t = pd.DataFrame({"mean": [40.0]}, index=pd.Index(["N=90, k=1"], name="setting"))
    >>> print(write_grid({"budget": t}, Path(tempfile.mkdtemp())).splitlines()[-1])
    | N=90, k=1 | 40.0 |
    """
    out.mkdir(parents=True, exist_ok=True)
    lines = ["## TARI against the binary Whittle baseline, varying N and k (%)", ""]
    for name, table in tables.items():
        table.round(1).to_csv(out / f"grid_{name}.csv")
        lines += [f"### {name}", "", markdown_table(table), ""]
    return "\n".join(lines)


def write_report(res: SimulationResults, out: Path) -> str:
    """Write the Markdown report, the CSV tables and the engagement figure; return the text.

    Examples
    --------
    See ``load_results``.
    """
    out.mkdir(parents=True, exist_ok=True)
    np.savez(str(out / "engagement_runs.npz"), **res.engagement)  # type: ignore[arg-type]
    (out / "settings.json").write_text(json.dumps(res.settings, indent=2) + "\n")
    imp = res.improvement("TARI")
    curves = res.curves()
    curves.to_csv(out / "engagement.csv")
    imp.round(1).to_csv(out / "improvement.csv")
    curves.mean().round(1).to_frame("mean engagement (%)").to_csv(out / "mean_engagement.csv")
    side = pd.concat([imp.reindex(t.index).join(t.add_prefix("paper "))
                      for t in PAPER.values()])
    side[~side.index.duplicated()].round(1).to_csv(out / "paper_comparison.csv")
    ax = res.plot()
    ax.figure.savefig(out / "engagement.png", dpi=110)
    s = res.settings
    lines = [
        "# Synthetic experiments",
        "",
        f"N = {s['n_arms']} arms, budget k = {s['budget']}, horizon {s['horizon']}, "
        f"{s['runs']} runs, seed {s['seed']}, training population {s['n_train']} agents; "
        "engagement = share of non-random arms with s >= 0.25.",
        "",
        "## Mean engagement (%)",
        "",
        markdown_table(curves.mean().to_frame("mean engagement (%)")),
        "",
        "## Relative improvement of TARI (%), with the paper's",
        "",
    ]
    for name, paper in PAPER.items():
        rows = imp.reindex(paper.index)
        table = rows.join(paper.add_prefix("paper "), how="left")
        lines += [f"### {name}", "", markdown_table(table), ""]
    lines += ["All comparisons:", "", markdown_table(imp), "", PAPER_NOTE, "",
              "![engagement](engagement.png)", ""]
    text = "\n".join(lines)
    (out / "report.md").write_text(text)
    return text
