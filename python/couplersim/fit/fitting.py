"""Building component models from rig records, one function per kind.

Every fit conditions its records the same explicit way (:func:`couplersim.fit.signal.condition`:
zero offsets from the pre-impact samples, a zero-phase low-pass at a stated cutoff), separates
the compression and rebound branches by the sign of the stroke velocity (the largest
displacement is the reversal), averages across records on a stroke grid (local linear fits,
so the ends of the grid are not biased), and makes the curves monotone where the library
demands it. What was done is kept in ``Fit.report`` and written to the item's provenance.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model import CarBody, DeformationTube, HydraulicBuffer, Node, RubberBuffer, Series, _Element
from ..scenario._errors import MISSING, ScenarioError
from .records import RigRecord
from .signal import Conditioned, branches, condition

#: default low-pass cutoff per kind, Hz (the force content of each test; see docs/fitting.md)
DEFAULT_CUTOFF_HZ: dict[str, float] = {
    "rubber_buffer": 200.0,
    "hydraulic_buffer": 100.0,
    "deformation_tube": 1000.0,
    "car_body": 1000.0,
}
KINDS = tuple(DEFAULT_CUTOFF_HZ)


@dataclass
class Fit:
    """A fitted component: the model ``element``, the conditioned records it came from, and
    ``report`` (settings and figures for the provenance). ``series`` is the known part the
    records were taken through (e.g. the rubber buffer in front of a tube), if any."""

    kind: str
    element: _Element
    records: list[RigRecord]
    conditioned: list[Conditioned]
    report: dict[str, Any] = field(default_factory=dict)
    series: list[_Element] = field(default_factory=list)
    #: hydraulic buffer: tested[j][i] is True where map node (velocity j, stroke i) lies in the
    #: tested range, False where it is the extension
    tested: list[list[bool]] | None = None

    @property
    def fitter_doc(self) -> str:
        """How this kind is fitted (the fitting function's documentation)."""
        import inspect

        return inspect.cleandoc(FITTERS[self.kind].__doc__ or "")

    def rig_component(self) -> Node:
        """What each record's test put between the mass and the wall."""
        return Series(*self.series, self.element) if self.series else self.element


# --------------------------------------------------------------------------- helpers


def isotonic(y: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """Least-squares non-decreasing fit (pool adjacent violators)."""
    y = np.asarray(y, dtype=float)
    w = np.ones_like(y) if w is None else np.asarray(w, dtype=float)
    vals: list[float] = []
    wts: list[float] = []
    cnt: list[int] = []
    for yi, wi in zip(y, w):
        vals.append(yi)
        wts.append(wi)
        cnt.append(1)
        while len(vals) > 1 and vals[-2] > vals[-1]:
            v2, w2, c2 = vals.pop(), wts.pop(), cnt.pop()
            v1, w1, c1 = vals.pop(), wts.pop(), cnt.pop()
            ws = w1 + w2
            vals.append((v1 * w1 + v2 * w2) / ws if ws > 0 else 0.5 * (v1 + v2))
            wts.append(ws)
            cnt.append(c1 + c2)
    return np.repeat(vals, cnt)


def strictly_increasing(y: np.ndarray, step: float) -> np.ndarray:
    """``y`` made strictly increasing by at least ``step`` between neighbours."""
    y = np.array(y, dtype=float)
    for i in range(1, len(y)):
        if y[i] < y[i - 1] + step:
            y[i] = y[i - 1] + step
    return y


def local_linear(x: np.ndarray, y: np.ndarray, nodes: np.ndarray, h: float, min_points: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Value of a local straight-line fit of y(x) at each node, over the points within ``h``
    of it (widened up to 3 h where there are fewer than ``min_points``). Returns (values, number
    of points used; 0 where there were none: the value is NaN)."""
    out = np.full(len(nodes), np.nan)
    n = np.zeros(len(nodes), dtype=int)
    for i, c in enumerate(nodes):
        for width in (h, 1.5 * h, 2 * h, 3 * h):
            m = np.abs(x - c) <= width
            if m.sum() >= min_points:
                break
        k = int(m.sum())
        n[i] = k
        if k >= 2 and np.ptp(x[m]) > 0:
            a, b = np.polyfit(x[m] - c, y[m], 1)
            out[i] = b
        elif k >= 1:
            out[i] = float(np.mean(y[m]))
    return out, n


def _need(records: list[RigRecord], kind: str) -> None:
    if not records:
        raise ScenarioError(None, "records", MISSING, f"at least one rig record of a {kind}", reason="no records given")


def _cond(records: list[RigRecord], cutoff_hz: float | None, zero: bool) -> list[Conditioned]:
    return [condition(r, cutoff_hz, zero=zero) for r in records]


def _common(kind: str, records: list[RigRecord], conds: list[Conditioned], cutoff_hz: float | None) -> dict[str, Any]:
    return {
        "kind": kind,
        "records": [str(r.file) if r.file else r.name for r in records],
        "cutoff_hz": float(cutoff_hz or 0.0),
        "conditioning": [c.report for c in conds],
    }


# --------------------------------------------------------------------------- rubber buffer


def fit_rubber_buffer(
    records: list[RigRecord],
    *,
    cutoff_hz: float | None = DEFAULT_CUTOFF_HZ["rubber_buffer"],
    zero: bool = True,
    n_points: int = 24,
    k_solid: float | None = None,
    k_tension: float | None = None,
    name: str = "rubber_buffer",
) -> Fit:
    """Loading and unloading curves, K_eq and the solid-contact onset of a rubber buffer from
    rig records at one or several speeds (merged: the rubber is speed-independent).

    Per record: the compression branch (impact to the largest displacement) is loading; the
    rebound starts on the neutral line (a steep straight drop of slope K_eq from the reversal)
    and joins the unloading curve at a knee (the rebound sample farthest below the chord from
    the reversal to the end of contact). K_eq is the straight-line slope of the middle 60 % of
    that drop (median over records); the unloading curve is taken from the samples past the
    knee only. The curves are local linear fits on a grid from 0 to the largest deflection
    tested, forced through (0, 0), made monotone (loading strictly rising, unloading not
    falling, below loading, not negative). The loading curve ends at the largest tested
    deflection: that is the solid-contact onset (the buffer goes solid beyond it with
    ``k_solid``, default 10 K_eq). ``k_tension`` (not tested on a compression rig) defaults to
    K_eq."""
    _need(records, "rubber buffer")
    conds = _cond(records, cutoff_hz, zero)
    lx, lf, ux, uf, keqs, per = [], [], [], [], [], []
    for c in conds:
        comp, reb, imax = branches(c)
        x, f = c.displacement, c.force
        lx.append(x[comp])
        lf.append(f[comp])
        info: dict[str, Any] = {"record": c.record.name, "max_deflection_mm": round(float(x[imax]) * 1e3, 3),
                                "peak_force_kN": round(float(f[comp].max()) / 1e3, 2)}
        # a record cut off before its contact ends (the force back below 1 % of its peak) has
        # no complete rebound: neither a neutral line nor an unloading curve to take
        ended = len(reb) > 0 and reb[-1] + 1 < len(x)
        if not ended:
            info["rebound"] = "the record ends before the contact does: not used for K_eq and unloading"
        if ended and len(reb) >= 8:
            xr, fr = x[reb], f[reb]
            chord = fr[0] + (fr[-1] - fr[0]) * (xr - xr[0]) / (xr[-1] - xr[0]) if xr[-1] != xr[0] else fr
            knee = int(np.argmax(chord - fr))
            drop = fr[0] - fr[knee]
            m = (fr <= fr[0] - 0.2 * drop) & (fr >= fr[0] - 0.8 * drop) & (np.arange(len(fr)) <= knee)
            if m.sum() >= 3 and np.ptp(xr[m]) > 0:
                k_here = float(np.polyfit(xr[m], fr[m], 1)[0])
                if k_here > 0:
                    keqs.append(k_here)
                    info["k_eq_kN_per_mm"] = round(k_here / 1e6, 3)
            skip = knee + max(2, len(fr) // 50)
            ux.append(xr[skip:])
            uf.append(fr[skip:])
            info["knee_mm"] = round(float(xr[knee]) * 1e3, 3)
        per.append(info)
    LX, LF = np.concatenate(lx), np.concatenate(lf)
    top = float(LX.max())
    grid = np.linspace(0.0, top, n_points + 1)
    h = top / n_points
    load, _ = local_linear(LX, LF, grid, h)
    load[0] = 0.0
    load = np.where(np.isnan(load), np.interp(grid, grid[~np.isnan(load)], load[~np.isnan(load)]), load)
    load = isotonic(load)
    load[0] = 0.0
    load = strictly_increasing(load, 1e-6 * max(1.0, float(load.max())))
    if ux:
        UX, UF = np.concatenate(ux), np.concatenate(uf)
        unl, nu = local_linear(UX, UF, grid, h, min_points=4)
        has = (nu >= 3) & (grid <= UX.max() + 0.5 * h) & ~np.isnan(unl)
    else:
        has = np.zeros_like(grid, dtype=bool)
    if not has[1:].any():
        # no unloading curve can be taken (before, it defaulted to zero: the model then
        # absorbed 67 % more than the record)
        raise ScenarioError(
            ", ".join(str(r.file or r.name) for r in records), "records", MISSING,
            "a record of the rebound until the force is back near zero (below 1 % of its peak)",
            reason="no record shows the rubber's unloading: the records end before the contact does, "
            "so the unloading curve and K_eq cannot be fitted", subject="the rebound",
        )
    unl[0] = 0.0
    has[0] = True
    last = int(np.nonzero(has)[0].max())
    ratio = unl[last] / load[last] if load[last] > 0 else 0.0
    for i in range(len(grid)):
        if not has[i]:
            # no unloading data above the largest record's knee: hold the ratio to loading
            unl[i] = ratio * load[i] if i > last else np.interp(grid[i], grid[has], unl[has])
    unl = np.clip(unl, 0.0, load)
    unl = np.minimum(isotonic(unl), load)
    unl[0] = 0.0
    slopes = np.diff(np.concatenate([[load], [unl]]), axis=1) / np.diff(grid)
    s_max = float(slopes.max())
    k_eq = float(np.median(keqs)) if keqs else 5.0 * s_max
    k_eq_note = "median of the records' neutral-line slopes" if keqs else "no neutral line found in the records: 5 x the steepest curve segment"
    if k_eq < 1.02 * s_max:
        k_eq_note += f"; raised to 1.02 x the steepest curve segment ({s_max / 1e6:.4g} kN/mm) as the model requires"
        k_eq = 1.02 * s_max
    ks = float(k_solid) if k_solid else 10.0 * k_eq
    kt = float(k_tension) if k_tension else k_eq
    el = RubberBuffer(list(grid), list(load), list(unl), k_eq=k_eq, k_solid=ks, k_tension=kt, name=name)
    rep = _common("rubber_buffer", records, conds, cutoff_hz)
    i_top = int(np.argmax([p["max_deflection_mm"] for p in per]))
    rep.update(
        per_record=per,
        k_eq_kN_per_mm=round(k_eq / 1e6, 4), k_eq_method=k_eq_note,
        solid_onset_mm=round(top * 1e3, 3),
        solid_onset_method=f"the largest deflection tested ({per[i_top]['record']}); beyond it the buffer is solid",
        k_solid_kN_per_mm=round(ks / 1e6, 4), k_solid_method="given" if k_solid else "10 x K_eq (not measured)",
        k_tension_kN_per_mm=round(kt / 1e6, 4), k_tension_method="given" if k_tension else "K_eq (not tested on a compression rig)",
        unloading_extension=f"above {grid[last] * 1e3:.2f} mm no record unloads on the curve: unloading = {ratio:.3f} x loading there",
        grid_points=n_points + 1,
    )
    return Fit("rubber_buffer", el, list(records), conds, rep)


# --------------------------------------------------------------------------- hydraulic buffer


def fit_hydraulic_buffer(
    records: list[RigRecord],
    *,
    cutoff_hz: float | None = DEFAULT_CUTOFF_HZ["hydraulic_buffer"],
    zero: bool = True,
    n_strokes: int = 20,
    n_velocities: int = 8,
    v_max: float | None = None,
    extrapolation: str = "linear",
    return_damping: float | None = None,
    capacity: float | None = None,
    stroke_margin: float = 0.05,
    name: str = "hydraulic_buffer",
) -> Fit:
    """Breakaway force and a force map F(stroke, velocity) of a hydraulic buffer from rig
    records at several impact speeds.

    * Static row (v = 0): where each record stops (largest stroke) the velocity is zero and
      the force is the static force there; a straight line through those points over the
      stroke is the gas spring, its value at zero stroke the breakaway force.
    * At each stroke node each record gives one point (its stroke velocity and force there,
      local linear fits on its compression branch, filtered from the impact on so that the
      step of the force at the impact is not smeared). With the static
      point these give F(v) at that stroke, made non-decreasing in v.
    * The velocity grid runs from 0 to ``v_max`` (default: the highest impact speed) in
      ``n_velocities`` steps. Within the velocities tested at a stroke the map interpolates
      linearly between the records; above them (the records slow down along the stroke, so
      less is tested at long strokes) it continues linearly through the two highest tested
      points (the extension, marked in ``Fit.tested`` and in the map plot). Beyond ``v_max``
      the element's ``extrapolation`` (default linear) continues it.
    * The map covers the strokes tested (a stroke node no record moves through keeps the
      damping part of the node before it); its last column is continued to the capacity
      (damping part held, gas spring continued), ``capacity`` if given, else the largest stroke tested plus ``stroke_margin``
      (5 %; the records do not show the end stop): solid beyond.
    * Return damping: least squares of F = F_static(s) + c v over the return stroke (v < 0);
      ``return_damping`` overrides it."""
    _need(records, "hydraulic buffer")
    conds = _cond(records, cutoff_hz, zero)
    smax, fstop, per, data = [], [], [], []
    for c in conds:
        comp, reb, imax = branches(c)
        x, f, v = c.displacement, c.force, c.velocity
        w = slice(max(c.impact_index, imax - 2), imax + 3)
        smax.append(float(x[imax]))
        fstop.append(float(np.mean(f[w])))
        keep = comp[1:]  # the impact sample itself may be on the rise
        data.append((x[keep], v[keep], f[keep], float(x[imax])))
        per.append({"record": c.record.name, "impact_speed_kmh": round(c.record.impact_speed * 3.6, 3),
                    "max_stroke_mm": round(float(x[imax]) * 1e3, 3), "peak_force_kN": round(float(f.max()) / 1e3, 2),
                    "force_at_stop_kN": round(fstop[-1] / 1e3, 3)})
    S, FS = np.array(smax), np.array(fstop)
    if len(S) >= 2 and np.ptp(S) > 1e-4:
        k_gas, f0 = np.polyfit(S, FS, 1)
    else:
        k_gas, f0 = 0.0, float(np.mean(FS))
    k_gas = max(float(k_gas), 0.0)
    f0 = float(f0) if k_gas > 0 else float(np.mean(FS))
    if f0 <= 0:
        f0 = max(float(np.min(FS)), 1.0)
    cap = float(S.max())
    strokes = np.linspace(0.0, cap, n_strokes + 1)
    h = cap / n_strokes
    static = f0 + k_gas * strokes
    vmax = float(v_max) if v_max else max(r.impact_speed for r in records)
    vel = np.linspace(0.0, vmax, n_velocities + 1)
    F = np.zeros((len(vel), len(strokes)))
    tested = np.zeros_like(F, dtype=bool)
    for i, s in enumerate(strokes):
        pts_v, pts_f = [0.0], [static[i]]
        for xs, vs, fs_, sm in data:
            if s > sm + 0.25 * h or len(xs) < 4:
                continue
            sel = xs <= sm
            fv, n1 = local_linear(xs[sel], fs_[sel], np.array([s]), h)
            vv, _ = local_linear(xs[sel], vs[sel], np.array([s]), h)
            if n1[0] >= 2 and np.isfinite(fv[0]) and np.isfinite(vv[0]) and vv[0] > 0.02 * vmax:
                pts_v.append(float(vv[0]))
                pts_f.append(float(fv[0]))
        if len(pts_v) < 2 and i > 0:
            # no record moves at this stroke (the end of the longest test): the damping part of
            # the previous stroke, on the static force here
            F[:, i] = static[i] + (F[:, i - 1] - static[i - 1])
            continue
        order = np.argsort(pts_v)
        pv, pf = np.array(pts_v)[order], isotonic(np.array(pts_f)[order])
        vtop = float(pv[-1])
        for j, vj in enumerate(vel):
            if vj <= vtop or len(pv) < 2:
                F[j, i] = np.interp(vj, pv, pf)
                tested[j, i] = vj <= vtop
            else:
                slope = (pf[-1] - pf[-2]) / (pv[-1] - pv[-2]) if pv[-1] > pv[-2] else 0.0
                F[j, i] = pf[-1] + max(slope, 0.0) * (vj - vtop)
    cap_out = float(capacity) if capacity else cap * (1.0 + stroke_margin)
    if cap_out > cap * (1.0 + 1e-9):
        ext = F[:, -1] + k_gas * (cap_out - strokes[-1])  # the damping part held, the gas spring continued
        F = np.column_stack([F, ext])
        tested = np.column_stack([tested, np.zeros(len(vel), dtype=bool)])
        strokes = np.append(strokes, cap_out)
    step = 1e-4 * max(1.0, float(F.max()))
    for i in range(len(strokes)):
        F[:, i] = strictly_increasing(F[:, i], step)
    # return damping
    rv, rdf = [], []
    for c in conds:
        _, reb, _ = branches(c)
        m = c.velocity[reb] < -0.01
        if m.any():
            st = f0 + k_gas * c.displacement[reb][m]
            rv.append(c.velocity[reb][m])
            rdf.append(c.force[reb][m] - st)
    if return_damping:
        c_ret, c_note = float(return_damping), "given"
    else:
        V = np.concatenate(rv) if rv else np.array([])
        D = np.concatenate(rdf) if rdf else np.array([])
        if len(V) >= 20 and float(np.sum(V * V)) > 0:
            c_ret = float(np.sum(D * V) / np.sum(V * V))
            c_note = f"least squares over {len(V)} return-stroke samples"
        else:
            c_ret, c_note = 0.0, ""
        if not c_ret > 0:
            c_ret = 2e5
            c_note = "the records show no usable return stroke: 200 kN s/m assumed"
    el = HydraulicBuffer(list(strokes), list(vel), [list(r) for r in F], return_damping=c_ret,
                         extrapolation=extrapolation, name=name)  # type: ignore[arg-type]
    rep = _common("hydraulic_buffer", records, conds, cutoff_hz)
    rep.update(
        per_record=per,
        breakaway_force_kN=round(f0 / 1e3, 3),
        gas_spring_kN_per_m=round(k_gas / 1e3, 3),
        static_method="straight line through the force where each record stops (v = 0), over its stroke",
        max_stroke_tested_mm=round(cap * 1e3, 3),
        capacity_mm=round(float(strokes[-1]) * 1e3, 3),
        capacity_method="given" if capacity else f"largest stroke tested + {100 * stroke_margin:g} % (the end stop is not in the records)",
        velocity_grid_mps=[round(float(v), 6) for v in vel],
        tested_velocities_kmh=sorted(round(r.impact_speed * 3.6, 3) for r in records),
        extension="within the tested velocities at each stroke: linear between the records; above them: linear through "
        f"the two highest tested points up to {vmax:.4g} m/s; beyond: extrapolation = {extrapolation!r}",
        extended_nodes=int((~tested).sum()),
        map_nodes=int(tested.size),
        return_damping_kN_s_per_m=round(c_ret / 1e3, 3), return_damping_method=c_note,
    )
    return Fit("hydraulic_buffer", el, list(records), conds, rep, tested=tested.tolist())


# --------------------------------------------------------------------------- deformation tube


def _inverse(x: np.ndarray, y: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The smallest x where the non-decreasing curve y(x) reaches v (v within the curve's range)."""
    i = np.clip(np.searchsorted(y, v, side="left"), 1, len(y) - 1)
    y0, y1 = y[i - 1], y[i]
    w = np.where(y1 > y0, (v - y0) / np.where(y1 > y0, y1 - y0, 1.0), 1.0)
    return np.where(v <= y[0], x[0], x[i - 1] + np.clip(w, 0.0, 1.0) * (x[i] - x[i - 1]))


def _series_deflection(series: list[_Element], f: np.ndarray) -> tuple[np.ndarray, str]:
    """Quasi-static deflection of the known series elements under the force history ``f``."""
    total = np.zeros_like(f)
    notes = []
    for el in series:
        if isinstance(el, RubberBuffer):
            # the engine's law (element.rs, Rubber): the loading curve to the running force
            # maximum (solid beyond the table, k_solid), then down the neutral line (K_eq) from
            # there until it meets the unloading curve, then that curve: the smaller deflection
            d, lo, un = np.array(el.deflection), np.array(el.loading), np.array(el.unloading)
            fp = np.maximum(f, 0.0)
            fm = np.maximum.accumulate(fp)
            top = float(lo[-1])
            ad = np.where(fm <= top, _inverse(d, lo, np.minimum(fm, top)), d[-1])  # the reversal point
            af = np.minimum(fm, top)
            xn = ad - (af - fp) / el.k_eq
            ux = np.where(fp <= un[-1], _inverse(d, un, np.minimum(fp, un[-1])), np.inf)
            total += np.where(fp > top, d[-1] + (fp - top) / el.k_solid, np.maximum(np.minimum(xn, ux), 0.0))
            notes.append(f"{el.name}: loading curve to the running force maximum, then its neutral line (K_eq) "
                         "down to the unloading curve")
        elif hasattr(el, "k") and el.kind in ("linear_spring", "deformation_tube"):
            total += f / el.k  # type: ignore[attr-defined]
            notes.append(f"{el.name}: elastic, F / k")
        else:
            raise ScenarioError(None, "series", el.name, "a rubber buffer or a linear spring in series with the tube",
                                reason=f"cannot take the deflection of a {el.kind} off the record")
    return total, "; ".join(notes)


def fit_deformation_tube(
    records: list[RigRecord],
    *,
    cutoff_hz: float | None = DEFAULT_CUTOFF_HZ["deformation_tube"],
    zero: bool = True,
    series: list[_Element] | None = None,
    k: float | None = None,
    length: float | None = None,
    n_points: int = 12,
    name: str = "deformation_tube",
) -> Fit:
    """Trigger force, overshoot, plateau force and stroke of a deformation tube.

    The records may be of the tube alone or of an assembly with known elements in ``series``
    (e.g. the intermediate coupler: a fitted rubber buffer in front of the tube); their
    quasi-static deflection under the measured force is taken off the displacement. The
    trigger force is the first force peak (the overshoot), the elastic stiffness ``k`` the
    slope of force over tube deflection below 80 % of it (or given), the plastic stroke the
    tube deflection less F / k, and the plateau a local linear fit of force over the plastic
    stroke from the trigger to the largest plastic stroke tested. ``length`` extends the plateau
    (holding its last force) to the tube's design length: untested, and stated as such."""
    _need(records, "deformation tube")
    series = list(series or [])
    conds = _cond(records, cutoff_hz, zero)
    trig, ks, px, per = [], [], [], []
    sub_note = "none (the records are of the tube alone)"
    for c in conds:
        comp, _, imax = branches(c)
        f = c.force
        xs, sub_note_c = _series_deflection(series, f) if series else (np.zeros_like(f), sub_note)
        sub_note = sub_note_c
        xt = c.displacement - xs
        fc = f[comp]
        # the trigger: the first peak, i.e. the maximum before the force first drops by 3 %
        run = np.maximum.accumulate(fc)
        drop = np.nonzero(fc < 0.97 * run)[0]
        i_pk = int(np.argmax(fc[: drop[0]])) if len(drop) else int(np.argmax(fc))
        ft = float(fc[i_pk])
        trig.append(ft)
        pre = comp[: i_pk + 1]
        m = (f[pre] > 0.2 * ft) & (f[pre] < 0.8 * ft)
        if m.sum() >= 3 and np.ptp(xt[pre][m]) > 0:
            ks.append(float(np.polyfit(xt[pre][m], f[pre][m], 1)[0]))
        per.append({"record": c.record.name, "trigger_kN": round(ft / 1e3, 2)})
        px.append((comp[i_pk:], xt))
    k_fit = float(np.median(ks)) if ks else None
    if k is not None:
        kk, k_note = float(k), "given"
    elif k_fit and k_fit > 0:
        kk, k_note = k_fit, "slope of force over tube deflection between 20 and 80 % of the trigger force"
    else:
        raise ScenarioError(None, "k", MISSING, "the tube's elastic stiffness (give k)", reason="the records do not show the elastic rise")
    P, PF = [], []
    for (idx, xt), c in zip(px, conds):
        p = xt[idx] - c.force[idx] / kk
        P.append(np.maximum.accumulate(p))
        PF.append(c.force[idx])
    Pc, PFc = np.concatenate(P), np.concatenate(PF)
    pmax = float(Pc.max())
    grid = np.linspace(0.0, pmax, n_points + 1)
    h = pmax / n_points
    sel = Pc > 0.02 * pmax  # the drop from the overshoot to the plateau happens at p ~ 0
    plat, _ = local_linear(Pc[sel], PFc[sel], grid, h)
    plat = np.where(np.isnan(plat), np.nanmean(plat), plat)
    plat = np.maximum(plat, 1.0)
    ft = float(np.median(trig))
    if ft < plat[0]:
        ft = float(plat[0])
    if length and length < pmax:
        # before, a design length inside the tested stroke was silently ignored
        longest = max(records, key=lambda r: float(np.max(r.displacement)))
        raise ScenarioError(longest.file, "length", f"{length * 1e3:.4g} mm", f"at least the largest plastic stroke tested, {pmax * 1e3:.4g} mm",
                            reason="the tube's design length is shorter than the plastic stroke of the records",
                            subject=f"the tube's design length (--length-mm) {length * 1e3:.4g} mm")
    xs_, fs_ = list(grid), list(plat)
    if length and length > pmax * 1.001:
        xs_.append(float(length))
        fs_.append(float(plat[-1]))
    el = DeformationTube(kk, ft, xs_, fs_, name=name)
    rep = _common("deformation_tube", records, conds, cutoff_hz)
    rep.update(
        per_record=per, trigger_force_kN=round(ft / 1e3, 2), plateau_start_kN=round(float(plat[0]) / 1e3, 2),
        overshoot_kN=round((ft - float(plat[0])) / 1e3, 2), plateau_mean_kN=round(float(np.mean(plat)) / 1e3, 2),
        plastic_stroke_tested_mm=round(pmax * 1e3, 2), k_kN_per_mm=round(kk / 1e6, 3), k_method=k_note,
        series_taken_off=sub_note,
        length_mm=round(float(length) * 1e3, 2) if length else None,
        length_method=(f"plateau held at its last force from {pmax * 1e3:.1f} mm to the design length (untested)"
                       if length and length > pmax * 1.001 else "the plateau ends at the largest plastic stroke tested (solid beyond)"),
    )
    return Fit("deformation_tube", el, list(records), conds, rep, series=series)


# --------------------------------------------------------------------------- car body


def fit_car_body(
    records: list[RigRecord],
    *,
    cutoff_hz: float | None = DEFAULT_CUTOFF_HZ["car_body"],
    zero: bool = True,
    n_points: int = 10,
    name: str = "car_body",
) -> Fit:
    """Collapse (force–crush) curve of a car-body end structure from crush records.

    The elastic stiffness is the slope of the elastic unloading (the rebound branch between 10
    and 90 % of the force at the reversal); the plastic part a local linear fit of the loading
    branch beyond the yield point, where the elastic line meets the straight line through the
    first third of the plastic samples. The curve is (0, 0), the yield point, then the
    plastic nodes to the largest crush tested, with no segment steeper than the elastic one."""
    _need(records, "car body")
    conds = _cond(records, cutoff_hz, zero)
    kel, lx, lf, per = [], [], [], []
    for c in conds:
        comp, reb, imax = branches(c)
        x, f = c.displacement, c.force
        lx.append(x[comp])
        lf.append(f[comp])
        if len(reb) >= 5:
            fr = f[reb]
            m = (fr > 0.1 * fr[0]) & (fr < 0.9 * fr[0])
            if m.sum() >= 3:
                kel.append(float(np.polyfit(x[reb][m], fr[m], 1)[0]))
        per.append({"record": c.record.name, "max_crush_mm": round(float(x[imax]) * 1e3, 2),
                    "peak_force_kN": round(float(f.max()) / 1e3, 1)})
    X, Fo = np.concatenate(lx), np.concatenate(lf)
    if kel:
        k_el = float(np.median(kel))
        k_note = "slope of the elastic unloading"
    else:
        m = Fo < 0.5 * Fo.max()
        k_el = float(np.polyfit(X[m], Fo[m], 1)[0])
        k_note = "slope of the loading below half the peak force (no unloading in the records)"
    plastic = Fo < 0.97 * k_el * X
    if plastic.sum() < 4:
        raise ScenarioError(None, "records", MISSING, "a record that crushes the body plastically",
                            reason="the records stay on the elastic line; a collapse curve cannot be fitted")
    xp, fp = X[plastic], Fo[plastic]
    o = np.argsort(xp)
    xp, fp = xp[o], fp[o]
    third = xp <= xp[0] + (xp[-1] - xp[0]) / 3
    kp, f0p = np.polyfit(xp[third], fp[third], 1) if third.sum() >= 3 else (0.0, float(fp[0]))
    x_y = float(f0p / (k_el - kp)) if k_el > kp else float(xp[0])
    x_max = float(X.max())
    grid = np.linspace(x_y, x_max, n_points + 1)[1:]
    h = (x_max - x_y) / n_points
    vals, _ = local_linear(xp, fp, grid, h)
    vals = np.where(np.isnan(vals), np.interp(grid, xp, fp), vals)
    crush = [0.0, x_y] + list(grid)
    force = [0.0, k_el * x_y] + list(vals)
    for i in range(2, len(crush)):  # no segment steeper than the elastic one
        force[i] = min(force[i], force[i - 1] + k_el * (crush[i] - crush[i - 1]) * (1 - 1e-9))
    el = CarBody(crush, force, name=name)
    rep = _common("car_body", records, conds, cutoff_hz)
    rep.update(per_record=per, elastic_stiffness_kN_per_mm=round(k_el / 1e6, 3), elastic_method=k_note,
               yield_crush_mm=round(x_y * 1e3, 3), yield_force_kN=round(k_el * x_y / 1e3, 1),
               max_crush_tested_mm=round(x_max * 1e3, 2))
    return Fit("car_body", el, list(records), conds, rep)


FITTERS = {
    "rubber_buffer": fit_rubber_buffer,
    "hydraulic_buffer": fit_hydraulic_buffer,
    "deformation_tube": fit_deformation_tube,
    "car_body": fit_car_body,
}


def fit(kind: str, records: list[RigRecord], **options: Any) -> Fit:
    """Fit a component of ``kind`` (rubber_buffer, hydraulic_buffer, deformation_tube,
    car_body) to ``records``; ``options`` go to the kind's fitting function."""
    if kind not in FITTERS:
        raise ScenarioError(None, "kind", kind, "a component kind that can be fitted", reason="unknown kind", names=list(FITTERS))
    # a record that says what it tested must have tested this kind (an assembly's record gives a
    # tube when the other members in series are known)
    allowed = {kind, "assembly"} if kind == "deformation_tube" and options.get("series") else {kind}
    for r in records:
        declared = r.meta.get("kind")
        if declared is not None and declared not in allowed:
            raise ScenarioError(r.file, "kind", declared, f"records of a {kind} test" + (" (or of an assembly with --series)" if kind == "deformation_tube" else ""),
                                reason=f"the record is of a {declared} test, not of a {kind}")
    return FITTERS[kind](records, **options)


__all__ = ["Fit", "fit", "fit_rubber_buffer", "fit_hydraulic_buffer", "fit_deformation_tube", "fit_car_body",
           "FITTERS", "KINDS", "DEFAULT_CUTOFF_HZ", "isotonic", "local_linear"]
