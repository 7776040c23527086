//! Low speed and reverse flow (issue 14) on the safe model: ramps through V = 0, sign
//! flips within a step, the bounds of docs/low-speed.md, the regime output and its
//! warning, `reverse_flow` = error, FMU states across regimes, the ±180 deg table.

use super::*;
use crate::aero::low_speed::LowSpeed;
use crate::model::NoLog;
use crate::state_codec::{Reader, Writer};
use super::tests::Collect;

fn initialized(set: impl FnOnce(&mut DynamicStall)) -> DynamicStall {
    let mut m = DynamicStall::new();
    m.set_integer(idx::RATES, idx::RATES_INPUTS);
    set(&mut m);
    m.enter_initialization(0.0, &Environment::default(), &mut NoLog).unwrap();
    m.exit_initialization(&mut NoLog).unwrap();
    m
}

/// The steady coefficients' largest |CL|, |CM|, |CD| over the whole circle for a config
/// (the data: a table's rows and its monotone interpolant, or the analytic continuation).
fn data_bounds(cfg: &AeroConfig, mach: f64) -> (f64, f64, f64) {
    let ls = LowSpeed { min_velocity_mps: 1.0 };
    let mut b = (0.0_f64, 0.0_f64, 0.0_f64);
    for k in 0..=7200 {
        let a = -std::f64::consts::PI + k as f64 * 2.0 * std::f64::consts::PI / 7200.0;
        let (cl, cm, cd) = ls.steady_coefficients(cfg, a, mach);
        b = (b.0.max(cl.abs()), b.1.max(cm.abs()), b.2.max(cd.abs()));
    }
    b
}

struct Sample {
    v: f64,
    cl: f64,
    cm: f64,
    cd: f64,
    lift: f64,
    regime: i32,
}

/// Steps `m` through the velocity `v(t)` (with its exact rate) at fixed pitch `theta`,
/// `n` steps of `h`, returning what each communication point reports.
fn run(m: &mut DynamicStall, theta: f64, v: impl Fn(f64) -> (f64, f64), n: usize, h: f64, log: &mut dyn Log) -> Vec<Sample> {
    let mut out = Vec::new();
    m.set_real(idx::PITCH, theta);
    for k in 0..n {
        let t = k as f64 * h;
        let (vel, rate) = v(t);
        m.set_real(idx::VELOCITY, vel);
        m.set_real(idx::VELOCITY_RATE, rate);
        m.do_step(t, h, log).unwrap_or_else(|e| panic!("t = {t}: {e}"));
        let mut g = |i| m.get_real(i).unwrap();
        let s = Sample { v: 0.0, cl: g(idx::CL), cm: g(idx::CM), cd: g(idx::CD), lift: g(idx::LIFT), regime: 0 };
        let (v1, _) = v(t + h);
        out.push(Sample { v: v1, regime: m.get_integer(idx::REGIME).unwrap(), ..s });
        assert!(m.steps.out.states.iter().all(|x| x.is_finite()));
    }
    out
}

/// |V̇| of the ramp, m/s²: slow enough near V = 0 that the reduced rate b|V̇|/min_velocity²
/// = 0.04 keeps the rate terms of the lift small.
const RAMP_RATE: f64 = 0.2;

/// A ramp 99 → −10 m/s and back at |V̇| = RAMP_RATE, as a V-shaped profile, then held.
fn ramp(t: f64) -> (f64, f64) {
    let (v0, v_low, rate) = (99.0, -10.0, RAMP_RATE);
    let t_down = (v0 - v_low) / rate;
    if t < t_down {
        (v0 - rate * t, -rate)
    } else {
        ((v_low + rate * (t - t_down)).min(v0), if v_low + rate * (t - t_down) < v0 { rate } else { 0.0 })
    }
}

/// Truth: docs/low-speed.md, Bounds — for V ≤ 0 the coefficients are the static data at
/// the resultant angle, |C| ≤ max over the circle of the data; between 0 and min_velocity
/// |CL| ≤ C(0) max|CL_data| + (π + 2π K) b |Ẇ0| / min_velocity²: Greenberg's added mass
/// (Eq. 22) and the circulatory lift's quasi-steady response to a constant Ẇ0 at the
/// clamped speed, K = 3.5 ≥ (A2 − A1 B2)/B3 = 2.67 of Eq. 15 and α̃/λ of Eq. 2; the
/// dimensional loads ≤ that × ½ρV²S, so they vanish as V → 0;
/// every value finite; |ΔCL| per step below 2 max|CL| (the one jump allowed: the flow
/// direction flipping at V = 0 with ḣ = 0). Every model and both analytic airfoils.
#[test]
fn ramps_through_zero_and_back_are_finite_bounded_and_continuous() {
    let theta = 8f64.to_radians();
    for model in [idx::MODEL_MODIFIED, idx::MODEL_PETOT, idx::MODEL_QUASI_STEADY] {
        for airfoil in [idx::AIRFOIL_NACA0012, idx::AIRFOIL_NACA23010] {
            // Substeps bounded by stability alone (the test's time, not its truth).
            let mut m = initialized(|m| {
                m.set_integer(idx::MODEL, model);
                m.set_integer(idx::AIRFOIL, airfoil);
                m.set_real(idx::MAX_STEP, 0.05);
            });
            let h = 0.05;
            let n = ((2.0 * 109.0 / RAMP_RATE + 30.0) / h) as usize;
            let samples = run(&mut m, theta, ramp, n, h, &mut NoLog);
            let cfg = m.config().clone();
            let (clb, cmb, cdb) = data_bounds(&cfg, 0.0);
            let b = cfg.semichord_m;
            let w0_rate = RAMP_RATE * theta; // |V̇ θ|, θ̇ = ḧ = 0
            let vmin = 1.0;
            let pi = std::f64::consts::PI;
            let added = (pi + 2.0 * pi * 3.5) * b * w0_rate / (vmin * vmin);
            let qs = |v: f64| 0.5 * cfg.air_density_kgpm3 * v * v * 2.0 * b * cfg.span_m;
            let mut seen = [false; 3];
            for (k, s) in samples.iter().enumerate() {
                seen[s.regime as usize] = true;
                assert!(s.cl.is_finite() && s.cm.is_finite() && s.cd.is_finite() && s.lift.is_finite());
                let tag = format!("model {model} airfoil {airfoil} step {k} V = {}", s.v);
                if s.v <= 0.0 {
                    assert!(s.cl.abs() <= clb + 1e-12 && s.cm.abs() <= cmb + 1e-12 && s.cd.abs() <= cdb + 1e-12, "{tag}");
                }
                if s.v < vmin {
                    let bound = 1.0008 * clb + added;
                    assert!(s.cl.abs() <= bound, "{tag}: CL = {} > {bound}", s.cl);
                    assert!(s.lift.abs() <= bound * qs(s.v) * (1.0 + 1e-9) + 1e-20, "{tag}: lift = {}", s.lift);
                }
                if k > 0 {
                    let d = (s.cl - samples[k - 1].cl).abs();
                    assert!(d <= 2.0 * clb.max(1.0), "{tag}: |dCL| = {d}");
                }
            }
            assert_eq!(seen, [true; 3], "the ramp visits every regime");
            // Back at 99 m/s the states have relaxed: the loads are the steady ones of the
            // model at 99 m/s (a fresh instance held there), to 1e-6.
            let mut fresh = initialized(|f| {
                f.set_integer(idx::MODEL, model);
                f.set_integer(idx::AIRFOIL, airfoil);
                f.set_real(idx::MAX_STEP, 0.05);
            });
            let hold = run(&mut fresh, theta, |_| (99.0, 0.0), 600, h, &mut NoLog);
            let last = samples.last().unwrap();
            assert!((last.cl - hold.last().unwrap().cl).abs() < 1e-6, "{} vs {}", last.cl, hold.last().unwrap().cl);
        }
    }
}

/// Truth: as above; the velocity changes sign within one communication step (+5 → −5
/// m/s and back): finite states and loads, the bounds for V ≤ 0, the substep count
/// bounded by the rate at min_velocity (no 1/V time constant at V = 0).
#[test]
fn sign_flips_within_one_step() {
    let mut m = initialized(|_| {});
    let theta = 0.1;
    m.set_real(idx::PITCH, theta);
    let h = 0.05;
    let mut t = 0.0;
    let (clb, _, _) = data_bounds(m.config(), 0.0);
    for k in 0..40 {
        let v = if k % 2 == 0 { 5.0 } else { -5.0 };
        m.set_real(idx::VELOCITY, v);
        m.set_real(idx::VELOCITY_RATE, -2.0 * v / h);
        m.do_step(t, h, &mut NoLog).unwrap();
        t += h;
        let cl = m.get_real(idx::CL).unwrap();
        assert!(cl.is_finite());
        if v > 0.0 {
            // The step ended at −5 m/s: the static data at θ + 180 deg.
            assert_eq!(m.get_integer(idx::REGIME).unwrap(), 2);
            assert!(cl.abs() <= clb + 1e-12, "{cl}");
        }
        assert!(m.steps.out.states.iter().all(|x| x.is_finite()));
        // max_step 0.00314 s: 16 substeps for 0.05 s; the rates at |V| ≤ 5 m/s are slower.
        assert!(m.get_integer(idx::SUBSTEPS).unwrap() <= 16);
    }
}

/// Truth: a blade section in forward flight, U_T(ψ) = Ωr + μΩR sin ψ with μ = 0.4 > r/R =
/// 0.3, reverses on the retreating side (sin ψ < −r/(μR)); after the first revolution
/// the response is periodic (two later revolutions agree to 1e-9 of the peak) and within
/// the bounds above.
#[test]
fn a_rotor_section_through_the_reverse_flow_region_is_periodic_and_bounded() {
    let (omega, radius, r, mu) = (27.0, 8.18, 0.3 * 8.18, 0.4);
    let mut m = initialized(|_| {});
    let per_rev = 720;
    let h = 2.0 * std::f64::consts::PI / omega / per_rev as f64;
    let ut = |t: f64| {
        let psi = omega * t;
        (omega * r + mu * omega * radius * psi.sin(), mu * omega * radius * omega * psi.cos())
    };
    let samples = run(&mut m, 6f64.to_radians(), ut, 4 * per_rev, h, &mut NoLog);
    let (clb, _, _) = data_bounds(m.config(), 0.0);
    assert!(samples.iter().any(|s| s.regime == 2), "the section must reverse");
    let peak = samples.iter().map(|s| s.cl.abs()).fold(0.0, f64::max);
    for k in 0..per_rev {
        let (a, b) = (&samples[2 * per_rev + k], &samples[3 * per_rev + k]);
        assert!((a.cl - b.cl).abs() <= 1e-9 * peak, "psi step {k}: {} vs {}", a.cl, b.cl);
        assert_eq!(a.regime, b.regime);
        if a.v <= 0.0 {
            assert!(a.cl.abs() <= clb + 1e-12);
        }
    }
}

/// Truth: docs/low-speed.md — the `regime` output is 0, 1, 2 by the thresholds ±min_velocity
/// and a warning naming the time and the velocity is logged once per entry into the
/// low-speed and reverse regimes (not at every step spent there). With rates = inputs
/// (`initialized`), where a commit does more than swap only when the regime changes: the
/// return to normal at 3 m/s must still be noted, or the entry at 1 m/s would not be warned.
#[test]
fn the_regime_output_and_one_warning_per_entry() {
    let mut m = initialized(|m| m.set_real(idx::MIN_VELOCITY, 2.0));
    let mut log = Collect::default();
    let speeds = [10.0, 1.5, 1.0, -1.9, -2.0, -3.0, -3.0, 0.5, 3.0, 1.0, 5.0];
    let expect = [0, 1, 1, 1, 2, 2, 2, 1, 0, 1, 0];
    for (k, (&v, &e)) in speeds.iter().zip(&expect).enumerate() {
        m.set_real(idx::VELOCITY, v);
        assert_eq!(m.get_integer(idx::REGIME).unwrap(), e, "V = {v} (before the step)");
        m.do_step(k as f64 * 0.01, 0.01, &mut log).unwrap();
        assert_eq!(m.get_integer(idx::REGIME).unwrap(), e, "V = {v}");
    }
    let warnings: Vec<&String> = log.0.iter().filter(|(s, _)| *s == Severity::Warning).map(|(_, m)| m).collect();
    // Entries: low_speed at 1.5, reverse at -2, low_speed at 0.5, low_speed at 1.0.
    assert_eq!(warnings.len(), 4, "{warnings:?}");
    assert!(warnings[0].contains("t = 0.02 s: velocity = 1.5 m/s: entering the low_speed regime"), "{}", warnings[0]);
    assert!(warnings[1].contains("velocity = -2 m/s: entering the reverse regime"), "{}", warnings[1]);
}

/// Truth: docs/contract.md (Errors and logging) — with `reverse_flow` = error a velocity
/// ≤ 0 is refused naming the variable and the value, the instance unchanged; NaN and ±Inf
/// are refused in either mode.
#[test]
fn reverse_flow_error_refuses_and_non_finite_is_refused_always() {
    for mode in [idx::REVERSE_FLOW_ERROR, idx::REVERSE_FLOW_HANDLED] {
        let mut m = initialized(|m| m.set_integer(idx::REVERSE_FLOW, mode));
        m.set_real(idx::PITCH, 0.1);
        m.do_step(0.0, 0.01, &mut NoLog).unwrap();
        let before = m.clone();
        let mut bad = vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        if mode == idx::REVERSE_FLOW_ERROR {
            bad.extend([0.0, -3.0]);
        }
        for v in bad {
            m.set_real(idx::VELOCITY, v);
            let e = m.do_step(0.01, 0.01, &mut NoLog).unwrap_err();
            assert!(e.0.starts_with("velocity = "), "{e}");
            assert!(e.0.contains(&format!("{v}")), "{e}");
            assert_eq!(m.steps.out.states.map(f64::to_bits), before.steps.out.states.map(f64::to_bits));
            assert_eq!(m.steps.out.time_now.to_bits(), before.steps.out.time_now.to_bits());
        }
    }
    let m = initialized(|_| {});
    assert!(m.check_real(idx::MIN_VELOCITY, 0.0).unwrap_err().0.starts_with("min_velocity = 0 m/s"));
    assert!(m.check_real(idx::MIN_VELOCITY, f64::NAN).is_err());
}

/// Truth: docs/contract.md (FMU state) — a state saved in one regime and restored into an
/// instance that is in another continues bit for bit; a version-1 byte form (the state
/// without the version-2 block) restores with `reverse_flow` = error.
#[test]
fn states_restore_across_regimes_bit_for_bit() {
    let speeds = [20.0, 0.4, -6.0, -0.2, 3.0];
    for (i, &va) in speeds.iter().enumerate() {
        let vb = speeds[(i + 2) % speeds.len()];
        let mut a = initialized(|_| {});
        let mut b = initialized(|_| {});
        for (m, v) in [(&mut a, va), (&mut b, vb)] {
            m.set_real(idx::PITCH, 0.2);
            m.set_real(idx::VELOCITY, v);
            m.do_step(0.0, 0.01, &mut NoLog).unwrap();
        }
        let mut w = Writer::default();
        a.save(&mut w);
        b.restore(&mut Reader::new(&w.bytes)).unwrap();
        for k in 1..30 {
            for m in [&mut a, &mut b] {
                m.set_real(idx::VELOCITY, va - 0.5 * k as f64);
                m.do_step(k as f64 * 0.01, 0.01, &mut NoLog).unwrap();
            }
            assert_eq!(a.get_real(idx::CL).unwrap().to_bits(), b.get_real(idx::CL).unwrap().to_bits());
            assert_eq!(a.steps.out.states.map(f64::to_bits), b.steps.out.states.map(f64::to_bits));
            assert_eq!(a.get_integer(idx::REGIME).unwrap(), b.get_integer(idx::REGIME).unwrap());
        }
    }
    // Version 1: the same fields without the version-2 block (issue 16's fields, then these).
    let a = initialized(|_| {});
    let mut w = Writer::default();
    a.save(&mut w);
    let v1 = &w.bytes[..w.bytes.len() - super::tests::VERSION_2_BLOCK_BYTES];
    let mut c = DynamicStall::new();
    c.restore(&mut Reader::with_version(v1, 1)).unwrap();
    assert_eq!(c.get_integer(idx::REVERSE_FLOW).unwrap(), idx::REVERSE_FLOW_ERROR);
    assert!(DynamicStall::new().restore(&mut Reader::new(v1)).is_err(), "a version-2 reader wants the block");
}

/// Truth: the table itself — in reverse flow with a ±180 deg table polar the steady CL,
/// CM, CD at the resultant angle are the table's values at that angle (θ + 180 deg,
/// wrapped), at rows; and the loads are those × ½ρV²S.
#[test]
fn reverse_flow_with_a_360_degree_table_is_the_table() {
    let alpha: Vec<f64> = (-18..=18).map(|k| 10.0 * k as f64).collect();
    let cl: Vec<f64> = alpha.iter().map(|a: &f64| (2.0 * a.to_radians()).sin()).collect();
    let cd: Vec<f64> = alpha.iter().map(|a: &f64| 0.01 + 2.0 * a.to_radians().sin().powi(2)).collect();
    let cm: Vec<f64> = alpha.iter().map(|a: &f64| -0.25 * a.to_radians().sin()).collect();
    let dir = std::env::temp_dir().join(format!("ds_reverse_table_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("circle.csv");
    let mut text = String::from("alpha_deg,cl,cd,cm\n");
    for i in 0..alpha.len() {
        text += &format!("{},{:?},{:?},{:?}\n", alpha[i], cl[i], cd[i], cm[i]);
    }
    std::fs::write(&path, text).unwrap();
    let mut m = initialized(|m| {
        m.set_integer(idx::AIRFOIL, idx::AIRFOIL_TABLE);
        m.set_string(idx::POLAR_FILE, path.to_str().unwrap());
    });
    for (theta_deg, row) in [(10.0, -170.0), (-30.0, 150.0), (0.0, 180.0), (40.0, -140.0)] {
        m.set_real(idx::PITCH, f64::to_radians(theta_deg));
        m.set_real(idx::VELOCITY, -20.0);
        let i = alpha.iter().position(|a| *a == row).unwrap();
        let (got_cl, got_cm, got_cd) = (m.get_real(idx::CL).unwrap(), m.get_real(idx::CM).unwrap(), m.get_real(idx::CD).unwrap());
        assert!((got_cl - cl[i]).abs() < 1e-12, "theta {theta_deg}: CL {got_cl} vs table {}", cl[i]);
        assert!((got_cm - cm[i]).abs() < 1e-12 && (got_cd - cd[i]).abs() < 1e-12);
        let q = 0.5 * 1.225 * 400.0 * 0.4;
        assert!((m.get_real(idx::LIFT).unwrap() - cl[i] * q).abs() < 1e-9);
        assert_eq!(m.get_integer(idx::REGIME).unwrap(), 2);
    }
    std::fs::remove_dir_all(&dir).ok();
}
