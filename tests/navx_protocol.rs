//! The navX decoder against byte streams built by hand from the protocol as
//! `../shared/reference/GYRO.md` §1 gives it (Kauai Labs' `IMUProtocol.h` / `AHRSProtocol.h`):
//! GYRO.md's own worked examples byte for byte, and AHRSPos packets laid out field by field from
//! its index table with the checksum rule applied here — never bytes from the project's encoder.
//!
//! Covered: yaw, status and update rate; packets torn across reads at every byte; binary
//! payloads containing `!` and CR LF (a decoder that scans for CR LF loses them); bad checksums
//! counted and skipped; the unsolicited stream response; an unplugged port.

// Kauai Labs' message names (AHRSPos, IMUProtocol.h) as they write them; decoded hundredths are
// compared exactly on purpose (they are exact decimal strings or i16/100).
#![allow(clippy::doc_markdown, clippy::float_cmp)]

use std::sync::{Arc, Mutex};
use std::time::Duration;

use swerve_bringup::devices::navx::driver::{Navx, NavxConfig};
use swerve_bringup::devices::navx::{Decoder, ImuStatus, Message};
use swerve_bringup::serial::{Link, Port, SerialError, pty::PtyPair};

mod support;
use support::navx_bytes::{CALIBRATING, NORMAL, ahrs_pos, stream_response};

#[test]
fn gyro_md_worked_examples_decode_byte_for_byte() {
    let mut d = Decoder::new();
    let mut stream = Vec::new();
    // §1.4: "!Sp3249\r\n: AHRSPos at 50 Hz", "!StC863\r\n: AHRSPosTS at 200 Hz".
    stream.extend_from_slice(b"!Sp3249\r\n!StC863\r\n!Sy3252\r\n");
    // §1.6: "!y-012.33 001.50-000.25 123.45D1\r\n".
    stream.extend_from_slice(b"!y-012.33 001.50-000.25 123.45D1\r\n");
    // §1.4: the board-identity data-get request.
    stream.extend_from_slice(&[0x21, 0x23, 0x08, 0x44, 0x02, 0x00, 0x39, 0x32, 0x0d, 0x0a]);
    // §1.7: the zero-yaw integration control.
    stream.extend_from_slice(&[
        0x21, 0x23, 0x0b, 0x49, 0x80, 0xff, 0xff, 0xff, 0xff, 0x31, 0x34, 0x0d, 0x0a,
    ]);
    let msgs = d.push(&stream);
    assert_eq!(d.bad_packets(), 0);
    assert_eq!(msgs.len(), 6, "{msgs:?}");
    assert_eq!(
        msgs[0],
        Message::StreamCommand {
            stream_type: b'p',
            rate_hz: 50
        }
    );
    assert_eq!(
        msgs[1],
        Message::StreamCommand {
            stream_type: b't',
            rate_hz: 200
        }
    );
    match &msgs[3] {
        Message::Ypr(y) => {
            assert_eq!(y.yaw_deg, -12.33);
            assert_eq!(y.compass_deg, 123.45);
        }
        other => panic!("expected 'y', got {other:?}"),
    }
    assert_eq!(
        msgs[4],
        Message::DataGet {
            datatype: 2,
            var_id: 0
        }
    );
    assert_eq!(
        msgs[5],
        Message::IntegrationControl {
            action: 0x80,
            parameter: -1
        }
    );
}

#[test]
fn binary_payloads_with_bang_and_cr_lf_survive_every_tear() {
    // Yaw 25.73° is i16 2573 = 0x0A0D: bytes 0D 0A, a CR LF inside the payload; roll 0x2121 is
    // "!!". A decoder that ends packets at CR LF or restarts at '!' breaks here.
    let p1 = ahrs_pos(2573, 0x2121, NORMAL);
    assert_eq!(&p1[4..6], b"\r\n");
    let p2 = ahrs_pos(-17_999, 0x2121, CALIBRATING);
    let sr = stream_response(100, 0x0082);
    let stream: Vec<u8> = [sr.clone(), p1.clone(), p2.clone()].concat();
    // Every split point, and every pair of split points a few bytes apart.
    for a in 0..stream.len() {
        for b in [a, (a + 3).min(stream.len()), (a + 40).min(stream.len())] {
            let mut d = Decoder::new();
            let mut msgs = d.push(&stream[..a]);
            msgs.extend(d.push(&stream[a..b]));
            msgs.extend(d.push(&stream[b..]));
            assert_eq!(d.bad_packets(), 0, "split at {a}, {b}");
            assert_eq!(msgs.len(), 3, "split at {a}, {b}: {msgs:?}");
            let Message::StreamResponse(s) = &msgs[0] else {
                panic!("{msgs:?}")
            };
            assert_eq!(
                (s.update_rate_hz, s.gyro_fsr_dps, s.flags),
                (100, 2000, 0x82)
            );
            assert!(s.calibrated());
            assert_eq!(msgs[1].yaw_deg(), Some(25.73));
            assert_eq!(
                msgs[1].status(),
                Some(ImuStatus {
                    op_status: 4,
                    sensor_status: 2,
                    cal_status: 2,
                    selftest_status: 0x8F
                })
            );
            assert!(msgs[1].status().unwrap().ready());
            assert_eq!(msgs[2].yaw_deg(), Some(-179.99));
            assert!(!msgs[2].status().unwrap().ready());
        }
    }
}

#[test]
fn bad_checksums_and_noise_are_counted_once_and_skipped() {
    let good = ahrs_pos(1000, 0, NORMAL);
    let mut bad = ahrs_pos(2000, 0x2121, NORMAL);
    bad[62] = if bad[62] == b'0' { b'1' } else { b'0' };
    let mut lowercase_hex = ahrs_pos(3000, 0, NORMAL);
    lowercase_hex[62..64].make_ascii_lowercase();
    let mut stream = Vec::new();
    stream.extend_from_slice(b"AT\r\n"); // ModemManager's probe echoed back: noise
    stream.extend_from_slice(&good);
    stream.extend_from_slice(&bad);
    stream.extend_from_slice(&good);
    // A torn packet (its tail lost), then a good one.
    stream.extend_from_slice(&good[..30]);
    stream.extend_from_slice(&good);
    stream.extend_from_slice(&lowercase_hex);
    stream.extend_from_slice(&good);
    let mut d = Decoder::new();
    let msgs: Vec<Message> = stream.chunks(7).flat_map(|c| d.push(c)).collect();
    let yaws: Vec<f64> = msgs.iter().filter_map(Message::yaw_deg).collect();
    // The torn packet swallows the start of the good one after it; the decoder re-syncs on the
    // next '!' and finds the rest.
    assert_eq!(yaws.first(), Some(&10.0));
    assert!(
        !yaws.contains(&20.0),
        "the bad-checksum packet was accepted: {yaws:?}"
    );
    assert!(
        !yaws.contains(&30.0),
        "lowercase checksum digits were accepted: {yaws:?}"
    );
    assert_eq!(
        d.bad_packets(),
        3,
        "bad checksum, torn packet, lowercase hex"
    );
    assert!(
        yaws.len() >= 3 && yaws.iter().all(|&y| y == 10.0),
        "{yaws:?}"
    );
    assert!(d.skipped_bytes() >= 4);
}

/// A link that hands out chunks as the test schedules them.
#[derive(Clone, Default)]
struct Scheduled {
    rx: Arc<Mutex<Vec<u8>>>,
    tx: Arc<Mutex<Vec<u8>>>,
}

impl Link for Scheduled {
    fn name(&self) -> &'static str {
        "scheduled"
    }
    fn write_all(&mut self, b: &[u8]) -> Result<(), SerialError> {
        self.tx.lock().unwrap().extend_from_slice(b);
        Ok(())
    }
    fn read_into(&mut self, out: &mut Vec<u8>, _: Duration) -> Result<usize, SerialError> {
        let mut rx = self.rx.lock().unwrap();
        let n = rx.len();
        out.append(&mut rx);
        Ok(n)
    }
}

#[test]
fn the_driver_reports_ccw_heading_status_rate_and_bad_packets() {
    let link = Scheduled::default();
    let l = link.clone();
    let mut navx = Navx::open(
        NavxConfig::default(),
        Box::new(move || Ok(Box::new(l.clone()) as Box<dyn Link>)),
        "scheduled",
        Duration::ZERO,
    )
    .unwrap();
    // GYRO.md §1.4: the stream command for AHRSPos at 100 Hz.
    assert_eq!(&link.tx.lock().unwrap()[..], b"!Sp644E\r\n");
    // 100 packets a second for 2 s, the yaw turning clockwise 0 → 30° (navX clockwise
    // positive), read in 20 ms chunks, every 25th packet with a bad checksum.
    link.rx.lock().unwrap().extend(stream_response(100, 0x0002));
    let mut bad = 0;
    for i in 0..=200u32 {
        let mut p = ahrs_pos((i * 15) as i16, 0, NORMAL);
        if i % 25 == 24 {
            p[63] ^= 0x01;
            bad += 1;
        }
        link.rx.lock().unwrap().extend(p);
        if i % 2 == 0 {
            navx.service(Duration::from_millis(u64::from(i) * 10));
        }
    }
    let s = navx.state();
    // The last good packet is i = 200: 30.00° clockwise = −30° counter-clockwise.
    assert!((s.heading_ccw_deg.unwrap() + 30.0).abs() < 1e-9, "{s:?}");
    assert_eq!(s.yaw_cw_deg, Some(30.0));
    assert_eq!(s.bad_packets, bad);
    assert_eq!(s.updates, 201 - bad);
    let hz = s.update_hz.unwrap();
    // 8 of every 200 packets are bad: the good ones come at 96 Hz.
    assert!((hz - 96.0).abs() < 96.0 * 0.05, "{hz}");
    // 15°/s clockwise.
    assert!((s.rate_ccw_dps.unwrap() + 15.0).abs() < 1.0, "{s:?}");
    assert!(!s.calibrating());
    assert!(s.stream.unwrap().calibrated());
}

#[test]
fn over_a_pty_the_stream_decodes_and_an_unplug_disconnects() {
    let pair = PtyPair::open().unwrap();
    let path = pair.slave_path().to_path_buf();
    let (mut master, _) = pair.into_parts();
    let p = path.clone();
    let mut navx = Navx::open(
        NavxConfig::default(),
        Box::new(move || Ok(Box::new(Port::open(&p)?) as Box<dyn Link>)),
        &path.display().to_string(),
        Duration::ZERO,
    )
    .unwrap();
    // The stream command arrives at the "navX".
    let mut cmd = Vec::new();
    while cmd.len() < 9 {
        master.read_into(&mut cmd, Duration::from_secs(5)).unwrap();
    }
    assert_eq!(cmd, b"!Sp644E\r\n");
    master
        .write_all(&ahrs_pos(-4500, 0x2121, CALIBRATING))
        .unwrap();
    master.write_all(&ahrs_pos(-4500, 0, NORMAL)[..20]).unwrap();
    // Wait (real time) until the kernel hands the bytes over.
    let t0 = std::time::Instant::now();
    while navx.state().updates == 0 && t0.elapsed() < Duration::from_secs(5) {
        navx.service(Duration::from_millis(10));
    }
    let s = navx.state().clone();
    assert_eq!(s.updates, 1);
    assert_eq!(
        s.heading_ccw_deg,
        Some(45.0),
        "clockwise −45° is counter-clockwise +45°"
    );
    assert!(s.calibrating());
    // Unplugged: the master closes, the port hangs up.
    drop(master);
    let mut t = Duration::from_millis(20);
    while navx.state().connected && t < Duration::from_secs(5) {
        navx.service(t);
        t += Duration::from_millis(10);
    }
    let s = navx.state();
    assert!(!s.connected);
    assert!(s.error.as_deref().unwrap().contains("went away"), "{s:?}");
    // Trying again finds no port.
    navx.service(t + Duration::from_secs(2));
    assert!(!navx.state().connected);
    assert!(
        navx.state()
            .error
            .as_deref()
            .unwrap()
            .contains("no such port")
    );
}
