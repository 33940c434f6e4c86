//! Evaluations: inserted once, never updated.

use super::Conn;
use super::rows::EvaluationRow;
use super::{Result, StorageError, Store, to_json_text};
use crate::service::storage::{EvaluationRecord, NewEvaluation, Trigger};
use crate::service::time::to_millis;
use uuid::Uuid;

macro_rules! select_evaluations {
    ($tail:literal) => {
        concat!(
            "SELECT e.id, e.campaign_id, e.job_id, e.sequence, e.supersedes_id, \
             (SELECT n.id FROM evaluations n WHERE n.supersedes_id = e.id) AS superseded_by_id, \
             e.net_version_id, e.net_version_name, e.protocol_file_id, e.protocol_sha256, \
             e.set_measurement_files, \
             e.heading_source, e.heading_file_id, e.heading_sha256, e.parameters, \
             e.software_version, e.trigger, e.result, e.changes, e.created_at, \
             e.navigation_id, e.navigation_report, n.cache_key AS navigation_cache_key, \
             n.imu_file_id AS navigation_imu_file_id, n.imu_sha256 AS navigation_imu_sha256 \
             FROM evaluations e LEFT JOIN navigations n ON n.id = e.navigation_id ",
            $tail
        )
    };
}

/// An evaluation's documents as the text the database stores, serialised before the write
/// transaction begins.
pub(super) struct EncodedEvaluation {
    set_measurement_files: String,
    parameters: String,
    trigger: String,
    result: String,
    changes: Option<String>,
    navigation_report: Option<String>,
}

impl EncodedEvaluation {
    pub(super) fn of(evaluation: &NewEvaluation) -> Self {
        let p = &evaluation.provenance;
        Self {
            set_measurement_files: to_json_text(&p.set_measurement_files),
            parameters: to_json_text(&p.parameters),
            trigger: to_json_text(&p.trigger),
            result: to_json_text(&evaluation.result),
            changes: evaluation.changes.as_ref().map(to_json_text),
            navigation_report: evaluation.navigation_report.as_ref().map(to_json_text),
        }
    }
}

/// Inserts the evaluation produced by `job_id`, in the caller's transaction. It must
/// supersede the campaign's newest evaluation as it is now, or
/// [`StorageError::StaleSupersedes`] is returned.
pub(super) async fn insert_evaluation(
    conn: &mut Conn,
    job_id: Uuid,
    evaluation: &NewEvaluation,
    encoded: &EncodedEvaluation,
) -> Result<()> {
    let newest: Option<(String, i64)> = sqlx::query_as(
        "SELECT id, sequence FROM evaluations WHERE campaign_id = $1 \
         ORDER BY sequence DESC LIMIT 1",
    )
    .bind(evaluation.campaign_id.to_string())
    .fetch_optional(&mut *conn)
    .await?;
    let expected = evaluation
        .provenance
        .supersedes_evaluation_id
        .map(|id| id.to_string());
    let (newest_id, newest_sequence) = newest.unzip();
    if newest_id != expected {
        return Err(StorageError::StaleSupersedes {
            campaign_id: evaluation.campaign_id,
        });
    }
    let p = &evaluation.provenance;
    let (trigger_kind, trigger_version) = match &p.trigger {
        Trigger::User { .. } => ("user", None),
        Trigger::NetRevision { net_version_id, .. } => {
            ("net_revision", Some(net_version_id.to_string()))
        }
    };
    sqlx::query(
        "INSERT INTO evaluations (id, campaign_id, job_id, sequence, supersedes_id, \
         net_version_id, net_version_name, protocol_file_id, protocol_sha256, \
         set_measurement_files, heading_source, heading_file_id, heading_sha256, parameters, \
         software_version, trigger_kind, trigger, trigger_net_version_id, result, changes, \
         created_at, navigation_id, navigation_report) \
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16, $17, \
         $18, $19, $20, $21, $22, $23)",
    )
    .bind(evaluation.id.to_string())
    .bind(evaluation.campaign_id.to_string())
    .bind(job_id.to_string())
    .bind(newest_sequence.unwrap_or(0) + 1)
    .bind(expected)
    .bind(p.net_version_id.to_string())
    .bind(&p.net_version_name)
    .bind(p.protocol_file_id.to_string())
    .bind(&p.protocol_sha256)
    .bind(&encoded.set_measurement_files)
    .bind(p.heading.source.as_str())
    .bind(p.heading.file_id.map(|f| f.to_string()))
    .bind(&p.heading.sha256)
    .bind(&encoded.parameters)
    .bind(&p.software_version)
    .bind(trigger_kind)
    .bind(&encoded.trigger)
    .bind(trigger_version)
    .bind(&encoded.result)
    .bind(&encoded.changes)
    .bind(to_millis(evaluation.created_at))
    .bind(p.navigation.as_ref().map(|n| n.navigation_id.to_string()))
    .bind(&encoded.navigation_report)
    .execute(&mut *conn)
    .await?;
    Ok(())
}

impl Store {
    pub(super) async fn evaluation_impl(&self, id: Uuid) -> Result<EvaluationRecord> {
        let row: Option<EvaluationRow> = sqlx::query_as(select_evaluations!("WHERE e.id = $1"))
            .bind(id.to_string())
            .fetch_optional(&self.pool)
            .await?;
        row.ok_or_else(|| StorageError::not_found("evaluation", id))?
            .try_into()
    }

    pub(super) async fn list_evaluations_impl(
        &self,
        campaign_id: Uuid,
    ) -> Result<Vec<EvaluationRecord>> {
        let rows: Vec<EvaluationRow> = sqlx::query_as(select_evaluations!(
            "WHERE e.campaign_id = $1 ORDER BY e.sequence"
        ))
        .bind(campaign_id.to_string())
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter().map(TryInto::try_into).collect()
    }

    pub(super) async fn newest_evaluation_impl(
        &self,
        campaign_id: Uuid,
    ) -> Result<Option<EvaluationRecord>> {
        let row: Option<EvaluationRow> = sqlx::query_as(select_evaluations!(
            "WHERE e.campaign_id = $1 ORDER BY e.sequence DESC LIMIT 1"
        ))
        .bind(campaign_id.to_string())
        .fetch_optional(&self.pool)
        .await?;
        row.map(TryInto::try_into).transpose()
    }
}
