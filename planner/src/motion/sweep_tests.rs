//! The fast pair-by-pair collision sweep against the every-pair reference.

use super::tests::motions_in;
use super::*;
use crate::kinematics::Joints;
use crate::plan::SupportMode;

/// The longest stretch of the segment a → b in collision, as the distance the farthest
/// point moves along it (m), sampled at 4,000 points.
fn longest_contact(
    builder: &path::MoveBuilder,
    a: &Joints,
    b: &Joints,
    context: &MoveContext,
) -> f64 {
    let n = 4000;
    let sweep: f64 = (0..6)
        .map(|i| (b[i] - a[i]).abs() * path::LEVER_ARMS_M[i])
        .sum();
    let (mut run, mut longest) = (0usize, 0usize);
    for k in 0..=n {
        let u = k as f64 / n as f64;
        let q: Joints = std::array::from_fn(|i| a[i] + u * (b[i] - a[i]));
        run = if builder.check(&q, context).is_some() {
            run + 1
        } else {
            0
        };
        longest = longest.max(run);
    }
    (longest + 1) as f64 / n as f64 * sweep
}

/// The pair-by-pair sweep against the reference that steps every pair by the smallest
/// clearance, on segments around the moves of planned motions (each end moved at random
/// by up to 0.12 rad a joint; a start in collision is skipped, as a path starts where the
/// last one was checked), the part resting and carried. Both may miss only a contact
/// thinner than the collision step along the segment; every other verdict is the same.
#[test]
fn the_pair_by_pair_sweep_gives_the_reference_verdicts() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(23);
    let (mut segments, mut blocked, mut thin) = (0, 0, Vec::new());
    for object in ["l", "1t1p"] {
        // Corners kept: a blended corner's hundreds of short segments would swamp the
        // population (the blends are checked at 1 mm with the rest of the paths).
        let (part, cell, found) = motions_in(object, SupportMode::Mixed, |cell| {
            cell.params.blend_tolerance_rad = 0.0
        });
        let builder = path::MoveBuilder::new(&part.object.solid, &cell, &cell.world);
        let step = cell.params.collision_step_m;
        for motion in &found {
            for m in &motion.moves {
                for pair in m.path.windows(2).flat_map(|w| [w, w, w]) {
                    let spread = rng.random_range(0.0..0.12);
                    let mut jitter = |q: &Joints| -> Joints {
                        std::array::from_fn(|i| q[i] + rng.random_range(-spread..=spread))
                    };
                    let (a, b) = (jitter(&pair[0]), jitter(&pair[1]));
                    if builder.check(&a, &m.context).is_some() {
                        continue;
                    }
                    let fast = builder.check_segment(&a, &b, &m.context);
                    let reference = builder.check_segment_every_pair(&a, &b, &m.context);
                    segments += 1;
                    blocked += usize::from(reference.is_some());
                    if fast.is_some() != reference.is_some() {
                        let contact = longest_contact(&builder, &a, &b, &m.context);
                        assert!(
                            contact < step,
                            "{object} {} move: pair by pair {fast:?}, every pair {reference:?}, \
                             over {:.2} mm of the segment",
                            m.kind.name(),
                            contact * 1e3
                        );
                        thin.push(contact);
                    }
                }
            }
        }
    }
    assert!(
        segments > 1000 && blocked > segments / 5 && blocked < segments * 4 / 5,
        "{segments} segments, {blocked} blocked: not a test of both verdicts"
    );
    // A thin contact is rare: two in a thousand at most.
    assert!(
        thin.len() * 500 <= segments,
        "{} of {segments} differ: {thin:?}",
        thin.len()
    );
}
