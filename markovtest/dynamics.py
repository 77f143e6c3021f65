"""What a fitted chain implies: simulated panels, k-step predictions, the stationary law.

The chain moves on *windows* of the last h states, coded as the counts' state digits
(most recent state least significant): ``W = sum_j x[t-j] k**j``; the next window after
state s is ``(W k + s) mod k**h``. The context of a window adds the actions the chain
conditions on (see :mod:`markovtest._count_kernels`). A context never seen in the data
has no estimated probabilities: reaching one with positive probability is an error that
names it, never a guess.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import numpy as np
import pandas as pd
from scipy import sparse
from scipy.sparse import csgraph
from scipy.sparse import linalg as splinalg

from .counts import Encoded, TransitionCounts, check_order, target_cells
from .exceptions import ReducibleChainWarning
from .panel import Panel, as_panel
from .parse import show
from .seeds import as_generator


def describe_context(counts: TransitionCounts, context: int) -> str:
    """A context id as ``s[t-1]=0, s[t]=1, a[t]=1`` (or ``(none)`` at order 0)."""
    one = dataclasses.replace(counts, contexts=np.array([context], dtype=np.int64),
                              counts=np.zeros((1, counts.k), dtype=np.int64))
    row = one.context_frame().iloc[0]
    return ", ".join(f"{c}={v}" for c, v in row.items()) or "(none)"


def context_of(counts: TransitionCounts, window: np.ndarray, acts: np.ndarray) -> np.ndarray:
    """Context ids of state windows; ``acts[:, j]`` is the action at lag j (0 = now)."""
    mode, k = counts.action_context, counts.k
    if mode == "none":
        return window
    if mode == "current":
        return acts[:, 0] + 2 * window
    ctx = np.zeros_like(window)
    for j in range(counts.order):
        digit = (window // k**j) % k
        ctx += (2 * digit + acts[:, j]) * (2 * k) ** j
    return ctx


def rows_of(counts: TransitionCounts, ctx: np.ndarray, where: Any) -> np.ndarray:
    """Row of every context in ``counts``; an unseen one raises, naming it (and ``where``)."""
    pos = np.minimum(np.searchsorted(counts.contexts, ctx), len(counts.contexts) - 1)
    bad = counts.contexts[pos] != ctx
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"the chain reaches the context ({describe_context(counts, int(ctx[i]))}){where(i)}"
            ", which never occurs as a context in the data it was fitted on: it has no "
            "estimated transition probabilities")
    return pos


def _codes_of(counts: TransitionCounts, values: Any, name: str) -> np.ndarray:
    """Integer codes of state labels; a label outside the chain's alphabet raises."""
    lookup = {lab: i for i, lab in enumerate(counts.labels)}
    flat = np.asarray(values, dtype=object).ravel()
    bad = [v for v in flat if v not in lookup]
    if bad:
        raise ValueError(f"{name} holds {bad[0]!r}, not a state of the chain "
                         f"({', '.join(map(repr, counts.labels))})")
    return np.array([lookup[v] for v in flat], dtype=np.int64).reshape(np.shape(values))


def _actions(counts: TransitionCounts, actions: Any, shape: tuple[int, int],
             name: str = "actions") -> np.ndarray:
    """Actions of shape ``shape`` in {0, 1}: given for a chain with an action context
    (one 0/1 for all, or the full array), refused for one without."""
    expected = "0 or 1" if shape == (1, 1) else f"0, 1 or an array of shape {shape}"
    if counts.action_context == "none":
        if actions is not None:
            raise ValueError(f"{name} was given but the chain has no action context "
                             "(it was fitted with action_context='none')")
        return np.zeros(shape, dtype=np.int64)
    if actions is None:
        raise ValueError(f"the chain conditions on actions (action_context="
                         f"{counts.action_context!r}): give {name}, {expected}")
    arr = np.asarray(actions)
    if arr.ndim == 0:
        arr = np.full(shape, arr)
    if arr.shape != shape:
        raise ValueError(f"{name} must be {expected}; got shape {arr.shape}")
    if arr.dtype.kind not in "biuf" or not np.isin(arr, (0, 1)).all():
        raise ValueError(f"{name} must be 0 or 1 (no missing values)")
    return arr.astype(np.int64)


def window_of(counts: TransitionCounts, ctx: np.ndarray) -> np.ndarray:
    """The state window of context ids (their actions dropped): inverse of :func:`context_of`."""
    if counts.action_context == "none":
        return ctx
    if counts.action_context == "current":
        return ctx // 2
    k = counts.k
    window = np.zeros_like(ctx)
    for j in range(counts.order):
        window += ((ctx // (2 * k) ** j) % (2 * k) // 2) * k**j
    return window


def window_digits(window: np.ndarray, k: int, h: int) -> np.ndarray:
    """State codes of windows, shape (n, h), oldest first."""
    powers = k ** np.arange(h - 1, -1, -1, dtype=np.int64)
    return (window[:, None] // powers[None, :]) % k


def _initial(counts: TransitionCounts, enc: Encoded, start: int, initial: Any, n_arms: int,
             rng: np.random.Generator) -> np.ndarray:
    """First h state codes of every simulated arm, shape (n_arms, h), oldest first."""
    h, k = counts.order, counts.k
    if isinstance(initial, str) and initial == "empirical":
        cells, arm = target_cells(enc, h, start)
        first = cells[np.r_[True, arm[1:] != arm[:-1]]] // k   # each arm's first context
        pick = first[rng.integers(0, len(first), n_arms)]
        return window_digits(window_of(counts, pick), k, h)
    if isinstance(initial, str):
        raise ValueError(f"initial must be 'empirical' or states; got {initial!r}")
    arr = np.asarray(initial, dtype=object)
    if arr.ndim == 1 and arr.shape == (h,):
        arr = np.tile(arr, (n_arms, 1))
    if arr.shape != (n_arms, h):
        raise ValueError(f"initial must be 'empirical', {h} states, or an array of shape "
                         f"({n_arms}, {h}); got shape {arr.shape}")
    return _codes_of(counts, arr, "initial")


def simulate(counts: TransitionCounts, enc: Encoded, start: int, n_arms: Any, n_steps: Any,
             random_state: Any, initial: Any, actions: Any) -> Panel:
    """The panel of :meth:`markovtest.MarkovChainResults.simulate`."""
    n_arms, n_steps = check_order(n_arms, "n_arms"), check_order(n_steps, "n_steps")
    h, k = counts.order, counts.k
    if n_arms < 1 or n_steps <= h:
        raise ValueError(f"n_arms must be at least 1 and n_steps more than the order ({h}); "
                         f"got n_arms={n_arms}, n_steps={n_steps}")
    if h == 0 and counts.action_context != "none":
        raise ValueError("an order-0 chain with an action context has no law for the first "
                         "state (its context is the action before it): simulate needs order >= 1")
    acts = _actions(counts, actions, (n_arms, n_steps))
    rng = as_generator(random_state)
    x = np.zeros((n_arms, n_steps), dtype=np.int64)
    x[:, :h] = _initial(counts, enc, start, initial, n_arms, rng)
    cum = np.cumsum(counts.counts / counts.counts.sum(axis=1, keepdims=True), axis=1)
    window = x[:, :h] @ (k ** np.arange(h)[::-1]) if h else np.zeros(n_arms, np.int64)
    lags = np.arange(h)
    for t in range(h, n_steps):
        past = acts[:, t - 1 - lags]
        ctx = context_of(counts, window, past)
        row = rows_of(counts, ctx, lambda i, t=t: f" at step {t} of simulated arm {i}")
        u = rng.random(n_arms)
        x[:, t] = np.minimum((u[:, None] >= cum[row]).sum(axis=1), k - 1)
        window = (window * k + x[:, t]) % k**h
    return Panel(x.astype(float), None if counts.action_context == "none" else acts,
                 categories=counts.labels)


def _last_windows(counts: TransitionCounts, data: Any) -> tuple[Panel, np.ndarray, np.ndarray]:
    """Each arm's last h state codes (window id) and the actions at lags 1..h-1."""
    panel = as_panel(data)
    codes, labels = panel.symbols()
    mapped = np.full(codes.shape, -1, dtype=np.int64)
    seen = codes >= 0
    mapped[seen] = _codes_of(counts, np.asarray(labels, dtype=object)[codes[seen]], "data")
    h, k = counts.order, counts.k
    window = np.zeros(panel.n_arms, dtype=np.int64)
    past = np.zeros((panel.n_arms, max(h, 1)), dtype=np.int64)
    for i in range(panel.n_arms):
        obs = np.flatnonzero(mapped[i] >= 0)
        last = int(obs[-1]) if len(obs) else -1
        span = np.arange(last - h + 1, last + 1)
        if last < h - 1 or (h and (mapped[i, span] < 0).any()):
            raise ValueError(f"arm {show(panel.arms[i])!r} has no {h} consecutive observed states "
                             "ending at its last observed state: nothing to predict from")
        window[i] = mapped[i, span] @ (k ** np.arange(h)[::-1]) if h else 0
        if counts.action_context == "history" and h > 1:
            a = panel.actions[i, span[:-1]] if panel.actions is not None else np.full(h - 1, -1)
            if (a < 0).any():
                raise ValueError(f"arm {show(panel.arms[i])!r}: the chain conditions on the "
                                 f"actions of the last {h} steps (action_context='history') "
                                 f"and data lack an action of the {h - 1} before its last "
                                 "observed state")
            past[i, 1:] = a[::-1]
    return panel, window, past


def predict(counts: TransitionCounts, data: Any, steps: Any, actions: Any) -> pd.DataFrame:
    """The frame of :meth:`markovtest.MarkovChainResults.predict`."""
    steps = check_order(steps, "steps")
    if steps < 1:
        raise ValueError(f"steps must be a positive integer; got {steps!r}")
    panel, window, past = _last_windows(counts, data)
    n, h, k = panel.n_arms, counts.order, counts.k
    future = _actions(counts, actions, (n, steps))
    probs = counts.counts / counts.counts.sum(axis=1, keepdims=True)
    arm, mass = np.arange(n), np.ones(n, dtype=float)
    out = np.zeros((n, steps, k))
    for step in range(steps):
        lags = np.column_stack([future[arm, step], past[:, 1:]]) if h > 1 else \
            future[arm, step:step + 1]
        row = rows_of(counts, context_of(counts, window, lags),
                      lambda i, s=step, a=arm:
                      f" from arm {show(panel.arms[a[i]])!r} at step {s + 1}")
        p = mass[:, None] * probs[row]
        np.add.at(out[:, step], arm, p)
        keep = p.ravel() > 0
        nxt = np.tile(np.arange(k), len(arm))[keep]
        arm, mass = np.repeat(arm, k)[keep], p.ravel()[keep]
        window = (np.repeat(window, k)[keep] * k + nxt) % max(k**h, 1)
        past = np.repeat(past, k, axis=0)[keep]
        if h > 1:
            past = np.column_stack([past[:, :1], future[arm, step], past[:, 1:-1]])
        key, inv = np.unique(np.column_stack([arm, window, past]), axis=0, return_inverse=True)
        mass = np.bincount(inv.ravel(), weights=mass)
        arm, window, past = key[:, 0], key[:, 1], key[:, 2:]
    index = pd.MultiIndex.from_product([panel.arms, np.arange(1, steps + 1)],
                                       names=["arm", "step"])
    return pd.DataFrame(out.reshape(n * steps, k), index=index,
                        columns=pd.Index(list(counts.labels), name="s[t+step]"))


def stationary(counts: TransitionCounts, action: Any) -> pd.DataFrame:
    """The frame of :meth:`markovtest.MarkovChainResults.stationary_distribution`."""
    h, k = counts.order, counts.k
    probs = counts.counts / counts.counts.sum(axis=1, keepdims=True)
    acts = _actions(counts, action, (1, 1), "action")[0, 0]
    columns = pd.Index(list(counts.labels), name="s[t]")
    if h == 0:  # independent draws: the one row of probabilities
        row = rows_of(counts, context_of(counts, np.zeros(1, np.int64), np.full((1, 1), acts)),
                      lambda i: "")
        return pd.DataFrame(probs[row], index=pd.Index([0], name="class"), columns=columns)
    width = k**h
    windows = np.arange(width)
    ctx = context_of(counts, windows, np.full((width, max(h, 1)), acts))
    pos = np.minimum(np.searchsorted(counts.contexts, ctx), len(counts.contexts) - 1)
    have = np.flatnonzero(counts.contexts[pos] == ctx)
    if len(have) == 0:
        raise ValueError("no context of the data has the given action throughout")
    index = np.full(width, -1)
    index[have] = np.arange(len(have))
    src = np.repeat(np.arange(len(have)), k)
    nxt = (np.repeat(windows[have], k) * k + np.tile(np.arange(k), len(have))) % width
    p = probs[pos[have]].ravel()
    live = p > 0
    dest = index[nxt[live]]
    if (dest < 0).any():
        bad = int(nxt[live][dest < 0][0])
        rows_of(counts, context_of(counts, np.array([bad]), np.full((1, max(h, 1)), acts)),
                lambda i: "")
    n = len(have)
    trans = sparse.csr_matrix((p[live], (src[live], dest)), shape=(n, n))
    n_comp, comp = csgraph.connected_components(trans, directed=True, connection="strong")
    coo = trans.tocoo()
    cross = comp[coo.row] != comp[coo.col]
    closed = np.flatnonzero(np.bincount(comp[coo.row][cross], minlength=n_comp) == 0)
    out = np.zeros((len(closed), k))
    for r, c in enumerate(closed):
        members = np.flatnonzero(comp == c)
        pi = _stationary_of(trans[members][:, members])
        np.add.at(out[r], windows[have][members] % k, pi)
    if len(closed) > 1:
        warnings.warn(f"the fitted chain is reducible with {len(closed)} closed classes: its "
                      "stationary distribution is not unique (one row per closed class)",
                      ReducibleChainWarning, stacklevel=3)
    return pd.DataFrame(out, index=pd.Index(np.arange(len(closed)), name="class"),
                        columns=columns)


def _stationary_of(p: sparse.csr_matrix) -> np.ndarray:
    """The stationary law of an irreducible stochastic matrix: pi P = pi, sum pi = 1
    (the last balance equation replaced by the normalisation)."""
    m = p.shape[0]
    a = (p.T - sparse.identity(m)).tolil()
    a[m - 1, :] = np.ones(m)
    b = np.zeros(m)
    b[-1] = 1.0
    pi = np.atleast_1d(splinalg.spsolve(a.tocsc(), b))
    return pi / pi.sum()
