//! What the test suites (the library's storage tests and `tests/api`) use to run against
//! a PostgreSQL server: which server, from the environment, and a fresh database on it
//! for each test, so tests stay independent and run in parallel.
//!
//! - `BEARING_TRANSFER_TEST_DATABASE_URL=postgres://USER@HOST:PORT/DB`: a server the
//!   tests may create databases on (the URL's database is only connected to for that).
//! - `BEARING_TRANSFER_POSTGRES_TEST=require`: CI's word that PostgreSQL must be there; a
//!   missing URL or a server that does not answer then fails the tests instead of
//!   skipping them.
//!
//! The scratch databases are named `bt_test_…` and left behind (a test that fails can be
//! looked into): test against a throwaway cluster, as `.ci/run` does.

use anyhow::Context;
use sqlx::Connection;
use sqlx::postgres::PgConnection;

/// The environment variable naming the PostgreSQL server to test against.
pub const DATABASE_URL_VAR: &str = "BEARING_TRANSFER_TEST_DATABASE_URL";
/// The environment variable that makes PostgreSQL required (`require`).
pub const REQUIRE_VAR: &str = "BEARING_TRANSFER_POSTGRES_TEST";

/// Whether the environment requires the PostgreSQL tests to run.
pub fn required() -> bool {
    std::env::var(REQUIRE_VAR).is_ok_and(|v| v == "require")
}

/// The server URL to test against; `None` (with the reason on stderr) when none is
/// configured. Panics when none is configured but [`required`].
pub fn server_from_env() -> Option<String> {
    match std::env::var(DATABASE_URL_VAR) {
        Ok(url) if !url.is_empty() => Some(url),
        _ if required() => panic!(
            "{REQUIRE_VAR}=require, but {DATABASE_URL_VAR} names no PostgreSQL server to test \
             against"
        ),
        _ => {
            eprintln!(
                "skipped on PostgreSQL: set {DATABASE_URL_VAR}=postgres://… to run this test \
                 against a PostgreSQL server"
            );
            None
        }
    }
}

/// The URL of database `name` on the server of `server_url` (same user, host, port and
/// parameters).
pub fn with_database(server_url: &str, name: &str) -> String {
    let (scheme, rest) = server_url
        .split_once("://")
        .unwrap_or(("postgres", server_url));
    let (location, query) = match rest.split_once('?') {
        Some((location, query)) => (location, Some(query)),
        None => (rest, None),
    };
    let authority = location.split_once('/').map_or(location, |(a, _)| a);
    match query {
        Some(query) => format!("{scheme}://{authority}/{name}?{query}"),
        None => format!("{scheme}://{authority}/{name}"),
    }
}

/// A database of its own for one test, on the test server.
#[derive(Debug)]
pub struct ScratchDatabase {
    pub name: String,
    /// Its URL, for the storage configuration.
    pub url: String,
}

impl ScratchDatabase {
    /// Creates a database with a new random name on the server of `server_url`.
    pub async fn create(server_url: &str) -> anyhow::Result<Self> {
        let name = format!("bt_test_{}", uuid::Uuid::new_v4().simple());
        Self::create_named(server_url, &name).await
    }

    /// Creates database `name` (letters, digits and `_`) on the server of `server_url`,
    /// unless it exists already (a test that opens the same database again).
    pub async fn create_named(server_url: &str, name: &str) -> anyhow::Result<Self> {
        anyhow::ensure!(
            !name.is_empty()
                && name.len() <= 63
                && name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'),
            "{name:?} is not a plain database name"
        );
        let mut admin = PgConnection::connect(server_url).await.with_context(|| {
            format!("connecting to the PostgreSQL test server ({DATABASE_URL_VAR})")
        })?;
        let exists: bool =
            sqlx::query_scalar("SELECT EXISTS (SELECT 1 FROM pg_database WHERE datname = $1)")
                .bind(name)
                .fetch_one(&mut admin)
                .await?;
        if !exists {
            // The name is checked above: an identifier that needs no quoting or escaping.
            let created = sqlx::raw_sql(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
                .execute(&mut admin)
                .await;
            match created {
                Ok(_) => {}
                // Created meanwhile by another test opening the same database.
                Err(sqlx::Error::Database(e)) if e.code().as_deref() == Some("42P04") => {}
                Err(e) => return Err(e).with_context(|| format!("creating the database {name}")),
            }
        }
        admin.close().await?;
        Ok(Self {
            name: name.to_owned(),
            url: with_database(server_url, name),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::with_database;

    #[test]
    fn a_database_url_names_another_database_on_the_same_server() {
        assert_eq!(
            with_database("postgres://u@127.0.0.1:5433/postgres", "bt_x"),
            "postgres://u@127.0.0.1:5433/bt_x"
        );
        assert_eq!(
            with_database("postgresql://u:p@h/db?sslmode=disable", "bt_x"),
            "postgresql://u:p@h/bt_x?sslmode=disable"
        );
        assert_eq!(
            with_database("postgres://h:1", "bt_x"),
            "postgres://h:1/bt_x"
        );
    }
}
