//! The source tree's house rules, measured: no `.rs` file over a line limit, no function
//! over a line limit, no two files that import one another (directly or round a circle).
//!
//! Entry point: [`check`] walks every package under a root (each folder with a
//! `Cargo.toml` and Rust sources), follows each crate root's `mod` declarations to its
//! files ([`modules`]), reads every function's span and every path that names one of the
//! crate's own modules ([`scan`]) and finds the circles in the file graph ([`cycles`]).
//! The binary `tree-rules` prints the [`Report`]; the package's test runs it on this
//! repository, so `cargo test --workspace` fails when a rule is broken.

mod cycles;
mod modules;
mod scan;

pub use scan::LongFunction;
use std::path::{Path, PathBuf};

/// How long a file or function may be, in lines.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub file_lines: usize,
    pub function_lines: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            file_lines: 500,
            function_lines: 100,
        }
    }
}

/// What broke the rules, with paths relative to the checked root.
#[derive(Debug, Default)]
pub struct Report {
    pub long_files: Vec<(PathBuf, usize)>,
    pub long_functions: Vec<LongFunction>,
    /// Each circle of files that import one another, smallest file first.
    pub cycles: Vec<Vec<PathBuf>>,
    /// The imports inside those circles: from, its line, to, the path as written.
    pub cycle_imports: Vec<(PathBuf, usize, PathBuf, String)>,
    /// Files that could not be read or parsed, with why: a rule cannot be checked there.
    pub unreadable: Vec<(PathBuf, String)>,
}

impl Report {
    pub fn is_clean(&self) -> bool {
        self.long_files.is_empty()
            && self.long_functions.is_empty()
            && self.cycles.is_empty()
            && self.unreadable.is_empty()
    }
}

/// Checks every package under `root` (skipping `target/` and hidden folders).
pub fn check(root: &Path, limits: Limits) -> Report {
    let mut report = Report::default();
    let tree = modules::load(root, &mut report.unreadable);
    let relative = |path: &Path| path.strip_prefix(root).unwrap_or(path).to_path_buf();
    for (path, lines) in &tree.line_counts {
        if *lines > limits.file_lines {
            report.long_files.push((relative(path), *lines));
        }
    }
    let scanned = scan::scan(&tree);
    for function in scanned.functions {
        if function.lines > limits.function_lines {
            report.long_functions.push(LongFunction {
                file: relative(&function.file),
                ..function
            });
        }
    }
    report.cycles = cycles::find(&scanned.imports)
        .into_iter()
        .map(|circle| circle.iter().map(|path| relative(path)).collect())
        .collect();
    for circle in &report.cycles {
        for ((from, to), (line, written)) in &scanned.evidence {
            let (from, to) = (relative(from), relative(to));
            if circle.contains(&from) && circle.contains(&to) {
                report
                    .cycle_imports
                    .push((from, *line, to, written.clone()));
            }
        }
    }
    report.long_files.sort();
    report
        .long_functions
        .sort_by(|a, b| (&a.file, a.line).cmp(&(&b.file, b.line)));
    report.cycles.sort();
    report
}
