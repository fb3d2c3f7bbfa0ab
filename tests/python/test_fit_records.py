"""Issue 7: the rig record reader says clearly what is wrong with a bad record."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from couplersim import fit as F
from couplersim.scenario import ScenarioError

GOOD = Path(__file__).resolve().parents[2] / "library" / "rig_records" / "rubber_buffer" / "rubber_buffer_2.3kmh.csv"


def _edit(tmp_path: Path, fn, name: str = "rec.csv") -> Path:  # type: ignore[no-untyped-def]
    lines = GOOD.read_text().splitlines()
    out = tmp_path / name
    out.write_text("\n".join(fn(lines)) + "\n")
    return out


def _header_index(lines: list[str]) -> int:
    return next(i for i, l in enumerate(lines) if l and not l.startswith("#"))


def _map_column(lines: list[str], col: int, fn) -> list[str]:  # type: ignore[no-untyped-def]
    """The record's lines with the text of column ``col`` of every data row replaced by
    ``fn(text)``."""
    h = _header_index(lines)
    return lines[: h + 1] + [",".join(fn(c) if i == col else c for i, c in enumerate(l.split(","))) for l in lines[h + 1:]]


def test_good_record() -> None:
    r = F.read_record(GOOD)
    assert r.mass == 20500.0 and abs(r.impact_speed - 2.3 / 3.6) < 1e-12
    assert r.headers == {"time": "time_s", "force": "force_kN", "displacement": "displacement_mm", "speed": "speed_kmh"}
    assert abs(r.sample_rate - 4000.0) < 1e-6 and not r.warnings


def test_other_units_are_accepted(tmp_path: Path) -> None:
    def fn(lines: list[str]) -> list[str]:
        h = _header_index(lines)
        out = lines[:h] + ["time_ms,force_N,displacement_m,speed_mps"]
        for l in lines[h + 1:]:
            t, f, x, v = (float(c) for c in l.split(","))
            out.append(f"{t * 1e3:.3f},{f * 1e3:.1f},{x / 1e3:.6f},{v / 3.6:.5f}")
        return out

    a, b = F.read_record(GOOD), F.read_record(_edit(tmp_path, fn))
    assert np.allclose(a.time, b.time) and np.allclose(a.force, b.force) and np.allclose(a.displacement, b.displacement, atol=1e-9)


def test_wrong_unit(tmp_path: Path) -> None:
    p = _edit(tmp_path, lambda L: [l.replace("force_kN", "force_mm") for l in L])
    with pytest.raises(ScenarioError) as e:
        F.read_record(p)
    assert e.value.key == "force_mm" and "'mm' is not a unit of force" in str(e.value) and str(p) in str(e.value)
    assert "force_kN or force_N" in str(e.value)


def test_unknown_unit(tmp_path: Path) -> None:
    p = _edit(tmp_path, lambda L: [l.replace("force_kN", "force_lbf") for l in L])
    with pytest.raises(ScenarioError, match="unknown column") as e:
        F.read_record(p)
    assert e.value.key == "force_lbf"


def test_missing_column(tmp_path: Path) -> None:
    def fn(lines: list[str]) -> list[str]:
        return [",".join(l.split(",")[:1] + l.split(",")[2:]) if not l.startswith("#") else l for l in lines]

    with pytest.raises(ScenarioError, match="the column for force is missing") as e:
        F.read_record(_edit(tmp_path, fn))
    assert "force_kN or force_N" in str(e.value)


def test_non_monotonic_time(tmp_path: Path) -> None:
    def fn(lines: list[str]) -> list[str]:
        h = _header_index(lines)
        lines[h + 101], lines[h + 102] = lines[h + 102], lines[h + 101]
        return lines

    with pytest.raises(ScenarioError, match="time must increase strictly") as e:
        F.read_record(_edit(tmp_path, fn))
    assert e.value.row == 102 and e.value.key == "time_s" and e.value.line is not None


def test_gap_in_sampling(tmp_path: Path) -> None:
    def fn(lines: list[str]) -> list[str]:
        h = _header_index(lines)
        return lines[: h + 200] + lines[h + 210:]

    with pytest.raises(ScenarioError, match="a gap of 2.75 ms") as e:
        F.read_record(_edit(tmp_path, fn))
    assert e.value.row == 200 and "samples are missing" in str(e.value)


def test_reversed_force_sign_is_named_and_can_be_declared(tmp_path: Path) -> None:
    def flip(lines: list[str]) -> list[str]:
        return _map_column(lines, 1, lambda c: f"{-float(c):.2f}")

    p = _edit(tmp_path, flip)
    with pytest.raises(ScenarioError, match="force_sign = -1") as e:
        F.read_record(p)
    assert e.value.key == "force_kN" and "mostly negative" in str(e.value)
    q = _edit(tmp_path, lambda L: ["# force_sign = -1"] + flip(L), "declared.csv")
    assert np.allclose(F.read_record(q).force, F.read_record(GOOD).force)


def test_missing_mass(tmp_path: Path) -> None:
    p = _edit(tmp_path, lambda L: [l for l in L if not l.startswith("# mass_t")])
    with pytest.raises(ScenarioError) as e:
        F.read_record(p)
    assert e.value.key == "mass" and "mass_t or mass_kg" in str(e.value) and "header lines" in str(e.value)


def test_header_key_without_unit(tmp_path: Path) -> None:
    p = _edit(tmp_path, lambda L: [l.replace("# impact_speed_kmh", "# impact_speed") for l in L])
    with pytest.raises(ScenarioError, match="impact_speed_kmh or impact_speed_mps") as e:
        F.read_record(p)
    assert e.value.line is not None


def test_not_a_number(tmp_path: Path) -> None:
    def fn(lines: list[str]) -> list[str]:
        h = _header_index(lines)
        c = lines[h + 5].split(",")
        c[2] = "n/a"
        lines[h + 5] = ",".join(c)
        return lines

    with pytest.raises(ScenarioError, match="not a number") as e:
        F.read_record(_edit(tmp_path, fn))
    assert e.value.row == 5 and e.value.value == "n/a"


def test_no_pre_impact_part(tmp_path: Path) -> None:
    def fn(lines: list[str]) -> list[str]:
        h = _header_index(lines)
        return lines[: h + 1] + lines[h + 81:]  # the 20 ms before the impact cut off

    r = F.read_record(_edit(tmp_path, fn))
    with pytest.raises(ScenarioError, match="zero offsets cannot be taken"):
        F.condition(r, 200.0)
    F.condition(r, 200.0, zero=False)  # explicitly off: accepted


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="does not exist"):
        F.read_record(tmp_path / "none.csv")


@pytest.mark.parametrize("edit, why", [
    (lambda l: l.replace("time_s,force_kN,", "time_s,force_N,"), "J, 0.001002 x the kinetic energy 4184 J"),
    (lambda l: l.replace(",displacement_mm,", ",displacement_m,"), "e+06 J, 1002 x the kinetic energy 4184 J"),
    (lambda l: l.replace("# mass_t = 20.5", "# mass_kg = 20.5"), "J, 1002 x the kinetic energy 4.184 J"),
])
def test_energy_balance_catches_a_wrong_unit(tmp_path: Path, edit, why: str) -> None:  # type: ignore[no-untyped-def]
    # review: a wrong unit made a nonsense item (K_eq 0.10 kN/mm, solid onset 68 m). The work
    # up to the largest stroke must be the test mass's kinetic energy (shipped records: within 1.1 %)
    p = _edit(tmp_path, lambda L: [edit(l) for l in L])
    with pytest.raises(ScenarioError, match="energy balance") as e:
        F.read_record(p)
    msg = str(e.value)
    assert str(p) in msg and why in msg and "within 30 %" in msg and "a wrong unit" in msg and "mass" in msg


def test_a_dead_displacement_channel_is_named(tmp_path: Path) -> None:
    p = _edit(tmp_path, lambda lines: _map_column(lines, 2, lambda c: "0.600"))
    with pytest.raises(ScenarioError, match="energy balance") as e:
        F.read_record(p)
    assert str(p) in str(e.value) and "is 0 J, 0 x the kinetic energy" in str(e.value)


def _synth_with_displacement(tmp_path: Path, fn, offset: float = 0.0) -> Path:  # type: ignore[no-untyped-def]
    from couplersim.fit import synth
    from couplersim.scenario import Library

    s = synth.Sensors(displacement_offset=offset)
    p = synth.synthesize(synth.RigTest("rubber_buffer", 20.5e3, 2.3 / 3.6, 0.14, 4000.0, s),
                         Library(env=False).node("rubber_buffer"), tmp_path, 1)
    out = _map_column(p.read_text().splitlines(), 2, lambda c: f"{fn(float(c)):.3f}")
    p.write_text("\n".join(out) + "\n")
    return p


def test_signs_are_judged_after_the_zero_offset(tmp_path: Path) -> None:
    # review: a correct sensor reading -30 mm at rest was refused as reversed, and a reversed
    # sensor reading +30 mm at rest was accepted (and fitted to nonsense)
    ok = _synth_with_displacement(tmp_path / "a", lambda x: x, offset=-30e-3)
    c = F.condition(F.read_record(ok), 200.0)
    assert abs(c.report["displacement_offset_mm"] + 30.0) < 0.1 and abs(float(c.displacement.max()) - 22.9e-3) < 0.2e-3
    rev = _synth_with_displacement(tmp_path / "b", lambda x: 30.0 - x)
    with pytest.raises(ScenarioError, match="displacement_sign = -1") as e:
        F.read_record(rev)
    assert "mostly negative relative to its reading before the impact" in str(e.value) and e.value.key == "displacement_mm"


@pytest.mark.parametrize("fs", [40e3, 200e3, 48e3])
def test_write_record_keeps_the_time_base(tmp_path: Path, fs: float) -> None:
    # review: times were written with 5 decimals: 25 us intervals read back as 20 and 30 us,
    # a 200 kHz record not at all
    t = np.arange(-0.002, 0.01, 1 / fs)
    x = np.clip(t, 0.0, None)
    p = F.write_record(tmp_path / "r.csv", t, 1e6 * x, x, None, 100.0, 1.0)  # 50 J: the work to 10 mm
    r = F.read_record(p)
    assert np.allclose(np.diff(r.time), 1 / fs, rtol=2e-3, atol=0) and not r.warnings


def test_write_record_keeps_five_decimals_where_they_suffice(tmp_path: Path) -> None:
    # the shipped records (1 to 10 kHz) are written as before
    t = np.arange(-0.002, 0.01, 1e-4)
    x = np.clip(t, 0.0, None)
    p = F.write_record(tmp_path / "r.csv", t, 1e6 * x, x, None, 100.0, 1.0)
    assert p.read_text().splitlines()[-1].startswith("0.00990,")
