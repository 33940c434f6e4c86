//! Uploaded files' metadata (the bytes are in the blob store).

use super::Conn;
use super::jobs::{insert_follow_ups, insert_job};
use super::rows::FileRow;
use super::{Result, StorageError, Store, to_json_text, uuid};
use crate::service::storage::{
    AbandonedDecode, Chain, Committed, FileAnalysis, FileFormat, FileKind, FileRecord, JobError,
    NewFile, NewJob, Reconciled, StoredUpload,
};
use crate::service::time::to_millis;
use std::collections::HashSet;
use time::OffsetDateTime;
use uuid::Uuid;

macro_rules! select_files {
    ($tail:literal) => {
        concat!(
            "SELECT id, campaign_id, kind, filename, media_type, size_bytes, sha256, \
             detected_format, analysis_state, analysis, uploaded_at, uploaded_by, retired_at, \
             retired_by FROM files ",
            $tail
        )
    };
}

/// Pending IMU recordings whose every decode job has finished without success (failed for
/// good, or cancelled) become invalid with the last job's error, so that a file always
/// has a job that will decode it or its final analysis. In the caller's transaction;
/// returns how many files it settled.
pub(super) async fn settle_pending_files(conn: &mut Conn) -> Result<usize> {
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
        let analysis = to_json_text(&FileAnalysis::DecodeAbandoned(AbandonedDecode {
            message,
            job_id: uuid(&job_id, "jobs.id")?,
        }));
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

/// The jobs the chain answers to an upload (a new file, or one relabelled) of the file in
/// `record`, inserted in the upload's transaction; the first one's id.
async fn upload_follow_ups(
    conn: &mut Conn,
    chain: &dyn Chain,
    record: &FileRecord,
) -> Result<Option<Uuid>> {
    let follow_ups =
        insert_follow_ups(conn, chain, Committed::Upload(record), record.campaign_id).await?;
    Ok(follow_ups.first().map(|(id, _)| *id))
}

impl Store {
    pub(super) async fn store_upload_impl(
        &self,
        file: &NewFile,
        chain: &dyn Chain,
    ) -> Result<StoredUpload> {
        // Serialised before the write lock is taken.
        let analysis = file.analysis.as_ref().map(to_json_text);
        let mut tx = self.write_tx().await?;
        let campaign: Option<(Option<i64>,)> =
            sqlx::query_as("SELECT archived_at FROM campaigns WHERE id = $1")
                .bind(file.campaign_id.to_string())
                .fetch_optional(&mut *tx)
                .await?;
        match campaign {
            None => return Err(StorageError::not_found("campaign", file.campaign_id)),
            Some((Some(_),)) => {
                return Err(StorageError::Conflict(format!(
                    "campaign {} is archived: it takes no new files",
                    file.campaign_id
                )));
            }
            Some((None,)) => {}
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
            let stored: FileRecord = row.try_into()?;
            let labels = file.analysis.as_ref().and_then(FileAnalysis::gsi_labels);
            let stored_labels = stored
                .analysis
                .as_ref()
                .and_then(|a| a.read())
                .and_then(FileAnalysis::gsi_labels);
            if labels.is_some() && labels != stored_labels {
                // The same GSI bytes with other labels: the file takes the new ones (and is
                // in use again), and the chain answers as for a new upload.
                sqlx::query(
                    "UPDATE files SET detected_format = $1, analysis_state = $2, analysis = $3, \
                     retired_at = NULL, retired_by = NULL WHERE id = $4",
                )
                .bind(file.detected_format.map(FileFormat::name))
                .bind(file.analysis_state.as_str())
                .bind(&analysis)
                .bind(stored.id.to_string())
                .execute(&mut *tx)
                .await?;
                let row: FileRow = sqlx::query_as(select_files!("WHERE id = $1"))
                    .bind(stored.id.to_string())
                    .fetch_one(&mut *tx)
                    .await?;
                let record: FileRecord = row.try_into()?;
                let job_id = upload_follow_ups(&mut tx, chain, &record).await?;
                tx.commit().await?;
                return Ok(StoredUpload {
                    file: record,
                    created: false,
                    job_id,
                });
            }
            let mut file = stored;
            // The same bytes again undo a retirement: the file feeds evaluations again.
            if file.retired_at.is_some() {
                sqlx::query("UPDATE files SET retired_at = NULL, retired_by = NULL WHERE id = $1")
                    .bind(file.id.to_string())
                    .execute(&mut *tx)
                    .await?;
                tx.commit().await?;
                file.retired_at = None;
                file.retired_by = None;
            }
            return Ok(StoredUpload {
                file,
                created: false,
                job_id: None,
            });
        }
        let row: FileRow = sqlx::query_as(
            "INSERT INTO files (id, campaign_id, kind, filename, media_type, size_bytes, sha256, \
             detected_format, analysis_state, analysis, uploaded_at, uploaded_by) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) \
             RETURNING id, campaign_id, kind, filename, media_type, size_bytes, sha256, \
             detected_format, analysis_state, analysis, uploaded_at, uploaded_by, retired_at, \
             retired_by",
        )
        .bind(file.id.to_string())
        .bind(file.campaign_id.to_string())
        .bind(file.kind.as_str())
        .bind(&file.filename)
        .bind(&file.media_type)
        .bind(file.size_bytes)
        .bind(&file.sha256)
        .bind(file.detected_format.map(FileFormat::name))
        .bind(file.analysis_state.as_str())
        .bind(analysis)
        .bind(to_millis(file.uploaded_at))
        .bind(&file.uploaded_by)
        .fetch_one(&mut *tx)
        .await?;
        let record: FileRecord = row.try_into()?;
        let job_id = upload_follow_ups(&mut tx, chain, &record).await?;
        tx.commit().await?;
        Ok(StoredUpload {
            file: record,
            created: true,
            job_id,
        })
    }

    pub(super) async fn redecode_file_impl(
        &self,
        file_id: Uuid,
        detected_format: Option<FileFormat>,
        job: &NewJob,
    ) -> Result<FileRecord> {
        let mut tx = self.write_tx().await?;
        let updated = sqlx::query(
            "UPDATE files SET analysis_state = 'pending', analysis = NULL, detected_format = $1 \
             WHERE id = $2 AND kind = 'imu' AND analysis_state IN ('valid', 'invalid')",
        )
        .bind(detected_format.map(FileFormat::name))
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

    pub(super) async fn reconcile_uploads_impl(&self, chain: &dyn Chain) -> Result<Reconciled> {
        let mut tx = self.write_tx().await?;
        let stranded: Vec<FileRow> = sqlx::query_as(select_files!(
            "WHERE kind = 'imu' AND analysis_state = 'pending' \
             AND NOT EXISTS (SELECT 1 FROM jobs j WHERE j.file_id = files.id \
                             AND j.kind = 'decode') \
             ORDER BY uploaded_at, id"
        ))
        .fetch_all(&mut *tx)
        .await?;
        let mut report = Reconciled::default();
        for row in stranded {
            let file: FileRecord = row.try_into()?;
            let jobs = insert_follow_ups(
                &mut tx,
                chain,
                Committed::StrandedRecording(&file),
                file.campaign_id,
            )
            .await?;
            report.decode_jobs_enqueued += jobs.iter().filter(|(_, created)| *created).count();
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

    pub(super) async fn retire_file_impl(
        &self,
        file_id: Uuid,
        retired_by: &str,
        at: OffsetDateTime,
    ) -> Result<FileRecord> {
        let mut tx = self.write_tx().await?;
        // A file retired before keeps its first retirement.
        sqlx::query(
            "UPDATE files SET retired_at = $1, retired_by = $2 \
             WHERE id = $3 AND retired_at IS NULL",
        )
        .bind(to_millis(at))
        .bind(retired_by)
        .bind(file_id.to_string())
        .execute(&mut *tx)
        .await?;
        let row: Option<FileRow> = sqlx::query_as(select_files!("WHERE id = $1"))
            .bind(file_id.to_string())
            .fetch_optional(&mut *tx)
            .await?;
        let Some(row) = row else {
            return Err(StorageError::not_found("file", file_id));
        };
        tx.commit().await?;
        row.try_into()
    }

    pub(super) async fn newest_file_impl(
        &self,
        campaign_id: Uuid,
        kind: FileKind,
    ) -> Result<Option<FileRecord>> {
        let row: Option<FileRow> = sqlx::query_as(select_files!(
            "WHERE campaign_id = $1 AND kind = $2 AND retired_at IS NULL \
             ORDER BY uploaded_at DESC, id DESC LIMIT 1"
        ))
        .bind(campaign_id.to_string())
        .bind(kind.as_str())
        .fetch_optional(&self.pool)
        .await?;
        row.map(TryInto::try_into).transpose()
    }
}
