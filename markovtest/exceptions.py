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


class RareLabelWarning(UserWarning):
    """A categorical state is seen so rarely beside common ones that it may be a misspelling.

    Raised by every reader of categorical states (:meth:`markovtest.Panel.from_frame`,
    :func:`markovtest.as_panel`, the ``markovtest`` command) when a word (a label that does
    not read as a number) is seen at most 3 times and in under 0.5 % of the observed states
    while another label is common (:func:`markovtest.parse.rare_labels`); the message names
    the label, where it is first seen, and the close common label
    ``difflib.get_close_matches`` finds, if any. The label stays a state of its own.

    Examples
    --------
    >>> import warnings
    >>> import pandas as pd
    >>> from markovtest import Panel
    >>> from markovtest.exceptions import RareLabelWarning
    >>> df = pd.DataFrame({"arm": 0, "t": range(400), "s": ["low", "high"] * 200})
    >>> df.loc[7, "s"] = "hgih"
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     _ = Panel.from_frame(df, arm="arm", time="t", state="s")
    >>> print(caught[0].message)
    state column 's': state 'hgih' is seen 1 time among 400 observed states (arm 0, t=7);
    did you mean 'high'? Every distinct label is a state of its own
    """
