//! `<root>/tasks`: tasks handed to the running cell (`cell submit`, the ROS 2 face's move
//! action) join the same queue as the task file's. Each is checked as a task file's task
//! is, then followed: its submitter hears it queued, the planner's events (progress at
//! most every [`TASK_PROGRESS_EVERY`]), its retries and its end. A submitter that lets its
//! request go (it left, or cancelled) gives the task up as `cell cancel` would.

use cell_config::{TaskConfig, task_problems};
use cell_ipc::{PlanEvent, PlanEventKind, SupportMode, TaskSubmission, TaskUpdate};

use super::submitter::{Intake, Submitter};
use super::tasks::{Tracked, placement_request};

/// Most submissions taken per turn of the loop: a flood waits for the next turn.
const TAKE_PER_TURN: usize = 16;

/// Takes new submissions: each is refused with why (all of them when the cell takes no
/// more tasks: `closed`), or queued as a task of `arm_names`' cell under the next request
/// id.
pub(crate) fn take_submissions(
    intake: &Intake,
    tracked: &mut Vec<Tracked>,
    arm_names: &[String],
    next_id: &mut u64,
    closed: Option<&str>,
) -> anyhow::Result<()> {
    for _ in 0..TAKE_PER_TURN {
        let Some(request) = intake.receive()? else {
            break;
        };
        let submission = *request.payload();
        let checked = match closed {
            Some(why) => Err(why.to_string()),
            None => task_of(&submission, arm_names),
        };
        let task = match checked {
            Ok(task) => task,
            Err(why) => {
                eprintln!("cell: refused a submitted task: {why}");
                let _ = intake.respond(&request, &TaskUpdate::refused(&why));
                continue;
            }
        };
        let arm = task.arm.clone().unwrap_or_else(|| arm_names[0].clone());
        let placement = match placement_request(*next_id, &arm, &task) {
            Ok(p) => p,
            Err(e) => {
                let _ = intake.respond(&request, &TaskUpdate::refused(&format!("{e:#}")));
                continue;
            }
        };
        *next_id += 1;
        println!("received   {} (submitted to the running cell)", task.name);
        let latest = PlanEvent::new(placement.request_id, PlanEventKind::Accepted);
        let mut submitter = Submitter::new(request, latest);
        submitter.flush(intake);
        let mut t = Tracked::new(task, arm, placement);
        t.submitter = Some(submitter);
        tracked.push(t);
    }
    Ok(())
}

/// Sends each open task's news to its submitter; a task whose submitter let its request
/// go is given up (its arm stops on its path, as `cell cancel` does).
pub(crate) fn tell_submitters(intake: &Intake, tracked: &mut [Tracked]) {
    for t in tracked.iter_mut().filter(|t| t.result.is_none()) {
        let Some(s) = &mut t.submitter else {
            continue;
        };
        s.flush(intake);
        if !s.connected() {
            let running = t.planned.is_some();
            println!(
                "cancelled  {}: its submitter let it go{}",
                t.task.name,
                if running {
                    "; its arm stops on its path"
                } else {
                    ""
                }
            );
            let mut result = super::tasks::aborted(t, "");
            result.outcome = if running {
                "cancelled by its submitter (stopped on its path)".into()
            } else {
                "cancelled by its submitter (never started)".into()
            };
            t.finish(result);
        }
    }
}

/// The task a submission names, checked as a task file's task is.
fn task_of(s: &TaskSubmission, arm_names: &[String]) -> Result<TaskConfig, String> {
    let support = s.validate().map_err(|e| e.to_string())?;
    let name = s.name.to_display().to_string();
    let arm = match s.arm.to_display() {
        "" => None,
        arm if arm_names.iter().any(|a| a == arm) => Some(arm.to_string()),
        arm => {
            return Err(format!(
                "task `{name}` names arm `{arm}`, but the cell's arms are {}",
                arm_names.join(", ")
            ));
        }
    };
    let task = TaskConfig {
        name: name.clone(),
        arm,
        object: s.object.to_display().to_string(),
        scale: s.scale,
        from: (s.has_from == 1).then_some(s.from),
        to: s.to,
        support: match support {
            SupportMode::Planar => "planar",
            SupportMode::Pin => "pin",
            SupportMode::Mixed => "mixed",
        }
        .to_string(),
    };
    let problems: Vec<String> = task_problems(&task)
        .into_iter()
        .map(|(key, value, allowed)| format!("`{key}` = {value} {allowed}"))
        .collect();
    if problems.is_empty() {
        Ok(task)
    } else {
        Err(format!("task `{name}`: {}", problems.join("; ")))
    }
}
