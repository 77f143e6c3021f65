"""The shared checks of a model file's fitted arrays (each forecaster kind adds its own).

A check raises :class:`NotTari` with what it found; :func:`forecast.load_model` turns it
into one ``ValueError`` saying the file is not a tari model file.
"""

from __future__ import annotations

import reprlib
from typing import Any

import numpy as np

__all__ = ["NotTari", "expect", "fitted_array", "short"]


class NotTari(Exception):
    """A forecaster whose content disagrees with what its class and parameters imply.

    Examples
    --------
    >>> from forecast.checks import NotTari, expect
    >>> try:
    ...     expect(False, "its ARXRegressor.coef_ is not finite")
    ... except NotTari as exc:
    ...     print(exc)
    its ARXRegressor.coef_ is not finite
    """


def short(value: Any) -> str:
    """A value as a short one-line text, for messages.

    Examples
    --------
    >>> from forecast.checks import short
    >>> short(list(range(100)))
    '[0, 1, 2, 3, 4, 5, ...]'
    """
    return " ".join(reprlib.repr(value).split())


def expect(ok: Any, message: str) -> None:
    """Raise :class:`NotTari` with ``message`` unless ``ok``.

    Examples
    --------
    >>> from forecast.checks import expect
    >>> expect(True, "never raised")
    """
    if not ok:
        raise NotTari(message)


def fitted_array(est: Any, attr: str, shape: tuple[int | None, ...], dtype: Any = np.float64,
           finite: bool = True) -> np.ndarray:
    """A fitted array attribute of the given shape (None: any length) and dtype.

    Examples
    --------
    >>> import numpy as np
    >>> from forecast import ARXRegressor
    >>> from forecast.checks import fitted_array
    >>> reg = ARXRegressor().fit(np.eye(3), np.arange(3.0))
    >>> fitted_array(reg, "coef_", (3,)).shape
    (3,)
    """
    a = est.__dict__.get(attr)
    where = f"{type(est).__name__}.{attr}"
    expect(type(a) is np.ndarray, f"its {where} is not an array")
    expect(a.dtype == dtype and a.ndim == len(shape)
            and all(n is None or n == m for n, m in zip(shape, a.shape, strict=True)),
            f"its {where} has shape {a.shape} and dtype {a.dtype}, not "
            f"{tuple('n' if n is None else n for n in shape)} and {np.dtype(dtype)}")
    if finite:
        expect(np.isfinite(a).all(), f"its {where} is not finite")
    return a
