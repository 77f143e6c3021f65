"""Fitting one order-h Markov chain: :func:`fit_chain` and its results object."""

from __future__ import annotations

import json
import os
from typing import Any, cast

import numpy as np
import pandas as pd

from . import dynamics
from ._typing import ActionContext, Parameters
from .counts import Encoded, TransitionCounts, check_order, check_start, count, encode
from .intervals import IntervalMethod, chain_intervals
from .panel import Panel

__all__ = ["MarkovChainResults", "fit_chain", "read_chain"]

#: The ``format`` field of a chain file (:meth:`MarkovChainResults.to_json`).
CHAIN_FORMAT = "markovtest-chain"


def _plain(value: Any) -> Any:
    """A state label as a JSON value: numpy scalars as Python ones."""
    return value.item() if isinstance(value, np.generic) else value


def check_parameters(parameters: Any) -> Parameters:
    """Validate a parameter-counting convention."""
    if parameters not in ("full", "observed", "nonzero"):
        raise ValueError(
            f"parameters must be 'full', 'observed' or 'nonzero'; got {parameters!r}"
        )
    return cast(Parameters, parameters)


class MarkovChainResults:
    """A fitted order-h Markov chain (maximum likelihood).

    Attributes
    ----------
    order : int
        Order h of the chain.
    counts : TransitionCounts
        The transition counts it was fitted on.
    params : pandas.DataFrame
        Transition probabilities, one row per observed context, one column per next state.
    llf : float
        Maximised log-likelihood of the targets.
    nobs : int
        Number of targets (transitions) scored.
    n_params : int
        Free parameters under the ``parameters`` convention.
    aic, bic : float
        ``-2 llf + 2 n_params`` and ``-2 llf + n_params log(nobs)``.
    parameters : str
        The parameter-counting convention.

    Examples
    --------
    >>> from markovtest import fit_chain
    >>> res = fit_chain([0, 1, 1, 0, 1], order=1)
    >>> res.nobs, res.n_params, round(res.aic, 3)
    (4, 2, 6.773)
    """

    def __init__(self, counts: TransitionCounts, parameters: str, data: Encoded,
                 start: int) -> None:
        self.counts = counts
        self._data = data
        self._start = start
        self.order = counts.order
        self.parameters = parameters
        self.llf = counts.loglik()
        self.nobs = counts.n_targets
        self.n_params = counts.n_params(parameters)
        self.aic = -2 * self.llf + 2 * self.n_params
        self.bic = -2 * self.llf + self.n_params * np.log(max(self.nobs, 1))

    @property
    def params(self) -> pd.DataFrame:
        """Transition probabilities, one row per observed context."""
        return self.counts.probabilities

    def conf_int(
        self,
        level: float = 0.95,
        method: IntervalMethod = "goodman",
        n_boot: int = 999,
        random_state: Any = 0,
    ) -> pd.DataFrame:
        """Simultaneous confidence intervals for the transition probabilities of each context.

        Parameters
        ----------
        level : float, default=0.95
            Confidence level, simultaneous over the next states of one context.
        method : {"goodman", "sison-glaz", "bootstrap"}, default="goodman"
            ``"goodman"``: Goodman (1965) score intervals at the Bonferroni level
            ``(1 - level) / k``; the default because their exact coverage stays near or
            above ``level`` down to a handful of transitions per context (see the user
            guide's table). ``"sison-glaz"``: Sison & Glaz (1995), the intervals of R
            markovchain's ``multinomialConfidenceIntervals`` (the same numbers); shorter,
            but far below ``level`` with small counts or a rare next state (exact coverage
            0.63 for 20 transitions with probabilities 0.95 / 0.05). Both treat a
            context's transitions as independent multinomial draws. ``"bootstrap"``:
            resample whole arms with replacement ``n_boot`` times, refit, and take
            percentile intervals, widened together until ``level`` of the replicates lie
            inside all the intervals of the context; it does not assume that the arms
            share one chain or that an arm's transitions are independent.
        n_boot : int, default=999
            Bootstrap replicates (``"bootstrap"`` only).
        random_state : int, numpy.random.Generator or None, default=0
            Seed of the bootstrap.

        Returns
        -------
        pandas.DataFrame
            One row per (observed context, next state): the context's columns (as in
            :meth:`markovtest.TransitionCounts.context_frame`), ``s[t+1]``, ``n`` (the context's
            transitions), ``count``, ``estimate``, ``lower``, ``upper``; with the bootstrap
            also ``n_boot``, the replicates in which the context occurs (its interval is
            computed from those).

        Raises
        ------
        ValueError
            If ``level`` is not in (0, 1), ``method`` is unknown or ``n_boot`` is not a
            positive integer.

        References
        ----------
        Sison, C. P. and Glaz, J. (1995), JASA 90, 366-369. Goodman, L. A. (1965),
        Technometrics 7, 247-254.

        Examples
        --------
        >>> from markovtest import fit_chain
        >>> res = fit_chain([[0, 1, 1, 0, 1, 1, 0, 1], [1, 1, 0, 0, 1, 0]], order=1)
        >>> res.conf_int().round(3)
           s[t]  s[t+1]  n  count  estimate  lower  upper
        0     0       0  5      1     0.200  0.030  0.671
        1     0       1  5      4     0.800  0.329  0.970
        2     1       0  7      4     0.571  0.220  0.863
        3     1       1  7      3     0.429  0.137  0.780
        >>> res.conf_int(method="bootstrap", n_boot=99)["n_boot"].tolist()
        [99, 99, 99, 99]
        """
        return chain_intervals(self.counts, self._data, self._start, level, method, n_boot,
                               random_state)

    def summary(self, level: float | None = None, method: IntervalMethod = "goodman",
                n_boot: int = 999, random_state: Any = 0) -> str:
        """A printable summary: fit statistics and the transition table.

        Parameters
        ----------
        level : float, optional
            With a confidence level, every probability is shown with its interval,
            ``0.50 [0.31, 0.69]``, from :meth:`conf_int`.
        method, n_boot, random_state
            Passed to :meth:`conf_int`.

        Examples
        --------
        >>> from markovtest import fit_chain
        >>> print(fit_chain([0, 1, 1, 0, 1, 1, 0, 1], order=1).summary())
        Order-1 Markov chain (2 states: 0, 1; actions: none)
        arms: 1   transitions: 7   contexts observed: 2 of 2
        log-likelihood: -2.7726   parameters (observed): 2
        AIC: 9.5452   BIC: 9.4370
        Transition probabilities:
        s[t+1]    0    1
        s[t]
        0       0.0  1.0
        1       0.5  0.5
        >>> print(fit_chain([0, 1, 1, 0, 1, 1, 0, 1], order=1).summary(level=0.95))
        Order-1 Markov chain (2 states: 0, 1; actions: none)
        arms: 1   transitions: 7   contexts observed: 2 of 2
        log-likelihood: -2.7726   parameters (observed): 2
        AIC: 9.5452   BIC: 9.4370
        Transition probabilities [95% goodman intervals]:
        s[t+1]                  0                  1
        s[t]
        0       0.00 [0.00, 0.63]  1.00 [0.37, 1.00]
        1       0.50 [0.13, 0.87]  0.50 [0.13, 0.87]
        """
        c = self.counts
        lines = [
            f"Order-{self.order} Markov chain ({c.k} states: "
            f"{', '.join(map(str, c.labels))}; actions: {c.action_context})",
            f"arms: {c.n_arms}   transitions: {self.nobs}   contexts observed: "
            f"{len(c.contexts)} of {c.n_possible_contexts}",
            f"log-likelihood: {self.llf:.4f}   parameters ({self.parameters}): {self.n_params}",
            f"AIC: {self.aic:.4f}   BIC: {self.bic:.4f}",
        ]
        if level is None:
            return "\n".join([*lines, "Transition probabilities:",
                              self.params.round(4).to_string()])
        wide = self.to_frame(level, method, n_boot, random_state)
        cells = self.params.copy().astype(object)
        for j in self.params.columns:
            cells[j] = [f"{e:.2f} [{lo:.2f}, {up:.2f}]" for e, lo, up in
                        wide[j][["estimate", "lower", "upper"]].to_numpy()]
        return "\n".join([*lines, f"Transition probabilities [{level:.0%} {method} intervals]:",
                          cells.to_string()])

    def to_frame(self, level: float | None = None, method: IntervalMethod = "goodman",
                 n_boot: int = 999, random_state: Any = 0) -> pd.DataFrame:
        """The transition probabilities, one row per observed context: :attr:`params`.

        Parameters
        ----------
        level : float, optional
            With a confidence level, the columns become (next state, ``estimate`` /
            ``lower`` / ``upper``), the intervals of :meth:`conf_int`.
        method, n_boot, random_state
            Passed to :meth:`conf_int`.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> from markovtest import fit_chain
        >>> res = fit_chain([0, 1, 1, 0, 1, 1, 0, 1], order=1)
        >>> res.to_frame()
        s[t+1]    0    1
        s[t]
        0       0.0  1.0
        1       0.5  0.5
        >>> res.to_frame(level=0.9, method="sison-glaz").round(2)
        s[t+1]        0                    1
               estimate lower upper estimate lower upper
        s[t]
        0           0.0  0.00  0.53      1.0  1.00  1.00
        1           0.5  0.25  0.92      0.5  0.25  0.92
        """
        if level is None:
            return self.params
        ci = self.conf_int(level, method, n_boot, random_state)
        values = ci[["estimate", "lower", "upper"]].to_numpy().reshape(len(self.params), -1)
        columns = pd.MultiIndex.from_product(
            [self.params.columns, ["estimate", "lower", "upper"]], names=["s[t+1]", None])
        return pd.DataFrame(values, index=self.params.index, columns=columns)

    def simulate(self, n_arms: int, n_steps: int, random_state: Any = 0,
                 initial: Any = "empirical", actions: Any = None) -> Panel:
        """Draw trajectories from the fitted chain.

        Parameters
        ----------
        n_arms, n_steps : int
            Shape of the simulated panel; ``n_steps`` counts the ``order`` initial states.
        random_state : int, numpy.random.Generator or None, default=0
            Seed of the draws.
        initial : "empirical" or array-like, default="empirical"
            The first ``order`` states of every arm. ``"empirical"`` draws, for each arm,
            the first context of an arm of the data (uniformly over the arms with a
            target); a sequence of ``order`` states starts every arm there; an array of
            shape (n_arms, order) gives each arm its own.
        actions : 0, 1 or array-like of shape (n_arms, n_steps), optional
            Required when the chain conditions on actions, refused otherwise:
            ``actions[i, t]`` is the action taken at step t, before the state at t + 1.

        Returns
        -------
        Panel
            States with the chain's labels as categories (so its alphabet is kept), and
            the actions; ``.to_frame()`` gives the long layout.

        Raises
        ------
        ValueError
            If an argument is invalid, or a trajectory reaches a context that never
            occurs in the data (no estimated probabilities); the message names it.

        Examples
        --------
        >>> from markovtest import fit_chain
        >>> res = fit_chain([[0, 1, 1, 0, 1, 1, 0, 1], [1, 1, 0, 0, 1, 0]], order=1)
        >>> sim = res.simulate(n_arms=2, n_steps=5)
        >>> sim.to_frame().head(3)
           arm  time state
        0    0     0     1
        1    0     1     0
        2    0     2     0
        >>> fit_chain(sim, order=1).nobs
        8
        """
        return dynamics.simulate(self.counts, self._data, self._start, n_arms, n_steps,
                                 random_state, initial, actions)

    def predict(self, data: Any, steps: int = 1, actions: Any = None) -> pd.DataFrame:
        """k-step-ahead state distributions of every arm, from its last ``order`` states.

        Computed exactly, by summing over every path of the chain (no simulation).

        Parameters
        ----------
        data : Panel, sequence, list of sequences or 2-D array
            Trajectories in the chain's states; each arm needs ``order`` consecutive observed
            states ending at its last observed state (with history actions, also the
            actions of those steps but the last).
        steps : int, default=1
            Horizon: distributions of the states 1, ..., ``steps`` steps after the last.
        actions : 0, 1 or array-like of shape (n_arms, steps), optional
            Required when the chain conditions on actions, refused otherwise:
            ``actions[i, j]`` is the action taken j steps after arm i's last observed state
            (``j = 0``: at it; the action recorded there in ``data`` is not read).

        Returns
        -------
        pandas.DataFrame
            Index (arm, step), one column per state; every row sums to 1.

        Raises
        ------
        ValueError
            If an arm lacks its last ``order`` states, a state is not one of the chain's,
            or a path with positive probability reaches a context that never occurs in
            the data; the message names it.

        Examples
        --------
        >>> from markovtest import fit_chain
        >>> res = fit_chain([[0, 1, 1, 0, 1, 1, 0, 1], [1, 1, 0, 0, 1, 0]], order=1)
        >>> res.predict([[0, 0], [1]], steps=2).round(3)
        s[t+step]      0      1
        arm step
        0   1      0.200  0.800
            2      0.497  0.503
        1   1      0.571  0.429
            2      0.359  0.641
        """
        return dynamics.predict(self.counts, data, steps, actions)

    def stationary_distribution(self, action: int | None = None) -> pd.DataFrame:
        """Long-run share of time in each state, where the fitted chain has one.

        For order 1 the left eigenvector of the transition matrix; for order h the
        stationary distribution of the chain on contexts (windows of h states), marginal
        over the most recent state. Computed on each closed class of the observed
        contexts; a periodic chain has one too (a long-run share, not a limit).

        Parameters
        ----------
        action : {0, 1}, optional
            Required when the chain conditions on actions, refused otherwise: the action
            taken at every step (never act, always act).

        Returns
        -------
        pandas.DataFrame
            One row per closed class (``class`` 0, 1, ...), one column per state. With more
            than one closed class the distribution is not unique and a
            :class:`~markovtest.ReducibleChainWarning` is raised.

        Raises
        ------
        ValueError
            If the chain moves with positive probability to a context that never occurs in
            the data (the message names it), or ``action`` is missing or invalid.

        Examples
        --------
        >>> from markovtest import fit_chain
        >>> res = fit_chain([[0, 1, 1, 0, 1, 1, 0, 1], [1, 1, 0, 0, 1, 0]], order=1)
        >>> res.stationary_distribution().round(4)
        s[t]        0       1
        class
        0      0.4167  0.5833
        """
        return dynamics.stationary(self.counts, action)

    def to_json(self) -> str:
        """The chain as a JSON document that :func:`read_chain` and ``markovtest --gof`` read.

        The document is ``{"format": "markovtest-chain", "version": 1, "order": h,
        "action_context": "none" | "current" | "history", "states": [...], "contexts":
        [{"s": [...], "a": [...], "n": N, "p": [...]}, ...]}``: one entry per observed
        context with its states oldest first (``s[t-h+1] .. s[t]``), its actions (none;
        ``a[t]``; or ``a[t-h+1] .. a[t]``), its number of targets and the probabilities of
        the next state in the order of ``states``. States are written as JSON numbers or
        strings, as the data had them.

        Returns
        -------
        str

        Examples
        --------
        >>> import json
        >>> from markovtest import fit_chain
        >>> doc = json.loads(fit_chain([0, 1, 1, 0, 1, 1], order=1).to_json())
        >>> doc["order"], doc["states"], doc["contexts"][1]
        (1, [0, 1], {'s': [1], 'a': [], 'n': 3, 'p': [0.3333333333333333, 0.6666666666666666]})
        """
        c = self.counts
        ctx = c.context_frame()
        s_cols = [col for col in ctx.columns if col.startswith("s")]
        a_cols = [col for col in ctx.columns if col.startswith("a")]
        probs = c.counts / c.counts.sum(axis=1, keepdims=True)
        entries = [
            {"s": [_plain(v) for v in ctx.loc[i, s_cols]],
             "a": [int(v) for v in ctx.loc[i, a_cols]],
             "n": int(c.counts[i].sum()), "p": [float(v) for v in probs[i]]}
            for i in range(len(c.contexts))
        ]
        doc = {"format": CHAIN_FORMAT, "version": 1, "order": self.order,
               "action_context": c.action_context, "states": [_plain(v) for v in c.labels],
               "contexts": entries}
        return json.dumps(doc, indent=1) + "\n"

    def __repr__(self) -> str:
        return (
            f"MarkovChainResults(order={self.order}, nobs={self.nobs}, llf={self.llf:.4f}, "
            f"n_params={self.n_params})"
        )


def fit_chain(
    data: Any,
    order: int = 1,
    actions: Any = None,
    action_context: ActionContext = "auto",
    parameters: Parameters = "observed",
    start: int | None = None,
) -> MarkovChainResults:
    """Fit an order-h Markov chain by maximum likelihood (empirical transition frequencies).

    Parameters
    ----------
    data : Panel, sequence, list of sequences or 2-D array
        Discrete states; trajectories of several arms are pooled, contexts never cross
        arms or missing values.
    order : int, default=1
        Number of past states in the context.
    actions : array-like, optional
        Actions in {0, 1} with the layout of ``data`` (when ``data`` is not a Panel).
    action_context : {"auto", "none", "current", "history"}, default="auto"
        See :func:`markovtest.transition_counts`.
    parameters : {"full", "observed", "nonzero"}, default="observed"
        Parameter-counting convention for ``n_params``, AIC and BIC (see
        :func:`markovtest.select_order`).
    start : int, optional
        First target index in every trajectory; default ``order``. Set it to compare
        chains of different orders on the same targets.

    Returns
    -------
    MarkovChainResults

    Raises
    ------
    ValueError
        If the states are continuous, or an argument is invalid.

    See Also
    --------
    select_order : All orders 0..max_order on a common sample.

    Examples
    --------
    >>> from markovtest import fit_chain
    >>> res = fit_chain([[0, 0, 1, 1, 0], [1, 1, 1, 0]], order=1)
    >>> res.params
    s[t+1]         0         1
    s[t]
    0            0.5       0.5
    1            0.4       0.6
    >>> res.nobs, round(res.llf, 4), res.n_params
    (7, -4.7514, 2)
    """
    order = check_order(order)
    parameters = check_parameters(parameters)
    start = check_start(start, order, "order")
    enc = encode(data, actions, action_context)
    counts = count(enc, order, start)
    if counts.n_targets == 0:
        raise ValueError(
            f"no transitions to fit: no trajectory has {order + 1} consecutive observed "
            f"states at or after index {start}"
        )
    return MarkovChainResults(counts, parameters, enc, start)


def _context_names(order: int, mode: str) -> list[str]:
    """The index names of :attr:`MarkovChainResults.params` for an order and action context."""
    lags = [f"t-{j}" if j else "t" for j in range(order - 1, -1, -1)]
    names = [f"s[{lag}]" for lag in lags]
    if mode == "current":
        names.append("a[t]")
    elif mode == "history":
        names += [f"a[{lag}]" for lag in lags]
    return names or ["context"]


def read_chain(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a chain written by :meth:`MarkovChainResults.to_json` (``markovtest
    --save-chain``) as transition probabilities in the layout of
    :attr:`MarkovChainResults.params`, ready for :func:`markovtest.gof_test`.

    Parameters
    ----------
    path : str or path-like
        A JSON chain file.

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ValueError
        If the file is not JSON or not a chain file, or an entry has the wrong shape.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from markovtest import fit_chain, read_chain
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "chain.json"
    >>> _ = path.write_text(fit_chain([0, 1, 1, 0, 1, 1], order=1).to_json())
    >>> read_chain(path)
    s[t+1]         0         1
    s[t]
    0       0.000000  1.000000
    1       0.333333  0.666667
    """
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as f:
            doc = json.load(f)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{name!r} is not JSON: {exc.msg} (line {exc.lineno})") from None
    if not isinstance(doc, dict) or doc.get("format") != CHAIN_FORMAT:
        raise ValueError(f"{name!r} is not a chain file: it has no \"format\": "
                         f"\"{CHAIN_FORMAT}\" (write one with markovtest --save-chain)")
    order, mode, states = doc.get("order"), doc.get("action_context"), doc.get("states")
    if not isinstance(order, int) or mode not in ("none", "current", "history") or not (
            isinstance(states, list) and states):
        raise ValueError(f"{name!r}: order, action_context or states are missing or invalid")
    n_acts = {"none": 0, "current": 1, "history": order}[mode]
    keys, rows = [], []
    for i, entry in enumerate(doc.get("contexts") or []):
        s, a, p = (entry.get(k) for k in ("s", "a", "p")) if isinstance(entry, dict) else (
            None, None, None)
        if not (isinstance(s, list) and len(s) == order and isinstance(a, list)
                and len(a) == n_acts and isinstance(p, list) and len(p) == len(states)):
            raise ValueError(f"{name!r}: context entry {i} must have {order} states (s), "
                             f"{n_acts} actions (a) and {len(states)} probabilities (p)")
        keys.append(tuple(s) + tuple(a))
        rows.append([float(v) for v in p])
    names = _context_names(order, mode)
    if names == ["context"]:
        index: pd.Index = pd.Index(["(none)"] * len(keys), name="context")
    elif len(names) == 1:
        index = pd.Index([k[0] for k in keys], name=names[0])
    else:
        index = pd.MultiIndex.from_tuples(keys, names=names)
    return pd.DataFrame(rows, index=index, columns=pd.Index(states, name="s[t+1]"))
