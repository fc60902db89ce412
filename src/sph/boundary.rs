//! Boundary conditions on the model edges by layers of ghost particles that
//! complete the kernel support outside the model:
//! - *traction* edges: ghosts carry a stress whose normal part is the prescribed
//!   traction t = σ·n and whose tangential part is the mirror image of the solid's,
//!   so a uniform stress in equilibrium with the tractions is exact (patch test);
//! - *exact* edges: ghosts carry the exact solution's stress at their position;
//! - *roller* and *fixed* edges: ghosts are mirror images of the particles inside
//!   (roller: normal velocity and σ_xy odd, a symmetry plane; fixed: velocity odd).

use crate::config::{BoundarySpec, EdgeCondition};
use crate::sph::particles::{Particles, Phase};
use crate::sph::stress::Stress;

/// What a ghost contributes to its solid neighbours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GhostKind {
    /// Mirror image of `source`: same role (solid or void), reflected velocity and stress.
    Mirror,
    /// Traction ghost with edge normal along x (`normal_x`) or y: the normal
    /// components come from `prescribed`, the tangential ones from `source`.
    Traction {
        /// Whether the edge normal is along x (else y).
        normal_x: bool,
        /// Stress whose normal components are prescribed.
        prescribed: Stress,
    },
    /// A fixed stress carrier (corners between traction edges, exact edges).
    Carrier(Stress),
}

/// One ghost particle outside the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ghost {
    /// Position (fixed, or mirrored from the source each step).
    pub position: [f64; 2],
    /// Particle whose state is copied, if any.
    pub source: Option<usize>,
    /// Sign applied to each velocity component of the source.
    pub velocity_sign: [f64; 2],
    /// Sign applied to the source's σ_xy.
    pub shear_sign: f64,
    /// Mirror lines applied to the source position, as (axis, line coordinate), in order.
    pub mirrors: [Option<(usize, f64)>; 2],
    /// The ghost's kind.
    pub kind: GhostKind,
}

/// The state a ghost presents to its neighbours at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GhostState {
    /// Whether it deforms with the solid (mirror of a solid) or only carries stress.
    pub solid: bool,
    /// Position.
    pub position: [f64; 2],
    /// Velocity.
    pub velocity: [f64; 2],
    /// Stress.
    pub stress: Stress,
}

/// The lattice on which particles and ghosts lie: cells of size dx covering
/// [x0, x0 + nx dx] × [y0, y0 + ny dx], particles at cell centres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Lower-left corner.
    pub origin: [f64; 2],
    /// Cells in x.
    pub nx: usize,
    /// Cells in y.
    pub ny: usize,
    /// Spacing.
    pub dx: f64,
}

impl Lattice {
    /// Centre of cell (i, j) (may lie outside the model for ghost cells).
    pub fn centre(&self, i: i64, j: i64) -> [f64; 2] {
        [self.origin[0] + (i as f64 + 0.5) * self.dx, self.origin[1] + (j as f64 + 0.5) * self.dx]
    }

    /// Particle index of an interior cell (row-major in x).
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }
}

/// Builds the ghost layers (`layers` cells deep) around the lattice for the
/// boundary conditions; `exact` gives the exact solution's stress where edges ask for it.
pub fn build_ghosts(
    lattice: &Lattice,
    spec: &BoundarySpec,
    layers: usize,
    exact: Option<&dyn Fn([f64; 2]) -> Stress>,
) -> Result<Vec<Ghost>, String> {
    if spec.uses_exact() && exact.is_none() {
        return Err("boundary: an edge has type = \"exact\" but the scene has no exact solution (only the kirsch and lined-circular cases have one)".into());
    }
    let n = layers as i64;
    let (nx, ny) = (lattice.nx as i64, lattice.ny as i64);
    let mut ghosts = Vec::new();
    for j in -n..ny + n {
        for i in -n..nx + n {
            if (0..nx).contains(&i) && (0..ny).contains(&j) {
                continue;
            }
            ghosts.push(resolve(lattice, spec, i, j, exact));
        }
    }
    Ok(ghosts)
}

/// The x-edge and y-edge a cell lies beyond, if any.
fn beyond(lattice: &Lattice, spec: &BoundarySpec, i: i64, j: i64) -> (Option<EdgeCondition>, Option<EdgeCondition>) {
    let ex = if i < 0 {
        Some(spec.left)
    } else if i >= lattice.nx as i64 {
        Some(spec.right)
    } else {
        None
    };
    let ey = if j < 0 {
        Some(spec.bottom)
    } else if j >= lattice.ny as i64 {
        Some(spec.top)
    } else {
        None
    };
    (ex, ey)
}

fn mirror_index(i: i64, n: i64) -> i64 {
    if i < 0 { -1 - i } else { 2 * n - 1 - i }
}

fn edge_line(lattice: &Lattice, axis: usize, low: bool) -> f64 {
    let len = if axis == 0 { lattice.nx } else { lattice.ny } as f64 * lattice.dx;
    lattice.origin[axis] + if low { 0.0 } else { len }
}

/// Prescribed stress of a traction edge: σ·n = t with outward normal n.
fn traction_stress(t: [f64; 2], axis: usize, low: bool) -> Stress {
    let s = if low { -1.0 } else { 1.0 };
    if axis == 0 {
        Stress { xx: s * t[0], xy: s * t[1], ..Stress::ZERO }
    } else {
        Stress { yy: s * t[1], xy: s * t[0], ..Stress::ZERO }
    }
}

fn resolve(
    lattice: &Lattice,
    spec: &BoundarySpec,
    i: i64,
    j: i64,
    exact: Option<&dyn Fn([f64; 2]) -> Stress>,
) -> Ghost {
    let position = lattice.centre(i, j);
    let (ex, ey) = beyond(lattice, spec, i, j);
    let inside = ex.is_none() && ey.is_none();
    if inside {
        let source = lattice.index(i as usize, j as usize);
        return Ghost {
            position,
            source: Some(source),
            velocity_sign: [1.0, 1.0],
            shear_sign: 1.0,
            mirrors: [None, None],
            kind: GhostKind::Mirror,
        };
    }
    // Mirror edges take precedence: reflect into the model (or into another ghost region).
    for (axis, edge) in [(0usize, ex), (1usize, ey)] {
        let Some(edge) = edge else { continue };
        if !edge.is_mirror() {
            continue;
        }
        let (mi, mj) =
            if axis == 0 { (mirror_index(i, lattice.nx as i64), j) } else { (i, mirror_index(j, lattice.ny as i64)) };
        let low = if axis == 0 { i < 0 } else { j < 0 };
        let mut g = resolve(lattice, spec, mi, mj, exact);
        let line = edge_line(lattice, axis, low);
        let fixed = matches!(edge, EdgeCondition::Fixed);
        if fixed {
            g.velocity_sign = [-g.velocity_sign[0], -g.velocity_sign[1]];
        } else {
            g.velocity_sign[axis] = -g.velocity_sign[axis];
            g.shear_sign = -g.shear_sign;
        }
        g.kind = match g.kind {
            GhostKind::Mirror => GhostKind::Mirror,
            GhostKind::Traction { normal_x, prescribed } => {
                GhostKind::Traction { normal_x, prescribed: if fixed { prescribed } else { prescribed.reflected() } }
            }
            GhostKind::Carrier(s) => GhostKind::Carrier(if fixed { s } else { s.reflected() }),
        };
        g.mirrors = match g.mirrors {
            [None, _] => [Some((axis, line)), None],
            [Some(m), _] => [Some(m), Some((axis, line))],
        };
        g.position = position;
        return g;
    }
    // Only traction or exact edges remain.
    if matches!(ex, Some(EdgeCondition::Exact)) || matches!(ey, Some(EdgeCondition::Exact)) {
        let s = exact.map(|f| f(position)).unwrap_or(Stress::ZERO);
        return Ghost {
            position,
            source: None,
            velocity_sign: [0.0, 0.0],
            shear_sign: 1.0,
            mirrors: [None, None],
            kind: GhostKind::Carrier(s),
        };
    }
    let tx = match ex {
        Some(EdgeCondition::Traction { traction }) => Some(traction_stress(traction, 0, i < 0)),
        _ => None,
    };
    let ty = match ey {
        Some(EdgeCondition::Traction { traction }) => Some(traction_stress(traction, 1, j < 0)),
        _ => None,
    };
    match (tx, ty) {
        (Some(a), Some(b)) => Ghost {
            position,
            source: None,
            velocity_sign: [0.0, 0.0],
            shear_sign: 1.0,
            mirrors: [None, None],
            kind: GhostKind::Carrier(Stress { xx: a.xx, yy: b.yy, xy: 0.5 * (a.xy + b.xy), zz: 0.0 }),
        },
        (Some(prescribed), None) | (None, Some(prescribed)) => {
            let normal_x = tx.is_some();
            let (mi, mj) = if normal_x {
                (mirror_index(i, lattice.nx as i64), j)
            } else {
                (i, mirror_index(j, lattice.ny as i64))
            };
            Ghost {
                position,
                source: Some(lattice.index(mi as usize, mj as usize)),
                velocity_sign: [0.0, 0.0],
                shear_sign: 1.0,
                mirrors: [None, None],
                kind: GhostKind::Traction { normal_x, prescribed },
            }
        }
        (None, None) => unreachable!("a ghost cell lies beyond at least one edge"),
    }
}

impl Ghost {
    /// The ghost's state from its source particle; `load_factor` scales prescribed
    /// stresses (1 except during a load ramp).
    pub fn state(&self, particles: &Particles, load_factor: f64) -> GhostState {
        let mut position = self.position;
        let mut velocity = [0.0; 2];
        let mut solid = false;
        let mut source_stress = Stress::ZERO;
        if let Some(s) = self.source {
            let p = particles.position[s];
            position = p;
            for (axis, line) in self.mirrors.iter().flatten() {
                position[*axis] = 2.0 * line - position[*axis];
            }
            if self.mirrors.iter().all(Option::is_none) {
                position = self.position;
            }
            let v = particles.velocity[s];
            velocity = [v[0] * self.velocity_sign[0], v[1] * self.velocity_sign[1]];
            let st = particles.stress[s];
            source_stress = Stress { xy: st.xy * self.shear_sign, ..st };
            solid = particles.phase[s] == Phase::Solid;
        }
        match self.kind {
            GhostKind::Mirror => GhostState { solid, position, velocity, stress: source_stress },
            GhostKind::Traction { normal_x, prescribed } => {
                let p = prescribed.scale(load_factor);
                let stress = if normal_x {
                    Stress { xx: p.xx, xy: p.xy, ..source_stress }
                } else {
                    Stress { yy: p.yy, xy: p.xy, ..source_stress }
                };
                GhostState { solid: false, position: self.position, velocity: [0.0; 2], stress }
            }
            GhostKind::Carrier(s) => {
                GhostState { solid: false, position: self.position, velocity: [0.0; 2], stress: s.scale(load_factor) }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice() -> Lattice {
        Lattice { origin: [-1.0, -1.0], nx: 4, ny: 4, dx: 0.5 }
    }

    #[test]
    fn ghost_layers_cover_the_ring() {
        let g = build_ghosts(&lattice(), &BoundarySpec::all(EdgeCondition::Roller), 2, None).unwrap();
        assert_eq!(g.len(), 8 * 8 - 16);
    }

    #[test]
    fn roller_mirrors_reflect_position_and_normal_velocity() {
        let lat = lattice();
        let mut spec = BoundarySpec::all(EdgeCondition::Traction { traction: [0.0, 0.0] });
        spec.left = EdgeCondition::Roller;
        let g = build_ghosts(&lat, &spec, 1, None).unwrap();
        // ghost left of cell (0, 1)
        let ghost =
            g.iter().find(|g| (g.position[0] + 1.25).abs() < 1e-12 && (g.position[1] + 0.25).abs() < 1e-12).unwrap();
        assert_eq!(ghost.source, Some(lat.index(0, 1)));
        assert_eq!(ghost.velocity_sign, [-1.0, 1.0]);
        assert_eq!(ghost.shear_sign, -1.0);
        assert_eq!(ghost.mirrors[0], Some((0, -1.0)));
    }

    #[test]
    fn traction_ghost_carries_the_normal_traction() {
        let lat = lattice();
        let spec = BoundarySpec::all(EdgeCondition::Traction { traction: [0.0, -2.0] });
        let g = build_ghosts(&lat, &spec, 1, None).unwrap();
        // above the top edge: σ·(0, 1) = (σxy, σyy) = (0, −2)
        let top = g.iter().find(|g| g.position[1] > 1.0 && g.position[0].abs() < 0.5).unwrap();
        match top.kind {
            GhostKind::Traction { normal_x: false, prescribed } => {
                assert_eq!(prescribed.yy, -2.0);
                assert_eq!(prescribed.xy, 0.0);
            }
            k => panic!("{k:?}"),
        }
        // below the bottom edge, n = (0, −1): t = (−σxy, −σyy) = (0, −2) gives σyy = +2
        let bottom = g.iter().find(|g| g.position[1] < -1.0 && g.position[0].abs() < 0.5).unwrap();
        match bottom.kind {
            GhostKind::Traction { prescribed, .. } => assert_eq!(prescribed.yy, 2.0),
            k => panic!("{k:?}"),
        }
    }

    #[test]
    fn exact_edges_need_an_exact_solution() {
        let e = build_ghosts(&lattice(), &BoundarySpec::all(EdgeCondition::Exact), 1, None).unwrap_err();
        assert!(e.contains("exact"));
    }

    #[test]
    fn rigid_motion_restraint() {
        let mut s = BoundarySpec::all(EdgeCondition::Traction { traction: [0.0; 2] });
        assert!(!s.restrains_rigid_motion());
        s.left = EdgeCondition::Roller;
        s.bottom = EdgeCondition::Roller;
        assert!(s.restrains_rigid_motion());
    }
}
