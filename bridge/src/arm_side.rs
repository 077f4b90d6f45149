//! The arms' host: the local executor reached for the planner's host.

use std::time::{Duration, Instant};

use cell_ipc::services::{self, Ipc, Pending, RequestClient, StateSubscriber};
use cell_ipc::wire::decode_into;
use cell_ipc::{
    CommandAck, CommandKind, CommandOrigin, ExecutorCommand, ExecutorMode, JointState,
    RejectReason, SegmentAck, ServiceNames, TrajectorySegment,
};
use iceoryx2::node::Node;

use crate::frame::{self, Stamper};
use crate::link::Link;
use crate::options::Options;
use crate::transport::{
    Counters, Inbox, Keys, Pub, Step, command_refused, hear_beats, hear_message, publisher,
    say_lost,
};

/// A request the executor has not answered in this long is given up (its answer could only
/// be for a plan the planner has ended by now).
const ANSWER_WITHIN: Duration = Duration::from_secs(10);

/// A request handed to the executor, and the correlation id of the one it came from.
struct Open<P> {
    correlation: u64,
    sent: Instant,
    pending: P,
}

pub(crate) struct LocalArm {
    name: String,
    link: Link,
    timeout: Duration,
    trajectory: RequestClient<TrajectorySegment, SegmentAck>,
    commands: RequestClient<ExecutorCommand, CommandAck>,
    state: StateSubscriber,
    latest: Option<JointState>,
    open_segments: Vec<Open<Pending<TrajectorySegment, SegmentAck>>>,
    open_commands: Vec<Open<Pending<ExecutorCommand, CommandAck>>>,
    stop_sequence: u64,
    segment: Box<TrajectorySegment>,
    segments_in: Inbox,
    commands_in: Inbox,
    beats: Inbox,
    stamper: Stamper,
    segment_acks: Pub,
    command_acks: Pub,
    state_out: Pub,
    beat_out: Pub,
    out: Vec<u8>,
    scratch: Vec<u8>,
}

impl LocalArm {
    pub(crate) fn new(
        node: &Node<Ipc>,
        names: &ServiceNames,
        session: &zenoh::Session,
        arm: &str,
        keys: Keys,
        options: &Options,
        session_id: u64,
    ) -> anyhow::Result<Self> {
        let timeout = options.link_timeout;
        Ok(Self {
            name: arm.to_string(),
            link: Link::new(options.link_timeout),
            timeout: options.link_timeout,
            trajectory: services::trajectory_client(node, names, arm)?,
            commands: services::command_client(node, names, arm)?,
            state: services::state_subscriber(node, names, arm)?,
            latest: None,
            open_segments: Vec::new(),
            open_commands: Vec::new(),
            stop_sequence: 0,
            segment: Box::default(),
            segments_in: Inbox::new(session, &keys.segment, timeout)?,
            commands_in: Inbox::new(session, &keys.command, timeout)?,
            beats: Inbox::new(session, &keys.beat_planner, timeout)?,
            stamper: Stamper::new(session_id),
            segment_acks: publisher(session, &keys.segment_ack)?,
            command_acks: publisher(session, &keys.command_ack)?,
            state_out: publisher(session, &keys.state)?,
            beat_out: publisher(session, &keys.beat_arms)?,
            out: Vec::with_capacity(32 * 1024),
            scratch: Vec::with_capacity(32 * 1024),
        })
    }

    /// The link is gone: nothing in flight will be answered on it, and the arm must not
    /// go on with a plan the planner can no longer follow. Stop it on its path.
    fn end_in_flight(&mut self) {
        self.open_segments.clear();
        self.open_commands.clear();
        let busy = self.latest.is_some_and(|s| {
            s.queued_segments > 0
                || s.mode == ExecutorMode::Executing.code()
                || s.mode == ExecutorMode::Stopping.code()
        });
        if busy {
            self.stop_sequence += 1;
            match self.commands.send(&ExecutorCommand::from_cell(
                self.stop_sequence,
                CommandKind::Stop,
            )) {
                Ok(_) => eprintln!("bridge: {}: stopping the arm on its path", self.name),
                Err(e) => eprintln!("bridge: {}: cannot stop the arm: {e}", self.name),
            }
        }
    }

    /// The message in `bytes`, a segment or (`commands`) a command, when it is current and
    /// new (ending what was in flight first when hearing it ended the link as it was).
    fn hear_message<'a>(
        &mut self,
        commands: bool,
        bytes: &'a [u8],
        now: Instant,
        counters: &mut Counters,
    ) -> Option<(u64, &'a [u8])> {
        let inbox = if commands {
            &mut self.commands_in
        } else {
            &mut self.segments_in
        };
        let (message, lost) = hear_message(&mut self.link, inbox, &self.name, bytes, now, counters);
        if lost {
            self.end_in_flight();
        }
        message
    }

    fn take_from_other_host(&mut self, now: Instant, counters: &mut Counters) {
        if hear_beats(&mut self.beats, &mut self.link, &self.name, now, counters) {
            self.end_in_flight();
        }
        while let Some(bytes) = self.segments_in.next() {
            let Some((correlation, wire)) = self.hear_message(false, &bytes, now, counters) else {
                continue;
            };
            let answer = match decode_into(wire, &mut *self.segment) {
                Ok(()) => {
                    counters.received += 1;
                    match self.trajectory.send(&self.segment) {
                        Ok(pending) => {
                            self.open_segments.push(Open {
                                correlation,
                                sent: now,
                                pending,
                            });
                            None
                        }
                        Err(e) => Some(SegmentAck::rejected(
                            &self.segment,
                            RejectReason::Capacity,
                            &format!("the bridge could not hand the segment to the executor: {e}"),
                        )),
                    }
                }
                Err(e) => {
                    counters.malformed += 1;
                    Some(SegmentAck::rejected(
                        &TrajectorySegment::default(),
                        RejectReason::Malformed,
                        &format!("the segment did not decode on the arm's host: {e}"),
                    ))
                }
            };
            if let Some(ack) = answer {
                self.send(correlation, &ack, counters, Channel::SegmentAck);
            }
        }
        while let Some(bytes) = self.commands_in.next() {
            let Some((correlation, wire)) = self.hear_message(true, &bytes, now, counters) else {
                continue;
            };
            let mut command = ExecutorCommand::new(0, CommandKind::Stop);
            let answer = match decode_into(wire, &mut command) {
                Ok(()) => {
                    counters.received += 1;
                    // From the planner's host, whatever it says: a stop given on this
                    // host is lifted only here.
                    command.origin = remote_origin(command.origin);
                    match self.commands.send(&command) {
                        Ok(pending) => {
                            self.open_commands.push(Open {
                                correlation,
                                sent: now,
                                pending,
                            });
                            None
                        }
                        Err(e) => Some(command_refused(
                            &command,
                            &format!("the bridge could not hand the command to the executor: {e}"),
                        )),
                    }
                }
                Err(e) => {
                    counters.malformed += 1;
                    Some(command_refused(
                        &ExecutorCommand::new(0, CommandKind::Stop),
                        &format!("the command did not decode on the arm's host: {e}"),
                    ))
                }
            };
            if let Some(ack) = answer {
                self.send(correlation, &ack, counters, Channel::CommandAck);
            }
        }
    }

    fn send<M: cell_ipc::wire::WireMessage>(
        &mut self,
        correlation: u64,
        message: &M,
        counters: &mut Counters,
        channel: Channel,
    ) {
        frame::message(
            &mut self.out,
            self.link.generation(),
            self.stamper.stamp(),
            correlation,
            message,
            &mut self.scratch,
        );
        let publisher = match channel {
            Channel::SegmentAck => &self.segment_acks,
            Channel::CommandAck => &self.command_acks,
            Channel::State => &self.state_out,
        };
        counters.put(publisher, &self.out);
    }

    fn take_from_executor(&mut self, now: Instant, counters: &mut Counters) -> anyhow::Result<()> {
        for (correlation, ack) in answered(&mut self.open_segments, now) {
            self.send(correlation, &ack, counters, Channel::SegmentAck);
        }
        for (correlation, ack) in answered(&mut self.open_commands, now) {
            self.send(correlation, &ack, counters, Channel::CommandAck);
        }
        if let Some(sample) = self.state.latest()? {
            let state = *sample.payload();
            let new = self
                .latest
                .is_none_or(|s| s.tick != state.tick || s.executor_pid != state.executor_pid);
            // A state that does not validate here would not validate there either.
            if new && state.validate().is_ok() {
                self.latest = Some(state);
                self.send(0, &state, counters, Channel::State);
            }
        }
        Ok(())
    }
}

/// The executor's answers that came, by correlation id; requests it left unanswered for
/// [`ANSWER_WITHIN`] are given up.
fn answered<Req, Resp>(open: &mut Vec<Open<Pending<Req, Resp>>>, now: Instant) -> Vec<(u64, Resp)>
where
    Req: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy,
    Resp: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy,
{
    let mut answers = Vec::new();
    open.retain(|o| match o.pending.receive() {
        Ok(Some(answer)) => {
            answers.push((o.correlation, *answer.payload()));
            false
        }
        _ => now.duration_since(o.sent) < ANSWER_WITHIN,
    });
    answers
}

/// The origin a command from the planner's host has here.
fn remote_origin(origin: u32) -> u32 {
    let remote = match CommandOrigin::try_from(origin) {
        Ok(CommandOrigin::Cell | CommandOrigin::RemoteCell) => CommandOrigin::RemoteCell,
        _ => CommandOrigin::RemoteOperator,
    };
    remote.code()
}

#[derive(Clone, Copy)]
enum Channel {
    SegmentAck,
    CommandAck,
    State,
}

impl Step for LocalArm {
    fn step(&mut self, now: Instant, beat: bool, counters: &mut Counters) -> anyhow::Result<()> {
        self.take_from_other_host(now, counters);
        if self.link.tick(now) {
            say_lost(&self.name, &self.link, self.timeout);
            self.end_in_flight();
        }
        self.take_from_executor(now, counters)?;
        if beat {
            frame::heartbeat(&mut self.out, self.link.generation(), self.stamper.stamp());
            counters.beat(&self.beat_out, &self.out);
        }
        Ok(())
    }
}
