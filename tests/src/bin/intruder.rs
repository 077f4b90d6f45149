//! An intruder on the cell's network, for the security tests: it opens a Zenoh client
//! session to the planner host's bridge port the way any process that reaches it could
//! (a peer serves its clients: what a client puts is routed on), then for a
//! while puts operator stops and trajectory segments on an arm's link keys (as the planner
//! host's bridge would, at link generation 0) and listens to the arm's state.
//!
//! Usage: intruder ENDPOINT SECONDS ROOT ARM [CA.pem [CERT.pem KEY.pem]]
//!
//! With CA.pem it speaks TLS and checks the listener against it; with CERT.pem and KEY.pem
//! it shows that certificate. It prints what it sent and received,
//! `intruder: sent N, received M`, or `intruder: refused: …` (exit 3) when no session
//! could be opened.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use cell_bridge::frame::{self, Stamper};
use cell_ipc::{CommandKind, ExecutorCommand, TrajectorySegment};
use zenoh::Wait;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("intruder: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn config(endpoint: &str, tls: &[String]) -> anyhow::Result<zenoh::Config> {
    let mut config = zenoh::Config::default();
    let mut settings = vec![
        ("mode".to_string(), "\"client\"".to_string()),
        ("scouting/multicast/enabled".into(), "false".into()),
        ("listen/endpoints".into(), "[]".into()),
        ("connect/endpoints".into(), format!("[\"{endpoint}\"]")),
    ];
    let tls_key = |k: &str| format!("transport/link/tls/{k}");
    if let Some(ca) = tls.first() {
        settings.push((tls_key("root_ca_certificate"), format!("\"{ca}\"")));
    }
    if let [_, cert, key] = tls {
        // Zenoh's connector shows its certificate only with mTLS on.
        settings.push((tls_key("enable_mtls"), "true".into()));
        settings.push((tls_key("connect_certificate"), format!("\"{cert}\"")));
        settings.push((tls_key("connect_private_key"), format!("\"{key}\"")));
    }
    for (key, value) in settings {
        config
            .insert_json5(&key, &value)
            .map_err(|e| anyhow::anyhow!("{key} = {value}: {e}"))?;
    }
    Ok(config)
}

fn run() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [endpoint, seconds, root, arm, tls @ ..] = &args[..] else {
        anyhow::bail!("usage: intruder ENDPOINT SECONDS ROOT ARM [CA.pem [CERT.pem KEY.pem]]");
    };
    let seconds: f64 = seconds.parse()?;
    let session = match zenoh::open(config(endpoint, tls)?).wait() {
        Ok(session) => session,
        Err(e) => {
            println!("intruder: refused: {e}");
            std::process::exit(3);
        }
    };
    let key = |what: &str| format!("{root}/{arm}/bridge/{what}");
    let commands = session
        .declare_publisher(key("command"))
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let segments = session
        .declare_publisher(key("segment"))
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let states = session
        .declare_subscriber(key("state"))
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let session_id = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)?
        .as_nanos() as u64;
    let mut stamper = Stamper::new(session_id);
    let (mut out, mut scratch) = (Vec::new(), Vec::new());
    let segment = Box::<TrajectorySegment>::default();
    let (mut sent, mut received) = (0u64, 0u64);
    let start = Instant::now();
    let mut correlation = 1_000_000;
    while start.elapsed().as_secs_f64() < seconds {
        correlation += 1;
        let stop = ExecutorCommand::new(correlation, CommandKind::Stop);
        frame::message(
            &mut out,
            0,
            stamper.stamp(),
            correlation,
            &stop,
            &mut scratch,
        );
        sent += u64::from(commands.put(out.clone()).wait().is_ok());
        frame::message(
            &mut out,
            0,
            stamper.stamp(),
            correlation,
            &*segment,
            &mut scratch,
        );
        sent += u64::from(segments.put(out.clone()).wait().is_ok());
        while let Ok(Some(_)) = states.try_recv() {
            received += 1;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    println!("intruder: sent {sent}, received {received}");
    let _ = session.close().wait();
    Ok(())
}
