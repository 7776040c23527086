//! The aerodynamics, with no FMI in sight: static airfoil data, the Mach-dependent
//! coefficients, and the three models of Laxman & Venkatesan (2007) — quasi-steady
//! (Eqs. 22–23), Petot's ONERA EDLin (Eqs. 1–7) and the modified model (Eqs. 16–18, 4–7).
//!
//! Units: every quantity that crosses this module's boundary is SI (rad, m, m/s, s).
//! Inside, the ONERA equations work in degrees as the paper writes them; the one
//! conversion point is [`onera::OneraKinematics::from_motion`] (see `docs/models.md`).
//! The public entry points are the methods of [`AeroConfig`] at the end of this file.

pub mod airfoil;
pub mod coefficients;
pub mod derivatives;
pub mod exp_glibc;
pub mod mach_cache;
pub mod onera;
pub mod quasi_steady;
pub mod input_checks;
pub mod low_speed;
pub mod polar;
pub mod scalar;
pub mod steady;

#[cfg(test)]
mod tests;

use nalgebra::SVector;
use scalar::Scalar;

/// Which aerodynamic model drives the loads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelKind {
    /// Eqs. 22–23: Greenberg's theory with C(k) = 1; no states.
    QuasiSteady,
    /// Eqs. 1–7: Petot's ONERA EDLin model, first-order C(k).
    Petot,
    /// Eqs. 16–18 for lift, 4–7 for moment and drag: second-order C(k) of Eq. 15.
    Modified,
}

/// Which static airfoil data the model uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AirfoilKind {
    /// Appendix I: analytic, Mach-dependent symmetric airfoil.
    Naca0012,
    /// Appendix II: linear data, attached flow only.
    Naca23010,
    /// A tabulated static polar ([`crate::aero::polar::Polar`], in [`AeroConfig::polar`]).
    Table,
}

/// The ONERA stall coefficients (names as in the paper; defaults: Section III.A).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneraCoefficients {
    pub lift_d1: f64,
    pub lift_a0: f64,
    pub lift_a1: f64,
    pub lift_r0: f64,
    pub lift_r1: f64,
    pub lift_e1: f64,
    pub moment_sigma1: f64,
    pub moment_a0: f64,
    pub moment_a1: f64,
    pub moment_r0: f64,
    pub moment_r1: f64,
    pub moment_e1: f64,
    pub drag_sigma0: f64,
    pub drag_sigma1: f64,
    pub drag_a0: f64,
    pub drag_a1: f64,
    pub drag_r0: f64,
    pub drag_r1: f64,
    pub drag_e1: f64,
}

impl Default for OneraCoefficients {
    /// Section III.A of the paper.
    fn default() -> Self {
        Self {
            lift_d1: -0.04,
            lift_a0: 0.30,
            lift_a1: 0.20,
            lift_r0: 0.20,
            lift_r1: 0.20,
            lift_e1: -0.05,
            moment_sigma1: 0.0,
            moment_a0: 0.25,
            moment_a1: 0.10,
            moment_r0: 0.20,
            moment_r1: 0.20,
            moment_e1: 0.01,
            drag_sigma0: 0.003,
            drag_sigma1: -0.04,
            drag_a0: 0.25,
            drag_a1: 0.0,
            drag_r0: 0.20,
            drag_r1: 0.20,
            drag_e1: -0.015,
        }
    }
}

/// Second-order rational approximation of Theodorsen's C(k), Eq. 15:
/// C ≈ (A1 s² + A2 s + A3) / (s² + B2 s + B3), s = i k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftDeficiency {
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    pub b2: f64,
    pub b3: f64,
}

impl Default for LiftDeficiency {
    /// Eq. 15 of the paper.
    fn default() -> Self {
        Self { a1: 0.50, a2: 0.393, a3: 0.0439425, b2: 0.5515, b3: 0.0439075 }
    }
}

/// Which branch of Appendix I's stall switch (|α_eff| ≥ θd(M): the stall deltas ΔCz, ΔCm,
/// ΔCd switch on) the ONERA equations are evaluated on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum StallBranch {
    /// The branch of the angle at hand: Co-Simulation, and Model Exchange at events.
    #[default]
    Natural,
    /// The branch frozen at the last event, whatever the angle: Model Exchange between
    /// events, so that the right-hand side a variable-step solver sees does not switch
    /// branches inside a step (the event indicator [`AeroConfig::stall_margin_deg`] stops
    /// it at the switch). `stalled = false`: ΔC = 0; `true`: Eqs. A2, A4, A6 continued
    /// smoothly below θd ([`airfoil::StaticAirfoil::stalled_branch_deltas`]).
    Frozen { stalled: bool },
}

/// Everything fixed or tunable that the aerodynamics needs. SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct AeroConfig {
    pub model: ModelKind,
    pub airfoil: AirfoilKind,
    pub semichord_m: f64,
    pub span_m: f64,
    pub air_density_kgpm3: f64,
    pub speed_of_sound_mps: f64,
    /// true: M = V / speed_of_sound at every instant; false: M = `mach_number`.
    pub mach_from_velocity: bool,
    pub mach_number: f64,
    pub onera: OneraCoefficients,
    pub lift_deficiency: LiftDeficiency,
    /// The static polar of `airfoil = Table` (shared, read-only; None otherwise).
    pub polar: Option<std::sync::Arc<crate::aero::polar::Polar>>,
}

impl Default for AeroConfig {
    fn default() -> Self {
        Self {
            model: ModelKind::Modified,
            airfoil: AirfoilKind::Naca0012,
            semichord_m: 0.2,
            span_m: 1.0,
            air_density_kgpm3: 1.225,
            speed_of_sound_mps: 330.0,
            mach_from_velocity: true,
            mach_number: 0.3,
            onera: OneraCoefficients::default(),
            lift_deficiency: LiftDeficiency::default(),
            polar: None,
        }
    }
}

/// The airfoil's motion at one instant, SI: the FMU's inputs with their rates.
pub type Motion = MotionOf<f64>;

/// [`Motion`] in any [`Scalar`]: `MotionOf<Dual>` carries a direction of the inputs.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MotionOf<T> {
    pub pitch_rad: T,
    pub pitch_rate_radps: T,
    pub pitch_acc_radps2: T,
    /// Plunge of the quarter chord, positive down.
    pub plunge_m: T,
    pub plunge_vel_mps: T,
    pub plunge_acc_mps2: T,
    pub velocity_mps: T,
    pub velocity_rate_mps2: T,
}

impl<T: Copy> MotionOf<T> {
    /// The fields in the order of the FMU's inputs (pitch, pitch_rate, pitch_acceleration,
    /// plunge, plunge_velocity, plunge_acceleration, velocity, velocity_rate).
    #[inline]
    pub fn to_array(&self) -> [T; 8] {
        [
            self.pitch_rad,
            self.pitch_rate_radps,
            self.pitch_acc_radps2,
            self.plunge_m,
            self.plunge_vel_mps,
            self.plunge_acc_mps2,
            self.velocity_mps,
            self.velocity_rate_mps2,
        ]
    }

    /// The inverse of [`Motion::to_array`].
    #[inline]
    pub fn from_array(v: [T; 8]) -> Self {
        let [pitch_rad, pitch_rate_radps, pitch_acc_radps2, plunge_m, plunge_vel_mps, plunge_acc_mps2, velocity_mps, velocity_rate_mps2] =
            v;
        Self {
            pitch_rad,
            pitch_rate_radps,
            pitch_acc_radps2,
            plunge_m,
            plunge_vel_mps,
            plunge_acc_mps2,
            velocity_mps,
            velocity_rate_mps2,
        }
    }
}

/// Number of aerodynamic states (the same vector for every model; unused entries stay 0).
pub const N_STATES: usize = 8;

/// The aerodynamic state vector. Layout (indices are [`state`] constants):
/// 0 Γ1, 1 auxiliary of the Γ1 realization (modified model; 0 otherwise),
/// 2 Γ2, 3 dΓ2/dt, 4 Γm2, 5 dΓm2/dt, 6 Γd2, 7 dΓd2/dt.
pub type AeroState = SVector<f64, N_STATES>;

/// [`AeroState`] in any [`Scalar`].
pub type StateOf<T> = SVector<T, N_STATES>;

/// Indices into [`AeroState`].
pub mod state {
    pub const LIFT_CIRCULATORY: usize = 0;
    pub const LIFT_CIRCULATORY_AUX: usize = 1;
    pub const LIFT_STALL: usize = 2;
    pub const LIFT_STALL_RATE: usize = 3;
    pub const MOMENT_STALL: usize = 4;
    pub const MOMENT_STALL_RATE: usize = 5;
    pub const DRAG_STALL: usize = 6;
    pub const DRAG_STALL_RATE: usize = 7;
}

/// Loads and diagnostics at one instant.
pub type Loads = LoadsOf<f64>;

/// [`Loads`] in any [`Scalar`] (the flags are those of the value).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LoadsOf<T> {
    pub cl: T,
    pub cm: T,
    pub cd: T,
    pub lift_n: T,
    pub moment_nm: T,
    pub drag_n: T,
    pub alpha_eff_rad: T,
    pub mach: T,
    pub stalled: bool,
    /// dΓ1/dt, for display (the state itself may hold an auxiliary variable).
    pub lift_circulatory_rate: T,
    /// true when the airfoil data are used outside the range where they are credible
    /// (NACA 23010 linear data past attached flow); the FMU warns once.
    pub outside_credible_range: bool,
}

/// Why a configuration or a motion cannot be evaluated. The message names the
/// variable (by its FMU name) and the value.
#[derive(Clone, Debug, PartialEq)]
pub struct AeroError(pub String);

impl std::fmt::Display for AeroError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl AeroConfig {
    /// Checks every parameter: finite; semichord, span, air_density, speed_of_sound > 0;
    /// 0 <= mach_number < 1; the stall equations damped (a0 > 0, a1 >= 0, r0 > 0, r1 >= 0
    /// for lift, moment, drag); the C(k) denominator stable (ck_B2, ck_B3 > 0).
    /// The message names the FMU variable (`semichord`, `lift_a0`, `ck_B3`, ...) and its value.
    pub fn validate(&self) -> Result<(), AeroError> {
        input_checks::validate_config(self)
    }

    /// Checks a motion: every field finite; velocity > 0; Mach number in use < 1.
    /// The message names the FMU input variable (`pitch`, `velocity`, ...) and its value.
    pub fn check_motion(&self, m: &Motion) -> Result<(), AeroError> {
        input_checks::check_motion(self, m)
    }

    /// Mach number in use: V/speed_of_sound if `mach_from_velocity`, else `mach_number`.
    #[inline]
    pub fn mach(&self, m: &Motion) -> f64 {
        self.mach_of(m)
    }

    /// [`AeroConfig::mach`] in any [`Scalar`].
    #[inline]
    pub fn mach_of<T: Scalar>(&self, m: &MotionOf<T>) -> T {
        if self.mach_from_velocity {
            m.velocity_mps / self.speed_of_sound_mps
        } else {
            T::cst(self.mach_number)
        }
    }

    /// dx/dt of the aerodynamic states for this motion (zero for the quasi-steady model).
    /// Allocation-free; no panics for finite input.
    #[inline]
    pub fn derivatives(&self, m: &Motion, x: &AeroState) -> AeroState {
        if self.model == ModelKind::QuasiSteady {
            return AeroState::zeros();
        }
        self.onera_derivatives(m, x)
    }

    /// [`AeroConfig::derivatives`] of the ONERA models, out of line: `at_motion_of` is
    /// inlined here (only what dx/dt needs is computed), and the quasi-steady test above
    /// stays small enough to be inlined into its callers.
    #[inline(never)]
    fn onera_derivatives(&self, m: &Motion, x: &AeroState) -> AeroState {
        self.at_motion(m).derivatives(x)
    }

    /// Loads, coefficients and diagnostics consistent with the states `x` and the motion
    /// `m` (direct feedthrough of the rates and accelerations).
    #[inline]
    pub fn loads(&self, m: &Motion, x: &AeroState) -> Loads {
        self.at_motion(m).loads(x)
    }

    /// Modulus (1/s) of the fastest eigenvalue of the state equations at this instant
    /// (they are linear in the states; their coefficients depend on the motion only):
    /// bounds the RK4 substep by `ode::RK4_STABLE_RADIUS / fastest_rate_per_s`.
    /// Zero for the quasi-steady model.
    #[inline]
    pub fn fastest_rate_per_s(&self, m: &Motion, _x: &AeroState) -> f64 {
        self.at_motion(m).fastest_rate_per_s()
    }

    /// The model at one motion, its Mach- and angle-dependent coefficients computed once,
    /// for any number of state vectors: `derivatives`, `loads` and `fastest_rate_per_s`
    /// above are this followed by one evaluation. A driver can share one between RK4's
    /// two midpoint evaluations, and reuse a substep's end for the next one's start.
    #[inline]
    pub fn at_motion(&self, m: &Motion) -> AeroInstant<'_> {
        self.at_motion_of(m)
    }

    /// [`AeroConfig::at_motion`] in any [`Scalar`] (the Mach-only terms computed fresh).
    #[inline(always)]
    pub fn at_motion_of<T: Scalar>(&self, m: &MotionOf<T>) -> AeroInstant<'_, T> {
        match self.model {
            ModelKind::QuasiSteady => AeroInstant { config: self, motion: *m, onera: None },
            ModelKind::Petot | ModelKind::Modified => {
                self.at_motion_with(m, &mut mach_cache::MachTerms::new(self, self.mach_of(m)))
            }
        }
    }

    /// [`AeroConfig::at_motion_of`] on a given branch of the stall switch (see [`StallBranch`]).
    #[inline(always)]
    pub fn at_motion_of_in<T: Scalar>(&self, m: &MotionOf<T>, branch: StallBranch) -> AeroInstant<'_, T> {
        match self.model {
            ModelKind::QuasiSteady => AeroInstant { config: self, motion: *m, onera: None },
            ModelKind::Petot | ModelKind::Modified => {
                self.at_motion_with_in(m, &mut mach_cache::MachTerms::new(self, self.mach_of(m)), branch)
            }
        }
    }

    /// [`AeroConfig::at_motion`] with the Mach-only terms taken from (and memoized in)
    /// `cache`: the same result, computed once per Mach number instead of per instant.
    #[inline(always)]
    pub fn at_motion_cached(&self, m: &Motion, cache: &mut mach_cache::MachCache) -> AeroInstant<'_> {
        self.at_motion_cached_in(m, cache, StallBranch::Natural)
    }

    /// [`AeroConfig::at_motion_cached`] on a given branch of the stall switch: the same
    /// functions, with the stall deltas of `branch` ([`StallBranch::Natural`] is
    /// `at_motion_cached` itself). Model Exchange's derivatives and outputs are this.
    #[inline(always)]
    pub fn at_motion_cached_in(
        &self,
        m: &Motion,
        cache: &mut mach_cache::MachCache,
        branch: StallBranch,
    ) -> AeroInstant<'_> {
        match self.model {
            ModelKind::QuasiSteady => AeroInstant { config: self, motion: *m, onera: None },
            ModelKind::Petot | ModelKind::Modified => {
                self.at_motion_with_in(m, cache.terms(self, self.mach(m)), branch)
            }
        }
    }

    /// The ONERA model (Petot or modified) at `m`, with `terms` the Mach-only terms at
    /// `self.mach(m)`.
    #[inline(always)]
    fn at_motion_with<T: Scalar>(&self, m: &MotionOf<T>, terms: &mut mach_cache::MachTerms<T>) -> AeroInstant<'_, T> {
        self.at_motion_with_in(m, terms, StallBranch::Natural)
    }

    #[inline(always)]
    fn at_motion_with_in<T: Scalar>(
        &self,
        m: &MotionOf<T>,
        terms: &mut mach_cache::MachTerms<T>,
        branch: StallBranch,
    ) -> AeroInstant<'_, T> {
        AeroInstant { config: self, motion: *m, onera: Some(onera::OneraInstant::new_in(self, m, terms, branch)) }
    }

    /// The margin to the static stall angles at motion `m`, in degrees of effective angle:
    /// max(α_eff − θ_upper, θ_lower − α_eff) = |α_eff| − θd(M) for the NACA 0012
    /// (Appendix I, below Eq. A2), ≥ 0 exactly where `stalled` is true and where the stall
    /// deltas switch on. α_eff is the one the ONERA equations use
    /// ([`onera::OneraKinematics::from_motion`]). Continuous in the motion (θd follows M):
    /// Model Exchange's event indicator.
    #[inline]
    pub fn stall_margin_deg(&self, m: &Motion, cache: &mut mach_cache::MachCache) -> f64 {
        let alpha_deg = onera::OneraKinematics::from_motion(self.semichord_m, m).alpha_eff_deg;
        cache.terms(self, self.mach(m)).airfoil.stall_margin_deg(alpha_deg)
    }
}

/// The model evaluated at one motion (see [`AeroConfig::at_motion`]); `T` = f64 for
/// values, a dual number for derivatives (`derivatives.rs`).
#[derive(Clone, Copy, Debug)]
pub struct AeroInstant<'a, T = f64> {
    config: &'a AeroConfig,
    motion: MotionOf<T>,
    /// The ONERA coefficients at this motion (Petot and modified; `None` if quasi-steady).
    onera: Option<onera::OneraInstant<T>>,
}

impl<T: Scalar> AeroInstant<'_, T> {
    /// The motion this instant was built at.
    #[inline]
    pub fn motion(&self) -> &MotionOf<T> {
        &self.motion
    }

    /// dx/dt at this motion; see [`AeroConfig::derivatives`].
    #[inline]
    pub fn derivatives(&self, x: &StateOf<T>) -> StateOf<T> {
        match &self.onera {
            None => StateOf::<T>::from_element(T::cst(0.0)),
            Some(onera) => onera.derivatives(x),
        }
    }

    /// Loads at this motion; see [`AeroConfig::loads`].
    #[inline]
    pub fn loads(&self, x: &StateOf<T>) -> LoadsOf<T> {
        let mut terms = mach_cache::MachTerms::new(self.config, self.config.mach_of(&self.motion));
        self.loads_with(x, &mut terms)
    }

    #[inline]
    fn loads_with(&self, x: &StateOf<T>, terms: &mut mach_cache::MachTerms<T>) -> LoadsOf<T> {
        match &self.onera {
            None => quasi_steady::loads(self.config, &self.motion, terms),
            Some(onera) => onera.loads(self.config, x, terms),
        }
    }
}

impl AeroInstant<'_> {
    /// One RK4 step of `h` from `x` with the model frozen at `self` (the start), `mid`
    /// (both midpoint stages) and `end`: bit for bit `ode::rk4_step_frozen` over their
    /// `derivatives`, taken block by block for the ONERA models
    /// ([`onera::rk4_step_equations`]).
    #[inline(always)]
    pub fn rk4_step_to(&self, mid: &Self, end: &Self, x: &AeroState, h: f64) -> AeroState {
        match (&self.onera, &mid.onera, &end.onera) {
            (Some(a), Some(b), Some(c)) => onera::rk4_step_equations(&a.equations, &b.equations, &c.equations, x, h),
            _ => crate::ode::rk4_step_frozen(|y| self.derivatives(y), |y| mid.derivatives(y), |y| end.derivatives(y), x, h),
        }
    }

    /// [`AeroInstant::loads`] with the Mach-only terms from `cache`.
    #[inline]
    pub fn loads_cached(&self, x: &AeroState, cache: &mut mach_cache::MachCache) -> Loads {
        self.loads_with(x, cache.terms(self.config, self.config.mach(&self.motion)))
    }

    /// Fastest eigenvalue modulus at this motion; see [`AeroConfig::fastest_rate_per_s`].
    #[inline]
    pub fn fastest_rate_per_s(&self) -> f64 {
        self.fastest_rate_squared_per_s2().sqrt()
    }

    /// The square of [`AeroInstant::fastest_rate_per_s`], 1/s².
    #[inline]
    pub fn fastest_rate_squared_per_s2(&self) -> f64 {
        match &self.onera {
            None => 0.0,
            Some(onera) => onera.fastest_rate_squared_per_s2(),
        }
    }

    /// An upper bound of [`AeroInstant::fastest_rate_squared_per_s2`], cheaper than it
    /// (see [`onera::OneraInstant::fastest_rate_squared_bound_per_s2`]); `None` where it
    /// cannot be given.
    #[inline]
    pub fn fastest_rate_squared_bound_per_s2(&self) -> Option<f64> {
        match &self.onera {
            None => Some(0.0),
            Some(onera) => onera.fastest_rate_squared_bound_per_s2(),
        }
    }
}

impl AeroConfig {
    /// Where the effective angle crosses the static stall angle ±θd(M) between the
    /// motions `m0` and `m1` of one step, as a fraction in [0, 1] of that step (linear
    /// interpolation of |α_eff| − θd); `None` if it does not cross or nothing kinks there.
    ///
    /// ΔCz, ΔCm, ΔCd (Eqs. A2–A6) are continuous at θd but their slope jumps, so an RK4
    /// step straddling θd is only second-order accurate there. Ending a substep at this
    /// fraction restores fourth order (see `docs/models.md`, "Integrator").
    pub fn stall_crossing_fraction(&self, m0: &Motion, m1: &Motion) -> Option<f64> {
        if self.model == ModelKind::QuasiSteady || self.airfoil != AirfoilKind::Naca0012 {
            return None;
        }
        let margin = |m: &Motion| {
            let alpha_deg = (m.pitch_rad + m.plunge_vel_mps / m.velocity_mps) * onera::DEG_PER_RAD;
            alpha_deg.abs() - airfoil::naca0012_stall_angle_deg(self.mach(m))
        };
        let (g0, g1) = (margin(m0), margin(m1));
        if (g0 < 0.0) == (g1 < 0.0) || !(g0 - g1).is_finite() {
            return None;
        }
        Some((g0 / (g0 - g1)).clamp(0.0, 1.0))
    }
}

/// Dimensional loads and diagnostics from the coefficients: q = ½ρV², S = 2b·span,
/// L = CL q S, D = CD q S, M = CM q S 2b.
#[inline]
pub(crate) fn loads_from_coefficients<T: Scalar>(
    cfg: &AeroConfig,
    v_mps: T,
    (cl, cm, cd): (T, T, T),
    alpha_eff_rad: T,
    airfoil: &airfoil::StaticAirfoil<T>,
    lift_circulatory_rate: T,
) -> LoadsOf<T> {
    let dynamic_pressure_area = v_mps * (0.5 * cfg.air_density_kgpm3) * v_mps * 2.0 * cfg.semichord_m * cfg.span_m;
    let alpha_eff_deg = alpha_eff_rad * onera::DEG_PER_RAD;
    LoadsOf {
        cl,
        cm,
        cd,
        lift_n: cl * dynamic_pressure_area,
        moment_nm: cm * dynamic_pressure_area * 2.0 * cfg.semichord_m,
        drag_n: cd * dynamic_pressure_area,
        alpha_eff_rad,
        mach: airfoil.mach,
        stalled: airfoil.is_stalled(alpha_eff_deg),
        lift_circulatory_rate,
        outside_credible_range: airfoil.outside_credible_range(alpha_eff_deg),
    }
}
