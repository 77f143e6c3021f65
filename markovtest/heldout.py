"""Held-out log-likelihood of order-h chains by K-fold cross-validation over arms."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ._typing import ActionContext
from .counts import (
    Encoded,
    TransitionCounts,
    check_order,
    check_start,
    context_width,
    count,
    encode,
)

__all__ = ["heldout_loglik"]


def smoothed_probabilities(
    train: TransitionCounts, contexts: np.ndarray, alpha: float, fallback: np.ndarray
) -> np.ndarray:
    """Additively smoothed next-state probabilities (len(contexts), k) under ``train``.

    Contexts that ``train`` never saw take the rows of ``fallback``.
    """
    pos = np.searchsorted(train.contexts, contexts)
    found = pos < len(train.contexts)
    found[found] = train.contexts[pos[found]] == contexts[found]
    probs = fallback.copy()
    rows = train.counts[pos[found]].astype(float)
    probs[found] = (rows + alpha) / (rows.sum(axis=1, keepdims=True) + train.k * alpha)
    return probs


def backoff_loglik(
    train: TransitionCounts, test: TransitionCounts, alpha: float
) -> np.ndarray:
    """Log-likelihood of ``test``'s targets for every order 0..train.order (with back-off).

    ``train`` and ``test`` are counts of the same (maximum) order and action context.
    """
    k, mode = train.k, train.action_context
    probs = np.full((len(test.contexts), k), 1.0 / k)
    out = np.empty(train.order + 1)
    observed = test.counts > 0
    for h in range(train.order + 1):
        width = context_width(k, h, mode)
        probs = smoothed_probabilities(
            train.marginalize(h), test.contexts % width, alpha, probs
        )
        with np.errstate(divide="ignore"):
            out[h] = float(np.sum(test.counts[observed] * np.log(probs[observed])))
    return out


def folds_by_arm(n_arms: int, cv: Any, random_state: Any) -> list[np.ndarray]:
    """Split arm positions into ``cv`` folds at random (seeded)."""
    if isinstance(cv, bool) or not isinstance(cv, (int, np.integer)) or cv < 2:
        raise ValueError(f"cv must be an integer >= 2 (folds over arms); got {cv!r}")
    if cv > n_arms:
        raise ValueError(
            f"cv={cv} folds need at least {cv} arms; the data have {n_arms} "
            "(cross-validation holds out whole arms)"
        )
    rng = np.random.default_rng(random_state)
    return np.array_split(rng.permutation(n_arms), int(cv))


def cv_loglik(
    enc: Encoded, max_order: int, start: int, cv: int, alpha: float, random_state: Any
) -> tuple[np.ndarray, int]:
    """Held-out log-likelihood per order 0..max_order, summed over folds; and its n."""
    total = np.zeros(max_order + 1)
    n = 0
    for rows in folds_by_arm(enc.n_arms, cv, random_state):
        test_mask = np.zeros(enc.n_arms, dtype=bool)
        test_mask[rows] = True

        def part(mask: np.ndarray) -> Encoded:
            return Encoded(np.ascontiguousarray(enc.codes[mask]),
                           np.ascontiguousarray(enc.acts[mask]), enc.k, enc.labels, enc.mode,
                           int(mask.sum()))

        train = count(part(~test_mask), max_order, start)
        test = count(part(test_mask), max_order, start)
        total += backoff_loglik(train, test, alpha)
        n += test.n_targets
    return total, n


def check_alpha(alpha: Any) -> float:
    """Validate the additive smoothing constant."""
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not alpha >= 0:
        raise ValueError(f"alpha must be a number >= 0; got {alpha!r}")
    return float(alpha)


def heldout_loglik(
    data: Any,
    max_order: int = 7,
    cv: int = 5,
    actions: Any = None,
    action_context: ActionContext = "auto",
    start: int | None = None,
    alpha: float = 0.5,
    random_state: Any = None,
) -> pd.DataFrame:
    """Held-out log-likelihood of orders 0..max_order, by K-fold cross-validation over arms.

    Arms are split into ``cv`` folds at random; each fold's targets are scored by chains
    fitted on the other folds. All orders are scored on the same targets (those at index
    ``>= start`` with ``max_order`` observed states before them).

    **Rule for unseen contexts and transitions.** A context seen in training predicts
    ``(N(c, x) + alpha) / (N(c) + k alpha)`` (additive smoothing; ``alpha = 0.5`` is the
    Krichevsky–Trofimov estimator, ``alpha = 0`` the raw frequencies, which give
    ``-inf`` when a held-out transition was never seen). A context never seen in training
    backs off to its longest suffix (drop the oldest state, down to order 0) that was seen,
    and to the uniform distribution ``1/k`` if none was.

    Parameters
    ----------
    data : Panel, list of sequences or 2-D array
        Discrete states of at least ``cv`` arms.
    max_order : int, default=7
        Highest order scored.
    cv : int, default=5
        Number of folds (over arms).
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel).
    action_context : {"auto", "none", "current", "history"}, default="auto"
        See :func:`markovtest.transition_counts`.
    start : int, optional
        First target index of every trajectory; default ``max_order``.
    alpha : float, default=0.5
        Additive smoothing constant.
    random_state : int or numpy.random.Generator, optional
        Seed of the fold assignment.

    Returns
    -------
    pandas.DataFrame
        Index ``order``; columns ``cv_llf`` (sum over held-out targets), ``cv_nll_mean``
        (minus the mean per target) and ``nobs``.

    Raises
    ------
    ValueError
        If there are fewer arms than folds, or an argument is invalid.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import heldout_loglik
    >>> rng = np.random.default_rng(0)
    >>> x = (rng.random((20, 50)) < 0.5).astype(int)
    >>> heldout_loglik(x, max_order=2, cv=4, random_state=0).round(3)
            cv_llf  cv_nll_mean  nobs
    order
    0     -663.790        0.691   960
    1     -663.628        0.691   960
    2     -666.099        0.694   960
    """
    max_order = check_order(max_order, "max_order")
    start = check_start(start, max_order, "max_order")
    alpha = check_alpha(alpha)
    enc = encode(data, actions, action_context)
    llf, n = cv_loglik(enc, max_order, start, cv, alpha, random_state)
    return pd.DataFrame(
        {"cv_llf": llf, "cv_nll_mean": -llf / max(n, 1), "nobs": n},
        index=pd.RangeIndex(max_order + 1, name="order"),
    )
