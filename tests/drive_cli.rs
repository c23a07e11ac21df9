//! `swerve drive` from the command line: headless on the simulator (no terminal here), the
//! disarmed check when stdout is not a terminal, exit codes and error messages.

use std::path::PathBuf;

use assert_cmd::Command;
use predicates::prelude::*;
use swerve_bringup::can::log::{Direction, LogRecord};

mod support;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn swerve() -> Command {
    let mut c = Command::cargo_bin("swerve").unwrap();
    c.current_dir(root())
        .env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE");
    c
}

#[test]
fn headless_square_on_the_sim_reports_json_and_odometry_matches_truth() {
    let out = swerve()
        .args([
            "drive",
            "--sim",
            "--profile",
            "profiles/a05annex-mk4-2022.toml",
            "--arm",
            "--script",
            "scripts/drive-square.txt",
            "--json",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["schema"], 1);
    assert_eq!(v["arms"], 1);
    assert!(v["fault"].is_null(), "{v}");
    assert!(v["armed_s"].as_f64().unwrap() > 8.0);
    assert!(v["heartbeats"].as_u64().unwrap() > 400);
    let pose: Vec<f64> = serde_json::from_value(v["pose"].clone()).unwrap();
    let truth: Vec<f64> = serde_json::from_value(v["sim_truth"].clone()).unwrap();
    let err = (pose[0] - truth[0]).hypot(pose[1] - truth[1]);
    assert!(err < 0.05, "odometry {pose:?} vs truth {truth:?}");
    // The script ends with a turn in place at 0.5 stick for 1.5 s.
    assert!(truth[2].abs() > 0.5, "{truth:?}");
}

#[test]
fn without_a_terminal_it_checks_the_robot_disarmed_and_says_how_to_drive() {
    swerve()
        .args([
            "drive",
            "--sim",
            "--profile",
            "profiles/a05annex-mk4-2022.toml",
        ])
        .assert()
        .success()
        .stderr(predicate::str::contains("not a terminal"))
        .stderr(predicate::str::contains("--arm --script FILE"))
        .stdout(predicate::str::contains("armed 0.0 s (0 arms)"))
        .stdout(predicate::str::contains(
            "sim truth: x +0.000 m, y +0.000 m",
        ));
}

#[test]
fn a_script_that_arms_does_nothing_without_arm() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.txt");
    std::fs::write(&script, "0 arm\n0.2 drive 1 0 0\n1 quit\n").unwrap();
    swerve()
        .args(["drive", "--sim", "--script"])
        .arg(&script)
        .assert()
        .success()
        .stderr(predicate::str::contains("--arm was not given"))
        .stdout(predicate::str::contains("(0 arms)"))
        .stdout(predicate::str::contains("sim truth: x +0.000 m"));
}

#[test]
fn a_roborio_on_the_bus_refuses_arming_with_exit_1() {
    swerve()
        .args([
            "drive",
            "--sim",
            "--scenario",
            "tests/scenarios/roborio_present.toml",
            "--arm",
            "--duration",
            "1.5",
        ])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("roboRIO"));
}

#[test]
fn usage_errors_exit_2_with_the_reason() {
    swerve()
        .args(["drive", "--sim", "--arm"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("needs --duration"));
    swerve()
        .args(["drive", "--sim", "--rate", "500"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("20–250 Hz"));
    swerve()
        .args(["drive", "--sim", "--max-speed", "1.5"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--max-speed"));
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("bad.txt");
    std::fs::write(&script, "0 arm\n1.0 drive 0.5 sideways 0\n").unwrap();
    swerve()
        .args(["drive", "--sim", "--arm", "--script"])
        .arg(&script)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("bad.txt:2:15:"));
}

#[test]
fn help_teaches_the_safety_model_and_the_script_format() {
    swerve()
        .args(["drive", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("EMERGENCY STOP"))
        .stdout(predicate::str::contains("Nothing moves without --arm"))
        .stdout(predicate::str::contains("drive 0.5 0 0"));
}

// ---- Every exit path of `drive`, with the exit status the README gives it: 0 when the session
// ended normally or by the operator's e-stop, 1 when a safety stop fired (stall, roboRIO, input
// lost, bus error, signal) or --arm could not arm, 2 when it could not run at all.

fn scenario(name: &str) -> String {
    root()
        .join("tests/scenarios")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

fn json_of(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(out)))
}

#[test]
fn an_estop_from_the_operator_ends_with_exit_0() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("estop.txt");
    std::fs::write(&script, "0.3 drive 0.5 0 0\n1.0 estop\n1.5 arm\n").unwrap();
    let out = swerve()
        .args(["drive", "--sim", "--arm", "--json", "--script"])
        .arg(&script)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["estop"], true, "{v}");
    assert_eq!(v["arms"], 1);
    assert_eq!(
        v["refused_arms"], 1,
        "re-arming after the e-stop is refused"
    );
    assert!(
        v["fault"].is_null(),
        "the operator's e-stop is not a fault: {v}"
    );
    assert_eq!(v["disarm_reason"], "e_stop");
}

#[test]
fn a_stalled_loop_is_a_safety_stop_with_exit_1() {
    let out = swerve()
        .args(["drive", "--sim", "--arm", "--duration", "3", "--json"])
        .args(["--scenario", &scenario("laptop_freeze")])
        .assert()
        .code(1)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["fault"], "stalled", "{v}");
    assert_eq!(v["arms"], 1);
    // Disarmed at the freeze (1.5 s in), not at the end.
    assert!(v["armed_s"].as_f64().unwrap() < 1.8, "{v}");
}

#[test]
fn the_adapter_unplugged_mid_drive_is_a_safety_stop_with_exit_1() {
    let assert = swerve()
        .args(["drive", "--sim", "--arm", "--duration", "5", "--json"])
        .args(["--scenario", &scenario("adapter_unplugged")])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("no such CAN interface"));
    let v = json_of(&assert.get_output().stdout);
    assert_eq!(v["fault"], "bus_error", "{v}");
    assert!(
        v["duration_s"].as_f64().unwrap() < 1.7,
        "ended at the unplug: {v}"
    );
    // The text report says what happened.
    swerve()
        .args(["drive", "--sim", "--arm", "--duration", "5"])
        .args(["--scenario", &scenario("adapter_unplugged")])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("safety stop: bus error"));
}

/// The seed profile with module MK4-02 (back right) never calibrated.
fn uncalibrated_profile(dir: &std::path::Path) -> std::path::PathBuf {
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
    path
}

#[test]
fn an_uncalibrated_module_refuses_arm_with_exit_1_and_nothing_moves() {
    let dir = tempfile::tempdir().unwrap();
    let profile = uncalibrated_profile(dir.path());
    swerve()
        .args(["drive", "--sim", "--arm", "--duration", "1", "--profile"])
        .arg(&profile)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("arming refused"))
        .stderr(predicate::str::contains("back_right (module MK4-02)"))
        .stdout(predicate::str::contains("(0 arms, 1 refused)"))
        .stdout(predicate::str::contains(
            "sim truth: x +0.000 m, y +0.000 m",
        ));
    // Disarmed (no --arm), the same profile is only a warning: exit 0.
    swerve()
        .args(["drive", "--sim", "--duration", "0.5", "--profile"])
        .arg(&profile)
        .assert()
        .code(0)
        .stderr(predicate::str::contains("no calibration for back_right"));
}

#[test]
fn a_profile_or_bus_that_cannot_be_opened_exits_2() {
    swerve()
        .args([
            "drive",
            "--profile",
            "/no/such/robot.toml",
            "--arm",
            "--duration",
            "1",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("/no/such/robot.toml"));
    swerve()
        .args([
            "drive",
            "--profile",
            "profiles/a05annex-mk4-2022.toml",
            "-i",
            "nosuchcan4",
        ])
        .args(["--arm", "--duration", "1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("nosuchcan4"));
}

/// Starts a long headless `swerve drive --sim --arm` with a recording, waits (at most a minute)
/// until its stderr says it is ARMED, sends `signal` (`-TERM`, `-HUP`), and returns its exit
/// status, stdout, stderr and the recording (read back by the project's log reader, and by
/// can-utils when installed).
fn signal_mid_drive(signal: &str) -> (Option<i32>, String, String, Vec<LogRecord>) {
    use std::io::{BufRead, BufReader, Read};
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("drive.log");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_swerve"))
        .current_dir(root())
        .env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .env_remove("SWERVE_QUIET")
        .args([
            "drive",
            "--sim",
            "--arm",
            "--duration",
            "100000",
            "--record",
        ])
        .arg(&log)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut seen = String::new();
        for line in BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            if line.contains("ARMED") {
                let _ = tx.send(());
            }
            seen.push_str(&line);
            seen.push('\n');
        }
        seen
    });
    let got = rx.recv_timeout(std::time::Duration::from_secs(60));
    let killed = std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let mut stdout = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    let status = child.wait().unwrap();
    let err = reader.join().unwrap();
    assert!(got.is_ok(), "never armed: {err}");
    let recs = support::read_recording(&log);
    if let Some(n) = support::can_utils_tx_frames(&log) {
        let ours = recs
            .iter()
            .filter(|r| r.direction == Some(Direction::Tx))
            .count();
        assert_eq!(n, ours, "log2asc reads every frame the tool sent");
    }
    (status.code(), stdout, err, recs)
}

#[test]
fn sigterm_mid_drive_disarms_sends_neutral_and_exits_1() {
    let (code, stdout, stderr, recs) = signal_mid_drive("-TERM");
    assert_eq!(code, Some(1), "{stdout}{stderr}");
    assert!(
        stdout.contains("safety stop: interrupted (Ctrl-C / SIGTERM)"),
        "{stdout}"
    );
    let beats = support::assert_ends_neutral(&recs, &[1, 2, 3, 4, 5, 6, 7, 8]);
    assert!(
        beats > 0,
        "it was armed: enabling heartbeats in the recording"
    );
}

#[test]
fn sighup_mid_drive_is_a_signal_too() {
    // A terminal closing (an ssh session dropping) sends SIGHUP.
    let (code, stdout, stderr, recs) = signal_mid_drive("-HUP");
    assert_eq!(code, Some(1), "{stdout}{stderr}");
    assert!(stdout.contains("safety stop: interrupted"), "{stdout}");
    support::assert_ends_neutral(&recs, &[1, 2, 3, 4, 5, 6, 7, 8]);
}

#[test]
fn a_roborio_appearing_while_armed_is_a_safety_stop_with_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("rio.toml");
    std::fs::write(
        &sc,
        "[[fault]]\nkind = \"roborio_present\"\nafter_ms = 1500\n",
    )
    .unwrap();
    let out = swerve()
        .args([
            "drive",
            "--sim",
            "--arm",
            "--duration",
            "3",
            "--json",
            "--scenario",
        ])
        .arg(&sc)
        .assert()
        .code(1)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["arms"], 1, "{v}");
    assert_eq!(v["fault"], "roborio", "{v}");
}

/// Issue 12: `swerve drive --sim --arm --script FILE` on the Kraken robot with
/// `talonfx/inverted_spin.toml`: `front_left`'s spin loop runs away, the drive disarms at once
/// and ends with exit 1, `fault: "runaway"`, and the report (`runaway`, the text summary) names
/// the corner and the fix.
#[test]
fn a_runaway_spin_loop_in_drive_is_a_safety_stop_with_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.txt");
    std::fs::write(&script, "0 arm\n0.3 drive 0.4 0.4 0\n3 quit\n").unwrap();
    let run = |json: bool| {
        let mut c = swerve();
        c.args(["drive", "--sim", "--arm", "--profile"])
            .arg(root().join("profiles/mk4i-kraken-pigeon2.toml"))
            .args(["--scenario", &scenario("talonfx/inverted_spin"), "--script"])
            .arg(&script);
        if json {
            c.arg("--json");
        }
        c.assert().code(1).get_output().stdout.clone()
    };
    let v = json_of(&run(true));
    assert_eq!(v["fault"], "runaway", "{v}");
    assert_eq!(v["arms"], 1, "{v}");
    let why = v["runaway"].as_str().unwrap_or_else(|| panic!("{v}"));
    assert!(why.starts_with("runaway at front_left"), "{why}");
    assert!(why.contains("spin_inverted"), "{why}");
    assert!(v["armed_s"].as_f64().unwrap() < 2.0, "{v}");
    let text = String::from_utf8(run(false)).unwrap();
    assert!(text.contains("safety stop: a spin loop ran away"), "{text}");
    assert!(text.contains("runaway at front_left"), "{text}");
}
