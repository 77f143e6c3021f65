"""Warning classes of :mod:`markovtest`."""


class DiscretizationWarning(UserWarning):
    """Bin edges collapsed (tied quantiles) and fewer bins than asked were made."""


class SparseTableWarning(UserWarning):
    """An asymptotic chi-square test on tables that fail Cochran's rule (p-values unreliable)."""
