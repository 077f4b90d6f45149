//! The experiment runner against the planner called directly, on a coarse grid.

use super::*;
use crate::collision::CollisionWorld;
use crate::plan::plan_sequence;

fn small(objects: &[&str], parameter: Parameter, values: Vec<f64>) -> ExperimentSpec {
    ExperimentSpec {
        objects: objects.iter().map(|s| s.to_string()).collect(),
        supports: vec![SupportMode::Planar, SupportMode::Pin],
        trials_per_point: 2,
        seed: 11,
        stride: 5,
        parameter,
        values,
        shard: Shard::WHOLE,
    }
}

fn run_default(spec: &ExperimentSpec) -> Results {
    let config = CellConfig::default();
    let robot = RobotModel::builtin().unwrap();
    run(&config, robot, spec, &Silent).unwrap()
}

#[test]
fn the_grid_is_the_papers() {
    let config = CellConfig::default();
    let all = grid_points(&config.workspace, 1);
    assert_eq!(all.len(), 21 * 16);
    let first = all[0];
    let last = all[all.len() - 1];
    assert_eq!((first.x_m, first.y_m), (0.2, -0.4));
    assert!((last.x_m - 0.8).abs() < 1e-12 && (last.y_m - 0.4).abs() < 1e-12);
    // Stride 5 keeps corners 0, 5, 10, 15 (x) and 0, 5, 10, 15, 20 (y).
    assert_eq!(grid_points(&config.workspace, 5).len(), 4 * 5);
}

#[test]
fn every_trial_is_what_the_planner_says_for_its_request() {
    let spec = small(&["l"], Parameter::None, vec![]);
    let results = run_default(&spec);
    assert_eq!(results.trials.len(), 2 * 20 * 2);
    let config = CellConfig::default();
    let cell = CellModel::new(&config, RobotModel::builtin().unwrap(), &config.arms[0]);
    let part = &results.parts[0];
    // Every trial, planned alone: the trials of a corner share their moments, which must
    // change nothing a trial finds or counts.
    for t in &results.trials {
        let spot = [t.point.x_m, t.point.y_m + 0.2];
        let pin = (t.support == SupportMode::Pin).then_some(spot);
        let world: CollisionWorld = cell.with_pin_at(pin);
        let request = PlanRequest {
            start: t.start,
            goal: t.goal,
            support: t.support,
            planar_spot_xy: Some(spot),
            start_kind: crate::placement::PlacementKind::Planar,
        };
        let mut search = Search::default();
        let direct = plan_sequence(part, &cell, &world, &request, &mut search);
        assert_eq!(t.success, direct.is_ok(), "{t:?}");
        assert_eq!(t.regrasps, direct.as_ref().ok().map(|p| p.regrasps()));
        assert_eq!(t.reason, direct.as_ref().err().map(|e| e.code()));
        let s = &search.stats;
        assert_eq!(
            (
                t.moments_checked,
                t.searches,
                t.removed_edges,
                t.graph_edges
            ),
            (s.moments_checked, s.searches, s.removed_edges, s.edges),
            "{t:?}"
        );
    }
}

#[test]
fn planar_and_pin_see_the_same_requests_and_a_seed_repeats() {
    let spec = small(&["l"], Parameter::None, vec![]);
    let a = run_default(&spec);
    let b = run_default(&spec);
    let key = |t: &Trial| (t.support, t.point.ix, t.point.iy, t.index);
    let outcome = |t: &Trial| (t.start, t.goal, t.success, t.regrasps, t.reason);
    for (x, y) in a.trials.iter().zip(&b.trials) {
        assert_eq!(key(x), key(y));
        assert_eq!(outcome(x), outcome(y));
    }
    let planar: Vec<_> = a
        .trials
        .iter()
        .filter(|t| t.support == SupportMode::Planar)
        .collect();
    let pin: Vec<_> = a
        .trials
        .iter()
        .filter(|t| t.support == SupportMode::Pin)
        .collect();
    assert_eq!(planar.len(), pin.len());
    for (p, q) in planar.iter().zip(&pin) {
        assert_eq!((p.start, p.goal), (q.start, q.goal));
    }
    // Another seed draws other requests.
    let other = run_default(&ExperimentSpec { seed: 12, ..spec });
    let moved = a
        .trials
        .iter()
        .zip(&other.trials)
        .filter(|(x, y)| (x.start, x.goal) != (y.start, y.goal))
        .count();
    assert!(moved > a.trials.len() / 2, "only {moved} requests changed");
}

#[test]
fn draws_cover_every_placement_and_the_whole_turn() {
    let config = CellConfig::default();
    let cell = CellModel::new(&config, RobotModel::builtin().unwrap(), &config.arms[0]);
    let part =
        PartPlan::compute("1t1p", &PartSettings::from_config(&config), &cell.gripper).unwrap();
    let points = grid_points(&config.workspace, 1);
    let mut seen = vec![0usize; part.planar.len()];
    let mut yaw_bins = [0usize; 8];
    for p in &points {
        for k in 0..10 {
            let (s, g) = draw(1, "1t1p", p, k, &part);
            for pose in [s, g] {
                seen[pose.placement] += 1;
                assert!((0.0..std::f64::consts::TAU).contains(&pose.yaw_rad));
                yaw_bins[(pose.yaw_rad / std::f64::consts::TAU * 8.0) as usize] += 1;
            }
        }
    }
    // 6720 draws: each of 6 placements and 8 yaw octants within 15 % of its share.
    let n = (points.len() * 20) as f64;
    for c in seen {
        assert!((c as f64 - n / 6.0).abs() < 0.15 * n / 6.0, "{c}");
    }
    for c in yaw_bins {
        assert!((c as f64 - n / 8.0).abs() < 0.15 * n / 8.0, "{c}");
    }
}

#[test]
fn summaries_and_grid_cells_add_up_to_the_trials() {
    let spec = small(&["l", "t"], Parameter::None, vec![]);
    let results = run_default(&spec);
    let rows = summarize(&results.trials);
    assert_eq!(rows.len(), 4);
    for s in &rows {
        let failed: usize = s.failures.iter().map(|(_, n)| n).sum();
        assert_eq!(s.successes + failed, s.trials, "{s:?}");
        assert_eq!(s.trials, 20 * 2);
    }
    let cells = grid_cells(&results.trials);
    assert_eq!(cells.len(), 2 * 2 * 20);
    let total: usize = cells.iter().map(|c| c.successes).sum();
    let direct = results.trials.iter().filter(|t| t.success).count();
    assert_eq!(total, direct);
}

#[test]
fn a_pin_sweep_runs_planar_once_and_changes_the_pin() {
    let spec = small(&["l"], Parameter::PinLength, vec![0.01, 0.04]);
    let results = run_default(&spec);
    let planar = results
        .trials
        .iter()
        .filter(|t| t.support == SupportMode::Planar)
        .count();
    let pin = results.trials.len() - planar;
    assert_eq!((planar, pin), (40, 80));
    assert!(
        results
            .trials
            .iter()
            .filter(|t| t.support == SupportMode::Planar)
            .all(|t| t.value.is_none())
    );
    let [short, long] = [0, 1].map(|k| &results.settings[k]);
    assert_eq!((short.pin_length_m, long.pin_length_m), (0.01, 0.04));
    // The pin's length changes which placements exist.
    assert_ne!(short.pin_placements, long.pin_placements);
}

#[test]
fn bad_specs_are_refused_with_the_reason() {
    let config = CellConfig::default();
    let robot = || RobotModel::builtin().unwrap();
    let cases = [
        (
            ExperimentSpec {
                trials_per_point: 0,
                ..small(&["l"], Parameter::None, vec![])
            },
            "at least 1",
        ),
        (
            ExperimentSpec {
                stride: 0,
                ..small(&["l"], Parameter::None, vec![])
            },
            "stride",
        ),
        (
            small(&["l"], Parameter::GraspDensity, vec![2.5]),
            "whole number",
        ),
        (
            small(&["l"], Parameter::PinLength, vec![]),
            "at least one value",
        ),
        (small(&["l"], Parameter::Scale, vec![-1.0]), "out of range"),
        (small(&["nosuch"], Parameter::None, vec![]), "nosuch"),
        (
            small(&["l", "t", "l"], Parameter::None, vec![]),
            "listed twice",
        ),
    ];
    for (spec, needle) in cases {
        let e = run(&config, robot(), &spec, &Silent)
            .err()
            .expect("refused");
        let text = format!("{e:#}");
        assert!(text.contains(needle), "{text}");
    }
}

#[test]
fn the_sweep_takes_every_pin_length_the_cell_file_and_placements_take() {
    let max = cell_config::PIN_LENGTH_MAX_M;
    assert!(Parameter::PinLength.check(max).is_ok());
    assert!(Parameter::PinLength.check(0.3).is_ok());
    let e = Parameter::PinLength
        .check(max + 0.01)
        .unwrap_err()
        .to_string();
    assert!(e.contains(&format!("(0, {max}]")), "{e}");
    assert!(Parameter::PinLength.check(0.0).is_err());
}
