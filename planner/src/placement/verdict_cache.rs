//! The robustness check's verdicts kept on disk: about 2.5 s of physics per part the first
//! time a planner meets it, a file read after that.
//!
//! An entry is one file named by a hash of everything the verdicts depend on: the check's
//! models and constants, the pin length, the part's physics pieces, every candidate
//! placement's pose, and the identity of the running executable (its path, size and
//! modification time), so a rebuilt planner never trusts an older one's verdicts. The
//! file holds a second, differently seeded hash of the same key and the verdicts; one
//! that does not match, cannot be read or is cut short is ignored and rewritten. Writes
//! go to a temporary file renamed into place, so planners sharing the folder never read
//! half a file.
//!
//! The folder: `$REGRASP_CELL_CACHE` (`off` turns the cache off), else
//! `$XDG_CACHE_HOME/regrasp-cell`, else `$HOME/.cache/regrasp-cell`; none of them, no
//! cache. A folder that cannot be written only costs the check its time.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Bump when the meaning of a verdict changes in a way the key does not show.
const FORMAT: &str = "regrasp-cell robust verdicts v1";

/// The cache folder, if there is one.
pub(super) fn folder() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("REGRASP_CELL_CACHE") {
        return (dir != "off" && !dir.is_empty()).then(|| PathBuf::from(dir));
    }
    if let Some(dir) = std::env::var_os("XDG_CACHE_HOME").filter(|d| !d.is_empty()) {
        return Some(PathBuf::from(dir).join("regrasp-cell"));
    }
    let home = std::env::var_os("HOME").filter(|d| !d.is_empty())?;
    Some(PathBuf::from(home).join(".cache").join("regrasp-cell"))
}

/// FNV-1a (64 bit) from `seed`: stable across builds and platforms, as a file name must be.
fn fnv1a(bytes: &[u8], seed: u64) -> u64 {
    bytes.iter().fold(seed, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

const SEED_NAME: u64 = 0xcbf2_9ce4_8422_2325;
const SEED_CHECK: u64 = 0x84222325_cbf29ce4;

/// The key text: `parts` (each written with `{:?}`, which prints every float exactly)
/// after the format and the running executable's identity.
pub(super) fn key(parts: &[&dyn std::fmt::Debug]) -> String {
    let mut key = String::from(FORMAT);
    if let Some((path, meta)) = std::env::current_exe()
        .ok()
        .and_then(|p| std::fs::metadata(&p).ok().map(|m| (p, m)))
    {
        let modified = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_nanos());
        let _ = write!(key, "|{}|{}|{modified}", path.display(), meta.len());
    }
    for part in parts {
        let _ = write!(key, "|{part:?}");
    }
    key
}

fn entry(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!(
        "{:016x}.verdicts",
        fnv1a(key.as_bytes(), SEED_NAME)
    ))
}

/// The verdicts stored in `dir` for `key`, when there are `count` of them.
pub(super) fn load(dir: &Path, key: &str, count: usize) -> Option<Vec<bool>> {
    let text = std::fs::read_to_string(entry(dir, key)).ok()?;
    let mut lines = text.lines();
    if lines.next()? != FORMAT {
        return None;
    }
    let check = u64::from_str_radix(lines.next()?, 16).ok()?;
    if check != fnv1a(key.as_bytes(), SEED_CHECK) {
        return None;
    }
    let verdicts: Option<Vec<bool>> = lines
        .next()?
        .chars()
        .map(|c| match c {
            '1' => Some(true),
            '0' => Some(false),
            _ => None,
        })
        .collect();
    verdicts.filter(|v| v.len() == count)
}

/// Stores `verdicts` in `dir` for `key`; failures are silent (the cache only saves time).
pub(super) fn store(dir: &Path, key: &str, verdicts: &[bool]) {
    if std::fs::create_dir_all(dir).is_err() {
        return;
    }
    let path = entry(dir, key);
    let bits: String = verdicts
        .iter()
        .map(|v| if *v { '1' } else { '0' })
        .collect();
    let text = format!(
        "{FORMAT}\n{:016x}\n{bits}\n",
        fnv1a(key.as_bytes(), SEED_CHECK)
    );
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let temporary = path.with_extension(format!("tmp.{}.{nanos}", std::process::id()));
    if std::fs::write(&temporary, text).is_ok() && std::fs::rename(&temporary, &path).is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_come_back_for_their_key_only_and_a_damaged_entry_is_ignored() {
        let dir = std::env::temp_dir().join(format!("verdict-cache-{}", std::process::id()));
        let a = key(&[&"l", &[1.0_f64, 2.0]]);
        let b = key(&[&"l", &[1.0_f64, 2.000_000_000_000_001]]);
        assert_ne!(a, b);
        assert_eq!(load(&dir, &a, 3), None);
        store(&dir, &a, &[true, false, true]);
        assert_eq!(load(&dir, &a, 3), Some(vec![true, false, true]));
        assert_eq!(load(&dir, &a, 4), None, "another count of placements");
        assert_eq!(load(&dir, &b, 3), None, "another key");
        let path = entry(&dir, &a);
        std::fs::write(&path, format!("{FORMAT}\n0000000000000000\n101\n")).unwrap();
        assert_eq!(load(&dir, &a, 3), None, "a check hash that does not match");
        std::fs::write(&path, "garbage").unwrap();
        assert_eq!(load(&dir, &a, 3), None);
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp."))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
