"""Batched TARI (policy.tari_index) against the literal per-arm loop of Algorithm 1, in one run.

10,000 arms (synthetic agents, 10 steps of history), horizon 52, threshold 0.25, the ARX
forecaster; the literal loop is the test oracle ``tests/policy/test_tari.py::algorithm1``
(one arm at a time, one forecast at a time). Both must give the same u and v.

    OMP_NUM_THREADS=1 python benchmarks/bench_tari.py [--arms 10000]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from _timing import best_of, report

from forecast import ARXForecaster
from policy import SyntheticConfig, make_agents, simulate_agents, tari_index
from policy.synthetic import FEATURES

sys.path.insert(0, str(Path(__file__).parents[1]))
from tests.policy.test_tari import algorithm1  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    f = ARXForecaster(features=FEATURES).fit(
        simulate_agents(make_agents(1000, random_state=0), random_state=0))
    now = simulate_agents(make_agents(args.arms, config=SyntheticConfig.test(), random_state=1),
                   n_steps=10, random_state=1)
    t_batch, res = best_of(lambda: tari_index(f, now, 0.25, 52), args.repeat)
    t_loop, (u, v) = best_of(lambda: algorithm1(f, now, 0.25, 52), 1)
    assert np.array_equal(res.u, u) and np.array_equal(res.v, v)
    report(pd.DataFrame([{"arms": args.arms, "literal_loop_s": round(t_loop, 3),
                          "batched_s": round(t_batch, 4), "ratio": round(t_loop / t_batch, 1),
                          "same_u_v": True}]), "tari")


if __name__ == "__main__":
    main()
