"""How good is the counterfactual replay? Synthetic records, where the truth is known.

The records: the paper's synthetic agents (training noise) over 31 weeks, with calls as
rare as in ARMMAN's random-policy arm (2 % a week, at random). ``evaluate`` estimates each
policy's engagement by replay (Methods 1 and 2); the truth is the simulator itself, run
online under the same policy, the same fits and the same tie-breaking.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from forecast import split_arms  # noqa: E402
from markovtest import Panel  # noqa: E402
from policy import FEATURES, evaluate, make_agents, make_policy, simulate_agents  # noqa: E402
from policy.core.report import markdown_table  # noqa: E402

N, T, START, SEED, RUNS, RATE = 2000, 31, 8, 0, 3, 0.02
POLICIES = ["tari", "whittle", "round-robin", "random", "control"]
SETUP = dict(budget=0.02, forecaster="knn", history=START, features=FEATURES,
             test_fraction=0.2, runs=RUNS, random_state=SEED, horizon=26)


def truth(agents, record_actions, test_rows, pol, k, rng, env_seed):
    """The simulator run online under ``pol`` on the test arms (others keep the record)."""
    A = record_actions.copy()
    A[test_rows, START - 1:] = 0
    for t in range(START - 1, T - 1):
        sim = simulate_agents(agents, n_steps=t + 1, actions=A[:, : t + 1],
                              random_state=env_seed)
        acts = sim.actions[test_rows].copy()
        acts[:, t] = -1
        view = Panel(sim.states[test_rows], acts, arms=sim.arms[test_rows],
                     features=sim.features.iloc[test_rows])
        chosen = pol.choose(view, k, rng)
        A[test_rows[chosen], t] = 1
    return simulate_agents(agents, n_steps=T, actions=A, random_state=env_seed).states[test_rows]


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    agents = make_agents(N, random_state=SEED)
    rng = np.random.default_rng(SEED + 1)
    record_actions = (rng.random((N, T)) < RATE).astype(np.int8)
    env_seed = SEED + 2
    record = simulate_agents(agents, n_steps=T, actions=record_actions, random_state=env_seed)
    record.features = record.features[list(FEATURES)]
    est = {m: evaluate(record, POLICIES, deviation=d, **SETUP)
           for m, d in ((1, "fill"), (2, "exit"))}
    # the same split, fits and seeds as evaluate()
    train, test = split_arms(record, (0.8, 0.2), random_state=SEED)
    test_rows = np.searchsorted(record.arms, test.arms)
    k = est[1].settings["budget"]
    rows, curves = [], {}
    for name in POLICIES:
        pol = make_policy(name, "knn", history=START, features=FEATURES, threshold=0.25,
                          horizon=26, random_state=SEED).fit(train)
        runs = [truth(agents, record_actions, test_rows, copy.deepcopy(pol),  # fresh each run
                      k, np.random.default_rng(np.random.SeedSequence([SEED, r])), env_seed)
                for r in range(RUNS)]
        true_e = np.mean([(s[:, START:] >= 0.25).sum(axis=0) for s in runs], axis=0)
        label = pol.name
        curves[label] = true_e
        e1 = est[1].engagement()[label].to_numpy()
        rows.append({"policy": label, "true": true_e.mean(), "Method 1": e1.mean(),
                     "Method 2 (share x arms)": est[2].engagement(share=True)[label].mean()
                     / 100 * len(test_rows),
                     "off record at end, M1 (%)": est[1].deviated()[label].iloc[-1]})
    table = pd.DataFrame(rows).set_index("policy")
    gain = table.loc["TARI"] - table.loc["control"]
    lines = [
        f"{N} synthetic agents, {T} weeks, recorded calls at random to {RATE:.0%} a week; "
        f"{len(test_rows)} test arms, budget {k} a week (2 %), kNN forecaster (h = {START}), "
        f"{RUNS} runs, seed {SEED}",
        "",
        "Mean engaged test arms per week after the first 8: the simulator's truth and the "
        "replay's estimates",
        "",
        table.to_string(float_format=lambda v: f"{v:.1f}"),
        "",
        f"TARI minus control, engaged arms per week: true {gain['true']:.1f}, Method 1 "
        f"{gain['Method 1']:.1f}, Method 2 {gain['Method 2 (share x arms)']:.1f}",
        "",
        "Method 1's metric table (TARI against each policy):",
        "",
        markdown_table(est[1].metrics(), decimals=2),
        "",
        "Method 2's metric table:",
        "",
        markdown_table(est[2].metrics(), decimals=2),
    ]
    (out / "evaluation_synthetic.txt").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(8, 3.4), layout="constrained")
    steps = np.arange(START, T)
    e1 = est[1].engagement()
    for j, (label, c) in enumerate(curves.items()):
        ax.plot(steps, c / len(test_rows) * 100, color=f"C{j}", label=f"{label} (true)")
        ax.plot(steps, e1[label].to_numpy() / len(test_rows) * 100, color=f"C{j}", ls="--")
    ax.set_xlabel("week")
    ax.set_ylabel("engaged test arms (%)")
    ax.set_title("solid: the simulator under each policy; dashed: Method 1's replay",
                 fontsize="small")
    ax.legend(fontsize="x-small", ncol=2)
    fig.savefig(out / "evaluation_synthetic.png", dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "_generated")
