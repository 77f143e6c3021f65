"""
From records to a weekly call list
==================================

The deployment path in Python: declare the columns and the state scale, fit a forecaster,
rank the arms by their TARI index, and look at the forecasts behind the top of the list.
The data are the paper's synthetic agents (their engagement decays and responds to
calls), stored as a programme would store them: seconds listened out of 120.
"""

# %%
# A programme's records: one row per mother and week.
import matplotlib.pyplot as plt
import numpy as np

from forecast import StateScale, rollout
from policy import Columns, fit_deployment, make_agents, rank_arms, simulate_agents
from policy.synthetic.agents import FEATURES

rec = simulate_agents(make_agents(400, random_state=0), n_steps=20, random_state=1)
df = rec.to_frame().rename(columns={"arm": "id", "step": "week", "state": "secs",
                                    "action": "called"})
df["secs"] = (df["secs"] * 120).round(1)
print(df.head())

# %%
# Fit a linear (ARX) forecaster on 8-week windows; the threshold is 30 seconds. The
# static ``feature_*`` columns (a noisy indicator of the agent's type, as registration data
# would be) lets the model tell people whose listening is pure noise from those whose
# engagement responds to a call: without it, the top of the list holds such people.
cols = Columns("id", "week", "secs", "called", features=FEATURES)
model, dep = fit_deployment(df, cols, StateScale(0, 120), forecaster="arx", history=8,
                            threshold=30)
print(dep.info, "threshold on [0, 1]:", dep.unit_threshold())

# %%
# This week's list: 2 % of the arms, best first, with the two forecasts behind each index.
now = dep.read(df)
calls = rank_arms(model, now, budget=0.02, threshold=dep.unit_threshold(), horizon=26)
print(calls.calls.to_string(index=False))
print("skipped:", len(calls.skipped))

# %%
# The forecasts behind the first three calls: engaged for ``steps_if_called`` weeks if
# called now, ``steps_if_not`` if never.
fig, axes = plt.subplots(1, 3, figsize=(10, 2.8), sharey=True, layout="constrained")
rows = [int(np.flatnonzero(now.arms == a)[0]) for a in calls.calls.arm[:3]]
for ax, i in zip(axes, rows, strict=True):
    t = np.arange(now.n_steps)
    ax.plot(t, now.states[i], "k-", label="record")
    for plan, style in (("act-once", "C2--"), ("never", "C1:")):
        p = rollout(model, now.subset([i]), plan, horizon=12).paths[0]
        ax.plot(np.arange(now.n_steps, now.n_steps + 12), p, style, label=plan)
    ax.axhline(dep.unit_threshold(), color="C3", lw=0.7)
    ax.set_title(f"arm {now.arms[i]}", fontsize="small")
axes[0].set_ylabel("engagement (share of 120 s)")
axes[0].legend(fontsize="x-small")
plt.show()

# %%
# Which forecaster?
# -----------------
# The synthetic agents come in three types, and a call cannot help the "random" ones
# (their listening is noise). Whom does each forecaster put on the list? With this little
# training data (400 people, 20 weeks) the flexible models mistake noise for a response:
# a single forecast step just below the threshold without a call makes ``steps_if_not``
# 1 and the index large. The linear model is the safer choice here; with more history
# (:doc:`/user_guide/scheduling`) the nearest-neighbour model does best.
types = rec.features["type"]
for kind in ("arx", "gbm", "knn"):
    m, d = fit_deployment(df, cols, StateScale(0, 120), forecaster=kind, history=8,
                          threshold=30)
    picked = rank_arms(m, d.read(df), budget=0.02, threshold=0.25, horizon=26).calls.arm
    print(f"{kind}: {types.loc[picked].value_counts().to_dict()}")
