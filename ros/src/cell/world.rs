//! `/cell/world_state` (cell_msgs/WorldState): each arm's executor mode, plan and part as its
//! executor reports them, a few times a second; and `/cell/command` (cell_msgs/Command):
//! the operator's commands as the `cell` command gives them, stop, hold, resume, reset and
//! speed to an arm's executor over its command service, cancel to the launcher's, each
//! answered with what the cell said.

use std::time::{Duration, Instant};

use anyhow::Context as _;
use cell_ipc::services::{
    Pending, RequestClient, StateSubscriber, cancel_client, command_client, state_subscriber,
};
use cell_ipc::{
    CancelAck, CancelOutcome, CancelRequest, CommandAck, CommandKind, ExecutorCommand,
    ExecutorMode, FixedText, Ipc, JointState, PartStatus, ServiceNames,
};
use iceoryx2::node::Node as IpcNode;
use ros2_client::builtin_interfaces::Time;
use ros2_client::service::{RmwRequestId, Server};
use ros2_client::{MessageTypeName, Name, Node, Publisher, ServiceMapping, ServiceTypeName};

use super::msg::{ArmWorld, CommandRequest, CommandResponse, Point, Pose, WorldState};
use super::{NAMESPACE, snake_case};
use crate::follow::msg::Quaternion;
use crate::follow::{Control, take};

/// How often the world state goes out.
const WORLD_EVERY: Duration = Duration::from_millis(200);
/// How long a command waits for its answer.
const ANSWER_WITHIN: Duration = Duration::from_secs(2);

/// A command sent on, waiting for its answer.
enum Asked {
    Executor(Pending<ExecutorCommand, CommandAck>, String),
    Cancel(Pending<CancelRequest, CancelAck>),
}

/// The world publisher and the command service.
pub struct World {
    arms: Vec<String>,
    control: Control,
    states: Vec<StateSubscriber>,
    latest: Vec<Option<JointState>>,
    publisher: Publisher<WorldState>,
    last_sent: Option<Instant>,
    commands: Server<CommandRequest, CommandResponse>,
    executors: Vec<RequestClient<ExecutorCommand, CommandAck>>,
    cancels: RequestClient<CancelRequest, CancelAck>,
    asked: Vec<(RmwRequestId, Asked, Instant)>,
    sequence: u64,
    /// Requests that did not decode.
    pub malformed: u64,
}

impl World {
    pub fn new(
        node: &mut Node,
        ipc: &IpcNode<Ipc>,
        names: &ServiceNames,
        arms: &[String],
        control: Control,
    ) -> anyhow::Result<Self> {
        let name = |n: &str| {
            Name::new(NAMESPACE, n)
                .map_err(|e| anyhow::anyhow!("ROS 2 name {NAMESPACE}/{n}: {e:?}"))
        };
        let topic = node
            .create_topic(
                &name("world_state")?,
                MessageTypeName::new("cell_msgs", "WorldState"),
                &crate::qos::latched(),
            )
            .context("creating the topic /cell/world_state")?;
        let publisher = node
            .create_publisher(&topic, None)
            .context("publishing /cell/world_state")?;
        let services = crate::qos::services();
        let commands = node
            .create_server(
                ServiceMapping::Enhanced,
                &name("command")?,
                &ServiceTypeName::new("cell_msgs", "Command"),
                services.clone(),
                services,
            )
            .context("creating the service /cell/command")?;
        Ok(Self {
            arms: arms.to_vec(),
            control,
            states: arms
                .iter()
                .map(|a| state_subscriber(ipc, names, a))
                .collect::<Result<_, _>>()?,
            latest: vec![None; arms.len()],
            publisher,
            last_sent: None,
            commands,
            executors: arms
                .iter()
                .map(|a| command_client(ipc, names, a))
                .collect::<Result<_, _>>()?,
            cancels: cancel_client(ipc, names)?,
            asked: Vec::new(),
            sequence: u64::from(std::process::id()) << 24,
            malformed: 0,
        })
    }

    /// One turn: the world state when due; new commands; answers that came.
    pub fn step(&mut self) {
        for (i, s) in self.states.iter().enumerate() {
            if let Ok(Some(sample)) = s.latest()
                && sample.validate().is_ok()
            {
                self.latest[i] = Some(*sample);
            }
        }
        if self.last_sent.is_none_or(|t| t.elapsed() >= WORLD_EVERY) {
            self.last_sent = Some(Instant::now());
            let _ = self.publisher.publish(self.world());
        }
        let requests = take(|| self.commands.receive_request(), &mut self.malformed);
        for (id, request) in requests {
            match self.ask(&request) {
                Ok(asked) => self.asked.push((id, asked, Instant::now())),
                Err(why) => self.answer(id, false, why),
            }
        }
        let mut answered = Vec::new();
        for (i, (id, asked, since)) in self.asked.iter().enumerate() {
            if let Some((ok, text)) = answer_of(asked, *since) {
                answered.push((i, *id, ok, text));
            }
        }
        for (i, id, ok, text) in answered.into_iter().rev() {
            self.asked.remove(i);
            self.answer(id, ok, text);
        }
    }

    fn answer(&mut self, id: RmwRequestId, accepted: bool, message: String) {
        eprintln!(
            "ros: command {}: {message}",
            if accepted { "taken" } else { "refused" }
        );
        let _ = self
            .commands
            .send_response(id, CommandResponse { accepted, message });
    }

    /// Sends `request` on to whoever takes it, or says why not.
    fn ask(&mut self, request: &CommandRequest) -> Result<Asked, String> {
        if self.control == Control::Off {
            return Err("this cell's [ros] control is \"off\": ROS 2 may watch the cell but not command it (set control = \"when_idle\" in the cell file)".into());
        }
        self.sequence += 1;
        let command = match request.command.as_str() {
            "cancel" => {
                let task = FixedText::new(&request.task).map_err(|_| {
                    format!(
                        "the task name is over {} bytes",
                        cell_ipc::TASK_NAME_CAPACITY
                    )
                })?;
                let cancel = CancelRequest { task };
                cancel.validate().map_err(|e| e.to_string())?;
                return self
                    .cancels
                    .send(&cancel)
                    .map(Asked::Cancel)
                    .map_err(|e| e.to_string());
            }
            "stop" => ExecutorCommand::new(self.sequence, CommandKind::Stop),
            "hold" => ExecutorCommand::new(self.sequence, CommandKind::Hold),
            "resume" => ExecutorCommand::new(self.sequence, CommandKind::Resume),
            "reset" => ExecutorCommand::new(self.sequence, CommandKind::Reset),
            "speed" if (0.0..=100.0).contains(&request.speed_percent) => {
                ExecutorCommand::speed(self.sequence, request.speed_percent / 100.0)
            }
            "speed" => {
                return Err(format!(
                    "speed_percent {} is outside 0 … 100",
                    request.speed_percent
                ));
            }
            other => {
                return Err(format!(
                    "`{other}` is no command: stop, hold, resume, reset, speed or cancel"
                ));
            }
        };
        let Some(i) = self.arms.iter().position(|a| *a == request.arm) else {
            return Err(format!(
                "`{}` is not an arm of this cell; arms: {}",
                request.arm,
                self.arms.join(", ")
            ));
        };
        let pending = self.executors[i]
            .send(&command)
            .map_err(|e| e.to_string())?;
        Ok(Asked::Executor(pending, request.arm.clone()))
    }

    /// The world as the arms' latest states have it.
    fn world(&self) -> WorldState {
        let arms = self
            .arms
            .iter()
            .zip(&self.latest)
            .map(|(arm, state)| arm_world(arm, state.as_ref()))
            .collect();
        WorldState {
            stamp: Time::now(),
            arms,
        }
    }
}

/// What the cell answered to `asked`, if it has, or that it did not in time.
fn answer_of(asked: &Asked, since: Instant) -> Option<(bool, String)> {
    let late = since.elapsed() > ANSWER_WITHIN;
    match asked {
        Asked::Executor(pending, arm) => match pending.receive() {
            Ok(Some(ack)) => {
                let ack = *ack.payload();
                let said = ack.text.to_display().to_string();
                Some(if ack.accepted == 1 {
                    (
                        true,
                        format!(
                            "{arm}: taken{}",
                            if said.is_empty() {
                                String::new()
                            } else {
                                format!(" ({said})")
                            }
                        ),
                    )
                } else {
                    (false, format!("{arm} refused it: {said}"))
                })
            }
            Err(e) => Some((false, e.to_string())),
            Ok(None) if late => Some((
                false,
                format!(
                    "{arm}'s executor did not answer within {} s",
                    ANSWER_WITHIN.as_secs()
                ),
            )),
            Ok(None) => None,
        },
        Asked::Cancel(pending) => match pending.receive() {
            Ok(Some(ack)) => {
                let ack = *ack.payload();
                let ok = matches!(
                    ack.validate(),
                    Ok(CancelOutcome::Dequeued | CancelOutcome::Stopped)
                );
                Some((ok, ack.text.to_display().to_string()))
            }
            Err(e) => Some((false, e.to_string())),
            Ok(None) if late => Some((false, "no cell runs tasks here to cancel".into())),
            Ok(None) => None,
        },
    }
}

/// One arm's entry of the world state (its executor silent: mode `unknown`).
fn arm_world(arm: &str, state: Option<&JointState>) -> ArmWorld {
    let Some(s) = state else {
        return ArmWorld {
            arm: arm.into(),
            mode: "unknown".into(),
            plan_id: 0,
            part_object: String::new(),
            part_scale: 0.0,
            part_status: "unknown".into(),
            part_pose: Pose::default(),
            gripper_opening: f64::NAN,
        };
    };
    let [x, y, z] = s.part_pose.translation_m;
    let [qx, qy, qz, qw] = s.part_pose.rotation_xyzw;
    ArmWorld {
        arm: arm.into(),
        mode: ExecutorMode::try_from(s.mode).map_or("unknown".into(), |m| snake_case(m.name())),
        plan_id: s.active_plan_id,
        part_object: s.part_object.to_display().to_string(),
        part_scale: s.part_scale,
        part_status: PartStatus::try_from(s.part_status)
            .map_or("unknown".into(), |p| snake_case(p.name())),
        part_pose: Pose {
            position: Point { x, y, z },
            orientation: Quaternion {
                x: qx,
                y: qy,
                z: qz,
                w: qw,
            },
        },
        gripper_opening: s.gripper_width_m,
    }
}
