//! Who may use the link: the Zenoh settings of a bridge with mutual TLS, written from the
//! cell file and never by hand.
//!
//! Each host proves itself with its role's certificate of the cell's CA and checks the
//! other's (`enable_mtls`, the listener's name checked by the connector, the link closed
//! when a certificate expires). Only TLS is accepted or opened, gossip and multicast
//! scouting are off (nothing is introduced around a filtering host), and the access
//! control is default deny: the other host's certificate name (`<root>-planner` or
//! `<root>-arms`) may put exactly the keys its role sends and receive exactly the keys this
//! one sends, for each arm; any other name, even one of the cell's CA, gets nothing either
//! way. With default deny Zenoh enforces both directions, so each flow is a pair: to send
//! a key, `put` egress and the peer's `declare_subscriber` ingress; to receive one, `put`
//! ingress and this side's `declare_subscriber` egress.

use std::path::{Path, PathBuf};

use cell_certs::Role;
use serde_json::{Value, json};

use crate::transport::Keys;

/// How a bridge's link is secured.
#[derive(Debug, Clone)]
pub enum Security {
    /// Plain TCP, no identity, no access control (`mode = "none"`).
    None,
    /// Mutual TLS with the certificates in `certs`, as `role`.
    Mtls { certs: PathBuf, role: Role },
}

impl Security {
    /// The certificate name the other host must present (mutual TLS only).
    pub fn peer_name(&self, root: &str) -> Option<String> {
        match self {
            Security::None => None,
            Security::Mtls { role, .. } => Some(role.peer().common_name(root)),
        }
    }
}

/// What a role puts on an arm's link, and what it hears.
fn sent_by(role: Role, keys: &Keys) -> Vec<String> {
    match role {
        Role::Planner => vec![
            keys.segment.clone(),
            keys.command.clone(),
            keys.beat_planner.clone(),
        ],
        Role::Arms => vec![
            keys.segment_ack.clone(),
            keys.command_ack.clone(),
            keys.state.clone(),
            keys.beat_arms.clone(),
        ],
    }
}

fn rule(id: &str, message: &str, flow: &str, keys: &[String]) -> Value {
    json!({
        "id": id,
        "messages": [message],
        "flows": [flow],
        "permission": "allow",
        "key_exprs": keys,
    })
}

/// The access control of `role`'s bridge on root `root` for `arms`: default deny, and per
/// arm exactly the keys each side sends, for the other host's certificate name only.
pub fn access_control(role: Role, root: &str, arms: &[String]) -> Value {
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for arm in arms {
        let keys = Keys::new(root, arm);
        ours.extend(sent_by(role, &keys));
        theirs.extend(sent_by(role.peer(), &keys));
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": [
            rule("we-put", "put", "egress", &ours),
            rule("they-listen", "declare_subscriber", "ingress", &ours),
            rule("they-put", "put", "ingress", &theirs),
            rule("we-listen", "declare_subscriber", "egress", &theirs),
        ],
        "subjects": [{
            "id": "other-host",
            "cert_common_names": [role.peer().common_name(root)],
            "link_protocols": ["tls"],
        }],
        "policies": [{
            "rules": ["we-put", "they-listen", "they-put", "we-listen"],
            "subjects": ["other-host"],
        }],
    })
}

fn path_text(path: &Path) -> String {
    path.display().to_string()
}

/// The Zenoh settings (key, JSON value) a bridge of `role` adds for mutual TLS.
pub fn mtls_settings(
    certs: &Path,
    role: Role,
    root: &str,
    arms: &[String],
) -> Vec<(String, Value)> {
    let cert = path_text(&role.cert_path(certs));
    let key = path_text(&role.key_path(certs));
    let ca = path_text(&cell_certs::ca_cert_path(certs));
    let tls = |k: &str| format!("transport/link/tls/{k}");
    vec![
        ("transport/link/protocols".into(), json!(["tls"])),
        (tls("root_ca_certificate"), json!(ca)),
        (tls("listen_certificate"), json!(cert)),
        (tls("listen_private_key"), json!(key)),
        (tls("connect_certificate"), json!(cert)),
        (tls("connect_private_key"), json!(key)),
        (tls("enable_mtls"), json!(true)),
        (tls("verify_name_on_connect"), json!(true)),
        (tls("close_link_on_expiration"), json!(true)),
        ("scouting/gossip/enabled".into(), json!(false)),
        ("access_control".into(), access_control(role, root, arms)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules(acl: &Value) -> Vec<(String, Vec<String>)> {
        acl["rules"]
            .as_array()
            .expect("rules")
            .iter()
            .map(|r| {
                let keys = r["key_exprs"]
                    .as_array()
                    .expect("keys")
                    .iter()
                    .map(|k| k.as_str().expect("key").to_string())
                    .collect();
                (r["id"].as_str().expect("id").to_string(), keys)
            })
            .collect()
    }

    #[test]
    fn each_side_may_put_only_its_own_keys_and_hear_only_the_others() {
        let arms = vec!["arm1".to_string(), "arm2".to_string()];
        let planner = access_control(Role::Planner, "cell", &arms);
        assert_eq!(planner["default_permission"], "deny");
        assert_eq!(
            planner["subjects"][0]["cert_common_names"],
            json!(["cell-arms"])
        );
        let by_id: std::collections::HashMap<_, _> = rules(&planner).into_iter().collect();
        assert_eq!(by_id["we-put"], by_id["they-listen"]);
        assert_eq!(by_id["they-put"], by_id["we-listen"]);
        assert!(by_id["we-put"].contains(&"cell/arm2/bridge/segment".to_string()));
        assert!(by_id["we-put"].contains(&"cell/arm1/bridge/command".to_string()));
        // The arms host's certificate may not put what only the planner sends.
        for key in &by_id["they-put"] {
            assert!(
                !key.ends_with("/segment") && !key.ends_with("/command"),
                "{key}"
            );
        }
        assert_eq!(by_id["they-put"].len(), 8);
        assert_eq!(by_id["we-put"].len(), 6);
        // And the arms host's rules are the mirror image.
        let arms_side = access_control(Role::Arms, "cell", &arms);
        let mirror: std::collections::HashMap<_, _> = rules(&arms_side).into_iter().collect();
        assert_eq!(mirror["we-put"], by_id["they-put"]);
        assert_eq!(mirror["they-put"], by_id["we-put"]);
        assert_eq!(
            arms_side["subjects"][0]["cert_common_names"],
            json!(["cell-planner"])
        );
    }

    #[test]
    fn the_settings_take_zenoh_as_they_are() {
        let settings = mtls_settings(Path::new("/c"), Role::Arms, "cell", &["arm1".into()]);
        let mut config = zenoh::Config::default();
        for (key, value) in &settings {
            config
                .insert_json5(key, &value.to_string())
                .unwrap_or_else(|e| panic!("{key}: {e}"));
        }
        let text = format!("{config:?}");
        assert!(
            text.contains("/c/arms.pem") && text.contains("/c/ca.pem"),
            "{text}"
        );
    }
}
