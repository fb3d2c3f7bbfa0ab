"""The couplersim command line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from couplersim import cli


def test_example_prints_energy_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["example"]) == 0
    out = capsys.readouterr().out
    for label in ("initial kinetic energy", "final kinetic energy", "absorbed by couplers", "absorbed by car bodies", "dissipated by friction", "balance error"):
        assert label in out
    assert "520.83" in out  # kJ: 3 × 45 t at 10 km/h


def test_help_and_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as ei:
        cli.main(["--help"])
    assert ei.value.code == 0
    assert "example" in capsys.readouterr().out
    with pytest.raises(SystemExit) as ei:
        cli.main(["example", "--speed-kmh", "-3"])
    assert ei.value.code == 2
    with pytest.raises(SystemExit) as ei:
        cli.main(["nonsense"])
    assert ei.value.code == 2
    assert cli.main([]) == 2


def test_failed_run_exits_1(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import couplersim

    def boom(*a: object, **k: object) -> None:
        raise couplersim.SimulationError("run stopped at t = 0.1 s")

    monkeypatch.setattr(couplersim, "simulate", boom)
    assert cli.main(["example"]) == 1
    assert "run failed" in capsys.readouterr().err


def test_console_script_installed() -> None:
    exe = Path(sys.executable).with_name("couplersim")
    if not exe.exists():
        pytest.skip("the couplersim console script is not installed in this environment")
    p = subprocess.run([str(exe), "example", "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "--speed-kmh" in p.stdout


def test_single_file_outputs_do_not_replace_a_users_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # schema, paper-table and bench --out FILE replaced any existing file
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    for argv in (["schema"], ["paper-table"], ["bench", "--quick"]):
        assert cli.main([*argv, "--out", str(notes)]) == cli.EXIT_BAD_INPUT, argv
        assert "exists and is not" in capsys.readouterr().err and notes.read_text() == "my notes\n"
    assert cli.main(["schema", "--out", str(tmp_path)]) == cli.EXIT_BAD_INPUT  # a folder
    # an earlier output of the command is replaced; anything else with --force
    schema = tmp_path / "s.json"
    assert cli.main(["schema", "--out", str(schema)]) == cli.EXIT_OK
    assert cli.main(["schema", "--out", str(schema)]) == cli.EXIT_OK
    assert cli.main(["schema", "--out", str(notes), "--force"]) == cli.EXIT_OK and '"$schema"' in notes.read_text()
