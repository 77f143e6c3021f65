"""The Whittle index of restless arms: exact (parametric sweep) and bisection + value iteration."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from markovtest.threads import in_parts, n_threads
from policy.core import _whittle_kernels as kern
from policy.core._typing import WhittleSolver
from policy.core.exceptions import NonIndexableWarning

__all__ = ["WhittleResults", "whittle_index"]

# A batch runs on several threads (markovtest.threads.in_parts) only when its work,
# n_arms * (n**3 + 2000) (the sweep is O(n^3) per arm; 2000 stands for the per-arm
# overhead), reaches this: about 50 ms of serial work on this project's machines. Below it,
# and always for one arm, one thread is as fast or faster (benchmarks/bench_whittle.py).
PARALLEL_MIN_WORK = 50_000_000


def _use_threads(n_arms: int, n_states: int) -> bool:
    return n_arms > 1 and n_threads() > 1 and \
        n_arms * (n_states**3 + 2000) >= PARALLEL_MIN_WORK


@dataclass(frozen=True)
class WhittleResults:
    """Whittle indices of every state of every arm.

    Attributes
    ----------
    indices : numpy.ndarray, shape (n_states,) or (n_arms, n_states)
        The index of each state: the passive subsidy at which passive and active are
        equally good. NaN for a state the sweep never turned passive (non-indexable arm).
    indexable : bool or numpy.ndarray of bool, shape (n_arms,)
        Whether each arm is indexable (its passive set grows with the subsidy).
    solver : str
        ``"exact"`` or ``"bisection"``.
    discount : float

    Examples
    --------
    See :func:`whittle_index`.
    """

    indices: np.ndarray
    indexable: np.ndarray | bool
    solver: str
    discount: float

    def to_frame(self) -> pd.DataFrame:
        """One row per arm and state: ``arm``, ``state``, ``index`` and ``indexable`` (the
        arm's flag); a single arm is arm 0.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> import numpy as np
        >>> from policy import WhittleResults
        >>> WhittleResults(np.array([0.88, 0.31]), True, "exact", 0.95).to_frame()
           arm  state  index  indexable
        0    0      0   0.88       True
        1    0      1   0.31       True
        """
        idx = np.atleast_2d(self.indices)
        n_arms, n_states = idx.shape
        return pd.DataFrame({
            "arm": np.repeat(np.arange(n_arms), n_states),
            "state": np.tile(np.arange(n_states), n_arms),
            "index": idx.ravel(),
            "indexable": np.repeat(np.atleast_1d(self.indexable).astype(bool), n_states),
        })

    def summary(self) -> str:
        """A printable report: the solver, the discount and the index of every state of
        every arm (one row per arm), with the arms that are not indexable.

        Returns
        -------
        str

        Examples
        --------
        >>> import numpy as np
        >>> from policy import WhittleResults
        >>> res = WhittleResults(np.array([[0.88, 0.31], [0.2, np.nan]]),
        ...                      np.array([True, False]), "exact", 0.95)
        >>> print(res.summary())
        Whittle indices (solver exact, discount 0.95): 2 arms, 2 states
        not indexable: 1 of 2 arms (1)
        state     0     1
        arm
        0      0.88  0.31
        1      0.20   NaN
        """
        wide = self.to_frame().pivot(index="arm", columns="state", values="index")
        n_arms, n_states = wide.shape
        bad = [str(a) for a, ok in zip(wide.index, np.atleast_1d(self.indexable), strict=True)
               if not ok]
        return "\n".join([
            f"Whittle indices (solver {self.solver}, discount {self.discount:g}): {n_arms} "
            f"arms, {n_states} states",
            f"not indexable: {len(bad)} of {n_arms} arms ({', '.join(bad)})" if bad
            else "every arm indexable",
            wide.round(6).to_string(),
        ])


def _check_model(P: np.ndarray, R: np.ndarray, discount: float) -> tuple[np.ndarray, ...]:
    P = np.asarray(P, dtype=float)
    R = np.asarray(R, dtype=float)
    single = P.ndim == 3
    if single:
        P = P[None]
    if P.ndim != 4 or P.shape[1] != 2 or P.shape[2] != P.shape[3]:
        raise ValueError(
            "P must have shape (2, n, n) (passive, active) or (n_arms, 2, n, n); got "
            f"{np.shape(P)}"
        )
    n_arms, _, n, _ = P.shape
    if R.ndim == 1:
        R = np.broadcast_to(R, (n_arms, R.shape[0]))
    if R.shape != (n_arms, n):
        raise ValueError(f"R must have shape ({n},) or ({n_arms}, {n}); got {np.shape(R)}")
    if not np.isfinite(P).all() or not np.isfinite(R).all():
        raise ValueError("P and R must be finite")
    if (P < 0).any():
        raise ValueError("P has negative transition probabilities")
    sums = P.sum(axis=3)
    bad = np.abs(sums - 1) > 1e-8
    if bad.any():
        arm, act, state = np.argwhere(bad)[0]
        raise ValueError(
            f"rows of P must sum to 1: arm {arm}, action {act}, state {state} sums to "
            f"{sums[arm, act, state]:.6g}"
        )
    if isinstance(discount, bool) or not isinstance(discount, (int, float)) or \
            not 0 <= discount < 1:
        raise ValueError(f"discount must be in [0, 1); got {discount!r}")
    return (np.ascontiguousarray(P[:, 0]), np.ascontiguousarray(P[:, 1]),
            np.ascontiguousarray(R), np.array(single))


def whittle_index(
    P: np.ndarray,
    R: np.ndarray,
    discount: float = 0.95,
    solver: WhittleSolver = "exact",
    tol: float = 1e-10,
) -> WhittleResults:
    """Whittle indices of discounted restless arms with a reward on the current state.

    For subsidy m, ``Q_m(s, 0) = R(s) + m + discount P0[s] . V`` and
    ``Q_m(s, 1) = R(s) + discount P1[s] . V``; the index of s is the smallest m at which
    the passive action is optimal in s (the paper's appendix).

    Parameters
    ----------
    P : array-like, shape (2, n, n) or (n_arms, 2, n, n)
        Transition matrices, passive first, rows summing to 1.
    R : array-like, shape (n,) or (n_arms, n)
        Reward of each state (for example the share of engaging observations in a bin).
    discount : float, default=0.95
        Discount factor in [0, 1).
    solver : {"exact", "bisection"}, default="exact"
        ``"exact"``: a parametric sweep in m with Sherman–Morrison updates, O(n^3) per
        arm, numba-compiled; a large batch runs in parallel over arms (one arm or a
        small batch never enters a parallel region). ``"bisection"``: for each state,
        bisection on m with value iteration inside (the textbook reference; slow).
    tol : float, default=1e-10
        Numerical tolerance (relative to ``max|R| / (1 - discount)``; the bisection
        interval width).

    Returns
    -------
    WhittleResults

    Raises
    ------
    ValueError
        If the shapes are wrong, a row of P does not sum to 1 or has negative entries,
        the discount is not in [0, 1), or the solver is unknown.

    Warns
    -----
    NonIndexableWarning
        When an arm is not indexable; its flag in ``indexable`` is False.

    Examples
    --------
    >>> import numpy as np
    >>> from policy import whittle_index
    >>> P = np.array([[[0.9, 0.1], [0.3, 0.7]],     # passive
    ...               [[0.5, 0.5], [0.1, 0.9]]])    # active
    >>> res = whittle_index(P, R=[0.0, 1.0], discount=0.95)
    >>> res.indices.round(6), res.indexable
    (array([0.883721, 0.306452]), True)
    """
    if solver not in ("exact", "bisection"):
        raise ValueError(f"solver must be 'exact' or 'bisection'; got {solver!r}")
    P0, P1, Rb, single = _check_model(P, R, discount)
    out = np.empty(Rb.shape)
    ok = np.empty(Rb.shape[0], dtype=np.bool_)
    kernel = kern.exact_batch if solver == "exact" else kern.bisection_batch

    def run(lo: int, hi: int) -> None:
        kernel(P0[lo:hi], P1[lo:hi], Rb[lo:hi], float(discount), float(tol), out[lo:hi],
               ok[lo:hi])

    if _use_threads(*Rb.shape):
        in_parts(Rb.shape[0], run)      # arms are independent
    else:
        run(0, Rb.shape[0])
    if not ok.all():
        warnings.warn(
            f"{int((~ok).sum())} of {ok.size} arm(s) are not indexable; their indices do not "
            "define a Whittle policy (see WhittleResults.indexable)",
            NonIndexableWarning, stacklevel=2,
        )
    if single:
        return WhittleResults(out[0], bool(ok[0]), solver, float(discount))
    return WhittleResults(out, ok, solver, float(discount))
