"""The results folder of a run: ``summary.json``, time series as CSV and Parquet, the input.

:func:`write_results` writes the folder atomically: everything goes into a temporary folder
next to the target (same parent, ``.<name>.tmp-<pid>``), which is renamed into place only when
complete. An existing folder is never touched unless ``force=True``, and then it is replaced
only if it is a results folder (holds ``summary.json``) or empty, and only after the new one is
complete. On any failure the temporary folder is removed, so a
results folder is either complete or absent.

Folder contents (engineering units, named in the column names; tables in tidy long form, one
row per sample and item, each item's samples contiguous and in time order):

* ``summary.json`` — :func:`build_summary`
* ``cars.csv`` / ``cars.parquet`` — ``time_s, car, train, displacement_mm, speed_kmh,
  acceleration_mps2, friction_kN``
* ``interfaces.csv`` / ``.parquet`` — ``time_s, interface, force_kN, stroke_mm``
* ``elements.csv`` / ``.parquet`` — ``time_s, interface, element, kind, deflection_mm,
  force_kN, work_kJ, stored_kJ, dissipated_kJ, state``
* ``energy.csv`` / ``.parquet`` — ``time_s, kinetic_kJ, couplers_kJ, car_bodies_kJ,
  friction_kJ, stored_elastic_kJ, balance_error`` (relative to the initial energy)
* ``events.csv`` — ``time_s, kind, where``
* ``scenario.toml`` — the scenario text that was read and simulated, byte for byte
  (``Scenario.source``; when the run came from one), even if the file changed since. Library
  items are not copied: ``scenario_explicit.toml`` and ``model.json`` hold them as simulated
* ``scenario_explicit.toml`` — the run as a self-contained explicit-form scenario (all
  components inline, SI keys, the solver options actually used): ``couplersim run`` on it
  repeats the run without the library
* ``model.json`` — the resolved model in the core's JSON form
* ``report.html``, ``report.pdf``, ``plots/*.png`` — the report (:mod:`couplersim.report`),
  when ``write_results(..., report=True)`` (``couplersim run`` does, unless ``--no-report``)

``summary.json`` holds the crashworthiness assessment under ``assessment``
(:mod:`couplersim.assessment`). The report is made from the folder's own tables inside the
temporary folder, before it is renamed into place. If the report fails, the results are kept
(complete, with a warning in ``summary.json`` and no report files) and :class:`ReportFailed`
is raised after the folder is in place, so the caller can say so and exit non-zero.

CSV files have a header and write floats with 9 significant digits; the Parquet files hold the
same values at full precision.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pandas as pd

from . import units as u
from ._io import write_text_atomic
from .result import Result

#: Version of the results-folder layout (``summary.json`` ``schema_version``).
RESULTS_SCHEMA_VERSION = 1

CSV_FLOAT_FORMAT = "%.9g"

TABLES = ("cars", "interfaces", "elements", "energy")

_kJ = u.kJ
_mm = u.mm
_kN = u.kN


class ReportFailed(RuntimeError):
    """The results folder was written but its report could not be made (``path``: the
    complete results folder; ``error``: what went wrong)."""

    def __init__(self, path: Path, error: BaseException) -> None:
        super().__init__(
            f"results written to '{path}', but the report failed: {type(error).__name__}: {error} "
            f"(run 'couplersim report {path}' to retry)"
        )
        self.path = path
        self.error = error


#: The file each kind of folder is known by (``summary.json`` of a results folder,
#: ``comparison.json`` of a comparison folder): ``force`` replaces only a folder holding it,
#: or an empty one.
FOLDER_MARKERS = {"results": "summary.json", "comparison": "comparison.json"}


class ResultsExistError(FileExistsError):
    """The results (or comparison) folder exists already and ``force`` was not given."""

    def __init__(self, path: Path, kind: str = "results") -> None:
        super().__init__(
            f"{kind} folder '{path}' exists already; it was left untouched "
            "(use --force to replace it, or --out to choose another folder)"
        )
        self.path = path


# --------------------------------------------------------------------------- helpers


def _float(x: Any) -> float | None:
    """A JSON-safe float (None for NaN/inf, which JSON cannot hold)."""
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def _kj(x: Any) -> float | None:
    return None if x is None else _float(float(x) / _kJ)


def _attr(obj: Any, name: str, default: Any = None) -> Any:
    if obj is None:
        return default
    if isinstance(obj, Mapping):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _split_element(full: str, interface: str) -> str:
    """``"A1-B1/A1.tube"`` -> ``"A1.tube"``."""
    prefix = interface + "/"
    return full[len(prefix):] if full.startswith(prefix) else full.split("/", 1)[-1]


def _car_trains(result: Result) -> dict[str, str]:
    trains = {c["name"]: c.get("train", "") for c in result.summary.get("cars", [])}
    model = result.model
    for car in getattr(model, "cars", None) or []:
        trains.setdefault(car.name, car.train)
    return trains


def _element_kinds(result: Result) -> dict[str, str]:
    return {e["name"]: e["kind"] for e in result.summary.get("elements", [])}


def _element_interfaces(result: Result) -> dict[str, str]:
    return {e["name"]: e["interface"] for e in result.summary.get("elements", [])}


# --------------------------------------------------------------------------- tables


def _long(time: np.ndarray, names: list[str], label: str, columns: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """Tidy long form of (samples × items) matrices: item-major, time ascending."""
    n, m = time.shape[0], len(names)
    data: dict[str, Any] = {
        "time_s": np.tile(time, m),
        label: np.repeat(np.array(names, dtype=object), n),
    }
    for col, mat in columns.items():
        data[col] = np.asarray(mat).reshape(n, m).T.reshape(-1) if m else np.empty(0)
    return data


def cars_table(result: Result) -> pd.DataFrame:
    """``time_s, car, train, displacement_mm, speed_kmh, acceleration_mps2, friction_kN``."""
    names = result.car_names
    data = _long(
        result.time,
        names,
        "car",
        {
            "displacement_mm": result.array("car_u") / _mm,
            "speed_kmh": result.array("car_v") / u.kmh,
            "acceleration_mps2": result.array("car_a"),
            "friction_kN": result.array("car_friction") / _kN,
        },
    )
    trains = _car_trains(result)
    data = {
        "time_s": data["time_s"],
        "car": data["car"],
        "train": np.repeat(np.array([trains.get(c, "") for c in names], dtype=object), result.n_samples),
        **{k: v for k, v in data.items() if k not in ("time_s", "car")},
    }
    return pd.DataFrame(data)


def interfaces_table(result: Result) -> pd.DataFrame:
    """``time_s, interface, force_kN, stroke_mm`` (stroke: the interface's deflection,
    positive in compression)."""
    data = _long(
        result.time,
        result.interface_names,
        "interface",
        {
            "force_kN": result.array("iface_force") / _kN,
            "stroke_mm": result.array("iface_defl") / _mm,
        },
    )
    return pd.DataFrame(data)


def elements_table(result: Result) -> pd.DataFrame:
    """``time_s, interface, element, kind, deflection_mm, force_kN, work_kJ, stored_kJ,
    dissipated_kJ, state``."""
    full = result.element_names
    n = result.n_samples
    work = result.array("elem_work")
    stored = result.array("elem_stored")
    data = _long(
        result.time,
        full,
        "element",
        {
            "deflection_mm": result.array("elem_defl") / _mm,
            "force_kN": result.array("elem_force") / _kN,
            "work_kJ": work / _kJ,
            "stored_kJ": stored / _kJ,
            "dissipated_kJ": (work - stored) / _kJ,
        },
    )
    ifaces = _element_interfaces(result)
    kinds = _element_kinds(result)
    iface_of = [ifaces.get(e, e.split("/", 1)[0]) for e in full]
    # the regime names, as Result.elements decodes them
    from .result import _STATE_LOOKUP

    codes = result.array("elem_branch").astype(np.int64) if full else np.empty((n, 0), dtype=np.int64)
    codes = np.where((codes >= 0) & (codes < 13), codes, 13)
    state = _STATE_LOOKUP[codes.T.reshape(-1)] if full else np.empty(0, dtype=object)
    out = {
        "time_s": data["time_s"],
        "interface": np.repeat(np.array(iface_of, dtype=object), n),
        "element": np.repeat(np.array([_split_element(e, i) for e, i in zip(full, iface_of)], dtype=object), n),
        "kind": np.repeat(np.array([kinds.get(e, "") for e in full], dtype=object), n),
        "deflection_mm": data["deflection_mm"],
        "force_kN": data["force_kN"],
        "work_kJ": data["work_kJ"],
        "stored_kJ": data["stored_kJ"],
        "dissipated_kJ": data["dissipated_kJ"],
        "state": state,
    }
    return pd.DataFrame(out)


def energy_table(result: Result) -> pd.DataFrame:
    """``time_s, kinetic_kJ, couplers_kJ, car_bodies_kJ, friction_kJ, stored_elastic_kJ,
    balance_error``."""
    return pd.DataFrame(
        {
            "time_s": result.time,
            "kinetic_kJ": result.array("e_kinetic") / _kJ,
            "couplers_kJ": result.array("e_couplers") / _kJ,
            "car_bodies_kJ": result.array("e_car_bodies") / _kJ,
            "friction_kJ": result.array("e_friction") / _kJ,
            "stored_elastic_kJ": result.array("e_stored") / _kJ,
            "balance_error": result.array("e_balance_error"),
        }
    )


def tables(result: Result) -> dict[str, pd.DataFrame]:
    """The four time-series tables of the results folder, by file stem."""
    return {
        "cars": cars_table(result),
        "interfaces": interfaces_table(result),
        "elements": elements_table(result),
        "energy": energy_table(result),
    }


# --------------------------------------------------------------------------- summary


def _run_warnings(summary: Mapping[str, Any]) -> list[str]:
    out = []
    for e in summary.get("elements", []):
        if e.get("limit_exceeded"):
            cap = e.get("capacity_m")
            cap_txt = f" > capacity {cap / _mm:.1f} mm" if cap is not None else ""
            out.append(
                f"element '{e['name']}' ({e['kind']}) exceeded its capacity: "
                f"max deflection {e['max_deflection_m'] / _mm:.1f} mm{cap_txt}"
            )
    return out + solver_warnings(summary)


def solver_warnings(summary: Mapping[str, Any]) -> list[str]:
    """The warnings on the accuracy of a run (the core's ``summary``): an energy balance error
    above the 1e-4 target where the adaptive steps were held by the solver's stability (whose
    error estimate is then poor), else one above 0.1 %."""
    st = summary.get("solver", {})
    be = summary.get("balance_error")
    if be is None or not math.isfinite(be):
        return []
    if st.get("stiff_from_s") is not None and abs(be) > 1e-4:
        return [
            f"energy balance error {100 * be:.3g} % of the initial energy, above the 0.01 % target, with "
            f"the adaptive steps held by the solver's stability from {st['stiff_from_s']:.4g} s on "
            f"({st.get('stiff_steps')} of {st.get('steps')} steps; the force swung most at {st.get('stiff_at')}): "
            "a stiff chain, such as a damper against a stiff spring, where the error control's estimate "
            "is poor. A smaller rtol brings the balance back (docs/known-issues.md, item 1)"
        ]
    if abs(be) > 1e-3:
        return [f"energy balance error {100 * be:.3g} % of the initial energy (above 0.1 %)"]
    return []


def build_summary(
    result: Result,
    scenario: Any = None,
    tables: Mapping[str, pd.DataFrame] | None = None,
    decel_limit_g: float | None = None,
) -> dict[str, Any]:
    """The ``summary.json`` content of ``result``: the core's end figures converted from SI to
    engineering units (kJ, kN, mm, km/h, g), with the scenario's identity, warnings and the
    crashworthiness ``assessment`` (:func:`couplersim.assessment.assess` with
    ``decel_limit_g``, default 5 g; from ``tables`` when given, else built here).

    ``scenario`` is a :class:`couplersim.scenario.Scenario` (or anything with ``name``,
    ``title``, ``file`` and ``warnings``), or None for a model built in code."""
    s = result.summary
    stats = s.get("solver", {})
    method = stats.get("method", result.options.get("method"))
    solver: dict[str, Any] = {
        "method": method,
        "steps": stats.get("steps"),
        "rejected_steps": stats.get("rejected"),
        "event_steps": stats.get("event_steps"),
        "rhs_evaluations": stats.get("rhs_evaluations"),
        "events_located": stats.get("events_located"),
        # buffer turns located inside a step that did not end it (the law does not see them)
        "free_turns": stats.get("free_turns"),
    }
    if method == "rk4":
        solver["dt_s"] = _float(stats.get("dt_s", result.options.get("dt")))
    else:
        # Dormand–Prince's stiffness test: steps held by the method's stability
        solver["stiff_steps"] = stats.get("stiff_steps", 0)
        solver["stiff_from_s"] = _float(stats.get("stiff_from_s"))
        solver["stiff_at"] = stats.get("stiff_at")
        solver["rtol"] = _float(stats.get("rtol", result.options.get("rtol")))
        solver["atol"] = _float(stats.get("atol", result.options.get("atol")))
    out_dt = result.options.get("output_dt")
    solver["output_dt_s"] = _float(out_dt)
    solver["locate_events"] = result.options.get("locate_events")

    model_name = _attr(result.model, "name", "")
    file = _attr(scenario, "file")
    scen = {
        "name": _attr(scenario, "name") or model_name or "",
        "file": None if file is None else str(file),
        "title": _attr(scenario, "title") or "",
    }

    e0 = s.get("initial_energy_j")
    energy = {
        "initial": _kj(e0),
        "final_kinetic": _kj(s.get("final_kinetic_j")),
        "absorbed_couplers": _kj(s.get("absorbed_couplers_j")),
        "absorbed_car_bodies": _kj(s.get("absorbed_car_bodies_j")),
        "friction": _kj(s.get("friction_j")),
        "stored_elastic_final": _kj(s.get("stored_elastic_final_j")),
        "balance_error_percent": _float(100.0 * s["balance_error"]) if "balance_error" in s else None,
        "max_abs_balance_error_percent": _float(100.0 * s["max_abs_balance_error"])
        if "max_abs_balance_error" in s
        else None,
    }
    by_kind = {k: _kj(v) for k, v in sorted(s.get("energy_by_kind_j", {}).items())}

    elements_by_iface: dict[str, list[dict[str, Any]]] = {}
    for e in s.get("elements", []):
        cap = e.get("capacity_m")
        elements_by_iface.setdefault(e["interface"], []).append(
            {
                "name": _split_element(e["name"], e["interface"]),
                "kind": e["kind"],
                "category": e.get("category"),
                "max_deflection_mm": _float(e["max_deflection_m"] / _mm),
                "capacity_mm": None if cap is None else _float(cap / _mm),
                "peak_force_kN": _float(e["peak_force_n"] / _kN),
                "energy_kJ": _kj(e["work_j"]),
                "stored_kJ": _kj(e.get("stored_j")),
                "dissipated_kJ": _kj(e.get("dissipated_j")),
                "limit_exceeded": bool(e.get("limit_exceeded", False)),
                "final_state": e.get("final_state"),
            }
        )
    interfaces = [
        {
            "name": i["name"],
            "cars": [i["rear"], i["front"]],
            "peak_force_kN": _float(i["peak_force_n"] / _kN),
            "max_stroke_mm": _float(i["max_deflection_m"] / _mm),
            "energy_kJ": _kj(i.get("work_j")),
            "elements": elements_by_iface.get(i["name"], []),
        }
        for i in s.get("interfaces", [])
    ]

    # body crush of a car: the largest deflection of the car_body elements named "<car>.<...>"
    crush: dict[str, float] = {}
    for e in s.get("elements", []):
        if e["kind"] != "car_body":
            continue
        short = _split_element(e["name"], e["interface"])
        car = short.split(".", 1)[0] if "." in short else None
        if car is not None:
            crush[car] = max(crush.get(car, 0.0), float(e["max_deflection_m"]))
    cars = [
        {
            "name": c["name"],
            "train": c.get("train", ""),
            "peak_acceleration_g": _float(c["peak_acceleration_mps2"] / u.g),
            "peak_acceleration_mps2": _float(c["peak_acceleration_mps2"]),
            "final_speed_kmh": _float(c["final_speed_mps"] / u.kmh),
            "final_displacement_mm": _float(c.get("final_displacement_m", float("nan")) / _mm),
            "max_body_crush_mm": _float(max(0.0, crush.get(c["name"], 0.0)) / _mm),
        }
        for c in s.get("cars", [])
    ]

    events = [{"time_s": _float(ev["time_s"]), "kind": ev["kind"], "where": ev["where"]} for ev in s.get("events", [])]
    warnings = [str(w) for w in (_attr(scenario, "warnings") or [])] + _run_warnings(s)

    t = result.time
    duration = result.options.get("t_end", float(t[-1]) if t.size else 0.0)
    out = {
        "schema_version": RESULTS_SCHEMA_VERSION,
        "couplersim_version": _version(),
        "scenario": scen,
        "duration_s": _float(duration),
        "wall_time_s": _float(stats.get("wall_time_s")),
        "samples": int(result.n_samples),
        "solver": solver,
        "energy_kJ": energy,
        "energy_by_element_kind_kJ": by_kind,
        "interfaces": interfaces,
        "cars": cars,
        "events": events,
        "warnings": warnings,
    }
    from .assessment import DEFAULT_DECEL_LIMIT_G, assess

    tabs = tables if tables is not None else {"cars": cars_table(result), "elements": elements_table(result)}
    out["assessment"] = assess(
        out, tabs["cars"], tabs.get("elements"), DEFAULT_DECEL_LIMIT_G if decel_limit_g is None else decel_limit_g
    )
    return out


def _version() -> str:
    try:
        from . import __version__

        return str(__version__)
    except Exception:  # pragma: no cover
        return "unknown"


# --------------------------------------------------------------------------- the folder


def _csv_text(value: Any) -> str:
    text = "" if value is None else str(value)
    if any(c in text for c in ',"\n\r'):
        text = '"' + text.replace('"', '""') + '"'
    return text


def write_csv(df: pd.DataFrame, path: Path, chunk: int = 65536) -> None:
    """``df`` as CSV with a header, floats as ``%.9g`` (NaN as an empty field), text quoted
    where needed. The same text as ``df.to_csv(index=False, float_format="%.9g")``, about
    three times faster."""
    fmt = CSV_FLOAT_FORMAT
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(_csv_text(c) for c in df.columns) + "\n")
        for start in range(0, len(df), chunk):
            part = df.iloc[start : start + chunk]
            cols: list[list[str]] = []
            for name in part.columns:
                col = part[name]
                if pd.api.types.is_float_dtype(col):
                    cols.append([fmt % v if v == v else "" for v in col.tolist()])
                elif pd.api.types.is_bool_dtype(col):
                    cols.append(["True" if v else "False" for v in col.tolist()])
                elif pd.api.types.is_integer_dtype(col):
                    cols.append([str(v) for v in col.tolist()])
                else:
                    cache: dict[Any, str] = {}
                    out = []
                    for v in col.tolist():
                        t = cache.get(v)
                        if t is None:
                            t = cache[v] = "" if v is None or (isinstance(v, float) and v != v) else _csv_text(v)
                        out.append(t)
                    cols.append(out)
            f.writelines(",".join(row) + "\n" for row in zip(*cols))


def _write_table(df: pd.DataFrame, folder: Path, stem: str) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    write_csv(df, folder / f"{stem}.csv")
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), folder / f"{stem}.parquet")


def _model_json(result: Result) -> str | None:
    model = result.model
    if model is None:
        return None
    if hasattr(model, "to_json"):
        return str(model.to_json(indent=1))
    if isinstance(model, str):
        return model
    if isinstance(model, Mapping):
        return json.dumps(model, indent=1)
    return None


def run_options(result: Result) -> dict[str, Any]:
    """The keyword arguments of :func:`couplersim.simulate` the run used (from the core's
    options in ``result.options``; unset optional values left out, but ``output_dt=None`` kept:
    it means output at every step)."""
    return {("solver" if k == "method" else k): v for k, v in result.options.items() if v is not None or k == "output_dt"}


def _explicit_scenario(result: Result, scenario: Any) -> str | None:
    """The run as a self-contained explicit-form scenario (with the options actually used),
    or None when the model is not a TrainModel or the scenario module is not available."""
    from .model import TrainModel

    if not isinstance(result.model, TrainModel):
        return None
    try:
        from .scenario import dumps
    except ImportError:
        return None
    return str(
        dumps(
            result.model,
            run_options(result),
            name=_attr(scenario, "name") or result.model.name or None,
            title=_attr(scenario, "title") or None,
            description=_attr(scenario, "description") or None,
        )
    )


def _write_summary(folder: Path, summary: Mapping[str, Any]) -> None:
    write_text_atomic(folder / "summary.json", json.dumps(summary, indent=2, ensure_ascii=False, allow_nan=False) + "\n")


def _fill(
    folder: Path, result: Result, scenario: Any, report: bool = False, decel_limit_g: float | None = None
) -> BaseException | None:
    """Write the folder's files; returns the report's error (the results are complete then)
    or None."""
    extra_warnings: list[str] = []
    try:
        explicit = _explicit_scenario(result, scenario)
    except Exception as e:  # an auxiliary file: never lose a run over it
        explicit = None
        extra_warnings.append(f"scenario_explicit.toml was not written: {type(e).__name__}: {e}")
    if explicit is not None:
        (folder / "scenario_explicit.toml").write_text(explicit, encoding="utf-8")
    tabs = tables(result)
    summary = build_summary(result, scenario, tables=tabs, decel_limit_g=decel_limit_g)
    summary["warnings"].extend(extra_warnings)
    for stem, df in tabs.items():
        _write_table(df, folder, stem)
    write_csv(result.events, folder / "events.csv")
    mj = _model_json(result)
    if mj is not None:
        (folder / "model.json").write_text(mj + "\n", encoding="utf-8")
    source = _attr(scenario, "source")
    if source is not None:  # the text that was simulated, not the file as it is now
        (folder / "scenario.toml").write_bytes(str(source).encode("utf-8"))
    _write_summary(folder, summary)
    if not report:
        return None
    from . import report as _report
    from .plots import RunData

    data = RunData.from_tables(summary, tabs, result.events, result.model, label=folder.name, folder=folder)
    try:
        _report.write_report(data, folder)
    except Exception as e:  # keep the results; say so in the summary and to the caller
        _report.remove_report(folder)
        summary["warnings"].append(f"the report was not written: {type(e).__name__}: {e}")
        _write_summary(folder, summary)
        return e
    return None


def temp_path(out_dir: Path, tag: str = "tmp") -> Path:
    """The temporary sibling of ``out_dir`` used while writing (``.<name>.<tag>-<pid>``)."""
    return out_dir.parent / f".{out_dir.name}.{tag}-{os.getpid()}"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # exists (another user's) or cannot tell: leave it alone
    return True


def remove_stale_temps(out_dir: Path) -> list[Path]:
    """Remove the temporary siblings of ``out_dir`` left by writers that were killed
    (``.<name>.tmp-<pid>`` / ``.<name>.old-<pid>`` of processes no longer running)."""
    removed = remove_dead_temps(out_dir.parent, f".{out_dir.name}.tmp-")
    if out_dir.exists():  # (else an .old folder is the only copy of earlier results: kept)
        removed += remove_dead_temps(out_dir.parent, f".{out_dir.name}.old-")
    return removed


def remove_dead_temps(parent: Path, prefix: str) -> list[Path]:
    """Remove the folders ``parent/<prefix><pid>`` of processes no longer running."""
    removed: list[Path] = []
    if not parent.is_dir():
        return removed
    for p in parent.glob(f"{prefix}*"):
        pid_text = p.name[len(prefix):]
        if not pid_text.isdigit() or int(pid_text) == os.getpid() or not p.is_dir() or p.is_symlink():
            continue
        if not _pid_alive(int(pid_text)):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


def _make_parents(folder: Path) -> list[Path]:
    """Create the missing parents of ``folder``; returns those created (deepest last)."""
    missing: list[Path] = []
    p = folder
    while not p.exists():
        missing.append(p)
        if p.parent == p:
            break
        p = p.parent
    missing.reverse()
    for p in missing:
        p.mkdir()
    return missing


def _remove_empty(dirs: Iterable[Path]) -> None:
    for p in sorted(dirs, key=lambda d: len(d.parts), reverse=True):
        try:
            p.rmdir()
        except OSError:
            pass


def check_target(
    out_dir: str | os.PathLike[str], force: bool = False, kind: str = "results", inputs: Iterable[str | os.PathLike[str]] = ()
) -> Path:
    """Check that the ``kind`` folder (:data:`FOLDER_MARKERS`) ``out_dir`` may be written;
    returns the path. Raises :class:`ResultsExistError` when it exists and ``force`` is false,
    and ``FileExistsError`` when it is a file or link, when (with ``force``) it is a folder
    neither empty nor holding the kind's marker file (a folder of the user's, never replaced),
    or when it is, or holds, one of ``inputs`` (what the command reads; even with ``force``)."""
    out = Path(out_dir)
    target = out.resolve()
    for p in inputs:
        q = Path(p).resolve()
        if q == target or target in q.parents:
            what = "is" if q == target else "holds"
            raise FileExistsError(f"'{out}' {what} the input '{p}'; it was left untouched (choose another --out)")
    if out.exists() or out.is_symlink():
        if not out.is_dir() or out.is_symlink():
            raise FileExistsError(f"'{out}' exists and is not a {kind} folder; it was left untouched")
        if not force:
            raise ResultsExistError(out, kind)
        marker = FOLDER_MARKERS[kind]
        if not (out / marker).is_file() and any(out.iterdir()):
            raise FileExistsError(
                f"'{out}' is not a {kind} folder (it holds no {marker}) and not empty; it was left untouched "
                f"(--force replaces only a {kind} folder or an empty one: choose another --out)"
            )
    return out


T = TypeVar("T")


def write_folder(
    out_dir: str | os.PathLike[str],
    force: bool,
    fill: Callable[[Path], T],
    kind: str = "results",
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> tuple[Path, T]:
    """Make the ``kind`` folder ``out_dir`` atomically: ``fill(tmp)`` writes its contents into a
    temporary folder beside it, which is then renamed into place (an existing folder is replaced
    only with ``force``, only when :func:`check_target` allows it, and only once the new one is
    complete; it is put back if the rename fails). On any error nothing is left behind. Returns
    the folder and what ``fill`` returned."""
    inputs = list(inputs)
    out = check_target(out_dir, force, kind, inputs)
    created = _make_parents(out.parent)
    remove_stale_temps(out)
    tmp = temp_path(out)
    old = temp_path(out, "old")
    try:
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        value = fill(tmp)
        if out.exists():
            check_target(out, force, kind, inputs)  # it may have appeared while we wrote
            if old.exists():
                shutil.rmtree(old)
            os.rename(out, old)
            try:
                os.rename(tmp, out)
            except BaseException:
                os.rename(old, out)  # put the previous results back
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(created)
        raise
    return out, value


def write_results(
    result: Result,
    scenario: Any,
    out_dir: str | os.PathLike[str],
    force: bool = False,
    report: bool = False,
    decel_limit_g: float | None = None,
) -> Path:
    """Write the results folder of ``result`` to ``out_dir`` atomically and return its path.

    Raises :class:`ResultsExistError` (a ``FileExistsError``) when ``out_dir`` exists and
    ``force`` is false; nothing is written then. With ``force`` an existing folder is replaced
    only once the new one is complete. On any error nothing is left behind. With ``report``
    the report (HTML, PDF, plots) is written into the folder before it is renamed into place;
    if only the report fails, the complete results are put in place and :class:`ReportFailed`
    is raised. ``decel_limit_g``: the assessment's deceleration limit (default 5 g)."""
    out, report_error = write_folder(out_dir, force, lambda tmp: _fill(tmp, result, scenario, report, decel_limit_g))
    if report_error is not None:
        raise ReportFailed(out, report_error) from report_error
    return out


__all__ = [
    "RESULTS_SCHEMA_VERSION",
    "FOLDER_MARKERS",
    "ResultsExistError",
    "ReportFailed",
    "build_summary",
    "write_results",
    "write_folder",
    "check_target",
    "tables",
    "cars_table",
    "interfaces_table",
    "elements_table",
    "energy_table",
    "run_options",
    "write_csv",
    "remove_stale_temps",
    "remove_dead_temps",
]
