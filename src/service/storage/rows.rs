//! Rows as both backends return them, and their conversion into records; the few
//! helpers that encode records into columns. A value that does not parse back is reported
//! as [`StorageError::Corrupt`], naming the column.
//!
//! Both schemas store the same column types (TEXT ids and JSON documents, BIGINT
//! milliseconds, DOUBLE PRECISION, BOOLEAN), so each row is decoded and typed once here,
//! whichever database it came from: `sqlx::FromRow` is derived generically over the row.

use crate::service::storage::{
    AnalysisState, Campaign, EvaluationRecord, FileAnalysis, FileFormat, FileKind, FileRecord,
    HeadPosition, HeadingProvenance, HeadingSource, Job, JobError, JobKind, JobPayload,
    NavigationProvenance, NavigationRecord, NetLineage, NetSelection, NetVersionSummary, Progress,
    Provenance, Result, StorageError, Stored, TokenRecord,
};
use crate::service::time::from_millis;
use uuid::Uuid;

/// Parses a stored UUID.
pub(crate) fn uuid(text: &str, what: &'static str) -> Result<Uuid> {
    Uuid::parse_str(text).map_err(|e| StorageError::corrupt(what, format!("{text:?}: {e}")))
}

pub(crate) fn opt_uuid(text: Option<String>, what: &'static str) -> Result<Option<Uuid>> {
    text.map(|t| uuid(&t, what)).transpose()
}

/// Parses a stored JSON column into its record type; `what` names the column.
pub(crate) fn json<T: serde::de::DeserializeOwned>(text: &str, what: &'static str) -> Result<T> {
    serde_json::from_str(text).map_err(|e| StorageError::corrupt(what, e))
}

/// Reads a stored JSON document that may be of an older shape (see [`Stored`]).
pub(crate) fn stored<T: serde::de::DeserializeOwned>(
    text: &str,
    what: &'static str,
) -> Result<Stored<T>> {
    Stored::from_json(text).map_err(|e| StorageError::corrupt(what, e))
}

pub(crate) fn to_json_text(value: &impl serde::Serialize) -> String {
    // Serialising our own record types to JSON cannot fail: no maps with non-string keys.
    serde_json::to_string(value).expect("records serialise to JSON")
}

/// Turns a unique-constraint violation into a [`StorageError::Conflict`] with `message`
/// (sqlx tells it apart the same way on each database).
pub(crate) fn conflict_on_unique(
    error: sqlx::Error,
    message: impl FnOnce() -> String,
) -> StorageError {
    match &error {
        sqlx::Error::Database(db) if db.is_unique_violation() => StorageError::Conflict(message()),
        _ => StorageError::Database(error),
    }
}

#[derive(sqlx::FromRow)]
pub(crate) struct TokenRow {
    id: String,
    name: String,
    role: String,
    created_at: i64,
    created_by: String,
    revoked_at: Option<i64>,
}

impl TryFrom<TokenRow> for TokenRecord {
    type Error = StorageError;

    fn try_from(row: TokenRow) -> Result<Self> {
        Ok(TokenRecord {
            id: uuid(&row.id, "tokens.id")?,
            name: row.name,
            role: row
                .role
                .parse()
                .map_err(|e| StorageError::corrupt("tokens.role", e))?,
            created_at: from_millis(row.created_at),
            created_by: row.created_by,
            revoked_at: row.revoked_at.map(from_millis),
        })
    }
}

#[derive(sqlx::FromRow)]
pub(crate) struct LineageRow {
    id: String,
    name: String,
    created_at: i64,
    head_version_id: String,
    version_count: i64,
}

impl TryFrom<LineageRow> for NetLineage {
    type Error = StorageError;

    fn try_from(row: LineageRow) -> Result<Self> {
        Ok(NetLineage {
            id: uuid(&row.id, "net_lineages.id")?,
            name: row.name,
            created_at: from_millis(row.created_at),
            head_version_id: uuid(&row.head_version_id, "net_versions.id")?,
            version_count: row.version_count,
        })
    }
}

#[derive(sqlx::FromRow)]
pub(crate) struct NetVersionRow {
    id: String,
    lineage_id: String,
    lineage_name: String,
    revision: i64,
    name: String,
    description: String,
    supersedes_id: Option<String>,
    superseded_by_id: Option<String>,
    point_count: i64,
    points_sha256: String,
    created_at: i64,
    created_by: String,
}

impl TryFrom<NetVersionRow> for NetVersionSummary {
    type Error = StorageError;

    fn try_from(row: NetVersionRow) -> Result<Self> {
        Ok(NetVersionSummary {
            id: uuid(&row.id, "net_versions.id")?,
            lineage_id: uuid(&row.lineage_id, "net_versions.lineage_id")?,
            lineage_name: row.lineage_name,
            revision: row.revision,
            name: row.name,
            description: row.description,
            supersedes_id: opt_uuid(row.supersedes_id, "net_versions.supersedes_id")?,
            superseded_by_id: opt_uuid(row.superseded_by_id, "net_versions.id")?,
            point_count: row.point_count,
            points_sha256: row.points_sha256,
            created_at: from_millis(row.created_at),
            created_by: row.created_by,
        })
    }
}

#[derive(sqlx::FromRow)]
pub(crate) struct CampaignRow {
    id: String,
    name: String,
    site: String,
    description: String,
    head_latitude_deg: f64,
    head_longitude_deg: f64,
    head_height_m: f64,
    net_lineage_id: Option<String>,
    net_version_id: Option<String>,
    navigation: String,
    navigation_revision: i64,
    created_at: i64,
    created_by: String,
    archived_at: Option<i64>,
    archived_by: Option<String>,
}

impl TryFrom<CampaignRow> for Campaign {
    type Error = StorageError;

    fn try_from(row: CampaignRow) -> Result<Self> {
        let net = match (row.net_lineage_id, row.net_version_id) {
            (Some(lineage), None) => {
                NetSelection::Lineage(uuid(&lineage, "campaigns.net_lineage_id")?)
            }
            (None, Some(version)) => {
                NetSelection::Version(uuid(&version, "campaigns.net_version_id")?)
            }
            _ => {
                return Err(StorageError::corrupt(
                    "campaigns.net_lineage_id",
                    "exactly one of lineage and version must be set",
                ));
            }
        };
        Ok(Campaign {
            id: uuid(&row.id, "campaigns.id")?,
            name: row.name,
            site: row.site,
            description: row.description,
            head_position: HeadPosition {
                latitude_deg: row.head_latitude_deg,
                longitude_deg: row.head_longitude_deg,
                height_m: row.head_height_m,
            },
            net,
            navigation: serde_json::from_str(&row.navigation)
                .map_err(|e| StorageError::corrupt("campaigns.navigation", e))?,
            navigation_revision: row.navigation_revision,
            created_at: from_millis(row.created_at),
            created_by: row.created_by,
            archived_at: row.archived_at.map(from_millis),
            archived_by: row.archived_by,
        })
    }
}

#[derive(sqlx::FromRow)]
pub(crate) struct FileRow {
    id: String,
    campaign_id: String,
    kind: String,
    filename: Option<String>,
    media_type: String,
    size_bytes: i64,
    sha256: String,
    detected_format: Option<String>,
    analysis_state: String,
    analysis: Option<String>,
    uploaded_at: i64,
    uploaded_by: String,
    retired_at: Option<i64>,
    retired_by: Option<String>,
}

/// A stored format name.
pub(crate) fn file_format(name: Option<&str>) -> Result<Option<FileFormat>> {
    name.map(|n| {
        FileFormat::from_name(n).ok_or_else(|| StorageError::corrupt("files.detected_format", n))
    })
    .transpose()
}

/// A stored analysis, read as the variant of the file's kind, state and format.
pub(crate) fn file_analysis(
    text: &str,
    kind: FileKind,
    state: AnalysisState,
    format: Option<FileFormat>,
) -> Result<Stored<FileAnalysis>> {
    Stored::from_json_with(text, |json| {
        FileAnalysis::from_json(kind, state, format, json)
    })
    .map_err(|e| StorageError::corrupt("files.analysis", e))
}

impl TryFrom<FileRow> for FileRecord {
    type Error = StorageError;

    fn try_from(row: FileRow) -> Result<Self> {
        let kind = row
            .kind
            .parse::<FileKind>()
            .map_err(|e| StorageError::corrupt("files.kind", e))?;
        let analysis_state = AnalysisState::parse(&row.analysis_state)
            .ok_or_else(|| StorageError::corrupt("files.analysis_state", &row.analysis_state))?;
        let detected_format = file_format(row.detected_format.as_deref())?;
        Ok(FileRecord {
            id: uuid(&row.id, "files.id")?,
            campaign_id: uuid(&row.campaign_id, "files.campaign_id")?,
            kind,
            filename: row.filename,
            media_type: row.media_type,
            size_bytes: row.size_bytes,
            sha256: row.sha256,
            detected_format,
            analysis_state,
            analysis: row
                .analysis
                .map(|a| file_analysis(&a, kind, analysis_state, detected_format))
                .transpose()?,
            uploaded_at: from_millis(row.uploaded_at),
            uploaded_by: row.uploaded_by,
            retired_at: row.retired_at.map(from_millis),
            retired_by: row.retired_by,
        })
    }
}

#[derive(sqlx::FromRow)]
pub(crate) struct JobRow {
    id: String,
    kind: String,
    payload: String,
    state: String,
    attempts: i64,
    max_attempts: i64,
    run_after: i64,
    lease_expires_at: Option<i64>,
    cancel_requested: bool,
    progress_fraction: f64,
    progress_message: String,
    last_error: Option<String>,
    idempotency_key: Option<String>,
    campaign_id: Option<String>,
    file_id: Option<String>,
    evaluation_id: Option<String>,
    created_by: String,
    created_at: i64,
    updated_at: i64,
    started_at: Option<i64>,
    finished_at: Option<i64>,
}

impl TryFrom<JobRow> for Job {
    type Error = StorageError;

    fn try_from(row: JobRow) -> Result<Self> {
        let error = match row.last_error {
            Some(text) => Some(
                serde_json::from_str::<JobError>(&text)
                    .map_err(|e| StorageError::corrupt("jobs.last_error", e))?,
            ),
            None => None,
        };
        let kind: JobKind = row
            .kind
            .parse()
            .map_err(|e| StorageError::corrupt("jobs.kind", e))?;
        let payload = JobPayload::from_json(kind, &row.payload)
            .map_err(|e| StorageError::corrupt("jobs.payload", e))?;
        Ok(Job {
            id: uuid(&row.id, "jobs.id")?,
            kind,
            state: row
                .state
                .parse()
                .map_err(|e| StorageError::corrupt("jobs.state", e))?,
            attempts: row.attempts,
            max_attempts: row.max_attempts,
            progress: Progress {
                fraction: row.progress_fraction,
                message: row.progress_message,
            },
            cancel_requested: row.cancel_requested,
            error,
            campaign_id: opt_uuid(row.campaign_id, "jobs.campaign_id")?,
            file_id: opt_uuid(row.file_id, "jobs.file_id")?,
            evaluation_id: opt_uuid(row.evaluation_id, "evaluations.id")?,
            payload,
            idempotency_key: row.idempotency_key,
            created_by: row.created_by,
            created_at: from_millis(row.created_at),
            updated_at: from_millis(row.updated_at),
            run_after: from_millis(row.run_after),
            started_at: row.started_at.map(from_millis),
            finished_at: row.finished_at.map(from_millis),
            lease_expires_at: row.lease_expires_at.map(from_millis),
        })
    }
}

#[derive(sqlx::FromRow)]
pub(crate) struct EvaluationRow {
    id: String,
    campaign_id: String,
    job_id: String,
    sequence: i64,
    supersedes_id: Option<String>,
    superseded_by_id: Option<String>,
    net_version_id: String,
    net_version_name: String,
    protocol_file_id: String,
    protocol_sha256: String,
    set_measurement_files: String,
    heading_source: String,
    heading_file_id: Option<String>,
    heading_sha256: String,
    parameters: String,
    software_version: String,
    trigger: String,
    result: String,
    changes: Option<String>,
    created_at: i64,
    navigation_id: Option<String>,
    navigation_report: Option<String>,
    navigation_cache_key: Option<String>,
    navigation_imu_file_id: Option<String>,
    navigation_imu_sha256: Option<String>,
}

impl TryFrom<EvaluationRow> for EvaluationRecord {
    type Error = StorageError;

    fn try_from(row: EvaluationRow) -> Result<Self> {
        let trigger = serde_json::from_str(&row.trigger)
            .map_err(|e| StorageError::corrupt("evaluations.trigger", e))?;
        let navigation = match (
            row.navigation_id,
            row.navigation_cache_key,
            row.navigation_imu_file_id,
            row.navigation_imu_sha256,
        ) {
            (None, ..) => None,
            (Some(id), Some(cache_key), Some(file), Some(imu_sha256)) => {
                Some(NavigationProvenance {
                    navigation_id: uuid(&id, "evaluations.navigation_id")?,
                    cache_key,
                    imu_file_id: uuid(&file, "navigations.imu_file_id")?,
                    imu_sha256,
                })
            }
            (Some(id), ..) => {
                return Err(StorageError::corrupt(
                    "evaluations.navigation_id",
                    format!("navigation {id} does not exist"),
                ));
            }
        };
        Ok(EvaluationRecord {
            id: uuid(&row.id, "evaluations.id")?,
            campaign_id: uuid(&row.campaign_id, "evaluations.campaign_id")?,
            job_id: uuid(&row.job_id, "evaluations.job_id")?,
            sequence: row.sequence,
            provenance: Provenance {
                net_version_id: uuid(&row.net_version_id, "evaluations.net_version_id")?,
                net_version_name: row.net_version_name,
                protocol_file_id: uuid(&row.protocol_file_id, "evaluations.protocol_file_id")?,
                protocol_sha256: row.protocol_sha256,
                set_measurement_files: serde_json::from_str(&row.set_measurement_files)
                    .map_err(|e| StorageError::corrupt("evaluations.set_measurement_files", e))?,
                heading: HeadingProvenance {
                    source: HeadingSource::parse(&row.heading_source).ok_or_else(|| {
                        StorageError::corrupt("evaluations.heading_source", &row.heading_source)
                    })?,
                    file_id: opt_uuid(row.heading_file_id, "evaluations.heading_file_id")?,
                    sha256: row.heading_sha256,
                },
                navigation,
                parameters: json(&row.parameters, "evaluations.parameters")?,
                software_version: row.software_version,
                trigger,
                supersedes_evaluation_id: opt_uuid(row.supersedes_id, "evaluations.supersedes_id")?,
            },
            superseded_by_id: opt_uuid(row.superseded_by_id, "evaluations.id")?,
            result: stored(&row.result, "evaluations.result")?,
            changes: row
                .changes
                .map(|c| stored(&c, "evaluations.changes"))
                .transpose()?,
            navigation_report: row
                .navigation_report
                .map(|r| stored(&r, "evaluations.navigation_report"))
                .transpose()?,
            created_at: from_millis(row.created_at),
        })
    }
}

#[derive(sqlx::FromRow)]
pub(crate) struct NavigationRow {
    id: String,
    cache_key: String,
    imu_file_id: String,
    imu_sha256: String,
    job_id: String,
    parameters: String,
    software_version: String,
    sample_count: i64,
    stops: String,
    solution: String,
    created_at: i64,
    unreadable: Option<String>,
}

impl TryFrom<NavigationRow> for NavigationRecord {
    type Error = StorageError;

    fn try_from(row: NavigationRow) -> Result<Self> {
        if let Some(reason) = row.unreadable {
            return Err(StorageError::corrupt(
                "navigations.solution",
                format!("navigation {} was taken out of the cache: {reason}", row.id),
            ));
        }
        Ok(NavigationRecord {
            id: uuid(&row.id, "navigations.id")?,
            cache_key: row.cache_key,
            imu_file_id: uuid(&row.imu_file_id, "navigations.imu_file_id")?,
            imu_sha256: row.imu_sha256,
            job_id: uuid(&row.job_id, "navigations.job_id")?,
            parameters: serde_json::from_str(&row.parameters)
                .map_err(|e| StorageError::corrupt("navigations.parameters", e))?,
            software_version: row.software_version,
            sample_count: u64::try_from(row.sample_count)
                .map_err(|e| StorageError::corrupt("navigations.sample_count", e))?,
            stops: serde_json::from_str(&row.stops)
                .map_err(|e| StorageError::corrupt("navigations.stops", e))?,
            solution: serde_json::from_str(&row.solution)
                .map_err(|e| StorageError::corrupt("navigations.solution", e))?,
            created_at: from_millis(row.created_at),
        })
    }
}
