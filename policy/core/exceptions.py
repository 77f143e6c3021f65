"""Warning classes of :mod:`policy`."""


class NonIndexableWarning(UserWarning):
    """Some arms are not indexable: their Whittle 'indices' do not define the Whittle policy."""
