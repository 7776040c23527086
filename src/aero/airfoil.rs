//! Static airfoil data of the paper's Appendix, in degrees: NACA 0012 (Appendix I,
//! analytic and Mach-dependent, with its stall deltas ΔCz, ΔCm, ΔCd) and NACA 23010
//! (Appendix II, linear, attached flow only).
//!
//! Appendix I is written for θ ≥ θd only. It is extended to negative angles by the
//! symmetry of a symmetric section: ΔCz and ΔCm odd, ΔCd even. ΔCd (Eq. A6) is held at
//! its θmax value beyond θmax = 25 deg, where its power law stops being defined.

use super::coefficients::MachFactors;
use super::scalar::Scalar;
use super::{AeroConfig, AirfoilKind};

/// Eq. A5: NACA 0012 linear (zero-lift) drag coefficient Cd0 = CdL.
pub const NACA0012_DRAG_LINEAR: f64 = 0.008;
/// Eq. A6: NACA 0012 drag coefficient reached at θmax, the 0.30 of (Cd0 − 0.30).
pub const NACA0012_DRAG_AT_THETA_MAX: f64 = 0.30;
/// Eq. A6: θmax = 25 deg, the end of the drag power law.
pub const NACA0012_THETA_MAX_DEG: f64 = 25.0;

/// Eq. A7: NACA 23010 lift-curve slope, per degree of effective angle.
pub const NACA23010_LIFT_SLOPE_PER_DEG: f64 = 0.11831;
/// Eq. A8: NACA 23010 moment-curve slope about the quarter chord, per degree.
pub const NACA23010_MOMENT_SLOPE_PER_DEG: f64 = 0.001666;
/// NACA 23010 drag coefficient (Appendix II gives none). Choice: the paper's own
/// linear drag Cd0 = 0.008 of the NACA 0012 (Eq. A5), a section of similar thickness,
/// at similar Reynolds number; documented in `docs/models.md`.
pub const NACA23010_DRAG_LINEAR: f64 = 0.008;
/// NACA 23010 attached-flow limit |α_eff| (deg), used both as its static stall angle θd
/// (the `stalled` flag) and as the edge of the credible range of the linear data.
/// Choice (see `docs/models.md`): the linear law CzL = 0.11831 θ reaches CLmax ≈ 1.2,
/// typical of the 23010 at M ≈ 0.4, at about 10 deg; the paper's Fig. 4 cases stay
/// within ±5.3 deg.
pub const NACA23010_ATTACHED_LIMIT_DEG: f64 = 10.0;

/// The linear static coefficients at one effective angle (Eqs. A1, A3, A5 / A7, A8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearCoefficients<T = f64> {
    /// CzL, linear lift extrapolated into stall.
    pub lift: T,
    /// CmL, linear quarter-chord moment extrapolated into stall.
    pub moment: T,
    /// CdL, linear drag extrapolated into stall.
    pub drag: T,
}

/// The stall deltas ΔCz, ΔCm, ΔCd at one effective angle (Eqs. A2, A4, A6):
/// the static polar is Cz = CzL − ΔCz, Cm = CmL − ΔCm, Cd = CdL − ΔCd.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StallDeltas<T = f64> {
    pub lift: T,
    pub moment: T,
    pub drag: T,
}

impl<T: Scalar> StallDeltas<T> {
    /// No stall: ΔCz = ΔCm = ΔCd = 0 (the `Default` of `f64` deltas).
    #[inline(always)]
    pub fn zero() -> Self {
        Self { lift: T::cst(0.0), moment: T::cst(0.0), drag: T::cst(0.0) }
    }
}

/// The Mach-dependent constants of one airfoil at one Mach number, computed once per
/// evaluation; angles in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticAirfoil<T = f64> {
    pub kind: AirfoilKind,
    pub mach: T,
    /// ∂CzL/∂θ per degree: p0 of Eq. A1 (NACA 0012) or 0.11831 (Eq. A7).
    pub lift_slope_per_deg: T,
    /// d(∂CzL/∂θ)/dM per degree, for the Eq. 17 realization in time-varying Mach.
    pub lift_slope_per_deg_dmach: T,
    /// ∂CmL/∂θ per degree: 0 (Eq. A3) or 0.001666 (Eq. A8).
    pub moment_slope_per_deg: T,
    /// CdL: Cd0 (Eq. A5) or the documented 23010 constant.
    pub drag_linear: T,
    /// Static stall angle θd (deg): 15(1 − M²) below Eq. A2, or the 23010 limit; for a
    /// table, the upper end of its attached range.
    pub stall_angle_deg: T,
    /// The lower end of the attached range (deg): −θd for the symmetric data.
    pub stall_lower_deg: T,
    /// Zero-lift angle α0 (deg) of CzL = slope (α − α0): 0 except for tables.
    pub zero_lift_deg: T,
    /// CmL at α0: 0 except for tables.
    pub moment_at_zero_lift: T,
    /// The angles the data cover (deg): everything for the analytic data.
    pub data_range_deg: (f64, f64),
    /// Eq. A2: p1 = 0.1 M⁴.
    lift_post_stall_slope_per_deg: T,
    /// Eq. A2: c1 = 0.7(1 − M).
    lift_stall_scale: T,
    /// Eq. A2: h1 = −0.5 + (1.5 − M) M².
    lift_stall_rate_per_deg: T,
}

impl<T: Scalar> StaticAirfoil<T> {
    /// The constants of `kind` at Mach number `mach` (0 ≤ M < 1).
    #[inline]
    pub fn at_mach(kind: AirfoilKind, mach: T) -> Self {
        Self::from_factors(kind, &MachFactors::new(mach))
    }

    #[inline]
    pub fn from_factors(kind: AirfoilKind, f: &MachFactors<T>) -> Self {
        let mach = f.mach;
        match kind {
            AirfoilKind::Naca0012 => {
                let m2 = f.mach_sq;
                let m4 = m2 * m2;
                let m8 = m4 * m4;
                // Eq. A1: p0 = 0.10 (1 − M⁸) / √(1 − M²).
                let p0 = (T::cst(1.0) - m8) * 0.10 * f.inv_beta;
                // dp0/dM = 0.1 [−8M⁷ + (1 − M⁸) M/(1 − M²)] / √(1 − M²)
                let dp0_dmach =
                    (m4 * (-8.0) * m2 * mach + (T::cst(1.0) - m8) * mach * f.inv_beta * f.inv_beta) * 0.10 * f.inv_beta;
                Self {
                    kind,
                    mach,
                    lift_slope_per_deg: p0,
                    lift_slope_per_deg_dmach: dp0_dmach,
                    moment_slope_per_deg: T::cst(0.0),
                    drag_linear: T::cst(NACA0012_DRAG_LINEAR),
                    stall_angle_deg: naca0012_stall_angle_deg(mach),
                    stall_lower_deg: -naca0012_stall_angle_deg(mach),
                    zero_lift_deg: T::cst(0.0),
                    moment_at_zero_lift: T::cst(0.0),
                    data_range_deg: (f64::NEG_INFINITY, f64::INFINITY),
                    lift_post_stall_slope_per_deg: m4 * 0.1,
                    lift_stall_scale: (T::cst(1.0) - mach) * 0.7,
                    lift_stall_rate_per_deg: (T::cst(1.5) - mach) * m2 + (-0.5),
                }
            }
            AirfoilKind::Naca23010 => Self {
                kind,
                mach,
                lift_slope_per_deg: T::cst(NACA23010_LIFT_SLOPE_PER_DEG),
                lift_slope_per_deg_dmach: T::cst(0.0),
                moment_slope_per_deg: T::cst(NACA23010_MOMENT_SLOPE_PER_DEG),
                drag_linear: T::cst(NACA23010_DRAG_LINEAR),
                stall_angle_deg: T::cst(NACA23010_ATTACHED_LIMIT_DEG),
                stall_lower_deg: T::cst(-NACA23010_ATTACHED_LIMIT_DEG),
                zero_lift_deg: T::cst(0.0),
                moment_at_zero_lift: T::cst(0.0),
                data_range_deg: (-NACA23010_ATTACHED_LIMIT_DEG, NACA23010_ATTACHED_LIMIT_DEG),
                lift_post_stall_slope_per_deg: T::cst(0.0),
                lift_stall_scale: T::cst(0.0),
                lift_stall_rate_per_deg: T::cst(0.0),
            },
            // Without its polar (not loaded yet) a table has no data: zero everything;
            // `AeroConfig::validate` refuses that configuration.
            AirfoilKind::Table => Self::from_table(None, mach),
        }
    }

    /// The constants of the airfoil `cfg` describes, at the Mach number of `f`.
    #[inline]
    pub fn for_config(cfg: &AeroConfig, f: &MachFactors<T>) -> Self {
        match cfg.airfoil {
            AirfoilKind::Table => Self::from_table(cfg.polar.as_deref(), f.mach),
            kind => Self::from_factors(kind, f),
        }
    }

    /// A tabulated polar's linear parts (one Mach number: the table's; see docs/polars.md).
    fn from_table(polar: Option<&crate::aero::polar::Polar>, mach: T) -> Self {
        let (slope, alpha0, upper, lower, cd0, cm0, cm_slope, range) = match polar {
            Some(p) => {
                let l = &p.linear;
                let n = p.alpha_deg.len();
                (
                    l.lift_slope_per_deg,
                    l.zero_lift_deg,
                    l.stall_upper_deg,
                    l.stall_lower_deg,
                    l.cd0,
                    l.cm0,
                    l.cm_slope_per_deg,
                    (p.alpha_deg[0], p.alpha_deg[n - 1]),
                )
            }
            None => (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0)),
        };
        Self {
            kind: AirfoilKind::Table,
            mach,
            lift_slope_per_deg: T::cst(slope),
            lift_slope_per_deg_dmach: T::cst(0.0),
            moment_slope_per_deg: T::cst(cm_slope),
            drag_linear: T::cst(cd0),
            stall_angle_deg: T::cst(upper),
            stall_lower_deg: T::cst(lower),
            zero_lift_deg: T::cst(alpha0),
            moment_at_zero_lift: T::cst(cm0),
            data_range_deg: range,
            lift_post_stall_slope_per_deg: T::cst(0.0),
            lift_stall_scale: T::cst(0.0),
            lift_stall_rate_per_deg: T::cst(0.0),
        }
    }

    /// CzL, CmL, CdL at effective angle `alpha_deg` (Eqs. A1, A3, A5 or A7, A8; for a
    /// table, its fitted lines through the zero-lift angle).
    #[inline]
    pub fn linear(&self, alpha_deg: T) -> LinearCoefficients<T> {
        let from_zero_lift = alpha_deg - self.zero_lift_deg;
        LinearCoefficients {
            lift: self.lift_slope_per_deg * from_zero_lift,
            moment: self.moment_at_zero_lift + self.moment_slope_per_deg * from_zero_lift,
            drag: self.drag_linear,
        }
    }

    /// `stalled`: α_eff at or beyond the static stall angles (|α_eff| ≥ θd(M) for the
    /// symmetric data).
    #[inline]
    pub fn is_stalled(&self, alpha_deg: T) -> bool {
        let alpha_deg = alpha_deg.re();
        alpha_deg >= self.stall_angle_deg.re() || alpha_deg <= self.stall_lower_deg.re()
    }

    /// true where the data are used outside the range where they are credible: the
    /// NACA 23010 linear data past [`NACA23010_ATTACHED_LIMIT_DEG`], a table beyond its
    /// angles (where it is clamped).
    #[inline]
    pub fn outside_credible_range(&self, alpha_deg: T) -> bool {
        let alpha_deg = alpha_deg.re();
        alpha_deg < self.data_range_deg.0 || alpha_deg > self.data_range_deg.1
    }

    /// ΔCz, ΔCm, ΔCd at effective angle `alpha_deg` (Eqs. A2, A4, A6; zero below θd and
    /// for the linear NACA 23010). Negative angles by symmetry: ΔCz, ΔCm odd, ΔCd even.
    /// The transcendental Mach terms of A4 and A6 are evaluated here, once; a driver that
    /// keeps them per Mach number ([`super::mach_cache::MachCache`]) calls
    /// [`StaticAirfoil::stall_deltas_with`].
    #[inline]
    pub fn stall_deltas(&self, alpha_deg: T) -> StallDeltas<T> {
        if !self.is_stalled_naca0012(alpha_deg) {
            return StallDeltas::zero();
        }
        self.stall_deltas_with(alpha_deg, &StallMachTerms::at_mach(self.mach))
    }

    /// The stall margin of the `stalled` flag, in degrees: max(α − θ_upper, θ_lower − α),
    /// ≥ 0 exactly where [`StaticAirfoil::is_stalled`] is true (|α| − θd for the symmetric
    /// data). Continuous in α and in the Mach number: the event indicator of Model Exchange.
    #[inline]
    pub fn stall_margin_deg(&self, alpha_deg: f64) -> f64 {
        (alpha_deg - self.stall_angle_deg.re()).max(self.stall_lower_deg.re() - alpha_deg)
    }

    /// true where Appendix I's stall deltas are non-zero: NACA 0012 data, |α| ≥ θd.
    #[inline]
    pub fn is_stalled_naca0012(&self, alpha_deg: T) -> bool {
        self.kind == AirfoilKind::Naca0012 && alpha_deg.re().abs() >= self.stall_angle_deg.re()
    }

    /// [`StaticAirfoil::stall_deltas`] with the Mach-only terms `t` (of this Mach number)
    /// given. exp(x) − 1 rather than exp_m1 (three times dearer): near θd, where the two
    /// differ, the term itself is below 1e-3 and the absolute difference below 1e-16.
    #[inline]
    pub fn stall_deltas_with(&self, alpha_deg: T, t: &StallMachTerms<T>) -> StallDeltas<T> {
        let theta_deg = alpha_deg.abs();
        if self.kind != AirfoilKind::Naca0012 || theta_deg.re().is_nan() || theta_deg.re() < self.stall_angle_deg.re() {
            return StallDeltas::zero();
        }
        self.stalled_branch_deltas(alpha_deg, t)
    }

    /// The stalled branch of Eqs. A2, A4, A6 at `alpha_deg`, without the test |α| ≥ θd
    /// that selects it: [`StaticAirfoil::stall_deltas_with`] beyond θd, and its smooth
    /// continuation a little below θd. Model Exchange evaluates it while the branch is
    /// frozen at "stalled" between events (`docs/model-exchange.md`); all three deltas are
    /// 0 at θd on both branches, so the continuation is continuous there.
    #[inline]
    pub fn stalled_branch_deltas(&self, alpha_deg: T, t: &StallMachTerms<T>) -> StallDeltas<T> {
        let theta_deg = alpha_deg.abs();
        let beyond_stall_deg = theta_deg - self.stall_angle_deg;
        // Eq. A2: ΔCz = (p0 − p1)(θ − θd) − c1 {exp[h1(θ − θd)] − 1}.
        let delta_lift = (self.lift_slope_per_deg - self.lift_post_stall_slope_per_deg) * beyond_stall_deg
            - self.lift_stall_scale * ((self.lift_stall_rate_per_deg * beyond_stall_deg).exp() - 1.0);
        // Eq. A4: ΔCm = c2 {exp[h2(θ − θd)] − 1}.
        let delta_moment = t.moment_scale * ((t.moment_rate_per_deg * beyond_stall_deg).exp() - 1.0);
        // Eq. A6: ΔCd = (Cd0 − 0.30){1 − [(θmax − θ)/(θmax − θd)]^u}, held at its θmax value,
        // (Cd0 − 0.30), for θ ≥ θmax.
        let drag_span = NACA0012_DRAG_LINEAR - NACA0012_DRAG_AT_THETA_MAX;
        let delta_drag = if theta_deg.re() >= NACA0012_THETA_MAX_DEG {
            T::cst(drag_span)
        } else {
            let fraction = (T::cst(NACA0012_THETA_MAX_DEG) - theta_deg) * t.inv_drag_span_deg;
            // fraction^u as exp(u ln fraction): fraction ∈ (0, 1], half the cost of powf.
            (T::cst(1.0) - (t.drag_exponent * fraction.ln()).exp()) * drag_span
        };
        let sign = if alpha_deg.re() < 0.0 { -1.0 } else { 1.0 };
        StallDeltas { lift: delta_lift * sign, moment: delta_moment * sign, drag: delta_drag }
    }
}

/// Eq. A2 below: the NACA 0012 static stall angle θd = 15 (1 − M²), deg.
#[inline]
pub fn naca0012_stall_angle_deg<T: Scalar>(mach: T) -> T {
    (T::cst(1.0) - mach * mach) * 15.0
}

/// The Mach-only factors of the NACA 0012 stall deltas (Eqs. A4, A6): two arctangents
/// and an exponential, the same at every angle of one Mach number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StallMachTerms<T = f64> {
    /// Eq. A4: c2 = −0.09 − 0.08 exp[−30(M − 0.6)²].
    pub moment_scale: T,
    /// Eq. A4: h2 = −0.4 − 0.21 atan[22(0.45 − M)], per degree.
    pub moment_rate_per_deg: T,
    /// Eq. A6: u = (θmax − θd)/(θMach − θd), θMach = 18 − 2 atan(4M) (atan in radians,
    /// giving degrees).
    pub drag_exponent: T,
    /// Eq. A6: 1/(θmax − θd), per degree.
    pub inv_drag_span_deg: T,
}

impl<T: Scalar> StallMachTerms<T> {
    #[inline]
    pub fn at_mach(mach: T) -> Self {
        let theta_d = naca0012_stall_angle_deg(mach);
        let theta_mach_deg = T::cst(18.0) - (mach * 4.0).atan() * 2.0;
        Self {
            moment_scale: T::cst(-0.09) - ((mach - 0.6) * (-30.0) * (mach - 0.6)).exp() * 0.08,
            moment_rate_per_deg: T::cst(-0.4) - ((T::cst(0.45) - mach) * 22.0).atan() * 0.21,
            drag_exponent: (T::cst(NACA0012_THETA_MAX_DEG) - theta_d) / (theta_mach_deg - theta_d),
            inv_drag_span_deg: T::cst(1.0) / (T::cst(NACA0012_THETA_MAX_DEG) - theta_d),
        }
    }
}
