//! `cell submit TASKS.toml`: hands a task file's tasks to a running cell (`cell run
//! --serve`), where they join the same queue as its own, and follows them to their end
//! with the lines `cell run` prints. The tasks live as long as this command: stopping it
//! (Ctrl-C) gives up those not yet ended, as `cell cancel` would.

use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use cell_config::TaskConfig;
use cell_ipc::services::{self, MAX_OPEN_TASKS, Pending, create_node};
use cell_ipc::{
    FixedText, PlanEventKind, ServiceNames, SupportMode, TaskStage, TaskSubmission, TaskUpdate,
};

use crate::launcher::{done_line, planned_line};

/// How long a cell takes at most to say it has taken a task.
const QUEUED_WITHIN: Duration = Duration::from_secs(5);

/// The submission of a task file's task.
pub fn submission(task: &TaskConfig) -> anyhow::Result<TaskSubmission> {
    let support = match task.support.as_str() {
        "planar" => SupportMode::Planar,
        "pin" => SupportMode::Pin,
        _ => SupportMode::Mixed,
    };
    Ok(TaskSubmission {
        name: fixed(task, "name", &task.name)?,
        arm: fixed(task, "arm name", task.arm.as_deref().unwrap_or(""))?,
        object: fixed(task, "object", &task.object)?,
        scale: task.scale,
        from: task.from.unwrap_or_default(),
        to: task.to,
        has_from: u32::from(task.from.is_some()),
        support: support.code(),
    })
}

/// `value` as a field of `task`'s submission, or why it does not fit.
fn fixed<const N: usize>(
    task: &TaskConfig,
    what: &str,
    value: &str,
) -> anyhow::Result<FixedText<N>> {
    FixedText::new(value).map_err(|e| {
        anyhow::anyhow!(
            "task `{}`: the {what} is {} bytes; it holds at most {}",
            task.name,
            e.len,
            e.capacity
        )
    })
}

/// One task handed in and what became of it.
struct Handed {
    name: String,
    pending: Option<Pending<TaskSubmission, TaskUpdate>>,
    sent: Instant,
    queued: bool,
    /// Its end: success and what the cell said.
    end: Option<(bool, String)>,
}

/// Submits the tasks of `file` to the cell on `root` and follows them: the summary, and
/// whether every task succeeded.
pub fn submit(root: &str, file: &std::path::Path) -> anyhow::Result<(String, bool)> {
    let text = std::fs::read_to_string(file)
        .with_context(|| format!("cannot read task file {}", file.display()))?;
    let tasks = cell_config::parse_tasks(&text, &file.display().to_string())?;
    let submissions: Vec<TaskSubmission> =
        tasks.iter().map(submission).collect::<Result<_, _>>()?;
    let names = ServiceNames::new(root);
    let node = create_node(&names.node("cell-submit"))?;
    let client = services::task_client(&node, &names)?;
    let mut handed: Vec<Handed> = Vec::new();
    let mut next = 0;
    let interrupted = loop {
        let mut open = handed.iter().filter(|h| h.pending.is_some()).count();
        while next < submissions.len() && open < MAX_OPEN_TASKS {
            open += 1;
            handed.push(Handed {
                name: tasks[next].name.clone(),
                pending: Some(client.send(&submissions[next])?),
                sent: Instant::now(),
                queued: false,
                end: None,
            });
            next += 1;
        }
        for h in &mut handed {
            follow(h, root)?;
        }
        if next == submissions.len() && handed.iter().all(|h| h.end.is_some()) {
            break false;
        }
        if node.wait(Duration::from_millis(20)).is_err() {
            break true;
        }
    };
    if interrupted {
        // Letting the requests go gives the open tasks up.
        for h in handed.iter_mut().filter(|h| h.end.is_none()) {
            h.pending = None;
            h.end = Some((false, "given up: cell submit was interrupted".into()));
        }
    }
    let ok = handed
        .iter()
        .filter(|h| h.end.as_ref().is_some_and(|e| e.0))
        .count();
    let mut out = String::new();
    for h in &handed {
        let (_, said) = h.end.as_ref().expect("every task has ended");
        out.push_str(&format!("{:<24} {said}\n", h.name));
    }
    out.push_str(&format!("{ok} of {} tasks succeeded", handed.len()));
    Ok((out, ok == handed.len()))
}

/// Reads task `h`'s new updates and prints them.
fn follow(h: &mut Handed, root: &str) -> anyhow::Result<()> {
    let Some(pending) = &h.pending else {
        return Ok(());
    };
    while let Some(response) = pending.receive()? {
        let update = *response.payload();
        let Ok(stage) = update.validate() else {
            continue;
        };
        let said = update.text.to_display().to_string();
        let event = update.event;
        match stage {
            TaskStage::Queued => {
                h.queued = true;
                println!("queued     {}", h.name);
            }
            TaskStage::Refused => {
                println!("refused    {}: {said}", h.name);
                h.end = Some((false, format!("refused: {said}")));
            }
            TaskStage::Event => match PlanEventKind::try_from(event.kind) {
                Ok(PlanEventKind::Planned) => println!("{}", planned_line(&h.name, &event)),
                Ok(PlanEventKind::Executing) => println!(
                    "executing  {}: {:.0} %",
                    h.name,
                    (event.progress * 100.0).max(0.0)
                ),
                Ok(PlanEventKind::Done) => println!("{}", done_line(&h.name, &event)),
                _ => {}
            },
            TaskStage::Retrying => println!(
                "retrying   {}: {said}; retry {}, from where its part is",
                h.name, update.retries
            ),
            TaskStage::Settled => {
                let detail = event.text.to_display();
                if update.success != 1 && detail.is_empty() {
                    println!("ended      {}: {said}", h.name);
                } else if update.success != 1 {
                    println!("ended      {}: {said} ({detail})", h.name);
                }
                h.end = Some((update.success == 1, said));
            }
        }
        if update.is_last() {
            h.pending = None;
            return Ok(());
        }
    }
    if !pending.is_connected() && h.sent.elapsed() > Duration::from_millis(200) {
        let said = if h.queued {
            format!("the cell on root `{root}` ended before the task did")
        } else {
            format!(
                "no cell takes tasks on root `{root}` (start one with `cell run --serve --root {root}`)"
            )
        };
        if !h.queued {
            bail!("{said}");
        }
        println!("ended      {}: {said}", h.name);
        h.end = Some((false, said));
        h.pending = None;
    } else if !h.queued && h.sent.elapsed() > QUEUED_WITHIN {
        bail!(
            "the cell on root `{root}` did not take task `{}` within {} s",
            h.name,
            QUEUED_WITHIN.as_secs()
        );
    }
    Ok(())
}
