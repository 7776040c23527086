//! The quasi-steady loads of Eqs. 22–23: Greenberg's theory with C(k) = 1, in radians
//! with the thin-airfoil slope 2π as printed. No states; drag is the static linear CdL.

use super::mach_cache::MachTerms;
use super::onera::DEG_PER_RAD;
use super::scalar::Scalar;
use super::{AeroConfig, LoadsOf, MotionOf};
use std::f64::consts::PI;

/// Loads of Eqs. 22–23, divided by q S (and 2b), in radians:
///   CL = [π b (Ẇ0 + ½ Ẇ1) + V (2π W0 + 2π W1)] / V²      (Eq. 22)
///   CM = [−(π/4) b Ẇ0 − (π/4) V W1 − (3π/16) b Ẇ1] / V²   (Eq. 23)
///   CD = CdL (choice: the paper gives no quasi-steady drag).
/// W0 = Vθ + ḣ, W1 = bθ̇ (m/s), Ẇ0 = ḧ + V̇θ + Vθ̇, Ẇ1 = bθ̈ (m/s²).
#[inline]
pub fn loads<T: Scalar>(cfg: &AeroConfig, m: &MotionOf<T>, terms: &MachTerms<T>) -> LoadsOf<T> {
    let b = cfg.semichord_m;
    let v = m.velocity_mps;
    let w0_mps = v * m.pitch_rad + m.plunge_vel_mps;
    let w1_mps = m.pitch_rate_radps * b;
    let w0_rate_mps2 = m.plunge_acc_mps2 + m.velocity_rate_mps2 * m.pitch_rad + v * m.pitch_rate_radps;
    let w1_rate_mps2 = m.pitch_acc_radps2 * b;
    let inv_v2 = T::cst(1.0) / (v * v);
    // Eq. 22
    let cl = ((w0_rate_mps2 + w1_rate_mps2 * 0.5) * (PI * b) + v * 2.0 * PI * (w0_mps + w1_mps)) * inv_v2;
    // Eq. 23
    let cm = (w0_rate_mps2 * (-0.25 * PI * b) - v * (0.25 * PI) * w1_mps - w1_rate_mps2 * ((3.0 * PI / 16.0) * b)) * inv_v2;
    let alpha_eff_rad = w0_mps / v;
    let airfoil = &terms.airfoil;
    let cd = airfoil.linear(alpha_eff_rad * DEG_PER_RAD).drag;
    super::loads_from_coefficients(cfg, v, (cl, cm, cd), alpha_eff_rad, airfoil, T::cst(0.0))
}
