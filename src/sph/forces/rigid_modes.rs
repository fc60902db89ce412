//! Removal of the rigid modes: the net force F = Σ f_i and moment M = Σ r_i × f_i of the
//! solids about their centre of mass are taken out as the rigid accelerations F/Σm and
//! M/I (I = Σ m |r|²), for a model without supports whose release after failures would
//! otherwise drift (standard free-body correction, e.g. Belytschko et al. 2014, §6.5).

/// Subtracts m_i (F/Σm + ω̇ × r_i) from the force and the rigid acceleration from the
/// acceleration of each listed solid, with ω̇ = M/I.
pub fn remove(
    solid: &[usize],
    mass: &[f64],
    position: &[[f64; 2]],
    force: &mut [[f64; 2]],
    acceleration: &mut [[f64; 2]],
) {
    let total_mass: f64 = solid.iter().map(|&i| mass[i]).sum();
    let mut centre = [0.0; 2];
    let mut net = [0.0; 2];
    for &i in solid {
        for a in 0..2 {
            centre[a] += mass[i] * position[i][a] / total_mass;
            net[a] += force[i][a];
        }
    }
    let (mut moment, mut inertia) = (0.0, 0.0);
    for &i in solid {
        let r = [position[i][0] - centre[0], position[i][1] - centre[1]];
        moment += r[0] * force[i][1] - r[1] * force[i][0];
        inertia += mass[i] * (r[0] * r[0] + r[1] * r[1]);
    }
    let spin = if inertia > 0.0 { moment / inertia } else { 0.0 };
    for &i in solid {
        let r = [position[i][0] - centre[0], position[i][1] - centre[1]];
        let rigid = [net[0] / total_mass - spin * r[1], net[1] / total_mass + spin * r[0]];
        for a in 0..2 {
            force[i][a] -= mass[i] * rigid[a];
            acceleration[i][a] -= rigid[a];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaves_zero_net_force_and_moment() {
        let n = 7;
        let mass: Vec<f64> = (0..n).map(|i| 1.0 + 0.3 * i as f64).collect();
        let position: Vec<[f64; 2]> =
            (0..n).map(|i| [(i as f64 * 1.7).sin() * 3.0, (i as f64 * 0.9).cos() * 2.0]).collect();
        let mut force: Vec<[f64; 2]> = (0..n).map(|i| [1.0 + i as f64, 2.0 - 0.5 * i as f64]).collect();
        let mut acc: Vec<[f64; 2]> = (0..n).map(|i| [force[i][0] / mass[i], force[i][1] / mass[i]]).collect();
        let solid: Vec<usize> = (0..n).filter(|&i| i != 3).collect();
        let before3 = (force[3], acc[3]);
        remove(&solid, &mass, &position, &mut force, &mut acc);
        let total: f64 = solid.iter().map(|&i| mass[i]).sum();
        let c: [f64; 2] = [0, 1].map(|a| solid.iter().map(|&i| mass[i] * position[i][a]).sum::<f64>() / total);
        let (mut net, mut moment, mut net_ma) = ([0.0; 2], 0.0, [0.0; 2]);
        for &i in &solid {
            net = [net[0] + force[i][0], net[1] + force[i][1]];
            net_ma = [net_ma[0] + mass[i] * acc[i][0], net_ma[1] + mass[i] * acc[i][1]];
            moment += (position[i][0] - c[0]) * force[i][1] - (position[i][1] - c[1]) * force[i][0];
        }
        assert!(net[0].abs() < 1e-12 && net[1].abs() < 1e-12 && moment.abs() < 1e-12, "{net:?} {moment}");
        assert!(net_ma[0].abs() < 1e-12 && net_ma[1].abs() < 1e-12);
        assert_eq!((force[3], acc[3]), before3, "particles not listed are left alone");
    }
}
