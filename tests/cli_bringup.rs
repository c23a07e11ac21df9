//! The bring-up commands as a user runs them: `swerve probe|identify|offsets|step|align|check
//! --sim`, in text and `--json`, with their exit statuses (0 good, 1 problems, 2 could not run).

use std::path::PathBuf;

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;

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
    swerve()
        .args(["probe", "--sim"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("front_left.spin"))
        .stdout(predicate::str::contains("every expected device is present"));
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
    assert_eq!(checks.len(), 1 + 4 + 4 + 4 + 1 + 1, "{v:#}");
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

    // Without --arm the motion checks are skipped and nothing fails.
    swerve()
        .args(["check", "--sim"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("skip  step"));

    // A plan selects checks; a bad plan is exit 2 with its location.
    let plan = dir.path().join("plan.toml");
    std::fs::write(&plan, "checks = [\"probe\"]\n[probe]\nlisten_s = 2.2\n").unwrap();
    let v = json(
        &swerve()
            .args(["check", "--sim", "--json", "--plan"])
            .arg(&plan)
            .assert()
            .code(0)
            .get_output()
            .stdout,
    );
    assert_eq!(v["checks"].as_array().unwrap().len(), 1);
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
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("probe.log");
    swerve()
        .args(["probe", "--sim", "--listen", "0.5", "--record"])
        .arg(&log)
        .assert()
        .code(0);
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() > 100, "{} lines", lines.len());
    // candump -l: "(secs.usecs) iface ID#DATA" and our direction marks.
    assert!(lines[0].starts_with('('), "{}", lines[0]);
    assert!(text.contains(" R"));
    // The firmware requests this tool sent are there, and never the roboRIO heartbeat.
    assert!(text.contains(" T"));
    assert!(!text.contains("01011840#"));
}

/// SIGTERM (what `kill` and CI runners send) in the middle of a step run: the command stops,
/// exits 2, and its last frames on the bus are neutral setpoints and an all-zero heartbeat.
#[test]
fn sigterm_mid_step_stops_with_neutral_frames() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("step.log");
    let child = std::process::Command::new(assert_cmd::cargo::cargo_bin("swerve"))
        .args(["step", "--sim", "--arm", "--step-time", "10"])
        .args(["--sequence", "0,90,-90,45,-45,0,90,-90,45,0", "--record"])
        .arg(&log)
        .env("SWERVE_QUIET", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("interrupted") || err.contains("stopped"),
        "{err}"
    );
    let text = std::fs::read_to_string(&log).unwrap();
    let sent: Vec<&str> = text.lines().filter(|l| l.ends_with(" T")).collect();
    let tail = &sent[sent.len().saturating_sub(9)..];
    // The last thing sent: the all-zero secondary heartbeat (no SPARK enabled)...
    assert!(
        tail.last().unwrap().contains("02052C80#0000000000000000"),
        "{tail:#?}"
    );
    // ...after a duty-cycle 0 setpoint to each of the eight SPARKs.
    let neutral = tail
        .iter()
        .filter(|l| l.contains(" 0205008") && l.contains("#00000000"))
        .count();
    assert_eq!(neutral, 8, "{tail:#?}");
}
