"""The tuning runs behind TARI's forecaster (docs/reproduction/synthetic/forecast_tuning.txt).

Gradient boosting on the paper's synthetic forecast protocol (policy.synthetic.reproduce.
forecast_protocol: 3,200 training and 800 validation agents with the training noise,
1,000 test agents with the test noise, random agents left out, h = 7, the per-type
feature), one reading changed at a time; the choice is made on the validation arms.
Minutes of CPU; not run by the docs build:

    python docs/scripts/forecast_tuning.py docs/reproduction/synthetic
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.ensemble import HistGradientBoostingRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

from forecast import NextStateForecaster, walk_forward
from forecast.windows import sliding_windows
from policy.synthetic.agents import FEATURES
from policy.synthetic.reproduce import forecast_protocol

H = 7


def add_differences(X: np.ndarray) -> np.ndarray:
    """The window plus its first differences s[t-j] - s[t-j-1]."""
    X = np.asarray(X, dtype=float)
    return np.hstack([X, X[:, : H - 1] - X[:, 1:H]])


class TrendForecaster(NextStateForecaster):
    """Learns s[t+1] - (2 s[t] - s[t-1]): the change beyond the last step's trend."""

    def fit(self, X, y=None):  # noqa: D102
        layout = self._layout()
        w = sliding_windows(X, layout)
        self.layout_ = layout
        self.regressor_ = clone(self.regressor).fit(w.X, w.y - (2 * w.X[:, 0] - w.X[:, 1]))
        self.n_train_ = len(w.X)
        return self

    def _predict(self, Xm):
        return np.clip(self.regressor_.predict(Xm) + 2 * Xm[:, 0] - Xm[:, 1], 0, 1)


def hgb(**changes):
    kw = dict(max_iter=300, learning_rate=0.1, max_leaf_nodes=31, random_state=0,
              early_stopping=False)
    kw.update(changes)
    return HistGradientBoostingRegressor(**kw)


def es(**changes):
    """scikit-learn's own early stopping (20 % of the training windows held out)."""
    return hgb(max_iter=1000, early_stopping=True, validation_fraction=0.2,
               n_iter_no_change=20, **changes)


CANDIDATES = {
    "change, 31 leaves, 300 it, lr 0.1 (GBMForecaster's default)": (hgb(), "change"),
    "level, 31 leaves": (hgb(), "level"),
    "change, depth 3, lr 0.05, early stopping": (es(max_depth=3, learning_rate=0.05), "change"),
    "change, depth 6, lr 0.05, early stopping": (es(max_depth=6, learning_rate=0.05), "change"),
    "change, 600 it, lr 0.05": (hgb(max_iter=600, learning_rate=0.05), "change"),
    "change, 63 leaves": (hgb(max_leaf_nodes=63), "change"),
    "change, 63 leaves, 600 it": (hgb(max_leaf_nodes=63, max_iter=600), "change"),
    "change, 127 leaves (TARI's)": (hgb(max_leaf_nodes=127), "change"),
    "change, 255 leaves, 200 it": (hgb(max_leaf_nodes=255, max_iter=200), "change"),
    "change + first differences as inputs": (
        make_pipeline(FunctionTransformer(add_differences), hgb()), "change"),
    "trend (s[t+1] - 2 s[t] + s[t-1])": (hgb(), "trend"),
}


def main(out: Path) -> None:
    data = forecast_protocol()

    def not_random(p):
        return p.subset(p.features["type"].to_numpy() != "random")

    rows = {}
    for name, (reg, target) in CANDIDATES.items():
        t0 = time.perf_counter()
        f = (TrendForecaster(reg, features=FEATURES) if target == "trend" else
             NextStateForecaster(reg, features=FEATURES, target=target)).fit(data["train"])
        rv, rt = walk_forward(f, not_random(data["val"])), walk_forward(f, not_random(data["test"]))
        rows[name] = {"val MAE@1": rv.mae_1, "val MAE@end": rv.mae_end,
                      "test MAE@1": rt.mae_1, "test MAE@end": rt.mae_end,
                      "fit s": time.perf_counter() - t0}
        print(name, rows[name], flush=True)
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "gradient boosting"
    out.mkdir(parents=True, exist_ok=True)
    (out / "forecast_tuning.txt").write_text(table.to_string(float_format=lambda v: f"{v:.4f}")
                                             + "\n")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("."))
