//! The Rust reference for the FMU check (`make fmu-test`): the E4 run by
//! `railwear_sim::run_plant`, the function `railwear simulate` runs, as CSV
//! `t,xi,N,w` with every number written to read back bit for bit.
//!
//! `cargo run --profile test -p railwear-capi --example e4_reference -- OUT.csv`

use railwear_model::NamedSignals;
use std::error::Error;
use std::fmt::Write as _;
use std::path::PathBuf;

use railwear_paper::catalogue;
use railwear_sim::{SimError, run_plant};

fn main() -> Result<(), Box<dyn Error>> {
    let path: PathBuf = std::env::args_os()
        .nth(1)
        .ok_or("usage: e4_reference OUT.csv")?
        .into();
    let scenario = catalogue::builtin("paper-e4").ok_or("no built-in paper-e4")?;
    let plant = railwear_model::Plant::new(&scenario.model)?;
    let [xi, n, w] = [
        plant.output_index("xi")?,
        plant.output_index("N")?,
        plant.output_index("w")?,
    ];
    let mut csv = String::from("t,xi,N,w\n");
    let mut observer = |t: f64, out: &[f64]| -> Result<(), SimError> {
        // `{:?}` is the shortest decimal that reads back as the same f64.
        let _ = writeln!(csv, "{t:?},{:?},{:?},{:?}", out[xi], out[n], out[w]);
        Ok(())
    };
    run_plant(&scenario.name, &plant, &scenario.run, Some(&mut observer))?;
    // Written under a temporary name and renamed: never a half file.
    let tmp = path.with_extension("csv.tmp");
    std::fs::write(&tmp, csv)?;
    std::fs::rename(&tmp, &path)?;
    Ok(())
}
