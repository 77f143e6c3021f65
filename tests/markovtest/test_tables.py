"""markovtest.tables: a Parquet file without pyarrow is an error that says what to install."""

from __future__ import annotations

import sys

import pytest

from markovtest.tables import read_blocks, read_columns, read_table


@pytest.mark.parametrize("read", [read_table, read_columns,
                                  lambda p: list(read_blocks(p, ["a"], 10))])
def test_parquet_without_pyarrow_names_the_extra(read, tmp_path, monkeypatch):
    path = tmp_path / "now.parquet"
    path.write_bytes(b"PAR1")
    monkeypatch.setitem(sys.modules, "pyarrow", None)    # import pyarrow raises ImportError
    with pytest.raises(ValueError, match=r"needs pyarrow.*pip install \"tari\[parquet\]\""):
        read(path)


def test_the_command_line_says_it_in_one_line(tmp_path, monkeypatch, capsys):
    from policy.cli import main

    path = tmp_path / "history.parquet"
    path.write_bytes(b"PAR1")
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    code = main(["fit", str(path), "--arm", "id", "--time", "week", "--state", "secs",
                 "--action", "called", "--output", str(tmp_path / "m.skops")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "tari[parquet]" in err
