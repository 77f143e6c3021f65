"""numba dispatches a kernel on each argument's type, also deep inside a long tuple.

The kNN kernels take a fitted search structure as one tuple of 25 arrays and numbers
(``KNNRegressor._model``). numba before 0.61 lost the first 40 bytes of the type
fingerprint of any argument whose fingerprint was longer (numba pull request 9119, issue
9097): two such tuples that differ there, a filter row in float32 in one and in float64 in
the other, dispatched to one compiled overload, and the call failed with "can't unbox array
from PyObject into native value" (or, where the item sizes agreed, ran the other overload's
code on the array). numba's floor is 0.61 for this (``tests/test_floors.py``).
"""

import numpy as np
import pytest

from forecast.regressors import FLOAT32_FILTER_MAX, KNNRegressor
from markovtest.jit import njit


def _tuples():
    a32, a64 = np.zeros((2, 3), dtype=np.float32), np.zeros((2, 3))
    rest = tuple(np.zeros(4) for _ in range(22)) + (1.0,)
    return (a64, a64, a32) + rest, (a64, a64, a64) + rest


def test_a_long_tuples_fingerprint_keeps_its_first_items():
    # numba's private C function; the dispatch test below checks the behaviour it serves
    compute_fingerprint = getattr(pytest.importorskip("numba._dispatcher"),
                                  "compute_fingerprint", None)
    if compute_fingerprint is None:
        pytest.skip("this numba has no numba._dispatcher.compute_fingerprint")
    t32, t64 = _tuples()
    assert len(compute_fingerprint(t32)) > 40        # past numba's 40-byte static buffer
    assert compute_fingerprint(t32) != compute_fingerprint(t64)
    head = compute_fingerprint(t32[:3])              # the same items, a short fingerprint
    assert compute_fingerprint(t32).startswith(head[:-1])   # all but its closing byte


@njit
def _third_itemsize(t):  # pragma: no cover - jitted
    return t[2].itemsize


def test_a_kernel_dispatches_on_a_long_tuples_early_dtype():
    t32, t64 = _tuples()
    assert [_third_itemsize(t) for t in (t32, t64, t32, t64)] == [4, 8, 4, 8]
    assert len(_third_itemsize.overloads) == 2


def test_knn_queries_of_float32_and_float64_filters_alternate():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(60, 3))
    small = KNNRegressor(n_neighbors=3).fit(X, X[:, 0])
    large = KNNRegressor(n_neighbors=3).fit(X * (4 * FLOAT32_FILTER_MAX), X[:, 0])
    assert small.tree_rows_.dtype == np.float32 and large.tree_rows_.dtype == np.float64
    for _ in range(3):
        for model, scale in ((small, 1.0), (large, 4 * FLOAT32_FILTER_MAX)):
            for q in (X[:1], X[:7]):          # one row (the serial path) and several
                dist, ind = model.kneighbors(q * scale)
                assert (ind[:, 0] == np.arange(len(q))).all()
