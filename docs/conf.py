"""Sphinx configuration of the tari documentation."""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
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


GENERATORS = ("forecast_experiments.py", "scheduling.py", "real_data.py", "tuning.py",
              "repeat_calls_real.py", "own_data.py", "markov_heartsteps.py",
              "covariates_mtd.py", "chain_uncertainty.py", "stationarity_fit.py")


def _run_generator(script: str) -> tuple[str, int, str]:
    """One generator in a process of its own: (script, exit status, the end of its stderr)."""
    code = ("import runpy, sys; from pathlib import Path; "
            "runpy.run_path(sys.argv[1], run_name='docs')['main'](Path(sys.argv[2]))")
    run = subprocess.run([sys.executable, "-c", code, str(HERE / "scripts" / script),
                          str(HERE / "_generated")], capture_output=True, text=True)
    return script, run.returncode, run.stderr[-3000:]


def _generate(app) -> None:  # noqa: ANN001 - sphinx hook
    """Run the scripts whose output the user guide shows: every number is from this build.

    Each script writes only its own files, so they run side by side, one process a core
    (the longest first)."""
    if os.environ.get("TARI_DOCS_REUSE") == "1" and (HERE / "_generated" / "real_fit.txt").exists():
        return  # local iteration on the pages' layout only; CI always regenerates
    (HERE / "_generated").mkdir(exist_ok=True)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    with ThreadPoolExecutor(max_workers=max(1, cores or 1)) as pool:
        failed = [(s, rc, err) for s, rc, err in pool.map(_run_generator, GENERATORS) if rc]
    if failed:
        raise RuntimeError("docs generator(s) failed:\n" + "\n".join(
            f"{s} (exit {rc}):\n{err}" for s, rc, err in failed))


def setup(app) -> None:  # noqa: ANN001 - sphinx hook
    app.connect("builder-inited", _generate)
