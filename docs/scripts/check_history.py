"""Fail when a page outside the changelog speaks of the work's history instead of the software.

    python docs/scripts/check_history.py [ROOT]

Scans the sources of the documentation (every .rst, .inc and .py under docs/, but not the built
site, the generated files or the changelog) and README.md for an issue number ("issue 10",
"issues 3 and 8", "#23") or a commit hash (7 to 40 hex digits with at least one digit and
one letter, "8a2d026"). Prints one line per hit (file:line: the text) and exits 1 if there
is any; history belongs in docs/changelog.rst and the commit log.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

PATTERNS = {
    "issue number": re.compile(r"\bissues?\s+#?\d+|(?<![\w&/])#\d+\b", re.IGNORECASE),
    "commit hash": re.compile(r"\b(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b"),
}
SKIP_DIRS = {"_build", "_generated", "generated", "auto_tutorials", "data"}
SKIP_FILES = {"changelog.rst", "check_history.py"}  # this file names examples


def sources(root: Path) -> list[Path]:
    """The files a reader reads: docs/ sources and the README."""
    docs = root / "docs"
    found = [p for p in sorted(docs.rglob("*")) if p.suffix in (".rst", ".inc", ".py")
             and p.name not in SKIP_FILES
             and not SKIP_DIRS.intersection(p.relative_to(docs).parts)]
    return [*found, root / "README.md"]


def hits(path: Path) -> list[str]:
    """``path:line: kind: text`` for every issue number or commit hash in the file."""
    out = []
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        for kind, pattern in PATTERNS.items():
            for m in pattern.finditer(line):
                out.append(f"{path}:{n}: {kind} {m.group(0)!r}: {line.strip()}")
    return out


def main(root: Path) -> int:
    found = [h for p in sources(root) for h in hits(p)]
    for h in found:
        print(h)
    if found:
        print(f"check_history: {len(found)} mention(s) of issues or commits outside "
              "docs/changelog.rst", file=sys.stderr)
        return 1
    print(f"check_history: {len(sources(root))} files, no issue number or commit hash")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[2]))
