//! Data cleaning and axes: runs of valid points (see the [`plot`](super)
//! module for the rules), the floor of a logarithmic axis, axis ranges and
//! tick labels.

use super::series::PanelSpec;

/// Lowest value drawn on a logarithmic y axis.
pub const LOG_FLOOR: f64 = 1e-12;

/// Cleaned data of one panel: line segments and band polygons per series.
pub(super) struct CleanSeries {
    pub(super) style_index: usize,
    pub(super) segments: Vec<Vec<(f64, f64)>>,
    pub(super) bands: Vec<Vec<(f64, f64)>>,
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

pub(super) fn clean_panel(panel: &PanelSpec<'_>, names: &[&str]) -> Vec<CleanSeries> {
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
pub(super) fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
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
pub(super) fn log_label(v: f64) -> String {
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
pub(super) fn linear_label(v: f64) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::series::{Series, SeriesRef};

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
}
