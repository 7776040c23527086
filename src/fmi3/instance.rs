//! One FMI 3.0 instance: the FMI 3.0 state machine around N stations, each one FMI 2.0 model
//! instance (the same [`Model`] code), so that a blade of N stations equals N FMI 2.0 instances
//! bit for bit. Safe Rust on Rust values; `exports.rs` turns the C pointers into slices.
//!
//! Array layout: element k of every array variable is station k; in the flat value arrays of
//! fmi3Get/Set the variables come in the order of the value references, each with its N
//! elements contiguous (scalars take one). Continuous states, derivatives, nominals and event
//! indicators are variable-major the same way: x1[0..N], x2[0..N], ...

use super::types::fmi3Status::{self, *};
use crate::fmi2::logger::{CallLog, Logger, LOG_ALL};
use crate::fmi2::types::fmi2Status;
use crate::fmi_common::{self, Envelope, Phase};
use crate::model::{
    Description, Environment, Fmi3Description, Interface, Model, ModelError, VarType, Variable,
};
use crate::state_codec::{Reader, Writer, STATE_VERSION};
use std::ffi::CString;

/// The states of the FMI 3.0 state machine (section 3.2, Model Exchange; 4.2, Co-Simulation)
/// that these FMUs can be in, as bits of a mask.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum MachineState {
    Instantiated = 1 << 0,
    ConfigurationMode = 1 << 1,
    InitializationMode = 1 << 2,
    EventMode = 1 << 3,
    ContinuousTimeMode = 1 << 4,
    StepMode = 1 << 5,
    Terminated = 1 << 6,
    Error = 1 << 7,
    Fatal = 1 << 8,
}

impl MachineState {
    const ALL: [MachineState; 9] = [
        Self::Instantiated,
        Self::ConfigurationMode,
        Self::InitializationMode,
        Self::EventMode,
        Self::ContinuousTimeMode,
        Self::StepMode,
        Self::Terminated,
        Self::Error,
        Self::Fatal,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::Instantiated => "Instantiated",
            Self::ConfigurationMode => "ConfigurationMode",
            Self::InitializationMode => "InitializationMode",
            Self::EventMode => "EventMode",
            Self::ContinuousTimeMode => "ContinuousTimeMode",
            Self::StepMode => "StepMode",
            Self::Terminated => "Terminated",
            Self::Error => "Error",
            Self::Fatal => "Fatal",
        }
    }

    fn code(self) -> u32 {
        self as u32
    }

    fn from_code(c: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.code() == c)
    }

    fn belongs_to(self, interface: Interface) -> bool {
        match self {
            Self::StepMode => interface == Interface::CoSimulation,
            Self::EventMode | Self::ContinuousTimeMode => interface == Interface::ModelExchange,
            _ => true,
        }
    }

    /// The phase that decides which variables may be set.
    fn phase(self) -> Phase {
        match self {
            Self::Instantiated => Phase::Instantiated,
            Self::InitializationMode => Phase::Initialization,
            Self::EventMode | Self::StepMode => Phase::Running,
            Self::ContinuousTimeMode => Phase::ContinuousTime,
            _ => Phase::Other,
        }
    }
}

/// The states each function may be called in (FMI 3.0, the state tables of sections 3.2 and
/// 4.2), and the interfaces it belongs to (the two high bits).
pub mod mask {
    use super::MachineState::*;
    pub const CO_SIMULATION: u32 = 1 << 30;
    pub const MODEL_EXCHANGE: u32 = 1 << 31;
    const BOTH: u32 = CO_SIMULATION | MODEL_EXCHANGE;
    const fn m(states: &[super::MachineState]) -> u32 {
        let mut bits = 0;
        let mut i = 0;
        while i < states.len() {
            bits |= states[i] as u32;
            i += 1;
        }
        bits
    }
    pub const ANY_BUT_FATAL: u32 = BOTH
        | m(&[
            Instantiated,
            ConfigurationMode,
            InitializationMode,
            EventMode,
            ContinuousTimeMode,
            StepMode,
            Terminated,
            Error,
        ]);
    pub const SET_DEBUG_LOGGING: u32 = ANY_BUT_FATAL;
    pub const RESET: u32 = ANY_BUT_FATAL;
    pub const ENTER_CONFIGURATION_MODE: u32 = BOTH | m(&[Instantiated]);
    pub const EXIT_CONFIGURATION_MODE: u32 = BOTH | m(&[ConfigurationMode]);
    pub const ENTER_INITIALIZATION_MODE: u32 = BOTH | m(&[Instantiated]);
    pub const EXIT_INITIALIZATION_MODE: u32 = BOTH | m(&[InitializationMode]);
    pub const TERMINATE: u32 = BOTH | m(&[EventMode, ContinuousTimeMode, StepMode]);
    pub const GET: u32 = BOTH
        | m(&[ConfigurationMode, InitializationMode, EventMode, ContinuousTimeMode, StepMode, Terminated, Error]);
    /// Which variables may be set in which of these states is checked per variable.
    pub const SET: u32 =
        BOTH | m(&[Instantiated, ConfigurationMode, InitializationMode, EventMode, ContinuousTimeMode, StepMode]);
    pub const FMU_STATE: u32 = BOTH
        | m(&[Instantiated, InitializationMode, EventMode, ContinuousTimeMode, StepMode, Terminated, Error]);
    pub const DERIVATIVES_OF_VARIABLES: u32 =
        BOTH | m(&[InitializationMode, EventMode, ContinuousTimeMode, StepMode, Terminated]);
    pub const DEPENDENCIES: u32 = ANY_BUT_FATAL;
    /// Functions of features these FMUs do not declare (clocks, binaries, intervals,
    /// Scheduled Execution): refused with a message in any state.
    pub const UNSUPPORTED: u32 = ANY_BUT_FATAL;
    // Model Exchange.
    pub const ENTER_EVENT_MODE: u32 = MODEL_EXCHANGE | m(&[EventMode, ContinuousTimeMode]);
    pub const UPDATE_DISCRETE_STATES: u32 = MODEL_EXCHANGE | m(&[EventMode]);
    pub const ENTER_CONTINUOUS_TIME_MODE: u32 = MODEL_EXCHANGE | m(&[EventMode]);
    pub const COMPLETED_INTEGRATOR_STEP: u32 = MODEL_EXCHANGE | m(&[ContinuousTimeMode]);
    pub const SET_TIME: u32 = MODEL_EXCHANGE | m(&[EventMode, ContinuousTimeMode]);
    pub const SET_CONTINUOUS_STATES: u32 = MODEL_EXCHANGE | m(&[ContinuousTimeMode]);
    pub const GET_EVENT_INDICATORS: u32 =
        MODEL_EXCHANGE | m(&[InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error]);
    pub const GET_CONTINUOUS_STATES: u32 = GET_EVENT_INDICATORS;
    pub const GET_DERIVATIVES: u32 = MODEL_EXCHANGE | m(&[EventMode, ContinuousTimeMode, Terminated, Error]);
    pub const GET_NOMINALS: u32 =
        MODEL_EXCHANGE | m(&[Instantiated, EventMode, ContinuousTimeMode, Terminated, Error]);
    pub const GET_NUMBER_OF: u32 = MODEL_EXCHANGE
        | m(&[Instantiated, InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error]);
    // Co-Simulation.
    pub const ENTER_STEP_MODE: u32 = CO_SIMULATION | m(&[EventMode]);
    pub const DO_STEP: u32 = CO_SIMULATION | m(&[StepMode]);
    pub const GET_OUTPUT_DERIVATIVES: u32 = CO_SIMULATION | m(&[StepMode, Terminated, Error]);
}

const fn interface_bit(interface: Interface) -> u32 {
    match interface {
        Interface::CoSimulation => mask::CO_SIMULATION,
        Interface::ModelExchange => mask::MODEL_EXCHANGE,
    }
}

/// The FMI 3.0 variable types (the accessor functions `fmi3Get/Set<Type>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fmi3Type {
    Float32,
    Float64,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Boolean,
    String,
    Binary,
    Clock,
}

impl Fmi3Type {
    /// The FMI 3.0 type of an FMI 2.0 variable (Enumeration: accessed as Int64).
    fn of(t: VarType) -> Self {
        match t {
            VarType::Real => Self::Float64,
            VarType::Integer => Self::Int32,
            VarType::Boolean => Self::Boolean,
            VarType::String => Self::String,
            VarType::Enumeration => Self::Int64,
        }
    }
}

/// What a value reference stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Target {
    /// A variable of the FMI 2.0 table (table index).
    Var(usize),
    /// The independent variable `time`.
    Time,
    /// The structural parameter `stations`.
    Stations,
    /// The Float64 variable of event indicator j.
    EventIndicator(usize),
}

/// How many targets of one call [`Instance::resolve_all`] keeps (a host's call names a few
/// variables, each an array over the stations).
const BATCH: usize = 16;

/// The targets of the value references of one call, resolved once.
struct Resolved {
    ty: Fmi3Type,
    first: [Target; BATCH],
}

impl Resolved {
    #[inline]
    fn new(ty: Fmi3Type) -> Self {
        Self { ty, first: [Target::Time; BATCH] }
    }

    /// The target of the `j`-th value reference `vr` of the call (already checked).
    #[inline]
    fn get(&self, instance: &Instance, j: usize, vr: u32) -> Result<Target, String> {
        if j < BATCH {
            Ok(self.first[j])
        } else {
            instance.resolve(self.ty, vr)
        }
    }
}

/// What a value reference of fmi3Get/SetFloat64 stands for when it is a Float64 variable of the
/// table, worked out once per instance ([`Instance::float64`]): the fast path of those calls.
#[derive(Clone, Copy, Debug)]
struct Float64Slot {
    /// The table index, or [`Float64Slot::OTHER`]: anything else (time, an event indicator,
    /// another type, unknown), left to the general path and its messages.
    index: u32,
    /// An array over the stations.
    per_station: bool,
    /// When it may be set and whether the model checks it.
    rule: fmi_common::SetRule,
}

impl Float64Slot {
    const OTHER: u32 = u32::MAX;
}

/// Whether every value is finite, without stopping at the first that is not: no branch per
/// value, so that the compiler checks several at once (a blade's Set passes ≈ 1,000 values).
#[inline]
fn all_finite(xs: &[f64]) -> bool {
    xs.iter().fold(true, |ok, x| ok & x.is_finite())
}

/// The [`Float64Slot`]s of an instance, by value reference: a table variable where
/// [`Instance::resolve`] finds it as a Float64 one.
fn float64_slots(fmi3: &Fmi3Description, set_rules: &[fmi_common::SetRule]) -> Vec<Float64Slot> {
    let d = fmi3.base;
    let other = Float64Slot { index: Float64Slot::OTHER, per_station: false, rule: fmi_common::SetRule::default() };
    let mut slots = Vec::new();
    for v in d.variables.iter().filter(|v| Fmi3Type::of(v.var_type) == Fmi3Type::Float64) {
        let vr = v.value_reference;
        let Some(i) = d.index_of(VarType::Real, vr) else { continue };
        if Fmi3Type::of(d.variables[i].var_type) != Fmi3Type::Float64 {
            continue;
        }
        if slots.len() <= vr as usize {
            slots.resize(vr as usize + 1, other);
        }
        slots[vr as usize] = Float64Slot { index: i as u32, per_station: fmi3.per_station[i], rule: set_rules[i] };
    }
    slots
}

/// fmi3UpdateDiscreteStates' results.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiscreteStatesUpdate {
    pub discrete_states_need_update: bool,
    pub terminate_simulation: bool,
    pub nominals_changed: bool,
    pub values_changed: bool,
    pub next_event_time: Option<f64>,
}


/// Tag and version of the serialized FMI 3.0 FMU state.
/// The FMI 3 state's version is the version of its stations' byte form (`state_codec`), so that
/// a station's fields are read as the version that wrote them.
const ENVELOPE: Envelope = Envelope { magic: b"DSFMU3ST", version: STATE_VERSION, oldest: STATE_VERSION };

pub use crate::fmi2::saved_states::SavedState;
use crate::fmi2::saved_states::{self, StateOwner};

type Outcome = Result<fmi3Status, String>;

pub struct Instance {
    pub logger: Logger,
    pub state: MachineState,
    interface: Interface,
    fmi3: &'static Fmi3Description,
    description: &'static Description,
    /// One model per station (at least one).
    stations: Vec<Box<dyn Model>>,
    /// The value of `stations` set in Configuration Mode, applied when it ends.
    configured_stations: u64,
    environment: Environment,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    /// Strings handed out by fmi3GetString stay valid until the next call.
    string_buffers: Vec<CString>,
    /// FMU states handed out by this instance and not freed yet (freed with it).
    pub saved_states: Vec<*mut SavedState>,
    /// The stations' states before a call that changes several of them (copies, reused; not
    /// for the steps of a model that stages them, [`Model::stage_step`]).
    undo: Vec<Box<dyn Model>>,
    /// Per table index: when it may be set and whether the model checks it ([`fmi_common::SetRule`]).
    set_rules: Vec<fmi_common::SetRule>,
    /// Per value reference up to the largest Float64 one: the table variable it is, if it is a
    /// Float64 one ([`Float64Slot`]), so that fmi3Get/SetFloat64 resolve each by one load.
    float64: Vec<Float64Slot>,
    /// Per-station work arrays (reused).
    scratch: Vec<f64>,
}

impl Instance {
    pub fn new(
        model: Box<dyn Model>,
        fmi3: &'static Fmi3Description,
        logger: Logger,
        environment: Environment,
        interface: Interface,
    ) -> Self {
        let mut model = model;
        if interface == Interface::ModelExchange {
            model.set_model_exchange();
        }
        let set_rules = fmi_common::set_rules(&*model);
        let float64 = float64_slots(fmi3, &set_rules);
        Self {
            logger,
            state: MachineState::Instantiated,
            interface,
            fmi3,
            description: fmi3.base,
            stations: vec![model],
            configured_stations: 1,
            environment,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            string_buffers: Vec::new(),
            saved_states: Vec::new(),
            undo: Vec::new(),
            set_rules,
            float64,
            scratch: Vec::new(),
        }
    }

    /// Checks the state mask; on an illegal call logs which function in which state.
    #[inline]
    pub fn allowed(&self, function: &str, mask: u32) -> bool {
        if self.state.code() & mask != 0 && interface_bit(self.interface) & mask != 0 {
            return true;
        }
        self.refuse_call(function, mask);
        false
    }

    #[cold]
    #[inline(never)]
    fn refuse_call(&self, function: &str, mask: u32) {
        let other = interface_bit(self.interface) & mask == 0;
        self.logger.error(&fmi_common::illegal_call(function, "FMI 3.0", self.interface, other, self.state.name()));
    }

    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// Maps an outcome to the status returned to the host; errors are logged here, once.
    pub fn finish(&self, function: &str, outcome: Outcome) -> fmi3Status {
        match outcome {
            Ok(status) => {
                if self.logger.all_enabled() {
                    self.logger.log(fmi2Status::fmi2OK, LOG_ALL, &format!("{function}: {status:?}"));
                }
                status
            }
            Err(message) => {
                self.logger.error(&format!("{function}: {message}"));
                fmi3Error
            }
        }
    }

    fn variables(&self) -> &'static [Variable] {
        self.description.variables
    }

    /// The number of stations (the size of every array variable).
    pub fn n(&self) -> usize {
        self.stations.len()
    }

    // ---------------------------------------------------------------- value references

    /// What `vr` is, and its FMI 3.0 type.
    #[inline]
    fn target_of(&self, vr: u32) -> Option<(Target, Fmi3Type)> {
        let d = self.description;
        for t in [VarType::Real, VarType::Integer, VarType::Boolean, VarType::String] {
            if let Some(i) = d.index_of(t, vr) {
                return Some((Target::Var(i), Fmi3Type::of(d.variables[i].var_type)));
            }
        }
        if vr == self.fmi3.time_vr {
            return Some((Target::Time, Fmi3Type::Float64));
        }
        if Some(vr) == self.fmi3.stations_vr {
            return Some((Target::Stations, Fmi3Type::UInt64));
        }
        self.fmi3.event_indicators.iter().position(|(v, _)| *v == vr).map(|j| (Target::EventIndicator(j), Fmi3Type::Float64))
    }

    fn target_name(&self, t: Target) -> &'static str {
        match t {
            Target::Var(i) => self.variables()[i].name,
            Target::Time => "time",
            Target::Stations => "stations",
            Target::EventIndicator(j) => self.fmi3.event_indicators[j].1,
        }
    }

    /// The target of `vr` if it is a variable of type `ty`, or a message that says what it is.
    /// One look-up in the table of `ty`'s accessor; the other kinds of targets, and the message,
    /// out of line.
    #[inline]
    fn resolve(&self, ty: Fmi3Type, vr: u32) -> Result<Target, String> {
        let accessor = match ty {
            Fmi3Type::Float64 => Some(VarType::Real),
            Fmi3Type::Int32 | Fmi3Type::Int64 => Some(VarType::Integer),
            Fmi3Type::Boolean => Some(VarType::Boolean),
            Fmi3Type::String => Some(VarType::String),
            _ => None,
        };
        if let Some(i) = accessor.and_then(|a| self.description.index_of(a, vr)) {
            if Fmi3Type::of(self.variables()[i].var_type) == ty {
                return Ok(Target::Var(i));
            }
        }
        self.resolve_other(ty, vr)
    }

    /// [`Self::resolve`] for any target: `time`, `stations`, the event indicators, or a message.
    #[cold]
    #[inline(never)]
    fn resolve_other(&self, ty: Fmi3Type, vr: u32) -> Result<Target, String> {
        match self.target_of(vr) {
            Some((t, actual)) if actual == ty => Ok(t),
            Some((t, actual)) => Err(format!(
                "value reference {vr} is {} ({actual:?}), not one of the {ty:?} variables",
                self.target_name(t)
            )),
            None => Err(format!("unknown value reference {vr} for {ty:?} variables")),
        }
    }

    /// The number of values of a target: N for arrays, 1 for scalars.
    #[inline]
    fn size(&self, t: Target) -> usize {
        match t {
            Target::Var(i) if self.fmi3.per_station[i] => self.n(),
            Target::EventIndicator(_) => self.n(),
            _ => 1,
        }
    }

    /// Checks that every value reference is a `ty` variable and that `n_values` is the sum of
    /// their sizes; keeps the targets of the first [`BATCH`] in `found` (on the caller's stack:
    /// no list is allocated per call; callers resolve any beyond again, [`Resolved::get`]).
    #[inline]
    fn resolve_all(&self, found: &mut Resolved, vrs: &[u32], n_values: usize) -> Result<(), String> {
        let ty = found.ty;
        let mut needed = 0;
        for (j, &vr) in vrs.iter().enumerate() {
            let t = self.resolve(ty, vr)?;
            if j < BATCH {
                found.first[j] = t;
            }
            needed += self.size(t);
        }
        if needed != n_values {
            return Err(format!(
                "nValues = {n_values}, but the {} value references need {needed} values (stations = {})",
                vrs.len(),
                self.n()
            ));
        }
        Ok(())
    }

    /// Refuses any value reference for a type none of whose variables exist here.
    pub fn no_variables_of(&self, ty: Fmi3Type, vrs: &[u32]) -> Outcome {
        match vrs.first() {
            None => Ok(fmi3OK),
            Some(&vr) => self.resolve(ty, vr).map(|_| fmi3OK),
        }
    }

    // ---------------------------------------------------------------- getters

    pub fn get_float64(&mut self, vrs: &[u32], out: &mut [f64]) -> Outcome {
        if let Some(outcome) = self.get_float64_fast(vrs, out) {
            return outcome;
        }
        self.get_float64_general(vrs, out)
    }

    /// The table slot of `vr` if it is a Float64 variable of the table.
    #[inline]
    fn float64_var(&self, vr: u32) -> Option<Float64Slot> {
        self.float64.get(vr as usize).copied().filter(|s| s.index != Float64Slot::OTHER)
    }

    /// fmi3GetFloat64 when every value reference is a Float64 variable of the table and
    /// `out` has their size: resolved by [`Self::float64`], read as the general path reads them
    /// (same order, same messages). `None`: the general path decides (and words any refusal).
    #[inline]
    fn get_float64_fast(&mut self, vrs: &[u32], out: &mut [f64]) -> Option<Outcome> {
        let n = self.n();
        let mut needed = 0;
        for &vr in vrs {
            let s = self.float64_var(vr)?;
            needed += if s.per_station { n } else { 1 };
        }
        if needed != out.len() {
            return None;
        }
        let mut at = 0;
        for &vr in vrs {
            let s = self.float64_var(vr)?;
            let i = s.index as usize;
            let size = if s.per_station { n } else { 1 };
            for (k, (slot, m)) in out[at..at + size].iter_mut().zip(self.stations.iter_mut()).enumerate() {
                match m.get_real(i) {
                    Ok(x) if x.is_finite() => *slot = x,
                    Ok(x) => return Some(Err(self.non_finite(i, k, x))),
                    Err(e) => return Some(Err(self.at_station(k, e))),
                }
            }
            at += size;
        }
        Some(Ok(fmi3OK))
    }

    /// fmi3GetFloat64 for any value references (time, event indicators, refusals).
    fn get_float64_general(&mut self, vrs: &[u32], out: &mut [f64]) -> Outcome {
        let mut found = Resolved::new(Fmi3Type::Float64);
        self.resolve_all(&mut found, vrs, out.len())?;
        let mut at = 0;
        for (j, &vr) in vrs.iter().enumerate() {
            let t = found.get(self, j, vr)?;
            let size = self.size(t);
            let slots = &mut out[at..at + size];
            at += size;
            match t {
                Target::Time => slots[0] = self.time,
                Target::Var(i) => {
                    for (k, (slot, m)) in slots.iter_mut().zip(self.stations.iter_mut()).enumerate() {
                        match m.get_real(i) {
                            Ok(x) if x.is_finite() => *slot = x,
                            Ok(x) => return Err(self.non_finite(i, k, x)),
                            Err(e) => return Err(self.at_station(k, e)),
                        }
                    }
                }
                Target::EventIndicator(j) => {
                    let ni = self.description.number_of_event_indicators;
                    let mut z = std::mem::take(&mut self.scratch);
                    z.resize(ni, 0.0);
                    for (k, slot) in slots.iter_mut().enumerate() {
                        if let Err(e) = self.stations[k].event_indicators(&mut z) {
                            self.scratch = z;
                            return Err(self.at_station(k, e));
                        }
                        *slot = z[j];
                    }
                    self.scratch = z;
                }
                Target::Stations => unreachable!("stations is UInt64"),
            }
        }
        Ok(fmi3OK)
    }

    pub fn get_int32(&mut self, vrs: &[u32], out: &mut [i32]) -> Outcome {
        self.get_each(Fmi3Type::Int32, vrs, out, |m, i| m.get_integer(i))
    }

    pub fn get_int64(&mut self, vrs: &[u32], out: &mut [i64]) -> Outcome {
        self.get_each(Fmi3Type::Int64, vrs, out, |m, i| m.get_integer(i).map(i64::from))
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Outcome {
        self.get_each(Fmi3Type::Boolean, vrs, out, |m, i| m.get_boolean(i))
    }

    pub fn get_uint64(&mut self, vrs: &[u32], out: &mut [u64]) -> Outcome {
        self.resolve_all(&mut Resolved::new(Fmi3Type::UInt64), vrs, out.len())?;
        // The only UInt64 variable is `stations`: in Configuration Mode the value being set.
        let n = if self.state == MachineState::ConfigurationMode { self.configured_stations } else { self.n() as u64 };
        out.iter_mut().for_each(|x| *x = n);
        Ok(fmi3OK)
    }

    /// Returns C strings that stay valid until the next fmi3GetString on this instance.
    pub fn get_string(&mut self, vrs: &[u32], n_values: usize) -> Result<&[CString], String> {
        let mut found = Resolved::new(Fmi3Type::String);
        self.resolve_all(&mut found, vrs, n_values)?;
        self.string_buffers.clear();
        for (j, &vr) in vrs.iter().enumerate() {
            let t = found.get(self, j, vr)?;
            let Target::Var(i) = t else { unreachable!("strings are table variables") };
            for k in 0..self.size(t) {
                let s = self.stations[k].get_string(i).map_err(|e| e.0)?;
                self.string_buffers.push(CString::new(s.replace('\0', "")).unwrap_or_default());
            }
        }
        Ok(&self.string_buffers)
    }

    /// Reads table variables station by station into `out`.
    fn get_each<T>(
        &mut self,
        ty: Fmi3Type,
        vrs: &[u32],
        out: &mut [T],
        get: impl Fn(&mut dyn Model, usize) -> Result<T, ModelError>,
    ) -> Outcome {
        let mut found = Resolved::new(ty);
        self.resolve_all(&mut found, vrs, out.len())?;
        let mut at = 0;
        for (j, &vr) in vrs.iter().enumerate() {
            let t = found.get(self, j, vr)?;
            let Target::Var(i) = t else { unreachable!("only table variables have this type") };
            for k in 0..self.size(t) {
                out[at] = get(&mut *self.stations[k], i).map_err(|e| self.at_station(k, e))?;
                at += 1;
            }
        }
        Ok(fmi3OK)
    }

    #[cold]
    #[inline(never)]
    fn non_finite(&self, i: usize, k: usize, x: f64) -> String {
        format!("{}{} = {x}: the model produced a non-finite value", self.variables()[i].name, self.element(k))
    }

    /// `[k]` for arrays of more than one station, nothing otherwise (for messages).
    fn element(&self, k: usize) -> String {
        if self.n() > 1 {
            format!("[{k}]")
        } else {
            String::new()
        }
    }

    /// A model's error, with the station named when there are several.
    fn at_station(&self, k: usize, e: ModelError) -> String {
        if self.n() > 1 {
            format!("station {k}: {}", e.0)
        } else {
            e.0
        }
    }

    // ---------------------------------------------------------------- setters

    /// Sets several values atomically: every value of every station is checked first, then
    /// all are applied. A scalar (shared) parameter is checked against, and set in, every station.
    /// `accepted(self, i, xs)` says whether the values `xs` of variable `i` pass without asking
    /// the model (Float64: finite, and [`Model::checks_real`] false); the others are checked per
    /// station with `check`, which gives the message.
    fn set_values<T: Copy + std::fmt::Display>(
        &mut self,
        ty: Fmi3Type,
        vrs: &[u32],
        values: &[T],
        accepted: impl Fn(&Self, usize, &[T]) -> bool,
        check: impl Fn(&dyn Model, &Variable, usize, T, bool) -> Result<(), String>,
        apply: impl Fn(&mut dyn Model, usize, T),
    ) -> Outcome {
        let mut found = Resolved::new(ty);
        self.resolve_all(&mut found, vrs, values.len())?;
        let phase = self.state.phase();
        let n = self.n();
        let mut at = 0;
        for (j, &vr) in vrs.iter().enumerate() {
            let t = found.get(self, j, vr)?;
            let Target::Var(i) = t else {
                return Err(format!("{} cannot be set: it is not an input or a parameter", self.target_name(t)));
            };
            let v = &self.variables()[i];
            let rule = self.set_rules[i];
            if !rule.settable_in(phase) {
                return Err(format!("{} = {}: {}", v.name, values[at], fmi_common::not_settable(v, self.state.name())));
            }
            let size = self.size(t);
            if !accepted(self, i, &values[at..at + size]) {
                let per_station = self.fmi3.per_station[i];
                for k in 0..n {
                    let value = values[if per_station { at + k } else { at }];
                    check(&*self.stations[k], v, i, value, rule.model_checks)
                        .map_err(|e| if per_station && n > 1 { format!("station {k}: {e}") } else { e })?;
                }
            }
            at += size;
        }
        let mut at = 0;
        for (j, &vr) in vrs.iter().enumerate() {
            let Ok(Target::Var(i)) = found.get(self, j, vr) else { continue };
            if self.fmi3.per_station[i] {
                for (m, &x) in self.stations.iter_mut().zip(&values[at..at + n]) {
                    apply(&mut **m, i, x);
                }
                at += n;
            } else {
                for m in self.stations.iter_mut() {
                    apply(&mut **m, i, values[at]);
                }
                at += 1;
            }
        }
        Ok(fmi3OK)
    }

    pub fn set_float64(&mut self, vrs: &[u32], values: &[f64]) -> Outcome {
        if self.set_float64_fast(vrs, values) {
            return Ok(fmi3OK);
        }
        self.set_values(
            Fmi3Type::Float64,
            vrs,
            values,
            |s, i, xs| !s.set_rules[i].model_checks && xs.iter().all(|x| x.is_finite()),
            fmi_common::check_real,
            |m, i, x| m.set_real(i, x),
        )
    }

    /// fmi3SetFloat64 when every value reference is a Float64 variable of the table that may be
    /// set now and that the model does not check, every value is finite and `values` has their
    /// size: then the general path ([`Self::set_values`]) would check nothing more and apply
    /// them in this order. Returns false, having set nothing, otherwise (the general path then
    /// decides, with its messages).
    #[inline]
    fn set_float64_fast(&mut self, vrs: &[u32], values: &[f64]) -> bool {
        let n = self.n();
        let phase = self.state.phase();
        let mut needed = 0;
        for &vr in vrs {
            let Some(s) = self.float64_var(vr) else { return false };
            if !s.rule.settable_in(phase) || s.rule.model_checks {
                return false;
            }
            let size = if s.per_station { n } else { 1 };
            match values.get(needed..needed + size) {
                Some(xs) if all_finite(xs) => needed += size,
                _ => return false,
            }
        }
        if needed != values.len() {
            return false;
        }
        let mut at = 0;
        for &vr in vrs {
            let Some(s) = self.float64_var(vr) else { return false };
            let i = s.index as usize;
            if s.per_station {
                for (m, &x) in self.stations.iter_mut().zip(&values[at..at + n]) {
                    m.set_real(i, x);
                }
                at += n;
            } else {
                let x = values[at];
                for m in self.stations.iter_mut() {
                    m.set_real(i, x);
                }
                at += 1;
            }
        }
        true
    }

    pub fn set_int32(&mut self, vrs: &[u32], values: &[i32]) -> Outcome {
        self.set_values(Fmi3Type::Int32, vrs, values, |_, _, _| false, fmi_common::check_integer, |m, i, x| m.set_integer(i, x))
    }

    pub fn set_int64(&mut self, vrs: &[u32], values: &[i64]) -> Outcome {
        self.set_values(
            Fmi3Type::Int64,
            vrs,
            values,
            |_, _, _| false,
            |m, v, i, x, checks| {
                let x32 = i32::try_from(x).map_err(|_| format!("{} = {x}: not one of the enumeration's items", v.name))?;
                fmi_common::check_integer(m, v, i, x32, checks)
            },
            |m, i, x| m.set_integer(i, x as i32),
        )
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Outcome {
        self.set_values(Fmi3Type::Boolean, vrs, values, |_, _, _| false, |m, _, i, x, _| m.check_boolean(i, x).map_err(|e| e.0), |m, i, x| {
            m.set_boolean(i, x)
        })
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Outcome {
        self.set_values(Fmi3Type::String, vrs, values, |_, _, _| false, |m, _, i, x, _| m.check_string(i, x).map_err(|e| e.0), |m, i, x| {
            m.set_string(i, x)
        })
    }

    /// fmi3SetUInt64: the structural parameter `stations`, in Configuration Mode only.
    pub fn set_uint64(&mut self, vrs: &[u32], values: &[u64]) -> Outcome {
        self.resolve_all(&mut Resolved::new(Fmi3Type::UInt64), vrs, values.len())?;
        for &x in values {
            if self.state != MachineState::ConfigurationMode {
                return Err(format!(
                    "stations = {x}: the structural parameter cannot be set in state {}; call fmi3EnterConfigurationMode first",
                    self.state.name()
                ));
            }
            if !(1..=self.fmi3.max_stations).contains(&x) {
                return Err(format!("stations = {x}: must be between 1 and {}", self.fmi3.max_stations));
            }
        }
        if let Some(&x) = values.last() {
            self.configured_stations = x;
        }
        Ok(fmi3OK)
    }

    // ---------------------------------------------------------------- configuration

    pub fn enter_configuration_mode(&mut self) -> Outcome {
        if self.fmi3.stations_vr.is_none() {
            return Err(format!("{} has no structural parameters", self.description.model_identifier));
        }
        self.configured_stations = self.n() as u64;
        self.state = MachineState::ConfigurationMode;
        Ok(fmi3OK)
    }

    /// fmi3ExitConfigurationMode: the instance gets `stations` stations, each a copy of the
    /// first (the values set so far apply to every station).
    pub fn exit_configuration_mode(&mut self) -> Outcome {
        let n = self.configured_stations as usize;
        self.resize(n)?;
        self.state = MachineState::Instantiated;
        Ok(fmi3OK)
    }

    /// A new model of this FMU for this interface.
    fn new_model(&self) -> Result<Box<dyn Model>, String> {
        let mut m = crate::models::create(self.description.guid)
            .ok_or_else(|| format!("no model for {}", self.description.model_identifier))?;
        if self.interface == Interface::ModelExchange {
            m.set_model_exchange();
        }
        Ok(m)
    }

    fn resize(&mut self, n: usize) -> Result<(), String> {
        if n < self.n() {
            self.stations.truncate(n);
            return Ok(());
        }
        let mut first = Writer::default();
        self.stations[0].save(&mut first);
        let mut more = Vec::with_capacity(n - self.n());
        for _ in self.n()..n {
            let mut m = self.new_model()?;
            m.restore(&mut Reader::new(&first.bytes)).map_err(|e| e.0)?;
            more.push(m);
        }
        self.stations.extend(more);
        Ok(())
    }

    // ---------------------------------------------------------------- all stations at once

    /// Runs `f` on every station; if station k fails after stations 0..k changed, those are
    /// put back, so that the instance keeps its last good state (a model leaves itself
    /// unchanged when it fails). The previous states are copies kept in `undo` (allocated once,
    /// then overwritten in place); with one station there is nothing to keep. Returns whether
    /// any station warned.
    fn every_station(
        &mut self,
        mut f: impl FnMut(&mut dyn Model, &mut CallLog<'_>) -> Result<(), ModelError>,
    ) -> Result<bool, String> {
        let n = self.n();
        let mut log = CallLog { logger: &self.logger, warned: false };
        for k in 0..n {
            // Station k's state before the call, unless it is the last (its own failure leaves
            // it unchanged, and no later station can fail).
            if k + 1 < n {
                if k < self.undo.len() {
                    let copied = self.undo[k].copy_from(&*self.stations[k]);
                    debug_assert!(copied, "every station is a model of the same type");
                } else {
                    self.undo.push(self.stations[k].clone_model());
                }
            }
            if let Err(e) = f(&mut *self.stations[k], &mut log) {
                for j in 0..k {
                    std::mem::swap(&mut self.stations[j], &mut self.undo[j]);
                }
                return Err(if n > 1 { format!("station {k}: {}", e.0) } else { e.0 });
            }
        }
        Ok(log.warned)
    }

    /// Every station steps from `t` by `h`, all or none, in two phases: each station stages its
    /// step ([`Model::stage_step`]: computed and checked, nothing changed); if station k fails,
    /// the stages of stations 0..k are dropped and no station has changed; otherwise every
    /// station commits, logging what its step logs. A model that does not stage is stepped by
    /// [`Self::every_station`] with copies to undo. Returns whether any station warned.
    fn step_every_station(&mut self, t: f64, h: f64) -> Result<bool, String> {
        let n = self.n();
        for k in 0..n {
            match self.stations[k].stage_step(t, h) {
                Ok(true) => {}
                Ok(false) => {
                    for m in &mut self.stations[..k] {
                        m.discard_staged();
                    }
                    return self.every_station(|m, log| m.do_step(t, h, log));
                }
                Err(e) => {
                    for m in &mut self.stations[..k] {
                        m.discard_staged();
                    }
                    return Err(self.at_station(k, e));
                }
            }
        }
        let mut log = CallLog { logger: &self.logger, warned: false };
        for m in &mut self.stations {
            m.commit_staged(&mut log);
        }
        Ok(log.warned)
    }

    // ---------------------------------------------------------------- life cycle

    pub fn enter_initialization_mode(&mut self, start_time: f64, stop_time: Option<f64>) -> Outcome {
        fmi_common::check_experiment(start_time, stop_time)?;
        let env = self.environment.clone();
        let warned = self.every_station(|m, log| m.enter_initialization(start_time, &env, log))?;
        self.start_time = start_time;
        self.stop_time = stop_time;
        self.time = start_time;
        self.state = MachineState::InitializationMode;
        Ok(if warned { fmi3Warning } else { fmi3OK })
    }

    pub fn exit_initialization_mode(&mut self) -> Outcome {
        let warned = self.every_station(|m, log| m.exit_initialization(log))?;
        self.time = self.start_time;
        self.state = match self.interface {
            Interface::CoSimulation => MachineState::StepMode,
            // FMI 3.0 section 3.2: initialization ends in Event Mode.
            Interface::ModelExchange => MachineState::EventMode,
        };
        Ok(if warned { fmi3Warning } else { fmi3OK })
    }

    pub fn terminate(&mut self) -> Outcome {
        self.state = MachineState::Terminated;
        Ok(fmi3OK)
    }

    /// fmi3Reset: one station with the start values, as after instantiation.
    pub fn reset(&mut self) -> Outcome {
        self.stations.truncate(1);
        self.stations[0].reset();
        self.configured_stations = 1;
        self.start_time = 0.0;
        self.stop_time = None;
        self.time = 0.0;
        self.state = MachineState::Instantiated;
        Ok(fmi3OK)
    }

    // ---------------------------------------------------------------- Co-Simulation

    /// fmi3DoStep: every station steps from `t` to `t + h`; all or none.
    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome {
        fmi_common::check_step(t, h, self.time, self.stop_time, "fmi3EnterInitializationMode")?;
        let now = self.time;
        let warned = self.step_every_station(now, h).map_err(|e| format!("step from t = {t} s by {h} s: {e}"))?;
        self.time = t + h;
        Ok(if warned { fmi3Warning } else { fmi3OK })
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    // ---------------------------------------------------------------- Model Exchange

    pub fn enter_event_mode(&mut self) -> Outcome {
        self.state = MachineState::EventMode;
        Ok(fmi3OK)
    }

    pub fn enter_continuous_time_mode(&mut self) -> Outcome {
        self.state = MachineState::ContinuousTimeMode;
        Ok(fmi3OK)
    }

    /// fmi3UpdateDiscreteStates: every station's modes from the present time, inputs and
    /// states. They depend on nothing the update changes, so one call converges.
    pub fn update_discrete_states(&mut self) -> Result<(fmi3Status, DiscreteStatesUpdate), String> {
        let time = self.time;
        let warned = self
            .every_station(|m, log| m.update_discrete_states(log).map(|_| ()))
            .map_err(|e| format!("at t = {time} s: {e}"))?;
        Ok((if warned { fmi3Warning } else { fmi3OK }, DiscreteStatesUpdate::default()))
    }

    pub fn set_time(&mut self, t: f64) -> Outcome {
        if !t.is_finite() {
            return Err(format!("time = {t}: not a finite number"));
        }
        self.time = t;
        for m in &mut self.stations {
            m.set_time(t);
        }
        Ok(fmi3OK)
    }

    /// The number of continuous states of the instance: per station times N.
    pub fn number_of_states(&self) -> usize {
        self.description.states.len() * self.n()
    }

    pub fn number_of_event_indicators(&self) -> usize {
        self.description.number_of_event_indicators * self.n()
    }

    fn check_states_len(&self, what: &str, n: usize) -> Result<(), String> {
        let nx = self.number_of_states();
        if n != nx {
            return Err(format!(
                "{what}: nContinuousStates = {n}, but the instance has {nx} continuous states ({} per station, stations = {})",
                self.description.states.len(),
                self.n()
            ));
        }
        Ok(())
    }

    /// Gathers a per-station quantity of `per` values into the variable-major layout.
    fn gather(
        &mut self,
        out: &mut [f64],
        per: usize,
        mut f: impl FnMut(&mut dyn Model, &mut [f64]) -> Result<(), ModelError>,
    ) -> Result<(), String> {
        let n = self.n();
        let mut buf = std::mem::take(&mut self.scratch);
        buf.resize(per, 0.0);
        for k in 0..n {
            if let Err(e) = f(&mut *self.stations[k], &mut buf) {
                self.scratch = buf;
                return Err(self.at_station(k, e));
            }
            for (s, &x) in buf.iter().enumerate() {
                out[s * n + k] = x;
            }
        }
        self.scratch = buf;
        Ok(())
    }

    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> Outcome {
        self.check_states_len("continuousStates", x.len())?;
        let per = self.description.states.len();
        self.gather(x, per, |m, b| {
            m.continuous_states(b);
            Ok(())
        })?;
        Ok(fmi3OK)
    }

    pub fn get_nominals(&mut self, x: &mut [f64]) -> Outcome {
        self.check_states_len("nominals", x.len())?;
        let per = self.description.states.len();
        self.gather(x, per, |m, b| {
            m.nominals(b);
            Ok(())
        })?;
        Ok(fmi3OK)
    }

    pub fn set_continuous_states(&mut self, x: &[f64]) -> Outcome {
        self.check_states_len("continuousStates", x.len())?;
        let n = self.n();
        if let Some(p) = x.iter().position(|v| !v.is_finite()) {
            let name = self.variables()[self.description.states[p / n]].name;
            return Err(format!(
                "continuousStates[{p}] ({name}{}) = {}: not a finite number; the states are unchanged",
                self.element(p % n),
                x[p]
            ));
        }
        let per = self.description.states.len();
        let mut buf = std::mem::take(&mut self.scratch);
        buf.resize(per, 0.0);
        for (k, m) in self.stations.iter_mut().enumerate() {
            for (s, b) in buf.iter_mut().enumerate() {
                *b = x[s * n + k];
            }
            m.set_continuous_states(&buf);
        }
        self.scratch = buf;
        Ok(fmi3OK)
    }

    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> Outcome {
        self.check_states_len("derivatives", dx.len())?;
        let per = self.description.states.len();
        let time = self.time;
        self.gather(dx, per, |m, b| m.derivatives(b)).map_err(|e| format!("at t = {time} s: {e}"))?;
        let n = self.n();
        if let Some(p) = dx.iter().position(|v| !v.is_finite()) {
            let name = self.variables()[self.description.derivatives[p / n]].name;
            return Err(format!(
                "{name}{} = {} at t = {} s: the model produced a non-finite derivative",
                self.element(p % n),
                dx[p],
                self.time
            ));
        }
        Ok(fmi3OK)
    }

    pub fn get_event_indicators(&mut self, z: &mut [f64]) -> Outcome {
        let ni = self.number_of_event_indicators();
        if z.len() != ni {
            return Err(format!(
                "nEventIndicators = {}, but the instance has {ni} event indicators ({} per station, stations = {})",
                z.len(),
                self.description.number_of_event_indicators,
                self.n()
            ));
        }
        let per = self.description.number_of_event_indicators;
        let time = self.time;
        self.gather(z, per, |m, b| m.event_indicators(b)).map_err(|e| format!("at t = {time} s: {e}"))?;
        Ok(fmi3OK)
    }

    // ---------------------------------------------------------------- derivatives of variables

    /// Resolves the value references of a directional or adjoint derivative to Real table
    /// variables that are arrays over the stations (or scalars of a one-station instance).
    fn real_arrays(&self, what: &str, vrs: &[u32]) -> Result<Vec<usize>, String> {
        vrs.iter()
            .map(|&vr| match self.resolve(Fmi3Type::Float64, vr)? {
                Target::Var(i) if self.fmi3.per_station[i] || self.n() == 1 => Ok(i),
                t => Err(format!("{what}: {} is not an unknown or a known of this interface", self.target_name(t))),
            })
            .collect()
    }

    /// fmi3GetDirectionalDerivative: block diagonal over the stations, each block the station's
    /// exact derivative (`Model::directional_derivative`). `seed` has N values per known,
    /// `sensitivity` N per unknown, variable-major.
    pub fn get_directional_derivative(
        &mut self,
        unknown: &[u32],
        known: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> Outcome {
        let (unknowns, knowns) = self.derivative_arguments(unknown, known, false, seed, sensitivity.len())?;
        let n = self.n();
        let mut s = vec![0.0; knowns.len()];
        let mut o = vec![0.0; unknowns.len()];
        for k in 0..n {
            for (j, x) in s.iter_mut().enumerate() {
                *x = seed[j * n + k];
            }
            self.stations[k].directional_derivative(&unknowns, &knowns, &s, &mut o).map_err(|e| self.at_station(k, e))?;
            for (i, &x) in o.iter().enumerate() {
                sensitivity[i * n + k] = x;
            }
        }
        self.check_finite_sensitivity(&unknowns, sensitivity)
    }

    /// fmi3GetAdjointDerivative: `sensitivity = seedᵀ J` (N values per known), from the same exact
    /// per-station Jacobian, one column per known.
    pub fn get_adjoint_derivative(
        &mut self,
        unknown: &[u32],
        known: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> Outcome {
        let (unknowns, knowns) = self.derivative_arguments(unknown, known, true, seed, sensitivity.len())?;
        let n = self.n();
        let mut column = vec![0.0; unknowns.len()];
        let one = [1.0];
        for k in 0..n {
            for (j, &kn) in knowns.iter().enumerate() {
                self.stations[k]
                    .directional_derivative(&unknowns, &[kn], &one, &mut column)
                    .map_err(|e| self.at_station(k, e))?;
                sensitivity[j * n + k] = column.iter().enumerate().map(|(i, &c)| seed[i * n + k] * c).sum();
            }
        }
        self.check_finite_sensitivity(&knowns, sensitivity)
    }

    /// The table indices of the unknowns and knowns of a directional (`adjoint` false: the seed
    /// goes with the knowns) or adjoint derivative (the seed goes with the unknowns), the lengths
    /// of the seed and the sensitivity checked, every seed value finite.
    fn derivative_arguments(
        &self,
        unknown: &[u32],
        known: &[u32],
        adjoint: bool,
        seed: &[f64],
        n_sensitivity: usize,
    ) -> Result<(Vec<usize>, Vec<usize>), String> {
        let unknowns = self.real_arrays("unknowns", unknown)?;
        let knowns = self.real_arrays("knowns", known)?;
        let n = self.n();
        let (seeded, sensed) = if adjoint { (&unknowns, &knowns) } else { (&knowns, &unknowns) };
        let (seed_count, sense_count) = if adjoint { ("nUnknowns", "nKnowns") } else { ("nKnowns", "nUnknowns") };
        for (what, len, vars, count) in
            [("nSeed", seed.len(), seeded.len(), seed_count), ("nSensitivity", n_sensitivity, sensed.len(), sense_count)]
        {
            let need = vars * n;
            if len != need {
                return Err(format!("{what} = {len}, but {count} = {vars} with stations = {n} needs {need}"));
            }
        }
        if let Some(p) = seed.iter().position(|v| !v.is_finite()) {
            let name = self.variables()[seeded[p / n]].name;
            return Err(format!("seed[{p}] = {} (for {name}{}): not a finite number", seed[p], self.element(p % n)));
        }
        Ok((unknowns, knowns))
    }

    fn check_finite_sensitivity(&self, vars: &[usize], out: &[f64]) -> Outcome {
        let n = self.n();
        if let Some(p) = out.iter().position(|v| !v.is_finite()) {
            let name = self.variables()[vars[p / n]].name;
            return Err(format!(
                "the derivative for {name}{} = {}: the model produced a non-finite value",
                self.element(p % n),
                out[p]
            ));
        }
        Ok(fmi3OK)
    }

    // ---------------------------------------------------------------- FMU state

    /// Serializes the instance: envelope, layer values, the number of stations, each station's state.
    pub fn save(&self) -> SavedState {
        let mut w = ENVELOPE.begin(self.description.guid);
        let machine = match (self.state, self.interface) {
            (MachineState::Error, Interface::CoSimulation) => MachineState::StepMode,
            (MachineState::Error, Interface::ModelExchange) => MachineState::EventMode,
            (s, _) => s,
        };
        w.u32(machine.code());
        w.f64(self.start_time);
        w.bool(self.stop_time.is_some());
        w.f64(self.stop_time.unwrap_or(0.0));
        w.f64(self.time);
        w.u64(self.n() as u64);
        let mut station = Writer::default();
        for m in &self.stations {
            station.bytes.clear();
            m.save(&mut station);
            w.u64(station.bytes.len() as u64);
            w.bytes.extend_from_slice(&station.bytes);
        }
        SavedState { bytes: ENVELOPE.seal(w) }
    }

    pub fn check_serialized(&self, bytes: &[u8]) -> Result<(), String> {
        ENVELOPE.open(bytes, self.description.guid, self.description.model_identifier).map(|_| ())
    }

    /// Restores a state (its number of stations included); on any error the instance is unchanged.
    pub fn restore(&mut self, saved: &SavedState) -> Outcome {
        let (version, payload) = ENVELOPE.open(&saved.bytes, self.description.guid, self.description.model_identifier)?;
        let mut r = Reader::new(payload);
        let fail = |e: ModelError| e.0;
        let corrupt = |what: String| format!("serialized FMU state is corrupt: {what}");
        let machine = MachineState::from_code(r.u32().map_err(fail)?)
            .filter(|s| !matches!(s, MachineState::Error | MachineState::Fatal | MachineState::ConfigurationMode))
            .ok_or_else(|| corrupt("unknown machine state".into()))?;
        if !machine.belongs_to(self.interface) {
            return Err(format!(
                "the FMU state was saved in state {} by an instance of the other interface; this instance is {:?}",
                machine.name(),
                self.interface
            ));
        }
        let start_time = r.f64().map_err(fail)?;
        let has_stop = r.bool().map_err(fail)?;
        let stop = r.f64().map_err(fail)?;
        let time = r.f64().map_err(fail)?;
        if !(start_time.is_finite() && time.is_finite() && (!has_stop || stop.is_finite())) {
            return Err(corrupt(format!("time = {time}, startTime = {start_time}, stopTime = {stop}")));
        }
        let n = r.u64().map_err(fail)?;
        let max = if self.fmi3.stations_vr.is_some() { self.fmi3.max_stations } else { 1 };
        if !(1..=max).contains(&n) {
            return Err(corrupt(format!("stations = {n}")));
        }
        let mut stations = Vec::with_capacity(n as usize);
        for k in 0..n {
            let len = r.u64().map_err(fail)? as usize;
            if len > r.remaining() {
                return Err(corrupt(format!("station {k} announces {len} bytes, {} remain", r.remaining())));
            }
            let bytes = r.bytes(len).map_err(fail)?;
            let mut m = self.new_model()?;
            m.restore(&mut Reader::with_version(bytes, version)).map_err(|e| corrupt(format!("station {k}: {}", e.0)))?;
            fmi_common::check_restored_values(&mut *m).map_err(|w| corrupt(format!("station {k}: {w}")))?;
            stations.push(m);
        }
        r.finish().map_err(fail)?;
        self.stations = stations;
        self.configured_stations = n;
        self.state = machine;
        self.start_time = start_time;
        self.stop_time = has_stop.then_some(stop);
        self.time = time;
        Ok(fmi3OK)
    }

}

impl StateOwner for Instance {
    fn saved_states(&mut self) -> &mut Vec<*mut SavedState> {
        &mut self.saved_states
    }
    fn save_state(&self) -> SavedState {
        self.save()
    }
    fn restore_state(&mut self, saved: &SavedState) -> Result<(), String> {
        self.restore(saved).map(|_| ())
    }
    fn check_serialized(&self, bytes: &[u8]) -> Result<(), String> {
        Instance::check_serialized(self, bytes)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        saved_states::free_all(&mut self.saved_states);
    }
}
