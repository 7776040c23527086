//! The ONERA EDLin equations as the paper prints them: Petot's lift (Eqs. 1–3), the
//! modified lift with the second-order C(k) (Eqs. 16–18), and moment and drag (Eqs. 4–7).
//!
//! The equations work in degrees (the paper: the effective angle is in degrees; s, k̃, σ
//! carry π/180). The one SI → degree conversion is [`OneraKinematics::from_motion`]:
//! W0 = V θ + ḣ and W1 = b θ̇ in deg·m/s, their rates in deg·m/s², α_eff in deg.

use super::coefficients::{largest_root_modulus_squared, StallCoefficients};
use super::mach_cache::MachTerms;
use super::scalar::Scalar;
use super::{state, AeroConfig, LoadsOf, ModelKind, MotionOf, StallBranch, StateOf};

/// Degrees per radian: the single SI → degree factor of the ONERA equations.
pub const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;

/// The motion as the ONERA equations see it: angles in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneraKinematics<T = f64> {
    /// V, m/s.
    pub v_mps: T,
    /// 1/V, s/m.
    pub inv_v_spm: T,
    /// V/b, 1/s.
    pub v_over_b_per_s: T,
    /// Effective angle W0/V = θ + ḣ/V, deg.
    pub alpha_eff_deg: T,
    /// W0 = V(ḣ/V + θ), deg·m/s.
    pub w0_degmps: T,
    /// W1 = b θ̇, deg·m/s.
    pub w1_degmps: T,
    /// Ẇ0 = ḧ + V̇ θ + V θ̇, deg·m/s².
    pub w0_rate_degmps2: T,
    /// Ẇ1 = b θ̈, deg·m/s².
    pub w1_rate_degmps2: T,
}

impl<T: Scalar> OneraKinematics<T> {
    /// The one place where SI angles become the degrees of the ONERA equations.
    #[inline]
    pub fn from_motion(semichord_m: f64, m: &MotionOf<T>) -> Self {
        let v = m.velocity_mps;
        let inv_v = T::cst(1.0) / v;
        let w0_radmps = v * m.pitch_rad + m.plunge_vel_mps;
        Self {
            v_mps: v,
            inv_v_spm: inv_v,
            v_over_b_per_s: v / semichord_m,
            alpha_eff_deg: w0_radmps * inv_v * DEG_PER_RAD,
            w0_degmps: w0_radmps * DEG_PER_RAD,
            w1_degmps: m.pitch_rate_radps * semichord_m * DEG_PER_RAD,
            w0_rate_degmps2: (m.plunge_acc_mps2 + m.velocity_rate_mps2 * m.pitch_rad + v * m.pitch_rate_radps)
                * DEG_PER_RAD,
            w1_rate_degmps2: m.pitch_acc_radps2 * semichord_m * DEG_PER_RAD,
        }
    }
}

/// The state equations at one motion in affine form, dx/dt = A x + f: the state
/// vector enters linearly, the motion only through A and f.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StateEquations<T = f64> {
    /// dΓ1/dt = gamma1_from_gamma1 Γ1 + gamma1_from_aux y + gamma1_forcing.
    pub gamma1_from_gamma1: T,
    pub gamma1_from_aux: T,
    pub gamma1_forcing: T,
    /// dy/dt = aux_from_gamma1 Γ1 + aux_from_aux y + aux_forcing (modified only).
    pub aux_from_gamma1: T,
    pub aux_from_aux: T,
    pub aux_forcing: T,
    /// Stall equations of lift, moment, drag (Eqs. 3/18, 5, 7):
    /// Γ̈ = −damping Γ̇ − stiffness Γ + forcing, damping = a V/b, stiffness = r (V/b)²,
    /// forcing = −[r (V/b)² V ΔC + E (V/b) Ẇ0].
    pub stall_damping_per_s: [T; 3],
    pub stall_stiffness_per_s2: [T; 3],
    pub stall_forcing: [T; 3],
}

impl<T: Scalar> StateEquations<T> {
    /// Every coefficient 0 (the `Default` of `f64` equations).
    #[inline(always)]
    pub fn zero() -> Self {
        let z = T::cst(0.0);
        Self {
            gamma1_from_gamma1: z,
            gamma1_from_aux: z,
            gamma1_forcing: z,
            aux_from_gamma1: z,
            aux_from_aux: z,
            aux_forcing: z,
            stall_damping_per_s: [z; 3],
            stall_stiffness_per_s2: [z; 3],
            stall_forcing: [z; 3],
        }
    }

    /// dΓ1/dt and dy/dt at Γ1 = `gamma1`, y = `aux`.
    #[inline(always)]
    pub fn lift_rates(&self, gamma1: T, aux: T) -> (T, T) {
        (
            self.gamma1_from_gamma1 * gamma1 + self.gamma1_from_aux * aux + self.gamma1_forcing,
            self.aux_from_gamma1 * gamma1 + self.aux_from_aux * aux + self.aux_forcing,
        )
    }

    /// Γ̈ of stall equation `i` (0 lift, 1 moment, 2 drag) at Γ = `value`, Γ̇ = `rate`.
    #[inline(always)]
    pub fn stall_acceleration(&self, i: usize, value: T, rate: T) -> T {
        self.stall_forcing[i] - self.stall_damping_per_s[i] * rate - self.stall_stiffness_per_s2[i] * value
    }
}

/// Everything the state equations and loads need at one motion, evaluated once: the
/// equations themselves, and the few angle-dependent values the loads add to the
/// Mach-only terms of the [`super::mach_cache::MachCache`].
#[derive(Clone, Copy, Debug)]
pub struct OneraInstant<T = f64> {
    pub kinematics: OneraKinematics<T>,
    /// ΔCz at this instant (signed; Eq. A2 or the table's deviation).
    pub delta_lift: T,
    pub equations: StateEquations<T>,
}

impl<T: Scalar> OneraInstant<T> {
    /// The model at motion `m`, with `terms` the Mach-only terms at `cfg.mach(m)` (from a
    /// [`super::mach_cache::MachCache`], or fresh).
    #[inline(always)]
    pub fn new(cfg: &AeroConfig, m: &MotionOf<T>, terms: &mut MachTerms<T>) -> Self {
        Self::new_in(cfg, m, terms, StallBranch::Natural)
    }

    /// [`OneraInstant::new`] with the stall deltas taken on `branch` (see [`StallBranch`]).
    #[inline(always)]
    pub fn new_in(cfg: &AeroConfig, m: &MotionOf<T>, terms: &mut MachTerms<T>, branch: StallBranch) -> Self {
        let k = OneraKinematics::from_motion(cfg.semichord_m, m);
        let mach = terms.factors.mach;
        let deltas = terms.stall_deltas_in(cfg, k.alpha_eff_deg, branch);
        let airfoil = &terms.airfoil;
        // Angles measured from zero lift (α0 = 0 except for cambered tables): the
        // circulatory lift responds to W0 − V α0 and its rate Ẇ0 − V̇ α0.
        let w0_from_zero_lift_degmps = k.w0_degmps - k.v_mps * airfoil.zero_lift_deg;
        let w0_rate_from_zero_lift_degmps2 = k.w0_rate_degmps2 - m.velocity_rate_mps2 * airfoil.zero_lift_deg;
        let stall = StallCoefficients::new(&cfg.onera, deltas.lift, k.alpha_eff_deg);
        let c = &terms.state;
        let omega = k.v_over_b_per_s;
        let omega2 = omega * omega;
        let slope = airfoil.lift_slope_per_deg;
        // u = ∂CzL/∂θ W0 + σ W1: the quasi-steady circulation Γ1 tends to (m/s).
        let quasi_steady_input = slope * w0_from_zero_lift_degmps + c.sigma_per_deg * k.w1_degmps;
        let mut eq = StateEquations::zero();
        match cfg.model {
            ModelKind::QuasiSteady => {}
            ModelKind::Petot => {
                // Eq. 2: Γ̇1 + λ(V/b)Γ1 = λ(V/b)(∂CzL/∂θ W0 + σ W1) + (α̃ ∂CzL/∂θ + d) Ẇ0 + α̃ σ Ẇ1.
                eq.gamma1_from_gamma1 = -c.lambda * omega;
                eq.gamma1_forcing = c.lambda * omega * quasi_steady_input
                    + c.alpha_tilde * slope * w0_rate_from_zero_lift_degmps2
                    + stall.lift_d * k.w0_rate_degmps2
                    + c.alpha_tilde * c.sigma_per_deg * k.w1_rate_degmps2;
            }
            ModelKind::Modified => {
                // Eq. 17, realized without Ẅ0, Ẅ1 (derivation in docs/models.md): with
                // c = ∂CzL/∂θ, u = c W0 + σ W1, g = c Ẇ0 + σ Ẇ1 and y = Γ̇1 − A1 g,
                //   Γ̇1 = y + A1 g,
                //   ẏ = (V/b)² (A3 u − B3 Γ1) + (V/b)(A2 g − B2 Γ̇1) − A1 (ċ Ẇ0 + σ̇ Ẇ1),
                // ċ = (dc/dM) Ṁ, σ̇ = (dσ/dM) Ṁ. Exact for time-varying V and M.
                let ck = &cfg.lift_deficiency;
                // dM/dt = V̇/a = V̇ M/V when M = V/a; 0 for a fixed Mach number.
                let mach_rate_per_s =
                    if cfg.mach_from_velocity { m.velocity_rate_mps2 * mach * k.inv_v_spm } else { T::cst(0.0) };
                let input_rate = slope * w0_rate_from_zero_lift_degmps2 + c.sigma_per_deg * k.w1_rate_degmps2;
                let coefficient_rate = mach_rate_per_s
                    * (airfoil.lift_slope_per_deg_dmach * k.w0_rate_degmps2
                        + c.sigma_per_deg_dmach * k.w1_rate_degmps2);
                eq.gamma1_from_aux = T::cst(1.0);
                eq.gamma1_forcing = input_rate * ck.a1;
                eq.aux_from_gamma1 = omega2 * (-ck.b3);
                eq.aux_from_aux = omega * (-ck.b2);
                eq.aux_forcing = omega2 * ck.a3 * quasi_steady_input + omega * (ck.a2 - ck.b2 * ck.a1) * input_rate
                    - coefficient_rate * ck.a1;
            }
        }
        // Eqs. 3 = 18, 5, 7: Γ̈ + a(V/b)Γ̇ + r(V/b)²Γ = −[r(V/b)² V ΔC + E(V/b) Ẇ0].
        let loads = [
            (stall.lift_a, stall.lift_r, stall.lift_e, deltas.lift),
            (stall.moment_a, stall.moment_r, stall.moment_e, deltas.moment),
            (stall.drag_a, stall.drag_r, stall.drag_e, deltas.drag),
        ];
        for (i, (a, r, e, delta)) in loads.into_iter().enumerate() {
            eq.stall_damping_per_s[i] = a * omega;
            eq.stall_stiffness_per_s2[i] = r * omega2;
            eq.stall_forcing[i] = -(r * omega2 * k.v_mps * delta + e * omega * k.w0_rate_degmps2);
        }
        Self { kinematics: k, delta_lift: deltas.lift, equations: eq }
    }

    /// dΓ1/dt and dy/dt of the attached-flow lift state and its auxiliary.
    #[inline]
    pub fn lift_circulatory_rates(&self, x: &StateOf<T>) -> (T, T) {
        self.equations.lift_rates(x[state::LIFT_CIRCULATORY], x[state::LIFT_CIRCULATORY_AUX])
    }

    /// dx/dt of the whole state vector (Petot or modified).
    #[inline]
    pub fn derivatives(&self, x: &StateOf<T>) -> StateOf<T> {
        let (gamma1_rate, aux_rate) = self.lift_circulatory_rates(x);
        let eq = &self.equations;
        let mut dx = StateOf::<T>::from_element(T::cst(0.0));
        dx[state::LIFT_CIRCULATORY] = gamma1_rate;
        dx[state::LIFT_CIRCULATORY_AUX] = aux_rate;
        let stall_states = [
            (state::LIFT_STALL, state::LIFT_STALL_RATE),
            (state::MOMENT_STALL, state::MOMENT_STALL_RATE),
            (state::DRAG_STALL, state::DRAG_STALL_RATE),
        ];
        for (i, (value, rate)) in stall_states.into_iter().enumerate() {
            dx[value] = x[rate];
            dx[rate] = eq.stall_acceleration(i, x[value], x[rate]);
        }
        dx
    }

    /// Loads from Eqs. 1/16 (lift), 4 (moment), 6 (drag), divided by q S (and 2b):
    ///   CL = [s b Ẇ0 + k̃ b Ẇ1 + V Γ1 + V Γ2] / V²,
    ///   CM = CmL + [(σ̃m + dm) b Ẇ0 + σm V W1 + sm b Ẇ1 + V Γm2] / V²,
    ///   CD = CdL + [σd b Ẇ0 + V Γd2] / V².
    /// `terms` are the Mach-only terms at this instant's Mach number.
    #[inline]
    pub fn loads(&self, cfg: &AeroConfig, x: &StateOf<T>, terms: &mut MachTerms<T>) -> LoadsOf<T> {
        let k = &self.kinematics;
        let st = StallCoefficients::new(&cfg.onera, self.delta_lift, k.alpha_eff_deg);
        let load = terms.load();
        let airfoil = &terms.airfoil;
        let linear = airfoil.linear(k.alpha_eff_deg);
        let b = cfg.semichord_m;
        let v = k.v_mps;
        let inv_v = k.inv_v_spm;
        let inv_v2 = inv_v * inv_v;
        // Eq. 1 (Petot) = Eq. 16 (modified).
        let cl = (load.s_per_deg * b * k.w0_rate_degmps2 + load.k_tilde_per_deg * b * k.w1_rate_degmps2) * inv_v2
            + (x[state::LIFT_CIRCULATORY] + x[state::LIFT_STALL]) * inv_v;
        // Eq. 4, σm = σ0m + σ1m |ΔCz|.
        let sigma_m = load.sigma0_m_per_deg + st.moment_sigma_stall_per_deg;
        let cm = linear.moment
            + ((load.sigma_tilde_m_per_deg + st.moment_d) * b * k.w0_rate_degmps2
                + sigma_m * v * k.w1_degmps
                + load.s_m_per_deg * b * k.w1_rate_degmps2)
                * inv_v2
            + x[state::MOMENT_STALL] * inv_v;
        // Eq. 6.
        let cd = linear.drag + st.drag_sigma * b * k.w0_rate_degmps2 * inv_v2 + x[state::DRAG_STALL] * inv_v;
        let (gamma1_rate, _) = self.lift_circulatory_rates(x);
        let alpha_eff_rad = k.alpha_eff_deg / DEG_PER_RAD;
        super::loads_from_coefficients(cfg, v, (cl, cm, cd), alpha_eff_rad, airfoil, gamma1_rate)
    }

}

impl OneraInstant<f64> {
    /// Modulus of the fastest eigenvalue of the (linear in x) state equations:
    /// Γ1 (Petot: λV/b; modified: roots of s² + B2(V/b)s + B3(V/b)²) and the three
    /// stall equations (roots of s² + a(V/b)s + r(V/b)²).
    #[inline]
    pub fn fastest_rate_per_s(&self) -> f64 {
        self.fastest_rate_squared_per_s2().sqrt()
    }

    /// The square of [`OneraInstant::fastest_rate_per_s`] (a maximum over several
    /// instants then needs one square root, not one per instant and block).
    #[inline]
    pub fn fastest_rate_squared_per_s2(&self) -> f64 {
        let eq = &self.equations;
        // The Γ1 block [[∂Γ̇1/∂Γ1, ∂Γ̇1/∂y], [∂ẏ/∂Γ1, ∂ẏ/∂y]] has s² − trace s + det.
        let trace = eq.gamma1_from_gamma1 + eq.aux_from_aux;
        let det = eq.gamma1_from_gamma1 * eq.aux_from_aux - eq.gamma1_from_aux * eq.aux_from_gamma1;
        let mut fastest = largest_root_modulus_squared(-trace, det);
        for i in 0..3 {
            fastest =
                fastest.max(largest_root_modulus_squared(eq.stall_damping_per_s[i], eq.stall_stiffness_per_s2[i]));
        }
        fastest
    }

    /// An upper bound of [`OneraInstant::fastest_rate_squared_per_s2`] from the same blocks
    /// s² + p s + q, without the discriminants and square roots: max(p², q) bounds the
    /// squared largest root modulus when q ≥ 0 (real roots: |s| ≤ |p|; complex: |s|² = q).
    /// `None` if some q is not ≥ 0 (never for a validated configuration: q = r(V/b)², B3(V/b)²
    /// or 0), where it would not be a bound. A block whose p is NaN counts as q, as in the
    /// exact value. Rounding: the exact value computed in floating point exceeds its real
    /// value by a few ulps at most; [`crate::models`] keeps a relative margin of 1e-6.
    #[inline]
    pub fn fastest_rate_squared_bound_per_s2(&self) -> Option<f64> {
        let eq = &self.equations;
        let trace = eq.gamma1_from_gamma1 + eq.aux_from_aux;
        let det = eq.gamma1_from_gamma1 * eq.aux_from_aux - eq.gamma1_from_aux * eq.aux_from_gamma1;
        let mut bound = 0.0;
        let mut q_non_negative = det >= 0.0;
        // `if x > bound` (one maxsd) rather than f64::max: the same where it matters here,
        // a NaN p² is skipped by both.
        let mut take = |x: f64| {
            if x > bound {
                bound = x;
            }
        };
        take(trace * trace);
        take(det);
        for i in 0..3 {
            let (p, q) = (eq.stall_damping_per_s[i], eq.stall_stiffness_per_s2[i]);
            q_non_negative &= q >= 0.0;
            take(p * p);
            take(q);
        }
        if q_non_negative {
            Some(bound)
        } else {
            None
        }
    }
}

/// The right-hand side of one 2-state block of [`rk4_step_equations`] at one stage.
type BlockRates<'a> = dyn Fn(&StateEquations<f64>, f64, f64) -> (f64, f64) + 'a;

/// One classical RK4 step of the state equations frozen at a step's start (`e0`), midpoint
/// (`em`, both midpoint stages) and end (`e1`): bit for bit
/// `ode::rk4_step_frozen(|y| i0.derivatives(y), |y| im.derivatives(y), |y| i1.derivatives(y), x, h)`
/// for instants with these equations. The four blocks (Γ1 and its auxiliary; the lift,
/// moment and drag stall equations) are uncoupled, so the step is taken block by block,
/// each element with the same operations in the same order as the vector form
/// (x + k·h/2, then x + (((k1 + 2 k2) + 2 k3) + k4)·h/6), but with two numbers per block
/// live at a time instead of four vectors of eight.
#[inline]
pub fn rk4_step_equations(
    e0: &StateEquations<f64>,
    em: &StateEquations<f64>,
    e1: &StateEquations<f64>,
    x: &StateOf<f64>,
    h: f64,
) -> StateOf<f64> {
    let half = 0.5 * h;
    let sixth = h / 6.0;
    // RK4 of one block (a, b) with right-hand sides f(e, a, b) at the three stages.
    let block = |f: &BlockRates<'_>, a: f64, b: f64| {
        let k1 = f(e0, a, b);
        let k2 = f(em, a + k1.0 * half, b + k1.1 * half);
        let k3 = f(em, a + k2.0 * half, b + k2.1 * half);
        let k4 = f(e1, a + k3.0 * h, b + k3.1 * h);
        (
            a + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * sixth,
            b + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * sixth,
        )
    };
    let mut out = *x;
    // Γ1 and y, and the stall pairs: the right-hand sides of `OneraInstant::derivatives`.
    let lift = |e: &StateEquations<f64>, g: f64, y: f64| e.lift_rates(g, y);
    (out[state::LIFT_CIRCULATORY], out[state::LIFT_CIRCULATORY_AUX]) =
        block(&lift, x[state::LIFT_CIRCULATORY], x[state::LIFT_CIRCULATORY_AUX]);
    let stall_states = [
        (state::LIFT_STALL, state::LIFT_STALL_RATE),
        (state::MOMENT_STALL, state::MOMENT_STALL_RATE),
        (state::DRAG_STALL, state::DRAG_STALL_RATE),
    ];
    for (i, (value, rate)) in stall_states.into_iter().enumerate() {
        let stall = |e: &StateEquations<f64>, v: f64, r: f64| (r, e.stall_acceleration(i, v, r));
        (out[value], out[rate]) = block(&stall, x[value], x[rate]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aero::{AeroConfig, AeroState, AirfoilKind, Motion};
    use crate::ode::rk4_step_frozen;

    /// Instants of both ONERA models and all three airfoil kinds' equations, attached and
    /// deep in stall, at a varying speed (so the three differ in every coefficient).
    fn instants(cfg: &AeroConfig) -> Vec<[crate::aero::AeroInstant<'_>; 3]> {
        let mut out = Vec::new();
        for (pitch_deg, rate) in [(3.0, 0.4), (14.0, 1.5), (19.0, -2.0), (24.0, 0.1), (-21.0, 3.0), (27.0, -0.7)] {
            let m = |s: f64| Motion {
                pitch_rad: (pitch_deg + 40.0 * rate * s).to_radians(),
                pitch_rate_radps: rate,
                pitch_acc_radps2: -30.0 * rate,
                plunge_vel_mps: 0.3 - s,
                plunge_acc_mps2: 2.0,
                velocity_mps: 99.0 + 500.0 * s,
                velocity_rate_mps2: 500.0,
                ..Motion::default()
            };
            let h = 0.00314;
            out.push([cfg.at_motion(&m(0.0)), cfg.at_motion(&m(0.5 * h)), cfg.at_motion(&m(h))]);
        }
        out
    }

    /// Truth: the vector form of RK4 over the instants' own `derivatives`
    /// (`ode::rk4_step_frozen`). The block-by-block step gives the same bits.
    #[test]
    fn block_rk4_is_the_vector_rk4_bit_for_bit() {
        let mut checked = 0;
        for model in [ModelKind::Petot, ModelKind::Modified] {
            for airfoil in [AirfoilKind::Naca0012, AirfoilKind::Naca23010] {
                let cfg = AeroConfig { model, airfoil, ..AeroConfig::default() };
                for [i0, im, i1] in instants(&cfg) {
                    for scale in [0.0, 1.0, -3.5e3] {
                        let x = AeroState::from_fn(|i, _| scale * (0.37 * i as f64 - 1.1).sin());
                        for h in [0.00314, 1.0e-4, 0.02] {
                            let vector = rk4_step_frozen(|y| i0.derivatives(y), |y| im.derivatives(y), |y| i1.derivatives(y), &x, h);
                            let block = i0.rk4_step_to(&im, &i1, &x, h);
                            assert_eq!(block.map(f64::to_bits), vector.map(f64::to_bits), "{model:?} {airfoil:?} h = {h}");
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(checked, 2 * 2 * 6 * 3 * 3);
    }

    /// Truth: the fastest rate as defined (the largest root modulus of every block,
    /// `fastest_rate_squared_per_s2`): the cheap bound is never below it.
    #[test]
    fn the_rate_bound_is_an_upper_bound() {
        for model in [ModelKind::Petot, ModelKind::Modified] {
            for airfoil in [AirfoilKind::Naca0012, AirfoilKind::Naca23010] {
                let cfg = AeroConfig { model, airfoil, ..AeroConfig::default() };
                for stages in instants(&cfg) {
                    for i in stages {
                        let exact = i.fastest_rate_squared_per_s2();
                        let bound = i.fastest_rate_squared_bound_per_s2().expect("q >= 0 for a validated configuration");
                        assert!(exact > 0.0 && bound >= exact, "{model:?} {airfoil:?}: bound {bound} < {exact}");
                    }
                }
            }
        }
    }
}
