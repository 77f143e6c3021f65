"""Check every internal link of the built HTML site: the target file exists and so does its anchor.

    python docs/scripts/check_links.py docs/_build/html

Sphinx's linkcheck builder leaves in-page anchors unchecked; this reads the built pages.
Exits 1 listing the broken links.
"""

from __future__ import annotations

import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        for key in ("id", "name"):
            if a.get(key):
                self.ids.add(str(a[key]))
        for key in ("href", "src"):
            if a.get(key) and not (tag == "link" and key == "href" and "stylesheet" not in
                                   str(a.get("rel", ""))):
                self.links.append(str(a[key]))


def main(root: Path) -> int:
    pages = {}
    for f in root.rglob("*.html"):
        if "_static" in f.relative_to(root).parts:   # theme templates, not pages
            continue
        p = _Page()
        p.feed(f.read_text(encoding="utf-8"))
        pages[f.resolve()] = p
    broken, checked = [], 0
    for f, page in pages.items():
        for link in page.links:
            u = urlsplit(link)
            if u.scheme or u.netloc or link.startswith(("mailto:", "javascript:", "data:")):
                continue
            target = (f.parent / unquote(u.path)).resolve() if u.path else f
            checked += 1
            if not target.exists():
                broken.append(f"{f.relative_to(root.resolve())}: {link} (no file)")
            elif u.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else set()
                if unquote(u.fragment) not in ids:
                    broken.append(f"{f.relative_to(root.resolve())}: {link} (no anchor)")
    for b in broken:
        print(b)
    print(f"{checked} internal links in {len(pages)} pages, {len(broken)} broken")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/_build/html")))
