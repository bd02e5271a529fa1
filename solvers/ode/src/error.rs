//! The error type shared by every integrator.

use thiserror::Error;

use crate::RhsError;

/// Why an integration could not be set up or could not continue.
///
/// Every variant that happens during integration names the time `t` \[s\] the
/// integrator had reached.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum OdeError {
    /// The system has dimension 0.
    #[error("the system has dimension 0; it needs at least one state")]
    ZeroDimension,
    /// The initial state's length differs from the system's dimension
    /// (at [`Integrator::init`](crate::Integrator::init)).
    #[error("initial state has length {got}, the system has dimension {expected}")]
    InitialStateLength {
        /// The system's dimension.
        expected: usize,
        /// The length of the initial state given.
        got: usize,
    },
    /// The system passed to a step or restart has another dimension than the
    /// one the integrator was initialised with.
    #[error(
        "the system has dimension {got}, the integrator was initialised with dimension {expected}"
    )]
    DimensionChanged {
        /// The dimension at [`Integrator::init`](crate::Integrator::init).
        expected: usize,
        /// The system's dimension now.
        got: usize,
    },
    /// An output buffer (of [`IntegratorCore::interpolate`](crate::IntegratorCore::interpolate),
    /// for example) does not have the system's dimension.
    #[error("output buffer has length {got}, the system has dimension {expected}")]
    BufferLength {
        /// The system's dimension.
        expected: usize,
        /// The length of the buffer given.
        got: usize,
    },
    /// A component of the initial state is NaN or infinite.
    #[error("initial state component {index} is {}, it must be finite", Readable(*.value))]
    NonFiniteState {
        /// Index of the offending component.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The initial time is NaN or infinite.
    #[error("initial time {} is not finite", Readable(*.t0))]
    NonFiniteTime {
        /// The time given \[s\].
        t0: f64,
    },
    /// An option is outside its valid range.
    #[error("option `{name}` = {} is invalid: expected {valid}", Readable(*.value))]
    InvalidOption {
        /// Field name in [`Options`](crate::Options).
        name: &'static str,
        /// The value given.
        value: f64,
        /// The valid range, in words.
        valid: &'static str,
    },
    /// A per-component absolute tolerance of the wrong length.
    #[error("option `atol` has {got} components, the system has dimension {expected}")]
    AtolLength {
        /// The system's dimension.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The method needs an option that was not given.
    #[error("{method} needs option `{name}`")]
    MissingOption {
        /// The integrator's name.
        method: &'static str,
        /// Field name in [`Options`](crate::Options).
        name: &'static str,
    },
    /// The target time lies before the current time.
    #[error("end time {} lies before the current time {}", Readable(*.t_end), Readable(*.t))]
    EndBeforeStart {
        /// The current time \[s\].
        t: f64,
        /// The requested end time \[s\].
        t_end: f64,
    },
    /// The stop times are not finite and strictly increasing.
    #[error("stop time #{index} = {} is not finite and greater than the one before it", Readable(*.value))]
    StopTimesNotIncreasing {
        /// Index into the list given.
        index: usize,
        /// The offending value \[s\].
        value: f64,
    },
    /// Output times are not finite and non-decreasing.
    #[error("output time #{index} = {} is not finite and at least the one before it", Readable(*.value))]
    OutputTimesNotIncreasing {
        /// Index into the list given.
        index: usize,
        /// The offending value \[s\].
        value: f64,
    },
    /// A step or interpolation was asked for before [`Integrator::init`](crate::Integrator::init).
    #[error("the integrator has not been initialised")]
    NotInitialised,
    /// Interpolation outside the last step.
    #[error("cannot interpolate at t = {}: the last step covers [{}, {}]", Readable(*.t), Readable(*.t_lo), Readable(*.t_hi))]
    InterpolationOutOfRange {
        /// The requested time \[s\].
        t: f64,
        /// Start of the last step \[s\].
        t_lo: f64,
        /// End of the last step \[s\].
        t_hi: f64,
    },
    /// The right-hand side failed and the method could not recover by shrinking the step.
    #[error("right-hand side failed at t = {}: {source}", Readable(*.t))]
    RhsFailed {
        /// The time reached \[s\].
        t: f64,
        /// What the system reported.
        source: RhsError,
    },
    /// The step budget [`Options::max_steps`](crate::Options::max_steps) was used up.
    #[error("step budget of {max_steps} steps exceeded at t = {}", Readable(*.t))]
    StepBudgetExceeded {
        /// The time reached \[s\].
        t: f64,
        /// The budget.
        max_steps: u64,
    },
    /// The step size fell below the minimum (or below round-off).
    #[error("step size {} fell below the minimum {} at t = {}", Readable(*.h), Readable(*.h_min), Readable(*.t))]
    StepSizeTooSmall {
        /// The time reached \[s\].
        t: f64,
        /// The step size that was rejected \[s\].
        h: f64,
        /// The smallest admissible step \[s\].
        h_min: f64,
    },
    /// Newton's iteration did not converge and the step could not be reduced further.
    #[error("Newton iteration failed to converge at t = {} (step {})", Readable(*.t), Readable(*.h))]
    NewtonFailed {
        /// The time reached \[s\].
        t: f64,
        /// The last step size tried \[s\].
        h: f64,
    },
    /// The iteration matrix was singular.
    #[error("singular iteration matrix at t = {}", Readable(*.t))]
    SingularMatrix {
        /// The time reached \[s\].
        t: f64,
    },
    /// A dense iteration matrix was asked for a system too large for one
    /// (it would hold `dim * dim` values): declare a sparse Jacobian pattern
    /// or choose a sparse linear solver.
    #[error(
        "{method}: a dense {dim} x {dim} iteration matrix is refused (at most {limit} states); declare a Jacobian pattern for the sparse path"
    )]
    DenseTooLarge {
        /// The integrator's name.
        method: &'static str,
        /// The system's dimension.
        dim: usize,
        /// The largest dimension the dense path accepts.
        limit: usize,
    },
    /// The system's sparsity pattern does not fit the system.
    #[error("Jacobian pattern at t = {}: {reason}", Readable(*.t))]
    InvalidPattern {
        /// The time the pattern was read at \[s\].
        t: f64,
        /// What is wrong with it.
        reason: String,
    },
    /// A SUNDIALS routine returned an error code.
    #[error("SUNDIALS {routine} returned {flag_name} ({flag}) at t = {}", Readable(*.t))]
    Sundials {
        /// The routine that failed.
        routine: &'static str,
        /// The flag's name, from `CVodeGetReturnFlagName`.
        flag_name: String,
        /// The numeric return code.
        flag: i32,
        /// The time reached \[s\].
        t: f64,
    },
    /// A linear solver needs something the system does not provide (a
    /// Jacobian pattern, an analytic Jacobian).
    #[error("{solver} needs {needs}")]
    LinearSolverNeeds {
        /// The linear solver (or preconditioner).
        solver: &'static str,
        /// What it needs, naming the `OdeSystem` method that provides it.
        needs: &'static str,
    },
    /// A method is not available in this build (for example CVODE without the `cvode` feature).
    #[error("integrator `{0}` is not available in this build")]
    Unavailable(&'static str),
}

/// A number for an error message: as written for everyday magnitudes
/// (`15`, `0.001`), in scientific notation for tiny and huge ones (`1e-300`
/// rather than 300 digits), each the shortest that reads back the same.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readable(pub f64);

impl std::fmt::Display for Readable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || (1e-4..1e16).contains(&a) || !a.is_finite() {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}
