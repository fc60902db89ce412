//! The files of a verified case and of the whole run: `probes.csv`, the figures, the Markdown
//! section of a case, and `report.md`, `index.html`, `metrics.json` over all cases.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::Value;

use super::error::{VerifyError, csv_err, io_err};
use super::fem::FemSolution;
use super::metrics::{Comparison, FieldValues, GroupMetrics, UserComparison};
use super::probes::{self, ProbeKind};
use super::sph_state::SphState;
use super::verdict::{Verdict, verdict_markdown, verdict_of_reference};
use super::{CaseResult, map_window};
use crate::report::html::markdown_to_html;
use crate::report::plot::{self, ColourMap, MapOptions, Series};

fn fmt_opt(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:?}"),
        _ => "NaN".into(),
    }
}

/// Writes `probes.csv`: id, x, y, set, kind, region, s, fem_region, sph_support, SPH and FEM values, errors;
/// the built-in probes, then the user sets' points (set `user:<stem>`, kind `user`, no `s`, no nearest particle).
pub fn write_probe_values(path: &Path, cmp: &Comparison, user: &[UserComparison]) -> Result<(), VerifyError> {
    write_probe_csv(path, cmp, user).map_err(csv_err(path))
}

/// One row of `probes.csv` after the probe's own columns: FEM region, fit size, values, errors, nearest particle.
fn value_columns(
    row: &mut Vec<String>,
    sph: Option<(FieldValues, usize)>,
    fem: &(String, Option<FieldValues>),
    near: Option<(f64, FieldValues)>,
) {
    let comps = ["sxx", "syy", "sxy", "szz", "s1", "s3", "ux", "uy"];
    row.push(fem.0.clone());
    row.push(sph.map_or(0, |v| v.1).to_string());
    for v in [sph.map(|v| v.0), fem.1] {
        row.extend(comps.iter().map(|c| fmt_opt(v.map(|v| v.get(c)))));
    }
    for c in ["s1", "s3", "sxx", "syy", "sxy"] {
        let e = match (sph, fem.1) {
            (Some(a), Some(b)) => Some(a.0.get(c) - b.get(c)),
            _ => None,
        };
        row.push(fmt_opt(e));
    }
    row.push(fmt_opt(near.map(|n| n.0)));
    row.push(fmt_opt(near.map(|n| n.1.s1)));
    row.push(fmt_opt(near.map(|n| n.1.s3)));
}

fn write_probe_csv(path: &Path, cmp: &Comparison, user: &[UserComparison]) -> Result<(), csv::Error> {
    let comps = ["sxx", "syy", "sxy", "szz", "s1", "s3", "ux", "uy"];
    let mut w = csv::Writer::from_path(path)?;
    let mut head: Vec<String> =
        ["id", "x", "y", "set", "kind", "region", "s", "fem_region", "sph_support"].map(String::from).to_vec();
    for pre in ["sph", "fem"] {
        head.extend(comps.iter().map(|c| format!("{pre}_{c}")));
    }
    head.extend(
        ["err_s1", "err_s3", "err_sxx", "err_syy", "err_sxy", "nearest_dist", "nearest_s1", "nearest_s3"]
            .map(String::from),
    );
    w.write_record(&head)?;
    for (((p, sph), fem), near) in cmp.probes.iter().zip(&cmp.sph).zip(&cmp.fem).zip(&cmp.nearest) {
        let mut row = vec![
            p.id.clone(),
            format!("{:?}", p.x),
            format!("{:?}", p.y),
            p.set.clone(),
            p.kind.name().to_string(),
            p.region.clone(),
            format!("{:?}", p.s),
        ];
        value_columns(&mut row, *sph, fem, *near);
        w.write_record(&row)?;
    }
    for u in user {
        for ((p, sph), fem) in u.set.probes.iter().zip(&u.sph).zip(&u.fem) {
            let mut row = vec![
                p.id.clone(),
                format!("{:?}", p.x),
                format!("{:?}", p.y),
                u.set.name.clone(),
                "user".to_string(),
                p.region.clone(),
                "NaN".to_string(),
            ];
            value_columns(&mut row, *sph, fem, None);
            w.write_record(&row)?;
        }
    }
    w.flush()?;
    Ok(())
}

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Figures: per probe line σ1, σ3 of both with the error underneath; σ1 maps of the
/// SPH particles and the FEM field; SPH − FEM σ1 at the probes.
pub(crate) fn write_figures(
    dir: &Path,
    sph: &SphState,
    fem: &FemSolution,
    cmp: &Comparison,
    map: &[(String, [f64; 2])],
    map_step: f64,
) -> Result<Vec<String>, VerifyError> {
    let mut figs = Vec::new();
    let case = sph.scene.case.as_ref().map_or("?", |c| c.kind_name());
    let mpa = 1e-6;
    for set in probes::set_names(&cmp.probes) {
        if set == "grid" || set == "named" {
            continue;
        }
        let mut rows: Vec<usize> = (0..cmp.probes.len()).filter(|&i| cmp.probes[i].set == set).collect();
        rows.sort_by(|&a, &b| cmp.probes[a].s.total_cmp(&cmp.probes[b].s));
        let s: Vec<f64> = rows.iter().map(|&i| cmp.probes[i].s).collect();
        let get = |i: usize, sph_side: bool, c: &str| -> f64 {
            let v = if sph_side { cmp.sph[i].map(|v| v.0) } else { cmp.fem[i].1 };
            v.map_or(f64::NAN, |v| v.get(c) * mpa)
        };
        let col = |sph_side: bool, c: &str| -> Vec<f64> { rows.iter().map(|&i| get(i, sph_side, c)).collect() };
        let (a1, b1, a3, b3) = (col(true, "s1"), col(false, "s1"), col(true, "s3"), col(false, "s3"));
        let e1: Vec<f64> = a1.iter().zip(&b1).map(|(a, b)| a - b).collect();
        let e3: Vec<f64> = a3.iter().zip(&b3).map(|(a, b)| a - b).collect();
        let label = cmp.probes[rows[0]].s_label.clone();
        let singular = rows.iter().any(|&i| cmp.probes[i].kind == ProbeKind::Singular);
        let title =
            format!("{case}: {set} (dx = {} m){}", sph.dx, if singular { ", incl. singular probes" } else { "" });
        let name = format!("line-{set}.png");
        plot::line_with_error(
            &dir.join(&name),
            &title,
            &label,
            "stress (MPa, tension +)",
            &[
                Series::line_points("SPH σ1", &s, &a1),
                Series::line("FEM σ1", &s, &b1),
                Series::line_points("SPH σ3", &s, &a3),
                Series::line("FEM σ3", &s, &b3),
            ],
            "SPH − FEM (MPa)",
            &[Series::line_points("σ1 error", &s, &e1), Series::line_points("σ3 error", &s, &e3)],
        )?;
        figs.push(name);
    }
    let w = map_window(&sph.scene);
    let inside = |p: [f64; 2]| p[0].abs() <= w && p[1].abs() <= w;
    let fem_pts: Vec<[f64; 2]> = map.iter().map(|m| m.1).collect();
    let fem_s1: Vec<f64> =
        map.iter().map(|m| fem.values.get(&m.0).and_then(|v| v.1).map_or(f64::NAN, |v| v.s1 * mpa)).collect();
    let range = (percentile(fem_s1.clone(), 0.01), percentile(fem_s1.clone(), 0.99));
    let range = (range.0.is_finite() && range.1 > range.0).then_some(range);
    let (mut sp, mut sv) = (Vec::new(), Vec::new());
    for i in 0..sph.solid.len() {
        if sph.solid[i] && inside(sph.reference[i]) {
            sp.push(sph.reference[i]);
            sv.push(sph.stress[i].principal_in_plane().0 * mpa);
        }
    }
    let unit = "x (m)";
    let opts =
        MapOptions { x_label: unit, y_label: "y (m)", colour_map: ColourMap::Viridis, range, marker_size: sph.dx };
    plot::scatter_map(
        &dir.join("map-sph-s1.png"),
        &format!("{case}: SPH σ1 at the particles (dx = {} m)", sph.dx),
        &sp,
        &sv,
        "σ1 (MPa)",
        &opts,
    )?;
    figs.push("map-sph-s1.png".into());
    let opts_f = MapOptions { marker_size: map_step, ..opts };
    plot::scatter_map(
        &dir.join("map-fem-s1.png"),
        &format!("{case}: FEM σ1 (P2, at a {}×{} grid)", 90, 90),
        &fem_pts,
        &fem_s1,
        "σ1 (MPa)",
        &opts_f,
    )?;
    figs.push("map-fem-s1.png".into());
    let (mut ep, mut ev) = (Vec::new(), Vec::new());
    for (i, p) in cmp.probes.iter().enumerate() {
        if let (Some(a), Some(b)) = (cmp.sph[i], cmp.fem[i].1)
            && inside([p.x, p.y])
        {
            ep.push([p.x, p.y]);
            ev.push((a.0.s1 - b.s1) * mpa);
        }
    }
    let e_max = percentile(ev.iter().map(|v| v.abs()).collect(), 0.98);
    let opts_e = MapOptions {
        colour_map: ColourMap::Diverging,
        range: (e_max.is_finite() && e_max > 0.0).then_some((-e_max, e_max)),
        marker_size: 0.012 * 2.0 * w,
        ..opts
    };
    plot::scatter_map(
        &dir.join("map-error-s1.png"),
        &format!("{case}: SPH − FEM σ1 at the probes (colour range ±98th percentile)"),
        &ep,
        &ev,
        "σ1 error (MPa)",
        &opts_e,
    )?;
    figs.push("map-error-s1.png".into());
    Ok(figs)
}

/// A fraction as a percentage with two decimals ("–" where not finite).
pub fn pct(v: f64) -> String {
    if v.is_finite() { format!("{:.2} %", 100.0 * v) } else { "–".into() }
}

fn mpa(v: Option<&f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{:.4}", v * 1e-6),
        _ => "–".into(),
    }
}

fn group_row(name: &str, g: &GroupMetrics) -> String {
    format!(
        "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
        g.n,
        pct(g.tensor_rel_l2),
        g.tensor_rel_l2_change.map_or("–".into(), pct),
        pct(*g.rel_l2.get("s1").unwrap_or(&f64::NAN)),
        pct(*g.rel_l2.get("s3").unwrap_or(&f64::NAN)),
        mpa(g.max_abs.get("s1")),
        mpa(g.max_abs.get("s3")),
        g.max_abs_at.get("s1").map_or("–", |s| s.as_str()),
    )
}

const GROUP_HEAD: &str = "| probes | n | tensor rel. L2 | rel. L2 of the change | σ1 rel. L2 | σ3 rel. L2 | max abs Δσ1 (MPa) | max abs Δσ3 (MPa) | worst σ1 at |\n|---|---|---|---|---|---|---|---|---|\n";

/// The Markdown section of one case.
pub fn case_markdown(r: &CaseResult, link_prefix: &str) -> String {
    let m = &r.metrics;
    let mut s = String::new();
    let _ = writeln!(s, "## {}\n", m.case);
    let _ = writeln!(s, "| parameter | value |\n|---|---|");
    let fem_cells = r.fem.meta.pointer("/mesh/cells").map_or("?".into(), |v| v.to_string());
    let fem_dofs = r.fem.meta.get("dofs").map_or("?".into(), |v| v.to_string());
    for (k, v) in [
        ("dx (m)", format!("{}", m.dx)),
        ("particles (solid at the end)", format!("{} ({})", m.particles, m.solid_particles)),
        ("kernel, κ = h/dx", format!("{}, {}", m.kernel, m.kappa)),
        ("kernel-gradient correction", format!("{}", m.correction)),
        ("CFL, tolerance", format!("{}, {:e}", m.cfl, m.tolerance)),
        (
            "SPH steps (relaxation) or Newton iterations (direct), wall time",
            format!("{}, {:.1} s on {} threads", m.steps, m.sph_wall_s, m.threads),
        ),
        ("FEM cells, dofs, wall time", format!("{fem_cells}, {fem_dofs}, {:.1} s", m.fem_wall_s)),
        ("MLS radius", format!("{:.4} m (2.5 dx; 3.5 dx where too few particles see the probe)", m.mls_radius)),
    ] {
        let _ = writeln!(s, "| {k} | {v} |");
    }
    let _ = writeln!(
        s,
        "\nStages: {}\n",
        m.stages
            .iter()
            .map(|st| format!("{} ({} steps, residual {:.1e})", st.name, st.steps, st.residual))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = write!(s, "### Regular probes\n\n{GROUP_HEAD}");
    let mut keys: Vec<&String> = m.regular.keys().collect();
    keys.sort_by_key(|k| (k.as_str() != "all", k.to_string()));
    for k in keys {
        s.push_str(&group_row(&format!("all sets, {k}"), &m.regular[k]));
    }
    for (name, g) in &m.sets {
        s.push_str(&group_row(name, g));
    }
    s.push_str(&group_row("diagnostic: nearest particle, no MLS", &m.regular_nearest_particle));
    if let (Some(g), Some(r)) = (&m.singular, m.exclusion_radius) {
        let _ = write!(
            s,
            "\n### Singular probes (within {r} m = 0.5 a of a crack tip)\n\nNot in the rows above. The FEM has no quarter-point elements; neither solver resolves the tip field here.\n\n{GROUP_HEAD}"
        );
        s.push_str(&group_row("singular", g));
    }
    if let Some(c) = &m.crack_opening {
        let _ = writeln!(
            s,
            "\n### Crack opening at x = 0\n\n| SPH (MLS to the faces) | SPH (the rows beside the faces) | FEM 2 u_y(0, 0+) | infinite plane | SPH error | SPH rows error |\n|---|---|---|---|---|---|\n| {:.4e} m | {:.4e} m | {:.4e} m | {:.4e} m | {} | {} |",
            c.sph,
            c.sph_rows,
            c.fem,
            c.infinite_plane,
            pct(c.rel_error),
            pct(c.rel_error_rows)
        );
    }
    if let Some(d) = m.displacement_rel_l2 {
        let _ = writeln!(s, "\nDisplacement rel. L2 over the regular probes (same gauge in both): {}", pct(d));
    }
    let _ = writeln!(
        s,
        "\n### Named points\n\n| point | region | SPH σ1 | FEM σ1 | SPH σ3 | FEM σ3 | Δσ1 | Δσ3 | rel. tensor error |\n|---|---|---|---|---|---|---|---|---|"
    );
    for n in &m.named {
        let g = |v: &Option<FieldValues>, c: &str| mpa(v.as_ref().map(|v| v.get(c)).as_ref());
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            n.id,
            n.region,
            g(&n.sph, "s1"),
            g(&n.fem, "s1"),
            g(&n.sph, "s3"),
            g(&n.fem, "s3"),
            mpa(n.error.get("s1")),
            mpa(n.error.get("s3")),
            pct(n.tensor_rel)
        );
    }
    let _ = writeln!(s, "\n(stresses in MPa, tension positive)\n");
    if !m.region_mismatches.is_empty() {
        let _ = writeln!(s, "Region mismatches (probe file vs FEM): {}\n", m.region_mismatches.join("; "));
    }
    for u in &r.user {
        s.push_str(&user_markdown(u, m.user_probes.iter().find(|x| x.set == u.set.name).map(|x| &x.metrics)));
    }
    if !r.figures.is_empty() {
        let _ = writeln!(s, "### Figures\n");
        for f in &r.figures {
            let _ = writeln!(s, "![{f}]({link_prefix}{f})\n\n*{}*\n", figure_caption(&m.case, f));
        }
    }
    s
}

/// The section of a user probe set: a summary line and a table of both solvers' values per point.
fn user_markdown(u: &UserComparison, g: Option<&GroupMetrics>) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "### User probes {} (`{}`)\n\nPoints of the user's file, evaluated like the built-in probes (SPH: MLS over the point's region; FEM: the same P2 field); **not** in the metrics above nor in any gate.",
        u.set.name,
        u.set.file.display()
    );
    if let Some(g) = g {
        let _ = writeln!(
            s,
            "Over the set: {} points with both values ({} missing), tensor rel. L2 {}, max abs Δσ1 {} MPa.",
            g.n,
            g.missing,
            pct(g.tensor_rel_l2),
            mpa(g.max_abs.get("s1"))
        );
    }
    s.push_str("\n| id | x (m) | y (m) | region | SPH σ1 | FEM σ1 | Δσ1 | SPH σ3 | FEM σ3 | Δσ3 | SPH σxx | FEM σxx | Δσxx | SPH σyy | FEM σyy | Δσyy | SPH σxy | FEM σxy | Δσxy | rel. tensor error |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for ((p, sph), fem) in u.set.probes.iter().zip(&u.sph).zip(&u.fem) {
        let region = if fem.0 == p.region { p.region.clone() } else { format!("{} (FEM: {})", p.region, fem.0) };
        let mut row = format!("| {} | {} | {} | {region} |", p.id, p.x, p.y);
        let (a, b) = (sph.map(|v| v.0), fem.1);
        for c in ["s1", "s3", "sxx", "syy", "sxy"] {
            let d = match (a, b) {
                (Some(a), Some(b)) => Some(a.get(c) - b.get(c)),
                _ => None,
            };
            let get = |v: Option<FieldValues>| mpa(v.map(|v| v.get(c)).as_ref());
            let _ = write!(row, " {} | {} | {} |", get(a), get(b), mpa(d.as_ref()));
        }
        let rel = match (a, b) {
            (Some(a), Some(b)) => {
                let d = [a.sxx - b.sxx, a.syy - b.syy, a.sxy - b.sxy];
                let n = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + 2.0 * v[2] * v[2]).sqrt();
                n(d) / n([b.sxx, b.syy, b.sxy])
            }
            _ => f64::NAN,
        };
        let _ = writeln!(row, " {} |", pct(rel));
        s.push_str(&row);
    }
    s.push_str("\n(stresses in MPa, tension positive; – where a solver has no value)\n\n");
    s
}

/// What to look at in a figure of the case report.
pub fn figure_caption(case: &str, file: &str) -> String {
    if let Some(set) = file.strip_prefix("line-").and_then(|f| f.strip_suffix(".png")) {
        let hint = match set {
            "lining-mid" => "wiggles come from the staircased outline of the lining",
            "ahead-of-tip" | "through-tip" | "tip-arc" | "along-crack" => {
                "near the crack tip (singular probes) neither solver resolves the field; judge the curves away from it"
            }
            "hole-edge" => {
                "the hole edge carries the peak hoop stress; the cut-cell boundary layer shows as a small offset"
            }
            s if s.starts_with("across-") => {
                "the stress jumps at the rock–lining interface in both; SPH should not smear it (no fit across it)"
            }
            s if s.starts_with("rock-arc") => "the arc circles the opening: the rock's response to the excavation",
            s if s.starts_with("radial-") => {
                "the stresses concentrate at the opening and decay outward; the first point carries the cut-cell boundary error"
            }
            _ => "the error panel underneath shows where they part",
        };
        return format!(
            "{case}, {set}: SPH (points) and FEM (lines) σ1 and σ3 along the probe line, SPH − FEM underneath: the curves should coincide; {hint}."
        );
    }
    match file {
        "map-sph-s1.png" => format!(
            "{case}: SPH σ1 at the particles, colours as in the FEM map (FEM 1st–99th percentile): the two maps should look alike; particles in a void are not drawn."
        ),
        "map-fem-s1.png" => {
            format!(
                "{case}: FEM σ1 on a 90 × 90 grid: the reference field, concentrations at the corners, tips and interfaces."
            )
        }
        "map-error-s1.png" => format!(
            "{case}: SPH − FEM σ1 at the probes (symmetric colour range, ±98th percentile): look for where the error concentrates (interfaces, crack tips, the staircased outline) and for a sign pattern (a bias)."
        ),
        _ => format!("{case}: {file}"),
    }
}

const METHOD_NOTE: &str = "SPH values at a probe: linear moving least squares (exact for linear fields) over the solid particles of the probe's region that see the probe (no fit across the rock–lining interface or the crack), at the particles' reference positions, radius 2.5 dx. Errors: relative L2 = √Σ|σ_SPH − σ_FEM|² / √Σ|σ_FEM|² over the regular probes (in-plane tensor, Frobenius); for the lined tunnel the rock stresses are total (σ0 + increments) and the lining stresses incremental in both solvers, and the \"change\" norm divides by √Σ|σ_FEM − σ0|² (rock) instead. Probe sets: `reference/probes/<case>.csv`.";

/// The Markdown of the whole run: contents, the verdict over the gates, the headline numbers, then each case.
pub fn report_markdown(results: &[CaseResult], failures: &[(String, String)], verdict: &Verdict) -> String {
    let mut md = String::from("# iksph verify: SPH against the FEniCSx reference\n\n");
    let cases: Vec<String> = results.iter().map(|r| format!("[{0}](#{0})", r.metrics.case)).collect();
    let _ = writeln!(
        md,
        "Contents: [Verdict](#verdict) · [Headline numbers](#headline-numbers){}{}\n",
        if cases.is_empty() { "" } else { " · cases: " },
        cases.join(" · ")
    );
    md.push_str(&verdict_markdown(verdict));
    md.push_str(&headline_markdown(results, failures));
    let _ = writeln!(md, "{METHOD_NOTE}\n");
    for r in results {
        md.push_str(&case_markdown(r, &format!("{}/", r.metrics.case)));
    }
    md
}

/// The headline numbers: one row per case, and the cases that failed.
fn headline_markdown(results: &[CaseResult], failures: &[(String, String)]) -> String {
    let mut md = String::from("## Headline numbers\n\n");
    let _ = writeln!(
        md,
        "| case | dx (m) | particles | SPH wall (s) | FEM wall (s) | tensor rel. L2 (regular) | lining tensor rel. L2 | crack opening error |\n|---|---|---|---|---|---|---|---|"
    );
    for r in results {
        let m = &r.metrics;
        let _ = writeln!(
            md,
            "| [{}](#{}) | {} | {} | {:.1} | {:.1} | {} | {} | {} |",
            m.case,
            m.case,
            m.dx,
            m.particles,
            m.sph_wall_s,
            m.fem_wall_s,
            pct(m.regular["all"].tensor_rel_l2),
            m.regular.get("lining").map_or("–".into(), |g| pct(g.tensor_rel_l2)),
            m.crack_opening.as_ref().map_or("–".into(), |c| pct(c.rel_error))
        );
    }
    for (c, e) in failures {
        let _ = writeln!(md, "\nFAILED {c}: {e}");
    }
    md.push('\n');
    md
}

/// Writes `DIR/metrics.json` (with `gates`: the covered gates of the verdict), `DIR/report.md` and
/// `DIR/index.html` over the cases run.
pub fn write_report(out: &Path, results: &[CaseResult], failures: &[(String, String)]) -> Result<(), VerifyError> {
    let runs: Vec<_> = results.iter().map(|r| (&r.sph.scene, &r.metrics)).collect();
    let verdict = verdict_of_reference(&runs);
    let md = report_markdown(results, failures, &verdict);
    let p = out.join("report.md");
    std::fs::write(&p, &md).map_err(io_err(&p))?;
    let p = out.join("index.html");
    std::fs::write(&p, markdown_to_html("iksph verify", &md)).map_err(io_err(&p))?;
    let all: serde_json::Map<String, Value> = results
        .iter()
        .map(|r| (r.metrics.case.clone(), serde_json::to_value(&r.metrics).expect("metrics serialise")))
        .collect();
    let v = serde_json::json!({"cases": all, "failures": failures, "gates": verdict.covered});
    let p = out.join("metrics.json");
    std::fs::write(&p, serde_json::to_string_pretty(&v).expect("json") + "\n").map_err(io_err(&p))?;
    Ok(())
}
