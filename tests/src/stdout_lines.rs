//! A child's stdout as lines, read as they come.

/// Starts `command` with its stdout piped and returns it with a channel of its lines, read
/// on a thread of their own (so a test can wait for a line and act while it runs).
pub fn spawn_with_lines(
    command: &mut std::process::Command,
) -> (std::process::Child, std::sync::mpsc::Receiver<String>) {
    use std::io::BufRead;
    let mut child = command
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("spawn the binary");
    let stdout = std::io::BufReader::new(child.stdout.take().expect("piped stdout"));
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in stdout.lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    (child, rx)
}

/// The lines still to come from a reader of `spawn_with_lines` once its child has ended:
/// the reader thread ends with the pipe, so this waits for it (at most `within`, for a
/// pipe a grandchild still holds) rather than taking only what has arrived so far.
pub fn remaining_lines(
    rx: &std::sync::mpsc::Receiver<String>,
    within: std::time::Duration,
) -> Vec<String> {
    let deadline = std::time::Instant::now() + within;
    let mut lines = Vec::new();
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match rx.recv_timeout(left) {
            Ok(line) => lines.push(line),
            Err(_) => return lines,
        }
    }
}
