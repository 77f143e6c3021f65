"""Write a generated programme's files: a history to fit on and a current panel to rank.

    python benchmarks/make_population.py --arms 1000000 --out /tmp/population

writes ``history.parquet`` (training arms, 31 weeks) and ``current/part-*.parquet`` (the
last 8 weeks of ``--arms`` arms, one file per block of arms), states in seconds 0-120 from
the paper's synthetic agents (habit formers, motivation-based, random), actions from
historical schedules. Reproducible from ``--seed``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from policy.synthetic.agents import make_agents, simulate_agents


def frame(n_arms: int, n_steps: int, seed: int, offset: int = 0) -> pd.DataFrame:
    p = simulate_agents(make_agents(n_arms, random_state=seed), n_steps=n_steps,
                        random_state=seed + 1)
    arms = np.repeat(np.arange(offset, offset + n_arms), n_steps)
    weeks = np.tile(np.arange(n_steps), n_arms)
    return pd.DataFrame({"id": arms, "week": weeks,
                         "secs": np.round(p.states.ravel() * 120, 3),
                         "called": p.actions.ravel().astype(np.int8)})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, default=1_000_000)
    ap.add_argument("--history-arms", type=int, default=5_000)
    ap.add_argument("--weeks", type=int, default=8)
    ap.add_argument("--files", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="population")
    a = ap.parse_args()
    out = Path(a.out)
    (out / "current").mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    frame(a.history_arms, 31, a.seed).to_parquet(out / "history.parquet", index=False)
    block = -(-a.arms // a.files)
    for j in range(a.files):
        n = min(block, a.arms - j * block)
        frame(n, a.weeks, a.seed + 10 + j, offset=j * block).to_parquet(
            out / "current" / f"part-{j}.parquet", index=False)
    print(f"{a.arms} arms x {a.weeks} weeks in {a.files} files, history "
          f"{a.history_arms} arms x 31 weeks: {out} ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
