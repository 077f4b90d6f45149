//! The cell's own certificate authority and one certificate per host role, for mutual TLS
//! between the hosts' bridges (`cell certs`, and the check every secure start makes).
//!
//! A folder `cell certs init` writes holds:
//!
//! | file | what | belongs on |
//! |---|---|---|
//! | `ca.pem` | the cell's CA certificate (two during a rollover) | every host |
//! | `ca.key` | the CA's key | no cell host: keep it where certificates are made |
//! | `planner.pem`, `planner.key` | the planner host's certificate and key | the planner host |
//! | `arms.pem`, `arms.key` | the arms host's certificate and key | the arms host |
//!
//! A host certificate's common name is `<root>-<role>` (the subject the bridges' access
//! control names), its subject alternative names are the addresses the cell file's
//! endpoints reach that host at ([`sans`]), and it may both serve and connect (serverAuth
//! and clientAuth). Keys are ECDSA P-256, PKCS#8 PEM, written 0600.
//!
//! - [`issue`]: making the CA and the host certificates (`init`, `renew`, `rollover`).
//! - [`read`]: reading them back, `show`'s text and [`read::check_own`], the check a host
//!   makes of its own certificate before it starts.

pub mod issue;
pub mod read;
pub mod sans;

use std::path::{Path, PathBuf};

/// The two kinds of host of a split cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The host of the planner (it listens; the arms host connects).
    Planner,
    /// The host of the remote arms' executors.
    Arms,
}

impl Role {
    pub const ALL: [Role; 2] = [Role::Planner, Role::Arms];

    pub fn name(self) -> &'static str {
        match self {
            Role::Planner => "planner",
            Role::Arms => "arms",
        }
    }

    /// The role of `name` (`planner` or `arms`).
    pub fn parse(name: &str) -> Result<Role, CertError> {
        Role::ALL
            .into_iter()
            .find(|r| r.name() == name)
            .ok_or_else(|| CertError::Usage(format!("no role `{name}`: say planner or arms")))
    }

    /// The other host's role.
    pub fn peer(self) -> Role {
        match self {
            Role::Planner => Role::Arms,
            Role::Arms => Role::Planner,
        }
    }

    /// The certificate's common name on a cell of service root `root`.
    pub fn common_name(self, root: &str) -> String {
        format!("{root}-{}", self.name())
    }

    pub fn cert_path(self, dir: &Path) -> PathBuf {
        dir.join(format!("{}.pem", self.name()))
    }

    pub fn key_path(self, dir: &Path) -> PathBuf {
        dir.join(format!("{}.key", self.name()))
    }
}

/// The CA's certificate file in a certificate folder.
pub fn ca_cert_path(dir: &Path) -> PathBuf {
    dir.join("ca.pem")
}

/// The CA's key file in a certificate folder (not meant to stay on a cell host).
pub fn ca_key_path(dir: &Path) -> PathBuf {
    dir.join("ca.key")
}

/// A host certificate's life unless `--days` says otherwise: short, since nothing can
/// revoke one (no CRL or OCSP between two hosts).
pub const HOST_DAYS: u32 = 90;
/// The CA's life.
pub const CA_DAYS: u32 = 1825;
/// Fewer days left than this: every start warns.
pub const WARN_DAYS: i64 = 30;

/// What went wrong with the cell's certificates, saying what to do.
#[derive(Debug, thiserror::Error)]
pub enum CertError {
    #[error("{0}")]
    Usage(String),
    #[error("{path}: {why}")]
    File { path: PathBuf, why: String },
    #[error("cannot make a certificate: {0}")]
    Make(String),
    #[error("{0}")]
    Invalid(String),
}

impl CertError {
    pub(crate) fn file(path: &Path, why: impl std::fmt::Display) -> Self {
        CertError::File {
            path: path.to_path_buf(),
            why: why.to_string(),
        }
    }
}

impl From<rcgen::Error> for CertError {
    fn from(e: rcgen::Error) -> Self {
        CertError::Make(e.to_string())
    }
}

/// The certificate folder a cell file names (`bridge.security.certs`), resolved against
/// the cell file's folder (the working directory for the embedded cell).
pub fn certs_dir(cell: &cell_config::Cell) -> PathBuf {
    let named = Path::new(&cell.config.bridge.security.certs);
    match &cell.source {
        cell_config::CellSource::File(file) if named.is_relative() => file
            .parent()
            .map_or_else(|| named.to_path_buf(), |p| p.join(named)),
        _ => named.to_path_buf(),
    }
}
