"""`tari rank` on a generated population: wall time and peak memory per engine, same calls.

    OMP_NUM_THREADS=1 python benchmarks/make_population.py --arms 1000000 --out /tmp/pop
    OMP_NUM_THREADS=1 python benchmarks/bench_rank.py --population /tmp/pop [--models arx,gbm,knn] \
        [--engines whole,local,dask] [--indices tari,plan]

Fits each model on ``history.parquet`` with ``tari fit``, then ranks ``current/`` three
ways, each a fresh process:

* ``whole``: the reference, the whole file read into one panel and ranked in memory
  (:func:`policy.rank_arms` on :meth:`policy.Deployment.read`, the path ``tari rank`` took
  before it read files block by block);
* ``local``: ``tari rank`` (the file read and scored block by block, two threads);
* ``dask``: ``tari rank --engine dask`` (a local cluster, one worker process per core).

The resident memory of the whole process tree (workers included) is sampled every 0.1 s,
and the machine's one-minute load average with it (``load``: its mean over the run; the
machine has other work on it, so ratios within one run are what count); ``cpu_s`` is the
CPU time (user + system) of the command and the processes it waited for (``cpu_s /
wall_s`` near 2 means both cores were used; well below 1, that other work held them). ``same_calls``
says whether the call list and the skipped list of ``local`` and ``dask`` are byte for
byte those of ``whole`` (the ``whole`` files of an earlier run are used when ``whole`` is
not among ``--engines``). Rows of models not run this time are kept in the results file
(``rank.csv``; ``rank_ENGINES.csv`` when only some engines run). ``--indices tari,plan``
also ranks with ``--index plan`` (TARI-plan's default plans) on the ``local`` and ``dask``
engines, in the same run (``rank_plan_ENGINES.csv``; ``same_calls`` is then empty: the
reference ranks by TARI's index).
"""

from __future__ import annotations

import argparse
import os
import resource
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
from policy.deploy.deployment import load_deployment
current, model_file, budget, horizon, out = sys.argv[1:]
model, dep = load_deployment(model_file)
calls = rank_arms(model, dep.read(current), budget, dep.unit_threshold(), int(horizon))
calls.calls.insert(calls.calls.columns.get_loc("state") + 1, dep.columns.state,
                   dep.scale.to_raw(calls.calls["state"].to_numpy(dtype=float)))
calls.write(out)
print(f"{calls.n_arms} arms, {calls.budget} calls (whole file in memory)")
"""


def run(cmd: list[str]) -> tuple[float, float, float, float]:
    """Wall time, peak resident memory (GiB) of a command and all its children, the mean
    one-minute load average of the machine while it ran, and the CPU time (user + system)
    of the command and its children."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    root, peak, loads = psutil.Process(proc.pid), 0, [os.getloadavg()[0]]
    while proc.poll() is None:
        try:
            procs = [root, *root.children(recursive=True)]
            peak = max(peak, sum(p.memory_info().rss for p in procs if p.is_running()))
        except psutil.Error:
            pass
        loads.append(os.getloadavg()[0])
        time.sleep(0.1)
    wall = time.perf_counter() - t0
    out, err = proc.communicate()
    if proc.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed: {err.strip().splitlines()[-1]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    print(out.strip().splitlines()[0], flush=True)
    return wall, peak / 2**30, sum(loads) / len(loads), cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", required=True)
    ap.add_argument("--budget", default="0.02")
    ap.add_argument("--horizon", default="52")
    ap.add_argument("--models", default="arx,gbm", help="comma-separated: arx, gbm, knn")
    ap.add_argument("--engines", default="whole,local,dask",
                    help="comma-separated: whole, local, dask")
    ap.add_argument("--indices", default="tari", help="comma-separated: tari, plan")
    a = ap.parse_args()
    engines = a.engines.split(",")
    indices = a.indices.split(",")
    pop = Path(a.population)
    n_arms = sum(len(pd.read_parquet(f, columns=["id"]).id.unique())
                 for f in sorted((pop / "current").glob("*.parquet")))
    tari = [sys.executable, "-m", "policy.cli"]
    rows = []
    for model in a.models.split(","):
        mfile = pop / f"{model}.skops"
        subprocess.run([*tari, "fit", str(pop / "history.parquet"), *COLUMNS, "--threshold",
                        "30", "--forecaster", model, "--history", "8", "--output", str(mfile)],
                       check=True, capture_output=True)
        runs = [(e, i) for e in engines for i in indices if e != "whole" or i == "tari"]
        for engine, index in runs:
            tag = engine if index == "tari" else f"{engine}_plan"
            out = pop / f"calls_{model}_{tag}.csv"
            if engine == "whole":
                cmd = [sys.executable, "-c", WHOLE, str(pop / "current"), str(mfile),
                       a.budget, a.horizon, str(out)]
            else:
                cmd = [*tari, "rank", str(pop / "current"), "--model", str(mfile),
                       "--budget", a.budget, "--horizon", a.horizon, "--engine", engine,
                       "--index", index, "--output", str(out)]
            wall, mem, load, cpu = run(cmd)
            rows.append({"arms": n_arms, "model": model, "engine": engine, "index": index,
                         "wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
                         "peak_rss_gib": round(mem, 2), "load": round(load, 1)})

        def same(engine: str, model: str = model) -> bool | None:
            if not (pop / f"calls_{model}_whole.csv").exists():
                return None
            return all((pop / f"calls_{model}_{engine}{s}.csv").read_bytes()
                       == (pop / f"calls_{model}_whole{s}.csv").read_bytes()
                       for s in ("", "_skipped"))

        for r in rows[-len(runs):]:
            r["same_calls"] = same(r["engine"]) if r["index"] == "tari" else None
    table = pd.DataFrame(rows)
    whole = table[(table.engine == "whole") & (table["index"] == "tari")].set_index("model")
    table["wall_over_whole"] = [round(r.wall_s / whole.wall_s[r.model], 2)
                                if r.model in whole.index else None for r in table.itertuples()]
    table["rss_over_whole"] = [round(r.peak_rss_gib / whole.peak_rss_gib[r.model], 2)
                               if r.model in whole.index else None for r in table.itertuples()]
    name = "rank" if set(engines) == {"whole", "local", "dask"} else "rank_" + "_".join(engines)
    if "plan" in indices:
        name = name.replace("rank", "rank_plan", 1)
    old = Path(__file__).parent / "results" / f"{name}.csv"
    if old.exists():
        kept = pd.read_csv(old)
        table = pd.concat([kept[~kept.model.isin(table.model)], table],
                          ignore_index=True)[table.columns]
    report(table, name)


if __name__ == "__main__":
    main()
