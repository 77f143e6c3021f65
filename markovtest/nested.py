"""The statistics of nested chains: order h against a lower order, by G², X², a Monte-Carlo
conditional test or a parametric bootstrap, with the sparse-table rule."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import special, stats

from . import _count_kernels as kern
from .counts import (
    _MODES,
    Encoded,
    TransitionCounts,
    context_width,
    count,
)

__all__ = ["NestedStatistics", "nested_statistics"]


METHODS = ("auto", "g2", "pearson", "conditional", "bootstrap")
#: Methods that warn on tables failing Cochran's rule (their size is off on sparse panels).
WARNED = ("g2", "pearson", "bootstrap")
#: Cochran's (1954) rule for asymptotic chi-square tests of contingency tables: at most
#: this share of the expected counts below 5 ...
COCHRAN_SHARE = 0.2
#: ... and none below 1.
COCHRAN_MIN = 1.0
#: Rules for the level of select_order's test criterion (see ``markovtest.order.criterion_level``).
LEVEL_RULES = ("fixed", "sqrt_n")
#: Good's (1982) reference sample: with ``level_rule="sqrt_n"`` the criterion tests at
#: ``level`` when there are this many targets and at ``level * sqrt(GOOD_N / n)`` above.
GOOD_N = 100
#: Pseudo-count of the null chain simulated by the parametric bootstrap: each order-j row
#: is shrunk toward its order-(j-1) row with this weight (hierarchical Dirichlet prior).
BOOT_PRIOR = 10.0


@dataclass(frozen=True)
class NestedStatistics:
    g2: float
    x2: float
    df: int
    nobs: int
    small_expected: float
    min_expected: float

    @property
    def sparse(self) -> bool:
        """Whether Cochran's rule fails: asymptotic chi-square p-values are unreliable."""
        return self.small_expected > COCHRAN_SHARE or self.min_expected < COCHRAN_MIN


def _tables(high: TransitionCounts, low_order: int) -> tuple[
        TransitionCounts, np.ndarray, np.ndarray, np.ndarray]:
    """The order-``low_order`` margin, each high context's parent, observed and expected."""
    low = high.marginalize(low_order)
    width = context_width(high.k, low_order, high.action_context)
    parent = np.searchsorted(low.contexts, high.contexts % width)
    p_low = low.counts / low.counts.sum(axis=1, keepdims=True)
    obs = high.counts
    exp = obs.sum(axis=1, keepdims=True) * p_low[parent]
    return low, parent, obs, exp


def nested_statistics(high: TransitionCounts, parameters: str,
                      low_order: int | None = None) -> NestedStatistics:
    """G², Pearson X², df and Cochran diagnostics of order ``low_order`` against ``high.order``.

    Both orders are scored on the targets of ``high`` (``low_order`` defaults to
    ``high.order - 1``). For each order-``low_order`` context c the order-h contexts
    extending it form a contingency table (extension x next state); the expected count is
    ``N(c') N(c, x) / N(c)``. The Cochran diagnostics look at the cells of the tables that
    carry information (at least two observed extensions and two observed next states).
    """
    low_order = high.order - 1 if low_order is None else low_order
    low, parent, obs, exp = _tables(high, low_order)
    pos = obs > 0
    g2 = 2.0 * float(np.sum(obs[pos] * np.log(obs[pos] / exp[pos])))
    epos = exp > 0
    x2 = float(np.sum((obs[epos] - exp[epos]) ** 2 / exp[epos]))
    rows = np.bincount(parent, minlength=len(low.contexts))
    cols = np.count_nonzero(low.counts, axis=1)
    observed_df = int(np.sum((rows - 1) * (cols - 1)))
    if parameters == "observed":
        df = observed_df
    else:
        df = high.n_params(parameters) - low.n_params(parameters)
        if parameters == "nonzero" and df < 1:
            # The larger model has no more non-zero probabilities than the smaller one: its
            # zeros are sampling zeros, not structural ones, so test on the observed tables.
            df = observed_df
    informative = ((rows >= 2) & (cols >= 2))[parent][:, None] & epos
    e = exp[informative]
    small = float(np.mean(e < 5)) if e.size else 0.0
    min_e = float(e.min()) if e.size else float("inf")
    return NestedStatistics(max(g2, 0.0), x2, df, high.n_targets, small, min_e)


def chi2_sf(statistic: float, df: int) -> float:
    """Upper-tail chi-square probability; NaN when df is 0 (nothing to test)."""
    return float(stats.chi2.sf(statistic, df)) if df > 0 else float("nan")


def _table_statistic(obs: np.ndarray, exp: np.ndarray, statistic: str) -> np.ndarray:
    """G² or X² of tables ``obs`` (..., r, s) against expected counts ``exp`` (r, s)."""
    if statistic == "g2":
        return 2.0 * np.sum(special.xlogy(obs, obs / exp), axis=(-2, -1))
    return np.sum((obs - exp) ** 2 / exp, axis=(-2, -1))


def conditional_statistics(
    high: TransitionCounts, low_order: int, statistic: str, n_boot: int,
    rng: np.random.Generator,
) -> tuple[float, np.ndarray]:
    """Observed statistic and ``n_boot`` draws of it given every table's margins.

    For every order-``low_order`` context the (extension x next state) table is redrawn
    given its margins (:func:`conditional_tables`).
    """
    _, parent, obs, _ = _tables(high, low_order)
    return conditional_tables(obs, parent, statistic, n_boot, rng)


def conditional_tables(obs: np.ndarray, parent: np.ndarray, statistic: str, n_boot: int,
                       rng: np.random.Generator) -> tuple[float, np.ndarray]:
    """Observed statistic and ``n_boot`` draws of it, every table redrawn given its margins.

    The rows of ``obs`` (row x next-state counts) sharing a ``parent`` form one table; each
    table is redrawn from the multivariate hypergeometric distribution with its observed
    margins (Patefield 1981, ``scipy.stats.random_table``); tables are independent given
    their margins and the statistic is the sum over tables. Redrawing a (row x next)
    table given its margins is permuting the row labels of its targets.
    """
    t_obs, boot = 0.0, np.zeros(n_boot)
    order = np.argsort(parent, kind="stable")
    for idx in np.split(order, np.flatnonzero(np.diff(parent[order])) + 1):
        tab = obs[idx]
        tab = tab[:, tab.sum(axis=0) > 0]
        if tab.shape[0] < 2 or tab.shape[1] < 2:
            continue  # one row or one next state: the table contributes 0
        r, c = tab.sum(axis=1), tab.sum(axis=0)
        exp = np.outer(r, c) / r.sum()
        t_obs += float(_table_statistic(tab, exp, statistic))
        draws = stats.random_table.rvs(r, c, size=n_boot, method="patefield",
                                       random_state=rng)
        boot += _table_statistic(draws, exp, statistic)
    return t_obs, boot


def _fitted_blocks(low: TransitionCounts, prior: float = 0.0) -> tuple[
        np.ndarray, np.ndarray, np.ndarray]:
    """Contexts and cumulative probabilities of orders h, h-1, ..., 0 for the simulator.

    With ``prior > 0`` every order-j row is ``(N(c, x) + prior p(x | c-)) / (N(c) + prior)``
    with ``p(. | c-)`` the smoothed row of its order-(j-1) suffix (uniform below order 0),
    so a transition that is possible at a lower order is never impossible in the null.
    """
    blocks, smooth = [], None
    for j in range(low.order + 1):
        c = low.marginalize(j)
        counts = c.counts.astype(float)
        if smooth is None:
            base = np.full((len(c.contexts), c.k), 1.0 / c.k)
        else:
            width = context_width(c.k, j - 1, c.action_context)
            base = smooth[1][np.searchsorted(smooth[0], c.contexts % width)]
        rows = (counts + prior * base) / (counts.sum(axis=1, keepdims=True) + prior)
        smooth = (c.contexts, rows)
        blocks.append(smooth)
    blocks.reverse()
    offsets = np.cumsum([0] + [len(b[0]) for b in blocks])
    cum = np.ascontiguousarray(np.vstack([np.cumsum(b[1], axis=1) for b in blocks]))
    return np.concatenate([b[0] for b in blocks]), cum, offsets


def bootstrap_statistics(
    enc: Encoded, high: TransitionCounts, start: int, parameters: str, statistic: str,
    n_boot: int, rng: np.random.Generator, low_order: int | None = None,
) -> np.ndarray:
    """Statistics of ``n_boot`` panels simulated from the fitted order-``low_order`` chain.

    Every target of the test sample is redrawn sequentially from the fitted chain (shrunk
    toward lower orders with weight :data:`BOOT_PRIOR`, see :func:`_fitted_blocks`) given
    the simulated past; all other observations (the first states of each run, states
    before a gap) and all actions stay as observed.
    """
    h = high.order - 1 if low_order is None else low_order
    ctx, cum, offsets = _fitted_blocks(high.marginalize(h), BOOT_PRIOR)
    out = np.empty(n_boot)
    for b in range(n_boot):
        sim = kern.simulate_chain(enc.codes, enc.acts, enc.k, high.order, _MODES[enc.mode],
                                  start, h, ctx, cum, offsets, rng.random(high.n_targets))
        sim_enc = Encoded(sim, enc.acts, enc.k, enc.labels, enc.mode, enc.n_arms)
        st = nested_statistics(count(sim_enc, high.order, start), parameters, h)
        out[b] = st.g2 if statistic == "g2" else st.x2
    return out


def mc_pvalue(t_obs: float, boot: np.ndarray) -> float:
    """``(1 + #{T_b >= T}) / (B + 1)``; a relative tolerance counts ties as >=."""
    return (1 + int(np.sum(boot >= t_obs * (1 - 1e-10) - 1e-12))) / (len(boot) + 1)


@dataclass(frozen=True)
class _Outcome:
    statistic: float
    pvalue: float
    method: str
    boot: np.ndarray | None


def run_test(
    enc: Encoded, high: TransitionCounts, start: int, st: NestedStatistics, low_order: int,
    method: str, statistic: str, parameters: str, n_boot: int, rng: np.random.Generator,
) -> _Outcome:
    """The p-value of order ``low_order`` against ``high.order`` by ``method``."""
    if method == "auto":
        method = "conditional" if st.sparse else "g2"
    if method in ("g2", "pearson"):
        value = st.g2 if method == "g2" else st.x2
        return _Outcome(value, chi2_sf(value, st.df), method, None)
    t_obs = st.g2 if statistic == "g2" else st.x2
    if method == "conditional":
        t_tab, boot = conditional_statistics(high, low_order, statistic, n_boot, rng)
        return _Outcome(t_obs, mc_pvalue(t_tab, boot), method, boot)
    boot = bootstrap_statistics(enc, high, start, parameters, statistic, n_boot, rng,
                                low_order)
    return _Outcome(t_obs, mc_pvalue(t_obs, boot), method, boot)


def sparse_message(orders: list[str], method: str) -> str:
    """The warning of a test whose tables fail Cochran's rule."""
    why = ("the parametric bootstrap plugs in a fitted chain whose rare contexts are poorly "
           "estimated and rejects too often" if method == "bootstrap" else
           "the asymptotic chi-square p-values are unreliable (G2 rejects too often)")
    return (
        f"sparse tables in the test of {', '.join(orders)}: more than "
        f"{COCHRAN_SHARE:.0%} of the expected counts are below 5 or one is below 1 "
        f"(Cochran's rule), so {why}; use method='conditional' "
        "(markovtest --method conditional) or 'auto'"
    )
