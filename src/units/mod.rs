//! Units and their conversions, in one place.
//!
//! Angles are [`Angle`] values; at the boundaries (JSON, CSV, CLI) they are plain numbers
//! in fields whose names carry the unit (`bearing_gon`, `deviation_mgon`, `heading_deg`).

mod angle;
pub mod inertial;

pub use angle::{
    Angle, GON_PER_CIRCLE, RAD_PER_ARCSEC, RAD_PER_DEG, RAD_PER_GON, serde_deg, serde_gon,
    serde_mgon, serde_rad,
};
