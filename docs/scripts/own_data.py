"""Run the commands of the own-data how-to pages on the sample files of docs/data/.

    python docs/scripts/own_data.py docs/_generated

Writes ``own_*`` files: each sample table's first rows and its facts, then every command as
typed and what it printed (run by conf.py at each docs build). It first regenerates the
sample files in memory (docs/scripts/sample_data.py) and stops if they differ from the
committed ones, so the pages never show a file that is not the one in docs/data/.
"""

from __future__ import annotations

import runpy
import shutil
import sys
import tempfile
from pathlib import Path

import pandas as pd

HERE = Path(__file__).parent
DATA = HERE.parent / "data"
_real = runpy.run_path(str(HERE / "real_data.py"))
run, show = _real["run"], _real["show"]

SURVEY = ["survey.csv", "--arm", "person", "--time", "week", "--state", "level",
          "--action", "called", "--max-order", "3", "--cv", "5"]
PROGRAMME = ["--arm", "mother", "--time", "week", "--state", "secs", "--action", "called",
             "--state-scale", "0", "120", "--threshold", "30"]


def check_samples() -> None:
    """Refuse to build from sample files the generator no longer writes."""
    for name, text in runpy.run_path(str(HERE / "sample_data.py"))["files"]().items():
        if (DATA / name).read_text() != text:
            raise RuntimeError(f"docs/data/{name} differs from what docs/scripts/"
                               "sample_data.py writes: run it and commit the file")


def table(name: str, rows: int = 6) -> str:
    """``head`` of a sample file and one line of facts about it."""
    text = (DATA / name).read_text().splitlines()
    df = pd.read_csv(DATA / name, keep_default_na=False)
    arm, time, state = df.columns[:3]
    grid = df.groupby(arm)[time].agg(["min", "max", "size"])
    absent = [f"{a} has no row for {time} {t}" for a, g in df.groupby(arm)[time]
              for t in sorted(set(range(g.min(), g.max() + 1)) - set(g))]
    empty = [f"{r[arm]} has an empty {state} in {time} {r[time]}"
             for _, r in df[df[state] == ""].iterrows()]
    values = pd.to_numeric(df[state], errors="coerce")
    if values.notna().all():
        states = f"from {values.min()} to {values.max()}, median {values.median():g}"
    else:
        states = ", ".join(f"{k} {v}" for k, v in df[state].value_counts().items() if k)
    return "\n".join([
        f"$ head -{rows} {name}", *text[:rows],
        f"# {len(df)} rows, {df[arm].nunique()} {arm}s, {time}s {grid['min'].min()}-"
        f"{grid['max'].max()}; {state}: {states}; {df.columns[3]}: " + ", ".join(
            f"{k} {v}" for k, v in df[df.columns[3]].value_counts().items()),
        *[f"# {line}" for line in absent + empty]]) + "\n"


def main(out: Path) -> None:
    check_samples()
    out.mkdir(parents=True, exist_ok=True)
    names = {str(DATA / n): n for n in ("survey.csv", "programme_history.csv",
                                        "programme_current.csv")}
    for name in names.values():
        (out / f"own_{name.removesuffix('.csv')}_head.txt").write_text(table(name))
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for name in names.values():
            shutil.copy(DATA / name, d / name)
        (out / "own_markovtest.txt").write_text(
            show(SURVEY, "markovtest") + "\n" + run(SURVEY, d, "markovtest"))
        steps = {
            "fit": ["fit", "programme_history.csv", *PROGRAMME, "--forecaster", "gbm",
                    "--history", "6", "--output", "programme.skops"],
            "rank": ["rank", "programme_current.csv", "--model", "programme.skops",
                     "--budget", "3", "--output", "calls.csv"],
            "evaluate": ["evaluate", "programme_history.csv", *PROGRAMME, "--forecaster",
                         "gbm", "--history", "6", "--deviation", "fill", "--budget", "2",
                         "--test-fraction", "0.5", "--runs", "3", "--no-progress",
                         "--output-dir", "evaluation"],
        }
        for step, args in steps.items():
            (out / f"own_{step}.txt").write_text(show(args) + "\n" + run(args, d))
        shutil.copy(d / "calls.csv", out / "own_calls.csv")
        shutil.copy(d / "calls_skipped.csv", out / "own_skipped.csv")
        shutil.copy(d / "evaluation" / "evaluation.png", out / "own_evaluation.png")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE.parent / "_generated")
