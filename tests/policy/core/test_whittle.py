import warnings

import numpy as np
import pytest

from policy import whittle_index
from policy.core.exceptions import NonIndexableWarning

from .arms import history_arm, random_arm


def oracle(mb, P, R, discount):
    with np.errstate(divide="raise", invalid="raise"):   # the package's own setting
        model = mb.restless_bandit_from_P0P1_R0R1(P[0], P[1], R, R)
        try:
            return model.whittle_indices(discount=discount), True
        except Exception:   # it raises on arms it finds non-indexable
            return None, False


@pytest.mark.parametrize("n", [2, 3, 5, 8, 16, 32, 64, 128, 256])
def test_exact_matches_markovianbandit_on_random_arms(n, markovianbandit):
    rng = np.random.default_rng(n)
    compared = 0
    for _ in range(4 if n <= 64 else 1):
        P, R = random_arm(rng, n)
        ref, ok = oracle(markovianbandit, P, R, 0.95)
        res = whittle_index(P, R, discount=0.95)
        if ok and res.indexable:
            np.testing.assert_allclose(res.indices, ref, atol=1e-6, rtol=0)
            compared += 1
    assert compared >= 1


@pytest.mark.parametrize("h", [1, 2, 3, 4, 5, 6])
def test_exact_matches_markovianbandit_on_history_arms(h, markovianbandit):
    rng = np.random.default_rng(100 + h)
    compared = 0
    for _ in range(6):
        P, R = history_arm(rng, h)
        ref, ok = oracle(markovianbandit, P, R, 0.9)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NonIndexableWarning)
            res = whittle_index(P, R, discount=0.9)
        if ok and res.indexable:
            np.testing.assert_allclose(res.indices, ref, atol=1e-6, rtol=0)
            compared += 1
    assert compared >= 1


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_exact_matches_bisection_value_iteration(n):
    rng = np.random.default_rng(7 * n)
    P = np.stack([random_arm(rng, n)[0] for _ in range(5)])
    R = rng.random((5, n))
    exact = whittle_index(P, R, discount=0.9)
    bis = whittle_index(P, R, discount=0.9, solver="bisection", tol=1e-9)
    both = exact.indexable & bis.indexable
    assert both.sum() >= 3
    np.testing.assert_allclose(exact.indices[both], bis.indices[both], atol=1e-6)


def test_batch_equals_single_and_two_state_closed_form():
    rng = np.random.default_rng(0)
    P = rng.dirichlet(np.ones(2), size=(50, 2, 2))
    R = np.tile([0.0, 1.0], (50, 1))
    batch = whittle_index(P, R, discount=0.8)
    for i in range(0, 50, 7):
        single = whittle_index(P[i], R[i], discount=0.8)
        np.testing.assert_array_equal(batch.indices[i], single.indices)
    # a passive and an active chain that are the same: no reason to act, index 0 everywhere
    same = np.stack([np.eye(2) * 0.5 + 0.25] * 2)
    np.testing.assert_allclose(whittle_index(same, [0.0, 1.0]).indices, [0.0, 0.0], atol=1e-12)


def test_non_indexable_arm_is_flagged():
    # search random 3-state arms for one the sweep flags; check the flag with a brute grid
    rng = np.random.default_rng(3)
    found = 0
    for _ in range(3000):
        P = rng.dirichlet(np.ones(3) * 0.2, size=(2, 3))
        R = rng.random(3)
        with warnings.catch_warnings():
            warnings.simplefilter("error", NonIndexableWarning)
            try:
                whittle_index(P, R, discount=0.99)
            except NonIndexableWarning:
                found += 1
                assert not passive_sets_nested(P, R, 0.99)
                if found == 2:
                    break
    assert found >= 1


def passive_sets_nested(P, R, gamma, grid=2001):
    """Brute force: on a grid of subsidies, does the optimal passive set only ever grow?

    Each subsidy's MDP is solved exactly by policy iteration (linear solves).
    """
    n = len(R)
    span = R.max() - R.min()
    prev = np.zeros(n, dtype=bool)
    for m in np.linspace(-span / (1 - gamma) - 1, span / (1 - gamma) + 1, grid):
        passive = np.zeros(n, dtype=bool)
        for _ in range(50):
            Ppi = np.where(passive[:, None], P[0], P[1])
            V = np.linalg.solve(np.eye(n) - gamma * Ppi, R + m * passive)
            adv = m + gamma * (P[0] - P[1]) @ V
            new = adv > 1e-12
            if np.array_equal(new, passive):
                break
            passive = new
        if (prev & ~passive).any():
            return False
        prev = passive
    return True


@pytest.mark.parametrize(
    ("P", "R", "kw", "match"),
    [
        (np.ones((2, 2, 3)), [0, 1], {}, r"P must have shape \(2, n, n\)"),
        (np.full((2, 2, 2), 0.6), [0, 1], {}, "rows of P must sum to 1: arm 0, action 0, state 0"),
        (np.stack([np.eye(2)] * 2), [0, 1, 2], {}, r"R must have shape \(2,\)"),
        (np.stack([np.eye(2)] * 2), [0, 1], {"discount": 1.0}, r"discount must be in \[0, 1\)"),
        (np.stack([np.eye(2)] * 2), [0, 1], {"discount": -0.1}, r"discount must be in \[0, 1\)"),
        (np.stack([np.eye(2)] * 2), [0, 1], {"solver": "vi"}, "solver must be 'exact' or"),
        (np.stack([[[1.5, -0.5], [0, 1]]] * 2), [0, 1], {}, "negative transition"),
    ],
)
def test_bad_input(P, R, kw, match):
    with pytest.raises(ValueError, match=match):
        whittle_index(P, R, **kw)


@pytest.mark.parametrize("method", ["exact", "bisection"])
def test_parallel_batch_equals_serial_and_small_work_stays_serial(method, monkeypatch):
    from policy.core import whittle as wh

    rng = np.random.default_rng(11)
    P = np.stack([random_arm(rng, 3)[0] for _ in range(12)])
    R = rng.random((12, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonIndexableWarning)
        serial = whittle_index(P, R, discount=0.9, solver=method, tol=1e-8)

        def refuse(*args):
            raise AssertionError("the arms were run on several threads")

        # one arm, and a small batch: never on several threads, whatever the thread count
        monkeypatch.setattr(wh, "in_parts", refuse)
        whittle_index(P[0], R[0], discount=0.9, solver=method, tol=1e-8)
        whittle_index(P, R, discount=0.9, solver=method, tol=1e-8)
        monkeypatch.undo()
        monkeypatch.setattr(wh, "PARALLEL_MIN_WORK", 0)
        monkeypatch.setattr(wh, "n_threads", lambda: 2)
        called = []
        real = wh.in_parts
        monkeypatch.setattr(wh, "in_parts",
                            lambda n, run: called.append(n) or real(n, run, threads=2,
                                                                    parts_per_thread=3))
        par = whittle_index(P, R, discount=0.9, solver=method, tol=1e-8)
    assert called == [12]
    np.testing.assert_array_equal(serial.indices, par.indices)
    np.testing.assert_array_equal(serial.indexable, par.indexable)


def test_summary_and_frame():
    rng = np.random.default_rng(3)
    arms = [random_arm(rng, 3) for _ in range(2)]
    res = whittle_index(np.stack([P for P, _ in arms]), np.stack([R for _, R in arms]))
    frame = res.to_frame()
    assert frame.columns.tolist() == ["arm", "state", "index", "indexable"]
    assert len(frame) == 6
    np.testing.assert_array_equal(frame["index"], res.indices.ravel())
    np.testing.assert_array_equal(frame["indexable"], np.repeat(res.indexable, 3))
    assert frame.loc[4, "arm"] == 1 and frame.loc[4, "state"] == 1
    text = res.summary()
    assert text.splitlines()[0] == "Whittle indices (solver exact, discount 0.95): 2 arms, 3 states"
    for value in res.indices.ravel():
        assert f"{value:.6f}".rstrip("0") in text
    one = whittle_index(*arms[0])
    assert one.to_frame()["arm"].tolist() == [0, 0, 0]
    assert "1 arms, 3 states" in one.summary()
