//! Net lineages and versions, and the re-evaluations a revision enqueues.

use super::Conn;
use super::jobs::insert_follow_ups;
use super::rows::{LineageRow, NetVersionRow};
use super::{Result, StorageError, Store, conflict_on_unique, to_json_text, uuid};
use crate::service::storage::{
    Chain, Committed, NetLineage, NetPlacement, NetVersionRecord, NetVersionSummary, NewNetVersion,
    PublishedNetVersion,
};
use crate::service::time::to_millis;
use crate::survey::NetPoint;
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

impl Store {
    pub(super) async fn publish_net_version_impl(
        &self,
        version: &NewNetVersion,
        chain: &dyn Chain,
    ) -> Result<PublishedNetVersion> {
        // Serialised before the write lock is taken.
        let points = points_text(&version.points);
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

        let record = fetch_version(&mut tx, version.id).await?;
        let mut reevaluation_job_ids = Vec::new();
        if let Some(superseded) = supersedes {
            let campaigns: Vec<(String,)> = sqlx::query_as(
                // An archived campaign is not evaluated again.
                "SELECT id FROM campaigns WHERE net_lineage_id = $1 AND archived_at IS NULL \
                 ORDER BY created_at, id",
            )
            .bind(lineage_id.to_string())
            .fetch_all(&mut *tx)
            .await?;
            for (campaign_id,) in campaigns {
                let campaign_id = uuid(&campaign_id, "campaigns.id")?;
                let committed = Committed::NetRevision {
                    version: &record,
                    supersedes: superseded,
                };
                for (job_id, _) in insert_follow_ups(&mut tx, chain, committed, campaign_id).await?
                {
                    reevaluation_job_ids.push(job_id);
                }
            }
        }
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

async fn fetch_version(conn: &mut Conn, id: Uuid) -> Result<NetVersionRecord> {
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
        points: points_of(&points)?,
    })
}

/// The points as stored: through a `serde_json::Value`, whose objects sort their keys, as
/// every version was stored before the points were typed (serialised directly, a
/// `NetPoint` would write its fields in declaration order and the stored text would
/// change).
fn points_text(points: &[NetPoint]) -> String {
    // Serialising points cannot fail: strings and numbers only.
    to_json_text(&serde_json::to_value(points).expect("net points serialise to JSON"))
}

/// The stored points, typed.
fn points_of(text: &str) -> Result<Vec<NetPoint>> {
    serde_json::from_str(text).map_err(|e| StorageError::corrupt("net_versions.points", e))
}

#[cfg(test)]
mod tests {
    use super::super::tests::storage;
    use super::*;
    use crate::service::documents::points_sha256;
    use crate::service::storage::{NothingFollows, Storage};
    use time::OffsetDateTime;

    fn points() -> Vec<NetPoint> {
        vec![
            NetPoint {
                h_m: Some(1340.5),
                sd_e_m: Some(0.001),
                description: Some("Zürich \"Ost\" \\ é".to_owned()),
                ..NetPoint::new("SK2004", 1946.123, 9170.065)
            },
            NetPoint::new("Z", 0.1 + 0.2, 1.0 / 3.0),
        ]
    }

    /// The stored text of a small net, pinned, and equal to what the points went through
    /// before they were typed: `serde_json::to_vec`, read back as a `serde_json::Value`,
    /// written as text. Its hash is of the direct serialisation, as before.
    #[test]
    fn stored_points_and_their_hash_are_as_before() {
        let points = points();
        let old_bytes = serde_json::to_vec(&points).unwrap();
        let old_value: serde_json::Value = serde_json::from_slice(&old_bytes).unwrap();
        let old_text = to_json_text(&old_value);
        assert_eq!(points_text(&points), old_text);
        assert_eq!(
            points_text(&points),
            r#"[{"description":"Zürich \"Ost\" \\ é","e_m":1946.123,"h_m":1340.5,"id":"SK2004","n_m":9170.065,"sd_e_m":0.001},{"e_m":0.30000000000000004,"id":"Z","n_m":0.3333333333333333}]"#
        );
        assert_eq!(
            points_sha256(&points),
            crate::service::documents::sha256_hex(&old_bytes)
        );
        assert_eq!(
            points_sha256(&points),
            "85425944a48e6661e5be492361eb910583b1aaf70fe13e8ebb13f62ab0b234b1"
        );
        assert_eq!(points_of(&old_text).unwrap(), points);
    }

    #[tokio::test]
    async fn points_are_stored_as_before_and_read_back_typed() {
        let Some((_db, storage)) = storage().await else {
            return;
        };
        let points = points();
        let version = NewNetVersion {
            id: Uuid::now_v7(),
            placement: NetPlacement::NewLineage {
                name: "l".to_owned(),
            },
            name: "v".to_owned(),
            description: String::new(),
            point_count: points.len() as i64,
            points_sha256: points_sha256(&points),
            points: points.clone(),
            created_at: OffsetDateTime::now_utc(),
            created_by: "test".to_owned(),
        };
        let published = storage
            .publish_net_version(&version, &NothingFollows)
            .await
            .unwrap();
        assert_eq!(published.version.points, points);
        let (text,): (String,) = sqlx::query_as("SELECT points FROM net_versions WHERE id = $1")
            .bind(version.id.to_string())
            .fetch_one(storage.pool())
            .await
            .unwrap();
        assert_eq!(text, points_text(&points));
        assert_eq!(
            storage.net_version(version.id).await.unwrap().points,
            points
        );

        sqlx::query("UPDATE net_versions SET points = '[{\"id\": 1}]' WHERE id = $1")
            .bind(version.id.to_string())
            .execute(storage.pool())
            .await
            .unwrap();
        let corrupt = storage.net_version(version.id).await.unwrap_err();
        assert!(
            matches!(
                &corrupt,
                StorageError::Corrupt {
                    what: "net_versions.points",
                    ..
                }
            ),
            "{corrupt:?}"
        );
    }
}
