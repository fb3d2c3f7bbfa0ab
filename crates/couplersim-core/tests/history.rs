//! History-dependent elements inside the integrator: the solvers agree on hysteretic cases,
//! the massless series equilibrium equals the limit of small joint masses, and the energy
//! balance closes on train-like cases.
mod common;
use common::*;
use couplersim_core::*;

/// 20 t into a rig wall through the rubber buffer at 1.5 m/s (not solid): RK4 and the adaptive
/// solver agree on peak force, maximum stroke and rebound energy.
#[test]
fn adaptive_and_fixed_agree_on_hysteretic_case() {
    let spec = into_wall(20_000.0, 1.5, rubber("rubber"));
    let a = run(&spec, &rk4(5e-5, 0.4)).unwrap();
    let b = run(&spec, &dopri(1e-7, 0.4)).unwrap();
    let (sa, sb) = (a.summary(), b.summary());
    assert!(rel(sa.interfaces[0].peak_force_n, sb.interfaces[0].peak_force_n) < 1e-3, "{} vs {}", sa.interfaces[0].peak_force_n, sb.interfaces[0].peak_force_n);
    assert!(rel(sa.elements[0].max_deflection_m, sb.elements[0].max_deflection_m) < 1e-4);
    assert!(rel(sa.final_kinetic_j, sb.final_kinetic_j) < 1e-3, "{} vs {}", sa.final_kinetic_j, sb.final_kinetic_j);
    // the rubber gives back only part of the energy: hysteresis dissipates the rest
    assert!(sa.final_kinetic_j < 0.6 * sa.initial_energy_j && sa.final_kinetic_j > 0.05 * sa.initial_energy_j);
    for s in [sa, sb] {
        assert!(s.max_abs_balance_error < 1e-6, "balance {}", s.max_abs_balance_error);
    }
}

/// Results converge as the RK4 step shrinks (hysteretic case).
#[test]
fn rk4_converges_on_hysteretic_case() {
    let spec = into_wall(20_000.0, 1.5, rubber("rubber"));
    let peak = |dt: f64| run(&spec, &rk4(dt, 0.4)).unwrap().summary().final_kinetic_j;
    let (p1, p2, p3) = (peak(4e-4), peak(2e-4), peak(1e-4));
    assert!((p2 - p3).abs() < (p1 - p2).abs() + 1e-9 * p3, "{p1} {p2} {p3}");
    assert!(rel(p2, p3) < 1e-3);
}

/// The intermediate coupler as a massless series (rubber + tube) equals the limit of a small
/// joint mass between them: halving the joint mass changes the peak force by < 1 %.
#[test]
fn massless_joint_is_the_small_mass_limit() {
    let (m, v0) = (20_500.0, 14.7 / 3.6);
    let massless = into_wall(m, v0, NodeSpec::Series(vec![rubber("rubber"), tube("tube", 900e3, 800e3, 0.4)]));
    let with_joint = |mj: f64| ModelSpec {
        name: "joint".into(),
        gravity: 9.81,
        cars: vec![car("m", m, v0), car("joint", mj, v0)],
        friction: Default::default(),
        interfaces: vec![iface("rubber", "m", "joint", rubber("rubber")), iface("tube", "joint", WALL, tube("tube", 900e3, 800e3, 0.4))],
    };
    let opts = dopri(1e-8, 0.4);
    let r0 = run(&massless, &opts).unwrap();
    let f0 = r0.summary().interfaces[0].peak_force_n;
    let peaks: Vec<f64> = [40.0, 20.0].iter().map(|&mj| run(&with_joint(mj), &opts).unwrap().summary().interfaces[1].peak_force_n).collect();
    assert!(rel(peaks[0], peaks[1]) < 0.01, "halving the joint mass: {peaks:?}");
    assert!(rel(peaks[1], f0) < 0.01, "massless {f0} vs 20 kg joint {}", peaks[1]);
    assert!(r0.summary().max_abs_balance_error < 1e-6);
}

/// Five cars into five standing braked cars: balance < 1e-4 with both solvers, and the two
/// agree on the energy split.
#[test]
fn train_into_standing_train_balance_closes() {
    let mut cars = Vec::new();
    for i in 0..5 {
        cars.push(CarSpec { name: format!("A{i}"), train: "A".into(), mass: 45_000.0, velocity: 15.0 / 3.6, braked: false, friction: None });
    }
    for i in 0..5 {
        cars.push(CarSpec { name: format!("B{i}"), train: "B".into(), mass: 45_000.0, velocity: 0.0, braked: true, friction: Some("brake".into()) });
    }
    let mut interfaces = Vec::new();
    let coupler = || NodeSpec::Series(vec![rubber("rubber"), tube("tube", 900e3, 800e3, 0.3)]);
    for i in 0..4 {
        interfaces.push(iface(&format!("A{i}-A{}", i + 1), &format!("A{i}"), &format!("A{}", i + 1), coupler()));
        interfaces.push(iface(&format!("B{i}-B{}", i + 1), &format!("B{i}"), &format!("B{}", i + 1), coupler()));
    }
    interfaces.push(iface(
        "A4-B0",
        "A4",
        "B0",
        NodeSpec::Series(vec![el("contact", ElementKind::Gap { gap: 0.0, k: 5e9 }), rubber("rubber_a"), rubber("rubber_b")]),
    ));
    let spec = ModelSpec { name: "5+5".into(), gravity: 9.81, cars, friction: friction_const(0.15), interfaces };
    let a = run(&spec, &rk4(1e-4, 2.0)).unwrap();
    let b = run(&spec, &dopri(1e-7, 2.0)).unwrap();
    for r in [&a, &b] {
        let s = r.summary();
        assert!(s.max_abs_balance_error < 1e-4, "{}: balance {}", r.stats.method, s.max_abs_balance_error);
        assert!(s.friction_j > 0.0 && s.absorbed_couplers_j > 0.0);
    }
    let (sa, sb) = (a.summary(), b.summary());
    assert!(rel(sa.absorbed_couplers_j, sb.absorbed_couplers_j) < 5e-3, "{} vs {}", sa.absorbed_couplers_j, sb.absorbed_couplers_j);
    assert!(rel(sa.friction_j, sb.friction_j) < 5e-3, "{} vs {}", sa.friction_j, sb.friction_j);
}

/// A tube whose trigger force overshoots its plateau, behind a soft spring: when it triggers,
/// the massless chain snaps from the trigger force to the plateau at once; the energy the
/// spring gives up in that instant is dissipated in the tube, and the balance still closes.
#[test]
fn tube_trigger_overshoot_in_series_keeps_the_balance() {
    let (k_spring, trigger, y0) = (2e7, 1.3e6, 1e6);
    let spec = into_wall(
        45_000.0,
        2.5,
        NodeSpec::Series(vec![
            el("spring", ElementKind::LinearSpring { k: k_spring }),
            el("tube", ElementKind::DeformationTube { k: 4e8, trigger_force: trigger, plateau_stroke: vec![0.0, 0.1, 0.2], plateau_force: vec![y0, 1.02e6, 1.05e6] }),
        ]),
    );
    for opts in [rk4(1e-4, 0.4), dopri(1e-8, 0.4)] {
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        assert!(s.max_abs_balance_error < 1e-6, "{:?}: balance {}", opts.method, s.max_abs_balance_error);
        assert_eq!(r.events.iter().filter(|e| e.kind == "tube_triggered").count(), 1);
        // the peak is the trigger force, reached before the chain settles on the plateau
        let tube = s.elements.iter().find(|e| e.kind == "deformation_tube").unwrap();
        assert!(rel(s.interfaces[0].peak_force_n, trigger) < 1e-6, "{}", s.interfaces[0].peak_force_n);
        // the snap: the spring gives up ½(T² − Y0²)/k at once, at least 17 kJ, into the tube
        let snap = 0.5 * (trigger * trigger - y0 * y0) / k_spring;
        assert!(tube.dissipated_j > snap, "tube dissipated {} J, snap alone {snap} J", tube.dissipated_j);
    }
}

/// A rubber buffer in series with a tube whose trigger force lies above its plateau, run at
/// the loose settings of a design study: the tube's peak force is its trigger force, reached
/// just before the chain snaps to the plateau, in a run with time series and in one that
/// keeps only the summary (no output samples; the run is the same bit for bit).
#[test]
fn the_peak_of_a_tube_is_its_trigger_force_at_loose_settings_with_or_without_series() {
    let trigger = 900e3;
    let spec = into_wall(40_000.0, 3.0, NodeSpec::Series(vec![rubber("rubber"), tube("tube", trigger, 800e3, 0.3)]));
    for mut opts in [rk4(2e-3, 0.5), dopri(1e-3, 0.5)] {
        opts.output_dt = Some(1e-3);
        let model = Model::compile(&spec).unwrap();
        let full = simulate_with(&model, &opts, true, &mut |_| true).unwrap();
        let lean = simulate_with(&model, &opts, false, &mut |_| true).unwrap();
        assert_eq!(full.events.iter().filter(|e| e.kind == "tube_triggered").count(), 1, "{:?}", full.events);
        assert!(full.n_samples() == 501 && lean.n_samples() == 0 && lean.elem_force.is_empty());
        assert!(lean.stats.rhs_evaluations + 200 < full.stats.rhs_evaluations, "{} vs {}", lean.stats.rhs_evaluations, full.stats.rhs_evaluations);
        for r in [&full, &lean] {
            let tube = r.summary().elements.iter().find(|e| e.kind == "deformation_tube").unwrap();
            assert!(rel(tube.peak_force_n, trigger) < 1e-4, "{:?}: tube peak {} vs trigger {trigger}", opts.method, tube.peak_force_n);
        }
        let (f, l) = (full.summary(), lean.summary());
        assert_eq!(f.balance_error.to_bits(), l.balance_error.to_bits());
        assert_eq!(f.final_kinetic_j.to_bits(), l.final_kinetic_j.to_bits());
        assert_eq!(f.absorbed_couplers_j.to_bits(), l.absorbed_couplers_j.to_bits());
        assert_eq!((full.stats.steps, full.events.len()), (lean.stats.steps, lean.events.len()));
    }
}

/// Shear bolts without free travel breaking under a large force: the chain force drops from
/// the shear force to zero at once, and the member that jumps is the bolt (not the rubber),
/// whatever the tolerance of the force solve (regression: the rubber was once handed the
/// "unbounded" deflection of the broken bolt, with ±5e13 J of work on both).
#[test]
fn bolt_breaking_under_large_force_takes_the_jump_itself() {
    let spec = into_wall(
        30_000.0,
        3.0,
        NodeSpec::Series(vec![
            rubber("rubber"),
            el("bolt", ElementKind::ShearBolt { k: 2e9, shear_force: 0.5e6, free_travel: None, k_end: 1e9 }),
        ]),
    );
    for opts in [rk4(1e-4, 0.2), dopri(1e-8, 0.2)] {
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        assert!(r.events.iter().any(|e| e.kind == "bolt_fractured"));
        let rub = s.elements.iter().find(|e| e.kind == "rubber_buffer").unwrap();
        // the rubber took at most what it can hold up to the shear force, and gave part back
        assert!(rub.work_j.abs() < 0.5 * 30_000.0 * 9.0, "rubber work {} J", rub.work_j);
        assert!(rub.max_deflection_m < 0.1 && rub.max_deflection_m > 0.0);
        assert!(s.max_abs_balance_error < 1e-6, "balance {}", s.max_abs_balance_error);
        // nothing holds the car after the fracture: it keeps its speed
        assert!(s.cars[0].final_speed_mps > 0.0);
    }
}

/// Car-body end, spring ∥ crush element, a shear bolt with 30 mm free travel, car-body end:
/// a chain that holds elastic energy when the bolt breaks.
fn fracture_chain() -> Vec<NodeSpec> {
    let body = |name: &str| el(name, ElementKind::CarBody { crush: vec![0.0, 0.01, 0.05, 0.2], force: vec![0.0, 1.5e6, 1.7e6, 2e6] });
    vec![
        body("front_body"),
        NodeSpec::Parallel(vec![el("spring", ElementKind::LinearSpring { k: 2e7 }), el("crush", ElementKind::Crush { force: 8e5, k: 1e9 })]),
        el("bolt", ElementKind::ShearBolt { k: 1e9, shear_force: 1.2e6, free_travel: Some(0.03), k_end: 5e8 }),
        body("rear_body"),
    ]
}

/// A bolt with free travel breaking in a chain of elastic members and a parallel crush
/// element: what the chain held is dissipated at the fracture, also when the chain settles only
/// after the step (the solve at the step's end already past the jump): the balance closes for
/// every step sequence.
#[test]
fn bolt_fracture_releases_the_chain_energy_into_the_bolt() {
    let spec = into_wall(40_000.0, 3.0, NodeSpec::Series(fracture_chain()));
    let mut all: Vec<Options> = [1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8].iter().map(|&r| dopri(r, 0.3)).collect();
    all.extend([2e-4, 1e-4, 5e-5, 2e-5].iter().map(|&dt| rk4(dt, 0.3)));
    for opts in all {
        let r = run(&spec, &opts).unwrap();
        assert!(r.events.iter().any(|e| e.kind == "bolt_fractured"));
        let s = r.summary();
        assert!(s.max_abs_balance_error < 1e-6, "{:?} rtol {}: balance {}", opts.method, opts.rtol, s.max_abs_balance_error);
    }
}

/// The rubber's switches (knots, the turn, the neutral line meeting a curve) end a
/// Dormand–Prince step on the step's own interpolant, the stages having followed the frozen
/// laws: no step is taken twice (RK4 takes them again), and the results are those of a fine
/// fixed step.
#[test]
fn rubber_switches_end_steps_without_a_second_try() {
    let spec = into_wall(20_000.0, 1.5, rubber("rubber"));
    let fine = run(&spec, &rk4(1e-5, 0.4)).unwrap();
    let fs = fine.summary();
    for o in [dopri(1e-7, 0.4), rk4(2e-4, 0.4)] {
        let r = run(&spec, &o).unwrap();
        let s = r.summary();
        assert!(r.stats.events_located >= 8, "{:?}: {} events", o.method, r.stats.events_located);
        if o.method == Method::Dopri5 {
            assert_eq!(r.stats.event_steps, 0, "steps taken twice");
        }
        assert!(rel(s.interfaces[0].peak_force_n, fs.interfaces[0].peak_force_n) < 1e-5);
        assert!(rel(s.elements[0].max_deflection_m, fs.elements[0].max_deflection_m) < 1e-5);
        assert!(rel(s.final_kinetic_j, fs.final_kinetic_j) < 1e-5, "{} vs {}", s.final_kinetic_j, fs.final_kinetic_j);
        assert!(s.max_abs_balance_error < 1e-7, "balance {}", s.max_abs_balance_error);
    }
}

/// A tube that triggered long before and a bolt that breaks later in the same chain: what the
/// chain releases at the fracture goes to the bolt, whatever the step sequence (it once went
/// to the tube, or to the spring of a parallel group, depending on where the solve found the
/// jump).
#[test]
fn the_chain_energy_released_at_a_fracture_goes_to_the_bolt_for_every_step_sequence() {
    let mut chain = vec![tube("tube", 1.0e6, 0.8e6, 0.02)];
    chain.extend(fracture_chain());
    let spec = into_wall(40_000.0, 3.0, NodeSpec::Series(chain));
    let mut all: Vec<Options> = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8].iter().map(|&r| dopri(r, 0.3)).collect();
    all.extend([2e-4, 1e-4, 2e-5].iter().map(|&dt| rk4(dt, 0.3)));
    let mut split: Vec<[f64; 3]> = Vec::new();
    for opts in all {
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        let diss = |n: &str| s.elements.iter().find(|x| x.name.ends_with(n)).map(|x| x.dissipated_j).unwrap();
        assert!(diss("spring").abs() < 1.0, "{:?}: the spring dissipates {} J", opts.method, diss("spring"));
        assert!(s.max_abs_balance_error < 1e-6);
        split.push([diss("tube"), diss("bolt"), diss("crush")]);
    }
    for x in &split {
        for k in 0..3 {
            assert!(rel(x[k], split[0][k]) < 1e-3, "{split:?}");
        }
    }
    // the bolt took the bodies' and the spring's elastic energy at the fracture
    assert!(split[0][1] > 10e3, "{split:?}");
}

/// A rubber whose unloading curve is flat at zero force, in series with another: the chain
/// chatters about zero force with thousands of switches. Dormand–Prince stays within 1e-5 of
/// a fine RK4 run on the rebound energy (the flat stretch keeps its ordinary law in the stages;
/// this case is the frozen laws' least accurate: about 3e-6 at rtol 1e-5).
#[test]
fn a_chain_chattering_about_zero_force_stays_accurate() {
    let flat = el(
        "flat",
        ElementKind::RubberBuffer {
            deflection: vec![0.0, 0.01, 0.02, 0.03, 0.05, 0.06, 0.08],
            loading: vec![10e3, 100e3, 200e3, 310e3, 500e3, 640e3, 1000e3],
            unloading: vec![0.0, 0.0, 0.0, 60e3, 120e3, 200e3, 300e3],
            k_eq: 5e7,
            k_solid: 1e9,
            k_tension: 1e6,
        },
    );
    let spec = into_wall(30_000.0, 1.8, NodeSpec::Series(vec![flat, rubber("rubber")]));
    let fine = run(&spec, &rk4(2e-6, 0.5)).unwrap();
    let fs = fine.summary();
    for rtol in [1e-5, 1e-7] {
        let r = run(&spec, &dopri(rtol, 0.5)).unwrap();
        let s = r.summary();
        assert!(rel(s.final_kinetic_j, fs.final_kinetic_j) < 1e-5, "rtol {rtol}: {} vs {}", s.final_kinetic_j, fs.final_kinetic_j);
        assert!(rel(s.interfaces[0].peak_force_n, fs.interfaces[0].peak_force_n) < 1e-6);
        assert!(s.max_abs_balance_error < 1e-6);
    }
}

/// A rubber whose unloading curve is flat at zero force, in series with a tube that has
/// flowed: on its neutral line's lower end the rubber's own inverse law jumps to the other end
/// of the flat stretch, which is not on the line. The chain's states must not be taken from
/// there (the deflections would not add up and energy would appear from nothing): with that
/// wrong, dopri5 ended with balance errors of −2.2e-2 (rtol 1e-3) and −3.2e-2 (1e-6).
#[test]
fn a_flat_stretch_at_zero_force_behind_a_flowed_tube_keeps_the_balance() {
    let flat = el(
        "rubber",
        ElementKind::RubberBuffer {
            deflection: vec![0.0, 0.08, 0.14],
            loading: vec![0.0, 2.6e6, 2.66e6],
            unloading: vec![0.0, 0.0, 6.8e5],
            k_eq: 1.7e8,
            k_solid: 1e9,
            k_tension: 1e6,
        },
    );
    let tube = el("tube", ElementKind::DeformationTube { k: 5e7, trigger_force: 6e5, plateau_stroke: vec![0.0, 0.2], plateau_force: vec![4e5, 4e5] });
    let spec = into_wall(10_000.0, 2.0, NodeSpec::Series(vec![flat, tube]));
    for rtol in [1e-3, 1e-6] {
        let s = run(&spec, &dopri(rtol, 1.0)).unwrap().summary().clone();
        assert!(s.max_abs_balance_error < 1e-5, "rtol {rtol}: balance error {:e}", s.max_abs_balance_error);
        assert!(s.elements[1].max_deflection_m > 0.03, "the tube flowed: {}", s.elements[1].max_deflection_m);
    }
}

/// A rubber buffer with a preload: its curves start at 20 kN (loading) and 15 kN (unloading).
fn preloaded_rubber() -> NodeSpec {
    el(
        "preloaded",
        ElementKind::RubberBuffer {
            deflection: vec![0.0, 0.05, 0.1],
            loading: vec![20e3, 100e3, 400e3],
            unloading: vec![15e3, 50e3, 200e3],
            k_eq: 2e7,
            k_solid: 5e9,
            k_tension: 1e6,
        },
    )
}

/// A preloaded rubber buffer (its curves start above zero force) in series: at rest, its
/// preload pushes the other members, so the chain settles at t = 0 before the cars move. The
/// energy it releases there is dissipated by the rubber, and the balance closes from the
/// first instant (it was off by 2.0e-3 with a spring, 9e-3 with a second rubber).
#[test]
fn a_preloaded_rubber_in_series_keeps_the_balance_from_the_start() {
    for other in [el("spring", ElementKind::LinearSpring { k: 1e7 }), rubber("rubber")] {
        let spec = into_wall(10_000.0, 1.0, NodeSpec::Series(vec![preloaded_rubber(), other]));
        for o in [dopri(1e-6, 0.3), rk4(1e-5, 0.3)] {
            let r = run(&spec, &Options { output_dt: Some(1e-3), ..o }).unwrap();
            let s = r.summary();
            assert!(s.max_abs_balance_error < 1e-6, "{:?}: balance error {:e}", o.method, s.max_abs_balance_error);
            // the settle at t = 0 moved the members: the preloaded rubber dissipated the release
            let n = r.elem_names.len();
            let (work, stored) = (r.elem_work[0], r.elem_stored[0]);
            assert!(r.elem_defl[0] < 0.0 && work - stored > 0.0, "rubber at t = 0: deflection {}, work {work}, stored {stored}", r.elem_defl[0]);
            assert!((r.elem_work[..n].iter().sum::<f64>()).abs() < 1e-9, "the members' works at t = 0 add up to the interface's (zero)");
        }
    }
}

/// With no initial energy (standing cars) the balance error stays a finite figure: it is
/// relative to at least a joule (it was −1.9e285 for the preloaded rubber here).
#[test]
fn a_model_without_initial_energy_has_a_finite_balance_error() {
    let spec = into_wall(10_000.0, 0.0, NodeSpec::Series(vec![preloaded_rubber(), el("spring", ElementKind::LinearSpring { k: 1e7 })]));
    let s = run(&spec, &dopri(1e-6, 0.1)).unwrap().summary().clone();
    assert_eq!(s.initial_energy_j, 0.0);
    assert!(s.max_abs_balance_error < 1e-6, "{:e}", s.max_abs_balance_error);
}

/// A braked car at rest, pushed through a spring and a tube that triggers just below the car's
/// static friction limit: the car must never move. The stages continue the tube's elastic line
/// past its trigger, so in some of them the push exceeds the limit and the car slips; the
/// state at the trigger came out of the step's interpolant with the car stuck at 5.2e-5 m/s,
/// and it crept on for ever (balance error 2.7e-5 at 1 s, growing). Such a step is now taken
/// again on the ordinary laws, as when a frozen law leaves its range.
#[test]
fn a_stuck_car_stands_still() {
    let limit = 0.2 * 40_000.0 * 9.81;
    let mut friction = std::collections::BTreeMap::new();
    friction.insert("brake".to_string(), FrictionSpec { speed: vec![0.0, 100.0], mu: vec![0.2, 0.2], static_mu: None });
    let spec = ModelSpec {
        name: "stuck".into(),
        gravity: 9.81,
        cars: vec![car("c0", 30_000.0, 2.0), CarSpec { name: "c1".into(), train: "A".into(), mass: 40_000.0, velocity: 0.0, braked: true, friction: Some("brake".into()) }],
        friction,
        interfaces: vec![iface("i", "c0", "c1", NodeSpec::Series(vec![el("spring", ElementKind::LinearSpring { k: 2e7 }), tube("tube", 0.99 * limit, 0.4 * limit, 2.0)]))],
    };
    for o in [dopri(1e-3, 1.0), dopri(1e-6, 1.0), rk4(1e-4, 1.0)] {
        let r = run(&spec, &Options { output_dt: None, ..o.clone() }).unwrap();
        let still = (0..r.time.len()).all(|k| r.car_u[2 * k + 1] == 0.0 && r.car_v[2 * k + 1] == 0.0);
        assert!(still, "{:?} rtol {}: the braked car moved", o.method, o.rtol);
        assert!(r.summary().max_abs_balance_error < 1e-6, "{:e}", r.summary().max_abs_balance_error);
        assert!(r.events.iter().any(|e| e.kind == "tube_triggered"));
    }
}

/// A hydraulic buffer in series with a stiff spring (a stiff massless chain: its stroke rate
/// swings from step to step at rtol 1e-3). Its work is a quadrature that the error control
/// holds against the work done in each step: at rtol 1e-3 the buffer's work ended at
/// 174.2 kJ against 208.5 kJ and the balance 16 % off when it was held only against the work
/// done so far.
#[test]
fn a_hydraulic_buffer_behind_a_stiff_spring_keeps_its_work_at_loose_tolerance() {
    let hyd = el(
        "hyd",
        ElementKind::HydraulicBuffer {
            stroke: vec![0.0, 0.128, 0.226, 0.281],
            velocity: vec![0.0, 0.789, 0.906],
            force: vec![vec![97.8e3, 97.8e3, 321.1e3, 321.1e3], vec![387.9e3, 325.6e3, 455.4e3, 525.6e3], vec![414.2e3, 372.5e3, 457.6e3, 560.1e3]],
            return_damping: 1e6,
            extrapolation: couplersim_core::element::Extrapolation::Linear,
        },
    );
    let spec = into_wall(40_000.0, 3.23, NodeSpec::Series(vec![hyd, el("spring", ElementKind::LinearSpring { k: 1e8 })]));
    let fine = run(&spec, &rk4(1e-5, 1.0)).unwrap().summary().elements[0].work_j;
    for locate_events in [true, false] {
        let s = run(&spec, &Options { locate_events, ..dopri(1e-3, 1.0) }).unwrap().summary().clone();
        assert!(s.max_abs_balance_error < 2e-3, "locate_events {locate_events}: balance error {:e}", s.max_abs_balance_error);
        assert!(rel(s.elements[0].work_j, fine) < 1e-3, "locate_events {locate_events}: work {} against {fine}", s.elements[0].work_j);
    }
}

/// The stiffness test: a damper against a stiff spring relaxes with a time constant of
/// c/k = 0.1 ms, and the steps sit on the boundary of Dormand–Prince's stability region
/// (about 0.3 ms) at any tolerance (known issue 1); against a soft spring (20 ms) they do not.
#[test]
fn the_stiffness_test_finds_a_damper_against_a_stiff_spring() {
    let chain = |k: f64| into_wall(80_000.0, 1.5, NodeSpec::Series(vec![el("hyd", hydraulic_linear(50e3, 2e5)), el("spring", ElementKind::LinearSpring { k })]));
    for rtol in [1e-3, 1e-6] {
        let stats = run(&chain(2e9), &dopri(rtol, 1.0)).unwrap().stats;
        let from = stats.stiff_from_s.expect("found stiff");
        assert!(from < 0.05, "rtol {rtol}: stiff from {from} s");
        assert_eq!(stats.stiff_at.as_deref(), Some("interface 'wall'"));
        assert!(stats.stiff_steps > stats.steps / 3, "rtol {rtol}: {} stiff steps of {}", stats.stiff_steps, stats.steps);
        let soft = run(&chain(1e7), &dopri(rtol, 1.0)).unwrap().stats;
        assert_eq!((soft.stiff_steps, soft.stiff_from_s), (0, None), "rtol {rtol}: soft spring");
    }
    // RK4 takes no such test
    assert_eq!(run(&chain(2e9), &rk4(1e-5, 0.1)).unwrap().stats.stiff_from_s, None);
    // a car behind pushing through a soft spring: the stiff interface is still the one named
    let mut two = chain(2e9);
    two.cars.insert(0, car("a", 40_000.0, 1.5));
    two.interfaces.insert(0, iface("a-m", "a", "m", el("soft", ElementKind::LinearSpring { k: 2e7 })));
    assert_eq!(run(&two, &dopri(1e-3, 1.0)).unwrap().stats.stiff_at.as_deref(), Some("interface 'wall'"));
}

/// A soft rubber leaving its stiff solid block behind a gap: the commit at its switch,
/// taken from the step's interpolant, kept an interface work 3.1 J off the elements' works
/// (balance error 1.5e-4, against 3e-7 with a spring instead of the gap) while the works'
/// error was held only against the works done so far.
#[test]
fn a_rubber_leaving_its_solid_block_behind_a_gap_keeps_the_balance() {
    let r = || {
        el(
            "rubber",
            ElementKind::RubberBuffer { deflection: vec![0.0, 0.04, 0.05], loading: vec![0.0, 40.0, 50.0], unloading: vec![0.0, 20.0, 30.0], k_eq: 5e4, k_solid: 5e8, k_tension: 1e6 },
        )
    };
    let two = |first: NodeSpec| ModelSpec {
        name: "gap".into(),
        gravity: 9.81,
        cars: vec![car("a", 10_000.0, 2.0), car("b", 40_000.0, 0.0)],
        friction: Default::default(),
        interfaces: vec![iface("i", "a", "b", NodeSpec::Series(vec![first, r()]))],
    };
    let o = Options { atol: 1e-9, ..dopri(1e-6, 0.1) };
    for first in [el("gap", ElementKind::Gap { gap: 0.0, k: 1e8 }), el("spring", ElementKind::LinearSpring { k: 1e8 })] {
        let s = run(&two(first), &o).unwrap().summary().clone();
        assert!(s.max_abs_balance_error < 2e-6, "{}: balance error {:e}", s.elements[0].name, s.max_abs_balance_error);
    }
}

/// A hydraulic buffer driven onto its end stop, in series with a spring: the stop carries the
/// chain's force, and so does the buffer's reported force. Before, a buffer held at rest
/// reported its static force instead: 200 kN here at t = 0 with the chain unloaded, and in
/// the hydraulic rig test at 12 km/h 29.1 kN on its end stop while the chain carried
/// 35926 kN (its peak 5759 kN).
#[test]
fn a_hydraulic_buffer_at_its_end_stop_carries_the_chain_force() {
    let spec = into_wall(80_000.0, 3.0, NodeSpec::Series(vec![el("hydraulic", hydraulic_linear(2e5, 1e5)), el("spring", ElementKind::LinearSpring { k: 1e7 })]));
    for opts in [dopri(1e-6, 1.0), rk4(1e-4, 1.0)] {
        let r = run(&spec, &opts).unwrap();
        let s = r.summary();
        assert!(s.elements[0].max_deflection_m >= 0.5 - 1e-9, "the buffer reached its end stop: {}", s.elements[0].max_deflection_m);
        let n = r.elem_names.len();
        for i in 0..r.n_samples() {
            let (a, b) = (r.elem_force[i * n], r.elem_force[i * n + 1]);
            assert!((a - b).abs() <= 1e-6 * b.abs().max(1e3), "t = {}: buffer {a} N, spring {b} N", r.time[i]);
        }
        assert!(rel(s.elements[0].peak_force_n, s.interfaces[0].peak_force_n) < 1e-9, "{} vs {}", s.elements[0].peak_force_n, s.interfaces[0].peak_force_n);
        assert!(s.max_abs_balance_error < 1e-6, "{:e}", s.max_abs_balance_error);
    }
}
