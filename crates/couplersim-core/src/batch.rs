//! Many runs at once, on all cores: one model per run, shared options, results in input order.
//! A run that fails (or panics) gives an error for that run only. The runs are done by a pool of
//! workers ([`pool`]) that takes them as they come.
use crate::error::{Result, SimError};
use crate::model::{Model, ModelSpec};
use crate::result::SimResult;
use crate::solver::{simulate_with, Options};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::Mutex;

/// Number of worker threads to use when the caller gives 0.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// The workers for `runs` runs on `threads` threads (0: one per core): at least one, at most
/// one per run.
pub fn workers(threads: usize, runs: usize) -> usize {
    if threads == 0 { default_threads() } else { threads }.clamp(1, runs.max(1))
}

/// Compile and simulate every model with `threads` workers (0: one per core). `cancel` is read
/// between runs and inside them; once set, the remaining runs end with `Cancelled`. Without
/// `series` each run keeps only its summary, statistics and events ([`simulate_with`]):
/// memory stays small however many runs there are, and no output samples are evaluated.
pub fn simulate_many(specs: &[ModelSpec], options: &Options, threads: usize, cancel: &AtomicBool, series: bool) -> Vec<Result<SimResult>> {
    let n = specs.len();
    let (jobs, waiting) = mpsc::channel();
    for job in specs.iter().enumerate() {
        let _ = jobs.send(job);
    }
    drop(jobs);
    let (done, outcomes) = mpsc::channel();
    pool(waiting, done, workers(threads, n), |_, spec| run_one(spec, options, series, cancel));
    let mut slots: Vec<Option<Result<SimResult>>> = (0..n).map(|_| None).collect();
    for (i, outcome) in outcomes {
        slots[i] = Some(outcome);
    }
    slots.into_iter().map(|r| r.expect("every run has a result")).collect()
}

/// One run of a batch: compile and simulate `spec`. Once `cancel` is set it ends with
/// `Cancelled` (at once, or inside the run); a panic gives an `Internal` error.
pub fn run_one(spec: &ModelSpec, options: &Options, series: bool, cancel: &AtomicBool) -> Result<SimResult> {
    if cancel.load(Ordering::Relaxed) {
        return Err(SimError::Cancelled { time_s: 0.0 });
    }
    catch_unwind(AssertUnwindSafe(|| {
        let model = Model::compile(spec)?;
        simulate_with(&model, options, series, &mut |_| !cancel.load(Ordering::Relaxed))
    }))
    .unwrap_or_else(|p| Err(SimError::Internal { reason: panic_message(p) }))
}

/// `threads` workers (at least one: [`workers`]) that do `work(index, job)` for the jobs that come from
/// `jobs`, in the order they come, and send each outcome with its index to `done`. Returns when
/// `jobs` is closed and every job taken is done. The jobs may still be coming while the first
/// are done: a caller that prepares them one by one (the Python binding: each model's JSON)
/// does so while the workers run.
pub fn pool<J: Send, R: Send>(jobs: Receiver<(usize, J)>, done: Sender<(usize, R)>, threads: usize, work: impl Fn(usize, J) -> R + Sync) {
    let (jobs, work) = (&Mutex::new(jobs), &work);
    std::thread::scope(|s| {
        for _ in 0..threads {
            let done = done.clone();
            s.spawn(move || loop {
                // (the lock is held while waiting for a job: one worker waits at a time)
                let next = jobs.lock().unwrap_or_else(|e| e.into_inner()).recv();
                let Ok((i, job)) = next else { break };
                if done.send((i, work(i, job))).is_err() {
                    break;
                }
            });
        }
    });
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

    /// Jobs handed over one by one while the workers run are all done, each once, with its index.
    #[test]
    fn a_pool_takes_the_jobs_as_they_come() {
        let (jobs, waiting) = mpsc::channel();
        let (done, outcomes) = mpsc::channel();
        std::thread::scope(|s| {
            s.spawn(|| pool(waiting, done, 3, |i, x: u64| (i, x * x, std::thread::current().id())));
            for i in 0..40 {
                jobs.send((i, i as u64 + 1)).unwrap();
                if i % 10 == 0 {
                    std::thread::sleep(std::time::Duration::from_millis(5));
                }
            }
            drop(jobs);
        });
        let mut got: Vec<(usize, (usize, u64, std::thread::ThreadId))> = outcomes.into_iter().collect();
        got.sort_by_key(|g| g.0);
        assert_eq!(got.len(), 40);
        for (k, (i, (j, sq, _))) in got.iter().enumerate() {
            assert_eq!((*i, *j, *sq), (k, k, (k as u64 + 1).pow(2)));
        }
        let workers: std::collections::HashSet<_> = got.iter().map(|g| g.1 .2).collect();
        assert!(workers.len() <= 3, "{} workers", workers.len());
    }

    #[test]
    fn cancel_stops_the_remaining_runs() {
        let specs: Vec<ModelSpec> = (0..4).map(|_| spring_case(1.0, 20_000.0)).collect();
        let o = Options { method: Method::Rk4, dt: 1e-4, t_end: 0.2, output_dt: None, ..Default::default() };
        let cancel = AtomicBool::new(true);
        assert!(simulate_many(&specs, &o, 2, &cancel, true).iter().all(|r| matches!(r, Err(SimError::Cancelled { .. }))));
    }
}
