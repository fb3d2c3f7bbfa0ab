"""The report of a results folder: a self-contained HTML page and a PDF, with the plots as PNG.

``couplersim report RESULTS_DIR`` (and ``couplersim run``, unless ``--no-report``) writes into
the folder:

* ``report.html`` — one file, no external references: CSS inline, plots embedded as base64
  PNG data URIs, no scripts;
* ``report.pdf`` — the same tables (text pages) and the plots (vector), made with
  matplotlib's PdfPages;
* ``plots/*.png`` — every plot (``--svg``: also as SVG).

Contents: the scenario (trains, cars, couplers, speeds), the energy table in the paper's form
(Table 3), the crashworthiness assessment (:mod:`couplersim.assessment`; the tables are
written from ``summary.json``'s ``assessment``, so they cannot disagree with it), the
solver's figures, warnings and events, and all plots (:mod:`couplersim.plots`).

Every file is written to a temporary name in the folder and renamed into place; ``plots/`` is
replaced as a whole. A report made with another deceleration limit than the one in
``summary.json`` recomputes the assessment and rewrites ``summary.json`` (atomically) first.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import os
import shutil
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .plots import NamedFigure, RunData, report_figures
from .results import _write_summary

REPORT_FILES = ("report.html", "report.pdf")
PLOTS_DIR = "plots"


# --------------------------------------------------------------------------- tables


@dataclass
class Table:
    """A report table: what both the HTML and the PDF print. ``formats[j]`` formats column
    j's numbers (a format spec such as ``".1f"``; None: as text)."""

    id: str
    title: str
    columns: list[str]
    rows: list[list[Any]]
    formats: list[str | None]
    note: str = ""
    flags: list[bool] = field(default_factory=list)  # rows to highlight

    def cell(self, r: int, c: int) -> str:
        return fmt(self.rows[r][c], self.formats[c])


def fmt(v: Any, spec: str | None = None) -> str:
    """How the report prints a value: None as an em dash, booleans as yes/no, numbers with
    ``spec``."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)  # counts print whole
    if isinstance(v, float) and spec:
        return format(v, spec)
    if isinstance(v, (list, tuple)):
        return ", ".join(str(x) for x in v)
    return str(v)


ENERGY_ROWS = (
    ("initial energy", "initial"),
    ("final energy", "final_kinetic"),
    ("absorbed energy buffer", "absorbed_couplers"),
    ("absorbed energy (car body)", "absorbed_car_bodies"),
    ("energy dissipation (brake)", "friction"),
)
_PAPER_KEYS = {"initial": "initial", "final_kinetic": "final", "absorbed_couplers": "buffers", "absorbed_car_bodies": "car_bodies", "friction": "brakes"}


def _paper_reference(summary: dict[str, Any]) -> tuple[str, dict[str, float]] | None:
    name = summary.get("scenario", {}).get("name", "")
    try:
        from . import paper
    except Exception:  # pragma: no cover - the paper module needs the scenario reader
        return None
    return {
        "heavy_collision_25kmh": ("paper Table 3", paper.PAPER_TABLE_3),
        "verification_15kmh": ("paper Table 2", paper.PAPER_TABLE_2),
    }.get(name)


def energy_table(summary: dict[str, Any]) -> Table:
    """The paper's Table 3 form: initial, final, buffers, car bodies, brakes, balance error."""
    e = summary["energy_kJ"]
    e0 = e.get("initial") or 0.0
    ref = _paper_reference(summary)
    cols = ["energy", "kJ", "% of initial"] + ([f"{ref[0]}, kJ"] if ref else [])
    rows: list[list[Any]] = []
    for label, key in ENERGY_ROWS:
        v = e.get(key)
        row = [label, v, (100.0 * v / e0) if (v is not None and e0) else None]
        if ref:
            row.append(ref[1][_PAPER_KEYS[key]])
        rows.append(row)
    rows.append(["balance error", None, e.get("balance_error_percent")] + ([None] if ref else []))
    note = (
        "Absorbed energy buffer: work done on the coupler elements (including what they still store "
        f"elastically at the end, {fmt(e.get('stored_elastic_final'), '.1f')} kJ); car body: work done on the "
        "car-body end structures; brake: friction work of the braked cars. Balance error: "
        "(initial − final − absorbed − dissipated) / initial."
    )
    if ref:
        note += f" The {ref[0]} column is the published figure, for comparison (see docs/paper-comparison.md)."
    return Table("energy", "Energy balance (the paper's Table 3 form)", cols, rows, [None, ".1f", ".3g"] + ([".1f"] if ref else []), note)


def strokes_table(a: dict[str, Any]) -> Table:
    rows, flags = [], []
    for r in a["strokes"]["elements"]:
        rows.append([r["interface"], r["element"], r["kind"], r["max_deflection_mm"], r["capacity_mm"], r["used_percent"], r["max_at_s"], r["exceeded"], r["exceeded_at_s"], r["solid"]])
        flags.append(bool(r["exceeded"]))
    n = len(a["strokes"]["exceedances"])
    return Table(
        "strokes",
        "Stroke used against capacity",
        ["interface", "element", "kind", "max deflection, mm", "capacity, mm", "used, %", "max at, s", "exceeded", "exceeded at, s", "went solid"],
        rows,
        [None, None, None, ".1f", ".1f", ".1f", ".3f", None, ".4f", None],
        f"{n} exceedance(s). An exceedance is an element driven beyond its design stroke (a deformation tube used up); "
        "a rubber buffer going solid passes the load on by design and is listed as solid, not exceeded.",
        flags,
    )


def deceleration_table(a: dict[str, Any]) -> Table:
    d = a["deceleration"]
    rows, flags = [], []
    for r in d["cars"]:
        rows.append([r["car"], r["train"], r["peak_g"], r["peak_time_s"], r["peak_every_step_g"], r["mean_g"], r["pulse_start_s"], r["pulse_end_s"], r["exceeds_limit"]])
        flags.append(bool(r["exceeds_limit"]))
    return Table(
        "deceleration",
        f"Longitudinal deceleration per car (limit {d['limit_g']:g} g on the mean)",
        ["car", "train", "peak |a|, g", "peak at, s", "peak every step, g", "mean |a|, g", "pulse from, s", "pulse to, s", f"mean above {d['limit_g']:g} g"],
        rows,
        [None, None, ".2f", ".3f", ".2f", ".2f", ".3f", ".3f", None],
        f"Limit: {d['limit_basis']}. Mean: {d['mean_definition']} (threshold {d['pulse_threshold_g']:g} g). "
        "Peak |a|: at the output samples; every step: over every accepted solver step.",
        flags,
    )


def interface_energy_table(a: dict[str, Any]) -> Table:
    e = a["energy"]
    rows = [[r["interface"], r["energy_kJ"], r["share_percent"], r["of_initial_percent"]] for r in e["by_interface"]]
    rows.append(["total", e["total_absorbed_kJ"], 100.0 if e["total_absorbed_kJ"] else None, (100.0 * e["total_absorbed_kJ"] / e["initial_kJ"]) if e["initial_kJ"] else None])
    return Table("energy_by_interface", "Energy absorbed per interface", ["interface", "kJ", "share of absorbed, %", "of initial, %"], rows, [None, ".1f", ".1f", ".1f"], "Work done on each interface's elements (couplers and car bodies).")


def kind_energy_table(a: dict[str, Any]) -> Table:
    e = a["energy"]
    rows = [[r["kind"], r["energy_kJ"], r["share_percent"], r["of_initial_percent"]] for r in e["by_kind"]]
    return Table("energy_by_kind", "Energy absorbed per component kind", ["kind", "kJ", "share of absorbed, %", "of initial, %"], rows, [None, ".1f", ".1f", ".1f"])


def solid_table(a: dict[str, Any]) -> Table:
    rows = [[r["interface"], r["first_time_s"], r["elements"]] for r in a["solid_contact"]]
    return Table("solid_contact", "Interfaces that reached solid contact", ["interface", "first at, s", "elements gone solid"], rows, [None, ".4f", None], "" if rows else "No element went solid.")


def fracture_table(a: dict[str, Any]) -> Table:
    rows = [[r["time_s"], r["interface"], r["element"]] for r in a["fractures"]]
    return Table("fractures", "Fracture events (shear bolts)", ["time, s", "interface", "element"], rows, [".4f", None, None], "" if rows else "No shear bolt fractured.")


def solver_table(summary: dict[str, Any]) -> Table:
    st = summary.get("solver", {})
    e = summary.get("energy_kJ", {})
    rows: list[list[Any]] = [
        ["method", st.get("method")],
        ["simulated time, s", summary.get("duration_s")],
        ["steps", st.get("steps")],
        ["rejected steps", st.get("rejected_steps")],
        ["steps landed on events", st.get("event_steps")],
        ["right-hand-side evaluations", st.get("rhs_evaluations")],
        ["events located", st.get("events_located")],
        ["buffer turns inside steps", st.get("free_turns")],
    ]
    if st.get("method") == "rk4":
        rows.append(["step dt, ms", None if st.get("dt_s") is None else 1e3 * st["dt_s"]])
    else:
        rows += [["rtol", st.get("rtol")], ["atol", st.get("atol")], ["steps at the stability limit", st.get("stiff_steps")]]
        if st.get("stiff_from_s") is not None:
            rows += [["stiff from, s", st["stiff_from_s"]], ["stiff at", st.get("stiff_at")]]
    rows += [
        ["output interval, ms", None if st.get("output_dt_s") is None else 1e3 * st["output_dt_s"]],
        ["output samples", summary.get("samples")],
        ["balance error at the end, % of initial", e.get("balance_error_percent")],
        ["largest balance error during the run, %", e.get("max_abs_balance_error_percent")],
        ["wall time, s", summary.get("wall_time_s")],
        ["couplersim version", summary.get("couplersim_version")],
    ]
    return Table("solver", "Solver", ["figure", "value"], rows, [None, ".4g"])


def events_table(summary: dict[str, Any], limit: int = 300) -> Table:
    ev = summary.get("events", [])
    rows = [[e["time_s"], e["kind"], e["where"]] for e in ev[:limit]]
    counts: dict[str, int] = {}
    for e in ev:
        counts[e["kind"]] = counts.get(e["kind"], 0) + 1
    note = f"{len(ev)} events: " + ", ".join(f"{k} {n}" for k, n in sorted(counts.items())) if ev else "No events."
    if len(ev) > limit:
        note += f" The first {limit} are listed; all are in events.csv."
    return Table("events", "Events", ["time, s", "event", "where"], rows, [".5f", None, None], note)


def scenario_tables(data: RunData) -> list[Table]:
    """Trains (cars, masses, initial speeds, brakes) and interfaces (their elements)."""
    model = data.model or {}
    cars = {c["name"]: c for c in model.get("cars", [])}
    trains: dict[str, list[str]] = data.trains()
    rows = []
    for train, names in trains.items():
        ms = [cars[n]["mass"] / 1e3 for n in names if n in cars]
        vs = sorted({round(cars[n]["velocity"] * 3.6, 6) for n in names if n in cars})
        braked = sorted({bool(cars[n].get("braked")) for n in names if n in cars})
        rows.append([train or "—", len(names), f"{names[0]} … {names[-1]}" if len(names) > 2 else ", ".join(names), sum(ms) if ms else None, ", ".join(f"{v:g}" for v in vs) if vs else None, "yes" if braked == [True] else "no" if braked == [False] else "partly"])
    t_trains = Table("trains", "Trains", ["train", "cars", "names", "mass, t", "initial speed, km/h", "braked"], rows, [None, None, None, ".1f", None, None])
    irows = []
    for i in data.summary.get("interfaces", []):
        els = " + ".join(f"{e['name']} ({e['kind']})" for e in i.get("elements", []))
        irows.append([i["name"], i["cars"][0], i["cars"][1], els, i["peak_force_kN"], i["max_stroke_mm"]])
    t_ifaces = Table("interfaces", "Interfaces (couplers) and their elements", ["interface", "rear", "front", "elements (rear to front as assembled)", "peak force, kN", "max stroke, mm"], irows, [None, None, None, None, ".0f", ".1f"])
    return [t_trains, t_ifaces]


def assessment_tables(summary: dict[str, Any]) -> list[Table]:
    a = summary["assessment"]
    return [strokes_table(a), deceleration_table(a), interface_energy_table(a), kind_energy_table(a), solid_table(a), fracture_table(a)]


# --------------------------------------------------------------------------- assessment


def ensure_assessment(data: RunData, decel_limit_g: float | None = None) -> bool:
    """Make ``data.summary["assessment"]`` exist and use ``decel_limit_g`` (when given);
    returns True when it was (re)computed."""
    from .assessment import DEFAULT_DECEL_LIMIT_G, assess, decel_limit_of

    have = decel_limit_of(data.summary)
    want = decel_limit_g if decel_limit_g is not None else (have if have is not None else DEFAULT_DECEL_LIMIT_G)
    if have is not None and have == want:
        return False
    base = {k: v for k, v in data.summary.items() if k != "assessment"}
    data.summary["assessment"] = assess(base, data.cars, data.elements, want)
    return True


# --------------------------------------------------------------------------- writing


def _scenario_text(data: RunData) -> tuple[str, str]:
    """(description, collision line) from the folder's scenario.toml when there is one."""
    if data.folder is None:
        return "", ""
    p = data.folder / "scenario.toml"
    if not p.is_file():
        return "", ""
    try:
        d = tomllib.loads(p.read_text(encoding="utf-8"))
    except Exception:
        return "", ""
    col = d.get("collision") or {}
    line = ", ".join(f"{k} = {v}" for k, v in col.items())
    return str(d.get("description", "")).strip(), line


def _png(fig: Any, dpi: int = 110) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:2em auto;max-width:1100px;color:#222;line-height:1.4}
h1{font-size:1.5em;margin-bottom:.2em}h2{font-size:1.2em;border-bottom:1px solid #ccc;margin-top:1.8em}h3{font-size:1.02em;margin-bottom:.3em}
table{border-collapse:collapse;margin:.4em 0 .3em 0;font-size:.85em}th,td{border:1px solid #ccc;padding:2px 7px}
th{background:#f0f0f0;text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}
tr.flag td{background:#fde2e1;font-weight:600}p.note{font-size:.82em;color:#555;margin-top:0}
.verdict{padding:.5em .8em;border-radius:4px;display:inline-block}.pass{background:#e3f4e1}.fail{background:#fde2e1}
figure{margin:1.2em 0}figure img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.85em;color:#555}
ul.warn li{color:#8a4b00}code{background:#f4f4f4;padding:0 3px}
"""


def table_html(t: Table) -> str:
    out = [f'<h3>{html.escape(t.title)}</h3>', f'<table id="{html.escape(t.id)}">', "<thead><tr>"]
    out += [f"<th>{html.escape(c)}</th>" for c in t.columns]
    out.append("</tr></thead><tbody>")
    for r, row in enumerate(t.rows):
        cls = ' class="flag"' if r < len(t.flags) and t.flags[r] else ""
        cells = []
        for c, v in enumerate(row):
            num = isinstance(v, (int, float)) and not isinstance(v, bool)
            attr = ' class="num"' if num else ""
            cells.append(f"<td{attr}>{html.escape(t.cell(r, c))}</td>")
        out.append(f"<tr{cls}>{''.join(cells)}</tr>")
    out.append("</tbody></table>")
    if t.note:
        out.append(f'<p class="note">{html.escape(t.note)}</p>')
    return "\n".join(out)


def build_html(data: RunData, figures: Sequence[tuple[NamedFigure, bytes]]) -> str:
    s = data.summary
    a = s["assessment"]
    desc, collision = _scenario_text(data)
    sc = s.get("scenario", {})
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>couplersim report — {html.escape(sc.get('name') or data.label)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(data.title)}</h1>",
        f'<p class="note">couplersim {html.escape(str(s.get("couplersim_version", "")))} report of results folder '
        f"<code>{html.escape(data.label)}</code>; scenario <code>{html.escape(str(sc.get('name', '')))}</code>"
        + (f" from <code>{html.escape(str(sc.get('file')))}</code>" if sc.get("file") else "")
        + f"; written {_dt.datetime.now().strftime('%Y-%m-%d %H:%M')}.</p>",
        "<h2>Assessment summary</h2>",
        f'<p class="verdict {"pass" if a["passed"] else "fail"}">'
        + "<br>".join(html.escape(f) for f in a["findings"])
        + "</p>",
    ]
    parts.append("<h2>Scenario</h2>")
    if desc:
        parts.append(f"<p>{html.escape(desc)}</p>")
    if collision:
        parts.append(f'<p class="note">collision: {html.escape(collision)}</p>')
    parts += [table_html(t) for t in scenario_tables(data)]
    parts += ["<h2>Energy</h2>", table_html(energy_table(s))]
    parts.append("<h2>Crashworthiness assessment</h2>")
    parts += [table_html(t) for t in assessment_tables(s)]
    parts.append("<h2>Plots</h2>")
    for nf, png in figures:
        b64 = base64.b64encode(png).decode("ascii")
        parts.append(
            f'<figure id="fig-{html.escape(nf.name)}"><img alt="{html.escape(nf.title)}" src="data:image/png;base64,{b64}">'
            f"<figcaption>{html.escape(nf.title)} (plots/{html.escape(nf.name)}.png)</figcaption></figure>"
        )
    parts.append("<h2>Warnings</h2>")
    w = s.get("warnings", [])
    parts.append('<ul class="warn">' + "".join(f"<li>{html.escape(x)}</li>" for x in w) + "</ul>" if w else "<p>None.</p>")
    parts += [table_html(events_table(s)), "<h2>Solver</h2>", table_html(solver_table(s)), "</body></html>"]
    return "\n".join(parts) + "\n"


def _table_pages(pdf: Any, t: Table, header: str, rows_per_page: int = 34) -> None:
    from matplotlib.figure import Figure

    chunks = [list(range(i, min(i + rows_per_page, len(t.rows)))) for i in range(0, max(len(t.rows), 1), rows_per_page)]
    for k, idx in enumerate(chunks):
        fig = Figure(figsize=(11.69, 8.27))
        fig.text(0.04, 0.95, t.title + (f" ({k + 1}/{len(chunks)})" if len(chunks) > 1 else ""), fontsize=13, weight="bold")
        fig.text(0.04, 0.925, header, fontsize=7, color="0.4")
        ax = fig.add_axes((0.04, 0.12, 0.92, 0.79))
        ax.axis("off")
        cells = [[t.cell(r, c) for c in range(len(t.columns))] for r in idx]
        if cells:
            tab = ax.table(cellText=cells, colLabels=t.columns, loc="upper left", cellLoc="left")
            tab.auto_set_font_size(False)
            tab.set_fontsize(7 if len(t.columns) > 6 else 8)
            tab.auto_set_column_width(list(range(len(t.columns))))
            for (r, c), cell in tab.get_celld().items():
                cell.set_linewidth(0.3)
                if r == 0:
                    cell.set_facecolor("#f0f0f0")
                elif idx[r - 1] < len(t.flags) and t.flags[idx[r - 1]]:
                    cell.set_facecolor("#fde2e1")
        else:
            ax.text(0, 1, "(none)", va="top", fontsize=9)
        if t.note and k == len(chunks) - 1:
            import textwrap

            fig.text(0.04, 0.03, "\n".join(textwrap.wrap(t.note, 190)), fontsize=7, color="0.3", va="bottom")
        pdf.savefig(fig)


def _title_page(pdf: Any, data: RunData) -> None:
    import textwrap

    from matplotlib.figure import Figure

    s = data.summary
    desc, collision = _scenario_text(data)
    fig = Figure(figsize=(11.69, 8.27))
    y = 0.93
    for line in textwrap.wrap(data.title, 95):
        fig.text(0.05, y, line, fontsize=15, weight="bold")
        y -= 0.045
    sc = s.get("scenario", {})
    meta = f"couplersim {s.get('couplersim_version', '')}; results folder {data.label}; scenario {sc.get('name', '')}" + (f" ({sc.get('file')})" if sc.get("file") else "")
    fig.text(0.05, y, meta, fontsize=8, color="0.4")
    y -= 0.05
    for para in [desc, f"collision: {collision}" if collision else ""]:
        for line in textwrap.wrap(para, 150):
            fig.text(0.05, y, line, fontsize=9)
            y -= 0.028
    y -= 0.02
    a = s["assessment"]
    fig.text(0.05, y, "Assessment: " + ("passed" if a["passed"] else "NOT passed"), fontsize=12, weight="bold", color="#1a7f37" if a["passed"] else "#b42318")
    y -= 0.035
    for f in a["findings"]:
        for line in textwrap.wrap(f, 150):
            fig.text(0.07, y, line, fontsize=9)
            y -= 0.028
    y -= 0.02
    t = energy_table(s)
    fig.text(0.05, y, t.title, fontsize=11, weight="bold")
    y -= 0.035
    for r in range(len(t.rows)):
        fig.text(0.07, y, t.cell(r, 0), fontsize=9)
        for c in range(1, len(t.columns)):
            fig.text(0.30 + 0.13 * c, y, f"{t.cell(r, c)} {t.columns[c].split(',')[-1].strip() if c != 2 else '%'}", fontsize=9, ha="right")
        y -= 0.028
    st = s.get("solver", {})
    fig.text(0.05, max(y - 0.03, 0.04), f"solver {st.get('method')}, {st.get('steps')} steps, balance error {fmt(s['energy_kJ'].get('balance_error_percent'), '.3g')} %, wall time {fmt(s.get('wall_time_s'), '.2f')} s", fontsize=8, color="0.3")
    pdf.savefig(fig)


def build_pdf(data: RunData, figures: Sequence[NamedFigure], path: Path) -> None:
    from matplotlib.backends.backend_pdf import PdfPages

    s = data.summary
    header = f"{data.title} — results folder {data.label}"
    with PdfPages(path, metadata={"Title": f"couplersim report: {data.title}", "Creator": "couplersim"}) as pdf:
        _title_page(pdf, data)
        for t in scenario_tables(data) + [energy_table(s)] + assessment_tables(s):
            _table_pages(pdf, t, header)
        for nf in figures:
            pdf.savefig(nf.figure)
        w = s.get("warnings", [])
        _table_pages(pdf, Table("warnings", "Warnings", ["warning"], [[x] for x in w], [None]), header)
        _table_pages(pdf, events_table(s), header)
        _table_pages(pdf, solver_table(s), header)


def _replace_file(src: Path, dst: Path) -> None:
    os.replace(src, dst)


def remove_report(folder: str | Path) -> None:
    """Remove the report files (and any temporary report folder of this process)."""
    folder = Path(folder)
    for f in REPORT_FILES:
        (folder / f).unlink(missing_ok=True)
    shutil.rmtree(folder / PLOTS_DIR, ignore_errors=True)
    shutil.rmtree(folder / f".report.tmp-{os.getpid()}", ignore_errors=True)


def write_report(
    data: RunData,
    folder: str | Path | None = None,
    decel_limit_g: float | None = None,
    svg: bool = False,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Path]:
    """Write ``report.html``, ``report.pdf`` and ``plots/`` into ``folder`` (default: the
    folder ``data`` was read from); returns their paths. A failure leaves the previous report
    files (if any) as they were and raises."""
    folder = Path(folder) if folder is not None else data.folder
    if folder is None:
        raise ValueError("write_report needs a folder")
    reassessed = ensure_assessment(data, decel_limit_g)
    say = progress or (lambda _m: None)
    # what a killed report left behind
    from .results import remove_dead_temps

    remove_dead_temps(folder, ".report.tmp-")
    remove_dead_temps(folder, ".plots.old-")
    tmp = folder / f".report.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        say("plots")
        figs = report_figures(data)
        (tmp / PLOTS_DIR).mkdir()
        pngs = []
        for nf in figs:
            png = _png(nf.figure)
            (tmp / PLOTS_DIR / f"{nf.name}.png").write_bytes(png)
            if svg:
                nf.figure.savefig(tmp / PLOTS_DIR / f"{nf.name}.svg")
            pngs.append((nf, png))
        say("report.html")
        (tmp / "report.html").write_text(build_html(data, pngs), encoding="utf-8")
        say("report.pdf")
        build_pdf(data, figs, tmp / "report.pdf")
        # into place: plots/ as a whole, then the two files
        plots, old = folder / PLOTS_DIR, folder / f".plots.old-{os.getpid()}"
        if plots.exists():
            os.rename(plots, old)
        os.rename(tmp / PLOTS_DIR, plots)
        shutil.rmtree(old, ignore_errors=True)
        for f in REPORT_FILES:
            _replace_file(tmp / f, folder / f)
        # last, so a failed report leaves summary.json agreeing with the report still there
        if reassessed:
            _write_summary(folder, data.summary)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"html": folder / "report.html", "pdf": folder / "report.pdf", "plots": folder / PLOTS_DIR}


def report_folder(folder: str | Path, decel_limit_g: float | None = None, svg: bool = False, progress: Callable[[str], None] | None = None) -> dict[str, Path]:
    """:func:`write_report` for a results folder on disk."""
    return write_report(RunData.from_folder(folder), folder, decel_limit_g=decel_limit_g, svg=svg, progress=progress)


__all__ = ["write_report", "report_folder", "build_html", "build_pdf", "energy_table", "assessment_tables", "Table", "fmt", "ensure_assessment"]
