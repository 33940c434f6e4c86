//! Integration tests: the real server on 127.0.0.1:0 with a fresh data directory per test,
//! spoken to over HTTP; on SQLite, or on PostgreSQL with
//! `BEARING_TRANSFER_TEST_DATABASE_URL=postgres://…` (a fresh database per test); the files
//! in the data directory, or in an object store with
//! `BEARING_TRANSFER_TEST_BLOB_STORE=s3://…` (a key prefix per test).

#[path = "../server_support/database.rs"]
mod database;
#[path = "../survey_support/example.rs"]
mod example;
mod helpers;
#[path = "../server_support/simulated.rs"]
mod simulated;

mod auth;
mod backup;
mod bad_inputs;
mod blob_store;
mod campaign_navigation;
mod chain;
mod cli;
mod field;
mod field_files;
mod files;
mod flow;
mod gsi;
mod hardening;
mod jobs;
mod migrate_data;
mod navigations;
mod net_formats;
mod openapi;
mod operations;
mod pages;
mod plots;
mod position_transfer;
mod processes;
mod retire;
mod revisions;
