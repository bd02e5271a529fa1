//! Speed sweep: `cargo bench --bench speed_sweep`.
//!
//! E4's model (`paper-e4`) at 0.5 to 30 m/s over the same 7.5 m of track
//! (duration `7.5 m / v`, outputs every millimetre, window kept at 5-7 m).
//! The creep damping of the torsional mode grows as `1/v` (linear regime:
//! `f11 r^2 / v`), so the problem stiffens as the vehicle slows. Each
//! integrator runs at one relative tolerance, [`RTOL`] (implicit Euler
//! adaptive, at the same tolerance); RK4 at its largest stable step, found
//! by search at each speed (see `common::rk4_largest_stable_step`). Every
//! run's error against its own reference (Dormand-Prince at rtol 1e-12 at
//! that speed) is reported beside the cost: median thread CPU time of
//! three runs (one for a run over a second) and the right-hand side
//! evaluations.
//!
//! Writes `docs/speed_sweep.csv` and `docs/speed_sweep.png` (into
//! `$BENCH_OUT` instead of `docs/` when that is set). `--quick` runs three
//! speeds only.
// A bench stops at the first failure.
#![allow(clippy::expect_used, clippy::panic)]

mod common;

use std::fmt::Write as _;
use std::path::PathBuf;

use common::plot::{Panel, Series, colour_of, log_log};
use common::{
    Outcome, Reference, Setting, Solver, fixed_cost, machine, rk4_largest_stable_step, run,
    run_median, scenario,
};
use railwear_methods::Method;
use railwear_model::{Plant, linearise};

/// The relative tolerance of the adaptive methods.
const RTOL: f64 = 1e-8;
/// RK4's step counts as stable while the errors of the window max and
/// mean of |w| stay below this.
const RK4_STABLE_ERROR: f64 = 1e-2;
/// Runs longer than this [s CPU] are repeated once only.
const LONG_RUN_S: f64 = 1.0;

/// Where the files go: `$BENCH_OUT`, else the workspace's `docs/`.
fn out_dir() -> PathBuf {
    std::env::var_os("BENCH_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs"))
}

/// The series of the sweep, in plotting order.
const SERIES: [(&str, Solver); 5] = [
    ("rk4 (largest stable step)", Solver::Own(Method::Rk4)),
    ("dopri5", Solver::Own(Method::Dopri5)),
    (
        "implicit_euler (adaptive)",
        Solver::Own(Method::ImplicitEuler),
    ),
    ("cvode", Solver::Own(Method::Cvode)),
    ("diffsol_bdf", Solver::DIFFSOL_BDF),
];

/// Median-of-three (or one, for long runs) of `solver` at `setting`.
fn measure(
    sc: &railwear_sim::Scenario,
    solver: Solver,
    setting: Setting,
) -> Result<(Outcome, usize), String> {
    let first = run(sc, solver, setting)?;
    if first.seconds > LONG_RUN_S {
        Ok((first, 1))
    } else {
        run_median(sc, solver, setting, 3).map(|o| (o, 3))
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if !common::selected(&args, "speed_sweep") {
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    let speeds: &[f64] = if quick {
        &[1.0, 15.0, 30.0]
    } else {
        &[0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 30.0]
    };
    let dir = out_dir();
    std::fs::create_dir_all(&dir).expect("the output folder can be created");
    eprintln!("speed_sweep: {}", machine());
    let mut csv = String::from(
        "speed_m_s,duration_s,torsion_damping_ratio,fastest_decay_1_s,series,setting,value,error_max,error_mean,\
         cpu_s,repeats,steps,rejected,rhs,jacobians,lu,newton,reference_max,fixed_cost_s\n",
    );
    let mut time_pts: Vec<Vec<(f64, f64)>> = vec![Vec::new(); SERIES.len()];
    let mut rhs_pts: Vec<Vec<(f64, f64)>> = vec![Vec::new(); SERIES.len()];
    let mut err_pts: Vec<Vec<(f64, f64)>> = vec![Vec::new(); SERIES.len()];
    for &v in speeds {
        let sc = scenario("paper-e4", Some(v));
        let plant = Plant::new(&sc.model).expect("the plant builds");
        let lin = linearise(&plant).expect("the plant linearises");
        let zeta = lin.mode("phi").map_or(f64::NAN, |m| m.damping_ratio);
        // The stiffness: the fastest decay rate of the linearisation.
        let fastest = lin.modes.iter().map(|m| -m.real).fold(0.0, f64::max);
        let reference = Reference::of(&sc);
        let fixed = fixed_cost(&sc).total();
        eprintln!(
            "v = {v} m/s ({:.2} s): linearised torsional damping ratio {zeta:.3}, fastest decay \
             rate {fastest:.3e} 1/s; {}; fixed cost {:.2} ms",
            sc.run.duration,
            reference.describe(),
            fixed * 1e3
        );
        for (i, (label, solver)) in SERIES.iter().enumerate() {
            let result = if *solver == Solver::Own(Method::Rk4) {
                rk4_largest_stable_step(&sc, &reference, RK4_STABLE_ERROR).and_then(|(h, _)| {
                    measure(&sc, *solver, Setting::Step(h)).map(|r| (Setting::Step(h), r))
                })
            } else {
                measure(&sc, *solver, Setting::Rtol(RTOL)).map(|r| (Setting::Rtol(RTOL), r))
            };
            match result {
                Ok((setting, (o, repeats))) => {
                    let (emax, emean) = reference.errors(&o);
                    let w = &o.work;
                    eprintln!(
                        "  {label:<28} {:<18} error max {emax:.2e} mean {emean:.2e}  {:>10.3} ms  {}",
                        setting.describe(),
                        o.seconds * 1e3,
                        w.describe()
                    );
                    let _ = writeln!(
                        csv,
                        "{v},{},{zeta:e},{fastest:e},{label},{},{:e},{emax:e},{emean:e},{:e},{repeats},{},{:e},{fixed:e}",
                        sc.run.duration,
                        setting.kind(),
                        setting.value(),
                        o.seconds,
                        w.csv(),
                        reference.max,
                    );
                    time_pts[i].push((v, o.seconds));
                    rhs_pts[i].push((v, w.rhs as f64));
                    err_pts[i].push((v, emax));
                }
                Err(e) => {
                    eprintln!("  {label:<28} failed: {e}");
                    let _ = writeln!(
                        csv,
                        "{v},{},{zeta:e},{fastest:e},{label},,,,,,0,,,,,,,{:e},{fixed:e}",
                        sc.run.duration, reference.max
                    );
                }
            }
        }
    }
    let series = |pts: &[Vec<(f64, f64)>]| {
        SERIES
            .iter()
            .zip(pts)
            .map(|((label, _), p)| Series {
                label: (*label).to_string(),
                points: p.clone(),
                colour: colour_of(label),
            })
            .collect::<Vec<_>>()
    };
    let panels = [
        Panel {
            title: format!("E4 over 7.5 m: CPU time (rtol {RTOL:.0e})"),
            x_label: "speed [m/s]".into(),
            y_label: "CPU time per run [s]".into(),
            series: series(&time_pts),
            guides: Vec::new(),
            levels: Vec::new(),
        },
        Panel {
            title: "right-hand side evaluations".into(),
            x_label: "speed [m/s]".into(),
            y_label: "evaluations per run".into(),
            series: series(&rhs_pts),
            guides: Vec::new(),
            levels: Vec::new(),
        },
        Panel {
            title: "error of the window max of |w|".into(),
            x_label: "speed [m/s]".into(),
            y_label: "relative error".into(),
            series: series(&err_pts),
            guides: Vec::new(),
            levels: Vec::new(),
        },
    ];
    let png = dir.join("speed_sweep.png");
    match log_log(&png, &panels, 1800, 600) {
        Ok(()) => eprintln!("wrote {}", png.display()),
        Err(e) => eprintln!("no plot: {e}"),
    }
    let path = dir.join("speed_sweep.csv");
    std::fs::write(&path, csv).expect("the CSV can be written");
    eprintln!("wrote {}", path.display());
}
