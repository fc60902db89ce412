//! The lining zones of cases.md 'Case `lined-tunnel`' ([`LiningZone`]), by the angle about the springline centre.

/// Lining zone of cases.md 'Case `lined-tunnel`' by the angle ψ about the springline centre (0, y_s), measured from straight up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LiningZone {
    /// 拱顶, |ψ| < 30°.
    Vault,
    /// 30° ≤ |ψ| < 70°.
    Haunch,
    /// 拱脚, where the crown meets the walls, 70° ≤ |ψ| < 110°.
    ArchFoot,
    /// 110° ≤ |ψ| < 150°.
    Wall,
    /// |ψ| ≥ 150°.
    Invert,
}

impl LiningZone {
    /// All zones from crown to invert; cases.md 'Case `lined-tunnel`'.
    pub const ALL: [LiningZone; 5] =
        [LiningZone::Vault, LiningZone::Haunch, LiningZone::ArchFoot, LiningZone::Wall, LiningZone::Invert];

    /// Kebab-case name, the same as the serialised form: "vault", "haunch", "arch-foot", "wall", "invert".
    pub fn name(self) -> &'static str {
        match self {
            LiningZone::Vault => "vault",
            LiningZone::Haunch => "haunch",
            LiningZone::ArchFoot => "arch-foot",
            LiningZone::Wall => "wall",
            LiningZone::Invert => "invert",
        }
    }

    /// Zone of point `p` by |ψ| = angle of p − springline from straight up (intervals closed below, open above; `p` = springline gives `Vault`); cases.md.
    pub fn of_point(p: [f64; 2], springline: [f64; 2]) -> Self {
        let psi = (p[0] - springline[0]).atan2(p[1] - springline[1]).abs().to_degrees();
        if psi < 30.0 {
            LiningZone::Vault
        } else if psi < 70.0 {
            LiningZone::Haunch
        } else if psi < 110.0 {
            LiningZone::ArchFoot
        } else if psi < 150.0 {
            LiningZone::Wall
        } else {
            LiningZone::Invert
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zones_by_angle() {
        let s = [0.0, 0.85];
        let at = |deg: f64| {
            let a = deg.to_radians();
            [s[0] + 3.0 * a.sin(), s[1] + 3.0 * a.cos()]
        };
        let expected = [
            (0.0, LiningZone::Vault),
            (45.0, LiningZone::Haunch),
            (90.0, LiningZone::ArchFoot),
            (130.0, LiningZone::Wall),
            (180.0, LiningZone::Invert),
        ];
        for (deg, zone) in expected {
            assert_eq!(LiningZone::of_point(at(deg), s), zone, "{deg}");
            assert_eq!(LiningZone::of_point(at(-deg), s), zone, "-{deg}");
        }
        assert_eq!(LiningZone::of_point(at(29.9), s), LiningZone::Vault);
        assert_eq!(LiningZone::of_point(at(30.1), s), LiningZone::Haunch);
        assert_eq!(LiningZone::of_point(at(150.1), s), LiningZone::Invert);
        let names: Vec<_> = LiningZone::ALL.iter().map(|z| z.name()).collect();
        assert_eq!(names, ["vault", "haunch", "arch-foot", "wall", "invert"]);
        for z in LiningZone::ALL {
            let v = toml::Value::try_from(z).expect("serialise zone");
            assert_eq!(v.as_str(), Some(z.name()));
        }
    }
}
