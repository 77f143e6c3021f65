"""select_order(max_order=7) against a plain numpy bincount implementation, in one run.

Data: binary symbols of an order-3 chain (10^6 and 10^7 symbols, one trajectory).
Both sides score orders 0..7 on the same common sample (targets t >= 7) and return the
log-likelihood, AIC and BIC of every order; the reference recomputes the integer context
of every order with shifted sums and counts it with np.bincount (what a careful numpy
user writes). Ours is the public call, input validation included. Each timing is the
best of ``--repeat`` runs, after one warm-up call (numba compilation is cached).

    OMP_NUM_THREADS=1 python benchmarks/bench_select_order.py [--sizes 1e6,1e7] [--repeat 3]

Prints a table (and writes benchmarks/results/select_order.csv) with the ratio
reference / ours; the results must agree to 1e-6.
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd
from _timing import best_of, report
from numba import njit

from markovtest import select_order


@njit(cache=True)
def _order3_chain(u, p_one):
    x = np.zeros(len(u), dtype=np.int8)
    for t in range(3, len(u)):
        ctx = x[t - 1] + 2 * x[t - 2] + 4 * x[t - 3]
        x[t] = 1 if u[t] < p_one[ctx] else 0
    return x


def order3_chain(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    p_one = rng.uniform(0.05, 0.95, size=8)
    return _order3_chain(rng.random(n), p_one)


def numpy_reference(x: np.ndarray, max_order: int = 7) -> pd.DataFrame:
    """Orders 0..max_order by np.bincount on the common sample t >= max_order."""
    x = x.astype(np.int64)
    t = np.arange(max_order, len(x))
    target = x[t]
    n = len(t)
    rows = []
    for h in range(max_order + 1):
        ctx = np.zeros(n, dtype=np.int64)
        for j in range(h):
            ctx += x[t - 1 - j] << j
        counts = np.bincount(ctx * 2 + target, minlength=2 ** (h + 1)).reshape(-1, 2)
        tot = counts.sum(axis=1, keepdims=True)
        pos = counts > 0
        llf = float(np.sum(counts[pos] * np.log((counts / np.maximum(tot, 1))[pos])))
        p = int(np.count_nonzero(tot)) * 1  # observed contexts x (k - 1)
        rows.append({"llf": llf, "aic": -2 * llf + 2 * p, "bic": -2 * llf + p * np.log(n)})
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e6,1e7")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    select_order(order3_chain(1000), max_order=7)  # warm-up (numba cache)
    rows = []
    for n in (int(float(s)) for s in args.sizes.split(",")):
        x = order3_chain(n)
        t_ref, ref = best_of(lambda x=x: numpy_reference(x), args.repeat)
        t_ours, ours = best_of(lambda x=x: select_order(x, max_order=7), args.repeat)
        diff = np.max(np.abs(ours.table[["llf", "aic", "bic"]].to_numpy() - ref.to_numpy()))
        assert diff < 1e-6 * max(1.0, abs(ref["llf"]).max()), diff
        assert ours.selected["bic"] == 3
        rows.append({"symbols": n, "numpy_bincount_s": round(t_ref, 4),
                     "markovtest_s": round(t_ours, 4), "ratio": round(t_ref / t_ours, 2),
                     "bic_order": ours.selected["bic"], "max_abs_diff": diff})
    report(pd.DataFrame(rows), "select_order")


if __name__ == "__main__":
    main()
