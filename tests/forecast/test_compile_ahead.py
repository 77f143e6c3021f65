"""``compile_ahead`` compiles the very overload the real rollouts then use, for every kind
of forecaster: in a fresh process (no kernel in memory yet), the kernels' signatures after
the thread are those after the real rollouts; a signature the thread missed (a made-up
window of another layout or dtype) would be compiled again by the first real one."""

from __future__ import annotations

import subprocess
import sys

CHILD = r"""
import numpy as np
import pandas as pd
from forecast import ARXForecaster, GBMForecaster, KNNForecaster
from forecast import _rollout_kernels as rk
from forecast.rollout import compile_ahead
from policy import make_agents, simulate_agents, tari_index

def panel(n, seed, features):
    p = simulate_agents(make_agents(n, random_state=seed), n_steps=14, random_state=seed)
    if features:
        rng = np.random.default_rng(seed)
        p.features = pd.DataFrame({"age": rng.normal(30, 5, n), "w": rng.random(n)},
                                  index=p.features.index)
    return p

kernels = (rk.rollout_linear, rk.rollout_trees, rk.rollout_knn)
# (forecaster, its kernel): the first case of each kernel starts from none compiled
cases = [(ARXForecaster, {}, False, 0), (ARXForecaster, {"features": ("age", "w")}, True, 0),
         (GBMForecaster, {"max_iter": 5}, False, 1), (KNNForecaster, {}, False, 2),
         (KNNForecaster, {"features": ("age", "w"), "step_index": True}, True, 2)]
for cls, kw, feats, used in cases:
    f = cls(history=3, **kw).fit(panel(40, 0, feats))
    fresh = len(kernels[used].signatures) == 0
    compile_ahead(f).join()
    ahead = [list(k.signatures) for k in kernels]
    assert ahead[used], (cls.__name__, "compiled nothing")
    assert not fresh or len(ahead[used]) == 1, (cls.__name__, ahead[used])
    tari_index(f, panel(25, 1, feats), 0.25, 20)
    after = [list(k.signatures) for k in kernels]
    assert after == ahead, (cls.__name__, kw, ahead, after)
print("ok", len(cases))
"""


def test_compile_ahead_compiles_the_signature_of_the_real_rollouts():
    run = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.split() == ["ok", "5"]
