import math
import statistics

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from markovtest import heldout_loglik, select_order
from markovtest.heldout import folds_by_arm, one_se_rule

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


def brute_by_arm(seqs, acts, max_order, mode, alpha, cv, seed):
    """Held-out log-likelihood of every arm and order, each arm scored alone by brute force."""
    k = len({s for x in seqs for s in x if s is not None})
    out = np.zeros((len(seqs), max_order + 1))
    for rows in folds_by_arm(len(seqs), cv, seed):
        tr = [i for i in range(len(seqs)) if i not in set(rows.tolist())]
        for i in rows:
            for h in range(max_order + 1):
                out[i, h] = brute.heldout([seqs[j] for j in tr], [acts[j] for j in tr],
                                          [seqs[i]], [acts[i]], h, max_order, mode, alpha, k)
    return out


def brute_one_se(by_arm):
    """The one-SE rule written out: paired differences to the best order, statistics.stdev."""
    totals = [sum(by_arm[i][h] for i in range(len(by_arm))) for h in range(len(by_arm[0]))]
    best = max(range(len(totals)), key=lambda h: (totals[h], -h))
    ses = []
    for h in range(len(totals)):
        d = [by_arm[i][best] - by_arm[i][h] for i in range(len(by_arm))]
        ses.append(math.sqrt(len(d)) * statistics.stdev(d))
    chosen = min(h for h in range(len(totals)) if totals[best] - totals[h] <= ses[h] + 1e-9)
    return chosen, ses


@pytest.mark.parametrize(("mode", "seed"), [("none", 0), ("current", 1), ("history", 2)])
def test_one_se_rule_and_its_se_match_brute_force(mode, seed):
    rng = np.random.default_rng(seed)
    n_arms = 9
    seqs = [[int(v) for v in rng.integers(0, 2, size=int(rng.integers(6, 14)))]
            for _ in range(n_arms)]
    for x in seqs[:3]:   # a chain with memory in a few arms, so the orders differ
        x[2::3] = x[0:-2:3][:len(x[2::3])]
    acts = [[int(v) for v in rng.integers(0, 2, size=len(x))] for x in seqs]
    by_arm = brute_by_arm(seqs, acts, 3, mode, 0.5, 3, seed)
    chosen, ses = brute_one_se(by_arm.tolist())
    kw = dict(max_order=3, actions=acts, action_context=mode, cv=3, random_state=seed)
    res = select_order(seqs, **kw)
    assert res.table["cv_llf"].to_numpy() == pytest.approx(by_arm.sum(axis=0), abs=1e-9)
    assert res.table["cv_se"].to_numpy() == pytest.approx(ses, abs=1e-9)
    assert res.selected["cv"] == chosen and res.cv_rule == "1se"
    best = select_order(seqs, cv_rule="max", **kw)
    assert best.selected["cv"] == int(np.argmax(by_arm.sum(axis=0)))
    assert chosen <= best.selected["cv"]
    assert "cv_rule 1se" in res.summary() and "cv_rule max" in best.summary()


def test_one_se_rule_by_hand():
    # order 1 better by 1 in total, by 0.5 in each arm: paired SE 0, so order 1 stays
    sel, gap, se = one_se_rule(np.array([[-10.0, -9.5], [-10.0, -9.5]]))
    assert sel == 1 and gap.tolist() == [1.0, 0.0] and se.tolist() == [0.0, 0.0]
    # order 1 better by 0.5 in total, but d = (3, -2.5): sd 2.75 sqrt(2), SE sqrt(2) sd = 5.5
    sel, gap, se = one_se_rule(np.array([[-10.0, -7.0], [-10.0, -12.5]]))
    assert sel == 0 and gap == pytest.approx([0.5, 0.0]) and se == pytest.approx([5.5, 0.0])


def test_one_se_rule_never_picks_an_order_with_minus_infinity():
    units = np.array([[-1.0, -np.inf, -0.5], [-1.0, -0.2, -0.5]])
    assert one_se_rule(units)[0] in (0, 2)
    assert one_se_rule(units)[0] != 1


@pytest.mark.parametrize("bad", ["1SE", "one-se", None, 1, "best"])
def test_bad_cv_rule_is_a_clear_error(bad):
    with pytest.raises(ValueError, match=r"cv_rule must be '1se' or 'max'; got "):
        select_order([[0, 1, 1, 0] * 4] * 4, max_order=1, cv=2, cv_rule=bad)


def test_one_se_rule_with_raw_frequencies_skips_orders_scored_minus_infinity():
    data = [[0, 0, 0, 0, 1], [0, 1, 0, 1, 0], [1, 1, 1, 0, 0]]
    for rule in ("1se", "max"):
        res = select_order(data, max_order=1, cv=3, alpha=0.0, random_state=0, cv_rule=rule)
        assert np.isneginf(res.table.loc[1, "cv_llf"]) and res.selected["cv"] == 0
