//! Work-precision sweep on E3 and E4: `cargo bench --bench work_precision`.
//!
//! For each experiment, each integrator runs over a grid of tolerances
//! (adaptive methods) or steps (fixed-step methods); every run is a full
//! `run_scenario` (or the same steps for diffsol), and its error is the
//! relative error of the window max and of the window mean of |w| against
//! the reference (Dormand-Prince at rtol 1e-12, cross-checked against
//! CVODE). The cost is the median thread CPU time of three runs (one for a
//! run over a second), and the work counters of the last.
//!
//! Writes `docs/work_precision.csv` and `docs/work_precision_e3.png`,
//! `docs/work_precision_e4.png` (into `$BENCH_OUT` instead of `docs/` when
//! that is set). `--quick` runs a coarse grid (for testing the bench).
//!
//! `cargo bench --bench work_precision -- flexible` runs the flexible
//! track's sweep instead ([`flexible`]): `flexible-f2` on the full FE plant
//! (Radau5, CVODE with KLU and orders capped at 2, implicit Euler) and on
//! the modal plant to 4 kHz (Dormand-Prince, Radau5), one run per setting,
//! into `work_precision_flexible.csv` and `work_precision_flexible.png`.
// A bench stops at the first failure.
#![allow(clippy::expect_used, clippy::panic)]

mod common;

use std::fmt::Write as _;
use std::path::PathBuf;

use common::plot::{Panel, Series, colour_of, log_log};
use common::{
    CVODE_CHECK_RTOL, Reference, Setting, Solver, fixed_cost, machine, rel, run_median, scenario,
};
use railwear_methods::Method;

/// Runs longer than this [s CPU] are repeated once only.
const LONG_RUN_S: f64 = 1.0;
/// A series stops after a run longer than this [s CPU].
const SERIES_LIMIT_S: f64 = 3.0;

/// One series of the sweep: a solver and its grid of settings.
struct Sweep {
    label: &'static str,
    solver: Solver,
    grid: Vec<Setting>,
}

/// `10^(a), 10^(a - step), ...` down to `10^b`.
fn decades(a: f64, b: f64, per_decade: usize) -> Vec<f64> {
    let n = ((a - b) * per_decade as f64).round() as usize;
    (0..=n)
        .map(|i| 10f64.powf(a - i as f64 / per_decade as f64))
        .collect()
}

/// Relative tolerances `10^a` down to `10^b`, one per decade (`quick`) or
/// two.
fn rtol_settings(a: f64, b: f64, quick: bool) -> Vec<Setting> {
    decades(a, b, if quick { 1 } else { 2 })
        .into_iter()
        .map(Setting::Rtol)
        .collect()
}

/// The grids: tolerances 1e-3 to 1e-11 for the adaptive methods (CVODE
/// to 1e-13, diffsol to 1e-10), RK4 at the output interval divided by 1 to 24 (steps that
/// land on every output, which RK4 does), implicit Euler at fixed steps
/// 1e-5 to 1e-7 s and adaptive at 1e-3 to 1e-9.
fn sweeps(dt_out: f64, quick: bool) -> Vec<Sweep> {
    let rtols = |a, b| rtol_settings(a, b, quick);
    let rk4_divisors: &[u32] = if quick {
        &[1, 4, 16]
    } else {
        &[1, 2, 3, 4, 6, 8, 12, 16, 24]
    };
    let ie_steps: &[f64] = if quick {
        &[1e-5, 1e-6]
    } else {
        &[1e-5, 3e-6, 1e-6, 3e-7, 1e-7]
    };
    vec![
        Sweep {
            label: "rk4 (fixed step)",
            solver: Solver::Own(Method::Rk4),
            grid: rk4_divisors
                .iter()
                .map(|k| Setting::Step(dt_out / f64::from(*k)))
                .collect(),
        },
        Sweep {
            label: "dopri5",
            solver: Solver::Own(Method::Dopri5),
            grid: rtols(-3.0, -11.0),
        },
        Sweep {
            label: "implicit_euler (fixed step)",
            solver: Solver::Own(Method::ImplicitEuler),
            grid: ie_steps.iter().map(|h| Setting::Step(*h)).collect(),
        },
        Sweep {
            label: "implicit_euler (adaptive)",
            solver: Solver::Own(Method::ImplicitEuler),
            grid: rtols(-3.0, if quick { -6.0 } else { -9.0 }),
        },
        Sweep {
            label: "cvode",
            solver: Solver::Own(Method::Cvode),
            // Down to 1e-13, to show where its error stops improving (the
            // tightest sensible tolerance for the reference check).
            grid: rtols(-3.0, -13.0),
        },
        Sweep {
            label: "diffsol_bdf",
            solver: Solver::DIFFSOL_BDF,
            grid: rtols(-3.0, -10.0),
        },
    ]
}

/// Where the files go: `$BENCH_OUT`, else the workspace's `docs/`.
fn out_dir() -> PathBuf {
    std::env::var_os("BENCH_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs"))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    if args.iter().skip(1).any(|a| a == "flexible") {
        flexible(quick);
        return;
    }
    if !common::selected(&args, "work_precision") {
        return;
    }
    let dir = out_dir();
    std::fs::create_dir_all(&dir).expect("the output folder can be created");
    eprintln!("work_precision: {}", machine());
    let mut csv = String::from(
        "scenario,series,setting,value,error_max,error_mean,cpu_s,repeats,steps,rejected,rhs,\
         jacobians,lu,newton\n",
    );
    for (name, tag) in [("paper-e3", "e3"), ("paper-e4", "e4")] {
        let sc = scenario(name, None);
        let reference = Reference::of(&sc);
        eprintln!("{name}: {}", reference.describe());
        let fixed_parts = fixed_cost(&sc);
        let fixed = fixed_parts.total();
        eprintln!(
            "{name}: the part of a run that is not integration costs {}",
            fixed_parts.describe()
        );
        let dt_out = sc.run.output_spacing / sc.model.speed;
        let mut panels_max = Vec::new();
        let mut panels_mean = Vec::new();
        for sweep in sweeps(dt_out, quick) {
            let mut pts_max = Vec::new();
            let mut pts_mean = Vec::new();
            for &setting in &sweep.grid {
                let first = run_median(&sc, sweep.solver, setting, 1);
                let outcome = match first {
                    Ok(o) if o.seconds > LONG_RUN_S => Ok((o, 1)),
                    Ok(_) => run_median(&sc, sweep.solver, setting, 3).map(|o| (o, 3)),
                    Err(e) => Err(e),
                };
                match outcome {
                    Ok((o, repeats)) => {
                        let (emax, emean) = reference.errors(&o);
                        let w = &o.work;
                        eprintln!(
                            "{name} {:<28} {:<18} error max {emax:.2e} mean {emean:.2e}  \
                             {:>9.3} ms  {}",
                            sweep.label,
                            setting.describe(),
                            o.seconds * 1e3,
                            w.describe()
                        );
                        let _ = writeln!(
                            csv,
                            "{name},{},{},{:e},{emax:e},{emean:e},{:e},{repeats},{}",
                            sweep.label,
                            setting.kind(),
                            setting.value(),
                            o.seconds,
                            w.csv()
                        );
                        pts_max.push((emax, o.seconds));
                        pts_mean.push((emean, o.seconds));
                        if o.seconds > SERIES_LIMIT_S {
                            eprintln!(
                                "{name} {}: stops here (over {SERIES_LIMIT_S} s)",
                                sweep.label
                            );
                            break;
                        }
                    }
                    Err(e) => {
                        eprintln!(
                            "{name} {:<28} {:<18} failed: {e}",
                            sweep.label,
                            setting.describe()
                        );
                        let _ = writeln!(
                            csv,
                            "{name},{},{},{:e},,,,0,,,,,,",
                            sweep.label,
                            setting.kind(),
                            setting.value()
                        );
                    }
                }
            }
            panels_max.push(Series {
                label: sweep.label.to_string(),
                points: pts_max,
                colour: colour_of(sweep.label),
            });
            panels_mean.push(Series {
                label: sweep.label.to_string(),
                points: pts_mean,
                colour: colour_of(sweep.label),
            });
        }
        let guides = |which: usize| {
            let mut g = vec![(1e-6, "vertical: 1e-6, the paper_e4 target".to_string())];
            if let Some(c) = &reference.cvode {
                let e = if which == 0 {
                    rel(c.max, reference.max)
                } else {
                    rel(c.mean, reference.mean)
                };
                g.push((
                    e,
                    format!("vertical: CVODE at {CVODE_CHECK_RTOL:.0e} against the reference"),
                ));
            }
            g
        };
        let title = name.to_uppercase().replace("PAPER-", "");
        let level = || vec![(fixed, "horizontal: the fixed cost of a run".into())];
        let panels = [
            error_panel(&title, "max", panels_max, guides(0), level()),
            error_panel(&title, "mean", panels_mean, guides(1), level()),
        ];
        plot(
            name,
            &dir.join(format!("work_precision_{tag}.png")),
            &panels,
        );
    }
    write_table(&dir.join("work_precision.csv"), &csv);
}

/// A panel of CPU time per run against the relative error of the window
/// `what` ("max" or "mean") of |w|, with vertical `guides` and horizontal
/// `levels`.
fn error_panel(
    title: &str,
    what: &str,
    series: Vec<Series>,
    guides: Vec<(f64, String)>,
    levels: Vec<(f64, String)>,
) -> Panel {
    Panel {
        title: format!("{title}: window {what} of |w|"),
        x_label: format!("relative error of the window {what} of |w|"),
        y_label: "CPU time per run [s]".into(),
        series,
        guides,
        levels,
    }
}

/// The figure `png` of `panels` (saying so, or why not: a bench still
/// writes its table when the plot fails).
fn plot(name: &str, png: &std::path::Path, panels: &[Panel]) {
    match log_log(png, panels, 1500, 620) {
        Ok(()) => eprintln!("{name}: wrote {}", png.display()),
        Err(e) => eprintln!("{name}: no plot: {e}"),
    }
}

/// The CSV table `csv` at `path`.
fn write_table(path: &std::path::Path, csv: &str) {
    std::fs::write(path, csv).expect("the CSV can be written");
    eprintln!("wrote {}", path.display());
}

/// A flexible-track series stops after a run longer than this [s CPU].
const FLEXIBLE_SERIES_LIMIT_S: f64 = 20.0;

/// The flexible track's work-precision sweep: `flexible-f2` (24 bays of
/// 20 elements, 0.14 s at 15 m/s, window 0.6-2.1 m), the relative error
/// of the window max and mean of |w| against each formulation's reference
/// (full FE: Radau5 at rtol 1e-10; modal 4 kHz: Dormand-Prince at 1e-10),
/// against the thread CPU time of one full run (`run_scenario`: plant
/// built, modal basis included, integration, outputs). Each series runs
/// from loose to tight and stops after a run over
/// [`FLEXIBLE_SERIES_LIMIT_S`].
fn flexible(quick: bool) {
    use railwear_methods::{BdfSettings, LinearSolver};
    use railwear_model::flexible::FormulationSpec;

    let dir = out_dir();
    std::fs::create_dir_all(&dir).expect("the output folder can be created");
    eprintln!("work_precision flexible: {}", machine());
    let rtols = |a, b| rtol_settings(a, b, quick);
    let klu2 = Solver::Bdf(BdfSettings {
        linear_solver: LinearSolver::Klu,
        max_order: Some(2),
        stability_limit_detection: false,
    });
    let base = |modal: bool| {
        let mut s = scenario("flexible-f2", None);
        if let Some(f) = s.model.track.flexible.as_mut() {
            f.formulation = if modal {
                FormulationSpec::Modal { cutoff: 4000.0 }
            } else {
                FormulationSpec::Full
            };
        }
        s
    };
    let (radau5, euler, dopri5) = (
        Solver::Own(Method::Radau5),
        Solver::Own(Method::ImplicitEuler),
        Solver::Own(Method::Dopri5),
    );
    // (series, modal formulation, solver, rtol decades from loose to tight)
    let cases: [(&str, bool, Solver, [f64; 2]); 5] = [
        ("radau5, full FE", false, radau5, [-4.0, -9.0]),
        ("cvode KLU orders<=2, full FE", false, klu2, [-3.0, -8.0]),
        (
            "implicit_euler (adaptive), full FE",
            false,
            euler,
            [-3.0, -8.0],
        ),
        ("dopri5, modal 4 kHz", true, dopri5, [-4.0, -10.0]),
        ("radau5, modal 4 kHz", true, radau5, [-4.0, -10.0]),
    ];
    let references = [false, true].map(|modal| {
        let sc = base(modal);
        let r = if modal {
            Reference::by(
                &sc,
                (Solver::Own(Method::Dopri5), Setting::Rtol(1e-10)),
                (Solver::Own(Method::Radau5), Setting::Rtol(1e-9)),
            )
        } else {
            Reference::by(
                &sc,
                (Solver::Own(Method::Radau5), Setting::Rtol(1e-10)),
                (Solver::Own(Method::Radau5), Setting::Rtol(1e-9)),
            )
        };
        eprintln!(
            "flexible-f2 ({}): {}",
            if modal { "modal" } else { "full FE" },
            r.describe()
        );
        r
    });
    let mut csv = String::from(
        "series,setting,value,error_max,error_mean,cpu_s,steps,rejected,rhs,jacobians,lu,newton\n",
    );
    let mut series_max = Vec::new();
    let mut series_mean = Vec::new();
    for (colour, (label, modal, solver, [loose, tight])) in cases.into_iter().enumerate() {
        let sc = base(modal);
        let reference = &references[usize::from(modal)];
        let mut pts_max = Vec::new();
        let mut pts_mean = Vec::new();
        for setting in rtols(loose, tight) {
            match run_median(&sc, solver, setting, 1) {
                Ok(o) => {
                    let (emax, emean) = reference.errors(&o);
                    eprintln!(
                        "flexible-f2 {label:<36} {:<18} error max {emax:.2e} mean {emean:.2e}  \
                         {:>9.3} s  {}",
                        setting.describe(),
                        o.seconds,
                        o.work.describe()
                    );
                    let _ = writeln!(
                        csv,
                        "{label},{},{:e},{emax:e},{emean:e},{:e},{}",
                        setting.kind(),
                        setting.value(),
                        o.seconds,
                        o.work.csv()
                    );
                    // The reference's own run (error 0) has no place on a
                    // log axis: it stays in the CSV only.
                    if emax > 0.0 {
                        pts_max.push((emax, o.seconds));
                    }
                    if emean > 0.0 {
                        pts_mean.push((emean, o.seconds));
                    }
                    if o.seconds > FLEXIBLE_SERIES_LIMIT_S {
                        eprintln!(
                            "flexible-f2 {label}: stops here (over {FLEXIBLE_SERIES_LIMIT_S} s)"
                        );
                        break;
                    }
                }
                Err(e) => {
                    eprintln!(
                        "flexible-f2 {label:<36} {:<18} failed: {e}",
                        setting.describe()
                    );
                    let _ = writeln!(
                        csv,
                        "{label},{},{:e},,,,,,,,,",
                        setting.kind(),
                        setting.value()
                    );
                }
            }
        }
        series_max.push(Series {
            label: label.to_string(),
            points: pts_max,
            colour,
        });
        series_mean.push(Series {
            label: label.to_string(),
            points: pts_mean,
            colour,
        });
    }
    let guides = || vec![(1e-5, "vertical: 1e-5, the flexible_e4 target".to_string())];
    let level = || vec![(0.14, "horizontal: real time (0.14 s)".into())];
    let panels = [
        error_panel("flexible-f2", "max", series_max, guides(), level()),
        error_panel("flexible-f2", "mean", series_mean, guides(), level()),
    ];
    plot(
        "flexible-f2",
        &dir.join("work_precision_flexible.png"),
        &panels,
    );
    write_table(&dir.join("work_precision_flexible.csv"), &csv);
}
