//! The world on a thread of its own, in lockstep with the control ticks.
//!
//! The control thread hands each tick's flange pose and jaw command to the physics thread
//! through a bounded lock-free queue ([`PhysicsLink::exchange`]) and takes back what the
//! world measured at the end of the previous tick: one tick of measurement delay, as a
//! real sensor has, and the same sequence of steps whatever the thread timing, so the same
//! run gives the same part poses. Neither side allocates or locks on the control path;
//! the physics thread does the allocating work (loading a part, stepping).

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::queue::ArrayQueue;
use nalgebra::Isometry3;

use crate::hand::JawCommand;
use crate::part::PartShape;
use crate::world::World;

/// Longest part name (a built-in name or a mesh path) a placement carries (bytes).
pub const PART_NAME_CAPACITY: usize = 256;

/// A part's name in a fixed buffer, so a placement crosses threads without allocating.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct PartName {
    bytes: [u8; PART_NAME_CAPACITY],
    len: usize,
}

impl PartName {
    /// `None` when `name` is longer than [`PART_NAME_CAPACITY`].
    pub fn new(name: &str) -> Option<Self> {
        let len = name.len();
        if len > PART_NAME_CAPACITY {
            return None;
        }
        let mut bytes = [0; PART_NAME_CAPACITY];
        bytes[..len].copy_from_slice(name.as_bytes());
        Some(Self { bytes, len })
    }

    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.bytes[..self.len]).unwrap_or("")
    }
}

impl std::fmt::Debug for PartName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

/// A new part resting at a pose (a new task's part).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartPlacement {
    pub name: PartName,
    pub scale: f64,
    pub pose: Isometry3<f64>,
}

/// One control tick's input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickInput {
    /// The flange (world) at the end of the tick; the steps in between interpolate from
    /// the previous tick's.
    pub flange: Isometry3<f64>,
    pub jaw: JawCommand,
    /// Put a new part in the world before this tick's steps.
    pub place: Option<PartPlacement>,
}

/// What the world measured at the end of a tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickOutput {
    /// The control tick this answers (from 0).
    pub tick: u64,
    pub jaw_width_m: f64,
    pub part_pose: Option<Isometry3<f64>>,
    pub part_held: bool,
    pub part_speed_m_s: f64,
    pub part_angular_speed_rad_s: f64,
    /// How long the part has been at rest (slower than the rest speeds, not held) (s).
    pub part_rest_s: f64,
    /// Collisions of the hand with the part since the world began: the hand pushed a part
    /// it does not hold harder than the cell allows, and stopped there.
    pub hand_collisions: u32,
    /// The hardest the hand pushed the part it does not hold in this tick (N).
    pub hand_push_n: f64,
    /// The last placement's part could not be loaded: the world has no part.
    pub part_missing: bool,
    /// The opening at which closing jaws would meet the part (m), negative when no part
    /// lies between the pads or it is not measured ([`Lockstep::contact_width`]).
    pub jaw_contact_width_m: f64,
    /// Wall time the physics thread spent on this tick (ns).
    pub step_ns: u64,
}

/// When a part counts as at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestRule {
    pub speed_m_s: f64,
    pub angular_speed_rad_s: f64,
}

/// How the physics thread runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lockstep {
    /// Physics steps per control tick (each of the world's `dt_s`).
    pub steps_per_tick: u32,
    /// The control tick (s).
    pub tick_s: f64,
    /// How long the control thread waits at most for the previous tick's answer before it
    /// goes on with the latest it has (counted in [`PhysicsLink::late`]).
    pub wait: Duration,
    /// Measure each tick where closing jaws would meet the part
    /// ([`TickOutput::jaw_contact_width_m`]), for a gripper simulator beside the cell.
    pub contact_width: bool,
    pub rest: RestRule,
}

/// Ticks of input that may wait for the physics thread.
const QUEUE_TICKS: usize = 64;

/// The control thread's end of the physics thread.
pub struct PhysicsLink {
    inputs: Arc<ArrayQueue<(u64, TickInput)>>,
    outputs: Arc<ArrayQueue<TickOutput>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    latest: TickOutput,
    /// Whether any answer has come yet.
    answered: bool,
    next_tick: u64,
    wait: Duration,
    /// Ticks whose previous answer had not come within the wait.
    pub late: u64,
    /// Inputs the full queue refused (the physics thread far behind).
    pub dropped: u64,
}

impl PhysicsLink {
    /// Starts the physics thread on `world`.
    pub fn spawn(mut world: World, lockstep: Lockstep) -> std::io::Result<Self> {
        let inputs = Arc::new(ArrayQueue::new(QUEUE_TICKS));
        let outputs = Arc::new(ArrayQueue::new(QUEUE_TICKS));
        let stop = Arc::new(AtomicBool::new(false));
        let (rx, tx, halt) = (inputs.clone(), outputs.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("physics".into())
            .spawn(move || run(&mut world, lockstep, &rx, &tx, &halt))?;
        Ok(Self {
            inputs,
            outputs,
            stop,
            thread: Some(thread),
            latest: TickOutput::default(),
            answered: false,
            next_tick: 0,
            wait: lockstep.wait,
            late: 0,
            dropped: 0,
        })
    }

    /// Hands over this tick's input and returns the world as the previous tick left it
    /// (waiting up to the lockstep's wait for it). Does not allocate or lock.
    pub fn exchange(&mut self, input: TickInput) -> TickOutput {
        if self.next_tick > 0 {
            let wanted = self.next_tick - 1;
            let started = Instant::now();
            loop {
                while let Some(out) = self.outputs.pop() {
                    self.latest = out;
                    self.answered = true;
                }
                if self.answered && self.latest.tick >= wanted {
                    break;
                }
                if started.elapsed() >= self.wait {
                    self.late += 1;
                    break;
                }
                std::hint::spin_loop();
            }
        }
        if self.inputs.push((self.next_tick, input)).is_err() {
            self.dropped += 1;
        }
        self.next_tick += 1;
        self.latest
    }

    /// The newest answer, without sending.
    pub fn latest(&self) -> TickOutput {
        self.latest
    }
}

impl Drop for PhysicsLink {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn run(
    world: &mut World,
    lockstep: Lockstep,
    inputs: &ArrayQueue<(u64, TickInput)>,
    outputs: &ArrayQueue<TickOutput>,
    stop: &AtomicBool,
) {
    let mut shapes: HashMap<(String, u64), Option<PartShape>> = HashMap::new();
    let mut flange: Option<Isometry3<f64>> = None;
    let mut rest_s = 0.0;
    let mut missing = false;
    let poll = Duration::from_micros(100);
    while !stop.load(Ordering::Relaxed) {
        let Some((tick, input)) = inputs.pop() else {
            std::thread::sleep(poll);
            continue;
        };
        let started = Instant::now();
        if let Some(place) = input.place {
            let key = (place.name.as_str().to_string(), place.scale.to_bits());
            let shape = shapes.entry(key).or_insert_with(|| {
                match PartShape::load(place.name.as_str(), place.scale) {
                    Ok(shape) => Some(shape),
                    Err(e) => {
                        eprintln!("physics: the part cannot be put in the world: {e}");
                        None
                    }
                }
            });
            missing = shape.is_none();
            if let Some(shape) = shape {
                world.place_part(shape, &place.pose);
            }
            rest_s = 0.0;
        }
        let from = flange.unwrap_or(input.flange);
        let n = lockstep.steps_per_tick.max(1);
        let mut push_n: f64 = 0.0;
        for k in 1..=n {
            let at = from.lerp_slerp(&input.flange, f64::from(k) / f64::from(n));
            world.step_hand(&at, input.jaw);
            push_n = push_n.max(world.hand_push_n());
        }
        flange = Some(input.flange);
        let (speed, angular) = world.part_motion().unwrap_or((0.0, 0.0));
        let held = world.part_held();
        let resting =
            !held && speed < lockstep.rest.speed_m_s && angular < lockstep.rest.angular_speed_rad_s;
        rest_s = if resting {
            rest_s + lockstep.tick_s
        } else {
            0.0
        };
        let out = TickOutput {
            tick,
            jaw_width_m: world.jaw_width_m(),
            part_pose: world.part_pose(),
            part_held: held,
            part_speed_m_s: speed,
            part_angular_speed_rad_s: angular,
            part_rest_s: rest_s,
            hand_collisions: world.hand_collisions(),
            hand_push_n: push_n,
            part_missing: missing,
            jaw_contact_width_m: if lockstep.contact_width {
                world.jaw_contact_width_m().unwrap_or(-1.0)
            } else {
                -1.0
            },
            step_ns: started.elapsed().as_nanos() as u64,
        };
        outputs.force_push(out);
    }
}
