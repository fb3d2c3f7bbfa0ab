//! Time integration: fixed-step classical Runge–Kutta (the paper's RK4) and the adaptive
//! Dormand–Prince 5(4) pair, with event location and output sampling as separate pieces.
//!
//! Contract with the elements: every stage evaluation reads the committed history; only an
//! accepted step commits the trial states computed at its end. When the discrete regime of any
//! element or car (branch, reversal, trigger, fracture, stick/slip, with `locate_kinks` a kink
//! of a curve) differs at the end of a step, the switch is located on the step's interpolant
//! and the step ends just past it, so the next step starts on the new branch. A turn of the
//! motion that the law does not see (a rubber buffer's on its neutral line, in tension or
//! against its solid block: [`crate::element::Element::free_turn`]) is located too, for the
//! peaks there, but does not end the step. Dormand–Prince stages use the elements' frozen
//! laws (the committed regime continued smoothly, see
//! [`crate::element::Element::frozen_force`]: a rubber's branch and piece of curve, the
//! elastic line of a spring, an unbroken bolt, a tube or a car body below yield, a flowing
//! tube's flow on its piece of plateau, a moving hydraulic buffer's piece of its map
//! ([`crate::element::Element::frozen_velocity`]); a hydraulic buffer at rest stays at rest in
//! them, see [`crate::element::Element::rests`]): when only
//! elements with a frozen law switched, the state there is the step's continuous extension;
//! otherwise, and always with RK4, the step is taken again up to the switch. A step in which
//! a stage took an element out of its frozen law's range, or a car out of its friction regime,
//! while its end shows no switch of it, is taken again on the ordinary laws. A car that stays
//! stuck ends every step standing (its brake takes any speed the step left it).
use crate::element::{flag, Element, LeafState};
use crate::error::{Result, SimError};
use crate::model::Model;
use crate::result::{reached_end, Aside, Event, Job, Queue, Recorder, Sampler, Samples, SimResult, SolverStats, Taking};
use crate::system::{eval_around, regimes_moved, rhs, rhs_part, rhs_with, watch_changed, History, Layout, Mode, Scratch, Watch};
use serde::{Deserialize, Serialize};
use std::sync::{mpsc, Arc};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// classical fourth-order Runge–Kutta with fixed step `dt`
    Rk4,
    /// Dormand–Prince 5(4) with error control (`rtol`, `atol`)
    Dopri5,
}

/// Solver options. Units: seconds, metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Options {
    pub method: Method,
    /// simulated time, s
    pub t_end: f64,
    /// RK4 step, s
    pub dt: f64,
    /// adaptive: relative tolerance
    pub rtol: f64,
    /// adaptive: absolute tolerance on displacements (m) and speeds (m/s)
    pub atol: f64,
    /// adaptive: first step, s (None: chosen from the tolerances)
    pub h_init: Option<f64>,
    /// adaptive: largest step, s
    pub h_max: f64,
    /// adaptive: smallest step before the run fails, s
    pub h_min: f64,
    /// budget of step attempts
    pub max_steps: u64,
    /// output sampling interval, s (None: every accepted step)
    pub output_dt: Option<f64>,
    /// land steps on regime switches
    pub locate_events: bool,
    /// also land steps on the kinks of tabulated curves: the knots where the slope changes by
    /// more than `kink_min_change`; more accurate energy paths, more steps
    pub locate_kinks: bool,
    /// smallest relative change of slope, |k_right − k_left| / max(|k_left|, |k_right|), that
    /// makes a knot a kink to land on (0: every knot where the slope changes). None: chosen
    /// from the accuracy asked for ([`Options::kinks`]).
    pub kink_min_change: Option<f64>,
    /// width to which a switch is located, s (at least 1e-4 of the step it lies in)
    pub event_tol: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            method: Method::Dopri5,
            t_end: 1.0,
            dt: 1e-4,
            rtol: 1e-6,
            atol: 1e-9,
            h_init: None,
            h_max: 5e-3,
            h_min: 1e-12,
            max_steps: 50_000_000,
            output_dt: Some(1e-3),
            locate_events: true,
            locate_kinks: true,
            kink_min_change: None,
            event_tol: 1e-7,
        }
    }
}

/// Largest automatic [`Options::kink_min_change`].
pub const KINK_MIN_CHANGE: f64 = 0.05;

impl Options {
    /// Which knots count as regime switches (see [`crate::element::Element::regime_differs`]):
    /// None without `locate_kinks`, else the smallest slope change of a kink.
    ///
    /// Automatic choice: the knots of a finely sampled smooth curve bend it by a percent or so.
    /// RK4's fixed steps cross such a knot with an error of the order of their own
    /// (measured on the rig scenarios: the balance error stays below 2e-7 at dt = 0.4 ms), so
    /// RK4 lands on knots that bend the curve by more than [`KINK_MIN_CHANGE`]. Dormand–Prince
    /// steps are long and its error estimate misses a knot crossed inside a step, so the
    /// threshold follows the tolerance: √rtol (at most [`KINK_MIN_CHANGE`]), which every knot
    /// of the shipped rubber curves passes at rtol = 1e-6 and none at 1e-3; the balance errors
    /// of the rig scenarios then stay below rtol / 100.
    pub fn kinks(&self) -> Option<f64> {
        let auto = match self.method {
            Method::Rk4 => KINK_MIN_CHANGE,
            Method::Dopri5 => self.rtol.sqrt().min(KINK_MIN_CHANGE),
        };
        self.locate_kinks.then(|| self.kink_min_change.unwrap_or(auto))
    }

    pub fn validate(&self) -> Result<()> {
        let pos = |k: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::invalid(format!("solver.{k}"), format!("must be positive, got {v}")))
            }
        };
        pos("t_end", self.t_end)?;
        match self.method {
            Method::Rk4 => pos("dt", self.dt)?,
            Method::Dopri5 => {
                pos("rtol", self.rtol)?;
                pos("atol", self.atol)?;
                pos("h_max", self.h_max)?;
                pos("h_min", self.h_min)?;
                if let Some(h) = self.h_init {
                    pos("h_init", h)?;
                }
            }
        }
        if let Some(o) = self.output_dt {
            pos("output_dt", o)?;
        }
        pos("event_tol", self.event_tol)?;
        if let Some(c) = self.kink_min_change {
            if !(c.is_finite() && c >= 0.0) {
                return Err(SimError::invalid("solver.kink_min_change", format!("must be zero or positive, got {c}")));
            }
        }
        Ok(())
    }
}

// Dormand–Prince 5(4) tableau
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const B5: [f64; 7] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
const B4: [f64; 7] = [5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0];
// coefficients of the fourth-order continuous extension of the pair (Hairer, Nørsett and
// Wanner, Solving ODEs I, sec. II.6; the DOPRI5 code's dense output)
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// Work arrays of the integrator (allocated once per run).
struct Stepper {
    k: Vec<Vec<f64>>,
    ytmp: Vec<f64>,
    y_new: Vec<f64>,
    f_new: Vec<f64>,
    err: Vec<f64>,
    /// the sum of a stage's increments
    acc: Vec<f64>,
    stage: Scratch,
    end: Scratch,
    rhs_evals: u64,
    /// whether the stages use the frozen laws (Dormand–Prince with event location)
    freeze: bool,
    /// the derivative at the step's end under the frozen laws
    f_frozen: Vec<f64>,
    /// whether `f_frozen` is that of the last step (else the interpolant uses `f_new`)
    frozen_end: bool,
    /// the argument of the last Dormand–Prince step's sixth stage (at its end, as the FSAL
    /// stage), for [`Stepper::stiffness`]
    y6: Vec<f64>,
}

impl Stepper {
    /// One step of size h from (t, y) with f0 = f(t, y). Leaves y_new, f_new = f(t+h, y_new)
    /// and the end-of-step trial states in `end`; returns the scaled error norm (0 for RK4).
    fn step(&mut self, m: &Model, lay: &Layout, hist: &History, o: &Options, e_scale: f64, t: f64, y: &[f64], f0: &[f64], h: f64) -> Result<f64> {
        let n = y.len();
        self.frozen_end = false;
        if self.stage.any_left {
            self.stage.left.fill(false);
            self.stage.any_left = false;
        }
        self.stage.cars_left = false;
        match o.method {
            Method::Rk4 => {
                let half = 0.5 * h;
                axpy(&mut self.ytmp, y, half, f0);
                rhs_with(m, lay, hist, t + half, &self.ytmp, &mut self.k[1], &mut self.stage, false, self.freeze)?;
                axpy(&mut self.ytmp, y, half, &self.k[1]);
                rhs_with(m, lay, hist, t + half, &self.ytmp, &mut self.k[2], &mut self.stage, false, self.freeze)?;
                axpy(&mut self.ytmp, y, h, &self.k[2]);
                rhs_with(m, lay, hist, t + h, &self.ytmp, &mut self.k[3], &mut self.stage, false, self.freeze)?;
                let (k1, k2, k3) = (&self.k[1][..n], &self.k[2][..n], &self.k[3][..n]);
                for (i, out) in self.y_new[..n].iter_mut().enumerate() {
                    *out = y[i] + h / 6.0 * (f0[i] + 2.0 * k1[i] + 2.0 * k2[i] + k3[i]);
                }
                rhs(m, lay, hist, t + h, &self.y_new, &mut self.f_new, &mut self.end)?;
                self.rhs_evals += 4;
                Ok(0.0)
            }
            Method::Dopri5 => {
                self.k[0].copy_from_slice(f0);
                for s in 1..7 {
                    // ytmp = y + h·Σ_j a_sj·k_j, summed over j in order for each component
                    // (whole vectors at a time: no index checks in the innermost loop)
                    let acc = &mut self.acc;
                    acc.fill(0.0);
                    for (a, k) in A[s][..s].iter().zip(&self.k) {
                        acc.iter_mut().zip(k).for_each(|(x, kj)| *x += a * kj);
                    }
                    if s == 6 {
                        // keep the sixth stage's argument (ytmp is overwritten next)
                        std::mem::swap(&mut self.ytmp, &mut self.y6);
                    }
                    axpy(&mut self.ytmp, y, h, acc);
                    if s < 6 {
                        let (_, rest) = self.k.split_at_mut(s);
                        rhs_with(m, lay, hist, t + C[s] * h, &self.ytmp, &mut rest[0], &mut self.stage, false, self.freeze)?;
                    } else {
                        // stage 7 is f at the 5th-order solution (FSAL): it is also the end evaluation
                        self.y_new.copy_from_slice(&self.ytmp);
                        rhs(m, lay, hist, t + h, &self.y_new, &mut self.f_new, &mut self.end)?;
                    }
                }
                self.rhs_evals += 6;
                Ok(self.error_norm(lay, o, e_scale, y, h, false))
            }
        }
    }

    /// Stiffness test of the last Dormand–Prince step of size h (Hairer, Nørsett and Wanner,
    /// Solving ODEs I, sec. IV.2; the DOPRI5 code's): h·‖f(y7) − f(y6)‖ / ‖y7 − y6‖ over the
    /// motion's states (displacements, speeds, strokes; not the works, which feed nothing
    /// back), of the sixth and seventh stages, which lie at the same time. An estimate of
    /// h·|λ| for the system's dominant eigenvalue: above [`STIFF_H_LAMBDA`] the step lies on
    /// the boundary of the method's stability region.
    fn stiffness(&self, lay: &Layout, h: f64) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..lay.w_rate {
            let (dk, dy) = (self.f_new[i] - self.k[5][i], self.y_new[i] - self.y6[i]);
            num += dk * dk;
            den += dy * dy;
        }
        if den > 0.0 {
            h * (num / den).sqrt()
        } else {
            0.0
        }
    }

    /// The interface whose force differs most between the last step's sixth and seventh
    /// stages: where the stiff mode of [`Stepper::stiffness`] swings.
    fn stiffest_interface(&self) -> usize {
        let swing = |i: &usize| (self.end.iface_force[*i] - self.stage.iface_force[*i]).abs();
        (0..self.end.iface_force.len()).max_by(|a, b| swing(a).total_cmp(&swing(b))).unwrap_or(0)
    }

    /// Scaled error norm of the last Dormand–Prince step of size h from y, with the end
    /// derivative of the frozen laws or of the ordinary ones.
    fn error_norm(&mut self, lay: &Layout, o: &Options, e_scale: f64, y: &[f64], h: f64, frozen: bool) -> f64 {
        let n = y.len();
        let f_end = if frozen { &self.f_frozen } else { &self.f_new };
        // err = h·Σ_s (b5_s − b4_s)·k_s, summed over s in order for each component
        self.err.fill(0.0);
        for (s, k) in self.k[..6].iter().enumerate() {
            let c = B5[s] - B4[s];
            self.err.iter_mut().zip(k).for_each(|(e, ks)| *e += c * ks);
        }
        let mut sum = 0.0;
        for i in 0..n {
            let e = h * (self.err[i] + (B5[6] - B4[6]) * f_end[i]);
            self.err[i] = e;
            // the works are quadratures: each step's error is held against the work done in
            // the step and the step's share of the initial energy, so that their errors over
            // the run stay of the order of rtol·E0 (held against the works done so far, a stiff
            // massless chain's work could drift by rtol·E0 in every step). The share is at
            // least a thousandth: a step across a jump of a work rate, whose error shrinks
            // only with the step, is then accepted once short enough.
            let scale = if i < lay.w_rate {
                o.atol + o.rtol * y[i].abs().max(self.y_new[i].abs())
            } else {
                o.rtol * (e_scale * (h / o.t_end).max(1e-3) + (self.y_new[i] - y[i]).abs())
            };
            let r = e / scale;
            sum += r * r;
        }
        (sum / n as f64).sqrt()
    }

    /// After a Dormand–Prince step whose end is in another regime: the end derivative under
    /// the frozen laws, which the stages followed (the ordinary one has switched), for the
    /// interpolant and the error estimate. Only the `switched` interfaces are evaluated again:
    /// at the others the end's evaluation holds (as at the end of any step, whose stages
    /// followed the frozen laws too). Returns the error norm.
    #[allow(clippy::too_many_arguments)]
    fn freeze_end(&mut self, m: &Model, lay: &Layout, hist: &History, o: &Options, e_scale: f64, t: f64, y: &[f64], h: f64, switched: &[usize]) -> Result<f64> {
        self.f_frozen.copy_from_slice(&self.f_new);
        self.stage.iface_force.copy_from_slice(&self.end.iface_force);
        self.stage.iface_defl.copy_from_slice(&self.end.iface_defl);
        rhs_part(m, lay, hist, t + h, &self.y_new, &mut self.f_frozen, &mut self.stage, false, Some(switched), self.freeze)?;
        self.rhs_evals += 1;
        self.frozen_end = true;
        Ok(self.error_norm(lay, o, e_scale, y, h, true))
    }

    /// The state at θ ∈ [0, 1] of the last step (size h from y, f0) into `ytmp`: the
    /// Dormand–Prince continuous extension (fourth order) after [`Stepper::freeze_end`], else
    /// the cubic Hermite interpolant of the step's ends. With `only`, just those components
    /// (the rest of `ytmp` is left as it was).
    fn interpolate(&mut self, th: f64, h: f64, y: &[f64], f0: &[f64], only: Option<&[usize]>) {
        let one = |i: usize| {
            if self.frozen_end {
                dense_output(i, th, h, y, &self.y_new, &self.k, &self.f_frozen)
            } else {
                hermite(i, th, h, y, f0, &self.y_new, &self.f_new)
            }
        };
        match only {
            Some(list) => list.iter().for_each(|&i| self.ytmp[i] = one(i)),
            None => (0..y.len()).for_each(|i| self.ytmp[i] = one(i)),
        }
    }
}

/// out = y + a·x, component by component.
#[inline]
fn axpy(out: &mut [f64], y: &[f64], a: f64, x: &[f64]) {
    out.iter_mut().zip(y).zip(x).for_each(|((o, yi), xi)| *o = yi + a * xi);
}

/// Component i at θ ∈ [0, 1] of the Dormand–Prince continuous extension of a step of size h
/// from y0 to y1 with stages k[0..6] and k7 = f(t + h, y1).
#[inline(always)]
pub(crate) fn dense_output(i: usize, th: f64, h: f64, y0: &[f64], y1: &[f64], k: &[Vec<f64>], k7: &[f64]) -> f64 {
    let dy = y1[i] - y0[i];
    let b = h * k[0][i] - dy;
    let c = dy - h * k7[i] - b;
    let d = h * (D[0] * k[0][i] + D[2] * k[2][i] + D[3] * k[3][i] + D[4] * k[4][i] + D[5] * k[5][i] + D[6] * k7[i]);
    y0[i] + th * (dy + (1.0 - th) * (b + th * (c + (1.0 - th) * d)))
}

/// Component i at θ ∈ [0, 1] of the cubic Hermite interpolant of a step of size h from
/// (y0, f0) to (y1, f1).
#[inline(always)]
pub(crate) fn hermite(i: usize, th: f64, h: f64, y0: &[f64], f0: &[f64], y1: &[f64], f1: &[f64]) -> f64 {
    let (t2, t3) = (th * th, th * th * th);
    let (h00, h10, h01, h11) = (2.0 * t3 - 3.0 * t2 + 1.0, t3 - 2.0 * t2 + th, -2.0 * t3 + 3.0 * t2, t3 - t2);
    h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i]
}

/// The states of the watched elements and the speeds of the watched cars at one end of the
/// bracket of a switch, at `at` (s from the step start), in the order of the watch's lists.
struct BracketEnd {
    at: f64,
    leaves: Vec<LeafState>,
    v: Vec<f64>,
    /// at a probe: the interfaces it evaluated, and the force and deflection of each and of
    /// each of its elements, in that order (the peaks at a switch, see
    /// [`crate::result::Recorder::track_bracket_peaks`])
    ifaces: Vec<usize>,
    peaks: Vec<f64>,
}

impl BracketEnd {
    fn of(at: f64, w: &Watch, lay: &Layout, leaves: &[LeafState], y: &[f64]) -> BracketEnd {
        let v = w.cars.iter().map(|c| y[lay.v + c.0]).collect();
        BracketEnd { at, leaves: w.leaves.iter().map(|&l| leaves[l]).collect(), v, ifaces: Vec::new(), peaks: Vec::new() }
    }

    fn probe(at: f64, m: &Model, w: &Watch, lay: &Layout, sc: &Scratch, y: &[f64]) -> BracketEnd {
        let mut end = BracketEnd::of(at, w, lay, &sc.leaves, y);
        end.ifaces.clone_from(&w.ifaces);
        end.peaks.reserve_exact(w.ifaces.iter().map(|&i| 2 + 2 * m.interfaces[i].leaves.len()).sum());
        for &i in &w.ifaces {
            end.peaks.extend([sc.iface_force[i], sc.iface_defl[i]]);
            end.peaks.extend(m.interfaces[i].leaves.iter().flat_map(|&l| [sc.leaves[l].f, sc.leaves[l].d]));
        }
        end
    }

    /// Keep the entries of the watched elements and cars that `narrow` (a part of `w`) keeps.
    fn narrow_to(&mut self, w: &Watch, narrow: &Watch) {
        let mut k = 0;
        self.leaves.retain(|_| {
            k += 1;
            narrow.leaves.contains(&w.leaves[k - 1])
        });
        let mut k = 0;
        self.v.retain(|_| {
            k += 1;
            narrow.cars.iter().any(|c| c.0 == w.cars[k - 1].0)
        });
    }
}

/// Where the first switch probably lies in (lo, hi) (s from the step start): the earliest of
/// the switched elements' own guesses ([`crate::element::Element::switch_fraction`]) and of the
/// sliding cars' zero crossings of speed. None when one of them cannot tell.
fn predict_switch(m: &Model, hist: &History, w: &Watch, lo: &BracketEnd, hi: &BracketEnd) -> Option<f64> {
    let mut first = f64::INFINITY;
    for (k, &l) in w.leaves.iter().enumerate() {
        let el = &m.leaves[l].element;
        if w.differs(m, l, &hi.leaves[k], &hist.leaves[l]) {
            first = first.min(el.switch_fraction(&hist.leaves[l], &lo.leaves[k], &hi.leaves[k], hi.at - lo.at, w.kinks)?);
        }
    }
    for (k, &(j, _)) in w.cars.iter().enumerate() {
        let (a, b) = (lo.v[k], hi.v[k]);
        match hist.modes[j] {
            Mode::Slip(_) if a * b < 0.0 => first = first.min(a / (a - b)),
            Mode::Slip(_) => {}
            // when the static limit gives way is not known from the speeds
            _ => return None,
        }
    }
    first.is_finite().then_some(lo.at + first * (hi.at - lo.at))
}

/// Stiffness test of [`Stepper::stiffness`]: the estimate of h·|λ| above which a step lies on
/// the boundary of Dormand–Prince's stability region (which crosses the negative real axis
/// at about −3.3), and how many such accepted steps, with fewer than [`STIFF_RESET`] others
/// between them, make the run stiff there (the DOPRI5 code's figures).
const STIFF_H_LAMBDA: f64 = 3.25;
const STIFF_STEPS: u32 = 15;
const STIFF_RESET: u32 = 6;

/// The stiffness test's count over the accepted steps: the run of stiff steps, and of other
/// steps since the last stiff one.
#[derive(Default)]
struct StiffRun {
    stiff: u32,
    calm: u32,
}

impl StiffRun {
    /// Count a step of estimate `h_lambda`; whether the run has just become stiff here.
    fn count(&mut self, h_lambda: f64) -> bool {
        if h_lambda > STIFF_H_LAMBDA {
            self.calm = 0;
            self.stiff += 1;
            self.stiff == STIFF_STEPS
        } else {
            self.calm += 1;
            if self.calm == STIFF_RESET {
                self.stiff = 0;
            }
            false
        }
    }
}

/// Width of the final bracket around two predictions that agree, as a fraction of the
/// location width: a tight bracket costs no more probes and puts the step's end at a steady
/// distance past the switch (RK4 results then converge smoothly with the step).
const CLOSE: f64 = 0.25;

/// How far a leap may go past a prediction that falls short, in multiples of its lead (see
/// [`leap`]).
const MAX_LEAP: f64 = 20.0;

/// Rounds of predicted probes within which the bracket of a switch must halve, else it is bisected.
const ROUNDS_TO_HALVE: usize = 4;

/// Locate the first regime switch of a step of size hs from (t, y, f0) that ended in another
/// regime (its end in `st`), on the step's interpolant ([`Stepper::interpolate`]), to within
/// `width`, after `from` (s from the step start; no switch of the watch lies before it).
/// Returns the final bracket: the switch has happened at its end, not `width` before; its
/// start is the last state before the switch (where a tube reaches its trigger force, which
/// the next committed state has already left); and the part of the watch that has switched
/// at its end, in the order of the end's states.
/// Each probe evaluates only the watched interfaces. A probe goes to the predicted switch;
/// once two predictions in a row agree to within `width`, two probes just past and just before
/// it close the bracket (to [`CLOSE`] · `width`); predictions that keep falling on one side
/// of it leap ahead ([`leap`]). A bracket that [`ROUNDS_TO_HALVE`] rounds have not halved is
/// bisected.
#[allow(clippy::too_many_arguments)]
fn locate_switch(
    m: &Model,
    lay: &Layout,
    hist: &History,
    w: &Watch,
    t: f64,
    hs: f64,
    width: f64,
    from: f64,
    y: &[f64],
    f0: &[f64],
    st: &mut Stepper,
) -> Result<(BracketEnd, BracketEnd, Watch)> {
    // what a probe reads: the displacements and speeds of the watched cars and of the cars at
    // the watched interfaces, and the deflections of the rate elements
    let mut needed: Vec<usize> = (lay.s..lay.w_rate).collect();
    let cars = w.ifaces.iter().flat_map(|&i| [m.interfaces[i].rear, m.interfaces[i].front]).flatten();
    for c in cars.chain(w.cars.iter().map(|c| c.0)) {
        needed.extend([lay.u + c, lay.v + c]);
    }
    let mut lo = BracketEnd::of(0.0, w, lay, &hist.leaves, y);
    if from > 0.0 {
        st.interpolate(from / hs, hs, y, f0, Some(&needed));
        if watch_changed(m, lay, hist, t + from, &st.ytmp, &mut st.err, &mut st.stage, w)?.is_empty() {
            lo = BracketEnd::probe(from, m, w, lay, &st.stage, &st.ytmp);
        }
    }
    let mut hi = BracketEnd::of(hs, w, lay, &st.end.leaves, &st.y_new);
    // the elements and cars still in question: once a probe finds a switch, only those that
    // have switched there (the first switch is one of theirs)
    let mut cur = std::borrow::Cow::Borrowed(w);
    // bracket widths before the last rounds
    let mut widths = [f64::INFINITY; ROUNDS_TO_HALVE];
    let mut last_guess = f64::NAN;
    // the last round's bracket and prediction
    let mut last: Option<(f64, f64, f64)> = None;
    while hi.at - lo.at > width {
        let before = hi.at - lo.at;
        // predictions that creep up on the switch: bisect once
        let bisect = before > 0.5 * widths[0];
        widths.rotate_left(1);
        widths[ROUNDS_TO_HALVE - 1] = before;
        let guess = if bisect { None } else { predict_switch(m, hist, &cur, &lo, &hi) };
        let leap = guess.and_then(|p| leap(last, lo.at, hi.at, p, width));
        last = guess.map(|p| (lo.at, hi.at, p));
        let probes = match (guess, leap) {
            // two guesses in a row that agree to the width: close the bracket around them
            (Some(p), _) if (p - last_guess).abs() < width => [Some(p + 0.5 * CLOSE * width), Some(p - 0.5 * CLOSE * width)],
            // a leap past a prediction that will fall short again, then the prediction, which
            // closes the bracket from below if the leap went beyond the switch
            (Some(p), Some(q)) if q > p => [Some(q), Some(p)],
            // (from above, the leap alone: below it the prediction would tell nothing more)
            (Some(_), Some(q)) => [Some(q), None],
            (Some(p), None) => [Some(p), None],
            // a switch right at the start (a contact that closes, a buffer that leaves its
            // curve on the turn it has just made) is common and not guessed: look there first
            (None, _) if lo.at == 0.0 && !bisect => [Some(0.5 * width), None],
            (None, _) => [Some(0.5 * (lo.at + hi.at)), None],
        };
        last_guess = guess.unwrap_or(f64::NAN);
        for x in probes.into_iter().flatten() {
            if hi.at - lo.at <= width {
                break;
            }
            // kept inside the bracket
            let x = x.clamp(lo.at + 0.01 * width, hi.at - 0.01 * width);
            st.interpolate(x / hs, hs, y, f0, Some(&needed));
            let narrow = watch_changed(m, lay, hist, t + x, &st.ytmp, &mut st.err, &mut st.stage, &cur)?;
            let end = BracketEnd::probe(x, m, &cur, lay, &st.stage, &st.ytmp);
            if !narrow.is_empty() {
                hi = end;
                if narrow.leaves.len() < cur.leaves.len() || narrow.cars.len() < cur.cars.len() {
                    lo.narrow_to(&cur, &narrow);
                    hi.narrow_to(&cur, &narrow);
                    cur = std::borrow::Cow::Owned(narrow);
                }
            } else {
                lo = end;
                // the switch lies beyond this probe: one before it would tell nothing
                break;
            }
        }
    }
    Ok((lo, hi, cur.into_owned()))
}

/// A probe for a prediction `p` in the bracket (lo, hi) that is likely to fall on the same side
/// of the switch as the last round's (`last`: its bracket and prediction): when one end of the
/// bracket has just moved to the last prediction while the other stayed (the far end, often
/// the step's end long past the switch, is a poor guide), each prediction falls short by a
/// lead that shrinks about geometrically (regula falsi creeping up on the root). Summing that
/// series (a secant through the last two leads, at most [`MAX_LEAP`] leads on) lands near
/// the switch. None when the bracket is not creeping, or the leap would not land inside it.
fn leap(last: Option<(f64, f64, f64)>, lo: f64, hi: f64, p: f64, width: f64) -> Option<f64> {
    let (lo_prev, hi_prev, p_prev) = last?;
    let sum = |d: f64, d_prev: f64, moved: f64| (0.0 < d && d < d_prev).then(|| (d * moved / (d_prev - d)).min(MAX_LEAP * d));
    let q = if lo > lo_prev && hi == hi_prev {
        lo + sum(p - lo, p_prev - lo_prev, lo - lo_prev)?
    } else if hi < hi_prev && lo == lo_prev {
        hi - sum(hi - p, hi_prev - p_prev, hi_prev - hi)?
    } else {
        return None;
    };
    (lo + width < q && q < hi - width).then_some(q)
}

/// Make the end-of-step trial the committed history: give the member of a massless chain that
/// jumped what the chain released, log events, and settle the friction regimes (which may set
/// a speed to zero). Returns whether the derivative at the new state must be re-evaluated.
/// `fresh`: the members that broke or triggered at the last commit of a step, kept for the
/// settles that follow it (a step's commit sets it). Events are stamped at `event_time`: the
/// located switch (the middle of its final bracket) when the step ends just past one, else
/// the step's end; the settles that follow a step stamp theirs at the same time.
#[allow(clippy::too_many_arguments)]
fn commit(
    m: &Model,
    lay: &Layout,
    hist: &mut History,
    end: &mut Scratch,
    y_old: &[f64],
    y_new: &mut [f64],
    event_time: f64,
    settle: bool,
    fresh: &mut Vec<usize>,
    events: &mut Vec<Event>,
) -> bool {
    if !settle {
        fresh.clear();
        let jumps = flag::BROKEN | flag::TRIGGERED;
        fresh.extend((0..m.leaves.len()).filter(|&l| end.leaves[l].flags & jumps & !hist.leaves[l].flags != 0));
    }
    let mut recompute = false;
    for (i, iface) in m.interfaces.iter().enumerate() {
        // Where a massless chain jumps (a plateau that flowed, a bolt that broke) or, at a
        // settle, re-equilibrates at once, the elements' own paths miss what the chain released;
        // the member that yielded dissipates it: one whose law jumped over the step (it broke
        // or triggered; the solve may have found the jump elsewhere, or none, its end already
        // beyond it), else the one the solve found at the jump, else at a settle the one that
        // flowed most.
        let flow = |l: &usize| end.leaves[*l].p - hist.leaves[*l].p;
        let taker = iface
            .leaves
            .iter()
            .copied()
            .find(|l| fresh.contains(l))
            .or(end.jump[i])
            .or_else(|| if settle { iface.leaves.iter().copied().filter(|l| flow(l) > 0.0).max_by(|a, b| flow(a).total_cmp(&flow(b))) } else { None });
        if let Some(jl) = taker {
            let w_if = y_new[lay.w_iface + i] - y_old[lay.w_iface + i];
            let mut w_el = 0.0;
            for &l in &iface.leaves {
                w_el += match m.leaves[l].work_index {
                    Some(q) => y_new[lay.w_rate + q] - y_old[lay.w_rate + q],
                    None => end.leaves[l].work - hist.leaves[l].work,
                };
            }
            end.leaves[jl].work += w_if - w_el;
        }
    }
    for (l, leaf) in m.leaves.iter().enumerate() {
        if let Some(q) = leaf.work_index {
            end.leaves[l].work = y_new[lay.w_rate + q];
        }
        let (old, new) = (hist.leaves[l].flags, end.leaves[l].flags);
        for (bit, kind) in [
            (flag::TRIGGERED, "tube_triggered"),
            (flag::BROKEN, "bolt_fractured"),
            (flag::LIMIT, "stroke_limit_exceeded"),
            (flag::SOLID, "solid_contact"),
        ] {
            if new & bit != 0 && old & bit == 0 {
                events.push(Event { time_s: event_time, kind: kind.into(), location: leaf.name.clone() });
            }
        }
        if leaf.kind == "gap" {
            let closed = end.leaves[l].branch == crate::element::branch::CLOSED;
            let was = hist.leaves[l].branch == crate::element::branch::CLOSED;
            if closed != was {
                events.push(Event { time_s: event_time, kind: if closed { "contact" } else { "separation" }.into(), location: leaf.name.clone() });
            }
        }
    }
    for j in 0..lay.n_cars {
        let old = hist.modes[j];
        let mut new = end.modes[j];
        if let (Mode::Slip(d_old), Mode::Slip(d_new)) = (old, new) {
            if d_old != d_new {
                // speed crossed zero: stick if the static limit holds, else slide the other way
                let car = &m.cars[j];
                let fr = &m.friction[car.friction.expect("sliding cars are braked")];
                let limit = fr.static_mu * car.mass * m.gravity;
                let fc = end.car_accel[j] * car.mass - end.friction_force[j];
                if fc.abs() <= limit {
                    // the speed left over from the located crossing is taken by the brake
                    brake_to_rest(m, lay, j, y_new);
                    new = Mode::Stuck;
                } else {
                    new = Mode::Slip(if fc > 0.0 { 1 } else { -1 });
                }
                recompute = true;
            }
        }
        if new != old {
            let kind = match new {
                Mode::Stuck => "car_stuck",
                Mode::Slip(_) => "car_sliding",
                Mode::Free => "car_free",
            };
            events.push(Event { time_s: event_time, kind: kind.into(), location: m.cars[j].name.clone() });
            recompute = true;
        }
        end.modes[j] = new;
    }
    hist.take(m, end);
    recompute
}

/// A car that stays stuck stands still: a speed that the step left it (from stages in which
/// it slipped, such as under a frozen law continued past its switch) is taken by its brake, as
/// when a sliding car sticks (see [`commit`]). Whether any car was stopped.
fn stop_stuck_cars(m: &Model, lay: &Layout, hist: &History, end: &Scratch, y_new: &mut [f64]) -> bool {
    let mut stopped = false;
    for j in 0..lay.n_cars {
        if hist.modes[j] == Mode::Stuck && end.modes[j] == Mode::Stuck && y_new[lay.v + j] != 0.0 {
            brake_to_rest(m, lay, j, y_new);
            stopped = true;
        }
    }
    stopped
}

/// Car j's brake takes its speed: ½mv² into its friction work, the speed to zero.
fn brake_to_rest(m: &Model, lay: &Layout, j: usize, y_new: &mut [f64]) {
    let v = y_new[lay.v + j];
    y_new[lay.w_fric + j] += 0.5 * m.cars[j].mass * v * v;
    y_new[lay.v + j] = 0.0;
}

/// A chain that is not at rest with all its members undeflected (a preloaded rubber buffer in
/// series: its preload pushes the others) settles at t = 0, before the cars have moved: the
/// members' works from the undeflected state then add up to what the chain released (less
/// than zero), not to the interface's work (zero). As at a jump (see [`commit`]), the member
/// that released the most on its way there dissipates it.
fn book_initial_settle(m: &Model, end: &mut Scratch) {
    for iface in &m.interfaces {
        // (an element with a work rate has done none yet)
        let works = || iface.leaves.iter().filter(|&&l| m.leaves[l].work_index.is_none());
        let released: f64 = -works().map(|&l| end.leaves[l].work).sum::<f64>();
        if let Some(&taker) = works().min_by(|&&a, &&b| end.leaves[a].work.total_cmp(&end.leaves[b].work)) {
            if released > 0.0 {
                end.leaves[taker].work += released;
            }
        }
    }
}

/// Did an evaluation at the committed state find other element forces than committed (a chain
/// that re-equilibrates once a member has changed its law)?
fn forces_moved(hist: &History, end: &Scratch) -> bool {
    hist.leaves.iter().zip(&end.leaves).any(|(a, b)| (a.f - b.f).abs() > 1e-6 * a.f.abs().max(1e3))
}

/// Name of the model item that holds state component i.
fn describe(m: &Model, lay: &Layout, i: usize) -> String {
    if i < lay.v {
        format!("displacement of car '{}'", m.cars[i - lay.u].name)
    } else if i < lay.s {
        format!("speed of car '{}'", m.cars[i - lay.v].name)
    } else if i < lay.w_rate {
        let j = i - lay.s;
        let owner = m.nodes.iter().find_map(|n| match n {
            crate::model::Node::Series { rates, .. } => rates.iter().find(|r| r.1 == j).map(|r| r.0),
            _ => None,
        });
        let leaf = owner.map(|n| m.first_leaf(n)).map(|l| m.leaves[l].name.clone()).unwrap_or_default();
        format!("stroke of '{leaf}'")
    } else if i < lay.w_iface {
        let q = i - lay.w_rate;
        let leaf = m.leaves.iter().find(|l| l.work_index == Some(q)).map(|l| l.name.clone()).unwrap_or_default();
        format!("work of '{leaf}'")
    } else if i < lay.w_fric {
        format!("work at interface '{}'", m.interfaces[i - lay.w_iface].name)
    } else {
        format!("friction work of car '{}'", m.cars[i - lay.w_fric].name)
    }
}

/// Simulate the compiled model. `progress(t)` is called now and then with the simulated time;
/// returning false cancels the run. On a machine of more than one core, the output samples
/// inside the steps are evaluated on a thread of their own while the steps go on: the same
/// result as [`simulate_with`] bit for bit (the heavy collision: about 1.1 to 1.5 times the time
/// of a run without series, against 1.6 times with the samples on the stepping thread).
pub fn simulate(m: &Model, o: &Options, progress: &mut dyn FnMut(f64) -> bool) -> Result<SimResult> {
    let aside = o.output_dt.is_some() && crate::batch::default_threads() > 1;
    run(m, o, true, aside, progress)
}

/// [`simulate`] on one thread, with `series = false` keeping only the summary, statistics and
/// events (no time series, as [`SimResult::without_series`]): the output samples inside the
/// steps are then not evaluated at all, which saves about 40 % of the heavy collision's cost
/// at a 1 ms grid. The run itself (steps, energies, final state, events) is the same bit for bit.
/// The peaks (forces, accelerations, deflections) are then those of the committed states and
/// of the states at each located switch and free turn: a force that peaks at a switch or a
/// turn (a buffer's reversal, a tube's trigger) comes out the same, one that peaks inside a
/// step can come out lower (a spring contact or a damper at its highest speed; on the heavy
/// collision at rtol 1e-3 every peak comes out as with the samples). `max_abs_balance_error`
/// is then over the committed states.
pub fn simulate_with(m: &Model, o: &Options, series: bool, progress: &mut dyn FnMut(f64) -> bool) -> Result<SimResult> {
    run(m, o, series, false, progress)
}

/// A run, with the samples evaluated `aside` on a thread of their own (see [`Sampler`]) or here.
fn run(m: &Model, o: &Options, series: bool, aside: bool, progress: &mut dyn FnMut(f64) -> bool) -> Result<SimResult> {
    o.validate()?;
    let start = std::time::Instant::now();
    let lay = Layout::of(m);
    let e0 = m.initial_energy();
    if !aside {
        let here = Samples::Here(Box::new(Sampler::new(m, &lay, o, e0, series)));
        let mut rec = Recorder::new(m, o, e0, series, here);
        let (mut stats, events, hist) = integrate(m, o, &lay, e0, &mut rec, progress)?;
        stats.wall_time_s = start.elapsed().as_secs_f64();
        return Ok(rec.finish(m, o, stats, events, hist, None));
    }
    std::thread::scope(|scope| {
        let queue: Arc<Queue<Vec<Job>>> = Arc::default();
        let (done, spent) = mpsc::channel();
        let lay = &lay;
        let inbox = queue.clone();
        let worker = scope.spawn(move || {
            let _taking = Taking(&inbox);
            let mut sampler = Sampler::new(m, lay, o, e0, true);
            while let Some(mut batch) = inbox.take() {
                batch.iter_mut().for_each(|job| sampler.run(m, lay, job));
                let _ = done.send(batch);
            }
            sampler
        });
        let mut rec = Recorder::new(m, o, e0, true, Samples::Aside(Aside::new(queue, spent)));
        let outcome = integrate(m, o, lay, e0, &mut rec, progress);
        // the later half of the samples still waiting is done here meanwhile (in rows that
        // grow as they go: no room for a whole run)
        let mut later = Sampler::new(m, lay, o, e0, false);
        for mut batch in rec.stop_sending() {
            batch.iter_mut().for_each(|job| later.run(m, lay, job));
        }
        let mut sampler = worker.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
        sampler.append(later);
        // a sample that failed came before anything the steps did after it
        if let Some(e) = sampler.take_error() {
            return Err(e);
        }
        let (mut stats, events, hist) = outcome?;
        stats.wall_time_s = start.elapsed().as_secs_f64();
        Ok(rec.finish(m, o, stats, events, hist, Some(sampler)))
    })
}

/// The step loop of a run from its initial state to t_end, recording into `rec`: the solver's
/// counters, the events and the final history.
fn integrate(m: &Model, o: &Options, lay: &Layout, e0: f64, rec: &mut Recorder, progress: &mut dyn FnMut(f64) -> bool) -> Result<(SolverStats, Vec<Event>, History)> {
    let lay = *lay;
    let n = lay.len;
    let mut y = vec![0.0; n];
    for (j, c) in m.cars.iter().enumerate() {
        y[lay.v + j] = c.v0;
    }
    // the frozen laws' pieces of curve end at the kinks that steps land on
    // (and a frozen law holds while it stays within atol of the ordinary law's range)
    let mut hist = History::initial(m, o.kinks().unwrap_or(f64::INFINITY), o.atol);
    for (j, c) in m.cars.iter().enumerate() {
        if c.friction.is_some() && c.v0 != 0.0 {
            hist.modes[j] = Mode::Slip(if c.v0 > 0.0 { 1 } else { -1 });
        }
    }
    let e_scale = e0.max(1.0);
    let mut st = Stepper {
        k: vec![vec![0.0; n]; 7],
        ytmp: vec![0.0; n],
        y_new: vec![0.0; n],
        f_new: vec![0.0; n],
        err: vec![0.0; n],
        acc: vec![0.0; n],
        stage: Scratch::new(m),
        end: Scratch::new(m),
        rhs_evals: 0,
        freeze: false,
        f_frozen: vec![0.0; n],
        frozen_end: false,
        y6: vec![0.0; n],
    };
    let mut stiff_run = StiffRun::default();
    // RK4 takes a step again up to a switch (see `from_interpolant`): frozen stages would not
    // serve it
    let freeze = o.locate_events && o.method == Method::Dopri5;
    // the members that broke or triggered at the last step's commit (see `commit`)
    let mut fresh: Vec<usize> = Vec::new();
    let mut f0 = vec![0.0; n];
    // the state at t = 0 defines the initial regimes
    rhs(m, &lay, &hist, 0.0, &y, &mut f0, &mut st.end)?;
    st.rhs_evals += 1;
    book_initial_settle(m, &mut st.end);
    hist.take(m, &st.end);
    rec.record(m, &lay, 0.0, &y, &st.end);

    let mut stats = SolverStats::default();
    let mut events: Vec<Event> = Vec::new();
    let mut t = 0.0;
    let mut h = match o.method {
        Method::Rk4 => o.dt,
        Method::Dopri5 => o.h_init.unwrap_or((1e-3 * o.rtol.powf(0.2)).min(o.h_max)),
    };
    let mut attempts: u64 = 0;
    let mut tiny_events = 0u32;
    let mut next_report = 0u64;
    let t_end = o.t_end;
    // the run ends where the recorder records its final state: a step that a located switch
    // ends just short of t_end is the last one, not followed by one of a picosecond
    while !reached_end(t, t_end) {
        if attempts >= o.max_steps {
            return Err(SimError::TooManySteps { time_s: t, steps: attempts });
        }
        let mut hs = match o.method {
            // realign to the fixed grid after an event-shortened step
            Method::Rk4 => {
                let next_grid = ((t / o.dt + 1e-9).floor() + 1.0) * o.dt;
                (next_grid - t).min(o.dt)
            }
            Method::Dopri5 => h.min(o.h_max),
        };
        if t + hs > t_end * (1.0 - 1e-12) {
            hs = t_end - t;
        }
        attempts += 1;
        st.freeze = freeze;
        let mut err = st.step(m, &lay, &hist, o, e_scale, t, &y, &f0, hs)?;
        // the elements and cars that end the step in another regime, if any, and a switch is to
        // be located
        let locate = o.locate_events && hs > o.event_tol && tiny_events < 40;
        let mut switch = if locate { Watch::changed(m, &hist, &st.end, o.kinks()) } else { None };
        // a stage that took an element out of its committed regime while the step's end shows
        // no switch of it (it came back, or the switch lies beyond the step): its frozen law
        // was not its law there, so the step is taken again with the ordinary laws. Likewise
        // a car that slipped or stuck in a stage and not at the step's end.
        let left_and_back = |w: Option<&Watch>| {
            (st.stage.any_left && (0..m.leaves.len()).any(|l| st.stage.left[l] && !w.is_some_and(|w| w.leaves.contains(&l))))
                || (st.stage.cars_left && w.is_none_or(|w| w.cars.is_empty()))
        };
        if left_and_back(switch.as_ref()) {
            st.freeze = false;
            stats.unfrozen_steps += 1;
            err = st.step(m, &lay, &hist, o, e_scale, t, &y, &f0, hs)?;
            switch = if locate { Watch::changed(m, &hist, &st.end, o.kinks()) } else { None };
        }
        // a switch to locate, and whether the state there can come from the step's interpolant:
        // with Dormand–Prince (whose continuous extension is of the order of its steps; RK4's
        // cubic ones are an order lower, and it takes the step again), when every element that
        // switched followed its frozen law through the stages (which keeps the interpolant
        // accurate up to the switch) and no car changed its friction regime
        let from_interpolant = st.freeze
            && switch.as_ref().is_some_and(|w| w.cars.is_empty() && w.leaves.iter().all(|&l| Element::can_freeze(&hist.prep[l])));
        if let Some(w) = switch.as_ref().filter(|_| from_interpolant) {
            err = st.freeze_end(m, &lay, &hist, o, e_scale, t, &y, hs, &w.ifaces)?;
        }
        if o.method == Method::Dopri5 {
            if !(err <= 1.0) {
                stats.rejected += 1;
                let fac = if err.is_finite() { (0.9 * err.powf(-0.2)).clamp(0.1, 0.9) } else { 0.1 };
                h = hs * fac;
                if h < o.h_min {
                    let worst = (0..n).max_by(|&a, &b| st.err[a].abs().partial_cmp(&st.err[b].abs()).unwrap_or(std::cmp::Ordering::Equal)).unwrap_or(0);
                    return Err(SimError::StepUnderflow { time_s: t, step_s: h, location: describe(m, &lay, worst) });
                }
                continue;
            }
            h = hs * (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
            // the stiffness test, on accepted steps whose stages all followed the laws of their
            // start and of their end (no switch)
            if switch.is_none() {
                let h_lambda = st.stiffness(&lay, hs);
                stats.stiff_steps += (h_lambda > STIFF_H_LAMBDA) as u64;
                if stiff_run.count(h_lambda) && stats.stiff_from_s.is_none() {
                    stats.stiff_from_s = Some(t);
                    stats.stiff_at = m.interfaces.get(st.stiffest_interface()).map(|i| format!("interface '{}'", i.name));
                }
            }
        }
        let mut located = false;
        // whether the step's end came from its interpolant, and the step that was
        let mut end_interpolated = false;
        let hs_long = hs;
        // where the located switch lies (s from the step start): its events are stamped there
        let mut switch_at = hs;
        let width = o.event_tol.max(1e-4 * hs);
        let mut from = 0.0;
        while let Some(watch) = switch.take() {
            // locate the first switch: [lo, hi] with no switch at lo, a switch at hi, on the
            // step's interpolant
            let (before, hi, hit) = locate_switch(m, &lay, &hist, &watch, t, hs, width, from, &y, &f0, &mut st)?;
            rec.track_bracket_peaks(m, &before.ifaces, &before.peaks);
            // free turns only (the law does not see them): the step goes on past them, to the
            // switches left, if any. The turn is a peak of deflections, forces and of the
            // accelerations of the cars they push that the step's ends do not hold: they are
            // taken at the turn.
            if hit.cars.is_empty() && hit.leaves.iter().zip(&hi.leaves).all(|(&l, s)| m.leaves[l].element.free_turn(&hist.leaves[l], s)) {
                st.interpolate(hi.at / hs, hs, &y, &f0, None);
                let (ifaces, cars) = eval_around(m, &lay, &hist, t + hi.at, &st.ytmp, &mut st.err, &mut st.stage, &hit.ifaces)?;
                rec.track_peaks_of(m, &ifaces, &cars, &st.stage);
                let mut free = watch.free;
                free.extend(&hit.leaves);
                stats.free_turns += 1;
                switch = Some(Watch::past_free_turns(m, &hist, &st.end, o.kinks(), free)).filter(|w| !w.is_empty());
                from = before.at;
                continue;
            }
            // else end the step a little past the interpolant's switch; should the switch not
            // show there yet, the step is accepted as it is and the next one finds it at once.
            // A step that already ends there is kept.
            let end = (hi.at + width).min(hs);
            if end < hs {
                if from_interpolant {
                    st.interpolate(end / hs, hs, &y, &f0, None);
                    std::mem::swap(&mut st.y_new, &mut st.ytmp);
                    end_interpolated = true;
                    rhs(m, &lay, &hist, t + end, &st.y_new, &mut st.f_new, &mut st.end)?;
                    st.rhs_evals += 1;
                } else {
                    st.step(m, &lay, &hist, o, e_scale, t, &y, &f0, end)?;
                    stats.event_steps += 1;
                }
            }
            hs = end;
            switch_at = 0.5 * (before.at + hi.at);
            located = true;
            stats.events_located += 1;
        }
        tiny_events = if located && hs <= 4.0 * o.event_tol { tiny_events + 1 } else { 0 };
        if let Some(i) = st.y_new.iter().position(|x| !x.is_finite()) {
            return Err(SimError::NonFinite { time_s: t + hs, location: describe(m, &lay, i) });
        }
        // ---- accept: output samples inside the step (they see the old history)
        let t_new = t + hs;
        // on the step's continuous extension (Dormand–Prince); where its end came from that of
        // the longer step, that one (whose end is in ytmp, with the end derivative of the laws
        // before the switch)
        let stages: &[Vec<f64>] = if o.method == Method::Dopri5 { &st.k[..6] } else { &[] };
        if end_interpolated {
            rec.sample_inside(m, &lay, &hist, t_new, t, &y, &f0, t + hs_long, &st.ytmp, &st.f_frozen, stages, false)?;
        } else {
            rec.sample_inside(m, &lay, &hist, t_new, t, &y, &f0, t_new, &st.y_new, &st.f_new, stages, located)?;
        }
        // ---- commit
        // the interfaces whose elements or cars switch (the only ones that can settle anew)
        // (a car stopped here moves the forces of the interfaces that push it: all are
        // evaluated again)
        let stopped = stop_stuck_cars(m, &lay, &hist, &st.end, &mut st.y_new);
        let switched = (located || st.end.modes != hist.modes).then(|| Watch::of(m, &hist, &st.end, Some(0.0))).filter(|_| !stopped);
        let event_time = t + switch_at.min(hs);
        let recompute = commit(m, &lay, &mut hist, &mut st.end, &y, &mut st.y_new, event_time, false, &mut fresh, &mut events) || located || stopped;
        t = t_new;
        y.copy_from_slice(&st.y_new);
        if recompute {
            // peaks of the state before it settles (a tube's trigger force); sample_at_step_end
            // tracks the settled one
            rec.track_peaks(&lay, &st.end);
            // a new regime can move the equilibrium of a massless chain at the same state (a
            // tube that has just triggered drops to its plateau): settle it at this instant.
            // Only the switched interfaces are evaluated again; the others keep the
            // end-of-step evaluation at this state (a commit changes nothing else).
            let only = switched.as_ref().map(|w| w.ifaces.as_slice());
            f0.copy_from_slice(&st.f_new);
            for _ in 0..4 {
                rhs_part(m, &lay, &hist, t, &y, &mut f0, &mut st.end, true, only, false)?;
                let moved = st.end.jump.iter().any(|j| j.is_some()) || regimes_moved(m, &hist, &st.end, o.kinks(), only) || forces_moved(&hist, &st.end);
                if !moved {
                    break;
                }
                st.y_new.copy_from_slice(&y);
                commit(m, &lay, &mut hist, &mut st.end, &y, &mut st.y_new, event_time, true, &mut fresh, &mut events);
                y.copy_from_slice(&st.y_new);
            }
        } else {
            f0.copy_from_slice(&st.f_new);
        }
        rec.sample_at_step_end(m, &lay, t, &y, &st.end);
        stats.steps += 1;
        if stats.steps >= next_report {
            next_report = stats.steps + 200;
            if !progress(t) {
                return Err(SimError::Cancelled { time_s: t });
            }
        }
    }
    progress(t);
    stats.rhs_evaluations = st.rhs_evals;
    Ok((stats, events, hist))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Five cars with rubber buffers and deformation tubes into five standing braked ones.
    fn five_into_five() -> Model {
        use crate::element::{Category, ElementKind};
        use crate::model::{CarSpec, ElementSpec, FrictionSpec, InterfaceSpec, ModelSpec, NodeSpec};
        let el = |name: &str, model: ElementKind| NodeSpec::Element(ElementSpec { name: name.into(), category: Category::Coupler, model });
        let rubber = |name: &str| {
            let deflection = vec![0.0, 0.02, 0.04, 0.06, 0.08, 0.1];
            let loading = vec![0.0, 100e3, 220e3, 380e3, 620e3, 1000e3];
            let unloading = loading.iter().map(|f| 0.3 * f).collect();
            el(name, ElementKind::RubberBuffer { deflection, loading, unloading, k_eq: 2e8, k_solid: 5e9, k_tension: 5e8 })
        };
        let tube = || el("tube", ElementKind::DeformationTube { k: 2e9, trigger_force: 900e3, plateau_stroke: vec![0.0, 0.3], plateau_force: vec![800e3, 800e3] });
        let car = |name: String, v: f64, braked: bool| CarSpec { train: name[..1].into(), name, mass: 45_000.0, velocity: v, braked, friction: braked.then(|| "brake".into()) };
        let mut cars: Vec<CarSpec> = (0..5).map(|i| car(format!("A{i}"), 15.0 / 3.6, false)).collect();
        cars.extend((0..5).map(|i| car(format!("B{i}"), 0.0, true)));
        let iface = |rear: String, front: String, assembly: NodeSpec| InterfaceSpec { name: format!("{rear}-{front}"), rear, front, assembly };
        let mut interfaces = Vec::new();
        for t in ["A", "B"] {
            interfaces.extend((0..4).map(|i| iface(format!("{t}{i}"), format!("{t}{}", i + 1), NodeSpec::Series(vec![rubber("rubber"), tube()]))));
        }
        interfaces.push(iface("A4".into(), "B0".into(), NodeSpec::Series(vec![el("contact", ElementKind::Gap { gap: 0.0, k: 5e9 }), rubber("rubber_a"), rubber("rubber_b")])));
        let friction = [("brake".to_string(), FrictionSpec { speed: vec![0.0, 100.0], mu: vec![0.15, 0.15], static_mu: None })].into();
        Model::compile(&ModelSpec { name: "5+5".into(), gravity: 9.81, cars, friction, interfaces }).unwrap()
    }

    /// A car that stays stuck over a step ends it standing: a speed the step left it goes to
    /// its brake (½mv²); a car that slides keeps its speed.
    #[test]
    fn a_car_that_stays_stuck_ends_the_step_standing() {
        let m = five_into_five();
        let lay = Layout::of(&m);
        let hist = History::initial(&m, f64::INFINITY, 1e-9);
        let mut end = Scratch::new(&m);
        end.modes.clone_from(&hist.modes);
        let j = m.cars.iter().position(|c| c.friction.is_some()).unwrap();
        assert_eq!(hist.modes[j], Mode::Stuck);
        let mut y = vec![0.0; lay.len];
        y[lay.v + j] = 0.01;
        assert!(stop_stuck_cars(&m, &lay, &hist, &end, &mut y));
        assert_eq!(y[lay.v + j], 0.0);
        assert_eq!(y[lay.w_fric + j], 0.5 * m.cars[j].mass * 0.01 * 0.01);
        // breaking away in this step: it slides on
        y[lay.v + j] = 0.01;
        end.modes[j] = Mode::Slip(1);
        assert!(!stop_stuck_cars(&m, &lay, &hist, &end, &mut y));
        assert_eq!(y[lay.v + j], 0.01);
    }

    /// The samples evaluated on a thread of their own while the steps go on give the run of
    /// one thread bit for bit (series, peaks, summary, counters), with either solver; a run
    /// cancelled part way ends with the sampler joined.
    #[test]
    fn samples_evaluated_aside_are_those_of_one_thread_bit_for_bit() {
        let m = five_into_five();
        let rk4 = Options { method: Method::Rk4, dt: 3e-4, t_end: 1.5, ..Default::default() };
        // samples every 0.1 ms: the sampler falls behind the long steps, and the stepping
        // thread does the later half of what waits at the end
        let dopri = Options { rtol: 1e-4, atol: 1e-7, t_end: 1.5, output_dt: Some(1e-4), ..Default::default() };
        for o in [rk4, dopri] {
            let [mut one, mut aside] = [false, true].map(|aside| run(&m, &o, true, aside, &mut |_| true).unwrap());
            assert!(one.n_samples() == (1.5 / o.output_dt.unwrap()).round() as usize + 1 && one.events.len() > 10, "{} samples, {:?}", one.n_samples(), one.events);
            let bits = |r: &mut SimResult| -> Vec<Vec<u64>> { r.series_mut().iter().map(|v| v.iter().map(|x| x.to_bits()).collect()).collect() };
            assert!(bits(&mut one) == bits(&mut aside), "{:?}: series differ", o.method);
            (one.stats.wall_time_s, aside.stats.wall_time_s) = (0.0, 0.0);
            assert_eq!(one.stats, aside.stats);
            assert_eq!(one.events, aside.events);
            assert_eq!(one.summary, aside.summary);
            let cancelled = run(&m, &o, true, true, &mut |t| t < 0.5);
            assert!(matches!(cancelled, Err(SimError::Cancelled { time_s }) if time_s >= 0.5), "{cancelled:?}");
        }
    }

    /// A sample that fails on the sampler's own thread is kept for the run to report (on one
    /// thread it would stop the run there), and the jobs after it are skipped.
    #[test]
    fn a_sample_that_fails_aside_is_kept_and_the_jobs_after_it_skipped() {
        let m = five_into_five();
        let o = Options::default();
        let lay = Layout::of(&m);
        let hist = History::initial(&m, f64::INFINITY, o.atol);
        let mut sampler = Sampler::new(&m, &lay, &o, m.initial_energy(), true);
        let rest = vec![0.0; lay.len];
        // the samples at 1 and 2 ms inside a step from 0 to 2.5 ms
        let job = |y0: &[f64]| Job::Inside { first: 1, end: 3, t0: 0.0, t1: 2.5e-3, y0: y0.to_vec(), f0: rest.clone(), y1: rest.clone(), f1: rest.clone(), k: Vec::new(), hist: hist.clone(), past_switch: false };
        sampler.run(&m, &lay, &mut job(&rest));
        assert_eq!(sampler.rows(), 2);
        assert!(sampler.take_error().is_none());
        let mut broken = rest.clone();
        broken[lay.u] = f64::NAN;
        sampler.run(&m, &lay, &mut job(&broken));
        sampler.run(&m, &lay, &mut job(&rest));
        assert_eq!(sampler.rows(), 2);
        let e = sampler.take_error();
        assert!(matches!(e, Some(SimError::NonFinite { .. } | SimError::NoConvergence { .. })), "{e:?}");
    }

    /// One Dormand–Prince step of y' = y from y0 = 1: (y1, stages, k7).
    fn dp_step(h: f64) -> (f64, Vec<Vec<f64>>, f64) {
        let mut k = vec![vec![0.0]; 6];
        k[0][0] = 1.0;
        for s in 1..6 {
            let y = 1.0 + h * (0..s).map(|j| A[s][j] * k[j][0]).sum::<f64>();
            k[s][0] = y;
        }
        let y1 = 1.0 + h * (0..6).map(|j| B5[j] * k[j][0]).sum::<f64>();
        (y1, k, y1)
    }

    /// Regula falsi creeping up on a root at 1 from below (leads 0.5, then 0.25: ratio ½) and
    /// down on a root at 2 from above (leads 1, then 0.5): the leap sums the series.
    #[test]
    fn a_leap_sums_the_leads_of_a_creeping_bracket() {
        let close = |a: Option<f64>, b: f64| a.is_some_and(|a| (a - b).abs() < 1e-12);
        // bracket (0, 4), prediction 0.5; the lower end moved there, prediction 0.75:
        // 0.75 + 0.25·0.5/(0.5 − 0.25) = 1
        assert!(close(leap(Some((0.0, 4.0, 0.5)), 0.5, 4.0, 0.75, 1e-6), 1.0));
        // bracket (0, 4), prediction 3; the upper end moved there, prediction 2.5: 3 − 0.5·1/(1 − 0.5) = 2
        assert!(close(leap(Some((0.0, 4.0, 3.0)), 0.0, 3.0, 2.5, 1e-6), 2.0));
        // not creeping: both ends moved, or the lead did not shrink
        assert_eq!(leap(Some((0.0, 4.0, 0.5)), 0.5, 3.0, 0.75, 1e-6), None);
        assert_eq!(leap(Some((0.0, 4.0, 0.5)), 0.5, 4.0, 1.5, 1e-6), None);
        assert_eq!(leap(None, 0.5, 4.0, 0.75, 1e-6), None);
        // a leap that would not land inside the bracket by the width
        assert_eq!(leap(Some((0.0, 1.01, 0.5)), 0.5, 1.01, 0.75, 0.02), None);
        // leads that hardly shrink (1, then 0.99): at most MAX_LEAP leads on
        assert!(close(leap(Some((0.0, 100.0, 1.0)), 1.0, 100.0, 1.99, 1e-6), 1.0 + MAX_LEAP * 0.99));
    }

    #[test]
    fn dense_output_is_fourth_order() {
        let err = |h: f64| {
            let (y1, k, k7) = dp_step(h);
            (dense_output(0, 0.4, h, &[1.0], &[y1], &k, &[k7]) - (0.4 * h).exp()).abs()
        };
        let (e1, e2) = (err(0.2), err(0.1));
        assert!(e1 < 1e-7, "{e1}");
        // local error O(h^5): halving h divides it by about 32
        assert!(e1 / e2 > 20.0, "{e1} {e2}");
        // the ends are the step's own
        let (y1, k, k7) = dp_step(0.1);
        assert_eq!(dense_output(0, 1.0, 0.1, &[1.0], &[y1], &k, &[k7]), y1);
        assert_eq!(dense_output(0, 0.0, 0.1, &[1.0], &[y1], &k, &[k7]), 1.0);
    }
}
