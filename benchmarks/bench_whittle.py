"""policy.whittle_index against markovianbandit-pkg (Gast, Gaujal & Khun), in one run.

1. All indices of one random arm (dense random transitions, gamma = 0.95) for n = 2 ... 512
   states: time per arm, best of ``--repeat`` (3 from n = 256 on), ours and
   markovianbandit's, same arm.
2. A batch of 10,000 two-state arms: ours in one call against a Python loop of
   markovianbandit over the arms.

Each case runs in two modes: ``idle`` and ``busy``, where a busy-loop subprocess pinned to
one core (``taskset -c 1``) keeps that core busy while both libraries run on either core,
as on a shared two-core machine (a numba parallel region entered for one small arm used to
cost milliseconds there). The indices must agree to 1e-6 wherever both call the arm
indexable. The load average at the start of each mode is printed (the machine is shared).

    OMP_NUM_THREADS=1 python benchmarks/bench_whittle.py [--modes idle,busy] [--batch 10000]

markovianbandit sets np.seterr(divide="raise", invalid="raise") when imported and
needs ``discount=`` (its default is the average-reward criterion): both are handled here.
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import pandas as pd
from _timing import best_of, neighbour, report

from policy import whittle_index


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="2,4,8,16,32,64,128,256,512")
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--modes", default="idle,busy")
    args = ap.parse_args()
    old = np.geterr()
    import markovianbandit as mb
    np.seterr(**old)

    def theirs(P, R):
        with np.errstate(divide="raise", invalid="raise"):
            return mb.restless_bandit_from_P0P1_R0R1(P[0], P[1], R, R).whittle_indices(
                discount=0.95)

    whittle_index(np.full((2, 3, 3), 1 / 3), np.arange(3.0))  # compile / load the cache
    rows = []
    for mode in args.modes.split(","):
        rng = np.random.default_rng(0)          # the same arms in every mode
        with neighbour(mode):
            print(f"mode {mode}: load average {os.getloadavg()[0]:.2f}", flush=True)
            for n in (int(s) for s in args.sizes.split(",")):
                P = rng.dirichlet(np.ones(n), size=(2, n))
                R = rng.random(n)
                rep = args.repeat if n < 256 else 3
                t_mb, ref = best_of(lambda P=P, R=R: theirs(P, R), rep)
                t_us, ours = best_of(lambda P=P, R=R: whittle_index(P, R, discount=0.95), rep)
                diff = float(np.max(np.abs(ours.indices - ref)))
                assert ours.indexable and diff < 1e-6, (n, diff)
                rows.append({"mode": mode, "case": f"one arm, n={n}", "markovianbandit_s": t_mb,
                             "ours_s": t_us, "ratio": round(t_mb / t_us, 1),
                             "max_abs_diff": diff})
            P = rng.dirichlet(np.ones(2), size=(args.batch, 2, 2))
            R = np.tile([0.0, 1.0], (args.batch, 1))
            t_mb, ref = best_of(lambda P=P, R=R: np.array(
                [theirs(P[i], R[i]) for i in range(args.batch)]), 1)
            t_us, ours = best_of(lambda P=P, R=R: whittle_index(P, R, discount=0.95), 5)
            diff = float(np.max(np.abs(ours.indices - ref)))
            assert ours.indexable.all() and diff < 1e-6, diff
            rows.append({"mode": mode, "case": f"{args.batch} two-state arms",
                         "markovianbandit_s": t_mb, "ours_s": t_us,
                         "ratio": round(t_mb / t_us, 1), "max_abs_diff": diff})
    table = pd.DataFrame(rows)
    table["markovianbandit_s"] = table["markovianbandit_s"].map(lambda v: f"{v:.3g}")
    table["ours_s"] = table["ours_s"].map(lambda v: f"{v:.3g}")
    table["max_abs_diff"] = table["max_abs_diff"].map(lambda v: f"{v:.1e}")
    report(table, "whittle")


if __name__ == "__main__":
    main()
