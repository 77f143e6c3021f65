"""policy: TARI, the Whittle index, baselines and simulations."""

from .calls import CallList, rank_arms, resolve_budget, score_arms, select_calls
from .deployment import Columns, Deployment, fit_deployment, load_deployment, read_panel
from .evaluation import CriticalRule, EvaluationResults, evaluate
from .policies import (
    ControlPolicy,
    MyopicPolicy,
    Policy,
    RandomPolicy,
    RoundRobinPolicy,
    TARIOraclePolicy,
    TARIPolicy,
    WhittlePolicy,
    make_policy,
)
from .simulation import SimulationResults, simulate
from .synthetic import (
    AGENT_TYPES,
    FEATURES,
    SyntheticAgents,
    SyntheticConfig,
    feature_columns,
    make_agents,
    simulate_agents,
)
from .tari import TARIIndex, select_top, tari_index
from .whittle import WhittleResults, whittle_index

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
    "select_top",
    "simulate",
    "simulate_agents",
    "tari_index",
    "whittle_index",
]
