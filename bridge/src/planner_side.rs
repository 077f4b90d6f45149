//! The planner's host: a remote arm's services served locally, carried to its host.

use std::time::Instant;

use cell_ipc::services::{self, Active, Ipc, LinkPublisher, RequestServer, StatePublisher};
use cell_ipc::wire::decode_into;
use cell_ipc::{
    CommandAck, ExecutorCommand, JointState, LinkState, RejectReason, SegmentAck, ServiceNames,
    TrajectorySegment,
};
use iceoryx2::node::Node;

use crate::frame::{self, Stamper};
use crate::link::Link;
use crate::options::Options;
use crate::transport::{
    Counters, Inbox, Keys, LINK_STATE_PERIOD, Pub, Step, command_refused, hear_beats, hear_message,
    publisher, say_lost,
};

/// Which of the other host's keys a message came on.
#[derive(Clone, Copy)]
enum From {
    SegmentAcks,
    CommandAcks,
    States,
}

type SegmentRequest = Active<TrajectorySegment, SegmentAck>;
type CommandRequest = Active<ExecutorCommand, CommandAck>;

pub(crate) struct RemoteArm {
    name: String,
    link: Link,
    timeout: std::time::Duration,
    trajectory: RequestServer<TrajectorySegment, SegmentAck>,
    commands: RequestServer<ExecutorCommand, CommandAck>,
    state: StatePublisher,
    link_state: LinkPublisher,
    link_sequence: u64,
    link_published: Instant,
    /// Requests sent to the other host, by correlation id, waiting for their answers.
    open_segments: Vec<(u64, SegmentRequest)>,
    open_commands: Vec<(u64, CommandRequest)>,
    next_correlation: u64,
    segment_out: Pub,
    command_out: Pub,
    beat_out: Pub,
    segment_acks: Inbox,
    command_acks: Inbox,
    states: Inbox,
    beats: Inbox,
    stamper: Stamper,
    out: Vec<u8>,
    scratch: Vec<u8>,
}

impl RemoteArm {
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
            trajectory: services::trajectory_server(node, names, arm)?,
            commands: services::command_server(node, names, arm)?,
            state: services::state_publisher(node, names, arm)?,
            link_state: services::link_publisher(node, names, arm)?,
            link_sequence: 0,
            link_published: Instant::now(),
            open_segments: Vec::new(),
            open_commands: Vec::new(),
            next_correlation: 1,
            segment_out: publisher(session, &keys.segment)?,
            command_out: publisher(session, &keys.command)?,
            beat_out: publisher(session, &keys.beat_planner)?,
            segment_acks: Inbox::new(session, &keys.segment_ack, timeout)?,
            command_acks: Inbox::new(session, &keys.command_ack, timeout)?,
            states: Inbox::new(session, &keys.state, timeout)?,
            beats: Inbox::new(session, &keys.beat_arms, timeout)?,
            stamper: Stamper::new(session_id),
            out: Vec::with_capacity(32 * 1024),
            scratch: Vec::with_capacity(32 * 1024),
        })
    }

    fn lost_text(&self) -> String {
        format!(
            "link to arm `{}`'s host lost: its bridge was not heard for {:.2} s",
            self.name,
            self.timeout.as_secs_f64()
        )
    }

    /// Answers every request in flight: the link they went out on is gone.
    fn end_in_flight(&mut self) {
        let text = self.lost_text();
        for (_, request) in self.open_segments.drain(..) {
            let ack = SegmentAck::rejected(request.payload(), RejectReason::LinkLost, &text);
            let _ = self.trajectory.respond(&request, &ack);
        }
        for (_, request) in self.open_commands.drain(..) {
            let ack = command_refused(request.payload(), &text);
            let _ = self.commands.respond(&request, &ack);
        }
    }

    /// The message in `bytes`, come `from` a key of the other host, when it is current and
    /// new (ending what was in flight first when hearing it ended the link as it was).
    fn hear_message<'a>(
        &mut self,
        from: From,
        bytes: &'a [u8],
        now: Instant,
        counters: &mut Counters,
    ) -> Option<(u64, &'a [u8])> {
        let inbox = match from {
            From::SegmentAcks => &mut self.segment_acks,
            From::CommandAcks => &mut self.command_acks,
            From::States => &mut self.states,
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
        while let Some(bytes) = self.segment_acks.next() {
            let Some((correlation, wire)) =
                self.hear_message(From::SegmentAcks, &bytes, now, counters)
            else {
                continue;
            };
            let Some(at) = self
                .open_segments
                .iter()
                .position(|(c, _)| *c == correlation)
            else {
                // Answered already (link lost meanwhile): nothing waits for it.
                continue;
            };
            let (_, request) = self.open_segments.swap_remove(at);
            let mut ack = SegmentAck::accepted(request.payload());
            let ack = match decode_into(wire, &mut ack) {
                Ok(()) => {
                    counters.received += 1;
                    ack
                }
                Err(e) => {
                    counters.malformed += 1;
                    let text = format!("the executor's answer did not decode: {e}");
                    SegmentAck::rejected(request.payload(), RejectReason::Malformed, &text)
                }
            };
            let _ = self.trajectory.respond(&request, &ack);
        }
        while let Some(bytes) = self.command_acks.next() {
            let Some((correlation, wire)) =
                self.hear_message(From::CommandAcks, &bytes, now, counters)
            else {
                continue;
            };
            let Some(at) = self
                .open_commands
                .iter()
                .position(|(c, _)| *c == correlation)
            else {
                continue;
            };
            let (_, request) = self.open_commands.swap_remove(at);
            let mut ack = command_refused(request.payload(), "");
            let ack = match decode_into(wire, &mut ack) {
                Ok(()) => {
                    counters.received += 1;
                    ack
                }
                Err(e) => {
                    counters.malformed += 1;
                    command_refused(
                        request.payload(),
                        &format!("the executor's answer did not decode: {e}"),
                    )
                }
            };
            let _ = self.commands.respond(&request, &ack);
        }
        // Only the newest state matters; older ones still count as heard.
        let mut newest = None;
        while let Some(bytes) = self.states.next() {
            if let Some((_, wire)) = self.hear_message(From::States, &bytes, now, counters) {
                newest = Some(wire.to_vec());
            }
        }
        if let Some(wire) = newest {
            match cell_ipc::wire::decode::<JointState>(&wire) {
                Ok(state) => {
                    counters.received += 1;
                    let _ = self.state.publish(&state, true);
                }
                Err(_) => counters.malformed += 1,
            }
        }
    }

    fn take_from_planner(&mut self, counters: &mut Counters) -> anyhow::Result<()> {
        while let Some(request) = self.trajectory.receive()? {
            if !self.link.is_up() {
                let text = self.lost_text();
                let ack = SegmentAck::rejected(request.payload(), RejectReason::LinkLost, &text);
                let _ = self.trajectory.respond(&request, &ack);
                continue;
            }
            let correlation = self.take_correlation();
            frame::message(
                &mut self.out,
                self.link.generation(),
                self.stamper.stamp(),
                correlation,
                request.payload(),
                &mut self.scratch,
            );
            counters.put(&self.segment_out, &self.out);
            self.open_segments.push((correlation, request));
        }
        while let Some(request) = self.commands.receive()? {
            if !self.link.is_up() {
                let ack = command_refused(request.payload(), &self.lost_text());
                let _ = self.commands.respond(&request, &ack);
                continue;
            }
            let correlation = self.take_correlation();
            frame::message(
                &mut self.out,
                self.link.generation(),
                self.stamper.stamp(),
                correlation,
                request.payload(),
                &mut self.scratch,
            );
            counters.put(&self.command_out, &self.out);
            self.open_commands.push((correlation, request));
        }
        Ok(())
    }

    fn take_correlation(&mut self) -> u64 {
        let c = self.next_correlation;
        self.next_correlation += 1;
        c
    }

    fn publish_link_state(&mut self, now: Instant, counters: &Counters) {
        if now.duration_since(self.link_published) < LINK_STATE_PERIOD {
            return;
        }
        self.link_published = now;
        self.link_sequence += 1;
        let state = LinkState {
            sequence: self.link_sequence,
            up: u32::from(self.link.is_up()),
            bridge_pid: std::process::id(),
            losses: self.link.losses(),
            silent_s: self.link.silent_for(now).map_or(-1.0, |d| d.as_secs_f64()),
            refused: counters.refused,
            unexpected_peers: counters.unexpected_peers,
        };
        let _ = self.link_state.publish(&state, false);
    }
}

impl Step for RemoteArm {
    fn step(&mut self, now: Instant, beat: bool, counters: &mut Counters) -> anyhow::Result<()> {
        self.take_from_other_host(now, counters);
        if self.link.tick(now) {
            say_lost(&self.name, &self.link, self.timeout);
            self.end_in_flight();
        }
        self.trajectory.drain_wakeups();
        self.commands.drain_wakeups();
        self.take_from_planner(counters)?;
        if beat {
            frame::heartbeat(&mut self.out, self.link.generation(), self.stamper.stamp());
            counters.beat(&self.beat_out, &self.out);
        }
        self.publish_link_state(now, counters);
        Ok(())
    }
}
