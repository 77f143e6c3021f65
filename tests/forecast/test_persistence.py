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
    with pytest.raises(ValueError, match="holds pandas._libs.tslibs.timestamps.Timestamp, which tari never"):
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
