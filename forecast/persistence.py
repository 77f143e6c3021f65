"""Safe model files: skops (no code runs on load), with the versions that wrote them."""

from __future__ import annotations

import os
from typing import Any

import sklearn

from markovtest._files import write_file

from .forecasters import NextStateForecaster

__all__ = ["load_model", "save_model"]

FORMAT = "tari-forecaster/1"
# Types a model file may hold: this toolkit's, scikit-learn's and numpy's; nothing else loads.
_TRUSTED_PREFIXES = ("forecast.", "sklearn.", "numpy.", "builtins.", "collections.")


def _versions() -> dict[str, str]:
    from markovtest import __version__

    return {"tari": __version__, "scikit-learn": sklearn.__version__}


def save_model(model: NextStateForecaster, path: str | os.PathLike[str],
               metadata: dict[str, Any] | None = None) -> None:
    """Write a fitted forecaster to a skops file with the tari and scikit-learn versions.

    Parameters
    ----------
    model : NextStateForecaster
        A fitted forecaster.
    path : str or path-like
        Output file (conventionally ``.skops``); written atomically.
    metadata : dict, optional
        Extra JSON-like information to store (columns, threshold, ...).

    Raises
    ------
    ValueError
        If the model is not a fitted forecaster.

    Examples
    --------
    >>> import tempfile, os
    >>> from forecast import ARXForecaster, load_model, save_model
    >>> from policy.synthetic import make_agents, simulate_agents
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
    doc = {"format": FORMAT, "versions": _versions(), "metadata": dict(metadata or {}),
           "model": model}
    write_file(path, lambda tmp: sio.dump(doc, tmp))


def load_model(path: str | os.PathLike[str]) -> tuple[NextStateForecaster, dict[str, Any]]:
    """Read a model file written by :func:`save_model`, checking its format and versions.

    Only types of this toolkit, scikit-learn and numpy are loaded; no code in the file
    runs.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    model : NextStateForecaster
    metadata : dict

    Raises
    ------
    ValueError
        If the file is missing, corrupt or truncated, not a tari model file, holds types
        from elsewhere, or was written by another version of tari or scikit-learn.

    Examples
    --------
    See :func:`save_model`.
    """
    import skops.io as sio

    path = os.fspath(path)
    if not os.path.exists(path):
        raise ValueError(f"model file {path!r} does not exist")
    try:
        untrusted = sio.get_untrusted_types(file=path)
    except Exception as exc:  # skops raises zipfile, json and its own errors
        raise ValueError(f"model file {path!r} is corrupt or not a skops file "
                         f"({type(exc).__name__})") from None
    foreign = [t for t in untrusted if not t.startswith(_TRUSTED_PREFIXES)]
    if foreign:
        raise ValueError(f"model file {path!r} holds types from outside tari and scikit-learn "
                         f"({', '.join(foreign[:3])}); refusing to load it")
    try:
        doc = sio.load(path, trusted=untrusted)
    except Exception as exc:
        raise ValueError(f"model file {path!r} is corrupt ({type(exc).__name__}: {exc})") \
            from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"{path!r} is not a tari forecaster file")
    written, here = doc.get("versions", {}), _versions()
    if written != here:
        raise ValueError(
            f"model file {path!r} was written by tari {written.get('tari')} with scikit-learn "
            f"{written.get('scikit-learn')}; this is tari {here['tari']} with scikit-learn "
            f"{here['scikit-learn']}: refit the model with this version"
        )
    model = doc["model"]
    if not isinstance(model, NextStateForecaster):
        raise ValueError(f"{path!r} does not hold a forecaster")
    return model, doc["metadata"]
