//! The number type the aerodynamics is written in: [`Scalar`], implemented for `f64` (the
//! values the FMU computes) and for [`num_dual::Dual64`] (a value and one directional
//! derivative, for [`super::derivatives`]). The equations are written once, generic over
//! `T: Scalar`; with `T = f64` every method below is the `f64` operation itself, so the
//! generic code performs the same floating-point operations in the same order as a
//! hand-written `f64` version and its results are bit-identical to it.
//!
//! Conventions the generic code keeps so that this holds:
//! - constants enter on the right of a product or sum (`x * c`, `x + c`: IEEE addition
//!   and multiplication are commutative, so `c * x` and `x * c` are the same bits), or
//!   through [`Scalar::cst`] where they stand left of `−` or `/`;
//! - products keep their left-to-right grouping: `c · a · b` = `(c·a)·b` becomes
//!   `a * c * b`, never `c * (a * b)`;
//! - branches (the stall angle, |α|, table segments, clamping) are chosen on
//!   [`Scalar::re`], the value: a dual number follows the branch its value takes, and its
//!   derivative is the one-sided derivative of that branch (see `derivatives.rs`).

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A real number, or a real number carrying derivatives: what the aerodynamics computes in.
pub trait Scalar:
    Copy
    + Debug
    + PartialEq
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (zero derivative).
    fn cst(value: f64) -> Self;
    /// The value (the real part of a dual number). Branches are chosen on it.
    fn re(self) -> f64;
    /// `value`, with the derivative `slope` times that of `arg`: a function known at one
    /// point by its value and slope (a table interpolant at a knot). For `f64`: `value`.
    fn linearized(value: f64, slope: f64, arg: Self) -> Self;
    fn sqrt(self) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn atan(self) -> Self;
    fn powf(self, exponent: f64) -> Self;
    /// |x|. Dual numbers: derivative ∓ that of x by the sign bit of the value (+ at +0).
    fn abs(self) -> Self;
}

impl Scalar for f64 {
    #[inline(always)]
    fn cst(value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self
    }
    #[inline(always)]
    fn linearized(value: f64, _slope: f64, _arg: Self) -> Self {
        value
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        // The same bits either way (`super::exp_glibc`); inlined where FMA is an instruction.
        #[cfg(target_feature = "fma")]
        return super::exp_glibc::exp(self);
        #[cfg(not(target_feature = "fma"))]
        f64::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        f64::atan(self)
    }
    #[inline(always)]
    fn powf(self, exponent: f64) -> Self {
        f64::powf(self, exponent)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
}

/// Forward-mode: value and one directional derivative. The chain rules of the
/// transcendental functions are num-dual's.
pub type Dual = num_dual::Dual64;

impl Scalar for Dual {
    #[inline]
    fn cst(value: f64) -> Self {
        Dual::from_re(value)
    }
    #[inline]
    fn re(self) -> f64 {
        self.re
    }
    #[inline]
    fn linearized(value: f64, slope: f64, arg: Self) -> Self {
        Dual::new(value, slope * arg.eps)
    }
    #[inline]
    fn sqrt(self) -> Self {
        num_dual::DualNum::sqrt(&self)
    }
    #[inline]
    fn exp(self) -> Self {
        num_dual::DualNum::exp(&self)
    }
    #[inline]
    fn ln(self) -> Self {
        num_dual::DualNum::ln(&self)
    }
    #[inline]
    fn atan(self) -> Self {
        num_dual::DualNum::atan(&self)
    }
    #[inline]
    fn powf(self, exponent: f64) -> Self {
        num_dual::DualNum::powf(&self, exponent)
    }
    #[inline]
    fn abs(self) -> Self {
        if self.re.is_sign_negative() {
            -self
        } else {
            self
        }
    }
}
