//! SVG charts of navigation and evaluation results, rendered on the server.
//!
//! Pure code: figures are built as [`Chart`] descriptions from plain inputs and rendered
//! to an SVG string; nothing here touches files or the network.

mod chart;
mod figures;

pub use chart::{Axis, Band, Chart, DEFAULT_SIZE, Mark, PlotError, Series, render_svg};
pub use figures::{
    Limit, ProfilePoint, ReflectorDeltaPsi, RunDeltaPsi, TravelDirection, TravelProfile,
    delta_psi_per_run, heading_over_depth, horizontal_track, vertical_acceleration_over_depth,
    vertical_speed_over_depth,
};
