"""Print the requirements setup.cfg declares, one a line: the core ones and those of the extras
named (``python .ci/requirements.py test bench``), so that a CI step can install a venv's
dependencies before the project itself is built (``pip install -r``), from the one list."""

import configparser
import sys
from pathlib import Path

cfg = configparser.ConfigParser()
cfg.read(Path(__file__).parents[1] / "setup.cfg")
extras = cfg["options.extras_require"]
unknown = [e for e in sys.argv[1:] if e not in extras]
if unknown:
    sys.exit(f"requirements.py: no extra {', '.join(unknown)} in setup.cfg")
lines = cfg["options"]["install_requires"].split("\n")
for extra in sys.argv[1:]:
    lines += extras[extra].split("\n")
print("\n".join(dict.fromkeys(line.strip() for line in lines if line.strip())))
