"""``markovtest.jit.inner``: helpers with and without reference counting, inlined or not.

That the kNN rollout's loop counts no references is read from its compiled code in
``tests/forecast/test_rollout_kernels.py`` (numba's pruning of a small helper's counts, or
LLVM's inlining of it, varies with numba's version, so a toy helper proves little)."""

import re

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


@inner(refcounts=False, inline=True)
def _inlined_add(out, a):
    for i in range(out.shape[0]):
        out[i] += a[i]


@inner(refcounts=False)
def _uncounted_alloc(n):
    return np.zeros(n).sum()


@inner(refcounts=False)
def _uncounted_view(a):
    return a[1:]


def _functions(dispatcher):
    """The functions of a compiled kernel's module, and those that increment a reference
    count."""
    ir = dispatcher.overloads[dispatcher.signatures[0]].library.get_llvm_str()
    defined, counting, name = set(), set(), None
    for line in ir.splitlines():
        found = re.match(r"define [^@]*@(\S+?)\(", line)
        if found:
            name = found.group(1)
            defined.add(name)
        elif name and re.search(r"call \w+ @NRT_incref", line):
            counting.add(name)
    return defined, counting


def test_both_kinds_compute_the_same_and_run_as_python():
    caller = numba.njit(lambda out, a: _counted(out, a))
    out = np.zeros(3)
    caller(out, np.arange(3.0))
    np.testing.assert_array_equal(out, [0.0, 2.0, 4.0])
    plain = np.zeros(3)
    _uncounted_add(plain, np.ones(3))       # Python calling a helper runs it as Python
    np.testing.assert_array_equal(plain, np.ones(3))


def test_an_inlined_helper_is_no_function_of_its_own():
    caller = numba.njit(lambda out, a: _inlined_add(out, a))
    out = np.zeros(2)
    caller(out, np.ones(2))
    np.testing.assert_array_equal(out, [1.0, 1.0])
    defined, counting = _functions(caller)
    assert not any("_inlined_add" in f for f in defined)
    assert not counting - {f for f in defined if "lambda" in f or "cpython" in f}


@pytest.mark.parametrize("helper, arg", [(_uncounted_alloc, 3), (_uncounted_view, np.ones(3))])
def test_numba_refuses_an_uncounted_helper_that_allocates_or_returns_a_view(helper, arg):
    caller = numba.njit(lambda x: helper(x))
    with pytest.raises(numba.core.errors.TypingError):
        caller(arg)
