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
from markovtest.jit import njit
from policy.synthetic.agents import FEATURES


@njit
def compiled_query_one(q, model, k, seeds, hd, hi_):
    """kern.query_one as the kernels run it (a helper: Python calling it runs plain Python)."""
    kern.query_one(q, model, k, seeds, kern.scratch(model), hd, hi_)


@njit
def compiled_median(vals):
    return kern._median(vals, np.empty(vals.shape[0]))


@njit
def compiled_select(a, k):
    return kern._select(a, k)


def brute_knn(X, Q, k):
    """Numpy twin of the kernels: squared distances summed column by column (in order), then
    the k smallest (distance, training index) pairs."""
    rd = np.zeros((len(Q), len(X)))
    for j in range(X.shape[1]):
        rd += (Q[:, j, None] - X[None, :, j]) ** 2
    ind = np.array([np.lexsort((np.arange(len(X)), row))[:k] for row in rd])
    return np.take_along_axis(rd, ind, axis=1), ind


def tree_query(X, Q, k, leaf_size, parallel, cols=(), grouped=()):
    """The kernels' answer, through a forest built as KNNRegressor.fit builds it (in the
    coordinates of ``cols``, one tree per group of ``grouped`` values, when given), and
    checks of the forest's invariants."""
    reg = KNNRegressor(n_neighbors=1, leaf_size=leaf_size, correlated_columns=cols,
                       grouped_columns=grouped).fit(X, np.zeros(len(X)))
    rd, ind = reg._query(np.ascontiguousarray(Q, dtype=float), k, parallel)
    check_forest(reg, X)
    return rd, ind


def check_forest(reg, X):
    """The trees partition the rows group by group, and every box holds its rows' tree
    coordinates."""
    perm = reg.tree_index_
    assert sorted(perm.tolist()) == list(range(len(X)))
    np.testing.assert_array_equal(reg.tree_X_, X[perm])
    np.testing.assert_array_equal(reg.tree_other_, X[perm][:, reg.other_columns_])
    np.testing.assert_array_equal(reg.tree_rows_, reg.tree_other_.T.astype(reg.tree_rows_.dtype))
    assert sorted(np.concatenate([reg.group_columns_, reg.other_columns_]).tolist()) == list(
        range(X.shape[1]))
    C = kern.tree_coords(reg.tree_other_, reg.coords_columns_, reg.coords_rest_,
                         reg.coords_mean_, reg.coords_axes_)
    start, end, left, right = reg.tree_nodes_.T
    roots = list(reg.group_roots_) + [len(start)]
    for g in range(reg.n_groups_):
        nodes = range(roots[g], roots[g + 1])
        rows = np.arange(start[roots[g]], end[roots[g]])
        np.testing.assert_array_equal(reg.tree_X_[rows][:, reg.group_columns_],
                                      np.broadcast_to(reg.group_values_[g],
                                                      (len(rows), len(reg.group_columns_))))
        for node in nodes:
            inside = C[start[node]:end[node]]
            assert (inside >= reg.tree_lo_[node]).all() and (inside <= reg.tree_hi_[node]).all()
            if left[node] >= 0:
                assert left[node] in nodes and right[node] in nodes


def tied_data(rng, n, m):
    """Rows on a coarse grid with binary columns and exact duplicates: many equal distances."""
    X = np.column_stack([rng.integers(0, 4, (n, 3)) / 4, rng.integers(0, 2, (n, 2))])
    X[n // 2:] = X[: n - n // 2]                # every row twice
    Q = np.column_stack([rng.integers(0, 4, (m, 3)) / 4, rng.integers(0, 2, (m, 2))])
    return np.ascontiguousarray(X), np.ascontiguousarray(Q)


@pytest.mark.parametrize("leaf_size", [1, 3, 16, 500])
@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("cols, grouped", [((), ()), ((0, 1, 2), ()), ((3, 0), ()),
                                           ((), (3, 4)), ((0, 1, 2), (4,)), ((), (0, 1, 2, 3, 4))])
def test_kernels_match_brute_force_with_ties(leaf_size, parallel, cols, grouped):
    # cols: a plain k-d tree, or one in bounding coordinates (the grid columns, or a binary
    # and a grid column folded together); grouped: one tree per value of the binary
    # columns, of a binary column beside folded ones, or of every column (trees of none)
    rng = np.random.default_rng(leaf_size)
    X, Q = tied_data(rng, 300, 80)
    Q[:10, 3] = 0.5                             # grouped values that no group has
    for k in (1, 7, 300):
        rd, ind = tree_query(X, Q, k, leaf_size, parallel, cols, grouped)
        ref_d, ref_i = brute_knn(X, Q, k)
        np.testing.assert_array_equal(ind, ref_i)
        np.testing.assert_array_equal(rd, ref_d)
    cont = rng.normal(size=(400, 6))
    cont[:, 1:4] += cont[:, [0]] * 3               # correlated columns, as state lags are
    cont[:, 5] = rng.integers(0, 3, 400)           # and a column of three values
    for c, g in (((), ()), ((0, 1, 2, 3), ()), ((1, 5), ()), ((0, 1, 2, 3), (5,)), ((), (4,))):
        rd, ind = tree_query(cont, cont[:50] + 0.01, 5, leaf_size, parallel, c, g)
        ref_d, ref_i = brute_knn(cont, cont[:50] + 0.01, 5)
        np.testing.assert_array_equal(ind, ref_i)
        np.testing.assert_array_equal(rd, ref_d)


@pytest.mark.parametrize("scale", [1e-30, 1.0, 1e14, 1e16])
def test_float32_filter_and_its_limits(scale):
    """Values near float32's underflow, ordinary ones, ones float32 holds only roughly and
    ones beyond the filter's limit (the rows then keep a float64 copy); queries beyond it
    skip the filter. Near-ties closer than float32 can tell apart are resolved exactly."""
    rng = np.random.default_rng(7)
    X = rng.normal(size=(600, 4)) * scale
    X[300:] = X[:300] * (1 + 1e-12)                # pairs float32 cannot tell apart
    reg = KNNRegressor(n_neighbors=1, leaf_size=8, grouped_columns=(3,), max_groups=1000).fit(
        X, np.zeros(600))
    small = scale <= regressors.FLOAT32_FILTER_MAX
    assert reg.tree_rows_.dtype == (np.float32 if small else np.float64)
    Q = np.vstack([X[:40] * (1 + 1e-9), rng.normal(size=(20, 4)) * scale,
                   [[1e17, 0, 0, X[0, 3]], [0, -1e20, 0, X[1, 3]]]])
    for k in (1, 3, 12):
        rd, ind = reg._query(np.ascontiguousarray(Q), k, False)
        ref_d, ref_i = brute_knn(X, Q, k)
        np.testing.assert_array_equal(ind, ref_i)
        np.testing.assert_array_equal(rd, ref_d)


def test_overflowing_distances():
    """Rows and queries whose squared distances overflow to inf: a group at an infinite
    distance, rows too large to fold (a plain tree then), a query too large for the folded
    coordinates (no pruning by the trees): still the brute-force answer."""
    X = np.array([[0.0, 0.0], [0.0, 1.0], [1e300, 0.0], [1e300, 2.0]])
    Q = np.array([[0.0, 0.5], [1e300, 1.0]])
    big = np.array([[0.0, 0.0, 0.0], [1e154, 1e154, 1.0], [-1e154, 1e154, 0.0],
                    [2e154, 0.0, 1.0], [1.0, 2.0, 0.0]])
    rng = np.random.default_rng(4)
    lags = np.cumsum(rng.normal(size=(200, 3)), axis=1)
    cases = [(KNNRegressor(n_neighbors=3, grouped_columns=(0,)), X, Q),
             (KNNRegressor(n_neighbors=4, leaf_size=1, correlated_columns=(0, 1)), big, big),
             (KNNRegressor(n_neighbors=5, leaf_size=4, correlated_columns=(0, 1, 2)), lags,
              np.vstack([lags[:5], [[1e200, -1e200, 0.0], [1e160, 1e160, 1e160]]]))]
    with np.errstate(over="ignore", invalid="ignore"):
        for reg, data, queries in cases:
            reg.fit(data, np.arange(len(data), dtype=float))
            ref_d, ref_i = brute_knn(data, queries, reg.n_neighbors)
            rd, ind = reg._query(np.ascontiguousarray(queries), reg.n_neighbors, False)
            np.testing.assert_array_equal(ind, ref_i)
            np.testing.assert_array_equal(rd, ref_d)
            assert np.isfinite(reg.predict(queries[:1])).all()
    assert len(cases[1][0].coords_columns_) == 0 and len(cases[2][0].coords_columns_) == 3


def test_seeds_change_the_search_not_the_answer():
    """query_one offered any rows first (the neighbours of a rollout's last step; here
    random rows, repeated, and the true neighbours) finds the brute-force answer."""
    rng = np.random.default_rng(11)
    X, Q = tied_data(rng, 500, 60)
    reg = KNNRegressor(leaf_size=4, correlated_columns=(0, 1), grouped_columns=(3, 4)).fit(
        X, np.zeros(500))
    model = reg._model()
    position = np.argsort(reg.tree_index_)
    for k in (1, 5, 40):
        ref_d, ref_i = brute_knn(X, Q, k)
        for i, q in enumerate(Q):
            for seeds in (rng.integers(-1, 500, 2 * k), np.full(2 * k, 7),
                          position[ref_i[i]], np.concatenate([position[ref_i[i]], [-1, 3]])):
                hd, hi_ = np.empty(k), np.empty(k, dtype=np.int64)
                compiled_query_one(q, model, k, np.ascontiguousarray(seeds, dtype=np.int64),
                                   hd, hi_)
                np.testing.assert_array_equal(hi_, ref_i[i])
                np.testing.assert_array_equal(hd, ref_d[i])


@pytest.mark.parametrize("kind", ["normal", "binary", "four values", "descending", "equal"])
def test_split_median_is_numpys(kind):
    # the tree's split points: quickselect (ties split evenly) against numpy's median and sort
    rng = np.random.default_rng(len(kind))
    for n in list(range(1, 40)) + [199, 200, 4001]:
        v = {"normal": rng.normal(size=n), "binary": rng.integers(0, 2, n) * 1.0,
             "four values": rng.integers(0, 4, n) * 0.5, "descending": -np.arange(n) * 1.0,
             "equal": np.full(n, 3.0)}[kind]
        assert compiled_median(v) == np.median(v)
        for k in {0, n // 2, n - 1}:
            a = v.copy()
            x = compiled_select(a, k)
            assert x == np.sort(v)[k]
            np.testing.assert_array_equal(np.sort(a), np.sort(v))   # a permutation of v,
            assert (a[:k] <= x).all() and (a[k + 1:] >= x).all()    # split at position k


def test_grouping_needs_few_groups():
    rng = np.random.default_rng(2)
    X = rng.normal(size=(300, 3))
    X[:, 2] = rng.integers(0, 40, 300)
    y = rng.random(300)
    few = KNNRegressor(grouped_columns=(2,), max_groups=40).fit(X, y)
    many = KNNRegressor(grouped_columns=(2,), max_groups=39).fit(X, y)
    assert few.n_groups_ == 40 and many.n_groups_ == 1 and len(many.group_columns_) == 0
    Q = rng.normal(size=(50, 3)) + [0, 0, 20]
    np.testing.assert_array_equal(few.predict(Q), many.predict(Q))
    np.testing.assert_array_equal(few.kneighbors(Q)[1], brute_knn(X, Q, 5)[1])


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
    C = kern.tree_coords(X, reg.coords_columns_, reg.coords_rest_, mean, axes)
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
    np.testing.assert_array_equal(kern.tree_coords(X, plain.coords_columns_, plain.coords_rest_,
                                                   plain.coords_mean_, plain.coords_axes_), X)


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
    for cols in ((0, 0), (2,), (-1,), (True,), "0"):
        with pytest.raises(ValueError, match="grouped_columns must be none or distinct|"
                                             "grouped_columns must be column"):
            KNNRegressor(grouped_columns=cols).fit(X, y)
    with pytest.raises(ValueError, match=r"grouped_columns \(1,\) and correlated_columns "
                                         r"\(0, 1\) overlap"):
        KNNRegressor(grouped_columns=(1,), correlated_columns=(0, 1)).fit(X, y)
    with pytest.raises(ValueError, match="max_groups must be a positive integer; got 0"):
        KNNRegressor(max_groups=0).fit(X, y)


@parametrize_with_checks([KNNRegressor(), KNNRegressor(n_neighbors=1, weights="distance")])
def test_knn_regressor_passes_check_estimator(estimator, check):
    check(estimator)
