//! The addresses a host certificate names (its subject alternative names): every host the
//! cell file's endpoints reach that host at. The planner host is reached at its own
//! `listen` endpoints and at the arms host's `connect` ones; the arms host the other way
//! round. A connector checks the listener's certificate against the host it dialled, so a
//! listening role without one is refused; a role that only connects gets its common name.

use cell_config::CellConfig;

use crate::{CertError, Role};

/// The host part of an endpoint `tls/HOST:PORT` (or `tcp/…`), without IPv6 brackets.
pub fn endpoint_host(endpoint: &str) -> Option<&str> {
    let (_, address) = endpoint.split_once('/')?;
    let (host, _port) = address.rsplit_once(':')?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    (!host.is_empty()).then_some(host)
}

/// The names `role`'s certificate carries on `config`'s cell, root `root`.
pub fn for_role(config: &CellConfig, role: Role, root: &str) -> Result<Vec<String>, CertError> {
    let b = &config.bridge;
    let (own, other) = match role {
        Role::Planner => (&b.planner_host, &b.arm_host),
        Role::Arms => (&b.arm_host, &b.planner_host),
    };
    let mut names: Vec<String> = Vec::new();
    for endpoint in own.listen.iter().chain(&other.connect) {
        let Some(host) = endpoint_host(endpoint) else {
            return Err(CertError::Invalid(format!(
                "endpoint `{endpoint}` has no host to name in a certificate: write SCHEME/HOST:PORT"
            )));
        };
        if host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_unspecified())
        {
            return Err(CertError::Invalid(format!(
                "endpoint `{endpoint}` is every interface, not an address a certificate can name: listen on the address the other host connects to"
            )));
        }
        if !names.iter().any(|n| n == host) {
            names.push(host.to_string());
        }
    }
    if names.is_empty() {
        if own.listen.is_empty() && !own.connect.is_empty() {
            return Ok(vec![role.common_name(root)]);
        }
        let side = match role {
            Role::Planner => "planner_host",
            Role::Arms => "arm_host",
        };
        return Err(CertError::Invalid(format!(
            "the cell file names no address of the {} host (bridge.{side}.listen or the other host's connect), so its certificate would have no subject alternative name to be checked against: name the endpoints first",
            role.name()
        )));
    }
    Ok(names)
}
