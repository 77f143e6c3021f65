"""`tari rank` on a generated population: wall time and peak memory per engine, same calls.

    OMP_NUM_THREADS=1 python benchmarks/make_population.py --arms 1000000 --out /tmp/pop
    OMP_NUM_THREADS=1 flock /work/coord/bench.lock \
        python benchmarks/bench_rank.py --population /tmp/pop [--models arx,gbm,knn]

Fits each model on ``history.parquet`` with ``tari fit``, then ranks ``current/`` three
ways, each a fresh process:

* ``whole``: the reference, the whole file read into one panel and ranked in memory
  (:func:`policy.rank_arms` on :meth:`policy.Deployment.read`, the path ``tari rank`` took
  before it read files block by block);
* ``local``: ``tari rank`` (the file read and scored block by block, two threads);
* ``dask``: ``tari rank --engine dask`` (a local cluster, one worker process per core).

The resident memory of the whole process tree (workers included) is sampled every 0.1 s.
``same_calls`` says whether the call list and the skipped list of ``local`` and ``dask``
are byte for byte those of ``whole``.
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

# the in-memory reference, written as `tari rank` writes its files
WHOLE = """
import sys
from policy import rank_arms
from policy.deployment import load_deployment
current, model_file, budget, horizon, out = sys.argv[1:]
model, dep = load_deployment(model_file)
calls = rank_arms(model, dep.read(current), budget, dep.unit_threshold(), int(horizon))
calls.calls.insert(calls.calls.columns.get_loc("state") + 1, dep.columns.state,
                   dep.scale.to_raw(calls.calls["state"].to_numpy(dtype=float)))
calls.write(out)
print(f"{calls.n_arms} arms, {calls.budget} calls (whole file in memory)")
"""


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
    print(out.strip().splitlines()[0], flush=True)
    return wall, peak / 2**30


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", required=True)
    ap.add_argument("--budget", default="0.02")
    ap.add_argument("--horizon", default="52")
    ap.add_argument("--models", default="arx,gbm", help="comma-separated: arx, gbm, knn")
    a = ap.parse_args()
    pop = Path(a.population)
    n_arms = sum(len(pd.read_parquet(f, columns=["id"]).id.unique())
                 for f in sorted((pop / "current").glob("*.parquet")))
    tari = [sys.executable, "-m", "policy.cli"]
    rows = []
    for model in a.models.split(","):
        mfile = pop / f"{model}.skops"
        subprocess.run([*tari, "fit", str(pop / "history.parquet"), *COLUMNS, "--threshold",
                        "30", "--model", model, "--history", "8", "--output", str(mfile)],
                       check=True, capture_output=True)
        outs = {}
        for engine in ("whole", "local", "dask"):
            outs[engine] = pop / f"calls_{model}_{engine}.csv"
            if engine == "whole":
                cmd = [sys.executable, "-c", WHOLE, str(pop / "current"), str(mfile),
                       a.budget, a.horizon, str(outs[engine])]
            else:
                cmd = [*tari, "rank", str(pop / "current"), "--model", str(mfile),
                       "--budget", a.budget, "--horizon", a.horizon, "--engine", engine,
                       "--output", str(outs[engine])]
            wall, mem = run(cmd)
            rows.append({"arms": n_arms, "model": model, "engine": engine,
                         "wall_s": round(wall, 1), "peak_rss_gib": round(mem, 2)})

        def same(engine: str, model: str = model) -> bool:
            return all((pop / f"calls_{model}_{engine}{s}.csv").read_bytes()
                       == (pop / f"calls_{model}_whole{s}.csv").read_bytes()
                       for s in ("", "_skipped"))

        for r in rows[-3:]:
            r["same_calls"] = same(r["engine"])
    table = pd.DataFrame(rows)
    whole = table[table.engine == "whole"].set_index("model")
    table["wall_over_whole"] = [round(r.wall_s / whole.wall_s[r.model], 2)
                                for r in table.itertuples()]
    table["rss_over_whole"] = [round(r.peak_rss_gib / whole.peak_rss_gib[r.model], 2)
                               for r in table.itertuples()]
    report(table, "rank")


if __name__ == "__main__":
    main()
