//! The steady state of the aerodynamic states at one motion (`initial_state` = steady,
//! issue 16): with the motion frozen, the ONERA state equations are affine in the states,
//! dx/dt = A x + f ([`super::onera::StateEquations`]), and dx/dt = 0 is solved per block in
//! closed form:
//! - Petot's Γ1 (Eq. 2): Γ1 = −f/A₁₁ (= λ(V/b) u /(λ V/b) + the rate terms);
//! - the modified model's (Γ1, y) of Eq. 17: the 2×2 block, det = B3 (V/b)² > 0, so
//!   Γ1 → (A3/B3) u at rest (C(0) = A3/B3 of Eq. 15) and y → −A1 g;
//! - each stall equation (3/18, 5, 7): Γ̇ = 0, Γ = forcing/stiffness = −V ΔC at rest.
//!
//! The quasi-steady model has no states (all zero).

use super::{state, AeroInstant, AeroState, ModelKind};

impl AeroInstant<'_> {
    /// The fixed point x* of the state equations at this motion: derivatives(x*) = 0 (to
    /// rounding), the states that constant inputs hold constant.
    pub fn fixed_point(&self) -> AeroState {
        let mut x = AeroState::zeros();
        let Some(onera) = &self.onera else { return x };
        let eq = &onera.equations;
        match self.config.model {
            ModelKind::QuasiSteady => {}
            ModelKind::Petot => x[state::LIFT_CIRCULATORY] = -eq.gamma1_forcing / eq.gamma1_from_gamma1,
            ModelKind::Modified => {
                // [a b; c d] [Γ1; y] = −[f; g]
                let (a, b, c, d) = (eq.gamma1_from_gamma1, eq.gamma1_from_aux, eq.aux_from_gamma1, eq.aux_from_aux);
                let (f, g) = (eq.gamma1_forcing, eq.aux_forcing);
                let det = a * d - b * c;
                x[state::LIFT_CIRCULATORY] = (b * g - d * f) / det;
                x[state::LIFT_CIRCULATORY_AUX] = (c * f - a * g) / det;
            }
        }
        for (i, value) in [state::LIFT_STALL, state::MOMENT_STALL, state::DRAG_STALL].into_iter().enumerate() {
            x[value] = eq.stall_forcing[i] / eq.stall_stiffness_per_s2[i];
        }
        // + 0.0 turns a −0 (a zero forcing negated) into +0: at rest at zero angle the steady
        // start is the zero start bit for bit.
        x.map(|v| v + 0.0)
    }
}

#[cfg(test)]
mod tests {
    use crate::aero::tests::{paper_p0, paper_static_polar};
    use crate::aero::{AeroConfig, ModelKind, Motion};

    fn at_rest(pitch_deg: f64) -> Motion {
        Motion { pitch_rad: pitch_deg.to_radians(), velocity_mps: 99.0, ..Motion::default() }
    }

    /// Truth: Appendix I's static polar, Cz = CzL − ΔCz, Cm = CmL − ΔCm, Cd = CdL − ΔCd
    /// (Eqs. A1–A6), as re-typed independently of the airfoil module in `aero::tests`
    /// (`paper_static_polar`), at rest, attached and stalled: the loads at the fixed point are
    /// the static curves (Petot: C(0) = 1), with C(0) = A3/B3 of Eq. 15 (0.0439425/0.0439075,
    /// typed here too) on the circulatory lift p0 θ of the modified model; the stall deltas switch
    /// on at θd = 15(1 − M²) deg (Appendix I, below Eq. A2); and the fixed point's derivatives
    /// vanish. The two transcriptions evaluate the same formulas in another order: they agree to
    /// round-off (measured ≤ 1.4e-15; bound 1e-12).
    #[test]
    fn the_loads_at_the_fixed_point_are_the_static_polar() {
        let mach: f64 = 99.0 / 330.0;
        let theta_d = 15.0 * (1.0 - mach * mach);
        let mut worst: f64 = 0.0;
        for model in [ModelKind::Petot, ModelKind::Modified] {
            let c0 = if model == ModelKind::Modified { 0.0439425 / 0.0439075 } else { 1.0 };
            for deg in [-20.0, 4.0, 12.0, 14.5, 18.0, 24.6, 30.0] {
                let cfg = AeroConfig { model, ..AeroConfig::default() };
                let instant = cfg.at_motion(&at_rest(deg));
                let x = instant.fixed_point();
                let dx = instant.derivatives(&x);
                assert!(dx.amax() < 1e-9 * (1.0 + x.amax()), "{model:?} {deg}: {dx}");
                let (cz, cm, cd) = paper_static_polar(deg, mach);
                let cl = cz + (c0 - 1.0) * paper_p0(mach) * deg;
                let loads = instant.loads(&x);
                assert_eq!(loads.stalled, f64::abs(deg) >= theta_d, "{deg}");
                for (name, got, want) in [("CL", loads.cl, cl), ("CM", loads.cm, cm), ("CD", loads.cd, cd)] {
                    worst = worst.max((got - want).abs());
                    assert!((got - want).abs() < 1e-12, "{model:?} {deg} deg: {name} {got} vs Appendix I {want}");
                }
            }
        }
        println!("largest |load − Appendix I| at the fixed points: {worst:e}");
    }

    /// Truth: the quasi-steady model has no states.
    #[test]
    fn the_quasi_steady_fixed_point_is_empty() {
        let cfg = AeroConfig { model: ModelKind::QuasiSteady, ..AeroConfig::default() };
        assert_eq!(cfg.at_motion(&at_rest(10.0)).fixed_point(), crate::aero::AeroState::zeros());
    }
}
