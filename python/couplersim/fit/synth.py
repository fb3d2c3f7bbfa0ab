"""Synthetic rig records: a known component's rig tests, simulated and "measured".

Each test is simulated (:func:`couplersim.fit.rig.run_rig`) from ``pre_impact`` s before the
impact, sampled at ``sample_rate_hz``, and measured with a load cell and a displacement
transducer that have a zero offset and Gaussian noise, and a speed sensor with noise. The
generator settings are written into the record's header (``synthetic = {...}``) so that a
record says where it came from. Seeded: the same call gives the same records.

``python -m couplersim.fit.synth`` (or ``scripts/make_rig_records.py``) rewrites
``library/rig_records/`` — the paper's component tests (Table 1) made from the reference
library, which are also the round-trip test data (the truth is ``library/reference``).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import Node, _Element
from .records import write_record
from .rig import run_rig


@dataclass
class Sensors:
    """Sensor imperfections: zero offsets and noise standard deviations (SI)."""

    force_offset: float = 4.0e3
    force_noise: float = 2.0e3
    displacement_offset: float = 0.6e-3
    displacement_noise: float = 0.05e-3
    speed_noise: float = 0.01
    speed: bool = True


@dataclass
class RigTest:
    """One test to synthesise: the component (a library item name), mass (kg), speed (m/s)."""

    component: str
    mass: float
    speed: float
    duration: float
    sample_rate_hz: float
    sensors: Sensors = field(default_factory=Sensors)
    pre_impact: float = 0.02
    folder: str = ""

    @property
    def name(self) -> str:
        return f"{self.component}_{self.speed * 3.6:.1f}kmh"


def synthesize(test: RigTest, component: Node, out_dir: Path, seed: int) -> Path:
    """Simulate ``test`` with ``component``, add the sensor imperfections, write the CSV."""
    dt = 1.0 / test.sample_rate_hz
    run = run_rig(component, test.mass, test.speed, test.duration, pre_impact=test.pre_impact, output_dt=dt)
    rng = np.random.default_rng(seed)
    s = test.sensors
    n = len(run.time)
    force = run.force + s.force_offset + rng.normal(0.0, s.force_noise, n)
    disp = run.stroke + s.displacement_offset + rng.normal(0.0, s.displacement_noise, n)
    speed = run.speed + rng.normal(0.0, s.speed_noise, n) if s.speed else None
    meta = {
        "component": test.component,
        "kind": component.kind if isinstance(component, _Element) else "assembly",
        "test": test.name,
        "rig": "test mass towed into the fixed rig wall",
        "force_sensor": "load cell at the rig wall",
        "displacement_sensor": "stroke of the component (head to wall)",
        "synthetic": {
            "truth": f"library/reference/{test.component}.toml",
            "sample_rate_hz": float(test.sample_rate_hz),
            "force_offset_kN": s.force_offset / 1e3,
            "force_noise_kN": s.force_noise / 1e3,
            "displacement_offset_mm": s.displacement_offset * 1e3,
            "displacement_noise_mm": s.displacement_noise * 1e3,
            "speed_noise_kmh": round(s.speed_noise * 3.6, 6) if s.speed else 0.0,
            "seed": seed,
        },
    }
    if s.speed:
        meta["speed_sensor"] = "speed of the test mass"
    out_dir.mkdir(parents=True, exist_ok=True)
    return write_record(
        out_dir / f"{test.name}.csv", run.time, force, disp, speed, test.mass, test.speed, meta,
        comment="synthetic: simulated from a known component with sensor offsets and noise "
        "(couplersim.fit.synth)",
    )


KMH = 1 / 3.6

#: The paper's component tests (Table 1), plus a car-body crush test for the collapse curve.
PAPER_TESTS: list[RigTest] = (
    [RigTest("rubber_buffer", 20.5e3, v * KMH, 0.14, 4000.0, folder="rubber_buffer") for v in (2.3, 3.2, 4.1, 5.0, 6.0, 7.0)]
    + [RigTest("hydraulic_buffer", 81.1e3, v * KMH, 0.55, 1000.0, folder="hydraulic_buffer") for v in (2.0, 2.7, 3.4, 4.1, 4.8, 5.6)]
    + [RigTest("intermediate_coupler", 20.5e3, 14.7 * KMH, 0.2, 10000.0, folder="intermediate_coupler")]
    + [RigTest("car_body_end", 40.0e3, 25.0 * KMH, 0.08, 10000.0, folder="car_body",
               sensors=Sensors(force_offset=30e3, force_noise=20e3, displacement_offset=0.8e-3, displacement_noise=0.05e-3))]
)


def default_out() -> Path:
    return Path(__file__).resolve().parents[3] / "library" / "rig_records"


def make_paper_records(out: Path | None = None, seed: int = 7) -> list[Path]:
    """Write the paper's component tests from the reference library into ``out`` (default
    ``library/rig_records``), one sub-folder per component."""
    from ..scenario import Library

    lib = Library(env=False)
    out = out or default_out()
    paths = []
    for i, t in enumerate(PAPER_TESTS):
        paths.append(synthesize(t, lib.node(t.component), out / t.folder, seed + i))
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Write the synthetic rig records of the paper's component tests.")
    ap.add_argument("--out", type=Path, default=None, help="folder (default: library/rig_records)")
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args(argv)
    for p in make_paper_records(a.out, a.seed):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
