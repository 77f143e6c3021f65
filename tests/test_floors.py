"""The oldest versions setup.cfg admits are the ones CI tests.

CI's oldest-versions run installs ``.ci/oldest.txt``: each floor of ``install_requires``
pinned exactly, so a floor is a version the suite has passed on, not a guess. (scipy's
floor is 1.11.1: pip skips 1.11.0, which was yanked.) numba's floor is 0.61, the first
release that dispatches on a long tuple's early items (``tests/markovtest/test_numba_dispatch.py``).
"""

import configparser
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).parents[1]


def _version(req, operator):
    found = [Version(s.version) for s in req.specifier if s.operator == operator]
    assert len(found) == 1, f"{req}: one {operator} version expected"
    return found[0]


def _floors():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    reqs = [Requirement(r) for r in cfg["options"]["install_requires"].split()]
    pins = {}
    for line in (ROOT / ".ci" / "oldest.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            r = Requirement(line)
            pins[r.name] = _version(r, "==")
    return {r.name: _version(r, ">=") for r in reqs}, pins


def test_ci_tests_every_floor_and_numba_from_the_first_release_with_the_fix():
    floors, pins = _floors()
    for name, floor in floors.items():      # the oldest-versions run pins each floor itself
        assert pins.get(name) == floor, (name, floor, pins.get(name))
    assert floors["numba"] >= Version("0.61")
