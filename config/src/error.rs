//! Configuration errors that say where (file, line, key), what (the value given) and how to
//! fix it (what is allowed).

use std::ops::Range;
use std::path::PathBuf;

use toml::de::{DeTable, DeValue};

/// One value that failed validation.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Dotted key path, `arm[1].name` for arrays.
    pub key: String,
    /// 1-based line of the key in the file; `None` when the value came from the defaults.
    pub line: Option<usize>,
    /// The value as given.
    pub value: String,
    /// What is allowed, phrased as a fix.
    pub allowed: String,
}

/// Anything that can go wrong while reading a cell file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error(
        "cannot read cell file `{}`: {error}\n  fix: check the path (relative paths start in the current directory); without a file the embedded default cell is used",
        path.display()
    )]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The file is not valid TOML, has an unknown key or a value of the wrong type.
    #[error("{file}:{line}:{column}: {key_part}{message}", key_part = key.as_ref().map(|k| format!("`{k}`: ")).unwrap_or_default())]
    Parse {
        file: String,
        line: usize,
        column: usize,
        key: Option<String>,
        message: String,
    },
    /// The file parses but values are out of range or inconsistent.
    #[error("{}", render_problems(file, problems))]
    Invalid {
        file: String,
        problems: Vec<Problem>,
    },
}

fn render_problems(file: &str, problems: &[Problem]) -> String {
    let mut out = format!("{file}: {} invalid value(s)", problems.len());
    for p in problems {
        let place = match p.line {
            Some(line) => format!("{file}:{line}"),
            None => format!("{file} (default)"),
        };
        out.push_str(&format!(
            "\n  {place}: `{}` = {}: {}",
            p.key, p.value, p.allowed
        ));
    }
    out
}

impl ConfigError {
    /// The problems of an `Invalid` error, empty for the others.
    pub fn problems(&self) -> &[Problem] {
        match self {
            ConfigError::Invalid { problems, .. } => problems,
            _ => &[],
        }
    }
}

/// 1-based line and column of a byte offset.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The spanned key tree of a document, for mapping key paths to lines and back.
pub(crate) struct SpanIndex<'a> {
    text: &'a str,
    root: Option<DeTable<'a>>,
}

impl<'a> SpanIndex<'a> {
    pub(crate) fn new(text: &'a str) -> Self {
        let root = DeTable::parse(text).ok().map(|t| t.into_inner());
        Self { text, root }
    }

    /// Line of the key at `path` (segments as in [`Problem::key`]), if the file states it.
    pub(crate) fn line_of(&self, path: &str) -> Option<usize> {
        let mut table = self.root.as_ref()?;
        let mut span: Option<Range<usize>> = None;
        let segments: Vec<&str> = path.split('.').collect();
        for (i, segment) in segments.iter().enumerate() {
            let (name, index) = split_index(segment);
            let (key, value) = table.get_key_value(name)?;
            span = Some(key.span());
            let mut value = value;
            if let Some(index) = index {
                let DeValue::Array(items) = value.get_ref() else {
                    return None;
                };
                value = items.get(index)?;
                span = Some(value.span());
            }
            if i + 1 < segments.len() {
                let DeValue::Table(inner) = value.get_ref() else {
                    return span.map(|s| line_column(self.text, s.start).0);
                };
                table = inner;
            }
        }
        span.map(|s| line_column(self.text, s.start).0)
    }

    /// Dotted path of the innermost key whose key or value span contains `offset`.
    pub(crate) fn key_at(&self, offset: usize) -> Option<String> {
        let mut path = Vec::new();
        find_key(self.root.as_ref()?, offset, &mut path);
        (!path.is_empty()).then(|| path.join("."))
    }
}

fn split_index(segment: &str) -> (&str, Option<usize>) {
    match segment.split_once('[') {
        Some((name, rest)) => (name, rest.trim_end_matches(']').parse().ok()),
        None => (segment, None),
    }
}

fn find_key(table: &DeTable<'_>, offset: usize, path: &mut Vec<String>) {
    for (key, value) in table.iter() {
        let in_key = key.span().contains(&offset);
        let in_value = value.span().contains(&offset);
        if !(in_key || in_value || table_contains(value.get_ref(), offset)) {
            continue;
        }
        path.push(key.get_ref().to_string());
        match value.get_ref() {
            DeValue::Table(inner) => find_key(inner, offset, path),
            DeValue::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    let inside =
                        item.span().contains(&offset) || table_contains(item.get_ref(), offset);
                    if inside {
                        if let Some(last) = path.last_mut() {
                            last.push_str(&format!("[{i}]"));
                        }
                        if let DeValue::Table(inner) = item.get_ref() {
                            find_key(inner, offset, path);
                        }
                        break;
                    }
                }
            }
            _ => {}
        }
        return;
    }
}

/// Tables written as `[section]` headers have a span that covers only the header, so look
/// inside them for the offset too.
fn table_contains(value: &DeValue<'_>, offset: usize) -> bool {
    match value {
        DeValue::Table(inner) => inner.iter().any(|(k, v)| {
            k.span().contains(&offset)
                || v.span().contains(&offset)
                || table_contains(v.get_ref(), offset)
        }),
        DeValue::Array(items) => items
            .iter()
            .any(|v| v.span().contains(&offset) || table_contains(v.get_ref(), offset)),
        _ => false,
    }
}

/// A TOML deserialisation error of `text` as a located [`ConfigError::Parse`].
pub(crate) fn parse_error(
    text: &str,
    file: &str,
    spans: &SpanIndex,
    e: &toml::de::Error,
) -> ConfigError {
    let offset = e.span().map_or(0, |s| s.start);
    let (line, column) = line_column(text, offset);
    ConfigError::Parse {
        file: file.to_string(),
        line,
        column,
        key: e.span().and_then(|s| spans.key_at(s.start)),
        message: e.message().trim().to_string(),
    }
}
