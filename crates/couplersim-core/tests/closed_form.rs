//! Closed-form verification cases of the engine: each compares a simulation with an exact
//! answer, for both solvers, and checks the energy balance.
mod common;
use common::*;
use couplersim_core::*;
use std::f64::consts::PI;

fn both(t_end: f64) -> [Options; 2] {
    [rk4(1e-4, t_end), dopri(1e-8, t_end)]
}

/// Mass m at v0 into a wall through a linear contact spring k: contact lasts half a period
/// π·sqrt(m/k), the peak force is v0·sqrt(k·m) and the car rebounds at −v0.
#[test]
fn mass_into_wall_through_linear_spring() {
    let (m, k, v0) = (20_000.0, 2.0e7, 2.0);
    let spec = into_wall(m, v0, el("spring", ElementKind::Gap { gap: 0.0, k }));
    for opts in both(0.2) {
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        let peak = s.interfaces[0].peak_force_n;
        let expect = v0 * (k * m).sqrt();
        // peaks are read at step ends: the adaptive steps may straddle the true maximum
        assert!(rel(peak, expect) < 1e-4, "{:?}: peak {peak} vs {expect}", opts.method);
        let sep = r.events.iter().find(|e| e.kind == "separation").expect("separation event");
        let tc = PI * (m / k).sqrt();
        assert!((sep.time_s - tc).abs() < 2e-7, "{:?}: contact time {} vs {}", opts.method, sep.time_s, tc);
        assert!(rel(-s.cars[0].final_speed_mps, v0) < 1e-6, "rebound speed {}", s.cars[0].final_speed_mps);
        assert!(s.max_abs_balance_error < 1e-6, "balance {}", s.max_abs_balance_error);
    }
}

/// Rigid-plastic crush at force F: the car stops after m·v0/F, having crushed KE/F (plus the
/// tiny elastic part F/(2k) of the regularisation).
#[test]
fn rigid_plastic_crush_stroke_and_stop_time() {
    let (m, v0, f, k) = (20_000.0, 3.0, 500e3, 1e10);
    let spec = into_wall(m, v0, el("crush", ElementKind::Crush { force: f, k }));
    for opts in both(0.3) {
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        let ke = 0.5 * m * v0 * v0;
        let stroke = s.elements[0].max_deflection_m;
        assert!(rel(stroke, ke / f + f / (2.0 * k)) < 1e-6, "{:?}: stroke {stroke} vs {}, dissipated {}, events {:?}", opts.method, ke / f + f / (2.0 * k), s.elements[0].dissipated_j, r.events);
        assert!(rel(stroke, ke / f) < 5e-3);
        // time to stop: first sample where the speed crosses zero
        let t_stop = r.time.iter().zip(&r.car_v).find(|(_, &v)| v <= 0.0).map(|(t, _)| *t).unwrap();
        assert!(rel(t_stop, m * v0 / f) < 5e-3, "{:?}: stop at {t_stop}", opts.method);
        // all but the elastic energy F²/2k given back on rebound is dissipated
        assert!(rel(s.elements[0].dissipated_j, ke - f * f / (2.0 * k)) < 1e-6, "{}", s.elements[0].dissipated_j);
        assert!(s.max_abs_balance_error < 1e-6, "balance {}", s.max_abs_balance_error);
    }
}

/// Two free masses with a constant-force element between them end at the common velocity
/// m1·v0/(m1+m2) and absorb ½·μ·v0² with μ = m1·m2/(m1+m2).
#[test]
fn two_masses_constant_force_element() {
    let (m1, m2, v0, f) = (30_000.0, 50_000.0, 4.0, 400e3);
    let spec = ModelSpec {
        name: "two".into(),
        gravity: 9.81,
        cars: vec![car("a", m1, v0), car("b", m2, 0.0)],
        friction: Default::default(),
        interfaces: vec![iface("ab", "a", "b", el("crush", ElementKind::Crush { force: f, k: 1e11 }))],
    };
    let mu = m1 * m2 / (m1 + m2);
    for opts in both(0.5) {
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        let vc = m1 * v0 / (m1 + m2);
        for c in &s.cars {
            assert!((c.final_speed_mps - vc).abs() < 5e-3 * vc, "{:?}: {} at {}", opts.method, c.name, c.final_speed_mps);
        }
        let absorbed = 0.5 * mu * v0 * v0;
        assert!(rel(s.elements[0].dissipated_j, absorbed) < 1e-4, "absorbed {}", s.elements[0].dissipated_j);
        assert!(s.max_abs_balance_error < 1e-6);
    }
}

/// A linear damper stops a mass after a stroke m·v0/c (exponential approach).
#[test]
fn linear_damper_final_stroke() {
    let (m, v0, c) = (10_000.0, 2.0, 2e5);
    let spec = into_wall(m, v0, el("damper", ElementKind::LinearDamper { c }));
    let tau = m / c;
    for opts in both(12.0 * tau) {
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        let x = s.cars[0].final_displacement_m;
        let exact = m * v0 / c * (1.0 - (-12.0f64).exp());
        assert!(rel(x, exact) < 1e-6, "{:?}: stroke {x} vs {exact}", opts.method);
        assert!(rel(x, m * v0 / c) < 5e-3);
        assert!(s.max_abs_balance_error < 1e-6, "balance {}", s.max_abs_balance_error);
    }
}

/// A braked car slides to rest after v0²/(2μg) and then stays at rest: one stick event, no
/// chatter.
#[test]
fn braked_car_slides_to_rest() {
    let (m, v0, mu, g) = (40_000.0, 5.0, 0.15, 9.81);
    let mut c = car("c", m, v0);
    c.braked = true;
    c.friction = Some("brake".into());
    let spec = ModelSpec { name: "slide".into(), gravity: g, cars: vec![c], friction: friction_const(mu), interfaces: vec![] };
    for mut opts in both(5.0) {
        opts.output_dt = Some(0.01);
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        let dist = v0 * v0 / (2.0 * mu * g);
        assert!(rel(s.cars[0].final_displacement_m, dist) < 1e-6, "{:?}: {}", opts.method, s.cars[0].final_displacement_m);
        assert_eq!(s.cars[0].final_speed_mps, 0.0);
        let sticks: Vec<_> = r.events.iter().filter(|e| e.kind == "car_stuck").collect();
        assert_eq!(sticks.len(), 1, "events {:?}", r.events);
        assert!((sticks[0].time_s - v0 / (mu * g)).abs() < 1e-6);
        // at rest from then on, exactly
        for (t, v) in r.time.iter().zip(&r.car_v) {
            if *t > sticks[0].time_s {
                assert_eq!(*v, 0.0);
            }
        }
        assert!(s.max_abs_balance_error < 1e-6);
    }
}

/// Exact solution of a free–free chain of N equal masses m and springs k, first mass at v0:
/// modes ω_j = 2·sqrt(k/m)·sin(jπ/2N), shapes φ_j(n) = cos(jπ(n+½)/N).
fn chain_exact_speed(n: usize, m: f64, k: f64, v0: f64, t: f64, i: usize) -> f64 {
    let mut v = 0.0;
    for j in 0..n {
        let phi = |q: usize| (j as f64 * PI * (q as f64 + 0.5) / n as f64).cos();
        let norm: f64 = (0..n).map(|q| phi(q).powi(2)).sum();
        let a = phi(0) * v0 / norm;
        let w = 2.0 * (k / m).sqrt() * (j as f64 * PI / (2.0 * n as f64)).sin();
        v += a * phi(i) * (w * t).cos();
    }
    v
}

fn chain(n: usize, m: f64, k: f64, v0: f64) -> ModelSpec {
    let cars = (0..n).map(|i| car(&format!("c{i}"), m, if i == 0 { v0 } else { 0.0 })).collect();
    // car 0 is at the rear and runs forward into the others
    let interfaces = (0..n - 1).map(|i| iface(&format!("i{i}"), &format!("c{i}"), &format!("c{}", i + 1), el("k", ElementKind::LinearSpring { k }))).collect();
    ModelSpec { name: "chain".into(), gravity: 9.81, cars, friction: Default::default(), interfaces }
}

/// Largest speed error against the modal solution (relative to v0) and the largest balance error.
fn chain_error(opts: &Options) -> (f64, f64) {
    let (n, m, k, v0) = (5, 1000.0, 1e6, 1.0);
    let r = run(&chain(n, m, k, v0), opts).unwrap();
    let mut worst: f64 = 0.0;
    for (s, &t) in r.time.iter().enumerate() {
        for i in 0..n {
            worst = worst.max((r.car_v[s * n + i] - chain_exact_speed(n, m, k, v0, t, i)).abs());
        }
    }
    (worst / v0, r.summary().max_abs_balance_error)
}

#[test]
fn chain_of_masses_matches_modal_solution() {
    let mut o = rk4(1e-4, 0.5);
    o.output_dt = Some(0.01);
    let (e, b) = chain_error(&o);
    assert!(e < 1e-7 && b < 1e-6, "rk4: speed error {e}, balance {b}");
    let mut o = dopri(1e-9, 0.5);
    o.output_dt = Some(0.01);
    let (e, b) = chain_error(&o);
    assert!(e < 1e-6 && b < 1e-6, "dopri5: speed error {e}, balance {b}");
}

/// RK4 is fourth order: halving the step divides the error by about 16.
#[test]
fn rk4_converges_with_fourth_order() {
    let errs: Vec<f64> = [4e-3, 2e-3, 1e-3]
        .iter()
        .map(|&dt| {
            let mut o = rk4(dt, 0.4);
            o.output_dt = Some(0.02);
            chain_error(&o).0
        })
        .collect();
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!((3.7..4.4).contains(&order), "observed order {order} from errors {errs:?}");
    }
}

/// Shear bolts in series with a spring k: the force k_s·x follows the sine of the series
/// oscillator; the bolt breaks when it reaches F_s, at t = asin(F_s / (v0·sqrt(k m)))/ω, and
/// the car then runs on freely at the speed it has left.
#[test]
fn shear_bolt_fracture_time_and_release() {
    let (m, v0, k, fs) = (20_000.0, 2.0, 5e7, 1.5e6);
    let kb = 1e11;
    let ks = 1.0 / (1.0 / k + 1.0 / kb);
    let spec = into_wall(
        m,
        v0,
        NodeSpec::Series(vec![
            el("contact", ElementKind::Gap { gap: 0.0, k }),
            el("bolt", ElementKind::ShearBolt { k: kb, shear_force: fs, free_travel: None, k_end: 1e9 }),
        ]),
    );
    for opts in both(0.1) {
        let r = run(&spec, &opts).unwrap();
        let ev = r.events.iter().find(|e| e.kind == "bolt_fractured").expect("fracture event");
        assert_eq!(ev.location, "wall/bolt");
        let w = (ks / m).sqrt();
        let tf = (fs / (v0 * (ks * m).sqrt())).asin() / w;
        assert!((ev.time_s - tf).abs() < 1e-6, "{:?}: fracture at {} vs {tf}", opts.method, ev.time_s);
        let s = r.summary();
        // after the fracture nothing holds the car: it keeps the speed it had, sqrt(v0² − F_s²/(k_s m))
        let v_after = (v0 * v0 - fs * fs / (ks * m)).sqrt();
        assert!(rel(s.cars[0].final_speed_mps, v_after) < 1e-4, "{} vs {v_after}", s.cars[0].final_speed_mps);
        assert!(s.max_abs_balance_error < 1e-6, "balance {}", s.max_abs_balance_error);
    }
}

/// Two shear bolts side by side (a parallel group), in series with a contact spring k. Both
/// stretch together (2·k_b) until the weaker breaks at 2·F_1, at t1 as in the single bolt's
/// test. If the other holds the chain's force there (F_2 ≥ 2·F_1), the car goes on against
/// k_s2 = 1/(1/k + 1/k_b), F = k_s2·D, until it breaks at D2 = F_2/k_s2; else it breaks at
/// once. The car then runs freely at the speed it has left. Where the bolts' free travel is
/// shorter than the spring's deflection, the chain snaps onto their end stops instead and
/// keeps the elastic energy E_r of that equilibrium: the car rebounds at
/// −sqrt(v1² + 2·E_r/m). Below the fracture the chain is elastic and the car rebounds at −v0.
/// Before the group's law was taken up to its first drop, every run stopped at 8 µs (the
/// group's deflection solve found no solution where the chain's solve tried forces above the
/// group's peak).
#[test]
fn shear_bolts_side_by_side_break_in_turn() {
    let (m, k, kb, k_end) = (20_000.0, 5e7, 1e11, 1e9);
    let ks = 1.0 / (1.0 / k + 1.0 / (2.0 * kb));
    let ks2 = 1.0 / (1.0 / k + 1.0 / kb);
    for (v0, f1, f2, travel) in [(2.0, 1.5e6, 1.6e6, None), (4.0, 1.5e6, 1.6e6, None), (4.0, 0.5e6, 1.6e6, None), (4.0, 1.5e6, 1.6e6, Some(0.05))] {
        let bolt = |name: &str, fs: f64| el(name, ElementKind::ShearBolt { k: kb, shear_force: fs, free_travel: travel, k_end });
        let group = NodeSpec::Parallel(vec![bolt("weak", f1), bolt("strong", f2)]);
        let spec = into_wall(m, v0, NodeSpec::Series(vec![el("contact", ElementKind::Gap { gap: 0.0, k }), group]));
        let w = (ks / m).sqrt();
        let d1 = 2.0 * f1 / ks;
        let breaks = 0.5 * ks * d1 * d1 < 0.5 * m * v0 * v0;
        let (t1, v1) = ((2.0 * f1 / (v0 * (ks * m).sqrt())).asin() / w, (v0 * v0 - ks * d1 * d1 / m).sqrt());
        // the stronger bolt: at once, or where the car has gone on to D2
        let (t2, v_after) = if f2 < 2.0 * f1 {
            (t1, v1)
        } else {
            let (w2, d2) = ((ks2 / m).sqrt(), f2 / ks2);
            // D(t) = A·sin(w2·(t − t1) + φ) from D(t1) = d1, D'(t1) = v1
            let (a, phi) = ((d1 * d1 + (v1 / w2).powi(2)).sqrt(), (d1 * w2 / v1).atan());
            (t1 + ((d2 / a).asin() - phi) / w2, (v1 * v1 - ks2 * (d2 * d2 - d1 * d1) / m).sqrt())
        };
        let v_final = match travel {
            None => v_after,
            Some(t) => {
                // the spring's deflection d_s against both end stops (at p_i + t, p_i = F_i/k_b)
                let stops = [f1 / kb + t, f2 / kb + t];
                let d_s = k_end * (2.0 * d1 - stops[0] - stops[1]) / (k + 2.0 * k_end);
                let e_r = 0.5 * k * d_s * d_s + stops.iter().map(|s| 0.5 * k_end * (d1 - d_s - s).powi(2)).sum::<f64>();
                -(v1 * v1 + 2.0 * e_r / m).sqrt()
            }
        };
        for opts in [rk4(1e-4, 0.2), dopri(1e-8, 0.2), dopri(1e-3, 0.2)] {
            let r = run(&spec, &opts).unwrap_or_else(|e| panic!("v0 {v0}, {f1} and {f2} N, {:?}: {e}", opts.method));
            let s = r.summary();
            let fractures: Vec<(&str, f64)> = r.events.iter().filter(|e| e.kind == "bolt_fractured").map(|e| (e.location.as_str(), e.time_s)).collect();
            if !breaks {
                assert!(fractures.is_empty(), "{fractures:?}");
                assert!(rel(s.cars[0].final_speed_mps, -v0) < 1e-6, "{} vs {}", s.cars[0].final_speed_mps, -v0);
            } else {
                assert_eq!(fractures.len(), 2, "{fractures:?}");
                assert_eq!(fractures[0].0, "wall/weak");
                assert_eq!(fractures[1].0, "wall/strong");
                assert!((fractures[0].1 - t1).abs() < 1e-6, "{:?}: {fractures:?} vs {t1}", opts.method);
                assert!((fractures[1].1 - t2).abs() < 1e-6, "{:?}: {fractures:?} vs {t2}", opts.method);
                assert!(rel(s.cars[0].final_speed_mps, v_final) < 1e-4, "{:?}: {} vs {v_final}", opts.method, s.cars[0].final_speed_mps);
            }
            // (rtol 1e-3: the quadrature of the elastic bounce itself, 1.5e-6)
            let tol = if opts.rtol > 1e-4 && opts.method == Method::Dopri5 { 1e-5 } else { 1e-6 };
            assert!(s.max_abs_balance_error < tol, "v0 {v0}, {f1} N, {travel:?}, {:?} rtol {}: balance {:e}", opts.method, opts.rtol, s.max_abs_balance_error);
        }
    }
}

/// A shear bolt beside a tube whose plateau falls (1 to 0.5 MN over 0.3 m), behind a contact
/// spring k: the chain is elastic (k_b + k_t) until the bolt breaks at its shear force F_s,
/// where the group carries F_s·(1 + k_t/k_b), at t as in the single bolt's test. Found in
/// review: where that force lies above the tube's trigger (1 MN), the chain was solved on the
/// tube's falling law, with the bolt taken as broken, from the force at which the tube alone
/// would yield: the bolt "broke" at 10.76 ms, 1.0245 MN (F_s 1.1 MN: 11.92 ms, 1.122 MN; F_s
/// 1.5 MN: 17.43 ms).
#[test]
fn a_bolt_beside_a_falling_tube_breaks_at_its_shear_force() {
    let (m, v0, k, kb, kt): (f64, f64, f64, f64, f64) = (20_000.0, 2.0, 5e7, 1e11, 2e9);
    let ks = 1.0 / (1.0 / k + 1.0 / (kb + kt));
    let w = (ks / m).sqrt();
    for fs in [0.5e6, 0.9e6, 1.1e6, 1.5e6] {
        let tube = el("tube", ElementKind::DeformationTube { k: kt, trigger_force: 1e6, plateau_stroke: vec![0.0, 0.3], plateau_force: vec![1e6, 0.5e6] });
        let bolt = el("bolt", ElementKind::ShearBolt { k: kb, shear_force: fs, free_travel: None, k_end: 1e9 });
        let spec = into_wall(m, v0, NodeSpec::Series(vec![el("contact", ElementKind::Gap { gap: 0.0, k }), NodeSpec::Parallel(vec![tube, bolt])]));
        let f_group = fs * (kb + kt) / kb;
        let t_break = (f_group / (v0 * (ks * m).sqrt())).asin() / w;
        for opts in [rk4(1e-5, 0.15), dopri(1e-8, 0.15), dopri(1e-3, 0.15)] {
            let r = run(&spec, &opts).unwrap();
            let ev = r.events.iter().find(|e| e.kind == "bolt_fractured").expect("the fracture");
            assert!((ev.time_s - t_break).abs() < 1e-6, "F_s {fs}, {:?} rtol {}: broke at {} vs {t_break} s", opts.method, opts.rtol, ev.time_s);
            let s = r.summary();
            // (its last state before the fracture, within the location of the switch: 26 N for 1.5 MN)
            assert!(rel(s.elements[2].peak_force_n, fs) < 1e-4, "F_s {fs}: the bolt's peak {}", s.elements[2].peak_force_n);
            assert!(s.max_abs_balance_error < 1e-5, "F_s {fs}, {:?} rtol {}: balance {}", opts.method, opts.rtol, s.max_abs_balance_error);
        }
    }
}

/// A tube whose trigger T lies above its plateau P, beside a guide spring k_g (a parallel
/// group), in series with a spring k. It triggers where its own force reaches T: the chain's
/// force is then T·(1 + k_g/k_t), at t1 as in the single bolt's test with
/// k_s = 1/(1/k + 1/(k_t + k_g)). The chain snaps onto the plateau, where its force is
/// k_p·(D + P/k_g) with k_p = 1/(1/k + 1/k_g), up to the car's stop at D_max from
/// ½·m·v1² = ½·k_p·((D_max + P/k_g)² − (D1 + P/k_g)²); the group is then at
/// x_max = (k_p·(D_max + P/k_g) − P)/k_g. Before the group's law was taken up to its first
/// drop, the chain's solve found the group's second solution, on the plateau: the tube
/// triggered at 5.364 ms, at a chain force of 1.072 MN, against 6.407 ms and 1.2006 MN.
#[test]
fn a_tube_triggering_above_its_plateau_in_a_group_in_series() {
    let (m, v0, k, kt, kg, trigger, plateau) = (40_000.0, 2.0, 1e8, 2e9, 1e6, 1.2e6, 1e6);
    let tube = el("tube", ElementKind::DeformationTube { k: kt, trigger_force: trigger, plateau_stroke: vec![0.0, 0.2], plateau_force: vec![plateau, plateau] });
    let group = NodeSpec::Parallel(vec![tube, el("guide", ElementKind::LinearSpring { k: kg })]);
    let spec = into_wall(m, v0, NodeSpec::Series(vec![el("spring", ElementKind::LinearSpring { k }), group]));
    let f_t = trigger * (1.0 + kg / kt);
    let ks = 1.0 / (1.0 / k + 1.0 / (kt + kg));
    let (d1, w) = (f_t / ks, (ks / m).sqrt());
    let t1 = (f_t / (v0 * (ks * m).sqrt())).asin() / w;
    let v1_sq = v0 * v0 - ks * d1 * d1 / m;
    let kp = 1.0 / (1.0 / k + 1.0 / kg);
    let d_max = (m * v1_sq / kp + (d1 + plateau / kg).powi(2)).sqrt() - plateau / kg;
    let x_max = (kp * (d_max + plateau / kg) - plateau) / kg;
    for opts in [rk4(1e-5, 0.3), dopri(1e-8, 0.3), dopri(1e-3, 0.3)] {
        let r = run(&spec, &opts).unwrap();
        let ev = r.events.iter().find(|e| e.kind == "tube_triggered").expect("the trigger");
        assert!((ev.time_s - t1).abs() < 1e-6, "{:?}: triggered at {} vs {t1} s", opts.method, ev.time_s);
        let s = r.summary();
        let x = s.elements[1].max_deflection_m;
        assert!(rel(x, x_max) < 1e-5, "{:?} rtol {}: stroke {x} vs {x_max} m", opts.method, opts.rtol);
        // the chain's peak force is the trigger's (the plateau's peak is lower)
        assert!(kp * (d_max + plateau / kg) < f_t);
        assert!(rel(s.elements[0].max_deflection_m, f_t / k) < 1e-6, "{:?}: spring {} vs {} m", opts.method, s.elements[0].max_deflection_m, f_t / k);
        assert!(s.max_abs_balance_error < 1e-6, "{:?} rtol {}: balance {:e}", opts.method, opts.rtol, s.max_abs_balance_error);
    }
}

/// A hydraulic buffer with preload F0 and force F0 + c·v (through a stiff contact): the car
/// obeys m·v' = −(F0 + c·v) and stops after t_s = (m/c)·ln(1 + c·v0/F0), having stroked
/// x(t_s) with x(t) = (m/c)(v0 + F0/c)(1 − e^{−ct/m}) − F0·t/c.
#[test]
fn hydraulic_buffer_with_breakaway_matches_ode_solution() {
    let (m, v0, f0, c) = (81_100.0, 2.0 / 3.6 * 2.0, 100e3, 4e5);
    let hyd = hydraulic_linear(f0, c);
    let k = 1e10;
    let spec = into_wall(m, v0, NodeSpec::Series(vec![el("contact", ElementKind::Gap { gap: 0.0, k }), el("hydraulic", hyd)]));
    let ts = m / c * (1.0 + c * v0 / f0).ln();
    // x(t) = (m/c)(v0 + F0/c)(1 − e^{−ct/m}) − F0 t / c
    let stroke = m / c * (v0 + f0 / c) * (1.0 - (-c * ts / m).exp()) - f0 * ts / c;
    for opts in [rk4(1e-5, 0.5), dopri(1e-8, 0.5)] {
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        let hyd = s.elements.iter().find(|e| e.kind == "hydraulic_buffer").unwrap();
        assert!(rel(hyd.max_deflection_m, stroke) < 5e-3, "{:?}: stroke {} vs {stroke}", opts.method, hyd.max_deflection_m);
        // the gas spring (static row F0) pushes the car back out; the return damping takes part
        // of the F0·stroke it stored
        let ke_back = 0.5 * m * s.cars[0].final_speed_mps.powi(2);
        assert!(s.cars[0].final_speed_mps < 0.0 && ke_back < f0 * stroke, "rebound {ke_back} J");
        assert!(s.max_abs_balance_error < 1e-4, "balance {}", s.max_abs_balance_error);
    }
}

/// Events are stamped where the switch was located, not at the end of the step that lands
/// just past it: a shear bolt's fracture and a tube's trigger behind a spring (closed form as
/// in the shear bolt's test above), at the loose settings of a design study.
#[test]
fn events_are_stamped_at_the_located_switch() {
    let (m, v0, k, trigger): (f64, f64, f64, f64) = (20_000.0, 2.0, 5e7, 1.5e6);
    let kt: f64 = 1e11;
    let ks = 1.0 / (1.0 / k + 1.0 / kt);
    let w = (ks / m).sqrt();
    let t_switch = (trigger / (v0 * (ks * m).sqrt())).asin() / w;
    let members = [
        ("bolt_fractured", el("bolt", ElementKind::ShearBolt { k: kt, shear_force: trigger, free_travel: None, k_end: 1e9 })),
        ("tube_triggered", el("tube", ElementKind::DeformationTube { k: kt, trigger_force: trigger, plateau_stroke: vec![0.0, 0.2], plateau_force: vec![1.2e6, 1.2e6] })),
    ];
    for (kind, member) in members {
        let spec = into_wall(m, v0, NodeSpec::Series(vec![el("spring", ElementKind::LinearSpring { k }), member]));
        for mut opts in [rk4(2e-3, 0.05), dopri(1e-3, 0.05)] {
            opts.output_dt = Some(1e-3);
            let r = run(&spec, &opts).unwrap();
            let ev = r.events.iter().find(|e| e.kind == kind).expect("the event");
            // the step's end lies 0.5 µs past the switch (dopri5) or 0.2 µs (RK4, whose
            // location is 0.2 µs late: its step across the switch, on which it is located, saw
            // the member give way in its last stages)
            let tol = if opts.method == Method::Rk4 { 3e-7 } else { 1e-7 };
            assert!((ev.time_s - t_switch).abs() < tol, "{kind} {:?}: at {} vs {t_switch} s", opts.method, ev.time_s);
        }
    }
}
