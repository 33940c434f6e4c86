//! SVG charts of navigation and evaluation results, rendered on the server.
//!
//! Pure code: figures are built as [`Chart`] descriptions from plain inputs and rendered
//! to an SVG string; nothing here touches files or the network.

mod chart;
mod figures;

pub use chart::{Axis, Band, Chart, DEFAULT_SIZE, Mark, PlotError, Series, render_svg};
pub use figures::{
    DELTA_PSI_TITLE, HEADING_OVER_DEPTH_TITLE, HORIZONTAL_TRACK_TITLE, Limit, ProfilePoint,
    ReflectorDeltaPsi, RunDeltaPsi, TravelDirection, TravelProfile, VERTICAL_ACCELERATION_TITLE,
    VERTICAL_SPEED_TITLE, delta_psi_per_run, heading_over_depth, horizontal_track,
    vertical_acceleration_over_depth, vertical_speed_over_depth,
};
