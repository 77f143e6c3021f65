"""WhittlePolicy's reward of a bin and fill of unseen transitions, against hand-computed cases."""

import numpy as np
import pandas as pd
import pytest

from markovtest import Panel
from policy import WhittlePolicy


def _two_arms() -> Panel:
    """Arm 0 moves between both states; arm 1 sits at state 0, never acted on.

    Binary at 0.5, order 1, action of the current step. Transitions (s, a) -> s':
    arm 0: (1, 0) -> 1, (1, 0) -> 0, (0, 0) -> 0, (0, 1) -> 1; arm 1: (0, 0) -> 0 four times.
    """
    states = np.array([[0.9, 0.9, 0.1, 0.1, 0.9], [0.1] * 5])
    actions = np.array([[0, 0, 0, 1, 0], [0] * 5])
    return Panel(states, actions, features=pd.DataFrame({"x": [0.0, 10.0]}))


def _cluster_of(pol: WhittlePolicy, arm: int) -> int:
    x = pol.scaler_.transform(np.array([[0.0], [10.0]]))
    return int(pol.kmeans_.predict(x)[arm])


# Counts by hand.  Pooled N[a, s] (rows: next state 0, 1):
#   N[0, 0] = (5, 0), N[0, 1] = (1, 1), N[1, 0] = (0, 1), N[1, 1] = (0, 0).
# pooled prior q = (N + 1/2) / (total + 1):
#   q[0, 0] = (11/12, 1/12), q[0, 1] = (1/2, 1/2), q[1, 0] = (1/4, 3/4), q[1, 1] = (1/2, 1/2).
# Arm 1's cluster saw only (0, 0) -> 0 four times: N1[0, 0] = (4, 0), everything else unseen,
# so with alpha = 1 its rows are (N1 + q) / (total + 1).
POOLED = {(0, 0): [(4 + 11 / 12) / 5, (1 / 12) / 5], (0, 1): [0.5, 0.5],
          (1, 0): [0.25, 0.75], (1, 1): [0.5, 0.5]}
UNIFORM = {(0, 0): [4.5 / 5, 0.5 / 5], (0, 1): [0.5, 0.5], (1, 0): [0.5, 0.5],
           (1, 1): [0.5, 0.5]}
STAY = {(0, 0): [1.0, 0.0], (0, 1): [0.0, 1.0], (1, 0): [1.0, 0.0], (1, 1): [0.0, 1.0]}


@pytest.mark.parametrize(("unseen", "expected"),
                         [("pooled", POOLED), ("uniform", UNIFORM), ("stay", STAY)])
def test_unseen_transitions_are_filled_as_asked(unseen, expected):
    pol = WhittlePolicy(threshold=0.5, features=("x",), n_clusters=2, unseen=unseen).fit(
        _two_arms())
    P = pol.transitions_[_cluster_of(pol, 1)]
    for (a, s), row in expected.items():
        np.testing.assert_allclose(P[a, s], row, err_msg=f"a={a}, s={s}")


def test_default_fill_is_the_pooled_estimate():
    data = _two_arms()
    a = WhittlePolicy(threshold=0.5, features=("x",), n_clusters=2).fit(data)
    b = WhittlePolicy(threshold=0.5, features=("x",), n_clusters=2, unseen="pooled").fit(data)
    np.testing.assert_array_equal(a.transitions_, b.transitions_)


def _rewards_panel() -> Panel:
    # bins [0, 0.5) and [0.5, 1]: bin 0 holds 0.1, 0.4, 0.4, 0.1 (half at or above 0.3);
    # bin 1 holds 0.65, 0.9, 0.9, 0.65 (all)
    return Panel(np.array([[0.1, 0.4, 0.65, 0.9], [0.4, 0.1, 0.9, 0.65]]),
                 np.zeros((2, 4), dtype=int))


@pytest.mark.parametrize(("bins", "reward", "expected"), [
    (2, "share", [0.5, 1.0]),
    (2, "centre", [0.25, 0.75]),
    (2, "lower", [0.0, 0.5]),
    (2, "indicator", [0.0, 1.0]),         # centres 0.25 < 0.3 <= 0.75
    (None, "share", [0.0, 1.0]),          # binary at 0.3
    (None, "centre", [0.15, 0.65]),       # bins [0, 0.3) and [0.3, 1]
    (None, "lower", [0.0, 0.3]),
    (None, "indicator", [0.0, 1.0]),
    # bins of 0.2: {0.1, 0.1} | none: its centre 0.3 | {0.4, 0.4} | {0.65, 0.65} | {0.9, 0.9}
    (5, "share", [0.0, 0.3, 1.0, 1.0, 1.0]),
])
def test_reward_of_a_bin(bins, reward, expected):
    pol = WhittlePolicy(threshold=0.3, bins=bins, reward=reward).fit(_rewards_panel())
    np.testing.assert_allclose(pol.rewards_, expected)


@pytest.mark.parametrize(("name", "value"), [("reward", "mean"), ("unseen", "zero")])
def test_unknown_choice_names_itself(name, value):
    with pytest.raises(ValueError, match=f"{name} must be one of .*got '{value}'"):
        WhittlePolicy(**{name: value}).fit(_rewards_panel())
