//! The FMU tests' importer side: the `logMessage` callback an importer
//! passes to `fmi3InstantiateCoSimulation`, keeping every message in order,
//! and the instantiation with it.

#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char, c_void};
use std::sync::Mutex;

use railwear_capi::fmi3::{Fmi3Status, fmi3InstantiateCoSimulation};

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

/// `fmi3InstantiateCoSimulation` as an importer calls it for a plain
/// co-simulation (no event mode, no early return), logging through [`log`]:
/// the instance, or null when the FMU refuses (a wrong `token`).
///
/// # Panics
/// If `token` holds a NUL byte (a test's own constant).
#[allow(dead_code)] // not every test binary that includes this uses it
pub fn instantiate(name: &CStr, token: &str) -> *mut c_void {
    let token = CString::new(token).expect("a token without NUL");
    // SAFETY: every pointer is a live C string or null where FMI 3.0
    // allows null; the callback lives for the whole test binary.
    unsafe {
        fmi3InstantiateCoSimulation(
            name.as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            false,
            false,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            Some(log),
            std::ptr::null_mut(),
        )
    }
}
