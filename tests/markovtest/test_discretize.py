import numpy as np
import pytest

from markovtest import as_panel, discretize
from markovtest.exceptions import DiscretizationWarning


def test_threshold_keeps_missing_and_actions():
    p = discretize(as_panel([[0.1, None, 0.25, 0.9]], actions=[[1, 0, 0, 1]]), threshold=0.25)
    assert p.states.tolist()[0][0] == 0 and np.isnan(p.states[0, 1])
    assert p.states[0, 2:].tolist() == [1, 1]
    assert p.actions.tolist() == [[1, 0, 0, 1]]


def test_multiple_thresholds_bins_quantiles():
    x = np.arange(10.0)
    assert discretize(x, threshold=[3, 6]).states[0].tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 2]
    assert discretize(x, bins=2).states[0].tolist() == [0] * 5 + [1] * 5
    q = discretize(x, quantiles=5).states[0]
    assert np.bincount(q.astype(int)).tolist() == [2, 2, 2, 2, 2]
    assert len(discretize(x, bins=4, value_range=(0, 20)).categories) == 4


def test_tied_quantiles_warn_and_merge():
    x = [0, 0, 0, 0, 0, 0, 1, 2, 3, 4]
    with pytest.warns(DiscretizationWarning, match="quantile edges are tied"):
        p = discretize(x, quantiles=4)
    assert len(p.categories) < 4
    assert np.isnan(p.states).sum() == 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({}, "give exactly one of threshold, bins or quantiles"),
        ({"threshold": 1, "bins": 2}, "got threshold, bins"),
        ({"threshold": [2, 1]}, "strictly increasing"),
        ({"bins": 1}, "bins must be an integer >= 2"),
        ({"quantiles": 2.5}, "quantiles must be an integer >= 2"),
        ({"bins": 3, "value_range": (0, 2)}, "states outside value_range"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        discretize([0.0, 1.0, 3.0], **kwargs)


def test_labels_refused():
    with pytest.raises(ValueError, match="only numeric states can be discretised"):
        discretize(["a", "b"], threshold=1)
