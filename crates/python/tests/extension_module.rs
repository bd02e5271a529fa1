//! The extension module that `cargo test --workspace` builds is the one the
//! Python tests import (`make python-install` copies it beside
//! `python/railwear/`): it must be a real CPython extension module.
//!
//! It must export `PyInit__railwear` (the entry point CPython calls on
//! `import railwear._railwear`, named after `[lib] name`), and it must not
//! link a `libpython` of its own: the interpreter that imports it provides
//! the C API, and a second libpython in the process (on this kind of machine
//! the system's `/lib/x86_64-linux-gnu/libpython3.11.so.1.0` beside a pyenv
//! interpreter) has its own interpreter state. PyO3 leaves libpython out
//! only when `PYO3_BUILD_EXTENSION_MODULE` is set for its build scripts,
//! which `.cargo/config.toml` does for every cargo call; this test fails
//! when that setting is lost.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use std::process::Command;

/// `target/<profile>/deps/lib_railwear.so`: this test binary lives in the
/// same `deps/` folder as the extension module cargo built before it.
fn extension_module() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's own path");
    exe.parent()
        .expect("the test binary is in target/<profile>/deps")
        .join("lib_railwear.so")
}

fn readelf(args: &[&str]) -> String {
    let path = extension_module();
    let out = Command::new("readelf")
        .args(args)
        .arg(&path)
        .output()
        .expect("readelf (binutils, installed with gcc) runs");
    assert!(
        out.status.success(),
        "readelf {args:?} {} failed: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
#[cfg(target_os = "linux")]
fn extension_module_exports_its_init_function() {
    let symbols = readelf(&["--wide", "--dyn-syms"]);
    assert!(
        symbols
            .lines()
            .any(|l| l.split_whitespace().last() == Some("PyInit__railwear")),
        "{} does not export PyInit__railwear",
        extension_module().display()
    );
}

#[test]
#[cfg(target_os = "linux")]
fn extension_module_does_not_link_a_libpython_of_its_own() {
    let dynamic = readelf(&["--wide", "--dynamic"]);
    let needed: Vec<&str> = dynamic.lines().filter(|l| l.contains("(NEEDED)")).collect();
    assert!(
        needed.iter().all(|l| !l.contains("libpython")),
        "{} links libpython (is PYO3_BUILD_EXTENSION_MODULE set in .cargo/config.toml?): {needed:#?}",
        extension_module().display()
    );
}
