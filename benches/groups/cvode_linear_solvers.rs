//! `cvode_linear_solvers`: CVODE's linear solvers on the stiff 1-D
//! Brusselator ([`Brusselator1d`], band 2), at one tolerance, rtol = atol =
//! 1e-6, with the error against a tight reference (band, rtol = atol =
//! 1e-11) printed beside each time:
//!
//! - `brusselator_200/{dense,band,klu,gmres}`: 100 grid points, 200 states,
//!   where the dense LU is still affordable;
//! - `brusselator_2000/{band,klu,gmres}`: 1 000 grid points, 2 000 states
//!   (dense would take tens of seconds per run; see validation/README.md).
//!
//! `gmres` is SPGMR with CVODE's band preconditioner from the pattern and
//! `J v` from the sparse Jacobian. Each iteration is `init` plus
//! `advance_to` on an integrator built once.
//!
//! ```text
//! cargo bench --bench solvers -- cvode_linear_solvers
//! ```

use std::hint::black_box;
use std::time::Duration;

use criterion::Criterion;
use railwear_methods::{LinearSolver, Method};
use railwear_ode::{Integrator, OdeSystem, Options};
use railwear_validation::{Brusselator1d, max_abs_error, work_counters};

/// rtol and atol of the timed runs.
const TOLERANCE: f64 = 1e-6;

fn run(
    integrator: &mut dyn Integrator<Brusselator1d>,
    b: &Brusselator1d,
) -> Result<(), railwear_ode::OdeError> {
    integrator.init(b, 0.0, &b.initial_state())?;
    integrator.advance_to(b, Brusselator1d::T_END)
}

/// The group (see the module documentation).
pub fn cvode_linear_solvers(c: &mut Criterion) {
    if !crate::common::solvers_group_selected("cvode_linear_solvers") {
        return;
    }
    let mut group = c.benchmark_group("cvode_linear_solvers");
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    for points in [100, 1000] {
        let b = Brusselator1d::new(points);
        let mut reference: Option<Vec<f64>> = None;
        for solver in LinearSolver::ALL {
            if points > 100 && solver == LinearSolver::Dense {
                continue;
            }
            let id = format!("brusselator_{}/{solver}", b.dim());
            let options = Options::default().with_tolerances(TOLERANCE, TOLERANCE);
            let mut integrator = Method::Cvode.build_with::<Brusselator1d>(options, solver);
            let mut reported = false;
            group.bench_function(&id, |bencher| {
                if !reported {
                    let reference = reference.get_or_insert_with(|| {
                        let tight = Options::default().with_tolerances(1e-11, 1e-11);
                        let mut r = Method::Cvode.build_with::<Brusselator1d>(tight, LinearSolver::Band);
                        run(&mut *r, &b).expect("the reference run succeeds");
                        r.state().to_vec()
                    });
                    run(&mut *integrator, &b).expect("the run succeeds");
                    let error = max_abs_error(integrator.state(), reference);
                    eprintln!(
                        "cvode_linear_solvers/{id}: rtol = atol = {TOLERANCE:e}, max abs error {error:.2e}, \
                         [steps, rejected, rhs, jac rhs, jac, setups, newton, newton fails, restarts] {:?}",
                        work_counters(&integrator.statistics())
                    );
                    reported = true;
                }
                bencher.iter(|| {
                    run(&mut *integrator, black_box(&b)).expect("the run succeeds");
                    black_box(integrator.state()[0])
                });
            });
        }
    }
    group.finish();
}
