"""The gradient-boosted forecaster: its class, its compiled rollout and the checks of its
model files."""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.ensemble import HistGradientBoostingRegressor
from sklearn.ensemble._hist_gradient_boosting.binning import _BinMapper
from sklearn.ensemble._hist_gradient_boosting.common import PREDICTOR_RECORD_DTYPE
from sklearn.ensemble._hist_gradient_boosting.predictor import TreePredictor
from sklearn.pipeline import Pipeline
from threadpoolctl import threadpool_limits

from ._rollout_kernels import rollout_trees
from ._trees import hgb_predict, packed_trees
from .checks import expect, fitted_array
from .forecasters import ForecasterKind, NextStateForecaster, Target
from .regressors import ARXRegressor, _check_positive_int
from .windows import WindowLayout

__all__ = ["GBMForecaster"]


class GBMForecaster(NextStateForecaster):
    """Gradient-boosted trees (scikit-learn's HistGradientBoostingRegressor).

    Parameters
    ----------
    history : int, default=7
    action_history : bool, default=True
    features : tuple of str, default=()
    step_index : bool, default=False
    target : {"level", "change"}, default="change"
        Trees learn the action's effect far better as a change (see the user guide).
    max_iter : int, default=300
    learning_rate : float, default=0.1
    max_leaf_nodes : int, default=31
    random_state : int, default=0
    clip : bool, default=True
    n_threads : int or None, default=1
        OpenMP threads scikit-learn may use while fitting (None: as many as it finds).
        The fitter enters an OpenMP region at every tree node, so threads help only on a
        machine with idle cores and hurt badly on a shared one: fitting the synthetic
        experiment's model on 400 agents took 3.8 s on one thread and 178 s on two while
        other work ran on the machine (``benchmarks/bench_gbm_fit.py``). Prediction is a
        serial compiled loop either way.

    Examples
    --------
    >>> from forecast import GBMForecaster
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> panel = simulate_agents(make_agents(30, random_state=0), random_state=0)
    >>> GBMForecaster(history=3, max_iter=20).fit(panel).n_train_
    1470
    """

    def __init__(self, history: int = 7, action_history: bool = True,
                 features: tuple[str, ...] = (), step_index: bool = False,
                 target: Target = "change", max_iter: int = 300, learning_rate: float = 0.1,
                 max_leaf_nodes: int = 31, random_state: int = 0, clip: bool = True,
                 n_threads: int | None = 1) -> None:
        self._set_window(history, action_history, features, step_index, target, clip)
        self.max_iter = max_iter
        self.learning_rate = learning_rate
        self.max_leaf_nodes = max_leaf_nodes
        self.random_state = random_state
        self.n_threads = n_threads

    def _fit_regressor(self, regressor: Any, Xm: np.ndarray, target: np.ndarray) -> Any:
        _check_positive_int(self.n_threads, "n_threads", allow_none=True)
        if self.n_threads is None:
            return regressor.fit(Xm, target)
        with threadpool_limits(limits=int(self.n_threads), user_api="openmp"):
            return regressor.fit(Xm, target)

    def _regress(self, Xm: np.ndarray) -> np.ndarray:
        # the trees walked in one serial compiled loop: scikit-learn's own predict makes a
        # Python call and an OpenMP region per tree, which dominate on a rollout's small
        # batches (same results; benchmarks/bench_gbm_predict.py)
        return hgb_predict(self.regressor_, Xm)

    def _make_regressor(self, layout: WindowLayout) -> Any:
        return HistGradientBoostingRegressor(
            max_iter=self.max_iter, learning_rate=self.learning_rate,
            max_leaf_nodes=self.max_leaf_nodes, random_state=self.random_state,
            early_stopping=False,
        )


def _check_gbm(reg: HistGradientBoostingRegressor, n: int) -> None:
    d = reg.__dict__
    expect(type(d.get("_bin_mapper")) is _BinMapper
            and type(d.get("_loss")) is type(reg._get_loss(sample_weight=None)),
            "its HistGradientBoostingRegressor's binning or loss is not its own")
    expect(d.get("_preprocessor") is None and d.get("is_categorical_") is None
            and d.get("n_trees_per_iteration_") == 1, "its HistGradientBoostingRegressor "
            "has categorical features or several trees per iteration")
    fitted_array(reg, "_baseline_prediction", (1, 1))
    fitted_array(reg._bin_mapper, "is_categorical_", (n,), np.uint8)
    expect(not reg._bin_mapper.is_categorical_.any(), "its _BinMapper has categorical "
            "features")
    predictors = d.get("_predictors")
    expect(isinstance(predictors, list) and 1 <= len(predictors) <= reg.max_iter
            and len(predictors) == d.get("n_iter_", len(predictors)),
            "its HistGradientBoostingRegressor has no trees or more than max_iter")
    for it, trees in enumerate(predictors):
        expect(isinstance(trees, list) and len(trees) == 1
                and type(trees[0]) is TreePredictor, f"iteration {it} is not one tree")
        nodes = fitted_array(trees[0], "nodes", (None,), PREDICTOR_RECORD_DTYPE, finite=False)
        inner = np.flatnonzero(nodes["is_leaf"] == 0)
        # prediction (forecast._tree_kernels, or scikit-learn's) follows left/right from
        # node 0 without bounds checks: children come after their parent (so every path
        # ends) and inside the tree's own array
        expect(len(nodes) >= 1 and np.isin(nodes["is_leaf"], (0, 1)).all()
                and not nodes["is_categorical"].any()
                and (nodes["feature_idx"][inner] >= 0).all()
                and (nodes["feature_idx"][inner] < n).all()
                and (nodes["left"][inner] > inner).all() and (nodes["right"][inner] > inner).all()
                and (nodes["left"][inner] < len(nodes)).all()
                and (nodes["right"][inner] < len(nodes)).all(),
                f"tree {it} of its HistGradientBoostingRegressor points outside itself")


def _compile_rollout(forecaster: NextStateForecaster, reg: Any,
                    width: int) -> tuple[Any, ...] | None:
    """The tree rollout kernel and the packed trees of a fitted
    ``HistGradientBoostingRegressor`` that :func:`forecast._trees.pack_hgb` packs (numeric
    splits, one output, identity link), or None."""
    if isinstance(reg, ARXRegressor | Pipeline) or type(forecaster)._regress not in (
            NextStateForecaster._regress, GBMForecaster._regress):
        return None
    packed = packed_trees(reg)
    if packed is None or packed[0].shape[0] != width:
        return None
    return (rollout_trees, *packed)


#: The gradient-boosted kind (:data:`forecast.FORECASTERS`).
KIND = ForecasterKind(GBMForecaster, _compile_rollout, {HistGradientBoostingRegressor: _check_gbm})
