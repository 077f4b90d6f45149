//! The executor's IPC thread: serves `<root>/<arm>/trajectory` and `<root>/<arm>/command`.
//!
//! Each segment is checked against the arm's limits here ([`check_segment`]), before the
//! control thread sees it; what passes is copied into a pooled box and handed over through
//! [`Channels`]. The control thread answers with values (its continuity verdict, the mode
//! after a command), and the texts of the acks are made here. Nothing is dropped at the
//! thread boundary: the server hands over no more than the result queue can answer, keeps
//! further commands in its own backlog, and raises [`Channels::urgent_stop`] when a stop has
//! to wait there.

use std::collections::{HashMap, VecDeque};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use cell_ipc::services::{self, Active, Ipc, IpcError, RequestServer};
use cell_ipc::supervision::LauncherWatch;
use cell_ipc::{
    AckStatus, CommandAck, ExecutorCommand, ExecutorMode, FixedText, RejectReason, SegmentAck,
    ServiceNames, TrajectorySegment,
};
use iceoryx2::node::Node;
use iceoryx2::prelude::WaitSetBuilder;

use super::Order;
use super::control_loop::{Channels, ControlResult};
use crate::trajectory::{MotionLimits, Rejection, check_segment};

/// How long the server sleeps while answers are due from the control thread.
const ANSWER_POLL: Duration = Duration::from_millis(1);
/// How long it sleeps with nothing in flight (requests wake it earlier).
const IDLE_POLL: Duration = Duration::from_millis(100);

type Segments = RequestServer<TrajectorySegment, SegmentAck>;
type Commands = RequestServer<ExecutorCommand, CommandAck>;
type SegmentRequest = Active<TrajectorySegment, SegmentAck>;
type CommandRequest = Active<ExecutorCommand, CommandAck>;

/// Why serving ended with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The `cell run` that started this process died; its arm must not outlive it.
    #[error("the launcher (pid {pid}) is gone; stopping")]
    LauncherGone { pid: i32 },
}

/// What the server has done since it started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServerCounts {
    pub segments_accepted: u64,
    pub segments_rejected: u64,
    /// Refused because every segment buffer was in use (the sender is too far ahead).
    pub segments_busy: u64,
    pub commands: u64,
}

/// One arm's IPC endpoints and the bookkeeping of what is in flight to its control thread.
pub struct ExecutorServer {
    endpoints: Endpoints,
    book: Bookkeeping,
    launcher: Option<LauncherWatch>,
}

struct Endpoints {
    trajectory: Segments,
    commands: Commands,
}

struct Bookkeeping {
    channels: Arc<Channels>,
    limits: MotionLimits,
    next_id: u64,
    /// Handed over, awaiting the control thread's answer: the request and its ack so far.
    open_segments: HashMap<u64, (SegmentRequest, SegmentAck)>,
    open_commands: HashMap<u64, (CommandRequest, u64)>,
    /// Valid commands not yet handed over (the command queue was at its bound).
    backlog: VecDeque<(CommandRequest, u64, Order)>,
    counts: ServerCounts,
}

impl ExecutorServer {
    /// The trajectory and command servers of `arm`, feeding `channels`.
    pub fn new(
        node: &Node<Ipc>,
        names: &ServiceNames,
        arm: &str,
        channels: Arc<Channels>,
        limits: MotionLimits,
    ) -> Result<Self, IpcError> {
        Ok(Self {
            endpoints: Endpoints {
                trajectory: services::trajectory_server(node, names, arm)?,
                commands: services::command_server(node, names, arm)?,
            },
            book: Bookkeeping {
                channels,
                limits,
                next_id: 0,
                open_segments: HashMap::new(),
                open_commands: HashMap::new(),
                backlog: VecDeque::new(),
                counts: ServerCounts::default(),
            },
            launcher: LauncherWatch::from_env(),
        })
    }

    pub fn counts(&self) -> ServerCounts {
        self.book.counts
    }

    /// Inputs handed to the control thread and not yet answered.
    pub fn in_flight(&self) -> usize {
        self.book.in_flight()
    }

    /// Serves requests until SIGINT/SIGTERM, or until the launcher that started this
    /// process (if one did) is gone.
    pub fn serve(&mut self) -> Result<(), ServeError> {
        let waitset = WaitSetBuilder::new()
            .create::<Ipc>()
            .map_err(|e| IpcError::new("create a WaitSet", e))?;
        let endpoints = &self.endpoints;
        let book = &mut self.book;
        let launcher = self.launcher;
        let _segments_guard = waitset
            .attach_notification(endpoints.trajectory.listener())
            .map_err(|e| IpcError::new("attach the trajectory listener", e))?;
        let _commands_guard = waitset
            .attach_notification(endpoints.commands.listener())
            .map_err(|e| IpcError::new("attach the command listener", e))?;
        services::run_waitset_timed(&waitset, || {
            if let Some(watch) = launcher.filter(|w| w.launcher_gone()) {
                return Err(ServeError::LauncherGone { pid: watch.pid() });
            }
            Ok(book.step(endpoints)?)
        })
    }

    /// One pass: answer what the control thread decided, take new commands and segments.
    /// Returns how long to wait before the next pass when no request arrives.
    pub fn step(&mut self) -> Result<Duration, IpcError> {
        self.book.step(&self.endpoints)
    }
}

impl Bookkeeping {
    fn in_flight(&self) -> usize {
        self.open_segments.len() + self.open_commands.len()
    }

    fn step(&mut self, io: &Endpoints) -> Result<Duration, IpcError> {
        io.trajectory.drain_wakeups();
        io.commands.drain_wakeups();
        self.answer(io)?;
        self.take_commands(io)?;
        self.take_segments(io)?;
        Ok(if self.in_flight() > 0 || !self.backlog.is_empty() {
            ANSWER_POLL
        } else {
            IDLE_POLL
        })
    }

    fn take_commands(&mut self, io: &Endpoints) -> Result<(), IpcError> {
        while let Some(request) = io.commands.receive()? {
            let command = *request.payload();
            match command.validate() {
                Ok(kind) => {
                    // Validated: the origin decodes.
                    let origin = cell_ipc::CommandOrigin::try_from(command.origin)
                        .unwrap_or(cell_ipc::CommandOrigin::Operator);
                    let order = Order::of(kind, origin, command.speed_fraction);
                    self.backlog.push_back((request, command.sequence, order))
                }
                Err(e) => io
                    .commands
                    .respond(&request, &refused(command.sequence, &e.to_string()))?,
            }
        }
        while self.open_commands.len() < self.channels.sizes.commands {
            let Some((request, sequence, order)) = self.backlog.pop_front() else {
                break;
            };
            self.next_id += 1;
            if let Err((_, order)) = self.channels.commands.push((self.next_id, order)) {
                // Cannot happen within the bound; keep it rather than lose it.
                self.backlog.push_front((request, sequence, order));
                break;
            }
            self.open_commands.insert(self.next_id, (request, sequence));
        }
        if self.backlog.iter().any(|(_, _, order)| order.is_stop()) {
            // A stop does not wait behind other commands.
            self.channels.urgent_stop.store(true, Ordering::Release);
        }
        Ok(())
    }

    fn take_segments(&mut self, io: &Endpoints) -> Result<(), IpcError> {
        while self.open_segments.len() < self.channels.sizes.segments {
            let Some(request) = io.trajectory.receive()? else {
                break;
            };
            let segment = request.payload();
            let ack = SegmentAck::accepted(segment);
            if let Err(why) = check_segment(segment, &self.limits) {
                self.counts.segments_rejected += 1;
                io.trajectory.respond(&request, &rejected(ack, &why))?;
                continue;
            }
            let Some(mut slot) = self.channels.free.pop() else {
                self.counts.segments_busy += 1;
                io.trajectory.respond(&request, &busy(ack))?;
                continue;
            };
            *slot = *segment;
            self.next_id += 1;
            if let Err((_, slot)) = self.channels.segments.push((self.next_id, slot)) {
                // Cannot happen within the bound; refuse rather than lose it.
                self.channels.recycle(slot);
                self.counts.segments_busy += 1;
                io.trajectory.respond(&request, &busy(ack))?;
                continue;
            }
            self.open_segments.insert(self.next_id, (request, ack));
        }
        Ok(())
    }

    fn answer(&mut self, io: &Endpoints) -> Result<(), IpcError> {
        while let Some(result) = self.channels.results.pop() {
            match result {
                ControlResult::Segment { id, result } => {
                    let Some((request, ack)) = self.open_segments.remove(&id) else {
                        continue;
                    };
                    let ack = match result {
                        Ok(()) => {
                            self.counts.segments_accepted += 1;
                            ack
                        }
                        Err(why) => {
                            self.counts.segments_rejected += 1;
                            rejected(ack, &why)
                        }
                    };
                    io.trajectory.respond(&request, &ack)?;
                }
                ControlResult::Command { id, result } => {
                    let Some((request, sequence)) = self.open_commands.remove(&id) else {
                        continue;
                    };
                    self.counts.commands += 1;
                    let ack = match result {
                        Ok(mode) => CommandAck {
                            sequence,
                            accepted: 1,
                            mode: mode.code(),
                            text: FixedText::truncated(mode.name()),
                        },
                        Err(why) => refused(sequence, &why.to_string()),
                    };
                    io.commands.respond(&request, &ack)?;
                }
            }
        }
        Ok(())
    }
}

/// `ack` turned into a refusal for want of room: the sender is too far ahead.
fn busy(ack: SegmentAck) -> SegmentAck {
    SegmentAck {
        status: AckStatus::Rejected.code(),
        reason: RejectReason::NotReady.code(),
        text: FixedText::truncated(
            "executor busy: every segment buffer is in use; send fewer segments ahead",
        ),
        ..ack
    }
}

/// `ack` turned into the rejection `why`, with its text.
fn rejected(ack: SegmentAck, why: &Rejection) -> SegmentAck {
    SegmentAck {
        status: AckStatus::Rejected.code(),
        reason: why.reason.code(),
        waypoint_index: why.waypoint.map_or(u32::MAX, |w| w as u32),
        joint_index: why.joint.map_or(u32::MAX, |j| j as u32),
        text: FixedText::truncated(&why.to_string()),
        ..ack
    }
}

fn refused(sequence: u64, why: &str) -> CommandAck {
    CommandAck {
        sequence,
        accepted: 0,
        mode: ExecutorMode::Idle.code(),
        text: FixedText::truncated(why),
    }
}
