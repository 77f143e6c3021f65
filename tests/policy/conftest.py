import numpy as np
import pytest


@pytest.fixture(scope="session")
def markovianbandit():
    """The markovianbandit-pkg oracle, imported so that its global np.seterr does not leak."""
    old = np.geterr()
    try:
        import markovianbandit as mb
    except ImportError:  # pragma: no cover - installed by the test extra
        pytest.skip("markovianbandit-pkg is not installed")
    finally:
        np.seterr(**old)
    return mb
