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

// Layers, lowest first; each depends only on those above it in this list.
/// The built-in cases of cases.md: setup, exact solutions and probe sets.
pub mod cases;
/// The scene as plain data (TOML schema, validation, built-in scenes).
pub mod config;
/// Signed-distance shapes, the horseshoe, segments and lining zones (pure geometry).
pub mod geometry;
/// Output files: VTU/PVD snapshots, the run writer, the case JSON.
pub mod io;
/// Building the discrete model from a scene; stages (birth and death); heterogeneity.
pub mod model;
/// Protocols: relaxation, the staged run, the paper's step schedule, fracturing and pressurization.
pub mod protocol;
/// Figures (plotters) and report pages.
pub mod report;
/// The SPH discretisation: kernels, neighbours, particles, constitutive update, forces, the simulation.
pub mod sph;
/// The Guzeng study: conditions, jobs, the local runner, the merge and the study report.
pub mod study;
/// Fixtures shared by the unit tests.
#[cfg(test)]
mod test_support;
/// The harness: FEM reference, probes, interpolation, metrics, convergence sweeps.
pub mod verify;
