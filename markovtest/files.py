"""The one way every command writes a file: complete or not at all, with the usual mode.

Each output is written to a temporary file beside it, then moved onto its name
(``os.replace``, atomic on one file system), so a failure leaves no partial file and an
older file of that name intact. Files are created with mode ``0o666`` less the user's
umask (``0644`` under the usual umask), as ``open`` would; ``tempfile.mkstemp`` would give
``0600``. A missing output folder is a ``ValueError`` naming it, in one line.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_write", "check_output", "write_file"]


def check_output(*paths: str | os.PathLike[str]) -> None:
    """Raise a one-line ``ValueError`` if an output's folder is missing or it is a folder.

    Commands call it before any work, so a typo in ``--output`` costs nothing;
    :func:`atomic_write` checks again.

    Examples
    --------
    >>> from markovtest.files import check_output
    >>> check_output("nodir/m.skops")
    Traceback (most recent call last):
    ...
    ValueError: output folder 'nodir' does not exist (for 'nodir/m.skops')
    """
    for p in paths:
        _check_target(Path(p))


def _check_target(path: Path) -> None:
    folder = path.parent
    if not folder.is_dir():
        raise ValueError(f"output folder {str(folder)!r} does not exist (for {str(path)!r})")
    if path.is_dir():
        raise ValueError(f"output {str(path)!r} is a folder; give a file name")


@contextmanager
def atomic_write(*paths: str | os.PathLike[str]) -> Iterator[list[Path]]:
    """Temporary files beside ``paths``, moved onto them only if the block succeeds.

    Parameters
    ----------
    *paths : str or path-like
        The files to write; their folders must exist.

    Yields
    ------
    list of pathlib.Path
        One temporary file per path (same folder, same suffix, already created empty
        with the umask's mode), to be written by the block.

    Raises
    ------
    ValueError
        If an output folder does not exist or an output is a folder.

    Examples
    --------
    >>> import os, tempfile
    >>> from markovtest.files import atomic_write
    >>> folder = tempfile.mkdtemp()
    >>> with atomic_write(os.path.join(folder, "a.txt")) as (tmp,):
    ...     _ = tmp.write_text("done\\n")
    >>> os.listdir(folder)
    ['a.txt']
    >>> with atomic_write(os.path.join("no-such-folder", "a.txt")) as (tmp,):
    ...     pass
    Traceback (most recent call last):
    ...
    ValueError: output folder 'no-such-folder' does not exist (for 'no-such-folder/a.txt')
    """
    outs = [Path(p) for p in paths]
    check_output(*outs)
    tmps: list[Path] = []
    try:
        for out in outs:
            tmp = out.with_name(f".{out.stem}.{secrets.token_hex(4)}.tmp{out.suffix}")
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            tmps.append(tmp)
        yield list(tmps)
        for tmp, out in zip(tmps, outs, strict=True):
            os.replace(tmp, out)
    finally:
        for tmp in tmps:
            if tmp.exists():
                tmp.unlink()


def write_file(path: str | os.PathLike[str], write: Callable[[Path], object]) -> Path:
    """Write one file atomically: ``write(tmp)`` fills a temporary file moved onto ``path``.

    Parameters
    ----------
    path : str or path-like
    write : callable
        Called with the temporary file's path.

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import os, stat, tempfile
    >>> from markovtest.files import write_file
    >>> out = write_file(os.path.join(tempfile.mkdtemp(), "b.csv"),
    ...                  lambda tmp: tmp.write_text("x\\n1\\n"))
    >>> out.read_text().split()
    ['x', '1']
    """
    with atomic_write(path) as (tmp,):
        write(tmp)
    return Path(path)
