//! The SPH discretisation: kernels, neighbour search, the particle state, the
//! materials and constitutive update, the corrected gradient and the own-side strain at
//! material interfaces, one module per force term, ghost boundaries, the failure
//! criterion, the discrete model and the [`Simulation`] that evaluates and advances it.

pub mod boundary;
pub mod constitutive;
pub mod error;
pub mod failure;
pub mod forces;
pub mod gradient;
pub mod interface;
pub mod kernel;
pub mod material;
pub mod model;
pub mod neighbours;
pub mod particles;
pub mod rows;
pub mod simulation;
pub mod stiffness;
pub mod stress;
pub mod tensor2;

pub use error::SolverError;
pub use model::Model;
pub use simulation::Simulation;
