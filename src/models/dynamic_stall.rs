//! The DynamicStall model behind the FMI layer: its parameters, inputs and rates,
//! the communication step (equal RK4 substeps, bounded by `max_step` and by the
//! fastest aerodynamic eigenvalue), the outputs, and its FMU state. Safe Rust.

use crate::aero::low_speed::{LowSpeed, Regime};
use crate::aero::mach_cache::MachCache;
use crate::aero::{AeroConfig, AeroInstant, AeroState, AirfoilKind, Loads, ModelKind, Motion, StallBranch, N_STATES};
use crate::kinematics::{History, StepMotion};
use crate::model::{Description, Environment, Log, Model, ModelError, ModelResult, Severity};
use crate::ode::RK4_STABLE_RADIUS;
use crate::aero::polar::Polar;
use crate::rate_filter::RateFilter;
use crate::state_codec::{StateFields, StateVisitor};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use crate::variables::dynamic_stall::{idx, DESCRIPTION};

/// `x + (+0.0)` per state: what RK4 of four zero slopes gives (out of line, so that the
/// models with state equations step as before).
#[inline(never)]
fn unchanged_by_zero_slopes(x: &AeroState) -> AeroState {
    x.map(|v| v + 0.0)
}

/// Most substeps one fmi2DoStep may take (about 0.1–0.5 s of CPU): a larger
/// communication step is refused with a message instead of hanging the host.
pub const MAX_SUBSTEPS_PER_STEP: f64 = 1.0e6;

/// How rates are obtained (the `rates` parameter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RatesMode {
    Inputs,
    Differentiate,
    /// Differentiated by the state-variable filter of [`crate::rate_filter`] (issue 16).
    Filtered,
}

/// Where the aerodynamic states start (the `initial_state` parameter, issue 16).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitialState {
    /// At the fixed point of the state equations at the initial inputs
    /// ([`AeroInstant::fixed_point`]): constant inputs give constant outputs from t = 0.
    Steady,
    /// All zero, the paper's choice.
    Zero,
}

/// The options of issue 16 (`initial_state`, `rates` = filtered): their parameters and the
/// filter's state, kept together so that they form one block of the FMU state.
#[derive(Clone, Copy, Debug, PartialEq)]
struct StartAndFilter {
    initial_state: InitialState,
    /// `rate_filter_frequency`, Hz.
    rate_filter_hz: f64,
    /// The filters at the newest sample (`rates` = filtered).
    filter: RateFilter,
}

/// What the motion at the current time is, for the outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
enum CurrentMotion {
    /// From the inputs as set (and the sample history).
    FromInputs,
    /// The end of the last step: its polynomials evaluated at the step's end.
    EndOfStep(Motion),
}

/// The highest exactly known derivative of each sampled input (pitch, plunge,
/// velocity) at the start of the previous step — the rate inputs in `rates=inputs`,
/// or the order-2 derivatives a host set — for the backward difference that gives
/// the next derivative over a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct PreviousRates {
    t: f64,
    value: [f64; 3],
    /// The order of `value` per channel: 1 (rate), 2 (acceleration), 0 (none known).
    order: [u32; 3],
}

/// Derivatives of the sampled inputs that the host set for the next step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct HostDerivatives {
    /// `[channel][order - 1]`: channels pitch, plunge, velocity.
    value: [[f64; 2]; 3],
    set: [[bool; 2]; 3],
}

/// The slave's own Real parameters (those not in [`AeroConfig`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct SlaveParameters {
    max_step_s: f64,
    /// airfoil=table: the user's lift slope (1/rad; 0 = fit it) and zero-lift angle (rad).
    polar_lift_slope_per_rad: f64,
    polar_zero_lift_rad: f64,
}

/// The fields in the order a step reads them (`repr(C)`): those a Co-Simulation step reads
/// with `rates` = inputs first, in about eleven cache lines, the rest after them. A blade of
/// many stations does not fit the first-level cache, and a step then fetches only these.
#[derive(Clone, Debug)]
#[repr(C)]
pub struct DynamicStall {
    /// What the last step left (states, time, rates, loads; the host's input derivatives
    /// since), the box the next step is staged in, and whether one is staged.
    steps: Steps,
    rates: RatesMode,
    /// Created for Model Exchange (inputs are the motion at the current time; rates must
    /// be inputs; the stall branch is frozen between events).
    model_exchange: bool,
    /// Model Exchange: the discrete state `stalled`, the branch of the stall switch frozen
    /// at the last event (fmi2NewDiscreteStates); the derivatives and outputs use it.
    frozen_stalled: bool,
    warned_outside_data: bool,
    /// The inputs as the host set them (rate inputs included).
    inputs: Motion,
    params: SlaveParameters,
    /// Low speed and reverse flow (issue 14, `src/aero/low_speed.rs`).
    low_speed: LowSpeedState,
    config: AeroConfig,
    /// Memo of the Mach-only terms (not state: never changes a result).
    mach_cache: MachCache,
    /// `initial_state` and the rate filter (issue 16).
    start_filter: StartAndFilter,
    /// Past samples of pitch, plunge, velocity for `rates=differentiate`.
    history: [History; 3],
    /// The time and motion of the step `stage_step` staged, written and read (at the commit)
    /// only when `rates` ≠ inputs; meaningful only while `steps.ready` (not state).
    staged: StagedStep,
    polar_file: String,
}

/// The step results and the staging flags, together in one aligned block of 32 bytes: a
/// commit with nothing to record or log touches these alone, one cache line per station of
/// a blade (`DynamicStall::commit_staged`).
#[derive(Clone, Debug)]
#[repr(align(32))]
struct Steps {
    /// What the instance holds: the outputs' states, motion and loads, and what the next step
    /// starts from.
    out: Box<StepOut>,
    /// Where `stage_step` writes the same for the step it stages; the commit swaps the two
    /// boxes (a blade's commit then moves a pointer per station, not the record).
    next: Box<StepOut>,
    /// true from a successful `stage_step` to the `commit_staged` or `discard_staged` after it.
    ready: bool,
    /// The staged step's commit has more to do than the swap: a rate history or filter to
    /// advance (`rates` ≠ inputs), the warning outside the credible data, a regime change.
    commit_more: bool,
}

/// Of a checked step, not yet the instance's (its results are in `Steps::next`), what its
/// commit needs beyond them when `rates` ≠ inputs: the sample time and the step's motion,
/// for the rate history or the filter ([`DynamicStall::commit`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct StagedStep {
    t: f64,
    sm: StepMotion,
}

/// What a step leaves for the outputs and the next step: the states, the time, the exact top
/// rates for the next backward difference, the motion at the step's end (or the inputs as set
/// since), the loads at it (None until asked for), the substeps taken — and the input
/// derivatives the host set since (none when the step is staged). In the order a step reads
/// them (`repr(C)`): a step in `rates` = inputs reads only the first two lines.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
struct StepOut {
    states: AeroState,
    previous_rates: PreviousRates,
    /// The current communication point (the time of the current input sample; in Model
    /// Exchange, the time set last).
    time_now: f64,
    substeps_last_step: i32,
    host_derivatives: HostDerivatives,
    current: CurrentMotion,
    loads: Option<Loads>,
}

impl StepOut {
    fn new() -> Self {
        Self {
            states: AeroState::zeros(),
            previous_rates: PreviousRates::default(),
            time_now: 0.0,
            substeps_last_step: 0,
            host_derivatives: HostDerivatives::default(),
            current: CurrentMotion::FromInputs,
            loads: None,
        }
    }
}

/// What `reverse_flow` chooses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReverseFlow {
    /// velocity <= 0 refused, the paper's model down to any V > 0 (before issue 14).
    Error,
    /// The low-speed band and reverse flow of `docs/low-speed.md`.
    Handled,
}

/// The low-speed parameters and the regime of the last communication point (for the
/// warning once per entry into the low-speed or reverse regime).
#[derive(Clone, Copy, Debug, PartialEq)]
struct LowSpeedState {
    model: LowSpeed,
    reverse_flow: ReverseFlow,
    regime_last: Regime,
}

impl LowSpeedState {
    fn from_start_values() -> Self {
        let reverse_flow = match DESCRIPTION.variables[idx::REVERSE_FLOW].start {
            crate::model::Start::Integer(idx::REVERSE_FLOW_ERROR) => ReverseFlow::Error,
            _ => ReverseFlow::Handled,
        };
        Self {
            model: LowSpeed { min_velocity_mps: start_real(idx::MIN_VELOCITY) },
            reverse_flow,
            regime_last: Regime::Normal,
        }
    }

    /// The handled regime is on and `v` is in it (below min_velocity).
    #[inline]
    fn applies(&self, v: f64) -> bool {
        self.reverse_flow == ReverseFlow::Handled && self.model.regime(v) != Regime::Normal
    }

    fn regime(&self, v: f64) -> Regime {
        match self.reverse_flow {
            ReverseFlow::Handled => self.model.regime(v),
            ReverseFlow::Error => Regime::Normal,
        }
    }
}

impl Default for DynamicStall {
    fn default() -> Self {
        Self::new()
    }
}

fn start_real(i: usize) -> f64 {
    match DESCRIPTION.variables[i].start {
        crate::model::Start::Real(x) => x,
        _ => 0.0,
    }
}

/// The Real parameter slot of table index `i`, in a config and max_step.
fn real_parameter<'a>(config: &'a mut AeroConfig, params: &'a mut SlaveParameters, i: usize) -> Option<&'a mut f64> {
    let o = &mut config.onera;
    let c = &mut config.lift_deficiency;
    Some(match i {
        idx::SEMICHORD => &mut config.semichord_m,
        idx::SPAN => &mut config.span_m,
        idx::AIR_DENSITY => &mut config.air_density_kgpm3,
        idx::SPEED_OF_SOUND => &mut config.speed_of_sound_mps,
        idx::MACH_NUMBER => &mut config.mach_number,
        idx::MAX_STEP => &mut params.max_step_s,
        idx::POLAR_LIFT_SLOPE => &mut params.polar_lift_slope_per_rad,
        idx::POLAR_ZERO_LIFT_ANGLE => &mut params.polar_zero_lift_rad,
        idx::LIFT_D1 => &mut o.lift_d1,
        idx::LIFT_A0 => &mut o.lift_a0,
        idx::LIFT_A1 => &mut o.lift_a1,
        idx::LIFT_R0 => &mut o.lift_r0,
        idx::LIFT_R1 => &mut o.lift_r1,
        idx::LIFT_E1 => &mut o.lift_e1,
        idx::MOMENT_SIGMA1 => &mut o.moment_sigma1,
        idx::MOMENT_A0 => &mut o.moment_a0,
        idx::MOMENT_A1 => &mut o.moment_a1,
        idx::MOMENT_R0 => &mut o.moment_r0,
        idx::MOMENT_R1 => &mut o.moment_r1,
        idx::MOMENT_E1 => &mut o.moment_e1,
        idx::DRAG_SIGMA0 => &mut o.drag_sigma0,
        idx::DRAG_SIGMA1 => &mut o.drag_sigma1,
        idx::DRAG_A0 => &mut o.drag_a0,
        idx::DRAG_A1 => &mut o.drag_a1,
        idx::DRAG_R0 => &mut o.drag_r0,
        idx::DRAG_R1 => &mut o.drag_r1,
        idx::DRAG_E1 => &mut o.drag_e1,
        idx::CK_A1 => &mut c.a1,
        idx::CK_A2 => &mut c.a2,
        idx::CK_A3 => &mut c.a3,
        idx::CK_B2 => &mut c.b2,
        idx::CK_B3 => &mut c.b3,
        _ => return None,
    })
}

/// The input slot of table index `i`.
fn input(m: &mut Motion, i: usize) -> Option<&mut f64> {
    Some(match i {
        idx::PITCH => &mut m.pitch_rad,
        idx::PITCH_RATE => &mut m.pitch_rate_radps,
        idx::PITCH_ACCELERATION => &mut m.pitch_acc_radps2,
        idx::PLUNGE => &mut m.plunge_m,
        idx::PLUNGE_VELOCITY => &mut m.plunge_vel_mps,
        idx::PLUNGE_ACCELERATION => &mut m.plunge_acc_mps2,
        idx::VELOCITY => &mut m.velocity_mps,
        idx::VELOCITY_RATE => &mut m.velocity_rate_mps2,
        _ => return None,
    })
}

/// The sampled channel (0 pitch, 1 plunge, 2 velocity) of an input, for derivatives.
fn channel_of(i: usize) -> Option<usize> {
    match i {
        idx::PITCH => Some(0),
        idx::PLUNGE => Some(1),
        idx::VELOCITY => Some(2),
        _ => None,
    }
}

fn model_kind(v: i32) -> ModelKind {
    match v {
        idx::MODEL_QUASI_STEADY => ModelKind::QuasiSteady,
        idx::MODEL_PETOT => ModelKind::Petot,
        _ => ModelKind::Modified,
    }
}

fn model_code(k: ModelKind) -> i32 {
    match k {
        ModelKind::QuasiSteady => idx::MODEL_QUASI_STEADY,
        ModelKind::Petot => idx::MODEL_PETOT,
        ModelKind::Modified => idx::MODEL_MODIFIED,
    }
}

fn rates_mode(v: i32) -> RatesMode {
    match v {
        idx::RATES_INPUTS => RatesMode::Inputs,
        idx::RATES_FILTERED => RatesMode::Filtered,
        _ => RatesMode::Differentiate,
    }
}

fn rates_code(r: RatesMode) -> i32 {
    match r {
        RatesMode::Inputs => idx::RATES_INPUTS,
        RatesMode::Differentiate => idx::RATES_DIFFERENTIATE,
        RatesMode::Filtered => idx::RATES_FILTERED,
    }
}

fn initial_state_kind(v: i32) -> InitialState {
    if v == idx::INITIAL_STATE_ZERO {
        InitialState::Zero
    } else {
        InitialState::Steady
    }
}

fn initial_state_code(s: InitialState) -> i32 {
    match s {
        InitialState::Steady => idx::INITIAL_STATE_STEADY,
        InitialState::Zero => idx::INITIAL_STATE_ZERO,
    }
}

fn airfoil_kind(v: i32) -> AirfoilKind {
    match v {
        idx::AIRFOIL_NACA23010 => AirfoilKind::Naca23010,
        idx::AIRFOIL_TABLE => AirfoilKind::Table,
        _ => AirfoilKind::Naca0012,
    }
}

fn reverse_flow_kind(v: i32) -> ReverseFlow {
    if v == idx::REVERSE_FLOW_ERROR {
        ReverseFlow::Error
    } else {
        ReverseFlow::Handled
    }
}

fn airfoil_code(k: AirfoilKind) -> i32 {
    match k {
        AirfoilKind::Naca0012 => idx::AIRFOIL_NACA0012,
        AirfoilKind::Naca23010 => idx::AIRFOIL_NACA23010,
        AirfoilKind::Table => idx::AIRFOIL_TABLE,
    }
}

impl DynamicStall {
    /// A new instance with the model description's start values.
    pub fn new() -> Self {
        let mut config = AeroConfig::default();
        let mut params = SlaveParameters::default();
        for i in 0..DESCRIPTION.variables.len() {
            if let Some(slot) = real_parameter(&mut config, &mut params, i) {
                *slot = start_real(i);
            }
        }
        let mut inputs = Motion::default();
        for i in 0..DESCRIPTION.variables.len() {
            if let Some(slot) = input(&mut inputs, i) {
                *slot = start_real(i);
            }
        }
        let start_int = |i: usize| match DESCRIPTION.variables[i].start {
            crate::model::Start::Integer(x) => x,
            _ => 0,
        };
        config.model = model_kind(start_int(idx::MODEL));
        config.airfoil = airfoil_kind(start_int(idx::AIRFOIL));
        config.mach_from_velocity =
            matches!(DESCRIPTION.variables[idx::MACH_FROM_VELOCITY].start, crate::model::Start::Boolean(true));
        let rates = rates_mode(start_int(idx::RATES));
        let start_filter = StartAndFilter {
            initial_state: initial_state_kind(start_int(idx::INITIAL_STATE)),
            rate_filter_hz: start_real(idx::RATE_FILTER_FREQUENCY),
            filter: RateFilter::default(),
        };
        Self {
            config,
            rates,
            params,
            polar_file: String::new(),
            inputs,
            history: [History::default(); 3],
            steps: Steps { out: Box::new(StepOut::new()), next: Box::new(StepOut::new()), ready: false, commit_more: false },
            warned_outside_data: false,
            mach_cache: MachCache::new(),
            model_exchange: false,
            frozen_stalled: false,
            start_filter,
            low_speed: LowSpeedState::from_start_values(),
            staged: StagedStep::default(),
        }
    }

    /// A new instance for the same interface (Model Exchange or Co-Simulation) as this one.
    fn fresh(&self) -> Self {
        let mut m = Self::new();
        m.model_exchange = self.model_exchange;
        m
    }

    /// The branch of the stall switch the equations are evaluated on: the angle's own in
    /// Co-Simulation, the one of the last event in Model Exchange.
    fn branch(&self) -> StallBranch {
        if self.model_exchange {
            StallBranch::Frozen { stalled: self.frozen_stalled }
        } else {
            StallBranch::Natural
        }
    }

    /// dx/dt of the aerodynamic states now: [`AeroInstant::derivatives`] at the current
    /// motion and states — the function the Co-Simulation step's RK4 integrates — on
    /// the stall branch in use (`Self::branch`). Model Exchange's fmi2GetDerivatives.
    pub fn current_derivatives(&mut self) -> ModelResult<AeroState> {
        let m = self.motion_now();
        self.check_motion(&m)?;
        let branch = self.branch();
        if self.low_speed.applies(m.velocity_mps) {
            return Ok(self.low_speed.model.derivatives(&self.config, &m, &self.steps.out.states, &mut self.mach_cache, branch));
        }
        let cache = &mut self.mach_cache;
        Ok(self.config.at_motion_cached_in(&m, cache, branch).derivatives(&self.steps.out.states))
    }

    /// The event indicator now: |α_eff| − θd(M) in degrees ([`AeroConfig::stall_margin_deg`]).
    pub fn current_stall_margin_deg(&mut self) -> ModelResult<f64> {
        let m = self.motion_now();
        self.check_motion(&m)?;
        let m = if self.low_speed.applies(m.velocity_mps) { self.low_speed.model.clamp(&m) } else { m };
        Ok(self.config.stall_margin_deg(&m, &mut self.mach_cache))
    }

    /// The motion check of the mode in use: the model's (velocity > 0) with
    /// `reverse_flow` = error, finite values and |M| < 1 with handled.
    fn check_motion(&self, m: &Motion) -> ModelResult<()> {
        match self.low_speed.reverse_flow {
            ReverseFlow::Error => self.config.check_motion(m)?,
            ReverseFlow::Handled => self.low_speed.model.check_motion(&self.config, m)?,
        }
        Ok(())
    }

    /// The flow regime now (the `regime` output).
    pub fn current_regime(&self) -> Regime {
        self.low_speed.regime(self.motion_now().velocity_mps)
    }

    /// The aerodynamic configuration in use (for direct use of the safe API and tests).
    pub fn config(&self) -> &AeroConfig {
        &self.config
    }

    pub fn states(&self) -> &AeroState {
        &self.steps.out.states
    }

    /// The motion polynomials of a step that starts now at `t`.
    fn step_motion(&self, t: f64) -> StepMotion {
        let mut sm = StepMotion::from_inputs(&self.inputs);
        if self.rates == RatesMode::Differentiate {
            let channels = [&mut sm.pitch, &mut sm.plunge, &mut sm.velocity];
            for (k, ch) in channels.into_iter().enumerate() {
                let (d1, d2) = self.history[k].derivatives(t, ch.value);
                let hd = &self.steps.out.host_derivatives;
                ch.rate = if hd.set[k][0] { hd.value[k][0] } else { d1 };
                ch.acc = if hd.set[k][1] { hd.value[k][1] } else { d2 };
            }
        } else if self.rates == RatesMode::Filtered {
            self.filtered_rates(t, &mut sm);
        }
        // The derivative after the highest exact one, by a backward difference over the
        // previous step: second order in the step instead of first.
        let (top, order) = self.exact_top_derivatives(&sm);
        let p = &self.steps.out.previous_rates;
        let dt = t - p.t;
        let channels = [&mut sm.pitch, &mut sm.plunge, &mut sm.velocity];
        for (k, ch) in channels.into_iter().enumerate() {
            if order[k] > 0 && p.order[k] == order[k] && dt > 0.0 {
                let next = (top[k] - p.value[k]) / dt;
                match order[k] {
                    1 => ch.acc = next,
                    _ => ch.jerk = next,
                }
            }
        }
        sm
    }

    /// The highest exactly known derivative of each channel and its order (0: none).
    fn exact_top_derivatives(&self, sm: &StepMotion) -> ([f64; 3], [u32; 3]) {
        let channels = [&sm.pitch, &sm.plunge, &sm.velocity];
        let mut top = [0.0; 3];
        let mut order = [0; 3];
        for (k, ch) in channels.into_iter().enumerate() {
            let exact_acc = match self.rates {
                RatesMode::Inputs => k < 2,
                RatesMode::Differentiate | RatesMode::Filtered => self.steps.out.host_derivatives.set[k][1],
            };
            let exact_rate = self.rates == RatesMode::Inputs || self.steps.out.host_derivatives.set[k][0];
            if exact_acc {
                top[k] = ch.acc;
                order[k] = 2;
            } else if exact_rate && (k == 2 || self.rates != RatesMode::Inputs) {
                top[k] = ch.rate;
                order[k] = 1;
            }
        }
        (top, order)
    }

    /// The time of the newest sample, i.e. the instance's current time as the
    /// differentiator knows it (set by `do_step`).
    fn now(&self) -> f64 {
        self.steps.out.time_now
    }

    fn motion_now(&self) -> Motion {
        if self.model_exchange {
            // The inputs are the motion at the current time (rates = inputs).
            return self.inputs;
        }
        match self.steps.out.current {
            CurrentMotion::EndOfStep(m) => m,
            CurrentMotion::FromInputs => self.step_motion(self.now()).at(0.0),
        }
    }

    /// Loads at the current time, from the current states and motion.
    pub fn current_loads(&mut self) -> ModelResult<Loads> {
        self.with_loads(|l| *l)
    }

    /// `f` of [`Self::current_loads`], which are computed once per communication point and
    /// lent, not copied (the getters read one field per value).
    #[inline]
    fn with_loads<T>(&mut self, f: impl FnOnce(&Loads) -> T) -> ModelResult<T> {
        let l = match &self.steps.out.loads {
            Some(l) => l,
            None => {
                let l = self.compute_loads()?;
                self.steps.out.loads.insert(l)
            }
        };
        Ok(f(l))
    }

    #[inline(never)]
    fn compute_loads(&mut self) -> ModelResult<Loads> {
        let m = self.motion_now();
        self.check_motion(&m)?;
        let branch = self.branch();
        let cache = &mut self.mach_cache;
        let mut l = if self.low_speed.applies(m.velocity_mps) {
            self.low_speed.model.loads(&self.config, &m, &self.steps.out.states, cache)
        } else {
            self.config.at_motion_cached_in(&m, cache, branch).loads_cached(&self.steps.out.states, cache)
        };
        if self.model_exchange {
            // A discrete state of Model Exchange: changes at events only.
            l.stalled = self.frozen_stalled;
        }
        Ok(l)
    }

    fn inputs_changed(&mut self) {
        self.steps.out.current = CurrentMotion::FromInputs;
        self.steps.out.loads = None;
    }
}

impl SlaveParameters {
    /// The user's lift line, when given (`polar_lift_slope` > 0), replaces the fitted one.
    fn apply_lift_line(&self, polar: Polar) -> Polar {
        if self.polar_lift_slope_per_rad > 0.0 {
            polar.with_lift_line(self.polar_lift_slope_per_rad.to_radians(), self.polar_zero_lift_rad.to_degrees())
        } else {
            polar
        }
    }
}

/// `polar_file`: an absolute path; else a file name inside the FMU's `resources/`;
/// else a path relative to the working directory.
fn resolve_polar_file(name: &str, env: &Environment) -> ModelResult<PathBuf> {
    if name.is_empty() {
        return Err(ModelError(
            "polar_file = \"\": airfoil = table needs a polar file (a path, or a file name inside the FMU's resources/)"
                .into(),
        ));
    }
    let given = Path::new(name);
    if given.is_absolute() {
        return Ok(given.to_path_buf());
    }
    if let Some(dir) = &env.resource_dir {
        let in_resources = dir.join(given);
        if in_resources.is_file() {
            return Ok(in_resources);
        }
    }
    if given.is_file() {
        return Ok(given.to_path_buf());
    }
    Err(ModelError(format!(
        "polar_file = \"{name}\": no such file in the FMU's resources/ ({}) nor relative to the working directory",
        env.resource_dir.as_ref().map(|d| d.display().to_string()).unwrap_or_else(|| "not given by the host".into())
    )))
}

impl DynamicStall {
    /// The lowest velocity of the step's velocity polynomial over `[0, h]`.
    fn lowest_velocity(sm: &StepMotion, h: f64) -> (f64, f64) {
        let v = &sm.velocity;
        let mut worst = (0.0, v.value);
        let end = v.at(h).0;
        if end < worst.1 {
            worst = (h, end);
        }
        if v.acc > 0.0 {
            let s = -v.rate / v.acc;
            if s > 0.0 && s < h {
                let mid = v.at(s).0;
                if mid < worst.1 {
                    worst = (s, mid);
                }
            }
        }
        worst
    }

    /// The motion at the start, middle and end of a step of `h` from the step's
    /// polynomials, checked (finite, M < 1 at both ends; the speed > 0 all along).
    fn check_step_motion(&self, sm: &StepMotion, h: f64) -> ModelResult<[Motion; 3]> {
        let (m0, mm, m1) = (sm.at(0.0), sm.at(0.5 * h), sm.at(h));
        for m in [&m0, &m1] {
            self.config.check_motion(m)?;
        }
        let (s_low, v_low) = Self::lowest_velocity(sm, h);
        if !(v_low > 0.0) {
            return Err(ModelError(format!(
                "velocity = {v_low} m/s at {s_low} s into the step (velocity = {} m/s, velocity_rate = {} m/s2 at its start): \
                 the oncoming flow speed must stay > 0",
                sm.velocity.value, sm.velocity.rate
            )));
        }
        Ok([m0, mm, m1])
    }

    /// The number of substeps of a step of `h`: bounded by `max_step` and by RK4's
    /// stability on the fastest eigenvalue at the step's start, middle and end.
    fn plan_substeps(params: &SlaveParameters, h: f64, stages: [&AeroInstant<'_>; 3]) -> ModelResult<usize> {
        if h <= params.max_step_s && Self::one_substep_is_stable(h, stages) {
            // What `substeps` gives then: dt = max_step >= h, n = 1.
            return Ok(1);
        }
        let rate = stages[0]
            .fastest_rate_squared_per_s2()
            .max(stages[1].fastest_rate_squared_per_s2())
            .max(stages[2].fastest_rate_squared_per_s2())
            .sqrt();
        Self::substeps(params, h, rate)
    }

    /// true if RK4's stability bound allows one substep of `h` at the step's start, middle
    /// and end: an upper bound of the fastest rate (no square roots), within the bound
    /// with a relative margin of 1e-6 (far more than the few ulps by which the rate computed
    /// in `plan_substeps` can exceed its bound), so that `substeps` then gives dt >= h
    /// exactly as computed. false says nothing: `plan_substeps` computes the rate.
    #[inline]
    fn one_substep_is_stable(h: f64, stages: [&AeroInstant<'_>; 3]) -> bool {
        let (Some(b0), Some(b1), Some(b2)) = (
            stages[0].fastest_rate_squared_bound_per_s2(),
            stages[1].fastest_rate_squared_bound_per_s2(),
            stages[2].fastest_rate_squared_bound_per_s2(),
        ) else {
            return false;
        };
        let bound = if b1 > b0 { b1 } else { b0 };
        let bound = if b2 > bound { b2 } else { bound };
        bound * (h * h) <= RK4_STABLE_RADIUS * RK4_STABLE_RADIUS * (1.0 - 1e-6)
    }

    /// The states at the end of the step: `n` equal RK4 substeps from `x`.
    fn integrate<'c>(
        config: &'c AeroConfig,
        cache: &mut MachCache,
        sm: &StepMotion,
        x: &AeroState,
        stages: [&AeroInstant<'c>; 3],
        n: usize,
        h: f64,
    ) -> AeroState {
        if n == 1 && config.model == ModelKind::QuasiSteady {
            // No state equations (and no stall crossing to split at): RK4 of four zero slopes
            // is x + (+0.0) for any finite step (h > 0, checked), which leaves every value as
            // it is but turns -0.0 into +0.0: the same bits, without the four derivative calls.
            return unchanged_by_zero_slopes(x);
        }
        let [i0, im, i1] = stages;
        // The stages are built at sm.at(0.0), sm.at(0.5 h), sm.at(h) (`check_step_motion`).
        if n == 1 && config.stall_crossing_fraction(i0.motion(), i1.motion()).is_none() {
            // The common case: one substep per communication step, its stages already built.
            i0.rk4_step_to(im, i1, x, h)
        } else {
            // Each substep starts from the model at the previous one's end. With one substep
            // (one split at the stall angle) it ends at s = 0 + h = h exactly, where the step's
            // end instant `i1` was built already; with more, (n - 1) dt + dt need not be h.
            let dt = h / n as f64;
            let end = if n == 1 { Some(i1) } else { None };
            let (mut x, mut start) = (*x, *i0);
            for k in 0..n {
                (x, start) = Self::substep(config, cache, sm, &x, start, end, k as f64 * dt, dt);
            }
            x
        }
    }

    /// Refuses non-finite states at the step's end (the instance has not changed yet, so it
    /// keeps its state at `t`).
    fn check_states(x: &AeroState, t: f64) -> ModelResult<()> {
        match (0..N_STATES).find(|&k| !x[k].is_finite()) {
            Some(bad) => Err(ModelError(format!(
                "aerodynamic state {bad} became {} during the step; the instance keeps its state at t = {t} s",
                x[bad]
            ))),
            None => Ok(()),
        }
    }

    /// Refuses non-finite loads at the step's end (the instance keeps its state at `t`).
    fn check_loads(loads: &Loads, t: f64) -> ModelResult<()> {
        if loads.cl.is_finite() && loads.cm.is_finite() && loads.cd.is_finite() {
            return Ok(());
        }
        Err(ModelError(format!(
            "the loads became non-finite (CL = {}, CM = {}, CD = {}); the instance keeps its state at t = {t} s",
            loads.cl, loads.cm, loads.cd
        )))
    }

    /// Completes the staging of a checked step of `h` from `t` with motion `sm`, whose states,
    /// end motion, loads and substeps are in `steps.next` already: there too the time at its
    /// end, the exact top rates the next step differences against and no host derivatives
    /// yet; the step in `staged`; and whether its commit has more to do than the swap.
    fn finish_staging(&mut self, t: f64, h: f64, sm: StepMotion) {
        let (value, order) = self.exact_top_derivatives(&sm);
        let next = &mut *self.steps.next;
        next.previous_rates = PreviousRates { t, value, order };
        next.time_now = t + h;
        next.host_derivatives = HostDerivatives::default();
        let v_end = Self::end_velocity(next, &self.inputs);
        let warn = next.loads.as_ref().is_some_and(|l| l.outside_credible_range) && !self.warned_outside_data;
        self.steps.commit_more = self.rates != RatesMode::Inputs
            || warn
            || self.low_speed.regime(v_end) != self.low_speed.regime_last;
        // Read only by `commit_more`, and there only for the history or the filter.
        if self.rates != RatesMode::Inputs {
            self.staged = StagedStep { t, sm };
        }
        self.steps.ready = true;
    }

    /// The speed at the end of the step `out` holds (a staged step always ends in EndOfStep;
    /// the inputs' speed only keeps this total).
    fn end_velocity(out: &StepOut, inputs: &Motion) -> f64 {
        match &out.current {
            CurrentMotion::EndOfStep(end) => end.velocity_mps,
            CurrentMotion::FromInputs => inputs.velocity_mps,
        }
    }

    /// Makes the staged step the instance's: its results (states, time, rates, the motion and
    /// loads at the step's end, substeps) by swapping `next` into `out`; then, if
    /// `steps.commit_more` says there is any, the rest: the sample history or the rate filter,
    /// the warning outside the credible data, the regime. Nothing if no step is staged.
    fn commit(&mut self, log: &mut dyn Log) {
        if !std::mem::replace(&mut self.steps.ready, false) {
            return;
        }
        std::mem::swap(&mut self.steps.out, &mut self.steps.next);
        if self.steps.commit_more {
            self.commit_more(log);
        }
    }

    /// What `commit` does beyond the swap, when `steps.commit_more` (set by `finish_staging`).
    #[inline(never)]
    fn commit_more(&mut self, log: &mut dyn Log) {
        let StagedStep { t, ref sm } = self.staged;
        if self.rates == RatesMode::Differentiate {
            let values = [sm.pitch.value, sm.plunge.value, sm.velocity.value];
            for (hist, v) in self.history.iter_mut().zip(values) {
                hist.push(t, v);
            }
        }
        if self.rates == RatesMode::Filtered {
            self.start_filter.filter = self.filter_at(t);
        }
        let t_end = self.steps.out.time_now;
        // The end loads are the instance's now; copied only for the warning.
        if let Some(loads) = self.steps.out.loads.as_ref().filter(|l| l.outside_credible_range).copied() {
            self.warn_once_outside_data(t_end, &loads, log);
        }
        self.note_regime(t_end, Self::end_velocity(&self.steps.out, &self.inputs), log);
    }

    /// The first time the effective angle leaves the range where the airfoil data are
    /// credible, a warning that says so (once per instance).
    fn warn_once_outside_data(&mut self, t_end: f64, loads: &Loads, log: &mut dyn Log) {
        if !loads.outside_credible_range || self.warned_outside_data {
            return;
        }
        self.warned_outside_data = true;
        let alpha_deg = loads.alpha_eff_rad.to_degrees();
        let message = match self.config.polar.as_deref() {
            Some(p) => format!(
                "alpha_eff = {alpha_deg:.6} deg at t = {t_end} s is outside the angles of polar_file {} \
                 ({} to {} deg): the table is clamped to its end values (warned once)",
                p.file,
                p.alpha_deg[0],
                p.alpha_deg[p.alpha_deg.len() - 1]
            ),
            None => format!(
                "alpha_eff = {alpha_deg:.2} deg at t = {t_end} s is outside the range where the {:?} data are \
                 credible (attached flow); results there are extrapolated (warned once)",
                self.config.airfoil
            ),
        };
        log.log(Severity::Warning, &message);
    }

    /// Number of equal substeps for a step of `h` seconds, given the fastest
    /// aerodynamic rate over the step (1/s).
    fn substeps(params: &SlaveParameters, h: f64, rate: f64) -> ModelResult<usize> {
        let stable = if rate > 0.0 { RK4_STABLE_RADIUS / rate } else { f64::INFINITY };
        let dt = params.max_step_s.min(stable);
        // A relative slack of 1e-9 keeps the count from jumping when h is one ulp above a
        // multiple of dt (a host passing t(k+1) - t(k) instead of its nominal step).
        let n = (h / dt * (1.0 - 1e-9)).ceil().max(1.0);
        if !(n <= MAX_SUBSTEPS_PER_STEP) {
            return Err(ModelError(format!(
                "communicationStepSize = {h} s would need {n:.3e} substeps of at most {dt:.3e} s \
                 (max_step = {} s, fastest aerodynamic rate {rate:.3e} 1/s); at most {MAX_SUBSTEPS_PER_STEP:.0e} \
                 are allowed per step: use a smaller communication step",
                params.max_step_s
            )));
        }
        Ok(n as usize)
    }

    /// Integrates the states over `[s0, s0 + dt]` of the step, with one RK4 step, or
    /// two if |alpha_eff| crosses the static stall angle inside it: the static data have
    /// a kink there, and a step that ends on it keeps RK4's accuracy. `start` is the model
    /// at `s0` (the previous substep's end), `end` the model at `s0 + dt` if the caller has it
    /// (built at that same motion: the same instant); returns the states and the model at the end.
    #[allow(clippy::too_many_arguments)]
    fn substep<'c>(
        config: &'c AeroConfig,
        cache: &mut MachCache,
        sm: &StepMotion,
        x: &AeroState,
        start: AeroInstant<'c>,
        end: Option<&AeroInstant<'c>>,
        s0: f64,
        dt: f64,
    ) -> (AeroState, AeroInstant<'c>) {
        let m0 = sm.at(s0);
        let m1 = match end {
            Some(e) => *e.motion(),
            None => sm.at(s0 + dt),
        };
        let split = config.stall_crossing_fraction(&m0, &m1).filter(|f| *f > 1e-6 && *f < 1.0 - 1e-6);
        let mut one = |x: &AeroState, i0: AeroInstant<'c>, a: f64, b: f64, known: Option<&AeroInstant<'c>>| {
            let im = config.at_motion_cached(&sm.at(0.5 * (a + b)), cache);
            let i1 = match known {
                Some(e) => *e,
                None => config.at_motion_cached(&sm.at(b), cache),
            };
            (i0.rk4_step_to(&im, &i1, x, b - a), i1)
        };
        match split {
            None => one(x, start, s0, s0 + dt, end),
            Some(f) => {
                let sc = s0 + f * dt;
                let (y, crossing) = one(x, start, s0, sc, None);
                one(&y, crossing, sc, s0 + dt, end)
            }
        }
    }
}

/// The options of issue 16: `initial_state` (the steady start) and `rates` = filtered (the
/// state-variable filter of [`crate::rate_filter`]), with their parameter
/// `rate_filter_frequency` and their block of the FMU state.
impl DynamicStall {
    /// The Real parameter of these options at table index `i`.
    fn start_filter_real(&mut self, i: usize) -> Option<&mut f64> {
        match i {
            idx::RATE_FILTER_FREQUENCY => Some(&mut self.start_filter.rate_filter_hz),
            _ => None,
        }
    }

    /// `rate_filter_frequency` must be at least its declared minimum.
    fn check_start_filter_real(i: usize, value: f64) -> ModelResult<()> {
        if i == idx::RATE_FILTER_FREQUENCY && !(value >= MIN_RATE_FILTER_HZ) {
            return Err(ModelError(format!(
                "rate_filter_frequency = {value} Hz: must be at least {MIN_RATE_FILTER_HZ} Hz"
            )));
        }
        Ok(())
    }

    /// The newest samples of pitch, plunge and velocity (the inputs as set).
    fn samples(&self) -> [f64; 3] {
        [self.inputs.pitch_rad, self.inputs.plunge_m, self.inputs.velocity_mps]
    }

    /// The rate filter advanced to the inputs as set, taken at `t`.
    fn filter_at(&self, t: f64) -> RateFilter {
        self.start_filter.filter.advanced(self.start_filter.rate_filter_hz, t, self.samples())
    }

    /// `rates` = filtered: the rate, acceleration and jerk of each sampled input from its
    /// filter at `t`; a derivative the host set replaces the filter's (as in differentiate).
    fn filtered_rates(&self, t: f64, sm: &mut StepMotion) {
        let filter = self.filter_at(t);
        let omega = crate::rate_filter::angular(self.start_filter.rate_filter_hz);
        let hd = &self.steps.out.host_derivatives;
        let channels = [&mut sm.pitch, &mut sm.plunge, &mut sm.velocity];
        for (k, ch) in channels.into_iter().enumerate() {
            let (rate, acc) = filter.channels[k].rates(omega);
            ch.rate = if hd.set[k][0] { hd.value[k][0] } else { rate };
            ch.acc = if hd.set[k][1] { hd.value[k][1] } else { acc };
        }
    }

    /// At fmi2ExitInitializationMode: the rate filter at rest at the initial samples, and
    /// with `initial_state` = steady the aerodynamic states at the fixed point of the
    /// initial motion (on the branch of the stall switch in use). On error, unchanged.
    fn start_states(&mut self) -> ModelResult<()> {
        let before = self.start_filter.filter;
        if self.rates == RatesMode::Filtered {
            self.start_filter.filter = RateFilter::at_rest(self.steps.out.time_now, self.samples());
        }
        if self.start_filter.initial_state == InitialState::Steady {
            let m = self.motion_now();
            if let Err(e) = self.config.check_motion(&m) {
                self.start_filter.filter = before;
                return Err(e.into());
            }
            let branch = self.branch();
            self.steps.out.states = self.config.at_motion_cached_in(&m, &mut self.mach_cache, branch).fixed_point();
        }
        self.steps.out.loads = None;
        Ok(())
    }

    /// The block of the FMU state that version 2 added (see `visit_state`): initial_state,
    /// rate_filter_frequency, whether rates = filtered (`filtered`: as saved), the filter.
    fn visit_start_and_filter(&mut self, v: &mut dyn StateVisitor, filtered: bool) -> ModelResult<()> {
        let sf = &mut self.start_filter;
        let mut code = initial_state_code(sf.initial_state);
        v.i32(&mut code)?;
        sf.initial_state = initial_state_kind(checked_code(idx::INITIAL_STATE, code)?);
        v.f64(&mut sf.rate_filter_hz)?;
        let mut filtered = filtered;
        v.bool(&mut filtered)?;
        if filtered {
            if self.rates == RatesMode::Inputs {
                return Err(ModelError("serialized FMU state is corrupt: rates = inputs and filtered".into()));
            }
            self.rates = RatesMode::Filtered;
        }
        let f = &mut sf.filter;
        v.f64(&mut f.t)?;
        for c in f.channels.iter_mut() {
            for x in [&mut c.value, &mut c.rate, &mut c.input, &mut c.input_slope] {
                v.f64(x)?;
            }
        }
        Ok(())
    }
}

/// The least `rate_filter_frequency` (its `min` in the model description), Hz.
pub const MIN_RATE_FILTER_HZ: f64 = 1.0;

/// Low speed and reverse flow (issue 14): the communication step that reaches below
/// `min_velocity` anywhere, and the regime bookkeeping. See `docs/low-speed.md`.
impl DynamicStall {
    /// A step of `h` from `t` whose velocity goes below min_velocity somewhere in it
    /// (`reverse_flow` = handled): n equal RK4 substeps of [`LowSpeed::derivatives`]
    /// (the clamped model blended with the relaxation to its steady states), n bounded by
    /// `max_step` and by the fastest rate at the step's start, middle, end and lowest
    /// speed — never faster than at min_velocity. The end loads are those of the regime
    /// the step ends in. Stages the step (`Model::stage_step`).
    fn do_step_low_speed(&mut self, t: f64, h: f64, sm: &StepMotion) -> ModelResult<()> {
        let ls = self.low_speed.model;
        let (s_low, _) = Self::lowest_velocity(sm, h);
        let probes = [sm.at(0.0), sm.at(0.5 * h), sm.at(h), sm.at(s_low)];
        for m in &probes {
            self.check_motion(m)?;
        }
        // The highest speed of the step (for |M| < 1 on the reverse side): the polynomial's
        // ends and its extremum.
        let v = &sm.velocity;
        if v.acc != 0.0 {
            let s = -v.rate / v.acc;
            if s > 0.0 && s < h {
                self.check_motion(&sm.at(s))?;
            }
        }
        let config = &self.config;
        let cache = &mut self.mach_cache;
        let rate = probes.iter().map(|m| ls.fastest_rate_per_s(config, m, cache)).fold(0.0, f64::max);
        let n = Self::substeps(&self.params, h, rate)?;
        let dt = h / n as f64;
        let mut x = self.steps.out.states;
        for k in 0..n {
            let s0 = k as f64 * dt;
            let mut f = |s: f64, y: &AeroState| {
                let m = sm.at(s);
                if ls.regime(m.velocity_mps) == Regime::Normal {
                    config.at_motion_cached(&m, cache).derivatives(y)
                } else {
                    ls.derivatives(config, &m, y, cache, StallBranch::Natural)
                }
            };
            x = crate::ode::rk4_step(&mut f, s0, &x, dt);
        }
        let m1 = sm.at(h);
        Self::check_states(&x, t)?;
        let loads = if ls.regime(m1.velocity_mps) == Regime::Normal {
            config.at_motion_cached(&m1, cache).loads_cached(&x, cache)
        } else {
            ls.loads(config, &m1, &x, cache)
        };
        Self::check_loads(&loads, t)?;
        let next = &mut *self.steps.next;
        (next.states, next.current, next.loads, next.substeps_last_step) =
            (x, CurrentMotion::EndOfStep(m1), Some(loads), n as i32);
        self.finish_staging(t, h, *sm);
        Ok(())
    }

    /// Records the regime at the communication point `t` and, on entry into the
    /// low-speed or the reverse regime, logs one warning naming the time and the speed.
    fn note_regime(&mut self, t: f64, v: f64, log: &mut dyn Log) {
        let regime = self.low_speed.regime(v);
        let before = std::mem::replace(&mut self.low_speed.regime_last, regime);
        if regime == before || regime == Regime::Normal {
            return;
        }
        let vmin = self.low_speed.model.min_velocity_mps;
        let what = match regime {
            Regime::LowSpeed => format!(
                "|velocity| < min_velocity = {vmin} m/s: the unsteady model is blended to the static airfoil data and \
                 its states relax to their steady values"
            ),
            _ => format!(
                "velocity <= -min_velocity = -{vmin} m/s: flow from the trailing edge, static airfoil data at the \
                 resultant angle (alpha +- 180 deg)"
            ),
        };
        log.log(
            Severity::Warning,
            &format!("t = {t} s: velocity = {v} m/s: entering the {} regime ({what}); warned once per entry", regime.name()),
        );
    }
}

/// An enumeration code read from an FMU state: refused unless the variable has that item.
fn checked_code(i: usize, code: i32) -> ModelResult<i32> {
    let v = &DESCRIPTION.variables[i];
    match v.item_name(code) {
        Some(_) => Ok(code),
        None => Err(ModelError(format!("serialized FMU state is corrupt: {} = {code}", v.name))),
    }
}

impl StateFields for DynamicStall {
    /// The FMU state, each field once: the configuration (model, airfoil, Mach source,
    /// the Real parameters in table order, rates, polar_file), the inputs in table order,
    /// the host's input derivatives, the rate history, the aerodynamic states, the motion
    /// at the end of the last step, the step's bookkeeping, and the polar's rows (values
    /// only, so that a fresh instance restores it without the file).
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> ModelResult<()> {
        let mut model = model_code(self.config.model);
        v.i32(&mut model)?;
        self.config.model = model_kind(checked_code(idx::MODEL, model)?);
        let mut airfoil = airfoil_code(self.config.airfoil);
        v.i32(&mut airfoil)?;
        self.config.airfoil = airfoil_kind(checked_code(idx::AIRFOIL, airfoil)?);
        v.bool(&mut self.config.mach_from_velocity)?;
        for i in 0..DESCRIPTION.variables.len() {
            if let Some(x) = real_parameter(&mut self.config, &mut self.params, i) {
                v.f64(x)?;
            }
        }
        // Version 1 knew inputs and differentiate only; filtered is its own flag in the
        // block of version 2 below.
        let mut rates_inputs = self.rates == RatesMode::Inputs;
        v.bool(&mut rates_inputs)?;
        let filtered = self.rates == RatesMode::Filtered;
        self.rates = if rates_inputs { RatesMode::Inputs } else { RatesMode::Differentiate };
        v.string(&mut self.polar_file)?;
        for i in 0..DESCRIPTION.variables.len() {
            if let Some(x) = input(&mut self.inputs, i) {
                v.f64(x)?;
            }
        }
        let hd = &mut self.steps.out.host_derivatives;
        for (values, set) in hd.value.iter_mut().zip(hd.set.iter_mut()) {
            for (x, is_set) in values.iter_mut().zip(set.iter_mut()) {
                v.f64(x)?;
                v.bool(is_set)?;
            }
        }
        let pr = &mut self.steps.out.previous_rates;
        v.f64(&mut pr.t)?;
        v.f64s(&mut pr.value)?;
        for o in pr.order.iter_mut() {
            v.u32(o)?;
            *o = (*o).min(2);
        }
        for hist in self.history.iter_mut() {
            v.f64s(&mut hist.t)?;
            v.f64s(&mut hist.x)?;
            let mut len = hist.len as u32;
            v.u32(&mut len)?;
            hist.len = (len as usize).min(crate::kinematics::HISTORY);
        }
        v.f64s(self.steps.out.states.as_mut_slice())?;
        let mut end_of_step = matches!(self.steps.out.current, CurrentMotion::EndOfStep(_));
        v.bool(&mut end_of_step)?;
        self.steps.out.current = if end_of_step {
            let mut m = match self.steps.out.current {
                CurrentMotion::EndOfStep(m) => m.to_array(),
                CurrentMotion::FromInputs => [0.0; 8],
            };
            v.f64s(&mut m)?;
            CurrentMotion::EndOfStep(Motion::from_array(m))
        } else {
            CurrentMotion::FromInputs
        };
        v.i32(&mut self.steps.out.substeps_last_step)?;
        v.bool(&mut self.warned_outside_data)?;
        v.f64(&mut self.steps.out.time_now)?;
        let mut has_polar = self.config.polar.is_some();
        v.bool(&mut has_polar)?;
        if has_polar {
            let (mut file, mut columns) = match self.config.polar.as_deref() {
                Some(p) => (p.file.clone(), [p.alpha_deg.clone(), p.cl.clone(), p.cd.clone(), p.cm.clone()]),
                None => (String::new(), Default::default()),
            };
            v.string(&mut file)?;
            let mut rows = columns[0].len() as u32;
            v.u32(&mut rows)?;
            let rows = rows as usize;
            v.expect_bytes(rows.saturating_mul(32))?;
            for column in columns.iter_mut() {
                column.resize(rows, 0.0);
                v.f64s(column)?;
            }
            if v.reading() {
                let [a, cl, cd, cm] = columns;
                let polar = Polar::from_rows(&file, a, cl, cd, cm)
                    .map_err(|e| ModelError(format!("serialized FMU state is corrupt: {e}")))?;
                self.config.polar = Some(Arc::new(self.params.apply_lift_line(polar)));
            }
        }
        // Model Exchange only (absent from a Co-Simulation state, whose bytes are unchanged).
        if self.model_exchange {
            v.bool(&mut self.frozen_stalled)?;
        }
        // ---- State version 2 and later: every field added since version 1, here. ----
        // A version-1 state has none of them and restores to the behaviour it was saved
        // with: initial_state = zero, no rate filter, velocity <= 0 refused (no low-speed band).
        if v.version() >= 2 {
            self.visit_start_and_filter(v, filtered)?;
            // Issue 14's low-speed fields.
            let ls = &mut self.low_speed;
            v.f64(&mut ls.model.min_velocity_mps)?;
            let mut reverse_flow = match ls.reverse_flow {
                ReverseFlow::Error => idx::REVERSE_FLOW_ERROR,
                ReverseFlow::Handled => idx::REVERSE_FLOW_HANDLED,
            };
            v.i32(&mut reverse_flow)?;
            ls.reverse_flow = reverse_flow_kind(checked_code(idx::REVERSE_FLOW, reverse_flow)?);
            let mut regime = ls.regime_last.code();
            v.i32(&mut regime)?;
            ls.regime_last = Regime::from_code(regime)
                .ok_or_else(|| ModelError(format!("serialized FMU state is corrupt: regime = {regime}")))?;
        } else {
            self.start_filter.initial_state = InitialState::Zero;
            self.low_speed.reverse_flow = ReverseFlow::Error;
            self.low_speed.regime_last = Regime::Normal;
        }
        // ---- end of the version-2 block ----
        if v.reading() {
            self.steps.out.loads = None;
        }
        Ok(())
    }
}

impl Model for DynamicStall {
    fn description(&self) -> &'static Description {
        &DESCRIPTION
    }

    fn get_real(&mut self, i: usize) -> ModelResult<f64> {
        // The outputs a host reads every step first, each one field of the loads lent.
        match i {
            idx::CL => return self.with_loads(|l| l.cl),
            idx::CM => return self.with_loads(|l| l.cm),
            idx::CD => return self.with_loads(|l| l.cd),
            idx::LIFT => return self.with_loads(|l| l.lift_n),
            idx::MOMENT => return self.with_loads(|l| l.moment_nm),
            idx::DRAG => return self.with_loads(|l| l.drag_n),
            idx::ALPHA_EFF => return self.with_loads(|l| l.alpha_eff_rad),
            idx::MACH => return self.with_loads(|l| l.mach),
            idx::LIFT_CIRCULATORY_RATE => return self.with_loads(|l| l.lift_circulatory_rate),
            _ => {}
        }
        if let Some(x) = input(&mut self.inputs, i) {
            return Ok(*x);
        }
        if let Some(x) = real_parameter(&mut self.config, &mut self.params, i) {
            return Ok(*x);
        }
        if let Some(x) = self.start_filter_real(i) {
            return Ok(*x);
        }
        if i == idx::MIN_VELOCITY {
            return Ok(self.low_speed.model.min_velocity_mps);
        }
        let state = |k: usize| self.steps.out.states[k];
        use crate::aero::state as s;
        let second_derivative = match i {
            idx::DER_LIFT_CIRCULATORY_AUX => Some(s::LIFT_CIRCULATORY_AUX),
            idx::DER_LIFT_STALL_RATE => Some(s::LIFT_STALL_RATE),
            idx::DER_MOMENT_STALL_RATE => Some(s::MOMENT_STALL_RATE),
            idx::DER_DRAG_STALL_RATE => Some(s::DRAG_STALL_RATE),
            _ => None,
        };
        if let Some(k) = second_derivative {
            return Ok(self.current_derivatives()?[k]);
        }
        Ok(match i {
            idx::LIFT_CIRCULATORY_STATE => state(s::LIFT_CIRCULATORY),
            idx::LIFT_CIRCULATORY_AUX => state(s::LIFT_CIRCULATORY_AUX),
            idx::LIFT_STALL_STATE => state(s::LIFT_STALL),
            idx::LIFT_STALL_RATE => state(s::LIFT_STALL_RATE),
            idx::MOMENT_STALL_STATE => state(s::MOMENT_STALL),
            idx::MOMENT_STALL_RATE => state(s::MOMENT_STALL_RATE),
            idx::DRAG_STALL_STATE => state(s::DRAG_STALL),
            idx::DRAG_STALL_RATE => state(s::DRAG_STALL_RATE),
            _ => return Err(ModelError(format!("no Real variable at index {i}"))),
        })
    }

    fn checks_real(&self, i: usize) -> bool {
        // Co-Simulation: any finite input is accepted when set (see check_real).
        self.model_exchange || input(&mut Motion::default(), i).is_none()
    }

    fn check_real(&self, i: usize, value: f64) -> ModelResult<()> {
        // Inputs are checked where the step uses them (check_motion); only a parameter
        // is tried, on a copy of the configuration. In Model Exchange there is no step: an
        // input is checked where it is set, with the other inputs as they are, so that the
        // instance always holds a motion its derivatives can be evaluated at.
        let mut trial = self.inputs;
        if let Some(slot) = input(&mut trial, i) {
            if self.model_exchange {
                *slot = value;
                self.check_motion(&trial)?;
            }
            return Ok(());
        }
        Self::check_start_filter_real(i, value)?;
        if i == idx::MIN_VELOCITY && !(value > 0.0 && value.is_finite()) {
            return Err(ModelError(format!(
                "min_velocity = {value} m/s: the speed below which the low-speed regime applies must be > 0"
            )));
        }
        let mut config = self.config.clone();
        let mut params = self.params;
        if let Some(slot) = real_parameter(&mut config, &mut params, i) {
            *slot = value;
            if !(params.max_step_s > 0.0) {
                return Err(ModelError(format!("max_step = {} s: must be > 0", params.max_step_s)));
            }
            if !(params.polar_lift_slope_per_rad >= 0.0) {
                return Err(ModelError(format!(
                    "polar_lift_slope = {} 1/rad: must be > 0, or 0 to fit it from the table",
                    params.polar_lift_slope_per_rad
                )));
            }
            config.validate()?;
        }
        Ok(())
    }

    fn set_real(&mut self, i: usize, value: f64) {
        if let Some(slot) = input(&mut self.inputs, i) {
            *slot = value;
            self.inputs_changed();
        } else if let Some(slot) = real_parameter(&mut self.config, &mut self.params, i) {
            // A parameter changes the loads, not the motion.
            *slot = value;
            self.steps.out.loads = None;
        } else if let Some(slot) = self.start_filter_real(i) {
            *slot = value;
            self.inputs_changed();
        } else if i == idx::MIN_VELOCITY {
            self.low_speed.model.min_velocity_mps = value;
            self.steps.out.loads = None;
        }
    }

    fn get_integer(&mut self, i: usize) -> ModelResult<i32> {
        Ok(match i {
            idx::MODEL => model_code(self.config.model),
            idx::AIRFOIL => airfoil_code(self.config.airfoil),
            idx::RATES => rates_code(self.rates),
            idx::INITIAL_STATE => initial_state_code(self.start_filter.initial_state),
            idx::SUBSTEPS => self.steps.out.substeps_last_step,
            idx::REVERSE_FLOW => match self.low_speed.reverse_flow {
                ReverseFlow::Error => idx::REVERSE_FLOW_ERROR,
                ReverseFlow::Handled => idx::REVERSE_FLOW_HANDLED,
            },
            idx::REGIME => self.current_regime().code(),
            _ => return Err(ModelError(format!("no Integer variable at index {i}"))),
        })
    }

    fn set_integer(&mut self, i: usize, value: i32) {
        match i {
            idx::MODEL => self.config.model = model_kind(value),
            idx::AIRFOIL => self.config.airfoil = airfoil_kind(value),
            idx::RATES => self.rates = rates_mode(value),
            idx::INITIAL_STATE => self.start_filter.initial_state = initial_state_kind(value),
            idx::REVERSE_FLOW => self.low_speed.reverse_flow = reverse_flow_kind(value),
            _ => {}
        }
        self.inputs_changed();
    }

    fn get_boolean(&mut self, i: usize) -> ModelResult<bool> {
        match i {
            idx::MACH_FROM_VELOCITY => Ok(self.config.mach_from_velocity),
            idx::STALLED => self.with_loads(|l| l.stalled),
            _ => Err(ModelError(format!("no Boolean variable at index {i}"))),
        }
    }

    fn set_boolean(&mut self, i: usize, value: bool) {
        if i == idx::MACH_FROM_VELOCITY {
            self.config.mach_from_velocity = value;
        }
        self.inputs_changed();
    }

    fn get_string(&mut self, i: usize) -> ModelResult<&str> {
        match i {
            idx::POLAR_FILE => Ok(&self.polar_file),
            _ => Err(ModelError(format!("no String variable at index {i}"))),
        }
    }

    fn set_string(&mut self, i: usize, value: &str) {
        if i == idx::POLAR_FILE {
            self.polar_file = value.to_owned();
        }
    }

    fn set_input_derivative(&mut self, i: usize, order: i32, value: f64) {
        if let (Some(k), 1..=2) = (channel_of(i), order) {
            let o = (order - 1) as usize;
            self.steps.out.host_derivatives.value[k][o] = value;
            self.steps.out.host_derivatives.set[k][o] = true;
            self.inputs_changed();
        }
    }

    fn enter_initialization(&mut self, start_time: f64, env: &Environment, log: &mut dyn Log) -> ModelResult<()> {
        self.config.validate()?;
        self.config.polar = None;
        if self.config.airfoil == AirfoilKind::Table {
            let path = resolve_polar_file(&self.polar_file, env)?;
            let polar = Polar::read(&path).map_err(|e| ModelError(e.to_string()))?;
            let polar = self.params.apply_lift_line(polar);
            let l = polar.linear;
            log.log(
                Severity::Info,
                &format!(
                    "polar_file {}: {} rows, lift slope {:.5}/deg, zero-lift angle {:.3} deg, attached range \
                     {:.2}..{:.2} deg, Cd0 {:.4}, Cm0 {:.4}",
                    path.display(),
                    polar.alpha_deg.len(),
                    l.lift_slope_per_deg,
                    l.zero_lift_deg,
                    l.stall_lower_deg,
                    l.stall_upper_deg,
                    l.cd0,
                    l.cm0
                ),
            );
            self.config.polar = Some(Arc::new(polar));
        }
        if self.config.airfoil == AirfoilKind::Naca23010 && self.config.model != ModelKind::QuasiSteady {
            log.log(
                Severity::Info,
                "airfoil = naca23010: Appendix II gives linear data only; the stall states stay at zero",
            );
        }
        self.steps.out.time_now = start_time;
        self.inputs_changed();
        Ok(())
    }

    fn exit_initialization(&mut self, log: &mut dyn Log) -> ModelResult<()> {
        if self.model_exchange {
            if self.rates != RatesMode::Inputs {
                let (name, code) = match self.rates {
                    RatesMode::Filtered => ("filtered", idx::RATES_FILTERED),
                    _ => ("differentiate", idx::RATES_DIFFERENTIATE),
                };
                return Err(ModelError(format!(
                    "rates = {name} ({code}): Model Exchange has no communication steps to {} the \
                     pitch, plunge and velocity samples over; set rates = inputs (1) and give pitch_rate, \
                     pitch_acceleration, plunge_velocity, plunge_acceleration and velocity_rate as inputs",
                    if self.rates == RatesMode::Filtered { "filter" } else { "difference" }
                )));
            }
            // The initial value of the discrete state `stalled`, then the states on its branch.
            let frozen = self.frozen_stalled;
            self.update_discrete_states(log)?;
            if let Err(e) = self.start_states() {
                self.frozen_stalled = frozen;
                self.steps.out.loads = None;
                return Err(e);
            }
            return Ok(());
        }
        self.start_states()
    }

    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> ModelResult<()> {
        self.stage_step(t, h)?;
        self.commit_staged(log);
        Ok(())
    }

    fn stage_step(&mut self, t: f64, h: f64) -> ModelResult<bool> {
        // Decide, integrate and check on copies; the instance changes only in `commit_staged`.
        self.steps.ready = false;
        let sm = self.step_motion(t);
        if self.low_speed.reverse_flow == ReverseFlow::Handled
            && Self::lowest_velocity(&sm, h).1 < self.low_speed.model.min_velocity_mps
        {
            self.do_step_low_speed(t, h, &sm)?;
            return Ok(true);
        }
        let [m0, mm, m1] = self.check_step_motion(&sm, h)?;
        let config = &self.config;
        let cache = &mut self.mach_cache;
        // Three bindings, not an array: each instant is built where it stays (an array of
        // them was built and then moved, ≈ 150 instructions per step).
        let i0 = config.at_motion_cached(&m0, cache);
        let im = config.at_motion_cached(&mm, cache);
        let i1 = config.at_motion_cached(&m1, cache);
        let stages = [&i0, &im, &i1];
        let n = Self::plan_substeps(&self.params, h, stages)?;
        let x = Self::integrate(config, cache, &sm, &self.steps.out.states, stages, n, h);
        Self::check_states(&x, t)?;
        // The results go straight into `next` (a temporary moved there stalled store forwarding)
        // and are checked there; `out`, what the instance holds, is untouched until the commit.
        let next = &mut *self.steps.next;
        let loads = next.loads.insert(stages[2].loads_cached(&x, cache));
        Self::check_loads(loads, t)?;
        (next.states, next.current, next.substeps_last_step) = (x, CurrentMotion::EndOfStep(m1), n as i32);
        self.finish_staging(t, h, sm);
        Ok(true)
    }

    fn commit_staged(&mut self, log: &mut dyn Log) {
        self.commit(log);
    }

    fn discard_staged(&mut self) {
        self.steps.ready = false;
    }

    state_methods!();

    fn set_model_exchange(&mut self) {
        self.model_exchange = true;
    }

    fn continuous_states(&self, x: &mut [f64]) {
        x.copy_from_slice(self.steps.out.states.as_slice());
    }

    fn set_continuous_states(&mut self, x: &[f64]) {
        self.steps.out.states.copy_from_slice(x);
        self.steps.out.loads = None;
    }

    fn set_time(&mut self, t: f64) {
        self.steps.out.time_now = t;
    }

    fn derivatives(&mut self, dx: &mut [f64]) -> ModelResult<()> {
        dx.copy_from_slice(self.current_derivatives()?.as_slice());
        Ok(())
    }

    /// Exact, by forward-mode AD through the same aerodynamics ([`AeroConfig::directional_in`],
    /// one dual pass). Model Exchange: ∂(derivatives, outputs)/∂(states, inputs) at the present
    /// inputs and states, on the branch frozen at the last event. Co-Simulation:
    /// ∂outputs/∂inputs of the outputs computed from the inputs set at the present communication
    /// point, the states held — with `rates` = differentiate the rates are the differentiator's
    /// (affine in the newest samples), so a pitch seed moves the pitch rate and acceleration too
    /// and the rate inputs, being ignored, have no effect.
    fn directional_derivative(&mut self, unknowns: &[usize], knowns: &[usize], seed: &[f64], out: &mut [f64]) -> ModelResult<()> {
        use crate::aero::derivatives::{INPUT_NAMES, OUTPUT_NAMES};
        let name = |i: usize| DESCRIPTION.variables[i].name;
        let input_slot = |i: usize| INPUT_NAMES.iter().position(|n| *n == name(i));
        let state_slot = |i: usize| DESCRIPTION.states.iter().position(|&s| s == i);
        let mut du = [0.0; 8];
        let mut dx = AeroState::zeros();
        for (&j, &s) in knowns.iter().zip(seed) {
            match (input_slot(j), state_slot(j)) {
                (Some(k), _) => du[k] += s,
                (None, Some(k)) if self.model_exchange => dx[k] += s,
                (None, Some(_)) => {
                    return Err(ModelError(format!(
                        "{}: an aerodynamic state is not a known variable of a Co-Simulation directional \
                         derivative (the knowns are the inputs)",
                        name(j)
                    )))
                }
                _ => {
                    return Err(ModelError(format!(
                        "{}: not a known variable of a directional derivative (the inputs{})",
                        name(j),
                        if self.model_exchange { " and the continuous states" } else { "" }
                    )))
                }
            }
        }
        let (m, dm) = if self.model_exchange || self.rates == RatesMode::Inputs {
            (if self.model_exchange { self.inputs } else { self.step_motion(self.now()).at(0.0) }, Motion::from_array(du))
        } else {
            // rates = differentiate: the motion now is affine in the samples of pitch, plunge,
            // velocity (the history fixed), so the difference of two evaluations a unit apart
            // along the seed is its exact derivative (to rounding).
            let base = self.step_motion(self.now()).at(0.0);
            let scale = [du[0], du[3], du[6]].iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let mut dm = Motion::default();
            if scale > 0.0 {
                let saved = self.inputs;
                self.inputs.pitch_rad += du[0] / scale;
                self.inputs.plunge_m += du[3] / scale;
                self.inputs.velocity_mps += du[6] / scale;
                let moved = self.step_motion(self.now()).at(0.0);
                self.inputs = saved;
                let (b, mv) = (base.to_array(), moved.to_array());
                dm = Motion::from_array(std::array::from_fn(|k| (mv[k] - b[k]) * scale));
            }
            (base, dm)
        };
        self.check_motion(&m)?;
        if self.low_speed.applies(m.velocity_mps) {
            return Err(ModelError(format!(
                "velocity = {} m/s is in the {} regime (below min_velocity = {} m/s): directional derivatives are \
                 provided in the normal regime only (docs/low-speed.md)",
                m.velocity_mps,
                self.low_speed.regime(m.velocity_mps).name(),
                self.low_speed.model.min_velocity_mps
            )));
        }
        let (dxdot, dy) = self.config.directional_in(&m, &self.steps.out.states, &dm, &dx, self.branch());
        for (slot, &i) in out.iter_mut().zip(unknowns) {
            *slot = if let Some(k) = OUTPUT_NAMES.iter().position(|n| *n == name(i)) {
                dy[k]
            } else if let (true, Some(k)) = (self.model_exchange, DESCRIPTION.derivatives.iter().position(|&d| d == i)) {
                dxdot[k]
            } else {
                return Err(ModelError(format!(
                    "{}: not an unknown of a directional derivative (the Real outputs{})",
                    name(i),
                    if self.model_exchange { " and the states' derivatives" } else { "" }
                )));
            };
        }
        Ok(())
    }

    fn event_indicators(&mut self, z: &mut [f64]) -> ModelResult<()> {
        if let Some(z0) = z.first_mut() {
            *z0 = self.current_stall_margin_deg()?;
        }
        Ok(())
    }

    fn update_discrete_states(&mut self, log: &mut dyn Log) -> ModelResult<bool> {
        let margin = self.current_stall_margin_deg()?;
        let stalled = margin >= 0.0;
        let changed = stalled != self.frozen_stalled;
        if changed {
            log.log(
                Severity::Info,
                &format!(
                    "t = {} s: stalled = {stalled} (|alpha_eff| - theta_d = {margin:.3e} deg): the stall equations \
                     switch {}",
                    self.steps.out.time_now,
                    if stalled { "on" } else { "off" }
                ),
            );
            self.frozen_stalled = stalled;
            self.steps.out.loads = None;
        }
        // The regime (an output; its warning once per entry, here at events in Model Exchange).
        let before = self.low_speed.regime_last;
        self.note_regime(self.steps.out.time_now, self.motion_now().velocity_mps, log);
        Ok(changed || self.low_speed.regime_last != before)
    }
}

#[cfg(test)]
#[path = "dynamic_stall_low_speed_tests.rs"]
mod low_speed_tests;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state_codec::{Reader, Writer};
    use crate::model::{NoLog, Start};

    /// Collects what the model logs.
    #[derive(Default)]
    pub(super) struct Collect(pub(super) Vec<(Severity, String)>);
    impl Log for Collect {
        fn log(&mut self, severity: Severity, message: &str) {
            self.0.push((severity, message.to_owned()));
        }
    }

    fn initialized(set: impl FnOnce(&mut DynamicStall)) -> DynamicStall {
        let mut m = DynamicStall::new();
        set(&mut m);
        m.enter_initialization(0.0, &Environment::default(), &mut NoLog).unwrap();
        m.exit_initialization(&mut NoLog).unwrap();
        m
    }

    /// Truth: one source for defaults (docs/contract.md, Variables) — the safe API's
    /// `AeroConfig::default()` (the paper's Section III.A values) and the model
    /// description's start values are the same numbers, bit for bit.
    #[test]
    fn aero_defaults_equal_the_model_description_start_values() {
        let mut config = AeroConfig::default();
        let mut params = SlaveParameters::default();
        let mut compared = 0;
        for (i, v) in DESCRIPTION.variables.iter().enumerate() {
            if matches!(i, idx::MAX_STEP | idx::POLAR_LIFT_SLOPE | idx::POLAR_ZERO_LIFT_ANGLE) {
                continue; // the FMU's own parameters, not in AeroConfig
            }
            if let Some(x) = real_parameter(&mut config, &mut params, i) {
                assert_eq!(Start::Real(*x), v.start, "{}: AeroConfig::default() differs from the start value", v.name);
                compared += 1;
            }
        }
        // semichord, span, air_density, speed_of_sound, mach_number, 19 ONERA and 5 C(k) coefficients.
        assert_eq!(compared, 29);
        let start_int = |i: usize| match DESCRIPTION.variables[i].start {
            Start::Integer(x) => x,
            s => panic!("{s:?}"),
        };
        assert_eq!(model_code(config.model), start_int(idx::MODEL));
        assert_eq!(airfoil_code(config.airfoil), start_int(idx::AIRFOIL));
        assert_eq!(Start::Boolean(config.mach_from_velocity), DESCRIPTION.variables[idx::MACH_FROM_VELOCITY].start);
    }

    fn model_exchange(model: i32, inputs: &[(usize, f64)]) -> DynamicStall {
        let mut m = DynamicStall::new();
        m.set_model_exchange();
        m.set_integer(idx::MODEL, model);
        m.set_integer(idx::RATES, idx::RATES_INPUTS);
        m.enter_initialization(0.0, &Environment::default(), &mut NoLog).unwrap();
        for &(i, x) in inputs {
            m.set_real(i, x);
        }
        m.exit_initialization(&mut NoLog).unwrap();
        m
    }

    /// Truth: the right-hand side the Co-Simulation RK4 integrates is
    /// `AeroConfig::at_motion_cached(motion).derivatives(x)` (see `integrate`); Model
    /// Exchange's derivatives at the same motion and states are that, bit for bit, at
    /// attached and stalled points (after the event that set the branch), for every model.
    #[test]
    fn model_exchange_derivatives_are_the_cs_right_hand_side_bit_for_bit() {
        let x: Vec<f64> = (0..N_STATES).map(|k| 10.0 * (k as f64 + 1.0).sin()).collect();
        for model in [idx::MODEL_MODIFIED, idx::MODEL_PETOT, idx::MODEL_QUASI_STEADY] {
            for pitch_deg in [3.0, 13.0, 14.0, 22.0, 27.0, -18.0] {
                let inputs = [
                    (idx::PITCH, f64::to_radians(pitch_deg)),
                    (idx::PITCH_RATE, 0.7),
                    (idx::PITCH_ACCELERATION, -30.0),
                    (idx::PLUNGE_VELOCITY, 0.4),
                    (idx::PLUNGE_ACCELERATION, 2.0),
                    (idx::VELOCITY, 95.0),
                    (idx::VELOCITY_RATE, 12.0),
                ];
                let mut m = model_exchange(model, &inputs);
                m.set_continuous_states(&x);
                let mut dx = [0.0; N_STATES];
                m.derivatives(&mut dx).unwrap();
                let config = m.config().clone();
                let motion = m.inputs;
                let rhs = config.at_motion_cached(&motion, &mut MachCache::new()).derivatives(&AeroState::from_column_slice(&x));
                assert_eq!(dx.map(f64::to_bits), rhs.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>()[..], "model {model}, pitch {pitch_deg} deg");
                // The der(...) variables are the same numbers.
                assert_eq!(m.get_real(idx::DER_LIFT_STALL_RATE).unwrap().to_bits(), dx[3].to_bits());
                assert_eq!(m.get_real(idx::LIFT_CIRCULATORY_RATE).unwrap().to_bits(), dx[0].to_bits());
                // And the outputs are Co-Simulation's loads.
                let loads = config.loads(&motion, &AeroState::from_column_slice(&x));
                assert_eq!(m.get_real(idx::CL).unwrap().to_bits(), loads.cl.to_bits());
                assert_eq!(m.get_boolean(idx::STALLED).unwrap(), loads.stalled);
            }
        }
    }

    /// Truth: between events the branch stays the one of the last event (FMI 2.0: relations
    /// frozen in Continuous-Time Mode), and the two branches agree at θd, where all three
    /// stall deltas of Appendix I vanish; the event indicator is |α_eff| − θd(M).
    #[test]
    fn the_stall_branch_is_frozen_between_events_and_continuous_at_theta_d() {
        let theta_d = 15.0 * (1.0 - 0.3f64 * 0.3); // M = 99/330
        let mut m = model_exchange(idx::MODEL_MODIFIED, &[(idx::PITCH, f64::to_radians(10.0)), (idx::VELOCITY, 99.0)]);
        let x: Vec<f64> = (0..N_STATES).map(|k| k as f64).collect();
        m.set_continuous_states(&x);
        let mut z = [0.0];
        m.event_indicators(&mut z).unwrap();
        assert!((z[0] - (10.0 - theta_d)).abs() < 1e-12);
        // Past θd without an event: still the attached branch (ΔC = 0).
        m.set_real(idx::PITCH, f64::to_radians(20.0));
        let mut frozen = [0.0; N_STATES];
        m.derivatives(&mut frozen).unwrap();
        let cfg = m.config().clone();
        let xs = AeroState::from_column_slice(&x);
        let motion = m.inputs;
        let frozen_rhs = cfg.at_motion_cached_in(&motion, &mut MachCache::new(), StallBranch::Frozen { stalled: false }).derivatives(&xs);
        assert_eq!(frozen.to_vec(), frozen_rhs.as_slice().to_vec());
        assert!(!m.get_boolean(idx::STALLED).unwrap());
        // The event switches the branch and `stalled`.
        assert!(m.update_discrete_states(&mut NoLog).unwrap());
        assert!(m.get_boolean(idx::STALLED).unwrap());
        let mut stalled = [0.0; N_STATES];
        m.derivatives(&mut stalled).unwrap();
        assert_ne!(stalled, frozen);
        assert!(!m.update_discrete_states(&mut NoLog).unwrap(), "one update converges");
        // Continuity at θd: the continued stalled branch equals the attached one there.
        let at = |deg: f64, stalled: bool| {
            let mut mm = motion;
            mm.pitch_rad = f64::to_radians(deg);
            cfg.at_motion_cached_in(&mm, &mut MachCache::new(), StallBranch::Frozen { stalled }).derivatives(&xs)
        };
        let d = (at(theta_d, true) - at(theta_d, false)).amax();
        assert!(d < 1e-9 * at(theta_d, false).amax(), "{d}");
    }

    /// Truth: Co-Simulation's FMU state is byte for byte what it was before Model Exchange
    /// existed (tests/python/test_bit_identity.py holds the reference bytes); Model Exchange
    /// appends its one discrete state, and each refuses the other's bytes.
    #[test]
    fn model_exchange_adds_one_state_field_and_leaves_the_co_simulation_bytes_alone() {
        let cs = initialized(|m| m.set_integer(idx::RATES, idx::RATES_INPUTS));
        let me = model_exchange(idx::MODEL_MODIFIED, &[]);
        let (mut a, mut b) = (Writer::default(), Writer::default());
        cs.save(&mut a);
        me.save(&mut b);
        assert_eq!(b.bytes.len(), a.bytes.len() + 1);
        let mut fresh_me = me.clone();
        assert!(fresh_me.restore(&mut Reader::new(&a.bytes)).is_err());
        let mut fresh_cs = cs.clone();
        assert!(fresh_cs.restore(&mut Reader::new(&b.bytes)).is_err());
        fresh_me.restore(&mut Reader::new(&b.bytes)).unwrap();
        assert!(fresh_me.model_exchange);
    }

    /// Truth: the state layout of `aero::state` is the order of ModelStructure/Derivatives.
    #[test]
    fn the_declared_states_are_the_aerodynamic_state_vector() {
        use crate::aero::state as s;
        let by_state = [
            (s::LIFT_CIRCULATORY, idx::LIFT_CIRCULATORY_STATE, idx::LIFT_CIRCULATORY_RATE),
            (s::LIFT_CIRCULATORY_AUX, idx::LIFT_CIRCULATORY_AUX, idx::DER_LIFT_CIRCULATORY_AUX),
            (s::LIFT_STALL, idx::LIFT_STALL_STATE, idx::LIFT_STALL_RATE),
            (s::LIFT_STALL_RATE, idx::LIFT_STALL_RATE, idx::DER_LIFT_STALL_RATE),
            (s::MOMENT_STALL, idx::MOMENT_STALL_STATE, idx::MOMENT_STALL_RATE),
            (s::MOMENT_STALL_RATE, idx::MOMENT_STALL_RATE, idx::DER_MOMENT_STALL_RATE),
            (s::DRAG_STALL, idx::DRAG_STALL_STATE, idx::DRAG_STALL_RATE),
            (s::DRAG_STALL_RATE, idx::DRAG_STALL_RATE, idx::DER_DRAG_STALL_RATE),
        ];
        assert_eq!(DESCRIPTION.states.len(), N_STATES);
        for (k, var, der) in by_state {
            assert_eq!(DESCRIPTION.states[k], var);
            assert_eq!(DESCRIPTION.derivatives[k], der);
        }
        assert_eq!(DESCRIPTION.number_of_event_indicators, 1);
        assert!(DESCRIPTION.state_nominals.iter().all(|n| *n > 0.0));
    }

    /// Truth: RK4's stability bound |λ|h ≤ RK4_STABLE_RADIUS and max_step both bound the
    /// substep: a step of h = 0.01 s at max_step = 0.00314 s takes ceil(0.01/0.00314) = 4.
    #[test]
    fn plan_substeps_respects_max_step_and_the_stability_bound() {
        let params = SlaveParameters { max_step_s: 0.00314, ..Default::default() };
        assert_eq!(DynamicStall::substeps(&params, 0.01, 0.0).unwrap(), 4);
        // A rate of 2000 1/s allows h ≤ 2/2000 = 1 ms: 10 substeps for 0.01 s.
        assert_eq!(DynamicStall::substeps(&params, 0.01, 2000.0).unwrap(), 10);
        let e = DynamicStall::substeps(&params, 1.0e4, 0.0).unwrap_err();
        assert!(e.0.contains("communicationStepSize = 10000 s"), "{e}");
    }

    /// Truth: `substeps` at the exact fastest rate (the definition of the substep count):
    /// `plan_substeps`, which settles one substep from a bound of the rate, gives the same
    /// count at every step size, including those at max_step and next to RK4's stability
    /// limit 2/rate, where the bound cannot settle it.
    #[test]
    fn plan_substeps_is_substeps_at_the_exact_rate() {
        let cfg = AeroConfig::default();
        let mut cache = MachCache::new();
        let mut checked = 0;
        for pitch_deg in [5.0, 14.0, 20.0, 26.0] {
            let m = |s: f64| Motion {
                pitch_rad: (pitch_deg + 300.0 * s).to_radians(),
                pitch_rate_radps: 5.0,
                velocity_mps: 99.0 + 900.0 * s,
                velocity_rate_mps2: 900.0,
                ..Motion::default()
            };
            let stages = [m(0.0), m(0.0015), m(0.003)].map(|m| cfg.at_motion_cached(&m, &mut cache));
            let rate = stages.iter().map(|i| i.fastest_rate_squared_per_s2()).fold(0.0, f64::max).sqrt();
            let limit = RK4_STABLE_RADIUS / rate;
            for h in [1e-5, 0.00314, 0.005, limit * (1.0 - 1e-3), limit * (1.0 - 1e-7), limit, limit * (1.0 + 1e-9), 2.5 * limit] {
                for max_step_s in [0.00314, h, h * (1.0 - 1e-15), 1.0] {
                    let params = SlaveParameters { max_step_s, ..Default::default() };
                    let planned = DynamicStall::plan_substeps(&params, h, [&stages[0], &stages[1], &stages[2]]).unwrap();
                    assert_eq!(planned, DynamicStall::substeps(&params, h, rate).unwrap(), "h = {h}, max_step = {max_step_s}");
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 4 * 8 * 4);
    }

    /// Truth: docs/contract.md (Errors and logging) — with `reverse_flow` = error, a
    /// velocity that reaches zero inside the step is refused with the value named, and the
    /// instance keeps its state.
    #[test]
    fn a_step_whose_speed_reaches_zero_is_refused_and_changes_nothing() {
        let mut m = initialized(|m| {
            m.set_integer(idx::RATES, idx::RATES_INPUTS);
            m.set_integer(idx::REVERSE_FLOW, idx::REVERSE_FLOW_ERROR);
        });
        m.set_real(idx::PITCH, 0.2);
        m.set_real(idx::VELOCITY, 10.0);
        m.do_step(0.0, 0.01, &mut NoLog).unwrap();
        let before = m.clone();
        m.set_real(idx::VELOCITY_RATE, -2000.0); // 10 m/s - 2000 m/s2 * 0.01 s < 0
        let e = m.do_step(0.01, 0.01, &mut NoLog).unwrap_err();
        assert!(e.0.starts_with("velocity = "), "{e}");
        assert_eq!(m.steps.out.states.map(f64::to_bits), before.steps.out.states.map(f64::to_bits));
        assert_eq!(m.steps.out.time_now.to_bits(), before.steps.out.time_now.to_bits());
        assert_eq!(m.steps.out.previous_rates, before.steps.out.previous_rates);
    }

    /// Truth: the generic RK4 (`ode::rk4_step_frozen`) of zero slopes, the quasi-steady
    /// model's, gives the same bits as the shortcut, for the values where `x + 0.0` is not
    /// `x` by value (-0.0), the extremes and a NaN.
    #[test]
    fn quasi_steady_shortcut_is_rk4_of_zero_slopes_bit_for_bit() {
        let values = [-0.0, 0.0, 5e-324, -1.5, f64::MAX, f64::MIN_POSITIVE, 3.25, f64::NAN];
        let x = AeroState::from_fn(|k, _| values[k % values.len()]);
        for h in [1e-9, 0.00314, 1.0, 1e6] {
            let zero = |_: &AeroState| AeroState::zeros();
            let rk4 = crate::ode::rk4_step_frozen(zero, zero, zero, &x, h);
            let fast = unchanged_by_zero_slopes(&x);
            for k in 0..N_STATES {
                assert_eq!(fast[k].to_bits(), rk4[k].to_bits(), "state {k}, h = {h}");
            }
        }
        assert_eq!(unchanged_by_zero_slopes(&x)[0].to_bits(), 0.0f64.to_bits(), "-0.0 becomes +0.0, as in RK4");
    }

    /// Truth: a step commits its end time and substep count; states change only by it.
    #[test]
    fn commit_advances_time_and_records_the_substeps() {
        let mut m = initialized(|m| m.set_integer(idx::RATES, idx::RATES_INPUTS));
        m.set_real(idx::PITCH, 0.1);
        m.do_step(0.0, 0.01, &mut NoLog).unwrap();
        assert_eq!(m.steps.out.time_now, 0.01);
        assert_eq!(m.get_integer(idx::SUBSTEPS).unwrap(), 4);
        assert!(matches!(m.steps.out.current, CurrentMotion::EndOfStep(e) if e.pitch_rad == 0.1));
        assert!(m.steps.out.states.iter().any(|x| *x != 0.0), "a step at 0.1 rad moves the circulation state");
    }

    /// Truth: docs/contract.md (Errors and logging) — leaving the credible range of the
    /// airfoil data is warned once per instance, not at every step.
    #[test]
    fn the_outside_data_warning_is_logged_once() {
        let mut m = initialized(|m| {
            m.set_integer(idx::AIRFOIL, idx::AIRFOIL_NACA23010);
            m.set_integer(idx::RATES, idx::RATES_INPUTS);
        });
        m.set_real(idx::PITCH, 0.5); // 29 deg: far outside Appendix II's attached range
        let mut log = Collect::default();
        for k in 0..5 {
            m.do_step(k as f64 * 0.00314, 0.00314, &mut log).unwrap();
        }
        let warnings: Vec<_> = log.0.iter().filter(|(s, _)| *s == Severity::Warning).collect();
        assert_eq!(warnings.len(), 1, "{:?}", log.0);
        assert!(warnings[0].1.contains("alpha_eff = 28.65 deg"), "{}", warnings[0].1);
    }

    /// Truth: docs/contract.md (FMU state) — a state written by the one field list and
    /// read back by it continues bit for bit, polar rows and rate history included; a
    /// truncated state is refused and changes nothing.
    #[test]
    fn the_state_field_list_round_trips() {
        let mut a = initialized(|m| m.set_integer(idx::RATES, idx::RATES_DIFFERENTIATE));
        for k in 0..7 {
            a.set_real(idx::PITCH, 0.2 + 0.01 * k as f64);
            a.do_step(k as f64 * 0.00314, 0.00314, &mut NoLog).unwrap();
        }
        let mut w = Writer::default();
        a.save(&mut w);
        let mut b = DynamicStall::new();
        b.restore(&mut Reader::new(&w.bytes)).unwrap();
        let mut again = Writer::default();
        b.save(&mut again);
        assert_eq!(w.bytes, again.bytes);
        for m in [&mut a, &mut b] {
            m.set_real(idx::PITCH, 0.3);
            m.do_step(7.0 * 0.00314, 0.00314, &mut NoLog).unwrap();
        }
        assert_eq!(a.steps.out.states.map(f64::to_bits), b.steps.out.states.map(f64::to_bits));
        let mut c = DynamicStall::new();
        let e = c.restore(&mut Reader::new(&w.bytes[..w.bytes.len() - 3])).unwrap_err();
        assert!(e.0.contains("truncated"), "{e}");
        assert_eq!(c.steps.out.time_now, 0.0);
    }

    /// The bytes of the block that state version 2 added (docs/contract.md, FMU state):
    /// initial_state i32, rate_filter_frequency f64, filtered bool, the filter's time and
    /// 3 × 4 f64 (issue 16); min_velocity f64, reverse_flow i32, the last regime i32 (issue 14).
    pub(super) const VERSION_2_BLOCK_BYTES: usize = 4 + 8 + 1 + 8 + 3 * 4 * 8 + 8 + 4 + 4;

    /// Truth: docs/contract.md (FMU state, Versions) — a version-1 state is the version-2
    /// one without its last block, and restores to the behaviour version 1 had: initial_state
    /// = zero, the rates mode it names, continuing bit for bit.
    #[test]
    fn a_version_1_state_restores_to_the_zero_start_without_a_filter() {
        let mut a = initialized(|m| {
            m.set_integer(idx::INITIAL_STATE, idx::INITIAL_STATE_ZERO);
            m.set_integer(idx::RATES, idx::RATES_DIFFERENTIATE);
        });
        for k in 0..5 {
            a.set_real(idx::PITCH, 0.2 + 0.01 * k as f64);
            a.do_step(k as f64 * 0.00314, 0.00314, &mut NoLog).unwrap();
        }
        let mut w = Writer::default();
        a.save(&mut w);
        let v1 = &w.bytes[..w.bytes.len() - VERSION_2_BLOCK_BYTES];
        // A version-2 reader refuses the short bytes; a version-1 reader takes them.
        assert!(DynamicStall::new().restore(&mut Reader::new(v1)).is_err());
        let mut b = initialized(|m| m.set_integer(idx::RATES, idx::RATES_FILTERED));
        b.restore(&mut Reader::with_version(v1, 1)).unwrap();
        assert_eq!(b.get_integer(idx::INITIAL_STATE).unwrap(), idx::INITIAL_STATE_ZERO);
        assert_eq!(b.get_integer(idx::RATES).unwrap(), idx::RATES_DIFFERENTIATE);
        for m in [&mut a, &mut b] {
            m.set_real(idx::PITCH, 0.27);
            m.do_step(5.0 * 0.00314, 0.00314, &mut NoLog).unwrap();
        }
        assert_eq!(a.steps.out.states.map(f64::to_bits), b.steps.out.states.map(f64::to_bits));
    }

    /// Truth: docs/contract.md (FMU state) — with rates = filtered and the steady start, a
    /// restored state continues bit for bit (the filter is part of it), and version 2 ends in
    /// its block.
    #[test]
    fn the_filter_and_the_start_are_part_of_the_state() {
        let mut a = initialized(|m| m.set_integer(idx::RATES, idx::RATES_FILTERED));
        for k in 0..6 {
            a.set_real(idx::PITCH, 0.1 + 0.02 * k as f64);
            a.do_step(k as f64 * 0.001, 0.001, &mut NoLog).unwrap();
        }
        let mut w = Writer::default();
        a.save(&mut w);
        let mut b = initialized(|m| m.set_integer(idx::INITIAL_STATE, idx::INITIAL_STATE_ZERO));
        b.restore(&mut Reader::new(&w.bytes)).unwrap();
        assert_eq!(b.rates, RatesMode::Filtered);
        assert_eq!(b.start_filter, a.start_filter);
        for m in [&mut a, &mut b] {
            m.set_real(idx::PITCH, 0.25);
            m.do_step(6.0 * 0.001, 0.001, &mut NoLog).unwrap();
        }
        assert_eq!(a.steps.out.states.map(f64::to_bits), b.steps.out.states.map(f64::to_bits));
        assert_eq!(a.get_real(idx::CL).unwrap().to_bits(), b.get_real(idx::CL).unwrap().to_bits());
    }

    /// Truth: at rest at zero angle every forcing is zero, so the steady start is the zero
    /// start bit for bit (+0, not −0): the runs that set their inputs after initialization
    /// are unchanged by the default.
    #[test]
    fn the_steady_start_at_rest_is_the_zero_start_bit_for_bit() {
        for model in [idx::MODEL_PETOT, idx::MODEL_MODIFIED, idx::MODEL_QUASI_STEADY] {
            let m = initialized(|m| m.set_integer(idx::MODEL, model));
            assert_eq!(m.start_filter.initial_state, InitialState::Steady);
            assert!(m.steps.out.states.iter().all(|x| x.to_bits() == 0), "{model}: {:?}", m.steps.out.states);
        }
    }
}
