//! The navigation cache.

use super::Conn;
use super::rows::NavigationRow;
use super::{Result, StorageError, Store, to_json_text, uuid};
use crate::service::storage::{NavigationRecord, NavigationRef, NewNavigation};
use crate::service::time::to_millis;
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

/// Stores a navigation computed by `job_id` in the caller's transaction and returns the id
/// of the row now under its cache key: this one, or the one another job stored first.
pub(super) async fn insert_navigation(
    conn: &mut Conn,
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
pub(super) async fn navigation_exists(conn: &mut Conn, id: Uuid) -> Result<()> {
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

impl Store {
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

    pub(super) async fn campaign_navigations_impl(
        &self,
        campaign_id: Uuid,
    ) -> Result<Vec<NavigationRecord>> {
        // The campaign must exist: an empty list means "not navigated yet", not "no such
        // campaign".
        self.campaign_impl(campaign_id).await?;
        let rows: Vec<NavigationRow> = sqlx::query_as(select_navigations!(
            "WHERE n.unreadable IS NULL AND n.imu_sha256 IN \
             (SELECT f.sha256 FROM files f WHERE f.campaign_id = $1 AND f.kind = 'imu') \
             ORDER BY n.created_at DESC, n.id DESC"
        ))
        .bind(campaign_id.to_string())
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter().map(TryInto::try_into).collect()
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
