"""Warning classes of :mod:`markovtest`."""


class DiscretizationWarning(UserWarning):
    """Bin edges collapsed (tied quantiles) and fewer bins than asked were made."""
