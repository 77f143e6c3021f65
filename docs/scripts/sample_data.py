"""Write the small sample files of docs/data/ that the how-to pages run the commands on.

    python docs/scripts/sample_data.py docs/data

``survey.csv`` (the statistician's file): 40 people over 20 weeks, the state a label
``low``/``mid``/``high``, the action ``yes``/``no``; drawn from an order-2 chain (where a
person was two weeks ago matters) with a call that lifts the next week. One person has no
row for week 9 and another an empty state in week 14: two missing weeks.

``programme_history.csv`` and ``programme_current.csv`` (the NGO analyst's files): 60
mothers of the paper's synthetic agents, seconds listened of a two-minute message (0-120)
and whether a health worker called (``yes``/``no``, about one week in twenty); the history
holds weeks 1-24, the current file weeks 18-25 of the same people plus one who enrolled
three weeks ago, and one person's week 23 is missing.

The files are committed; every docs build regenerates them in memory and stops when they
differ from the committed ones (docs/scripts/own_data.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from policy.synthetic.agents import make_agents, simulate_agents

LEVELS = np.array(["low", "mid", "high"])
SEED = 2026


def survey() -> pd.DataFrame:
    """40 arms x 20 weeks of an order-2 chain on low/mid/high with yes/no calls."""
    rng = np.random.default_rng(SEED)
    rows = []
    for arm in range(40):
        s = list(rng.integers(3, size=2))
        called = rng.random(20) < 0.3
        for t in range(2, 20):
            # the week before last pulls the person back: memory beyond one week
            p = np.full(3, 0.1)
            p[s[-1]] += 0.35
            p[s[-2]] += 0.35
            if called[t - 1]:
                p[min(s[-1] + 1, 2)] += 0.3
            s.append(int(rng.choice(3, p=p / p.sum())))
        for t in range(20):
            rows.append((f"P{arm + 1:02d}", t + 1, LEVELS[s[t]], "yes" if called[t] else "no"))
    df = pd.DataFrame(rows, columns=["person", "week", "level", "called"])
    df = df[~((df.person == "P07") & (df.week == 9))]          # a week with no row
    df.loc[(df.person == "P23") & (df.week == 14), "level"] = ""  # a week with no state
    return df.reset_index(drop=True)


def programme() -> tuple[pd.DataFrame, pd.DataFrame]:
    """60 synthetic mothers, 25 weeks: the history (1-24) and the current file (18-25)."""
    n, weeks = 60, 25
    calls = np.random.default_rng(SEED).random((n, weeks)) < 0.05  # a call in 20 weeks
    p = simulate_agents(make_agents(n, random_state=SEED), n_steps=weeks,
                        actions=calls.astype(int), random_state=SEED + 1)
    df = pd.DataFrame({
        "mother": np.repeat([f"M{i + 1:03d}" for i in range(n)], weeks),
        "week": np.tile(np.arange(1, weeks + 1), n),
        "secs": np.round(p.states.ravel() * 120).astype(int),
        "called": np.where(p.actions.ravel() == 1, "yes", "no"),
    })
    history = df[df.week <= 24].reset_index(drop=True)
    current = df[df.week >= 18]
    current = current[~((current.mother == "M014") & (current.week == 23))]
    new = pd.DataFrame({"mother": "M061", "week": [23, 24, 25], "secs": [95, 80, 61],
                        "called": "no"})
    return history, pd.concat([current, new], ignore_index=True)


def files() -> dict[str, str]:
    """The sample files' names and contents."""
    history, current = programme()
    return {name: df.to_csv(index=False) for name, df in (
        ("survey.csv", survey()), ("programme_history.csv", history),
        ("programme_current.csv", current))}


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, text in files().items():
        (out / name).write_text(text)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "data")
