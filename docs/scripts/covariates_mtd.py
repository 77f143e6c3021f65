"""Generate the outputs shown in docs/user_guide/covariates_mtd.rst (run by conf.py).

    python docs/scripts/covariates_mtd.py docs/_generated
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

from markovtest import (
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


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    binary = discretize(load_heartsteps(), threshold=THRESHOLD)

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
