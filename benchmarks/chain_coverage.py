"""Coverage of the 95 % intervals of ``MarkovChainResults.conf_int`` on simulated panels.

Panels as in the calibration study (``benchmarks/calibration.py``): k symbols, true order
p, one Dirichlet(1) row of next-state probabilities per context, designs "dense" (50 arms
x 200 steps) and "sparse" (400 arms x 15 steps), with an action column unrelated to the
states (the chain is then fitted conditioning on the current action) or without. Two
kinds of arms:

* ``homogeneous``: every arm follows the panel's chain (the multinomial intervals'
  assumption: a context's transitions are independent draws from one law);
* ``heterogeneous``: each arm draws its own rows from Dirichlet(``concentration`` x the
  panel's row), so transitions within an arm are dependent through the arm's chain. The
  pooled estimate then targets the population's pooled law, ``E N(c, j) / E N(c)``,
  computed on a panel of ``--truth-arms`` arms drawn the same way.

For each method (Goodman, Sison-Glaz, arm bootstrap) it reports the share of
(context, next state) probabilities inside their interval (``per_probability``) and the
share of contexts with all k inside (``per_context``, the intervals' simultaneous claim).
Every panel's seed is fixed (SeedSequence of the cell). Run::

    OMP_NUM_THREADS=1 nice -n 10 python benchmarks/chain_coverage.py --label default

It writes ``benchmarks/results/chain_coverage_LABEL.csv`` and prints the table. With
``--exact`` it instead computes the exact coverage of the two multinomial intervals for
one context, Multinomial(n, p), by enumerating every outcome, and writes
``chain_coverage_exact.csv``.
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path

import numpy as np
import pandas as pd
from calibration import DESIGNS, random_chain
from scipy import stats

from markovtest import fit_chain
from markovtest.intervals import goodman, sison_glaz

RESULTS = Path(__file__).parent / "results"
METHODS = ("goodman", "sison-glaz", "bootstrap")


def simulate_arms(probs: np.ndarray, k: int, order: int, n_steps: int, actions: bool,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray | None]:
    """States (n_arms, n_steps) of arms with their own chains ``probs[arm, context]``.

    Context id = sum_j x[t-1-j] k**j; the first ``order`` states uniform.
    """
    n_arms = probs.shape[0]
    x = np.zeros((n_arms, n_steps), dtype=np.int64)
    x[:, :order] = rng.integers(0, k, size=(n_arms, order))
    cum = np.cumsum(probs, axis=2)
    powers = k ** np.arange(order)
    rows = np.arange(n_arms)
    for t in range(order, n_steps):
        ctx = x[:, t - order:t][:, ::-1] @ powers if order else np.zeros(n_arms, np.int64)
        u = rng.random(n_arms)
        x[:, t] = np.minimum((u[:, None] > cum[rows, ctx]).sum(axis=1), k - 1)
    acts = rng.integers(0, 2, size=x.shape) if actions else None
    return x, acts


def arm_chains(base: np.ndarray, n_arms: int, concentration: float | None,
               rng: np.random.Generator) -> np.ndarray:
    """Every arm's chain: the panel's (``None``) or Dirichlet(concentration x base row)."""
    if concentration is None:
        return np.broadcast_to(base, (n_arms, *base.shape))
    alpha = np.maximum(concentration * base, 1e-3)
    g = rng.gamma(np.broadcast_to(alpha, (n_arms, *alpha.shape)))
    return g / g.sum(axis=2, keepdims=True)


def truth_of(base: np.ndarray, k: int, order: int, n_steps: int,
             concentration: float | None, n_truth: int, rng: np.random.Generator,
             ) -> np.ndarray:
    """The law the pooled estimate targets, per state context (the action, unrelated to
    the states, does not change it)."""
    if concentration is None:
        return base
    x, _ = simulate_arms(arm_chains(base, n_truth, concentration, rng), k, order, n_steps,
                         False, rng)
    counts = fit_chain(x, order=order).counts
    truth = np.full(base.shape, np.nan)
    truth[counts.contexts] = counts.counts / counts.counts.sum(axis=1, keepdims=True)
    return truth


def coverage(ci: pd.DataFrame, truth: np.ndarray, contexts: np.ndarray, k: int,
             actions: bool) -> tuple[float, float]:
    """Per-probability and per-context coverage of one fit's intervals."""
    state_ctx = contexts // 2 if actions else contexts
    true = truth[state_ctx].ravel()
    inside = ((ci["lower"].to_numpy() <= true + 1e-12)
              & (true <= ci["upper"].to_numpy() + 1e-12)).reshape(-1, k)
    return float(inside.mean()), float(inside.all(axis=1).mean())


def run_cell(k: int, p: int, design: str, act: bool, kind: str, args: argparse.Namespace,
             ) -> list[dict]:
    n_arms, n_steps, _ = DESIGNS[design]
    entropy = [k, p, list(DESIGNS).index(design), int(act), int(kind == "heterogeneous")]
    conc = args.concentration if kind == "heterogeneous" else None
    out = []
    for ss in np.random.SeedSequence(entropy).spawn(args.reps):
        rng = np.random.default_rng(ss)
        base = random_chain(k, p, rng)
        truth = truth_of(base, k, p, n_steps, conc, args.truth_arms, rng)
        x, a = simulate_arms(arm_chains(base, n_arms, conc, rng), k, p, n_steps, act, rng)
        res = fit_chain(x, order=p, actions=a)
        if len(res.counts.contexts) < res.counts.n_possible_contexts:
            continue  # a context never seen: nothing to cover (rare at these sizes)
        for m in METHODS:
            ci = res.conf_int(0.95, method=m, n_boot=args.n_boot,
                              random_state=int(rng.integers(2**31)))
            per_p, per_c = coverage(ci, truth, res.counts.contexts, k, act)
            out.append({"kind": kind, "design": design, "actions": act, "k": k,
                        "order": p, "method": m, "per_probability": per_p,
                        "per_context": per_c,
                        "width": float((ci["upper"] - ci["lower"]).mean())})
    return out


EXACT_PROBS = ((0.5, 0.5), (0.8, 0.2), (0.95, 0.05), (1 / 3, 1 / 3, 1 / 3), (0.5, 0.3, 0.2),
               (0.7, 0.2, 0.1))
EXACT_N = (5, 10, 20, 50)


def exact_coverage(n: int, p: tuple[float, ...], rule) -> float:  # noqa: ANN001
    """P(all k intervals cover p) under Multinomial(n, p), by enumerating every outcome."""
    probs, total = np.asarray(p), 0.0
    for head in itertools.product(range(n + 1), repeat=len(p) - 1):
        if sum(head) <= n:
            x = [*head, n - sum(head)]
            lim = rule(x)
            if np.all((lim[:, 0] <= probs + 1e-12) & (probs <= lim[:, 1] + 1e-12)):
                total += stats.multinomial.pmf(x, n, probs)
    return total


def exact_table() -> pd.DataFrame:
    rows = [{"p": " / ".join(f"{v:.2f}" for v in p), "n": n,
             "goodman": exact_coverage(n, p, goodman),
             "sison-glaz": exact_coverage(n, p, sison_glaz)}
            for p in EXACT_PROBS for n in EXACT_N]
    table = pd.DataFrame(rows)
    RESULTS.mkdir(exist_ok=True)
    header = "# python benchmarks/chain_coverage.py --exact; level 0.95\n"
    (RESULTS / "chain_coverage_exact.csv").write_text(
        header + table.round(4).to_csv(index=False), encoding="utf-8")
    print(header + table.round(3).to_string(index=False))
    return table


def main(argv: list[str] | None = None) -> pd.DataFrame:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--label", default="default", help="suffix of the output CSV")
    ap.add_argument("--reps", type=int, default=20, help="panels per cell (default 20)")
    ap.add_argument("--n-boot", type=int, default=199, help="bootstrap replicates (199)")
    ap.add_argument("--k", type=int, nargs="+", default=[2, 3], help="symbols (2 3)")
    ap.add_argument("--orders", type=int, nargs="+", default=[1], help="true orders (1)")
    ap.add_argument("--designs", nargs="+", default=list(DESIGNS), choices=list(DESIGNS))
    ap.add_argument("--concentration", type=float, default=5.0,
                    help="Dirichlet concentration of the heterogeneous arms (5)")
    ap.add_argument("--truth-arms", type=int, default=5000,
                    help="arms of the panel that computes the heterogeneous truth (5000)")
    ap.add_argument("--exact", action="store_true",
                    help="only the exact coverage of one context's multinomial intervals")
    args = ap.parse_args(argv)
    if args.exact:
        return exact_table()
    rows: list[dict] = []
    t0 = time.perf_counter()
    for kind in ("homogeneous", "heterogeneous"):
        for design in args.designs:
            for act in (False, True):
                for k in args.k:
                    for p in args.orders:
                        rows += run_cell(k, p, design, act, kind, args)
    table = pd.DataFrame(rows).groupby(
        ["kind", "design", "actions", "k", "order", "method"], sort=False).agg(
        n_panels=("per_context", "size"), per_probability=("per_probability", "mean"),
        per_context=("per_context", "mean"), width=("width", "mean")).reset_index()
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"chain_coverage_{args.label}.csv"
    header = (f"# python benchmarks/chain_coverage.py --label {args.label} --reps {args.reps} "
              f"--n-boot {args.n_boot} --k {' '.join(map(str, args.k))} --orders "
              f"{' '.join(map(str, args.orders))} --designs {' '.join(args.designs)} "
              f"--concentration {args.concentration} --truth-arms {args.truth_arms}; "
              f"{time.perf_counter() - t0:.0f} s\n")
    path.write_text(header + table.round(4).to_csv(index=False), encoding="utf-8")
    print(header + table.round(3).to_string(index=False))
    return table


if __name__ == "__main__":
    main()
