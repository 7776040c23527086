//! The monolithic cross-check of the aeroelastic co-simulation: the 2-DOF section of
//! Eq. 24 and the aerodynamic core integrated together in ONE RK4 over the combined state.
//!
//! Case (Laxman & Venkatesan 2007, Section III.B): a prescribed pitch θ(t) = θ0 − θ1 cos Ωt
//! is added to the elastic twist ϕ (the aerodynamics sees θ + ϕ), and the flow pulsates,
//! V(t) = V0 [1 + a cos Ωt]. The combined state is `[h, ḣ, ϕ, ϕ̇, aerodynamic states]`.
//!
//! Algebraic loop: the loads depend on ḧ and ϕ̈ (added mass: Ẇ0 = ḧ + V̇θ + Vθ̇,
//! Ẇ1 = b θ̈ in Eqs. 13 and 22–23), and Eq. 24 gives ḧ, ϕ̈ from the loads. At every
//! right-hand-side evaluation the residual `r(a) = M a + C q̇ + K q − [−L(a), M(a)]` is
//! solved for `a = (ḧ, ϕ̈)` by Newton's method on the 2×2 system: its Jacobian
//! `M − ∂[−L, M]/∂a` is formed from the core's loads at unit accelerations (exact, since
//! the loads are affine in the accelerations), and corrections are applied until they
//! fall below 4 ulp of `a` — one solve is exact to round-off, the next confirms it.
//! Nothing is lagged: this is the solution the co-simulation's implicit coupling must approach.
//!
//! Substeps: each output step is split into equal RK4 substeps no longer than `max_step_s`
//! and, unless `stability_substeps` is off (the paper's plain RK4), no longer than
//! `RK4_STABLE_RADIUS / fastest rate` of the aerodynamic core and of the structure.

use nalgebra::{Matrix2, SVector, Vector2};

use crate::aero::{AeroConfig, AeroState, Loads, ModelKind, Motion, N_STATES};
use crate::ode::{rk4_step, RK4_STABLE_RADIUS};
use crate::typical_section::{SectionParameters, SectionState};

/// Number of combined states: 4 structural, then the aerodynamic ones.
pub const N_COMBINED: usize = 4 + N_STATES;
pub type CombinedState = SVector<f64, N_COMBINED>;

/// The prescribed pitch and pulsating flow of Section III.B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forcing {
    pub pitch_mean_rad: f64,
    pub pitch_amplitude_rad: f64,
    pub omega_radps: f64,
    pub velocity_mean_mps: f64,
    /// `a` of V = V0 [1 + a cos Ωt].
    pub velocity_relative_amplitude: f64,
}

impl Default for Forcing {
    /// Section III.B: θ = 12 − 6 cos Ωt deg, V = 113 [1 + 0.40 cos Ωt] m/s, Ω = 22.82 rad/s.
    fn default() -> Self {
        Self {
            pitch_mean_rad: 12f64.to_radians(),
            pitch_amplitude_rad: 6f64.to_radians(),
            omega_radps: 22.82,
            velocity_mean_mps: 113.0,
            velocity_relative_amplitude: 0.40,
        }
    }
}

impl Forcing {
    /// `(θ, θ̇, θ̈)` of θ = θ0 − θ1 cos Ωt.
    pub fn pitch(&self, t: f64) -> (f64, f64, f64) {
        let (s, c) = (self.omega_radps * t).sin_cos();
        let w = self.omega_radps;
        let a = self.pitch_amplitude_rad;
        (self.pitch_mean_rad - a * c, a * w * s, a * w * w * c)
    }

    /// `(V, V̇)` of V = V0 [1 + a cos Ωt].
    pub fn velocity(&self, t: f64) -> (f64, f64) {
        let (s, c) = (self.omega_radps * t).sin_cos();
        let v0 = self.velocity_mean_mps;
        let a = self.velocity_relative_amplitude;
        (v0 * (1.0 + a * c), -v0 * a * self.omega_radps * s)
    }

    /// The forcing period 2π/Ω (s).
    pub fn period_s(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.omega_radps
    }
}

/// Everything at one instant of the combined system, the loop solved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// `(ḧ, ϕ̈)`.
    pub accelerations: Vector2<f64>,
    pub motion: Motion,
    pub loads: Loads,
    pub derivative: CombinedState,
    /// Newton corrections after the first solve (1 = the first solve was confirmed).
    pub loop_iterations: u32,
}

/// The aeroelastic system of Section III.B.
#[derive(Clone, Debug, PartialEq)]
pub struct Aeroelastic {
    pub section: SectionParameters,
    pub aero: AeroConfig,
    pub forcing: Forcing,
    /// Largest RK4 substep (s).
    pub max_step_s: f64,
    /// Also bound substeps by the RK4 stability limit of the fastest eigenvalue.
    pub stability_substeps: bool,
}

/// Most substeps per output step before the run is refused.
pub const MAX_SUBSTEPS: f64 = 1.0e5;
/// Most Newton corrections of the added-mass loop.
pub const MAX_LOOP_ITERATIONS: u32 = 8;

impl Aeroelastic {
    /// The paper's case for `model` and a centre of mass `cg_offset_chords` aft of the
    /// elastic axis: the section of Section III.B, the aerodynamic core's defaults with
    /// b = 0.209 m, and the RK4 step 0.00314 s as the largest substep.
    pub fn paper(model: ModelKind, cg_offset_chords: f64) -> Self {
        let section = SectionParameters { cg_offset_chords, ..Default::default() };
        let aero = AeroConfig { model, semichord_m: section.semichord_m, ..Default::default() };
        Self { section, aero, forcing: Forcing::default(), max_step_s: 0.00314, stability_substeps: true }
    }

    /// The structural part of a combined state.
    pub fn structure(x: &CombinedState) -> SectionState {
        x.fixed_rows::<4>(0).into_owned()
    }

    /// The aerodynamic part of a combined state.
    pub fn aero_states(x: &CombinedState) -> AeroState {
        x.fixed_rows::<N_STATES>(4).into_owned()
    }

    /// A combined state from the structure's state, aerodynamic states at zero (as in the paper).
    pub fn initial(structure: SectionState) -> CombinedState {
        let mut x = CombinedState::zeros();
        x.fixed_rows_mut::<4>(0).copy_from(&structure);
        x
    }

    /// The aerodynamics' motion: pitch θ(t) + ϕ, plunge h, the flow V(t).
    pub fn motion(&self, t: f64, x: &CombinedState, acc: &Vector2<f64>) -> Motion {
        let (th, thd, thdd) = self.forcing.pitch(t);
        let (v, vd) = self.forcing.velocity(t);
        Motion {
            pitch_rad: th + x[2],
            pitch_rate_radps: thd + x[3],
            pitch_acc_radps2: thdd + acc[1],
            plunge_m: x[0],
            plunge_vel_mps: x[1],
            plunge_acc_mps2: acc[0],
            velocity_mps: v,
            velocity_rate_mps2: vd,
        }
    }

    /// The combined system at `(t, x)` with the added-mass loop solved (see the module doc).
    pub fn evaluate(&self, t: f64, x: &CombinedState) -> Result<Evaluation, String> {
        let xa = Self::aero_states(x);
        let s = &self.section;
        let mass = s.mass_matrix();
        let q = Vector2::new(x[0], x[2]);
        let v = Vector2::new(x[1], x[3]);
        let elastic = s.damping_matrix() * v + s.stiffness_matrix() * q;
        let generalized = |a: &Vector2<f64>| -> Result<(Vector2<f64>, Motion, Loads), String> {
            let m = self.motion(t, x, a);
            self.aero.check_motion(&m).map_err(|e| format!("t = {t} s: {e}"))?;
            let l = self.aero.loads(&m, &xa);
            Ok((Vector2::new(-l.lift_n, l.moment_nm), m, l))
        };
        let residual = |a: &Vector2<f64>, f: &Vector2<f64>| mass * a + elastic - f;
        let zero = Vector2::zeros();
        let (f0, _, _) = generalized(&zero)?;
        let (fh, _, _) = generalized(&Vector2::new(1.0, 0.0))?;
        let (fp, _, _) = generalized(&Vector2::new(0.0, 1.0))?;
        let jacobian: Matrix2<f64> = mass - Matrix2::from_columns(&[fh - f0, fp - f0]);
        let lu = jacobian.lu();
        let mut a = lu.solve(&-residual(&zero, &f0)).ok_or_else(|| {
            format!("t = {t} s: the added-mass system is singular (Jacobian {jacobian})")
        })?;
        let mut iterations = 0;
        let (mut f, mut m, mut l) = generalized(&a)?;
        loop {
            iterations += 1;
            let da = lu.solve(&-residual(&a, &f)).unwrap_or(Vector2::zeros());
            let small = da.amax() <= 4.0 * f64::EPSILON * a.amax();
            if !small {
                a += da;
                (f, m, l) = generalized(&a)?;
            }
            if small || iterations >= MAX_LOOP_ITERATIONS {
                break;
            }
        }
        let rates = self.aero.derivatives(&m, &xa);
        let mut d = CombinedState::zeros();
        d[0] = x[1];
        d[1] = a[0];
        d[2] = x[3];
        d[3] = a[1];
        d.fixed_rows_mut::<N_STATES>(4).copy_from(&rates);
        let _ = f;
        Ok(Evaluation { accelerations: a, motion: m, loads: l, derivative: d, loop_iterations: iterations })
    }

    /// The fastest eigenvalue modulus to respect at `(t, x)`: the aerodynamic core's and
    /// the structure's highest natural frequency (rad/s).
    fn fastest_rate(&self, t: f64, x: &CombinedState) -> Result<f64, String> {
        let e = self.evaluate(t, x)?;
        let structural = 2.0 * std::f64::consts::PI * self.section.natural_frequencies_hz().1;
        Ok(self.aero.fastest_rate_per_s(&e.motion, &Self::aero_states(x)).max(structural))
    }

    /// One output step from `(t, x)` by `h`: equal RK4 substeps (see the module doc).
    /// Returns the new state and the number of substeps, or why it failed.
    pub fn step(&self, t: f64, x: &CombinedState, h: f64) -> Result<(CombinedState, usize), String> {
        let mut dt = self.max_step_s.min(h);
        if self.stability_substeps {
            let rate = self.fastest_rate(t, x)?;
            if rate > 0.0 {
                dt = dt.min(RK4_STABLE_RADIUS / rate);
            }
        }
        let n = (h / dt).ceil().max(1.0);
        if !(n <= MAX_SUBSTEPS) {
            return Err(format!("t = {t} s: a step of {h} s would need {n:.3e} substeps"));
        }
        let n = n as usize;
        let dt = h / n as f64;
        let mut failure: Option<String> = None;
        let mut f = |s: f64, y: &CombinedState| match self.evaluate(s, y) {
            Ok(e) => e.derivative,
            Err(msg) => {
                failure.get_or_insert(msg);
                CombinedState::from_element(f64::NAN)
            }
        };
        let mut y = *x;
        for k in 0..n {
            y = rk4_step(&mut f, t + k as f64 * dt, &y, dt);
        }
        if let Some(msg) = failure {
            return Err(msg);
        }
        if let Some(bad) = (0..N_COMBINED).find(|&k| !y[k].is_finite()) {
            return Err(format!("t = {} s: state {bad} became {}", t + h, y[bad]));
        }
        Ok((y, n))
    }
}

/// One sample of a run: the loop solved at `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub state: CombinedState,
    pub accelerations: Vector2<f64>,
    pub cl: f64,
    pub cm: f64,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    pub steps: usize,
    pub substeps_max: usize,
    /// The time and the reason when the response diverged (grew past the bounds, or a
    /// value became non-finite, or the aerodynamics refused the motion).
    pub diverged: Option<(f64, String)>,
}

/// Bounds past which a response counts as diverged: |h| in semichords, |ϕ| in rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DivergenceBounds {
    pub plunge_semichords: f64,
    pub twist_rad: f64,
}

impl Default for DivergenceBounds {
    /// |h| > 50 b (10 m for the paper's section; the bounded responses stay below 2 m)
    /// or |ϕ| > 1 rad (57 deg: far outside any credible aerodynamics).
    fn default() -> Self {
        Self { plunge_semichords: 50.0, twist_rad: 1.0 }
    }
}

/// Runs from `x0` at t = 0 for `n_steps` steps of `h`, calling `sample` at t = 0 and after
/// every step. A diverging response ends the run with its time, never a panic.
pub fn simulate(
    system: &Aeroelastic,
    x0: CombinedState,
    h: f64,
    n_steps: usize,
    bounds: DivergenceBounds,
    mut sample: impl FnMut(&Sample),
) -> RunOutcome {
    let mut x = x0;
    let mut outcome = RunOutcome { steps: 0, substeps_max: 0, diverged: None };
    let emit = |t: f64, x: &CombinedState, sample: &mut dyn FnMut(&Sample)| -> Result<(), String> {
        let e = system.evaluate(t, x)?;
        sample(&Sample { t, state: *x, accelerations: e.accelerations, cl: e.loads.cl, cm: e.loads.cm });
        Ok(())
    };
    if let Err(msg) = emit(0.0, &x, &mut sample) {
        outcome.diverged = Some((0.0, msg));
        return outcome;
    }
    for k in 0..n_steps {
        let t = k as f64 * h;
        let t_next = (k + 1) as f64 * h;
        match system.step(t, &x, h) {
            Ok((y, n)) => {
                x = y;
                outcome.substeps_max = outcome.substeps_max.max(n);
            }
            Err(msg) => {
                outcome.diverged = Some((t_next, msg));
                return outcome;
            }
        }
        outcome.steps = k + 1;
        let b = system.section.semichord_m * bounds.plunge_semichords;
        if !(x[0].abs() <= b && x[2].abs() <= bounds.twist_rad) {
            outcome.diverged = Some((
                t_next,
                format!("t = {t_next} s: |h| = {:.3} m (bound {b} m), |phi| = {:.3} rad (bound {} rad)", x[0].abs(), x[2].abs(), bounds.twist_rad),
            ));
            return outcome;
        }
        if let Err(msg) = emit(t_next, &x, &mut sample) {
            outcome.diverged = Some((t_next, msg));
            return outcome;
        }
    }
    outcome
}

/// The largest Lyapunov exponent by Benettin's renormalized two-trajectory method.
#[derive(Clone, Debug, PartialEq)]
pub struct Benettin {
    /// The estimate over the whole averaging time (1/s).
    pub exponent_per_s: f64,
    /// Estimates over equal consecutive blocks of the averaging time, for the spread.
    pub block_exponents_per_s: Vec<f64>,
    pub transient_s: f64,
    pub averaging_s: f64,
    pub renormalization_s: f64,
    pub diverged: Option<(f64, String)>,
}

/// Scales of the combined state for the distance of two trajectories: h/b, ḣ/(bΩ), ϕ,
/// ϕ̇/Ω, aerodynamic states over V0 (rates over V0 Ω). Any fixed norm gives the same
/// exponent in the limit; these make the components comparable.
pub fn distance_weights(system: &Aeroelastic) -> CombinedState {
    let b = system.section.semichord_m;
    let w = system.forcing.omega_radps;
    let v0 = system.forcing.velocity_mean_mps;
    let mut s = CombinedState::from_element(1.0 / v0);
    s[0] = 1.0 / b;
    s[1] = 1.0 / (b * w);
    s[2] = 1.0;
    s[3] = 1.0 / w;
    for k in [3usize, 5, 7] {
        s[4 + k] = 1.0 / (v0 * w);
    }
    s
}

/// How Benettin's estimate is run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenettinSettings {
    /// Output step (s).
    pub step_s: f64,
    /// Discarded time before the neighbour is started (s).
    pub transient_s: f64,
    /// Averaging time (s).
    pub averaging_s: f64,
    /// Steps between renormalizations.
    pub renorm_steps: usize,
    /// Weighted distance the neighbour is kept at.
    pub d0: f64,
    /// Number of equal sub-estimates, for the spread.
    pub blocks: usize,
    /// The component of the combined state displaced to start the neighbour (2: ϕ).
    pub displaced: usize,
}

impl Default for BenettinSettings {
    /// The paper's step; renormalized every 10 steps (0.0314 s); d0 = 1e-7.
    fn default() -> Self {
        Self { step_s: 0.00314, transient_s: 50.0, averaging_s: 200.0, renorm_steps: 10, d0: 1e-7, blocks: 5, displaced: 2 }
    }
}

/// Benettin's estimate: run `transient_s` from `x0`, then follow a neighbour at weighted
/// distance `d0` (first displaced in one component, ϕ by default), renormalizing it back to `d0` every `renorm_steps`
/// steps and summing the logarithms of the growth, for `averaging_s` seconds.
pub fn benettin(system: &Aeroelastic, x0: CombinedState, settings: &BenettinSettings) -> Benettin {
    let BenettinSettings { step_s: h, transient_s, averaging_s, renorm_steps, d0, blocks, displaced } = *settings;
    let weights = distance_weights(system);
    let norm = |d: &CombinedState| d.component_mul(&weights).norm();
    let mut out = Benettin {
        exponent_per_s: f64::NAN,
        block_exponents_per_s: Vec::new(),
        transient_s,
        averaging_s,
        renormalization_s: renorm_steps as f64 * h,
        diverged: None,
    };
    let n_transient = (transient_s / h).round() as usize;
    let mut x = x0;
    for k in 0..n_transient {
        match system.step(k as f64 * h, &x, h) {
            Ok((y, _)) => x = y,
            Err(msg) => {
                out.diverged = Some((k as f64 * h, msg));
                return out;
            }
        }
    }
    let mut y = x;
    let k = displaced.min(N_COMBINED - 1);
    y[k] += d0 / weights[k];
    let renorm_steps = renorm_steps.max(1);
    let n_intervals = ((averaging_s / h).round() as usize / renorm_steps).max(1);
    let blocks = blocks.clamp(1, n_intervals);
    let per_block = n_intervals / blocks;
    let mut total = 0.0;
    let mut block_sum = 0.0;
    let mut step = n_transient;
    for i in 0..n_intervals {
        for _ in 0..renorm_steps {
            let t = step as f64 * h;
            match (system.step(t, &x, h), system.step(t, &y, h)) {
                (Ok((a, _)), Ok((b, _))) => {
                    x = a;
                    y = b;
                }
                (Err(msg), _) | (_, Err(msg)) => {
                    out.diverged = Some((t, msg));
                    return out;
                }
            }
            step += 1;
        }
        let d = norm(&(y - x));
        if !(d > 0.0 && d.is_finite()) {
            out.diverged = Some((step as f64 * h, format!("the distance of the trajectories became {d}")));
            return out;
        }
        let growth = (d / d0).ln();
        total += growth;
        block_sum += growth;
        y = x + (y - x) * (d0 / d);
        if (i + 1) % per_block == 0 && out.block_exponents_per_s.len() < blocks {
            out.block_exponents_per_s.push(block_sum / (per_block as f64 * renorm_steps as f64 * h));
            block_sum = 0.0;
        }
    }
    out.exponent_per_s = total / (n_intervals as f64 * renorm_steps as f64 * h);
    out.averaging_s = n_intervals as f64 * renorm_steps as f64 * h;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truth: the added-mass loop is solved exactly — the accelerations returned satisfy
    /// Eq. 24 with the loads evaluated at those same accelerations, to round-off.
    #[test]
    fn algebraic_loop_is_solved_to_round_off() {
        for model in [ModelKind::QuasiSteady, ModelKind::Modified] {
            let sys = Aeroelastic::paper(model, 0.05);
            let mut x = Aeroelastic::initial(SectionState::new(-0.3, 4.0, 0.02, -1.5));
            x[4] = 10.0;
            let t = 0.1;
            let e = sys.evaluate(t, &x).unwrap();
            let m = sys.motion(t, &x, &e.accelerations);
            let l = sys.aero.loads(&m, &Aeroelastic::aero_states(&x));
            let a = sys.section.accelerations(&Aeroelastic::structure(&x), l.lift_n, l.moment_nm);
            let err = (a - e.accelerations).amax();
            assert!(err <= 1e-12 * (1.0 + a.amax()), "{model:?}: {err} ({a} vs {})", e.accelerations);
            assert!(e.loop_iterations <= 3, "{model:?}: {} iterations", e.loop_iterations);
        }
    }

    /// Truth: with the aerodynamics switched off (zero air density) the monolithic RK4 of
    /// the section converges to the exact propagation of `section.rs` at fourth order.
    #[test]
    fn without_air_the_structure_matches_the_exact_propagation() {
        let mut sys = Aeroelastic::paper(ModelKind::QuasiSteady, 0.03);
        sys.aero.air_density_kgpm3 = 0.0;
        sys.max_step_s = 1.0;
        let x0 = SectionState::new(0.05, 0.0, 0.01, 0.0);
        let error = |h: f64| {
            let n = (0.5 / h).round() as usize;
            let mut last = CombinedState::zeros();
            simulate(&sys, Aeroelastic::initial(x0), h, n, DivergenceBounds::default(), |s| last = s.state);
            let exact = crate::typical_section::Propagator::new(&sys.section, 0.5)
                .advance(&x0, &crate::typical_section::LoadPolynomial::default());
            (Aeroelastic::structure(&last) - exact).amax()
        };
        let (e1, e2) = (error(0.0025), error(0.00125));
        assert!(e1 < 1e-3, "{e1}");
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.3, "order {order} ({e1}, {e2})");
    }

    /// Truth: for a linear system the largest Lyapunov exponent is the largest real part of
    /// its eigenvalues. Without air, with viscous damping and x_cg = 3 %, those of the
    /// section's state matrix (quasi-steady aerodynamics: no aerodynamic states either).
    #[test]
    fn benettin_recovers_the_decay_rate_of_a_linear_section() {
        let mut sys = Aeroelastic::paper(ModelKind::QuasiSteady, 0.03);
        sys.aero.air_density_kgpm3 = 0.0;
        sys.section.plunge_damping_nspm = 10.0;
        sys.section.twist_damping_nmsprad = 0.5;
        // Displaced in h: the least damped mode is mostly plunge, so the neighbour lies along it
        // from the start (displaced in ϕ it would first decay with the twist mode for a while).
        let settings = BenettinSettings { transient_s: 1.0, averaging_s: 20.0, displaced: 0, ..Default::default() };
        let b = benettin(&sys, Aeroelastic::initial(SectionState::new(0.01, 0.0, 0.0, 0.0)), &settings);
        let (a, _) = sys.section.state_space();
        let exact = a.complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
        assert!(b.diverged.is_none(), "{:?}", b.diverged);
        // The first block carries the one-time growth of the distance while the neighbour's
        // displacement (in h alone) takes the shape of the mode; the later ones do not.
        let later = &b.block_exponents_per_s[1..];
        let mean = later.iter().sum::<f64>() / later.len() as f64;
        assert!((mean / exact - 1.0).abs() < 0.03, "{mean} vs {exact} (blocks {:?})", b.block_exponents_per_s);
    }

    /// Truth: a section with negative damping grows without bound; the run reports it as
    /// diverged with a time, it does not panic.
    #[test]
    fn growing_response_is_reported_as_diverged() {
        let mut sys = Aeroelastic::paper(ModelKind::QuasiSteady, 0.0);
        sys.aero.air_density_kgpm3 = 0.0;
        sys.section.plunge_damping_nspm = -60.0;
        let out = simulate(
            &sys,
            Aeroelastic::initial(SectionState::new(0.01, 0.0, 0.0, 0.0)),
            0.00314,
            20_000,
            DivergenceBounds::default(),
            |_| {},
        );
        let (t, why) = out.diverged.expect("must diverge");
        // |h| grows as 0.01 e^{ζωt}, ζω = 60/(2·7.95) = 3.77/s: 10.45 m at t ≈ ln(1045)/3.77 = 1.85 s.
        assert!((t - 1.85).abs() < 0.15, "diverged at {t}: {why}");
    }
}
