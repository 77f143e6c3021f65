"""The one ``random_state`` rule of tari: a seed, a Generator, or None; default 0.

Every function of ``markovtest``, ``forecast`` and ``policy`` that makes a random choice
takes ``random_state``: an integer seed, a :class:`numpy.random.Generator` (used as it is,
so it advances), or None for fresh entropy (not reproducible). The default is 0, so that
every result is reproducible as it is run. scikit-learn estimators inside the forecasters
keep scikit-learn's own convention (an int or None); :func:`forecast.make_forecaster`
draws an int from a Generator for them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["RandomState", "as_generator", "as_seed"]

#: What every ``random_state`` accepts.
RandomState = int | np.integer | np.random.Generator | None


def as_generator(random_state: Any, name: str = "random_state") -> np.random.Generator:
    """The Generator a ``random_state`` stands for (a Generator is returned as it is).

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest.seeds import as_generator
    >>> bool(as_generator(0).integers(100) == np.random.default_rng(0).integers(100))
    True
    >>> rng = np.random.default_rng(1)
    >>> as_generator(rng) is rng
    True
    """
    if isinstance(random_state, np.random.Generator):
        return random_state
    return np.random.default_rng(as_seed(random_state, name) if random_state is not None
                                 else None)


def as_seed(random_state: Any, name: str = "random_state") -> int:
    """An integer seed from a ``random_state``: itself, drawn from a Generator, or fresh.

    For code that derives several streams from one seed (one per run). A Generator gives
    the seed by drawing it (so it advances); None draws one from fresh entropy.

    Raises
    ------
    TypeError
        If ``random_state`` is not a non-negative integer, a Generator or None.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest.seeds import as_seed
    >>> as_seed(3)
    3
    >>> as_seed(np.random.default_rng(0)) == as_seed(np.random.default_rng(0))
    True
    """
    if isinstance(random_state, np.random.Generator):
        return int(random_state.integers(2**63 - 1))
    if random_state is None:
        return int(np.random.default_rng().integers(2**63 - 1))
    if isinstance(random_state, bool) or not isinstance(random_state, int | np.integer) \
            or random_state < 0:
        raise TypeError(f"{name} must be a non-negative integer seed, a numpy.random.Generator "
                        f"or None; got {type(random_state).__name__} {random_state!r}")
    return int(random_state)
