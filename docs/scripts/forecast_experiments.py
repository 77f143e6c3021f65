"""Generate the outputs of docs/user_guide/forecasting.rst (run by conf.py at each build).

Synthetic data, the paper's protocol: trajectories of 52 steps, history h = 7, agents with
the training noise for training and validation (64 % and 16 % of all agents), agents with
the higher test noise for testing (20 %), random agents excluded from the errors; every
model sees the noisy type feature. HeartSteps: participants split 64/16/20 by arm.

    python docs/scripts/forecast_experiments.py docs/_generated
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from forecast import (  # noqa: E402
    ARXForecaster,
    GBMForecaster,
    KNNForecaster,
    rollout,
    split_arms,
    walk_forward,
)
from markovtest.datasets import load_heartsteps  # noqa: E402
from policy.synthetic import (  # noqa: E402
    FEATURES,  # noqa: E402
    SyntheticConfig,
    make_agents,
    simulate_agents,
)

N_AGENTS = 5000          # 4000 with training noise (train + validation), 1000 with test noise
SEEDS = {"train_agents": 1, "train_history": 2, "test_agents": 3, "test_history": 4,
         "split": 5, "heartsteps_split": 0}
PAPER = pd.DataFrame(
    {"MAE@1": [0.034262, 0.035208, 0.041949, 0.109652, 0.025425, 0.057951, 0.054733],
     "MAE@end": [0.228129, 0.147303, 0.193646, 0.355122, 0.150013, 0.220191, 0.219718]},
    index=["LSTM", "BiLSTM", "AttentionBiLSTM", "Seq2SeqAttention", "Time2VecBiLSTM",
           "Time2VecTransformer", "TSTransformer"],
)


def models(features: tuple[str, ...]) -> dict[str, object]:
    return {
        "ARX (level, interactions)": ARXForecaster(features=features),
        "GBM (change)": GBMForecaster(features=features),
        "GBM (level)": GBMForecaster(features=features, target="level"),
        "kNN (change, k=10)": KNNForecaster(features=features),
    }


def not_random(panel):
    return panel.subset(panel.features["type"].to_numpy() != "random")


def effect_error(f, agents, history_panel, t: int, horizon: int) -> float:
    """Mean |forecast - true| of the effect of acting once at t (act-once minus never)."""
    acts = history_panel.actions[:, :t]
    paths = {}
    for name, a_t in (("once", 1), ("never", 0)):
        plan = np.zeros((len(agents), horizon))
        plan[:, 0] = a_t
        full = np.hstack([acts, plan]).astype(np.int8)
        true = simulate_agents(agents, n_steps=t + horizon + 1, actions=np.hstack(
            [full, np.zeros((len(agents), 1), np.int8)]), random_state=SEEDS["test_history"])
        paths[name] = true.states[:, t + 1: t + 1 + horizon]
    hist = history_panel.subset(np.arange(len(agents)))
    hist.states = hist.states.copy()
    hist.states[:, t + 1:] = np.nan
    f_once = rollout(f, hist, "act-once", horizon=horizon).paths
    f_never = rollout(f, hist, "never", horizon=horizon).paths
    keep = agents.types != "random"
    true_gap = (paths["once"] - paths["never"])[keep]
    return float(np.mean(np.abs((f_once - f_never)[keep] - true_gap)))


def synthetic(out: Path) -> None:
    n_train = int(0.8 * N_AGENTS)
    agents = make_agents(n_train, random_state=SEEDS["train_agents"])
    history = simulate_agents(agents, random_state=SEEDS["train_history"])
    train, val = split_arms(history, (0.8, 0.2), random_state=SEEDS["split"])
    test_agents = make_agents(N_AGENTS - n_train, config=SyntheticConfig.test(),
                              random_state=SEEDS["test_agents"])
    test = simulate_agents(test_agents, random_state=SEEDS["test_history"])
    rows, fitted = [], {}
    for name, f in models(FEATURES).items():
        t0 = time.perf_counter()
        f.fit(train)
        fit_s = time.perf_counter() - t0
        r_val = walk_forward(f, not_random(val))
        r_test = walk_forward(f, not_random(test))
        rows.append({"model": name, "val MAE@1": r_val.mae_1, "val MAE@end": r_val.mae_end,
                     "test MAE@1": r_test.mae_1, "test MAE@end": r_test.mae_end,
                     "effect error": effect_error(f, test_agents, test, t=20, horizon=10),
                     "fit s": fit_s})
        fitted[name] = (f, r_test)
    table = pd.DataFrame(rows).set_index("model")
    lines = [
        f"synthetic agents: {train.n_arms} train, {val.n_arms} validation (training noise), "
        f"{test.n_arms} test (test noise); errors exclude random agents; h = 7; "
        f"seeds {SEEDS}",
        "",
        table.to_string(float_format=lambda v: f"{v:.4f}"),
        "",
        "paper (deep models, same protocol, test set):",
        PAPER.to_string(float_format=lambda v: f"{v:.4f}"),
        f"paper's best: MAE@1 {PAPER['MAE@1'].min():.4f} (Time2VecBiLSTM), "
        f"MAE@end {PAPER['MAE@end'].min():.4f} (BiLSTM)",
    ]
    (out / "forecast_synthetic.txt").write_text("\n".join(lines) + "\n")

    best = table["test MAE@end"].idxmin()
    f, res = fitted[best]
    ptest = not_random(test)
    types = ptest.features["type"].to_numpy()
    rows_shown = [int(np.flatnonzero(types == t)[k]) for t in ("habit", "motivation")
                  for k in range(3)]
    axes = res.plot(arms=rows_shown, threshold=0.25)
    axes[0].figure.suptitle(f"{best}: test agents (habit formers top, motivation-based "
                            "bottom), recursive forecasts from the first 7 steps",
                            fontsize="medium")
    axes[0].figure.savefig(out / "forecast_synthetic.png", dpi=100)
    plt.close("all")


def heartsteps(out: Path) -> None:
    panel = load_heartsteps()
    cap = float(np.nanmax(panel.states))
    panel.states = np.log1p(panel.states) / np.log1p(cap)
    missing = (panel.actions < 0) & panel.present
    # a missing `send` means the phone was offline: no suggestion could reach the person
    panel.actions = np.where(missing, 0, panel.actions).astype(np.int8)
    train, val, test = split_arms(panel, random_state=SEEDS["heartsteps_split"])
    rows, fitted = [], {}
    for name, f in models(()).items():
        f.fit(train)
        r_val, r_test = walk_forward(f, val), walk_forward(f, test)
        rows.append({"model": name, "val MAE@1": r_val.mae_1, "val MAE@end": r_val.mae_end,
                     "test MAE@1": r_test.mae_1, "test MAE@end": r_test.mae_end})
        fitted[name] = r_test
    table = pd.DataFrame(rows).set_index("model")
    naive = np.nanmean(np.abs(np.diff(test.states, axis=1)))
    lines = [
        f"HeartSteps: {train.n_arms} train, {val.n_arms} validation, {test.n_arms} test "
        f"participants; state log(1 + steps) / log(1 + {cap:.0f}); {int(missing.sum())} "
        "missing actions (phone offline) read as 'no suggestion'; h = 7",
        "",
        table.to_string(float_format=lambda v: f"{v:.4f}"),
        "",
        f"reference: repeating the last observed state (test, one step): MAE {naive:.4f}",
    ]
    (out / "forecast_heartsteps.txt").write_text("\n".join(lines) + "\n")
    best = table["test MAE@1"].idxmin()
    axes = fitted[best].plot(arms=range(3))
    for a in axes:
        a.set_xlim(0, 60)
    axes[0].figure.suptitle(f"{best}: HeartSteps test participants, first 60 decision "
                            "points", fontsize="medium")
    axes[0].figure.savefig(out / "forecast_heartsteps.png", dpi=100)
    plt.close("all")


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    synthetic(out)
    heartsteps(out)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "_generated")
