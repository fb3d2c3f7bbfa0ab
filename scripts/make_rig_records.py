#!/usr/bin/env python3
"""Regenerate library/rig_records/: synthetic rig records of the paper's component tests, made
from the reference library with sensor offsets and noise (seeded). See docs/fitting.md.

    .venv/bin/python scripts/make_rig_records.py [--out DIR] [--seed N]
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from couplersim.fit.synth import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
