//! # railwear
//!
//! Wheelset/track interaction, rail corrugation and the semi-active track
//! (Vaculín, Valášek & Preumont). This facade re-exports the workspace's
//! crates:
//!
//! - [`ode`]: the system trait, the integrator interface, options, statistics;
//! - [`methods`]: pick an integrator by value (RK4, Dormand-Prince, implicit
//!   Euler, SUNDIALS CVODE);
//! - [`model`]: the wheelset/track plant, its components and presets;
//! - [`sim`]: scenarios, runs with wear summaries, the optimisation of a
//!   semi-active track's gain (the paper's built-in scenarios are
//!   `railwear_paper::catalogue`'s);
//! - [`mcs`]: Multilevel Coordinate Search.
//!
//! ```
//! use railwear::model::{Plant, presets};
//! use railwear::methods::Method;
//! use railwear::ode::{Integrator, Options};
//!
//! let plant = Plant::new(&presets::paper()).unwrap();
//! let mut integrator = Method::Dopri5.build::<Plant>(Options::default().with_rtol(1e-6));
//! integrator.init(&plant, 0.0, &plant.equilibrium(0.0).unwrap()).unwrap();
//! integrator.advance_to(&plant, 0.01).unwrap();
//! assert!(integrator.time() == 0.01);
//! ```

pub use railwear_mcs as mcs;
pub use railwear_methods as methods;
pub use railwear_model as model;
pub use railwear_ode as ode;
pub use railwear_sim as sim;

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
