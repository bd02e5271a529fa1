//! Shared by the work-precision and speed benches (`solvers`' group `paper_e4`,
//! `work_precision`, `speed_sweep`): full runs of the paper's experiments,
//! their reference, the error of the window max and mean of |w|, the search
//! for settings that reach a target error, and diffsol's implicit
//! integrators (the peer) on the same plants, lumped or flexible.
//!
//! Everything is measured at start-up, never hard-coded: the preset's
//! parameters are still being calibrated, and every number printed or
//! written comes from the run that printed it.
// Each bench target uses a different part of this module; a bench stops
// at the first failure.
#![allow(dead_code, clippy::panic, clippy::expect_used)]

pub mod peer;
pub mod plot;

use std::time::Instant;

use railwear_methods::{BdfSettings, LinearSolver, Method};
use railwear_model::measures::{Spectrum, WindowAccumulator};
use railwear_model::{NamedSignals, Plant};
use railwear_paper::catalogue;
use railwear_sim::{IntegratorSpec, SHORT_WAVES, Scenario, run_scenario};

/// One of the integrators compared: the project's own four, or the peer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solver {
    /// One of railwear's integrators, through [`run_scenario`].
    Own(Method),
    /// One of diffsol's implicit integrators on the same right-hand side
    /// and Jacobian ([`peer`]).
    Diffsol(peer::Method),
    /// CVODE with settings beyond its dense default: a sparse or band
    /// linear solver, an order cap (the flexible track's benches).
    Bdf(BdfSettings),
}

impl Solver {
    /// Every solver, in the order the benches list them.
    pub const ALL: [Self; 6] = [
        Self::Own(Method::Rk4),
        Self::Own(Method::Dopri5),
        Self::Own(Method::ImplicitEuler),
        Self::Own(Method::Radau5),
        Self::Own(Method::Cvode),
        Self::DIFFSOL_BDF,
    ];

    /// diffsol's BDF, the peer of the lumped benches.
    pub const DIFFSOL_BDF: Self = Self::Diffsol(peer::Method::Bdf);

    /// The benchmark id: the method's name with `_` for `-`.
    pub fn id(self) -> &'static str {
        match self {
            Self::Own(Method::Rk4) => "rk4",
            Self::Own(Method::Dopri5) => "dopri5",
            Self::Own(Method::ImplicitEuler) => "implicit_euler",
            Self::Own(Method::Radau5) => "radau5",
            Self::Own(Method::Cvode) => "cvode",
            Self::Diffsol(peer::Method::Bdf) => "diffsol_bdf",
            Self::Diffsol(peer::Method::TrBdf2) => "diffsol_tr_bdf2",
            Self::Diffsol(peer::Method::Esdirk34) => "diffsol_esdirk34",
            Self::Bdf(b) => match b.linear_solver {
                LinearSolver::Dense => "cvode_dense",
                LinearSolver::Band => "cvode_band",
                LinearSolver::Klu => "cvode_klu",
                LinearSolver::Gmres => "cvode_gmres",
            },
        }
    }

    /// Whether the solver is searched over a fixed step rather than a
    /// relative tolerance.
    pub fn fixed_step(self) -> bool {
        matches!(self, Self::Own(Method::Rk4 | Method::ImplicitEuler))
    }
}

/// What a solver is told: a relative tolerance (absolute tolerances are
/// `rtol` times [`Plant::state_scales`](railwear_model::Plant::state_scales),
/// as [`IntegratorSpec::options`] makes them) or a fixed step [s] (implicit
/// Euler then solves its Newton iteration at rtol 1e-6, as
/// [`IntegratorSpec::fixed`] sets it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setting {
    /// Relative tolerance [-].
    Rtol(f64),
    /// Fixed step [s].
    Step(f64),
}

impl Setting {
    /// The number searched over: the tolerance or the step.
    pub fn value(self) -> f64 {
        match self {
            Self::Rtol(x) | Self::Step(x) => x,
        }
    }

    /// The same kind of setting with another value.
    pub fn with_value(self, x: f64) -> Self {
        match self {
            Self::Rtol(_) => Self::Rtol(x),
            Self::Step(_) => Self::Step(x),
        }
    }

    /// `rtol 1.0e-8` or `step 2.0e-5 s`.
    pub fn describe(self) -> String {
        match self {
            Self::Rtol(x) => format!("rtol {x:.3e}"),
            Self::Step(h) => format!("step {h:.3e} s"),
        }
    }

    /// `rtol` or `step`, for the CSV files.
    pub fn kind(self) -> &'static str {
        match self {
            Self::Rtol(_) => "rtol",
            Self::Step(_) => "step",
        }
    }
}

/// The work a run did, in the same counters for every solver.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Work {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand side evaluations, including those spent on
    /// finite-difference Jacobians.
    pub rhs: u64,
    /// Jacobian evaluations.
    pub jacobians: u64,
    /// LU factorisations.
    pub lu: u64,
    /// Newton iterations.
    pub newton: u64,
}

impl Work {
    /// The own methods' counters in these terms (the right-hand sides
    /// spent on difference Jacobians counted with the others).
    pub fn of(st: &railwear_ode::Statistics) -> Self {
        Self {
            steps: st.steps,
            rejected: st.rejected_steps,
            rhs: st.rhs_evaluations + st.jacobian_rhs_evaluations,
            jacobians: st.jacobian_evaluations,
            lu: st.lu_factorisations,
            newton: st.newton_iterations,
        }
    }

    /// The counters as CSV fields, in the column order
    /// `steps,rejected,rhs,jacobians,lu,newton`.
    pub fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{}",
            self.steps, self.rejected, self.rhs, self.jacobians, self.lu, self.newton
        )
    }

    /// One line for the reports.
    pub fn describe(&self) -> String {
        format!(
            "steps {}, rejected {}, rhs {}, jacobians {}, LU {}, Newton {}",
            self.steps, self.rejected, self.rhs, self.jacobians, self.lu, self.newton
        )
    }
}

/// What one run measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Window max of |w| [N].
    pub max: f64,
    /// Window mean of |w| [N].
    pub mean: f64,
    /// The work.
    pub work: Work,
    /// Thread CPU time of the whole run [s] (wall time where the kernel
    /// does not report it).
    pub seconds: f64,
}

/// CPU time of the calling thread [s] (`clock_gettime` with
/// `CLOCK_THREAD_CPUTIME_ID`: time on the CPU, so another job on a shared
/// machine does not count), or `None` if the clock fails.
/// (`/proc/thread-self/schedstat` would need no `unsafe`, but it lags the
/// running thread by up to a scheduler tick, 4 ms here.)
#[allow(unsafe_code)]
pub fn thread_cpu_seconds() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec for the call's duration.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &raw mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

/// Times `f` in thread CPU seconds (wall seconds as a fallback).
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let cpu0 = thread_cpu_seconds();
    let wall = Instant::now();
    let out = f();
    let seconds = match (cpu0, thread_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => wall.elapsed().as_secs_f64(),
    };
    (out, seconds)
}

/// The built-in scenario `name` (`paper-e3`, `paper-e4`, ...), optionally
/// at another speed [m/s] over the same distance (duration `7.5 m / v`,
/// the evaluation window kept at 5-7 m).
pub fn scenario(name: &str, speed: Option<f64>) -> Scenario {
    let mut s = catalogue::builtin(name).unwrap_or_else(|| panic!("no built-in scenario {name}"));
    if let Some(v) = speed {
        let distance = s.run.duration * s.model.speed;
        s.model.speed = v;
        s.run.duration = distance / v;
    }
    s
}

/// The integrator spec of `method` at `setting`.
pub fn spec(method: Method, setting: Setting) -> IntegratorSpec {
    match setting {
        Setting::Rtol(rtol) => IntegratorSpec::adaptive(method, rtol),
        Setting::Step(h) => IntegratorSpec::fixed(method, h),
    }
}

/// The integrator spec of an own solver (CVODE with its settings for
/// [`Solver::Bdf`]) at `setting`; `None`'s spec for the peer is Dormand-Prince's
/// (unused: the peer runs outside the scenario's integrator).
pub fn solver_spec(solver: Solver, setting: Setting) -> IntegratorSpec {
    match solver {
        Solver::Own(method) => spec(method, setting),
        Solver::Bdf(b) => {
            let mut i = spec(Method::Cvode, setting);
            i.linear_solver = b.linear_solver;
            i.max_order = b.max_order;
            i.stability_limit_detection = b.stability_limit_detection;
            i
        }
        Solver::Diffsol(_) => spec(Method::Dopri5, setting),
    }
}

/// One full run of `scenario` by `solver` at `setting`: for the own
/// methods [`run_scenario`] (plant assembly, the tabulated irregularity,
/// output sampling every `output_spacing`, the window statistics and
/// spectra), for diffsol the same steps in [`peer::run`].
///
/// # Errors
/// A failed or diverged run, as text.
pub fn run(scenario: &Scenario, solver: Solver, setting: Setting) -> Result<Outcome, String> {
    match solver {
        Solver::Own(_) | Solver::Bdf(_) => {
            let mut s = scenario.clone();
            s.run.integrator = solver_spec(solver, setting);
            let (out, seconds) = timed(|| run_scenario(&s, None));
            let out = out.map_err(|e| e.to_string())?;
            Ok(Outcome {
                max: out.summary.abrasion.max,
                mean: out.summary.abrasion.mean,
                work: Work::of(&out.summary.statistics),
                seconds,
            })
        }
        Solver::Diffsol(method) => match setting {
            Setting::Rtol(rtol) => peer::run(scenario, method, rtol),
            Setting::Step(_) => Err("diffsol's methods take a tolerance, not a step".into()),
        },
    }
}

/// Relative error of `x` against `reference`.
pub fn rel(x: f64, reference: f64) -> f64 {
    ((x - reference) / reference).abs()
}

/// The reference of a scenario: Dormand-Prince at rtol 1e-12, cross-checked
/// against CVODE at [`CVODE_CHECK_RTOL`].
#[derive(Debug, Clone)]
pub struct Reference {
    /// Window max of |w| [N] (Dormand-Prince, rtol 1e-12).
    pub max: f64,
    /// Window mean of |w| [N].
    pub mean: f64,
    /// The reference run itself.
    pub outcome: Outcome,
    /// CVODE's run at [`CVODE_CHECK_RTOL`] (or the given cross-check).
    pub cvode: Option<Outcome>,
    /// The reference's method and tolerance, in words.
    pub label: String,
    /// The cross-check's method and tolerance, in words.
    pub check_label: String,
}

/// Tolerance of the reference run.
pub const REFERENCE_RTOL: f64 = 1e-12;
/// Tolerance of CVODE's cross-check of the reference: its tightest
/// sensible setting. Measured on E3 and E4 (the work-precision sweep runs
/// CVODE down to it): its error against the reference still falls from
/// 1e-11 (about 5e-10) to 1e-13 (about 1e-11), so at 1e-13 the two
/// independent methods agree to about 1e-11, five decades below the 1e-6
/// the benches resolve.
pub const CVODE_CHECK_RTOL: f64 = 1e-13;

impl Reference {
    /// Runs the reference and its cross-check for `scenario`.
    pub fn of(scenario: &Scenario) -> Self {
        let outcome = run(
            scenario,
            Solver::Own(Method::Dopri5),
            Setting::Rtol(REFERENCE_RTOL),
        )
        .unwrap_or_else(|e| panic!("the reference run of {} fails: {e}", scenario.name));
        let cvode = if Method::Cvode.is_available() {
            run(
                scenario,
                Solver::Own(Method::Cvode),
                Setting::Rtol(CVODE_CHECK_RTOL),
            )
            .ok()
        } else {
            None
        };
        Self {
            max: outcome.max,
            mean: outcome.mean,
            outcome,
            cvode,
            label: format!("Dormand-Prince at rtol {REFERENCE_RTOL:.0e}"),
            check_label: format!("CVODE at rtol {CVODE_CHECK_RTOL:.0e}"),
        }
    }

    /// The reference of `scenario` by `solver` at `setting`, cross-checked
    /// by `check` (for plants where Dormand-Prince at 1e-12 is out of
    /// reach, such as the flexible track's full FE plant).
    pub fn by(
        scenario: &Scenario,
        (solver, setting): (Solver, Setting),
        (check, check_setting): (Solver, Setting),
    ) -> Self {
        let outcome = run(scenario, solver, setting)
            .unwrap_or_else(|e| panic!("the reference run of {} fails: {e}", scenario.name));
        Self {
            max: outcome.max,
            mean: outcome.mean,
            outcome,
            cvode: run(scenario, check, check_setting).ok(),
            label: format!("{} at {}", solver.id(), setting.describe()),
            check_label: format!("{} at {}", check.id(), check_setting.describe()),
        }
    }

    /// Relative errors (max, mean) of an outcome.
    pub fn errors(&self, o: &Outcome) -> (f64, f64) {
        (rel(o.max, self.max), rel(o.mean, self.mean))
    }

    /// One line: the reference values and CVODE's agreement with them.
    pub fn describe(&self) -> String {
        let check = match &self.cvode {
            Some(c) => {
                let (emax, emean) = self.errors(c);
                format!(
                    "{} agrees to {emax:.1e} (max) and {emean:.1e} (mean)",
                    self.check_label
                )
            }
            None => format!(
                "no cross-check ({} unavailable or failed)",
                self.check_label
            ),
        };
        format!(
            "reference: {}: window max |w| = {:.9e} N, mean |w| = {:.9e} N ({:.2} s CPU, {}); \
             {check}",
            self.label,
            self.max,
            self.mean,
            self.outcome.seconds,
            self.outcome.work.describe(),
        )
    }
}

/// The result of a [`search`].
#[derive(Debug, Clone)]
pub struct Found {
    /// The setting chosen.
    pub setting: Setting,
    /// Its run.
    pub outcome: Outcome,
    /// Relative error of the window max of |w| against the reference.
    pub error: f64,
    /// Whether the error is within a factor 2 of the target.
    pub on_target: bool,
    /// Why not, when it is not (the time budget, or the search ran out).
    pub note: Option<String>,
    /// Runs the search made.
    pub trials: usize,
}

/// Order of convergence the search starts its model of the error with: the
/// error of the window max goes about as `setting^order`.
fn initial_order(solver: Solver) -> f64 {
    match solver {
        Solver::Own(Method::Rk4) => 4.0,
        Solver::Own(Method::ImplicitEuler) => 1.0,
        // Tolerance-proportional for the adaptive methods, less for BDF.
        Solver::Own(Method::Dopri5 | Method::Radau5) => 1.0,
        Solver::Own(Method::Cvode) | Solver::Diffsol(peer::Method::Bdf) | Solver::Bdf(_) => 0.8,
        // TR-BDF2 is second order, ESDIRK34 third: tolerance-proportional
        // at best, as for the own one-step methods.
        Solver::Diffsol(peer::Method::TrBdf2 | peer::Method::Esdirk34) => 1.0,
    }
}

/// A first guess of the setting.
fn initial_setting(solver: Solver, scenario: &Scenario) -> Setting {
    // The output spacing in time: RK4 lands on every output, so steps
    // longer than it are cut to it.
    let dt_out = scenario.run.output_spacing / scenario.model.speed;
    match solver {
        Solver::Own(Method::Rk4) => Setting::Step((dt_out / 4.0).min(2e-5)),
        Solver::Own(Method::ImplicitEuler) => Setting::Step(2e-6),
        _ => Setting::Rtol(1e-7),
    }
}

/// Searches the setting of `solver` at which the relative error of the
/// window max of |w| on `scenario` is within a factor 2 of `target`.
///
/// In log-log space the error is modelled as a power of the setting; each
/// trial refits the power to the last two points (clamped to sensible
/// orders) and aims at the target, and once the target is bracketed the
/// next trial stays strictly inside the bracket (bisection when the model
/// would leave it). Up to `max_trials` runs. A run that fails or diverges
/// counts as too large a setting. When a fixed-step run would take more
/// than `budget_s` CPU seconds (extrapolated from the runs so far: the cost
/// goes as 1/step), the search stops at the step that fits the budget and
/// says so in [`Found::note`].
pub fn search(
    scenario: &Scenario,
    reference: &Reference,
    solver: Solver,
    target: f64,
    budget_s: f64,
    max_trials: usize,
) -> Found {
    search_from(
        scenario,
        reference,
        solver,
        initial_setting(solver, scenario),
        target,
        budget_s,
        max_trials,
    )
}

/// As [`search`], from the setting `initial` (its kind, a tolerance or a
/// step, is kept). With a tolerance, a run that takes more than
/// `budget_s` CPU seconds and still misses the target low ends the search
/// (a tighter tolerance only costs more).
pub fn search_from(
    scenario: &Scenario,
    reference: &Reference,
    solver: Solver,
    initial: Setting,
    target: f64,
    budget_s: f64,
    max_trials: usize,
) -> Found {
    let mut setting = initial;
    let mut over_budget = false;
    let mut order = initial_order(solver);
    // (log setting, log error) of the successful trials.
    let mut points: Vec<(f64, f64)> = Vec::new();
    // Largest setting below target, smallest above (log values).
    let mut below: Option<f64> = None;
    let mut above: Option<f64> = None;
    let mut best: Option<Found> = None;
    // Log of the smallest setting whose run fits the budget, from the
    // latest trial; (log setting, log CPU seconds) of the trials.
    let mut budget_bound: Option<f64> = None;
    let mut costs: Vec<(f64, f64)> = Vec::new();
    let mut bound_hit = false;
    let score = |e: f64| (e / target).ln().abs();
    for trial in 1..=max_trials {
        let x = setting.value().ln();
        let result = run(scenario, solver, setting);
        match result {
            Ok(outcome) if outcome.max.is_finite() => {
                let error = reference.errors(&outcome).0.max(1e-300);
                let on_target = score(error) <= 2f64.ln();
                let better = best.as_ref().is_none_or(|b| {
                    // Prefer the target; among misses of a budget-bound
                    // solver, the smaller error.
                    (on_target && !b.on_target)
                        || (on_target == b.on_target && score(error) < score(b.error))
                });
                if better {
                    best = Some(Found {
                        setting,
                        outcome,
                        error,
                        on_target,
                        note: None,
                        trials: trial,
                    });
                }
                if on_target {
                    break;
                }
                if error < target {
                    below = Some(below.map_or(x, |b: f64| b.max(x)));
                } else {
                    above = Some(above.map_or(x, |a: f64| a.min(x)));
                }
                if matches!(setting, Setting::Rtol(_))
                    && outcome.seconds > budget_s
                    && error > target
                {
                    over_budget = true;
                    points.push((x, error.ln()));
                    break;
                }
                // The smallest setting that fits the budget: cost ~
                // setting^-p, p fitted to the last two trials (before two:
                // 1 for a fixed step, 1/2 for a tolerance, a first-order
                // method's, the steepest of those compared).
                costs.push((x, outcome.seconds.max(1e-9).ln()));
                let mut p = if matches!(setting, Setting::Step(_)) {
                    1.0
                } else {
                    0.5
                };
                if let [.., (x1, c1), (x2, c2)] = costs[..]
                    && (x2 - x1).abs() > 1e-9
                {
                    p = (-(c2 - c1) / (x2 - x1)).clamp(0.1, 1.5);
                }
                budget_bound = Some(x + (outcome.seconds / budget_s).ln() / p);
                points.push((x, error.ln()));
            }
            _ => {
                // Failed or diverged: too large.
                above = Some(above.map_or(x, |a: f64| a.min(x)));
            }
        }
        if points.len() >= 2 {
            let (x1, e1) = points[points.len() - 2];
            let (x2, e2) = points[points.len() - 1];
            if (x2 - x1).abs() > 1e-9 {
                order = ((e2 - e1) / (x2 - x1)).clamp(0.3, 6.0);
            }
        }
        // Aim from the point closest to the target.
        let mut next = match points.iter().min_by(|a, b| {
            (a.1 - target.ln())
                .abs()
                .total_cmp(&(b.1 - target.ln()).abs())
        }) {
            Some(&(xp, ep)) => xp + (target.ln() - ep) / order,
            None => x - 2f64.ln() * 2.0, // only failures so far: quarter it
        };
        if let (Some(lo), Some(hi)) = (below, above) {
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
        } else if let Some(hi) = above
            && next >= hi
        {
            next = hi - 2f64.ln();
        }
        if let Some(bound) = budget_bound
            && next < bound
        {
            next = bound;
            bound_hit = true;
            if (next - x).abs() < 1e-3 || below.is_some_and(|b| b >= next) {
                break;
            }
        }
        setting = setting.with_value(next.exp());
    }
    let mut found = best.unwrap_or_else(|| {
        panic!(
            "{}: no run of the search succeeded on {}",
            solver.id(),
            scenario.name
        )
    });
    if !found.on_target {
        found.note = Some(match () {
            () if over_budget || (bound_hit && found.error > target) => format!(
                "the target {target:.0e} is out of reach within {budget_s:.1} s CPU per run; \
                 best reached {:.2e}",
                found.error
            ),
            () => format!(
                "the search did not land within a factor 2 of {target:.0e} in {max_trials} \
                 runs; closest {:.2e}",
                found.error
            ),
        });
    }
    found
}

/// Median of a few values (the mean of the middle two for an even count).
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// Runs `solver` at `setting` `repeats` times and returns the last outcome
/// with the median CPU time.
///
/// # Errors
/// The first failed run.
pub fn run_median(
    scenario: &Scenario,
    solver: Solver,
    setting: Setting,
    repeats: usize,
) -> Result<Outcome, String> {
    let mut times = Vec::with_capacity(repeats);
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let o = run(scenario, solver, setting)?;
        times.push(o.seconds);
        last = Some(o);
    }
    let mut o = last.ok_or("no run")?;
    o.seconds = median(&mut times);
    Ok(o)
}

/// Whether a bench target without criterion's harness (`name`) should run
/// with the command line `args`: `cargo bench` passes `--bench`, a name
/// filter (`cargo bench -- paper_e4`) comes without dashes, so it runs
/// unless listing (`--list`) or filtered to other targets.
pub fn selected(args: &[String], name: &str) -> bool {
    let filters: Vec<&String> = args
        .iter()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    !(args.iter().any(|a| a == "--list")
        || (!filters.is_empty() && !filters.iter().any(|f| name.contains(f.as_str()))))
}

/// The groups of the `solvers` bench target, for [`group_selected`].
pub const SOLVERS_GROUPS: [&str; 6] = [
    "torsional_standin",
    "paper_e4",
    "stiff_testset",
    "cvode_linear_solvers",
    "flexible_e4",
    "flexible_scaling",
];

/// Whether group `group` of `groups` should do its set-up (the reference
/// and tolerance-search runs before its benchmarks, which criterion's name
/// filter does not skip) for the command line `args`: yes without a
/// filter, no when every filter names another group of `groups` (the
/// filter's part before its first `/`, e.g. `flexible_e4/modal_4khz_(diffsol|dopri5)`
/// names `flexible_e4`), yes otherwise (a filter that may match this
/// group's ids, e.g. a bare function name or a part of a group name).
pub fn group_selected(args: &[String], group: &str, groups: &[&str]) -> bool {
    let filters: Vec<&String> = args
        .iter()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    filters.is_empty()
        || filters.iter().any(|f| {
            let head = f.split('/').next().unwrap_or(f);
            head == group || !groups.contains(&head)
        })
}

/// [`group_selected`] for a group of the `solvers` target, on this
/// process's arguments.
pub fn solvers_group_selected(group: &str) -> bool {
    let args: Vec<String> = std::env::args().collect();
    group_selected(&args, group, &SOLVERS_GROUPS)
}

/// The machine, for the reports: CPU model, cores, load averages.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|t| t.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| "unknown".into());
    format!("{cpu}, {cores} cores, load average {load}")
}

/// Where Debian (fonts-dejavu-core) and other distributions put DejaVu Sans.
const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers DejaVu Sans as plotters' `sans-serif` (once per process);
/// `false` when no font file is found. plotters is built with `ab_glyph`
/// in this workspace, so it draws no text without a registered font, and
/// criterion's own plots need one too.
pub fn register_font() -> bool {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *DONE.get_or_init(|| {
        FONT_PATHS.iter().any(|path| {
            std::fs::read(path).is_ok_and(|bytes| {
                // plotters keeps the font for the life of the process.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                plotters::style::register_font(
                    "sans-serif",
                    plotters::style::FontStyle::Normal,
                    bytes,
                )
                .is_ok()
            })
        })
    })
}

/// Criterion's configuration for these benches: its HTML plots when a
/// font is available, none otherwise (instead of a panic in its plotting).
pub fn criterion_config() -> criterion::Criterion {
    let c = criterion::Criterion::default();
    if register_font() {
        c
    } else {
        eprintln!("no DejaVu Sans found (fonts-dejavu-core): criterion's plots are off");
        c.without_plots()
    }
}

/// CPU seconds of the parts of a run that are not integration, as
/// `run_plant` does them (median of five each).
#[derive(Debug, Clone, Copy)]
pub struct FixedCost {
    /// Assembling the plant from its spec (`Plant::new`, 255 harmonics).
    pub plant: f64,
    /// Tabulating the irregularity over the run (`with_excitation_range`).
    pub table: f64,
    /// The static equilibrium under `h(0)` (Newton).
    pub equilibrium: f64,
    /// The outputs at every sample (all at one state here) and the window
    /// statistics.
    pub outputs: f64,
    /// The three spectra of the window (dominant wavelengths).
    pub spectra: f64,
}

impl FixedCost {
    /// The sum [s].
    pub fn total(&self) -> f64 {
        self.plant + self.table + self.equilibrium + self.outputs + self.spectra
    }

    /// One line, in ms.
    pub fn describe(&self) -> String {
        format!(
            "{:.2} ms CPU (plant {:.2}, irregularity table {:.2}, equilibrium {:.3}, outputs \
             {:.2}, spectra {:.2})",
            self.total() * 1e3,
            self.plant * 1e3,
            self.table * 1e3,
            self.equilibrium * 1e3,
            self.outputs * 1e3,
            self.spectra * 1e3
        )
    }
}

/// Measures the [`FixedCost`] of a run of `scenario`.
pub fn fixed_cost(scenario: &Scenario) -> FixedCost {
    let run = &scenario.run;
    let mut parts: [Vec<f64>; 5] = Default::default();
    for _ in 0..5 {
        let (plant, t_plant) = timed(|| Plant::new(&scenario.model).expect("the plant builds"));
        let speed = plant.speed();
        let n = (run.duration * speed / run.output_spacing + 1e-9).floor() as usize + 1;
        let dt = run.output_spacing / speed;
        let (chunk, t_table) = timed(|| {
            plant
                .clone()
                .with_excitation_range(-0.1, (n - 1) as f64 * dt * speed + 0.1)
                .expect("the table builds")
        });
        let (y, t_eq) = timed(|| chunk.equilibrium(0.0).expect("the equilibrium converges"));
        let iw = chunk.output_index("w").expect("w is an output");
        let ixi = chunk.output_index("xi").expect("xi is an output");
        let mut out = vec![0.0; chunk.output_names().len()];
        let mut series = Vec::new();
        let (_, t_out) = timed(|| {
            let mut acc = WindowAccumulator::default();
            for k in 0..n {
                chunk
                    .outputs(k as f64 * dt, &y, &mut out)
                    .expect("outputs evaluate");
                if out[ixi] >= run.window[0] && out[ixi] <= run.window[1] {
                    acc.push(out[iw]);
                    series.push(out[iw]);
                }
            }
            std::hint::black_box(acc.stats().max)
        });
        let (_, t_spec) = timed(|| {
            for _ in 0..3 {
                std::hint::black_box(
                    Spectrum::of(&series, run.output_spacing, 8)
                        .dominant_wavelength(SHORT_WAVES[0], SHORT_WAVES[1]),
                );
            }
        });
        for (p, t) in parts
            .iter_mut()
            .zip([t_plant, t_table, t_eq, t_out, t_spec])
        {
            p.push(t);
        }
    }
    let [a, b, c, d, e] = parts.map(|mut v| median(&mut v));
    FixedCost {
        plant: a,
        table: b,
        equilibrium: c,
        outputs: d,
        spectra: e,
    }
}

/// RK4's largest stable step on `scenario`: the output interval divided by
/// the smallest whole number `k` for which the run finishes with finite
/// outputs and relative errors of the window max and of the window mean of
/// |w| both below `max_error` (the mean too: at the very edge of
/// stability a stiff component neither grows nor decays, and its ringing
/// shows in the mean long before it moves the max; measured at 0.5 m/s: 10 %
/// in the mean at 1e-9 in the max). RK4 lands on every output time, so steps `dt_out / k` are
/// the steps it can take evenly). Doubling `k` until a run passes, then
/// bisecting. Returns the step and its run.
///
/// # Errors
/// No `k` up to 2^20 passes.
pub fn rk4_largest_stable_step(
    scenario: &Scenario,
    reference: &Reference,
    max_error: f64,
) -> Result<(f64, Outcome), String> {
    let dt_out = scenario.run.output_spacing / scenario.model.speed;
    let passes = |k: u32| -> Option<Outcome> {
        let o = run(
            scenario,
            Solver::Own(Method::Rk4),
            Setting::Step(dt_out / f64::from(k)),
        )
        .ok()?;
        let (emax, emean) = reference.errors(&o);
        (o.max.is_finite() && emax < max_error && emean < max_error).then_some(o)
    };
    let mut k = 1u32;
    let mut good = loop {
        if let Some(o) = passes(k) {
            break (k, o);
        }
        if k >= 1 << 20 {
            return Err(format!("RK4 is not stable at dt_out / {k}"));
        }
        k *= 2;
    };
    // Passing at k, failing at k / 2 (or k = 1).
    let mut bad = k / 2;
    while good.0 - bad > 1 {
        let mid = bad + (good.0 - bad) / 2;
        match passes(mid) {
            Some(o) => good = (mid, o),
            None => bad = mid,
        }
    }
    Ok((dt_out / f64::from(good.0), good.1))
}
