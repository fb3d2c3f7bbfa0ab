"""The ``couplersim`` command line.

Exit codes: 0 success, 1 the run failed (stopped early, cancelled, internal error), 2 bad
input (bad arguments or an invalid model).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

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
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="couplersim",
        description="Train-collision and coupler energy-absorption simulator.",
        epilog="Exit codes: 0 success, 1 run failed, 2 bad input.",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    ex = sub.add_parser(
        "example",
        help="run the built-in 3-car example and print its energy balance",
        description="Run the built-in example (3 moving cars into 3 standing braked cars; "
        "illustrative component data) and print the energy balance in kJ.",
    )
    ex.add_argument("--speed-kmh", type=_positive, default=10.0, help="impact speed, km/h (default 10)")
    ex.add_argument("--mass-t", type=_positive, default=45.0, help="mass of each car, t (default 45)")
    ex.add_argument("--t-end", type=_positive, default=3.0, help="simulated time, s (default 3.0)")
    ex.add_argument("--solver", choices=["dopri5", "rk4"], default="dopri5", help="integrator (default dopri5)")
    ex.set_defaults(func=_cmd_example)
    return p


def _version() -> str:
    try:
        from . import __version__

        return __version__
    except Exception:  # pragma: no cover - the extension is missing
        return "unknown"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    from .errors import CouplerSimError, ModelError

    try:
        return int(args.func(args))
    except ModelError as e:
        print(f"couplersim: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CouplerSimError as e:
        print(f"couplersim: run failed: {e}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("couplersim: interrupted", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
