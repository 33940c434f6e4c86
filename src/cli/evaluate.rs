//! `bearing-transfer evaluate --net NET --protocol PROTOCOL [--headings ATT | --navigation NAV]
//! [--transfer T] [--navigation-report R] [--params P]
//! [--gsi ID=FILE]... [--format json|csv] [--table runs|summary|stops|rides|position-transfer]`:
//! evaluate a campaign offline and print it; with a navigation also the ZUPT test of every
//! stop, the rides and the position transfer head → foot (CSV tables, or JSON to a file).
//!
//! Instead of a protocol, `--setup SETUP --session STATION=FILE... --navigation NAV
//! [--assembly A]`: the protocol assembled from the campaign's set-up and its GSI session
//! files on the navigation's stops, by the service's code path (`pipeline::assembly`).

use crate::nav::NavigationSolution;
use crate::pipeline::assembly::{ProtocolAssembly, SessionInput, assemble_on_navigation};
use crate::pipeline::position_transfer::PositionTransferParams;
use crate::pipeline::{EvaluateNavigatedError, evaluate_navigated};
use crate::service::reports::{write_position_transfer, write_rides, write_stops};
use crate::survey::gsi::{GsiImportOptions, read_set_measurement};
use crate::survey::gsi_session::read_session;
use crate::survey::report_csv::{write_runs, write_summary};
use crate::survey::set_parts::{add_set_part, declaration};
use crate::survey::setup::CampaignSetup;
use crate::survey::{
    EvaluationParams, HeadingInput, Net, Protocol, evaluate, parse_attitude_table,
};
use anyhow::{Context, bail};
use sha2::Digest;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Evaluate a campaign: the net version and the protocol as JSON files, optionally
/// heading data.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Net version (JSON: id, name, description, points with id, e_m, n_m, ...).
    #[arg(long, value_name = "NET")]
    net: PathBuf,
    /// Measurement protocol (JSON).
    #[arg(long, value_name = "PROTOCOL", required_unless_present = "setup")]
    protocol: Option<PathBuf>,
    /// Instead of a protocol: the campaign's set-up (JSON: stations and the roles of the
    /// instrument's point names), whose protocol is assembled from the `--session` files
    /// on the stops of the `--navigation`.
    #[arg(long, value_name = "SETUP.json", conflicts_with_all = ["protocol", "gsi", "headings"], requires = "navigation")]
    setup: Option<PathBuf>,
    /// With `--setup`: a station's whole GSI session (repeatable, one or more per station).
    #[arg(long = "session", value_name = "STATION=FILE", requires = "setup")]
    sessions: Vec<String>,
    /// With `--setup`: write the assembled protocol, the stops and where every set went
    /// as JSON to this file.
    #[arg(long, value_name = "FILE.json", requires = "setup")]
    assembly: Option<PathBuf>,
    /// Heading data: a heading input as JSON (`{"kind": "travels" | "attitude", ...}`) or
    /// an attitude table as text (KINGSPAD ATT column order: time s, roll, pitch,
    /// heading deg, their σ in arc seconds).
    #[arg(long, value_name = "ATT", conflicts_with = "navigation")]
    headings: Option<PathBuf>,
    /// Heading data from this project's navigation: the JSON of `navigate --json`. Its
    /// travels are matched to the protocol's runs by the runs' time windows, or by order
    /// (pipeline::travels).
    #[arg(long, value_name = "NAV.json")]
    navigation: Option<PathBuf>,
    /// With `--navigation`: what is known about the site for the position transfer head →
    /// foot (JSON: grid_convergence_gon, deflection_north_mgon, deflection_east_mgon,
    /// plate_offset_head_m, plate_offset_foot_m; all optional).
    #[arg(long, value_name = "FILE.json", requires = "navigation")]
    transfer: Option<PathBuf>,
    /// With `--navigation`: write the navigation's part of the report (the ZUPT test of
    /// every stop, the rides with their runs, the position transfer) as JSON to this file.
    #[arg(long, value_name = "FILE.json", requires = "navigation")]
    navigation_report: Option<PathBuf>,
    /// Evaluation parameters (JSON; fields not given keep the seed's defaults).
    #[arg(long, value_name = "PARAMS")]
    params: Option<PathBuf>,
    /// Take the readings of the protocol's set measurement ID from a Leica GSI-8/GSI-16
    /// file (repeatable). The protocol's entry gives the station, the time and the
    /// single-face declarations; point numbers AM, PM, GAP1 and GAP1U name the anchor
    /// mirror, the plate mirror and the levelled and unlevelled GAP1, others are far
    /// targets.
    #[arg(long = "gsi", value_name = "ID=FILE")]
    gsi: Vec<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
    /// With `--format csv`: which table.
    #[arg(long, value_enum, default_value_t = Table::Summary)]
    table: Table,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Format {
    Json,
    Csv,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Table {
    /// One row per run and reflector.
    Runs,
    /// One row per selection, reflector and far-target pair.
    Summary,
    /// With `--navigation`: one row per stop with the ZUPT test's figures and verdict.
    Stops,
    /// With `--navigation`: one row per travel's ride with its run.
    Rides,
    /// With `--navigation`: the foot per run and the mean, the foot station as
    /// transferred (E, N, H with σ), the net's and the difference.
    PositionTransfer,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let net: Net = read_json(&args.net, "net")?;
    let navigation: Option<NavigationSolution> = match &args.navigation {
        Some(path) => Some(read_json(path, "navigation")?),
        None => None,
    };
    let protocol_path = args
        .protocol
        .as_deref()
        .or(args.setup.as_deref())
        .expect("clap requires a protocol or a set-up");
    let protocol = match (&args.protocol, &args.setup, &navigation) {
        (Some(path), _, _) => {
            let mut protocol: Protocol = read_json(path, "protocol")?;
            for spec in &args.gsi {
                import_gsi(&mut protocol, spec)?;
            }
            protocol
        }
        (None, Some(path), Some(solution)) => {
            let assembly = assemble(path, &args.sessions, &net, solution)?;
            if let Some(out) = &args.assembly {
                std::fs::write(out, serde_json::to_vec_pretty(&assembly)?)
                    .with_context(|| format!("writing {}", out.display()))?;
            }
            assembly.protocol
        }
        _ => bail!("give --protocol, or --setup with --navigation"),
    };
    let params: EvaluationParams = match &args.params {
        Some(p) => read_json(p, "parameters")?,
        None => EvaluationParams::default(),
    };
    let mut report = None;
    let evaluation = match (&args.headings, &args.navigation) {
        (Some(path), _) => {
            let headings = read_headings(path)?;
            evaluate(&net, &protocol, Some(&headings), &params)
                .with_context(|| format!("evaluating {}", protocol_path.display()))?
        }
        (None, Some(path)) => {
            let solution = navigation.as_ref().expect("read above");
            let transfer: PositionTransferParams = match &args.transfer {
                Some(p) => read_json(p, "position transfer figures")?,
                None => PositionTransferParams::default(),
            };
            let navigated = evaluate_navigated(
                &net,
                &protocol,
                solution,
                &format!("navigation {}", path.display()),
                &params,
                &transfer,
            )
            .map_err(|e| match e {
                EvaluateNavigatedError::Matching(e) => {
                    anyhow::Error::new(e).context(format!("navigation {}", path.display()))
                }
                EvaluateNavigatedError::Evaluation(e) => {
                    anyhow::Error::new(e).context(format!("evaluating {}", protocol_path.display()))
                }
            })?;
            report = Some(navigated.report);
            navigated.evaluation
        }
        (None, None) => evaluate(&net, &protocol, None, &params)
            .with_context(|| format!("evaluating {}", protocol_path.display()))?,
    };
    if let (Some(path), Some(report)) = (&args.navigation_report, &report) {
        std::fs::write(path, serde_json::to_vec_pretty(report)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if matches!(args.format, Format::Csv)
        && matches!(
            args.table,
            Table::Stops | Table::Rides | Table::PositionTransfer
        )
        && report.is_none()
    {
        bail!("--table stops, rides and position-transfer need --navigation");
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    match args.format {
        Format::Json => {
            serde_json::to_writer_pretty(&mut out, &evaluation)?;
            writeln!(out)?;
        }
        Format::Csv => match args.table {
            Table::Runs => write_runs(&evaluation, &mut out)?,
            Table::Summary => write_summary(&evaluation, &mut out)?,
            Table::Stops | Table::Rides | Table::PositionTransfer => {
                let mut bytes = Vec::new();
                let report = report.as_ref();
                match args.table {
                    Table::Stops => write_stops(report, &mut bytes)?,
                    Table::Rides => write_rides(report, &mut bytes)?,
                    _ => write_position_transfer(report, &mut bytes)?,
                }
                out.write_all(&bytes)?;
            }
        },
    }
    Ok(())
}

/// The protocol of the set-up at `setup` with the sessions `specs` (`STATION=FILE`) on the
/// stops of `solution`.
fn assemble(
    setup: &Path,
    specs: &[String],
    net: &Net,
    solution: &NavigationSolution,
) -> anyhow::Result<ProtocolAssembly> {
    let setup_doc: CampaignSetup = read_json(setup, "set-up")?;
    setup_doc
        .check(net)
        .with_context(|| format!("set-up {}", setup.display()))?;
    let mut sessions = Vec::new();
    for spec in specs {
        let Some((station, file)) = spec.split_once('=') else {
            bail!("--session {spec:?}: expected STATION=FILE");
        };
        let Some(which) = setup_doc.end_of(station) else {
            bail!(
                "--session {spec:?}: {station:?} is neither the set-up's head station {:?} nor \
                 its foot station {:?}",
                setup_doc.head.station,
                setup_doc.foot.station
            );
        };
        let text = read_text(Path::new(file), "GSI session")?;
        let session = read_session(&text, setup_doc.station(which), net)
            .with_context(|| format!("GSI session {file}"))?;
        sessions.push(SessionInput {
            source: file.to_owned(),
            sha256: hex::encode(sha2::Sha256::digest(text.as_bytes())),
            session,
        });
    }
    assemble_on_navigation(&setup_doc, &sessions, solution)
        .with_context(|| format!("assembling the protocol of {}", setup.display()))
}

fn read_text(path: &Path, what: &str) -> anyhow::Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("reading the {what} {}", path.display()))
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> anyhow::Result<T> {
    let text = read_text(path, what)?;
    serde_json::from_str(&text).with_context(|| format!("{what} {}", path.display()))
}

/// Take one set measurement's readings from a GSI file (see `survey::set_parts`); unknown
/// words go to stderr.
fn import_gsi(protocol: &mut Protocol, spec: &str) -> anyhow::Result<()> {
    let Some((id, file)) = spec.split_once('=') else {
        bail!("--gsi {spec:?}: expected ID=FILE");
    };
    let Some(m) = protocol.set_measurements.iter_mut().find(|m| m.id == id) else {
        bail!(
            "--gsi {spec:?}: the protocol has no set measurement {id:?} (add it with its station and time)"
        );
    };
    let text = read_text(Path::new(file), "GSI file")?;
    let mut options = GsiImportOptions::new(m.id.clone(), m.station.clone());
    options.time_s = m.time_s;
    options.single_face = m.single_face;
    options.single_face_targets = m.single_face_targets.clone();
    let import =
        read_set_measurement(&text, &options).with_context(|| format!("GSI file {file}"))?;
    for w in &import.unknown_words {
        eprintln!(
            "note: {file} line {}, column {}: word index {} not used, kept: {}",
            w.line, w.column, w.word_index, w.text
        );
    }
    // Naming the set measurement on the command line says its readings are in the file:
    // the protocol keeps its declaration, and the file's readings join it by the one rule
    // (survey::set_parts).
    *m = declaration(m);
    add_set_part(protocol, import.measurement).with_context(|| format!("GSI file {file}"))?;
    Ok(())
}

fn read_headings(path: &Path) -> anyhow::Result<HeadingInput> {
    let text = read_text(path, "heading input")?;
    if text.trim_start().starts_with('{') {
        return serde_json::from_str(&text)
            .with_context(|| format!("heading input {}", path.display()));
    }
    let records = parse_attitude_table(&text)?;
    if records.is_empty() {
        bail!("attitude table {} has no records", path.display());
    }
    Ok(HeadingInput::Attitude {
        source: format!("attitude table {}", path.display()),
        records,
    })
}
