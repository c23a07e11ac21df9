//! `swerve sim` argument and input errors. There is no CAN in this kernel (and none in CI outside
//! the vcan VM), so opening an interface must fail with a clear message and exit status 2;
//! everything checked before the interface is opened is tested fully.

use assert_cmd::Command;
use predicates::prelude::*;

fn swerve() -> Command {
    let mut c = Command::cargo_bin("swerve").unwrap();
    c.env_remove("SWERVE_PROFILE");
    c
}

#[test]
fn interface_is_required() {
    swerve()
        .arg("sim")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--iface <IFACE>"));
    // The old spelling is still accepted (a hidden alias): it gets past argument parsing to
    // opening the interface.
    swerve()
        .args(["sim", "--interface", "nosuchcan9", "--duration", "0.1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unexpected argument").not());
}

#[test]
fn an_interface_that_cannot_be_opened_is_a_clear_error() {
    swerve()
        .args(["sim", "-i", "nosuchcan7", "--duration", "1"])
        .assert()
        .code(2)
        .stdout(predicate::str::is_empty())
        .stderr(predicate::str::contains(
            "cannot play the simulated robot on `nosuchcan7`",
        ))
        .stderr(predicate::str::contains("nosuchcan7:"));
}

#[test]
fn bad_scenario_names_file_line_and_column_before_touching_the_bus() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, "seed = 1\n\n[[fault]]\nkind = \"gremlins\"\n").unwrap();
    swerve()
        .args(["sim", "-i", "nosuchcan7", "--scenario"])
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(format!(
            "{}:4:8: unknown variant `gremlins`",
            p.display()
        )))
        .stderr(predicate::str::contains("nosuchcan7").not());
    std::fs::write(&p, "[[fault]]\nkind = \"missing\"\ndevice = \"spark:40\"\n").unwrap();
    swerve()
        .args(["sim", "-i", "nosuchcan7", "--scenario"])
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            ":3:10: this robot has no SPARK with CAN ID 40",
        ))
        // ... and how to adapt the scenario: this robot's own SPARK IDs.
        .stderr(predicate::str::contains(
            "adapt it with `device = \"spark:N\"` for one of this robot's SPARKs (1, 2, 3, 4, 5, \
             6, 7, 8)",
        ));
}

#[test]
fn missing_profile_and_scenario_files_are_errors() {
    swerve()
        .args([
            "sim",
            "-i",
            "nosuchcan7",
            "--profile",
            "/nonexistent/robot.toml",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "cannot read profile /nonexistent/robot.toml",
        ));
    swerve()
        .args([
            "sim",
            "-i",
            "nosuchcan7",
            "--scenario",
            "/nonexistent/s.toml",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "/nonexistent/s.toml: cannot read scenario",
        ));
}

#[test]
fn duration_must_be_positive() {
    for bad in ["0", "-3", "soon", "inf"] {
        swerve()
            .args(["sim", "-i", "vcan0", "--duration", bad])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("--duration"));
    }
}

#[test]
fn shipped_profiles_and_scenarios_pass_validation() {
    let root = env!("CARGO_MANIFEST_DIR");
    // Validation succeeds, so the only error left is the missing interface.
    swerve()
        .args(["sim", "-i", "nosuchcan7", "--profile"])
        .arg(format!("{root}/profiles/a05annex-mk4-2022.toml"))
        .arg("--scenario")
        .arg(format!("{root}/tests/scenarios/swapped_corners.toml"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "cannot play the simulated robot on `nosuchcan7`",
        ));
}

#[test]
fn help_teaches_the_scenario_format() {
    swerve()
        .args(["sim", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("true_offset_rotations"))
        .stdout(predicate::str::contains("noisy_encoder (sigma_deg)"))
        .stdout(predicate::str::contains("--scenario <FILE>"))
        .stdout(predicate::str::contains("--wheels-forward"));
}

#[test]
fn profile_comes_from_swerve_profile_or_the_current_directory() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("swerve.toml"),
        "schema = 1\n[robot]\nname = 3\n",
    )
    .unwrap();
    // ./swerve.toml is used when no --profile is given: its problems are reported.
    swerve()
        .current_dir(dir.path())
        .env_remove("SWERVE_PROFILE")
        .args(["sim", "-i", "nosuchcan7"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("swerve.toml"))
        .stderr(predicate::str::contains("nosuchcan7").not());
    // SWERVE_PROFILE wins over ./swerve.toml.
    swerve()
        .current_dir(dir.path())
        .env("SWERVE_PROFILE", "/nonexistent/env.toml")
        .args(["sim", "-i", "nosuchcan7"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "cannot read profile /nonexistent/env.toml",
        ));
    // Without either, the seed robot: validation passes and only the interface is missing.
    let empty = tempfile::tempdir().unwrap();
    swerve()
        .current_dir(empty.path())
        .env_remove("SWERVE_PROFILE")
        .args(["sim", "-i", "nosuchcan7"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "cannot play the simulated robot on `nosuchcan7`",
        ));
}
