//! [`LoggerThread`]: the non-real-time thread that drains the control
//! loop's queue into an [`McapLogger`].

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use perimo_controller::rtqueue::Consumer;

use crate::{LogRecord, McapLogError, McapLogStats, McapLogger};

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
    handle: JoinHandle<Result<McapLogStats, McapLogError>>,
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
        let handle = std::thread::Builder::new()
            .name("perimo-mcap".to_owned())
            .spawn(move || {
                loop {
                    let stopping = stop_flag.load(Ordering::Acquire) || queue.is_abandoned();
                    logger.drain(&mut queue)?;
                    if stopping {
                        // The final drain above ran after the stop was seen.
                        logger.drain(&mut queue)?;
                        return logger.finish();
                    }
                    std::thread::sleep(poll_period);
                }
            })
            .map_err(McapLogError::Spawn)?;
        Ok(LoggerThread { stop, handle })
    }

    /// Asks the thread to write what is queued, finish the file and exit;
    /// waits for it and returns the log's statistics.
    pub fn finish(self) -> Result<McapLogStats, McapLogError> {
        self.stop.store(true, Ordering::Release);
        self.handle
            .join()
            .map_err(|_| McapLogError::ThreadPanicked)?
    }
}
