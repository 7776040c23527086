//! Tabulated static polars (`airfoil=table`): the CSV reader with line-numbered
//! errors, the derivation of the linear parts the ONERA model needs (lift slope,
//! zero-lift angle, stall angles, Cd0, Cm0, moment slope) and the deviations
//! ΔCz, ΔCm, ΔCd = linear − table, interpolated smoothly and monotonically
//! (Fritsch–Carlson piecewise-cubic Hermite). Safe Rust, no FMI.
//!
//! The algorithm is documented in `docs/polars.md`.

use super::scalar::Scalar;
use std::fmt;
use std::path::Path;

/// A defect of a polar file: which file, which line (1-based, 0 = the file as a whole), why.
#[derive(Clone, Debug, PartialEq)]
pub struct PolarError {
    pub file: String,
    pub line: usize,
    pub reason: String,
}

impl fmt::Display for PolarError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "polar_file {}, line {}: {}", self.file, self.line, self.reason)
        } else {
            write!(f, "polar_file {}: {}", self.file, self.reason)
        }
    }
}

/// The columns a polar file must have, in this order.
pub const HEADER: [&str; 4] = ["alpha_deg", "cl", "cd", "cm"];

/// Fewest rows a polar may have.
pub const MIN_POINTS: usize = 5;

/// Deviation from the fitted line (in CL) up to which a point still counts as attached flow:
/// the larger of an absolute 0.01 and 2 % of |CL|.
pub const ATTACHED_TOLERANCE_ABS: f64 = 0.01;
pub const ATTACHED_TOLERANCE_REL: f64 = 0.02;

/// Half-width of the first attached window around the zero-lift angle, deg.
pub const SEED_HALF_WIDTH_DEG: f64 = 2.0;

/// One monotone piecewise-cubic Hermite interpolant (Fritsch & Carlson 1980).
#[derive(Clone, Debug, PartialEq)]
pub struct Pchip {
    x: Vec<f64>,
    y: Vec<f64>,
    slope: Vec<f64>,
}

impl Pchip {
    /// `x` strictly increasing, at least two points.
    pub fn new(x: &[f64], y: &[f64]) -> Self {
        let n = x.len();
        let secant: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / (x[i + 1] - x[i])).collect();
        let mut slope = vec![0.0; n];
        if n == 2 {
            slope[0] = secant[0];
            slope[1] = secant[0];
        } else {
            for i in 1..n - 1 {
                let (d0, d1) = (secant[i - 1], secant[i]);
                if d0 * d1 > 0.0 {
                    // Weighted harmonic mean (Fritsch–Butland form used by PCHIP).
                    let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
                    let (w1, w2) = (2.0 * h1 + h0, h1 + 2.0 * h0);
                    slope[i] = (w1 + w2) / (w1 / d0 + w2 / d1);
                }
            }
            // One-sided three-point ends, limited to keep monotonicity.
            let end = |h0: f64, h1: f64, d0: f64, d1: f64| {
                let s = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
                if s * d0 <= 0.0 {
                    0.0
                } else if d0 * d1 <= 0.0 && s.abs() > 3.0 * d0.abs() {
                    3.0 * d0
                } else {
                    s
                }
            };
            slope[0] = end(x[1] - x[0], x[2] - x[1], secant[0], secant[1]);
            slope[n - 1] = end(x[n - 1] - x[n - 2], x[n - 2] - x[n - 3], secant[n - 2], secant[n - 3]);
        }
        Self { x: x.to_vec(), y: y.to_vec(), slope }
    }

    /// Value at `t`, clamped to the end values outside the table.
    ///
    /// Derivative (for a dual `t`): the cubic's on its segment; at an interior knot the
    /// knot's slope (the interpolant is C¹ there, both sides agree); at and beyond the
    /// table's ends 0, the derivative of the clamped side.
    pub fn eval<T: Scalar>(&self, t: T) -> T {
        let n = self.x.len();
        let tr = t.re();
        if tr <= self.x[0] {
            return T::cst(self.y[0]);
        }
        if tr >= self.x[n - 1] {
            return T::cst(self.y[n - 1]);
        }
        let i = match self.x.binary_search_by(|p| p.partial_cmp(&tr).unwrap_or(std::cmp::Ordering::Less)) {
            Ok(i) => return T::linearized(self.y[i], self.slope[i], t),
            Err(i) => i - 1,
        };
        let h = self.x[i + 1] - self.x[i];
        let s = (t - self.x[i]) / h;
        let (y0, y1, m0, m1) = (self.y[i], self.y[i + 1], self.slope[i] * h, self.slope[i + 1] * h);
        let s2 = s * s;
        let s3 = s2 * s;
        (s3 * 2.0 - s2 * 3.0 + 1.0) * y0 + (s3 - s2 * 2.0 + s) * m0 + (s3 * (-2.0) + s2 * 3.0) * y1 + (s3 - s2) * m1
    }
}

/// The linear parts the ONERA model needs, derived from a polar (or given by the user).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearParts {
    /// ∂CzL/∂α, per degree.
    pub lift_slope_per_deg: f64,
    /// α at CzL = 0, deg.
    pub zero_lift_deg: f64,
    /// Static stall angles: the ends of the attached range, deg (upper > lower).
    pub stall_upper_deg: f64,
    pub stall_lower_deg: f64,
    /// CdL: the drag at the zero-lift angle.
    pub cd0: f64,
    /// CmL = cm0 + cm_slope (α − α0): fitted over the attached range.
    pub cm0: f64,
    pub cm_slope_per_deg: f64,
}

/// A static polar, ready for evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct Polar {
    pub file: String,
    pub alpha_deg: Vec<f64>,
    pub cl: Vec<f64>,
    pub cd: Vec<f64>,
    pub cm: Vec<f64>,
    pub linear: LinearParts,
    cl_interp: Pchip,
    cd_interp: Pchip,
    cm_interp: Pchip,
}

/// The deviations of the table from its linear parts at one angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deviations<T = f64> {
    pub delta_cz: T,
    pub delta_cm: T,
    pub delta_cd: T,
    /// true when the angle was outside the table and clamped to its end.
    pub clamped: bool,
}

impl Polar {
    /// Reads a polar file.
    pub fn read(path: &Path) -> Result<Polar, PolarError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| PolarError { file: file.clone(), line: 0, reason: format!("cannot be read: {e}") })?;
        Self::parse(&text, &file)
    }

    /// Parses CSV text (`file` names it in errors).
    pub fn parse(text: &str, file: &str) -> Result<Polar, PolarError> {
        let err = |line: usize, reason: String| PolarError { file: file.to_string(), line, reason };
        let mut header_seen = false;
        let (mut a, mut cl, mut cd, mut cm) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut last_line = 0;
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            let content = raw.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            let fields: Vec<&str> = content.split(',').map(str::trim).collect();
            if !header_seen {
                if fields != HEADER {
                    return Err(err(line, format!("the header must be `{}`, found `{content}`", HEADER.join(","))));
                }
                header_seen = true;
                continue;
            }
            if fields.len() != 4 {
                return Err(err(line, format!("{} values, expected 4 (alpha_deg,cl,cd,cm)", fields.len())));
            }
            let mut row = [0.0; 4];
            for (j, f) in fields.iter().enumerate() {
                let x: f64 = f.parse().map_err(|_| err(line, format!("{} = `{f}` is not a number", HEADER[j])))?;
                if !x.is_finite() {
                    return Err(err(line, format!("{} = {f} is not finite", HEADER[j])));
                }
                row[j] = x;
            }
            if row[0].abs() > 180.0 {
                return Err(err(line, format!("alpha_deg = {} is outside -180..180", row[0])));
            }
            if let Some(&prev) = a.last() {
                if row[0] <= prev {
                    return Err(err(line, format!("alpha_deg = {} does not increase (previous {prev}): angles must be strictly increasing", row[0])));
                }
            }
            a.push(row[0]);
            cl.push(row[1]);
            cd.push(row[2]);
            cm.push(row[3]);
            last_line = line;
        }
        if !header_seen {
            return Err(err(0, format!("no header line `{}`", HEADER.join(","))));
        }
        if a.len() < MIN_POINTS {
            return Err(err(last_line, format!("{} data rows; at least {MIN_POINTS} are needed", a.len())));
        }
        Self::from_rows(file, a, cl, cd, cm)
    }

    /// A polar from its rows (angles strictly increasing, values finite, as `parse`
    /// checks); the linear parts are derived here, so the same rows always give the
    /// same polar (FMU states store the rows, not the derived values).
    pub fn from_rows(file: &str, a: Vec<f64>, cl: Vec<f64>, cd: Vec<f64>, cm: Vec<f64>) -> Result<Polar, PolarError> {
        let err = |reason: String| PolarError { file: file.to_string(), line: 0, reason };
        let n = a.len();
        if n < MIN_POINTS || cl.len() != n || cd.len() != n || cm.len() != n {
            return Err(err(format!("{n} data rows; at least {MIN_POINTS} are needed")));
        }
        if a.windows(2).any(|w| !(w[1] > w[0])) || [&a, &cl, &cd, &cm].iter().any(|c| c.iter().any(|x| !x.is_finite())) {
            return Err(err("angles must be strictly increasing and every value finite".into()));
        }
        let linear = derive_linear_parts(&a, &cl, &cd, &cm).map_err(err)?;
        Ok(Polar {
            file: file.to_string(),
            cl_interp: Pchip::new(&a, &cl),
            cd_interp: Pchip::new(&a, &cd),
            cm_interp: Pchip::new(&a, &cm),
            alpha_deg: a,
            cl,
            cd,
            cm,
            linear,
        })
    }

    /// Replaces the fitted lift slope and zero-lift angle by user-given ones.
    pub fn with_lift_line(mut self, slope_per_deg: f64, zero_lift_deg: f64) -> Self {
        self.linear.lift_slope_per_deg = slope_per_deg;
        self.linear.zero_lift_deg = zero_lift_deg;
        self
    }

    /// Table values (cl, cd, cm) at `alpha_deg`, clamped to the table's range.
    pub fn coefficients<T: Scalar>(&self, alpha_deg: T) -> (T, T, T) {
        (self.cl_interp.eval(alpha_deg), self.cd_interp.eval(alpha_deg), self.cm_interp.eval(alpha_deg))
    }

    /// The linear parts at `alpha_deg`: (CzL, CdL, CmL).
    pub fn linear_at<T: Scalar>(&self, alpha_deg: T) -> (T, T, T) {
        let l = &self.linear;
        let d = alpha_deg - l.zero_lift_deg;
        (d * l.lift_slope_per_deg, T::cst(l.cd0), d * l.cm_slope_per_deg + l.cm0)
    }

    /// ΔCz, ΔCm, ΔCd = linear − table at `alpha_deg`, everywhere (inside the attached
    /// range they are the fit's residuals, within the tolerance): continuous in α, so the
    /// quasi-static limit reproduces the table exactly.
    pub fn deviations<T: Scalar>(&self, alpha_deg: T) -> Deviations<T> {
        let n = self.alpha_deg.len();
        let clamped = alpha_deg.re() < self.alpha_deg[0] || alpha_deg.re() > self.alpha_deg[n - 1];
        let (czl, cdl, cml) = self.linear_at(alpha_deg);
        let (cl, cd, cm) = self.coefficients(alpha_deg);
        Deviations { delta_cz: czl - cl, delta_cm: cml - cm, delta_cd: cdl - cd, clamped }
    }
}

/// Least-squares line y = c0 + c1 x over the points `idx`.
fn fit_line(x: &[f64], y: &[f64], lo: usize, hi: usize) -> (f64, f64) {
    let n = (hi - lo + 1) as f64;
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for i in lo..=hi {
        sx += x[i];
        sy += y[i];
        sxx += x[i] * x[i];
        sxy += x[i] * y[i];
    }
    let den = n * sxx - sx * sx;
    if den.abs() < 1e-300 {
        return (sy / n, 0.0);
    }
    let c1 = (n * sxy - sx * sy) / den;
    (((sy - c1 * sx) / n), c1)
}

/// The documented algorithm (docs/polars.md):
/// 1. α0: the zero crossing of cl nearest to α = 0 (linear between the two rows).
/// 2. Seed window: rows within ±2° of α0 (at least the three nearest rows).
/// 3. Grow the window one row at a time, on the side whose next row deviates least from
///    the current least-squares line, while that deviation ≤ max(0.01, 2 % |cl|); refit.
/// 4. Lift slope and α0 from the final fit; stall angles = the window's ends;
///    Cd0 = cd at α0; Cm0 and the moment slope fitted over the window.
pub fn derive_linear_parts(a: &[f64], cl: &[f64], cd: &[f64], cm: &[f64]) -> Result<LinearParts, String> {
    let n = a.len();
    let mut crossing: Option<(f64, usize)> = None;
    for i in 0..n - 1 {
        if cl[i] == 0.0 || cl[i] * cl[i + 1] < 0.0 {
            let x0 = if cl[i] == 0.0 { a[i] } else { a[i] - cl[i] * (a[i + 1] - a[i]) / (cl[i + 1] - cl[i]) };
            if crossing.is_none_or(|(c, _)| x0.abs() < c.abs()) {
                crossing = Some((x0, i));
            }
        }
    }
    if cl[n - 1] == 0.0 && crossing.is_none() {
        crossing = Some((a[n - 1], n - 1));
    }
    let (alpha0, i0) = crossing.ok_or("no attached range: cl never crosses zero".to_string())?;
    // Seed.
    let mut lo = i0;
    let mut hi = (i0 + 1).min(n - 1);
    while lo > 0 && a[lo - 1] >= alpha0 - SEED_HALF_WIDTH_DEG {
        lo -= 1;
    }
    while hi + 1 < n && a[hi + 1] <= alpha0 + SEED_HALF_WIDTH_DEG {
        hi += 1;
    }
    while hi - lo + 1 < 3 {
        if lo > 0 && (hi + 1 >= n || alpha0 - a[lo - 1] < a[hi + 1] - alpha0) {
            lo -= 1;
        } else if hi + 1 < n {
            hi += 1;
        } else {
            break;
        }
    }
    let tolerance = |y: f64| ATTACHED_TOLERANCE_ABS.max(ATTACHED_TOLERANCE_REL * y.abs());
    let (mut c0, mut c1) = fit_line(a, cl, lo, hi);
    let seed_ok = (lo..=hi).all(|i| (cl[i] - c0 - c1 * a[i]).abs() <= tolerance(cl[i]));
    if !seed_ok || c1 <= 0.0 {
        return Err(format!(
            "no attached range: the rows within {SEED_HALF_WIDTH_DEG} deg of the zero-lift angle {alpha0:.3} deg are not on a rising line"
        ));
    }
    loop {
        let dev = |i: usize| (cl[i] - c0 - c1 * a[i]).abs();
        let down = (lo > 0).then(|| (dev(lo - 1), lo - 1)).filter(|(d, i)| *d <= tolerance(cl[*i]));
        let up = (hi + 1 < n).then(|| (dev(hi + 1), hi + 1)).filter(|(d, i)| *d <= tolerance(cl[*i]));
        match (down, up) {
            (None, None) => break,
            (Some(_), None) => lo -= 1,
            (None, Some(_)) => hi += 1,
            (Some((dd, _)), Some((du, _))) => {
                if dd <= du {
                    lo -= 1
                } else {
                    hi += 1
                }
            }
        }
        let f = fit_line(a, cl, lo, hi);
        c0 = f.0;
        c1 = f.1;
    }
    let zero_lift_deg = -c0 / c1;
    let (m0, m1) = fit_line(a, cm, lo, hi);
    let cd0 = Pchip::new(a, cd).eval(zero_lift_deg);
    Ok(LinearParts {
        lift_slope_per_deg: c1,
        zero_lift_deg,
        stall_upper_deg: a[hi],
        stall_lower_deg: a[lo],
        cd0,
        cm0: m0 + m1 * zero_lift_deg,
        cm_slope_per_deg: m1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(rows: &[(f64, f64, f64, f64)]) -> String {
        let mut s = String::from("# test polar\nalpha_deg,cl,cd,cm\n");
        for r in rows {
            s += &format!("{},{},{},{}\n", r.0, r.1, r.2, r.3);
        }
        s
    }

    /// A polar that is linear, cl = 0.1 (α + 2), up to ±10° and flat beyond.
    fn cambered() -> Vec<(f64, f64, f64, f64)> {
        (-20..=20)
            .map(|k| {
                let a = k as f64;
                let cl = if a > 10.0 {
                    1.2 - 0.02 * (a - 10.0)
                } else if a < -14.0 {
                    -1.2
                } else {
                    0.1 * (a + 2.0)
                };
                (a, cl, 0.01 + 0.001 * a * a, -0.05 + 0.001 * a)
            })
            .collect()
    }

    /// Truth: the line the polar was built from.
    #[test]
    fn linear_parts_of_a_known_polar() {
        let p = Polar::parse(&table(&cambered()), "t.csv").unwrap();
        let l = p.linear;
        assert!((l.lift_slope_per_deg - 0.1).abs() < 1e-12, "{l:?}");
        assert!((l.zero_lift_deg + 2.0).abs() < 1e-10);
        assert_eq!((l.stall_lower_deg, l.stall_upper_deg), (-14.0, 10.0));
        assert!((l.cd0 - (0.01 + 0.004)).abs() < 1e-12);
        assert!((l.cm_slope_per_deg - 0.001).abs() < 1e-12 && (l.cm0 - (-0.052)).abs() < 1e-12);
        let d = p.deviations(15.0);
        assert!((d.delta_cz - (0.1 * 17.0 - 1.1)).abs() < 1e-12);
        assert!(p.deviations(5.0).delta_cz.abs() < 1e-12);
        assert!(p.deviations(25.0).clamped);
    }

    /// Truth: PCHIP reproduces the data, is monotone between monotone data, and is
    /// exact for a straight line.
    #[test]
    fn pchip_is_monotone_and_interpolates() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [0.0, 0.1, 2.0, 2.05, 2.1];
        let p = Pchip::new(&x, &y);
        for (xi, yi) in x.iter().zip(&y) {
            assert_eq!(p.eval(*xi), *yi);
        }
        let mut prev = -1.0;
        for k in 0..=400 {
            let v = p.eval(k as f64 / 100.0);
            assert!(v >= prev - 1e-15, "not monotone at {k}");
            prev = v;
        }
        let line = Pchip::new(&x, &[1.0, 3.0, 5.0, 7.0, 9.0]);
        assert!((line.eval(2.7) - 6.4).abs() < 1e-12);
    }

    /// Truth: each defect named in the issue, with the line it is on.
    #[test]
    fn defects_name_file_and_line() {
        let cases: [(&str, usize, &str); 7] = [
            ("alpha,cl,cd,cm\n0,0,0,0\n", 1, "header"),
            ("alpha_deg,cl,cd,cm\n0,0,0.01,0\n1,x,0.01,0\n", 3, "not a number"),
            ("alpha_deg,cl,cd,cm\n0,0,0.01,0\n1,inf,0.01,0\n", 3, "not finite"),
            ("alpha_deg,cl,cd,cm\n0,0,0.01,0\n1,0.1,0.01,0\n1,0.1,0.01,0\n", 4, "strictly increasing"),
            ("alpha_deg,cl,cd,cm\n0,0,0.01,0\n1,0.1,0.01,0\n", 3, "at least"),
            ("alpha_deg,cl,cd,cm\n0,0.5,0.01,0\n1,0.6,0.01,0\n2,0.7,0.01,0\n3,0.8,0.01,0\n4,0.9,0.01,0\n", 0, "never crosses zero"),
            ("alpha_deg,cl,cd\n", 1, "header"),
        ];
        for (text, line, reason) in cases {
            let e = Polar::parse(text, "bad.csv").unwrap_err();
            assert_eq!(e.line, line, "{e}");
            assert!(e.reason.contains(reason), "{e}");
            assert!(e.to_string().contains("bad.csv"));
        }
        let e = Polar::read(Path::new("/no/such/polar.csv")).unwrap_err();
        assert!(e.to_string().contains("/no/such/polar.csv") && e.reason.contains("cannot be read"));
    }
}
