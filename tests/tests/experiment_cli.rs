//! `planner experiment` as a user runs it: the files it writes, what they contain, that a
//! seed repeats at any thread count, and its errors.

use std::collections::HashMap;
use std::path::Path;

fn planner_in(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let mut command = std::process::Command::new(cell_tests::workspace_binary("planner"));
    cell_tests::run_to_end(command.current_dir(dir).args(args))
}

/// Rows of a CSV file as header → value maps.
fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

/// Width and height of a PNG file, after checking its signature.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let word = |k: usize| u32::from_be_bytes(bytes[k..k + 4].try_into().unwrap());
    (word(16), word(20))
}

/// One part on a coarse grid (every 10th corner), one trial per corner.
const ONE_PART_COARSE: [&str; 7] = [
    "experiment",
    "--objects",
    "l",
    "--stride",
    "10",
    "--trials",
    "1",
];

const SMALL: [&str; 9] = [
    "experiment",
    "--objects",
    "l,1t1p",
    "--stride",
    "5",
    "--trials",
    "2",
    "--seed",
    "5",
];

#[test]
fn a_comparison_writes_tables_that_agree_and_plots() {
    let dir = cell_tests::scratch_dir("experiment");
    let (code, stdout, stderr) = planner_in(&dir, &[&SMALL[..], &["--out", "exp"]].concat());
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("160 trials"), "{stdout}");
    let out = dir.join("exp");
    let trials = rows(&out.join("trials.csv"));
    // 2 objects × 2 supports × 20 corners (stride 5) × 2 trials.
    assert_eq!(trials.len(), 160);
    let summary = rows(&out.join("summary.csv"));
    assert_eq!(summary.len(), 4);
    for s in &summary {
        let mine: Vec<_> = trials
            .iter()
            .filter(|t| t["object"] == s["object"] && t["support"] == s["support"])
            .collect();
        let ok = mine.iter().filter(|t| t["success"] == "true").count();
        assert_eq!(s["trials"], mine.len().to_string());
        assert_eq!(s["successes"], ok.to_string());
        let regrasps: Vec<f64> = mine
            .iter()
            .filter(|t| t["success"] == "true")
            .map(|t| t["regrasps"].parse().unwrap())
            .collect();
        let mean = regrasps.iter().sum::<f64>() / regrasps.len() as f64;
        let reported: f64 = s["mean_regrasps"].parse().unwrap();
        assert!((mean - reported).abs() < 1e-3, "{mean} vs {reported}");
        // Failed trials name their reason; successful ones do not.
        for t in &mine {
            assert_eq!(t["success"] == "true", t["reason"].is_empty(), "{t:?}");
        }
    }
    let grid = rows(&out.join("grid.csv"));
    assert_eq!(grid.len(), 2 * 2 * 20);
    for name in ["success_rate", "regrasp_length", "map_l", "map_1t1p"] {
        let (w, h) = png_size(&out.join(format!("{name}.png")));
        assert!(w >= 600 && h >= 400, "{name}: {w}×{h}");
    }
}

#[test]
fn a_seed_gives_the_same_trials_on_one_thread_or_two() {
    let dir = cell_tests::scratch_dir("experiment-seed");
    let mut tables = Vec::new();
    for jobs in ["1", "2"] {
        let out = format!("exp{jobs}");
        let args = [&SMALL[..], &["--out", &out, "--jobs", jobs, "--no-plots"]].concat();
        let (code, _, stderr) = planner_in(&dir, &args);
        assert_eq!(code, 0, "{stderr}");
        assert!(!dir.join(&out).join("success_rate.png").exists());
        let mut t = rows(&dir.join(&out).join("trials.csv"));
        for row in &mut t {
            row.remove("build_ms");
            row.remove("search_ms");
        }
        tables.push(t);
    }
    assert_eq!(tables[0], tables[1]);
}

#[test]
fn a_density_sweep_reports_each_value_and_plots_the_sweep() {
    let dir = cell_tests::scratch_dir("experiment-sweep");
    let args = [
        &ONE_PART_COARSE[..],
        &["--sweep", "density", "--values", "3,8", "--out", "sweep"],
    ]
    .concat();
    let (code, stdout, stderr) = planner_in(&dir, &args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("grasp_density"), "{stdout}");
    let summary = rows(&dir.join("sweep/summary.csv"));
    assert_eq!(summary.len(), 4, "{summary:?}");
    let grasps = |v: &str| -> usize {
        summary.iter().find(|s| s["value"] == v).unwrap()["grasps"]
            .parse()
            .unwrap()
    };
    assert!(grasps("8") > grasps("3"));
    for metric in ["success", "build_ms", "search_ms"] {
        png_size(&dir.join(format!("sweep/sweep_grasp_density_{metric}.png")));
    }
}

#[test]
fn bad_options_are_refused_with_what_to_do() {
    let dir = cell_tests::scratch_dir("experiment-errors");
    let cases: [(&[&str], &str); 5] = [
        (&["--supports", "planar,table"], "`table` is not a support"),
        (&["--values", "0.02"], "--values needs --sweep"),
        (
            &["--sweep", "pin-length", "--values", "0.02,x"],
            "`x` is not a number",
        ),
        (&["--sweep", "density", "--values", "0"], "whole number"),
        (&["--objects", "teapot"], "teapot"),
    ];
    for (extra, needle) in cases {
        let args = [
            &["experiment", "--stride", "10", "--trials", "1"][..],
            extra,
        ]
        .concat();
        let (code, _, stderr) = planner_in(&dir, &args);
        assert_eq!(code, 1, "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}

/// A file's text with the named CSV columns left out of every line.
fn without_columns(path: &Path, dropped: &[&str]) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let kept: Vec<usize> = (0..header.len())
        .filter(|k| !dropped.contains(&header[*k]))
        .collect();
    assert!(kept.len() + dropped.len() == header.len(), "{header:?}");
    text.lines()
        .map(|l| {
            let fields: Vec<&str> = l.split(',').collect();
            kept.iter()
                .map(|&k| fields[k])
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

const TIMING_IN_TRIALS: [&str; 2] = ["build_ms", "search_ms"];
const TIMING_IN_SUMMARY: [&str; 4] = [
    "precompute_ms",
    "mean_build_ms",
    "mean_search_ms",
    "p95_plan_ms",
];

/// Runs `args` whole into `one`, as `shards` shards and merged into `merged`, and checks the
/// merge wrote what the whole run did: the tables apart from timing columns, and the
/// `pngs` byte for byte.
fn shards_merge_to_the_whole_run(dir: &Path, args: &[&str], shards: usize, pngs: &[&str]) {
    let (code, _, stderr) = planner_in(dir, &[args, &["--out", "one"]].concat());
    assert_eq!(code, 0, "{stderr}");
    let mut folders = Vec::new();
    let mut counted = 0;
    for i in 1..=shards {
        let out = format!("shard{i}");
        let shard = format!("{i}/{shards}");
        let (code, stdout, stderr) =
            planner_in(dir, &[args, &["--out", &out, "--shard", &shard]].concat());
        assert_eq!(code, 0, "{stderr}");
        assert!(stdout.contains(&format!("shard {shard}")), "{stdout}");
        counted += rows(&dir.join(&out).join("trials.csv")).len();
        folders.push(out);
    }
    let whole = rows(&dir.join("one/trials.csv")).len();
    assert_eq!(
        counted, whole,
        "the shards' trials do not add up to the run's"
    );
    // Given in another order than 1..N: the merge puts the trials back in the run's order.
    folders.reverse();
    let merge: Vec<&str> = ["experiment", "merge"]
        .into_iter()
        .chain(folders.iter().map(String::as_str))
        .chain(["--out", "merged"])
        .collect();
    let (code, stdout, stderr) = planner_in(dir, &merge);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains(&format!("{whole} trials from {shards} shards")),
        "{stdout}"
    );
    let (one, merged) = (dir.join("one"), dir.join("merged"));
    assert_eq!(
        without_columns(&one.join("trials.csv"), &TIMING_IN_TRIALS),
        without_columns(&merged.join("trials.csv"), &TIMING_IN_TRIALS)
    );
    assert_eq!(
        without_columns(&one.join("summary.csv"), &TIMING_IN_SUMMARY),
        without_columns(&merged.join("summary.csv"), &TIMING_IN_SUMMARY)
    );
    let bytes = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    assert_eq!(bytes(&one, "grid.csv"), bytes(&merged, "grid.csv"));
    for png in pngs {
        assert!(bytes(&one, png) == bytes(&merged, png), "{png} differs");
    }
}

#[test]
fn three_shards_merge_into_the_files_of_one_run() {
    let dir = cell_tests::scratch_dir("experiment-shards");
    let pngs = [
        "success_rate.png",
        "regrasp_length.png",
        "map_l.png",
        "map_1t1p.png",
    ];
    shards_merge_to_the_whole_run(&dir, &SMALL, 3, &pngs);
}

#[test]
fn a_pin_sweep_in_seven_shards_merges_into_the_files_of_one_run() {
    let dir = cell_tests::scratch_dir("experiment-shards-sweep");
    let args = [
        "experiment",
        "--objects",
        "l,3t",
        "--stride",
        "10",
        "--trials",
        "2",
        "--sweep",
        "pin-length",
        "--values",
        "0.01,0.04",
    ];
    shards_merge_to_the_whole_run(&dir, &args, 7, &["sweep_pin_length_m_success.png"]);
}

#[test]
fn a_merge_of_shards_that_do_not_make_one_run_is_refused() {
    let dir = cell_tests::scratch_dir("experiment-shards-bad");
    let base = [&ONE_PART_COARSE[..], &["--no-plots"]].concat();
    for (out, shard, seed) in [
        ("a", "1/3", "1"),
        ("b", "2/3", "1"),
        ("c", "3/3", "2"),
        ("d", "3/3", "1"),
    ] {
        let args = [&base[..], &["--out", out, "--shard", shard, "--seed", seed]].concat();
        let (code, _, stderr) = planner_in(&dir, &args);
        assert_eq!(code, 0, "{stderr}");
    }
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["a", "b"], "shard(s) 3/3 missing"),
        (&["a", "b", "c"], "seed differs"),
        (&["a", "b", "b", "d"], "shard 2/3 is given twice"),
        (
            &["a", "b", "empty"],
            "the --out folder of a `planner experiment` run?",
        ),
        (&["a", "b", "d", "--out", "a"], "is one of the shards"),
        (&["a", "b", "d", "--out", "ok"], ""),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["experiment", "merge"];
        args.extend(extra);
        if !extra.contains(&"--out") {
            args.extend(["--out", "merged"]);
        }
        let (code, _, stderr) = planner_in(&dir, &args);
        if needle.is_empty() {
            assert_eq!(code, 0, "{args:?}: {stderr}");
        } else {
            assert_eq!(code, 1, "{args:?}: {stderr}");
            assert!(stderr.contains(needle), "{args:?}: {stderr}");
        }
    }
    // A shard cut short (its trials.csv lost rows) is named, not merged.
    let text = std::fs::read_to_string(dir.join("b/trials.csv")).unwrap();
    let short: Vec<&str> = text.lines().take(3).collect();
    std::fs::write(dir.join("b/trials.csv"), short.join("\n") + "\n").unwrap();
    let (code, _, stderr) =
        planner_in(&dir, &["experiment", "merge", "a", "b", "d", "--out", "m2"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("did not finish"), "{stderr}");
    for shard in ["0/3", "4/3", "x", "2"] {
        let args = [&base[..], &["--out", "e", "--shard", shard]].concat();
        let (code, _, stderr) = planner_in(&dir, &args);
        assert_eq!(code, 2, "{shard}: {stderr}");
        assert!(stderr.contains("shard"), "{shard}: {stderr}");
    }
}
