//! The `cell` and `executor` binaries start and answer. Having integration tests here also
//! makes `cargo test --workspace` build the binaries the cross-process tests spawn.

use std::process::Command;

#[test]
fn cell_config_check_accepts_the_embedded_default() {
    let out = Command::new(env!("CARGO_BIN_EXE_cell"))
        .args(["config", "check"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .starts_with("ok: the embedded default cell is a valid cell")
    );
}

#[test]
fn executor_refuses_a_bad_rate_before_touching_shared_memory() {
    let out = Command::new(env!("CARGO_BIN_EXE_executor"))
        .args(["--arm", "arm1", "--rate", "5000"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rate 5000 is outside 10 … 2000 Hz"));
}

#[test]
fn cell_config_check_and_cell_run_refuse_two_arms_on_one_base() {
    let dir = std::env::temp_dir().join(format!("cell-two-arms-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("two.toml");
    std::fs::write(
        &file,
        "[[arm]]\nname = \"left\"\nbase_position_m = [0.0, 0.2, 0.0]\n\n[[arm]]\nname = \"right\"\nbase_position_m = [0.0, 0.2, 0.0]\n",
    )
    .unwrap();
    for args in [
        vec!["config", "check", file.to_str().unwrap()],
        vec!["run", "--config", file.to_str().unwrap(), "--no-log"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_cell"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("arms `left` and `right` stand on the same base position"),
            "{args:?}: {stderr}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cell_certs_makes_and_shows_a_split_cells_certificates_and_run_refuses_without_them() {
    let dir = std::env::temp_dir().join(format!("cell-certs-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("split.toml");
    std::fs::write(
        &file,
        "[bridge]\nremote_arms = [\"arm1\"]\nplanner_host.listen = [\"tls/10.0.0.1:7447\"]\narm_host.connect = [\"tls/10.0.0.1:7447\"]\n",
    )
    .unwrap();
    let cell = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_cell"))
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let config = file.to_str().unwrap();
    // Before any certificate: neither host starts, and each says what is missing.
    for (args, role) in [
        (vec!["run", "--config", config, "--no-log"], "planner"),
        (
            vec!["run", "--arms-only", "--config", config, "--no-log"],
            "arms",
        ),
    ] {
        let (code, _, stderr) = cell(&args);
        assert_eq!(code, Some(1), "{stderr}");
        assert!(
            stderr.contains(&format!("this host's certificate (the {role} host)"))
                && stderr.contains("ca.pem")
                && stderr.contains("cell certs init"),
            "{stderr}"
        );
    }
    let certs = dir.join("certs");
    let (code, stdout, stderr) = cell(&[
        "certs",
        "init",
        "--config",
        config,
        "--out",
        certs.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stdout.contains("planner.key") && stdout.contains("keep ca.key off both"),
        "{stdout}"
    );
    let (code, stdout, _) = cell(&["certs", "show", "--config", config]);
    assert_eq!(code, Some(0));
    assert!(
        stdout.contains("planner.pem: CN=cell-planner") && stdout.contains("SANs:        10.0.0.1"),
        "{stdout}"
    );
    let (code, _, stderr) = cell(&["certs", "renew", "--config", config, "--role", "robot"]);
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains("no role `robot`: say planner or arms"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
