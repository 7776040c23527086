//! Tests of the aerodynamics, each against a truth computed independently here:
//! direct integration of Eq. 17, the static polar of Appendix I, closed-form frequency
//! responses, Eqs. 22–23 written out, numerical eigenvalues, mirror symmetry.

use super::*;
use crate::ode::{rk4_step, RK4_STABLE_RADIUS};
use nalgebra::{Complex, SMatrix};
use std::f64::consts::PI;

const DEG: f64 = PI / 180.0;

// ---------------------------------------------------------------------------------------
// Independent transcriptions of the paper's formulas (re-typed, not taken from the module).

/// Eq. A1: p0 = 0.10 (1 − M⁸)/√(1 − M²), per degree.
pub(super) fn paper_p0(m: f64) -> f64 {
    0.10 * (1.0 - m.powi(8)) / (1.0 - m * m).sqrt()
}

/// σ below Eqs. 1–7, per degree.
fn paper_sigma(m: f64) -> f64 {
    2.0 * PI / (1.0 - m * m).sqrt() * PI / 180.0
}

/// Appendix I static polar (Cz, Cm, Cd) at `theta_deg`, written for θ ≥ 0 and mirrored here.
pub(super) fn paper_static_polar(theta_deg: f64, m: f64) -> (f64, f64, f64) {
    let t = theta_deg.abs();
    let sign = theta_deg.signum();
    let p0 = paper_p0(m);
    let theta_d = 15.0 * (1.0 - m * m);
    let p1 = 0.1 * m.powi(4);
    let c1 = 0.7 * (1.0 - m);
    let h1 = -0.5 + (1.5 - m) * m * m;
    let c2 = -0.09 - 0.08 * (-30.0 * (m - 0.6).powi(2)).exp();
    let h2 = -0.4 - 0.21 * (22.0 * (0.45 - m)).atan();
    let theta_max = 25.0;
    let theta_mach = 18.0 - 2.0 * (4.0 * m).atan();
    let u = (theta_max - theta_d) / (theta_mach - theta_d);
    let (dcz, dcm, dcd) = if t < theta_d {
        (0.0, 0.0, 0.0)
    } else {
        let dcz = (p0 - p1) * (t - theta_d) - c1 * ((h1 * (t - theta_d)).exp() - 1.0);
        let dcm = c2 * ((h2 * (t - theta_d)).exp() - 1.0);
        let tc = t.min(theta_max);
        let dcd = (0.008 - 0.30) * (1.0 - ((theta_max - tc) / (theta_max - theta_d)).powf(u));
        (dcz, dcm, dcd)
    };
    (p0 * theta_deg - sign * dcz, 0.0 - sign * dcm, 0.008 - dcd)
}

/// Eq. 15's coefficients as printed (A1 = 0.50, A2 = 0.393, A3 = 0.0439425, B2 = 0.5515,
/// B3 = 0.0439075), re-typed here rather than taken from `LiftDeficiency::default()`, so that a
/// wrong default fails the tests below instead of moving their truth with it.
pub(super) const PAPER_EQ15: LiftDeficiency = LiftDeficiency { a1: 0.50, a2: 0.393, a3: 0.0439425, b2: 0.5515, b3: 0.0439075 };

/// Second-order C(k) of Eq. 15 at s = ik.
fn paper_ck_second_order(ck: &LiftDeficiency, k: f64) -> Complex<f64> {
    let s = Complex::new(0.0, k);
    (s * s * ck.a1 + s * ck.a2 + ck.a3) / (s * s + s * ck.b2 + ck.b3)
}

/// Petot's first-order C(k) of Eq. 12 (Eq. 14 at M = 0): (α̃ ik + λ)/(ik + λ).
fn paper_ck_first_order(m: f64, k: f64) -> Complex<f64> {
    let lambda = 0.17 - 0.13 * m;
    let alpha_tilde = 0.53 + 0.25 * ((1.0 - m * m).sqrt() - 1.0);
    let s = Complex::new(0.0, k);
    (s * alpha_tilde + lambda) / (s + lambda)
}

// ---------------------------------------------------------------------------------------
// Motions.

/// value = mean + amplitude cos(ω t + phase), with its first three derivatives.
#[derive(Clone, Copy)]
struct Harmonic {
    mean: f64,
    amplitude: f64,
    omega: f64,
    phase: f64,
}

impl Harmonic {
    fn constant(mean: f64) -> Self {
        Self { mean, amplitude: 0.0, omega: 0.0, phase: 0.0 }
    }
    fn derivative(&self, t: f64, order: u32) -> f64 {
        let arg = self.omega * t + self.phase;
        let scale = self.amplitude * self.omega.powi(order as i32);
        match order % 4 {
            0 => self.mean + scale * arg.cos(),
            1 => -scale * arg.sin(),
            2 => -scale * arg.cos(),
            _ => scale * arg.sin(),
        }
    }
}

#[derive(Clone, Copy)]
struct Prescribed {
    pitch_rad: Harmonic,
    plunge_m: Harmonic,
    velocity_mps: Harmonic,
}

impl Prescribed {
    fn motion(&self, t: f64) -> Motion {
        Motion {
            pitch_rad: self.pitch_rad.derivative(t, 0),
            pitch_rate_radps: self.pitch_rad.derivative(t, 1),
            pitch_acc_radps2: self.pitch_rad.derivative(t, 2),
            plunge_m: self.plunge_m.derivative(t, 0),
            plunge_vel_mps: self.plunge_m.derivative(t, 1),
            plunge_acc_mps2: self.plunge_m.derivative(t, 2),
            velocity_mps: self.velocity_mps.derivative(t, 0),
            velocity_rate_mps2: self.velocity_mps.derivative(t, 1),
        }
    }
    fn pitching(mean_deg: f64, amplitude_deg: f64, omega: f64, v_mps: f64) -> Self {
        Self {
            pitch_rad: Harmonic { mean: mean_deg * DEG, amplitude: amplitude_deg * DEG, omega, phase: 0.0 },
            plunge_m: Harmonic::constant(0.0),
            velocity_mps: Harmonic::constant(v_mps),
        }
    }
}

fn config(model: ModelKind, airfoil: AirfoilKind) -> AeroConfig {
    AeroConfig { model, airfoil, ..AeroConfig::default() }
}

/// Fixed-step RK4 of the model under a prescribed motion; `observe(t, motion, x)` is
/// called at t = 0 and after every step.
fn simulate(
    cfg: &AeroConfig,
    motion: &Prescribed,
    step_s: f64,
    n_steps: usize,
    mut observe: impl FnMut(f64, &Motion, &AeroState),
) -> AeroState {
    let mut x = AeroState::zeros();
    let mut f = |t: f64, y: &AeroState| cfg.derivatives(&motion.motion(t), y);
    observe(0.0, &motion.motion(0.0), &x);
    for i in 0..n_steps {
        let t = i as f64 * step_s;
        x = rk4_step(&mut f, t, &x, step_s);
        let t1 = (i + 1) as f64 * step_s;
        observe(t1, &motion.motion(t1), &x);
    }
    x
}

// ---------------------------------------------------------------------------------------
// 1. Eq. 17 realization against direct integration of Eq. 17 with analytic Ẅ0, Ẅ1.

/// Truth: Eq. 17 integrated as a second-order ODE in Γ1, its right side built from the
/// analytic second derivatives Ẅ0 = V̈θ + 2V̇θ̇ + Vθ̈ + h⃛, Ẅ1 = bθ⃛ (deg), with
/// ∂CzL/∂θ and σ at the instantaneous Mach number V/a, in pitch + plunge + pulsating V.
#[test]
fn eq17_realization_matches_direct_second_order_integration() {
    for airfoil in [AirfoilKind::Naca0012, AirfoilKind::Naca23010] {
        let cfg = config(ModelKind::Modified, airfoil);
        let b = cfg.semichord_m;
        let ck = PAPER_EQ15;
        let prescribed = Prescribed {
            pitch_rad: Harmonic { mean: 6.0 * DEG, amplitude: 5.0 * DEG, omega: 25.0, phase: 0.4 },
            plunge_m: Harmonic { mean: 0.0, amplitude: 0.03, omega: 25.0, phase: -PI / 2.0 },
            velocity_mps: Harmonic { mean: 100.0, amplitude: 39.6, omega: 25.0, phase: 0.0 },
        };
        let p = prescribed;
        // Input u = c W0 + σ W1 and its first and second time derivatives, analytic.
        let slope = |m: f64| match airfoil {
            AirfoilKind::Naca0012 => paper_p0(m),
            AirfoilKind::Naca23010 => 0.11831,
            AirfoilKind::Table => unreachable!("analytic airfoils only"),
        };
        let rhs = |t: f64, y: &nalgebra::Vector2<f64>| {
            let th = |o| p.pitch_rad.derivative(t, o);
            let h = |o| p.plunge_m.derivative(t, o);
            let v = |o| p.velocity_mps.derivative(t, o);
            let mach = v(0) / cfg.speed_of_sound_mps;
            let (c, sigma) = (slope(mach), paper_sigma(mach));
            let w0 = (v(0) * th(0) + h(1)) / DEG;
            let w1 = b * th(1) / DEG;
            let w0_dot = (v(1) * th(0) + v(0) * th(1) + h(2)) / DEG;
            let w1_dot = b * th(2) / DEG;
            let w0_ddot = (v(2) * th(0) + 2.0 * v(1) * th(1) + v(0) * th(2) + h(3)) / DEG;
            let w1_ddot = b * th(3) / DEG;
            let om = v(0) / b;
            // Eq. 17
            let gamma1_ddot = ck.a3 * om * om * (c * w0 + sigma * w1)
                + ck.a2 * om * (c * w0_dot + sigma * w1_dot)
                + ck.a1 * (c * w0_ddot + sigma * w1_ddot)
                - ck.b2 * om * y[1]
                - ck.b3 * om * om * y[0];
            (nalgebra::Vector2::new(y[1], gamma1_ddot), ck.a1 * (c * w0_dot + sigma * w1_dot))
        };
        let step = 1e-5;
        let n = 40_000; // 0.4 s: 1.6 periods, through the start transient
                        // Same initial condition as the realization's zero state: Γ1 = 0, y = 0 ⇒ Γ̇1 = A1 g(0).
        let mut direct = nalgebra::Vector2::new(0.0, rhs(0.0, &nalgebra::Vector2::zeros()).1);
        let mut direct_history = Vec::with_capacity(n + 1);
        direct_history.push(direct);
        let mut f = |t: f64, y: &nalgebra::Vector2<f64>| rhs(t, y).0;
        for i in 0..n {
            direct = rk4_step(&mut f, i as f64 * step, &direct, step);
            direct_history.push(direct);
        }
        let scale = direct_history.iter().map(|y| y[0].abs()).fold(0.0, f64::max);
        let rate_scale = direct_history.iter().map(|y| y[1].abs()).fold(0.0, f64::max);
        let mut worst = 0.0f64;
        let mut worst_rate = 0.0f64;
        let mut i = 0;
        simulate(&cfg, &prescribed, step, n, |_t, m, x| {
            worst = worst.max((x[state::LIFT_CIRCULATORY] - direct_history[i][0]).abs() / scale);
            let rate = cfg.loads(m, x).lift_circulatory_rate;
            worst_rate = worst_rate.max((rate - direct_history[i][1]).abs() / rate_scale);
            i += 1;
        });
        assert!(scale > 10.0, "Γ1 scale {scale} m/s: the test must exercise the lift");
        assert!(worst < 1e-6, "{airfoil:?}: Γ1 realization vs direct Eq. 17: relative error {worst:e}");
        assert!(worst_rate < 1e-6, "{airfoil:?}: dΓ1/dt relative error {worst_rate:e}");
    }
}

/// Truth: the realization's only V̇-through-Mach term is −A1(ċ Ẇ0 + σ̇ Ẇ1) in dy/dt, with
/// ċ, σ̇ from central differences of the paper's p0(M), σ(M) times dM/dt = V̇/a. Compared
/// with a fixed Mach number equal to the instantaneous V/a, the rates differ by exactly that.
#[test]
fn eq17_mach_rate_term_in_pulsating_flow() {
    let cfg = config(ModelKind::Modified, AirfoilKind::Naca0012);
    let m = Prescribed {
        pitch_rad: Harmonic { mean: 6.0 * DEG, amplitude: 5.0 * DEG, omega: 25.0, phase: 0.4 },
        plunge_m: Harmonic { mean: 0.0, amplitude: 0.03, omega: 25.0, phase: -PI / 2.0 },
        velocity_mps: Harmonic { mean: 100.0, amplitude: 39.6, omega: 25.0, phase: 0.0 },
    }
    .motion(0.05);
    let mach = m.velocity_mps / cfg.speed_of_sound_mps;
    let fixed = AeroConfig { mach_from_velocity: false, mach_number: mach, ..cfg.clone() };
    let x = AeroState::from_element(3.0);
    let difference = cfg.derivatives(&m, &x) - fixed.derivatives(&m, &x);
    let e = 1e-6;
    let slope_rate =
        (paper_p0(mach + e) - paper_p0(mach - e)) / (2.0 * e) * m.velocity_rate_mps2 / cfg.speed_of_sound_mps;
    let sigma_rate =
        (paper_sigma(mach + e) - paper_sigma(mach - e)) / (2.0 * e) * m.velocity_rate_mps2 / cfg.speed_of_sound_mps;
    let w0_rate_deg =
        (m.plunge_acc_mps2 + m.velocity_rate_mps2 * m.pitch_rad + m.velocity_mps * m.pitch_rate_radps) / DEG;
    let w1_rate_deg = cfg.semichord_m * m.pitch_acc_radps2 / DEG;
    let expected = -PAPER_EQ15.a1 * (slope_rate * w0_rate_deg + sigma_rate * w1_rate_deg);
    assert!(expected.abs() > 1.0, "the case must exercise the term: {expected}");
    let got = difference[state::LIFT_CIRCULATORY_AUX];
    assert!((got - expected).abs() < 1e-6 * expected.abs(), "{got} vs {expected}");
    for i in [0, 2, 3, 4, 5, 6, 7] {
        assert_eq!(difference[i], 0.0, "state {i}");
    }
}

// ---------------------------------------------------------------------------------------
// 2. Quasi-static limit.

/// One cycle of θ = 22 sin(kτ) deg at V = 99 m/s (M = 0.3): (θ deg, CL, CM, CD) at
/// `n` + 1 equally spaced phases.
fn sweep(model: ModelKind, k: f64, n: usize) -> Vec<(f64, f64, f64, f64)> {
    let cfg = config(model, AirfoilKind::Naca0012);
    let v = 99.0;
    let omega = k * v / cfg.semichord_m;
    let prescribed = Prescribed {
        pitch_rad: Harmonic { mean: 0.0, amplitude: 22.0 * DEG, omega, phase: -PI / 2.0 },
        plunge_m: Harmonic::constant(0.0),
        velocity_mps: Harmonic::constant(v),
    };
    let step = 2.0 * PI / omega / n as f64;
    let mut out = Vec::with_capacity(n + 1);
    simulate(&cfg, &prescribed, step, n, |_t, m, x| {
        let loads = cfg.loads(m, x);
        out.push((m.pitch_rad / DEG, loads.cl, loads.cm, loads.cd));
    });
    out
}

/// Truth: Appendix I's static polar (Cz = CzL − ΔCz, Cm = CmL − ΔCm, Cd = CdL − ΔCd),
/// transcribed independently above. A sweep θ = 22 sin(kτ) deg through stall and back,
/// at positive and negative angles: at k = 0.001 the loop lies within the lag of the
/// static polar (|ΔCL| < 0.04), and that largest deviation halves with k (k = 0.001,
/// 0.0005, 0.00025), so the k → 0 limit is the static polar, for both models. The
/// modified model's static limit carries C(0) = A3/B3 = 1.0008 on CzL (Eq. 15 as
/// printed), a 0.0012 offset at stall that is included in its limit.
#[test]
fn slow_sweep_traces_static_polar_at_positive_and_negative_angles() {
    let n = 16_000;
    let mach = 0.3;
    for model in [ModelKind::Petot, ModelKind::Modified] {
        let ck = PAPER_EQ15;
        let static_gain = if model == ModelKind::Petot { 1.0 } else { ck.a3 / ck.b3 };
        let mut deviations = Vec::new();
        for k in [0.001, 0.0005, 0.00025] {
            let mut deviation = [0.0f64; 3];
            let (mut max_cd, mut min_cm, mut max_cm, mut min_cl) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for (theta_deg, cl, cm, cd) in sweep(model, k, n) {
                let (cz, cm_static, cd_static) = paper_static_polar(theta_deg, mach);
                let cz_limit = cz + (static_gain - 1.0) * paper_p0(mach) * theta_deg;
                for (i, e) in [cl - cz_limit, cm - cm_static, cd - cd_static].into_iter().enumerate() {
                    deviation[i] = deviation[i].max(e.abs());
                }
                max_cd = max_cd.max(cd);
                min_cm = min_cm.min(cm);
                max_cm = max_cm.max(cm);
                min_cl = min_cl.min(cl);
            }
            // Deep into stall at both signs (Cd ≈ 0.30, |Cm| ≈ 0.1 at 22 deg).
            assert!(
                max_cd > 0.25 && min_cm < -0.08 && max_cm > 0.08 && min_cl < -1.3,
                "{model:?} k={k}: sweep not in stall: {max_cd} {min_cm} {max_cm} {min_cl}"
            );
            println!(
                "{model:?} k={k}: largest |loop − static polar|: CL {:.2e} CM {:.2e} CD {:.2e}",
                deviation[0], deviation[1], deviation[2]
            );
            deviations.push(deviation);
        }
        let first = deviations[0];
        assert!(
            first[0] < 0.04 && first[1] < 0.008 && first[2] < 0.015,
            "{model:?}: k = 0.001 loop off the polar by {first:?}"
        );
        for pair in deviations.windows(2) {
            for (i, (later, earlier)) in pair[1].iter().zip(&pair[0]).enumerate() {
                let ratio = later / earlier;
                assert!((0.4..0.6).contains(&ratio), "{model:?}: deviation {i} did not halve with k: ratio {ratio}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// 3. Attached-flow frequency response.

/// Complex amplitude ĉ of a sampled signal over exactly one period (N uniform samples),
/// such that signal ≈ mean + Re(ĉ e^{iωt}).
fn fourier_amplitude(samples: &[(f64, f64)], omega: f64) -> Complex<f64> {
    let n = samples.len() as f64;
    samples.iter().map(|&(t, y)| Complex::new(0.0, -omega * t).exp() * y).sum::<Complex<f64>>() * (2.0 / n)
}

/// Steady-state complex amplitudes of CL and CM for a harmonic motion of frequency ω.
fn simulated_response(cfg: &AeroConfig, prescribed: &Prescribed, omega: f64) -> (Complex<f64>, Complex<f64>) {
    let period = 2.0 * PI / omega;
    let per_period = 400;
    let step = period / per_period as f64;
    // Start transients decay like exp(−0.0965 V t/b) (modified; Petot exp(−λVt/b)):
    // run ≥ 0.5 s, about 24 time constants at V = 99 m/s, before the recorded period.
    let periods = (0.5 / period).ceil() as usize + 1;
    let first_recorded = (periods - 1) * per_period;
    let mut cl = Vec::with_capacity(per_period);
    let mut cm = Vec::with_capacity(per_period);
    let mut i = 0;
    simulate(cfg, prescribed, step, periods * per_period - 1, |t, m, x| {
        if i >= first_recorded {
            let loads = cfg.loads(m, x);
            cl.push((t, loads.cl));
            cm.push((t, loads.cm));
        }
        i += 1;
    });
    (fourier_amplitude(&cl, omega), fourier_amplitude(&cm, omega))
}

/// Truth: the closed-form frequency response of the printed equations, by complex algebra.
/// Lift: Eq. 1/16 with Γ1 = C(ik)(∂CzL/∂θ W0 + σ W1), C the model's own approximation
/// (first order, Eq. 12, for Petot; second order, Eq. 15, for modified).
/// Moment: Eq. 4 with ΔC = 0: CM = CmL + [σ̃m b Ẇ0 + σ0m V W1 + sm b Ẇ1]/V².
/// For pitch θ = θ̂ e^{iωt} (deg): W0 = Vθ̂, Ẇ0 = iωVθ̂, W1 = iωbθ̂, Ẇ1 = −ω²bθ̂.
/// For plunge h = ĥ e^{iωt}: W0 = iωĥ, Ẇ0 = −ω²ĥ (deg·m/s: ×180/π).
#[test]
fn attached_flow_frequency_response_matches_closed_form() {
    let cases = [(AirfoilKind::Naca0012, 99.0), (AirfoilKind::Naca23010, 132.0)];
    for (airfoil, v) in cases {
        for model in [ModelKind::Petot, ModelKind::Modified] {
            let cfg = config(model, airfoil);
            let b = cfg.semichord_m;
            let mach = v / cfg.speed_of_sound_mps;
            let c = match airfoil {
                AirfoilKind::Naca0012 => paper_p0(mach),
                AirfoilKind::Naca23010 => 0.11831,
            AirfoilKind::Table => unreachable!("analytic airfoils only"),
            };
            let cm_slope = match airfoil {
                AirfoilKind::Naca0012 => 0.0,
                AirfoilKind::Naca23010 => 0.001666,
                AirfoilKind::Table => unreachable!("analytic airfoils only"),
            };
            let sigma = paper_sigma(mach);
            let r = PI / 180.0;
            let s = (PI + 5.0 * PI * ((1.0 - mach * mach).powf(0.285) - 1.0)) * r;
            let k_tilde = (PI / 2.0 + 1.96 * PI * ((1.0 - mach * mach).sqrt() - 1.0)) * r;
            let sigma_tilde_m = -PI / 4.0 * (1.0 + 1.4 * mach * mach) * r;
            let brace = -1.26 - 1.53 * (15.0 * (mach - 0.7)).atan();
            let s_m = -3.0 * PI / 16.0 * brace * r;
            let sigma0_m = (3.0 * PI / 16.0 * brace - PI / 2.0 * (1.0 + 1.4 * mach * mach)) * r;
            for k in [0.05, 0.1, 0.2, 0.5, 1.0] {
                let omega = k * v / b;
                let ik = Complex::new(0.0, k);
                let iw = Complex::new(0.0, omega);
                let ck = match model {
                    ModelKind::Petot => paper_ck_first_order(mach, k),
                    _ => paper_ck_second_order(&PAPER_EQ15, k),
                };
                // Pitch, θ̂ = 1 deg.
                let theta_hat_deg = 1.0;
                let pitch = Prescribed::pitching(0.0, theta_hat_deg, omega, v);
                let (cl_sim, cm_sim) = simulated_response(&cfg, &pitch, omega);
                let cl_exact = (ik * s - k * k * k_tilde + ck * (ik * sigma + c)) * theta_hat_deg;
                let cm_exact = (ik * (sigma_tilde_m + sigma0_m) - k * k * s_m + cm_slope) * theta_hat_deg;
                let tol = 1e-6;
                assert!(
                    (cl_sim - cl_exact).norm() < tol * cl_exact.norm(),
                    "{airfoil:?} {model:?} pitch k={k}: CL {cl_sim} vs {cl_exact}"
                );
                assert!(
                    (cm_sim - cm_exact).norm() < tol * cm_exact.norm(),
                    "{airfoil:?} {model:?} pitch k={k}: CM {cm_sim} vs {cm_exact}"
                );
                // Plunge with |α_eff| = 1 deg: ĥ ω / V = 1 deg.
                let h_hat = 1.0 * DEG * v / omega;
                let plunge = Prescribed {
                    pitch_rad: Harmonic::constant(0.0),
                    plunge_m: Harmonic { mean: 0.0, amplitude: h_hat, omega, phase: 0.0 },
                    velocity_mps: Harmonic::constant(v),
                };
                let (cl_sim, cm_sim) = simulated_response(&cfg, &plunge, omega);
                let w0 = iw * h_hat / DEG;
                let w0_dot = iw * iw * h_hat / DEG;
                let cl_exact = (w0_dot * (s * b)) / (v * v) + ck * w0 * c / v;
                let cm_exact = w0_dot * (sigma_tilde_m * b) / (v * v) + w0 * cm_slope / v;
                assert!(
                    (cl_sim - cl_exact).norm() < tol * cl_exact.norm(),
                    "{airfoil:?} {model:?} plunge k={k}: CL {cl_sim} vs {cl_exact}"
                );
                assert!(
                    (cm_sim - cm_exact).norm() < tol * cm_exact.norm(),
                    "{airfoil:?} {model:?} plunge k={k}: CM {cm_sim} vs {cm_exact}"
                );
            }
        }
    }
}

/// Truth: Theodorsen's quarter-chord moment (Eq. 23, C = 1) has −π/4 on V W1; the
/// printed σ0m = (3π/16){−1.26 − 1.53 arctan[15(M − 0.7)]} − (π/2)(1 + 1.4M²) per rad (the
/// moment coefficients below Eqs. 4–5, typed here) gives −0.983 /rad at M = 0 (documented
/// difference), while the printed apparent-mass coefficients s, k̃, σ̃m, sm do reduce to
/// Theodorsen's π, π/2, −π/4, −3π/16.
#[test]
fn printed_sigma0m_differs_from_theodorsen_pitch_damping() {
    let load = coefficients::LoadCoefficients::at_mach(0.0);
    let sigma0_m_per_rad = load.sigma0_m_per_deg / DEG;
    let brace = -1.26 - 1.53 * (15.0f64 * (0.0 - 0.7)).atan();
    let printed = 3.0 * PI / 16.0 * brace - PI / 2.0;
    assert!((sigma0_m_per_rad - printed).abs() < 1e-12, "σ0m(M=0) = {sigma0_m_per_rad} /rad, printed {printed}");
    assert!((printed - (-0.9829)).abs() < 1e-4, "{printed}");
    assert!((sigma0_m_per_rad + PI / 4.0).abs() > 0.15);
    // The apparent-mass coefficients do reduce to Theodorsen's at M = 0.
    assert!((load.s_per_deg / DEG - PI).abs() < 1e-12);
    assert!((load.k_tilde_per_deg / DEG - PI / 2.0).abs() < 1e-12);
    assert!((load.sigma_tilde_m_per_deg / DEG + PI / 4.0).abs() < 1e-12);
    assert!((load.s_m_per_deg / DEG + 3.0 * PI / 16.0).abs() < 0.01 * 3.0 * PI / 16.0);
}

// ---------------------------------------------------------------------------------------
// 4. Quasi-steady.

/// Truth: Eqs. 22–23 evaluated directly in dimensional form (½ρS̃ = ρ b span), radians.
#[test]
fn quasi_steady_loads_equal_eqs_22_23() {
    for airfoil in [AirfoilKind::Naca0012, AirfoilKind::Naca23010] {
        let cfg = AeroConfig {
            semichord_m: 0.25,
            span_m: 2.0,
            air_density_kgpm3: 1.1,
            ..config(ModelKind::QuasiSteady, airfoil)
        };
        let motions = [
            Motion {
                pitch_rad: 0.1,
                pitch_rate_radps: 0.5,
                pitch_acc_radps2: -3.0,
                plunge_m: 0.01,
                plunge_vel_mps: -1.5,
                plunge_acc_mps2: 20.0,
                velocity_mps: 80.0,
                velocity_rate_mps2: 150.0,
            },
            Motion {
                pitch_rad: -0.3,
                pitch_rate_radps: -2.0,
                pitch_acc_radps2: 40.0,
                plunge_m: -0.2,
                plunge_vel_mps: 3.0,
                plunge_acc_mps2: -5.0,
                velocity_mps: 20.0,
                velocity_rate_mps2: -10.0,
            },
        ];
        for m in motions {
            let (b, v) = (cfg.semichord_m, m.velocity_mps);
            let half_rho_s = 0.5 * cfg.air_density_kgpm3 * 2.0 * b * cfg.span_m;
            let w0 = m.plunge_vel_mps + v * m.pitch_rad;
            let w1 = b * m.pitch_rate_radps;
            let w0_dot = m.plunge_acc_mps2 + m.velocity_rate_mps2 * m.pitch_rad + v * m.pitch_rate_radps;
            let w1_dot = b * m.pitch_acc_radps2;
            let lift = half_rho_s * (PI * b * (w0_dot + 0.5 * w1_dot) + v * (2.0 * PI * w0 + 2.0 * PI * w1));
            let moment =
                half_rho_s * 2.0 * b * (-PI / 4.0 * b * w0_dot - PI / 4.0 * v * w1 - 3.0 * PI / 16.0 * b * w1_dot);
            let q_s = 0.5 * cfg.air_density_kgpm3 * v * v * 2.0 * b * cfg.span_m;
            let loads = cfg.loads(&m, &AeroState::zeros());
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
            assert!(close(loads.lift_n, lift), "lift {} vs {lift}", loads.lift_n);
            assert!(close(loads.moment_nm, moment), "moment {} vs {moment}", loads.moment_nm);
            assert!(close(loads.cl, lift / q_s) && close(loads.cm, moment / (q_s * 2.0 * b)));
            assert_eq!(loads.cd, 0.008);
            assert!(close(loads.drag_n, 0.008 * q_s));
            assert!(close(loads.alpha_eff_rad, m.pitch_rad + m.plunge_vel_mps / v));
            assert_eq!(cfg.derivatives(&m, &AeroState::zeros()), AeroState::zeros());
            assert_eq!(cfg.fastest_rate_per_s(&m, &AeroState::zeros()), 0.0);
        }
    }
}

// ---------------------------------------------------------------------------------------
// 5. Integrator stability in deep stall.

/// The stability case of issue 3: θ = 20 + 15 cos(ωt) deg, V = 160 m/s, b = 0.209 m,
/// ω = 22.82 rad/s, communication step 0.00314 s.
fn deep_stall_case(model: ModelKind) -> (AeroConfig, Prescribed) {
    // ω = 22.82 rad/s is k = ωb/V = 0.0298.
    let cfg = AeroConfig { semichord_m: 0.209, ..config(model, AirfoilKind::Naca0012) };
    (cfg, Prescribed::pitching(20.0, 15.0, 22.82, 160.0))
}

/// How a host-side driver substeps one communication step.
#[derive(Clone, Copy, PartialEq)]
enum Substeps {
    /// One plain RK4 step per communication step.
    Plain,
    /// Equal substeps no longer than `max_step` nor RK4_STABLE_RADIUS / (fastest rate at
    /// either end of the segment), and a segment boundary where |α_eff| crosses θd
    /// (`stall_crossing_fraction`), as `docs/models.md` recommends.
    EigenvalueBounded { split_at_stall: bool },
}

/// RK4 through `duration` in communication steps of `comm_step`; CL after each.
fn drive(
    cfg: &AeroConfig,
    p: &Prescribed,
    comm_step: f64,
    max_step: f64,
    substeps: Substeps,
    duration: f64,
) -> Vec<f64> {
    let mut x = AeroState::zeros();
    let mut f = |t: f64, y: &AeroState| cfg.derivatives(&p.motion(t), y);
    let n = (duration / comm_step).round() as usize;
    let mut cl = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 * comm_step;
        let t_end = t + comm_step;
        let crossing = match substeps {
            Substeps::EigenvalueBounded { split_at_stall: true } => {
                cfg.stall_crossing_fraction(&p.motion(t), &p.motion(t_end))
            }
            _ => None,
        };
        let t_split = crossing.map_or(t_end, |fraction| t + fraction * comm_step);
        for (a, b) in [(t, t_split), (t_split, t_end)] {
            if b <= a {
                continue;
            }
            let count = match substeps {
                Substeps::Plain => 1,
                Substeps::EigenvalueBounded { .. } => {
                    let rate = cfg.fastest_rate_per_s(&p.motion(a), &x).max(cfg.fastest_rate_per_s(&p.motion(b), &x));
                    ((b - a) / max_step.min(RK4_STABLE_RADIUS / rate)).ceil() as usize
                }
            };
            let h = (b - a) / count as f64;
            for j in 0..count {
                x = rk4_step(&mut f, a + j as f64 * h, &x, h);
            }
        }
        cl.push(cfg.loads(&p.motion(t_end), &x).cl);
    }
    cl
}

fn largest_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Truth: RK4's stability region (|λh| ≲ 2.8), the bounded physics of the damped stall
/// equations, and a 50×-finer reference solution. Plain RK4 at 0.00314 s diverges;
/// eigenvalue-bounded substeps stay bounded (|CL| ≤ 2 after the start transient) and
/// converge when `max_step` is halved (change < 1e-3), once a substep ends where the
/// angle crosses the stall kink.
#[test]
fn deep_stall_needs_eigenvalue_bounded_substeps() {
    let dt = 0.00314;
    let bounded = Substeps::EigenvalueBounded { split_at_stall: true };
    for model in [ModelKind::Modified, ModelKind::Petot] {
        let (cfg, p) = deep_stall_case(model);
        // The eigenvalue at the top of the cycle is outside RK4's stability region.
        let top = p.motion(0.0);
        let rate_dt = cfg.fastest_rate_per_s(&top, &AeroState::zeros()) * dt;
        assert!(rate_dt > 3.0 && rate_dt < 5.0, "{model:?}: |λ|Δt = {rate_dt}");
        let plain = drive(&cfg, &p, dt, dt, Substeps::Plain, 1.0);
        let blew_up = plain.iter().any(|c| !c.is_finite() || c.abs() > 1e6);
        assert!(blew_up, "{model:?}: plain RK4 at 0.00314 s was expected to diverge");
        let cl = drive(&cfg, &p, dt, dt, bounded, 2.0);
        // All states start at zero (docs/contract.md, Conventions) while the airfoil starts at 35 deg: the fast
        // stall state Γ2 → −VΔCz (ΔCz ≈ 2.9) within ~2 ms while Γ1 needs ~1/(0.0965 V/b)
        // = 13 ms to build up, so CL dips to ≈ −3 in the first steps. That start transient
        // is the model's (it converges with the step, below); after it |CL| ≤ 2.
        let start_steps = (0.05 / dt) as usize;
        let start_peak = cl[..start_steps].iter().fold(0.0f64, |a, c| a.max(c.abs()));
        assert!(start_peak < 4.0, "{model:?}: start transient reached |CL| = {start_peak}");
        let peak = cl[start_steps..].iter().fold(0.0f64, |a, c| a.max(c.abs()));
        assert!(peak <= 2.0, "{model:?}: |CL| reached {peak}");
        let halved = drive(&cfg, &p, dt, dt / 2.0, bounded, 2.0);
        let change = largest_difference(&cl, &halved);
        assert!(change < 1e-3, "{model:?}: CL changed by {change} when max_step was halved");
        let reference = drive(&cfg, &p, dt, dt / 50.0, bounded, 2.0);
        let error = largest_difference(&cl[start_steps..], &reference[start_steps..]);
        assert!(error < 1e-3, "{model:?}: CL off the fine reference by {error}");
        // Without the split at the stall kink RK4 is second order there.
        let unsplit = Substeps::EigenvalueBounded { split_at_stall: false };
        let unsplit_change =
            largest_difference(&drive(&cfg, &p, dt, dt, unsplit, 2.0), &drive(&cfg, &p, dt, dt / 2.0, unsplit, 2.0));
        println!(
            "{model:?}: |λ|Δt = {rate_dt:.2}; start |CL| {start_peak:.3}, then max |CL| {peak:.3}; \
             change on halving {change:.2e} (unsplit {unsplit_change:.2e}); error vs reference {error:.2e}"
        );
    }
}

/// Truth: linear interpolation of |α_eff| − θd(M) between the two motions, by hand.
#[test]
fn stall_crossing_fraction_locates_the_kink() {
    let cfg = config(ModelKind::Modified, AirfoilKind::Naca0012); // M = 0.3: θd = 13.65 deg
    let at = |deg: f64| Motion { pitch_rad: deg * DEG, velocity_mps: 99.0, ..Motion::default() };
    let f = cfg.stall_crossing_fraction(&at(13.0), &at(14.0)).unwrap();
    assert!((f - 0.65).abs() < 1e-12, "{f}");
    let f = cfg.stall_crossing_fraction(&at(-14.65), &at(-12.65)).unwrap();
    assert!((f - 0.5).abs() < 1e-12, "{f}");
    assert_eq!(cfg.stall_crossing_fraction(&at(14.0), &at(20.0)), None);
    assert_eq!(cfg.stall_crossing_fraction(&at(5.0), &at(-5.0)), None);
    let linear = config(ModelKind::Modified, AirfoilKind::Naca23010);
    assert_eq!(linear.stall_crossing_fraction(&at(5.0), &at(15.0)), None);
}

/// Truth: the eigenvalues of the numerical Jacobian of `derivatives` (the state equations
/// are affine in x, so columns f(eᵢ) − f(0) are exact), by nalgebra's Schur decomposition.
#[test]
fn fastest_rate_bounds_the_jacobian_eigenvalues() {
    let motions = [
        Prescribed::pitching(20.0, 15.0, 22.82, 160.0).motion(0.0), // deep stall, θ = 35 deg
        Prescribed::pitching(20.0, 15.0, 22.82, 160.0).motion(0.05),
        Prescribed::pitching(5.0, 0.0, 0.0, 99.0).motion(0.0), // attached
        Prescribed {
            pitch_rad: Harmonic { mean: -0.3, amplitude: 0.0, omega: 0.0, phase: 0.0 },
            plunge_m: Harmonic::constant(0.0),
            velocity_mps: Harmonic { mean: 60.0, amplitude: 0.0, omega: 0.0, phase: 0.0 },
        }
        .motion(0.0), // negative stall
    ];
    for model in [ModelKind::Petot, ModelKind::Modified] {
        for airfoil in [AirfoilKind::Naca0012, AirfoilKind::Naca23010] {
            let cfg = config(model, airfoil);
            for m in motions {
                let zero = AeroState::zeros();
                let f0 = cfg.derivatives(&m, &zero);
                let mut jacobian = SMatrix::<f64, N_STATES, N_STATES>::zeros();
                for j in 0..N_STATES {
                    let mut e = AeroState::zeros();
                    e[j] = 1.0;
                    jacobian.set_column(j, &(cfg.derivatives(&m, &e) - f0));
                }
                let largest = jacobian.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
                let claimed = cfg.fastest_rate_per_s(&m, &zero);
                assert!(
                    (claimed - largest).abs() <= 1e-6 * largest,
                    "{model:?} {airfoil:?}: fastest_rate {claimed} vs eigenvalue {largest}"
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// 6. Static limit and validation.

/// Truth: at constant angle below stall every state settles and Eq. 1/16 reduces to
/// Γ1/V = C(0) ∂CzL/∂θ α: C(0) = 1 for Petot (λ/λ), A3/B3 = 1.0008 for the printed Eq. 15
/// coefficients. So CL = CzL(α) to 1e-3 for both, exactly A3/B3·CzL for modified.
/// CM = CmL, CD = CdL.
#[test]
fn static_lift_below_stall_is_linear_lift() {
    for airfoil in [AirfoilKind::Naca0012, AirfoilKind::Naca23010] {
        for model in [ModelKind::Petot, ModelKind::Modified] {
            for alpha_deg in [-7.0, 3.0, 9.0] {
                let cfg = config(model, airfoil);
                let v = 99.0;
                let p = Prescribed::pitching(alpha_deg, 0.0, 0.0, v);
                let m = p.motion(0.0);
                let x = simulate(&cfg, &p, 2e-3, 1500, |_, _, _| {});
                let loads = cfg.loads(&m, &x);
                let mach = v / cfg.speed_of_sound_mps;
                let (slope, cm_slope) = match airfoil {
                    AirfoilKind::Naca0012 => (paper_p0(mach), 0.0),
                    AirfoilKind::Naca23010 => (0.11831, 0.001666),
                    AirfoilKind::Table => unreachable!("analytic airfoils only"),
                };
                let czl = slope * alpha_deg;
                let ck = PAPER_EQ15;
                let gain = if model == ModelKind::Petot { 1.0 } else { ck.a3 / ck.b3 };
                assert!(
                    (loads.cl - czl).abs() < 1e-3 * czl.abs(),
                    "{airfoil:?} {model:?}: CL {} vs CzL {czl}",
                    loads.cl
                );
                assert!((loads.cl - gain * czl).abs() < 1e-9 * czl.abs(), "{airfoil:?} {model:?}: CL {}", loads.cl);
                assert!((loads.cm - cm_slope * alpha_deg).abs() < 1e-12);
                assert!((loads.cd - 0.008).abs() < 1e-12);
                assert!(!loads.stalled && !loads.outside_credible_range);
                assert!((loads.mach - 0.3).abs() < 1e-15);
                assert!(cfg.derivatives(&m, &x).norm() < 1e-6 * x.norm());
            }
        }
    }
}

#[test]
fn validate_rejects_bad_parameters_naming_the_variable() {
    assert_eq!(AeroConfig::default().validate(), Ok(()));
    let bad = |cfg: AeroConfig, needles: &[&str]| {
        let message = cfg.validate().expect_err("expected rejection").0;
        for needle in needles {
            assert!(message.contains(needle), "message {message:?} lacks {needle:?}");
        }
    };
    let d = AeroConfig::default();
    bad(AeroConfig { semichord_m: f64::NAN, ..d.clone() }, &["semichord", "NaN"]);
    bad(AeroConfig { semichord_m: 0.0, ..d.clone() }, &["semichord = 0 m", "> 0"]);
    bad(AeroConfig { span_m: -1.0, ..d.clone() }, &["span = -1 m"]);
    bad(AeroConfig { air_density_kgpm3: f64::INFINITY, ..d.clone() }, &["air_density", "inf"]);
    bad(AeroConfig { speed_of_sound_mps: -330.0, ..d.clone() }, &["speed_of_sound = -330"]);
    bad(AeroConfig { mach_number: 1.0, ..d.clone() }, &["mach_number = 1"]);
    bad(AeroConfig { mach_number: -0.1, ..d.clone() }, &["mach_number = -0.1"]);
    bad(AeroConfig { onera: OneraCoefficients { lift_a0: f64::NAN, ..d.onera }, ..d.clone() }, &["lift_a0", "NaN"]);
    bad(AeroConfig { onera: OneraCoefficients { moment_r0: -0.2, ..d.onera }, ..d.clone() }, &["moment_r0 = -0.2"]);
    bad(AeroConfig { onera: OneraCoefficients { drag_e1: f64::NAN, ..d.onera }, ..d.clone() }, &["drag_e1"]);
    bad(AeroConfig { lift_deficiency: LiftDeficiency { b3: 0.0, ..d.lift_deficiency }, ..d.clone() }, &["ck_B3 = 0"]);
    bad(AeroConfig { lift_deficiency: LiftDeficiency { a1: f64::NAN, ..d.lift_deficiency }, ..d.clone() }, &["ck_A1"]);
}

#[test]
fn check_motion_rejects_bad_inputs_naming_the_variable() {
    let cfg = AeroConfig::default();
    let good = Motion { velocity_mps: 99.0, ..Motion::default() };
    assert_eq!(cfg.check_motion(&good), Ok(()));
    let message = |m: Motion| cfg.check_motion(&m).expect_err("expected rejection").0;
    assert!(message(Motion { pitch_rad: f64::NAN, ..good }).starts_with("pitch = NaN rad"));
    assert!(message(Motion { plunge_vel_mps: f64::INFINITY, ..good }).starts_with("plunge_velocity = inf m/s"));
    assert!(message(Motion { velocity_rate_mps2: f64::NAN, ..good }).starts_with("velocity_rate = NaN"));
    assert_eq!(
        message(Motion { velocity_mps: -3.0, ..good }),
        "velocity = -3 m/s: the oncoming flow speed must be > 0"
    );
    assert!(message(Motion { velocity_mps: 0.0, ..good }).starts_with("velocity = 0 m/s"));
    let supersonic = message(Motion { velocity_mps: 340.0, ..good });
    assert!(supersonic.starts_with("velocity = 340 m/s") && supersonic.contains("< 1"), "{supersonic}");
    // A fixed Mach number is what is in use when mach_from_velocity is false.
    let fixed = AeroConfig { mach_from_velocity: false, mach_number: 0.5, ..cfg.clone() };
    assert_eq!(fixed.check_motion(&Motion { velocity_mps: 340.0, ..good }), Ok(()));
    assert_eq!(fixed.mach(&good), 0.5);
    assert!((cfg.mach(&good) - 0.3).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------
// Further checks of the choices.

/// Truth: mirror symmetry of a symmetric airfoil. The mirrored motion (θ, h → −θ, −h)
/// through stall, with plunge and pulsating flow, gives −CL, −CM and the same CD.
#[test]
fn naca0012_loads_are_mirror_symmetric_through_stall() {
    for model in [ModelKind::Petot, ModelKind::Modified] {
        let cfg = config(model, AirfoilKind::Naca0012);
        let p = Prescribed {
            pitch_rad: Harmonic { mean: 12.0 * DEG, amplitude: 8.0 * DEG, omega: 25.0, phase: 0.0 },
            plunge_m: Harmonic { mean: 0.0, amplitude: 0.1, omega: 25.0, phase: -PI / 2.0 },
            velocity_mps: Harmonic { mean: 100.0, amplitude: 39.6, omega: 25.0, phase: 0.0 },
        };
        let neg = |h: Harmonic| Harmonic { mean: -h.mean, amplitude: -h.amplitude, ..h };
        let mirrored = Prescribed { pitch_rad: neg(p.pitch_rad), plunge_m: neg(p.plunge_m), ..p };
        let mut loads = Vec::new();
        let mut stalled = false;
        simulate(&cfg, &p, 2e-4, 2500, |_, m, x| {
            let l = cfg.loads(m, x);
            stalled |= l.stalled;
            loads.push(l);
        });
        assert!(stalled);
        let mut i = 0;
        simulate(&cfg, &mirrored, 2e-4, 2500, |_, m, x| {
            let l = cfg.loads(m, x);
            let o = loads[i];
            assert!((l.cl + o.cl).abs() < 1e-12 * (1.0 + o.cl.abs()), "CL {} vs {}", l.cl, o.cl);
            assert!((l.cm + o.cm).abs() < 1e-12 * (1.0 + o.cm.abs()), "CM {} vs {}", l.cm, o.cm);
            assert!((l.cd - o.cd).abs() < 1e-12 * (1.0 + o.cd.abs()), "CD {} vs {}", l.cd, o.cd);
            assert_eq!(l.stalled, o.stalled);
            i += 1;
        });
    }
}

/// Truth: Appendix I by hand at M = 0.3 — θd = 13.65 deg; Cd = 0.30 at θmax = 25 deg and
/// held beyond; Cz continuous at θd; the stall moment nose-down (Cm < 0) at positive angle.
#[test]
fn naca0012_static_data_landmarks() {
    let a = airfoil::StaticAirfoil::at_mach(AirfoilKind::Naca0012, 0.3);
    assert!((a.stall_angle_deg - 13.65).abs() < 1e-12);
    let polar = |deg: f64| {
        let (l, d) = (a.linear(deg), a.stall_deltas(deg));
        (l.lift - d.lift, l.moment - d.moment, l.drag - d.drag)
    };
    assert!((polar(25.0).2 - 0.30).abs() < 1e-12);
    assert!((polar(40.0).2 - 0.30).abs() < 1e-12 && (polar(-40.0).2 - 0.30).abs() < 1e-12);
    assert!((polar(24.999).2 - 0.30).abs() < 1e-6);
    assert!((polar(13.65 + 1e-9).0 - polar(13.65 - 1e-9).0).abs() < 1e-7);
    assert!(polar(20.0).1 < -0.05 && polar(-20.0).1 > 0.05);
    assert!(a.is_stalled(13.65) && a.is_stalled(-13.65) && !a.is_stalled(13.6));
    let b = airfoil::StaticAirfoil::at_mach(AirfoilKind::Naca23010, 0.4);
    assert!(!b.outside_credible_range(10.0) && b.outside_credible_range(-10.5));
    assert_eq!(b.stall_deltas(30.0), airfoil::StallDeltas::default());
    // The analytic Mach derivatives used by the Eq. 17 realization, against central differences.
    for m in [0.1, 0.3, 0.6] {
        let e = 1e-6;
        let fd = |f: &dyn Fn(f64) -> f64| (f(m + e) - f(m - e)) / (2.0 * e);
        let slope = |m| airfoil::StaticAirfoil::at_mach(AirfoilKind::Naca0012, m).lift_slope_per_deg;
        let sigma = |m| coefficients::StateCoefficients::at_mach(m).sigma_per_deg;
        let analytic_slope = airfoil::StaticAirfoil::at_mach(AirfoilKind::Naca0012, m).lift_slope_per_deg_dmach;
        let analytic_sigma = coefficients::StateCoefficients::at_mach(m).sigma_per_deg_dmach;
        assert!((fd(&slope) - analytic_slope).abs() < 1e-7, "dp0/dM at {m}");
        assert!((fd(&sigma) - analytic_sigma).abs() < 1e-7, "dσ/dM at {m}");
    }
}

/// Truth: robustness contract — finite input never panics and gives finite output over
/// a wide range of angles, rates and Mach numbers, for every model and airfoil.
#[test]
fn finite_inputs_give_finite_outputs() {
    for model in [ModelKind::QuasiSteady, ModelKind::Petot, ModelKind::Modified] {
        for airfoil in [AirfoilKind::Naca0012, AirfoilKind::Naca23010] {
            let cfg = config(model, airfoil);
            for pitch in [-3.0, -0.5, 0.0, 0.26, 0.44, 1.5, 3.0] {
                for v in [1e-3, 1.0, 99.0, 329.9] {
                    let m = Motion {
                        pitch_rad: pitch,
                        pitch_rate_radps: 5.0,
                        pitch_acc_radps2: -100.0,
                        plunge_vel_mps: 0.3 * v,
                        plunge_acc_mps2: 50.0,
                        velocity_mps: v,
                        velocity_rate_mps2: 30.0,
                        ..Motion::default()
                    };
                    let x = AeroState::from_element(0.5 * v);
                    let dx = cfg.derivatives(&m, &x);
                    let l = cfg.loads(&m, &x);
                    let rate = cfg.fastest_rate_per_s(&m, &x);
                    assert!(dx.iter().all(|d| d.is_finite()), "{model:?} {airfoil:?} θ={pitch} V={v}: {dx}");
                    assert!([l.cl, l.cm, l.cd, l.lift_n, l.moment_nm, l.drag_n, l.lift_circulatory_rate]
                        .iter()
                        .all(|c| c.is_finite()));
                    assert!(rate.is_finite() && rate >= 0.0);
                }
            }
        }
    }
}
