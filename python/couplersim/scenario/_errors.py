"""ScenarioError and the helpers that build clear messages."""

from __future__ import annotations

import difflib
import reprlib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ..errors import ModelError

#: Marks "the key is missing" (no value at all) in :class:`ScenarioError`.
MISSING: Any = type("Missing", (), {"__repr__": lambda self: "<missing>"})()

KeyPath = tuple[str | int, ...]

_repr = reprlib.Repr()
_repr.maxlist = 6
_repr.maxstring = 80
_repr.maxother = 80
_repr.maxdict = 4

_MAX_NAMES = 40


def close_matches(name: Any, names: Iterable[str], n: int = 3) -> list[str]:
    """Up to ``n`` names close to ``name`` (difflib), best first; case-insensitive."""
    names = list(names)
    if not isinstance(name, str) or not names:
        return []
    lower: dict[str, str] = {}
    for c in names:
        lower.setdefault(c.lower(), c)
    hits = difflib.get_close_matches(name.lower(), list(lower), n=n, cutoff=0.6)
    return [lower[h] for h in hits]


def format_key(path: Sequence[str | int] | str | None) -> str | None:
    """``("trains", 0, "cars", 2)`` -> ``"trains[0].cars[2]"``."""
    if path is None or isinstance(path, str):
        return path
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            text = str(part)
            if not text or any(c in text for c in ".[] ") :
                text = f'"{text}"'
            out += ("." if out else "") + text
    return out or None


def format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return _repr.repr(value)


class ScenarioError(ModelError):
    """Bad scenario or library input. Loading never changes a file.

    Attributes:

    * ``file`` — the file at fault (scenario, library item or CSV table; None for text)
    * ``key`` — the key (``"trains[0].cars[2]"``, ``"k_eq_kN_per_mm"``) or CSV column
    * ``line`` — 1-based line in ``file`` where known, else None
    * ``row`` — 1-based data row of a CSV table, else None
    * ``value`` — the offending value (None when the key is missing)
    * ``expected`` — what was expected
    * ``reason`` — what is wrong with it
    * ``names`` — the valid names (for unknown names and keys), ``matches`` the close ones

    A subclass of :class:`couplersim.ModelError` (``path`` is the key), so code catching
    ``ModelError`` catches it too.
    """

    def __init__(
        self,
        file: str | Path | None,
        key: Sequence[str | int] | str | None,
        value: Any = MISSING,
        expected: str | None = None,
        *,
        reason: str | None = None,
        line: int | None = None,
        row: int | None = None,
        names: Iterable[str] | None = None,
        matches: Sequence[str] | None = None,
        subject: str | None = None,
    ) -> None:
        self.subject = subject
        self.file: str | None = None if file is None else str(file)
        self.key: str | None = format_key(key)
        self.missing: bool = value is MISSING
        self.value: Any = None if value is MISSING else value
        self.expected: str | None = expected
        self.reason: str = reason or ""
        self.line: int | None = line
        self.row: int | None = row
        self.names: list[str] = sorted(set(names)) if names is not None else []
        if matches is None:
            matches = close_matches(self.value, self.names) if self.names else []
        self.matches: list[str] = list(matches)
        super().__init__(self._message())
        self.path = self.key or ""

    def _message(self) -> str:
        where = self.file if self.file is not None else "<scenario text>"
        if self.line is not None:
            where += f", line {self.line}"
        if self.row is not None:
            where += f" (data row {self.row})"
        parts = [where]
        if self.subject is not None:
            parts.append(self.subject)
        elif self.key is not None:
            if self.missing:
                parts.append(f"{self.key} is missing")
            else:
                parts.append(f"{self.key} = {format_value(self.value)}")
        text = ": ".join(parts)
        tail = []
        if self.reason:
            tail.append(self.reason)
        if self.expected and self.expected not in (self.reason or ""):
            tail.append(f"expected {self.expected}")
        if self.names:
            shown = self.names if len(self.names) <= _MAX_NAMES else self.names[:_MAX_NAMES] + ["..."]
            names = f"valid names: {', '.join(shown)}"
            if self.matches:
                names += f" (did you mean {' or '.join(repr(m) for m in self.matches)}?)"
            tail.append(names)
        if tail:
            text += ": " + "; ".join(tail)
        return text

    def __reduce__(self):  # pickling (e.g. across processes in sweeps)
        return (
            _rebuild,
            (self.file, self.key, self.missing, self.value, self.expected,
             self.reason, self.line, self.row, self.names, self.matches, self.subject),
        )


def _rebuild(file, key, missing, value, expected, reason, line, row, names, matches, subject) -> ScenarioError:  # type: ignore[no-untyped-def]
    return ScenarioError(
        file, key, MISSING if missing else value, expected,
        reason=reason, line=line, row=row, names=names, matches=matches, subject=subject,
    )


__all__ = ["ScenarioError", "MISSING", "KeyPath", "close_matches", "format_key", "format_value"]
