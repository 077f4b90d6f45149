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

#[cfg(test)]
mod tests {
    use super::*;
    use cell_ipc::FixedText;

    fn lid_flip() -> TaskSubmission {
        TaskSubmission {
            name: FixedText::new("lid flip").unwrap(),
            arm: FixedText::empty(),
            object: FixedText::new("1t1p").unwrap(),
            scale: 1.0,
            from: [0.45, -0.1, 0.0, 0.0],
            to: [0.5, 0.05, 0.5, 5.0],
            has_from: 1,
            support: SupportMode::Pin.code(),
        }
    }

    #[test]
    fn a_submission_is_checked_as_a_task_files_task_is() {
        let arms = vec!["arm1".to_string()];
        let task = task_of(&lid_flip(), &arms).unwrap();
        assert_eq!((task.support.as_str(), task.arm), ("pin", None));
        assert_eq!(task.from, Some([0.45, -0.1, 0.0, 0.0]));
        let cases = [
            (
                TaskSubmission {
                    scale: 50.0,
                    ..lid_flip()
                },
                "`scale` = 50 must be in [0.1, 10]",
            ),
            (
                TaskSubmission {
                    to: [0.5, 0.05, 0.5, 2.5],
                    ..lid_flip()
                },
                "`to` = [0.5, 0.05, 0.5, 2.5] must be [x, y, yaw, placement index]",
            ),
            (
                TaskSubmission {
                    arm: FixedText::new("left").unwrap(),
                    ..lid_flip()
                },
                "names arm `left`, but the cell's arms are arm1",
            ),
            (
                TaskSubmission {
                    support: 9,
                    ..lid_flip()
                },
                "unknown support mode code 9",
            ),
        ];
        for (bad, says) in cases {
            let why = task_of(&bad, &arms).unwrap_err();
            assert!(why.contains(says), "`{why}` should say `{says}`");
        }
    }

    #[test]
    fn any_bytes_a_peer_writes_are_a_task_or_a_refusal_never_a_panic() {
        // Every field of a submission is plain data, so any bytes are one; a peer process
        // can write any into shared memory. Seeded xorshift, so a failure repeats.
        let arms = vec!["arm1".to_string()];
        let mut x: u64 = 0x5eed_7a5c;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let (mut taken, mut refused) = (0, 0);
        for round in 0..3000 {
            let mut s = lid_flip();
            let size = std::mem::size_of::<TaskSubmission>();
            // SAFETY: TaskSubmission is repr(C) integers, floats and byte arrays: every
            // bit pattern is a value of it.
            let bytes = unsafe {
                std::slice::from_raw_parts_mut((&mut s as *mut TaskSubmission).cast::<u8>(), size)
            };
            let flips = if round % 2 == 0 { 3 } else { size };
            for _ in 0..flips {
                let at = (next() % size as u64) as usize;
                bytes[at] = next() as u8;
            }
            match task_of(&s, &arms) {
                Ok(task) => {
                    assert!(task_problems(&task).is_empty());
                    assert!(task.arm.as_ref().is_none_or(|a| arms.contains(a)));
                    taken += 1;
                }
                Err(why) => {
                    assert!(!why.is_empty());
                    refused += 1;
                }
            }
        }
        assert!(
            taken > 100 && refused > 1000,
            "{taken} taken, {refused} refused"
        );
    }
}
