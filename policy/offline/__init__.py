"""policy.offline: policies judged on recorded data by counterfactual replay.

Replay of a policy against recorded trajectories (the paper's Methods 1 and 2) and the
evaluation report with the paper's metrics. Imports ``policy.core`` and the packages below
only.
"""

from .evaluation import evaluate
from .replay import ReplayTrace, check_replayable, replay
from .results import CriticalRule, EvaluationResults

__all__ = ["CriticalRule", "EvaluationResults", "ReplayTrace", "check_replayable", "evaluate",
           "replay"]
