//! From a scene to the discrete model: building the particle lattice, regions,
//! materials, ghosts and cracks ([`build`]), the Weibull heterogeneity
//! ([`heterogeneity`]) and the stages' birth and death ([`stages`]).

pub mod build;
pub mod heterogeneity;
pub mod layout;
pub mod stages;

pub use crate::sph::model::{ExactStress, Model};
pub use build::BuildError;
