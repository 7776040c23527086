//! A per-instance memo of everything that depends on the Mach number alone: the powers
//! and roots of M, the airfoil's Mach constants (Eqs. A1–A6), the state coefficients
//! (λ, σ, α̃ of Eq. 2) and the load coefficients (s, k̃, σ̃m, sm, σ0m of Eqs. 1, 4).
//!
//! Among them are five transcendental functions (three arctangents, an exponential and
//! a power). At a constant Mach number — a fixed `mach_number`, or a constant velocity —
//! they are the same at every instant, and the memo computes them once. With a varying
//! velocity each instant has its own Mach number and the memo recomputes; the stall and
//! load terms are then computed only when needed (stalled; loads asked for), as without it.
//!
//! The memo is keyed on what the terms are a function of — the Mach number's bits, the
//! airfoil kind and, for a table, the polar itself (held, so its address cannot be
//! reused while it is the key) — so a hit returns exactly what a fresh evaluation would:
//! results do not depend on the memo's history.

use super::airfoil::{StallDeltas, StallMachTerms, StaticAirfoil};
use super::coefficients::{LoadCoefficients, MachFactors, StateCoefficients};
use super::scalar::Scalar;
use super::{AeroConfig, AirfoilKind, StallBranch};
use crate::aero::polar::Polar;
use std::sync::Arc;

/// The terms of one Mach number for one airfoil. `T = f64`: values (what the memo
/// holds); a dual `T` carries the derivatives of every term along that of the Mach number
/// (built fresh, never memoized: see `derivatives.rs`).
#[derive(Clone, Debug)]
pub struct MachTerms<T = f64> {
    pub factors: MachFactors<T>,
    pub airfoil: StaticAirfoil<T>,
    pub state: StateCoefficients<T>,
    /// Eqs. A4, A6 factors (NACA 0012), computed at the first stalled instant.
    stall: Option<StallMachTerms<T>>,
    /// Eqs. 1, 4 coefficients, computed at the first load evaluation.
    load: Option<LoadCoefficients<T>>,
}

impl<T: Scalar> MachTerms<T> {
    /// The terms of `cfg`'s airfoil at Mach number `mach`; stall and load terms deferred.
    #[inline]
    pub fn new(cfg: &AeroConfig, mach: T) -> Self {
        let factors = MachFactors::new(mach);
        Self {
            factors,
            airfoil: StaticAirfoil::for_config(cfg, &factors),
            state: StateCoefficients::from_factors(&factors),
            stall: None,
            load: None,
        }
    }

    /// ΔCz, ΔCm, ΔCd at effective angle `alpha_deg`: the table's deviations, or
    /// Appendix I's deltas (see [`StaticAirfoil::stall_deltas`]).
    #[inline(always)]
    pub fn stall_deltas(&mut self, cfg: &AeroConfig, alpha_deg: T) -> StallDeltas<T> {
        self.stall_deltas_in(cfg, alpha_deg, StallBranch::Natural)
    }

    /// [`MachTerms::stall_deltas`] on a given branch of Appendix I's stall switch: the
    /// branch of `alpha_deg` itself (`Natural`), or the one frozen at the last event of
    /// Model Exchange. A table's deviations have no switch and ignore `branch`.
    #[inline(always)]
    pub fn stall_deltas_in(&mut self, cfg: &AeroConfig, alpha_deg: T, branch: StallBranch) -> StallDeltas<T> {
        match (cfg.airfoil, cfg.polar.as_deref()) {
            (AirfoilKind::Table, Some(polar)) => {
                let d = polar.deviations(alpha_deg);
                StallDeltas { lift: d.delta_cz, moment: d.delta_cm, drag: d.delta_cd }
            }
            _ => {
                let stalled = match branch {
                    StallBranch::Natural => self.airfoil.is_stalled_naca0012(alpha_deg),
                    StallBranch::Frozen { stalled } => {
                        stalled && self.airfoil.kind == AirfoilKind::Naca0012 && !alpha_deg.re().is_nan()
                    }
                };
                if !stalled {
                    return StallDeltas::zero();
                }
                let mach = self.factors.mach;
                let t = *self.stall.get_or_insert_with(|| StallMachTerms::at_mach(mach));
                match branch {
                    StallBranch::Natural => self.airfoil.stall_deltas_with(alpha_deg, &t),
                    StallBranch::Frozen { .. } => self.airfoil.stalled_branch_deltas(alpha_deg, &t),
                }
            }
        }
    }

    /// The load coefficients of Eqs. 1, 4 at this Mach number.
    #[inline]
    pub fn load(&mut self) -> LoadCoefficients<T> {
        let factors = self.factors;
        *self.load.get_or_insert_with(|| LoadCoefficients::from_factors(&factors))
    }
}

/// The memo: the terms of the last Mach number asked for, and their key (see the
/// module docs). Not part of an instance's state: rebuilt on demand, it never changes a
/// result. A miss overwrites the terms in place.
#[derive(Clone, Debug)]
pub struct MachCache {
    /// false until the first `terms`: `terms` then hold a placeholder.
    valid: bool,
    mach_bits: u64,
    airfoil: AirfoilKind,
    polar: Option<Arc<Polar>>,
    terms: MachTerms,
}

impl Default for MachCache {
    fn default() -> Self {
        let placeholder = AeroConfig::default();
        Self {
            valid: false,
            mach_bits: 0,
            airfoil: placeholder.airfoil,
            polar: None,
            terms: MachTerms::new(&placeholder, 0.0),
        }
    }
}

impl MachCache {
    pub fn new() -> Self {
        Self::default()
    }

    /// The terms of `cfg`'s airfoil at Mach number `mach`, computed if not memoized.
    #[inline(always)]
    pub fn terms(&mut self, cfg: &AeroConfig, mach: f64) -> &mut MachTerms {
        let hit = self.valid
            && self.mach_bits == mach.to_bits()
            && self.airfoil == cfg.airfoil
            && match (&self.polar, &cfg.polar) {
                (None, None) => true,
                (Some(a), Some(b)) => Arc::ptr_eq(a, b),
                _ => false,
            };
        if !hit {
            self.fill(cfg, mach);
        }
        &mut self.terms
    }

    /// The miss path, out of line (at every instant in pulsating flow, where each instant
    /// has its own Mach number).
    #[inline(never)]
    fn fill(&mut self, cfg: &AeroConfig, mach: f64) {
        let same_polar = match (&self.polar, &cfg.polar) {
            (None, None) => true,
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            _ => false,
        };
        if !same_polar {
            self.polar = cfg.polar.clone();
        }
        self.valid = true;
        self.mach_bits = mach.to_bits();
        self.airfoil = cfg.airfoil;
        self.terms = MachTerms::new(cfg, mach);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aero::{AeroState, ModelKind, Motion};

    /// A motion in deep stall at velocity `v` (so that M = v/330 changes with it).
    fn motion(v: f64, pitch_deg: f64) -> Motion {
        Motion {
            pitch_rad: pitch_deg.to_radians(),
            pitch_rate_radps: 0.7,
            pitch_acc_radps2: -3.0,
            plunge_vel_mps: 0.4,
            velocity_mps: v,
            velocity_rate_mps2: 2.5,
            ..Motion::default()
        }
    }

    fn polar(scale: f64) -> Arc<Polar> {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription/DynamicStall/resources/naca0012_M0.3.csv"))
            .expect("shipped polar");
        let p = Polar::parse(&text, "naca0012_M0.3.csv").expect("parses");
        let n = p.alpha_deg.len();
        let cl: Vec<f64> = p.cl.iter().map(|c| c * scale).collect();
        Arc::new(Polar::from_rows("scaled.csv", p.alpha_deg.clone(), cl, p.cd.clone(), p.cm.clone()).unwrap_or_else(|e| {
            panic!("{n} rows: {e:?}")
        }))
    }

    /// Truth: a fresh evaluation (no memo). Whatever the memo held before — another Mach
    /// number, another airfoil, another polar at possibly the same address — the memoized
    /// derivatives, rate bound and loads are the fresh ones, bit for bit.
    #[test]
    fn memo_never_changes_a_result() {
        let x = AeroState::from_fn(|i, _| 0.1 * (i as f64 + 1.0));
        let mut cache = MachCache::new();
        let mut checked = 0;
        for model in [ModelKind::Petot, ModelKind::Modified, ModelKind::QuasiSteady] {
            let mut configs = vec![
                AeroConfig { model, ..AeroConfig::default() },
                AeroConfig { model, airfoil: AirfoilKind::Naca23010, ..AeroConfig::default() },
                AeroConfig { model, mach_from_velocity: false, mach_number: 0.45, ..AeroConfig::default() },
            ];
            for scale in [1.0, 0.8] {
                configs.push(AeroConfig { model, airfoil: AirfoilKind::Table, polar: Some(polar(scale)), ..AeroConfig::default() });
            }
            // Each config twice in a row (hits) and interleaved with the others (misses),
            // at repeated and at new velocities, attached and stalled.
            for round in 0..2 {
                for cfg in configs.iter().chain(configs.iter().rev()) {
                    for (v, pitch) in [(99.0, 18.0), (99.0, 18.0), (120.0, 4.0), (99.0, 22.0), (140.0, -17.0)] {
                        let m = motion(v + round as f64, pitch);
                        let fresh = cfg.at_motion(&m);
                        let memo = cfg.at_motion_cached(&m, &mut cache);
                        assert_eq!(memo.derivatives(&x), fresh.derivatives(&x), "{cfg:?} at {m:?}");
                        assert_eq!(memo.fastest_rate_per_s().to_bits(), fresh.fastest_rate_per_s().to_bits());
                        assert_eq!(memo.loads_cached(&x, &mut cache), fresh.loads(&x), "{cfg:?} at {m:?}");
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, 3 * 2 * 10 * 5);
    }

    /// A table swapped for another (a new polar, as after re-initialization) is not served
    /// from the memo of the old one: the lift equations follow the new table.
    #[test]
    fn a_new_polar_is_a_miss() {
        let x = AeroState::zeros();
        let m = motion(99.0, 8.0);
        let mut cache = MachCache::new();
        let a = AeroConfig { airfoil: AirfoilKind::Table, polar: Some(polar(1.0)), ..AeroConfig::default() };
        let b = AeroConfig { polar: Some(polar(0.5)), ..a.clone() };
        let da = a.at_motion_cached(&m, &mut cache).derivatives(&x);
        let db = b.at_motion_cached(&m, &mut cache).derivatives(&x);
        assert_eq!(db, b.at_motion(&m).derivatives(&x));
        assert_ne!(da, db, "half the lift slope must change dΓ1/dt");
    }
}
