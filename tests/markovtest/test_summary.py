"""The order table as text (one number format, 100 columns) and the order plot's markers."""

import re

import matplotlib
import numpy as np
import pandas as pd
import pytest

from markovtest import discretize, select_order
from markovtest.datasets import load_heartsteps
from markovtest.report import format_table

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def heartsteps():
    return select_order(discretize(load_heartsteps(), threshold=100), max_order=7, cv=5,
                        random_state=0)


def test_summary_fits_100_columns_in_one_number_format(heartsteps):
    text = heartsteps.summary()
    assert max(len(line) for line in text.splitlines()) <= 100
    assert not re.search(r"\d[eE][+-]?\d", text)          # no exponent notation anywhere
    assert "NaN" not in text and "<NA>" not in text
    rows = [line.split() for line in text.splitlines() if re.match(r"^\s+5\s", line)]
    fit, test = rows
    assert fit[3] == f"{heartsteps.table.loc[5, 'llf']:.1f}"          # 1 decimal
    assert test[1] == f"{heartsteps.table.loc[5, 'g2']:.1f}" and test[4] == "<0.0001"
    assert test[3] == str(heartsteps.table.loc[5, "df"])


def test_format_table_wraps_any_extra_columns():
    table = select_order([0, 0, 1, 1] * 10, max_order=2).table
    for i in range(8):
        table[f"p_extra{i}"] = 0.5
    text = format_table(table, width=60)
    assert max(len(line) for line in text.splitlines()) <= 60
    assert text.count("order") >= 3 and "0.5000" in text


def test_plot_marks_every_criterion_where_it_chose(heartsteps):
    ax = heartsteps.plot()
    lines = {line.get_label(): line for line in ax.get_lines()}
    for name, h in heartsteps.selected.items():
        label = f"{name.upper() if name != 'test' else 'test'} choice (h={h})"
        line = lines[label]
        assert list(line.get_xdata()) == [h], label           # a marker is drawn, also at 0
        column = "cv_rel_nll_improvement" if name == "cv" else "rel_nll_improvement"
        assert line.get_ydata()[0] == pytest.approx(100 * heartsteps.table.loc[h, column])
    assert heartsteps.selected["bic"] == 0 and 0 in list(ax.get_xticks())
    assert np.isfinite(lines["in-sample"].get_ydata()).all()


def test_to_frame_is_the_order_table(heartsteps):
    assert heartsteps.to_frame() is heartsteps.table
    assert heartsteps.to_frame().index.name == "order"
    assert list(heartsteps.to_frame().index) == list(range(8))


def test_chain_to_frame_is_its_transition_table():
    from markovtest import fit_chain

    res = fit_chain([[0, 0, 1, 1, 0], [1, 1, 1, 0]], order=1)
    frame = res.to_frame()
    pd.testing.assert_frame_equal(frame, res.params)
    assert frame.loc[1, 1] == pytest.approx(0.6)
    assert "0.6" in res.summary()
