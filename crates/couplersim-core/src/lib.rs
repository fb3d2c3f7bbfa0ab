//! couplersim-core: train-collision and coupler energy-absorption simulation.
//!
//! Pure Rust, no Python. Build a [`ModelSpec`] (cars, friction curves, interfaces made of
//! elements in series and parallel), compile it into an immutable [`Model`], and run
//! [`simulate`] with [`Options`]. The result holds time series and end figures with a closed
//! energy balance.
pub mod batch;
pub mod element;
pub mod error;
pub mod model;
pub mod result;
pub mod roots;
pub mod solver;
pub mod system;
pub mod table;

pub use batch::simulate_many;
pub use element::{Category, ElementKind, LeafState};
pub use error::{Result, SimError};
pub use model::{CarSpec, ElementSpec, FrictionSpec, InterfaceSpec, Model, ModelSpec, NodeSpec, WALL};
pub use result::{Event, SimResult, SolverStats, Summary};
pub use solver::{simulate, simulate_with, Method, Options};

/// Compile and simulate in one call, without progress reporting.
pub fn run(spec: &ModelSpec, options: &Options) -> Result<SimResult> {
    let model = Model::compile(spec)?;
    simulate(&model, options, &mut |_| true)
}
