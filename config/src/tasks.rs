//! Task lists for `cell run`: placement requests, one `[[task]]` each.

use serde::Deserialize;

use crate::error::{ConfigError, Problem, SpanIndex, parse_error};

/// The embedded default task list (`config/tasks.toml`).
pub const DEFAULT_TASKS_TOML: &str = include_str!("../tasks.toml");

/// One placement request.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    pub name: String,
    /// Arm to run it on; the cell's first arm when omitted.
    #[serde(default)]
    pub arm: Option<String>,
    /// Built-in object name or a mesh path.
    pub object: String,
    #[serde(default = "one")]
    pub scale: f64,
    /// [x (m), y (m), yaw (rad), planar placement index]: the task brings a new part into
    /// the scene there. Omitted: the task moves the part the arm's previous task left,
    /// from where the cell's world state has it.
    #[serde(default)]
    pub from: Option<[f64; 4]>,
    pub to: [f64; 4],
    /// "planar", "pin" or "mixed".
    #[serde(default = "mixed")]
    pub support: String,
}

fn one() -> f64 {
    1.0
}

fn mixed() -> String {
    "mixed".into()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    #[serde(default)]
    task: Vec<TaskConfig>,
}

/// Parses and checks a task list; `file` names it in errors.
pub fn parse_tasks(text: &str, file: &str) -> Result<Vec<TaskConfig>, ConfigError> {
    parse(text, file, false)
}

/// As [`parse_tasks`], but a file with no task is an empty list (`cell run --serve`).
pub fn parse_tasks_or_none(text: &str, file: &str) -> Result<Vec<TaskConfig>, ConfigError> {
    parse(text, file, true)
}

/// What is wrong with one task, each as (its key, the value found, what is allowed): the
/// checks a task file's `[[task]]` gets, for a task that arrives another way too.
pub fn task_problems(t: &TaskConfig) -> Vec<(&'static str, String, &'static str)> {
    let mut problems = Vec::new();
    if !["planar", "pin", "mixed"].contains(&t.support.as_str()) {
        problems.push((
            "support",
            format!("\"{}\"", t.support),
            "must be \"planar\", \"pin\" or \"mixed\"",
        ));
    }
    let ends = [("from", t.from.as_ref()), ("to", Some(&t.to))];
    for (key, pose) in ends.into_iter().filter_map(|(k, p)| Some((k, p?))) {
        let id = pose[3];
        if !pose.iter().all(|v| v.is_finite()) || id < 0.0 || id.fract() != 0.0 {
            problems.push((
                key,
                format!("{pose:?}"),
                "must be [x, y, yaw, placement index] with finite numbers and a whole index ≥ 0",
            ));
        }
    }
    if !(t.scale.is_finite() && (0.1..=10.0).contains(&t.scale)) {
        problems.push(("scale", t.scale.to_string(), "must be in [0.1, 10]"));
    }
    problems
}

fn parse(text: &str, file: &str, may_be_empty: bool) -> Result<Vec<TaskConfig>, ConfigError> {
    let spans = SpanIndex::new(text);
    let parsed: TaskFile = toml::from_str(text).map_err(|e| parse_error(text, file, &spans, &e))?;
    let mut problems = Vec::new();
    let mut fail = |key: String, value: String, allowed: &str| {
        let line = spans.line_of(&key);
        problems.push(Problem {
            key,
            line,
            value,
            allowed: allowed.to_string(),
        });
    };
    if parsed.task.is_empty() && !may_be_empty {
        fail(
            "task".into(),
            "[]".into(),
            "must list at least one [[task]]",
        );
    }
    for (i, t) in parsed.task.iter().enumerate() {
        for (key, value, allowed) in task_problems(t) {
            fail(format!("task[{i}].{key}"), value, allowed);
        }
    }
    if problems.is_empty() {
        Ok(parsed.task)
    } else {
        Err(ConfigError::Invalid {
            file: file.to_string(),
            problems,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_tasks_parse_and_include_a_pin_task() {
        let tasks = parse_tasks(DEFAULT_TASKS_TOML, "tasks.toml").unwrap();
        assert!(tasks.len() >= 3);
        assert!(
            tasks
                .iter()
                .any(|t| t.object == "1t1p" && t.support == "pin")
        );
    }

    #[test]
    fn bad_tasks_name_their_line() {
        let e = parse_tasks("[[task]]\nname = \"x\"\nobject = \"l\"\nfrom = [0.4, 0.0, 0.0, 0.5]\nto = [0.5, 0.0, 0.0, 1]\nsupport = \"tabletop\"\n", "t.toml").unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("t.toml:6: `task[0].support` = \"tabletop\""),
            "{text}"
        );
        assert!(text.contains("t.toml:4: `task[0].from`"), "{text}");
        let e = parse_tasks(
            "[[task]]\nname = \"x\"\nobject = \"l\"\nfrom = [0.4, 0.0, 0.0, 0]\n",
            "t.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("missing field `to`"), "{e}");
    }
}
