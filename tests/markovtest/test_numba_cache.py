"""Compiled kernels are cached per user, never inside the installed package."""

import importlib
import os
from pathlib import Path

import numba
import pytest
from numba.core import config
from numba.core.dispatcher import Dispatcher

from markovtest import jit as _numba
from markovtest.jit import cache_dir, njit

ROOT = Path(__file__).parents[2]
KERNEL_FILES = sorted(p for pkg in ("markovtest", "forecast", "policy")
                      for p in (ROOT / pkg).rglob("_*_kernels.py"))


def test_every_kernel_module_is_found():
    assert {p.stem for p in KERNEL_FILES} >= {"_count_kernels", "_whittle_kernels"}


def _dotted(path):
    return ".".join(path.relative_to(ROOT).with_suffix("").parts)


@pytest.mark.parametrize("path", KERNEL_FILES, ids=_dotted)
def test_kernels_cache_outside_the_package(path):
    text = path.read_text()
    assert "from numba import njit" not in text and "numba.njit" not in text, (
        f"{path.name}: import njit from markovtest.jit (per-user cache), not from numba")
    mod = importlib.import_module(_dotted(path))
    kernels = [v for v in vars(mod).values() if isinstance(v, Dispatcher)]
    assert kernels
    package = os.path.dirname(os.path.abspath(mod.__file__))
    for k in kernels:
        where = os.path.abspath(k._cache.cache_path)
        assert where.startswith(os.path.abspath(cache_dir())), (k, where)
        assert not where.startswith(package), (k, where)


def test_cache_dir_follows_the_user_setting(monkeypatch, tmp_path):
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "mine"))
    assert cache_dir() == str(tmp_path / "mine")
    monkeypatch.setattr(config, "CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setattr(_numba.sys, "platform", "linux")
    assert os.path.dirname(cache_dir()) == str(tmp_path / "xdg" / "tari" / "numba")

    def f(x):
        return x + 1

    k = njit(cache=True)(f)
    assert k(1) == 2 and k._cache.cache_path.startswith(str(tmp_path / "xdg"))
    assert config.CACHE_DIR == ""          # numba's setting is left as it was


def test_unwritable_cache_dir_compiles_without_a_cache(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setattr(config, "CACHE_DIR", str(blocker / "sub"))   # under a file

    def f(x):
        return x * 3

    k = njit(f, cache=True, nogil=True)
    assert k(2) == 6
    assert type(k._cache).__name__ == "NullCache"
    assert njit(nogil=True)(f)(1) == 3 and isinstance(numba.njit(f), Dispatcher)


def test_two_signatures_saved_from_one_index_view_keep_their_own_files(tmp_path):
    # two processes that read the kernel's index before either wrote it: numba's own
    # numbering gives both data files the same name (so the index could name, for one
    # signature, the other's code); a name from the key cannot collide
    from numba.core.caching import IndexDataCacheFile

    names = {}
    for cls in (IndexDataCacheFile, _numba._KeyedCacheFile):
        folder = tmp_path / cls.__name__
        folder.mkdir()
        saved = []
        for key, data in ((("int64[:]",), b"code for int64[:]"),
                          (("float64[:, :]",), b"code for float64[:, :]")):
            f = cls(str(folder), "kernel-1.py311", 123.0)
            f._load_index = lambda: {}          # the view both processes read: empty
            f._save_data = lambda name, d, f=f, s=saved: (s.append(name),
                                                           type(f)._save_data(f, name, d))
            f.save(key, data)
        names[cls] = saved
    assert names[IndexDataCacheFile][0] == names[IndexDataCacheFile][1]   # numba: one file
    a, b = names[_numba._KeyedCacheFile]
    assert a != b
    reader = _numba._KeyedCacheFile(str(tmp_path / "_KeyedCacheFile"), "kernel-1.py311",
                                    123.0)
    for key in reader._load_index():
        assert reader.load(key) == f"code for {key[0]}".encode()
    assert reader.load(("int64[:]",)) in (None, b"code for int64[:]")  # lost, not mixed


KERNEL = '''
import numpy as np
from markovtest.jit import njit


@njit(cache=True)
def total(x):
    return x.sum()
'''

CALLS = '''
import sys, numpy as np
sys.path.insert(0, sys.argv[1])
from mixed_kernel import total
print(total(np.arange(3)), total(np.ones((2, 2))), len(total.signatures))
'''


def test_a_cache_whose_index_names_the_wrong_code_is_compiled_again(tmp_path):
    import pickle
    import subprocess
    import sys

    (tmp_path / "mixed_kernel.py").write_text(KERNEL)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    run = [sys.executable, "-c", CALLS, str(tmp_path)]
    first = subprocess.run(run, env=env, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    assert first.stdout.split() == ["3", "4.0", "2"]
    # the mix-up numba's numbering can leave: each signature's entry names the other's file
    index = next((tmp_path / "cache").rglob("mixed_kernel.total-*.nbi"))
    with open(index, "rb") as fh:
        version = pickle.load(fh)
        stamp, overloads = pickle.loads(fh.read())
    (k1, n1), (k2, n2) = overloads.items()
    with open(index, "wb") as fh:
        pickle.dump(version, fh, protocol=-1)
        fh.write(pickle.dumps((stamp, {k1: n2, k2: n1}), protocol=-1))
    again = subprocess.run(run, env=env, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr     # numba alone: "can't unbox array"
    assert again.stdout.split() == ["3", "4.0", "2"]
