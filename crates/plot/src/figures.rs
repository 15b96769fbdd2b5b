//! The figures: Fig. 4 style learning curves, Fig. 2/3 style movements and
//! a single x-y panel, each described as panels of series and handed to
//! [`render`](super::render).

use std::path::{Path, PathBuf};

use super::error::PlotError;
use super::render::write_figure;
use super::series::{Axes, Figure, MovementSeries, Panel, PanelSpec, Series, SeriesRef};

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
}
