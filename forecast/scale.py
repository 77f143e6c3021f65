"""The map between a programme's own state units (seconds, steps) and the [0, 1] scale."""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from markovtest import Panel

__all__ = ["StateScale"]


@dataclass(frozen=True)
class StateScale:
    """Declared range of the raw states and how it maps onto [0, 1].

    Forecasters and TARI work on engagement in [0, 1]. Raw states ``x`` in
    ``[low, high]`` map to ``(x - low) / (high - low)``, or with ``log=True`` to
    ``log(1 + x - low) / log(1 + high - low)`` (for counts such as steps, whose spread
    grows with their level). A state outside the declared range is an error, never
    clipped.

    Parameters
    ----------
    low, high : float, default 0 and 1
        The declared range (``high > low``).
    log : bool, default=False
        Use the log map.

    Examples
    --------
    >>> from forecast import StateScale
    >>> sc = StateScale(0, 120)              # seconds of a 2-minute message
    >>> sc.to_unit([30, 120]).tolist()
    [0.25, 1.0]
    >>> float(sc.to_raw(0.25))
    30.0
    >>> StateScale(0, 5527, log=True).to_unit([100]).round(3).tolist()
    [0.536]
    """

    low: float = 0.0
    high: float = 1.0
    log: bool = False

    def __post_init__(self) -> None:
        for name in ("low", "high"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) \
                    or not np.isfinite(v):
                raise ValueError(f"state scale {name} must be a finite number; got {v!r}")
        if not self.high > self.low:
            raise ValueError(f"state scale needs high > low; got [{self.low}, {self.high}]")

    def __str__(self) -> str:
        return f"[{self.low:g}, {self.high:g}]{' (log)' if self.log else ''}"

    def _span(self) -> float:
        return float(np.log1p(self.high - self.low) if self.log else self.high - self.low)

    def to_unit(self, x: Any) -> np.ndarray:
        """Raw states to [0, 1] (NaN stays NaN).

        Raises
        ------
        ValueError
            If a value lies outside ``[low, high]``.
        """
        arr = np.asarray(x, dtype=float)
        bad = ~np.isnan(arr) & ((arr < self.low) | (arr > self.high))
        if bad.any():
            raise ValueError(f"state {float(arr[bad].flat[0])!r} is outside the declared "
                             f"scale {self}")
        d = arr - self.low
        return (np.log1p(d) if self.log else d) / self._span()

    def to_raw(self, u: Any) -> np.ndarray:
        """States on [0, 1] back to raw units."""
        v = np.asarray(u, dtype=float) * self._span()
        return (np.expm1(v) if self.log else v) + self.low

    def apply(self, panel: Panel) -> Panel:
        """A copy of ``panel`` with its states mapped to [0, 1].

        Raises
        ------
        ValueError
            If the states are labels, or a state lies outside the declared range (the
            first one is named by arm and time).
        """
        if panel.categories is not None:
            raise ValueError("the state column holds labels, not numbers; a state scale "
                             "needs numeric states")
        s = panel.states
        bad = ~np.isnan(s) & ((s < self.low) | (s > self.high))
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise ValueError(
                f"{int(bad.sum())} state(s) outside the declared scale {self}: "
                f"{float(s[i, j]):g} at {panel.where(int(i), int(j))}"
            )
        out = copy.copy(panel)
        out.states = self.to_unit(s)
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (stored in model files)."""
        return {k: (bool(v) if k == "log" else float(v)) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StateScale:
        """Inverse of :meth:`to_dict`."""
        return cls(float(d["low"]), float(d["high"]), bool(d.get("log", False)))
