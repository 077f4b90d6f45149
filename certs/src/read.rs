//! Reading the cell's certificates back: what each says ([`describe`], `cell certs show`)
//! and the check a host makes of its own before it starts ([`check_own`]).

use std::os::unix::fs::PermissionsExt;
use std::path::Path;

use x509_parser::extensions::GeneralName;
use x509_parser::prelude::{FromDer, X509Certificate};

use crate::{CertError, Role, WARN_DAYS, ca_cert_path, ca_key_path};

/// The DER of every CERTIFICATE block in a PEM file's bytes.
pub fn pem_blocks(bytes: &[u8]) -> Vec<Vec<u8>> {
    x509_parser::pem::Pem::iter_from_buffer(bytes)
        .filter_map(Result::ok)
        .filter(|p| p.label == "CERTIFICATE")
        .map(|p| p.contents)
        .collect()
}

/// The subject public key's bits of a certificate.
pub fn public_key_of(der: &[u8]) -> Option<Vec<u8>> {
    let (_, cert) = X509Certificate::from_der(der).ok()?;
    Some(cert.public_key().subject_public_key.data.to_vec())
}

/// What one certificate says.
#[derive(Debug, Clone, PartialEq)]
pub struct Described {
    pub subject_cn: String,
    pub issuer_cn: String,
    pub sans: Vec<String>,
    /// Unix seconds.
    pub not_before: i64,
    pub not_after: i64,
    pub is_ca: bool,
    pub server_auth: bool,
    pub client_auth: bool,
    /// SHA-256 of the DER, as colon-separated hex.
    pub fingerprint: String,
}

impl Described {
    /// Days left at `now`, to the nearest (negative once expired).
    pub fn days_left(&self, now: i64) -> i64 {
        ((self.not_after - now) as f64 / 86_400.0).round() as i64
    }
}

fn first_cn(name: &x509_parser::x509::X509Name<'_>) -> String {
    name.iter_common_name()
        .next()
        .and_then(|cn| cn.as_str().ok())
        .unwrap_or("")
        .to_string()
}

fn parse(der: &[u8]) -> Result<X509Certificate<'_>, CertError> {
    X509Certificate::from_der(der)
        .map(|(_, c)| c)
        .map_err(|e| CertError::Invalid(format!("not an X.509 certificate: {e}")))
}

/// What the certificate `der` says.
pub fn describe(der: &[u8]) -> Result<Described, CertError> {
    let cert = parse(der)?;
    let mut sans = Vec::new();
    if let Ok(Some(ext)) = cert.subject_alternative_name() {
        for name in &ext.value.general_names {
            match name {
                GeneralName::DNSName(dns) => sans.push(dns.to_string()),
                GeneralName::IPAddress(bytes) => sans.push(ip_text(bytes)),
                other => sans.push(format!("{other:?}")),
            }
        }
    }
    let (server_auth, client_auth) = match cert.extended_key_usage() {
        Ok(Some(eku)) => (eku.value.server_auth, eku.value.client_auth),
        _ => (false, false),
    };
    let digest = ring::digest::digest(&ring::digest::SHA256, der);
    let fingerprint: Vec<String> = digest.as_ref().iter().map(|b| format!("{b:02X}")).collect();
    Ok(Described {
        subject_cn: first_cn(cert.subject()),
        issuer_cn: first_cn(cert.issuer()),
        sans,
        not_before: cert.validity().not_before.timestamp(),
        not_after: cert.validity().not_after.timestamp(),
        is_ca: cert.is_ca(),
        server_auth,
        client_auth,
        fingerprint: fingerprint.join(":"),
    })
}

fn ip_text(bytes: &[u8]) -> String {
    match bytes.len() {
        4 => std::net::Ipv4Addr::from(<[u8; 4]>::try_from(bytes).expect("four")).to_string(),
        16 => std::net::Ipv6Addr::from(<[u8; 16]>::try_from(bytes).expect("sixteen")).to_string(),
        _ => format!("{bytes:02x?}"),
    }
}

/// The index of the CA in `cas` (DER each) whose key signed `leaf`.
pub fn issuer_index(leaf: &[u8], cas: &[Vec<u8>]) -> Option<usize> {
    let leaf = parse(leaf).ok()?;
    cas.iter().position(|ca| {
        parse(ca).is_ok_and(|ca| ca.is_ca() && leaf.verify_signature(Some(ca.public_key())).is_ok())
    })
}

/// A date as `2026-12-22 06:14:40 UTC`.
pub fn date_text(unix: i64) -> String {
    time::OffsetDateTime::from_unix_timestamp(unix).map_or_else(
        |_| format!("{unix} s after 1970"),
        |t| {
            format!(
                "{:04}-{:02}-{:02} {:02}:{:02}:{:02} UTC",
                t.year(),
                u8::from(t.month()),
                t.day(),
                t.hour(),
                t.minute(),
                t.second()
            )
        },
    )
}

/// Seconds since 1970 by this host's clock.
pub fn now_unix() -> i64 {
    time::OffsetDateTime::now_utc().unix_timestamp()
}

fn read_bytes(path: &Path) -> Result<Vec<u8>, CertError> {
    std::fs::read(path).map_err(|e| CertError::file(path, e))
}

fn describe_lines(what: &str, d: &Described, issuer: Option<&str>, now: i64) -> Vec<String> {
    let mut usages = Vec::new();
    if d.server_auth {
        usages.push("serverAuth");
    }
    if d.client_auth {
        usages.push("clientAuth");
    }
    vec![
        format!(
            "{what}: CN={}{}",
            d.subject_cn,
            if d.is_ca { " (CA)" } else { "" }
        ),
        format!(
            "  issuer:      CN={}{}",
            d.issuer_cn,
            issuer.map_or_else(String::new, |i| format!(" ({i})"))
        ),
        format!(
            "  SANs:        {}",
            if d.sans.is_empty() {
                "none".to_string()
            } else {
                d.sans.join(", ")
            }
        ),
        format!(
            "  usages:      {}",
            if usages.is_empty() {
                "-".to_string()
            } else {
                usages.join(", ")
            }
        ),
        format!(
            "  valid:       {} .. {} ({} days left)",
            date_text(d.not_before),
            date_text(d.not_after),
            d.days_left(now)
        ),
        format!("  fingerprint: SHA256 {}", d.fingerprint),
    ]
}

/// `cell certs show`: every CA in `dir/ca.pem` and each host certificate present, with
/// subject, issuer (and which CA of the bundle signed it), SANs, usages, validity, days
/// left and fingerprint.
pub fn show(dir: &Path, now: i64) -> Result<String, CertError> {
    let cas = pem_blocks(&read_bytes(&ca_cert_path(dir))?);
    if cas.is_empty() {
        return Err(CertError::file(
            &ca_cert_path(dir),
            "holds no certificate: `cell certs init` writes one",
        ));
    }
    let mut lines = Vec::new();
    for (i, ca) in cas.iter().enumerate() {
        let what = format!("ca.pem [{}/{}]", i + 1, cas.len());
        lines.extend(describe_lines(&what, &describe(ca)?, None, now));
    }
    for role in Role::ALL {
        let path = role.cert_path(dir);
        if !path.exists() {
            lines.push(format!("{}: not in this folder", role.name()));
            continue;
        }
        let blocks = pem_blocks(&read_bytes(&path)?);
        let Some(leaf) = blocks.first() else {
            return Err(CertError::file(&path, "holds no certificate"));
        };
        let signed = issuer_index(leaf, &cas).map_or_else(
            || "not signed by any CA in ca.pem".to_string(),
            |i| format!("signed by ca.pem [{}/{}]", i + 1, cas.len()),
        );
        lines.extend(describe_lines(
            &format!("{}.pem", role.name()),
            &describe(leaf)?,
            Some(&signed),
            now,
        ));
    }
    if ca_key_path(dir).exists() {
        lines.push(
            "ca.key is in this folder: keep it off the cell's hosts (copy each host only ca.pem and its own .pem and .key)".into(),
        );
    }
    Ok(lines.join("\n"))
}

/// Whether the host clock `now` is within `described`'s validity; the refusal names the
/// clock, since a wrong one is as likely as an old certificate.
fn check_validity(
    described: &Described,
    cert_path: &Path,
    role: Role,
    now: i64,
) -> Result<(), CertError> {
    let clock = format!(
        "this host's clock says {}; if that is wrong, set the clock (timedatectl / chrony), else `cell certs renew --role {}`",
        date_text(now),
        role.name()
    );
    if now < described.not_before {
        return Err(CertError::file(
            cert_path,
            format!(
                "is not valid before {}: {clock}",
                date_text(described.not_before)
            ),
        ));
    }
    if now > described.not_after {
        return Err(CertError::file(
            cert_path,
            format!("expired on {}: {clock}", date_text(described.not_after)),
        ));
    }
    Ok(())
}

/// This host's certificate, checked: it starts with it.
#[derive(Debug, Clone)]
pub struct OwnCertificate {
    pub described: Described,
    /// Said at every start: few days left, the CA key on this host.
    pub warnings: Vec<String>,
}

/// Checks `role`'s certificate in `dir` at `now` (Unix seconds) before a host starts: the
/// CA bundle and the certificate read, the common name is `<root>-<role>`, a CA of the
/// bundle signed it, the host clock is within its validity, its key is there and readable
/// by its owner only.
pub fn check_own(
    dir: &Path,
    role: Role,
    root: &str,
    now: i64,
) -> Result<OwnCertificate, CertError> {
    let fix = format!(
        "run `cell certs init --config FILE --out {}` where the CA key is kept and copy this host ca.pem, {name}.pem and {name}.key",
        dir.display(),
        name = role.name()
    );
    let ca_path = ca_cert_path(dir);
    let cas =
        pem_blocks(&read_bytes(&ca_path).map_err(|e| CertError::Usage(format!("{e}: {fix}")))?);
    if cas.is_empty() {
        return Err(CertError::file(
            &ca_path,
            format!("holds no certificate: {fix}"),
        ));
    }
    let cert_path = role.cert_path(dir);
    let blocks =
        pem_blocks(&read_bytes(&cert_path).map_err(|e| CertError::Usage(format!("{e}: {fix}")))?);
    let Some(leaf) = blocks.first() else {
        return Err(CertError::file(
            &cert_path,
            format!("holds no certificate: {fix}"),
        ));
    };
    let described = describe(leaf)?;
    let want = role.common_name(root);
    if described.subject_cn != want {
        return Err(CertError::file(
            &cert_path,
            format!(
                "is for `{}`, this host is `{want}` (the {} host of root `{root}`): copy this host its own certificate",
                described.subject_cn,
                role.name()
            ),
        ));
    }
    if issuer_index(leaf, &cas).is_none() {
        return Err(CertError::file(
            &cert_path,
            format!(
                "was not signed by any CA in {}: after a rollover copy this host the new ca.pem and its new certificate",
                ca_path.display()
            ),
        ));
    }
    check_validity(&described, &cert_path, role, now)?;
    let key_path = role.key_path(dir);
    let meta = std::fs::metadata(&key_path)
        .map_err(|e| CertError::Usage(format!("{}: {e}: {fix}", key_path.display())))?;
    let mode = meta.permissions().mode() & 0o777;
    if mode & 0o077 != 0 {
        return Err(CertError::file(
            &key_path,
            format!(
                "is readable by others (mode {mode:03o}): `chmod 600 {}`",
                key_path.display()
            ),
        ));
    }
    let mut warnings = Vec::new();
    let left = described.days_left(now);
    if left < WARN_DAYS {
        warnings.push(format!(
            "{} expires in {left} days ({}): `cell certs renew --role {}` and copy it here",
            cert_path.display(),
            date_text(described.not_after),
            role.name()
        ));
    }
    if ca_key_path(dir).exists() {
        warnings.push(format!(
            "{} is on this host: keep the CA key where certificates are made, not on a cell host",
            ca_key_path(dir).display()
        ));
    }
    Ok(OwnCertificate {
        described,
        warnings,
    })
}
