"""The sweep behind the train-case calibration of the deformation tubes (a record, not a test).

The rig tests fix the tubes' trigger (867 kN) and plateau (824 kN) up to the tested 180 mm; the
paper gives nothing beyond. This script varies the two untested parameters of
reconstruct.py, the tubes' second stage (force at the end of the 400 mm stroke relative to the
plateau) and the end-coupler tube's force factor, runs the paper's two train cases for each pair
(dopri5, rtol 1e-6) and prints the energy categories against Tables 2 and 3:

    .venv/bin/python library/reference/sweep_train_calibration.py --stage 1 1.6 2 --end 1.15 1.45 1.8

reconstruct.py's TUBE_SECOND_STAGE and END_TUBE_FACTOR hold the values chosen from it.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO / "python"))

import couplersim as cs  # noqa: E402
from couplersim import paper  # noqa: E402
from couplersim.scenario import loads  # noqa: E402

INTER_PLATEAU_KN = float((HERE / "tube_plateau.csv").read_text().splitlines()[1].split(",")[1])
TESTED_MM, LENGTH_MM, TRIGGER_KN = 180.0, 400.0, 867.0
CASES = {"verification_15kmh": paper.PAPER_TABLE_2, "heavy_collision_25kmh": paper.PAPER_TABLE_3}


def write_tubes(folder: Path, stage: float, end: float) -> None:
    """Library items overriding the reference tubes (the first library folder wins)."""
    for name, factor in (("intermediate_tube", 1.0), ("end_tube_400", end)):
        f = INTER_PLATEAU_KN * factor
        rows = [(0.0, f), (TESTED_MM, f), (LENGTH_MM, stage * f)]
        (folder / f"{name}.csv").write_text("stroke_mm,force_kN\n" + "".join(f"{x},{y}\n" for x, y in rows))
        (folder / f"{name}.toml").write_text(
            f'kind = "deformation_tube"\nk_kN_per_mm = 400.0\ntrigger_force_kN = {TRIGGER_KN * factor}\nplateau = "{name}.csv"\n'
        )


def run_case(case: str, folder: Path) -> dict[str, float]:
    path = REPO / "scenarios" / "paper" / f"{case}.toml"
    text = path.read_text().replace(
        "schema_version = 1", f'schema_version = 1\nlibrary = ["{folder}", "{HERE}"]', 1
    )
    sc = loads(text, file=path)
    s = cs.simulate(sc.model, **{**sc.options, "solver": "dopri5", "rtol": 1e-6, "atol": 1e-9}).summary
    e = paper.energy_kj(s)
    e["peak_kN"] = max(i["peak_force_n"] for i in s["interfaces"]) / 1e3
    e["max_stroke_mm"] = max(i["max_deflection_m"] for i in s["interfaces"]) * 1e3
    e["exceeded"] = sum(1 for x in s["elements"] if x["limit_exceeded"])
    return e


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stage", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--end", type=float, nargs="+", default=[1.15, 1.45])
    args = ap.parse_args()
    cols = ("final", "buffers", "car_bodies", "brakes")
    print("| stage | end | case | " + " | ".join(f"{c} kJ (paper)" for c in cols) + " | peak kN | max stroke mm | exceeded |")
    print("|" + " --- |" * (len(cols) + 6))
    for stage, end in itertools.product(args.stage, args.end):
        with tempfile.TemporaryDirectory() as tmp:
            write_tubes(Path(tmp), stage, end)
            for case, ref in CASES.items():
                e = run_case(case, Path(tmp))
                cells = " | ".join(f"{e[c]:.1f} ({ref[c]:.1f})" for c in cols)
                print(f"| {stage:g} | {end:g} | {case} | {cells} | {e['peak_kN']:.0f} | {e['max_stroke_mm']:.0f} | {e['exceeded']} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
