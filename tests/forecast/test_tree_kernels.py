"""The compiled gradient-boosting prediction against a numpy twin and scikit-learn."""

import numpy as np
import pytest
from sklearn.ensemble import HistGradientBoostingRegressor

from forecast import GBMForecaster
from forecast._tree_kernels import predict_trees
from forecast._trees import hgb_predict, pack_hgb


def numpy_twin(X, feature, threshold, left, right, is_leaf, missing_left, value, roots,
               baseline):
    """All rows at once, one tree level at a time, in plain numpy."""
    out = np.full(len(X), baseline)
    rows = np.arange(len(X))
    for root in roots:
        node = np.full(len(X), root)
        while not is_leaf[node].all():
            inner = ~is_leaf[node]
            x = X[rows[inner], feature[node[inner]]]
            go_left = np.where(np.isnan(x), missing_left[node[inner]],
                               x <= threshold[node[inner]])
            node[inner] = np.where(go_left, left[node[inner]], right[node[inner]])
        out += value[node]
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
    np.testing.assert_allclose(out, numpy_twin(X, *packed), rtol=0, atol=1e-12)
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
