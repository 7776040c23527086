//! Exact derivatives of the aerodynamics by forward-mode automatic differentiation: the
//! Jacobians ∂ẋ/∂x, ∂ẋ/∂u, ∂y/∂x, ∂y/∂u of the state equations and loads, for every model
//! and airfoil, at fixed or velocity-dependent Mach number.
//!
//! - x: the [`AeroState`] (8 entries; those a model does not use have zero rows and columns).
//! - u: the FMU inputs, the fields of [`Motion`] in [`Motion::to_array`] order
//!   ([`INPUT_NAMES`]).
//! - y: the Real outputs CL, CM, CD, lift, moment, drag, alpha_eff, mach ([`OUTPUT_NAMES`],
//!   [`LoadsOf::outputs`]).
//!
//! How: the aerodynamics is written once, generic over [`Scalar`](super::scalar::Scalar); evaluated in
//! [`Dual`] numbers (num-dual's `Dual64`: a value and one directional derivative) seeded
//! with a direction (dm, dx), the same code gives ẋ and y together with their directional
//! derivatives. One pass per direction: [`AeroConfig::directional`] is one pass,
//! [`AeroConfig::jacobians`] sixteen (8 state and 8 input directions). The Mach-only
//! terms are computed fresh in dual numbers (the per-Mach memo [`super::mach_cache`] holds
//! `f64` values only): with `mach_from_velocity` the Mach number carries the derivative
//! of V/speed_of_sound, and every Mach-dependent coefficient (Eqs. 1–7, A1–A6) its chain
//! rule; at a fixed Mach number they are constants.
//!
//! Non-smooth points. The dual pass chooses every branch on the real part, exactly where
//! the `f64` code branches, and differentiates the branch it took; at a kink the result
//! is therefore the one-sided derivative of that branch:
//! - the static stall angle θd (NACA 0012, Eqs. A2–A6): |α_eff| ≥ θd is the stalled
//!   branch, so exactly at θd the derivative is the stalled side's (the right side of
//!   |α|); below it ΔCz, ΔCm, ΔCd and their derivatives are 0;
//! - |α_eff| in Appendix I: α = 0 takes the positive side; |ΔCz| (the d, dm, σm terms):
//!   the sign bit of ΔCz, +0 the positive side; sign(α) for the mirrored deltas: α < 0
//!   the negative side, α = 0 the positive side;
//! - θmax = 25 deg of Eq. A6: θ ≥ θmax is the held branch (derivative 0 there);
//! - a table polar (PCHIP, C¹, piecewise cubic in α between rows): the cubic's
//!   derivative on each segment, the row's slope at a row (both sides agree, the
//!   interpolant being C¹), 0 at and beyond the first and last rows (the clamped side).
//!
//! The real part of the dual pass is the `f64` result up to rounding (num-dual forms
//! a/b as a·(1/b)); every quantity a branch is chosen on (α_eff, θd, M) is formed with
//! the same operations in both and has the same bits.

use super::scalar::Dual;
use super::{AeroConfig, AeroError, AeroState, LoadsOf, Motion, MotionOf, StallBranch, StateOf, N_STATES};
use nalgebra::SMatrix;

/// Number of inputs u (the fields of [`Motion`]).
pub const N_INPUTS: usize = 8;
/// Number of outputs y.
pub const N_OUTPUTS: usize = 8;

/// The inputs, by their FMU names, in [`Motion::to_array`] order.
pub const INPUT_NAMES: [&str; N_INPUTS] = [
    "pitch",
    "pitch_rate",
    "pitch_acceleration",
    "plunge",
    "plunge_velocity",
    "plunge_acceleration",
    "velocity",
    "velocity_rate",
];

/// The outputs, by their FMU names, in [`LoadsOf::outputs`] order.
pub const OUTPUT_NAMES: [&str; N_OUTPUTS] = ["CL", "CM", "CD", "lift", "moment", "drag", "alpha_eff", "mach"];

impl<T: Copy> LoadsOf<T> {
    /// The Real outputs in [`OUTPUT_NAMES`] order.
    #[inline]
    pub fn outputs(&self) -> [T; N_OUTPUTS] {
        [self.cl, self.cm, self.cd, self.lift_n, self.moment_nm, self.drag_n, self.alpha_eff_rad, self.mach]
    }
}

/// The four Jacobians at one (motion, state); SI units (rad, m, s, N).
#[derive(Clone, Debug, PartialEq)]
pub struct AeroJacobians {
    /// ∂ẋ/∂x.
    pub dxdx: SMatrix<f64, N_STATES, N_STATES>,
    /// ∂ẋ/∂u.
    pub dxdu: SMatrix<f64, N_STATES, N_INPUTS>,
    /// ∂y/∂x.
    pub dydx: SMatrix<f64, N_OUTPUTS, N_STATES>,
    /// ∂y/∂u.
    pub dydu: SMatrix<f64, N_OUTPUTS, N_INPUTS>,
}

impl AeroConfig {
    /// ẋ and y in dual numbers along the direction (dm, dx) at (m, x).
    #[inline]
    pub fn evaluate_dual(
        &self,
        m: &Motion,
        x: &AeroState,
        dm: &Motion,
        dx: &AeroState,
    ) -> (StateOf<Dual>, [Dual; N_OUTPUTS]) {
        let (u, du) = (m.to_array(), dm.to_array());
        let md = MotionOf::from_array(std::array::from_fn(|i| Dual::new(u[i], du[i])));
        let xd = StateOf::<Dual>::from_fn(|i, _| Dual::new(x[i], dx[i]));
        let instant = self.at_motion_of(&md);
        (instant.derivatives(&xd), instant.loads(&xd).outputs())
    }

    /// The directional derivatives (dẋ, dy) = (∂ẋ/∂x dx + ∂ẋ/∂u du, ∂y/∂x dx + ∂y/∂u du),
    /// du = `dm.to_array()`, in one dual pass. Like [`AeroConfig::derivatives`], no checks:
    /// the motion and configuration are those the caller checked for the values.
    pub fn directional(&self, m: &Motion, x: &AeroState, dm: &Motion, dx: &AeroState) -> (AeroState, [f64; N_OUTPUTS]) {
        self.directional_in(m, x, dm, dx, StallBranch::Natural)
    }

    /// [`AeroConfig::directional`] on a given branch of the stall switch: Model Exchange
    /// differentiates the right-hand side it integrates, whose branch is frozen between events.
    pub fn directional_in(
        &self,
        m: &Motion,
        x: &AeroState,
        dm: &Motion,
        dx: &AeroState,
        branch: StallBranch,
    ) -> (AeroState, [f64; N_OUTPUTS]) {
        let (u, du) = (m.to_array(), dm.to_array());
        let md = MotionOf::from_array(std::array::from_fn(|i| Dual::new(u[i], du[i])));
        let xd = StateOf::<Dual>::from_fn(|i, _| Dual::new(x[i], dx[i]));
        let instant = self.at_motion_of_in(&md, branch);
        (instant.derivatives(&xd).map(|d| d.eps), instant.loads(&xd).outputs().map(|d| d.eps))
    }

    /// All four Jacobians (16 dual passes), after checking the configuration and motion
    /// as the value path does ([`AeroConfig::validate`], [`AeroConfig::check_motion`]).
    pub fn jacobians(&self, m: &Motion, x: &AeroState) -> Result<AeroJacobians, AeroError> {
        self.validate()?;
        self.check_motion(m)?;
        let mut j = AeroJacobians {
            dxdx: SMatrix::zeros(),
            dxdu: SMatrix::zeros(),
            dydx: SMatrix::zeros(),
            dydu: SMatrix::zeros(),
        };
        let no_motion = Motion::default();
        let no_state = AeroState::zeros();
        for k in 0..N_STATES {
            let (dxdot, dy) = self.directional(m, x, &no_motion, &AeroState::from_fn(|i, _| f64::from(i == k)));
            j.dxdx.set_column(k, &dxdot);
            j.dydx.set_column(k, &SMatrix::<f64, N_OUTPUTS, 1>::from(dy));
        }
        for k in 0..N_INPUTS {
            let seed = Motion::from_array(std::array::from_fn(|i| f64::from(i == k)));
            let (dxdot, dy) = self.directional(m, x, &seed, &no_state);
            j.dxdu.set_column(k, &dxdot);
            j.dydu.set_column(k, &SMatrix::<f64, N_OUTPUTS, 1>::from(dy));
        }
        Ok(j)
    }
}

#[cfg(test)]
mod tests;
