"""Our own scikit-learn regressors (they pass ``check_estimator``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from markovtest.threads import in_parts

from . import _knn_kernels as knn_kern

__all__ = ["ARXRegressor", "KNNRegressor"]

# A batch runs on several threads (markovtest.threads.in_parts, parts handed out as threads
# free up) only when it holds at least this much work, counted as queries x training rows:
# about 20 ms of one thread's search in a rollout (4 ns a unit), where two threads' parts
# take half the time on an idle two-core machine and no longer than one thread when the
# other core is busy (benchmarks/bench_tari.py: 400 arms of the paper's C2 setting, 3.6e7,
# run on two)
PARALLEL_MIN_WORK = 5_000_000

# Largest magnitude the kNN leaf filter holds in float32 (training rows beyond it keep a
# float64 copy; a query beyond it skips the filter): squares of differences stay far below
# float32's largest value, 3.4e38, for up to a million columns.
FLOAT32_FILTER_MAX = 1e15

# Largest magnitude folded into the kNN trees' coordinates (sums of squares of up to a
# million such values stay finite): larger training rows get a plain tree, larger queries
# no pruning by the trees
FOLD_MAX = 1e150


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


class KNNRegressor(RegressorMixin, BaseEstimator):
    """Exact k-nearest-neighbour regression (Euclidean) with a numba k-d tree.

    The same neighbours and predictions as scikit-learn's
    :class:`~sklearn.neighbors.KNeighborsRegressor` with the Euclidean metric: the
    distances are computed as scikit-learn's k-d tree computes them (the squared differences
    summed over the columns in order), so the predictions agree to the last bit. Queries are
    answered by a k-d tree whose nodes are cut where a column separates its points most,
    searched depth first; a batch of many queries runs in parts on several threads. Three devices
    make the search faster and never change its answer (``benchmarks/bench_tari.py``):

    * **Grouped columns.** With ``grouped_columns`` (columns with few values: the 0/1
      actions of a window) the rows are grouped by their values there and each group gets
      its own tree over the other columns. A query searches its own group first and another
      only while that group's part of the distance could still let one of its rows in, so
      the trees and the distances of its own group's rows run over fewer columns.
    * **Correlated columns.** Columns that move together (the lags of one series) make a
      k-d tree's boxes loose. With ``correlated_columns`` the trees are built in other
      coordinates: those columns' leading principal component, the length of their other
      components, and the remaining columns as they are. Distances there are never larger
      than the true ones (a rotation keeps lengths; the difference of two lengths is at most
      the length of the difference), so they prune nodes.
    * **A float32 filter.** At a leaf, rows are first screened with a float32 copy of their
      columns; every row within a margin far above float32's rounding of the current k-th
      distance gets its exact distance (rows too large for float32 are kept in float64).

    **Ties.** When several training rows are equally far from a query, the rows with the
    lower training index are the neighbours: the answer is the k smallest ``(distance,
    row index)`` pairs, in that order, whatever the tree. scikit-learn has no such rule: its
    k-d tree and ball tree compute the same distances to the last bit but pick among equally
    distant rows in the order their traversal meets them, and its brute search computes
    ``|q|^2 - 2 q.x + |x|^2``, whose rounding (about 1e-15) decides among rows that are in
    fact equally far (even among exact copies). So the two agree on the neighbours except
    where the k-th and the (k+1)-th are equally far, and on the prediction except where,
    in addition, those rows' targets differ. Exact copies of training windows (runs at state
    0 or 1) make such ties common on engagement data (``benchmarks/bench_tari.py`` counts the TARI
    indices that differ from scikit-learn's k-d tree on the synthetic agents).

    Parameters
    ----------
    n_neighbors : int, default=5
        Number of neighbours.
    weights : {"uniform", "distance"}, default="uniform"
        ``"distance"`` weighs each neighbour by the inverse of its distance; a query that
        coincides with training rows gets the mean of their targets (as in scikit-learn).
    leaf_size : int, default=64
        Largest number of rows in a leaf of a tree (speed only, never the result).
    correlated_columns : tuple of int, default=()
        No columns, or at least two columns to fold into the trees' coordinates as above (speed
        only, never the result; not folded if a training value exceeds 1e150, where sums of
        squares could overflow).
    grouped_columns : tuple of int, default=()
        Columns to group the rows by, as above (speed only, never the result); none of them
        among ``correlated_columns``.
    max_groups : int, default=256
        The rows are grouped only if they take at most this many distinct values in
        ``grouped_columns`` (a query looks at every group's values); otherwise they form one
        group (``n_groups_`` says which).

    Attributes
    ----------
    n_features_in_ : int
    n_samples_fit_ : int
        Number of training rows.
    y_ : numpy.ndarray, shape (``n_samples_fit_``,)
        Training targets.
    n_groups_ : int
        Number of groups (1: not grouped).
    group_columns_ : numpy.ndarray of int
        The columns the rows are grouped by (empty when ``n_groups_`` is 1).
    group_values_ : numpy.ndarray, shape (``n_groups_``, n_grouped)
        Each group's values in them.
    group_roots_ : numpy.ndarray of int, shape (``n_groups_``,)
        Root node of each group's tree.
    group_separation_ : numpy.ndarray, shape (``n_groups_``,)
        Squared distance from each group's values to the nearest other group's (inf for a
        single group): a query with a group's values searches the others only if its k-th
        distance exceeds it.
    other_columns_ : numpy.ndarray of int
        The other columns, in order.
    tree_X_ : numpy.ndarray, shape (``n_samples_fit_``, ``n_features_in_``)
        Training rows in tree order (group by group).
    tree_other_ : numpy.ndarray, shape (``n_samples_fit_``, n_other)
        Their other columns.
    tree_rows_ : numpy.ndarray of float32 (or float64), shape (n_other, ``n_samples_fit_``)
        The same, one column per row: the leaf filter's copy.
    coords_columns_, coords_rest_ : numpy.ndarray of int
        The correlated columns and the rest, as positions among ``other_columns_``.
    coords_mean_ : numpy.ndarray, shape (n_correlated,)
        Mean of the correlated columns.
    coords_axes_ : numpy.ndarray, shape (n_correlated, n_correlated)
        Their principal axes (orthonormal rows), leading axis first.
    coords_scale_ : float
        Largest squared length of a training row plus that of ``coords_mean_`` (it sets
        the search's margin).
    tree_index_ : numpy.ndarray of int
        Training index of each row of ``tree_X_``.
    tree_nodes_ : numpy.ndarray of int, shape (n_nodes, 4)
        Start, end, left and right child (-1 at a leaf) of each node of the forest.
    tree_lo_, tree_hi_ : numpy.ndarray, shape (n_nodes, n_coords)
        Bounding box of each node's rows in the trees' coordinates.
    tree_depth_ : int
        Depth of the deepest tree.

    See Also
    --------
    forecast.KNNForecaster : The forecaster built on it.

    Examples
    --------
    >>> import numpy as np
    >>> from forecast import KNNRegressor
    >>> X = np.array([[0.0], [1.0], [2.0], [3.0]])
    >>> reg = KNNRegressor(n_neighbors=2).fit(X, [0.0, 10.0, 20.0, 30.0])
    >>> reg.predict([[1.4], [3.0]]).tolist()
    [15.0, 25.0]
    >>> dist, ind = reg.kneighbors([[1.5]])    # rows 1 and 2 are equally far: both kept
    >>> dist.tolist(), ind.tolist()
    ([[0.5, 0.5]], [[1, 2]])
    >>> one = KNNRegressor(n_neighbors=1).fit(X, [0.0, 10.0, 20.0, 30.0])
    >>> one.predict([[1.5]]).tolist()          # a tie: the lower training index wins
    [10.0]
    >>> rng = np.random.default_rng(0)
    >>> lags = np.cumsum(rng.normal(size=(200, 4)), axis=1)      # four correlated columns
    >>> acts = rng.integers(0, 2, size=(200, 2)).astype(float)   # two 0/1 columns
    >>> Xw = np.column_stack([lags, acts])
    >>> fast = KNNRegressor(correlated_columns=(0, 1, 2, 3), grouped_columns=(4, 5))
    >>> fast = fast.fit(Xw, lags[:, 0])
    >>> fast.n_groups_
    4
    >>> plain = KNNRegressor().fit(Xw, lags[:, 0])
    >>> bool((fast.kneighbors(Xw[:9])[1] == plain.kneighbors(Xw[:9])[1]).all())
    True
    """

    def __init__(self, n_neighbors: int = 5, weights: str = "uniform",
                 leaf_size: int = 64, correlated_columns: tuple[int, ...] = (),
                 grouped_columns: tuple[int, ...] = (), max_groups: int = 256) -> None:
        self.n_neighbors = n_neighbors
        self.weights = weights
        self.leaf_size = leaf_size
        self.correlated_columns = correlated_columns
        self.grouped_columns = grouped_columns
        self.max_groups = max_groups

    def fit(self, X: Any, y: Any) -> KNNRegressor:
        """Store the training rows in a forest of k-d trees.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,)

        Returns
        -------
        self

        Raises
        ------
        ValueError
            If ``n_neighbors``, ``leaf_size`` or ``max_groups`` is not a positive integer,
            ``weights`` is unknown, ``correlated_columns`` are not distinct columns of X
            (none, or at least two), ``grouped_columns`` are not distinct columns of X
            outside them, or X and y are not finite numbers of matching length.
        """
        _check_positive_int(self.n_neighbors, "n_neighbors")
        _check_positive_int(self.leaf_size, "leaf_size")
        _check_positive_int(self.max_groups, "max_groups")
        if self.weights not in ("uniform", "distance"):
            raise ValueError(f"weights must be 'uniform' or 'distance'; got {self.weights!r}")
        X, y = validate_data(self, X, y, y_numeric=True, dtype=np.float64)
        X = np.ascontiguousarray(X)
        corr = _check_columns(self.correlated_columns, X.shape[1])
        grouped = _check_columns(self.grouped_columns, X.shape[1], "grouped_columns", 1)
        if np.intersect1d(corr, grouped).size:
            raise ValueError(f"grouped_columns {self.grouped_columns!r} and "
                             f"correlated_columns {self.correlated_columns!r} overlap")
        values, group = np.zeros((1, 0)), np.zeros(X.shape[0], dtype=np.int64)
        if len(grouped):
            v, g = np.unique(X[:, grouped], axis=0, return_inverse=True)
            if len(v) <= self.max_groups:
                values, group = v, g.ravel()
            else:
                grouped = grouped[:0]
        other = np.setdiff1d(np.arange(X.shape[1]), grouped)
        sub = np.ascontiguousarray(X[:, other])
        top = float(np.abs(sub).max()) if sub.size else 0.0     # the largest magnitude
        if top > FOLD_MAX:
            corr = corr[:0]         # folding rows this large could overflow: a plain tree
        cols = np.searchsorted(other, corr)
        rest = np.setdiff1d(np.arange(len(other)), cols)
        mean, axes = np.zeros(len(cols)), np.zeros((len(cols), len(cols)))
        if len(cols):
            mean = sub[:, cols].mean(axis=0)
            vec = np.linalg.eigh((sub[:, cols] - mean).T @ (sub[:, cols] - mean))[1]
            axes = np.ascontiguousarray(vec[:, ::-1].T)     # leading axis first
        C = knn_kern.tree_coords(sub, cols, rest, mean, axes)
        perm, nodes, lo, hi, roots, depth = _forest(C, group, len(values), int(self.leaf_size))
        self.n_groups_ = len(values)
        self.group_columns_ = grouped
        self.group_values_ = np.ascontiguousarray(values, dtype=np.float64)
        self.group_roots_ = roots
        self.group_separation_ = _group_separation(self.group_values_)
        self.other_columns_ = other
        self.tree_X_ = np.ascontiguousarray(X[perm])
        self.tree_other_ = np.ascontiguousarray(sub[perm])
        # float32 holds every value up to 1e15 with room for its squares' sums
        self.tree_rows_ = np.ascontiguousarray(
            self.tree_other_.T, dtype=np.float32 if top <= FLOAT32_FILTER_MAX else np.float64)
        self.coords_columns_ = cols
        self.coords_rest_ = rest
        self.coords_mean_ = mean
        self.coords_axes_ = axes
        self.coords_scale_ = float(np.max((X * X).sum(axis=1)) + mean @ mean)
        self.tree_index_ = perm
        self.tree_nodes_ = nodes
        self.tree_lo_ = lo
        self.tree_hi_ = hi
        self.tree_depth_ = depth
        self.y_ = np.asarray(y, dtype=np.float64)
        self.n_samples_fit_ = X.shape[0]
        return self

    def kneighbors(self, X: Any, n_neighbors: int | None = None,
                   return_distance: bool = True) -> Any:
        """The nearest training rows of each query, nearest first (ties: lower index first).

        Parameters
        ----------
        X : array-like of shape (n_queries, n_features)
        n_neighbors : int, optional
            Defaults to ``n_neighbors`` of the estimator.
        return_distance : bool, default=True

        Returns
        -------
        dist : numpy.ndarray of shape (n_queries, n_neighbors)
            Euclidean distances (only with ``return_distance``).
        ind : numpy.ndarray of int, shape (n_queries, n_neighbors)
            Training row indices.

        Raises
        ------
        ValueError
            If ``n_neighbors`` exceeds the number of training rows.
        """
        check_is_fitted(self)
        k = self.n_neighbors if n_neighbors is None else n_neighbors
        _check_positive_int(k, "n_neighbors")
        if k > self.n_samples_fit_:
            raise ValueError(f"Expected n_neighbors <= n_samples_fit, but n_neighbors = {k}, "
                             f"n_samples_fit = {self.n_samples_fit_}")
        Q = np.ascontiguousarray(validate_data(self, X, reset=False, dtype=np.float64))
        parallel = Q.shape[0] * self.n_samples_fit_ >= PARALLEL_MIN_WORK and Q.shape[0] > 1
        rdist, ind = self._query(Q, int(k), parallel)
        if not return_distance:
            return ind
        return np.sqrt(rdist), ind

    def _query(self, Q: np.ndarray, k: int,
               parallel: bool) -> tuple[np.ndarray, np.ndarray]:
        """Squared distances and indices of the k nearest rows of each row of Q (the kernel,
        on parts of Q on several threads if ``parallel``: queries are independent)."""
        rdist = np.empty((Q.shape[0], k))
        ind = np.empty((Q.shape[0], k), dtype=np.int64)
        model = self._model()

        def run(lo: int, hi: int) -> None:
            knn_kern.query_serial(Q[lo:hi], model, k, rdist[lo:hi], ind[lo:hi])

        if parallel:
            in_parts(Q.shape[0], run)
        else:
            run(0, Q.shape[0])
        return rdist, ind

    def _model(self) -> tuple[Any, ...]:
        """The fitted search structure as the kernels take it (``knn_kern.query_serial``)."""
        start, end, left, right = (np.ascontiguousarray(c) for c in self.tree_nodes_.T)
        f32 = self.tree_rows_.dtype == np.float32
        n_filter = len(self.tree_rows_)
        # float32 rounds each value by 2^-24 of it: a row's filter distance is within
        # (n_filter + 8) 2^-24 of its float64 one relative to |q|^2 + |x|^2, plus underflow
        rel = max(1e-9, 4.0 * (n_filter + 8) * 2.0 ** -24) if f32 else 1e-9
        return (self.tree_X_, self.tree_other_, self.tree_rows_, self.tree_index_, start, end,
                left, right, self.tree_lo_, self.tree_hi_, self.tree_depth_, self.group_roots_,
                self.group_values_, self.group_columns_, self.other_columns_,
                self.group_separation_, self.coords_columns_, self.coords_rest_,
                self.coords_mean_, self.coords_axes_, FOLD_MAX, self.coords_scale_, rel,
                1e-28 * n_filter if f32 else 0.0,
                FLOAT32_FILTER_MAX if f32 else np.inf)

    def predict(self, X: Any) -> np.ndarray:
        """Mean (or inverse-distance weighted mean) of the neighbours' targets.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)

        Returns
        -------
        numpy.ndarray of shape (n_samples,)
        """
        dist, ind = self.kneighbors(X)
        y = self.y_.reshape(-1, 1)
        if self.weights == "uniform":   # scikit-learn's arithmetic, operation for operation
            return np.mean(y[ind], axis=1).ravel()
        with np.errstate(divide="ignore"):
            w = 1.0 / dist
        inf_mask = np.isinf(w)
        inf_row = np.any(inf_mask, axis=1)
        w[inf_row] = inf_mask[inf_row]
        return np.sum(y[ind, 0] * w, axis=1) / np.sum(w, axis=1)


def _group_separation(values: np.ndarray) -> np.ndarray:
    """Squared distance from each group's values to the nearest other group's (inf if none)."""
    d = ((values[:, None, :] - values[None, :, :]) ** 2).sum(axis=-1)
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1) if len(values) > 1 else np.full(len(values), np.inf)


def _forest(C: np.ndarray, group: np.ndarray, n_groups: int,
            leaf_size: int) -> tuple[Any, ...]:
    """One k-d tree per group over the rows of C: row order, nodes, boxes, roots, depth."""
    perms, nodes, los, his, roots = [], [], [], [], []
    n_rows = n_nodes = depth = 0
    for g in range(n_groups):
        rows = np.flatnonzero(group == g)
        perm, start, end, left, right, lo, hi, d = knn_kern.build_tree(
            np.ascontiguousarray(C[rows]), leaf_size)
        inner = left >= 0
        perms.append(rows[perm])
        nodes.append(np.column_stack([start + n_rows, end + n_rows,
                                      np.where(inner, left + n_nodes, -1),
                                      np.where(inner, right + n_nodes, -1)]))
        los.append(lo)
        his.append(hi)
        roots.append(n_nodes)
        n_rows += len(rows)
        n_nodes += len(start)
        depth = max(depth, int(d))
    return (np.concatenate(perms), np.ascontiguousarray(np.concatenate(nodes)),
            np.ascontiguousarray(np.concatenate(los)), np.ascontiguousarray(np.concatenate(his)),
            np.asarray(roots, dtype=np.int64), depth)


def _check_columns(cols: Any, width: int, name: str = "correlated_columns",
                   least: int = 2) -> np.ndarray:
    """Column indices as sorted int64: none, or at least ``least`` distinct columns of X."""
    items = (cols,) if isinstance(cols, (int, np.integer)) else tuple(cols)
    if any(isinstance(c, bool) or not isinstance(c, (int, np.integer)) for c in items):
        raise ValueError(f"{name} must be column indices; got {cols!r}")
    out = np.unique(np.asarray(items, dtype=np.int64))
    if (len(out) != len(items) or 0 < len(out) < least or (out < 0).any()
            or (out >= width).any()):
        many = "at least two distinct columns" if least == 2 else "distinct columns"
        raise ValueError(f"{name} must be none or {many} of X (0..{width - 1}); got {cols!r}")
    return out


def _check_positive_int(value: Any, name: str, allow_none: bool = False) -> None:
    if allow_none and value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer{' or None' if allow_none else ''}; "
                         f"got {value!r}")
