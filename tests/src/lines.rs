//! Reading a spawned cell's lines as they come: kept stderr, stdout read up to a line, a
//! child waited for to the end. The two-host tests share them.

use std::io::{BufRead, BufReader};
use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Lines of a child's stderr, kept for the assertions and for a failure's message.
pub fn keep_lines(reader: impl std::io::Read + Send + 'static) -> Arc<Mutex<Vec<String>>> {
    let lines = Arc::new(Mutex::new(Vec::new()));
    let sink = lines.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(reader).lines().map_while(Result::ok) {
            sink.lock().expect("lines").push(line);
        }
    });
    lines
}

pub fn wait_for(lines: &Arc<Mutex<Vec<String>>>, text: &str, within: Duration) -> bool {
    let deadline = Instant::now() + within;
    while Instant::now() < deadline {
        if lines
            .lock()
            .expect("lines")
            .iter()
            .any(|l| l.contains(text))
        {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

/// Stdout lines until one contains `text`; all lines read so far go to `seen`.
pub fn read_until(rx: &Receiver<String>, text: &str, within: Duration, seen: &mut Vec<String>) {
    read_until_or(rx, text, within, seen, String::new);
}

/// [`read_until`], with `context` (the other host's log) in the failure's message.
pub fn read_until_or(
    rx: &Receiver<String>,
    text: &str,
    within: Duration,
    seen: &mut Vec<String>,
    context: impl Fn() -> String,
) {
    let deadline = Instant::now() + within;
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match rx.recv_timeout(left) {
            Ok(line) => {
                let found = line.contains(text);
                seen.push(line);
                if found {
                    return;
                }
            }
            Err(_) => break,
        }
    }
    panic!(
        "no line with `{text}` within {within:?}:\n{}\narm host:\n{}",
        seen.join("\n"),
        context()
    );
}

/// The pid of `parent`'s child running `name`.
pub fn child_pid(parent: u32, name: &str) -> u32 {
    let out = std::process::Command::new("pgrep")
        .args(["-P", &parent.to_string(), "-x", name])
        .output()
        .expect("pgrep");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .next()
        .and_then(|l| l.trim().parse().ok())
        .unwrap_or_else(|| panic!("no child `{name}` of pid {parent}"))
}

/// Waits up to 400 s for `child` to exit, collecting its stdout lines; its exit code.
pub fn wait_until_done(
    child: &mut std::process::Child,
    lines: &Receiver<String>,
    seen: &mut Vec<String>,
) -> Option<i32> {
    let deadline = Instant::now() + Duration::from_secs(400);
    let code = loop {
        while let Ok(line) = lines.try_recv() {
            seen.push(line);
        }
        if let Some(status) = child.try_wait().expect("poll the child") {
            break status.code();
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the planner host did not finish:\n{}", seen.join("\n"));
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    // The reader thread may still hold the last lines.
    std::thread::sleep(Duration::from_millis(200));
    while let Ok(line) = lines.try_recv() {
        seen.push(line);
    }
    code
}
