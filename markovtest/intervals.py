"""Confidence intervals for the transition probabilities of a fitted chain.

Three methods, each simultaneous over the next states of one context:

* ``"goodman"`` (Goodman 1965, the default): score intervals at the Bonferroni level
  ``alpha / k``;
* ``"sison-glaz"`` (Sison & Glaz 1995, the method of R's MultinomialCI and markovchain's
  ``multinomialConfidenceIntervals``): a truncated-Poisson approximation of the multinomial
  with an Edgeworth correction; intervals ``[p - c/n, p + (c + 2 delta)/n]`` clipped to
  [0, 1];
* ``"bootstrap"``: resample whole arms with replacement, refit, and take percentile
  intervals, widened together until the given share of replicates lies inside all the
  intervals of the context. It does not assume that an arm's transitions are
  independent draws from one chain.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pandas as pd
from scipy import sparse, special, stats

from .counts import Encoded, TransitionCounts, check_order, target_cells
from .seeds import as_generator

__all__ = ["IntervalMethod", "goodman", "sison_glaz"]

#: Methods of :meth:`markovtest.MarkovChainResults.conf_int`.
IntervalMethod = Literal["goodman", "sison-glaz", "bootstrap"]
_METHODS = ("goodman", "sison-glaz", "bootstrap")
# Bytes of replicate counts held at once by the bootstrap.
_BLOCK_BYTES = 1 << 25


def check_confidence(level: Any) -> float:
    """Validate a confidence level in (0, 1)."""
    if isinstance(level, bool) or not isinstance(level, (int, float, np.floating)) \
            or not 0 < level < 1:
        raise ValueError(f"level must be a confidence level in (0, 1); got {level!r}")
    return float(level)


def _poisson_cdf(v: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """P(Poisson(lam) <= v), 0 for v < 0."""
    return np.where(v >= 0, special.pdtr(np.maximum(np.floor(v), 0), lam), 0.0)


def _truncated_poisson(c: int, x: np.ndarray, n: int) -> float:
    """Sison & Glaz's approximation of P(|X_j - x_j| <= c for all j), X ~ Mult(n, x / n):
    moments of Poisson(x_j) truncated to [x_j - c, x_j + c] and an Edgeworth expansion
    (May & Johnson 2000)."""
    a, b = x + c, np.maximum(x - c, 0.0)
    den = _poisson_cdf(a, x) - _poisson_cdf(b - 1, x)
    mu = [x**r * (1 - (_poisson_cdf(a, x) - _poisson_cdf(a - r, x) - _poisson_cdf(b - 1, x)
                       + _poisson_cdf(b - r - 1, x)) / den) for r in range(1, 5)]
    m1, m2, m3, m4 = mu
    var = m2 + m1 - m1**2
    third = m3 + m2 * (3 - 3 * m1) + (m1 - 3 * m1**2 + 2 * m1**3)
    fourth = (m4 + m3 * (6 - 4 * m1) + m2 * (7 - 12 * m1 + 6 * m1**2) + m1 - 4 * m1**2
              + 6 * m1**3 - 3 * m1**4)
    s1, s2, s3 = m1.sum(), var.sum(), third.sum()
    s4 = float(np.sum(fourth - 3 * var**2))
    z = (n - s1) / np.sqrt(s2)
    g1, g2 = s3 / s2**1.5, s4 / s2**2
    poly = (1 + g1 * (z**3 - 3 * z) / 6 + g2 * (z**4 - 6 * z**2 + 3) / 24
            + g1**2 * (z**6 - 15 * z**4 + 45 * z**2 - 15) / 72)
    density = poly * np.exp(-z**2 / 2) / np.sqrt(2 * np.pi)
    return float(np.prod(den) * density / np.sqrt(s2) / stats.poisson.pmf(n, n))


def sison_glaz(x: Any, level: float = 0.95) -> np.ndarray:
    """Sison & Glaz (1995) simultaneous intervals for multinomial proportions.

    Parameters
    ----------
    x : array-like of int
        Counts of the k categories (at least one positive).
    level : float, default=0.95
        Simultaneous confidence level.

    Returns
    -------
    numpy.ndarray of shape (k, 2)
        Lower and upper limits.

    References
    ----------
    Sison, C. P. and Glaz, J. (1995). Simultaneous confidence intervals and sample size
    determination for multinomial proportions. JASA 90, 366-369. May, W. L. and
    Johnson, W. D. (2000). Constructing two-sided simultaneous confidence intervals for
    multinomial proportions for small counts in a large number of cells. JSS 5(6).

    Examples
    --------
    >>> from markovtest.intervals import sison_glaz
    >>> sison_glaz([5, 3, 2]).round(4)
    array([[0.3   , 0.8753],
           [0.1   , 0.6753],
           [0.    , 0.5753]])
    """
    x = np.asarray(x, dtype=float)
    n = int(x.sum())
    target = check_confidence(level)
    c, p, p_old = 0, 0.0, 0.0
    for cc in range(1, n + 1):
        p = _truncated_poisson(cc, x, n)
        if p > target and p_old < target:
            c = cc
            break
        p_old = p
    delta = (target - p_old) / (p - p_old)
    c -= 1
    obs = x / n
    return np.column_stack([np.clip(obs - c / n, 0, 1), np.clip(obs + (c + 2 * delta) / n, 0, 1)])


def goodman(x: Any, level: float = 0.95) -> np.ndarray:
    """Goodman (1965) simultaneous intervals for multinomial proportions.

    Score intervals at the Bonferroni level ``(1 - level) / k``, with
    ``A = chi2_1(1 - (1 - level) / k)``: ``(A + 2 x_j -+ sqrt(A (A + 4 x_j (n - x_j) / n)))
    / (2 (n + A))``.

    Parameters
    ----------
    x : array-like of int
        Counts of the k categories.
    level : float, default=0.95
        Simultaneous confidence level.

    Returns
    -------
    numpy.ndarray of shape (k, 2)

    References
    ----------
    Goodman, L. A. (1965). On simultaneous confidence intervals for multinomial
    proportions. Technometrics 7, 247-254.

    Examples
    --------
    >>> from markovtest.intervals import goodman
    >>> goodman([5, 3, 2]).round(4)
    array([[0.1982, 0.8018],
           [0.0868, 0.6589],
           [0.0443, 0.5743]])
    """
    x = np.asarray(x, dtype=float)
    n, k = x.sum(), len(x)
    a = stats.chi2.ppf(1 - (1 - check_confidence(level)) / k, 1)
    half = np.sqrt(a * (a + 4 * x * (n - x) / n))
    return np.column_stack([(a + 2 * x - half), (a + 2 * x + half)]) / (2 * (n + a))


def _arm_table(enc: Encoded, counts: TransitionCounts, start: int) -> sparse.csr_matrix:
    """Counts per arm (rows) and observed cell ``row * k + next`` (columns)."""
    cells, arm = target_cells(enc, counts.order, start)
    row = np.searchsorted(counts.contexts, cells // counts.k)
    col = row * counts.k + cells % counts.k
    shape = (enc.n_arms, counts.counts.size)
    return sparse.csr_matrix((np.ones(len(cells)), (arm, col)), shape=shape)


def _joint_percentile(boot: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Percentile limits per column, the pointwise level raised until ``level`` of the rows
    lie inside every column's limits (rows with NaN are the replicates without the context).
    """
    boot = boot[~np.isnan(boot[:, 0])]
    if len(boot) == 0:
        return np.full(boot.shape[1], np.nan), np.full(boot.shape[1], np.nan)

    def limits(g: float) -> tuple[np.ndarray, np.ndarray, float]:
        low, up = np.quantile(boot, [(1 - g) / 2, (1 + g) / 2], axis=0)
        return low, up, float(np.mean(np.all((boot >= low) & (boot <= up), axis=1)))

    low, up, inside = limits(level)
    lo_g, hi_g = level, 1.0
    for _ in range(30 if inside < level else 0):  # bisection on the pointwise level
        g = (lo_g + hi_g) / 2
        lo_g, hi_g = (lo_g, g) if limits(g)[2] >= level else (g, hi_g)
    if inside < level:
        low, up, _ = limits(hi_g)
    return low, up


def bootstrap_limits(enc: Encoded, counts: TransitionCounts, start: int, level: float,
                     n_boot: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Arm-bootstrap limits (lower, upper) of every cell and the replicates per context."""
    table = _arm_table(enc, counts, start).tocsc()
    k, n_ctx = counts.k, len(counts.contexts)
    weights = np.stack([np.bincount(rng.integers(0, enc.n_arms, enc.n_arms),
                                    minlength=enc.n_arms) for _ in range(n_boot)])
    lower, upper = np.empty((n_ctx, k)), np.empty((n_ctx, k))
    used = np.empty(n_ctx, dtype=np.int64)
    block = max(1, _BLOCK_BYTES // (8 * k * n_boot))
    for c0 in range(0, n_ctx, block):
        c1 = min(c0 + block, n_ctx)
        rep = np.asarray((table[:, c0 * k:c1 * k].T @ weights.T).T).reshape(n_boot, c1 - c0, k)
        tot = rep.sum(axis=2, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            probs = np.where(tot > 0, rep / tot, np.nan)
        for j in range(c1 - c0):
            lower[c0 + j], upper[c0 + j] = _joint_percentile(probs[:, j, :], level)
        used[c0:c1] = np.sum(tot[:, :, 0] > 0, axis=0)
    return lower, upper, used


def check_n_boot(n_boot: Any) -> int:
    """Validate a positive number of bootstrap replicates."""
    n_boot = check_order(n_boot, "n_boot")
    if n_boot < 1:
        raise ValueError(f"n_boot must be a positive integer; got {n_boot!r}")
    return n_boot


def chain_intervals(counts: TransitionCounts, enc: Encoded, start: int, level: Any,
                    method: Any, n_boot: Any, random_state: Any) -> pd.DataFrame:
    """The tidy frame of :meth:`markovtest.MarkovChainResults.conf_int`."""
    level = check_confidence(level)
    if method not in _METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, _METHODS))}; "
                         f"got {method!r}")
    k, n_ctx = counts.k, len(counts.contexts)
    extra: dict[str, np.ndarray] = {}
    if method == "bootstrap":
        low, up, used = bootstrap_limits(enc, counts, start, level, check_n_boot(n_boot),
                                         as_generator(random_state))
        extra["n_boot"] = np.repeat(used, k)
    else:
        rule = sison_glaz if method == "sison-glaz" else goodman
        limits = np.stack([rule(row, level) for row in counts.counts])
        low, up = limits[..., 0], limits[..., 1]
    ctx = counts.context_frame()
    frame = ctx.loc[np.repeat(np.arange(n_ctx), k)].reset_index(drop=True)
    if frame.shape[1] == 0:
        frame["context"] = "(none)"
    n = counts.counts.sum(axis=1)
    frame["s[t+1]"] = list(counts.labels) * n_ctx
    frame["n"] = np.repeat(n, k)
    frame["count"] = counts.counts.ravel()
    frame["estimate"] = (counts.counts / n[:, None]).ravel()
    frame["lower"] = low.ravel()
    frame["upper"] = up.ravel()
    for name, values in extra.items():
        frame[name] = values
    frame.attrs.update(level=level, method=method)
    return frame
