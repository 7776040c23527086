//! The exact derivatives against truths computed independently: central differences of
//! the `f64` code with Richardson extrapolation, Appendix I's lift slope as the steady
//! gain, and Eqs. 22–23 differentiated by hand.

use super::*;
use crate::aero::polar::Polar;
use crate::aero::{AirfoilKind, ModelKind};
use crate::ode::rk4_step;
use std::f64::consts::PI;
use std::sync::Arc;

const DEG: f64 = PI / 180.0;

/// Relative step of the central differences.
const STEP: f64 = 1e-4;

fn table_polar() -> Arc<Polar> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription/DynamicStall/resources/naca0012_M0.3.csv");
    Arc::new(Polar::read(std::path::Path::new(path)).expect("the shipped polar reads"))
}

fn config(model: ModelKind, airfoil: AirfoilKind, mach_from_velocity: bool) -> AeroConfig {
    AeroConfig {
        model,
        airfoil,
        mach_from_velocity,
        mach_number: 0.3,
        polar: (airfoil == AirfoilKind::Table).then(table_polar),
        ..AeroConfig::default()
    }
}

/// A motion with every input non-zero and α_eff = `alpha_deg`: V = 99 m/s (M = 0.3 at
/// a = 330 m/s), ḣ = 0.4 m/s, V̇ = 2.5 m/s² (so that Ṁ ≠ 0 when M = V/a).
fn motion(alpha_deg: f64) -> Motion {
    let (v, hdot) = (99.0, 0.4);
    Motion {
        pitch_rad: alpha_deg * DEG - hdot / v,
        pitch_rate_radps: 0.5,
        pitch_acc_radps2: -3.0,
        plunge_m: 0.01,
        plunge_vel_mps: hdot,
        plunge_acc_mps2: 2.0,
        velocity_mps: v,
        velocity_rate_mps2: 2.5,
    }
}

/// The states after 0.05 s at motion `m` from rest: a transient state, stall states
/// grown where the flow is stalled.
fn settled_state(cfg: &AeroConfig, m: &Motion) -> AeroState {
    let mut f = |_t: f64, x: &AeroState| cfg.derivatives(m, x);
    let mut x = AeroState::zeros();
    for i in 0..500 {
        x = rk4_step(&mut f, i as f64 * 1e-4, &x, 1e-4);
    }
    x
}

/// (ẋ, y) of the `f64` code as one vector, at variables v = (x, u).
fn f64_values(cfg: &AeroConfig, v: &[f64; 16]) -> [f64; 16] {
    let x = AeroState::from_fn(|i, _| v[i]);
    let m = Motion::from_array(std::array::from_fn(|i| v[8 + i]));
    let xdot = cfg.derivatives(&m, &x);
    let y = cfg.loads(&m, &x).outputs();
    std::array::from_fn(|i| if i < 8 { xdot[i] } else { y[i - 8] })
}

/// Worst errors of one comparison.
#[derive(Default, Debug, Clone)]
struct Worst {
    /// Largest |exact − reference| / |reference| over the entries compared relatively.
    relative: f64,
    where_relative: String,
    relative_entries: usize,
    /// Largest |exact − reference| / (row scale / max(1, |v|)) over the entries ~0.
    absolute: f64,
    absolute_entries: usize,
}

impl Worst {
    fn merge(&mut self, o: Worst) {
        if o.relative > self.relative {
            self.relative = o.relative;
            self.where_relative = o.where_relative;
        }
        self.absolute = self.absolute.max(o.absolute);
        self.relative_entries += o.relative_entries;
        self.absolute_entries += o.absolute_entries;
    }
}

/// Every entry of the four Jacobians against central differences of the `f64` code:
/// D(h) = [f(v + h) − f(v − h)]/2h at h = `STEP`·max(1, |v|) and h/2, Richardson
/// R = [4 D(h/2) − D(h)]/3 (truncation O(h⁴)). `STEP` = 1e-4 rather than 1e-5 or 1e-6:
/// in rows where large terms cancel (the stall forcing with a table polar, whose ΔCz is
/// linear − table) rounding, not truncation, dominates the differences' error; with 1e-5
/// the worst entry differs by 5e-7, with 1e-4 by 1.3e-7, and the sign of the difference
/// changes — noise of the reference, not an error of the derivative.
/// Row scale S = max(|f|, max over v of |R| max(1, |v|)): what a change of each variable
/// by its own size does to that row. An entry with |R| max(1, |v|) ≥ 1e-4 S is compared
/// relatively, |exact − R| ≤ 1e-6 |R|; a smaller one is ~0 at the row's scale and compared
/// absolutely, |exact − R| max(1, |v|) ≤ 1e-9 S.
fn compare_with_differences(cfg: &AeroConfig, m: &Motion, x: &AeroState, label: &str) -> Worst {
    let j = cfg.jacobians(m, x).expect("valid point");
    let u = m.to_array();
    let v: [f64; 16] = std::array::from_fn(|i| if i < 8 { x[i] } else { u[i - 8] });
    let exact = |row: usize, col: usize| match (row < 8, col < 8) {
        (true, true) => j.dxdx[(row, col)],
        (true, false) => j.dxdu[(row, col - 8)],
        (false, true) => j.dydx[(row - 8, col)],
        (false, false) => j.dydu[(row - 8, col - 8)],
    };
    let f0 = f64_values(cfg, &v);
    let mut reference = [[0.0; 16]; 16];
    for col in 0..16 {
        let h = STEP * v[col].abs().max(1.0);
        let difference = |h: f64| {
            let (mut plus, mut minus) = (v, v);
            plus[col] += h;
            minus[col] -= h;
            let (fp, fm) = (f64_values(cfg, &plus), f64_values(cfg, &minus));
            std::array::from_fn::<f64, 16, _>(|row| (fp[row] - fm[row]) / (plus[col] - minus[col]))
        };
        let (d1, d2) = (difference(h), difference(0.5 * h));
        for row in 0..16 {
            reference[row][col] = (4.0 * d2[row] - d1[row]) / 3.0;
        }
    }
    let mut worst = Worst::default();
    for row in 0..16 {
        let scale = (0..16).map(|c| reference[row][c].abs() * v[c].abs().max(1.0)).fold(f0[row].abs(), f64::max);
        for col in 0..16 {
            let (e, r) = (exact(row, col), reference[row][col]);
            let size = v[col].abs().max(1.0);
            let err = (e - r).abs();
            let name = |k: usize, states: bool| if states { format!("x{k}") } else { INPUT_NAMES[k].to_string() };
            let row_name = if row < 8 { format!("dx{row}/dt") } else { OUTPUT_NAMES[row - 8].to_string() };
            let what = || format!("{label}: d({row_name})/d({}) exact {e:e}, differences {r:e}", name(col % 8, col < 8));
            if r.abs() * size >= 1e-4 * scale {
                if err / r.abs() > worst.relative {
                    worst.relative = err / r.abs();
                    worst.where_relative = what();
                }
                worst.relative_entries += 1;
                assert!(err <= 1e-6 * r.abs(), "{}", what());
            } else {
                let absolute = if scale > 0.0 { err * size / scale } else { err };
                worst.absolute = worst.absolute.max(absolute);
                worst.absolute_entries += 1;
                assert!(absolute <= 1e-9, "{} (row scale {scale:e})", what());
            }
        }
    }
    worst
}

/// Truth: central differences of the `f64` code, over every model × airfoil (NACA 0012,
/// NACA 23010, table) × attached (α_eff = 5.05°) and stalled (20.05°, states grown for
/// 0.05 s in stall) × fixed and velocity-dependent Mach number.
///
/// Margins from the kinks: θd(0.3) = 13.65° (8.6° below, 6.4° above), θmax = 25° (4.95°),
/// the table's rows every 0.1° (0.05°, i.e. ≥ 85 steps of the largest pitch step 5.7e-4°);
/// the steps move α_eff by at most 6e-4°.
#[test]
fn jacobians_equal_richardson_central_differences() {
    let mut all = Worst::default();
    for model in [ModelKind::Modified, ModelKind::Petot, ModelKind::QuasiSteady] {
        for airfoil in [AirfoilKind::Naca0012, AirfoilKind::Naca23010, AirfoilKind::Table] {
            for alpha_deg in [5.05, 20.05] {
                for mach_from_velocity in [false, true] {
                    let cfg = config(model, airfoil, mach_from_velocity);
                    let m = motion(alpha_deg);
                    let x = settled_state(&cfg, &m);
                    if model != ModelKind::QuasiSteady && alpha_deg > 15.0 && airfoil != AirfoilKind::Naca23010 {
                        assert!(x[crate::aero::state::LIFT_STALL].abs() > 1e-3, "stall states grown: {x:?}");
                    }
                    let label = format!("{model:?} {airfoil:?} alpha {alpha_deg} mach_from_velocity {mach_from_velocity}");
                    let w = compare_with_differences(&cfg, &m, &x, &label);
                    eprintln!(
                        "{label}: worst relative error {:.2e} over {} entries, worst scaled absolute error {:.2e} over {} ~0 entries",
                        w.relative, w.relative_entries, w.absolute, w.absolute_entries
                    );
                    all.merge(w);
                }
            }
        }
    }
    eprintln!(
        "all points: worst relative error {:.2e} over {} entries, worst scaled absolute error {:.2e} over {} ~0 entries",
        all.relative, all.relative_entries, all.absolute, all.absolute_entries
    );
    eprintln!("worst relative error at {}", all.where_relative);
    assert!(all.relative <= 1e-6);
}

/// Truth: the f64 code. The dual pass's real parts are its values (to rounding: num-dual
/// divides as a·(1/b)), and the quantities branches are chosen on are the same bits.
#[test]
fn dual_values_are_the_f64_values() {
    for model in [ModelKind::Modified, ModelKind::Petot, ModelKind::QuasiSteady] {
        for airfoil in [AirfoilKind::Naca0012, AirfoilKind::Table] {
            for mach_from_velocity in [false, true] {
                let cfg = config(model, airfoil, mach_from_velocity);
                let m = motion(18.3);
                let x = settled_state(&cfg, &m);
                let (xdot, y) = cfg.evaluate_dual(&m, &x, &m, &x);
                let (xdot64, y64) = (cfg.derivatives(&m, &x), cfg.loads(&m, &x).outputs());
                for i in 0..8 {
                    assert!((xdot[i].re - xdot64[i]).abs() <= 1e-13 * xdot64.amax(), "{model:?} x{i}");
                    assert!((y[i].re - y64[i]).abs() <= 1e-14 * y64[i].abs(), "{model:?} {}", OUTPUT_NAMES[i]);
                }
                assert_eq!(y[7].re.to_bits(), y64[7].to_bits(), "mach");
                if model != ModelKind::QuasiSteady {
                    assert_eq!(y[6].re.to_bits(), y64[6].to_bits(), "alpha_eff");
                }
            }
        }
    }
}

/// Truth: linearity. One directional pass equals the Jacobians applied to the direction.
#[test]
fn directional_is_the_jacobians_times_the_direction() {
    let cfg = config(ModelKind::Modified, AirfoilKind::Naca0012, true);
    let m = motion(19.0);
    let x = settled_state(&cfg, &m);
    let j = cfg.jacobians(&m, &x).unwrap();
    let dm = Motion::from_array([0.3, -1.0, 2.0, 0.5, 0.7, -0.2, 1.5, 0.9]);
    let dx = AeroState::from_fn(|i, _| 0.1 * i as f64 - 0.3);
    let du = nalgebra::SVector::<f64, 8>::from(dm.to_array());
    let (dxdot, dy) = cfg.directional(&m, &x, &dm, &dx);
    let (want_x, want_y) = (j.dxdx * dx + j.dxdu * du, j.dydx * dx + j.dydu * du);
    for i in 0..8 {
        assert!((dxdot[i] - want_x[i]).abs() <= 1e-12 * want_x.amax());
        assert!((dy[i] - want_y[i]).abs() <= 1e-12 * want_y[i].abs().max(1e-12));
    }
    assert!(cfg.jacobians(&Motion { velocity_mps: 0.0, ..m }, &x).is_err(), "checked like the values");
}

/// Appendix I (Eq. A1), re-typed: p0 = 0.10 (1 − M⁸)/√(1 − M²) per degree.
fn appendix_i_lift_slope_per_deg(mach: f64) -> f64 {
    0.10 * (1.0 - mach.powi(8)) / (1.0 - mach * mach).sqrt()
}

/// Truth: Appendix I. In attached flow at small α the steady-state lift slope —
/// dCL/dθ of the equilibrium, D − C A⁻¹ B from the Jacobians (x* = −A⁻¹ B θ) — is
/// ∂Cz/∂θ = p0(M) (Eq. A1) for Petot's model, whose Γ1 tends to u = ∂CzL/∂θ W0 + σ W1,
/// and C(0) p0(M) for the modified model, C(0) = A3/B3 = 1.000797 its second-order
/// C(k) of Eq. 15 at k = 0.
#[test]
fn steady_lift_slope_is_appendix_i() {
    for (model, gain_at_zero) in [(ModelKind::Petot, 1.0), (ModelKind::Modified, {
        let ck = crate::aero::tests::PAPER_EQ15;
        ck.a3 / ck.b3
    })] {
        for mach in [0.2, 0.3, 0.5] {
            let cfg = AeroConfig { mach_from_velocity: false, mach_number: mach, ..config(model, AirfoilKind::Naca0012, false) };
            let m = Motion { pitch_rad: 2.0 * DEG, velocity_mps: 120.0, ..Motion::default() };
            let j = cfg.jacobians(&m, &AeroState::zeros()).unwrap();
            let mut a = j.dxdx;
            if model == ModelKind::Petot {
                a[(1, 1)] = -1.0; // the unused auxiliary state: x1 = 0 at equilibrium
            }
            let x_per_pitch = -a.try_inverse().unwrap() * j.dxdu.column(0);
            let slope_per_rad = j.dydu[(0, 0)] + (j.dydx.row(0) * x_per_pitch)[0];
            let truth = gain_at_zero * appendix_i_lift_slope_per_deg(mach) * 180.0 / PI;
            assert!((slope_per_rad - truth).abs() <= 1e-10 * truth, "{model:?} M {mach}: {slope_per_rad} vs {truth}");
        }
    }
}

/// Truth: Eqs. 22–23 differentiated by hand. With W0 = Vθ + ḣ, W1 = bθ̇, Ẇ0 = ḧ + V̇θ + Vθ̇,
/// Ẇ1 = bθ̈ in CL = [πb(Ẇ0 + ½Ẇ1) + 2πV(W0 + W1)]/V², CM = [−(π/4)bẆ0 − (π/4)VW1 − (3π/16)bẆ1]/V²:
///   ∂CL/∂θ̇ = (πbV + 2πVb)/V² = 3πb/V,   ∂CM/∂θ̇ = −(π/4)(bV + Vb)/V² = −πb/(2V),
///   ∂CL/∂θ = 2π + πbV̇/V²,   ∂CL/∂θ̈ = πb²/(2V²),   ∂CL/∂ḣ = 2π/V,   ∂lift/∂θ̇ = ½ρV²·2b·span·3πb/V.
#[test]
fn quasi_steady_derivatives_are_eqs_22_23_by_hand() {
    for mach_from_velocity in [false, true] {
        let cfg = config(ModelKind::QuasiSteady, AirfoilKind::Naca0012, mach_from_velocity);
        let m = motion(4.0);
        let (b, v, vdot) = (cfg.semichord_m, m.velocity_mps, m.velocity_rate_mps2);
        let j = cfg.jacobians(&m, &AeroState::zeros()).unwrap();
        let close = |got: f64, want: f64, what: &str| assert!((got - want).abs() <= 1e-13 * want.abs(), "{what}: {got} vs {want}");
        close(j.dydu[(0, 1)], 3.0 * PI * b / v, "dCL/dpitch_rate");
        close(j.dydu[(1, 1)], -PI * b / (2.0 * v), "dCM/dpitch_rate");
        close(j.dydu[(0, 0)], 2.0 * PI + PI * b * vdot / (v * v), "dCL/dpitch");
        close(j.dydu[(0, 2)], PI * b * b / (2.0 * v * v), "dCL/dpitch_acceleration");
        close(j.dydu[(0, 4)], 2.0 * PI / v, "dCL/dplunge_velocity");
        let qs = 0.5 * cfg.air_density_kgpm3 * v * v * 2.0 * b * cfg.span_m;
        close(j.dydu[(3, 1)], qs * 3.0 * PI * b / v, "dlift/dpitch_rate");
        assert!(j.dxdx.iter().all(|&d| d == 0.0), "no states");
        assert!(j.dydx.iter().all(|&d| d == 0.0));
        let dmach_dv = if mach_from_velocity { 1.0 / cfg.speed_of_sound_mps } else { 0.0 };
        close(j.dydu[(7, 6)] + 1.0, dmach_dv + 1.0, "dmach/dvelocity");
    }
}

/// Truth: one-sided differences of the table interpolant. At a row (a knot) the dual
/// derivative is the row's slope, which both one-sided differences approach (PCHIP is C¹);
/// at the first row it is 0, the clamped side.
#[test]
fn table_derivative_at_a_row_and_at_the_end() {
    let polar = table_polar();
    let cl = |a: f64| polar.coefficients(a).0;
    for knot in [5.0, 13.65, 20.0] {
        let d = polar.coefficients(Dual::new(knot, 1.0)).0;
        assert_eq!(d.re, cl(knot));
        // One-sided differences, Richardson-extrapolated: 2 D(h/2) − D(h), error O(h²).
        let one_sided = |side: f64| {
            let d = |h: f64| (cl(knot + side * h) - cl(knot)) / (side * h);
            2.0 * d(0.5e-4) - d(1e-4)
        };
        for (side, name) in [(1.0, "right"), (-1.0, "left")] {
            let want = one_sided(side);
            assert!((d.eps - want).abs() <= 1e-6 * (1.0 + d.eps.abs()), "{knot}: {} vs {name} {want}", d.eps);
        }
    }
    let first = polar.alpha_deg[0];
    assert_eq!(polar.coefficients(Dual::new(first, 1.0)).0.eps, 0.0);
}
