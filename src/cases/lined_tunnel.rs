//! Case `lined-tunnel` (cases.md): a horseshoe tunnel excavated, lined and pressurised in a stressed rock mass; in-situ stress, setup and probe sets.

use super::probes::{FACE_OFFSET, ProbeBuilder};
use super::{CaseSetup, solid};
use crate::config::{BoundarySpec, EdgeCondition, Scene, StageAction, StageSpec};
use crate::geometry::{HorseshoeGeometry, Shape};

/// In-situ stress σ0 = diag(K0 σ_v, σ_v) with σ_v = −ρ g d of the rock at `depth`; cases.md.
pub fn in_situ_stress(scene: &Scene, depth: f64, gravity: f64, lateral_ratio: f64) -> [f64; 3] {
    let rho = scene.materials["rock"].rho;
    let sv = -rho * gravity * depth;
    [lateral_ratio * sv, sv, 0.0]
}

/// Rock, lining band and core; rollers left and bottom, σ0 tractions right and top; stages in-situ, excavation
/// (support stress (1 − λ) σ0), lining, operation (the core pressurised).
pub fn setup(
    s0: [f64; 3],
    span: f64,
    height: f64,
    lining_thickness: f64,
    stress_release_ratio: f64,
    internal_pressure: f64,
) -> CaseSetup {
    let origin = [0.0, 0.0];
    let support = [
        (1.0 - stress_release_ratio) * s0[0],
        (1.0 - stress_release_ratio) * s0[1],
        (1.0 - stress_release_ratio) * s0[2],
    ];
    CaseSetup {
        regions: vec![
            solid("rock", "rock", None),
            solid(
                "lining",
                "rock",
                Some(Shape::HorseshoeLining { centre: origin, span, height, thickness: lining_thickness }),
            ),
            solid("core", "rock", Some(Shape::Horseshoe { centre: origin, span, height, inset: lining_thickness })),
        ],
        boundary: BoundarySpec {
            left: EdgeCondition::Roller,
            bottom: EdgeCondition::Roller,
            right: EdgeCondition::Traction { traction: [s0[0], 0.0] },
            top: EdgeCondition::Traction { traction: [0.0, s0[1]] },
        },
        cracks: vec![],
        initial_stress: Some(s0),
        stages: vec![
            StageSpec { name: "in-situ".into(), actions: vec![] },
            StageSpec {
                name: "excavation".into(),
                actions: vec![
                    StageAction::Excavate { region: "lining".into(), stress: support },
                    StageAction::Excavate { region: "core".into(), stress: support },
                ],
            },
            StageSpec {
                name: "lining".into(),
                actions: vec![
                    StageAction::Activate { region: "lining".into(), material: "lining".into() },
                    StageAction::Excavate { region: "core".into(), stress: [0.0; 3] },
                ],
            },
            StageSpec {
                name: "operation".into(),
                actions: vec![StageAction::Pressurize { region: "core".into(), pressure: internal_pressure }],
            },
        ],
    }
}

/// Point where the ray from `c` at angle ψ (from straight up, positive towards +x) leaves the outline.
fn outline_point(h: &HorseshoeGeometry, c: [f64; 2], psi_deg: f64) -> [f64; 2] {
    let t = psi_deg.to_radians();
    let d = [t.sin(), t.cos()];
    let at = |s: f64| [c[0] + s * d[0], c[1] + s * d[1]];
    let (mut lo, mut hi) = (0.0, 2.0 * (h.span + h.height));
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if h.signed_distance(at(mid)) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    at(0.5 * (lo + hi))
}

/// Lines across the lining in each zone, the lining mid-surface, rock arcs 1 m and 3 m out, the grid and the named points.
pub fn probes(b: &mut ProbeBuilder, span: f64, height: f64, lining_thickness: f64) {
    let (t, f) = (lining_thickness, FACE_OFFSET);
    let outer = HorseshoeGeometry::new([0.0, 0.0], span, height, 0.0);
    let c = outer.springline();
    let across = |psi: f64, s: f64| {
        let q = outline_point(&outer, c, psi);
        let n = outer.outward_normal(q);
        [q[0] + s * n[0], q[1] + s * n[1]]
    };
    let mut offsets: Vec<f64> = (0..=6).map(|k| -t + k as f64 * t / 6.0).collect();
    offsets[0] = -t + f;
    offsets[6] = -f;
    offsets.extend([1e-3, 0.1, 0.2, 0.4, 0.6, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0]);
    let zones = [("vault", 0.0), ("haunch", 50.0), ("arch-foot", 90.0), ("wall", 130.0), ("invert", 180.0)];
    for (zone, psi) in zones {
        let set = format!("across-{zone}");
        b.line(
            &set,
            "distance from the excavation outline along its outward normal (m)",
            offsets.iter().map(|&s| (s, across(psi, s))),
        );
    }
    let psis: Vec<f64> = (-35..=36).map(|k| 5.0 * k as f64).collect();
    b.line("lining-mid", "psi (deg) about the springline centre", psis.iter().map(|&p| (p, across(p, -0.5 * t))));
    let psis10: Vec<f64> = (-17..=18).map(|k| 10.0 * k as f64).collect();
    b.line("rock-arc-1m", "psi (deg), 1 m outside the excavation", psis10.iter().map(|&p| (p, across(p, 1.0))));
    b.line("rock-arc-3m", "psi (deg), 3 m outside the excavation", psis10.iter().map(|&p| (p, across(p, 3.0))));
    b.grid(15.0, 1.5);
    for (zone, psi) in zones {
        b.named(&format!("{zone}-inner"), across(psi, -t + f));
        b.named(&format!("{zone}-outer"), across(psi, -f));
    }
    b.named("vault-rock", across(0.0, 1e-3));
    b.named("arch-foot-rock", across(90.0, 1e-3));
    b.named("invert-rock", across(180.0, 1e-3));
}
