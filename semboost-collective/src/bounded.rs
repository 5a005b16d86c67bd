//! A bound on every collective wait. burn-collective's calls block until all ranks take part;
//! a rank that died never does, so each call runs on its own thread and is abandoned after the
//! timeout (the caller then stops with an error, and exiting the process ends that thread).

use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use crate::error::CollectiveError;

/// Runs `call` on a new thread and waits at most `timeout` for its result.
pub(crate) fn bounded<T, F>(
    operation: String,
    coordinator: &str,
    timeout: Duration,
    call: F,
) -> Result<T, CollectiveError>
where
    T: Send + 'static,
    F: FnOnce() -> Result<T, burn_collective::CollectiveError> + Send + 'static,
{
    let (sender, receiver) = mpsc::channel();
    std::thread::Builder::new()
        .name("semboost-collective".into())
        .spawn(move || {
            // The receiver is gone after a timeout; nothing is left to tell.
            let _ = sender.send(call());
        })
        .map_err(|source| CollectiveError::Io {
            what: "worker thread",
            source,
        })?;
    match receiver.recv_timeout(timeout) {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(e)) => Err(CollectiveError::Collective {
            operation,
            detail: format!("{e:?}"),
        }),
        Err(RecvTimeoutError::Timeout) => Err(CollectiveError::Timeout {
            operation,
            coordinator: coordinator.to_string(),
            waited: timeout,
        }),
        Err(RecvTimeoutError::Disconnected) => Err(CollectiveError::Collective {
            operation,
            detail: "the collective's thread panicked".into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_call_that_never_returns_is_a_timeout() {
        let started = std::time::Instant::now();
        let err = bounded::<(), _>(
            "all-reduce of step 3".into(),
            "127.0.0.1:1",
            Duration::from_millis(200),
            || {
                std::thread::sleep(Duration::from_secs(30));
                Ok(())
            },
        )
        .unwrap_err();
        assert!(started.elapsed() < Duration::from_secs(5));
        let message = err.to_string();
        assert!(message.contains("all-reduce of step 3"), "{message}");
        assert!(message.contains("within 0.2 s"), "{message}");
    }

    #[test]
    fn a_call_that_answers_in_time_gives_its_value() {
        let value = bounded("x".into(), "c", Duration::from_secs(5), || Ok(7)).unwrap();
        assert_eq!(value, 7);
    }
}
