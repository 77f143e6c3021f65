"""The one table reader: CSV files, Parquet files and directories of Parquet files.

Every command reads its input here, whole (:func:`read_table`), by column names only
(:func:`read_columns`), block by block (:func:`read_blocks`) or as a Dask dataframe
(:func:`read_dask`), with one wording for what cannot be read.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pandas as pd

__all__ = ["read_blocks", "read_columns", "read_dask", "read_table"]

_READ_ERRORS = (UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError, OSError,
                ValueError, ImportError)


def is_parquet(path: str) -> bool:
    """Whether ``path`` is read as Parquet (a ``.parquet``/``.pq`` file or a directory)."""
    return os.path.isdir(path) or path.lower().endswith((".parquet", ".pq"))


def _cannot_read(path: str, exc: BaseException) -> ValueError:
    if isinstance(exc, UnicodeDecodeError):
        return ValueError(f"file {path!r} is not UTF-8 text: {exc.reason}")
    if isinstance(exc, pd.errors.EmptyDataError):
        return ValueError(f"file {path!r} is empty")
    msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return ValueError(f"cannot read {path!r} as a table: {msg}")


def _existing(source: str | os.PathLike[str]) -> str:
    path = os.fspath(source)
    if not os.path.exists(path):
        raise ValueError(f"file {path!r} does not exist")
    if is_parquet(path):
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise ValueError(f"reading the Parquet file {path!r} needs pyarrow, which the "
                             "parquet extra installs: pip install \"tari[parquet]\" (or pip "
                             "install pyarrow)") from None
    return path


def _one_column_check(path: str, columns: Any) -> None:
    first = str(columns[0]) if len(columns) else ""
    if len(columns) == 1 and first.count(";") + first.count("\t") > 0:
        raise ValueError(f"file {path!r} has a single column {first!r}: is it comma-separated?")


def read_table(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a CSV or Parquet file, with a clear error for what cannot be read.

    Parameters
    ----------
    path : str or path-like
        ``.parquet``/``.pq`` files and directories of Parquet files are read with
        pyarrow; anything else as CSV.

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ValueError
        If the file does not exist, is empty, or is not a table.

    Examples
    --------
    >>> from markovtest.tables import read_table
    >>> from markovtest.datasets import heartsteps_path
    >>> read_table(heartsteps_path()).shape
    (8274, 7)
    """
    path = _existing(path)
    try:
        if is_parquet(path):
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(path, low_memory=False)   # one dtype a column: no DtypeWarning
    except _READ_ERRORS as exc:
        raise _cannot_read(path, exc) from None
    _one_column_check(path, df.columns)
    return df


def read_columns(path: str | os.PathLike[str]) -> list[str]:
    """The column names of a table, read without its rows.

    Examples
    --------
    >>> from markovtest.datasets import heartsteps_path
    >>> from markovtest.tables import read_columns
    >>> read_columns(heartsteps_path())[:3]
    ['user.index', 'decision.index', 'sugg.decision.slot']
    """
    path = _existing(path)
    try:
        if is_parquet(path):
            import pyarrow.dataset as ds

            names = ds.dataset(path, format="parquet").schema.names
            return [c for c in names if not c.startswith("__index_level_")]
        head = pd.read_csv(path, nrows=0)
    except _READ_ERRORS as exc:
        raise _cannot_read(path, exc) from None
    _one_column_check(path, head.columns)
    return [str(c) for c in head.columns]


def read_blocks(source: str | os.PathLike[str], columns: list[str], block_rows: int,
                dtype: dict[str, Any] | None = None) -> Iterator[pd.DataFrame]:
    """The rows of a CSV file, a Parquet file or a directory of Parquet files, in blocks.

    Parameters
    ----------
    source : str or path-like
    columns : list of str
        Columns to read (checked to exist first).
    block_rows : int
        At most this many rows per block: CSV chunks, Parquet batches (within and across
        files, in the order of the files' names).
    dtype : dict, optional
        CSV column types, so that every chunk reads a column alike.

    Yields
    ------
    pandas.DataFrame
        Each block with a default index.

    Raises
    ------
    ValueError
        If the file does not exist, cannot be read, or is empty.

    Examples
    --------
    >>> import os, tempfile
    >>> import pandas as pd
    >>> from markovtest.tables import read_blocks
    >>> path = os.path.join(tempfile.mkdtemp(), "x.csv")
    >>> pd.DataFrame({"a": range(5), "b": range(5)}).to_csv(path, index=False)
    >>> [len(b) for b in read_blocks(path, ["a"], 2)]
    [2, 2, 1]
    """
    path = _existing(source)
    try:
        if is_parquet(path):
            import pyarrow.dataset as ds
            import pyarrow.parquet as pq

            for name in sorted(ds.dataset(path, format="parquet").files):
                for batch in pq.ParquetFile(name).iter_batches(batch_size=block_rows,
                                                               columns=columns):
                    yield batch.to_pandas()
        else:
            with pd.read_csv(path, usecols=columns, chunksize=block_rows, dtype=dtype,
                             low_memory=False) as it:   # one dtype a column: no DtypeWarning
                yield from it
    except _READ_ERRORS as exc:
        raise _cannot_read(path, exc) from None


def read_dask(source: str | os.PathLike[str]) -> Any:
    """A table as a lazy Dask dataframe (CSV in 64 MB blocks; Parquet by file).

    Requires the ``dask`` extra. Errors read as :func:`read_table`'s.

    Examples
    --------
    >>> from markovtest.datasets import heartsteps_path
    >>> from markovtest.tables import read_dask
    >>> read_dask(heartsteps_path()).npartitions  # doctest: +SKIP
    1
    """
    import dask.dataframe as dd

    path = _existing(source)
    try:
        if is_parquet(path):
            return dd.read_parquet(path)
        return dd.read_csv(path, blocksize="64MB", assume_missing=False)
    except Exception as exc:  # dask raises pyarrow, OS and parser errors
        raise _cannot_read(path, exc) from None
