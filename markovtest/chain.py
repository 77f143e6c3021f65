"""Fitting one order-h Markov chain: :func:`fit_chain` and its results object."""

from __future__ import annotations

import json
import os
from typing import Any, cast

import numpy as np
import pandas as pd

from ._typing import ActionContext, Parameters
from .counts import TransitionCounts, check_order, check_start, count, encode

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

    def __init__(self, counts: TransitionCounts, parameters: str) -> None:
        self.counts = counts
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

    def summary(self) -> str:
        """A printable summary: fit statistics and the transition table.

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
        """
        c = self.counts
        lines = [
            f"Order-{self.order} Markov chain ({c.k} states: "
            f"{', '.join(map(str, c.labels))}; actions: {c.action_context})",
            f"arms: {c.n_arms}   transitions: {self.nobs}   contexts observed: "
            f"{len(c.contexts)} of {c.n_possible_contexts}",
            f"log-likelihood: {self.llf:.4f}   parameters ({self.parameters}): {self.n_params}",
            f"AIC: {self.aic:.4f}   BIC: {self.bic:.4f}",
            "Transition probabilities:",
            self.params.round(4).to_string(),
        ]
        return "\n".join(lines)

    def to_frame(self) -> pd.DataFrame:
        """The transition probabilities, one row per observed context: :attr:`params`.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> from markovtest import fit_chain
        >>> fit_chain([0, 1, 1, 0, 1, 1, 0, 1], order=1).to_frame()
        s[t+1]    0    1
        s[t]
        0       0.0  1.0
        1       0.5  0.5
        """
        return self.params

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
    counts = count(encode(data, actions, action_context), order, start)
    if counts.n_targets == 0:
        raise ValueError(
            f"no transitions to fit: no trajectory has {order + 1} consecutive observed "
            f"states at or after index {start}"
        )
    return MarkovChainResults(counts, parameters)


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
