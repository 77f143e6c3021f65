"""GridSearchCV of a forecaster on the bundled HeartSteps data (docs/user_guide/tuning.rst;
``tari fit --forecaster auto`` on the same data is run by real_data.py)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pandas as pd
from sklearn.model_selection import GridSearchCV

from forecast import ArmKFold, KNNForecaster, RolloutScorer, StateScale
from markovtest.datasets import load_heartsteps
from policy import Columns, read_panel


def heartsteps() -> object:
    """HeartSteps as tari fit reads it: log(1 + steps) / log(1 + 6000), missing send = 0."""
    columns = Columns("user.index", "decision.index", "jbsteps30", "send")
    return read_panel(load_heartsteps(as_frame=True), columns, StateScale(0, 6000, True), "0")


def grid_search(out: Path) -> None:
    panel = heartsteps()
    search = GridSearchCV(
        KNNForecaster(), {"history": [2, 5, 10], "n_neighbors": [10, 50]},
        cv=ArmKFold(3, random_state=0), scoring=RolloutScorer(horizon=52, origin_history=10))
    t0 = time.process_time()
    search.fit(panel)
    cpu = time.process_time() - t0
    res = pd.DataFrame(search.cv_results_)
    table = pd.DataFrame({
        "history": res["param_history"], "n_neighbors": res["param_n_neighbors"],
        "MAE (52 steps)": -res["mean_test_score"], "sd over folds": res["std_test_score"],
        "rank": res["rank_test_score"]})
    text = "\n".join([
        f">>> search.best_params_\n{search.best_params_}",
        ">>> table   # from search.cv_results_",
        table.to_string(index=False, float_format=lambda v: f"{v:.4f}"),
        f"({cpu:.0f} s of CPU)"])
    (out / "tuning_grid.txt").write_text(text + "\n")


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    grid_search(out)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "_generated")
