//! Whole sessions as a host runs them, for every model: the driver that `scripts/valgrind`
//! runs under memcheck (with the misuse matrix and the random sequences), and the
//! long run whose resident memory must stay flat.
//!
//! Truth: FMI 2.0 (the life cycle of an instance; fmi2FreeInstance frees everything,
//! FMU states included; strings from fmi2GetString stay valid until the next call),
//! docs/contract.md, section "Behaviour" (never crash, never leak state between instances).

mod host;

use dynamic_stall::fmi2::exports::*;
use dynamic_stall::fmi2::types::fmi2Status::*;
use dynamic_stall::fmi2::types::*;
use dynamic_stall::model::{Causality, VarType};
use host::*;
use std::ffi::CStr;
use std::sync::Mutex;

/// The resident-memory test reads the whole process's RSS: the other test of this file
/// must not allocate beside it, so the two run one after the other.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// One complete session per model, through every kind of call and error path.
#[test]
fn full_lifecycle_of_every_model_with_states_and_errors() {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for m in models() {
        // Failed instantiations allocate and free a logger on the way.
        let mut wrong = m.clone();
        wrong.guid = "{not-a-guid}".into();
        assert!(Host::instantiate(&wrong, None, true).is_err());

        let uri = c("file:///tmp/does%20not%20exist/resources/");
        let host = Host::instantiate(&m, Some(&uri), true).expect("instantiate");
        host.ok(host.set_debug_logging(true, &["logAll", "logStatusError", "logEvents"]), "logging");
        assert_eq!(host.set_debug_logging(true, &["no %s such %n category"]), fmi2Error);

        // Parameters before initialization, all types.
        for v in vars(m.desc, |v| v.causality == Causality::Parameter) {
            let _ = host.set_to_current(v);
        }
        let mut s0 = null_mut();
        host.ok(host.get_fmu_state(&mut s0), "state in Instantiated");
        host.ok(host.setup_experiment(Some(1e-6), 0.0, Some(10.0)), "setup");
        host.ok(host.enter_initialization_mode(), "enter");
        host.observe();
        host.ok(host.exit_initialization_mode(), "exit");

        // Steps with every getter; strings read after further calls are still valid.
        let strings: Vec<u32> = vars(m.desc, |v| v.var_type == VarType::String).map(|v| v.value_reference).collect();
        let mut held: Vec<fmi2String> = vec![null(); strings.len()];
        let mut states = Vec::new();
        for k in 0..200 {
            let t = host.time();
            host.drive(t, 0);
            host.ok(host.step(t, H), "step");
            host.observe();
            if !strings.is_empty() {
                // SAFETY: host.c() is live; `strings` and `held` both have strings.len() elements.
                let st = unsafe { fmi2GetString(host.c(), strings.as_ptr(), strings.len(), held.as_mut_ptr()) };
                host.ok(st, "strings");
                host.observe();
                for p in &held {
                    // SAFETY: valid until the next fmi2GetString on this instance.
                    let _ = unsafe { CStr::from_ptr(*p) }.to_bytes().len();
                }
            }
            if k % 50 == 0 {
                let mut s = null_mut();
                host.ok(host.get_fmu_state(&mut s), "get state");
                states.push(s);
            }
            if k == 120 {
                // Overwrite a held state in place.
                host.ok(host.get_fmu_state(&mut states[0]), "overwrite state");
            }
        }
        // Serialize, deserialize, set, free; a corrupt and a truncated copy.
        let bytes = host.serialize_state(states[1]);
        let (st, mut copy) = host.deserialize_state(&bytes);
        host.ok(st, "deserialize");
        host.ok(host.set_fmu_state(copy), "set");
        let mut corrupt = bytes.clone();
        corrupt[bytes.len() / 2] ^= 0x40;
        let (st, none) = host.deserialize_state(&corrupt);
        assert_eq!(st, fmi2Error);
        assert!(none.is_null());
        let (st, none) = host.deserialize_state(&bytes[..bytes.len() / 3]);
        assert_eq!(st, fmi2Error);
        assert!(none.is_null());
        host.ok(host.free_fmu_state(&mut copy), "free copy");

        // Error paths: non-finite input, unknown reference, wrong type, wrong state, NULLs.
        if let Some(v) = vars(m.desc, |v| v.causality == Causality::Input && v.var_type == VarType::Real).next() {
            assert_eq!(host.set_real_vr(v.value_reference, f64::NAN), fmi2Error);
        }
        assert_eq!(host.get_real_vr(4_000_000).0, fmi2Error);
        let real = vars(m.desc, |v| v.var_type == VarType::Real).next().unwrap().value_reference;
        assert_eq!(host.get_int_vr(real).0, fmi2Error);
        assert_eq!(host.enter_initialization_mode(), fmi2Error);
        // SAFETY: host.c() is live; the NULL arrays are checked and refused (what is tested).
        assert_eq!(unsafe { fmi2GetReal(host.c(), null(), 1, null_mut()) }, fmi2Error);
        assert_eq!(host.step(host.time() + 1.0, H), fmi2Error);
        assert_eq!(host.step(host.time(), 1e9), fmi2Error, "past stopTime");
        // SAFETY: host.c() is live; every array is empty (n = 0), so never read.
        unsafe {
            // FMI 2.0 §2.1.9: directional derivatives are provided; n = 0 asks for nothing.
            assert_eq!(fmi2GetDirectionalDerivative(host.c(), null(), 0, null(), 0, null(), null_mut()), fmi2OK);
            assert_eq!(fmi2GetRealOutputDerivatives(host.c(), null(), 0, null(), null_mut()), fmi2Error);
        }
        let mut status = fmi2OK;
        // SAFETY: host.c() is live; `status` is one writable status.
        host.ok(unsafe { fmi2GetStatus(host.c(), FMI2_DO_STEP_STATUS, &mut status) }, "status");

        // Back to the last good state, on, terminate, reset, a second run, free with states held.
        host.ok(host.set_fmu_state(states[2]), "recover");
        host.run(20, H, 0);
        host.ok(host.terminate(), "terminate");
        host.observe();
        host.ok(host.reset(), "reset");
        host.ok(host.set_fmu_state(s0), "pre-initialization state");
        host.init(0.0, None);
        host.run(50, H, 1);
        let mut freed = states.pop().unwrap();
        host.ok(host.free_fmu_state(&mut freed), "free one");
        assert_eq!(host.free_fmu_state(&mut freed), fmi2OK, "freeing NULL again is ignored");
        // The rest (s0 and three more) are freed by fmi2FreeInstance.
    }
}

/// Resident set size of this process, in bytes (Linux /proc/self/statm).
fn rss_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm");
    let pages: u64 = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4096
}

/// A host loop as a co-simulation runs it — set inputs, fmi2DoStep, get every output — for
/// a million steps per model (DYNAMIC_STALL_FULL=1 or DS_MILLION_STEPS=1; 20 000 otherwise):
/// the resident memory at the end equals that after the first 10 000 steps (within 256 KiB).
#[test]
fn long_run_keeps_resident_memory_flat() {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let long = ["DYNAMIC_STALL_FULL", "DS_MILLION_STEPS"].iter().any(|k| std::env::var(k).is_ok_and(|v| v == "1"));
    let steps: usize = if long { 1_000_000 } else { 20_000 };
    for m in models() {
        let host = Host::initialized(&m, 0.0, None);
        let inputs: Vec<_> = vars(m.desc, |v| v.causality == Causality::Input && v.var_type == VarType::Real).collect();
        let outputs: Vec<u32> = vars(m.desc, |v| v.causality == Causality::Output && v.var_type == VarType::Real)
            .map(|v| v.value_reference)
            .collect();
        let mut values = vec![0.0; outputs.len()];
        let mut rss_early = 0;
        let mut s = null_mut();
        let started = std::time::Instant::now();
        let mut t = 0.0;
        for k in 0..steps {
            for v in &inputs {
                host.set_real_vr(v.value_reference, drive_value(v, t, 0));
            }
            let st = host.step(t, H);
            assert_eq!(st, fmi2OK, "{}: step {k}: {:?}", m.id, host.last_error());
            t += H;
            // SAFETY: host.c() is live; `outputs` and `values` both have outputs.len() elements.
            let st = unsafe { fmi2GetReal(host.c(), outputs.as_ptr(), outputs.len(), values.as_mut_ptr()) };
            assert_eq!(st, fmi2OK);
            if k % 1000 == 0 {
                host.ok(host.get_fmu_state(&mut s), "state");
                host.clear();
            }
            if k == 10_000.min(steps / 2) {
                rss_early = rss_bytes();
            }
        }
        host.ok(host.free_fmu_state(&mut s), "free");
        let rss_end = rss_bytes();
        let growth = rss_end as i64 - rss_early as i64;
        println!(
            "{}: {steps} steps in {:.1} s; resident memory {:.1} MiB after {} steps, {:.1} MiB at the end ({:+} KiB)",
            m.id,
            started.elapsed().as_secs_f64(),
            rss_early as f64 / 1048576.0,
            10_000.min(steps / 2),
            rss_end as f64 / 1048576.0,
            growth / 1024
        );
        assert!(growth < 256 * 1024, "{}: resident memory grew by {} KiB over {steps} steps", m.id, growth / 1024);
    }
}
