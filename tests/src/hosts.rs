//! Two hosts on one machine: a network namespace each, joined by a veth pair, and every
//! process run in a private mount namespace with its own tmpfs on `/dev/shm` and
//! `/tmp/iceoryx2` (iceoryx2's shared memory and its node and service files). Processes of
//! one "host" cannot see the other's shared memory; they meet only over the veth link.
//!
//! Only `/tmp/iceoryx2` of `/tmp` is replaced, so the test binaries and scratch folders,
//! which may live under `/tmp`, stay reachable. Needs root, iproute2 (`ip netns`) and
//! util-linux (`unshare`, `nsenter`).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Which of the two hosts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Host {
    Planner,
    Arm,
}

pub struct TwoHosts {
    tag: String,
}

/// The planner host's address on the veth link.
pub const PLANNER_IP: &str = "10.77.0.1";
/// The arm host's address.
pub const ARM_IP: &str = "10.77.0.2";

/// The default cell split over the two hosts: arm1 on the arm host, the bridges on the veth
/// link. Each host has its own folder with its own cell file and, with mutual TLS, only the
/// files that host needs (`certs/ca.pem` and its role's certificate and key); the CA key
/// stays in `store`, where `cell certs init` wrote everything.
pub struct SplitCell {
    /// The planner host's cell file.
    pub planner: PathBuf,
    /// The arm host's cell file.
    pub arms: PathBuf,
    /// `cell certs init`'s whole output (with `ca.key`); empty without TLS.
    pub store: PathBuf,
}

/// The cell file of a split cell, with `security` as its `[bridge.security]` section.
pub fn split_cell_text(scheme: &str, security: &str) -> String {
    format!(
        "[bridge]\nremote_arms = [\"arm1\"]\nplanner_host.listen = [\"{scheme}/{PLANNER_IP}:7447\"]\narm_host.connect = [\"{scheme}/{PLANNER_IP}:7447\"]\nlink_timeout_s = 0.5\n\n[bridge.security]\n{security}\n"
    )
}

/// Writes the split cell with mutual TLS under `dir`: the certificates made with
/// `cell_certs` (what `cell certs init` runs), each host given its own.
pub fn split_cell(dir: &Path) -> SplitCell {
    let text = split_cell_text("tls", "mode = \"mtls\"\ncerts = \"certs\"");
    let store = dir.join("ca-store");
    let config = cell_config::parse_str(&text, "split-cell.toml").expect("the split cell parses");
    cell_certs::issue::init(&config, "cell", &store, 30).expect("make the cell's certificates");
    let mut hosts = Vec::new();
    for role in cell_certs::Role::ALL {
        let home = dir.join(format!("{}-host", role.name()));
        let certs = home.join("certs");
        std::fs::create_dir_all(&certs).expect("host folder");
        for file in [
            cell_certs::ca_cert_path(&store),
            role.cert_path(&store),
            role.key_path(&store),
        ] {
            let to = certs.join(file.file_name().expect("a file"));
            std::fs::copy(&file, &to).expect("copy a certificate file");
        }
        let cell_file = home.join("split-cell.toml");
        std::fs::write(&cell_file, &text).expect("write the cell file");
        hosts.push(cell_file);
    }
    SplitCell {
        arms: hosts.pop().expect("arms"),
        planner: hosts.pop().expect("planner"),
        store,
    }
}

/// Writes the split cell without security (`mode = "none"`, plain TCP) to `dir`.
pub fn split_cell_plain(dir: &Path) -> SplitCell {
    std::fs::create_dir_all(dir).expect("the cell's folder");
    let path = dir.join("split-cell-plain.toml");
    std::fs::write(&path, split_cell_text("tcp", "mode = \"none\"")).expect("write the cell file");
    SplitCell {
        planner: path.clone(),
        arms: path,
        store: PathBuf::new(),
    }
}

/// Runs `ip ARGS` (iproute2, as root); `Err` says what failed.
pub fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("cannot run `ip` (install iproute2): {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "`ip {}` failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl TwoHosts {
    /// Creates the two namespaces and the link; `Err` says what is missing (run as root).
    pub fn create() -> Result<Self, String> {
        static MADE: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed) % 10;
        let tag = format!("rgc{}{n}", std::process::id() % 100_000);
        let hosts = TwoHosts { tag };
        let (p, a) = (hosts.ns(Host::Planner), hosts.ns(Host::Arm));
        let (vp, va) = (hosts.veth(Host::Planner), hosts.veth(Host::Arm));
        ip(&["netns", "add", &p])?;
        ip(&["netns", "add", &a])?;
        ip(&["link", "add", &vp, "type", "veth", "peer", "name", &va])?;
        ip(&["link", "set", &vp, "netns", &p])?;
        ip(&["link", "set", &va, "netns", &a])?;
        for (ns, dev, addr) in [(&p, &vp, PLANNER_IP), (&a, &va, ARM_IP)] {
            ip(&["-n", ns, "addr", "add", &format!("{addr}/24"), "dev", dev])?;
            ip(&["-n", ns, "link", "set", dev, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(hosts)
    }

    /// The network namespace of `host`.
    pub fn ns(&self, host: Host) -> String {
        match host {
            Host::Planner => format!("{}p", self.tag),
            Host::Arm => format!("{}a", self.tag),
        }
    }

    fn veth(&self, host: Host) -> String {
        match host {
            Host::Planner => format!("{}vp", self.tag),
            Host::Arm => format!("{}va", self.tag),
        }
    }

    /// `program` to run on `host`, in a mount namespace of its own with fresh tmpfs
    /// shared memory. Add its arguments; its pid is the program's own.
    pub fn command(&self, host: Host, program: &Path) -> Command {
        let mut command = Command::new("ip");
        command.args([
            "netns",
            "exec",
            &self.ns(host),
            "unshare",
            "--mount",
            "--propagation",
            "private",
            "sh",
            "-c",
            "mount -t tmpfs none /dev/shm && mkdir -p /tmp/iceoryx2 && mount -t tmpfs none /tmp/iceoryx2 && exec \"$0\" \"$@\"",
        ]);
        command.arg(program);
        command
    }

    /// `cell run --arms-only` on the arm host, as an operator starts it there, its stderr
    /// piped (`cell` is the binary, `config` the split cell file).
    pub fn start_arm_cell(&self, cell: &Path, config: &Path, dir: &Path) -> std::process::Child {
        self.command(Host::Arm, cell)
            .args(["run", "--arms-only", "--no-log", "--config"])
            .arg(config)
            .current_dir(dir)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the arm host's cell")
    }

    /// `program` run beside process `pid` of a host: in its network and mount namespaces,
    /// so it sees that host's shared memory.
    pub fn beside(&self, pid: u32, program: &Path) -> Command {
        let mut command = Command::new("nsenter");
        command.args(["-t", &pid.to_string(), "-m", "-n"]);
        command.arg(program);
        command
    }

    /// Brings the arm host's end of the link down or up.
    pub fn set_link(&self, up: bool) {
        let state = if up { "up" } else { "down" };
        ip(&[
            "-n",
            &self.ns(Host::Arm),
            "link",
            "set",
            &self.veth(Host::Arm),
            state,
        ])
        .expect("set the link");
    }
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        // Deleting a namespace deletes its end of the veth pair, and with it the other.
        for host in [Host::Planner, Host::Arm] {
            let _ = Command::new("ip")
                .args(["netns", "del", &self.ns(host)])
                .stderr(Stdio::null())
                .status();
        }
    }
}
