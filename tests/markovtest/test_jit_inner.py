"""``markovtest.jit.inner``: helpers with and without reference counting.

That the kNN rollout's loop counts no references is read from its compiled code in
``tests/forecast/test_rollout_kernels.py`` (numba's pruning of a small helper's counts, or
LLVM's inlining of it, varies with numba's version, so a toy helper proves little)."""

import numba
import numpy as np
import pytest

from markovtest.jit import inner


@inner
def _counted(out, a):
    for i in range(out.shape[0]):
        out[i] += a[i]
    _uncounted_add(out, a)


@inner(refcounts=False)
def _uncounted_add(out, a):
    for i in range(out.shape[0]):
        out[i] += a[i]


@inner(refcounts=False)
def _uncounted_alloc(n):
    return np.zeros(n).sum()


@inner(refcounts=False)
def _uncounted_view(a):
    return a[1:]


def test_both_kinds_compute_the_same_and_run_as_python():
    caller = numba.njit(lambda out, a: _counted(out, a))
    out = np.zeros(3)
    caller(out, np.arange(3.0))
    np.testing.assert_array_equal(out, [0.0, 2.0, 4.0])
    plain = np.zeros(3)
    _uncounted_add(plain, np.ones(3))       # Python calling a helper runs it as Python
    np.testing.assert_array_equal(plain, np.ones(3))


@pytest.mark.parametrize("helper, arg", [(_uncounted_alloc, 3), (_uncounted_view, np.ones(3))])
def test_numba_refuses_an_uncounted_helper_that_allocates_or_returns_a_view(helper, arg):
    caller = numba.njit(lambda x: helper(x))
    with pytest.raises(numba.core.errors.TypingError):
        caller(arg)
