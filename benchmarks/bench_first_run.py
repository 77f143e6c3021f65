"""``tari demo`` (or ``tari rank``) on its first run after install (an empty numba cache)
against a cached run.

Each run is a fresh process running ``tari demo`` (its entry point, through this
interpreter, from a scratch folder) with its own ``NUMBA_CACHE_DIR``: ``cold`` starts from
an empty folder, as the first run after ``pip install .`` does; ``warm`` then reuses the
folder the cold run filled. Both ``idle`` and ``busy`` (a busy loop pinned to the other
core, as in ``bench_whittle.py``). Per run: the process's wall and CPU time, the time numba
spent compiling (its compile events: the top-level compiles, each kernel with the helpers
compiled into it) and the kernels that took longest. The issue's goal for the cold run is
30 s on two cores. ``--compare-with DIR`` runs another checkout of tari the same way
beside this one (its folder first on ``PYTHONPATH``; ``git worktree add DIR COMMIT``), so
that a change is measured against the code before it in one run.

    OMP_NUM_THREADS=1 python benchmarks/bench_first_run.py [--modes idle,busy]
        [--compare-with DIR]

``--command rank --population DIR`` runs ``tari rank DIR/current --budget 0.02`` with the
ARX model of ``benchmarks/make_population.py``'s history instead (fitted first by ``tari fit``
in another process with a cache of its own), the goal of its first run 15 s on 10^6 arms;
``peak_rss_gib`` is the run's peak resident memory (its threads are one process).

Prints one row per run; writes benchmarks/results/first_run.csv (first_run_rank.csv).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
from _timing import neighbour, report
from bench_rank import COLUMNS

# the demo in-process with numba's compile events recorded (nested compiles belong to the
# kernel whose compile started them)
CHILD = """
import json, resource, sys
from numba.core import event
from policy.cli import main
with event.install_recorder("numba:compile") as rec:
    code = main(json.loads(sys.argv[1]))
depth, start, total, kernels = 0, 0.0, 0.0, {}
for ts, ev in rec.buffer:
    if ev.is_start:
        depth += 1
        if depth == 1:
            start = ts
    else:
        depth -= 1
        if depth == 0:
            name = ev.data["dispatcher"].py_func.__qualname__ if "dispatcher" in ev.data else "?"
            kernels[name] = kernels.get(name, 0.0) + ts - start
            total += ts - start
import policy
json.dump({"compile_s": total, "kernels": kernels, "code": policy.__file__,
           "peak_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss},
          open(sys.argv[2], "w"))
sys.exit(code)
"""


def run_demo(cache: str, scratch: Path, code: str | None,
             argv: list[str]) -> dict[str, float | str]:
    """One ``tari ARGV`` (``demo --output-dir DIR`` if empty) in a fresh process with the
    numba cache folder ``cache`` (and the checkout ``code`` first on the path, if given)."""
    out, stats = scratch / "demo", scratch / "compile.json"
    argv = argv or ["demo", "--output-dir", str(out)]
    (scratch / "calls.csv").unlink(missing_ok=True)
    (scratch / "calls_skipped.csv").unlink(missing_ok=True)
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    if code:
        env["PYTHONPATH"] = os.pathsep.join([code, env.get("PYTHONPATH", "")])
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", CHILD, json.dumps(argv), str(stats)], env=env,
                   cwd=scratch,
                   check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    info = json.loads(stats.read_text())
    assert code is None or info["code"].startswith(code), info["code"]   # the code meant
    top = sorted(info["kernels"].items(), key=lambda kv: -kv[1])[:5]
    return {"wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
            "compile_s": round(info["compile_s"], 1),
            "peak_rss_gib": round(info["peak_kib"] / 2**20, 2),
            "longest_compiles": "; ".join(f"{k} {v:.1f} s" for k, v in top)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="idle,busy")
    ap.add_argument("--compare-with", metavar="DIR", help="another checkout of tari")
    ap.add_argument("--command", choices=["demo", "rank"], default="demo")
    ap.add_argument("--population", help="rank: the folder of make_population.py")
    args = ap.parse_args()
    argv: list[str] = []
    goal = 30
    if args.command == "rank":
        if not args.population:
            ap.error("--command rank needs --population")
        argv, goal = rank_argv(Path(args.population).resolve()), 15
    codes: list[tuple[str, str | None]] = [("this", None)]
    if args.compare_with:
        where = str(Path(args.compare_with).resolve())
        rev = subprocess.run(["git", "-C", where, "describe", "--tags", "--always"],
                             capture_output=True, text=True, check=True).stdout.strip()
        codes.append((rev, where))
    rows = []
    for mode in args.modes.split(","):
        for label, code in codes:
            with tempfile.TemporaryDirectory() as tmp, neighbour(mode):
                cache = os.path.join(tmp, "numba-cache")    # empty: the first run compiles
                for state in ("cold", "warm"):
                    row = {"code": label, "mode": mode, "cache": state,
                           **run_demo(cache, Path(tmp), code,
                                      [a.replace("SCRATCH", tmp) for a in argv]),
                           "load": round(os.getloadavg()[0], 2),
                           "goal_s": goal if state == "cold" else ""}
                    rows.append(row)
                    print(row, flush=True)
    report(pd.DataFrame(rows), "first_run" if args.command == "demo" else "first_run_rank")


def rank_argv(pop: Path) -> list[str]:
    """``tari rank``'s arguments on the population (its ARX model fitted if missing)."""
    model = pop / "arx_first_run.skops"
    if not model.exists():
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([sys.executable, "-m", "policy.cli", "fit",
                            str(pop / "history.parquet"), *COLUMNS, "--threshold", "30",
                            "--forecaster", "arx", "--history", "8", "--output", str(model)],
                           check=True, capture_output=True,
                           env={**os.environ, "NUMBA_CACHE_DIR": tmp})
    return ["rank", str(pop / "current"), "--model", str(model), "--budget", "0.02",
            "--horizon", "52", "--output", "SCRATCH/calls.csv"]


if __name__ == "__main__":
    main()
