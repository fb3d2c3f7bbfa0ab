"""The hydraulic buffer fitted from records without a speed channel (found in review).

Without a speed channel the stroke velocity was the derivative of the filtered displacement
(np.gradient over the whole record). It straddled the impact (half the approach speed at the
sample before it, 0.70 against 1.55 m/s, and 1.47 at the impact sample), and in the contact
the filter's start-up transient, pinned to the first, noisy contact sample, moved the velocity
by up to 4 % at the strokes the map's s = 0 column is read from (0.525 against 0.546 m/s in
the 2.0 km/h test). The velocity is now the impact speed less the impulse of the force since
the impact, scaled to stop at the largest stroke (signal._velocity_without_speed_channel).

The paper's six 1 kHz hydraulic tests (81.1 t at 2.0 ... 5.6 km/h, the shipped records' sensors)
without a speed channel, seeds 100..105 (measured; error = (fitted - truth) / max(truth, 100 kN)
over the tested map nodes):

                                         before    after    with a speed channel
  stroke-0 column, largest map error     6.4 %     1.6 %    1.4 %
  peak force, worst record (validation)  4.1 %     0.38 %   0.72 %
  velocity 1 ms after the impact          1.47      1.551    1.545   (truth 1.547 m/s)

With other seeds (200.., 300.., 400..) the stroke-0 error (moving columns) was 4.7, 4.4, 5.5 %
before and 3.0, 2.8, 1.0 % after.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from couplersim import fit as F
from couplersim.fit import synth
from couplersim.scenario import Library

SPEEDS_KMH = (2.0, 2.7, 3.4, 4.1, 4.8, 5.6)


@pytest.fixture(scope="module")
def no_speed(tmp_path_factory: pytest.TempPathFactory) -> tuple[F.Fit, Library]:
    lib = Library(env=False)
    out = tmp_path_factory.mktemp("hyd_nospeed")
    node = lib.node("hydraulic_buffer")
    paths = [synth.synthesize(synth.RigTest("hydraulic_buffer", 81.1e3, v / 3.6, 0.55, 1000.0, synth.Sensors(speed=False)),
                              node, out, 100 + i) for i, v in enumerate(SPEEDS_KMH)]
    recs = F.read_records(paths)
    assert all(r.speed is None for r in recs)
    return F.fit("hydraulic_buffer", recs), lib


def _truth(tr, s: float, v: float) -> float:  # type: ignore[no-untyped-def]
    col = [np.interp(s, tr.stroke, row) for row in tr.force]
    return float(np.interp(v, tr.velocity, col))


def test_the_stroke_zero_column_is_not_biased_without_a_speed_channel(no_speed: tuple[F.Fit, Library]) -> None:
    f, lib = no_speed
    tr, el, tested = lib.node("hydraulic_buffer"), f.element, np.array(f.tested)
    err = [abs(el.force[j][0] - _truth(tr, 0.0, v)) / max(_truth(tr, 0.0, v), 100e3)
           for j, v in enumerate(el.velocity) if tested[j, 0]]
    assert len(err) >= 8
    assert max(err) < 0.025            # was 6.4 %; 1.4 % with a speed channel


def test_the_velocity_starts_at_the_impact_speed(no_speed: tuple[F.Fit, Library]) -> None:
    f, _ = no_speed
    for c in f.conditioned:
        i, v0 = c.impact_index, c.record.impact_speed
        # the first impact sample: the mass has slowed by F/m only (under 1 % in that ms here;
        # it was 1.47 against 1.55 m/s)
        assert abs(c.velocity[i] - v0) < 0.01 * v0
        assert np.all(np.diff(c.velocity[i - 1:i + 20]) <= 0)
        assert c.report["velocity"].startswith("impact speed less the impulse")
        assert abs(c.report["velocity_check_stroke_ratio"] - 1.0) < 0.01


def test_the_peak_force_is_reproduced_without_a_speed_channel(no_speed: tuple[F.Fit, Library]) -> None:
    f, _ = no_speed
    w = F.validate_fit(f).worst()
    assert w["peak_force"] < 0.015    # was 4.1 %
    assert w["rms_force_share"] < 0.02 and w["max_stroke"] < 0.01
