//! Where job computations run: each on a thread of its own, not on the runtime's blocking
//! pool. The pool also carries the file writes of uploads and the reads of downloads;
//! with a thousand of those queued a decode or a navigation would wait behind them. A
//! worker runs one job at a time, so there are as many computation threads as workers
//! (plus, briefly, one that was asked to stop and has not reached its next check yet).

use super::handler::{JobFailure, JobProgress};
use std::io::Read;
use std::panic::AssertUnwindSafe;

/// Runs `work` on a new thread named for the job step and waits for it without blocking
/// the runtime. A panic is a bug that the same input would trigger again, so it is a
/// permanent failure naming the step.
pub async fn on_own_thread<T, F>(step: &'static str, work: F) -> Result<T, JobFailure>
where
    T: Send + 'static,
    F: FnOnce() -> T + Send + 'static,
{
    let (sender, receiver) = tokio::sync::oneshot::channel();
    std::thread::Builder::new()
        .name(format!("job-{step}"))
        .spawn(move || {
            let _ = sender.send(std::panic::catch_unwind(AssertUnwindSafe(work)));
        })
        .map_err(|e| JobFailure::Transient(format!("starting a thread for the {step}: {e}")))?;
    match receiver.await {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(panic)) => {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "no message".to_owned());
            Err(JobFailure::Permanent(format!(
                "the {step} failed with an internal error (a bug, logged as a panic): {}",
                crate::bounded::quoted(&message)
            )))
        }
        Err(_) => Err(JobFailure::Transient(format!(
            "the {step} thread ended without a result"
        ))),
    }
}

/// A reader that fails once the job is asked to stop, so a computation that only reads
/// (a decode's pass over the recording) ends at its next read instead of running to the
/// end beside the job's successor.
pub struct StopOnCancel<R> {
    pub inner: R,
    pub progress: JobProgress,
}

/// The error [`StopOnCancel`] reads fail with.
#[derive(Debug)]
pub struct Stopped;

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("the job was asked to stop (cancelled, or taken over by another worker)")
    }
}

impl std::error::Error for Stopped {}

impl<R: Read> Read for StopOnCancel<R> {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        if self.progress.is_cancelled() {
            return Err(std::io::Error::other(Stopped));
        }
        self.inner.read(out)
    }
}

/// Where `value` stops reading back from its JSON: serde writes NaN and infinity as
/// `null`, which does not read back as a number, so a value holding one would be stored
/// and then be unreadable. Returns the path of the first such value, `None` when the whole
/// value reads back.
pub fn unreadable_path<T: serde::Serialize + serde::de::DeserializeOwned>(
    value: &T,
) -> Option<String> {
    let json = match serde_json::to_value(value) {
        Ok(json) => json,
        Err(e) => return Some(format!("the top level (it does not serialise: {e})")),
    };
    match serde_path_to_error::deserialize::<_, T>(&json) {
        Ok(_) => None,
        Err(e) => Some(format!("{} ({})", e.path(), e.inner())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn results_come_back_and_panics_are_permanent() {
        assert_eq!(on_own_thread("test", || 42).await, Ok(42));
        let failure = on_own_thread("decode", || -> u8 { panic!("index out of bounds") })
            .await
            .unwrap_err();
        assert!(
            matches!(&failure, JobFailure::Permanent(m) if m.contains("decode") && m.contains("index out of bounds")),
            "{failure:?}"
        );
    }

    #[test]
    fn non_finite_values_are_found_by_their_path() {
        #[derive(serde::Serialize, serde::Deserialize)]
        struct Travel {
            heading_change_deg: f64,
        }
        #[derive(serde::Serialize, serde::Deserialize)]
        struct Solution {
            travels: Vec<Travel>,
        }
        let mut solution = Solution {
            travels: vec![
                Travel {
                    heading_change_deg: 1.0,
                },
                Travel {
                    heading_change_deg: 2.0,
                },
            ],
        };
        assert_eq!(unreadable_path(&solution), None);
        solution.travels[1].heading_change_deg = f64::NAN;
        let at = unreadable_path(&solution).unwrap();
        assert!(at.starts_with("travels[1].heading_change_deg"), "{at}");
    }

    #[test]
    fn reads_stop_once_cancelled() {
        let (progress, _) = JobProgress::new();
        let mut reader = StopOnCancel {
            inner: &b"abcdef"[..],
            progress: progress.clone(),
        };
        let mut buf = [0u8; 3];
        assert_eq!(reader.read(&mut buf).unwrap(), 3);
        progress.cancel();
        let error = reader.read(&mut buf).unwrap_err();
        assert!(error.get_ref().unwrap().is::<Stopped>());
    }
}
