//! The in-process FMI 2.0 test host: it calls the library's exported C functions exactly
//! as a host would (through the FMI 2.0 C ABI, in this process), serves every model the
//! library knows ([`models`]), and records what each instance logs.
//!
//! One instance is one [`Host`]: created by fmi2Instantiate, freed by fmi2FreeInstance on
//! drop. Its methods are safe: each keeps the FMI 2.0 calling convention that the unsafe
//! exports require (see the `# Safety` section of `src/fmi2/exports.rs`) — the component
//! is the live one fmi2Instantiate returned, every array has the length passed with it,
//! every string is a NUL-terminated `CString`, every FMU state is one this instance made.
//! Tests that call an export themselves (NULL arguments, raw arrays) do it in their own
//! `unsafe` block with the reason it keeps the contract.

#![allow(dead_code)] // each test binary uses a part of the host

use dynamic_stall::fmi2::exports::*;
use dynamic_stall::fmi2::instance::{Instance, MachineState};
use dynamic_stall::fmi2::types::fmi2Status::*;
use dynamic_stall::fmi2::types::*;
use dynamic_stall::model::{Causality, Description, Start, VarType, Variability, Variable};
use std::ffi::{CStr, CString};
use std::os::raw::{c_char, c_void};
use std::sync::Mutex;

// ------------------------------------------------------------------------ the models

/// One model served by the library: identifier, GUID and generated variable table.
#[derive(Clone, Debug)]
pub struct ModelInfo {
    pub id: &'static str,
    pub guid: String,
    pub desc: &'static Description,
}

/// Every model of the library (`dynamic_stall::models`, one per modelDescription/ folder).
pub fn models() -> Vec<ModelInfo> {
    dynamic_stall::models::known_guids()
        .iter()
        .map(|entry| {
            let guid = entry
                .split_whitespace()
                .find(|w| w.starts_with('{'))
                .unwrap_or_else(|| panic!("no GUID in registry entry {entry:?}"))
                .to_string();
            let desc = dynamic_stall::models::create(&guid)
                .unwrap_or_else(|| panic!("registry lists {guid} but cannot create it"))
                .description();
            ModelInfo { id: desc.model_identifier, guid, desc }
        })
        .collect()
}

/// The model with identifier `id`, if the library serves it.
pub fn model(id: &str) -> Option<ModelInfo> {
    models().into_iter().find(|m| m.id == id)
}

/// The GUID of DynamicStall.
pub const DS_GUID: &str = dynamic_stall::variables::dynamic_stall::GUID;

/// DynamicStall, the model most tests of the physics drive.
pub fn dynamic_stall_model() -> ModelInfo {
    model("DynamicStall").expect("the library serves DynamicStall")
}

/// Value reference of a DynamicStall variable by name.
pub fn vr(name: &str) -> fmi2ValueReference {
    dynamic_stall::variables::dynamic_stall::VARIABLES
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .value_reference
}

/// Communication step used by the generic drivers (below DynamicStall's default max_step).
pub const H: f64 = 0.002;

// ------------------------------------------------------------------------ the logger

/// One logged message: status, category, text.
pub type Message = (fmi2Status, String, String);

/// Per-instance log, reached through componentEnvironment (no global state).
#[derive(Debug, Default)]
pub struct Log {
    pub messages: Mutex<Vec<Message>>,
}

impl Log {
    pub fn messages(&self) -> Vec<Message> {
        self.messages.lock().unwrap().clone()
    }

    /// Callbacks that record into this log (which must outlive every instance given them).
    pub fn callbacks(&self) -> fmi2CallbackFunctions {
        fmi2CallbackFunctions {
            logger: logger_fn(),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: self as *const Log as *mut c_void,
        }
    }
}

/// The logger, declared without the variadic tail: FMI calls it with a format string and
/// no arguments here (the FMU escapes '%'), and on the C ABI a non-variadic callee
/// receives the fixed arguments unchanged.
///
/// # Safety
/// `env` is the `Log` given in [`Log::callbacks`]; `category` and `message` are
/// NUL-terminated strings (asserted non-NULL).
unsafe extern "C" fn record(
    env: fmi2ComponentEnvironment,
    _name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
) {
    assert!(!category.is_null(), "the FMU passed a NULL category");
    assert!(!message.is_null(), "the FMU passed a NULL message");
    // SAFETY: env is the &Log of `Log::callbacks`, alive while its instance is.
    let log = unsafe { &*(env as *const Log) };
    // SAFETY: non-NULL (asserted) strings from the FMU are NUL-terminated (FMI 2.0 §2.1.5).
    let (cat, msg) = unsafe { (CStr::from_ptr(category), CStr::from_ptr(message)) };
    let (cat, msg) = (cat.to_string_lossy().into_owned(), msg.to_string_lossy().into_owned());
    log.messages.lock().unwrap().push((status, cat, msg));
}

/// [`record`] as the FMI logger type.
pub fn logger_fn() -> fmi2CallbackLogger {
    type Variadic = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    // SAFETY: see `record`: the same fixed arguments; no variadic one is ever read.
    Some(unsafe { std::mem::transmute::<*const (), Variadic>(record as *const ()) })
}

// ------------------------------------------------------------------------ one instance

/// One instance, created through fmi2Instantiate, freed on drop.
///
/// Invariant: `c` is the live component fmi2Instantiate returned for `log` and
/// `callbacks` (both boxed: their addresses stay put), or NULL once freed.
pub struct Host {
    c: fmi2Component,
    log: Box<Log>,
    callbacks: Box<fmi2CallbackFunctions>,
    pub model: ModelInfo,
}

// SAFETY: an instance is used by one thread at a time (a `Host` is not Sync); the FMU
// promises that instances share no mutable state, which is what tests/threads.rs checks.
unsafe impl Send for Host {}

impl std::fmt::Debug for Host {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Host({} at {:?})", self.model.id, self.c)
    }
}

impl Host {
    /// fmi2Instantiate of `model` (Co-Simulation) with the given resource location (NULL
    /// if None) and loggingOn; the log so far if the FMU refuses.
    pub fn instantiate(model: &ModelInfo, resource_location: Option<&CStr>, logging_on: bool) -> Result<Host, Vec<Message>> {
        let name = format!("{}-under-test", model.id);
        Self::instantiate_with(model.clone(), &name, &model.guid, FMI2_CO_SIMULATION, resource_location, logging_on)
    }

    /// fmi2Instantiate with any instance name, GUID and fmuType (NULL resources, logging
    /// off): how the arguments of instantiation are tested.
    pub fn instantiate_as(name: &str, guid: &str, fmu_type: i32) -> Result<Host, Vec<Message>> {
        let model = models().into_iter().find(|m| m.guid == guid).unwrap_or_else(dynamic_stall_model);
        Self::instantiate_with(model, name, guid, fmu_type, None, false)
    }

    fn instantiate_with(
        model: ModelInfo,
        name: &str,
        guid: &str,
        fmu_type: i32,
        resource_location: Option<&CStr>,
        logging_on: bool,
    ) -> Result<Host, Vec<Message>> {
        let log = Box::new(Log::default());
        let callbacks = Box::new(log.callbacks());
        let name = CString::new(name).unwrap();
        let guid = CString::new(guid).unwrap();
        let resource = resource_location.map_or(std::ptr::null(), |r| r.as_ptr());
        let logging_on = if logging_on { FMI2_TRUE } else { FMI2_FALSE };
        // SAFETY: the strings are NUL-terminated CStrings (or NULL) alive for the call; the
        // callbacks and the log they point to are boxed and kept by the Host, so they
        // outlive the instance.
        let c = unsafe {
            fmi2Instantiate(name.as_ptr(), fmu_type, guid.as_ptr(), resource, &*callbacks, FMI2_FALSE, logging_on)
        };
        if c.is_null() {
            return Err(log.messages());
        }
        Ok(Host { c, log, callbacks, model })
    }

    /// A new instance of `model`.
    pub fn new(model: &ModelInfo) -> Host {
        Self::instantiate(model, None, false).unwrap_or_else(|m| panic!("fmi2Instantiate of {}: {m:?}", model.id))
    }

    /// A new instance of `model` in StepComplete at `start` (stop time optional).
    pub fn initialized(model: &ModelInfo, start: f64, stop: Option<f64>) -> Host {
        let h = Self::new(model);
        h.init(start, stop);
        h
    }

    /// A new DynamicStall instance.
    pub fn dynamic_stall() -> Host {
        Self::new(&dynamic_stall_model())
    }

    /// A new DynamicStall instance, initialized (StepComplete at t = 0, no stop time) with
    /// the given Real and Integer start values; every call must return fmi2OK.
    pub fn dynamic_stall_initialized(reals: &[(&str, f64)], ints: &[(&str, i32)]) -> Host {
        let f = Self::dynamic_stall();
        assert_eq!(f.setup_experiment(None, 0.0, None), fmi2OK);
        for &(n, v) in reals {
            assert_eq!(f.set_real(n, v), fmi2OK, "{n} = {v}: {:?}", f.messages());
        }
        for &(n, v) in ints {
            assert_eq!(f.set_int(n, v), fmi2OK, "{n} = {v}: {:?}", f.messages());
        }
        assert_eq!(f.enter_initialization_mode(), fmi2OK, "{:?}", f.messages());
        assert_eq!(f.exit_initialization_mode(), fmi2OK, "{:?}", f.messages());
        f
    }

    /// The component, for the tests that call the exports themselves.
    pub fn c(&self) -> fmi2Component {
        self.c
    }

    /// fmi2FreeInstance now (whatever the state, FMU states still held), not at drop.
    pub fn free_instance(mut self) {
        // SAFETY: c is live (the invariant) and freed once: it is NULL afterwards, and
        // fmi2FreeInstance(NULL) in Drop does nothing.
        unsafe { fmi2FreeInstance(self.c) };
        self.c = std::ptr::null_mut();
    }

    /// Setup, enter and exit initialization: StepComplete at `start`; OK or Warning.
    pub fn init(&self, start: f64, stop: Option<f64>) {
        self.ok(self.setup_experiment(None, start, stop), "fmi2SetupExperiment");
        self.ok(self.enter_initialization_mode(), "fmi2EnterInitializationMode");
        self.ok(self.exit_initialization_mode(), "fmi2ExitInitializationMode");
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

    // -------------------------------------------------------------------- log

    pub fn messages(&self) -> Vec<Message> {
        self.log.messages()
    }

    pub fn clear(&self) {
        self.log.messages.lock().unwrap().clear();
    }

    /// The last error message, if any.
    pub fn last_error(&self) -> Option<String> {
        self.messages().into_iter().rev().find(|m| m.0 == fmi2Error).map(|m| m.2)
    }

    /// A panic caught at the C boundary shows up as this message.
    pub fn internal_errors(&self) -> Vec<String> {
        self.messages().into_iter().filter(|m| m.2.contains("internal error")).map(|m| m.2).collect()
    }

    // -------------------------------------------------------------------- the layer's state (tests only)

    /// The FMI state the instance is in (read through the component pointer).
    pub fn machine_state(&self) -> MachineState {
        // SAFETY: c is a live component from fmi2Instantiate, i.e. a Box<Instance>, and no
        // FMI call on it runs meanwhile (a Host is used by one thread at a time).
        unsafe { (*(self.c as *const Instance)).state }
    }

    /// Puts the instance in `state`: the only way to reach the states this FMU never
    /// enters by itself (StepFailed, StepCanceled, Fatal; Error needs a panic).
    pub fn force_state(&self, state: MachineState) {
        // SAFETY: as in `machine_state`; nothing else uses the instance meanwhile.
        unsafe { (*(self.c as *mut Instance)).state = state }
    }

    // -------------------------------------------------------------------- life cycle

    /// fmi2SetupExperiment with an optional tolerance and stop time.
    pub fn setup_experiment(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> fmi2Status {
        let (tol_defined, tol) = tolerance.map_or((FMI2_FALSE, 0.0), |t| (FMI2_TRUE, t));
        let (stop_defined, stop) = stop.map_or((FMI2_FALSE, 0.0), |s| (FMI2_TRUE, s));
        // SAFETY: c is live (the invariant); no pointer argument.
        unsafe { fmi2SetupExperiment(self.c, tol_defined, tol, start, stop_defined, stop) }
    }

    pub fn enter_initialization_mode(&self) -> fmi2Status {
        // SAFETY: c is live (the invariant); no pointer argument.
        unsafe { fmi2EnterInitializationMode(self.c) }
    }

    pub fn exit_initialization_mode(&self) -> fmi2Status {
        // SAFETY: c is live (the invariant); no pointer argument.
        unsafe { fmi2ExitInitializationMode(self.c) }
    }

    pub fn terminate(&self) -> fmi2Status {
        // SAFETY: c is live (the invariant); no pointer argument.
        unsafe { fmi2Terminate(self.c) }
    }

    pub fn reset(&self) -> fmi2Status {
        // SAFETY: c is live (the invariant); no pointer argument.
        unsafe { fmi2Reset(self.c) }
    }

    pub fn cancel_step(&self) -> fmi2Status {
        // SAFETY: c is live (the invariant); no pointer argument.
        unsafe { fmi2CancelStep(self.c) }
    }

    /// fmi2SetDebugLogging with the given categories (none: all of them).
    pub fn set_debug_logging(&self, on: bool, categories: &[&str]) -> fmi2Status {
        let names: Vec<CString> = categories.iter().map(|s| c(s)).collect();
        let ptrs: Vec<fmi2String> = names.iter().map(|s| s.as_ptr()).collect();
        let p = if ptrs.is_empty() { std::ptr::null() } else { ptrs.as_ptr() };
        // SAFETY: c is live; `ptrs` holds `ptrs.len()` NUL-terminated strings kept alive by
        // `names` for the call (NULL with 0 categories).
        unsafe { fmi2SetDebugLogging(self.c, if on { FMI2_TRUE } else { FMI2_FALSE }, ptrs.len(), p) }
    }

    // -------------------------------------------------------------------- variables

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
        // SAFETY: c is live; one value reference and one value (nvr = 1).
        unsafe { fmi2SetReal(self.c, &vr, 1, &v) }
    }

    /// fmi2GetReal of one variable: the status and the value (NaN if none was written).
    pub fn get_real(&self, name: &str) -> (fmi2Status, f64) {
        self.get_real_vr(self.var(name).value_reference)
    }

    pub fn get_real_vr(&self, vr: u32) -> (fmi2Status, f64) {
        let mut v = f64::NAN;
        // SAFETY: c is live; one value reference, one writable value (nvr = 1).
        (unsafe { fmi2GetReal(self.c, &vr, 1, &mut v) }, v)
    }

    /// The value of a Real variable; fmi2GetReal must return fmi2OK.
    pub fn real(&self, name: &str) -> f64 {
        let (s, v) = self.get_real(name);
        assert_eq!(s, fmi2OK, "{}: fmi2GetReal({name}): {:?}", self.model.id, self.messages());
        v
    }

    pub fn set_int(&self, name: &str, v: i32) -> fmi2Status {
        self.set_int_vr(self.var(name).value_reference, v)
    }

    pub fn set_int_vr(&self, vr: u32, v: i32) -> fmi2Status {
        // SAFETY: c is live; one value reference and one value (nvr = 1).
        unsafe { fmi2SetInteger(self.c, &vr, 1, &v) }
    }

    pub fn get_int(&self, name: &str) -> (fmi2Status, i32) {
        self.get_int_vr(self.var(name).value_reference)
    }

    pub fn get_int_vr(&self, vr: u32) -> (fmi2Status, i32) {
        let mut v = i32::MIN;
        // SAFETY: c is live; one value reference, one writable value (nvr = 1).
        (unsafe { fmi2GetInteger(self.c, &vr, 1, &mut v) }, v)
    }

    pub fn set_bool_vr(&self, vr: u32, v: bool) -> fmi2Status {
        let b = if v { FMI2_TRUE } else { FMI2_FALSE };
        // SAFETY: c is live; one value reference and one value (nvr = 1).
        unsafe { fmi2SetBoolean(self.c, &vr, 1, &b) }
    }

    pub fn get_bool_vr(&self, vr: u32) -> (fmi2Status, fmi2Boolean) {
        let mut v = -1;
        // SAFETY: c is live; one value reference, one writable value (nvr = 1).
        (unsafe { fmi2GetBoolean(self.c, &vr, 1, &mut v) }, v)
    }

    pub fn set_string(&self, name: &str, v: &str) -> fmi2Status {
        self.set_string_vr(self.var(name).value_reference, v)
    }

    pub fn set_string_vr(&self, vr: u32, v: &str) -> fmi2Status {
        let s = CString::new(v).unwrap();
        let p = s.as_ptr();
        // SAFETY: c is live; one value reference and one NUL-terminated string, alive for the call.
        unsafe { fmi2SetString(self.c, &vr, 1, &p) }
    }

    pub fn get_string_vr(&self, vr: u32) -> (fmi2Status, Option<String>) {
        let mut p: fmi2String = std::ptr::null();
        // SAFETY: c is live; one value reference, one writable string pointer (nvr = 1).
        let s = unsafe { fmi2GetString(self.c, &vr, 1, &mut p) };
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

    // -------------------------------------------------------------------- stepping

    /// fmi2DoStep(t, h), noSetFMUStatePriorToCurrentPoint = true.
    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        // SAFETY: c is live (the invariant); no pointer argument.
        unsafe { fmi2DoStep(self.c, t, h, FMI2_TRUE) }
    }

    /// fmi2LastSuccessfulTime; fmi2GetRealStatus must return fmi2OK.
    pub fn time(&self) -> f64 {
        let mut t = f64::NAN;
        // SAFETY: c is live; `t` is one writable Real.
        let s = unsafe { fmi2GetRealStatus(self.c, FMI2_LAST_SUCCESSFUL_TIME, &mut t) };
        assert_eq!(s, fmi2OK, "{}: fmi2GetRealStatus: {:?}", self.model.id, self.messages());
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

    // -------------------------------------------------------------------- FMU states

    /// fmi2GetFMUstate into `*state` (NULL: a new state; else overwrites that one).
    pub fn get_fmu_state(&self, state: &mut fmi2FMUstate) -> fmi2Status {
        // SAFETY: c is live; `state` is one writable slot holding NULL or, by the caller's
        // use, a state this instance made.
        unsafe { fmi2GetFMUstate(self.c, state) }
    }

    /// fmi2SetFMUstate of a state this instance made (or NULL).
    pub fn set_fmu_state(&self, state: fmi2FMUstate) -> fmi2Status {
        // SAFETY: c is live; the FMU checks that `state` is one of its own before using it.
        unsafe { fmi2SetFMUstate(self.c, state) }
    }

    /// fmi2FreeFMUstate; `*state` is NULL afterwards.
    pub fn free_fmu_state(&self, state: &mut fmi2FMUstate) -> fmi2Status {
        // SAFETY: c is live; `state` is one writable slot; the FMU frees only its own states.
        unsafe { fmi2FreeFMUstate(self.c, state) }
    }

    /// The serialized bytes of the current state (every call must return fmi2OK).
    pub fn serialize(&self) -> Vec<u8> {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(self.get_fmu_state(&mut s), fmi2OK, "{}: fmi2GetFMUstate: {:?}", self.model.id, self.messages());
        let bytes = self.serialize_state(s);
        assert_eq!(self.free_fmu_state(&mut s), fmi2OK, "{}: fmi2FreeFMUstate", self.model.id);
        assert!(s.is_null(), "fmi2FreeFMUstate sets the state to NULL");
        bytes
    }

    /// The serialized bytes of an FMU state this instance holds (every call must return fmi2OK).
    pub fn serialize_state(&self, s: fmi2FMUstate) -> Vec<u8> {
        let mut n = 0usize;
        // SAFETY: c is live; `n` is one writable size; the FMU checks that `s` is its own.
        let st = unsafe { fmi2SerializedFMUstateSize(self.c, s, &mut n) };
        assert_eq!(st, fmi2OK, "{}: fmi2SerializedFMUstateSize: {:?}", self.model.id, self.messages());
        let mut bytes = vec![0u8; n];
        // SAFETY: c is live; `bytes` has the `n` writable bytes passed as its size.
        let st = unsafe { fmi2SerializeFMUstate(self.c, s, bytes.as_mut_ptr() as *mut fmi2Byte, n) };
        assert_eq!(st, fmi2OK, "{}: fmi2SerializeFMUstate: {:?}", self.model.id, self.messages());
        bytes
    }

    /// fmi2DeSerializeFMUstate into a new state, returned with the status (NULL on error).
    pub fn deserialize_state(&self, bytes: &[u8]) -> (fmi2Status, fmi2FMUstate) {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: c is live; `bytes` has the `bytes.len()` bytes passed as the size; `s` is
        // one writable slot holding NULL.
        let st = unsafe { fmi2DeSerializeFMUstate(self.c, bytes.as_ptr() as *const fmi2Byte, bytes.len(), &mut s) };
        (st, s)
    }

    /// fmi2DeSerializeFMUstate + fmi2SetFMUstate + fmi2FreeFMUstate: the status of the
    /// deserialization if it failed, else that of fmi2SetFMUstate.
    pub fn deserialize(&self, bytes: &[u8]) -> fmi2Status {
        let (st, mut s) = self.deserialize_state(bytes);
        if st != fmi2OK {
            return st;
        }
        let st = self.set_fmu_state(s);
        assert_eq!(self.free_fmu_state(&mut s), fmi2OK, "{}: fmi2FreeFMUstate", self.model.id);
        st
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        // SAFETY: c is live or NULL (the invariant: `free_instance` leaves NULL), freed once.
        unsafe { fmi2FreeInstance(self.c) };
    }
}

// ------------------------------------------------------------------------ helpers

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
