"""The compiled ARX, GBM and kNN rollouts against their numpy twin: the generic loop on
``predict``, bit for bit."""

import importlib
import re

import numba
import numpy as np
import pandas as pd
import pytest

from forecast import ARXForecaster, GBMForecaster, KNNForecaster, rollout, sliding_windows
from forecast import knn as knn_kind
from forecast._rollout_kernels import _pairwise_columns
from markovtest.jit import njit
from policy.synthetic.agents import make_agents, simulate_agents

pairwise_columns = njit(lambda *a: _pairwise_columns(*a))  # compiled, as the kernels run it

ro = importlib.import_module("forecast.rollout")  # the module (the package exports the function)


@pytest.mark.parametrize("n", [0, 1, 3, 7, 8, 9, 15, 16, 17, 24, 31, 64, 127, 128])
def test_pairwise_sum_is_numpys(n):
    # every column's products summed as numpy sums a row (ARXRegressor.predict), to the bit
    rng = np.random.default_rng(n)
    rows = rng.random((200, n)) * rng.choice([1.0, 1e9, 1e-9, -3.0], (200, n))
    coef = rng.normal(size=n) * rng.choice([1.0, 1e7, 1e-7], n)
    out = np.empty(200)
    pairwise_columns(np.ascontiguousarray(rows.T), coef, n, 200, np.empty((8, 200)), out)
    np.testing.assert_array_equal(out, (rows * coef).sum(axis=1))


def _panel(n_arms, seed, features=False):
    p = simulate_agents(make_agents(n_arms, random_state=seed), n_steps=14, random_state=seed)
    if features:
        rng = np.random.default_rng(seed)
        p.features = pd.DataFrame({"age": rng.normal(30, 5, n_arms),
                                   "w": rng.random(n_arms)}, index=p.features.index)
    return p


@pytest.mark.parametrize("kw", [
    dict(history=1), dict(history=3), dict(history=8),
    dict(model="gbm", history=3), dict(model="gbm", history=4, step_index=True,
                                       target="level", features=("age", "w")),
    dict(history=4, action_history=False), dict(history=3, step_index=True),
    dict(history=3, features=("age", "w")), dict(history=5, target="change"),
    dict(history=3, interactions=False), dict(history=3, alpha=2.0, clip=False),
])
@pytest.mark.parametrize("stop", [None, 0.3])
def test_kernel_equals_the_numpy_loop(kw, stop, monkeypatch):
    kw = dict(kw)
    feats = bool(kw.get("features"))
    make = GBMForecaster if kw.pop("model", "arx") == "gbm" else ARXForecaster
    if make is GBMForecaster:
        kw["max_iter"] = 40
    f = make(**kw).fit(_panel(150, 0, feats))
    now = _panel(300, 1, feats)
    rng = np.random.default_rng(2)
    plan = (rng.random((300, 20)) < 0.2).astype(float)
    _compiled_equals_loop(f, now, plan, stop, monkeypatch)


def _compiled_equals_loop(f, now, plan, stop, monkeypatch):
    """The compiled rollout (also without paths) and the loop on predict, bit for bit."""
    assert ro._compiled(f) is not None
    fast = rollout(f, now, plan, horizon=plan.shape[1], stop_below=stop)
    lean = rollout(f, now, plan, horizon=plan.shape[1], stop_below=stop, keep_paths=False)
    monkeypatch.setattr(ro, "_compiled", lambda forecaster: None)
    slow = rollout(f, now, plan, horizon=plan.shape[1], stop_below=stop)
    np.testing.assert_array_equal(fast.paths, slow.paths)
    np.testing.assert_array_equal(fast.stopped_at, slow.stopped_at)
    assert lean.paths.shape == (len(plan), 0)
    np.testing.assert_array_equal(lean.stopped_at, slow.stopped_at)


def test_a_subclass_with_its_own_predict_takes_the_loop():
    class Shifted(ARXForecaster):
        def _predict(self, Xm):
            return super()._predict(Xm) * 0.5

    f = Shifted(history=2).fit(_panel(60, 0))
    assert ro._compiled(f) is None
    assert rollout(f, _panel(5, 1), "never", horizon=3).paths.shape == (5, 3)


@pytest.mark.parametrize("n_arms, stop", [(1, 0.3), (255, None), (700, 0.3), (700, 0.8)])
def test_tree_kernel_equals_scikit_learns_predict_in_the_loop(n_arms, stop, monkeypatch):
    # the reference is the loop on scikit-learn's own predict (not the compiled walk), for
    # batches below, at and beyond the kernel's block of slots, arms stopping at any step
    f = GBMForecaster(history=4, max_iter=60, features=("age", "w")).fit(_panel(150, 0, True))
    now = _panel(n_arms, 3, True)
    plan = (np.random.default_rng(4).random((n_arms, 25)) < 0.3).astype(float)
    assert ro._compiled(f) is not None
    fast = rollout(f, now, plan, horizon=25, stop_below=stop)
    monkeypatch.setattr(GBMForecaster, "_regress",
                        lambda self, Xm: self.regressor_.predict(Xm))
    monkeypatch.setattr(ro, "_compiled", lambda forecaster: None)
    slow = rollout(f, now, plan, horizon=25, stop_below=stop)
    np.testing.assert_array_equal(fast.paths, slow.paths)
    np.testing.assert_array_equal(fast.stopped_at, slow.stopped_at)
    if stop is not None and n_arms > 1:
        assert len(np.unique(slow.stopped_at)) > 3           # arms leave at various steps


@pytest.mark.parametrize("kw", [
    dict(history=3), dict(history=5, weights="uniform"), dict(history=1, n_neighbors=1),
    dict(history=4, action_history=False, features=("age", "w")),
    dict(history=3, step_index=True, target="level", n_neighbors=3),
    dict(history=4, n_neighbors=12, clip=False, weights="uniform"),
])
@pytest.mark.parametrize("stop", [None, 0.3])
@pytest.mark.parametrize("parallel", [False, True])
def test_knn_kernel_equals_the_numpy_loop(kw, stop, parallel, monkeypatch):
    # the loop calls KNNRegressor.predict on each step's batch (no seeds, numpy's sums);
    # runs at state 1 put queries on training windows (zero distances, ties)
    feats = bool(kw.get("features"))
    f = KNNForecaster(**kw).fit(_panel(150, 0, feats))
    now = _panel(400, 1, feats)
    plan = (np.random.default_rng(3).random((400, 20)) < 0.2).astype(float)
    if parallel:
        monkeypatch.setattr(knn_kind, "PARALLEL_MIN_WORK", 0)
    _compiled_equals_loop(f, now, plan, stop, monkeypatch)
    if not feats:                                   # windows on training windows
        dist, _ = f.regressor_[-1].kneighbors(
            f.regressor_[0].transform(sliding_windows(now, f.layout_).X))
        assert (dist[:, 0] == 0).any()


#: Functions of the kNN rollout that may count references: they allocate, once a call.
ALLOCATING = {"rollout_knn", "_rollout_knn_arms", "_start", "scratch"}


def _mangled_name(symbol):
    """The function's own name in an Itanium-mangled numba symbol (``_ZN8forecast...``)."""
    parts, i = [], symbol.index("_ZN") + 3
    while i < len(symbol) and symbol[i].isdigit():
        j = i
        while symbol[j].isdigit():
            j += 1
        parts.append(symbol[j:j + int(symbol[i:j])])
        i = j + int(symbol[i:j])
    return parts[-1]


def test_the_knn_rollout_counts_references_only_where_it_allocates(monkeypatch):
    # each array a helper is passed costs two atomic instructions a call when the helper
    # counts references (about a fifth of a rollout's time, once); compiled afresh (a cached
    # kernel has no IR), on a small batch
    fresh = numba.njit(knn_kind.rollout_knn.py_func)
    monkeypatch.setattr(knn_kind, "rollout_knn", fresh)
    f = KNNForecaster(history=3).fit(_panel(60, 0))
    rollout(f, _panel(5, 1), "never", horizon=3)
    ir = fresh.overloads[fresh.signatures[0]].library.get_llvm_str()
    counting, name, seen = set(), None, set()
    for line in ir.splitlines():
        found = re.match(r"define [^@]*@(_ZN\S+?)\(", line)
        if found:
            name = _mangled_name(found.group(1))
            seen.add(name)
        elif name and re.search(r"call \w+ @NRT_(incref|decref)", line):
            counting.add(name)
    assert {"_knn_rounds", "query_one", "_search", "_leaf"} <= seen
    assert counting <= ALLOCATING, counting - ALLOCATING


def test_knn_with_many_neighbours_takes_the_loop():
    f = KNNForecaster(history=2, n_neighbors=129).fit(_panel(100, 0))
    assert ro._compiled(f) is None
    assert rollout(f, _panel(5, 1), "never", horizon=3).paths.shape == (5, 3)
    few = KNNForecaster(history=2, n_neighbors=100).fit(_panel(2, 0))   # 24 windows
    assert ro._compiled(few) is None
    with pytest.raises(ValueError, match="Expected n_neighbors <= n_samples_fit"):
        rollout(few, _panel(3, 1), "never", horizon=3)


@pytest.mark.parametrize("path", ["serial", "parallel", "loop"])
@pytest.mark.parametrize("stop", [None, 0.3])
def test_a_forecast_that_is_not_a_number_is_an_error_naming_the_arm(path, stop, monkeypatch):
    # a feature near 1e200 puts arm 7's window infinitely far from every training window:
    # every inverse-distance weight is 0 and the forecast 0 / 0; on numba's threads a kernel
    # cannot raise, so each path marks it and the same error names the arm and the step
    f = KNNForecaster(history=3, features=("age", "w")).fit(_panel(150, 0, True))
    now = _panel(40, 1, True)
    now.features.iloc[[7, 30], 0] = [1e200, -1e200]
    if path == "parallel":
        monkeypatch.setattr(knn_kind, "PARALLEL_MIN_WORK", 0)
    if path == "loop":
        monkeypatch.setattr(ro, "_compiled", lambda forecaster: None)
    for keep in (True, False):
        with pytest.raises(ValueError, match=r"^arm 7: its forecast 1 step\(s\) ahead is not a "
                                             r"number .*features far outside"):
            rollout(f, now, "never", horizon=5, stop_below=stop, keep_paths=keep)
