"""Literal aliases for every string option of :mod:`policy`."""

from typing import Literal

#: Names accepted by :func:`policy.make_policy` (``tari simulate --policies``).
PolicyName = Literal["tari", "tari-oracle", "tari-plan", "tari-plan-oracle", "whittle",
                     "myopic", "round-robin", "random", "control"]
#: How TARI turns u and v into an index: u / v (the paper's) or u - v.
TARICompare = Literal["ratio", "difference"]
#: How :func:`policy.whittle_index` computes the indices.
WhittleSolver = Literal["exact", "bisection"]
#: The reward of a bin of the Whittle baseline (:class:`policy.WhittlePolicy`).
WhittleReward = Literal["share", "centre", "lower", "indicator"]
#: How the Whittle baseline fills unseen transitions (:class:`policy.WhittlePolicy`).
WhittleUnseen = Literal["pooled", "uniform", "stay"]
#: Forecaster kinds by name (:data:`forecast.FORECASTERS`).
ForecasterKind = Literal["arx", "gbm", "knn"]
#: How the synthetic experiment starts each arm's first window.
Warmup = Literal["passive", "pad"]
#: What the synthetic experiment's improvement is measured over.
ImprovementMetric = Literal["steps", "run-steps", "runs"]
#: What a replay does once a policy deviates from the record: fill in counterfactual states
#: (the paper's Method 1) or let the arm exit the replay after one counterfactual step (Method 2).
Deviation = Literal["fill", "exit"]
#: Test arms with gaps in a replay: excluded and listed, or their gaps filled by the model.
Gaps = Literal["exclude", "model"]
#: A missing action where the state was recorded: kept missing, or read as 0.
MissingAction = Literal["keep", "0"]
#: How TARI's plan policy turns the values of the call plans into an index.
PlanForm = Literal["once", "gain", "repeat", "wait", "price", "strict-price"]
#: What a call plan's value counts: steps until the first fall below the threshold, or steps
#: at or above it.
PlanValue = Literal["passage", "engaged"]
