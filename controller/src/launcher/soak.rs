//! `cell soak`: the supervised cell under chaos for a set time.
//!
//! Random tasks on the built-in parts run through the same launch as `cell run`, a few
//! in flight at a time, while a chaos thread at random intervals kills the planner or an
//! executor with SIGKILL, or freezes one for a few seconds with SIGSTOP/SIGCONT. It
//! signals only this launch's own children, by the pids the supervision loop holds.
//!
//! The report ([`SoakReport`]) says:
//! - what became of every task, and how many hung (reached the task timeout);
//! - the chaos done and each child's restarts;
//! - the time from each kill to the next completed task;
//! - each process's resident memory over its life;
//! - what the run left in shared memory.
//!
//! [`SoakReport::verdict`] names every way the soak failed.

mod chaos;
mod memory;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use cell_config::{Cell, TaskConfig};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::children::Supervised;
use super::tasks::{Next, RunOptions, TaskFeed, TaskResult};
use chaos::{Action, Chaos, ChaosEvent};
use memory::{MemoryWatch, ProcessMemory, RSS_CHECKED_LIFE};

/// Options of `cell soak`.
pub struct SoakOptions {
    /// Cell file, root, task timeout and logging, as for `cell run`.
    pub run: RunOptions,
    /// How long new tasks are started and chaos is done.
    pub duration: Duration,
    /// Seed of the tasks and the chaos: the same seed draws the same sequence.
    pub seed: u64,
    /// Chaos events come this far apart, drawn uniformly (s).
    pub chaos_interval_s: (f64, f64),
}

/// Tasks kept queued or open at once: enough to keep the planner ahead of the arm, few
/// enough that a task stuck behind a kill shows as hung.
const TASKS_IN_FLIGHT: usize = 3;

/// Once the soak's time is up, tasks started only to see service after a late kill.
const EXTRA_TASKS: usize = 5;

/// A long-lived process may grow this much between a quarter of its life and its end
/// (KiB): caches of newly seen parts fill early; steady growth past that is a leak.
pub const RSS_GROWTH_BOUND_KIB: u64 = 16 * 1024;

/// The built-in parts of the planner (`planner parts`): every one has at least four
/// planar placements.
const PARTS: [&str; 8] = ["l", "el", "3t", "3ts", "3t2s", "cross", "t", "1t1p"];
const PLACEMENTS_OF_EVERY_PART: u32 = 4;

/// Start and goal areas of the default tasks (x, y in m): the goals of one lane are clear
/// of the other lanes' starts, so an interrupted task leaves the hand out of the way.
const LANES: [([f64; 2], [f64; 2]); 3] = [
    ([0.45, -0.1], [0.5, 0.05]),
    ([0.6, -0.3], [0.65, -0.1]),
    ([0.35, -0.3], [0.3, -0.05]),
];
const LANE_JITTER_M: f64 = 0.03;

/// What the soak saw.
#[derive(Debug, Clone)]
pub struct SoakReport {
    pub seed: u64,
    pub duration_s: f64,
    /// Outcome text ("done", "failed: GoalUnreachable", "aborted: ExecutorGone", …) → count.
    pub outcomes: BTreeMap<String, usize>,
    /// Tasks that reached the task timeout.
    pub hung: usize,
    /// Done tasks whose part ended off its goal.
    pub off_goal: usize,
    pub chaos: Vec<ChaosEvent>,
    /// Child label → restarts.
    pub restarts: Vec<(String, u32)>,
    /// Per SIGKILL: seconds until the next task was done (None: none was).
    pub recoveries: Vec<(ChaosEvent, Option<f64>)>,
    /// Parts left in the hand by an aborted task that the cell put down.
    pub put_down: usize,
    pub memory: Vec<ProcessMemory>,
    /// Files in /dev/shm and /tmp/iceoryx2 that were not there before (beyond global_mgmt).
    pub leftovers: Vec<String>,
}

/// The random tasks, and the bookkeeping of kills and completions.
struct SoakFeed {
    rng: StdRng,
    deadline: Instant,
    started: Instant,
    count: usize,
    extra: usize,
    chaos: Option<Chaos>,
    /// Pid of each child as last seen, to tell chaos about restarted ones.
    seen_pids: Vec<u32>,
    events: Vec<ChaosEvent>,
    recoveries: Vec<(ChaosEvent, Option<f64>)>,
    restarts: Vec<(String, u32)>,
    memory: MemoryWatch,
}

impl SoakFeed {
    fn random_task(&mut self) -> TaskConfig {
        self.count += 1;
        let (from, to) = LANES[self.rng.random_range(0..LANES.len())];
        let part = PARTS[self.rng.random_range(0..PARTS.len())];
        let support = ["planar", "pin", "mixed"][self.rng.random_range(0..3)];
        let mut pose = |xy: [f64; 2]| {
            [
                xy[0] + self.rng.random_range(-LANE_JITTER_M..=LANE_JITTER_M),
                xy[1] + self.rng.random_range(-LANE_JITTER_M..=LANE_JITTER_M),
                self.rng
                    .random_range(-std::f64::consts::PI..std::f64::consts::PI),
                f64::from(self.rng.random_range(0..PLACEMENTS_OF_EVERY_PART)),
            ]
        };
        let (from, to) = (pose(from), pose(to));
        TaskConfig {
            name: format!("soak {} {part} {support}", self.count),
            arm: None,
            object: part.to_string(),
            scale: 1.0,
            from: Some(from),
            to,
            support: support.to_string(),
        }
    }

    /// Takes the chaos thread's events; the kills among them wait for a completed task.
    fn collect_events(&mut self) {
        let Some(chaos) = &self.chaos else { return };
        let events = chaos.take_events();
        self.record(events);
    }

    fn record(&mut self, events: Vec<ChaosEvent>) {
        for event in events {
            if event.action == Action::Kill {
                self.recoveries.push((event.clone(), None));
            }
            self.events.push(event);
        }
    }

    fn unanswered_kills(&self) -> bool {
        self.recoveries.iter().any(|(_, r)| r.is_none())
    }

    fn stop_chaos(&mut self) {
        if let Some(chaos) = self.chaos.take() {
            let rest = chaos.stop();
            self.record(rest);
        }
    }
}

impl TaskFeed for SoakFeed {
    fn next(&mut self, unsettled: usize) -> Next {
        if Instant::now() < self.deadline {
            return if unsettled < TASKS_IN_FLIGHT {
                Next::Task(self.random_task())
            } else {
                Next::Later
            };
        }
        self.stop_chaos();
        if !self.unanswered_kills() {
            return Next::End;
        }
        // A kill late in the soak: run a few more tasks to see service come back.
        if unsettled == 0 && self.extra < EXTRA_TASKS {
            self.extra += 1;
            return Next::Task(self.random_task());
        }
        if unsettled == 0 {
            Next::End
        } else {
            Next::Later
        }
    }

    fn watch(&mut self, processes: &[Supervised]) {
        self.collect_events();
        self.seen_pids.resize(processes.len(), 0);
        // The cell's own processes; a simulated robot controller is the robot, not the cell.
        let cell_processes = processes
            .iter()
            .enumerate()
            .filter(|(_, p)| p.label.starts_with("executor ") || p.label == "planner");
        for (i, p) in cell_processes {
            if self.seen_pids[i] != p.pid() {
                self.seen_pids[i] = p.pid();
                if let Some(chaos) = &self.chaos {
                    chaos.set_target(i, &p.label, p.pid());
                }
            }
        }
        self.restarts = processes
            .iter()
            .map(|p| (p.label.clone(), p.restarts))
            .collect();
        self.memory.sample(processes);
    }

    fn settled(&mut self, result: &TaskResult) {
        self.collect_events();
        if result.outcome != "done" {
            return;
        }
        if !result.success {
            let at = self.started.elapsed().as_secs_f64();
            let error = result
                .pose_error
                .map_or("no part pose".to_string(), |(m, deg)| {
                    format!("{:.2} mm {:.2}°", m * 1e3, deg)
                });
            let recent: Vec<String> = self
                .events
                .iter()
                .filter(|e| at - e.at_s < 30.0)
                .map(|e| format!("{:?} {} at {:.1} s", e.action, e.target, e.at_s))
                .collect();
            println!(
                "off goal   {} at {at:.1} s: {error}; chaos in the 30 s before: {}",
                result.name,
                recent.join(", ")
            );
        }
        let now = self.started.elapsed().as_secs_f64();
        for (kill, recovery) in self.recoveries.iter_mut().filter(|(_, r)| r.is_none()) {
            *recovery = Some(now - kill.at_s);
        }
    }
}

/// Runs the soak; an error only when the cell could not be run at all.
pub fn soak(options: &SoakOptions) -> anyhow::Result<SoakReport> {
    let cell = Cell::load(options.run.config.as_deref())?;
    let before = memory::ipc_files();
    let started = Instant::now();
    let mut rng = StdRng::seed_from_u64(options.seed);
    let chaos_rng = StdRng::seed_from_u64(rng.random());
    let mut feed = SoakFeed {
        rng,
        deadline: started + options.duration,
        started,
        count: 0,
        extra: 0,
        chaos: Some(Chaos::start(chaos_rng, options.chaos_interval_s, started)),
        seen_pids: Vec::new(),
        events: Vec::new(),
        recoveries: Vec::new(),
        restarts: Vec::new(),
        memory: MemoryWatch::new(),
    };
    let outcome = super::launch(&options.run, &cell, &mut feed);
    feed.stop_chaos();
    let run = outcome?;
    let leftovers: Vec<String> = memory::ipc_files()
        .difference(&before)
        .filter(|f| !f.ends_with("global_mgmt"))
        .cloned()
        .collect();
    let mut outcomes = BTreeMap::new();
    for r in &run.tasks {
        *outcomes.entry(r.outcome.clone()).or_insert(0) += 1;
    }
    Ok(SoakReport {
        seed: options.seed,
        duration_s: started.elapsed().as_secs_f64(),
        hung: run
            .tasks
            .iter()
            .filter(|r| r.outcome.starts_with(super::tasks::TIMED_OUT))
            .count(),
        off_goal: run
            .tasks
            .iter()
            .filter(|r| r.outcome == "done" && !r.success)
            .count(),
        outcomes,
        chaos: feed.events,
        restarts: feed.restarts,
        recoveries: feed.recoveries,
        put_down: run.recoveries,
        memory: feed.memory.finish(),
        leftovers,
    })
}

impl SoakReport {
    /// Every way the soak failed; empty when it passed.
    pub fn verdict(&self) -> Vec<String> {
        let mut failures = Vec::new();
        if self.hung > 0 {
            failures.push(format!("{} task(s) hung", self.hung));
        }
        if self.outcomes.get("done").copied().unwrap_or(0) == 0 {
            failures.push("no task was done".to_string());
        }
        if self.off_goal > 0 {
            failures.push(format!(
                "{} done task(s) left the part off its goal",
                self.off_goal
            ));
        }
        let unanswered = self.recoveries.iter().filter(|(_, r)| r.is_none()).count();
        if unanswered > 0 {
            failures.push(format!(
                "{unanswered} kill(s) were never followed by a done task"
            ));
        }
        for m in self.memory.iter().filter(|m| m.checked()) {
            let growth = m.growth_kib();
            if growth > RSS_GROWTH_BOUND_KIB {
                failures.push(format!(
                    "{} (pid {}) grew {} MiB over {:.0} s, past the bound of {} MiB",
                    m.label,
                    m.pid,
                    growth / 1024,
                    m.life_s,
                    RSS_GROWTH_BOUND_KIB / 1024
                ));
            }
        }
        if !self.leftovers.is_empty() {
            failures.push(format!(
                "{} iceoryx2 file(s) left behind: {}",
                self.leftovers.len(),
                self.leftovers.join(", ")
            ));
        }
        failures
    }

    /// The report as the operator reads it.
    pub fn text(&self) -> String {
        let count =
            |pred: &dyn Fn(&ChaosEvent) -> bool| self.chaos.iter().filter(|e| pred(e)).count();
        let total: usize = self.outcomes.values().sum();
        let mut out = format!(
            "soak: {:.1} min, seed {}, {total} tasks\n",
            self.duration_s / 60.0,
            self.seed
        );
        for (outcome, n) in &self.outcomes {
            out.push_str(&format!("  {n:>5}  {outcome}\n"));
        }
        out.push_str(&format!("  hung: {}\n", self.hung));
        let mut targets: Vec<&str> = self.chaos.iter().map(|e| e.target.as_str()).collect();
        targets.sort();
        targets.dedup();
        out.push_str(&format!("chaos: {} events\n", self.chaos.len()));
        for target in targets {
            out.push_str(&format!(
                "  {target}: {} SIGKILL, {} SIGSTOP/SIGCONT\n",
                count(&|e| e.target == target && e.action == Action::Kill),
                count(&|e| e.target == target && e.action != Action::Kill),
            ));
        }
        let restarts: Vec<String> = self
            .restarts
            .iter()
            .map(|(label, n)| format!("{label} {n}"))
            .collect();
        out.push_str(&format!("restarts: {}\n", restarts.join(", ")));
        out.push_str(&format!(
            "held parts put down by the cell: {}\n",
            self.put_down
        ));
        let answered: Vec<f64> = self.recoveries.iter().filter_map(|(_, r)| *r).collect();
        match answered.iter().copied().reduce(f64::max) {
            Some(worst) => out.push_str(&format!(
                "kill → next done task: worst {worst:.1} s, median {:.1} s over {} kills\n",
                median(&answered),
                answered.len()
            )),
            None => out.push_str("kill → next done task: no kills answered\n"),
        }
        out.push_str(&format!(
            "memory (RSS MiB at start / a quarter of its life / end; bound: growth ≤ {} MiB from the quarter on, for processes living ≥ {} s):\n",
            RSS_GROWTH_BOUND_KIB / 1024,
            RSS_CHECKED_LIFE.as_secs()
        ));
        for m in &self.memory {
            out.push_str(&format!("  {}\n", m.line()));
        }
        out.push_str(&format!(
            "iceoryx2 files left (beyond global_mgmt): {}\n",
            self.leftovers.len()
        ));
        let failures = self.verdict();
        if failures.is_empty() {
            out.push_str("soak passed");
        } else {
            out.push_str(&format!("soak FAILED: {}", failures.join("; ")));
        }
        out
    }
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn memory(label: &str, life_s: f64, kib: &[u64]) -> ProcessMemory {
        let step = life_s / (kib.len() - 1) as f64;
        ProcessMemory::from_samples(
            label,
            1,
            kib.iter()
                .enumerate()
                .map(|(i, k)| (i as f64 * step, *k))
                .collect(),
        )
    }

    fn passing() -> SoakReport {
        let kill = ChaosEvent {
            at_s: 10.0,
            target: "planner".into(),
            pid: 1,
            action: Action::Kill,
        };
        SoakReport {
            seed: 1,
            duration_s: 120.0,
            outcomes: BTreeMap::from([("done".to_string(), 10)]),
            hung: 0,
            off_goal: 0,
            chaos: vec![kill.clone()],
            restarts: vec![("planner".into(), 1)],
            recoveries: vec![(kill, Some(4.0))],
            put_down: 0,
            memory: vec![memory("launcher", 120.0, &[9000, 9100, 9200, 9200, 9300])],
            leftovers: Vec::new(),
        }
    }

    #[test]
    fn a_clean_soak_passes_and_each_failure_is_named() {
        assert_eq!(passing().verdict(), Vec::<String>::new());
        assert!(passing().text().ends_with("soak passed"));

        let mut r = passing();
        r.hung = 2;
        assert_eq!(r.verdict(), vec!["2 task(s) hung".to_string()]);

        let mut r = passing();
        r.recoveries[0].1 = None;
        assert!(r.verdict()[0].contains("never followed by a done task"));

        let mut r = passing();
        r.leftovers = vec!["/dev/shm/iox2_x".into()];
        assert!(r.verdict()[0].contains("/dev/shm/iox2_x"));

        let mut r = passing();
        r.outcomes = BTreeMap::from([("aborted: ExecutorGone".to_string(), 3)]);
        assert_eq!(r.verdict(), vec!["no task was done".to_string()]);
    }

    #[test]
    fn memory_growth_counts_from_a_quarter_of_the_life_and_only_for_long_lives() {
        // Warm-up growth in the first quarter is allowed; growth after it is not.
        let warm = memory("planner", 100.0, &[10_000, 40_000, 41_000, 41_000, 42_000]);
        assert_eq!(warm.growth_kib(), 2_000);
        let leak = memory("planner", 100.0, &[10_000, 12_000, 20_000, 30_000, 40_000]);
        assert_eq!(leak.growth_kib(), 28_000);
        let mut r = passing();
        r.memory.push(leak);
        assert!(r.verdict()[0].contains("grew 27 MiB"), "{:?}", r.verdict());
        // The same growth in a short life is shown but not judged.
        let mut r = passing();
        r.memory.push(memory(
            "planner",
            30.0,
            &[10_000, 12_000, 20_000, 30_000, 40_000],
        ));
        assert!(r.verdict().is_empty());
        assert!(r.text().contains("(too short to check)"));
    }
}
