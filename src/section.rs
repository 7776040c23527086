//! The AirfoilSection model behind the FMI layer: the 2-DOF typical section of Laxman &
//! Venkatesan (2007), Eq. 24, in plunge h (down) and twist ϕ (nose up), safe Rust.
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

use nalgebra::{Matrix2, Matrix4, SMatrix, SVector, Vector2, Vector4};

use crate::model::{Description, Environment, Log, Model, ModelError, ModelResult, Start};
use crate::state_codec::{Reader, Writer};
use crate::variables::airfoil_section::{idx, DESCRIPTION};

/// Most exact propagations one fmi2DoStep may take: a larger ratio of communication
/// step to `max_step` is refused with a message instead of hanging the host.
pub const MAX_SUBSTEPS_PER_STEP: f64 = 1.0e6;

/// The structural state `[h, ḣ, ϕ, ϕ̇]` (m, m/s, rad, rad/s).
pub type SectionState = Vector4<f64>;

/// Indices into [`SectionState`].
pub mod state {
    pub const PLUNGE: usize = 0;
    pub const PLUNGE_VELOCITY: usize = 1;
    pub const TWIST: usize = 2;
    pub const TWIST_RATE: usize = 3;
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
    pub fn check_ranges(&self) -> Result<(), ModelError> {
        let positive = [
            ("mass", self.mass_kg, "kg"),
            ("inertia", self.inertia_kgm2, "kg.m2"),
            ("semichord", self.semichord_m, "m"),
        ];
        for (name, v, unit) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(ModelError(format!("{name} = {v} {unit}: must be > 0")));
            }
        }
        let nonnegative =
            [("plunge_stiffness", self.plunge_stiffness_npm, "N/m"), ("twist_stiffness", self.twist_stiffness_nmprad, "N.m/rad")];
        for (name, v, unit) in nonnegative {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(ModelError(format!("{name} = {v} {unit}: must be >= 0")));
            }
        }
        for (name, v) in [
            ("plunge_damping", self.plunge_damping_nspm),
            ("twist_damping", self.twist_damping_nmsprad),
            ("cg_offset", self.cg_offset_chords),
        ] {
            if !v.is_finite() {
                return Err(ModelError(format!("{name} = {v}: not a finite number")));
            }
        }
        Ok(())
    }

    /// All checks, including the one that involves several values: the mass matrix must be
    /// positive definite (m·Iϕ > Sϕ²), which bounds |cg_offset| by √(m Iϕ)/(m·2b).
    pub fn validate(&self) -> Result<(), ModelError> {
        self.check_ranges()?;
        let s = self.static_unbalance_kgm();
        let det = self.mass_kg * self.inertia_kgm2 - s * s;
        if !(det > 1e-12 * self.mass_kg * self.inertia_kgm2) {
            let bound = (self.mass_kg * self.inertia_kgm2).sqrt() / (self.mass_kg * 2.0 * self.semichord_m);
            return Err(ModelError(format!(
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

/// One AirfoilSection instance.
#[derive(Clone, Debug)]
pub struct AirfoilSection {
    params: SectionParameters,
    max_step_s: f64,
    start: SectionState,
    /// Lift and moment as the host set them (or as they advanced along their polynomial).
    loads: Vector2<f64>,
    /// `[order − 1][input]`: derivatives set by the host for the next step.
    load_derivatives: [Vector2<f64>; 2],
    x: SectionState,
    substeps_last_step: i32,
    /// The propagation of the last step (derived from the parameters; not part of the FMU state).
    cache: Option<Propagator>,
}

impl Default for AirfoilSection {
    fn default() -> Self {
        Self::new()
    }
}

fn start_real(i: usize) -> f64 {
    match DESCRIPTION.variables[i].start {
        Start::Real(x) => x,
        _ => 0.0,
    }
}

/// The Real parameter slot of table index `i` (structural data and max_step).
fn real_parameter<'a>(p: &'a mut SectionParameters, max_step: &'a mut f64, i: usize) -> Option<&'a mut f64> {
    Some(match i {
        idx::MASS => &mut p.mass_kg,
        idx::INERTIA => &mut p.inertia_kgm2,
        idx::PLUNGE_STIFFNESS => &mut p.plunge_stiffness_npm,
        idx::TWIST_STIFFNESS => &mut p.twist_stiffness_nmprad,
        idx::PLUNGE_DAMPING => &mut p.plunge_damping_nspm,
        idx::TWIST_DAMPING => &mut p.twist_damping_nmsprad,
        idx::SEMICHORD => &mut p.semichord_m,
        idx::CG_OFFSET => &mut p.cg_offset_chords,
        idx::MAX_STEP => max_step,
        _ => return None,
    })
}

/// The state component set by a start parameter of table index `i`.
fn start_component(i: usize) -> Option<usize> {
    match i {
        idx::PLUNGE_START => Some(state::PLUNGE),
        idx::PLUNGE_VELOCITY_START => Some(state::PLUNGE_VELOCITY),
        idx::TWIST_START => Some(state::TWIST),
        idx::TWIST_RATE_START => Some(state::TWIST_RATE),
        _ => None,
    }
}

/// The load component (0 lift, 1 moment) of an input of table index `i`.
fn load_component(i: usize) -> Option<usize> {
    match i {
        idx::LIFT => Some(0),
        idx::MOMENT => Some(1),
        _ => None,
    }
}

impl AirfoilSection {
    /// A new instance with the model description's start values.
    pub fn new() -> Self {
        let mut params = SectionParameters::default();
        let mut max_step = 0.0;
        for i in 0..DESCRIPTION.variables.len() {
            if let Some(slot) = real_parameter(&mut params, &mut max_step, i) {
                *slot = start_real(i);
            }
        }
        let mut start = SectionState::zeros();
        let mut loads = Vector2::zeros();
        for i in 0..DESCRIPTION.variables.len() {
            if let Some(k) = start_component(i) {
                start[k] = start_real(i);
            }
            if let Some(k) = load_component(i) {
                loads[k] = start_real(i);
            }
        }
        Self {
            params,
            max_step_s: max_step,
            start,
            loads,
            load_derivatives: [Vector2::zeros(); 2],
            x: start,
            substeps_last_step: 0,
            cache: None,
        }
    }

    pub fn parameters(&self) -> &SectionParameters {
        &self.params
    }

    pub fn state(&self) -> &SectionState {
        &self.x
    }

    /// `(ḧ, ϕ̈)` now, from the state and the loads set last.
    pub fn accelerations(&self) -> Vector2<f64> {
        self.params.accelerations(&self.x, self.loads[0], self.loads[1])
    }

    fn substeps(&self, h: f64) -> ModelResult<usize> {
        let n = (h / self.max_step_s).ceil().max(1.0);
        if !(n <= MAX_SUBSTEPS_PER_STEP) {
            return Err(ModelError(format!(
                "communicationStepSize = {h} s would need {n:.3e} propagations of at most max_step = {} s; \
                 at most {MAX_SUBSTEPS_PER_STEP:.0e} are allowed per step: use a smaller communication step \
                 or a larger max_step",
                self.max_step_s
            )));
        }
        Ok(n as usize)
    }
}

impl Model for AirfoilSection {
    fn description(&self) -> &'static Description {
        &DESCRIPTION
    }

    fn get_real(&mut self, i: usize) -> ModelResult<f64> {
        if let Some(k) = load_component(i) {
            return Ok(self.loads[k]);
        }
        if let Some(k) = start_component(i) {
            return Ok(self.start[k]);
        }
        let mut params = self.params;
        let mut max_step = self.max_step_s;
        if let Some(x) = real_parameter(&mut params, &mut max_step, i) {
            return Ok(*x);
        }
        Ok(match i {
            idx::PLUNGE => self.x[state::PLUNGE],
            idx::PLUNGE_VELOCITY => self.x[state::PLUNGE_VELOCITY],
            idx::TWIST => self.x[state::TWIST],
            idx::TWIST_RATE => self.x[state::TWIST_RATE],
            idx::PLUNGE_ACCELERATION => self.accelerations()[0],
            idx::TWIST_ACCELERATION => self.accelerations()[1],
            idx::STATIC_UNBALANCE => self.params.static_unbalance_kgm(),
            _ => return Err(ModelError(format!("no Real variable at index {i}"))),
        })
    }

    fn check_real(&self, i: usize, value: f64) -> ModelResult<()> {
        let mut params = self.params;
        let mut max_step = self.max_step_s;
        if let Some(slot) = real_parameter(&mut params, &mut max_step, i) {
            *slot = value;
            if !(max_step > 0.0) {
                return Err(ModelError(format!("max_step = {max_step} s: must be > 0")));
            }
            params.check_ranges()?;
        }
        Ok(())
    }

    fn set_real(&mut self, i: usize, value: f64) {
        if let Some(k) = load_component(i) {
            self.loads[k] = value;
        } else if let Some(k) = start_component(i) {
            // Start values can only be set before initialization ends: the state follows them.
            self.start[k] = value;
            self.x[k] = value;
        } else if let Some(slot) = real_parameter(&mut self.params, &mut self.max_step_s, i) {
            *slot = value;
        }
    }

    fn get_integer(&mut self, i: usize) -> ModelResult<i32> {
        match i {
            idx::SUBSTEPS => Ok(self.substeps_last_step),
            _ => Err(ModelError(format!("no Integer variable at index {i}"))),
        }
    }

    fn get_boolean(&mut self, i: usize) -> ModelResult<bool> {
        Err(ModelError(format!("no Boolean variable at index {i}")))
    }

    fn get_string(&mut self, i: usize) -> ModelResult<&str> {
        Err(ModelError(format!("no String variable at index {i}")))
    }

    fn set_integer(&mut self, _i: usize, _value: i32) {}
    fn set_boolean(&mut self, _i: usize, _value: bool) {}
    fn set_string(&mut self, _i: usize, _value: &str) {}

    fn set_input_derivative(&mut self, i: usize, order: i32, value: f64) {
        if let (Some(k), 1..=2) = (load_component(i), order) {
            self.load_derivatives[(order - 1) as usize][k] = value;
        }
    }

    fn enter_initialization(&mut self, _start_time: f64, _env: &Environment, _log: &mut dyn Log) -> ModelResult<()> {
        self.params.validate()?;
        if !(self.max_step_s > 0.0) {
            return Err(ModelError(format!("max_step = {} s: must be > 0", self.max_step_s)));
        }
        self.x = self.start;
        Ok(())
    }

    fn exit_initialization(&mut self, _log: &mut dyn Log) -> ModelResult<()> {
        // Parameters cannot change any more except the damping: validate once more.
        self.params.validate()
    }

    fn do_step(&mut self, t: f64, h: f64, _log: &mut dyn Log) -> ModelResult<()> {
        let n = self.substeps(h)?;
        let dt = h / n as f64;
        let propagator = match &self.cache {
            Some(p) if p.params == self.params && p.step_s.to_bits() == dt.to_bits() => p.clone(),
            _ => Propagator::new(&self.params, dt),
        };
        let poly = LoadPolynomial { value: self.loads, rate: self.load_derivatives[0], acc: self.load_derivatives[1] };
        let mut x = self.x;
        for k in 0..n {
            x = propagator.advance(&x, &poly.shifted(k as f64 * dt));
        }
        let end = poly.shifted(h);
        let names = ["plunge", "plunge_velocity", "twist", "twist_rate"];
        if let Some(bad) = (0..4).find(|&k| !x[k].is_finite()) {
            return Err(ModelError(format!(
                "{} became {} during the step; the instance keeps its state at t = {t} s",
                names[bad], x[bad]
            )));
        }
        if !(end.value[0].is_finite() && end.value[1].is_finite()) {
            return Err(ModelError(format!(
                "the loads extrapolated to the step's end are not finite (lift = {}, moment = {}); \
                 the instance keeps its state at t = {t} s",
                end.value[0], end.value[1]
            )));
        }
        // Commit.
        self.x = x;
        self.loads = end.value;
        self.load_derivatives = [Vector2::zeros(); 2];
        self.substeps_last_step = n as i32;
        self.cache = Some(propagator);
        Ok(())
    }

    fn reset(&mut self) {
        *self = Self::new();
    }

    fn save(&self, w: &mut Writer) {
        let mut params = self.params;
        let mut max_step = self.max_step_s;
        for i in 0..DESCRIPTION.variables.len() {
            if let Some(x) = real_parameter(&mut params, &mut max_step, i) {
                w.f64(*x);
            }
        }
        w.f64s(self.start.as_slice());
        w.f64s(self.loads.as_slice());
        for d in &self.load_derivatives {
            w.f64s(d.as_slice());
        }
        w.f64s(self.x.as_slice());
        w.i32(self.substeps_last_step);
    }

    fn restore(&mut self, r: &mut Reader<'_>) -> ModelResult<()> {
        let mut next = Self::new();
        for i in 0..DESCRIPTION.variables.len() {
            if let Some(x) = real_parameter(&mut next.params, &mut next.max_step_s, i) {
                *x = r.f64()?;
            }
        }
        let mut v4 = [0.0; 4];
        let mut v2 = [0.0; 2];
        r.f64s(&mut v4)?;
        next.start = SVector::from(v4);
        r.f64s(&mut v2)?;
        next.loads = Vector2::from(v2);
        for d in next.load_derivatives.iter_mut() {
            r.f64s(&mut v2)?;
            *d = Vector2::from(v2);
        }
        r.f64s(&mut v4)?;
        next.x = SVector::from(v4);
        next.substeps_last_step = r.i32()?;
        r.finish()?;
        let finite = [next.params.mass_kg, next.params.inertia_kgm2, next.max_step_s]
            .iter()
            .chain(next.start.iter())
            .chain(next.loads.iter())
            .chain(next.x.iter())
            .chain(next.load_derivatives.iter().flat_map(|d| d.iter()))
            .all(|v| v.is_finite());
        if !finite {
            return Err(ModelError("serialized FMU state is corrupt: a value is not finite".into()));
        }
        *self = next;
        Ok(())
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
        let cases: [(LoadPolynomial, Box<dyn Fn(f64) -> f64>); 3] = [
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

    /// Truth: a state saved and restored continues bit for bit; the step is all or nothing.
    #[test]
    fn save_restore_and_substeps_agree() {
        let mut a = AirfoilSection::new();
        a.set_real(idx::CG_OFFSET, 0.04);
        a.set_real(idx::TWIST_START, 0.01);
        a.enter_initialization(0.0, &Environment::default(), &mut crate::model::NoLog).unwrap();
        a.exit_initialization(&mut crate::model::NoLog).unwrap();
        a.set_real(idx::LIFT, 1000.0);
        a.set_input_derivative(idx::LIFT, 1, 3000.0);
        a.do_step(0.0, 0.00314, &mut crate::model::NoLog).unwrap();
        let mut w = Writer::default();
        a.save(&mut w);
        let mut b = AirfoilSection::new();
        b.restore(&mut Reader::new(&w.bytes)).unwrap();
        for m in [&mut a, &mut b] {
            m.set_real(idx::MOMENT, -20.0);
            m.do_step(0.00314, 0.01, &mut crate::model::NoLog).unwrap();
        }
        assert_eq!(a.x.map(f64::to_bits), b.x.map(f64::to_bits));
        // One long propagation equals four short ones to round-off.
        let p = SectionParameters { cg_offset_chords: 0.03, ..Default::default() };
        let poly = LoadPolynomial { value: Vector2::new(10.0, 1.0), rate: Vector2::new(5.0, -2.0), acc: Vector2::new(1.0, 3.0) };
        let one = Propagator::new(&p, 0.02).advance(&SectionState::zeros(), &poly);
        let four = run(&p, SectionState::zeros(), poly, 0.005, 4)[4];
        assert!((one - four).amax() < 1e-13, "{}", (one - four).amax());
    }

    /// Truth: a mass matrix that is not positive definite is refused, naming cg_offset.
    #[test]
    fn refuses_an_indefinite_mass_matrix() {
        let p = SectionParameters { cg_offset_chords: 0.3, ..Default::default() };
        let e = p.validate().unwrap_err();
        assert!(e.0.contains("cg_offset = 0.3"), "{e}");
    }
}
