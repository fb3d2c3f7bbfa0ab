//! Timing harness for issue 5: runs a model JSON (the core's serde form, e.g. the heavy
//! collision dumped from Python) with the two B1 settings of `couplersim bench` (dopri5
//! rtol 1e-3 atol 1e-9, RK4 dt 0.4 ms; output every 1 ms, 5 s) N times each and prints the
//! median wall time, the solver counters, the time per rhs evaluation and the energy figures.
//!
//! Usage: cargo run --release --example bench_heavy -- MODEL.json [N] [dopri5|rk4|both]
//! Environment: RTOL sets the dopri5 rtol (default 1e-3), H_MAX its largest step, RK4_DT=seconds the RK4 step (default 4e-4),
//! KINK_MIN sets kink_min_change (default: automatic), NO_KINKS=1 runs with locate_kinks = false, NO_EVENTS=1 with locate_events = false,
//! SUMMARY=1 keeps only the summary (no time series: `simulate_with(.., false, ..)`, as a batch of summaries),
//! ONE_THREAD=1 evaluates the output samples on the stepping thread (`simulate_with(.., true, ..)`; else `simulate`).
use couplersim_core::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let spec: ModelSpec = serde_json::from_str(&std::fs::read_to_string(&args[1]).expect("model file")).expect("model JSON");
    let n: usize = args.get(2).map(|s| s.parse().expect("N")).unwrap_or(5);
    let which = args.get(3).map(|s| s.as_str()).unwrap_or("both");
    let model = Model::compile(&spec).expect("model compiles");
    let kinks = std::env::var("NO_KINKS").is_err();
    let events = std::env::var("NO_EVENTS").is_err();
    let series = std::env::var("SUMMARY").is_err();
    let one_thread = std::env::var("ONE_THREAD").is_ok();
    let kink_min_change = std::env::var("KINK_MIN").ok().map(|s| s.parse().expect("KINK_MIN"));
    let base = Options { t_end: 5.0, output_dt: Some(1e-3), locate_kinks: kinks, kink_min_change, locate_events: events, ..Default::default() };
    let mut cases = Vec::new();
    if which != "rk4" {
        let rtol: f64 = std::env::var("RTOL").ok().map(|s| s.parse().expect("RTOL")).unwrap_or(1e-3);
        let h_max: f64 = std::env::var("H_MAX").ok().map(|s| s.parse().expect("H_MAX")).unwrap_or(Options::default().h_max);
        cases.push(("dopri5", Options { method: Method::Dopri5, rtol, atol: 1e-9, h_max, ..base.clone() }));
    }
    if which != "dopri5" {
        let dt: f64 = std::env::var("RK4_DT").ok().map(|s| s.parse().expect("RK4_DT")).unwrap_or(4e-4);
        cases.push(("rk4", Options { method: Method::Rk4, dt, ..base.clone() }));
    }
    for (label, o) in cases {
        let mut walls = Vec::new();
        let mut last = None;
        for _ in 0..n {
            let t0 = std::time::Instant::now();
            let r = if series && !one_thread { simulate(&model, &o, &mut |_| true) } else { simulate_with(&model, &o, series, &mut |_| true) }.expect("run");
            walls.push(t0.elapsed().as_secs_f64());
            last = Some(r);
        }
        walls.sort_by(|a, b| a.total_cmp(b));
        let med = walls[walls.len() / 2];
        let r = last.unwrap();
        let s = r.summary();
        let st = &r.stats;
        println!(
            "{label}: median {:.1} ms (min {:.1}) | steps {} rejected {} event_steps {} unfrozen {} events {} free turns {} rhs {} ({:.2} us/rhs) | \
             couplers {:.3} kJ bodies {:.3} kJ friction {:.3} kJ final KE {:.3} kJ | balance {:.3e} max {:.3e}",
            med * 1e3,
            walls[0] * 1e3,
            st.steps,
            st.rejected,
            st.event_steps,
            st.unfrozen_steps,
            st.events_located,
            st.free_turns,
            st.rhs_evaluations,
            med * 1e6 / st.rhs_evaluations as f64,
            s.absorbed_couplers_j / 1e3,
            s.absorbed_car_bodies_j / 1e3,
            s.friction_j / 1e3,
            s.final_kinetic_j / 1e3,
            s.balance_error,
            s.max_abs_balance_error
        );
    }
}
