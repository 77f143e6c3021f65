"""stationarity_test and gof_test against R markovchain 0.9.1 on single sequences.

``reference/stationarity_reference.csv``, ``gof_reference.csv``, ``gof_sequences.csv`` and
``gof_chains.csv`` were written by ``reference/stationarity_fit_reference.R`` (R 4.2.2,
Debian r-cran-markovchain 0.9.1, its ``assessStationarity`` and
``verifyEmpiricalToTheoretical``; the script's header says what each computes and the
command). ``assessStationarity`` puts a transition in the block of its source and sums
Pearson X² of row-normalised proportions: markovtest's per-block tables, with ``by`` set to
R's blocks, are put through that formula here; markovtest's own G² on the same blocks is
checked against the brute-force twin.
"""

import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from markovtest import SparseTableWarning, gof_test, stationarity_test

from . import brute

HERE = Path(__file__).parent / "reference"
STATIONARITY = pd.read_csv(HERE / "stationarity_reference.csv")
GOF = pd.read_csv(HERE / "gof_reference.csv")
SEQUENCES = pd.read_csv(HERE / "gof_sequences.csv")
CHAINS = pd.read_csv(HERE / "gof_chains.csv")


def _r_blocks(n, nblocks):
    """R's block of the transition into step t (0-based): ceiling(t / (n / nblocks))."""
    t = np.arange(n)
    return np.where(t == 0, 1, np.ceil(t / (n / nblocks))).astype(int)


def _r_proportions_statistic(res, labels, nblocks):
    """assessStationarity's statistic from per-block count tables."""
    total = 0.0
    k = len(labels)
    for state in labels:
        mat = np.zeros((nblocks, k))
        for b in range(nblocks):
            label = str(b + 1)
            if label in res.blocks and state in res.tables.loc[label].index:
                mat[b] = res.tables.loc[label].loc[state].to_numpy()
        mat[mat.sum(axis=1) == 0] = 1.0 / k
        mat = mat / mat.sum(axis=1, keepdims=True)
        exp = np.outer(mat.sum(axis=1), mat.sum(axis=0)) / mat.sum()
        total += float(np.sum((mat - exp) ** 2 / exp))
    return total


@pytest.mark.parametrize("row", STATIONARITY.to_dict("records"),
                         ids=lambda r: f"{r['dataset']}-{r['nblocks']}")
def test_block_tables_reproduce_r_assessstationarity(row):
    x = pd.read_csv(HERE / f"{row['dataset']}.csv", dtype={"x": str})["x"].tolist()
    assert len(x) == row["n"]
    periods = _r_blocks(len(x), row["nblocks"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SparseTableWarning)
        res = stationarity_test(x, order=1, by=periods, method="g2")
    labels = sorted(set(x))
    assert _r_proportions_statistic(res, labels, row["nblocks"]) == pytest.approx(
        row["statistic"], rel=1e-9)
    g2, x2, df = brute.stationarity([x], None, lambda i, t: periods[t], 1)
    assert res.statistic == pytest.approx(g2, rel=1e-12)
    assert res.df == df <= row["df"]   # R counts every (block, state, next) cell


def _chain(case, as_array):
    rows = CHAINS[CHAINS["case"] == case]
    frame = rows.pivot(index="from", columns="to", values="p")
    frame.index.name, frame.columns.name = "s[t]", "s[t+1]"
    return frame.to_numpy() if as_array else frame


@pytest.mark.parametrize("as_array", [False, True], ids=["frame", "array"])
@pytest.mark.parametrize("row", GOF.to_dict("records"), ids=lambda r: r["case"])
def test_equals_r_verifyempiricaltotheoretical(row, as_array):
    x = SEQUENCES.loc[SEQUENCES["case"] == row["case"], "x"].tolist()
    assert len(x) == row["n"] and x[0] == x[-1]
    res = gof_test(x, _chain(row["case"], as_array), method="g2")
    assert res.statistic == pytest.approx(row["statistic"], rel=1e-10)
    assert res.df == row["dof"]
    assert res.pvalue == pytest.approx(row["p_value"], rel=1e-8)
