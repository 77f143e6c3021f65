"""
Is walking Markovian? Testing the order of HeartSteps
=====================================================

A statistician's first question of panel data: how much of the past does the next state
depend on? This tutorial tests it on the bundled HeartSteps trial (37 people, 5 decision
points a day, steps walked in the 30 minutes after each), the way
:func:`markovtest.select_order` is meant to be used.
"""

# %%
# Load the data and make the state binary: 1 = at least 100 steps in the 30 minutes
# (a moderate-walking cadence; about half the observations).
from markovtest import discretize, select_order
from markovtest.datasets import load_heartsteps

panel = load_heartsteps()
print(panel)
binary = discretize(panel, threshold=100)
print("share engaged:", round(float((binary.states == 1).sum() / (binary.states >= 0).sum()), 3))

# %%
# Compare orders 1..7 on a common sample (every order is fitted on the same targets, those
# with 7 observed predecessors), with the current suggestion as context, and with
# held-out likelihood from 5 folds of people.
res = select_order(binary, max_order=7, action_context="current", cv=5, random_state=0)
print(res.table[["n_params", "llf", "aic", "bic", "p_g2", "cv_rel_nll_improvement"]]
      .round(3).to_string())
print("selected:", res.selected)

# %%
# The in-sample improvement grows with the order, as it must; the held-out one does not.
# BIC prefers independence, AIC and the G² test a longer memory: the bump at order 5 is
# the daily rhythm (5 decision points a day).
ax = res.plot()
