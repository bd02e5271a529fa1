//! # railwear-paper
//!
//! The reproduction of Vaculín, Valášek & Preumont: the experiments E1 to
//! E7 (MODEL.md section 9) on the `paper` and `extended` model families and
//! their catalogue of built-in scenarios ([`catalogue`]), the
//! claims C1 to C6 measured and checked, the figures, the report, and the
//! calibration of the estimated parameters.

pub mod atomic;
pub mod calibration;
pub mod catalogue;
pub mod claims;
mod experiments;
pub mod figures;
mod report;

pub use atomic::{AtomicFile, write_atomic};
pub use claims::{Claim, ClaimResult, claims, evaluate};
pub use experiments::{ExperimentOptions, Experiments, run_family};
pub use report::{FIGURES, ReproduceError, Reproduction, claims_json, reproduce};
