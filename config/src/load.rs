//! Reading cell files: the embedded default, a file on disk, or a string.

use std::path::{Path, PathBuf};

use crate::cell::CellConfig;
use crate::error::{ConfigError, SpanIndex, parse_error};
use crate::validate::validate;

/// The embedded default cell (`config/cell.toml`), with its comments.
pub const DEFAULT_CELL_TOML: &str = include_str!("../cell.toml");

/// Where a configuration came from.
#[derive(Debug, Clone, PartialEq)]
pub enum CellSource {
    Embedded,
    File(PathBuf),
}

/// A validated cell configuration and its origin (for resolving relative paths, such as
/// `robot.urdf`: see `cell_robot::RobotModel::for_cell`).
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub config: CellConfig,
    pub source: CellSource,
}

impl Cell {
    /// The embedded default cell.
    pub fn embedded() -> Result<Self, ConfigError> {
        let config = parse_str(DEFAULT_CELL_TOML, "<embedded cell.toml>")?;
        Ok(Self {
            config,
            source: CellSource::Embedded,
        })
    }

    /// `path` when given, else the embedded default.
    pub fn load(path: Option<&Path>) -> Result<Self, ConfigError> {
        match path {
            Some(path) => Self::from_file(path),
            None => Self::embedded(),
        }
    }

    /// Reads and validates a cell file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        let config = parse_str(&text, &path.display().to_string())?;
        Ok(Self {
            config,
            source: CellSource::File(path.to_path_buf()),
        })
    }

    /// The names of the cell's arms, in file order.
    pub fn arm_names(&self) -> Vec<String> {
        self.config.arms.iter().map(|a| a.name.clone()).collect()
    }

    /// The index of the arm a `--arm NAME` flag names (the first arm without one), or a
    /// message naming the arms there are.
    pub fn arm_index(&self, name: Option<&str>) -> Result<usize, String> {
        let Some(name) = name else { return Ok(0) };
        self.config
            .arms
            .iter()
            .position(|a| a.name == name)
            .ok_or_else(|| {
                format!(
                    "--arm `{name}` is not an arm of this cell; arms: {}",
                    self.arm_names().join(", ")
                )
            })
    }
}

/// Parses and validates cell TOML; `file` names the source in errors.
pub fn parse_str(text: &str, file: &str) -> Result<CellConfig, ConfigError> {
    let spans = SpanIndex::new(text);
    let config: CellConfig =
        toml::from_str(text).map_err(|e| parse_error(text, file, &spans, &e))?;
    let mut problems = validate(&config);
    if problems.is_empty() {
        return Ok(config);
    }
    for p in &mut problems {
        p.line = spans.line_of(&p.key);
    }
    Err(ConfigError::Invalid {
        file: file.to_string(),
        problems,
    })
}
