//! The misuse matrix: every exported function in every state of the FMI 2.0 Co-Simulation
//! state machine, every pointer argument NULL, unknown and mistyped value references,
//! nvr = 0, variability rules, time rules and fmi2Reset — for every model of the library.
//!
//! Truth: the FMI 2.0 standard, section 4.2.4 (the table of which function may be called
//! in which state, Co-Simulation) and section 2.1 (status codes, fmi2FreeFMUstate(NULL),
//! fmi2Reset), and docs/contract.md, section "Errors and logging" (an error names the variable
//! and the value and leaves the last good state intact). Tests that fmi_api.rs already makes for
//! DynamicStall alone are generalised here, not repeated.

mod host;

use dynamic_stall::fmi2::exports::*;
use dynamic_stall::fmi2::instance::MachineState::{self, *};
use dynamic_stall::fmi2::types::fmi2Status::*;
use dynamic_stall::fmi2::types::*;
use dynamic_stall::model::{Causality, VarType, Variable};
use host::*;

// ---------------------------------------------------------------------------------------
// The standard's table, written out here independently of the library's masks.

const ALL_STATES: [MachineState; 8] =
    [Instantiated, InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error, Fatal];

/// Every state but Fatal (StepInProgress never exists here: fmi2DoStep is synchronous).
const NOT_FATAL: &[MachineState] =
    &[Instantiated, InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error];
const GETTERS: &[MachineState] = &[InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error];
const SETTERS: &[MachineState] = &[Instantiated, InitializationMode, StepComplete];
const OUTPUT_DERIVATIVES: &[MachineState] = &[StepComplete, StepFailed, StepCanceled, Terminated, Error];
/// fmi2GetStatus & co.: stepComplete, stepInProgress, stepFailed, terminated (not stepCanceled).
const STATUS: &[MachineState] = &[StepComplete, StepFailed, Terminated];

/// What a matrix call gets: the instance, an FMU state it made, and that state's bytes.
struct Fixture<'a> {
    host: &'a Host,
    state: fmi2FMUstate,
    bytes: &'a [u8],
}

type Call = fn(&mut Fixture) -> fmi2Status;

/// (function, states the standard allows it in, a call with valid arguments).
///
/// Every raw call here gets the live component of `f.host` and arrays that are empty
/// (n = 0, NULL: never read) or locals of the stated length; `f.state` is NULL or an FMU
/// state this instance made (`in_state`).
fn table() -> Vec<(&'static str, &'static [MachineState], Call)> {
    vec![
        ("fmi2SetDebugLogging", NOT_FATAL, |f| f.host.set_debug_logging(true, &[])),
        ("fmi2SetupExperiment", &[Instantiated], |f| f.host.setup_experiment(None, 0.0, None)),
        ("fmi2EnterInitializationMode", &[Instantiated], |f| f.host.enter_initialization_mode()),
        ("fmi2ExitInitializationMode", &[InitializationMode], |f| f.host.exit_initialization_mode()),
        ("fmi2Terminate", &[StepComplete, StepFailed], |f| f.host.terminate()),
        ("fmi2Reset", NOT_FATAL, |f| f.host.reset()),
        // SAFETY: live component; n = 0: the NULL arrays are never read.
        ("fmi2GetReal", GETTERS, |f| unsafe { fmi2GetReal(f.host.c(), null(), 0, null_mut()) }),
        // SAFETY: live component; n = 0: the NULL arrays are never read.
        ("fmi2GetInteger", GETTERS, |f| unsafe { fmi2GetInteger(f.host.c(), null(), 0, null_mut()) }),
        // SAFETY: live component; n = 0: the NULL arrays are never read.
        ("fmi2GetBoolean", GETTERS, |f| unsafe { fmi2GetBoolean(f.host.c(), null(), 0, null_mut()) }),
        // SAFETY: live component; n = 0: the NULL arrays are never read.
        ("fmi2GetString", GETTERS, |f| unsafe { fmi2GetString(f.host.c(), null(), 0, null_mut()) }),
        // SAFETY: live component; n = 0: the NULL arrays are never read.
        ("fmi2SetReal", SETTERS, |f| unsafe { fmi2SetReal(f.host.c(), null(), 0, null()) }),
        // SAFETY: live component; n = 0: the NULL arrays are never read.
        ("fmi2SetInteger", SETTERS, |f| unsafe { fmi2SetInteger(f.host.c(), null(), 0, null()) }),
        // SAFETY: live component; n = 0: the NULL arrays are never read.
        ("fmi2SetBoolean", SETTERS, |f| unsafe { fmi2SetBoolean(f.host.c(), null(), 0, null()) }),
        // SAFETY: live component; n = 0: the NULL arrays are never read.
        ("fmi2SetString", SETTERS, |f| unsafe { fmi2SetString(f.host.c(), null(), 0, null()) }),
        ("fmi2GetFMUstate", NOT_FATAL, |f| {
            let mut s = null_mut();
            let st = f.host.get_fmu_state(&mut s);
            if !s.is_null() {
                f.host.free_fmu_state(&mut s);
            }
            st
        }),
        ("fmi2SetFMUstate", NOT_FATAL, |f| f.host.set_fmu_state(f.state)),
        ("fmi2FreeFMUstate", NOT_FATAL, |f| f.host.free_fmu_state(&mut f.state)),
        ("fmi2SerializedFMUstateSize", NOT_FATAL, |f| {
            let mut n = 0;
            // SAFETY: live component; `f.state` is this instance's; `n` is one writable size.
            unsafe { fmi2SerializedFMUstateSize(f.host.c(), f.state, &mut n) }
        }),
        ("fmi2SerializeFMUstate", NOT_FATAL, |f| {
            let mut buf = vec![0u8; f.bytes.len()];
            // SAFETY: live component; `f.state` is this instance's; `buf` has the buf.len() bytes passed.
            unsafe { fmi2SerializeFMUstate(f.host.c(), f.state, buf.as_mut_ptr() as *mut fmi2Byte, buf.len()) }
        }),
        ("fmi2DeSerializeFMUstate", NOT_FATAL, |f| {
            let (st, mut s) = f.host.deserialize_state(f.bytes);
            if !s.is_null() {
                f.host.free_fmu_state(&mut s);
            }
            st
        }),
        ("fmi2GetDirectionalDerivative", GETTERS, |f| {
            // SAFETY: live component; every array is empty (n = 0), never read.
            unsafe { fmi2GetDirectionalDerivative(f.host.c(), null(), 0, null(), 0, null(), null_mut()) }
        }),
        ("fmi2SetRealInputDerivatives", SETTERS, |f| {
            // SAFETY: live component; every array is empty (n = 0), never read.
            unsafe { fmi2SetRealInputDerivatives(f.host.c(), null(), 0, null(), null()) }
        }),
        ("fmi2GetRealOutputDerivatives", OUTPUT_DERIVATIVES, |f| {
            // SAFETY: live component; every array is empty (n = 0), never read.
            unsafe { fmi2GetRealOutputDerivatives(f.host.c(), null(), 0, null(), null_mut()) }
        }),
        ("fmi2DoStep", &[StepComplete], |f| {
            let t = if f.host.machine_state() == StepComplete { f.host.time() } else { 0.0 };
            f.host.step(t, H)
        }),
        ("fmi2CancelStep", &[], |f| f.host.cancel_step()),
        ("fmi2GetStatus", STATUS, |f| {
            let mut s = fmi2Fatal;
            // SAFETY: live component; `s` is one writable status.
            unsafe { fmi2GetStatus(f.host.c(), FMI2_DO_STEP_STATUS, &mut s) }
        }),
        ("fmi2GetRealStatus", STATUS, |f| {
            let mut x = 0.0;
            // SAFETY: live component; `x` is one writable Real.
            unsafe { fmi2GetRealStatus(f.host.c(), FMI2_LAST_SUCCESSFUL_TIME, &mut x) }
        }),
        ("fmi2GetIntegerStatus", STATUS, |f| {
            let mut x = 0;
            // SAFETY: live component; `x` is one writable Integer.
            unsafe { fmi2GetIntegerStatus(f.host.c(), FMI2_DO_STEP_STATUS, &mut x) }
        }),
        ("fmi2GetBooleanStatus", STATUS, |f| {
            let mut x = 0;
            // SAFETY: live component; `x` is one writable Boolean.
            unsafe { fmi2GetBooleanStatus(f.host.c(), FMI2_TERMINATED, &mut x) }
        }),
        ("fmi2GetStringStatus", STATUS, |f| {
            let mut x: fmi2String = null();
            // SAFETY: live component; `x` is one writable string pointer.
            unsafe { fmi2GetStringStatus(f.host.c(), FMI2_PENDING_STATUS, &mut x) }
        }),
    ]
}

/// A new instance in `state`, with an FMU state it made on the way. The states this FMU
/// never enters by itself are forced from StepComplete (see `Host::force_state`).
fn in_state(m: &ModelInfo, state: MachineState) -> (Host, fmi2FMUstate, Vec<u8>) {
    let host = Host::new(m);
    let natural = match state {
        Instantiated => Instantiated,
        InitializationMode => {
            host.ok(host.setup_experiment(None, 0.0, None), "setup");
            host.ok(host.enter_initialization_mode(), "enter");
            InitializationMode
        }
        _ => {
            host.init(0.0, None);
            host.run(2, H, 0);
            if state == Terminated {
                host.ok(host.terminate(), "terminate");
                Terminated
            } else {
                StepComplete
            }
        }
    };
    let mut s = null_mut();
    host.ok(host.get_fmu_state(&mut s), "fmi2GetFMUstate");
    let bytes = host.serialize_state(s);
    if state != natural {
        host.force_state(state);
    }
    assert_eq!(host.machine_state(), state);
    (host, s, bytes)
}

/// The serialized state, whatever the FMI state (Fatal forbids fmi2GetFMUstate).
fn snapshot(host: &Host) -> Vec<u8> {
    let state = host.machine_state();
    if state == Fatal {
        host.force_state(StepComplete);
    }
    let bytes = host.serialize();
    host.force_state(state);
    bytes
}

fn is_state_message(m: &host::Message, function: &str) -> bool {
    m.0 == fmi2Error && m.2.contains(function) && m.2.contains("illegal call sequence")
}

/// Every function in every state: forbidden → fmi2Error, a message naming the function,
/// nothing changed; allowed → no "illegal call sequence".
#[test]
fn every_function_in_every_state_follows_the_standards_table() {
    let mut forbidden_calls = 0;
    let mut allowed_calls = 0;
    for m in models() {
        for (function, allowed, call) in table() {
            for &state in &ALL_STATES {
                let (host, s, bytes) = in_state(&m, state);
                let before = snapshot(&host);
                host.clear();
                let mut fixture = Fixture { host: &host, state: s, bytes: &bytes };
                let status = call(&mut fixture);
                let msgs = host.messages();
                let what = format!("{}: {function} in {state:?}", m.id);
                if allowed.contains(&state) {
                    allowed_calls += 1;
                    assert!(!msgs.iter().any(|x| is_state_message(x, function)), "{what} is allowed, yet: {msgs:?}");
                } else {
                    forbidden_calls += 1;
                    assert_eq!(status, fmi2Error, "{what} is forbidden: {msgs:?}");
                    assert!(msgs.iter().any(|x| is_state_message(x, function)), "{what}: no message naming it: {msgs:?}");
                    assert_eq!(host.machine_state(), state, "{what} changed the state");
                    assert_eq!(snapshot(&host), before, "{what} changed the instance");
                }
                assert!(host.internal_errors().is_empty(), "{what}: {:?}", host.internal_errors());
            }
        }
    }
    println!("state matrix: {forbidden_calls} forbidden calls refused, {allowed_calls} allowed calls accepted");
    assert!(forbidden_calls > 100);
}

/// fmi2FreeInstance is allowed in every state, with FMU states still held; NULL is a no-op.
#[test]
fn free_instance_in_every_state_and_null() {
    // SAFETY: a NULL component is allowed by the contract; fmi2FreeInstance(NULL) does nothing.
    unsafe { fmi2FreeInstance(null_mut()) };
    for m in models() {
        for &state in &ALL_STATES {
            let (host, _s, _) = in_state(&m, state);
            let mut extra = null_mut();
            if state != Fatal {
                host.ok(host.get_fmu_state(&mut extra), "second state");
            }
            host.free_instance(); // fmi2FreeInstance now; Drop does not free it again
        }
    }
}

// ---------------------------------------------------------------------------------------
// NULL pointers.

/// Every function with a NULL component: fmi2Error (there is no logger to tell), no crash.
#[test]
fn null_component_everywhere() {
    let c = null_mut();
    let mut x = 0.0;
    let mut i = 0;
    let mut s = null_mut();
    let mut st = fmi2OK;
    let mut p: fmi2String = null();
    let vr = 1u32;
    // SAFETY: a NULL component is checked first and refused (the contract allows NULL); the
    // other pointers are NULL, empty (n = 0) or point to one local of the stated type.
    let statuses = unsafe { [
        fmi2SetDebugLogging(c, 1, 0, null()),
        fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
        fmi2EnterInitializationMode(c),
        fmi2ExitInitializationMode(c),
        fmi2Terminate(c),
        fmi2Reset(c),
        fmi2GetReal(c, &vr, 1, &mut x),
        fmi2GetInteger(c, &vr, 1, &mut i),
        fmi2GetBoolean(c, &vr, 1, &mut i),
        fmi2GetString(c, &vr, 1, &mut p),
        fmi2SetReal(c, &vr, 1, &x),
        fmi2SetInteger(c, &vr, 1, &i),
        fmi2SetBoolean(c, &vr, 1, &i),
        fmi2SetString(c, &vr, 1, &p),
        fmi2GetFMUstate(c, &mut s),
        fmi2SetFMUstate(c, s),
        fmi2FreeFMUstate(c, &mut s),
        fmi2SerializedFMUstateSize(c, s, &mut 0),
        fmi2SerializeFMUstate(c, s, null_mut(), 0),
        fmi2DeSerializeFMUstate(c, null(), 0, &mut s),
        fmi2GetDirectionalDerivative(c, null(), 0, null(), 0, null(), null_mut()),
        fmi2SetRealInputDerivatives(c, &vr, 1, &1, &x),
        fmi2GetRealOutputDerivatives(c, &vr, 1, &1, &mut x),
        fmi2DoStep(c, 0.0, H, 1),
        fmi2CancelStep(c),
        fmi2GetStatus(c, FMI2_DO_STEP_STATUS, &mut st),
        fmi2GetRealStatus(c, FMI2_LAST_SUCCESSFUL_TIME, &mut x),
        fmi2GetIntegerStatus(c, 0, &mut i),
        fmi2GetBooleanStatus(c, FMI2_TERMINATED, &mut i),
        fmi2GetStringStatus(c, FMI2_PENDING_STATUS, &mut p),
    ] };
    for (k, status) in statuses.iter().enumerate() {
        assert_eq!(*status, fmi2Error, "call #{k} with a NULL component");
    }
    // SAFETY: as above; fmi2FreeInstance(NULL) does nothing.
    unsafe { fmi2FreeInstance(c) };
}

/// fmi2Instantiate with each string argument NULL: NULL back, and a message where a logger is known.
#[test]
fn instantiate_with_null_arguments() {
    let m = &models()[0];
    let log = Box::new(host::Log::default());
    let cb = log.callbacks();
    let name = c("x");
    let guid = c(&m.guid);
    // The strings below are NULL or NUL-terminated (CStrings, a NUL-ended byte array) and
    // alive for the calls; `cb` and the log it records into outlive the one instance made.
    // SAFETY: see above.
    assert!(unsafe { fmi2Instantiate(null(), FMI2_CO_SIMULATION, guid.as_ptr(), null(), &cb, 0, 0) }.is_null());
    assert!(log.messages().iter().any(|x| x.2.contains("instanceName")));
    // SAFETY: see above.
    assert!(unsafe { fmi2Instantiate(name.as_ptr(), FMI2_CO_SIMULATION, null(), null(), &cb, 0, 0) }.is_null());
    assert!(log.messages().iter().any(|x| x.2.contains("fmuGUID")), "{:?}", log.messages);
    // Invalid UTF-8 in the GUID is refused, not trusted.
    let bad = [0xffu8, 0xfe, 0];
    // SAFETY: see above.
    let refused = unsafe { fmi2Instantiate(name.as_ptr(), FMI2_CO_SIMULATION, bad.as_ptr() as fmi2String, null(), &cb, 0, 0) };
    assert!(refused.is_null());
    // A resource location of NULL is legal (see tests/resources.rs for URIs).
    // SAFETY: see above.
    let c_ok = unsafe { fmi2Instantiate(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), null(), &cb, 0, 0) };
    assert!(!c_ok.is_null());
    // SAFETY: c_ok is the live component just made, freed once.
    unsafe { fmi2FreeInstance(c_ok) };
}

/// Each pointer argument NULL (with n > 0) in a state where the call is allowed:
/// fmi2Error and a message that names the argument; the instance unchanged.
#[test]
fn every_pointer_argument_null() {
    for m in models() {
        let host = Host::initialized(&m, 0.0, None);
        host.run(3, H, 0);
        let real = m.desc.variables.iter().find(|v| v.var_type == VarType::Real).unwrap().value_reference;
        let input = m
            .desc
            .variables
            .iter()
            .find(|v| v.var_type == VarType::Real && v.causality == Causality::Input)
            .map(|v| v.value_reference)
            .unwrap_or(real);
        let before = host.serialize();
        let mut own = null_mut();
        host.ok(host.get_fmu_state(&mut own), "own state");
        let bytes = host.serialize_state(own);
        let (mut x, mut i, mut p) = (0.0, 0, null::<std::os::raw::c_char>());
        let mut y = 0.0;
        let one = 1;
        let cat = c("logAll");
        let cats_with_null = [cat.as_ptr(), null()];
        let strings_with_null: [fmi2String; 1] = [null()];
        let c_ = host.c();
        // SAFETY: c_ is live; each call has one NULL pointer with n > 0 (checked and refused by
        // the FMU: what is tested), and its other pointers point to locals of the stated
        // length (n = 1 or 2) or are NULL; `own` is a state this instance made.
        let cases: Vec<(&str, &str, fmi2Status)> = unsafe { vec![
            ("fmi2SetDebugLogging", "categories", fmi2SetDebugLogging(c_, 1, 1, null())),
            ("fmi2SetDebugLogging", "category", fmi2SetDebugLogging(c_, 1, 2, cats_with_null.as_ptr())),
            ("fmi2GetReal", "vr", fmi2GetReal(c_, null(), 1, &mut x)),
            ("fmi2GetReal", "value", fmi2GetReal(c_, &real, 1, null_mut())),
            ("fmi2GetInteger", "vr", fmi2GetInteger(c_, null(), 1, &mut i)),
            ("fmi2GetInteger", "value", fmi2GetInteger(c_, &real, 1, null_mut())),
            ("fmi2GetBoolean", "vr", fmi2GetBoolean(c_, null(), 1, &mut i)),
            ("fmi2GetBoolean", "value", fmi2GetBoolean(c_, &real, 1, null_mut())),
            ("fmi2GetString", "vr", fmi2GetString(c_, null(), 1, &mut p)),
            ("fmi2GetString", "value", fmi2GetString(c_, &real, 1, null_mut())),
            ("fmi2SetReal", "vr", fmi2SetReal(c_, null(), 1, &x)),
            ("fmi2SetReal", "value", fmi2SetReal(c_, &input, 1, null())),
            ("fmi2SetInteger", "vr", fmi2SetInteger(c_, null(), 1, &i)),
            ("fmi2SetInteger", "value", fmi2SetInteger(c_, &real, 1, null())),
            ("fmi2SetBoolean", "vr", fmi2SetBoolean(c_, null(), 1, &i)),
            ("fmi2SetBoolean", "value", fmi2SetBoolean(c_, &real, 1, null())),
            ("fmi2SetString", "vr", fmi2SetString(c_, null(), 1, &p)),
            ("fmi2SetString", "value", fmi2SetString(c_, &real, 1, null())),
            ("fmi2SetString", "String value", fmi2SetString(c_, &real, 1, strings_with_null.as_ptr())),
            ("fmi2GetFMUstate", "FMUstate", fmi2GetFMUstate(c_, null_mut())),
            ("fmi2SetFMUstate", "FMUstate", fmi2SetFMUstate(c_, null_mut())),
            ("fmi2SerializedFMUstateSize", "FMUstate", fmi2SerializedFMUstateSize(c_, null_mut(), &mut 0)),
            ("fmi2SerializedFMUstateSize", "size", fmi2SerializedFMUstateSize(c_, own, null_mut())),
            ("fmi2SerializeFMUstate", "FMUstate", fmi2SerializeFMUstate(c_, null_mut(), null_mut(), 0)),
            ("fmi2SerializeFMUstate", "serializedState", fmi2SerializeFMUstate(c_, own, null_mut(), bytes.len())),
            ("fmi2DeSerializeFMUstate", "serializedState", fmi2DeSerializeFMUstate(c_, null(), bytes.len(), &mut null_mut())),
            (
                "fmi2DeSerializeFMUstate",
                "FMUstate",
                fmi2DeSerializeFMUstate(c_, bytes.as_ptr() as *const fmi2Byte, bytes.len(), null_mut()),
            ),
            ("fmi2DeSerializeFMUstate", "too short", fmi2DeSerializeFMUstate(c_, null(), 0, &mut null_mut())),
            ("fmi2SetRealInputDerivatives", "vr", fmi2SetRealInputDerivatives(c_, null(), 1, &one, &x)),
            ("fmi2SetRealInputDerivatives", "order", fmi2SetRealInputDerivatives(c_, &input, 1, null(), &x)),
            ("fmi2SetRealInputDerivatives", "value", fmi2SetRealInputDerivatives(c_, &input, 1, &one, null())),
            ("fmi2GetStatus", "value", fmi2GetStatus(c_, FMI2_DO_STEP_STATUS, null_mut())),
            ("fmi2GetRealStatus", "value", fmi2GetRealStatus(c_, FMI2_LAST_SUCCESSFUL_TIME, null_mut())),
            ("fmi2GetBooleanStatus", "value", fmi2GetBooleanStatus(c_, FMI2_TERMINATED, null_mut())),
            ("fmi2GetIntegerStatus", "Integer status", fmi2GetIntegerStatus(c_, 0, null_mut())),
            ("fmi2GetStringStatus", "fmi2PendingStatus", fmi2GetStringStatus(c_, FMI2_PENDING_STATUS, null_mut())),
            ("fmi2GetDirectionalDerivative", "vUnknown_ref", fmi2GetDirectionalDerivative(c_, null(), 1, &input, 1, &x, &mut y)),
            ("fmi2GetDirectionalDerivative", "vKnown_ref", fmi2GetDirectionalDerivative(c_, &input, 1, null(), 1, &x, &mut y)),
            ("fmi2GetDirectionalDerivative", "dvKnown", fmi2GetDirectionalDerivative(c_, &input, 1, &input, 1, null(), &mut y)),
            ("fmi2GetDirectionalDerivative", "dvUnknown", fmi2GetDirectionalDerivative(c_, &input, 1, &input, 1, &x, null_mut())),
            ("fmi2GetRealOutputDerivatives", "output derivatives", fmi2GetRealOutputDerivatives(c_, null(), 1, null(), null_mut())),
        ] };
        let msgs = host.messages();
        for (function, argument, status) in &cases {
            assert_eq!(*status, fmi2Error, "{}: {function} with {argument} NULL", m.id);
            assert!(
                msgs.iter().any(|x| x.0 == fmi2Error && x.2.contains(function) && x.2.contains(argument)),
                "{}: {function}: no message naming {argument}: {msgs:?}",
                m.id
            );
        }
        // fmi2FreeFMUstate(NULL) and of *NULL are ignored, as the standard says.
        // SAFETY: host.c() is live; a NULL slot is allowed (ignored).
        assert_eq!(unsafe { fmi2FreeFMUstate(host.c(), null_mut()) }, fmi2OK);
        assert_eq!(host.free_fmu_state(&mut null_mut()), fmi2OK);
        host.ok(host.free_fmu_state(&mut own), "free own");
        assert_eq!(host.serialize(), before, "{}: NULL arguments changed the instance", m.id);
        assert!(host.internal_errors().is_empty());
        host.run(2, H, 0);
        println!("{}: {} NULL-pointer calls refused", m.id, cases.len());
    }
}

// ---------------------------------------------------------------------------------------
// Value references.

fn all_vrs(m: &ModelInfo) -> Vec<u32> {
    m.desc.variables.iter().map(|v| v.value_reference).collect()
}

/// A value reference no variable has, for every accessor, Get and Set: error naming it.
#[test]
fn unknown_value_references_for_every_accessor() {
    for m in models() {
        let host = Host::initialized(&m, 0.0, None);
        let before = host.serialize();
        let unknown = [all_vrs(&m).into_iter().max().unwrap() + 1000, u32::MAX];
        for vr in unknown {
            let (x, i, b, p) = (1.0, 1, FMI2_TRUE, c("x"));
            // The raw calls below pass host.c(), live, with one value reference and one value
            // each (nvr = 1; the string is a NUL-terminated CString alive for the call).
            let calls: [(&str, &dyn Fn() -> fmi2Status); 9] = [
                ("fmi2GetReal", &|| host.get_real_vr(vr).0),
                ("fmi2GetInteger", &|| host.get_int_vr(vr).0),
                ("fmi2GetBoolean", &|| host.get_bool_vr(vr).0),
                ("fmi2GetString", &|| host.get_string_vr(vr).0),
                // SAFETY: live component; one value reference, one value (nvr = 1).
                ("fmi2SetReal", &|| unsafe { fmi2SetReal(host.c(), &vr, 1, &x) }),
                // SAFETY: live component; one value reference, one value (nvr = 1).
                ("fmi2SetInteger", &|| unsafe { fmi2SetInteger(host.c(), &vr, 1, &i) }),
                // SAFETY: live component; one value reference, one value (nvr = 1).
                ("fmi2SetBoolean", &|| unsafe { fmi2SetBoolean(host.c(), &vr, 1, &b) }),
                // SAFETY: live component; one value reference, one value (nvr = 1).
                ("fmi2SetString", &|| unsafe { fmi2SetString(host.c(), &vr, 1, &p.as_ptr()) }),
                // SAFETY: live component; one value reference, one value (nvr = 1).
                ("fmi2SetRealInputDerivatives", &|| unsafe { fmi2SetRealInputDerivatives(host.c(), &vr, 1, &1, &x) }),
            ];
            for (function, call) in calls {
                host.clear();
                assert_eq!(call(), fmi2Error, "{}: {function}(vr = {vr})", m.id);
                let e = host.last_error().unwrap();
                assert!(e.contains(function) && e.contains(&vr.to_string()), "{}: {e}", m.id);
            }
        }
        // A known reference after an unknown one: the whole call fails, nothing is set.
        let input = m.desc.variables.iter().find(|v| v.causality == Causality::Input && v.var_type == VarType::Real);
        if let Some(v) = input {
            let vrs = [v.value_reference, unknown[0]];
            let old = host.get_real_vr(v.value_reference).1;
            // SAFETY: host.c() is live; two value references and two values (nvr = 2).
            assert_eq!(unsafe { fmi2SetReal(host.c(), vrs.as_ptr(), 2, [old + 0.01, 1.0].as_ptr()) }, fmi2Error);
            assert_eq!(host.get_real_vr(v.value_reference).1.to_bits(), old.to_bits(), "{}: partially set", m.id);
        }
        assert_eq!(host.serialize(), before);
    }
}

/// Every variable through every accessor of another type (fmi2GetInteger on a Real, …):
/// fmi2Error with a message that names the variable.
#[test]
fn every_variable_through_every_wrong_accessor() {
    for m in models() {
        let mut refused = 0;
        let host = Host::initialized(&m, 0.0, None);
        host.run(2, H, 0);
        let before = host.serialize();
        for v in m.desc.variables {
            let vr = v.value_reference;
            let accessor_ok = |t: VarType| match v.var_type {
                VarType::Enumeration => t == VarType::Integer,
                own => own == t,
            };
            let (x, i, b, p) = (0.0, 1, FMI2_FALSE, c(""));
            // The raw calls below pass host.c(), live, with one value reference and one value
            // each (nvr = 1; the string is a NUL-terminated CString alive for the call).
            let calls: [(VarType, &str, &dyn Fn() -> fmi2Status); 8] = [
                (VarType::Real, "fmi2GetReal", &|| host.get_real_vr(vr).0),
                (VarType::Integer, "fmi2GetInteger", &|| host.get_int_vr(vr).0),
                (VarType::Boolean, "fmi2GetBoolean", &|| host.get_bool_vr(vr).0),
                (VarType::String, "fmi2GetString", &|| host.get_string_vr(vr).0),
                // SAFETY: live component; one value reference, one value (nvr = 1).
                (VarType::Real, "fmi2SetReal", &|| unsafe { fmi2SetReal(host.c(), &vr, 1, &x) }),
                // SAFETY: live component; one value reference, one value (nvr = 1).
                (VarType::Integer, "fmi2SetInteger", &|| unsafe { fmi2SetInteger(host.c(), &vr, 1, &i) }),
                // SAFETY: live component; one value reference, one value (nvr = 1).
                (VarType::Boolean, "fmi2SetBoolean", &|| unsafe { fmi2SetBoolean(host.c(), &vr, 1, &b) }),
                // SAFETY: live component; one value reference, one value (nvr = 1).
                (VarType::String, "fmi2SetString", &|| unsafe { fmi2SetString(host.c(), &vr, 1, &p.as_ptr()) }),
            ];
            for (t, function, call) in calls {
                if accessor_ok(t) {
                    continue;
                }
                refused += 1;
                host.clear();
                assert_eq!(call(), fmi2Error, "{}: {function} on {} ({:?})", m.id, v.name, v.var_type);
                let e = host.last_error().unwrap();
                assert!(e.contains(function) && e.contains(v.name), "{}: {function} on {}: {e}", m.id, v.name);
            }
        }
        assert_eq!(host.serialize(), before, "{}: a refused access changed the instance", m.id);
        println!("{}: {refused} mistyped accesses refused", m.id);
    }
}

/// nvr = 0 (with NULL arrays) is a successful no-op for every array function, in every
/// state where the function is allowed.
#[test]
fn nvr_zero_is_a_no_op() {
    for m in models() {
        for state in [InitializationMode, StepComplete] {
            let (host, mut s, _) = in_state(&m, state);
            host.ok(host.free_fmu_state(&mut s), "free");
            let before = host.serialize();
            host.clear();
            // SAFETY: host.c() is live; every array is empty (n = 0), so NULL is never read.
            let statuses = unsafe { [
                fmi2GetReal(host.c(), null(), 0, null_mut()),
                fmi2GetInteger(host.c(), null(), 0, null_mut()),
                fmi2GetBoolean(host.c(), null(), 0, null_mut()),
                fmi2GetString(host.c(), null(), 0, null_mut()),
                fmi2SetReal(host.c(), null(), 0, null()),
                fmi2SetInteger(host.c(), null(), 0, null()),
                fmi2SetBoolean(host.c(), null(), 0, null()),
                fmi2SetString(host.c(), null(), 0, null()),
                fmi2SetRealInputDerivatives(host.c(), null(), 0, null(), null()),
                fmi2SetDebugLogging(host.c(), FMI2_FALSE, 0, null()),
            ] };
            for (k, st) in statuses.iter().enumerate() {
                assert_eq!(*st, fmi2OK, "{}: array call #{k} with nvr = 0 in {state:?}: {:?}", m.id, host.messages());
            }
            // fmi2SetDebugLogging(fmi2False, 0, NULL) switched every category off: on again.
            host.ok(host.set_debug_logging(true, &[]), "logging on");
            assert_eq!(host.serialize(), before, "{}: nvr = 0 changed the instance", m.id);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Variability and causality.

/// Every fixed parameter: settable in Instantiated and InitializationMode, refused after
/// initialization with a message naming it, and its value kept. Tunable parameters and
/// inputs stay settable in StepComplete; outputs and locals never are; nothing after
/// fmi2Terminate.
#[test]
fn which_variable_may_be_set_when() {
    for m in models() {
        let host = Host::new(&m);
        let fixed: Vec<&Variable> = vars(m.desc, is_fixed_parameter).collect();
        let tunable: Vec<&Variable> = vars(m.desc, is_tunable_parameter).collect();
        let inputs: Vec<&Variable> = vars(m.desc, |v| v.causality == Causality::Input).collect();
        let computed: Vec<&Variable> =
            vars(m.desc, |v| matches!(v.causality, Causality::Output | Causality::Local)).collect();
        assert!(!fixed.is_empty(), "{} has no fixed parameter to check", m.id);
        let set_all = |vs: &[&Variable], expect: fmi2Status, when: &str| {
            for v in vs {
                host.clear();
                let st = host.set_to_current(v);
                assert_eq!(st, expect, "{}: set {} ({:?} {:?}) {when}: {:?}", m.id, v.name, v.variability, v.causality, host.messages());
                if expect == fmi2Error {
                    let e = host.last_error().unwrap();
                    assert!(e.contains(v.name) || e.contains("illegal call sequence"), "{}: {e}", m.id);
                }
            }
        };
        set_all(&fixed, fmi2OK, "in Instantiated");
        set_all(&tunable, fmi2OK, "in Instantiated");
        set_all(&inputs, fmi2OK, "in Instantiated");
        host.ok(host.setup_experiment(None, 0.0, None), "setup");
        host.ok(host.enter_initialization_mode(), "enter");
        set_all(&fixed, fmi2OK, "in InitializationMode");
        set_all(&tunable, fmi2OK, "in InitializationMode");
        host.ok(host.exit_initialization_mode(), "exit");
        host.run(2, H, 0);
        let before = host.serialize();
        set_all(&fixed, fmi2Error, "after initialization");
        set_all(&computed, fmi2Error, "ever (computed)");
        assert_eq!(host.serialize(), before, "{}: refused sets changed the instance", m.id);
        set_all(&tunable, fmi2OK, "between steps");
        set_all(&inputs, fmi2OK, "between steps");
        host.ok(host.terminate(), "terminate");
        set_all(&tunable, fmi2Error, "after fmi2Terminate");
        set_all(&inputs, fmi2Error, "after fmi2Terminate");
        // Values stay readable after termination.
        host.observe();
    }
}

/// Truth of "takes effect": a tunable parameter changed at a communication point changes
/// what the FMU computes afterwards (outputs and locals), compared with the same instance
/// restored and left unchanged; and it reads back its new value at once. A parameter only
/// has to take effect in one configuration where the model uses it (DynamicStall's
/// `mach_number` needs mach_from_velocity = false, `lift_d1` the Petot model, Eq. 2).
#[test]
fn every_tunable_parameter_changed_between_steps_takes_effect() {
    for m in models() {
        type Configure = Box<dyn Fn(&Host)>;
        let configurations: Vec<(&str, Configure)> = match m.id {
            "DynamicStall" => vec![
                ("default", Box::new(|_: &Host| {})),
                (
                    "petot, fixed Mach number",
                    Box::new(|h: &Host| {
                        h.ok(h.set_int_vr(h.var("model").value_reference, 2), "model = petot");
                        h.ok(h.set_bool_vr(h.var("mach_from_velocity").value_reference, false), "mach_from_velocity");
                    }),
                ),
            ],
            _ => vec![("default", Box::new(|_: &Host| {}))],
        };
        let tunables: Vec<&Variable> = vars(m.desc, |v| is_tunable_parameter(v) && v.var_type == VarType::Real).collect();
        let mut took_effect = std::collections::BTreeSet::new();
        for (name, configure) in &configurations {
            let host = Host::new(&m);
            configure(&host);
            host.init(0.0, None);
            host.run(100, H, 0);
            let at_change = host.serialize();
            let reference = host.run_computed(150, H, 0);
            for p in &tunables {
                assert_eq!(host.deserialize(&at_change), fmi2OK);
                let old = host.real(p.name);
                let mut new = None;
                for candidate in [old * 1.25, old * 0.8, old + 0.05, old - 0.05].into_iter().filter(|&x| x != old) {
                    if host.set_real(p.name, candidate) == fmi2OK {
                        new = Some(candidate);
                        break;
                    }
                }
                let new = new.unwrap_or_else(|| {
                    panic!("{} ({name}): no nearby value of {} = {old} accepted: {:?}", m.id, p.name, host.messages())
                });
                assert_eq!(host.real(p.name), new, "{}: {} reads back its new value", m.id, p.name);
                if host.run_computed(150, H, 0) != reference {
                    took_effect.insert(p.name);
                }
            }
        }
        let without: Vec<_> = tunables.iter().map(|p| p.name).filter(|n| !took_effect.contains(n)).collect();
        assert!(without.is_empty(), "{}: tunable parameters changed between steps had no effect: {without:?}", m.id);
        println!("{}: {} tunable parameters take effect between steps", m.id, took_effect.len());
    }
}

/// Non-finite values for every Real that may be set: fmi2Error naming variable and value,
/// nothing changed. 1e308 is finite: either refused, or accepted and never turned into a
/// non-finite output with an OK status.
#[test]
fn non_finite_and_extreme_values_for_every_settable_real() {
    for m in models() {
        let host = Host::initialized(&m, 0.0, None);
        host.run(5, H, 0);
        let before = host.serialize();
        let settable: Vec<&Variable> =
            vars(m.desc, |v| v.var_type == VarType::Real && (v.causality == Causality::Input || is_tunable_parameter(v))).collect();
        for v in &settable {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                assert_eq!(host.set_real_vr(v.value_reference, bad), fmi2Error, "{}: {} = {bad}", m.id, v.name);
                let e = host.last_error().unwrap();
                assert!(e.contains(v.name) && e.contains(&bad.to_string()), "{}: {e}", m.id);
            }
        }
        assert_eq!(host.serialize(), before);
        for v in &settable {
            for extreme in [1e308, -1e308, f64::MIN_POSITIVE, 0.0, -1.0] {
                assert_eq!(host.deserialize(&before), fmi2OK);
                if host.set_real_vr(v.value_reference, extreme) != fmi2OK {
                    assert_eq!(host.serialize(), before, "{}: refused {} = {extreme} changed the instance", m.id, v.name);
                    continue;
                }
                let t = host.time();
                let stepped = host.step(t, H);
                assert!(matches!(stepped, fmi2OK | fmi2Warning | fmi2Error), "{}: {stepped:?}", m.id);
                for out in m.desc.variables.iter().filter(|o| o.var_type == VarType::Real) {
                    let (s, x) = host.get_real_vr(out.value_reference);
                    assert!(
                        s == fmi2Error || x.is_finite(),
                        "{}: {} = {extreme} then {} = {x} with {s:?}",
                        m.id,
                        v.name,
                        out.name
                    );
                }
                assert!(host.internal_errors().is_empty(), "{}: {:?}", m.id, host.internal_errors());
            }
        }
    }
}

/// fmi2SetRealInputDerivatives: only inputs, orders 1..=2 (maxOutputDerivativeOrder aside),
/// finite values; each refusal names the variable.
#[test]
fn input_derivatives_are_checked() {
    for m in models() {
        let host = Host::initialized(&m, 0.0, None);
        let Some(input) = vars(m.desc, |v| v.causality == Causality::Input && v.var_type == VarType::Real).next() else {
            continue;
        };
        let output = vars(m.desc, |v| v.causality == Causality::Output && v.var_type == VarType::Real).next().unwrap();
        let before = host.serialize();
        for (vr, order, value) in [
            (input.value_reference, 0, 1.0),
            (input.value_reference, 3, 1.0),
            (input.value_reference, -1, 1.0),
            (input.value_reference, 1, f64::NAN),
            (input.value_reference, 2, f64::INFINITY),
            (output.value_reference, 1, 1.0),
        ] {
            // SAFETY: host.c() is live; one value reference, one order, one value (nvr = 1).
            let st = unsafe { fmi2SetRealInputDerivatives(host.c(), &vr, 1, &order, &value) };
            assert_eq!(st, fmi2Error, "{}: {vr} {order} {value}", m.id);
            assert!(host.last_error().unwrap().contains("fmi2SetRealInputDerivatives"));
        }
        assert_eq!(host.serialize(), before);
    }
}

// ---------------------------------------------------------------------------------------
// Time.

/// A currentCommunicationPoint that is not the instance's time is refused, whichever way it
/// is off; the instance keeps its state and continues from the right time.
#[test]
fn communication_point_mismatch() {
    for m in models() {
        for start in [0.0, 12.5, 1.0e6] {
            let host = Host::initialized(&m, start, None);
            host.run(10, H, 0);
            let t = host.time();
            let before = host.serialize();
            for wrong in [t + H, t - H, t + 1e-6 * t.abs().max(1.0), t - 1e-6 * t.abs().max(1.0), start, 0.0, -t - 1.0, 1e300, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                if wrong == t {
                    continue;
                }
                assert_eq!(host.step(wrong, H), fmi2Error, "{}: step from {wrong} at t = {t}", m.id);
                assert!(host.last_error().unwrap().contains("currentCommunicationPoint"), "{}: {:?}", m.id, host.last_error());
                assert_eq!(host.serialize(), before, "{}: a refused step changed the instance", m.id);
                assert_eq!(host.time(), t);
            }
            host.run(2, H, 0);
        }
    }
}

/// The stopTime of fmi2SetupExperiment is a hard end: reaching it is fine, a step past it is
/// refused with a message and no change. Inconsistent experiments are refused.
#[test]
fn stepping_past_stop_time() {
    for m in models() {
        let stop = 20.0 * H;
        let host = Host::initialized(&m, 0.0, Some(stop));
        host.run(19, H, 0);
        let t = host.time();
        let before = host.serialize();
        for h in [2.0 * H, 1.0, 1e300] {
            assert_eq!(host.step(t, h), fmi2Error, "{}: {t} + {h} past {stop}", m.id);
            assert!(host.last_error().unwrap().contains("stopTime"), "{}: {:?}", m.id, host.last_error());
            assert_eq!(host.serialize(), before);
        }
        host.drive(t, 0);
        host.ok(host.step(t, stop - t), "the last step, to stopTime exactly");
        assert_eq!(host.step(stop, H), fmi2Error);
        assert_eq!(host.step(stop, 1e-3 * H), fmi2Error, "{}: any step past stopTime", m.id);
        host.ok(host.terminate(), "terminate at stopTime");

        // stopTime == startTime: initialized, but no step possible.
        let host = Host::initialized(&m, 1.0, Some(1.0));
        assert_eq!(host.step(1.0, H), fmi2Error);

        // Inconsistent experiments.
        for (start, stop) in [(1.0, 0.5), (0.0, f64::NAN), (f64::NAN, 1.0), (f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, 0.0)] {
            let host = Host::new(&m);
            assert_eq!(host.setup_experiment(None, start, Some(stop)), fmi2Error, "{}: {start}..{stop}", m.id);
            assert!(host.last_error().unwrap().contains("fmi2SetupExperiment"));
            // Still Instantiated: a consistent experiment follows.
            assert_eq!(host.machine_state(), Instantiated);
            host.init(0.0, Some(1.0));
        }
    }
}

// ---------------------------------------------------------------------------------------
// fmi2Reset.

/// fmi2Reset from every state it is allowed in, after parameters and inputs were changed,
/// FMU states taken and logging switched: the instance then equals a fresh one — its
/// serialized state, and a full new run bit-for-bit. FMU states taken before the reset
/// remain usable.
#[test]
fn reset_then_a_full_run_equals_a_fresh_instance() {
    for m in models() {
        let fresh = Host::new(&m);
        let fresh_bytes = fresh.serialize();
        fresh.init(0.0, Some(1.0));
        let fresh_run = fresh.run(120, H, 0);
        for state in [Instantiated, InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error] {
            let (host, mut s, s_bytes) = in_state(&m, state);
            // Disturb everything that may be disturbed in this state.
            if SETTERS.contains(&state) {
                for v in vars(m.desc, |v| v.var_type == VarType::Real && (is_tunable_parameter(v) || v.causality == Causality::Input)) {
                    let (_, x) = host.get_real_vr(v.value_reference);
                    let x = if x.is_finite() { x } else { start_real(v) };
                    let _ = host.set_real_vr(v.value_reference, x * 1.01 + 0.001);
                }
            }
            host.ok(host.set_debug_logging(true, &[]), "logging");
            host.ok(host.reset(), &format!("fmi2Reset in {state:?}"));
            assert_eq!(host.machine_state(), Instantiated);
            assert_eq!(host.serialize(), fresh_bytes, "{}: reset from {state:?} differs from a fresh instance", m.id);
            host.init(0.0, Some(1.0));
            assert!(host.run(120, H, 0) == fresh_run, "{}: run after reset from {state:?} differs from a fresh run", m.id);
            // The FMU state from before the reset still restores what it held.
            host.ok(host.set_fmu_state(s), "restore a pre-reset state");
            assert_eq!(host.serialize(), s_bytes, "{}: pre-reset state from {state:?}", m.id);
            host.ok(host.free_fmu_state(&mut s), "free");
        }
    }
}

/// fmi2GetString hands out a string that stays valid until the next call; String
/// parameters round-trip, NUL-free, with any UTF-8.
#[test]
fn string_variables_round_trip() {
    for m in models() {
        for v in vars(m.desc, |v| v.var_type == VarType::String && v.causality == Causality::Parameter) {
            let host = Host::new(&m);
            for text in ["", "a path/with spaces/naca0012.csv", "ünïcödé %s %n %%", &"x".repeat(10_000)] {
                let st = host.set_string_vr(v.value_reference, text);
                if st != fmi2OK {
                    assert!(host.last_error().unwrap().contains(v.name));
                    continue;
                }
                host.ok(host.setup_experiment(None, 0.0, None), "setup");
                host.ok(host.enter_initialization_mode(), "enter");
                let (s, back) = host.get_string_vr(v.value_reference);
                assert_eq!(s, fmi2OK);
                assert_eq!(back.as_deref(), Some(text));
                host.ok(host.reset(), "reset");
            }
        }
    }
}

/// A serialized state whose envelope is intact (tag, model, length, checksum recomputed)
/// but whose content is impossible — a NaN or an infinity where a parameter or input
/// was — is refused as corrupt, and the instance keeps its state. Truth: docs/contract.md,
/// section "FMU state" (fmi2SetFMUstate checks the content, every Real parameter and input
/// finite; a state that fails is refused with fmi2Error and the instance is unchanged) and
/// FMI 2.0 §2.1.8 (a deserialized state must be one the FMU can continue from).
#[test]
fn crafted_state_with_non_finite_content_is_refused() {
    use dynamic_stall::state_codec::checksum;
    const HEADER: usize = 8 + 4 + 8 + 8;
    for m in models() {
        let host = Host::initialized(&m, 0.0, None);
        host.run(20, H, 0);
        let good = host.serialize();
        let mut accepted = Vec::new();
        let mut tried = 0;
        for v in vars(m.desc, |v| v.var_type == VarType::Real && (v.causality == Causality::Input || is_tunable_parameter(v))) {
            let x = host.real(v.name);
            let pattern = x.to_bits().to_le_bytes();
            let body = &good[HEADER..good.len() - 8];
            let hits: Vec<usize> = (0..body.len().saturating_sub(7)).filter(|&i| body[i..i + 8] == pattern).collect();
            if hits.len() != 1 || x == 0.0 {
                continue; // not identifiable in the bytes
            }
            for bad in [f64::NAN, f64::INFINITY] {
                tried += 1;
                let mut crafted = good.clone();
                let at = HEADER + hits[0];
                crafted[at..at + 8].copy_from_slice(&bad.to_bits().to_le_bytes());
                let n = crafted.len();
                let sum = checksum(&crafted[..n - 8]);
                crafted[n - 8..].copy_from_slice(&sum.to_le_bytes());
                let status = host.deserialize(&crafted);
                if status != fmi2Error {
                    accepted.push(format!("{} = {bad}", v.name));
                    // Whatever it accepted must not surface as a silent non-finite output.
                    for out in vars(m.desc, |o| o.var_type == VarType::Real) {
                        let (s, y) = host.get_real_vr(out.value_reference);
                        assert!(s == fmi2Error || y.is_finite(), "{}: crafted {} = {bad}: {} = {y} with {s:?}", m.id, v.name, out.name);
                    }
                    assert_eq!(host.deserialize(&good), fmi2OK);
                }
                assert_eq!(host.serialize(), good, "{}: a refused state changed the instance", m.id);
            }
        }
        // The layer's own fields: the time (NaN) and the machine state (Error, Fatal).
        let time_at = HEADER + 4 + 8 + 1 + 8;
        let mut edits: Vec<(usize, Vec<u8>, &str)> = vec![(time_at, f64::NAN.to_bits().to_le_bytes().to_vec(), "time = NaN")];
        for code in [Error as u32, Fatal as u32, 0, 1 << 12] {
            edits.push((HEADER, code.to_le_bytes().to_vec(), "machine state"));
        }
        for (at, bytes, what) in edits {
            tried += 1;
            let mut crafted = good.clone();
            crafted[at..at + bytes.len()].copy_from_slice(&bytes);
            let n = crafted.len();
            let sum = checksum(&crafted[..n - 8]);
            crafted[n - 8..].copy_from_slice(&sum.to_le_bytes());
            if host.deserialize(&crafted) != fmi2Error {
                accepted.push(what.to_string());
                assert_eq!(host.deserialize(&good), fmi2OK);
            }
            assert_eq!(host.serialize(), good, "{}: a refused state changed the instance", m.id);
        }
        assert!(tried > 0, "{}: no value found in the serialized state", m.id);
        assert!(accepted.is_empty(), "{}: serialized states with impossible content were accepted: {accepted:?}", m.id);
    }
}

/// The two inquiry functions take no instance: callable at any time, before any instance
/// and while instances in every state exist; they return the header's constants.
#[test]
fn inquiry_functions_any_time() {
    let check = || {
        // SAFETY: both return pointers to static NUL-terminated strings.
        let platform = unsafe { std::ffi::CStr::from_ptr(fmi2GetTypesPlatform()) };
        // SAFETY: as above.
        let version = unsafe { std::ffi::CStr::from_ptr(fmi2GetVersion()) };
        assert_eq!(platform.to_str().unwrap(), "default");
        assert_eq!(version.to_str().unwrap(), "2.0");
    };
    check();
    for m in models() {
        let held: Vec<_> = ALL_STATES.iter().map(|&s| in_state(&m, s)).collect();
        check();
        drop(held);
    }
}

/// fmi2SetDebugLogging(fmi2True, ["logAll"]): logAll is the standard's category for "all
/// messages" (FMI 2.0 §2.4.5, LogCategories), so errors are still reported; switching
/// only logStatusError on reports errors but not the logAll call trace.
#[test]
fn log_all_means_all_messages() {
    for m in models() {
        let host = Host::initialized(&m, 0.0, None);
        for (category, expect_trace) in [("logAll", true), ("logStatusError", false)] {
            host.ok(host.set_debug_logging(true, &[category]), category);
            host.clear();
            assert_eq!(host.step(host.time() + 1.0, H), fmi2Error);
            assert!(host.last_error().is_some_and(|e| e.contains("currentCommunicationPoint")), "{}: {category}: {:?}", m.id, host.messages());
            host.clear();
            host.run(1, H, 0);
            let traced = host.messages().iter().any(|x| x.1 == "logAll");
            assert_eq!(traced, expect_trace, "{}: {category}: {:?}", m.id, host.messages());
        }
    }
}
