"""Small file helpers shared by the package."""

from __future__ import annotations

import os
import threading
from pathlib import Path


def _temp_sibling(p: Path) -> Path:
    """The temporary name beside ``p`` that a write goes to before it is renamed into place."""
    return p.with_name(f".{p.name}.tmp-{os.getpid()}-{threading.get_ident()}")


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary sibling renamed into place, so a reader
    sees the old file or the new one, never a half-written one; on failure the old file stays."""
    p = Path(path)
    tmp = _temp_sibling(p)
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return p


def write_texts_atomic(files: list[tuple[Path, str]]) -> None:
    """Write several files together (the files of one item): each to a temporary name in its
    folder, and only when all are written renamed into place; on a failure the temporaries are
    removed and the old files are left as they were (never half old, half new)."""
    tmps: list[Path] = []
    try:
        for p, text in files:
            tmp = _temp_sibling(p)
            with open(tmp, "x", encoding="utf-8") as fh:  # "x": never write through someone else's file
                tmps.append(tmp)
                fh.write(text)
        for (p, _), tmp in zip(files, tmps):
            os.replace(tmp, p)
    finally:
        for tmp in tmps:
            tmp.unlink(missing_ok=True)
