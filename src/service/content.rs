//! What an uploaded file's content is, checked before it is kept: protocols and attitude
//! tables parsed and checked against the campaign's net version (a malformed one is refused
//! with its location, see [`crate::service::documents`]), IMU recordings recognised from
//! their first bytes and refused when they hold no samples.

use crate::imu::{DecodeOptions, ImuDecoder, ImuFormat};
use crate::pipeline::assembly::{SessionInput, shaft_stops, station_sets};
use crate::service::blobs::{BlobStore, Received};
use crate::service::documents::{
    self, DocumentError, GsiParams, Inspection, Location, index_of, net_of,
};
use crate::service::storage::{
    AnalysisState, Campaign, FileFormat, FileKind, FileRecord, Storage, StorageError,
};
use crate::service::workflow;
use crate::survey::Protocol;
use crate::survey::set_parts::{SetPartError, check_set_part};
use std::io::Read;

/// Why an upload's content cannot be kept.
#[derive(Debug, thiserror::Error)]
pub enum InspectError {
    /// The document is unusable: what and where.
    #[error(transparent)]
    Document(#[from] DocumentError),
    /// The campaign's net could not be read.
    #[error(transparent)]
    Storage(#[from] StorageError),
    /// The upload could not be read back (the disk, not the file).
    #[error(transparent)]
    Io(anyhow::Error),
}

/// Why a recording whose format the upload does not name is refused: its first bytes
/// match no format this service reads, so a decode could only guess.
fn unrecognised_recording(head: &[u8]) -> InspectError {
    if head.is_empty() {
        return DocumentError::invalid(
            "the recording is empty (0 bytes)",
            vec![Location::at_pointer("empty", "body")],
        )
        .into();
    }
    let names: Vec<&str> = ImuFormat::ALL.iter().map(|f| f.name()).collect();
    let shown: String = head
        .iter()
        .take(16)
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ");
    DocumentError::invalid(
        format!(
            "the recording's format is not recognised from its first bytes ({shown}{}); \
             name it with the query parameter format ({})",
            if head.len() > 16 { " …" } else { "" },
            names.join(", ")
        ),
        vec![Location::at_pointer(
            "not recognised; name the format",
            "format",
        )],
    )
    .into()
}

/// Reads the first `n` bytes of a received upload.
fn head(received: &Received, n: usize) -> Result<Vec<u8>, InspectError> {
    let mut head = Vec::with_capacity(n);
    std::fs::File::open(received.path())
        .and_then(|f| f.take(n as u64).read_to_end(&mut head))
        .map_err(|e| InspectError::Io(anyhow::Error::new(e).context("reading an upload back")))?;
    Ok(head)
}

async fn read_received(received: &Received) -> Result<Vec<u8>, InspectError> {
    tokio::fs::read(received.path())
        .await
        .map_err(|e| InspectError::Io(anyhow::Error::new(e).context("reading an upload back")))
}

/// Checks the content of an upload before it is committed.
pub async fn inspect(
    storage: &dyn Storage,
    blobs: &BlobStore,
    campaign: &Campaign,
    kind: FileKind,
    received: &Received,
    imu_format: Option<ImuFormat>,
    gsi: &GsiParams,
) -> Result<Inspection, InspectError> {
    match kind {
        FileKind::Imu => {
            let format = match imu_format {
                Some(format) => format,
                None => {
                    let head = head(received, 4096)?;
                    ImuFormat::detect(&head).ok_or_else(|| unrecognised_recording(&head))?
                }
            };
            Ok(Inspection {
                detected_format: Some(FileFormat::Imu(format)),
                analysis_state: AnalysisState::Pending,
                analysis: None,
            })
        }
        FileKind::Protocol => inspect_protocol(storage, blobs, campaign, received, gsi).await,
        FileKind::Attitude => {
            let bytes = read_received(received).await?;
            Ok(documents::inspect_attitude(&bytes)?)
        }
    }
}

/// Checks an uploaded protocol document: a JSON protocol parses and the points it names
/// are in the campaign's current net version; a set-up parses, fits that net and reads
/// the campaign's session files without an unknown name; a GSI file with a `set_id`
/// parses into a set measurement at a station of that net, which the campaign's newest
/// JSON protocol takes by the rule of [`crate::survey::set_parts`] (a duplicate is refused
/// here, not when evaluating); a GSI file with only a `station` is that station's session,
/// split with the campaign's set-up (every name a role or a net point, every set complete).
async fn inspect_protocol(
    storage: &dyn Storage,
    blobs: &BlobStore,
    campaign: &Campaign,
    received: &Received,
    gsi: &GsiParams,
) -> Result<Inspection, InspectError> {
    let bytes = read_received(received).await?;
    let version_id = workflow::current_net_version(storage, campaign).await?;
    let net = net_of(&storage.net_version(version_id).await?);
    let index = index_of(&net)?;
    if !documents::is_json_protocol(&bytes) {
        if gsi.set_id.is_none()
            && let Some(station) = &gsi.station
        {
            return inspect_session(
                storage, blobs, campaign, &bytes, gsi, station, &net, version_id,
            )
            .await;
        }
        let part = documents::read_gsi_part(&bytes, gsi, &net, &index, version_id)?;
        if let Some(protocol) = newest_protocol(storage, blobs, campaign).await?
            && let Err(e) = check_set_part(&protocol, &part.measurement)
        {
            return Err(DocumentError::invalid(
                format!("the GSI file cannot join the campaign's protocol: {e}"),
                vec![Location::at_pointer(e.to_string(), "set_id")],
            )
            .into());
        }
        return Ok(part.inspection);
    }
    if !gsi.is_empty() {
        return Err(DocumentError::parameters(
            "set_id, station, time_s and single-face parameters apply to GSI files; a JSON \
             protocol or set-up carries them itself",
            Vec::new(),
        )
        .into());
    }
    if documents::is_setup(&bytes) {
        let setup = documents::parse_setup(&bytes)?;
        documents::check_setup(&setup, &net)?;
        check_sessions_against(storage, blobs, campaign, &setup, &net).await?;
        return Ok(documents::setup_inspection(&setup, version_id));
    }
    let protocol = documents::parse_protocol(&bytes)?;
    documents::check_points(&protocol, &net, &index)?;
    check_against_parts(storage, campaign, &protocol).await?;
    Ok(documents::protocol_inspection(&protocol, version_id))
}

/// A station's session file, split with the campaign's newest set-up.
#[allow(clippy::too_many_arguments)]
async fn inspect_session(
    storage: &dyn Storage,
    blobs: &BlobStore,
    campaign: &Campaign,
    bytes: &[u8],
    gsi: &GsiParams,
    station: &str,
    net: &crate::survey::Net,
    version_id: uuid::Uuid,
) -> Result<Inspection, InspectError> {
    if gsi.time_s.is_some() || gsi.single_face || gsi.single_face_targets.is_some() {
        return Err(DocumentError::parameters(
            "time_s and the single-face parameters name one set measurement (with set_id); a \
             session file's times are its time words and its faces its zenith angles",
            vec![Location::at_pointer("only with set_id", "time_s")],
        )
        .into());
    }
    let Some((setup_file, setup)) = newest_setup(storage, blobs, campaign).await? else {
        return Err(DocumentError::parameters(
            format!(
                "a GSI file without set_id is a station's whole session, read with the \
                 campaign's set-up, and campaign {} has none: upload the set-up (JSON) first, \
                 or name the set measurement with set_id",
                campaign.id
            ),
            vec![Location::at_pointer("no set-up", "set_id")],
        )
        .into());
    };
    let session = documents::read_session_file(bytes, &setup, station, net, "")?;
    check_session_on_stops(storage, campaign, &setup, &session).await?;
    Ok(documents::session_inspection(
        bytes, &session, &setup, setup_file, version_id,
    ))
}

/// With a navigation of the campaign's recording stored, the session's sets must find
/// their stops now (too many sets for the stops, a set between two stops): refused at the
/// upload with the lines and times, not later by the evaluation. Without one, or when the
/// recording's travels do not give runs (the evaluation reports that), nothing is checked.
async fn check_session_on_stops(
    storage: &dyn Storage,
    campaign: &Campaign,
    setup: &crate::survey::setup::CampaignSetup,
    session: &crate::survey::gsi_session::GsiSession,
) -> Result<(), InspectError> {
    let facts = storage.campaign_facts(campaign.id).await?;
    let Some(navigation) = facts.navigations.last() else {
        return Ok(());
    };
    let record = match storage.navigation(navigation.id).await {
        Ok(record) => record,
        // An unreadable navigation is the evaluation's to report.
        Err(StorageError::Corrupt { .. }) => return Ok(()),
        Err(e) => return Err(e.into()),
    };
    let Ok(stops) = shaft_stops(&record.solution) else {
        return Ok(());
    };
    let which = setup
        .end_of(&session.station)
        .expect("the session was read at a station of the set-up");
    let input = SessionInput {
        source: "the upload".to_owned(),
        sha256: String::new(),
        session: session.clone(),
    };
    station_sets(setup, which, std::slice::from_ref(&input), &stops).map_err(|e| {
        DocumentError::invalid(
            format!(
                "the session's sets do not fit the stops of navigation {} of the campaign's \
                 recording: {e}",
                record.id
            ),
            vec![Location::at_pointer(e.to_string(), "station")],
        )
    })?;
    Ok(())
}

/// A new set-up must read every session file the campaign has (the evaluation reads them
/// with it): an instrument name it no longer gives a role is refused here, naming the
/// file and the line.
async fn check_sessions_against(
    storage: &dyn Storage,
    blobs: &BlobStore,
    campaign: &Campaign,
    setup: &crate::survey::setup::CampaignSetup,
    net: &crate::survey::Net,
) -> Result<(), InspectError> {
    let facts = storage.campaign_facts(campaign.id).await?;
    for id in workflow::inputs::newest_session_files(&facts) {
        let file = storage.file(id).await?;
        let station = facts
            .files
            .iter()
            .find(|f| f.id == id)
            .and_then(|f| f.session_station.clone())
            .unwrap_or_default();
        let bytes = read_blob(blobs, &file.sha256).await?;
        let name = format!(
            "file {} ({}) ",
            file.id,
            file.filename.as_deref().unwrap_or("without name")
        );
        documents::read_session_file(&bytes, setup, &station, net, &name).map_err(|e| {
            DocumentError::invalid(
                format!("the set-up does not read the campaign's session files: {e}"),
                e.locations,
            )
        })?;
    }
    Ok(())
}

/// A JSON protocol that carries, with readings, a set measurement the campaign has a GSI
/// part for is a duplicate by the rule of [`crate::survey::set_parts`]: refused here, at
/// the set measurement's id, rather than when the campaign is evaluated.
async fn check_against_parts(
    storage: &dyn Storage,
    campaign: &Campaign,
    protocol: &Protocol,
) -> Result<(), InspectError> {
    let facts = storage.campaign_facts(campaign.id).await?;
    let parts: std::collections::BTreeSet<&str> = facts
        .files
        .iter()
        .filter(|f| f.detected_format.is_some_and(FileFormat::is_gsi))
        .filter_map(|f| f.set_measurement_id.as_deref())
        .collect();
    let duplicates: Vec<Location> = protocol
        .set_measurements
        .iter()
        .enumerate()
        .filter(|(_, m)| !m.readings.is_empty() && parts.contains(m.id.as_str()))
        .map(|(i, m)| {
            let e = SetPartError::Duplicate { id: m.id.clone() };
            Location::at_pointer(
                format!("{e} (the campaign has a GSI file for it)"),
                format!("/set_measurements/{i}/id"),
            )
        })
        .collect();
    if duplicates.is_empty() {
        return Ok(());
    }
    Err(DocumentError::invalid(
        format!(
            "the protocol carries {} set measurement(s) with readings that the campaign has              GSI files for",
            duplicates.len()
        ),
        duplicates,
    )
    .into())
}

async fn read_blob(blobs: &BlobStore, sha256: &str) -> Result<Vec<u8>, InspectError> {
    let path = blobs.local_path(sha256).await.map_err(|e| {
        InspectError::Io(anyhow::Error::new(e).context("getting a stored document of the campaign"))
    })?;
    tokio::fs::read(&path).await.map_err(|e| {
        InspectError::Io(anyhow::Error::new(e).context("reading a stored document of the campaign"))
    })
}

/// The campaign's newest JSON protocol, which a GSI part joins.
async fn newest_protocol(
    storage: &dyn Storage,
    blobs: &BlobStore,
    campaign: &Campaign,
) -> Result<Option<Protocol>, InspectError> {
    let facts = storage.campaign_facts(campaign.id).await?;
    let Some(id) = workflow::inputs::newest_protocol(&facts) else {
        return Ok(None);
    };
    let bytes = read_blob(blobs, &storage.file(id).await?.sha256).await?;
    // It was checked when it was uploaded.
    let protocol = documents::parse_protocol(&bytes)
        .map_err(|e| InspectError::Storage(StorageError::corrupt("stored protocol", e)))?;
    Ok(Some(protocol))
}

/// The campaign's newest set-up and its file's id, which a session file is read with.
async fn newest_setup(
    storage: &dyn Storage,
    blobs: &BlobStore,
    campaign: &Campaign,
) -> Result<Option<(uuid::Uuid, crate::survey::setup::CampaignSetup)>, InspectError> {
    let facts = storage.campaign_facts(campaign.id).await?;
    let Some(id) = workflow::inputs::newest_setup(&facts) else {
        return Ok(None);
    };
    let bytes = read_blob(blobs, &storage.file(id).await?.sha256).await?;
    let setup = documents::parse_setup(&bytes)
        .map_err(|e| InspectError::Storage(StorageError::corrupt("stored set-up", e)))?;
    Ok(Some((id, setup)))
}

/// Refuses a recording that cannot be one: a header (or a recognised start) but no
/// samples. Only the first record is read, on a blocking thread: a recording that does
/// not open, or whose first record is bad, is accepted and its decode job records why
/// (with the byte offset), as for any other decoding error.
pub async fn check_recording(
    received: &Received,
    format: Option<ImuFormat>,
) -> Result<(), InspectError> {
    let path = received.path().to_owned();
    let empty = tokio::task::spawn_blocking(move || -> Option<u64> {
        let file = std::fs::File::open(&path).ok()?;
        let options = DecodeOptions {
            format,
            nominal_rate_hz: None,
            xio_layout: None,
        };
        let mut decoder = ImuDecoder::open(std::io::BufReader::new(file), &options).ok()?;
        match decoder.next_record() {
            None => Some(decoder.bytes_consumed()),
            Some(_) => None,
        }
    })
    .await
    .map_err(|e| InspectError::Io(anyhow::anyhow!("checking a recording panicked: {e}")))?;
    match empty {
        None => Ok(()),
        Some(header_end) => Err(DocumentError::invalid(
            format!(
                "the recording has a header but no samples: it ends at byte {header_end}, where \
                 the first record should start"
            ),
            vec![Location {
                message: "no samples after the header".to_owned(),
                byte_offset: Some(header_end),
                record_index: Some(0),
                ..Location::default()
            }],
        )
        .into()),
    }
}

/// Whether a recording uploaded again with `format` is decoded again: its analysis is
/// finished and was not made with that format (a recording misdetected, or named with the
/// wrong format the first time).
pub fn decodes_again(record: &FileRecord, format: ImuFormat) -> bool {
    record.kind == FileKind::Imu
        && record.analysis_state != AnalysisState::Pending
        && (record.analysis_state == AnalysisState::Invalid
            || record.detected_format != Some(FileFormat::Imu(format)))
}
