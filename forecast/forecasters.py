"""Next-state forecasters: one interface over any scikit-learn regressor."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from sklearn.base import BaseEstimator, clone
from sklearn.linear_model import LinearRegression
from sklearn.utils.validation import check_is_fitted

from markovtest import Panel

from .windows import WindowLayout, sliding_windows

__all__ = ["ForecasterKind", "NextStateForecaster", "Target"]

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


@dataclass(frozen=True)
class ForecasterKind:
    """What tari needs to know of a forecaster kind: one entry of :data:`forecast.FORECASTERS`.

    Attributes
    ----------
    forecaster : type
        The :class:`NextStateForecaster` subclass.
    compile_rollout : callable
        ``compile_rollout(forecaster, regressor, width)``: the compiled rollout's kernel and
        the fitted model's arrays, or None where this kind does not compile that regressor
        (the rollout then loops on ``predict``).
    fitted_checks : mapping
        The checks of a model file's fitted estimators, by estimator type:
        ``check(estimator, width)`` raises :class:`forecast.checks.NotTari`.

    Examples
    --------
    >>> from forecast import FORECASTERS
    >>> FORECASTERS["knn"].forecaster.__name__
    'KNNForecaster'
    """

    forecaster: type[NextStateForecaster]
    compile_rollout: Callable[[NextStateForecaster, Any, int], tuple[Any, ...] | None]
    fitted_checks: Mapping[type, Callable[[Any, int], None]]
