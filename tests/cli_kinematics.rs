//! `swerve kinematics ik|fk` from the outside (`assert_cmd`): text, JSON, and bad arguments.

#![allow(clippy::float_cmp)] // exact values (0, a held reading) are what these tests assert

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;

const SEED_ROBOT: [&str; 8] = [
    "--module",
    "0.287,0.2885",
    "--module",
    "0.287,-0.2885",
    "--module",
    "-0.287,0.2885",
    "--module",
    "-0.287,-0.2885",
];

fn swerve() -> Command {
    Command::cargo_bin("swerve").unwrap()
}

fn json_of(args: &[&str]) -> Value {
    let out = swerve().args(args).arg("--json").assert().success();
    serde_json::from_slice(&out.get_output().stdout).expect("one JSON object on stdout")
}

#[track_caller]
fn close(v: &Value, expected: f64, tol: f64) {
    let a = v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"));
    assert!(
        (a - expected).abs() <= tol,
        "expected {expected} ± {tol}, got {a}"
    );
}

#[test]
fn readme_main_job_command_works_as_written() {
    // The README's command, argument for argument.
    swerve()
        .args("kinematics ik --vx 1 --vy 0.5 --omega 1".split(' '))
        .args(SEED_ROBOT)
        .assert()
        .success()
        .stdout(predicate::str::contains("m1"))
        .stdout(predicate::str::contains("1.0609"))
        .stdout(predicate::str::contains("47.884"))
        .stdout(predicate::str::contains("Not desaturated"));
}

#[test]
fn ik_json_has_schema_modules_and_values() {
    let mut args: Vec<&str> = "kinematics ik --vx 1 --vy 0.5 --omega 1"
        .split(' ')
        .collect();
    args.extend(SEED_ROBOT);
    let v = json_of(&args);
    assert_eq!(v["schema"], 1);
    assert_eq!(v["command"], "ik");
    let m = v["modules"].as_array().unwrap();
    assert_eq!(m.len(), 4);
    assert_eq!(m[0]["name"], "m1");
    close(&m[0]["x"], 0.287, 1e-12);
    close(&m[0]["y"], 0.2885, 1e-12);
    // Front-left: (1 − 0.2885, 0.5 + 0.287) → 1.0609 m/s at 47.884°.
    close(&m[0]["speed_mps"], 0.7115f64.hypot(0.787), 1e-9);
    close(
        &m[0]["angle_deg"],
        0.787f64.atan2(0.7115).to_degrees(),
        1e-9,
    );
    assert_eq!(v["max_speed_mps"], Value::Null);
    close(&v["desaturation_scale"], 1.0, 0.0);
}

#[test]
fn ik_desaturates_to_max_speed() {
    let mut args: Vec<&str> = "kinematics ik --vx 3 --omega 4 --max-speed-mps 3.6"
        .split(' ')
        .collect();
    args.extend(SEED_ROBOT);
    let v = json_of(&args);
    let fastest = v["modules"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["speed_mps"].as_f64().unwrap())
        .fold(0.0, f64::max);
    close(&Value::from(fastest), 3.6, 1e-9);
    assert!(v["desaturation_scale"].as_f64().unwrap() < 1.0);
    swerve()
        .args(&args)
        .assert()
        .success()
        .stdout(predicate::str::contains("Desaturated to 3.6 m/s"));
}

#[test]
fn ik_field_relative_and_centre_of_rotation() {
    // Field +x at heading 90°: the robot must drive to its right (−y).
    let mut args: Vec<&str> = "kinematics ik --vx 1 --field --heading-deg 90"
        .split(' ')
        .collect();
    args.extend(SEED_ROBOT);
    let v = json_of(&args);
    close(&v["robot_relative"]["vx_mps"], 0.0, 1e-12);
    close(&v["robot_relative"]["vy_mps"], -1.0, 1e-12);
    for m in v["modules"].as_array().unwrap() {
        close(&m["angle_deg"], -90.0, 1e-9);
    }
    // Spinning about module 1: it stands still.
    let mut args: Vec<&str> = "kinematics ik --omega 1 --cor 0.287,0.2885"
        .split(' ')
        .collect();
    args.extend(SEED_ROBOT);
    let v = json_of(&args);
    close(&v["modules"][0]["speed_mps"], 0.0, 1e-12);
    close(&v["center_of_rotation"]["x"], 0.287, 0.0);
}

#[test]
fn fk_text_and_json() {
    let mut args: Vec<&str> = "kinematics fk --state 1@0 --state 1@0 --state 1@0 --state 1@0"
        .split(' ')
        .collect();
    args.extend(SEED_ROBOT);
    swerve()
        .args(&args)
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "Chassis: vx 1.000000 m/s, vy 0.000000 m/s",
        ));
    let v = json_of(&args);
    assert_eq!(v["schema"], 1);
    assert_eq!(v["command"], "fk");
    close(&v["chassis"]["vx_mps"], 1.0, 1e-12);
    close(&v["chassis"]["vy_mps"], 0.0, 1e-12);
    close(&v["chassis"]["omega_rad_s"], 0.0, 1e-12);
    assert_eq!(v["modules"].as_array().unwrap().len(), 4);
}

#[test]
fn fk_inverts_ik_through_the_cli() {
    let mut args: Vec<&str> = "kinematics ik --vx 0.4 --vy -0.7 --omega 1.3"
        .split(' ')
        .collect();
    args.extend(SEED_ROBOT);
    let ik = json_of(&args);
    let states: Vec<String> = ik["modules"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| format!("{}@{}", m["speed_mps"], m["angle_deg"]))
        .collect();
    let mut fk_args: Vec<&str> = vec!["kinematics", "fk"];
    for s in &states {
        fk_args.extend(["--state", s.as_str()]);
    }
    fk_args.extend(SEED_ROBOT);
    let fk = json_of(&fk_args);
    close(&fk["chassis"]["vx_mps"], 0.4, 1e-9);
    close(&fk["chassis"]["vy_mps"], -0.7, 1e-9);
    close(&fk["chassis"]["omega_rad_s"], 1.3, 1e-9);
}

#[test]
fn no_robot_is_a_clear_error_exit_2() {
    swerve()
        .args(["kinematics", "ik", "--vx", "1"])
        .assert()
        .code(2)
        .stdout(predicate::str::is_empty())
        .stderr(predicate::str::contains(
            "no robot given: no --profile and no ./swerve.toml here; pass --profile PATH, or \
             --module X,Y",
        ));
}

#[test]
fn bad_arguments_exit_2_naming_the_argument() {
    let cases: [(&[&str], &str); 6] = [
        (&["kinematics", "ik", "--module", "0.3"], "--module"),
        (&["kinematics", "ik", "--module", "a,1"], "X in `a,1`"),
        (
            &["kinematics", "ik", "--vx", "nan", "--module", "1,1"],
            "not a finite number",
        ),
        (
            &["kinematics", "ik", "--max-speed", "0", "--module", "1,1"],
            "greater than 0",
        ),
        (
            &[
                "kinematics",
                "ik",
                "--field",
                "--module",
                "1,1",
                "--module",
                "-1,1",
            ],
            "--heading-deg",
        ),
        (
            &["kinematics", "fk", "--state", "1", "--module", "1,1"],
            "SPEED@DEG",
        ),
    ];
    for (args, needle) in cases {
        swerve()
            .args(args)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(needle));
    }
}

#[test]
fn fk_state_count_must_match_modules() {
    swerve()
        .args(["kinematics", "fk", "--state", "1@0"])
        .args(SEED_ROBOT)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "got 1 --state value(s) for 4 --module position(s)",
        ));
}

#[test]
fn coincident_modules_are_rejected() {
    swerve()
        .args([
            "kinematics",
            "ik",
            "--vx",
            "1",
            "--module",
            "0.3,0.3",
            "--module",
            "0.3,0.3",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("same point"));
}

#[test]
fn help_teaches_and_exits_0() {
    swerve()
        .args(["kinematics", "ik", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("--module <X,Y>"))
        .stdout(predicate::str::contains("metres from the robot centre"))
        .stdout(predicate::str::contains("Examples"))
        .stdout(predicate::str::contains("swerve kinematics ik --vx 1"));
}

#[test]
fn readme_command_text_output_snapshot() {
    let out = swerve()
        .args("kinematics ik --vx 1 --vy 0.5 --omega 1".split(' '))
        .args(SEED_ROBOT)
        .assert()
        .success();
    insta::assert_snapshot!(String::from_utf8_lossy(&out.get_output().stdout));
}

#[test]
fn fk_text_output_snapshot() {
    let out = swerve()
        .args("kinematics fk --state 2@45 --state 2@-45 --state 1@135 --state 1@-135".split(' '))
        .args(SEED_ROBOT)
        .assert()
        .success();
    insta::assert_snapshot!(String::from_utf8_lossy(&out.get_output().stdout));
}

#[test]
fn ik_discretize_applies_wpilib_skew_correction() {
    // SWERVE.md §3.5 derived: discretize(1, 0, 0.5, dt = 0.02) = (0.99999166665, −0.005, 0.5).
    let mut args: Vec<&str> = "kinematics ik --vx 1 --omega 0.5 --discretize 0.02"
        .split(' ')
        .collect();
    args.extend(SEED_ROBOT);
    let v = json_of(&args);
    close(&v["discretize_s"], 0.02, 0.0);
    close(&v["robot_relative"]["vx_mps"], 0.999_991_666_65, 1e-10);
    close(&v["robot_relative"]["vy_mps"], -0.005, 1e-10);
    close(&v["robot_relative"]["omega_rad_s"], 0.5, 1e-12);
    swerve()
        .args(["kinematics", "ik", "--discretize", "0", "--module", "1,1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("greater than 0"));
}

#[test]
fn ik_text_shows_each_stage() {
    let out = swerve()
        .args(
            "kinematics ik --vx 1 --omega 1 --field --heading-deg 90 --discretize 0.02".split(' '),
        )
        .args(SEED_ROBOT)
        .assert()
        .success();
    let text = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(
        text.contains("robot vx 0.0000 m/s, vy -1.0000 m/s)"),
        "{text}"
    );
    assert!(
        text.contains("discretized for 0.02 s: vx -0.0100 m/s, vy -1.0000 m/s"),
        "{text}"
    );
}

const SEED_PROFILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/profiles/a05annex-mk4-2022.toml"
);

#[test]
fn profile_gives_corner_names_positions_and_default_max_speed() {
    // The seed robot: 0.574 m wheelbase × 0.577 m track, 2.68 m/s (seed "General Configuration").
    let v = json_of(&["kinematics", "ik", "--vx", "4", "--profile", SEED_PROFILE]);
    let modules = v["modules"].as_array().unwrap();
    let names: Vec<&str> = modules
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["front_left", "front_right", "back_left", "back_right"]
    );
    close(&modules[0]["x"], 0.287, 1e-12);
    close(&modules[0]["y"], 0.2885, 1e-12);
    close(&modules[3]["y"], -0.2885, 1e-12);
    // 4 m/s straight ahead is over the profile's 2.68 m/s: every wheel desaturates to 2.68.
    close(&v["max_speed_mps"], 2.68, 1e-12);
    for m in modules {
        close(&m["speed_mps"], 2.68, 1e-12);
    }
}

#[test]
fn explicit_max_speed_overrides_the_profile() {
    let v = json_of(&[
        "kinematics",
        "ik",
        "--vx",
        "4",
        "--max-speed",
        "5",
        "--profile",
        SEED_PROFILE,
    ]);
    close(&v["max_speed_mps"], 5.0, 1e-12);
    close(&v["modules"][0]["speed_mps"], 4.0, 1e-12);
}

#[test]
fn profile_and_module_together_is_a_usage_error() {
    swerve()
        .args([
            "kinematics",
            "fk",
            "--state",
            "1@0",
            "--profile",
            SEED_PROFILE,
        ])
        .args(SEED_ROBOT)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot be used with"));
}

#[test]
fn bad_profile_exits_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "schema = 1\n[robot\n").unwrap();
    swerve()
        .args(["kinematics", "ik", "--vx", "1", "--profile"])
        .arg(&bad)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("bad.toml:2:"));
}
