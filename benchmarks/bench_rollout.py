"""forecast.rollout against skforecast's recursive multi-series forecaster, in one run.

10,000 arms x 52 steps, a linear model (LinearRegression on 7 state lags and the action),
the same fitted estimator on both sides: skforecast's ``ForecasterRecursiveMultiSeries``
is fitted, and its estimator is put into our forecaster. Both forecast 52 steps for every
arm under the same action plans; the outputs must agree to 1e-10. Each timing is the best
of ``--repeat`` runs.

    OMP_NUM_THREADS=1 python benchmarks/bench_rollout.py [--arms 10000] [--steps 52]

Prints the times and the ratio skforecast / ours; writes benchmarks/results/rollout.csv.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
import pandas as pd
from _timing import best_of, report
from sklearn.linear_model import LinearRegression

from forecast import NextStateForecaster, rollout
from policy.synthetic.agents import make_agents, simulate_agents


def main() -> None:
    from skforecast.recursive import ForecasterRecursiveMultiSeries

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=52)
    ap.add_argument("--history", type=int, default=7)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    panel = simulate_agents(make_agents(args.arms, random_state=0), n_steps=52, random_state=0)
    names = [f"arm{i}" for i in range(panel.n_arms)]
    T = panel.n_steps
    series = pd.DataFrame(panel.states.T, columns=names)
    shifted = np.vstack([np.zeros((1, panel.n_arms)), panel.actions.T[:-1]])
    exog = {n: pd.DataFrame({"act": shifted[:, i]}) for i, n in enumerate(names)}
    fc = ForecasterRecursiveMultiSeries(LinearRegression(), lags=args.history, encoding=None)
    fc.fit(series=series, exog=exog, suppress_warnings=True)
    plan = np.random.default_rng(1).integers(0, 2, size=(panel.n_arms, args.steps)).astype(float)
    future = {n: pd.DataFrame({"act": plan[i]}, index=pd.RangeIndex(T, T + args.steps))
              for i, n in enumerate(names)}
    ours_f = NextStateForecaster(LinearRegression(), history=args.history,
                                 action_history=False, clip=False).fit(panel)
    ours_f.regressor_ = fc.estimator

    t_sk, theirs = best_of(lambda: fc.predict(steps=args.steps, exog=future,
                                              suppress_warnings=True), args.repeat)
    t_ours, ours = best_of(lambda: rollout(ours_f, panel, plan, horizon=args.steps),
                           args.repeat)
    if "level" in theirs.columns:
        theirs = theirs.pivot(columns="level", values="pred")[names]
    diff = float(np.max(np.abs(ours.paths - theirs.to_numpy().T)))
    assert diff < 1e-10, diff
    table = pd.DataFrame([{"arms": args.arms, "steps": args.steps,
                           "skforecast_s": round(t_sk, 4), "rollout_s": round(t_ours, 4),
                           "ratio": round(t_sk / t_ours, 1), "max_abs_diff": diff}])
    report(table, "rollout")


if __name__ == "__main__":
    main()
