"""Reading tables whose keys name their units, and CSV tables whose headers do.

A :class:`Field` describes one key of a table: its base name, its quantity (None for
dimensionless values such as ``mu``, ``method``), its value type and whether it is required.
:func:`read_table` checks a TOML table against a list of fields: unknown keys (with close
matches), keys without a unit (``mass = 40`` -> give ``mass_t`` or ``mass_kg``), units of
the wrong quantity, two units for one quantity, wrong types, missing keys; and converts the
values to SI.
"""

from __future__ import annotations

import csv
import io
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import units
from ._errors import MISSING, KeyPath, ScenarioError, close_matches, format_key
from ._toml import TomlLines, decode_error_position


@dataclass(frozen=True)
class Field:
    """One key of a table.

    ``type``: ``"number"``, ``"numbers"`` (list), ``"grid"`` (list of lists), ``"int"``,
    ``"bool"``, ``"string"``, ``"strings"``, ``"table"``, ``"any"``.
    """

    name: str
    quantity: str | None = None
    type: str = "number"
    required: bool = False
    default: Any = None
    enum: tuple[str, ...] | None = None
    doc: str = ""
    #: for numbers: "positive" (> 0), "nonneg" (>= 0), "finite" or None
    sign: str | None = "finite"

    def keys(self) -> list[str]:
        if self.quantity is None:
            return [self.name]
        return units.unit_keys(self.name, self.quantity)

    def expected_keys(self) -> str:
        keys = self.keys()
        return keys[0] if len(keys) == 1 else " or ".join(keys)


class Source:
    """A file being read: its path (None for text), its TOML line index and the folder that
    relative paths in it are relative to."""

    def __init__(self, file: Path | None, text: str | None = None, base_dir: Path | None = None) -> None:
        self.file = file
        self.text = text
        self.lines = TomlLines(text) if text is not None else None
        self.base_dir = base_dir if base_dir is not None else (file.parent if file is not None else Path.cwd())

    @property
    def name(self) -> str:
        return str(self.file) if self.file is not None else "<scenario text>"

    def line(self, path: KeyPath) -> int | None:
        return self.lines.line(path) if self.lines is not None else None

    def error(
        self,
        path: KeyPath,
        value: Any = MISSING,
        expected: str | None = None,
        *,
        reason: str | None = None,
        names: Sequence[str] | None = None,
        matches: Sequence[str] | None = None,
        line: int | None = None,
    ) -> ScenarioError:
        return ScenarioError(
            self.file,
            path,
            value,
            expected,
            reason=reason,
            line=line if line is not None else self.line(path),
            names=names,
            matches=matches,
        )

    def where(self, path: KeyPath) -> str:
        """``file, line n: key`` for warnings."""
        w = self.name
        ln = self.line(path)
        if ln is not None:
            w += f", line {ln}"
        return f"{w}: {format_key(path)}"


def parse_toml(path: Path) -> tuple[dict[str, Any], Source]:
    """Read and parse a TOML file; syntax errors become :class:`ScenarioError` with the line.
    The source's ``text`` is the file's exactly (UTF-8, line ends as they are)."""
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ScenarioError(path, None, reason="the file does not exist", expected="an existing TOML file") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(path, None, reason=f"not UTF-8 text ({e.reason})", expected="a UTF-8 TOML file") from None
    except OSError as e:
        raise ScenarioError(path, None, reason=f"cannot be read ({e.strerror})", expected="a readable TOML file") from None
    return parse_toml_text(text, path), Source(path, text)


def parse_toml_text(text: str, file: Path | None) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        line, _col = decode_error_position(str(e))
        lines = text.splitlines()
        value = lines[line - 1].strip() if line is not None and 0 < line <= len(lines) else MISSING
        raise ScenarioError(
            file,
            None,
            value,
            reason=f"TOML syntax error: {e}",
            expected="valid TOML (https://toml.io)",
            line=line,
            subject=None if value is MISSING else repr(value),
        ) from None


# --------------------------------------------------------------------------- values


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, dict):
        return "a table"
    return type(v).__name__


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_sign(src: Source, path: KeyPath, raw: Any, v: float, sign: str | None) -> None:
    if sign is None:
        return
    if not math.isfinite(v):
        raise src.error(path, raw, "a finite number", reason="not finite")
    if sign == "positive" and not v > 0:
        raise src.error(path, raw, "a number > 0", reason="must be positive")
    if sign == "nonneg" and not v >= 0:
        raise src.error(path, raw, "a number >= 0", reason="must not be negative")


def convert(src: Source, path: KeyPath, raw: Any, f: Field, suffix: str | None) -> Any:
    """Check the type of ``raw`` and convert it to SI (``suffix`` None: no unit)."""

    def num(x: Any, p: KeyPath) -> float:
        if not _is_number(x):
            raise src.error(p, x, "a number", reason=f"{_type_name(x)} where a number belongs")
        v = float(x) if suffix is None else units.to_si(x, suffix)
        _check_sign(src, p, x, v, f.sign)
        return v

    t = f.type
    if t == "number":
        return num(raw, path)
    if t == "numbers":
        if not isinstance(raw, list):
            raise src.error(path, raw, "a list of numbers", reason=f"{_type_name(raw)} where a list belongs")
        return [num(x, path + (i,)) for i, x in enumerate(raw)]
    if t == "grid":
        if not isinstance(raw, list) or not all(isinstance(r, list) for r in raw):
            raise src.error(path, raw, "a list of lists of numbers (one row per velocity)", reason="not a list of lists")
        return [[num(x, path + (j, i)) for i, x in enumerate(row)] for j, row in enumerate(raw)]
    if t == "int":
        if not isinstance(raw, int) or isinstance(raw, bool):
            raise src.error(path, raw, "an integer", reason=f"{_type_name(raw)} where an integer belongs")
        if f.sign == "positive" and raw <= 0:
            raise src.error(path, raw, "an integer > 0", reason="must be positive")
        return raw
    if t == "bool":
        if not isinstance(raw, bool):
            raise src.error(path, raw, "true or false", reason=f"{_type_name(raw)} where a boolean belongs")
        return raw
    if t == "string":
        if not isinstance(raw, str):
            raise src.error(path, raw, "a string", reason=f"{_type_name(raw)} where a string belongs")
        if f.enum is not None and raw not in f.enum:
            raise src.error(path, raw, "one of " + ", ".join(repr(e) for e in f.enum), names=f.enum)
        return raw
    if t == "strings":
        if isinstance(raw, str):
            return [raw]
        if not isinstance(raw, list) or not all(isinstance(x, str) for x in raw):
            raise src.error(path, raw, "a string or a list of strings", reason="wrong type")
        return list(raw)
    if t == "table":
        if not isinstance(raw, dict):
            raise src.error(path, raw, "a table", reason=f"{_type_name(raw)} where a table belongs")
        return raw
    return raw


def read_table(
    src: Source,
    path: KeyPath,
    table: Any,
    fields: Sequence[Field],
    *,
    what: str = "table",
) -> dict[str, Any]:
    """Check ``table`` (at key ``path`` of ``src``) against ``fields`` and return
    ``{field name: SI value}`` (defaults filled in, absent optional fields None). Also
    ``"_keys"``: field name -> the key actually used (for error messages)."""
    if not isinstance(table, dict):
        raise src.error(path, table, f"a {what} (TOML table)", reason=f"{_type_name(table)} where a table belongs")
    unitless = {f.name: f for f in fields if f.quantity is None}
    dim = [f for f in fields if f.quantity is not None]
    valid_keys = [k for f in fields for k in f.keys()]
    out: dict[str, Any] = {}
    used: dict[str, str] = {}
    for key, raw in table.items():
        kp = path + (key,)
        f: Field | None = unitless.get(key)
        suffix: str | None = None
        if f is None:
            bare = next((d for d in dim if d.name == key), None)
            if bare is not None:
                raise src.error(
                    kp, raw, bare.expected_keys(),
                    reason=f"the key names no unit: give {bare.expected_keys()}",
                )
            best: tuple[Field, str] | None = None
            wrong: tuple[Field, str] | None = None
            for d in dim:
                if key.startswith(d.name + "_"):
                    sfx = key[len(d.name) + 1 :]
                    if sfx in units.QUANTITY_UNITS[d.quantity]:  # type: ignore[index]
                        if best is None or len(d.name) > len(best[0].name):
                            best = (d, sfx)
                    elif sfx in units.SUFFIX_QUANTITY and (wrong is None or len(d.name) > len(wrong[0].name)):
                        wrong = (d, sfx)
            if best is None and wrong is not None:
                d, sfx = wrong
                q = units.SUFFIX_QUANTITY[sfx]
                raise src.error(
                    kp, raw, f"{d.expected_keys()}",
                    reason=f"'{sfx}' is a {units.QUANTITY_NAMES[q]} unit, not a {units.QUANTITY_NAMES[d.quantity]} unit",  # type: ignore[index]
                )
            if best is None:
                raise src.error(
                    kp, raw, f"a known key of this {what}", reason=f"unknown key '{key}'",
                    names=valid_keys, matches=close_matches(key, valid_keys),
                )
            f, suffix = best
        if f.name in used:
            raise src.error(
                kp, raw, f"exactly one of {', '.join(f.keys())}",
                reason=f"two units for one quantity ({used[f.name]} and {key})",
            )
        used[f.name] = key
        out[f.name] = convert(src, kp, raw, f, suffix)
    for f in fields:
        if f.name not in out:
            if f.required:
                raise ScenarioError(
                    src.file, path + (f.keys()[0] if f.quantity is None else f.name,), MISSING,
                    f.expected_keys(),
                    reason=f"this {what} needs it" + (f": give {f.expected_keys()}" if f.quantity else ""),
                    line=src.line(path) if path else None,
                )
            out[f.name] = f.default
    out["_keys"] = used
    return out


def key_of(values: Mapping[str, Any], name: str) -> str:
    """The key used for field ``name`` in a :func:`read_table` result."""
    return values["_keys"].get(name, name)


# --------------------------------------------------------------------------- CSV


@dataclass
class Column:
    """One column of numbers in SI, with where each value came from (for messages)."""

    name: str  # the key or CSV header, with unit
    values: list[float]
    raw: list[Any]
    src: Source
    #: CSV: the line of each value; TOML: None (the key's line is used)
    lines: list[int] | None = None
    csv: bool = False
    path: KeyPath = ()
    rows: list[int] = field(default_factory=list)
    header_line: int | None = None

    def error(self, i: int, expected: str, reason: str | None = None) -> ScenarioError:
        if self.csv:
            return ScenarioError(
                self.src.file, self.name, self.raw[i], expected, reason=reason,
                line=self.lines[i] if self.lines else None, row=self.rows[i] if self.rows else i + 1,
            )
        return self.src.error(self.path + (i,), self.raw[i], expected, reason=reason)

    def whole_error(self, expected: str, reason: str | None = None) -> ScenarioError:
        if self.csv:
            return ScenarioError(self.src.file, self.name, MISSING, expected, reason=reason, line=self.header_line,
                                 subject=f"column '{self.name}'")
        return self.src.error(self.path, self.raw, expected, reason=reason)


@dataclass(frozen=True)
class ColumnSpec:
    name: str  # base name, e.g. "deflection"
    quantity: str | None  # None: dimensionless


def read_csv(src: Source, path: KeyPath, ref: Any, specs: Sequence[ColumnSpec]) -> tuple[dict[str, Column], Path]:
    """Read the CSV file ``ref`` (relative to ``src.base_dir``; the value of key ``path`` in
    ``src``) with exactly the columns ``specs``, each header naming its unit. Returns the
    columns by base name and the CSV file's path."""
    if not isinstance(ref, str):
        raise src.error(path, ref, "the path of a CSV file (a string)", reason="not a string")
    csv_path = (src.base_dir / ref).resolve()
    try:
        text = csv_path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise src.error(path, ref, "an existing CSV file, relative to " + str(src.base_dir), reason=f"{csv_path} does not exist") from None
    except (OSError, UnicodeDecodeError) as e:
        raise src.error(path, ref, "a readable UTF-8 CSV file", reason=f"{csv_path} cannot be read ({e})") from None
    csrc = Source(csv_path, None, csv_path.parent)
    rows: list[tuple[int, list[str]]] = []
    for no, line in enumerate(io.StringIO(text), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = next(csv.reader([line]))
        rows.append((no, [c.strip() for c in cells]))
    if not rows:
        raise ScenarioError(csv_path, None, reason="the file has no header row", expected="a header naming the columns with units, e.g. " + ",".join(_example_header(specs)))
    header_line, header = rows[0]
    data = rows[1:]
    by_base: dict[str, tuple[int, str, str | None]] = {}  # base -> (column index, header, suffix)
    valid = [k for s in specs for k in ([s.name] if s.quantity is None else units.unit_keys(s.name, s.quantity))]
    spec_by_name = {s.name: s for s in specs}
    for ci, h in enumerate(header):
        if h in spec_by_name and spec_by_name[h].quantity is None:
            base, sfx = h, None
        elif h in spec_by_name:
            s = spec_by_name[h]
            raise ScenarioError(
                csv_path, h, h, " or ".join(units.unit_keys(s.name, s.quantity)),  # type: ignore[arg-type]
                reason="the column names no unit", line=header_line, subject=f"column '{h}'",
            )
        else:
            sp = units.split_unit(h)
            if sp is None or sp[0] not in spec_by_name:
                raise ScenarioError(
                    csv_path, h, h, "the columns " + ", ".join(_example_header(specs)) + " (units as listed)",
                    reason="unknown column", line=header_line, subject=f"column '{h}'",
                    names=valid, matches=close_matches(h, valid),
                )
            base, sfx, q = sp
            s = spec_by_name[base]
            if s.quantity is None or q != s.quantity:
                exp = base if s.quantity is None else " or ".join(units.unit_keys(base, s.quantity))
                raise ScenarioError(
                    csv_path, h, h, exp,
                    reason=f"'{sfx}' is not a unit of {base}", line=header_line, subject=f"column '{h}'",
                )
        if base in by_base:
            raise ScenarioError(
                csv_path, h, h, f"one column for {base}",
                reason=f"two units for one quantity (columns {by_base[base][1]} and {h})", line=header_line,
                subject=f"column '{h}'",
            )
        by_base[base] = (ci, h, sfx)
    for s in specs:
        if s.name not in by_base:
            exp = s.name if s.quantity is None else " or ".join(units.unit_keys(s.name, s.quantity))
            raise ScenarioError(
                csv_path, s.name, ",".join(header), f"a column {exp}",
                reason=f"the column for {s.name} is missing", line=header_line, subject="header " + repr(",".join(header)),
            )
    out: dict[str, Column] = {}
    for s in specs:
        ci, h, sfx = by_base[s.name]
        values: list[float] = []
        raws: list[Any] = []
        lines: list[int] = []
        rnums: list[int] = []
        for r, (no, cells) in enumerate(data, start=1):
            if len(cells) != len(header):
                raise ScenarioError(
                    csv_path, None, ",".join(cells), f"{len(header)} cells like the header",
                    reason=f"row has {len(cells)} cells", line=no, row=r,
                )
            cell = cells[ci]
            try:
                x = float(cell)
            except ValueError:
                raise ScenarioError(csv_path, h, cell, "a number", reason="not a number", line=no, row=r) from None
            if not math.isfinite(x):
                raise ScenarioError(csv_path, h, cell, "a finite number", reason="not finite", line=no, row=r)
            values.append(x if sfx is None else units.to_si(x, sfx))
            try:
                raws.append(int(cell))
            except ValueError:
                raws.append(x)
            lines.append(no)
            rnums.append(r)
        out[s.name] = Column(h, values, raws, csrc, lines, True, (), rnums, header_line)
    return out, csv_path


def _example_header(specs: Sequence[ColumnSpec]) -> list[str]:
    return [s.name if s.quantity is None else units.unit_keys(s.name, s.quantity)[0] for s in specs]


def inline_column(src: Source, path: KeyPath, key: str, values: list[float], raw: list[Any]) -> Column:
    return Column(key, values, list(raw), src, None, False, path + (key,))


# --------------------------------------------------------------------------- curve checks


def check_grid(col: Column, *, start_zero: bool = True, min_points: int = 2) -> None:
    """Strictly increasing, at least ``min_points`` values, starting at 0 when asked."""
    if len(col.values) < min_points:
        raise col.whole_error(f"at least {min_points} points", reason=f"only {len(col.values)} given")
    if start_zero and col.values[0] != 0.0:
        raise col.error(0, "0 (the curve starts at zero)", reason="the first value must be 0")
    for i in range(1, len(col.values)):
        if not col.values[i] > col.values[i - 1]:
            raise col.error(
                i,
                f"a value above the previous one ({col.raw[i - 1]})",
                reason=f"{col.name} must increase strictly (the curve is not sorted)",
            )


def check_same_length(a: Column, b: Column) -> None:
    if len(a.values) != len(b.values):
        raise b.whole_error(f"{len(a.values)} values, one per {a.name}", reason=f"{len(b.values)} values given")


__all__ = [
    "Field",
    "Source",
    "Column",
    "ColumnSpec",
    "parse_toml",
    "parse_toml_text",
    "read_table",
    "read_csv",
    "inline_column",
    "check_grid",
    "check_same_length",
    "key_of",
    "convert",
]
