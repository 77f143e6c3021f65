"""The command lines import only what every run needs: statsmodels (about a second to
import) is imported by the functions that fit with it, not by ``import policy.cli``."""

import subprocess
import sys

import pytest

HEAVY = ("statsmodels",)


@pytest.mark.parametrize("module", ["policy.cli", "markovtest.cli", "policy", "markovtest",
                                    "forecast"])
def test_importing_a_command_line_leaves_statsmodels_unimported(module):
    code = (f"import sys, {module}; "
            "print(sorted({m.split('.')[0] for m in sys.modules}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    loaded = set(eval(out))   # a printed list of module names
    assert "numpy" in loaded                  # the check sees what was imported
    assert not loaded & set(HEAVY), f"{module} imports {sorted(loaded & set(HEAVY))}"


def test_the_lazy_import_still_fits():
    # the covariate test imports statsmodels when it runs
    code = ("import sys, numpy as np; from markovtest import covariate_order_test; "
            "x = [[0, 1, 1, 0, 1, 0, 0, 1, 1, 0], [1, 1, 0, 0, 1, 0, 1, 1, 0, 1], "
            "[0, 0, 1, 1, 0, 1, 1, 0, 0, 1]]; "
            "r = covariate_order_test(x, order=0); "
            "print('statsmodels' in sys.modules, np.isfinite(r.statistic))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["True", "True"]
