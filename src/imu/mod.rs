//! IMU recordings: the sample model, decoders and writers of the recording formats,
//! validation and summary, and stationary-period detection.
//!
//! Pure code: no I/O beyond `std::io::Read`/`Write` passed in, no async.
//!
//! # Sample model
//!
//! Every decoder yields [`ImuSample`]s: time `time_s` in the file's own time base
//! ([`TimeBase`]: GPS or UTC seconds of week, since power-up, or file-relative), angle
//! increments (rad) and velocity increments (m/s) in the body frame x forward, y right,
//! z down (FRD), optional temperature. Rates are converted to increments with the nominal
//! sample interval. Each format documents its axes; [`ImuMetadata::axis_mapping`] says how
//! they map onto FRD.
//!
//! # Decoding
//!
//! ```no_run
//! use bearing_transfer::imu::{DecodeOptions, ImuDecoder, ImuFormat};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let file = std::fs::File::open("run.imr")?;
//! // Recognise the format from the first bytes; `format: Some(..)` overrides.
//! let mut decoder = ImuDecoder::open(file, &DecodeOptions::default())?;
//! let meta = decoder.metadata(); // format, nominal rate, scale factors, time base, axes
//! assert_eq!(meta.format, ImuFormat::Imr);
//! for sample in &mut decoder {
//!     let sample = sample?; // DecodeError: byte offset, record index, what was expected
//!     let _ = sample.delta_theta_rad;
//! }
//! # Ok(()) }
//! ```
//!
//! [`ImuDecoder::next_record`] gives the same stream with each sample's index, byte offset
//! and saturation flags. A decoder stops at the first error. Memory is one 256 KiB read
//! buffer; records are parsed in place.
//!
//! # Validation and summary
//!
//! [`summarize`] runs the decoder to the end and returns an [`ImuSummary`] (serde,
//! `utoipa::ToSchema`): sample count, duration, measured rate, every gap, duplicate and
//! backward step with its time and record index, non-finite values, saturation, per-axis
//! statistics, the mean angular rate and specific force, and the stationary periods. It
//! reports [`Progress`] through a callback (bytes read, samples) that the CLI maps to a
//! progress bar and the service to job progress. On failure it returns the
//! [`DecodeError`] (also serde + `ToSchema`), so a service can store either.
//!
//! # Stationary periods
//!
//! [`stationary::StationaryDetector`] finds the stationary periods in one streaming pass
//! (the summary's, and, configured for a shaft, the navigation's stop detection), with
//! edges refined to the sample, gaps bridged inside a period and listed
//! ([`stationary::StationaryReport`]), and samples put back in time order by
//! [`time_order::TimeOrder`] (duplicated samples dropped, swapped ones re-sorted, both counted).
//!
//! # Writing
//!
//! [`create_writer`] makes a [`SampleWriter`] for an [`OutputFormat`] (IMR, KINGSPAD
//! binary and ASCII, CSV, KF-GINS) with an optional [`TimeWindow`]; [`convert`] copies a
//! decoder into a writer. For IMR specifically, [`imr::ImrWriter`] with an
//! [`imr::ImrHeader`] (e.g. `ImrHeader::new(rate_hz)`) writes simulated samples directly:
//!
//! ```
//! use bearing_transfer::imu::imr::{ImrHeader, ImrWriter};
//! use bearing_transfer::imu::ImuSample;
//! use nalgebra::Vector3;
//! let mut out = Vec::new();
//! let mut writer = ImrWriter::new(&mut out, &ImrHeader::new(200.0))?;
//! writer.write_sample(&ImuSample {
//!     time_s: 345_600.005,
//!     delta_theta_rad: Vector3::new(1e-7, 0.0, 3e-7),
//!     delta_velocity_mps: Vector3::new(0.0, 0.0, -0.049),
//!     temperature_c: None,
//! })?;
//! writer.finish()?;
//! assert_eq!(out.len(), 512 + 32);
//! # Ok::<(), bearing_transfer::imu::WriteError>(())
//! ```
//!
//! An IMR decoded and written again with the decoder's metadata reproduces the file bit
//! for bit.

pub mod axes;
mod convert;
pub mod csv_text;
mod decoder;
mod error;
mod format;
pub mod imr;
pub mod ixcom;
pub mod kfgins;
pub mod kingspad;
mod metadata;
pub mod psins;
mod sample;
mod source;
pub mod stationary;
mod summary;
mod text;
pub mod time_order;
mod writer;
pub mod xio;

pub use axes::{AxisMapping, SignedAxis};
pub use convert::{ConvertError, ConvertReport, convert};
pub use decoder::{
    DETECT_BYTES, DecodeOptions, DecodedRecord, ImuDecoder, RecordStatus, SkippedRecords,
};
pub use error::{DecodeError, DecodeErrorKind};
pub use format::ImuFormat;
pub use metadata::{FormatDetails, ImuMetadata, RateSource, Recorded, ScaleFactors, TimeBase};
pub use sample::ImuSample;
pub use summary::{
    AxisStatistics, ImuSummary, NonFiniteCounts, Progress, SaturationCounts, Statistics,
    SummaryBuilder, SummaryOptions, TimeCheck, TimeEvent, TimeEventKind, summarize,
};
pub use writer::{
    OutputFormat, SampleWriter, TimeWindow, WriteError, WriterOptions, create_writer,
};
