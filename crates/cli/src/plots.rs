//! Paper-style figures, each written as both SVG and PNG.
//!
//! * [`learning_curves`]: Fig. 4 of the paper: median normalised gap against
//!   rollouts, both axes logarithmic, one series per estimator, optional
//!   inter-quartile band, one panel per (representation, task).
//! * [`movement_plot`]: Figs. 2/3: position, velocity and acceleration against
//!   time for several named movements.
//! * [`xy_plot`]: a single x-y panel (e.g. T-ball distance against rollouts,
//!   median with a min/max band).
//!
//! Every function writes `<stem>.svg` and `<stem>.png` (the extension is
//! appended to the stem, so `fig4.reach` gives `fig4.reach.svg`) and returns
//! the two paths. Files are written atomically: into a hidden temporary file
//! in the same directory, then renamed.
//!
//! Series styles (colour, dash pattern) are assigned by series *name* in order
//! of first appearance, so the same estimator looks the same in every panel,
//! and one shared legend is drawn above the panels.
//!
//! # Data cleaning
//!
//! * Points with a NaN or infinite coordinate are dropped; the line is broken
//!   there.
//! * On a logarithmic **x** axis, points with x ≤ 0 are dropped (e.g. an
//!   iteration-0 record with 0 rollouts).
//! * On a logarithmic **y** axis, values ≤ 0 (a gap that reached or overshot
//!   the optimum) are clamped to a floor one decade below the smallest
//!   positive value in the figure panel, and never below [`LOG_FLOOR`].
//! * Arrays of unequal length are truncated to the shortest.
//!
//! PNG text is rendered with the bundled DejaVu Sans (`assets/DejaVuSans.ttf`,
//! Bitstream Vera licence in `assets/DejaVuSans-LICENSE.txt`) registered
//! through plotters' `ab_glyph` feature as `"sans-serif"`; SVG text names the
//! `sans-serif` family and needs no font file.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The bundled font (DejaVu Sans, Bitstream Vera licence).
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// Font family name under which the bundled font is registered.
const FONT: &str = "sans-serif";
/// Lowest value drawn on a logarithmic y axis.
pub const LOG_FLOOR: f64 = 1e-12;

/// Errors of writing a figure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The bundled font could not be registered.
    #[error("cannot load the bundled font: {reason}")]
    Font {
        /// Why it failed.
        reason: String,
    },
    /// A file could not be created or renamed.
    #[error("cannot write figure {}: {reason}", path.display())]
    Io {
        /// The figure path.
        path: PathBuf,
        /// Why it failed.
        reason: String,
    },
    /// Drawing failed.
    #[error("cannot draw figure {}: {reason}", path.display())]
    Draw {
        /// The figure path.
        path: PathBuf,
        /// Why it failed.
        reason: String,
    },
}

/// A shaded band around a [`Series`] (e.g. the inter-quartile range), given
/// at the series' x values.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Band {
    /// Lower edge.
    pub lower: Vec<f64>,
    /// Upper edge.
    pub upper: Vec<f64>,
}

/// A named curve y(x), optionally with a shaded band.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Legend name; also selects the style (same name, same style).
    pub name: String,
    /// x values.
    pub x: Vec<f64>,
    /// y values (e.g. the median).
    pub y: Vec<f64>,
    /// Optional band drawn shaded behind the line.
    pub band: Option<Band>,
}

impl Series {
    /// A series without a band.
    pub fn new(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            name: name.into(),
            x,
            y,
            band: None,
        }
    }

    /// Adds a shaded band (`lower`, `upper` at the series' x values).
    #[must_use]
    pub fn with_band(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        self.band = Some(Band { lower, upper });
        self
    }
}

/// One panel of [`learning_curves`]: a title such as `"spline, reach"` and its
/// series (one per estimator).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// The curves.
    pub series: Vec<Series>,
}

/// One movement of [`movement_plot`]: q, q̇, q̈ at times t.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MovementSeries {
    /// Legend name (e.g. `"initial"`, `"analytic optimum"`, `"best learned"`).
    pub name: String,
    /// Times, s.
    pub t: Vec<f64>,
    /// Positions q.
    pub q: Vec<f64>,
    /// Velocities q̇.
    pub qd: Vec<f64>,
    /// Accelerations q̈.
    pub qdd: Vec<f64>,
}

/// Axis labels and scales of an [`xy_plot`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Axes {
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// Logarithmic x axis.
    pub x_log: bool,
    /// Logarithmic y axis.
    pub y_log: bool,
}

/// Writes a Fig. 4 style grid of learning curves to `<stem>.svg` and
/// `<stem>.png`: median normalised gap against rollouts, both axes
/// logarithmic, one panel per entry of `panels` (two columns, e.g. (spline,
/// reach), (dmp, reach), (spline, via), (dmp, via)), one shared legend.
pub fn learning_curves(
    path_stem: &Path,
    title: &str,
    panels: &[Panel],
) -> Result<Vec<PathBuf>, PlotError> {
    let cols = if panels.len() <= 1 { 1 } else { 2 };
    let rows = panels.len().div_ceil(cols).max(1);
    let specs: Vec<PanelSpec<'_>> = panels
        .iter()
        .map(|p| PanelSpec {
            title: p.title.clone(),
            x_label: "rollouts".into(),
            y_label: "normalised gap (median)".into(),
            x_log: true,
            y_log: true,
            series: p.series.iter().map(SeriesRef::from).collect(),
        })
        .collect();
    let figure = Figure {
        title: title.to_string(),
        cols,
        size: (700 * cols as u32, 80 + 520 * rows as u32),
        panels: specs,
    };
    write_figure(path_stem, &figure)
}

/// Writes a Fig. 2/3 style movement figure to `<stem>.svg` and `<stem>.png`:
/// three panels (position, velocity, acceleration against time), one curve
/// per entry of `curves`, one shared legend.
pub fn movement_plot(
    path_stem: &Path,
    title: &str,
    curves: &[MovementSeries],
) -> Result<Vec<PathBuf>, PlotError> {
    let panel = |label: &str, pick: fn(&MovementSeries) -> &Vec<f64>| PanelSpec {
        title: String::new(),
        x_label: "time t [s]".into(),
        y_label: label.to_string(),
        x_log: false,
        y_log: false,
        series: curves
            .iter()
            .map(|c| SeriesRef {
                name: &c.name,
                x: &c.t,
                y: pick(c),
                band: None,
            })
            .collect(),
    };
    let figure = Figure {
        title: title.to_string(),
        cols: 3,
        size: (1650, 560),
        panels: vec![
            panel("position q", |c| &c.q),
            panel("velocity dq/dt", |c| &c.qd),
            panel("acceleration d²q/dt²", |c| &c.qdd),
        ],
    };
    write_figure(path_stem, &figure)
}

/// Writes a single x-y panel to `<stem>.svg` and `<stem>.png` (e.g. T-ball
/// distance against rollouts: a median series with a min/max band).
pub fn xy_plot(
    path_stem: &Path,
    title: &str,
    axes: &Axes,
    series: &[Series],
) -> Result<Vec<PathBuf>, PlotError> {
    let figure = Figure {
        title: title.to_string(),
        cols: 1,
        size: (900, 640),
        panels: vec![PanelSpec {
            title: String::new(),
            x_label: axes.x_label.clone(),
            y_label: axes.y_label.clone(),
            x_log: axes.x_log,
            y_log: axes.y_log,
            series: series.iter().map(SeriesRef::from).collect(),
        }],
    };
    write_figure(path_stem, &figure)
}

// ---------------------------------------------------------------------------
// Figure description and rendering

struct SeriesRef<'a> {
    name: &'a str,
    x: &'a [f64],
    y: &'a [f64],
    band: Option<&'a Band>,
}

impl<'a> From<&'a Series> for SeriesRef<'a> {
    fn from(s: &'a Series) -> Self {
        SeriesRef {
            name: &s.name,
            x: &s.x,
            y: &s.y,
            band: s.band.as_ref(),
        }
    }
}

struct PanelSpec<'a> {
    title: String,
    x_label: String,
    y_label: String,
    x_log: bool,
    y_log: bool,
    series: Vec<SeriesRef<'a>>,
}

struct Figure<'a> {
    title: String,
    cols: usize,
    size: (u32, u32),
    panels: Vec<PanelSpec<'a>>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Dash {
    Solid,
    Dashed,
    Dotted,
}

#[derive(Clone, Copy, Debug)]
struct LineStyle {
    color: RGBColor,
    dash: Dash,
}

/// Okabe–Ito colour-blind-safe palette (black last).
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];
const DASHES: [Dash; 3] = [Dash::Solid, Dash::Dashed, Dash::Dotted];

/// Style of the i-th distinct series name: colours cycle fastest; the dash
/// pattern changes with every other entry so neighbours differ in both.
fn style_for(i: usize) -> LineStyle {
    LineStyle {
        color: PALETTE[i % PALETTE.len()],
        dash: DASHES[(i + i / PALETTE.len()) % DASHES.len()],
    }
}

/// Distinct series names in order of first appearance.
fn legend_names<'a>(figure: &'a Figure<'a>) -> Vec<&'a str> {
    let mut names: Vec<&str> = Vec::new();
    for p in &figure.panels {
        for s in &p.series {
            if !names.contains(&s.name) {
                names.push(s.name);
            }
        }
    }
    names
}

fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "DejaVuSans.ttf is not a valid font".to_string())
        })
        .clone()
        .map_err(|reason| PlotError::Font { reason })
}

/// `<stem>.<ext>`.
fn with_suffix(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_os_string();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

fn temp_in(path: &Path, suffix: &str) -> Result<tempfile::TempPath, PlotError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    builder
        .tempfile_in(&dir)
        .map(|f| f.into_temp_path())
        .map_err(|e| PlotError::Io {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
}

fn persist(temp: tempfile::TempPath, path: &Path) -> Result<(), PlotError> {
    temp.persist(path).map_err(|e| PlotError::Io {
        path: path.to_path_buf(),
        reason: e.error.to_string(),
    })
}

fn write_figure(stem: &Path, figure: &Figure<'_>) -> Result<Vec<PathBuf>, PlotError> {
    ensure_font()?;
    let svg_path = with_suffix(stem, "svg");
    let png_path = with_suffix(stem, "png");
    let draw_err = |path: &Path, reason: String| PlotError::Draw {
        path: path.to_path_buf(),
        reason,
    };

    // SVG: render to memory, then write atomically.
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, figure.size).into_drawing_area();
        render(&root, figure).map_err(|r| draw_err(&svg_path, r))?;
        root.present()
            .map_err(|e| draw_err(&svg_path, e.to_string()))?;
    }
    let temp = temp_in(&svg_path, ".svg")?;
    std::fs::write(&temp, svg.as_bytes()).map_err(|e| PlotError::Io {
        path: svg_path.clone(),
        reason: e.to_string(),
    })?;
    persist(temp, &svg_path)?;

    // PNG: the encoder picks the format from the extension, so the temporary
    // file ends in `.png`.
    let temp = temp_in(&png_path, ".png")?;
    {
        let root = BitMapBackend::new(&temp, figure.size).into_drawing_area();
        render(&root, figure).map_err(|r| draw_err(&png_path, r))?;
        root.present()
            .map_err(|e| draw_err(&png_path, e.to_string()))?;
    }
    persist(temp, &png_path)?;
    Ok(vec![svg_path, png_path])
}

fn font(size: f64) -> TextStyle<'static> {
    (FONT, size).into_font().color(&BLACK)
}

fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Figure<'_>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (width, _) = root.dim_in_pixel();

    // Title.
    let mut top = 8;
    if !figure.title.is_empty() {
        let style = font(26.0);
        let (tw, th) = root.estimate_text_size(&figure.title, &style).map_err(e)?;
        let x = (width as i32 - tw as i32) / 2;
        root.draw(&Text::new(figure.title.clone(), (x, top), style))
            .map_err(e)?;
        top += th as i32 + 10;
    }

    // Shared legend: entries centred in rows.
    let names = legend_names(figure);
    let style = font(18.0);
    let sample = 40;
    let gap = 28;
    let mut entries: Vec<(usize, u32)> = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let (tw, _) = root.estimate_text_size(name, &style).map_err(e)?;
        entries.push((i, sample + 8 + tw));
    }
    let mut rows: Vec<Vec<(usize, u32)>> = vec![Vec::new()];
    let mut row_width = 0;
    for entry in entries {
        let w = entry.1 + gap;
        if row_width + w > width.saturating_sub(40) && !rows.last().is_some_and(Vec::is_empty) {
            rows.push(Vec::new());
            row_width = 0;
        }
        row_width += w;
        if let Some(row) = rows.last_mut() {
            row.push(entry);
        }
    }
    let row_height = 26;
    for row in rows.iter().filter(|r| !r.is_empty()) {
        let total: u32 = row.iter().map(|(_, w)| w + gap).sum::<u32>() - gap;
        let mut x = (width as i32 - total as i32) / 2;
        let y = top + row_height / 2;
        for &(i, w) in row {
            let ls = style_for(i);
            draw_line(root, &[(x, y), (x + sample as i32, y)], ls, 3).map_err(e)?;
            let anchored = style.pos(Pos::new(HPos::Left, VPos::Center));
            root.draw(&Text::new(
                names[i].to_string(),
                (x + sample as i32 + 8, y),
                anchored,
            ))
            .map_err(e)?;
            x += (w + gap) as i32;
        }
        top += row_height;
    }
    top += 6;

    // Panels.
    let (_, body) = root.split_vertically(top);
    let cols = figure.cols.max(1);
    let rows = figure.panels.len().div_ceil(cols).max(1);
    let areas = body.split_evenly((rows, cols));
    for (panel, area) in figure.panels.iter().zip(areas.iter()) {
        draw_panel(area, panel, &names)?;
    }
    Ok(())
}

/// Draws a polyline in backend pixel coordinates with the given style.
fn draw_line<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    points: &[(i32, i32)],
    ls: LineStyle,
    width: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let shape = ls.color.stroke_width(width);
    match ls.dash {
        Dash::Solid => area.draw(&PathElement::new(points.to_vec(), shape)),
        Dash::Dashed => {
            for el in DashedLineSeries::new(points.to_vec(), 10, 6, shape) {
                area.draw(&el)?;
            }
            Ok(())
        }
        Dash::Dotted => {
            for el in DashedLineSeries::new(points.to_vec(), 3, 5, shape) {
                area.draw(&el)?;
            }
            Ok(())
        }
    }
}

/// Cleaned data of one panel: line segments and band polygons per series.
struct CleanSeries {
    style_index: usize,
    segments: Vec<Vec<(f64, f64)>>,
    bands: Vec<Vec<(f64, f64)>>,
}

/// Splits `(x, y)` into runs of valid points (see the module docs).
fn valid_runs(
    x: &[f64],
    ys: &[&[f64]],
    x_log: bool,
    y_log: bool,
    floor: f64,
) -> Vec<Vec<(f64, Vec<f64>)>> {
    let n = ys.iter().map(|y| y.len()).fold(x.len(), usize::min);
    let mut runs = Vec::new();
    let mut run: Vec<(f64, Vec<f64>)> = Vec::new();
    for k in 0..n {
        let xk = x[k];
        let values: Vec<f64> = ys.iter().map(|y| y[k]).collect();
        let ok = xk.is_finite() && (!x_log || xk > 0.0) && values.iter().all(|v| v.is_finite());
        if ok {
            let values = values
                .into_iter()
                .map(|v| if y_log && v <= 0.0 { floor } else { v })
                .collect();
            run.push((xk, values));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

fn clean_panel(panel: &PanelSpec<'_>, names: &[&str]) -> Vec<CleanSeries> {
    // Log-y floor: one decade below the smallest positive value.
    let mut min_pos = f64::INFINITY;
    for s in &panel.series {
        let band = s.band.map(|b| [b.lower.as_slice(), b.upper.as_slice()]);
        for v in
            s.y.iter()
                .chain(band.iter().flatten().flat_map(|v| v.iter()))
        {
            if v.is_finite() && *v > 0.0 {
                min_pos = min_pos.min(*v);
            }
        }
    }
    let floor = if min_pos.is_finite() {
        (min_pos / 10.0).max(LOG_FLOOR)
    } else {
        LOG_FLOOR
    };
    panel
        .series
        .iter()
        .map(|s| {
            let style_index = names.iter().position(|n| *n == s.name).unwrap_or(0);
            let segments = valid_runs(s.x, &[s.y], panel.x_log, panel.y_log, floor)
                .into_iter()
                .map(|run| run.into_iter().map(|(x, v)| (x, v[0])).collect())
                .collect();
            let bands = match s.band {
                Some(b) => valid_runs(s.x, &[&b.lower, &b.upper], panel.x_log, panel.y_log, floor)
                    .into_iter()
                    .map(|run| {
                        let upper = run.iter().map(|(x, v)| (*x, v[1]));
                        let lower = run.iter().rev().map(|(x, v)| (*x, v[0]));
                        upper.chain(lower).collect()
                    })
                    .collect(),
                None => Vec::new(),
            };
            CleanSeries {
                style_index,
                segments,
                bands,
            }
        })
        .collect()
}

/// Axis range of `values`: decade-aligned on a log axis, 5 % padding on a
/// linear one; a fallback range when there are no values.
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        // Pad by 4 % of the span in decades (at least 0.05 decades), then make
        // sure at least one power of ten, which carries a label, is inside.
        let (la, lb) = (lo.log10(), hi.log10());
        let pad = (0.04 * (lb - la)).max(0.05);
        let (mut a, mut b) = (la - pad, lb + pad);
        if a.ceil() > b.floor() {
            if a - a.floor() < b.ceil() - b {
                a = a.floor();
            } else {
                b = b.ceil();
            }
        }
        (10f64.powf(a), 10f64.powf(b))
    } else {
        let span = hi - lo;
        if span <= f64::EPSILON * hi.abs().max(lo.abs()).max(1e-300) {
            let pad = if hi == 0.0 { 1.0 } else { 0.1 * hi.abs() };
            (lo - pad, hi + pad)
        } else {
            (lo - 0.05 * span, hi + 0.05 * span)
        }
    }
}

const SUPERSCRIPTS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];

/// `10ᵏ` for a power of ten, else empty (log axes label decades only).
fn log_label(v: f64) -> String {
    if v <= 0.0 || !v.is_finite() {
        return String::new();
    }
    let e = v.log10();
    let k = e.round();
    if (e - k).abs() > 1e-6 {
        return String::new();
    }
    let mut s = String::from("10");
    if k < 0.0 {
        s.push('⁻');
    }
    for c in format!("{}", k.abs() as i64).chars() {
        if let Some(d) = c.to_digit(10) {
            s.push(SUPERSCRIPTS[d as usize]);
        }
    }
    s
}

/// A short linear-axis label: up to four significant digits.
fn linear_label(v: f64) -> String {
    if v == 0.0 || v.abs() < 1e-12 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &PanelSpec<'_>,
    names: &[&str],
) -> Result<(), String> {
    let clean = clean_panel(panel, names);
    let xs = clean.iter().flat_map(|c| {
        c.segments
            .iter()
            .chain(c.bands.iter())
            .flat_map(|s| s.iter().map(|p| p.0))
    });
    let ys = clean.iter().flat_map(|c| {
        c.segments
            .iter()
            .chain(c.bands.iter())
            .flat_map(|s| s.iter().map(|p| p.1))
    });
    let (x0, x1) = axis_range(xs, panel.x_log);
    let (y0, y1) = axis_range(ys, panel.y_log);
    match (panel.x_log, panel.y_log) {
        (true, true) => draw_chart(
            area,
            panel,
            &clean,
            (x0..x1).log_scale(),
            (y0..y1).log_scale(),
        ),
        (true, false) => draw_chart(area, panel, &clean, (x0..x1).log_scale(), y0..y1),
        (false, true) => draw_chart(area, panel, &clean, x0..x1, (y0..y1).log_scale()),
        (false, false) => draw_chart(area, panel, &clean, x0..x1, y0..y1),
    }
}

fn draw_chart<DB, XR, YR>(
    area: &DrawingArea<DB, Shift>,
    panel: &PanelSpec<'_>,
    clean: &[CleanSeries],
    x_range: XR,
    y_range: YR,
) -> Result<(), String>
where
    DB: DrawingBackend,
    XR: AsRangedCoord<Value = f64>,
    YR: AsRangedCoord<Value = f64>,
    XR::CoordDescType: ValueFormatter<f64>,
    YR::CoordDescType: ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut builder = ChartBuilder::on(area);
    builder
        .margin_top(8)
        .margin_bottom(8)
        .margin_left(10)
        .margin_right(24)
        .x_label_area_size(56)
        .y_label_area_size(84);
    if !panel.title.is_empty() {
        builder.caption(&panel.title, font(21.0));
    }
    let mut chart = builder.build_cartesian_2d(x_range, y_range).map_err(e)?;
    let (x_log, y_log) = (panel.x_log, panel.y_log);
    let x_fmt = move |v: &f64| {
        if x_log {
            log_label(*v)
        } else {
            linear_label(*v)
        }
    };
    let y_fmt = move |v: &f64| {
        if y_log {
            log_label(*v)
        } else {
            linear_label(*v)
        }
    };
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .axis_desc_style(font(18.0))
        .label_style(font(16.0))
        .x_labels(8)
        .y_labels(8)
        .x_max_light_lines(if x_log { 10 } else { 1 })
        .y_max_light_lines(if y_log { 10 } else { 1 })
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
        .light_line_style(RGBColor(238, 238, 238).stroke_width(1))
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(e)?;

    // Bands first, so every line is drawn above every band.
    for c in clean {
        let color = style_for(c.style_index).color;
        for poly in &c.bands {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    poly.clone(),
                    color.mix(0.18).filled(),
                )))
                .map_err(e)?;
        }
    }
    for c in clean {
        let ls = style_for(c.style_index);
        let shape = ls.color.stroke_width(3);
        for seg in &c.segments {
            if seg.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(seg[0], 3, ls.color.filled())))
                    .map_err(e)?;
                continue;
            }
            match ls.dash {
                Dash::Solid => chart
                    .draw_series(LineSeries::new(seg.iter().copied(), shape))
                    .map(|_| ()),
                Dash::Dashed => chart
                    .draw_series(DashedLineSeries::new(seg.iter().copied(), 12, 7, shape))
                    .map(|_| ()),
                Dash::Dotted => chart
                    .draw_series(DashedLineSeries::new(seg.iter().copied(), 3, 6, shape))
                    .map(|_| ()),
            }
            .map_err(e)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where the figure tests write: a fresh temporary directory, or the
    /// directory named by `MOTORSKILL_KEEP_PLOTS` (to look at the figures).
    fn figure_dir() -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let dir = match std::env::var_os("MOTORSKILL_KEEP_PLOTS") {
            Some(d) => PathBuf::from(d),
            None => tmp.path().to_path_buf(),
        };
        std::fs::create_dir_all(&dir).unwrap();
        (tmp, dir)
    }

    fn fig4_panels() -> Vec<Panel> {
        let estimators = ["fd", "reinforce", "gpomdp", "enac", "enac-tv"];
        let titles = [
            "spline, reach",
            "dmp, reach",
            "spline, via point",
            "dmp, via point",
        ];
        titles
            .iter()
            .enumerate()
            .map(|(p, title)| Panel {
                title: title.to_string(),
                series: estimators
                    .iter()
                    .enumerate()
                    .map(|(i, name)| {
                        let x: Vec<f64> = (0..60).map(|k| 10.0 * 1.12f64.powi(k)).collect();
                        let rate = 0.15 + 0.25 * i as f64 + 0.05 * p as f64;
                        let y: Vec<f64> = x
                            .iter()
                            .map(|x| (-(rate * (x / 10.0).ln())).exp())
                            .collect();
                        let lower = y.iter().map(|v| v * 0.6).collect();
                        let upper = y.iter().map(|v| (v * 1.5).min(1.2)).collect();
                        Series::new(*name, x, y).with_band(lower, upper)
                    })
                    .collect(),
            })
            .collect()
    }

    #[test]
    fn learning_curves_write_svg_and_png() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("fig4");
        let paths = learning_curves(&stem, "Learning curves (Fig. 4)", &fig4_panels()).unwrap();
        assert_eq!(
            paths,
            vec![dir.path().join("fig4.svg"), dir.path().join("fig4.png")]
        );
        let svg = std::fs::read_to_string(&paths[0]).unwrap();
        assert!(svg.starts_with("<svg"));
        for text in ["enac-tv", "gpomdp", "dmp, via point", "rollouts", "10⁻¹"] {
            assert!(svg.contains(text), "SVG lacks {text}");
        }
        let png = std::fs::read(&paths[1]).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // No temporary files left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
        let (_tmp, keep) = figure_dir();
        learning_curves(&keep.join("fig4"), "Learning curves", &fig4_panels()).unwrap();
    }

    #[test]
    fn movement_and_xy_plots_are_written() {
        let (_tmp, dir) = figure_dir();
        let t: Vec<f64> = (0..=200).map(|k| k as f64 * 0.01).collect();
        let curve = |name: &str, a: f64| MovementSeries {
            name: name.into(),
            q: t.iter().map(|t| (a * t).min(1.0)).collect(),
            qd: t
                .iter()
                .map(|t| if a * t < 1.0 { a } else { 0.0 })
                .collect(),
            qdd: t.iter().map(|t| -a * a * (a * t).sin()).collect(),
            t: t.clone(),
        };
        let curves = [
            curve("initial", 1.0),
            curve("analytic optimum", 1.5),
            curve("best learned", 1.4),
            curve("finite differences", 1.2),
        ];
        let paths = movement_plot(&dir.join("fig2.reach"), "Reach", &curves).unwrap();
        assert!(paths[0].ends_with("fig2.reach.svg"));
        assert!(paths[1].ends_with("fig2.reach.png"));
        let svg = std::fs::read_to_string(&paths[0]).unwrap();
        assert!(svg.contains("acceleration"));

        let x: Vec<f64> = (1..=30).map(|k| 10.0 * k as f64).collect();
        let med: Vec<f64> = x.iter().map(|x| 5.0 * (1.0 - (-x / 100.0).exp())).collect();
        let lo = med.iter().map(|m| m - 0.5).collect();
        let hi = med.iter().map(|m| m + 0.4).collect();
        let axes = Axes {
            x_label: "rollouts".into(),
            y_label: "distance [m]".into(),
            x_log: false,
            y_log: false,
        };
        let series = [Series::new("median", x, med).with_band(lo, hi)];
        let paths = xy_plot(&dir.join("tball"), "T-ball", &axes, &series).unwrap();
        assert!(paths.iter().all(|p| p.exists()));
    }

    #[test]
    fn bad_values_are_cleaned() {
        let x = [0.0, 1.0, 2.0, f64::NAN, 4.0, 5.0];
        let y = [1.0, -1.0, 0.5, 0.5, f64::INFINITY, 0.25];
        let runs = valid_runs(&x, &[&y], true, true, 1e-3);
        // x = 0 dropped (log x), NaN x and infinite y break the line.
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[0], vec![(1.0, vec![1e-3]), (2.0, vec![0.5])]);
        assert_eq!(runs[1], vec![(5.0, vec![0.25])]);
        // Linear axes keep non-positive values.
        let runs = valid_runs(&x[..3], &[&y[..3]], false, false, 1e-3);
        assert_eq!(
            runs,
            vec![vec![(0.0, vec![1.0]), (1.0, vec![-1.0]), (2.0, vec![0.5])]]
        );
    }

    #[test]
    fn log_floor_is_a_decade_below_the_smallest_positive_value() {
        let series = [Series::new("a", vec![1.0, 2.0, 3.0], vec![1.0, 1e-4, 0.0])];
        let panel = PanelSpec {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            x_log: true,
            y_log: true,
            series: series.iter().map(SeriesRef::from).collect(),
        };
        let clean = clean_panel(&panel, &["a"]);
        assert_eq!(clean[0].segments[0][2], (3.0, 1e-5));
    }

    #[test]
    fn plots_of_empty_or_all_invalid_data_still_render() {
        let dir = tempfile::tempdir().unwrap();
        let panels = [Panel {
            title: "empty".into(),
            series: vec![Series::new("nan", vec![f64::NAN], vec![1.0])],
        }];
        let paths = learning_curves(&dir.path().join("empty"), "", &panels).unwrap();
        assert!(paths.iter().all(|p| p.exists()));
        let paths = learning_curves(&dir.path().join("none"), "none", &[]).unwrap();
        assert!(paths.iter().all(|p| p.exists()));
    }

    #[test]
    fn unwritable_directory_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("missing/fig");
        let err = xy_plot(&stem, "t", &Axes::default(), &[]).unwrap_err();
        assert!(matches!(err, PlotError::Io { .. }), "{err}");
    }

    #[test]
    fn axis_ranges_and_labels() {
        let (a, b) = axis_range([1e-3, 1.0].into_iter(), true);
        assert!(a < 1e-3 && a > 5e-4 && b > 1.0 && b < 2.0, "{a} {b}");
        let (a, b) = axis_range([1.0, 1.0].into_iter(), true);
        assert!(a < 1.0 && b > 1.0);
        // A range inside one decade is stretched to the nearest power of ten.
        let (a, b) = axis_range([2.0, 3.0].into_iter(), true);
        assert!((a - 1.0).abs() < 1e-12 && b > 3.0 && b < 4.0, "{a} {b}");
        assert_eq!(axis_range(std::iter::empty(), false), (0.0, 1.0));
        let (a, b) = axis_range([0.0, 10.0].into_iter(), false);
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
        assert_eq!(log_label(1e-3), "10⁻³");
        assert_eq!(log_label(100.0), "10²");
        assert_eq!(log_label(1.0), "10⁰");
        assert_eq!(log_label(20.0), "");
        assert_eq!(linear_label(0.25), "0.25");
        assert_eq!(linear_label(1.5), "1.5");
        assert_eq!(linear_label(-40.0), "-40");
        assert_eq!(linear_label(0.0), "0");
        assert_eq!(linear_label(250000.0), "2.5e5");
    }

    #[test]
    fn styles_differ_between_neighbours() {
        for i in 0..10 {
            let (a, b) = (style_for(i), style_for(i + 1));
            assert!(a.color != b.color && a.dash != b.dash, "{i}");
        }
    }
}
