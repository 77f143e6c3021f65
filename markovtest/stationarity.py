"""Is it the same chain over time? Order-h transitions compared across time blocks."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from ._typing import ActionContext, BootstrapStatistic, StationarityMethod
from .counts import (
    Encoded,
    TransitionCounts,
    check_method,
    check_order,
    check_start,
    encode,
    target_positions,
)
from .exceptions import SparseTableWarning
from .homogeneity import _statistics
from .nested import COCHRAN_MIN, COCHRAN_SHARE, chi2_sf, conditional_tables, mc_pvalue
from .order import _check_n_boot, _check_statistic, mc_generator
from .panel import Panel, as_panel
from .parse import show
from .report import format_test, result_frame
from .seeds import RandomState

__all__ = ["StationarityResults", "stationarity_test"]

_METHODS = ("auto", "g2", "pearson", "conditional")


@dataclass(frozen=True)
class StationarityResults:
    """Result of a test that the order-h transition probabilities are the same in every
    time block.

    Attributes
    ----------
    statistic : float
        G² (likelihood ratio) or Pearson X² of the block x next-state tables.
    df : int
        Degrees of freedom: ``sum_c (r_c - 1)(s_c - 1)`` with ``r_c`` the blocks in which
        context ``c`` occurs and ``s_c`` the next states observed after it.
    pvalue : float
        Asymptotic chi-square p-value, or the Monte-Carlo conditional p-value
        ``(1 + #{T_b >= T}) / (n_boot + 1)``.
    method : str
        ``"g2"``, ``"pearson"`` or ``"conditional"`` (``"auto"`` resolved).
    order : int
        Order h of the chain.
    nobs : int
        Number of targets (transitions) counted.
    n_blocks : int
        Number of blocks with at least one target.
    blocks : tuple of str
        The blocks with targets, in time order: ``"t=a..b"`` (the time labels of the first
        and last step of the block) with ``blocks=K``, the period labels with ``by``.
    parameters : str
        Degrees-of-freedom convention (``"observed"``).
    statistic_name : str
        ``"g2"`` or ``"pearson"``.
    n_boot : int
        Monte-Carlo replicates (0 for the asymptotic methods).
    small_expected : float
        Share of the expected counts (cells of blocks and next states with positive
        margins) below 5.
    min_expected : float
        Smallest expected count.
    sparse : bool
        Whether Cochran's rule fails (more than 20 % of the expected counts below 5, or
        one below 1), so that asymptotic p-values are unreliable.
    block_counts : tuple of TransitionCounts
        The transition counts of each block (see :attr:`tables`).

    Examples
    --------
    >>> from markovtest import stationarity_test
    >>> res = stationarity_test([[0, 1] * 20 + [0, 0, 1, 1] * 10], order=1, blocks=2)
    >>> res.blocks, res.df, res.method
    (('t=0..39', 't=40..79'), 2, 'g2')
    """

    statistic: float
    df: int
    pvalue: float
    method: str
    order: int
    nobs: int
    n_blocks: int
    blocks: tuple[str, ...]
    parameters: str = "observed"
    statistic_name: str = "g2"
    n_boot: int = 0
    small_expected: float = 0.0
    min_expected: float = 0.0
    sparse: bool = False
    block_counts: tuple[TransitionCounts, ...] = field(default=(), repr=False, compare=False)
    boot_statistics: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def tables(self) -> pd.DataFrame:
        """Transition counts of every block: the first index level is the block, the
        others the context (as :attr:`TransitionCounts.table`); one column per next state.

        Examples
        --------
        >>> from markovtest import stationarity_test
        >>> res = stationarity_test([[0, 1] * 20 + [0, 0, 1, 1] * 10], order=1)
        >>> res.tables
        s[t+1]          0   1
        block    s[t]
        t=0..39  0      0  20
                 1     19   0
        t=40..79 0     10  10
                 1     10  10
        """
        return pd.concat([c.table for c in self.block_counts], keys=list(self.blocks),
                         names=["block"])

    def summary(self) -> str:
        """A printable report: the blocks compared, the statistic and its p-value.

        Returns
        -------
        str

        Examples
        --------
        >>> from markovtest import stationarity_test
        >>> res = stationarity_test([[0, 1] * 20 + [0, 0, 1, 1] * 10], order=1)
        >>> print(res.summary())
        Stationarity test: is the order-1 chain the same in 2 time blocks? (method g2)
        blocks: t=0..39 (39 targets), t=40..79 (40 targets)
        targets: 79   parameters: observed
        G2: 33.9380   df: 2   p-value: <0.0001 (asymptotic chi-square)
        expected counts below 5: 12.5 %, smallest 4.872 (Cochran's rule holds)
        """
        sizes = ", ".join(f"{b} ({c.n_targets} targets)"
                          for b, c in zip(self.blocks, self.block_counts, strict=True))
        return "\n".join([
            f"Stationarity test: is the order-{self.order} chain the same in "
            f"{self.n_blocks} time blocks? (method {self.method})",
            f"blocks: {sizes}",
            *format_test(self, "X2" if self.statistic_name == "pearson" else "G2"),
        ])

    def to_frame(self) -> pd.DataFrame:
        """The test as a one-row table: ``statistic``, ``pvalue``, ``df``, then the other
        attributes (the per-block counts and the replicates left out; see :attr:`tables`).

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> from markovtest import stationarity_test
        >>> res = stationarity_test([[0, 1] * 20 + [0, 0, 1, 1] * 10], order=1)
        >>> res.to_frame()[["statistic", "pvalue", "df", "n_blocks"]].round(4)
           statistic  pvalue  df  n_blocks
        0     33.938     0.0   2         2
        """
        return result_frame(self)


def _check_method(method: Any) -> str:
    return check_method(method, _METHODS)


def _step_blocks(panel: Panel, blocks: Any) -> tuple[np.ndarray, list[str]]:
    """Block of every step of the time grid: ``blocks`` equal consecutive blocks."""
    if isinstance(blocks, bool) or not isinstance(blocks, (int, np.integer)) or blocks < 2:
        raise ValueError(f"blocks must be an integer of at least 2; got {blocks!r}")
    if blocks > panel.n_steps:
        raise ValueError(f"blocks={blocks} is more than the {panel.n_steps} steps of the "
                         "time grid")
    parts = np.array_split(np.arange(panel.n_steps), int(blocks))
    of_step = np.concatenate([np.full(len(p), b) for b, p in enumerate(parts)])
    labels = [f"t={show(panel.times[p[0]])}..{show(panel.times[p[-1]])}" for p in parts]
    return np.broadcast_to(of_step, (panel.n_arms, panel.n_steps)), labels


def _period_blocks(panel: Panel, by: Any) -> tuple[np.ndarray, list[str]]:
    """Block of every (arm, step) cell from ``by``: its period labels, sorted."""
    if isinstance(by, Panel):
        if by.n_arms != panel.n_arms or by.n_steps != panel.n_steps:
            raise ValueError(f"by is a panel of shape ({by.n_arms}, {by.n_steps}); the data's "
                             f"is ({panel.n_arms}, {panel.n_steps})")
        codes, values = by.symbols()
        labels = np.asarray(values, dtype=object)[np.maximum(codes, 0)]
        labels[codes < 0] = None
    else:
        if isinstance(by, str):
            raise TypeError(
                f"by={by!r}: a column name needs the table it belongs to; give the periods "
                "as an array or as Panel.from_frame(df, arm=..., time=..., state=<column>, "
                "state_type='categorical')")
        labels = np.asarray(by, dtype=object)
        if labels.shape == (panel.n_steps,):
            labels = np.broadcast_to(labels, (panel.n_arms, panel.n_steps))
        elif labels.shape != (panel.n_arms, panel.n_steps):
            raise ValueError(
                f"by must give one period per step ({panel.n_steps}) or per (arm, step) "
                f"cell {(panel.n_arms, panel.n_steps)}; got shape {labels.shape}")
    missing = pd.isna(labels)
    codes, uniq = pd.factorize(pd.Series(labels.ravel()).where(~missing.ravel()), sort=True)
    return codes.reshape(labels.shape), [str(show(u)) for u in uniq]


def _block_counts(enc: Encoded, order: int, cells: np.ndarray,
                  block: np.ndarray, n_blocks: int) -> tuple[TransitionCounts, ...]:
    """The transition counts of the targets of every block."""
    out = []
    for b in range(n_blocks):
        uniq, cnt = np.unique(cells[block == b], return_counts=True)
        contexts, inverse = np.unique(uniq // enc.k, return_inverse=True)
        counts = np.zeros((len(contexts), enc.k), dtype=np.int64)
        counts[inverse, uniq % enc.k] = cnt
        out.append(TransitionCounts(order, enc.k, enc.labels, enc.mode, contexts, counts,
                                    int(cnt.sum()), enc.n_arms))
    return tuple(out)


def _targets_by_block(panel: Panel, enc: Encoded, order: int, start: int, blocks: Any,
                      by: Any) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Cell and block code of every target (blocks without targets dropped), block labels."""
    cells, arm, time = target_positions(enc, order, start)
    if len(cells) == 0:
        raise ValueError(f"no targets: no trajectory has {order + 1} consecutive observed "
                         f"states at or after index {start}")
    of_cell, labels = _step_blocks(panel, blocks) if by is None else _period_blocks(panel, by)
    block = of_cell[arm, time]
    if np.any(block < 0):
        i = int(np.flatnonzero(block < 0)[0])
        raise ValueError(f"by has no period for the target at arm "
                         f"{show(panel.arms[arm[i]])!r}, time {show(panel.times[time[i]])!r}")
    used, block = np.unique(block, return_inverse=True)
    if len(used) < 2:
        raise ValueError(f"only one time block ({labels[used[0]]}) has targets at order "
                         f"{order}: nothing to compare")
    return cells, block, [labels[u] for u in used]


def stationarity_test(
    data: Any,
    order: int = 1,
    blocks: int | None = None,
    by: Any = None,
    actions: Any = None,
    action_context: ActionContext = "auto",
    method: StationarityMethod = "auto",
    start: int | None = None,
    n_boot: int = 999,
    statistic: BootstrapStatistic = "g2",
    random_state: RandomState = 0,
) -> StationarityResults:
    """Test that the order-h transition probabilities are the same in every time block.

    Every target (transition) belongs to the block of its target time ``s[t+1]``; for
    every order-h context ``c`` (with the action, as ``action_context`` says) the counts
    ``N(b, c, j)`` of block ``b`` and next state ``j`` form a contingency table, and under
    the null every block has the same ``P(j | c)``: the expected counts are
    ``N(b, c) N(c, j) / N(c)``. This is :func:`homogeneity_test` with the time block in
    the role of the group of arms (the same statistics and degrees of freedom); only the
    transition probabilities are compared, not how often each block visits a context.

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Discrete states.
    order : int, default=1
        Order h of the chain.
    blocks : int, default=2
        Split the time grid (the panel's columns, every arm on the same grid) into this
        many consecutive blocks of equal numbers of steps (as ``numpy.array_split``:
        the first blocks one step longer when the steps do not divide evenly). Not with
        ``by``.
    by : array-like or Panel, optional
        The period of every time step instead: one label per step of the grid
        (``n_steps``), one per (arm, step) cell (the layout of ``data``), or a
        :class:`Panel` on the same grid whose states are the periods (read a column of
        a table with ``Panel.from_frame(df, arm=..., time=..., state=<column>,
        state_type="categorical")``). Periods are compared in sorted order.
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel).
    action_context : {"auto", "none", "current", "history"}, default="auto"
        See :func:`markovtest.transition_counts`.
    method : {"auto", "g2", "pearson", "conditional"}, default="auto"
        ``"g2"`` and ``"pearson"``: asymptotic chi-square p-values of G² and X², with a
        :class:`~markovtest.SparseTableWarning` when the tables fail Cochran's rule.
        ``"conditional"``: the Monte-Carlo conditional test: every context's block x
        next-state table is redrawn ``n_boot`` times with its margins fixed (the block
        labels of the context's targets permuted), as :func:`markov_test` does.
        ``"auto"``: ``"g2"`` when Cochran's rule holds, ``"conditional"`` otherwise.
    start : int, optional
        First target index of every trajectory; default ``order``.
    n_boot : int, default=999
        Monte-Carlo replicates.
    statistic : {"g2", "pearson"}, default="g2"
        Statistic of the conditional test.
    random_state : int, numpy.random.Generator or None, default=0
        Seed of the conditional test.

    Returns
    -------
    StationarityResults

    Raises
    ------
    ValueError
        If fewer than two blocks have targets, a target has no period in ``by``, both
        ``blocks`` and ``by`` are given, or an argument is invalid.
    TypeError
        If ``by`` is a column name (a Panel keeps no per-row columns: give the periods).

    See Also
    --------
    homogeneity_test : The same test across groups of arms.
    gof_test : Do the transitions come from a given chain?

    Notes
    -----
    With a context-free test in each block (order h), a chain that drifts shows as
    different rows in different blocks. A chain of a higher order than h can also make
    blocks differ (their contexts mix differently), so test the order first. The
    conditional test treats the targets of a context as exchangeable between blocks
    given the context; it needs no df and keeps its level on sparse panels.

    Examples
    --------
    Sixty short arms whose chain turns from switching to sticky half-way:

    >>> import numpy as np
    >>> from markovtest import stationarity_test
    >>> rng = np.random.default_rng(0)
    >>> def arm():
    ...     x = [int(rng.integers(2))]
    ...     for t in range(1, 20):
    ...         stay = 0.4 if t < 10 else 0.7
    ...         x.append(x[-1] if rng.random() < stay else 1 - x[-1])
    ...     return x
    >>> res = stationarity_test([arm() for _ in range(60)], order=1, blocks=2)
    >>> res.method, res.df, res.pvalue < 1e-6
    ('g2', 2, True)
    >>> weeks = np.repeat(["w1", "w2", "w3", "w4"], 5)      # one period per step
    >>> stationarity_test([arm() for _ in range(60)], by=weeks).blocks
    ('w1', 'w2', 'w3', 'w4')
    """
    order = check_order(order)
    how = _check_method(method)
    statistic = _check_statistic(statistic)
    start = check_start(start, order, "order")
    n_boot = _check_n_boot(n_boot)
    if blocks is not None and by is not None:
        raise ValueError("give blocks or by, not both")
    panel = as_panel(data, actions)
    enc = encode(panel, None, action_context)
    cells, block, labels = _targets_by_block(panel, enc, order, start,
                                             2 if blocks is None else blocks, by)
    g2, x2, df_float, small, e_min = _statistics(block, cells, enc.k, expected=True)
    df = int(df_float)
    sparse = small > COCHRAN_SHARE or e_min < COCHRAN_MIN
    if how == "auto":
        how = "conditional" if sparse else "g2"
    counts = _block_counts(enc, order, cells, block, len(labels))
    common = (order, len(cells), len(labels), tuple(labels), "observed")
    if how in ("g2", "pearson"):
        if sparse:
            warnings.warn(
                f"sparse tables in the stationarity test at order {order}: {small:.0%} of "
                f"the expected counts are below 5 (smallest {e_min:.2g}), failing "
                f"Cochran's rule, so the asymptotic p-value of {how!r} is unreliable; "
                "use method='conditional' or 'auto'", SparseTableWarning, stacklevel=2)
        value = g2 if how == "g2" else x2
        return StationarityResults(value, df, chi2_sf(value, df), how, *common, how, 0,
                                   small, e_min, sparse, counts)
    rows, row_of = np.unique(block * (cells.max() + 1) + cells // enc.k * enc.k,
                             return_inverse=True)
    obs = np.zeros((len(rows), enc.k), dtype=np.int64)
    np.add.at(obs, (row_of, cells % enc.k), 1)
    parent = rows % (cells.max() + 1) // enc.k
    t_obs, boot = conditional_tables(obs, parent, statistic, n_boot, mc_generator(random_state))
    return StationarityResults(g2 if statistic == "g2" else x2, df, mc_pvalue(t_obs, boot),
                               how, *common, statistic, n_boot, small, e_min, sparse, counts,
                               boot)
