//! The handlers of the job kinds and the workers that run them. The queue itself is in the
//! database (see [`crate::service::storage::Storage`]'s job methods); which job follows
//! which, and with what payload, is [`crate::service::workflow`]'s.

mod compute;
mod decode;
mod evaluate;
mod handler;
mod navigate;
mod worker;

pub use crate::service::storage::{DecodeJob, EvaluateJob, JobPayload, NavigateJob};
pub use crate::service::storage::{JobKind, JobState, Trigger};
pub use decode::DecodeHandler;
pub use evaluate::EvaluateHandler;
pub use handler::{JobFailure, JobHandler, JobHandlers, JobProgress};
pub use navigate::{NavigateHandler, navigation_params};
pub use worker::WorkerPool;
