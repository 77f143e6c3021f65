"""Model files: skops, and only the types tari's own forecasters are made of.

Loading a model file runs no code from it: every type the file names is checked against an
exact allow-list before skops builds anything, and the forecaster it holds is then checked
against the structure its own parameters imply. The allow-list is not written by hand: it
is the set of types :func:`~forecast.save_model` writes for every shipped forecaster,
found by writing small fitted instances of each
(:func:`~forecast.persistence.trusted_types`), so it follows the forecasters when they
change.
"""

from __future__ import annotations

import functools
import io
import json
import math
import os
import zipfile
from typing import Any

import numpy as np
import sklearn
from sklearn.pipeline import Pipeline
from sklearn.utils.validation import check_is_fitted

from markovtest.files import write_file

from .checks import NotTari, expect, short
from .forecasters import NextStateForecaster
from .registry import FORECASTERS
from .windows import WindowLayout

__all__ = ["SHIPPED", "load_model", "save_model", "trusted_types"]

FORMAT = "tari-forecaster/1"

#: The forecasters a model file may hold (exactly these classes, not subclasses).
SHIPPED: tuple[type[NextStateForecaster], ...] = tuple(k.forecaster for k in FORECASTERS.values())
#: The checks of every shipped kind's fitted estimators, by type.
_FITTED_CHECKS: dict[type, Any] = {t: check for k in FORECASTERS.values()
                                   for t, check in k.fitted_checks.items()}

# skops nodes that stand for a function (called when the model runs), never for data
_CALLABLE_LOADERS = frozenset({"FunctionNode", "MethodNode", "PartialNode",
                               "OperatorFuncNode"})
# the window layouts trusted_types fits on: the smallest (2 columns; kNN builds a k-d tree)
# and a wide one with static features and the step index (19 columns; kNN goes brute force)
_SAMPLE_LAYOUTS = ({"history": 1},
                   {"history": 8, "features": ("f1", "f2"), "step_index": True})
_SMALL = {"max_iter": 3}
# every kind of JSON value, as metadata (tari fit stores its column description so)
_SAMPLE_METADATA = {"text": "x", "int": 1, "float": 0.5, "bool": True, "none": None,
                    "list": [1, "a"], "dict": {"k": 1.0}}


def _versions() -> dict[str, str]:
    from markovtest import __version__

    return {"tari": __version__, "scikit-learn": sklearn.__version__}


def _document(model: NextStateForecaster, metadata: dict[str, Any] | None) -> dict[str, Any]:
    """What a model file holds."""
    return {"format": FORMAT, "versions": _versions(), "metadata": dict(metadata or {}),
            "model": model}


def _node_types(schema: Any) -> list[tuple[str, str]]:
    """``(loader, "module.name")`` of every node of a skops schema, in file order.

    Walks the whole JSON document (not only the places skops reads), so nothing skops
    could build is missed; a bound method is named with its function.
    """
    found: list[tuple[str, str]] = []
    stack = [schema]
    while stack:
        x = stack.pop()
        if isinstance(x, dict):
            if "__loader__" in x:
                name = f"{x.get('__module__')}.{x.get('__class__')}"
                if x["__loader__"] == "MethodNode":
                    name += f".{(x.get('content') or {}).get('func')}"
                found.append((str(x["__loader__"]), name))
            stack.extend(reversed(list(x.values())))
        elif isinstance(x, list):
            stack.extend(reversed(x))
    return found


def _read_schema(data: bytes) -> Any:
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        return json.loads(z.read("schema.json"))


def _sample_windows(n_columns: int, n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    X = rng.random((n, n_columns))
    return X, np.clip(X[:, 0] + rng.normal(0, 0.05, n), 0, 1)


@functools.cache
def trusted_types(forecaster: type[NextStateForecaster] | None = None
                  ) -> frozenset[tuple[str, str]]:
    """The exact set of types a model file may hold: those save_model writes.

    Derived, not listed by hand: one small fitted instance of every shipped forecaster
    (``SHIPPED``) in each sample layout (the smallest window, and one with static
    features and the step index), written by :func:`~forecast.save_model`'s own document
    with sample metadata holding every kind of JSON value, and the types of every skops
    node collected. Computed once per process and forecaster.

    Parameters
    ----------
    forecaster : type, optional
        One of ``SHIPPED``: only the types a file of that forecaster holds (what loading
        a file of one forecaster checks against, so that loading an ARX model does not
        fit, and compile the kernels of, a kNN one); default every shipped forecaster's.

    Returns
    -------
    frozenset of (str, str)
        ``(skops loader, "module.name")`` pairs.

    Raises
    ------
    RuntimeError
        If a shipped forecaster would write a function into its file (then no file
        could be trusted not to run code).

    Examples
    --------
    >>> from forecast.persistence import trusted_types
    >>> ("ObjectNode", "forecast.arx.ARXForecaster") in trusted_types()
    True
    >>> any(name.startswith("sklearn.preprocessing._function") for _, name in trusted_types())
    False
    >>> from forecast import ARXForecaster
    >>> any("KNNRegressor" in name for _, name in trusted_types(ARXForecaster))
    False
    """
    import skops.io as sio

    if forecaster is None:
        # (mypy takes a class for unhashable here)
        return frozenset().union(*(trusted_types(cls) for cls in SHIPPED))  # type: ignore[arg-type]
    if forecaster not in SHIPPED:
        raise ValueError(f"forecaster must be one of {', '.join(c.__name__ for c in SHIPPED)}; "
                         f"got {forecaster!r}")
    found: set[tuple[str, str]] = set()
    for layout in _SAMPLE_LAYOUTS:
        model = forecaster(**layout)
        # small: a few boosting iterations (types do not depend on their number)
        model.set_params(**{k: v for k, v in _SMALL.items() if k in model.get_params()})
        model.fit(*_sample_windows(len(model._layout().names)))
        data = sio.dumps(_document(model, _SAMPLE_METADATA))
        found.update(_node_types(_read_schema(data)))
    functions = sorted(name for loader, name in found if loader in _CALLABLE_LOADERS)
    if functions:  # pragma: no cover - a shipped forecaster holding a function
        raise RuntimeError(f"a shipped forecaster writes functions ({', '.join(functions)})")
    return frozenset(found)


def _check_metadata(value: Any, where: str = "metadata") -> None:
    """Refuse metadata that are not plain JSON values (str keys)."""
    if isinstance(value, dict):
        for k, v in value.items():
            if not isinstance(k, str):
                raise ValueError(f"{where} has the key {k!r}; model files store only str keys")
            _check_metadata(v, f"{where}[{k!r}]")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_metadata(v, f"{where}[{i}]")
    elif value is not None and type(value) not in (str, int, float, bool):
        raise ValueError(f"{where} is a {type(value).__module__}.{type(value).__qualname__}; "
                         "model files store only JSON values (str, int, float, bool, None, "
                         "list, dict)")


def _audit(data: bytes, where: str, verb: str) -> list[str]:
    """Refuse a skops file naming a type outside ``trusted_types()``.

    Returns the types skops itself does not trust by default (to pass to its loader).
    """
    import skops.io as sio

    try:
        nodes = _node_types(_read_schema(data))
        untrusted = sio.get_untrusted_types(data=data)
    except Exception as exc:  # zipfile, json, recursion and skops's own errors
        raise ValueError(f"{where} is corrupt or not a skops file ({type(exc).__name__})") \
            from None
    # a file naming one shipped forecaster is checked against that forecaster's types
    kinds = {f"{c.__module__}.{c.__qualname__}": c for c in SHIPPED}
    named = {kinds[name] for _, name in nodes if name in kinds}
    kind = named.pop() if len(named) == 1 else None
    allowed = trusted_types(kind)  # type: ignore[arg-type]
    of = f" of {kind.__name__}" if kind else ""
    for loader, name in nodes:
        if (loader, name) not in allowed:
            what = (" (a function)" if loader in _CALLABLE_LOADERS
                    else " (a type or function)" if loader == "TypeNode" else "")
            raise ValueError(
                f"{where} holds {name}{what}, which tari never writes into a model file{of}; "
                f"refusing to {verb} it (only the types of tari's own forecasters are "
                "trusted: forecast.persistence.trusted_types())")
    unseen = sorted(set(untrusted) - {name for _, name in nodes})
    if unseen:  # pragma: no cover - skops reads a node this audit did not walk
        raise ValueError(f"{where} holds {unseen[0]}, which tari never writes into a model "
                         f"file; refusing to {verb} it")
    return untrusted


def _describe(est: Any) -> str:
    steps = getattr(est, "steps", None) if isinstance(est, Pipeline) else None
    if isinstance(steps, list):
        names = [type(s[1]).__name__ if isinstance(s, tuple) and len(s) == 2 else "?"
                 for s in steps]
        return f"Pipeline({', '.join(names)})"
    return type(est).__name__


def _same_kind(est: Any, template: Any) -> bool:
    if type(est) is not type(template):
        return False
    if not isinstance(template, Pipeline):
        return True
    steps = est.__dict__.get("steps")
    return (isinstance(steps, list) and len(steps) == len(template.steps)
            and all(isinstance(s, tuple) and len(s) == 2 and s[0] == t[0]
                    and _same_kind(s[1], t[1])
                    for s, t in zip(steps, template.steps, strict=True)))


def _estimators(est: Any) -> list[Any]:
    """The estimator and, for a pipeline, its steps."""
    return [est, *(s for _, s in est.steps)] if isinstance(est, Pipeline) else [est]


def _same_param(value: Any, template: Any) -> bool:
    if isinstance(template, (list, tuple)):
        return (type(value) is type(template) and len(value) == len(template)
                and all(_same_param(v, t) for v, t in zip(value, template, strict=True)))
    if hasattr(template, "get_params"):
        return type(value) is type(template)
    return type(value) is type(template) and bool(value == template)


def _check_params(model: NextStateForecaster) -> WindowLayout:
    """The forecaster's parameters have the types of its defaults and give its layout."""
    name = type(model).__name__
    defaults = type(model)().get_params(deep=False)
    try:
        params = model.get_params(deep=False)
    except AttributeError as exc:
        raise NotTari(f"the {name} lacks a parameter ({exc})") from None
    for key, default in defaults.items():
        value = params[key]
        if default is None or isinstance(default, (bool, str)):
            ok = type(value) is type(default)
        elif isinstance(default, int):
            ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
        elif isinstance(default, float):
            ok = (isinstance(value, (int, float, np.integer, np.floating))
                  and not isinstance(value, bool) and math.isfinite(value))
        else:  # the features: a tuple of str
            ok = isinstance(value, tuple) and all(type(v) is str for v in value)
        expect(ok, f"the {name}'s parameter {key} is {short(value)}")
    try:
        layout = model._layout()
    except ValueError as exc:
        raise NotTari(f"the {name}'s parameters are invalid ({exc})") from None
    held = model.__dict__.get("layout_")
    expect(type(held) is WindowLayout and held.__dict__ == layout.__dict__,
            f"the {name}'s layout_ is {short(held)}, but its parameters give {layout}")
    n_train = model.__dict__.get("n_train_")
    expect(isinstance(n_train, int) and not isinstance(n_train, bool) and n_train >= 1,
            f"the {name}'s n_train_ is {short(n_train)}")
    return layout


# deeper checks of the fitted state, by estimator class (every estimator also gets the
# generic ones: fitted, n_features_in_ equal to the window's width)


def _check_structure(model: Any) -> None:
    """Raise NotTari unless ``model`` is a shipped forecaster as it would have fitted itself.

    Its class is one of ``SHIPPED``; its parameters have their defaults' types and give
    its ``layout_``; its ``regressor_`` is exactly the kind (class, pipeline steps,
    parameters) the forecaster builds for that layout, fitted on as many columns, with
    fitted arrays of the implied shapes and trees that stay inside themselves.
    """
    expect(type(model) in SHIPPED, f"a {type(model).__module__}.{type(model).__qualname__}"
            f" is not one of {', '.join(c.__name__ for c in SHIPPED)}")
    name = type(model).__name__
    layout = _check_params(model)
    template = model._make_regressor(layout)
    reg = model.__dict__.get("regressor_")
    expect(_same_kind(reg, template), f"the {name}'s regressor_ is {_describe(reg)} but "
            f"{name} fits {_describe(template)}")
    n = len(layout.names)
    for obj in (model, *_estimators(reg)):
        # an instance attribute named like a method or property would be called instead
        shadow = [k for k in obj.__dict__
                  if callable(getattr(type(obj), k, None))
                  or isinstance(getattr(type(obj), k, None), property)]
        expect(not shadow, f"the {name}'s {type(obj).__name__} holds its own "
                f"{', '.join(shadow)}, in place of its class's")
    for est, tmpl in zip(_estimators(reg), _estimators(template), strict=True):
        width = est.__dict__.get("n_features_in_", getattr(est, "n_features_in_", None))
        expect(width == n, f"the {name}'s regressor_ takes {short(width)} columns but its "
                f"layout has {n}")
        for key, want in tmpl.get_params(deep=False).items():
            have = est.__dict__.get(key)
            expect(key == "steps" or _same_param(have, want),
                    f"the {name}'s {type(est).__name__} has {key}={short(have)} where its "
                    f"parameters give {short(want)}")
        try:
            check_is_fitted(est)
        except Exception:
            raise NotTari(f"the {name}'s {type(est).__name__} is not fitted") from None
        check = _FITTED_CHECKS.get(type(est))
        if check is not None:
            try:
                check(est, n)
            except NotTari as exc:
                raise NotTari(f"the {name}'s regressor_ does not fit its layout: {exc}") \
                    from None


def _check(model: Any, prefix: str) -> None:
    """:func:`_check_structure`, any failure as one ValueError beginning with ``prefix``."""
    try:
        _check_structure(model)
    except NotTari as exc:
        raise ValueError(f"{prefix}: {exc}") from None
    except Exception as exc:  # a crafted object without the attributes the checks read
        raise ValueError(f"{prefix}: its content does not have the form a "
                         f"{type(model).__name__} fits ({type(exc).__name__}: "
                         f"{short(str(exc))})") from None


def save_model(model: NextStateForecaster, path: str | os.PathLike[str],
               metadata: dict[str, Any] | None = None) -> None:
    """Write a fitted forecaster to a skops file with the tari and scikit-learn versions.

    Only what :func:`load_model` will read back is written: one of tari's own forecasters
    (``forecast.persistence.SHIPPED``) as it fitted itself, and metadata of plain JSON
    values.

    Parameters
    ----------
    model : ARXForecaster, GBMForecaster or KNNForecaster
        A fitted forecaster.
    path : str or path-like
        Output file (conventionally ``.skops``); written atomically.
    metadata : dict, optional
        Extra information to store (columns, threshold, ...): str keys and JSON values
        (str, int, float, bool, None, list, dict).

    Raises
    ------
    ValueError
        If the model is not a fitted forecaster, not one of the three shipped classes (a
        :class:`NextStateForecaster` around another regressor cannot be checked when it
        is loaded), or was changed after fitting; or a metadata value is not JSON.

    Examples
    --------
    >>> import tempfile, os
    >>> from forecast import ARXForecaster, load_model, save_model
    >>> from policy.synthetic.agents import make_agents, simulate_agents
    >>> f = ARXForecaster(history=2).fit(simulate_agents(make_agents(9, random_state=0),
    ...                                           random_state=0))
    >>> path = os.path.join(tempfile.mkdtemp(), "m.skops")
    >>> save_model(f, path, metadata={"threshold": 0.25})
    >>> model, meta = load_model(path)
    >>> meta["threshold"], type(model).__name__
    (0.25, 'ARXForecaster')
    """
    import skops.io as sio

    if not isinstance(model, NextStateForecaster) or not hasattr(model, "regressor_"):
        raise ValueError("save_model needs a fitted NextStateForecaster")
    _check_metadata(dict(metadata or {}))
    _check(model, "save_model writes only tari's own forecasters as they fitted themselves")
    data = sio.dumps(_document(model, metadata))
    _audit(data, "the model", "write")
    write_file(path, lambda tmp: tmp.write_bytes(data))  # the bytes audited


def load_model(path: str | os.PathLike[str]) -> tuple[NextStateForecaster, dict[str, Any]]:
    """Read a model file written by :func:`save_model`, trusting only what it writes.

    No code in the file runs. Before skops builds anything, every type the file names must
    be one :func:`save_model` writes for tari's own forecasters
    (:func:`forecast.persistence.trusted_types`: no functions, no other estimators); after
    loading, the forecaster must be an ARX, GBM or kNN forecaster whose regressor is
    exactly the kind its parameters build, fitted on its layout's columns, with arrays of
    the implied shapes and trees that stay inside themselves.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    model : ARXForecaster, GBMForecaster or KNNForecaster
    metadata : dict

    Raises
    ------
    ValueError
        If the file is missing, unreadable, corrupt or truncated; names a type tari does
        not write (the first one is named); is not a tari model file (its forecaster
        disagrees with its own layout or parameters); or was written by another version of
        tari or scikit-learn.

    Examples
    --------
    See :func:`save_model`.
    """
    import skops.io as sio

    path = os.fspath(path)
    where = f"model file {path!r}"
    if not os.path.exists(path):
        raise ValueError(f"{where} does not exist")
    try:
        with open(path, "rb") as fh:  # one read: what is checked is what is loaded
            data = fh.read()
    except OSError as exc:
        raise ValueError(f"{where} cannot be read ({exc.strerror})") from None
    untrusted = _audit(data, where, "load")
    try:
        doc = sio.loads(data, trusted=untrusted)
    except Exception as exc:
        raise ValueError(f"{where} is corrupt ({type(exc).__name__}: {exc})") from None
    if (not isinstance(doc, dict) or set(doc) != {"format", "versions", "metadata", "model"}
            or not isinstance(doc["format"], str) or doc["format"] != FORMAT
            or not isinstance(doc["versions"], dict)
            or not all(isinstance(v, str) for v in doc["versions"].values())):
        raise ValueError(f"{path!r} is not a tari forecaster file")
    written, here = doc["versions"], _versions()
    if written != here:
        raise ValueError(
            f"{where} was written by tari {written.get('tari')} with scikit-learn "
            f"{written.get('scikit-learn')}; this is tari {here['tari']} with scikit-learn "
            f"{here['scikit-learn']}: refit the model with this version"
        )
    not_tari = f"{path!r} is not a tari model file"
    model, metadata = doc["model"], doc["metadata"]
    if not isinstance(metadata, dict):
        raise ValueError(f"{not_tari}: its metadata are a {type(metadata).__name__}")
    try:
        _check_metadata(metadata)
    except ValueError as exc:
        raise ValueError(f"{not_tari}: {exc}") from None
    _check(model, not_tari)
    return model, metadata
