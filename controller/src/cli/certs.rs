//! `cell certs`: the cell's CA and its hosts' certificates for mutual TLS between them
//! (`init`, `show`, `renew`, `rollover`), made from the cell file's endpoints.

use std::path::{Path, PathBuf};

use cell_certs::{Role, issue, read};
use cell_config::Cell;

/// The folder a command works in: the one given, else the cell file's `bridge.security.certs`.
fn folder(cell: &Cell, given: Option<&Path>) -> PathBuf {
    given.map_or_else(|| cell_certs::certs_dir(cell), Path::to_path_buf)
}

fn listing(files: &[PathBuf]) -> String {
    files
        .iter()
        .map(|f| format!("  {}", f.display()))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `cell certs init`.
pub fn init(config: Option<&Path>, root: &str, out: &Path, days: u32) -> anyhow::Result<String> {
    let cell = Cell::load(config)?;
    let files = issue::init(&cell.config, root, out, days)?;
    Ok(format!(
        "cell certs: a new CA and the certificates of `{}` and `{}` ({days} days):\n{}\nCopy the planner host ca.pem, planner.pem and planner.key, the arms host ca.pem, arms.pem and arms.key (into the folder bridge.security.certs names), and keep ca.key off both.",
        Role::Planner.common_name(root),
        Role::Arms.common_name(root),
        listing(&files)
    ))
}

/// `cell certs show`.
pub fn show(config: Option<&Path>, dir: Option<&Path>) -> anyhow::Result<String> {
    let cell = Cell::load(config)?;
    Ok(read::show(&folder(&cell, dir), read::now_unix())?)
}

/// `cell certs renew`.
pub fn renew(
    config: Option<&Path>,
    root: &str,
    dir: Option<&Path>,
    role: &str,
    days: u32,
    ca_key: Option<&Path>,
) -> anyhow::Result<String> {
    let cell = Cell::load(config)?;
    let role = Role::parse(role)?;
    let files = issue::renew(&cell.config, root, &folder(&cell, dir), role, days, ca_key)?;
    Ok(format!(
        "cell certs: renewed `{}` for {days} days:\n{}\nCopy both files to the {} host; its bridge takes them at its next start.",
        role.common_name(root),
        listing(&files),
        role.name()
    ))
}

/// `cell certs rollover`.
pub fn rollover(
    config: Option<&Path>,
    root: &str,
    dir: Option<&Path>,
    days: u32,
) -> anyhow::Result<String> {
    let cell = Cell::load(config)?;
    let files = issue::rollover(&cell.config, root, &folder(&cell, dir), days)?;
    Ok(format!(
        "cell certs: a new CA beside the old one; ca.pem trusts both:\n{}\nCopy every host the new ca.pem first, then its new certificate and key; once all run on them, remove the old CA (the second in ca.pem) and ca.old.key.",
        listing(&files)
    ))
}

/// The check `cell run` makes of this host's certificate before it starts anything: for a
/// split cell with mutual TLS, `role`'s certificate must be valid now; its warnings.
pub fn check_before_start(cell: &Cell, role: Role, root: &str) -> anyhow::Result<Vec<String>> {
    let bridge = &cell.config.bridge;
    if bridge.remote_arms.is_empty() {
        return Ok(Vec::new());
    }
    if !bridge.security.is_mtls() {
        return Ok(vec![format!(
            "bridge.security.mode = \"none\": the link between the hosts has no certificate and no access control; anyone who reaches {:?} can drive the arms {:?}",
            bridge.planner_host.listen, bridge.remote_arms
        )]);
    }
    let dir = cell_certs::certs_dir(cell);
    let own = read::check_own(&dir, role, root, read::now_unix())
        .map_err(|e| anyhow::anyhow!("this host's certificate (the {} host): {e}", role.name()))?;
    Ok(own.warnings)
}
