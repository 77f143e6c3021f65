"""``python -m markovtest.datasets heartsteps`` prints the path of the bundled file."""

import sys

from . import heartsteps_path

if __name__ == "__main__":
    if sys.argv[1:] != ["heartsteps"]:
        sys.stderr.write("usage: python -m markovtest.datasets heartsteps\n")
        sys.exit(2)
    print(heartsteps_path())
