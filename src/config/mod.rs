//! The scene as plain data: the TOML schema (scene, solver settings, materials, edge
//! conditions, case parameters), its validation, and the built-in scenes. No physics.

pub mod boundary;
pub mod builtin;
pub mod case;
pub mod material;
pub mod scene;

pub use boundary::{BoundarySpec, EdgeCondition};
pub use case::CaseSpec;
pub use material::{EosParameters, MaterialSpec};
pub use scene::*;
