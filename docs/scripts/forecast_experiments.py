"""Generate the outputs of docs/user_guide/forecasting.rst (run by conf.py at each build).

Synthetic data, the paper's protocol (policy.synthetic.reproduce.forecast_protocol): trajectories of
52 steps, history h = 7, agents with the training noise for training and validation (64 %
and 16 % of all agents), agents with the higher test noise for testing (20 %), random
agents excluded from the errors; every model sees the noisy per-type feature. HeartSteps:
participants split 64/16/20 by arm.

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
    split_arms,
    walk_forward,
)
from markovtest.datasets import load_heartsteps  # noqa: E402
from policy.synthetic.reproduce import (  # noqa: E402
    PAPER_FORECASTS,
    PROTOCOL,
    forecast_protocol,
    forecaster_models,
    forecaster_table,
)

SEEDS = {"heartsteps_split": 0}


def models(features: tuple[str, ...]) -> dict[str, object]:
    return {
        "ARX (level, interactions)": ARXForecaster(features=features),
        "GBM (change)": GBMForecaster(features=features),
        "GBM (level)": GBMForecaster(features=features, target="level"),
        "kNN (change, k=10)": KNNForecaster(features=features),
    }


def not_random(panel):
    return panel.subset(panel.features["type"].to_numpy() != "random")


def synthetic(out: Path) -> None:
    data = forecast_protocol()
    t0 = time.perf_counter()
    table = forecaster_table(simulate_calls=False)
    fitted = forecaster_models()
    lines = [
        f"synthetic agents: {data['train'].n_arms} train, {data['val'].n_arms} validation "
        f"(training noise), {data['test'].n_arms} test (test noise); errors exclude random "
        f"agents; h = 7; the per-type feature; protocol {PROTOCOL}",
        "",
        table.to_string(float_format=lambda v: f"{v:.4f}"),
        "",
        "paper (deep models, same protocol, test set):",
        PAPER_FORECASTS.to_string(float_format=lambda v: f"{v:.4f}"),
        f"paper's best: MAE@1 {PAPER_FORECASTS['MAE@1'].min():.4f} (Time2VecBiLSTM), "
        f"MAE@end {PAPER_FORECASTS['MAE@end'].min():.4f} (BiLSTM)",
        f"({time.perf_counter() - t0:.0f} s)",
    ]
    (out / "forecast_synthetic.txt").write_text("\n".join(lines) + "\n")

    best = table["test MAE@end"].idxmin()
    f = fitted[best].fit(data["train"])
    ptest = not_random(data["test"])
    res = walk_forward(f, ptest)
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
