//! The committed C header is what cbindgen makes of the crate today.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

/// Regenerates `include/railwear.h` with `cbindgen.toml` and compares it
/// with the committed file; `RAILWEAR_BLESS=1` writes it instead.
#[test]
fn header_is_up_to_date() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .unwrap()
        .write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let path = dir.join("include/railwear.h");
    if std::env::var_os("RAILWEAR_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "crates/capi/include/railwear.h is stale: regenerate it with \
         `RAILWEAR_BLESS=1 cargo test -p railwear-capi --test header` and commit it"
    );
}
