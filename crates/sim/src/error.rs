//! The simulation layer's error type.

use std::path::PathBuf;

use railwear_model::ModelError;
use railwear_ode::OdeError;
use thiserror::Error;

/// Why a scenario could not be loaded or run.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SimError {
    /// The model's parameters are invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The integrator failed or was misconfigured.
    #[error("integration failed: {0}")]
    Ode(#[from] OdeError),
    /// A run setting is out of range.
    #[error("`{key}` = {} is out of range: expected {valid}", railwear_model::Readable(*value))]
    Run {
        /// Setting path, such as `run.duration`.
        key: &'static str,
        /// The value given.
        value: f64,
        /// The valid range, in words.
        valid: &'static str,
    },
    /// A run setting that is invalid for a reason a range cannot say: a
    /// combination of settings, or a size past its limit.
    #[error("`{key}`: {message}")]
    Setting {
        /// Setting path, such as `run.integrator.step`.
        key: &'static str,
        /// What is wrong and what to give instead.
        message: String,
    },
    /// A scenario name that is neither a built-in scenario nor a file.
    #[error("unknown scenario `{name}`: not a file, and not one of: {known}")]
    UnknownScenario {
        /// The name given.
        name: String,
        /// The built-in names.
        known: String,
    },
    /// A scenario file that is not valid TOML for a scenario.
    #[error("scenario file {}: {message}", path.display())]
    ScenarioFile {
        /// The file.
        path: PathBuf,
        /// The parser's message (names the key and the line).
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The solution blew up: an output is no longer finite (a fixed step
    /// too large for the dynamics, for example).
    #[error(
        "the run diverged at t = {t} s: output `{output}` is not finite (try a smaller step or tolerance)"
    )]
    Diverged {
        /// Time \[s\].
        t: f64,
        /// The first non-finite output.
        output: String,
    },
    /// The solution left the physically possible range (see
    /// [`DivergenceBounds`](crate::DivergenceBounds)): an unstable fixed
    /// step, or a tolerance too loose for the dynamics.
    #[error(
        "the run diverged at t = {t} s: output `{output}` = {value:e} is past its bound {bound:e} \
         ({what}); use a smaller step (--dt), a tighter tolerance (--rtol), or an adaptive \
         method (--integrator dopri5 or cvode)"
    )]
    BlewUp {
        /// Time \[s\].
        t: f64,
        /// The output past its bound.
        output: &'static str,
        /// Its value.
        value: f64,
        /// The bound it passed.
        bound: f64,
        /// What the bound is, in words.
        what: &'static str,
    },
    /// The optimiser rejected its settings (bounds, budget).
    #[error("optimiser: {0}")]
    Optimiser(#[from] railwear_mcs::McsError),
    /// The flexible track is too short for the run: the wheel's path must
    /// keep [`END_MARGIN_BAYS`](crate::END_MARGIN_BAYS) bays from each end.
    #[error(
        "`track.flexible.bays` = {bays} is too few for the run: the wheel travels {distance} m \
         (run.duration x speed), which needs at least {needed} bays (the path plus \
         {margin} bays at each end); give more bays or a shorter run.duration",
        margin = crate::END_MARGIN_BAYS
    )]
    FlexibleTrackTooShort {
        /// Bays of the track.
        bays: usize,
        /// Bays needed.
        needed: usize,
        /// Distance the wheel travels \[m\].
        distance: f64,
    },
    /// A dense-matrix integrator asked for a plant too large for it.
    #[error(
        "`run.integrator.method` = {method} would factor a dense {states} x {states} matrix \
         (more than {max} states are refused): use radau5 or implicit-euler (sparse LU), cvode with \
         --linear-solver klu, band or gmres, or an explicit method (dopri5, rk4)"
    )]
    DenseTooLarge {
        /// The integrator.
        method: &'static str,
        /// States of the plant.
        states: usize,
        /// Largest number of states allowed on the dense path.
        max: usize,
    },
    /// An observer (such as an output writer) stopped the run.
    #[error("{0}")]
    Observer(String),
}

impl SimError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, e: &std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            message: e.to_string(),
        }
    }
}
