"""``tari demo`` on its first run after install (an empty numba cache) against a cached run.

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

Prints one row per run; writes benchmarks/results/first_run.csv.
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

# the demo in-process with numba's compile events recorded (nested compiles belong to the
# kernel whose compile started them)
CHILD = """
import json, sys
from numba.core import event
from policy.cli import main
with event.install_recorder("numba:compile") as rec:
    code = main(["demo", "--output-dir", sys.argv[1]])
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
json.dump({"compile_s": total, "kernels": kernels, "code": policy.__file__},
          open(sys.argv[2], "w"))
sys.exit(code)
"""


def run_demo(cache: str, scratch: Path, code: str | None) -> dict[str, float | str]:
    """One ``tari demo`` in a fresh process with the numba cache folder ``cache`` (and the
    checkout ``code`` first on the path, if given)."""
    out, stats = scratch / "demo", scratch / "compile.json"
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    if code:
        env["PYTHONPATH"] = os.pathsep.join([code, env.get("PYTHONPATH", "")])
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", CHILD, str(out), str(stats)], env=env, cwd=scratch,
                   check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    info = json.loads(stats.read_text())
    assert code is None or info["code"].startswith(code), info["code"]   # the code meant
    top = sorted(info["kernels"].items(), key=lambda kv: -kv[1])[:5]
    return {"wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
            "compile_s": round(info["compile_s"], 1),
            "longest_compiles": "; ".join(f"{k} {v:.1f} s" for k, v in top)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="idle,busy")
    ap.add_argument("--compare-with", metavar="DIR", help="another checkout of tari")
    args = ap.parse_args()
    codes: list[tuple[str, str | None]] = [("this", None)]
    if args.compare_with:
        where = str(Path(args.compare_with).resolve())
        rev = subprocess.run(["git", "-C", where, "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, check=True).stdout.strip()
        codes.append((rev, where))
    rows = []
    for mode in args.modes.split(","):
        for label, code in codes:
            with tempfile.TemporaryDirectory() as tmp, neighbour(mode):
                cache = os.path.join(tmp, "numba-cache")    # empty: the first run compiles
                for state in ("cold", "warm"):
                    row = {"code": label, "mode": mode, "cache": state,
                           **run_demo(cache, Path(tmp), code),
                           "load": round(os.getloadavg()[0], 2),
                           "goal_s": 30 if state == "cold" else ""}
                    rows.append(row)
                    print(row, flush=True)
    report(pd.DataFrame(rows), "first_run")


if __name__ == "__main__":
    main()
