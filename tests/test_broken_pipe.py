"""A reader that stops early (``tari ... | head``) ends the command quietly, status 141."""

import subprocess
import sys

import pytest

COMMANDS = {
    "markovtest": ["-m", "markovtest.cli", "--dataset", "heartsteps", "--threshold", "100",
                   "--max-order", "1"],
    "tari": ["-m", "policy.cli", "simulate", "--arms", "12", "--budget", "2", "--horizon", "3",
             "--runs", "1", "--train", "60", "--forecaster", "arx", "--policies", "tari",
             "--no-progress"],
}


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_a_closed_pipe_ends_the_command_quietly(name, tmp_path):
    with open(tmp_path / "err", "wb") as err:
        p = subprocess.Popen([sys.executable, *COMMANDS[name]], stdout=subprocess.PIPE,
                             stderr=err)
        p.stdout.close()                  # the reader is gone before the first line
        status = p.wait()
    text = (tmp_path / "err").read_text()
    assert status == 141, text
    assert text == ""


def test_an_open_pipe_is_read_whole():
    out = subprocess.run([sys.executable, *COMMANDS["markovtest"]], capture_output=True,
                         text=True)
    assert out.returncode == 0 and "selected order" in out.stdout
