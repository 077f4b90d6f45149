//! The trajectory controller's interface of one arm, as MoveIt's controller manager expects
//! ros2_control's joint_trajectory_controller: the action `<ns>/follow_joint_trajectory`
//! and the topic `<ns>/joint_trajectory`, the goal's motion sent to the executor over the
//! trajectory service the planner uses, where the executor's own checks still decide.
//!
//! A goal is accepted by the action, then checked ([`goal`]); one the face or the executor
//! refuses ends ABORTED with its result code and why, the arm never moved. A running goal
//! sends feedback at 20 Hz and ends with the executor's outcome: done → SUCCEEDED,
//! path tolerance → PATH_TOLERANCE_VIOLATED, goal check → GOAL_TOLERANCE_VIOLATED, anything
//! else ABORTED with the executor's reason. Cancel, a new goal or a new topic trajectory
//! brings the running motion to rest on its path (the planner's replacement that slows
//! the trajectory's clock to a standstill); the next one starts from where the arm stands.

pub mod goal;
pub(crate) mod goals;
pub mod msg;
mod running;

use anyhow::Context as _;
use cell_ipc::services::RequestClient;
use cell_ipc::services::{StateSubscriber, state_subscriber, trajectory_client};
use cell_ipc::{ExecutorMode, Ipc, JointState, SegmentAck, ServiceNames, TrajectorySegment};
use iceoryx2::node::Node as IpcNode;
use ros2_client::action::{ActionServer, ActionServerQosPolicies, GoalId, GoalStatusEnum};
use ros2_client::{ActionTypeName, Gid, MessageTypeName, Name, Node, ServiceMapping, Subscription};

use goals::Goals;
use msg::{Feedback, FollowResult, Goal, INVALID_GOAL, JointTrajectory};
use running::Running;
pub(crate) use running::{cancel_response, cancelled_goal};

/// Who may move the arm over ROS 2 (`[ros] control`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// States only: every goal refused, with why.
    Off,
    /// Goals run when the arm has no cell task; refused while it runs one.
    WhenIdle,
}

/// Who left the DDS domain: a participant (by its GUID prefix) or one writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gone {
    Participant([u8; 12]),
    Writer(Gid),
}

impl Gone {
    /// Whether `client` (a request writer) was, or was of, what left.
    pub fn is(&self, client: &Gid) -> bool {
        match self {
            Gone::Participant(prefix) => client.as_bytes()[..12] == prefix[..],
            Gone::Writer(writer) => writer == client,
        }
    }
}

/// Plan ids of motions ROS 2 sent: above the planner's requests, below the cell's own.
pub const ROS_PLAN_IDS: u64 = 1 << 60;

/// Whether plan `id` is one the face sent.
pub fn is_ros_plan(id: u64) -> bool {
    id & ROS_PLAN_IDS != 0 && id < cell_ipc::REST_PLAN_IDS
}

/// A goal or topic trajectory waiting for the arm to stand.
struct Waiting {
    goal_id: Option<GoalId>,
    /// The action client that sent it (the writer of its request).
    client: Option<Gid>,
    goal: Goal,
}

/// One arm's FollowJointTrajectory server and trajectory topic.
pub struct Follow {
    arm: String,
    names: Vec<String>,
    control: Control,
    limits: cell_planner::motion::timing::TimingLimits,
    server: ActionServer<Goal, FollowResult, Feedback>,
    topic: Subscription<JointTrajectory>,
    trajectory: RequestClient<TrajectorySegment, SegmentAck>,
    state: StateSubscriber,
    latest: Option<JointState>,
    goals: Goals<FollowResult>,
    running: Option<Running>,
    waiting: Option<Waiting>,
    next_plan: u64,
    pub counts: FollowCounts,
}

/// What the server refused, said when the face stops.
#[derive(Debug, Clone, Copy, Default)]
pub struct FollowCounts {
    /// Goals, trajectories, cancels and result requests that did not decode.
    pub malformed: u64,
    /// Goals and trajectories refused (by the face's checks or the executor's).
    pub refused: u64,
    /// Goals that ran to their end.
    pub succeeded: u64,
}

/// Most messages of one kind taken per turn: a flood waits for the next turn.
const TAKE_PER_TURN: usize = 16;

/// Up to [`TAKE_PER_TURN`] messages from `receive`; one that does not decode is dropped and
/// counted in `malformed`.
pub(crate) fn take<T, E>(
    mut receive: impl FnMut() -> Result<Option<T>, E>,
    malformed: &mut u64,
) -> Vec<T> {
    let mut out = Vec::new();
    for _ in 0..TAKE_PER_TURN {
        match receive() {
            Ok(Some(message)) => out.push(message),
            Ok(None) => break,
            Err(_) => *malformed += 1,
        }
    }
    out
}

/// What one arm's server is built from.
pub struct FollowSetup<'a> {
    pub arm: &'a str,
    pub names: Vec<String>,
    pub namespace: String,
    pub control: Control,
    pub limits: cell_planner::motion::timing::TimingLimits,
}

pub(crate) fn action_qos() -> ActionServerQosPolicies {
    let services = crate::qos::services();
    ActionServerQosPolicies {
        goal_service: services.clone(),
        result_service: services.clone(),
        cancel_service: services,
        feedback_publisher: crate::qos::state(),
        status_publisher: crate::qos::latched(),
    }
}

impl Follow {
    pub fn new(
        node: &mut Node,
        ipc: &IpcNode<Ipc>,
        names: &ServiceNames,
        setup: FollowSetup<'_>,
    ) -> anyhow::Result<Self> {
        let bad_name = |e| anyhow::anyhow!("ROS 2 name under {}: {e:?}", setup.namespace);
        let action = Name::new(&setup.namespace, "follow_joint_trajectory").map_err(bad_name)?;
        let server = node
            .create_action_server(
                ServiceMapping::Enhanced,
                &action,
                &ActionTypeName::new("control_msgs", "FollowJointTrajectory"),
                action_qos(),
            )
            .with_context(|| {
                format!(
                    "creating the action {}/follow_joint_trajectory",
                    setup.namespace
                )
            })?;
        let topic_name = Name::new(&setup.namespace, "joint_trajectory").map_err(bad_name)?;
        let topic = node
            .create_topic(
                &topic_name,
                MessageTypeName::new("trajectory_msgs", "JointTrajectory"),
                &crate::qos::services(),
            )
            .context("creating the joint_trajectory topic")?;
        let topic = node
            .create_subscription(&topic, None)
            .context("subscribing to joint_trajectory")?;
        Ok(Self {
            arm: setup.arm.to_string(),
            names: setup.names,
            control: setup.control,
            limits: setup.limits,
            server,
            topic,
            trajectory: trajectory_client(ipc, names, setup.arm)?,
            state: state_subscriber(ipc, names, setup.arm)?,
            latest: None,
            goals: Goals::default(),
            running: None,
            waiting: None,
            next_plan: ROS_PLAN_IDS | plan_ids_of_this_start(),
            counts: FollowCounts::default(),
        })
    }

    /// One turn: new goals, cancels and result requests; the running motion; feedback.
    pub fn step(&mut self) -> anyhow::Result<()> {
        if let Some(s) = self.state.latest()?
            && s.validate().is_ok()
        {
            self.latest = Some(*s);
        }
        self.take_goals();
        self.take_cancels();
        let results = take(
            || self.server.receive_result_request(),
            &mut self.counts.malformed,
        );
        for (request, r) in results {
            self.goals.wait_for_result(request, r.goal_id);
        }
        if let (Some(run), Some(state)) = (&mut self.running, self.latest) {
            if let Some((status, result)) = run.step(&state, &self.trajectory) {
                match status {
                    GoalStatusEnum::Succeeded => self.counts.succeeded += 1,
                    GoalStatusEnum::Aborted => self.counts.refused += 1,
                    _ => {}
                }
                eprintln!(
                    "ros: {}: {} ended {status:?}{}",
                    self.arm,
                    if run.goal_id.is_some() {
                        "goal"
                    } else {
                        "trajectory"
                    },
                    if result.error_string.is_empty() {
                        String::new()
                    } else {
                        format!(": {}", result.error_string)
                    }
                );
                if let Some(id) = run.goal_id {
                    self.goals.end(&id, status, result);
                }
                self.running = None;
            } else if let Some(id) = run.goal_id
                && run.feedback_due()
            {
                let _ = self
                    .server
                    .send_feedback(id, run.feedback(&state, &self.names));
            }
        }
        if self.running.is_none() {
            self.start_waiting();
        }
        let unknown = || FollowResult {
            error_code: INVALID_GOAL,
            error_string: "no such goal".into(),
        };
        self.goals.serve(&self.server, unknown);
        Ok(())
    }

    /// New goals are accepted, then wait for the arm or end with why they cannot run.
    fn take_goals(&mut self) {
        let goals = take(|| self.server.receive_goal(), &mut self.counts.malformed);
        for (request, new) in goals {
            self.goals.accept(&self.server, request, new.goal_id);
            let client = Some(request.writer_gid);
            self.queue(Some(new.goal_id), client, new.goal);
        }
        let trajectories = take(|| self.topic.take(), &mut self.counts.malformed);
        for (trajectory, _) in trajectories {
            self.queue(None, None, Goal::of_trajectory(trajectory));
        }
    }

    /// `goal` replaces what waits, and what runs is brought to rest for it (JTC's rule: the
    /// newest goal wins); one that may not run now ends at once.
    fn queue(&mut self, goal_id: Option<GoalId>, client: Option<Gid>, goal: Goal) {
        eprintln!(
            "ros: {}: {} of {} points{}",
            self.arm,
            if goal_id.is_some() {
                "goal"
            } else {
                "trajectory on the topic"
            },
            goal.trajectory.points.len(),
            match (&self.running, &self.waiting) {
                (Some(_), _) => ", replacing the running one",
                (None, Some(_)) => ", replacing the waiting one",
                _ => "",
            }
        );
        if let Err(why) = self.may_run() {
            self.refuse(goal_id, INVALID_GOAL, why);
            return;
        }
        if let Some(old) = self.waiting.take()
            && let Some(id) = old.goal_id
        {
            self.goals.end(&id, GoalStatusEnum::Canceled, replaced());
        }
        self.rest_running((GoalStatusEnum::Canceled, replaced()));
        if let Some(run) = &mut self.running
            && let Some(id) = run.goal_id.take()
        {
            self.goals.end(&id, GoalStatusEnum::Canceled, replaced());
        }
        self.waiting = Some(Waiting {
            goal_id,
            client,
            goal,
        });
    }

    /// Why the arm takes no ROS 2 motion now, if it does not.
    fn may_run(&self) -> Result<(), String> {
        if self.control == Control::Off {
            return Err(format!(
                "this cell's [ros] control is \"off\": ROS 2 may watch {} but not move it (set control = \"when_idle\" in the cell file)",
                self.arm
            ));
        }
        let Some(state) = self.latest else {
            return Err(format!("no state from {}'s executor yet", self.arm));
        };
        let mode = ExecutorMode::try_from(state.mode).unwrap_or(ExecutorMode::Fault);
        let ours = is_ros_plan(state.active_plan_id) || state.active_plan_id == 0;
        if !ours {
            return Err(format!(
                "{} runs a cell task (plan {}): a ROS 2 trajectory waits for the arm to be idle",
                self.arm, state.active_plan_id
            ));
        }
        match mode {
            ExecutorMode::Idle | ExecutorMode::Executing => Ok(()),
            other => Err(format!(
                "{}'s executor is {} and takes no motion (an operator resumes or resets it)",
                self.arm,
                other.name()
            )),
        }
    }

    fn refuse(&mut self, goal_id: Option<GoalId>, code: i32, text: String) {
        self.counts.refused += 1;
        eprintln!("ros: {}: trajectory refused: {text}", self.arm);
        if let Some(id) = goal_id {
            self.goals.end(
                &id,
                GoalStatusEnum::Aborted,
                FollowResult {
                    error_code: code,
                    error_string: text,
                },
            );
        }
    }

    /// With nothing running: the waiting goal starts from where the arm stands.
    fn start_waiting(&mut self) {
        let Some(state) = self.latest else {
            return;
        };
        let Some(w) = self.waiting.take() else {
            return;
        };
        if state.queued_segments > 0 || ExecutorMode::try_from(state.mode) != Ok(ExecutorMode::Idle)
        {
            // The last motion is still coming to rest.
            self.waiting = Some(w);
            return;
        }
        if let Err(why) = self.may_run() {
            self.refuse(w.goal_id, INVALID_GOAL, why);
            return;
        }
        let motion = match goal::motion(&w.goal, &self.names, &state.positions_rad) {
            Ok(m) => m,
            Err(r) => return self.refuse(w.goal_id, r.code, r.text),
        };
        self.next_plan += 1;
        let segments = goal::segments(self.next_plan, &motion.waypoints);
        if let Some(id) = w.goal_id {
            self.goals.set(&id, GoalStatusEnum::Executing);
        }
        let mut running = Running::new(w.goal_id, segments, motion.point_knots);
        running.client = w.client;
        self.running = Some(running);
    }

    /// The DDS participants (or the writers) that left: a running goal whose client is
    /// among them comes to rest on its path and ends ABORTED, as if it had been cancelled.
    pub fn clients_gone(&mut self, gone: &[Gone]) {
        let Some(run) = &self.running else {
            return;
        };
        let (Some(client), Some(id)) = (run.client, run.goal_id) else {
            return;
        };
        if !gone.iter().any(|g| g.is(&client)) {
            return;
        }
        eprintln!(
            "ros: {}: the client of the running goal is gone; the arm comes to rest on its path",
            self.arm
        );
        self.rest_running((
            GoalStatusEnum::Aborted,
            FollowResult {
                error_code: INVALID_GOAL,
                error_string: "the goal's client left: the arm came to rest on its path".into(),
            },
        ));
        self.goals.set(&id, GoalStatusEnum::Canceling);
    }

    /// Brings the running motion, if any, to rest on its path, to end with `outcome`.
    fn rest_running(&mut self, outcome: running::Outcome) {
        if let Some(run) = &mut self.running {
            run.rest(
                self.latest.as_ref(),
                &self.trajectory,
                &self.limits,
                &mut self.next_plan,
                outcome,
            );
        }
    }

    fn take_cancels(&mut self) {
        let cancels = take(
            || self.server.receive_cancel_request(),
            &mut self.counts.malformed,
        );
        for (request, cancel) in cancels {
            let Some(info) = running::cancelled_goal(&cancel) else {
                continue;
            };
            let mut canceling = Vec::new();
            let all = info.goal_id == GoalId::ZERO;
            if let Some(w) = self
                .waiting
                .take_if(|w| w.goal_id.is_some_and(|id| all || id == info.goal_id))
            {
                let id = w.goal_id.expect("matched");
                self.goals.end(&id, GoalStatusEnum::Canceled, canceled());
                canceling.push(id);
            }
            if let Some(run) = &mut self.running
                && let Some(id) = run.goal_id
                && (all || id == info.goal_id)
            {
                self.goals.set(&id, GoalStatusEnum::Canceling);
                canceling.push(id);
                self.rest_running((GoalStatusEnum::Canceled, canceled()));
            }
            let _ = self
                .server
                .send_cancel_response(request, running::cancel_response(&canceling));
        }
    }
}

fn replaced() -> FollowResult {
    FollowResult {
        error_code: msg::SUCCESSFUL,
        error_string: "replaced by a newer goal: the arm came to rest on its path for it".into(),
    }
}

fn canceled() -> FollowResult {
    FollowResult {
        error_code: msg::SUCCESSFUL,
        error_string: "canceled".into(),
    }
}

/// Where this process's plan ids start: the start time (ms) shifted clear of the 65,536
/// ids one run may use, so a restarted face never reuses one its predecessor sent.
fn plan_ids_of_this_start() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64)
        << 16
}
