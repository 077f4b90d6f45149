//! `cell stop|hold|resume|reset ARM` and `cell speed ARM PERCENT`: an operator's command
//! to one arm of a running cell.
//! It goes to the arm's executor over its command service; the answer and what the arm
//! does next are printed. With no executor running for the arm it says so and fails.

use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use cell_config::Cell;
use cell_ipc::services::{self, create_node};
use cell_ipc::{CommandKind, ExecutorCommand, ExecutorMode, JointState, ServiceNames};

/// How long a live executor takes at most to publish a state, and to answer.
const STATE_WITHIN: Duration = Duration::from_millis(500);
const ANSWER_WITHIN: Duration = Duration::from_secs(2);

/// Sends `command` (its sequence is set here) to `arm` on `root`: the line to print, or
/// an error saying why not.
pub fn command(
    config: Option<&std::path::Path>,
    root: &str,
    arm: &str,
    command: ExecutorCommand,
) -> anyhow::Result<String> {
    let kind = command.validate()?;
    let cell = Cell::load(config)?;
    if !cell.config.arms.iter().any(|a| a.name == arm) {
        bail!(
            "`{arm}` is not an arm of this cell; arms: {}",
            cell.arm_names().join(", ")
        );
    }
    let names = ServiceNames::new(root);
    let node = create_node(&names.node("cell-operator"))?;
    let states = services::state_subscriber(&node, &names, arm)?;
    let before = live_state(&states, STATE_WITHIN).with_context(|| {
        format!("no executor runs arm `{arm}` on root `{root}` (is the cell running? `cell run --root {root}`)")
    })?;
    let client = services::command_client(&node, &names, arm)?;
    let sequence = u64::from(std::process::id()) << 20 | (before.tick & 0xF_FFFF);
    let pending = client.send(&ExecutorCommand {
        sequence,
        ..command
    })?;
    let start = Instant::now();
    let ack = loop {
        if let Some(ack) = pending.receive()? {
            break *ack.payload();
        }
        if start.elapsed() > ANSWER_WITHIN {
            bail!(
                "arm `{arm}`'s executor (pid {}) did not answer the {} within {} s",
                before.executor_pid,
                kind.name(),
                ANSWER_WITHIN.as_secs()
            );
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let was = mode_name(before.mode);
    if ack.accepted != 1 {
        bail!(
            "arm `{arm}` refused the {}: {} (it stays {was})",
            kind.name(),
            ack.text.to_display()
        );
    }
    // What the arm does next: a stop or hold ramps the clock down first.
    std::thread::sleep(Duration::from_millis(300));
    let after = live_state(&states, STATE_WITHIN).unwrap_or(before);
    let what = match kind {
        CommandKind::Speed => format!(
            "speed {:.0} % taken; the clock ran at {:.0} %, now {:.0} %",
            command.speed_fraction * 100.0,
            before.time_scale * 100.0,
            after.time_scale * 100.0
        ),
        CommandKind::Stop | CommandKind::Hold if before.active_plan_id != 0 => format!(
            "{} taken (stands within {}); {was} -> {}",
            kind.name(),
            stop_distance(after.stop_distance_rad),
            mode_name(after.mode)
        ),
        _ => format!("{} taken; {was} -> {}", kind.name(), mode_name(after.mode)),
    };
    Ok(format!(
        "{arm}: {what} (plan {}, segment {}, {} queued, speed {:.0} %)",
        after.active_plan_id,
        after.active_segment,
        after.queued_segments,
        after.speed_fraction * 100.0
    ))
}

fn stop_distance(rad: f64) -> String {
    if rad < 0.0 {
        "a distance it could not predict".into()
    } else {
        format!("{rad:.3} rad of any joint")
    }
}

fn mode_name(code: u32) -> &'static str {
    ExecutorMode::try_from(code).map_or("an unknown mode", |m| m.name())
}

/// The arm's newest state, if its executor publishes one within `within` and its process
/// is alive (same host: a stale state of a dead executor is not a running cell).
fn live_state(states: &services::StateSubscriber, within: Duration) -> Option<JointState> {
    let start = Instant::now();
    let mut newest = None;
    while start.elapsed() < within {
        if let Ok(Some(sample)) = states.latest() {
            newest = Some(*sample.payload());
        }
        if let Some(s) = newest {
            let alive = std::path::Path::new(&format!("/proc/{}", s.executor_pid)).exists();
            return alive.then_some(s);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

/// `cell cancel TASK`: asks the launcher running the cell on `root` to give the task up.
/// The line to print, or an error (no such task, already ended, no cell running).
pub fn cancel(root: &str, task: &str) -> anyhow::Result<String> {
    let names = ServiceNames::new(root);
    let request = cell_ipc::CancelRequest {
        task: cell_ipc::FixedText::new(task).map_err(|e| {
            anyhow::anyhow!(
                "the task name is {} bytes; a task name holds at most {}",
                e.len,
                e.capacity
            )
        })?,
    };
    request.validate()?;
    let node = create_node(&names.node("cell-cancel"))?;
    let client = services::cancel_client(&node, &names)?;
    let pending = client.send(&request)?;
    let start = Instant::now();
    let ack = loop {
        if let Some(ack) = pending.receive()? {
            break *ack.payload();
        }
        if !pending.is_connected() && start.elapsed() > Duration::from_millis(200) {
            bail!(
                "no cell is running tasks on root `{root}` (is it running? `cell run --root {root}`)"
            );
        }
        if start.elapsed() > ANSWER_WITHIN {
            bail!(
                "the cell on root `{root}` did not answer within {} s",
                ANSWER_WITHIN.as_secs()
            );
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let text = ack.text.to_display().to_string();
    match ack.validate()? {
        cell_ipc::CancelOutcome::Dequeued | cell_ipc::CancelOutcome::Stopped => Ok(text),
        cell_ipc::CancelOutcome::Unknown | cell_ipc::CancelOutcome::Finished => bail!("{text}"),
    }
}
