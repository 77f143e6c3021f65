"""markovtest: is a panel of trajectories Markovian, and of which order?

Order-h empirical transition counts over many arms, log-likelihoods, the Anderson–Goodman
tests of order h against h+1 and of one chain for all arms, order selection on a common
sample with held-out likelihood, and nested autoregressions for continuous states.
"""

from importlib.metadata import PackageNotFoundError, version

from .arx import ARXOrderResults, arx_order_test
from .chain import MarkovChainResults, fit_chain, read_chain
from .counts import TransitionCounts, transition_counts
from .covariates import (
    CovariateOrderResult,
    CovariateSelectionResults,
    covariate_order_test,
    covariate_select_order,
)
from .discretize import discretize
from .exceptions import ReducibleChainWarning, SparseTableWarning
from .goodness_of_fit import GoodnessOfFitResults, gof_test
from .heldout import heldout_loglik
from .homogeneity import HomogeneityResults, homogeneity_test
from .mtd import MTDResults, fit_mtd, mtd_table
from .order import MarkovTestResults, markov_test
from .panel import Panel, as_panel
from .selection import OrderSelectionResults, select_order
from .stationarity import StationarityResults, stationarity_test

try:
    __version__ = version("tari")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "ARXOrderResults",
    "CovariateOrderResult",
    "CovariateSelectionResults",
    "GoodnessOfFitResults",
    "HomogeneityResults",
    "MarkovChainResults",
    "MTDResults",
    "MarkovTestResults",
    "OrderSelectionResults",
    "ReducibleChainWarning",
    "SparseTableWarning",
    "StationarityResults",
    "Panel",
    "TransitionCounts",
    "arx_order_test",
    "as_panel",
    "covariate_order_test",
    "covariate_select_order",
    "discretize",
    "fit_chain",
    "fit_mtd",
    "gof_test",
    "heldout_loglik",
    "homogeneity_test",
    "markov_test",
    "mtd_table",
    "read_chain",
    "select_order",
    "stationarity_test",
    "transition_counts",
]
