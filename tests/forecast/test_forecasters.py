import numpy as np
import pytest
from sklearn.base import clone
from sklearn.linear_model import Ridge
from sklearn.utils.estimator_checks import parametrize_with_checks

from forecast import (
    ARXForecaster,
    ARXRegressor,
    GBMForecaster,
    KNNForecaster,
    NextStateForecaster,
    WindowLayout,
    sliding_windows,
)
from policy.synthetic.agents import FEATURES


@parametrize_with_checks([ARXRegressor(), ARXRegressor(action_column=0, interaction_columns=(1,)),
                          ARXRegressor(alpha=0.5)])
def test_arx_regressor_passes_check_estimator(estimator, check):
    check(estimator)


def test_arx_regressor_matches_least_squares_with_interactions():
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.random(200), rng.random(200), rng.integers(0, 2, 200)])
    y = rng.random(200)
    reg = ARXRegressor(action_column=2, interaction_columns=(0, 1)).fit(X, y)
    Z = np.column_stack([np.ones(200), X, X[:, 0] * X[:, 2], X[:, 1] * X[:, 2]])
    beta = np.linalg.lstsq(Z, y, rcond=None)[0]
    np.testing.assert_allclose(reg.coef_, beta[1:], atol=1e-10)
    assert reg.intercept_ == pytest.approx(beta[0])
    ridge = ARXRegressor(alpha=2.0).fit(X, y)
    np.testing.assert_allclose(ridge.coef_, Ridge(alpha=2.0).fit(X, y).coef_, atol=1e-10)


@pytest.mark.parametrize("cls", [ARXForecaster, GBMForecaster, KNNForecaster])
def test_forecasters_fit_predict_clip(cls, synthetic_train):
    kw = {"max_iter": 30} if cls is GBMForecaster else {}
    f = cls(history=3, features=FEATURES, **kw).fit(synthetic_train)
    w = sliding_windows(synthetic_train, f.layout_)
    pred = f.predict_next(w.X)
    assert pred.shape == w.y.shape
    assert pred.min() >= 0 and pred.max() <= 1
    assert np.mean(np.abs(pred - w.y)) < 0.2
    far = w.X[:5].copy()
    far[:, 0] = 50.0
    if cls is ARXForecaster:
        assert (f.predict_next(far) == 1.0).all()  # clipped


def test_any_regressor_plugs_in_and_change_target(synthetic_train):
    f = NextStateForecaster(Ridge(alpha=0.1), history=2, target="change").fit(synthetic_train)
    w = sliding_windows(synthetic_train, f.layout_)
    raw = f.regressor_.predict(w.X) + w.X[:, 0]
    np.testing.assert_allclose(f.predict_next(w.X), np.clip(raw, 0, 1))
    g = NextStateForecaster(Ridge(alpha=0.1), history=2).fit(w.X, w.y)
    assert g.n_train_ == len(w.y)


def test_forecaster_bad_input(synthetic_train):
    f = ARXForecaster(history=2).fit(synthetic_train)
    with pytest.raises(ValueError,
                       match=r"X must have 4 columns \(s\[t\], s\[t-1\], a\[t-1\], a\[t\]\)"):
        f.predict_next([[0.5, 0.5, 1]])
    with pytest.raises(ValueError, match=r"X contains NaN \(row 0, column 's\[t-1\]'\)"):
        f.predict_next([[0.5, np.nan, 0, 1]])
    with pytest.raises(ValueError, match="target must be 'level' or 'change'"):
        ARXForecaster(target="diff").fit(synthetic_train)
    with pytest.raises(ValueError, match="y is required"):
        ARXForecaster(history=2).fit(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="y contains NaN"):
        ARXForecaster(history=2).fit(np.zeros((3, 4)), [0.1, np.nan, 0.2])
    with pytest.raises(ValueError, match="no training window"):
        ARXForecaster(history=60).fit(synthetic_train)
    assert WindowLayout(2).action_column == 3


@pytest.mark.parametrize("cls", [NextStateForecaster, ARXForecaster, GBMForecaster,
                                 KNNForecaster])
def test_init_sets_only_its_parameters(cls):
    from sklearn.utils.estimator_checks import check_no_attributes_set_in_init

    est = cls()
    check_no_attributes_set_in_init(cls.__name__, est)
    assert set(vars(est)) == set(est.get_params())     # not even a parent's parameter
    assert set(vars(clone(est))) == set(est.get_params())


def test_gbm_threads_change_speed_not_the_model(synthetic_train):
    # scikit-learn's fitter parallelises within a node (over features), so the trees and
    # the predictions are the same with one OpenMP thread as with every thread
    one = GBMForecaster(history=2, max_iter=15, n_threads=1).fit(synthetic_train)
    every = GBMForecaster(history=2, max_iter=15, n_threads=None).fit(synthetic_train)
    two = GBMForecaster(history=2, max_iter=15, n_threads=2).fit(synthetic_train)
    X = sliding_windows(synthetic_train, one.layout_).X
    assert np.array_equal(one.predict_next(X), every.predict_next(X))
    assert np.array_equal(one.predict_next(X), two.predict_next(X))
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="n_threads must be a positive integer or None"):
            GBMForecaster(history=2, max_iter=2, n_threads=bad).fit(synthetic_train)
