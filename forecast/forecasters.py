"""Next-state forecasters: one interface over any scikit-learn regressor."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from sklearn.base import BaseEstimator, clone
from sklearn.ensemble import HistGradientBoostingRegressor
from sklearn.linear_model import LinearRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.validation import check_is_fitted
from threadpoolctl import threadpool_limits

from markovtest import Panel

from ._trees import hgb_predict
from .regressors import ARXRegressor, KNNRegressor, _check_positive_int
from .windows import WindowLayout, sliding_windows

__all__ = ["ARXForecaster", "GBMForecaster", "KNNForecaster", "NextStateForecaster"]

Target = Literal["level", "change"]


class NextStateForecaster(BaseEstimator):
    """Forecast ``s[t+1]`` from a window of states and actions with any regressor.

    The window (see :class:`~forecast.WindowLayout`) holds the last ``history`` states, the
    last ``history - 1`` actions, the candidate action ``a[t]``, optional static features
    and an optional step index. Forecasts are clipped to [0, 1].

    Parameters
    ----------
    regressor : scikit-learn regressor, optional
        Any estimator with ``fit``/``predict``; default ``LinearRegression()``.
    history : int, default=7
        Number of past states (the paper uses 7 on synthetic data).
    action_history : bool, default=True
        Include the past actions.
    features : tuple of str, default=()
        Static features of the panel to use.
    step_index : bool, default=False
        Include the step index t.
    target : {"level", "change"}, default="level"
        Learn ``s[t+1]`` or the change ``s[t+1] - s[t]`` (then ``s[t]`` is added back).
    clip : bool, default=True
        Clip forecasts to [0, 1].

    Attributes
    ----------
    regressor_ : estimator
        The fitted regressor (a clone of ``regressor``).
    layout_ : WindowLayout
        The input columns.
    n_train_ : int
        Number of training windows.

    See Also
    --------
    ARXForecaster, GBMForecaster, KNNForecaster : The three built-in models.

    Examples
    --------
    >>> from sklearn.linear_model import Ridge
    >>> from forecast import NextStateForecaster
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> panel = simulate_agents(make_agents(30, random_state=0), random_state=0)
    >>> f = NextStateForecaster(Ridge(alpha=1.0), history=3).fit(panel)
    >>> f.layout_.names
    ['s[t]', 's[t-1]', 's[t-2]', 'a[t-1]', 'a[t-2]', 'a[t]']
    >>> f.predict_next([[0.5, 0.5, 0.5, 0, 0, 1]]).shape
    (1,)
    """

    def __init__(self, regressor: Any = None, history: int = 7, action_history: bool = True,
                 features: tuple[str, ...] = (), step_index: bool = False,
                 target: Target = "level", clip: bool = True) -> None:
        self.regressor = regressor
        self._set_window(history, action_history, features, step_index, target, clip)

    def _set_window(self, history: int, action_history: bool, features: tuple[str, ...],
                    step_index: bool, target: Target, clip: bool) -> None:
        """Store the window's parameters (each subclass's ``__init__`` sets only its own)."""
        self.history = history
        self.action_history = action_history
        self.features = features
        self.step_index = step_index
        self.target = target
        self.clip = clip

    def _make_regressor(self, layout: WindowLayout) -> Any:
        return clone(self.regressor) if self.regressor is not None else LinearRegression()

    def _fit_regressor(self, regressor: Any, Xm: np.ndarray, target: np.ndarray) -> Any:
        return regressor.fit(Xm, target)

    def _layout(self) -> WindowLayout:
        if self.target not in ("level", "change"):
            raise ValueError(f"target must be 'level' or 'change'; got {self.target!r}")
        feats = (self.features,) if isinstance(self.features, str) else tuple(self.features)
        return WindowLayout(self.history, self.action_history, feats, self.step_index)

    def fit(self, X: Panel | Any, y: Any = None) -> NextStateForecaster:
        """Fit on every sliding window of a panel, or on a design matrix and target.

        Parameters
        ----------
        X : markovtest.Panel or array-like of shape (n_windows, n_columns)
            A panel of states in [0, 1] with actions, or windows already built (columns in
            the order of :attr:`WindowLayout.names`).
        y : array-like of shape (n_windows,), optional
            The next states ``s[t+1]``, when ``X`` is a matrix.

        Returns
        -------
        self

        Raises
        ------
        ValueError
            If the panel lacks actions or features, holds states outside [0, 1], has no
            window of ``history + 1`` steps, or the matrix has the wrong number of columns.
        """
        layout = self._layout()
        if isinstance(X, Panel):
            if y is not None:
                raise ValueError("y must not be given with a panel (targets come from it)")
            w = sliding_windows(X, layout)
            Xm, target = w.X, w.y
        else:
            if y is None:
                raise ValueError("y is required when X is a matrix of windows")
            Xm = self._check_matrix(X, layout)
            target = np.asarray(y, dtype=float)
            if target.shape != (len(Xm),):
                raise ValueError(f"y must have shape ({len(Xm)},); got {target.shape}")
            if np.isnan(target).any():
                raise ValueError("y contains NaN")
        if self.target == "change":
            target = target - Xm[:, 0]
        self.layout_ = layout
        self.regressor_ = self._fit_regressor(self._make_regressor(layout), Xm, target)
        self.n_train_ = len(Xm)
        return self

    @staticmethod
    def _check_matrix(X: Any, layout: WindowLayout) -> np.ndarray:
        Xm = np.asarray(X, dtype=float)
        if Xm.ndim != 2 or Xm.shape[1] != len(layout.names):
            raise ValueError(
                f"X must have {len(layout.names)} columns ({', '.join(layout.names)}); got "
                f"shape {Xm.shape}"
            )
        if np.isnan(Xm).any():
            row, col = np.argwhere(np.isnan(Xm))[0]
            raise ValueError(f"X contains NaN (row {row}, column {layout.names[col]!r})")
        return Xm

    def predict_next(self, X: Any) -> np.ndarray:
        """Forecast ``s[t+1]`` for each row of a design matrix.

        Parameters
        ----------
        X : array-like of shape (n, n_columns)
            Windows in the order of ``layout_.names``.

        Returns
        -------
        numpy.ndarray of shape (n,)
            Forecasts, clipped to [0, 1] unless ``clip=False``.

        Raises
        ------
        ValueError
            If X has the wrong number of columns or holds NaN.
        """
        check_is_fitted(self, "regressor_")
        Xm = self._check_matrix(X, self.layout_)
        return self._predict(Xm)

    def _regress(self, Xm: np.ndarray) -> np.ndarray:
        """The fitted regressor's predictions for a validated design matrix."""
        return np.asarray(self.regressor_.predict(Xm), dtype=float)

    def _predict(self, Xm: np.ndarray) -> np.ndarray:
        """predict_next without validation (the rollout's hot path)."""
        out = self._regress(Xm)
        if self.target == "change":
            out = out + Xm[:, 0]
        return np.clip(out, 0.0, 1.0) if self.clip else out


class ARXForecaster(NextStateForecaster):
    """Linear autoregression with the action, features and state x action interactions.

    The regressor is :class:`~forecast.ARXRegressor` with every state lag interacted with
    the candidate action ``a[t]`` (``interactions=True``): the action's effect may depend
    on the current level.

    Parameters
    ----------
    history : int, default=7
    action_history : bool, default=True
    features : tuple of str, default=()
    step_index : bool, default=False
    target : {"level", "change"}, default="level"
    interactions : bool, default=True
        Add ``s[t-j] * a[t]`` for every state lag.
    alpha : float, default=0.0
        Ridge penalty.
    clip : bool, default=True

    Examples
    --------
    >>> from forecast import ARXForecaster
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> panel = simulate_agents(make_agents(60, random_state=0), random_state=0)
    >>> f = ARXForecaster(history=2).fit(panel)
    >>> f.regressor_.coef_.shape   # 2 states, 1 past action, a[t], 2 interactions
    (6,)
    """

    def __init__(self, history: int = 7, action_history: bool = True,
                 features: tuple[str, ...] = (), step_index: bool = False,
                 target: Target = "level", interactions: bool = True, alpha: float = 0.0,
                 clip: bool = True) -> None:
        self._set_window(history, action_history, features, step_index, target, clip)
        self.interactions = interactions
        self.alpha = alpha

    def _make_regressor(self, layout: WindowLayout) -> Any:
        cols = tuple(range(layout.history)) if self.interactions else ()
        return ARXRegressor(action_column=layout.action_column, interaction_columns=cols,
                            alpha=self.alpha)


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


class KNNForecaster(NextStateForecaster):
    """k nearest neighbours on standardised windows (scaler + exact k-d tree search).

    The regressor is ``make_pipeline(StandardScaler(), KNNRegressor(...))``: the same
    neighbours and predictions as scikit-learn's ``KNeighborsRegressor`` on the scaled
    windows, found by numba k-d trees (see :class:`~forecast.KNNRegressor`, which also
    says how equally distant windows are chosen): one tree per pattern of the window's
    actions (``grouped_columns``), in coordinates that fold the state lags, which move
    together, into their level and the length of the rest (``correlated_columns``).

    Parameters
    ----------
    history : int, default=7
    action_history : bool, default=True
    features : tuple of str, default=()
    step_index : bool, default=False
    target : {"level", "change"}, default="change"
    n_neighbors : int, default=10
    weights : {"uniform", "distance"}, default="distance"
    clip : bool, default=True

    Examples
    --------
    >>> from forecast import KNNForecaster
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> panel = simulate_agents(make_agents(30, random_state=0), random_state=0)
    >>> KNNForecaster(history=3).fit(panel).predict_next([[0.5, 0.52, 0.54, 0, 0, 0]]).round(2)
    array([0.48])
    """

    def __init__(self, history: int = 7, action_history: bool = True,
                 features: tuple[str, ...] = (), step_index: bool = False,
                 target: Target = "change", n_neighbors: int = 10, weights: str = "distance",
                 clip: bool = True) -> None:
        self._set_window(history, action_history, features, step_index, target, clip)
        self.n_neighbors = n_neighbors
        self.weights = weights

    def _make_regressor(self, layout: WindowLayout) -> Any:
        # speed only, never the result: the rows are grouped by their 0/1 actions (past and
        # candidate), and the state lags, which move together, are indexed by their level
        # and the length of the rest
        return make_pipeline(StandardScaler(), KNNRegressor(
            n_neighbors=self.n_neighbors, weights=self.weights, leaf_size=192,
            correlated_columns=tuple(range(layout.history)) if layout.history > 1 else (),
            grouped_columns=tuple(range(layout.history, layout.action_column + 1))))
