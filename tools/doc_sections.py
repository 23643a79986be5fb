"""A generated section of a hand-written doc: the text between two HTML-comment markers, replaced on each run."""

from __future__ import annotations

import os
from pathlib import Path


def write_section(path: Path, text: str, begin: str, end: str, title: str) -> None:
    """Put ``text`` between the markers ``begin`` and ``end`` in ``path``, keeping the text around them; the first
    time, append them under the heading ``title``. The file is replaced atomically."""
    doc = path.read_text() if path.exists() else ""
    section = f"{begin}\n{text}\n{end}"
    if begin in doc and end in doc:
        doc = doc[:doc.index(begin)] + section + doc[doc.index(end) + len(end):]
    else:
        doc = doc.rstrip("\n") + f"\n\n{title}\n\n{section}\n"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(doc)
    os.replace(tmp, path)
