//! Accuracy check for issue 5: energy categories of a model JSON (the heavy collision) at the
//! scenario's RK4 dt 0.1 ms and the two B1 settings, printed to 10 significant digits, so that
//! a changed core can be compared with the previous one.
//!
//! Usage: cargo run --release --example figures_heavy -- MODEL.json
use couplersim_core::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let spec: ModelSpec = serde_json::from_str(&std::fs::read_to_string(&args[1]).expect("model file")).expect("model JSON");
    let model = Model::compile(&spec).expect("model compiles");
    let base = Options { t_end: 5.0, output_dt: Some(1e-3), ..Default::default() };
    for (label, o) in [
        ("rk4 dt 0.1 ms", Options { method: Method::Rk4, dt: 1e-4, ..base.clone() }),
        ("rk4 dt 0.4 ms", Options { method: Method::Rk4, dt: 4e-4, ..base.clone() }),
        ("dopri5 rtol 1e-3", Options { method: Method::Dopri5, rtol: 1e-3, atol: 1e-9, ..base.clone() }),
        ("dopri5 rtol 1e-6", Options { method: Method::Dopri5, rtol: 1e-6, atol: 1e-9, ..base.clone() }),
    ] {
        let r = simulate(&model, &o, &mut |_| true).expect("run");
        let s = r.summary();
        println!(
            "{label}: couplers {:.10e} bodies {:.10e} friction {:.10e} final_ke {:.10e} stored {:.10e} balance {:.3e} max {:.3e}",
            s.absorbed_couplers_j, s.absorbed_car_bodies_j, s.friction_j, s.final_kinetic_j, s.stored_elastic_final_j, s.balance_error, s.max_abs_balance_error
        );
    }
}
