//! The data of a figure: named series with optional bands, panels of
//! learning curves, movements, and the axes of an x-y plot; and the
//! description of a figure (panels of borrowed series) that the figures
//! hand to the renderer.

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

/// One panel of [`learning_curves`](super::figures::learning_curves): a title such as `"spline, reach"` and its
/// series (one per estimator).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// The curves.
    pub series: Vec<Series>,
}

/// One movement of [`movement_plot`](super::figures::movement_plot): q, q̇, q̈ at times t.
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

/// Axis labels and scales of an [`xy_plot`](super::figures::xy_plot).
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

// The description of a figure, as the renderer draws it.

pub(super) struct SeriesRef<'a> {
    pub(super) name: &'a str,
    pub(super) x: &'a [f64],
    pub(super) y: &'a [f64],
    pub(super) band: Option<&'a Band>,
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

pub(super) struct PanelSpec<'a> {
    pub(super) title: String,
    pub(super) x_label: String,
    pub(super) y_label: String,
    pub(super) x_log: bool,
    pub(super) y_log: bool,
    pub(super) series: Vec<SeriesRef<'a>>,
}

pub(super) struct Figure<'a> {
    pub(super) title: String,
    pub(super) cols: usize,
    pub(super) size: (u32, u32),
    pub(super) panels: Vec<PanelSpec<'a>>,
}
