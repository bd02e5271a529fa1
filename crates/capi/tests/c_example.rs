//! The C programs, compiled with the system C compiler against the header
//! and the cdylib that cargo built for these tests.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "common/small_flexible.rs"]
mod small_flexible;

use railwear_model::NamedSignals;
use std::path::{Path, PathBuf};
use std::process::Command;

use railwear_paper::catalogue;
use railwear_sim::run_plant;

/// Where cargo put `librailwear_capi.so` for this test binary: its own
/// `deps/` folder (`cargo test` builds the cdylib there), or
/// `target/<profile>` above it (where `cargo build` copies it).
fn library_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap().to_path_buf();
    if deps.join("librailwear_capi.so").is_file() {
        deps
    } else {
        deps.parent().unwrap().to_path_buf()
    }
}

fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Compiles `source` into the test's temporary folder and returns the executable.
fn compile(source: &Path, name: &str) -> PathBuf {
    compile_against(source, name, &library_dir())
}

/// As [`compile`], linked against the library in `lib`.
fn compile_against(source: &Path, name: &str, lib: &Path) -> PathBuf {
    assert!(
        lib.join("librailwear_capi.so").is_file(),
        "no librailwear_capi.so in {}",
        lib.display()
    );
    let out = std::env::temp_dir().join(format!("railwear-capi-{}-{name}", std::process::id()));
    let status = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1", "-g"])
        .arg("-I")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("include"))
        .arg(source)
        .arg("-L")
        .arg(lib)
        .arg("-lrailwear_capi")
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .arg("-o")
        .arg(&out)
        .status()
        .expect("the system C compiler `cc`");
    assert!(status.success(), "cc failed on {}", source.display());
    out
}

/// `(xi, N, w)` in the E4 window from the command line's own run function.
fn rust_window() -> Vec<[f64; 3]> {
    let scenario = catalogue::builtin("paper-e4").unwrap();
    let plant = railwear_model::Plant::new(&scenario.model).unwrap();
    let [xi, n, w] = ["xi", "N", "w"].map(|s| plant.output_index(s).unwrap());
    let [lo, hi] = scenario.run.window;
    let mut rows = Vec::new();
    let mut observer = |_t: f64, out: &[f64]| {
        if out[xi] >= lo && out[xi] <= hi {
            rows.push([out[xi], out[n], out[w]]);
        }
        Ok(())
    };
    run_plant(&scenario.name, &plant, &scenario.run, Some(&mut observer)).unwrap();
    rows
}

/// `examples/c/e4_window.c` prints the E4 window's xi, N and w with %.17g;
/// read back, every number equals the Rust run's bit for bit (2001
/// samples, 5 m to 7 m at 1 mm).
#[test]
fn c_example_reproduces_the_rust_e4_window_bit_for_bit() {
    let exe = compile(&repository().join("examples/c/e4_window.c"), "e4_window");
    let output = Command::new(&exe).output().unwrap();
    let _ = std::fs::remove_file(&exe);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("unknown scenario"), "{stderr}");
    let c: Vec<[f64; 3]> = String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let rust = rust_window();
    assert_eq!(c.len(), 2001);
    assert_eq!(c.len(), rust.len());
    for (a, b) in c.iter().zip(&rust) {
        for (x, y) in a.iter().zip(b) {
            assert_eq!(x.to_bits(), y.to_bits(), "{a:?} vs {b:?}");
        }
    }
}

/// Creates and frees every handle three times and takes every error path
/// under valgrind's memcheck: no definite or indirect leaks, no invalid
/// access. Skipped (with a message) where valgrind is not installed.
#[test]
fn create_destroy_under_valgrind_leaks_nothing() {
    if Command::new("valgrind").arg("--version").output().is_err() {
        eprintln!("skipped: valgrind is not installed (apt-get install valgrind)");
        return;
    }
    // valgrind reads the debug information of every library it loads:
    // a copy without it (about 100 MB less) starts in seconds.
    let stripped = std::env::temp_dir().join(format!("railwear-capi-{}-lib", std::process::id()));
    std::fs::create_dir_all(&stripped).unwrap();
    let lib = stripped.join("librailwear_capi.so");
    let status = Command::new("strip")
        .arg("--strip-debug")
        .arg("-o")
        .arg(&lib)
        .arg(library_dir().join("librailwear_capi.so"))
        .status();
    let lib_dir = if status.is_ok_and(|s| s.success()) {
        stripped.clone()
    } else {
        library_dir()
    };
    let exe = compile_against(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/create_destroy.c"),
        "create_destroy",
        &lib_dir,
    );
    let output = Command::new("valgrind")
        .args([
            "--leak-check=full",
            "--errors-for-leak-kinds=definite,indirect",
            "--error-exitcode=99",
        ])
        .arg(&exe)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&exe);
    let _ = std::fs::remove_dir_all(&stripped);
    let report = String::from_utf8_lossy(&output.stderr);
    eprintln!("{report}");
    assert!(output.status.success(), "valgrind found errors:\n{report}");
    assert_eq!(String::from_utf8_lossy(&output.stdout).trim(), "ok");
    assert!(
        report.contains("definitely lost: 0 bytes")
            || report.contains("All heap blocks were freed"),
        "{report}"
    );
}

/// The C example in the README's "As a library" section compiles and
/// prints the normal force at 0.1 s, which equals the Rust run's to the
/// 6 digits it prints.
#[test]
fn readme_c_example_compiles_and_runs() {
    let readme = std::fs::read_to_string(repository().join("README.md")).unwrap();
    let section = readme
        .split("### From C")
        .nth(1)
        .expect("README has a `### From C` section");
    let code = section
        .split("```c\n")
        .nth(1)
        .and_then(|s| s.split("```").next())
        .expect("a ```c block in the section");
    let source = std::env::temp_dir().join(format!("railwear-readme-{}.c", std::process::id()));
    std::fs::write(&source, code).unwrap();
    let exe = compile(&source, "readme");
    let output = Command::new(&exe).output().unwrap();
    let _ = std::fs::remove_file(&exe);
    let _ = std::fs::remove_file(&source);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();

    let scenario = catalogue::builtin("paper-e4").unwrap();
    let handle = railwear_capi::engine::PlantHandle::new(&scenario).unwrap();
    let mut run =
        railwear_capi::engine::Run::new(&handle, &railwear_capi::engine::Settings::default())
            .unwrap();
    run.advance_to(0.1).unwrap();
    let n = run.outputs()[handle.plant.output_index("N").unwrap()];
    // C's %.6g of the same number.
    let expected = format!("N(0.1 s) = {} N", six_significant(n));
    assert_eq!(stdout.trim(), expected);
}

/// `v` with 6 significant digits, trailing zeros removed (C's `%.6g` for
/// magnitudes between 1e-4 and 1e6).
fn six_significant(v: f64) -> String {
    let digits = 5 - v.abs().log10().floor() as i32;
    let s = format!("{:.*}", digits.max(0) as usize, v);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The rows `examples/c/flexible_devices.c` prints, from the engine the C
/// ABI wraps driven the same way: t, N, then F_act[j] and i_act[j] of each
/// device.
fn rust_flexible_rows(scenario: &railwear_sim::Scenario) -> Vec<Vec<f64>> {
    use railwear_capi::engine::{PlantHandle, Run, Settings, set_external_control};
    let mut scenario = scenario.clone();
    set_external_control(&mut scenario);
    let handle = PlantHandle::new(&scenario).unwrap();
    let sleepers = handle.device_sleepers();
    let index = |s: &str| handle.plant.output_index(s).unwrap();
    let n = index("N");
    let columns: Vec<[usize; 2]> = sleepers
        .iter()
        .map(|j| [index(&format!("F_act[{j}]")), index(&format!("i_act[{j}]"))])
        .collect();
    let mut run = Run::new(&handle, &Settings::default()).unwrap();
    run.set_device_current_demand(0, 2.0).unwrap();
    run.set_device_current_demand(1, 0.5).unwrap();
    let (dt, samples) = run.output_grid();
    (0..samples)
        .map(|k| {
            let t = k as f64 * dt;
            if k == samples / 2 {
                run.set_current_demand(1.0).unwrap();
                run.set_device_current_demand(sleepers.len() - 1, 0.0)
                    .unwrap();
            }
            run.advance_to(t).unwrap();
            let out = run.outputs();
            let mut row = vec![t, out[n]];
            row.extend(columns.iter().flat_map(|c| c.map(|i| out[i])));
            row
        })
        .collect()
}

/// `examples/c/flexible_devices.c` drives the devices at individual
/// sleepers of a shortened `flexible-f3` from C: every number it prints
/// (t, N and each device's F_act[j], i_act[j] at the 451 samples) equals
/// the engine's run driven the same way bit for bit; in the first half
/// device 0 (at 2 A) carries more current than device 1 (0.5 A) and the
/// others exactly none; the bad device index and the per-device calls on
/// a lumped plant failed with their statuses (checked inside the program,
/// which exits non-zero otherwise).
#[test]
fn c_program_drives_devices_at_individual_sleepers() {
    let (toml, scenario) = small_flexible::small_f3_toml("flexible").unwrap();
    let exe = compile(
        &repository().join("examples/c/flexible_devices.c"),
        "flexible_devices",
    );
    let output = Command::new(&exe).arg(&toml).output().unwrap();
    let _ = std::fs::remove_file(&exe);
    let _ = std::fs::remove_file(&toml);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    for expected in [
        "device index",
        "device 0: scenario `paper-e7` runs the lumped plant",
    ] {
        assert!(stderr.contains(expected), "{stderr}");
    }
    let c: Vec<Vec<f64>> = String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|l| l.split(' ').map(|x| x.parse().unwrap()).collect())
        .collect();
    let rust = rust_flexible_rows(&scenario);
    assert_eq!(c.len(), 451, "0.45 m at 1 mm");
    assert_eq!(c.len(), rust.len());
    let devices = (rust[0].len() - 2) / 2;
    assert!(devices >= 3, "{devices} devices");
    for (a, b) in c.iter().zip(&rust) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert_eq!(x.to_bits(), y.to_bits(), "t = {}: {a:?} vs {b:?}", a[0]);
        }
    }
    let before_half = &c[c.len() / 2 - 1];
    let i_act = |d: usize| before_half[3 + 2 * d];
    assert!(i_act(0) > i_act(1) && i_act(1) > 0.0, "{before_half:?}");
    for d in 2..devices {
        assert_eq!(i_act(d), 0.0, "device {d}: {before_half:?}");
    }
}
