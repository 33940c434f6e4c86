//! Uploaded files' metadata (the bytes are in the blob store).

use super::jobs::insert_job;
use super::rows::FileRow;
use super::{Result, SqliteStorage, StorageError, json, opt_uuid, to_json_text, uuid};
use crate::imu::ImuFormat;
use crate::service::jobs::{DecodeJob, JobKind, NavigateJob};
use crate::service::storage::{
    EvaluationInputs, FileKind, FileRecord, FollowUp, GSI_8, GSI_16, JobError, NewFile, NewJob,
    PROTOCOL_JSON, Reconciled, StoredUpload, UploadFollowUp,
};
use crate::service::time::to_millis;
use sqlx::SqliteConnection;
use std::collections::{BTreeMap, HashSet};
use time::OffsetDateTime;
use uuid::Uuid;

/// The default inputs of a campaign's evaluation (see
/// [`Storage::evaluation_inputs`](crate::service::storage::Storage::evaluation_inputs)),
/// in the caller's connection or transaction.
pub(super) async fn evaluation_inputs(
    conn: &mut SqliteConnection,
    campaign_id: Uuid,
) -> Result<Option<EvaluationInputs>> {
    let protocol: Option<String> = sqlx::query_scalar(
        "SELECT id FROM files WHERE campaign_id = $1 AND kind = 'protocol' \
         AND detected_format = $2 ORDER BY uploaded_at DESC, id DESC LIMIT 1",
    )
    .bind(campaign_id.to_string())
    .bind(PROTOCOL_JSON)
    .fetch_optional(&mut *conn)
    .await?;
    let Some(protocol) = protocol else {
        return Ok(None);
    };
    let attitude: Option<(String, i64)> = sqlx::query_as(
        "SELECT id, uploaded_at FROM files WHERE campaign_id = $1 AND kind = 'attitude' \
         ORDER BY uploaded_at DESC, id DESC LIMIT 1",
    )
    .bind(campaign_id.to_string())
    .fetch_optional(&mut *conn)
    .await?;
    // Navigations of the campaign's recordings, or used by its evaluations (a navigation
    // found in the cache may have been computed from the same bytes in another campaign).
    let navigation: Option<(String, i64)> = sqlx::query_as(
        "SELECT n.id, n.created_at FROM navigations n \
         WHERE n.unreadable IS NULL \
         AND (n.imu_file_id IN (SELECT f.id FROM files f WHERE f.campaign_id = $1) \
              OR n.id IN (SELECT e.navigation_id FROM evaluations e WHERE e.campaign_id = $1)) \
         ORDER BY n.created_at DESC, n.id DESC LIMIT 1",
    )
    .bind(campaign_id.to_string())
    .fetch_optional(&mut *conn)
    .await?;
    // The heading input that became available last wins.
    let (attitude, navigation) = match (attitude, navigation) {
        (Some(a), Some(n)) if n.1 > a.1 => (None, Some(n.0)),
        (Some(a), _) => (Some(a.0), None),
        (None, n) => (None, n.map(|n| n.0)),
    };
    let gsi: Vec<(String, Option<String>)> = sqlx::query_as(
        "SELECT id, analysis FROM files WHERE campaign_id = $1 AND kind = 'protocol' \
         AND detected_format IN ($2, $3) ORDER BY uploaded_at, id",
    )
    .bind(campaign_id.to_string())
    .bind(GSI_8)
    .bind(GSI_16)
    .fetch_all(&mut *conn)
    .await?;
    // The newest file per set measurement id wins.
    let mut by_set = BTreeMap::new();
    for (id, analysis) in gsi {
        let analysis = json(analysis.as_deref().unwrap_or("null"), "files.analysis")?;
        let Some(set_id) = analysis["set_measurement_id"].as_str() else {
            return Err(StorageError::corrupt(
                "files.analysis",
                format!("GSI file {id} names no set measurement"),
            ));
        };
        by_set.insert(set_id.to_owned(), uuid(&id, "files.id")?);
    }
    Ok(Some(EvaluationInputs {
        protocol_file_id: uuid(&protocol, "files.id")?,
        attitude_file_id: opt_uuid(attitude, "files.id")?,
        navigation_id: opt_uuid(navigation, "navigations.id")?,
        set_measurement_file_ids: by_set.into_values().collect(),
    }))
}

macro_rules! select_files {
    ($tail:literal) => {
        concat!(
            "SELECT id, campaign_id, kind, filename, media_type, size_bytes, sha256, \
             detected_format, analysis_state, analysis, uploaded_at, uploaded_by FROM files ",
            $tail
        )
    };
}

/// The decode job of `file_id`, as the upload enqueues it and as the start-up
/// reconciliation does for a recording that has none.
pub(super) fn decode_job(
    file_id: Uuid,
    campaign_id: Uuid,
    format: Option<ImuFormat>,
    max_attempts: u32,
    created_by: &str,
    idempotency_key: Option<String>,
) -> Result<NewJob> {
    Ok(NewJob {
        id: Uuid::now_v7(),
        kind: JobKind::Decode,
        payload: serde_json::to_value(DecodeJob { file_id, format })
            .map_err(|e| StorageError::corrupt("job payload", e))?,
        max_attempts,
        idempotency_key,
        request_sha256: None,
        campaign_id: Some(campaign_id),
        file_id: Some(file_id),
        created_by: created_by.to_owned(),
        created_at: OffsetDateTime::now_utc(),
    })
}

/// After a JSON protocol's upload: the navigation of the campaign's newest decoded IMU
/// recording with it, if there is one.
async fn enqueue_protocol_navigation(
    conn: &mut SqliteConnection,
    campaign_id: Uuid,
    protocol_file_id: Uuid,
    follow_up: &FollowUp,
) -> Result<Option<Uuid>> {
    let imu: Option<String> = sqlx::query_scalar(
        "SELECT id FROM files WHERE campaign_id = $1 AND kind = 'imu' \
         AND analysis_state = 'valid' ORDER BY uploaded_at DESC, id DESC LIMIT 1",
    )
    .bind(campaign_id.to_string())
    .fetch_optional(&mut *conn)
    .await?;
    let Some(imu) = imu else {
        return Ok(None);
    };
    let imu_file_id = uuid(&imu, "files.id")?;
    let payload = NavigateJob {
        campaign_id,
        imu_file_id,
        protocol_file_id: Some(protocol_file_id),
    };
    let job = NewJob {
        id: Uuid::now_v7(),
        kind: JobKind::Navigate,
        payload: serde_json::to_value(&payload)
            .map_err(|e| StorageError::corrupt("job payload", e))?,
        max_attempts: follow_up.max_attempts,
        idempotency_key: Some(payload.idempotency_key()),
        request_sha256: None,
        campaign_id: Some(campaign_id),
        file_id: Some(imu_file_id),
        created_by: follow_up.created_by.clone(),
        created_at: OffsetDateTime::now_utc(),
    };
    Ok(Some(insert_job(conn, &job).await?.0))
}

/// Pending IMU recordings whose every decode job has finished without success (failed for
/// good, or cancelled) become invalid with the last job's error, so that a file always
/// has a job that will decode it or its final analysis. In the caller's transaction;
/// returns how many files it settled.
pub(super) async fn settle_pending_files(conn: &mut SqliteConnection) -> Result<usize> {
    let abandoned: Vec<(String, String, String, Option<String>)> = sqlx::query_as(
        "SELECT f.id, j.id, j.state, j.last_error FROM files f \
         JOIN jobs j ON j.file_id = f.id AND j.kind = 'decode' \
         WHERE f.kind = 'imu' AND f.analysis_state = 'pending' \
         AND j.state IN ('failed', 'cancelled') \
         AND NOT EXISTS (SELECT 1 FROM jobs k WHERE k.file_id = f.id AND k.kind = 'decode' \
                         AND k.state IN ('queued', 'running')) \
         ORDER BY j.created_at DESC",
    )
    .fetch_all(&mut *conn)
    .await?;
    let mut settled = std::collections::HashSet::new();
    for (file_id, job_id, state, last_error) in abandoned {
        if !settled.insert(file_id.clone()) {
            continue; // An older job of a file already settled by its newest one.
        }
        let reason = last_error
            .and_then(|e| serde_json::from_str::<JobError>(&e).ok())
            .map(|e| e.message)
            .unwrap_or_else(|| "no error was recorded".to_owned());
        let message = if state == "cancelled" {
            format!(
                "the decode job {job_id} was cancelled; upload the file again with format=… to decode it"
            )
        } else {
            format!("the decode job {job_id} failed: {reason}")
        };
        let analysis = to_json_text(&serde_json::json!({ "message": message, "job_id": job_id }));
        sqlx::query(
            "UPDATE files SET analysis_state = 'invalid', analysis = $1 \
             WHERE id = $2 AND analysis_state = 'pending'",
        )
        .bind(analysis)
        .bind(&file_id)
        .execute(&mut *conn)
        .await?;
    }
    Ok(settled.len())
}

impl SqliteStorage {
    pub(super) async fn store_upload_impl(
        &self,
        file: &NewFile,
        follow_up: &UploadFollowUp,
    ) -> Result<StoredUpload> {
        // Serialised before the write lock is taken.
        let analysis = file.analysis.as_ref().map(to_json_text);
        let mut tx = self.write_tx().await?;
        let campaign_exists: bool =
            sqlx::query_scalar("SELECT EXISTS (SELECT 1 FROM campaigns WHERE id = $1)")
                .bind(file.campaign_id.to_string())
                .fetch_one(&mut *tx)
                .await?;
        if !campaign_exists {
            return Err(StorageError::not_found("campaign", file.campaign_id));
        }
        let existing: Option<FileRow> = sqlx::query_as(select_files!(
            "WHERE campaign_id = $1 AND kind = $2 AND sha256 = $3"
        ))
        .bind(file.campaign_id.to_string())
        .bind(file.kind.as_str())
        .bind(&file.sha256)
        .fetch_optional(&mut *tx)
        .await?;
        if let Some(row) = existing {
            return Ok(StoredUpload {
                file: row.try_into()?,
                created: false,
                job_id: None,
            });
        }
        let row: FileRow = sqlx::query_as(
            "INSERT INTO files (id, campaign_id, kind, filename, media_type, size_bytes, sha256, \
             detected_format, analysis_state, analysis, uploaded_at, uploaded_by) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) \
             RETURNING id, campaign_id, kind, filename, media_type, size_bytes, sha256, \
             detected_format, analysis_state, analysis, uploaded_at, uploaded_by",
        )
        .bind(file.id.to_string())
        .bind(file.campaign_id.to_string())
        .bind(file.kind.as_str())
        .bind(&file.filename)
        .bind(&file.media_type)
        .bind(file.size_bytes)
        .bind(&file.sha256)
        .bind(&file.detected_format)
        .bind(file.analysis_state.as_str())
        .bind(analysis)
        .bind(to_millis(file.uploaded_at))
        .bind(&file.uploaded_by)
        .fetch_one(&mut *tx)
        .await?;
        let job_id = match follow_up {
            UploadFollowUp::Nothing => None,
            UploadFollowUp::Job(job) => Some(insert_job(&mut tx, job).await?.0),
            UploadFollowUp::NavigateNewestRecording(follow_up) => {
                enqueue_protocol_navigation(&mut tx, file.campaign_id, file.id, follow_up).await?
            }
        };
        tx.commit().await?;
        Ok(StoredUpload {
            file: row.try_into()?,
            created: true,
            job_id,
        })
    }

    pub(super) async fn redecode_file_impl(
        &self,
        file_id: Uuid,
        detected_format: Option<&str>,
        job: &NewJob,
    ) -> Result<FileRecord> {
        let mut tx = self.write_tx().await?;
        let updated = sqlx::query(
            "UPDATE files SET analysis_state = 'pending', analysis = NULL, detected_format = $1 \
             WHERE id = $2 AND kind = 'imu' AND analysis_state IN ('valid', 'invalid')",
        )
        .bind(detected_format)
        .bind(file_id.to_string())
        .execute(&mut *tx)
        .await?;
        if updated.rows_affected() != 1 {
            let exists: bool =
                sqlx::query_scalar("SELECT EXISTS (SELECT 1 FROM files WHERE id = $1)")
                    .bind(file_id.to_string())
                    .fetch_one(&mut *tx)
                    .await?;
            return Err(if exists {
                StorageError::Conflict(format!(
                    "file {file_id} is being decoded; decode it with another format once its \
                     analysis is valid or invalid"
                ))
            } else {
                StorageError::not_found("file", file_id)
            });
        }
        insert_job(&mut tx, job).await?;
        let row: FileRow = sqlx::query_as(select_files!("WHERE id = $1"))
            .bind(file_id.to_string())
            .fetch_one(&mut *tx)
            .await?;
        tx.commit().await?;
        row.try_into()
    }

    pub(super) async fn reconcile_uploads_impl(&self, max_attempts: u32) -> Result<Reconciled> {
        let mut tx = self.write_tx().await?;
        let stranded: Vec<(String, String, Option<String>, String)> = sqlx::query_as(
            "SELECT f.id, f.campaign_id, f.detected_format, f.uploaded_by FROM files f \
             WHERE f.kind = 'imu' AND f.analysis_state = 'pending' \
             AND NOT EXISTS (SELECT 1 FROM jobs j WHERE j.file_id = f.id AND j.kind = 'decode') \
             ORDER BY f.uploaded_at, f.id",
        )
        .fetch_all(&mut *tx)
        .await?;
        let mut report = Reconciled::default();
        for (id, campaign, format, uploaded_by) in stranded {
            let file_id = uuid(&id, "files.id")?;
            // The format the upload named or the one detected then: decoding with it
            // reproduces what the upload asked for.
            let format = format.and_then(|f| f.parse::<ImuFormat>().ok());
            let job = decode_job(
                file_id,
                uuid(&campaign, "files.campaign_id")?,
                format,
                max_attempts,
                &uploaded_by,
                Some(format!("decode:{file_id}")),
            )?;
            if insert_job(&mut tx, &job).await?.1 {
                report.decode_jobs_enqueued += 1;
            }
        }
        report.files_settled = settle_pending_files(&mut tx).await?;
        tx.commit().await?;
        Ok(report)
    }

    pub(super) async fn referenced_blobs_impl(&self) -> Result<HashSet<String>> {
        let hashes: Vec<String> = sqlx::query_scalar("SELECT DISTINCT sha256 FROM files")
            .fetch_all(&self.pool)
            .await?;
        Ok(hashes.into_iter().collect())
    }

    pub(super) async fn file_impl(&self, id: Uuid) -> Result<FileRecord> {
        let row: Option<FileRow> = sqlx::query_as(select_files!("WHERE id = $1"))
            .bind(id.to_string())
            .fetch_optional(&self.pool)
            .await?;
        row.ok_or_else(|| StorageError::not_found("file", id))?
            .try_into()
    }

    pub(super) async fn list_files_impl(
        &self,
        campaign_id: Option<Uuid>,
    ) -> Result<Vec<FileRecord>> {
        let rows: Vec<FileRow> = match campaign_id {
            Some(campaign) => {
                sqlx::query_as(select_files!(
                    "WHERE campaign_id = $1 ORDER BY uploaded_at, id"
                ))
                .bind(campaign.to_string())
                .fetch_all(&self.pool)
                .await?
            }
            None => {
                sqlx::query_as(select_files!("ORDER BY uploaded_at, id"))
                    .fetch_all(&self.pool)
                    .await?
            }
        };
        rows.into_iter().map(TryInto::try_into).collect()
    }

    pub(super) async fn newest_file_impl(
        &self,
        campaign_id: Uuid,
        kind: FileKind,
    ) -> Result<Option<FileRecord>> {
        let row: Option<FileRow> = sqlx::query_as(select_files!(
            "WHERE campaign_id = $1 AND kind = $2 ORDER BY uploaded_at DESC, id DESC LIMIT 1"
        ))
        .bind(campaign_id.to_string())
        .bind(kind.as_str())
        .fetch_optional(&self.pool)
        .await?;
        row.map(TryInto::try_into).transpose()
    }
}
