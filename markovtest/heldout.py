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
    target_cells,
)
from .seeds import RandomState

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


def backoff_logprobs(
    train: TransitionCounts, contexts: np.ndarray, alpha: float
) -> np.ndarray:
    """Log next-state probabilities (order + 1, len(contexts), k) of orders 0..train.order.

    ``contexts`` are ids at ``train.order``; an order-h prediction backs off to the order
    h-1 one where ``train`` never saw the context (uniform below order 0).
    """
    k, mode = train.k, train.action_context
    probs = np.full((len(contexts), k), 1.0 / k)
    out = np.empty((train.order + 1, len(contexts), k))
    for h in range(train.order + 1):
        width = context_width(k, h, mode)
        probs = smoothed_probabilities(train.marginalize(h), contexts % width, alpha, probs)
        with np.errstate(divide="ignore"):
            out[h] = np.log(probs)
    return out


def scored(counts: np.ndarray, logp: np.ndarray) -> np.ndarray:
    """``sum counts * logp`` over the last two axes, observed cells only (0 log 0 = 0)."""
    return np.where(counts > 0, counts * logp, 0.0).sum(axis=(-2, -1))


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


def part(enc: Encoded, mask: np.ndarray) -> Encoded:
    """The arms of ``enc`` where ``mask`` is true."""
    return Encoded(np.ascontiguousarray(enc.codes[mask]), np.ascontiguousarray(enc.acts[mask]),
                   enc.k, enc.labels, enc.mode, int(mask.sum()))


def cv_loglik_by_arm(
    enc: Encoded, max_order: int, start: int, cv: int, alpha: float, random_state: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Held-out log-likelihood of every arm (n_arms, max_order + 1), and its targets per arm.

    Each arm is scored once, by the chains fitted on the folds it is not in.
    """
    by_arm = np.zeros((enc.n_arms, max_order + 1))
    cells, arm_of = target_cells(enc, max_order, start)
    n_arm = np.bincount(arm_of, minlength=enc.n_arms)
    for rows in folds_by_arm(enc.n_arms, cv, random_state):
        test_mask = np.zeros(enc.n_arms, dtype=bool)
        test_mask[rows] = True
        train = count(part(enc, ~test_mask), max_order, start)
        mine = test_mask[arm_of]
        ctx, nxt = np.divmod(cells[mine], enc.k)
        contexts = np.unique(ctx)
        logp = backoff_logprobs(train, contexts, alpha)  # (orders, contexts, k)
        per_target = logp[:, np.searchsorted(contexts, ctx), nxt]  # (orders, targets)
        for h in range(max_order + 1):
            by_arm[:, h] += np.bincount(arm_of[mine], weights=per_target[h],
                                        minlength=enc.n_arms)
    return by_arm, n_arm


def cv_loglik(
    enc: Encoded, max_order: int, start: int, cv: int, alpha: float, random_state: Any
) -> tuple[np.ndarray, int]:
    """Held-out log-likelihood per order 0..max_order, summed over folds; and its n."""
    by_arm, n_arm = cv_loglik_by_arm(enc, max_order, start, cv, alpha, random_state)
    return by_arm.sum(axis=0), int(n_arm.sum())


#: Rules that turn the held-out log-likelihoods into ``selected["cv"]``.
CV_RULES = ("1se", "max")


def check_cv_rule(rule: Any) -> str:
    """Validate ``cv_rule``."""
    if not isinstance(rule, str) or rule not in CV_RULES:
        raise ValueError(f"cv_rule must be '1se' or 'max'; got {rule!r}")
    return rule


def one_se_rule(units: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """The smallest order within one paired standard error of the best held-out score.

    ``units`` is (n_units, n_orders): held-out log-likelihoods of independent units (arms,
    or folds). With ``b`` the order of the largest total, ``d_i(h) = units[i, b] -
    units[i, h]``, the gap ``D(h) = sum_i d_i(h)`` and its standard error
    ``SE(h) = sqrt(n_units) * sd(d(h))`` (ddof 1); returns the smallest h with
    ``D(h) <= SE(h)`` (``b`` itself qualifies), and the arrays D and SE. An order whose
    gap or SE is not finite (a held-out ``-inf`` with ``alpha=0``) never qualifies
    unless it is ``b``.
    """
    total = units.sum(axis=0)
    best = int(np.argmax(total))
    with np.errstate(invalid="ignore"):
        d = units[:, [best]] - units
        se = (np.sqrt(len(units)) * d.std(axis=0, ddof=1) if len(units) > 1
              else np.full(units.shape[1], np.nan))
        gap = total[best] - total
        ok = np.isfinite(gap) & np.isfinite(se) & (gap <= se)
    ok[best] = True
    return int(np.flatnonzero(ok)[0]), gap, se


def cv_select(by_arm: np.ndarray, n_arm: np.ndarray, rule: str) -> tuple[int, np.ndarray]:
    """``selected["cv"]`` under ``rule``, and the paired SE of each order's gap to the best.

    The units of the SE are the arms that have targets (each arm is held out once).
    """
    sel, _, se = one_se_rule(by_arm[n_arm > 0])
    return (sel if rule == "1se" else int(np.argmax(by_arm.sum(axis=0)))), se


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
    random_state: RandomState = 0,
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
    random_state : int, numpy.random.Generator or None, default=0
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
