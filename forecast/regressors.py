"""Our own scikit-learn regressors (they pass ``check_estimator``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

__all__ = ["ARXRegressor"]


class ARXRegressor(RegressorMixin, BaseEstimator):
    """Linear autoregression with an exogenous action and state x action interactions.

    Fits ``y = b0 + X b + (X[:, interactions] * X[:, action_column]) d`` by least squares
    (ridge when ``alpha > 0``; the intercept is not penalised). With the default
    arguments it is ordinary least squares on ``X``.

    Parameters
    ----------
    action_column : int, optional
        Column of the action; needed for interactions.
    interaction_columns : tuple of int, default=()
        Columns multiplied by the action as extra regressors (e.g. the state lags).
    alpha : float, default=0.0
        Ridge penalty.

    Attributes
    ----------
    coef_ : numpy.ndarray, shape (``n_features_in_ + len(interaction_columns)``,)
        Coefficients of the columns of X, then of the interactions.
    intercept_ : float
    n_features_in_ : int

    Examples
    --------
    >>> import numpy as np
    >>> from forecast import ARXRegressor
    >>> X = np.array([[0.2, 0], [0.4, 1], [0.6, 0], [0.8, 1], [0.5, 1]])
    >>> y = 0.1 + 0.5 * X[:, 0] + 0.3 * X[:, 0] * X[:, 1]
    >>> reg = ARXRegressor(action_column=1, interaction_columns=(0,)).fit(X, y)
    >>> np.round(reg.coef_, 6).tolist(), round(reg.intercept_, 6)
    ([0.5, 0.0, 0.3], 0.1)
    """

    def __init__(self, action_column: int | None = None,
                 interaction_columns: tuple[int, ...] = (), alpha: float = 0.0) -> None:
        self.action_column = action_column
        self.interaction_columns = interaction_columns
        self.alpha = alpha

    def _expand(self, X: np.ndarray) -> np.ndarray:
        cols = tuple(self.interaction_columns)
        if not cols:
            return X
        inter = X[:, list(cols)] * X[:, [int(self.action_column or 0)]]
        return np.hstack([X, inter])

    def fit(self, X: Any, y: Any) -> ARXRegressor:
        """Fit by (ridge) least squares.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,)

        Returns
        -------
        self
        """
        X, y = validate_data(self, X, y, y_numeric=True)
        if self.alpha < 0:
            raise ValueError(f"alpha must be >= 0; got {self.alpha!r}")
        if tuple(self.interaction_columns):
            if self.action_column is None:
                raise ValueError("interaction_columns need action_column")
            bad = [c for c in (*self.interaction_columns, self.action_column)
                   if not -X.shape[1] <= c < X.shape[1]]
            if bad:
                raise ValueError(
                    f"column {bad[0]} is outside X, which has {X.shape[1]} feature(s)"
                )
        Z = self._expand(np.asarray(X, dtype=float))
        z_mean, y_mean = Z.mean(axis=0), float(np.mean(y))
        Zc, yc = Z - z_mean, y - y_mean
        if self.alpha > 0:
            gram = Zc.T @ Zc + self.alpha * np.eye(Z.shape[1])
            coef = np.linalg.solve(gram, Zc.T @ yc)
        else:
            coef = np.linalg.lstsq(Zc, yc, rcond=None)[0]
        self.coef_ = coef
        self.intercept_ = y_mean - float(z_mean @ coef)
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Predict the target.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)

        Returns
        -------
        numpy.ndarray of shape (n_samples,)
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        # a row-wise sum, not a BLAS product: a row's forecast must not depend on the batch
        # it is computed in (rollout of many arms == loop over one arm), to the last bit
        return (self._expand(np.asarray(X, dtype=float)) * self.coef_).sum(axis=1) \
            + self.intercept_
