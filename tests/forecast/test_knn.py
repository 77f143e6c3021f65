"""The exact k-d tree kNN against brute force and against scikit-learn's KNeighborsRegressor."""

import numpy as np
import pytest
from sklearn.neighbors import KNeighborsRegressor
from sklearn.utils.estimator_checks import parametrize_with_checks

from forecast import (
    KNNForecaster,
    KNNRegressor,
    load_model,
    regressors,
    save_model,
    sliding_windows,
)
from forecast import _knn_kernels as kern
from policy.synthetic import FEATURES


def brute_knn(X, Q, k):
    """Numpy twin of the kernels: squared distances summed column by column (in order), then
    the k smallest (distance, training index) pairs."""
    rd = np.zeros((len(Q), len(X)))
    for j in range(X.shape[1]):
        rd += (Q[:, j, None] - X[None, :, j]) ** 2
    ind = np.array([np.lexsort((np.arange(len(X)), row))[:k] for row in rd])
    return np.take_along_axis(rd, ind, axis=1), ind


def tree_query(X, Q, k, leaf_size, parallel, cols=()):
    """The kernels' answer, through a tree built as KNNRegressor.fit builds it (in the
    coordinates of ``cols`` when given), and checks of the tree's invariants."""
    reg = KNNRegressor(n_neighbors=1, leaf_size=leaf_size, correlated_columns=cols).fit(
        X, np.zeros(len(X)))
    start, end, left, right = (np.ascontiguousarray(c) for c in reg.tree_nodes_.T)
    rd = np.empty((len(Q), k))
    ind = np.empty((len(Q), k), dtype=np.int64)
    args = (np.ascontiguousarray(Q, dtype=float), reg.tree_X_, reg.tree_coords_,
            reg.tree_index_, start, end, left, right, reg.tree_lo_, reg.tree_hi_,
            reg.tree_depth_, k, reg.coords_columns_, reg.coords_rest_, reg.coords_mean_,
            reg.coords_axes_, reg.coords_scale_, rd, ind)
    if parallel:
        kern.query_parallel(*args, 7)
    else:
        kern.query_serial(*args)
    # the tree is a partition of the rows, and every box holds its rows' coordinates
    perm = reg.tree_index_
    assert sorted(perm.tolist()) == list(range(len(X)))
    np.testing.assert_array_equal(reg.tree_X_, X[perm])
    for node in range(len(start)):
        rows = reg.tree_coords_[:, start[node]:end[node]].T
        assert (rows >= reg.tree_lo_[node]).all() and (rows <= reg.tree_hi_[node]).all()
    return rd, ind


def tied_data(rng, n, m):
    """Rows on a coarse grid with binary columns and exact duplicates: many equal distances."""
    X = np.column_stack([rng.integers(0, 4, (n, 3)) / 4, rng.integers(0, 2, (n, 2))])
    X[n // 2:] = X[: n - n // 2]                # every row twice
    Q = np.column_stack([rng.integers(0, 4, (m, 3)) / 4, rng.integers(0, 2, (m, 2))])
    return np.ascontiguousarray(X), np.ascontiguousarray(Q)


@pytest.mark.parametrize("leaf_size", [1, 3, 16, 500])
@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("cols", [(), (0, 1, 2), (3, 0)])
def test_kernels_match_brute_force_with_ties(leaf_size, parallel, cols):
    # cols: a plain k-d tree, or one in bounding coordinates (the grid columns, or a binary
    # and a grid column folded together)
    rng = np.random.default_rng(leaf_size)
    X, Q = tied_data(rng, 300, 80)
    for k in (1, 7, 300):
        rd, ind = tree_query(X, Q, k, leaf_size, parallel, cols)
        ref_d, ref_i = brute_knn(X, Q, k)
        np.testing.assert_array_equal(ind, ref_i)
        np.testing.assert_array_equal(rd, ref_d)
    cont = rng.normal(size=(400, 6))
    cont[:, 1:4] += cont[:, [0]] * 3               # correlated columns, as state lags are
    for c in ((), (0, 1, 2, 3), (1, 5)):
        rd, ind = tree_query(cont, cont[:50] + 0.01, 5, leaf_size, parallel, c)
        ref_d, ref_i = brute_knn(cont, cont[:50] + 0.01, 5)
        np.testing.assert_array_equal(ind, ref_i)
        np.testing.assert_array_equal(rd, ref_d)


def test_tree_coords_bound_the_distance_from_below():
    """Numpy twin of kern.tree_coords: rotate the columns onto the axes, keep the first
    coordinate and the length of the rest; distances there never exceed the true ones."""
    rng = np.random.default_rng(3)
    X = rng.normal(size=(500, 5))
    X[:, 1:3] += 2 * X[:, [0]]
    reg = KNNRegressor(correlated_columns=(0, 1, 2)).fit(X, np.zeros(500))
    axes, mean = reg.coords_axes_, reg.coords_mean_
    np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-12)
    z = (X[:, :3] - mean) @ axes.T
    twin = np.column_stack([z[:, 0], np.linalg.norm(z[:, 1:], axis=1), X[:, 3:]])
    C = reg.tree_coords_.T[np.argsort(reg.tree_index_)]
    np.testing.assert_allclose(C, twin, rtol=0, atol=1e-12)
    lead = np.cov(z.T)
    assert lead[0, 0] == pytest.approx(np.linalg.eigvalsh(np.cov(X[:, :3].T)).max())
    Q = rng.normal(size=(40, 5)) * 3
    Qc = np.array([kern.tree_coords(q[None], reg.coords_columns_, reg.coords_rest_, mean,
                                    axes)[0] for q in Q])
    lb = ((Qc[:, None, :] - C[None]) ** 2).sum(-1)
    true = ((Q[:, None, :] - X[None]) ** 2).sum(-1)
    others = ((Q[:, None, 3:] - X[None, :, 3:]) ** 2).sum(-1)
    assert (lb <= true * (1 + 1e-12) + 1e-12).all()
    assert (lb >= others).all() and (lb > others + 1).mean() > 0.5 and (lb < true - 1).any()
    plain = KNNRegressor().fit(X, np.zeros(500))
    np.testing.assert_array_equal(plain.tree_coords_, plain.tree_X_.T)


@pytest.mark.parametrize("cols", [(), (0, 1)])
def test_all_rows_equal_and_single_row(cols):
    X = np.ones((50, 3))
    rd, ind = tree_query(X, np.zeros((2, 3)), 4, 8, False, cols)
    assert ind.tolist() == [[0, 1, 2, 3]] * 2 and (rd == 3.0).all()
    rd, ind = tree_query(np.zeros((1, 2)), np.ones((1, 2)), 1, 8, False, cols)
    assert ind.tolist() == [[0]] and rd.tolist() == [[2.0]]


@pytest.mark.parametrize("weights", ["uniform", "distance"])
def test_same_neighbours_and_predictions_as_scikit_learn(weights):
    # continuous columns and 0/1 columns (like the windows' actions), no exact ties
    rng = np.random.default_rng(1)
    X = np.column_stack([rng.random((2000, 5)), rng.integers(0, 2, (2000, 3))])
    y = rng.random(2000)
    Q = np.vstack([np.column_stack([rng.random((300, 5)), rng.integers(0, 2, (300, 3))]),
                   X[:20]])                      # queries at training rows: distance 0
    ours = KNNRegressor(n_neighbors=10, weights=weights).fit(X, y)
    d, i = ours.kneighbors(Q)
    for algorithm in ("kd_tree", "ball_tree"):
        sk = KNeighborsRegressor(n_neighbors=10, weights=weights, algorithm=algorithm).fit(X, y)
        sd, si = sk.kneighbors(Q)
        np.testing.assert_array_equal(i, si)
        np.testing.assert_array_equal(d, sd)          # to the last bit
        np.testing.assert_array_equal(ours.predict(Q), sk.predict(Q))
    # brute force computes |q|^2 - 2 q.x + |x|^2: the same neighbours, distances to rounding
    sk = KNeighborsRegressor(n_neighbors=10, weights=weights, algorithm="brute").fit(X, y)
    sd, si = sk.kneighbors(Q)
    np.testing.assert_array_equal(i, si)
    np.testing.assert_allclose(d, sd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours.predict(Q), sk.predict(Q), rtol=0, atol=1e-12)


def test_knn_forecaster_equals_scikit_learn_pipeline_on_windows(synthetic_train, synthetic_test):
    """On real windows, half of whose queries have a tie at the 10th neighbour (duplicate
    windows at state 0 or 1): the same distances as scikit-learn's k-d tree always, the same
    neighbours wherever the 10th is not tied, and here the same predictions everywhere (the
    tied windows are copies with the same target)."""
    f = KNNForecaster(history=4, features=FEATURES).fit(synthetic_train)
    scaler, ours = f.regressor_[0], f.regressor_[-1]
    train = sliding_windows(synthetic_train, f.layout_)
    Xs = scaler.transform(train.X)
    target = train.y - train.X[:, 0]
    sk = KNeighborsRegressor(n_neighbors=10, weights="distance", algorithm="kd_tree").fit(
        Xs, target)
    Q = scaler.transform(sliding_windows(synthetic_test, f.layout_).X)
    d, i = ours.kneighbors(Q, n_neighbors=11)
    sd, si = sk.kneighbors(Q, n_neighbors=10)
    np.testing.assert_array_equal(d[:, :10], sd)
    untied = d[:, 9] < d[:, 10]
    assert 0.2 < untied.mean() < 0.8
    # within a run of equal distances the order differs: compare the sets
    assert all(set(a) == set(b) for a, b in zip(i[untied, :10], si[untied], strict=True))
    np.testing.assert_array_equal(ours.predict(Q), sk.predict(Q))
    ref_d, ref_i = brute_knn(Xs, Q, 10)          # and ties follow the documented rule
    np.testing.assert_array_equal(i[:, :10], ref_i)


def test_parallel_batch_equals_serial(monkeypatch):
    rng = np.random.default_rng(5)
    X, Q = tied_data(rng, 400, 300)
    y = rng.random(400)
    reg = KNNRegressor(n_neighbors=6, weights="distance").fit(X, y)
    serial = reg.kneighbors(Q)
    monkeypatch.setattr(regressors, "PARALLEL_MIN_WORK", 0)
    par = reg.kneighbors(Q)
    np.testing.assert_array_equal(serial[1], par[1])
    np.testing.assert_array_equal(serial[0], par[0])


def test_knn_model_file_roundtrip(synthetic_train, tmp_path):
    f = KNNForecaster(history=3, features=FEATURES).fit(synthetic_train)
    save_model(f, tmp_path / "knn.skops")
    g, _ = load_model(tmp_path / "knn.skops")
    X = sliding_windows(synthetic_train, f.layout_).X[:200]
    np.testing.assert_array_equal(f.predict_next(X), g.predict_next(X))


def test_knn_regressor_bad_input():
    X, y = np.zeros((3, 2)), np.zeros(3)
    with pytest.raises(ValueError, match="n_neighbors must be a positive integer; got 0"):
        KNNRegressor(n_neighbors=0).fit(X, y)
    with pytest.raises(ValueError, match="leaf_size must be a positive integer; got 2.5"):
        KNNRegressor(leaf_size=2.5).fit(X, y)
    with pytest.raises(ValueError, match="weights must be 'uniform' or 'distance'"):
        KNNRegressor(weights="gauss").fit(X, y)
    with pytest.raises(ValueError, match="Expected n_neighbors <= n_samples_fit"):
        KNNRegressor(n_neighbors=4).fit(X, y).predict(X)
    with pytest.raises(ValueError, match="features"):
        KNNRegressor(n_neighbors=2).fit(X, y).predict(np.zeros((2, 3)))
    for cols in ((0,), (0, 0), (0, 2), (-1, 0), (0.0, 1), "01"):
        with pytest.raises(ValueError, match="correlated_columns must be"):
            KNNRegressor(correlated_columns=cols).fit(X, y)


@parametrize_with_checks([KNNRegressor(), KNNRegressor(n_neighbors=1, weights="distance")])
def test_knn_regressor_passes_check_estimator(estimator, check):
    check(estimator)
