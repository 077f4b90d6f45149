//! `state-trace ROOT ARM SECONDS`: every `JointState` an arm's executor publishes, one CSV
//! line each, for SECONDS (or until the executor has been quiet for 3 s after its first
//! state). The tests keep it beside a cell's logs to show what the arm did tick by tick.

use std::io::Write;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use cell_ipc::ServiceNames;
use cell_ipc::services::{self, create_node};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("state-trace: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let [_, root, arm, seconds] = &args[..] else {
        anyhow::bail!("usage: state-trace ROOT ARM SECONDS");
    };
    let seconds: f64 = seconds
        .parse()
        .map_err(|_| anyhow::anyhow!("SECONDS `{seconds}` is not a number"))?;
    let names = ServiceNames::new(root);
    let node = create_node(&names.node("state-trace"))?;
    let states = services::state_subscriber(&node, &names, arm)?;
    let out = std::io::stdout();
    let mut out = std::io::BufWriter::new(out.lock());
    write!(
        out,
        "tick,time_s,mode,plan,segment,abort,abort_joint,abort_error"
    )?;
    for what in ["q", "cmd", "qd", "cmd_qd"] {
        for j in 1..=6 {
            write!(out, ",{what}{j}")?;
        }
    }
    writeln!(out, ",time_scale,timeouts,missed,last_period_s")?;
    let start = Instant::now();
    let mut heard: Option<Instant> = None;
    let mut last_tick = 0;
    while start.elapsed().as_secs_f64() < seconds
        && heard.is_none_or(|h| h.elapsed() < Duration::from_secs(3))
    {
        let Some(sample) = states.latest()? else {
            std::thread::sleep(Duration::from_micros(500));
            continue;
        };
        let s = *sample.payload();
        heard = Some(Instant::now());
        if s.tick == last_tick {
            continue;
        }
        last_tick = s.tick;
        write!(
            out,
            "{},{:.4},{},{},{},{},{},{:.5}",
            s.tick,
            s.time_s,
            s.mode,
            s.active_plan_id,
            s.active_segment,
            s.last_abort,
            s.abort_joint,
            s.abort_error
        )?;
        for values in [
            &s.positions_rad,
            &s.commanded_positions_rad,
            &s.velocities_rad_s,
            &s.commanded_velocities_rad_s,
        ] {
            for v in values {
                write!(out, ",{v:.6}")?;
            }
        }
        writeln!(
            out,
            ",{:.3},{},{},{:.5}",
            s.time_scale, s.timing.driver_timeouts, s.timing.driver_missed, s.timing.last_period_s
        )?;
    }
    out.flush()?;
    Ok(())
}
