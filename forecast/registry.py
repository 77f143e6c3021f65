"""The forecaster kinds by name: the one place a name becomes a forecaster.

Every command, policy and experiment that takes a forecaster by name (``tari fit
--forecaster``, :func:`policy.make_policy`, the synthetic experiment) builds it here.
A new kind is one module (its class, its compiled rollout, the checks of its model files:
a :class:`~forecast.forecasters.ForecasterKind`) plus one entry in :data:`FORECASTERS`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from markovtest.seeds import RandomState

from . import arx, gbm, knn
from .forecasters import ForecasterKind, NextStateForecaster

__all__ = ["FORECASTERS", "make_forecaster"]

#: The forecaster kinds by their command-line name: each kind's class, its compiled
#: rollout and the checks of its model files (:class:`~forecast.forecasters.ForecasterKind`).
FORECASTERS: dict[str, ForecasterKind] = {"arx": arx.KIND, "gbm": gbm.KIND, "knn": knn.KIND}


def make_forecaster(kind: str, history: int = 7, features: tuple[str, ...] = (),
                    random_state: RandomState = 0,
                    **params: Any) -> NextStateForecaster:
    """An unfitted forecaster of a kind given by name.

    Parameters
    ----------
    kind : {"arx", "gbm", "knn"}
        A key of :data:`FORECASTERS`.
    history : int, default=7
        Past states in a window.
    features : tuple of str, default=()
        Static feature columns.
    random_state : int, numpy.random.Generator or None, default=0
        The seed, for the kinds that draw random numbers (``gbm``; a Generator gives the
        seed by drawing it); the others take none.
    **params
        Any other parameter of the kind's class (``target="change"``, ``max_leaf_nodes``).

    Returns
    -------
    NextStateForecaster

    Raises
    ------
    ValueError
        If the kind is unknown.
    TypeError
        If a parameter is not one of the kind's.

    Examples
    --------
    >>> from forecast import make_forecaster
    >>> make_forecaster("knn", 8)
    KNNForecaster(history=8)
    >>> make_forecaster("gbm", 7, target="level", max_leaf_nodes=127)
    GBMForecaster(max_leaf_nodes=127, target='level')
    """
    if kind not in FORECASTERS:
        raise ValueError(f"unknown forecaster {kind!r}; choose from {', '.join(FORECASTERS)}")
    cls = FORECASTERS[kind].forecaster
    kwargs: dict[str, Any] = {"history": history, "features": tuple(features), **params}
    known = cls().get_params()
    if "random_state" in known:
        kwargs["random_state"] = (int(random_state.integers(2**31 - 1))
                                  if isinstance(random_state, np.random.Generator)
                                  else random_state)
    unknown = sorted(set(kwargs) - set(known))
    if unknown:
        raise TypeError(f"{cls.__name__} has no parameter {', '.join(unknown)}")
    return cls(**kwargs)
