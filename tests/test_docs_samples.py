"""The sample files of the own-data how-to pages (docs/data/): in sync with their generator,
and read by ``markovtest`` as the pages say (labels as states, yes/no actions, two gaps)."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pandas as pd
import pytest

from markovtest import Panel, select_order
from markovtest.cli import main as markovtest_main

DOCS = Path(__file__).parents[1] / "docs"
SURVEY = DOCS / "data" / "survey.csv"


def test_committed_samples_are_what_the_generator_writes() -> None:
    files = runpy.run_path(str(DOCS / "scripts" / "sample_data.py"))["files"]()
    assert sorted(files) == sorted(p.name for p in (DOCS / "data").glob("*.csv"))
    for name, text in files.items():
        assert (DOCS / "data" / name).read_text() == text, name


def brute_force_targets(max_order: int) -> int:
    """Targets with the ``max_order`` weeks before them observed, counted from the CSV."""
    df = pd.read_csv(SURVEY, keep_default_na=False)
    n = 0
    for _, g in df.groupby("person"):
        seen = {w for w, s in zip(g.week, g.level, strict=True) if s != ""}
        n += sum(all(w - j in seen for j in range(max_order + 1))
                 for w in range(g.week.min() + max_order, g.week.max() + 1))
    return n


def test_survey_reads_labels_yes_no_and_gaps() -> None:
    panel = Panel.read(SURVEY, arm="person", time="week", state="level", action="called")
    assert panel.n_arms == 40
    res = select_order(panel, max_order=3, random_state=0)
    assert res.nobs == brute_force_targets(3) == 40 * 17 - 8


def test_markovtest_command_on_survey(capsys: pytest.CaptureFixture[str]) -> None:
    rc = markovtest_main([str(SURVEY), "--arm", "person", "--time", "week", "--state",
                          "level", "--action", "called", "--max-order", "3", "--format",
                          "json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert out["states"] == ["high", "low", "mid"]
    assert out["nobs"] == brute_force_targets(3)
    assert out["selected"]["test"] == 2   # the file is drawn from an order-2 chain
