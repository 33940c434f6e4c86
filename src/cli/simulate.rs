//! `bearing-transfer simulate [options] --out FILE.imr --truth TRUTH.json`: simulate a
//! shaft campaign, write its IMU record as IMR and its truth as JSON; with `--protocol`
//! and `--net` also the survey of the campaign (survey::simulation): the net and
//! the measurement protocol with direction sets that agree with the plate at every stop.
//!
//! `--sensor field` is the harder simulator in one word ([`CampaignConfig::with_field_effects`]):
//! the seed's IMU with drift and cross-coupling, guide-rail vibration, a hanging and
//! swinging cage in a correction move, handling before the alignment, time-tag jitter and
//! 0.5 s of samples dropped in the first foot stop. `--gap`, `--handling-s` and
//! `--jitter-us` change those after the preset.

use super::progress::SampleProgress;
use crate::nav::sim::{
    CampaignConfig, CorrectionMove, DroppedSpan, Handling, PhaseRef, SensorModel,
};
use crate::pipeline::simulated_campaign::SimulatedCampaign;
use crate::survey::gsi::{GsiClock, GsiWriteOptions, protocol_gsi};
use crate::survey::simulation::SurveySimConfig;
use crate::survey::simulation::field_files::field_files;
use crate::units::RAD_PER_DEG;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Options on top of an optional JSON configuration (`--config`); flags override it.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// IMR file to write.
    #[arg(long, value_name = "FILE.imr")]
    out: PathBuf,
    /// Truth JSON to write.
    #[arg(long, value_name = "TRUTH.json")]
    truth: PathBuf,
    /// Campaign configuration (JSON, fields of `CampaignConfig`; missing fields default).
    #[arg(long, value_name = "FILE.json")]
    config: Option<PathBuf>,
    /// Seed of the random numbers.
    #[arg(long)]
    seed: Option<u64>,
    /// Number of runs (descent, foot stop, ascent, head stop).
    #[arg(long)]
    runs: Option<usize>,
    /// Sample rate (Hz).
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// Alignment length (s).
    #[arg(long, value_name = "S")]
    alignment_s: Option<f64>,
    /// Start time of the record in GPS seconds of week.
    #[arg(long, value_name = "S", default_value_t = 345_600.0)]
    start_time_s: f64,
    /// Sensor errors: `ideal`, `seed` (Table 4.1), or `field`: the seed's IMU with bias
    /// instability, random walk and cross-coupling, plus every field effect (vibration,
    /// a hanging swinging cage, handling before the alignment, time-tag jitter, a 0.5 s
    /// gap in the first foot stop).
    #[arg(long, value_name = "MODEL")]
    sensor: Option<String>,
    /// Drop 0.5 s of samples in the middle of the first `foot-stop` or `descent`, or
    /// `none` (replaces the dropped spans of the preset or configuration).
    #[arg(long, value_name = "WHERE")]
    gap: Option<String>,
    /// Carry the IMU for this long before it is set down on the plate (s; 0: not at all).
    #[arg(long, value_name = "S")]
    handling_s: Option<f64>,
    /// Time-tag jitter, 1σ (µs).
    #[arg(long, value_name = "US")]
    jitter_us: Option<f64>,
    /// Add this constant gyro bias on every axis (°/h).
    #[arg(long, value_name = "DEG_H")]
    gyro_bias_deg_h: Option<f64>,
    /// Add this gyro scale-factor error on every axis (ppm).
    #[arg(long, value_name = "PPM")]
    gyro_scale_factor_ppm: Option<f64>,
    /// Stop 2 m above the foot first and make a correction move, as in April 2004.
    #[arg(long)]
    correction_move: bool,
    /// Write the campaign's measurement protocol (JSON, raw direction sets) here.
    #[arg(long, value_name = "PROTOCOL.json")]
    protocol: Option<PathBuf>,
    /// Write the campaign's net version (JSON) here.
    #[arg(long, value_name = "NET.json")]
    net: Option<PathBuf>,
    /// Also write each set measurement as Leica GSI-16 into this directory (ID.gsi).
    #[arg(long, value_name = "DIR")]
    gsi_dir: Option<PathBuf>,
    /// Also write the survey as field files into this directory: `setup.json` (the roles
    /// of the simulated surveyor's own point names) and one GSI-16 session per station
    /// (`STATION.gsi`), with time words on the instrument's clock, which runs on the
    /// recording's time base from the midnight before its start, on 9 January.
    #[arg(long, value_name = "DIR")]
    field_dir: Option<PathBuf>,
    /// Write what the survey must find (true t_u, ΔΨ, Ψ per run) as JSON here.
    #[arg(long, value_name = "FILE.json")]
    survey_truth: Option<PathBuf>,
    /// Survey simulation settings (JSON, fields of `SurveySimConfig`; missing fields
    /// default to the Sedrun-like set-up).
    #[arg(long, value_name = "FILE.json")]
    survey_config: Option<PathBuf>,
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    serde_json::to_writer_pretty(&mut w, value)?;
    std::io::Write::flush(&mut w).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut config: CampaignConfig = match &args.config {
        Some(p) => serde_json::from_reader(
            std::fs::File::open(p).with_context(|| format!("opening {}", p.display()))?,
        )
        .with_context(|| format!("reading the campaign configuration {}", p.display()))?,
        None => CampaignConfig::default(),
    };
    config.start_time_s = args.start_time_s;
    if let Some(v) = args.seed {
        config.seed = v;
    }
    if let Some(v) = args.runs {
        config.runs = v;
    }
    if let Some(v) = args.rate {
        config.rate_hz = v;
    }
    if let Some(v) = args.alignment_s {
        config.alignment_s = v;
    }
    match args.sensor.as_deref() {
        None => {}
        Some("ideal") => config.sensor = SensorModel::ideal(),
        Some("seed") => config.sensor = SensorModel::seed_table_4_1(),
        Some("field") => config = config.with_field_effects(),
        Some(other) => anyhow::bail!("--sensor {other:?}: expected `ideal`, `seed` or `field`"),
    }
    match args.gap.as_deref() {
        None => {}
        Some("none") => config.time_tags.dropped.clear(),
        Some(place @ ("foot-stop" | "descent")) => {
            let phase = if place == "foot-stop" {
                PhaseRef::FootStop { run: 0 }
            } else {
                PhaseRef::Descent { run: 0 }
            };
            config.time_tags.dropped = vec![DroppedSpan {
                phase,
                at: 0.5,
                duration_s: 0.5,
            }];
        }
        Some(other) => {
            anyhow::bail!("--gap {other:?}: expected `foot-stop`, `descent` or `none`")
        }
    }
    if let Some(v) = args.handling_s {
        config.handling = (v > 0.0).then(|| Handling {
            duration_s: v,
            ..config.handling.clone().unwrap_or_else(Handling::field)
        });
    }
    if let Some(v) = args.jitter_us {
        config.time_tags.jitter_sd_s = v * 1e-6;
    }
    if let Some(v) = args.gyro_bias_deg_h {
        config.sensor.gyro_bias_fixed_deg_h = [v; 3];
    }
    if let Some(v) = args.gyro_scale_factor_ppm {
        config.sensor.gyro_scale_factor_fixed_ppm = [v; 3];
    }
    if args.correction_move {
        config.correction_move = Some(CorrectionMove {
            height_m: 2.0,
            hanging_s: 60.0,
            sway_mgon: 0.5,
            sway_cycles: 6.0,
        });
    }
    let survey_config: SurveySimConfig = match &args.survey_config {
        Some(p) => serde_json::from_reader(
            std::fs::File::open(p).with_context(|| format!("opening {}", p.display()))?,
        )
        .with_context(|| format!("reading the survey configuration {}", p.display()))?,
        None => SurveySimConfig {
            seed: config.seed,
            ..SurveySimConfig::default()
        },
    };
    let campaign =
        SimulatedCampaign::new(config.clone(), &survey_config).context("planning the campaign")?;
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let bar = SampleProgress::new(campaign.sample_count(), "simulating");
    let written = campaign.write_imr(file, &mut |n| bar.set(n));
    bar.finish();
    let count = written.with_context(|| format!("writing {}", args.out.display()))?;
    write_json(&args.truth, &campaign.truth)?;
    let survey = &campaign.survey;
    if let Some(p) = &args.protocol {
        write_json(p, &survey.protocol)?;
    }
    if let Some(p) = &args.net {
        write_json(p, &survey.net)?;
    }
    if let Some(p) = &args.survey_truth {
        write_json(p, &survey.truth)?;
    }
    if let Some(dir) = &args.gsi_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for file in protocol_gsi(&survey.protocol, &GsiWriteOptions::default())? {
            let path = dir.join(format!("{}.gsi", file.import.id));
            std::fs::write(&path, file.text)
                .with_context(|| format!("writing {}", path.display()))?;
        }
    }
    if let Some(dir) = &args.field_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let clock = GsiClock {
            offset_s: (config.start_time_s / 86_400.0).floor() * 86_400.0,
            month: 1,
            day: 9,
        };
        let files = field_files(&survey.protocol, Some(&clock))?;
        write_json(&dir.join("setup.json"), &files.setup)?;
        for (station, text) in [
            (&files.setup.head.station, &files.head_session),
            (&files.setup.foot.station, &files.foot_session),
        ] {
            let path = dir.join(format!("{station}.gsi"));
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    let sim = &campaign.simulation;
    let start = sim.start_position();
    eprintln!(
        "wrote {count} samples ({:.0} s at {} Hz) to {}; start position {:.9}° {:.9}° {:.4} m",
        sim.plan.end_s() - sim.plan.start_s(),
        config.rate_hz,
        args.out.display(),
        start.lat_rad / RAD_PER_DEG,
        start.lon_rad / RAD_PER_DEG,
        start.height_m
    );
    Ok(())
}
