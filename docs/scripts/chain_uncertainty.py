"""Generate the outputs shown in docs/user_guide/chain_uncertainty.rst (run by conf.py).

Every HeartSteps number and the plot on that page come from this script, run at each docs
build; the coverage tables are read from ``benchmarks/results/chain_coverage_*.csv``
(written by ``benchmarks/chain_coverage.py``):

    python docs/scripts/chain_uncertainty.py docs/_generated
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from markovtest import discretize, fit_chain  # noqa: E402
from markovtest.datasets import load_heartsteps  # noqa: E402

THRESHOLD = 100  # as on the Markov-assumption page
RESULTS = Path(__file__).resolve().parents[2] / "benchmarks" / "results"
METHODS = ("goodman", "sison-glaz", "bootstrap")


def interval_lines(res) -> str:
    """The summary with intervals and the three methods' intervals side by side."""
    cis = {m: res.conf_int(method=m) for m in METHODS}
    side = cis["goodman"].iloc[:, :6].copy()
    for m, ci in cis.items():
        side[m] = [f"[{lo:.3f}, {up:.3f}]" for lo, up in ci[["lower", "upper"]].to_numpy()]
    return (res.summary(level=0.95) + "\n\n" + res.summary(level=0.95, method="bootstrap")
            .split("\n", 4)[-1] + "\n\n" + side.round(3).to_string(index=False) + "\n")


def plot_intervals(res, path: Path) -> None:
    """P(at least 100 steps next | context) with the three methods' 95 % intervals."""
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for j, m in enumerate(METHODS):
        ci = res.conf_int(method=m)
        up = ci[ci["s[t+1]"] == res.counts.labels[1]]
        x = np.arange(len(up)) + (j - 1) * 0.2
        ax.errorbar(x, up["estimate"], yerr=[up["estimate"] - up["lower"],
                                             up["upper"] - up["estimate"]],
                    fmt="o", capsize=3, label=m)
    names = [f"{'>= 100' if s == res.counts.labels[1] else '< 100'}, "
             f"{'sent' if a else 'not sent'}" for s, a in zip(up["s[t]"], up["a[t]"],
                                                              strict=True)]
    ax.set_xticks(np.arange(len(up)), names)
    ax.set_xlabel("context: steps at t, suggestion at t")
    ax.set_ylabel("P(>= 100 steps at t+1)")
    ax.legend(title="95 % intervals", fontsize="small", loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def dynamics_lines(res, binary) -> str:
    """Prediction, stationary laws and a parametric check with simulated panels."""
    last_up = [i for i in range(binary.n_arms)
               if binary.states[i][~np.isnan(binary.states[i])][-1] == 1][:2]
    last_down = [i for i in range(binary.n_arms)
                 if binary.states[i][~np.isnan(binary.states[i])][-1] == 0][:1]
    arms = binary.subset(last_up + last_down)
    pred = res.predict(arms, steps=3, actions=[[1, 1, 0]] * arms.n_arms)
    lines = ["res.predict(three arms, steps=3, actions=[[1, 1, 0]] * 3):",
             pred.round(4).to_string(), ""]
    for a in (0, 1):
        st = res.stationary_distribution(action=a).round(4)
        lines.append(f"res.stationary_distribution(action={a}): "
                     + ", ".join(f"{c}: {v}" for c, v in st.iloc[0].items()))
    return "\n".join(lines) + "\n"


def check_lines(res, binary, n_sim: int = 20) -> str:
    """Spread over participants of the share of decision points with >= 100 steps:
    HeartSteps against panels simulated from the fitted (one-for-all) chain, with the
    trial's randomisation and HeartSteps' missing values."""
    missing = np.isnan(binary.states)
    observed = np.nanmean(binary.states, axis=1)
    rng = np.random.default_rng(0)
    spread = []
    for _ in range(n_sim):
        sim = res.simulate(binary.n_arms, binary.n_steps, random_state=rng,
                           actions=rng.random(missing.shape) < 0.6)
        states = sim.states.copy()
        states[missing] = np.nan
        spread.append(np.nanstd(np.nanmean(states, axis=1)))
    return (f"share of decision points with >= {THRESHOLD} steps, SD over the "
            f"{binary.n_arms} participants: HeartSteps {np.std(observed):.3f}; "
            f"{n_sim} panels simulated from the fitted chain: mean {np.mean(spread):.3f}, "
            f"max {np.max(spread):.3f}\n")


def coverage_tables(out: Path) -> None:
    """The benchmark's coverage (chain_coverage_r40.csv: 40 panels per cell, 499 bootstrap
    replicates; chain_coverage_exact.csv) as text tables."""
    path = RESULTS / "chain_coverage_r40.csv"
    with path.open(encoding="utf-8") as f:
        header = f.readline().lstrip("# ").strip()
    t = pd.read_csv(path, comment="#")
    wide = t.pivot_table(index=["kind", "design", "actions", "k"], columns="method",
                         values=["per_probability", "per_context"], sort=False)
    wide = wide.reindex(columns=pd.MultiIndex.from_product(
        [["per_probability", "per_context"], list(METHODS)]))
    short = {"goodman": "gm", "sison-glaz": "sg", "bootstrap": "boot"}
    wide.columns = [f"{'prob' if a == 'per_probability' else 'ctx'} {short[m]}"
                    for a, m in wide.columns]
    n = int(t["n_panels"].min())
    (out / "chain_coverage.txt").write_text(
        f"{header}\n(at least {n} panels per row; prob: share of probabilities covered, "
        "ctx: share of contexts with all covered;\n gm: Goodman, sg: Sison-Glaz, boot: arm "
        "bootstrap)\n"
        + wide.round(3).to_string() + "\n", encoding="utf-8")
    path = RESULTS / "chain_coverage_exact.csv"
    table = pd.read_csv(path, comment="#")
    exact = table.pivot(index="p", columns="n", values=["goodman", "sison-glaz"])
    exact = exact.reindex(index=table["p"].unique())
    exact.columns = [f"{'goodman' if m == 'goodman' else 'sg'} n={n}" for m, n in exact.columns]
    (out / "chain_coverage_exact.txt").write_text(
        "exact coverage of one context's 95 % intervals, Multinomial(n, p) (sg: Sison-Glaz)\n"
        + exact.round(3).to_string() + "\n", encoding="utf-8")


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    binary = discretize(load_heartsteps(), threshold=THRESHOLD)
    res = fit_chain(binary, order=1)
    (out / "chain_intervals.txt").write_text(interval_lines(res), encoding="utf-8")
    plot_intervals(res, out / "chain_intervals.png")
    (out / "chain_dynamics.txt").write_text(dynamics_lines(res, binary)
                                            + check_lines(res, binary), encoding="utf-8")
    coverage_tables(out)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
