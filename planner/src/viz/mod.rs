//! What the planner shows in rerun (DESIGN §8): the cell's fixed scene, each plan (the
//! part, the placements of its sequence with the grasps used, the regrasp graph with the
//! chosen path, the planned hand path) and its events; and, for `planner inspect`, one
//! object's placements, grasps and graph the way the paper's figures draw them.
//!
//! Without the `rerun` feature every call does nothing, so callers need no cfg of their own.

#[cfg(feature = "rerun")]
mod draw;
mod view;

use cell_config::CellConfig;
use cell_recording::LogSettings;

use crate::graph::PartPlan;
use crate::plan::SupportMode;
pub use view::{EXECUTOR_TIMELINE, Level, PLAN_TIMELINE, PlanView};

/// The planner's recording; a disabled one ignores every call.
pub struct PlanLog {
    #[cfg(feature = "rerun")]
    drawer: Option<draw::Drawer>,
}

impl PlanLog {
    /// Logs nothing.
    pub fn disabled() -> Self {
        Self {
            #[cfg(feature = "rerun")]
            drawer: None,
        }
    }

    /// Opens the sink `settings` name (`None`: disabled).
    pub fn open(settings: &LogSettings) -> anyhow::Result<Self> {
        #[cfg(feature = "rerun")]
        {
            let drawer = cell_recording::open(settings)?.map(draw::Drawer::new);
            Ok(Self { drawer })
        }
        #[cfg(not(feature = "rerun"))]
        {
            if settings.is_enabled() {
                eprintln!("planner: warning: built without the `rerun` feature; nothing is logged");
            }
            Ok(Self::disabled())
        }
    }

    pub fn is_enabled(&self) -> bool {
        #[cfg(feature = "rerun")]
        {
            self.drawer.is_some()
        }
        #[cfg(not(feature = "rerun"))]
        false
    }

    /// Table, pin and the workspace grid, and the viewer layout, once.
    pub fn scene(&mut self, config: &CellConfig) {
        #[cfg(feature = "rerun")]
        if let Some(d) = &mut self.drawer {
            let result = d.scene(config).and_then(|()| d.layout(config));
            d.report(result);
        }
        #[cfg(not(feature = "rerun"))]
        let _ = config;
    }

    /// Puts what is logged next at `time_s` on the executor clock (the arm's latest state),
    /// or off that timeline when unknown.
    pub fn at_executor_time(&mut self, time_s: Option<f64>) {
        #[cfg(feature = "rerun")]
        if let Some(d) = &self.drawer {
            d.at(time_s);
        }
        #[cfg(not(feature = "rerun"))]
        let _ = time_s;
    }

    /// A text line on `log/<arm>` (or `log/planner` without an arm).
    pub fn event(&mut self, arm: Option<&str>, text: &str, level: Level) {
        #[cfg(feature = "rerun")]
        if let Some(d) = &mut self.drawer {
            let result = d.event(arm, text, level);
            d.report(result);
        }
        #[cfg(not(feature = "rerun"))]
        let _ = (arm, text, level);
    }

    /// A finished plan (found or not).
    pub fn plan(&mut self, view: &PlanView<'_>) {
        #[cfg(feature = "rerun")]
        if let Some(d) = &mut self.drawer {
            let result = d.plan(view);
            d.report(result);
        }
        #[cfg(not(feature = "rerun"))]
        let _ = view;
    }

    /// One object alone: its placements of `support` in a row each, with their grasps, and
    /// its placement graph.
    pub fn object(&mut self, part: &PartPlan, support: SupportMode) {
        #[cfg(feature = "rerun")]
        if let Some(d) = &mut self.drawer {
            let result = d.object(part, support);
            d.report(result);
        }
        #[cfg(not(feature = "rerun"))]
        let _ = (part, support);
    }

    /// Waits until everything logged so far reached the sink.
    pub fn flush(&mut self) {
        #[cfg(feature = "rerun")]
        if let Some(d) = &mut self.drawer {
            d.flush();
        }
    }
}
