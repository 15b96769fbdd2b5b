//! Drawing a figure with plotters: line styles, the shared legend, the bundled font, the charts,
//! and writing `<stem>.svg` and `<stem>.png` atomically.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axes::{CleanSeries, axis_range, clean_panel, linear_label, log_label};
use super::error::PlotError;
use super::series::{Figure, PanelSpec};

/// The bundled font (DejaVu Sans, Bitstream Vera licence).
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// Font family name under which the bundled font is registered.
const FONT: &str = "sans-serif";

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

pub(super) fn write_figure(stem: &Path, figure: &Figure<'_>) -> Result<Vec<PathBuf>, PlotError> {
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

    #[test]
    fn styles_differ_between_neighbours() {
        for i in 0..10 {
            let (a, b) = (style_for(i), style_for(i + 1));
            assert!(a.color != b.color && a.dash != b.dash, "{i}");
        }
    }
}
