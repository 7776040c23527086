//! Rates from coarse samples by filtered differentiation (`rates` = filtered, issue 16): a
//! second-order state-variable filter per sampled input (pitch, plunge, velocity),
//!
//!   p̈ = ωc² (u − p) − 2ζ ωc ṗ,   ζ = 1/√2 (Butterworth), ωc = 2π `rate_filter_frequency`,
//!
//! whose states p ≈ u and q = ṗ give the rate q, the acceleration q̇ = ωc²(u − p) − 2ζωc q
//! and the jerk q̈ — each the input's derivative seen through the low-pass
//! H(s) = ωc²/(s² + 2ζωc s + ωc²). The input between two samples is the straight line
//! between them (what a host that interpolates an input table linearly feeds), and the
//! filter is advanced over it exactly (closed form: a ramp's particular solution plus the
//! homogeneous part through the 2×2 matrix exponential), so the result does not depend on
//! how the interval is divided.
//!
//! The trade: at low frequency H delays every derivative by its group delay
//! 2ζ/ωc = √2/ωc (2.25 ms at 100 Hz) with an amplitude error ≈ (ω/ωc)⁴/2; a sample pattern
//! at frequency f (e.g. a 2 ms table stepped at 1 ms: 500 Hz) is attenuated by
//! 1/√(1 + (f/fc)⁴) (0.04 at fc = 100 Hz). docs/options.md has the numbers and figures.
//! Safe Rust; no allocation.

use std::f64::consts::{FRAC_1_SQRT_2, PI};

/// The damping ratio ζ of the filter: Butterworth, the flattest pass band.
pub const DAMPING: f64 = FRAC_1_SQRT_2;

/// The filter of one sampled input at its newest sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FilterChannel {
    /// p, the filtered value.
    pub value: f64,
    /// q = ṗ, the filtered rate.
    pub rate: f64,
    /// The input sample u the filter has been advanced to.
    pub input: f64,
    /// The slope of the input over the last interval (0 before the second sample).
    pub input_slope: f64,
}

impl FilterChannel {
    /// At rest at the input `u`: its steady state (no start-up transient).
    pub fn at_rest(u: f64) -> Self {
        Self { value: u, rate: 0.0, input: u, input_slope: 0.0 }
    }

    /// The filter `dt` > 0 seconds later, the input running on a straight line from
    /// `self.input` to `u`: exact for that input.
    pub fn advanced(&self, omega: f64, dt: f64, u: f64) -> Self {
        if !(dt > 0.0) {
            return Self { input: u, ..*self };
        }
        let g = (u - self.input) / dt;
        // Particular solution for u(s) = u0 + g s: p = u(s) − g 2ζ/ωc, q = g.
        let lag = 2.0 * DAMPING / omega;
        let (e0, e1) = (self.value - (self.input - g * lag), self.rate - g);
        // e(dt) = exp(A dt) e(0), A = [[0, 1], [−ωc², −2ζωc]]: eigenvalues −σ ± iωd.
        let sigma = DAMPING * omega;
        let omega_d = omega * (1.0 - DAMPING * DAMPING).sqrt();
        let decay = (-sigma * dt).exp();
        let (s, c) = (omega_d * dt).sin_cos();
        let k = s / omega_d;
        // exp(A t) = e^(−σt) [cos(ωd t) I + sin(ωd t)/ωd (A + σ I)], A + σI = [[σ, 1], [−ωc², −σ]].
        let f0 = decay * (c * e0 + k * (sigma * e0 + e1));
        let f1 = decay * (c * e1 + k * (-omega * omega * e0 - sigma * e1));
        Self { value: u - g * lag + f0, rate: g + f1, input: u, input_slope: g }
    }

    /// The filtered acceleration q̇ = ωc²(u − p) − 2ζωc q at this sample.
    pub fn acceleration(&self, omega: f64) -> f64 {
        omega * omega * (self.input - self.value) - 2.0 * DAMPING * omega * self.rate
    }

    /// (rate, acceleration) of the input at this sample: the rate q + τ q̇ with τ = 2ζ/ωc
    /// (the filtered rate carried forward over the filter's group delay: transfer function
    /// s (ωc² + 2ζωc s)/(s² + 2ζωc s + ωc²), no delay to first order in ω/ωc), and the
    /// filtered acceleration q̇ (transfer function s² ωc²/(s² + 2ζωc s + ωc²), delay τ).
    pub fn rates(&self, omega: f64) -> (f64, f64) {
        let acc = self.acceleration(omega);
        (self.rate + 2.0 * DAMPING / omega * acc, acc)
    }
}

/// The filters of the three sampled inputs (pitch, plunge, velocity) at time `t`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RateFilter {
    pub t: f64,
    pub channels: [FilterChannel; 3],
}

impl RateFilter {
    /// At rest at the samples `u` taken at `t`.
    pub fn at_rest(t: f64, u: [f64; 3]) -> Self {
        Self { t, channels: u.map(FilterChannel::at_rest) }
    }

    /// The filters advanced to the samples `u` at `t` (unchanged time if `t` is not later).
    pub fn advanced(&self, frequency_hz: f64, t: f64, u: [f64; 3]) -> Self {
        let omega = angular(frequency_hz);
        let dt = t - self.t;
        Self {
            t: if dt > 0.0 { t } else { self.t },
            channels: std::array::from_fn(|k| self.channels[k].advanced(omega, dt, u[k])),
        }
    }
}

/// ωc = 2π f, rad/s.
pub fn angular(frequency_hz: f64) -> f64 {
    2.0 * PI * frequency_hz
}

/// The filter's group delay at zero frequency, 2ζ/ωc, s.
pub fn group_delay_s(frequency_hz: f64) -> f64 {
    2.0 * DAMPING / angular(frequency_hz)
}

/// |H(i 2π f)| of the Butterworth low-pass at cut-off `frequency_hz`: 1/√(1 + (f/fc)⁴).
pub fn attenuation(frequency_hz: f64, at_hz: f64) -> f64 {
    1.0 / (1.0 + (at_hz / frequency_hz).powi(4)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::SQRT_2;

    // The truths below are written from the second-order Butterworth low-pass itself
    // (docs/options.md, "rates = filtered"), not from this module's DAMPING, angular,
    // group_delay_s and attenuation, so that a wrong constant or helper fails here: the
    // second-order Butterworth polynomial is s² + √2 s + 1 (in s/ωc), so 2ζωc = √2 ωc, the group
    // delay at zero frequency is 2ζ/ωc = √2/ωc, and |H(i2πf)| = 1/√(1 + (f/fc)⁴); ωc = 2π fc.

    /// ωc of a cut-off `fc` Hz.
    fn omega_c(fc: f64) -> f64 {
        2.0 * PI * fc
    }

    /// Fine explicit integration of p̈ = ωc²(u − p) − √2 ωc ṗ (RK4 at 1e-6 s): the truth the
    /// closed form must meet.
    fn integrate(omega: f64, p: f64, q: f64, u: impl Fn(f64) -> f64, t_end: f64) -> (f64, f64) {
        let n = (t_end / 1e-6).round() as usize;
        let h = t_end / n as f64;
        let f = |t: f64, p: f64, q: f64| (q, omega * omega * (u(t) - p) - SQRT_2 * omega * q);
        let (mut p, mut q) = (p, q);
        for i in 0..n {
            let t = i as f64 * h;
            let k1 = f(t, p, q);
            let k2 = f(t + h / 2.0, p + h / 2.0 * k1.0, q + h / 2.0 * k1.1);
            let k3 = f(t + h / 2.0, p + h / 2.0 * k2.0, q + h / 2.0 * k2.1);
            let k4 = f(t + h, p + h * k3.0, q + h * k3.1);
            p += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            q += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
        (p, q)
    }

    /// Truth: the ODE itself, integrated finely, for a ramp input from a state off rest.
    #[test]
    fn the_closed_form_advance_is_the_ode_for_a_ramp() {
        let omega = omega_c(80.0);
        let c = FilterChannel { value: 0.3, rate: -2.0, input: 0.25, input_slope: 0.0 };
        let dt = 0.0037;
        let next = c.advanced(omega, dt, 0.31);
        let (p, q) = integrate(omega, 0.3, -2.0, |t| 0.25 + (0.31 - 0.25) * t / dt, dt);
        assert!((next.value - p).abs() < 1e-12, "{} vs {p}", next.value);
        assert!((next.rate - q).abs() < 1e-9, "{} vs {q}", next.rate);
    }

    /// Truth: a ramp u = g t is differentiated exactly once the transient has died
    /// (the filter's DC gain is 1): rate → g, acceleration → 0, p → u − g √2/ωc (the
    /// Butterworth group delay 2ζ/ωc); and the advance is the same in one interval or in many.
    #[test]
    fn a_ramp_is_differentiated_exactly_after_the_group_delay() {
        let (f, g) = (50.0, 3.0);
        let omega = omega_c(f);
        let mut c = FilterChannel::at_rest(0.0);
        for k in 1..=200 {
            c = c.advanced(omega, 1e-3, g * k as f64 * 1e-3);
        }
        let (rate, acc) = c.rates(omega);
        assert!((rate - g).abs() < 1e-9 * g, "{rate}");
        assert!(acc.abs() < 1e-6, "{acc}");
        let butterworth_delay_s = SQRT_2 / omega_c(f);
        assert!((c.input - c.value - g * butterworth_delay_s).abs() < 1e-12);
        // and the module's helper says the same
        assert!((group_delay_s(f) - butterworth_delay_s).abs() < 1e-15 * butterworth_delay_s);
        let one = FilterChannel::at_rest(0.0).advanced(omega, 0.2, g * 0.2);
        assert!((one.value - c.value).abs() < 1e-12 && (one.rate - c.rate).abs() < 1e-9);
    }

    /// Truth: the Butterworth magnitude 1/√(1 + (f/fc)⁴) — a sinusoid at f after the
    /// transient has the amplitude |H| times the input's, in p.
    #[test]
    fn a_sinusoid_is_attenuated_by_the_butterworth_gain() {
        let (fc, f) = (40.0, 120.0);
        let omega = omega_c(fc);
        let w = 2.0 * PI * f;
        let dt = 1e-5;
        let mut c = FilterChannel::at_rest(0.0);
        let mut peak: f64 = 0.0;
        for k in 1..=40_000 {
            let t = k as f64 * dt;
            c = c.advanced(omega, dt, (w * t).sin());
            if t > 0.3 {
                peak = peak.max(c.value.abs());
            }
        }
        let butterworth = 1.0 / (1.0 + (f / fc).powi(4)).sqrt();
        assert!((attenuation(fc, f) - butterworth).abs() < 1e-15, "the module's helper");
        // The input is the sine through straight segments of dt: its fundamental has the
        // amplitude sinc²(ω dt/2) = 1 − (ω dt)²/12 + … (4.7e-6 less at 120 Hz), and the peak is
        // sampled every dt, so it falls short of the true one by at most 1 − cos(ω dt/2) = 7.1e-6.
        let half = 0.5 * w * dt;
        let expected = butterworth * (half.sin() / half).powi(2);
        let sampling = 1.0 - half.cos();
        let error = peak / expected - 1.0;
        // Measured −8.4e-10 here (−4.7e-6 against |H| alone); the bound: twice the sampling's.
        assert!(error.abs() < 2.0 * sampling, "{peak} vs {expected}: {error:e}");
    }
}
