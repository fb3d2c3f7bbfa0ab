"""Rig test records: reading and checking them.

A record is one rig test — a test mass towed into the fixed rig wall through the component —
as a CSV time series with units in the headers, and the test's facts as ``# key = value``
comment lines (TOML) above the header::

    # couplersim rig record
    # mass_t = 20.5
    # impact_speed_kmh = 7.0
    # component = "rubber_buffer"
    # force_sensor = "load cell at the rig wall, 2 kHz"
    time_s,force_kN,displacement_mm,speed_kmh
    -0.0200,0.41,0.012,7.01
    ...

The columns are ``time``, ``force``, ``displacement`` and (optional) ``speed``, each naming
its unit as in the scenario format (``time_s``/``time_ms``, ``force_kN``/``force_N``,
``displacement_mm``/``displacement_m``, ``speed_kmh``/``speed_mps``); the header is read by
the scenario format's own CSV reader. Sign convention: force positive in compression,
displacement positive in compression (the stroke of the component), speed positive towards
the wall. A sensor mounted the other way round is declared with ``force_sign = -1`` (and
``displacement_sign``, ``speed_sign``), never guessed. The format is docs/fitting.md.

Bad records raise :class:`couplersim.scenario.ScenarioError` naming the file, the column,
the data row and the value, and what was expected.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..scenario._errors import MISSING, ScenarioError
from ..scenario._fields import ColumnSpec, Field, Source, parse_toml_text, read_csv, read_table
from . import signal

#: header keys of a record (the ``# key = value`` lines)
RECORD_FIELDS: list[Field] = [
    Field("mass", "mass", required=True, sign="positive", doc="test mass"),
    Field("impact_speed", "speed", required=True, sign="positive", doc="speed of the test mass at impact"),
    Field("component", None, "string", doc="what was tested (free text, e.g. rubber_buffer)"),
    Field("kind", None, "string", doc="the tested component's kind (rubber_buffer, hydraulic_buffer, deformation_tube, car_body, "
          "or assembly for several in series); couplersim fit refuses records of another kind"),
    Field("test", None, "string", doc="test id"),
    Field("date", None, "string"),
    Field("rig", None, "string"),
    Field("force_sensor", None, "string"),
    Field("displacement_sensor", None, "string"),
    Field("speed_sensor", None, "string"),
    Field("notes", None, "any"),
    Field("force_sign", None, "int", doc="+1 (default) or -1: the load cell reads tension positive"),
    Field("displacement_sign", None, "int", doc="+1 (default) or -1"),
    Field("speed_sign", None, "int", doc="+1 (default) or -1"),
    Field("synthetic", None, "any", doc="generator settings of a synthetic record"),
]

_META = re.compile(r"^#\s*([A-Za-z_][A-Za-z0-9_]*)\s*=(.*)$")
_COLUMNS = ("time", "force", "displacement", "speed")
_QUANTITY = {"time": "time", "force": "force", "displacement": "length", "speed": "speed"}

#: a step longer than this many times the median sampling interval is a gap
GAP_FACTOR = 3.0
#: fewest samples a record must have
MIN_SAMPLES = 50
#: the largest share by which the work of the force up to the largest stroke may differ from
#: the test mass's kinetic energy (the shipped records: 1.1 % at most)
ENERGY_TOLERANCE = 0.30


@dataclass
class RigRecord:
    """One rig test, in SI units: ``time`` (s), ``force`` (N), ``displacement`` (m) and
    ``speed`` (m/s, or None when not measured), the test ``mass`` (kg) and ``impact_speed``
    (m/s). ``meta`` holds the other header keys, ``warnings`` what the reader noticed but
    accepted."""

    file: Path | None
    time: np.ndarray
    force: np.ndarray
    displacement: np.ndarray
    speed: np.ndarray | None
    mass: float
    impact_speed: float
    meta: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    #: the header of each column as written (with unit)
    headers: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.file.stem if self.file is not None else str(self.meta.get("test", "record"))

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.time)))

    @property
    def sample_rate(self) -> float:
        return 1.0 / self.dt

    @property
    def kinetic_energy(self) -> float:
        return 0.5 * self.mass * self.impact_speed**2

    def __repr__(self) -> str:
        return (f"RigRecord({self.name!r}: {self.mass / 1e3:g} t at {self.impact_speed * 3.6:.3g} km/h, "
                f"{len(self.time)} samples at {self.sample_rate:.0f} Hz)")


def _header_meta(path: Path, text: str) -> tuple[dict[str, Any], Source, dict[str, int]]:
    """The ``# key = value`` lines before the CSV header, parsed as TOML."""
    toml_lines: list[str] = []
    where: dict[str, int] = {}
    for no, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if not s.startswith("#"):
            break  # the header row: metadata only above it
        m = _META.match(s)
        if m:
            toml_lines.append(f"{m.group(1)} ={m.group(2)}")
            where[m.group(1)] = no
    doc = parse_toml_text("\n".join(toml_lines), path) if toml_lines else {}
    return doc, Source(path, None, path.parent), where


def read_record(path: str | os.PathLike[str]) -> RigRecord:
    """Read and check a rig record (CSV with ``# key = value`` header lines); see the module
    docstring and docs/fitting.md. Raises :class:`ScenarioError` for a bad record."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ScenarioError(p, None, reason="the record does not exist", expected="an existing CSV rig record") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(p, None, reason=f"cannot be read ({e})", expected="a readable UTF-8 CSV file") from None

    doc, src, lines = _header_meta(p, text)
    try:
        vals = read_table(src, (), doc, RECORD_FIELDS, what="record header")
    except ScenarioError as e:
        # the header keys live on comment lines: say which one
        key = (e.key or "").split(".")[0].split("[")[0]
        raise ScenarioError(
            p, e.key, MISSING if e.missing else e.value, e.expected, reason=(e.reason or "") + (" (header lines '# key = value' above the CSV header)" if e.missing else ""),
            line=lines.get(key), names=e.names or None, matches=e.matches or None,
        ) from None
    signs: dict[str, int] = {}
    for c in ("force", "displacement", "speed"):
        s = vals.get(f"{c}_sign")
        if s is None:
            s = 1
        if s not in (1, -1):
            raise ScenarioError(p, f"{c}_sign", s, "1 or -1", reason="a sign is +1 or -1", line=lines.get(f"{c}_sign"))
        signs[c] = s

    # the CSV header decides whether there is a speed column; the columns are then read by the
    # scenario format's reader (units, unknown and missing columns, numbers)
    header = None
    for line in text.splitlines():
        s = line.strip()
        if s and not s.startswith("#"):
            header = [h.strip() for h in s.split(",")]
            break
    has_speed = header is not None and any(h == "speed" or h.startswith("speed_") for h in header)
    specs = [ColumnSpec(c, _QUANTITY[c]) for c in _COLUMNS if c != "speed" or has_speed]
    cols, _ = read_csv(Source(None, None, p.parent), ("csv",), p.name, specs)
    t = np.asarray(cols["time"].values, dtype=float)
    f = signs["force"] * np.asarray(cols["force"].values, dtype=float)
    x = signs["displacement"] * np.asarray(cols["displacement"].values, dtype=float)
    v = signs["speed"] * np.asarray(cols["speed"].values, dtype=float) if has_speed else None
    tc = cols["time"]

    n = len(t)
    if n < MIN_SAMPLES:
        raise ScenarioError(p, tc.name, MISSING, f"at least {MIN_SAMPLES} samples", reason=f"only {n} data rows",
                            subject=f"column '{tc.name}'")
    dt = np.diff(t)
    bad = np.nonzero(dt <= 0)[0]
    if len(bad):
        i = int(bad[0]) + 1
        raise tc.error(i, f"a time after the previous row's {tc.raw[i - 1]}",
                       reason="time must increase strictly (the record is not in time order, or a row is repeated)")
    med = float(np.median(dt))
    gaps = np.nonzero(dt > GAP_FACTOR * med)[0]
    if len(gaps):
        i = int(gaps[0]) + 1
        raise tc.error(
            i, f"samples every {med * 1e3:.4g} ms (the median interval)",
            reason=f"a gap of {dt[i - 1] * 1e3:.4g} ms after the previous row ({tc.raw[i - 1]}): samples are missing; "
            "a record must be sampled without gaps",
        )
    jitter = float(np.max(np.abs(dt - med)) / med)
    warnings: list[str] = []
    if jitter > 0.1:
        warnings.append(f"{p}: sampling interval varies by up to {100 * jitter:.0f} % of {med * 1e3:.4g} ms")

    # sign conventions: compression positive, judged on each signal less its pre-impact reading
    # (a sensor not zeroed may read anything at rest)
    fb, xb, i_imp = _pre_impact(f, x, 1.0 / med)
    fz, xz = f - fb, x - xb
    at_rest = "" if fb == 0.0 and xb == 0.0 else " relative to its reading before the impact"
    fc = cols["force"]
    fmax, fmin = float(fz.max()), float(fz.min())
    if abs(fmin) > abs(fmax):
        i = int(np.argmin(fz))
        raise fc.error(
            i, "compression positive (the largest force of an impact test is compressive)",
            reason=f"the force is mostly negative{at_rest} (down to {fmin / 1e3:.4g} kN, up to only {fmax / 1e3:.4g} kN): "
            + ("the load cell is declared reversed ('# force_sign = -1'): is it?" if signs["force"] < 0 else
               "the load cell reads compression negative; if so, declare it with '# force_sign = -1'"),
        )
    xc = cols["displacement"]
    xmax, xmin = float(xz.max()), float(xz.min())
    if abs(xmin) > abs(xmax):
        i = int(np.argmin(xz))
        raise xc.error(
            i, "compression (stroke) positive",
            reason=f"the displacement is mostly negative{at_rest} (down to {xmin * 1e3:.4g} mm, up to only {xmax * 1e3:.4g} mm): "
            + ("the sensor is declared reversed ('# displacement_sign = -1'): is it?" if signs["displacement"] < 0 else
               "declare a reversed sensor with '# displacement_sign = -1'"),
        )
    # the energy balance: up to the largest stroke the component has taken the test mass's
    # kinetic energy (the shipped records: within 1.1 %). A wrong unit in a header (force_N over
    # kN values, displacement_m over mm) or a wrong mass or speed is off by orders of magnitude
    i_max = i_imp + int(np.argmax(xz[i_imp:]))
    work = signal.work(xz[i_imp:i_max + 1], fz[i_imp:i_max + 1])
    ke = 0.5 * float(vals["mass"]) * float(vals["impact_speed"]) ** 2
    if not abs(work - ke) <= ENERGY_TOLERANCE * ke:
        what = ("below zero: the force and the displacement have opposite signs (a sensor's sign?)" if work < 0 else
                f"{work / ke:.4g} x the kinetic energy {ke:.4g} J: a wrong unit in a column header ({fc.name}, {xc.name}) or in the "
                "mass or impact speed header line" + (", or the record ends before the test mass stops" if work < ke else ""))
        raise ScenarioError(
            p, "energy", f"{work:.4g} J", f"within {100 * ENERGY_TOLERANCE:g} % of the test mass's kinetic energy "
            f"1/2 m v^2 = {ke:.4g} J (mass {float(vals['mass']):.6g} kg at {float(vals['impact_speed']):.4g} m/s)",
            reason=f"the work of the force up to the largest stroke ({xmax * 1e3:.4g} mm), the integral of F dx, is {work:.4g} J, {what}",
            subject="the energy balance",
        )
    if v is not None:
        vc = cols["speed"]
        head = v[: max(3, n // 20)]
        v_head = float(np.median(head))
        if v_head < 0:
            raise vc.error(0, "speed positive towards the wall",
                           reason=f"the test mass approaches at {v_head * 3.6:.3g} km/h: declare '# speed_sign = -1'")
        v0 = float(vals["impact_speed"])
        vmax = float(np.max(v))
        if abs(vmax - v0) > 0.1 * v0:
            warnings.append(f"{p}: the speed channel peaks at {vmax * 3.6:.3g} km/h, the header says "
                            f"impact_speed {v0 * 3.6:.3g} km/h")
    meta = {k: vals[k] for k in ("component", "kind", "test", "date", "rig", "force_sensor", "displacement_sensor",
                                 "speed_sensor", "notes", "synthetic") if vals.get(k) is not None}
    headers = {c: cols[c].name for c in cols}
    return RigRecord(p, t, f, x, v, float(vals["mass"]), float(vals["impact_speed"]), meta, warnings, headers)


def _pre_impact(f: np.ndarray, x: np.ndarray, fs: float) -> tuple[float, float, int]:
    """The readings of force and displacement at rest (their means before the impact, less the
    2 ms margin of the zero offsets) and the impact sample; zero readings when the record does
    not start before the impact (it is taken as zeroed). The impact is found on the size of the
    force's change, so a reversed load cell finds it too."""
    i_imp = signal.impact_index(np.abs(f - float(np.median(f[:signal.BASELINE_SAMPLES]))))
    pre = signal.pre_impact_samples(i_imp, fs)
    if pre < signal.BASELINE_SAMPLES:
        return 0.0, 0.0, i_imp
    return float(np.mean(f[:pre])), float(np.mean(x[:pre])), i_imp


def record_files(path: str | os.PathLike[str]) -> list[Path]:
    """The record files ``path`` stands for: itself, or a folder's ``*.csv`` files (sorted)."""
    p = Path(path)
    return sorted(p.glob("*.csv")) if p.is_dir() else [p]


def read_records(paths: list[str | os.PathLike[str]] | tuple[Any, ...]) -> list[RigRecord]:
    """:func:`read_record` of each path; a folder stands for its ``*.csv`` files (sorted)."""
    out: list[RigRecord] = []
    for p in paths:
        files = record_files(p)
        if not files:
            raise ScenarioError(p, None, reason="the folder holds no .csv record", expected="rig records (*.csv)")
        out.extend(read_record(f) for f in files)
    if not out:
        raise ScenarioError(None, "records", MISSING, "at least one rig record", reason="no records given")
    return out


def write_record(path: str | os.PathLike[str], time: np.ndarray, force: np.ndarray, displacement: np.ndarray,
                 speed: np.ndarray | None, mass: float, impact_speed: float, meta: dict[str, Any] | None = None,
                 comment: str = "") -> Path:
    """Write a record in engineering units (``time_s,force_kN,displacement_mm[,speed_kmh]``)."""
    p = Path(path)
    lines = ["# couplersim rig record (docs/fitting.md)"]
    for c in comment.splitlines():
        lines.append("# " + c)
    lines.append(f"# mass_t = {mass / 1e3:.6g}")
    lines.append(f"# impact_speed_kmh = {impact_speed * 3.6:.6g}")
    for k, val in (meta or {}).items():
        lines.append(f"# {k} = {_inline(val)}")
    cols = ["time_s", "force_kN", "displacement_mm"] + (["speed_kmh"] if speed is not None else [])
    lines.append(",".join(cols))
    # the fewest decimals (at least 5) that keep every time within 0.1 % of the sampling
    # interval (5 decimals turned 25 us intervals into 20 and 30 us)
    t = np.asarray(time, dtype=float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    nd = next((d for d in range(5, 13) if float(np.max(np.abs(np.round(t, d) - t))) <= 1e-3 * dt), 15)
    for i in range(len(time)):
        row = [f"{time[i]:.{nd}f}", f"{force[i] / 1e3:.2f}", f"{displacement[i] * 1e3:.3f}"]
        if speed is not None:
            row.append(f"{speed[i] * 3.6:.3f}")
        lines.append(",".join(row))
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def _inline(v: Any) -> str:
    import json

    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if isinstance(v, float) and math.isfinite(v) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_inline(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} in a record header")


__all__ = ["RigRecord", "read_record", "read_records", "write_record", "RECORD_FIELDS"]
