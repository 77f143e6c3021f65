"""Agreement with R markovchain 0.11 verifyMarkovProperty (values beside this file).

The reference values in ``reference/markovchain_reference.csv`` and the sequences in
``reference/*.csv`` were written by ``reference/markovchain_reference.R`` (R 4.2, Debian
r-cran-markovchain 0.9.1 for the data sets, and markovchain 0.11's verifyMarkovProperty,
methods "G" and "Pearson"); the command is in that script's header.
"""

from pathlib import Path

import pandas as pd
import pytest

from markovtest import markov_test

HERE = Path(__file__).parent / "reference"
REF = pd.read_csv(HERE / "markovchain_reference.csv")


@pytest.mark.parametrize("row", REF.to_dict("records"),
                         ids=lambda r: f"{r['dataset']}-{r['method']}")
def test_equals_r_markovchain_verifymarkovproperty(row):
    x = pd.read_csv(HERE / f"{row['dataset']}.csv", dtype=str)["x"].tolist()
    assert len(x) == row["n"]
    method = "g2" if row["method"] == "G" else "pearson"
    res = markov_test(x, order=1, method=method, parameters="observed")
    assert res.statistic == pytest.approx(row["statistic"], rel=1e-10)
    assert res.df == row["dof"]
    assert res.pvalue == pytest.approx(row["p_value"], rel=1e-8)


def test_r_reference_covers_three_real_data_sets():
    assert REF["dataset"].nunique() >= 3
