//! Errors of the growth study.

use thiserror::Error;

/// What can go wrong in a growth study.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum GrowthError {
    /// A parameter outside its valid range.
    #[error("`{key}` = {value}: {valid}")]
    OutOfRange {
        /// Parameter path in the study file (such as `growth.wear.coefficient`).
        key: String,
        /// The value given.
        value: f64,
        /// The valid range, in words.
        valid: &'static str,
    },
    /// A required list is empty or a combination is invalid.
    #[error("`{key}`: {reason}")]
    Invalid {
        /// Parameter path.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The plant's parameters.
    #[error(transparent)]
    Model(#[from] railwear_model::ModelError),
    /// The integrator failed during a passage.
    #[error("passage at {speed} m/s, {load} N: {source}")]
    Passage {
        /// Speed of the passage [m/s].
        speed: f64,
        /// Static wheel load of the passage \[N\].
        load: f64,
        /// The integrator's error.
        source: railwear_ode::OdeError,
    },
    /// A passage produced a non-finite creep force, creepage or normal force.
    #[error("passage at {speed} m/s diverged at x = {x} m")]
    Diverged {
        /// Speed [m/s].
        speed: f64,
        /// Where along the track \[m\].
        x: f64,
    },
    /// The study file could not be read or parsed.
    #[error("study file: {0}")]
    File(String),
    /// The optimiser failed.
    #[error("optimiser: {0}")]
    Optimiser(#[from] railwear_mcs::McsError),
    /// A caller's observer stopped the study.
    #[error("{0}")]
    Observer(String),
    /// No band grows or decays on the passive track, so the semi-active
    /// gain has nothing to be optimised for.
    #[error("no band grows or decays on the passive track: nothing to optimise")]
    NothingToOptimise,
}

impl GrowthError {
    /// Whether the error is the input's (a parameter, a combination or
    /// the study file), found before any passage, rather than the run's.
    #[must_use]
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            Self::OutOfRange { .. } | Self::Invalid { .. } | Self::Model(_) | Self::File(_)
        )
    }
}
