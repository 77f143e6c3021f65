"""TARI-plan on HeartSteps: tari evaluate (Methods 1 and 2) and tari rank --index plan.

    python docs/scripts/repeat_calls_real.py docs/_generated

Run as a user runs the commands (the settings of ``real_data.py``), with TARI-plan beside
TARI and the Whittle policy; writes ``repeat_evaluate1.txt``, ``repeat_evaluate2.txt``
and ``repeat_rank.txt``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from markovtest.datasets import heartsteps_path

sys.path.insert(0, str(Path(__file__).parent))
from real_data import COLS, show, tari  # noqa: E402


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    hs = str(heartsteps_path())
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        steps = {}
        for m, deviation in ((1, "fill"), (2, "exit")):
            steps[f"evaluate{m}"] = ["evaluate", hs, *COLS, "--threshold", "100", "--deviation",
                                     deviation, "--budget", "2", "--test-fraction", "0.5",
                                     "--gaps", "model", "--history", "7", "--runs", "5",
                                     "--policies", "tari,tari-plan,whittle,control",
                                     "--no-progress", "--output-dir", f"ev{m}"]
        tari(["fit", hs, *COLS, "--threshold", "100", "--forecaster", "arx", "--history", "7",
              "--output", "hs.skops"], d)
        steps["rank"] = ["rank", hs, "--model", "hs.skops", "--budget", "3", "--index", "plan",
                         "--no-progress", "--output", "calls.csv"]
        for name, args in steps.items():
            (out / f"repeat_{name}.txt").write_text(show(args) + "\n" + tari(args, d))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "_generated")
