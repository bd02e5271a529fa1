//! Running the paper's experiments E1 to E7 (MODEL.md section 9) on one
//! model family.

use railwear_model::{Plant, linearise, torsional_mode};
use railwear_sim::{
    OptimiseOutput, RunOutput, RunSpec, Scenario, SimError, optimise_gain, run_plant,
};

/// The experiments of one model family (`paper` or `extended`).
#[derive(Debug, Clone)]
pub struct Experiments {
    /// The family: `paper` or `extended`.
    pub family: String,
    /// Vehicle speed v [m/s].
    pub speed: f64,
    /// Sleeper spacing d \[m\].
    pub sleeper_spacing: f64,
    /// Frequency of the torsional mode from the linearisation \[Hz\].
    pub torsion_frequency: f64,
    /// All modes of the linearised E4 plant.
    pub modes: Vec<railwear_model::Eigenmode>,
    /// E3 (constant stiffness, full irregularities).
    pub e3: RunOutput,
    /// E4 (variable stiffness, full irregularities); E1 and E2 are its
    /// window's `h` and `dk_t`.
    pub e4: RunOutput,
    /// E5 (constant stiffness, irregularities x 1/10).
    pub e5: RunOutput,
    /// E6 (variable stiffness, irregularities x 1/10).
    pub e6: RunOutput,
    /// E7 (semi-active track, MCS-optimised gain) with its comparison.
    pub e7: OptimiseOutput,
    /// E6 on a perfectly smooth rail (h = 0, sleepers only): the part of
    /// the abrasion the stiffness variation makes on its own (explains C4).
    pub e6_smooth: RunOutput,
}

/// Which parts of a family to run, and how.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExperimentOptions {
    /// Run settings (the scenarios' own by default).
    pub run: Option<RunSpec>,
    /// Evaluation budget of the E7 optimisation (0 = MCS's default).
    pub e7_evaluations: usize,
}

fn scenario(name: &str, options: &ExperimentOptions) -> Result<Scenario, SimError> {
    let mut s = crate::catalogue::load(name)?;
    if let Some(run) = &options.run {
        s.run = run.clone();
    }
    Ok(s)
}

fn run(name: &str, options: &ExperimentOptions) -> Result<RunOutput, SimError> {
    let s = scenario(name, options)?;
    s.validate_run()?;
    let plant = Plant::new(&s.model)?;
    run_plant(&s.name, &plant, &s.run, None)
}

/// Runs E3 to E7 of `family`; `progress(label, done, total)` reports each
/// simulation (E7's optimiser counts one per evaluation).
///
/// # Errors
/// A scenario that does not load, a failed run, or a failed optimisation.
pub fn run_family(
    family: &str,
    options: &ExperimentOptions,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Experiments, SimError> {
    let e4_scenario = scenario(&format!("{family}-e4"), options)?;
    let plant = Plant::new(&e4_scenario.model)?;
    let modes = linearise(&plant)?.modes;
    let torsion_frequency = torsional_mode(&modes).map_or(f64::NAN, |m| m.frequency);
    let sleeper_spacing = e4_scenario
        .model
        .track
        .sleeper_spacing()
        .unwrap_or(f64::NAN);
    let mut runs = Vec::with_capacity(4);
    for (i, id) in [3, 4, 5, 6].iter().enumerate() {
        progress(&format!("{family} E{id}"), i, 4);
        runs.push(run(&format!("{family}-e{id}"), options)?);
    }
    let mut smooth = scenario(&format!("{family}-e6"), options)?;
    smooth.model.set_irregularity_scale(0.0);
    smooth.name = format!("{family}-e6-smooth-rail");
    smooth.validate_run()?;
    let e6_smooth = run_plant(&smooth.name, &Plant::new(&smooth.model)?, &smooth.run, None)?;
    let mut e7_scenario = scenario(&format!("{family}-e7"), options)?;
    if let Some(o) = &mut e7_scenario.optimise
        && options.e7_evaluations > 0
    {
        o.max_evaluations = options.e7_evaluations;
    }
    let label = format!("{family} E7");
    let e7 = optimise_gain(
        &e7_scenario,
        &crate::catalogue::E7_BANDS,
        &mut |n, nf, _| progress(&label, n, nf),
    )?;
    let mut runs = runs.into_iter();
    let mut next = || {
        runs.next().ok_or(SimError::Observer(
            "internal: fewer runs than experiments".into(),
        ))
    };
    Ok(Experiments {
        family: family.to_string(),
        speed: plant.speed(),
        sleeper_spacing,
        torsion_frequency,
        modes,
        e3: next()?,
        e4: next()?,
        e5: next()?,
        e6: next()?,
        e7,
        e6_smooth,
    })
}
