"""Helpers shared by the post-processing tests: pixel checks of figures and PNG files, and a
reader of the HTML report's tables."""

from __future__ import annotations

import io
import re
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np


def png_pixels(path_or_bytes: Path | bytes) -> np.ndarray:
    from matplotlib.image import imread

    src = io.BytesIO(path_or_bytes) if isinstance(path_or_bytes, bytes) else str(path_or_bytes)
    img = imread(src, format="png")
    if img.dtype != np.uint8:
        img = (np.clip(img, 0, 1) * 255).astype(np.uint8)
    return img[..., :3]


def figure_pixels(fig: Any) -> np.ndarray:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=60)
    return png_pixels(buf.getvalue())


def assert_not_blank(img: np.ndarray, what: str, min_ink: float = 0.03, min_colours: int = 3) -> None:
    """At least ``min_ink`` of the pixels differ from white, and at least ``min_colours``
    distinct saturated colours are present (lines/areas, not only black text and axes)."""
    ink = np.any(img < 245, axis=-1).mean()
    assert ink >= min_ink, f"{what}: only {100 * ink:.2f} % of the pixels are not background"
    q = (img // 32).reshape(-1, 3)
    sat = q[(q.max(axis=1) - q.min(axis=1)) >= 2]  # coloured, not grey
    colours = {tuple(c) for c in sat}
    assert len(colours) >= min_colours, f"{what}: only {len(colours)} colours besides greys"


class _Tables(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, list[list[str]]] = {}
        self._id: str | None = None
        self._row: list[str] | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "table":
            self._id = a.get("id") or f"table{len(self.tables)}"
            self.tables[self._id] = []
        elif tag == "tr" and self._id is not None:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None and self._id is not None:
            self.tables[self._id].append(self._row)
            self._row = None
        elif tag == "table":
            self._id = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


def html_tables(text: str) -> dict[str, list[list[str]]]:
    """Tables of an HTML page by id: header row first, cell texts."""
    p = _Tables()
    p.feed(text)
    return p.tables


def external_references(text: str) -> list[str]:
    """Anything in an HTML page that would fetch from outside it."""
    bad = re.findall(r"https?://[^\s\"'<>]*", text)
    bad += re.findall(r"<script[^>]*\bsrc=", text, flags=re.I)
    bad += re.findall(r"<link\b[^>]*>", text, flags=re.I)
    bad += [m for m in re.findall(r"\b(?:src|href)\s*=\s*\"([^\"]*)\"", text, flags=re.I) if not m.startswith(("data:", "#"))]
    bad += re.findall(r"@import|url\((?!\s*['\"]?data:)", text, flags=re.I)
    return bad
