//! Many runs at once, on all cores: one model per run, shared options, results in input order.
//! A run that fails (or panics) gives an error for that run only.
use crate::error::{Result, SimError};
use crate::model::{Model, ModelSpec};
use crate::result::SimResult;
use crate::solver::{simulate_with, Options};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Number of worker threads to use when the caller gives 0.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Compile and simulate every model with `threads` workers (0: one per core). `cancel` is read
/// between runs and inside them; once set, the remaining runs end with `Cancelled`. Without
/// `series` each run keeps only its summary, statistics and events ([`simulate_with`]):
/// memory stays small however many runs there are, and no output samples are evaluated.
pub fn simulate_many(specs: &[ModelSpec], options: &Options, threads: usize, cancel: &AtomicBool, series: bool) -> Vec<Result<SimResult>> {
    let n = specs.len();
    let threads = if threads == 0 { default_threads() } else { threads }.clamp(1, n.max(1));
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<Result<SimResult>>>> = (0..n).map(|_| Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let outcome = if cancel.load(Ordering::Relaxed) {
                    Err(SimError::Cancelled { time_s: 0.0 })
                } else {
                    catch_unwind(AssertUnwindSafe(|| {
                        let model = Model::compile(&specs[i])?;
                        simulate_with(&model, options, series, &mut |_| !cancel.load(Ordering::Relaxed))
                    }))
                    .unwrap_or_else(|p| Err(SimError::Internal { reason: panic_message(p) }))
                };
                *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(outcome);
            });
        }
    });
    slots.into_iter().map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner()).expect("every run has a result")).collect()
}

/// The message a panic carried (for errors that report a caught panic).
pub fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::{Category, ElementKind};
    use crate::model::{CarSpec, ElementSpec, InterfaceSpec, NodeSpec, WALL};
    use crate::solver::Method;

    fn spring_case(v: f64, mass: f64) -> ModelSpec {
        ModelSpec {
            name: "s".into(),
            gravity: 9.81,
            cars: vec![CarSpec { name: "m".into(), train: String::new(), mass, velocity: v, braked: false, friction: None }],
            friction: Default::default(),
            interfaces: vec![InterfaceSpec {
                name: "w".into(),
                rear: "m".into(),
                front: WALL.into(),
                assembly: NodeSpec::Element(ElementSpec { name: "k".into(), category: Category::Coupler, model: ElementKind::Gap { gap: 0.0, k: 2e7 } }),
            }],
        }
    }

    #[test]
    fn results_come_in_input_order_and_a_bad_model_fails_alone() {
        let mut specs: Vec<ModelSpec> = (1..=9).map(|i| spring_case(i as f64 * 0.5, 20_000.0)).collect();
        specs[4] = spring_case(1.0, -1.0); // invalid
        let o = Options { method: Method::Rk4, dt: 1e-4, t_end: 0.2, output_dt: None, ..Default::default() };
        let cancel = AtomicBool::new(false);
        let many = simulate_many(&specs, &o, 3, &cancel, true);
        assert_eq!(many.len(), 9);
        for (i, r) in many.iter().enumerate() {
            if i == 4 {
                assert!(matches!(r, Err(SimError::InvalidModel { .. })));
                continue;
            }
            let one = crate::run(&specs[i], &o).unwrap();
            let r = r.as_ref().unwrap();
            // same numbers as a single run: peak force v0·sqrt(k m) for run i
            assert_eq!(r.summary().interfaces[0].peak_force_n, one.summary().interfaces[0].peak_force_n);
            let expect = (i + 1) as f64 * 0.5 * (2e7f64 * 20_000.0).sqrt();
            assert!((r.summary().interfaces[0].peak_force_n / expect - 1.0).abs() < 1e-5);
        }
    }

    /// Without series a run evaluates no output samples: the same run (energies, final state,
    /// steps), fewer evaluations, and peaks over the step ends only. The spring's force peaks
    /// inside a step (no switch there), so the peak can come out a little lower.
    #[test]
    fn a_batch_of_summaries_drops_the_time_series_and_keeps_the_summary() {
        let specs: Vec<ModelSpec> = (1..=4).map(|i| spring_case(i as f64, 20_000.0)).collect();
        // samples at 1 ms fall inside the 0.3 ms steps
        let o = Options { method: Method::Rk4, dt: 3e-4, t_end: 0.2, output_dt: Some(1e-3), ..Default::default() };
        let cancel = AtomicBool::new(false);
        let full = simulate_many(&specs, &o, 2, &cancel, true);
        let lean = simulate_many(&specs, &o, 2, &cancel, false);
        for (f, l) in full.iter().zip(&lean) {
            let (f, l) = (f.as_ref().unwrap(), l.as_ref().unwrap());
            assert!(f.n_samples() > 100 && l.n_samples() == 0 && l.car_v.is_empty() && l.elem_force.is_empty());
            assert_eq!(f.car_names, l.car_names);
            assert_eq!((f.stats.steps, f.events.len()), (l.stats.steps, l.events.len()));
            assert!(l.stats.rhs_evaluations + 100 < f.stats.rhs_evaluations, "{} vs {}", l.stats.rhs_evaluations, f.stats.rhs_evaluations);
            let (fs, ls) = (f.summary(), l.summary());
            assert_eq!((fs.balance_error, fs.final_kinetic_j, fs.absorbed_couplers_j), (ls.balance_error, ls.final_kinetic_j, ls.absorbed_couplers_j));
            assert_eq!(fs.cars[0].final_speed_mps, ls.cars[0].final_speed_mps);
            let (pf, pl) = (fs.interfaces[0].peak_force_n, ls.interfaces[0].peak_force_n);
            assert!(pl <= pf && pl > pf * (1.0 - 1e-3), "peak {pl} vs {pf} with samples");
        }
    }

    #[test]
    fn cancel_stops_the_remaining_runs() {
        let specs: Vec<ModelSpec> = (0..4).map(|_| spring_case(1.0, 20_000.0)).collect();
        let o = Options { method: Method::Rk4, dt: 1e-4, t_end: 0.2, output_dt: None, ..Default::default() };
        let cancel = AtomicBool::new(true);
        assert!(simulate_many(&specs, &o, 2, &cancel, true).iter().all(|r| matches!(r, Err(SimError::Cancelled { .. }))));
    }
}
