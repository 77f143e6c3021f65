"""The mixture transition distribution (Raftery 1985): a small model of order h.

``P(s[t+1] = j | past) = sum_g lambda_g Q_g[s[t+1-g], j]``: one transition matrix for
every lag (MTD) or one per lag (MTDg, Berchtold & Raftery 2002), fitted by EM on the
order-h transition counts, and :func:`mtd_table` to score it beside the full chains of
:func:`markovtest.select_order`.
"""

from __future__ import annotations

import warnings
from typing import Any, Literal, cast

import numpy as np
import pandas as pd

from .counts import TransitionCounts, check_order, check_start, count, encode
from .exceptions import ConvergenceWarning
from .seeds import RandomState, as_generator

__all__ = ["MTDResults", "fit_mtd", "mtd_table"]

MTDKind = Literal["mtd", "mtdg"]


class MTDResults:
    """A fitted mixture transition distribution model of order h.

    Attributes
    ----------
    order : int
        Order h (number of lags mixed).
    kind : {"mtd", "mtdg"}
        One transition matrix for all lags (``"mtd"``) or one per lag (``"mtdg"``).
    labels : tuple
        The states.
    lambdas : numpy.ndarray of shape (order,)
        Lag weights ``lambda_1 .. lambda_h`` (lag 1 is ``s[t]``, the latest state); they
        are non-negative and sum to 1.
    transitions : numpy.ndarray of shape (order, k, k)
        ``Q_g[i, j]``: probability of next state j from state i at lag g (the same matrix
        at every lag for ``"mtd"``). A row of a state never seen at that lag is the one
        the EM started from; it does not enter the likelihood.
    llf : float
        Maximised log-likelihood of the targets.
    nobs : int
        Number of targets scored.
    n_params : int
        ``k(k-1) + h - 1`` for MTD, ``h k(k-1) + h - 1`` for MTDg (Berchtold & Raftery
        2002, every parameter counted as free).
    aic, bic : float
        ``-2 llf + 2 n_params`` and ``-2 llf + n_params log(nobs)``.
    start : int
        Index of the first target of every trajectory.
    n_iter : int
        EM iterations of the best start.
    converged : bool
        Whether the best start met the tolerance within ``max_iter`` iterations.
    start_llfs : numpy.ndarray
        Final log-likelihood of every start (the first is the deterministic one).

    Examples
    --------
    >>> from markovtest import fit_mtd
    >>> res = fit_mtd([0, 1, 1, 0, 1, 1, 0, 0, 1, 0, 1, 1] * 5, order=2)
    >>> res.kind, res.n_params, res.nobs
    ('mtd', 3, 58)
    """

    def __init__(self, counts: TransitionCounts, kind: str, lambdas: np.ndarray,
                 transitions: np.ndarray, llf: float, start: int, n_iter: int,
                 converged: bool, start_llfs: np.ndarray) -> None:
        k, h = counts.k, counts.order
        self.order = h
        self.kind = kind
        self.labels = counts.labels
        self.counts = counts
        self.lambdas = lambdas
        self.transitions = transitions
        self.llf = llf
        self.nobs = counts.n_targets
        self.n_params = (k * (k - 1) if kind == "mtd" else h * k * (k - 1)) + h - 1
        self.aic = -2 * llf + 2 * self.n_params
        self.bic = -2 * llf + self.n_params * np.log(max(self.nobs, 1))
        self.start = start
        self.n_iter = n_iter
        self.converged = converged
        self.start_llfs = start_llfs

    def __repr__(self) -> str:
        return (f"MTDResults(kind={self.kind!r}, order={self.order}, nobs={self.nobs}, "
                f"llf={self.llf:.4f}, n_params={self.n_params})")

    def to_frame(self) -> pd.DataFrame:
        """The lag weights and transition matrices, one row per (lag, departure state).

        Returns
        -------
        pandas.DataFrame
            Index ``(lag, s[t+1-lag])``, columns ``lambda`` then one per next state.

        Examples
        --------
        >>> from markovtest import fit_mtd
        >>> x = [0, 1, 1, 0, 1, 1, 0, 0, 1, 0, 1, 1] * 5
        >>> fit_mtd(x, order=2).to_frame().round(3)
                        lambda      0      1
        lag s[t+1-lag]
        1   0            0.486  0.000  1.000
            1            0.486  0.906  0.094
        2   0            0.514  0.000  1.000
            1            0.514  0.906  0.094
        """
        k = len(self.labels)
        index = pd.MultiIndex.from_product([range(1, self.order + 1), list(self.labels)],
                                           names=["lag", "s[t+1-lag]"])
        frame = pd.DataFrame(self.transitions.reshape(self.order * k, k), index=index,
                             columns=pd.Index(list(self.labels), name=None))
        frame.insert(0, "lambda", np.repeat(self.lambdas, k))
        return frame

    def summary(self) -> str:
        """A printable report: the sample, the fit, the lag weights and the matrices.

        Examples
        --------
        >>> from markovtest import fit_mtd
        >>> x = [0, 1, 1, 0, 1, 1, 0, 0, 1, 0, 1, 1] * 5
        >>> print(fit_mtd(x, order=2).summary())
        MTD model of order 2 (2 states: 0, 1; one transition matrix for every lag)
        targets: 58 from 1 arms, after the first 2 observations of each
        log-likelihood: -26.7851   parameters: 3   AIC: 59.5701   BIC: 65.7515
        EM: 3 starts, best converged in ... iterations
                        lambda      0      1
        lag s[t+1-lag]
        1   0           0.4861  0.000  1.000
            1           0.4861  0.906  0.094
        2   0           0.5139  0.000  1.000
            1           0.5139  0.906  0.094
        """
        what = ("one transition matrix for every lag" if self.kind == "mtd"
                else "one transition matrix per lag")
        state = "converged" if self.converged else "NOT converged"
        return "\n".join([
            f"{self.kind.upper()} model of order {self.order} ({len(self.labels)} states: "
            f"{', '.join(map(str, self.labels))}; {what})",
            f"targets: {self.nobs} from {self.counts.n_arms} arms, after the first "
            f"{self.start} observations of each",
            f"log-likelihood: {self.llf:.4f}   parameters: {self.n_params}   "
            f"AIC: {self.aic:.4f}   BIC: {self.bic:.4f}",
            f"EM: {len(self.start_llfs)} starts, best {state} in {self.n_iter} iterations",
            self.to_frame().round(4).to_string(),
        ])


def _check_kind(kind: Any) -> MTDKind:
    if kind not in ("mtd", "mtdg"):
        raise ValueError(f"kind must be 'mtd' or 'mtdg'; got {kind!r}")
    return cast(MTDKind, kind)


def _check_positive(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer; got {value!r}")
    return int(value)


def lag_cells(counts: TransitionCounts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The non-empty (context, next) cells: lag states (n_cells, h), next state, count.

    Column g-1 of the lag states is ``s[t+1-g]``: the context's digit g-1 (the latest
    state is the least significant digit, see :mod:`markovtest._count_kernels`).
    """
    row, nxt = np.nonzero(counts.counts)
    digits = (counts.contexts[row, None] // counts.k ** np.arange(counts.order)) % counts.k
    return digits, nxt, counts.counts[row, nxt].astype(float)


def _em_step(lags: np.ndarray, nxt: np.ndarray, n: np.ndarray, lambdas: np.ndarray,
             q: np.ndarray, tied: bool) -> tuple[float, np.ndarray, np.ndarray]:
    """The log-likelihood at (lambdas, q) and one EM update of them."""
    h, k = q.shape[0], q.shape[1]
    comp = q[np.arange(h), lags, nxt[:, None]] * lambdas      # (cells, h)
    probs = comp.sum(axis=1)
    with np.errstate(divide="ignore"):
        llf = float(n @ np.log(probs))
    if not np.isfinite(llf):
        return llf, lambdas, q
    weight = comp * (n / probs)[:, None]                       # expected lag memberships
    num = np.zeros((h, k, k))
    for g in range(h):
        np.add.at(num[g], (lags[:, g], nxt), weight[:, g])
    if tied:
        num[:] = num.sum(axis=0)
    rows = num.sum(axis=2, keepdims=True)
    return llf, weight.sum(axis=0) / n.sum(), np.where(rows > 0, num / np.where(rows > 0,
                                                                            rows, 1), q)


def _simplex(x: np.ndarray) -> np.ndarray:
    """Clip to non-negative and renormalise the last axis."""
    x = np.clip(x, 0, None)
    return x / x.sum(axis=-1, keepdims=True)


def _em(lags: np.ndarray, nxt: np.ndarray, n: np.ndarray, lambdas: np.ndarray,
        q: np.ndarray, tied: bool, tol: float, max_iter: int,
        ) -> tuple[np.ndarray, np.ndarray, float, int, bool]:
    """EM from (lambdas, q), accelerated by SQUAREM (Varadhan & Roland 2008, scheme S3):
    two EM steps, a squared extrapolation projected back on the simplices, kept only if
    its likelihood is at least the second EM step's, so the likelihood never decreases.
    Returns the fit, its log-likelihood, the iterations (EM steps) and convergence."""
    llf, lam1, q1 = _em_step(lags, nxt, n, lambdas, q, tied)
    it = 1
    while it < max_iter:
        llf1, lam2, q2 = _em_step(lags, nxt, n, lam1, q1, tied)
        r = np.concatenate([(lam1 - lambdas).ravel(), (q1 - q).ravel()])
        v = np.concatenate([(lam2 - 2 * lam1 + lambdas).ravel(), (q2 - 2 * q1 + q).ravel()])
        it += 2
        best = (lam2, q2)
        if np.linalg.norm(v) > 0:
            alpha = min(-float(np.linalg.norm(r) / np.linalg.norm(v)), -1.0)
            lam_x = _simplex(lambdas - 2 * alpha * (lam1 - lambdas)
                             + alpha**2 * (lam2 - 2 * lam1 + lambdas))
            q_x = _simplex(q - 2 * alpha * (q1 - q) + alpha**2 * (q2 - 2 * q1 + q))
            llf2 = _em_step(lags, nxt, n, lam2, q2, tied)[0]
            if _em_step(lags, nxt, n, lam_x, q_x, tied)[0] >= llf2:
                best = (lam_x, q_x)
        lambdas, q = best
        new, lam1, q1 = _em_step(lags, nxt, n, lambdas, q, tied)
        if new - llf <= tol * (1 + abs(new)):
            return lambdas, q, new, it, True
        llf = new
    return lambdas, q, llf, it, False


def _starts(lags: np.ndarray, nxt: np.ndarray, n: np.ndarray, k: int, tied: bool,
            n_starts: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """The deterministic start (equal weights, the empirical lag-g tables mixed with the
    uniform) and ``n_starts - 1`` random ones (Dirichlet(1) weights and rows)."""
    h = lags.shape[1]
    emp = np.full((h, k, k), 1.0)
    for g in range(h):
        np.add.at(emp[g], (lags[:, g], nxt), n)
    if tied:
        emp[:] = emp.sum(axis=0)
    emp /= emp.sum(axis=2, keepdims=True)
    out = [(np.full(h, 1.0 / h), 0.9 * emp + 0.1 / k)]
    for _ in range(n_starts - 1):
        q = rng.dirichlet(np.ones(k), size=(1 if tied else h, k))
        out.append((rng.dirichlet(np.ones(h)), np.broadcast_to(q, (h, k, k)).copy()))
    return out


def fit_mtd(
    data: Any,
    order: int = 2,
    kind: MTDKind = "mtd",
    start: int | None = None,
    n_starts: int = 3,
    tol: float = 1e-10,
    max_iter: int = 10_000,
    random_state: RandomState = 0,
) -> MTDResults:
    """Fit a mixture transition distribution model by maximum likelihood (EM).

    The model of order h (Raftery 1985) is
    ``P(s[t+1] = j | s[t], ..., s[t+1-h]) = sum_g lambda_g Q_g[s[t+1-g], j]``, with lag
    weights ``lambda_g >= 0`` summing to 1 and transition matrices ``Q_g``: one matrix
    for every lag with ``kind="mtd"`` (``k(k-1) + h - 1`` parameters), one per lag with
    ``kind="mtdg"`` (``h k(k-1) + h - 1``; Berchtold & Raftery 2002), where the full
    order-h chain has ``k^h (k-1)``. Every arm's first ``start`` states are conditioned
    on; the targets are those of :func:`markovtest.fit_chain` with the same ``order``
    and ``start``, so with ``start`` equal to ``select_order``'s ``max_order`` the
    likelihoods are comparable with its table (:func:`mtd_table` does it).

    The model is a mixture over which lag "speaks", so EM is its natural algorithm
    (Lèbre & Bourguignon 2008): the E-step shares every target among the lags in
    proportion to ``lambda_g Q_g[s[t+1-g], s[t+1]]``, the M-step sets the weights to
    the shares and the matrices to the shared transition counts. It works on the
    order-h transition counts (one term per non-empty cell, not per target), is
    accelerated by SQUAREM (Varadhan & Roland 2008; EM alone crawls when a lag weight
    tends to 0) and never decreases the likelihood; the likelihood can have local
    maxima, so the best of ``n_starts`` starts is kept. The lag weights are kept in the
    simplex; Raftery's original model and R ``march`` also allow some negative weights,
    a larger model.

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Discrete states (actions, if any, are not used).
    order : int, default=2
        Order h, at least 1. With ``order=1`` the model is the order-1 chain.
    kind : {"mtd", "mtdg"}, default="mtd"
        One transition matrix for every lag, or one per lag.
    start : int, optional
        First target index of every trajectory; default ``order``.
    n_starts : int, default=3
        Number of EM starts: a deterministic one (equal weights, the empirical lag-g
        transition tables) and ``n_starts - 1`` random ones.
    tol : float, default=1e-10
        Stop when an iteration raises the log-likelihood by less than
        ``tol * (1 + |llf|)``.
    max_iter : int, default=10000
        Iterations per start.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the random starts.

    Returns
    -------
    MTDResults

    Raises
    ------
    ValueError
        If ``order`` is 0, there are no targets, or an argument is invalid.

    Warns
    -----
    ConvergenceWarning
        If the best start did not converge within ``max_iter`` iterations.

    See Also
    --------
    mtd_table : MTD and MTDg rows beside the full chains of ``select_order``.
    fit_chain : The full order-h chain.

    References
    ----------
    Raftery, A. E. (1985). A model for high-order Markov chains. JRSS B 47, 528-539.
    Berchtold, A. & Raftery, A. E. (2002). The mixture transition distribution model for
    high-order Markov chains and non-Gaussian time series. Statistical Science 17, 328-356.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import fit_chain, fit_mtd
    >>> rng = np.random.default_rng(0)
    >>> Q = np.array([[0.9, 0.1], [0.2, 0.8]])
    >>> x = [0, 1]
    >>> for _ in range(2000):   # lag 1 speaks with probability 0.7, lag 2 with 0.3
    ...     g = 1 if rng.random() < 0.7 else 2
    ...     x.append(int(rng.random() < Q[x[-g], 1]))
    >>> res = fit_mtd(x, order=2)
    >>> res.lambdas.round(2), res.transitions[0].round(2)
    (array([0.75, 0.25]), array([[0.9 , 0.1 ],
           [0.18, 0.82]]))
    >>> res.n_params, fit_chain(x, order=2).n_params
    (3, 4)
    """
    order = check_order(order)
    if order < 1:
        raise ValueError("order must be at least 1 for an MTD model; got 0")
    kind = _check_kind(kind)
    start = check_start(start, order, "order")
    n_starts = _check_positive(n_starts, "n_starts")
    max_iter = _check_positive(max_iter, "max_iter")
    if not 0 < tol < 1:
        raise ValueError(f"tol must be in (0, 1); got {tol!r}")
    counts = count(encode(data, None, "none"), order, start)
    if counts.n_targets == 0:
        raise ValueError(f"no targets: no trajectory has {order + 1} consecutive observed "
                         f"states at or after index {start}")
    return fit_counts(counts, kind, start, n_starts, tol, max_iter, random_state)


def fit_counts(counts: TransitionCounts, kind: MTDKind, start: int, n_starts: int = 3,
               tol: float = 1e-10, max_iter: int = 10_000, random_state: RandomState = 0,
               ) -> MTDResults:
    """EM from every start on order-h counts; the best fit (warns if it did not converge)."""
    lags, nxt, n = lag_cells(counts)
    tied = kind == "mtd"
    fits = [_em(lags, nxt, n, lam, q, tied, tol, max_iter)
            for lam, q in _starts(lags, nxt, n, counts.k, tied, n_starts,
                                  as_generator(random_state))]
    llfs = np.array([f[2] for f in fits])
    lam, q, llf, n_iter, converged = fits[int(np.argmax(llfs))]
    if not converged:
        warnings.warn(f"the EM of the {kind} model of order {counts.order} did not converge "
                      f"in {max_iter} iterations (tol={tol}); raise max_iter",
                      ConvergenceWarning, stacklevel=3)
    return MTDResults(counts, kind, lam, q, llf, start, n_iter, converged, llfs)


def mtd_table(
    selection: Any,
    kinds: tuple[str, ...] = ("mtd", "mtdg"),
    n_starts: int = 3,
    random_state: RandomState = 0,
) -> pd.DataFrame:
    """The full chains of :func:`markovtest.select_order` beside MTD models of every order.

    Every MTD model of order ``2..max_order`` is fitted on the selection's own counts
    (their margins of order h), so it is scored on exactly the selection's common sample
    (the same targets, also where gaps are) and its ``llf``, AIC and BIC compare with the
    chains'. Order 1 is the order-1 chain, so MTD rows start at order 2.

    Parameters
    ----------
    selection : OrderSelectionResults
        A result of ``select_order`` without actions in the context
        (``action_context="none"``): the MTD model has no action.
    kinds : tuple of {"mtd", "mtdg"}, default=("mtd", "mtdg")
        The MTD variants to add.
    n_starts : int, default=3
        EM starts of every fit (see :func:`fit_mtd`).
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the random starts.

    Returns
    -------
    pandas.DataFrame
        Index ``(model, order)`` with model ``"chain"``, ``"mtd"`` or ``"mtdg"``; columns
        ``nobs``, ``n_params``, ``llf``, ``aic``, ``bic`` and ``best_bic`` (True on the
        row of the smallest BIC).

    Raises
    ------
    ValueError
        If the selection conditions on actions or a kind is unknown.

    Examples
    --------
    >>> import numpy as np
    >>> from markovtest import mtd_table, select_order
    >>> rng = np.random.default_rng(1)
    >>> Q = np.array([[0.8, 0.1, 0.1], [0.2, 0.6, 0.2], [0.1, 0.3, 0.6]])
    >>> x = [0, 1, 2]
    >>> for _ in range(3000):   # MTD of order 3, lag weights 0.5, 0.2, 0.3
    ...     g = rng.choice(3, p=[0.5, 0.2, 0.3]) + 1
    ...     x.append(int(rng.choice(3, p=Q[x[-g]])))
    >>> tab = mtd_table(select_order(x, max_order=3))
    >>> tab[["n_params", "llf", "bic"]].round(1)
                 n_params     llf     bic
    model order
    chain 0             2 -3211.7  6439.5
          1             6 -2829.1  5706.2
          2            18 -2760.7  5665.5
          3            54 -2654.1  5740.5
    mtd   2             7 -2766.7  5589.4
          3             8 -2676.2  5416.5
    mtdg  2            13 -2766.5  5637.0
          3            20 -2674.7  5509.4
    >>> tab.index[tab["best_bic"]].tolist()
    [('mtd', 3)]
    """
    counts = getattr(selection, "counts", None)
    if not isinstance(counts, TransitionCounts) or not hasattr(selection, "table"):
        raise ValueError("selection must be a result of markovtest.select_order; got "
                         f"{type(selection).__name__}")
    if counts.action_context != "none":
        raise ValueError(f"selection has actions in the context "
                         f"(action_context={counts.action_context!r}); the MTD model has no "
                         "action: use select_order(..., action_context='none')")
    for kind in kinds:
        _check_kind(kind)
    chain = selection.table[["n_params", "llf", "aic", "bic"]].copy()
    chain.insert(0, "nobs", selection.nobs)
    frames = {"chain": chain}
    for kind in kinds:
        rows = {}
        for h in range(2, counts.order + 1):
            r = fit_counts(counts.marginalize(h), cast(MTDKind, kind), selection.start,
                           n_starts, random_state=random_state)
            rows[h] = {"nobs": r.nobs, "n_params": r.n_params, "llf": r.llf, "aic": r.aic,
                       "bic": r.bic}
        if rows:
            frames[kind] = pd.DataFrame.from_dict(rows, orient="index")
    table = pd.concat(frames, names=["model", "order"])
    table["best_bic"] = table["bic"] == table["bic"].min()
    return table
