//! The airfoil's motion between communication points: from the rate inputs as given
//! (`rates=inputs`), or from the sampled pitch, plunge and velocity and the
//! derivatives a host sets (`rates=differentiate`). Within a step every input follows
//! its rates (a Taylor polynomial), rather than being held.

use crate::aero::Motion;

/// One sampled input and its first three time derivatives at a communication point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Channel {
    pub value: f64,
    pub rate: f64,
    pub acc: f64,
    /// Third derivative (estimated from the previous step's acceleration; 0 if unknown):
    /// without it the accelerations, which drive the ONERA states directly, would be
    /// held over a step, an error of first order in the step.
    pub jerk: f64,
}

impl Channel {
    /// `(value, rate, acc)` at `s` seconds after the communication point.
    #[inline]
    pub fn at(&self, s: f64) -> (f64, f64, f64) {
        let j = self.jerk;
        (
            self.value + s * (self.rate + s * (0.5 * self.acc + s * j / 6.0)),
            self.rate + s * (self.acc + 0.5 * s * j),
            self.acc + s * j,
        )
    }
}

/// The motion over one communication step: pitch, plunge and velocity polynomials.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepMotion {
    pub pitch: Channel,
    pub plunge: Channel,
    pub velocity: Channel,
}

impl StepMotion {
    /// The motion `s` seconds into the step.
    #[inline]
    pub fn at(&self, s: f64) -> Motion {
        let (pitch_rad, pitch_rate_radps, pitch_acc_radps2) = self.pitch.at(s);
        let (plunge_m, plunge_vel_mps, plunge_acc_mps2) = self.plunge.at(s);
        let (velocity_mps, velocity_rate_mps2, _) = self.velocity.at(s);
        Motion {
            pitch_rad,
            pitch_rate_radps,
            pitch_acc_radps2,
            plunge_m,
            plunge_vel_mps,
            plunge_acc_mps2,
            velocity_mps,
            velocity_rate_mps2,
        }
    }

    /// From the rate inputs, as given (`rates=inputs`); velocity has no second rate input.
    /// The highest derivatives (jerk of pitch and plunge, dV̇/dt) are set by the caller.
    pub fn from_inputs(m: &Motion) -> Self {
        Self {
            pitch: Channel { value: m.pitch_rad, rate: m.pitch_rate_radps, acc: m.pitch_acc_radps2, jerk: 0.0 },
            plunge: Channel { value: m.plunge_m, rate: m.plunge_vel_mps, acc: m.plunge_acc_mps2, jerk: 0.0 },
            velocity: Channel { value: m.velocity_mps, rate: m.velocity_rate_mps2, acc: 0.0, jerk: 0.0 },
        }
    }
}

/// How many past samples the differentiator keeps.
pub const HISTORY: usize = 2;

/// Past samples `(t, x)` of one channel, newest first; `len` of them are valid.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct History {
    pub t: [f64; HISTORY],
    pub x: [f64; HISTORY],
    pub len: usize,
}

impl History {
    /// Records a sample taken at `t` (newer than all others).
    pub fn push(&mut self, t: f64, x: f64) {
        self.t[1] = self.t[0];
        self.x[1] = self.x[0];
        self.t[0] = t;
        self.x[0] = x;
        self.len = (self.len + 1).min(HISTORY);
    }

    /// First and second derivatives at `t`, where the channel's value is `x`, from
    /// `x` and the stored samples on their (non-uniform) grid: the derivatives of the
    /// interpolating polynomial through the last three points — the first derivative
    /// is second-order accurate, the second first-order; with two points a backward
    /// difference and no second derivative; with one, zero.
    pub fn derivatives(&self, t: f64, x: f64) -> (f64, f64) {
        match self.len {
            0 => (0.0, 0.0),
            1 => {
                let h1 = t - self.t[0];
                if h1 > 0.0 {
                    ((x - self.x[0]) / h1, 0.0)
                } else {
                    (0.0, 0.0)
                }
            }
            _ => {
                let h1 = t - self.t[0];
                let h2 = self.t[0] - self.t[1];
                if !(h1 > 0.0 && h2 > 0.0) {
                    return (0.0, 0.0);
                }
                let h12 = h1 + h2;
                let d1 = x * (2.0 * h1 + h2) / (h1 * h12) - self.x[0] * h12 / (h1 * h2) + self.x[1] * h1 / (h2 * h12);
                let d2 = 2.0 * (x / (h1 * h12) - self.x[0] / (h1 * h2) + self.x[1] / (h2 * h12));
                (d1, d2)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truth: the three-point formulas are exact for quadratics on any grid.
    #[test]
    fn exact_for_quadratics_on_a_nonuniform_grid() {
        let f = |t: f64| 3.0 - 2.0 * t + 0.75 * t * t;
        let mut h = History::default();
        h.push(0.1, f(0.1));
        h.push(0.13, f(0.13));
        let (d1, d2) = h.derivatives(0.2, f(0.2));
        assert!((d1 - (-2.0 + 1.5 * 0.2)).abs() < 1e-12, "d1 = {d1}");
        assert!((d2 - 1.5).abs() < 1e-9, "d2 = {d2}");
    }

    /// Truth: for sin t the first-derivative error falls as h² (ratio ≈ 4 when h halves).
    #[test]
    fn second_order_first_derivative() {
        let err = |h: f64| {
            let mut hist = History::default();
            let t = 1.0;
            hist.push(t - 2.0 * h, (t - 2.0 * h).sin());
            hist.push(t - h, (t - h).sin());
            (hist.derivatives(t, t.sin()).0 - t.cos()).abs()
        };
        let ratio = err(0.01) / err(0.005);
        assert!((ratio - 4.0).abs() < 0.2, "ratio {ratio}");
    }

    /// Truth: a Taylor polynomial of a quadratic is the quadratic.
    #[test]
    fn channel_follows_its_rates() {
        let c = Channel { value: 1.0, rate: 2.0, acc: -4.0, jerk: 0.0 };
        let (x, v, a) = c.at(0.5);
        assert_eq!((x, v, a), (1.0 + 1.0 - 0.5, 0.0, -4.0));
        // and a cubic is its Taylor polynomial: x = t^3 from t = 1.
        let c = Channel { value: 1.0, rate: 3.0, acc: 6.0, jerk: 6.0 };
        let (x, v, a) = c.at(0.5);
        assert!((x - 1.5f64.powi(3)).abs() < 1e-15 && (v - 3.0 * 1.5 * 1.5).abs() < 1e-15 && (a - 9.0).abs() < 1e-15);
    }
}
