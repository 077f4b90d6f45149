//! The soak's chaos thread: at random intervals it picks one of the launch's children and
//! kills it (SIGKILL) or freezes it for one to four seconds (SIGSTOP, then SIGCONT). It
//! signals only the pids the supervision loop hands it, and forgets a pid once killed
//! until the loop reports the restarted child.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rand::Rng;
use rand::rngs::StdRng;

/// What the chaos thread did to a child.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    Kill,
    /// Stopped for this long, then continued.
    Freeze(Duration),
}

/// One act of chaos.
#[derive(Debug, Clone, PartialEq)]
pub struct ChaosEvent {
    /// Seconds since the soak began.
    pub at_s: f64,
    pub target: String,
    pub pid: u32,
    pub action: Action,
}

#[derive(Default)]
struct Board {
    /// Per child: its label, and its pid while it may be signalled.
    targets: Vec<(String, Option<u32>)>,
    events: Vec<ChaosEvent>,
}

/// The running chaos thread.
pub struct Chaos {
    board: Arc<Mutex<Board>>,
    stop: Arc<AtomicBool>,
    thread: JoinHandle<()>,
}

const FREEZE_S: (f64, f64) = (1.0, 4.0);

impl Chaos {
    /// Starts the thread; it strikes at the targets it is given with [`Chaos::set_target`].
    pub fn start(mut rng: StdRng, interval_s: (f64, f64), epoch: Instant) -> Self {
        let board = Arc::new(Mutex::new(Board::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let board = board.clone();
            let stop = stop.clone();
            std::thread::Builder::new()
                .name("chaos".into())
                .spawn(move || {
                    while pause(&stop, rng.random_range(interval_s.0..=interval_s.1)) {
                        strike(&board, &mut rng, epoch);
                    }
                })
                .expect("spawning the chaos thread")
        };
        Self {
            board,
            stop,
            thread,
        }
    }

    /// Target `index`, called `label`, now runs as `pid` and may be signalled.
    pub fn set_target(&self, index: usize, label: &str, pid: u32) {
        let mut board = self.board.lock().expect("chaos board");
        if board.targets.len() <= index {
            board.targets.resize(index + 1, (String::new(), None));
        }
        board.targets[index] = (label.to_string(), Some(pid));
    }

    /// The events since the last call.
    pub fn take_events(&self) -> Vec<ChaosEvent> {
        std::mem::take(&mut self.board.lock().expect("chaos board").events)
    }

    /// Ends the thread (a frozen child is continued first) and returns the events not
    /// yet taken.
    pub fn stop(self) -> Vec<ChaosEvent> {
        self.stop.store(true, Ordering::Relaxed);
        let Self { board, thread, .. } = self;
        let _ = thread.join();
        std::mem::take(&mut board.lock().expect("chaos board").events)
    }
}

/// Sleeps `seconds` unless told to stop; true when the whole pause passed.
fn pause(stop: &AtomicBool, seconds: f64) -> bool {
    let until = Instant::now() + Duration::from_secs_f64(seconds);
    while Instant::now() < until {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    !stop.load(Ordering::Relaxed)
}

fn strike(board: &Mutex<Board>, rng: &mut StdRng, epoch: Instant) {
    let (index, label, pid) = {
        let board = board.lock().expect("chaos board");
        let live: Vec<(usize, &String, u32)> = board
            .targets
            .iter()
            .enumerate()
            .filter_map(|(i, (label, pid))| pid.map(|p| (i, label, p)))
            .collect();
        if live.is_empty() {
            return;
        }
        let (index, label, pid) = live[rng.random_range(0..live.len())];
        (index, label.clone(), pid)
    };
    let action = if rng.random_bool(0.5) {
        Action::Kill
    } else {
        Action::Freeze(Duration::from_secs_f64(
            rng.random_range(FREEZE_S.0..=FREEZE_S.1),
        ))
    };
    let event = ChaosEvent {
        at_s: epoch.elapsed().as_secs_f64(),
        target: label,
        pid,
        action,
    };
    match action {
        Action::Kill => {
            if !send(pid, libc::SIGKILL) {
                return;
            }
            let mut board = board.lock().expect("chaos board");
            board.targets[index].1 = None;
            board.events.push(event);
        }
        Action::Freeze(how_long) => {
            if !send(pid, libc::SIGSTOP) {
                return;
            }
            board.lock().expect("chaos board").events.push(event);
            // Whatever happens meanwhile, the child is continued.
            std::thread::sleep(how_long);
            send(pid, libc::SIGCONT);
        }
    }
}

fn send(pid: u32, signal: libc::c_int) -> bool {
    // SAFETY: kill(2) on a pid of the launch's own child, handed over by the supervision loop.
    unsafe { libc::kill(pid as libc::pid_t, signal) == 0 }
}
