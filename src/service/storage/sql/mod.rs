//! The statements and transactions of the storage, written once for both databases and
//! compiled once per backend: `sqlite/mod.rs` and `postgres/mod.rs` each include this
//! module (`#[path]`), each time with that backend's `Store`, `Db`, `Conn` and the few
//! statements that differ (how a write transaction starts, how a claim locks its row, how
//! a backup is taken, how other processes hear of new jobs), so the SQL, the fencing and
//! the transactions' order are the same on both and are read, and tested, once.
//!
//! What the including module supplies, by these names: `Store` (its storage, with a
//! `pool` and the methods `write_tx`, `claim_tx`, `migrate_impl`, `backup_into_impl` and
//! `job_wakeups_impl`), `Db` and `Conn` (its sqlx database and connection), `QueryResult`,
//! `CLAIM_LOCK` (what a claim's pick appends to lock its job) and, for the tests,
//! `test_storage`. (New jobs are announced by the schema where the database can: the
//! PostgreSQL migration's trigger.)

mod campaigns;
mod evaluations;
mod facts;
mod files;
mod jobs;
mod navigations;
mod nets;
mod storage;
#[cfg(test)]
pub(crate) mod tests;
mod tokens;

#[cfg(test)]
use super::test_storage;
use super::{CLAIM_LOCK, Conn, Db, QueryResult, Store};
use crate::service::storage::rows::{self, conflict_on_unique, json, opt_uuid, to_json_text, uuid};
use crate::service::storage::{Result, StorageError};
