"""GBM forecasts: the compiled tree loop against scikit-learn's predict, same model, same rows.

TARI's forecaster (gradient boosting on the change, 127 leaves, 300 iterations, h = 7,
trained on 1,000 synthetic agents); batches of the sizes a rollout makes (180 rows: both
plans for N = 90; 1,200: N = 600; 20,000: a call list). Identical outputs are asserted.

    OMP_NUM_THREADS=1 python benchmarks/bench_gbm_predict.py
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from _timing import best_of, report

from forecast._trees import hgb_predict
from forecast.windows import sliding_windows
from policy import FEATURES, SyntheticConfig, make_agents, simulate_agents
from policy.synthetic.simulation import synthetic_forecaster


def main() -> None:
    f = synthetic_forecaster("gbm", FEATURES).fit(
        simulate_agents(make_agents(1000, random_state=0), random_state=0))
    test = simulate_agents(make_agents(500, config=SyntheticConfig.test(), random_state=1),
                           random_state=1)
    X = sliding_windows(test, f.layout_).X
    rows = []
    for n in (180, 1200, 20000):
        Xn = np.ascontiguousarray(X[:n])
        t_sk, ref = best_of(lambda Xn=Xn: f.regressor_.predict(Xn), 5)
        t_kern, got = best_of(lambda Xn=Xn: hgb_predict(f.regressor_, Xn), 5)
        assert np.array_equal(ref, got)
        rows.append({"rows": n, "sklearn_s": t_sk, "kernel_s": t_kern,
                     "speedup": round(t_sk / t_kern, 1)})
    report(pd.DataFrame(rows), "gbm_predict")


if __name__ == "__main__":
    main()
