"""markovtest.threads.in_parts: every row once, parts at the same time, errors, nesting."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from markovtest.threads import in_parts, n_threads


@pytest.mark.parametrize("n", [0, 1, 2, 7, 100])
@pytest.mark.parametrize("threads", [1, 2, 3])
@pytest.mark.parametrize("per", [1, 3, 8])
def test_parts_tile_the_rows(n, threads, per):
    seen, lock = [], threading.Lock()

    def run(lo, hi):
        with lock:
            seen.append((lo, hi))

    in_parts(n, run, threads=threads, parts_per_thread=per)
    seen.sort()
    if n == 0:
        assert seen == []
        return
    assert seen[0][0] == 0 and seen[-1][1] == n
    # contiguous, no overlap
    assert all(a[1] == b[0] for a, b in zip(seen[:-1], seen[1:], strict=True))
    sizes = [hi - lo for lo, hi in seen]
    assert min(sizes) >= 1 and max(sizes) - min(sizes) <= 1
    expected = 1 if threads == 1 or n == 1 else min(n, threads * per)
    assert len(seen) == expected


def test_parts_run_at_the_same_time():
    # two parts can meet at a barrier only if two threads run them at once
    barrier = threading.Barrier(2, timeout=60)
    names = set()

    def run(lo, hi):
        names.add(threading.current_thread().name)
        barrier.wait()

    in_parts(2, run, threads=2, parts_per_thread=1)
    assert len(names) == 2


def test_an_error_stops_the_parts_and_is_raised():
    started = []

    def run(lo, hi):
        started.append(lo)
        if lo == 0:
            raise ValueError("part 0 failed")

    with pytest.raises(ValueError, match="part 0 failed"):
        in_parts(64, run, threads=2, parts_per_thread=32)
    assert len(started) < 64


def test_nested_and_concurrent_calls_finish_with_the_right_rows():
    # more callers than pool threads, each part itself calling in_parts: a caller never
    # waits for a helper that has not started, so nothing deadlocks
    out = np.zeros((6, 40))

    def outer(k):
        def row_part(lo, hi):
            def cell(a, b):
                out[k, lo + a:lo + b] = k * 100 + np.arange(lo + a, lo + b)
            in_parts(hi - lo, cell, threads=3, parts_per_thread=2)
        in_parts(40, row_part, threads=3, parts_per_thread=2)

    callers = [threading.Thread(target=outer, args=(k,)) for k in range(6)]
    for t in callers:
        t.start()
    for t in callers:
        t.join(timeout=120)
    assert not any(t.is_alive() for t in callers)
    np.testing.assert_array_equal(out, np.arange(6)[:, None] * 100 + np.arange(40))


def test_n_threads_follows_numba(monkeypatch):
    import numba

    assert 1 <= n_threads() <= numba.config.NUMBA_NUM_THREADS
    monkeypatch.setattr(numba, "get_num_threads", lambda: 1)
    assert n_threads() == 1


@pytest.mark.parametrize("threads", [1, 2])
def test_max_rows_bounds_every_part(threads):
    seen, lock = [], threading.Lock()
    caller = threading.current_thread().name
    names = set()

    def run(lo, hi):
        with lock:
            seen.append((lo, hi))
            names.add(threading.current_thread().name)

    in_parts(1000, run, threads=threads, parts_per_thread=2, max_rows=64)
    assert len(seen) == 16 and max(hi - lo for lo, hi in seen) <= 64
    assert sorted(seen)[0][0] == 0 and sorted(seen)[-1][1] == 1000
    if threads == 1:        # one after the other, in order, on the calling thread
        assert seen == sorted(seen) and names == {caller}
