//! Element models. Every element maps its deflection history to a force and follows the
//! trial/commit contract: [`Element::trial`] computes a trial state from the last *committed*
//! state and never changes it; the solver stores the trial as the new committed state only when
//! it accepts a step. Repeating a trial therefore always gives the same answer.
//!
//! Sign convention: deflection positive in compression (buff), force positive when compressive.
//!
//! Two families:
//! * *static* elements (springs, rubber buffer, tube, bolt, body, crush, gap): force is a
//!   non-decreasing function of deflection for a given committed history. They provide the
//!   forward law (`trial`) and its generalised inverse (`deflection_at`), which the series
//!   equilibrium solve uses.
//! * *rate* elements (dampers, hydraulic buffer): force depends on the deflection rate; inside a
//!   series chain their deflection is an ODE state and `velocity_for_force` gives its rate.
use crate::error::{Result, SimError};
use crate::table::{ForceMap, Table, VelocityExtrapolation};
use serde::{Deserialize, Serialize};

/// A stand-in for "unbounded" deflection of the generalised inverse (a plateau that flows or a
/// gap that opens without limit). Large against any stroke, small enough for clean arithmetic.
pub const BIG: f64 = 1.0e3;

/// Relative force band within which a flowing element counts as still flowing. The series
/// equilibrium is solved to about 1e-9 of the force; a state that settles at its yield force
/// must not flip to "elastic" on that noise (each flip would be an event).
const TIE: f64 = 1e-7;
/// The same band in deflection, m.
const TIE_D: f64 = 1e-10;
/// Deflection rate below which a change of direction is not an event, m/s.
pub(crate) const REVERSAL_DEADBAND: f64 = 1e-4;

/// Energy category for the paper's tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    #[default]
    Coupler,
    CarBody,
}

/// Sticky flags kept in the committed state.
pub mod flag {
    pub const TRIGGERED: u8 = 1; // tube has started to deform
    pub const BROKEN: u8 = 2; // shear bolt has fractured
    pub const LIMIT: u8 = 4; // stroke used up (tube solid) — a design-limit exceedance
    pub const SOLID: u8 = 8; // reached solid contact at least once (rubber, hydraulic)
}

/// Regimes ("branches") of the piecewise laws. A change between the committed and the trial
/// regime is an event: the solver shortens the step to land on it.
pub mod branch {
    pub const ELASTIC: u8 = 0;
    pub const LOADING: u8 = 1;
    pub const NEUTRAL: u8 = 2;
    pub const UNLOADING: u8 = 3;
    pub const SOLID: u8 = 4;
    pub const TENSION: u8 = 5;
    pub const PLASTIC: u8 = 6;
    pub const OPEN: u8 = 7;
    pub const CLOSED: u8 = 8;
    pub const AT_REST: u8 = 9;
    pub const STROKING: u8 = 10;
    pub const RETURNING: u8 = 11;
    pub const FREE: u8 = 12;

    pub fn name(b: u8) -> &'static str {
        match b {
            ELASTIC => "elastic",
            LOADING => "loading",
            NEUTRAL => "neutral",
            UNLOADING => "unloading",
            SOLID => "solid",
            TENSION => "tension",
            PLASTIC => "plastic",
            OPEN => "open",
            CLOSED => "closed",
            AT_REST => "at_rest",
            STROKING => "stroking",
            RETURNING => "returning",
            FREE => "free",
            _ => "unknown",
        }
    }
}

/// The discrete part of an element state (see [`Element::regime`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Regime {
    pub branch: u8,
    pub dir: i8,
    pub flags: u8,
    pub segment: u32,
}

/// The state of one element. One plain `Copy` struct for every kind keeps trial/commit cheap.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LeafState {
    /// deflection, m (for a rate element inside a series chain: its ODE state)
    pub d: f64,
    /// force, N
    pub f: f64,
    /// deflection rate, m/s
    pub rate: f64,
    /// rubber: anchor of the neutral line (deflection, force of the last reversal)
    pub a_d: f64,
    pub a_f: f64,
    /// plastic deflection (tube, crush, body) or the deflection at fracture (bolt), m
    pub p: f64,
    /// largest deflection reached, m
    pub max_d: f64,
    /// rubber: where the committed branch meets the curve of its direction (cached, m)
    pub hs: f64,
    /// direction of the last motion: +1 compression, -1 extension, 0 none yet
    pub dir: i8,
    pub branch: u8,
    pub flags: u8,
    /// work done on the element since t = 0, J (for rate elements: copied from the quadrature)
    pub work: f64,
}

/// Constants of an element's law that depend only on its committed state ([`Element::prepare`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct Prepared {
    /// body: force at the largest committed deflection; tube: the yield force
    y: f64,
    /// body: plastic set of the unloading line through the largest committed deflection
    p: f64,
    /// rubber: the branch for extension [0] and compression [1] from the committed state
    rub: [RubberPrep; 2],
    /// rubber on a curve: the knots that bound the piece of it holding the committed state
    /// ([`Element::prepare_frozen`]); flowing tube: those of its plateau (and flow curve);
    /// moving hydraulic buffer: those of its map's strokes; a law that falls there (a car body
    /// on its collapse curve, a tube flowing on its plateau, neither freezable): those of the
    /// piece that the stages follow ([`Element::falling_piece_law`])
    piece: (u32, u32),
    /// stroking hydraulic buffer: the knots of its map's velocities that bound the piece
    rows: (u32, u32),
    /// the deflections over which the frozen law equals the ordinary one (widened by the slack
    /// of [`Element::prepare_frozen`]): of a rubber, a straight line, a flowing tube; the
    /// strokes of a moving hydraulic buffer; those of a falling law's piece
    frozen_range: (f64, f64),
    /// moving hydraulic buffer: the stroke rates over which its frozen law is the ordinary one
    /// (with the slack)
    rate_range: (f64, f64),
    /// whether the element has a frozen law in this state ([`Element::can_freeze`])
    freezable: bool,
    /// a tube that flows on a flat piece of its plateau: the force it holds there, at any
    /// deflection (its frozen law; frozen_range holds the deflections over which it flows on)
    plateau: Option<f64>,
    /// an element whose committed regime is a straight line (a spring, an unbroken bolt, a
    /// tube or a car body below its yield, a rubber on its neutral line, against its solid
    /// block or in tension): its frozen law f = k·(d − p), as (p, k) ([`Element::frozen_line`],
    /// [`Rubber::frozen_curve`])
    line: Option<(f64, f64)>,
}

impl Prepared {
    /// The force of a tube's frozen law on a flat piece of its plateau, if it is one.
    #[inline]
    pub fn plateau(&self) -> Option<f64> {
        self.plateau
    }

    /// Without a frozen law that holds a force at any deflection (a flowing tube's on a flat
    /// piece of its plateau), for an element inside a parallel group: the group's deflection
    /// is solved from its force, which such a law can leave without a solution. Its ordinary
    /// law then serves.
    pub fn without_held_force(mut self) -> Prepared {
        if self.plateau.take().is_some() {
            self.freezable = false;
        }
        self
    }

    /// The frozen law as a straight line, (p, k) with f = k·(d − p), and the smallest and the
    /// largest force at which it is still the ordinary law (see [`Element::frozen_holds`]; the
    /// range widened by the slack of [`Element::prepare_frozen`]); None for any other.
    #[inline]
    pub fn frozen_line(&self) -> Option<(f64, f64, f64, f64)> {
        self.line.map(|(p, k)| (p, k, k * (self.frozen_range.0 - p), k * (self.frozen_range.1 - p)))
    }
}

/// A rubber branch from the committed state, with the forces that the inverse law looks up.
#[derive(Debug, Clone, Copy, Default)]
struct RubberPrep {
    path: RubberPath,
    /// branch force at the stroke and at zero deflection
    f_top: f64,
    f_bot: f64,
    /// force of the direction's curve at the switch point (NaN when the stroke has none)
    f_hs: f64,
}

#[inline]
fn sgn(x: f64) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

/// Element description as built by users (and serialised to/from the scenario layer).
/// Units: SI (N, m, s, N/m, N·s/m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ElementKind {
    /// F = k·δ in compression and tension.
    LinearSpring { k: f64 },
    /// Contact: F = 0 while δ < gap, k·(δ − gap) once closed. Carries no tension.
    Gap { gap: f64, k: f64 },
    /// Rigid-plastic constant-force crush (regularised by a stiff elastic k): flows at `force`,
    /// never recovers, carries no tension.
    Crush { force: f64, k: f64 },
    /// Linear damper F = c·v.
    LinearDamper { c: f64 },
    /// Quadratic (orifice) damper F = c·v·|v|.
    QuadraticDamper { c: f64 },
    /// Rubber buffer, paper eq. (2). `loading`/`unloading`: force (N) over deflection (m) from 0
    /// to the stroke; `k_eq`: slope of the neutral line between them, from the last reversal (at
    /// least as steep as every segment of both curves); beyond the stroke the buffer is solid
    /// with `k_solid`; in tension (δ < 0) it is a spring `k_tension`.
    RubberBuffer {
        deflection: Vec<f64>,
        loading: Vec<f64>,
        unloading: Vec<f64>,
        k_eq: f64,
        k_solid: f64,
        k_tension: f64,
    },
    /// Hydraulic buffer, paper eq. (3): force map over stroke (m) and stroke velocity (m/s);
    /// the zero-velocity row is the static (preload + gas spring) force, so nothing strokes
    /// below the breakaway force F(0, 0). Returns with `return_damping` (N·s/m) below the static
    /// force. Stops (solid) at the last stroke. Must sit in series with an elastic element.
    HydraulicBuffer {
        stroke: Vec<f64>,
        velocity: Vec<f64>,
        /// force[j][i] at velocity[j], stroke[i]
        force: Vec<Vec<f64>>,
        return_damping: f64,
        #[serde(default = "default_extrapolation")]
        extrapolation: Extrapolation,
    },
    /// Deformation tube: elastic `k` until `trigger_force` (the overshoot peak), then plastic at
    /// the plateau force over the plastic stroke (`plateau_stroke` m → `plateau_force` N) up to
    /// the last plateau stroke, where it goes solid (a design-limit exceedance). Irreversible;
    /// unloads and carries tension elastically.
    DeformationTube {
        k: f64,
        trigger_force: f64,
        plateau_stroke: Vec<f64>,
        plateau_force: Vec<f64>,
    },
    /// Shear bolts: elastic `k` up to `shear_force`, then broken: no force over `free_travel`
    /// (m, null = unlimited), then an end stop of stiffness `k_end`.
    ShearBolt { k: f64, shear_force: f64, free_travel: Option<f64>, k_end: f64 },
    /// Car-body end structure: collapse curve force (N) over crush (m) starting at (0, 0);
    /// the first segment's slope is the elastic stiffness used for unloading and tension.
    CarBody { crush: Vec<f64>, force: Vec<f64> },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Extrapolation {
    Clamp,
    Linear,
    Quadratic,
}

fn default_extrapolation() -> Extrapolation {
    Extrapolation::Quadratic
}

/// An element checked and prepared for simulation.
#[derive(Debug, Clone)]
pub enum Element {
    LinearSpring { k: f64 },
    Gap { gap: f64, k: f64 },
    Crush { force: f64, k: f64 },
    LinearDamper { c: f64 },
    QuadraticDamper { c: f64 },
    Rubber(Rubber),
    Hydraulic { map: ForceMap, c_ret: f64 },
    /// `flow`: the tube's force against its deflection while it flows, d = p + Y(p)/k: the
    /// plateau's knots moved by their elastic deflection (None where the plateau falls faster
    /// than k, so that the curve would turn back)
    Tube { k: f64, trigger: f64, plateau: Table, stroke: f64, flow: Option<Table> },
    Bolt { k: f64, fs: f64, travel: Option<f64>, k_end: f64 },
    Body { curve: Table, k_el: f64 },
}

#[derive(Debug, Clone)]
pub struct Rubber {
    /// the loading and unloading curves, on the same grid of deflections
    pub load: Table,
    pub unload: Table,
    pub k_eq: f64,
    pub stroke: f64,
    pub k_solid: f64,
    pub k_t: f64,
}

fn positive(path: &str, key: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(SimError::invalid(format!("{path}.{key}"), format!("must be a positive finite number, got {v}")))
    }
}

/// `path.key` must be a grid of at least 2 finite, strictly increasing values.
fn grid(path: &str, key: &str, xs: &[f64]) -> Result<()> {
    if xs.len() < 2 {
        return Err(SimError::invalid(format!("{path}.{key}"), format!("a curve needs at least 2 points, got {}", xs.len())));
    }
    for (i, x) in xs.iter().enumerate() {
        if !x.is_finite() {
            return Err(SimError::invalid(format!("{path}.{key}[{i}]"), format!("must be finite, got {x}")));
        }
    }
    for i in 1..xs.len() {
        if xs[i] <= xs[i - 1] {
            return Err(SimError::invalid(
                format!("{path}.{key}[{i}]"),
                format!("must increase strictly, but {key}[{i}] = {} does not exceed {key}[{}] = {}", xs[i], i - 1, xs[i - 1]),
            ));
        }
    }
    Ok(())
}

/// `path.key` must hold one finite value per point of the grid `grid_key` (`n` points).
fn values(path: &str, key: &str, ys: &[f64], grid_key: &str, n: usize) -> Result<()> {
    if ys.len() != n {
        return Err(SimError::invalid(format!("{path}.{key}"), format!("has {} values for the {n} points of {grid_key}", ys.len())));
    }
    for (i, y) in ys.iter().enumerate() {
        if !y.is_finite() {
            return Err(SimError::invalid(format!("{path}.{key}[{i}]"), format!("must be finite, got {y}")));
        }
    }
    Ok(())
}

impl ElementKind {
    /// Short kind name used in results ("rubber_buffer", ...).
    pub fn name(&self) -> &'static str {
        match self {
            ElementKind::LinearSpring { .. } => "linear_spring",
            ElementKind::Gap { .. } => "gap",
            ElementKind::Crush { .. } => "crush",
            ElementKind::LinearDamper { .. } => "linear_damper",
            ElementKind::QuadraticDamper { .. } => "quadratic_damper",
            ElementKind::RubberBuffer { .. } => "rubber_buffer",
            ElementKind::HydraulicBuffer { .. } => "hydraulic_buffer",
            ElementKind::DeformationTube { .. } => "deformation_tube",
            ElementKind::ShearBolt { .. } => "shear_bolt",
            ElementKind::CarBody { .. } => "car_body",
        }
    }

    /// Validate and prepare. `path` names the element in error messages.
    pub fn compile(&self, path: &str) -> Result<Element> {
        Ok(match self {
            ElementKind::LinearSpring { k } => Element::LinearSpring { k: positive(path, "k", *k)? },
            ElementKind::Gap { gap, k } => {
                if !gap.is_finite() {
                    return Err(SimError::invalid(format!("{path}.gap"), "must be finite"));
                }
                Element::Gap { gap: *gap, k: positive(path, "k", *k)? }
            }
            ElementKind::Crush { force, k } => Element::Crush { force: positive(path, "force", *force)?, k: positive(path, "k", *k)? },
            ElementKind::LinearDamper { c } => Element::LinearDamper { c: positive(path, "c", *c)? },
            ElementKind::QuadraticDamper { c } => Element::QuadraticDamper { c: positive(path, "c", *c)? },
            ElementKind::RubberBuffer { deflection, loading, unloading, k_eq, k_solid, k_tension } => {
                grid(path, "deflection", deflection)?;
                values(path, "loading", loading, "deflection", deflection.len())?;
                values(path, "unloading", unloading, "deflection", deflection.len())?;
                if deflection[0] != 0.0 {
                    return Err(SimError::invalid(format!("{path}.deflection[0]"), format!("must start at 0, got {}", deflection[0])));
                }
                let load = Table::new(deflection.clone(), loading.clone(), &format!("{path}.loading"))?;
                let unload = Table::new(deflection.clone(), unloading.clone(), &format!("{path}.unloading"))?;
                for i in 1..loading.len() {
                    if loading[i] <= loading[i - 1] {
                        return Err(SimError::invalid(
                            format!("{path}.loading[{i}]"),
                            format!(
                                "the loading curve must increase strictly with deflection, but {} N at {} m does not exceed {} N at {} m",
                                loading[i],
                                deflection[i],
                                loading[i - 1],
                                deflection[i - 1]
                            ),
                        ));
                    }
                    if unloading[i] < unloading[i - 1] {
                        return Err(SimError::invalid(
                            format!("{path}.unloading[{i}]"),
                            format!(
                                "the unloading curve must not decrease with deflection, but {} N at {} m is below {} N at {} m",
                                unloading[i],
                                deflection[i],
                                unloading[i - 1],
                                deflection[i - 1]
                            ),
                        ));
                    }
                }
                for (i, (&l, &u)) in loading.iter().zip(unloading).enumerate() {
                    if u > l {
                        return Err(SimError::invalid(
                            format!("{path}.unloading[{i}]"),
                            format!("the unloading curve ({u} N) lies above the loading curve ({l} N) at deflection {} m", deflection[i]),
                        ));
                    }
                    if u < 0.0 {
                        return Err(SimError::invalid(format!("{path}.unloading[{i}]"), format!("must not be negative, got {u}")));
                    }
                }
                let k_eq = positive(path, "k_eq", *k_eq)?;
                // eq. (2) joins the curves by a line of slope K_eq, the (stiff) equivalent vehicle
                // stiffness. A line less steep than a curve segment cannot leave that curve towards
                // the other one: the force would have to run along the curve on reversal, and some
                // closed load cycles would then give out more energy than they take in.
                let (mut s_max, mut at) = (0.0, (0, "loading"));
                for i in 0..deflection.len() - 1 {
                    let dx = deflection[i + 1] - deflection[i];
                    for (name, ys) in [("loading", loading), ("unloading", unloading)] {
                        let sl = (ys[i + 1] - ys[i]) / dx;
                        if sl > s_max {
                            (s_max, at) = (sl, (i, name));
                        }
                    }
                }
                if k_eq < s_max * (1.0 - 1e-12) {
                    let (i, name) = at;
                    return Err(SimError::invalid(
                        format!("{path}.k_eq"),
                        format!(
                            "the neutral line (k_eq = {k_eq:.4e} N/m) must be at least as steep as the curves it joins, but the {name} \
                             curve rises at {s_max:.4e} N/m between {} m and {} m; raise k_eq to at least {s_max:.4e} N/m",
                            deflection[i],
                            deflection[i + 1]
                        ),
                    ));
                }
                Element::Rubber(Rubber {
                    stroke: load.x_max(),
                    load,
                    unload,
                    k_eq,
                    k_solid: positive(path, "k_solid", *k_solid)?,
                    k_t: positive(path, "k_tension", *k_tension)?,
                })
            }
            ElementKind::HydraulicBuffer { stroke, velocity, force, return_damping, extrapolation } => {
                grid(path, "stroke", stroke)?;
                grid(path, "velocity", velocity)?;
                if stroke[0] != 0.0 {
                    return Err(SimError::invalid(format!("{path}.stroke[0]"), format!("must start at 0, got {}", stroke[0])));
                }
                let ex = match extrapolation {
                    Extrapolation::Clamp => VelocityExtrapolation::Clamp,
                    Extrapolation::Linear => VelocityExtrapolation::Linear,
                    Extrapolation::Quadratic => VelocityExtrapolation::Quadratic,
                };
                let map = ForceMap::new(stroke.clone(), velocity.clone(), force.clone(), ex, path)?;
                if map.static_force(0.0) < 0.0 {
                    return Err(SimError::invalid(format!("{path}.force[0]"), "the static (breakaway) force must not be negative"));
                }
                Element::Hydraulic { map, c_ret: positive(path, "return_damping", *return_damping)? }
            }
            ElementKind::DeformationTube { k, trigger_force, plateau_stroke, plateau_force } => {
                grid(path, "plateau_stroke", plateau_stroke)?;
                values(path, "plateau_force", plateau_force, "plateau_stroke", plateau_stroke.len())?;
                let plateau = Table::new(plateau_stroke.clone(), plateau_force.clone(), &format!("{path}.plateau"))?;
                if plateau_stroke[0] != 0.0 {
                    return Err(SimError::invalid(format!("{path}.plateau_stroke[0]"), format!("must start at 0, got {}", plateau_stroke[0])));
                }
                if let Some(i) = plateau_force.iter().position(|&f| f <= 0.0) {
                    return Err(SimError::invalid(format!("{path}.plateau_force[{i}]"), format!("plateau forces must be positive, got {}", plateau_force[i])));
                }
                let trigger = positive(path, "trigger_force", *trigger_force)?;
                if trigger < plateau.eval(0.0) {
                    return Err(SimError::invalid(
                        format!("{path}.trigger_force"),
                        format!("the trigger force ({trigger} N) must not be below the plateau's start ({} N)", plateau.eval(0.0)),
                    ));
                }
                let k = positive(path, "k", *k)?;
                let flow_x = plateau_stroke.iter().zip(plateau_force).map(|(p, y)| p + y / k).collect();
                let flow = Table::new(flow_x, plateau_force.clone(), &format!("{path}.plateau")).ok();
                Element::Tube { k, trigger, stroke: plateau.x_max(), plateau, flow }
            }
            ElementKind::ShearBolt { k, shear_force, free_travel, k_end } => {
                if let Some(t) = free_travel {
                    if !(t.is_finite() && *t >= 0.0) {
                        return Err(SimError::invalid(format!("{path}.free_travel"), format!("must be >= 0 or null, got {t}")));
                    }
                }
                Element::Bolt { k: positive(path, "k", *k)?, fs: positive(path, "shear_force", *shear_force)?, travel: *free_travel, k_end: positive(path, "k_end", *k_end)? }
            }
            ElementKind::CarBody { crush, force } => {
                grid(path, "crush", crush)?;
                values(path, "force", force, "crush", crush.len())?;
                let curve = Table::new(crush.clone(), force.clone(), &format!("{path}.collapse"))?;
                if crush[0] != 0.0 || force[0] != 0.0 {
                    return Err(SimError::invalid(
                        format!("{path}.{}", if crush[0] != 0.0 { "crush[0]" } else { "force[0]" }),
                        format!("the collapse curve must start at (0 m, 0 N), got ({} m, {} N)", crush[0], force[0]),
                    ));
                }
                let xs = curve.xs();
                let ys = curve.ys();
                let k_el = (ys[1] - ys[0]) / (xs[1] - xs[0]);
                if k_el <= 0.0 {
                    return Err(SimError::invalid(format!("{path}.collapse"), "the first segment (elastic stiffness) must rise"));
                }
                for i in 1..xs.len() - 1 {
                    let s = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
                    if s > k_el * (1.0 + 1e-12) {
                        return Err(SimError::invalid(
                            format!("{path}.force[{}]", i + 1),
                            format!("segment slope {s:.4e} N/m exceeds the elastic stiffness {k_el:.4e} N/m of the first segment"),
                        ));
                    }
                }
                // beyond its last point the curve goes on along its last segment: falling, it
                // would reach zero and then pull
                if curve.seg_slope(xs.len() - 2) < 0.0 {
                    return Err(SimError::invalid(
                        format!("{path}.force[{}]", xs.len() - 1),
                        "the last segment of the collapse curve falls; beyond the table it is continued along that segment, down to zero force and below: end the curve with a flat or rising segment",
                    ));
                }
                Element::Body { curve, k_el }
            }
        })
    }
}

impl Element {
    pub fn is_rate(&self) -> bool {
        matches!(self, Element::LinearDamper { .. } | Element::QuadraticDamper { .. } | Element::Hydraulic { .. })
    }

    /// Stroke capacity (m) where one is defined: the design limit checked in the results.
    pub fn capacity(&self) -> Option<f64> {
        match self {
            Element::Rubber(r) => Some(r.stroke),
            Element::Hydraulic { map, .. } => Some(map.max_stroke()),
            Element::Tube { stroke, .. } => Some(*stroke),
            _ => None,
        }
    }

    // ------------------------------------------------------------------ static elements

    /// Trial state at deflection `d` (rate `rate`) from the committed state `c`.
    pub fn trial(&self, c: &LeafState, d: f64, rate: f64) -> LeafState {
        self.trial_with(c, d, rate, true)
    }

    /// [`Element::trial`], optionally without the work (stage evaluations of the integrator
    /// need only forces and regimes; the work of the rubber's path is the costly part).
    pub fn trial_with(&self, c: &LeafState, d: f64, rate: f64, with_work: bool) -> LeafState {
        let mut s = *c;
        self.trial_into(c, d, rate, with_work, &mut s);
        s
    }

    /// What the law needs from the committed state `c` that costs table lookups or a search:
    /// computed once per commit instead of in every trial and inverse of a series solve.
    pub fn prepare(&self, c: &LeafState) -> Prepared {
        match self {
            Element::Body { curve, k_el } => {
                let dmax_c = c.max_d.max(0.0);
                let fmax = curve.eval(dmax_c);
                Prepared { y: fmax, p: dmax_c - fmax / k_el, ..Default::default() }
            }
            Element::Tube { trigger, plateau, .. } => {
                let triggered = c.flags & flag::TRIGGERED != 0;
                Prepared { y: if triggered { plateau.eval(c.p) } else { *trigger }, ..Default::default() }
            }
            Element::Rubber(r) => Prepared { rub: [r.prepare(c, -1), r.prepare(c, 1)], ..Default::default() },
            _ => Prepared::default(),
        }
    }

    /// Does [`Element::prepare_frozen`] give the same for the committed states `a` and `b`? It
    /// reads only these of them, bit for bit (a rubber nearly all): a commit that leaves them
    /// as they were keeps the element's constants.
    pub fn same_preparation(&self, a: &LeafState, b: &LeafState) -> bool {
        let eq = |x: f64, y: f64| x.to_bits() == y.to_bits();
        match self {
            Element::Rubber(_) => {
                eq(a.d, b.d) && eq(a.f, b.f) && eq(a.a_d, b.a_d) && eq(a.a_f, b.a_f) && eq(a.hs, b.hs) && a.dir == b.dir && a.flags == b.flags && a.branch == b.branch
            }
            Element::Tube { .. } => eq(a.p, b.p) && a.flags == b.flags && a.branch == b.branch && (a.branch != branch::PLASTIC || eq(a.d, b.d)),
            Element::Body { .. } => eq(a.max_d, b.max_d) && a.branch == b.branch,
            Element::Bolt { .. } => a.flags == b.flags,
            Element::Hydraulic { .. } => eq(a.d, b.d) && eq(a.rate, b.rate) && a.branch == b.branch,
            Element::LinearSpring { .. } | Element::Gap { .. } | Element::Crush { .. } | Element::LinearDamper { .. } | Element::QuadraticDamper { .. } => true,
        }
    }

    /// [`Element::prepare`], with what the frozen law needs ([`Element::frozen_force`]) for the
    /// kinks of `min_change`, and the deflections over which it equals the ordinary law,
    /// widened by `slack` (m).
    pub fn prepare_frozen(&self, c: &LeafState, min_change: f64, slack: f64) -> Prepared {
        let mut p = self.prepare(c);
        if let Some((line, (lo, hi))) = self.frozen_line(c, &p) {
            p.line = Some(line);
            p.frozen_range = (lo - slack, hi + slack);
            p.freezable = true;
        }
        if let Element::Tube { plateau, flow: Some(flow), .. } = self {
            if let Some((piece, flat)) = tube_flow(plateau, flow, c, min_change) {
                p.piece = piece;
                p.plateau = flat;
                p.frozen_range = (c.d - slack, flow.xs()[piece.1 as usize] + slack);
                p.freezable = true;
            }
        }
        if let Some((law, kinks, at)) = self.flow_law(c).filter(|_| !p.freezable) {
            let (lo, hi) = crate::table::kink_piece(kinks.bends(), kinks.seg(at), min_change);
            p.piece = (lo as u32, hi as u32);
            // (the stages follow it from the committed state on: only its end matters)
            p.frozen_range = (f64::NEG_INFINITY, law.xs()[hi] + slack);
        }
        if let Element::Hydraulic { map, .. } = self {
            if let Some(HydraulicPiece { strokes, rows, rates }) = hydraulic_frozen_law(map, c, min_change) {
                p.piece = (strokes.0 as u32, strokes.1 as u32);
                p.rows = (rows.0 as u32, rows.1 as u32);
                p.frozen_range = (map.strokes[strokes.0] - slack, map.strokes[strokes.1] + slack);
                p.rate_range = (rates.0 - slack, rates.1 + slack);
                p.freezable = true;
            }
        }
        if let Element::Rubber(r) = self {
            let ((lo, hi), piece, freezable) = r.frozen_law(c, &p, min_change);
            p.frozen_range = (lo - slack, hi + slack);
            p.piece = piece;
            p.freezable = freezable;
            // a line (k > 0, validated) is summed with the others in series (system::FrozenChain)
            if let Some(FrozenRubber::Line { d0, f0, k }) = r.frozen_curve(c).filter(|_| freezable) {
                p.line = Some((d0 - f0 / k, k));
            }
        }
        p
    }

    /// The straight elastic line of a committed state that follows one, as (p, k) with
    /// f = k·(d − p), and the deflections over which it is the ordinary law: a spring
    /// everywhere, an unbroken bolt up to its shear force, a tube below its yield force (or
    /// against its end stop), a car body below the collapse curve (on the curve's first
    /// segment, which is the line, up to its end). None for any other regime: a flowing tube
    /// follows its flow curve instead ([`tube_flow`]), a gap or a crush element has no single
    /// line through its state.
    fn frozen_line(&self, c: &LeafState, k_c: &Prepared) -> Option<((f64, f64), (f64, f64))> {
        let up_to = |p: f64, k: f64, f_max: f64| Some(((p, k), (f64::NEG_INFINITY, p + f_max / k)));
        match self {
            Element::LinearSpring { k } => Some(((0.0, *k), (f64::NEG_INFINITY, f64::INFINITY))),
            Element::Bolt { k, fs, .. } if c.flags & flag::BROKEN == 0 => up_to(0.0, *k, *fs),
            Element::Tube { k, .. } if c.flags & flag::LIMIT != 0 => Some(((c.p, *k), (f64::NEG_INFINITY, f64::INFINITY))),
            Element::Tube { k, .. } if c.branch != branch::PLASTIC => up_to(c.p, *k, k_c.y),
            Element::Body { curve, k_el } if c.branch != branch::PLASTIC => {
                let (xs, ys) = (curve.xs(), curve.ys());
                // within the first segment the curve is the line (p = 0 there)
                let f_max = if c.max_d < xs[1] { ys[1] } else { k_c.y };
                up_to(k_c.p, *k_el, f_max)
            }
            _ => None,
        }
    }

    /// Is the frozen law at deflection `d` still the ordinary one (`k_c` from
    /// [`Element::prepare_frozen`])? Where it is not, a stage has left the committed regime.
    #[inline]
    pub fn frozen_holds(&self, k_c: &Prepared, d: f64) -> bool {
        k_c.frozen_range.0 <= d && d <= k_c.frozen_range.1
    }

    /// [`Element::trial_with`] written into `s` (the evaluation's own slot, without a copy).
    pub fn trial_into(&self, c: &LeafState, d: f64, rate: f64, with_work: bool, s: &mut LeafState) {
        self.trial_prepared(c, &self.prepare(c), d, rate, with_work, s)
    }

    /// [`Element::trial_into`] with `k = self.prepare(c)` (the same result, bit for bit).
    pub fn trial_prepared(&self, c: &LeafState, k_c: &Prepared, d: f64, rate: f64, with_work: bool, s: &mut LeafState) {
        *s = *c;
        s.d = d;
        s.rate = rate;
        s.max_d = c.max_d.max(d);
        s.dir = 0; // only the rubber buffer keeps a direction (its neutral-line anchor)
        match self {
            Element::LinearSpring { k } => {
                s.f = k * d;
                s.work = c.work + 0.5 * k * (d * d - c.d * c.d);
                s.branch = branch::ELASTIC;
            }
            Element::Gap { gap, k } => {
                let e = |x: f64| 0.5 * k * (x - gap).max(0.0).powi(2);
                s.f = k * (d - gap).max(0.0);
                s.work = c.work + e(d) - e(c.d);
                s.branch = if d > *gap { branch::CLOSED } else { branch::OPEN };
            }
            Element::Crush { force, k } => {
                let ftr = k * (d - c.p);
                // a re-trial at the committed point of a flowing element stays plastic (a tie)
                let flows = ftr > *force || (c.branch == branch::PLASTIC && ftr >= force * (1.0 - TIE));
                if flows {
                    s.p = (d - force / k).max(c.p);
                    s.f = *force;
                    s.branch = branch::PLASTIC;
                } else {
                    s.f = ftr.max(0.0);
                    s.branch = if ftr > 0.0 { branch::ELASTIC } else { branch::OPEN };
                }
                let el = |f: f64| 0.5 * f * f / k;
                s.work = c.work + el(s.f) - el(c.f) + force * (s.p - c.p);
            }
            Element::Rubber(r) => r.trial(c, k_c, s, with_work),
            Element::Tube { k, trigger, plateau, stroke, .. } => {
                let triggered = c.flags & flag::TRIGGERED != 0;
                let ftr = k * (d - c.p);
                let yield_c = k_c.y;
                let at_limit = c.flags & flag::LIMIT != 0;
                // a re-trial at the committed point of a flowing tube stays plastic (a tie)
                let holds = if c.branch == branch::PLASTIC { ftr < yield_c * (1.0 - TIE) } else { ftr <= yield_c };
                let mut snap = 0.0;
                if holds || at_limit {
                    s.f = ftr;
                    s.branch = if at_limit { branch::SOLID } else { branch::ELASTIC };
                } else {
                    // return mapping: first p >= p_c with k (d - p) <= Y(p)
                    let p = first_line_crossing(plateau, c.p, d, *k).unwrap_or(*stroke).min(*stroke);
                    if !triggered {
                        // at the trigger deflection T/k the tube snaps, at fixed deflection, to
                        // the first plastic stroke p_j where the elastic line meets the plateau
                        // (or to the end of the stroke); the elastic energy released there beyond
                        // the plastic work ∫_0^p_j Y dp is dissipated as well
                        let p_j = first_line_crossing(plateau, 0.0, trigger / k, *k).unwrap_or(*stroke).min(*stroke);
                        let f_j = trigger - k * p_j;
                        snap = 0.5 * (trigger * trigger - f_j * f_j) / k - plateau.integral(0.0, p_j);
                        s.flags |= flag::TRIGGERED;
                    }
                    s.p = p;
                    s.f = k * (d - p);
                    if p >= *stroke {
                        s.flags |= flag::LIMIT;
                        s.branch = branch::SOLID;
                    } else {
                        s.branch = branch::PLASTIC;
                    }
                }
                // no plastic flow: no plastic work (skips two lookups)
                let w_pl = if s.p == c.p { 0.0 } else { plateau.integral(c.p, s.p) };
                s.work = c.work + 0.5 * (s.f * s.f - c.f * c.f) / k + w_pl + snap;
            }
            Element::Bolt { k, fs, travel, k_end } => {
                let broken_law = |p: f64, x: f64| -> f64 {
                    match travel {
                        Some(t) => k_end * (x - p - t).max(0.0),
                        None => 0.0,
                    }
                };
                let end_energy = |p: f64, x: f64| -> f64 {
                    match travel {
                        Some(t) => 0.5 * k_end * (x - p - t).max(0.0).powi(2),
                        None => 0.0,
                    }
                };
                if c.flags & flag::BROKEN != 0 {
                    s.f = broken_law(c.p, d);
                    s.work = c.work + end_energy(c.p, d) - end_energy(c.p, c.d);
                    s.branch = if s.f > 0.0 { branch::CLOSED } else { branch::FREE };
                } else if k * d > *fs {
                    let p = fs / k;
                    s.flags |= flag::BROKEN;
                    s.p = p;
                    s.f = broken_law(p, d);
                    // elastic up to the fracture (½·fs²/k), then the end stop if reached
                    s.work = c.work + 0.5 * (fs * fs / k - k * c.d * c.d) + end_energy(p, d);
                    s.branch = if s.f > 0.0 { branch::CLOSED } else { branch::FREE };
                } else {
                    s.f = k * d;
                    s.work = c.work + 0.5 * k * (d * d - c.d * c.d);
                    s.branch = branch::ELASTIC;
                }
            }
            Element::Body { curve, k_el } => {
                let dmax_c = c.max_d.max(0.0);
                let p_c = k_c.p;
                // at the committed point of a collapsing body the state stays on the curve (a tie)
                if d < dmax_c - TIE_D || (d <= dmax_c && c.branch != branch::PLASTIC) {
                    s.f = k_el * (d - p_c);
                    s.p = p_c;
                    s.work = c.work + 0.5 * k_el * ((d - p_c).powi(2) - (c.d - p_c).powi(2));
                    s.branch = branch::ELASTIC;
                } else {
                    s.f = curve.eval(d);
                    s.p = (d - s.f / k_el).max(p_c);
                    s.work = c.work + 0.5 * k_el * ((dmax_c - p_c).powi(2) - (c.d - p_c).powi(2)) + curve.integral(dmax_c, d);
                    s.branch = if s.p > 1e-12 { branch::PLASTIC } else { branch::ELASTIC };
                }
            }
            Element::LinearDamper { .. } | Element::QuadraticDamper { .. } | Element::Hydraulic { .. } => {
                unreachable!("rate elements are evaluated with rate_force")
            }
        }
    }

    /// Force at deflection `d` of the law continued in the committed regime of `c`, for the
    /// stage evaluations of a step (see [`Rubber::frozen_force`]; `k_c` from
    /// [`Element::prepare_frozen`]); None where the element has no such continuation (its
    /// ordinary law then serves, and a switch of it makes the solver take the step again up
    /// to the switch).
    #[inline]
    pub fn frozen_force(&self, c: &LeafState, k_c: &Prepared, d: f64) -> Option<f64> {
        match self {
            _ if k_c.line.is_some() => k_c.line.map(|(p, k)| k * (d - p)),
            _ if k_c.plateau.is_some() => k_c.plateau,
            Element::Tube { flow: Some(flow), .. } if k_c.freezable => Some(flow.piece_eval(k_c.piece, d)),
            Element::Rubber(r) if k_c.freezable => r.frozen_force(c, k_c.piece, d),
            _ => None,
        }
    }

    /// Inverse of [`Element::frozen_force`]: deflection at force `f` and the compliance there.
    #[inline]
    pub fn frozen_deflection(&self, c: &LeafState, k_c: &Prepared, f: f64) -> Option<(f64, f64)> {
        match self {
            _ if k_c.line.is_some() => k_c.line.map(|(p, k)| (p + f / k, 1.0 / k)),
            // a force held at any deflection: its inverse is a jump there (the series that holds
            // it takes the force directly, see system::Eval::plateau_force)
            _ if k_c.plateau.is_some() => k_c.plateau.map(|y0| (if f < y0 { -BIG } else if f > y0 { BIG } else { c.d }, f64::INFINITY)),
            Element::Tube { flow: Some(flow), .. } if k_c.freezable => Some(flow.piece_inverse(k_c.piece, f)),
            Element::Rubber(r) if k_c.freezable => r.frozen_deflection(c, k_c.piece, f),
            _ => None,
        }
    }

    /// The force at which [`Element::frozen_deflection`] plus straight lines in series (summed
    /// plastic set `p` and compliance `cc`) reaches `target`, solved directly where the frozen
    /// law is a rubber's curve (see [`Rubber::frozen_series_force`]); None otherwise (a line
    /// is summed with the others, [`Prepared::frozen_line`]).
    #[inline]
    pub fn frozen_series_force(&self, c: &LeafState, k_c: &Prepared, p: f64, cc: f64, target: f64) -> Option<f64> {
        match self {
            Element::Rubber(r) if k_c.freezable && k_c.line.is_none() => r.frozen_series_force(c, k_c.piece, p, cc, target),
            _ => None,
        }
    }

    /// Does the element continue its committed regime in [`Element::frozen_force`] (a rate
    /// element: [`Element::frozen_velocity`], [`Element::frozen_rate_force`]; `k_c` from
    /// [`Element::prepare_frozen`])?
    #[inline]
    pub fn can_freeze(k_c: &Prepared) -> bool {
        k_c.freezable
    }

    /// Generalised inverse of the trial law: the deflection at which the element carries force
    /// `f`, from committed state `c`, and the compliance dδ/dF there (BIG on a plateau).
    pub fn deflection_at(&self, c: &LeafState, f: f64) -> (f64, f64) {
        self.deflection_prepared(c, &self.prepare(c), f)
    }

    /// [`Element::deflection_at`] with `k_c = self.prepare(c)` (the same result, bit for bit).
    pub fn deflection_prepared(&self, c: &LeafState, k_c: &Prepared, f: f64) -> (f64, f64) {
        let big_c = f64::INFINITY; // compliance on a plateau
        match self {
            Element::LinearSpring { k } => (f / k, 1.0 / k),
            Element::Gap { gap, k } => {
                if f > 0.0 {
                    (gap + f / k, 1.0 / k)
                } else if f == 0.0 {
                    (*gap, big_c)
                } else {
                    (-BIG, big_c)
                }
            }
            Element::Crush { force, k } => {
                if f < 0.0 {
                    (-BIG, big_c)
                } else if f <= *force {
                    (c.p + f / k, 1.0 / k)
                } else {
                    (BIG, big_c)
                }
            }
            Element::Rubber(r) => r.deflection_at(c, k_c, f),
            Element::Tube { k, plateau, stroke, .. } => {
                let triggered = c.flags & flag::TRIGGERED != 0;
                let yield_c = k_c.y;
                if f <= yield_c || c.flags & flag::LIMIT != 0 {
                    return (c.p + f / k, 1.0 / k);
                }
                let from = if triggered { c.p } else { 0.0 };
                match plateau.first_reach(from, f) {
                    Some(p) if p < *stroke => {
                        let sl = plateau.slope(p);
                        (p + f / k, if sl > 0.0 && p > from { 1.0 / k + 1.0 / sl } else { big_c })
                    }
                    _ => (stroke + f / k, 1.0 / k),
                }
            }
            Element::Bolt { k, fs, travel, k_end } => {
                let broken = c.flags & flag::BROKEN != 0;
                if !broken && f <= *fs {
                    return (f / k, 1.0 / k);
                }
                let p = if broken { c.p } else { fs / k };
                match travel {
                    Some(t) if f > 0.0 => (p + t + f / k_end, 1.0 / k_end),
                    Some(t) if f == 0.0 => (p + t, big_c),
                    None if f == 0.0 && broken => (p, big_c),
                    _ => (if f < 0.0 { -BIG } else { BIG }, big_c),
                }
            }
            Element::Body { curve, k_el } => {
                let dmax_c = c.max_d.max(0.0);
                if f <= k_c.y {
                    return (k_c.p + f / k_el, 1.0 / k_el);
                }
                match curve.first_reach(dmax_c, f) {
                    Some(x) => {
                        let sl = curve.slope(x);
                        (x, if sl > 0.0 { 1.0 / sl } else { big_c })
                    }
                    None => (BIG, big_c),
                }
            }
            Element::LinearDamper { .. } | Element::QuadraticDamper { .. } | Element::Hydraulic { .. } => {
                unreachable!("rate elements have no static inverse")
            }
        }
    }

    /// A tube or a car body whose law, loaded on from committed state `c`, falls somewhere
    /// ahead (a falling piece of the plateau, a stretch of the collapse curve past a peak):
    /// where it starts to fall, loaded on from `c` (`k_c` from [`Element::prepare`]), its force
    /// and deflection, and the deflections of its law's knots, ascending (those up to that
    /// deflection do not matter). Up to that force its inverse law has a single branch (it may
    /// flow on a rising stretch first); beyond, a series solves for its deflection instead (see
    /// `system::Eval::softening_force`). None where the law does not fall ahead (also a tube
    /// whose plateau falls faster than its elastic line: the tube alone snaps there, at a jump
    /// of its inverse law).
    pub fn falls_ahead<'e>(&'e self, c: &LeafState, k_c: &Prepared) -> Option<(f64, f64, &'e [f64])> {
        // the law from the deflection at which it flows on: at once, or from the start of
        // the first falling stretch ahead
        let from_yield = |law: &'e Table, x_yield: f64| {
            let x = law.fall_start(x_yield)?;
            Some(if x == x_yield { (k_c.y, x_yield, law.xs()) } else { (law.eval(x), x, law.xs()) })
        };
        match self {
            Element::Tube { trigger, plateau, flow: Some(flow), .. } if c.flags & flag::LIMIT == 0 => {
                let triggered = c.flags & flag::TRIGGERED != 0;
                let from = if triggered { c.p } else { 0.0 };
                if plateau.falls_until() <= from {
                    return None;
                }
                let x_yield = self.deflection_prepared(c, k_c, k_c.y).0;
                // (a trigger above the plateau's start drops onto it: the fall starts there)
                if !triggered && *trigger > plateau.eval(0.0) {
                    return Some((k_c.y, x_yield, flow.xs()));
                }
                from_yield(flow, x_yield)
            }
            Element::Body { curve, .. } if curve.falls_until() > c.max_d.max(0.0) => from_yield(curve, self.deflection_prepared(c, k_c, k_c.y).0),
            _ => None,
        }
    }

    /// The largest deflection up to which the law from committed state `c` rises before it
    /// jumps down: where an unbroken bolt breaks, or an untriggered tube whose trigger lies
    /// above its plateau's start triggers. None where the law has no such drop ahead. (Alone,
    /// or in series, the element's inverse law jumps there; in a parallel group, the group's
    /// law drops: `system::Eval::parallel_deflection`.)
    pub fn drops_at(&self, c: &LeafState, k_c: &Prepared) -> Option<f64> {
        // (the trial law holds while k·(d − p) <= its limit: the last such d)
        let last_below = |p: f64, k: f64, limit: f64| {
            let mut x = p + limit / k;
            while k * (x - p) > limit {
                x = x.next_down();
            }
            x
        };
        match self {
            Element::Bolt { k, fs, .. } if c.flags & flag::BROKEN == 0 => Some(last_below(0.0, *k, *fs)),
            Element::Tube { k, trigger, plateau, .. } if c.flags & (flag::TRIGGERED | flag::LIMIT) == 0 && *trigger > plateau.eval(0.0) => Some(last_below(c.p, *k, k_c.y)),
            _ => None,
        }
    }

    /// The curve of force over deflection along which a tube flows or a car body collapses in
    /// state `c`, the table whose knots are its kinks (a tube's plateau: the same knots) and
    /// where on that table the committed state lies; None in any other regime.
    fn flow_law(&self, c: &LeafState) -> Option<(&Table, &Table, f64)> {
        match self {
            Element::Tube { plateau, flow: Some(flow), .. } if c.branch == branch::PLASTIC && c.flags & flag::LIMIT == 0 => Some((flow, plateau, c.p)),
            Element::Body { curve, .. } if c.branch == branch::PLASTIC => Some((curve, curve, c.max_d)),
            _ => None,
        }
    }

    /// In the stages of a step, the law of a tube flowing, or of a car body collapsing, where
    /// it has no frozen law (its piece of curve falls somewhere: a series is then solved for
    /// its deflection, `system::Eval::softening_force`): its force at deflection `d` and the
    /// slope there along the piece of its curve between kinks that holds the committed state,
    /// continued straight beyond (as a frozen law: the stages of the step that ends at the
    /// next kink must not see the curve bend there, however far past it they reach). None in
    /// any other state, and back from the committed deflection; `falling_piece_holds` tells
    /// where it is the ordinary law.
    pub fn falling_piece_law(&self, c: &LeafState, k_c: &Prepared, d: f64) -> Option<(f64, f64)> {
        // (back from the committed state the ordinary law unloads: not the piece's)
        if k_c.freezable || d < c.d {
            return None;
        }
        let (law, ..) = self.flow_law(c)?;
        Some((law.piece_eval(k_c.piece, d), law.piece_slope(k_c.piece, d)))
    }

    /// Is [`Element::falling_piece_law`], where there is one, at deflection `d` still the
    /// ordinary law?
    pub fn falling_piece_holds(&self, c: &LeafState, k_c: &Prepared, d: f64) -> bool {
        k_c.freezable || self.flow_law(c).is_none() || d <= k_c.frozen_range.1
    }

    /// Can [`Element::falls_ahead`] find a falling law in some state?
    pub fn can_fall(&self) -> bool {
        match self {
            Element::Tube { plateau, flow: Some(_), .. } => plateau.falls_until() > f64::NEG_INFINITY,
            Element::Body { curve, .. } => curve.falls_until() > f64::NEG_INFINITY,
            _ => false,
        }
    }

    /// dF/dδ of the law at trial state `s` of a tube or a car body (from
    /// [`Element::trial_prepared`]): along the flow or the collapse curve where it flows,
    /// else its elastic line.
    pub fn law_slope(&self, s: &LeafState) -> f64 {
        match self {
            Element::Tube { k, flow, .. } => match flow {
                Some(flow) if s.branch == branch::PLASTIC => flow.slope(s.d),
                _ => *k,
            },
            Element::Body { curve, k_el } => {
                if s.d >= s.max_d {
                    curve.slope(s.d)
                } else {
                    *k_el
                }
            }
            _ => unreachable!("only a tube's or a car body's law falls"),
        }
    }

    /// Elastic energy stored in the state (what unloading to zero force would give back), J.
    pub fn stored_energy(&self, s: &LeafState) -> f64 {
        match self {
            Element::LinearSpring { k } => 0.5 * k * s.d * s.d,
            Element::Gap { gap, k } => 0.5 * k * (s.d - gap).max(0.0).powi(2),
            Element::Crush { k, .. } => 0.5 * s.f * s.f / k,
            Element::Rubber(r) => r.stored_energy(s),
            Element::Tube { k, .. } => 0.5 * s.f * s.f / k,
            Element::Bolt { k, k_end, .. } => {
                if s.flags & flag::BROKEN != 0 {
                    0.5 * s.f * s.f / k_end
                } else {
                    0.5 * s.f * s.f / k
                }
            }
            Element::Body { k_el, .. } => 0.5 * s.f * s.f / k_el,
            Element::LinearDamper { .. } | Element::QuadraticDamper { .. } => 0.0,
            // the static row is the gas spring: it gives back what it took
            Element::Hydraulic { map, .. } => map.static_energy(s.d),
        }
    }

    /// The discrete part of a state whose change marks an event: its branch, its flags, the
    /// direction of motion where the law depends on it (the rubber's neutral-line anchor, any
    /// plastic flow, which must stop exactly at the turning point), and the table segment it is
    /// on, so that steps also land on the kinks of the tabulated curves.
    #[inline]
    pub fn regime(&self, s: &LeafState) -> Regime {
        Regime { segment: self.segment(s, 0.0), ..self.regime_without_segment(s) }
    }

    /// The table segment part of [`Element::regime`] (the costly part: a table lookup): the
    /// piece of the curve between the knots where its slope changes by more than
    /// `min_change`.
    #[inline]
    fn segment(&self, s: &LeafState, min_change: f64) -> u32 {
        let plastic = s.branch == branch::PLASTIC;
        match self {
            // the curves' knots are kinks only while the force follows a curve (not on the
            // neutral line, in tension or against the solid block)
            Element::Rubber(r) => match r.curve_of(s.branch) {
                Some(curve) => curve.kink_seg(s.d.clamp(0.0, r.stroke), min_change),
                None => 0,
            },
            Element::Tube { plateau, .. } if plastic => plateau.kink_seg(s.p, min_change),
            Element::Body { curve, .. } if plastic => curve.kink_seg(s.d, min_change),
            Element::Hydraulic { map, .. } => {
                // the map holds its end values beyond the stroke range: no knot out there
                let (i, j) = map.kink_cell(s.d.clamp(0.0, map.max_stroke()), s.rate.max(0.0), min_change);
                i << 16 | j
            }
            _ => 0,
        }
    }

    /// [`Element::regime`] with segment 0.
    #[inline]
    fn regime_without_segment(&self, s: &LeafState) -> Regime {
        let plastic = s.branch == branch::PLASTIC;
        let dir = match self {
            Element::Rubber(_) => sgn(s.rate),
            Element::Tube { .. } | Element::Body { .. } | Element::Crush { .. } if plastic => sgn(s.rate),
            _ => 0,
        };
        let seg = 0;
        // a hydraulic buffer that creeps (below REVERSAL_DEADBAND) counts as at rest: its law
        // keeps no history, and near the breakaway force integration noise would otherwise make
        // every step an event
        let creeps = matches!(self, Element::Hydraulic { .. }) && (s.branch == branch::STROKING || s.branch == branch::RETURNING) && s.rate.abs() <= REVERSAL_DEADBAND;
        Regime { branch: if creeps { branch::AT_REST } else { s.branch }, dir, flags: s.flags, segment: seg }
    }

    /// Do two states differ in regime? `kinks`: Some(min_change) counts a move across a knot
    /// where the curve's slope changes by more than min_change (relative) as a switch too,
    /// None does not.
    #[inline]
    pub fn regime_differs(&self, a: &LeafState, b: &LeafState, kinks: Option<f64>) -> bool {
        self.regime_differs_with(a, b, kinks, true)
    }

    /// [`Element::regime_differs`], with a turn of the motion counted as a switch or not
    /// (`turns`; not for an element whose turn in this step is known to be free, see
    /// [`Element::free_turn`]).
    #[inline]
    pub fn regime_differs_with(&self, a: &LeafState, b: &LeafState, kinks: Option<f64>, turns: bool) -> bool {
        // the segments (table lookups) are looked up only when all else agrees
        let (ra, rb) = (self.regime_without_segment(a), self.regime_without_segment(b));
        // a turn of the motion at a crawl (below REVERSAL_DEADBAND) is no event: the anchor it
        // would move lies within a few micrometres, and integration noise around rest would
        // otherwise make every step an event
        let dir_changed = turns && ra.dir != rb.dir && a.rate.abs().min(b.rate.abs()) > REVERSAL_DEADBAND;
        ra.branch != rb.branch || ra.flags != rb.flags || dir_changed || kinks.is_some_and(|c| !self.same_piece(a, b, c))
    }

    /// Is a turn of the motion all that differs between the committed state `c` and the trial
    /// `s` just past the turn (located on the step's interpolant), and does the law not see
    /// it? So for a rubber that turns on its neutral line (the line through the turning point
    /// is the one it is on, both ways), in tension or against its solid block (where the
    /// rubber itself is blocked at the end of its stroke): its force is the same straight
    /// line before and after, so a step need not end there. Leaving the branch, before the
    /// turn or after it, is a switch of its own (another branch).
    #[inline]
    pub fn free_turn(&self, c: &LeafState, s: &LeafState) -> bool {
        matches!(self, Element::Rubber(_)) && s.branch == c.branch && s.flags == c.flags && matches!(c.branch, branch::NEUTRAL | branch::TENSION | branch::SOLID)
    }

    /// `self.segment(a, c) == self.segment(b, c)` for two states on the same branch, by
    /// looking only at the knots between them.
    #[inline]
    fn same_piece(&self, a: &LeafState, b: &LeafState, min_change: f64) -> bool {
        let plastic = a.branch == branch::PLASTIC && b.branch == branch::PLASTIC;
        match self {
            Element::Rubber(r) if a.branch == b.branch => match r.curve_of(a.branch) {
                Some(curve) => curve.same_piece(a.d.clamp(0.0, r.stroke), b.d.clamp(0.0, r.stroke), min_change),
                None => true,
            },
            Element::Tube { plateau, .. } if plastic => plateau.same_piece(a.p, b.p, min_change),
            Element::Body { curve, .. } if plastic => curve.same_piece(a.d, b.d, min_change),
            // elastic: no knots (segment 0)
            Element::Tube { .. } | Element::Body { .. } if a.branch != branch::PLASTIC && b.branch != branch::PLASTIC => true,
            Element::Rubber(_) | Element::Tube { .. } | Element::Body { .. } | Element::Hydraulic { .. } => {
                self.segment(a, min_change) == self.segment(b, min_change)
            }
            // no curve with knots
            _ => true,
        }
    }

    /// Where between two trial states `a` (in the committed regime of `c`) and `b` (in another,
    /// `span` seconds later) the regime probably switches, as a fraction of the way from a to
    /// b: the first crossing of a threshold of the regime that `a` is in (a turn of the
    /// motion, a knot of the curve it follows with `kinks`, a yield point). A threshold of the
    /// deflection is reached where a's own rate takes it (Newton's step from a), when that
    /// lies between them; any other where force, rate or plastic stroke moving linearly from
    /// a to b would cross it (a far b, such as the end of a long step, is a poor guide to a
    /// curved path, which a's rate follows). Only a guess for the event location, which
    /// checks the regime itself; None when the element knows none.
    pub fn switch_fraction(&self, c: &LeafState, a: &LeafState, b: &LeafState, span: f64, kinks: Option<f64>) -> Option<f64> {
        let mut first = f64::INFINITY;
        // where a quantity going from x0 (at a) to x1 (at b) crosses `at`, strictly inside (a
        // threshold at an end, a state right on it, tells nothing); with `slope`, its rate at
        // a times span, Newton's step from a where that lands inside
        let mut cross = |x0: f64, x1: f64, at: f64, slope: Option<f64>| {
            if (x0 < at && at < x1) || (x0 > at && at > x1) {
                let newton = slope.map_or(f64::NAN, |k| (at - x0) / k);
                first = first.min(if 0.0 < newton && newton < 1.0 { newton } else { (at - x0) / (x1 - x0) });
            }
        };
        // the deflection moves at a's rate: its change over the span if it kept that
        let dd = Some(a.rate * span);
        // the knots that count as kinks (see regime_differs), with their slope changes
        let knots = |x0: f64, x1: f64, slope: Option<f64>, xs: &[f64], bend: &[f64], cross: &mut dyn FnMut(f64, f64, f64, Option<f64>)| {
            if let Some(c) = kinks {
                xs.iter().zip(bend).filter(|(_, &b)| b > c).for_each(|(&x, _)| cross(x0, x1, x, slope));
            }
        };
        // a turn of the motion counts once the speed is beyond the dead band the other way
        // (never when the committed speed is within it: see regime_differs)
        let turn = if c.rate.abs() > REVERSAL_DEADBAND { Some(-c.rate.signum() * REVERSAL_DEADBAND) } else { None };
        let plastic = a.branch == branch::PLASTIC;
        match self {
            Element::Rubber(r) => {
                if let Some(at) = turn {
                    cross(a.rate, b.rate, at, None);
                }
                cross(a.d, b.d, 0.0, dd);
                cross(a.d, b.d, r.stroke, dd);
                if let Some(curve) = r.curve_of(a.branch) {
                    // a curve is left when the motion turns back past the committed point
                    cross(a.d, b.d, c.d.clamp(0.0, r.stroke), dd);
                    knots(a.d, b.d, dd, curve.xs(), curve.bends(), &mut cross);
                } else if a.branch == branch::NEUTRAL {
                    // the neutral line meets the curve of its direction
                    cross(a.d, b.d, a.hs, dd);
                    cross(a.d, b.d, b.hs, dd);
                }
            }
            Element::Tube { k, trigger, plateau, .. } => {
                if plastic {
                    if let Some(at) = turn {
                        cross(a.rate, b.rate, at, None);
                    }
                    knots(a.p, b.p, None, plateau.xs(), plateau.bends(), &mut cross);
                } else {
                    let yield_c = if c.flags & flag::TRIGGERED != 0 { plateau.eval(c.p) } else { *trigger };
                    cross(a.d, b.d, c.p + yield_c / k, dd);
                }
            }
            Element::Body { curve, .. } => {
                if plastic {
                    if let Some(at) = turn {
                        cross(a.rate, b.rate, at, None);
                    }
                    knots(a.d, b.d, dd, curve.xs(), curve.bends(), &mut cross);
                } else {
                    cross(a.d, b.d, c.max_d.max(0.0), dd);
                }
            }
            Element::Crush { force, .. } => {
                if plastic {
                    if let Some(at) = turn {
                        cross(a.rate, b.rate, at, None);
                    }
                } else {
                    cross(a.f, b.f, *force, None);
                }
            }
            Element::Hydraulic { map, .. } => {
                for at in [0.0, REVERSAL_DEADBAND, -REVERSAL_DEADBAND] {
                    cross(a.rate, b.rate, at, None);
                }
                knots(a.d, b.d, dd, &map.strokes, &map.stroke_bend, &mut cross);
                knots(a.rate.max(0.0), b.rate.max(0.0), None, &map.velocities, &map.velocity_bend, &mut cross);
            }
            Element::Gap { gap, .. } => cross(a.d, b.d, *gap, dd),
            Element::Bolt { k, fs, travel, .. } => match (c.flags & flag::BROKEN != 0, travel) {
                (false, _) => cross(a.d, b.d, fs / k, dd),
                (true, Some(t)) => cross(a.d, b.d, c.p + t, dd),
                (true, None) => {}
            },
            Element::LinearSpring { .. } | Element::LinearDamper { .. } | Element::QuadraticDamper { .. } => {}
        }
        first.is_finite().then_some(first)
    }

    // ------------------------------------------------------------------ rate elements

    /// Force of a rate element at deflection `s` and rate `v`.
    pub fn rate_force(&self, s: f64, v: f64) -> f64 {
        match self {
            Element::LinearDamper { c } => c * v,
            Element::QuadraticDamper { c } => c * v * v.abs(),
            Element::Hydraulic { map, c_ret } => {
                if v >= 0.0 {
                    map.force(s, v)
                } else {
                    map.static_force(s) + c_ret * v
                }
            }
            _ => unreachable!("static elements are evaluated with trial"),
        }
    }

    /// Deflection rate of a rate element that carries force `f` at deflection `s` (the inverse
    /// of `rate_force` in v), with the hydraulic buffer's end stops applied.
    pub fn velocity_for_force(&self, s: f64, f: f64) -> f64 {
        match self {
            Element::LinearDamper { c } => f / c,
            Element::QuadraticDamper { c } => f.signum() * (f.abs() / c).sqrt(),
            Element::Hydraulic { map, c_ret } => {
                let f0 = map.static_force(s);
                let v = if f >= f0 { map.velocity_for_force(s, f) } else { (f - f0) / c_ret };
                if (s <= 0.0 && v < 0.0) || (s >= map.max_stroke() && v > 0.0) {
                    0.0
                } else {
                    v
                }
            }
            _ => unreachable!("static elements are evaluated with trial"),
        }
    }

    /// Rate at deflection `s` and force `f` of the law continued in the committed regime of a
    /// rate element (`k_c` from [`Element::prepare_frozen`]): a hydraulic buffer that strokes
    /// or returns keeps to the piece of its map that holds its committed state, continued
    /// smoothly beyond it and beyond its end stops (see [`ForceMap::piece_velocity_for_force`]),
    /// and to its direction. Equal to [`Element::velocity_for_force`] while the buffer stays in
    /// that regime ([`Element::frozen_rate_holds`]), as a rubber's frozen law is to its
    /// ordinary one. None where the element has no such continuation.
    #[inline]
    pub fn frozen_velocity(&self, c: &LeafState, k_c: &Prepared, s: f64, f: f64) -> Option<f64> {
        let (map, c_ret, strokes, rows) = self.frozen_map(k_c)?;
        Some(if c.branch == branch::STROKING { map.piece_velocity_for_force(strokes, rows, s, f) } else { (f - map.piece_static_force(strokes, s)) / c_ret })
    }

    /// Force at deflection `s` and rate `v` of the frozen law of [`Element::frozen_velocity`]
    /// (its inverse), for a rate element whose deflection and rate are given (one that is an
    /// interface's assembly or in parallel): equal to [`Element::rate_force`] while it stays in
    /// its regime. None where the element has no frozen law.
    #[inline]
    pub fn frozen_rate_force(&self, c: &LeafState, k_c: &Prepared, s: f64, v: f64) -> Option<f64> {
        let (map, c_ret, strokes, rows) = self.frozen_map(k_c)?;
        Some(if c.branch == branch::STROKING { map.piece_force(strokes, rows, s, v) } else { map.piece_static_force(strokes, s) + c_ret * v })
    }

    /// A rate element with a frozen law (`k_c` from [`Element::prepare_frozen`]), a hydraulic
    /// buffer: its map, its return damping and the knots (lo, hi) of its piece of the map's
    /// strokes and velocities.
    #[inline]
    fn frozen_map(&self, k_c: &Prepared) -> Option<(&ForceMap, f64, Knots, Knots)> {
        match self {
            Element::Hydraulic { map, c_ret } if k_c.freezable => Some((map, *c_ret, (k_c.piece.0 as usize, k_c.piece.1 as usize), (k_c.rows.0 as usize, k_c.rows.1 as usize))),
            _ => None,
        }
    }

    /// Is [`Element::frozen_velocity`] at deflection `s` and rate `v` still the ordinary law?
    #[inline]
    pub fn frozen_rate_holds(k_c: &Prepared, s: f64, v: f64) -> bool {
        k_c.frozen_range.0 <= s && s <= k_c.frozen_range.1 && k_c.rate_range.0 <= v && v <= k_c.rate_range.1
    }

    /// Is the rate element of committed state `c` at rest (a hydraulic buffer against its end
    /// stop, below its breakaway force)?
    #[inline]
    pub fn rests(&self, c: &LeafState) -> bool {
        matches!(self, Element::Hydraulic { .. }) && c.branch == branch::AT_REST
    }

    /// Regime of a rate element for event detection.
    pub fn rate_branch(&self, s: f64, v: f64) -> (u8, u8) {
        match self {
            Element::Hydraulic { map, .. } => {
                if v > 0.0 {
                    (branch::STROKING, 0)
                } else if v < 0.0 {
                    (branch::RETURNING, 0)
                } else if s >= map.max_stroke() {
                    (branch::SOLID, flag::SOLID)
                } else {
                    (branch::AT_REST, 0)
                }
            }
            _ => (branch::ELASTIC, 0),
        }
    }
}

/// The frozen law of a tube that flows (committed plastic, short of its end stop): its flow
/// curve (force against deflection, see [`Element::Tube`]) on the piece of its plateau
/// (between kinks of `min_change`) that holds the committed plastic stroke, as the knots
/// (lo, hi) that bound it, and on a flat piece the force Y0 it holds there at any deflection.
/// While the tube flows on, from its committed deflection up to the end of the piece, its
/// ordinary law follows the same curve. None on a piece that is neither flat nor rising
/// throughout (the ordinary law serves).
fn tube_flow(plateau: &Table, flow: &Table, c: &LeafState, min_change: f64) -> Option<((u32, u32), Option<f64>)> {
    if c.branch != branch::PLASTIC || c.flags & flag::LIMIT != 0 {
        return None;
    }
    let (lo, hi) = crate::table::kink_piece(plateau.bends(), plateau.seg(c.p), min_change);
    let ys = flow.ys();
    let flat = if ys[lo..=hi].iter().all(|&y| y == ys[lo]) {
        Some(ys[lo])
    } else if (lo..hi).all(|i| flow.seg_slope(i) > 0.0) {
        None
    } else {
        return None;
    };
    Some(((lo as u32, hi as u32), flat))
}

/// The frozen law of a hydraulic buffer that strokes or returns faster than
/// [`REVERSAL_DEADBAND`] (slower it creeps, which counts as at rest) within the tabulated
/// strokes and velocities: the knots (lo, hi) of the piece of its map's strokes and
/// velocities (between kinks of `min_change`, see [`Element::regime`]) that hold the
/// committed state, and the rates over which the regime lasts: up to the piece's velocity
/// bounds while stroking (the velocity knots do not matter while returning, at v < 0).
fn hydraulic_frozen_law(map: &ForceMap, c: &LeafState, min_change: f64) -> Option<HydraulicPiece> {
    let (strokes, rows) = match c.branch {
        branch::STROKING if c.rate > REVERSAL_DEADBAND => map.piece(c.d, c.rate, min_change)?,
        branch::RETURNING if c.rate < -REVERSAL_DEADBAND => map.piece(c.d, 0.0, min_change)?,
        _ => return None,
    };
    let rates = if c.branch == branch::STROKING {
        (map.velocities[rows.0].max(REVERSAL_DEADBAND), map.velocities[rows.1])
    } else {
        (f64::NEG_INFINITY, -REVERSAL_DEADBAND)
    };
    Some(HydraulicPiece { strokes, rows, rates })
}

/// The knots (lo, hi) that bound a piece of a table or of a map's strokes or velocities.
type Knots = (usize, usize);

/// [`hydraulic_frozen_law`]: the knots of the piece's strokes and velocities, and the rates
/// over which the regime lasts.
struct HydraulicPiece {
    strokes: Knots,
    rows: Knots,
    rates: (f64, f64),
}

/// First p >= p0 where the elastic line k·(d − p) meets or falls below Y(p). None when it
/// stays above Y up to and beyond the last knot (the tube then goes solid).
fn first_line_crossing(y: &Table, p0: f64, d: f64, k: f64) -> Option<f64> {
    let g = |p: f64| k * (d - p) - y.eval(p);
    if g(p0) <= 0.0 {
        return Some(p0);
    }
    let xs = y.xs();
    let mut a = p0;
    let start = xs.partition_point(|&x| x <= p0);
    for &b in xs[start..].iter() {
        if g(b) <= 0.0 {
            // linear on [a, b]: exact crossing
            let (ga, gb) = (g(a), g(b));
            return Some(a + ga * (b - a) / (ga - gb));
        }
        a = b;
    }
    None
}

/// One monotone branch of eq. (2): motion in direction `dir` (+1 compression, −1 extension; 0,
/// no motion yet, counts as compression) that started at the reversal (a_d, a_f). The force
/// follows the neutral line F = a_f + K_eq (h − a_d), kept between the unloading and the
/// loading curve, until it first meets the curve of its direction (the loading curve when
/// compressing, the unloading curve when extending) at `hs`; from there on it follows that
/// curve for as long as the direction holds (eq. (2)'s compression / neutral / extension
/// states). Since `compile` requires K_eq to be at least as steep as every curve segment, this
/// equals clamping the neutral line between the two curves; the switch point makes the state
/// explicit and keeps a tie (K_eq equal to a segment's slope) on the curve.
/// A rubber's committed regime as [`Rubber::frozen_force`] continues it.
enum FrozenRubber<'a> {
    /// the neutral line, the solid block or the tension spring: f = f0 + k·(d − d0)
    Line { d0: f64, f0: f64, k: f64 },
    /// the loading or the unloading curve
    Curve(&'a Table),
}

#[derive(Debug, Clone, Copy, Default)]
struct RubberPath {
    dir: i8,
    ad: f64,
    af: f64,
    /// switch point onto the curve of the direction; ±inf when not reached inside the stroke
    hs: f64,
}

impl Rubber {
    #[inline]
    fn neutral(&self, h: f64, ad: f64, af: f64) -> f64 {
        af + self.k_eq * (h - ad)
    }

    /// The branch for motion in direction `dir` from the committed state: the committed one
    /// (its switch point cached in the state) when the motion goes on the same way.
    #[inline]
    fn path_from(&self, c: &LeafState, dir: i8, ad: f64, af: f64) -> RubberPath {
        if c.dir != 0 && dir == c.dir {
            RubberPath { dir, ad, af, hs: c.hs }
        } else {
            self.path(dir, ad, af)
        }
    }

    /// The branch of the law for motion in direction `dir` from the reversal (ad, af).
    fn path(&self, dir: i8, ad: f64, af: f64) -> RubberPath {
        let xs = self.load.xs();
        if dir >= 0 {
            // first h >= ad with n(h) >= load(h)
            let g = |h: f64| self.neutral(h, ad, af) - self.load.eval(h);
            let (mut a, mut ga) = (ad, g(ad));
            let mut hs = if ga >= 0.0 { ad } else { f64::INFINITY };
            if hs.is_infinite() {
                // at the knots, the curve's own values (both curves are on the grid xs)
                let ys = self.load.ys();
                let start = xs.partition_point(|&x| x <= ad);
                for (&b, &yb) in xs[start..].iter().zip(&ys[start..]) {
                    let gb = self.neutral(b, ad, af) - yb;
                    if gb >= 0.0 {
                        hs = a + ga / (ga - gb) * (b - a);
                        break;
                    }
                    (a, ga) = (b, gb);
                }
            }
            RubberPath { dir, ad, af, hs }
        } else {
            // first h <= ad (going down) with n(h) <= unload(h)
            let g = |h: f64| self.neutral(h, ad, af) - self.unload.eval(h);
            let (mut a, mut ga) = (ad, g(ad));
            let mut hs = if ga <= 0.0 { ad } else { f64::NEG_INFINITY };
            if hs.is_infinite() {
                let ys = self.unload.ys();
                let end = xs.partition_point(|&x| x < ad);
                for (&b, &yb) in xs[..end].iter().zip(&ys[..end]).rev() {
                    let gb = self.neutral(b, ad, af) - yb;
                    if gb <= 0.0 {
                        hs = a + ga / (ga - gb) * (b - a);
                        break;
                    }
                    (a, ga) = (b, gb);
                }
            }
            RubberPath { dir, ad, af, hs }
        }
    }

    /// Force of the hysteretic part at deflection h in [0, stroke] on the branch `p`: eq. (2).
    #[inline]
    fn force(&self, p: &RubberPath, h: f64) -> (f64, u8) {
        if p.dir >= 0 {
            if h >= p.hs {
                return (self.load.eval(h), branch::LOADING);
            }
            let n = self.neutral(h, p.ad, p.af);
            let lo = self.unload.eval(h);
            if lo > n {
                (lo, branch::UNLOADING)
            } else {
                (n, branch::NEUTRAL)
            }
        } else {
            if h <= p.hs {
                return (self.unload.eval(h), branch::UNLOADING);
            }
            let n = self.neutral(h, p.ad, p.af);
            let hi = self.load.eval(h);
            if hi < n {
                (hi, branch::LOADING)
            } else {
                (n, branch::NEUTRAL)
            }
        }
    }

    /// The committed regime of `c` as a straight line f = f0 + k·(d − d0) or, on a curve, that
    /// curve: None for a state without a regime to continue (the initial one).
    #[inline]
    fn frozen_curve(&self, c: &LeafState) -> Option<FrozenRubber<'_>> {
        let (_, fh) = self.hys_committed(c);
        match c.branch {
            branch::NEUTRAL => Some(FrozenRubber::Line { d0: c.a_d, f0: c.a_f, k: self.k_eq }),
            branch::SOLID => Some(FrozenRubber::Line { d0: self.stroke, f0: fh, k: self.k_solid }),
            branch::TENSION => Some(FrozenRubber::Line { d0: 0.0, f0: fh, k: self.k_t }),
            branch::LOADING => Some(FrozenRubber::Curve(&self.load)),
            branch::UNLOADING => Some(FrozenRubber::Curve(&self.unload)),
            _ => None,
        }
    }

    /// The frozen law of the committed regime of `c` (with `k_c` its [`Element::prepare`]):
    /// the deflections over which [`Rubber::frozen_force`] equals the trial law from `c`, the
    /// piece of curve it follows (indices of [`Rubber::frozen_piece`]; (0, 0) on a line) and
    /// whether it has one to continue. The range: on a curve, from the committed point along
    /// the curve's direction to the end of its piece (turning back leaves the curve for the
    /// neutral line); on the neutral line, between the curves it meets; against the solid
    /// block or in tension, that side of the stroke's end. Empty (NaN) for a state without a
    /// frozen law.
    fn frozen_law(&self, c: &LeafState, k_c: &Prepared, min_change: f64) -> ((f64, f64), (u32, u32), bool) {
        let hc = c.d.clamp(0.0, self.stroke);
        match self.frozen_curve(c) {
            Some(FrozenRubber::Curve(curve)) => {
                let (lo, hi) = self.frozen_piece(curve, c, min_change);
                let xs = curve.xs();
                let range = if c.branch == branch::LOADING { (hc, xs[hi].min(self.stroke)) } else { (xs[lo].max(0.0), hc) };
                // a flat stretch (a force held over a range of deflection) has no inverse to
                // continue: such a piece keeps the ordinary law
                let rising = if (lo, hi) == (0, xs.len() - 1) { curve.is_increasing() } else { (lo..hi).all(|i| curve.seg_slope(i) > 0.0) };
                (range, (lo as u32, hi as u32), rising)
            }
            Some(FrozenRubber::Line { .. }) => {
                let range = match c.branch {
                    branch::SOLID => (self.stroke, f64::INFINITY),
                    branch::TENSION => (f64::NEG_INFINITY, 0.0),
                    // the neutral line between the unloading curve below and the loading curve above
                    _ => (k_c.rub[0].path.hs.max(0.0), k_c.rub[1].path.hs.min(self.stroke)),
                };
                (range, (0, 0), true)
            }
            None => ((f64::NAN, f64::NAN), (0, 0), false),
        }
    }

    /// The piece of `curve` that holds the committed deflection, between the knots that bend it
    /// by more than `min_change` (their indices).
    fn frozen_piece(&self, curve: &Table, c: &LeafState, min_change: f64) -> (usize, usize) {
        let bend = curve.bends();
        let n = bend.len();
        if curve.max_bend() <= min_change {
            return (0, n - 1);
        }
        crate::table::kink_piece(bend, curve.seg(c.d.clamp(0.0, self.stroke)), min_change)
    }

    /// The curve the force follows on `branch` (loading or unloading), if any.
    #[inline]
    fn curve_of(&self, b: u8) -> Option<&Table> {
        match b {
            branch::LOADING => Some(&self.load),
            branch::UNLOADING => Some(&self.unload),
            _ => None,
        }
    }

    /// The law continued in the committed regime of `c` on a curve: the piece of it between
    /// two kinks (`piece`, from [`Rubber::frozen_piece`]), extended as a straight line beyond
    /// its ends (None off a curve: the neutral line, the solid block and the tension spring are
    /// straight lines, [`Prepared::frozen_line`]). Equal to [`Element::trial`]'s force as long
    /// as the trial stays in that regime, and smooth through a switch out of it: the
    /// integrator's stages use it, so that the step's interpolant stays accurate up to the
    /// switch and the state there can be taken from it.
    fn frozen_force(&self, c: &LeafState, piece: (u32, u32), d: f64) -> Option<f64> {
        Some(self.curve_of(c.branch)?.piece_eval(piece, d))
    }

    /// Inverse of [`Rubber::frozen_force`] and its compliance (every slope of a frozen piece
    /// is positive, [`Rubber::frozen_law`]).
    fn frozen_deflection(&self, c: &LeafState, piece: (u32, u32), f: f64) -> Option<(f64, f64)> {
        Some(self.curve_of(c.branch)?.piece_inverse(piece, f))
    }

    /// The force F at which this rubber's frozen law on a curve, in series with straight lines
    /// of summed plastic set `p` and compliance `cc`, has total deflection `target`:
    /// p + cc·F + δ(F) = target, with δ the inverse of [`Rubber::frozen_force`]. The frozen law
    /// is piecewise linear, so is the total: the segment is found among the knots of the piece
    /// and the equation solved on it, instead of iterating. None off a curve (a line is summed
    /// with the others, [`Prepared::frozen_line`]).
    fn frozen_series_force(&self, c: &LeafState, piece: (u32, u32), p: f64, cc: f64, target: f64) -> Option<f64> {
        let curve = self.curve_of(c.branch)?;
        let (xs, ys) = (curve.xs(), curve.ys());
        // residual at knot i; the segments before lo and after hi extrapolate (every slope of
        // a frozen piece is positive, and lo < hi, see Rubber::frozen_law)
        let r = |i: usize| p + cc * ys[i] + xs[i] - target;
        let (mut a, mut b) = (piece.0 as usize, piece.1 as usize - 1);
        // the last knot in [a, b] whose residual is not positive, else a
        while a < b {
            let m = (a + b).div_ceil(2);
            if r(m) <= 0.0 {
                a = m;
            } else {
                b = m - 1;
            }
        }
        Some(ys[a] - r(a) / (cc + 1.0 / curve.seg_slope(a)))
    }

    /// Committed deflection and force of the hysteretic part (the rubber itself, without the
    /// solid block and the tension spring).
    #[inline]
    fn hys_committed(&self, c: &LeafState) -> (f64, f64) {
        let h = c.d.clamp(0.0, self.stroke);
        let f = c.f - self.k_solid * self.beyond(c.d) - self.k_t * c.d.min(0.0);
        (h, f)
    }

    /// Deflection beyond the stroke (solid block), m.
    #[inline]
    fn beyond(&self, d: f64) -> f64 {
        (d - self.stroke).max(0.0)
    }

    /// Deflection outside [0, stroke] (beyond the stroke or in tension), m: over it the rubber
    /// itself is blocked and carries its end force unchanged.
    #[inline]
    fn outside(&self, d: f64) -> f64 {
        self.beyond(d) + d.min(0.0)
    }

    /// Energy of the solid block and of the tension spring.
    #[inline]
    fn spring_energy(&self, d: f64) -> f64 {
        0.5 * self.k_solid * self.beyond(d).powi(2) + 0.5 * self.k_t * d.min(0.0).powi(2)
    }

    /// Anchor of the neutral line for motion in direction `dir` from the committed state.
    #[inline]
    fn anchor(&self, c: &LeafState, dir: i8) -> (f64, f64) {
        if c.dir == 0 || dir == c.dir {
            (c.a_d, c.a_f)
        } else {
            self.hys_committed(c)
        }
    }

    /// The branch for motion in direction `dir` (±1) from the committed state `c` and the
    /// forces the inverse law needs on it.
    fn prepare(&self, c: &LeafState, dir: i8) -> RubberPrep {
        let (ad, af) = self.anchor(c, dir);
        let path = self.path_from(c, dir, ad, af);
        let f_hs = if dir > 0 && path.hs <= self.stroke {
            self.load.eval(path.hs)
        } else if dir < 0 && path.hs >= 0.0 {
            self.unload.eval(path.hs)
        } else {
            f64::NAN
        };
        RubberPrep { path, f_top: self.force(&path, self.stroke).0, f_bot: self.force(&path, 0.0).0, f_hs }
    }

    fn trial(&self, c: &LeafState, k_c: &Prepared, s: &mut LeafState, with_work: bool) {
        let d = s.d;
        let (hc, fc) = self.hys_committed(c);
        let h = d.clamp(0.0, self.stroke);
        let dir = if h > hc {
            1
        } else if h < hc {
            -1
        } else if d == h && c.dir != 0 && c.rate.abs() > REVERSAL_DEADBAND && sgn(c.rate) == -c.dir {
            // at a committed point where the motion has turned (a step that located the turn
            // ended there), the path is that of the new direction already, from this turning
            // point: the settle that follows the step commits it, and the next step need not
            // find the branch change
            sgn(c.rate)
        } else {
            c.dir
        };
        let path = match dir {
            0 => {
                let (ad, af) = self.anchor(c, dir);
                self.path_from(c, dir, ad, af)
            }
            _ => k_c.rub[(dir > 0) as usize].path,
        };
        let (ad, af) = (path.ad, path.af);
        let (fh, br) = self.force(&path, h);
        s.hs = path.hs;
        s.a_d = ad;
        s.a_f = af;
        s.dir = dir;
        s.f = fh + self.k_solid * self.beyond(d) + self.k_t * d.min(0.0);
        s.branch = if d > self.stroke {
            s.flags |= flag::SOLID;
            branch::SOLID
        } else if d < 0.0 {
            branch::TENSION
        } else {
            br
        };
        if !with_work {
            return;
        }
        // ∫ F dδ: the rubber along its own path, its end force over the deflection outside
        // [0, stroke] (it stays constant there), and the solid block and the tension spring.
        // Along the committed path a step that stays on one branch (the branches follow each
        // other in one order along a path) and, on a curve, inside one segment, moves along a
        // line: the trapezoid is exact there.
        let one_line = dir == c.dir
            && s.branch == c.branch
            && (c.branch == branch::NEUTRAL || ((c.branch == branch::LOADING || c.branch == branch::UNLOADING) && self.load.seg(hc) == self.load.seg(h)));
        let w_path = if one_line { 0.5 * (fc + fh) * (h - hc) } else { self.path_integral(&path, hc, h) };
        s.work = c.work + w_path + fh * self.outside(d) - fc * self.outside(c.d) + self.spring_energy(d) - self.spring_energy(c.d);
    }

    /// Exact ∫ F dh along the branch `p` between a and b (either order).
    fn path_integral(&self, p: &RubberPath, a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let (lo, hi, sign) = if a < b { (a, b, 1.0) } else { (b, a, -1.0) };
        // breakpoints: knots of both curves (they share the deflection grid), the switch point,
        // and the crossings of the neutral line with each curve inside every segment
        let xs = self.load.xs();
        let mut total = 0.0;
        let mut x0 = lo;
        let start = xs.partition_point(|&x| x <= lo);
        let knots = xs[start..].iter().copied().filter(|&x| x < hi).chain(std::iter::once(hi));
        for x1 in knots {
            // on [x0, x1] all three functions are linear
            let mut pts = [x0; 5];
            let mut n = 1;
            if p.hs > x0 && p.hs < x1 {
                pts[n] = p.hs;
                n += 1;
            }
            for tab in [&self.load, &self.unload] {
                let g0 = self.neutral(x0, p.ad, p.af) - tab.eval(x0);
                let g1 = self.neutral(x1, p.ad, p.af) - tab.eval(x1);
                if (g0 < 0.0 && g1 > 0.0) || (g0 > 0.0 && g1 < 0.0) {
                    pts[n] = x0 + g0 / (g0 - g1) * (x1 - x0);
                    n += 1;
                }
            }
            pts[n] = x1;
            pts[..=n].sort_by(|p, q| p.partial_cmp(q).unwrap());
            for w in pts[..=n].windows(2) {
                let (u, v) = (w[0], w[1]);
                if v > u {
                    total += 0.5 * (self.force(p, u).0 + self.force(p, v).0) * (v - u);
                }
            }
            x0 = x1;
        }
        sign * total
    }

    fn deflection_at(&self, c: &LeafState, k_c: &Prepared, f: f64) -> (f64, f64) {
        let (hc, fc) = self.hys_committed(c);
        let dir: i8 = if f >= fc { 1 } else { -1 };
        let RubberPrep { path: p, f_top, f_bot, f_hs } = k_c.rub[(dir > 0) as usize];
        let (ad, af) = (p.ad, p.af);
        if f > f_top {
            return (self.stroke + (f - f_top) / self.k_solid, 1.0 / self.k_solid);
        }
        if f < f_bot {
            return ((f - f_bot) / self.k_t, 1.0 / self.k_t);
        }
        let hn = ad + (f - af) / self.k_eq;
        // smallest h on the branch where the (non-decreasing) branch force reaches f
        let (h, slope) = if dir > 0 {
            if p.hs <= self.stroke && f >= f_hs {
                let h = self.load.inverse(f);
                (h, self.load.slope(h))
            } else {
                let hu = self.unload.inverse(f);
                if hu < hn {
                    (hu, self.unload.slope(hu))
                } else {
                    (hn, self.k_eq)
                }
            }
        } else if p.hs >= 0.0 && f <= f_hs {
            let h = self.unload.inverse(f);
            (h, self.unload.slope(h))
        } else {
            let hl = self.load.inverse(f);
            if hl > hn {
                (hl, self.load.slope(hl))
            } else {
                (hn, self.k_eq)
            }
        };
        let h = if dir > 0 { h.clamp(hc, self.stroke) } else { h.clamp(0.0, hc) };
        (h, if slope > 0.0 { 1.0 / slope } else { f64::INFINITY })
    }

    /// Energy returned by unloading from the state to zero deflection along the unloading path.
    fn stored_energy(&self, s: &LeafState) -> f64 {
        let h = s.d.clamp(0.0, self.stroke);
        let fh = s.f - self.k_solid * self.beyond(s.d) - self.k_t * s.d.min(0.0);
        let down = self.path(-1, h, fh);
        // at or under the loading curve (every state the law reaches) the way down is the
        // neutral line to the unloading curve, then that curve: closed form. (A force on the
        // curve that rounding has put a hair above it, as at the solid block, is on it: the
        // way along the curve would differ by the square of the hair.)
        let lh = self.load.eval(h);
        let along = if fh <= lh + 1e-9 * lh.abs().max(1.0) && down.hs.is_finite() {
            self.unload.integral(0.0, down.hs) + 0.5 * (fh + self.unload.eval(down.hs)) * (h - down.hs)
        } else {
            self.path_integral(&down, 0.0, h)
        };
        along.max(0.0) + fh * self.outside(s.d) + self.spring_energy(s.d)
    }
}

#[cfg(test)]
mod tests;
