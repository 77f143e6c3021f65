"""The compiled gradient-boosting prediction against a numpy twin and scikit-learn."""

import numpy as np
import pytest
from sklearn.ensemble import HistGradientBoostingRegressor

from forecast import GBMForecaster
from forecast._tree_kernels import predict_trees
from forecast._trees import hgb_predict, pack_hgb


def numpy_twin(X, est):
    """All rows at once, one tree level at a time, in plain numpy, on scikit-learn's own
    node records (not the kernels' binned and packed layout)."""
    out = np.full(len(X), float(np.ravel(est._baseline_prediction)[0]))
    rows = np.arange(len(X))
    for (pred,) in est._predictors:
        nd = pred.nodes
        node = np.zeros(len(X), dtype=np.int64)
        while not nd["is_leaf"][node].all():
            inner = nd["is_leaf"][node] == 0
            at = node[inner]
            x = X[rows[inner], nd["feature_idx"][at]]
            go_left = np.where(np.isnan(x), nd["missing_go_to_left"][at] == 1,
                               x <= nd["num_threshold"][at])
            node[inner] = np.where(go_left, nd["left"][at], nd["right"][at])
        out = out + nd["value"][node]
    return out


@pytest.fixture(scope="module")
def model():
    rng = np.random.default_rng(0)
    X = rng.random((3000, 6))
    X[rng.random(X.shape) < 0.05] = np.nan          # missing values seen in training
    y = np.sin(5 * np.nan_to_num(X[:, 0])) + np.nan_to_num(X[:, 1]) + rng.normal(0, .1, 3000)
    return HistGradientBoostingRegressor(max_iter=40, max_leaf_nodes=31,
                                         random_state=0).fit(X, y)


def test_kernel_equals_numpy_twin_and_sklearn(model):
    rng = np.random.default_rng(1)
    X = rng.random((257, 6))
    X[rng.random(X.shape) < 0.1] = np.nan
    packed = pack_hgb(model)
    out = np.empty(len(X))
    predict_trees(np.ascontiguousarray(X), *packed, out)
    np.testing.assert_array_equal(out, numpy_twin(X, model))      # tree by tree, in order
    np.testing.assert_array_equal(out, model.predict(X))          # same sums, same order
    np.testing.assert_array_equal(hgb_predict(model, X), model.predict(X))


def test_refit_repacks_and_unsupported_models_fall_back(model):
    rng = np.random.default_rng(2)
    X, y = rng.random((500, 3)), rng.random(500)
    est = HistGradientBoostingRegressor(max_iter=5).fit(X, y)
    first = hgb_predict(est, X)
    est.set_params(max_iter=10).fit(X, y[::-1].copy())
    np.testing.assert_array_equal(hgb_predict(est, X), est.predict(X))
    assert not np.array_equal(first, est.predict(X))
    Xc = np.column_stack([rng.integers(0, 4, 500), X[:, :2]])
    cat = HistGradientBoostingRegressor(max_iter=5, categorical_features=[0]).fit(Xc, y)
    assert pack_hgb(cat) is None
    np.testing.assert_array_equal(hgb_predict(cat, Xc), cat.predict(Xc))


def test_gbm_forecaster_uses_it_with_the_same_forecasts(synthetic_train, synthetic_test):
    f = GBMForecaster(history=3, max_iter=30).fit(synthetic_train)
    from forecast.windows import sliding_windows

    X = sliding_windows(synthetic_test, f.layout_).X
    want = np.clip(f.regressor_.predict(X) + X[:, 0], 0, 1)
    np.testing.assert_array_equal(f.predict_next(X), want)


def test_values_on_and_beside_every_threshold(model):
    # the binned walk must send x == threshold left and its next float right, as the raw one
    nodes = np.concatenate([p[0].nodes for p in model._predictors])
    inner = nodes[nodes["is_leaf"] == 0]
    rng = np.random.default_rng(3)
    cols = []
    for k in range(6):
        t = inner["num_threshold"][inner["feature_idx"] == k]
        cols.append(np.concatenate([t, np.nextafter(t, np.inf), np.nextafter(t, -np.inf),
                                    [np.inf, -np.inf, np.nan, 0.0, 1.0]]))
    n = max(len(c) for c in cols)
    X = np.column_stack([rng.permutation(np.resize(c, n)) for c in cols])
    np.testing.assert_array_equal(hgb_predict(model, X), model.predict(X))


def test_a_width_mismatch_is_scikit_learns_error(model):
    with pytest.raises(ValueError, match="features"):
        hgb_predict(model, np.zeros((3, 4)))
