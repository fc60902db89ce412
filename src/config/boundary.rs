//! Conditions on the four edges of the rectangular model (plain data; the ghost
//! particles that impose them are built in `sph::boundary`).

use serde::{Deserialize, Serialize};

/// The condition on one model edge.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum EdgeCondition {
    /// Prescribed traction t = σ·n (Pa) with n the outward normal; [0, 0] is a free edge.
    Traction {
        /// Traction vector (tx, ty) in Pa.
        traction: [f64; 2],
    },
    /// Normal velocity zero, no shear traction.
    Roller,
    /// Velocity zero.
    Fixed,
    /// Stress of the scene's exact solution (only for cases that have one).
    Exact,
}

impl EdgeCondition {
    /// Whether the edge is imposed by mirror ghosts (roller, fixed).
    pub fn is_mirror(&self) -> bool {
        matches!(self, EdgeCondition::Roller | EdgeCondition::Fixed)
    }
}

/// Conditions on the four edges of the rectangular model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySpec {
    /// Edge x = −W/2.
    pub left: EdgeCondition,
    /// Edge x = +W/2.
    pub right: EdgeCondition,
    /// Edge y = −H/2.
    pub bottom: EdgeCondition,
    /// Edge y = +H/2.
    pub top: EdgeCondition,
}

impl BoundarySpec {
    /// The same condition on all four edges.
    pub fn all(c: EdgeCondition) -> Self {
        Self { left: c, right: c, bottom: c, top: c }
    }

    /// Whether any edge takes the exact solution.
    pub fn uses_exact(&self) -> bool {
        [self.left, self.right, self.bottom, self.top].iter().any(|e| matches!(e, EdgeCondition::Exact))
    }

    /// Whether the model is held against rigid-body translation in x and in y.
    pub fn restrains_rigid_motion(&self) -> bool {
        let edges = [self.left, self.right, self.bottom, self.top];
        let any_fixed = edges.iter().any(|e| matches!(e, EdgeCondition::Fixed));
        let roller = |e: &EdgeCondition| matches!(e, EdgeCondition::Roller);
        any_fixed || ((roller(&self.left) || roller(&self.right)) && (roller(&self.bottom) || roller(&self.top)))
    }
}
