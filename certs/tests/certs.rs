//! `cell certs` made and read back: what it issues (names, usages, validity, file modes),
//! what `show` prints, the refusals, and the check a host makes of its own certificate.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use cell_certs::issue::{self, HostSpec};
use cell_certs::read::{self, check_own, describe, issuer_index, now_unix, pem_blocks};
use cell_certs::{Role, ca_cert_path, ca_key_path};
use cell_config::{CellConfig, parse_str};
use time::{Duration, OffsetDateTime};

const SPLIT: &str = "[bridge]\nremote_arms = [\"arm1\"]\nplanner_host.listen = [\"tls/10.77.0.1:7447\"]\narm_host.connect = [\"tls/10.77.0.1:7447\", \"tls/planner.cell.lan:7447\"]\n";

fn split() -> CellConfig {
    parse_str(SPLIT, "split.toml").expect("the split cell parses")
}

/// A test's own directory under the system's temporary one, empty at first and removed
/// when the test ends (passed or not).
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("cell-certs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    Scratch(dir)
}

fn leaf(path: &Path) -> Vec<u8> {
    pem_blocks(&std::fs::read(path).expect("read")).remove(0)
}

fn mode(path: &Path) -> u32 {
    std::fs::metadata(path).expect("stat").permissions().mode() & 0o777
}

#[test]
fn init_issues_a_ca_and_both_hosts_with_their_names_usages_and_modes() {
    let dir = scratch("init");
    let files = issue::init(&split(), "cell", &dir, 90).expect("init");
    assert_eq!(files.len(), 6);
    assert_eq!(mode(&dir), 0o700);
    for key in [
        ca_key_path(&dir),
        Role::Planner.key_path(&dir),
        Role::Arms.key_path(&dir),
    ] {
        assert_eq!(mode(&key), 0o600, "{}", key.display());
    }
    let cas = pem_blocks(&std::fs::read(ca_cert_path(&dir)).unwrap());
    assert_eq!(cas.len(), 1);
    let ca = describe(&cas[0]).unwrap();
    assert!(ca.is_ca && !ca.server_auth);
    let now = now_unix();

    let planner = describe(&leaf(&Role::Planner.cert_path(&dir))).unwrap();
    assert_eq!(planner.subject_cn, "cell-planner");
    assert_eq!(planner.issuer_cn, ca.subject_cn);
    // Where the planner host listens and where the arms host dials it, nothing else.
    assert_eq!(planner.sans, ["10.77.0.1", "planner.cell.lan"]);
    assert!(planner.server_auth && planner.client_auth && !planner.is_ca);
    assert_eq!(planner.days_left(now), 90);
    assert!(planner.not_before <= now && now - planner.not_before < 120);

    // The arms host only connects: its certificate is named after it.
    let arms = describe(&leaf(&Role::Arms.cert_path(&dir))).unwrap();
    assert_eq!(arms.subject_cn, "cell-arms");
    assert_eq!(arms.sans, ["cell-arms"]);
    assert!(arms.server_auth && arms.client_auth);
    for role in Role::ALL {
        assert_eq!(issuer_index(&leaf(&role.cert_path(&dir)), &cas), Some(0));
        let own = check_own(&dir, role, "cell", now).expect("its own certificate checks");
        // The CA key is still in the folder it was made in: said at every start.
        assert!(
            own.warnings.iter().any(|w| w.contains("ca.key")),
            "{:?}",
            own.warnings
        );
    }
    assert_ne!(planner.fingerprint, arms.fingerprint);

    // A second init into the same folder changes nothing.
    let before = std::fs::read(Role::Planner.cert_path(&dir)).unwrap();
    let e = issue::init(&split(), "cell", &dir, 90)
        .unwrap_err()
        .to_string();
    assert!(e.contains("already exists") && e.contains("renew"), "{e}");
    assert_eq!(
        std::fs::read(Role::Planner.cert_path(&dir)).unwrap(),
        before
    );
}

#[test]
fn show_prints_subjects_names_issuer_validity_days_left_and_fingerprints() {
    let dir = scratch("show");
    issue::init(&split(), "lab", &dir, 40).expect("init");
    let text = read::show(&dir, now_unix()).expect("show");
    let planner = describe(&leaf(&Role::Planner.cert_path(&dir))).unwrap();
    for fragment in [
        "ca.pem [1/1]: CN=lab cell CA",
        "(CA)",
        "planner.pem: CN=lab-planner",
        "arms.pem: CN=lab-arms",
        "SANs:        10.77.0.1, planner.cell.lan",
        "usages:      serverAuth, clientAuth",
        "(signed by ca.pem [1/1])",
        "(40 days left)",
        &format!("fingerprint: SHA256 {}", planner.fingerprint),
        "ca.key is in this folder",
    ] {
        assert!(text.contains(fragment), "no `{fragment}` in:\n{text}");
    }
}

#[test]
fn a_host_without_an_address_gets_no_certificate() {
    // No endpoint names the planner host: nothing its certificate could be checked against.
    let config = parse_str(
        "[bridge]\nplanner_host.listen = []\narm_host.connect = []\n",
        "odd.toml",
    )
    .expect("parses");
    let dir = scratch("no-sans");
    let e = issue::init(&config, "cell", &dir, 90)
        .unwrap_err()
        .to_string();
    assert!(e.contains("names no address of the planner host"), "{e}");
    assert!(!dir.exists(), "nothing written");

    let ca = issue::make_ca("cell", 10).unwrap();
    let spec = HostSpec {
        common_name: "cell-planner".into(),
        sans: Vec::new(),
        not_before: OffsetDateTime::now_utc(),
        not_after: OffsetDateTime::now_utc() + Duration::days(1),
    };
    let e = issue::make_host(&spec, &ca.cert_der, &ca.key_pem)
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("subject alternative name"), "{e}");
}

/// Writes a planner certificate of `spec`'s life and name, signed by `ca`, into `dir`.
fn replace_planner(dir: &Path, spec: &HostSpec, ca: &issue::Issued) {
    let issued = issue::make_host(spec, &ca.cert_der, &ca.key_pem).unwrap();
    issue::write_file(&Role::Planner.cert_path(dir), &issued.cert_pem, 0o644).unwrap();
    issue::write_file(&Role::Planner.key_path(dir), &issued.key_pem, 0o600).unwrap();
}

#[test]
fn a_host_refuses_its_certificate_when_expired_early_misnamed_foreign_or_its_key_open() {
    let dir = scratch("own");
    issue::init(&split(), "cell", &dir, 90).expect("init");
    let ca = issue::Issued {
        cert_der: pem_blocks(&std::fs::read(ca_cert_path(&dir)).unwrap()).remove(0),
        cert_pem: String::new(),
        key_pem: std::fs::read_to_string(ca_key_path(&dir)).unwrap(),
    };
    let now = OffsetDateTime::now_utc();
    let spec = |cn: &str, from: Duration, to: Duration| HostSpec {
        common_name: cn.into(),
        sans: vec!["10.77.0.1".into()],
        not_before: now + from,
        not_after: now + to,
    };
    let refusal = || {
        check_own(&dir, Role::Planner, "cell", now_unix())
            .unwrap_err()
            .to_string()
    };

    replace_planner(
        &dir,
        &spec("cell-planner", -Duration::days(9), -Duration::days(2)),
        &ca,
    );
    let e = refusal();
    assert!(e.contains("expired on") && e.contains("clock says"), "{e}");

    replace_planner(
        &dir,
        &spec("cell-planner", Duration::days(2), Duration::days(9)),
        &ca,
    );
    let e = refusal();
    assert!(e.contains("not valid before") && e.contains("clock"), "{e}");

    replace_planner(
        &dir,
        &spec("cell-intruder", -Duration::days(1), Duration::days(9)),
        &ca,
    );
    let e = refusal();
    assert!(
        e.contains("is for `cell-intruder`") && e.contains("cell-planner"),
        "{e}"
    );

    let other = issue::make_ca("cell", 10).unwrap();
    replace_planner(
        &dir,
        &spec("cell-planner", -Duration::days(1), Duration::days(9)),
        &other,
    );
    let e = refusal();
    assert!(e.contains("not signed by any CA"), "{e}");

    // Nine days left: it starts, and says so.
    replace_planner(
        &dir,
        &spec("cell-planner", -Duration::days(1), Duration::days(9)),
        &ca,
    );
    let own = check_own(&dir, Role::Planner, "cell", now_unix()).expect("valid");
    assert!(
        own.warnings.iter().any(|w| w.contains("expires in 9 days")),
        "{:?}",
        own.warnings
    );

    std::fs::set_permissions(
        Role::Planner.key_path(&dir),
        std::fs::Permissions::from_mode(0o644),
    )
    .unwrap();
    let e = refusal();
    assert!(
        e.contains("readable by others") && e.contains("chmod 600"),
        "{e}"
    );
}

#[test]
fn renew_and_rollover_keep_every_host_trusted_while_they_change_over() {
    let dir = scratch("renew");
    issue::init(&split(), "cell", &dir, 90).expect("init");
    let first = describe(&leaf(&Role::Arms.cert_path(&dir))).unwrap();
    issue::renew(&split(), "cell", &dir, Role::Arms, 30, None).expect("renew");
    let renewed = describe(&leaf(&Role::Arms.cert_path(&dir))).unwrap();
    assert_ne!(renewed.fingerprint, first.fingerprint);
    assert_eq!(renewed.issuer_cn, first.issuer_cn);
    assert_eq!(renewed.days_left(now_unix()), 30);
    assert_eq!(mode(&Role::Arms.key_path(&dir)), 0o600);

    // Renewing without the CA key says where it is needed.
    let e = issue::renew(
        &split(),
        "cell",
        &dir,
        Role::Arms,
        30,
        Some(&dir.join("nope.key")),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--ca-key"), "{e}");

    let old_planner = leaf(&Role::Planner.cert_path(&dir));
    issue::rollover(&split(), "cell", &dir, 90).expect("rollover");
    let cas = pem_blocks(&std::fs::read(ca_cert_path(&dir)).unwrap());
    assert_eq!(cas.len(), 2, "the new CA and the old");
    // A host still on its old certificate and one on its new are both trusted.
    assert_eq!(issuer_index(&old_planner, &cas), Some(1));
    assert_eq!(
        issuer_index(&leaf(&Role::Planner.cert_path(&dir)), &cas),
        Some(0)
    );
    assert_eq!(
        issuer_index(&leaf(&Role::Arms.cert_path(&dir)), &cas),
        Some(0)
    );
    assert!(dir.join("ca.old.key").exists());
    let text = read::show(&dir, now_unix()).unwrap();
    assert!(
        text.contains("ca.pem [2/2]") && text.contains("signed by ca.pem [1/2]"),
        "{text}"
    );
    // And renewing after the rollover signs with the new CA.
    issue::renew(&split(), "cell", &dir, Role::Planner, 90, None).expect("renew");
    assert_eq!(
        issuer_index(&leaf(&Role::Planner.cert_path(&dir)), &cas),
        Some(0)
    );
}
