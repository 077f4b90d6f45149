//! The launch's one rerun recording: an id for all children, their sink flags, a viewer
//! started once for `--spawn`, and the per-child files merged into one at the end.

use std::path::{Path, PathBuf};

use cell_config::LoggingConfig;
use cell_ipc::JointState;
use cell_recording::{
    LogOverrides, LogSettings, LogSink, check_viewer_reachable, new_recording_id, part_file,
};

/// How the children of one launch log.
#[derive(Debug, Clone)]
pub struct LaunchRecording {
    settings: LogSettings,
    recording_id: String,
    /// Where children stream (spawn and connect).
    url: Option<String>,
}

impl LaunchRecording {
    /// Resolves the sink of a cell on service root `root`; with `spawn`, starts the viewer
    /// now so every child can connect.
    pub fn start(
        config: &LoggingConfig,
        overrides: &LogOverrides,
        root: &str,
    ) -> anyhow::Result<Self> {
        let mut settings =
            LogSettings::resolve(config, overrides, "cell").map_err(anyhow::Error::msg)?;
        // The merged file is the configured path itself (the children's files carry roles),
        // or, for a cell on another root, that path named for the root: two cells side by
        // side write two recordings.
        if matches!(settings.sink, LogSink::File(_)) && overrides.file.is_none() {
            settings.sink = LogSink::File(file_of_root(Path::new(&config.path), root));
        }
        let url = match &settings.sink {
            LogSink::Spawn => Some(spawn_viewer()?),
            LogSink::Connect(url) => {
                check_viewer_reachable(url).map_err(anyhow::Error::msg)?;
                Some(url.clone())
            }
            LogSink::None | LogSink::File(_) => None,
        };
        Ok(Self {
            recording_id: overrides
                .recording_id
                .clone()
                .unwrap_or_else(new_recording_id),
            settings,
            url,
        })
    }

    /// The file of `role`'s `restart`-th run (0 = the first) with the file sink.
    fn part(&self, merged: &Path, role: &str, restart: u32) -> PathBuf {
        if restart == 0 {
            part_file(merged, role)
        } else {
            part_file(merged, &format!("{role}.restart{restart}"))
        }
    }

    /// The logging flags of child `role` for its `restart`-th run.
    pub fn child_args(&self, role: &str, restart: u32) -> Vec<String> {
        let mut args = vec!["--recording-id".to_string(), self.recording_id.clone()];
        match (&self.settings.sink, &self.url) {
            (LogSink::File(merged), _) => {
                args.push("--log-file".into());
                args.push(self.part(merged, role, restart).display().to_string());
            }
            (_, Some(url)) => args.extend([
                "--log-sink".into(),
                "connect".into(),
                "--log-url".into(),
                url.clone(),
            ]),
            _ => args.extend(["--log-sink".into(), "none".into()]),
        }
        args
    }

    /// After the children stopped: merges their files (file sink) and describes the
    /// recording and each arm's logger drops, for the summary.
    pub fn finish(
        &self,
        roles: &[(String, u32)],
        arms: &[(String, Option<JointState>)],
    ) -> Vec<String> {
        let mut lines = Vec::new();
        match &self.settings.sink {
            LogSink::File(merged) => {
                // Last started first: the planner's scene and plans lead the file.
                let parts: Vec<PathBuf> = roles
                    .iter()
                    .rev()
                    .flat_map(|(role, restarts)| {
                        (0..=*restarts).map(move |r| self.part(merged, role, r))
                    })
                    .collect();
                lines.push(merge(&parts, merged));
            }
            LogSink::Spawn | LogSink::Connect(_) => lines.push(format!(
                "recording {} streamed to {}",
                self.recording_id,
                self.url.as_deref().unwrap_or("?")
            )),
            LogSink::None => lines.push("logging off".into()),
        }
        if self.settings.is_enabled() {
            for (arm, state) in arms {
                lines.push(match state {
                    Some(s) => format!(
                        "logging {arm}: {} samples logged, {} dropped (logger behind)",
                        s.timing.log_samples, s.timing.log_dropped
                    ),
                    None => format!("logging {arm}: no state received"),
                });
            }
        }
        lines
    }
}

/// `out/cell.rrd` for the default root, `out/cell.ROOT.rrd` for any other.
pub fn file_of_root(path: &Path, root: &str) -> PathBuf {
    if root == cell_ipc::services::DEFAULT_ROOT {
        return path.to_path_buf();
    }
    let stem = path
        .file_stem()
        .map_or("cell".into(), |s| s.to_string_lossy().into_owned());
    let root: String = root
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    path.with_file_name(format!("{stem}.{root}.rrd"))
}

#[cfg(feature = "rerun")]
fn spawn_viewer() -> anyhow::Result<String> {
    let options = rerun::SpawnOptions::default();
    rerun::spawn(&options).map_err(|e| {
        anyhow::anyhow!(
            "cannot start the rerun viewer ({e}); install it with `pip install rerun-sdk==0.36.3`"
        )
    })?;
    let url = format!("rerun+http://{}/proxy", options.connect_addr());
    // The viewer binds its port a moment after it starts; the children connect at once.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while let Err(e) = check_viewer_reachable(&url) {
        if std::time::Instant::now() > deadline {
            anyhow::bail!("the rerun viewer started but is not listening after 20 s: {e}");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    Ok(url)
}

#[cfg(not(feature = "rerun"))]
fn spawn_viewer() -> anyhow::Result<String> {
    anyhow::bail!("--spawn needs the `rerun` feature; this build has none")
}

#[cfg(feature = "rerun")]
fn merge(parts: &[PathBuf], merged: &Path) -> String {
    match cell_recording::merge_files(parts, merged) {
        Ok(report) => {
            for part in parts.iter().filter(|p| !report.missing.contains(p)) {
                let _ = std::fs::remove_file(part);
            }
            let mut line = format!(
                "recording written to {} ({} messages from {} processes); open it with `rerun {}`",
                merged.display(),
                report.messages,
                parts.len() - report.missing.len(),
                merged.display()
            );
            for cut in &report.cut_short {
                line.push_str(&format!(
                    "\n{} was cut short (its process was killed); it is merged up to the break",
                    cut.display()
                ));
            }
            line
        }
        Err(e) => format!(
            "the recording could not be merged into {} ({e:#}); the per-process files stay: {}",
            merged.display(),
            parts
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

#[cfg(not(feature = "rerun"))]
fn merge(_parts: &[PathBuf], _merged: &Path) -> String {
    "built without the `rerun` feature: nothing was logged".into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_root_has_its_own_recording_file() {
        let path = Path::new("out/cell.rrd");
        assert_eq!(file_of_root(path, "cell"), path);
        assert_eq!(
            file_of_root(path, "line-2"),
            Path::new("out/cell.line-2.rrd")
        );
        assert_eq!(
            file_of_root(path, "plant/cell 3"),
            Path::new("out/cell.plant_cell_3.rrd")
        );
    }
}
