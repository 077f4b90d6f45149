//! Where a process's rerun data goes, and the one recording all processes of a cell share.
//!
//! The launcher picks a recording id and hands it to every child with `--recording-id`;
//! each child opens a stream with that id under [`APPLICATION_ID`], so the viewer shows one
//! recording. With the file sink each child writes its own file and the launcher merges them
//! into the configured path when the children have stopped ([`merge_files`]).

use std::path::{Path, PathBuf};

use cell_config::LoggingConfig;

/// The rerun application every process of the cell logs under.
pub const APPLICATION_ID: &str = "regrasp_cell";

/// How long a process waits at exit for its logged data to reach the sink; a viewer that
/// went away must not hold up a shutdown.
pub const FLUSH_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(2);

/// What is wrong with where the logged data should go.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SinkError {
    #[error("log sink `{0}` is not one of file, spawn, connect, none")]
    UnknownSink(String),
    #[error("`{url}` is not a viewer address like rerun+http://127.0.0.1:9876/proxy ({problem})")]
    NotAnAddress { url: String, problem: String },
    #[error(
        "no rerun viewer is listening at {0}; start one with `rerun` (pip install rerun-sdk==0.36.3), or choose another sink (--spawn, a file)"
    )]
    NoViewer(String),
}

/// Checks that something listens at a viewer address such as
/// `rerun+http://127.0.0.1:9876/proxy`, so a wrong or closed address is an error at
/// start instead of data silently going nowhere.
pub fn check_viewer_reachable(url: &str) -> Result<(), SinkError> {
    use std::net::ToSocketAddrs;
    let rest = url.split_once("://").map_or(url, |(_, rest)| rest);
    let host_port = rest.split('/').next().unwrap_or(rest);
    let addresses: Vec<_> = host_port
        .to_socket_addrs()
        .map_err(|e| SinkError::NotAnAddress {
            url: url.to_string(),
            problem: e.to_string(),
        })?
        .collect();
    for address in &addresses {
        if std::net::TcpStream::connect_timeout(address, std::time::Duration::from_secs(1)).is_ok()
        {
            return Ok(());
        }
    }
    Err(SinkError::NoViewer(url.to_string()))
}

/// Where logged data goes.
#[derive(Debug, Clone, PartialEq)]
pub enum LogSink {
    None,
    /// An `.rrd` file (parent folders are created).
    File(PathBuf),
    /// Start a viewer and stream to it.
    Spawn,
    /// Stream to a running viewer at this address.
    Connect(String),
}

/// Command-line overrides of the `[logging]` section, shared by the cell's binaries.
#[derive(Debug, Clone, Default, PartialEq, clap::Args)]
pub struct LogOverrides {
    /// Where rerun data goes: file, spawn (start a viewer), connect or none; default from
    /// the cell file's [logging] section.
    #[arg(long = "log-sink", value_name = "SINK")]
    pub sink: Option<String>,
    /// The .rrd file of the file sink (implies --log-sink file).
    #[arg(long = "log-file", value_name = "FILE.rrd")]
    pub file: Option<PathBuf>,
    /// The viewer address of the connect sink.
    #[arg(long = "log-url", value_name = "URL")]
    pub url: Option<String>,
    /// Log into this recording (the launcher gives all its children one).
    #[arg(long = "recording-id", value_name = "ID")]
    pub recording_id: Option<String>,
}

/// A process's logging, resolved from the cell file and its flags.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSettings {
    pub sink: LogSink,
    /// `None`: a fresh recording of this process alone.
    pub recording_id: Option<String>,
    pub state_rate_hz: f64,
    pub queue_capacity: usize,
    pub memory_limit_bytes: u64,
}

impl LogSettings {
    /// The `[logging]` section with `overrides` applied, for a process in `role`. A
    /// `--log-file` alone selects the file sink. Without one, the file is the configured
    /// path with the role in its name ([`part_file`]), so two processes started by hand
    /// never write the same file.
    pub fn resolve(
        config: &LoggingConfig,
        overrides: &LogOverrides,
        role: &str,
    ) -> Result<Self, SinkError> {
        let sink_name = match (&overrides.sink, &overrides.file) {
            (Some(sink), _) => sink.as_str(),
            (None, Some(_)) => "file",
            (None, None) => config.sink.as_str(),
        };
        let sink = match sink_name {
            "none" => LogSink::None,
            "file" => LogSink::File(
                overrides
                    .file
                    .clone()
                    .unwrap_or_else(|| part_file(Path::new(&config.path), role)),
            ),
            "spawn" => LogSink::Spawn,
            "connect" => LogSink::Connect(overrides.url.clone().unwrap_or(config.url.clone())),
            other => return Err(SinkError::UnknownSink(other.to_string())),
        };
        Ok(Self {
            sink,
            recording_id: overrides.recording_id.clone(),
            state_rate_hz: config.state_rate_hz,
            queue_capacity: config.queue_capacity as usize,
            memory_limit_bytes: u64::from(config.memory_limit_mib) << 20,
        })
    }

    pub fn is_enabled(&self) -> bool {
        self.sink != LogSink::None
    }
}

/// A recording id unique to this launch: time and process id.
pub fn new_recording_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    format!("cell-{nanos:x}-{}", std::process::id())
}

/// Where one process of a launch writes with the file sink: `out/cell.rrd` becomes
/// `out/cell.<role>.rrd`.
pub fn part_file(merged: &Path, role: &str) -> PathBuf {
    let stem = merged
        .file_stem()
        .map_or("cell".into(), |s| s.to_string_lossy().into_owned());
    merged.with_file_name(format!("{stem}.{role}.rrd"))
}

#[cfg(feature = "rerun")]
pub use with_rerun::{MergeReport, merge_files, open, transform};

#[cfg(feature = "rerun")]
mod with_rerun {
    use std::io::BufReader;
    use std::path::{Path, PathBuf};

    use anyhow::Context;
    use re_log_encoding::{DecoderApp, Encoder, EncodingOptions};
    use rerun::RecordingStream;
    use rerun::external::re_build_info::CrateVersion;
    use rerun::log::{ChunkBatcherConfig, LogMsg};

    use super::{APPLICATION_ID, LogSettings, LogSink};

    /// Opens the stream `settings` asks for; `None` with the `none` sink.
    pub fn open(settings: &LogSettings) -> anyhow::Result<Option<RecordingStream>> {
        let batcher = ChunkBatcherConfig {
            max_bytes_in_flight: settings.memory_limit_bytes,
            ..ChunkBatcherConfig::DEFAULT
        };
        let mut builder = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
            .batcher_config(batcher)
            .default_enabled(true);
        if let Some(id) = &settings.recording_id {
            builder = builder.recording_id(id.clone());
        }
        let stream = match &settings.sink {
            LogSink::None => return Ok(None),
            LogSink::File(path) => {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).with_context(|| {
                        format!("cannot create the folder {} for the .rrd file", dir.display())
                    })?;
                }
                builder
                    .save(path)
                    .with_context(|| format!("cannot write the recording to {}", path.display()))?
            }
            LogSink::Spawn => builder
                .spawn()
                .context("cannot start the rerun viewer; is `rerun` on PATH (pip install rerun-sdk==0.36.3)?")?,
            LogSink::Connect(url) => {
                super::check_viewer_reachable(url)?;
                builder
                    .connect_grpc_opts(url.clone())
                    .with_context(|| format!("cannot stream to the rerun viewer at {url}"))?
            }
        };
        Ok(Some(stream))
    }

    /// A rigid transform as rerun's `Transform3D` (parent-from-child).
    pub fn transform(pose: &nalgebra::Isometry3<f64>) -> rerun::Transform3D {
        let t = pose.translation.vector.cast::<f32>();
        let q = pose.rotation.coords.cast::<f32>();
        rerun::Transform3D::from_translation_rotation(
            [t.x, t.y, t.z],
            rerun::Quaternion::from_xyzw([q.x, q.y, q.z, q.w]),
        )
    }

    /// What [`merge_files`] did.
    #[derive(Debug, Clone, PartialEq)]
    pub struct MergeReport {
        pub messages: u64,
        /// Inputs that were missing (a process that never started logging).
        pub missing: Vec<PathBuf>,
        /// Inputs that end in the middle of a message (their process was killed); what
        /// came before is merged.
        pub cut_short: Vec<PathBuf>,
    }

    /// Writes every message of `inputs`, in order, into one `.rrd` at `output`. The inputs
    /// stay; a missing input is reported, and so is one cut short (up to where it breaks).
    pub fn merge_files(inputs: &[PathBuf], output: &Path) -> anyhow::Result<MergeReport> {
        let file = std::fs::File::create(output)
            .with_context(|| format!("cannot create {}", output.display()))?;
        let mut encoder = Encoder::new_eager(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            std::io::BufWriter::new(file),
        )?;
        let mut report = MergeReport {
            messages: 0,
            missing: Vec::new(),
            cut_short: Vec::new(),
        };
        let mut announced = std::collections::HashSet::new();
        for input in inputs {
            let Ok(file) = std::fs::File::open(input) else {
                report.missing.push(input.clone());
                continue;
            };
            let length = file.metadata().map_or(0, |m| m.len());
            let mut messages = DecoderApp::decode_lazy(BufReader::new(file));
            let mut broken = false;
            for message in messages.by_ref() {
                // A process killed while writing leaves a file cut short: keep what it holds.
                let Ok(message) = message else {
                    broken = true;
                    break;
                };
                // Every process announces the shared recording; one announcement per
                // recording keeps the file's index (its footer) covering all processes.
                if let LogMsg::SetStoreInfo(info) = &message
                    && !announced.insert(info.info.store_id.clone())
                {
                    continue;
                }
                encoder.append(&message)?;
                report.messages += 1;
            }
            // The decoder stops quietly at a partial last message; the bytes it did not
            // take tell.
            if broken || messages.num_bytes_processed() < length {
                report.cut_short.push(input.clone());
            }
        }
        encoder.finish()?;
        encoder.flush_blocking()?;
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn logging() -> LoggingConfig {
        cell_config::CellConfig::default().logging
    }

    #[test]
    fn a_log_file_alone_selects_the_file_sink() {
        let overrides = LogOverrides {
            file: Some("run/x.rrd".into()),
            ..Default::default()
        };
        let settings = LogSettings::resolve(&logging(), &overrides, "planner").unwrap();
        assert_eq!(settings.sink, LogSink::File("run/x.rrd".into()));
    }

    #[test]
    fn without_a_file_each_role_gets_its_own_beside_the_configured_one() {
        let mut config = logging();
        config.sink = "file".into();
        config.path = "out/cell.rrd".into();
        let settings = LogSettings::resolve(&config, &LogOverrides::default(), "arm1").unwrap();
        assert_eq!(settings.sink, LogSink::File("out/cell.arm1.rrd".into()));
    }

    #[test]
    fn an_unknown_sink_is_named() {
        let overrides = LogOverrides {
            sink: Some("viewer".into()),
            ..Default::default()
        };
        let error = LogSettings::resolve(&logging(), &overrides, "cell").unwrap_err();
        assert_eq!(error, SinkError::UnknownSink("viewer".into()));
        assert!(error.to_string().contains("file, spawn, connect, none"));
    }

    #[test]
    fn a_viewer_address_without_a_port_is_not_an_address() {
        let error = check_viewer_reachable("rerun+http://localhost/proxy").unwrap_err();
        assert!(
            matches!(&error, SinkError::NotAnAddress { url, .. } if url.contains("localhost")),
            "{error}"
        );
    }
}
