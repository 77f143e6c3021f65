"""Files every command writes: complete or absent, mode 0666 less the umask, one-line errors."""

import os
import stat

import pandas as pd
import pytest

from markovtest.cli import main as markovtest_main
from markovtest.files import atomic_write
from policy.cli import main

from .programme import COLS, history_frame


@pytest.fixture
def umask():
    """Set a umask for the test (restored after)."""
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


def mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture(scope="module")
def history(tmp_path_factory):
    d = tmp_path_factory.mktemp("out")
    history_frame(n_arms=20, n_steps=10).to_csv(d / "h.csv", index=False)
    return d / "h.csv"


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002], ids=oct)
def test_every_command_writes_0666_less_the_umask(history, tmp_path, capsys, umask, mask):
    umask(mask)
    want = 0o666 & ~mask
    mt = [str(history), "--arm", "id", "--time", "week", "--state", "secs", "--action",
          "called", "--threshold", "60", "--max-order", "1"]
    assert markovtest_main([*mt, "--output", str(tmp_path / "o.txt"),
                            "--plot", str(tmp_path / "p.png")]) == 0
    assert main(["fit", str(history), *COLS, "--threshold", "30", "--history", "3",
                 "--output", str(tmp_path / "m.skops")]) == 0
    assert main(["rank", str(history), "--model", str(tmp_path / "m.skops"), "--budget", "2",
                 "--horizon", "4", "--output", str(tmp_path / "calls.csv")]) == 0
    assert main(["evaluate", str(history), *COLS, "--threshold", "30", "--budget", "2",
                 "--history", "3", "--runs", "1", "--horizon", "4", "--test-fraction", "0.5",
                 "--critical-first", "2", "--critical-last", "2",
                 "--policies", "tari,control", "--no-progress",
                 "--output-dir", str(tmp_path / "ev")]) == 0
    assert main(["simulate", "--arms", "8", "--budget", "1", "--horizon", "3", "--runs", "2",
                 "--train", "60", "--policies", "tari,control", "--no-progress",
                 "--output-dir", str(tmp_path / "sim")]) == 0
    capsys.readouterr()
    files = sorted(p for p in tmp_path.rglob("*") if p.is_file())
    assert len(files) == 2 + 1 + 2 + 8 + 4, files
    assert {p.name: oct(mode(p)) for p in files} == {p.name: oct(want) for p in files}
    assert not [p for p in files if p.name.startswith(".")]      # no temporary file left


@pytest.mark.parametrize("argv", [
    ["fit", "{h}", *COLS, "--output", "nodir/m.skops"],
    ["rank", "{h}", "--model", "{h}", "--budget", "2", "--output", "nodir/calls.csv"],
    ["markovtest", "{h}", "--arm", "id", "--time", "week", "--state", "secs", "--threshold",
     "60", "--output", "nodir/o.txt"],
    ["markovtest", "{h}", "--arm", "id", "--time", "week", "--state", "secs", "--threshold",
     "60", "--plot", "nodir/p.png"],
])
def test_output_in_a_missing_folder_is_one_line(history, argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cli = markovtest_main if argv[0] == "markovtest" else main
    code = cli([a.format(h=history) for a in argv[argv[0] == "markovtest":]])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1
    assert "output folder 'nodir' does not exist" in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("suffix", "magic"), [(".png", b"\x89PNG"), (".pdf", b"%PDF"),
                                               (".svg", b"<?xml")])
def test_plot_format_follows_the_suffix(history, tmp_path, capsys, suffix, magic):
    mt = [str(history), "--arm", "id", "--time", "week", "--state", "secs", "--action",
          "called", "--threshold", "60", "--max-order", "1"]
    out = tmp_path / f"p{suffix}"
    assert markovtest_main([*mt, "--plot", str(out)]) == 0
    assert out.read_bytes().startswith(magic)
    capsys.readouterr()
    code = markovtest_main([*mt, "--plot", str(tmp_path / "p.txt")])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and ".png, .pdf or .svg" in err
    assert not (tmp_path / "p.txt").exists()


def test_simulate_lists_every_file_it_writes(tmp_path, capsys):
    assert main(["simulate", "--arms", "8", "--budget", "1", "--horizon", "3", "--runs", "2",
                 "--train", "60", "--policies", "tari,control", "--no-progress",
                 "--output-dir", str(tmp_path / "sim") + "/"]) == 0
    out, _ = capsys.readouterr()
    line = out.strip().splitlines()[-1]
    assert line == f"written: {tmp_path / 'sim'}/ (engagement.csv, engagement.png, " \
                   "improvement.csv, difference.csv)"
    assert sorted(p.name for p in (tmp_path / "sim").iterdir()) == [
        "difference.csv", "engagement.csv", "engagement.png", "improvement.csv"]


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    old = tmp_path / "a.csv"
    old.write_text("old\n")
    with pytest.raises(RuntimeError), atomic_write(old, tmp_path / "b.csv") as (ta, tb):
        ta.write_text("new\n")
        raise RuntimeError("disk full")
    assert old.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    with atomic_write(old, tmp_path / "b.csv") as (ta, tb):
        pd.DataFrame({"x": [1]}).to_csv(ta, index=False)
        tb.write_text("b\n")
    assert old.read_text() == "x\n1\n" and (tmp_path / "b.csv").read_text() == "b\n"
    with pytest.raises(ValueError, match="is a folder"), atomic_write(tmp_path):
        pass
