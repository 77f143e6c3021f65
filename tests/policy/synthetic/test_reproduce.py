"""The reproduction's tables: both measures of TARI's lead, and intervals only where defined."""

import numpy as np
import pandas as pd
import pytest

from policy import SimulationResults
from policy.synthetic.reproduce import GRID, _with_interval, grid_comparison


def test_grid_tables_carry_the_absolute_difference():
    rng = np.random.default_rng(0)
    cells = {}
    for n, k in dict.fromkeys(GRID["arms"] + GRID["budget"]):
        eng = {"TARI": rng.uniform(0.4, 0.6, (4, 6)), "Whittle": rng.uniform(0.2, 0.4, (4, 6))}
        cells[(n, k)] = SimulationResults(eng, {"horizon": 6})
    out = grid_comparison(cells=cells)
    row = out["budget"].loc["N=90, k=1"]
    d = cells[(90, 1)].engagement["TARI"] - cells[(90, 1)].engagement["Whittle"]
    per_run = 100 * d.mean(axis=1)
    assert row["points"] == pytest.approx(per_run.mean())
    half = row["points high"] - row["points"]
    from scipy import stats
    assert half == pytest.approx(stats.t.ppf(0.975, 3) * stats.sem(per_run))
    assert row["paper mean"] == 37.8 and row["steps"] == 6


def test_interval_text_says_when_there_is_none():
    assert _with_interval(pd.Series({"mean": 5.0, "ci_low": 1.25, "ci_high": 8.75})) == \
        "+5.0 [+1.2, +8.8]"
    assert _with_interval(pd.Series({"mean": 5417.6, "ci_low": np.nan, "ci_high": np.nan})) \
        == "+5417.6 [no interval]"
