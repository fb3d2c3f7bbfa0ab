//! Every physical switch costs one located step: after a step that ends on a switch, the next
//! step must not find the same switch again a location width later. Runs with output every
//! step (the time series holds every step end).
mod common;
use common::*;
use couplersim_core::*;

/// Steps (from the time series of a run with `output_dt: None`) shorter than `width` s, but
/// the last (cut to end at t_end).
fn steps_shorter_than(r: &SimResult, width: f64) -> Vec<f64> {
    let n = r.time.len().saturating_sub(1);
    r.time.windows(2).take(n.saturating_sub(1)).filter(|w| w[1] - w[0] < width).map(|w| w[0]).collect()
}

fn dopri_loose(t_end: f64) -> Options {
    Options { method: Method::Dopri5, rtol: 1e-3, atol: 1e-9, t_end, output_dt: None, ..Default::default() }
}

/// Two cars bouncing on each other through a rubber buffer: the buffer turns many times. The
/// step that locates a turn ends just past it, and the settle commits the buffer on the
/// path of its new direction (the neutral line from the turning point), so the next step does
/// not stop again at once to find that branch change (it did: 0.75 µs later, every time).
#[test]
fn a_rubber_buffer_turning_is_one_switch_not_two() {
    let spec = ModelSpec {
        name: "bounce".into(),
        gravity: 9.81,
        cars: vec![car("a", 40_000.0, 2.0), car("b", 60_000.0, 0.0)],
        friction: Default::default(),
        interfaces: vec![iface("a-b", "a", "b", NodeSpec::Series(vec![rubber("rubber"), el("body", ElementKind::LinearSpring { k: 5e7 })]))],
    };
    // tension across the interface holds the cars together, so they oscillate
    for opts in [dopri_loose(1.0), dopri(1e-7, 1.0)] {
        let r = run(&spec, &opts).unwrap();
        let turns = r.stats.events_located;
        assert!(turns >= 8, "{turns} located switches");
        let tiny = steps_shorter_than(&r, 1e-5);
        assert!(tiny.is_empty(), "rtol {}: {} of {} located switches followed by a step under 10 µs, at {:?}", opts.rtol, tiny.len(), turns, &tiny[..tiny.len().min(5)]);
        assert!(r.summary().max_abs_balance_error < 1e-5, "balance {}", r.summary().max_abs_balance_error);
    }
}

/// A hydraulic buffer with a breakaway force behind a stiff spring: it rests until the force
/// reaches the breakaway force, then strokes. Its stroke in a step that crosses the breakaway
/// must not look like a return above its end stop before it moves (the stages keep it at rest:
/// its frozen law); that made every step until the breakaway a located switch a location
/// width long.
#[test]
fn a_hydraulic_buffer_at_rest_breaks_away_once() {
    let (m, v0, f0, c) = (40_000.0, 3.0, 200e3, 4e5);
    let hyd = hydraulic_linear(f0, c);
    let spec = into_wall(m, v0, NodeSpec::Series(vec![el("spring", ElementKind::LinearSpring { k: 2e7 }), el("hydraulic", hyd)]));
    let opts = dopri_loose(0.05);
    let r = run(&spec, &opts).unwrap();
    // the breakaway: the spring alone until its force reaches f0, at f0/(k·v0) nearly
    let t_break = f0 / (2e7 * v0);
    let tiny = steps_shorter_than(&r, 1e-5);
    let early: Vec<f64> = tiny.iter().copied().filter(|&t| t < 1.2 * t_break).collect();
    assert!(early.is_empty(), "{} steps under 10 µs before the breakaway at {t_break:.2e} s, from {:?}", early.len(), early.first());
    assert!(r.stats.events_located <= 3, "{} located switches: {:?}", r.stats.events_located, r.events);
    let s = r.summary();
    assert!(s.max_abs_balance_error < 1e-5, "balance {}", s.max_abs_balance_error);
    assert!(s.elements[1].max_deflection_m > 0.01, "the buffer strokes: {}", s.elements[1].max_deflection_m);
}

/// Three cars in free flight, each towards the wall through its own gap, the contacts 50 µs
/// apart (inside one step): each contact is located at its own exact time gap/v, in order,
/// however the location narrows its search to the first one.
#[test]
fn switches_close_together_are_each_located_at_their_time() {
    let v = 2.0;
    let gaps = [0.0102, 0.0100, 0.0101];
    let spec = ModelSpec {
        name: "three gaps".into(),
        gravity: 9.81,
        cars: (0..3).map(|i| car(&format!("c{i}"), 30_000.0, v)).collect(),
        friction: Default::default(),
        interfaces: (0..3).map(|i| iface(&format!("w{i}"), &format!("c{i}"), WALL, el("gap", ElementKind::Gap { gap: gaps[i], k: 2e7 }))).collect(),
    };
    for opts in [dopri_loose(0.02), dopri(1e-6, 0.02), rk4(2e-3, 0.02)] {
        let r = run(&spec, &opts).unwrap();
        let contacts: Vec<&Event> = r.events.iter().filter(|e| e.kind == "contact").collect();
        assert_eq!(contacts.len(), 3, "{:?}", r.events);
        for (k, i) in [1, 2, 0].into_iter().enumerate() {
            let e = contacts[k];
            assert_eq!(e.location, format!("w{i}/gap"), "order: {contacts:?}");
            assert!((e.time_s - gaps[i] / v).abs() < 1e-6, "{:?} {}: {} vs {}", opts.method, e.location, e.time_s, gaps[i] / v);
        }
    }
}

/// A car into the wall through a spring and a deformation tube: the tube's trigger and its
/// unloading from the plateau are located on the step's interpolant, with no step taken again
/// (the tube's elastic line is its frozen law through the stages, then the plateau force it
/// holds while it flows). The closed form of the flow
/// holds: with the chain's compliance C = 1/k_spring + 1/k_tube, the chain snaps at the trigger
/// force T, at fixed deflection, to the plateau force Y (the tube jumps to p_J = (T − Y)·C,
/// dissipating ½·(T² − Y²)·C), then flows at Y to p, where the car stops:
/// ½·m·v0² = ½·Y²·C + D, D = ½·(T² − Y²)·C + Y·(p − p_J).
#[test]
fn a_tube_trigger_is_located_on_the_interpolant() {
    let (m, v0, k_spring, k_tube, t_trig, y) = (40_000.0, 3.0, 5e7, 2e9, 9e5, 8e5);
    let spec = into_wall(m, v0, NodeSpec::Series(vec![el("spring", ElementKind::LinearSpring { k: k_spring }), tube("tube", t_trig, y, 0.4)]));
    let r = run(&spec, &dopri_loose(0.3)).unwrap();
    assert_eq!(r.events.iter().filter(|e| e.kind == "tube_triggered").count(), 1);
    assert_eq!(r.stats.event_steps, 0, "steps taken again up to a switch: {} of {} located", r.stats.event_steps, r.stats.events_located);
    let e0 = 0.5 * m * v0 * v0;
    let c = 1.0 / k_spring + 1.0 / k_tube;
    let d = e0 - 0.5 * y * y * c;
    let p = (t_trig - y) * c + (d - 0.5 * (t_trig * t_trig - y * y) * c) / y;
    let s = r.summary();
    let tube = s.elements.iter().find(|e| e.kind == "deformation_tube").unwrap();
    assert!(rel(tube.max_deflection_m, p + y / k_tube) < 1e-5, "tube stroke {} vs {}", tube.max_deflection_m, p + y / k_tube);
    // the couplers' work less what they hold elastic at the end: what the flow dissipated
    let dissipated = s.absorbed_couplers_j - s.stored_elastic_final_j;
    assert!(rel(dissipated, d) < 1e-5, "dissipated {dissipated} vs {d}");
    assert!(s.max_abs_balance_error < 1e-6, "balance {}", s.max_abs_balance_error);
}

/// The same car, spring and tube, with the tube in parallel with a gap that stays open (it
/// carries nothing). Inside a parallel group the flowing tube keeps its ordinary law in the
/// stages: the group's deflection is solved from its force, which the plateau force held at
/// any deflection would leave without a solution (the run stopped there). The group is the
/// tube alone, so the stroke is the closed form of the series above. (Before the group's law
/// was taken up to its drop at the trigger, the chain's solve found the group's second
/// solution, against the tube's end stop, and the stroke came out 6e-4 longer.)
#[test]
fn a_flowing_tube_in_parallel_keeps_its_ordinary_law() {
    let (m, v0, k_spring, k_tube, t_trig, y) = (40_000.0, 3.0, 5e7, 2e9, 9e5, 8e5);
    let group = NodeSpec::Parallel(vec![tube("tube", t_trig, y, 0.4), el("gap", ElementKind::Gap { gap: 1.0, k: 1e7 })]);
    let spec = into_wall(m, v0, NodeSpec::Series(vec![el("spring", ElementKind::LinearSpring { k: k_spring }), group]));
    let e0 = 0.5 * m * v0 * v0;
    let c = 1.0 / k_spring + 1.0 / k_tube;
    let d = e0 - 0.5 * y * y * c;
    let p = (t_trig - y) * c + (d - 0.5 * (t_trig * t_trig - y * y) * c) / y;
    let tight = Options { event_tol: 1e-10, ..dopri(1e-10, 0.3) };
    // (rtol 1e-3: 1.5e-6 off; 1e-10: 1.6e-7)
    for (o, tol) in [(dopri_loose(0.3), 5e-6), (tight, 1e-6)] {
        let r = run(&spec, &o).unwrap();
        assert_eq!(r.events.iter().filter(|e| e.kind == "tube_triggered").count(), 1);
        let s = r.summary();
        assert!(s.max_abs_balance_error < 1e-6, "balance {}", s.max_abs_balance_error);
        let stroke = s.elements.iter().find(|e| e.kind == "deformation_tube").unwrap().max_deflection_m;
        assert!(rel(stroke, p + y / k_tube) < tol, "rtol {}: tube stroke {stroke} vs {}", o.rtol, p + y / k_tube);
    }
}

/// A car into the wall through a rubber buffer that goes solid: the motion turns against the
/// solid block (the rubber blocked at the end of its stroke, the block a spring), where the
/// law does not change, and again in tension on the way out. Such turns do not end a step
/// (free turns), yet the peaks at them are taken: the largest deflection d = s + x and force
/// F_top + k_s·x with ½·m·v0² = W_load + F_top·x + ½·k_s·x², and the speed at which the buffer
/// leaves compression, ½·m·v² = F_top·x + ½·k_s·x² + ∫ back from the stroke down the neutral
/// line to the unloading curve and along it to zero.
#[test]
fn turns_against_the_solid_block_and_in_tension_do_not_end_a_step() {
    let (m, v0, k_eq, k_s) = (20_000.0, 2.5, 2e8, 5e9);
    let spec = into_wall(m, v0, rubber("rubber"));
    let NodeSpec::Element(ElementSpec { model: ElementKind::RubberBuffer { deflection: xs, loading, unloading, .. }, .. }) = rubber("rubber") else { unreachable!() };
    let (stroke, f_top) = (xs[xs.len() - 1], loading[loading.len() - 1]);
    let area = |ys: &[f64], upto: f64| -> f64 {
        xs.windows(2).zip(ys.windows(2)).filter(|(x, _)| x[0] < upto).map(|(x, y)| {
            let b = x[1].min(upto);
            let yb = y[0] + (y[1] - y[0]) * (b - x[0]) / (x[1] - x[0]);
            0.5 * (y[0] + yb) * (b - x[0])
        }).sum()
    };
    let e_solid = 0.5 * m * v0 * v0 - area(&loading, stroke);
    let x = (-f_top + (f_top * f_top + 2.0 * k_s * e_solid).sqrt()) / k_s;
    // the neutral line from (stroke, f_top) meets the last segment of the unloading curve
    let n = xs.len() - 1;
    let k_u = (unloading[n] - unloading[n - 1]) / (xs[n] - xs[n - 1]);
    let hs = (f_top - k_eq * stroke - unloading[n - 1] + k_u * xs[n - 1]) / (k_u - k_eq);
    assert!(xs[n - 1] < hs && hs < stroke);
    let f_hs = f_top + k_eq * (hs - stroke);
    let back = e_solid + 0.5 * (f_hs + f_top) * (stroke - hs) + area(&unloading, hs);
    let v_out = -(2.0 * back / m).sqrt();

    let opts = dopri(1e-8, 0.12);
    // summary only: the peaks come from the committed states, the located switches and turns
    let model = Model::compile(&spec).unwrap();
    let lean = simulate_with(&model, &opts, false, &mut |_| true).unwrap();
    assert!(lean.stats.free_turns >= 2, "{} free turns", lean.stats.free_turns);
    let s = lean.summary();
    assert!(rel(s.elements[0].max_deflection_m, stroke + x) < 1e-9, "largest deflection {} vs {}", s.elements[0].max_deflection_m, stroke + x);
    assert!(rel(s.interfaces[0].peak_force_n, f_top + k_s * x) < 1e-7, "peak force {} vs {}", s.interfaces[0].peak_force_n, f_top + k_s * x);
    let a_peak = (f_top + k_s * x) / m;
    assert!(rel(s.cars[0].peak_acceleration_mps2, a_peak) < 1e-7, "peak deceleration {} vs {a_peak}", s.cars[0].peak_acceleration_mps2);
    // with every step end: the step that locates the end of compression ends just past it
    let r = run(&spec, &opts).unwrap();
    assert_eq!(r.stats.free_turns, lean.stats.free_turns);
    let peak = r.elem_defl.iter().position(|&d| d > stroke).unwrap();
    let out = peak + r.elem_defl[peak..].iter().position(|&d| d <= 0.0).unwrap();
    assert!(rel(r.car_v[out], v_out) < 1e-6, "speed leaving compression {} vs {v_out}", r.car_v[out]);
    assert!(r.summary().max_abs_balance_error < 1e-7, "balance {}", r.summary().max_abs_balance_error);
}

/// A series with a parallel group, solved where the group's law is nearly flat or kinks: the
/// spring, tube and open gap above at the instant the tube stops flowing, at every tolerance,
/// and a rubber in series with a parallel rubber and gap, at the kink at zero deflection,
/// with RK4. The group's compliance there (from a finite difference of its forward law) is
/// far above the secant's, and Newton crept without ever bracketing the force: "did not
/// converge" at rtol 1e-11 (t = 0.1527 s), and at t = 0.796 s (dt 2e-4) and 0.147 s (2e-5).
#[test]
fn a_series_with_a_parallel_group_converges_where_the_group_is_nearly_flat() {
    let group = NodeSpec::Parallel(vec![tube("tube", 9e5, 8e5, 0.4), el("gap", ElementKind::Gap { gap: 1.0, k: 1e7 })]);
    let spec = into_wall(40_000.0, 3.0, NodeSpec::Series(vec![el("spring", ElementKind::LinearSpring { k: 5e7 }), group]));
    for rtol in [1e-9, 1e-10, 1e-11, 1e-12] {
        let s = run(&spec, &Options { event_tol: 1e-10, ..dopri(rtol, 0.3) }).unwrap().summary().clone();
        assert!(s.max_abs_balance_error < 1e-7, "rtol {rtol}: {:e}", s.max_abs_balance_error);
    }
    let spec = into_wall(40_000.0, 3.0, NodeSpec::Series(vec![rubber("rubber"), NodeSpec::Parallel(vec![rubber("rubber2"), el("gap", ElementKind::Gap { gap: 0.02, k: 1e8 })])]));
    for dt in [2e-4, 2e-5] {
        let s = run(&spec, &rk4(dt, 1.0)).unwrap().summary().clone();
        assert!(s.max_abs_balance_error < 1e-7, "dt {dt}: {:e}", s.max_abs_balance_error);
    }
}
