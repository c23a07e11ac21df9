//! The bring-up commands as a user runs them: `swerve probe|identify|offsets|step|align|check
//! --sim`, in text and `--json`, with their exit statuses (0 good, 1 problems, 2 could not run).

use std::path::PathBuf;

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;

mod support;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scenario(name: &str) -> String {
    root()
        .join("tests/scenarios")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

fn swerve() -> Command {
    let mut c = Command::cargo_bin("swerve").unwrap();
    c.env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .env("SWERVE_QUIET", "1");
    c
}

fn json(out: &[u8]) -> Value {
    serde_json::from_slice(out).unwrap_or_else(|e| {
        panic!("not JSON ({e}): {}", String::from_utf8_lossy(out));
    })
}

#[test]
fn probe_sim_text_and_json() {
    // The simulated SPARKs come as REV ships them: every device is there, and probe says the
    // motor controllers need configuring (no closed-loop sensor, no spin gain), exit 1.
    swerve()
        .args(["probe", "--sim"])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("front_left.spin"))
        .stdout(predicate::str::contains("every expected device is present"))
        .stdout(predicate::str::contains(
            "Closed Loop Control Sensor is 0 (none) (the tool expects 1 (main_encoder))",
        ))
        .stdout(predicate::str::contains("Run `swerve configure`"));
    let out = swerve()
        .args([
            "probe",
            "--sim",
            "--json",
            "--scenario",
            &scenario("missing"),
        ])
        .assert()
        .code(1)
        .get_output()
        .stdout
        .clone();
    let v = json(&out);
    assert_eq!(v["schema"], 1);
    let d = v["devices"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["role"] == "front_left.drive")
        .unwrap();
    assert_eq!(d["status"], "missing");
    assert_eq!(d["id"], 7);
    assert_eq!(v["roborio"], false);
}

#[test]
fn probe_sim_finds_duplicate_and_roborio() {
    let v = json(
        &swerve()
            .args([
                "probe",
                "--sim",
                "--json",
                "--scenario",
                &scenario("duplicate"),
            ])
            .assert()
            .code(1)
            .get_output()
            .stdout,
    );
    assert!(
        v["devices"]
            .as_array()
            .unwrap()
            .iter()
            .any(|d| d["status"] == "duplicate" && d["id"] == 7)
    );
    let v = json(
        &swerve()
            .args([
                "probe",
                "--sim",
                "--json",
                "--scenario",
                &scenario("roborio_present"),
            ])
            .assert()
            .code(1)
            .get_output()
            .stdout,
    );
    assert_eq!(v["roborio"], true);
}

#[test]
fn usage_and_config_errors_exit_2() {
    // No profile and no --sim.
    swerve()
        .args(["probe"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--profile"));
    // A profile that does not exist.
    swerve()
        .args(["probe", "--profile", "/nonexistent/robot.toml"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("/nonexistent/robot.toml"));
    // An interface that does not exist.
    swerve()
        .args([
            "probe",
            "--profile",
            &root()
                .join("profiles/a05annex-mk4-2022.toml")
                .display()
                .to_string(),
            "-i",
            "nosuchcan9",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("nosuchcan9"));
    // A bad scenario names its file.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "seed = 1\n[[fault]]\nkind = \"gremlins\"\n").unwrap();
    swerve()
        .args(["probe", "--sim", "--scenario", &bad.display().to_string()])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("bad.toml:3"));
    // --scenario without --sim.
    swerve()
        .args(["probe", "--scenario", &scenario("healthy")])
        .assert()
        .code(2);
}

#[test]
fn moving_commands_refuse_without_arm() {
    for cmd in ["step", "align"] {
        swerve()
            .args([cmd, "--sim"])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("--arm"));
    }
}

#[test]
fn offsets_sim_json_and_write_round_trip() {
    let out = swerve()
        .args(["offsets", "--sim", "--json", "--samples", "10"])
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json(&out);
    assert_eq!(v["schema"], 1);
    let corners = v["corners"].as_array().unwrap();
    assert_eq!(corners.len(), 4);
    for c in corners {
        for k in [
            "corner",
            "module",
            "offset_rotations",
            "offset_deg",
            "spread_deg",
            "samples",
            "warnings",
        ] {
            assert!(c.get(k).is_some(), "{k} missing in {c}");
        }
        assert_eq!(c["samples"], 10);
    }
    // --write into a copy of the profile: the healthy scenario's offsets land in the file.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot.toml");
    std::fs::copy(root().join("profiles/a05annex-mk4-2022.toml"), &path).unwrap();
    let p = path.display().to_string();
    swerve()
        .args(["offsets", "--sim", "--profile", &p])
        .args(["--scenario", &scenario("stale_offsets"), "--write"])
        .assert()
        .code(1) // the scenario's offsets differ from the profile's: warned, and written
        .stdout(predicate::str::contains("wrote 4 offsets"));
    assert!(dir.path().join("robot.toml.bak").exists());
    let written = swerve_bringup::profile::load(&path).unwrap().profile;
    let fl = written.corner("front_left").unwrap();
    let got = fl.calibration.offset_rotations().unwrap();
    // The scenario's true offset, to a CANcoder's 1/4096-rotation resolution.
    assert!((got - 0.137).abs() * 360.0 < 0.1, "{got}");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("# History entries are appended by `swerve offsets`"));
    // Measuring again with the written profile: no warnings, exit 0.
    swerve()
        .args(["offsets", "--sim", "--profile", &p])
        .args(["--scenario", &scenario("healthy")])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("not written"));
}

#[test]
fn step_sim_text_json_and_inverted_spin() {
    swerve()
        .args([
            "step",
            "--sim",
            "--arm",
            "front_left",
            "--sequence",
            "0,90,-90",
        ])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("front_left (MK4-04): PASS"));
    let v = json(
        &swerve()
            .args(["step", "--sim", "--arm", "--json"])
            .args(["--scenario", &scenario("inverted_spin")])
            .assert()
            .code(1)
            .get_output()
            .stdout,
    );
    let fl = v["corners"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["corner"] == "front_left")
        .unwrap();
    assert_eq!(fl["direction_ok"], false);
    assert_eq!(fl["passed"], false);
    swerve()
        .args(["step", "--sim", "--arm", "front_middle"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no corner `front_middle`"));
}

#[test]
fn align_and_identify_sim() {
    swerve()
        .args(["align", "--sim", "--arm"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("every wheel faces forward"));
    let v = json(
        &swerve()
            .args(["align", "--sim", "--arm", "--json"])
            .assert()
            .code(0)
            .get_output()
            .stdout,
    );
    assert_eq!(v["corners"].as_array().unwrap().len(), 4);
    swerve()
        .args(["identify", "front_left.spin", "--sim"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("REV SPARK 8"));
    let v = json(
        &swerve()
            .args(["identify", "3", "--sim", "--json"])
            .assert()
            .code(0)
            .get_output()
            .stdout,
    );
    assert_eq!(v["role"], "back_right.drive");
    swerve()
        .args(["identify", "front_left.wheel", "--sim"])
        .assert()
        .code(2);
}

#[test]
fn check_sim_json_junit_and_faults() {
    let dir = tempfile::tempdir().unwrap();
    let junit = dir.path().join("check.xml");
    let v = json(
        &swerve()
            .args(["check", "--sim", "--arm", "--json", "--junit"])
            .arg(&junit)
            .assert()
            .code(0)
            .get_output()
            .stdout,
    );
    assert_eq!(v["schema"], 1);
    let checks = v["checks"].as_array().unwrap();
    // The offsets rows compare nothing without --aligned: skipped, naming the flag.
    for c in checks {
        if c["name"].as_str().unwrap().starts_with("offsets.") {
            assert_eq!(c["status"], "skip", "{c}");
            assert!(c["detail"].as_str().unwrap().contains("--aligned"), "{c}");
        } else {
            assert_eq!(c["status"], "pass", "{c}");
        }
    }
    // Armed: configure first, then probe, 4 offsets, 4 wiring, 4 steps, 4 drive directions,
    // module order and gyro sign.
    assert_eq!(checks[0]["name"], "configure", "{v:#}");
    assert_eq!(checks.len(), 1 + 1 + 4 + 4 + 4 + 4 + 1 + 1, "{v:#}");
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(xml.contains("<testcase classname=\"swerve.check\" name=\"module_order\""));
    assert!(xml.contains("failures=\"0\""));

    // Swapped corners and an inverted drive fail, in text.
    swerve()
        .args([
            "check",
            "--sim",
            "--arm",
            "--scenario",
            &scenario("swapped_corners"),
        ])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("FAIL  module_order"));
    swerve()
        .args([
            "check",
            "--sim",
            "--arm",
            "--scenario",
            &scenario("inverted_drive"),
        ])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("FAIL  drive_direction.back_right"));

    // Without --arm the motion checks are skipped and nothing is configured, so the probe
    // check finds the factory-fresh SPARKs' drift.
    swerve()
        .args(["check", "--sim"])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("skip  step"))
        .stdout(predicate::str::contains("FAIL  probe"))
        .stdout(predicate::str::contains("swerve configure"));

    // A plan selects checks; a bad plan is exit 2 with its location.
    let plan = dir.path().join("plan.toml");
    std::fs::write(&plan, "checks = [\"probe\"]\n[probe]\nlisten_s = 2.2\n").unwrap();
    let v = json(
        &swerve()
            .args(["check", "--sim", "--json", "--plan"])
            .arg(&plan)
            .assert()
            .code(1)
            .get_output()
            .stdout,
    );
    assert_eq!(v["checks"].as_array().unwrap().len(), 1);
    assert_eq!(v["checks"][0]["name"], "probe");
    assert!(
        v["checks"][0]["detail"]
            .as_str()
            .unwrap()
            .contains("Closed Loop Control Sensor"),
        "{v}"
    );
    std::fs::write(&plan, "checks = [\"probe\"]\nlisten = 2\n").unwrap();
    swerve()
        .args(["check", "--sim", "--plan"])
        .arg(&plan)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("plan.toml:2:1"));
}

#[test]
fn record_writes_a_candump_log() {
    use swerve_bringup::can::log::Direction;
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("probe.log");
    swerve()
        .args(["probe", "--sim", "--listen", "0.5", "--record"])
        .arg(&log)
        .assert()
        .code(1); // the factory-fresh SPARKs' drift
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() > 100, "{} lines", lines.len());
    // candump -l: "(secs.usecs) iface ID#DATA" and our direction marks.
    assert!(lines[0].starts_with('('), "{}", lines[0]);
    assert!(text.contains(" R"));
    // The firmware requests this tool sent are there, and never the roboRIO heartbeat.
    assert!(text.contains(" T"));
    assert!(!text.contains("01011840#"));
    // Read back by the project's log reader, every line: what the tool sent is the firmware
    // request to each of the eight SPARKs (remote frames), and what it heard decodes.
    let recs = support::read_recording(&log);
    assert_eq!(recs.len(), lines.len());
    let sent: Vec<_> = recs
        .iter()
        .filter(|r| r.direction == Some(Direction::Tx))
        .filter_map(|r| r.frame().copied())
        .collect();
    let mut asked: Vec<u32> = sent
        .iter()
        .filter(|f| f.is_remote())
        .map(|f| f.id() & 0x3F)
        .collect();
    asked.sort_unstable();
    asked.dedup();
    assert_eq!(asked, [1, 2, 3, 4, 5, 6, 7, 8], "{sent:?}");
    let heard = recs
        .iter()
        .filter(|r| r.direction == Some(Direction::Rx))
        .filter_map(|r| r.frame())
        .filter(|f| swerve_bringup::devices::describe(f).known)
        .count();
    assert!(heard > 100, "{heard} known frames heard");
    // And by can-utils: every transmitted frame is there for log2asc too.
    if let Some(n) = support::can_utils_tx_frames(&log) {
        assert_eq!(n, sent.len());
    }
}

/// Starts `swerve ARGS --record LOG` with progress lines on, waits (at most a minute) until its
/// stderr says it is ARMED, sends `signal`, and returns its exit status, stderr and recording.
fn signal_when_armed(
    args: &[&str],
    signal: &str,
) -> (Option<i32>, String, Vec<swerve_bringup::can::LogRecord>) {
    use std::io::{BufRead, BufReader};
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.log");
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("swerve"))
        .args(args)
        .arg("--record")
        .arg(&log)
        .env_remove("SWERVE_QUIET")
        .env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut seen = String::new();
        for line in BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            if line == "ARMED" {
                let _ = tx.send(());
            }
            seen.push_str(&line);
            seen.push('\n');
        }
        seen
    });
    let armed = rx.recv_timeout(std::time::Duration::from_secs(60));
    let killed = std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    let err = reader.join().unwrap();
    assert!(armed.is_ok(), "{args:?} never armed: {err}");
    (status.code(), err, support::read_recording(&log))
}

/// SIGTERM (what `kill` and CI runners send) in the middle of each moving procedure: it stops,
/// exits 2 (it could not finish), and its last frames on the bus are neutral setpoints and an
/// all-zero heartbeat.
#[test]
fn sigterm_mid_motion_stops_with_neutral_frames_and_exit_2() {
    let plan = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(
        plan.path(),
        "checks = [\"step\"]\n[step]\nsequence_deg = [0, 90, -90, 45, -45, 0, 90, -90, 45, 0, \
         90, -90, 45, -45, 0, 90, -90, 45, 0]\n",
    )
    .unwrap();
    let plan = plan.path().display().to_string();
    let runs: [&[&str]; 3] = [
        &[
            "step",
            "--sim",
            "--arm",
            "--step-time",
            "10",
            "--sequence",
            "0,90,-90,45,-45,0,90,-90,45,0",
        ],
        &["align", "--sim", "--arm", "--hold", "60"],
        &["check", "--sim", "--arm", "--plan", &plan],
    ];
    for args in runs {
        let (code, err, recs) = signal_when_armed(args, "-TERM");
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(
            err.contains("interrupted") || err.contains("stopped"),
            "{args:?}: {err}"
        );
        support::assert_ends_neutral(&recs, &[1, 2, 3, 4, 5, 6, 7, 8]);
    }
}

/// The seed profile with module MK4-02 (back right) never calibrated.
fn uncalibrated_profile(dir: &std::path::Path) -> String {
    let text = std::fs::read_to_string(root().join("profiles/a05annex-mk4-2022.toml"))
        .unwrap()
        .replace(
            "[modules.\"MK4-02\"]\noffset_rotations = 0.6211\n",
            "[modules.\"MK4-02\"]\n",
        )
        .replace(
            "[[modules.\"MK4-02\".history]]\nat = 2026-12-12T10:02:00Z\noffset_rotations = \
             0.6211\nspread_deg = 0.05\ncorner = \"back_right\"\n",
            "",
        );
    assert!(!text.contains("0.6211"), "the fixture edit must apply");
    let path = dir.join("uncalibrated.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// `step` and `align` cannot run (exit 2) on an uncalibrated module, with a roboRIO on the bus,
/// when the loop stalls, or when the adapter is unplugged mid-run; each says why.
#[test]
fn step_and_align_exit_2_on_every_stop_they_did_not_ask_for() {
    let dir = tempfile::tempdir().unwrap();
    let uncal = uncalibrated_profile(dir.path());
    for cmd in [
        &["step", "--sim", "--arm"][..],
        &["align", "--sim", "--arm", "--hold", "5"],
    ] {
        let cases: [(&[&str], &str); 4] = [
            (
                &["--profile", &uncal],
                "back_right: module MK4-02 has no offset yet",
            ),
            (
                &["--scenario", &scenario("roborio_present")],
                "roboRIO heartbeat",
            ),
            (
                &["--scenario", &scenario("laptop_freeze")],
                "control loop stalled",
            ),
            (
                &["--scenario", &scenario("adapter_unplugged")],
                "no such CAN interface",
            ),
        ];
        for (extra, says) in cases {
            swerve()
                .args(cmd)
                .args(extra)
                .assert()
                .code(2)
                .stderr(predicate::str::contains(says))
                .stdout(predicate::str::is_empty());
        }
    }
}

/// `check --arm`: a robot problem (an uncalibrated module, a roboRIO) is a failed check (exit 1);
/// a stop that says nothing about the robot (a stalled loop, an unplugged adapter) is exit 2.
#[test]
fn check_tells_robot_problems_from_a_run_that_could_not_finish() {
    let dir = tempfile::tempdir().unwrap();
    let uncal = uncalibrated_profile(dir.path());
    let v = json(
        &swerve()
            .args(["check", "--sim", "--arm", "--json", "--profile", &uncal])
            .assert()
            .code(1)
            .get_output()
            .stdout,
    );
    let failed: Vec<&str> = v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["status"] == "fail")
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert!(failed.contains(&"offsets.back_right"), "{v:#}");
    assert!(failed.contains(&"step"), "{v:#}");
    swerve()
        .args([
            "check",
            "--sim",
            "--arm",
            "--scenario",
            &scenario("roborio_present"),
        ])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("FAIL  probe"))
        .stdout(predicate::str::contains("skip  step"));
    // Mid-way through the step test (after probe's listening and the offsets).
    for (kind, says) in [
        (
            "kind = \"laptop_freeze\"\nafter_ms = 4500\nms = 150",
            "control loop stalled",
        ),
        (
            "kind = \"adapter_unplugged\"\nafter_ms = 4500",
            "no such CAN interface",
        ),
    ] {
        let sc = dir.path().join("link.toml");
        std::fs::write(&sc, format!("[[fault]]\n{kind}\n")).unwrap();
        swerve()
            .args(["check", "--sim", "--arm", "--scenario"])
            .arg(&sc)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(says));
    }
}

/// `offsets` with an encoder that never answers could not measure that corner: exit 2, naming
/// it, and nothing written even with --write.
#[test]
fn offsets_with_a_silent_encoder_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("missing.toml");
    std::fs::write(
        &sc,
        "[[fault]]\nkind = \"missing\"\ndevice = \"encoder:front_left\"\n",
    )
    .unwrap();
    let path = dir.path().join("robot.toml");
    std::fs::copy(root().join("profiles/a05annex-mk4-2022.toml"), &path).unwrap();
    let before = std::fs::read(&path).unwrap();
    swerve()
        .args(["offsets", "--sim", "--write", "--profile"])
        .arg(&path)
        .arg("--scenario")
        .arg(&sc)
        .assert()
        .code(2)
        .stdout(predicate::str::contains("error: front_left"))
        .stdout(predicate::str::contains("nothing written"));
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert!(!dir.path().join("robot.toml.bak").exists());
}
