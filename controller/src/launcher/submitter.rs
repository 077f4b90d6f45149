//! Whoever handed a task to the running cell over `<root>/tasks`: what they are told of it
//! (queued, the planner's events with progress at most every [`TASK_PROGRESS_EVERY`],
//! retries, its end), and whether they still hold their request.

use std::time::Instant;

use cell_ipc::services::{Active, RequestServer, TASK_PROGRESS_EVERY};
use cell_ipc::{PlanEvent, PlanEventKind, TaskStage, TaskSubmission, TaskUpdate};

/// The server of `<root>/tasks`.
pub(crate) type Intake = RequestServer<TaskSubmission, TaskUpdate>;

/// Whoever handed a task in, and what they have not been told yet.
pub(crate) struct Submitter {
    request: Active<TaskSubmission, TaskUpdate>,
    outbox: Vec<TaskUpdate>,
    latest: PlanEvent,
    progress_sent: Option<Instant>,
}

impl Submitter {
    /// The submitter of `request`, told its task is queued (as `latest` says) on the first
    /// flush.
    pub(crate) fn new(request: Active<TaskSubmission, TaskUpdate>, latest: PlanEvent) -> Self {
        Self {
            request,
            outbox: vec![TaskUpdate::new(TaskStage::Queued, latest, "")],
            latest,
            progress_sent: None,
        }
    }

    /// The planner's `event` of the task; progress more often than the limit is left out.
    pub(crate) fn event(&mut self, event: &PlanEvent) {
        self.latest = *event;
        if event.kind == PlanEventKind::Executing.code() {
            if self
                .progress_sent
                .is_some_and(|t| t.elapsed() < TASK_PROGRESS_EVERY)
            {
                return;
            }
            self.progress_sent = Some(Instant::now());
        }
        self.outbox
            .push(TaskUpdate::new(TaskStage::Event, *event, ""));
    }

    /// The task aborted with `event` and runs again, for the `retries`-th time.
    pub(crate) fn retrying(&mut self, event: &PlanEvent, retries: u32) {
        self.latest = *event;
        self.outbox.push(TaskUpdate {
            retries,
            ..TaskUpdate::new(TaskStage::Retrying, *event, event.text.to_display())
        });
    }

    /// Whether the submitter still holds its request.
    pub(crate) fn connected(&self) -> bool {
        self.request.is_connected()
    }

    /// Sends what waits; a response its client's buffer cannot take is lost (the server
    /// does not wait for a client that stopped reading).
    pub(crate) fn flush(&mut self, intake: &Intake) {
        for update in self.outbox.drain(..) {
            let _ = intake.respond(&self.request, &update);
        }
    }

    /// The task ended (`success`, after `retries`, as `outcome` says): the last update,
    /// then the request is let go.
    pub(crate) fn settled(mut self, intake: &Intake, success: bool, retries: u32, outcome: &str) {
        self.outbox.push(TaskUpdate {
            success: u32::from(success),
            retries,
            ..TaskUpdate::new(TaskStage::Settled, self.latest, outcome)
        });
        self.flush(intake);
    }
}
