"""The one way this toolkit runs a kernel on several threads: parts handed out as threads free up.

A kernel compiled with ``nogil=True`` runs on Python threads in parallel. :func:`in_parts`
cuts a batch of independent rows into parts and lets the calling thread and the helpers of
one shared pool take the next part whenever they finish one, so a thread slowed by other
work on the machine (a shared server, the other blocks of ``tari rank``) does fewer parts
instead of holding everything up.

It replaces numba's ``parallel=True`` loops, which split the rows into one equal share per
thread fixed in advance, and whose ``workqueue`` threading layer (the one numba falls back
to without TBB or OpenMP) aborts the whole process when two Python threads run parallel
kernels at once ("Concurrent access has been detected"). The calling thread always works
on the parts itself, so a call from inside the pool, or from many threads at once, never
waits for a helper that has not started.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor, wait

__all__ = ["in_parts", "n_threads"]

_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def n_threads() -> int:
    """Threads a kernel may use: numba's setting (``NUMBA_NUM_THREADS``,
    :func:`numba.set_num_threads`), at most the cores this process may run on.

    Returns
    -------
    int

    Examples
    --------
    >>> from markovtest.threads import n_threads
    >>> n_threads() >= 1
    True
    """
    import numba

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)
    return max(1, min(int(numba.get_num_threads()), cores))


def _pool() -> ThreadPoolExecutor:
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max_workers=max(1, (os.cpu_count() or 1) - 1),
                                       thread_name_prefix="tari-kernel")
        return _POOL


def in_parts(n: int, run: Callable[[int, int], None], threads: int | None = None,
             parts_per_thread: int = 8, max_rows: int | None = None) -> None:
    """Call ``run(lo, hi)`` on every part of a partition of ``range(n)``, on several threads.

    The parts are contiguous, in order, of near-equal size (``n // parts`` or one more
    row), ``parts_per_thread`` per thread, handed out one at a time to the calling thread
    and ``threads - 1`` helpers of a shared pool as each becomes free. ``run`` must write
    only its own rows' outputs (the parts run at the same time); the result then does not
    depend on the threads.

    Parameters
    ----------
    n : int
        Rows.
    run : callable
        ``run(lo, hi)`` computes rows ``lo .. hi - 1`` (a ``nogil`` kernel on slices).
    threads : int, optional
        Threads to use, the calling one included (default :func:`n_threads`). With one
        thread the parts run one after the other on the calling thread: one part,
        ``run(0, n)``, unless ``max_rows`` asks for more.
    parts_per_thread : int, default=8
        Parts per thread: more balance a busy machine better, fewer cost fewer calls.
    max_rows : int, optional
        Rows a part holds at most (more parts where ``n`` is large), on one thread too: for
        a kernel whose working memory grows with its rows and is faster while it stays in
        the processor's cache.

    Raises
    ------
    Exception
        The first error a part raised, once every part that started has ended (no part
        starts after an error).

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest.threads import in_parts
    >>> out = np.zeros(10)
    >>> def square(lo, hi):
    ...     out[lo:hi] = np.arange(lo, hi) ** 2
    >>> in_parts(10, square, threads=2, parts_per_thread=2)
    >>> out.astype(int).tolist()
    [0, 1, 4, 9, 16, 25, 36, 49, 64, 81]
    """
    threads = n_threads() if threads is None else max(1, int(threads))
    if n <= 0:
        return
    n_parts = 1 if threads == 1 else threads * max(1, int(parts_per_thread))
    if max_rows is not None:
        n_parts = max(n_parts, -(-n // max(1, int(max_rows))))
    n_parts = min(n, n_parts)
    if threads == 1 or n_parts == 1:
        for p in range(n_parts):     # one after the other, on the calling thread
            run(p * n // n_parts, (p + 1) * n // n_parts)
        return
    lock = threading.Lock()
    taken = [0]
    errors: list[BaseException] = []

    def work() -> None:
        while True:
            with lock:
                p = taken[0]
                if p >= n_parts or errors:
                    return
                taken[0] = p + 1
            try:
                run(p * n // n_parts, (p + 1) * n // n_parts)
            except BaseException as exc:
                with lock:
                    errors.append(exc)
                return

    helpers: list[Future[None]] = [_pool().submit(work) for _ in range(threads - 1)]
    try:
        work()
    finally:
        for f in helpers:
            f.cancel()          # not started: the parts were all taken by then
        wait([f for f in helpers if not f.cancelled()])
    if errors:
        raise errors[0]
