//! The coefficients written below Eqs. 1–7: the Mach-dependent ones (s, k̃, λ, σ, α̃,
//! σ̃m, sm, σ0m) and the stall-dependent ones (d, a, r, E of lift; dm, σm, am, rm, Em of
//! moment; σd, ad, rd, Ed of drag) built from [`OneraCoefficients`] and ΔCz.
//!
//! The π/180 factors make s, k̃, σ, σ̃m, sm, σ0m "per degree": the ONERA equations take
//! angles in degrees (see `onera.rs`).

use super::scalar::Scalar;
use super::OneraCoefficients;
use std::f64::consts::PI;

/// Radians per degree, the π/180 that the coefficients below Eqs. 1–7 carry.
pub const RAD_PER_DEG: f64 = PI / 180.0;

/// Powers and roots of the Mach number shared by every Mach-dependent coefficient
/// (one square root and one division per evaluation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MachFactors<T = f64> {
    pub mach: T,
    /// M²
    pub mach_sq: T,
    /// β = √(1 − M²)
    pub beta: T,
    /// 1/β
    pub inv_beta: T,
}

impl<T: Scalar> MachFactors<T> {
    #[inline]
    pub fn new(mach: T) -> Self {
        let mach_sq = mach * mach;
        let beta = (T::cst(1.0) - mach_sq).sqrt();
        Self { mach, mach_sq, beta, inv_beta: T::cst(1.0) / beta }
    }
}

/// The Mach-dependent coefficients that the state equations need (Eqs. 2, 17).
/// No transcendental functions: cheap enough to build on every derivative evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateCoefficients<T = f64> {
    /// λ = 0.17 − 0.13 M (Eq. 2).
    pub lambda: T,
    /// σ = 2π/√(1 − M²) · π/180, per degree (Eqs. 2, 17).
    pub sigma_per_deg: T,
    /// dσ/dM, per degree (the Eq. 17 realization in time-varying Mach).
    pub sigma_per_deg_dmach: T,
    /// α̃ = 0.53 + 0.25(√(1 − M²) − 1) (Eq. 2).
    pub alpha_tilde: T,
}

impl<T: Scalar> StateCoefficients<T> {
    #[inline]
    pub fn at_mach(mach: T) -> Self {
        Self::from_factors(&MachFactors::new(mach))
    }

    #[inline]
    pub fn from_factors(f: &MachFactors<T>) -> Self {
        let sigma_scale = 2.0 * PI * RAD_PER_DEG;
        let sigma_per_deg = f.inv_beta * sigma_scale;
        Self {
            lambda: T::cst(0.17) - f.mach * 0.13,
            sigma_per_deg,
            // d/dM [K (1 − M²)^(−1/2)] = K M (1 − M²)^(−3/2)
            sigma_per_deg_dmach: sigma_per_deg * f.mach * f.inv_beta * f.inv_beta,
            alpha_tilde: (f.beta - 1.0) * 0.25 + 0.53,
        }
    }
}

/// The Mach-dependent coefficients of the load equations (Eqs. 1, 4, 16), per degree.
/// Needs a power and an arctangent: built only where loads are evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadCoefficients<T = f64> {
    /// s = {π + 5π[(1 − M²)^0.285 − 1]} π/180 (Eq. 1, apparent-mass lift on Ẇ0).
    pub s_per_deg: T,
    /// k̃ = (π/2 + 1.96π[√(1 − M²) − 1]) π/180 (Eq. 1, lift on Ẇ1).
    pub k_tilde_per_deg: T,
    /// σ̃m = −(π/4)(1 + 1.4 M²) π/180 (Eq. 4, moment on Ẇ0).
    pub sigma_tilde_m_per_deg: T,
    /// sm = −(3π/16){−1.26 − 1.53 atan[15(M − 0.7)]} π/180 (Eq. 4, moment on Ẇ1).
    pub s_m_per_deg: T,
    /// σ0m = ((3π/16){−1.26 − 1.53 atan[15(M − 0.7)]} − (π/2)(1 + 1.4 M²)) π/180
    /// (Eq. 4, the attached-flow part of σm, moment on W1).
    pub sigma0_m_per_deg: T,
}

impl<T: Scalar> LoadCoefficients<T> {
    #[inline]
    pub fn at_mach(mach: T) -> Self {
        Self::from_factors(&MachFactors::new(mach))
    }

    #[inline]
    pub fn from_factors(f: &MachFactors<T>) -> Self {
        let compressibility = f.mach_sq * 1.4 + 1.0;
        let moment_brace = T::cst(-1.26) - ((f.mach - 0.7) * 15.0).atan() * 1.53;
        Self {
            s_per_deg: (((T::cst(1.0) - f.mach_sq).powf(0.285) - 1.0) * (5.0 * PI) + PI) * RAD_PER_DEG,
            k_tilde_per_deg: ((f.beta - 1.0) * (1.96 * PI) + 0.5 * PI) * RAD_PER_DEG,
            sigma_tilde_m_per_deg: compressibility * (-0.25 * PI) * RAD_PER_DEG,
            s_m_per_deg: moment_brace * (-(3.0 * PI / 16.0)) * RAD_PER_DEG,
            sigma0_m_per_deg: (moment_brace * (3.0 * PI / 16.0) - compressibility * (0.5 * PI)) * RAD_PER_DEG,
        }
    }
}

/// Coefficients of the stalled-domain equations (3/18, 5, 7) and the ΔCz-dependent
/// terms of Eqs. 2, 4, 6, for one ΔCz. Section III.A gives the forms; the values are
/// the parameters in [`OneraCoefficients`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StallCoefficients<T = f64> {
    /// d = d1 |ΔCz| (Eq. 2).
    pub lift_d: T,
    /// a = a0 + a1 ΔCz² (Eqs. 3, 18).
    pub lift_a: T,
    /// r = (r0 + r1 ΔCz²)² (Eqs. 3, 18).
    pub lift_r: T,
    /// E = E1 ΔCz² (Eqs. 3, 18).
    pub lift_e: T,
    /// dm = σ1m |ΔCz| (Eq. 4).
    pub moment_d: T,
    /// σ1m |ΔCz|, the stall part of σm = σ0m + σ1m |ΔCz| (Eq. 4).
    pub moment_sigma_stall_per_deg: T,
    /// am = am0 + am1 ΔCz² (Eq. 5).
    pub moment_a: T,
    /// rm = (rm0 + rm1 ΔCz²)² (Eq. 5).
    pub moment_r: T,
    /// Em = Em1 ΔCz² (Eq. 5).
    pub moment_e: T,
    /// σd = σ0d θ_eff(deg) + σ1d |ΔCz| for θ_eff ≥ 0, mirrored (odd) for θ_eff < 0 (Eq. 6).
    pub drag_sigma: T,
    /// ad = ad0 + ad1 ΔCz² (Eq. 7).
    pub drag_a: T,
    /// rd = (rd0 + rd1 ΔCz²)² (Eq. 7).
    pub drag_r: T,
    /// Ed = Ed1 ΔCz² for θ_eff ≥ 0, mirrored (odd) for θ_eff < 0 (Eq. 7).
    pub drag_e: T,
}

impl<T: Scalar> StallCoefficients<T> {
    /// `delta_lift` is the signed ΔCz at `alpha_deg` (odd in the angle).
    ///
    /// The moment and lift terms are even in the angle as printed (|ΔCz|, ΔCz²), which
    /// keeps lift and moment odd. The drag terms multiply Ẇ0 (odd) and must be odd for the
    /// drag of a symmetric airfoil to be even; the printed forms (written for θ ≥ 0) are
    /// therefore mirrored: σ0d θ + σ1d |ΔCz| → σ0d θ + σ1d ΔCz, Ed1 ΔCz² → Ed1 ΔCz |ΔCz|.
    /// For θ ≥ 0 these are the printed expressions.
    #[inline]
    pub fn new(onera: &OneraCoefficients, delta_lift: T, alpha_deg: T) -> Self {
        let magnitude = delta_lift.abs();
        let square = delta_lift * delta_lift;
        let lift_sqrt_r = square * onera.lift_r1 + onera.lift_r0;
        let moment_sqrt_r = square * onera.moment_r1 + onera.moment_r0;
        let drag_sqrt_r = square * onera.drag_r1 + onera.drag_r0;
        Self {
            lift_d: magnitude * onera.lift_d1,
            lift_a: square * onera.lift_a1 + onera.lift_a0,
            lift_r: lift_sqrt_r * lift_sqrt_r,
            lift_e: square * onera.lift_e1,
            moment_d: magnitude * onera.moment_sigma1,
            moment_sigma_stall_per_deg: magnitude * onera.moment_sigma1,
            moment_a: square * onera.moment_a1 + onera.moment_a0,
            moment_r: moment_sqrt_r * moment_sqrt_r,
            moment_e: square * onera.moment_e1,
            drag_sigma: alpha_deg * onera.drag_sigma0 + delta_lift * onera.drag_sigma1,
            drag_a: square * onera.drag_a1 + onera.drag_a0,
            drag_r: drag_sqrt_r * drag_sqrt_r,
            drag_e: delta_lift * onera.drag_e1 * magnitude,
        }
    }
}

/// The square of the largest modulus of the roots of s² + p s + q (real coefficients):
/// q itself for complex roots (|s|² = q), so that a maximum over several blocks needs a
/// square root only for real roots and at the end.
#[inline]
pub fn largest_root_modulus_squared(p: f64, q: f64) -> f64 {
    let discriminant = p * p - 4.0 * q;
    if discriminant >= 0.0 {
        let r = 0.5 * (p.abs() + discriminant.sqrt());
        r * r
    } else {
        q
    }
}
