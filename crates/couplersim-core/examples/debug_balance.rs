// scratch diagnostics (not part of the suite)
#[path = "../tests/common/mod.rs"]
mod common;
use common::*;
use couplersim_core::*;
fn main() {
    let which = std::env::args().nth(1).unwrap_or("rubber".into());
    let spec = match which.as_str() {
        "rubber" => into_wall(20_000.0, 1.5, rubber("rubber")),
        "joint" => into_wall(20_500.0, 14.7/3.6, NodeSpec::Series(vec![rubber("rubber"), tube("tube", 900e3, 800e3, 0.4)])),
        "train" => {
            let mut cars = Vec::new();
            for i in 0..5 { cars.push(CarSpec { name: format!("A{i}"), train: "A".into(), mass: 45_000.0, velocity: 15.0 / 3.6, braked: false, friction: None }); }
            for i in 0..5 { cars.push(CarSpec { name: format!("B{i}"), train: "B".into(), mass: 45_000.0, velocity: 0.0, braked: true, friction: Some("brake".into()) }); }
            let mut interfaces = Vec::new();
            let coupler = || NodeSpec::Series(vec![rubber("rubber"), tube("tube", 900e3, 800e3, 0.3)]);
            for i in 0..4 {
                interfaces.push(iface(&format!("A{i}-A{}", i + 1), &format!("A{i}"), &format!("A{}", i + 1), coupler()));
                interfaces.push(iface(&format!("B{i}-B{}", i + 1), &format!("B{i}"), &format!("B{}", i + 1), coupler()));
            }
            interfaces.push(iface("A4-B0", "A4", "B0", NodeSpec::Series(vec![el("contact", ElementKind::Gap { gap: 0.0, k: 5e9 }), rubber("rubber_a"), rubber("rubber_b")])));
            ModelSpec { name: "5+5".into(), gravity: 9.81, cars, friction: friction_const(0.15), interfaces }
        }
        "overshoot" => into_wall(45_000.0, 2.5, NodeSpec::Series(vec![
            el("spring", ElementKind::LinearSpring { k: 2e7 }),
            el("tube", ElementKind::DeformationTube { k: 4e8, trigger_force: 1.3e6, plateau_stroke: vec![0.0, 0.1, 0.2], plateau_force: vec![1e6, 1.02e6, 1.05e6] }),
        ])),
        _ => panic!(),
    };
    let t_end: f64 = std::env::args().nth(2).map(|x| x.parse().unwrap()).unwrap_or(0.4);
    for opts in [rk4(1e-4, t_end), dopri(1e-7, t_end)] {
        let r = run(&spec, &opts).unwrap();
        println!("{:?} steps {} events_located {} max balance {:e}", opts.method, r.stats.steps, r.stats.events_located, r.summary().max_abs_balance_error);
        let ne = r.elem_names.len();
        for e in &r.events { println!("  event {:.6} {} {}", e.time_s, e.kind, e.location); }
        let mut last = 0.0;
        for (i, t) in r.time.iter().enumerate() {
            let e = r.e_balance_error[i];
            if (e - last).abs() > 2e-6 {
                println!("  t={t:.6} err={e:.3e} d={:.6} f={:.1} br={} ke={:.2} wi={:.3} wc={:.3}", r.elem_defl[i*ne], r.elem_force[i*ne], r.elem_branch[i*ne], r.e_kinetic[i], r.e_interfaces[i], r.e_couplers[i]);
                last = e;
            }
        }
    }
}
