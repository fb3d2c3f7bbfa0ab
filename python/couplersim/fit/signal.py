"""Conditioning of rig signals: zero-offset removal and a zero-phase low-pass filter.

Nothing here runs silently: :func:`condition` returns what it did (the offsets removed, the
filter's cutoff and order, the impact time) so the fitted component's provenance can state it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..scenario._errors import MISSING as MISSING_VALUE
if TYPE_CHECKING:  # (records imports this module)
    from .records import RigRecord


def butter2(cutoff_hz: float, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Second-order Butterworth low-pass (bilinear transform, pre-warped): (b, a)."""
    wc = math.tan(math.pi * cutoff_hz / fs_hz)
    k1 = math.sqrt(2.0) * wc
    k2 = wc * wc
    a0 = 1.0 + k1 + k2
    b = np.array([k2, 2 * k2, k2]) / a0
    a = np.array([1.0, 2 * (k2 - 1.0) / a0, (1.0 - k1 + k2) / a0])
    return b, a


def _lfilter(b: np.ndarray, a: np.ndarray, x: np.ndarray, zi_scale: float) -> np.ndarray:
    # direct form II transposed, started in the steady state of the first value
    y = np.empty_like(x)
    # steady-state initial conditions for a constant input zi_scale (DC gain g = 1)
    g = b.sum() / a.sum()
    z1 = zi_scale * (g - b[0])
    z2 = zi_scale * (b[2] - a[2] * g)
    for n, xn in enumerate(x):
        yn = b[0] * xn + z1
        z1 = b[1] * xn - a[1] * yn + z2
        z2 = b[2] * xn - a[2] * yn
        y[n] = yn
    return y


def lowpass(x: np.ndarray, cutoff_hz: float, fs_hz: float, passes: int = 1) -> np.ndarray:
    """Zero-phase low-pass: a 2nd-order Butterworth run forward and backward (``filtfilt``,
    4th order in effect, -6 dB at ``cutoff_hz``), with odd reflection padding at both ends so
    the ends do not ring. ``passes`` repeats it."""
    x = np.asarray(x, dtype=float)
    if not cutoff_hz:
        return x.copy()
    if not (0 < cutoff_hz < 0.5 * fs_hz):
        raise ValueError(f"low-pass cutoff {cutoff_hz!r} Hz is not between 0 and half the sampling rate ({0.5 * fs_hz:g} Hz)")
    b, a = butter2(cutoff_hz, fs_hz)
    pad = min(len(x) - 1, max(12, int(3 * fs_hz / cutoff_hz)))
    for _ in range(passes):
        ext = np.concatenate([2 * x[0] - x[pad:0:-1], x, 2 * x[-1] - x[-2:-pad - 2:-1]])
        y = _lfilter(b, a, ext, ext[0])
        y = _lfilter(b, a, y[::-1], y[-1])[::-1]
        x = y[pad:pad + len(x)]
    return x


@dataclass
class Conditioned:
    """A record after conditioning (SI): filtered force, displacement, stroke velocity; and
    what was done to it (``report``)."""

    record: RigRecord
    time: np.ndarray
    force: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    #: force and displacement with only the offsets removed (no filter)
    force_raw: np.ndarray
    displacement_raw: np.ndarray
    impact_index: int
    report: dict[str, Any] = field(default_factory=dict)

    @property
    def contact(self) -> np.ndarray:
        """Indices of the samples from the impact on."""
        return np.arange(self.impact_index, len(self.time))


#: the force threshold that marks the impact, as a share of the record's peak force
IMPACT_THRESHOLD = 0.03


#: consecutive samples above the threshold that make an impact (one noisy sample does not)
IMPACT_RUN = 3
#: samples at the start of a record that give the force baseline and its noise (condition()
#: asks for at least as many before the impact)
BASELINE_SAMPLES = 10


def pre_impact_samples(i_imp: int, fs: float) -> int:
    """How many samples of a record lie before the impact at sample ``i_imp``, less a safety
    margin of 2 ms: those its zero offsets are taken from."""
    return max(0, i_imp - max(1, int(round(0.002 * fs))))


def work(x: np.ndarray, f: np.ndarray) -> float:
    """The work of force ``f`` along displacement ``x``, ∫F dx by trapezoids, J."""
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))


def impact_index(force: np.ndarray, threshold: float = IMPACT_THRESHOLD) -> int:
    """First sample of the first run of IMPACT_RUN samples whose force rises above the baseline
    (the median of the record's first BASELINE_SAMPLES) by more than ``threshold`` x the peak
    rise and by more than 5 noise deviations. The noise comes from the sample-to-sample
    differences, so a slope does not count as noise; a record whose first samples already rise
    (it starts after the impact) gives 0."""
    base = force[:BASELINE_SAMPLES]
    d = np.diff(base)
    sigma = 1.4826 * float(np.median(np.abs(d - np.median(d)))) / math.sqrt(2.0)
    half = len(base) // 2
    if float(np.median(base[half:]) - np.median(base[:half])) > 5.0 * sigma:
        return 0
    baseline = float(np.median(base))
    level = max(threshold * (float(np.max(force)) - baseline), 5.0 * sigma)
    above = force - baseline > level
    run = np.convolve(above.astype(int), np.ones(IMPACT_RUN, dtype=int), mode="valid")
    idx = np.nonzero(run == IMPACT_RUN)[0]
    return int(idx[0]) if len(idx) else 0


def _velocity_without_speed_channel(rec: RigRecord, force: np.ndarray, x: np.ndarray,
                                    i_imp: int) -> tuple[np.ndarray, str, float | None]:
    """The stroke velocity of a record without a speed channel: (velocity, how, check).

    At the impact the stroke velocity is the test mass's approach speed (the header's impact
    speed), and during the contact the mass is slowed by the force at the wall alone, so its
    speed is v0 - J(t)/m with J the impulse of the force since the impact. The impulse is the
    running trapezoid integral of the force with the offsets removed (unfiltered: an integral
    needs no filter), from the last sample before the impact (the contact begins between it
    and the first impact sample). It is scaled so that the velocity is zero at the largest
    stroke (where the stroke reverses), v = v0 (1 - J(t) / J(t_max)): the mass and the load
    cell's gain then do not enter. Before the impact the stroke does not move (the derivative
    of the filtered approach). ``check`` = the stroke this velocity travels from the impact to
    the largest stroke over the measured largest stroke (1 for a consistent record).

    The derivative of the filtered displacement is not used in the contact: differentiating
    across the impact (central differences straddling it) halves the velocity at the first
    samples, and differentiating the contact alone still takes the filter's start-up
    transient, pinned to the first, noisy contact sample, at the very strokes where the map's
    s = 0 column is read (the stroke-0 map error of the 1 kHz hydraulic tests without a speed
    channel was up to 6.4 %, now 1.6 %; tests/python/test_fit_hydraulic_speed.py). It is the
    fallback for a record that starts at the impact (no sample before it) or whose impulse to
    the largest stroke is not positive."""
    t = rec.time.astype(float)
    n = len(t)
    v = np.zeros(n)
    if i_imp < 1 or n - i_imp < 3:
        return np.gradient(x, t), "derivative of the filtered displacement (the record has no sample before the impact)", None
    if i_imp >= 2:
        v[:i_imp] = np.gradient(x[:i_imp], t[:i_imp])
    j0 = i_imp - 1
    seg = force[j0:]
    J = np.concatenate([[0.0], np.cumsum(0.5 * (seg[1:] + seg[:-1]) * np.diff(t[j0:]))])
    i_max = i_imp + int(np.argmax(x[i_imp:]))
    j_max = float(J[i_max - j0])
    if not j_max > 0:
        v[i_imp:] = np.gradient(x[i_imp:], t[i_imp:], edge_order=2)
        return v, "derivative of the filtered displacement from the impact on (the impulse to the largest stroke is not positive)", None
    v0 = float(rec.impact_speed)
    v[j0:] = v0 * (1.0 - J / j_max)
    travel = float(np.sum(0.5 * (v[j0 + 1:i_max + 1] + v[j0:i_max]) * np.diff(t[j0:i_max + 1])))
    xs = float(x[i_max] - x[j0])
    check = round(travel / xs, 4) if xs > 0 else None
    how = ("impact speed less the impulse of the force since the impact, scaled to stop at the largest stroke: "
           f"v = v0 (1 - J(t)/J(t_max)), v0 = {v0:.4g} m/s, J(t_max) = {j_max:.5g} N s (= {j_max / v0 / 1e3:.4g} t x v0)")
    return v, how, check


def condition(rec: RigRecord, cutoff_hz: float | None, *, zero: bool = True, split: bool = True,
              min_pre_samples: int = BASELINE_SAMPLES) -> Conditioned:
    """Remove the zero offsets of force and displacement (the mean of the pre-impact samples)
    when ``zero``, low-pass all channels at ``cutoff_hz`` (None or 0: no filter), and compute
    the stroke velocity (the speed channel where measured, else the impact speed less the
    impulse of the force since the impact: :func:`_velocity_without_speed_channel`).
    ``split``: filter the approach and the contact separately (the impact is a step in the
    force). Raises :class:`ScenarioError` when the record has no pre-impact
    part to take the offsets from (pass ``zero=False`` for records already zeroed)."""
    from ..scenario._errors import ScenarioError

    fs = rec.sample_rate
    if cutoff_hz is not None and not (cutoff_hz == 0 or 0 < cutoff_hz < 0.5 * fs):
        raise ScenarioError(
            rec.file, "cutoff_hz", cutoff_hz, f"0 (no filter) or a cutoff below half the sampling rate ({0.5 * fs:g} Hz)",
            reason="a low-pass filter cannot act at or above the Nyquist frequency" if cutoff_hz >= 0.5 * fs
            else "a cutoff is a positive frequency", subject="the filter cutoff",
        )
    f0 = rec.force.astype(float)
    x0 = rec.displacement.astype(float)
    i_imp = impact_index(f0)
    pre = pre_impact_samples(i_imp, fs)
    report: dict[str, Any] = {"record": rec.name, "sample_rate_hz": round(fs, 3)}
    if zero:
        if pre < min_pre_samples:
            raise ScenarioError(
                rec.file, rec.headers.get("force", "force"), MISSING_VALUE, f"at least {min_pre_samples} samples before the impact",
                reason=f"only {pre} samples before the force rises, so the zero offsets cannot be taken from the record; "
                "record from before the impact, or fit with zero offsets off (--no-zero / zero=False) if it is already zeroed",
                subject="the pre-impact part",
            )
        fo = float(np.mean(f0[:pre]))
        xo = float(np.mean(x0[:pre]))
        report.update(zero="mean of the pre-impact samples", pre_impact_samples=pre,
                      force_offset_kN=round(fo / 1e3, 4), displacement_offset_mm=round(xo * 1e3, 4))
        # the offset is re-detected on the zeroed signal so the impact threshold is unbiased
        f0 = f0 - fo
        x0 = x0 - xo
        i_imp = impact_index(f0)
    else:
        report.update(zero="none (record taken as zeroed)")
    def filt(y: np.ndarray) -> np.ndarray:
        # the impact is a step (a hydraulic buffer's force jumps to F(0, v0)): filter the
        # approach and the contact separately so the filter does not smear it
        if not split or i_imp < 3 or len(y) - i_imp < 3:
            return lowpass(y, cutoff_hz, fs)  # type: ignore[arg-type]
        return np.concatenate([lowpass(y[:i_imp], cutoff_hz, fs), lowpass(y[i_imp:], cutoff_hz, fs)])  # type: ignore[arg-type]

    if cutoff_hz:
        f = filt(f0)
        x = filt(x0)
        report.update(filter=f"zero-phase 2nd-order Butterworth forward and backward (filtfilt), cutoff {cutoff_hz:g} Hz"
                      + (", before and after the impact separately" if split else ""),
                      cutoff_hz=float(cutoff_hz))
    else:
        f, x = f0.copy(), x0.copy()
        report.update(filter="none", cutoff_hz=0.0)
    if rec.speed is not None:
        v = filt(rec.speed.astype(float)) if cutoff_hz else rec.speed.astype(float).copy()
        report["velocity"] = "speed channel"
    else:
        v, how, check = _velocity_without_speed_channel(rec, f0, x, i_imp)
        report["velocity"] = how
        if check is not None:
            report["velocity_check_stroke_ratio"] = check
    report["impact_time_s"] = float(rec.time[i_imp])
    return Conditioned(rec, rec.time.astype(float), f, x, v, f0, x0, i_imp, report)


def branches(c: Conditioned, *, end_force_share: float = 0.01) -> tuple[np.ndarray, np.ndarray, int]:
    """Split the contact into the compression branch (from the impact to the largest
    displacement) and the rebound branch (after it, while the force is above
    ``end_force_share`` of the peak). Returns (compression indices, rebound indices, index of
    the largest displacement)."""
    i0 = c.impact_index
    x = c.displacement
    f = c.force
    i_max = i0 + int(np.argmax(x[i0:]))
    comp = np.arange(i0, i_max + 1)
    peak = float(np.max(f))
    after = np.arange(i_max, len(x))
    low = np.nonzero(f[after] < end_force_share * peak)[0]
    end = after[low[0]] if len(low) else len(x)
    reb = np.arange(i_max, end)
    return comp, reb, i_max
