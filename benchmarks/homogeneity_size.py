"""Size of markovtest.homogeneity_test on homogeneous panels (every arm one order-1 chain).

Not a timing benchmark: a calibration study. For each panel shape, ``--reps`` panels are
simulated from one fixed 3-symbol order-1 chain, so the null (one chain for all arms) is
true; the share of p-values below 5 % is reported with its binomial 95 % band around 0.05.
Groups: two labels assigned to the arms at random ("2 groups") or every arm its own group
("arms").

    nice -n 10 python benchmarks/homogeneity_size.py --reps 200 --n-boot 199

Prints a Markdown table (docs/user_guide/markov_assumption.rst quotes it).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from scipy import stats

from markovtest import SparseTableWarning, homogeneity_test

P = np.array([[0.6, 0.3, 0.1], [0.2, 0.5, 0.3], [0.25, 0.25, 0.5]])


def panel(rng: np.random.Generator, n_arms: int, length: int) -> np.ndarray:
    x = np.empty((n_arms, length), dtype=float)
    x[:, 0] = rng.integers(0, 3, n_arms)
    cum = np.cumsum(P, axis=1)
    for t in range(1, length):
        u = rng.random(n_arms)
        x[:, t] = (u[:, None] > cum[x[:, t - 1].astype(int)]).sum(axis=1)
    return x


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=200)
    ap.add_argument("--n-boot", type=int, default=199)
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args()
    warnings.simplefilter("ignore", SparseTableWarning)   # sparse cells are the point here
    shapes = [(400, 15), (200, 15), (50, 200)]
    cells = [("2 groups", m) for m in ("g2", "pearson", "permutation", "bootstrap")]
    cells += [("arms", m) for m in ("g2", "pearson", "bootstrap")]
    lo, hi = stats.binom.ppf([0.025, 0.975], args.reps, 0.05) / args.reps
    print(f"size at the 5 % level, {args.reps} panels per cell, n_boot={args.n_boot}, "
          f"binomial 95 % band [{lo:.3f}, {hi:.3f}]\n")
    print("| arms x steps | groups | method | size | in band |")
    print("|---|---|---|---|---|")
    for n_arms, length in shapes:
        rng = np.random.default_rng([args.seed, n_arms, length])
        data = [panel(rng, n_arms, length) for _ in range(args.reps)]
        labels = [rng.integers(0, 2, n_arms) for _ in range(args.reps)]
        for grouping, method in cells:
            t0 = time.perf_counter()
            rej = 0
            for r in range(args.reps):
                g = labels[r] if grouping == "2 groups" else None
                res = homogeneity_test(data[r], order=1, groups=g, method=method,
                                       n_boot=args.n_boot, random_state=[args.seed, r])
                rej += res.pvalue < 0.05
            size = rej / args.reps
            band = "yes" if lo <= size <= hi else "NO"
            print(f"| {n_arms} x {length} | {grouping} | {method} | {size:.3f} | {band} |"
                  f"  <!-- {time.perf_counter() - t0:.0f} s -->", flush=True)


if __name__ == "__main__":
    main()
