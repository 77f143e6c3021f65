"""forecast: next-state forecasters behind one interface, batched rollout, walk-forward tests."""

from .arx import ARXForecaster
from .evaluation import WalkForwardResults, walk_forward
from .forecasters import NextStateForecaster
from .gbm import GBMForecaster
from .knn import KNNForecaster
from .model_selection import ArmKFold, ForecasterSelection, RolloutScorer, select_forecaster
from .persistence import load_model, save_model
from .registry import FORECASTERS, make_forecaster
from .regressors import ARXRegressor, KNNRegressor
from .rollout import RolloutResults, StartWindows, rollout, start_windows, window_status
from .scale import StateScale
from .windows import WindowLayout, Windows, sliding_windows, split_arms

__all__ = [
    "ARXForecaster",
    "ArmKFold",
    "FORECASTERS",
    "ARXRegressor",
    "ForecasterSelection",
    "GBMForecaster",
    "StartWindows",
    "KNNForecaster",
    "KNNRegressor",
    "NextStateForecaster",
    "RolloutResults",
    "RolloutScorer",
    "StateScale",
    "WalkForwardResults",
    "WindowLayout",
    "Windows",
    "start_windows",
    "window_status",
    "load_model",
    "make_forecaster",
    "rollout",
    "save_model",
    "select_forecaster",
    "sliding_windows",
    "split_arms",
    "walk_forward",
]
