"""The two departures of the synthetic reproduction from the paper, measured (not a docs step).

    python docs/scripts/synthetic_departures.py docs/reproduction/synthetic [runs]

Same seeds as ``tari reproduce synthetic --runs 10 --seed 0``: every cell here sees the
same training populations, test agents and random draws as the reproduction's cells
(90, 9) and (90, 1), so TARI, Whittle and TARI-oracle repeat the reproduction's numbers.
Next to them: the readings of TARI's index and of the Whittle baseline that the text does
not fix, one at a time, and where the calls go (by agent type and the agent's state).
Writes ``departures.csv`` (TARI against each, both metrics) and ``departures_calls.csv``.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from markovtest import Panel
from policy import Policy, SimulationResults
from policy.core.exceptions import NonIndexableWarning
from policy.core.forecasting import TARIOraclePolicy, TARIPolicy
from policy.core.whittle_policy import WhittlePolicy
from policy.synthetic.agents import FEATURES
from policy.synthetic.reproduce import policies
from policy.synthetic.simulation import simulate_grid


class Tally(Policy):
    """Runs another policy and records whom it calls: type and state band at the call."""

    def __init__(self, inner: Policy, log: list[tuple[str, int, str, float]],
                 label: str, levels: list[tuple[str, int, float, float]] | None = None
                 ) -> None:
        self.inner, self.log, self.label = inner, log, label
        self.levels = levels
        self.forecaster = getattr(inner, "forecaster", None)
        self.uses_simulator = getattr(inner, "uses_simulator", False)

    def fit(self, history: Panel) -> Policy:
        self.inner.fit(history)
        return self

    def bind(self, agents: Any, left: np.ndarray) -> None:
        self.inner.bind(agents, left)  # type: ignore[attr-defined]

    def choose(self, panel: Panel, budget: int, rng: np.random.Generator) -> np.ndarray:
        out = self.inner.choose(panel, budget, rng)
        types = panel.features["type"].to_numpy()
        if self.levels is not None:   # engaged share of each type when deciding
            now = panel.states[:, -1] >= 0.25
            self.levels.append((self.label, budget, float(now[types == "habit"].mean()),
                                float(now[types == "motivation"].mean())))
        for i in np.asarray(out):
            self.log.append((self.label, budget, str(types[i]), float(panel.states[i, -1])))
        return out


def main(out: Path, runs: int = 10, cells: list[Any] | None = None) -> None:
    base = policies()
    f = base["TARI"].forecaster  # type: ignore[attr-defined]
    named: dict[str, Policy] = {
        "TARI": base["TARI"],
        "TARI-oracle": base["TARI-oracle"],
        "TARI u-v": TARIPolicy(f, compare="difference"),
        "TARI-oracle u-v": TARIOraclePolicy(compare="difference"),
        "myopic": base["myopic"],
        "Whittle": base["Whittle"],
        "Whittle 9 bins": base["Whittle 9 bins"],
        "Whittle 9 bins, discount 0.99": WhittlePolicy(bins=9, features=FEATURES,
                                                       discount=0.99),
        "Whittle 9 bins, 1 cluster": WhittlePolicy(bins=9, features=()),
    }
    log: list[tuple[str, int, str, float]] = []
    cells = cells or [(90, 9, None), (90, 1, None)]
    tallied: dict[str, Policy] = {}
    for name, pol in named.items():
        tallied[name] = Tally(pol, log, name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonIndexableWarning)
        res = simulate_grid(tallied, cells, runs=runs, random_state=0)
    rows = []
    for (n, k), r in res.items():
        r = SimulationResults(r.engagement, r.settings, r.calls, r.random_calls)
        rel, pp = r.improvement("TARI"), r.difference("TARI")
        means = r.curves().mean()
        for other in r.engagement:
            row = {"cell": f"N={n}, k={k}", "policy": other,
                   "mean engagement (%)": means[other]}
            if other != "TARI":
                row.update({"TARI vs (%)": rel.loc[other, "mean"],
                            "rel low": rel.loc[other, "ci_low"],
                            "rel high": rel.loc[other, "ci_high"],
                            "TARI vs (points)": pp.loc[other, "mean"],
                            "pp low": pp.loc[other, "ci_low"],
                            "pp high": pp.loc[other, "ci_high"]})
            rows.append(row)
    table = pd.DataFrame(rows).round(1)
    calls = pd.DataFrame(log, columns=["policy", "budget", "type", "state"])
    n_of = {k: n for n, k, _ in cells}
    calls["cell"] = [f"N={n_of[k]}, k={k}" for k in calls["budget"]]
    calls["engaged"] = calls["state"] >= 0.25
    share = (calls.groupby(["cell", "policy"])
             .apply(lambda g: pd.Series({
                 "calls a run": len(g) / runs,
                 "habit (%)": 100 * np.mean(g["type"] == "habit"),
                 "motivation (%)": 100 * np.mean(g["type"] == "motivation"),
                 "random (%)": 100 * np.mean(g["type"] == "random"),
                 "on engaged arms (%)": 100 * np.mean(g["engaged"]),
                 "habit at s < 0.05 (%)": 100 * np.mean((g["type"] == "habit")
                                                        & (g["state"] < 0.05))}),
                    include_groups=False)
             .round(1))
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "departures.csv", index=False)
    share.to_csv(out / "departures_calls.csv")
    pd.set_option("display.width", 200)
    print(table.to_string(index=False))
    print(share.to_string())


def budget_sweep(out: Path, runs: int = 10, budgets: tuple[int, ...] = (3, 5, 9, 18),
                 n_arms: int = 90) -> None:
    """Algorithm 1 on the true simulator against the Whittle baselines as the budget grows.

    No forecaster: TARI-oracle (ratio and u - v), the binary and 9-bin Whittle policies,
    and the engaged share of each agent type at the decisions, per budget (same seeds as
    the reproduction); TARI-oracle's lead over each, relative and absolute.
    Writes ``budget_sweep.csv``.
    """
    named: dict[str, Policy] = {
        "TARI-oracle": TARIOraclePolicy(),
        "TARI-oracle u-v": TARIOraclePolicy(compare="difference"),
        "Whittle": WhittlePolicy(features=FEATURES),
        "Whittle 9 bins": WhittlePolicy(bins=9, features=FEATURES),
    }
    log: list[tuple[str, int, str, float]] = []
    levels: list[tuple[str, int, float, float]] = []
    tallied: dict[str, Policy] = {k: Tally(p, log, k, levels) for k, p in named.items()}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonIndexableWarning)
        res = simulate_grid(tallied, [(n_arms, k, None) for k in budgets], runs=runs,
                            random_state=0)
    lv = pd.DataFrame(levels, columns=["policy", "budget", "habit", "motivation"])
    calls = pd.DataFrame(log, columns=["policy", "budget", "type", "state"])
    rows = []
    for (_, k), r in res.items():
        rel, pp = r.improvement("TARI-oracle"), r.difference("TARI-oracle")
        means = r.curves().mean()
        for name in r.engagement:
            sel = (lv["policy"] == name) & (lv["budget"] == k)
            c = calls[(calls["policy"] == name) & (calls["budget"] == k)]
            row = {"k": k, "policy": name, "mean engagement (%)": means[name]}
            if name != "TARI-oracle":
                row.update({"TARI-oracle vs (%)": rel.loc[name, "mean"],
                            "rel low": rel.loc[name, "ci_low"],
                            "rel high": rel.loc[name, "ci_high"],
                            "TARI-oracle vs (points)": pp.loc[name, "mean"],
                            "pp low": pp.loc[name, "ci_low"],
                            "pp high": pp.loc[name, "ci_high"]})
            row.update({"habit engaged (%)": 100 * lv.loc[sel, "habit"].mean(),
                        "motivation engaged (%)": 100 * lv.loc[sel, "motivation"].mean(),
                        "calls on habit (%)": 100 * np.mean(c["type"] == "habit")})
            rows.append(row)
    table = pd.DataFrame(rows).round(1)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "budget_sweep.csv", index=False)
    pd.set_option("display.width", 200)
    print(table.to_string(index=False))


if __name__ == "__main__":
    folder, n_runs = Path(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else 10
    main(folder, n_runs)
    budget_sweep(folder, n_runs)
