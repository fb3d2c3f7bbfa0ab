//! Output sampling (separate from stepping) and the results: time series of cars, interfaces,
//! elements and energies, and the end figures in the paper's categories.
use crate::element::{branch, Category};
use crate::error::{Result, SimError};
use crate::model::Model;
use crate::solver::{Method, Options};
use crate::system::{rhs, History, Layout, Scratch};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::collections::VecDeque;
use std::sync::mpsc::Receiver;
use std::sync::{Arc, Condvar, Mutex};

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverStats {
    pub method: String,
    pub steps: u64,
    pub rejected: u64,
    /// extra step attempts spent locating regime switches
    pub event_steps: u64,
    pub events_located: u64,
    /// steps taken again with the ordinary laws: a stage had left a frozen element's regime
    /// without a switch at the step's end
    #[serde(default)]
    pub unfrozen_steps: u64,
    /// turns of the motion located inside a step that did not end it: the law does not see
    /// them ([`crate::element::Element::free_turn`])
    #[serde(default)]
    pub free_turns: u64,
    /// Dormand–Prince: accepted steps on the boundary of its stability region (the stiffness
    /// test of the DOPRI5 code: h·|λ| above 3.25), where the steps are held by stability
    /// rather than chosen by the error control, whose estimate is then poor
    #[serde(default)]
    pub stiff_steps: u64,
    /// where the test first found the run stiff (15 such steps with fewer than 6 others
    /// between them): the step's start, s, and the interface whose force swung most there
    #[serde(default)]
    pub stiff_from_s: Option<f64>,
    #[serde(default)]
    pub stiff_at: Option<String>,
    pub rhs_evaluations: u64,
    pub wall_time_s: f64,
    pub dt_s: Option<f64>,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub time_s: f64,
    pub kind: String,
    #[serde(rename = "where")]
    pub location: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElementSummary {
    pub name: String,
    pub interface: String,
    pub kind: String,
    pub category: Category,
    pub max_deflection_m: f64,
    pub capacity_m: Option<f64>,
    pub peak_force_n: f64,
    pub work_j: f64,
    pub stored_j: f64,
    pub dissipated_j: f64,
    pub limit_exceeded: bool,
    pub final_state: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InterfaceSummary {
    pub name: String,
    pub rear: String,
    pub front: String,
    pub peak_force_n: f64,
    pub max_deflection_m: f64,
    pub work_j: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CarSummary {
    pub name: String,
    pub train: String,
    pub peak_acceleration_mps2: f64,
    pub final_speed_mps: f64,
    pub final_displacement_m: f64,
}

/// End figures, SI units (J, m, N). `balance_error` is relative to the initial energy (to 1 J
/// where that is less).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub initial_energy_j: f64,
    pub final_kinetic_j: f64,
    pub absorbed_couplers_j: f64,
    pub absorbed_car_bodies_j: f64,
    pub friction_j: f64,
    pub stored_elastic_final_j: f64,
    pub balance_error: f64,
    pub max_abs_balance_error: f64,
    pub energy_by_kind_j: BTreeMap<String, f64>,
    pub elements: Vec<ElementSummary>,
    pub interfaces: Vec<InterfaceSummary>,
    pub cars: Vec<CarSummary>,
}

/// Names of the time series of a [`SimResult`] (its field names), in the order of
/// [`SimResult::series_mut`].
pub const SERIES: [&str; 19] = [
    "time",
    "car_u",
    "car_v",
    "car_a",
    "car_friction",
    "iface_force",
    "iface_defl",
    "elem_defl",
    "elem_force",
    "elem_branch",
    "elem_work",
    "elem_stored",
    "e_kinetic",
    "e_friction",
    "e_couplers",
    "e_car_bodies",
    "e_stored",
    "e_interfaces",
    "e_balance_error",
];

/// Time series, row-major (sample × item).
#[derive(Debug, Clone, Default)]
pub struct SimResult {
    pub time: Vec<f64>,
    pub car_names: Vec<String>,
    pub car_u: Vec<f64>,
    pub car_v: Vec<f64>,
    pub car_a: Vec<f64>,
    pub car_friction: Vec<f64>,
    pub iface_names: Vec<String>,
    pub iface_force: Vec<f64>,
    pub iface_defl: Vec<f64>,
    pub elem_names: Vec<String>,
    pub elem_defl: Vec<f64>,
    pub elem_force: Vec<f64>,
    pub elem_branch: Vec<f64>,
    pub elem_work: Vec<f64>,
    pub elem_stored: Vec<f64>,
    pub e_kinetic: Vec<f64>,
    pub e_friction: Vec<f64>,
    pub e_couplers: Vec<f64>,
    pub e_car_bodies: Vec<f64>,
    pub e_stored: Vec<f64>,
    pub e_interfaces: Vec<f64>,
    pub e_balance_error: Vec<f64>,
    pub stats: SolverStats,
    pub events: Vec<Event>,
    pub summary: Option<Summary>,
}

impl SimResult {
    pub fn n_samples(&self) -> usize {
        self.time.len()
    }
    pub fn summary(&self) -> &Summary {
        self.summary.as_ref().expect("a finished result has a summary")
    }
    /// The time series, in the order of [`SERIES`].
    pub fn series_mut(&mut self) -> [&mut Vec<f64>; 19] {
        [
            &mut self.time,
            &mut self.car_u,
            &mut self.car_v,
            &mut self.car_a,
            &mut self.car_friction,
            &mut self.iface_force,
            &mut self.iface_defl,
            &mut self.elem_defl,
            &mut self.elem_force,
            &mut self.elem_branch,
            &mut self.elem_work,
            &mut self.elem_stored,
            &mut self.e_kinetic,
            &mut self.e_friction,
            &mut self.e_couplers,
            &mut self.e_car_bodies,
            &mut self.e_stored,
            &mut self.e_interfaces,
            &mut self.e_balance_error,
        ]
    }

    /// The result without its time series (names, statistics, events and summary kept): what a
    /// batch of many runs holds per run when only the summaries are wanted.
    pub fn without_series(self) -> SimResult {
        SimResult {
            car_names: self.car_names,
            iface_names: self.iface_names,
            elem_names: self.elem_names,
            stats: self.stats,
            events: self.events,
            summary: self.summary,
            ..SimResult::default()
        }
    }
}

/// Has a run that is at time t reached its end t_end (to a picosecond per second)? The
/// step loop ends there, and the recorder records the final state there.
pub(crate) fn reached_end(t: f64, t_end: f64) -> bool {
    t >= t_end - 1e-12 * t_end.max(1.0)
}

/// Largest values over a run: element and interface forces and deflections, car accelerations.
#[derive(Debug, Clone)]
struct Peaks {
    elem_force: Vec<f64>,
    /// over the samples, located switches and free turns (the committed states hold theirs
    /// in `max_d`)
    elem_defl: Vec<f64>,
    iface_force: Vec<f64>,
    iface_defl: Vec<f64>,
    accel: Vec<f64>,
}

impl Peaks {
    fn new(m: &Model) -> Peaks {
        Peaks {
            elem_force: vec![0.0; m.leaves.len()],
            elem_defl: vec![f64::NEG_INFINITY; m.leaves.len()],
            iface_force: vec![0.0; m.interfaces.len()],
            iface_defl: vec![0.0; m.interfaces.len()],
            accel: vec![0.0; m.cars.len()],
        }
    }

    fn track(&mut self, lay: &Layout, sc: &Scratch) {
        for (l, s) in sc.leaves.iter().enumerate() {
            self.elem_force[l] = self.elem_force[l].max(s.f);
            self.elem_defl[l] = self.elem_defl[l].max(s.d);
        }
        for i in 0..sc.iface_force.len() {
            self.iface_force[i] = self.iface_force[i].max(sc.iface_force[i]);
            self.iface_defl[i] = self.iface_defl[i].max(sc.iface_defl[i]);
        }
        for j in 0..lay.n_cars {
            self.accel[j] = self.accel[j].max(sc.car_accel[j].abs());
        }
    }

    /// The peaks of both.
    fn merge(&mut self, other: &Peaks) {
        let most = |a: &mut Vec<f64>, b: &Vec<f64>| a.iter_mut().zip(b).for_each(|(x, &y)| *x = x.max(y));
        most(&mut self.elem_force, &other.elem_force);
        most(&mut self.elem_defl, &other.elem_defl);
        most(&mut self.iface_force, &other.iface_force);
        most(&mut self.iface_defl, &other.iface_defl);
        most(&mut self.accel, &other.accel);
    }
}

/// Time of output sample k on the grid of interval dt (the last one at t_end).
fn sample_time(k: u64, dt: f64, t_end: f64) -> f64 {
    (k as f64 * dt).min(t_end)
}

fn leaf_work(m: &Model, lay: &Layout, y: &[f64], sc: &Scratch, l: usize) -> f64 {
    match m.leaves[l].work_index {
        Some(q) => y[lay.w_rate + q],
        None => sc.leaves[l].work,
    }
}

/// Energy figures of a state: (kinetic, friction, couplers, car bodies, interfaces, balance
/// error relative to the initial energy e0).
fn energies(m: &Model, lay: &Layout, e0: f64, y: &[f64], sc: &Scratch) -> [f64; 6] {
    let ke: f64 = m.cars.iter().enumerate().map(|(j, c)| 0.5 * c.mass * y[lay.v + j].powi(2)).sum();
    let fr: f64 = y[lay.w_fric..lay.w_fric + lay.n_cars].iter().sum();
    let wi: f64 = y[lay.w_iface..lay.w_fric].iter().sum();
    let (mut cp, mut cb) = (0.0, 0.0);
    for (l, leaf) in m.leaves.iter().enumerate() {
        let w = leaf_work(m, lay, y, sc, l);
        match leaf.category {
            Category::Coupler => cp += w,
            Category::CarBody => cb += w,
        }
    }
    // (relative to at least a joule: a model with no initial energy still gives a finite figure)
    let err = (e0 - ke - fr - cp - cb) / e0.max(1.0);
    [ke, fr, cp, cb, wi, err]
}

/// Work for a [`Sampler`]: the rows it records, in the order of the jobs.
#[derive(Debug, Clone)]
pub(crate) enum Job {
    /// the samples `first..end` of the output grid, strictly inside the step from (t0, y0, f0)
    /// to (t1, y1, f1) with Dormand–Prince stages `k` (or none), evaluated on the history
    /// committed at t0; whether the step ends just past a located switch
    Inside { first: u64, end: u64, t0: f64, t1: f64, y0: Vec<f64>, f0: Vec<f64>, y1: Vec<f64>, f1: Vec<f64>, k: Vec<Vec<f64>>, hist: History, past_switch: bool },
    /// a sample of a committed state, evaluated in `sc`
    At { t: f64, y: Vec<f64>, sc: Scratch },
}

/// The rows of the time series, and the evaluations of the output samples inside the steps
/// with their peaks: on the stepping thread, or on a thread of its own while the steps go on
/// (the same evaluations in the same order either way).
pub(crate) struct Sampler {
    rows: SimResult,
    peaks: Peaks,
    e0: f64,
    dt: f64,
    t_end: f64,
    ytmp: Vec<f64>,
    ftmp: Vec<f64>,
    /// the derivative at the end of a step before the switch it ends just past
    f_before: Vec<f64>,
    stage: Scratch,
    rhs_evals: u64,
    /// on a thread of its own: the first evaluation that failed (the jobs after it are skipped)
    error: Option<SimError>,
}

impl Sampler {
    pub fn new(m: &Model, lay: &Layout, o: &Options, e0: f64, series: bool) -> Sampler {
        // room for every sample on a fixed output grid (no regrowth of the big series), up to
        // 256 MiB in all: a finer grid grows as it goes
        let (n, ni, nl) = (m.cars.len(), m.interfaces.len(), m.leaves.len());
        let width = 1 + 4 * n + 2 * ni + 5 * nl + 7;
        let samples = o.output_dt.filter(|_| series).map_or(0, |dt| ((o.t_end / dt).ceil() as usize).saturating_add(2).min((32 << 20) / width));
        let room = |width: usize| Vec::with_capacity(samples.saturating_mul(width));
        let rows = SimResult {
            car_names: m.cars.iter().map(|c| c.name.clone()).collect(),
            iface_names: m.interfaces.iter().map(|i| i.name.clone()).collect(),
            elem_names: m.leaves.iter().map(|l| l.name.clone()).collect(),
            time: room(1),
            car_u: room(n),
            car_v: room(n),
            car_a: room(n),
            car_friction: room(n),
            iface_force: room(ni),
            iface_defl: room(ni),
            elem_defl: room(nl),
            elem_force: room(nl),
            elem_branch: room(nl),
            elem_work: room(nl),
            elem_stored: room(nl),
            e_kinetic: room(1),
            e_friction: room(1),
            e_couplers: room(1),
            e_car_bodies: room(1),
            e_stored: room(1),
            e_interfaces: room(1),
            e_balance_error: room(1),
            ..Default::default()
        };
        Sampler {
            rows,
            peaks: Peaks::new(m),
            e0,
            dt: o.output_dt.unwrap_or(f64::INFINITY),
            t_end: o.t_end,
            ytmp: vec![0.0; lay.len],
            ftmp: vec![0.0; lay.len],
            f_before: vec![0.0; lay.len],
            stage: Scratch::new(m),
            rhs_evals: 0,
            error: None,
        }
    }

    /// Do a job, keeping a failure for the stepping thread to report (and skipping the jobs
    /// after it).
    pub fn run(&mut self, m: &Model, lay: &Layout, job: &mut Job) {
        if self.error.is_some() {
            return;
        }
        match job {
            Job::Inside { first, end, t0, t1, y0, f0, y1, f1, k, hist, past_switch } => {
                hist.ensure_chains(m);
                if let Err(e) = self.inside(m, lay, hist, *first..*end, *t0, y0, f0, *t1, y1, f1, k, *past_switch) {
                    self.error = Some(e);
                }
            }
            Job::At { t, y, sc } => self.record(m, lay, *t, y, sc),
        }
    }

    /// Record the samples `ks` strictly inside (t0, t1), on the step's Dormand–Prince
    /// continuous extension (fourth order) where its `stages` are given, else on the cubic
    /// Hermite interpolant of its ends; element states there are trials from the history
    /// committed at t0.
    #[allow(clippy::too_many_arguments)]
    fn inside(&mut self, m: &Model, lay: &Layout, hist: &History, ks: std::ops::Range<u64>, t0: f64, y0: &[f64], f0: &[f64], t1: f64, y1: &[f64], f1: &[f64], stages: &[Vec<f64>], past_switch: bool) -> Result<()> {
        let h = t1 - t0;
        // the samples of a step that ends just past a located switch lie before it: their
        // interpolant ends on the derivative of the laws before the switch (the frozen laws,
        // as the stages saw them), not after it (where a chain has snapped, its force has
        // dropped)
        let f1 = if past_switch {
            crate::system::rhs_with(m, lay, hist, t1, y1, &mut self.f_before, &mut self.stage, false, true)?;
            self.rhs_evals += 1;
            &self.f_before
        } else {
            f1
        };
        for k in ks {
            let ts = sample_time(k, self.dt, self.t_end);
            let th = (ts - t0) / h;
            for (i, x) in self.ytmp.iter_mut().enumerate() {
                *x = if stages.is_empty() { crate::solver::hermite(i, th, h, y0, f0, y1, f1) } else { crate::solver::dense_output(i, th, h, y0, y1, stages, f1) };
            }
            rhs(m, lay, hist, ts, &self.ytmp, &mut self.ftmp, &mut self.stage)?;
            self.rhs_evals += 1;
            self.peaks.track(lay, &self.stage);
            push_row(&mut self.rows, m, lay, self.e0, ts, &self.ytmp, &self.stage);
        }
        Ok(())
    }

    fn record(&mut self, m: &Model, lay: &Layout, t: f64, y: &[f64], sc: &Scratch) {
        push_row(&mut self.rows, m, lay, self.e0, t, y, sc);
    }

    /// The failure of a job done on a thread of its own, if any.
    pub fn take_error(&mut self) -> Option<SimError> {
        self.error.take()
    }

    /// Take over the rows of `later`, which follow this one's, with its peaks, counts and
    /// failure (this one's, being earlier, comes first).
    pub fn append(&mut self, mut later: Sampler) {
        for (a, b) in self.rows.series_mut().into_iter().zip(later.rows.series_mut()) {
            a.append(b);
        }
        self.peaks.merge(&later.peaks);
        self.rhs_evals += later.rhs_evals;
        if self.error.is_none() {
            self.error = later.error;
        }
    }

    /// Rows recorded so far.
    #[cfg(test)]
    pub fn rows(&self) -> usize {
        self.rows.time.len()
    }
}

/// Record the state y at t, evaluated in `sc`, as a row of the series in `o`.
fn push_row(o: &mut SimResult, m: &Model, lay: &Layout, e0: f64, t: f64, y: &[f64], sc: &Scratch) {
    o.time.push(t);
    let n = lay.n_cars;
    o.car_u.extend_from_slice(&y[lay.u..lay.u + n]);
    o.car_v.extend_from_slice(&y[lay.v..lay.v + n]);
    o.car_a.extend_from_slice(&sc.car_accel);
    o.car_friction.extend_from_slice(&sc.friction_force);
    o.iface_force.extend_from_slice(&sc.iface_force);
    o.iface_defl.extend_from_slice(&sc.iface_defl);
    o.elem_defl.extend(sc.leaves.iter().map(|s| s.d));
    o.elem_force.extend(sc.leaves.iter().map(|s| s.f));
    o.elem_branch.extend(sc.leaves.iter().map(|s| s.branch as f64));
    o.elem_work.extend((0..sc.leaves.len()).map(|l| leaf_work(m, lay, y, sc, l)));
    let first = o.elem_stored.len();
    o.elem_stored.extend(m.leaves.iter().zip(&sc.leaves).map(|(leaf, s)| leaf.element.stored_energy(s)));
    let stored: f64 = o.elem_stored[first..].iter().sum();
    let e = energies(m, lay, e0, y, sc);
    o.e_kinetic.push(e[0]);
    o.e_friction.push(e[1]);
    o.e_couplers.push(e[2]);
    o.e_car_bodies.push(e[3]);
    o.e_stored.push(stored);
    o.e_interfaces.push(e[4]);
    o.e_balance_error.push(e[5]);
}

/// Where the samples are evaluated and recorded.
pub(crate) enum Samples {
    Here(Box<Sampler>),
    Aside(Aside),
}

/// Jobs sent to a sampler aside at once: waking its thread costs more than a sample.
const JOBS_PER_BATCH: usize = 32;

/// Batches that may wait for a sampler aside before the steps wait for it.
const BATCHES_QUEUED: usize = 8;

/// Batches of jobs on their way from the steps to a sampler aside. When the steps are done,
/// the stepping thread takes the later half of what still waits and does it itself
/// ([`Queue::close`]), so that the two finish together.
pub(crate) struct Queue<T> {
    state: Mutex<Waiting<T>>,
    /// a batch has come, or the queue has closed
    filled: Condvar,
    /// a batch has been taken, or the sampler has gone
    taken: Condvar,
}

struct Waiting<T> {
    batches: VecDeque<T>,
    closed: bool,
    /// the sampler has stopped taking batches (it panicked: its join reports it)
    gone: bool,
}

impl<T> Default for Queue<T> {
    fn default() -> Self {
        Queue { state: Mutex::new(Waiting { batches: VecDeque::new(), closed: false, gone: false }), filled: Condvar::new(), taken: Condvar::new() }
    }
}

impl<T> Queue<T> {
    fn lock(&self) -> std::sync::MutexGuard<'_, Waiting<T>> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Add a batch, waiting while [`BATCHES_QUEUED`] wait already.
    fn put(&self, batch: T) {
        let mut w = self.lock();
        while w.batches.len() >= BATCHES_QUEUED && !w.gone {
            w = self.taken.wait(w).unwrap_or_else(|e| e.into_inner());
        }
        if !w.gone {
            w.batches.push_back(batch);
            self.filled.notify_one();
        }
    }

    /// The next batch for the sampler; None once the queue is closed and empty.
    pub fn take(&self) -> Option<T> {
        let mut w = self.lock();
        loop {
            if let Some(batch) = w.batches.pop_front() {
                self.taken.notify_one();
                return Some(batch);
            }
            if w.closed {
                return None;
            }
            w = self.filled.wait(w).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// Close the queue: the sampler ends once it has done what it takes. Returns the later
    /// half of the batches waiting, in order, for the stepping thread to do.
    fn close(&self) -> Vec<T> {
        let mut w = self.lock();
        w.closed = true;
        let keep = w.batches.len() - w.batches.len() / 2;
        let later = w.batches.split_off(keep).into();
        self.filled.notify_all();
        later
    }
}

/// Held by a sampler aside while it takes batches: should it unwind, the steps stop waiting
/// for it.
pub(crate) struct Taking<'a, T>(pub &'a Queue<T>);

impl<T> Drop for Taking<'_, T> {
    fn drop(&mut self) {
        self.0.lock().gone = true;
        self.0.taken.notify_all();
    }
}

/// The way to a sampler on a thread of its own: jobs go out in batches, and come back done for
/// their buffers to be used again.
pub(crate) struct Aside {
    queue: Arc<Queue<Vec<Job>>>,
    spent: Receiver<Vec<Job>>,
    batch: Vec<Job>,
    /// jobs done whose buffers are free
    pool: Vec<Job>,
}

impl Aside {
    pub fn new(queue: Arc<Queue<Vec<Job>>>, spent: Receiver<Vec<Job>>) -> Aside {
        Aside { queue, spent, batch: Vec::with_capacity(JOBS_PER_BATCH), pool: Vec::new() }
    }

    fn push(&mut self, job: Job) {
        self.batch.push(job);
        if self.batch.len() >= JOBS_PER_BATCH {
            self.flush();
        }
    }

    fn flush(&mut self) {
        if !self.batch.is_empty() {
            self.queue.put(std::mem::replace(&mut self.batch, Vec::with_capacity(JOBS_PER_BATCH)));
        }
    }

    /// A job done, for its buffers, if there is one.
    fn spare(&mut self) -> Option<Job> {
        if self.pool.is_empty() {
            while let Ok(done) = self.spent.try_recv() {
                self.pool.extend(done.into_iter().filter(|j| matches!(j, Job::Inside { .. })));
            }
        }
        self.pool.pop()
    }
}

/// What the stepping records: the samples (see [`Sampler`]), the peaks it sees itself and the
/// largest balance error over the committed states.
pub(crate) struct Recorder {
    samples: Samples,
    /// keep the time series (else only the first and the last state are recorded, for the
    /// summary, and no sample inside a step is evaluated)
    series: bool,
    output_dt: Option<f64>,
    next_k: u64,
    t_end: f64,
    e0: f64,
    peaks: Peaks,
    max_balance: f64,
    /// time of the last sample recorded
    last_t: f64,
}

impl Recorder {
    pub fn new(m: &Model, o: &Options, e0: f64, series: bool, samples: Samples) -> Recorder {
        Recorder { samples, series, output_dt: o.output_dt, next_k: 1, t_end: o.t_end, e0, peaks: Peaks::new(m), max_balance: 0.0, last_t: f64::NEG_INFINITY }
    }

    /// Record a committed state (evaluated in `sc`) as a sample.
    pub fn record(&mut self, m: &Model, lay: &Layout, t: f64, y: &[f64], sc: &Scratch) {
        match &mut self.samples {
            Samples::Here(s) => s.record(m, lay, t, y, sc),
            Samples::Aside(aside) => aside.push(Job::At { t, y: y.to_vec(), sc: sc.clone() }),
        }
        self.last_t = t;
    }

    fn next_sample_time(&self) -> f64 {
        self.sample_time_at(self.next_k)
    }

    fn sample_time_at(&self, k: u64) -> f64 {
        match self.output_dt {
            Some(dt) => sample_time(k, dt, self.t_end),
            None => f64::INFINITY,
        }
    }

    /// Whether a sample lies strictly inside (t0, t1) of the step that ends at t1.
    pub fn samples_before(&self, t1: f64) -> bool {
        self.series && self.next_sample_time() < t1 - 1e-12 * t1.abs().max(1.0)
    }

    /// Record the samples strictly inside (t0, `upto`) (see [`Sampler`]), the step just taken,
    /// on the interpolant of the step from (t0, y0, f0) to (t1, y1, f1) with Dormand–Prince
    /// `stages` k[0..6] (or none: the cubic Hermite interpolant): that step itself, or where
    /// its end came from the interpolant of a longer one (`t1` > `upto`), that one; element
    /// states there are trials from the history committed at t0.
    #[allow(clippy::too_many_arguments)]
    pub fn sample_inside(&mut self, m: &Model, lay: &Layout, hist: &History, upto: f64, t0: f64, y0: &[f64], f0: &[f64], t1: f64, y1: &[f64], f1: &[f64], stages: &[Vec<f64>], past_switch: bool) -> Result<()> {
        let first = self.next_k;
        while self.samples_before(upto) {
            self.next_k += 1;
        }
        let end = self.next_k;
        if first == end {
            return Ok(());
        }
        self.last_t = self.sample_time_at(end - 1);
        match &mut self.samples {
            Samples::Here(s) => s.inside(m, lay, hist, first..end, t0, y0, f0, t1, y1, f1, stages, past_switch),
            Samples::Aside(aside) => {
                // the buffers of a job done, else new ones
                let job = match aside.spare() {
                    Some(Job::Inside { y0: mut a, f0: mut b, y1: mut c, f1: mut d, mut k, hist: mut g, .. }) => {
                        a.copy_from_slice(y0);
                        b.copy_from_slice(f0);
                        c.copy_from_slice(y1);
                        d.copy_from_slice(f1);
                        k.resize_with(stages.len(), Vec::new);
                        for (to, from) in k.iter_mut().zip(stages) {
                            to.clone_from(from);
                        }
                        g.copy_from(hist);
                        Job::Inside { first, end, t0, t1, y0: a, f0: b, y1: c, f1: d, k, hist: g, past_switch }
                    }
                    _ => Job::Inside { first, end, t0, t1, y0: y0.to_vec(), f0: f0.to_vec(), y1: y1.to_vec(), f1: f1.to_vec(), k: stages.to_vec(), hist: hist.for_samples(), past_switch },
                };
                aside.push(job);
                Ok(())
            }
        }
    }

    /// Called after every accepted step with the committed state: tracks peaks and records the
    /// sample that falls on the step end.
    pub fn sample_at_step_end(&mut self, m: &Model, lay: &Layout, t: f64, y: &[f64], sc: &Scratch) {
        self.track_peaks(lay, sc);
        let e = energies(m, lay, self.e0, y, sc);
        self.max_balance = self.max_balance.max(e[5].abs());
        let eps = 1e-12 * t.abs().max(1.0);
        let at_end = reached_end(t, self.t_end);
        if !self.series {
            if at_end {
                self.record(m, lay, t, y, sc);
            }
            return;
        }
        match self.output_dt {
            None => self.record(m, lay, t, y, sc),
            Some(_) => {
                let ts = self.next_sample_time();
                // and the final state, unless it is a sample already
                if (ts - t).abs() <= eps || (at_end && self.last_t < t - eps) {
                    self.record(m, lay, t, y, sc);
                    self.next_k += 1;
                }
            }
        }
    }

    /// Peaks over every committed state, also those a massless chain leaves at once (the
    /// trigger force of a tube before it settles on its plateau).
    pub fn track_peaks(&mut self, lay: &Layout, sc: &Scratch) {
        self.peaks.track(lay, sc);
    }

    /// Peaks of the interfaces `ifaces`, of their elements and of the cars `cars` from `sc`
    /// (an evaluation of just those, [`crate::system::eval_around`]).
    pub fn track_peaks_of(&mut self, m: &Model, ifaces: &[usize], cars: &[usize], sc: &Scratch) {
        let p = &mut self.peaks;
        for &i in ifaces {
            p.iface_force[i] = p.iface_force[i].max(sc.iface_force[i]);
            p.iface_defl[i] = p.iface_defl[i].max(sc.iface_defl[i]);
            for &l in &m.interfaces[i].leaves {
                p.elem_force[l] = p.elem_force[l].max(sc.leaves[l].f);
                p.elem_defl[l] = p.elem_defl[l].max(sc.leaves[l].d);
            }
        }
        for &j in cars {
            p.accel[j] = p.accel[j].max(sc.car_accel[j].abs());
        }
    }

    /// Peaks of the interfaces `ifaces` and of their elements from `values`: for each
    /// interface its force and deflection, then the force and deflection of each of its
    /// elements (as [`crate::solver`]'s bracket of a switch holds them; empty: none).
    pub fn track_bracket_peaks(&mut self, m: &Model, ifaces: &[usize], values: &[f64]) {
        let p = &mut self.peaks;
        let mut at = values.iter();
        for &i in ifaces {
            let (Some(&f), Some(&d)) = (at.next(), at.next()) else { return };
            p.iface_force[i] = p.iface_force[i].max(f);
            p.iface_defl[i] = p.iface_defl[i].max(d);
            for &l in &m.interfaces[i].leaves {
                if let (Some(&f), Some(&d)) = (at.next(), at.next()) {
                    p.elem_force[l] = p.elem_force[l].max(f);
                    p.elem_defl[l] = p.elem_defl[l].max(d);
                }
            }
        }
    }

    /// No more jobs for a sampler aside: it ends once it has done what it takes. Returns the
    /// batches left for this thread to do ([`Queue::close`]; none when the samples are here).
    pub fn stop_sending(&mut self) -> Vec<Vec<Job>> {
        match &mut self.samples {
            Samples::Aside(aside) => {
                aside.flush();
                aside.queue.close()
            }
            Samples::Here(_) => Vec::new(),
        }
    }

    /// The result, with the sampler `aside` if it ran on a thread of its own (else the one here).
    pub fn finish(self, m: &Model, o: &Options, mut stats: SolverStats, events: Vec<Event>, hist: History, aside: Option<Sampler>) -> SimResult {
        let mut sampler = match self.samples {
            Samples::Here(s) => *s,
            Samples::Aside(_) => aside.expect("the sampler that ran aside is given back"),
        };
        let mut peaks = self.peaks;
        peaks.merge(&sampler.peaks);
        stats.rhs_evaluations += sampler.rhs_evals;
        stats.method = match o.method {
            Method::Rk4 => "rk4".into(),
            Method::Dopri5 => "dopri5".into(),
        };
        match o.method {
            Method::Rk4 => stats.dt_s = Some(o.dt),
            Method::Dopri5 => {
                stats.rtol = Some(o.rtol);
                stats.atol = Some(o.atol);
            }
        }
        let last = sampler.rows.time.len() - 1;
        let ns = m.leaves.len();
        let row = |v: &Vec<f64>, k: usize, w: usize| v[last * w + k];
        let mut by_kind: BTreeMap<String, f64> = BTreeMap::new();
        let mut elements = Vec::new();
        for (l, leaf) in m.leaves.iter().enumerate() {
            let s = &hist.leaves[l];
            let work = row(&sampler.rows.elem_work, l, ns);
            let stored = leaf.element.stored_energy(s);
            *by_kind.entry(leaf.kind.to_string()).or_default() += work;
            let cap = leaf.element.capacity();
            elements.push(ElementSummary {
                name: leaf.name.clone(),
                interface: m.interfaces[leaf.interface].name.clone(),
                kind: leaf.kind.into(),
                category: leaf.category,
                max_deflection_m: s.max_d.max(peaks.elem_defl[l]),
                capacity_m: cap,
                peak_force_n: peaks.elem_force[l],
                work_j: work,
                stored_j: stored,
                dissipated_j: work - stored,
                limit_exceeded: s.flags & crate::element::flag::LIMIT != 0,
                final_state: branch::name(s.branch).into(),
            });
        }
        let car_name = |c: Option<usize>| c.map(|c| m.cars[c].name.clone()).unwrap_or_else(|| crate::model::WALL.into());
        let interfaces = m
            .interfaces
            .iter()
            .enumerate()
            .map(|(i, f)| InterfaceSummary {
                name: f.name.clone(),
                rear: car_name(f.rear),
                front: car_name(f.front),
                peak_force_n: peaks.iface_force[i],
                max_deflection_m: peaks.iface_defl[i],
                work_j: f.leaves.iter().map(|&l| row(&sampler.rows.elem_work, l, ns)).sum(),
            })
            .collect();
        let nc = m.cars.len();
        let cars = m
            .cars
            .iter()
            .enumerate()
            .map(|(j, c)| CarSummary {
                name: c.name.clone(),
                train: c.train.clone(),
                peak_acceleration_mps2: peaks.accel[j],
                final_speed_mps: row(&sampler.rows.car_v, j, nc),
                final_displacement_m: row(&sampler.rows.car_u, j, nc),
            })
            .collect();
        let o_ = &sampler.rows;
        let summary = Summary {
            initial_energy_j: self.e0,
            final_kinetic_j: o_.e_kinetic[last],
            absorbed_couplers_j: o_.e_couplers[last],
            absorbed_car_bodies_j: o_.e_car_bodies[last],
            friction_j: o_.e_friction[last],
            stored_elastic_final_j: o_.e_stored[last],
            balance_error: o_.e_balance_error[last],
            max_abs_balance_error: self.max_balance.max(o_.e_balance_error.iter().fold(0.0, |a: f64, b| a.max(b.abs()))),
            energy_by_kind_j: by_kind,
            elements,
            interfaces,
            cars,
        };
        sampler.rows.stats = stats;
        sampler.rows.events = events;
        sampler.rows.summary = Some(summary);
        if self.series {
            sampler.rows
        } else {
            sampler.rows.without_series()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sampler takes the batches in order; closing leaves it the earlier half of those
    /// waiting and hands the later half, in order, to the stepping thread.
    #[test]
    fn a_closed_queue_splits_what_waits_in_order() {
        let q = Queue::default();
        (1..=5).for_each(|b| q.put(b));
        assert_eq!(q.take(), Some(1));
        assert_eq!(q.close(), vec![4, 5]);
        assert_eq!((q.take(), q.take(), q.take()), (Some(2), Some(3), None));
        assert!(q.close().is_empty());
    }

    /// Once the sampler has gone (it unwound), the steps no longer wait for room.
    #[test]
    fn a_full_queue_does_not_wait_for_a_sampler_that_has_gone() {
        let q = Queue::default();
        (0..BATCHES_QUEUED).for_each(|b| q.put(b));
        drop(Taking(&q));
        q.put(99);
        assert_eq!(q.close().len(), BATCHES_QUEUED / 2);
    }
}
