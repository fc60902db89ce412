//! The case JSON of `docs/case-json.md`: written from a [`Scene`] whose `case` is
//! set, so that the SPH solver and the FEniCSx reference (`fenics_ref`) solve the
//! same problem from one source of truth (the scene).
//!
//! Mapping (scene → JSON):
//! - `domain.width`, `domain.height` → `domain` (`dx` is SPH only);
//! - the materials the case uses (`rock`, `lining`, `block`) → `materials`, with
//!   `E`, `nu`, `rho` and, where the scene has them, the strength keys
//!   `cohesion`, `friction_angle_deg`, `tensile_strength`; SPH-only keys
//!   (`can_fail`, `eos`) are not written;
//! - `[case]` → `geometry`, `loads` and `boundary` as in the table of case-json.md;
//!   the kirsch far field `[σx, σy]` becomes `{sxx, syy, sxy: 0}`;
//! - `mesh` only when the caller passes [`MeshControls`].
//!
//! A material with a finite Weibull shape is an error: the reference is the
//! homogeneous elastic solid, so writing such a scene would compare two different
//! problems silently.

use std::path::Path;

use serde_json::{Map, Value, json};

use crate::config::CaseSpec;
use crate::config::MaterialSpec;
use crate::config::Scene;

/// The schema tag of the case JSON.
pub const SCHEMA: &str = "iksph-case/1";

/// Optional mesh controls of the FEM reference (the only block the SPH side ignores).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MeshControls {
    /// Element size far from the opening / crack (m).
    pub size_far: Option<f64>,
    /// Element size at the opening / crack tip (m).
    pub size_near: Option<f64>,
    /// 1 = straight cells, 2 = curved 6-node cells (a `fenics_ref` addition).
    pub geometry_order: Option<u8>,
}

/// The `boundary` value of each case (case-json.md).
pub fn boundary_of(case: &CaseSpec) -> &'static str {
    match case {
        CaseSpec::Kirsch { .. } | CaseSpec::LinedCircular { .. } => "exact-traction",
        CaseSpec::CrackBlock { .. } => "confining",
        CaseSpec::LinedTunnel { .. } => "rollers-traction",
    }
}

/// The materials each case uses, in the order of case-json.md.
pub fn materials_of(case: &CaseSpec) -> &'static [&'static str] {
    match case {
        CaseSpec::Kirsch { .. } => &["rock"],
        CaseSpec::LinedCircular { .. } | CaseSpec::LinedTunnel { .. } => &["rock", "lining"],
        CaseSpec::CrackBlock { .. } => &["block"],
    }
}

fn material_json(name: &str, m: &MaterialSpec) -> Result<Value, String> {
    if let Some(w) = m.weibull_shape
        && w.is_finite()
    {
        return Err(format!(
            "materials.{name}.weibull_shape = {w}: the FEM reference is homogeneous; \
             remove weibull_shape (or set it to inf) to write a case JSON"
        ));
    }
    let mut o = Map::new();
    o.insert("E".into(), json!(m.youngs_modulus));
    o.insert("nu".into(), json!(m.nu));
    o.insert("rho".into(), json!(m.rho));
    for (k, v) in [
        ("cohesion", m.cohesion),
        ("friction_angle_deg", m.friction_angle_deg),
        ("tensile_strength", m.tensile_strength),
    ] {
        if let Some(v) = v {
            o.insert(k.into(), json!(v));
        }
    }
    Ok(Value::Object(o))
}

/// The case JSON of a scene (an error when the scene has no `[case]`, lacks a
/// material the case needs, or has a heterogeneous material).
pub fn case_json(scene: &Scene, mesh: Option<MeshControls>) -> Result<Value, String> {
    let case = scene.case.as_ref().ok_or_else(|| {
        format!("scene \"{}\" has no [case] table: only the built-in cases have a FEM reference", scene.name)
    })?;
    let mut materials = Map::new();
    for &m in materials_of(case) {
        let spec = scene
            .materials
            .get(m)
            .ok_or_else(|| format!("case.kind = \"{}\" needs [materials.{m}]", case.kind_name()))?;
        materials.insert(m.into(), material_json(m, spec)?);
    }
    let (geometry, loads) = match *case {
        CaseSpec::Kirsch { radius, far_field, internal_pressure } => (
            json!({"radius": radius}),
            json!({"far_field": {"sxx": far_field[0], "syy": far_field[1], "sxy": 0.0},
                   "internal_pressure": internal_pressure}),
        ),
        CaseSpec::LinedCircular { excavation_radius, lining_thickness, internal_pressure } => (
            json!({"excavation_radius": excavation_radius, "lining_thickness": lining_thickness}),
            json!({"internal_pressure": internal_pressure}),
        ),
        CaseSpec::CrackBlock { crack_half_length, crack_pressure, confining_pressure } => (
            json!({"crack_half_length": crack_half_length}),
            json!({"crack_pressure": crack_pressure, "confining_pressure": confining_pressure}),
        ),
        CaseSpec::LinedTunnel {
            span,
            height,
            lining_thickness,
            depth,
            gravity,
            lateral_ratio,
            stress_release_ratio,
            internal_pressure,
        } => (
            json!({"span": span, "height": height, "lining_thickness": lining_thickness}),
            json!({"depth": depth, "gravity": gravity, "lateral_ratio": lateral_ratio,
                   "stress_release_ratio": stress_release_ratio, "internal_pressure": internal_pressure}),
        ),
    };
    let mut top = Map::new();
    top.insert("schema".into(), json!(SCHEMA));
    top.insert("case".into(), json!(case.kind_name()));
    top.insert("domain".into(), json!({"width": scene.domain.width, "height": scene.domain.height}));
    top.insert("materials".into(), Value::Object(materials));
    top.insert("geometry".into(), geometry);
    top.insert("loads".into(), loads);
    top.insert("boundary".into(), json!(boundary_of(case)));
    if let Some(m) = mesh {
        let mut o = Map::new();
        if let Some(v) = m.size_far {
            o.insert("size_far".into(), json!(v));
        }
        if let Some(v) = m.size_near {
            o.insert("size_near".into(), json!(v));
        }
        if let Some(v) = m.geometry_order {
            o.insert("geometry_order".into(), json!(v));
        }
        if !o.is_empty() {
            top.insert("mesh".into(), Value::Object(o));
        }
    }
    Ok(Value::Object(top))
}

/// Writes the case JSON of a scene to `path` (pretty-printed, full precision).
pub fn write_case_json(scene: &Scene, mesh: Option<MeshControls>, path: &Path) -> Result<(), String> {
    let v = case_json(scene, mesh)?;
    let text = serde_json::to_string_pretty(&v).expect("a JSON value serialises");
    std::fs::write(path, text + "\n").map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::builtin;

    fn scene(name: &str) -> Scene {
        Scene::from_toml(builtin::scene_text(name).expect("built-in"), &[]).expect("valid")
    }

    fn keys(v: &Value) -> Vec<String> {
        let mut k: Vec<String> = v.as_object().expect("object").keys().cloned().collect();
        k.sort();
        k
    }

    fn sorted(k: &[&str]) -> Vec<String> {
        let mut k: Vec<String> = k.iter().map(|s| s.to_string()).collect();
        k.sort();
        k
    }

    /// One row of the table of docs/case-json.md: (case, materials, geometry keys, load keys, boundary).
    type Row = (&'static str, &'static [&'static str], &'static [&'static str], &'static [&'static str], &'static str);

    /// The table of docs/case-json.md.
    const TABLE: &[Row] = &[
        ("kirsch", &["rock"], &["radius"], &["far_field", "internal_pressure"], "exact-traction"),
        (
            "lined-circular",
            &["rock", "lining"],
            &["excavation_radius", "lining_thickness"],
            &["internal_pressure"],
            "exact-traction",
        ),
        ("crack-block", &["block"], &["crack_half_length"], &["crack_pressure", "confining_pressure"], "confining"),
        (
            "lined-tunnel",
            &["rock", "lining"],
            &["span", "height", "lining_thickness"],
            &["depth", "gravity", "lateral_ratio", "stress_release_ratio", "internal_pressure"],
            "rollers-traction",
        ),
    ];

    #[test]
    fn every_case_follows_the_schema_table() {
        for &(name, mats, geo, loads, boundary) in TABLE {
            let s = scene(name);
            let v = case_json(&s, None).unwrap();
            assert_eq!(
                keys(&v),
                sorted(&["schema", "case", "domain", "materials", "geometry", "loads", "boundary"]),
                "{name}"
            );
            assert_eq!(v["schema"], SCHEMA);
            assert_eq!(v["case"], name);
            assert_eq!(v["boundary"], boundary, "{name}");
            assert_eq!(keys(&v["domain"]), sorted(&["width", "height"]));
            assert_eq!(v["domain"]["width"], s.domain.width);
            assert_eq!(v["domain"]["height"], s.domain.height);
            assert_eq!(keys(&v["materials"]), sorted(mats), "{name}");
            assert_eq!(keys(&v["geometry"]), sorted(geo), "{name}");
            assert_eq!(keys(&v["loads"]), sorted(loads), "{name}");
            for m in mats {
                let spec = &s.materials[*m];
                let j = &v["materials"][*m];
                assert_eq!(j["E"], spec.youngs_modulus);
                assert_eq!(j["nu"], spec.nu);
                assert_eq!(j["rho"], spec.rho);
                for k in keys(j) {
                    assert!(
                        ["E", "nu", "rho", "cohesion", "friction_angle_deg", "tensile_strength"].contains(&k.as_str()),
                        "{name}: materials.{m}.{k} is not in the schema"
                    );
                }
            }
        }
    }

    #[test]
    fn values_come_from_the_scene() {
        let s = scene("lined-tunnel");
        let v = case_json(&s, None).unwrap();
        assert_eq!(v["geometry"]["span"], 6.1);
        assert_eq!(v["geometry"]["height"], 7.8);
        assert_eq!(v["geometry"]["lining_thickness"], 0.6);
        assert_eq!(v["loads"]["depth"], 490.0);
        assert_eq!(v["loads"]["gravity"], 9.81);
        assert_eq!(v["loads"]["lateral_ratio"], 1.0);
        assert_eq!(v["loads"]["stress_release_ratio"], 0.9);
        assert_eq!(v["loads"]["internal_pressure"], 1.0e6);
        assert_eq!(v["materials"]["lining"]["tensile_strength"], 1.78e6);
        assert_eq!(v["materials"]["lining"]["cohesion"], 4.16e6);
        assert_eq!(v["materials"]["lining"]["friction_angle_deg"], 37.0);
        let k = case_json(&scene("kirsch"), None).unwrap();
        assert_eq!(k["loads"]["far_field"], json!({"sxx": -1.0e6, "syy": -2.0e6, "sxy": 0.0}));
        assert_eq!(k["loads"]["internal_pressure"], 0.0);
        let c = case_json(&scene("crack-block"), None).unwrap();
        assert_eq!(c["geometry"]["crack_half_length"], 0.1);
        assert_eq!(c["loads"], json!({"crack_pressure": 1.0e6, "confining_pressure": 1.0e6}));
        // overrides flow through
        let o = Scene::from_toml(
            builtin::scene_text("crack-block").unwrap(),
            &["case.crack_half_length=0.05".into(), "materials.block.E=2e10".into()],
        )
        .unwrap();
        let v = case_json(&o, None).unwrap();
        assert_eq!(v["geometry"]["crack_half_length"], 0.05);
        assert_eq!(v["materials"]["block"]["E"], 2e10);
    }

    #[test]
    fn mesh_block_only_when_asked() {
        let s = scene("kirsch");
        assert!(case_json(&s, None).unwrap().get("mesh").is_none());
        assert!(case_json(&s, Some(MeshControls::default())).unwrap().get("mesh").is_none());
        let v = case_json(&s, Some(MeshControls { size_far: Some(1.0), size_near: None, geometry_order: Some(1) }))
            .unwrap();
        assert_eq!(v["mesh"], json!({"size_far": 1.0, "geometry_order": 1}));
    }

    #[test]
    fn errors_name_the_problem() {
        let plain = Scene::from_toml(builtin::scene_text("patch-test").unwrap(), &[]).unwrap();
        assert!(case_json(&plain, None).unwrap_err().contains("no [case]"));
        let het = Scene::from_toml(
            builtin::scene_text("lined-tunnel").unwrap(),
            &["materials.lining.weibull_shape=5.0".into()],
        )
        .unwrap();
        let e = case_json(&het, None).unwrap_err();
        assert!(e.contains("materials.lining.weibull_shape"), "{e}");
    }

    #[test]
    fn written_file_parses_back() {
        let dir = std::env::temp_dir().join(format!("iksph-casejson-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("case.json");
        let s = scene("lined-circular");
        write_case_json(&s, None, &path).unwrap();
        let back: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(back, case_json(&s, None).unwrap());
        std::fs::remove_dir_all(&dir).ok();
    }
}
