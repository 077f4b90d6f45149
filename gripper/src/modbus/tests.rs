//! Modbus frames, RTU and TCP: round trips, CRC, and every malformed frame refused.

use super::*;
use rand::{Rng, SeedableRng};

fn hex(text: &str) -> Vec<u8> {
    text.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

#[test]
fn the_manuals_example_frames_come_out_byte_for_byte() {
    // Robotiq 2F-85 manual, Modbus RTU example: clear then set rACT, read the status.
    let write = |values: &[u16]| Request::WriteMultiple {
        start: 0x03E8,
        values: Registers::new(values).unwrap(),
    };
    let clear = Transport::Rtu.encode_request(9, 0, &write(&[0, 0, 0]));
    assert_eq!(
        clear.as_bytes(),
        hex("09 10 03 E8 00 03 06 00 00 00 00 00 00 73 30")
    );
    let activate = Transport::Rtu.encode_request(9, 0, &write(&[0x0100, 0, 0]));
    assert_eq!(
        activate.as_bytes(),
        hex("09 10 03 E8 00 03 06 01 00 00 00 00 00 72 E1")
    );
    let read = Request::ReadHolding {
        start: 0x07D0,
        count: 1,
    };
    assert_eq!(
        Transport::Rtu.encode_request(9, 0, &read).as_bytes(),
        hex("09 03 07 D0 00 01 85 CF")
    );
    let decoded = Transport::Rtu.decode_request(activate.as_bytes()).unwrap();
    assert_eq!((decoded.unit, decoded.used), (9, 15));
    assert_eq!(decoded.message, write(&[0x0100, 0, 0]));
}

#[test]
fn requests_and_responses_round_trip_over_both_transports() {
    let requests = [
        Request::ReadHolding {
            start: 0x07D0,
            count: 3,
        },
        Request::WriteMultiple {
            start: 0x03E8,
            values: Registers::new(&[0x0900, 0x00FF, 0xFFFF]).unwrap(),
        },
    ];
    let responses = [
        Response::ReadHolding {
            values: Registers::new(&[0x31B9, 0x0000, 0xE3E0]).unwrap(),
        },
        Response::WriteMultiple {
            start: 0x03E8,
            count: 3,
        },
        Response::Exception {
            function: WRITE_MULTIPLE_REGISTERS,
            code: 2,
        },
    ];
    for transport in [Transport::Rtu, Transport::Tcp] {
        for r in &requests {
            let frame = transport.encode_request(9, 77, r);
            let back = transport.decode_request(frame.as_bytes()).unwrap();
            assert_eq!(back.message, *r, "{transport:?} {frame:?}");
            assert_eq!(back.used, frame.as_bytes().len());
            if transport == Transport::Tcp {
                assert_eq!(back.transaction, 77);
            }
            // Every prefix is incomplete, never an error or a frame.
            for cut in 0..frame.as_bytes().len() {
                assert_eq!(
                    transport.decode_request(&frame.as_bytes()[..cut]),
                    Err(FrameError::Incomplete),
                    "{transport:?} {frame:?} cut at {cut}"
                );
            }
        }
        for r in &responses {
            let frame = transport.encode_response(9, 5, r);
            let back = transport.decode_response(frame.as_bytes()).unwrap();
            assert_eq!(back.message, *r, "{transport:?} {frame:?}");
        }
    }
}

#[test]
fn a_flipped_bit_fails_the_crc() {
    let frame = Transport::Rtu.encode_response(
        9,
        0,
        &Response::ReadHolding {
            values: Registers::new(&[0x31B9, 0, 0xE3E0]).unwrap(),
        },
    );
    for byte in 0..frame.as_bytes().len() {
        for bit in 0..8 {
            let mut bytes = frame.as_bytes().to_vec();
            bytes[byte] ^= 1 << bit;
            let decoded = Transport::Rtu.decode_response(&bytes);
            assert!(
                decoded.is_err()
                    || decoded.unwrap().message
                        != Response::ReadHolding {
                            values: Registers::new(&[0x31B9, 0, 0xE3E0]).unwrap()
                        },
                "byte {byte} bit {bit}"
            );
            // A flip in the payload or the CRC is always caught by the CRC.
            if byte >= 3 {
                assert!(
                    matches!(decoded, Err(FrameError::BadCrc | FrameError::Incomplete)),
                    "byte {byte} bit {bit}: {decoded:?}"
                );
            }
        }
    }
}

#[test]
fn random_bytes_decode_to_a_frame_an_error_or_incomplete_and_never_panic() {
    // The property: for any bytes, each decoder returns; a frame it returns used no
    // more bytes than it was given and encodes back to exactly those bytes.
    let mut rng = rand::rngs::StdRng::seed_from_u64(20);
    let mut frames = 0;
    for _ in 0..200_000 {
        let len = rng.random_range(0..MAX_FRAME + 8);
        let mut bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        // Now and then a plausible start, so the deeper branches run too.
        if len > 8 && rng.random_bool(0.5) {
            bytes[1] = [0x03, 0x10, 0x83, 0x90][rng.random_range(0..4)];
            bytes[2] = 0;
            bytes[3] = 0;
        }
        for transport in [Transport::Rtu, Transport::Tcp] {
            if let Ok(d) = transport.decode_request(&bytes) {
                assert!(d.used <= bytes.len());
                let again = transport.encode_request(d.unit, d.transaction, &d.message);
                assert_eq!(again.as_bytes(), &bytes[..d.used]);
                frames += 1;
            }
            if let Ok(d) = transport.decode_response(&bytes) {
                assert!(d.used <= bytes.len());
                let again = transport.encode_response(d.unit, d.transaction, &d.message);
                assert_eq!(again.as_bytes(), &bytes[..d.used]);
                frames += 1;
            }
        }
    }
    // Random bytes rarely make a frame (a CRC or a length must match), but some do.
    assert!(frames > 0, "no random input decoded at all");
}
