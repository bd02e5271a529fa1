//! # railwear (command line)
//!
//! The command line of railwear: inspect a scenario's parameters
//! (`params`), the eigenmodes of its linearised plant (`modes`), export the
//! realised rail irregularity (`excitation`), and run it (`simulate`),
//! streaming every output sample to a CSV file and the wear summary to JSON;
//! optimise the semi-active track's gain by MCS (`optimise`, experiment
//! E7), and reproduce the paper's experiments with figures and the claims
//! checked (`reproduce`).
//!
//! A scenario is a built-in name (`railwear scenarios` lists them) or a
//! TOML file; `railwear params --scenario paper > my.toml` writes one to
//! start from.
//!
//! Every command checks all of its input (the scenario, the flags, the
//! plant built from it, the run settings) before it creates any file or
//! directory, writes each file under a temporary name and renames it into
//! place when complete, and on failure prints one line, `error: ...`, to
//! stderr and exits with 2 for bad input or 1 for a run that failed.
//!
//! To use the plant from your own program instead (your own control law in
//! an outer loop, at your own rate), see the workspace's
//! `examples/embedding.rs` (`cargo run --example embedding`).

mod atomic;
mod calibrate;
mod excitation;
mod failure;
mod flexible_family;
mod grow;
mod modes;
mod optimise;
mod params;
mod receptance;
mod reproduce;
mod simulate;
mod sweep;

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use railwear_methods::Method;
use railwear_paper::catalogue::{self, SCENARIOS};
use railwear_sim::Scenario;

use crate::failure::Failure;

/// Wheelset/track interaction and rail corrugation: scenarios, eigenmodes,
/// excitation and simulation runs.
#[derive(Debug, Parser)]
#[command(
    name = "railwear",
    version,
    after_help = "SCENARIO is a built-in name (see `railwear scenarios`) or a TOML file \
                  (`railwear params --scenario paper > my.toml` writes one to edit).\n\
                  Exit codes: 0 success, 2 bad input (nothing is written), 1 a run that failed."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print a scenario's full parameter set (model, run settings) as TOML or JSON.
    Params(ParamsArgs),
    /// Linearise the scenario's plant about its static equilibrium and list its eigenmodes.
    Modes(ModesArgs),
    /// Write the realised rail irregularity h(xi) = sum A sin(Omega xi + theta) as CSV.
    Excitation(ExcitationArgs),
    /// Run a scenario: every output sample to DIR/timeseries.csv, the wear summary to DIR/summary.json.
    Simulate(SimulateArgs),
    /// Experiment E7: optimise the semi-active track's gain k_opt by MCS; DIR/optimum.json, DIR/history.csv.
    Optimise(OptimiseArgs),
    /// Reproduce the paper (E1-E7 on the paper and extended models) and a growth study: figures, CSVs, claims.json, REPORT.md.
    Reproduce(ReproduceArgs),
    /// Rerun the calibration of a model family by MCS (minutes), or its sensitivity table.
    Calibrate(CalibrateArgs),
    /// The flexible track's point receptance alpha(f) = w/F: DIR/receptance.csv and DIR/receptance.{png,svg}.
    Receptance(ReceptanceArgs),
    /// Corrugation growth over many passages (passive, and semi-active with MCS-optimised gain):
    /// spectra, growth rates, removed mass, profiles, summary.json and figures into DIR.
    Grow(GrowArgs),
    /// The linear growth model of a continuously supported track: growth rate per band.
    GrowthRate(GrowthRateArgs),
    /// Run a study's cases (or shard I/N of them) on all cores: one JSON-lines record per
    /// case in DIR, resumable; the case-ordered DIR/table.csv and DIR/summary.md at the end.
    Sweep(SweepArgs),
    /// Merge the shards of a study (directories of `railwear sweep --shard`) into
    /// OUT/table.csv and OUT/summary.md, refusing missing or duplicated cases.
    SweepMerge(SweepMergeArgs),
    /// List the built-in scenarios.
    Scenarios,
}

#[derive(Debug, Args)]
struct SweepArgs {
    /// The study file (TOML; `studies/` holds the shipped ones).
    #[arg(long, value_name = "FILE")]
    study: PathBuf,
    /// Output directory; a rerun into it skips the cases already recorded.
    #[arg(short, long, value_name = "DIR")]
    out: PathBuf,
    /// Only shard I of N (cases with id = I - 1 modulo N), such as a Slurm array task's.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Worker threads [default: one per core]; the records are the same for any number.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
}

#[derive(Debug, Args)]
struct SweepMergeArgs {
    /// The shards' output directories.
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// Where table.csv and summary.md go.
    #[arg(short, long, value_name = "OUT")]
    out: PathBuf,
    /// Leave out the cases not recorded yet instead of refusing them (a look at a
    /// study still running; the summary says how many cases it covers).
    #[arg(long)]
    partial: bool,
}

/// Damping of the receptance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum DampingArg {
    /// Loss factors: complex stiffness k (1 + i eta) per component.
    Hysteretic,
    /// The time domain's viscous dampers (c_p, c_b).
    Viscous,
}

#[derive(Debug, Args)]
struct ReceptanceArgs {
    /// A scenario with a flexible track (flexible-f1) or a scenario file with [model.track.flexible].
    #[arg(short, long, value_name = "NAME|FILE")]
    scenario: String,
    /// Where: midspan, sleeper, or a distance along the track in metres; repeat or comma separate.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "midspan,sleeper",
        value_name = "midspan|sleeper|M"
    )]
    at: Vec<String>,
    /// First frequency [Hz].
    #[arg(
        long,
        value_name = "F0",
        default_value_t = 20.0,
        allow_hyphen_values = true, value_parser = number_value
    )]
    from: f64,
    /// Last frequency [Hz].
    #[arg(
        long,
        value_name = "F1",
        default_value_t = 3000.0,
        allow_hyphen_values = true, value_parser = number_value
    )]
    to: f64,
    /// Frequency step [Hz].
    #[arg(
        long,
        value_name = "DF",
        default_value_t = 2.0,
        allow_hyphen_values = true, value_parser = number_value
    )]
    step: f64,
    /// Damping model.
    #[arg(long, value_enum, default_value_t = DampingArg::Hysteretic)]
    damping: DampingArg,
    /// The current [A] the track's semi-active devices are held at (each a
    /// damper b(i) between its sleeper and the ground).
    #[arg(
        long,
        value_name = "A",
        default_value_t = 0.0,
        allow_hyphen_values = true, value_parser = number_value
    )]
    device_current: f64,
    /// Output directory.
    #[arg(short, long, value_name = "DIR")]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct GrowArgs {
    /// A growth study (growth-paper, growth-paper-slab, growth-extended, growth-paper-quick,
    /// growth-flexible-quick)
    /// or a study file (TOML with a [growth] section).
    #[arg(short, long, value_name = "NAME|FILE")]
    scenario: String,
    /// Output directory.
    #[arg(short, long, value_name = "DIR")]
    out: PathBuf,
    /// Worker threads for the passages of an update [default: one per core]; the
    /// results are the same for any number.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Only the passive track, even if the study has a [semi_active] section.
    #[arg(long)]
    passive_only: bool,
}

#[derive(Debug, Args)]
struct GrowthRateArgs {
    /// A growth study on a continuously supported passive track (growth-paper-slab) or a study file.
    #[arg(short, long, value_name = "NAME|FILE")]
    scenario: String,
    /// Also write the growth rate on a fine wavelength grid to this CSV file.
    #[arg(short, long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct CalibrateArgs {
    /// The model family: paper or extended.
    #[arg(long)]
    family: String,
    /// MCS budget [default: the recorded one].
    #[arg(long, value_name = "N")]
    evaluations: Option<usize>,
    /// Only write the sensitivity of the claims to each parameter of the committed preset.
    #[arg(long)]
    sensitivity: bool,
    /// Output directory (calibration.json or sensitivity.md).
    #[arg(short, long, value_name = "DIR")]
    out: PathBuf,
    /// Worker threads sharing the seeds (or the sensitivity runs), each running E3 and E4
    /// side by side; 1 runs everything on one thread [default: one per core]. The result is
    /// the same for any number.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
}

#[derive(Debug, Args)]
struct OptimiseArgs {
    /// An E7 scenario (paper-e7, extended-e7) or a scenario file with an [optimise] table.
    #[arg(short, long, value_name = "NAME|FILE")]
    scenario: String,
    /// Simulation budget of MCS [default: the scenario's, or MCS's 50 n^2].
    #[arg(long, value_name = "N")]
    evaluations: Option<usize>,
    /// Output directory.
    #[arg(short, long, value_name = "DIR")]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct ReproduceArgs {
    /// Output directory.
    #[arg(short, long, value_name = "DIR")]
    out: PathBuf,
    /// Model families to run, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "paper,extended")]
    families: Vec<String>,
}

/// Output format of `params`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ParamsFormat {
    /// TOML, the scenario file format (reads back unchanged).
    Toml,
    /// Pretty-printed JSON.
    Json,
}

/// Output format of `modes`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ModesFormat {
    /// An aligned text table.
    Table,
    /// Pretty-printed JSON.
    Json,
}

#[derive(Debug, Args)]
struct ParamsArgs {
    /// Built-in scenario name or scenario file (TOML).
    #[arg(short, long, value_name = "NAME|FILE")]
    scenario: String,
    /// Output format.
    #[arg(short, long, value_enum, default_value_t = ParamsFormat::Toml)]
    format: ParamsFormat,
}

#[derive(Debug, Args)]
struct ModesArgs {
    /// Built-in scenario name or scenario file (TOML).
    #[arg(short, long, value_name = "NAME|FILE")]
    scenario: String,
    /// Output format.
    #[arg(short, long, value_enum, default_value_t = ModesFormat::Table)]
    format: ModesFormat,
}

#[derive(Debug, Args)]
struct ExcitationArgs {
    /// Built-in scenario name or scenario file (TOML).
    #[arg(short, long, value_name = "NAME|FILE")]
    scenario: String,
    /// The CSV file to write: header `Omega,A,theta`, then one harmonic a line
    /// (wavenumber [rad/m], amplitude \[m\], phase \[rad\]), shortest round-trip decimals.
    #[arg(short, long, value_name = "FILE.csv")]
    out: PathBuf,
}

/// Run settings given on the command line override the scenario's.
#[derive(Debug, Args)]
struct SimulateArgs {
    /// Built-in scenario name or scenario file (TOML).
    #[arg(short, long, value_name = "NAME|FILE")]
    scenario: String,
    /// Integration method [default: the scenario's run.integrator.method].
    #[arg(short, long, value_name = "rk4|dopri5|implicit-euler|radau5|cvode", value_parser = parse_method)]
    integrator: Option<Method>,
    /// CVODE's linear solver [default: the scenario's
    /// run.integrator.linear_solver, else dense]; band and gmres take their
    /// bandwidths from the plant's Jacobian pattern (the 3-DOF plant has a
    /// dense Jacobian only: one full band). Only with `--integrator cvode`.
    #[arg(long, value_name = "dense|band|klu|gmres", value_parser = parse_linear_solver)]
    linear_solver: Option<railwear_methods::LinearSolver>,
    /// CVODE's largest BDF order, 1-5 [default: the scenario's
    /// run.integrator.max_order, else 5]; 2 keeps BDF A-stable on the
    /// flexible track's lightly damped high-frequency modes. Only with
    /// `--integrator cvode`.
    #[arg(long, value_name = "1-5")]
    max_order: Option<u32>,
    /// CVODE's BDF stability limit detection (CVodeSetStabLimDet) [default:
    /// the scenario's run.integrator.stability_limit_detection, else off].
    /// Only with `--integrator cvode`.
    #[arg(long)]
    stability_limit_detection: bool,
    /// Relative tolerance of the adaptive methods [-].
    #[arg(long, value_name = "R", allow_hyphen_values = true, value_parser = number_value)]
    rtol: Option<f64>,
    /// Absolute tolerance, one value for every state [state units]
    /// [default: rtol times each state's typical magnitude].
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = number_value)]
    atol: Option<f64>,
    /// Fixed step \[s\] (required for rk4; makes dopri5 and implicit-euler take fixed steps).
    #[arg(long, value_name = "DT", allow_hyphen_values = true, value_parser = number_value)]
    dt: Option<f64>,
    /// Spacing of the output samples along the track \[m\].
    #[arg(long, value_name = "M", allow_hyphen_values = true, value_parser = number_value)]
    output_spacing: Option<f64>,
    /// Simulated time \[s\].
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = number_value)]
    duration: Option<f64>,
    /// Output directory, replaced as a whole when the run is complete
    /// (timeseries and summary.json together).
    #[arg(short, long, value_name = "DIR")]
    out: PathBuf,
    /// Format of the time series: csv (DIR/timeseries.csv) or npy
    /// (DIR/timeseries.npy, a NumPy structured array, bit-exact).
    #[arg(long, value_enum, default_value_t = TimeseriesArg::Csv)]
    format: TimeseriesArg,
}

/// Format of `simulate`'s time series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum TimeseriesArg {
    /// Text, one line per sample, shortest round-trip decimals.
    Csv,
    /// NumPy .npy: one record per sample, one f64 field per column (`numpy.load`).
    Npy,
}

/// A number given as a flag's value. Values may start with a hyphen
/// (`--rtol -1e-6` reaches the range check, which names the flag), but a
/// value that is itself a flag (`--rtol --out DIR`) is refused instead of
/// taken.
fn number_value(s: &str) -> Result<f64, String> {
    let after = s.strip_prefix('-').unwrap_or("");
    let word = after.trim_start_matches('-');
    let is_flag = s.starts_with("--")
        || (after.starts_with(|c: char| c.is_ascii_alphabetic())
            && !["inf", "infinity", "nan"].contains(&word.to_ascii_lowercase().as_str()));
    if is_flag {
        return Err(format!(
            "a value is required, not the flag `{s}` (give the number before the next flag)"
        ));
    }
    s.parse::<f64>().map_err(|e| e.to_string())
}

fn parse_method(s: &str) -> Result<Method, railwear_methods::UnknownMethod> {
    s.parse()
}

fn parse_linear_solver(
    s: &str,
) -> Result<railwear_methods::LinearSolver, railwear_methods::UnknownLinearSolver> {
    s.parse()
}

/// A built-in scenario or a scenario file; any failure is bad input. A
/// name that looks like a path (`.toml`, a directory separator) and is not
/// a file is reported as a file that cannot be read, not as an unknown name.
fn load_scenario(name_or_path: &str) -> Result<Scenario, Failure> {
    let looks_like_path = name_or_path.ends_with(".toml") || name_or_path.contains(['/', '\\']);
    if looks_like_path && catalogue::builtin(name_or_path).is_none() {
        return Scenario::from_file(std::path::Path::new(name_or_path)).map_err(|e| match e {
            railwear_sim::SimError::Io { .. } => {
                Failure::input(anyhow::Error::new(e).context("cannot read the scenario file"))
            }
            other => Failure::input(other),
        });
    }
    catalogue::load(name_or_path).map_err(Failure::input)
}

/// The scenario's plant; a parameter it rejects is bad input, named with
/// its key under `[model]` in the scenario given as `source`.
fn build_plant(scenario: &Scenario, source: &str) -> Result<railwear_model::Plant, Failure> {
    railwear_model::Plant::new(&scenario.model)
        .map_err(|e| Failure::input(anyhow::Error::new(e).context(format!("[model] of {source}"))))
}

fn list_scenarios() -> Result<(), Failure> {
    let mut text = String::new();
    for name in SCENARIOS {
        let description = catalogue::builtin(name)
            .map(|s| s.description)
            .unwrap_or_default();
        text.push_str(&format!("{name:<20} {description}\n"));
    }
    text.push_str("\ngrowth studies (railwear grow, railwear growth-rate):\n");
    for name in railwear_growth::STUDIES {
        let description = railwear_growth::GrowthStudy::builtin(name)
            .map(|s| s.description)
            .unwrap_or_default();
        text.push_str(&format!("{name:<20} {description}\n"));
    }
    print_stdout(&text)
}

/// Writes `text` to stdout. A closed pipe (`railwear params ... | head`) is
/// not an error: the reader has had what it wanted.
fn print_stdout(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Failure::run(
            anyhow::Error::new(e).context("cannot write to standard output"),
        )),
        _ => Ok(()),
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Params(a) => params::run(&a.scenario, a.format),
        Command::Modes(a) => modes::run(&a.scenario, a.format),
        Command::Excitation(a) => excitation::run(&a.scenario, &a.out),
        Command::Simulate(a) => simulate::run(&a),
        Command::Optimise(a) => optimise::run(&a.scenario, &a.out, a.evaluations),
        Command::Reproduce(a) => reproduce::run(&a.out, &a.families),
        Command::Calibrate(a) => {
            calibrate::run(&a.family, &a.out, a.evaluations, a.threads, a.sensitivity)
        }
        Command::Receptance(a) => receptance::run(&receptance::Request {
            scenario: &a.scenario,
            at: &a.at,
            from: a.from,
            to: a.to,
            step: a.step,
            damping: match a.damping {
                DampingArg::Hysteretic => railwear_model::flexible::DampingModel::Hysteretic,
                DampingArg::Viscous => railwear_model::flexible::DampingModel::Viscous,
            },
            device_current: a.device_current,
            out: &a.out,
        }),
        Command::Grow(a) => grow::run(&a.scenario, &a.out, a.threads, a.passive_only),
        Command::GrowthRate(a) => grow::run_linear(&a.scenario, a.out.as_deref()),
        Command::Sweep(a) => sweep::run(&a.study, &a.out, a.shard.as_deref(), a.threads),
        Command::SweepMerge(a) => sweep::merge(&a.dirs, &a.out, a.partial),
        Command::Scenarios => list_scenarios(),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            let args: Vec<String> = std::env::args().collect();
            if let Some(line) = swallowed_flag(&args) {
                let _ = writeln!(std::io::stderr(), "{line}");
                return ExitCode::from(failure::EXIT_INPUT);
            }
            let code = u8::try_from(e.exit_code()).unwrap_or(failure::EXIT_INPUT);
            match e.kind() {
                // Help and version are what was asked for, printed as clap
                // formats them.
                ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                    let _ = e.print();
                }
                _ => {
                    let line = clap_one_line(&e.render().to_string());
                    let _ = writeln!(std::io::stderr(), "{line}");
                }
            }
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            // Not eprintln!: it panics when stderr is closed.
            let _ = writeln!(std::io::stderr(), "error: {}", f.message());
            ExitCode::from(f.code)
        }
    }
}

/// The flags whose value is a number, which may be negative: clap takes a
/// hyphenated value for them.
const NUMBER_FLAGS: [&str; 8] = [
    "--rtol",
    "--atol",
    "--dt",
    "--output-spacing",
    "--duration",
    "--from",
    "--to",
    "--step",
];

/// For a command line clap refused: a number flag directly followed by
/// another flag (`--rtol --out DIR`), which clap reports as an unexpected
/// argument further on; the message says which flag lacks its value.
fn swallowed_flag(args: &[String]) -> Option<String> {
    args.windows(2).find_map(|w| {
        (NUMBER_FLAGS.contains(&w[0].as_str()) && w[1].starts_with("--")).then(|| {
            format!(
                "error: a value is required for '{}', not the flag `{}` (give the number before \
                 the next flag)",
                w[0], w[1]
            )
        })
    })
}

/// clap's usage error as one line: the message and its details, without the
/// usage synopsis and the pointer to `--help`.
fn clap_one_line(rendered: &str) -> String {
    let mut parts = Vec::new();
    let mut in_usage = false;
    for raw in rendered.lines() {
        let line = raw.trim();
        if line.is_empty() {
            in_usage = false;
            continue;
        }
        if line.starts_with("Usage:") {
            in_usage = true;
            continue;
        }
        if in_usage || line.starts_with("For more information") {
            continue;
        }
        parts.push(line);
    }
    let joined = parts.join(" ");
    if joined.starts_with("error:") {
        joined
    } else {
        format!("error: {joined}")
    }
}
