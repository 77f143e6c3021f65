"""Generate the outputs of docs/user_guide/scheduling.rst (run by conf.py at each build).

    python docs/scripts/scheduling.py docs/_generated
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from forecast import rollout  # noqa: E402
from policy import (  # noqa: E402
    SyntheticConfig,
    WhittlePolicy,
    make_agents,
    simulate,
    simulate_agents,
    tari_index,
)
from policy.core.exceptions import NonIndexableWarning  # noqa: E402
from policy.synthetic.agents import FEATURES  # noqa: E402
from policy.synthetic.simulation import synthetic_forecaster  # noqa: E402


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    history = simulate_agents(make_agents(1000, random_state=1), random_state=2)
    f = synthetic_forecaster("gbm", FEATURES).fit(history)   # TARI's in the reproduction
    now = simulate_agents(make_agents(9, config=SyntheticConfig.test(), random_state=3),
                          n_steps=12, random_state=4)
    idx = tari_index(f, now, threshold=0.25, horizon=52)
    table = pd.DataFrame({"type": now.features["type"], "s[t]": now.states[:, -1].round(3),
                          "u (call now)": idx.u, "v (never)": idx.v,
                          "TARI index u/v": idx.index.round(3)})
    table.index.name = "arm"
    (out / "tari_index.txt").write_text(table.to_string() + "\n")

    fig, axes = plt.subplots(1, 3, figsize=(10, 2.8), sharey=True, layout="constrained")
    for ax, i in zip(axes, (0, 1, 3), strict=True):
        t = np.arange(now.n_steps)
        ax.plot(t, now.states[i], "k-", label="observed")
        for plan, style in (("act-once", "C2--"), ("never", "C1:")):
            p = rollout(f, now.subset([i]), plan, horizon=15).paths[0]
            ax.plot(np.arange(now.n_steps, now.n_steps + 15), p, style, label=plan)
        ax.axhline(0.25, color="C3", lw=0.7)
        ax.set_title(f"arm {i} ({now.features['type'].iloc[i]}): u={idx.u[i]}, v={idx.v[i]}",
                     fontsize="small")
    axes[0].legend(fontsize="x-small")
    fig.savefig(out / "tari_rollouts.png", dpi=100)
    plt.close(fig)

    res = simulate(["tari", "whittle", "myopic", "round-robin", "random", "control"],
                   n_arms=90, budget=9, horizon=30, runs=3, n_train=600, random_state=0)
    text = ["N = 90, k = 9, 30 steps, 3 runs, seed 0, training population 600 agents, "
            "7 passive steps before the first decision, GBM forecaster",
            "", res.curves().mean().round(1).to_frame("mean engagement (%)").to_string(), "",
            "relative improvement of TARI (%, mean over steps, jackknife 95 % interval):",
            res.improvement().round(1).to_string(), "",
            "absolute difference of TARI (percentage points, mean over steps, paired 95 % "
            "t interval over runs):",
            res.difference().round(1).to_string(), "",
            "actions per run, and on random agents:",
            res.calls_on_random().round(1).to_string()]
    (out / "policy_comparison.txt").write_text("\n".join(text) + "\n")
    res.plot().figure.savefig(out / "policy_comparison.png", dpi=100)
    plt.close("all")

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonIndexableWarning)
        lines = []
        for bins, h in ((None, 1), (5, 1), (None, 3), (None, 5)):
            pol = WhittlePolicy(bins=bins, order=h, features=FEATURES).fit(history)
            n = pol.indices_.shape[1]
            lines.append(f"bins={bins or 2}, history={h}: {n} states per cluster, "
                         f"non-indexable clusters {pol.nonindexable_.tolist()}")
    lines.append(f"({len(caught)} NonIndexableWarning(s) raised)")
    (out / "whittle_indexability.txt").write_text("\n".join(lines) + "\n")

    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:   # run as a user runs it: tari-demo/ beside
        demo = subprocess.run([sys.executable, "-m", "policy.cli", "demo"], cwd=tmp,
                              capture_output=True, text=True, check=True)
    (out / "tari_demo.txt").write_text("$ tari demo\n" + demo.stdout)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "_generated")
