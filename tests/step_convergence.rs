//! Accuracy in the communication step (rates=inputs). Truth: the solution converges to
//! the fine-step one, and at second order, since inputs follow their rates within a
//! step with the next derivative taken from the previous step (kinematics.rs).

mod host;
use host::*;
use dynamic_stall::fmi2::types::fmi2Status::*;

/// The paper's Fig. 4b plunge case (NACA 23010, M = 0.4, k = 0.125, modified model):
/// the settled CL over the last of 8 cycles, sampled at the communication points.
fn cl_max(steps_per_period: usize) -> f64 {
    let (v, b) = (132.0, 0.2);
    let w = 0.125 * v / b;
    let h = 2.0 * std::f64::consts::PI / w / steps_per_period as f64;
    let f = Host::dynamic_stall_initialized(&[("semichord", b), ("velocity", v)], &[("airfoil", 2), ("rates", 1)]);
    let (theta, amp) = (0.26f64.to_radians(), 0.0866);
    let n = 8 * steps_per_period;
    let mut best = f64::MIN;
    for k in 0..n {
        let t = k as f64 * h;
        assert_eq!(f.set_real("pitch", theta), fmi2OK);
        assert_eq!(f.set_real("plunge", -amp * (w * t).cos()), fmi2OK);
        assert_eq!(f.set_real("plunge_velocity", amp * w * (w * t).sin()), fmi2OK);
        assert_eq!(f.set_real("plunge_acceleration", amp * w * w * (w * t).cos()), fmi2OK);
        if k >= n - steps_per_period {
            best = best.max(f.real("CL"));
        }
        assert_eq!(f.step(t, h), fmi2OK);
    }
    best
}

#[test]
fn second_order_in_the_communication_step() {
    let reference = cl_max(2000);
    let errors: Vec<f64> = [25, 50, 100].iter().map(|&n| (cl_max(n) - reference).abs()).collect();
    let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    eprintln!("CL max errors at T/25, T/50, T/100: {errors:?}, observed orders {orders:.2?}");
    assert!(errors[0] / reference < 0.025, "T/25 (about the paper's step) within 2.5 %: {}", errors[0] / reference);
    assert!(orders.iter().all(|&p| p > 1.7), "observed orders {orders:?}");
}
