"""Sphinx configuration of the tari documentation."""

from __future__ import annotations

import runpy
from pathlib import Path

import markovtest

HERE = Path(__file__).parent

project = "tari"
author = "the tari developers"
copyright = "2026, the tari developers"
release = version = markovtest.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
]
# intersphinx is not used: the build runs offline (CI has no route to other sites' inventories)
autosummary_generate = True
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
templates_path = ["_templates"]
exclude_patterns = ["_build", "_generated", "scripts"]
html_theme = "pydata_sphinx_theme"
html_title = "tari"
html_static_path = ["_static"]
html_css_files = ["custom.css"]
html_sidebars = {"**": []}  # pages are short; the "on this page" column is enough
html_theme_options = {"navigation_depth": 2, "show_toc_level": 2}
nitpicky = False


def _generate(app) -> None:  # noqa: ANN001 - sphinx hook
    """Run the scripts whose output the user guide shows: every number is from this build."""
    for script in ("markov_heartsteps.py", "forecast_experiments.py", "scheduling.py"):
        runpy.run_path(str(HERE / "scripts" / script), run_name="docs")["main"](
            HERE / "_generated"
        )


def setup(app) -> None:  # noqa: ANN001 - sphinx hook
    app.connect("builder-inited", _generate)
