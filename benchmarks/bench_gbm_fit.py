"""Fitting the gradient-boosted forecaster: one OpenMP thread against every thread.

    python benchmarks/bench_gbm_fit.py [--agents 400,1000]

Fits the synthetic experiment's forecaster (``policy.synthetic.simulation.synthetic_forecaster``:
127 leaves, 300 iterations, on the change) with ``n_threads=1`` (the default) and with
``n_threads=None`` (scikit-learn's choice: every core), in two modes: ``idle``, and
``busy`` with a busy-loop process pinned to one core (as in ``bench_whittle.py``). The
two fits give the same trees (tested); the ratio is every-thread time over one-thread
time. Writes ``benchmarks/results/gbm_fit.csv``.
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import pandas as pd
from _timing import best_of, neighbour, report

from forecast import sliding_windows
from policy.synthetic.agents import FEATURES, make_agents, simulate_agents
from policy.synthetic.simulation import synthetic_forecaster


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", default="400,1000")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--modes", default="idle,busy")
    a = ap.parse_args()
    rows = []
    for mode in a.modes.split(","):
        with neighbour(mode):
            load = os.getloadavg()[0]
            for n in (int(x) for x in a.agents.split(",")):
                panel = simulate_agents(make_agents(n, random_state=1), random_state=2)
                times, preds = {}, {}
                for threads in (1, None):
                    f = synthetic_forecaster("gbm", FEATURES).set_params(n_threads=threads)
                    times[threads], fitted = best_of(lambda f=f, p=panel: f.fit(p), a.repeat)
                    X = sliding_windows(panel, fitted.layout_).X[:2000]
                    preds[threads] = fitted.predict_next(X)
                rows.append({"mode": mode, "load": round(load, 1), "agents": n,
                             "windows": fitted.n_train_, "one_thread_s": round(times[1], 2),
                             "every_thread_s": round(times[None], 2),
                             "ratio": round(times[None] / times[1], 2),
                             "same_model": bool(np.array_equal(preds[1], preds[None]))})
                print(rows[-1], flush=True)
    report(pd.DataFrame(rows), "gbm_fit")


if __name__ == "__main__":
    main()
