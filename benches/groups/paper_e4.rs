//! Group `paper_e4`: one full E4 simulation per integrator, at
//! settings that give the same accuracy.
//!
//! The scenario is `paper-e4` as built in (0.5 s, 7.5 m at 15 m/s, outputs
//! every millimetre, window 5-7 m), run as `run_scenario` runs it: each
//! timed iteration assembles the plant, tabulates the irregularity,
//! integrates from the static equilibrium, evaluates the outputs at every
//! sample and forms the window's statistics and spectra. diffsol's BDF
//! (`diffsol_bdf`) does the same steps on the same plant
//! (`common::peer`).
//!
//! The accuracy is the relative error of the window max of |w| against a
//! reference at rtol 1e-12 (Dormand-Prince, cross-checked against CVODE,
//! both printed). The settings are searched at start-up (the preset is
//! still being calibrated, so nothing is hard-coded): each method's
//! tolerance or step is adjusted until the error is within a factor 2 of
//! [`TARGET`]. Implicit Euler, first order, cannot reach it in reasonable
//! time: it runs at the smallest step that fits [`BUDGET_S`] per run, and
//! its line says so.
//!
//! After the group, a table of criterion's median times, the errors and
//! the ratios to CVODE is printed and written to
//! `<criterion dir>/paper_e4/summary.md` (and `.csv`).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::{Duration, SystemTime};

use criterion::Criterion;
use railwear_sim::{Scenario, run_scenario};
use std::hint::black_box;

use crate::common::{
    Found, Reference, Setting, Solver, machine, peer, scenario, search, solver_spec,
};

/// Target relative error of the window max of |w|.
pub const TARGET: f64 = 1e-6;
/// CPU seconds one run may take in the search (implicit Euler's limit).
pub const BUDGET_S: f64 = 2.0;
/// Most runs the search makes per method.
const MAX_TRIALS: usize = 14;

/// What the group found for one method.
struct Row {
    solver: Solver,
    found: Found,
}

/// The scenario with the method's settings, ready to run.
fn configured(base: &Scenario, solver: Solver, setting: Setting) -> Scenario {
    let mut s = base.clone();
    if matches!(solver, Solver::Own(_) | Solver::Bdf(_)) {
        s.run.integrator = solver_spec(solver, setting);
    }
    s
}

/// One timed iteration: a full run; returns the window max of |w|.
fn run_once(s: &Scenario, solver: Solver, setting: Setting) -> f64 {
    match solver {
        Solver::Own(_) | Solver::Bdf(_) => {
            run_scenario(s, None)
                .expect("the run succeeds")
                .summary
                .abrasion
                .max
        }
        Solver::Diffsol(method) => {
            peer::run_untimed(s, method, setting.value())
                .expect("the run succeeds")
                .0
        }
    }
}

/// The group: see the module documentation.
pub fn paper_e4(c: &mut Criterion) {
    let started = SystemTime::now();
    let mut context: Option<(Scenario, Reference)> = None;
    let mut rows: Vec<Row> = Vec::new();
    let mut group = c.benchmark_group("paper_e4");
    // Implicit Euler takes up to BUDGET_S per run.
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(5));
    for solver in Solver::ALL {
        group.bench_function(solver.id(), |b| {
            // Only when this benchmark is selected, once.
            if !rows.iter().any(|r| r.solver == solver) {
                let (base, reference) = context.get_or_insert_with(|| {
                    let s = scenario("paper-e4", None);
                    let r = Reference::of(&s);
                    eprintln!("paper_e4: {}", machine());
                    eprintln!("paper_e4: {}", r.describe());
                    (s, r)
                });
                let found = search(base, reference, solver, TARGET, BUDGET_S, MAX_TRIALS);
                let (_, error_mean) = reference.errors(&found.outcome);
                eprintln!(
                    "paper_e4/{}: {}; relative error of the window max |w| {:.2e} (mean {:.2e}), \
                     target {TARGET:.0e}; {}; search: {} runs{}",
                    solver.id(),
                    found.setting.describe(),
                    found.error,
                    error_mean,
                    found.outcome.work.describe(),
                    found.trials,
                    found
                        .note
                        .as_ref()
                        .map(|n| format!("; NOTE: {n}"))
                        .unwrap_or_default(),
                );
                rows.push(Row { solver, found });
            }
            let (base, _) = context.as_ref().expect("set above");
            let setting = rows
                .iter()
                .find(|r| r.solver == solver)
                .expect("pushed above")
                .found
                .setting;
            let s = configured(base, solver, setting);
            b.iter(|| black_box(run_once(black_box(&s), solver, setting)));
        });
    }
    group.finish();
    if let Some((_, reference)) = &context {
        summary(&rows, reference, started);
    }
}

/// Where criterion writes its results: as criterion finds it
/// (`CRITERION_HOME`, else `$CARGO_TARGET_DIR/criterion`, else the
/// workspace's `target/criterion`).
pub fn criterion_dir() -> PathBuf {
    if let Some(p) = std::env::var_os("CRITERION_HOME") {
        return PathBuf::from(p);
    }
    if let Some(p) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(p).join("criterion");
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/criterion")
}

/// Criterion's median time [s] of `<group>/<id>`, if criterion measured
/// it in this process (a file older than `since` is a previous run's, and
/// `--test` mode measures nothing).
pub fn median_seconds_in(group: &str, id: &str, since: SystemTime) -> Option<f64> {
    let path = criterion_dir()
        .join(group)
        .join(id)
        .join("new/estimates.json");
    if std::fs::metadata(&path).ok()?.modified().ok()? < since {
        return None;
    }
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some(v["median"]["point_estimate"].as_f64()? * 1e-9)
}

/// Prints and writes the table of the group's results.
fn summary(rows: &[Row], reference: &Reference, since: SystemTime) {
    let median_seconds = |id: &str| median_seconds_in("paper_e4", id, since);
    let cvode = rows
        .iter()
        .find(|r| r.solver.id() == "cvode")
        .and_then(|_| median_seconds("cvode"));
    let mut md = String::new();
    let mut csv = String::from(
        "id,setting,value,error_max,error_mean,median_s,ratio_to_cvode,steps,rejected,rhs,\
         jacobians,lu,newton,on_target\n",
    );
    let _ = writeln!(md, "Machine: {}", machine());
    let _ = writeln!(md, "{}\n", reference.describe());
    let _ = writeln!(
        md,
        "| id | setting | error of max abs(w) | error of mean abs(w) | median time | / CVODE | \
         steps | rhs | jacobians | LU |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let id = r.solver.id();
        let t = median_seconds(id);
        let ratio = match (t, cvode) {
            (Some(t), Some(c)) => Some(t / c),
            _ => None,
        };
        let (_, emean) = reference.errors(&r.found.outcome);
        let w = &r.found.outcome.work;
        let fmt_t = t.map_or("n/a".into(), |t| format!("{:.2} ms", t * 1e3));
        let fmt_r = ratio.map_or("n/a".into(), |x| format!("{x:.3}"));
        let mark = if r.found.on_target {
            ""
        } else {
            " (off target)"
        };
        let _ = writeln!(
            md,
            "| `{id}` | {} | {:.2e}{mark} | {:.2e} | {fmt_t} | {fmt_r} | {} | {} | {} | {} |",
            r.found.setting.describe(),
            r.found.error,
            emean,
            w.steps,
            w.rhs,
            w.jacobians,
            w.lu,
        );
        let _ = writeln!(
            csv,
            "{id},{},{:e},{:e},{:e},{},{},{},{}",
            r.found.setting.kind(),
            r.found.setting.value(),
            r.found.error,
            emean,
            t.map_or(String::new(), |t| format!("{t:e}")),
            ratio.map_or(String::new(), |x| format!("{x:e}")),
            w.csv(),
            r.found.on_target,
        );
    }
    let own_fastest = rows
        .iter()
        .filter(|r| matches!(r.solver, Solver::Own(_)) && r.solver.id() != "cvode")
        .filter(|r| r.found.on_target)
        .filter_map(|r| median_seconds(r.solver.id()).map(|t| (r.solver.id(), t)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    if let (Some((id, t)), Some(c)) = (own_fastest, cvode) {
        let _ = writeln!(
            md,
            "\nHeadline: the fastest own integrator at the matched accuracy, `{id}`, takes \
             {:.3} x CVODE's time ({:.2} ms against {:.2} ms; target <= 0.5).",
            t / c,
            t * 1e3,
            c * 1e3
        );
    }
    for r in rows {
        if let Some(n) = &r.found.note {
            let _ = writeln!(md, "\nNote on `{}`: {n}.", r.solver.id());
        }
    }
    eprintln!("\n{md}");
    let dir = criterion_dir().join("paper_e4");
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = std::fs::write(dir.join("summary.md"), &md);
        let _ = std::fs::write(dir.join("summary.csv"), &csv);
        eprintln!(
            "paper_e4: table written to {}",
            dir.join("summary.md").display()
        );
    }
}
