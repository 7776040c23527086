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
use super::{AeroConfig, AirfoilKind};
use crate::polar::Polar;
use std::sync::Arc;

/// The terms of one Mach number for one airfoil.
#[derive(Clone, Debug)]
pub struct MachTerms {
    pub factors: MachFactors,
    pub airfoil: StaticAirfoil,
    pub state: StateCoefficients,
    /// Eqs. A4, A6 factors (NACA 0012), computed at the first stalled instant.
    stall: Option<StallMachTerms>,
    /// Eqs. 1, 4 coefficients, computed at the first load evaluation.
    load: Option<LoadCoefficients>,
}

impl MachTerms {
    /// The terms of `cfg`'s airfoil at Mach number `mach`; stall and load terms deferred.
    #[inline]
    pub fn new(cfg: &AeroConfig, mach: f64) -> Self {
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
    pub fn stall_deltas(&mut self, cfg: &AeroConfig, alpha_deg: f64) -> StallDeltas {
        match (cfg.airfoil, cfg.polar.as_deref()) {
            (AirfoilKind::Table, Some(polar)) => {
                let d = polar.deviations(alpha_deg);
                StallDeltas { lift: d.delta_cz, moment: d.delta_cm, drag: d.delta_cd }
            }
            _ if self.airfoil.is_stalled_naca0012(alpha_deg) => {
                let mach = self.factors.mach;
                let t = *self.stall.get_or_insert_with(|| StallMachTerms::at_mach(mach));
                self.airfoil.stall_deltas_with(alpha_deg, &t)
            }
            _ => StallDeltas::default(),
        }
    }

    /// The load coefficients of Eqs. 1, 4 at this Mach number.
    #[inline]
    pub fn load(&mut self) -> LoadCoefficients {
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
