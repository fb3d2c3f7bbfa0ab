"""The ``couplersim`` command line.

Subcommands: ``run`` (simulate a scenario file into a results folder), ``validate`` (check a
scenario file), ``schema`` (print the JSON Schema of scenario files), ``example`` (the built-in
example), ``paper-table`` (the paper's comparison table), ``bench`` (the benchmark suite),
``report`` (HTML/PDF report of a results folder), ``compare`` (overlay and tabulate runs),
``fit`` (a component model from rig test records), ``gui`` (the web GUI).

Exit codes: 0 success, 1 the run failed (stopped early, cancelled, internal error), 2 bad
input (bad arguments, an invalid scenario or model, an existing results folder).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ._io import write_text_atomic

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


def energy_table(summary: dict[str, Any]) -> str:
    """The end energy figures of a run as a small text table in kJ."""
    e0 = summary["initial_energy_j"]
    rows = [
        ("initial kinetic energy", e0),
        ("final kinetic energy", summary["final_kinetic_j"]),
        ("absorbed by couplers", summary["absorbed_couplers_j"]),
        ("absorbed by car bodies", summary["absorbed_car_bodies_j"]),
        ("dissipated by friction", summary["friction_j"]),
        ("still stored elastically (in the above)", summary["stored_elastic_final_j"]),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [f"{'energy':<{width}}  {'kJ':>10}  {'% of initial':>12}", "-" * (width + 26)]
    for label, value in rows:
        share = 100.0 * value / e0 if e0 > 0 else float("nan")
        lines.append(f"{label:<{width}}  {value / 1e3:>10.2f}  {share:>12.2f}")
    lines.append("-" * (width + 26))
    lines.append(f"{'balance error':<{width}}  {'':>10}  {100.0 * summary['balance_error']:>12.2e}")
    return "\n".join(lines)


def _cmd_example(args: argparse.Namespace) -> int:
    from . import simulate, three_car_example

    model = three_car_example(speed_kmh=args.speed_kmh, car_mass_t=args.mass_t)
    result = simulate(model, solver=args.solver, t_end=args.t_end)
    s = result.summary
    print(f"couplersim example: 3 cars at {args.speed_kmh:g} km/h into 3 standing braked cars, "
          f"{args.mass_t:g} t each (illustrative component data)")
    print(f"simulated {args.t_end:g} s with {s['solver']['method']}: {s['solver']['steps']} steps, "
          f"{s['solver']['wall_time_s']:.2f} s wall time")
    print()
    print(energy_table(s))
    print()
    peak = max(s["interfaces"], key=lambda i: i["peak_force_n"])
    print(f"highest interface force: {peak['peak_force_n'] / 1e3:.0f} kN at {peak['name']}")
    return EXIT_OK


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text}")
    return v


class BadInput(Exception):
    """Bad input found by the command line itself (exit 2)."""


class Unavailable(Exception):
    """A part of couplersim the command needs is not installed (exit 1)."""


def _err(msg: str) -> None:
    print(f"couplersim: error: {msg}", file=sys.stderr)


def _scenario_module() -> Any:
    import importlib

    try:
        scenario = importlib.import_module("couplersim.scenario")
    except ImportError as e:
        if getattr(e, "name", None) in ("couplersim.scenario", __package__ + ".scenario"):
            raise Unavailable("scenario files are not supported by this installation (couplersim.scenario is missing)") from None
        raise
    if not hasattr(scenario, "load"):
        raise Unavailable("scenario files are not supported by this installation (couplersim.scenario is incomplete)")
    return scenario


def _load(path_text: str) -> Any:
    path = Path(path_text)
    if not path.exists():
        raise BadInput(f"scenario file '{path}' not found")
    if not path.is_file():
        raise BadInput(f"'{path}' is not a file (expected a scenario .toml file)")
    return _scenario_module().load(path)


def _warn(scenario: Any, quiet: bool) -> None:
    if quiet:
        return
    for w in getattr(scenario, "warnings", None) or []:
        print(f"couplersim: warning: {w}", file=sys.stderr)


# --------------------------------------------------------------------------- run


def _default_out(scenario: Any, path_text: str) -> Path:
    name = getattr(scenario, "name", "") or Path(path_text).stem
    return Path("results") / name


class _TerminateAsInterrupt:
    """While active, SIGTERM raises KeyboardInterrupt (in the main thread), so a terminated
    run cancels and cleans up its temporary folder like Ctrl-C."""

    def __enter__(self) -> _TerminateAsInterrupt:
        import signal
        import threading

        self._old: Any = None
        if threading.current_thread() is threading.main_thread() and hasattr(signal, "SIGTERM"):
            def handler(signum: int, frame: Any) -> None:
                raise KeyboardInterrupt("terminated")

            self._old = signal.signal(signal.SIGTERM, handler)
        return self

    def __exit__(self, *exc: object) -> None:
        import signal

        if self._old is not None:
            signal.signal(signal.SIGTERM, self._old)


def _cmd_run(args: argparse.Namespace) -> int:
    with _TerminateAsInterrupt():
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    import couplersim

    from .progress import ProgressBar
    from .results import ReportFailed, check_target, solver_warnings, write_results

    scenario = _load(args.scenario)
    options = dict(getattr(scenario, "options", None) or {})
    options.pop("progress", None)
    if args.solver:
        options["solver"] = args.solver
    if args.duration is not None:
        options["t_end"] = args.duration
    out = Path(args.out) if args.out else _default_out(scenario, args.scenario)
    check_target(out, args.force)  # fail before the (long) run, not after it
    _warn(scenario, args.quiet)

    t_end = float(options.get("t_end", 1.0))
    bar = ProgressBar(t_end, enabled=not args.quiet)
    try:
        result = couplersim.simulate(scenario.model, **options, progress=bar)
    except BaseException:
        bar.close()
        raise
    bar.finish(float(result.time[-1]) if result.n_samples else t_end)

    try:
        path = write_results(result, scenario, out, force=args.force, report=not args.no_report, decel_limit_g=args.decel_limit_g)
    except ReportFailed as e:  # the results are complete and in place; only the report is missing
        _err(str(e))
        return EXIT_FAILED
    if not args.quiet:
        s = result.summary
        st = s["solver"]
        title = getattr(scenario, "title", "") or getattr(scenario, "name", "")
        print(f"couplersim run: {title}")
        print(
            f"simulated {t_end:g} s with {st['method']}: {st['steps']} steps, "
            f"{st['wall_time_s']:.2f} s wall time"
        )
        print()
        print(energy_table(s))
        if s.get("interfaces"):
            peak = max(s["interfaces"], key=lambda i: i["peak_force_n"])
            print()
            print(f"highest interface force: {peak['peak_force_n'] / 1e3:.0f} kN at {peak['name']}")
        exceeded = [e["name"] for e in s.get("elements", []) if e.get("limit_exceeded")]
        if exceeded:
            print(f"elements beyond their capacity: {', '.join(exceeded)}")
        for w in solver_warnings(s):
            print(f"couplersim: warning: {w}", file=sys.stderr)
        print()
    if not (args.quiet or args.no_report):
        print(f"report: {path / 'report.html'}, {path / 'report.pdf'}")
    print(f"results written to {path}")
    return EXIT_OK


# --------------------------------------------------------------------------- report, compare


def _cmd_report(args: argparse.Namespace) -> int:
    with _TerminateAsInterrupt():
        return _report(args)


def _report(args: argparse.Namespace) -> int:
    from .report import report_folder

    folder = Path(args.results)
    if not (folder / "summary.json").is_file():
        raise BadInput(f"'{folder}' is not a results folder (no summary.json)")
    paths = report_folder(folder, decel_limit_g=args.decel_limit_g, svg=args.svg, progress=None if args.quiet else lambda m: print(f"writing {m} ...", file=sys.stderr))
    print(f"report written to {paths['html']} and {paths['pdf']} (plots in {paths['plots']})")
    return EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    with _TerminateAsInterrupt():
        return _compare(args)


def _compare(args: argparse.Namespace) -> int:
    from .compare import write_comparison

    for d in args.results:
        if not (Path(d) / "summary.json").is_file():
            raise BadInput(f"'{d}' is not a results folder (no summary.json)")
    out = write_comparison(args.results, args.out, force=args.force)
    print(f"comparison of {len(args.results)} runs written to {out} (comparison.html, comparison.pdf, comparison.json, plots/)")
    return EXIT_OK


# --------------------------------------------------------------------------- validate


def _count_elements(node: Any) -> int:
    members = getattr(node, "members", None)
    if members is not None:
        return sum(_count_elements(m) for m in members)
    return 1


def _solver_line(options: dict[str, Any]) -> str:
    from .simulation import solver_options

    import inspect

    known = set(inspect.signature(solver_options).parameters)
    o = solver_options(**{k: v for k, v in options.items() if k in known})
    parts = [o["method"]]
    if o["method"] == "rk4":
        parts.append(f"dt {o['dt'] * 1e3:g} ms")
    else:
        parts.append(f"rtol {o['rtol']:g}, atol {o['atol']:g}")
    parts.append(f"duration {o['t_end']:g} s")
    if o["output_dt"] is not None:
        parts.append(f"output every {o['output_dt'] * 1e3:g} ms")
    return ", ".join(parts)


def describe(scenario: Any) -> str:
    """A short text description of a loaded scenario: trains, cars, interfaces, solver."""
    model = scenario.model
    lines = [f"scenario {getattr(scenario, 'name', '') or model.name!r}: {getattr(scenario, 'title', '') or ''}".rstrip(": ")]
    file = getattr(scenario, "file", None)
    if file is not None:
        lines.append(f"file: {file}")
    collision = getattr(scenario, "collision", None) or {}
    if collision:
        kind = collision.get("kind", "?")
        bits = [f"kind {kind}"]
        for k, v in collision.items():
            if k == "kind" or v is None or (k.endswith("_mps") and f"{k[:-4]}_kmh" in collision):
                continue
            bits.append(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}")
        lines.append("collision: " + ", ".join(bits))
    trains = list(getattr(scenario, "trains", None) or [])
    if not trains:
        by_train: dict[str, list[Any]] = {}
        for c in model.cars:
            by_train.setdefault(c.train or "-", []).append(c)
        trains = [{"name": t, "cars": [c.name for c in cs], "braked": any(c.braked for c in cs)} for t, cs in by_train.items()]
    for t in trains:
        cars = t.get("cars", [])
        n = cars if isinstance(cars, int) else len(cars)
        names = "" if isinstance(cars, int) else ": " + " ".join(str(c) for c in cars)
        braked = "braked" if t.get("braked") else "not braked"
        lines.append(f"train {t.get('name', '?')}: {n} cars, {braked}{names}")
    mass_t = sum(c.mass for c in model.cars) / 1e3
    e0 = model.initial_energy_j / 1e3
    lines.append(f"cars: {len(model.cars)} ({mass_t:g} t in all), initial kinetic energy {e0:.2f} kJ")
    n_el = sum(_count_elements(i.assembly) for i in model.interfaces)
    lines.append(f"interfaces: {len(model.interfaces)} ({n_el} elements): {' '.join(i.name for i in model.interfaces)}")
    lines.append(f"solver: {_solver_line(dict(getattr(scenario, 'options', None) or {}))}")
    return "\n".join(lines)


def _cmd_validate(args: argparse.Namespace) -> int:
    import couplersim

    scenario = _load(args.scenario)
    couplersim.validate(scenario.model)
    print(describe(scenario))
    warnings = list(getattr(scenario, "warnings", None) or [])
    if warnings:
        print(f"warnings ({len(warnings)}):")
        for w in warnings:
            print(f"  - {w}")
    else:
        print("warnings: none")
    print(f"ok: {args.scenario} is valid")
    return EXIT_OK


# --------------------------------------------------------------------------- schema, paper-table


def _check_out_file(out: Path, own: str, what: str, force: bool) -> None:
    """Refuse an --out FILE that exists and is not an earlier output of the command (its text
    holds ``own`` in its first 64 KiB), unless ``force``: a user's file is not replaced unasked."""
    if out.parent != Path("") and not out.parent.is_dir():
        raise BadInput(f"folder '{out.parent}' of --out does not exist")
    if out.is_dir():
        raise BadInput(f"--out {out} is a folder; expected a file name")
    if out.exists() and not force:
        try:
            head = out.read_text(encoding="utf-8", errors="replace")[:1 << 16]
        except OSError:
            head = ""
        if own not in head:
            raise BadInput(f"'{out}' exists and is not {what}; use --force to replace it, or choose another --out")


def _cmd_schema(args: argparse.Namespace) -> int:
    text = json.dumps(_scenario_module().schema(), indent=2, ensure_ascii=False) + "\n"
    if args.out:
        out = Path(args.out)
        _check_out_file(out, '"$schema"', "a JSON Schema written by couplersim schema", args.force)
        write_text_atomic(out, text)
        print(f"schema written to {out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _cmd_paper_table(args: argparse.Namespace) -> int:
    import importlib

    try:
        paper = importlib.import_module("couplersim.paper")  # written separately; may be absent
    except ImportError as e:
        if getattr(e, "name", None) == "couplersim.paper":
            _err("the paper comparison is not available in this installation (couplersim.paper is missing)")
            return EXIT_FAILED
        raise
    if args.out:
        _check_out_file(Path(args.out), "# couplersim against the paper", "a table written by couplersim paper-table", args.force)
    ret = paper.main(out=args.out)
    return int(ret) if isinstance(ret, int) else EXIT_OK


# --------------------------------------------------------------------------- bench


def _count(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return v


def _cmd_bench(args: argparse.Namespace) -> int:
    from . import bench

    out = Path(args.out)
    _check_out_file(out, '"B1"', "a bench.json written by couplersim bench", args.force)
    argv = ["--out", args.out]
    if args.quick:
        argv.append("--quick")
    if args.repeat is not None:
        argv += ["--repeat", str(args.repeat)]
    if args.runs is not None:
        argv += ["--runs", str(args.runs)]
    return int(bench.main(out=out, quick=args.quick, repeat=args.repeat, runs=args.runs, argv=argv))


# --------------------------------------------------------------------------- fit (issue 7)


def _cmd_gui(args: argparse.Namespace) -> int:
    import socket

    try:
        from .gui.server import is_loopback, serve
    except ImportError as e:
        raise Unavailable(f"the GUI needs fastapi and uvicorn ({e.name} is missing): pip install fastapi uvicorn python-multipart") from None
    if not is_loopback(args.host) and not args.allow_remote:
        raise BadInput(f"--host {args.host} is not a loopback address: the GUI is for this machine only; add --allow-remote to serve other machines (no authentication!)")
    with socket.socket(socket.AF_INET6 if ":" in args.host else socket.AF_INET) as s:
        try:
            s.bind((args.host, args.port))
        except OSError as e:
            raise BadInput(f"cannot listen on {args.host}:{args.port} ({e.strerror}); choose another --port") from None
    serve(Path(args.workdir).expanduser(), host=args.host, port=args.port, open_browser=not args.no_browser,
          allow_remote=args.allow_remote, workers=args.workers)
    return EXIT_OK


def _fit_inputs(args: argparse.Namespace) -> list[Path]:
    """The files ``couplersim fit`` reads: the records (a folder: its *.csv) and the --series
    item with the tables it names."""
    import tomllib

    from .fit.records import record_files

    files = [f for r in args.records for f in record_files(r)]
    if args.series:
        s = Path(args.series)
        files += [s, s.with_suffix(".csv")]
        try:
            doc = tomllib.loads(s.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            doc = {}  # the library loader reports a bad item
        files += [s.parent / v for v in doc.values() if isinstance(v, str) and v.lower().endswith(".csv")]
    return files


def _check_fit_outputs(outputs: list[tuple[str, Path]], inputs: list[Path], force: bool) -> None:
    """Refuse outputs that are inputs (even with --force: a record is never replaced), that
    collide with each other, or that exist (without --force)."""
    from .fit.output import _same_file

    for i, (what, p) in enumerate(outputs):
        for q in inputs:
            if _same_file(p, q):
                raise BadInput(f"{what} '{p}' is the input '{q}': couplersim fit never replaces its inputs; choose another name")
        for what2, p2 in outputs[:i]:
            if _same_file(p, p2):
                raise BadInput(f"{what} '{p}' is also the {what2}; choose another name")
        if p.exists() and not force:
            raise BadInput(f"{what} '{p}' exists; use --force to replace it")


def _cmd_fit(args: argparse.Namespace) -> int:
    from . import fit as cfit
    from .fit.validation import plot_validation

    out = Path(args.out)
    if out.suffix != ".toml":
        raise BadInput(f"--out must name a library item file ending in .toml, got '{out}'")
    for r in args.records:
        if not Path(r).exists():
            raise BadInput(f"record '{r}' not found")
    if args.series and not Path(args.series).is_file():
        raise BadInput(f"--series item '{args.series}' not found (expected a library item .toml file)")
    inputs = _fit_inputs(args)
    outputs = [("item", out), ("item table", out.with_suffix(".csv"))]
    if args.json:
        outputs.append(("--json file", Path(args.json)))
    _check_fit_outputs(outputs, inputs, args.force)
    records = cfit.read_records(args.records)
    for r in records:
        for w in r.warnings:
            print(f"couplersim: warning: {w}", file=sys.stderr)
    plots = Path(args.plots) if args.plots else out.with_name(out.stem + "_fit")
    if not args.no_plots:
        pngs = [plots / f"{r.name}.png" for r in records] + ([plots / "force_map.png"] if args.kind == "hydraulic_buffer" else [])
        outputs += [("plot", p) for p in pngs]
        _check_fit_outputs(outputs, inputs, args.force)
    opts: dict[str, Any] = {"cutoff_hz": args.cutoff_hz if args.cutoff_hz is not None else cfit.DEFAULT_CUTOFF_HZ[args.kind],
                            "zero": not args.no_zero, "name": out.stem}
    if args.kind == "deformation_tube":
        if args.series:
            from .scenario import Library

            lib = Library([str(Path(args.series).parent)], env=False, reference=False)
            node = lib.node(Path(args.series).stem)
            opts["series"] = list(getattr(node, "members", [node]))
        if args.length_mm:
            opts["length"] = args.length_mm / 1e3
    elif args.series or args.length_mm:
        raise BadInput("--series and --length-mm apply to deformation_tube only")
    if args.kind == "hydraulic_buffer" and args.v_max_mps:
        opts["v_max"] = args.v_max_mps
    f = cfit.fit(args.kind, records, **opts)
    v = cfit.validate_fit(f)
    print(f"couplersim fit {args.kind}: {len(records)} record(s), filter {opts['cutoff_hz']:g} Hz, "
          f"zero offsets {'off' if args.no_zero else 'from the pre-impact samples'}")
    for c in f.report["conditioning"]:
        if "force_offset_kN" in c:
            print(f"  {c['record']}: offsets removed {c['force_offset_kN']:+.3f} kN, {c['displacement_offset_mm']:+.4f} mm")
    summary = {k: v_ for k, v_ in f.report.items() if k.endswith(("_kN", "_mm", "_kN_per_mm", "_kN_s_per_m", "_kN_per_m"))}
    print("  " + ", ".join(f"{k} {v_}" for k, v_ in summary.items()))
    print()
    print("validation (each rig test re-simulated with the fitted component):")
    print(v.table())
    poor = v.poor()
    if poor and not args.accept_poor_fit:
        raise BadInput(v.poor_message() + " or pass --accept-poor-fit to write it anyway; nothing was written")
    path = cfit.write_component(f, out, validation=v, overwrite=args.force)
    if not args.no_plots:
        v.plots = plot_validation(f, v, plots)
        print(f"\noverlay plots: {plots}/ ({len(v.plots)} PNG)")
    print(f"component written to {path} (+ {path.with_suffix('.csv').name})")
    if poor:
        print(f"couplersim: warning: written although the fit is poor (--accept-poor-fit): "
              + ", ".join(f"{k} {100 * d:.4g} %" for k, d in poor.items()), file=sys.stderr)
    if args.json:
        write_text_atomic(Path(args.json), json.dumps({"report": f.report, "validation": v.as_dict()}, indent=2, default=float) + "\n")
    return EXIT_OK


# --------------------------------------------------------------------------- parser


def _sub(sub: Any, name: str, summary: str, description: str, examples: Sequence[str]) -> argparse.ArgumentParser:
    return sub.add_parser(  # type: ignore[no-any-return]
        name,
        help=summary,
        description=f"{summary[0].upper()}{summary[1:]}.\n\n{description}",
        epilog="examples:\n" + "\n".join(f"  {e}" for e in examples) + "\n\nExit codes: 0 success, 1 run failed, 2 bad input.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="couplersim",
        description="Train-collision and coupler energy-absorption simulator.",
        epilog="examples:\n"
        "  couplersim run scenarios/collision.toml\n"
        "  couplersim validate scenarios/collision.toml\n"
        "  couplersim example\n"
        "  couplersim COMMAND --help\n\n"
        "Exit codes: 0 success, 1 run failed, 2 bad input.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    run = _sub(
        sub,
        "run",
        "simulate a scenario file and write a results folder",
        "Loads SCENARIO (TOML, see docs/scenario-format.md), simulates it with a progress bar\n"
        "on stderr, and writes the results folder: summary.json, time series of cars,\n"
        "interfaces, elements and energy as CSV and Parquet, events.csv, a copy of the\n"
        "scenario, the run as a self-contained explicit scenario (scenario_explicit.toml)\n"
        "and model.json. The folder is written atomically (complete or not at all); an\n"
        "existing folder is left untouched unless --force.",
        [
            "couplersim run collision.toml                 # into results/<scenario name>",
            "couplersim run collision.toml --out out/c25 --force",
            "couplersim run collision.toml --solver rk4 --duration 0.5 --quiet",
        ],
    )
    run.add_argument("scenario", metavar="SCENARIO", help="scenario file (.toml)")
    run.add_argument("--out", metavar="DIR", help="results folder (default: results/<scenario name>)")
    run.add_argument("--force", action="store_true", help="replace an existing results folder (only once the new one is complete)")
    run.add_argument("--quiet", "-q", action="store_true", help="no progress bar, warnings or energy table; print only where the results went")
    run.add_argument("--solver", choices=["rk4", "dopri5"], help="integrator, overriding the scenario's [solver] method")
    run.add_argument("--duration", type=_positive, metavar="S", help="simulated time in s, overriding the scenario's duration")
    run.add_argument("--no-report", action="store_true", help="do not write the report (report.html, report.pdf, plots/)")
    run.add_argument("--decel-limit-g", type=_positive, metavar="G", help="assessment limit on the mean deceleration of a car, g (default 5, after EN 15227)")
    run.set_defaults(func=_cmd_run)

    rp = _sub(
        sub,
        "report",
        "write the HTML and PDF report of a results folder",
        "Reads RESULTS_DIR (summary.json, the time series, model.json) and writes report.html\n"
        "(self-contained: plots embedded, no external references), report.pdf and plots/*.png\n"
        "into it: the scenario, the energy table in the paper's form (Table 3), the\n"
        "crashworthiness assessment (strokes against capacity, car decelerations against the\n"
        "limit, energy per interface and component kind, solid contact, fractures), all plots,\n"
        "warnings, events and the solver's figures. Each file is replaced atomically. With\n"
        "another --decel-limit-g than the folder's, the assessment in summary.json is redone.",
        ["couplersim report results/heavy_collision_25kmh", "couplersim report results/c25 --decel-limit-g 3 --svg"],
    )
    rp.add_argument("results", metavar="RESULTS_DIR", help="results folder written by couplersim run")
    rp.add_argument("--decel-limit-g", type=_positive, metavar="G", help="limit on the mean deceleration of a car, g (default: the folder's, else 5)")
    rp.add_argument("--svg", action="store_true", help="also write every plot as SVG into plots/")
    rp.add_argument("--quiet", "-q", action="store_true", help="print only where the report went")
    rp.set_defaults(func=_cmd_report)

    cp = _sub(
        sub,
        "compare",
        "overlay and tabulate several runs (design variants, speed sweeps)",
        "Reads two or more results folders and writes a comparison folder (comparison.html,\n"
        "comparison.pdf, comparison.json, plots/): car speeds, force-stroke of the shared\n"
        "interfaces and energies of all runs overlaid; the energy split, peak forces, strokes,\n"
        "exceedances and decelerations of each run with the differences from the first run;\n"
        "for runs at different impact speeds, the end figures against the speed.",
        ["couplersim compare results/v1 results/v2 --out cmp", "couplersim compare results/c15 results/c20 results/c25 --out sweep --force"],
    )
    cp.add_argument("results", metavar="RESULTS_DIR", nargs="+", help="results folders (the first is the reference)")
    cp.add_argument("--out", metavar="DIR", default="comparison", help="comparison folder (default: comparison)")
    cp.add_argument("--force", action="store_true", help="replace an existing comparison folder")
    cp.set_defaults(func=_cmd_compare)

    val = _sub(
        sub,
        "validate",
        "check a scenario file without running it",
        "Loads SCENARIO, checks the model in the core, and prints a short description (trains,\n"
        "cars, interfaces, solver) and the warnings (implausible values). Exit 0 when valid,\n"
        "2 with a message naming the file and key when not. Changes nothing on disk.",
        ["couplersim validate collision.toml"],
    )
    val.add_argument("scenario", metavar="SCENARIO", help="scenario file (.toml)")
    val.set_defaults(func=_cmd_validate)

    sch = _sub(
        sub,
        "schema",
        "print the JSON Schema of scenario files",
        "Prints the JSON Schema of scenario and library files (stdout, or --out FILE).",
        ["couplersim schema", "couplersim schema --out scenario.schema.json"],
    )
    sch.add_argument("--out", metavar="FILE", help="write the schema to FILE instead of stdout")
    sch.add_argument("--force", action="store_true", help="replace --out FILE even if it is not a schema written by this command")
    sch.set_defaults(func=_cmd_schema)

    ex = _sub(
        sub,
        "example",
        "run the built-in 3-car example and print its energy balance",
        "Runs the built-in example (3 moving cars into 3 standing braked cars; illustrative\n"
        "component data) and prints the energy balance in kJ.",
        ["couplersim example", "couplersim example --speed-kmh 15 --solver rk4"],
    )
    ex.add_argument("--speed-kmh", type=_positive, default=10.0, help="impact speed, km/h (default 10)")
    ex.add_argument("--mass-t", type=_positive, default=45.0, help="mass of each car, t (default 45)")
    ex.add_argument("--t-end", type=_positive, default=3.0, help="simulated time, s (default 3.0)")
    ex.add_argument("--solver", choices=["dopri5", "rk4"], default="dopri5", help="integrator (default dopri5)")
    ex.set_defaults(func=_cmd_example)

    pt = _sub(
        sub,
        "paper-table",
        "compute the comparison table with the paper's results",
        "Runs the paper's scenarios and writes the table comparing couplersim with the\n"
        "published figures (couplersim.paper).",
        ["couplersim paper-table", "couplersim paper-table --out paper-table.md"],
    )
    pt.add_argument("--out", metavar="FILE", help="write the table to FILE")
    pt.add_argument("--force", action="store_true", help="replace --out FILE even if it is not a table written by this command")
    pt.set_defaults(func=_cmd_paper_table)

    be = _sub(
        sub,
        "bench",
        "run the benchmark suite and write bench.json",
        "Times the benchmark cases of issue 5 in this process (median of repeated runs) and\n"
        "prints a table with the targets: B1 the 25 km/h heavy collision (RK4 and dopri5 at\n"
        "the loosest settings keeping the energy balance error <= 1e-4), B2 the same model\n"
        "through benchmarks/scipy_reference.py side by side, B3 uniform trains of 10, 100 and\n"
        "1000 cars into a wall (cost per car per simulated second), B4 a batch of heavy-\n"
        "collision variants through simulate_many on one thread and on all cores. Writes the\n"
        "figures, the machine and the git commit as JSON. A full run takes minutes (it\n"
        "prints an estimate first); --runs reduces the B4 batch, --quick makes it all small.",
        [
            "couplersim bench                       # writes bench.json",
            "couplersim bench --runs 100 --out bench-100.json",
            "couplersim bench --quick --out /tmp/bench.json",
        ],
    )
    be.add_argument("--out", metavar="FILE", default="bench.json", help="JSON output file (default: bench.json)")
    be.add_argument("--force", action="store_true", help="replace --out FILE even if it is not a bench.json written by this command")
    be.add_argument("--quick", action="store_true", help="small and fast (a smoke test): one run each, 0.2 s of the heavy collision, B3 10 and 100 cars, B4 20 runs")
    be.add_argument("--repeat", type=_count, metavar="N", help="timed runs per case, the median is reported (default 3; --quick: 1)")
    be.add_argument("--runs", type=_count, metavar="N", help="size of the B4 batch (default 1000; --quick: 20)")
    be.set_defaults(func=_cmd_bench)

    fi = _sub(
        sub,
        "fit",
        "build a component model from rig test records",
        "Reads RECORDS (CSV rig records, or folders of them; format in docs/fitting.md), removes\n"
        "the zero offsets (pre-impact samples), low-pass filters them (zero-phase, --cutoff-hz),\n"
        "fits a component of KIND, re-simulates every rig test with it and prints the fit\n"
        "(peak force, stroke, energy, RMS force error along the stroke), writes overlay plots\n"
        "and the component as a library item (TOML + CSV, with its provenance).",
        [
            "couplersim fit rubber_buffer library/rig_records/rubber_buffer --out mylib/rubber.toml",
            "couplersim fit hydraulic_buffer library/rig_records/hydraulic_buffer --out mylib/hydraulic.toml --cutoff-hz 80",
            "couplersim fit deformation_tube library/rig_records/intermediate_coupler --series mylib/rubber.toml --out mylib/tube.toml",
            "couplersim fit car_body library/rig_records/car_body --out mylib/body.toml",
        ],
    )
    fi.add_argument("kind", choices=["rubber_buffer", "hydraulic_buffer", "deformation_tube", "car_body"], metavar="KIND",
                    help="rubber_buffer, hydraulic_buffer, deformation_tube or car_body")
    fi.add_argument("records", nargs="+", metavar="RECORDS", help="rig record CSV files or folders of them")
    fi.add_argument("--out", required=True, metavar="COMPONENT.toml", help="library item to write (its CSV goes next to it)")
    fi.add_argument("--cutoff-hz", type=float, metavar="HZ", help="low-pass cutoff (0: no filter; default per kind: rubber 200, hydraulic 100, tube and car body 1000)")
    fi.add_argument("--no-zero", action="store_true", help="do not remove zero offsets (records already zeroed)")
    fi.add_argument("--series", metavar="ITEM.toml", help="deformation_tube: a known item the records were taken through (e.g. the fitted rubber buffer)")
    fi.add_argument("--length-mm", type=_positive, metavar="MM", help="deformation_tube: design length to extend the plateau to (untested)")
    fi.add_argument("--v-max-mps", type=_positive, metavar="V", help="hydraulic_buffer: top of the map's velocity grid (default: the highest impact speed)")
    fi.add_argument("--plots", metavar="DIR", help="folder for the overlay PNGs (default: <out stem>_fit next to --out)")
    fi.add_argument("--no-plots", action="store_true", help="no plots")
    fi.add_argument("--json", metavar="FILE", help="also write the fit report and validation as JSON")
    fi.add_argument("--accept-poor-fit", action="store_true",
                    help="write the item even when the re-simulated tests miss a record by more than 10 %% (see docs/fitting.md)")
    fi.add_argument("--force", action="store_true", help="replace an existing item, --json file and plots (never an input)")
    fi.set_defaults(func=_cmd_fit)

    gu = _sub(
        sub,
        "gui",
        "start the web GUI (pre-processing, runs, post-processing) in the browser",
        "Starts a local web server on 127.0.0.1 and opens the browser: open or upload a\n"
        "scenario, edit trains, couplers, solver; browse and edit the component library; run\n"
        "(queued, with progress and cancel); read speeds, force-stroke, energy balance, the\n"
        "energy and assessment tables; download results; compare runs. Everything is served\n"
        "from the package (works offline). Runs, saved scenarios and edited components live in\n"
        "the workspace (--workdir). The HTTP API is at /openapi.json (docs/gui.md). Ctrl-C stops.",
        ["couplersim gui", "couplersim gui --port 8800 --no-browser", "couplersim gui --workdir ./gui-work"],
    )
    gu.add_argument("--port", type=int, default=8765, metavar="N", help="TCP port (default 8765)")
    gu.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1; others need --allow-remote)")
    gu.add_argument("--allow-remote", action="store_true", help="allow a non-loopback --host (anyone who can reach it can run simulations)")
    gu.add_argument("--no-browser", action="store_true", help="do not open a browser")
    gu.add_argument("--workdir", default="~/.couplersim/gui", metavar="DIR", help="workspace: runs/, library/ (user components), scenarios/ (default ~/.couplersim/gui)")
    gu.add_argument("--workers", type=_count, default=1, metavar="N", help="runs at a time (default 1)")
    gu.set_defaults(func=_cmd_gui)
    return p


def _version() -> str:
    try:
        from . import __version__

        return __version__
    except Exception:  # pragma: no cover - the extension is missing
        return "unknown"


def _scenario_error_type() -> type[BaseException] | None:
    import importlib

    try:
        err = getattr(importlib.import_module("couplersim.scenario"), "ScenarioError", None)
    except Exception:
        return None
    return err if isinstance(err, type) and issubclass(err, BaseException) else None


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "command", None) == "compare" and len(args.results) < 2:
        parser.error("compare needs at least two results folders")
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    from .errors import CouplerSimError, ModelError

    scenario_error = _scenario_error_type()
    bad_input: tuple[type[BaseException], ...] = (BadInput, FileExistsError, ModelError)
    if scenario_error is not None:
        bad_input = (scenario_error, *bad_input)
    try:
        return int(args.func(args))
    except bad_input as e:
        msg = str(e)
        source = getattr(args, "scenario", None)
        from_loader = scenario_error is not None and isinstance(e, scenario_error)
        if isinstance(e, ModelError) and not from_loader and source and Path(source).name not in msg:
            msg = f"{source}: {msg}"  # say which file the invalid model came from
        _err(msg)
        return EXIT_BAD_INPUT
    except CouplerSimError as e:
        print(f"couplersim: run failed: {e}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("couplersim: interrupted; nothing was written", file=sys.stderr)
        return EXIT_FAILED
    except OSError as e:
        _err(f"{e}; nothing was written")
        return EXIT_FAILED
    except Unavailable as e:
        _err(str(e))
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
