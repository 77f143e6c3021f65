"""policy: TARI, the Whittle index, baselines and simulations."""

from .policies import (
    ControlPolicy,
    MyopicPolicy,
    Policy,
    RandomPolicy,
    RoundRobinPolicy,
    TARIPolicy,
    WhittlePolicy,
    make_policy,
)
from .simulation import SimulationResults, simulate
from .synthetic import (
    AGENT_TYPES,
    SyntheticAgents,
    SyntheticConfig,
    make_agents,
    simulate_agents,
)
from .tari import TARIIndex, select_top, tari_index
from .whittle import WhittleResult, whittle_index

__all__ = [
    "AGENT_TYPES",
    "ControlPolicy",
    "MyopicPolicy",
    "Policy",
    "RandomPolicy",
    "RoundRobinPolicy",
    "SimulationResults",
    "SyntheticAgents",
    "SyntheticConfig",
    "TARIIndex",
    "TARIPolicy",
    "WhittlePolicy",
    "WhittleResult",
    "make_agents",
    "make_policy",
    "select_top",
    "simulate",
    "simulate_agents",
    "tari_index",
    "whittle_index",
]
