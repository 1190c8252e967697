"""Generated blocks of the docs: text between ``<!-- BEGIN name -->`` and
``<!-- END name -->`` markers, replaced by the doc scripts (``vecto_validation.py``,
``energy_doc.py``)."""

from __future__ import annotations

import re
from pathlib import Path


def write_blocks(doc: Path, blocks: dict[str, str]) -> None:
    """Replace each named block of ``doc`` by its new body; a missing block is an error."""
    text = doc.read_text(encoding="utf-8")
    for name, body in blocks.items():
        pat = re.compile(rf"(<!-- BEGIN {name} -->\n)(?:.*?\n)?(<!-- END {name} -->)", re.S)
        if not pat.search(text):
            raise SystemExit(f"{doc}: no <!-- BEGIN {name} --> ... <!-- END {name} --> block")
        text = pat.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)
    doc.write_text(text, encoding="utf-8")
