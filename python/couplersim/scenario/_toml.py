"""TOML helpers: where a key sits in the text (for error messages), and a small writer for
the structures scenarios have (tables, arrays of tables, scalars, lists of numbers)."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")
_KEY_PART = r"""(?:[A-Za-z0-9_-]+|"(?:[^"\\]|\\.)*"|'[^']*')"""
_KEY_LINE = re.compile(rf"^\s*({_KEY_PART}(?:\s*\.\s*{_KEY_PART})*)\s*=")
_HEADER = re.compile(r"^\s*(\[\[|\[)\s*(.+?)\s*(\]\]|\])\s*(?:#.*)?$")
_LINE_COL = re.compile(r"\(at line (\d+), column (\d+)\)")


def split_dotted(text: str) -> list[str]:
    """``a."b.c".d`` -> ``["a", "b.c", "d"]``."""
    parts: list[str] = []
    for m in re.finditer(_KEY_PART, text):
        p = m.group(0)
        if p[0] == '"':
            p = json.loads(p)
        elif p[0] == "'":
            p = p[1:-1]
        parts.append(p)
    return parts


def _scan_value(text: str, state: dict[str, Any]) -> None:
    """Advance the bracket depth / multi-line-string state over ``text`` (the part of a line
    after ``=`` or a continuation line)."""
    i = 0
    n = len(text)
    while i < n:
        ml = state.get("ml")
        if ml:
            j = text.find(ml, i)
            if j < 0:
                return
            i = j + 3
            state["ml"] = None
            continue
        c = text[i]
        if c == "#":
            return
        if text.startswith('"""', i) or text.startswith("'''", i):
            state["ml"] = text[i : i + 3]
            i += 3
            continue
        if c == '"':
            i += 1
            while i < n and text[i] != '"':
                i += 2 if text[i] == "\\" else 1
            i += 1
            continue
        if c == "'":
            j = text.find("'", i + 1)
            i = n if j < 0 else j + 1
            continue
        if c in "[{":
            state["depth"] += 1
        elif c in "]}":
            state["depth"] -= 1
        i += 1


class TomlLines:
    """Best-effort map from key paths (``("trains", 1, "cars")``) to 1-based line numbers of
    a TOML text: table headers, arrays of tables (with their indices) and ``key =`` lines at
    the top level of each table. Keys inside inline tables are found by a text search below
    their parent key (:meth:`line`)."""

    def __init__(self, text: str) -> None:
        self.lines = text.splitlines()
        self.map: dict[tuple[Any, ...], int] = {}
        self.headers: list[int] = []  # line numbers of table headers
        arrays: dict[tuple[Any, ...], int] = {}
        current: tuple[Any, ...] = ()
        state: dict[str, Any] = {"depth": 0, "ml": None}
        for no, raw in enumerate(self.lines, start=1):
            if state["depth"] > 0 or state["ml"]:
                _scan_value(raw, state)
                if state["depth"] < 0:
                    state["depth"] = 0
                continue
            h = _HEADER.match(raw)
            if h and not _KEY_LINE.match(raw):
                is_array = h.group(1) == "[["
                parts = split_dotted(h.group(2))
                path: tuple[Any, ...] = ()
                for k, part in enumerate(parts):
                    path += (part,)
                    if k < len(parts) - 1 and path in arrays:
                        path += (arrays[path] - 1,)
                if is_array:
                    arrays[path] = arrays.get(path, 0) + 1
                    self.map.setdefault(path, no)
                    path += (arrays[path] - 1,)
                current = path
                self.map[path] = no
                self.headers.append(no)
                continue
            m = _KEY_LINE.match(raw)
            if m:
                key = current + tuple(split_dotted(m.group(1)))
                self.map.setdefault(key, no)
                _scan_value(raw[m.end() :], state)
                if state["depth"] < 0:
                    state["depth"] = 0

    def line(self, path: Sequence[Any]) -> int | None:
        """The line of ``path`` or, failing that, of its nearest known ancestor (for a key
        inside an inline table: the first ``key =`` below that ancestor's line)."""
        path = tuple(path)
        if path in self.map:
            return self.map[path]
        for cut in range(len(path) - 1, 0, -1):
            anc = path[:cut]
            if anc in self.map:
                start = self.map[anc]
                last = next((str(p) for p in reversed(path[cut:]) if isinstance(p, str)), None)
                if last is not None:
                    end = next((h for h in self.headers if h > start), len(self.lines) + 1)
                    pat = re.compile(r"(?:^|[\s{,.])[\"']?" + re.escape(last) + r"[\"']?\s*=")
                    for no in range(start, end):
                        if pat.search(self.lines[no - 1]):
                            return no
                return start
        return None


def decode_error_position(message: str) -> tuple[int | None, int | None]:
    """Line and column from a :class:`tomllib.TOMLDecodeError` message."""
    m = _LINE_COL.search(message)
    if not m:
        return None, None
    return int(m.group(1)), int(m.group(2))


# --------------------------------------------------------------------------- writer


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k, ensure_ascii=False)


def _float(v: float) -> str:
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(float(v))  # repr round-trips exactly; always has '.', 'e', 'inf' or 'nan'


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return _float(v)
    if isinstance(v, str):
        if "\n" in v and all(c in "\n\t" or ord(c) >= 0x20 for c in v) and "\x7f" not in v:
            # a multi-line basic string, as a person writes a description
            return '"""\n' + v.replace("\\", "\\\\").replace('"""', '""\\"') + '"""'
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, Mapping):  # a table inside a list of mixed items: inline
        return "{ " + ", ".join(f"{_key(str(k))} = {_value(x)}" for k, x in v.items() if x is not None) + " }"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} as a TOML value")


def _value(v: Any, indent: str = "") -> str:
    if isinstance(v, (list, tuple)):
        if not v:
            return "[]"
        if all(isinstance(x, (list, tuple)) for x in v):
            inner = indent + "    "
            rows = [inner + _value(x, inner) + "," for x in v]
            return "[\n" + "\n".join(rows) + "\n" + indent + "]"
        items = [_scalar(x) for x in v]
        one = "[" + ", ".join(items) + "]"
        if len(one) <= 100:
            return one
        inner = indent + "    "
        rows, row = [], ""
        for it in items:
            piece = it + ","
            if row and len(row) + 1 + len(piece) > 96:
                rows.append(inner + row)
                row = piece
            else:
                row = f"{row} {piece}" if row else piece
        if row:
            rows.append(inner + row)
        return "[\n" + "\n".join(rows) + "\n" + indent + "]"
    return _scalar(v)


def _is_table_array(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(isinstance(x, Mapping) for x in v)


def _emit(out: list[str], path: tuple[str, ...], table: Mapping[str, Any], array: bool) -> None:
    plain = [(k, v) for k, v in table.items() if v is not None and not isinstance(v, Mapping) and not _is_table_array(v)]
    subs = [(k, v) for k, v in table.items() if isinstance(v, Mapping) or _is_table_array(v)]
    if path and (array or plain or not subs):
        header = ".".join(_key(p) for p in path)
        if out:
            out.append("")
        out.append(f"[[{header}]]" if array else f"[{header}]")
    for k, v in plain:
        out.append(f"{_key(k)} = {_value(v)}")
    for k, v in subs:
        if isinstance(v, Mapping):
            _emit(out, path + (k,), v, False)
        else:
            for item in v:
                _emit(out, path + (k,), item, True)


def dumps_toml(doc: Mapping[str, Any], header_comment: str | None = None) -> str:
    """TOML text of ``doc``: nested dicts become tables, lists of dicts arrays of tables, None
    values are left out. Floats are written with ``repr`` so they read back exactly."""
    out: list[str] = []
    if header_comment:
        out.extend("# " + line if line else "#" for line in header_comment.splitlines())
        out.append("")
    _emit(out, (), doc, False)
    return "\n".join(out) + "\n"


__all__ = ["TomlLines", "split_dotted", "decode_error_position", "dumps_toml"]
