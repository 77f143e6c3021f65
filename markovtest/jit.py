"""The one way this toolkit's kernels are compiled: numba's ``njit``, cached per user.

numba's ``cache=True`` writes compiled kernels beside their source (``__pycache__`` of the
installed package) when that folder is writable. Those files are not in the package's
record, so ``pip uninstall`` leaves the folder behind, and a leftover
``site-packages/markovtest/`` holding only them shadows a later editable install as a
namespace package (``ImportError: cannot import name 'Panel' from 'markovtest'``).

So every ``_*_kernels.py`` module imports :func:`njit` from here instead of from numba: the
same decorator, with the cache in a per-user cache directory (``NUMBA_CACHE_DIR`` if the
user set one; otherwise ``$XDG_CACHE_HOME/tari/numba``, ``~/.cache/tari/numba``, or the
platform's equivalent). numba keys each cached kernel by the full path of its source file
and checks its time stamp, so a regular and an editable install never share entries, and a
reinstall (which rewrites every file) recompiles every kernel; only a kernel's own file is
checked, so a developer who edits a helper in another file clears the cache (DEVELOPERS.md).
Compiling every kernel the demo uses takes about 14 s (numba's compile events), which the
cache saves on every later run; if no cache folder can be written, kernels are compiled
without a cache rather than into the package.
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable
from typing import Any

import numba
from numba.core import config as _config
from numba.core.caching import IndexDataCacheFile
from numba.extending import register_jitable

config: Any = _config   # numba's settings (CACHE_DIR is NUMBA_CACHE_DIR)

__all__ = ["cache_dir", "inner", "njit"]


def cache_dir() -> str:
    """The folder compiled kernels are cached in (it need not exist yet).

    Returns
    -------
    str
        ``NUMBA_CACHE_DIR`` if set, else ``tari/numba/numba-X-numpy-Y`` under the per-user
        cache folder: one folder per numba and numpy version, because a kernel compiled
        against one numpy must not be loaded by another (two venvs share the user's cache).

    Examples
    --------
    >>> import os
    >>> from markovtest.jit import cache_dir
    >>> import numba, numpy
    >>> (cache_dir() == os.environ.get("NUMBA_CACHE_DIR")
    ...  or cache_dir().endswith(f"numba-{numba.__version__}-numpy-{numpy.__version__}"))
    True
    """
    if config.CACHE_DIR:
        return str(config.CACHE_DIR)
    home = os.path.expanduser("~")
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or os.path.join(home, "AppData", "Local")
    elif sys.platform == "darwin":
        base = os.path.join(home, "Library", "Caches")
    else:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(home, ".cache")
    import numba
    import numpy

    return os.path.join(base, "tari", "numba",
                        f"numba-{numba.__version__}-numpy-{numpy.__version__}")


def _writable(folder: str) -> bool:
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK | os.X_OK)


def njit(func: Callable[..., Any] | None = None, **options: Any) -> Any:
    """:func:`numba.njit` with ``cache=True`` caching in :func:`cache_dir`, never the package.

    Used as numba's: ``jit = njit(cache=True, nogil=True)`` then ``@jit``, or ``@njit(...)``.

    Parameters
    ----------
    func : callable, optional
        The function to compile; without it, a decorator is returned.
    **options
        numba's options.

    Returns
    -------
    numba dispatcher, or a decorator making one

    Examples
    --------
    >>> from markovtest.jit import cache_dir
    >>> from markovtest._count_kernels import window_cells   # made by ``@jit``
    >>> window_cells._cache.cache_path.startswith(cache_dir())
    True
    """
    if func is None:
        return lambda f: njit(f, **options)
    if not options.get("cache"):
        return numba.njit(**options)(func)
    folder = cache_dir()
    if not _writable(folder):
        return numba.njit(**{**options, "cache": False})(func)
    # numba picks a kernel's cache folder when the dispatcher is made; NUMBA_CACHE_DIR's
    # setting is read then, so it is set for that moment only (other numba code is untouched)
    before = config.CACHE_DIR
    config.CACHE_DIR = folder
    try:
        return _safe_cache(numba.njit(**options)(func))
    finally:
        config.CACHE_DIR = before


def _digest(key: Any) -> str:
    return hashlib.sha256(repr(key).encode()).hexdigest()[:20]


class _KeyedCacheFile(IndexDataCacheFile):
    """numba's index and data files, each data file named by its own key.

    numba numbers a kernel's data files 1, 2, ... by the first number its index does not
    hold; two processes compiling two signatures of one kernel at once (pytest-xdist, Dask
    workers, ``n_jobs``) read the same index, take the same number, and the index can end
    up naming, for one signature, the file holding the other's code: the kernel then fails
    with "can't unbox array from PyObject into native value" in every later process. Here
    a data file's name is a digest of its key (signature, target, bytecode), so two
    signatures never share a file, and the index is read again just before it is written
    (an entry another process lost is compiled again, never mixed up)."""

    def save(self, key: Any, data: Any) -> None:
        name = f"{self._index_name[:-len('.nbi')]}.{_digest(key)}.nbc"
        self._save_data(name, data)
        overloads = self._load_index()
        if overloads.get(key) != name:
            overloads[key] = name
            self._save_index(overloads)


def _safe_cache(dispatcher: Any) -> Any:
    """The dispatcher with :class:`_KeyedCacheFile` for its cache, and a loaded kernel kept
    only when it was compiled for the signature asked for (a cache written by numba's own
    numbering may hold a mix-up; such an entry is compiled again)."""
    cache = getattr(dispatcher, "_cache", None)
    if cache is None or not isinstance(getattr(cache, "_cache_file", None),
                                       IndexDataCacheFile):
        return dispatcher      # another numba's layout: its own cache, unchanged
    cache._cache_file.__class__ = _KeyedCacheFile
    load = cache.load_overload

    def load_overload(sig: Any, target_context: Any) -> Any:
        cres = load(sig, target_context)
        wanted = tuple(sig.args) if hasattr(sig, "args") else tuple(sig)
        if cres is not None and tuple(cres.signature.args) != wanted:
            return None
        return cres

    cache.load_overload = load_overload
    return dispatcher


def inner(func: Callable[..., Any] | None = None, *, refcounts: bool = True) -> Any:
    """A kernel's helper, compiled only into the kernels that call it (numba's
    :func:`~numba.extending.register_jitable`).

    numba compiles every ``njit`` function with a CPython and a C entry point, whether or not
    it is ever called from Python; for the helpers of the kNN kernels (which pass a tuple of
    25 arrays) those entry points took about a third of the first run's compiling. A helper
    made by ``inner`` has neither: jitted code calls it, and Python calling it runs the plain
    Python function (tests call a helper through a jitted caller, to test compiled code).

    numba counts references to arrays: a helper that calls another increments the count of
    each array it is passed when it starts and decrements it when it returns (numba prunes
    such pairs only where no call in between could release a reference), two atomic
    instructions an array a call, which stall the processor. The kNN search's helpers, one
    call a leaf with 11 arrays, spent a fifth of a TARI rollout's time in them. With
    ``refcounts=False`` a helper is compiled without reference counting (numba's
    ``_nrt=False``), right for a helper that only reads and writes arrays its caller holds
    for the whole call; numba refuses to compile such a helper if it allocates an array or
    returns a view (``TypingError``), so nothing it does can free an array early, and its
    callers need not count around it either.

    Parameters
    ----------
    func : callable, optional
        The helper; without it, a decorator is returned (``@inner(refcounts=False)``).
    refcounts : bool, default=True
        Whether the helper counts references to its arrays (it must, to allocate one).

    Returns
    -------
    callable
        ``func`` itself, registered for jitted callers.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest.jit import inner, njit
    >>> @inner
    ... def twice(x):
    ...     return 2 * x
    >>> @inner(refcounts=False)
    ... def add_into(out, a):
    ...     for i in range(out.shape[0]):
    ...         out[i] += a[i]
    >>> @njit
    ... def caller(a):
    ...     out = np.zeros_like(a)
    ...     add_into(out, a)
    ...     return twice(out[0])
    >>> caller(np.array([1.5])), twice(3)
    (3.0, 6)
    """
    if func is None:
        return lambda f: inner(f, refcounts=refcounts)
    if refcounts:
        return register_jitable(func)
    return register_jitable(_nrt=False)(func)
