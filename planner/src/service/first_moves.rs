//! Sharing the machine's cores between the arms' workers (#23): a first move is planned
//! as soon as a core is free, and a worker planning the later pieces of a plan lets other
//! arms' first moves go first. [`super::worker`] holds a [`FirstMovePending`] while it
//! plans a first move and calls [`let_first_moves_go`] before each later piece.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// How many of the process's workers are planning a request up to its first move. A worker
/// planning the rest of a streamed plan lets them go first (up to [`YIELD_LIMIT`] a
/// piece): with four arms asking at once on two cores, each first move is out before the
/// others' later pieces are planned, which their arms will not reach for a second.
static FIRST_MOVES_PENDING: AtomicUsize = AtomicUsize::new(0);

/// The longest a piece of a plan's rest waits for other arms' first moves: a long search
/// on one arm never starves another's stream.
const YIELD_LIMIT: Duration = Duration::from_millis(5);

/// First moves being planned, at most one per core of the machine: more at once only
/// share the cores and all come out late, while in turn each comes out as early as the
/// cores allow. A first move waits for a slot up to [`YIELD_LIMIT`] (a long search on one
/// arm never holds another's up longer).
static FIRST_MOVE_SLOTS: (Mutex<usize>, Condvar) = (Mutex::new(0), Condvar::new());

fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Counts a first move as pending while it lives, and holds its slot.
pub struct FirstMovePending {
    slot: bool,
}

impl FirstMovePending {
    pub fn new() -> Self {
        FIRST_MOVES_PENDING.fetch_add(1, Ordering::AcqRel);
        let (active, turn) = &FIRST_MOVE_SLOTS;
        let since = Instant::now();
        let mut active = active.lock().unwrap_or_else(|e| e.into_inner());
        while *active >= cores() {
            let Some(left) = YIELD_LIMIT.checked_sub(since.elapsed()) else {
                return Self { slot: false };
            };
            active = turn
                .wait_timeout(active, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        *active += 1;
        Self { slot: true }
    }

    /// Gives the slot to the next first move.
    fn release_slot(&mut self) {
        if std::mem::take(&mut self.slot) {
            let (active, turn) = &FIRST_MOVE_SLOTS;
            let mut active = active.lock().unwrap_or_else(|e| e.into_inner());
            *active = active.saturating_sub(1);
            turn.notify_one();
        }
    }

    /// The first move went out: its slot goes to the next first move at once, and the
    /// move still counts as pending for `landing` (one executor tick), so that no worker
    /// plans a later piece while the executor takes the move and starts it. Four arms at
    /// once on two cores: the executors take their first segments while the cores are not
    /// busy with the workers' later pieces.
    pub fn sent(mut self, landing: Duration) {
        self.release_slot();
        std::thread::sleep(landing);
    }
}

impl Drop for FirstMovePending {
    fn drop(&mut self) {
        self.release_slot();
        FIRST_MOVES_PENDING.fetch_sub(1, Ordering::AcqRel);
    }
}

/// Waits while other workers plan first moves, up to [`YIELD_LIMIT`].
pub fn let_first_moves_go() {
    let since = Instant::now();
    while FIRST_MOVES_PENDING.load(Ordering::Acquire) > 0 && since.elapsed() < YIELD_LIMIT {
        std::thread::sleep(Duration::from_micros(20));
    }
}
