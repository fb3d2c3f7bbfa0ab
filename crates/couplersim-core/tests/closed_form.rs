//! Closed-form verification cases (issue: engine verification list).
mod common;
use common::*;
use couplersim_core::*;
use std::f64::consts::PI;

/// Mass m at v0 into a wall through a linear spring k: contact lasts half a period,
/// peak force v0·sqrt(k m), rebound speed −v0.
#[test]
fn mass_into_wall_through_linear_spring() {
    let (m, k, v0) = (20_000.0, 2.0e7, 2.0);
    let gap = 0.01;
    let spec = into_wall(m, v0, el("spring", ElementKind::Gap { gap: -0.0, k }));
    let _ = gap;
    for opts in [rk4(1e-4, 0.2), dopri(1e-8, 0.2)] {
        let r = run(&spec, &opts).unwrap();
        let w = 1.0;
        let omega = (k / m).sqrt();
        let (_, fmax) = argmax(&r, &r.iface_force, 1, 0);
        let s = r.summary();
        let peak = s.interfaces[0].peak_force_n;
        let expect = v0 * (k * m).sqrt();
        assert!(rel(peak, expect) < 1e-4, "{:?}: peak {peak} vs {expect}", opts.method);
        assert!(rel(fmax, expect) < 1e-3);
        // contact time from the separation event
        let sep = r.events.iter().find(|e| e.kind == "separation").expect("separation event");
        let tc = PI / omega;
        assert!(rel(sep.time_s, tc) < 1e-4 * w, "{:?}: contact time {} vs {}", opts.method, sep.time_s, tc);
        assert!(rel(-s.cars[0].final_speed_mps, v0) < 1e-5, "rebound speed {}", s.cars[0].final_speed_mps);
        assert!(s.balance_error.abs() < 1e-6, "balance {}", s.balance_error);
    }
}
