//! The EGM wire: messages round-trip, and random or mutated datagrams are refused, never
//! a panic.

use prost::Message;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::*;
use crate::proto::{
    EgmFeedBack, EgmHeader, EgmJoints, EgmMciState, EgmMotorState, EgmPlanned,
    EgmRapidCtrlExecState, EgmRobot, EgmTestSignals,
};

/// A robot message as an IRC5 sends it, built with the generated types.
fn robot(seqno: u32, joints_deg: &[f64]) -> EgmRobot {
    EgmRobot {
        header: Some(EgmHeader {
            seqno: Some(seqno),
            tm: Some(seqno * 4),
            mtype: Some(MessageType::MsgtypeData as i32),
        }),
        feed_back: Some(EgmFeedBack {
            joints: Some(EgmJoints {
                joints: joints_deg.to_vec(),
            }),
            ..Default::default()
        }),
        planned: Some(EgmPlanned {
            joints: Some(EgmJoints {
                joints: joints_deg.to_vec(),
            }),
            ..Default::default()
        }),
        motor_state: Some(EgmMotorState { state: 1 }),
        mci_state: Some(EgmMciState { state: 3 }),
        mci_convergence_met: Some(true),
        test_signals: Some(EgmTestSignals {
            signals: vec![1.0, 2.0],
        }),
        rapid_exec_state: Some(EgmRapidCtrlExecState { state: 2 }),
        measured_force: None,
        utilization_rate: Some(12.5),
    }
}

#[test]
fn a_message_from_the_generated_types_decodes_to_the_same_values() {
    let mut rng = StdRng::seed_from_u64(1);
    for _ in 0..500 {
        let joints: Vec<f64> = (0..6).map(|_| rng.random_range(-400.0..400.0)).collect();
        let seqno = rng.random();
        let mut sent = robot(seqno, &joints);
        sent.motor_state = Some(EgmMotorState {
            state: rng.random_range(0..3),
        });
        sent.mci_convergence_met = Some(rng.random_bool(0.5));
        let bytes = sent.encode_to_vec();
        let got = RobotMessage::decode(&bytes).unwrap();
        assert_eq!(got.seqno, seqno);
        assert_eq!(got.tm_ms, seqno.wrapping_mul(4));
        assert_eq!(got.joints_deg.to_vec(), joints);
        assert_eq!(got.motor_state, sent.motor_state.unwrap().state);
        assert_eq!(got.mci_state, 3);
        assert_eq!(got.rapid_state, 2);
        assert_eq!(got.convergence_met, sent.mci_convergence_met);
    }
}

#[test]
fn packed_joints_decode_like_unpacked_ones() {
    // feedBack { joints { joints: [packed 6 doubles] } } by hand: field 1, wire type 2.
    let values = [1.0f64, -2.0, 3.5, 0.0, 90.0, -180.0];
    let mut packed = vec![0x0a, 48];
    for v in values {
        packed.extend_from_slice(&v.to_le_bytes());
    }
    let mut joints = vec![0x0a, packed.len() as u8];
    joints.extend_from_slice(&packed);
    let mut feedback = vec![0x12, joints.len() as u8];
    feedback.extend_from_slice(&joints);
    let header = EgmHeader {
        seqno: Some(7),
        tm: None,
        mtype: Some(2),
    };
    let mut bytes = EgmRobot {
        header: Some(header),
        ..Default::default()
    }
    .encode_to_vec();
    bytes.extend_from_slice(&feedback);
    let got = RobotMessage::decode(&bytes).unwrap();
    assert_eq!(got.joints_deg, values);
    assert_eq!(got.readiness(), RobotReadiness::MotorsOff);
}

#[test]
fn each_malformed_message_is_refused_with_its_reason() {
    let good = robot(3, &[0.0; 6]).encode_to_vec();
    assert!(RobotMessage::decode(&good).is_ok());
    assert_eq!(
        RobotMessage::decode(&robot(3, &[0.0; 5]).encode_to_vec()),
        Err(DecodeError::JointCount { count: 5 })
    );
    assert_eq!(
        RobotMessage::decode(&robot(3, &[0.0; 7]).encode_to_vec()),
        Err(DecodeError::JointCount { count: 7 })
    );
    assert_eq!(
        RobotMessage::decode(&robot(3, &[0.0, 1.0, f64::NAN, 0.0, 0.0, 0.0]).encode_to_vec()),
        Err(DecodeError::NotFinite { joint: 2 })
    );
    assert_eq!(
        RobotMessage::decode(&robot(3, &[f64::INFINITY; 6]).encode_to_vec()),
        Err(DecodeError::NotFinite { joint: 0 })
    );
    let mut no_feedback = robot(3, &[0.0; 6]);
    no_feedback.feed_back = None;
    assert_eq!(
        RobotMessage::decode(&no_feedback.encode_to_vec()),
        Err(DecodeError::NoFeedback)
    );
    let mut correction = robot(3, &[0.0; 6]);
    correction.header.as_mut().unwrap().mtype = Some(MessageType::MsgtypeCorrection as i32);
    assert_eq!(
        RobotMessage::decode(&correction.encode_to_vec()),
        Err(DecodeError::NotData { mtype: 3 })
    );
    // The header as a varint instead of a message.
    assert_eq!(
        RobotMessage::decode(&[0x08, 0x01]),
        Err(DecodeError::WireType { field: 1, wire: 0 })
    );
    assert_eq!(
        RobotMessage::decode(&[]),
        Err(DecodeError::NotData { mtype: 0 })
    );
    assert_eq!(
        RobotMessage::decode(&[0xff; 11]),
        Err(DecodeError::VarintTooLong)
    );
}

#[test]
fn every_truncation_of_a_message_is_refused_or_keeps_the_whole_joints() {
    let joints = [10.0, -20.0, 30.0, -40.0, 50.0, -60.0];
    let bytes = robot(9, &joints).encode_to_vec();
    for end in 0..bytes.len() {
        if let Ok(m) = RobotMessage::decode(&bytes[..end]) {
            // Cut between fields after the joints: what is there is whole.
            assert_eq!(m.joints_deg, joints, "cut at {end}");
        }
    }
}

#[test]
fn random_bytes_never_panic_and_almost_never_decode() {
    let mut rng = StdRng::seed_from_u64(2);
    let mut decoded = 0;
    for _ in 0..200_000 {
        let len = rng.random_range(0..200);
        let bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        if RobotMessage::decode(&bytes).is_ok() {
            decoded += 1;
        }
    }
    assert!(decoded < 10, "{decoded} random datagrams decoded");
    // Random corruption of a real message: never a panic, and whatever decodes has six
    // finite joints.
    let good = robot(1, &[1.0; 6]).encode_to_vec();
    for _ in 0..100_000 {
        let mut bytes = good.clone();
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(0..bytes.len());
            bytes[at] = rng.random();
        }
        if let Ok(m) = RobotMessage::decode(&bytes) {
            assert!(m.joints_deg.iter().all(|j| j.is_finite()));
        }
    }
}

#[test]
fn the_reply_decodes_with_the_generated_types_in_degrees() {
    let mut reply = SensorReply::new();
    let q = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6];
    let v = [1.0, 0.0, -1.0, 0.5, 0.0, 0.25];
    for seqno in 0..3 {
        let bytes = reply.encode(seqno, 40 + seqno, &q, &v).to_vec();
        let sensor = proto::EgmSensor::decode(bytes.as_slice()).unwrap();
        let header = sensor.header.unwrap();
        assert_eq!(header.seqno, Some(seqno));
        assert_eq!(header.mtype, Some(MessageType::MsgtypeCorrection as i32));
        let planned = sensor.planned.unwrap().joints.unwrap().joints;
        let speed = sensor.speed_ref.unwrap().joints.unwrap().joints;
        for j in 0..6 {
            assert!((planned[j] - q[j].to_degrees()).abs() < 1e-12);
            assert!((speed[j] - v[j].to_degrees()).abs() < 1e-12);
        }
    }
}
