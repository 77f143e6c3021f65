"""Calibration of the covariate-adjusted order test and of MTD against the full chains.

Two studies on simulated panels, every panel's seed fixed (SeedSequence of the cell):

* ``covariates``: two-state arms whose log-odds of s[t+1] = 1 are
  ``-1 + b1 s[t] + b2 s[t-1] + g z``, with z a time trend (``trend``: t / (T - 1) from
  -1 to 1 scaled by g) or a static arm feature (``feature``: z ~ N(0, 1) per arm). True
  order 1 (b1 = 1, b2 = 0) gives the size of the tests of order 1 against 2, true order 2
  (b2 = 0.6) their power: the counts' ``markov_test`` (asymptotic G2, no covariate),
  ``covariate_order_test`` with z (LR and the Wald test clustered by arm). It also gives
  the share of panels on which BIC of ``covariate_select_order(max_order=2)`` with and
  without z picks the true order.
* ``mtd``: panels of a true MTD of order 3 (lag weights 0.5, 0.3, 0.2, one sticky
  transition matrix) or of a true full order-3 chain (a Dirichlet(1) row per context),
  and the model BIC picks in ``mtd_table(select_order(max_order=3))``: a full chain of
  order 0..3, MTD or MTDg of order 2..3.

Run from the repository root (small defaults; a few minutes on one core)::

    OMP_NUM_THREADS=1 PYTHONPATH=. nice -n 10 python benchmarks/covariates_mtd.py --reps 50

It prints both tables (the user guide's page "Covariates and smaller models of order h"
shows ``benchmarks/results/covariates_mtd.txt``, this run's printout) and writes
``benchmarks/results/covariates_calibration.csv`` and ``benchmarks/results/mtd_selection.csv``.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.special import expit

from markovtest import (
    SparseTableWarning,
    covariate_order_test,
    covariate_select_order,
    markov_test,
    mtd_table,
    select_order,
)

RESULTS = Path(__file__).parent / "results"
LEVEL = 0.05


def covariate_panel(kind: str, order: int, n_arms: int, n_steps: int, gamma: float,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two-state panel driven by a covariate z (trend or arm feature) and its z array."""
    if kind == "trend":
        z = np.tile(np.linspace(-1, 1, n_steps), (n_arms, 1))
    else:
        z = np.repeat(rng.normal(0, 1, (n_arms, 1)), n_steps, axis=1)
    b2 = 0.6 if order == 2 else 0.0
    x = np.zeros((n_arms, n_steps), dtype=int)
    x[:, :2] = rng.integers(0, 2, (n_arms, 2))
    for t in range(2, n_steps):
        eta = -1 + 1.0 * x[:, t - 1] + b2 * x[:, t - 2] + gamma * z[:, t - 1]
        x[:, t] = rng.random(n_arms) < expit(eta)
    return x, z


def covariate_study(reps: int, n_arms: int, n_steps: int, seed: int) -> pd.DataFrame:
    rows = []
    for kind in ("trend", "feature"):
        for order in (1, 2):
            hits: dict[str, list[bool]] = {k: [] for k in (
                "unadjusted G2", "adjusted LR", "adjusted Wald (cluster)",
                "BIC picks true order, unadjusted", "BIC picks true order, adjusted")}
            for r in range(reps):
                rng = np.random.default_rng(np.random.SeedSequence([seed, len(kind), order, r]))
                x, z = covariate_panel(kind, order, n_arms, n_steps, 1.5, rng)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", SparseTableWarning)
                    hits["unadjusted G2"].append(markov_test(x, order=1, method="g2").pvalue
                                                 < LEVEL)
                adj = covariate_order_test(x, order=1, covariates=["z"],
                                           covariate_data={"z": z})
                hits["adjusted LR"].append(adj.pvalue < LEVEL)
                hits["adjusted Wald (cluster)"].append(adj.wald_pvalue < LEVEL)
                un = covariate_select_order(x, max_order=2)
                ad = covariate_select_order(x, max_order=2, covariates=["z"],
                                            covariate_data={"z": z})
                hits["BIC picks true order, unadjusted"].append(un.selected["bic"] == order)
                hits["BIC picks true order, adjusted"].append(ad.selected["bic"] == order)
            row = {"covariate": kind, "true_order": order,
                   "what": "size (1 vs 2)" if order == 1 else "power (1 vs 2)"}
            row.update({k: float(np.mean(v)) for k, v in hits.items()})
            rows.append(row)
    return pd.DataFrame(rows)


def mtd_panel(true: str, k: int, n_arms: int, n_steps: int,
              rng: np.random.Generator) -> list[list[int]]:
    """Panel of a true MTD of order 3 or of a true full order-3 chain on k states."""
    lam = np.array([0.5, 0.3, 0.2])
    q = np.full((k, k), 0.3 / (k - 1)) + np.eye(k) * (0.7 - 0.3 / (k - 1))
    full = rng.dirichlet(np.ones(k), size=(k, k, k))
    arms = []
    for _ in range(n_arms):
        x = list(rng.integers(0, k, 3))
        for _ in range(n_steps - 3):
            if true == "mtd":
                g = rng.choice(3, p=lam)
                p = q[x[-1 - g]]
            else:
                p = full[x[-3], x[-2], x[-1]]
            x.append(int(rng.choice(k, p=p)))
        arms.append(x)
    return arms


def mtd_study(reps: int, designs: list[tuple[int, int]], seed: int) -> pd.DataFrame:
    rows = []
    for true in ("mtd", "full"):
        for k in (2, 3):
            for n_arms, n_steps in designs:
                picks = []
                for r in range(reps):
                    rng = np.random.default_rng(np.random.SeedSequence(
                        [seed, len(true), k, n_arms, n_steps, r]))
                    x = mtd_panel(true, k, n_arms, n_steps, rng)
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", SparseTableWarning)
                        sel = select_order(x, max_order=3, method="g2")
                    tab = mtd_table(sel, n_starts=2)
                    picks.append(tab.index[tab["best_bic"]][0])
                model, order = zip(*picks, strict=True)
                m, o = np.array(model), np.array(order)
                rows.append({
                    "true": "MTD order 3" if true == "mtd" else "full chain order 3",
                    "k": k, "arms x steps": f"{n_arms} x {n_steps}",
                    "targets": n_arms * (n_steps - 3),
                    "BIC: mtd 3": float(np.mean((m == "mtd") & (o == 3))),
                    "BIC: mtdg 3": float(np.mean((m == "mtdg") & (o == 3))),
                    "BIC: chain 3": float(np.mean((m == "chain") & (o == 3))),
                    "BIC: other": float(np.mean(o != 3)),
                })
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=40, help="panels per cell (default 40)")
    ap.add_argument("--arms", type=int, default=50, help="arms of the covariate study")
    ap.add_argument("--steps", type=int, default=30, help="steps of the covariate study")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--study", choices=("both", "covariates", "mtd"), default="both")
    ap.add_argument("--output", type=Path, default=RESULTS)
    args = ap.parse_args()
    args.output.mkdir(parents=True, exist_ok=True)
    pd.set_option("display.width", 200)
    if args.study in ("both", "covariates"):
        cov = covariate_study(args.reps, args.arms, args.steps, args.seed)
        cov.to_csv(args.output / "covariates_calibration.csv", index=False)
        print(f"covariate-adjusted order test: {args.reps} panels of {args.arms} arms x "
              f"{args.steps} steps per row; rejection rates at {LEVEL}, BIC accuracy")
        print(cov.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    if args.study in ("both", "mtd"):
        mtd = mtd_study(args.reps, [(20, 30), (100, 30), (100, 100)], args.seed)
        mtd.to_csv(args.output / "mtd_selection.csv", index=False)
        print(f"\nmodel picked by BIC among chains 0..3, MTD and MTDg 2..3: {args.reps} "
              "panels per row")
        print(mtd.to_string(index=False, float_format=lambda v: f"{v:.3f}"))


if __name__ == "__main__":
    main()
