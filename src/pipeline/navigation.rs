//! Navigating a stored recording: the parameters (from the campaign and the protocol),
//! their cache key, and the two streaming passes (find the stops, then navigate) with
//! progress and cancellation.
//!
//! Pure: the recording is read through a `Read` that the caller opens (twice: the file is
//! streamed, never held in memory), and progress goes to an [`Observer`]. The CLI maps it
//! to a progress bar, the service to job progress and cancellation.

use super::spill::SpillStack;
use crate::geodesy::earth::Geodetic;
use crate::geodesy::position::{Coordinate, GeodeticPosition};
use crate::imu::{DecodeError, DecodeOptions, ImuDecoder, ImuSample};
use crate::nav::navigator::{
    NavigationConfig, NavigationEpoch, NavigationError, NavigationSolution, navigate_with,
};
use crate::nav::segmentation::{SegmentationConfig, Segmenter, Stop, confirm_stops};
use crate::nav::workspace::{SeriesSink, Workspace};
use crate::survey::Protocol;
use crate::units::Angle;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Read;
use utoipa::ToSchema;

/// Where the IMU was during the alignment: the campaign's approximate head position.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StartPosition {
    /// Latitude, degrees (ellipsoidal, GRS80), north positive.
    pub lat_deg: f64,
    /// Longitude, degrees, east positive.
    pub lon_deg: f64,
    /// Ellipsoidal height, metres.
    pub height_m: f64,
}

impl StartPosition {
    /// As a geodetic position.
    pub fn geodetic(&self) -> Geodetic {
        Geodetic {
            lat_rad: Angle::from_deg(self.lat_deg).rad(),
            lon_rad: Angle::from_deg(self.lon_deg).rad(),
            height_m: self.height_m,
        }
    }

    /// Checked by the one set of bounds of [`GeodeticPosition`].
    fn validate(&self) -> Result<(), NavigationRunError> {
        GeodeticPosition::from_deg(self.lat_deg, self.lon_deg, self.height_m)
            .map(|_| ())
            .map_err(|e| {
                let field = match e.coordinate {
                    Coordinate::Latitude => "lat_deg",
                    Coordinate::Longitude => "lon_deg",
                    Coordinate::Height => "height_m",
                };
                NavigationRunError::Parameters(format!("start.{field} = {e}"))
            })
    }
}

/// Where the stops come from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum StopSource {
    /// Detected from the data ([`crate::nav::segmentation`]).
    #[default]
    Detect,
    /// Given: e.g. derived from the protocol's travel windows by [`stops_from_protocol`].
    Given {
        /// The stops.
        stops: Vec<Stop>,
    },
}

/// Everything a navigation result depends on besides the recording and the software.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NavigationParams {
    /// Position of the IMU during the alignment.
    pub start: StartPosition,
    /// How the recording is decoded (format override, rate).
    #[serde(default)]
    pub decode: DecodeOptions,
    /// The navigation's settings.
    #[serde(default)]
    pub navigation: NavigationConfig,
    /// The stop detection's settings (stops are detected also when given, to confirm them).
    #[serde(default)]
    pub segmentation: SegmentationConfig,
    /// Where the stops come from.
    #[serde(default)]
    pub stops: StopSource,
}

impl NavigationParams {
    /// Parameters for a campaign: the start position is its head position, the stop
    /// detection uses its latitude for the gravity gradient, and the 1 Hz series is kept
    /// for the figures.
    pub fn for_campaign(start: StartPosition) -> Self {
        NavigationParams {
            start,
            decode: DecodeOptions::default(),
            navigation: NavigationConfig {
                keep_series: true,
                ..NavigationConfig::default()
            },
            segmentation: SegmentationConfig {
                latitude_deg: start.lat_deg,
                ..SegmentationConfig::default()
            },
            stops: StopSource::Detect,
        }
    }

    /// The cache key of a navigation of the file with sha-256 `file_sha256` (hex) by
    /// software `software_version`: sha-256 (hex) over a tag, the file hash, these
    /// parameters as JSON (serde's field order is the declaration order, so equal
    /// parameters give equal text) and the version. A re-evaluation after a net revision
    /// has the same key and reuses the result.
    pub fn cache_key(&self, file_sha256: &str, software_version: &str) -> String {
        let params = serde_json::to_string(self).unwrap_or_default();
        let mut h = Sha256::new();
        for part in [
            "bearing-transfer navigation cache key v1",
            file_sha256,
            &params,
            software_version,
        ] {
            h.update(part.as_bytes());
            h.update([0u8]);
        }
        hex::encode(h.finalize())
    }
}

/// The stops implied by the protocol's travel windows: the record's start to the first
/// departure, each arrival to the next departure, the last arrival to the record's end,
/// each shrunk by `margin_s` on the travel side (protocol times are rounded; the
/// navigation's own margins come on top). All are clamped stops (head and foot). `None`
/// when a run lacks a window.
pub fn stops_from_protocol(
    protocol: &Protocol,
    record_start_s: f64,
    record_end_s: f64,
    margin_s: f64,
) -> Option<Vec<Stop>> {
    let mut runs: Vec<_> = protocol.runs.iter().collect();
    runs.sort_by_key(|r| r.number);
    let mut windows = Vec::new();
    for r in runs {
        for t in [&r.descent, &r.ascent] {
            windows.push((t.depart_s?, t.arrive_s?));
        }
    }
    windows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut stops = Vec::with_capacity(windows.len() + 1);
    let mut start = record_start_s;
    for (depart, arrive) in windows {
        let end = depart - margin_s;
        if end > start {
            stops.push(Stop {
                start_s: start,
                end_s: end,
                clamped: true,
            });
        }
        start = arrive + margin_s;
    }
    if record_end_s > start {
        stops.push(Stop {
            start_s: start,
            end_s: record_end_s,
            clamped: true,
        });
    }
    Some(stops)
}

/// Seconds by which the stops derived from the protocol's travel windows stay clear of
/// the travels: protocol times are written to the second, and the cage may creep off a
/// little before the recorded departure (the navigation's own stop margins come on top).
pub const PROTOCOL_STOP_MARGIN_S: f64 = 2.0;

/// The stops a navigation takes from a protocol (the service's navigate job and
/// `bearing-transfer navigate --protocol` alike): its travel windows
/// ([`stops_from_protocol`], [`PROTOCOL_STOP_MARGIN_S`]) when every run has both windows
/// and they all lie within the recording (`first_s` to `last_s`, its first and last sample
/// times); `None` otherwise (windows missing, or times on another time base, which the
/// evaluation then reports when it matches travels to runs), and the stops are detected.
pub fn protocol_stops(protocol: &Protocol, first_s: f64, last_s: f64) -> Option<Vec<Stop>> {
    let stops = stops_from_protocol(protocol, first_s, last_s, PROTOCOL_STOP_MARGIN_S)?;
    let inside = protocol.runs.iter().all(|r| {
        [&r.descent, &r.ascent].iter().all(|t| {
            matches!((t.depart_s, t.arrive_s),
                (Some(d), Some(a)) if first_s < d && d < a && a < last_s)
        })
    });
    (inside && !protocol.runs.is_empty()).then_some(stops)
}

/// The two passes over the recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum NavigationStep {
    /// Finding the stops.
    Segmentation,
    /// Aligning, filtering and smoothing.
    Navigation,
}

impl NavigationStep {
    /// Stable name, as in messages.
    pub fn name(self) -> &'static str {
        match self {
            NavigationStep::Segmentation => "segmentation",
            NavigationStep::Navigation => "navigation",
        }
    }

    /// Share of the whole run before this step, and this step's share: the navigation is
    /// the slow pass.
    fn span(self) -> (f64, f64) {
        match self {
            NavigationStep::Segmentation => (0.0, 0.1),
            NavigationStep::Navigation => (0.1, 0.9),
        }
    }
}

impl std::fmt::Display for NavigationStep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Progress of a navigation run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavigationProgress {
    /// The current pass.
    pub step: NavigationStep,
    /// Fraction of the whole run done, 0–1.
    pub fraction: f64,
    /// Bytes of the recording read in this pass.
    pub bytes_read: u64,
    /// Samples read in this pass.
    pub samples: u64,
}

/// Receives progress and says whether to stop.
pub trait Observer {
    /// Called every few thousand samples and at the end of each pass.
    fn progress(&mut self, progress: NavigationProgress);
    /// Whether the run should stop; polled with every progress report.
    fn cancelled(&mut self) -> bool {
        false
    }
}

/// An observer that ignores progress and never cancels.
pub struct Unobserved;

impl Observer for Unobserved {
    fn progress(&mut self, _: NavigationProgress) {}
}

/// Why a navigation run failed; each names its step.
#[derive(Debug, thiserror::Error)]
pub enum NavigationRunError {
    /// The parameters are unusable.
    #[error("navigation parameters: {0}")]
    Parameters(String),
    /// The recording could not be opened.
    #[error("{step}: opening the recording: {source}")]
    Open {
        /// The pass.
        step: NavigationStep,
        /// The cause.
        source: std::io::Error,
    },
    /// The recording does not decode.
    #[error("{step}: {source}")]
    Decode {
        /// The pass.
        step: NavigationStep,
        /// Byte offset, record index, what was expected.
        source: DecodeError,
    },
    /// No stops: neither given nor found.
    #[error(
        "segmentation: no stationary period found in the recording; the alignment needs the IMU at rest at the start"
    )]
    NoStops,
    /// The navigation failed.
    #[error("navigation: {0}")]
    Navigation(NavigationError),
    /// Cancelled by the observer.
    #[error("{step}: cancelled")]
    Cancelled {
        /// The pass.
        step: NavigationStep,
    },
}

impl NavigationRunError {
    /// The pass that failed.
    pub fn step(&self) -> NavigationStep {
        match self {
            NavigationRunError::Open { step, .. }
            | NavigationRunError::Decode { step, .. }
            | NavigationRunError::Cancelled { step } => *step,
            NavigationRunError::Parameters(_) | NavigationRunError::NoStops => {
                NavigationStep::Segmentation
            }
            NavigationRunError::Navigation(_) => NavigationStep::Navigation,
        }
    }
}

/// What the sample stream ends with besides samples.
#[derive(Debug, thiserror::Error)]
enum StreamStop {
    #[error(transparent)]
    Decode(DecodeError),
    #[error("cancelled")]
    Cancelled,
}

/// Samples from a decoder, reporting progress and polling for cancellation.
struct Observed<'a, R> {
    decoder: ImuDecoder<R>,
    observer: &'a mut dyn Observer,
    step: NavigationStep,
    span: (f64, f64),
    total_bytes: Option<u64>,
    samples: u64,
}

/// Samples between progress reports.
const REPORT_EVERY: u64 = 16_384;

impl<R: Read> Observed<'_, R> {
    fn report(&mut self) -> bool {
        let bytes_read = self.decoder.bytes_consumed();
        let done = match self.total_bytes {
            Some(t) if t > 0 => (bytes_read as f64 / t as f64).min(1.0),
            _ => 0.0,
        };
        self.observer.progress(NavigationProgress {
            step: self.step,
            fraction: self.span.0 + self.span.1 * done,
            bytes_read,
            samples: self.samples,
        });
        self.observer.cancelled()
    }
}

impl<R: Read> Iterator for Observed<'_, R> {
    type Item = Result<ImuSample, StreamStop>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.samples.is_multiple_of(REPORT_EVERY) && self.report() {
            return Some(Err(StreamStop::Cancelled));
        }
        let item = self.decoder.next()?;
        self.samples += 1;
        Some(item.map_err(StreamStop::Decode))
    }
}

/// The result of a navigation run.
#[derive(Clone, Debug, PartialEq)]
pub struct NavigationRun {
    /// The navigation.
    pub solution: NavigationSolution,
    /// The stops it used.
    pub stops: Vec<Stop>,
    /// Samples navigated.
    pub samples: u64,
}

fn open_pass<'a, R: Read>(
    open: &mut dyn FnMut() -> std::io::Result<R>,
    params: &NavigationParams,
    step: NavigationStep,
    total_bytes: Option<u64>,
    observer: &'a mut dyn Observer,
) -> Result<Observed<'a, R>, NavigationRunError> {
    let reader = open().map_err(|source| NavigationRunError::Open { step, source })?;
    let decoder = ImuDecoder::open(reader, &params.decode)
        .map_err(|source| NavigationRunError::Decode { step, source })?;
    Ok(Observed {
        decoder,
        observer,
        step,
        span: step.span(),
        total_bytes,
        samples: 0,
    })
}

fn stream_error(step: NavigationStep, stop: StreamStop) -> NavigationRunError {
    match stop {
        StreamStop::Decode(source) => NavigationRunError::Decode { step, source },
        StreamStop::Cancelled => NavigationRunError::Cancelled { step },
    }
}

/// Navigate a recording: open it with `open` (once per pass), find the stops unless
/// given, then align, filter and smooth. `total_bytes` (the file size, when known) scales
/// the progress. The filter's epochs are spilled to a temporary file, so memory does not
/// grow with the recording; the series is returned in the solution (when the parameters
/// keep it).
pub fn navigate_recording<R: Read>(
    open: &mut dyn FnMut() -> std::io::Result<R>,
    total_bytes: Option<u64>,
    params: &NavigationParams,
    observer: &mut dyn Observer,
) -> Result<NavigationRun, NavigationRunError> {
    navigate_recording_with(open, total_bytes, params, observer, None)
}

/// As [`navigate_recording`], with the series (when kept) handed to `series_sink` in time
/// order instead of returned, so that nothing of the navigation grows with the record.
pub fn navigate_recording_with<R: Read>(
    open: &mut dyn FnMut() -> std::io::Result<R>,
    total_bytes: Option<u64>,
    params: &NavigationParams,
    observer: &mut dyn Observer,
    series_sink: Option<SeriesSink<'_>>,
) -> Result<NavigationRun, NavigationRunError> {
    params.start.validate()?;
    // The data's own stops, also when stops are given: these are confirmed by them
    // ([`confirm_stops`]), so that handling before the IMU was set down, or a departure
    // before the protocol's time, is neither aligned over nor held at rest.
    let detected = {
        let step = NavigationStep::Segmentation;
        let mut samples = open_pass(open, params, step, total_bytes, observer)?;
        let mut segmenter = Segmenter::new(
            params.segmentation.clone(),
            params.navigation.sensor.gyro_arw_rad_per_sqrt_s(),
        );
        for s in &mut samples {
            segmenter.push(&s.map_err(|e| stream_error(step, e))?);
        }
        samples.report();
        segmenter.finish()
    };
    let stops = match &params.stops {
        StopSource::Given { stops } => {
            confirm_stops(stops, &detected, params.segmentation.min_duration_s)
        }
        StopSource::Detect => detected,
    };
    if stops.is_empty() {
        return Err(NavigationRunError::NoStops);
    }
    let step = NavigationStep::Navigation;
    let mut samples = open_pass(open, params, step, total_bytes, observer)?;
    let time_base = serde_json::to_value(samples.decoder.metadata().time_base)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_else(|| "unspecified".into());
    let mut epochs = SpillStack::new();
    let mut series = SpillStack::new();
    let result = navigate_with(
        &mut samples,
        params.start.geodetic(),
        &stops,
        &params.navigation,
        &time_base,
        Workspace {
            epochs: &mut epochs,
            series: &mut series,
            // Shorten the sink's trait-object lifetime to the workspace's.
            series_sink: series_sink
                .map(|f| -> &mut dyn FnMut(&NavigationEpoch) -> std::io::Result<()> { f }),
        },
    );
    let solution = result.map_err(|e| match e {
        NavigationError::Read { source, index } => match source.downcast::<StreamStop>() {
            Ok(stop) => stream_error(step, *stop),
            Err(source) => NavigationRunError::Navigation(NavigationError::Read { index, source }),
        },
        other => NavigationRunError::Navigation(other),
    })?;
    samples.report();
    Ok(NavigationRun {
        solution,
        stops,
        samples: samples.samples,
    })
}
