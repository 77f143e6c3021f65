"""Sphinx configuration of the tari documentation."""

from __future__ import annotations

import os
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
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]
sphinx_gallery_conf = {
    "examples_dirs": "tutorials",
    "gallery_dirs": "auto_tutorials",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "reset_modules": ("matplotlib",),
}
# No MathJax (it loads from a CDN): the few formulas are plain text, so the site reads
# offline. No intersphinx either: CI has no route to other sites' inventories.
autosummary_generate = True
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
templates_path = ["_templates"]
exclude_patterns = ["_build", "_generated", "scripts", "tutorials/README.rst"]
html_theme = "pydata_sphinx_theme"
html_title = "tari"
html_static_path = ["_static"]
html_css_files = ["custom.css"]
html_sidebars = {"**": ["sidebar-nav-bs"], "index": []}  # the section's pages
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "header_links_before_dropdown": 4,
    "navbar_align": "left",
    "secondary_sidebar_items": ["page-toc"],
}
html_show_sourcelink = False
# Every reference must resolve (`sphinx-build -n`). Without intersphinx (offline), names of
# other projects' types in numpydoc type fields cannot; they are the only ones let through.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:(class|obj|exc)", r"(numpy|np|pandas|pd|matplotlib|sklearn|scipy|statsmodels|"
     r"distributed|dask|joblib|pathlib|os|collections|typing)(\..*)?"),
    (r"py:(class|obj)", r"(array-like|array_like|path-like|optional|default.*|callable|"
     r"estimator|scikit-learn regressor|scikit-learn estimator|sequence|iterable|mapping|"
     r"tuple of .*|list of .*|dict of .*|sequence of .*|int|float|str|bool|dict|list|"
     r"tuple|None|object|type|shape .*|of .*|or .*)"),
]
linkcheck_ignore = [r"https?://.*"]  # offline: the link check covers the site's own links


def _generate(app) -> None:  # noqa: ANN001 - sphinx hook
    """Run the scripts whose output the user guide shows: every number is from this build."""
    if os.environ.get("TARI_DOCS_REUSE") == "1" and (HERE / "_generated" / "real_fit.txt").exists():
        return  # local iteration on the pages' layout only; CI always regenerates
    for script in ("markov_heartsteps.py", "covariates_mtd.py", "chain_uncertainty.py",
                   "stationarity_fit.py", "forecast_experiments.py", "scheduling.py",
                   "real_data.py", "own_data.py", "tuning.py", "repeat_calls_real.py"):
        runpy.run_path(str(HERE / "scripts" / script), run_name="docs")["main"](
            HERE / "_generated"
        )


def setup(app) -> None:  # noqa: ANN001 - sphinx hook
    app.connect("builder-inited", _generate)
