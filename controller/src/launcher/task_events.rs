//! Following one task's plan events ([`poll_task`]): planned, executing, done (with where
//! the part came to rest), an abort that runs again from where the part is, or a failure
//! with its reason. [`super::supervise`] calls it for every task in flight.

use std::time::Instant;

use cell_ipc::{FailureReason, PlanEvent, PlanEventKind, StartFrom};

use super::tasks::{TaskResult, TaskRules, Tracked, aborted};

/// Takes the task's new events; true when there was one.
pub(super) fn poll_task(
    t: &mut Tracked,
    progress: bool,
    rules: TaskRules,
    next_id: &mut u64,
) -> anyhow::Result<bool> {
    let mut heard = false;
    loop {
        let Some(pending) = &t.pending else {
            return Ok(heard);
        };
        let Some(response) = pending.receive()? else {
            return Ok(heard);
        };
        heard = true;
        let event = *response.payload();
        let Ok((kind, reason)) = event.validate() else {
            continue;
        };
        let retry = kind == PlanEventKind::Aborted
            && t.retries < rules.retries
            && !matches!(reason, FailureReason::Stopped);
        if let Some(s) = &mut t.submitter {
            if retry {
                s.retrying(&event, t.retries + 1);
            } else {
                s.event(&event);
            }
        }
        match kind {
            PlanEventKind::Accepted => {}
            PlanEventKind::Planned => {
                print_planned(t, &event);
                t.planned = Some(event);
                t.started = Some(Instant::now());
            }
            PlanEventKind::Executing if progress => println!(
                "executing  {}: {:.0} %",
                t.task.name,
                (event.progress * 100.0).max(0.0)
            ),
            PlanEventKind::Executing => {}
            PlanEventKind::Done => {
                let result = done(t, &event, rules);
                t.finish(result);
                return Ok(true);
            }
            // An abort the operator did not ask for runs again, from where the part is
            // (the planner puts a held part down first).
            PlanEventKind::Aborted if retry => {
                t.retries += 1;
                println!(
                    "retrying   {}: {} ({}); retry {} of {}, from where its part is",
                    t.task.name,
                    reason.name(),
                    event.text.to_display(),
                    t.retries,
                    rules.retries
                );
                t.request.request_id = *next_id;
                *next_id += 1;
                t.request.start_from = StartFrom::World.code();
                t.pending = None;
                t.planned = None;
                t.started = None;
                return Ok(true);
            }
            PlanEventKind::Failed | PlanEventKind::Aborted => {
                let result = ended(t, &event, kind, reason);
                t.finish(result);
                return Ok(true);
            }
        }
    }
}

/// The `planned` line of task `t`.
fn print_planned(t: &Tracked, event: &PlanEvent) {
    println!("{}", planned_line(&t.task.name, event));
}

/// The line that says task `name` was planned as `event` says.
pub fn planned_line(name: &str, event: &PlanEvent) -> String {
    format!(
        "planned    {}: {} regrasp(s), {:.1} ms planning, {:.1} s of motion in {} segments{}{}",
        name,
        event.regrasps,
        event.plan_time_s * 1e3,
        event.duration_s,
        event.segments,
        if event.from_hand == 1 {
            ", from the hand (it begins with a place)"
        } else {
            ""
        },
        cell_ipc::comparison_text(event.alternatives as usize, event.runners_up())
    )
}

/// Task `t` done: where the part came to rest when the executor completed the plan (the
/// planner judged it within the cell's tolerances; by now the arm's state may show the
/// next task's part), and whether that is within the launcher's `rules` too.
fn done(t: &Tracked, event: &PlanEvent, rules: TaskRules) -> TaskResult {
    let (m, deg) = event.pose_error();
    println!("{}", done_line(&t.task.name, event));
    TaskResult {
        name: t.task.name.clone(),
        outcome: "done".into(),
        success: m <= rules.position_m && deg <= rules.angle_deg,
        retries: t.retries,
        regrasps: t.planned.map(|p| p.regrasps),
        plan_ms: t.planned.map(|p| p.plan_time_s * 1e3),
        execution_s: t.started.map(|s| s.elapsed().as_secs_f64()),
        pose_error: Some((m, deg)),
    }
}

/// The line that says task `name` is done, with where its part came to rest.
pub fn done_line(name: &str, event: &PlanEvent) -> String {
    let (m, deg) = event.pose_error();
    let at = event.part_final.translation_m;
    format!(
        "done       {}: the part rests {:.4} mm {:.3}° from its goal, at [{:.7}, {:.7}, {:.7}] m",
        name,
        m * 1e3,
        deg,
        at[0],
        at[1],
        at[2]
    )
}

/// Task `t` failed or aborted (`kind`) for `reason`, with the event's text.
fn ended(t: &Tracked, event: &PlanEvent, kind: PlanEventKind, reason: FailureReason) -> TaskResult {
    let verb = if kind == PlanEventKind::Failed {
        "failed"
    } else {
        "aborted"
    };
    println!(
        "{verb:<10} {}: {} ({})",
        t.task.name,
        reason.name(),
        event.text.to_display()
    );
    let mut result = aborted(
        t,
        &format!("{} — {}", reason.name(), event.text.to_display()),
    );
    result.outcome = format!("{verb}: {}", reason.name());
    if reason == FailureReason::PartOffGoal {
        result.pose_error = Some(event.pose_error());
    }
    result
}
