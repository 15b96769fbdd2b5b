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
//!
//! # Layout
//!
//! * [`series`]: the data of a figure ([`Series`], [`Panel`],
//!   [`MovementSeries`], [`Axes`]) and its description for the renderer;
//! * [`figures`]: the three kinds of figure above;
//! * [`axes`]: data cleaning, axis ranges and tick labels;
//! * [`error`]: the errors of a figure, [`PlotError`];
//! * [`render`]: drawing a figure with plotters and writing its files;
//! * [`from_log`]: the figures of an MCAP run log (`motorskill plot`).

#![warn(missing_docs)]

pub mod axes;
pub mod error;
pub mod figures;
pub mod from_log;
pub mod render;
pub mod series;

pub use axes::LOG_FLOOR;
pub use error::PlotError;
pub use figures::{learning_curves, movement_plot, xy_plot};
pub use from_log::{figures_from_log, plot_log};
pub use series::{Axes, Band, MovementSeries, Panel, Series};
