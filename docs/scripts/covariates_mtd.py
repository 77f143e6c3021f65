"""Generate the outputs shown in docs/user_guide/covariates_mtd.rst (run by conf.py).

    python docs/scripts/covariates_mtd.py docs/_generated
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

from markovtest import (
    Panel,
    SparseTableWarning,
    covariate_order_test,
    covariate_select_order,
    discretize,
    fit_mtd,
    markov_test,
    mtd_table,
    select_order,
)
from markovtest.datasets import load_heartsteps

THRESHOLD = 100  # as docs/scripts/markov_heartsteps.py: steps in the 30 minutes after
MAX_ORDER = 5    # the order AIC and the test criterion choose there (5 decision points a day)


def slot_indicators(panel: Panel) -> dict[str, np.ndarray]:
    """Indicators of the decision slot (1..5 in the day) of the target s[t+1], at index t.

    Slots outside 1..5 (23 decisions) and unrecorded slots are missing.
    """
    frame = load_heartsteps(as_frame=True)
    slot = frame.pivot(index="user.index", columns="decision.index",
                       values="sugg.decision.slot").reindex(index=panel.arms,
                                                           columns=panel.times)
    s = slot.to_numpy(dtype=float)
    s[~np.isin(s, [1, 2, 3, 4, 5])] = np.nan
    target = np.full_like(s, np.nan)
    target[:, :-1] = s[:, 1:]
    return {f"slot={j}": np.where(np.isnan(target), np.nan, (target == j).astype(float))
            for j in (2, 3, 4, 5)}


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    panel = load_heartsteps()
    binary = discretize(panel, threshold=THRESHOLD)

    counts = markov_test(binary, order=1, method="g2")          # action a[t] in the context
    plain = covariate_order_test(binary, order=1)
    trend = covariate_order_test(binary, order=1, covariates=["trend"])
    additive = covariate_order_test(binary, order=1, action_context="none",
                                    covariates=["a[t]", "trend"])
    lines = [
        f"counts (markov_test, G2):        G2={counts.statistic:.4f}  df={counts.df}  "
        f"p={counts.pvalue:.4f}  (n={counts.nobs})",
        f"logistic, no covariate:          LR={plain.statistic:.4f}  df={plain.df}  "
        f"p={plain.pvalue:.4f}  (n={plain.nobs}); llf order 2 = {plain.llf_alt:.6f}",
        f"   |LR - G2| = {abs(plain.statistic - counts.statistic):.1e}",
        "",
        trend.summary(),
        "",
        additive.summary(),
    ]
    (out / "covmtd_test.txt").write_text("\n".join(lines) + "\n")

    sel = covariate_select_order(binary, max_order=MAX_ORDER, action_context="none",
                                 covariates=["a[t]", "trend"])
    (out / "covmtd_select.txt").write_text(sel.summary() + "\n")
    slots = slot_indicators(panel)
    by_slot = covariate_select_order(binary, max_order=MAX_ORDER, action_context="none",
                                     covariates=["a[t]", "trend", *slots],
                                     covariate_data=slots)
    (out / "covmtd_select_slot.txt").write_text(by_slot.summary() + "\n")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SparseTableWarning)   # only llf and BIC are read
        chains = select_order(binary, max_order=MAX_ORDER, action_context="none",
                              method="g2")
    tab = mtd_table(chains)
    mtd = fit_mtd(binary, order=MAX_ORDER, start=MAX_ORDER)
    frame = mtd.to_frame()
    weights = ", ".join(f"lag {g}: {w:.3f}" for g, w in enumerate(mtd.lambdas, 1))
    (out / "covmtd_mtd.txt").write_text(
        tab.to_string(float_format=lambda v: f"{v:.1f}") + "\n\n"
        + f"MTD of order {MAX_ORDER}: lag weights {weights}\n"
        + "transition matrix Q (rows s[t+1-g], columns s[t+1]):\n"
        + frame.loc[1].drop(columns="lambda").round(3).to_string() + "\n")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "_generated")
