//! What the FMI 2.0 and FMI 3.0 layers share, version-neutral and safe: which variables may be
//! set in which phase of the state machine (the causality and variability rules, the same in
//! both standards), the checks of a value before it is set, and the envelope of serialized FMU
//! states (tag, version, model, length, checksum).

use crate::model::{Causality, Interface, Model, VarType, Variability, Variable};
use crate::state_codec::{checksum, Reader, Writer};

/// The phase of a state machine, as far as setting variables is concerned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Instantiated: every input and parameter.
    Instantiated,
    /// Initialization Mode: the same.
    Initialization,
    /// Between steps or events (FMI 2.0 StepComplete and Event Mode, FMI 3.0 Step Mode and
    /// Event Mode): inputs and tunable parameters.
    Running,
    /// Continuous-Time Mode: continuous Real inputs only.
    ContinuousTime,
    /// Any other state: nothing.
    Other,
}

/// Whether variable `v` may be set in `phase` (FMI 2.0 section 2.2.7, FMI 3.0 section 2.4.7.4).
#[inline]
pub fn settable(v: &Variable, phase: Phase) -> bool {
    use Phase::*;
    match v.causality {
        Causality::Input => match phase {
            Instantiated | Initialization | Running => true,
            ContinuousTime => v.var_type == VarType::Real && v.variability == Variability::Continuous,
            Other => false,
        },
        Causality::Parameter => match v.variability {
            Variability::Fixed => matches!(phase, Instantiated | Initialization),
            Variability::Tunable => matches!(phase, Instantiated | Initialization | Running),
            _ => false,
        },
        _ => false,
    }
}

/// The message for a variable that cannot be set in the state named `state`, or at all.
#[cold]
#[inline(never)]
pub fn not_settable(v: &Variable, state: &str) -> String {
    match v.causality {
        Causality::Input | Causality::Parameter => format!(
            "variable {} ({:?} {:?}) cannot be set in state {}{}",
            v.name,
            v.variability,
            v.causality,
            state,
            if v.variability == Variability::Fixed { ": fixed parameters are set before initialization ends" } else { "" }
        ),
        _ => format!("variable {} ({:?}) cannot be set: only inputs and parameters can", v.name, v.causality),
    }
}

/// A Real value before it is set: finite, and what the model accepts (asked where
/// `model_checks`, [`SetRule`]).
#[inline]
pub fn check_real(m: &dyn Model, v: &Variable, i: usize, x: f64, model_checks: bool) -> Result<(), String> {
    if !x.is_finite() {
        return Err(not_finite(v, x));
    }
    if model_checks {
        m.check_real(i, x).map_err(|e| e.0)
    } else {
        Ok(())
    }
}

#[cold]
#[inline(never)]
fn not_finite(v: &Variable, x: f64) -> String {
    format!("{} = {x}: not a finite number", v.name)
}

/// What the layers check of a value of one variable before they set it, worked out once per
/// instance ([`set_rules`]) instead of per value: the phases in which it may be set
/// ([`settable`]), and whether the model's own check (`Model::check_*`) is to be asked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SetRule {
    /// Bit `phase as u8` set where [`settable`] is true.
    phases: u8,
    /// For a Real variable [`Model::checks_real`]; for the other types always true.
    pub model_checks: bool,
}

impl SetRule {
    /// [`settable`] of this rule's variable.
    #[inline]
    pub fn settable_in(self, phase: Phase) -> bool {
        self.phases & (1 << phase as u8) != 0
    }
}

/// The [`SetRule`] of every variable of `m`, by table index.
pub fn set_rules(m: &dyn Model) -> Vec<SetRule> {
    use Phase::*;
    m.description()
        .variables
        .iter()
        .enumerate()
        .map(|(i, v)| SetRule {
            phases: [Instantiated, Initialization, Running, ContinuousTime, Other]
                .into_iter()
                .filter(|&p| settable(v, p))
                .fold(0, |bits, p| bits | 1 << p as u8),
            model_checks: v.var_type != VarType::Real || m.checks_real(i),
        })
        .collect()
}

/// An Integer or Enumeration value before it is set: an item of the enumeration, and what the
/// model accepts.
#[inline]
pub fn check_integer(m: &dyn Model, v: &Variable, i: usize, x: i32, model_checks: bool) -> Result<(), String> {
    if v.var_type == VarType::Enumeration && v.item_name(x).is_none() {
        let items: Vec<String> = v.items.iter().map(|(k, n)| format!("{k} ({n})")).collect();
        return Err(format!("{} = {x}: not one of {}", v.name, items.join(", ")));
    }
    if model_checks {
        m.check_integer(i, x).map_err(|e| e.0)
    } else {
        Ok(())
    }
}

/// The envelope of a serialized FMU state: `magic`, `version`, the checksum of the GUID, the
/// payload length, the payload, the checksum of everything before it.
pub struct Envelope {
    pub magic: &'static [u8; 8],
    /// The version written.
    pub version: u32,
    /// The oldest version read (a model's `visit_state` gives the fields an older version lacks
    /// the values that reproduce its behaviour).
    pub oldest: u32,
}

impl Envelope {
    /// Length of the header before the payload.
    pub const HEADER: usize = 8 + 4 + 8 + 8;

    /// A writer with the header written; the payload follows, then [`Envelope::seal`].
    pub fn begin(&self, guid: &str) -> Writer {
        let mut w = Writer::default();
        w.bytes.extend_from_slice(self.magic);
        w.u32(self.version);
        w.u64(checksum(guid.as_bytes()));
        w.u64(0); // payload length, patched by seal
        w
    }

    /// Patches the length and appends the checksum.
    pub fn seal(&self, mut w: Writer) -> Vec<u8> {
        let len = (w.bytes.len() - Self::HEADER) as u64;
        w.bytes[Self::HEADER - 8..Self::HEADER].copy_from_slice(&len.to_le_bytes());
        let sum = checksum(&w.bytes);
        w.u64(sum);
        w.bytes
    }

    /// Checks the envelope of `bytes` for the model `guid` (named `model_identifier` in messages)
    /// and returns the version and the payload.
    pub fn open<'a>(&self, bytes: &'a [u8], guid: &str, model_identifier: &str) -> Result<(u32, &'a [u8]), String> {
        let header = Self::HEADER;
        if bytes.len() < header + 8 {
            return Err(format!("serialized FMU state of {} bytes is too short to be one", bytes.len()));
        }
        if &bytes[..8] != self.magic {
            return Err("serialized FMU state has the wrong format tag".into());
        }
        let mut r = Reader::new(&bytes[8..header]);
        let version = r.u32().map_err(|e| e.0)?;
        if !(self.oldest..=self.version).contains(&version) {
            return Err(if self.oldest == self.version {
                format!("serialized FMU state has version {version}; this FMU reads version {}", self.version)
            } else {
                format!(
                    "serialized FMU state has version {version}; this FMU reads versions {} to {}",
                    self.oldest, self.version
                )
            });
        }
        let model = r.u64().map_err(|e| e.0)?;
        if model != checksum(guid.as_bytes()) {
            return Err(format!("serialized FMU state belongs to another model, not {model_identifier}"));
        }
        let len = r.u64().map_err(|e| e.0)?;
        if len != (bytes.len() - header - 8) as u64 {
            return Err(format!(
                "serialized FMU state is {} bytes; its header announces {}",
                bytes.len(),
                len as u128 + header as u128 + 8
            ));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let mut t = Reader::new(tail);
        if t.u64().map_err(|e| e.0)? != checksum(body) {
            return Err("serialized FMU state is corrupt (checksum mismatch)".into());
        }
        Ok((version, &bytes[header..bytes.len() - 8]))
    }
}

/// Relative tolerance on `currentCommunicationPoint` against the instance's time.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// The start and stop time of an experiment (fmi2SetupExperiment, fmi3EnterInitializationMode).
pub fn check_experiment(start_time: f64, stop_time: Option<f64>) -> Result<(), String> {
    if !start_time.is_finite() {
        return Err(format!("startTime = {start_time}: not a finite number"));
    }
    if let Some(stop) = stop_time {
        if !(stop >= start_time) {
            return Err(format!("stopTime = {stop} is before startTime = {start_time}"));
        }
    }
    Ok(())
}

/// The arguments of a communication step from `t` by `h` of an instance at `time` whose stop
/// time (if any) was set by `stop_set_in`.
pub fn check_step(t: f64, h: f64, time: f64, stop_time: Option<f64>, stop_set_in: &str) -> Result<(), String> {
    if !t.is_finite() {
        return Err(format!("currentCommunicationPoint = {t}: not a finite number"));
    }
    if !(h > 0.0) || !h.is_finite() {
        return Err(format!("communicationStepSize = {h}: must be a finite number > 0"));
    }
    let tolerance = TIME_TOLERANCE * time.abs().max(1.0);
    if (t - time).abs() > tolerance {
        return Err(format!(
            "currentCommunicationPoint = {t} does not match the instance's time {time} (difference {:e} s)",
            t - time
        ));
    }
    if let Some(stop) = stop_time {
        if t + h > stop + TIME_TOLERANCE * stop.abs().max(1.0) {
            return Err(format!(
                "a step from {t} by {h} ends at {}, past the stopTime {stop} set in {stop_set_in}",
                t + h
            ));
        }
    }
    Ok(())
}

/// After a restore: every Real parameter and input is finite and passes the model's own check,
/// as any value set through the layer had to. (Computed values are not checked: the getters and
/// the step refuse non-finite ones where they arise.)
pub fn check_restored_values(m: &mut dyn Model) -> Result<(), String> {
    for (i, v) in m.description().variables.iter().enumerate() {
        if v.var_type != VarType::Real || !matches!(v.causality, Causality::Parameter | Causality::Input) {
            continue;
        }
        let Ok(x) = m.get_real(i) else { continue };
        if !x.is_finite() {
            return Err(format!("{} = {x}", v.name));
        }
        m.check_real(i, x).map_err(|e| format!("{} = {x}: {}", v.name, e.0))?;
    }
    Ok(())
}

/// The message for a call outside the state machine of `standard` ("FMI 2.0", "FMI 3.0"):
/// a function of the other interface, or one not allowed in state `state`.
#[cold]
#[inline(never)]
pub fn illegal_call(function: &str, standard: &str, interface: Interface, other_interface: bool, state: &str) -> String {
    let (this, other) = match interface {
        Interface::CoSimulation => ("Co-Simulation", "Model Exchange"),
        Interface::ModelExchange => ("Model Exchange", "Co-Simulation"),
    };
    if other_interface {
        format!("{function}: illegal call: a function of {standard} {other} only; this instance was instantiated for {this}")
    } else {
        format!("{function}: illegal call sequence: not allowed in state {state} ({standard} {this} state machine)")
    }
}
