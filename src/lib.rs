//! Bearing transfer down a shaft by a strapdown IMU and theodolite autocollimation.
//!
//! Layers, inside out:
//! - pure domain code, with no I/O and no async, usable from the offline CLI:
//!   [`units`], [`geodesy`], [`imu`] (formats and the sample model), [`nav`] (alignment,
//!   strapdown, Kalman filter, smoother, simulator), [`survey`] (direction sets, transfer,
//!   screening, budgets, the campaign evaluation);
//! - SVG figures of results: [`plots`] (pure, used by the service's reports);
//! - [`pipeline`]: the pure join of recording → navigation → evaluation → figures, and
//!   the simulated campaign with its protocol;
//! - the service around it: [`service`] (storage, blobs, jobs, HTTP, reports, web page);
//! - [`cli`], the command line that drives both.
//!
//! Equation and table numbers in doc comments refer to the 2005 TU München dissertation
//! the method comes from; `docs/method.md` gives its terms, formulas and reference values.

pub mod bounded;
pub mod build_info;
pub mod cli;
pub mod geodesy;
pub mod imu;
pub mod nav;
pub mod pipeline;
pub mod plots;
pub mod service;
pub mod survey;
pub mod units;
