//! Helpers for building small models in tests.
#![allow(dead_code)]
use couplersim_core::*;

pub fn el(name: &str, kind: ElementKind) -> NodeSpec {
    NodeSpec::Element(ElementSpec { name: name.into(), category: Category::Coupler, model: kind })
}

pub fn car(name: &str, mass: f64, v: f64) -> CarSpec {
    CarSpec { name: name.into(), train: "A".into(), mass, velocity: v, braked: false, friction: None }
}

pub fn iface(name: &str, rear: &str, front: &str, assembly: NodeSpec) -> InterfaceSpec {
    InterfaceSpec { name: name.into(), rear: rear.into(), front: front.into(), assembly }
}

/// One car running into the wall through `assembly`.
pub fn into_wall(mass: f64, v: f64, assembly: NodeSpec) -> ModelSpec {
    ModelSpec {
        name: "into_wall".into(),
        gravity: 9.81,
        cars: vec![car("m", mass, v)],
        friction: Default::default(),
        interfaces: vec![iface("wall", "m", WALL, assembly)],
    }
}

pub fn rk4(dt: f64, t_end: f64) -> Options {
    Options { method: Method::Rk4, dt, t_end, output_dt: None, ..Default::default() }
}

pub fn dopri(rtol: f64, t_end: f64) -> Options {
    Options { method: Method::Dopri5, rtol, atol: rtol * 1e-3, t_end, output_dt: None, ..Default::default() }
}

pub fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// (time, value) at the sample with the largest value of series `v` (row-major, width w, column k)
pub fn argmax(r: &SimResult, v: &[f64], w: usize, k: usize) -> (f64, f64) {
    let mut best = (0.0, f64::NEG_INFINITY);
    for (i, &t) in r.time.iter().enumerate() {
        let x = v[i * w + k];
        if x > best.1 {
            best = (t, x);
        }
    }
    best
}

/// A rubber buffer with a 100 mm stroke: loading to 1000 kN, unloading at about 30 % of it.
pub fn rubber(name: &str) -> NodeSpec {
    let d = vec![0.0, 0.02, 0.04, 0.06, 0.08, 0.1];
    let load: Vec<f64> = vec![0.0, 100e3, 220e3, 380e3, 620e3, 1000e3];
    let unload: Vec<f64> = load.iter().map(|f| 0.3 * f).collect();
    el(name, ElementKind::RubberBuffer { deflection: d, loading: load, unloading: unload, k_eq: 2e8, k_solid: 5e9, k_tension: 5e8 })
}

pub fn tube(name: &str, trigger: f64, plateau: f64, stroke: f64) -> NodeSpec {
    el(
        name,
        ElementKind::DeformationTube { k: 2e9, trigger_force: trigger, plateau_stroke: vec![0.0, stroke], plateau_force: vec![plateau, plateau] },
    )
}

/// A hydraulic buffer with breakaway force f0 and damping c: F = f0 + c·v at any stroke up to
/// 0.5 m (linear beyond the last velocity), returning with 1e5 N·s/m.
pub fn hydraulic_linear(f0: f64, c: f64) -> ElementKind {
    ElementKind::HydraulicBuffer {
        stroke: vec![0.0, 0.5],
        velocity: vec![0.0, 1.0, 2.0],
        force: vec![vec![f0, f0], vec![f0 + c, f0 + c], vec![f0 + 2.0 * c, f0 + 2.0 * c]],
        return_damping: 1e5,
        extrapolation: couplersim_core::element::Extrapolation::Linear,
    }
}

pub fn friction_const(mu: f64) -> std::collections::BTreeMap<String, FrictionSpec> {
    let mut f = std::collections::BTreeMap::new();
    f.insert("brake".to_string(), FrictionSpec { speed: vec![0.0, 100.0], mu: vec![mu, mu], static_mu: None });
    f
}
