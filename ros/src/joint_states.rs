//! `/joint_states`, the gripper's opening and the speed scaling: each arm's newest executor
//! state (`<root>/<arm>/state` over iceoryx2) as ROS 2 messages, at the cell file's rate.

use anyhow::Context as _;
use cell_ipc::services::{StateSubscriber, state_subscriber};
use cell_ipc::{Ipc, JOINTS, ServiceNames};
use iceoryx2::node::Node as IpcNode;
use ros2_client::builtin_interfaces::Time;
use ros2_client::{MessageTypeName, Name, Node, Publisher};

use crate::msg::{FLOAT64, Float64, Header, JOINT_STATE, JointState, TypeName};
use crate::qos;

/// The joint names of `arm` on `/joint_states`: the URDF's `joint_1` … `joint_6` in a
/// one-arm cell; with several arms on the one topic, each arm's prefixed by its name and an
/// underscore (`arm2_joint_1`), as a multi-arm URDF names them.
pub fn joint_names(arm: &str, arms: usize) -> Vec<String> {
    let prefix = if arms > 1 {
        format!("{arm}_")
    } else {
        String::new()
    };
    (1..=JOINTS).map(|j| format!("{prefix}joint_{j}")).collect()
}

/// The wall-clock instant of the executor's clock zero, estimated from when its samples are
/// read: a sample is read after it was taken, so the smallest (read time − sample time)
/// seen is the closest estimate, and it only gets closer. An executor that restarts (its
/// clock starts again at zero) or a wall clock stepped forward shows as samples that look
/// more than [`Epoch::RESTART`] older than ever: the estimate starts again.
#[derive(Debug, Clone, Default)]
pub struct Epoch {
    offset_ns: Option<i64>,
    executor_pid: u32,
}

impl Epoch {
    /// Samples that look this much older than the estimate says mean a new clock.
    pub const RESTART_NS: i64 = 1_000_000_000;

    /// The wall time (ns since the Unix epoch) of a sample taken at `time_s` on the clock of
    /// the executor `executor_pid`, read at `read_at_ns`.
    pub fn stamp_ns(&mut self, executor_pid: u32, time_s: f64, read_at_ns: i64) -> i64 {
        let sample_ns = (time_s * 1e9).round() as i64;
        let candidate = read_at_ns - sample_ns;
        let offset = match self.offset_ns {
            Some(o) if executor_pid == self.executor_pid && candidate - o < Self::RESTART_NS => {
                o.min(candidate)
            }
            _ => candidate,
        };
        self.offset_ns = Some(offset);
        self.executor_pid = executor_pid;
        offset + sample_ns
    }
}

/// Counts of what the face did, said when it stops.
#[derive(Debug, Clone, Copy, Default)]
pub struct Counts {
    /// Joint-state messages sent.
    pub published: u64,
    /// States refused (they did not validate).
    pub invalid: u64,
    /// Sends that failed (DDS would block or erred).
    pub send_failures: u64,
}

/// One arm's state as ROS 2 sees it.
struct ArmState {
    subscriber: StateSubscriber,
    names: Vec<String>,
    epoch: Epoch,
    /// (executor pid, tick) of the last state sent: each is sent once.
    last: Option<(u32, u64)>,
    /// The newest state read, with its stamp (wall ns).
    newest: Option<(cell_ipc::JointState, i64)>,
    /// When the arm's publication slot came, until it is served (wall ns).
    due_since: Option<i64>,
    speed_scaling: Publisher<Float64>,
    gripper_opening: Publisher<Float64>,
}

/// Every arm's states.
pub struct JointStates {
    publisher: Publisher<JointState>,
    /// The executor's tick (ns).
    tick_ns: i64,
    arms: Vec<ArmState>,
    pub counts: Counts,
}

fn publisher<M: serde::Serialize>(
    node: &mut Node,
    namespace: &str,
    topic: &str,
    ty: TypeName,
) -> anyhow::Result<Publisher<M>> {
    let name = Name::new(namespace, topic)
        .map_err(|e| anyhow::anyhow!("ROS 2 name {namespace}/{topic}: {e:?}"))?;
    let topic = node
        .create_topic(
            &name,
            MessageTypeName::new(ty.package, ty.name),
            &qos::state(),
        )
        .with_context(|| format!("creating the topic {namespace}/{topic}"))?;
    node.create_publisher(&topic, None)
        .with_context(|| format!("creating a publisher of {}", ty.ros_name()))
}

impl JointStates {
    /// Subscribes to each arm's executor state and creates the topics.
    pub fn new(
        node: &mut Node,
        ipc: &IpcNode<Ipc>,
        names: &ServiceNames,
        arms: &[String],
        executor_rate_hz: f64,
    ) -> anyhow::Result<Self> {
        let publisher = publisher(node, "/", "joint_states", JOINT_STATE)?;
        let mut states = Vec::new();
        for arm in arms {
            let namespace = format!("/{arm}");
            states.push(ArmState {
                subscriber: state_subscriber(ipc, names, arm)?,
                names: joint_names(arm, arms.len()),
                epoch: Epoch::default(),
                last: None,
                newest: None,
                due_since: None,
                speed_scaling: publisher_of(node, &namespace, "speed_scaling")?,
                gripper_opening: publisher_of(node, &namespace, "gripper_opening")?,
            });
        }
        Ok(Self {
            publisher,
            tick_ns: (1e9 / executor_rate_hz).round() as i64,
            arms: states,
            counts: Counts::default(),
        })
    }

    /// One look at the arms; `slot` when a publication slot of the configured rate has
    /// come. An arm whose slot came sends the executor's next sample just after its tick,
    /// not whichever sample the slot happens to find (up to a tick old): the face keeps to
    /// the executor's phase. Returns when it wants to look again (wall ns), if before the
    /// next slot.
    pub fn publish(&mut self, read_at_ns: i64, slot: bool) -> anyhow::Result<Option<i64>> {
        let mut again: Option<i64> = None;
        for arm in &mut self.arms {
            if let Some(sample) = arm.subscriber.latest()? {
                let state: cell_ipc::JointState = *sample;
                if state.validate().is_err() {
                    self.counts.invalid += 1;
                } else {
                    let stamp = arm
                        .epoch
                        .stamp_ns(state.executor_pid, state.time_s, read_at_ns);
                    arm.newest = Some((state, stamp));
                }
            }
            if slot {
                arm.due_since.get_or_insert(read_at_ns);
            }
            let (Some(since), Some((state, stamp))) = (arm.due_since, arm.newest) else {
                continue;
            };
            let id = (state.executor_pid, state.tick);
            let fresh = arm.last != Some(id);
            // A sample taken at or after the slot is the one to send; failing that, the
            // newest once a tick has passed without one (an executor that is late).
            let waited = read_at_ns - since > self.tick_ns + TICK_MARGIN_NS;
            if !(fresh && (stamp + TICK_MARGIN_NS >= since || waited)) {
                if !waited {
                    let next_tick = stamp + self.tick_ns + TICK_MARGIN_NS;
                    let at = next_tick.max(read_at_ns + TICK_MARGIN_NS / 2);
                    again = Some(again.map_or(at, |a| a.min(at)));
                }
                continue;
            }
            arm.last = Some(id);
            arm.due_since = None;
            let message = message_of(&state, &arm.names, stamp);
            let sends = [
                self.publisher.publish(message).is_ok(),
                arm.speed_scaling
                    .publish(Float64 {
                        data: state.time_scale * 100.0,
                    })
                    .is_ok(),
                arm.gripper_opening
                    .publish(Float64 {
                        data: state.gripper_width_m,
                    })
                    .is_ok(),
            ];
            self.counts.published += 1;
            self.counts.send_failures += sends.iter().filter(|ok| !**ok).count() as u64;
        }
        Ok(again)
    }
}

/// How long after an executor tick its sample is looked for (ns): the executor publishes
/// within its tick, well inside this.
const TICK_MARGIN_NS: i64 = 300_000;

fn publisher_of(
    node: &mut Node,
    namespace: &str,
    topic: &str,
) -> anyhow::Result<Publisher<Float64>> {
    publisher(node, namespace, topic, FLOAT64)
}

/// `state` as a `sensor_msgs/JointState` of the joints `names`, stamped `stamp_ns`.
pub fn message_of(state: &cell_ipc::JointState, names: &[String], stamp_ns: i64) -> JointState {
    JointState {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        },
        name: names.to_vec(),
        position: state.positions_rad.to_vec(),
        velocity: state.velocities_rad_s.to_vec(),
        effort: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_arm_has_the_urdf_names_and_several_are_prefixed() {
        assert_eq!(joint_names("arm1", 1)[0], "joint_1");
        assert_eq!(joint_names("arm1", 1)[5], "joint_6");
        assert_eq!(joint_names("left", 2)[2], "left_joint_3");
    }

    #[test]
    fn the_epoch_keeps_the_closest_reading_and_starts_again_with_a_new_clock() {
        let mut epoch = Epoch::default();
        // Clock zero at wall 1000 s: samples read 3 ms, then 1 ms, then 5 ms late.
        let zero = 1_000_000_000_000;
        assert_eq!(
            epoch.stamp_ns(7, 1.0, zero + 1_003_000_000),
            zero + 1_003_000_000
        );
        assert_eq!(
            epoch.stamp_ns(7, 2.0, zero + 2_001_000_000),
            zero + 2_001_000_000
        );
        // The 1 ms reading is kept: a late read does not move the stamps.
        assert_eq!(
            epoch.stamp_ns(7, 3.0, zero + 3_005_000_000),
            zero + 3_001_000_000
        );
        // The executor restarted 100 s later: its clock is at 0.5 s.
        let restart = zero + 100_000_000_000;
        assert_eq!(
            epoch.stamp_ns(7, 0.5, restart + 502_000_000),
            restart + 502_000_000
        );
        // Another executor process: its own clock.
        assert_eq!(
            epoch.stamp_ns(8, 0.5, restart + 900_000_000),
            restart + 900_000_000
        );
    }

    #[test]
    fn a_message_carries_the_measured_positions_and_velocities() {
        let state = cell_ipc::JointState {
            positions_rad: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
            velocities_rad_s: [1.0, 0.0, -1.0, 0.0, 0.0, 2.0],
            commanded_positions_rad: [9.0; 6],
            ..Default::default()
        };
        let m = message_of(&state, &joint_names("arm1", 1), 1_500_000_000);
        assert_eq!(m.position, state.positions_rad.to_vec());
        assert_eq!(m.velocity, state.velocities_rad_s.to_vec());
        assert_eq!(m.header.stamp, Time::new(1, 500_000_000));
        assert!(m.effort.is_empty());
    }
}
