//! `swerve dump` end to end over a small generated candump log.

use std::fmt::Write as _;

use assert_cmd::Command;
use predicates::prelude::*;
use swerve_bringup::devices::rev::{EncoderStatus, SparkMessage, Status0};

fn swerve() -> Command {
    Command::cargo_bin("swerve").unwrap()
}

/// 2 s of a small robot: SPARK #1 and #2 `STATUS_0` every 10 ms, SPARK #2 `STATUS_5` every 20 ms,
/// a roboRIO heartbeat every 20 ms, a CTRE `CANcoder` #20, one unknown ID and one short frame.
fn log() -> String {
    let mut s = String::new();
    let t0 = 1_700_000_000_000_000u64; // µs
    let line = |s: &mut String, us: u64, frame: &str| {
        let t = t0 + us;
        let _ = writeln!(s, "({}.{:06}) can0 {frame}", t / 1_000_000, t % 1_000_000);
    };
    let st0 = |dev: u8| {
        SparkMessage::Status0(Status0 {
            voltage: 12.0,
            current: 1.5,
            motor_temperature: 30,
            ..Status0::default()
        })
        .encode(dev)
        .unwrap()
        .to_string()
    };
    let st5 = SparkMessage::Status5(EncoderStatus {
        velocity: 0.0,
        position: 0.25,
    })
    .encode(2)
    .unwrap()
    .to_string();
    for i in 0..200u64 {
        let us = i * 10_000;
        line(&mut s, us, &st0(1));
        line(&mut s, us + 100, &st0(2));
        if i % 2 == 0 {
            line(&mut s, us + 200, &st5);
            line(&mut s, us + 300, "01011840#0000000012000000");
            line(&mut s, us + 400, "07041414#0011223344556677");
        }
    }
    line(&mut s, 2_000_000, "0A080001#0102");
    line(&mut s, 2_000_100, "0205B801#0011");
    s
}

fn log_file() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot.log");
    std::fs::write(&path, log()).unwrap();
    (dir, path)
}

#[test]
fn text_dump_names_devices_frames_and_units() {
    let (_d, path) = log_file();
    let out = swerve()
        .args(["dump", "--log"])
        .arg(&path)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let out = String::from_utf8(out).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 200 * 2 + 100 * 3 + 2);
    assert!(
        lines[0].starts_with("    0.000000  REV SPARK #1"),
        "{}",
        lines[0]
    );
    assert!(
        lines[0].contains("STATUS_0")
            && lines[0].contains("VOLTAGE=12 V")
            && lines[0].contains("CURRENT=1.5")
    );
    assert!(
        out.contains("roboRIO")
            && out.contains("rio_heartbeat")
            && out.contains("system_watchdog=1")
    );
    assert!(out.contains("CTRE encoder #20"), "CANcoder named");
    assert!(out.contains("STATUS_5") && out.contains("DUTY_CYCLE_ENCODER_POSITION=0.25"));
    let last = lines.last().unwrap();
    assert!(
        last.contains("STATUS_0") && last.contains("expected 8 data bytes"),
        "{last}"
    );
}

#[test]
fn json_dump_is_one_object_per_line() {
    let (_d, path) = log_file();
    let out = swerve()
        .args(["dump", "--json", "--log"])
        .arg(&path)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let mut n = 0;
    let mut status5 = 0;
    for line in String::from_utf8(out).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert!(v["device"].is_string() && v["frame"].is_string() && v["t"].is_number());
        if v["frame"] == "STATUS_5" {
            assert_eq!(v["signals"]["DUTY_CYCLE_ENCODER_POSITION"], 0.25);
            status5 += 1;
        }
        n += 1;
    }
    assert_eq!(n, 702);
    assert_eq!(status5, 100, "SPARK #2 STATUS_5 every 20 ms for 2 s");
}

#[test]
fn filters_by_device_and_frame() {
    let (_d, path) = log_file();
    let out = swerve()
        .args([
            "dump", "--device", "SPARK #2", "--frame", "status_5", "--log",
        ])
        .arg(&path)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let out = String::from_utf8(out).unwrap();
    assert_eq!(out.lines().count(), 100);
    assert!(
        out.lines()
            .all(|l| l.contains("REV SPARK #2") && l.contains("STATUS_5"))
    );
    swerve()
        .args(["dump", "--device", "roborio", "--count", "3", "--log"])
        .arg(&path)
        .assert()
        .success()
        .stdout(predicate::function(|s: &str| {
            s.lines().count() == 3 && s.lines().all(|l| l.contains("roboRIO"))
        }));
}

#[test]
fn stats_give_rates_unknowns_and_bus_load() {
    let (_d, path) = log_file();
    swerve()
        .args(["dump", "--stats", "--log"])
        .arg(&path)
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "bus load at 1 Mbit/s, worst-case bit stuffing",
        ))
        .stdout(predicate::str::contains("REV SPARK #1"))
        .stdout(predicate::str::contains(
            "unknown frames: 1 (1 distinct IDs)",
        ))
        .stdout(predicate::str::contains("decode errors: 1"));
    let out = swerve()
        .args(["dump", "--stats", "--json", "--log"])
        .arg(&path)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["frames"], 702);
    let dev = |name: &str| {
        v["devices"]
            .as_array()
            .unwrap()
            .iter()
            .find(|d| d["device"] == name)
            .unwrap()
            .clone()
    };
    // 200 frames + the short one, over 2.0001 s.
    assert!((dev("REV SPARK #1")["rate_hz"].as_f64().unwrap() - 201.0 / 2.0001).abs() < 1e-6);
    assert!((dev("roboRIO")["rate_hz"].as_f64().unwrap() - 100.0 / 2.0001).abs() < 1e-6);
    let load = v["bus_load"]["average"].as_f64().unwrap();
    // 700 8-byte extended frames (160 bits) + 2 short ones (100 bits each) over 2.0001 s.
    let want = (700.0 * 160.0 + 2.0 * 100.0) / (2.0001 * 1e6);
    assert!((load - want).abs() < 1e-9, "{load} vs {want}");
}

#[test]
fn reads_stdin() {
    swerve()
        .args(["dump", "--log", "-", "--device", "ctre"])
        .write_stdin(log())
        .assert()
        .success()
        .stdout(predicate::function(|s: &str| s.lines().count() == 100));
}

#[test]
fn bad_input_fails_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.log");
    std::fs::write(
        &path,
        "(1700000000.000000) can0 0205B801#00\n(1700000000.0) can0 nonsense\n",
    )
    .unwrap();
    swerve()
        .args(["dump", "--log"])
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("bad.log:2:"));
    swerve()
        .args(["dump", "--log", "/no/such/file.log"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("/no/such/file.log"));
    swerve()
        .arg("dump")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--log"));
    swerve()
        .args(["dump", "-i", "can0", "--log", "x"])
        .assert()
        .code(2);
}

#[test]
fn live_capture_on_a_missing_interface_says_so() {
    // This machine has no CAN support in the kernel, and no interface of this name anywhere.
    swerve()
        .args(["dump", "-i", "nosuchcan7", "--duration", "0.1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("nosuchcan7"));
}
