"""Shared helpers of the benchmark scripts."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd


def best_of(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """Best wall time of ``repeat`` calls, and the last result."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def report(table: pd.DataFrame, name: str) -> None:
    """Print the table with the thread settings and write benchmarks/results/NAME.csv."""
    print(f"threads: OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}, "
          f"cpus={os.cpu_count()}")
    print(table.to_string(index=False))
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    table.to_csv(out / f"{name}.csv", index=False)


@contextlib.contextmanager
def neighbour(mode: str) -> Iterator[None]:
    """In ``busy`` mode, a pure-Python busy loop pinned to the last core while inside."""
    if mode == "idle":
        yield
        return
    cpu = str((os.cpu_count() or 2) - 1)
    cmd = [sys.executable, "-c", "while True: pass"]
    if shutil.which("taskset"):
        cmd = ["taskset", "-c", cpu, *cmd]
    proc = subprocess.Popen(cmd)
    try:
        yield
    finally:
        proc.kill()
        proc.wait()
