"""policy.synthetic: the paper's research experiment.

The synthetic agents (habit formers, motivation-based, random), policy comparisons on them
with confidence intervals, the reproduction of the paper's tables and the forecaster
protocol. Imports ``policy.core`` and the packages below only.
"""

from .agents import (
    AGENT_TYPES,
    FEATURES,
    SyntheticAgents,
    SyntheticConfig,
    feature_columns,
    make_agents,
    simulate_agents,
)
from .results import SimulationResults
from .simulation import simulate, simulate_grid, synthetic_forecaster

__all__ = [
    "AGENT_TYPES",
    "FEATURES",
    "SimulationResults",
    "SyntheticAgents",
    "SyntheticConfig",
    "feature_columns",
    "make_agents",
    "simulate",
    "simulate_agents",
    "simulate_grid",
    "synthetic_forecaster",
]
