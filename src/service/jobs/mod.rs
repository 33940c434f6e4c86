//! The durable job queue's kinds, handlers and workers. The queue itself is in the
//! database (see [`crate::service::storage::Storage`]'s job methods).

mod compute;
mod decode;
mod evaluate;
mod handler;
mod kind;
mod navigate;
mod worker;

pub use decode::DecodeHandler;
pub use evaluate::EvaluateHandler;
pub use handler::{JobFailure, JobHandler, JobHandlers, JobProgress};
pub use kind::{DecodeJob, EvaluateJob, JobKind, JobState, NavigateJob, Trigger};
pub use navigate::{NavigateHandler, PROTOCOL_STOP_MARGIN_S, navigation_params};
pub use worker::WorkerPool;
