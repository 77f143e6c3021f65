"""A programme's files for the tests: a long-format history and the flags that read it."""

import numpy as np
import pandas as pd

COLS = ["--arm", "id", "--time", "week", "--state", "secs", "--action", "called",
        "--state-scale", "0", "120"]


def history_frame(n_arms=30, n_steps=16, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n_arms):
        s = 110.0 - rng.integers(0, 8) * np.arange(n_steps) + rng.normal(0, 4, n_steps)
        for t in range(n_steps):
            rows.append({"id": f"m{i:03d}", "week": t, "secs": float(np.clip(s[t], 0, 120)),
                         "called": int(rng.random() < 0.05)})
    return pd.DataFrame(rows)
