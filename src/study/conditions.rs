//! The conditions of the Guzeng study (cases.md 'The Guzeng study', the paper's Table 1): the
//! base condition, series A (depth), B (lining thickness) and C (rock class), each changing one
//! thing from the base, and the sensitivity of the base to the assumptions β and λ of cases.md.

use serde::Serialize;

/// What a series varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Series {
    /// A1–A4: depth 335, 490, 620, 760 m.
    Depth,
    /// B1–B4: lining thickness 0.4, 0.6, 0.8, 1.0 m.
    Thickness,
    /// C1–C4: rock class II, III, IV, V.
    Rock,
}

impl Series {
    /// All series in the paper's order.
    pub const ALL: [Series; 3] = [Series::Depth, Series::Thickness, Series::Rock];

    /// The series' letter in cases.md.
    pub fn letter(self) -> char {
        match self {
            Series::Depth => 'A',
            Series::Thickness => 'B',
            Series::Rock => 'C',
        }
    }

    /// What it varies, in words.
    pub fn name(self) -> &'static str {
        match self {
            Series::Depth => "depth",
            Series::Thickness => "lining thickness",
            Series::Rock => "rock class",
        }
    }

    /// The curves' horizontal axis.
    pub fn axis(self) -> &'static str {
        match self {
            Series::Depth => "depth (m)",
            Series::Thickness => "lining thickness (m)",
            Series::Rock => "rock class (2 = II, 3 = III, 4 = IV, 5 = V)",
        }
    }

    /// (value on the axis, condition id) of its four members, the base among them.
    pub fn members(self) -> [(f64, &'static str); 4] {
        match self {
            Series::Depth => [(335.0, "A1"), (490.0, BASE), (620.0, "A3"), (760.0, "A4")],
            Series::Thickness => [(0.4, "B1"), (0.6, BASE), (0.8, "B3"), (1.0, "B4")],
            Series::Rock => [(2.0, "C1"), (3.0, BASE), (4.0, "C3"), (5.0, "C4")],
        }
    }
}

/// The id of the base condition (A2 = B2 = C2).
pub const BASE: &str = "base";

/// One condition: its id, what it is, and the scene keys it changes from the base.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// cases.md's id (A1, …), `base`, or S1/S2 for the sensitivity to β and λ.
    pub id: &'static str,
    /// What it is, e.g. "depth 335 m".
    pub label: String,
    /// `key=value` overrides of the fracturing scene.
    pub overrides: Vec<String>,
}

/// The rock classes of cases.md (GB/T 50218 mid-range): (class, E Pa, ν, ρ kg/m³); the rock is
/// elastic and never fails, so its strength does not enter.
const ROCK_CLASSES: [(&str, f64, f64, f64); 4] = [
    ("II", 20.0e9, 0.22, 2700.0),
    ("III", 10.0e9, 0.27, 2550.0),
    ("IV", 3.5e9, 0.32, 2350.0),
    ("V", 1.0e9, 0.38, 2150.0),
];

fn rock(class: &str) -> Vec<String> {
    let (_, e, nu, rho) = ROCK_CLASSES.iter().find(|r| r.0 == class).expect("a rock class of cases.md");
    vec![format!("materials.rock.E={e:?}"), format!("materials.rock.nu={nu:?}"), format!("materials.rock.rho={rho:?}")]
}

/// Every condition of the study, in the order of its report: the base, series A, B, C, then the
/// sensitivity conditions S1 (β = 0.7) and S2 (λ = ν/(1 − ν) of rock III, the lateral pressure of
/// a laterally confined elastic rock mass).
pub fn all() -> Vec<Condition> {
    let c = |id, label: &str, overrides: Vec<String>| Condition { id, label: label.to_string(), overrides };
    let nu_rock_iii = ROCK_CLASSES[1].2;
    vec![
        c(BASE, "490 m, 0.6 m, rock III", vec![]),
        c("A1", "depth 335 m", vec!["case.depth=335.0".into()]),
        c("A3", "depth 620 m", vec!["case.depth=620.0".into()]),
        c("A4", "depth 760 m", vec!["case.depth=760.0".into()]),
        c("B1", "lining 0.4 m", vec!["case.lining_thickness=0.4".into()]),
        c("B3", "lining 0.8 m", vec!["case.lining_thickness=0.8".into()]),
        c("B4", "lining 1.0 m", vec!["case.lining_thickness=1.0".into()]),
        c("C1", "rock II", rock("II")),
        c("C3", "rock IV", rock("IV")),
        c("C4", "rock V", rock("V")),
        c("S1", "β = 0.7 (base otherwise)", vec!["case.stress_release_ratio=0.7".into()]),
        c(
            "S2",
            "λ = ν/(1 − ν) = 0.370 (base otherwise)",
            vec![format!("case.lateral_ratio={:?}", nu_rock_iii / (1.0 - nu_rock_iii))],
        ),
    ]
}

/// The conditions named by `selection` (comma-separated: condition ids, series letters A, B, C,
/// `S` for the sensitivity, `all`; A2, B2 and C2 are the base), each once, in report order.
pub fn select(selection: &str) -> Result<Vec<Condition>, String> {
    let every = all();
    let mut chosen = vec![false; every.len()];
    for word in selection.split(',').map(str::trim).filter(|w| !w.is_empty()) {
        let ids: Vec<&str> = match word {
            "all" => every.iter().map(|c| c.id).collect(),
            "A" | "B" | "C" => {
                let series = Series::ALL.into_iter().find(|s| s.letter().to_string() == word).expect("a letter");
                series.members().iter().map(|m| m.1).collect()
            }
            "S" => vec![BASE, "S1", "S2"],
            "A2" | "B2" | "C2" => vec![BASE],
            id => vec![id],
        };
        for id in ids {
            match every.iter().position(|c| c.id == id) {
                Some(k) => chosen[k] = true,
                None => {
                    return Err(format!(
                        "--conditions: \"{word}\" is neither a condition (base, A1, A3, A4, B1, B3, B4, C1, C3, C4, S1, \
                         S2; A2 = B2 = C2 = base) nor a series (A, B, C, S) nor all"
                    ));
                }
            }
        }
    }
    if !chosen.contains(&true) {
        return Err(format!("--conditions: \"{selection}\" names no condition"));
    }
    Ok(every.into_iter().zip(chosen).filter(|(_, c)| *c).map(|(c, _)| c).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_study_has_the_ten_distinct_conditions_of_table_1_and_two_sensitivities() {
        let every = all();
        assert_eq!(every.len(), 12);
        let series: Vec<&str> = Series::ALL.iter().flat_map(|s| s.members().map(|m| m.1)).collect();
        assert_eq!(series.len(), 12);
        // 4 + 4 + 4 members with the base thrice: 10 distinct conditions
        let mut distinct = series.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), 10);
        assert!(distinct.iter().all(|id| every.iter().any(|c| c.id == *id)));
        assert_eq!(every[0].id, BASE);
        assert!(every[0].overrides.is_empty());
    }

    #[test]
    fn selections_name_conditions_series_and_the_base_once() {
        let ids = |s: &str| select(s).unwrap().iter().map(|c| c.id).collect::<Vec<_>>();
        assert_eq!(ids("A"), vec![BASE, "A1", "A3", "A4"]);
        assert_eq!(ids("C4,A2,B2,base"), vec![BASE, "C4"]);
        assert_eq!(ids("all").len(), 12);
        assert_eq!(ids("S"), vec![BASE, "S1", "S2"]);
        let e = select("A1,D3").unwrap_err();
        assert!(e.contains("\"D3\""), "{e}");
        assert!(select(" , ").unwrap_err().contains("names no condition"));
    }

    #[test]
    fn the_lateral_ratio_of_s2_is_that_of_a_confined_elastic_rock() {
        let s2 = all().into_iter().find(|c| c.id == "S2").unwrap();
        let value: f64 = s2.overrides[0].strip_prefix("case.lateral_ratio=").unwrap().parse().unwrap();
        assert!((value - 0.27 / 0.73).abs() < 1e-15);
    }
}
