//! Which knots of the tabulated curves the solver lands on (`Options::kink_min_change`): every
//! knot that bends a curve by more than the threshold, none that bends it less, and the results
//! do not depend on the choice beyond the tolerance.
mod common;
use common::*;
use couplersim_core::*;

/// A rubber buffer whose curves are a smooth law sampled at 41 knots: F = k·d·(1 + d/d0), each
/// knot bending the curve by 1 % or less.
fn fine_rubber() -> NodeSpec {
    let d: Vec<f64> = (0..=40).map(|i| 0.1 * i as f64 / 40.0).collect();
    let load: Vec<f64> = d.iter().map(|&x| 5e6 * x * (1.0 + x / 0.5)).collect();
    let unload: Vec<f64> = load.iter().map(|f| 0.3 * f).collect();
    el(
        "rubber",
        ElementKind::RubberBuffer {
            deflection: d,
            loading: load,
            unloading: unload,
            k_eq: 2e8,
            k_solid: 5e9,
            k_tension: 5e8,
        },
    )
}

fn with_kinks(mut o: Options, c: Option<f64>) -> Options {
    o.kink_min_change = c;
    o
}

#[test]
fn knots_that_barely_bend_the_curve_are_left_to_the_error_control() {
    // 20 t at 1.2 m/s: about three quarters of the 100 mm stroke, 20 knots or more on the way in
    let spec = into_wall(20_000.0, 1.2, fine_rubber());
    let every = run(&spec, &with_kinks(dopri(1e-3, 0.3), Some(0.0))).unwrap();
    let auto = run(&spec, &with_kinks(dopri(1e-3, 0.3), None)).unwrap();
    let (se, sa) = (every.summary(), auto.summary());
    let knots_in = (0..=40)
        .filter(|&i| 0.1 * i as f64 / 40.0 < se.elements[0].max_deflection_m)
        .count() as u64
        - 1;
    assert!(knots_in >= 20, "{knots_in}");
    // every knot, on the way in and out: at least one located switch per knot passed
    assert!(
        every.stats.events_located >= knots_in,
        "{} events for {knots_in} knots",
        every.stats.events_located
    );
    // at rtol 1e-3 (threshold √rtol ≈ 3 %) none of them
    assert!(
        auto.stats.events_located + knots_in <= every.stats.events_located,
        "{} vs {}",
        auto.stats.events_located,
        every.stats.events_located
    );
    assert!(auto.stats.steps < every.stats.steps);
    // the same answer within the tolerance
    assert!(rel(sa.interfaces[0].peak_force_n, se.interfaces[0].peak_force_n) < 1e-3);
    assert!(
        rel(
            sa.elements[0].max_deflection_m,
            se.elements[0].max_deflection_m
        ) < 1e-3
    );
    assert!(
        rel(sa.final_kinetic_j, se.final_kinetic_j) < 1e-3,
        "{} vs {}",
        sa.final_kinetic_j,
        se.final_kinetic_j
    );
    assert!(
        sa.max_abs_balance_error < 1e-4,
        "{}",
        sa.max_abs_balance_error
    );
}

#[test]
fn a_tight_tolerance_lands_on_every_knot_again() {
    let spec = into_wall(20_000.0, 1.2, fine_rubber());
    let every = run(&spec, &with_kinks(dopri(1e-8, 0.3), Some(0.0))).unwrap();
    let auto = run(&spec, &with_kinks(dopri(1e-8, 0.3), None)).unwrap();
    assert_eq!(auto.stats.events_located, every.stats.events_located);
    assert!(
        auto.summary().max_abs_balance_error < 1e-7,
        "{}",
        auto.summary().max_abs_balance_error
    );
}

#[test]
fn knots_that_bend_the_curve_are_still_kinks() {
    // the common rubber: five segments, each knot bending the curve by 17 % or more
    let spec = into_wall(20_000.0, 1.5, rubber("rubber"));
    for o in [dopri(1e-3, 0.4), rk4(2e-4, 0.4)] {
        let every = run(&spec, &with_kinks(o.clone(), Some(0.0))).unwrap();
        let auto = run(&spec, &with_kinks(o, None)).unwrap();
        assert_eq!(auto.stats.events_located, every.stats.events_located);
        assert_eq!(
            auto.summary().final_kinetic_j,
            every.summary().final_kinetic_j
        );
    }
}

#[test]
fn kink_threshold_is_chosen_from_the_accuracy() {
    let auto = |o: Options| o.kinks();
    assert_eq!(auto(rk4(1e-4, 1.0)), Some(solver::KINK_MIN_CHANGE));
    assert!((auto(dopri(1e-6, 1.0)).unwrap() - 1e-3).abs() < 1e-12);
    assert_eq!(auto(dopri(0.5, 1.0)), Some(solver::KINK_MIN_CHANGE));
    assert_eq!(auto(with_kinks(dopri(1e-6, 1.0), Some(0.2))), Some(0.2));
    assert_eq!(
        auto(Options {
            locate_kinks: false,
            ..dopri(1e-6, 1.0)
        }),
        None
    );
    let bad = with_kinks(dopri(1e-6, 0.1), Some(-0.1));
    let e = run(&into_wall(1e3, 1.0, rubber("r")), &bad)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("solver.kink_min_change") && e.contains("-0.1"),
        "{e}"
    );
}
