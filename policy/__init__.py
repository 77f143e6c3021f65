"""policy: TARI, the Whittle index, baselines and simulations."""

from .synthetic import AGENT_TYPES, SyntheticAgents, SyntheticConfig, make_agents, simulate
from .whittle import WhittleResult, whittle_index

__all__ = [
    "AGENT_TYPES",
    "SyntheticAgents",
    "SyntheticConfig",
    "WhittleResult",
    "make_agents",
    "simulate",
    "whittle_index",
]
