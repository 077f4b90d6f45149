//! What arrives over Zenoh is hostile input: random bytes and valid envelopes with bytes
//! changed, cut short or grown are fed to the envelope decoder, the link, the replay guard
//! and the wire decoders of every message the bridge carries. Nothing panics, the link's
//! generation never jumps past what the other end can have counted, and a frame taken once
//! is never taken again.

use std::time::{Duration, Instant};

use cell_bridge::frame::{self, Envelope, Stamper};
use cell_bridge::link::{GENERATION_LIMIT, Heard, Link};
use cell_bridge::replay::Replay;
use cell_ipc::wire::{decode, decode_into};
use cell_ipc::{
    CommandAck, CommandKind, ExecutorCommand, JointState, SegmentAck, TrajectorySegment,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const TIMEOUT: Duration = Duration::from_millis(500);

/// Valid envelopes of every kind the bridge sends, to mutate.
fn seeds() -> Vec<Vec<u8>> {
    let mut stamper = Stamper::new(1_000);
    let mut scratch = Vec::new();
    let mut out = Vec::new();
    let mut seeds = Vec::new();
    frame::heartbeat(&mut out, 3, stamper.stamp());
    seeds.push(out.clone());
    let command = ExecutorCommand::new(7, CommandKind::Resume);
    frame::message(&mut out, 3, stamper.stamp(), 11, &command, &mut scratch);
    seeds.push(out.clone());
    let segment = Box::<TrajectorySegment>::default();
    frame::message(&mut out, 3, stamper.stamp(), 12, &*segment, &mut scratch);
    seeds.push(out.clone());
    frame::message(
        &mut out,
        3,
        stamper.stamp(),
        0,
        &JointState::default(),
        &mut scratch,
    );
    seeds.push(out.clone());
    seeds
}

fn mutate(rng: &mut StdRng, bytes: &[u8]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for _ in 0..rng.random_range(1..6) {
        match rng.random_range(0..5) {
            0 if !b.is_empty() => {
                let at = rng.random_range(0..b.len());
                b[at] = rng.random();
            }
            1 if !b.is_empty() => {
                // A whole word of the header: generations, sessions, sequences, ids.
                let at = 8 * rng.random_range(1..5usize);
                if at + 8 <= b.len() {
                    let word: u64 = match rng.random_range(0..4) {
                        0 => u64::MAX,
                        1 => 0,
                        2 => GENERATION_LIMIT + rng.random_range(0..3),
                        _ => rng.random(),
                    };
                    b[at..at + 8].copy_from_slice(&word.to_le_bytes());
                }
            }
            2 => b.truncate(rng.random_range(0..=b.len())),
            3 => b.extend((0..rng.random_range(1..64)).map(|_| rng.random::<u8>())),
            _ => {}
        }
    }
    b
}

fn frame_ack_seed(command: &ExecutorCommand) -> CommandAck {
    CommandAck {
        sequence: command.sequence,
        accepted: 0,
        mode: 0,
        text: cell_ipc::FixedText::truncated(""),
    }
}

/// Feeds one envelope to everything that reads it; panics only on a broken invariant.
fn feed(bytes: &[u8], link: &mut Link, replay: &mut Replay, now: Instant) {
    let before = link.generation();
    let Ok(envelope) = frame::open(bytes) else {
        return;
    };
    let stamp = envelope.stamp();
    if replay.take(stamp, now).is_err() {
        return;
    }
    assert!(
        replay.take(stamp, now).is_err(),
        "a frame taken once was taken again: {envelope:?}"
    );
    let session = match envelope {
        Envelope::Heartbeat { stamp, .. } => Some(stamp.session),
        Envelope::Message { .. } => None,
    };
    let heard = link.heard(envelope.generation(), session, now);
    let after = link.generation();
    assert!(
        after >= before,
        "the generation went back: {before} -> {after}"
    );
    if heard == Heard::OutOfRange {
        assert_eq!(after, before, "a refused frame changed the link");
    }
    assert!(
        after <= before.saturating_add(1).max(GENERATION_LIMIT),
        "adopted {after} from {before}"
    );
    if let Envelope::Message { frame, .. } = envelope {
        let mut command = ExecutorCommand::new(0, CommandKind::Stop);
        if decode_into(frame, &mut command).is_ok() {
            let _ = command.validate();
        }
        let mut command_ack = frame_ack_seed(&command);
        let _ = decode_into(frame, &mut command_ack);
        let segment = Box::<TrajectorySegment>::default();
        let mut segment_ack = SegmentAck::accepted(&segment);
        let _ = decode_into(frame, &mut segment_ack);
        let _ = decode::<JointState>(frame).map(|s| s.validate().is_ok());
        let mut segment = segment;
        let _ = decode_into(frame, &mut *segment);
    }
}

#[test]
fn random_and_mutated_frames_never_panic_nor_move_the_link_where_it_cannot_be() {
    let mut rng = StdRng::seed_from_u64(0x5eed_b41d);
    let seeds = seeds();
    let t0 = Instant::now();
    let mut link = Link::new(TIMEOUT);
    let mut replay = Replay::new(TIMEOUT);
    let (mut opened, mut refused) = (0u32, 0u32);
    for i in 0..60_000u64 {
        let now = t0 + Duration::from_micros(200 * i);
        let bytes = if i % 7 == 0 {
            (0..rng.random_range(0..128))
                .map(|_| rng.random())
                .collect()
        } else {
            let seed = rng.random_range(0..seeds.len());
            mutate(&mut rng, &seeds[seed])
        };
        match frame::open(&bytes) {
            Ok(_) => opened += 1,
            Err(_) => refused += 1,
        }
        feed(&bytes, &mut link, &mut replay, now);
        if i % 1000 == 0 {
            link.tick(now);
        }
    }
    // Both paths were exercised: frames that opened and frames that were refused.
    assert!(
        opened > 5_000 && refused > 5_000,
        "{opened} opened, {refused} refused"
    );
    assert!(
        link.generation() <= GENERATION_LIMIT + 60,
        "{}",
        link.generation()
    );
}

#[test]
fn a_replayed_or_far_future_frame_changes_nothing_on_a_live_link() {
    let t0 = Instant::now();
    let mut link = Link::new(TIMEOUT);
    let mut replay = Replay::new(TIMEOUT);
    let mut stamper = Stamper::new(5_000);
    let mut out = Vec::new();
    frame::heartbeat(&mut out, 0, stamper.stamp());
    feed(&out, &mut link, &mut replay, t0);
    assert!(link.is_up());
    let recorded = out.clone();
    // The same bytes again, later: refused by the guard, the link keeps its generation.
    assert!(
        replay
            .take(frame::open(&recorded).unwrap().stamp(), t0)
            .is_err()
    );
    // A frame that claims generation u64::MAX from the live session.
    frame::heartbeat(&mut out, u64::MAX, stamper.stamp());
    let e = frame::open(&out).unwrap();
    assert!(replay.take(e.stamp(), t0).is_ok());
    assert_eq!(link.heard(u64::MAX, Some(5_000), t0), Heard::OutOfRange);
    assert_eq!((link.generation(), link.losses()), (0, 0));
    assert!(link.is_up());
}
