"""Kernels on several threads from several Python threads at once, on numba's ``workqueue``
threading layer (the one numba falls back to without TBB or OpenMP), which aborts the
process when two threads enter parallel regions at once: ``tari rank`` scores blocks in
threads, each of whose large batches runs on several threads."""

from __future__ import annotations

import os
import subprocess
import sys

CHILD = r"""
import threading
import numpy as np
import forecast.knn as knn_kind
import forecast.regressors as regressors
import policy.core.whittle as wh
from forecast import KNNForecaster, KNNRegressor
from policy import make_agents, simulate_agents, tari_index, whittle_index

train = simulate_agents(make_agents(60, random_state=0), n_steps=20, random_state=0)
now = simulate_agents(make_agents(30, random_state=1), n_steps=10, random_state=1)
f = KNNForecaster(history=3).fit(train)
rng = np.random.default_rng(0)
P = rng.random((40, 2, 3, 3))
P /= P.sum(-1, keepdims=True)
R = rng.random((40, 3))
X, Q = rng.random((500, 4)), rng.random((200, 4))
reg = KNNRegressor(n_neighbors=5).fit(X, X.sum(1))
want = (tari_index(f, now, 0.25, 20), whittle_index(P, R, discount=0.9).indices,
        reg.predict(Q))
# every batch on several threads
knn_kind.PARALLEL_MIN_WORK = regressors.PARALLEL_MIN_WORK = wh.PARALLEL_MIN_WORK = 0
got = []

def work():
    got.append((tari_index(f, now, 0.25, 20), whittle_index(P, R, discount=0.9).indices,
                reg.predict(Q)))

threads = [threading.Thread(target=work) for _ in range(3)]
for t in threads:
    t.start()
for t in threads:
    t.join()
assert len(got) == 3
for res, idx, pred in got:
    assert np.array_equal(res.u, want[0].u) and np.array_equal(res.v, want[0].v)
    assert np.array_equal(idx, want[1]) and np.array_equal(pred, want[2])
print("ok", len(got))
"""


def test_kernels_from_several_threads_on_the_workqueue_layer():
    env = {**os.environ, "NUMBA_THREADING_LAYER": "workqueue", "NUMBA_NUM_THREADS": "2"}
    run = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                         text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.split() == ["ok", "3"]
