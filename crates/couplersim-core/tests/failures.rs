//! A run that cannot go on stops with an error that says when, where and why; bad models are
//! refused at compile time with the path of the offending item.
mod common;
use common::*;
use couplersim_core::*;

fn spring_case() -> ModelSpec {
    into_wall(20_000.0, 2.0, el("spring", ElementKind::Gap { gap: 0.0, k: 2e7 }))
}

#[test]
fn step_budget_exhausted_says_when() {
    let mut o = rk4(1e-4, 0.2);
    o.max_steps = 50;
    match run(&spring_case(), &o) {
        Err(SimError::TooManySteps { time_s, steps }) => {
            assert_eq!(steps, 50);
            assert!(time_s > 0.0 && time_s < 0.2);
            let msg = SimError::TooManySteps { time_s, steps }.to_string();
            assert!(msg.contains("max_steps"), "{msg}");
        }
        other => panic!("expected TooManySteps, got {other:?}"),
    }
}

#[test]
fn step_underflow_names_the_component() {
    let mut o = dopri(1e-12, 0.2);
    o.atol = 1e-15;
    o.h_min = 1e-3;
    match run(&spring_case(), &o) {
        Err(e @ SimError::StepUnderflow { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("t = 0.0") && msg.contains("interface 'wall'"), "{msg}");
        }
        other => panic!("expected StepUnderflow, got {other:?}"),
    }
}

#[test]
fn non_finite_state_is_reported_with_its_place() {
    // a vanishing mass makes the acceleration overflow
    let spec = into_wall(1e-310, 2.0, el("spring", ElementKind::Gap { gap: 0.0, k: 2e7 }));
    match run(&spec, &rk4(1e-4, 0.01)) {
        Err(e @ SimError::NonFinite { .. }) => assert!(e.to_string().contains("car 'm'"), "{e}"),
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

#[test]
fn cancellation_through_progress_callback() {
    let model = Model::compile(&spring_case()).unwrap();
    let mut calls = 0;
    let r = simulate(&model, &rk4(1e-5, 0.2), &mut |_| {
        calls += 1;
        calls < 3
    });
    assert!(matches!(r, Err(SimError::Cancelled { .. })), "{r:?}");
}

#[test]
fn bad_models_name_the_offending_item() {
    let mut s = spring_case();
    s.cars[0].mass = -5.0;
    let e = Model::compile(&s).unwrap_err().to_string();
    assert!(e.contains("cars[0].mass") && e.contains("-5"), "{e}");

    // a collapse curve whose last segment falls is continued down to zero force and below
    let mut s = spring_case();
    s.interfaces[0].assembly = el("body", ElementKind::CarBody { crush: vec![0.0, 0.01, 0.05], force: vec![0.0, 2e6, 1.2e6] });
    let e = Model::compile(&s).unwrap_err().to_string();
    assert!(e.contains("force[2]") && e.contains("last segment of the collapse curve falls"), "{e}");

    let mut s = spring_case();
    s.cars[0].velocity = 1e300;
    let e = Model::compile(&s).unwrap_err().to_string();
    assert!(e.contains("cars[0].velocity") && e.contains("kinetic energy") && e.contains("not finite"), "{e}");

    let mut s = spring_case();
    s.interfaces[0].front = "wal".into();
    let e = Model::compile(&s).unwrap_err().to_string();
    assert!(e.contains("interfaces[0].front") && e.contains("did you mean 'wall'") && e.contains("unknown car 'wal'"), "{e}");

    let mut s = spring_case();
    s.interfaces[0].rear = "n".into();
    let e = Model::compile(&s).unwrap_err().to_string();
    assert!(e.contains("did you mean 'm'"), "{e}");

    let mut s = spring_case();
    s.cars[0].braked = true;
    s.cars[0].friction = Some("brak".into());
    s.friction = friction_const(0.15);
    let e = Model::compile(&s).unwrap_err().to_string();
    assert!(e.contains("cars[0].friction") && e.contains("did you mean 'brake'"), "{e}");

    // static friction below the sliding friction at rest: a stopping car would chatter
    let mut s = spring_case();
    s.cars[0].braked = true;
    s.cars[0].friction = Some("brake".into());
    s.friction = friction_const(0.15);
    s.friction.get_mut("brake").unwrap().static_mu = Some(0.05);
    let e = Model::compile(&s).unwrap_err().to_string();
    assert!(e.contains("friction.brake.static_mu") && e.contains("at least the sliding friction at rest") && e.contains("0.05"), "{e}");

    // a hydraulic buffer alone cannot carry the load: it needs an elastic member in series
    let hyd = ElementKind::HydraulicBuffer {
        stroke: vec![0.0, 0.1],
        velocity: vec![0.0, 1.0],
        force: vec![vec![1e4, 1e4], vec![2e5, 2e5]],
        return_damping: 1e5,
        extrapolation: couplersim_core::element::Extrapolation::Quadratic,
    };
    let s = into_wall(1e4, 1.0, el("h", hyd));
    let e = Model::compile(&s).unwrap_err().to_string();
    assert!(e.contains("in series with at least one elastic element"), "{e}");

    let mut s = spring_case();
    s.interfaces[0].assembly = NodeSpec::Series(vec![el("a", ElementKind::LinearSpring { k: 1e7 }), el("a", ElementKind::LinearSpring { k: 1e7 })]);
    let e = Model::compile(&s).unwrap_err().to_string();
    assert!(e.contains("used twice"), "{e}");
}

#[test]
fn invalid_options_are_refused() {
    let mut o = rk4(-1.0, 0.2);
    let e = run(&spring_case(), &o).unwrap_err().to_string();
    assert!(e.contains("solver.dt"), "{e}");
    o = rk4(1e-4, 0.0);
    assert!(run(&spring_case(), &o).unwrap_err().to_string().contains("solver.t_end"));
}

#[test]
fn json_round_trip_of_the_model_description() {
    let mut s = spring_case();
    s.interfaces[0].assembly = NodeSpec::Series(vec![rubber("rubber"), tube("tube", 9e5, 8e5, 0.2)]);
    let j = serde_json::to_string(&s).unwrap();
    let back: ModelSpec = serde_json::from_str(&j).unwrap();
    assert_eq!(back, s);
}
