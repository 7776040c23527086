//! A generic in-process FMI 2.0 host for the hardening tests (misuse matrix, random call
//! sequences, threads, processes, resources, memory): it serves every model the library's
//! registry knows, so AirfoilSection is covered as soon as it is registered.
//!
//! Needs `mod common;` next to `mod harness;` in the test file (the recording logger).

#![allow(dead_code)]

use crate::common::{logger_fn, Log, Message};
use dynamic_stall::fmi2::exports::*;
use dynamic_stall::fmi2::instance::{Instance, MachineState};
use dynamic_stall::fmi2::types::fmi2Status::*;
use dynamic_stall::fmi2::types::*;
use dynamic_stall::model::{Causality, Description, Start, VarType, Variability, Variable};
use std::ffi::{CStr, CString};
use std::os::raw::{c_char, c_void};
use std::sync::Mutex;

/// One model served by the library: identifier, GUID and generated variable table.
#[derive(Clone)]
pub struct ModelInfo {
    pub id: &'static str,
    pub guid: String,
    pub desc: &'static Description,
}

/// Every model of the registry (DynamicStall; AirfoilSection once registered).
pub fn models() -> Vec<ModelInfo> {
    dynamic_stall::registry::known_guids()
        .iter()
        .map(|entry| {
            let guid = entry
                .split_whitespace()
                .find(|w| w.starts_with('{'))
                .unwrap_or_else(|| panic!("no GUID in registry entry {entry:?}"))
                .to_string();
            let desc = dynamic_stall::registry::create(&guid)
                .unwrap_or_else(|| panic!("registry lists {guid} but cannot create it"))
                .description();
            ModelInfo { id: desc.model_identifier, guid, desc }
        })
        .collect()
}

pub fn model(id: &str) -> Option<ModelInfo> {
    models().into_iter().find(|m| m.id == id)
}

/// Communication step used by the drivers (below DynamicStall's default max_step).
pub const H: f64 = 0.002;

/// One instance, created through fmi2Instantiate, freed on drop.
pub struct Host {
    pub c: fmi2Component,
    pub log: Box<Log>,
    callbacks: Box<fmi2CallbackFunctions>,
    pub model: ModelInfo,
}

// SAFETY (tests): an instance is used by one thread at a time; the FMU promises that
// instances share no mutable state, which is exactly what tests/threads.rs checks.
unsafe impl Send for Host {}

impl Host {
    /// fmi2Instantiate with the given resource location (NULL if None) and loggingOn.
    pub fn instantiate(model: &ModelInfo, resource_location: Option<&CStr>, logging_on: bool) -> Result<Host, Vec<Message>> {
        let log = Box::new(Log { messages: Mutex::new(Vec::new()) });
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: logger_fn(),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &*log as *const Log as *mut c_void,
        });
        let name = CString::new(format!("{}-under-test", model.id)).unwrap();
        let guid = CString::new(model.guid.as_str()).unwrap();
        let resource = resource_location.map_or(std::ptr::null(), |r| r.as_ptr());
        let c = fmi2Instantiate(
            name.as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            resource,
            &*callbacks,
            FMI2_FALSE,
            if logging_on { FMI2_TRUE } else { FMI2_FALSE },
        );
        if c.is_null() {
            return Err(log.messages.lock().unwrap().clone());
        }
        Ok(Host { c, log, callbacks, model: model.clone() })
    }

    pub fn new(model: &ModelInfo) -> Host {
        Self::instantiate(model, None, false).unwrap_or_else(|m| panic!("fmi2Instantiate of {}: {m:?}", model.id))
    }

    /// Instantiated → StepComplete at `start` (stop time optional).
    pub fn initialized(model: &ModelInfo, start: f64, stop: Option<f64>) -> Host {
        let h = Self::new(model);
        h.init(start, stop);
        h
    }

    pub fn init(&self, start: f64, stop: Option<f64>) {
        let (defined, stop) = stop.map_or((FMI2_FALSE, 0.0), |s| (FMI2_TRUE, s));
        self.ok(fmi2SetupExperiment(self.c, FMI2_FALSE, 0.0, start, defined, stop), "fmi2SetupExperiment");
        self.ok(fmi2EnterInitializationMode(self.c), "fmi2EnterInitializationMode");
        self.ok(fmi2ExitInitializationMode(self.c), "fmi2ExitInitializationMode");
    }

    /// Asserts OK (or Warning), with the log in the message.
    pub fn ok(&self, status: fmi2Status, what: &str) {
        assert!(
            matches!(status, fmi2OK | fmi2Warning),
            "{}: {what} returned {status:?}; log: {:?}",
            self.model.id,
            self.messages()
        );
    }

    // ------------------------------------------------------------ log

    pub fn messages(&self) -> Vec<Message> {
        self.log.messages.lock().unwrap().clone()
    }

    pub fn clear(&self) {
        self.log.messages.lock().unwrap().clear();
    }

    pub fn last_error(&self) -> Option<String> {
        self.messages().into_iter().rev().find(|m| m.0 == fmi2Error).map(|m| m.2)
    }

    /// A panic caught at the C boundary shows up as this message.
    pub fn internal_errors(&self) -> Vec<String> {
        self.messages().into_iter().filter(|m| m.2.contains("internal error")).map(|m| m.2).collect()
    }

    // ------------------------------------------------------------ the layer's state (tests only)

    /// The FMI state the instance is in (read through the component pointer).
    pub fn machine_state(&self) -> MachineState {
        // SAFETY: c is a live component from fmi2Instantiate, i.e. a Box<Instance>.
        unsafe { (*(self.c as *const Instance)).state }
    }

    /// Puts the instance in `state`: the only way to reach the states this FMU never
    /// enters by itself (StepFailed, StepCanceled, Fatal; Error needs a panic).
    pub fn force_state(&self, state: MachineState) {
        // SAFETY: as above; nothing else uses the instance meanwhile.
        unsafe { (*(self.c as *mut Instance)).state = state }
    }

    // ------------------------------------------------------------ variables

    pub fn var(&self, name: &str) -> &'static Variable {
        self.try_var(name).unwrap_or_else(|| panic!("{} has no variable {name}", self.model.id))
    }

    pub fn try_var(&self, name: &str) -> Option<&'static Variable> {
        self.model.desc.variables.iter().find(|v| v.name == name)
    }

    pub fn set_real(&self, name: &str, v: f64) -> fmi2Status {
        self.set_real_vr(self.var(name).value_reference, v)
    }

    pub fn set_real_vr(&self, vr: u32, v: f64) -> fmi2Status {
        fmi2SetReal(self.c, &vr, 1, &v)
    }

    pub fn get_real(&self, name: &str) -> (fmi2Status, f64) {
        self.get_real_vr(self.var(name).value_reference)
    }

    pub fn get_real_vr(&self, vr: u32) -> (fmi2Status, f64) {
        let mut v = f64::NAN;
        (fmi2GetReal(self.c, &vr, 1, &mut v), v)
    }

    pub fn real(&self, name: &str) -> f64 {
        let (s, v) = self.get_real(name);
        self.ok(s, &format!("fmi2GetReal({name})"));
        v
    }

    pub fn set_int_vr(&self, vr: u32, v: i32) -> fmi2Status {
        fmi2SetInteger(self.c, &vr, 1, &v)
    }

    pub fn get_int_vr(&self, vr: u32) -> (fmi2Status, i32) {
        let mut v = i32::MIN;
        (fmi2GetInteger(self.c, &vr, 1, &mut v), v)
    }

    pub fn set_bool_vr(&self, vr: u32, v: bool) -> fmi2Status {
        let b = if v { FMI2_TRUE } else { FMI2_FALSE };
        fmi2SetBoolean(self.c, &vr, 1, &b)
    }

    pub fn get_bool_vr(&self, vr: u32) -> (fmi2Status, fmi2Boolean) {
        let mut v = -1;
        (fmi2GetBoolean(self.c, &vr, 1, &mut v), v)
    }

    pub fn set_string_vr(&self, vr: u32, v: &str) -> fmi2Status {
        let s = CString::new(v).unwrap();
        let p = s.as_ptr();
        fmi2SetString(self.c, &vr, 1, &p)
    }

    pub fn get_string_vr(&self, vr: u32) -> (fmi2Status, Option<String>) {
        let mut p: fmi2String = std::ptr::null();
        let s = fmi2GetString(self.c, &vr, 1, &mut p);
        // SAFETY: on success the FMU hands out a NUL-terminated string valid until its next call.
        let text = (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned());
        (s, text)
    }

    /// Sets `v` to its current value through its own accessor (used to probe "may it be set now?").
    pub fn set_to_current(&self, v: &Variable) -> fmi2Status {
        let vr = v.value_reference;
        match v.var_type {
            VarType::Real => {
                let (_, x) = self.get_real_vr(vr);
                self.set_real_vr(vr, if x.is_finite() { x } else { start_real(v) })
            }
            VarType::Integer | VarType::Enumeration => {
                let (s, x) = self.get_int_vr(vr);
                self.set_int_vr(vr, if s == fmi2OK { x } else { start_int(v) })
            }
            VarType::Boolean => {
                let (s, x) = self.get_bool_vr(vr);
                self.set_bool_vr(vr, if s == fmi2OK { x != 0 } else { matches!(v.start, Start::Boolean(true)) })
            }
            VarType::String => {
                let (_, x) = self.get_string_vr(vr);
                self.set_string_vr(vr, &x.unwrap_or_default())
            }
        }
    }

    // ------------------------------------------------------------ stepping

    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        fmi2DoStep(self.c, t, h, FMI2_TRUE)
    }

    /// fmi2LastSuccessfulTime.
    pub fn time(&self) -> f64 {
        let mut t = f64::NAN;
        self.ok(fmi2GetRealStatus(self.c, FMI2_LAST_SUCCESSFUL_TIME, &mut t), "fmi2GetRealStatus");
        t
    }

    /// Sets every Real input to a smooth motion at time `t`; `k` varies it per instance.
    pub fn drive(&self, t: f64, k: usize) {
        for v in self.model.desc.variables.iter().filter(|v| v.causality == Causality::Input && v.var_type == VarType::Real) {
            let x = drive_value(v, t, k);
            self.ok(self.set_real_vr(v.value_reference, x), &format!("fmi2SetReal({} = {x})", v.name));
        }
    }

    /// `n` driven steps of `h` from the current time; returns every observation.
    pub fn run(&self, n: usize, h: f64, k: usize) -> Vec<Vec<u64>> {
        self.run_observing(n, h, k, |host| host.observe())
    }

    /// As `run`, observing only what the model computes (outputs and locals).
    pub fn run_computed(&self, n: usize, h: f64, k: usize) -> Vec<Vec<u64>> {
        self.run_observing(n, h, k, |host| host.observe_computed())
    }

    fn run_observing(&self, n: usize, h: f64, k: usize, observe: impl Fn(&Host) -> Vec<u64>) -> Vec<Vec<u64>> {
        let mut t = self.time();
        let mut trace = Vec::with_capacity(n);
        for _ in 0..n {
            self.drive(t, k);
            self.ok(self.step(t, h), &format!("fmi2DoStep({t}, {h})"));
            t += h;
            trace.push(observe(self));
        }
        trace
    }

    /// The bits of every Real, Integer and Boolean value the instance shows now.
    pub fn observe(&self) -> Vec<u64> {
        self.observe_where(|_| true)
    }

    /// The bits of every output and local.
    pub fn observe_computed(&self) -> Vec<u64> {
        self.observe_where(|v| matches!(v.causality, Causality::Output | Causality::Local))
    }

    fn observe_where(&self, keep: impl Fn(&Variable) -> bool) -> Vec<u64> {
        let mut out = Vec::new();
        for v in self.model.desc.variables.iter().filter(|v| keep(v)) {
            let vr = v.value_reference;
            let (s, bits) = match v.var_type {
                VarType::Real => {
                    let (s, x) = self.get_real_vr(vr);
                    (s, x.to_bits())
                }
                VarType::Integer | VarType::Enumeration => {
                    let (s, x) = self.get_int_vr(vr);
                    (s, x as u64)
                }
                VarType::Boolean => {
                    let (s, x) = self.get_bool_vr(vr);
                    (s, x as u64)
                }
                VarType::String => continue,
            };
            self.ok(s, &format!("get {}", v.name));
            out.push(bits);
        }
        out
    }

    // ------------------------------------------------------------ FMU states

    pub fn serialize(&self) -> Vec<u8> {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        self.ok(fmi2GetFMUstate(self.c, &mut s), "fmi2GetFMUstate");
        let bytes = self.serialize_state(s);
        self.ok(fmi2FreeFMUstate(self.c, &mut s), "fmi2FreeFMUstate");
        bytes
    }

    pub fn serialize_state(&self, s: fmi2FMUstate) -> Vec<u8> {
        let mut n = 0usize;
        self.ok(fmi2SerializedFMUstateSize(self.c, s, &mut n), "fmi2SerializedFMUstateSize");
        let mut bytes = vec![0u8; n];
        self.ok(fmi2SerializeFMUstate(self.c, s, bytes.as_mut_ptr() as *mut fmi2Byte, n), "fmi2SerializeFMUstate");
        bytes
    }

    /// fmi2DeSerializeFMUstate + fmi2SetFMUstate + fmi2FreeFMUstate.
    pub fn deserialize(&self, bytes: &[u8]) -> fmi2Status {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        let st = fmi2DeSerializeFMUstate(self.c, bytes.as_ptr() as *const fmi2Byte, bytes.len(), &mut s);
        if st != fmi2OK {
            return st;
        }
        let st = fmi2SetFMUstate(self.c, s);
        self.ok(fmi2FreeFMUstate(self.c, &mut s), "fmi2FreeFMUstate");
        st
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        fmi2FreeInstance(self.c);
    }
}

pub fn start_real(v: &Variable) -> f64 {
    match v.start {
        Start::Real(x) => x,
        _ => 0.0,
    }
}

pub fn start_int(v: &Variable) -> i32 {
    match v.start {
        Start::Integer(x) => x,
        _ => v.items.first().map_or(0, |i| i.0),
    }
}

/// A smooth input history per variable name; DynamicStall is driven into and out of stall
/// (θ = 11.5° ± 10°), AirfoilSection by oscillating loads; any other input keeps its start.
pub fn drive_value(v: &Variable, t: f64, k: usize) -> f64 {
    let s = 1.0 + 0.01 * k as f64;
    let (w, a) = (10.0, 0.175 * s);
    match v.name {
        "pitch" => 0.2 + a * (w * t).sin(),
        "pitch_rate" => a * w * (w * t).cos(),
        "pitch_acceleration" => -a * w * w * (w * t).sin(),
        "plunge" => 0.01 * s * (7.0 * t).sin(),
        "plunge_velocity" => 0.07 * s * (7.0 * t).cos(),
        "plunge_acceleration" => -0.49 * s * (7.0 * t).sin(),
        "velocity" => 99.0 + 3.0 * s * (3.0 * t).sin(),
        "velocity_rate" => 9.0 * s * (3.0 * t).cos(),
        "lift" => 200.0 * s * (20.0 * t).sin(),
        "moment" => 20.0 * s * (20.0 * t + 1.0).sin(),
        _ => start_real(v),
    }
}

/// Variables by causality and variability, for the generic tests.
pub fn vars<'a>(desc: &'a Description, f: impl Fn(&Variable) -> bool + 'a) -> impl Iterator<Item = &'a Variable> + 'a {
    desc.variables.iter().filter(move |v| f(v))
}

pub fn is_fixed_parameter(v: &Variable) -> bool {
    v.causality == Causality::Parameter && v.variability == Variability::Fixed
}

pub fn is_tunable_parameter(v: &Variable) -> bool {
    v.causality == Causality::Parameter && v.variability == Variability::Tunable
}

pub fn c(s: &str) -> CString {
    CString::new(s).unwrap()
}

pub fn null<T>() -> *const T {
    std::ptr::null()
}

pub fn null_mut<T>() -> *mut T {
    std::ptr::null_mut()
}

pub type CStrPtr = *const c_char;
