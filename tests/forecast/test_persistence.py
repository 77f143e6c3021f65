import copy
import zipfile

import numpy as np
import pytest
import skops.io as sio

from forecast import (
    ARXForecaster,
    GBMForecaster,
    KNNForecaster,
    load_model,
    persistence,
    save_model,
)

from .crafted import CASES, craft


@pytest.fixture
def fitted(synthetic_train):
    return GBMForecaster(history=3, max_iter=20).fit(synthetic_train)


def test_roundtrip_predicts_the_same(fitted, tmp_path, synthetic_train):
    path = tmp_path / "m.skops"
    save_model(fitted, path, metadata={"columns": ["a", "b"], "threshold": 0.25})
    model, meta = load_model(path)
    X = np.random.default_rng(0).random((20, len(fitted.layout_.names)))
    np.testing.assert_array_equal(model.predict_next(X), fitted.predict_next(X))
    assert meta == {"columns": ["a", "b"], "threshold": 0.25}


def test_corrupt_and_truncated_files(fitted, tmp_path):
    path = tmp_path / "m.skops"
    save_model(fitted, path)
    data = path.read_bytes()
    (tmp_path / "trunc.skops").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="is corrupt or not a skops file"):
        load_model(tmp_path / "trunc.skops")
    (tmp_path / "junk.skops").write_bytes(b"hello")
    with pytest.raises(ValueError, match="is corrupt or not a skops file"):
        load_model(tmp_path / "junk.skops")
    with pytest.raises(ValueError, match="does not exist"):
        load_model(tmp_path / "none.skops")
    assert zipfile.is_zipfile(path)


def test_other_versions_are_refused(fitted, tmp_path, monkeypatch):
    path = tmp_path / "m.skops"
    monkeypatch.setattr(persistence, "_versions", lambda: {"tari": "0.0.1",
                                                           "scikit-learn": "1.0"})
    save_model(fitted, path)
    monkeypatch.undo()
    with pytest.raises(ValueError, match="written by tari 0.0.1 with scikit-learn 1.0; this is"):
        load_model(path)


def test_foreign_files_are_refused(tmp_path):
    import pandas as pd

    path = tmp_path / "x.skops"
    sio.dump({"format": "tari-forecaster/1", "model": pd.Timestamp(0)}, path)
    with pytest.raises(ValueError, match=r"holds pandas\.(_libs\.tslibs\.timestamps\.)?Timestamp, "
                       "which tari never writes"):
        load_model(path)
    sio.dump({"x": 1}, path)
    with pytest.raises(ValueError, match="is not a tari forecaster file"):
        load_model(path)


def test_unfitted_model_is_refused(tmp_path):
    with pytest.raises(ValueError, match="needs a fitted NextStateForecaster"):
        save_model(ARXForecaster(), tmp_path / "m.skops")


@pytest.fixture(scope="module")
def shipped(synthetic_train):
    """One fitted model of each kind the crafted files start from."""
    return {"arx": ARXForecaster(history=3).fit(synthetic_train),
            "knn": KNNForecaster(history=3).fit(synthetic_train)}


@pytest.mark.parametrize("case", list(CASES))
def test_crafted_files_are_refused(shipped, case, tmp_path):
    kind, change, message = CASES[case]
    path = tmp_path / "crafted.skops"
    craft(path, change(shipped[kind]))
    with pytest.raises(ValueError, match=message):
        load_model(path)
    craft(path, shipped[kind])          # the same document, unchanged, loads
    assert type(load_model(path)[0]) is type(shipped[kind])


def test_the_allow_list_is_what_save_model_writes():
    allowed = persistence.trusted_types()
    names = {name for _, name in allowed}
    # every shipped forecaster and every estimator it fits (whatever they are), and nothing
    # that runs code
    for cls in persistence.SHIPPED:
        template = cls()._make_regressor(cls()._layout())
        for est in [cls(), *persistence._estimators(template)]:
            assert f"{type(est).__module__}.{type(est).__qualname__}" in names
    assert not {loader for loader, _ in allowed} & persistence._CALLABLE_LOADERS
    assert not any("Transformer" in n or "builtins." + f in n for n in names
                   for f in ("eval", "exec", "abs", "input", "print"))
    assert {n for n in names if n.startswith("builtins.")} == {
        "builtins.dict", "builtins.list", "builtins.str", "builtins.tuple"}


CONFIGS = [
    (ARXForecaster, {"history": 1}), (ARXForecaster, {"history": 4, "interactions": False,
                                                      "alpha": 0.5, "target": "change"}),
    (ARXForecaster, {"history": 3, "features": ("feature_habit",), "step_index": True}),
    (GBMForecaster, {"history": 2, "max_iter": 5, "features": ("feature_habit",)}),
    (GBMForecaster, {"history": 8, "max_iter": 5, "step_index": True, "target": "level"}),
    (KNNForecaster, {"history": 2, "weights": "uniform"}),
    (KNNForecaster, {"history": 8, "features": ("feature_habit",), "step_index": True}),
]


@pytest.mark.parametrize("cls, params", CONFIGS)
def test_every_configuration_round_trips(cls, params, synthetic_train, tmp_path):
    import skops.io as sio

    f = cls(**params).fit(synthetic_train)
    path = tmp_path / "m.skops"
    save_model(f, path)
    # the walk sees every type skops itself would have to be told to trust
    walked = {name for _, name in persistence._node_types(persistence._read_schema(
        path.read_bytes()))}
    assert set(sio.get_untrusted_types(file=path)) <= walked
    model, _ = load_model(path)
    X = np.random.default_rng(1).random((30, len(f.layout_.names)))
    np.testing.assert_array_equal(model.predict_next(X), f.predict_next(X))


def test_nothing_is_built_from_a_refused_file(shipped, tmp_path, monkeypatch):
    import skops.io as sio

    path = tmp_path / "crafted.skops"
    kind, change, message = CASES["FunctionTransformer"]
    craft(path, change(shipped[kind]))

    def never(*args, **kwargs):
        raise AssertionError("skops built objects from a refused file")

    monkeypatch.setattr(sio, "loads", never)
    monkeypatch.setattr(sio, "load", never)
    with pytest.raises(ValueError, match=message):
        load_model(path)


def _gbm_tree(model, change):
    out = copy.deepcopy(model)
    change(out.regressor_._predictors[0][0].nodes)
    return out


def _set(model, path, value):
    out = copy.deepcopy(model)
    *parents, attr = path.split(".")
    obj = out
    for p in parents:
        obj = obj[int(p)] if p.lstrip("-").isdigit() else getattr(obj, p)
    setattr(obj, attr, value)
    return out


def _kd_tree(model, column, value):
    """The kNN model with its root's entry ``column`` (start, end, left, right) changed."""
    out = copy.deepcopy(model)
    out.regressor_[-1].tree_nodes_[0, column] = value
    return out


@pytest.fixture(scope="module")
def small(synthetic_train):
    return {"arx": ARXForecaster(history=3).fit(synthetic_train),
            "gbm": GBMForecaster(history=3, max_iter=5).fit(synthetic_train),
            "knn": KNNForecaster(history=2).fit(synthetic_train)}


STRUCTURE = {
    # (an ARX holding a GBM's regressor is refused before: test_a_file_is_checked_...)
    "kNN holding its search alone": (
        "knn", lambda m, s: _set(m, "regressor_", m.regressor_[-1]),
        r"regressor_ is KNNRegressor but KNNForecaster fits Pipeline\(StandardScaler, "
        r"KNNRegressor\)"),
    "coefficients of another width": (
        "arx", lambda m, s: _set(m, "regressor_.coef_", np.zeros(3)),
        r"ARXRegressor.coef_ has shape \(3,\)"),
    "history of the wrong type": ("arx", lambda m, s: _set(m, "history", "3"),
                                  "parameter history is '3'"),
    "layout of another type": ("arx", lambda m, s: _set(m, "layout_", {"history": 3}),
                               "layout_ is"),
    "regressor parameter other than the forecaster's": (
        "knn", lambda m, s: _set(m, "regressor_.-1.n_neighbors", 3),
        "KNNRegressor has n_neighbors=3 where its parameters give 10"),
    "tree child outside the tree": (
        "gbm", lambda m, s: _gbm_tree(m, lambda n: n["right"].__setitem__(0, 10 ** 6)),
        "tree 0 of its HistGradientBoostingRegressor points outside itself"),
    "tree that loops": (
        "gbm", lambda m, s: _gbm_tree(m, lambda n: n["left"].__setitem__(0, 0)),
        "points outside itself"),
    "tree splitting on a column past the window": (
        "gbm", lambda m, s: _gbm_tree(m, lambda n: n["feature_idx"].__setitem__(0, 99)),
        "points outside itself"),
    "k-d tree child past the tree": ("knn", lambda m, s: _kd_tree(m, 3, 10 ** 6),
                                     "k-d trees point outside themselves or their data"),
    "k-d tree that loops": ("knn", lambda m, s: _kd_tree(m, 2, 0),
                            "k-d trees point outside themselves"),
    "k-d tree leaf past the data": ("knn", lambda m, s: _kd_tree(m, 1, 10 ** 6),
                                    "k-d trees point outside themselves or their data"),
    "k-d tree shallower than it is": ("knn", lambda m, s: _set(m, "regressor_.-1.tree_depth_",
                                                               1),
                                      "tree_depth_ is 1, but its deepest tree is"),
    "tree coordinates reading past the window": (
        "knn", lambda m, s: _set(m, "regressor_.-1.coords_columns_",
                                 m.regressor_[-1].coords_columns_ + 10),
        "columns do not partition the window's as its grouped_columns"),
    "grouped columns past the window": (
        "knn", lambda m, s: _set(m, "regressor_.-1.group_columns_",
                                 m.regressor_[-1].group_columns_ + 10),
        "columns do not partition the window's as its grouped_columns"),
    "a group's root inside another tree": (
        "knn", lambda m, s: _set(m, "regressor_.-1.group_roots_",
                                 np.roll(m.regressor_[-1].group_roots_ + 1, 1)),
        "k-d trees point outside themselves or their data"),
    "groups miscounted": ("knn", lambda m, s: _set(m, "regressor_.-1.n_groups_", 1),
                          "n_groups_ is 1"),
    "groups farther apart than they are": (
        "knn", lambda m, s: _set(m, "regressor_.-1.group_separation_",
                                 m.regressor_[-1].group_separation_ * 2),
        "group_separation_ is not its groups' separation"),
    "filter rows of another type": (
        "knn", lambda m, s: _set(m, "regressor_.-1.tree_rows_",
                                 m.regressor_[-1].tree_rows_.astype(np.float16)),
        "tree_rows_ is not a finite float32 or float64 array"),
    "k-d tree index past the data": (
        "knn", lambda m, s: _set(m, "regressor_.-1.tree_index_",
                                 m.regressor_[-1].tree_index_ + 1),
        "k-d trees point outside themselves or their data"),
    "method replaced by an allowed object": (
        "knn", lambda m, s: _set(m, "regressor_.-1.predict", copy.deepcopy(m.regressor_[0])),
        "KNNRegressor holds its own predict, in place of its class's"),
    "scaler of another width": ("knn", lambda m, s: _set(m, "regressor_.0.scale_", np.ones(2)),
                                r"StandardScaler.scale_ has shape \(2,\)"),
}


@pytest.mark.parametrize("case", list(STRUCTURE))
def test_structure_is_checked(small, case, tmp_path):
    kind, change, message = STRUCTURE[case]
    path = tmp_path / "crafted.skops"
    crafted = change(small[kind], small)
    craft(path, crafted)
    with pytest.raises(ValueError, match="is not a tari model file: .*" + message):
        load_model(path)
    with pytest.raises(ValueError, match="save_model writes only tari's own forecasters"):
        save_model(crafted, tmp_path / "out.skops")
    assert not (tmp_path / "out.skops").exists()


def test_save_model_writes_only_what_load_model_reads(synthetic_train, tmp_path):
    from sklearn.linear_model import Ridge

    from forecast import NextStateForecaster

    f = NextStateForecaster(Ridge(), history=2).fit(synthetic_train)
    with pytest.raises(ValueError, match="NextStateForecaster is not one of ARXForecaster, "
                                         "GBMForecaster, KNNForecaster"):
        save_model(f, tmp_path / "m.skops")

    class Mine(ARXForecaster):
        pass

    with pytest.raises(ValueError, match="Mine is not one of ARXForecaster"):
        save_model(Mine(history=2).fit(synthetic_train), tmp_path / "m.skops")
    craft(tmp_path / "mine.skops", Mine(history=2).fit(synthetic_train))
    with pytest.raises(ValueError, match="holds tests.forecast.test_persistence.Mine, which"):
        load_model(tmp_path / "mine.skops")
    f = ARXForecaster(history=2).fit(synthetic_train)
    f.note = print                                  # a function added after fitting
    with pytest.raises(ValueError, match=r"the model holds builtins.print \(a type or "
                                         "function\\), which tari never writes"):
        save_model(f, tmp_path / "m.skops")
    del f.note
    with pytest.raises(ValueError, match=r"metadata\['info'\]\['n'\] is a numpy.int64; model "
                                         "files store only JSON values"):
        save_model(f, tmp_path / "m.skops", metadata={"info": {"n": np.int64(3)}})
    with pytest.raises(ValueError, match="metadata has the key 1"):
        save_model(f, tmp_path / "m.skops", metadata={1: "x"})
    assert not (tmp_path / "m.skops").exists()


def test_the_allow_list_follows_the_forecasters(synthetic_train, tmp_path, monkeypatch):
    """A forecaster fitting another regressor changes the list, with no list to edit."""
    from sklearn.neighbors import RadiusNeighborsRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    name = "sklearn.neighbors._regression.RadiusNeighborsRegressor"
    assert name not in {n for _, n in persistence.trusted_types()}
    monkeypatch.setattr(KNNForecaster, "_make_regressor", lambda self, layout: make_pipeline(
        StandardScaler(), RadiusNeighborsRegressor(radius=5.0)))
    persistence.trusted_types.cache_clear()
    try:
        assert name in {n for _, n in persistence.trusted_types()}
        f = KNNForecaster(history=2).fit(synthetic_train)
        save_model(f, tmp_path / "m.skops")
        assert type(load_model(tmp_path / "m.skops")[0].regressor_[-1]).__name__ == \
            "RadiusNeighborsRegressor"
    finally:
        monkeypatch.undo()
        persistence.trusted_types.cache_clear()
    with pytest.raises(ValueError, match=f"holds {name}"):
        load_model(tmp_path / "m.skops")


def test_a_file_is_checked_against_its_own_forecasters_types(shipped, tmp_path,
                                                              monkeypatch):
    """Loading an ARX file fits no sample of the other forecasters (whose kernels would
    compile), and refuses an estimator only another forecaster writes."""
    path = tmp_path / "m.skops"
    save_model(shipped["arx"], path)

    def refuse(self, *args, **kwargs):
        raise AssertionError(f"a {type(self).__name__} was fitted")

    persistence.trusted_types.cache_clear()
    for cls in (KNNForecaster, GBMForecaster):
        monkeypatch.setattr(cls, "fit", refuse)
    try:
        assert type(load_model(path)[0]) is ARXForecaster
        with pytest.raises(AssertionError, match="a (KNN|GBM)Forecaster was fitted"):
            persistence.trusted_types()     # the check itself can fail
    finally:
        monkeypatch.undo()
        persistence.trusted_types.cache_clear()
    mixed = copy.deepcopy(shipped["arx"])
    mixed.regressor_ = shipped["knn"].regressor_
    craft(path, mixed)
    with pytest.raises(ValueError, match=r"holds sklearn.pipeline.Pipeline, "
                                         "which tari never writes into a model file of "
                                         "ARXForecaster"):
        load_model(path)
    with pytest.raises(ValueError, match="forecaster must be one of ARXForecaster"):
        persistence.trusted_types(dict)


def test_documents_of_another_shape_are_not_tari_files(shipped, tmp_path):
    path = tmp_path / "m.skops"
    model = shipped["arx"]
    for doc in ({"format": np.zeros(2), "versions": {}, "metadata": {}, "model": model},
                {"format": persistence.FORMAT, "versions": {"tari": np.zeros(1)},
                 "metadata": {}, "model": model},
                {"format": persistence.FORMAT, "versions": persistence._versions(),
                 "metadata": {}, "model": model, "extra": 1}):
        sio.dump(doc, path)
        with pytest.raises(ValueError, match="is not a tari forecaster file"):
            load_model(path)
    craft(path, model, {"x": np.zeros(2)})
    with pytest.raises(ValueError, match=r"is not a tari model file: metadata\['x'\] is a "
                                         "numpy.ndarray"):
        load_model(path)
