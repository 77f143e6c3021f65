"""Generate the outputs shown in docs/user_guide/stationarity_fit.rst (run by conf.py).

Every number on that page comes from this script, run at each docs build:

    python docs/scripts/stationarity_fit.py docs/_generated
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from markovtest import Panel, discretize, fit_chain, gof_test, stationarity_test
from markovtest.datasets import load_heartsteps

THRESHOLD = 100  # steps in the 30 minutes after a decision point
#: decision points a week (5 a day)
WEEK = 35


def weeks(panel: Panel) -> np.ndarray:
    """The study week of every decision point; the few after week 6 count as week 6."""
    return np.array([f"week {w}" for w in np.minimum(np.asarray(panel.times) // WEEK + 1, 6)])


def during(panel: Panel, first: int, last: int) -> Panel:
    """The panel with only the decision points ``first <= t <= last`` kept observed."""
    keep = (np.asarray(panel.times) >= first) & (np.asarray(panel.times) <= last)
    states = np.where(keep[None, :], panel.states, np.nan)
    return Panel(states, panel.actions, arms=panel.arms, times=panel.times,
                 categories=panel.categories)


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    binary = discretize(load_heartsteps(), threshold=THRESHOLD)
    by_week = stationarity_test(binary, order=1, by=weeks(binary))
    (out / "stationarity_weeks.txt").write_text(by_week.summary() + "\n")
    tables = by_week.tables
    active = (tables.iloc[:, 1] / tables.sum(axis=1)).unstack("block").round(3)
    (out / "stationarity_rows.txt").write_text(
        "P(active next half-hour | context), by week\n" + active.to_string() + "\n")
    lines = []
    for order in (0, 2):
        res = stationarity_test(binary, order=order, by=weeks(binary))
        lines.append(f"order {order}: G2={res.statistic:.1f}, df={res.df}, "
                     f"p={res.pvalue:.3f} ({res.method}, {res.nobs} targets)")
    res = stationarity_test(binary, order=1, blocks=2)
    lines.append(f"order 1, blocks=2 ({', '.join(res.blocks)}): G2={res.statistic:.1f}, "
                 f"df={res.df}, p={res.pvalue:.3f}")
    (out / "stationarity_orders.txt").write_text("\n".join(lines) + "\n")

    arms = np.arange(binary.n_arms)
    train, held_out = binary.subset(arms % 3 != 0), binary.subset(arms % 3 == 0)
    chain = fit_chain(train, order=1)
    fit = gof_test(held_out, chain)
    (out / "gof_heldout.txt").write_text(
        f"chain fitted on {train.n_arms} participants, tested on {held_out.n_arms} others\n"
        + fit.summary() + "\nper context:\n" + fit.contexts.round(3).to_string() + "\n")
    early = fit_chain(during(binary, 0, 3 * WEEK - 1), order=1)
    late = gof_test(during(binary, 3 * WEEK, binary.n_steps), early)
    halves = np.where(np.asarray(binary.times) < 3 * WEEK, "weeks 1-3", "weeks 4-6")
    both = stationarity_test(binary, order=1, by=halves)
    (out / "gof_weeks.txt").write_text(
        "chain fitted on weeks 1-3, tested on weeks 4-6 (the same participants)\n"
        + late.summary() + "\n\nthe two periods compared, neither taken as known:\n"
        + f"stationarity_test(by=halves): G2={both.statistic:.2f}, df={both.df}, "
        f"p={both.pvalue:.3f}\n")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/_generated"))
