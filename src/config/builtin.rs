//! The scenes embedded in the binary: the cases of `cases.md` that the solver runs.

/// (name, TOML text) of each built-in scene.
pub const SCENES: &[(&str, &str)] = &[
    ("lined-circular", include_str!("../../scenes/lined-circular.toml")),
    ("kirsch", include_str!("../../scenes/kirsch.toml")),
    ("crack-block", include_str!("../../scenes/crack-block.toml")),
    ("crack-block-fracture", include_str!("../../scenes/crack-block-fracture.toml")),
    ("lined-tunnel", include_str!("../../scenes/lined-tunnel.toml")),
    ("lined-tunnel-fracture", include_str!("../../scenes/lined-tunnel-fracture.toml")),
    ("patch-test", include_str!("../../scenes/patch-test.toml")),
];

/// The TOML text of a built-in scene.
pub fn scene_text(name: &str) -> Option<&'static str> {
    SCENES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The `description` line of a built-in scene.
pub fn description(text: &str) -> String {
    text.lines()
        .find_map(|l| l.strip_prefix("description = "))
        .map(|d| d.trim_matches('"').to_string())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Scene;

    #[test]
    fn every_builtin_scene_is_valid() {
        for (name, text) in SCENES {
            let s = Scene::from_toml(text, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(&s.name, name);
            assert!(!description(text).is_empty(), "{name} has no description");
        }
    }
}
