"""markovtest: is a panel of trajectories Markovian, and of which order?

Order-h empirical transition counts over many arms, log-likelihoods, the Anderson–Goodman
tests of order h against h+1 and of one chain for all arms, order selection on a common
sample with held-out likelihood, and nested autoregressions for continuous states.
"""

from importlib.metadata import PackageNotFoundError, version

from .arx import ARXOrderResults, arx_order_test
from .chain import MarkovChainResults, fit_chain, read_chain
from .counts import TransitionCounts, transition_counts
from .discretize import discretize
from .exceptions import SparseTableWarning
from .goodness_of_fit import GoodnessOfFitResults, gof_test
from .heldout import heldout_loglik
from .homogeneity import HomogeneityResults, homogeneity_test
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
    "GoodnessOfFitResults",
    "HomogeneityResults",
    "MarkovChainResults",
    "MarkovTestResults",
    "OrderSelectionResults",
    "SparseTableWarning",
    "StationarityResults",
    "Panel",
    "TransitionCounts",
    "arx_order_test",
    "as_panel",
    "discretize",
    "fit_chain",
    "gof_test",
    "heldout_loglik",
    "homogeneity_test",
    "markov_test",
    "read_chain",
    "select_order",
    "stationarity_test",
    "transition_counts",
]
