//! The HTTP service around the domain: storage, blob store, durable jobs, HTTP API,
//! reports and the web page.
//!
//! Layers, outside in (each imports only from the layers below it):
//! - [`app`] (start-up, shared by `serve` and the integration tests), [`web`] (the browser
//!   page), [`demo`];
//! - [`http`]: axum routes, extractors, RFC 9457 problem details (the one conversion of
//!   every middle error into a problem), the OpenAPI document;
//! - [`jobs`]: the handlers of the job kinds (decode, navigate, evaluate) and the workers;
//! - [`workflow`]: the job chain, which job follows which with what inputs and key;
//! - [`content`], [`documents`], [`reports`]: what uploads are; the documents (protocols,
//!   GSI parts, attitude tables, nets) parsed and checked, with errors that say where;
//!   comparisons and CSV;
//! - [`storage`] (one trait, one implementation per database; transactions of
//!   primitives that ask the workflow's [`storage::Chain`] what follows) and [`blobs`]
//!   (the content-addressed file store);
//! - [`json_fields`]: field deserializers for request bodies, below everything.

pub mod app;
pub mod auth;
pub mod blobs;
pub mod config;
pub mod content;
pub mod demo;
pub mod documents;
pub mod http;
pub mod jobs;
pub mod json_fields;
pub mod metrics;
pub mod reports;
pub mod storage;
pub mod telemetry;
pub mod time;
pub mod web;
pub mod workflow;
