//! Geodesy: plane grid computations of the project net, and the Earth model of the
//! navigation (GRS80, gravity, Earth and transport rates), and the one checked geodetic
//! position a campaign's head and a navigation's start share.

pub mod earth;
pub mod grid;
pub mod position;
