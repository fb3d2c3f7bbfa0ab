//! The core's error type. Every variant carries the data a user needs to act on it; the Python
//! binding maps the variants to exceptions in one place.
use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// The model description is invalid: `path` names the offending item (e.g.
    /// `interfaces[3].assembly[1].loading`), `reason` what was expected.
    InvalidModel { path: String, reason: String },
    /// A state or force became NaN/inf.
    NonFinite { time_s: f64, location: String },
    /// The adaptive controller asked for a step below the minimum.
    StepUnderflow { time_s: f64, step_s: f64, location: String },
    /// The step budget was used up before the end time.
    TooManySteps { time_s: f64, steps: u64 },
    /// A nested equilibrium solve did not converge.
    NoConvergence { time_s: f64, location: String },
    /// The run was cancelled through its progress callback.
    Cancelled { time_s: f64 },
    /// A bug: the core panicked (caught so that other runs of a batch go on).
    Internal { reason: String },
}

impl SimError {
    pub fn invalid(path: impl Into<String>, reason: impl Into<String>) -> Self {
        SimError::InvalidModel { path: path.into(), reason: reason.into() }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidModel { path, reason } => write!(f, "invalid model at {path}: {reason}"),
            SimError::NonFinite { time_s, location } => write!(
                f,
                "run stopped at t = {time_s:.6} s: a non-finite value appeared in {location} \
                 (check the element data there, or reduce the step size)"
            ),
            SimError::StepUnderflow { time_s, step_s, location } => write!(
                f,
                "run stopped at t = {time_s:.6} s: the step size fell to {step_s:.3e} s, below the \
                 minimum; the error is dominated by {location} (loosen rtol/atol or check its data)"
            ),
            SimError::TooManySteps { time_s, steps } => write!(
                f,
                "run stopped at t = {time_s:.6} s after {steps} steps: the step budget (max_steps) \
                 is used up; raise max_steps or loosen the tolerances"
            ),
            SimError::NoConvergence { time_s, location } => write!(
                f,
                "run stopped at t = {time_s:.6} s: the force equilibrium of {location} did not \
                 converge (check that its curves are increasing, and that no hydraulic buffer there \
                 with extrapolation 'clamp' is pushed beyond the largest force of its map, which \
                 it cannot reach)"
            ),
            SimError::Cancelled { time_s } => write!(f, "run cancelled at t = {time_s:.6} s"),
            SimError::Internal { reason } => write!(f, "internal error: {reason} (please report this with the model file)"),
        }
    }
}

impl std::error::Error for SimError {}

pub type Result<T> = std::result::Result<T, SimError>;
