//! `bearing-transfer navigate IN [--format F] --lat DEG --lon DEG --height M --json`:
//! align, filter and smooth an IMU record; print the stops, travels and alignment.
//!
//! The file is read twice, streaming: once to find the stops (unless `--stops` gives
//! them), once to navigate. Memory does not grow with the sample rate. With `--protocol`
//! the stops are the protocol's travel windows by the service's rule
//! (`pipeline::navigation::protocol_stops`), for which a first pass reads the recording's
//! first and last sample times.

use super::progress::NavigationBars;
use super::recording::RecordingArgs;
use crate::geodesy::earth::GravityModel;
use crate::nav::navigator::NavigationEpoch;
use crate::nav::navigator::{NavigationConfig, NavigationSolution};
use crate::nav::workspace::SeriesSink;
use crate::pipeline::navigation::{
    NavigationParams, StartPosition, StopSource, navigate_recording_with, protocol_stops,
};
use anyhow::{Context, bail};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Navigate a recording from a known start position.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    recording: RecordingArgs,
    /// Latitude of the IMU at the alignment (°, ellipsoidal, north positive).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    lat: f64,
    /// Longitude (°, east positive).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    lon: f64,
    /// Ellipsoidal height (m).
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    height: f64,
    /// Print the solution as JSON (default: a short table).
    #[arg(long)]
    json: bool,
    /// Stops as a JSON list of {"start_s", "end_s", "clamped"} instead of detecting them,
    /// or a solution of `navigate --json` (its `stops`).
    #[arg(long, value_name = "FILE.json", conflicts_with = "protocol")]
    stops: Option<PathBuf>,
    /// The campaign's protocol (JSON): its runs' travel windows give the stops, as in the
    /// service, when every run has both and they lie within the recording; otherwise the
    /// stops are detected (and a note says why).
    #[arg(long, value_name = "PROTOCOL.json")]
    protocol: Option<PathBuf>,
    /// Navigation settings (JSON, fields of `NavigationConfig`; missing fields default).
    #[arg(long, value_name = "FILE.json")]
    config: Option<PathBuf>,
    /// Gravity anomaly to add to normal gravity (mGal).
    #[arg(long, value_name = "MGAL", allow_hyphen_values = true)]
    gravity_anomaly_mgal: Option<f64>,
    /// Report the forward filter only (no smoothing).
    #[arg(long)]
    no_smoothing: bool,
    /// Do not hold the heading in clamped stops.
    #[arg(long)]
    no_heading_hold: bool,
    /// Start of the alignment window (s, recording time): the IMU is at rest on the plate
    /// from here to `--align-end` (default: the first stationary period long enough).
    #[arg(
        long,
        value_name = "S",
        requires = "align_end",
        allow_hyphen_values = true
    )]
    align_start: Option<f64>,
    /// End of the alignment window (s).
    #[arg(
        long,
        value_name = "S",
        requires = "align_start",
        allow_hyphen_values = true
    )]
    align_end: Option<f64>,
    /// Write the navigation series (one line per epoch) as CSV.
    #[arg(long, value_name = "FILE.csv")]
    series: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    for (name, v, limit) in [("--lat", args.lat, 90.0), ("--lon", args.lon, 360.0)] {
        if !v.is_finite() || v.abs() > limit {
            bail!("{name} {v}: must be a finite angle within ±{limit}°");
        }
    }
    if !args.height.is_finite() || args.height.abs() > 1e5 {
        bail!(
            "--height {}: must be a finite ellipsoidal height in metres",
            args.height
        );
    }
    let mut config: NavigationConfig = match &args.config {
        Some(p) => serde_json::from_reader(
            std::fs::File::open(p).with_context(|| format!("opening {}", p.display()))?,
        )
        .with_context(|| format!("reading the navigation settings {}", p.display()))?,
        None => NavigationConfig::default(),
    };
    if let Some(a) = args.gravity_anomaly_mgal {
        config.gravity = GravityModel::NormalWithAnomaly { anomaly_mgal: a };
    }
    if let (Some(start_s), Some(end_s)) = (args.align_start, args.align_end) {
        config.alignment_window = Some(crate::nav::config::TimeWindow { start_s, end_s });
    }
    config.smoothing &= !args.no_smoothing;
    config.heading_hold &= !args.no_heading_hold;
    config.keep_series = args.series.is_some();
    let options = args.recording.decode_options()?;
    let stops = match (&args.stops, &args.protocol) {
        (Some(p), _) => StopSource::Given {
            stops: read_stops(p)?,
        },
        (None, Some(p)) => stops_of_protocol(p, &args.recording.input, &options)?,
        (None, None) => StopSource::Detect,
    };
    let start = StartPosition {
        lat_deg: args.lat,
        lon_deg: args.lon,
        height_m: args.height,
    };
    // The same two passes as the service's navigate job (pipeline::navigation).
    let params = NavigationParams {
        decode: options,
        navigation: config,
        stops,
        ..NavigationParams::for_campaign(start)
    };
    let input = &args.recording.input;
    let total = args.recording.total_bytes();
    let mut bars = NavigationBars::new(total);
    // The series goes to its file as the smoother hands it over, in time order.
    let mut series_file = match &args.series {
        Some(p) => Some(SeriesCsv::create(p)?),
        None => None,
    };
    let mut write_record = |r: &NavigationEpoch| -> std::io::Result<()> {
        series_file.as_mut().expect("only with --series").write(r)
    };
    let sink: Option<SeriesSink<'_>> = if args.series.is_some() {
        Some(&mut write_record)
    } else {
        None
    };
    let run = navigate_recording_with(
        &mut || std::fs::File::open(input),
        total,
        &params,
        &mut bars,
        sink,
    );
    bars.finish();
    let solution = run
        .with_context(|| format!("navigating {}", input.display()))?
        .solution;
    if let (Some(file), Some(p)) = (series_file, &args.series) {
        file.finish()
            .with_context(|| format!("writing {}", p.display()))?;
    }
    let mut out = std::io::stdout().lock();
    if args.json {
        let mut value = serde_json::to_value(&solution)?;
        if let Some(map) = value.as_object_mut() {
            map.remove("series");
        }
        serde_json::to_writer_pretty(&mut out, &value)?;
        writeln!(out)?;
    } else {
        print_table(&mut out, &solution)?;
    }
    Ok(())
}

/// `--protocol FILE`: the protocol's stops within the recording at `input`, or detected
/// ones when the protocol's windows do not give them.
fn stops_of_protocol(
    path: &Path,
    input: &Path,
    options: &crate::imu::DecodeOptions,
) -> anyhow::Result<StopSource> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let protocol: crate::survey::Protocol = serde_json::from_reader(std::io::BufReader::new(file))
        .with_context(|| format!("reading the protocol {}", path.display()))?;
    let recording =
        std::fs::File::open(input).with_context(|| format!("opening {}", input.display()))?;
    let mut decoder = crate::imu::ImuDecoder::open(std::io::BufReader::new(recording), options)
        .with_context(|| format!("decoding {}", input.display()))?;
    let (mut first, mut last) = (None, None);
    while let Some(record) = decoder.next_record() {
        let time_s = record
            .with_context(|| format!("decoding {}", input.display()))?
            .sample
            .time_s;
        first.get_or_insert(time_s);
        last = Some(time_s);
    }
    let (Some(first), Some(last)) = (first, last) else {
        bail!("{} holds no samples", input.display());
    };
    Ok(match protocol_stops(&protocol, first, last) {
        Some(stops) => StopSource::Given { stops },
        None => {
            eprintln!(
                "note: the protocol's travel windows do not all lie in the recording \
                 ({first} s – {last} s) or are missing: the stops are detected"
            );
            StopSource::Detect
        }
    })
}

/// `--stops FILE`: a list of stops, or a solution whose `stops` are taken.
fn read_stops(path: &Path) -> anyhow::Result<Vec<crate::nav::Stop>> {
    #[derive(serde::Deserialize)]
    #[serde(untagged)]
    enum Stops {
        List(Vec<crate::nav::Stop>),
        Solution { stops: Vec<crate::nav::Stop> },
    }
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let stops: Stops = serde_json::from_reader(std::io::BufReader::new(file)).with_context(|| {
        format!(
            "reading the stops {}: expected a JSON list of {{\"start_s\", \"end_s\", \"clamped\"}} or a navigation solution with \"stops\"",
            path.display()
        )
    })?;
    Ok(match stops {
        Stops::List(s) | Stops::Solution { stops: s } => s,
    })
}

/// The navigation series as CSV, written record by record.
struct SeriesCsv {
    w: std::io::BufWriter<std::fs::File>,
}

impl SeriesCsv {
    fn create(path: &Path) -> anyhow::Result<Self> {
        let file =
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let mut w = std::io::BufWriter::new(file);
        writeln!(
            w,
            "time_s,lat_deg,lon_deg,height_m,v_north_mps,v_east_mps,v_down_mps,roll_deg,pitch_deg,heading_deg,\
             north_sd_m,east_sd_m,down_sd_m,roll_sd_deg,pitch_sd_deg,heading_sd_deg,filtered_heading_deg,zupt"
        )?;
        Ok(SeriesCsv { w })
    }

    fn write(&mut self, r: &NavigationEpoch) -> std::io::Result<()> {
        writeln!(
            self.w,
            "{:.6},{:.10},{:.10},{:.4},{:.6},{:.6},{:.6},{:.8},{:.8},{:.8},{:.4},{:.4},{:.4},{:.8},{:.8},{:.8},{:.8},{}",
            r.time_s,
            r.lat_deg,
            r.lon_deg,
            r.height_m,
            r.velocity_mps[0],
            r.velocity_mps[1],
            r.velocity_mps[2],
            r.roll_deg,
            r.pitch_deg,
            r.heading_deg,
            r.position_sd_m[0],
            r.position_sd_m[1],
            r.position_sd_m[2],
            r.attitude_sd_deg[0],
            r.attitude_sd_deg[1],
            r.attitude_sd_deg[2],
            r.filtered_heading_deg,
            u8::from(r.zupt)
        )
    }

    fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()?;
        self.w.get_ref().sync_all()
    }
}

fn print_table(out: &mut impl Write, s: &NavigationSolution) -> anyhow::Result<()> {
    let a = &s.alignment;
    writeln!(
        out,
        "alignment {:.1}–{:.1} s: roll {:.5}° pitch {:.5}° heading {:.5}° ± {:.5}°",
        a.start_s, a.end_s, a.roll_deg, a.pitch_deg, a.heading_deg, a.heading_sd_deg
    )?;
    for (i, st) in s.stationary.iter().enumerate() {
        writeln!(
            out,
            "stop {i}: {:.1}–{:.1} s heading {:.6}° ± {:.6}° height {:.3} m{}",
            st.start_s,
            st.end_s,
            st.heading_deg,
            st.heading_sd_deg,
            st.height_m,
            if st.clamped { "" } else { " (not clamped)" }
        )?;
    }
    for t in &s.travels {
        writeln!(
            out,
            "travel {:.1}→{:.1} s: heading change {:+.3} mgon ± {:.3} mgon, height {:+.3} m",
            t.depart_s,
            t.arrive_s,
            crate::units::Angle::from_deg(t.heading_change_deg).mgon(),
            crate::units::Angle::from_deg(t.heading_change_sd_deg).mgon(),
            t.height_change_m
        )?;
    }
    Ok(())
}
