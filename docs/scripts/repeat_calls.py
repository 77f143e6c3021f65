"""Index forms that plan repeat calls, on the true simulator and on a forecaster (not a docs step).

    python docs/scripts/repeat_calls.py docs/reproduction/synthetic [runs] [part]

``part`` is ``oracle`` (the index forms on the true simulator beside TARI, TARI-oracle and
the Whittle policies on 9, 5 and 2 bins; the reproduction's seeds, N = 90, k = 9 and
k = 1), ``forecast`` (the shipped form on the synthetic experiment's forecaster, on seeds
the reproduction does not use, random_state 2027, k = 1, 9 and 18, beside TARI and the
9-bin Whittle policy), ``variants`` (shorter plans and the passage value on the same
forecaster, k = 9) or ``all`` (default).
Writes ``repeat_oracle.csv``, ``repeat_forecast.csv`` and
``repeat_forecast_variants.csv``: each policy's mean engagement,
its lead over the 9-bin Whittle policy (relative, %, and absolute, points, with 95 %
intervals over the runs) and the share of its calls that go to random agents.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from typing import Any

import pandas as pd

from policy import Policy
from policy.core.exceptions import NonIndexableWarning
from policy.core.plan_policy import PlanOraclePolicy, PlanPolicy
from policy.synthetic.reproduce import policies
from policy.synthetic.simulation import simulate_grid

#: The index forms tried on the true simulator: (label, PlanOraclePolicy arguments).
ORACLE_FORMS: list[tuple[str, dict[str, Any]]] = [
    ("once, passage (TARI u/v)", {"form": "once", "value": "passage", "max_calls": 1}),
    ("gain, passage (u - v)", {"form": "gain", "value": "passage", "max_calls": 1}),
    ("gain, engaged", {"form": "gain", "value": "engaged", "max_calls": 1}),
    ("repeat, passage, M=4", {"form": "repeat", "value": "passage", "max_calls": 4}),
    ("repeat, engaged, M=2", {"form": "repeat", "value": "engaged", "max_calls": 2}),
    ("repeat, engaged, M=4", {"form": "repeat", "value": "engaged", "max_calls": 4}),
    ("repeat, engaged, M=8", {"form": "repeat", "value": "engaged", "max_calls": 8}),
    ("wait, engaged, D=2, M=4", {"form": "wait", "value": "engaged", "max_wait": 2,
                                 "max_calls": 4}),
    ("wait, engaged, D=1, M=8", {"form": "wait", "value": "engaged", "max_wait": 1,
                                 "max_calls": 8}),
    ("strict-price, engaged, D=2, M=4", {"form": "strict-price", "value": "engaged",
                                         "max_wait": 2, "max_calls": 4}),
    ("strict-price, engaged, D=1, M=8", {"form": "strict-price", "value": "engaged",
                                         "max_wait": 1, "max_calls": 8}),
    ("price, passage, D=2, M=4", {"form": "price", "value": "passage", "max_wait": 2,
                                  "max_calls": 4}),
    ("price, engaged, D=1, M=4", {"form": "price", "value": "engaged", "max_wait": 1,
                                  "max_calls": 4}),
    ("price, engaged, D=1, M=8 (shipped)", {"form": "price", "value": "engaged",
                                            "max_wait": 1, "max_calls": 8}),
    ("price, engaged, D=2, M=12", {"form": "price", "value": "engaged", "max_wait": 2,
                                   "max_calls": 12}),
    ("price, engaged, D=1, M=8, H=13", {"form": "price", "value": "engaged", "max_wait": 1,
                                        "max_calls": 8, "horizon": 13}),
]
REFERENCE = "Whittle 9 bins"


def table(res: dict[tuple[int, int], Any], reference: str = REFERENCE,
          also: str | None = None) -> pd.DataFrame:
    """Each policy's engagement, its lead over ``reference`` (and over ``also``, in points)
    and its calls on random agents."""
    rows = []
    for (n, k), r in res.items():
        rel, pp = r.improvement(reference), r.difference(reference)
        means = r.curves().mean()
        rnd = r.calls_on_random()
        for name in r.engagement:
            row = {"cell": f"N={n}, k={k}", "policy": name,
                   "mean engagement (%)": means[name]}
            if name != reference:
                # the lead of the policy over the reference is minus the reference's lead
                row.update({f"vs {reference} (%)": -rel.loc[name, "mean"],
                            "rel low": -rel.loc[name, "ci_high"],
                            "rel high": -rel.loc[name, "ci_low"],
                            "points": -pp.loc[name, "mean"],
                            "pp low": -pp.loc[name, "ci_high"],
                            "pp high": -pp.loc[name, "ci_low"]})
            if also is not None and name not in (also, reference):
                d = r.difference(also)
                row.update({f"vs {also} (points)": -d.loc[name, "mean"],
                            f"{also} low": -d.loc[name, "ci_high"],
                            f"{also} high": -d.loc[name, "ci_low"]})
            row["calls on random (%)"] = rnd.loc[name, "share (%)"]
            rows.append(row)
    return pd.DataFrame(rows).round(1)


def oracle(out: Path, runs: int = 10) -> pd.DataFrame:
    """The index forms on the true simulator against TARI and the Whittle policies."""
    base = policies()
    named: dict[str, Policy] = {name: base[name] for name in
                                ("TARI", "TARI-oracle", "Whittle", "Whittle 5 bins",
                                 "Whittle 9 bins")}
    for label, kw in ORACLE_FORMS:
        named[f"oracle {label}"] = PlanOraclePolicy(**kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonIndexableWarning)
        res = simulate_grid(named, [(90, 9, None), (90, 1, None)], runs=runs, random_state=0)
    frame = table(res)
    out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out / "repeat_oracle.csv", index=False)
    return frame


#: The shipped form on the forecaster.
SHIPPED: dict[str, Any] = {"form": "price", "value": "engaged", "max_wait": 1, "max_calls": 8}


def forecast(out: Path, runs: int = 10, seed: int = 2027) -> pd.DataFrame:
    """The shipped form on the synthetic forecaster, seeds the reproduction does not use."""
    base = policies(oracle=False)
    f = base["TARI"].forecaster  # type: ignore[attr-defined]
    named: dict[str, Policy] = {"TARI": base["TARI"], "TARI-plan": PlanPolicy(f, **SHIPPED)}
    named["Whittle 9 bins"] = base["Whittle 9 bins"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonIndexableWarning)
        res = simulate_grid(named, [(90, 9, None), (90, 1, None), (90, 18, None)],
                            runs=runs, random_state=seed)
    frame = table(res, also="TARI")
    out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out / "repeat_forecast.csv", index=False)
    return frame


#: Other plan forms tried on the forecaster, k = 9: (label, PlanPolicy arguments).
FORECAST_VARIANTS: list[tuple[str, dict[str, Any]]] = [
    ("plan price engaged D1 M4", {"form": "price", "value": "engaged", "max_wait": 1,
                                  "max_calls": 4}),
    ("plan price passage D1 M4", {"form": "price", "value": "passage", "max_wait": 1,
                                  "max_calls": 4}),
    ("plan price engaged D1 M2", {"form": "price", "value": "engaged", "max_wait": 1,
                                  "max_calls": 2}),
]


def forecast_variants(out: Path, runs: int = 10, seed: int = 2027) -> pd.DataFrame:
    """Shorter plans and the passage value on the forecaster, k = 9 (same seeds as above)."""
    base = policies(oracle=False)
    f = base["TARI"].forecaster  # type: ignore[attr-defined]
    named: dict[str, Policy] = {"TARI": base["TARI"], "Whittle 9 bins": base["Whittle 9 bins"]}
    for label, kw in FORECAST_VARIANTS:
        named[label] = PlanPolicy(f, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonIndexableWarning)
        res = simulate_grid(named, [(90, 9, None)], runs=runs, random_state=seed)
    frame = table(res, also="TARI")
    out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out / "repeat_forecast_variants.csv", index=False)
    return frame


if __name__ == "__main__":
    folder = Path(sys.argv[1])
    n_runs = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    part = sys.argv[3] if len(sys.argv) > 3 else "all"
    pd.set_option("display.width", 250)
    if part in ("oracle", "all"):
        print(oracle(folder, n_runs).to_string(index=False))
    if part in ("forecast", "all"):
        print(forecast(folder, n_runs).to_string(index=False))
    if part in ("variants", "all"):
        print(forecast_variants(folder, n_runs).to_string(index=False))
