//! # iksph — 2P-IKSPH for elastic-brittle solids with water-pressure-driven fracture
//!
//! A 2D smoothed-particle-hydrodynamics solver after the paper in
//! `shared/seed/2p-iksph-paper.md` (equation numbers in comments refer to it), with
//! the cases of `shared/spec/cases.md`, and a harness that checks it against exact
//! solutions and a FEniCSx finite-element reference.
//!
//! Conventions, once for the whole crate:
//! - SI units: m, Pa, kg, s; forces per metre of thickness.
//! - Stresses are **tension positive**; a pressure p (water, confinement) is a
//!   positive number and acts as the stress −p I.
//! - 2D **plane strain**: ε_zz = 0, σ_zz is tracked and output; principal stresses
//!   σ1 ≥ σ3 are the in-plane ones, the failure criterion sees σ_zz too.
//! - The model is a rectangle centred on the origin, filled with a lattice of
//!   particles of spacing dx at cell centres.

pub mod analytic;
pub mod boundary;
pub mod builtin;
pub mod casejson;
pub mod cases;
pub mod converge;
pub mod fracture;
pub mod geometry;
pub mod interp;
pub mod kernel;
pub mod material;
pub mod model;
pub mod neighbours;
pub mod output;
pub mod particles;
pub mod plot;
pub mod pressurization;
pub mod probes;
pub mod scene;
pub mod solver;
pub mod stress;
pub mod verify;
pub mod vtu;
