//! One FMU instance as the FMI layer sees it: the standard's state machine, the
//! variable-access rules of FMI 2.0, logging, time keeping and FMU states — around a
//! model that knows none of it. Everything here is safe Rust on Rust values; the C
//! pointers are turned into slices in `exports.rs` before any of it runs.

use super::logger::{CallLog, Logger, LOG_ALL};
use super::types::fmi2Status::{self, *};
use crate::model::{Causality, Description, Environment, Interface, Model, ModelError, VarType, Variable};
use crate::fmi_common::{self, Envelope, Phase};
use crate::state_codec::{Reader, OLDEST_STATE_VERSION, STATE_VERSION};
use std::ffi::CString;

/// The states of the FMI 2.0 state machines — Co-Simulation (section 4.2.4) and Model
/// Exchange (section 3.2.3), sharing the first two and the last three — as bits of a mask.
/// The codes are those of serialized FMU states: the Co-Simulation ones are unchanged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum MachineState {
    Instantiated = 1 << 0,
    InitializationMode = 1 << 1,
    StepComplete = 1 << 2,
    StepFailed = 1 << 3,
    StepCanceled = 1 << 4,
    Terminated = 1 << 5,
    Error = 1 << 6,
    Fatal = 1 << 7,
    /// Model Exchange: Event Mode.
    EventMode = 1 << 8,
    /// Model Exchange: Continuous-Time Mode.
    ContinuousTimeMode = 1 << 9,
}

impl MachineState {
    fn name(self) -> &'static str {
        match self {
            Self::Instantiated => "Instantiated",
            Self::InitializationMode => "InitializationMode",
            Self::StepComplete => "StepComplete",
            Self::StepFailed => "StepFailed",
            Self::StepCanceled => "StepCanceled",
            Self::Terminated => "Terminated",
            Self::Error => "Error",
            Self::Fatal => "Fatal",
            Self::EventMode => "EventMode",
            Self::ContinuousTimeMode => "ContinuousTimeMode",
        }
    }
    fn code(self) -> u32 {
        self as u32
    }
    fn from_code(c: u32) -> Option<Self> {
        [
            Self::Instantiated,
            Self::InitializationMode,
            Self::StepComplete,
            Self::StepFailed,
            Self::StepCanceled,
            Self::Terminated,
            Self::Error,
            Self::Fatal,
            Self::EventMode,
            Self::ContinuousTimeMode,
        ]
        .into_iter()
        .find(|s| s.code() == c)
    }

    /// Whether an instance of `interface` can be in this state.
    fn belongs_to(self, interface: Interface) -> bool {
        use MachineState::*;
        match self {
            StepComplete | StepFailed | StepCanceled => interface == Interface::CoSimulation,
            EventMode | ContinuousTimeMode => interface == Interface::ModelExchange,
            _ => true,
        }
    }
}

/// The bit of a mask that admits instances of `interface` (masks are state bits plus these).
const fn interface_bit(interface: Interface) -> u32 {
    match interface {
        Interface::CoSimulation => mask::CO_SIMULATION,
        Interface::ModelExchange => mask::MODEL_EXCHANGE,
    }
}

/// The states each function may be called in (FMI 2.0: section 4.2.4, Co-Simulation;
/// section 3.2.3, Model Exchange), and the interfaces it belongs to (the two high bits).
pub mod mask {
    use super::MachineState::*;
    /// The function is one of Co-Simulation's (common functions carry both bits).
    pub const CO_SIMULATION: u32 = 1 << 30;
    /// The function is one of Model Exchange's.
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
            InitializationMode,
            StepComplete,
            StepFailed,
            StepCanceled,
            Terminated,
            Error,
            EventMode,
            ContinuousTimeMode,
        ]);
    pub const SET_DEBUG_LOGGING: u32 = ANY_BUT_FATAL;
    pub const FREE_INSTANCE: u32 = ANY_BUT_FATAL | Fatal as u32;
    pub const SETUP_EXPERIMENT: u32 = BOTH | m(&[Instantiated]);
    pub const ENTER_INITIALIZATION_MODE: u32 = BOTH | m(&[Instantiated]);
    pub const EXIT_INITIALIZATION_MODE: u32 = BOTH | m(&[InitializationMode]);
    pub const TERMINATE: u32 = BOTH | m(&[StepComplete, StepFailed, EventMode, ContinuousTimeMode]);
    pub const RESET: u32 = ANY_BUT_FATAL;
    pub const GET: u32 = BOTH
        | m(&[InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error, EventMode, ContinuousTimeMode]);
    /// Which variables may be set in which of these states is checked per variable.
    pub const SET: u32 = BOTH | m(&[Instantiated, InitializationMode, StepComplete, EventMode, ContinuousTimeMode]);
    pub const FMU_STATE: u32 = ANY_BUT_FATAL;
    pub const DIRECTIONAL_DERIVATIVE: u32 = GET;
    pub const SET_REAL_INPUT_DERIVATIVES: u32 = CO_SIMULATION | m(&[Instantiated, InitializationMode, StepComplete]);
    pub const GET_REAL_OUTPUT_DERIVATIVES: u32 =
        CO_SIMULATION | m(&[StepComplete, StepFailed, StepCanceled, Terminated, Error]);
    pub const DO_STEP: u32 = CO_SIMULATION | m(&[StepComplete]);
    /// fmi2CancelStep is only legal while a step is pending, which never happens here.
    pub const CANCEL_STEP: u32 = CO_SIMULATION;
    /// stepComplete, stepInProgress, stepFailed, terminated: not stepCanceled (FMI 2.0, 4.2.4).
    pub const GET_STATUS: u32 = CO_SIMULATION | m(&[StepComplete, StepFailed, Terminated]);
    // Model Exchange, FMI 2.0 section 3.2.3.
    pub const ENTER_EVENT_MODE: u32 = MODEL_EXCHANGE | m(&[EventMode, ContinuousTimeMode]);
    pub const NEW_DISCRETE_STATES: u32 = MODEL_EXCHANGE | m(&[EventMode]);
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
}

/// fmi2EventInfo, as fmi2NewDiscreteStates returns it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: bool,
    pub terminate_simulation: bool,
    pub nominals_of_continuous_states_changed: bool,
    pub values_of_continuous_states_changed: bool,
    /// Never: the model has no time events.
    pub next_event_time: Option<f64>,
}


/// Tag and version of the serialized FMU state.
/// Version 2 (issues 14 and 16) appends DynamicStall's new fields; version 1 still restores.
const ENVELOPE: Envelope = Envelope { magic: b"DSFMU2ST", version: STATE_VERSION, oldest: OLDEST_STATE_VERSION };

pub use super::saved_states::SavedState;
use super::saved_states::{self, StateOwner};

pub struct Instance {
    pub logger: Logger,
    pub state: MachineState,
    /// The interface the host instantiated (fmuType).
    interface: Interface,
    model: Box<dyn Model>,
    /// `model.description()`, kept: it is asked for on every value accessed.
    description: &'static Description,
    environment: Environment,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    /// Strings handed out by fmi2GetString stay valid until the next call.
    string_buffers: Vec<CString>,
    /// FMU states handed out by this instance and not freed yet (freed with it).
    pub saved_states: Vec<*mut SavedState>,
    /// Per table index: when it may be set and whether the model checks it ([`fmi_common::SetRule`]).
    set_rules: Vec<fmi_common::SetRule>,
}

type Outcome = Result<fmi2Status, String>;

impl Instance {
    /// A new instance; for Model Exchange the model is told so here, once.
    pub fn new(mut model: Box<dyn Model>, logger: Logger, environment: Environment, interface: Interface) -> Self {
        if interface == Interface::ModelExchange {
            model.set_model_exchange();
        }
        let set_rules = fmi_common::set_rules(&*model);
        Self {
            logger,
            state: MachineState::Instantiated,
            interface,
            description: model.description(),
            model,
            environment,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            string_buffers: Vec::new(),
            saved_states: Vec::new(),
            set_rules,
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
        self.logger.error(&fmi_common::illegal_call(function, "FMI 2.0", self.interface, other, self.state.name()));
    }

    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// Maps an outcome to the status returned to the host; errors are logged here, once.
    pub fn finish(&self, function: &str, outcome: Outcome) -> fmi2Status {
        match outcome {
            Ok(status) => {
                if self.logger.all_enabled() {
                    self.logger.log(fmi2OK, LOG_ALL, &format!("{function}: {status:?}"));
                }
                status
            }
            Err(message) => {
                self.logger.error(&format!("{function}: {message}"));
                fmi2Error
            }
        }
    }

    fn variables(&self) -> &'static [Variable] {
        self.description.variables
    }

    /// Table index of `vr` for the accessor `ty`, or a message that says what `vr` is.
    #[inline]
    fn index(&self, ty: VarType, vr: u32) -> Result<usize, String> {
        match self.description.index_of(ty, vr) {
            Some(i) => Ok(i),
            None => Err(self.not_a_variable(ty, vr)),
        }
    }

    /// The message for a value reference that is not one of the `ty` variables.
    #[cold]
    #[inline(never)]
    fn not_a_variable(&self, ty: VarType, vr: u32) -> String {
        let d = self.description;
        let other = [VarType::Real, VarType::Integer, VarType::Boolean, VarType::String]
            .into_iter()
            .filter(|&t| t != ty)
            .find_map(|t| d.index_of(t, vr));
        let accessor = match ty {
            VarType::Real => "Real",
            VarType::Integer | VarType::Enumeration => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        };
        match other {
            Some(i) => {
                let v = &d.variables[i];
                format!("value reference {vr} is {} ({:?}), not one of the {accessor} variables", v.name, v.var_type)
            }
            None => format!("unknown value reference {vr} for {accessor} variables"),
        }
    }

    /// The phase that decides which variables may be set now (FMI 2.0 section 2.2.7; Model
    /// Exchange: in Continuous-Time Mode only continuous Real inputs, in Event Mode inputs and
    /// tunable parameters): the rules both versions share, in [`crate::fmi_common::settable`],
    /// applied through the instance's [`fmi_common::SetRule`]s.
    #[inline]
    fn phase(&self) -> Phase {
        use MachineState::*;
        match self.state {
            Instantiated => Phase::Instantiated,
            InitializationMode => Phase::Initialization,
            StepComplete | EventMode => Phase::Running,
            ContinuousTimeMode => Phase::ContinuousTime,
            _ => Phase::Other,
        }
    }

    // ---------------------------------------------------------------- setters

    /// Sets several values atomically: all are checked first, then all applied.
    fn set_values<T: Copy + std::fmt::Display>(
        &mut self,
        ty: VarType,
        vrs: &[u32],
        values: &[T],
        check: impl Fn(&dyn Model, &Variable, usize, T, bool) -> Result<(), String>,
        apply: impl Fn(&mut dyn Model, usize, T),
    ) -> Outcome {
        // The indices found while checking, kept for applying (on the stack: the
        // first SET_BATCH of a call; any beyond are looked up again).
        const SET_BATCH: usize = 16;
        let mut found = [0usize; SET_BATCH];
        let phase = self.phase();
        for (k, (&vr, &value)) in vrs.iter().zip(values).enumerate() {
            let i = self.index(ty, vr)?;
            let v = &self.variables()[i];
            let rule = self.set_rules[i];
            if !rule.settable_in(phase) {
                return Err(format!("{} = {value}: {}", v.name, fmi_common::not_settable(v, self.state.name())));
            }
            check(&*self.model, v, i, value, rule.model_checks)?;
            if k < SET_BATCH {
                found[k] = i;
            }
        }
        for (k, (&vr, &value)) in vrs.iter().zip(values).enumerate() {
            // Indices were found above; a missing one here is impossible.
            let i = if k < SET_BATCH { Some(found[k]) } else { self.description.index_of(ty, vr) };
            if let Some(i) = i {
                apply(&mut *self.model, i, value);
            }
        }
        Ok(fmi2OK)
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Outcome {
        self.set_values(
            VarType::Real,
            vrs,
            values,
            fmi_common::check_real,
            |m, i, x| m.set_real(i, x),
        )
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Outcome {
        self.set_values(
            VarType::Integer,
            vrs,
            values,
            fmi_common::check_integer,
            |m, i, x| m.set_integer(i, x),
        )
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Outcome {
        self.set_values(VarType::Boolean, vrs, values, |m, _, i, x, _| m.check_boolean(i, x).map_err(|e| e.0), |m, i, x| {
            m.set_boolean(i, x)
        })
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Outcome {
        self.set_values(VarType::String, vrs, values, |m, _, i, x, _| m.check_string(i, x).map_err(|e| e.0), |m, i, x| {
            m.set_string(i, x)
        })
    }

    // ---------------------------------------------------------------- getters

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Outcome {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let i = self.index(VarType::Real, vr)?;
            let x = self.model.get_real(i).map_err(|e| e.0)?;
            if !x.is_finite() {
                return Err(format!("{} = {x}: the model produced a non-finite value", self.variables()[i].name));
            }
            *slot = x;
        }
        Ok(fmi2OK)
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Outcome {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let i = self.index(VarType::Integer, vr)?;
            *slot = self.model.get_integer(i).map_err(|e| e.0)?;
        }
        Ok(fmi2OK)
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Outcome {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let i = self.index(VarType::Boolean, vr)?;
            *slot = self.model.get_boolean(i).map_err(|e| e.0)?;
        }
        Ok(fmi2OK)
    }

    /// Returns C strings that stay valid until the next fmi2GetString on this instance.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<&[CString], String> {
        self.string_buffers.clear();
        for &vr in vrs {
            let i = self.index(VarType::String, vr)?;
            let s = self.model.get_string(i).map_err(|e| e.0)?;
            self.string_buffers.push(CString::new(s.replace('\0', "")).unwrap_or_default());
        }
        Ok(&self.string_buffers)
    }

    pub fn set_real_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &[f64]) -> Outcome {
        for ((&vr, &order), &x) in vrs.iter().zip(orders).zip(values) {
            let i = self.index(VarType::Real, vr)?;
            let v = &self.variables()[i];
            if v.causality != Causality::Input {
                return Err(format!("{} is not a Real input; derivatives can only be set for inputs", v.name));
            }
            if !(1..=2).contains(&order) {
                return Err(format!("order {order} for {}: only orders 1 and 2 are supported", v.name));
            }
            if !x.is_finite() {
                return Err(format!("derivative of order {order} of {} = {x}: not a finite number", v.name));
            }
        }
        for ((&vr, &order), &x) in vrs.iter().zip(orders).zip(values) {
            if let Some(i) = self.description.index_of(VarType::Real, vr) {
                self.model.set_input_derivative(i, order, x);
            }
        }
        Ok(fmi2OK)
    }

    // ---------------------------------------------------------------- life cycle

    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Outcome {
        fmi_common::check_experiment(start_time, stop_time)?;
        self.start_time = start_time;
        self.stop_time = stop_time;
        self.time = start_time;
        Ok(fmi2OK)
    }

    pub fn enter_initialization_mode(&mut self) -> Outcome {
        let mut log = CallLog { logger: &self.logger, warned: false };
        self.model.enter_initialization(self.start_time, &self.environment, &mut log).map_err(|e| e.0)?;
        let warned = log.warned;
        self.state = MachineState::InitializationMode;
        Ok(if warned { fmi2Warning } else { fmi2OK })
    }

    pub fn exit_initialization_mode(&mut self) -> Outcome {
        let mut log = CallLog { logger: &self.logger, warned: false };
        self.model.exit_initialization(&mut log).map_err(|e| e.0)?;
        let warned = log.warned;
        self.time = self.start_time;
        self.state = match self.interface {
            Interface::CoSimulation => MachineState::StepComplete,
            // FMI 2.0 section 3.2.3: initialization ends in Event Mode.
            Interface::ModelExchange => MachineState::EventMode,
        };
        Ok(if warned { fmi2Warning } else { fmi2OK })
    }

    // ---------------------------------------------------------------- Model Exchange

    pub fn enter_event_mode(&mut self) -> Outcome {
        self.state = MachineState::EventMode;
        Ok(fmi2OK)
    }

    /// fmi2NewDiscreteStates: the model's modes are updated from the present time, inputs
    /// and states. They depend on nothing that the update changes, so one call converges.
    pub fn new_discrete_states(&mut self) -> Result<(fmi2Status, EventInfo), String> {
        let mut log = CallLog { logger: &self.logger, warned: false };
        self.model.update_discrete_states(&mut log).map_err(|e| format!("at t = {} s: {e}", self.time))?;
        let warned = log.warned;
        Ok((if warned { fmi2Warning } else { fmi2OK }, EventInfo::default()))
    }

    pub fn enter_continuous_time_mode(&mut self) -> Outcome {
        self.state = MachineState::ContinuousTimeMode;
        Ok(fmi2OK)
    }

    /// fmi2CompletedIntegratorStep: nothing to do (no step events, no termination):
    /// returns (enterEventMode, terminateSimulation) = (false, false).
    pub fn completed_integrator_step(&mut self) -> Result<(fmi2Status, bool, bool), String> {
        Ok((fmi2OK, false, false))
    }

    pub fn set_time(&mut self, t: f64) -> Outcome {
        if !t.is_finite() {
            return Err(format!("time = {t}: not a finite number"));
        }
        self.time = t;
        self.model.set_time(t);
        Ok(fmi2OK)
    }

    /// The length a state array must have.
    fn check_states_len(&self, what: &str, n: usize) -> Result<(), String> {
        let nx = self.description.states.len();
        if n != nx {
            return Err(format!("{what}: nx = {n}, but the model description declares {nx} continuous states"));
        }
        Ok(())
    }

    pub fn set_continuous_states(&mut self, x: &[f64]) -> Outcome {
        self.check_states_len("x", x.len())?;
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            let name = self.variables()[self.description.states[k]].name;
            return Err(format!("x[{k}] ({name}) = {}: not a finite number; the states are unchanged", x[k]));
        }
        self.model.set_continuous_states(x);
        Ok(fmi2OK)
    }

    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> Outcome {
        self.check_states_len("x", x.len())?;
        self.model.continuous_states(x);
        Ok(fmi2OK)
    }

    pub fn get_nominals(&mut self, x: &mut [f64]) -> Outcome {
        self.check_states_len("x_nominal", x.len())?;
        self.model.nominals(x);
        Ok(fmi2OK)
    }

    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> Outcome {
        self.check_states_len("derivatives", dx.len())?;
        self.model.derivatives(dx).map_err(|e| format!("at t = {} s: {e}", self.time))?;
        if let Some(k) = dx.iter().position(|v| !v.is_finite()) {
            let name = self.variables()[self.description.derivatives[k]].name;
            return Err(format!("{name} = {} at t = {} s: the model produced a non-finite derivative", dx[k], self.time));
        }
        Ok(fmi2OK)
    }

    /// fmi2GetDirectionalDerivative: the unknowns' and knowns' value references resolved to
    /// Real variables, the model's exact derivative, every value finite.
    pub fn get_directional_derivative(&mut self, unknown: &[u32], known: &[u32], seed: &[f64], out: &mut [f64]) -> Outcome {
        let unknowns = unknown.iter().map(|&vr| self.index(VarType::Real, vr)).collect::<Result<Vec<_>, _>>()?;
        let knowns = known.iter().map(|&vr| self.index(VarType::Real, vr)).collect::<Result<Vec<_>, _>>()?;
        if let Some(j) = seed.iter().position(|v| !v.is_finite()) {
            return Err(format!("dvKnown[{j}] = {} (for {}): not a finite number", seed[j], self.variables()[knowns[j]].name));
        }
        self.model.directional_derivative(&unknowns, &knowns, seed, out).map_err(|e| e.0)?;
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            let name = self.variables()[unknowns[i]].name;
            return Err(format!("the derivative of {name} = {}: the model produced a non-finite value", out[i]));
        }
        Ok(fmi2OK)
    }

    pub fn get_event_indicators(&mut self, z: &mut [f64]) -> Outcome {
        let ni = self.description.number_of_event_indicators;
        if z.len() != ni {
            return Err(format!("ni = {}, but the model description declares {ni} event indicators", z.len()));
        }
        self.model.event_indicators(z).map_err(|e| format!("at t = {} s: {e}", self.time))?;
        Ok(fmi2OK)
    }

    pub fn terminate(&mut self) -> Outcome {
        self.state = MachineState::Terminated;
        Ok(fmi2OK)
    }

    pub fn reset(&mut self) -> Outcome {
        self.model.reset();
        self.start_time = 0.0;
        self.stop_time = None;
        self.time = 0.0;
        self.state = MachineState::Instantiated;
        Ok(fmi2OK)
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome {
        fmi_common::check_step(t, h, self.time, self.stop_time, "fmi2SetupExperiment")?;
        let mut log = CallLog { logger: &self.logger, warned: false };
        self.model.do_step(self.time, h, &mut log).map_err(|e| format!("step from t = {t} s by {h} s: {e}"))?;
        let warned = log.warned;
        self.time = t + h;
        Ok(if warned { fmi2Warning } else { fmi2OK })
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    // ---------------------------------------------------------------- FMU state

    /// Serializes the instance: header, layer values, model values, checksum.
    pub fn save(&self) -> SavedState {
        let mut w = ENVELOPE.begin(self.description.guid);
        // A state saved after an error restores to the last state that was good.
        let machine = match (self.state, self.interface) {
            (MachineState::Error, Interface::CoSimulation) => MachineState::StepComplete,
            (MachineState::Error, Interface::ModelExchange) => MachineState::EventMode,
            (s, _) => s,
        };
        w.u32(machine.code());
        w.f64(self.start_time);
        w.bool(self.stop_time.is_some());
        w.f64(self.stop_time.unwrap_or(0.0));
        w.f64(self.time);
        self.model.save(&mut w);
        SavedState { bytes: ENVELOPE.seal(w) }
    }

    /// Checks the envelope of serialized bytes (tag, version, model, length, checksum).
    pub fn check_serialized(&self, bytes: &[u8]) -> Result<(), String> {
        ENVELOPE.open(bytes, self.description.guid, self.description.model_identifier).map(|_| ())
    }

    /// Restores a state; on any error the instance is unchanged.
    pub fn restore(&mut self, saved: &SavedState) -> Outcome {
        let (version, payload) = ENVELOPE.open(&saved.bytes, self.description.guid, self.description.model_identifier)?;
        let mut r = Reader::with_version(payload, version);
        let fail = |e: ModelError| e.0;
        let corrupt = |what: String| format!("serialized FMU state is corrupt: {what}");
        let machine = MachineState::from_code(r.u32().map_err(fail)?)
            .filter(|s| !matches!(s, MachineState::Error | MachineState::Fatal))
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
        // The model may only be changed for good once its restored values are known to be
        // possible ones: keep its present state to put back otherwise.
        let mut present = crate::state_codec::Writer::default();
        self.model.save(&mut present);
        self.model.restore(&mut r).map_err(fail)?;
        if let Err(what) = fmi_common::check_restored_values(&mut *self.model) {
            let back = self.model.restore(&mut Reader::new(&present.bytes));
            debug_assert!(back.is_ok(), "a state the model saved itself must restore");
            return Err(corrupt(what));
        }
        self.state = machine;
        self.start_time = start_time;
        self.stop_time = has_stop.then_some(stop);
        self.time = time;
        Ok(fmi2OK)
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
