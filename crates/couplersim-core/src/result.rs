//! Output sampling (separate from stepping) and the results: time series of cars, interfaces,
//! elements and energies, and the end figures in the paper's categories.
use crate::element::{branch, Category};
use crate::error::Result;
use crate::model::Model;
use crate::solver::{Method, Options};
use crate::system::{rhs, History, Layout, Scratch};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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

/// End figures, SI units (J, m, N). `balance_error` is relative to the initial energy.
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

pub(crate) struct Recorder {
    out: SimResult,
    /// keep the time series (else only the first and the last state are recorded, for the
    /// summary, and no sample inside a step is evaluated)
    series: bool,
    output_dt: Option<f64>,
    next_k: u64,
    t_end: f64,
    e0: f64,
    ytmp: Vec<f64>,
    ftmp: Vec<f64>,
    pub rhs_evals: u64,
    peak_elem_force: Vec<f64>,
    /// largest element deflections at the samples, located switches and free turns (the
    /// committed states hold theirs in `max_d`)
    max_elem_defl: Vec<f64>,
    peak_iface_force: Vec<f64>,
    max_iface_defl: Vec<f64>,
    peak_accel: Vec<f64>,
    max_balance: f64,
}

impl Recorder {
    pub fn new(m: &Model, lay: &Layout, o: &Options, e0: f64, series: bool) -> Recorder {
        // room for every sample on a fixed output grid (no regrowth of the big series), up to
        // 256 MiB in all: a finer grid grows as it goes
        let (n, ni, nl) = (m.cars.len(), m.interfaces.len(), m.leaves.len());
        let width = 1 + 4 * n + 2 * ni + 5 * nl + 7;
        let samples = o.output_dt.filter(|_| series).map_or(0, |dt| ((o.t_end / dt).ceil() as usize).saturating_add(2).min((32 << 20) / width));
        let room = |width: usize| Vec::with_capacity(samples.saturating_mul(width));
        let out = SimResult {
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
        Recorder {
            out,
            series,
            output_dt: o.output_dt,
            next_k: 1,
            t_end: o.t_end,
            e0,
            ytmp: vec![0.0; lay.len],
            ftmp: vec![0.0; lay.len],
            rhs_evals: 0,
            peak_elem_force: vec![0.0; m.leaves.len()],
            max_elem_defl: vec![f64::NEG_INFINITY; m.leaves.len()],
            peak_iface_force: vec![0.0; m.interfaces.len()],
            max_iface_defl: vec![0.0; m.interfaces.len()],
            peak_accel: vec![0.0; m.cars.len()],
            max_balance: 0.0,
        }
    }

    fn leaf_work(m: &Model, lay: &Layout, y: &[f64], sc: &Scratch, l: usize) -> f64 {
        match m.leaves[l].work_index {
            Some(q) => y[lay.w_rate + q],
            None => sc.leaves[l].work,
        }
    }

    /// Energy figures of a state: (kinetic, friction, couplers, car bodies, interfaces, balance error).
    fn energies(&self, m: &Model, lay: &Layout, y: &[f64], sc: &Scratch) -> [f64; 6] {
        let ke: f64 = m.cars.iter().enumerate().map(|(j, c)| 0.5 * c.mass * y[lay.v + j].powi(2)).sum();
        let fr: f64 = y[lay.w_fric..lay.w_fric + lay.n_cars].iter().sum();
        let wi: f64 = y[lay.w_iface..lay.w_fric].iter().sum();
        let (mut cp, mut cb) = (0.0, 0.0);
        for (l, leaf) in m.leaves.iter().enumerate() {
            let w = Self::leaf_work(m, lay, y, sc, l);
            match leaf.category {
                Category::Coupler => cp += w,
                Category::CarBody => cb += w,
            }
        }
        let err = (self.e0 - ke - fr - cp - cb) / self.e0.max(f64::MIN_POSITIVE);
        [ke, fr, cp, cb, wi, err]
    }

    pub fn record(&mut self, m: &Model, lay: &Layout, t: f64, y: &[f64], sc: &Scratch) {
        let o = &mut self.out;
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
        o.elem_work.extend((0..sc.leaves.len()).map(|l| Self::leaf_work(m, lay, y, sc, l)));
        let first = o.elem_stored.len();
        o.elem_stored.extend(m.leaves.iter().zip(&sc.leaves).map(|(leaf, s)| leaf.element.stored_energy(s)));
        let stored: f64 = o.elem_stored[first..].iter().sum();
        let e = self.energies(m, lay, y, sc);
        let o = &mut self.out;
        o.e_kinetic.push(e[0]);
        o.e_friction.push(e[1]);
        o.e_couplers.push(e[2]);
        o.e_car_bodies.push(e[3]);
        o.e_stored.push(stored);
        o.e_interfaces.push(e[4]);
        o.e_balance_error.push(e[5]);
    }

    fn next_sample_time(&self) -> f64 {
        match self.output_dt {
            Some(dt) => (self.next_k as f64 * dt).min(self.t_end),
            None => f64::INFINITY,
        }
    }

    /// Record the samples strictly inside (t0, t1) by cubic Hermite interpolation of the state;
    /// element states there are trials from the history committed at t0.
    #[allow(clippy::too_many_arguments)]
    pub fn sample_inside(&mut self, m: &Model, lay: &Layout, hist: &History, t0: f64, y0: &[f64], f0: &[f64], t1: f64, y1: &[f64], f1: &[f64], stage: &mut Scratch) -> Result<()> {
        if !self.series {
            return Ok(());
        }
        let h = t1 - t0;
        let eps = 1e-12 * t1.abs().max(1.0);
        loop {
            let ts = self.next_sample_time();
            if !(ts < t1 - eps) {
                return Ok(());
            }
            for (i, x) in self.ytmp.iter_mut().enumerate() {
                *x = crate::solver::hermite(i, (ts - t0) / h, h, y0, f0, y1, f1);
            }
            let ytmp = std::mem::take(&mut self.ytmp);
            let mut ftmp = std::mem::take(&mut self.ftmp);
            rhs(m, lay, hist, ts, &ytmp, &mut ftmp, stage)?;
            self.rhs_evals += 1;
            self.track_peaks(lay, stage);
            self.record(m, lay, ts, &ytmp, stage);
            self.ytmp = ytmp;
            self.ftmp = ftmp;
            self.next_k += 1;
        }
    }

    /// Called after every accepted step with the committed state: tracks peaks and records the
    /// sample that falls on the step end.
    pub fn sample_at_step_end(&mut self, m: &Model, lay: &Layout, t: f64, y: &[f64], sc: &Scratch) {
        self.track_peaks(lay, sc);
        let e = self.energies(m, lay, y, sc);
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
                if (ts - t).abs() <= eps || (at_end && self.out.time.last().map_or(true, |&l| l < t - eps)) {
                    self.record(m, lay, t, y, sc);
                    self.next_k += 1;
                }
            }
        }
    }

    /// Peaks over every committed state, also those a massless chain leaves at once (the
    /// trigger force of a tube before it settles on its plateau).
    pub fn track_peaks(&mut self, lay: &Layout, sc: &Scratch) {
        for (l, s) in sc.leaves.iter().enumerate() {
            self.peak_elem_force[l] = self.peak_elem_force[l].max(s.f);
            self.max_elem_defl[l] = self.max_elem_defl[l].max(s.d);
        }
        for i in 0..sc.iface_force.len() {
            self.peak_iface_force[i] = self.peak_iface_force[i].max(sc.iface_force[i]);
            self.max_iface_defl[i] = self.max_iface_defl[i].max(sc.iface_defl[i]);
        }
        for j in 0..lay.n_cars {
            self.peak_accel[j] = self.peak_accel[j].max(sc.car_accel[j].abs());
        }
    }

    /// Peaks of the interfaces `ifaces` and of their elements from `values`: for each
    /// interface its force and deflection, then the force and deflection of each of its
    /// elements (as [`crate::solver`]'s bracket of a switch holds them; empty: none).
    pub fn track_bracket_peaks(&mut self, m: &Model, ifaces: &[usize], values: &[f64]) {
        let mut at = values.iter();
        for &i in ifaces {
            let (Some(&f), Some(&d)) = (at.next(), at.next()) else { return };
            self.peak_iface_force[i] = self.peak_iface_force[i].max(f);
            self.max_iface_defl[i] = self.max_iface_defl[i].max(d);
            for &l in &m.interfaces[i].leaves {
                if let (Some(&f), Some(&d)) = (at.next(), at.next()) {
                    self.peak_elem_force[l] = self.peak_elem_force[l].max(f);
                    self.max_elem_defl[l] = self.max_elem_defl[l].max(d);
                }
            }
        }
    }

    pub fn finish(mut self, m: &Model, o: &Options, mut stats: SolverStats, events: Vec<Event>, hist: History) -> SimResult {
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
        let last = self.out.time.len() - 1;
        let ns = m.leaves.len();
        let row = |v: &Vec<f64>, k: usize, w: usize| v[last * w + k];
        let mut by_kind: BTreeMap<String, f64> = BTreeMap::new();
        let mut elements = Vec::new();
        for (l, leaf) in m.leaves.iter().enumerate() {
            let s = &hist.leaves[l];
            let work = row(&self.out.elem_work, l, ns);
            let stored = leaf.element.stored_energy(s);
            *by_kind.entry(leaf.kind.to_string()).or_default() += work;
            let cap = leaf.element.capacity();
            elements.push(ElementSummary {
                name: leaf.name.clone(),
                interface: m.interfaces[leaf.interface].name.clone(),
                kind: leaf.kind.into(),
                category: leaf.category,
                max_deflection_m: s.max_d.max(self.max_elem_defl[l]),
                capacity_m: cap,
                peak_force_n: self.peak_elem_force[l],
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
                peak_force_n: self.peak_iface_force[i],
                max_deflection_m: self.max_iface_defl[i],
                work_j: f.leaves.iter().map(|&l| row(&self.out.elem_work, l, ns)).sum(),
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
                peak_acceleration_mps2: self.peak_accel[j],
                final_speed_mps: row(&self.out.car_v, j, nc),
                final_displacement_m: row(&self.out.car_u, j, nc),
            })
            .collect();
        let o_ = &self.out;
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
        self.out.stats = stats;
        self.out.events = events;
        self.out.summary = Some(summary);
        if self.series {
            self.out
        } else {
            self.out.without_series()
        }
    }
}
