"""HeartSteps through tari fit -> rank -> evaluate, run as a user runs the commands."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from markovtest.datasets import heartsteps_path

COLS = ["--arm", "user.index", "--time", "decision.index", "--state", "jbsteps30",
        "--action", "send", "--state-scale", "0", "6000", "--log-scale",
        "--missing-action", "0"]


def run(args: list[str], cwd: Path, prog: str = "tari") -> str:
    """Run ``tari`` (or ``markovtest``) as a user does; its output, or an error."""
    module = {"tari": "policy.cli", "markovtest": "markovtest.cli"}[prog]
    res = subprocess.run([sys.executable, "-m", module, *args], capture_output=True,
                         text=True, cwd=cwd)
    if res.returncode:
        raise RuntimeError(f"{prog} {' '.join(args)}: {res.stderr}")
    return res.stdout


def tari(args: list[str], cwd: Path) -> str:
    return run(args, cwd)


def show(args: list[str], prog: str = "tari", names: dict[str, str] | None = None) -> str:
    """The command line as typed, wrapped at 84 characters; paths shown by ``names``."""
    names = {str(heartsteps_path()): "$HS"} if names is None else names
    shown = [names.get(a, a) for a in args]
    lines, line = [], f"$ {prog}"
    for a in shown:
        if len(line) + len(a) > 84:
            lines.append(line + " \\")
            line = "   "
        line += " " + a
    return "\n".join([*lines, line])


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    hs = str(heartsteps_path())
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        steps = {
            "fit": ["fit", hs, *COLS, "--threshold", "100", "--forecaster", "arx", "--history",
                    "7", "--output", "hs.skops"],
            "rank": ["rank", hs, "--model", "hs.skops", "--budget", "3",
                     "--output", "calls.csv"],
        }
        for m, deviation in ((1, "fill"), (2, "exit")):
            steps[f"evaluate{m}"] = ["evaluate", hs, *COLS, "--threshold", "100", "--deviation",
                                     deviation, "--budget", "2", "--test-fraction", "0.5",
                                     "--gaps", "model", "--history", "7", "--runs", "5",
                                     "--no-progress", "--output-dir", f"ev{m}"]
        steps["rank_dask"] = [*steps["rank"][:-1], "calls_dask.csv", "--engine", "dask"]
        for name, args in steps.items():
            (out / f"real_{name}.txt").write_text(show(args) + "\n" + tari(args, d))
        same = all((d / f"calls{x}.csv").read_bytes() == (d / f"calls_dask{x}.csv").read_bytes()
                   for x in ("", "_skipped"))
        with open(out / "real_rank_dask.txt", "a") as fh:
            fh.write(f"$ cmp calls.csv calls_dask.csv && cmp calls_skipped.csv "
                     f"calls_dask_skipped.csv\n{'identical' if same else 'DIFFERENT'}\n")
        (out / "real_calls.csv").write_text((d / "calls.csv").read_text())
        (out / "real_skipped.csv").write_text((d / "calls_skipped.csv").read_text())
        for m in (1, 2):
            shutil.copy(d / f"ev{m}" / "evaluation.png", out / f"real_evaluation{m}.png")
    for name in ("reproduce", "demo", "fit", "rank", "evaluate"):
        (out / f"tari_{name}_help.txt").write_text(tari([name, "--help"], Path.cwd()))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "_generated")
