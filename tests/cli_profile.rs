//! `swerve profile …` end to end: exit codes, text and `--json` shapes, file effects.

use std::fs;
use std::path::{Path, PathBuf};

use assert_cmd::Command;
use predicates::prelude::*;

const SEED: &str = include_str!("../profiles/a05annex-mk4-2022.toml");

fn swerve() -> Command {
    let mut c = Command::new(assert_cmd::cargo::cargo_bin!("swerve"));
    c.env_remove("SWERVE_PROFILE");
    c
}

fn manifest(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn json_of(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(out)))
}

fn temp_profile(text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot.toml");
    fs::write(&path, text).unwrap();
    (dir, path)
}

#[test]
fn check_passes_every_shipped_profile_with_exit_0() {
    for p in [
        "profiles/a05annex-mk4-2022.toml",
        "profiles/rev-maxswerve-example.toml",
        "profiles/redux-mk4i-example.toml",
    ] {
        swerve()
            .args(["profile", "check"])
            .arg(manifest(p))
            .assert()
            .code(0)
            .stdout(predicate::str::starts_with("ok: "));
    }
}

#[test]
fn check_reports_every_error_with_location_and_exits_2() {
    let path = manifest("tests/fixtures/profiles/invalid/many-problems.toml");
    let out = swerve()
        .args(["profile", "check"])
        .arg(&path)
        .assert()
        .code(2)
        .get_output()
        .clone();
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains(&format!("--> {}:6:15", path.display())),
        "{stderr}"
    );
    assert!(
        stderr.contains("^^^ did you mean `max_speed_mps`?")
            || stderr.contains("did you mean `max_speed_mps`?"),
        "{stderr}"
    );
    assert!(stderr.contains("13 errors"), "{stderr}");
    assert!(out.stdout.is_empty());
}

#[test]
fn check_json_shape() {
    let path = manifest("tests/fixtures/profiles/invalid/nan.toml");
    let out = swerve()
        .args(["profile", "check", "--json"])
        .arg(&path)
        .assert()
        .code(2)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["schema_version"], 1);
    assert_eq!(v["ok"], false);
    assert_eq!(v["errors"], 1);
    let d = &v["diagnostics"][0];
    assert_eq!(d["severity"], "error");
    assert_eq!(d["path"], "robot.track_width_m");
    assert_eq!(
        (d["line"].as_u64(), d["column"].as_u64()),
        (Some(7), Some(17))
    );
    assert!(
        d["rendered"]
            .as_str()
            .unwrap()
            .contains("track_width_m = nan")
    );

    let ok = swerve()
        .args(["profile", "check", "--json"])
        .arg(manifest("profiles/a05annex-mk4-2022.toml"))
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&ok);
    assert_eq!(
        (
            v["ok"].as_bool(),
            v["errors"].as_u64(),
            v["warnings"].as_u64()
        ),
        (Some(true), Some(0), Some(0))
    );
}

#[test]
fn check_warnings_do_not_fail() {
    let text = SEED.replace("[modules.\"MK4-05\"]           # the spare, calibrated on the bench so it can go in at any corner\noffset_rotations = 0.5527\n", "[modules.\"MK4-05\"]\noffset_rotations = 0.0\n");
    let (_d, path) = temp_profile(&text);
    let out = swerve()
        .args(["profile", "check", "--json"])
        .arg(&path)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["warnings"], 1, "{v}");
    assert!(
        v["diagnostics"][0]["message"]
            .as_str()
            .unwrap()
            .contains("exactly 0")
    );
    swerve()
        .args(["profile", "check"])
        .arg(&path)
        .assert()
        .code(0)
        .stderr(predicate::str::contains(
            "warning: module \"MK4-05\" has an offset of exactly 0",
        ));
}

#[test]
fn profile_comes_from_flag_then_env_then_default() {
    let (dir, path) = temp_profile(SEED);
    swerve()
        .args(["profile", "show", "--profile"])
        .arg(&path)
        .assert()
        .code(0)
        .stdout(predicate::str::contains("A05annex 2022"));
    swerve()
        .args(["profile", "show"])
        .env("SWERVE_PROFILE", &path)
        .assert()
        .code(0)
        .stdout(predicate::str::contains("A05annex 2022"));
    // Default: ./swerve.toml.
    let empty = tempfile::tempdir().unwrap();
    swerve()
        .args(["profile", "show"])
        .current_dir(empty.path())
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no ./swerve.toml here"))
        // The way out is a command that runs as printed.
        .stderr(predicate::str::contains(
            "`swerve profile new --from a05annex-mk4 --name \"My robot\" swerve.toml`",
        ));
    fs::copy(&path, dir.path().join("swerve.toml")).unwrap();
    swerve()
        .args(["profile", "check"])
        .current_dir(dir.path())
        .assert()
        .code(0);
}

#[test]
fn show_prints_ids_modules_offsets_and_positions() {
    let out = swerve()
        .args(["profile", "show", "--profile"])
        .arg(manifest("profiles/a05annex-mk4-2022.toml"))
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let s = String::from_utf8(out).unwrap();
    let fl = s.lines().find(|l| l.starts_with("front_left")).unwrap();
    for want in [
        "7",
        "8",
        "cancoder 23",
        "MK4-04",
        "0.1042",
        "37.51",
        "(+0.2870, +0.2885)",
    ] {
        assert!(fl.contains(want), "{want} missing from {fl}");
    }
    // Corner order is WPILib's, not file order.
    let order: Vec<&str> = s
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|w| w.starts_with("front_") || w.starts_with("back_"))
        .collect();
    assert_eq!(
        order,
        ["front_left", "front_right", "back_left", "back_right"]
    );
    assert!(s.contains("spares: MK4-05 (offset 0.5527)"));
}

#[test]
fn show_json_is_the_resolved_profile() {
    let out = swerve()
        .args(["profile", "show", "--json", "--profile"])
        .arg(manifest("profiles/redux-mk4i-example.toml"))
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["schema_version"], 1);
    let c = &v["profile"]["corners"][0];
    assert_eq!(c["name"], "front_left");
    assert_eq!(
        c["encoder"],
        serde_json::json!({ "kind": "canandmag", "id": 11 })
    );
    assert_eq!(
        v["profile"]["gyro"]["kind"],
        serde_json::json!({ "kind": "canandgyro", "id": 1 })
    );
    assert!(
        (c["calibration"]["offset_rad"].as_f64().unwrap() - 0.1358 * std::f64::consts::TAU).abs()
            < 1e-12
    );
}

#[test]
fn swap_edits_the_file_and_keeps_a_backup() {
    let (dir, path) = temp_profile(SEED);
    swerve()
        .args(["profile", "swap", "front_left", "MK4-05", "--profile"])
        .arg(&path)
        .assert()
        .code(0)
        .stdout(predicate::str::contains("front_left: MK4-04 -> MK4-05 (offset 0.5527 rot (198.97°)); MK4-04 stays in the library as a spare"));
    assert_eq!(
        fs::read_to_string(dir.path().join("robot.toml.bak")).unwrap(),
        SEED
    );
    assert_eq!(
        fs::read_to_string(&path).unwrap(),
        SEED.replacen("module = \"MK4-04\"", "module = \"MK4-05\"", 1)
    );
}

#[test]
fn swap_dry_run_writes_nothing_and_json_reports_the_change() {
    let (dir, path) = temp_profile(SEED);
    let out = swerve()
        .args([
            "profile",
            "swap",
            "back_left",
            "MK4-05",
            "--dry-run",
            "--json",
            "--profile",
        ])
        .arg(&path)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["saved"], false);
    assert_eq!(v["swapped"]["previous"], "MK4-03");
    assert_eq!(v["changes"][0]["path"], "corners.back_left.module");
    assert_eq!(fs::read_to_string(&path).unwrap(), SEED);
    assert!(!dir.path().join("robot.toml.bak").exists());
}

#[test]
fn swap_refusals_exit_2_with_a_reason() {
    let (_d, path) = temp_profile(SEED);
    swerve()
        .args(["profile", "swap", "front_left", "MK4-01", "--profile"])
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "already installed at corner `front_right`",
        ));
    let out = swerve()
        .args([
            "profile",
            "swap",
            "front_left",
            "MK4-5",
            "--json",
            "--profile",
        ])
        .arg(&path)
        .assert()
        .code(2)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["error"]["kind"], "unknown_module");
    assert_eq!(fs::read_to_string(&path).unwrap(), SEED);
}

#[test]
fn new_writes_a_valid_commented_profile_without_anyone_elses_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    swerve()
        .args(["profile", "new", "--from", "rev-maxswerve"])
        .arg(&path)
        .assert()
        .code(0)
        .stdout(predicate::str::contains("Calibration was cleared"));
    let text = fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("# swerve-bringup robot profile"),
        "comments kept"
    );
    assert!(!text.contains("offset_rotations ="), "{text}");
    assert!(!text.contains("[[modules."), "{text}");
    // Valid, with a warning per uncalibrated module.
    let out = swerve()
        .args(["profile", "check", "--json"])
        .arg(&path)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    assert_eq!(json_of(&out)["warnings"], 5);
    // Refuses to overwrite without --force.
    swerve()
        .args(["profile", "new"])
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("already exists"));
    swerve()
        .args(["profile", "new", "--force"])
        .arg(&path)
        .assert()
        .code(0);
    assert!(dir.path().join("mine.toml.bak").exists());
    swerve()
        .args(["profile", "new", "--from", "rev-maxswerv"])
        .arg(dir.path().join("x.toml"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("did you mean `rev-maxswerve`?"));
}

#[test]
fn export_formats() {
    let seed = manifest("profiles/a05annex-mk4-2022.toml");
    let out = swerve()
        .args(["profile", "export", "--format", "yagsl", "--profile"])
        .arg(&seed)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["modules/frontleft.json"]["drive"]["id"], 7);
    let golden = fs::read_to_string(manifest(
        "tests/fixtures/export/a05annex-mk4-2022.yagsl.json",
    ))
    .unwrap();
    assert_eq!(String::from_utf8(out).unwrap(), golden);

    swerve()
        .args(["profile", "export", "--format", "wpilib-java", "--profile"])
        .arg(&seed)
        .assert()
        .code(0)
        .stdout(predicate::str::contains(
            "public final class SwerveConstants",
        ));
    let out = swerve()
        .args(["profile", "export", "--format", "json", "--profile"])
        .arg(&seed)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    assert_eq!(json_of(&out)["profile"]["robot"]["wheelbase_m"], 0.574);

    let dir = tempfile::tempdir().unwrap();
    let deploy = dir.path().join("swerve");
    let out = swerve()
        .args(["profile", "export", "--format", "yagsl", "--json", "--out"])
        .arg(&deploy)
        .arg("--profile")
        .arg(&seed)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json_of(&out);
    assert_eq!(v["written"].as_array().unwrap().len(), 7);
    assert!(
        v["notes"][0].as_str().unwrap().contains("navX"),
        "the navX YAGSL cannot configure is said: {v}"
    );
    let fl: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(deploy.join("modules/frontleft.json")).unwrap())
            .unwrap();
    assert_eq!(fl["absoluteEncoder"]["id"], 23);
    assert!(deploy.join("modules/pidfproperties.json").is_file());
}

#[test]
fn export_yagsl_2025_keeps_last_seasons_layout() {
    // Last season's YAGSL: the classic layout, six files, as before.
    let seed = manifest("profiles/a05annex-mk4-2022.toml");
    let dir = tempfile::tempdir().unwrap();
    let old = dir.path().join("swerve-2025");
    let out = swerve()
        .args([
            "profile",
            "export",
            "--format",
            "yagsl",
            "--yagsl-format",
            "2025",
        ])
        .args(["--json", "--out"])
        .arg(&old)
        .arg("--profile")
        .arg(&seed)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    assert_eq!(json_of(&out)["written"].as_array().unwrap().len(), 6);
    let fl: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(old.join("modules/frontleft.json")).unwrap())
            .unwrap();
    assert_eq!(fl["encoder"]["id"], 23);
    let stdout = swerve()
        .args([
            "profile",
            "export",
            "--format",
            "yagsl",
            "--yagsl-format",
            "2025",
        ])
        .arg("--profile")
        .arg(&seed)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    assert_eq!(
        String::from_utf8(stdout).unwrap(),
        fs::read_to_string(manifest(
            "tests/fixtures/export/a05annex-mk4-2022.yagsl-2025.json"
        ))
        .unwrap()
    );
}

#[test]
fn export_of_an_invalid_profile_exits_2_with_diagnostics() {
    swerve()
        .args(["profile", "export", "--format", "json", "--profile"])
        .arg(manifest(
            "tests/fixtures/profiles/invalid/duplicate-can-id.toml",
        ))
        .assert()
        .code(2)
        .stdout(predicate::str::is_empty())
        .stderr(predicate::str::contains("duplicate CAN ID 2"));
}

/// The top-level `[[history]]` (what `characterize --write` records): a shipped profile has
/// none and loads; entries parse back; a malformed one is refused at its line and column with
/// exit 2, like every key.
#[test]
fn top_level_history_is_validated_with_its_position() {
    let base = std::fs::read_to_string(manifest("profiles/a05annex-mk4-2022.toml")).unwrap();
    let none = swerve_bringup::profile::check_text(&base, "robot.toml");
    assert!(none.0.unwrap().history.is_empty());
    let good = format!(
        "{base}\n[[history]]\nat = 2026-12-23T17:00:00Z\ncommand = \"swerve characterize steer\"\n\
         key = \"spin.kp\"\nfrom = 0.25\nto = 0.31\n\n[[history]]\nat = 2026-12-23T17:00:00Z\n\
         command = \"swerve characterize steer\"\nkey = \"spin.kd\"\nto = 0.002\n"
    );
    let (p, report) = swerve_bringup::profile::check_text(&good, "robot.toml");
    let p = p.unwrap_or_else(|| panic!("{report}"));
    assert_eq!(p.history.len(), 2);
    assert_eq!(p.history[0].key, "spin.kp");
    assert_eq!(p.history[0].from, Some(0.25));
    assert_eq!(p.history[1].from, None);
    assert!((p.history[1].to - 0.002).abs() < 1e-12);
    let base_lines = base.lines().count();
    for (bad, line, what) in [
        ("to = \"fast\"", 5, "history[0].to"),
        ("to = 0.3\nwhen = 1", 6, "history[0].when"),
        ("", 1, "history[0].to"),
    ] {
        let text = format!(
            "{base}\n[[history]]\nat = 2026-12-23T17:00:00Z\ncommand = \"x\"\nkey = \"spin.kp\"\n{bad}\n"
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("robot.toml");
        std::fs::write(&path, &text).unwrap();
        let out = swerve()
            .args(["profile", "check"])
            .arg(&path)
            .assert()
            .code(2)
            .get_output()
            .clone();
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert!(stderr.contains(what), "{bad}: {stderr}");
        let at = format!("robot.toml:{}:", base_lines + line + 1);
        assert!(stderr.contains(&at), "{bad}: want {at} in {stderr}");
    }
}
