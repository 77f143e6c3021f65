"""Discretisation of continuous states: thresholds, equal-width bins, quantile bins."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .exceptions import DiscretizationWarning
from .panel import Panel, as_panel

__all__ = ["discretize"]


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def discretize(
    data: Any,
    threshold: float | list[float] | None = None,
    bins: int | None = None,
    quantiles: int | None = None,
    value_range: tuple[float, float] | None = None,
) -> Panel:
    """Map continuous states to symbols; missing stays missing.

    Give exactly one of ``threshold``, ``bins`` or ``quantiles``.

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Numeric states.
    threshold : float or list of float, optional
        Cut points: a state ``s`` gets the symbol ``#{c : c <= s}``, so with one threshold
        ``s >= threshold`` is 1 (engaging) and ``s < threshold`` is 0.
    bins : int, optional
        Number of equal-width bins over ``value_range`` (default the observed min and
        max); the top edge is closed.
    quantiles : int, optional
        Number of bins with (about) equal counts, edges at the empirical quantiles of the
        observed states. Tied edges (many equal values) are merged, with a
        :class:`~markovtest.exceptions.DiscretizationWarning` saying how many bins remain.
    value_range : (float, float), optional
        Range for ``bins``; states outside it are an error.

    Returns
    -------
    Panel
        The same arms, times, actions and features, with integer-coded states whose
        ``categories`` are interval labels such as ``"[0.25, inf)"``.

    Raises
    ------
    ValueError
        If none or several of the methods are given, the states are not numeric, the
        thresholds are not increasing, or ``bins``/``quantiles`` is below 2.

    Examples
    --------
    >>> from markovtest import discretize
    >>> p = discretize([[0.1, 0.3, None, 0.9]], threshold=0.25)
    >>> p.states.tolist(), p.categories
    ([[0.0, 1.0, nan, 1.0]], ('(-inf, 0.25)', '[0.25, inf)'))
    >>> discretize([0, 1, 2, 3, 4, 5], bins=3).states.tolist()
    [[0.0, 0.0, 1.0, 1.0, 2.0, 2.0]]
    """
    panel = as_panel(data)
    chosen = [n for n, v in (("threshold", threshold), ("bins", bins),
                             ("quantiles", quantiles)) if v is not None]
    if len(chosen) != 1:
        raise ValueError(
            "give exactly one of threshold, bins or quantiles"
            + (f"; got {', '.join(chosen)}" if chosen else "")
        )
    if panel.categories is not None:
        raise ValueError("states are categorical labels; only numeric states can be discretised")
    s = panel.states
    obs = s[~np.isnan(s)]
    if obs.size == 0:
        raise ValueError("no observed states to discretise")
    cuts = _cuts(obs, threshold, bins, quantiles, value_range)
    codes = np.full(s.shape, np.nan)
    ok = ~np.isnan(s)
    codes[ok] = np.searchsorted(cuts, s[ok], side="right")
    return Panel(
        codes, panel.actions, arms=panel.arms, times=panel.times, features=panel.features,
        categories=_labels(cuts), present=panel.present, names=panel.names,
    )


def _cuts(obs: np.ndarray, threshold: Any, bins: Any, quantiles: Any,
          value_range: Any) -> np.ndarray:
    """The inner bin edges of ``discretize``'s one rule, checked, for the observed states."""
    if threshold is not None:
        cuts = np.atleast_1d(np.asarray(threshold, dtype=float))
        if cuts.ndim != 1 or not np.all(np.isfinite(cuts)):
            raise ValueError(f"threshold must be finite numbers; got {threshold!r}")
        if np.any(np.diff(cuts) <= 0):
            raise ValueError(f"thresholds must be strictly increasing; got {cuts.tolist()}")
    else:
        n = bins if bins is not None else quantiles
        name = "bins" if bins is not None else "quantiles"
        if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 2:
            raise ValueError(f"{name} must be an integer >= 2; got {n!r}")
        if bins is not None:
            lo, hi = value_range if value_range is not None else (obs.min(), obs.max())
            if not hi > lo:
                raise ValueError(f"value_range must have max > min; got ({lo}, {hi})")
            if obs.min() < lo or obs.max() > hi:
                raise ValueError(
                    f"states outside value_range ({lo}, {hi}): min {obs.min()}, max {obs.max()}"
                )
            cuts = np.linspace(lo, hi, n + 1)[1:-1]
        else:
            cuts = np.quantile(obs, np.linspace(0, 1, n + 1)[1:-1])
            uniq = np.unique(cuts)
            # an edge equal to the minimum would leave the first bin empty
            uniq = uniq[uniq > obs.min()]
            if len(uniq) < len(cuts):
                warnings.warn(
                    f"{len(cuts) - len(uniq)} of the {n - 1} quantile edges are tied "
                    f"(many equal states); using {len(uniq) + 1} bins instead of {n}",
                    DiscretizationWarning, stacklevel=3,
                )
            cuts = uniq
    return cuts


def _labels(cuts: np.ndarray) -> tuple[str, ...]:
    """The interval labels ``(-inf, c1)``, ``[c1, c2)``, ..., ``[cn, inf)`` of the bins."""
    edges = [-np.inf, *cuts.tolist(), np.inf]
    return tuple(
        f"({_fmt(a)}, {_fmt(b)})" if a == -np.inf else f"[{_fmt(a)}, {_fmt(b)})"
        for a, b in zip(edges[:-1], edges[1:], strict=True)
    )
