//! Campaigns.

use super::jobs::insert_follow_ups;
use super::rows::CampaignRow;
use super::{Result, StorageError, Store, conflict_on_unique, to_json_text};
use crate::service::storage::{
    Campaign, CampaignNavigation, Chain, Committed, NetSelection, UpdatedCampaign,
};
use crate::service::time::to_millis;
use time::OffsetDateTime;
use uuid::Uuid;

macro_rules! select_campaigns {
    ($tail:literal) => {
        concat!(
            "SELECT id, name, site, description, head_latitude_deg, head_longitude_deg, \
             head_height_m, net_lineage_id, net_version_id, navigation, navigation_revision, \
             created_at, created_by, archived_at, archived_by FROM campaigns ",
            $tail
        )
    };
}

impl Store {
    pub(super) async fn archive_campaign_impl(
        &self,
        id: Uuid,
        archived_by: &str,
        at: OffsetDateTime,
    ) -> Result<Campaign> {
        self.set_archived(id, Some((archived_by, at))).await
    }

    pub(super) async fn restore_campaign_impl(&self, id: Uuid) -> Result<Campaign> {
        self.set_archived(id, None).await
    }

    /// Archives (`Some`: by whom, when) or restores (`None`) a campaign; its record after.
    async fn set_archived(
        &self,
        id: Uuid,
        archived: Option<(&str, OffsetDateTime)>,
    ) -> Result<Campaign> {
        let mut tx = self.write_tx().await?;
        // A campaign archived before keeps its first archiving.
        sqlx::query(
            "UPDATE campaigns SET archived_at = $1, archived_by = $2 \
             WHERE id = $3 AND ($1 IS NULL OR archived_at IS NULL)",
        )
        .bind(archived.map(|(_, at)| to_millis(at)))
        .bind(archived.map(|(by, _)| by))
        .bind(id.to_string())
        .execute(&mut *tx)
        .await?;
        let row: Option<CampaignRow> = sqlx::query_as(select_campaigns!("WHERE id = $1"))
            .bind(id.to_string())
            .fetch_optional(&mut *tx)
            .await?;
        let campaign = row
            .ok_or_else(|| StorageError::not_found("campaign", id))?
            .try_into()?;
        tx.commit().await?;
        Ok(campaign)
    }

    pub(super) async fn insert_campaign_impl(&self, campaign: &Campaign) -> Result<Campaign> {
        let (lineage, version) = match campaign.net {
            NetSelection::Lineage(id) => (Some(id.to_string()), None),
            NetSelection::Version(id) => (None, Some(id.to_string())),
        };
        let mut tx = self.write_tx().await?;
        // Name the missing net here rather than surfacing a bare foreign-key failure.
        let exists: bool = match &campaign.net {
            NetSelection::Lineage(id) => {
                sqlx::query_scalar("SELECT EXISTS (SELECT 1 FROM net_lineages WHERE id = $1)")
                    .bind(id.to_string())
                    .fetch_one(&mut *tx)
                    .await?
            }
            NetSelection::Version(id) => {
                sqlx::query_scalar("SELECT EXISTS (SELECT 1 FROM net_versions WHERE id = $1)")
                    .bind(id.to_string())
                    .fetch_one(&mut *tx)
                    .await?
            }
        };
        if !exists {
            return Err(match campaign.net {
                NetSelection::Lineage(id) => StorageError::not_found("net lineage", id),
                NetSelection::Version(id) => StorageError::not_found("net version", id),
            });
        }
        let row: CampaignRow = sqlx::query_as(
            "INSERT INTO campaigns (id, name, site, description, head_latitude_deg, \
             head_longitude_deg, head_height_m, net_lineage_id, net_version_id, navigation, \
             navigation_revision, created_at, created_by) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, 0, $11, $12) \
             RETURNING id, name, site, description, head_latitude_deg, head_longitude_deg, \
             head_height_m, net_lineage_id, net_version_id, navigation, navigation_revision, \
             created_at, created_by, archived_at, archived_by",
        )
        .bind(campaign.id.to_string())
        .bind(&campaign.name)
        .bind(&campaign.site)
        .bind(&campaign.description)
        .bind(campaign.head_position.latitude_deg)
        .bind(campaign.head_position.longitude_deg)
        .bind(campaign.head_position.height_m)
        .bind(lineage)
        .bind(version)
        .bind(to_json_text(&campaign.navigation))
        .bind(to_millis(campaign.created_at))
        .bind(&campaign.created_by)
        .fetch_one(&mut *tx)
        .await
        .map_err(|e| {
            conflict_on_unique(e, || {
                format!("a campaign named {:?} exists already", campaign.name)
            })
        })?;
        tx.commit().await?;
        row.try_into()
    }

    pub(super) async fn campaign_impl(&self, id: Uuid) -> Result<Campaign> {
        let row: Option<CampaignRow> = sqlx::query_as(select_campaigns!("WHERE id = $1"))
            .bind(id.to_string())
            .fetch_optional(&self.pool)
            .await?;
        row.ok_or_else(|| StorageError::not_found("campaign", id))?
            .try_into()
    }

    pub(super) async fn list_campaigns_impl(&self) -> Result<Vec<Campaign>> {
        let rows: Vec<CampaignRow> = sqlx::query_as(select_campaigns!("ORDER BY created_at, id"))
            .fetch_all(&self.pool)
            .await?;
        rows.into_iter().map(TryInto::try_into).collect()
    }

    pub(super) async fn update_campaign_navigation_impl(
        &self,
        id: Uuid,
        navigation: &CampaignNavigation,
        updated_by: &str,
        chain: &dyn Chain,
    ) -> Result<UpdatedCampaign> {
        let mut tx = self.write_tx().await?;
        let row: Option<CampaignRow> = sqlx::query_as(select_campaigns!("WHERE id = $1"))
            .bind(id.to_string())
            .fetch_optional(&mut *tx)
            .await?;
        let current: Campaign = row
            .ok_or_else(|| StorageError::not_found("campaign", id))?
            .try_into()?;
        if current.archived_at.is_some() {
            return Err(StorageError::Conflict(format!(
                "campaign {id} is archived: its navigation settings stay as they are"
            )));
        }
        if current.navigation == *navigation {
            return Ok(UpdatedCampaign {
                campaign: current,
                navigate_job_ids: Vec::new(),
            });
        }
        let row: CampaignRow = sqlx::query_as(
            "UPDATE campaigns SET navigation = $1, navigation_revision = navigation_revision + 1 \
             WHERE id = $2 RETURNING id, name, site, description, head_latitude_deg, \
             head_longitude_deg, head_height_m, net_lineage_id, net_version_id, navigation, \
             navigation_revision, created_at, created_by, archived_at, archived_by",
        )
        .bind(to_json_text(navigation))
        .bind(id.to_string())
        .fetch_one(&mut *tx)
        .await?;
        let campaign: Campaign = row.try_into()?;
        let committed = Committed::NavigationSettings {
            campaign: &campaign,
            updated_by,
        };
        let jobs = insert_follow_ups(&mut tx, chain, committed, id).await?;
        tx.commit().await?;
        Ok(UpdatedCampaign {
            campaign,
            navigate_job_ids: jobs.into_iter().map(|(id, _)| id).collect(),
        })
    }
}
