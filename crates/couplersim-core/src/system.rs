//! The right-hand side of the equations of motion, M ẍ = F_c + F_f (paper eq. (1)), together
//! with the force equilibrium of the massless series chains and the wheel–rail friction.
//!
//! State vector layout (see [`Layout`]): car displacements u, car velocities v, deflections of
//! the rate elements that sit in series chains, and the work quadratures (rate elements,
//! interfaces, friction per car). Element history lives outside the vector, in the committed
//! [`History`]; an evaluation reads it and writes trial states into a [`Scratch`].
use crate::element::{Element, LeafState, Prepared, BIG};
use crate::error::{Result, SimError};
use crate::model::{Model, Node};
use crate::roots::solve_increasing;

/// Friction regime of a car.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// not braked
    Free,
    /// braked and at rest: friction holds the car up to the static limit
    Stuck,
    /// braked and sliding in direction ±1
    Slip(i8),
}

#[derive(Debug, Clone, Copy)]
pub struct Layout {
    pub n_cars: usize,
    pub u: usize,
    pub v: usize,
    pub s: usize,
    pub w_rate: usize,
    pub w_iface: usize,
    pub w_fric: usize,
    pub len: usize,
}

impl Layout {
    pub fn of(m: &Model) -> Layout {
        let n = m.n_cars();
        let u = 0;
        let v = n;
        let s = 2 * n;
        let w_rate = s + m.n_rate_states;
        let w_iface = w_rate + m.n_rate_work;
        let w_fric = w_iface + m.interfaces.len();
        Layout { n_cars: n, u, v, s, w_rate, w_iface, w_fric, len: w_fric + n }
    }
}

/// How the force of a series node was last solved: where the next solve starts.
#[derive(Debug, Clone, Copy, Default)]
pub struct SeriesMemo {
    /// total deflection of the static members
    pub target: f64,
    /// their compliance (the residual's slope) at the solution
    pub slope: f64,
    /// final bracket of the solve (lo < hi at a jump)
    pub lo: f64,
    pub hi: f64,
}

/// Where the law of a static member of a series starts to fall ([`Eval::falls_ahead`]).
#[derive(Clone, Copy)]
struct FallingYield<'e> {
    /// the element that flows
    leaf: usize,
    /// the member's force and deflection there
    force: f64,
    deflection: f64,
    /// the knots of the element's law, where they are the member's (none in a series inside
    /// a group)
    knots: &'e [f64],
}

/// How [`Eval::softening_force`] solved a series: the member whose law falls (index in the
/// series), the others' states at the chain's yield ([`Bases`]; none in a stage), the members'
/// compliance summed, and whether the falling member is on a flat piece (infinite compliance).
struct Softened {
    member: usize,
    bases: Bases,
    compliance: f64,
    flat: bool,
}

/// The states at a chain's yield from which the other members of a series go on
/// ([`Eval::softening_force`]): of each single element, and in a history of their own, of the
/// elements of the parallel groups (None: no group, or in a stage).
struct Bases {
    leaves: Vec<Option<(LeafState, Prepared)>>,
    groups: Option<Box<History>>,
}

/// A series node of single static elements that all have frozen laws, straight lines but
/// for at most one (a rubber on a curve): its deflection at force F is
/// δ(F) = p + c·F + d_curved(F). The stages solve this at once on the frozen laws (on the
/// curved member's segment), and the stages on the ordinary laws (RK4's, or any without event
/// location) where the lines still hold, with one inverse per iteration instead of one per
/// member ([`Eval::chain_force`]); so do the evaluations with trial states, writing the
/// straight members' states from their lines ([`Eval::chain_states`]). Built at each commit
/// from the members' frozen laws ([`History::take`]).
#[derive(Debug, Clone, Copy)]
pub struct FrozenChain {
    /// the straight members' plastic sets and compliances, summed
    p: f64,
    c: f64,
    /// the member that is no straight line (leaf), if any
    curved: Option<usize>,
    /// the force range over which every straight member is still on its ordinary law (with
    /// the slack that widens the frozen laws' ranges), and the largest force that slack
    /// amounts to
    f_min: f64,
    f_max: f64,
    slack_force: f64,
}

impl FrozenChain {
    fn of(m: &Model, prep: &[Prepared], slack: f64, n: usize) -> Option<FrozenChain> {
        let Node::Series { statics, rates, kinematic: None } = &m.nodes[n] else { return None };
        if !rates.is_empty() {
            return None;
        }
        let mut ch = FrozenChain { p: 0.0, c: 0.0, curved: None, f_min: f64::NEG_INFINITY, f_max: f64::INFINITY, slack_force: 0.0 };
        for &member in statics {
            let Node::Leaf(l) = m.nodes[member] else { return None };
            match prep[l].frozen_line() {
                Some((p, k, f_min, f_max)) => {
                    ch.p += p;
                    ch.c += 1.0 / k;
                    ch.f_min = ch.f_min.max(f_min);
                    ch.f_max = ch.f_max.min(f_max);
                    ch.slack_force = ch.slack_force.max(k * slack);
                }
                // (the curved member is a rubber: a series with a flowing tube takes the long
                // way, see Eval::plateau_force)
                None if Element::can_freeze(&prep[l]) && matches!(m.leaves[l].element, Element::Rubber(_)) && ch.curved.is_none() => ch.curved = Some(l),
                None => return None,
            }
        }
        Some(ch)
    }
}

/// The constants of leaf `l` in committed state `c` ([`Element::prepare_frozen`]), without a
/// held force inside a parallel group ([`Prepared::without_held_force`]).
fn prepare(m: &Model, l: usize, c: &LeafState, kink_min_change: f64, frozen_slack: f64) -> Prepared {
    let p = m.leaves[l].element.prepare_frozen(c, kink_min_change, frozen_slack);
    if m.leaves[l].in_parallel {
        p.without_held_force()
    } else {
        p
    }
}

/// Committed history: what only an accepted step may change.
#[derive(Debug, Clone)]
pub struct History {
    pub leaves: Vec<LeafState>,
    pub node_force: Vec<f64>,
    pub series: Vec<SeriesMemo>,
    pub modes: Vec<Mode>,
    /// per leaf: what its law needs from the committed state (Element::prepare_frozen), looked
    /// up once per commit instead of in every trial and inverse of the series solves
    pub prep: Vec<Prepared>,
    /// per node: its [`FrozenChain`], if it is one (empty: none, see [`History::for_samples`])
    pub chains: Vec<Option<FrozenChain>>,
    /// per leaf: the count of preparations, over all leaves, at its last one (copies compare
    /// these instead of the constants, [`History::copy_from`])
    prep_count: Vec<u64>,
    preparations: u64,
    /// the kinks of the frozen laws and the slack of their ranges (m) (see
    /// [`crate::element::Element::prepare_frozen`])
    pub kink_min_change: f64,
    pub frozen_slack: f64,
}

impl History {
    pub fn initial(m: &Model, kink_min_change: f64, frozen_slack: f64) -> History {
        let leaves = vec![LeafState::default(); m.leaves.len()];
        let prep: Vec<Prepared> = leaves.iter().enumerate().map(|(l, c)| prepare(m, l, c, kink_min_change, frozen_slack)).collect();
        let mut h = History {
            kink_min_change,
            frozen_slack,
            chains: Vec::new(),
            prep,
            prep_count: vec![0; m.leaves.len()],
            preparations: 0,
            leaves,
            node_force: vec![0.0; m.nodes.len()],
            series: vec![SeriesMemo::default(); m.nodes.len()],
            modes: m.cars.iter().map(|c| if c.friction.is_some() { Mode::Stuck } else { Mode::Free }).collect(),
        };
        h.ensure_chains(m);
        h
    }

    /// Build the [`FrozenChain`]s of a history that has none ([`History::for_samples`]: the
    /// output samples' evaluations use them too, see [`Eval::chain_states`]).
    pub fn ensure_chains(&mut self, m: &Model) {
        if self.chains.is_empty() {
            self.chains.extend((0..m.nodes.len()).map(|n| FrozenChain::of(m, &self.prep, self.frozen_slack, n)));
        }
    }

    /// Commit the trial states of an evaluation.
    pub fn take(&mut self, m: &Model, end: &Scratch) {
        let before = self.preparations;
        for (l, leaf) in m.leaves.iter().enumerate() {
            // a state unchanged in what the constants depend on (bit for bit) keeps them
            if !leaf.element.same_preparation(&self.leaves[l], &end.leaves[l]) {
                self.prep[l] = prepare(m, l, &end.leaves[l], self.kink_min_change, self.frozen_slack);
                self.preparations += 1;
                self.prep_count[l] = self.preparations;
            }
        }
        // a chain is built from its members' constants: it changes with them only
        for (n, ch) in self.chains.iter_mut().enumerate() {
            if let Node::Series { statics, .. } = &m.nodes[n] {
                if statics.iter().any(|&k| matches!(m.nodes[k], Node::Leaf(l) if self.prep_count[l] > before)) {
                    *ch = FrozenChain::of(m, &self.prep, self.frozen_slack, n);
                }
            }
        }
        self.leaves.copy_from_slice(&end.leaves);
        self.node_force.copy_from_slice(&end.node_force);
        self.series.copy_from_slice(&end.series);
        self.modes.copy_from_slice(&end.modes);
    }

    /// A copy for the output samples, evaluations with trial states: without the frozen
    /// chains (so less to copy for a sampler aside, which builds them itself,
    /// [`History::ensure_chains`]).
    pub fn for_samples(&self) -> History {
        let History { leaves, node_force, series, modes, prep, chains: _, prep_count, preparations, kink_min_change, frozen_slack } = self;
        History {
            leaves: leaves.clone(),
            node_force: node_force.clone(),
            series: series.clone(),
            modes: modes.clone(),
            prep: prep.clone(),
            chains: Vec::new(),
            prep_count: prep_count.clone(),
            preparations: *preparations,
            kink_min_change: *kink_min_change,
            frozen_slack: *frozen_slack,
        }
    }

    /// `*self = o.for_samples()` in the buffers `self` has (a sampler aside gets a history per
    /// step), for `self` an earlier copy of `o` or of the history it came from: the constants
    /// of a leaf are copied only where they were prepared since.
    pub fn copy_from(&mut self, o: &History) {
        let History { leaves, node_force, series, modes, prep, chains: _, prep_count, preparations, kink_min_change, frozen_slack } = o;
        self.leaves.clone_from(leaves);
        self.node_force.clone_from(node_force);
        self.series.clone_from(series);
        self.modes.clone_from(modes);
        for (l, &count) in prep_count.iter().enumerate() {
            if self.prep_count[l] != count {
                self.prep[l] = prep[l];
                self.prep_count[l] = count;
            }
        }
        self.preparations = *preparations;
        self.chains.clear();
        self.kink_min_change = *kink_min_change;
        self.frozen_slack = *frozen_slack;
    }
}

/// Trial quantities written by one evaluation.
#[derive(Debug, Clone)]
pub struct Scratch {
    pub leaves: Vec<LeafState>,
    pub node_force: Vec<f64>,
    pub series: Vec<SeriesMemo>,
    pub modes: Vec<Mode>,
    pub iface_force: Vec<f64>,
    pub iface_defl: Vec<f64>,
    pub car_accel: Vec<f64>,
    pub friction_force: Vec<f64>,
    /// per interface: the element that took a jump of the series equilibrium (a plateau that
    /// flowed, a bolt that broke), if any
    pub jump: Vec<Option<usize>>,
    /// per leaf: a frozen law was evaluated outside the range where it is the ordinary one
    /// (see [`crate::element::Element::frozen_holds`]); `any_left`: for one leaf at least
    pub left: Vec<bool>,
    pub any_left: bool,
    /// a car's friction regime changed in an evaluation on the frozen laws (its law kinks
    /// there: the stages continue the committed regimes, see [`car_motion`])
    pub cars_left: bool,
}

impl Scratch {
    pub fn new(m: &Model) -> Scratch {
        let n = m.n_cars();
        Scratch {
            leaves: vec![LeafState::default(); m.leaves.len()],
            node_force: vec![0.0; m.nodes.len()],
            series: vec![SeriesMemo::default(); m.nodes.len()],
            modes: vec![Mode::Free; n],
            iface_force: vec![0.0; m.interfaces.len()],
            iface_defl: vec![0.0; m.interfaces.len()],
            car_accel: vec![0.0; n],
            friction_force: vec![0.0; n],
            jump: vec![None; m.interfaces.len()],
            left: vec![false; m.leaves.len()],
            any_left: false,
            cars_left: false,
        }
    }
}

struct Eval<'a> {
    m: &'a Model,
    h: &'a History,
    s: &'a [f64],
    ds: &'a mut [f64],
    dw: &'a mut [f64],
    out: &'a mut Scratch,
    t: f64,
    iface: usize,
    /// compute element work too (end-of-step and output evaluations; stages do without)
    with_work: bool,
    /// write the trial states of the static members of series chains (the stages need only
    /// the forces, see [`Eval::frozen_left`])
    states: bool,
    /// the integrator's stages: the elements that can continue their committed regime do so
    /// ([`crate::element::Element::frozen_force`])
    frozen: bool,
    /// whether a frozen law evaluated outside its range is marked ([`Eval::mark_left`]): not
    /// at the trial points of an inner solve (a parallel group's deflection, the rate of a
    /// rate member that is no single element), only where its solution is evaluated
    marking: bool,
}

impl<'a> Eval<'a> {
    /// The frozen law of leaf `l` at (d, rate), writing its trial state; None when not frozen.
    #[inline(always)]
    fn frozen_trial(&mut self, l: usize, d: f64, rate: f64) -> Option<f64> {
        if !self.frozen {
            return None;
        }
        let (c, k_c, el) = (&self.h.leaves[l], &self.h.prep[l], &self.m.leaves[l].element);
        let f = el.frozen_force(c, k_c, d)?;
        if !el.frozen_holds(k_c, d) {
            self.mark_left(l);
        }
        self.out.leaves[l] = LeafState { d, f, rate, max_d: c.max_d.max(d), ..*c };
        Some(f)
    }

    /// Leaf `l`'s frozen law was evaluated outside the range where it is the ordinary one.
    #[inline]
    fn mark_left(&mut self, l: usize) {
        if self.marking {
            self.out.left[l] = true;
            self.out.any_left = true;
        }
    }

    /// Inverse of the frozen law of leaf `l`; None when not frozen.
    #[inline(always)]
    fn frozen_inverse(&self, l: usize, f: f64) -> Option<(f64, f64)> {
        if !self.frozen {
            return None;
        }
        self.m.leaves[l].element.frozen_deflection(&self.h.leaves[l], &self.h.prep[l], f)
    }

    fn fail(&self) -> SimError {
        SimError::NoConvergence { time_s: self.t, location: format!("interface '{}'", self.m.interfaces[self.iface].name) }
    }

    /// [`Eval::force`] with the usual static member of a series, a single element, inline.
    /// Anything else, or a force that is not finite (reported by `force`), goes the long way.
    #[inline(always)]
    fn force_fast(&mut self, n: usize, d: f64, rate: f64) -> Result<f64> {
        if let Node::Leaf(l) = &self.m.nodes[n] {
            let (l, leaf) = (*l, &self.m.leaves[*l]);
            if leaf.work_index.is_none() {
                if let Some(f) = self.frozen_trial(l, d, rate) {
                    self.out.node_force[n] = f;
                    return Ok(f);
                }
                let st = &mut self.out.leaves[l];
                leaf.element.trial_prepared(&self.h.leaves[l], &self.h.prep[l], d, rate, self.with_work, st);
                if st.f.is_finite() {
                    self.out.node_force[n] = st.f;
                    return Ok(st.f);
                }
            }
        }
        self.force(n, d, rate)
    }

    /// Force of node `n` at deflection `d` and rate `rate`; writes the trial states below it.
    fn force(&mut self, n: usize, d: f64, rate: f64) -> Result<f64> {
        let f = match &self.m.nodes[n] {
            Node::Leaf(l) => {
                let l = *l;
                let leaf = &self.m.leaves[l];
                if let Some(q) = leaf.work_index {
                    let (el, k_c) = (&leaf.element, &self.h.prep[l]);
                    let f = match self.frozen.then(|| el.frozen_rate_force(&self.h.leaves[l], k_c, d, rate)).flatten() {
                        Some(f) => {
                            if !Element::frozen_rate_holds(k_c, d, rate) {
                                self.mark_left(l);
                            }
                            f
                        }
                        None => el.rate_force(d, rate),
                    };
                    self.rate_state(l, q, d, rate, f);
                    f
                } else if let Some(f) = self.frozen_trial(l, d, rate) {
                    f
                } else {
                    let st = &mut self.out.leaves[l];
                    leaf.element.trial_prepared(&self.h.leaves[l], &self.h.prep[l], d, rate, self.with_work, st);
                    st.f
                }
            }
            Node::Parallel(children) => {
                let mut f = 0.0;
                for &c in children.iter() {
                    f += self.force(c, d, rate)?;
                }
                f
            }
            Node::Series { statics, rates, kinematic } => {
                if let Some(k) = kinematic {
                    self.force(*k, d, rate)?
                } else if let Some(f) = if self.states && !self.frozen { self.chain_states(n, statics, d, rate)? } else { None } {
                    f
                } else if let Some(f) = self.chain_force(n, statics, d)? {
                    f
                } else {
                    let offset: f64 = rates.iter().map(|&(_, j)| self.s[j]).sum();
                    // the members' (deflection, compliance); a small stack buffer keeps the
                    // step loop free of allocation for usual assemblies
                    let mut stack = [(0.0, 0.0); 16];
                    let mut heap = Vec::new();
                    let dc: &mut [(f64, f64)] = if statics.len() <= stack.len() {
                        &mut stack[..statics.len()]
                    } else {
                        heap.resize(statics.len(), (0.0, 0.0));
                        &mut heap
                    };
                    let mut softened = None;
                    let (f, bracket, dc_at_f) = match self.plateau_force(statics, d - offset, dc)? {
                        Some(f) => (f, (f, f), true),
                        None => match if self.m.node_softens[n] { self.softening_force(n, statics, d - offset, dc)? } else { None } {
                            Some((f, sf)) => {
                                softened = Some(sf);
                                (f, (f, f), true)
                            }
                            None => self.series_force(n, statics, d - offset, dc)?,
                        },
                    };
                    let mut rate_static = rate;
                    for &(child, j) in rates.iter() {
                        let v = self.rate_for_force(child, self.s[j], f)?;
                        self.ds[j] = v;
                        rate_static -= v;
                        match &self.m.nodes[child] {
                            // a single element carries the chain's force: at the rate its law
                            // (frozen or not) gives for it, and where an end stop holds it at
                            // rest, the stop does (its law at rest would give its static force;
                            // a frozen law's ordinary one at the same rate differs outside the
                            // regime, and the work rate would kink)
                            &Node::Leaf(l) if let Some(q) = self.m.leaves[l].work_index => {
                                self.rate_state(l, q, self.s[j], v, f);
                                self.out.node_force[child] = f;
                            }
                            _ => {
                                self.force(child, self.s[j], v)?;
                            }
                        }
                    }
                    match softened {
                        Some(sf) if self.states => self.softened_states(statics, &sf, f, rate_static, dc)?,
                        _ => {
                            if self.states || !self.frozen_left(statics, f, dc, dc_at_f)? {
                                self.distribute(statics, f, bracket, d - offset, rate_static, dc, dc_at_f)?;
                            }
                        }
                    }
                    f
                }
            }
        };
        if !f.is_finite() {
            return Err(SimError::NonFinite { time_s: self.t, location: format!("interface '{}'", self.m.interfaces[self.iface].name) });
        }
        self.out.node_force[n] = f;
        Ok(f)
    }

    /// [`Eval::deflection`] with the usual case, a single element, inline (no `Result` to
    /// pass back through memory in the innermost loop of the series solve).
    #[inline(always)]
    fn deflection_fast(&mut self, n: usize, f: f64) -> Result<(f64, f64)> {
        if let Node::Leaf(l) = &self.m.nodes[n] {
            let l = *l;
            if let Some(r) = self.frozen_inverse(l, f) {
                return Ok(r);
            }
            return Ok(self.m.leaves[l].element.deflection_prepared(&self.h.leaves[l], &self.h.prep[l], f));
        }
        self.deflection(n, f)
    }

    /// Generalised inverse of a static node: deflection at force f and its compliance.
    fn deflection(&mut self, n: usize, f: f64) -> Result<(f64, f64)> {
        match &self.m.nodes[n] {
            Node::Leaf(l) => Ok(self.frozen_inverse(*l, f).unwrap_or_else(|| self.m.leaves[*l].element.deflection_prepared(&self.h.leaves[*l], &self.h.prep[*l], f))),
            Node::Series { statics, .. } => {
                let (mut d, mut c) = (0.0, 0.0);
                for &k in statics.iter() {
                    let (dk, ck) = self.deflection(k, f)?;
                    d += dk;
                    c += ck;
                }
                Ok((d, c))
            }
            Node::Parallel(_) => {
                // (its members' states, and marks, are written where the series puts it)
                let marking = std::mem::replace(&mut self.marking, false);
                let solved = self.parallel_deflection(n, f);
                self.marking = marking;
                solved
            }
        }
    }

    /// [`Eval::deflection`] of a parallel group (rare: one inside a series): the first
    /// deflection at which its forward law reaches `f`, and the compliance there.
    ///
    /// The law may jump down where a member's law does (a bolt that breaks, a tube that
    /// triggers above its plateau: [`Eval::next_drop`]). Between two such drops it rises, and
    /// `f` is sought on the first piece whose top reaches it: past a peak the deflection jumps,
    /// as a single bolt's does (to `BIG` where the law never reaches `f`).
    ///
    /// Where a member of the group falls ahead, the group's law rises to that member's yield and
    /// may fall beyond, and a force below the yield would then have a second solution beyond
    /// it: the law is continued from the yield along a rising line, the group's slope just
    /// below it (a chain that reaches the yield is solved by [`Eval::softening_force`]).
    fn parallel_deflection(&mut self, n: usize, f: f64) -> Result<(f64, f64)> {
        let rising_until = match self.falls_ahead(n)? {
            Some(FallingYield { force: f_y, deflection: x_y, .. }) => {
                // (a step back clear of the band in which a collapsing car body stays on its
                // curve; any rising line serves, should the law still fall there)
                let eps = 1e-6 * x_y.abs().max(1e-3);
                let k = (f_y - self.member_law(n, x_y - eps)?.0) / eps;
                Some((x_y, f_y, if k > 0.0 { k } else { k.abs().max(1.0) }))
            }
            None => None,
        };
        let law = |ev: &mut Self, x: f64| match rising_until {
            Some((x_y, f_y, k)) if x > x_y => Ok(f_y + k * (x - x_y)),
            _ => ev.force(n, x, 0.0),
        };
        // the piece (lo, top] between two drops on which the law first reaches f, with the
        // law just past lo and at top
        let mut lo: Option<(f64, f64)> = None;
        let mut peak;
        loop {
            let above = lo.map_or(f64::NEG_INFINITY, |(x, _)| x);
            let top = self.next_drop(n, above).filter(|&x| rising_until.is_none_or(|(x_y, ..)| x < x_y));
            peak = match top {
                Some(x) => Some((x, law(self, x)?)),
                None => None,
            };
            match peak {
                Some((x, f_top)) if f > f_top => lo = Some((x, law(self, x.next_up())?)),
                _ => break,
            }
        }
        // outside the piece, rising lines on from its ends guide the solve (any slope: the
        // solution lies inside)
        let piece = |ev: &mut Self, x: f64| match (lo, peak) {
            (Some((x_lo, f_lo)), _) if x <= x_lo => Ok(f_lo + (x - x_lo) * 1e9),
            (_, Some((x_top, f_top))) if x > x_top => Ok(f_top + (x - x_top) * 1e9),
            _ => law(ev, x),
        };
        let r = solve_increasing(
            |x| match piece(self, x) {
                Ok(g) => (g - f, f64::NAN),
                Err(_) => (f64::NAN, f64::NAN),
            },
            lo.map_or(0.0, |(x, _)| x),
            1e-3,
            1e-9 * f.abs().max(1e3),
            1e-13,
            None,
        );
        if !r.converged {
            // the law may never reach f: bolts broken without an end stop, or a tension
            // that broken bolts do not take (as a single bolt's inverse law, ±BIG)
            return match (piece(self, r.x)? - f).partial_cmp(&0.0) {
                Some(std::cmp::Ordering::Less) => Ok((BIG, f64::INFINITY)),
                Some(std::cmp::Ordering::Greater) => Ok((-BIG, f64::INFINITY)),
                _ => Err(self.fail()),
            };
        }
        // (the slope on the piece, however narrow: behind the solution where its top lies ahead)
        let width = match (lo, peak) {
            (Some((x_lo, _)), Some((x_top, _))) => x_top - x_lo,
            _ => f64::INFINITY,
        };
        let eps = 1e-9_f64.min(0.25 * width);
        let eps = if peak.is_some_and(|(x_top, _)| r.x + eps > x_top) { -eps } else { eps };
        let k = (piece(self, r.x + eps)? - piece(self, r.x)?) / eps;
        Ok((r.x, if k > 0.0 { 1.0 / k } else { f64::INFINITY }))
    }

    /// The smallest deflection above `above` at which the law of a member of parallel group
    /// `n` drops ([`Element::drops_at`]: its members that are single elements; in a stage, an
    /// element with a frozen law continues it instead).
    fn next_drop(&self, n: usize, above: f64) -> Option<f64> {
        let Node::Parallel(children) = &self.m.nodes[n] else { return None };
        let mut next: Option<f64> = None;
        for &c in children.iter() {
            if let Node::Leaf(l) = self.m.nodes[c] {
                if self.frozen && Element::can_freeze(&self.h.prep[l]) {
                    continue;
                }
                if let Some(x) = self.m.leaves[l].element.drops_at(&self.h.leaves[l], &self.h.prep[l]) {
                    if x > above && next.is_none_or(|y| x < y) {
                        next = Some(x);
                    }
                }
            }
        }
        next
    }

    /// The common force of the static members of a series whose total deflection is `target`,
    /// the final bracket of the solve, and whether `dc` holds the members' (deflection,
    /// compliance) at that force (it does unless the solve ended on the other side of a jump).
    fn series_force(&mut self, n: usize, statics: &[usize], target: f64, dc: &mut [(f64, f64)]) -> Result<(f64, (f64, f64), bool)> {
        let (x0, scale, tol_r, tol_x) = self.series_start(n, target);
        // at a jump, start on the committed bracket
        let memo = self.h.series[n];
        let bracket = (memo.lo < memo.hi).then_some((memo.lo, memo.hi));
        let mut err = None;
        let mut dc_at = f64::NAN;
        let root = solve_increasing(
            |f| {
                let (mut d, mut c) = (0.0, 0.0);
                for (i, &k) in statics.iter().enumerate() {
                    match self.deflection_fast(k, f) {
                        Ok((dk, ck)) => {
                            dc[i] = (dk, ck);
                            d += dk;
                            c += ck;
                        }
                        Err(e) => {
                            err = Some(e);
                            return (0.0, 0.0);
                        }
                    }
                }
                dc_at = f;
                (d - target, c)
            },
            x0,
            scale,
            tol_r,
            tol_x,
            bracket,
        );
        if let Some(e) = err {
            return Err(e);
        }
        if !root.converged {
            return Err(self.fail());
        }
        self.out.series[n] = SeriesMemo { target, slope: root.slope, lo: root.lo, hi: root.hi };
        Ok((root.x, (root.lo, root.hi), dc_at.to_bits() == root.x.to_bits()))
    }

    /// In a stage, a series one of whose members is a tube held on a flat piece of its plateau
    /// by its frozen law ([`Prepared::plateau`]): the force is the plateau's, the others'
    /// deflections are those of their (frozen) laws at it, and the tube takes what remains of
    /// `target`. Fills `dc` at that force and returns it; None (nothing done) for any other
    /// series, or outside a stage.
    fn plateau_force(&mut self, statics: &[usize], target: f64, dc: &mut [(f64, f64)]) -> Result<Option<f64>> {
        if !self.frozen {
            return Ok(None);
        }
        // the weakest, should two hold (the other then stays below its plateau)
        let held = statics.iter().enumerate().filter_map(|(i, &k)| match self.m.nodes[k] {
            Node::Leaf(l) => self.h.prep[l].plateau().map(|f| (i, f)),
            _ => None,
        });
        let Some((i, f)) = held.min_by(|a, b| a.1.total_cmp(&b.1)) else { return Ok(None) };
        let mut others = 0.0;
        for (j, &k) in statics.iter().enumerate() {
            if j != i {
                dc[j] = self.deflection_fast(k, f)?;
                others += dc[j].0;
            }
        }
        dc[i] = (target - others, f64::INFINITY);
        Ok(Some(f))
    }

    /// A series one of whose members flows on a falling stretch of its law
    /// ([`Element::falls_ahead`]: a tube's falling plateau, a car body past its collapse peak)
    /// once the chain's force reaches the member's yield: its inverse law has no single branch
    /// there, so the chain is solved for that member's deflection, the others taking its force.
    /// The first solution beyond its yield is the chain's (where the chain snaps, past a
    /// local maximum of its deflection, the member that falls takes the jump: the commit gives
    /// it what the chain released). Fills `dc` at the force and returns it; None (nothing
    /// done) where no member falls ahead, or the target is reached at or below its yield (the
    /// ordinary solve then holds: every inverse law is single there). In a stage, a member
    /// that has a frozen law continues it instead (it is marked where it leaves its range).
    fn softening_force(&mut self, n: usize, statics: &[usize], target: f64, dc: &mut [(f64, f64)]) -> Result<Option<(f64, Softened)>> {
        let (m, h) = (self.m, self.h);
        // the member whose law falls first along the chain's loading path
        let Some((i, FallingYield { leaf: l, force: yield_force, deflection: x_yield, knots })) = self.first_to_fall(statics)? else { return Ok(None) };
        let mut at_yield = 0.0;
        for (j, &k) in statics.iter().enumerate() {
            dc[j] = if j == i { (x_yield, f64::NAN) } else { self.deflection_fast(k, yield_force)? };
            at_yield += dc[j].0;
        }
        let tol_r = 1e-13 + 1e-12 * target.abs();
        if target <= at_yield + tol_r {
            return Ok(None);
        }
        // the chain's force rose to the yield, then falls: the others' laws go on from their
        // states at the yield, not from those committed below it (a rubber then unloads from
        // the yield on its neutral line instead of sliding back down its loading curve). In a
        // stage they keep their frozen laws (the end of the step sees their turn: a switch)
        let leaves: Vec<Option<(LeafState, Prepared)>> = statics
            .iter()
            .enumerate()
            .map(|(j, &k)| match m.nodes[k] {
                Node::Leaf(lj) if j != i && !self.frozen => {
                    let el = &m.leaves[lj].element;
                    let at = el.trial_with(&h.leaves[lj], dc[j].0, 0.0, true);
                    Some((at, el.prepare(&at)))
                }
                _ => None,
            })
            .collect();
        // (a group's elements share its deflection: a tube in it that flowed up to the yield
        // unloads from there, not back down its flow law from the state committed below it)
        let is_group = |j: usize| j != i && matches!(m.nodes[statics[j]], Node::Parallel(_));
        let groups = (!self.frozen && (0..statics.len()).any(is_group)).then(|| {
            let mut at_yield = Box::new(h.clone());
            for j in (0..statics.len()).filter(|&j| is_group(j)) {
                let Node::Parallel(children) = &m.nodes[statics[j]] else { continue };
                for &c in children.iter() {
                    if let Node::Leaf(l) = m.nodes[c] {
                        let at = m.leaves[l].element.trial_with(&h.leaves[l], dc[j].0, 0.0, true);
                        at_yield.prep[l] = prepare(m, l, &at, h.kink_min_change, h.frozen_slack);
                        at_yield.leaves[l] = at;
                    }
                }
            }
            at_yield
        });
        let bases = Bases { leaves, groups };
        // march from the yield to the first deflection of the member at which the chain's
        // reaches the target: Newton steps from below where the chain's deflection rises (on a
        // concave stretch they stay below the root; past a convex one they bracket it), up to
        // the next knot of the member's law at most; where it falls, on to the next knot. A
        // fall on the way (the chain's deflection has a local maximum, also between knots,
        // where another member's compliance changes) is a snap
        let mut lo = x_yield;
        // (the slope there is positive: the member's elastic line, or the falling law of a
        // chain that is stable there)
        let (mut r_lo, mut slope_lo, _, df_yield) = self.softening_residual(statics, &bases, i, lo, target)?;
        let slope_yield = slope_lo;
        let mut snaps = false;
        let mut found = None;
        for _ in 0..400 {
            let knot = knots.iter().copied().find(|&k| k > lo * (1.0 + 1e-14) + 1e-15).unwrap_or(f64::INFINITY);
            let x = if slope_lo > 0.0 {
                (lo - r_lo / slope_lo).min(knot)
            } else {
                snaps = true;
                // (beyond the last knot the member's law no longer falls, nor the chain's deflection)
                if knot.is_finite() { knot } else { lo - r_lo }
            };
            let (r, slope, _, _) = self.softening_residual(statics, &bases, i, x, target)?;
            if r >= -tol_r {
                found = Some((x, r));
                break;
            }
            snaps |= r < r_lo - tol_r;
            (lo, r_lo, slope_lo) = (x, r, slope);
        }
        let Some((hi, r_hi)) = found else { return Err(self.fail()) };
        let (x, f, df) = if self.frozen && snaps && slope_yield > 0.0 {
            // in a stage, where the chain would snap, it goes on along its branch, straight
            // from the yield (as a frozen law goes on beyond its range), and the member is
            // marked: the stages of the step taken again up to the snap must not see the force
            // after it (their last one lies just past it), only the step's end does
            self.mark_left(l);
            let x = x_yield + (target - at_yield) / slope_yield;
            (x, yield_force + df_yield * (x - x_yield), df_yield)
        } else {
            let x = if r_hi <= tol_r { hi } else { self.softening_root(statics, &bases, i, target, (lo, hi), tol_r)? };
            let (_, _, f, df) = self.softening_residual(statics, &bases, i, x, target)?;
            (x, f, df)
        };
        if self.frozen {
            // in a stage, an element past the end of its piece of law is marked (the member, or
            // one in its group), as the group's members whose frozen laws have left their range
            // at the solution (the solve's trial points are not)
            let members = match &m.nodes[statics[i]] {
                Node::Parallel(children) => children.as_slice(),
                _ => std::slice::from_ref(&statics[i]),
            };
            for &c in members {
                if let Node::Leaf(l) = m.nodes[c] {
                    if !m.leaves[l].element.falling_piece_holds(&h.leaves[l], &h.prep[l], x) {
                        self.mark_left(l);
                    }
                }
            }
            if !matches!(m.nodes[statics[i]], Node::Leaf(_)) {
                self.force(statics[i], x, 0.0)?;
            }
        }
        let mut csum = 0.0;
        for (j, &k) in statics.iter().enumerate() {
            if j != i {
                dc[j] = self.other_deflection(k, &bases, j, f)?;
                csum += dc[j].1;
            }
        }
        dc[i] = (x, 1.0 / df);
        csum += 1.0 / df;
        self.out.series[n] = SeriesMemo { target, slope: csum, lo: f, hi: f };
        if snaps {
            self.out.jump[self.iface] = Some(l);
        }
        Ok(Some((f, Softened { member: i, bases, compliance: csum, flat: df == 0.0 })))
    }

    /// The trial states of a series solved by [`Eval::softening_force`] at force `f` (`dc`:
    /// the members' deflections and compliances), instead of [`Eval::distribute`]: the others
    /// from their states at the yield. The rate is shared in proportion to the compliances
    /// (all of it to the member on a flat piece of its law).
    fn softened_states(&mut self, statics: &[usize], sf: &Softened, f: f64, rate: f64, dc: &[(f64, f64)]) -> Result<()> {
        for (j, &k) in statics.iter().enumerate() {
            let (d, c) = dc[j];
            let share = if sf.flat { (j == sf.member) as u8 as f64 } else { c / sf.compliance };
            match (&sf.bases.leaves[j], &self.m.nodes[k], &sf.bases.groups) {
                (Some((at, prep)), &Node::Leaf(l), _) => {
                    self.m.leaves[l].element.trial_prepared(at, prep, d, rate * share, self.with_work, &mut self.out.leaves[l]);
                    self.out.node_force[k] = f;
                }
                (_, Node::Parallel(_), Some(at_yield)) => {
                    self.with_history(at_yield, |e| e.force(k, d, rate * share))?;
                }
                _ => {
                    self.force_fast(k, d, rate * share)?;
                }
            }
        }
        Ok(())
    }

    /// Deflection and compliance of static member `k` of a series at force `f`: from its
    /// state at a yield of the chain where `bases` hold it ([`Eval::softening_force`]).
    fn other_deflection(&mut self, k: usize, bases: &Bases, j: usize, f: f64) -> Result<(f64, f64)> {
        match (&bases.leaves[j], &self.m.nodes[k], &bases.groups) {
            (Some((at, prep)), &Node::Leaf(l), _) => Ok(self.m.leaves[l].element.deflection_prepared(at, prep, f)),
            (_, Node::Parallel(_), Some(at_yield)) => self.with_history(at_yield, |e| e.deflection(k, f)),
            _ => self.deflection_fast(k, f),
        }
    }

    /// `f` of an evaluation on history `h` instead of the committed one (the members of a
    /// group from their states at a chain's yield, [`Bases`]).
    fn with_history<R>(&mut self, h: &History, f: impl FnOnce(&mut Eval<'_>) -> R) -> R {
        let mut e = Eval {
            m: self.m,
            h,
            s: self.s,
            ds: &mut *self.ds,
            dw: &mut *self.dw,
            out: &mut *self.out,
            t: self.t,
            iface: self.iface,
            with_work: self.with_work,
            states: self.states,
            frozen: self.frozen,
            marking: self.marking,
        };
        f(&mut e)
    }

    /// For [`Eval::softening_force`]: static member `k` of a series (an element, or a parallel
    /// group) whose law falls ahead once the chain's force reaches its yield, the force at
    /// which the fall starts ([`Element::falls_ahead`]; an element may first flow on a rising
    /// stretch): the element that falls (in a group, the first to reach that point; in a
    /// series inside it, the one whose fall starts at the lowest force), the member's force
    /// and deflection there, and the knots of that element's law where they are the member's
    /// (an element, or one of a group of elements; else none). None where none falls ahead;
    /// in a stage, an element with a frozen law continues it instead.
    fn falls_ahead(&mut self, k: usize) -> Result<Option<FallingYield<'a>>> {
        let (m, h) = (self.m, self.h);
        Ok(match &m.nodes[k] {
            &Node::Leaf(l) => {
                if self.frozen && Element::can_freeze(&h.prep[l]) {
                    return Ok(None);
                }
                m.leaves[l].element.falls_ahead(&h.leaves[l], &h.prep[l]).map(|(force, deflection, knots)| FallingYield { leaf: l, force, deflection, knots })
            }
            Node::Parallel(children) => {
                // the first to yield (the members share the group's deflection)
                let mut first: Option<FallingYield> = None;
                for &c in children {
                    if let Some(y) = self.falls_ahead(c)? {
                        if first.is_none_or(|f| y.deflection < f.deflection) {
                            first = Some(y);
                        }
                    }
                }
                match first {
                    // (a member whose law drops before it, a bolt that breaks, comes first: the
                    // group's law is its rising envelope up to there, `parallel_deflection`)
                    Some(y) if self.next_drop(k, f64::NEG_INFINITY).is_none_or(|x| x >= y.deflection) => {
                        Some(FallingYield { force: self.member_law(k, y.deflection)?.0, ..y })
                    }
                    _ => None,
                }
            }
            Node::Series { statics, rates, kinematic } if rates.is_empty() && kinematic.is_none() => {
                // the others' deflections at its force
                match self.first_to_fall(statics)? {
                    Some((i, y)) => {
                        let mut d = y.deflection;
                        for (j, &c) in statics.iter().enumerate() {
                            if j != i {
                                d += self.deflection(c, y.force)?.0;
                            }
                        }
                        Some(FallingYield { deflection: d, knots: &[], ..y })
                    }
                    None => None,
                }
            }
            Node::Series { .. } => None,
        })
    }

    /// The static member of a series whose law falls first along the chain's loading path
    /// ([`Eval::falls_ahead`]): where two fall ahead, the one whose fall starts at the lower
    /// force (the other's law rises up to there); its index among `statics`.
    fn first_to_fall(&mut self, statics: &[usize]) -> Result<Option<(usize, FallingYield<'a>)>> {
        let mut first: Option<(usize, FallingYield)> = None;
        for (i, &k) in statics.iter().enumerate() {
            if let Some(y) = self.falls_ahead(k)? {
                if first.is_none_or(|(_, f)| y.force < f.force) {
                    first = Some((i, y));
                }
            }
        }
        Ok(first)
    }

    /// For [`Eval::softening_force`]: the force of static member `k` of a series (an element,
    /// or a parallel group) at deflection `x` on its law from its committed state (in a stage,
    /// an element's frozen law where it has one, unmarked), and the law's slope there (ahead
    /// of it, at a kink).
    fn member_law(&mut self, k: usize, x: f64) -> Result<(f64, f64)> {
        match &self.m.nodes[k] {
            &Node::Leaf(l) => {
                let (el, c, k_c) = (&self.m.leaves[l].element, &self.h.leaves[l], &self.h.prep[l]);
                let eps = 1e-9 * x.abs().max(1e-3);
                if let Some(f) = self.frozen.then(|| el.frozen_force(c, k_c, x)).flatten() {
                    let ahead = el.frozen_force(c, k_c, x + eps).unwrap_or(f);
                    return Ok((f, (ahead - f) / eps));
                }
                if let Some(law) = self.frozen.then(|| el.falling_piece_law(c, k_c, x)).flatten() {
                    return Ok(law);
                }
                let mut s = *c;
                el.trial_prepared(c, k_c, x, 0.0, false, &mut s);
                let df = if el.can_fall() {
                    el.law_slope(&s)
                } else {
                    // (the laws that do not fall, in a group: a forward difference)
                    let mut ahead = *c;
                    el.trial_prepared(c, k_c, x + eps, 0.0, false, &mut ahead);
                    (ahead.f - s.f) / eps
                };
                Ok((s.f, df))
            }
            Node::Parallel(children) => {
                let (mut f, mut df) = (0.0, 0.0);
                for &c in children.iter() {
                    let (fc, dfc) = self.member_law(c, x)?;
                    f += fc;
                    df += dfc;
                }
                Ok((f, df))
            }
            Node::Series { .. } => {
                // a series in a group: its own solve, and a forward difference (trial points:
                // neither marks nor snaps are theirs)
                let (marking, jump) = (std::mem::replace(&mut self.marking, false), self.out.jump[self.iface]);
                let eps = 1e-9 * x.abs().max(1e-3);
                let solved = self.force(k, x, 0.0).and_then(|f| Ok((f, (self.force(k, x + eps, 0.0)? - f) / eps)));
                (self.marking, self.out.jump[self.iface]) = (marking, jump);
                solved
            }
        }
    }

    /// For [`Eval::softening_force`]: the deflection of member `i` in `bracket` at which the
    /// chain's deflection is `target`.
    fn softening_root(&mut self, statics: &[usize], bases: &Bases, i: usize, target: f64, bracket: (f64, f64), tol_r: f64) -> Result<f64> {
        let (lo, hi) = bracket;
        let mut err = None;
        let root = solve_increasing(
            |x| match self.softening_residual(statics, bases, i, x, target) {
                Ok((r, slope, _, _)) => (r, slope),
                Err(e) => {
                    err = Some(e);
                    (0.0, 0.0)
                }
            },
            lo,
            hi - lo,
            tol_r,
            1e-15 + 1e-13 * hi.abs(),
            Some((lo, hi)),
        );
        if let Some(e) = err {
            return Err(e);
        }
        if !root.converged {
            return Err(self.fail());
        }
        Ok(root.x)
    }

    /// For [`Eval::softening_force`]: where member `i` of a series is at deflection `x`, the
    /// chain's deflection less `target`, its slope in x, and the member's force and the slope
    /// of its law there.
    fn softening_residual(&mut self, statics: &[usize], bases: &Bases, i: usize, x: f64, target: f64) -> Result<(f64, f64, f64, f64)> {
        let (f, df) = self.member_law(statics[i], x)?;
        let (mut d, mut cc) = (x, 0.0);
        for (j, &k) in statics.iter().enumerate() {
            if j != i {
                let (dk, ck) = self.other_deflection(k, bases, j, f)?;
                d += dk;
                cc += ck;
            }
        }
        Ok((d - target, 1.0 + cc * df, f, df))
    }

    /// Where the series solve of node `n` for total deflection `target` starts, and its
    /// scale and tolerances in residual and force: where the committed solution moves along
    /// its compliance (on a linear stretch of every member one evaluation then solves it).
    fn series_start(&self, n: usize, target: f64) -> (f64, f64, f64, f64) {
        let guess = self.h.node_force[n];
        let memo = self.h.series[n];
        let x0 = if memo.slope > 0.0 && memo.slope.is_finite() { guess + (target - memo.target) / memo.slope } else { guess };
        (x0, 1e3_f64.max(0.01 * guess.abs()), 1e-13 + 1e-12 * target.abs(), 1e-9 * guess.abs().max(1e3))
    }

    /// [`Eval::series_force`] through the node's [`FrozenChain`] in a stage (no trial states):
    /// the common force at total deflection `target`. On the frozen laws, marking the members
    /// whose frozen law has left its range there (as [`Eval::frozen_left`]); on the ordinary
    /// laws, with the curved member's own law, where every straight member is still on its
    /// line there (else None: the long way, as where the node is no chain).
    fn chain_force(&mut self, n: usize, statics: &[usize], target: f64) -> Result<Option<f64>> {
        // (with trial states: Eval::chain_states)
        let Some(ch) = self.h.chains.get(n).copied().flatten().filter(|_| !self.states) else { return Ok(None) };
        self.chain_solve(n, statics, &ch, target)
    }

    /// The common force of chain `ch` (node `n`) at total deflection `target`, as
    /// [`Eval::chain_force`]. (Inlined: it is the stages' usual way, called once per
    /// interface.)
    #[inline(always)]
    fn chain_solve(&mut self, n: usize, statics: &[usize], ch: &FrozenChain, target: f64) -> Result<Option<f64>> {
        let f = match ch.curved {
            None => (target - ch.p) / ch.c,
            Some(l) => {
                let (el, c, k_c) = (&self.m.leaves[l].element, &self.h.leaves[l], &self.h.prep[l]);
                let frozen = self.frozen;
                // the frozen law is piecewise linear: solved directly
                let f = match frozen.then(|| el.frozen_series_force(c, k_c, ch.p, ch.c, target)).flatten() {
                    Some(f) => f,
                    None => {
                        let (x0, scale, tol_r, tol_x) = self.series_start(n, target);
                        // no jump to start on a bracket of: a frozen law has none, nor has a
                        // rubber's ordinary law (the curved member is a rubber: the others'
                        // frozen laws are lines)
                        let root = solve_increasing(
                            |f| match if frozen { el.frozen_deflection(c, k_c, f) } else { Some(el.deflection_prepared(c, k_c, f)) } {
                                Some((d, dc)) => (d + ch.p + ch.c * f - target, dc + ch.c),
                                None => (f64::NAN, f64::NAN),
                            },
                            x0,
                            scale,
                            tol_r,
                            tol_x,
                            None,
                        );
                        if !root.converged {
                            return Err(self.fail());
                        }
                        root.x
                    }
                };
                if frozen && !el.frozen_holds(k_c, target - ch.p - ch.c * f) {
                    self.mark_left(l);
                }
                f
            }
        };
        if !self.frozen {
            // every line within its range, less the slack that widens it
            return Ok((ch.f_min + ch.slack_force <= f && f <= ch.f_max - ch.slack_force).then_some(f));
        }
        if f > ch.f_max || f < ch.f_min {
            for &k in statics {
                let Node::Leaf(l) = self.m.nodes[k] else { continue };
                if self.h.prep[l].frozen_line().is_some_and(|(_, _, f_min, f_max)| f > f_max || f < f_min) {
                    self.mark_left(l);
                }
            }
        }
        Ok(Some(f))
    }

    /// Where trial states are wanted on the ordinary laws (the end of a step, a probe, an
    /// output sample), a series node that is a [`FrozenChain`] of its committed laws whose
    /// straight members are all still on their lines at the chain's force: that force, with
    /// the members' states written without the long way's solve. A straight member that is no
    /// rubber gets its state from its line: deflection, force, its plastic set, the work
    /// exactly (the trapezoid along the line), the rest its committed state (the line is its
    /// committed regime, as [`Element::trial_prepared`] would find); a rubber, on its curve or
    /// on a line, takes its own law at its deflection (its state also holds its direction
    /// and the anchor of its neutral line). The rate is shared in proportion to the
    /// compliances. None where the long way must be taken (also where a rubber's law jumps at
    /// the force).
    fn chain_states(&mut self, n: usize, statics: &[usize], target: f64, rate: f64) -> Result<Option<f64>> {
        let Some(ch) = self.h.chains.get(n).copied().flatten() else { return Ok(None) };
        let Some(f) = self.chain_solve(n, statics, &ch, target)? else { return Ok(None) };
        // the inverse law of the curved member at f: its deflection and compliance
        let curved = ch.curved.map(|l| (l, self.m.leaves[l].element.deflection_prepared(&self.h.leaves[l], &self.h.prep[l], f)));
        let c_curved = curved.map_or(0.0, |(_, (_, c))| c);
        // where a rubber's law jumps at f (a flat stretch of a curve: the solve ends on a
        // bracket around it), its inverse law's deflection is off its line, or for the curved
        // member the deflections do not add up to the target: the long way gives the rest to
        // the member that jumps (as Eval::distribute; it writes every member's state again)
        let off = |d: f64, on_its_line: f64| (on_its_line - d).abs() > 1e-12 + 1e-12 * target.abs();
        if let Some((_, (d, _))) = curved {
            if off(d, target - ch.p - ch.c * f) {
                return Ok(None);
            }
        }
        // (a flat stretch of the curve takes all of the rate)
        let share = |c: f64| if c_curved.is_infinite() { c.is_infinite() as u8 as f64 } else { c / (ch.c + c_curved) };
        for &k in statics {
            let Node::Leaf(l) = self.m.nodes[k] else { unreachable!("a chain's members are elements") };
            self.out.node_force[k] = f;
            let (el, c, k_c) = (&self.m.leaves[l].element, &self.h.leaves[l], &self.h.prep[l]);
            let line = k_c.frozen_line();
            match line {
                // a straight member that is no rubber: its line
                Some((p, stiffness, _, _)) if !matches!(el, Element::Rubber(_)) => {
                    let d = p + f / stiffness;
                    let work = c.work + 0.5 * (c.f + f) * (d - c.d);
                    self.out.leaves[l] = LeafState { d, f, rate: rate * share(1.0 / stiffness), p, max_d: c.max_d.max(d), work, dir: 0, ..*c };
                }
                // a rubber: its own law at its inverse law's deflection, as the long way puts it
                _ => {
                    let (d, compliance) = match curved {
                        Some((lc, dc)) if lc == l => dc,
                        _ => el.deflection_prepared(c, k_c, f),
                    };
                    if line.is_some_and(|(p, stiffness, _, _)| off(d, p + f / stiffness)) {
                        return Ok(None);
                    }
                    el.trial_prepared(c, k_c, d, rate * share(compliance), self.with_work, &mut self.out.leaves[l]);
                }
            }
        }
        // where the next solve from this state starts (no jump: no bracket)
        self.out.series[n] = SeriesMemo { target, slope: ch.c + c_curved, lo: f, hi: f };
        Ok(Some(f))
    }

    /// Instead of [`Eval::distribute`] where no trial states are wanted: mark the frozen
    /// members whose deflection at the solved force `f` left the range of their frozen law
    /// (`dc`: the members' deflections, at f when `dc_at_f`). A frozen law has no jump, so
    /// what a jump leaves over goes to another member and does not matter here. False (nothing
    /// done) for a member that is no single element: its states take the long way.
    fn frozen_left(&mut self, statics: &[usize], f: f64, dc: &[(f64, f64)], dc_at_f: bool) -> Result<bool> {
        for (i, &k) in statics.iter().enumerate() {
            let Node::Leaf(l) = &self.m.nodes[k] else { return Ok(false) };
            let l = *l;
            if self.frozen && Element::can_freeze(&self.h.prep[l]) {
                let d = if dc_at_f { dc[i].0 } else { self.deflection_fast(k, f)?.0 };
                if !self.m.leaves[l].element.frozen_holds(&self.h.prep[l], d) {
                    self.mark_left(l);
                }
            }
        }
        Ok(true)
    }

    /// Split deflection and rate among the static members of a series at force f: each gets its
    /// inverse-law deflection; what remains at a jump goes to the member that jumps. The rate
    /// is shared in proportion to the compliances (all of it to a member on a plateau).
    /// `dc`: the members' (deflection, compliance), already at f when `dc_at_f`.
    #[allow(clippy::too_many_arguments)]
    fn distribute(&mut self, statics: &[usize], f: f64, bracket: (f64, f64), target: f64, rate: f64, dc: &mut [(f64, f64)], dc_at_f: bool) -> Result<()> {
        if !dc_at_f {
            for (i, &k) in statics.iter().enumerate() {
                dc[i] = self.deflection_fast(k, f)?;
            }
        }
        let (mut sum, mut csum, mut n_inf) = (0.0, 0.0, 0usize);
        for &(d, c) in dc.iter() {
            sum += d;
            csum += c;
            n_inf += c.is_infinite() as usize;
        }
        let rem = target - sum;
        if rem.abs() > 1e-12 + 1e-12 * target.abs() {
            let j = self.jump_member(statics, f, bracket)?;
            dc[j].0 += rem;
            self.out.jump[self.iface] = Some(self.m.first_leaf(statics[j]));
        }
        for (&k, &(d, c)) in statics.iter().zip(dc.iter()) {
            let share = if n_inf > 0 {
                if c.is_infinite() {
                    1.0 / n_inf as f64
                } else {
                    0.0
                }
            } else if csum > 0.0 {
                c / csum
            } else {
                1.0 / statics.len() as f64
            };
            self.force_fast(k, d, rate * share)?;
        }
        Ok(())
    }

    /// The member whose deflection jumps at force f: the largest change of deflection across
    /// the final bracket of the force solve (widened a little, so that it always straddles
    /// the jump, however the solve converged).
    fn jump_member(&mut self, statics: &[usize], f: f64, bracket: (f64, f64)) -> Result<usize> {
        let pad = 1e-7 * f.abs().max(1e3);
        let (lo, hi) = (bracket.0.min(f) - pad, bracket.1.max(f) + pad);
        let mut best = (0usize, f64::NEG_INFINITY);
        for (i, &k) in statics.iter().enumerate() {
            let jump = self.deflection(k, hi)?.0 - self.deflection(k, lo)?.0;
            if jump > best.1 {
                best = (i, jump);
            }
        }
        Ok(best.0)
    }

    /// The trial state of rate leaf `l` (work quadrature `q`) at deflection d and rate `rate`
    /// carrying force f, and its work rate.
    #[inline]
    fn rate_state(&mut self, l: usize, q: usize, d: f64, rate: f64, f: f64) {
        let el = &self.m.leaves[l].element;
        let (br, fl) = el.rate_branch(d, rate);
        let c = &self.h.leaves[l];
        self.out.leaves[l] = LeafState { d, f, rate, branch: br, flags: c.flags | fl, max_d: c.max_d.max(d), ..*c };
        self.dw[q] = f * rate;
    }

    /// Deflection rate of a rate member of a series at deflection s carrying force f (on its
    /// frozen law where it has one in a stage, [`crate::element::Element::frozen_velocity`]).
    fn rate_for_force(&mut self, n: usize, s: f64, f: f64) -> Result<f64> {
        if let Node::Leaf(l) = &self.m.nodes[n] {
            let (l, el) = (*l, &self.m.leaves[*l].element);
            if self.frozen {
                if let Some(v) = el.frozen_velocity(&self.h.leaves[l], &self.h.prep[l], s, f) {
                    if !Element::frozen_rate_holds(&self.h.prep[l], s, v) {
                        self.mark_left(l);
                    }
                    return Ok(v);
                }
            }
            let v = el.velocity_for_force(s, f);
            if self.frozen && v != 0.0 && el.rests(&self.h.leaves[l]) {
                // the frozen law of an element committed at rest: it stays at rest. Otherwise
                // the stages of a step in which it starts to stroke would make its stroke a
                // polynomial through the kink, above its end stop before it moves, where it
                // seems to return: a switch at the start of every step that locates the real one.
                if v.abs() > crate::element::REVERSAL_DEADBAND {
                    self.mark_left(l);
                }
                return Ok(0.0);
            }
            return Ok(v);
        }
        // (the node's state is written at the solution, which marks its frozen laws there)
        let marking = std::mem::replace(&mut self.marking, false);
        let r = solve_increasing(
            |v| match self.force(n, s, v) {
                Ok(g) => (g - f, f64::NAN),
                Err(_) => (f64::NAN, f64::NAN),
            },
            0.0,
            0.1,
            1e-9 * f.abs().max(1e3),
            1e-14,
            None,
        );
        self.marking = marking;
        if !r.converged {
            return Err(self.fail());
        }
        Ok(r.x)
    }
}

/// Friction regime, friction force and acceleration of car j under the coupler force `fc` at
/// speed `v`.
#[inline]
fn car_motion(m: &Model, h: &History, j: usize, fc: f64, v: f64) -> (Mode, f64, f64) {
    let car = &m.cars[j];
    let (mode, ff) = if car.friction.is_some() { car_mode(m, h, j, fc, v) } else { (Mode::Free, 0.0) };
    (mode, ff, if mode == Mode::Stuck { 0.0 } else { (fc + ff) / car.mass })
}

/// Friction regime and friction force of car j under the coupler force `fc` at speed `v`.
fn car_mode(m: &Model, h: &History, j: usize, fc: f64, v: f64) -> (Mode, f64) {
    let car = &m.cars[j];
    match (h.modes[j], car.friction) {
        (_, None) => (Mode::Free, 0.0),
        (Mode::Stuck, Some(k)) => {
            let fr = &m.friction[k];
            let limit = fr.static_mu * car.mass * m.gravity;
            if fc.abs() <= limit {
                (Mode::Stuck, -fc)
            } else {
                let dir = if fc > 0.0 { 1 } else { -1 };
                (Mode::Slip(dir), -(dir as f64) * fr.mu.eval(v.abs()).max(0.0) * car.mass * m.gravity)
            }
        }
        (Mode::Slip(dir), Some(k)) => {
            let fr = &m.friction[k];
            let ff = -(dir as f64) * fr.mu.eval(v.abs()).max(0.0) * car.mass * m.gravity;
            // a sign change of v against the sliding direction is the stick event
            let mode = if v * (dir as f64) < 0.0 { Mode::Slip(-dir) } else { Mode::Slip(dir) };
            (mode, ff)
        }
        (Mode::Free, Some(_)) => unreachable!("braked cars start stuck or sliding"),
    }
}

/// The elements and cars whose regime changed over a step, and the interfaces that decide it:
/// while the switch is located only these are evaluated.
#[derive(Debug, Clone, Default)]
pub struct Watch {
    pub ifaces: Vec<usize>,
    pub leaves: Vec<usize>,
    /// (car, the interfaces that push it)
    pub cars: Vec<(usize, Vec<usize>)>,
    /// which knots count as switches (see [`crate::element::Element::regime_differs`])
    pub kinks: Option<f64>,
    /// the elements that have made a free turn in this step ([`Element::free_turn`]): a turn
    /// of theirs is no switch any more
    pub free: Vec<usize>,
}

impl Watch {
    pub fn of(m: &Model, h: &History, end: &Scratch, kinks: Option<f64>) -> Watch {
        Watch::past_free_turns(m, h, end, kinks, Vec::new())
    }

    /// [`Watch::of`], where a turn of the elements in `free` is no switch.
    pub fn past_free_turns(m: &Model, h: &History, end: &Scratch, kinks: Option<f64>, free: Vec<usize>) -> Watch {
        let mut w = Watch { kinks, free, ..Default::default() };
        for l in 0..m.leaves.len() {
            if w.differs(m, l, &end.leaves[l], &h.leaves[l]) {
                w.leaves.push(l);
                w.ifaces.push(m.leaves[l].interface);
            }
        }
        for j in 0..m.cars.len() {
            if end.modes[j] != h.modes[j] {
                let adj: Vec<usize> = (0..m.interfaces.len()).filter(|&i| m.interfaces[i].rear == Some(j) || m.interfaces[i].front == Some(j)).collect();
                w.ifaces.extend(&adj);
                w.cars.push((j, adj));
            }
        }
        w.ifaces.sort_unstable();
        w.ifaces.dedup();
        w
    }

    /// The part of this watch that is in another regime than committed at a probe (`out`
    /// evaluated at y, see [`watch_changed`]).
    fn switched_at(&self, m: &Model, lay: &Layout, h: &History, y: &[f64], out: &Scratch) -> Watch {
        let mut w = Watch { kinks: self.kinks, free: self.free.clone(), ..Default::default() };
        for &l in &self.leaves {
            if self.differs(m, l, &out.leaves[l], &h.leaves[l]) {
                w.leaves.push(l);
                w.ifaces.push(m.leaves[l].interface);
            }
        }
        for (j, adj) in &self.cars {
            if car_mode(m, h, *j, pushing_force(m, *j, adj, out), y[lay.v + j]).0 != h.modes[*j] {
                w.ifaces.extend(adj);
                w.cars.push((*j, adj.clone()));
            }
        }
        w.ifaces.sort_unstable();
        w.ifaces.dedup();
        w
    }

    /// Is element `l` in another regime in trial state `a` than in committed state `b`?
    #[inline]
    pub fn differs(&self, m: &Model, l: usize, a: &LeafState, b: &LeafState) -> bool {
        m.leaves[l].element.regime_differs_with(a, b, self.kinks, !self.free.contains(&l))
    }

    /// Has nothing switched?
    pub fn is_empty(&self) -> bool {
        self.leaves.is_empty() && self.cars.is_empty()
    }

    /// [`Watch::of`], None when nothing switched.
    pub fn changed(m: &Model, h: &History, end: &Scratch, kinks: Option<f64>) -> Option<Watch> {
        let w = Watch::of(m, h, end, kinks);
        (!w.is_empty()).then_some(w)
    }
}

/// Is any car, or any element of the interfaces `only` (all when None), in another regime in
/// `end` than committed? [`Watch::changed`] for an evaluation of just those interfaces (the
/// others' states are the committed ones), without building the watch.
pub fn regimes_moved(m: &Model, h: &History, end: &Scratch, kinks: Option<f64>, only: Option<&[usize]>) -> bool {
    let differs = |l: usize| m.leaves[l].element.regime_differs(&end.leaves[l], &h.leaves[l], kinks);
    end.modes != h.modes
        || match only {
            Some(list) => list.iter().any(|&i| m.interfaces[i].leaves.iter().any(|&l| differs(l))),
            None => (0..m.leaves.len()).any(differs),
        }
}

/// The force of the interfaces `adj` on car j, as evaluated into `out`.
fn pushing_force(m: &Model, j: usize, adj: &[usize], out: &Scratch) -> f64 {
    adj.iter().map(|&i| if m.interfaces[i].front == Some(j) { out.iface_force[i] } else { -out.iface_force[i] }).sum()
}

/// Evaluate only the watched interfaces at (t, y) and return the part of the watch that is in
/// another regime than committed there (empty: none).
#[allow(clippy::too_many_arguments)]
pub fn watch_changed(m: &Model, lay: &Layout, h: &History, t: f64, y: &[f64], dy: &mut [f64], out: &mut Scratch, w: &Watch) -> Result<Watch> {
    eval_ifaces(m, lay, h, t, y, dy, out, &w.ifaces)?;
    Ok(w.switched_at(m, lay, h, y, out))
}

/// Evaluate only the interfaces `ifaces` at (t, y) into `out`, on the ordinary laws with the
/// trial states of their elements (no work).
#[allow(clippy::too_many_arguments)]
fn eval_ifaces(m: &Model, lay: &Layout, h: &History, t: f64, y: &[f64], dy: &mut [f64], out: &mut Scratch, ifaces: &[usize]) -> Result<()> {
    let (head, tail) = dy.split_at_mut(lay.w_rate);
    let ds = &mut head[lay.s..];
    let dw = &mut tail[..lay.w_iface - lay.w_rate];
    let s = &y[lay.s..lay.w_rate];
    for &i in ifaces {
        let iface = &m.interfaces[i];
        let (ur, vr) = iface.rear.map(|c| (y[lay.u + c], y[lay.v + c])).unwrap_or((0.0, 0.0));
        let (uf, vf) = iface.front.map(|c| (y[lay.u + c], y[lay.v + c])).unwrap_or((0.0, 0.0));
        let mut ev = Eval { m, h, s, ds: &mut *ds, dw: &mut *dw, out: &mut *out, t, iface: i, with_work: false, states: true, frozen: false, marking: true };
        out.iface_force[i] = ev.force(iface.root, ur - uf, vr - vf)?;
        out.iface_defl[i] = ur - uf;
    }
    Ok(())
}

/// The cars of the interfaces `ifaces` and every interface that pushes one of them, evaluated
/// at (t, y) into `out` (on the ordinary laws, with their elements' states), with the
/// accelerations of those cars: what a turn inside those interfaces can make a peak of.
/// Returns the interfaces and the cars.
#[allow(clippy::too_many_arguments)]
pub fn eval_around(m: &Model, lay: &Layout, h: &History, t: f64, y: &[f64], dy: &mut [f64], out: &mut Scratch, ifaces: &[usize]) -> Result<(Vec<usize>, Vec<usize>)> {
    let mut cars: Vec<usize> = ifaces.iter().flat_map(|&i| [m.interfaces[i].rear, m.interfaces[i].front]).flatten().collect();
    cars.sort_unstable();
    cars.dedup();
    let pushes = |i: usize, j: usize| m.interfaces[i].rear == Some(j) || m.interfaces[i].front == Some(j);
    let around: Vec<usize> = (0..m.interfaces.len()).filter(|&i| cars.iter().any(|&j| pushes(i, j))).collect();
    eval_ifaces(m, lay, h, t, y, dy, out, &around)?;
    for &j in &cars {
        let adj: Vec<usize> = around.iter().copied().filter(|&i| pushes(i, j)).collect();
        out.car_accel[j] = car_motion(m, h, j, pushing_force(m, j, &adj, out), y[lay.v + j]).2;
    }
    Ok((around, cars))
}

/// Evaluate dy = f(t, y) from the committed history `h`, writing trial states (with the
/// elements' work) to `out`.
pub fn rhs(m: &Model, lay: &Layout, h: &History, t: f64, y: &[f64], dy: &mut [f64], out: &mut Scratch) -> Result<()> {
    rhs_with(m, lay, h, t, y, dy, out, true, false)
}

/// [`rhs`] for the integrator's stages: `with_work = false` skips the elements' work;
/// `frozen` has the elements that can continue their committed regime do so
/// ([`crate::element::Element::frozen_force`]).
#[allow(clippy::too_many_arguments)]
pub fn rhs_with(m: &Model, lay: &Layout, h: &History, t: f64, y: &[f64], dy: &mut [f64], out: &mut Scratch, with_work: bool, frozen: bool) -> Result<()> {
    rhs_part(m, lay, h, t, y, dy, out, with_work, None, frozen)
}

/// [`rhs_with`], evaluating only the interfaces in `only` (all when None): the others keep what
/// `out` and `dy` hold, which must be an evaluation at the same y. The cars are always done.
#[allow(clippy::too_many_arguments)]
pub fn rhs_part(
    m: &Model,
    lay: &Layout,
    h: &History,
    t: f64,
    y: &[f64],
    dy: &mut [f64],
    out: &mut Scratch,
    with_work: bool,
    only: Option<&[usize]>,
    frozen: bool,
) -> Result<()> {
    let n = lay.n_cars;
    for x in out.car_accel.iter_mut() {
        *x = 0.0;
    }
    for j in out.jump.iter_mut() {
        *j = None;
    }
    let (head, tail) = dy.split_at_mut(lay.w_rate);
    let (head, ds) = head.split_at_mut(lay.s);
    let (dw, rest) = tail.split_at_mut(lay.w_iface - lay.w_rate);
    let (dwi, dwf) = rest.split_at_mut(lay.w_fric - lay.w_iface);
    let s = &y[lay.s..lay.w_rate];
    let mut ev = Eval { m, h, s, ds, dw, out: &mut *out, t, iface: 0, with_work, states: with_work, frozen, marking: true };
    let mut eval_iface = |i: usize| -> Result<()> {
        let iface = &m.interfaces[i];
        let (ur, vr) = iface.rear.map(|c| (y[lay.u + c], y[lay.v + c])).unwrap_or((0.0, 0.0));
        let (uf, vf) = iface.front.map(|c| (y[lay.u + c], y[lay.v + c])).unwrap_or((0.0, 0.0));
        let d = ur - uf;
        let rate = vr - vf;
        ev.iface = i;
        let f = ev.force(iface.root, d, rate)?;
        ev.out.iface_force[i] = f;
        ev.out.iface_defl[i] = d;
        dwi[i] = f * rate;
        Ok(())
    };
    match only {
        Some(list) => list.iter().try_for_each(|&i| eval_iface(i))?,
        None => (0..m.interfaces.len()).try_for_each(&mut eval_iface)?,
    }
    for (i, iface) in m.interfaces.iter().enumerate() {
        // compression pushes the rear car back and the front car forward
        let f = out.iface_force[i];
        if let Some(c) = iface.rear {
            out.car_accel[c] -= f;
        }
        if let Some(c) = iface.front {
            out.car_accel[c] += f;
        }
    }
    for j in 0..n {
        let v = y[lay.v + j];
        let (mode, ff, a) = car_motion(m, h, j, out.car_accel[j], v);
        out.cars_left |= frozen && mode != h.modes[j];
        out.modes[j] = mode;
        out.friction_force[j] = ff;
        out.car_accel[j] = a;
        head[lay.u + j] = v;
        head[lay.v + j] = a;
        dwf[j] = if mode == Mode::Stuck { 0.0 } else { -ff * v };
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::{Category, ElementKind};
    use crate::model::{CarSpec, ElementSpec, InterfaceSpec, ModelSpec, NodeSpec};

    fn el(name: &str, model: ElementKind) -> NodeSpec {
        NodeSpec::Element(ElementSpec { name: name.into(), category: Category::Coupler, model })
    }

    /// Two cars of 40 t, "a" at 2 m/s behind "b" at rest, joined by `assembly`.
    fn two_cars(name: &str, assembly: NodeSpec) -> Model {
        let car = |name: &str, v: f64| CarSpec { name: name.into(), train: "A".into(), mass: 40e3, velocity: v, braked: false, friction: None };
        let spec = ModelSpec {
            name: name.into(),
            gravity: 9.81,
            cars: vec![car("a", 2.0), car("b", 0.0)],
            friction: Default::default(),
            interfaces: vec![InterfaceSpec { name: "a-b".into(), rear: "a".into(), front: "b".into(), assembly }],
        };
        Model::compile(&spec).unwrap()
    }

    /// A hydraulic buffer "hydraulic" of 0.1 m stroke, its map up to 2 m/s.
    fn hydraulic() -> NodeSpec {
        el(
            "hydraulic",
            ElementKind::HydraulicBuffer {
                stroke: vec![0.0, 0.05, 0.1],
                velocity: vec![0.0, 1.0, 2.0],
                force: vec![vec![50e3, 60e3, 100e3], vec![150e3, 170e3, 250e3], vec![250e3, 280e3, 450e3]],
                return_damping: 1e5,
                extrapolation: crate::element::Extrapolation::Quadratic,
            },
        )
    }

    /// Two cars joined by rubber buffer + tube + spring in series, compressed by `u` (m) and
    /// committed there (at 20 mm on the rubber's loading curve; at 0.2 m with the tube
    /// flowing), the frozen laws' pieces of curve ending at the knots that bend it by more
    /// than `kinks` (0: every knot; the curve's bends are 17 to 37 %).
    fn chain(u: f64, kinks: f64) -> (Model, Layout, History, Vec<f64>) {
        chain_along(&[(u, 2.0)], kinks)
    }

    /// [`chain`], committed at each (compression u, speed of the rear car) of `path` in turn.
    fn chain_along(path: &[(f64, f64)], kinks: f64) -> (Model, Layout, History, Vec<f64>) {
        let d = vec![0.0, 0.02, 0.04, 0.06, 0.08, 0.1];
        let load = vec![0.0, 100e3, 220e3, 380e3, 620e3, 1000e3];
        let unload = load.iter().map(|f| 0.3 * f).collect();
        let assembly = NodeSpec::Series(vec![
            el("rubber", ElementKind::RubberBuffer { deflection: d, loading: load, unloading: unload, k_eq: 2e8, k_solid: 5e9, k_tension: 5e8 }),
            el("tube", ElementKind::DeformationTube { k: 2e9, trigger_force: 900e3, plateau_stroke: vec![0.0, 0.3], plateau_force: vec![800e3, 800e3] }),
            el("spring", ElementKind::LinearSpring { k: 5e7 }),
        ]);
        let m = two_cars("chain", assembly);
        let lay = Layout::of(&m);
        let mut h = History::initial(&m, kinks, 1e-9);
        let mut y = vec![0.0; lay.len];
        let (mut dy, mut out) = (vec![0.0; lay.len], Scratch::new(&m));
        for &(u, v) in path {
            y[lay.u] = u;
            y[lay.v] = v;
            // committed there, and settled (a tube that triggers drops to its plateau)
            for _ in 0..3 {
                rhs(&m, &lay, &h, 0.0, &y, &mut dy, &mut out).unwrap();
                h.take(&m, &out);
            }
        }
        (m, lay, h, y)
    }

    /// Two cars joined by a spring (5e7 N/m) and a hydraulic buffer in series, the buffer's
    /// map kinked at 50 mm of stroke and at 1 m/s (see the element tests' `hydraulic_kinked`),
    /// committed with the spring compressed to `force` at `stroke` of the buffer.
    fn hydraulic_chain(stroke: f64, force: f64) -> (Model, Layout, History, Vec<f64>) {
        let assembly = NodeSpec::Series(vec![
            el("spring", ElementKind::LinearSpring { k: 5e7 }),
            hydraulic(),
        ]);
        let m = two_cars("hydraulic", assembly);
        let lay = Layout::of(&m);
        let mut h = History::initial(&m, 0.05, 0.0);
        let mut y = vec![0.0; lay.len];
        y[lay.v] = 2.0;
        y[lay.s] = stroke;
        y[lay.u] = stroke + force / 5e7;
        let (mut dy, mut out) = (vec![0.0; lay.len], Scratch::new(&m));
        rhs(&m, &lay, &h, 0.0, &y, &mut dy, &mut out).unwrap();
        h.take(&m, &out);
        (m, lay, h, y)
    }

    /// A rubber buffer in parallel with a spring, the pair in series with another spring: in a
    /// stage the pair's deflection is solved on the rubber's frozen law, and the rubber is
    /// marked as left only where the solution is out of its range (not where the solve's trial
    /// points were).
    #[test]
    fn a_parallel_group_is_marked_where_its_solution_is() {
        let d = vec![0.0, 0.02, 0.04, 0.06, 0.08, 0.1];
        let load = vec![0.0, 100e3, 220e3, 380e3, 620e3, 1000e3];
        let unload = load.iter().map(|f| 0.3 * f).collect();
        let assembly = NodeSpec::Series(vec![
            el("spring", ElementKind::LinearSpring { k: 5e7 }),
            NodeSpec::Parallel(vec![
                el("rubber", ElementKind::RubberBuffer { deflection: d, loading: load, unloading: unload, k_eq: 2e8, k_solid: 5e9, k_tension: 5e8 }),
                el("side", ElementKind::LinearSpring { k: 1e6 }),
            ]),
        ]);
        let m = two_cars("parallel", assembly);
        let lay = Layout::of(&m);
        // every knot a kink: the rubber's frozen piece is its segment 20–40 mm
        let mut h = History::initial(&m, 0.0, 0.0);
        let mut y = vec![0.0; lay.len];
        (y[lay.u], y[lay.v]) = (0.03, 2.0);
        let (mut dy, mut out) = (vec![0.0; lay.len], Scratch::new(&m));
        for _ in 0..2 {
            rhs(&m, &lay, &h, 0.0, &y, &mut dy, &mut out).unwrap();
            h.take(&m, &out);
        }
        let rubber = 1;
        let d_c = h.leaves[rubber].d;
        assert!(0.02 < d_c && d_c < 0.04, "{d_c}");
        // a little further (inside the segment), then beyond its knot at 40 mm
        for (du, left) in [(1e-3, false), (0.03, true)] {
            let mut y = y.clone();
            y[lay.u] += du;
            let (mut full, mut stage) = (vec![0.0; lay.len], vec![0.0; lay.len]);
            let (mut a, mut b) = (Scratch::new(&m), Scratch::new(&m));
            rhs_with(&m, &lay, &h, 0.0, &y, &mut full, &mut a, true, true).unwrap();
            rhs_with(&m, &lay, &h, 0.0, &y, &mut stage, &mut b, false, true).unwrap();
            assert_eq!((a.left[rubber], b.left[rubber]), (left, left), "du {du}: rubber at {}", a.leaves[rubber].d);
        }
    }

    /// A hydraulic buffer in parallel with a damper, the pair in series with a spring: the
    /// pair's rate is solved on the buffer's forward law, which in a stage is its frozen one
    /// (the ordinary law inside its regime, the committed piece of its map beyond, where the
    /// buffer is marked as left).
    #[test]
    fn a_stage_solves_a_hydraulic_buffer_in_parallel_on_its_frozen_law() {
        use crate::element::branch;
        let (k, c_d) = (5e7, 2e4);
        let assembly = NodeSpec::Series(vec![
            el("spring", ElementKind::LinearSpring { k }),
            NodeSpec::Parallel(vec![
                hydraulic(),
                el("damper", ElementKind::LinearDamper { c: c_d }),
            ]),
        ]);
        let m = two_cars("hydraulic in parallel", assembly);
        let lay = Layout::of(&m);
        let hyd = 1;
        assert!(matches!(m.leaves[hyd].element, Element::Hydraulic { .. }));
        // committed at 20 mm of stroke under 116 kN: 0.5 m/s (the buffer 106 kN, the damper 10 kN)
        let mut h = History::initial(&m, 0.05, 0.0);
        let mut y = vec![0.0; lay.len];
        y[lay.v] = 2.0;
        y[lay.s] = 0.02;
        y[lay.u] = 0.02 + 116e3 / k;
        let (mut dy, mut out) = (vec![0.0; lay.len], Scratch::new(&m));
        rhs(&m, &lay, &h, 0.0, &y, &mut dy, &mut out).unwrap();
        h.take(&m, &out);
        assert_eq!(h.leaves[hyd].branch, branch::STROKING);
        assert!((h.leaves[hyd].rate - 0.5).abs() < 1e-6, "{}", h.leaves[hyd].rate);
        // (stroke added, whether the stage leaves the buffer's regime): inside; past the
        // stroke kink at 50 mm
        for (ds, left) in [(0.01, false), (0.04, true)] {
            let mut y = y.clone();
            y[lay.s] += ds;
            y[lay.u] += ds;
            let (mut full, mut stage) = (vec![0.0; lay.len], vec![0.0; lay.len]);
            let (mut a, mut b) = (Scratch::new(&m), Scratch::new(&m));
            rhs_with(&m, &lay, &h, 0.0, &y, &mut full, &mut a, true, false).unwrap();
            rhs_with(&m, &lay, &h, 0.0, &y, &mut stage, &mut b, false, true).unwrap();
            assert_eq!(b.left[hyd], left, "ds {ds}");
            // the pair's rate carries the spring's force on the frozen law
            let (f, v, s) = (k * (y[lay.u] - y[lay.s]), stage[lay.s], y[lay.s]);
            let el = &m.leaves[hyd].element;
            let f_h = el.frozen_rate_force(&h.leaves[hyd], &h.prep[hyd], s, v).unwrap();
            assert!((f_h + c_d * v - f).abs() <= 1e-6 * f, "ds {ds}: {f_h} + {} vs {f}", c_d * v);
            if left {
                assert!((full[lay.s] - v).abs() > 1e-3, "ds {ds}: the ordinary law differs out there");
            } else {
                assert!((full[lay.s] - v).abs() <= 1e-9, "ds {ds}: {} vs {v}", full[lay.s]);
            }
        }
    }

    /// A stage follows a moving hydraulic buffer's frozen law: the derivative of a full
    /// evaluation while the buffer stays in its regime, work rate included; beyond it the
    /// buffer is marked as left, and its work rate is still the chain's force times its
    /// frozen rate (the ordinary law's force at that rate kinks with the map).
    #[test]
    fn a_stage_follows_a_moving_hydraulic_buffers_frozen_law() {
        use crate::element::branch;
        // 20 mm of stroke, 106 kN: stroking at 0.5 m/s (F0 = 54, F1 = 158 kN there); returning
        // at 70 mm under 56 kN (F0 = 76 kN): −0.2 m/s
        let (ms, lay, hs, ys) = hydraulic_chain(0.02, 106e3);
        let (mr, _, hr, yr) = hydraulic_chain(0.07, 56e3);
        let hyd = 1;
        assert_eq!((hs.leaves[hyd].branch, hr.leaves[hyd].branch), (branch::STROKING, branch::RETURNING));
        assert!((hs.leaves[hyd].rate - 0.5).abs() < 1e-12 && (hr.leaves[hyd].rate + 0.2).abs() < 1e-12);
        // (spring compression added, stroke added, whether the stage leaves the regime)
        let cases = [
            (&ms, &hs, &ys, 0.0, 0.0, false),
            (&ms, &hs, &ys, 1e-3, 0.01, false),
            (&ms, &hs, &ys, -0.5e-3, 0.02, false),
            // past the stroke kink at 50 mm; pushed past 1 m/s; below the static force
            (&ms, &hs, &ys, 0.0, 0.04, true),
            (&ms, &hs, &ys, 1.5e-3, 0.0, true),
            (&ms, &hs, &ys, -1.2e-3, 0.0, true),
            (&mr, &hr, &yr, 0.2e-3, -0.01, false),
            // back past the kink at 50 mm; stroking again
            (&mr, &hr, &yr, 0.0, -0.03, true),
            (&mr, &hr, &yr, 1e-3, 0.0, true),
        ];
        for (m, h, y0, dc, ds, left) in cases {
            let mut y = y0.clone();
            y[lay.s] += ds;
            y[lay.u] += ds + dc;
            let (mut full, mut stage) = (vec![0.0; lay.len], vec![0.0; lay.len]);
            let (mut a, mut b) = (Scratch::new(m), Scratch::new(m));
            rhs_with(m, &lay, h, 0.0, &y, &mut full, &mut a, true, false).unwrap();
            rhs_with(m, &lay, h, 0.0, &y, &mut stage, &mut b, false, true).unwrap();
            assert_eq!(b.left[hyd], left, "dc {dc} ds {ds}");
            // the work rate of the buffer: the spring's force times the stroke rate
            let f = 5e7 * (y[lay.u] - y[lay.s]);
            assert!((stage[lay.w_rate] - f * stage[lay.s]).abs() <= 1e-9 * f.abs(), "dc {dc} ds {ds}");
            if !left {
                for i in 0..lay.w_iface {
                    let (x, z) = (full[i], stage[i]);
                    assert!((x - z).abs() <= 1e-12 * x.abs().max(1e-9), "dc {dc} ds {ds}: component {i}: {x} vs {z}");
                }
            }
        }
    }

    /// A stage evaluation writes no trial states of the members of a chain, yet gives the same
    /// derivative and marks the same frozen members as out of their range: on the rubber's
    /// loading curve, on its neutral line and in tension (a chain of frozen laws, solved as
    /// one, on the frozen laws and on the ordinary ones: to rounding; on a line, the rubber is
    /// one of the chain's lines, left below its range as well as above), and with the tube
    /// flowing (no chain: bit for bit), flowing on or unloading.
    #[test]
    fn a_stage_gives_the_derivative_of_a_full_evaluation_without_the_states() {
        use crate::element::{branch, flag};
        let (m, lay, h, y0) = chain(0.02, 0.0);
        assert_eq!(h.leaves[0].branch, branch::LOADING);
        // the whole loading curve one piece: the chain's solve iterates across its knots
        let (mw, layw, hw, yw) = chain(0.02, 0.5);
        let (mf, layf, hf, yf) = chain(0.2, 0.0);
        assert!(hf.leaves[1].flags & flag::TRIGGERED != 0 && hf.leaves[1].branch == branch::PLASTIC, "{:?}", hf.leaves[1]);
        // loaded to 18.1 mm of the rubber (90.7 kN), then back by 0.1 mm of the cars (86.8 kN):
        // on the neutral line (k_eq 2e8) from 18.14 mm, which meets the unloading curve at
        // 17.82 mm (about 1.5 mm of the cars further back, the chain's stiffness being
        // 3.9e7 N/m) and the loading curve at its anchor (0.1 mm of the cars forward)
        let (mn, layn, hn, yn) = chain_along(&[(0.02, 2.0), (0.0199, -0.1)], 0.0);
        assert_eq!(hn.leaves[0].branch, branch::NEUTRAL);
        // pulled 2 mm apart: the rubber in tension (k 5e8) until it is back at 0
        let (mt, layt, ht, yt) = chain_along(&[(-0.002, -0.1)], 0.0);
        assert_eq!(ht.leaves[0].branch, branch::TENSION);
        let root = m.interfaces[0].root;
        assert!(h.chains[root].is_some() && hw.chains[root].is_some() && hf.chains[root].is_none());
        for hl in [&hn, &ht] {
            assert!(hl.chains[root].is_some_and(|ch| ch.curved.is_none()), "the rubber's line is one of the chain's lines");
        }
        // a little further along the loading curve (inside its piece), then beyond its next
        // knot; across knots of a piece; beyond the tube's trigger (its line leaves its range)
        let cases = [
            (&m, &lay, &h, &y0, 1e-3, [false, false, false]),
            (&m, &lay, &h, &y0, 3e-2, [true, false, false]),
            (&mw, &layw, &hw, &yw, 3e-2, [false, false, false]),
            (&mw, &layw, &hw, &yw, 0.2, [true, true, false]),
            (&mf, &layf, &hf, &yf, 1e-3, [false, false, false]),
            // the flowing tube held on its plateau by its frozen law, then unloading
            (&mf, &layf, &hf, &yf, -1e-3, [false, true, false]),
            // along the neutral line both ways, then off it below and above
            (&mn, &layn, &hn, &yn, -1e-3, [false, false, false]),
            (&mn, &layn, &hn, &yn, 5e-5, [false, false, false]),
            (&mn, &layn, &hn, &yn, -3e-3, [true, false, false]),
            (&mn, &layn, &hn, &yn, 1e-3, [true, false, false]),
            // further in tension, then back into compression
            (&mt, &layt, &ht, &yt, -1e-3, [false, false, false]),
            (&mt, &layt, &ht, &yt, 5e-3, [true, false, false]),
        ];
        for (m, lay, h, y0, du, leaves) in cases {
            let mut y = y0.clone();
            y[lay.u] += du;
            for frozen in [false, true] {
                let (mut full, mut stage) = (vec![0.0; lay.len], vec![0.0; lay.len]);
                let (mut a, mut b) = (Scratch::new(m), Scratch::new(m));
                rhs_with(m, lay, h, 0.0, &y, &mut full, &mut a, true, frozen).unwrap();
                rhs_with(m, lay, h, 0.0, &y, &mut stage, &mut b, false, frozen).unwrap();
                if h.chains[root].is_some() {
                    for i in 0..lay.w_rate {
                        let (x, z) = (full[i], stage[i]);
                        assert!((x - z).abs() <= 1e-12 * x.abs().max(1e-9), "du {du}: component {i}: {x} vs {z}");
                    }
                } else {
                    let bits = |v: &[f64]| v[..lay.w_rate].iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&full), bits(&stage), "du {du} frozen {frozen}");
                }
                assert_eq!(a.left, b.left, "du {du} frozen {frozen}");
                assert_eq!(b.left, leaves.map(|l| frozen && l), "du {du} frozen {frozen}");
                // the stage did not write the members' states
                assert_eq!(b.leaves[0].d, 0.0);
                assert!(a.leaves[0].d != 0.0);
                // (the ordinary law's series solve ends at the flowing tube's jump; its frozen
                // law holds the plateau's force)
                if a.leaves[1].branch == branch::PLASTIC && !frozen {
                    assert_eq!(a.jump[0], Some(1), "the flowing tube takes the jump");
                }
            }
        }
    }

    /// A rubber whose unloading curve is flat from 20 to 40 mm (30 kN) in series with a spring
    /// (5e7 N/m), committed on that curve at 70 mm (about 160 kN) after loading to 80 mm.
    fn flat_unloading() -> (Model, Layout, History, Vec<f64>) {
        let d = vec![0.0, 0.02, 0.04, 0.06, 0.08, 0.1];
        let load = vec![0.0, 100e3, 220e3, 380e3, 620e3, 1000e3];
        let unload = vec![0.0, 30e3, 30e3, 120e3, 200e3, 300e3];
        let assembly = NodeSpec::Series(vec![
            el("rubber", ElementKind::RubberBuffer { deflection: d, loading: load, unloading: unload, k_eq: 2e8, k_solid: 5e9, k_tension: 5e8 }),
            el("spring", ElementKind::LinearSpring { k: 5e7 }),
        ]);
        let m = two_cars("flat", assembly);
        let lay = Layout::of(&m);
        let mut h = History::initial(&m, 0.0, 1e-9);
        let mut y = vec![0.0; lay.len];
        let (mut dy, mut out) = (vec![0.0; lay.len], Scratch::new(&m));
        for (u, v) in [(0.08 + 620e3 / 5e7, 2.0), (0.07 + 160e3 / 5e7, -1.0)] {
            y[lay.u] = u;
            y[lay.v] = v;
            for _ in 0..3 {
                rhs(&m, &lay, &h, 0.0, &y, &mut dy, &mut out).unwrap();
                h.take(&m, &out);
            }
        }
        assert_eq!(h.leaves[0].branch, crate::element::branch::UNLOADING);
        (m, lay, h, y)
    }

    /// An evaluation with trial states through a chain (the end of a step, a probe, an output
    /// sample) gives the states of the long way's solve, to rounding: every field the commit
    /// takes, the stored energy, the forces and the cars' accelerations. On the rubber's
    /// loading curve, its neutral line and in tension, within and beyond the chain's range
    /// (there the long way, bit for bit, as with the tube flowing: no chain, or at the force
    /// of a flat stretch of the rubber's curve, where its law jumps). A history for the
    /// samples has no chains: it builds them.
    #[test]
    fn a_chain_gives_the_trial_states_of_the_long_way() {
        let (m, lay, h, y0) = chain(0.02, 0.0);
        let (ms, lays, hs, ys) = flat_unloading();
        let to = |target: f64| target - ys[lays.u];
        let (mf, layf, hf, yf) = chain(0.2, 0.0);
        let (mn, layn, hn, yn) = chain_along(&[(0.02, 2.0), (0.0199, -0.1)], 0.0);
        let (mt, layt, ht, yt) = chain_along(&[(-0.002, -0.1)], 0.0);
        let root = m.interfaces[0].root;
        assert!(hf.chains[root].is_none());
        // (history, offset of the compression, whether the chain holds there)
        let cases = [
            (&m, &lay, &h, &y0, 1e-3, true),
            (&m, &lay, &h, &y0, 3e-2, true),
            (&m, &lay, &h, &y0, -5e-3, true),
            // beyond the tube's trigger
            (&m, &lay, &h, &y0, 0.1, false),
            (&mf, &layf, &hf, &yf, 1e-3, false),
            (&mf, &layf, &hf, &yf, -1e-3, false),
            (&mn, &layn, &hn, &yn, -1e-3, true),
            (&mn, &layn, &hn, &yn, 5e-5, true),
            (&mn, &layn, &hn, &yn, -3e-3, true),
            (&mt, &layt, &ht, &yt, -1e-3, true),
            (&mt, &layt, &ht, &yt, 5e-3, true),
            // down the unloading curve, then at its flat stretch: the long way
            (&ms, &lays, &hs, &ys, to(0.05 + 75e3 / 5e7), true),
            (&ms, &lays, &hs, &ys, to(0.03 + 30e3 / 5e7), false),
            (&ms, &lays, &hs, &ys, to(0.025 + 30e3 / 5e7), false),
        ];
        for (m, lay, h, y0, du, chained) in cases {
            let root = m.interfaces[0].root;
            let mut y = y0.clone();
            y[lay.u] += du;
            let long_way = h.for_samples();
            let mut built = h.for_samples();
            built.ensure_chains(m);
            assert_eq!(built.chains[root].is_some(), h.chains[root].is_some());
            let (mut dy_long, mut dy_chain) = (vec![0.0; lay.len], vec![0.0; lay.len]);
            let (mut a, mut b) = (Scratch::new(m), Scratch::new(m));
            rhs(m, lay, &long_way, 0.0, &y, &mut dy_long, &mut a).unwrap();
            rhs(m, lay, &built, 0.0, &y, &mut dy_chain, &mut b).unwrap();
            let close = |x: f64, z: f64, what: &str| assert!((x - z).abs() <= 1e-9 * x.abs().max(1.0), "du {du}: {what}: {x} vs {z}");
            close(a.iface_force[0], b.iface_force[0], "interface force");
            for j in 0..lay.n_cars {
                close(a.car_accel[j], b.car_accel[j], "acceleration");
            }
            for (l, leaf) in m.leaves.iter().enumerate() {
                let (x, z) = (&a.leaves[l], &b.leaves[l]);
                let what = |field: &str| format!("{} of {}", field, leaf.name);
                assert_eq!((x.branch, x.flags, x.dir), (z.branch, z.flags, z.dir), "du {du}: {}", what("regime"));
                for (field, u, v) in [("d", x.d, z.d), ("f", x.f, z.f), ("rate", x.rate, z.rate), ("p", x.p, z.p), ("max_d", x.max_d, z.max_d), ("work", x.work, z.work), ("hs", x.hs, z.hs), ("a_d", x.a_d, z.a_d), ("a_f", x.a_f, z.a_f)] {
                    if u.is_finite() || v.is_finite() {
                        close(u, v, &what(field));
                    }
                }
                close(leaf.element.stored_energy(x), leaf.element.stored_energy(z), &what("stored energy"));
            }
            if !chained {
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&dy_long), bits(&dy_chain), "du {du}");
                assert_eq!((a.series[root].lo, a.series[root].hi), (b.series[root].lo, b.series[root].hi), "du {du}");
            }
        }
    }
}
