"""Agreement with R markovchain 0.11 verifyMarkovProperty (values beside this file).

The reference values in ``reference/markovchain_reference.csv`` and the sequences in
``reference/*.csv`` were written by ``reference/markovchain_reference.R`` (R 4.2, Debian
r-cran-markovchain 0.9.1 for the data sets, and markovchain 0.11's verifyMarkovProperty,
methods "G" and "Pearson"); the command is in that script's header.
"""

import warnings
from pathlib import Path

import pandas as pd
import pytest

from markovtest import markov_test

from . import brute

HERE = Path(__file__).parent / "reference"
REF = pd.read_csv(HERE / "markovchain_reference.csv")


@pytest.mark.parametrize("row", REF.to_dict("records"),
                         ids=lambda r: f"{r['dataset']}-{r['method']}")
def test_equals_r_markovchain_verifymarkovproperty(row):
    x = pd.read_csv(HERE / f"{row['dataset']}.csv", dtype=str)["x"].tolist()
    assert len(x) == row["n"]
    method = "g2" if row["method"] == "G" else "pearson"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = markov_test(x, order=1, method=method, parameters="observed")
    # same numbers as R, plus a warning where the tables fail Cochran's rule
    share, smallest = brute.cochran([x], None, 1)
    assert len(caught) == (share > 0.2 or smallest < 1)
    assert res.statistic == pytest.approx(row["statistic"], rel=1e-10)
    assert res.df == row["dof"]
    assert res.pvalue == pytest.approx(row["p_value"], rel=1e-8)


def test_r_reference_covers_three_real_data_sets():
    assert REF["dataset"].nunique() >= 3
