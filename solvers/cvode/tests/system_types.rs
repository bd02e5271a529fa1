//! One integrator used with several system types.

use railwear_cvode::Cvode;
use railwear_ode::{Integrator, IntegratorCore, OdeSystem, Options};
use railwear_validation::{ForcedOscillator, TwoDofLinear, VanDerPol};

/// One `Cvode` is an `Integrator<S>` for every `S`: initialised with one
/// system and stepped with another of the same dimension, it integrates the
/// one it is given (bitwise the same as a fresh run of that system), and
/// the same value works through `Box<dyn Integrator<dyn OdeSystem>>`.
#[test]
fn systems_of_different_types() {
    let o = ForcedOscillator::default();
    let v = VanDerPol { eps: 1e-3 };
    let options = Options::default().with_tolerances(1e-8, 1e-10);

    let mut mixed = Cvode::new(options.clone());
    mixed.init(&o, 0.0, &VanDerPol::Y0).unwrap();
    mixed.advance_to(&v, 0.5).unwrap();
    let mut plain = Cvode::new(options.clone());
    plain.init(&v, 0.0, &VanDerPol::Y0).unwrap();
    plain.advance_to(&v, 0.5).unwrap();
    assert_eq!(mixed.state(), plain.state());

    let mut boxed: Box<dyn Integrator<dyn OdeSystem>> = Box::new(Cvode::new(options));
    let t2: &dyn OdeSystem = &TwoDofLinear::default();
    boxed.init(t2, 0.0, &TwoDofLinear::default().y0).unwrap();
    boxed.advance_to(t2, 0.01).unwrap();
    assert_eq!(boxed.name(), "cvode");
    assert!(boxed.has_dense_output());
    assert_eq!(boxed.time(), 0.01);
    let exact = TwoDofLinear::default().exact(0.01);
    // Displacement error below 1e-3 of the 1 mm amplitude at rtol 1e-8
    // (accuracy.rs measures ~5e-8 of it at this tolerance).
    assert!((boxed.state()[0] - exact[0]).abs() < 1e-6);
}
