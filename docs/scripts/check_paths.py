"""Fail if a built page or a tracked file names an absolute folder of a machine.

Usage::

    python docs/scripts/check_paths.py docs/_build/html

Looks, in every text file of the built site and every tracked text file of the repository,
for this checkout's path, the home folder, the Python installation's prefix, and the usual
roots of user and temporary folders (home folders, an absolute ``.../site-packages``
path, a ``mkdtemp`` name, the top folder holding this checkout, an absolute path into
any checkout of this project). Prints each hit as
``file:line: text`` and exits 1 if there is one.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TEXT = {".html", ".txt", ".csv", ".json", ".js", ".md", ".rst", ".inc", ".py", ".cfg",
        ".toml", ".yml", ".yaml", ""}


def patterns() -> re.Pattern[str]:
    """One regular expression for every folder that must not appear."""
    literal = {str(ROOT), os.path.expanduser("~"), sys.prefix, sys.base_prefix}
    top = ROOT.parts[1] if len(ROOT.parts) > 2 else ""
    if top and top not in ("tmp", "private", "var"):
        literal.add(f"/{top}/")            # e.g. the workspace holding several checkouts
    literal = {p for p in literal if p not in ("", "/")}
    generic = [
        r"/home/[A-Za-z0-9_.-]+", r"/Users/[A-Za-z0-9_.-]+", r"/root/", r"[A-Za-z]:\\Users\\",
        r"/[^\s'\"`]*/site-packages", r"/private/var/", r"/var/folders/",
        re.escape(tempfile.gettempdir()) + r"/tmp[a-z0-9_]{6,}",
        # an absolute path into a checkout of this project (not a URL's path)
        r"(?<![\w.:/-])/[\w.-]+(?:/[\w.-]+)*/(?:docs|markovtest|forecast|policy|tests|"
        r"benchmarks)/",
    ]
    return re.compile("|".join([*map(re.escape, sorted(literal)), *generic]))


def text_files(folder: Path | None) -> list[Path]:
    """The built site's text files, or (``None``) the repository's tracked ones."""
    if folder is not None:
        return [p for p in folder.rglob("*") if p.is_file() and p.suffix in TEXT]
    names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split("\n")
    return [ROOT / n for n in names if n and Path(n).suffix in TEXT
            and n != "docs/scripts/check_paths.py"]


def main(site: Path) -> int:
    pat = patterns()
    hits = []
    for path in [*text_files(site), *text_files(None)]:
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except (UnicodeDecodeError, OSError):
            continue
        for i, line in enumerate(lines, 1):
            m = pat.search(line)
            if m:
                hits.append(f"{path}:{i}: ...{line[max(0, m.start() - 40): m.end() + 40]}...")
    for h in hits:
        print(h)
    print(f"check_paths: {len(hits)} machine path(s) in the built site and tracked files")
    return 1 if hits else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
