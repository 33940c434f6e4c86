//! The HTTP service around the domain: storage, blob store, durable jobs, HTTP API,
//! reports and the web page.
//!
//! Layers, outside in:
//! - [`http`]: axum routes, extractors, RFC 9457 problem details, the OpenAPI document;
//! - [`jobs`]: the job kinds, their handlers (evaluate, decode) and the workers;
//! - [`content`], [`protocols`], [`reports`]: what uploads are, the survey library's
//!   documents as stored, comparisons and CSV;
//! - [`storage`] (one trait, one implementation per database) and [`blobs`] (the
//!   content-addressed file store);
//! - [`app`]: start-up, shared by `serve` and the integration tests;
//! - [`web`]: the browser page.

pub mod app;
pub mod auth;
pub mod blobs;
pub mod config;
pub mod content;
pub mod demo;
pub mod http;
pub mod jobs;
pub mod protocols;
pub mod reports;
pub mod storage;
pub mod telemetry;
pub mod time;
pub mod web;
pub mod workflow;
