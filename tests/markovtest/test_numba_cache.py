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
