//! The gyro end to end, from the command line: `swerve gyro` against a navX stream on a
//! pseudo-terminal built by hand from GYRO.md; `drive`, `check`, `probe` and `gyro` on the
//! simulated seed robot, whose navX speaks the real protocol on a pty (and its faults:
//! unplugged, calibrating, corrupt); `--expect-turn` naming `gyro.yaw_inverted`; `--record`'s
//! navX log; the profile's `[gyro] port`.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use assert_cmd::Command;

mod support;
use support::navx_bytes::{NORMAL, ahrs_pos, stream_response, with_bad_checksum};
use swerve_bringup::devices::navx::{Decoder, Message};
use swerve_bringup::serial::pty::PtyPair;
use swerve_bringup::serial::{Direction, parse_record_line};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn swerve() -> Command {
    let mut c = Command::cargo_bin("swerve").unwrap();
    c.current_dir(root())
        .env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .env("SWERVE_QUIET", "1");
    c
}

/// The seed profile with its `[gyro]` table's first line replaced by `gyro` (the rest kept).
fn seed_profile_with(dir: &Path, gyro: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("profiles/a05annex-mk4-2022.toml")).unwrap();
    let old = "kind = \"navx\"                # navX is not on CAN (SPI/USB), so it has no id";
    assert!(text.contains(old), "the seed profile's gyro line moved");
    let p = dir.join("robot.toml");
    std::fs::write(&p, text.replace(old, gyro)).unwrap();
    p
}

/// A scenario with only `fault` (no true offsets: the robot is built as the profile says).
fn scenario(dir: &Path, name: &str, fault: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, format!("seed = 3\n[[fault]]\n{fault}\n")).unwrap();
    p
}

fn json(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(out)))
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `swerve ARGS`, which must exit `code`; its standard output as JSON.
fn swerve_json(args: &[&str], code: i32) -> serde_json::Value {
    let out = swerve()
        .args(args)
        .assert()
        .code(code)
        .get_output()
        .stdout
        .clone();
    json(&out)
}

/// The check named `name` of a `check --json` report.
fn check_named(v: &serde_json::Value, name: &str) -> serde_json::Value {
    v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no check {name}: {v}"))
        .clone()
}

#[test]
fn gyro_json_on_a_pty_reports_the_streams_heading_rate_and_bad_packets() {
    let pair = PtyPair::open().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let profile = seed_profile_with(
        dir.path(),
        &format!(
            "kind = \"navx\"\nport = \"{}\"",
            pair.slave_path().display()
        ),
    );
    let (mut master, _) = pair.into_parts();
    let stop = Arc::new(AtomicBool::new(false));
    // The "navX": once the port is open, an unsolicited stream response, then AHRSPos at
    // 100 Hz on absolute deadlines, yaw 30.00° (clockwise positive), every 20th packet with a
    // bad checksum.
    let writer = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            while !master.has_reader() && !stop.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(2));
            }
            master.write_all(&stream_response(100, 0x0002)).unwrap();
            let start = Instant::now();
            let mut k: u32 = 0;
            let mut commands = Vec::new();
            while !stop.load(Ordering::SeqCst) {
                let due = start + Duration::from_millis(10) * k;
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                let p = ahrs_pos(3000, 0, NORMAL);
                let p = if k % 20 == 19 {
                    with_bad_checksum(p)
                } else {
                    p
                };
                if master.write_all(&p).is_err() {
                    break;
                }
                let _ = master.read_into(&mut commands, Duration::ZERO);
                k += 1;
            }
            commands
        })
    };
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(["gyro", "--profile"])
        .arg(&profile)
        .args(["--json", "--duration", "2"])
        .env("SWERVE_QUIET", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = child.wait_with_output().unwrap();
    stop.store(true, Ordering::SeqCst);
    let commands = writer.join().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out.stdout);
    assert_eq!(v["schema"], 1);
    assert_eq!(v["kind"], "navx");
    assert_eq!(v["status"], "ok");
    // Clockwise 30.00° on the navX is −30.00° counter-clockwise.
    // (To the radians and back: exact but for the last bit.)
    let deg = |k: &str| v[k].as_f64().unwrap();
    assert!((deg("heading_deg") + 30.0).abs() < 1e-9, "{v}");
    assert!((deg("min_deg") + 30.0).abs() < 1e-9, "{v}");
    assert!((deg("max_deg") + 30.0).abs() < 1e-9, "{v}");
    // 19 good packets in 20 at 100 Hz: 95 Hz.
    let hz = v["rate_hz"].as_f64().unwrap();
    assert!((hz - 95.0).abs() <= 95.0 * 0.05, "rate {hz} Hz: {v}");
    // About 2 s × 100 Hz / 20 bad checksums.
    let bad = v["bad_packets"].as_u64().unwrap();
    assert!((8..=12).contains(&bad), "{bad} bad packets: {v}");
    let samples = v["samples"].as_u64().unwrap();
    assert!((170..=200).contains(&samples), "{samples} samples: {v}");
    // The tool asked for AHRSPos at 100 Hz (GYRO.md §1.4) before anything else.
    assert!(commands.starts_with(b"!Sp644E\r\n"), "{commands:?}");
}

#[test]
fn drive_on_the_simulated_seed_robot_is_field_relative_through_the_navx_pty() {
    let run = || {
        swerve()
            .args([
                "drive",
                "--sim",
                "--arm",
                "--script",
                "scripts/drive-square.txt",
                "--json",
            ])
            .assert()
            .success()
            .get_output()
            .stdout
            .clone()
    };
    let out = run();
    let v = json(&out);
    assert_eq!(v["field_relative"], true, "{v}");
    assert_eq!(v["gyro"]["kind"], "navx");
    assert_eq!(v["gyro"]["state"], "ok");
    assert_eq!(v["gyro"]["bad_packets"], 0);
    assert!(v["gyro"]["samples"].as_u64().unwrap() > 500, "{v}");
    let events = v["events"].to_string();
    assert!(!events.contains("robot-relative"), "{events}");
    // Odometry's heading comes from the navX: it follows the simulator's true heading.
    let pose: Vec<f64> = serde_json::from_value(v["pose"].clone()).unwrap();
    let truth: Vec<f64> = serde_json::from_value(v["sim_truth"].clone()).unwrap();
    assert!(truth[2].abs() > 0.5, "{truth:?}");
    assert!(
        (pose[2] - truth[2]).sin().abs() < 1f64.to_radians().sin(),
        "{pose:?} vs {truth:?}"
    );
    // The pty path is deterministic: the same run gives the same report, byte for byte.
    assert_eq!(run(), out);
}

#[test]
fn check_arm_runs_the_gyro_checks_through_the_navx() {
    let v = swerve_json(&["check", "--sim", "--arm", "--json"], 0);
    let find = |n: &str| check_named(&v, n);
    let g = find("gyro_sign");
    assert_eq!(g["status"], "pass", "{g}");
    for c in ["front_left", "front_right", "back_left", "back_right"] {
        let d = find(&format!("drive_direction.{c}"));
        assert_eq!(d["status"], "pass", "{d}");
        assert!(d["detail"].as_str().unwrap().contains("as expected"), "{d}");
    }
}

#[test]
fn an_unplugged_navx_drops_drive_to_robot_relative_with_a_notice_and_fails_gyro_sign() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(
        dir.path(),
        "unplug",
        "kind = \"navx_unplugged\"\nafter_ms = 1500",
    );
    let script = dir.path().join("s.txt");
    std::fs::write(&script, "0.3 drive 0.5 0 0.2\n3.0 stop\n3.5 quit\n").unwrap();
    let v = swerve_json(
        &[
            "drive",
            "--sim",
            "--arm",
            "--json",
            "--scenario",
            path(&sc),
            "--script",
            path(&script),
        ],
        0,
    );
    assert_eq!(v["field_relative"], false, "{v}");
    assert!(
        v["fault"].is_null(),
        "losing the gyro is not a safety stop: {v}"
    );
    assert_eq!(v["gyro"]["state"], "disconnected");
    let lost: Vec<&str> = v["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|e| e.as_str())
        .filter(|e| e.contains("gyro lost"))
        .collect();
    assert_eq!(lost.len(), 1, "said once: {v}");
    assert!(lost[0].contains("ROBOT-RELATIVE"), "{lost:?}");
    let t: f64 = lost[0].split(' ').next().unwrap().parse().unwrap();
    assert!((1.5..1.7).contains(&t), "noticed at {t} s: {lost:?}");

    let v = swerve_json(
        &["check", "--sim", "--arm", "--json", "--scenario", path(&sc)],
        1,
    );
    let g = check_named(&v, "gyro_sign");
    assert_eq!(g["status"], "fail", "{g}");
    assert!(
        g["detail"].as_str().unwrap().contains("disconnected"),
        "{g}"
    );
}

#[test]
fn a_calibrating_navx_is_waited_for_by_check_and_refused_when_it_never_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let gyro_sign = |sc: &Path, code: i32| {
        let out = swerve()
            .args(["check", "--sim", "--arm", "--json", "--scenario"])
            .arg(sc)
            .assert()
            .code(code)
            .get_output()
            .stdout
            .clone();
        let v = json(&out);
        check_named(&v, "gyro_sign")
    };
    let short = scenario(
        dir.path(),
        "short",
        "kind = \"navx_calibrating\"\nms = 3000",
    );
    assert_eq!(gyro_sign(&short, 0)["status"], "pass");
    let long = scenario(
        dir.path(),
        "long",
        "kind = \"navx_calibrating\"\nms = 60000",
    );
    let g = gyro_sign(&long, 1);
    assert_eq!(g["status"], "fail", "{g}");
    assert!(g["detail"].as_str().unwrap().contains("calibrating"), "{g}");
    // drive starts robot-relative and says why.
    let v = swerve_json(
        &[
            "drive",
            "--sim",
            "--arm",
            "--duration",
            "1",
            "--json",
            "--scenario",
            path(&long),
        ],
        0,
    );
    assert_eq!(v["field_relative"], false);
    let events = v["events"].to_string();
    assert!(
        events.contains("no usable gyro heading") && events.contains("calibrating"),
        "{events}"
    );
}

#[test]
fn corrupt_navx_packets_are_counted_and_probe_flags_them() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenario(
        dir.path(),
        "corrupt",
        "kind = \"navx_corrupt\"\nfraction = 0.2",
    );
    let v = swerve_json(
        &[
            "gyro",
            "--sim",
            "--json",
            "--duration",
            "2",
            "--scenario",
            path(&sc),
        ],
        0,
    );
    let bad = v["bad_packets"].as_u64().unwrap();
    let good = v["samples"].as_u64().unwrap();
    // One in five of about 200.
    assert!((25..=60).contains(&bad), "{v}");
    assert!(good + bad >= 190 && good + bad <= 205, "{v}");
    assert_eq!(v["status"], "ok");
    let v = swerve_json(&["probe", "--sim", "--json", "--scenario", path(&sc)], 1);
    assert!(v["problems"].to_string().contains("bad packets"), "{v}");
}

#[test]
fn expect_turn_passes_and_names_yaw_inverted_when_the_gyro_counts_backwards() {
    let v = swerve_json(&["gyro", "--sim", "--expect-turn", "90", "--json"], 0);
    assert_eq!(v["expect_turn"]["passed"], true, "{v}");
    assert!((v["expect_turn"]["measured_deg"].as_f64().unwrap() - 90.0).abs() < 0.1);
    let dir = tempfile::tempdir().unwrap();
    let p = seed_profile_with(dir.path(), "kind = \"navx\"\nyaw_inverted = true");
    let v = swerve_json(
        &[
            "gyro",
            "--sim",
            "--expect-turn",
            "90",
            "--json",
            "--profile",
            path(&p),
        ],
        1,
    );
    assert_eq!(v["expect_turn"]["passed"], false, "{v}");
    let problem = v["expect_turn"]["problem"].as_str().unwrap();
    assert!(problem.contains("gyro.yaw_inverted = false"), "{problem}");
}

#[test]
fn record_writes_the_navx_stream_beside_the_candump_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("session.log");
    let v = swerve_json(
        &[
            "gyro",
            "--sim",
            "--json",
            "--duration",
            "1",
            "--record",
            path(&log),
        ],
        0,
    );
    let text = std::fs::read_to_string(dir.path().join("session.log.navx")).unwrap();
    let (mut rx, mut tx) = (Vec::new(), Vec::new());
    for line in text.lines() {
        if let Some(l) = parse_record_line(line).unwrap() {
            match l.direction {
                Direction::Rx => rx.extend(l.bytes),
                Direction::Tx => tx.extend(l.bytes),
            }
        }
    }
    assert!(tx.starts_with(b"!Sp644E\r\n"), "{tx:?}");
    // Decoded later, the recording holds every update the live run counted.
    let msgs = Decoder::new().push(&rx);
    let updates = msgs.iter().filter(|m| m.yaw_deg().is_some()).count() as u64;
    assert!(
        updates >= v["samples"].as_u64().unwrap(),
        "{updates} vs {v}"
    );
    assert!(msgs.iter().any(|m| matches!(m, Message::StreamResponse(_))));
    assert!(
        std::fs::metadata(&log).unwrap().len() > 0,
        "the candump log too"
    );
}

#[test]
fn gyro_without_its_port_says_what_to_do_and_needs_no_can() {
    let dir = tempfile::tempdir().unwrap();
    let p = seed_profile_with(
        dir.path(),
        "kind = \"navx\"\nport = \"/dev/ttyACM-not-here\"",
    );
    let v = swerve_json(
        &["gyro", "--json", "--duration", "0.5", "--profile", path(&p)],
        1,
    );
    assert_eq!(v["status"], "disconnected", "{v}");
    let d = v["detail"].as_str().unwrap();
    assert!(
        d.contains("/dev/ttyACM-not-here") && d.contains("no such port"),
        "{d}"
    );
}

#[test]
fn the_profiles_gyro_port_is_validated_with_file_line_col() {
    let dir = tempfile::tempdir().unwrap();
    let bad = seed_profile_with(dir.path(), "kind = \"navx\"\nport = \"\"");
    let out = swerve()
        .args(["profile", "check"])
        .arg(&bad)
        .assert()
        .code(2)
        .get_output()
        .clone();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("robot.toml:38:8"), "{text}");
    assert!(text.contains("gyro.port"), "{text}");
    let mut f = std::fs::File::create(dir.path().join("robot.toml")).unwrap();
    let text = std::fs::read_to_string(root().join("profiles/redux-mk4i-example.toml")).unwrap();
    let text = text.replace("id = 1 ", "port = \"/dev/ttyACM0\"\nid = 1 ");
    f.write_all(text.as_bytes()).unwrap();
    drop(f);
    let out = swerve()
        .args(["profile", "check"])
        .arg(dir.path().join("robot.toml"))
        .assert()
        .code(2)
        .get_output()
        .clone();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("a canandgyro gyro has no serial port"),
        "{text}"
    );
    assert!(text.contains("robot.toml:30:"), "{text}");
}
