//! Four simulated arms served by one planner: request → first motion tick (and → the
//! `planned` event) with one request at a time, and with four at once (one per arm), in
//! the same run. Run with `cargo bench -p cell-tests --bench four_arms` (after `cargo
//! build --release --workspace`, which builds the binaries it spawns).
//!
//! Four IRB140s stand 1 m apart along y on one long table, each with an executor of its
//! own (simulated driver, no logging) and one `planner serve` for all of them. Each arm is
//! warmed up with one request (the L's precomputation), then: rounds of one request per
//! arm, each sent after the one before it is fully planned (its `planned` event), so one
//! plan is under way at a time; then rounds of four sent together. Every request starts a
//! fresh L on its arm (alternating between two starts) and runs to its end before that
//! arm's next. `FOUR_ARMS_BASELINE=DIR` runs the same with the `planner` (and `executor`)
//! in DIR, an older build, and prints the ratios; `FOUR_ARMS_ROUNDS` sets the rounds of
//! each kind (10).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cell_ipc::services::{self, Pending, StateSubscriber, create_node};
use cell_ipc::{FixedText, PlacementRequest, PlanEvent, PlanEventKind, ServiceNames};
use cell_tests::latency::{first_move_out_ms, summary};
use cell_tests::{Terminated, scratch_dir, unique_root, workspace_binary};

const ARMS: usize = 4;

/// Rounds of each kind (`FOUR_ARMS_ROUNDS`, 10 by default): `ARMS` samples a round.
fn rounds() -> u64 {
    std::env::var("FOUR_ARMS_ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(10)
}

/// The cell: four arms 1 m apart along y.
fn cell_file() -> PathBuf {
    let mut text = String::from("[table]\ny_range_m = [-0.6, 3.6]\n");
    for k in 0..ARMS {
        text += &format!(
            "\n[[arm]]\nname = \"arm{}\"\nbase_position_m = [0.0, {k}.0, 0.0]\n",
            k + 1
        );
    }
    let path = scratch_dir("four-arms").join("cell.toml");
    std::fs::write(&path, text).expect("write the cell file");
    path
}

/// One request's figures (ms from sending it).
#[derive(Clone, Copy)]
struct Sample {
    planned_ms: f64,
    motion_ms: f64,
    /// The planner's own time to the first move, as its `planned` event says.
    first_move_ms: f64,
}

/// A request under way on one arm.
struct Open {
    id: u64,
    sent: Instant,
    pending: Pending<PlacementRequest, PlanEvent>,
    planned: Option<f64>,
    moving: Option<f64>,
    first_move_ms: Option<f64>,
    done: bool,
}

/// Arm `k`'s L, shifted to its base (1 m per arm along y).
fn request(k: usize, id: u64) -> PlacementRequest {
    let (x, y) = if id % 2 == 1 {
        (0.4, -0.15)
    } else {
        (0.45, -0.1)
    };
    let mut r = cell_tests::l_request(id, "l", x, y + k as f64);
    r.goal.y_m += k as f64;
    r.arm = FixedText::truncated(&format!("arm{}", k + 1));
    r
}

struct Cell {
    client: services::RequestClient<PlacementRequest, PlanEvent>,
    states: Vec<StateSubscriber>,
    next_id: u64,
    _node: iceoryx2::node::Node<services::Ipc>,
}

impl Cell {
    fn send(&mut self, k: usize) -> Open {
        self.next_id += 1;
        let id = self.next_id;
        let sent = Instant::now();
        let pending = self.client.send(&request(k, id)).expect("send");
        Open {
            id,
            sent,
            pending,
            planned: None,
            moving: None,
            first_move_ms: None,
            done: false,
        }
    }

    /// Polls `open` (on arm `k`) once: its events and its arm's state.
    fn poll(&self, k: usize, open: &mut Open) {
        while let Some(r) = open.pending.receive().expect("receive") {
            match r.payload().validate().expect("event").0 {
                PlanEventKind::Planned => {
                    open.planned.get_or_insert(ms(open.sent));
                    open.first_move_ms = first_move_out_ms(r.payload().text.to_display());
                }
                kind if kind.is_terminal() => {
                    assert_eq!(
                        kind,
                        PlanEventKind::Done,
                        "{}",
                        r.payload().text.to_display()
                    );
                    open.done = true;
                }
                _ => {}
            }
        }
        if open.moving.is_none()
            && let Some(s) = self.states[k].latest().expect("state")
            && s.payload().active_plan_id == open.id
        {
            open.moving = Some(ms(open.sent));
        }
    }

    /// Polls every open request until `enough` holds for all of them.
    fn until(&self, open: &mut [(usize, Open)], enough: impl Fn(&Open) -> bool) {
        let began = Instant::now();
        while !open.iter().all(|(_, o)| enough(o)) {
            assert!(
                began.elapsed() < Duration::from_secs(120),
                "a request hangs"
            );
            for (k, o) in open.iter_mut() {
                self.poll(*k, o);
            }
            // Polled, not spun: a spinning client takes a core from what it measures.
            std::thread::sleep(Duration::from_micros(50));
        }
    }
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

fn sample(o: &Open) -> Sample {
    Sample {
        planned_ms: o.planned.unwrap_or(f64::NAN),
        motion_ms: o.moving.unwrap_or(f64::NAN),
        first_move_ms: o.first_move_ms.unwrap_or(f64::NAN),
    }
}

/// (one at a time, four at once) with the binaries in `baseline` (or this build's).
fn measure(baseline: Option<&Path>) -> (Vec<Sample>, Vec<Sample>) {
    let cell = cell_file();
    let root = unique_root("four-arms");
    let binary = |name: &str| {
        baseline
            .map(|dir| dir.join(name))
            .filter(|p| p.exists())
            .unwrap_or_else(|| workspace_binary(name))
    };
    let spawn = |name: &str, args: &[&str]| {
        Command::new(binary(name))
            .args(args)
            .args(["--root", &root, "--log-sink", "none", "--config"])
            .arg(&cell)
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {name}: {e}"))
    };
    let mut children: Vec<_> = (1..=ARMS)
        .map(|k| spawn("executor", &["--arm", &format!("arm{k}")]))
        .collect();
    children.push(spawn("planner", &["serve"]));
    let _running = Terminated(children);
    let names = ServiceNames::new(&root);
    let node = create_node("four-arms-bench").expect("node");
    let mut cell = Cell {
        client: services::plan_client(&node, &names).expect("client"),
        states: (1..=ARMS)
            .map(|k| services::state_subscriber(&node, &names, &format!("arm{k}")).expect("state"))
            .collect(),
        next_id: 0,
        _node: node,
    };
    std::thread::sleep(Duration::from_millis(1500));
    // Warm-up: each arm's planner precomputes the L once.
    for k in 0..ARMS {
        let mut open = vec![(k, cell.send(k))];
        cell.until(&mut open, |o| o.done);
    }
    let mut single = Vec::new();
    let mut running: Vec<(usize, Open)> = Vec::new();
    for _ in 0..rounds() {
        for k in 0..ARMS {
            // Arm k's last request runs to its end first; the others' keep moving.
            if let Some(at) = running.iter().position(|(arm, _)| *arm == k) {
                let mut last = vec![running.swap_remove(at)];
                cell.until(&mut last, |o| o.done);
                single.push(sample(&last[0].1));
            }
            let mut open = vec![(k, cell.send(k))];
            cell.until(&mut open, |o| o.planned.is_some() && o.moving.is_some());
            running.append(&mut open);
        }
    }
    cell.until(&mut running, |o| o.done);
    single.extend(running.drain(..).map(|(_, o)| sample(&o)));
    let mut together = Vec::new();
    for _ in 0..rounds() {
        let mut open: Vec<(usize, Open)> = (0..ARMS).map(|k| (k, cell.send(k))).collect();
        cell.until(&mut open, |o| o.done);
        together.extend(open.iter().map(|(_, o)| sample(o)));
    }
    (single, together)
}

fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Prints the figures of one build; returns the first-motion medians (single, together).
fn report(label: &str, (single, together): &(Vec<Sample>, Vec<Sample>)) -> (f64, f64) {
    println!("{label}");
    let of = |samples: &[Sample], f: fn(&Sample) -> f64| -> Vec<f64> {
        samples.iter().map(f).filter(|v| v.is_finite()).collect()
    };
    for (what, samples) in [("one at a time", single), ("four at once ", together)] {
        println!(
            "  {what}  request → first motion tick  {}",
            summary(of(samples, |s| s.motion_ms), "ms")
        );
        println!(
            "  {what}  request → planned event      {}",
            summary(of(samples, |s| s.planned_ms), "ms")
        );
        println!(
            "  {what}  first move out (planner's)   {}",
            summary(of(samples, |s| s.first_move_ms), "ms")
        );
    }
    let medians = (
        median(&of(single, |s| s.motion_ms)),
        median(&of(together, |s| s.motion_ms)),
    );
    println!(
        "  first motion median, four at once / one at a time: {:.2}x",
        medians.1 / medians.0
    );
    medians
}

fn main() {
    let this = report("this build", &measure(None));
    if let Ok(dir) = std::env::var("FOUR_ARMS_BASELINE") {
        let before = report(
            &format!("baseline binaries in {dir}"),
            &measure(Some(Path::new(&dir))),
        );
        println!(
            "four at once, first motion median: this build {:.2} ms, baseline {:.2} ms ({:.1}x as fast)",
            this.1,
            before.1,
            before.1 / this.1
        );
    }
}
