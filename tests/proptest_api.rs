//! Random call sequences over the C API, for every model of the library: random
//! functions in random order with random values (NaN, ±Inf, ±1e308, zero and negative
//! velocities, huge and negative steps, corrupt and crafted FMU states, NULL pointers).
//!
//! Properties (truth: docs/contract.md, sections "Behaviour", "Errors and logging" and "FMU
//! state"; FMI 2.0 §2.1.3 status codes, §2.1.8 FMU states):
//! 1. nothing crashes and no panic reaches the C boundary (not even a caught one);
//! 2. fmi2GetReal never returns a non-finite value with fmi2OK or fmi2Warning;
//! 3. a call that returns fmi2Error leaves the instance exactly as it was (its serialized
//!    state is unchanged) — its last good state is intact;
//! 4. after an error, fmi2SetFMUstate of a state saved before restores that state exactly,
//!    and a restored instance continues bit-for-bit like a fresh instance deserialized
//!    from the same bytes.
//!
//! Cases: PROPTEST_CASES per model (default 256 within a 20 s budget per model, 5000 when
//! DYNAMIC_STALL_FULL=1, as `scripts/test --full` sets); PROPTEST_RNG_SEED replays a run.

mod host;

use dynamic_stall::fmi2::exports::*;
use dynamic_stall::fmi2::instance::MachineState;
use dynamic_stall::fmi2::types::fmi2Status::*;
use dynamic_stall::fmi2::types::*;
use dynamic_stall::model::{Causality, VarType, Variable};
use host::*;
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A Real value: relative to the variable's own scale, or a raw (possibly hostile) one.
#[derive(Clone, Debug)]
enum Val {
    /// start · (1 + f) (+ f where start is 0): a plausible value.
    Near(f64),
    Raw(f64),
}

fn val() -> impl Strategy<Value = Val> {
    prop_oneof![
        6 => (-0.5f64..0.5).prop_map(Val::Near),
        1 => prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(1e308),
            Just(-1e308),
            Just(0.0),
            Just(-0.0),
            Just(-1.0),
            Just(f64::MIN_POSITIVE),
            Just(1e-300),
            Just(f64::EPSILON),
            proptest::num::f64::ANY,
            -1e3f64..1e3,
        ]
        .prop_map(Val::Raw),
    ]
}

fn resolve(v: &Val, scale: f64) -> f64 {
    match *v {
        Val::Near(f) => {
            if scale == 0.0 {
                f
            } else {
                scale * (1.0 + f)
            }
        }
        Val::Raw(x) => x,
    }
}

/// A communication step size: mostly ordinary, sometimes zero, negative, huge or not a number.
fn step_size() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => (0.1f64..5.0).prop_map(|f| f * H),
        1 => prop_oneof![
            Just(0.0),
            Just(-H),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(1e308),
            Just(1e30),
            Just(1e10),
            Just(1e6),
            Just(f64::MIN_POSITIVE),
            Just(1e-12),
            Just(0.05),
        ],
    ]
}

#[derive(Clone, Debug)]
enum TimeOffset {
    Exact,
    Off(f64),
}

#[derive(Clone, Debug)]
enum Text {
    Plain(String),
    InvalidUtf8,
    Null,
}

#[derive(Clone, Debug)]
enum Op {
    SetReal(Index, Val),
    SetReals(Vec<(Index, Val)>),
    SetInteger(Index, i32),
    SetBoolean(Index, i32),
    SetString(Index, Text),
    GetReals(Vec<Index>),
    GetInteger(Index),
    GetBoolean(Index),
    GetString(Index),
    UnknownReference(u32, u8),
    Setup { start: f64, stop: Option<f64> },
    Enter,
    Exit,
    /// fmi2SetupExperiment(0, no stop) + Enter + Exit, as a host does it.
    Initialize,
    Terminate,
    Reset,
    Drive(u8),
    Step(TimeOffset, f64),
    Save(u8),
    Restore(u8),
    Free(u8),
    SerializeRoundTrip(u8),
    DeserializeMutated { slot: u8, at: Index, xor: u8, fix_checksum: bool },
    InputDerivative(Index, i32, Val),
    DebugLogging(bool, Option<Index>),
    Status(u8),
    CancelStep,
    Directional,
    NullArguments(u8),
}

fn op() -> impl Strategy<Value = Op> {
    let int_value = prop_oneof![4 => 0i32..5, 1 => any::<i32>()];
    prop_oneof![
        10 => (any::<Index>(), val()).prop_map(|(i, v)| Op::SetReal(i, v)),
        2 => prop::collection::vec((any::<Index>(), val()), 0..4).prop_map(Op::SetReals),
        2 => (any::<Index>(), int_value).prop_map(|(i, v)| Op::SetInteger(i, v)),
        1 => (any::<Index>(), prop_oneof![Just(0), Just(1), any::<i32>()]).prop_map(|(i, v)| Op::SetBoolean(i, v)),
        1 => (any::<Index>(), prop_oneof![
            3 => "[ -~]{0,40}".prop_map(Text::Plain),
            1 => Just(Text::InvalidUtf8),
            1 => Just(Text::Null)
        ])
            .prop_map(|(i, t)| Op::SetString(i, t)),
        4 => prop::collection::vec(any::<Index>(), 0..6).prop_map(Op::GetReals),
        1 => any::<Index>().prop_map(Op::GetInteger),
        1 => any::<Index>().prop_map(Op::GetBoolean),
        1 => any::<Index>().prop_map(Op::GetString),
        1 => (any::<u32>(), 0u8..4).prop_map(|(vr, k)| Op::UnknownReference(vr, k)),
        2 => (prop_oneof![4 => Just(0.0), 1 => -10.0f64..10.0, 1 => Just(f64::NAN)],
              prop::option::of(prop_oneof![0.0f64..2.0, Just(f64::NAN), Just(-1.0)]))
            .prop_map(|(start, stop)| Op::Setup { start, stop }),
        2 => Just(Op::Enter),
        2 => Just(Op::Exit),
        6 => Just(Op::Initialize),
        1 => Just(Op::Terminate),
        1 => Just(Op::Reset),
        6 => any::<u8>().prop_map(Op::Drive),
        24 => (prop_oneof![
            8 => Just(TimeOffset::Exact),
            1 => prop_oneof![Just(H), Just(-H), Just(1e-3), Just(f64::NAN), Just(1e300)].prop_map(TimeOffset::Off)
        ], step_size())
            .prop_map(|(o, h)| Op::Step(o, h)),
        3 => (0u8..3).prop_map(Op::Save),
        3 => (0u8..3).prop_map(Op::Restore),
        1 => (0u8..3).prop_map(Op::Free),
        1 => (0u8..3).prop_map(Op::SerializeRoundTrip),
        2 => ((0u8..3), any::<Index>(), 1u8..=255, any::<bool>())
            .prop_map(|(slot, at, xor, fix_checksum)| Op::DeserializeMutated { slot, at, xor, fix_checksum }),
        1 => (any::<Index>(), -1i32..4, val()).prop_map(|(i, o, v)| Op::InputDerivative(i, o, v)),
        1 => (any::<bool>(), prop::option::of(any::<Index>())).prop_map(|(on, c)| Op::DebugLogging(on, c)),
        1 => (0u8..6).prop_map(Op::Status),
        1 => Just(Op::CancelStep),
        1 => Just(Op::Directional),
        1 => (0u8..8).prop_map(Op::NullArguments),
    ]
}

/// An FMU state held by the test: the handle, and its bytes when it was saved.
struct Slot {
    state: fmi2FMUstate,
    bytes: Vec<u8>,
}

struct Run<'a> {
    host: Host,
    slots: [Option<Slot>; 3],
    /// The last slot saved, for recovery after an error.
    last_saved: Option<usize>,
    reals: Vec<&'a Variable>,
    ints: Vec<&'a Variable>,
    bools: Vec<&'a Variable>,
    strings: Vec<&'a Variable>,
    inputs: Vec<&'a Variable>,
    calls: usize,
    errors: usize,
    steps: usize,
    recoveries: usize,
    /// The switches of logStatusError and logAll, as fmi2SetDebugLogging sets them (an
    /// error message is sent when either is on): on with categories → exactly those on.
    error_switch: bool,
    all_switch: bool,
}

/// What one model's run of sequences did (for docs/reliability.md).
#[derive(Default)]
struct Tally {
    sequences: AtomicUsize,
    calls: AtomicUsize,
    errors: AtomicUsize,
    steps: AtomicUsize,
    recoveries: AtomicUsize,
    cut_short: AtomicUsize,
}

/// Wall-clock budget of one sequence.
const SEQUENCE_BUDGET: std::time::Duration = std::time::Duration::from_secs(2);

fn pick<'a>(vs: &[&'a Variable], i: &Index) -> Option<&'a Variable> {
    (!vs.is_empty()).then(|| vs[i.index(vs.len())])
}

fn fail(msg: String) -> TestCaseError {
    TestCaseError::fail(msg)
}

impl<'a> Run<'a> {
    fn new(m: &'a ModelInfo) -> Self {
        let d = m.desc;
        let of = |t: VarType| d.variables.iter().filter(|v| v.var_type == t).collect::<Vec<_>>();
        let mut ints = of(VarType::Integer);
        ints.extend(of(VarType::Enumeration));
        Run {
            host: Host::new(m),
            slots: [None, None, None],
            last_saved: None,
            reals: of(VarType::Real),
            ints,
            bools: of(VarType::Boolean),
            strings: of(VarType::String),
            inputs: d.variables.iter().filter(|v| v.causality == Causality::Input && v.var_type == VarType::Real).collect(),
            calls: 0,
            errors: 0,
            steps: 0,
            recoveries: 0,
            error_switch: true,
            all_switch: false,
        }
    }

    fn c(&self) -> fmi2Component {
        self.host.c()
    }

    /// The instance's time if fmi2GetRealStatus answers, else 0.
    fn now(&self) -> f64 {
        let mut t = 0.0;
        if matches!(self.host.machine_state(), MachineState::StepComplete | MachineState::Terminated) {
            // SAFETY: the component is live; `t` is one writable Real.
            let _ = unsafe { fmi2GetRealStatus(self.c(), FMI2_LAST_SUCCESSFUL_TIME, &mut t) };
        }
        t
    }

    fn scale(&self, v: &Variable) -> f64 {
        let (s, x) = if self.host.machine_state() == MachineState::Instantiated {
            (fmi2Error, 0.0)
        } else {
            self.host.get_real_vr(v.value_reference)
        };
        if s == fmi2OK && x.is_finite() {
            x
        } else {
            start_real(v)
        }
    }

    fn check_reals(&self, vrs: &[u32], values: &[f64], status: fmi2Status) -> Result<(), TestCaseError> {
        if matches!(status, fmi2OK | fmi2Warning) {
            for (vr, x) in vrs.iter().zip(values) {
                if !x.is_finite() {
                    return Err(fail(format!("fmi2GetReal(vr {vr}) = {x} with {status:?}")));
                }
            }
        }
        Ok(())
    }

    /// One operation. Every raw call below passes the live component `c` (or NULL, in
    /// NullArguments) and arrays of the length passed with them, or NULL where that is
    /// what is tested (checked and refused by the FMU); strings are NUL-terminated; FMU
    /// states are NULL or ones this instance made and has not freed (the slots).
    fn apply(&mut self, op: &Op) -> Result<fmi2Status, TestCaseError> {
        let c = self.c();
        Ok(match op {
            Op::SetReal(i, v) => match pick(&self.reals, i) {
                Some(var) => {
                    let x = resolve(v, self.scale(var));
                    self.host.set_real_vr(var.value_reference, x)
                }
                None => fmi2OK,
            },
            Op::SetReals(list) => {
                if self.reals.is_empty() {
                    return Ok(fmi2OK);
                }
                let mut vrs = Vec::new();
                let mut xs = Vec::new();
                for (i, v) in list {
                    let var = pick(&self.reals, i).unwrap();
                    vrs.push(var.value_reference);
                    xs.push(resolve(v, self.scale(var)));
                }
                // SAFETY: `vrs` and `xs` have vrs.len() elements.
                unsafe { fmi2SetReal(c, vrs.as_ptr(), vrs.len(), xs.as_ptr()) }
            }
            Op::SetInteger(i, x) => pick(&self.ints, i).map_or(fmi2OK, |v| self.host.set_int_vr(v.value_reference, *x)),
            // SAFETY: one value reference, one value (nvr = 1).
            Op::SetBoolean(i, x) => pick(&self.bools, i).map_or(fmi2OK, |v| unsafe { fmi2SetBoolean(c, &v.value_reference, 1, x) }),
            Op::SetString(i, t) => match pick(&self.strings, i) {
                Some(v) => match t {
                    Text::Plain(s) => self.host.set_string_vr(v.value_reference, s),
                    Text::InvalidUtf8 => {
                        let bytes = [b'a', 0xc3, 0x28, 0];
                        let p = bytes.as_ptr() as fmi2String;
                        // SAFETY: one value reference, one NUL-terminated (not UTF-8) string.
                        unsafe { fmi2SetString(c, &v.value_reference, 1, &p) }
                    }
                    Text::Null => {
                        let p: fmi2String = null();
                        // SAFETY: one value reference, one string that is NULL (refused).
                        unsafe { fmi2SetString(c, &v.value_reference, 1, &p) }
                    }
                },
                None => fmi2OK,
            },
            Op::GetReals(list) => {
                if self.reals.is_empty() {
                    return Ok(fmi2OK);
                }
                let vrs: Vec<u32> = list.iter().map(|i| pick(&self.reals, i).unwrap().value_reference).collect();
                let mut xs = vec![f64::NAN; vrs.len()];
                // SAFETY: `vrs` and `xs` have vrs.len() elements.
                let s = unsafe { fmi2GetReal(c, vrs.as_ptr(), vrs.len(), xs.as_mut_ptr()) };
                self.check_reals(&vrs, &xs, s)?;
                s
            }
            Op::GetInteger(i) => pick(&self.ints, i).map_or(fmi2OK, |v| self.host.get_int_vr(v.value_reference).0),
            Op::GetBoolean(i) => match pick(&self.bools, i) {
                Some(v) => {
                    let (s, b) = self.host.get_bool_vr(v.value_reference);
                    if s == fmi2OK && b != FMI2_TRUE && b != FMI2_FALSE {
                        return Err(fail(format!("fmi2GetBoolean({}) = {b}", v.name)));
                    }
                    s
                }
                None => fmi2OK,
            },
            Op::GetString(i) => pick(&self.strings, i).map_or(fmi2OK, |v| self.host.get_string_vr(v.value_reference).0),
            Op::UnknownReference(vr, kind) => {
                let vr = 100_000 + vr % 1_000_000;
                let (mut x, mut n) = (0.0, 0);
                // SAFETY: one value reference and one value each (nvr = 1).
                unsafe { match kind {
                    0 => fmi2GetReal(c, &vr, 1, &mut x),
                    1 => fmi2SetReal(c, &vr, 1, &x),
                    2 => fmi2GetInteger(c, &vr, 1, &mut n),
                    _ => fmi2SetBoolean(c, &vr, 1, &n),
                } }
            }
            Op::Setup { start, stop } => self.host.setup_experiment(None, *start, *stop),
            Op::Enter => self.host.enter_initialization_mode(),
            Op::Exit => self.host.exit_initialization_mode(),
            Op::Initialize => unreachable!("expanded by step_op"),
            Op::Terminate => self.host.terminate(),
            Op::Reset => self.host.reset(),
            Op::Drive(k) => {
                let t = self.now();
                let mut status = fmi2OK;
                for v in &self.inputs {
                    status = status.max(self.host.set_real_vr(v.value_reference, drive_value(v, t, *k as usize % 8)));
                }
                status
            }
            Op::Step(offset, h) => {
                let t = self.now();
                let t = match offset {
                    TimeOffset::Exact => t,
                    TimeOffset::Off(d) => t + d,
                };
                self.host.step(t, *h)
            }
            Op::Save(k) => {
                let k = *k as usize;
                let mut s = self.slots[k].as_ref().map_or(null_mut(), |s| s.state);
                let st = self.host.get_fmu_state(&mut s);
                if st == fmi2OK {
                    let bytes = self.host.serialize_state(s);
                    self.slots[k] = Some(Slot { state: s, bytes });
                    self.last_saved = Some(k);
                }
                st
            }
            Op::Restore(k) => match &self.slots[*k as usize] {
                Some(s) => self.host.set_fmu_state(s.state),
                None => fmi2OK,
            },
            Op::Free(k) => match self.slots[*k as usize].take() {
                Some(mut s) => {
                    if self.last_saved == Some(*k as usize) {
                        self.last_saved = None;
                    }
                    self.host.free_fmu_state(&mut s.state)
                }
                None => fmi2OK,
            },
            Op::SerializeRoundTrip(k) => match &self.slots[*k as usize] {
                Some(s) => {
                    let bytes = self.host.serialize_state(s.state);
                    if bytes != s.bytes {
                        return Err(fail("a held FMU state serialized differently later".into()));
                    }
                    let (st, mut copy) = self.host.deserialize_state(&bytes);
                    if st != fmi2OK {
                        return Err(fail(format!("its own serialized state refused: {:?}", self.host.last_error())));
                    }
                    if self.host.serialize_state(copy) != s.bytes {
                        return Err(fail("deserialized copy differs".into()));
                    }
                    self.host.free_fmu_state(&mut copy)
                }
                None => fmi2OK,
            },
            Op::DeserializeMutated { slot, at, xor, fix_checksum } => match &self.slots[*slot as usize] {
                Some(s) => {
                    let mut bytes = s.bytes.clone();
                    let n = bytes.len();
                    bytes[at.index(n)] ^= xor;
                    if *fix_checksum && n > 8 {
                        let sum = dynamic_stall::state_codec::checksum(&bytes[..n - 8]);
                        bytes[n - 8..].copy_from_slice(&sum.to_le_bytes());
                    }
                    let (st, mut p) = self.host.deserialize_state(&bytes);
                    if st == fmi2OK {
                        // A mutation the envelope cannot see: setting it must be refused or
                        // give an instance that still obeys every property.
                        let set = self.host.set_fmu_state(p);
                        self.host.free_fmu_state(&mut p);
                        set
                    } else {
                        st
                    }
                }
                None => fmi2OK,
            },
            Op::InputDerivative(i, order, v) => match pick(&self.inputs, i) {
                Some(var) => {
                    let x = resolve(v, 1.0);
                    // SAFETY: one value reference, one order, one value (nvr = 1).
                    unsafe { fmi2SetRealInputDerivatives(c, &var.value_reference, 1, order, &x) }
                }
                None => fmi2OK,
            },
            Op::DebugLogging(on, category) => match category {
                None => {
                    let st = self.host.set_debug_logging(*on, &[]);
                    if st == fmi2OK {
                        (self.error_switch, self.all_switch) = (*on, *on);
                    }
                    st
                }
                Some(i) => {
                    let names = ["logAll", "logEvents", "logStatusWarning", "logStatusError", "noSuchCategory"];
                    let chosen = names[i.index(names.len())];
                    let st = self.host.set_debug_logging(*on, &[chosen]);
                    if st == fmi2OK {
                        let (error, all) = (chosen == "logStatusError", chosen == "logAll");
                        if *on {
                            (self.error_switch, self.all_switch) = (error, all);
                        } else {
                            self.error_switch &= !error;
                            self.all_switch &= !all;
                        }
                    }
                    st
                }
            },
            Op::Status(kind) => {
                let (mut s, mut x, mut b, mut i, mut p) = (fmi2OK, 0.0, 0, 0, null());
                // SAFETY: each writes one value to a local of its type.
                unsafe { match kind {
                    0 => fmi2GetStatus(c, FMI2_DO_STEP_STATUS, &mut s),
                    1 => fmi2GetRealStatus(c, FMI2_LAST_SUCCESSFUL_TIME, &mut x),
                    2 => fmi2GetBooleanStatus(c, FMI2_TERMINATED, &mut b),
                    3 => fmi2GetIntegerStatus(c, 0, &mut i),
                    4 => fmi2GetStringStatus(c, FMI2_PENDING_STATUS, &mut p),
                    _ => fmi2GetStatus(c, 17, &mut s),
                } }
            }
            Op::CancelStep => self.host.cancel_step(),
            Op::Directional => {
                let (vr, dv, mut out, order) = (1u32, 1.0, 0.0, 1);
                // SAFETY: one value reference, order and value each (n = 1).
                unsafe {
                    fmi2GetDirectionalDerivative(c, &vr, 1, &vr, 1, &dv, &mut out)
                        .max(fmi2GetRealOutputDerivatives(c, &vr, 1, &order, &mut out))
                }
            }
            // SAFETY: the NULL pointers (n > 0) and the NULL component are checked and refused
            // by the FMU: what is tested; no other pointer is passed.
            Op::NullArguments(k) => unsafe { match k {
                0 => fmi2GetReal(c, null(), 3, null_mut()),
                1 => fmi2SetReal(c, null(), 2, null()),
                2 => fmi2GetFMUstate(c, null_mut()),
                3 => fmi2SetFMUstate(c, null_mut()),
                4 => fmi2SerializeFMUstate(c, null_mut(), null_mut(), 10),
                5 => fmi2DeSerializeFMUstate(c, null(), 10, null_mut()),
                6 => fmi2SetString(c, null(), 1, null()),
                _ => fmi2DoStep(null_mut(), 0.0, H, 1),
            } },
        })
    }

    /// The serialized state, or None in a state where it cannot be had (never here).
    fn snapshot(&self) -> Vec<u8> {
        self.host.serialize()
    }

    fn step_op(&mut self, op: &Op, restore_after_error: bool) -> Result<fmi2Status, TestCaseError> {
        if let Op::Initialize = op {
            for part in [Op::Setup { start: 0.0, stop: None }, Op::Enter, Op::Exit] {
                if self.step_op(&part, restore_after_error)? == fmi2Error {
                    break;
                }
            }
            return Ok(fmi2OK);
        }
        let before = self.snapshot();
        self.host.clear();
        let status = self.apply(op)?;
        self.calls += 1;
        let internal = self.host.internal_errors();
        if !internal.is_empty() {
            return Err(fail(format!("a panic was caught at the C boundary: {internal:?}")));
        }
        if status == fmi2Error && !matches!(op, Op::NullArguments(7)) {
            self.errors += 1;
            let after = self.snapshot();
            if after != before {
                return Err(fail(format!("{op:?} returned fmi2Error and changed the instance: {:?}", self.host.messages())));
            }
            if (self.error_switch || self.all_switch) && !self.host.messages().iter().any(|m| m.0 == fmi2Error) {
                return Err(fail(format!("{op:?} returned fmi2Error without a message")));
            }
            if restore_after_error {
                if let Some(k) = self.last_saved {
                    let slot = self.slots[k].as_ref().unwrap();
                    let st = self.host.set_fmu_state(slot.state);
                    if st != fmi2OK {
                        return Err(fail(format!("restoring the last good state failed: {:?}", self.host.messages())));
                    }
                    if self.snapshot() != slot.bytes {
                        return Err(fail("the restored state differs from the saved one".into()));
                    }
                    self.recoveries += 1;
                }
            }
        }
        if matches!(op, Op::Step(..)) && matches!(status, fmi2OK | fmi2Warning) {
            self.steps += 1;
        }
        if !matches!(status, fmi2OK | fmi2Warning | fmi2Error) {
            return Err(fail(format!("{op:?} returned {status:?}")));
        }
        Ok(status)
    }

    /// Property 4: every held state restores exactly and continues like a fresh instance
    /// deserialized from its bytes.
    fn check_held_states(&mut self, m: &ModelInfo, started: std::time::Instant) -> Result<(), TestCaseError> {
        for k in 0..3 {
            let Some(slot) = self.slots[k].as_ref() else { continue };
            let bytes = slot.bytes.clone();
            if self.host.set_fmu_state(slot.state) != fmi2OK {
                return Err(fail(format!("held state {k} no longer restores: {:?}", self.host.messages())));
            }
            if self.snapshot() != bytes {
                return Err(fail(format!("held state {k} restored differently")));
            }
            let other = Host::new(m);
            if other.deserialize(&bytes) != fmi2OK {
                return Err(fail(format!("held state {k} refused by a fresh instance: {:?}", other.messages())));
            }
            if self.host.machine_state() != MachineState::StepComplete || started.elapsed() > 2 * SEQUENCE_BUDGET {
                continue; // the continuation is compared where it is cheap enough
            }
            let mut t = self.now();
            for _ in 0..5 {
                let mut statuses = Vec::new();
                for h in [&self.host, &other] {
                    h.drive(t, 1);
                    statuses.push(h.step(t, H));
                }
                if statuses[0] != statuses[1] {
                    return Err(fail(format!("restored and fresh instances disagree: {statuses:?}")));
                }
                if statuses[0] == fmi2Error {
                    break; // e.g. a parameter the sequence left out of range for stepping
                }
                t += H;
                for v in m.desc.variables.iter().filter(|v| v.var_type == VarType::Real) {
                    let (a, b) = (self.host.get_real_vr(v.value_reference), other.get_real_vr(v.value_reference));
                    if a.0 != b.0 || a.1.to_bits() != b.1.to_bits() {
                        return Err(fail(format!("{} differs after restore: {a:?} vs {b:?}", v.name)));
                    }
                    self.check_reals(&[v.value_reference], &[a.1], a.0)?;
                }
            }
        }
        Ok(())
    }
}

impl Drop for Run<'_> {
    fn drop(&mut self) {
        for s in self.slots.iter_mut().flatten() {
            self.host.free_fmu_state(&mut s.state);
        }
    }
}

fn full() -> bool {
    std::env::var("DYNAMIC_STALL_FULL").is_ok_and(|v| v == "1")
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(if full() { 5000 } else { 256 })
}

/// Wall-clock budget of one model's whole run in the standard suite (none with
/// DYNAMIC_STALL_FULL=1 or an explicit PROPTEST_CASES): sequences after it are skipped
/// and not counted, so a slow machine runs fewer, never longer.
fn run_budget() -> Option<std::time::Duration> {
    (!full() && std::env::var("PROPTEST_CASES").is_err()).then(|| std::time::Duration::from_secs(20))
}

fn random_sequences(model_id: &str) {
    // Every model is served by the library: a model missing from its list is a failure, never a
    // silent pass of the random sequences.
    let m = model(model_id).unwrap_or_else(|| panic!("{model_id} is not served by this library"));
    let config = Config { cases: cases(), failure_persistence: None, max_shrink_iters: 2000, ..Config::default() };
    let mut runner = TestRunner::new(config);
    let initialize = prop_oneof![3 => Just(true), 1 => Just(false)];
    let strategy = (initialize, any::<bool>(), prop::collection::vec(op(), 1..80));
    let tally = Tally::default();
    let run_started = std::time::Instant::now();
    let budget = run_budget();
    let result = runner.run(&strategy, |(initialize, restore_after_error, ops)| {
        if budget.is_some_and(|b| run_started.elapsed() > b) {
            return Ok(());
        }
        let mut run = Run::new(&m);
        if initialize {
            run.host.init(0.0, None);
            run.host.drive(0.0, 0);
        }
        // Hostile parameters can make one step legitimately expensive (up to the FMU's cap
        // of 1e6 substeps): past a time budget the rest of a sequence is not executed.
        let started = std::time::Instant::now();
        for op in &ops {
            if started.elapsed() > SEQUENCE_BUDGET {
                tally.cut_short.fetch_add(1, Ordering::Relaxed);
                break;
            }
            run.step_op(op, restore_after_error)?;
        }
        run.check_held_states(&m, started)?;
        tally.sequences.fetch_add(1, Ordering::Relaxed);
        tally.calls.fetch_add(run.calls, Ordering::Relaxed);
        tally.errors.fetch_add(run.errors, Ordering::Relaxed);
        tally.steps.fetch_add(run.steps, Ordering::Relaxed);
        tally.recoveries.fetch_add(run.recoveries, Ordering::Relaxed);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{model_id}: {e}");
    }
    let n = |a: &AtomicUsize| a.load(Ordering::Relaxed);
    println!(
        "{model_id}: {} random sequences passed (cases {}): {} calls, {} returned fmi2Error, {} successful steps, \
         {} recoveries by fmi2SetFMUstate after an error, {} sequences cut short by the time budget; \
         0 crashes, 0 panics",
        n(&tally.sequences),
        cases(),
        n(&tally.calls),
        n(&tally.errors),
        n(&tally.steps),
        n(&tally.recoveries),
        n(&tally.cut_short)
    );
}

#[test]
fn random_call_sequences_dynamic_stall() {
    random_sequences("DynamicStall");
}

#[test]
fn random_call_sequences_airfoil_section() {
    random_sequences("AirfoilSection");
}

#[test]
fn random_call_sequences_prescribed_motion() {
    random_sequences("PrescribedMotion");
}
