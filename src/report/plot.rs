//! PNG figures for the verification reports.
//!
//! Plain data in, PNG file out. Every function validates its input, skips
//! non-finite points (NaN/inf; for log axes also non-positive values) and
//! returns a [`PlotError`] when nothing drawable is left, so callers never
//! see a panic on empty or NaN data.
//!
//! Text is rendered with the DejaVu Sans font embedded by the `dejavu`
//! crate and registered with plotters' `ab_glyph` text backend, so the
//! functions work on machines without any system fonts.
//!
//! This module is a leaf: it uses no other module of the crate.

use std::fmt;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

// ---------------------------------------------------------------------------
// Public types
// ---------------------------------------------------------------------------

/// Error from a plotting function: a human-readable message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotError {
    pub message: String,
}

impl PlotError {
    pub fn new(message: impl Into<String>) -> Self {
        Self { message: message.into() }
    }
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "plot error: {}", self.message)
    }
}

impl std::error::Error for PlotError {}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeriesStyle {
    /// Solid line through the points (broken at non-finite points).
    #[default]
    Line,
    /// Filled circular markers only.
    Points,
    /// Line and markers.
    LinePoints,
    /// Dashed line in the colour of the nearest series before it that is not dashed (its
    /// spread, e.g. the minimum and the maximum over seeds beside the mean).
    Dashed,
}

/// One named x–y data series. Its colour is taken from a fixed palette by
/// its index in the plot (see the individual functions).
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    pub label: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub style: SeriesStyle,
}

impl<'a> Series<'a> {
    pub fn new(label: &'a str, x: &'a [f64], y: &'a [f64], style: SeriesStyle) -> Self {
        Self { label, x, y, style }
    }
    pub fn line(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self::new(label, x, y, SeriesStyle::Line)
    }
    pub fn points(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self::new(label, x, y, SeriesStyle::Points)
    }
    pub fn line_points(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self::new(label, x, y, SeriesStyle::LinePoints)
    }
}

/// Colour map of [`scatter_map`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColourMap {
    /// Sequential (perceptually uniform), low = dark purple, high = yellow.
    #[default]
    Viridis,
    /// Diverging blue–white–red, white at 0 (negative blue, positive red).
    /// One scale `M = max(|lo|, |hi|)` of the shown range is used for both
    /// signs, so equal magnitudes get equally strong colours.
    Diverging,
}

/// Options of the two map plots ([`scatter_map`], [`category_map`]).
#[derive(Debug, Clone, Copy)]
pub struct MapOptions<'a> {
    /// Label of the horizontal axis, with units (e.g. "x (mm)").
    pub x_label: &'a str,
    /// Label of the vertical axis, with units (e.g. "y (mm)").
    pub y_label: &'a str,
    /// Colour map ([`scatter_map`] only).
    pub colour_map: ColourMap,
    /// Fixed colour range `(lo, hi)` with `lo < hi` ([`scatter_map`] only);
    /// values outside are clamped to the end colours. `None`: the data range
    /// (for `Diverging` widened to include 0).
    pub range: Option<(f64, f64)>,
    /// Side of the square marker in data units (typically the particle
    /// spacing dx). `<= 0` or non-finite: chosen from the point density.
    pub marker_size: f64,
}

impl Default for MapOptions<'_> {
    fn default() -> Self {
        Self { x_label: "x", y_label: "y", colour_map: ColourMap::Viridis, range: None, marker_size: 0.0 }
    }
}

// ---------------------------------------------------------------------------
// Public functions
// ---------------------------------------------------------------------------

/// Values along a probe line with the error underneath: top panel the value
/// series (e.g. SPH and FEM σ1), bottom panel the error series; the x axis is
/// shared (same range, tick labels only under the bottom panel).
///
/// Colours: value series take palette entries 0, 1, …; error series continue
/// after them (so an error curve never looks like one of the value curves).
/// The error panel always includes 0 in its y range and draws a zero line.
/// `values` must contain finite data; `errors` may be empty or all NaN (the
/// panel then says so).
pub fn line_with_error(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    values: &[Series],
    error_label: &str,
    errors: &[Series],
) -> Result<(), PlotError> {
    let plan = LineErrorPlan::new(title, x_label, y_label, values, error_label, errors)?;
    save(path, &plan)
}

/// Scatter map of a scalar at 2D points with a colour bar on the right
/// (e.g. σ1 in MPa at SPH particles or FEM nodes). Equal aspect ratio;
/// square markers of side `opts.marker_size` in data units. Points with a
/// non-finite coordinate or value are skipped. `points` and `values` must
/// have the same length.
pub fn scatter_map(
    path: &Path,
    title: &str,
    points: &[[f64; 2]],
    values: &[f64],
    colour_label: &str,
    opts: &MapOptions,
) -> Result<(), PlotError> {
    let plan = ScatterPlan::new(title, points, values, colour_label, opts)?;
    save(path, &plan)
}

/// Log–log plot (e.g. error against dx, or error against wall time). With
/// `fit`, each series with at least two valid points gets a dashed
/// least-squares line in its colour and its slope in the legend
/// ("SPH, order 1.80"). The fit line is easiest to see with
/// `SeriesStyle::Points` (a solid data line would cover it). Points with a non-positive or non-finite coordinate
/// are skipped. A Pareto plot is this with `SeriesStyle::Points` and
/// `fit = false`.
pub fn loglog(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    fit: bool,
) -> Result<(), PlotError> {
    let plan = XyPlan::new(title, x_label, y_label, series, true, fit)?;
    save(path, &plan)
}

/// Least-squares slope of log y against log x (the observed order of
/// convergence). Only pairs with both values finite and positive count;
/// `None` with fewer than two such pairs, or when all their x are equal.
pub fn fitted_order(x: &[f64], y: &[f64]) -> Option<f64> {
    log_fit(x, y).map(|(slope, _)| slope)
}

/// Category map: points coloured by an integer class with a legend on the
/// right (e.g. failure mode intact / tensile / shear). Class `k` is named
/// `class_names[k]` ("class k" when missing); class 0 is drawn light grey
/// (meant for "intact"/background), the others in strong palette colours, and
/// higher classes are drawn on top of lower ones. The legend lists every
/// named class and every class present, with its count. `opts.colour_map`
/// and `opts.range` are ignored.
pub fn category_map(
    path: &Path,
    title: &str,
    points: &[[f64; 2]],
    classes: &[u8],
    class_names: &[&str],
    opts: &MapOptions,
) -> Result<(), PlotError> {
    let plan = CategoryPlan::new(title, points, classes, class_names, opts)?;
    save(path, &plan)
}

/// One map of [`category_maps`].
#[derive(Debug, Clone, Copy)]
pub struct CategoryPanel<'a> {
    /// The panel's title.
    pub title: &'a str,
    /// The points.
    pub points: &'a [[f64; 2]],
    /// Their classes.
    pub classes: &'a [u8],
}

/// Category maps side by side in one figure under `title` (e.g. the failure modes of the
/// conditions of one series), every panel drawn as by [`category_map`] with the same class names.
pub fn category_maps(
    path: &Path,
    title: &str,
    panels: &[CategoryPanel],
    class_names: &[&str],
    opts: &MapOptions,
) -> Result<(), PlotError> {
    let plans = panels
        .iter()
        .map(|p| CategoryPlan::new(p.title, p.points, p.classes, class_names, opts))
        .collect::<Result<Vec<_>, _>>()?;
    if plans.is_empty() {
        return Err(PlotError::new(format!("\"{title}\": no panels to plot")));
    }
    save(path, &PanelRow { title: title.to_string(), plans })
}

/// Plots side by side under one title.
struct PanelRow<P> {
    title: String,
    plans: Vec<P>,
}

impl<P: Plot> Plot for PanelRow<P> {
    fn size(&self) -> (u32, u32) {
        let w = self.plans.iter().map(|p| p.size().0).sum();
        let h = self.plans.iter().map(|p| p.size().1).max().unwrap_or(0);
        (w, h + TITLE_H)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let mut rest = titled_canvas(root, &self.title)?;
        for plan in &self.plans {
            let (panel, right) = rest.split_horizontally(plan.size().0);
            plan.draw(&panel)?;
            rest = right;
        }
        Ok(())
    }
}

/// A simple x–y line plot with linear axes (e.g. pressure against
/// failed-particle count). Colours by series index.
pub fn xy_lines(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series]) -> Result<(), PlotError> {
    let plan = XyPlan::new(title, x_label, y_label, series, false, false)?;
    save(path, &plan)
}

// ---------------------------------------------------------------------------
// Fonts, colours, formatting
// ---------------------------------------------------------------------------

const FONT: &str = "sans-serif";
const TITLE_PX: f64 = 28.0;
const DESC_PX: f64 = 21.0;
const TICK_PX: f64 = 17.0;
const LEGEND_PX: f64 = 17.0;
const TITLE_H: u32 = 50;

static FONTS_OK: OnceLock<bool> = OnceLock::new();

/// Registers the embedded DejaVu Sans as plotters' "sans-serif" family
/// (regular, bold, oblique) once per process.
fn ensure_fonts() -> Result<(), PlotError> {
    let ok = *FONTS_OK.get_or_init(|| {
        use plotters::style::register_font;
        register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
            && register_font(FONT, FontStyle::Oblique, dejavu::sans::oblique()).is_ok()
            && register_font(FONT, FontStyle::Italic, dejavu::sans::oblique()).is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::new("could not register the embedded DejaVu font")) }
}

fn font(px: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, px).into_font())
}

/// Series palette (matplotlib "tab10").
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn series_colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Category palette: 0 light grey (intact), then strong colours.
const CATEGORY: [RGBColor; 10] = [
    RGBColor(190, 190, 190),
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
];

fn category_colour(c: u8) -> RGBColor {
    if c == 0 { CATEGORY[0] } else { CATEGORY[1 + (c as usize - 1) % (CATEGORY.len() - 1)] }
}

/// Clamps a colour-map parameter to 0..1; a non-finite one maps to the middle.
fn unit(t: f64) -> f64 {
    if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.5 }
}

/// Viridis (plotters' colour map) at `t` in 0..1.
fn viridis(t: f64) -> RGBColor {
    ViridisRGB.get_color(unit(t))
}

/// Reversed ColorBrewer RdBu (`colorous`) at `t` in 0..1: blue (0) – near white (0.5) – red (1).
fn diverging(t: f64) -> RGBColor {
    let c = colorous::RED_BLUE.eval_continuous(1.0 - unit(t));
    RGBColor(c.r, c.g, c.b)
}

/// Maps values of a range `lo..hi` to colours.
#[derive(Debug, Clone, Copy)]
struct ColourScale {
    map: ColourMap,
    lo: f64,
    hi: f64,
}

impl ColourScale {
    fn colour(&self, v: f64) -> RGBColor {
        match self.map {
            ColourMap::Viridis => viridis((v - self.lo) / (self.hi - self.lo)),
            ColourMap::Diverging => {
                let m = self.lo.abs().max(self.hi.abs());
                let v = v.clamp(self.lo, self.hi);
                diverging(0.5 + 0.5 * v / m)
            }
        }
    }
}

/// Trims trailing zeros of a fixed-point or mantissa string.
fn trim_zeros(s: &str) -> String {
    if let Some((mant, exp)) = s.split_once('e') {
        format!("{}e{}", trim_zeros(mant), exp)
    } else if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// Tick-label formatter for a linear axis spanning `lo..hi`.
fn linear_formatter(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let span = (hi - lo).abs().max(f64::MIN_POSITIVE);
    let mag = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e5).contains(&mag);
    // Enough digits for a tick step of about span / 10.
    let decimals = ((-(span / 10.0).log10()).ceil() + 1.0).clamp(0.0, 10.0) as usize;
    let sig = ((mag / span * 10.0).log10().ceil() + 1.0).clamp(1.0, 8.0) as usize;
    move |v: &f64| {
        let v = *v;
        if v == 0.0 || v.abs() < span * 1e-9 {
            "0".to_string()
        } else if scientific {
            trim_zeros(&format!("{:.*e}", sig, v))
        } else {
            trim_zeros(&format!("{:.*}", decimals, v))
        }
    }
}

/// Tick values of a log axis spanning `r` over `px` pixels: labelled
/// (major) ticks at the mantissas 1, 2, 5 … of each decade that fit with at
/// least `gap` pixels between labels, including partial decades at the ends,
/// and unlabelled (minor) grid lines at the other integer mantissas.
fn log_ticks(r: (f64, f64), px: f64, gap: f64) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi) = (r.0.min(r.1), r.0.max(r.1));
    let decades = (hi / lo).log10().max(1e-9);
    let per_decade = px.max(1.0) / decades;
    // Mantissa sets, richest first, with their smallest spacing in decades.
    const SETS: [(&[u32], f64); 4] = [
        (&[1, 2, 3, 4, 5, 6, 7, 8, 9], 0.0458),
        (&[1, 2, 3, 4, 5, 6, 8], 0.0792),
        (&[1, 2, 3, 5], 0.1761),
        (&[1, 2, 5], std::f64::consts::LOG10_2),
    ];
    let set = SETS.iter().find(|(_, d)| d * per_decade >= gap).map(|(s, _)| *s);
    // With only powers of ten, label every k-th one.
    let every = if set.is_some() { 1 } else { (gap / per_decade).ceil().max(1.0) as i32 };
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let (mut major, mut minor) = (vec![], vec![]);
    for e in e0..=e1 {
        let p = 10f64.powi(e);
        for m in 1..=9u32 {
            let v = m as f64 * p;
            if !inside(v) {
                continue;
            }
            let labelled = match set {
                Some(s) => s.contains(&m),
                None => m == 1 && e.rem_euclid(every) == 0,
            };
            if labelled {
                major.push(v);
            } else if per_decade >= 40.0 {
                minor.push(v);
            }
        }
    }
    if major.len() < 2 {
        // Less than a decade between mantissas: linear nice ticks.
        major = nice_ticks(lo, hi, 5).into_iter().filter(|v| *v > 0.0).collect();
        minor.clear();
    }
    (major, minor)
}

/// Tick-label text for a log axis.
fn log_label(v: &f64) -> String {
    let v = *v;
    let a = v.abs();
    if a == 0.0 {
        "0".to_string()
    } else if !(1e-3..1e4).contains(&a) {
        trim_zeros(&format!("{:.2e}", v))
    } else {
        trim_zeros(&format!("{:.4}", v))
    }
}

fn de<E: fmt::Display>(e: E) -> PlotError {
    PlotError::new(format!("drawing failed: {e}"))
}

// ---------------------------------------------------------------------------
// Rendering plumbing
// ---------------------------------------------------------------------------

/// A validated plot, ready to be drawn on any plotters backend.
trait Plot {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

fn save<P: Plot>(path: &Path, plot: &P) -> Result<(), PlotError> {
    ensure_fonts()?;
    if let Some(parent) = path.parent()
        && !parent.as_os_str().is_empty()
        && !parent.exists()
    {
        std::fs::create_dir_all(parent)
            .map_err(|e| PlotError::new(format!("cannot create directory {}: {e}", parent.display())))?;
    }
    let root = BitMapBackend::new(path, plot.size()).into_drawing_area();
    plot.draw(&root)?;
    root.present().map_err(|e| PlotError::new(format!("cannot write {}: {e}", path.display())))
}

/// Renders into an RGB buffer (3 bytes per pixel, row-major); for tests.
#[allow(dead_code)]
fn render_to_buffer<P: Plot>(plot: &P) -> Result<(Vec<u8>, (u32, u32)), PlotError> {
    ensure_fonts()?;
    let (w, h) = plot.size();
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        plot.draw(&root)?;
        root.present().map_err(de)?;
    }
    Ok((buf, (w, h)))
}

/// Fills the canvas white, draws the title in a band of `TITLE_H` pixels and
/// returns the area below it.
fn titled_canvas<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    root.fill(&WHITE).map_err(de)?;
    let (top, rest) = root.split_vertically(TITLE_H);
    let (w, h) = top.dim_in_pixel();
    let style = font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Center));
    top.draw(&Text::new(title.to_string(), (w as i32 / 2, h as i32 / 2 + 4), style)).map_err(de)?;
    Ok(rest)
}

// ---------------------------------------------------------------------------
// Series cleaning and drawing
// ---------------------------------------------------------------------------

/// A series reduced to its drawable points, split into runs at invalid
/// points (so lines are broken at gaps instead of bridging them).
struct Clean {
    label: String,
    style: SeriesStyle,
    colour: RGBColor,
    runs: Vec<Vec<(f64, f64)>>,
}

impl Clean {
    fn new(s: &Series, colour: RGBColor, log: bool) -> Result<Self, PlotError> {
        if s.x.len() != s.y.len() {
            return Err(PlotError::new(format!(
                "series \"{}\": x has {} values but y has {}",
                s.label,
                s.x.len(),
                s.y.len()
            )));
        }
        let mut runs = vec![];
        let mut run = vec![];
        for (&x, &y) in s.x.iter().zip(s.y) {
            let ok = x.is_finite() && y.is_finite() && (!log || (x > 0.0 && y > 0.0));
            if ok {
                run.push((x, y));
            } else if !run.is_empty() {
                runs.push(std::mem::take(&mut run));
            }
        }
        if !run.is_empty() {
            runs.push(run);
        }
        Ok(Self { label: s.label.to_string(), style: s.style, colour, runs })
    }

    fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.runs.iter().flatten().copied()
    }
}

fn clean_all(series: &[Series], first_colour: usize, log: bool) -> Result<Vec<Clean>, PlotError> {
    // a dashed series shares the colour of the series it accompanies
    let mut colour = first_colour;
    series
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if s.style != SeriesStyle::Dashed || i == 0 {
                colour = first_colour + series[..i].iter().filter(|t| t.style != SeriesStyle::Dashed).count();
            }
            Clean::new(s, series_colour(colour), log)
        })
        .collect()
}

/// Min and max of the finite values of an iterator.
fn extent(it: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    it.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((a, b)) => Some((a.min(v), b.max(v))),
    })
}

/// A linear axis range around `lo..hi` with a relative padding.
fn padded(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 && span > 1e-12 * lo.abs().max(hi.abs()) {
        (lo - pad * span, hi + pad * span)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    }
}

/// A log axis range around `lo..hi` (both > 0), padded in decades.
fn padded_log(lo: f64, hi: f64) -> (f64, f64) {
    let (a, b) = (lo.log10(), hi.log10());
    let span = b - a;
    let pad = if span > 1e-9 { 0.06 * span } else { 0.3 };
    (10f64.powf(a - pad), 10f64.powf(b + pad))
}

const LINE_W: u32 = 2;
const MARKER_R: i32 = 4;

/// Draws one cleaned series (and its legend entry) on a chart.
fn draw_clean<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>, s: &Clean, label: &str) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    let colour = s.colour;
    let line = ShapeStyle::from(colour).stroke_width(LINE_W);
    let fill = ShapeStyle::from(colour).filled();
    if s.style == SeriesStyle::Dashed {
        for run in &s.runs {
            let anno = chart.draw_series(DashedLineSeries::new(run.clone(), 8, 5, line)).map_err(de)?;
            if run == &s.runs[0] && !label.is_empty() {
                anno.label(label);
                anno.legend(move |(x, y)| PathElement::new(vec![(x - 12, y), (x - 3, y)], line));
            }
        }
        return Ok(());
    }
    let show_line = matches!(s.style, SeriesStyle::Line | SeriesStyle::LinePoints);
    let show_points = matches!(s.style, SeriesStyle::Points | SeriesStyle::LinePoints);
    let mut labelled = false;

    if show_line {
        for run in &s.runs {
            let anno = chart.draw_series(std::iter::once(PathElement::new(run.clone(), line))).map_err(de)?;
            if !labelled && !label.is_empty() {
                labelled = true;
                anno.label(label);
                if show_points {
                    anno.legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(-12, 0), (12, 0)], line)
                            + Circle::new((0, 0), MARKER_R, fill)
                    });
                } else {
                    anno.legend(move |(x, y)| PathElement::new(vec![(x - 12, y), (x + 12, y)], line));
                }
            }
        }
    }
    if show_points {
        let anno = chart.draw_series(s.points().map(|p| Circle::new(p, MARKER_R, fill))).map_err(de)?;
        if !labelled && !label.is_empty() {
            labelled = true;
            anno.label(label);
            anno.legend(move |(x, y)| Circle::new((x, y), MARKER_R, fill));
        }
    }
    if !labelled && !label.is_empty() {
        // No drawable point: still list the series in the legend.
        let anno = chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>()).map_err(de)?;
        anno.label(format!("{label} (no data)"));
        anno.legend(move |(x, y)| PathElement::new(vec![(x - 12, y), (x + 12, y)], line));
    }
    Ok(())
}

/// Picks the chart corner with the fewest data points for the legend.
/// `norm` maps a data point to [0,1]² (0,0 = lower left).
fn legend_corner(
    points: impl Iterator<Item = (f64, f64)>,
    norm: impl Fn((f64, f64)) -> (f64, f64),
) -> SeriesLabelPosition {
    // upper right, upper left, lower right, lower left
    let mut counts = [0usize; 4];
    for p in points {
        let (u, v) = norm(p);
        let right = u > 0.55;
        let left = u < 0.45;
        let top = v > 0.6;
        let bottom = v < 0.4;
        if top && right {
            counts[0] += 1;
        }
        if top && left {
            counts[1] += 1;
        }
        if bottom && right {
            counts[2] += 1;
        }
        if bottom && left {
            counts[3] += 1;
        }
    }
    let positions = [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ];
    let mut best = 0;
    for i in 1..4 {
        if counts[i] < counts[best] {
            best = i;
        }
    }
    positions[best].clone()
}

fn draw_legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>, pos: SeriesLabelPosition) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(pos)
        .margin(12)
        .legend_area_size(34)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.6))
        .label_font(font(LEGEND_PX))
        .draw()
        .map_err(de)
}

// ---------------------------------------------------------------------------
// x–y plots (linear and log–log)
// ---------------------------------------------------------------------------

const XY_SIZE: (u32, u32) = (1000, 700);
const Y_LABEL_AREA: u32 = 95;
const X_LABEL_AREA: u32 = 62;

struct XyPlan {
    title: String,
    x_label: String,
    y_label: String,
    series: Vec<Clean>,
    log: bool,
    /// Per series: (slope, intercept of log10 y against log10 x).
    fits: Vec<Option<(f64, f64)>>,
    xr: (f64, f64),
    yr: (f64, f64),
}

impl XyPlan {
    fn new(
        title: &str,
        x_label: &str,
        y_label: &str,
        series: &[Series],
        log: bool,
        fit: bool,
    ) -> Result<Self, PlotError> {
        let clean = clean_all(series, 0, log)?;
        let all = || clean.iter().flat_map(|s| s.points());
        let (Some((x0, x1)), Some((y0, y1))) = (extent(all().map(|p| p.0)), extent(all().map(|p| p.1))) else {
            return Err(PlotError::new(format!(
                "\"{title}\": no {}data to plot",
                if log { "finite positive " } else { "finite " }
            )));
        };
        let (xr, yr) =
            if log { (padded_log(x0, x1), padded_log(y0, y1)) } else { (padded(x0, x1, 0.03), padded(y0, y1, 0.05)) };
        let fits = series.iter().map(|s| if fit { log_fit(s.x, s.y) } else { None }).collect();
        Ok(Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series: clean,
            log,
            fits,
            xr,
            yr,
        })
    }

    fn label(&self, i: usize) -> String {
        let s = &self.series[i];
        match self.fits[i] {
            Some((p, _)) if s.label.is_empty() => format!("order {p:.2}"),
            Some((p, _)) => format!("{}, order {p:.2}", s.label),
            None => s.label.clone(),
        }
    }

    fn has_legend(&self) -> bool {
        (0..self.series.len()).any(|i| !self.label(i).is_empty())
    }
}

impl Plot for XyPlan {
    fn size(&self) -> (u32, u32) {
        XY_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let area = titled_canvas(root, &self.title)?;
        let mut builder = ChartBuilder::on(&area);
        builder
            .margin_top(10)
            .margin_bottom(10)
            .margin_left(15)
            .margin_right(30)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA);
        let (xr, yr) = (self.xr, self.yr);
        if self.log {
            // Plotting-area pixels: area minus margins minus label areas.
            let (aw, ah) = area.dim_in_pixel();
            let pw = aw.saturating_sub(15 + 30 + Y_LABEL_AREA) as f64;
            let ph = ah.saturating_sub(10 + 10 + X_LABEL_AREA) as f64;
            let (xmaj, xmin) = log_ticks(xr, pw, 60.0);
            let (ymaj, ymin) = log_ticks(yr, ph, 30.0);
            let mut chart = builder
                .build_cartesian_2d(
                    (xr.0..xr.1).log_scale().with_key_points(xmaj).with_light_points(xmin),
                    (yr.0..yr.1).log_scale().with_key_points(ymaj).with_light_points(ymin),
                )
                .map_err(de)?;
            chart
                .configure_mesh()
                .x_desc(self.x_label.as_str())
                .y_desc(self.y_label.as_str())
                .x_label_formatter(&log_label)
                .y_label_formatter(&log_label)
                .bold_line_style(BLACK.mix(0.15))
                .light_line_style(BLACK.mix(0.06))
                .label_style(font(TICK_PX))
                .axis_desc_style(font(DESC_PX))
                .draw()
                .map_err(de)?;
            for (i, s) in self.series.iter().enumerate() {
                draw_clean(&mut chart, s, &self.label(i))?;
                if let (Some((p, b)), Some((xa, xb))) = (self.fits[i], extent(s.points().map(|q| q.0))) {
                    // Dashed fit line over the series' x range, sampled in log x.
                    let n = 32;
                    let pts: Vec<(f64, f64)> = (0..=n)
                        .map(|k| {
                            let lx = xa.log10() + (xb.log10() - xa.log10()) * k as f64 / n as f64;
                            (10f64.powf(lx), 10f64.powf(b + p * lx))
                        })
                        .collect();
                    let style = ShapeStyle::from(s.colour).stroke_width(2);
                    chart.draw_series(DashedLineSeries::new(pts, 10, 7, style)).map_err(de)?;
                }
            }
            if self.has_legend() {
                let (lx0, lx1, ly0, ly1) = (xr.0.log10(), xr.1.log10(), yr.0.log10(), yr.1.log10());
                let pos = legend_corner(self.series.iter().flat_map(|s| s.points()), |(x, y)| {
                    ((x.log10() - lx0) / (lx1 - lx0), (y.log10() - ly0) / (ly1 - ly0))
                });
                draw_legend(&mut chart, pos)?;
            }
        } else {
            let mut chart = builder.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(de)?;
            let fx = linear_formatter(xr.0, xr.1);
            let fy = linear_formatter(yr.0, yr.1);
            chart
                .configure_mesh()
                .x_desc(self.x_label.as_str())
                .y_desc(self.y_label.as_str())
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .max_light_lines(4)
                .bold_line_style(BLACK.mix(0.15))
                .light_line_style(BLACK.mix(0.05))
                .label_style(font(TICK_PX))
                .axis_desc_style(font(DESC_PX))
                .draw()
                .map_err(de)?;
            for (i, s) in self.series.iter().enumerate() {
                draw_clean(&mut chart, s, &self.label(i))?;
            }
            if self.has_legend() {
                let pos = legend_corner(self.series.iter().flat_map(|s| s.points()), |(x, y)| {
                    ((x - xr.0) / (xr.1 - xr.0), (y - yr.0) / (yr.1 - yr.0))
                });
                draw_legend(&mut chart, pos)?;
            }
        }
        Ok(())
    }
}

/// Least-squares fit of log10 y = b + p log10 x: Some((p, b)).
fn log_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(x, y)| x.is_finite() && y.is_finite() && **x > 0.0 && **y > 0.0)
        .map(|(x, y)| (x.log10(), y.log10()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx.is_nan() || sxx <= 1e-300 {
        return None;
    }
    let p = sxy / sxx;
    let b = my - p * mx;
    (p.is_finite() && b.is_finite()).then_some((p, b))
}

// ---------------------------------------------------------------------------
// Values with error panel
// ---------------------------------------------------------------------------

struct LineErrorPlan {
    title: String,
    x_label: String,
    y_label: String,
    error_label: String,
    values: Vec<Clean>,
    errors: Vec<Clean>,
    xr: (f64, f64),
    yr: (f64, f64),
    er: (f64, f64),
    errors_empty: bool,
}

impl LineErrorPlan {
    fn new(
        title: &str,
        x_label: &str,
        y_label: &str,
        values: &[Series],
        error_label: &str,
        errors: &[Series],
    ) -> Result<Self, PlotError> {
        let values_c = clean_all(values, 0, false)?;
        let errors_c = clean_all(errors, values.len(), false)?;
        let vals = || values_c.iter().flat_map(|s| s.points());
        let errs = || errors_c.iter().flat_map(|s| s.points());
        let (Some((y0, y1)), Some(_)) = (extent(vals().map(|p| p.1)), extent(vals().map(|p| p.0))) else {
            return Err(PlotError::new(format!("\"{title}\": no finite value data to plot")));
        };
        let (x0, x1) = extent(vals().chain(errs()).map(|p| p.0)).expect("values are non-empty");
        let errors_empty = errs().next().is_none();
        let er = match extent(errs().map(|p| p.1)) {
            Some((a, b)) => padded(a.min(0.0), b.max(0.0), 0.08),
            None => (-1.0, 1.0),
        };
        Ok(Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            error_label: error_label.to_string(),
            values: values_c,
            errors: errors_c,
            xr: padded(x0, x1, 0.02),
            yr: padded(y0, y1, 0.06),
            er,
            errors_empty,
        })
    }
}

impl Plot for LineErrorPlan {
    fn size(&self) -> (u32, u32) {
        XY_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let area = titled_canvas(root, &self.title)?;
        let (_, h) = area.dim_in_pixel();
        let (upper, lower) = area.split_vertically((h as f64 * 0.60) as u32);
        let (xr, yr, er) = (self.xr, self.yr, self.er);
        let fx = linear_formatter(xr.0, xr.1);
        let fy = linear_formatter(yr.0, yr.1);
        let fe = linear_formatter(er.0, er.1);
        let no_label = |_: &f64| String::new();

        // Top: values. A small x label area keeps tick marks but no numbers.
        let mut top = ChartBuilder::on(&upper)
            .margin_top(10)
            .margin_bottom(4)
            .margin_left(15)
            .margin_right(30)
            .x_label_area_size(8)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(de)?;
        top.configure_mesh()
            .y_desc(self.y_label.as_str())
            .x_label_formatter(&no_label)
            .y_label_formatter(&fy)
            .y_labels(8)
            .max_light_lines(4)
            .bold_line_style(BLACK.mix(0.15))
            .light_line_style(BLACK.mix(0.05))
            .label_style(font(TICK_PX))
            .axis_desc_style(font(DESC_PX))
            .draw()
            .map_err(de)?;
        for s in &self.values {
            draw_clean(&mut top, s, &s.label)?;
        }
        if self.values.iter().any(|s| !s.label.is_empty()) {
            let pos = legend_corner(self.values.iter().flat_map(|s| s.points()), |(x, y)| {
                ((x - xr.0) / (xr.1 - xr.0), (y - yr.0) / (yr.1 - yr.0))
            });
            draw_legend(&mut top, pos)?;
        }

        // Bottom: errors.
        let mut bottom = ChartBuilder::on(&lower)
            .margin_top(6)
            .margin_bottom(10)
            .margin_left(15)
            .margin_right(30)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(xr.0..xr.1, er.0..er.1)
            .map_err(de)?;
        bottom
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.error_label.as_str())
            .x_label_formatter(&fx)
            .y_label_formatter(&fe)
            .y_labels(5)
            .max_light_lines(4)
            .bold_line_style(BLACK.mix(0.15))
            .light_line_style(BLACK.mix(0.05))
            .label_style(font(TICK_PX))
            .axis_desc_style(font(DESC_PX))
            .draw()
            .map_err(de)?;
        if er.0 < 0.0 && er.1 > 0.0 {
            bottom
                .draw_series(std::iter::once(PathElement::new(
                    vec![(xr.0, 0.0), (xr.1, 0.0)],
                    ShapeStyle::from(BLACK.mix(0.6)).stroke_width(1),
                )))
                .map_err(de)?;
        }
        for s in &self.errors {
            draw_clean(&mut bottom, s, &s.label)?;
        }
        if self.errors_empty {
            let (w, h) = bottom.plotting_area().dim_in_pixel();
            let (bx, by) = bottom.plotting_area().get_base_pixel();
            let grey = BLACK.mix(0.6);
            let style = font(DESC_PX).color(&grey).pos(Pos::new(HPos::Center, VPos::Center));
            lower
                .draw(&Text::new(
                    "(no finite error data)",
                    (bx - lower.get_base_pixel().0 + w as i32 / 2, by - lower.get_base_pixel().1 + h as i32 / 2),
                    style,
                ))
                .map_err(de)?;
        } else if self.errors.iter().any(|s| !s.label.is_empty()) {
            let pos = legend_corner(self.errors.iter().flat_map(|s| s.points()), |(x, y)| {
                ((x - xr.0) / (xr.1 - xr.0), (y - er.0) / (er.1 - er.0))
            });
            draw_legend(&mut bottom, pos)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Maps (equal aspect ratio, square markers)
// ---------------------------------------------------------------------------

const MAP_MARGIN: u32 = 12;
const MAP_MAX_PLOT: f64 = 720.0;
const MAP_MIN_PLOT: f64 = 320.0;

/// Geometry shared by the map plots: the data window, chosen so that one
/// data unit is the same number of pixels in x and y.
#[derive(Debug, Clone, Copy)]
struct MapFrame {
    /// Canvas size.
    size: (u32, u32),
    /// Width of the side panel (colour bar or legend).
    side_w: u32,
    /// Half the marker side, data units.
    half: f64,
    /// Data bounding box of the points (unpadded).
    bbox: (f64, f64, f64, f64),
}

impl MapFrame {
    fn new(pts: &[(f64, f64)], marker_size: f64, side_w: u32) -> Self {
        let (x0, x1) = extent(pts.iter().map(|p| p.0)).unwrap_or((0.0, 1.0));
        let (y0, y1) = extent(pts.iter().map(|p| p.1)).unwrap_or((0.0, 1.0));
        let (sx, sy) = (x1 - x0, y1 - y0);
        let marker = if marker_size.is_finite() && marker_size > 0.0 {
            marker_size
        } else {
            // One marker per point over the bounding box area (or length).
            let n = pts.len().max(1) as f64;
            let auto = if sx > 0.0 && sy > 0.0 { (sx * sy / n).sqrt() } else { sx.max(sy) / n };
            if auto > 0.0 { auto } else { 1.0 }
        };
        // Aspect of the padded window decides the plot-area shape.
        let pad = |s: f64| marker + 0.03 * s;
        let (wx, wy) = (sx + 2.0 * pad(sx), sy + 2.0 * pad(sy));
        let aspect = (wy / wx).clamp(1e-3, 1e3);
        let (mut pw, mut ph) = (MAP_MAX_PLOT, MAP_MAX_PLOT * aspect);
        if ph > MAP_MAX_PLOT {
            ph = MAP_MAX_PLOT;
            pw = MAP_MAX_PLOT / aspect;
        }
        let (pw, ph) = (pw.max(MAP_MIN_PLOT), ph.max(MAP_MIN_PLOT * 0.8));
        let w = MAP_MARGIN + Y_LABEL_AREA + pw.round() as u32 + MAP_MARGIN + side_w;
        let h = TITLE_H + MAP_MARGIN + ph.round() as u32 + X_LABEL_AREA + MAP_MARGIN;
        Self { size: (w, h), side_w, half: 0.5 * marker, bbox: (x0, x1, y0, y1) }
    }

    /// Splits the area below the title into the map part and the side panel.
    fn split<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
        let (w, _) = area.dim_in_pixel();
        area.split_horizontally(w.saturating_sub(self.side_w))
    }

    /// Builds the equal-aspect map chart on the map part.
    fn build<'a, DB: DrawingBackend>(
        &self,
        left: &'a DrawingArea<DB, Shift>,
    ) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, PlotError> {
        let (left_w, h) = left.dim_in_pixel();
        // Pixel size of the plotting area (see ChartBuilder: area minus
        // margins minus label areas).
        let pw = left_w.saturating_sub(2 * MAP_MARGIN + Y_LABEL_AREA).max(10) as f64;
        let ph = h.saturating_sub(2 * MAP_MARGIN + X_LABEL_AREA).max(10) as f64;
        let (x0, x1, y0, y1) = self.bbox;
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let m = self.half * 2.0;
        let mut wx = (x1 - x0) * 1.06 + 2.0 * m;
        let mut wy = (y1 - y0) * 1.06 + 2.0 * m;
        // Equal scale: widen the window in the direction that has room.
        let scale = (pw / wx).min(ph / wy);
        wx = pw / scale;
        wy = ph / scale;
        let chart = ChartBuilder::on(left)
            .margin(MAP_MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(cx - 0.5 * wx..cx + 0.5 * wx, cy - 0.5 * wy..cy + 0.5 * wy)
            .map_err(de)?;
        Ok(chart)
    }
}

fn configure_map_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x_label: &str,
    y_label: &str,
) -> Result<(), PlotError> {
    let xr = chart.x_range();
    let yr = chart.y_range();
    let fx = linear_formatter(xr.start, xr.end);
    let fy = linear_formatter(yr.start, yr.end);
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.08))
        .label_style(font(TICK_PX))
        .axis_desc_style(font(DESC_PX))
        .draw()
        .map_err(de)
}

/// Draws square markers (side `2 half` data units; at least 2 pixels).
fn draw_squares<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    half: f64,
    items: impl Iterator<Item = ((f64, f64), RGBColor)>,
) -> Result<(), PlotError> {
    let xr = chart.x_range();
    let (pw, _) = chart.plotting_area().dim_in_pixel();
    let px_per_unit = pw as f64 / (xr.end - xr.start);
    let side_px = 2.0 * half * px_per_unit;
    if side_px >= 2.0 {
        chart
            .draw_series(
                items.map(|((x, y), c)| Rectangle::new([(x - half, y - half), (x + half, y + half)], c.filled())),
            )
            .map_err(de)?;
    } else {
        chart
            .draw_series(items.map(|(p, c)| EmptyElement::at(p) + Rectangle::new([(-1, -1), (0, 0)], c.filled())))
            .map_err(de)?;
    }
    Ok(())
}

struct ScatterPlan {
    title: String,
    colour_label: String,
    x_label: String,
    y_label: String,
    pts: Vec<(f64, f64)>,
    vals: Vec<f64>,
    scale: ColourScale,
    frame: MapFrame,
}

const COLOURBAR_W: u32 = 190;

impl ScatterPlan {
    fn new(
        title: &str,
        points: &[[f64; 2]],
        values: &[f64],
        colour_label: &str,
        opts: &MapOptions,
    ) -> Result<Self, PlotError> {
        if points.len() != values.len() {
            return Err(PlotError::new(format!("\"{title}\": {} points but {} values", points.len(), values.len())));
        }
        let (pts, vals): (Vec<(f64, f64)>, Vec<f64>) = points
            .iter()
            .zip(values)
            .filter(|(p, v)| p[0].is_finite() && p[1].is_finite() && v.is_finite())
            .map(|(p, v)| ((p[0], p[1]), *v))
            .unzip();
        let Some((vmin, vmax)) = extent(vals.iter().copied()) else {
            return Err(PlotError::new(format!("\"{title}\": no finite points to plot")));
        };
        let (lo, hi) = match opts.range {
            Some((lo, hi)) => {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(PlotError::new(format!("\"{title}\": invalid colour range ({lo}, {hi})")));
                }
                (lo, hi)
            }
            None => {
                let (lo, hi) = match opts.colour_map {
                    ColourMap::Viridis => (vmin, vmax),
                    ColourMap::Diverging => (vmin.min(0.0), vmax.max(0.0)),
                };
                if hi - lo > 1e-12 * lo.abs().max(hi.abs()) && hi > lo { (lo, hi) } else { padded(lo, hi, 0.0) }
            }
        };
        let frame = MapFrame::new(&pts, opts.marker_size, COLOURBAR_W);
        Ok(Self {
            title: title.to_string(),
            colour_label: colour_label.to_string(),
            x_label: opts.x_label.to_string(),
            y_label: opts.y_label.to_string(),
            pts,
            vals,
            scale: ColourScale { map: opts.colour_map, lo, hi },
            frame,
        })
    }
}

impl Plot for ScatterPlan {
    fn size(&self) -> (u32, u32) {
        self.frame.size
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let area = titled_canvas(root, &self.title)?;
        let (left, side) = self.frame.split(&area);
        let mut chart = self.frame.build(&left)?;
        configure_map_mesh(&mut chart, &self.x_label, &self.y_label)?;
        let scale = self.scale;
        draw_squares(
            &mut chart,
            self.frame.half,
            self.pts.iter().zip(&self.vals).map(|(p, v)| (*p, scale.colour(*v))),
        )?;

        // Colour bar, aligned with the plotting area.
        draw_colour_bar(&side, scale, &self.colour_label)
    }
}

/// "Nice" ticks (1, 2, 2.5, 5 × 10^k steps) inside `lo..=hi`, at most
/// about `max_n` of them.
fn nice_ticks(lo: f64, hi: f64, max_n: usize) -> Vec<f64> {
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 || !span.is_finite() {
        return vec![lo];
    }
    let raw = span / max_n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// Draws a vertical colour bar in the side panel, spanning the same pixel
/// rows as the map's plotting area, with ticks and the rotated label.
fn draw_colour_bar<DB: DrawingBackend>(
    side: &DrawingArea<DB, Shift>,
    scale: ColourScale,
    label: &str,
) -> Result<(), PlotError> {
    let (sw, sh) = side.dim_in_pixel();
    let (lo, hi) = (scale.lo, scale.hi);
    let top = MAP_MARGIN as i32;
    let bot = sh as i32 - (MAP_MARGIN + X_LABEL_AREA) as i32; // exclusive
    let (x0, x1) = (16, 16 + 30);
    if bot - top < 4 {
        return Ok(());
    }
    let rows = bot - top;
    for r in 0..rows {
        let v = hi - (r as f64 + 0.5) / rows as f64 * (hi - lo);
        side.draw(&Rectangle::new([(x0, top + r), (x1, top + r + 1)], scale.colour(v).filled())).map_err(de)?;
    }
    side.draw(&Rectangle::new([(x0, top), (x1, bot)], ShapeStyle::from(BLACK).stroke_width(1))).map_err(de)?;
    let fmt = linear_formatter(lo, hi);
    let tick_style = font(TICK_PX).pos(Pos::new(HPos::Left, VPos::Center));
    let mut max_w = 0u32;
    for t in nice_ticks(lo, hi, 8) {
        let y = top + ((hi - t) / (hi - lo) * (rows - 1) as f64).round() as i32;
        side.draw(&PathElement::new(vec![(x1, y), (x1 + 6, y)], BLACK)).map_err(de)?;
        let text = fmt(&t);
        if let Ok((w, _)) = side.estimate_text_size(&text, &tick_style) {
            max_w = max_w.max(w);
        }
        side.draw(&Text::new(text, (x1 + 10, y), tick_style.clone())).map_err(de)?;
    }
    let desc_x = (x1 + 10 + max_w as i32 + 14).min(sw as i32 - 26);
    let desc = font(DESC_PX).transform(FontTransform::Rotate270).pos(Pos::new(HPos::Center, VPos::Top));
    side.draw(&Text::new(label.to_string(), (desc_x, (top + bot) / 2), desc)).map_err(de)?;
    Ok(())
}

struct CategoryPlan {
    title: String,
    x_label: String,
    y_label: String,
    /// Points sorted by class (lower classes first, drawn underneath).
    pts: Vec<((f64, f64), u8)>,
    /// Legend entries: (class, name, count).
    legend: Vec<(u8, String, usize)>,
    frame: MapFrame,
}

impl CategoryPlan {
    fn new(
        title: &str,
        points: &[[f64; 2]],
        classes: &[u8],
        class_names: &[&str],
        opts: &MapOptions,
    ) -> Result<Self, PlotError> {
        if points.len() != classes.len() {
            return Err(PlotError::new(format!("\"{title}\": {} points but {} classes", points.len(), classes.len())));
        }
        let mut pts: Vec<((f64, f64), u8)> = points
            .iter()
            .zip(classes)
            .filter(|(p, _)| p[0].is_finite() && p[1].is_finite())
            .map(|(p, c)| ((p[0], p[1]), *c))
            .collect();
        if pts.is_empty() {
            return Err(PlotError::new(format!("\"{title}\": no finite points to plot")));
        }
        pts.sort_by_key(|(_, c)| *c);
        let mut counts = [0usize; 256];
        for (_, c) in &pts {
            counts[*c as usize] += 1;
        }
        let legend = (0..256usize)
            .filter(|&c| c < class_names.len() || counts[c] > 0)
            .map(|c| {
                let name = class_names.get(c).map(|s| s.to_string()).unwrap_or_else(|| format!("class {c}"));
                (c as u8, name, counts[c])
            })
            .collect::<Vec<_>>();
        // Side panel wide enough for the longest "name (count)".
        let longest = legend.iter().map(|(_, n, k)| n.chars().count() + k.to_string().len() + 3).max().unwrap_or(8);
        let side_w = (60 + (longest as f64 * LEGEND_PX * 0.62) as u32).clamp(150, 420);
        let only: Vec<(f64, f64)> = pts.iter().map(|(p, _)| *p).collect();
        let frame = MapFrame::new(&only, opts.marker_size, side_w);
        Ok(Self {
            title: title.to_string(),
            x_label: opts.x_label.to_string(),
            y_label: opts.y_label.to_string(),
            pts,
            legend,
            frame,
        })
    }
}

impl Plot for CategoryPlan {
    fn size(&self) -> (u32, u32) {
        self.frame.size
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let area = titled_canvas(root, &self.title)?;
        let (left, side) = self.frame.split(&area);
        let mut chart = self.frame.build(&left)?;
        configure_map_mesh(&mut chart, &self.x_label, &self.y_label)?;
        draw_squares(&mut chart, self.frame.half, self.pts.iter().map(|(p, c)| (*p, category_colour(*c))))?;

        // Legend in the side panel, top-aligned with the plotting area.
        let row = (LEGEND_PX * 1.7) as i32;
        let x0 = 16;
        let y0 = MAP_MARGIN as i32 + 6;
        let box_style = ShapeStyle::from(BLACK.mix(0.7)).stroke_width(1);
        let rows = self.legend.len() as i32;
        let (sw, _) = side.dim_in_pixel();
        side.draw(&Rectangle::new([(x0 - 8, y0 - 8), (sw as i32 - 6, y0 + rows * row + 2)], box_style)).map_err(de)?;
        for (i, (c, name, count)) in self.legend.iter().enumerate() {
            let y = y0 + i as i32 * row;
            let s = (LEGEND_PX * 1.1) as i32;
            side.draw(&Rectangle::new([(x0, y), (x0 + s, y + s)], category_colour(*c).filled())).map_err(de)?;
            side.draw(&Rectangle::new([(x0, y), (x0 + s, y + s)], box_style)).map_err(de)?;
            let style = font(LEGEND_PX).pos(Pos::new(HPos::Left, VPos::Center));
            side.draw(&Text::new(format!("{name} ({count})"), (x0 + s + 10, y + s / 2), style)).map_err(de)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    /// Distinct colours in an RGB buffer (sampled).
    fn colours(buf: &[u8]) -> HashSet<(u8, u8, u8)> {
        buf.chunks_exact(3).step_by(7).map(|p| (p[0], p[1], p[2])).collect()
    }

    fn has_colour_near(buf: &[u8], c: RGBColor, tol: i32) -> bool {
        buf.chunks_exact(3).any(|p| {
            (p[0] as i32 - c.0 as i32).abs() <= tol
                && (p[1] as i32 - c.1 as i32).abs() <= tol
                && (p[2] as i32 - c.2 as i32).abs() <= tol
        })
    }

    /// Number of dark (text/axis) pixels.
    fn dark_pixels(buf: &[u8]) -> usize {
        buf.chunks_exact(3).filter(|p| p[0] < 80 && p[1] < 80 && p[2] < 80).count()
    }

    /// Dark pixels in the title band: proves that text was rasterised.
    fn title_ink(buf: &[u8], w: u32) -> usize {
        dark_pixels(&buf[..(w * TITLE_H * 3) as usize])
    }

    fn check_png(path: &Path) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert!(bytes.len() > 10_000, "PNG too small: {} bytes", bytes.len());
    }

    fn sample() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..=50).map(|i| i as f64 / 50.0).collect();
        let a: Vec<f64> = x.iter().map(|x| (6.0 * x).sin() * 10.0).collect();
        let b: Vec<f64> = x.iter().map(|x| (6.0 * x).sin() * 10.0 + 0.5 * x).collect();
        (x, a, b)
    }

    fn grid(n: usize) -> Vec<[f64; 2]> {
        let mut p = vec![];
        for j in 0..n {
            for i in 0..(2 * n) {
                p.push([(i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64]);
            }
        }
        p
    }

    #[test]
    fn fitted_order_recovers_slope() {
        let x = [0.1, 0.05, 0.025, 0.0125];
        let y: Vec<f64> = x.iter().map(|x| x * x).collect();
        assert!((fitted_order(&x, &y).unwrap() - 2.0).abs() < 1e-12);
        let y3: Vec<f64> = x.iter().map(|x| 7.0 * x * x * x).collect();
        assert!((fitted_order(&x, &y3).unwrap() - 3.0).abs() < 1e-12);
        // NaN, zero and negative entries are ignored.
        let xn = [0.1, f64::NAN, 0.05, 0.0, 0.025, -1.0];
        let yn = [0.01, 1.0, 0.0025, 1.0, 0.000625, 1.0];
        assert!((fitted_order(&xn, &yn).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(fitted_order(&[1.0], &[1.0]), None);
        assert_eq!(fitted_order(&[], &[]), None);
        assert_eq!(fitted_order(&[1.0, 1.0], &[1.0, 2.0]), None);
        assert_eq!(fitted_order(&[f64::NAN, 1.0], &[1.0, 2.0]), None);
    }

    #[test]
    fn line_with_error_renders() {
        let (x, a, b) = sample();
        let e: Vec<f64> = a.iter().zip(&b).map(|(a, b)| a - b).collect();
        let v = [Series::line("SPH", &x, &a), Series::points("FEM", &x, &b)];
        let er = [Series::line("SPH − FEM", &x, &e)];
        let plan = LineErrorPlan::new("σ1 along y = 0", "x (mm)", "σ1 (MPa)", &v, "error (MPa)", &er).unwrap();
        let (buf, _) = render_to_buffer(&plan).unwrap();
        assert!(has_colour_near(&buf, PALETTE[0], 0));
        assert!(has_colour_near(&buf, PALETTE[1], 0));
        assert!(has_colour_near(&buf, PALETTE[2], 0));
        assert!(dark_pixels(&buf) > 2000, "text and axes drawn");
        assert!(title_ink(&buf, 1000) > 200, "title text drawn");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("lwe.png");
        line_with_error(&p, "t", "x (mm)", "σ1 (MPa)", &v, "err", &er).unwrap();
        check_png(&p);
        // Empty error list is fine.
        line_with_error(&p, "t", "x", "y", &v, "err", &[]).unwrap();
    }

    #[test]
    fn colour_maps_run_from_end_to_end() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(254, 232, 37));
        let (lo, mid, hi) = (diverging(0.0), diverging(0.5), diverging(1.0));
        assert!(lo.2 > lo.0 + 50, "negative end is blue: {lo:?}");
        assert!(hi.0 > hi.2 + 50, "positive end is red: {hi:?}");
        assert!(mid.0 > 230 && mid.1 > 230 && mid.2 > 230, "middle is near white: {mid:?}");
        assert_eq!(viridis(f64::NAN), viridis(0.5));
    }

    #[test]
    fn scatter_map_renders_both_colour_maps() {
        let pts = grid(20);
        let vals: Vec<f64> = pts.iter().map(|p| (p[0] - 1.0) * 50.0).collect();
        for map in [ColourMap::Viridis, ColourMap::Diverging] {
            let opts = MapOptions {
                x_label: "x (mm)",
                y_label: "y (mm)",
                colour_map: map,
                marker_size: 0.05,
                ..Default::default()
            };
            let plan = ScatterPlan::new("σ1", &pts, &vals, "σ1 (MPa)", &opts).unwrap();
            let (buf, (w, _)) = render_to_buffer(&plan).unwrap();
            assert!(title_ink(&buf, w) > 20, "title text drawn");
            assert!(colours(&buf).len() > 50, "many colours in a colour map plot");
            let ends = match map {
                ColourMap::Viridis => [viridis(0.0), viridis(1.0)],
                ColourMap::Diverging => [diverging(0.0), diverging(1.0)],
            };
            for c in ends {
                assert!(has_colour_near(&buf, c, 3));
            }
            assert!(dark_pixels(&buf) > 2000);
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/dir/map.png");
        let opts = MapOptions { range: Some((-10.0, 10.0)), ..Default::default() };
        scatter_map(&p, "σ1", &pts, &vals, "σ1 (MPa)", &opts).unwrap();
        check_png(&p);
    }

    #[test]
    fn scatter_map_equal_aspect() {
        // A 2:1 domain: the plotting area must be about 2:1 too.
        let pts = grid(10);
        let vals = vec![1.0; pts.len()];
        let plan = ScatterPlan::new("t", &pts, &vals, "v", &MapOptions::default()).unwrap();
        ensure_fonts().unwrap();
        let (w, h) = plan.size();
        let mut buf = vec![0u8; (w * h * 3) as usize];
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let area = titled_canvas(&root, "t").unwrap();
        let (left, _) = plan.frame.split(&area);
        let chart = plan.frame.build(&left).unwrap();
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        let (xr, yr) = (chart.x_range(), chart.y_range());
        let sx = pw as f64 / (xr.end - xr.start);
        let sy = ph as f64 / (yr.end - yr.start);
        assert!((sx / sy - 1.0).abs() < 0.01, "sx {sx} sy {sy}");
        assert!(xr.start <= 0.0 && xr.end >= 2.0 && yr.start <= 0.0 && yr.end >= 1.0);
    }

    #[test]
    fn category_map_renders() {
        let pts = grid(16);
        let classes: Vec<u8> = pts
            .iter()
            .map(|p| {
                if p[0] < 0.5 {
                    1
                } else if p[1] > 0.7 {
                    2
                } else {
                    0
                }
            })
            .collect();
        let opts = MapOptions { marker_size: 1.0 / 16.0, ..Default::default() };
        let plan = CategoryPlan::new("modes", &pts, &classes, &["intact", "tensile", "shear"], &opts).unwrap();
        let (buf, _) = render_to_buffer(&plan).unwrap();
        for c in 0..3 {
            assert!(has_colour_near(&buf, category_colour(c), 0), "class {c}");
        }
        assert_eq!(plan.legend.len(), 3);
        assert_eq!(plan.legend.iter().map(|l| l.2).sum::<usize>(), pts.len());
        // A class beyond the names is listed as "class 5".
        let mut cl2 = classes.clone();
        cl2[0] = 5;
        let plan = CategoryPlan::new("m", &pts, &cl2, &["intact"], &opts).unwrap();
        assert!(plan.legend.iter().any(|l| l.1 == "class 5"));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cat.png");
        category_map(&p, "modes", &pts, &classes, &["intact", "tensile", "shear"], &opts).unwrap();
        check_png(&p);
    }

    #[test]
    fn category_panels_sit_side_by_side_under_one_title() {
        let pts = grid(8);
        let classes: Vec<u8> = pts.iter().map(|p| u8::from(p[0] < 0.5)).collect();
        let opts = MapOptions { marker_size: 1.0 / 8.0, ..Default::default() };
        let plan = |t| CategoryPlan::new(t, &pts, &classes, &["intact", "tensile"], &opts).unwrap();
        let one = plan("a");
        let row = PanelRow { title: "two".into(), plans: vec![plan("a"), plan("b")] };
        assert_eq!(row.size(), (2 * one.size().0, one.size().1 + TITLE_H));
        let (buf, (w, _)) = render_to_buffer(&row).unwrap();
        assert!(title_ink(&buf, w) > 0);
        assert!(has_colour_near(&buf, category_colour(1), 0));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("row.png");
        let panels = [CategoryPanel { title: "a", points: &pts, classes: &classes }; 2];
        category_maps(&p, "two", &panels, &["intact", "tensile"], &opts).unwrap();
        check_png(&p);
        assert!(category_maps(&p, "none", &[], &["intact"], &opts).is_err());
    }

    #[test]
    fn a_dashed_series_takes_the_colour_of_the_series_it_accompanies() {
        let x = [0.0, 1.0];
        let s = [
            Series::line("a", &x, &x),
            Series::new("", &x, &x, SeriesStyle::Dashed),
            Series::line("b", &x, &x),
            Series::new("b min / max", &x, &x, SeriesStyle::Dashed),
        ];
        let clean = clean_all(&s, 0, false).unwrap();
        let colours: Vec<RGBColor> = clean.iter().map(|c| c.colour).collect();
        assert_eq!(colours, vec![series_colour(0), series_colour(0), series_colour(1), series_colour(1)]);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("dashed.png");
        xy_lines(&p, "dashed", "x", "y", &s).unwrap();
        check_png(&p);
    }

    #[test]
    fn loglog_and_xy_render() {
        let dx = [0.1, 0.05, 0.025, 0.0125];
        let e1: Vec<f64> = dx.iter().map(|x| 3.0 * x * x).collect();
        let e2: Vec<f64> = dx.iter().map(|x| 0.5 * x).collect();
        let s = [Series::line_points("SPH", &dx, &e1), Series::points("other", &dx, &e2)];
        let plan = XyPlan::new("conv", "dx (mm)", "L2 error", &s, true, true).unwrap();
        assert_eq!(plan.label(0), "SPH, order 2.00");
        assert_eq!(plan.label(1), "other, order 1.00");
        let (buf, _) = render_to_buffer(&plan).unwrap();
        assert!(has_colour_near(&buf, PALETTE[0], 0));
        assert!(has_colour_near(&buf, PALETTE[1], 0));
        assert!(dark_pixels(&buf) > 2000);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("ll.png");
        loglog(&p, "conv", "dx (mm)", "L2 error", &s, true).unwrap();
        check_png(&p);
        let p = dir.path().join("xy.png");
        xy_lines(&p, "p", "failed particles", "p (MPa)", &s).unwrap();
        check_png(&p);
    }

    #[test]
    fn nan_points_are_skipped() {
        let x = [0.0, 1.0, f64::NAN, 3.0, 4.0];
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        let s = [Series::line_points("a", &x, &y)];
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("nan.png");
        xy_lines(&p, "nan", "x", "y", &s).unwrap();
        check_png(&p);
        loglog(&p, "nan", "x", "y", &s, true).unwrap();
        line_with_error(&p, "nan", "x", "y", &s, "e", &s).unwrap();
        let nan_only = [f64::NAN; 5];
        line_with_error(&p, "nan", "x", "y", &s, "e", &[Series::line("e", &x, &nan_only)]).unwrap();
        let pts = [[0.0, 0.0], [f64::NAN, 1.0], [1.0, 1.0], [2.0, 0.5]];
        let vals = [1.0, 2.0, f64::NAN, 3.0];
        scatter_map(&p, "m", &pts, &vals, "v", &MapOptions::default()).unwrap();
        category_map(&p, "c", &pts, &[0, 1, 2, 1], &["a", "b", "c"], &MapOptions::default()).unwrap();
        // A single point and constant values.
        scatter_map(&p, "m", &pts[..1], &vals[..1], "v", &MapOptions::default()).unwrap();
        xy_lines(&p, "one", "x", "y", &[Series::points("p", &[1.0], &[1.0])]).unwrap();
        loglog(&p, "one", "x", "y", &[Series::points("p", &[1.0], &[1.0])], true).unwrap();
    }

    #[test]
    fn no_finite_data_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.png");
        let nan = [f64::NAN; 3];
        let x = [1.0, 2.0, 3.0];
        assert!(xy_lines(&p, "t", "x", "y", &[]).is_err());
        assert!(xy_lines(&p, "t", "x", "y", &[Series::line("a", &x, &nan)]).is_err());
        assert!(loglog(&p, "t", "x", "y", &[Series::line("a", &x, &[-1.0, 0.0, -2.0])], true).is_err());
        assert!(line_with_error(&p, "t", "x", "y", &[], "e", &[]).is_err());
        assert!(scatter_map(&p, "t", &[], &[], "v", &MapOptions::default()).is_err());
        assert!(scatter_map(&p, "t", &[[0.0, 0.0]], &[f64::NAN], "v", &MapOptions::default()).is_err());
        assert!(category_map(&p, "t", &[], &[], &[], &MapOptions::default()).is_err());
        // Length mismatches and bad ranges are errors too, never panics.
        assert!(xy_lines(&p, "t", "x", "y", &[Series::line("a", &x, &x[..2])]).is_err());
        assert!(scatter_map(&p, "t", &[[0.0, 0.0]], &[], "v", &MapOptions::default()).is_err());
        let bad = MapOptions { range: Some((1.0, 1.0)), ..Default::default() };
        assert!(scatter_map(&p, "t", &[[0.0, 0.0]], &[1.0], "v", &bad).is_err());
        assert!(!p.exists(), "no file written on error");
        let err = xy_lines(&p, "t", "x", "y", &[]).unwrap_err();
        assert!(err.to_string().contains("no finite data"), "{err}");
    }

    #[test]
    fn ticks() {
        assert_eq!(nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
        assert_eq!(nice_ticks(-27.0, 22.0, 8), vec![-20.0, -10.0, 0.0, 10.0, 20.0]);
        // Log axis over 1.2 decades on 860 px: 1, 2, 3, 5 per decade,
        // including the partial decade at the low end.
        let (major, minor) = log_ticks((0.004, 0.09), 860.0, 60.0);
        let want = [0.005, 0.01, 0.02, 0.03, 0.05];
        assert_eq!(major.len(), want.len(), "{major:?}");
        for (a, b) in major.iter().zip(want) {
            assert!((a / b - 1.0).abs() < 1e-12, "{major:?}");
        }
        assert!(!minor.is_empty());
        // Many decades: powers of ten only, thinned.
        let (major, _) = log_ticks((1e-12, 1e12), 500.0, 60.0);
        assert!(major.len() >= 2 && major.len() <= 9, "{major:?}");
        // Less than one mantissa step: linear ticks.
        let (major, _) = log_ticks((0.31, 0.34), 860.0, 60.0);
        assert!(major.len() >= 2, "{major:?}");
    }

    #[test]
    fn formatters() {
        let f = linear_formatter(0.0, 1.0);
        assert_eq!(f(&0.25), "0.25");
        assert_eq!(f(&0.30000000000000004), "0.3");
        assert_eq!(f(&1.0), "1");
        let g = linear_formatter(0.0, 2e7);
        assert_eq!(g(&1.5e7), "1.5e7");
        let h = linear_formatter(-120.0, 80.0);
        assert_eq!(h(&-100.0), "-100");
        assert_eq!(log_label(&1e-4), "1e-4");
        assert_eq!(log_label(&0.01), "0.01");
        assert_eq!(log_label(&100.0), "100");
    }

    /// Writes one example of each plot to /tmp/plot-examples (ignored by
    /// default; run with `--ignored` to look at the figures).
    #[test]
    #[ignore]
    fn render_examples() {
        let dir = Path::new("/tmp/plot-examples");
        let (x, a, b) = sample();
        let e: Vec<f64> = a.iter().zip(&b).map(|(a, b)| a - b).collect();
        let rel: Vec<f64> = e.iter().map(|e| e * 0.5).collect();
        line_with_error(
            &dir.join("line_with_error.png"),
            "σ1 along the probe line y = 0",
            "x (mm)",
            "σ1 (MPa)",
            &[Series::line("SPH", &x, &a), Series::points("FEM", &x, &b)],
            "σ1 error (MPa)",
            &[Series::line("SPH − FEM", &x, &e), Series::line("half", &x, &rel)],
        )
        .unwrap();
        // Particles of a 2:1 block with a hole, dx = 0.02.
        let dx = 0.02;
        let mut pts = vec![];
        let mut vals = vec![];
        for j in 0..50 {
            for i in 0..100 {
                let (px, py) = ((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                let r2 = (px - 1.0).powi(2) + (py - 0.5).powi(2);
                if r2 < 0.2f64.powi(2) {
                    continue;
                }
                pts.push([px, py]);
                vals.push(30.0 * (py - 0.5) / (r2.sqrt() + 0.1) - 5.0 + 3.0 * px);
            }
        }
        let opts = MapOptions {
            x_label: "x (mm)",
            y_label: "y (mm)",
            colour_map: ColourMap::Diverging,
            marker_size: dx,
            ..Default::default()
        };
        scatter_map(&dir.join("scatter_diverging.png"), "σ1 at SPH particles", &pts, &vals, "σ1 (MPa)", &opts).unwrap();
        let opts_v = MapOptions { colour_map: ColourMap::Viridis, ..opts };
        scatter_map(&dir.join("scatter_viridis.png"), "σ1 at SPH particles", &pts, &vals, "σ1 (MPa)", &opts_v).unwrap();
        // Tall domain, automatic marker size.
        let tall: Vec<[f64; 2]> = pts.iter().map(|p| [p[1], p[0]]).collect();
        scatter_map(
            &dir.join("scatter_tall.png"),
            "tall, auto marker",
            &tall,
            &vals,
            "σ1 (MPa)",
            &MapOptions { colour_map: ColourMap::Viridis, marker_size: 0.0, ..opts },
        )
        .unwrap();
        let classes: Vec<u8> = vals
            .iter()
            .map(|v| {
                if *v > 12.0 {
                    1
                } else if *v < -15.0 {
                    2
                } else {
                    0
                }
            })
            .collect();
        category_map(&dir.join("category.png"), "failure mode", &pts, &classes, &["intact", "tensile", "shear"], &opts)
            .unwrap();
        let dxs = [0.08, 0.04, 0.02, 0.01, 0.005];
        let e1: Vec<f64> = dxs.iter().map(|d: &f64| 2.0 * d.powf(1.8)).collect();
        let e2: Vec<f64> = dxs.iter().map(|d: &f64| 0.3 * d.powf(1.1)).collect();
        loglog(
            &dir.join("loglog.png"),
            "convergence of σ1",
            "dx (mm)",
            "relative L2 error",
            &[Series::line_points("SPH", &dxs, &e1), Series::line_points("SPH (no correction)", &dxs, &e2)],
            true,
        )
        .unwrap();
        let t = [0.5, 2.0, 8.0, 30.0, 120.0, 3.0, 11.0];
        let err = [0.2, 0.08, 0.03, 0.012, 0.005, 0.1, 0.02];
        loglog(
            &dir.join("pareto.png"),
            "error against wall time",
            "wall time (s)",
            "relative L2 error",
            &[Series::points("runs", &t, &err)],
            false,
        )
        .unwrap();
        // Edge cases: no error data; values in Pa (scientific labels).
        line_with_error(
            &dir.join("edge_no_errors.png"),
            "no error data",
            "x (m)",
            "σ1 (Pa)",
            &[Series::line_points("SPH", &x, &a.iter().map(|v| v * 1e6).collect::<Vec<_>>())],
            "error (Pa)",
            &[],
        )
        .unwrap();
        let pa: Vec<f64> = vals.iter().map(|v| v * 1e6).collect();
        scatter_map(
            &dir.join("edge_pa.png"),
            "σ1 in Pa, fixed range",
            &pts,
            &pa,
            "σ1 (Pa)",
            &MapOptions { range: Some((-2e7, 2e7)), ..opts },
        )
        .unwrap();
        let n: Vec<f64> = (0..40).map(|i| (i * 25) as f64).collect();
        let pr: Vec<f64> = n.iter().map(|n| 10.0 + 5.0 * (1.0 - (-n / 300.0).exp())).collect();
        let pr2: Vec<f64> = n.iter().map(|n| 9.0 + 6.5 * (1.0 - (-n / 200.0).exp())).collect();
        xy_lines(
            &dir.join("xy_lines.png"),
            "pressure against failed particles",
            "failed particles",
            "pressure (MPa)",
            &[Series::line("dx = 0.02 mm", &n, &pr), Series::line_points("dx = 0.01 mm", &n, &pr2)],
        )
        .unwrap();
    }
}
