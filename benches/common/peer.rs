//! The peer: diffsol 0.19's implicit integrators (BDF, and the SDIRK
//! family's TR-BDF2 and ESDIRK34; faer dense matrices and LU) on
//! railwear's plants, the lumped one and the flexible track's
//! ([`ScenarioPlant`]).
//!
//! The plant's right-hand side and Jacobian go into diffsol's closure-based
//! problem builder ([`OdeBuilder::rhs_implicit`]). That builder takes the
//! Jacobian as its *action* `J v`, and assembles the matrix from `n`
//! actions on the unit vectors; the action closure therefore caches the
//! plant's Jacobian for the last `(t, y)` it saw, so that one assembly costs
//! one Jacobian, not `n`: the analytic one where the plant has it (the
//! lumped plant), else forward differences by
//! [`FiniteDifferenceJacobian`] (`n + 1` right-hand sides, the increments
//! CVODE's difference quotients use; the modal plant, as Radau5 and CVODE
//! difference it). A plant with a sparse analytic Jacobian (the full FE
//! plant) goes through diffsol's sparse path instead (`FaerSparseMat`,
//! `FaerSparseLU`): diffsol finds the pattern once by probing the action
//! and assembles by colouring from it, so the action multiplies by the
//! union of the patterns the run meets ([`Superset`]), and the assembly is
//! one action per colour.
//!
//! The right-hand side jumps (lumped segment boundaries) or changes slope
//! (the flexible track's node crossings) at the plant's
//! [`stop_times`](ScenarioPlant::stop_times). They are handled as the own
//! integrators handle them (`railwear_ode`'s stop times): diffsol's stop
//! time ([`OdeSolverMethod::set_stop_time`]) is armed at the next one, the
//! evaluations at or after it are on the left branch
//! ([`OdeSystem::rhs_left`]), and after landing on it the solver is
//! restarted there: the state's `dy` is set to the right branch's
//! derivative through [`OdeSolverMethod::state_mut`], which makes diffsol's
//! BDF start again at order 1 from it (and the SDIRK methods' explicit
//! first stage use it); the Jacobian cache is dropped.
//!
//! [`run`] does what `railwear_sim::run_plant` (`run_flexible` on the
//! flexible track) does for the own methods: the plant is built from the
//! spec, the irregularity tabulated over the run, the run starts from the
//! static equilibrium, and the solution is sampled every `output_spacing`
//! (diffsol steps freely and interpolates, as the own dense-output methods
//! do), each sample's outputs evaluated and the window's statistics and
//! spectra formed. [`run_built`] does the same from a built plant.

use std::cell::{Cell, RefCell};
use std::collections::HashMap;

use diffsol::{
    FaerLU, FaerMat, FaerSparseLU, FaerSparseMat, FaerVec, OdeBuilder, OdeEquations,
    OdeSolverMethod, OdeSolverStopReason, Vector,
};
use railwear_model::measures::{Spectrum, WindowAccumulator};
use railwear_model::{NamedSignals, Plant};
use railwear_ode::{Branch, FiniteDifferenceJacobian, OdeSystem, SparsityPattern};
use railwear_sim::{RunSpec, SHORT_WAVES, Scenario, ScenarioPlant};

use super::{Outcome, Work, timed};

/// Which of diffsol's implicit integrators runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Variable-order (1-5) BDF ([`OdeSolverProblem::bdf`](diffsol::OdeSolverProblem::bdf)).
    Bdf,
    /// TR-BDF2, a second-order ESDIRK (`tr_bdf2`).
    TrBdf2,
    /// ESDIRK34, a third-order ESDIRK with four stages (`esdirk34`).
    Esdirk34,
}

impl Method {
    /// Short name for ids and reports: `bdf`, `tr_bdf2`, `esdirk34`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Bdf => "bdf",
            Self::TrBdf2 => "tr_bdf2",
            Self::Esdirk34 => "esdirk34",
        }
    }
}

/// The last Jacobian the action closure evaluated, and where: dense
/// column-major, or the values of [`Superset::pattern`].
struct JacobianCache {
    t: f64,
    y: Vec<f64>,
    jac: Vec<f64>,
    valid: bool,
}

/// The sparse Jacobian of a plant whose pattern moves (the full FE plant's
/// contact block follows the wheel from element to element): the union of
/// every pattern the run meets, each filled analytically
/// ([`OdeSystem::sparse_jacobian`]) and scattered into it. The action
/// multiplies by every stored entry, zeros included, so diffsol's NaN
/// probe of the action at `(y0, t0)` finds the union, and its coloured
/// assembly from that pattern is exact at every element.
struct Superset {
    /// The union of the patterns.
    pattern: SparsityPattern,
    /// Per pattern key: the plant's pattern, and where each of its entries
    /// sits in [`Self::pattern`].
    parts: HashMap<u64, (SparsityPattern, Vec<usize>)>,
    /// The plant's values on one part's pattern.
    scratch: Vec<f64>,
}

impl Superset {
    /// The union of the patterns at `0`, at `t_end`, at each stop time and
    /// inside each interval between them (every element the wheel is on).
    fn of(plant: &ScenarioPlant, stops: &[f64], t_end: f64) -> Result<Self, String> {
        let n = plant.dim();
        let mut times = vec![0.0];
        let mut previous = 0.0;
        for &t in stops.iter().chain([t_end].iter()) {
            times.extend([0.5 * (previous + t), t]);
            previous = t;
        }
        let mut parts = HashMap::new();
        let mut entries = Vec::new();
        for t in times {
            let key = plant.jacobian_pattern_key(t);
            if parts.contains_key(&key) {
                continue;
            }
            let part = plant
                .jacobian_pattern(t)
                .ok_or_else(|| format!("no Jacobian pattern at t = {t:.6e} s"))?;
            entries.extend(Self::entries(&part));
            parts.insert(key, (part, Vec::new()));
        }
        let pattern = SparsityPattern::from_entries(n, &entries).map_err(|e| e.to_string())?;
        let mut largest = 0;
        for (part, map) in parts.values_mut() {
            *map = Self::entries(part)
                .map(|(r, c)| pattern.position(r, c).expect("the union holds every part"))
                .collect();
            largest = largest.max(part.nnz());
        }
        Ok(Self {
            pattern,
            parts,
            scratch: vec![0.0; largest],
        })
    }

    /// `(row, column)` of each entry of `p`, in its storage order.
    fn entries(p: &SparsityPattern) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..p.dim()).flat_map(move |c| {
            (p.col_starts()[c]..p.col_starts()[c + 1]).map(move |k| (p.row_indices()[k], c))
        })
    }

    /// The plant's Jacobian at `(t, y)` into `values` (on [`Self::pattern`]).
    fn fill(&mut self, plant: &ScenarioPlant, t: f64, y: &[f64], values: &mut [f64]) -> bool {
        let Some((part, map)) = self.parts.get(&plant.jacobian_pattern_key(t)) else {
            return false;
        };
        let small = &mut self.scratch[..part.nnz()];
        if plant.sparse_jacobian(t, y, small).is_err() {
            return false;
        }
        values.fill(0.0);
        for (&k, &v) in map.iter().zip(small.iter()) {
            values[k] = v;
        }
        true
    }

    /// `out = J v` over every stored entry (zeros too: see the type).
    fn mul(&self, values: &[f64], v: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        let (starts, rows) = (self.pattern.col_starts(), self.pattern.row_indices());
        for (c, vc) in v.iter().enumerate() {
            for k in starts[c]..starts[c + 1] {
                out[rows[k]] += values[k] * vc;
            }
        }
    }
}

/// One full run of `scenario` by diffsol's `method` at relative tolerance
/// `rtol` (absolute tolerances `rtol` times the plant's state scales, as
/// for the own methods), timed in thread CPU seconds.
///
/// # Errors
/// A plant that does not build, a failed right-hand side, or a failure of
/// diffsol, as text.
pub fn run(scenario: &Scenario, method: Method, rtol: f64) -> Result<Outcome, String> {
    let (result, seconds) = timed(|| run_untimed(scenario, method, rtol));
    result.map(|(max, mean, work)| Outcome {
        max,
        mean,
        work,
        seconds,
    })
}

/// [`run`] without the clock: `(window max |w| [N], window mean |w| [N], work)`.
///
/// # Errors
/// As [`run`].
pub fn run_untimed(
    scenario: &Scenario,
    method: Method,
    rtol: f64,
) -> Result<(f64, f64, Work), String> {
    scenario.validate_run().map_err(|e| e.to_string())?;
    let plant = if scenario.model.track.flexible.is_some() {
        // Tabulates the irregularity over the run itself.
        ScenarioPlant::new(scenario).map_err(|e| e.to_string())?
    } else {
        // As run_plant: the irregularity tabulated over the samples.
        let run = &scenario.run;
        let plant = Plant::new(&scenario.model).map_err(|e| e.to_string())?;
        let (n_samples, dt, _) = sampling(plant.speed(), run);
        ScenarioPlant::Lumped(Box::new(
            plant
                .tabulated_for_samples(dt, 0..n_samples)
                .map_err(|e| e.to_string())?,
        ))
    };
    run_built(&plant, &scenario.run, method, rtol)
}

/// `(samples, output interval [s], end time [s])` of a run at `speed`, as
/// `run_plant` makes them.
fn sampling(speed: f64, run: &RunSpec) -> (usize, f64, f64) {
    let n_samples = (run.duration * speed / run.output_spacing + 1e-9).floor() as usize + 1;
    let dt = run.output_spacing / speed;
    (n_samples, dt, (n_samples - 1) as f64 * dt)
}

/// The run of [`run_untimed`] from a built plant (its irregularity already
/// tabulated), as `railwear_sim::run_built` runs the own methods.
///
/// # Errors
/// As [`run`].
pub fn run_built(
    plant: &ScenarioPlant,
    run: &RunSpec,
    method: Method,
    rtol: f64,
) -> Result<(f64, f64, Work), String> {
    let (_, _, t_end) = sampling(plant.speed(), run);
    let n = plant.dim();
    let y0 = plant.equilibrium(0.0).map_err(|e| e.to_string())?;
    let atol: Vec<f64> = plant.state_scales().iter().map(|s| rtol * s).collect();
    // The analytic Jacobian where the plant has one, else differences.
    let analytic = plant.has_jacobian();

    // A stop time at the last sample is no stop: the run ends there.
    let stops: Vec<f64> = plant
        .stop_times(0.0, t_end)
        .into_iter()
        .filter(|&t| t < t_end * (1.0 - 1e-12))
        .collect();
    // Evaluations at or after it are on the left branch.
    let left_from = Cell::new(stops.first().copied().unwrap_or(f64::INFINITY));
    let rhs_calls = Cell::new(0u64);
    let jac_evals = Cell::new(0u64);
    let rhs_failed = Cell::new(false);
    let eval = |t: f64, x: &[f64], dydt: &mut [f64]| {
        rhs_calls.set(rhs_calls.get() + 1);
        if t >= left_from.get() {
            plant.rhs_left(t, x, dydt)
        } else {
            plant.rhs(t, x, dydt)
        }
    };
    // A sparse analytic Jacobian goes through diffsol's sparse path (faer's
    // sparse LU) on the union of its patterns; else a dense one.
    let superset = if plant.has_sparse_jacobian() {
        Some(RefCell::new(Superset::of(plant, &stops, t_end)?))
    } else {
        None
    };
    let stored = superset
        .as_ref()
        .map_or(n * n, |s| s.borrow().pattern.nnz());
    let cache = RefCell::new(JacobianCache {
        t: f64::NAN,
        y: vec![0.0; n],
        jac: vec![0.0; stored],
        valid: false,
    });
    let fd = RefCell::new((FiniteDifferenceJacobian::new(n), vec![0.0; n], vec![0.0; n]));
    let rhs = |x: &[f64], _p: &[f64], t: f64, dydt: &mut [f64]| {
        if eval(t, x, dydt).is_err() {
            // diffsol's closures cannot fail: NaN makes the step fail.
            rhs_failed.set(true);
            dydt.fill(f64::NAN);
        }
    };
    let jac_action = |x: &[f64], _p: &[f64], t: f64, v: &[f64], out: &mut [f64]| {
        let mut c = cache.borrow_mut();
        if !(c.valid && c.t == t && c.y == x) {
            jac_evals.set(jac_evals.get() + 1);
            c.valid = if let Some(sup) = &superset {
                sup.borrow_mut().fill(plant, t, x, &mut c.jac)
            } else if analytic {
                plant.jacobian(t, x, &mut c.jac).is_ok()
            } else {
                let branch = if t >= left_from.get() {
                    Branch::Left
                } else {
                    Branch::Right
                };
                let (fdj, f0, weights) = &mut *fd.borrow_mut();
                // The error weights scale the increments, as the own methods'.
                for ((w, xi), a) in weights.iter_mut().zip(x).zip(&atol) {
                    *w = 1.0 / (rtol * xi.abs() + a);
                }
                eval(t, x, f0).is_ok()
                    && fdj
                        .compute(plant, branch, t, x, f0, weights, &mut c.jac)
                        .inspect(|&calls| rhs_calls.set(rhs_calls.get() + calls))
                        .is_ok()
            };
            c.t = t;
            c.y.copy_from_slice(x);
        }
        if !c.valid {
            out.fill(f64::NAN);
            return;
        }
        if let Some(sup) = &superset {
            sup.borrow().mul(&c.jac, v, out);
            return;
        }
        // Column-major: out = J v.
        out.fill(0.0);
        for (j, vj) in v.iter().enumerate() {
            if *vj != 0.0 {
                for (o, a) in out.iter_mut().zip(&c.jac[j * n..(j + 1) * n]) {
                    *o += a * vj;
                }
            }
        }
    };
    let init = |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&y0);
    let driver = Driver {
        plant,
        run,
        stops: &stops,
        t_end,
        left_from: &left_from,
        rhs_failed: &rhs_failed,
        restart: &|t: f64, y: &[f64], dy: &mut [f64]| {
            cache.borrow_mut().valid = false;
            rhs_calls.set(rhs_calls.get() + 1);
            plant.rhs(t, y, dy).map_err(|e| e.to_string())
        },
    };
    // The same closures on either matrix type, with its LU.
    macro_rules! solve_with {
        ($matrix:ty, $lu:ty) => {{
            let mut problem = OdeBuilder::<$matrix>::new()
                .t0(0.0)
                .rtol(rtol)
                .atol(atol.clone())
                .rhs_implicit(&rhs, &jac_action)
                .init(&init, n)
                .build()
                .map_err(|e| format!("diffsol problem: {e}"))?;
            problem.ode_options.max_number_timesteps = 10_000_000;
            match method {
                Method::Bdf => driver.drive(
                    problem
                        .bdf::<$lu>()
                        .map_err(|e| format!("diffsol BDF: {e}"))?,
                ),
                Method::TrBdf2 => driver.drive(
                    problem
                        .tr_bdf2::<$lu>()
                        .map_err(|e| format!("diffsol TR-BDF2: {e}"))?,
                ),
                Method::Esdirk34 => driver.drive(
                    problem
                        .esdirk34::<$lu>()
                        .map_err(|e| format!("diffsol ESDIRK34: {e}"))?,
                ),
            }
        }};
    }
    let (max, mean, mut work) = if superset.is_some() {
        solve_with!(FaerSparseMat<f64>, FaerSparseLU<f64>)
    } else {
        solve_with!(FaerMat<f64>, FaerLU<f64>)
    }?;
    work.rhs = rhs_calls.get();
    work.jacobians = jac_evals.get();
    Ok((max, mean, work))
}

/// The right branch's derivative `dy = f(t, y)` at a stop time, the
/// restart's (it also drops the Jacobian cache).
type Restart<'r> = dyn Fn(f64, &[f64], &mut [f64]) -> Result<(), String> + 'r;

/// What stepping a diffsol solver through a run needs, whichever method.
struct Driver<'r> {
    plant: &'r ScenarioPlant,
    run: &'r RunSpec,
    /// The plant's stop times before the end.
    stops: &'r [f64],
    t_end: f64,
    /// Where the left branch starts (the armed stop time).
    left_from: &'r Cell<f64>,
    rhs_failed: &'r Cell<bool>,
    /// The restart at a stop time.
    restart: &'r Restart<'r>,
}

impl Driver<'_> {
    /// Steps `solver` through the run, restarting it at each stop time,
    /// samples the outputs and forms the window's statistics and spectra:
    /// `(window max |w|, window mean |w|, work)`, the work's `rhs` and
    /// `jacobians` left for the caller (they are counted in the closures).
    fn drive<'a, Eqn, S>(&self, mut solver: S) -> Result<(f64, f64, Work), String>
    where
        Eqn: OdeEquations<T = f64, V = FaerVec<f64>> + 'a,
        S: OdeSolverMethod<'a, Eqn>,
    {
        let plant = self.plant;
        let run = self.run;
        let (n_samples, dt, _) = sampling(plant.speed(), run);
        let n = plant.dim();
        let mut next_stop = 0;
        let arm = |solver: &mut S, k: usize| {
            let t = self.stops.get(k).copied();
            self.left_from.set(t.unwrap_or(f64::INFINITY));
            solver
                .set_stop_time(t.unwrap_or(self.t_end))
                .map_err(|e| format!("diffsol stop time: {e}"))
        };
        arm(&mut solver, 0)?;
        let mut restart_pending = false;

        let names = plant.output_names();
        let index = |name: &str| plant.output_index(name).map_err(|e| e.to_string());
        let (ix_xi, ix_w, ix_wear, ix_eps, ix_n) = (
            index("xi")?,
            index("w")?,
            index("W")?,
            index("eps")?,
            index("N")?,
        );
        let mut out = vec![0.0; names.len()];
        let mut y = vec![0.0; n];
        let mut dy = vec![0.0; n];
        let mut yv = FaerVec::zeros(n, *solver.state().y.context());
        let mut abrasion = WindowAccumulator::default();
        let mut wear = WindowAccumulator::default();
        // The window series run_plant keeps for its spectra and figures.
        let (mut series_w, mut series_wear, mut series_eps, mut series_n) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let [w_lo, w_hi] = run.window;
        for k in 0..n_samples {
            let t = k as f64 * dt;
            while solver.state().t < t {
                if restart_pending {
                    // After interpolating in the step that landed on the
                    // stop: restart there on the right branch.
                    let st = solver.state();
                    let ts = st.t;
                    for (i, yi) in y.iter_mut().enumerate() {
                        *yi = st.y.get_index(i);
                    }
                    (self.restart)(ts, &y, &mut dy)?;
                    let st = solver.state_mut();
                    for (i, d) in dy.iter().enumerate() {
                        st.dy.set_index(i, *d);
                    }
                    next_stop += 1;
                    arm(&mut solver, next_stop)?;
                    restart_pending = false;
                }
                let reason = solver
                    .step()
                    .map_err(|e| format!("diffsol step at t = {:.6e} s: {e}", solver.state().t))?;
                if self.rhs_failed.get() {
                    return Err(format!("right-hand side failed near t = {t:.6e} s"));
                }
                if matches!(reason, OdeSolverStopReason::TstopReached) {
                    restart_pending = next_stop < self.stops.len();
                }
            }
            solver
                .interpolate_inplace(t, &mut yv)
                .map_err(|e| format!("diffsol interpolate at {t:.6e} s: {e}"))?;
            for (i, yi) in y.iter_mut().enumerate() {
                *yi = yv.get_index(i);
            }
            plant.outputs(t, &y, &mut out).map_err(|e| e.to_string())?;
            if let Some(i) = out.iter().position(|v| !v.is_finite()) {
                return Err(format!("diverged at t = {t:.6e} s in {}", names[i]));
            }
            let xi = out[ix_xi];
            if xi >= w_lo && xi <= w_hi {
                abrasion.push(out[ix_w]);
                wear.push(out[ix_wear]);
                series_w.push(out[ix_w]);
                series_wear.push(out[ix_wear]);
                series_eps.push(out[ix_eps]);
                series_n.push(out[ix_n]);
            }
        }
        if next_stop + usize::from(restart_pending) < self.stops.len() {
            return Err(format!(
                "the run ended before its stop time {:.6e} s",
                self.stops[next_stop]
            ));
        }
        for x in [&series_eps, &series_wear, &series_w] {
            let _ = Spectrum::of(x, run.output_spacing, 8)
                .dominant_wavelength(SHORT_WAVES[0], SHORT_WAVES[1]);
        }
        let st = solver.get_statistics();
        let stats = abrasion.stats();
        let work = Work {
            steps: st.number_of_steps as u64,
            rejected: st.number_of_error_test_failures as u64,
            rhs: 0,
            jacobians: 0,
            lu: st.number_of_linear_solver_setups as u64,
            newton: st.number_of_nonlinear_solver_iterations as u64,
        };
        Ok((stats.max, stats.mean, work))
    }
}
