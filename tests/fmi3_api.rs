//! The FMI 3.0 C API of the library, in process (issue 13, item 3): arrays against FMI 2,
//! the misuse matrix, directional and adjoint derivatives, threads, another process, random
//! call sequences.
//!
//! Truths, each independent of the FMI 3 layer:
//! - the FMI 2.0 API of the same library (tests/host, checked by the rest of the suite): one
//!   station equals one FMI 2 instance, a blade of N stations equals N FMI 2 instances driven
//!   with the same inputs, bit for bit (the spec of issue 13, "Array layout"); a value the FMI 2
//!   API refuses, the FMI 3 API refuses on any station;
//! - the FMI 3.0 standard: the state machine (§3.2 / §4.2 Co-Simulation, §3.3 Model Exchange:
//!   a call in the wrong state is fmi3Error), structural parameters only in Configuration Mode
//!   (§2.2.2), nValues = the sum of the variables' sizes (§2.2.6.1), fmi3Boolean is C bool,
//!   fmi3DoStep's out-arguments, FMU states (§2.2.6.4);
//! - calculus: directional derivatives against central finite differences of the FMU's own
//!   values; the adjoint is the transpose (vᵀ(J s) = (vᵀJ) s); stations do not interact, so
//!   J is block diagonal over the stations;
//! - docs/contract.md, "Errors and logging": an error names the variable and the value, and
//!   the instance keeps its last good state (all or nothing, across stations too).

mod host;
#[path = "host/fmi3.rs"]
mod host3;

use dynamic_stall::model::{Causality, VarType};
use host::*;
use host3::*;
use std::path::PathBuf;
use std::process::Command;

const STEPS: usize = 200;

fn ds() -> ModelInfo {
    dynamic_stall_model()
}

fn section() -> ModelInfo {
    model("AirfoilSection").expect("the library serves AirfoilSection")
}

/// The FMI 2 instance of `m`, initialized at t = 0 with the given Real parameters.
fn fmi2_with(m: &ModelInfo, reals: &[(&str, f64)]) -> Host {
    let h = Host::new(m);
    h.ok(h.setup_experiment(None, 0.0, None), "fmi2SetupExperiment");
    for &(n, v) in reals {
        h.ok(h.set_real(n, v), n);
    }
    h.ok(h.enter_initialization_mode(), "fmi2EnterInitializationMode");
    h.ok(h.exit_initialization_mode(), "fmi2ExitInitializationMode");
    h
}

/// Station `s` of an FMI 3 observation (every computed variable of DynamicStall is an array,
/// each variable's `n` elements contiguous).
fn station(obs: &[u64], n: usize, s: usize) -> Vec<u64> {
    assert_eq!(obs.len() % n, 0);
    (0..obs.len() / n).map(|j| obs[j * n + s]).collect()
}

// ------------------------------------------------------------------------ arrays = FMI 2

#[test]
fn one_station_equals_one_fmi2_instance_bit_for_bit_for_every_model() {
    for m in [ds(), section()] {
        for kind_k in [0usize, 3] {
            let two = Host::initialized(&m, 0.0, None);
            let three = Host3::initialized(&m, Kind::CoSimulation, 1);
            let reference = two.run_computed(STEPS, H, kind_k);
            let got = three.run(0.0, STEPS, H, kind_k);
            assert_eq!(got.len(), reference.len());
            for (k, (a, b)) in got.iter().zip(&reference).enumerate() {
                assert!(a == b, "{} k={kind_k}: step {k} differs from FMI 2", m.id);
            }
        }
    }
}

#[test]
fn four_stations_equal_four_fmi2_instances_bit_for_bit() {
    let m = ds();
    let n = 4;
    let semichords = [0.2, 0.15, 0.31, 0.26];
    let spans = [1.0, 0.5, 2.0, 1.0];
    let mut three = Host3::with_stations(&m, Kind::CoSimulation, n);
    three.n = n;
    three.ok(three.set_f64(&[three.vr("semichord"), three.vr("span")], &[semichords.as_slice(), &spans].concat()), "per-station parameters");
    three.init(0.0);
    let trace = three.run(0.0, STEPS, H, 10);
    for s in 0..n {
        let two = fmi2_with(&m, &[("semichord", semichords[s]), ("span", spans[s])]);
        let reference = two.run_computed(STEPS, H, 10 + s);
        for (k, obs) in trace.iter().enumerate() {
            assert!(station(obs, n, s) == reference[k], "station {s}: step {k} differs from its FMI 2 instance");
        }
    }
    // The stations really differ (a layout error could not hide behind equal stations).
    let cl = three.floats(&["CL"]);
    assert!(cl.windows(2).all(|w| w[0] != w[1]), "CL per station {cl:?}");
}

#[test]
fn model_exchange_derivatives_are_per_station_and_in_variable_major_order() {
    let m = ds();
    let n = 3;
    let h = me_blade(n);
    h.to_continuous_time();
    let (s, nx) = h.n_states();
    h.ok(s, "fmi3GetNumberOfContinuousStates");
    let (s, nz) = h.n_event_indicators();
    h.ok(s, "fmi3GetNumberOfEventIndicators");
    let (states, ders) = state_vrs(m.desc);
    assert_eq!((nx, nz), (states.len() * n, m.desc.number_of_event_indicators * n));
    let x: Vec<f64> = (0..nx).map(|i| (i as f64 + 1.0) * 0.01 * m.desc.state_nominals[i / n]).collect();
    h.ok(h.set_states(&x), "fmi3SetContinuousStates");
    // fmi3GetContinuousStates = the state variables read by value reference, in order.
    let (_, back) = h.states(nx);
    assert_eq!(back, x);
    let (s, by_vr) = h.get_f64(&states);
    h.ok(s, "fmi3GetFloat64(states)");
    assert_eq!(by_vr, x, "continuous states are x1[0..N], x2[0..N], ...");
    let (s, dx) = h.derivatives(nx);
    h.ok(s, "fmi3GetContinuousStateDerivatives");
    let (s, dx_by_vr) = h.get_f64(&ders);
    h.ok(s, "fmi3GetFloat64(derivatives)");
    assert_eq!(dx.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), dx_by_vr.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
}

/// A DynamicStall Model Exchange instance with `n` stations in Event Mode at t = 0, rates =
/// inputs (Model Exchange has no samples to differentiate: it refuses rates = differentiate).
fn me_blade(n: usize) -> Host3 {
    let mut h = Host3::with_stations(&ds(), Kind::ModelExchange, n);
    h.n = n;
    h.ok(h.set_i64(&[h.vr("rates")], &[1]), "rates = inputs");
    h.init(0.0);
    h
}

// ------------------------------------------------------------------------ the misuse matrix

fn is_error_naming(h: &Host3, status: fmi3Status, needles: &[&str], what: &str) {
    assert_eq!(status, ERROR, "{what}: expected fmi3Error; log {:?}", h.messages());
    let msg = h.last_error().unwrap_or_else(|| panic!("{what}: fmi3Error without a logged message"));
    for n in needles {
        assert!(msg.to_lowercase().contains(&n.to_lowercase()), "{what}: message {msg:?} does not name {n:?}");
    }
    assert!(h.internal_errors().is_empty(), "{what}: {:?}", h.internal_errors());
}

/// A 4-station DynamicStall instance in Step Mode after a few steps.
fn stepped_blade(n: usize) -> Host3 {
    let m = ds();
    let mut h = Host3::with_stations(&m, Kind::CoSimulation, n);
    h.n = n;
    h.init(0.0);
    h.run(0.0, 20, H, 0);
    h
}

#[test]
fn calls_in_the_wrong_state_are_errors_that_change_nothing() {
    let m = ds();
    // Instantiated: no step, no exit of a mode not entered.
    let h = Host3::new(&m, Kind::CoSimulation);
    is_error_naming(&h, h.step(0.0, H).0, &[], "fmi3DoStep in Instantiated");
    is_error_naming(&h, h.exit_initialization_mode(), &[], "fmi3ExitInitializationMode in Instantiated");
    is_error_naming(&h, h.exit_configuration_mode(), &[], "fmi3ExitConfigurationMode in Instantiated");
    // Configuration Mode: no initialization from there.
    h.ok(h.enter_configuration_mode(), "fmi3EnterConfigurationMode");
    is_error_naming(&h, h.enter_initialization_mode(0.0), &[], "fmi3EnterInitializationMode in Configuration Mode");
    is_error_naming(&h, h.step(0.0, H).0, &[], "fmi3DoStep in Configuration Mode");
    h.ok(h.exit_configuration_mode(), "fmi3ExitConfigurationMode");

    // Step Mode: the calls of other modes and interfaces.
    let h = stepped_blade(4);
    let before = h.serialize();
    let t = 20.0 * H;
    is_error_naming(&h, h.enter_initialization_mode(t), &[], "fmi3EnterInitializationMode in Step Mode");
    is_error_naming(&h, h.exit_configuration_mode(), &[], "fmi3ExitConfigurationMode in Step Mode");
    is_error_naming(&h, h.enter_continuous_time_mode(), &[], "fmi3EnterContinuousTimeMode (CS)");
    is_error_naming(&h, h.set_time(t), &[], "fmi3SetTime (CS)");
    is_error_naming(&h, h.set_states(&[0.0; 32]), &[], "fmi3SetContinuousStates (CS)");
    is_error_naming(&h, h.derivatives(32).0, &[], "fmi3GetContinuousStateDerivatives (CS)");
    assert_eq!(h.serialize(), before, "a refused call changed the instance");
    // Terminated: no more steps; fmi3Reset goes back to Instantiated with the start values.
    h.ok(h.terminate(), "fmi3Terminate");
    is_error_naming(&h, h.step(t, H).0, &[], "fmi3DoStep after fmi3Terminate");
    h.ok(h.reset(), "fmi3Reset");
    h.ok(h.enter_initialization_mode(0.0), "fmi3EnterInitializationMode after fmi3Reset");
    let (s, n) = h.get_u64(&[STATIONS]);
    h.ok(s, "fmi3GetUInt64(stations) after fmi3Reset");
    assert_eq!(n, [1], "fmi3Reset: every variable back to its start value, stations too");

    // Model Exchange: no fmi3DoStep.
    let me = me_blade(1);
    me.to_continuous_time();
    is_error_naming(&me, me.step(0.0, H).0, &[], "fmi3DoStep (ME)");
}

#[test]
fn stations_only_in_configuration_mode_and_never_zero() {
    let m = ds();
    let h = Host3::new(&m, Kind::CoSimulation);
    is_error_naming(&h, h.set_u64(&[STATIONS], &[4]), &["stations"], "stations in Instantiated");
    h.ok(h.enter_configuration_mode(), "fmi3EnterConfigurationMode");
    is_error_naming(&h, h.set_u64(&[STATIONS], &[0]), &["stations", "0"], "stations = 0");
    assert_eq!(h.get_u64(&[STATIONS]), (OK, vec![1]), "a refused value leaves the start value");
    h.ok(h.set_u64(&[STATIONS], &[3]), "stations = 3");
    h.ok(h.exit_configuration_mode(), "fmi3ExitConfigurationMode");
    h.ok(h.enter_initialization_mode(0.0), "fmi3EnterInitializationMode");
    is_error_naming(&h, h.set_u64(&[STATIONS], &[2]), &["stations"], "stations in Initialization Mode");
    h.ok(h.exit_initialization_mode(), "fmi3ExitInitializationMode");
    is_error_naming(&h, h.set_u64(&[STATIONS], &[2]), &["stations"], "stations in Step Mode");
    assert_eq!(h.get_u64(&[STATIONS]), (OK, vec![3]));
    // Every array has 3 elements now, every shared parameter 1.
    let mut h = h;
    h.n = 3;
    let (s, v) = h.get_f64(&[h.vr("semichord"), h.vr("air_density"), h.vr("CL")]);
    h.ok(s, "semichord[3], air_density, CL[3]");
    assert_eq!(&v[..4], &[0.2, 0.2, 0.2, 1.225], "start values on every station, then the shared scalar");
}

#[test]
fn unknown_and_mistyped_value_references_name_the_reference() {
    let h = stepped_blade(2);
    let before = h.serialize();
    let bad: VR = 9999;
    is_error_naming(&h, h.get_f64_n(&[bad], 2).0, &["9999"], "fmi3GetFloat64 of an unknown VR");
    is_error_naming(&h, h.set_f64(&[bad], &[1.0, 1.0]), &["9999"], "fmi3SetFloat64 of an unknown VR");
    let (pitch, model_vr, stalled, substeps) = (h.vr("pitch"), h.vr("model"), h.vr("stalled"), h.vr("substeps"));
    // Each variable through an accessor of another type (FMI 3: the types of §2.4.7; an
    // enumeration is read and written with fmi3Get/SetInt64 only).
    is_error_naming(&h, h.get_f64_n(&[model_vr], 1).0, &[], "fmi3GetFloat64 of an enumeration");
    is_error_naming(&h, h.get_i32(&[model_vr]).0, &[], "fmi3GetInt32 of an enumeration");
    is_error_naming(&h, h.set_i64(&[pitch], &[1, 1]), &[], "fmi3SetInt64 of a Float64");
    is_error_naming(&h, h.get_bool(&[pitch]).0, &[], "fmi3GetBoolean of a Float64");
    is_error_naming(&h, h.get_u64(&[pitch]).0, &[], "fmi3GetUInt64 of a Float64");
    is_error_naming(&h, h.get_f64_n(&[STATIONS], 1).0, &[], "fmi3GetFloat64 of the UInt64 stations");
    is_error_naming(&h, h.get_i64(&[stalled]).0, &[], "fmi3GetInt64 of a Boolean");
    is_error_naming(&h, h.get_f64_n(&[substeps], 2).0, &[], "fmi3GetFloat64 of an Int32");
    assert_eq!(h.serialize(), before);
    // The right accessors work, and booleans are C bool bytes.
    assert_eq!(h.get_i64(&[model_vr]), (OK, vec![3]));
    let (s, b) = h.get_bool(&[stalled]);
    h.ok(s, "fmi3GetBoolean(stalled)");
    assert!(b.iter().all(|&x| x <= 1), "{b:?}");
    let (s, n) = h.get_i32(&[substeps]);
    h.ok(s, "fmi3GetInt32(substeps)");
    assert!(n.iter().all(|&x| x >= 1), "{n:?}");
}

#[test]
fn array_length_mismatches_are_errors_and_scalars_mix_with_arrays() {
    let h = stepped_blade(4);
    let before = h.serialize();
    let (pitch, cl, rho) = (h.vr("pitch"), h.vr("CL"), h.vr("air_density"));
    is_error_naming(&h, h.set_f64(&[pitch], &[0.1, 0.1, 0.1]), &[], "3 values for pitch[4]");
    is_error_naming(&h, h.set_f64(&[pitch], &[0.1; 5]), &[], "5 values for pitch[4]");
    is_error_naming(&h, h.get_f64_n(&[pitch, cl], 7).0, &[], "7 values for pitch[4], CL[4]");
    is_error_naming(&h, h.get_f64_n(&[pitch], 1).0, &[], "1 value for pitch[4]");
    assert_eq!(h.serialize(), before, "a refused call changed the instance");
    // nValues = 1 + 4 for a shared scalar and an array.
    h.ok(h.set_f64(&[rho, pitch], &[1.2, 0.1, 0.2, 0.3, 0.4]), "air_density, pitch[4]");
    let (s, v) = h.get_f64(&[pitch, rho]);
    h.ok(s, "pitch[4], air_density");
    assert_eq!(v, [0.1, 0.2, 0.3, 0.4, 1.2]);
}

/// For every settable Float64 and every hostile value: the FMI 2 API's verdict on one
/// instance is the FMI 3 API's on station 2 of 4; a refusal names the variable and the value,
/// and changes nothing on any station (all or nothing, across value references too).
#[test]
fn bad_values_on_one_station_are_refused_like_fmi2_and_change_no_station() {
    let m = ds();
    let values = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -1.0, 1e308];
    let settable: Vec<_> = m
        .desc
        .variables
        .iter()
        .filter(|v| v.var_type == VarType::Real && (v.causality == Causality::Input || is_tunable_parameter(v)))
        .collect();
    assert!(settable.len() > 8);
    for v in settable {
        for &x in &values {
            let two = Host::initialized(&m, 0.0, None);
            let verdict = two.set_real(v.name, x);
            let h = stepped_blade(4);
            let n = h.size(v);
            let before = h.serialize();
            let (_, old) = h.get_f64(&[v.value_reference]);
            let mut new = old.clone();
            new[n / 2] = x;
            let st = h.set_f64(&[v.value_reference], &new);
            let what = format!("{} = {x} on station {} of {n}", v.name, n / 2);
            if verdict == dynamic_stall::fmi2::types::fmi2Status::fmi2Error {
                assert_eq!(st, ERROR, "{what}: FMI 2 refuses it, FMI 3 returned {st}");
                let msg = h.last_error().expect("a message");
                assert!(msg.contains(v.name), "{what}: {msg:?} does not name the variable");
                assert!(names_value(&msg, x), "{what}: {msg:?} does not name the value");
                assert_eq!(h.serialize(), before, "{what}: refused, yet the instance changed");
                assert_eq!(h.get_f64(&[v.value_reference]).1, old, "{what}: all or nothing");
            } else {
                assert!(st == OK || st == WARNING, "{what}: FMI 2 accepts it ({verdict:?}), FMI 3 returned {st}: {:?}", h.messages());
            }
        }
    }
    // Across value references: a bad velocity refuses the good pitch of the same call.
    let h = stepped_blade(3);
    let before = h.serialize();
    let st = h.set_f64(&[h.vr("pitch"), h.vr("velocity")], &[0.3, 0.3, 0.3, 99.0, f64::NAN, 99.0]);
    is_error_naming(&h, st, &["velocity"], "velocity NaN with pitch");
    assert_eq!(h.serialize(), before, "all or nothing across value references");
}

/// Whether a message shows the number `x` (NaN and the infinities in any case).
fn names_value(msg: &str, x: f64) -> bool {
    let lower = msg.to_lowercase();
    if x.is_nan() {
        return lower.contains("nan");
    }
    if x.is_infinite() {
        return lower.contains("inf");
    }
    lower
        .split(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e')))
        .filter_map(|w| w.trim_end_matches('.').parse::<f64>().ok())
        .any(|y| y == x)
}

#[test]
fn null_instance_and_null_arrays_are_errors_without_a_crash() {
    // SAFETY: a NULL instance is what is tested: the FMU must check it before any use.
    unsafe {
        fmi3FreeInstance(std::ptr::null_mut());
        let (mut a, mut b, mut c, mut t) = (false, false, false, 0.0);
        assert_eq!(fmi3DoStep(std::ptr::null_mut(), 0.0, H, true, &mut a, &mut b, &mut c, &mut t), ERROR);
        let vr = 1u32;
        let mut x = 0.0;
        assert_eq!(fmi3GetFloat64(std::ptr::null_mut(), &vr, 1, &mut x, 1), ERROR);
        assert_eq!(fmi3EnterInitializationMode(std::ptr::null_mut(), false, 0.0, 0.0, false, 0.0), ERROR);
    }
    let h = stepped_blade(2);
    let before = h.serialize();
    let mut x = [0.0; 2];
    // SAFETY: a live instance; the NULL arrays are the misuse under test (nvr, nValues > 0).
    let (s1, s2) = unsafe {
        (
            fmi3GetFloat64(h.raw(), std::ptr::null(), 1, x.as_mut_ptr(), 2),
            fmi3SetFloat64(h.raw(), &h.vr("pitch"), 1, std::ptr::null(), 2),
        )
    };
    is_error_naming(&h, s1, &[], "fmi3GetFloat64 with NULL valueReferences");
    is_error_naming(&h, s2, &[], "fmi3SetFloat64 with NULL values");
    assert_eq!(h.serialize(), before);
}

#[test]
fn a_refused_call_leaves_the_blade_continuing_like_one_that_never_saw_it() {
    let n = 3;
    let clean = stepped_blade(n);
    let poked = stepped_blade(n);
    let pitch = poked.vr("pitch");
    assert_eq!(poked.set_f64(&[pitch], &[0.1, f64::NAN, 0.1]), ERROR);
    assert_eq!(poked.set_f64(&[pitch], &[0.1, 0.1]), ERROR);
    assert_eq!(poked.step(1.0, H).0, ERROR, "a communication point that is not the instance's time");
    let t0 = 20.0 * H;
    assert!(poked.run(t0, 50, H, 0) == clean.run(t0, 50, H, 0));
}

/// docs/contract.md ("the instance keeps its last good state", all or nothing across stations)
/// for fmi3DoStep: a blade step that fails at station 2 of 4, after stations 0 and 1 have
/// computed theirs, changes no station, bit for bit, and logs nothing but the error; retried
/// with station 2's input fixed, the blade steps exactly as one that never saw the failed step,
/// with each entry into the low-speed regime warned once ("warned once per entry",
/// docs/low-speed.md), not once for the step that failed and again for the one that passed.
#[test]
fn a_step_that_fails_at_a_later_station_changes_no_station_bit_for_bit() {
    let n = 4;
    let blade = stepped_blade(n);
    let clean = stepped_blade(n);
    let t0 = 20.0 * H;
    let velocity = blade.vr("velocity");
    // Stations 0 and 1 slow to 0.5 m/s, below min_velocity (1 m/s): their step enters the
    // low-speed (or reverse) regime and warns. Station 2 at 1e9 m/s cannot step (Mach >= 1).
    let good = [0.5, 0.5, 99.0, 99.0];
    let mut bad = good;
    bad[2] = 1e9;
    blade.ok(blade.set_f64(&[velocity], &bad), "fmi3SetFloat64(velocity)");
    clean.ok(clean.set_f64(&[velocity], &good), "fmi3SetFloat64(velocity)");
    let before = blade.serialize();
    blade.clear();
    is_error_naming(&blade, blade.step(t0, H).0, &["station 2", "velocity"], "a step that fails at station 2");
    assert_eq!(blade.serialize(), before, "the failed step changed the stations' state");
    let warnings = |h: &Host3| h.messages().into_iter().filter(|m| m.0 == WARNING).map(|m| m.2).collect::<Vec<_>>();
    assert!(warnings(&blade).is_empty(), "a step that did not happen warned: {:?}", warnings(&blade));

    blade.ok(blade.set_f64(&[velocity], &good), "fmi3SetFloat64(velocity)");
    assert_eq!(blade.observe_computed(), clean.observe_computed(), "after the failed step, an output differs");
    blade.clear();
    clean.clear();
    assert_eq!(blade.step(t0, H), clean.step(t0, H));
    assert_eq!(blade.observe_computed(), clean.observe_computed(), "the retried step differs from a clean one");
    assert_eq!(blade.serialize(), clean.serialize(), "the retried step left another state than a clean one");
    let entered = warnings(&clean);
    assert!(entered.len() >= 2 && entered.iter().all(|w| w.contains("regime")), "stations 0 and 1 enter a regime: {entered:?}");
    assert_eq!(warnings(&blade), entered, "each regime entry warned once");
}

// ------------------------------------------------------------------------ derivatives

/// A small deterministic generator (no shared state): uniform in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Checks J s against central differences of `f` along s, the transpose identity
/// vᵀ(J s) = (vᵀJ) s, and that a seed on one station moves only that station's unknowns.
///
/// Tolerance of the difference, per unknown i: with ε = 1e-6 and seeds of each known's own
/// scale, the truncation error of a central difference is ε²/6 |f_i'''| (≈ 1e-12 of the
/// derivative's scale for these smooth right-hand sides), and rounding adds ≈ 2 u |f_i| / (2ε)
/// = 1.1e-10 |f_i| (u = 2^-53) — so |J s − FD|_i ≤ 1e-6 |J s|_i + 1e-8 |f_i| + 1e-12 holds
/// with a margin of > 50 for a correct Jacobian, and a wrong term (a missing dependency, a
/// wrong sign or factor) is orders of magnitude larger. The transpose identity is exact up
/// to the rounding of two sums of products: 1e-12 relative to the sums of magnitudes.
fn check_derivatives(
    h: &Host3,
    unknowns: &[VR],
    knowns: &[VR],
    scales: &[f64],
    eval: &dyn Fn(&[f64]) -> Vec<f64>,
    base: &[f64],
    what: &str,
) {
    let n = h.n;
    let mut rng = Lcg(0x5eed_0013);
    let seed: Vec<f64> = scales.iter().map(|s| s * rng.next()).collect();
    let (st, js) = h.directional(unknowns, knowns, &seed);
    h.ok(st, &format!("{what}: fmi3GetDirectionalDerivative"));
    let f0 = eval(base);
    let eps = 1e-6;
    let at = |sign: f64| {
        let x: Vec<f64> = base.iter().zip(&seed).map(|(b, s)| b + sign * eps * s).collect();
        eval(&x)
    };
    let (fp, fm) = (at(1.0), at(-1.0));
    eval(base);
    for i in 0..js.len() {
        let fd = (fp[i] - fm[i]) / (2.0 * eps);
        let tol = 1e-6 * js[i].abs() + 1e-8 * f0[i].abs() + 1e-12;
        assert!((js[i] - fd).abs() <= tol, "{what}: unknown element {i}: J s = {} but central difference {fd}", js[i]);
    }
    assert!(js.iter().any(|x| x.abs() > 1e-6), "{what}: J s is all zero: nothing checked");
    // Transpose.
    let v: Vec<f64> = (0..js.len()).map(|_| rng.next()).collect();
    let (st, vj) = h.adjoint(unknowns, knowns, &v);
    h.ok(st, &format!("{what}: fmi3GetAdjointDerivative"));
    let (lhs, rhs) = (dot(&v, &js), dot(&vj, &seed));
    let mag: f64 = v.iter().zip(&js).map(|(a, b)| (a * b).abs()).sum::<f64>() + vj.iter().zip(&seed).map(|(a, b)| (a * b).abs()).sum::<f64>();
    assert!((lhs - rhs).abs() <= 1e-12 * mag, "{what}: vᵀ(J s) = {lhs} but (vᵀJ) s = {rhs}");
    // Block diagonal: a seed on station 1 only.
    let one: Vec<f64> = seed.iter().enumerate().map(|(j, s)| if j % n == 1 { *s } else { 0.0 }).collect();
    let (st, j1) = h.directional(unknowns, knowns, &one);
    h.ok(st, &format!("{what}: fmi3GetDirectionalDerivative, one station"));
    for (i, x) in j1.iter().enumerate() {
        if i % n == 1 {
            assert_eq!(x.to_bits(), js[i].to_bits(), "{what}: station 1's own response depends on the other stations' seeds");
        } else {
            assert_eq!(*x, 0.0, "{what}: a seed on station 1 moves unknown element {i} (station {})", i % n);
        }
    }
}

#[test]
fn model_exchange_directional_and_adjoint_derivatives_at_three_stations() {
    let m = ds();
    let n = 3;
    let h = me_blade(n);
    h.drive(0.1, 0);
    h.to_continuous_time();
    let (states, ders) = state_vrs(m.desc);
    let nx = states.len() * n;
    let mut rng = Lcg(7);
    let x: Vec<f64> = (0..nx).map(|i| 0.3 * rng.next() * m.desc.state_nominals[i / n]).collect();
    h.ok(h.set_states(&x), "fmi3SetContinuousStates");
    let inputs: Vec<VR> = real_inputs(m.desc).map(|v| v.value_reference).collect();
    let (_, u) = h.get_f64(&inputs);
    let mut knowns = states.clone();
    knowns.extend(&inputs);
    let mut base = x.clone();
    base.extend(&u);
    let input_scale = |v: VR| if v == h.vr("velocity") { 10.0 } else { 0.2 };
    let scales: Vec<f64> = (0..nx).map(|i| m.desc.state_nominals[i / n]).chain(inputs.iter().flat_map(|&v| std::iter::repeat_n(input_scale(v), n))).collect();
    let mut unknowns = ders.clone();
    unknowns.extend(["CL", "CM", "CD", "lift", "alpha_eff"].iter().map(|s| h.vr(s)));
    let eval = |b: &[f64]| {
        h.ok(h.set_states(&b[..nx]), "fmi3SetContinuousStates");
        h.ok(h.set_f64(&inputs, &b[nx..]), "fmi3SetFloat64(inputs)");
        let (s, v) = h.get_f64(&unknowns);
        h.ok(s, "fmi3GetFloat64(unknowns)");
        v
    };
    check_derivatives(&h, &unknowns, &knowns, &scales, &eval, &base, "ME d(der, outputs)/d(states, inputs)");
}

#[test]
fn co_simulation_directional_and_adjoint_derivatives_at_three_stations() {
    let h = stepped_blade(3);
    let m = ds();
    let inputs: Vec<VR> = real_inputs(m.desc).map(|v| v.value_reference).collect();
    let (_, u) = h.get_f64(&inputs);
    let input_scale = |v: VR| if v == h.vr("velocity") { 10.0 } else { 0.2 };
    let scales: Vec<f64> = inputs.iter().flat_map(|&v| std::iter::repeat_n(input_scale(v), h.n)).collect();
    let unknowns: Vec<VR> = ["CL", "CM", "CD", "lift", "moment", "drag", "alpha_eff"].iter().map(|s| h.vr(s)).collect();
    let eval = |b: &[f64]| {
        h.ok(h.set_f64(&inputs, b), "fmi3SetFloat64(inputs)");
        let (s, v) = h.get_f64(&unknowns);
        h.ok(s, "fmi3GetFloat64(outputs)");
        v
    };
    check_derivatives(&h, &unknowns, &inputs, &scales, &eval, &u, "CS d outputs/d inputs");
}

// ------------------------------------------------------------------------ threads

#[test]
fn blades_on_four_threads_equal_sequential_bit_for_bit() {
    const BLADES: usize = 8;
    let make = |_i: usize| {
        let mut h = Host3::with_stations(&ds(), Kind::CoSimulation, 4);
        h.n = 4;
        h.init(0.0);
        h
    };
    let reference: Vec<(Vec<Vec<u64>>, Vec<u8>)> = (0..BLADES)
        .map(|i| {
            let h = make(i);
            (h.run(0.0, STEPS, H, i), h.serialize())
        })
        .collect();
    let got: Vec<(usize, Vec<Vec<u64>>, Vec<u8>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4)
            .map(|t| {
                scope.spawn(move || {
                    let mine: Vec<usize> = (0..BLADES).filter(|i| i % 4 == t).collect();
                    let hosts: Vec<Host3> = mine.iter().map(|&i| make(i)).collect();
                    let mut traces = vec![Vec::new(); mine.len()];
                    let mut times = vec![0.0; mine.len()];
                    for _ in 0..STEPS {
                        for (j, h) in hosts.iter().enumerate() {
                            traces[j].extend(h.run(times[j], 1, H, mine[j]));
                            times[j] += H;
                        }
                    }
                    mine.iter().zip(hosts.iter().zip(traces)).map(|(&i, (h, tr))| (i, tr, h.serialize())).collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("a stepping thread panicked")).collect()
    });
    assert_eq!(got.len(), BLADES);
    for (i, trace, bytes) in got {
        assert!(trace == reference[i].0, "blade {i}: differs from the sequential run");
        assert_eq!(bytes, reference[i].1, "blade {i}: final state differs");
    }
}

// ------------------------------------------------------------------------ FMU states, processes

const CHILD: &str = "child_resumes_a_blade_state_from_another_process";
const BEFORE: usize = 150;
const AFTER: usize = 150;

fn encode(trace: &[Vec<u64>], end: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    for row in trace {
        out.extend_from_slice(&(row.len() as u64).to_le_bytes());
        row.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    }
    out.extend_from_slice(end);
    out
}

/// The second process: only active when the parent set the environment.
#[test]
fn child_resumes_a_blade_state_from_another_process() {
    let (Ok(input), Ok(output)) = (std::env::var("DS_FMI3_CHILD_STATE"), std::env::var("DS_FMI3_CHILD_OUT")) else {
        return;
    };
    let bytes = std::fs::read(input).expect("read state");
    let mut h = Host3::with_stations(&ds(), Kind::CoSimulation, 4);
    h.n = 4;
    h.init(0.0);
    h.ok(h.deserialize(&bytes), "deserialize in the child");
    let trace = h.run(BEFORE as f64 * H, AFTER, H, 5);
    std::fs::write(output, encode(&trace, &h.serialize())).expect("write result");
}

#[test]
fn a_serialized_four_station_state_resumes_in_another_process_bit_for_bit() {
    let mut h = Host3::with_stations(&ds(), Kind::CoSimulation, 4);
    h.n = 4;
    h.init(0.0);
    h.run(0.0, BEFORE, H, 5);
    let state = h.serialize();
    let here = encode(&h.run(BEFORE as f64 * H, AFTER, H, 5), &h.serialize());
    let dir = std::env::temp_dir().join(format!("ds-fmi3-processes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (input, output): (PathBuf, PathBuf) = (dir.join("blade.state"), dir.join("blade.out"));
    std::fs::write(&input, &state).unwrap();
    let child = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", CHILD, "--nocapture", "--test-threads=1"])
        .env("DS_FMI3_CHILD_STATE", &input)
        .env("DS_FMI3_CHILD_OUT", &output)
        .output()
        .expect("start the second process");
    assert!(
        child.status.success(),
        "the second process failed ({}):\n{}{}",
        child.status,
        String::from_utf8_lossy(&child.stdout),
        String::from_utf8_lossy(&child.stderr)
    );
    let there = std::fs::read(&output).expect("the second process wrote no result");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(there == here, "the continuation in another process differs");
}

#[test]
fn foreign_and_corrupt_states_are_refused() {
    let h = stepped_blade(4);
    let before = h.serialize();
    // An FMI 2 state of the same model, a truncated FMI 3 state, a state of another size.
    let two = Host::initialized(&ds(), 0.0, None);
    let fmi2_bytes = two.serialize();
    for (what, bytes) in [
        ("an FMI 2 state", fmi2_bytes.clone()),
        ("a truncated state", before[..before.len() / 2].to_vec()),
        ("no bytes", Vec::new()),
        ("a flipped tag", before.iter().enumerate().map(|(i, b)| if i == 0 { b ^ 0xff } else { *b }).collect()),
    ] {
        let st = h.deserialize(&bytes);
        assert_eq!(st, ERROR, "{what}: fmi3DeserializeFMUState returned {st}");
        assert!(h.internal_errors().is_empty());
        assert_eq!(h.serialize(), before, "{what}: the instance changed");
    }
    // A state of 4 stations in a 2-station instance: refused, or taken whole (then the
    // instance has 4 stations and continues as the original); never half of it.
    let mut other = stepped_blade(2);
    match other.deserialize(&before) {
        ERROR => assert!(other.internal_errors().is_empty()),
        OK => {
            assert_eq!(other.get_u64(&[STATIONS]), (OK, vec![4]));
            other.n = 4;
            assert_eq!(other.serialize(), before);
        }
        st => panic!("a 4-station state into 2 stations: status {st}"),
    }
}

// ------------------------------------------------------------------------ random sequences

mod random {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, TestCaseError, TestRunner};

    #[derive(Clone, Debug)]
    pub enum Op {
        EnterConfiguration,
        SetStations(u64),
        ExitConfiguration,
        EnterInit,
        ExitInit,
        Step(f64),
        SetInput(usize, usize, f64),
        SetParameter(usize, f64),
        SaveState,
        RestoreState,
        Terminate,
        Reset,
        Get,
    }

    fn op() -> impl Strategy<Value = Op> {
        let value = prop_oneof![6 => -1.0f64..1.0, 1 => Just(f64::NAN), 1 => Just(f64::INFINITY), 1 => Just(0.0), 1 => Just(-5.0)];
        prop_oneof![
            1 => Just(Op::EnterConfiguration),
            1 => prop_oneof![Just(0u64), 1u64..6, Just(u64::MAX)].prop_map(Op::SetStations),
            1 => Just(Op::ExitConfiguration),
            1 => Just(Op::EnterInit),
            1 => Just(Op::ExitInit),
            6 => prop_oneof![4 => Just(H), 1 => Just(-H), 1 => Just(0.0), 1 => Just(f64::NAN)].prop_map(Op::Step),
            6 => (0usize..8, 0usize..6, value.clone()).prop_map(|(i, s, v)| Op::SetInput(i, s, v)),
            1 => (0usize..4, value).prop_map(|(i, v)| Op::SetParameter(i, v)),
            1 => Just(Op::SaveState),
            1 => Just(Op::RestoreState),
            1 => Just(Op::Terminate),
            1 => Just(Op::Reset),
            2 => Just(Op::Get),
        ]
    }

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Mode {
        Instantiated,
        Configuration,
        Initialization,
        Step,
        Terminated,
    }

    /// One sequence: the expected FMI 3 mode is tracked; lifecycle calls must succeed exactly
    /// where the standard allows them; a refused value changes nothing; no panic; every
    /// output read with OK is finite.
    fn run(ops: &[Op]) -> Result<(), TestCaseError> {
        let m = ds();
        let mut h = Host3::new(&m, Kind::CoSimulation);
        let (mut mode, mut t, mut n_config) = (Mode::Instantiated, 0.0, 1usize);
        let mut saved: Option<(fmi3FMUState, Vec<u8>, f64)> = None;
        let inputs: Vec<VR> = real_inputs(m.desc).map(|v| v.value_reference).collect();
        let params = ["air_density", "speed_of_sound", "mach_number", "lift_a0"].map(|n| h.vr(n));
        for op in ops {
            let snapshot = (mode == Mode::Step).then(|| h.serialize());
            let st = match *op {
                Op::EnterConfiguration => {
                    // Reconfiguration Mode needs a tunable structural parameter: stations is fixed.
                    let st = h.enter_configuration_mode();
                    if mode == Mode::Instantiated {
                        prop_assert_eq!(st, OK);
                        mode = Mode::Configuration;
                    } else {
                        prop_assert_eq!(st, ERROR);
                    }
                    st
                }
                Op::SetStations(k) => {
                    let st = h.set_u64(&[STATIONS], &[k]);
                    if mode == Mode::Configuration && (1..=5).contains(&k) {
                        prop_assert_eq!(st, OK);
                        n_config = k as usize;
                    } else if mode != Mode::Configuration || k == 0 {
                        prop_assert_eq!(st, ERROR);
                    }
                    st
                }
                Op::ExitConfiguration => {
                    let st = h.exit_configuration_mode();
                    if mode == Mode::Configuration {
                        prop_assert_eq!(st, OK);
                        mode = Mode::Instantiated;
                        h.n = n_config;
                    } else {
                        prop_assert_eq!(st, ERROR);
                    }
                    st
                }
                Op::EnterInit => {
                    let st = h.enter_initialization_mode(t);
                    if mode == Mode::Instantiated {
                        prop_assert!(st == OK || st == ERROR, "status {}", st);
                        if st == OK {
                            mode = Mode::Initialization;
                        }
                    } else {
                        prop_assert_eq!(st, ERROR);
                    }
                    st
                }
                Op::ExitInit => {
                    let st = h.exit_initialization_mode();
                    if mode == Mode::Initialization {
                        prop_assert!(st == OK || st == ERROR, "status {}", st);
                        if st == OK {
                            mode = Mode::Step;
                        }
                    } else {
                        prop_assert_eq!(st, ERROR);
                    }
                    st
                }
                Op::Step(dt) => {
                    let r = h.step(t, dt);
                    if mode != Mode::Step || dt.is_nan() || dt <= 0.0 {
                        prop_assert_eq!(r.0, ERROR);
                    } else if r.0 == OK {
                        prop_assert_eq!((r.1, r.2, r.3, r.4), (false, false, false, t + dt));
                        t += dt;
                    }
                    r.0
                }
                Op::SetInput(i, s, v) => {
                    let vr = inputs[i];
                    let (_, mut cur) = h.get_f64(&[vr]);
                    let k = s % cur.len().max(1);
                    if cur.is_empty() {
                        continue;
                    }
                    cur[k] = if v.is_finite() && inputs[i] == h.vr("velocity") { 99.0 + 50.0 * v } else { v };
                    h.set_f64(&[vr], &cur)
                }
                Op::SetParameter(i, v) => h.set_f64(&[params[i]], &[1.0 + v]),
                Op::SaveState => {
                    if let Some((mut s, _, _)) = saved.take() {
                        h.ok(h.free_state(&mut s), "fmi3FreeFMUState");
                    }
                    if mode == Mode::Step {
                        let mut s = std::ptr::null_mut();
                        h.ok(h.get_state(&mut s), "fmi3GetFMUState");
                        saved = Some((s, h.serialize(), t));
                    }
                    OK
                }
                Op::RestoreState => match &saved {
                    Some((s, bytes, t_saved)) if mode == Mode::Step => {
                        h.ok(h.set_state(*s), "fmi3SetFMUState");
                        prop_assert_eq!(&h.serialize(), bytes, "fmi3SetFMUState restores exactly");
                        t = *t_saved;
                        OK
                    }
                    _ => OK,
                },
                Op::Terminate => {
                    let st = h.terminate();
                    if mode == Mode::Step {
                        prop_assert_eq!(st, OK);
                    }
                    if st == OK {
                        mode = Mode::Terminated;
                    }
                    st
                }
                Op::Reset => {
                    let st = h.reset();
                    prop_assert_eq!(st, OK);
                    mode = Mode::Instantiated;
                    t = 0.0;
                    n_config = 1;
                    h.n = 1;
                    if let Some((mut s, _, _)) = saved.take() {
                        h.ok(h.free_state(&mut s), "fmi3FreeFMUState");
                    }
                    st
                }
                Op::Get => {
                    let (st, v) = h.get_f64(&[h.vr("CL"), h.vr("CM"), h.vr("CD")]);
                    if mode == Mode::Step {
                        // Refused only with a message (e.g. a Mach number the airfoil data do not cover).
                        prop_assert!(st == OK || (st == ERROR && h.last_error().is_some()), "status {}", st);
                    }
                    if st == OK || st == WARNING {
                        prop_assert!(v.iter().all(|x| x.is_finite()), "non-finite output with OK: {:?}", v);
                    }
                    st
                }
            };
            prop_assert!(h.internal_errors().is_empty(), "panic at the C boundary: {:?}", h.internal_errors());
            if st == ERROR {
                if let Some(before) = snapshot {
                    prop_assert_eq!(h.serialize(), before, "{:?} refused, yet the instance changed", op);
                }
            }
        }
        if let Some((mut s, _, _)) = saved.take() {
            h.ok(h.free_state(&mut s), "fmi3FreeFMUState");
        }
        Ok(())
    }

    #[test]
    fn random_call_sequences_never_crash_and_keep_the_state_consistent() {
        let full = std::env::var("DYNAMIC_STALL_FULL").is_ok_and(|v| v == "1");
        let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(if full { 2000 } else { 128 });
        let mut runner = TestRunner::new(Config { cases, failure_persistence: None, ..Config::default() });
        runner
            .run(&proptest::collection::vec(op(), 1..60), |ops| run(&ops))
            .unwrap_or_else(|e| panic!("{e}"));
    }
}
