"""forecast: next-state forecasters behind one interface, batched rollout, walk-forward tests."""

from .evaluation import WalkForwardResults, walk_forward
from .forecasters import ARXForecaster, GBMForecaster, KNNForecaster, NextStateForecaster
from .persistence import load_model, save_model
from .registry import FORECASTERS, make_forecaster
from .regressors import ARXRegressor, KNNRegressor
from .rollout import History, RolloutResults, history_from_panel, history_status, rollout
from .scale import StateScale
from .windows import WindowLayout, Windows, sliding_windows, split_arms

__all__ = [
    "ARXForecaster",
    "FORECASTERS",
    "ARXRegressor",
    "GBMForecaster",
    "History",
    "KNNForecaster",
    "KNNRegressor",
    "NextStateForecaster",
    "RolloutResults",
    "StateScale",
    "WalkForwardResults",
    "WindowLayout",
    "Windows",
    "history_from_panel",
    "history_status",
    "load_model",
    "make_forecaster",
    "rollout",
    "save_model",
    "sliding_windows",
    "split_arms",
    "walk_forward",
]
