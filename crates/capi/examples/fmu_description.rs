//! Writes the `modelDescription.xml` of `railwear.fmu` to the path given
//! (`make fmu` runs it): the default scenario's output step as the default
//! communication step, its duration as the default stop time.

use std::error::Error;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn Error>> {
    let path: PathBuf = std::env::args_os()
        .nth(1)
        .ok_or("usage: fmu_description OUT.xml")?
        .into();
    let xml = railwear_capi::fmi3::default_model_description()?;
    // Written under a temporary name and renamed: never a half file.
    let tmp = path.with_extension("xml.tmp");
    std::fs::write(&tmp, xml)?;
    std::fs::rename(&tmp, &path)?;
    Ok(())
}
