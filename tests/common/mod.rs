//! A tiny FMI 2.0 host for the integration tests: it calls the exported C functions
//! of the library exactly as a host would, and records what the FMU logs.

#![allow(dead_code)]

use dynamic_stall::fmi2::exports::*;
use dynamic_stall::fmi2::types::*;
use std::ffi::{CStr, CString};
use std::os::raw::c_void;
use std::sync::Mutex;

/// One logged message: status, category, text.
pub type Message = (fmi2Status, String, String);

/// Per-instance log (through componentEnvironment: no global state).
pub struct Log {
    pub messages: Mutex<Vec<Message>>,
}

/// The logger, declared without the variadic tail: FMI calls it with a format
/// string and no arguments here (the FMU escapes '%'), and on the C ABI a
/// non-variadic callee receives the fixed arguments unchanged.
unsafe extern "C" fn record(
    env: fmi2ComponentEnvironment,
    _name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
) {
    assert!(!category.is_null(), "the FMU passed a NULL category");
    assert!(!message.is_null(), "the FMU passed a NULL message");
    let log = &*(env as *const Log);
    let cat = CStr::from_ptr(category).to_string_lossy().into_owned();
    let msg = CStr::from_ptr(message).to_string_lossy().into_owned();
    log.messages.lock().unwrap().push((status, cat, msg));
}

pub fn logger_fn() -> fmi2CallbackLogger {
    // SAFETY: see `record`: same fixed arguments, no variadic ones are read.
    Some(unsafe { std::mem::transmute::<*const (), unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...)>(record as *const ()) })
}

pub const DS_GUID: &str = dynamic_stall::variables::dynamic_stall::GUID;

pub struct Fmu {
    pub c: fmi2Component,
    pub log: Box<Log>,
    callbacks: Box<fmi2CallbackFunctions>,
}

impl Fmu {
    pub fn try_new(name: &str, guid: &str, fmu_type: i32) -> (Option<Fmu>, Vec<Message>) {
        let log = Box::new(Log { messages: Mutex::new(Vec::new()) });
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: logger_fn(),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &*log as *const Log as *mut c_void,
        });
        let name = CString::new(name).unwrap();
        let guid = CString::new(guid).unwrap();
        let c = fmi2Instantiate(name.as_ptr(), fmu_type, guid.as_ptr(), std::ptr::null(), &*callbacks, 0, 0);
        let msgs = log.messages.lock().unwrap().clone();
        if c.is_null() {
            (None, msgs)
        } else {
            (Some(Fmu { c, log, callbacks }), msgs)
        }
    }

    pub fn new() -> Fmu {
        Self::try_new("test", DS_GUID, FMI2_CO_SIMULATION).0.expect("instantiate")
    }

    /// Instantiated → initialized (StepComplete) with the given start values.
    pub fn initialized(reals: &[(&str, f64)], ints: &[(&str, i32)]) -> Fmu {
        let f = Self::new();
        assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), fmi2Status::fmi2OK);
        for &(n, v) in reals {
            assert_eq!(f.set_real(n, v), fmi2Status::fmi2OK, "{n} = {v}: {:?}", f.messages());
        }
        for &(n, v) in ints {
            assert_eq!(f.set_int(n, v), fmi2Status::fmi2OK, "{n} = {v}: {:?}", f.messages());
        }
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Status::fmi2OK, "{:?}", f.messages());
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2Status::fmi2OK, "{:?}", f.messages());
        f
    }

    pub fn messages(&self) -> Vec<Message> {
        self.log.messages.lock().unwrap().clone()
    }

    pub fn clear(&self) {
        self.log.messages.lock().unwrap().clear();
    }

    /// The last error message, if any.
    pub fn last_error(&self) -> Option<String> {
        self.messages().into_iter().rev().find(|m| m.0 == fmi2Status::fmi2Error).map(|m| m.2)
    }

    pub fn set_real(&self, name: &str, v: f64) -> fmi2Status {
        let vr = vr(name);
        fmi2SetReal(self.c, &vr, 1, &v)
    }

    pub fn set_int(&self, name: &str, v: i32) -> fmi2Status {
        let vr = vr(name);
        fmi2SetInteger(self.c, &vr, 1, &v)
    }

    pub fn get_real(&self, name: &str) -> f64 {
        let vr = vr(name);
        let mut v = f64::NAN;
        assert_eq!(fmi2GetReal(self.c, &vr, 1, &mut v), fmi2Status::fmi2OK, "get {name}: {:?}", self.messages());
        v
    }

    pub fn try_get_real(&self, name: &str) -> (fmi2Status, f64) {
        let vr = vr(name);
        let mut v = f64::NAN;
        (fmi2GetReal(self.c, &vr, 1, &mut v), v)
    }

    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        fmi2DoStep(self.c, t, h, 1)
    }

    /// Serialized bytes of the current state.
    pub fn serialize(&self) -> Vec<u8> {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(self.c, &mut s), fmi2Status::fmi2OK);
        let mut n = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(self.c, s, &mut n), fmi2Status::fmi2OK);
        let mut bytes = vec![0u8; n];
        assert_eq!(fmi2SerializeFMUstate(self.c, s, bytes.as_mut_ptr() as *mut fmi2Byte, n), fmi2Status::fmi2OK);
        assert_eq!(fmi2FreeFMUstate(self.c, &mut s), fmi2Status::fmi2OK);
        assert!(s.is_null());
        bytes
    }

    /// Restores serialized bytes; returns the status of deserialize (or set).
    pub fn deserialize(&self, bytes: &[u8]) -> fmi2Status {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        let st = fmi2DeSerializeFMUstate(self.c, bytes.as_ptr() as *const fmi2Byte, bytes.len(), &mut s);
        if st != fmi2Status::fmi2OK {
            return st;
        }
        let st = fmi2SetFMUstate(self.c, s);
        assert_eq!(fmi2FreeFMUstate(self.c, &mut s), fmi2Status::fmi2OK);
        st
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        fmi2FreeInstance(self.c);
    }
}

/// Value reference of a DynamicStall variable by name.
pub fn vr(name: &str) -> fmi2ValueReference {
    dynamic_stall::variables::dynamic_stall::VARIABLES
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .value_reference
}
