"""policy.core: the policies themselves and what every room shares.

TARI's index (batched Algorithm 1), the exact Whittle index and its kernels, the Whittle
baseline, myopic and the simple baselines behind one :class:`Policy` interface, the policy
factory, budgets and the Markdown report writer. Imports ``forecast`` and ``markovtest``
only; every other room of ``policy`` imports this one and never a sibling.
"""

from .base import Policy
from .baselines import ControlPolicy, RandomPolicy, RoundRobinPolicy
from .budget import check_budget, resolve_budget
from .exceptions import NonIndexableWarning
from .forecasting import MyopicPolicy, TARIOraclePolicy, TARIPolicy
from .plan_policy import PlanOraclePolicy, PlanPolicy
from .policies import POLICY_NAMES, make_policy
from .report import markdown_table
from .tari import TARIIndex, select_top, tari_index
from .whittle import WhittleResults, whittle_index
from .whittle_policy import WhittlePolicy

__all__ = [
    "POLICY_NAMES",
    "ControlPolicy",
    "MyopicPolicy",
    "NonIndexableWarning",
    "PlanOraclePolicy",
    "PlanPolicy",
    "Policy",
    "RandomPolicy",
    "RoundRobinPolicy",
    "TARIIndex",
    "TARIOraclePolicy",
    "TARIPolicy",
    "WhittlePolicy",
    "WhittleResults",
    "check_budget",
    "make_policy",
    "markdown_table",
    "resolve_budget",
    "select_top",
    "tari_index",
    "whittle_index",
]
