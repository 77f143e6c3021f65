"""The house rules import-linter cannot state: no package imports another's private names.

The layers themselves (policy -> forecast -> markovtest, and the rooms of policy) are
import-linter contracts in pyproject.toml, checked by ``lint-imports`` in .ci/run.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("markovtest", "forecast", "policy")


def private_imports(source: str, package: str, label: str) -> list[str]:
    """``from other.module import name`` where ``module`` or ``name`` is private (``_x``)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.ImportFrom) or node.level or not node.module:
            continue
        top, *rest = node.module.split(".")
        if top not in PACKAGES or top == package:
            continue
        if any(part.startswith("_") for part in rest):
            found.append(f"{label}:{node.lineno}: {node.module}")
        found += [f"{label}:{node.lineno}: {node.module}.{a.name}"
                  for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    return found


def test_the_checker_finds_private_modules_and_names():
    source = ("from forecast.rollout import _window_rows\nfrom markovtest._typing import A\n"
              "from .rollout import _own\nfrom policy.core import _whittle_kernels\n"
              "from forecast import rollout\n")
    assert private_imports(source, "policy", "x.py") == [
        "x.py:1: forecast.rollout._window_rows", "x.py:2: markovtest._typing"]


@pytest.mark.parametrize("package", PACKAGES)
def test_no_package_imports_another_packages_private_names(package):
    bad = [hit for path in sorted((ROOT / package).rglob("*.py"))
           for hit in private_imports(path.read_text(), package, str(path.relative_to(ROOT)))]
    assert not bad, "private names of another package imported:\n" + "\n".join(bad)
