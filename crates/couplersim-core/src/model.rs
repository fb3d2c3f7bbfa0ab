//! Model description (`ModelSpec`, what users build) and the compiled, immutable `Model` the
//! solver reads. Compilation validates everything once; the solver never re-checks.
use crate::element::{Category, Element, ElementKind};
use crate::error::{Result, SimError};
use crate::table::Table;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};

/// One element with its name and energy category.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementSpec {
    pub name: String,
    #[serde(default)]
    pub category: Category,
    pub model: ElementKind,
}

/// Composition of elements. Series members share one force; parallel members share one
/// deflection. Joints between series members carry no mass: their equilibrium is solved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeSpec {
    Element(ElementSpec),
    Series(Vec<NodeSpec>),
    Parallel(Vec<NodeSpec>),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarSpec {
    pub name: String,
    #[serde(default)]
    pub train: String,
    /// kg
    pub mass: f64,
    /// initial speed, m/s (positive in the track direction)
    #[serde(default)]
    pub velocity: f64,
    #[serde(default)]
    pub braked: bool,
    /// name of a friction curve; required when braked
    #[serde(default)]
    pub friction: Option<String>,
}

/// Wheel–rail friction coefficient over sliding speed (m/s). `static_mu` (default: the value at
/// zero speed, and not below it) is the limit a car at rest must exceed before it slides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    pub speed: Vec<f64>,
    pub mu: Vec<f64>,
    #[serde(default)]
    pub static_mu: Option<f64>,
}

/// Name of the rigid wall in `InterfaceSpec::rear` / `front`.
pub const WALL: &str = "wall";

/// The load path between two cars, or between a car and the wall. `rear` is the car behind
/// (lower track coordinate), `front` the one ahead; deflection = u_rear − u_front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterfaceSpec {
    pub name: String,
    pub rear: String,
    pub front: String,
    pub assembly: NodeSpec,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    #[serde(default)]
    pub name: String,
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    pub cars: Vec<CarSpec>,
    #[serde(default)]
    pub friction: BTreeMap<String, FrictionSpec>,
    pub interfaces: Vec<InterfaceSpec>,
}

fn default_gravity() -> f64 {
    9.81
}

// ---------------------------------------------------------------------------- compiled model

#[derive(Debug, Clone)]
pub struct Car {
    pub name: String,
    pub train: String,
    pub mass: f64,
    pub v0: f64,
    /// index into `Model::friction` for braked cars
    pub friction: Option<usize>,
}

#[derive(Debug, Clone)]
pub struct Friction {
    pub name: String,
    pub mu: Table,
    pub static_mu: f64,
}

#[derive(Debug, Clone)]
pub struct Leaf {
    /// "interface/element"
    pub name: String,
    pub kind: &'static str,
    pub category: Category,
    pub element: Element,
    pub interface: usize,
    /// for rate elements: index of their work quadrature
    pub work_index: Option<usize>,
    /// inside a parallel group (whose deflection is solved from its force)
    pub in_parallel: bool,
}

/// A node of the compiled assembly tree (arena-indexed).
#[derive(Debug, Clone)]
pub enum Node {
    Leaf(usize),
    /// `statics`: children without rate elements; `rates`: (child, index of its deflection
    /// state) — present only when `statics` is not empty. `kinematic`: the single rate child of
    /// a series without static members, whose deflection is the series' own.
    Series { statics: Vec<usize>, rates: Vec<(usize, usize)>, kinematic: Option<usize> },
    Parallel(Vec<usize>),
}

#[derive(Debug, Clone)]
pub struct Interface {
    pub name: String,
    pub rear: Option<usize>,
    pub front: Option<usize>,
    pub root: usize,
    pub leaves: Vec<usize>,
}

/// The compiled, immutable model.
#[derive(Debug, Clone)]
pub struct Model {
    pub name: String,
    pub gravity: f64,
    pub cars: Vec<Car>,
    pub friction: Vec<Friction>,
    pub interfaces: Vec<Interface>,
    pub leaves: Vec<Leaf>,
    pub nodes: Vec<Node>,
    /// whether node i contains no rate element
    pub node_static: Vec<bool>,
    /// whether node i is a series with a static member whose law can fall somewhere
    /// ([`Element::can_fall`]), or a group holding one at any depth (`Model::node_can_fall`):
    /// its solve may have to follow that member's deflection
    pub node_softens: Vec<bool>,
    /// number of rate-element deflection states (series chains)
    pub n_rate_states: usize,
    /// number of rate-element work quadratures
    pub n_rate_work: usize,
    pub spec: ModelSpec,
}

/// Closest names (by edit distance) for "did you mean" hints.
pub fn close_matches<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Vec<String> {
    fn lev(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut prev: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut cur = vec![i + 1];
            for (j, cb) in b.iter().enumerate() {
                let c = if ca == *cb { prev[j] } else { prev[j] + 1 };
                cur.push(c.min(prev[j + 1] + 1).min(cur[j] + 1));
            }
            prev = cur;
        }
        prev[b.len()]
    }
    let mut scored: Vec<(usize, String)> = candidates.map(|c| (lev(&name.to_lowercase(), &c.to_lowercase()), c.to_string())).collect();
    scored.sort();
    let limit = (name.len() / 2).max(2);
    scored.into_iter().filter(|(d, _)| *d <= limit).take(3).map(|(_, c)| c).collect()
}

fn finite_nonneg(path: String, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(SimError::invalid(path, format!("must be a finite number >= 0, got {v}")))
    }
}

impl Model {
    pub fn compile(spec: &ModelSpec) -> Result<Model> {
        if !(spec.gravity.is_finite() && spec.gravity > 0.0) {
            return Err(SimError::invalid("gravity", format!("must be positive, got {}", spec.gravity)));
        }
        if spec.cars.is_empty() {
            return Err(SimError::invalid("cars", "the model has no cars"));
        }
        let mut friction = Vec::new();
        let mut fric_index = HashMap::new();
        for (name, f) in &spec.friction {
            let path = format!("friction.{name}");
            let mu = Table::new(f.speed.clone(), f.mu.clone(), &path)?;
            if f.speed[0] != 0.0 {
                return Err(SimError::invalid(format!("{path}.speed"), format!("must start at 0 m/s, got {}", f.speed[0])));
            }
            for (i, &m) in f.mu.iter().enumerate() {
                if !(m >= 0.0 && m < 2.0) {
                    return Err(SimError::invalid(format!("{path}.mu[{i}]"), format!("a friction coefficient must be in [0, 2), got {m}")));
                }
            }
            let static_mu = f.static_mu.unwrap_or(f.mu[0]);
            finite_nonneg(format!("{path}.static_mu"), static_mu)?;
            // below the sliding friction at rest, a car that stops would slide on at once and
            // stop again, step after step
            if static_mu < f.mu[0] {
                return Err(SimError::invalid(
                    format!("{path}.static_mu"),
                    format!("must be at least the sliding friction at rest (mu at 0 m/s, {}), got {static_mu}", f.mu[0]),
                ));
            }
            fric_index.insert(name.clone(), friction.len());
            friction.push(Friction { name: name.clone(), mu, static_mu });
        }
        let mut cars = Vec::new();
        let mut car_index: HashMap<&str, usize> = HashMap::new();
        for (i, c) in spec.cars.iter().enumerate() {
            let path = format!("cars[{i}]");
            if c.name.is_empty() || c.name == WALL {
                return Err(SimError::invalid(format!("{path}.name"), format!("'{}' is not a valid car name", c.name)));
            }
            if car_index.insert(c.name.as_str(), i).is_some() {
                return Err(SimError::invalid(format!("{path}.name"), format!("car name '{}' is used twice", c.name)));
            }
            if !(c.mass.is_finite() && c.mass > 0.0) {
                return Err(SimError::invalid(format!("{path}.mass"), format!("must be a positive mass in kg, got {}", c.mass)));
            }
            if !c.velocity.is_finite() {
                return Err(SimError::invalid(format!("{path}.velocity"), "must be finite"));
            }
            // (a finite speed can still give an energy that is not: the run would fail later,
            // in a series solve, with a message that does not point here)
            if !(0.5 * c.mass * c.velocity * c.velocity).is_finite() {
                return Err(SimError::invalid(format!("{path}.velocity"), format!("the kinetic energy ½·m·v² of {} kg at {} m/s is not finite", c.mass, c.velocity)));
            }
            let fr = match (&c.friction, c.braked) {
                (Some(name), true) => Some(*fric_index.get(name).ok_or_else(|| {
                    let hint = close_matches(name, spec.friction.keys().map(|s| s.as_str()));
                    SimError::invalid(
                        format!("{path}.friction"),
                        format!("unknown friction curve '{name}'; defined: {:?}{}", spec.friction.keys().collect::<Vec<_>>(), did_you_mean(&hint)),
                    )
                })?),
                (None, true) => return Err(SimError::invalid(format!("{path}.friction"), "a braked car needs a friction curve")),
                (_, false) => None,
            };
            cars.push(Car { name: c.name.clone(), train: c.train.clone(), mass: c.mass, v0: c.velocity, friction: fr });
        }
        let mut m = Model {
            name: spec.name.clone(),
            gravity: spec.gravity,
            cars,
            friction,
            interfaces: Vec::new(),
            leaves: Vec::new(),
            nodes: Vec::new(),
            node_static: Vec::new(),
            node_softens: Vec::new(),
            n_rate_states: 0,
            n_rate_work: 0,
            spec: spec.clone(),
        };
        let mut iface_names = HashMap::new();
        for (i, f) in spec.interfaces.iter().enumerate() {
            let path = format!("interfaces[{i}]");
            if iface_names.insert(f.name.clone(), i).is_some() {
                return Err(SimError::invalid(format!("{path}.name"), format!("interface name '{}' is used twice", f.name)));
            }
            let lookup = |key: &str, name: &str| -> Result<Option<usize>> {
                if name == WALL {
                    return Ok(None);
                }
                car_index.get(name).copied().map(Some).ok_or_else(|| {
                    let hint = close_matches(name, spec.cars.iter().map(|c| c.name.as_str()).chain(std::iter::once(WALL)));
                    SimError::invalid(format!("{path}.{key}"), format!("unknown car '{name}' (or 'wall'){}", did_you_mean(&hint)))
                })
            };
            let rear = lookup("rear", &f.rear)?;
            let front = lookup("front", &f.front)?;
            if rear == front {
                return Err(SimError::invalid(path, "an interface must join two different cars (or a car and the wall)"));
            }
            let first_leaf = m.leaves.len();
            let mut names = HashMap::new();
            let root = m.add_node(&f.assembly, &format!("{path}.assembly"), i, &f.name, &mut names, Context::Kinematic, false)?;
            let leaves = (first_leaf..m.leaves.len()).collect();
            m.interfaces.push(Interface { name: f.name.clone(), rear, front, root, leaves });
        }
        Ok(m)
    }

    #[allow(clippy::too_many_arguments)]
    fn add_node(&mut self, spec: &NodeSpec, path: &str, iface: usize, iface_name: &str, names: &mut HashMap<String, ()>, ctx: Context, in_parallel: bool) -> Result<usize> {
        let node = match spec {
            NodeSpec::Element(e) => {
                let epath = format!("{path}[{}]", e.name);
                if e.name.is_empty() || e.name.contains('/') {
                    return Err(SimError::invalid(epath, "an element needs a name without '/'"));
                }
                if names.insert(e.name.clone(), ()).is_some() {
                    return Err(SimError::invalid(epath, format!("element name '{}' is used twice in interface '{iface_name}'", e.name)));
                }
                let element = e.model.compile(&epath)?;
                if matches!(element, Element::Hydraulic { .. }) && ctx != Context::SeriesState {
                    return Err(SimError::invalid(
                        epath,
                        "a hydraulic buffer must sit in series with at least one elastic element \
                         (e.g. the rubber buffer or the coupler's solid contact)",
                    ));
                }
                let work_index = if element.is_rate() {
                    self.n_rate_work += 1;
                    Some(self.n_rate_work - 1)
                } else {
                    None
                };
                self.leaves.push(Leaf {
                    name: format!("{iface_name}/{}", e.name),
                    kind: e.model.name(),
                    category: e.category,
                    element,
                    interface: iface,
                    work_index,
                    in_parallel,
                });
                Node::Leaf(self.leaves.len() - 1)
            }
            NodeSpec::Series(children) | NodeSpec::Parallel(children) if children.is_empty() => {
                return Err(SimError::invalid(path, "an empty series/parallel group"));
            }
            NodeSpec::Series(nested) => {
                // a series inside a series is one series
                let mut children = Vec::new();
                flatten_series(nested, &mut children);
                let has_static: Vec<bool> = children.iter().map(|c| spec_is_static(c)).collect();
                let n_static = has_static.iter().filter(|&&s| s).count();
                let n_rate = children.len() - n_static;
                if n_static == 0 && n_rate > 1 {
                    return Err(SimError::invalid(
                        path,
                        "a series of rate-dependent elements only (dampers, hydraulic buffers) is undetermined; add an elastic element to it",
                    ));
                }
                let mut statics = Vec::new();
                let mut rates = Vec::new();
                let mut kinematic = None;
                for (j, (c, st)) in children.iter().zip(&has_static).enumerate() {
                    let cpath = format!("{path}.series[{j}]");
                    if *st {
                        statics.push(self.add_node(c, &cpath, iface, iface_name, names, Context::Kinematic, in_parallel)?);
                    } else if n_static == 0 {
                        kinematic = Some(self.add_node(c, &cpath, iface, iface_name, names, ctx, in_parallel)?);
                    } else {
                        let id = self.add_node(c, &cpath, iface, iface_name, names, Context::SeriesState, in_parallel)?;
                        self.n_rate_states += 1;
                        rates.push((id, self.n_rate_states - 1));
                    }
                }
                Node::Series { statics, rates, kinematic }
            }
            NodeSpec::Parallel(children) => {
                let mut ids = Vec::new();
                for (j, c) in children.iter().enumerate() {
                    // members of a parallel group share its deflection, whether kinematic or a state
                    ids.push(self.add_node(c, &format!("{path}.parallel[{j}]"), iface, iface_name, names, ctx, true)?);
                }
                Node::Parallel(ids)
            }
        };
        let softens = match &node {
            Node::Series { statics, .. } => statics.iter().any(|&k| self.node_can_fall(k)),
            _ => false,
        };
        self.nodes.push(node);
        self.node_static.push(spec_is_static(spec));
        self.node_softens.push(softens);
        Ok(self.nodes.len() - 1)
    }

    /// Whether node `k` holds an element whose law can fall somewhere ([`Element::can_fall`]).
    fn node_can_fall(&self, k: usize) -> bool {
        match &self.nodes[k] {
            Node::Leaf(l) => self.leaves[*l].element.can_fall(),
            Node::Parallel(children) => children.iter().any(|&c| self.node_can_fall(c)),
            Node::Series { statics, .. } => statics.iter().any(|&c| self.node_can_fall(c)),
        }
    }

    pub fn n_cars(&self) -> usize {
        self.cars.len()
    }

    /// Initial kinetic energy, J.
    pub fn initial_energy(&self) -> f64 {
        self.cars.iter().map(|c| 0.5 * c.mass * c.v0 * c.v0).sum()
    }

    /// The first element below node n (names a group in messages).
    pub fn first_leaf(&self, n: usize) -> usize {
        match &self.nodes[n] {
            Node::Leaf(l) => *l,
            Node::Series { statics, rates, kinematic } => {
                let first = statics.first().copied().or(rates.first().map(|r| r.0)).or(*kinematic);
                self.first_leaf(first.expect("a series has members"))
            }
            Node::Parallel(c) => self.first_leaf(c[0]),
        }
    }

    pub fn car_index(&self, name: &str) -> Option<usize> {
        self.cars.iter().position(|c| c.name == name)
    }
}

/// Where a node's deflection comes from: the interface kinematics, or an ODE state of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Context {
    Kinematic,
    SeriesState,
}

fn flatten_series<'a>(children: &'a [NodeSpec], out: &mut Vec<&'a NodeSpec>) {
    for c in children {
        match c {
            NodeSpec::Series(inner) => flatten_series(inner, out),
            other => out.push(other),
        }
    }
}

fn spec_is_static(spec: &NodeSpec) -> bool {
    match spec {
        NodeSpec::Element(e) => !matches!(
            e.model,
            ElementKind::LinearDamper { .. } | ElementKind::QuadraticDamper { .. } | ElementKind::HydraulicBuffer { .. }
        ),
        NodeSpec::Series(c) | NodeSpec::Parallel(c) => c.iter().all(spec_is_static),
    }
}

pub(crate) fn did_you_mean(hints: &[String]) -> String {
    if hints.is_empty() {
        String::new()
    } else {
        format!("; did you mean {}?", hints.iter().map(|h| format!("'{h}'")).collect::<Vec<_>>().join(" or "))
    }
}
