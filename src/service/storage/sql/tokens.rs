//! Tokens.

use super::rows::TokenRow;
use super::{Result, StorageError, Store, conflict_on_unique};
use crate::service::storage::{NewToken, TokenRecord};
use crate::service::time::{UnixMillis, to_millis};
use uuid::Uuid;

impl Store {
    pub(super) async fn count_tokens_impl(&self) -> Result<i64> {
        Ok(sqlx::query_scalar("SELECT COUNT(*) FROM tokens")
            .fetch_one(&self.pool)
            .await?)
    }

    pub(super) async fn insert_token_impl(&self, token: &NewToken) -> Result<TokenRecord> {
        let row: TokenRow = sqlx::query_as(
            "INSERT INTO tokens (id, name, role, secret_sha256, created_at, created_by) \
             VALUES ($1, $2, $3, $4, $5, $6) \
             RETURNING id, name, role, created_at, created_by, revoked_at",
        )
        .bind(token.id.to_string())
        .bind(&token.name)
        .bind(token.role.as_str())
        .bind(&token.secret_sha256)
        .bind(to_millis(token.created_at))
        .bind(&token.created_by)
        .fetch_one(&self.pool)
        .await
        .map_err(|e| conflict_on_unique(e, || "a token with this secret exists".to_owned()))?;
        row.try_into()
    }

    pub(super) async fn token_by_secret_impl(
        &self,
        secret_sha256: &str,
    ) -> Result<Option<TokenRecord>> {
        let row: Option<TokenRow> = sqlx::query_as(
            "SELECT id, name, role, created_at, created_by, revoked_at \
             FROM tokens WHERE secret_sha256 = $1",
        )
        .bind(secret_sha256)
        .fetch_optional(&self.pool)
        .await?;
        row.map(TryInto::try_into).transpose()
    }

    pub(super) async fn list_tokens_impl(&self) -> Result<Vec<TokenRecord>> {
        let rows: Vec<TokenRow> = sqlx::query_as(
            "SELECT id, name, role, created_at, created_by, revoked_at \
             FROM tokens ORDER BY created_at, id",
        )
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter().map(TryInto::try_into).collect()
    }

    pub(super) async fn revoke_token_impl(&self, id: Uuid, at: UnixMillis) -> Result<TokenRecord> {
        let row: Option<TokenRow> = sqlx::query_as(
            "UPDATE tokens SET revoked_at = COALESCE(revoked_at, $1) WHERE id = $2 \
             RETURNING id, name, role, created_at, created_by, revoked_at",
        )
        .bind(at)
        .bind(id.to_string())
        .fetch_optional(&self.pool)
        .await?;
        row.ok_or_else(|| StorageError::not_found("token", id))?
            .try_into()
    }
}
