"""Warning classes of :mod:`markovtest`."""


class DiscretizationWarning(UserWarning):
    """Bin edges collapsed (tied quantiles) and fewer bins than asked were made."""


class SparseTableWarning(UserWarning):
    """An asymptotic chi-square test on tables that fail Cochran's rule (p-values unreliable).

    Raised by the ``"g2"``, ``"pearson"`` and ``"bootstrap"`` methods of
    :func:`markovtest.markov_test` (and by :func:`markovtest.homogeneity_test`'s asymptotic
    methods) when more than 20 % of the expected counts are below 5 or one is below 1; the
    message names the Monte-Carlo method to use instead.

    Examples
    --------
    >>> import warnings
    >>> from markovtest import SparseTableWarning, markov_test
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     _ = markov_test([[0, 1, 1, 0, 1, 0, 0, 1]], order=1, method="g2")
    >>> any(issubclass(w.category, SparseTableWarning) for w in caught)
    True
    """


class ConvergenceWarning(UserWarning):
    """An iterative fit stopped at its iteration limit before meeting its tolerance.

    Raised by :func:`markovtest.fit_mtd` when the EM of the best start did not converge.

    Examples
    --------
    >>> from markovtest.exceptions import ConvergenceWarning
    >>> issubclass(ConvergenceWarning, UserWarning)
    True
    """


class ReducibleChainWarning(UserWarning):
    """The fitted chain has several closed classes: no unique stationary distribution.

    Raised by :meth:`markovtest.MarkovChainResults.stationary_distribution`, which then
    returns one stationary distribution per closed class.

    Examples
    --------
    >>> import warnings
    >>> from markovtest import ReducibleChainWarning, fit_chain
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     _ = fit_chain([[0, 0, 0], [1, 1, 1]], order=1).stationary_distribution()
    >>> [w.category is ReducibleChainWarning for w in caught]
    [True]
    """
