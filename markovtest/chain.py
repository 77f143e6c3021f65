"""Fitting one order-h Markov chain: :func:`fit_chain` and its results object."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import pandas as pd

from ._typing import ActionContext, Parameters
from .counts import TransitionCounts, check_order, check_start, count, encode

__all__ = ["MarkovChainResults", "fit_chain"]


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
