//! Checks of a configuration and of a motion before they are evaluated; every message
//! names the FMU variable and its value, so the FMI layer can log it as it is.

use super::{AeroConfig, AeroError, Motion};

fn finite(name: &str, value: f64, unit: &str) -> Result<(), AeroError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(AeroError(format!("{name} = {value}{}: must be a finite number", with_space(unit))))
    }
}

fn positive(name: &str, value: f64, unit: &str, why: &str) -> Result<(), AeroError> {
    finite(name, value, unit)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(AeroError(format!("{name} = {value}{}: {why} must be > 0", with_space(unit))))
    }
}

fn non_negative(name: &str, value: f64, why: &str) -> Result<(), AeroError> {
    finite(name, value, "")?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(AeroError(format!("{name} = {value}: {why} must be >= 0")))
    }
}

fn with_space(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// See [`AeroConfig::validate`].
pub fn validate_config(cfg: &AeroConfig) -> Result<(), AeroError> {
    positive("semichord", cfg.semichord_m, "m", "the semichord")?;
    positive("span", cfg.span_m, "m", "the span")?;
    positive("air_density", cfg.air_density_kgpm3, "kg/m3", "the air density")?;
    positive("speed_of_sound", cfg.speed_of_sound_mps, "m/s", "the speed of sound")?;
    finite("mach_number", cfg.mach_number, "")?;
    if !(0.0..1.0).contains(&cfg.mach_number) {
        return Err(AeroError(format!("mach_number = {}: must be in [0, 1) (the model is subsonic)", cfg.mach_number)));
    }
    let o = &cfg.onera;
    // Stall equations s² + a(V/b)s + r(V/b)², a = a0 + a1ΔCz², √r = r0 + r1ΔCz²:
    // a0 > 0, a1 >= 0, r0 > 0, r1 >= 0 keep them damped at every ΔCz.
    let damping = "the stall equation's damping a = a0 + a1*dCz^2";
    let stiffness = "the stall equation's sqrt(r) = r0 + r1*dCz^2";
    for (names, a0, a1, r0, r1) in [
        (["lift_a0", "lift_a1", "lift_r0", "lift_r1"], o.lift_a0, o.lift_a1, o.lift_r0, o.lift_r1),
        (["moment_a0", "moment_a1", "moment_r0", "moment_r1"], o.moment_a0, o.moment_a1, o.moment_r0, o.moment_r1),
        (["drag_a0", "drag_a1", "drag_r0", "drag_r1"], o.drag_a0, o.drag_a1, o.drag_r0, o.drag_r1),
    ] {
        positive(names[0], a0, "", damping)?;
        non_negative(names[1], a1, damping)?;
        positive(names[2], r0, "", stiffness)?;
        non_negative(names[3], r1, stiffness)?;
    }
    finite("lift_d1", o.lift_d1, "")?;
    finite("lift_e1", o.lift_e1, "")?;
    finite("moment_sigma1", o.moment_sigma1, "")?;
    finite("moment_e1", o.moment_e1, "")?;
    finite("drag_sigma0", o.drag_sigma0, "")?;
    finite("drag_sigma1", o.drag_sigma1, "")?;
    finite("drag_e1", o.drag_e1, "")?;
    let ck = &cfg.lift_deficiency;
    finite("ck_A1", ck.a1, "")?;
    finite("ck_A2", ck.a2, "")?;
    finite("ck_A3", ck.a3, "")?;
    let denominator = "the C(k) denominator s^2 + B2 s + B3 is stable only if its coefficient";
    positive("ck_B2", ck.b2, "", denominator)?;
    positive("ck_B3", ck.b3, "", denominator)?;
    Ok(())
}

/// See [`AeroConfig::check_motion`]. The common case inline and without branches per
/// field (`&`, not `&&`); `motion_error`, out of line, names the culprit when it fails.
#[inline]
pub fn check_motion(cfg: &AeroConfig, m: &Motion) -> Result<(), AeroError> {
    let finite = m.pitch_rad.is_finite()
        & m.pitch_rate_radps.is_finite()
        & m.pitch_acc_radps2.is_finite()
        & m.plunge_m.is_finite()
        & m.plunge_vel_mps.is_finite()
        & m.plunge_acc_mps2.is_finite()
        & m.velocity_mps.is_finite()
        & m.velocity_rate_mps2.is_finite();
    if finite && m.velocity_mps > 0.0 && cfg.mach(m) < 1.0 {
        return Ok(());
    }
    motion_error(cfg, m)
}

/// The checks of [`check_motion`] one by one, naming the first that fails.
#[inline(never)]
#[cold]
fn motion_error(cfg: &AeroConfig, m: &Motion) -> Result<(), AeroError> {
    finite("pitch", m.pitch_rad, "rad")?;
    finite("pitch_rate", m.pitch_rate_radps, "rad/s")?;
    finite("pitch_acceleration", m.pitch_acc_radps2, "rad/s2")?;
    finite("plunge", m.plunge_m, "m")?;
    finite("plunge_velocity", m.plunge_vel_mps, "m/s")?;
    finite("plunge_acceleration", m.plunge_acc_mps2, "m/s2")?;
    finite("velocity", m.velocity_mps, "m/s")?;
    finite("velocity_rate", m.velocity_rate_mps2, "m/s2")?;
    if m.velocity_mps <= 0.0 {
        return Err(AeroError(format!("velocity = {} m/s: the oncoming flow speed must be > 0", m.velocity_mps)));
    }
    let mach = cfg.mach(m);
    if mach.is_nan() || mach >= 1.0 {
        return Err(if cfg.mach_from_velocity {
            AeroError(format!(
                "velocity = {} m/s: the Mach number velocity/speed_of_sound = {} must be < 1 (speed_of_sound = {} m/s)",
                m.velocity_mps, mach, cfg.speed_of_sound_mps
            ))
        } else {
            AeroError(format!("mach_number = {mach}: must be < 1 (the model is subsonic)"))
        });
    }
    Ok(())
}
