//! [`LoggerThread`]: the non-real-time thread that drains the control
//! loop's queue into an [`McapLogger`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use perimo_controller::rtqueue::Consumer;

use crate::{LogAttachment, LogRecord, McapLogError, McapLogStats, McapLogger};

/// A non-real-time thread that drains a log queue into an [`McapLogger`]
/// every `poll_period` until [`LoggerThread::finish`] is called or the
/// producer is dropped, then writes the remaining records and the summary.
///
/// # Example
///
/// ```no_run
/// use perimo_log::{LogRecord, LoggerThread, McapLogger};
/// use std::time::Duration;
///
/// let (mut tx, rx) = perimo_controller::rtqueue::channel::<LogRecord>(4096);
/// let logger = McapLogger::create("run.mcap")?;
/// let thread = LoggerThread::spawn(logger, rx, Duration::from_millis(20))?;
/// // ... the control loop calls tx.push(record) ...
/// let stats = thread.finish()?;
/// # Ok::<(), perimo_log::McapLogError>(())
/// ```
#[derive(Debug)]
pub struct LoggerThread {
    stop: Arc<AtomicBool>,
    failed: Arc<Failure>,
    /// Attachments to write after the last record ([`LoggerThread::finish_with`]).
    last_attachments: Arc<Mutex<Vec<LogAttachment>>>,
    handle: JoinHandle<Result<McapLogStats, McapLogError>>,
}

/// Set by the thread when a write fails, so that the loop can say so at
/// once rather than at [`LoggerThread::finish`].
#[derive(Debug, Default)]
struct Failure {
    flag: AtomicBool,
    message: Mutex<Option<String>>,
}

impl LoggerThread {
    /// Starts the thread (named `perimo-mcap`).
    pub fn spawn(
        mut logger: McapLogger,
        mut queue: Consumer<LogRecord>,
        poll_period: Duration,
    ) -> Result<LoggerThread, McapLogError> {
        let stop = Arc::new(AtomicBool::new(false));
        let stop_flag = Arc::clone(&stop);
        let failed = Arc::new(Failure::default());
        let report = Arc::clone(&failed);
        let last_attachments = Arc::new(Mutex::new(Vec::new()));
        let attachments = Arc::clone(&last_attachments);
        let handle = std::thread::Builder::new()
            .name("perimo-mcap".to_owned())
            .spawn(move || {
                let result = (|| loop {
                    let stopping = stop_flag.load(Ordering::Acquire) || queue.is_abandoned();
                    logger.drain(&mut queue)?;
                    if stopping {
                        // The final drain above ran after the stop was seen.
                        logger.drain(&mut queue)?;
                        let pending = attachments
                            .lock()
                            .map(|mut a| std::mem::take(&mut *a))
                            .unwrap_or_default();
                        for a in &pending {
                            logger.attach(a)?;
                        }
                        return logger.finish();
                    }
                    std::thread::sleep(poll_period);
                })();
                if let Err(e) = &result {
                    if let Ok(mut m) = report.message.lock() {
                        *m = Some(e.to_string());
                    }
                    report.flag.store(true, Ordering::Release);
                }
                result
            })
            .map_err(McapLogError::Spawn)?;
        Ok(LoggerThread {
            stop,
            failed,
            last_attachments,
            handle,
        })
    }

    /// Whether writing has failed (a full disk, a removed directory): the
    /// thread has stopped and what is queued from then on is dropped. Cheap
    /// (an atomic load) and allocation-free: a control loop may poll it.
    #[must_use]
    pub fn has_failed(&self) -> bool {
        self.failed.flag.load(Ordering::Acquire)
    }

    /// What failed, once [`LoggerThread::has_failed`] is true.
    #[must_use]
    pub fn failure(&self) -> Option<String> {
        self.failed.message.lock().ok().and_then(|m| m.clone())
    }

    /// Asks the thread to write what is queued, finish the file and exit;
    /// waits for it and returns the log's statistics.
    pub fn finish(self) -> Result<McapLogStats, McapLogError> {
        self.finish_with(Vec::new())
    }

    /// As [`LoggerThread::finish`], attaching `attachments` (e.g. the
    /// skill the run saved) after the last record.
    pub fn finish_with(
        self,
        attachments: Vec<LogAttachment>,
    ) -> Result<McapLogStats, McapLogError> {
        if let Ok(mut a) = self.last_attachments.lock() {
            *a = attachments;
        }
        self.stop.store(true, Ordering::Release);
        self.handle
            .join()
            .map_err(|_| McapLogError::ThreadPanicked)?
    }
}
