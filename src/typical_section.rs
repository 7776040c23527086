//! The 2-DOF typical section of Laxman & Venkatesan (2007), Eq. 24, in plunge h (down) and
//! twist ϕ (nose up): its structural data, state space and exact propagator. Safe Rust, no
//! FMI: the AirfoilSection FMU (`models::airfoil_section`) is an adapter over it.
//!
//! Equations (Eq. 24 with optional viscous damping, which the paper does not have):
//!
//! ```text
//!   m ḧ  + Sϕ ϕ̈ + c_h ḣ + K_h h = −L          Sϕ = m · cg_offset · 2b
//!   Sϕ ḧ + Iϕ ϕ̈ + c_ϕ ϕ̇ + K_ϕ ϕ =  M          (M about the elastic axis)
//! ```
//!
//! Integrator: the system is linear with constant coefficients, so it is propagated
//! *exactly*. Over a step the loads follow the Taylor polynomial the host gives them
//! (value, and the derivatives of orders 1 and 2 set with fmi2SetRealInputDerivatives;
//! none set = held), and the exponential of the augmented matrix
//! `[[A, B, 0, 0], [0, 0, I, 0], [0, 0, 0, I], [0, 0, 0, 0]]·Δt` gives
//! `x(Δt) = Φ x + Γ0 u + Γ1 u̇ + Γ2 ü` with no truncation error (scaling and squaring
//! of a Taylor series, panic-free). After a step the inputs have advanced along their
//! polynomial to the step's end and the derivatives are consumed.

use nalgebra::{Matrix2, Matrix4, SMatrix, Vector2, Vector4};

/// A section whose data cannot describe a physical system: the message names the
/// parameter and its value.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionError(pub String);

impl std::fmt::Display for SectionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SectionError {}

/// The structural state `[h, ḣ, ϕ, ϕ̇]` (m, m/s, rad, rad/s).
pub type SectionState = Vector4<f64>;

/// Indices into [`SectionState`].
pub mod state {
    pub const PLUNGE: usize = 0;
    pub const PLUNGE_VELOCITY: usize = 1;
    pub const TWIST: usize = 2;
    pub const TWIST_RATE: usize = 3;
}

/// What an output of the AirfoilSection FMU is: a state, or the rate of one (an acceleration).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SectionOutput {
    State(usize),
    /// d/dt of the state at this index: ḧ (of [`state::PLUNGE_VELOCITY`]) or ϕ̈.
    Acceleration(usize),
}

/// The FMU's Real outputs in model-description order: plunge, plunge_velocity,
/// plunge_acceleration, twist, twist_rate, twist_acceleration.
pub const SECTION_OUTPUTS: [SectionOutput; 6] = [
    SectionOutput::State(state::PLUNGE),
    SectionOutput::State(state::PLUNGE_VELOCITY),
    SectionOutput::Acceleration(state::PLUNGE_VELOCITY),
    SectionOutput::State(state::TWIST),
    SectionOutput::State(state::TWIST_RATE),
    SectionOutput::Acceleration(state::TWIST_RATE),
];

/// The section's Jacobians, x = [h, ḣ, ϕ, ϕ̇], u = [lift, moment] (the FMU's inputs),
/// y = [`SECTION_OUTPUTS`]: ∂ẋ/∂x = A, ∂ẋ/∂u = B of Eq. 24's state space, ∂y/∂x and
/// ∂y/∂u the identity on the states and the rows of A and B on the accelerations.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionJacobians {
    pub dxdx: Matrix4<f64>,
    pub dxdu: SMatrix<f64, 4, 2>,
    pub dydx: SMatrix<f64, 6, 4>,
    pub dydu: SMatrix<f64, 6, 2>,
}

/// The section's structural data, SI, per unit span.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionParameters {
    pub mass_kg: f64,
    /// Iϕ about the elastic axis.
    pub inertia_kgm2: f64,
    pub plunge_stiffness_npm: f64,
    pub twist_stiffness_nmprad: f64,
    pub plunge_damping_nspm: f64,
    pub twist_damping_nmsprad: f64,
    pub semichord_m: f64,
    /// Centre of mass aft of the elastic axis, in chords (2b).
    pub cg_offset_chords: f64,
}

impl Default for SectionParameters {
    /// The paper's section (Section III.B): m = 7.95 kg, Iϕ = 0.115 kg·m², K_h = 4396 N/m,
    /// K_ϕ = 734.2 N·m, b = 0.209 m; no damping; centre of mass on the elastic axis.
    fn default() -> Self {
        Self {
            mass_kg: 7.95,
            inertia_kgm2: 0.115,
            plunge_stiffness_npm: 4396.0,
            twist_stiffness_nmprad: 734.2,
            plunge_damping_nspm: 0.0,
            twist_damping_nmsprad: 0.0,
            semichord_m: 0.209,
            cg_offset_chords: 0.0,
        }
    }
}

impl SectionParameters {
    /// Sϕ = m · x_cg · 2b, the inertial coupling of Eq. 24 (kg·m).
    pub fn static_unbalance_kgm(&self) -> f64 {
        self.mass_kg * self.cg_offset_chords * 2.0 * self.semichord_m
    }

    /// `[[m, Sϕ], [Sϕ, Iϕ]]`.
    pub fn mass_matrix(&self) -> Matrix2<f64> {
        let s = self.static_unbalance_kgm();
        Matrix2::new(self.mass_kg, s, s, self.inertia_kgm2)
    }

    pub fn stiffness_matrix(&self) -> Matrix2<f64> {
        Matrix2::new(self.plunge_stiffness_npm, 0.0, 0.0, self.twist_stiffness_nmprad)
    }

    pub fn damping_matrix(&self) -> Matrix2<f64> {
        Matrix2::new(self.plunge_damping_nspm, 0.0, 0.0, self.twist_damping_nmsprad)
    }

    /// The inverse of the mass matrix (it is positive definite once [`Self::validate`] passed).
    pub fn inverse_mass_matrix(&self) -> Matrix2<f64> {
        let s = self.static_unbalance_kgm();
        let det = self.mass_kg * self.inertia_kgm2 - s * s;
        Matrix2::new(self.inertia_kgm2, -s, -s, self.mass_kg) / det
    }

    /// The ranges one value must respect, by itself.
    pub fn check_ranges(&self) -> Result<(), SectionError> {
        let positive = [
            ("mass", self.mass_kg, "kg"),
            ("inertia", self.inertia_kgm2, "kg.m2"),
            ("semichord", self.semichord_m, "m"),
        ];
        for (name, v, unit) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(SectionError(format!("{name} = {v} {unit}: must be > 0")));
            }
        }
        let nonnegative =
            [("plunge_stiffness", self.plunge_stiffness_npm, "N/m"), ("twist_stiffness", self.twist_stiffness_nmprad, "N.m/rad")];
        for (name, v, unit) in nonnegative {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(SectionError(format!("{name} = {v} {unit}: must be >= 0")));
            }
        }
        for (name, v) in [
            ("plunge_damping", self.plunge_damping_nspm),
            ("twist_damping", self.twist_damping_nmsprad),
            ("cg_offset", self.cg_offset_chords),
        ] {
            if !v.is_finite() {
                return Err(SectionError(format!("{name} = {v}: not a finite number")));
            }
        }
        Ok(())
    }

    /// All checks, including the one that involves several values: the mass matrix must be
    /// positive definite (m·Iϕ > Sϕ²), which bounds |cg_offset| by √(m Iϕ)/(m·2b).
    pub fn validate(&self) -> Result<(), SectionError> {
        self.check_ranges()?;
        let s = self.static_unbalance_kgm();
        let det = self.mass_kg * self.inertia_kgm2 - s * s;
        if !(det > 1e-12 * self.mass_kg * self.inertia_kgm2) {
            let bound = (self.mass_kg * self.inertia_kgm2).sqrt() / (self.mass_kg * 2.0 * self.semichord_m);
            return Err(SectionError(format!(
                "cg_offset = {} (static_unbalance = {s} kg.m with mass = {} kg, inertia = {} kg.m2, semichord = {} m): \
                 the mass matrix is not positive definite; |cg_offset| must be < {bound:.6}",
                self.cg_offset_chords, self.mass_kg, self.inertia_kgm2, self.semichord_m
            )));
        }
        Ok(())
    }

    /// `(ḧ, ϕ̈)` from Eq. 24 at state `x` under lift `lift_n` and moment `moment_nm`.
    #[inline]
    pub fn accelerations(&self, x: &SectionState, lift_n: f64, moment_nm: f64) -> Vector2<f64> {
        let q = Vector2::new(x[state::PLUNGE], x[state::TWIST]);
        let v = Vector2::new(x[state::PLUNGE_VELOCITY], x[state::TWIST_RATE]);
        let force = Vector2::new(-lift_n, moment_nm) - self.damping_matrix() * v - self.stiffness_matrix() * q;
        self.inverse_mass_matrix() * force
    }

    /// The undamped natural frequencies (Hz), lower first: the roots of
    /// det(K − ω² M) = (m Iϕ − Sϕ²) ω⁴ − (m K_ϕ + Iϕ K_h) ω² + K_h K_ϕ = 0.
    pub fn natural_frequencies_hz(&self) -> (f64, f64) {
        let s = self.static_unbalance_kgm();
        let a = self.mass_kg * self.inertia_kgm2 - s * s;
        let b = self.mass_kg * self.twist_stiffness_nmprad + self.inertia_kgm2 * self.plunge_stiffness_npm;
        let c = self.plunge_stiffness_npm * self.twist_stiffness_nmprad;
        let disc = (b * b - 4.0 * a * c).max(0.0).sqrt();
        let w2_low = 2.0 * c / (b + disc); // the stable form of (b − disc)/(2a)
        let w2_high = (b + disc) / (2.0 * a);
        let hz = |w2: f64| w2.max(0.0).sqrt() / (2.0 * std::f64::consts::PI);
        (hz(w2_low), hz(w2_high))
    }

    /// The exact Jacobians of the section (it is linear, so they are its state space and
    /// hold everywhere): see [`SectionJacobians`].
    pub fn jacobians(&self) -> SectionJacobians {
        let (a, b) = self.state_space();
        let mut dydx = SMatrix::<f64, 6, 4>::zeros();
        let mut dydu = SMatrix::<f64, 6, 2>::zeros();
        for (row, output) in SECTION_OUTPUTS.iter().enumerate() {
            match *output {
                SectionOutput::State(i) => dydx[(row, i)] = 1.0,
                SectionOutput::Acceleration(i) => {
                    dydx.set_row(row, &a.row(i));
                    dydu.set_row(row, &b.row(i));
                }
            }
        }
        SectionJacobians { dxdx: a, dxdu: b, dydx, dydu }
    }

    /// `ẋ = A x + B [L, M]ᵀ`.
    pub fn state_space(&self) -> (Matrix4<f64>, SMatrix<f64, 4, 2>) {
        let minv = self.inverse_mass_matrix();
        let mk = -minv * self.stiffness_matrix();
        let mc = -minv * self.damping_matrix();
        let mut a = Matrix4::zeros();
        a[(state::PLUNGE, state::PLUNGE_VELOCITY)] = 1.0;
        a[(state::TWIST, state::TWIST_RATE)] = 1.0;
        // Rows of the accelerations; columns ordered [h, ḣ, ϕ, ϕ̇].
        for (row, k) in [(state::PLUNGE_VELOCITY, 0), (state::TWIST_RATE, 1)] {
            a[(row, state::PLUNGE)] = mk[(k, 0)];
            a[(row, state::TWIST)] = mk[(k, 1)];
            a[(row, state::PLUNGE_VELOCITY)] = mc[(k, 0)];
            a[(row, state::TWIST_RATE)] = mc[(k, 1)];
        }
        let mut b = SMatrix::<f64, 4, 2>::zeros();
        for (row, k) in [(state::PLUNGE_VELOCITY, 0), (state::TWIST_RATE, 1)] {
            b[(row, 0)] = -minv[(k, 0)]; // lift enters as −L
            b[(row, 1)] = minv[(k, 1)];
        }
        (a, b)
    }
}

/// The matrix exponential by scaling and squaring of a Taylor series: the argument is
/// halved until its 1-norm is ≤ 1/2, where 20 terms leave a remainder below 1e-23.
/// Never panics; a non-finite argument gives a non-finite result.
pub fn expm<const N: usize>(a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    let norm = (0..N).map(|j| a.column(j).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max);
    if !norm.is_finite() {
        return SMatrix::from_element(f64::NAN);
    }
    let squarings = if norm > 0.5 { (norm / 0.5).log2().ceil().min(2000.0) as i32 } else { 0 };
    let x = a * 0.5f64.powi(squarings);
    let mut sum = SMatrix::<f64, N, N>::identity();
    let mut term = SMatrix::<f64, N, N>::identity();
    for k in 1..=30 {
        term = term * x / k as f64;
        sum += term;
        if term.iter().all(|t| t.abs() <= 1e-18 * (1.0 + sum.amax())) {
            break;
        }
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// The exact propagation over one interval Δt for loads given as a Taylor polynomial.
#[derive(Clone, Debug, PartialEq)]
pub struct Propagator {
    pub params: SectionParameters,
    pub step_s: f64,
    phi: Matrix4<f64>,
    /// Responses to the load value, its rate and its second derivative at the interval start.
    gamma: [SMatrix<f64, 4, 2>; 3],
}

/// Size of the augmented system: 4 states, then the load, its rate and its second derivative.
const AUGMENTED: usize = 10;

impl Propagator {
    pub fn new(params: &SectionParameters, step_s: f64) -> Self {
        let (a, b) = params.state_space();
        let mut m = SMatrix::<f64, AUGMENTED, AUGMENTED>::zeros();
        m.fixed_view_mut::<4, 4>(0, 0).copy_from(&a);
        m.fixed_view_mut::<4, 2>(0, 4).copy_from(&b);
        for k in 0..2 {
            m[(4 + k, 6 + k)] = 1.0; // d(load)/dt = rate
            m[(6 + k, 8 + k)] = 1.0; // d(rate)/dt = second derivative
        }
        let e = expm(&(m * step_s));
        Self {
            params: *params,
            step_s,
            phi: e.fixed_view::<4, 4>(0, 0).into_owned(),
            gamma: [
                e.fixed_view::<4, 2>(0, 4).into_owned(),
                e.fixed_view::<4, 2>(0, 6).into_owned(),
                e.fixed_view::<4, 2>(0, 8).into_owned(),
            ],
        }
    }

    /// The state after Δt from `x` under loads `[L, M]` that start at `loads.value`.
    #[inline]
    pub fn advance(&self, x: &SectionState, loads: &LoadPolynomial) -> SectionState {
        self.phi * x + self.gamma[0] * loads.value + self.gamma[1] * loads.rate + self.gamma[2] * loads.acc
    }
}

/// Lift and moment over a step: `u(s) = value + rate·s + acc·s²/2`, each `[L, M]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadPolynomial {
    pub value: Vector2<f64>,
    pub rate: Vector2<f64>,
    pub acc: Vector2<f64>,
}

impl LoadPolynomial {
    /// The polynomial re-expanded `s` seconds later.
    pub fn shifted(&self, s: f64) -> Self {
        Self {
            value: self.value + self.rate * s + self.acc * (0.5 * s * s),
            rate: self.rate + self.acc * s,
            acc: self.acc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn run(p: &SectionParameters, x0: SectionState, poly: LoadPolynomial, dt: f64, n: usize) -> Vec<SectionState> {
        let prop = Propagator::new(p, dt);
        let mut x = x0;
        let mut out = vec![x];
        for k in 0..n {
            x = prop.advance(&x, &poly.shifted(k as f64 * dt));
            out.push(x);
        }
        out
    }

    /// Truth: the matrix exponential of a rotation generator is the rotation.
    #[test]
    fn expm_of_a_rotation() {
        let w = 37.0;
        let a = nalgebra::Matrix2::new(0.0, w, -w, 0.0);
        let e = expm(&a);
        let (s, c) = w.sin_cos();
        let exact = nalgebra::Matrix2::new(c, s, -s, c);
        assert!((e - exact).amax() < 1e-12, "{e} vs {exact}");
    }

    /// Truth: with x_cg = 0 each mode is a free oscillator, h = h0 cos(ω_h t),
    /// ϕ = ϕ0 cos(ω_ϕ t), ω = √(K/m); the paper quotes 3.74 Hz and 12.72 Hz.
    #[test]
    fn free_vibration_uncoupled_closed_form() {
        let p = SectionParameters::default();
        let (fh, fp) = p.natural_frequencies_hz();
        assert!((fh - 3.74).abs() < 0.005 && (fp - 12.72).abs() < 0.005, "{fh} {fp}");
        let wh = (p.plunge_stiffness_npm / p.mass_kg).sqrt();
        let wp = (p.twist_stiffness_nmprad / p.inertia_kgm2).sqrt();
        let dt = 0.00314;
        let xs = run(&p, Vector4::new(0.1, 0.0, 0.02, 0.0), LoadPolynomial::default(), dt, 3000);
        for (k, x) in xs.iter().enumerate() {
            let t = k as f64 * dt;
            assert!((x[0] - 0.1 * (wh * t).cos()).abs() < 1e-11, "h at {t}: {}", x[0]);
            assert!((x[2] - 0.02 * (wp * t).cos()).abs() < 1e-11, "phi at {t}: {}", x[2]);
        }
    }

    /// Truth: the undamped coupled modes solve (K − ω² M) v = 0; started on a mode shape
    /// the section oscillates at that frequency only: q(t) = v cos(ω t).
    #[test]
    fn free_vibration_coupled_mode_shapes() {
        let p = SectionParameters { cg_offset_chords: 0.05, ..Default::default() };
        let (f1, f2) = p.natural_frequencies_hz();
        let m = p.mass_matrix();
        let k = p.stiffness_matrix();
        for f in [f1, f2] {
            let w = 2.0 * PI * f;
            let d = k - m * (w * w);
            assert!(d.determinant().abs() < 1e-8 * k.determinant().abs(), "det {}", d.determinant());
            // Mode shape from the first row: (K_h − ω² m) h + (−ω² S) ϕ = 0.
            let v = Vector2::new(-d[(0, 1)], d[(0, 0)]).normalize() * 0.05;
            let dt = 0.001;
            let xs = run(&p, Vector4::new(v[0], 0.0, v[1], 0.0), LoadPolynomial::default(), dt, 2000);
            for (n, x) in xs.iter().enumerate() {
                let c = (w * n as f64 * dt).cos();
                assert!((x[0] - v[0] * c).abs() < 1e-10 && (x[2] - v[1] * c).abs() < 1e-10, "step {n}");
            }
        }
    }

    /// Truth: closed-form forced responses from rest, x_cg = 0, ω² = K_h/m:
    /// constant lift L0: h = −(L0/K)(1 − cos ωt); ramp L1 t: h = −(L1/K)(t − sin ωt/ω);
    /// L2 t²/2: h = −(L2/2K)(t² − 2(1 − cos ωt)/ω²). Exactness for each input order.
    #[test]
    fn forced_response_is_exact_for_polynomial_loads() {
        let p = SectionParameters::default();
        let kh = p.plunge_stiffness_npm;
        let w = (kh / p.mass_kg).sqrt();
        let dt = 0.01;
        type Exact = Box<dyn Fn(f64) -> f64>;
        let cases: [(LoadPolynomial, Exact); 3] = [
            (
                LoadPolynomial { value: Vector2::new(100.0, 0.0), ..Default::default() },
                Box::new(move |t: f64| -(100.0 / kh) * (1.0 - (w * t).cos())),
            ),
            (
                LoadPolynomial { rate: Vector2::new(50.0, 0.0), ..Default::default() },
                Box::new(move |t: f64| -(50.0 / kh) * (t - (w * t).sin() / w)),
            ),
            (
                LoadPolynomial { acc: Vector2::new(20.0, 0.0), ..Default::default() },
                Box::new(move |t: f64| -(20.0 / (2.0 * kh)) * (t * t - 2.0 * (1.0 - (w * t).cos()) / (w * w))),
            ),
        ];
        for (i, (poly, exact)) in cases.iter().enumerate() {
            let xs = run(&p, SectionState::zeros(), *poly, dt, 200);
            for (n, x) in xs.iter().enumerate() {
                let t = n as f64 * dt;
                let e = exact(t);
                assert!((x[0] - e).abs() < 1e-11 * (1.0 + e.abs()), "case {i} t {t}: {} vs {e}", x[0]);
                assert!(x[2].abs() < 1e-14, "no twist without coupling");
            }
        }
    }

    /// Truth: the propagation is exact for polynomial loads, so one long propagation
    /// equals four short ones to round-off.
    #[test]
    fn one_long_propagation_equals_four_short_ones() {
        let p = SectionParameters { cg_offset_chords: 0.03, ..Default::default() };
        let poly = LoadPolynomial { value: Vector2::new(10.0, 1.0), rate: Vector2::new(5.0, -2.0), acc: Vector2::new(1.0, 3.0) };
        let one = Propagator::new(&p, 0.02).advance(&SectionState::zeros(), &poly);
        let four = run(&p, SectionState::zeros(), poly, 0.005, 4)[4];
        assert!((one - four).amax() < 1e-13, "{}", (one - four).amax());
    }

    /// Truth: a mass matrix that is not positive definite is refused, naming cg_offset.
    /// Truth: Eq. 24 solved by hand. With D = m Iϕ − Sϕ² and M⁻¹ = [[Iϕ, −Sϕ], [−Sϕ, m]]/D,
    ///   ḧ = [−Iϕ(L + c_h ḣ + K_h h) − Sϕ(M − c_ϕ ϕ̇ − K_ϕ ϕ)]/D,
    ///   ϕ̈ = [ Sϕ(L + c_h ḣ + K_h h) + m(M − c_ϕ ϕ̇ − K_ϕ ϕ)]/D,
    /// so A = [[0, 1, 0, 0], [−Iϕ K_h, −Iϕ c_h, Sϕ K_ϕ, Sϕ c_ϕ]/D, [0, 0, 0, 1],
    /// [Sϕ K_h, Sϕ c_h, −m K_ϕ, −m c_ϕ]/D] and B = [[0, 0], [−Iϕ, −Sϕ]/D, [0, 0], [Sϕ, m]/D];
    /// and the accelerations the section integrates are A x + B u.
    #[test]
    fn jacobians_are_eq_24_by_hand() {
        let p = SectionParameters {
            cg_offset_chords: 0.1,
            plunge_damping_nspm: 3.0,
            twist_damping_nmsprad: 0.4,
            ..SectionParameters::default()
        };
        let (m, i, kh, kp, ch, cp) = (
            p.mass_kg,
            p.inertia_kgm2,
            p.plunge_stiffness_npm,
            p.twist_stiffness_nmprad,
            p.plunge_damping_nspm,
            p.twist_damping_nmsprad,
        );
        let s = m * 0.1 * 2.0 * p.semichord_m;
        let d = m * i - s * s;
        #[rustfmt::skip]
        let a = Matrix4::new(
            0.0, 1.0, 0.0, 0.0,
            -i * kh / d, -i * ch / d, s * kp / d, s * cp / d,
            0.0, 0.0, 0.0, 1.0,
            s * kh / d, s * ch / d, -m * kp / d, -m * cp / d,
        );
        #[rustfmt::skip]
        let b = SMatrix::<f64, 4, 2>::new(0.0, 0.0, -i / d, -s / d, 0.0, 0.0, s / d, m / d);
        let j = p.jacobians();
        assert!((j.dxdx - a).amax() <= 1e-12 * a.amax(), "{} vs {a}", j.dxdx);
        assert!((j.dxdu - b).amax() <= 1e-12 * b.amax(), "{} vs {b}", j.dxdu);
        let x = SectionState::new(0.01, -0.2, 0.05, 0.7);
        let u = Vector2::new(120.0, -8.0);
        let xdot = a * x + b * u;
        let acc = p.accelerations(&x, u[0], u[1]);
        assert!((acc[0] - xdot[1]).abs() <= 1e-12 * xdot.amax() && (acc[1] - xdot[3]).abs() <= 1e-12 * xdot.amax());
        let y = j.dydx * x + j.dydu * u;
        let want = [x[0], x[1], acc[0], x[2], x[3], acc[1]];
        for k in 0..6 {
            assert!((y[k] - want[k]).abs() <= 1e-12 * xdot.amax(), "output {k}");
        }
    }

    #[test]
    fn refuses_an_indefinite_mass_matrix() {
        let p = SectionParameters { cg_offset_chords: 0.3, ..Default::default() };
        let e = p.validate().unwrap_err();
        assert!(e.0.contains("cg_offset = 0.3"), "{e}");
    }
}
