//! Net lineages and versions, and the re-evaluations a revision enqueues.

use super::files::evaluation_inputs;
use super::jobs::insert_job;
use super::rows::{LineageRow, NetVersionRow};
use super::{
    Result, SqliteStorage, StorageError, conflict_on_unique, json, opt_uuid, to_json_text, uuid,
};
use crate::service::jobs::{EvaluateJob, JobKind, Trigger};
use crate::service::storage::{
    EvaluationInputs, HeadingSource, NetLineage, NetPlacement, NetVersionRecord, NetVersionSummary,
    NewJob, NewNetVersion, PublishedNetVersion, ReevaluationPolicy, SetMeasurementFile,
};
use crate::service::time::to_millis;
use sqlx::SqliteConnection;
use uuid::Uuid;

macro_rules! select_versions {
    ($tail:literal) => {
        concat!(
            "SELECT v.id, v.lineage_id, l.name AS lineage_name, v.revision, v.name, \
             v.description, v.supersedes_id, \
             (SELECT s.id FROM net_versions s WHERE s.supersedes_id = v.id) AS superseded_by_id, \
             v.point_count, v.points_sha256, v.created_at, v.created_by \
             FROM net_versions v JOIN net_lineages l ON l.id = v.lineage_id ",
            $tail
        )
    };
}

macro_rules! select_lineages {
    ($tail:literal) => {
        concat!(
            "SELECT l.id, l.name, l.created_at, \
             (SELECT v.id FROM net_versions v WHERE v.lineage_id = l.id \
              ORDER BY v.revision DESC LIMIT 1) AS head_version_id, \
             (SELECT COUNT(*) FROM net_versions v WHERE v.lineage_id = l.id) AS version_count \
             FROM net_lineages l ",
            $tail
        )
    };
}

impl SqliteStorage {
    pub(super) async fn publish_net_version_impl(
        &self,
        version: &NewNetVersion,
        policy: &ReevaluationPolicy,
    ) -> Result<PublishedNetVersion> {
        // Serialised before the write lock is taken.
        let points = to_json_text(&version.points);
        let mut tx = self.write_tx().await?;
        let created_at = to_millis(version.created_at);
        let (lineage_id, revision, supersedes) = match &version.placement {
            NetPlacement::NewLineage { name } => {
                let lineage_id = Uuid::now_v7();
                sqlx::query("INSERT INTO net_lineages (id, name, created_at) VALUES ($1, $2, $3)")
                    .bind(lineage_id.to_string())
                    .bind(name)
                    .bind(created_at)
                    .execute(&mut *tx)
                    .await
                    .map_err(|e| {
                        conflict_on_unique(e, || {
                            format!(
                                "a net lineage named {name:?} exists already; to revise it, \
                                 publish a version that supersedes its newest version"
                            )
                        })
                    })?;
                (lineage_id, 1, None)
            }
            NetPlacement::Supersedes { version_id } => {
                let row: Option<(String, i64, Option<String>)> = sqlx::query_as(
                    "SELECT v.lineage_id, v.revision, \
                     (SELECT s.id FROM net_versions s WHERE s.supersedes_id = v.id) \
                     FROM net_versions v WHERE v.id = $1",
                )
                .bind(version_id.to_string())
                .fetch_optional(&mut *tx)
                .await?;
                let Some((lineage_id, revision, superseded_by)) = row else {
                    return Err(StorageError::not_found("net version", version_id));
                };
                if let Some(newer) = superseded_by {
                    return Err(StorageError::Conflict(format!(
                        "net version {version_id} is already superseded by {newer}; a revision \
                         must supersede the newest version of its lineage"
                    )));
                }
                (
                    uuid(&lineage_id, "net_versions.lineage_id")?,
                    revision + 1,
                    Some(*version_id),
                )
            }
        };

        sqlx::query(
            "INSERT INTO net_versions (id, lineage_id, revision, name, description, supersedes_id, \
             points, point_count, points_sha256, created_at, created_by) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11)",
        )
        .bind(version.id.to_string())
        .bind(lineage_id.to_string())
        .bind(revision)
        .bind(&version.name)
        .bind(&version.description)
        .bind(supersedes.map(|s| s.to_string()))
        .bind(&points)
        .bind(version.point_count)
        .bind(&version.points_sha256)
        .bind(created_at)
        .bind(&version.created_by)
        .execute(&mut *tx)
        .await
        .map_err(|e| {
            conflict_on_unique(e, || {
                format!(
                    "the lineage already has a version named {:?} (or this version was \
                     superseded concurrently)",
                    version.name
                )
            })
        })?;

        let mut reevaluation_job_ids = Vec::new();
        if let Some(superseded) = supersedes {
            let campaigns: Vec<(String,)> = sqlx::query_as(
                "SELECT id FROM campaigns WHERE net_lineage_id = $1 ORDER BY created_at, id",
            )
            .bind(lineage_id.to_string())
            .fetch_all(&mut *tx)
            .await?;
            for (campaign_id,) in campaigns {
                let campaign_id = uuid(&campaign_id, "campaigns.id")?;
                let Some((inputs, parameters)) =
                    reevaluation_inputs(&mut tx, campaign_id, policy).await?
                else {
                    continue; // Nothing to evaluate before a protocol is uploaded.
                };
                let payload = EvaluateJob {
                    campaign_id,
                    net_version_id: version.id,
                    protocol_file_id: inputs.protocol_file_id,
                    attitude_file_id: inputs.attitude_file_id,
                    navigation_id: inputs.navigation_id,
                    set_measurement_file_ids: inputs.set_measurement_file_ids,
                    parameters,
                    trigger: Trigger::NetRevision {
                        net_version_id: version.id,
                        supersedes_net_version_id: superseded,
                    },
                };
                let job = NewJob {
                    id: Uuid::now_v7(),
                    kind: JobKind::Evaluate,
                    payload: serde_json::to_value(&payload)
                        .map_err(|e| StorageError::corrupt("job payload", e))?,
                    max_attempts: policy.max_attempts,
                    idempotency_key: Some(format!(
                        "net-revision:{}:campaign:{campaign_id}",
                        version.id
                    )),
                    request_sha256: None,
                    campaign_id: Some(campaign_id),
                    file_id: None,
                    created_by: format!("net revision {:?}", version.name),
                    created_at: version.created_at,
                };
                insert_job(&mut tx, &job).await?;
                reevaluation_job_ids.push(job.id);
            }
        }
        let record = fetch_version(&mut tx, version.id).await?;
        tx.commit().await?;
        Ok(PublishedNetVersion {
            version: record,
            reevaluation_job_ids,
        })
    }

    pub(super) async fn net_version_impl(&self, id: Uuid) -> Result<NetVersionRecord> {
        let mut conn = self.pool.acquire().await?;
        fetch_version(&mut conn, id).await
    }

    pub(super) async fn list_net_versions_impl(
        &self,
        lineage_id: Option<Uuid>,
    ) -> Result<Vec<NetVersionSummary>> {
        let rows: Vec<NetVersionRow> = match lineage_id {
            Some(lineage) => {
                sqlx::query_as(select_versions!(
                    "WHERE v.lineage_id = $1 ORDER BY v.revision"
                ))
                .bind(lineage.to_string())
                .fetch_all(&self.pool)
                .await?
            }
            None => {
                sqlx::query_as(select_versions!("ORDER BY l.name, v.revision"))
                    .fetch_all(&self.pool)
                    .await?
            }
        };
        rows.into_iter().map(TryInto::try_into).collect()
    }

    pub(super) async fn net_lineage_impl(&self, id: Uuid) -> Result<NetLineage> {
        let row: Option<LineageRow> = sqlx::query_as(select_lineages!("WHERE l.id = $1"))
            .bind(id.to_string())
            .fetch_optional(&self.pool)
            .await?;
        row.ok_or_else(|| StorageError::not_found("net lineage", id))?
            .try_into()
    }

    pub(super) async fn list_net_lineages_impl(&self) -> Result<Vec<NetLineage>> {
        let rows: Vec<LineageRow> = sqlx::query_as(select_lineages!("ORDER BY l.name"))
            .fetch_all(&self.pool)
            .await?;
        rows.into_iter().map(TryInto::try_into).collect()
    }
}

async fn fetch_version(conn: &mut SqliteConnection, id: Uuid) -> Result<NetVersionRecord> {
    let row: Option<NetVersionRow> = sqlx::query_as(select_versions!("WHERE v.id = $1"))
        .bind(id.to_string())
        .fetch_optional(&mut *conn)
        .await?;
    let summary: NetVersionSummary = row
        .ok_or_else(|| StorageError::not_found("net version", id))?
        .try_into()?;
    let (points,): (String,) = sqlx::query_as("SELECT points FROM net_versions WHERE id = $1")
        .bind(id.to_string())
        .fetch_one(&mut *conn)
        .await?;
    Ok(NetVersionRecord {
        summary,
        points: json(&points, "net_versions.points")?,
    })
}

/// The inputs a re-evaluation of `campaign_id` reuses: those of its newest evaluation, so
/// that only the net changes; or, if it was never evaluated, its default inputs with the
/// default parameters. `None` without a protocol.
async fn reevaluation_inputs(
    conn: &mut SqliteConnection,
    campaign_id: Uuid,
    policy: &ReevaluationPolicy,
) -> Result<Option<(EvaluationInputs, serde_json::Value)>> {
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
    .bind(campaign_id.to_string())
    .fetch_optional(&mut *conn)
    .await?;
    if let Some((protocol, source, heading_file, parameters, set_files, navigation)) = newest {
        // The stored navigation is reused as it is: the net does not enter it.
        let navigation_id = match HeadingSource::parse(&source) {
            Some(HeadingSource::Navigation) => opt_uuid(navigation, "evaluations.navigation_id")?,
            _ => None,
        };
        let attitude = match HeadingSource::parse(&source) {
            Some(HeadingSource::AttitudeFile) => {
                opt_uuid(heading_file, "evaluations.heading_file_id")?
            }
            _ => None,
        };
        let set_files: Vec<SetMeasurementFile> = serde_json::from_str(&set_files)
            .map_err(|e| StorageError::corrupt("evaluations.set_measurement_files", e))?;
        let inputs = EvaluationInputs {
            protocol_file_id: uuid(&protocol, "evaluations.protocol_file_id")?,
            attitude_file_id: attitude,
            navigation_id,
            set_measurement_file_ids: set_files.into_iter().map(|f| f.file_id).collect(),
        };
        return Ok(Some((inputs, json(&parameters, "evaluations.parameters")?)));
    }
    Ok(evaluation_inputs(conn, campaign_id)
        .await?
        .map(|inputs| (inputs, policy.default_parameters.clone())))
}
