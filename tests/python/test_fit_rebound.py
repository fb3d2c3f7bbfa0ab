"""A rubber buffer cannot be fitted from records that end before the rebound (review finding:
the unloading curve defaulted to zero, the model absorbed 67 % more than the record)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from couplersim import fit as F
from couplersim.scenario import ScenarioError

SRC = Path(__file__).resolve().parents[2] / "library" / "rig_records" / "rubber_buffer" / "rubber_buffer_7.0kmh.csv"


def _cut(tmp_path: Path, extra: int) -> Path:
    i = int(np.argmax(F.read_record(SRC).displacement))
    lines = SRC.read_text().splitlines()
    h = next(k for k, l in enumerate(lines) if not l.startswith("#"))
    p = tmp_path / f"cut_{extra}.csv"
    p.write_text("\n".join(lines[: h + 1 + i + extra]) + "\n")
    return p


@pytest.mark.parametrize("extra", [2, 30])
def test_records_without_rebound_are_refused(tmp_path: Path, extra: int) -> None:
    p = _cut(tmp_path, extra)
    with pytest.raises(ScenarioError, match="no record shows the rubber's unloading") as e:
        F.fit("rubber_buffer", [F.read_record(p)])
    assert str(p) in str(e.value)


def test_a_cut_record_among_complete_ones_is_left_out_of_the_unloading(tmp_path: Path) -> None:
    full = F.fit("rubber_buffer", [F.read_record(SRC)]).element
    f = F.fit("rubber_buffer", [F.read_record(SRC), F.read_record(_cut(tmp_path, 30))])
    assert "ends before the contact" in f.report["per_record"][1]["rebound"]
    assert np.allclose(f.element.unloading, full.unloading, rtol=0.02, atol=5e3)
