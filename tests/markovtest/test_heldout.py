import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from markovtest import heldout_loglik, select_order
from markovtest.heldout import folds_by_arm

from . import brute
from .strategies import panels

MODES = ["none", "current", "history"]


@settings(max_examples=60, deadline=None)
@given(panels(max_arms=5), st.integers(1, 3), st.sampled_from(MODES),
       st.sampled_from([0.5, 1.0, 0.1]), st.integers(0, 1000))
def test_heldout_matches_brute_force(data, max_order, mode, alpha, seed):
    seqs, acts = data
    if len(seqs) < 2:
        return
    try:
        got = heldout_loglik(seqs, max_order, cv=2, actions=acts, action_context=mode,
                             alpha=alpha, random_state=seed)
    except ValueError as exc:
        assert "no observed states" in str(exc)
        return
    k = len({s for x in seqs for s in x if s is not None})
    folds = folds_by_arm(len(seqs), 2, seed)
    for h in range(max_order + 1):
        total = 0.0
        for rows in folds:
            test = set(rows.tolist())
            tr = [i for i in range(len(seqs)) if i not in test]
            te = sorted(test)
            total += brute.heldout([seqs[i] for i in tr], [acts[i] for i in tr],
                                   [seqs[i] for i in te], [acts[i] for i in te],
                                   h, max_order, mode, alpha, k)
        assert got.loc[h, "cv_llf"] == pytest.approx(total, abs=1e-8)


def test_heldout_penalises_overfitting_that_in_sample_rewards():
    rng = np.random.default_rng(0)
    x = (rng.random((30, 60)) < 0.5).astype(int)  # order 0 truth
    res = select_order(x, max_order=6, cv=5, random_state=0)
    assert res.table["llf"].is_monotonic_increasing
    assert res.table["cv_llf"].iloc[-1] < res.table["cv_llf"].iloc[0]
    assert res.selected["cv"] <= 1


def test_folds_are_seeded_partitions():
    a = folds_by_arm(10, 3, 42)
    b = folds_by_arm(10, 3, 42)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert sorted(np.concatenate(a).tolist()) == list(range(10))


def test_raw_frequencies_give_minus_infinity_for_unseen_transitions():
    train_test = [[0, 0, 0, 0], [0, 1, 0, 1]]
    got = heldout_loglik(train_test, max_order=1, cv=2, alpha=0.0, random_state=0)
    assert np.isneginf(got["cv_llf"]).any()
