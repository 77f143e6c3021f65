"""The one random_state rule (markovtest.seeds): every public callable of the three packages
that takes ``random_state`` defaults to 0, and takes an int, a Generator or None."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import numpy as np
import pytest

import forecast
import markovtest
import policy
from markovtest.seeds import as_generator, as_seed


def public_callables():
    seen = {}
    for pkg in (markovtest, forecast, policy):
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            if any(part.startswith("_") for part in info.name.split(".")) or \
                    info.name.endswith(("__main__", ".cli", ".seeds")):
                continue
            mod = importlib.import_module(info.name)
            for name in getattr(mod, "__all__", []):
                obj = getattr(mod, name)
                target = obj.__init__ if inspect.isclass(obj) else obj
                if callable(target) and "random_state" in _params(target):
                    seen[f"{obj.__module__}.{name}"] = target
    return seen


def _params(fn):
    try:
        return inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return {}


CALLABLES = public_callables()


def test_the_rule_is_found_in_each_package():
    assert {name.split(".")[0] for name in CALLABLES} == {"markovtest", "forecast", "policy"}
    assert len(CALLABLES) >= 20


@pytest.mark.parametrize("name", sorted(CALLABLES))
def test_every_random_state_defaults_to_0(name):
    assert _params(CALLABLES[name])["random_state"].default == 0, name


def test_seeds_and_generators():
    assert as_seed(5) == 5
    rng = np.random.default_rng(3)
    assert as_generator(rng) is rng
    a, b = as_seed(np.random.default_rng(3)), as_seed(np.random.default_rng(3))
    assert a == b and a != as_seed(np.random.default_rng(4))
    assert as_generator(7).random() == np.random.default_rng(7).random()
    assert isinstance(as_seed(None), int)
    for bad in (-1, 2.5, True, "0"):
        with pytest.raises(TypeError, match="random_state must be a non-negative integer"):
            as_seed(bad)
