//! `swerve configure` and configuration before motion as a user runs them, against the built-in
//! simulated robot, whose SPARKs power up as REV ships them (or, with
//! `tests/scenarios/persisted_params.toml`, as earlier robot code left them). Exit statuses:
//! 0 good, 1 problems, 2 could not run.

use std::path::PathBuf;

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;

fn scenario(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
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

fn json_of(args: &[&str], code: i32) -> Value {
    let out = swerve()
        .args(args)
        .assert()
        .code(code)
        .get_output()
        .stdout
        .clone();
    serde_json::from_slice(&out)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out)))
}

/// The "done when": on the factory-fresh simulated robot a step without configuring
/// fails (the modules do not reach their targets), and with it passes.
#[test]
fn factory_fresh_step_fails_without_configure_and_passes_with_it() {
    let fresh = json_of(&["step", "--sim", "--arm", "--no-configure", "--json"], 1);
    assert_eq!(fresh["configuration"]["applied"], false);
    for c in fresh["corners"].as_array().unwrap() {
        assert_eq!(c["passed"], false, "{c}");
        let steps = c["steps"].as_array().unwrap();
        assert!(
            steps
                .iter()
                .any(|s| s["final_error_deg"].as_f64().unwrap().abs() > 10.0)
        );
    }
    let configured = json_of(&["step", "--sim", "--arm", "--json"], 0);
    assert_eq!(configured["configuration"]["applied"], true);
    assert!(configured["configuration"]["written"].as_u64().unwrap() > 0);
    assert!(
        configured["corners"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["passed"] == true)
    );
}

#[test]
fn configure_text_json_persist_and_usage() {
    swerve()
        .args(["configure", "--sim"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains(
            "front_left.spin (REV SPARK 8): OK, verified",
        ))
        .stdout(predicate::str::contains("P 0"))
        .stdout(predicate::str::contains("written, verified"))
        .stdout(predicate::str::contains("not persisted"));
    let v = json_of(&["configure", "--sim", "--persist", "--json"], 0);
    assert_eq!(v["schema"], 1);
    assert_eq!(v["persisted"], true);
    assert_eq!(v["dry_run"], false);
    assert!(v["duration_s"].is_number());
    let sparks = v["sparks"].as_array().unwrap();
    assert_eq!(sparks.len(), 8);
    for s in sparks {
        assert_eq!(s["ok"], true, "{s}");
        assert_eq!(s["persisted"], true, "{s}");
        for p in s["params"].as_array().unwrap() {
            for k in ["id", "name", "before", "wanted", "after", "status"] {
                assert!(p.get(k).is_some(), "{k} missing in {p}");
            }
            let st = p["status"].as_str().unwrap();
            assert!(st == "unchanged" || st == "written", "{p}");
        }
    }
    swerve()
        .args(["configure", "--sim", "--dry-run", "--persist"])
        .assert()
        .code(2);
}

/// The "done when" on a robot earlier robot code configured: probe exits 1 naming the
/// drift, `configure --dry-run --json` lists the changes (and writes nothing).
#[test]
fn persisted_params_probe_names_the_drift_and_dry_run_lists_the_changes() {
    let sc = scenario("persisted_params");
    swerve()
        .args(["probe", "--sim", "--scenario", &sc])
        .assert()
        .code(1)
        .stdout(predicate::str::contains(
            "Position Conversion Factor is 28.125",
        ))
        .stdout(predicate::str::contains("Inverted is true"))
        .stdout(predicate::str::contains("drift (5)"));
    let probe = json_of(&["probe", "--sim", "--json", "--scenario", &sc], 1);
    let fl = probe["devices"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["role"] == "front_left.spin")
        .unwrap();
    let drift = fl["config_drift"].as_array().unwrap();
    assert!(
        drift
            .iter()
            .any(|d| d["name"] == "Position Conversion Factor"
                && d["id"] == 112
                && d["value"] == 28.125
                && d["expected"] == 1.0)
    );
    let dry = json_of(
        &[
            "configure",
            "--sim",
            "--dry-run",
            "--json",
            "--scenario",
            &sc,
        ],
        1,
    );
    assert_eq!(dry["dry_run"], true);
    assert_eq!(dry["written"], 0);
    let fl = dry["sparks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["role"] == "front_left.spin" && c["id"] == 8)
        .unwrap();
    let inv = fl["params"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "Inverted")
        .unwrap();
    assert_eq!(inv["before"], true);
    assert_eq!(inv["wanted"], false);
    assert_eq!(inv["status"], "differs");
    assert!(inv["after"].is_null());
}

/// ...and step, check --arm and drive --arm --script behave exactly as on a clean robot.
#[test]
fn persisted_params_step_check_and_drive_behave_as_on_a_clean_robot() {
    let drifted = scenario("persisted_params");
    let clean = scenario("healthy");
    // The shipped seed profile: both scenarios play its recorded offsets (issue 18's baseline),
    // so every check can pass on the clean robot.
    let profile = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("profiles/a05annex-mk4-2022.toml")
        .display()
        .to_string();
    let step = |sc: &str| json_of(&["step", "--sim", "--arm", "--json", "--scenario", sc], 0);
    assert_eq!(step(&drifted)["corners"], step(&clean)["corners"]);
    let check = |sc: &str| {
        let v = json_of(
            &[
                "check",
                "--sim",
                "--arm",
                "--json",
                "--profile",
                &profile,
                "--scenario",
                sc,
            ],
            0,
        );
        v["checks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| (c["name"].clone(), c["status"].clone()))
            .collect::<Vec<_>>()
    };
    let (a, b) = (check(&drifted), check(&clean));
    assert_eq!(a, b);
    assert_eq!(a[0], (Value::from("configure"), Value::from("pass")));
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/drive-square.txt");
    let script = script.display().to_string();
    let drive = |sc: &str| {
        json_of(
            &[
                "drive",
                "--sim",
                "--arm",
                "--script",
                &script,
                "--json",
                "--scenario",
                sc,
            ],
            0,
        )
    };
    let (d, c) = (drive(&drifted), drive(&clean));
    assert_eq!(d["pose"], c["pose"]);
    assert_eq!(d["sim_truth"], c["sim_truth"]);
    assert_eq!(d["configuration"]["applied"], true);
    // Not configured, the same drifted robot fails its step.
    swerve()
        .args([
            "step",
            "--sim",
            "--arm",
            "--no-configure",
            "--scenario",
            &drifted,
        ])
        .assert()
        .code(1);
}

#[test]
fn no_configure_is_reported_by_check_and_drive() {
    let v = json_of(&["check", "--sim", "--arm", "--no-configure", "--json"], 1);
    let first = &v["checks"][0];
    assert_eq!(first["name"], "configure");
    assert_eq!(first["status"], "skip");
    assert!(first["detail"].as_str().unwrap().contains("--no-configure"));
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/drive-square.txt");
    let d = json_of(
        &[
            "drive",
            "--sim",
            "--arm",
            "--no-configure",
            "--script",
            &script.display().to_string(),
            "--json",
        ],
        0,
    );
    assert_eq!(d["configuration"]["applied"], false);
}

#[test]
fn configure_record_logs_the_parameter_frames() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("configure.log");
    swerve()
        .args(["configure", "--sim", "--persist", "--record"])
        .arg(&log)
        .assert()
        .code(0);
    let text = std::fs::read_to_string(&log).unwrap();
    // PARAMETER_WRITE to SPARK 8 (0x02053808) sent, its response received, the persist too.
    assert!(text.contains("02053808#") && text.contains(" T"), "{text}");
    assert!(text.contains("02053848#"), "PARAMETER_WRITE_RESPONSE");
    assert!(
        text.contains("0205FFC8#A33A"),
        "PERSIST_PARAMETERS, magic 15011"
    );
    // Configuring enables nothing.
    assert!(
        !text.contains("02052C80#"),
        "no heartbeat while configuring"
    );
}
