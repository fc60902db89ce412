//! Water coupling of a fracturing run: the water group follows the fissures (paper §4.3,
//! group discrimination).

use crate::geometry::distance_to_segment;
use crate::sph::neighbours::ProbeGrid;
use crate::sph::particles::Group;

/// One hop of the group discrimination (paper §4.3 steps 2–3): every fissure particle
/// within `search_radius` (d_t) of a water particle, or of a pressurised crack segment,
/// joins the water group. Returns the particles that became wet (ascending), so that
/// water moves one d_t per call and follows connected cracks only.
pub fn wet_fissures(
    positions: &[[f64; 2]],
    groups: &[Group],
    cracks: &[([f64; 2], [f64; 2])],
    search_radius: f64,
) -> Vec<usize> {
    let water: Vec<[f64; 2]> =
        positions.iter().zip(groups).filter(|(_, g)| **g == Group::Water).map(|(x, _)| *x).collect();
    let radius = search_radius * (1.0 + 1e-9);
    let grid = ProbeGrid::new(&water, radius);
    (0..positions.len())
        .filter(|&i| groups[i] == Group::Fissure)
        .filter(|&i| {
            let x = positions[i];
            !grid.near(x).is_empty() || cracks.iter().any(|(a, b)| distance_to_segment(x, *a, *b) <= radius)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn water_moves_one_search_radius_per_hop_and_only_along_fissures() {
        // a chain of fissures along x from the water at x = 0, and an isolated fissure at y = 5
        let dx = 0.1;
        let mut pos = vec![[0.0, 0.0]];
        let mut groups = vec![Group::Water];
        for k in 1..=5 {
            pos.push([k as f64 * dx, 0.0]);
            groups.push(Group::Fissure);
        }
        pos.push([0.3, 5.0]);
        groups.push(Group::Fissure);
        let d_t = 2.5 * dx;
        let mut hops = Vec::new();
        loop {
            let wet = wet_fissures(&pos, &groups, &[], d_t);
            if wet.is_empty() {
                break;
            }
            for &i in &wet {
                groups[i] = Group::Water;
            }
            hops.push(wet);
        }
        assert_eq!(hops, vec![vec![1, 2], vec![3, 4], vec![5]]);
        assert_eq!(groups[6], Group::Fissure, "the isolated fissure stays dry");
        // a crack segment is a water source too
        let groups = vec![Group::None, Group::Fissure, Group::Fissure];
        let pos = vec![[0.0, 0.0], [0.0, 0.2], [0.0, 1.0]];
        assert_eq!(wet_fissures(&pos, &groups, &[([-1.0, 0.0], [1.0, 0.0])], 0.25), vec![1]);
    }
}
