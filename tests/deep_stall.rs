//! Integrator stability in deep stall at high speed (issue 3): the host steps at the
//! paper's 0.00314 s. Truth: the physics is bounded (|CL| ≤ 2 after the start
//! transient, see docs/models.md) and the answer converges in the substep size.

mod host;
use host::*;
use dynamic_stall::fmi2::types::fmi2Status::*;

const H: f64 = 0.00314;
const OMEGA: f64 = 22.82;

/// θ = 20 + 15 cos(ωt) deg, V = 160 m/s, b = 0.209 m, rates=inputs with exact rates.
fn run(max_step: f64, model: i32, seconds: f64) -> (Vec<f64>, i32) {
    let f = Host::dynamic_stall_initialized(
        &[("semichord", 0.209), ("velocity", 160.0), ("max_step", max_step)],
        &[("model", model), ("rates", 1)],
    );
    let n = (seconds / H).round() as usize;
    let mut cl = Vec::with_capacity(n);
    let mut most_substeps = 0;
    for k in 0..n {
        let t = k as f64 * H;
        let (a0, a1) = (20f64.to_radians(), 15f64.to_radians());
        assert_eq!(f.set_real("pitch", a0 + a1 * (OMEGA * t).cos()), fmi2OK);
        assert_eq!(f.set_real("pitch_rate", -a1 * OMEGA * (OMEGA * t).sin()), fmi2OK);
        assert_eq!(f.set_real("pitch_acceleration", -a1 * OMEGA * OMEGA * (OMEGA * t).cos()), fmi2OK);
        assert_eq!(f.step(t, H), fmi2OK, "{:?}", f.messages());
        cl.push(f.real("CL"));
        let (_, s) = f.get_int("substeps");
        most_substeps = most_substeps.max(s);
    }
    (cl, most_substeps)
}

#[test]
fn deep_stall_at_the_papers_step_stays_bounded_and_converges() {
    for model in [2, 3] {
        let (cl, substeps) = run(0.00314, model, 2.0);
        let skip = (0.05 / H) as usize;
        let peak = cl[skip..].iter().fold(0.0f64, |m, c| m.max(c.abs()));
        assert!(peak <= 2.0, "model {model}: max |CL| = {peak} after the transient");
        assert!(substeps > 1, "model {model}: the eigenvalue bound must have split some steps");
        let (half, _) = run(0.00157, model, 2.0);
        let change = cl.iter().zip(&half).skip(skip).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        eprintln!("model {model}: max |CL| {peak:.4} after 0.05 s, up to {substeps} substeps/step, change when max_step halved {change:.2e}");
        assert!(change < 1e-3, "model {model}: CL changes by {change} when max_step is halved");
    }
}
