"""policy: whom to act on when actions are scarce.

Four rooms: :mod:`policy.core` (TARI, the Whittle index, the baselines), :mod:`policy.synthetic`
(the paper's experiment), :mod:`policy.offline` (counterfactual evaluation on recorded data)
and :mod:`policy.deploy` (the weekly call list). The names below are re-exported from them.
"""

from policy.core import (
    ControlPolicy,
    MyopicPolicy,
    Policy,
    RandomPolicy,
    RoundRobinPolicy,
    TARIIndex,
    TARIOraclePolicy,
    TARIPolicy,
    WhittlePolicy,
    WhittleResults,
    make_policy,
    resolve_budget,
    select_top,
    tari_index,
    whittle_index,
)
from policy.deploy import (
    CallList,
    Columns,
    Deployment,
    fit_deployment,
    load_deployment,
    rank_arms,
    read_panel,
    score_arms,
    select_calls,
    select_deployment,
)
from policy.offline import CriticalRule, EvaluationResults, evaluate
from policy.synthetic import (
    AGENT_TYPES,
    FEATURES,
    SimulationResults,
    SyntheticAgents,
    SyntheticConfig,
    feature_columns,
    make_agents,
    simulate,
    simulate_agents,
)

__all__ = [
    "AGENT_TYPES",
    "FEATURES",
    "CallList",
    "Columns",
    "ControlPolicy",
    "CriticalRule",
    "Deployment",
    "EvaluationResults",
    "MyopicPolicy",
    "Policy",
    "RandomPolicy",
    "RoundRobinPolicy",
    "SimulationResults",
    "SyntheticAgents",
    "SyntheticConfig",
    "TARIIndex",
    "TARIOraclePolicy",
    "TARIPolicy",
    "WhittlePolicy",
    "WhittleResults",
    "evaluate",
    "feature_columns",
    "fit_deployment",
    "load_deployment",
    "make_agents",
    "make_policy",
    "rank_arms",
    "read_panel",
    "resolve_budget",
    "score_arms",
    "select_calls",
    "select_deployment",
    "select_top",
    "simulate",
    "simulate_agents",
    "tari_index",
    "whittle_index",
]
