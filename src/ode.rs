//! The fixed-step integrator: one classical fourth-order Runge–Kutta step over a
//! statically sized nalgebra vector, allocation-free.

use nalgebra::SVector;

/// One classical RK4 step of `dx/dt = f(t, x)` from `t` to `t + h`.
///
/// `f` is evaluated four times; nothing is allocated.
#[inline]
pub fn rk4_step<const N: usize, F>(f: &mut F, t: f64, x: &SVector<f64, N>, h: f64) -> SVector<f64, N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let half = 0.5 * h;
    let k1 = f(t, x);
    let k2 = f(t + half, &(x + k1 * half));
    let k3 = f(t + half, &(x + k2 * half));
    let k4 = f(t + h, &(x + k3 * h));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Largest step for which classical RK4 is stable on an eigenvalue of modulus
/// `rate_per_s`, with a safety margin: the stability region reaches 2.785 on the
/// negative real axis and 2.828 on the imaginary axis; we keep `|λ|h ≤ 2.0`.
pub const RK4_STABLE_RADIUS: f64 = 2.0;


/// One classical RK4 step of an autonomous-in-stage system, with the right-hand side
/// already frozen at the step's start, midpoint and end (`f0`, `fm`, `f1`): the two
/// midpoint stages share `fm`. Same result as [`rk4_step`] for
/// `f(t, x) = {f0, fm, f1}(x)` at `t ∈ {t0, t0 + h/2, t0 + h}`.
#[inline]
pub fn rk4_step_frozen<const N: usize>(
    f0: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
    fm: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
    f1: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let half = 0.5 * h;
    let k1 = f0(x);
    let k2 = fm(&(x + k1 * half));
    let k3 = fm(&(x + k2 * half));
    let k4 = f1(&(x + k3 * h));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// Truth: the harmonic oscillator x'' = -x has the exact solution cos t;
    /// RK4's global error is O(h^4), so halving h divides the error by ~16.
    #[test]
    fn harmonic_oscillator_fourth_order() {
        let run = |n: usize| {
            let h = 1.0 / n as f64;
            let mut x = Vector2::new(1.0, 0.0);
            let mut f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
            for i in 0..n {
                x = rk4_step(&mut f, i as f64 * h, &x, h);
            }
            (x[0] - 1.0f64.cos()).abs()
        };
        let (e1, e2) = (run(20), run(40));
        assert!(e1 < 1e-6, "error {e1}");
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.2, "observed order {order}");
    }
}
