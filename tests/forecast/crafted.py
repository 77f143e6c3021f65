"""Crafted model files: what someone could hand a programme instead of a `tari fit` file.

Each case starts from a fitted shipped forecaster and changes what it holds; the file is
written with skops directly, in save_model's own document (format, versions, metadata,
model), as anyone can. Shared by tests/forecast/test_persistence.py (load_model) and
tests/policy/deploy/test_model_trust.py (tari rank).
"""

import builtins
import copy

import numpy as np
import skops.io as sio
from sklearn.linear_model import LinearRegression, Ridge
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer, StandardScaler

from forecast import KNNRegressor, WindowLayout, persistence


def craft(path, model, metadata=None):
    """Write ``model`` in save_model's document, bypassing save_model's own checks."""
    sio.dump({"format": persistence.FORMAT, "versions": persistence._versions(),
              "metadata": dict(metadata or {}), "model": model}, path)


def _windows(n_columns, n=80):
    rng = np.random.default_rng(0)
    return rng.random((n, n_columns)), rng.random(n)


def _refit(model, regressor):
    """The model with ``regressor`` fitted on windows of its layout, as its ``regressor_``."""
    out = copy.deepcopy(model)
    out.regressor_ = regressor.fit(*_windows(len(out.layout_.names)))
    return out


def _predict_with(model, func):
    """A model whose last regressor step predicts with ``func`` (called on every forecast)."""
    out = copy.deepcopy(model)
    last = out.regressor_[-1] if hasattr(out.regressor_, "steps") else out.regressor_
    last.predict = func
    return out


def _layout_mismatch(model):
    """An ARX model fitted on history h whose parameters and layout say h - 1."""
    out = copy.deepcopy(model)
    out.history = model.history - 1
    out.layout_ = WindowLayout(model.history - 1, model.action_history, model.layout_.features,
                               model.step_index)
    return out


#: name -> (forecaster the case starts from, how it is changed, the refusal (a regex))
CASES = {
    "builtin function": ("knn", lambda m: _predict_with(m, builtins.abs),
                         r"holds builtins.abs \(a type or function\), which tari never writes"),
    "numpy function": ("arx", lambda m: _predict_with(m, np.exp),
                       r"holds numpy(\.core\._multiarray_umath)?\.exp \(a function\), "
                       r"which tari never writes"),
    "unknown estimator": ("arx", lambda m: _refit(m, Ridge(alpha=1.0)),
                          "holds sklearn.linear_model._ridge.Ridge, which tari never writes"),
    "FunctionTransformer": (      # from kNN, whose files hold pipelines
        "knn",
        lambda m: _refit(m, make_pipeline(FunctionTransformer(func=builtins.abs),
                                          LinearRegression())),
        "holds sklearn.preprocessing._function_transformer.FunctionTransformer, which tari "
        "never writes"),
    "nested pipeline": (
        "knn",
        lambda m: _refit(m, make_pipeline(make_pipeline(StandardScaler(),
                                                        KNNRegressor(m.n_neighbors)))),
        r"is not a tari model file: the KNNForecaster's regressor_ is Pipeline\(Pipeline\) but "
        r"KNNForecaster fits Pipeline\(StandardScaler, KNNRegressor\)"),
    "layout disagrees": (
        "arx", _layout_mismatch,
        r"is not a tari model file: the ARXForecaster's regressor_ takes \d+ columns but its "
        r"layout has \d+"),
}
