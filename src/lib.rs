//! DynamicStall: FMI 2.0 and FMI 3.0 FMUs (Co-Simulation and Model Exchange) of
//! dynamic-stall aerodynamics for a 2-D airfoil in pitch, plunge and pulsating flow, after
//! Laxman & Venkatesan, "Chaotic Response of an Airfoil due to Aeroelastic Coupling and
//! Dynamic Stall", J. Aircraft 44(4), 2007 (DOI 10.2514/1.24587). One `cdylib` serves the
//! three FMUs of `modelDescription/` (DynamicStall, AirfoilSection, PrescribedMotion).
//!
//! Crate map — data flows one way, host → `fmi2`/`fmi3` → model → `kinematics` → `aero` → `ode`:
//! - [`fmi2`], [`fmi3`]: the only unsafe code: C types, the exported `fmi2*` and `fmi3*`
//!   functions (catch_unwind, state mask, null checks), logger, FMU states. Generic over
//!   [`model::Model`]; an FMI 3.0 instance carries `stations` models (its arrays).
//! - [`fmi_common`]: what both FMI versions share, safe: the set rules, the value checks and
//!   the envelope of serialized FMU states.
//! - [`model`]: what the layer needs of a model; [`variables`]: the tables `build.rs`
//!   generates from `modelDescription/<ID>/modelDescription.xml`, one folder per FMU.
//! - [`models`]: one module per FMU, the adapters from the variable table to the physics,
//!   and the GUID → model dispatch generated from the same folders:
//!   [`models::dynamic_stall`] (parameters, inputs, substeps, outputs, state) and
//!   [`models::airfoil_section`] (the typical section behind the FMI layer).
//! - [`typical_section`]: the 2-DOF typical section of Eq. 24 and its exact propagator.
//! - [`aeroelastic`]: section + aerodynamics in one RK4, the co-simulation's cross-check.
//! - [`kinematics`]: rates from the inputs or from sampled inputs and host derivatives.
//! - [`aero`]: the aerodynamics, no FMI in sight; [`aero::polar`] reads table polars.
//! - [`ode`]: RK4; [`state_codec`]: the byte form of FMU states.

// `!(x > 0.0)` and `!(n <= limit)` are the deliberate form of a range check that also
// refuses NaN; clippy's suggested `partial_cmp` would hide that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod aero;
pub mod aeroelastic;
pub mod fmi2;
pub mod fmi3;
pub mod fmi_common;
pub mod kinematics;
pub mod model;
pub mod models;
pub mod ode;
pub mod rate_filter;
pub mod state_codec;
pub mod typical_section;
pub mod variables;
