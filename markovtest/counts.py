"""Order-h transition counts over all arms of a panel."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from . import _count_kernels as kern
from ._typing import ActionContext
from .panel import Panel, as_panel

__all__ = ["TransitionCounts", "transition_counts"]

_MODES = {"none": 0, "current": 1, "history": 2}
# Above this many cells the table is kept sparse (observed cells only).
DENSE_LIMIT = 1 << 22
_INT64_MAX = np.iinfo(np.int64).max


@dataclass(frozen=True)
class Encoded:
    """Integer-coded panel ready for the kernels."""

    codes: np.ndarray
    acts: np.ndarray
    k: int
    labels: tuple[Any, ...]
    mode: str
    n_arms: int


def resolve_action_context(panel: Panel, action_context: ActionContext) -> str:
    """Return "none", "current" or "history", checking that actions exist if needed."""
    if action_context not in ("auto", "none", "current", "history"):
        raise ValueError(
            "action_context must be 'auto', 'none', 'current' or 'history'; got "
            f"{action_context!r}"
        )
    if action_context == "auto":
        return "none" if panel.actions is None else "current"
    if action_context != "none" and panel.actions is None:
        raise ValueError(f"action_context={action_context!r} needs actions; none were given")
    return action_context


def encode(data: Any, actions: Any = None, action_context: ActionContext = "auto") -> Encoded:
    """Integer-code the states (and actions) of any accepted input."""
    panel = as_panel(data, actions)
    mode = resolve_action_context(panel, action_context)
    codes, labels = panel.symbols()
    if panel.actions is None or mode == "none":
        acts = np.zeros(codes.shape, dtype=np.int64)
    else:
        acts = np.ascontiguousarray(panel.actions, dtype=np.int64)
    return Encoded(np.ascontiguousarray(codes), acts, len(labels), labels, mode, panel.n_arms)


def check_method(method: Any, allowed: Sequence[str]) -> str:
    """Validate a test's ``method`` against the ones it accepts."""
    if method not in allowed:
        raise ValueError(f"method must be one of {', '.join(map(repr, allowed))}; "
                         f"got {method!r}")
    return str(method)


def check_order(order: Any, name: str = "order") -> int:
    """Validate a non-negative integer order."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise ValueError(f"{name} must be a non-negative integer; got {order!r}")
    return int(order)


def check_start(start: Any, minimum: int, what: str) -> int:
    """Validate ``start`` (default ``minimum``): the first target index of each trajectory."""
    if start is None:
        return minimum
    start = check_order(start, "start")
    if start < minimum:
        raise ValueError(f"start ({start}) must be at least {what} ({minimum})")
    return start


def check_level(level: Any) -> Any:
    """Validate a significance level in (0, 1)."""
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1); got {level!r}")
    return level


def context_width(k: int, order: int, mode: str) -> int:
    """Number of possible contexts of an order-``order`` chain."""
    if mode == "history":
        return (2 * k) ** order
    return k**order * (2 if mode == "current" else 1)


def count(enc: Encoded, order: int, start: int) -> TransitionCounts:
    """Count the (context, next) cells of every target at position >= ``start``."""
    width = context_width(enc.k, order, enc.mode)
    if width * enc.k * (2 * enc.k) >= _INT64_MAX:
        raise ValueError(
            f"order {order} with {enc.k} symbols has {width} contexts: too many to encode"
        )
    n_cells = width * enc.k
    dense = n_cells <= DENSE_LIMIT
    table = np.zeros(n_cells if dense else 1, dtype=np.int64)
    cells = np.empty(1 if dense else enc.codes.size, dtype=np.int64)
    n = kern.window_cells(enc.codes, enc.acts, enc.k, order, _MODES[enc.mode], start, dense,
                          table, cells)
    if dense:
        mat = table.reshape(width, enc.k)
        contexts = np.flatnonzero(mat.sum(axis=1))
        counts = mat[contexts]
    else:
        uniq, cnt = np.unique(cells[:n], return_counts=True)
        contexts, inverse = np.unique(uniq // enc.k, return_inverse=True)
        counts = np.zeros((len(contexts), enc.k), dtype=np.int64)
        counts[inverse, uniq % enc.k] = cnt
    return TransitionCounts(order, enc.k, enc.labels, enc.mode, contexts.astype(np.int64),
                            counts, int(n), enc.n_arms)


def target_cells(enc: Encoded, order: int, start: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell id ``context * k + next`` of every target of :func:`count`, and its arm.

    Targets come in arm-major order, as :func:`count` visits them.
    """
    cells, arm, _ = target_positions(enc, order, start)
    return cells, arm


def target_positions(enc: Encoded, order: int,
                     start: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell id, arm and time index (column of the panel) of every target of :func:`count`.

    Targets come in arm-major order and, within an arm, in time order.
    """
    count(enc, order, start)  # the same check on the number of contexts
    cells = np.empty(enc.codes.size, dtype=np.int64)
    arm = np.empty(enc.codes.size, dtype=np.int64)
    time = np.empty(enc.codes.size, dtype=np.int64)
    n = kern.window_targets(enc.codes, enc.acts, enc.k, order, _MODES[enc.mode], start,
                            cells, arm, time)
    return cells[:n], arm[:n], time[:n]


@dataclass(frozen=True)
class TransitionCounts:
    """Counts of (context, next symbol) for an order-h chain, observed contexts only.

    Attributes
    ----------
    order : int
        Number of past states in the context.
    k : int
        Number of symbols.
    labels : tuple
        The symbols.
    action_context : {"none", "current", "history"}
        How actions enter the context.
    contexts : numpy.ndarray of int64, shape (n_observed_contexts,)
        Sorted integer ids of the observed contexts (see :attr:`table` for their meaning).
    counts : numpy.ndarray of int64, shape (n_observed_contexts, k)
        Transition counts per context and next symbol.
    n_targets : int
        Number of transitions counted.
    n_arms : int
        Number of arms in the data.

    Examples
    --------
    >>> from markovtest import transition_counts
    >>> c = transition_counts([0, 1, 1, 0, 1], order=1)
    >>> c.contexts.tolist(), c.counts.tolist(), c.n_targets
    ([0, 1], [[0, 2], [1, 1]], 4)
    """

    order: int
    k: int
    labels: tuple[Any, ...]
    action_context: str
    contexts: np.ndarray
    counts: np.ndarray
    n_targets: int
    n_arms: int

    @property
    def n_possible_contexts(self) -> int:
        """All possible contexts: k^h, or 2 k^h with the current action, (2k)^h with history."""
        return context_width(self.k, self.order, self.action_context)

    def marginalize(self, order: int) -> TransitionCounts:
        """Counts of a lower order on the same targets (drop the oldest context digits).

        Parameters
        ----------
        order : int
            At most ``order``.

        Returns
        -------
        TransitionCounts

        Examples
        --------
        >>> from markovtest import transition_counts
        >>> c2 = transition_counts([0, 1, 1, 0, 1, 1, 1, 0], order=2)
        >>> c2.marginalize(1).counts.tolist()
        [[0, 1], [2, 3]]
        """
        order = check_order(order)
        if order > self.order:
            raise ValueError(f"cannot marginalize order {self.order} counts to order {order}")
        width = context_width(self.k, order, self.action_context)
        low, inverse = np.unique(self.contexts % width, return_inverse=True)
        counts = np.zeros((len(low), self.k), dtype=np.int64)
        np.add.at(counts, inverse, self.counts)
        return TransitionCounts(order, self.k, self.labels, self.action_context, low, counts,
                                self.n_targets, self.n_arms)

    def loglik(self) -> float:
        """Maximised log-likelihood sum N log(N / N_context) (0 log 0 = 0).

        Examples
        --------
        >>> from markovtest import transition_counts
        >>> round(transition_counts([0, 1, 0, 1, 1], order=1).loglik(), 4)
        -1.3863
        """
        n = self.counts
        rows = n.sum(axis=1, keepdims=True)
        pos = n > 0
        return float(np.sum(n[pos] * np.log((n / rows)[pos])))

    def n_params(self, parameters: str) -> int:
        """Free parameters under a convention: "full", "observed" or "nonzero".

        See :func:`markovtest.select_order` for the definitions.

        Examples
        --------
        >>> from markovtest import transition_counts
        >>> c = transition_counts([0, 0, 0, 1, 1, 1, 0, 0], order=2)
        >>> [c.n_params(p) for p in ("full", "observed", "nonzero")]
        [4, 4, 2]
        """
        if parameters == "full":
            return self.n_possible_contexts * (self.k - 1)
        if parameters == "observed":
            return len(self.contexts) * (self.k - 1)
        if parameters == "nonzero":
            return int(np.count_nonzero(self.counts) - len(self.contexts))
        raise ValueError(
            f"parameters must be 'full', 'observed' or 'nonzero'; got {parameters!r}"
        )

    def context_frame(self) -> pd.DataFrame:
        """Decode the context ids into one column per lag, oldest first.

        Columns ``s[t-h+1] .. s[t]`` (and ``a[t-h+1] .. a[t]`` with history actions, or
        ``a[t]`` with the current action) hold the symbol labels and actions; the row
        predicts ``s[t+1]``.

        Examples
        --------
        >>> from markovtest import transition_counts
        >>> transition_counts([[0, 1, 1], [1, 0, 0]], actions=[[1, 0, 0], [0, 1, 0]],
        ...                   order=1).context_frame()
           s[t]  a[t]
        0     0     1
        1     1     0
        """
        ids = self.contexts.copy()
        cols: dict[str, np.ndarray] = {}
        labels = np.asarray(self.labels, dtype=object)
        if self.action_context == "current":
            cols["a[t]"] = ids % 2
            ids = ids // 2
        base = 2 * self.k if self.action_context == "history" else self.k
        for j in range(self.order):
            digit = ids % base
            ids = ids // base
            lag = "t" if j == 0 else f"t-{j}"
            if self.action_context == "history":
                cols[f"s[{lag}]"] = labels[digit // 2]
                cols[f"a[{lag}]"] = digit % 2
            else:
                cols[f"s[{lag}]"] = labels[digit]
        names = [c for c in reversed(list(cols)) if c.startswith("s")]
        names += [c for c in reversed(list(cols)) if c.startswith("a")]
        frame = pd.DataFrame({c: cols[c] for c in names}, index=range(len(self.contexts)))
        for c in frame.columns:
            if c.startswith("s"):
                frame[c] = frame[c].tolist()
        return frame

    def _frame(self, values: np.ndarray) -> pd.DataFrame:
        ctx = self.context_frame()
        columns = pd.Index(list(self.labels), name="s[t+1]")
        if ctx.shape[1] == 0:
            index: pd.Index = pd.Index(["(none)"], name="context")
        else:
            index = pd.MultiIndex.from_frame(ctx) if ctx.shape[1] > 1 else pd.Index(
                ctx.iloc[:, 0], name=ctx.columns[0])
        return pd.DataFrame(values, index=index, columns=columns)

    @property
    def table(self) -> pd.DataFrame:
        """Counts as a DataFrame: one row per observed context, one column per next symbol."""
        return self._frame(self.counts)

    @property
    def probabilities(self) -> pd.DataFrame:
        """Maximum-likelihood transition probabilities (rows of :attr:`table` normalised)."""
        rows = self.counts.sum(axis=1, keepdims=True)
        return self._frame(self.counts / rows)


def transition_counts(
    data: Any,
    order: int,
    actions: Any = None,
    action_context: ActionContext = "auto",
    start: int | None = None,
) -> TransitionCounts:
    """Count order-h transitions over all arms; contexts never cross arms or gaps.

    A target ``s[t+1]`` is counted when ``t + 1 >= start``, it and the ``order`` states
    before it are observed (and the actions its context needs).

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Discrete states (integers or labels); use :func:`markovtest.discretize` for
        continuous ones.
    order : int
        Number of past states in the context (0 = independent draws).
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel).
    action_context : {"auto", "none", "current", "history"}, default="auto"
        ``"current"`` conditions on the action ``a[t]`` taken before ``s[t+1]``,
        ``"history"`` on the actions of the whole context, ``"none"`` ignores actions;
        ``"auto"`` is ``"current"`` when actions are given, ``"none"`` otherwise.
    start : int, optional
        Index of the first target in every trajectory; default ``order``.

    Returns
    -------
    TransitionCounts

    Raises
    ------
    ValueError
        If the states are continuous, ``order`` or ``start`` is invalid, or actions are
        needed but missing.

    Examples
    --------
    >>> from markovtest import transition_counts
    >>> c = transition_counts(["a", "b", "b", "a", "b"], order=1)
    >>> c.table
    s[t+1]  a  b
    s[t]
    a       0  2
    b       1  1
    """
    order = check_order(order)
    start = check_start(start, order, "order")
    return count(encode(data, actions, action_context), order, start)
