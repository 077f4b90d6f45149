//! Making the cell's certificates: its CA ([`init`]), a host role's certificate under it
//! ([`renew`]), and a new CA beside the old one ([`rollover`]).

use std::io::Write;
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

use cell_config::CellConfig;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose, SanType, SerialNumber,
};
use time::{Duration, OffsetDateTime};

use crate::{CertError, Role, ca_cert_path, ca_key_path, sans};

/// A certificate (PEM and DER) and its key (PEM).
pub struct Issued {
    pub cert_pem: String,
    pub cert_der: Vec<u8>,
    pub key_pem: String,
}

/// What a host certificate says: its common name, names and life.
pub struct HostSpec {
    pub common_name: String,
    pub sans: Vec<String>,
    pub not_before: OffsetDateTime,
    pub not_after: OffsetDateTime,
}

impl HostSpec {
    /// `role`'s certificate on `config`'s cell (root `root`), valid from now for `days`.
    pub fn for_role(
        config: &CellConfig,
        role: Role,
        root: &str,
        days: u32,
    ) -> Result<Self, CertError> {
        if !(1..=3650).contains(&days) {
            return Err(CertError::Usage(format!(
                "--days {days}: a host certificate lives 1 to 3650 days (the default {} keeps it short-lived, since nothing can revoke it)",
                crate::HOST_DAYS
            )));
        }
        let now = OffsetDateTime::now_utc();
        Ok(Self {
            common_name: role.common_name(root),
            sans: sans::for_role(config, role, root)?,
            // A minute's grace for a second host whose clock is a little behind.
            not_before: now - Duration::minutes(1),
            not_after: now + Duration::days(i64::from(days)),
        })
    }
}

fn serial() -> Result<SerialNumber, CertError> {
    let mut bytes = [0u8; 16];
    ring::rand::SecureRandom::fill(&ring::rand::SystemRandom::new(), &mut bytes)
        .map_err(|_| CertError::Make("no randomness for a serial number".into()))?;
    bytes[0] &= 0x7f; // a positive INTEGER
    Ok(SerialNumber::from_slice(&bytes))
}

/// A new CA for a cell of root `root`, valid for `days`.
pub fn make_ca(root: &str, days: u32) -> Result<Issued, CertError> {
    let key = KeyPair::generate()?;
    let mut params = CertificateParams::default();
    let now = OffsetDateTime::now_utc();
    params.not_before = now - Duration::minutes(1);
    params.not_after = now + Duration::days(i64::from(days));
    params.serial_number = Some(serial()?);
    params.distinguished_name = rcgen::DistinguishedName::new();
    params.distinguished_name.push(
        DnType::CommonName,
        format!("{root} cell CA {}", now.unix_timestamp()),
    );
    params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    let cert = params.self_signed(&key)?;
    Ok(Issued {
        cert_pem: cert.pem(),
        cert_der: cert.der().to_vec(),
        key_pem: key.serialize_pem(),
    })
}

/// A host certificate as `spec` says, signed by the CA of `ca_cert_der` and `ca_key_pem`.
pub fn make_host(
    spec: &HostSpec,
    ca_cert_der: &[u8],
    ca_key_pem: &str,
) -> Result<Issued, CertError> {
    if spec.sans.is_empty() {
        return Err(CertError::Invalid(format!(
            "a certificate for `{}` needs at least one subject alternative name: the other host checks it against the address it dials",
            spec.common_name
        )));
    }
    let ca_key = KeyPair::from_pem(ca_key_pem)?;
    let issuer = Issuer::from_ca_cert_der(&ca_cert_der.to_vec().into(), ca_key)?;
    let key = KeyPair::generate()?;
    let mut params = CertificateParams::default();
    params.not_before = spec.not_before;
    params.not_after = spec.not_after;
    params.serial_number = Some(serial()?);
    params.distinguished_name = rcgen::DistinguishedName::new();
    params
        .distinguished_name
        .push(DnType::CommonName, spec.common_name.clone());
    params.subject_alt_names = spec
        .sans
        .iter()
        .map(|name| {
            Ok(match name.parse::<std::net::IpAddr>() {
                Ok(ip) => SanType::IpAddress(ip),
                Err(_) => SanType::DnsName(name.clone().try_into()?),
            })
        })
        .collect::<Result<_, rcgen::Error>>()?;
    params.is_ca = IsCa::ExplicitNoCa;
    params.key_usages = vec![
        KeyUsagePurpose::DigitalSignature,
        KeyUsagePurpose::KeyEncipherment,
    ];
    // One certificate both listens and connects: it needs both.
    params.extended_key_usages = vec![
        ExtendedKeyUsagePurpose::ServerAuth,
        ExtendedKeyUsagePurpose::ClientAuth,
    ];
    params.use_authority_key_identifier_extension = true;
    let cert = params.signed_by(&key, &issuer)?;
    Ok(Issued {
        cert_pem: cert.pem(),
        cert_der: cert.der().to_vec(),
        key_pem: key.serialize_pem(),
    })
}

/// Writes `text` to `path` with `mode`, replacing what was there only through a rename
/// (a reader never sees half a file).
pub fn write_file(path: &Path, text: &str, mode: u32) -> Result<(), CertError> {
    let tmp = path.with_extension("tmp");
    let _ = std::fs::remove_file(&tmp);
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .open(&tmp)
        .map_err(|e| CertError::file(&tmp, e))?;
    file.write_all(text.as_bytes())
        .and_then(|()| file.sync_all())
        .map_err(|e| CertError::file(&tmp, e))?;
    // The mode a umask may have narrowed, exactly.
    std::fs::set_permissions(&tmp, std::fs::Permissions::from_mode(mode))
        .map_err(|e| CertError::file(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| CertError::file(path, e))
}

fn write_pair(dir: &Path, role: Role, issued: &Issued) -> Result<Vec<PathBuf>, CertError> {
    let (cert, key) = (role.cert_path(dir), role.key_path(dir));
    write_file(&cert, &issued.cert_pem, 0o644)?;
    write_file(&key, &issued.key_pem, 0o600)?;
    Ok(vec![cert, key])
}

fn read_text(path: &Path) -> Result<String, CertError> {
    std::fs::read_to_string(path).map_err(|e| CertError::file(path, e))
}

/// `cell certs init`: a new CA and both hosts' certificates in `out` (made 0700), which
/// must not hold any of them yet. Returns the files written.
pub fn init(
    config: &CellConfig,
    root: &str,
    out: &Path,
    days: u32,
) -> Result<Vec<PathBuf>, CertError> {
    let mut files = vec![ca_cert_path(out), ca_key_path(out)];
    for role in Role::ALL {
        files.extend([role.cert_path(out), role.key_path(out)]);
    }
    if let Some(there) = files.iter().find(|f| f.exists()) {
        return Err(CertError::file(
            there,
            "already exists: `cell certs renew` makes a new host certificate under the same CA, `cell certs rollover` a new CA; or give --out an empty folder",
        ));
    }
    // Both hosts' names first: a cell file without them writes nothing.
    let specs: Vec<HostSpec> = Role::ALL
        .into_iter()
        .map(|role| HostSpec::for_role(config, role, root, days))
        .collect::<Result<_, _>>()?;
    std::fs::create_dir_all(out).map_err(|e| CertError::file(out, e))?;
    std::fs::set_permissions(out, std::fs::Permissions::from_mode(0o700))
        .map_err(|e| CertError::file(out, e))?;
    let ca = make_ca(root, crate::CA_DAYS)?;
    write_file(&ca_cert_path(out), &ca.cert_pem, 0o644)?;
    write_file(&ca_key_path(out), &ca.key_pem, 0o600)?;
    for (role, spec) in Role::ALL.into_iter().zip(&specs) {
        write_pair(out, role, &make_host(spec, &ca.cert_der, &ca.key_pem)?)?;
    }
    Ok(files)
}

/// The CA certificate (DER) in the bundle `ca_pem` whose public key is `key_pem`'s.
fn ca_of_key(ca_pem: &str, key_pem: &str) -> Result<Vec<u8>, CertError> {
    let key = KeyPair::from_pem(key_pem)?;
    let found = crate::read::pem_blocks(ca_pem.as_bytes())
        .into_iter()
        .find(|der| crate::read::public_key_of(der).is_some_and(|k| k == key.public_key_raw()));
    found.ok_or_else(|| {
        CertError::Invalid(
            "the CA key matches no certificate in ca.pem: give the CA key of this cell".into(),
        )
    })
}

/// `cell certs renew`: a new key and certificate for `role` in `dir`, signed by the CA
/// key at `ca_key` (default `dir/ca.key`).
pub fn renew(
    config: &CellConfig,
    root: &str,
    dir: &Path,
    role: Role,
    days: u32,
    ca_key: Option<&Path>,
) -> Result<Vec<PathBuf>, CertError> {
    let key_path = ca_key.map_or_else(|| ca_key_path(dir), Path::to_path_buf);
    let key_pem = read_text(&key_path).map_err(|e| {
        CertError::Usage(format!(
            "{e}; renewing needs the CA key (`--ca-key PATH` where it is kept)"
        ))
    })?;
    let ca_der = ca_of_key(&read_text(&ca_cert_path(dir))?, &key_pem)?;
    let spec = HostSpec::for_role(config, role, root, days)?;
    write_pair(dir, role, &make_host(&spec, &ca_der, &key_pem)?)
}

/// `cell certs rollover`: a new CA in `dir` beside the old one. `ca.pem` then holds both
/// (the new first), so hosts trust either while they change over; the old key becomes
/// `ca.old.key`; both hosts get certificates of the new CA. Copy every host its files; once
/// all run on the new ones, drop the old CA from `ca.pem` (`cell certs show` names it).
pub fn rollover(
    config: &CellConfig,
    root: &str,
    dir: &Path,
    days: u32,
) -> Result<Vec<PathBuf>, CertError> {
    let old_pem = read_text(&ca_cert_path(dir))?;
    let old_key = ca_key_path(dir);
    if !old_key.exists() {
        return Err(CertError::file(
            &old_key,
            "missing: a rollover is made where the CA key is kept",
        ));
    }
    let specs: Vec<HostSpec> = Role::ALL
        .into_iter()
        .map(|role| HostSpec::for_role(config, role, root, days))
        .collect::<Result<_, _>>()?;
    let ca = make_ca(root, crate::CA_DAYS)?;
    let old_key_to = dir.join("ca.old.key");
    std::fs::rename(&old_key, &old_key_to).map_err(|e| CertError::file(&old_key, e))?;
    write_file(&ca_key_path(dir), &ca.key_pem, 0o600)?;
    let bundle = format!("{}{}", ca.cert_pem, old_pem);
    write_file(&ca_cert_path(dir), &bundle, 0o644)?;
    let mut files = vec![ca_cert_path(dir), ca_key_path(dir), old_key_to];
    for (role, spec) in Role::ALL.into_iter().zip(&specs) {
        files.extend(write_pair(
            dir,
            role,
            &make_host(spec, &ca.cert_der, &ca.key_pem)?,
        )?);
    }
    Ok(files)
}
