//! Run a model given as JSON (the core's serde form) and print timing and the energy figures.
//! Usage: cargo run --release --example run_json -- MODEL.json [rk4|dopri5] [t_end]
use couplersim_core::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let spec: ModelSpec = serde_json::from_str(&std::fs::read_to_string(&args[1]).unwrap()).unwrap();
    let method = if args.get(2).map(|s| s.as_str()) == Some("rk4") { Method::Rk4 } else { Method::Dopri5 };
    let t_end = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(5.0);
    let locate = std::env::var("NO_EVENTS").is_err();
    let opts = Options { method, t_end, dt: 1e-4, rtol: 1e-6, atol: 1e-9, output_dt: Some(1e-2), locate_events: locate, ..Default::default() };
    let model = Model::compile(&spec).unwrap();
    let t0 = std::time::Instant::now();
    let r = simulate(&model, &opts, &mut |_| true).unwrap();
    let s = r.summary();
    println!(
        "{:?}: {:.3} s wall, steps {} rejected {} event_steps {} events {} rhs {} | couplers {:.1} kJ bodies {:.1} friction {:.1} final {:.1} err {:.2e}",
        method,
        t0.elapsed().as_secs_f64(),
        r.stats.steps,
        r.stats.rejected,
        r.stats.event_steps,
        r.stats.events_located,
        r.stats.rhs_evaluations,
        s.absorbed_couplers_j / 1e3,
        s.absorbed_car_bodies_j / 1e3,
        s.friction_j / 1e3,
        s.final_kinetic_j / 1e3,
        s.balance_error
    );
}
