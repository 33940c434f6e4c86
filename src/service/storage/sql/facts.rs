//! What a campaign holds ([`CampaignFacts`]), read in the caller's connection or
//! transaction for the workflow's rules.

use super::Conn;
use super::rows::{file_analysis, file_format};
use super::{Result, StorageError, json, opt_uuid, uuid};
use crate::service::storage::{
    AnalysisState, CampaignFacts, EvaluationFact, FileAnalysis, FileFact, FileKind, HeadingSource,
    NavigationFact, NetSelection, SetMeasurementFile,
};
use crate::service::time::from_millis;
use uuid::Uuid;

/// The facts of `campaign_id`; [`StorageError::NotFound`] without such a campaign.
pub(super) async fn campaign_facts(conn: &mut Conn, campaign_id: Uuid) -> Result<CampaignFacts> {
    let id = campaign_id.to_string();
    let campaign: Option<(Option<String>, Option<String>, Option<String>)> = sqlx::query_as(
        "SELECT c.net_version_id, c.net_lineage_id, \
         (SELECT v.id FROM net_versions v WHERE v.lineage_id = c.net_lineage_id \
          ORDER BY v.revision DESC LIMIT 1) \
         FROM campaigns c WHERE c.id = $1",
    )
    .bind(&id)
    .fetch_optional(&mut *conn)
    .await?;
    let Some((version, lineage, head)) = campaign else {
        return Err(StorageError::not_found("campaign", campaign_id));
    };
    let net = match (version, lineage) {
        (Some(version), None) => NetSelection::Version(uuid(&version, "campaigns.net_version_id")?),
        (None, Some(lineage)) => NetSelection::Lineage(uuid(&lineage, "campaigns.net_lineage_id")?),
        _ => {
            return Err(StorageError::corrupt(
                "campaigns.net_lineage_id",
                "exactly one of lineage and version must be set",
            ));
        }
    };

    type FileFactRow = (String, String, Option<String>, String, i64, Option<String>);
    // Only protocol files' analyses are read: a GSI file's names its set measurement.
    let files: Vec<FileFactRow> = sqlx::query_as(
        "SELECT id, kind, detected_format, analysis_state, uploaded_at, \
         CASE WHEN kind = 'protocol' THEN analysis END FROM files \
         WHERE campaign_id = $1 AND retired_at IS NULL ORDER BY uploaded_at, id",
    )
    .bind(&id)
    .fetch_all(&mut *conn)
    .await?;
    let files = files
        .into_iter()
        .map(
            |(id, kind, detected_format, state, uploaded_at, analysis)| {
                let kind = kind
                    .parse::<FileKind>()
                    .map_err(|e| StorageError::corrupt("files.kind", e))?;
                let analysis_state = AnalysisState::parse(&state)
                    .ok_or_else(|| StorageError::corrupt("files.analysis_state", &state))?;
                let detected_format = file_format(detected_format.as_deref())?;
                let analysis = match analysis {
                    Some(text) => {
                        Some(file_analysis(&text, kind, analysis_state, detected_format)?)
                    }
                    None => None,
                };
                let analysis = analysis.as_ref().and_then(|a| a.read());
                let set_measurement_id = analysis
                    .and_then(FileAnalysis::set_measurement)
                    .map(|a| a.set_measurement_id.clone());
                let session_station = analysis
                    .and_then(FileAnalysis::session)
                    .map(|a| a.station.clone());
                Ok(FileFact {
                    id: uuid(&id, "files.id")?,
                    kind,
                    detected_format,
                    analysis_state,
                    uploaded_at: from_millis(uploaded_at),
                    set_measurement_id,
                    session_station,
                })
            },
        )
        .collect::<Result<_>>()?;

    let navigations: Vec<(String, i64)> = sqlx::query_as(
        "SELECT n.id, n.created_at FROM navigations n \
         WHERE n.unreadable IS NULL \
         AND n.imu_file_id NOT IN (SELECT f.id FROM files f WHERE f.retired_at IS NOT NULL) \
         AND (n.imu_file_id IN (SELECT f.id FROM files f WHERE f.campaign_id = $1) \
              OR n.id IN (SELECT e.navigation_id FROM evaluations e WHERE e.campaign_id = $1)) \
         ORDER BY n.created_at, n.id",
    )
    .bind(&id)
    .fetch_all(&mut *conn)
    .await?;
    let navigations = navigations
        .into_iter()
        .map(|(id, created_at)| {
            Ok(NavigationFact {
                id: uuid(&id, "navigations.id")?,
                created_at: from_millis(created_at),
            })
        })
        .collect::<Result<_>>()?;

    type NewestRow = (
        String,
        String,
        Option<String>,
        String,
        String,
        Option<String>,
    );
    let newest: Option<NewestRow> = sqlx::query_as(
        "SELECT protocol_file_id, heading_source, heading_file_id, parameters, \
         set_measurement_files, navigation_id FROM evaluations \
         WHERE campaign_id = $1 ORDER BY sequence DESC LIMIT 1",
    )
    .bind(&id)
    .fetch_optional(&mut *conn)
    .await?;
    let newest_evaluation = newest
        .map(
            |(protocol, source, heading_file, parameters, set_files, navigation)| {
                let set_files: Vec<SetMeasurementFile> = serde_json::from_str(&set_files)
                    .map_err(|e| StorageError::corrupt("evaluations.set_measurement_files", e))?;
                Ok::<_, StorageError>(EvaluationFact {
                    protocol_file_id: uuid(&protocol, "evaluations.protocol_file_id")?,
                    heading_source: HeadingSource::parse(&source).ok_or_else(|| {
                        StorageError::corrupt("evaluations.heading_source", &source)
                    })?,
                    heading_file_id: opt_uuid(heading_file, "evaluations.heading_file_id")?,
                    navigation_id: opt_uuid(navigation, "evaluations.navigation_id")?,
                    set_measurement_file_ids: set_files.into_iter().map(|f| f.file_id).collect(),
                    parameters: json(&parameters, "evaluations.parameters")?,
                })
            },
        )
        .transpose()?;

    Ok(CampaignFacts {
        campaign_id,
        net,
        lineage_head: opt_uuid(head, "net_versions.id")?,
        files,
        navigations,
        newest_evaluation,
    })
}
