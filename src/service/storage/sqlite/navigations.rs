//! The navigation cache, and the jobs that follow a decode (navigate) and a navigation
//! (evaluate), inserted in the completing job's transaction.

use super::files::evaluation_inputs;
use super::jobs::insert_job;
use super::{Result, SqliteStorage, StorageError, json, to_json_text, uuid};
use crate::service::jobs::{EvaluateJob, JobKind, NavigateJob};
use crate::service::storage::{
    EvaluationFollowUp, FollowUp, NavigationRecord, NavigationRef, NewJob, NewNavigation,
};
use crate::service::time::{from_millis, to_millis};
use sqlx::SqliteConnection;
use time::OffsetDateTime;
use uuid::Uuid;

macro_rules! select_navigations {
    ($tail:literal) => {
        concat!(
            "SELECT n.id, n.cache_key, n.imu_file_id, n.imu_sha256, n.job_id, n.parameters, \
             n.software_version, n.sample_count, n.stops, n.solution, n.created_at, \
             n.unreadable FROM navigations n ",
            $tail
        )
    };
}

#[derive(sqlx::FromRow)]
struct NavigationRow {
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

/// Stores a navigation computed by `job_id` in the caller's transaction and returns the id
/// of the row now under its cache key: this one, or the one another job stored first.
pub(super) async fn insert_navigation(
    conn: &mut SqliteConnection,
    job_id: Uuid,
    navigation: &NewNavigation,
    encoded: &EncodedNavigation,
) -> Result<Uuid> {
    sqlx::query(
        "INSERT INTO navigations (id, cache_key, imu_file_id, imu_sha256, job_id, parameters, \
         software_version, sample_count, travel_count, stops, solution, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) \
         ON CONFLICT (cache_key) DO NOTHING",
    )
    .bind(navigation.id.to_string())
    .bind(&navigation.cache_key)
    .bind(navigation.imu_file_id.to_string())
    .bind(&navigation.imu_sha256)
    .bind(job_id.to_string())
    .bind(&encoded.parameters)
    .bind(&navigation.software_version)
    .bind(i64::try_from(navigation.sample_count).unwrap_or(i64::MAX))
    .bind(i64::try_from(navigation.solution.travels.len()).unwrap_or(i64::MAX))
    .bind(&encoded.stops)
    .bind(&encoded.solution)
    .bind(to_millis(navigation.created_at))
    .execute(&mut *conn)
    .await?;
    let id: String = sqlx::query_scalar("SELECT id FROM navigations WHERE cache_key = $1")
        .bind(&navigation.cache_key)
        .fetch_one(&mut *conn)
        .await?;
    uuid(&id, "navigations.id")
}

/// Checks that a navigation the job found in the cache is still there.
pub(super) async fn navigation_exists(conn: &mut SqliteConnection, id: Uuid) -> Result<()> {
    let exists: bool = sqlx::query_scalar(
        "SELECT EXISTS (SELECT 1 FROM navigations WHERE id = $1 AND unreadable IS NULL)",
    )
    .bind(id.to_string())
    .fetch_one(&mut *conn)
    .await?;
    if exists {
        Ok(())
    } else {
        Err(StorageError::not_found("navigation", id))
    }
}

/// The net version a campaign is evaluated on now: its pinned version, or the newest of the
/// lineage it follows.
async fn current_net_version(conn: &mut SqliteConnection, campaign_id: Uuid) -> Result<Uuid> {
    let row: Option<(Option<String>, Option<String>)> = sqlx::query_as(
        "SELECT c.net_version_id, \
         (SELECT v.id FROM net_versions v WHERE v.lineage_id = c.net_lineage_id \
          ORDER BY v.revision DESC LIMIT 1) \
         FROM campaigns c WHERE c.id = $1",
    )
    .bind(campaign_id.to_string())
    .fetch_optional(&mut *conn)
    .await?;
    match row {
        None => Err(StorageError::not_found("campaign", campaign_id)),
        Some((Some(pinned), _)) => uuid(&pinned, "campaigns.net_version_id"),
        Some((None, Some(head))) => uuid(&head, "net_versions.id"),
        Some((None, None)) => Err(StorageError::corrupt(
            "campaigns",
            format!("campaign {campaign_id} has neither a net version nor a lineage head"),
        )),
    }
}

/// After a successful decode of `imu_file_id`: its navigate job, with the campaign's newest
/// JSON protocol as it is in this transaction.
pub(super) async fn enqueue_navigation(
    conn: &mut SqliteConnection,
    imu_file_id: Uuid,
    follow_up: &FollowUp,
) -> Result<()> {
    let campaign: Option<String> =
        sqlx::query_scalar("SELECT campaign_id FROM files WHERE id = $1 AND kind = 'imu'")
            .bind(imu_file_id.to_string())
            .fetch_optional(&mut *conn)
            .await?;
    let Some(campaign) = campaign else {
        return Err(StorageError::not_found("IMU file", imu_file_id));
    };
    let campaign_id = uuid(&campaign, "files.campaign_id")?;
    let protocol_file_id = evaluation_inputs(conn, campaign_id)
        .await?
        .map(|inputs| inputs.protocol_file_id);
    let payload = NavigateJob {
        campaign_id,
        imu_file_id,
        protocol_file_id,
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
    insert_job(conn, &job).await?;
    Ok(())
}

/// After a navigation: the campaign's evaluation with it, on the current net version, the
/// current GSI set measurements and the newest evaluation's parameters.
pub(super) async fn enqueue_evaluation(
    conn: &mut SqliteConnection,
    navigate_job_id: Uuid,
    navigation_id: Uuid,
    follow_up: &EvaluationFollowUp,
) -> Result<()> {
    let campaign_id = follow_up.campaign_id;
    let net_version_id = current_net_version(conn, campaign_id).await?;
    let set_measurement_file_ids = evaluation_inputs(conn, campaign_id)
        .await?
        .map(|inputs| inputs.set_measurement_file_ids)
        .unwrap_or_default();
    let newest_parameters: Option<String> = sqlx::query_scalar(
        "SELECT parameters FROM evaluations WHERE campaign_id = $1 \
         ORDER BY sequence DESC LIMIT 1",
    )
    .bind(campaign_id.to_string())
    .fetch_optional(&mut *conn)
    .await?;
    let parameters = match newest_parameters {
        Some(text) => json(&text, "evaluations.parameters")?,
        None => follow_up.default_parameters.clone(),
    };
    let payload = EvaluateJob {
        campaign_id,
        net_version_id,
        protocol_file_id: follow_up.protocol_file_id,
        attitude_file_id: None,
        navigation_id: Some(navigation_id),
        set_measurement_file_ids,
        parameters,
        trigger: follow_up.trigger.clone(),
    };
    let job = NewJob {
        id: Uuid::now_v7(),
        kind: JobKind::Evaluate,
        payload: serde_json::to_value(&payload)
            .map_err(|e| StorageError::corrupt("job payload", e))?,
        max_attempts: follow_up.job.max_attempts,
        idempotency_key: Some(format!("navigate-job:{navigate_job_id}:evaluate")),
        request_sha256: None,
        campaign_id: Some(campaign_id),
        file_id: None,
        created_by: follow_up.job.created_by.clone(),
        created_at: OffsetDateTime::now_utc(),
    };
    insert_job(conn, &job).await?;
    Ok(())
}

/// A navigation's solution and other documents as the text the database stores,
/// serialised before the write transaction begins (a long recording's solution is
/// megabytes, and nothing proportional to the input is computed under the write lock).
pub(super) struct EncodedNavigation {
    parameters: String,
    stops: String,
    solution: String,
}

impl EncodedNavigation {
    pub(super) fn of(navigation: &NewNavigation) -> Self {
        Self {
            parameters: to_json_text(&navigation.parameters),
            stops: to_json_text(&navigation.stops),
            solution: to_json_text(&navigation.solution),
        }
    }
}

impl SqliteStorage {
    pub(super) async fn quarantine_navigation_impl(
        &self,
        which: NavigationRef<'_>,
        reason: &str,
    ) -> Result<()> {
        let (id, key) = match which {
            NavigationRef::Id(id) => (Some(id.to_string()), None),
            NavigationRef::CacheKey(key) => (None, Some(key.to_owned())),
        };
        let reason = crate::bounded::quoted(reason);
        let mut tx = self.write_tx().await?;
        sqlx::query(
            "UPDATE navigations SET unreadable = $1, cache_key = cache_key || ':unreadable:' || id \
             WHERE (id = $2 OR cache_key = $3) AND unreadable IS NULL",
        )
        .bind(reason)
        .bind(id)
        .bind(key)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(())
    }

    pub(super) async fn navigation_impl(&self, id: Uuid) -> Result<NavigationRecord> {
        let row: Option<NavigationRow> = sqlx::query_as(select_navigations!("WHERE n.id = $1"))
            .bind(id.to_string())
            .fetch_optional(&self.pool)
            .await?;
        row.ok_or_else(|| StorageError::not_found("navigation", id))?
            .try_into()
    }

    pub(super) async fn navigation_by_key_impl(
        &self,
        cache_key: &str,
    ) -> Result<Option<NavigationRecord>> {
        let row: Option<NavigationRow> =
            sqlx::query_as(select_navigations!("WHERE n.cache_key = $1"))
                .bind(cache_key)
                .fetch_optional(&self.pool)
                .await?;
        row.map(TryInto::try_into).transpose()
    }

    pub(super) async fn navigation_of_evaluation_impl(
        &self,
        evaluation_id: Uuid,
    ) -> Result<Option<NavigationRecord>> {
        let navigation: Option<(Option<String>,)> =
            sqlx::query_as("SELECT navigation_id FROM evaluations WHERE id = $1")
                .bind(evaluation_id.to_string())
                .fetch_optional(&self.pool)
                .await?;
        match navigation {
            None => Err(StorageError::not_found("evaluation", evaluation_id)),
            Some((None,)) => Ok(None),
            Some((Some(id),)) => Ok(Some(
                self.navigation_impl(uuid(&id, "evaluations.navigation_id")?)
                    .await?,
            )),
        }
    }
}
