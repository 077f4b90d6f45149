//! Who serves a service root: the live processes with nodes on it, refusing a second
//! cell on a root already served, and cleaning what dead processes left behind.

use iceoryx2::node::{Node, NodeView};
use iceoryx2::prelude::{CallbackProgression, NodeState};

use super::{Ipc, IpcError, ServiceNames};

/// A live process with a node on a service root.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Occupant {
    /// Its role on the root (`executor-arm1`, `planner`, `launcher`).
    pub role: String,
    pub pid: i32,
}

/// The live processes whose nodes serve `names`' root, found among iceoryx2's nodes.
pub fn occupants(names: &ServiceNames) -> Result<Vec<Occupant>, IpcError> {
    let prefix = names.node("");
    let mut found = Vec::new();
    Node::<Ipc>::list(iceoryx2::config::Config::global_config(), |state| {
        if let NodeState::Alive(view) = state
            && let Some(details) = view.details()
            && let Some(role) = details.name().as_str().strip_prefix(&prefix)
            && details.process_id().value() != std::process::id() as i32
        {
            found.push(Occupant {
                role: role.to_string(),
                pid: details.process_id().value(),
            });
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IpcError::new("list the iceoryx2 nodes", e))?;
    Ok(found)
}

/// Fails, naming the processes and the way out, when any role of `roles` (all roles when
/// empty) already has a live process on `names`' root.
pub fn claim_root(names: &ServiceNames, roles: &[&str]) -> Result<(), RootTaken> {
    let mut taken: Vec<Occupant> = occupants(names)
        .map_err(RootTaken::Ipc)?
        .into_iter()
        .filter(|o| {
            roles.is_empty()
                || roles
                    .iter()
                    .any(|r| o.role == *r || o.role.starts_with(&format!("{r}-")))
        })
        .collect();
    // One line per process, by its main role (an executor has a node for its state
    // publisher too).
    taken.sort_by_key(|o| (o.pid, o.role.len()));
    taken.dedup_by_key(|o| o.pid);
    if taken.is_empty() {
        return Ok(());
    }
    Err(RootTaken::Served {
        root: names.root().to_string(),
        by: taken
            .iter()
            .map(|o| format!("{} (pid {})", o.role, o.pid))
            .collect::<Vec<_>>()
            .join(", "),
    })
}

/// Why a process may not serve a root.
#[derive(Debug, thiserror::Error)]
pub enum RootTaken {
    #[error(
        "service root `{root}` is already served by {by}: stop that cell first, or give this one its own root with --root NAME"
    )]
    Served { root: String, by: String },
    #[error(transparent)]
    Ipc(IpcError),
}

/// Removes what dead processes' nodes left in shared memory (iceoryx2's own dead-node
/// cleanup); returns how many nodes were dead. A launcher calls it before it starts its
/// children, so a cell killed with SIGKILL leaves nothing in the way of the next one.
pub fn remove_dead_nodes() -> Result<usize, IpcError> {
    let mut removed = 0;
    Node::<Ipc>::list(iceoryx2::config::Config::global_config(), |state| {
        if let NodeState::Dead(view) = state
            && view.try_remove_stale_resources().is_ok()
        {
            removed += 1;
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IpcError::new("list the iceoryx2 nodes", e))?;
    Ok(removed)
}
