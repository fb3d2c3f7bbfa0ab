"""Component models from rig test records (issue 7; the method and formats: docs/fitting.md).

>>> from couplersim import fit
>>> recs = fit.read_records(["library/rig_records/rubber_buffer"])     # doctest: +SKIP
>>> f = fit.fit("rubber_buffer", recs, cutoff_hz=200)                   # doctest: +SKIP
>>> v = fit.validate_fit(f, plots="fit_plots")                          # doctest: +SKIP
>>> print(v.table())                                                    # doctest: +SKIP
>>> fit.write_component(f, "my_lib/rubber_fitted.toml", validation=v)   # doctest: +SKIP

* :func:`read_record` / :func:`read_records`: CSV records with units in the headers and the
  test's mass and impact speed as ``# key = value`` header lines; checked (units, sampling,
  gaps, sign conventions), a bad record raises :class:`couplersim.scenario.ScenarioError`.
* :func:`fit` (or ``fit_rubber_buffer``, ``fit_hydraulic_buffer``, ``fit_deformation_tube``,
  ``fit_car_body``): a :class:`Fit` with the model element and a report of what was done.
* :func:`validate_fit`: re-simulates each record's rig test with the fitted component.
* :func:`write_component`: a library item (TOML + CSV) with a ``[provenance]`` table.
* :mod:`couplersim.fit.synth`: synthetic records from known components (the test data).
"""

from .fitting import (
    DEFAULT_CUTOFF_HZ,
    KINDS,
    Fit,
    fit,
    fit_car_body,
    fit_deformation_tube,
    fit_hydraulic_buffer,
    fit_rubber_buffer,
)
from .output import write_component
from .records import RigRecord, read_record, read_records, write_record
from .rig import run_rig
from .signal import condition, lowpass
from .validation import Validation, validate_fit

__all__ = [
    "RigRecord", "read_record", "read_records", "write_record",
    "Fit", "fit", "fit_rubber_buffer", "fit_hydraulic_buffer", "fit_deformation_tube", "fit_car_body",
    "KINDS", "DEFAULT_CUTOFF_HZ", "validate_fit", "Validation", "write_component", "run_rig",
    "condition", "lowpass",
]
