"""Batched TARI (policy.tari_index) against the literal per-arm loop of Algorithm 1, in one run.

10,000 arms (synthetic test agents, 10 steps of history), horizon 52, threshold 0.25, for
each forecaster (ARX, GBM, kNN, fitted on 1,000 synthetic agents): the batched index
against the literal loop, the test oracle ``tests/policy/oracles.py::algorithm1`` (one arm
at a time, one forecast at a time, the same fitted model). Both must give the same u and v.
The GBM loop runs on the first ``--gbm-loop-arms`` arms only (its ratio is against the
batched index of those same arms, which is slower per arm than of all 10,000).
For kNN also the batched index through the generic rollout loop (one batched search per
step, no seeds from the step before: the path before the compiled kNN rollout), with our
k-d tree in plain coordinates (no ``grouped_columns`` nor ``correlated_columns``: one tree
over the windows' own columns), and with scikit-learn's ``KNeighborsRegressor`` (k-d tree)
in place of ours, on the same scaled windows (all the same u and v as ours, checked, but
scikit-learn's: the number of arms whose u or v differ, only where equally distant
neighbours with different targets are picked differently; see ``forecast.KNNRegressor``).
The batched times are the best of ``--repeat``; the loops run once. ``batched_ms_per_arm`` is
the batched time per arm; for kNN also per arm on each of the compiled rollout's two paths,
forced whatever the batch's size: ``serial`` (one call of ``rollout_knn`` on one thread) and
``parallel`` (``rollout_knn`` on parts of the arms on every thread,
``markovtest.threads.in_parts``), of which ``tari_index`` takes the parallel one from
``forecast.regressors.PARALLEL_MIN_WORK`` queries x training rows (the same u and v).

    OMP_NUM_THREADS=1 python benchmarks/bench_tari.py [--arms 10000] [--models arx,gbm,knn]

Prints one row per forecaster; writes benchmarks/results/tari.csv (tari_ARMS.csv for
another ``--arms``, ..._MODELS.csv for other ``--models``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from _timing import best_of, report
from sklearn.neighbors import KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from forecast import ARXForecaster, GBMForecaster, KNNForecaster, KNNRegressor
from forecast import knn as knn_module
from policy import SyntheticConfig, make_agents, simulate_agents, tari_index
from policy.synthetic.agents import FEATURES

sys.path.insert(0, str(Path(__file__).parents[1]))
from tests.policy.oracles import algorithm1  # noqa: E402


class SklearnKNN(KNNForecaster):
    """KNNForecaster with scikit-learn's KNeighborsRegressor (the implementation before)."""

    def _make_regressor(self, layout):
        return make_pipeline(StandardScaler(), KNeighborsRegressor(
            n_neighbors=self.n_neighbors, weights=self.weights, algorithm="kd_tree"))


class PlainTreeKNN(KNNForecaster):
    """KNNForecaster with one k-d tree in the windows' own coordinates."""

    def _make_regressor(self, layout):
        return make_pipeline(StandardScaler(), KNNRegressor(
            n_neighbors=self.n_neighbors, weights=self.weights))


class LoopKNN(KNNForecaster):
    """KNNForecaster through the generic rollout loop (its own ``_predict``, the same one)."""

    def _predict(self, Xm):
        return super()._predict(Xm)


MODELS = {"arx": ARXForecaster, "gbm": GBMForecaster, "knn": KNNForecaster}


def forced_path(f, now, min_work, repeat):
    """Best time of the batched kNN index with the parallel path's threshold at ``min_work``."""
    kept = knn_module.PARALLEL_MIN_WORK
    knn_module.PARALLEL_MIN_WORK = min_work
    try:
        return best_of(lambda: tari_index(f, now, 0.25, 52), repeat)
    finally:
        knn_module.PARALLEL_MIN_WORK = kept


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, default=10_000)
    ap.add_argument("--models", default="arx,gbm,knn")
    ap.add_argument("--gbm-loop-arms", type=int, default=1000,
                    help="arms of the GBM literal loop (5 ms per forecast: 10^4 arms take "
                         "25 minutes)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    train = simulate_agents(make_agents(1000, random_state=0), random_state=0)
    now = simulate_agents(make_agents(args.arms, config=SyntheticConfig.test(), random_state=1),
                          n_steps=10, random_state=1)
    rows = []
    for name in args.models.split(","):
        f = MODELS[name](features=FEATURES).fit(train)
        t_batch, res = best_of(lambda f=f: tari_index(f, now, 0.25, 52), args.repeat)
        m = min(args.gbm_loop_arms, args.arms) if name == "gbm" else args.arms
        sub = now if m == args.arms else now.subset(np.arange(m))
        t_same, same = (t_batch, res) if m == args.arms else \
            best_of(lambda f=f, sub=sub: tari_index(f, sub, 0.25, 52), args.repeat)
        t_loop, (u, v) = best_of(lambda f=f, sub=sub: algorithm1(f, sub, 0.25, 52), 1)
        assert np.array_equal(same.u, u) and np.array_equal(same.v, v), name
        assert np.array_equal(res.u[:m], u) and np.array_equal(res.v[:m], v), name
        row = {"model": name, "arms": args.arms, "batched_s": round(t_batch, 3),
               "loop_arms": m, "literal_loop_s": round(t_loop, 1),
               "batched_same_arms_s": round(t_same, 3), "ratio": round(t_loop / t_same, 1),
               "same_u_v": True, "batched_ms_per_arm": round(1e3 * t_same / m, 3),
               "knn_serial_ms_per_arm": "", "knn_parallel_ms_per_arm": "",
               "loop_rollout_knn_batched_s": "", "plain_tree_knn_batched_s": "",
               "sklearn_knn_batched_s": "", "arms_differing_from_sklearn": ""}
        if name == "knn":
            for path, work in (("serial", 10**30), ("parallel", 0)):
                t_path, got = forced_path(f, now, work, args.repeat)
                assert np.array_equal(got.u, res.u) and np.array_equal(got.v, res.v)
                row[f"knn_{path}_ms_per_arm"] = round(1e3 * t_path / args.arms, 3)
            loop_f = LoopKNN(features=FEATURES).fit(train)
            t_lp, lp = best_of(lambda loop_f=loop_f: tari_index(loop_f, now, 0.25, 52),
                               args.repeat)
            assert np.array_equal(lp.u, res.u) and np.array_equal(lp.v, res.v)
            row["loop_rollout_knn_batched_s"] = round(t_lp, 3)
            plain_f = PlainTreeKNN(features=FEATURES).fit(train)
            t_plain, plain = best_of(lambda plain_f=plain_f: tari_index(plain_f, now, 0.25, 52),
                                     args.repeat)
            assert np.array_equal(plain.u, res.u) and np.array_equal(plain.v, res.v)
            row["plain_tree_knn_batched_s"] = round(t_plain, 3)
            ref_f = SklearnKNN(features=FEATURES).fit(train)
            t_ref, ref = best_of(lambda ref_f=ref_f: tari_index(ref_f, now, 0.25, 52), 1)
            row["sklearn_knn_batched_s"] = round(t_ref, 2)
            row["arms_differing_from_sklearn"] = int(((ref.u != res.u) | (ref.v != res.v)).sum())
        rows.append(row)
        print(row, flush=True)
    name = "tari" if args.arms == 10_000 else f"tari_{args.arms}"
    if args.models != ap.get_default("models"):
        name += "_" + args.models.replace(",", "_")
    report(pd.DataFrame(rows), name)


if __name__ == "__main__":
    main()
