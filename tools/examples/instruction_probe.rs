//! Fixed-count loops over the core calls of the f64 aerodynamics, for instruction counts
//! under callgrind (the machine is shared: counts, unlike times, do not depend on the
//! other tenants). Each operation runs in its own `#[inline(never)]` function over 1024
//! motions × 200 passes, so its inclusive cost per call is exact:
//!
//!   cargo build --release -p dynamic_stall_tools --example instruction_probe
//!   valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/examples/instruction_probe mod_deep
//!   callgrind_annotate --inclusive=yes cg.out | grep 'instruction_probe::op_'
//!
//! and divide by 204 800 (op_chained: 204 600). Keys: qs_att, qs_deep, qs_puls, mod_att,
//! mod_deep, mod_puls (quasi-steady or modified; attached 5 ± 2°, deep stall 15 ± 10°,
//! deep stall in pulsating flow V = 99 (1 + 0.2 sin ωt) m/s; k = 0.1, NACA 0012). Used to
//! check that making the aerodynamics generic over `aero::scalar::Scalar` left the f64
//! path's cost unchanged (docs/models.md, section 14).
use dynamic_stall::aero::mach_cache::MachCache;
use dynamic_stall::aero::{AeroConfig, AeroState, ModelKind, Motion};
use dynamic_stall::ode::rk4_step_frozen;
use std::hint::black_box;

/// Motions per pass.
const N: usize = 1024;
/// Passes over the 1024 motions.
const PASSES: usize = 200;

/// A pitch oscillation mean ± amp (deg) at k = 0.1 about the quarter chord, velocity 99 m/s (1 + vamp sin ωt).
fn motions(mean_deg: f64, amp_deg: f64, vamp: f64) -> Vec<Motion> {
    let v0 = 99.0;
    let w = 2.0 * 0.1 * v0 / 0.4;
    (0..N)
        .map(|i| {
            let t = i as f64 * 0.00314;
            let (s, c) = (w * t).sin_cos();
            Motion {
                pitch_rad: (mean_deg + amp_deg * s).to_radians(),
                pitch_rate_radps: amp_deg.to_radians() * w * c,
                pitch_acc_radps2: -amp_deg.to_radians() * w * w * s,
                velocity_mps: v0 * (1.0 + vamp * s),
                velocity_rate_mps2: v0 * vamp * w * c,
                ..Motion::default()
            }
        })
        .collect()
}

#[inline(never)]
fn op_fastest_rate(c: &AeroConfig, ms: &[Motion], x: &AeroState) -> f64 {
    let mut s = 0.0;
    for _ in 0..PASSES {
        for m in ms {
            s += black_box(black_box(c).fastest_rate_per_s(m, x));
        }
    }
    s
}
#[inline(never)]
fn op_check_motion(c: &AeroConfig, ms: &[Motion]) -> usize {
    let mut n = 0;
    for _ in 0..PASSES {
        for m in ms {
            n += black_box(black_box(c).check_motion(m)).is_ok() as usize;
        }
    }
    n
}
#[inline(never)]
fn op_loads(c: &AeroConfig, ms: &[Motion], x: &AeroState) -> f64 {
    let mut s = 0.0;
    for _ in 0..PASSES {
        for m in ms {
            s += black_box(black_box(c).loads(m, x)).cl;
        }
    }
    s
}
#[inline(never)]
fn op_derivatives(c: &AeroConfig, ms: &[Motion], x: &AeroState) -> f64 {
    let mut s = 0.0;
    for _ in 0..PASSES {
        for m in ms {
            s += black_box(black_box(c).derivatives(m, x))[0];
        }
    }
    s
}
#[inline(never)]
fn op_chained(c: &AeroConfig, ms: &[Motion], mut x: AeroState) -> AeroState {
    let mut cache = MachCache::new();
    for _ in 0..PASSES {
        let mut start = c.at_motion_cached(&ms[0], &mut cache);
        for w in ms.windows(2) {
            let mut mid_m = w[0];
            mid_m.pitch_rad = 0.5 * (w[0].pitch_rad + w[1].pitch_rad);
            let mid = c.at_motion_cached(&mid_m, &mut cache);
            let end = c.at_motion_cached(&w[1], &mut cache);
            x = rk4_step_frozen(|y| start.derivatives(y), |y| mid.derivatives(y), |y| end.derivatives(y), &x, 0.0004);
            start = end;
        }
    }
    x
}

fn main() {
    let which: String = std::env::args().nth(1).unwrap_or_default();
    let x = AeroState::from_fn(|i, _| 0.3 * (i as f64 + 1.0));
    for (model, mname) in [(ModelKind::QuasiSteady, "qs"), (ModelKind::Modified, "mod")] {
        for (case, mean, amp, vamp) in [("att", 5.0, 2.0, 0.0), ("deep", 15.0, 10.0, 0.0), ("puls", 15.0, 10.0, 0.2)] {
            let key = format!("{mname}_{case}");
            if !which.is_empty() && which != key {
                continue;
            }
            let c = AeroConfig { model, ..AeroConfig::default() };
            let ms = motions(mean, amp, vamp);
            println!(
                "{key} {} {} {} {} {:?}",
                op_fastest_rate(&c, &ms, &x),
                op_check_motion(&c, &ms),
                op_loads(&c, &ms, &x),
                op_derivatives(&c, &ms, &x),
                op_chained(&c, &ms, x)[0]
            );
        }
    }
}
