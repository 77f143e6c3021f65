"""Generate the outputs shown in docs/user_guide/markov_assumption.rst (run by conf.py).

Every number and plot on that page comes from this script, run at each docs build:

    python docs/scripts/markov_heartsteps.py docs/_generated
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

from markovtest import (  # noqa: E402
    SparseTableWarning,
    arx_order_test,
    discretize,
    homogeneity_test,
    markov_test,
    select_order,
)
from markovtest.datasets import load_heartsteps  # noqa: E402

THRESHOLD = 100  # steps in the 30 minutes after a decision point


def homogeneity_lines(binary) -> str:
    """Pooling two kinds of order-1 arms, and HeartSteps' participants, side by side."""
    rng = np.random.default_rng(2026)
    arms, kind = [], []
    for i in range(60):   # half sticky (stay with p 0.85), half switching (p 0.35)
        stay = 0.85 if i < 30 else 0.35
        x = [int(rng.integers(2))]
        for _ in range(39):
            x.append(x[-1] if rng.random() < stay else 1 - x[-1])
        arms.append(x)
        kind.append("sticky" if i < 30 else "switching")
    pooled = select_order(arms, max_order=4, cv=5, random_state=0)
    lines = [
        "simulation: 60 arms x 40 steps, two kinds of order-1 chains (30 each)",
        f"  pooled: selected {pooled.selected}; test 1 vs 2 p="
        f"{markov_test(arms, order=1).pvalue:.2g}",
    ]
    for name, part in (("sticky", arms[:30]), ("switching", arms[30:])):
        r = select_order(part, max_order=4)
        lines.append(f"  {name} arms alone: selected {r.selected}; test 1 vs 2 p="
                     f"{markov_test(part, order=1).pvalue:.2f}")
    g = homogeneity_test(arms, order=1, groups=kind)
    perm = homogeneity_test(arms, order=1, groups=kind, method="permutation", n_boot=999,
                            random_state=0)
    boot = homogeneity_test(arms, order=1, method="bootstrap", n_boot=999, random_state=0)
    lines += [
        f"  homogeneity_test(order=1, groups=kind): G2={g.statistic:.1f}, df={g.df}, "
        f"p={g.pvalue:.2g}; permutation p={perm.pvalue:.3f}",
        f"  homogeneity_test(order=1) (every arm its own group), bootstrap p={boot.pvalue:.3f}",
        "HeartSteps, 37 participants, 100 steps, action a[t] in the context:",
    ]
    for h in (0, 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # sparse per-participant tables: see bootstrap
            a = homogeneity_test(binary, order=h)
        b = homogeneity_test(binary, order=h, method="bootstrap", n_boot=999, random_state=0)
        lines.append(f"  order {h}: G2={a.statistic:.1f}, df={a.df}, asymptotic p={a.pvalue:.2g}"
                     f" ({a.small_expected:.0%} of expected counts < 5); bootstrap p="
                     f"{b.pvalue:.3f}")
    return "\n".join(lines) + "\n"


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    panel = load_heartsteps()
    binary = discretize(panel, threshold=THRESHOLD)
    obs = panel.states[~np.isnan(panel.states)]
    facts = [
        f"arms: {panel.n_arms}, decision points: {int(panel.present.sum())}, observed states: "
        f"{obs.size}, missing states: {int(np.isnan(panel.states[panel.present]).sum())}",
        f"median steps: {np.median(obs):.0f}; share >= {THRESHOLD} steps: "
        f"{np.mean(obs >= THRESHOLD):.3f}; share of zero steps: {np.mean(obs == 0):.3f}",
    ]
    (out / "heartsteps_facts.txt").write_text("\n".join(facts) + "\n")

    res = select_order(binary, max_order=7, cv=5, random_state=0)
    (out / "heartsteps_order.txt").write_text(res.summary() + "\n")
    cols = ["rel_nll_improvement", "cv_rel_nll_improvement", "aic", "bic", "p_g2", "method",
            "pvalue", "p_vs_max"]
    (out / "heartsteps_curve.txt").write_text(
        res.table.loc[1:, cols].to_string(float_format=lambda v: f"{v:.4f}") + "\n"
        + f"selected: {res.selected}\n"
    )
    ax = res.plot()
    ax.set_title(f"HeartSteps, >= {THRESHOLD} steps, action as context: {res.nobs} targets, "
                 f"{res.counts.n_arms} arms", fontsize="medium")
    ax.figure.savefig(out / "heartsteps_order.png", dpi=110)

    lines = []
    for order in (1, 4):
        for method in ("auto", "g2", "pearson", "conditional", "bootstrap"):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", SparseTableWarning)
                r = markov_test(binary, order=order, method=method, n_boot=999, random_state=0)
            note = "  SparseTableWarning" if caught else ""
            lines.append(f"order {order} vs {order + 1}  {method:11s} -> {r.method:11s}  "
                         f"statistic={r.statistic:8.3f}  df={r.df:3d}  p={r.pvalue:.4g}"
                         f"  (n={r.nobs}){note}")
        lines.append(f"  share of expected counts < 5: {r.small_expected:.2f}, smallest "
                     f"{r.min_expected:.2f}: Cochran's rule {'fails' if r.sparse else 'holds'}")
    (out / "heartsteps_tests.txt").write_text("\n".join(lines) + "\n")

    lines = []
    for parameters in ("observed", "full", "nonzero"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SparseTableWarning)  # the point: df conventions
            r = markov_test(binary, order=4, method="g2", parameters=parameters,
                            action_context="history")
        lines.append(f"order 4 vs 5, actions in history, parameters={parameters:8s}: "
                     f"G2={r.statistic:.2f}  df={r.df:4d}  asymptotic p={r.pvalue:.4g}")
    r = markov_test(binary, order=4, method="conditional", action_context="history",
                    random_state=0)
    lines.append(f"the same test, conditional Monte-Carlo (no df needed, B={r.n_boot}): "
                 f"p={r.pvalue:.4g}; share of expected counts < 5: {r.small_expected:.2f}")
    (out / "heartsteps_conventions.txt").write_text("\n".join(lines) + "\n")

    scaled = load_heartsteps()
    scaled.states = np.log1p(scaled.states) / np.log1p(np.nanmax(scaled.states))
    arx = arx_order_test(scaled, max_lag=7)   # F tests cluster-robust by arm (the default)
    ols = arx_order_test(scaled, max_lag=7, cov_type="nonrobust")
    (out / "heartsteps_arx.txt").write_text(
        f"F tests: {arx.cov_type} by arm ({arx.n_clusters} arms)\n"
        + arx.table.to_string(float_format=lambda v: f"{v:.4g}") + f"\nselected: {arx.selected}\n"
        + f"lag 5 with ordinary OLS standard errors: F={ols.table.loc[5, 'f']:.1f}, "
        f"p={ols.table.loc[5, 'p_f']:.2g}; cluster-robust: F={arx.table.loc[5, 'f']:.1f}, "
        f"p={arx.table.loc[5, 'p_f']:.2g} (standard error {ols.models[5].bse[5]:.4f} -> "
        f"{arx.models[5].bse[5]:.4f})\n"
    )

    (out / "heartsteps_homogeneity.txt").write_text(homogeneity_lines(binary))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        text = subprocess.run([sys.executable, "-m", "markovtest.cli", "--help"],
                              capture_output=True, text=True, check=True).stdout
    (out / "markovtest_help.txt").write_text(text)
    for name, args in (("tari_help", ["--help"]), ("tari_simulate_help", ["simulate", "--help"])):
        text = subprocess.run([sys.executable, "-m", "policy.cli", *args], capture_output=True,
                              text=True, check=True).stdout
        (out / f"{name}.txt").write_text(text)
    cmd = ["--dataset", "heartsteps", "--threshold", str(THRESHOLD), "--max-order", "7",
           "--cv", "5"]
    text = subprocess.run([sys.executable, "-m", "markovtest.cli", *cmd],
                          capture_output=True, text=True, check=True).stdout
    (out / "markovtest_heartsteps.txt").write_text("$ markovtest " + " ".join(cmd) + "\n" + text)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "_generated")
