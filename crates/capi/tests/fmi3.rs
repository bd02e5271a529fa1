//! The FMI 3.0 functions called as an importer calls them: the life cycle,
//! the Float64, Boolean and String variables, saved states, and the
//! functions `railwear.fmu` does not support, with the status each returns
//! and the message each logs.

#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "common/fmu_log.rs"]
mod fmu_log;

use std::ffi::{CStr, c_char, c_void};

use fmu_log::{instantiate, last_log};
use railwear_capi::fmi3::*;

fn get_f64(inst: *mut c_void, vr: Vr) -> (Fmi3Status, f64) {
    let mut v = f64::NAN;
    let s = unsafe { fmi3GetFloat64(inst, &vr, 1, &mut v, 1) };
    (s, v)
}

fn get_strings(inst: *mut c_void, vrs: &[Vr]) -> (Fmi3Status, Vec<String>) {
    let mut out = vec![std::ptr::null::<c_char>(); vrs.len()];
    let s = unsafe { fmi3GetString(inst, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len()) };
    let texts = out
        .iter()
        .map(|&p| {
            if p.is_null() {
                "<null>".to_string()
            } else {
                unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
            }
        })
        .collect();
    (s, texts)
}

/// `fmi3DoStep` from `t` over `h` \[s\]: the status, whether it set any of
/// its three flags, and the last successful time it wrote (-1 when none).
fn step(inst: *mut c_void, t: f64, h: f64) -> (Fmi3Status, bool, f64) {
    let (mut event, mut terminate, mut early, mut last) = (true, true, true, -1.0);
    let s = unsafe {
        fmi3DoStep(
            inst,
            t,
            h,
            false,
            &mut event,
            &mut terminate,
            &mut early,
            &mut last,
        )
    };
    (s, event || terminate || early, last)
}

/// One test, so that the log is read in order.
#[test]
fn an_importer_sees_the_same_statuses_values_and_messages() {
    assert!(instantiate(c"bad", "{wrong}").is_null());
    assert_eq!(
        last_log(),
        "3: bad: wrong instantiation token: this binary is ".to_string() + INSTANTIATION_TOKEN
    );
    let (null, null_mut) = (std::ptr::null(), std::ptr::null_mut());
    let exchange = fmi3InstantiateModelExchange(null, null, null, false, false, null_mut, None);
    assert!(exchange.is_null());
    let (a, b, c) = (null_mut, null_mut, null_mut);
    let scheduled =
        fmi3InstantiateScheduledExecution(null, null, null, false, false, null_mut, None, a, b, c);
    assert!(scheduled.is_null());

    let inst = instantiate(c"fmu", INSTANTIATION_TOKEN);
    assert!(!inst.is_null());
    unsafe {
        // Null instance: an error, nothing logged.
        assert_eq!(fmi3Terminate(std::ptr::null_mut()), FMI3_ERROR);
        assert_eq!(
            fmi3GetFloat64(
                std::ptr::null_mut(),
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                0
            ),
            FMI3_ERROR
        );

        // Strings.
        assert_eq!(
            get_strings(inst, &[VR_SCENARIO, VR_METHOD]),
            (FMI3_OK, vec!["paper-e4".into(), String::new()])
        );
        assert_eq!(
            get_strings(inst, &[VR_SCENARIO, VR_SPEED]),
            (FMI3_ERROR, vec!["<null>".into(), "<null>".into()])
        );
        assert_eq!(
            last_log(),
            "3: fmu: no String variable with value reference 2"
        );
        let method = c"dopri5";
        let vals = [method.as_ptr()];
        assert_eq!(
            fmi3SetString(inst, &VR_METHOD, 1, vals.as_ptr(), 1),
            FMI3_OK
        );
        assert_eq!(
            get_strings(inst, &[VR_METHOD]).1,
            vec!["dopri5".to_string()]
        );
        let nul = [std::ptr::null::<c_char>()];
        assert_eq!(
            fmi3SetString(inst, &VR_METHOD, 1, nul.as_ptr(), 1),
            FMI3_ERROR
        );
        assert_eq!(last_log(), "3: fmu: null string for value reference 5");
        let bad = [c"\xff".as_ptr()];
        assert_eq!(
            fmi3SetString(inst, &VR_SCENARIO, 1, bad.as_ptr(), 1),
            FMI3_ERROR
        );
        assert_eq!(last_log(), "3: fmu: value reference 1: not UTF-8");
        assert_eq!(
            fmi3SetString(inst, &VR_RTOL, 1, vals.as_ptr(), 1),
            FMI3_ERROR
        );
        assert_eq!(
            last_log(),
            "3: fmu: no String variable with value reference 6"
        );
        assert_eq!(
            get_strings(inst, &[VR_METHOD]).1,
            vec!["dopri5".to_string()]
        );

        // Booleans.
        let mut b = true;
        assert_eq!(fmi3GetBoolean(inst, &VR_EXTERNAL, 1, &mut b, 1), FMI3_OK);
        assert!(!b);
        assert_eq!(fmi3SetBoolean(inst, &VR_EXTERNAL, 1, &true, 1), FMI3_OK);
        assert_eq!(fmi3GetBoolean(inst, &VR_EXTERNAL, 1, &mut b, 1), FMI3_OK);
        assert!(b);
        assert_eq!(fmi3GetBoolean(inst, &VR_SPEED, 1, &mut b, 1), FMI3_ERROR);
        assert_eq!(
            last_log(),
            "3: fmu: no Boolean variable with value reference 2"
        );
        assert_eq!(fmi3SetBoolean(inst, &VR_LOAD, 1, &true, 1), FMI3_ERROR);
        assert_eq!(
            last_log(),
            "3: fmu: no Boolean variable with value reference 3"
        );

        // Float64 and the arrays.
        assert_eq!(get_f64(inst, VR_SPEED), (FMI3_OK, 0.0));
        assert_eq!(fmi3SetFloat64(inst, &VR_SPEED, 1, &20.0, 1), FMI3_OK);
        assert_eq!(get_f64(inst, VR_SPEED), (FMI3_OK, 20.0));
        assert_eq!(fmi3SetFloat64(inst, &VR_LOAD, 1, &-1.0, 1), FMI3_ERROR);
        assert_eq!(
            last_log(),
            "3: fmu: load = -1 is out of range: expected 0 (the scenario's) or a finite number > 0"
        );
        assert_eq!(fmi3SetFloat64(inst, &VR_TIME, 1, &1.0, 1), FMI3_ERROR);
        assert_eq!(
            last_log(),
            "3: fmu: no settable Float64 with value reference 0"
        );
        assert_eq!(
            fmi3SetFloat64(inst, &VR_DEMAND, 1, &f64::NAN, 1),
            FMI3_ERROR
        );
        assert_eq!(
            last_log(),
            "3: fmu: i_des = NaN is not a finite current [A]"
        );
        let mut two = [0.0; 2];
        assert_eq!(
            fmi3GetFloat64(inst, &VR_SPEED, 1, two.as_mut_ptr(), 2),
            FMI3_ERROR
        );
        assert_eq!(
            last_log(),
            "3: fmu: 2 values for 1 value references (every variable here is a scalar)"
        );
        assert_eq!(
            fmi3GetFloat64(inst, std::ptr::null(), 0, std::ptr::null_mut(), 0),
            FMI3_OK
        );
        assert_eq!(
            fmi3SetFloat64(inst, std::ptr::null(), 0, std::ptr::null(), 0),
            FMI3_OK
        );
        assert_eq!(
            fmi3GetFloat64(inst, std::ptr::null(), 1, two.as_mut_ptr(), 1),
            FMI3_ERROR
        );
        assert_eq!(last_log(), "3: fmu: null array");
        assert_eq!(
            fmi3SetBoolean(inst, &VR_EXTERNAL, 1, std::ptr::null(), 1),
            FMI3_ERROR
        );
        assert_eq!(last_log(), "3: fmu: null array");
        let (s99, v99) = get_f64(inst, 99);
        assert_eq!(s99, FMI3_ERROR);
        assert!(v99.is_nan(), "{v99}");
        assert_eq!(
            last_log(),
            "3: fmu: no Float64 variable with value reference 99"
        );

        // The life cycle.
        assert_eq!(
            fmi3EnterInitializationMode(inst, false, 0.0, -1.0, false, 0.0),
            FMI3_ERROR
        );
        assert_eq!(
            last_log(),
            "3: fmu: start time -1 is out of range: expected a finite time >= 0 [s]"
        );
        assert_eq!(
            fmi3EnterInitializationMode(inst, false, 0.0, 0.0, false, 0.0),
            FMI3_OK
        );
        assert_eq!(fmi3SetFloat64(inst, &VR_SPEED, 1, &15.0, 1), FMI3_OK);
        assert_eq!(fmi3ExitInitializationMode(inst), FMI3_OK);
        assert_eq!(fmi3EnterStepMode(inst), FMI3_OK);
        assert_eq!(fmi3SetFloat64(inst, &VR_SPEED, 1, &10.0, 1), FMI3_ERROR);
        assert_eq!(
            last_log(),
            "3: fmu: parameters are fixed after initialisation"
        );
        assert_eq!(fmi3SetBoolean(inst, &VR_EXTERNAL, 1, &false, 1), FMI3_ERROR);
        assert_eq!(
            fmi3SetString(inst, &VR_METHOD, 1, vals.as_ptr(), 1),
            FMI3_ERROR
        );
        assert_eq!(
            last_log(),
            "3: fmu: parameters are fixed after initialisation"
        );
        let (s, b_max) = get_f64(inst, VR_B_MAX);
        assert_eq!(s, FMI3_OK);
        assert!(b_max >= 0.0);

        assert_eq!(step(inst, 0.0, 0.005), (FMI3_OK, false, 0.005));
        assert_eq!(step(inst, 0.0, 0.005), (FMI3_ERROR, false, -1.0));
        assert_eq!(
            last_log(),
            "3: fmu: currentCommunicationPoint 0 is not the FMU's time 0.005 [s]"
        );
        assert_eq!(step(inst, 0.005, -1.0), (FMI3_ERROR, false, -1.0));
        assert_eq!(
            last_log(),
            "3: fmu: communicationStepSize -1 is out of range: expected a finite step > 0 [s]"
        );

        // Saved states.
        let mut state: *mut c_void = std::ptr::null_mut();
        assert_eq!(fmi3GetFMUState(inst, &mut state), FMI3_OK);
        assert!(!state.is_null());
        let (_, n_saved) = get_f64(inst, VR_OUTPUTS);
        assert_eq!(step(inst, 0.005, 0.005), (FMI3_OK, false, 0.01));
        assert_eq!(get_f64(inst, VR_TIME), (FMI3_OK, 0.01));
        let saved = state;
        assert_eq!(fmi3GetFMUState(inst, &mut state), FMI3_OK);
        assert_eq!(state, saved);
        assert_eq!(fmi3GetFMUState(inst, std::ptr::null_mut()), FMI3_ERROR);
        assert_eq!(last_log(), "3: fmu: null FMUState pointer");
        assert_eq!(fmi3SetFMUState(inst, std::ptr::null_mut()), FMI3_ERROR);
        assert_eq!(last_log(), "3: fmu: null FMUState");
        let mut first: *mut c_void = std::ptr::null_mut();
        assert_eq!(fmi3Reset(inst), FMI3_OK);
        assert_eq!(
            fmi3EnterInitializationMode(inst, false, 0.0, 0.0, false, 0.0),
            FMI3_OK
        );
        assert_eq!(fmi3ExitInitializationMode(inst), FMI3_OK);
        assert_eq!(step(inst, 0.0, 0.005), (FMI3_OK, false, 0.005));
        assert_eq!(fmi3GetFMUState(inst, &mut first), FMI3_OK);
        assert_eq!(step(inst, 0.005, 0.005), (FMI3_OK, false, 0.01));
        assert_eq!(fmi3SetFMUState(inst, first), FMI3_OK);
        assert_eq!(get_f64(inst, VR_TIME), (FMI3_OK, 0.005));
        assert_eq!(get_f64(inst, VR_OUTPUTS).1.to_bits(), n_saved.to_bits());
        assert_eq!(fmi3FreeFMUState(inst, &mut first), FMI3_OK);
        assert!(first.is_null());
        assert_eq!(fmi3FreeFMUState(inst, &mut state), FMI3_OK);
        assert!(state.is_null());
        assert_eq!(fmi3FreeFMUState(inst, std::ptr::null_mut()), FMI3_OK);

        // Not supported: an error naming the function.
        let mut i8v = 0i8;
        assert_eq!(fmi3GetInt8(inst, &VR_SPEED, 1, &mut i8v, 1), FMI3_ERROR);
        assert_eq!(
            last_log(),
            "3: fmu: fmi3GetInt8 is not supported by railwear.fmu"
        );
        assert_eq!(fmi3SetUInt64(inst, &VR_SPEED, 1, &7u64, 1), FMI3_ERROR);
        assert_eq!(
            last_log(),
            "3: fmu: fmi3SetUInt64 is not supported by railwear.fmu"
        );
        assert_eq!(fmi3EnterEventMode(inst), FMI3_ERROR);
        assert_eq!(
            last_log(),
            "3: fmu: fmi3EnterEventMode is not supported by railwear.fmu"
        );
        assert_eq!(fmi3SetTime(inst, 1.0), FMI3_ERROR);
        assert_eq!(
            last_log(),
            "3: fmu: fmi3SetTime is not supported by railwear.fmu"
        );

        assert_eq!(fmi3Terminate(inst), FMI3_OK);
        assert_eq!(step(inst, 0.005, 0.005), (FMI3_ERROR, false, -1.0));
        assert_eq!(last_log(), "3: fmu: fmi3DoStep outside step mode");
        assert_eq!(fmi3Reset(inst), FMI3_OK);
        assert_eq!(get_strings(inst, &[VR_METHOD]).1, vec![String::new()]);
        assert_eq!(get_f64(inst, VR_SPEED), (FMI3_OK, 0.0));
        fmi3FreeInstance(inst);
        fmi3FreeInstance(std::ptr::null_mut());
    }
}
