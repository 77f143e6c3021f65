"""`tari rank` on a generated population: wall time and peak memory, one process vs Dask.

    OMP_NUM_THREADS=1 python benchmarks/make_population.py --arms 1000000 --out /tmp/pop
    OMP_NUM_THREADS=1 python benchmarks/bench_rank.py --population /tmp/pop

Fits an ARX and a GBM model on ``history.parquet`` with ``tari fit``, then for each runs
``tari rank`` on ``current/`` in this process's engine and with ``--engine dask`` (a local
cluster, one worker per core), sampling the resident memory of the whole process tree
(workers included) every 0.1 s. Checks that both engines write the same call list.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
from _timing import report

COLUMNS = ["--arm", "id", "--time", "week", "--state", "secs", "--action", "called",
           "--state-scale", "0", "120"]


def run(cmd: list[str]) -> tuple[float, float]:
    """Wall time and peak resident memory (GiB) of a command and all its children."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    root, peak = psutil.Process(proc.pid), 0
    while proc.poll() is None:
        try:
            procs = [root, *root.children(recursive=True)]
            peak = max(peak, sum(p.memory_info().rss for p in procs if p.is_running()))
        except psutil.Error:
            pass
        time.sleep(0.1)
    wall = time.perf_counter() - t0
    out, err = proc.communicate()
    if proc.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed: {err.strip().splitlines()[-1]}")
    print(out.strip().splitlines()[0])
    return wall, peak / 2**30


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", required=True)
    ap.add_argument("--budget", default="0.02")
    ap.add_argument("--horizon", default="52")
    a = ap.parse_args()
    pop = Path(a.population)
    n_arms = sum(len(pd.read_parquet(f, columns=["id"]).id.unique())
                 for f in sorted((pop / "current").glob("*.parquet")))
    tari = [sys.executable, "-m", "policy.cli"]
    rows = []
    for model in ("arx", "gbm"):
        mfile = pop / f"{model}.skops"
        subprocess.run([*tari, "fit", str(pop / "history.parquet"), *COLUMNS, "--threshold",
                        "30", "--model", model, "--history", "8", "--output", str(mfile)],
                       check=True, capture_output=True)
        outs = {}
        for engine in ("local", "dask"):
            outs[engine] = pop / f"calls_{model}_{engine}.csv"
            wall, mem = run([*tari, "rank", str(pop / "current"), "--model", str(mfile),
                             "--budget", a.budget, "--horizon", a.horizon, "--engine",
                             engine, "--output", str(outs[engine])])
            rows.append({"arms": n_arms, "model": model, "engine": engine,
                         "wall_s": round(wall, 1), "peak_rss_gib": round(mem, 2)})
        same = outs["local"].read_bytes() == outs["dask"].read_bytes()
        for r in rows[-2:]:
            r["same_calls"] = same
    table = pd.DataFrame(rows)
    for model in ("arx", "gbm"):
        t = table[table.model == model].set_index("engine").wall_s
        table.loc[table.model == model, "dask_over_local"] = round(t["dask"] / t["local"], 2)
    report(table, "rank")


if __name__ == "__main__":
    main()
