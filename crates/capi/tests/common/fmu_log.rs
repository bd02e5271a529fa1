//! The FMU tests' logger: the `logMessage` callback an importer passes to
//! `fmi3InstantiateCoSimulation`, keeping every message in order.

#![allow(unsafe_code)]

use std::ffi::{CStr, c_char, c_void};
use std::sync::Mutex;

use railwear_capi::fmi3::Fmi3Status;

/// The messages the instances logged, in order (`STATUS: text`).
pub static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// The callback: appends `status: message` to [`LOG`].
///
/// # Safety
/// `msg` is a NUL-terminated string, as FMI 3.0 guarantees.
pub unsafe extern "C" fn log(
    _env: *mut c_void,
    status: Fmi3Status,
    _cat: *const c_char,
    msg: *const c_char,
) {
    let text = unsafe { CStr::from_ptr(msg) }
        .to_string_lossy()
        .into_owned();
    if let Ok(mut log) = LOG.lock() {
        log.push(format!("{status}: {text}"));
    }
}

/// The last message logged (empty when none).
#[allow(dead_code)] // not every test binary that includes this uses it
pub fn last_log() -> String {
    LOG.lock()
        .ok()
        .and_then(|log| log.last().cloned())
        .unwrap_or_default()
}
