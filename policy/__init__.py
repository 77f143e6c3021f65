"""policy: TARI, the Whittle index, baselines and simulations (the synthetic agents so far)."""

from .synthetic import AGENT_TYPES, SyntheticAgents, SyntheticConfig, make_agents, simulate

__all__ = ["AGENT_TYPES", "SyntheticAgents", "SyntheticConfig", "make_agents", "simulate"]
