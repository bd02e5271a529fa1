//! Choose an integration method by value.
//!
//! Every method implements [`Integrator`], so swapping one for another on the
//! same system is one value, a [`Method`]:
//!
//! ```
//! use railwear_methods::Method;
//! use railwear_ode::{Integrator, IntegratorCore, Options};
//! use railwear_validation::ForcedOscillator;
//!
//! let system = ForcedOscillator::default(); // 300 Hz, zeta = 0.05
//! let exact = system.exact(0.01);
//! for method in Method::ALL {
//!     let mut options = Options::default().with_tolerances(1e-7, 1e-9);
//!     if method.needs_fixed_step() {
//!         options = options.with_fixed_step(1e-5);
//!     }
//!     // The only thing that differs between the runs is `method`.
//!     let mut integrator = method.build::<ForcedOscillator>(options);
//!     integrator.init(&system, 0.0, &system.y0).unwrap();
//!     integrator.advance_to(&system, 0.01).unwrap();
//!     let error = (integrator.state()[0] - exact[0]).abs();
//!     // Implicit Euler is first order: its global error over three periods
//!     // at this tolerance is ~5e-3; the higher-order methods are at ~1e-6.
//!     let bound = if method == Method::ImplicitEuler { 2e-2 } else { 1e-4 };
//!     assert!(error < bound, "{method}: {error}");
//! }
//! ```

use std::fmt;
use std::str::FromStr;

use railwear_ode::{Integrator, OdeSystem, Options};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// An integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Classical Runge-Kutta, order 4, fixed step (`Options::fixed_step`).
    Rk4,
    /// Dormand-Prince 5(4), adaptive, with 4th-order dense output.
    Dopri5,
    /// Implicit Euler with Newton on a faer LU; fixed step when
    /// `Options::fixed_step` is set, adaptive otherwise.
    ImplicitEuler,
    /// Radau IIA of order 5 (after Hairer & Wanner's RADAU5), adaptive, with
    /// the collocation polynomial as dense output; dense LU on faer, or
    /// sparse LU for systems that declare a Jacobian pattern.
    Radau5,
    /// SUNDIALS CVODE, variable-order BDF with Newton and a dense LU (needs
    /// the `cvode` feature).
    Cvode,
}

/// A method name that is not one of [`Method::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown integrator `{0}`: expected one of rk4, dopri5, implicit-euler, radau5, cvode")]
pub struct UnknownMethod(pub String);

impl Method {
    /// All methods, in the order the benchmarks list them.
    pub const ALL: [Self; 5] = [
        Self::Rk4,
        Self::Dopri5,
        Self::ImplicitEuler,
        Self::Radau5,
        Self::Cvode,
    ];

    /// The method's name, as the command line spells it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Rk4 => "rk4",
            Self::Dopri5 => "dopri5",
            Self::ImplicitEuler => "implicit-euler",
            Self::Radau5 => "radau5",
            Self::Cvode => "cvode",
        }
    }

    /// Whether this build has the method (CVODE needs the `cvode` feature).
    #[must_use]
    pub fn is_available(self) -> bool {
        self != Self::Cvode || cfg!(feature = "cvode")
    }

    /// Whether the method needs `Options::fixed_step` (RK4 does).
    #[must_use]
    pub fn needs_fixed_step(self) -> bool {
        self == Self::Rk4
    }

    /// A new integrator of this method. Without the `cvode` feature,
    /// [`Method::Cvode`] builds an integrator whose `init` fails with
    /// `OdeError::Unavailable`.
    #[must_use]
    pub fn build<S: OdeSystem + ?Sized>(self, options: Options) -> Box<dyn Integrator<S>> {
        match self {
            Self::Rk4 => Box::new(railwear_rk4::Rk4::new(options)),
            Self::Dopri5 => Box::new(railwear_dopri5::Dopri5::new(options)),
            Self::ImplicitEuler => Box::new(railwear_implicit_euler::ImplicitEuler::new(options)),
            Self::Radau5 => Box::new(railwear_radau5::Radau5::new(options)),
            #[cfg(feature = "cvode")]
            Self::Cvode => Box::new(railwear_cvode::Cvode::new(options)),
            #[cfg(not(feature = "cvode"))]
            Self::Cvode => Box::new(unavailable::Unavailable::new(options)),
        }
    }
}

/// CVODE's linear solver, by the name the command line's `--linear-solver`
/// gives it (available in every build; see `railwear_cvode::CvodeLinearSolver`
/// for the full settings). Only [`Method::Cvode`] uses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinearSolver {
    /// Dense LU (the default).
    #[default]
    Dense,
    /// Band LU, bandwidths from the system's Jacobian pattern (a system with
    /// only a dense Jacobian is one full band).
    Band,
    /// Sparse direct LU by KLU on the system's pattern (needs an analytic
    /// Jacobian, sparse or dense).
    Klu,
    /// Matrix-free GMRES with CVODE's band preconditioner (bandwidths from
    /// the pattern, as for `Band`) and SUNDIALS' default Krylov dimension, 5.
    Gmres,
}

/// A linear solver name that is not one of [`LinearSolver::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown linear solver `{0}`: expected one of dense, band, klu, gmres")]
pub struct UnknownLinearSolver(pub String);

impl LinearSolver {
    /// All linear solvers.
    pub const ALL: [Self; 4] = [Self::Dense, Self::Band, Self::Klu, Self::Gmres];

    /// The name, as the command line spells it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Dense => "dense",
            Self::Band => "band",
            Self::Klu => "klu",
            Self::Gmres => "gmres",
        }
    }

    #[cfg(feature = "cvode")]
    fn cvode(self) -> railwear_cvode::CvodeLinearSolver {
        use railwear_cvode::{Bandwidths, CvodeLinearSolver, GmresPreconditioner};
        match self {
            Self::Dense => CvodeLinearSolver::Dense,
            Self::Band => CvodeLinearSolver::Band {
                bandwidths: Bandwidths::FromPattern,
            },
            Self::Klu => CvodeLinearSolver::Klu,
            Self::Gmres => CvodeLinearSolver::Gmres {
                preconditioner: GmresPreconditioner::Band,
                bandwidths: Bandwidths::FromPattern,
                max_krylov: 0,
            },
        }
    }
}

impl fmt::Display for LinearSolver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for LinearSolver {
    type Err = UnknownLinearSolver;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownLinearSolver(s.to_string()))
    }
}

impl Method {
    /// As [`build`](Self::build), with CVODE's linear solver
    /// `linear_solver` (which the other methods, having no linear solver
    /// of this kind, ignore).
    ///
    /// ```
    /// use railwear_methods::{LinearSolver, Method};
    /// use railwear_ode::{Integrator, Options};
    /// use railwear_validation::Brusselator1d;
    ///
    /// let b = Brusselator1d::new(500); // 1000 states, band 2
    /// let mut cvode = Method::Cvode.build_with::<Brusselator1d>(Options::default(), LinearSolver::Klu);
    /// cvode.init(&b, 0.0, &b.initial_state()).unwrap();
    /// cvode.advance_to(&b, 1.0).unwrap();
    /// # #[cfg(feature = "cvode")]
    /// assert!(cvode.statistics().steps > 0);
    /// ```
    #[must_use]
    pub fn build_with<S: OdeSystem + ?Sized>(
        self,
        options: Options,
        linear_solver: LinearSolver,
    ) -> Box<dyn Integrator<S>> {
        self.build_bdf(
            options,
            BdfSettings {
                linear_solver,
                ..BdfSettings::default()
            },
        )
    }

    /// As [`build`](Self::build), with CVODE's settings `bdf` (linear
    /// solver, order cap, stability limit detection), which the other
    /// methods ignore.
    #[must_use]
    pub fn build_bdf<S: OdeSystem + ?Sized>(
        self,
        options: Options,
        bdf: BdfSettings,
    ) -> Box<dyn Integrator<S>> {
        match self {
            #[cfg(feature = "cvode")]
            Self::Cvode => Box::new(railwear_cvode::Cvode::with_settings(
                options,
                railwear_cvode::CvodeSettings::default()
                    .with_linear_solver(bdf.linear_solver.cvode())
                    .with_max_order(bdf.max_order.unwrap_or(MAX_BDF_ORDER))
                    .with_stability_limit_detection(bdf.stability_limit_detection),
            )),
            _ => {
                let _ = bdf;
                self.build(options)
            }
        }
    }
}

/// The largest BDF order CVODE implements.
pub const MAX_BDF_ORDER: u32 = 5;

/// CVODE's settings beyond the shared [`Options`], available in every
/// build (the other methods have no use for them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BdfSettings {
    /// The Newton iteration's linear solver (default dense).
    pub linear_solver: LinearSolver,
    /// The largest BDF order, 1 to [`MAX_BDF_ORDER`] (`None`: 5). Orders 3
    /// to 5 are not A-stable: lightly damped high-frequency modes (the
    /// flexible track's) hold a high-order step far below what accuracy
    /// needs; a cap of 2 keeps BDF A-stable.
    pub max_order: Option<u32>,
    /// CVODE's BDF stability limit detection (`CVodeSetStabLimDet`): lowers
    /// the order when it detects that instability.
    pub stability_limit_detection: bool,
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMethod(s.to_string()))
    }
}

#[cfg(not(feature = "cvode"))]
mod unavailable {
    use railwear_ode::{
        Bookkeeping, Integrator, IntegratorCore, OdeError, OdeSystem, Options, Step,
    };

    /// Stands in for CVODE in a build without SUNDIALS: every call fails.
    pub struct Unavailable {
        book: Bookkeeping,
    }

    impl Unavailable {
        pub fn new(options: Options) -> Self {
            Self {
                book: Bookkeeping::new("cvode", false, options),
            }
        }
    }

    impl IntegratorCore for Unavailable {
        fn bookkeeping(&self) -> &Bookkeeping {
            &self.book
        }
        fn set_stop_times(&mut self, _: &[f64]) -> Result<(), OdeError> {
            Err(OdeError::Unavailable("cvode"))
        }
        fn time(&self) -> f64 {
            0.0
        }
        fn interpolate(&self, _: f64, _: &mut [f64]) -> Result<(), OdeError> {
            Err(OdeError::Unavailable("cvode"))
        }
    }

    impl<S: OdeSystem + ?Sized> Integrator<S> for Unavailable {
        fn init(&mut self, _: &S, _: f64, _: &[f64]) -> Result<(), OdeError> {
            Err(OdeError::Unavailable("cvode"))
        }
        fn step(&mut self, _: &S, _: f64) -> Result<Step, OdeError> {
            Err(OdeError::Unavailable("cvode"))
        }
        fn restart(&mut self, _: &S) -> Result<(), OdeError> {
            Err(OdeError::Unavailable("cvode"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>().unwrap(), m);
        }
        let e = "rk45".parse::<Method>().unwrap_err();
        assert!(e.to_string().contains("rk45"));
        for l in LinearSolver::ALL {
            assert_eq!(l.name().parse::<LinearSolver>().unwrap(), l);
        }
        assert!("lu".parse::<LinearSolver>().is_err());
    }

    /// Every linear solver through `build_with` gives CVODE's answer on a
    /// small system with only a dense Jacobian (band: one full band; KLU:
    /// the dense pattern), to the accuracy the dense path reaches (the
    /// forced oscillator's 300 Hz mode over 10 ms at rtol 1e-7: within
    /// 1e-4 of the closed form, the bound of the crate's doc example).
    #[cfg(feature = "cvode")]
    #[test]
    fn every_linear_solver_is_reachable_through_build_with() {
        use railwear_validation::ForcedOscillator;
        let system = ForcedOscillator::default();
        let exact = system.exact(0.01);
        for l in LinearSolver::ALL {
            let options = Options::default().with_tolerances(1e-7, 1e-9);
            let mut cvode = Method::Cvode.build_with::<ForcedOscillator>(options, l);
            cvode.init(&system, 0.0, &system.y0).unwrap();
            cvode.advance_to(&system, 0.01).unwrap();
            let error = (cvode.state()[0] - exact[0]).abs();
            assert!(error < 1e-4, "{l}: {error}");
        }
    }

    /// The BDF order cap reaches CVODE through `build_bdf`, and does what
    /// the flexible track's benchmark found (`benches/groups/flexible_e4.rs`:
    /// 12 159 steps at the default orders against 594 capped at 2 on the
    /// first 10 ms): a lightly damped fast mode (50 kHz, zeta 0.01;
    /// eigenvalues at 89.4°, outside BDF3-5's stability sectors), not
    /// excited (the run starts on the particular solution of a slow 50 Hz
    /// forcing), holds the default orders' step near its instability lobe,
    /// while orders capped at 2 (A-stable) take the steps the slow
    /// solution needs. Measured at rtol 1e-4 over 20 ms: 10 056 steps
    /// against 307 (33x); asserted > 10x. Both within 1e-2 of the closed
    /// form (unit amplitude).
    #[cfg(feature = "cvode")]
    #[test]
    fn a_bdf_order_cap_of_two_frees_cvode_from_a_lightly_damped_fast_mode() {
        use railwear_validation::ForcedOscillator;
        let omega = 2.0 * std::f64::consts::PI * 50e3;
        let mut system = ForcedOscillator {
            omega,
            zeta: 0.01,
            force: omega * omega,
            forcing_omega: 2.0 * std::f64::consts::PI * 50.0,
            y0: [0.0, 0.0],
        };
        // Start on the particular solution (the fast mode not excited, as
        // the track's element modes are barely excited by the wheel).
        let (w, wf) = (omega, system.forcing_omega);
        let (detune, damp) = (w * w - wf * wf, 2.0 * system.zeta * w * wf);
        let det = detune * detune + damp * damp;
        system.y0 = [system.force * detune / det, system.force * damp / det * wf];
        let t_end = 0.02;
        let exact = system.exact(t_end);
        let steps = |max_order: Option<u32>| {
            let options = Options::default().with_tolerances(1e-4, 1e-6);
            let bdf = BdfSettings {
                max_order,
                ..BdfSettings::default()
            };
            let mut cvode = Method::Cvode.build_bdf::<ForcedOscillator>(options, bdf);
            cvode.init(&system, 0.0, &system.y0).unwrap();
            cvode.advance_to(&system, t_end).unwrap();
            let error = (cvode.state()[0] - exact[0]).abs();
            assert!(error < 1e-2, "max order {max_order:?}: error {error}");
            cvode.statistics().steps
        };
        let (default, capped) = (steps(None), steps(Some(2)));
        eprintln!("default orders {default} steps, capped at 2 {capped} steps");
        assert!(
            default > 10 * capped,
            "default orders {default} steps, capped at 2 {capped} steps"
        );
    }
}
