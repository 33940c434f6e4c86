//! Bearing transfer down a shaft by a strapdown IMU and theodolite autocollimation.
//!
//! # Layers
//!
//! Inside out; each imports only from those before it (drawn with the job chain in
//! `ARCHITECTURE.md` at the repository's root):
//! - pure domain code, with no I/O and no async, usable from the offline CLI:
//!   [`units`], [`geodesy`], [`imu`] (formats and the sample model), [`nav`] (alignment,
//!   strapdown, Kalman filter, smoother, simulator), [`survey`] (direction sets, transfer,
//!   screening, budgets, the campaign evaluation, the survey simulator);
//! - SVG figures of results: [`plots`] (pure, used by the service's reports);
//! - [`pipeline`]: the pure join of recording → navigation → evaluation → figures, and
//!   the simulated campaign with its survey;
//! - the service around it: [`service`] — storage and blobs; documents and uploads; the
//!   job chain (`service::workflow`); job handlers and workers; HTTP; reports; web page;
//! - [`cli`], the command line that drives both.
//!
//! Where a new job kind, document type or storage backend goes: `ARCHITECTURE.md`.
//!
//! # Glossary
//!
//! One name per thing; where two types share a word, the module says which.
//! - **campaign** — a survey at one shaft: `service::storage::Campaign` is its record (head
//!   position, net selection). A simulated campaign is planned from a
//!   `nav::sim::CampaignConfig` into a `nav::sim::MotionPlan` (stops, travels, the analytic
//!   trajectory), with `nav::sim::CampaignTruth` its answer.
//! - **net version / lineage** — one published set of point coordinates
//!   (`survey::Net` in the domain, `NetVersionRecord` stored); a lineage is the chain of its
//!   revisions. The **net version in force** for a campaign is its pinned version or its
//!   lineage's newest (`service::workflow::net_version_in_force`).
//! - **protocol** — the surveyors' record of a campaign (`survey::Protocol`): stations, far
//!   targets, set measurements, runs with travel windows. A **set measurement** is the
//!   direction sets at one station at one stop; a **GSI part** is a Leica GSI file holding
//!   one set measurement, joined to the protocol by `survey::set_parts`.
//! - **set-up** — which stations are head and foot and what the instrument calls the
//!   targets at each (`survey::setup::CampaignSetup`); a **GSI session** is a station's whole
//!   session in one GSI file (`survey::gsi_session`); with a navigation's stops they are
//!   **assembled** into a protocol (`pipeline::assembly::ProtocolAssembly`).
//! - **run** — head → foot → head; its **travels** are the descent and the ascent. A
//!   **stop** is a stationary period of the cage (`nav::segmentation::Stop`).
//! - **heading input** — what gives the heading changes per travel
//!   (`survey::HeadingInput`): the protocol itself, an attitude table, or a navigation.
//! - **navigation** — the strapdown solution of one IMU recording
//!   (`nav::NavigationSolution`, one `nav::NavigationEpoch` per output epoch, configured by
//!   `nav::NavigationConfig`, failing with `nav::NavigationError`; the strapdown state is a
//!   `nav::NavigationState`); `nav::navigate` computes it in memory,
//!   `pipeline::navigation::navigate_recording` streams a recording through it, and the
//!   service stores it under a cache key (`NavigationRecord`).
//! - **evaluation** — the transfer t_u of a campaign: `survey::evaluate` computes a
//!   `survey::Evaluation` (result types in `survey::result`); the service stores it as an
//!   `EvaluationRecord` with its provenance.
//! - **job** — a row of the durable queue (`service::storage::Job`) of a `JobKind`, whose
//!   payload is the `service::storage::JobPayload` of that kind; the **job chain** is which
//!   job follows which (`service::workflow`).
//! - **file format / analysis** — what the service recognised in an upload
//!   (`service::storage::FileFormat`) and what its inspection or decoding found
//!   (`service::storage::FileAnalysis`); a stored JSON document an older version wrote in
//!   a shape this one does not read is a `service::storage::Stored::Unread`.
//! - **document** — what an upload holds, parsed and checked (`service::documents`); its
//!   faults are a `DocumentError` with locations.
//! - **facts** — what a campaign holds as the workflow's rules read it
//!   (`service::storage::CampaignFacts`), read inside the transaction that asks.
//!
//! Equation and table numbers in doc comments refer to the 2005 TU München dissertation
//! the method comes from; `docs/method.md` gives its terms, formulas and reference values.

pub mod bounded;
pub mod build_info;
pub mod cli;
pub mod geodesy;
pub mod imu;
pub mod nav;
pub mod pipeline;
pub mod plots;
pub mod service;
pub mod survey;
pub mod units;
