//! A spinner for steps that may take long (a large mesh): shown on a terminal only, and
//! only once the step has run for a second, so quick commands print nothing extra.

use std::sync::mpsc;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// How long a step runs before its spinner appears.
const QUIET_FOR: Duration = Duration::from_secs(1);

/// Runs `work`, showing `label` with a spinner and the time taken if it lasts past a second
/// and stderr is a terminal.
pub fn slow<T>(label: &str, work: impl FnOnce() -> T) -> T {
    if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        return work();
    }
    let (done, finished) = mpsc::channel::<()>();
    let label = label.to_string();
    let spinner = std::thread::spawn(move || {
        if finished.recv_timeout(QUIET_FOR) != Err(mpsc::RecvTimeoutError::Timeout) {
            return;
        }
        let bar = ProgressBar::new_spinner();
        if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
            bar.set_style(style);
        }
        bar.set_message(label);
        // Until the step ends (or its sender is dropped).
        while finished.recv_timeout(Duration::from_millis(100))
            == Err(mpsc::RecvTimeoutError::Timeout)
        {
            bar.tick();
        }
        bar.finish_and_clear();
    });
    let out = work();
    let _ = done.send(());
    let _ = spinner.join();
    out
}
