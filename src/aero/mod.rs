//! The aerodynamics, with no FMI in sight: static airfoil data, the Mach-dependent
//! coefficients, and the three models of Laxman & Venkatesan (2007) — quasi-steady
//! (Eqs. 22–23), Petot's ONERA EDLin (Eqs. 1–7) and the modified model (Eqs. 16–18, 4–7).
//!
//! Units: every quantity that crosses this module's boundary is SI (rad, m, m/s, s).
//! Inside, the ONERA equations work in degrees as the paper writes them; the one
//! conversion point is [`onera::effective_angle_deg`] (see `docs/models.md`).

pub mod airfoil;
pub mod coefficients;
pub mod onera;
pub mod quasi_steady;

use nalgebra::SVector;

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

/// Everything fixed or tunable that the aerodynamics needs. SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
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
        }
    }
}

/// The airfoil's motion at one instant, SI: the FMU's inputs with their rates.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    pub pitch_rad: f64,
    pub pitch_rate_radps: f64,
    pub pitch_acc_radps2: f64,
    /// Plunge of the quarter chord, positive down.
    pub plunge_m: f64,
    pub plunge_vel_mps: f64,
    pub plunge_acc_mps2: f64,
    pub velocity_mps: f64,
    pub velocity_rate_mps2: f64,
}

/// Number of aerodynamic states (the same vector for every model; unused entries stay 0).
pub const N_STATES: usize = 8;

/// The aerodynamic state vector. Layout (indices are [`state`] constants):
/// 0 Γ1, 1 auxiliary of the Γ1 realization (modified model; 0 otherwise),
/// 2 Γ2, 3 dΓ2/dt, 4 Γm2, 5 dΓm2/dt, 6 Γd2, 7 dΓd2/dt.
pub type AeroState = SVector<f64, N_STATES>;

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
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Loads {
    pub cl: f64,
    pub cm: f64,
    pub cd: f64,
    pub lift_n: f64,
    pub moment_nm: f64,
    pub drag_n: f64,
    pub alpha_eff_rad: f64,
    pub mach: f64,
    pub stalled: bool,
    /// dΓ1/dt, for display (the state itself may hold an auxiliary variable).
    pub lift_circulatory_rate: f64,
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
