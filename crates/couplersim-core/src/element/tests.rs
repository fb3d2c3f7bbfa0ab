//! Unit tests of the element models against hand-computed values.
//!
//! Every expected number is worked out in the comment next to it (SI units: m, N, J). The
//! fixtures are chosen so that the numbers come out round: a two-segment rubber buffer, a flat
//! and a sloped deformation-tube plateau, a two-segment car-body collapse curve, a 2 × 3
//! hydraulic force map.
use super::*;

// ------------------------------------------------------------------------------ helpers

/// |a − b| <= rel·max(|a|, |b|) + abs
fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

macro_rules! assert_close {
    ($a:expr, $b:expr) => {
        assert_close!($a, $b, 1e-12, 1e-9)
    };
    ($a:expr, $b:expr, $rel:expr) => {
        assert_close!($a, $b, $rel, 1e-9)
    };
    ($a:expr, $b:expr, $rel:expr, $abs:expr) => {{
        let (a, b): (f64, f64) = ($a, $b);
        assert!(close(a, b, $rel, $abs), "{} = {a:.15e}, expected {} = {b:.15e} (diff {:.3e})", stringify!($a), stringify!($b), a - b);
    }};
    ($a:expr, $b:expr, $rel:expr, $abs:expr, $($what:tt)+) => {{
        let (a, b): (f64, f64) = ($a, $b);
        assert!(close(a, b, $rel, $abs), "{}: {} = {a:.15e}, expected {} = {b:.15e} (diff {:.3e})", format!($($what)+), stringify!($a), stringify!($b), a - b);
    }};
}

fn el(kind: ElementKind) -> Element {
    kind.compile("test").expect("valid test element")
}

/// Commit a trial at every deflection of `path` in turn (rate = sign of the increment).
fn walk(e: &Element, c: &LeafState, path: &[f64]) -> LeafState {
    let mut s = *c;
    for &d in path {
        let rate = d - s.d;
        s = e.trial(&s, d, rate);
    }
    s
}

/// `n` equal committed increments from the committed state to `d` (end point included).
fn walk_to(e: &Element, c: &LeafState, d: f64, n: usize) -> LeafState {
    let d0 = c.d;
    let path: Vec<f64> = (1..=n).map(|i| if i == n { d } else { d0 + (d - d0) * i as f64 / n as f64 }).collect();
    walk(e, c, &path)
}

/// Small deterministic pseudo-random generator (64-bit LCG, Knuth's constants).
struct Lcg(u64);
impl Lcg {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// uniform in [a, b)
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next_f64()
    }
}

fn v0() -> LeafState {
    LeafState::default()
}

// ------------------------------------------------------------------------------ fixtures

/// Rubber buffer: deflection 0, 40, 80 mm; loading 0, 200, 1000 kN (slopes 5e6, 2e7 N/m);
/// unloading 0, 50, 400 kN (slopes 1.25e6, 8.75e6 N/m); stroke 80 mm.
fn rubber_kind(k_eq: f64) -> ElementKind {
    ElementKind::RubberBuffer {
        deflection: vec![0.0, 0.04, 0.08],
        loading: vec![0.0, 200e3, 1000e3],
        unloading: vec![0.0, 50e3, 400e3],
        k_eq,
        k_solid: 1e9,
        k_tension: 1e6,
    }
}
fn rubber(k_eq: f64) -> Element {
    el(rubber_kind(k_eq))
}
fn load_curve(h: f64) -> f64 {
    if h <= 0.04 {
        5e6 * h
    } else {
        200e3 + 2e7 * (h - 0.04)
    }
}
fn unload_curve(h: f64) -> f64 {
    if h <= 0.04 {
        1.25e6 * h
    } else {
        50e3 + 8.75e6 * (h - 0.04)
    }
}

/// Hydraulic buffer: stroke 0, 100 mm; velocity 0, 1, 2 m/s;
/// F(·, 0) = 50 → 100 kN (static row), F(·, 1) = 150 → 250 kN, F(·, 2) = 250 → 450 kN.
fn hydraulic(ex: Extrapolation) -> Element {
    el(ElementKind::HydraulicBuffer {
        stroke: vec![0.0, 0.1],
        velocity: vec![0.0, 1.0, 2.0],
        force: vec![vec![50e3, 100e3], vec![150e3, 250e3], vec![250e3, 450e3]],
        return_damping: 1e5,
        extrapolation: ex,
    })
}

/// Tube: k = 1e8 N/m, trigger 1 MN, flat plateau 800 kN over 200 mm.
fn tube_flat() -> Element {
    el(ElementKind::DeformationTube { k: 1e8, trigger_force: 1e6, plateau_stroke: vec![0.0, 0.2], plateau_force: vec![8e5, 8e5] })
}
/// Tube: k = 1e8 N/m, trigger 1 MN, plateau 600 → 800 kN over the first 100 mm (slope 2e6 N/m),
/// then flat 800 kN to 200 mm.
fn tube_sloped() -> Element {
    el(ElementKind::DeformationTube {
        k: 1e8,
        trigger_force: 1e6,
        plateau_stroke: vec![0.0, 0.1, 0.2],
        plateau_force: vec![6e5, 8e5, 8e5],
    })
}
fn sloped_plateau(p: f64) -> f64 {
    if p <= 0.1 {
        6e5 + 2e6 * p
    } else {
        8e5
    }
}
/// ∫_0^p of the sloped plateau (exact)
fn sloped_plateau_integral(p: f64) -> f64 {
    if p <= 0.1 {
        6e5 * p + 1e6 * p * p
    } else {
        // 0..0.1: (600e3 + 800e3)/2·0.1 = 70 000 J
        70e3 + 8e5 * (p - 0.1)
    }
}

/// Shear bolt: k = 1e8 N/m, shear force 500 kN (fracture at 5 mm), free travel 100 mm, end stop
/// 1e9 N/m.
fn bolt(travel: Option<f64>) -> Element {
    el(ElementKind::ShearBolt { k: 1e8, shear_force: 5e5, free_travel: travel, k_end: 1e9 })
}

/// Car body: collapse curve (0, 0), (10 mm, 1 MN), (100 mm, 1.2 MN): k_el = 1e8 N/m, then
/// 2e5/0.09 = 2.2222e6 N/m.
fn body() -> Element {
    el(ElementKind::CarBody { crush: vec![0.0, 0.01, 0.1], force: vec![0.0, 1e6, 1.2e6] })
}

// ------------------------------------------------------------------------------ linear spring

#[test]
fn linear_spring_hand_values() {
    let e = el(ElementKind::LinearSpring { k: 2e6 });
    // d = 10 mm: F = 2e6·0.01 = 20 kN; W = ½·2e6·0.01² = 100 J
    let s = e.trial(&v0(), 0.01, 1.0);
    assert_close!(s.f, 20e3);
    assert_close!(s.work, 100.0);
    assert_close!(e.stored_energy(&s), 100.0);
    assert_eq!(s.branch, branch::ELASTIC);
    // from there to −5 mm: F = −10 kN; W = ½·2e6·0.005² = 25 J (work == stored: no loss)
    let t = e.trial(&s, -0.005, -1.0);
    assert_close!(t.f, -10e3);
    assert_close!(t.work, 25.0);
    assert_close!(e.stored_energy(&t), t.work);
    // inverse: 30 kN ↔ 15 mm, compliance 1/k = 5e-7 m/N
    let (d, c) = e.deflection_at(&t, 30e3);
    assert_close!(d, 0.015);
    assert_close!(c, 5e-7);
    assert_eq!(t.max_d, 0.01);
    assert!(!e.is_rate());
    assert_eq!(e.capacity(), None);
}

// ------------------------------------------------------------------------------ gap

#[test]
fn gap_open_then_closed() {
    let e = el(ElementKind::Gap { gap: 0.01, k: 1e6 });
    // open: no force, no work
    let s = e.trial(&v0(), 0.005, 1.0);
    assert_eq!(s.f, 0.0);
    assert_eq!(s.work, 0.0);
    assert_eq!(s.branch, branch::OPEN);
    // closed by 20 mm at 30 mm: F = 1e6·0.02 = 20 kN, W = ½·1e6·0.02² = 200 J
    let s = e.trial(&s, 0.03, 1.0);
    assert_close!(s.f, 20e3);
    assert_close!(s.work, 200.0);
    assert_close!(e.stored_energy(&s), 200.0);
    assert_eq!(s.branch, branch::CLOSED);
    // no tension: −0.1 m gives 0 and gives the 200 J back
    let t = e.trial(&s, -0.1, -1.0);
    assert_eq!(t.f, 0.0);
    assert_close!(t.work, 0.0);
    // inverse: 20 kN ↔ 30 mm; 0 N ↔ the gap (plateau); tension ↔ "unbounded opening"
    assert_close!(e.deflection_at(&t, 20e3).0, 0.03);
    assert_close!(e.deflection_at(&t, 20e3).1, 1e-6);
    assert_eq!(e.deflection_at(&t, 0.0), (0.01, f64::INFINITY));
    assert_eq!(e.deflection_at(&t, -1.0).0, -BIG);
}

// ------------------------------------------------------------------------------ crush

#[test]
fn crush_rigid_plastic_hand_values() {
    let e = el(ElementKind::Crush { force: 1e5, k: 1e8 });
    // elastic: 0.5 mm → 50 kN, W = ½·(5e4)²/1e8 = 12.5 J
    let s = e.trial(&v0(), 0.0005, 1.0);
    assert_close!(s.f, 5e4);
    assert_close!(s.work, 12.5);
    assert_eq!(s.branch, branch::ELASTIC);
    // to 11 mm: flows at 100 kN; elastic part 1e5/1e8 = 1 mm, so p = 10 mm;
    // W = ½·(1e5)²/1e8 + 1e5·0.010 = 50 + 1000 = 1050 J; stored 50 J
    let s = e.trial(&s, 0.011, 1.0);
    assert_close!(s.f, 1e5);
    assert_close!(s.p, 0.010);
    assert_close!(s.work, 1050.0);
    assert_close!(e.stored_energy(&s), 50.0);
    assert_eq!(s.branch, branch::PLASTIC);
    // unload to 10.5 mm: F = 1e8·0.0005 = 50 kN; gives back 50 − 12.5 = 37.5 J
    let u = e.trial(&s, 0.0105, -1.0);
    assert_close!(u.f, 5e4);
    assert_close!(u.work, 1012.5);
    assert_close!(u.p, 0.010); // never recovers
    // back to 0: no tension, open; all that is left is the plastic work force·p = 1000 J
    let z = e.trial(&u, 0.0, -1.0);
    assert_eq!(z.f, 0.0);
    assert_eq!(z.branch, branch::OPEN);
    assert_close!(z.work, 1000.0);
    assert_close!(z.work - e.stored_energy(&z), 1e5 * z.p);
    // inverse: 40 kN from the crushed state ↔ 10 + 0.4 = 10.4 mm; above the force: flows
    assert_close!(e.deflection_at(&z, 4e4).0, 0.0104);
    assert_eq!(e.deflection_at(&z, 1.5e5), (BIG, f64::INFINITY));
    assert_eq!(e.deflection_at(&z, -1.0).0, -BIG);
}

// ------------------------------------------------------------------------------ rubber buffer

#[test]
fn rubber_virgin_loading_follows_the_loading_curve() {
    let e = rubber(5e7);
    // 20 mm: F = 5e6·0.02 = 100 kN, W = ½·100e3·0.02 = 1000 J
    let s = walk_to(&e, &v0(), 0.02, 7);
    assert_close!(s.f, 100e3);
    assert_close!(s.work, 1000.0);
    assert_eq!(s.branch, branch::LOADING);
    // 60 mm: F = 200e3 + 2e7·0.02 = 600 kN;
    // W = ½·200e3·0.04 + (200e3 + 600e3)/2·0.02 = 4000 + 8000 = 12 000 J
    let s = walk_to(&e, &s, 0.06, 13);
    assert_close!(s.f, 600e3);
    assert_close!(s.work, 12000.0);
    assert_eq!(s.branch, branch::LOADING);
    assert_eq!(s.dir, 1);
    assert_eq!(e.capacity(), Some(0.08));
}

#[test]
fn rubber_reversal_neutral_line_then_unloading_curve() {
    // eq. (2): after the reversal at δ0 = 60 mm (F = 600 kN) the force follows
    // F = 600e3 + k_eq (δ − 0.06) until it meets the unloading curve.
    let e = rubber(5e7);
    let top = walk_to(&e, &v0(), 0.06, 6);
    // 58 mm: n = 600e3 − 5e7·0.002 = 500 kN, between unload(0.058) = 207.5 kN and
    // load(0.058) = 560 kN → neutral
    let s = e.trial(&top, 0.058, -1.0);
    assert_close!(s.f, 500e3);
    assert_eq!(s.branch, branch::NEUTRAL);
    assert_eq!(s.a_d, 0.06); // anchored at the reversal
    assert_close!(s.a_f, 600e3);
    // the neutral line meets the unloading curve where
    // 600e3 + 5e7 (h − 0.06) = 50e3 + 8.75e6 (h − 0.04)  →  h1 = 2.1e6 / 4.125e7 = 0.050909… m,
    // F1 = 50e3 + 8.75e6·(h1 − 0.04) = 1.6e6/11 = 145 454.5… N
    let h1 = 2.1e6 / 4.125e7;
    let f1 = 1.6e6 / 11.0;
    let s = e.trial(&top, h1 + 1e-6, -1.0);
    assert_eq!(s.branch, branch::NEUTRAL);
    assert_close!(s.f, f1 + 5e7 * 1e-6, 1e-9);
    // 50 mm: n would be 100 kN, below unload(0.05) = 137.5 kN → on the unloading curve
    let s = walk_to(&e, &top, 0.05, 10);
    assert_close!(s.f, 137.5e3);
    assert_eq!(s.branch, branch::UNLOADING);
    // work given back on 60 → 50 mm: neutral part (600e3 + F1)/2·(0.06 − h1) = 3388.43 J,
    // unloading part (F1 + 137.5e3)/2·(h1 − 0.05) = 128.62 J; total 3517.045 45… J
    assert_close!(s.work, 12000.0 - 3517.045454545453, 1e-12);
    // stored energy at the reversal point = what the lower path gives back to zero:
    // ∫_0^0.04 unload = 1000, ∫_0.04^h1 unload = 1066.12, ∫_h1^0.06 n = 3388.43 → 60000/11 J
    assert_close!(e.stored_energy(&top), 60000.0 / 11.0, 1e-12);
    // after unloading to 30 mm on the curve (F = 1.25e6·0.03 = 37.5 kN), reloading climbs the
    // neutral line from (30 mm, 37.5 kN): at 31 mm n = 87.5 kN < load(0.031) = 155 kN (neutral);
    // it meets the loading curve at 37.5e3 + 5e7(h − 0.03) = 5e6 h → h = 0.0325, F = 162.5 kN;
    // at 35 mm the buffer is on the loading curve: 175 kN
    let low = walk_to(&e, &top, 0.03, 30);
    assert_close!(low.f, 37.5e3);
    assert_eq!(low.branch, branch::UNLOADING);
    let r = e.trial(&low, 0.031, 1.0);
    assert_close!(r.f, 87.5e3);
    assert_eq!(r.branch, branch::NEUTRAL);
    assert_eq!((r.a_d, r.a_f), (0.03, low.f));
    let r = e.trial(&low, 0.035, 1.0);
    assert_close!(r.f, 175e3);
    assert_eq!(r.branch, branch::LOADING);
    // work on 30 → 35 mm: neutral (37.5e3 + 162.5e3)/2·0.0025 = 250 J plus loading
    // (162.5e3 + 175e3)/2·0.0025 = 421.875 J
    assert_close!(r.work - low.work, 671.875, 1e-12);
}

/// The frozen law continues the committed regime: equal to the trial force while the trial
/// stays in it (branch and piece of curve), a straight line beyond, inverted by its inverse.
#[test]
fn rubber_frozen_law_continues_the_committed_regime() {
    let e = rubber(1e8);
    // loading to 30 mm, on the first segment (the knot at 40 mm bends the curves by 75 and 86 %)
    let c = walk_to(&e, &v0(), 0.03, 3);
    assert_eq!(c.branch, branch::LOADING);
    let k_c = e.prepare_frozen(&c, 0.05, 0.0);
    for d in [0.031, 0.035, 0.0399] {
        assert_close!(e.frozen_force(&c, &k_c, d).unwrap(), e.trial(&c, d, 1.0).f, 1e-14, 1e-9);
    }
    // past the kink and back below the committed point: the segment's line, where the trial
    // follows the steeper segment and the neutral line
    assert_close!(e.frozen_force(&c, &k_c, 0.05).unwrap(), 5e6 * 0.05, 1e-14, 1e-9);
    assert!(e.trial(&c, 0.05, 1.0).f > 5e6 * 0.05 + 1e3);
    assert_close!(e.frozen_force(&c, &k_c, 0.029).unwrap(), 5e6 * 0.029, 1e-14, 1e-9);
    // a threshold above the knot's bend of the loading curve (75 %): the whole curve
    let whole = e.prepare_frozen(&c, 0.8, 0.0);
    assert_close!(e.frozen_force(&c, &whole, 0.05).unwrap(), load_curve(0.05), 1e-14, 1e-9);
    for d in [0.01, 0.035, 0.05, 0.09] {
        let f = e.frozen_force(&c, &k_c, d).unwrap();
        let (x, compliance) = e.frozen_deflection(&c, &k_c, f).unwrap();
        assert_close!(x, d, 1e-12, 1e-15);
        assert_close!(compliance, 1.0 / 5e6, 1e-12, 0.0);
    }
    // after the reversal: the neutral line, on both sides of the turning point
    let r = walk(&e, &c, &[0.0295]);
    assert_eq!(r.branch, branch::NEUTRAL);
    let k_r = e.prepare_frozen(&r, 0.05, 0.0);
    assert_close!(e.frozen_force(&r, &k_r, 0.0293).unwrap(), e.trial(&r, 0.0293, -1.0).f, 1e-14, 1e-9);
    assert_close!(e.frozen_force(&r, &k_r, 0.0305).unwrap(), 150e3 + 1e8 * 0.0005, 1e-12, 1e-6);
    let (x, _) = e.frozen_deflection(&r, &k_r, 120e3).unwrap();
    assert_close!(x, 0.0297, 1e-12, 1e-15);
    // where the frozen law is the ordinary one: up the loading curve to its kink; on the
    // neutral line, between the curves it meets (checked against the trial's own branch)
    assert!(e.frozen_holds(&k_c, 0.03) && e.frozen_holds(&k_c, 0.0399) && !e.frozen_holds(&k_c, 0.0401) && !e.frozen_holds(&k_c, 0.0299));
    for d in [0.0296, 0.0291, 0.029, 0.0285, 0.0301, 0.0305] {
        let ordinary = e.trial(&r, d, if d < r.d { -1.0 } else { 1.0 }).branch == branch::NEUTRAL;
        assert_eq!(e.frozen_holds(&k_r, d), ordinary, "{d}");
    }
    // nothing to continue in the virgin state
    assert!(e.frozen_force(&v0(), &e.prepare_frozen(&v0(), 0.05, 0.0), 0.01).is_none());
}

/// A rubber's frozen law on a curve, in series with straight lines, is solved directly on the
/// segment that holds the solution: the total deflection closes, and the rubber's share is
/// where its frozen law carries that force; on a piece of a curve (inside it and on the
/// straight lines that extend it) and on the whole curve. On its neutral line, against its
/// solid block and in tension its frozen law is a line like a spring's, (p, k) with the force
/// range where it is the ordinary law, which a chain sums with the others.
#[test]
fn a_rubber_in_series_with_lines_is_solved_on_its_segment_or_as_a_line() {
    let e = el(ElementKind::RubberBuffer {
        deflection: vec![0.0, 0.01, 0.02, 0.03, 0.05, 0.08],
        loading: vec![0.0, 40e3, 90e3, 150e3, 400e3, 1000e3],
        unloading: vec![0.0, 10e3, 25e3, 45e3, 120e3, 400e3],
        k_eq: 1e8,
        k_solid: 1e9,
        k_tension: 1e6,
    });
    let loading = walk_to(&e, &v0(), 0.025, 5);
    let unloading = walk_to(&e, &walk_to(&e, &loading, 0.075, 10), 0.04, 10);
    for (c, b) in [(loading, branch::LOADING), (unloading, branch::UNLOADING)] {
        assert_eq!(c.branch, b);
        // one segment's piece (every knot a kink) and the whole curve (none)
        for min_change in [0.0, 0.99] {
            let k_c = e.prepare_frozen(&c, min_change, 0.0);
            assert!(k_c.frozen_line().is_none());
            for (p, cc) in [(0.0, 0.0), (0.003, 2.5e-9), (-0.01, 1e-7)] {
                for i in 0..=40 {
                    let target = -0.02 + 0.12 * i as f64 / 40.0;
                    let f = e.frozen_series_force(&c, &k_c, p, cc, target).unwrap();
                    let (d, _) = e.frozen_deflection(&c, &k_c, f).unwrap();
                    let what = format!("branch {b} min_change {min_change} p {p} c {cc} target {target}");
                    assert_close!(p + cc * f + d, target, 1e-12, 1e-15, "{what}");
                    assert_close!(e.frozen_force(&c, &k_c, target - p - cc * f).unwrap(), f, 1e-9, 1e-6, "{what}");
                }
            }
        }
    }
    let neutral = walk(&e, &loading, &[0.0249]);
    let solid = walk_to(&e, &loading, 0.085, 10);
    let tension = walk_to(&e, &v0(), -0.002, 3);
    for (c, b, k) in [(neutral, branch::NEUTRAL, 1e8), (solid, branch::SOLID, 1e9), (tension, branch::TENSION, 1e6)] {
        assert_eq!(c.branch, b);
        let k_c = e.prepare_frozen(&c, 0.0, 0.0);
        let (p, k_line, f_min, f_max) = k_c.frozen_line().unwrap();
        assert_eq!(k_line, k, "branch {b}");
        assert!(e.frozen_series_force(&c, &k_c, 0.0, 0.0, c.d).is_none());
        // the line through the committed state, the ordinary law over its force range
        assert_close!(k * (c.d - p), c.f, 1e-12, 1e-6);
        for i in 0..=40 {
            let d = -0.02 + 0.12 * i as f64 / 40.0;
            let f = e.frozen_force(&c, &k_c, d).unwrap();
            assert_close!(f, k * (d - p), 1e-12, 1e-6, "branch {b} at {d}");
            assert_eq!(e.frozen_holds(&k_c, d), f_min <= f && f <= f_max, "branch {b} at {d}");
        }
    }
    // a state with no frozen law, or a straight element, is no curve to solve on
    assert!(e.frozen_series_force(&v0(), &e.prepare_frozen(&v0(), 0.0, 0.0), 0.0, 0.0, 0.01).is_none());
    let spring = el(ElementKind::LinearSpring { k: 1e6 });
    assert!(spring.frozen_series_force(&v0(), &spring.prepare_frozen(&v0(), 0.0, 0.0), 0.0, 0.0, 0.01).is_none());
}

/// The frozen law of an element on a straight elastic line (spring, unbroken bolt, tube or car
/// body below yield) is that line: equal to the trial up to where the ordinary law leaves it
/// (the range ends exactly there, and the trial's regime changes just beyond), continued
/// beyond, inverted by its inverse. A flowing tube and a broken bolt have none.
#[test]
fn a_straight_elastic_line_is_its_own_frozen_law() {
    // (element, committed state, where the ordinary law leaves the line)
    let tube = tube_sloped();
    let flowed = walk_to(&tube, &v0(), 0.03, 30); // triggered, p = 0.03 − Y(p)/k on the sloped plateau
    let unloaded = walk(&tube, &flowed, &[0.028]);
    let yield_after = sloped_plateau(flowed.p);
    let b = body();
    let crushed = walk_to(&b, &v0(), 0.05, 20);
    let body_unloaded = walk(&b, &crushed, &[0.045]);
    let f_crushed = 1e6 + 2e5 * 0.04 / 0.09;
    let cases: Vec<(&str, Element, LeafState, f64)> = vec![
        ("spring", el(ElementKind::LinearSpring { k: 2e6 }), v0(), f64::INFINITY),
        ("bolt", bolt(Some(0.1)), v0(), 5e5 / 1e8),
        ("tube before its trigger", tube_sloped(), v0(), 1e6 / 1e8),
        ("tube unloaded after flowing", tube, unloaded, flowed.p + yield_after / 1e8),
        ("virgin body: the curve's first segment", b.clone(), v0(), 0.01),
        ("body unloaded after crushing", b, body_unloaded, 0.05),
    ];
    for (what, e, c, d_end) in cases {
        let k_c = e.prepare_frozen(&c, 0.05, 0.0);
        assert!(Element::can_freeze(&k_c), "{what}");
        let below = if d_end.is_finite() { d_end - 1e-4 } else { 0.3 };
        for d in [c.d - 2e-3, c.d + 0.3 * (below - c.d), below] {
            let f = e.frozen_force(&c, &k_c, d).unwrap();
            assert_close!(f, e.trial(&c, d, 1.0).f, 1e-12, 1e-6);
            let (x, compliance) = e.frozen_deflection(&c, &k_c, f).unwrap();
            assert_close!(x, d, 1e-12, 1e-15);
            assert!(compliance > 0.0 && compliance.is_finite(), "{what}");
            assert!(e.frozen_holds(&k_c, d), "{what} at {d}");
        }
        if d_end.is_finite() {
            let beyond = d_end + 1e-4;
            assert!(!e.frozen_holds(&k_c, beyond) && e.frozen_holds(&k_c, d_end - 1e-12), "{what}");
            assert!(e.regime_differs(&e.trial(&c, beyond, 1.0), &c, None), "{what}: the ordinary law leaves the line beyond its range");
            // continued: the same line
            let line = |d: f64| e.frozen_force(&c, &k_c, d).unwrap();
            assert_close!(line(beyond) - line(d_end), (line(d_end) - line(d_end - 1e-4)), 1e-9, 1e-6);
        }
    }
    assert_close!(walk(&body(), &crushed, &[0.05]).f, f_crushed, 1e-12, 1e-6);
    // no straight line to continue (a flowing tube has a law of its own, see
    // tube_frozen_law_follows_its_flow)
    let broken = walk_to(&bolt(Some(0.1)), &v0(), 0.01, 10);
    let (e, c) = (bolt(Some(0.1)), broken);
    let k_c = e.prepare_frozen(&c, 0.05, 0.0);
    assert!(!Element::can_freeze(&k_c) && e.frozen_force(&c, &k_c, c.d).is_none());
}

/// A flowing tube's frozen law is its flow curve on the piece of its plateau that holds the
/// committed stroke: the ordinary law while it flows on to the end of the piece; on a flat
/// piece, a force held at any deflection; on a rising one, a rising line continued beyond.
#[test]
fn tube_frozen_law_follows_its_flow() {
    // flat plateau 800 kN to 200 mm, flowing at 30 mm: its flow ends at 200 + 8 = 208 mm
    let flat = tube_flat();
    let c = walk_to(&flat, &v0(), 0.03, 30);
    assert_eq!(c.branch, branch::PLASTIC);
    let k_c = flat.prepare_frozen(&c, 0.05, 0.0);
    assert!(Element::can_freeze(&k_c));
    assert_eq!(k_c.plateau(), Some(8e5));
    for d in [0.03, 0.05, 0.15, 0.2079] {
        assert_close!(flat.frozen_force(&c, &k_c, d).unwrap(), flat.trial(&c, d, 1.0).f, 1e-12, 1e-6, "d {d}");
        assert!(flat.frozen_holds(&k_c, d) && !flat.regime_differs(&c, &flat.trial(&c, d, 1.0), Some(0.05)), "d {d}");
    }
    // back from the committed deflection it unloads elastically; past 208 mm it is solid
    for d in [0.0299, 0.2081] {
        assert!(!flat.frozen_holds(&k_c, d) && flat.regime_differs(&c, &flat.trial(&c, d, 1.0), Some(0.05)), "d {d}");
        assert_eq!(flat.frozen_force(&c, &k_c, d), Some(8e5));
    }
    // the inverse of a held force: a jump at it
    assert_eq!(flat.frozen_deflection(&c, &k_c, 7.9e5).unwrap().0, -BIG);
    assert_eq!(flat.frozen_deflection(&c, &k_c, 8.1e5).unwrap().0, BIG);
    assert_eq!(flat.frozen_deflection(&c, &k_c, 8e5).unwrap(), (c.d, f64::INFINITY));

    // plateau rising 600 → 800 kN over 100 mm (then flat; the knot bends it by 100 %): flowing
    // at 30 mm, p + (6e5 + 2e6·p)/1e8 = 0.03, p = 23.53 mm, 647 kN. The flow curve rises from
    // (6 mm, 600 kN) to (108 mm, 800 kN): slope 2e5/0.102 N/m, 1/k + 1/2e6 as a compliance
    let rising = tube_sloped();
    let c = walk_to(&rising, &v0(), 0.03, 30);
    assert_close!(c.p, 0.024 / 1.02, 1e-9, 0.0);
    let k_c = rising.prepare_frozen(&c, 0.05, 0.0);
    assert!(Element::can_freeze(&k_c) && k_c.plateau().is_none());
    let slope = 2e5 / 0.102;
    for d in [0.03, 0.06, 0.1079] {
        let f = rising.frozen_force(&c, &k_c, d).unwrap();
        assert_close!(f, rising.trial(&c, d, 1.0).f, 1e-12, 1e-6, "d {d}");
        assert_close!(f, 6e5 + slope * (d - 0.006), 1e-12, 1e-6, "d {d}");
        let (x, compliance) = rising.frozen_deflection(&c, &k_c, f).unwrap();
        assert_close!(x, d, 1e-12, 1e-15);
        assert_close!(compliance, 1.0 / 1e8 + 1.0 / 2e6, 1e-12, 0.0);
        assert!(rising.frozen_holds(&k_c, d), "d {d}");
    }
    // beyond the kink the line goes on (the ordinary law is flat there), and the regime ends
    assert_close!(rising.frozen_force(&c, &k_c, 0.12).unwrap(), 6e5 + slope * (0.12 - 0.006), 1e-12, 1e-6);
    assert_close!(rising.trial(&c, 0.12, 1.0).f, 8e5, 1e-12, 1e-6);
    assert!(!rising.frozen_holds(&k_c, 0.1081) && rising.regime_differs(&c, &rising.trial(&c, 0.1081, 1.0), Some(0.05)));
    // with no kink to end the piece, it is flat in part: no frozen law
    let whole = rising.prepare_frozen(&c, 2.0, 0.0);
    assert!(!Element::can_freeze(&whole) && rising.frozen_force(&c, &whole, 0.05).is_none());

    // a plateau that dips (300, 400, 350, 500, 600, 700, 800 kN every 20 mm; k = 1e8): flowing
    // at 50 mm on the rising piece from 40 mm on (the knots at 20 and 40 mm bend it by more
    // than 50 %), whose forces the curve also passes before the dip: the inverse keeps to the
    // piece
    let dipping = el(ElementKind::DeformationTube {
        k: 1e8,
        trigger_force: 4.5e5,
        plateau_stroke: vec![0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12],
        plateau_force: vec![3e5, 4e5, 3.5e5, 5e5, 6e5, 7e5, 8e5],
    });
    let c = walk_to(&dipping, &v0(), 0.05 + 4.25e5 / 1e8, 60);
    assert_eq!(c.branch, branch::PLASTIC);
    assert_close!(c.p, 0.05, 1e-6, 0.0);
    let k_c = dipping.prepare_frozen(&c, 0.5, 0.0);
    assert!(Element::can_freeze(&k_c));
    for d in [c.d, 0.06, 0.07, 0.1, 0.1279] {
        let f = dipping.frozen_force(&c, &k_c, d).unwrap();
        assert_close!(f, dipping.trial(&c, d, 1.0).f, 1e-12, 1e-6, "d {d}");
        assert_close!(dipping.frozen_deflection(&c, &k_c, f).unwrap().0, d, 1e-12, 1e-15, "d {d}");
    }
    // 380 kN, which the curve passes before the dip as well: on the piece's first segment,
    // from (43.5 mm, 350 kN) at the slope 7.5e6/1.075 of the flow (the curve's first segment
    // has it at 10.8 mm)
    let (x, _) = dipping.frozen_deflection(&c, &k_c, 3.8e5).unwrap();
    assert_close!(x, 0.0435 + 3e4 / (7.5e6 / 1.075), 1e-12, 1e-15);
}

#[test]
fn rubber_is_continuous_at_the_reversal() {
    // eq. (2) makes the force continuous from one curve to the other: a tiny reversal changes
    // the force by k_eq·Δ only.
    let e = rubber(5e7);
    let top = walk_to(&e, &v0(), 0.06, 6);
    let s = e.trial(&top, 0.06 - 1e-9, -1.0);
    assert_close!(s.f, 600e3 - 5e7 * 1e-9, 1e-12);
    let low = walk_to(&e, &top, 0.02, 10);
    let s = e.trial(&low, 0.02 + 1e-9, 1.0);
    assert_close!(s.f, low.f + 5e7 * 1e-9, 1e-12);
}

#[test]
fn rubber_neutral_line_softer_than_a_curve_is_rejected() {
    // k_eq = 1e7 N/m is softer than the second loading segment (2e7 N/m). Such a neutral line
    // cannot run from one curve to the other (eq. (2)): before this check, a monotone compression
    // to 75 mm gave the neutral line from the origin, 1e7·0.075 = 750 kN, instead of the loading
    // curve's 200e3 + 2e7·0.035 = 900 kN, and some closed cycles gave out energy.
    match rubber_kind(1e7).compile("iface.rubber") {
        Err(SimError::InvalidModel { path, reason }) => {
            assert_eq!(path, "iface.rubber.k_eq");
            assert!(reason.contains("1.0000e7") && reason.contains("2.0000e7"), "{reason}");
            assert!(reason.contains("loading") && reason.contains("0.04") && reason.contains("0.08"), "{reason}");
        }
        other => panic!("expected InvalidModel, got {other:?}"),
    }
    // the unloading curve counts as well: 8.75e6 N/m on its second segment
    let mut k = rubber_kind(2e7);
    if let ElementKind::RubberBuffer { loading, unloading, .. } = &mut k {
        *loading = vec![0.0, 200e3, 400e3]; // 5e6 N/m both segments
        *unloading = vec![0.0, 10e3, 390e3]; // 2.5e5, 9.5e6 N/m
    }
    if let ElementKind::RubberBuffer { k_eq, .. } = &mut k {
        *k_eq = 9e6;
    }
    match k.compile("r") {
        Err(SimError::InvalidModel { path, reason }) => {
            assert_eq!(path, "r.k_eq");
            assert!(reason.contains("unloading") && reason.contains("9.5000e6"), "{reason}");
        }
        other => panic!("expected InvalidModel, got {other:?}"),
    }
    // exactly as steep as the steepest segment is allowed, and monotone compression follows the
    // loading curve: 75 mm → 900 kN, W = 4000 + (200e3 + 900e3)/2·0.035 = 23 250 J
    let e = rubber(2e7);
    let s = walk_to(&e, &v0(), 0.075, 15);
    assert_close!(s.f, 900e3);
    assert_eq!(s.branch, branch::LOADING);
    assert_close!(s.work, 23250.0);
    let t = e.trial(&v0(), 0.075, 1.0);
    assert_close!(t.f, 900e3);
    assert_close!(t.work, 23250.0);
    // reversal at 75 mm: on the 2e7 N/m segment the neutral line coincides with the loading
    // curve: 70 mm → 900e3 − 2e7·0.005 = 800 kN
    let u = e.trial(&s, 0.07, -1.0);
    assert_close!(u.f, 800e3);
    // below 40 mm the neutral line 900e3 + 2e7 (h − 0.075) is under the loading curve
    // (at 35 mm: 100 kN < 175 kN) and meets the unloading curve where
    // 900e3 + 2e7 (h − 0.075) = 1.25e6 h → h = 600e3/1.875e7 = 0.032 m, F = 40 kN
    let u = walk_to(&e, &s, 0.032, 20);
    assert_close!(u.f, 40e3, 1e-12);
    let u = e.trial(&u, 0.02, -1.0);
    assert_close!(u.f, 25e3, 1e-12);
    assert_eq!(u.branch, branch::UNLOADING);
}

#[test]
fn rubber_solid_beyond_the_stroke() {
    let e = rubber(5e7);
    // 80.2 mm: rubber at the end of its loading curve (1 MN) plus the solid block
    // 1e9·0.0002 = 200 kN → 1.2 MN.
    // W = ∫_0^0.08 load + 1e6·0.0002 + ½·1e9·0.0002²
    //   = (4000 + (200e3 + 1e6)/2·0.04 = 28 000) + 200 + 20 = 28 220 J
    let s = walk(&e, &v0(), &[0.04, 0.079, 0.0801, 0.0802]);
    assert_close!(s.f, 1.2e6, 1e-12);
    assert_eq!(s.branch, branch::SOLID);
    assert!(s.flags & flag::SOLID != 0);
    assert_close!(s.work, 28220.0, 1e-12);
    let one = e.trial(&v0(), 0.0802, 1.0);
    assert_close!(one.work, 28220.0, 1e-12);
    // stored: the solid block gives back 200 + 20 J; the rubber from (80 mm, 1 MN) down the
    // neutral line to h2 = (3e6 − 300e3)/(5e7 − 8.75e6) = 0.065454… (F2 = 272 727.27 N), then
    // down the unloading curve: 1000 + (50e3 + F2)/2·(h2 − 0.04) + (F2 + 1e6)/2·(0.08 − h2)
    // = 14 363.636… J  → total 14 583.636… J
    assert_close!(e.stored_energy(&s), 14363.636363636364 + 220.0, 1e-12);
    // back to 80.1 mm, still solid: F = 1e6 + 1e9·0.0001 = 1.1 MN, gives back
    // 1e6·0.0001 + ½·1e9·(0.0002² − 0.0001²) = 100 + 15 = 115 J
    let u = e.trial(&s, 0.0801, -1.0);
    assert_close!(u.f, 1.1e6, 1e-12);
    assert_close!(u.work, 28105.0, 1e-12);
    // leaving the solid region starts the neutral line at the stroke: 79 mm → 1e6 − 5e7·0.001
    // = 950 kN
    let v = e.trial(&s, 0.079, -1.0);
    assert_close!(v.f, 950e3, 1e-12);
    assert_eq!(v.branch, branch::NEUTRAL);
    // W(80.2 → 79 mm) = −(220 + (1e6 + 950e3)/2·0.001) = −1195 J
    assert_close!(v.work, 28220.0 - 1195.0, 1e-12);
    // inverse in the solid region: 1.3 MN ↔ 80 mm + 0.3e6/1e9 = 80.3 mm, compliance 1e-9
    let (d, c) = e.deflection_at(&s, 1.3e6);
    assert_close!(d, 0.0803, 1e-12);
    assert_close!(c, 1e-9, 1e-12);
}

/// A turn of the motion on the neutral line, in tension or against the solid block leaves the
/// law as it was: the trial past the turn is the committed state's frozen law (the same line
/// both ways), so the turn is free. A turn on a curve leaves it for a neutral line, and a turn
/// carried past the neutral line's end shows another branch: not free.
#[test]
fn a_turn_on_a_straight_branch_of_a_rubber_is_free() {
    let e = rubber(5e7);
    let frozen = |c: &LeafState, d: f64| e.frozen_force(c, &e.prepare_frozen(c, 0.0, 0.0), d).unwrap();
    // neutral: down from the reversal at 60 mm (600 kN) to 58 mm (500 kN), then up to 58.5 mm:
    // 500e3 + 5e7·0.0005 = 525 kN, below the loading curve, which the line meets at 60 mm
    let top = walk_to(&e, &v0(), 0.06, 6);
    let down = e.trial(&top, 0.058, -1.0);
    let up = e.trial(&down, 0.0585, 1.0);
    assert_eq!((down.branch, up.branch), (branch::NEUTRAL, branch::NEUTRAL));
    assert_close!(up.f, 525e3);
    assert_close!(up.f, frozen(&down, 0.0585));
    assert!(e.free_turn(&down, &up));
    // carried past 60 mm the turn climbs the loading curve: 200e3 + 2e7·0.021 = 620 kN
    let past = e.trial(&down, 0.061, 1.0);
    assert_eq!(past.branch, branch::LOADING);
    assert_close!(past.f, 620e3);
    assert!(!e.free_turn(&down, &past));
    // solid: in to 80.2 mm (1.2 MN), back to 80.1 mm: 1e6 + 1e9·0.0001 = 1.1 MN
    let solid = walk(&e, &v0(), &[0.04, 0.079, 0.0801, 0.0802]);
    let back = e.trial(&solid, 0.0801, -1.0);
    assert_close!(back.f, 1.1e6, 1e-12);
    assert_close!(back.f, frozen(&solid, 0.0801), 1e-12);
    assert!(e.free_turn(&solid, &back));
    // tension: out to −10 mm (−10 kN), back to −5 mm: 1e6·(−0.005) = −5 kN
    let out = e.trial(&v0(), -0.01, -1.0);
    let inwards = e.trial(&out, -0.005, 1.0);
    assert_close!(inwards.f, -5e3);
    assert_close!(inwards.f, frozen(&out, -0.005));
    assert!(e.free_turn(&out, &inwards));
    // on the loading curve at 60 mm, turning back: onto the neutral line, 600e3 − 5e7·0.001
    // = 550 kN, not the curve's 580 kN
    let off = e.trial(&top, 0.059, -1.0);
    assert_eq!((top.branch, off.branch), (branch::LOADING, branch::NEUTRAL));
    assert_close!(off.f, 550e3);
    assert!(!e.free_turn(&top, &off));
    // a turn on the unloading curve (at 50 mm, 137.5 kN) climbs a neutral line:
    // 137.5e3 + 5e7·0.0005 = 162.5 kN
    let low = walk_to(&e, &top, 0.05, 10);
    let rise = e.trial(&low, 0.0505, 1.0);
    assert_eq!((low.branch, rise.branch), (branch::UNLOADING, branch::NEUTRAL));
    assert_close!(rise.f, 162.5e3);
    assert!(!e.free_turn(&low, &rise));
}

/// The guess of where a deflection threshold lies between two states: Newton's step from the
/// first (its rate) where that lands between them, else the straight line between the two.
#[test]
fn a_switch_is_guessed_from_the_rate_of_the_state_before_it() {
    // a gap closing at 200 mm: from 0 at 1 m/s, 0.5 m reached 1 s later (the motion slowing)
    let e = el(ElementKind::Gap { gap: 0.2, k: 1e6 });
    let a = LeafState { d: 0.0, rate: 1.0, ..v0() };
    let b = LeafState { d: 0.5, rate: 0.1, ..v0() };
    // Newton: 0.2 / (1 m/s · 1 s) = 0.2 of the way (the line from a to b: 0.4)
    assert_close!(e.switch_fraction(&a, &a, &b, 1.0, None).unwrap(), 0.2);
    // at 0.1 m/s Newton's step would go 2 s, beyond b: the line
    let slow = LeafState { rate: 0.1, ..a };
    assert_close!(e.switch_fraction(&slow, &slow, &b, 1.0, None).unwrap(), 0.4);
    // no crossing between them: no guess
    assert_eq!(e.switch_fraction(&a, &a, &LeafState { d: 0.1, ..b }, 1.0, None), None);
}

/// Committed states that `same_preparation` calls alike give the same constants, bit for bit:
/// along random paths of every kind of element, the next commit against the last, and the last
/// with each field changed in turn.
#[test]
fn states_alike_in_what_the_preparation_reads_give_the_same_constants() {
    let elements = [rubber(5e7), tube_flat(), tube_sloped(), bolt(Some(0.1)), body(), el(ElementKind::LinearSpring { k: 1e6 })];
    let prep = |e: &Element, c: &LeafState| format!("{:?}", e.prepare_frozen(c, 0.01, 1e-9));
    let mut rng = Lcg(7);
    let mut alike = 0;
    for e in &elements {
        let mut c = v0();
        for _ in 0..400 {
            let d = (c.d + rng.range(-0.02, 0.03)).clamp(-0.01, 0.3);
            let s = e.trial(&c, d, d - c.d);
            let mut variants = vec![s];
            for k in 0..8 {
                let mut v = c;
                match k {
                    0 => v.d += 1e-3,
                    1 => v.f += 1.0,
                    2 => v.rate = -v.rate - 1.0,
                    3 => v.p += 1e-3,
                    4 => v.max_d += 1e-3,
                    5 => v.work += 1.0,
                    6 => v.a_d += 1e-3,
                    _ => v.hs += 1e-3,
                }
                variants.push(v);
            }
            for v in &variants {
                if e.same_preparation(&c, v) {
                    alike += 1;
                    assert_eq!(prep(e, &c), prep(e, v), "{e:?}: {c:?} and {v:?}");
                }
            }
            c = s;
        }
    }
    // the check saw enough pairs called alike to mean something
    assert!(alike > 2000, "{alike} pairs alike");
}

#[test]
fn rubber_tension_spring() {
    let e = rubber(5e7);
    // −10 mm: F = 1e6·(−0.01) = −10 kN, W = ½·1e6·0.01² = 50 J, all of it stored
    let s = e.trial(&v0(), -0.01, -1.0);
    assert_close!(s.f, -10e3);
    assert_eq!(s.branch, branch::TENSION);
    assert_close!(s.work, 50.0);
    assert_close!(e.stored_energy(&s), 50.0);
    assert_close!(e.deflection_at(&s, -20e3).0, -0.02);
    // from tension into compression: back along the spring, then up the loading curve
    // (the neutral line from (0, 0) with k_eq = 5e7 is above load = 5e6·h): 20 mm → 100 kN,
    // W = 0 + 1000 J
    let t = e.trial(&s, 0.02, 1.0);
    assert_close!(t.f, 100e3);
    assert_close!(t.work, 1000.0);
}

/// Sample points 0 → d1 → 0 → d1 with every breakpoint of the law included, so that the
/// trapezoid rule over the collected points is exact.
fn loop_path(breaks_down: &[f64], breaks_up: &[f64], step: f64, d1: f64) -> Vec<f64> {
    let grid = |a: f64, b: f64, extra: &[f64]| -> Vec<f64> {
        let n = ((b - a).abs() / step).round() as usize;
        let mut v: Vec<f64> = (1..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect();
        v.extend(extra.iter().copied().filter(|&x| (x - a) * (x - b) < 0.0));
        v.sort_by(|p, q| if b > a { p.partial_cmp(q).unwrap() } else { q.partial_cmp(p).unwrap() });
        v
    };
    let mut path = grid(0.0, d1, &[0.04]);
    path.extend(grid(d1, 0.0, breaks_down));
    path.extend(grid(0.0, d1, breaks_up));
    path
}

fn trapezoid(points: &[(f64, f64)]) -> f64 {
    points.windows(2).map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0)).sum()
}

#[test]
fn rubber_closed_loop_area_equals_net_work() {
    // Load to 60 mm, unload to 0 (neutral line to h1, then the unloading curve), reload to
    // 60 mm, in small committed increments. Breakpoints: the knot 40 mm and h1 = 0.050909….
    // Net work of the first closed cycle = ∫ load − ∫ lower path = 12000 − 60000/11
    // = 72000/11 = 6545.4545… J.
    let e = rubber(5e7);
    let h1 = 2.1e6 / 4.125e7;
    let path = loop_path(&[h1, 0.04], &[0.04], 1.3e-4, 0.06);
    let mut s = v0();
    let mut pts = vec![(0.0, 0.0)];
    let mut w_at_return = None;
    let mut pts_at_return = 0;
    for (i, &d) in path.iter().enumerate() {
        s = e.trial(&s, d, d - s.d);
        pts.push((s.d, s.f));
        if d == 0.0 && i > 0 && w_at_return.is_none() {
            w_at_return = Some(s.work);
            pts_at_return = pts.len();
        }
    }
    let w0 = w_at_return.expect("path returns to 0");
    // back at the start point with zero force: the net work is the loop area
    assert_eq!(pts[pts_at_return - 1], (0.0, 0.0));
    let area = trapezoid(&pts[..pts_at_return]);
    assert_close!(area, w0, 1e-9);
    assert_close!(w0, 72000.0 / 11.0, 1e-9);
    assert!(e.stored_energy(&e.trial(&v0(), 0.0, 0.0)) == 0.0);
    // reloading from (0, 0) climbs the loading curve again: same state at 60 mm, work one
    // more loop area
    assert_close!(s.f, 600e3, 1e-12);
    assert_close!(s.work, w0 + 12000.0, 1e-9);
    assert_close!(trapezoid(&pts), s.work, 1e-9);
}

#[test]
fn rubber_loop_along_the_curves_with_stiff_neutral_line() {
    // With a very stiff neutral line the loop goes along the two curves: its area is the area
    // between them, ∫_0^0.06 (load − unload) = 12000 − (1000 + (50e3 + 225e3)/2·0.02 = 3750)
    // = 8250 J, less the thin triangle cut off by the neutral line from (60 mm, 600 kN) down to
    // the unloading curve: ½·(600e3 − 225e3)·Δh with Δh = 375e3/(k_eq − 8.75e6).
    for &k_eq in &[1e9, 1e12] {
        let e = rubber(k_eq);
        let dh = 375e3 / (k_eq - 8.75e6);
        let h1 = 0.06 - dh;
        let path = loop_path(&[h1, 0.04], &[], 1e-4, 0.06);
        let n_up = path.iter().position(|&d| d == 0.06).unwrap();
        let n_down = n_up + path[n_up..].iter().position(|&d| d == 0.0).unwrap();
        let mut s = v0();
        let mut pts = vec![(0.0, 0.0)];
        for &d in &path[..=n_down] {
            s = e.trial(&s, d, d - s.d);
            pts.push((s.d, s.f));
        }
        let expected = 8250.0 - 0.5 * 375e3 * dh;
        assert_close!(s.work, expected, 1e-9);
        assert_close!(trapezoid(&pts), s.work, 1e-9);
        assert_close!(s.work, 8250.0, 1e-2 / k_eq * 1e9);
    }
}

#[test]
fn rubber_path_subdivision_does_not_change_the_state() {
    // Monotone motion from a committed state: one trial, or many committed increments, end in
    // the same force and work (the neutral-line anchor does not move while the direction holds).
    for &k_eq in &[2e7, 5e7, 1e12] {
        let e = rubber(k_eq);
        let top = walk_to(&e, &v0(), 0.07, 3);
        for &(from, to) in &[(0.07, 0.0), (0.07, 0.045), (0.07, -0.01)] {
            let c = walk_to(&e, &v0(), from, 3);
            let one = e.trial(&c, to, -1.0);
            let many = walk_to(&e, &c, to, 97);
            assert_close!(many.f, one.f, 1e-10, 1e-6);
            assert_close!(many.work, one.work, 1e-10, 1e-6);
        }
        for &mid in &[0.0, 0.01, 0.03, 0.05] {
            let c = walk_to(&e, &top, mid, 11);
            for &to in &[0.055, 0.079, 0.0805] {
                let one = e.trial(&c, to, 1.0);
                let many = walk_to(&e, &c, to, 89);
                assert_close!(many.f, one.f, 1e-10, 1e-6);
                assert_close!(many.work, one.work, 1e-10, 1e-6);
                assert_eq!(many.branch, one.branch);
            }
        }
    }
}

#[test]
fn rubber_dissipation_never_decreases_and_force_stays_between_the_curves() {
    // Random committed history: hysteresis only dissipates (work − stored never decreases,
    // up to round-off) and the rubber force stays between the unloading and loading curves.
    for &k_eq in &[2e7, 5e7, 1e12] {
        let e = rubber(k_eq);
        let mut rng = Lcg(12345);
        let mut s = v0();
        let mut diss_prev = 0.0;
        let mut prev = s;
        for _ in 0..3000 {
            let d = (s.d + rng.range(-0.006, 0.0065)).clamp(-0.005, 0.0803);
            s = e.trial(&s, d, d - s.d);
            if (0.0..=0.08).contains(&s.d) {
                assert!(s.f <= load_curve(s.d) * (1.0 + 1e-12) + 1e-6, "above loading at {}: {}", s.d, s.f);
                assert!(s.f >= unload_curve(s.d) * (1.0 - 1e-12) - 1e-6, "below unloading at {}: {}", s.d, s.f);
            }
            let diss = s.work - e.stored_energy(&s);
            assert!(diss >= diss_prev - 1e-7 * s.work.abs().max(1.0), "k_eq {k_eq}: dissipation fell from {diss_prev} to {diss} at {s:?}, prev {prev:?}");
            prev = s;
            diss_prev = diss;
        }
    }
}

#[test]
fn rubber_work_and_stored_energy_shortcuts_equal_the_path_integral() {
    // The trapezoid of a step along one line of the committed path and the closed form of the
    // way down give what the general path integral gives, on a random history.
    for &k_eq in &[2e7, 5e7, 1e12] {
        let e = rubber(k_eq);
        let Element::Rubber(r) = &e else { unreachable!() };
        let mut rng = Lcg(777);
        let mut s = v0();
        for _ in 0..3000 {
            let d = (s.d + rng.range(-0.004, 0.0045)).clamp(0.0, 0.08);
            let t = e.trial(&s, d, d - s.d);
            let (hc, _) = r.hys_committed(&s);
            let path = r.path_from(&s, t.dir, t.a_d, t.a_f);
            let general = s.work + r.path_integral(&path, hc, d.clamp(0.0, r.stroke));
            assert_close!(t.work, general, 1e-12, 1e-6);
            let h = t.d.clamp(0.0, r.stroke);
            let down = r.path(-1, h, t.f);
            assert_close!(e.stored_energy(&t), r.path_integral(&down, 0.0, h).max(0.0), 1e-12, 1e-6);
            s = t;
        }
    }
}

// ------------------------------------------------------------------------------ hydraulic buffer

#[test]
fn hydraulic_force_map_is_bilinear() {
    let e = hydraulic(Extrapolation::Quadratic);
    assert!(e.is_rate());
    assert_eq!(e.capacity(), Some(0.1));
    // at 50 mm: static 75 kN, 1 m/s 200 kN, 2 m/s 350 kN
    assert_close!(e.rate_force(0.05, 0.0), 75e3);
    assert_close!(e.rate_force(0.05, 1.0), 200e3);
    // 1.5 m/s: halfway between 200 and 350 kN = 275 kN
    assert_close!(e.rate_force(0.05, 1.5), 275e3);
    // 25 mm, 0.5 m/s: static 62.5 kN, 1 m/s 175 kN → 118.75 kN
    assert_close!(e.rate_force(0.025, 0.5), 118.75e3);
    // and back
    assert_close!(e.velocity_for_force(0.05, 275e3), 1.5);
    assert_close!(e.velocity_for_force(0.025, 118.75e3), 0.5);
    // the stroke is clamped to the table: beyond 100 mm the 100 mm column is used
    assert_close!(e.rate_force(0.2, 1.0), 250e3);
    // stored energy: the static row (gas spring): ∫_0^0.1 = (50e3 + 100e3)/2·0.1 = 7500 J
    let s = LeafState { d: 0.1, ..Default::default() };
    assert_close!(e.stored_energy(&s), 7500.0);
    let s = LeafState { d: 0.05, ..Default::default() };
    assert_close!(e.stored_energy(&s), (50e3 + 75e3) / 2.0 * 0.05);
}

#[test]
fn hydraulic_breakaway_return_and_end_stop() {
    let e = hydraulic(Extrapolation::Quadratic);
    // breakaway: below the static force F(0, 0) = 50 kN nothing moves at s = 0 …
    assert_eq!(e.velocity_for_force(0.0, 0.0), 0.0);
    assert_eq!(e.velocity_for_force(0.0, 49.9e3), 0.0);
    assert_eq!(e.velocity_for_force(0.0, 50e3), 0.0);
    // … above it it strokes: 60 kN at s = 0 lies between 50 kN (0 m/s) and 150 kN (1 m/s)
    assert_close!(e.velocity_for_force(0.0, 60e3), 0.1);
    assert_eq!(e.rate_branch(0.0, 0.0), (branch::AT_REST, 0));
    assert_eq!(e.rate_branch(0.0, 0.1), (branch::STROKING, 0));
    // return below the static force with the return damping: at 50 mm (static 75 kN) a force
    // of 25 kN gives v = (25e3 − 75e3)/1e5 = −0.5 m/s, and F(0.05, −0.5) = 25 kN
    assert_close!(e.velocity_for_force(0.05, 25e3), -0.5);
    assert_close!(e.rate_force(0.05, -0.5), 25e3);
    assert_eq!(e.rate_branch(0.05, -0.5), (branch::RETURNING, 0));
    // tension at s = 0 cannot pull it out further
    assert_eq!(e.velocity_for_force(0.0, -1e5), 0.0);
    // solid at the end of the stroke: compressive motion stops …
    assert_eq!(e.velocity_for_force(0.1, 300e3), 0.0);
    assert_eq!(e.velocity_for_force(0.15, 1e9), 0.0);
    assert_eq!(e.rate_branch(0.1, 0.0), (branch::SOLID, flag::SOLID));
    // … but it returns when the force drops below the static force 100 kN: v = −0.5 m/s
    assert_close!(e.velocity_for_force(0.1, 50e3), -0.5);
}

/// Hydraulic buffer with a kink in stroke: stroke 0, 50, 100 mm; velocity 0, 1, 2 m/s;
/// F(·, 0) = 50, 60, 100 kN, F(·, 1) = 150, 170, 250 kN, F(·, 2) = 250, 280, 450 kN: the 50 mm
/// knot bends the map by up to 82 % (slopes 0.6 and 3.4 MN/m at 2 m/s), the 1 m/s knot by up
/// to 25 % (at 100 mm). Return damping 1e5 N·s/m.
fn hydraulic_kinked() -> Element {
    el(ElementKind::HydraulicBuffer {
        stroke: vec![0.0, 0.05, 0.1],
        velocity: vec![0.0, 1.0, 2.0],
        force: vec![vec![50e3, 60e3, 100e3], vec![150e3, 170e3, 250e3], vec![250e3, 280e3, 450e3]],
        return_damping: 1e5,
        extrapolation: Extrapolation::Quadratic,
    })
}

/// A moving hydraulic buffer's frozen law keeps to the piece of its map (between kinks) that
/// holds its committed state and to its direction: the ordinary law inside, where the regime
/// lasts, and the piece's cells continued beyond it (no knot, no end stop).
#[test]
fn hydraulic_frozen_law_continues_the_piece_of_its_map() {
    let e = hydraulic_kinked();
    let state = |d: f64, rate: f64| {
        let (branch, flags) = e.rate_branch(d, rate);
        LeafState { d, rate, branch, flags, ..Default::default() }
    };
    // stroking at 20 mm, 0.5 m/s; with kinks of 5 %: the piece is strokes 0–50 mm, 0–1 m/s
    let c = state(0.02, 0.5);
    assert_eq!(c.branch, branch::STROKING);
    let k_c = e.prepare_frozen(&c, 0.05, 0.0);
    assert!(Element::can_freeze(&k_c));
    // inside the piece, the ordinary law, and the regime holds exactly where it does not
    // change (checked against the regime of the ordinary state)
    for s in [0.0, 0.01, 0.03, 0.049, 0.051, 0.07] {
        for f in [40e3, 52e3, 80e3, 120e3, 160e3, 175e3, 200e3] {
            let v = e.velocity_for_force(s, f);
            let frozen = e.frozen_velocity(&c, &k_c, s, f).unwrap();
            let same_regime = !e.regime_differs(&c, &state(s, v), Some(0.05));
            let holds = Element::frozen_rate_holds(&k_c, s, frozen);
            assert_eq!(holds, same_regime, "s {s} f {f}: v {v}, frozen {frozen}");
            if holds {
                assert_close!(frozen, v, 1e-14, 1e-15, "s {s} f {f}");
                assert_close!(e.frozen_rate_force(&c, &k_c, s, v).unwrap(), e.rate_force(s, v), 1e-14, 1e-9, "s {s} f {f}");
            }
            // the frozen force law is the frozen rate's inverse, in the regime and beyond it
            assert_close!(e.frozen_rate_force(&c, &k_c, s, frozen).unwrap(), f, 1e-12, 1e-6, "s {s} f {f}");
        }
    }
    // beyond the stroke kink the first cell goes on: at 70 mm F0 = 50 + 0.2·70 = 64 kN,
    // F1 = 150 + 0.4·70 = 178 kN, so 121 kN is v = (121 − 64)/(178 − 64) = 0.5 m/s (the ordinary
    // law, on the cell 50–100 mm: F0 = 76, F1 = 202 kN, gives 45/126 m/s)
    assert_close!(e.frozen_velocity(&c, &k_c, 0.07, 121e3).unwrap(), 0.5);
    assert_close!(e.velocity_for_force(0.07, 121e3), 45.0 / 126.0);
    // beyond the velocity kink the first row's cell goes on: at 20 mm F0 = 54, F1 = 158 kN,
    // so 262 kN is v = 2 m/s, and out of the regime (the ordinary law gives 2 m/s as well there,
    // where the map does not bend)
    assert_close!(e.frozen_velocity(&c, &k_c, 0.02, 262e3).unwrap(), 2.0);
    assert!(!Element::frozen_rate_holds(&k_c, 0.02, 2.0));
    // below the static force it keeps stroking (negative rates: the cell continued), where the
    // ordinary law returns: 44 kN at 20 mm is v = (44 − 54)/(158 − 54)
    assert_close!(e.frozen_velocity(&c, &k_c, 0.02, 44e3).unwrap(), -10.0 / 104.0);
    assert_close!(e.velocity_for_force(0.02, 44e3), (44e3 - 54e3) / 1e5);
    // past the end stop (and before 0) it goes on too, where the ordinary law stops
    assert!(e.frozen_velocity(&c, &k_c, 0.12, 300e3).unwrap() > 0.0);
    assert_eq!(e.velocity_for_force(0.12, 300e3), 0.0);
    // outside the tabulated strokes the ordinary law holds the end columns (the regime does
    // not change there): the frozen law, which does not, is left
    assert!(!Element::frozen_rate_holds(&k_c, 0.12, 1.0) && !Element::frozen_rate_holds(&k_c, -0.01, 0.5));

    // returning at 70 mm, −0.2 m/s: F0 continued along its cell 50–100 mm (slope 0.8 MN/m)
    let r = state(0.07, -0.2);
    assert_eq!(r.branch, branch::RETURNING);
    let k_r = e.prepare_frozen(&r, 0.05, 0.0);
    for (s, f) in [(0.07, 40e3), (0.06, 20e3), (0.09, 90e3)] {
        let v = e.velocity_for_force(s, f);
        assert_close!(e.frozen_velocity(&r, &k_r, s, f).unwrap(), v, 1e-14, 1e-15, "s {s} f {f}");
        assert!(Element::frozen_rate_holds(&k_r, s, v));
        assert_close!(e.frozen_rate_force(&r, &k_r, s, v).unwrap(), f, 1e-12, 1e-6, "s {s} f {f}");
    }
    // at 40 mm (past the kink) F0 = 60 − 0.8·10 = 52 kN: v = (22 − 52)/1e5 = −0.3 m/s; the
    // ordinary law's F0 there is 58 kN
    assert_close!(e.frozen_velocity(&r, &k_r, 0.04, 22e3).unwrap(), -0.3);
    assert!(!Element::frozen_rate_holds(&k_r, 0.04, -0.3));
    // turning to stroke, or slowing to a creep, ends the regime
    assert!(!Element::frozen_rate_holds(&k_r, 0.07, 0.1) && !Element::frozen_rate_holds(&k_r, 0.07, -0.5e-4));
    // at rest, creeping, or beyond the tabulated velocities: no frozen law (the ordinary one
    // serves)
    for c in [state(0.0, 0.0), state(0.02, 0.5e-4), state(0.02, -0.5e-4), state(0.02, 2.5)] {
        let k = e.prepare_frozen(&c, 0.05, 0.0);
        assert!(!Element::can_freeze(&k) && e.frozen_velocity(&c, &k, 0.02, 100e3).is_none() && e.frozen_rate_force(&c, &k, 0.02, 0.5).is_none(), "{c:?}");
    }
    // a threshold above both bends: the whole map is one piece
    let whole = e.prepare_frozen(&c, 0.9, 0.0);
    assert_close!(e.frozen_velocity(&c, &whole, 0.07, 121e3).unwrap(), e.velocity_for_force(0.07, 121e3), 1e-14, 1e-15);
    assert!(Element::frozen_rate_holds(&whole, 0.07, 1.5));
}

#[test]
fn hydraulic_extrapolation_beyond_the_last_velocity() {
    // at 50 mm: F0 = 75 kN, F(1) = 200 kN, F(2) = 350 kN
    // quadratic: F(3) = 75e3 + (350e3 − 75e3)·(3/2)² = 75e3 + 618.75e3 = 693.75 kN
    let q = hydraulic(Extrapolation::Quadratic);
    assert_close!(q.rate_force(0.05, 3.0), 693.75e3);
    assert_close!(q.velocity_for_force(0.05, 693.75e3), 3.0);
    // continuous at the last column
    assert_close!(q.rate_force(0.05, 2.0 + 1e-12), 350e3, 1e-9);
    // linear: F(3) = 350e3 + (350e3 − 200e3)/1·1 = 500 kN
    let l = hydraulic(Extrapolation::Linear);
    assert_close!(l.rate_force(0.05, 3.0), 500e3);
    assert_close!(l.velocity_for_force(0.05, 500e3), 3.0);
    // clamp: F(3) = F(2) = 350 kN; a larger force cannot be reached (unbounded rate)
    let c = hydraulic(Extrapolation::Clamp);
    assert_close!(c.rate_force(0.05, 3.0), 350e3);
    assert_close!(c.velocity_for_force(0.05, 350e3), 2.0);
    assert_eq!(c.velocity_for_force(0.05, 400e3), f64::INFINITY);
    // the default in scenario files is quadratic
    let kind: ElementKind = serde_json::from_str(
        r#"{"kind":"hydraulic_buffer","stroke":[0,0.1],"velocity":[0,1],"force":[[1,2],[3,4]],"return_damping":1}"#,
    )
    .unwrap();
    match kind {
        ElementKind::HydraulicBuffer { extrapolation, .. } => assert_eq!(extrapolation, Extrapolation::Quadratic),
        _ => unreachable!(),
    }
}

// ------------------------------------------------------------------------------ linear dampers

#[test]
fn dampers_hand_values() {
    let l = el(ElementKind::LinearDamper { c: 2e5 });
    assert_close!(l.rate_force(0.0, 0.5), 1e5);
    assert_close!(l.velocity_for_force(0.0, -1e5), -0.5);
    let q = el(ElementKind::QuadraticDamper { c: 4e5 });
    // F = c v |v|: −0.5 m/s → −1e5 N
    assert_close!(q.rate_force(0.0, -0.5), -1e5);
    assert_close!(q.velocity_for_force(0.0, -1e5), -0.5);
    assert_close!(q.velocity_for_force(0.0, 4e5), 1.0);
    let s = LeafState { d: 0.1, f: 1e5, ..Default::default() };
    assert_eq!(l.stored_energy(&s), 0.0);
    assert_eq!(q.stored_energy(&s), 0.0);
}

// ------------------------------------------------------------------------------ deformation tube

#[test]
fn tube_elastic_trigger_plateau_flat() {
    let e = tube_flat();
    assert_eq!(e.capacity(), Some(0.2));
    // elastic until the trigger: 5 mm → 500 kN; 10 mm → exactly the trigger, still elastic
    let s = e.trial(&v0(), 0.005, 1.0);
    assert_close!(s.f, 5e5);
    assert_eq!(s.branch, branch::ELASTIC);
    let s = e.trial(&v0(), 0.01, 1.0);
    assert_close!(s.f, 1e6);
    assert_eq!(s.flags & flag::TRIGGERED, 0);
    // past the trigger it drops onto the plateau: 20 mm → k (0.02 − p) = 800 kN → p = 12 mm.
    // Path: elastic to 10 mm (½·1e6²/1e8 = 5000 J), snap at 10 mm to p_j = 2 mm, plastic at
    // 800 kN from 2 to 12 mm (8000 J): W = 13 000 J. Stored ½·(8e5)²/1e8 = 3200 J.
    let t = e.trial(&s, 0.02, 1.0);
    assert_close!(t.f, 8e5);
    assert_close!(t.p, 0.012);
    assert_eq!(t.branch, branch::PLASTIC);
    assert!(t.flags & flag::TRIGGERED != 0);
    assert_close!(t.work, 13000.0);
    assert_close!(e.stored_energy(&t), 3200.0);
    // dissipated 9800 J = plateau·p (9600 J) + the snap ½(T² − Y²)/k − Y·p_j = 1800 − 1600 = 200 J
    assert_close!(t.work - e.stored_energy(&t), 8e5 * 0.012 + 200.0);
    // the same from the virgin state in one trial, and in many small ones
    let one = e.trial(&v0(), 0.02, 1.0);
    assert_close!(one.work, 13000.0);
    let many = walk_to(&e, &v0(), 0.02, 50);
    assert_close!(many.work, 13000.0, 1e-12);
    assert_close!(many.p, 0.012, 1e-12);
}

#[test]
fn tube_sloped_plateau_snap_energy_is_exact() {
    // Trigger 1 MN at d_t = 10 mm; plateau Y(p) = 6e5 + 2e6 p. At d_t the state snaps to the
    // first p with k (d_t − p) = Y(p): 1e6 − 1e8 p = 6e5 + 2e6 p → p_j = 4e5/1.02e8
    // = 3.9216 mm, F_j = 607 843.14 N.
    // At 20 mm: 2e6 − 1e8 p = 6e5 + 2e6 p → p = 1.4e6/1.02e8 = 13.725 mm, F = 627 450.98 N.
    // W = ½·1e12/1e8 + ∫_{p_j}^{p} Y dp + ½(F² − F_j²)/1e8 = 11 176.470588… J (= 190000/17)
    let e = tube_sloped();
    let p = 1.4e6 / 1.02e8;
    let f = 6e5 + 2e6 * p;
    let pj = 4e5 / 1.02e8;
    let fj = 6e5 + 2e6 * pj;
    let t = e.trial(&v0(), 0.02, 1.0);
    assert_close!(t.p, p, 1e-12);
    assert_close!(t.f, f, 1e-12);
    assert_close!(t.work, 190000.0 / 17.0, 1e-12);
    let snap = 0.5 * (1e12 - fj * fj) / 1e8 - sloped_plateau_integral(pj); // 784.31 J
    assert_close!(snap, 784.3137254901962, 1e-12);
    assert_close!(t.work - e.stored_energy(&t), sloped_plateau_integral(p) + snap, 1e-12);
    let many = walk_to(&e, &v0(), 0.02, 64);
    assert_close!(many.work, t.work, 1e-12);
    assert_close!(many.p, t.p, 1e-12);
}

#[test]
fn tube_unloads_elastically_and_keeps_its_plastic_stroke() {
    let e = tube_flat();
    let t = walk_to(&e, &v0(), 0.02, 10); // p = 12 mm, F = 800 kN, W = 13 000 J
    // unload to 15 mm: F = 1e8·0.003 = 300 kN, p stays; gives back ½(8e5² − 3e5²)/1e8 = 2750 J
    let u = e.trial(&t, 0.015, -1.0);
    assert_close!(u.f, 3e5);
    assert_close!(u.p, 0.012);
    assert_close!(u.work, 13000.0 - 2750.0);
    assert_eq!(u.branch, branch::ELASTIC);
    // it carries tension elastically: 10 mm → −200 kN
    let v = e.trial(&u, 0.010, -1.0);
    assert_close!(v.f, -2e5);
    // reload to 20 mm: back on the plateau without a new trigger peak, p unchanged
    let r = e.trial(&v, 0.02, 1.0);
    assert_close!(r.f, 8e5);
    assert_close!(r.p, 0.012);
    assert_close!(r.work, 13000.0);
    // and further: 30 mm → p = 22 mm, ΔW = 8e5·0.01 = 8000 J
    let r = e.trial(&r, 0.03, 1.0);
    assert_close!(r.p, 0.022);
    assert_close!(r.work, 21000.0);
    // inverse from the triggered state: below the plateau elastic (p + f/k), at/above the flat
    // plateau the tube strokes to its end: 900 kN ↔ 0.2 + 0.009
    assert_close!(e.deflection_at(&r, 5e5).0, 0.022 + 0.005);
    assert_close!(e.deflection_at(&r, 9e5).0, 0.209);
}

#[test]
fn tube_goes_solid_at_the_end_of_its_stroke_with_the_limit_flag() {
    let e = tube_flat();
    let t = walk_to(&e, &v0(), 0.02, 10);
    // to 250 mm: the plastic stroke is used up at p = 200 mm; beyond, elastic with k:
    // F = 1e8·(0.25 − 0.2) = 5 MN; ΔW = ½(5e6² − 8e5²)/1e8 + 8e5·0.188 = 121 800 + 150 400
    let s = e.trial(&t, 0.25, 1.0);
    assert_close!(s.p, 0.2);
    assert_close!(s.f, 5e6);
    assert!(s.flags & flag::LIMIT != 0);
    assert_eq!(s.branch, branch::SOLID);
    assert_close!(s.work, 13000.0 + 121800.0 + 150400.0);
    // the limit is sticky: unload and reload stay elastic about p = 200 mm
    let u = e.trial(&s, 0.1, -1.0);
    assert_close!(u.f, -1e7);
    assert!(u.flags & flag::LIMIT != 0);
    let r = e.trial(&u, 0.26, 1.0);
    assert_close!(r.f, 6e6);
    assert_close!(r.p, 0.2);
    assert_close!(e.deflection_at(&r, 7e6).0, 0.27);
    // energy: everything dissipated is plateau work plus the snap
    assert_close!(r.work - e.stored_energy(&r), 8e5 * 0.2 + 200.0, 1e-12);
}

#[test]
fn tube_overshoot_larger_than_the_stroke_can_relieve() {
    // k = 1e8, trigger 1 MN (d_t = 10 mm), plateau 800 kN over only 1 mm. At d_t the elastic line
    // k (0.01 − p) stays above 800 kN up to p = 2 mm, beyond the stroke: the tube snaps straight
    // to its end, p_j = 1 mm, F_j = 1e6 − 1e8·0.001 = 900 kN, and is solid from there.
    let e = el(ElementKind::DeformationTube { k: 1e8, trigger_force: 1e6, plateau_stroke: vec![0.0, 0.001], plateau_force: vec![8e5, 8e5] });
    // 10.5 mm: F = 1e8·(0.0105 − 0.001) = 950 kN, LIMIT.
    // W = ½·1e12/1e8 (5000) + ½(9.5e5² − 9e5²)/1e8 (462.5) = 5462.5 J; stored ½·9.5e5²/1e8
    // = 4512.5 J; dissipated 950 J = plateau 800 kN·1 mm (800 J) + snap ½(1e12 − 8.1e11)/1e8
    // − 800 = 150 J
    let s = e.trial(&v0(), 0.0105, 1.0);
    assert_close!(s.p, 0.001);
    assert_close!(s.f, 9.5e5);
    assert!(s.flags & flag::LIMIT != 0 && s.flags & flag::TRIGGERED != 0);
    assert_close!(s.work, 5462.5);
    assert_close!(e.stored_energy(&s), 4512.5);
    let many = walk_to(&e, &v0(), 0.0105, 21);
    assert_close!(many.work, 5462.5, 1e-12);
}

#[test]
fn tube_plastic_stroke_never_decreases_random_history() {
    for e in [tube_flat(), tube_sloped()] {
        let mut rng = Lcg(2024);
        let mut s = v0();
        let mut p_prev = 0.0;
        for _ in 0..4000 {
            let d = (s.d + rng.range(-0.004, 0.0045)).clamp(-0.02, 0.23);
            let t = e.trial(&s, d, d - s.d);
            assert!(t.p >= p_prev, "plastic stroke fell from {p_prev} to {}", t.p);
            assert!(t.p <= 0.2);
            // force never above the trigger or the plateau unless solid
            if t.flags & flag::LIMIT == 0 {
                let y = if t.flags & flag::TRIGGERED != 0 { e_plateau(&e, t.p) } else { 1e6 };
                assert!(t.f <= y * (1.0 + 1e-12), "force {} above yield {y}", t.f);
            }
            p_prev = t.p;
            s = t;
        }
        assert!(s.flags & flag::TRIGGERED != 0);
        // energy: work − stored = ∫_0^p Y dp + snap
        let snap = match &e {
            Element::Tube { plateau, .. } if plateau.ys()[0] == 8e5 => 200.0,
            _ => 784.3137254901962,
        };
        let plastic = match &e {
            Element::Tube { plateau, .. } => plateau.integral(0.0, s.p),
            _ => unreachable!(),
        };
        assert_close!(s.work - e.stored_energy(&s), plastic + snap, 1e-9);
    }
}

fn e_plateau(e: &Element, p: f64) -> f64 {
    match e {
        Element::Tube { plateau, .. } => plateau.eval(p),
        _ => unreachable!(),
    }
}

#[test]
fn sloped_plateau_helpers_match_the_table() {
    let e = tube_sloped();
    if let Element::Tube { plateau, .. } = &e {
        for &p in &[0.0, 0.03, 0.1, 0.15] {
            assert_close!(plateau.eval(p), sloped_plateau(p));
            assert_close!(plateau.integral(0.0, p), sloped_plateau_integral(p));
        }
    }
}

// ------------------------------------------------------------------------------ shear bolt

#[test]
fn shear_bolt_breaks_then_travels_free_then_stops() {
    let e = bolt(Some(0.1));
    // elastic: 4 mm → 400 kN, W = ½·1e8·0.004² = 800 J
    let s = e.trial(&v0(), 0.004, 1.0);
    assert_close!(s.f, 4e5);
    assert_close!(s.work, 800.0);
    assert_eq!(s.flags & flag::BROKEN, 0);
    assert_close!(e.stored_energy(&s), 800.0);
    // past 5 mm (500 kN) it breaks: 6 mm → no force; the work done up to fracture is
    // ½·fs²/k = ½·(5e5)²/1e8 = 1250 J and it is all dissipated
    let b = e.trial(&s, 0.006, 1.0);
    assert!(b.flags & flag::BROKEN != 0);
    assert_eq!(b.f, 0.0);
    assert_close!(b.p, 0.005);
    assert_eq!(b.branch, branch::FREE);
    assert_close!(b.work, 1250.0);
    assert_eq!(e.stored_energy(&b), 0.0);
    let one = e.trial(&v0(), 0.006, 1.0);
    assert_close!(one.work, 1250.0);
    // free travel of 100 mm: nothing up to 105 mm, nothing in tension either
    assert_eq!(e.trial(&b, 0.105, 1.0).f, 0.0);
    assert_eq!(e.trial(&b, -0.05, -1.0).f, 0.0);
    // end stop: 106 mm → 1e9·0.001 = 1 MN, W = 1250 + ½·1e9·0.001² = 1750 J
    let c = e.trial(&b, 0.106, 1.0);
    assert_close!(c.f, 1e6);
    assert_eq!(c.branch, branch::CLOSED);
    assert_close!(c.work, 1750.0);
    assert_close!(e.stored_energy(&c), 500.0);
    // directly from intact to the end stop in one trial
    let d = e.trial(&s, 0.106, 1.0);
    assert_close!(d.f, 1e6);
    assert_close!(d.work, 1750.0);
    // inverse: intact below the shear force, end stop above
    assert_close!(e.deflection_at(&s, 3e5).0, 0.003);
    assert_close!(e.deflection_at(&s, 1e6).0, 0.106);
    assert_close!(e.deflection_at(&c, 2e6).0, 0.107);
    assert_close!(e.deflection_at(&c, 0.0).0, 0.105);
    assert_eq!(e.deflection_at(&c, 0.0).1, f64::INFINITY);
    // unlimited free travel: never carries again
    let u = bolt(None);
    let b = e.trial(&v0(), 0.006, 1.0);
    let b2 = u.trial(&v0(), 0.006, 1.0);
    assert_eq!(b2.f, 0.0);
    assert_close!(b2.work, b.work);
    assert_eq!(u.trial(&b2, 10.0, 1.0).f, 0.0);
    assert_eq!(u.deflection_at(&b2, 1.0).0, BIG);
}

// ------------------------------------------------------------------------------ car body

#[test]
fn car_body_collapse_unload_plastic_set() {
    let e = body();
    // first segment elastic: 5 mm → 500 kN, W = 1250 J, no plastic set
    let s = e.trial(&v0(), 0.005, 1.0);
    assert_close!(s.f, 5e5);
    assert_close!(s.work, 1250.0);
    assert_eq!(s.branch, branch::ELASTIC);
    assert_close!(s.p, 0.0);
    // collapse to 55 mm: F = 1e6 + (2e5/0.09)·0.045 = 1.1 MN; plastic set
    // p = 0.055 − 1.1e6/1e8 = 0.044; W = ½·1e6·0.01 + (1e6 + 1.1e6)/2·0.045 = 5000 + 47 250
    let c = walk_to(&e, &s, 0.055, 9);
    assert_close!(c.f, 1.1e6, 1e-12);
    assert_close!(c.p, 0.044, 1e-12);
    assert_close!(c.work, 52250.0, 1e-12);
    assert_eq!(c.branch, branch::PLASTIC);
    assert_close!(e.stored_energy(&c), 0.5 * 1.1e6 * 1.1e6 / 1e8, 1e-12); // 6050 J
    // unloading with the first-segment stiffness: 50 mm → 1e8·(0.05 − 0.044) = 600 kN
    let u = e.trial(&c, 0.05, -1.0);
    assert_close!(u.f, 6e5, 1e-9);
    assert_eq!(u.branch, branch::ELASTIC);
    // fully unloaded at the plastic set: what stays is the plastic energy
    // 52 250 − 6050 = 46 200 J
    let z = e.trial(&c, 0.044, -1.0);
    assert_close!(z.f, 0.0, 0.0, 1e-6);
    assert_close!(z.work, 46200.0, 1e-12);
    assert_close!(z.work - e.stored_energy(&z), 46200.0, 1e-12);
    // tension elastically: 40 mm → −400 kN
    let t = e.trial(&z, 0.04, -1.0);
    assert_close!(t.f, -4e5, 1e-9);
    // reloading: elastic up to the curve at 55 mm, then along it: 64 mm → 1.12 MN,
    // ΔW from 40 mm = −(½·4e5²/1e8 = 800) + 6050 + (1.1e6 + 1.12e6)/2·0.009 = 5250 + 9990
    let r = e.trial(&t, 0.064, 1.0);
    assert_close!(r.f, 1.12e6, 1e-12);
    assert_close!(r.p, 0.064 - 0.0112, 1e-12);
    assert_close!(r.work - t.work, 5250.0 + 9990.0, 1e-12);
    // inverse: below the peak force elastic about the set, above it on the curve
    assert_close!(e.deflection_at(&c, 5e5).0, 0.049, 1e-12);
    assert_close!(e.deflection_at(&c, 1.12e6).0, 0.064, 1e-12);
    assert_close!(e.deflection_at(&c, 1.12e6).1, 0.09 / 2e5, 1e-12);
}

// ------------------------------------------------------------------------------ contract

/// All static elements of the fixtures, with a deflection range that exercises them.
fn static_elements() -> Vec<(&'static str, Element, f64, f64)> {
    vec![
        ("spring", el(ElementKind::LinearSpring { k: 2e6 }), -0.05, 0.05),
        ("gap", el(ElementKind::Gap { gap: 0.01, k: 1e6 }), -0.02, 0.06),
        ("crush", el(ElementKind::Crush { force: 1e5, k: 1e8 }), -0.01, 0.05),
        ("rubber", rubber(5e7), -0.005, 0.081),
        ("rubber_keq_at_limit", rubber(2e7), -0.005, 0.081),
        ("rubber_stiff", rubber(1e12), -0.005, 0.081),
        (
            // flat upper unloading segment (a plateau of the inverse when extending)
            "rubber_flat_unload",
            el(ElementKind::RubberBuffer {
                deflection: vec![0.0, 0.04, 0.08],
                loading: vec![0.0, 200e3, 1000e3],
                unloading: vec![0.0, 50e3, 50e3],
                k_eq: 5e7,
                k_solid: 1e9,
                k_tension: 1e6,
            }),
            -0.005,
            0.081,
        ),
        ("tube", tube_flat(), -0.01, 0.22),
        ("tube_sloped", tube_sloped(), -0.01, 0.22),
        ("bolt", bolt(Some(0.02)), -0.01, 0.04),
        ("body", body(), -0.01, 0.12),
    ]
}

/// A list of committed states along a random history.
fn committed_states(e: &Element, lo: f64, hi: f64, seed: u64, n: usize) -> Vec<LeafState> {
    let mut rng = Lcg(seed);
    let mut s = v0();
    let mut out = vec![s];
    let span = hi - lo;
    for _ in 0..n {
        let d = (s.d + rng.range(-0.15 * span, 0.17 * span)).clamp(lo, hi);
        s = e.trial(&s, d, d - s.d);
        out.push(s);
    }
    out
}

#[test]
fn forward_inverse_consistency() {
    for (name, e, lo, hi) in static_elements() {
        let states = committed_states(&e, lo, hi, 7, 120);
        let mut rng = Lcg(99);
        let mut checked = 0;
        let mut round_trips = 0;
        for c in &states {
            let fmax = states.iter().map(|s| s.f.abs()).fold(1e3, f64::max) * 1.2;
            for _ in 0..25 {
                let f = rng.range(-0.3 * fmax, fmax);
                let (d, comp) = e.deflection_at(c, f);
                if !comp.is_finite() || d.abs() >= BIG {
                    continue; // plateau / jump / unbounded: no unique deflection
                }
                let t = e.trial(c, d, d - c.d);
                assert!(close(t.f, f, 1e-9, 1e-6), "{name}: from {c:?}, F = {f}: deflection_at gives {d}, trial gives {}", t.f);
                round_trips += 1;
                // the compliance is the local slope of the inverse: check with a small step
                // (where the law is smooth there)
                let df = 1e-7 * fmax;
                let (d2, _) = e.deflection_at(c, f + df);
                let fd = (d2 - d) / df;
                if close(fd, comp, 1e-3, 1e-15) {
                    checked += 1;
                }
            }
        }
        assert!(checked > 100, "{name}: only {checked} compliance checks agreed");
        assert!(round_trips > 1000, "{name}: only {round_trips} round trips");
    }
}

#[test]
fn trial_never_mutates_and_is_deterministic() {
    for (name, e, lo, hi) in static_elements() {
        let states = committed_states(&e, lo, hi, 3, 60);
        let mut rng = Lcg(5);
        for c in &states {
            let before = *c;
            let ds: Vec<f64> = (0..4).map(|_| rng.range(lo, hi)).collect();
            // several trials from the same committed state …
            let first: Vec<LeafState> = ds.iter().map(|&d| e.trial(c, d, d - c.d)).collect();
            let again: Vec<LeafState> = ds.iter().map(|&d| e.trial(c, d, d - c.d)).collect();
            assert_eq!(first, again, "{name}: repeated trials differ");
            assert_eq!(*c, before, "{name}: the committed state changed");
            // … then a commit equals one trial then a commit
            let committed = first[3];
            let direct = e.trial(&before, ds[3], ds[3] - before.d);
            assert_eq!(committed, direct, "{name}");
            // and the inverse does not depend on earlier trials either
            assert_eq!(e.deflection_at(c, 1e4), e.deflection_at(&before, 1e4));
        }
    }
}

#[test]
fn trial_at_the_committed_deflection_reproduces_the_committed_force() {
    // a zero increment changes nothing (no spurious reversal, no work)
    for (name, e, lo, hi) in static_elements() {
        // (the virgin default state is skipped: its branch is a placeholder until the first
        // trial; the solver takes the regimes at t = 0 from a trial)
        for c in committed_states(&e, lo, hi, 11, 80).into_iter().skip(1) {
            let t = e.trial(&c, c.d, 0.0);
            assert!(close(t.f, c.f, 1e-12, 1e-6), "{name}: {} vs {}", t.f, c.f);
            assert!(close(t.work, c.work, 1e-12, 1e-9), "{name}: work {} vs {}", t.work, c.work);
            assert!(close(t.p, c.p, 1e-12, 1e-15), "{name}: p {} vs {}", t.p, c.p);
            assert_eq!(t.flags, c.flags, "{name}");
            // at the yield point the plastic/elastic label is a tie (F = Y exactly); every other
            // regime must be kept
            if c.branch != branch::PLASTIC {
                assert_eq!(t.branch, c.branch, "{name}: {c:?}");
            }
        }
    }
}

#[test]
fn energy_bookkeeping_of_every_static_element() {
    // work − stored (the dissipated part) is never negative and, for the purely elastic
    // elements, zero
    for (name, e, lo, hi) in static_elements() {
        for s in committed_states(&e, lo, hi, 21, 300) {
            let diss = s.work - e.stored_energy(&s);
            assert!(diss >= -1e-9 * s.work.abs().max(1.0), "{name}: negative dissipation {diss} in {s:?}");
            if name == "spring" || name == "gap" {
                assert_close!(diss, 0.0, 0.0, 1e-9 * s.work.abs().max(1.0));
            }
        }
    }
}

#[test]
fn work_is_path_exact_under_subdivision() {
    // the work integral is exact along the path: committing a random path in fine pieces gives
    // the same work as committing only its turning points (no jumps here, so both are the
    // same path)
    for (name, e, lo, hi) in static_elements() {
        let coarse_pts: Vec<f64> = {
            let mut rng = Lcg(77);
            (0..40).map(|_| rng.range(lo, hi)).collect()
        };
        let coarse = walk(&e, &v0(), &coarse_pts);
        let mut fine = v0();
        for &d in &coarse_pts {
            fine = walk_to(&e, &fine, d, 17);
        }
        assert!(close(fine.work, coarse.work, 1e-9, 1e-6), "{name}: fine {} vs coarse {}", fine.work, coarse.work);
        assert!(close(fine.f, coarse.f, 1e-9, 1e-6), "{name}: fine {} vs coarse {}", fine.f, coarse.f);
    }
}

// ------------------------------------------------------------------------------ validation

fn invalid(kind: ElementKind) -> (String, String) {
    match kind.compile("interfaces[2].assembly[0]") {
        Err(SimError::InvalidModel { path, reason }) => (path, reason),
        other => panic!("expected InvalidModel, got {other:?}"),
    }
}

#[test]
fn validation_unsorted_curve() {
    let mut k = rubber_kind(5e7);
    if let ElementKind::RubberBuffer { deflection, .. } = &mut k {
        *deflection = vec![0.0, 0.05, 0.04];
    }
    let (path, reason) = invalid(k);
    assert!(path.starts_with("interfaces[2].assembly[0]."), "{path}");
    assert_eq!(path, "interfaces[2].assembly[0].deflection[2]");
    assert!(reason.contains("0.04") && reason.contains("0.05"), "{reason}");
    let (path, reason) = invalid(ElementKind::CarBody { crush: vec![0.0, 0.02, 0.01], force: vec![0.0, 1e6, 1.1e6] });
    assert_eq!(path, "interfaces[2].assembly[0].crush[2]");
    assert!(reason.contains("0.01"), "{reason}");
    let (path, reason) =
        invalid(ElementKind::DeformationTube { k: 1e8, trigger_force: 1e6, plateau_stroke: vec![0.0, 0.2, 0.1], plateau_force: vec![8e5; 3] });
    assert_eq!(path, "interfaces[2].assembly[0].plateau_stroke[2]");
    assert!(reason.contains("0.1"), "{reason}");
    let (path, reason) = invalid(ElementKind::HydraulicBuffer {
        stroke: vec![0.0, 0.1, 0.05],
        velocity: vec![0.0, 1.0],
        force: vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]],
        return_damping: 1.0,
        extrapolation: Extrapolation::Quadratic,
    });
    assert_eq!(path, "interfaces[2].assembly[0].stroke[2]");
    assert!(reason.contains("0.05") && reason.contains("0.1"), "{reason}");
}

#[test]
fn validation_unloading_above_loading() {
    let mut k = rubber_kind(5e7);
    if let ElementKind::RubberBuffer { unloading, .. } = &mut k {
        unloading[1] = 250e3;
    }
    let (path, reason) = invalid(k);
    assert_eq!(path, "interfaces[2].assembly[0].unloading[1]");
    assert!(reason.contains("250000") && reason.contains("200000") && reason.contains("0.04"), "{reason}");
}

#[test]
fn validation_negative_stiffness() {
    let (path, reason) = invalid(ElementKind::LinearSpring { k: -5e6 });
    assert_eq!(path, "interfaces[2].assembly[0].k");
    assert!(reason.contains("-5000000"), "{reason}");
    let mut k = rubber_kind(5e7);
    if let ElementKind::RubberBuffer { k_solid, .. } = &mut k {
        *k_solid = -1e9;
    }
    let (path, reason) = invalid(k);
    assert_eq!(path, "interfaces[2].assembly[0].k_solid");
    assert!(reason.contains("-1000000000"), "{reason}");
    let (path, _) = invalid(ElementKind::Gap { gap: 0.0, k: 0.0 });
    assert_eq!(path, "interfaces[2].assembly[0].k");
    let (path, reason) = invalid(ElementKind::DeformationTube { k: -1.0, trigger_force: 1e6, plateau_stroke: vec![0.0, 0.2], plateau_force: vec![8e5; 2] });
    assert_eq!(path, "interfaces[2].assembly[0].k");
    assert!(reason.contains("-1"), "{reason}");
    let (path, _) = invalid(ElementKind::ShearBolt { k: 1e8, shear_force: 1e5, free_travel: Some(-0.1), k_end: 1e9 });
    assert_eq!(path, "interfaces[2].assembly[0].free_travel");
    let (path, reason) = invalid(ElementKind::HydraulicBuffer {
        stroke: vec![0.0, 0.1],
        velocity: vec![0.0, 1.0],
        force: vec![vec![1.0, 2.0], vec![4.0, 5.0]],
        return_damping: -3.0,
        extrapolation: Extrapolation::Quadratic,
    });
    assert_eq!(path, "interfaces[2].assembly[0].return_damping");
    assert!(reason.contains("-3"), "{reason}");
}

#[test]
fn validation_other_curve_errors() {
    // collapse curve steeper than its elastic first segment
    let (path, reason) = invalid(ElementKind::CarBody { crush: vec![0.0, 0.01, 0.02], force: vec![0.0, 1e6, 3e6] });
    assert_eq!(path, "interfaces[2].assembly[0].force[2]");
    assert!(reason.contains("2.0000e8") && reason.contains("1.0000e8"), "{reason}");
    // trigger below the plateau
    let (path, reason) = invalid(ElementKind::DeformationTube { k: 1e8, trigger_force: 5e5, plateau_stroke: vec![0.0, 0.2], plateau_force: vec![8e5; 2] });
    assert_eq!(path, "interfaces[2].assembly[0].trigger_force");
    assert!(reason.contains("500000") && reason.contains("800000"), "{reason}");
    // empty or too short tables are errors, not panics
    let (path, _) = invalid(ElementKind::HydraulicBuffer {
        stroke: vec![],
        velocity: vec![0.0, 1.0],
        force: vec![vec![], vec![]],
        return_damping: 1.0,
        extrapolation: Extrapolation::Quadratic,
    });
    assert!(path.starts_with("interfaces[2].assembly[0]"), "{path}");
    let (path, _) = invalid(ElementKind::RubberBuffer {
        deflection: vec![],
        loading: vec![],
        unloading: vec![],
        k_eq: 1.0,
        k_solid: 1.0,
        k_tension: 1.0,
    });
    assert!(path.starts_with("interfaces[2].assembly[0]"), "{path}");
    // loading not increasing
    let mut k = rubber_kind(5e7);
    if let ElementKind::RubberBuffer { loading, .. } = &mut k {
        loading[2] = 150e3;
        // keep unloading below it
    }
    if let ElementKind::RubberBuffer { unloading, .. } = &mut k {
        unloading[2] = 100e3;
    }
    let (path, reason) = invalid(k);
    assert_eq!(path, "interfaces[2].assembly[0].loading[2]");
    assert!(reason.contains("150000") && reason.contains("200000"), "{reason}");
}
