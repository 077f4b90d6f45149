//! `cell-ros`: the cell's face towards ROS 2. It speaks DDS/RTPS as ROS 2's default
//! middleware (Fast DDS) does, through ros2-client over RustDDS, so a ROS 2 machine sees the
//! cell as it sees a ROS 2 arm driver, and the cell's host needs no ROS installation.
//!
//! What it serves today ([`joint_states`]): `/joint_states` (sensor_msgs/JointState, the
//! URDF's joint names, measured positions and velocities, stamped with the executor's
//! sample time), and per arm `/<arm>/speed_scaling` (std_msgs/Float64, percent, as UR's
//! driver publishes it) and `/<arm>/gripper_opening` (std_msgs/Float64, m). It reads each
//! arm's executor over the same iceoryx2 state service the planner and the bridge read.
//!
//! Why ros2-client over RustDDS: it is the one ROS 2 client library in pure Rust (r2r and
//! rclrs need a sourced ROS 2 installation), it interoperates with Fast DDS (tested here
//! against rclpy), and it has actions. What it does not do: announce REP-2011 type hashes
//! in DDS discovery (RustDDS sends no endpoint user data), so rclpy lists the face's
//! endpoints with an INVALID type hash; matching in DDS is by topic and type name and does
//! not depend on it ([`type_hash`] computes the hashes the face's types have).

pub mod bind;
pub mod cell;
pub mod follow;
pub mod joint_states;
pub mod msg;
mod qos;
pub mod type_hash;

use std::net::Ipv4Addr;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use cell_ipc::ServiceNames;
use cell_ipc::services::create_node;
use ros2_client::dds::rustdds::{
    DomainParticipantBuilder, DomainParticipantStatusEvent, DomainParticipantStatusListener,
    StatusEvented,
};
use ros2_client::{Context, NodeName, NodeOptions};

/// What one `cell-ros` serves.
#[derive(Debug, Clone)]
pub struct Options {
    pub root: String,
    pub arms: Vec<String>,
    pub domain_id: u16,
    /// The interface DDS uses (its IPv4 address).
    pub interface: Ipv4Addr,
    pub joint_state_rate_hz: f64,
    /// The executors' loop rate: the face reads each sample just after its tick.
    pub executor_rate_hz: f64,
    pub control: follow::Control,
    /// Each arm's controller namespace, in the order of `arms`.
    pub namespaces: Vec<String>,
    /// The limits a motion's rest on its path keeps to.
    pub limits: cell_planner::motion::timing::TimingLimits,
}

/// How often the face looks for DDS sockets open to every interface.
const SOCKETS_EVERY: Duration = Duration::from_secs(3);

/// The ROS 2 node's name.
pub const NODE_NAME: &str = "cell_ros";

/// The DDS participant on the cell file's domain and interface (its sockets kept to the
/// interface's device: [`bind`]), and the face's node.
fn ros_node(options: &Options) -> anyhow::Result<(Context, ros2_client::Node, String)> {
    let device = bind::device_of(options.interface)?;
    let participant = DomainParticipantBuilder::new(options.domain_id)
        .with_only_networks([options.interface])
        .build()
        .with_context(|| {
            format!(
                "creating the DDS participant in domain {} on {}",
                options.domain_id, options.interface
            )
        })?;
    bind::keep_to(&device)?;
    let context =
        Context::from_domain_participant(participant).context("creating the ROS 2 context")?;
    let node = context
        .new_node(
            NodeName::new("/", NODE_NAME).map_err(|e| anyhow::anyhow!("node name: {e:?}"))?,
            NodeOptions::new().enable_rosout(false),
        )
        .context("creating the ROS 2 node")?;
    bind::keep_to(&device)?;
    Ok((context, node, device))
}

/// Serves until SIGINT/SIGTERM (or the launcher's death).
pub fn run(options: &Options) -> anyhow::Result<()> {
    let names = ServiceNames::new(&options.root);
    let ipc = create_node(&names.node("ros"))?;
    let (context, mut node, device) = ros_node(options)?;
    let mut states = joint_states::JointStates::new(
        &mut node,
        &ipc,
        &names,
        &options.arms,
        options.executor_rate_hz,
    )?;
    let mut follows = Vec::new();
    for (i, arm) in options.arms.iter().enumerate() {
        let setup = follow::FollowSetup {
            arm,
            names: joint_states::joint_names(arm, options.arms.len()),
            namespace: options.namespaces[i].clone(),
            control: options.control,
            limits: options.limits,
        };
        follows.push(follow::Follow::new(&mut node, &ipc, &names, setup)?);
    }
    let mut moves = cell::MoveParts::new(&mut node, &ipc, &names, options.control)?;
    let mut world =
        cell::world::World::new(&mut node, &ipc, &names, &options.arms, options.control)?;
    eprintln!(
        "ros: serving arms {:?} on `{}` to ROS 2 domain {} on {} ({device} only; /joint_states at {} Hz; trajectories at {:?}; /cell/move_part, /cell/world_state, /cell/command; control {:?})",
        options.arms,
        options.root,
        options.domain_id,
        options.interface,
        options.joint_state_rate_hz,
        options.namespaces,
        options.control,
    );
    // Who leaves the domain: a running goal whose client left comes to rest.
    let departures = context.domain_participant().status_listener();
    let launcher = cell_ipc::supervision::LauncherWatch::from_env();
    let period = Duration::from_secs_f64(1.0 / options.joint_state_rate_hz);
    let mut next = Instant::now();
    let mut look_again: Option<Instant> = None;
    let mut sockets_checked = Instant::now();
    loop {
        if sockets_checked.elapsed() > SOCKETS_EVERY {
            sockets_checked = Instant::now();
            let late = bind::keep_to(&device)?;
            if !late.is_empty() {
                eprintln!(
                    "ros: kept DDS sockets opened since the start to {device}: ports {late:?}"
                );
            }
        }
        let now = Instant::now();
        let slot = now >= next;
        if slot || look_again.is_some_and(|t| now >= t) {
            let wall = wall_ns();
            look_again = states
                .publish(wall, slot)?
                .map(|at| now + Duration::from_nanos((at - wall).max(0) as u64));
        }
        if slot {
            // The next slot on the grid; a late turn skips the slots it missed.
            while next <= now {
                next += period;
            }
        }
        let gone = departed(&departures);
        for f in &mut follows {
            if !gone.is_empty() {
                f.clients_gone(&gone);
            }
            f.step()?;
        }
        moves.step();
        world.step();
        let wake = look_again.map_or(next, |t| t.min(next));
        let sleep = wake
            .saturating_duration_since(Instant::now())
            .min(qos::TURN);
        match ipc.wait(sleep) {
            Err(iceoryx2::node::NodeWaitFailure::TerminationRequest) => break,
            // Another signal (SIGCONT after a stop, a debugger) is no reason to end.
            Err(iceoryx2::node::NodeWaitFailure::Interrupt) | Ok(()) => {}
        }
        if let Some(watch) = launcher.filter(|w| w.launcher_gone()) {
            eprintln!("ros: the launcher (pid {}) is gone; stopping", watch.pid());
            break;
        }
    }
    say_stopped(&states, &follows, &moves, &world);
    Ok(())
}

/// The stop line: what the face sent, refused and dropped.
fn say_stopped(
    states: &joint_states::JointStates,
    follows: &[follow::Follow],
    moves: &cell::MoveParts,
    world: &cell::world::World,
) {
    let c = states.counts;
    let (mut malformed, mut refused, mut succeeded) = (moves.malformed + world.malformed, 0, 0);
    for f in follows {
        malformed += f.counts.malformed;
        refused += f.counts.refused;
        succeeded += f.counts.succeeded;
    }
    eprintln!(
        "ros: stopped; {} joint states sent, {} invalid states refused, {} sends failed; trajectories: {succeeded} done, {refused} refused or aborted; moves: {} done, {} not; {malformed} malformed messages dropped",
        c.published, c.invalid, c.send_failures, moves.succeeded, moves.failed
    );
}

/// The participants and writers that left since the last look (a few at a time).
fn departed(listener: &DomainParticipantStatusListener) -> Vec<follow::Gone> {
    let mut gone = Vec::new();
    for _ in 0..64 {
        match listener.try_recv_status() {
            Some(DomainParticipantStatusEvent::ParticipantLost { id, .. }) => {
                let mut prefix = [0; 12];
                prefix.copy_from_slice(&id.as_ref()[..12]);
                gone.push(follow::Gone::Participant(prefix));
            }
            Some(DomainParticipantStatusEvent::WriterLost { guid, .. }) => {
                gone.push(follow::Gone::Writer(guid.into()));
            }
            Some(_) => {}
            None => break,
        }
    }
    gone
}

/// Now, in ns since the Unix epoch.
fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}
