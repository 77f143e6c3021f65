"""Calibration of markovtest.stationarity_test and markovtest.gof_test: size and power.

Not a timing benchmark: a calibration study on the panels of ``calibration.py``:

* designs "dense" (50 arms x 200 steps) and "sparse" (400 arms x 15 steps), and "few"
  (40 arms x 15 steps), where Cochran's rule often fails and "auto" goes Monte-Carlo;
* k in {2, 3} symbols, order 1; a fresh chain per panel, every row drawn from
  Dirichlet(1, ..., 1); the first state of every arm uniform;
* with an action column (0/1 with probability 1/2; the chain then has one row per
  (state, current action), and the tests condition on the current action, the toolkit's
  default) and without;
* size: a stationary chain P0; stationarity_test with ``blocks=2`` and gof_test against
  P0 itself;
* power: a drifting chain ``P_t = P0 + (t / (T - 1)) DRIFT (P1 - P0)`` with P1 a second
  Dirichlet draw and DRIFT = 0.15 (15 % of the way to another chain by the last step);
  stationarity_test with ``blocks=2``, and gof_test against P0 (the chain the panel
  started from: last year's chain against this year's data);
* methods: the asymptotic ``"g2"``, the Monte-Carlo one (stationarity: ``"conditional"``;
  gof: ``"montecarlo"``; B = ``--n-boot``) and ``"auto"`` (the default: G² where Cochran's
  rule holds, Monte-Carlo otherwise), every test at the 5 % level.

Every panel's seed is fixed (SeedSequence of the cell and replicate), so a run is
reproducible. Run (about 10 CPU-minutes with the defaults)::

    OMP_NUM_THREADS=1 nice -n 10 python benchmarks/stationarity_calibration.py

It writes ``benchmarks/results/stationarity_calibration.csv`` (rejection rates) and
``stationarity_calibration_table.csv`` beside it (the table of
docs/user_guide/stationarity_fit.rst), and prints the table; ``--reps 20`` makes a quick
check, ``--table-only`` remakes the table from the rates.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from markovtest import SparseTableWarning, gof_test, stationarity_test

RESULTS = Path(__file__).parent / "results"
#: arms, steps (calibration.py's designs, and a small panel whose tables are sparse)
DESIGNS = {"dense": (50, 200), "sparse": (400, 15), "few": (40, 15)}
DRIFT = 0.15
LEVEL = 0.05


def random_chain(k: int, actions: bool, rng: np.random.Generator) -> np.ndarray:
    """Rows of next-state probabilities, shape (k, 2 or 1, k): per state and action."""
    return rng.dirichlet(np.ones(k), size=(k, 2 if actions else 1))


def simulate(p0: np.ndarray, p1: np.ndarray, drift: float, n_arms: int, steps: int,
             rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray | None]:
    """States (n_arms, steps) of the chain ``p0 + (t / (steps - 1)) drift (p1 - p0)``."""
    k, n_a = p0.shape[0], p0.shape[1]
    x = np.empty((n_arms, steps), dtype=np.int64)
    x[:, 0] = rng.integers(0, k, n_arms)
    a = rng.integers(0, 2, (n_arms, steps)) if n_a == 2 else np.zeros((n_arms, steps), int)
    u = rng.random((n_arms, steps))
    for t in range(1, steps):
        p = p0 + (t / (steps - 1)) * drift * (p1 - p0)
        cum = np.cumsum(p[x[:, t - 1], a[:, t - 1]], axis=1)
        x[:, t] = np.minimum((u[:, t, None] > cum).sum(axis=1), k - 1)
    return x.astype(float), (a.astype(float) if n_a == 2 else None)


def one_panel(design: str, k: int, actions: bool, drift: float, n_boot: int,
              seed: list[int]) -> dict[str, float]:
    """The p-values of both tests by every method on one simulated panel."""
    rng = np.random.default_rng(seed)
    p0, p1 = random_chain(k, actions, rng), random_chain(k, actions, rng)
    states, acts = simulate(p0, p1, drift, *DESIGNS[design], rng)
    chain = p0.reshape(-1, k)        # rows in context-id order: (state, action)
    out: dict[str, float] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SparseTableWarning)   # sparse cells are the point
        st = stationarity_test(states, 1, blocks=2, actions=acts, method="g2")
        mc = stationarity_test(states, 1, blocks=2, actions=acts, method="conditional",
                               n_boot=n_boot, random_state=seed)
        out |= {"stationarity g2": st.pvalue, "stationarity conditional": mc.pvalue,
                "stationarity auto": mc.pvalue if st.sparse else st.pvalue}
        fit = gof_test(states, chain, actions=acts, method="g2")
        sim = gof_test(states, chain, actions=acts, method="montecarlo", n_boot=n_boot,
                       random_state=seed)
        out |= {"gof g2": fit.pvalue, "gof montecarlo": sim.pvalue,
                "gof auto": sim.pvalue if fit.sparse else fit.pvalue,
                "stationarity sparse": float(st.sparse), "gof sparse": float(fit.sparse)}
    return out


def study(args: argparse.Namespace) -> pd.DataFrame:
    rows = []
    for design in args.designs:
        for k in args.k:
            for actions in (False, True):
                for kind, drift in (("size", 0.0), ("power", DRIFT)):
                    t0 = time.perf_counter()
                    cell = [list(DESIGNS).index(design), k, int(actions), int(drift * 100)]
                    p = pd.DataFrame([one_panel(design, k, actions, drift, args.n_boot,
                                                [args.seed, *cell, r])
                                      for r in range(args.reps)])
                    sparse = {c: p.pop(c).mean() for c in ("stationarity sparse",
                                                          "gof sparse")}
                    for col in p.columns:
                        test, method = col.split()
                        rows.append({"design": design, "k": k, "actions": actions,
                                     "kind": kind, "test": test, "method": method,
                                     "rate": float(np.mean(p[col] < LEVEL)),
                                     "share_sparse": sparse[f"{test} sparse"],
                                     "reps": args.reps})
                    print(f"{design} k={k} actions={actions} {kind}: "
                          f"{time.perf_counter() - t0:.0f} s", flush=True)
    return pd.DataFrame(rows)


def table(df: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """The docs table: rejection rates (%) by cell (rows) and test x method (columns),
    a size outside the binomial 95 % band of a 5 % test marked ``*``; and its caption."""
    reps = int(df["reps"].iloc[0])
    lo, hi = stats.binom.ppf([0.025, 0.975], reps, LEVEL) / reps
    wide = df.pivot_table(index=["kind", "design", "k", "actions"], columns=["test", "method"],
                          values="rate")
    order = {d: i for i, d in enumerate(DESIGNS)}
    wide = wide.sort_index(key=lambda idx: idx.map(order) if idx.name == "design" else
                           (idx == "power") if idx.name == "kind" else idx)
    wide = wide[sorted(wide.columns, key=lambda c: (c[0] != "stationarity", c[1] != "auto"))]
    out = pd.DataFrame({
        "kind": [i[0] for i in wide.index], "panels": [i[1] for i in wide.index],
        "k": [i[2] for i in wide.index],
        "actions": ["yes" if i[3] else "no" for i in wide.index]})
    for col in wide.columns:
        out[f"{col[0]} {col[1]}"] = [
            f"{100 * v:.1f}" + ("" if kind == "power" or lo <= v <= hi else " *")
            for v, kind in zip(wide[col], out["kind"], strict=True)]
    share = df.pivot_table(index=["kind", "design", "k", "actions"], columns="test",
                           values="share_sparse").reindex(wide.index)
    for test in ("stationarity", "gof"):
        out[f"{test} sparse"] = [f"{100 * v:.0f}" for v in share[test]]
    caption = (f"rejection rate (%) at the 5 % level, {reps} panels per cell; * a size "
               f"outside the binomial 95 % band [{100 * lo:.1f}, {100 * hi:.1f}]; power: "
               f"drift {DRIFT} toward another chain; sparse: share of panels failing "
               "Cochran's rule (auto then Monte-Carlo)")
    return out, caption


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=200)
    ap.add_argument("--n-boot", type=int, default=99)
    ap.add_argument("--k", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--designs", nargs="+", default=list(DESIGNS), choices=list(DESIGNS))
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--output", default=str(RESULTS / "stationarity_calibration.csv"))
    ap.add_argument("--table-only", action="store_true",
                    help="only remake the docs table from --output")
    args = ap.parse_args()
    if args.table_only:
        df = pd.read_csv(args.output)
    else:
        df = study(args)
        df.to_csv(args.output, index=False)
    wide, caption = table(df)
    wide.to_csv(Path(args.output).with_name(Path(args.output).stem + "_table.csv"),
                index=False)
    print(caption)
    print(wide.to_string(index=False))


if __name__ == "__main__":
    main()
