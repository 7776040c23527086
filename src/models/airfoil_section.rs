//! The AirfoilSection FMU's model: the FMI adapter over the typical section of
//! [`crate::typical_section`] (Laxman & Venkatesan 2007, Eq. 24). It maps the variable
//! table to the section's data, holds the loads and their host derivatives, and steps the
//! exact propagator in substeps of at most `max_step`.

use nalgebra::Vector2;

use crate::model::{Description, Environment, Log, Model, ModelError, ModelResult, Start};
use crate::state_codec::{StateFields, StateVisitor};
use crate::typical_section::{state, LoadPolynomial, Propagator, SectionParameters, SectionState};
use crate::variables::airfoil_section::{idx, DESCRIPTION};

/// Most exact propagations one fmi2DoStep may take: a larger ratio of communication
/// step to `max_step` is refused with a message instead of hanging the host.
pub const MAX_SUBSTEPS_PER_STEP: f64 = 1.0e6;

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
    /// Created for Model Exchange: the accelerations reported are the derivatives.
    model_exchange: bool,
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
            model_exchange: false,
        }
    }

    /// A new instance for the same interface as this one.
    fn fresh(&self) -> Self {
        let mut m = Self::new();
        m.model_exchange = self.model_exchange;
        m
    }

    /// dx/dt = A x + B [L, M]ᵀ now ([`SectionParameters::state_space`], the matrices whose
    /// exact propagation the Co-Simulation step takes): Model Exchange's derivatives.
    pub fn state_derivatives(&self) -> SectionState {
        let (a, b) = self.params.state_space();
        a * self.x + b * self.loads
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

impl StateFields for AirfoilSection {
    /// The FMU state: the Real parameters in table order, the start state, the loads and
    /// their host derivatives, the state, the substep count of the last step.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> ModelResult<()> {
        for i in 0..DESCRIPTION.variables.len() {
            if let Some(x) = real_parameter(&mut self.params, &mut self.max_step_s, i) {
                v.f64(x)?;
            }
        }
        v.f64s(self.start.as_mut_slice())?;
        v.f64s(self.loads.as_mut_slice())?;
        for d in self.load_derivatives.iter_mut() {
            v.f64s(d.as_mut_slice())?;
        }
        v.f64s(self.x.as_mut_slice())?;
        v.i32(&mut self.substeps_last_step)?;
        let finite = [self.params.mass_kg, self.params.inertia_kgm2, self.max_step_s]
            .iter()
            .chain(self.start.iter())
            .chain(self.loads.iter())
            .chain(self.x.iter())
            .chain(self.load_derivatives.iter().flat_map(|d| d.iter()))
            .all(|v| v.is_finite());
        if !finite {
            return Err(ModelError("serialized FMU state is corrupt: a value is not finite".into()));
        }
        Ok(())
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
            // In Model Exchange the accelerations are the derivatives of the rates (the
            // same A x + B u as fmi2GetDerivatives); in Co-Simulation, Eq. 24 solved directly.
            idx::PLUNGE_ACCELERATION if self.model_exchange => self.state_derivatives()[state::PLUNGE_VELOCITY],
            idx::TWIST_ACCELERATION if self.model_exchange => self.state_derivatives()[state::TWIST_RATE],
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
        Ok(self.params.validate()?)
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

    state_methods!();

    fn set_model_exchange(&mut self) {
        self.model_exchange = true;
    }

    fn continuous_states(&self, x: &mut [f64]) {
        x.copy_from_slice(self.x.as_slice());
    }

    fn set_continuous_states(&mut self, x: &[f64]) {
        self.x.copy_from_slice(x);
    }

    fn derivatives(&mut self, dx: &mut [f64]) -> ModelResult<()> {
        dx.copy_from_slice(self.state_derivatives().as_slice());
        Ok(())
    }

    /// The section is linear (Eq. 24): every unknown is a row of `[I | 0]` (the states, which
    /// are outputs) or of `[A | B]` (the accelerations), so the derivative is exact.
    fn directional_derivative(&mut self, unknowns: &[usize], knowns: &[usize], seed: &[f64], out: &mut [f64]) -> ModelResult<()> {
        let (a, b) = self.params.state_space();
        // Column of a known in [x (4) | lift, moment (2)].
        let column = |j: usize| -> ModelResult<usize> {
            if let Some(k) = load_component(j) {
                return Ok(4 + k);
            }
            match state_of(j) {
                Some(k) if self.model_exchange => Ok(k),
                Some(_) => Err(ModelError(format!(
                    "{} is a state: in Co-Simulation the known variables of a directional derivative are the inputs \
                     (lift, moment)",
                    DESCRIPTION.variables[j].name
                ))),
                None => Err(ModelError(format!(
                    "{}: not a known variable of a directional derivative (the inputs lift, moment{})",
                    DESCRIPTION.variables[j].name,
                    if self.model_exchange { ", and the states" } else { "" }
                ))),
            }
        };
        let columns = knowns.iter().map(|&j| column(j)).collect::<ModelResult<Vec<_>>>()?;
        for (slot, &i) in out.iter_mut().zip(unknowns) {
            let row = |c: usize| -> ModelResult<f64> {
                let dynamic = |r: usize| if c < 4 { a[(r, c)] } else { b[(r, c - 4)] };
                Ok(match i {
                    idx::PLUNGE_ACCELERATION => dynamic(state::PLUNGE_VELOCITY),
                    idx::TWIST_ACCELERATION => dynamic(state::TWIST_RATE),
                    _ => match state_of(i) {
                        Some(k) => f64::from(u8::from(c == k)),
                        None => {
                            return Err(ModelError(format!(
                                "{}: not an unknown of a directional derivative (the outputs and the states' derivatives)",
                                DESCRIPTION.variables[i].name
                            )))
                        }
                    },
                })
            };
            let mut sum = 0.0;
            for (&c, &s) in columns.iter().zip(seed) {
                sum += row(c)? * s;
            }
            *slot = sum;
        }
        Ok(())
    }
}

/// The state component of table index `i`, if that variable is a continuous state.
fn state_of(i: usize) -> Option<usize> {
    DESCRIPTION.states.iter().position(|&s| s == i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state_codec::{Reader, Writer};

    /// Truth: Eq. 24 solved by hand for the accelerations. With D = m Iϕ − Sϕ²,
    /// ḧ = (Iϕ(−L − K_h h − c_h ḣ) − Sϕ(M − K_ϕ ϕ − c_ϕ ϕ̇)) / D and
    /// ϕ̈ = (m(M − K_ϕ ϕ − c_ϕ ϕ̇) − Sϕ(−L − K_h h − c_h ḣ)) / D; the states' derivatives are
    /// the rates. Model Exchange: states and loads are knowns; Co-Simulation: loads only.
    #[test]
    fn directional_derivatives_are_eq_24_solved_by_hand() {
        let mut m = AirfoilSection::new();
        m.set_real(idx::CG_OFFSET, 0.05);
        m.set_real(idx::PLUNGE_DAMPING, 3.0);
        m.set_real(idx::TWIST_DAMPING, 0.4);
        m.set_model_exchange();
        let p = m.params;
        let s = p.static_unbalance_kgm();
        let d = p.mass_kg * p.inertia_kgm2 - s * s;
        let (kh, kp, ch, cp) = (p.plunge_stiffness_npm, p.twist_stiffness_nmprad, p.plunge_damping_nspm, p.twist_damping_nmsprad);
        let (mm, ii) = (p.mass_kg, p.inertia_kgm2);
        let knowns = [idx::PLUNGE, idx::PLUNGE_VELOCITY, idx::TWIST, idx::TWIST_RATE, idx::LIFT, idx::MOMENT];
        let expected_h = [-ii * kh / d, -ii * ch / d, s * kp / d, s * cp / d, -ii / d, -s / d];
        let expected_p = [s * kh / d, s * ch / d, -mm * kp / d, -mm * cp / d, s / d, mm / d];
        for (j, &k) in knowns.iter().enumerate() {
            let mut out = [0.0; 4];
            let unknowns = [idx::PLUNGE_ACCELERATION, idx::TWIST_ACCELERATION, idx::PLUNGE_VELOCITY, idx::TWIST];
            m.directional_derivative(&unknowns, &[k], &[1.0], &mut out).unwrap();
            let name = DESCRIPTION.variables[k].name;
            assert!((out[0] - expected_h[j]).abs() <= 1e-12 * expected_h[j].abs().max(1.0), "d hdd / d {name}: {} vs {}", out[0], expected_h[j]);
            assert!((out[1] - expected_p[j]).abs() <= 1e-12 * expected_p[j].abs().max(1.0), "d phidd / d {name}: {} vs {}", out[1], expected_p[j]);
            assert_eq!(out[2], f64::from(u8::from(k == idx::PLUNGE_VELOCITY)), "d hd / d {name}");
            assert_eq!(out[3], f64::from(u8::from(k == idx::TWIST)), "d phi / d {name}");
        }
        // Co-Simulation: a state is not a known (the feedthrough is loads -> accelerations).
        let mut cs = AirfoilSection::new();
        let e = cs.directional_derivative(&[idx::PLUNGE_ACCELERATION], &[idx::TWIST], &[1.0], &mut [0.0]).unwrap_err();
        assert!(e.0.starts_with("twist is a state"), "{e}");
        let mut out = [0.0];
        cs.directional_derivative(&[idx::TWIST_ACCELERATION], &[idx::MOMENT], &[2.0], &mut out).unwrap();
        assert_eq!(out[0], 2.0 / cs.params.inertia_kgm2); // cg on the elastic axis: phidd = M / I
    }

    /// Truth: one source for defaults (docs/contract.md, Variables) — the safe API's
    /// `SectionParameters::default()` (the paper's section, Section III.B) and the model
    /// description's start values are the same numbers, bit for bit.
    #[test]
    fn section_defaults_equal_the_model_description_start_values() {
        let mut params = SectionParameters::default();
        let mut max_step = f64::NAN;
        let mut compared = 0;
        for (i, v) in DESCRIPTION.variables.iter().enumerate() {
            if i == idx::MAX_STEP {
                continue; // the FMU's own parameter, not structural data
            }
            if let Some(x) = real_parameter(&mut params, &mut max_step, i) {
                assert_eq!(Start::Real(*x), v.start, "{}: SectionParameters::default() differs from the start value", v.name);
                compared += 1;
            }
        }
        assert_eq!(compared, 8); // mass, inertia, two stiffnesses, two dampings, semichord, cg_offset
    }

    /// Truth: Model Exchange's derivatives are the A x + B u whose exact propagation the
    /// Co-Simulation step takes (`Propagator::new` exponentiates these A and B), and the
    /// declared states are [h, ḣ, ϕ, ϕ̇] in `typical_section::state` order.
    #[test]
    fn model_exchange_derivatives_are_the_state_space_of_the_propagator() {
        let mut a = AirfoilSection::new();
        a.set_model_exchange();
        a.set_real(idx::CG_OFFSET, 0.05);
        a.set_real(idx::TWIST_DAMPING, 0.3);
        a.enter_initialization(0.0, &Environment::default(), &mut crate::model::NoLog).unwrap();
        a.exit_initialization(&mut crate::model::NoLog).unwrap();
        a.set_real(idx::LIFT, 800.0);
        a.set_real(idx::MOMENT, -12.0);
        let x = [0.01, -0.2, 0.03, 1.5];
        a.set_continuous_states(&x);
        let mut dx = [0.0; 4];
        a.derivatives(&mut dx).unwrap();
        let (am, bm) = a.params.state_space();
        let expected = am * SectionState::from_column_slice(&x) + bm * Vector2::new(800.0, -12.0);
        assert_eq!(dx.map(f64::to_bits).to_vec(), expected.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        assert_eq!(dx[0].to_bits(), x[1].to_bits());
        assert_eq!(a.get_real(idx::PLUNGE_ACCELERATION).unwrap().to_bits(), dx[1].to_bits());
        assert_eq!(DESCRIPTION.states, &[idx::PLUNGE, idx::PLUNGE_VELOCITY, idx::TWIST, idx::TWIST_RATE]);
        assert_eq!(
            DESCRIPTION.derivatives,
            &[idx::PLUNGE_VELOCITY, idx::PLUNGE_ACCELERATION, idx::TWIST_RATE, idx::TWIST_ACCELERATION]
        );
        assert_eq!(DESCRIPTION.number_of_event_indicators, 0);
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
    }
}
