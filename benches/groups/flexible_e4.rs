//! Group `flexible_e4`: the flexible track's E4-like run `flexible-f2`
//! (TRACK.md F2: 24 bays of 20 elements, the extended wheelset, the DB
//! irregularity, 0.14 s at 15 m/s, outputs every millimetre, window
//! 0.6-2.1 m) in both formulations of TRACK.md 1.6, each method at the
//! setting that reaches the same accuracy, searched at start-up as in
//! `paper_e4`: the relative error of the window max of |w| within a
//! factor 2 of [`TARGET`] = 1e-5 (issue 13).
//!
//! | id | plant | integrator |
//! |---|---|---|
//! | `full_fe_radau5` | full FE, 1968 states, lumped mass, sparse analytic Jacobian | Radau5, faer sparse LU |
//! | `full_fe_radau5_at_cvode_accuracy` | the same | Radau5, searched for the error CVODE (KLU) reaches within the budget |
//! | `full_fe_implicit_euler` | the same | implicit Euler, adaptive (first order: budget-bound when it cannot reach the target, see its note) |
//! | `full_fe_cvode_klu` | the same | CVODE BDF, KLU, orders capped at 2 |
//! | `full_fe_cvode_klu_first_10ms` | the same, first 10 ms | CVODE BDF, KLU, CVODE's default orders 1-5, at the KLU setting |
//! | `full_fe_cvode_band_first_2ms` | the same, first 2 ms | CVODE BDF, band LU, orders capped at 2, at the KLU setting |
//! | `full_fe_cvode_gmres_first_2ms` | the same, first 2 ms | CVODE BDF, GMRES with the band preconditioner, orders capped at 2, at the KLU setting |
//! | `full_fe_diffsol_esdirk34` | the same | the peer: diffsol 0.19's ESDIRK34, faer sparse LU on the union of the Jacobian's patterns over the run, filled analytically |
//! | `modal_4khz_dopri5` | modal, 85 modes to 4 kHz, 176 states | Dormand-Prince |
//! | `modal_4khz_radau5` | the same | Radau5, differenced dense Jacobian |
//! | `modal_4khz_cvode` | the same | CVODE BDF, dense, orders capped at 2 |
//! | `modal_4khz_diffsol_bdf` | the same | the peer: diffsol 0.19's BDF (orders 1-5), faer dense LU, differenced dense Jacobian |
//! | `modal_4khz_diffsol_tr_bdf2` | the same | the peer: diffsol's TR-BDF2 (ESDIRK, order 2), the same linear algebra |
//! | `modal_4khz_diffsol_esdirk34` | the same | the peer: diffsol's ESDIRK34 (order 3), the same linear algebra |
//! | `modal_basis_4khz` | building the modal plant (the dense eigen-decomposition, the residual flexibility) | - |
//!
//! CVODE is run at its best configuration for this problem: KLU on the
//! plant's sparse pattern, and the BDF orders capped at 2. Orders 3-5 are
//! not A-stable, and the track's lightly damped element modes (tens of
//! kHz) hold a high-order BDF step near 1 us whatever the tolerance
//! (measured on the first 10 ms at rtol 1e-5: 12 159 steps at the default
//! orders, 20 060 capped at 3, 9 193 with stability limit detection, 594
//! capped at 2; at rtol 1e-3 the default takes 50, staying at low order):
//! `full_fe_cvode_klu_first_10ms` times the default so that the cap's gain
//! is on record. The band and GMRES paths see the plant's state order
//! `[q, u, wheelset, devices]`, whose band is half the states wide (`q' =
//! u`), so every band LU is as dense as a full one: they take 71 s and
//! 115 s for the first 10 ms and are timed on the first 2 ms only, at the
//! KLU setting (same steps as KLU: the linear algebra differs, not the
//! BDF).
//!
//! The peer, diffsol 0.19 (`common::peer`), goes through its closure
//! builder ([`diffsol::OdeBuilder::rhs_implicit`]), which takes the
//! Jacobian only as its action `J v` and assembles the matrix from actions;
//! the action reads a Jacobian cached per `(t, y)`, so one assembly costs
//! one plant Jacobian. The node crossings (the plant's `stop_times`, where
//! the right-hand side's slope changes) are handled as the own integrators
//! handle them: diffsol's stop time armed at each, the left branch up to
//! it, a restart on the right branch after it.
//! - Modal (176 states): the dense Jacobian differenced once per diffsol
//!   Jacobian (177 right-hand sides), faer's dense LU, 176 actions per
//!   assembly.
//! - Full FE (1968 states): with `FaerSparseMat` and `FaerSparseLU`,
//!   `OdeBuilder::build` finds the Jacobian's pattern once, by probing the
//!   action with NaN columns at `(y0, t0)` (`find_jacobian_non_zeros`), and
//!   assembles every later Jacobian from it by `JacobianColoring`, one
//!   action per colour; the moving contact changes the plant's pattern at
//!   every node crossing. The action therefore multiplies by the union of
//!   the patterns of every element on the wheel's path, zeros stored, so
//!   the probe finds the union and the coloured assembly is exact
//!   everywhere; the values are the plant's analytic sparse Jacobian
//!   scattered into it. (Supplying the matrix itself would need the
//!   equation traits implemented by hand: `OdeEquations`,
//!   `OdeEquationsImplicit`, the right-hand side's
//!   `NonLinearOpJacobian::jacobian_inplace` / `jacobian_sparsity`, and
//!   `OdeBuilder::build_from_eqn`.) Only ESDIRK34 runs there: diffsol's BDF
//!   has no order cap (its `MAX_ORDER` = 5 is a private constant of
//!   `bdf_state`; `BdfConfig` has step and Newton limits only), and at
//!   orders 3-5 the track's lightly damped element modes hold a BDF step
//!   near 1 us (CVODE's 12 159 steps for the first 10 ms, above); TR-BDF2,
//!   second order, took 4 times ESDIRK34's steps on the modal plant.
//!
//! The references: full FE, Radau5 at rtol 1e-10, its convergence checked
//! at 1e-9 (an independent check by CVODE is out of reach on the window
//! max: CVODE, KLU, orders capped at 2, at rtol 1e-7 agrees to 1.5e-3 of it
//! and 5.6e-5 of the mean, in 110 s; measured 2026-12-18); modal,
//! Dormand-Prince at rtol 1e-10 cross-checked by Radau5 at 1e-9. The modal errors are against
//! the modal reference (the formulation's own truncation error against
//! full FE, about 0.5 % at 4 kHz, is printed beside it). Each timed run
//! starts from a built plant (as the MCS loop of F3 does) and does what
//! `railwear simulate` does after building it. After the group, the table
//! (median, error, real-time factor `simulated time / median`, work
//! counters, ratio to CVODE's fastest configuration) is printed and
//! written to `<criterion dir>/flexible_e4/summary.md` (`summary-partial.md`
//! when only some cases ran).

use std::fmt::Write as _;
use std::hint::black_box;
use std::time::{Duration, SystemTime};

use criterion::Criterion;
use railwear_methods::{BdfSettings, LinearSolver, Method};
use railwear_model::flexible::FormulationSpec;
use railwear_paper::catalogue;
use railwear_sim::{Scenario, ScenarioPlant, run_built};

use crate::common::{
    Found, Reference, Setting, Solver, Work, machine, peer, search_from, solver_spec,
};
use crate::paper_e4::{criterion_dir, median_seconds_in};

/// Target relative error of the window max of |w| (issue 13).
pub const TARGET: f64 = 1e-5;
/// CPU seconds one run may take in the search (a run past it that still
/// misses the target ends the search: implicit Euler's limit).
const BUDGET_S: f64 = 15.0;
/// Most runs the search makes per method.
const MAX_TRIALS: usize = 10;
/// Cut-off of the modal cases \[Hz\].
const CUTOFF: f64 = 4000.0;

/// CVODE at its best here: orders capped at 2 (see the module docs).
const fn bdf2(linear_solver: LinearSolver) -> Solver {
    Solver::Bdf(BdfSettings {
        linear_solver,
        max_order: Some(2),
        stability_limit_detection: false,
    })
}

/// Which part of the run a case times.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Span {
    /// The whole run, at the setting searched for the case itself.
    Searched,
    /// The first `duration` seconds, at the setting found for `full_fe_cvode_klu`.
    FirstAtKlu(f64),
    /// The whole run, searched for the error `full_fe_cvode_klu` reached
    /// (when CVODE cannot reach [`TARGET`] within the budget, the
    /// comparison at the accuracy it does reach).
    AtKluAccuracy,
}

/// One timed case.
#[derive(Debug, Clone, Copy)]
struct Case {
    id: &'static str,
    modal: bool,
    solver: Solver,
    span: Span,
}

const CASES: [Case; 14] = [
    Case {
        id: "full_fe_radau5",
        modal: false,
        solver: Solver::Own(Method::Radau5),
        span: Span::Searched,
    },
    Case {
        id: "full_fe_radau5_at_cvode_accuracy",
        modal: false,
        solver: Solver::Own(Method::Radau5),
        span: Span::AtKluAccuracy,
    },
    Case {
        id: "full_fe_implicit_euler",
        modal: false,
        solver: Solver::Own(Method::ImplicitEuler),
        span: Span::Searched,
    },
    Case {
        id: "full_fe_cvode_klu",
        modal: false,
        solver: bdf2(LinearSolver::Klu),
        span: Span::Searched,
    },
    Case {
        id: "full_fe_cvode_klu_first_10ms",
        modal: false,
        solver: Solver::Bdf(BdfSettings {
            linear_solver: LinearSolver::Klu,
            max_order: None,
            stability_limit_detection: false,
        }),
        span: Span::FirstAtKlu(0.01),
    },
    Case {
        id: "full_fe_cvode_band_first_2ms",
        modal: false,
        solver: bdf2(LinearSolver::Band),
        span: Span::FirstAtKlu(0.002),
    },
    Case {
        id: "full_fe_cvode_gmres_first_2ms",
        modal: false,
        solver: bdf2(LinearSolver::Gmres),
        span: Span::FirstAtKlu(0.002),
    },
    Case {
        id: "full_fe_diffsol_esdirk34",
        modal: false,
        solver: Solver::Diffsol(peer::Method::Esdirk34),
        span: Span::Searched,
    },
    Case {
        id: "modal_4khz_dopri5",
        modal: true,
        solver: Solver::Own(Method::Dopri5),
        span: Span::Searched,
    },
    Case {
        id: "modal_4khz_radau5",
        modal: true,
        solver: Solver::Own(Method::Radau5),
        span: Span::Searched,
    },
    Case {
        id: "modal_4khz_cvode",
        modal: true,
        solver: bdf2(LinearSolver::Dense),
        span: Span::Searched,
    },
    Case {
        id: "modal_4khz_diffsol_bdf",
        modal: true,
        solver: Solver::Diffsol(peer::Method::Bdf),
        span: Span::Searched,
    },
    Case {
        id: "modal_4khz_diffsol_tr_bdf2",
        modal: true,
        solver: Solver::Diffsol(peer::Method::TrBdf2),
        span: Span::Searched,
    },
    Case {
        id: "modal_4khz_diffsol_esdirk34",
        modal: true,
        solver: Solver::Diffsol(peer::Method::Esdirk34),
        span: Span::Searched,
    },
];

/// `flexible-f2` in the formulation asked for.
fn base(modal: bool) -> Scenario {
    let mut s = catalogue::builtin("flexible-f2").expect("flexible-f2 is built in");
    if let Some(f) = s.model.track.flexible.as_mut() {
        f.formulation = if modal {
            FormulationSpec::Modal { cutoff: CUTOFF }
        } else {
            FormulationSpec::Full
        };
    }
    s
}

/// The scenario configured for `solver` at `setting` (shortened for a
/// [`Span::FirstAtKlu`] case).
fn configured(modal: bool, solver: Solver, setting: Setting, span: Span) -> Scenario {
    let mut s = base(modal);
    s.run.integrator = solver_spec(solver, setting);
    if let Span::FirstAtKlu(d) = span {
        s.run.duration = d;
    }
    s
}

/// One run of `s` from the built `plant` by `solver` at `setting` (the
/// own methods by `run_built`, diffsol by [`peer::run_built`]): the window
/// max of |w| \[N\] and the work.
fn run_once(solver: Solver, s: &Scenario, plant: &ScenarioPlant, setting: Setting) -> (f64, Work) {
    if let Solver::Diffsol(method) = solver {
        let (max, _, work) =
            peer::run_built(plant, &s.run, method, setting.value()).expect("the run succeeds");
        return (max, work);
    }
    let out = run_built(&s.name, plant, &s.run, None).expect("the run succeeds");
    (out.summary.abrasion.max, Work::of(&out.summary.statistics))
}

/// What the group found for one case.
struct Row {
    case: Case,
    found: Found,
    /// Simulated time of the timed run \[s\].
    simulated: f64,
    /// Work of the timed run (the shortened span's for those cases).
    work: String,
}

/// The references, computed once when the first case of a formulation runs.
#[derive(Default)]
struct References {
    full: Option<Reference>,
    modal: Option<Reference>,
}

impl References {
    fn get(&mut self, modal: bool) -> &Reference {
        if modal {
            self.modal.get_or_insert_with(|| {
                let r = Reference::by(
                    &base(true),
                    (Solver::Own(Method::Dopri5), Setting::Rtol(1e-10)),
                    (Solver::Own(Method::Radau5), Setting::Rtol(1e-9)),
                );
                eprintln!("flexible_e4 (modal {CUTOFF} Hz): {}", r.describe());
                r
            })
        } else {
            self.full.get_or_insert_with(|| {
                let r = Reference::by(
                    &base(false),
                    (Solver::Own(Method::Radau5), Setting::Rtol(1e-10)),
                    (Solver::Own(Method::Radau5), Setting::Rtol(1e-9)),
                );
                eprintln!("flexible_e4 (full FE): {}", r.describe());
                r
            })
        }
    }
}

/// The group (see the module documentation).
pub fn flexible_e4(c: &mut Criterion) {
    let started = SystemTime::now();
    let mut group = c.benchmark_group("flexible_e4");
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(5));
    let mut refs = References::default();
    let mut rows: Vec<Row> = Vec::new();
    let mut printed_machine = false;
    for case in CASES {
        // Built when the case is selected: the search, then the plant.
        let mut prepared: Option<(Scenario, ScenarioPlant, Setting)> = None;
        group.bench_function(case.id, |b| {
            let (s, plant, setting) = prepared.get_or_insert_with(|| {
                if !printed_machine {
                    eprintln!("flexible_e4: {}", machine());
                    printed_machine = true;
                }
                let row = prepare(case, &mut refs, &rows);
                let s = configured(case.modal, case.solver, row.found.setting, case.span);
                let plant = ScenarioPlant::new(&s).expect("the plant builds");
                let setting = row.found.setting;
                rows.push(row);
                (s, plant, setting)
            });
            b.iter(|| black_box(run_once(case.solver, s, black_box(&*plant), *setting).0));
        });
    }
    let s = base(true);
    group.bench_function("modal_basis_4khz", |b| {
        b.iter(|| {
            black_box(
                ScenarioPlant::new(black_box(&s))
                    .expect("the plant builds")
                    .dim(),
            )
        });
    });
    group.finish();
    if !rows.is_empty() {
        summary(&rows, &refs, started);
    }
}

/// What the search found for `full_fe_cvode_klu`: its row's, or (when it
/// was not selected) a search of its own.
fn klu_found(s: &Scenario, refs: &mut References, rows: &[Row]) -> Found {
    rows.iter()
        .find(|r| r.case.id == "full_fe_cvode_klu")
        .map(|r| r.found.clone())
        .unwrap_or_else(|| {
            let reference = refs.get(false).clone();
            let klu = bdf2(LinearSolver::Klu);
            let initial = Setting::Rtol(1e-5);
            search_from(s, &reference, klu, initial, TARGET, BUDGET_S, MAX_TRIALS)
        })
}

/// Searches (or takes over) the case's setting and prints its line.
fn prepare(case: Case, refs: &mut References, rows: &[Row]) -> Row {
    let s = base(case.modal);
    let found = match case.span {
        Span::Searched => {
            let reference = refs.get(case.modal).clone();
            // Every method by its tolerance (implicit Euler too: its
            // adaptive control, a fixed step would need ~1e5 steps); CVODE
            // and implicit Euler from 1e-5, where a full FE run takes
            // seconds (their cost grows fastest with the tolerance).
            let initial = match case.solver {
                Solver::Own(Method::Radau5 | Method::Dopri5)
                | Solver::Diffsol(peer::Method::TrBdf2 | peer::Method::Esdirk34) => {
                    Setting::Rtol(1e-6)
                }
                _ => Setting::Rtol(1e-5),
            };
            search_from(
                &s,
                &reference,
                case.solver,
                initial,
                TARGET,
                BUDGET_S,
                MAX_TRIALS,
            )
        }
        Span::AtKluAccuracy => {
            let klu = klu_found(&s, refs, rows);
            let reference = refs.get(false).clone();
            let mut found = search_from(
                &s,
                &reference,
                case.solver,
                Setting::Rtol(1e-5),
                klu.error,
                BUDGET_S,
                MAX_TRIALS,
            );
            found.note = Some(format!(
                "searched for the error full_fe_cvode_klu reached, {:.2e}, not for the target \
                 {TARGET:.0e}{}",
                klu.error,
                found.note.map(|n| format!(" ({n})")).unwrap_or_default()
            ));
            found
        }
        Span::FirstAtKlu(_) => {
            let klu = klu_found(&s, refs, rows);
            Found {
                note: Some(format!(
                    "timed on the first {} ms at full_fe_cvode_klu's setting; its error is that run's",
                    match case.span {
                        Span::FirstAtKlu(d) => d * 1e3,
                        Span::Searched | Span::AtKluAccuracy => 0.0,
                    }
                )),
                ..klu
            }
        }
    };
    let timed = configured(case.modal, case.solver, found.setting, case.span);
    let simulated = timed.run.duration;
    let plant = ScenarioPlant::new(&timed).expect("the plant builds");
    let work = run_once(case.solver, &timed, &plant, found.setting)
        .1
        .describe();
    let model_error = if case.modal {
        let full = refs.get(false);
        format!(
            "; modal against full FE: max {:+.3} %",
            100.0 * (found.outcome.max - full.max) / full.max
        )
    } else {
        String::new()
    };
    eprintln!(
        "flexible_e4/{}: {} states; {}; relative error of the window max |w| {:.2e} (target \
         {TARGET:.0e}){model_error}; timed run ({simulated} s simulated): {work}; search: {} runs{}",
        case.id,
        plant.dim(),
        found.setting.describe(),
        found.error,
        found.trials,
        found
            .note
            .as_ref()
            .map(|n| format!("; NOTE: {n}"))
            .unwrap_or_default()
    );
    Row {
        case,
        found,
        simulated,
        work,
    }
}

/// Prints and writes the group's table.
fn summary(rows: &[Row], refs: &References, since: SystemTime) {
    let median = |id: &str| median_seconds_in("flexible_e4", id, since);
    // Cost per simulated second, so the shortened spans compare.
    let per_second = |r: &Row| median(r.case.id).map(|t| t / r.simulated);
    let best_cvode = rows
        .iter()
        .filter(|r| !r.case.modal && matches!(r.case.solver, Solver::Bdf(_)))
        .filter_map(|r| per_second(r).map(|c| (r.case.id, c)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let mut md = String::new();
    let _ = writeln!(md, "Machine: {}\n", machine());
    for r in [&refs.full, &refs.modal].into_iter().flatten() {
        let _ = writeln!(md, "- {}", r.describe());
    }
    let _ = writeln!(
        md,
        "\n| id | setting | error of max abs(w) | median | simulated | RTF | / CVODE's best | work of the timed run |\n|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let t = median(r.case.id);
        let ratio = match (per_second(r), best_cvode) {
            (Some(a), Some((_, b))) if !r.case.modal => format!("{:.3}", a / b),
            _ => "-".into(),
        };
        let mark = if r.found.on_target {
            ""
        } else {
            " (off target)"
        };
        let _ = writeln!(
            md,
            "| `{}` | {} | {:.2e}{mark} | {} | {} s | {} | {ratio} | {} |",
            r.case.id,
            r.found.setting.describe(),
            r.found.error,
            t.map_or("n/a".into(), |t| format!("{t:.3} s")),
            r.simulated,
            t.map_or("n/a".into(), |t| format!("{:.3}", r.simulated / t)),
            r.work
        );
    }
    let own_full = rows
        .iter()
        .filter(|r| !r.case.modal && matches!(r.case.solver, Solver::Own(_)) && r.found.on_target)
        .filter_map(|r| per_second(r).map(|c| (r.case.id, c)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    if let (Some((id, a)), Some((cid, b))) = (own_full, best_cvode) {
        let cvode_on_target = rows.iter().any(|r| r.case.id == cid && r.found.on_target);
        let _ = writeln!(
            md,
            "\nHeadline (full FE): the fastest own method on the target, `{id}`, takes {:.3} x \
             the time per simulated second of CVODE's fastest configuration, `{cid}` (target \
             <= 0.5 at matched accuracy){}.",
            a / b,
            if cvode_on_target {
                ""
            } else {
                "; CVODE did not reach the target within the budget, so this compares an \
                 accurate run with a less accurate one: see the line below for the two at the \
                 same accuracy"
            }
        );
    }
    let klu = rows.iter().find(|r| r.case.id == "full_fe_cvode_klu");
    let at = rows
        .iter()
        .find(|r| r.case.id == "full_fe_radau5_at_cvode_accuracy");
    if let (Some(k), Some(a)) = (klu, at)
        && let (Some(tk), Some(ta)) = (per_second(k), per_second(a))
    {
        let _ = writeln!(
            md,
            "\nAt the accuracy CVODE reaches within the budget ({:.2e}): Radau5 ({:.2e}) takes \
             {:.3} x CVODE's (KLU) time.",
            k.found.error,
            a.found.error,
            ta / tk
        );
    }
    // The modal plant: the peer's fastest against the rest's, both on target.
    let modal_fastest = |peer: bool| {
        rows.iter()
            .filter(|r| r.case.modal && r.found.on_target)
            .filter(|r| matches!(r.case.solver, Solver::Diffsol(_)) == peer)
            .filter_map(|r| median(r.case.id).map(|t| (r.case.id, t)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    };
    if let (Some((pid, tp)), Some((oid, to))) = (modal_fastest(true), modal_fastest(false)) {
        let _ = writeln!(
            md,
            "\nModal (on the target): diffsol's fastest, `{pid}`, takes {:.3} x the time of the \
             fastest of the others run, `{oid}`.",
            tp / to
        );
    }
    for r in rows {
        if let Some(n) = &r.found.note {
            let _ = writeln!(md, "\nNote on `{}`: {n}.", r.case.id);
        }
    }
    eprintln!("\n{md}");
    // A run of some of the cases does not overwrite the whole group's table.
    let name = if rows.len() == CASES.len() {
        "summary.md"
    } else {
        "summary-partial.md"
    };
    let dir = criterion_dir().join("flexible_e4");
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = std::fs::write(dir.join(name), &md);
    }
}

/// Bays of the scaling sweep (the full FE plant grows from 1640 to 26 240 states).
pub const SCALING_BAYS: [usize; 5] = [20, 40, 80, 160, 320];
/// Elements per bay of the `ne` sweep (24 bays: 408 to 1968 states).
pub const SCALING_ELEMENTS: [usize; 5] = [4, 8, 12, 16, 20];

/// Least-squares slope of `ln y` against `ln x`.
fn log_log_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + x.ln() / n, b + y.ln() / n)
    });
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        let dx = x.ln() - mx;
        (a + dx * (y.ln() - my), b + dx * dx)
    });
    sxy / sxx
}

/// One point of a sweep: its label, states, steps and median run \[s\].
struct ScalingPoint {
    label: String,
    states: usize,
    steps: u64,
    median: f64,
}

/// Times `flexible-f2` on the full FE plant with `bays` bays of `ne`
/// elements as criterion id `id` (a run from a built plant per iteration).
fn scaling_point(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: &str,
    bays: usize,
    ne: usize,
) -> Option<ScalingPoint> {
    let mut s = configured(
        false,
        Solver::Own(Method::Radau5),
        Setting::Rtol(1e-5),
        Span::Searched,
    );
    if let Some(f) = s.model.track.flexible.as_mut() {
        f.bays = bays;
        f.elements_per_bay = ne;
    }
    let plant = ScenarioPlant::new(&s).expect("the plant builds");
    let out = run_built(&s.name, &plant, &s.run, None).expect("the run succeeds");
    let steps = out.summary.statistics.steps;
    eprintln!(
        "flexible_scaling/{id}: {} states; steps {steps}; window mean abs(w) {:.6e} N",
        plant.dim(),
        out.summary.abrasion.mean
    );
    let mut times = Vec::new();
    group.bench_function(id, |b| {
        b.iter_custom(|iterations| {
            let start = std::time::Instant::now();
            for _ in 0..iterations {
                let out =
                    run_built(&s.name, black_box(&plant), &s.run, None).expect("the run succeeds");
                black_box(out.summary.abrasion.max);
            }
            let elapsed = start.elapsed();
            times.push(elapsed.as_secs_f64() / iterations.max(1) as f64);
            elapsed
        });
    });
    times.sort_by(f64::total_cmp);
    times.get(times.len() / 2).map(|&median| ScalingPoint {
        label: id.to_string(),
        states: plant.dim(),
        steps,
        median,
    })
}

/// The table of a sweep and its log-log slopes (per step, per run).
fn scaling_table(title: &str, rows: &[ScalingPoint]) -> String {
    let per_step: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.states as f64, r.median / r.steps.max(1) as f64))
        .collect();
    let per_run: Vec<(f64, f64)> = rows.iter().map(|r| (r.states as f64, r.median)).collect();
    let mut md = format!(
        "{title}\n\n| case | states | steps | median run [s] | per step [ms] | RTF |\n|---|---|---|---|---|---|\n"
    );
    for r in rows {
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} | {:.3} | {:.3} |\n",
            r.label,
            r.states,
            r.steps,
            r.median,
            1e3 * r.median / r.steps.max(1) as f64,
            0.14 / r.median
        ));
    }
    if rows.len() >= 2 {
        md.push_str(&format!(
            "\nlog-log slope against the states: per step {:.3}, per run {:.3}\n",
            log_log_slope(&per_step),
            log_log_slope(&per_run)
        ));
    }
    md
}

/// Group `flexible_scaling`: `flexible-f2` on the full FE plant (Radau5
/// rtol 1e-5, sparse LU), the track grown two ways: n_bays from 20 to 320
/// at 20 elements per bay (ids `<n>_bays`; the wheel's path in the
/// middle, so the window's physics is the same and only the track around
/// it grows), and `ne` from 4 to 20 elements per bay at 24 bays (ids
/// `ne_<n>`; the mesh refines, so the step count changes with the element
/// modes). Each timed iteration is a run from a built plant; the median
/// over the run's step count is the cost per step. After the group the
/// tables and the log-log slopes of the cost per step and per run against
/// the number of states are printed and written to `<criterion
/// dir>/flexible_scaling/summary.md` (issue 13's target: a slope of at
/// most 1.2 per step over n_bays).
pub fn flexible_scaling(c: &mut Criterion) {
    if !crate::common::solvers_group_selected("flexible_scaling") {
        return;
    }
    let mut group = c.benchmark_group("flexible_scaling");
    group.sample_size(10);
    let bays: Vec<ScalingPoint> = SCALING_BAYS
        .iter()
        .filter_map(|&n| scaling_point(&mut group, &format!("{n}_bays"), n, 20))
        .collect();
    let elements: Vec<ScalingPoint> = SCALING_ELEMENTS
        .iter()
        .filter_map(|&ne| scaling_point(&mut group, &format!("ne_{ne}"), 24, ne))
        .collect();
    group.finish();
    if bays.len() + elements.len() < 2 {
        return;
    }
    let md = format!(
        "{}\n{}",
        scaling_table("n_bays at 20 elements per bay", &bays),
        scaling_table("elements per bay at 24 bays", &elements)
    );
    eprintln!("{md}");
    let dir = criterion_dir().join("flexible_scaling");
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = std::fs::write(dir.join("summary.md"), &md);
    }
}
