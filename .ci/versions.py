"""Print the versions of the core dependencies a CI step ran on: ``python .ci/versions.py WHAT``."""

import sys

import numba
import numpy
import pandas
import scipy
import sklearn

print(f"CI: {sys.argv[1]} ran on numpy {numpy.__version__} pandas {pandas.__version__} "
      f"scipy {scipy.__version__} scikit-learn {sklearn.__version__} numba {numba.__version__}")
