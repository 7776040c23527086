//! A second, independent host: the Rust `fmi` crate (0.8, an FMI 2.0 importer built on
//! bindgen bindings of the standard's headers) loads the packaged `target/fmu/*.fmu`
//! — unzips it, parses modelDescription.xml, dlopens binaries/linux64/<id>.so, passes a
//! real printf-style logger and a percent-encoded resource URI — and drives it:
//! instances, steps, serialized state round trips, errors seen as errors.
//!
//! Fails (with a message) when the .fmu has not been built (`scripts/build-fmu`; `scripts/test`
//! builds it before `cargo test`): a missing archive is never a silent pass.
//! Truth: FMI 2.0 (the importer's view of status codes and the C API), docs/contract.md,
//! sections "Behaviour", "FMU state" and "Errors and logging".

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::{Fmi2Error, Fmi2Res};
use fmi::traits::{FmiImport, FmiStatus};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

/// Every record the fmi crate forwards from the FMU's logger callback: (level, message).
struct Capture(Mutex<Vec<(log::Level, String, String)>>);

impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, record: &log::Record) {
        if record.module_path() == Some("logger") {
            self.0.lock().unwrap().push((record.level(), record.target().to_string(), record.args().to_string()));
        }
    }
    fn flush(&self) {}
}

fn capture() -> &'static Capture {
    static CAPTURE: OnceLock<&'static Capture> = OnceLock::new();
    CAPTURE.get_or_init(|| {
        let c: &'static Capture = Box::leak(Box::new(Capture(Mutex::new(Vec::new()))));
        log::set_logger(c).expect("logger");
        log::set_max_level(log::LevelFilter::Trace);
        c
    })
}

/// Messages logged for instance `name` since the last call.
fn take_messages(name: &str) -> Vec<(log::Level, String)> {
    let mut all = capture().0.lock().unwrap();
    let (mine, rest): (Vec<_>, Vec<_>) = all.drain(..).partition(|m| m.1 == name);
    *all = rest;
    mine.into_iter().map(|(l, _, m)| (l, m)).collect()
}

fn packaged(id: &str) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/fmu").join(format!("{id}.fmu"));
    assert!(path.is_file(), "{} has not been built (run scripts/build-fmu, as scripts/test does first)", path.display());
    path
}

struct Fmu {
    import: Fmi2Import,
}

impl Fmu {
    fn load(id: &str) -> Fmu {
        capture(); // installed before any instance logs
        let path = packaged(id);
        let import: Fmi2Import = fmi::import::from_path(&path).unwrap_or_else(|e| panic!("fmi crate cannot import {path:?}: {e}"));
        let md = import.model_description();
        assert_eq!(md.fmi_version, "2.0");
        let cs = md.co_simulation.as_ref().expect("a Co-Simulation FMU");
        assert_eq!(cs.model_identifier, id);
        assert_eq!(cs.can_get_and_set_fmu_state, Some(true));
        assert_eq!(cs.can_serialize_fmu_state, Some(true));
        Fmu { import }
    }

    fn vr(&self, name: &str) -> u32 {
        self.import.model_description().model_variable_by_name(name).unwrap_or_else(|_| panic!("no variable {name}")).value_reference
    }

    /// Real variables of the given causality (as the model description declares them).
    fn reals(&self, causality: &str) -> Vec<(String, u32)> {
        self.import
            .model_description()
            .get_model_variables()
            .filter(|v| format!("{:?}", v.causality).eq_ignore_ascii_case(causality))
            .filter(|v| format!("{:?}", v.elem).starts_with("Real"))
            .map(|v| (v.name.clone(), v.value_reference))
            .collect()
    }

    fn instance(&self, name: &str) -> InstanceCS {
        let mut inst = self.import.instantiate_cs(name, false, true).expect("fmi2Instantiate through the fmi crate");
        Common::setup_experiment(&mut inst, None, 0.0, None).expect("setup");
        Common::enter_initialization_mode(&mut inst).expect("enter");
        Common::exit_initialization_mode(&mut inst).expect("exit");
        inst
    }
}

/// Inputs of DynamicStall at t: θ = 11.5° ± 10° at 10 rad/s (into and out of stall).
fn pitching(t: f64) -> [f64; 2] {
    [0.2 + 0.175 * (10.0 * t).sin(), 0.175 * 10.0 * (10.0 * t).cos()]
}

const H: f64 = 0.002;

/// Steps `n` times from `t`; returns the bits of the outputs after each step.
fn run(inst: &mut InstanceCS, inputs: &[u32], outputs: &[u32], t0: f64, n: usize, drive: fn(f64) -> [f64; 2]) -> Vec<Vec<u64>> {
    let mut trace = Vec::new();
    for k in 0..n {
        let t = t0 + k as f64 * H;
        let u = drive(t);
        inst.set_real(inputs, &u[..inputs.len()]).expect("set inputs");
        inst.do_step(t, H, true).expect("fmi2DoStep");
        let mut y = vec![0.0; outputs.len()];
        inst.get_real(outputs, &mut y).expect("get outputs");
        assert!(y.iter().all(|x| x.is_finite()), "non-finite output with OK: {y:?}");
        trace.push(y.iter().map(|x| x.to_bits()).collect());
    }
    trace
}

#[test]
fn dynamic_stall_through_the_fmi_crate() {
    let fmu = Fmu::load("DynamicStall");
    let inputs = [fmu.vr("pitch"), fmu.vr("pitch_rate")];
    let outputs: Vec<u32> = fmu.reals("output").into_iter().map(|(_, vr)| vr).collect();
    assert!(outputs.len() >= 8, "outputs CL, CM, CD, lift, moment, drag, alpha_eff, mach");

    // Three instances of one FMU at once, identical inputs: identical outputs.
    let mut a = fmu.instance("a");
    let mut b = fmu.instance("b");
    let mut c = fmu.instance("c");
    let ta = run(&mut a, &inputs, &outputs, 0.0, 200, pitching);
    assert!(ta == run(&mut b, &inputs, &outputs, 0.0, 200, pitching));
    assert!(ta == run(&mut c, &inputs, &outputs, 0.0, 200, pitching));
    assert!((a.last_successful_time().unwrap() - 200.0 * H).abs() < 1e-12);
    assert!(matches!(a.do_step_status().unwrap().ok(), Ok(Fmi2Res::OK)));

    // Serialized state round trip, into a fresh instance that was never initialized.
    let saved = a.get_fmu_state().expect("fmi2GetFMUstate");
    let bytes = a.serialize_fmu_state(&saved).expect("fmi2SerializeFMUstate");
    let t = 200.0 * H;
    let continued = run(&mut a, &inputs, &outputs, t, 150, pitching);
    let mut fresh = fmu.import.instantiate_cs("fresh", false, true).unwrap();
    let restored = fresh.deserialize_fmu_state(&bytes).expect("fmi2DeSerializeFMUstate");
    fresh.set_fmu_state(&restored).ok().expect("fmi2SetFMUstate");
    assert!(continued == run(&mut fresh, &inputs, &outputs, t, 150, pitching), "continuation after a round trip differs");
    // ... and back into the original instance, twice.
    for _ in 0..2 {
        a.set_fmu_state(&saved).ok().expect("restore");
        assert!(continued == run(&mut a, &inputs, &outputs, t, 150, pitching));
    }

    // Errors are errors, with messages through the printf-style logger.
    take_messages("a");
    a.set_fmu_state(&saved).ok().unwrap();
    assert!(matches!(a.do_step(t + 1.0, H, true), Err(Fmi2Error::Error)), "wrong communication point");
    assert!(matches!(a.do_step(t, -H, true), Err(Fmi2Error::Error)), "negative step");
    assert!(matches!(a.set_real(&[inputs[0]], &[f64::NAN]), Err(Fmi2Error::Error)), "NaN input");
    assert!(matches!(a.set_real(&[fmu.vr("semichord")], &[0.3]), Err(Fmi2Error::Error)), "fixed parameter");
    let mut x = [0.0];
    assert!(matches!(a.get_real(&[987_654], &mut x), Err(Fmi2Error::Error)), "unknown value reference");
    let mut i = [0];
    assert!(matches!(a.get_integer(&[fmu.vr("CL")], &mut i), Err(Fmi2Error::Error)), "Integer access to a Real");
    // |M| ≥ 1 (velocity ≤ 0 is the reverse-flow regime of reverse_flow = handled, the default).
    assert!(matches!(a.set_real(&[fmu.vr("velocity")], &[-400.0]).and_then(|_| a.do_step(t, H, true)), Err(Fmi2Error::Error)));
    assert!(matches!(a.cancel_step(), Err(Fmi2Error::Error)), "no step is pending");
    // '%' survives the printf-style logger: the FMU escapes it.
    assert!(a.set_debug_logging(true, &["no%such%s category"]).is_err());
    let log = take_messages("a");
    let errors: Vec<&String> = log.iter().filter(|m| m.0 == log::Level::Error).map(|m| &m.1).collect();
    assert!(errors.iter().any(|m| m.contains("currentCommunicationPoint")), "{errors:?}");
    assert!(errors.iter().any(|m| m.contains("pitch") && m.contains("NaN")), "{errors:?}");
    assert!(errors.iter().any(|m| m.contains("semichord")), "{errors:?}");
    assert!(errors.iter().any(|m| m.contains("987654")), "{errors:?}");
    assert!(errors.iter().any(|m| m.contains("velocity")), "{errors:?}");
    assert!(errors.iter().any(|m| m.contains("no%such%s category")), "printf mangled the message: {errors:?}");

    // After the errors the last good state is restored and continues as before.
    a.set_fmu_state(&saved).ok().expect("recover");
    assert!(continued == run(&mut a, &inputs, &outputs, t, 150, pitching), "recovered run differs");

    // Reset, then a full run equal to a fresh instance's.
    Common::reset(&mut a).expect("fmi2Reset");
    Common::setup_experiment(&mut a, None, 0.0, None).unwrap();
    Common::enter_initialization_mode(&mut a).unwrap();
    Common::exit_initialization_mode(&mut a).unwrap();
    assert!(ta == run(&mut a, &inputs, &outputs, 0.0, 200, pitching), "run after fmi2Reset differs");
    Common::terminate(&mut a).expect("fmi2Terminate");
    println!("fmi crate host: DynamicStall.fmu — 3 instances, state round trips, 9 errors seen as errors, reset");
}

#[test]
fn airfoil_section_through_the_fmi_crate() {
    let fmu = Fmu::load("AirfoilSection");
    let inputs = [fmu.vr("lift"), fmu.vr("moment")];
    let outputs: Vec<u32> = fmu.reals("output").into_iter().map(|(_, vr)| vr).collect();
    let loads = |t: f64| [200.0 * (20.0 * t).sin(), 20.0 * (20.0 * t + 1.0).sin()];
    let mut a = fmu.instance("section-a");
    let ta = run(&mut a, &inputs, &outputs, 0.0, 200, loads);
    let saved = a.get_fmu_state().unwrap();
    let bytes = a.serialize_fmu_state(&saved).unwrap();
    let continued = run(&mut a, &inputs, &outputs, 200.0 * H, 100, loads);
    let mut fresh = fmu.import.instantiate_cs("section-fresh", false, true).unwrap();
    let s = fresh.deserialize_fmu_state(&bytes).unwrap();
    fresh.set_fmu_state(&s).ok().unwrap();
    assert!(continued == run(&mut fresh, &inputs, &outputs, 200.0 * H, 100, loads));
    assert!(matches!(a.do_step(0.0, H, true), Err(Fmi2Error::Error)));
    assert!(matches!(a.set_real(&[inputs[0]], &[f64::INFINITY]), Err(Fmi2Error::Error)));
    let log = take_messages("section-a");
    assert!(log.iter().any(|m| m.0 == log::Level::Error && m.1.contains("currentCommunicationPoint")), "{log:?}");
    Common::reset(&mut a).unwrap();
    Common::setup_experiment(&mut a, None, 0.0, None).unwrap();
    Common::enter_initialization_mode(&mut a).unwrap();
    Common::exit_initialization_mode(&mut a).unwrap();
    assert!(ta == run(&mut a, &inputs, &outputs, 0.0, 200, loads));
    println!("fmi crate host: AirfoilSection.fmu — steps, state round trip, errors, reset");
}

/// Both packaged FMUs (two copies of the one library) loaded in one process at once.
#[test]
fn both_fmus_in_one_process() {
    let (ds, section) = (Fmu::load("DynamicStall"), Fmu::load("AirfoilSection"));
    let a = ds.instance("together-ds");
    let b = section.instance("together-section");
    for k in 0..100 {
        let t = k as f64 * H;
        a.do_step(t, H, true).expect("DynamicStall step");
        b.do_step(t, H, true).expect("AirfoilSection step");
    }
    // The GUIDs are not interchangeable.
    let md = ds.import.model_description();
    assert_ne!(md.guid, section.import.model_description().guid);
}
