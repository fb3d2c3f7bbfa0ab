//! Prints the measured error of every closed-form verification case for both solvers
//! (the same cases as tests/closed_form.rs and tests/history.rs).
//! Run: cargo run --release -p couplersim-core --example verification_report
#[path = "../tests/common/mod.rs"]
mod common;
use common::*;
use couplersim_core::*;
use std::f64::consts::PI;

fn main() {
    let solvers = |t: f64| [("rk4 dt=1e-4", rk4(1e-4, t)), ("dopri5 rtol=1e-8", dopri(1e-8, t))];
    println!("| case | solver | quantity | simulated | exact | rel. error | max balance error |");
    println!("| --- | --- | --- | ---: | ---: | ---: | ---: |");
    let row = |case: &str, sol: &str, q: &str, sim: f64, exact: f64, bal: f64| {
        println!("| {case} | {sol} | {q} | {sim:.6e} | {exact:.6e} | {:.1e} | {bal:.1e} |", ((sim - exact) / exact).abs());
    };
    // spring
    let (m, k, v0) = (20_000.0, 2.0e7, 2.0);
    for (n, o) in solvers(0.2) {
        let r = run(&into_wall(m, v0, el("spring", ElementKind::Gap { gap: 0.0, k })), &o).unwrap();
        let s = r.summary();
        let b = s.max_abs_balance_error;
        row("mass into wall, linear spring", n, "peak force N", s.interfaces[0].peak_force_n, v0 * (k * m).sqrt(), b);
        let sep = r.events.iter().find(|e| e.kind == "separation").unwrap().time_s;
        row("mass into wall, linear spring", n, "contact time s", sep, PI * (m / k).sqrt(), b);
        row("mass into wall, linear spring", n, "rebound speed m/s", -s.cars[0].final_speed_mps, v0, b);
    }
    // crush
    let (m, v0, f, k) = (20_000.0, 3.0, 500e3, 1e10);
    for (n, o) in solvers(0.3) {
        let r = run(&into_wall(m, v0, el("crush", ElementKind::Crush { force: f, k })), &o).unwrap();
        let s = r.summary();
        let ke = 0.5 * m * v0 * v0;
        row("rigid-plastic crush", n, "stroke m", s.elements[0].max_deflection_m, ke / f + f / (2.0 * k), s.max_abs_balance_error);
        let t_stop = r.time.iter().zip(&r.car_v).find(|(_, &v)| v <= 0.0).map(|(t, _)| *t).unwrap();
        row("rigid-plastic crush", n, "time to stop s (first step with v<=0)", t_stop, m * v0 / f, s.max_abs_balance_error);
    }
    // two masses
    let (m1, m2, v0, f) = (30_000.0, 50_000.0, 4.0, 400e3);
    let spec = ModelSpec {
        name: "two".into(),
        gravity: 9.81,
        cars: vec![car("a", m1, v0), car("b", m2, 0.0)],
        friction: Default::default(),
        interfaces: vec![iface("ab", "a", "b", el("crush", ElementKind::Crush { force: f, k: 1e11 }))],
    };
    for (n, o) in solvers(0.5) {
        let s = run(&spec, &o).unwrap().summary().clone();
        row("two masses, constant force", n, "common speed m/s", s.cars[1].final_speed_mps, m1 * v0 / (m1 + m2), s.max_abs_balance_error);
        row("two masses, constant force", n, "absorbed J", s.elements[0].dissipated_j, 0.5 * m1 * m2 / (m1 + m2) * v0 * v0, s.max_abs_balance_error);
    }
    // damper
    let (m, v0, c) = (10_000.0, 2.0, 2e5);
    for (n, o) in solvers(12.0 * m / c) {
        let s = run(&into_wall(m, v0, el("damper", ElementKind::LinearDamper { c })), &o).unwrap().summary().clone();
        row("linear damper", n, "stroke at t = 12 m/c, m", s.cars[0].final_displacement_m, m * v0 / c * (1.0 - (-12.0f64).exp()), s.max_abs_balance_error);
    }
    // braked car
    let (m, v0, mu, g) = (40_000.0, 5.0, 0.15, 9.81);
    let mut cc = car("c", m, v0);
    cc.braked = true;
    cc.friction = Some("brake".into());
    let spec = ModelSpec { name: "slide".into(), gravity: g, cars: vec![cc], friction: friction_const(mu), interfaces: vec![] };
    for (n, mut o) in solvers(5.0) {
        o.output_dt = Some(0.01);
        let r = run(&spec, &o).unwrap();
        let s = r.summary();
        row("braked car sliding to rest", n, "distance m", s.cars[0].final_displacement_m, v0 * v0 / (2.0 * mu * g), s.max_abs_balance_error);
        let st = r.events.iter().find(|e| e.kind == "car_stuck").unwrap().time_s;
        row("braked car sliding to rest", n, "stop time s", st, v0 / (mu * g), s.max_abs_balance_error);
    }
}
