//! TEMPORARY STUB by the lead so the FMI layer compiles; replaced by the aero work.
use super::*;
pub fn effective_angle_deg(m: &Motion) -> f64 { (m.pitch_rad + m.plunge_vel_mps / m.velocity_mps).to_degrees() }
impl AeroConfig {
    pub fn validate(&self) -> Result<(), AeroError> { Ok(()) }
    pub fn check_motion(&self, m: &Motion) -> Result<(), AeroError> {
        if !(m.velocity_mps > 0.0) { return Err(AeroError(format!("velocity = {} m/s: the oncoming flow speed must be > 0", m.velocity_mps))); }
        Ok(())
    }
    pub fn mach(&self, m: &Motion) -> f64 { m.velocity_mps / self.speed_of_sound_mps }
    pub fn derivatives(&self, _m: &Motion, _x: &AeroState) -> AeroState { AeroState::zeros() }
    pub fn loads(&self, m: &Motion, _x: &AeroState) -> Loads {
        let b = self.semichord_m; let v = m.velocity_mps;
        let w0 = m.plunge_vel_mps + v * m.pitch_rad; let w1 = b * m.pitch_rate_radps;
        let w0d = m.plunge_acc_mps2 + m.velocity_rate_mps2 * m.pitch_rad + v * m.pitch_rate_radps; let w1d = b * m.pitch_acc_radps2;
        let pi = std::f64::consts::PI;
        let q = 0.5 * self.air_density_kgpm3 * v * v; let s = 2.0 * b * self.span_m;
        let lift = 0.5 * self.air_density_kgpm3 * s * (pi * b * (w0d + 0.5 * w1d) + v * (2.0 * pi * w0 + 2.0 * pi * w1));
        let mom = 0.5 * self.air_density_kgpm3 * s * 2.0 * b * (-pi / 4.0 * b * w0d - pi / 4.0 * v * w1 - 3.0 * pi / 16.0 * b * w1d);
        Loads { cl: lift / (q * s), cm: mom / (q * s * 2.0 * b), cd: 0.008, lift_n: lift, moment_nm: mom, drag_n: 0.008 * q * s,
            alpha_eff_rad: m.pitch_rad + m.plunge_vel_mps / v, mach: self.mach(m), ..Default::default() }
    }
    pub fn fastest_rate_per_s(&self, _m: &Motion, _x: &AeroState) -> f64 { 0.0 }
}
