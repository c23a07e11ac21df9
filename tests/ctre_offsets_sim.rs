//! `swerve offsets` and `swerve probe` on a robot whose CANcoders are CTRE's own simulated ones
//! (`--sim --cancoders ctre-sim`: the SPARKs on the project simulator, each CANcoder in CTRE's
//! Phoenix 6 simulation runtime with its raw position set from the scenario's magnets).
//!
//! Needs CTRE's `phoenix6` package (see `tests/ctre_phoenix_sim.rs`): without it the CTRE tests print
//! SKIPPED and why; with env `CI` set they fail instead. CTRE's simulation keeps each device's
//! configuration in `./ctre_sim/` (like a real CANcoder's flash), so every run of `swerve` here
//! is a child process in its own scratch directory: a fresh directory is a factory-fresh robot,
//! the same directory is the same robot.
//!
//! The tests at the end (refusals, `--write-device` on the in-process model) need no runtime.

#![allow(clippy::float_cmp)] // exact on purpose: positions are whole 1/4096 counts

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use swerve_bringup::devices::ctre_phoenix::model;
use swerve_bringup::profile::{self, OffsetConvention};

mod support;
use support::ctre_sim_available as ctre_sim;

const COUNT: f64 = model::ROTATIONS_PER_COUNT;

/// The true offsets of the scenario (where each magnet is, wheels forward): chosen away from the
/// seed profile's, one just below a whole rotation and one at a half.
const TRUE: [(&str, f64); 4] = [
    ("front_left", 0.137),
    ("front_right", 0.999_3),
    ("back_left", 0.5),
    ("back_right", 0.618_5),
];

/// What `swerve configure --persist` leaves in the SPARKs of the seed robot, as far as `probe`'s
/// drift check reads it (the closed-loop sensor, the spin P 0): these tests are about the
/// CANcoders, so the SPARKs must not be the factory-fresh ones `probe` calls drift.
const CONFIGURED_SPARKS: &str = r#"
[[fault]]
kind = "persisted_params"
corners = ["front_left", "front_right", "back_left", "back_right"]
params = { closed_loop_control_sensor = "main_encoder" }

[[fault]]
kind = "persisted_params"
corners = ["front_left", "front_right", "back_left", "back_right"]
role = "spin"
params = { p_0 = 0.25 }
"#;

/// A scratch directory with the seed robot's profile and the scenario in it (its SPARKs
/// configured, [`CONFIGURED_SPARKS`]).
fn robot() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("robot.toml");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/a05annex-mk4-2022.toml"),
        &profile,
    )
    .unwrap();
    let scenario = dir.path().join("scenario.toml");
    let mut text = String::from(
        "seed = 11\ndescription = \"CTRE-simulated CANcoders\"\n[true_offset_rotations]\n",
    );
    for (corner, offset) in TRUE {
        writeln!(text, "{corner} = {offset}").unwrap();
    }
    text.push_str(CONFIGURED_SPARKS);
    std::fs::write(&scenario, text).unwrap();
    (dir, profile, scenario)
}

/// Runs `swerve ARGS` in `dir`; returns the exit code, stdout parsed as JSON (Null if it is not
/// JSON) and stderr.
fn swerve(dir: &Path, args: &[&str]) -> (i32, Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(args)
        .current_dir(dir)
        .env("SWERVE_QUIET", "1")
        .env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let json = serde_json::from_str(&stdout).unwrap_or(Value::Null);
    (out.status.code().unwrap_or(-1), json, stderr)
}

fn offsets_args<'a>(profile: &'a Path, scenario: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "offsets",
        "--json",
        "--sim",
        "--cancoders",
        "ctre-sim",
        "--scenario",
        scenario.to_str().unwrap(),
        "--profile",
        profile.to_str().unwrap(),
    ];
    v.extend_from_slice(extra);
    v
}

/// `swerve probe --json` on CTRE-simulated CANcoders, run in `dir`.
fn probe_in(dir: &Path, scenario: &Path, profile: &Path) -> (i32, Value, String) {
    swerve(
        dir,
        &[
            "probe",
            "--json",
            "--listen",
            "0.5",
            "--sim",
            "--cancoders",
            "ctre-sim",
            "--scenario",
            scenario.to_str().unwrap(),
            "--profile",
            profile.to_str().unwrap(),
        ],
    )
}

fn corner<'v>(report: &'v Value, name: &str) -> &'v Value {
    report["corners"]
        .as_array()
        .unwrap_or_else(|| panic!("no corners in {report}"))
        .iter()
        .find(|c| c["corner"] == name)
        .unwrap_or_else(|| panic!("no corner {name} in {report}"))
}

/// Distance between two rotations on the circle.
fn circular(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(1.0);
    d.min(1.0 - d)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn offsets_json_recovers_the_raw_positions_set_in_ctres_simulated_cancoders() {
    if !ctre_sim("offsets_recovers_raw_positions") {
        return;
    }
    let (dir, profile, scenario) = robot();
    let (code, report, stderr) = swerve(dir.path(), &offsets_args(&profile, &scenario, &[]));
    // Measured; exit 1 because the scenario's offsets differ from the profile's (warned).
    assert_eq!(code, 1, "{report}\n{stderr}");
    assert_eq!(report["errors"], Value::Array(vec![]), "{stderr}");
    assert!(stderr.contains("CTRE's simulated CANcoders"), "{stderr}");
    for (name, truth) in TRUE {
        let c = corner(&report, name);
        let got = f(&c["offset_rotations"]);
        // The sensor's resolution: half a count of rounding.
        assert!(
            circular(got, truth) <= COUNT / 2.0 + 1e-12,
            "{name}: measured {got}, set {truth}"
        );
        // A whole count, as CTRE reports it.
        assert!(
            ((got * 4096.0).round() - got * 4096.0).abs() < 1e-6,
            "{got}"
        );
        assert_eq!(f(&c["magnet_offset_rotations"]), 0.0, "{c}");
        assert!(f(&c["spread_deg"]) < 1e-9, "{c}");
        assert_eq!(c["magnet_health"], "green");
    }
    // The project's in-process CANcoder model measures exactly the same counts.
    let model_args: Vec<&str> = offsets_args(&profile, &scenario, &[])
        .into_iter()
        .map(|a| if a == "ctre-sim" { "model" } else { a })
        .collect();
    let (_, model_report, stderr) = swerve(dir.path(), &model_args);
    for (name, _) in TRUE {
        let ctre = f(&corner(&report, name)["offset_rotations"]);
        let ours = f(&corner(&model_report, name)["offset_rotations"]);
        assert!(
            circular(ctre, ours) < 1e-9,
            "{name}: CTRE {ctre}, model {ours}\n{stderr}"
        );
    }
}

#[test]
fn probe_reports_firmware_and_flags_a_magnet_offset_the_profile_does_not_expect() {
    if !ctre_sim("probe_magnet_offset_drift") {
        return;
    }
    let (dir, profile, scenario) = robot();
    let probe = |profile: &Path| probe_in(dir.path(), &scenario, profile);
    // Factory-fresh CANcoders (MagnetOffset 0) on a "profile" convention profile: all agree.
    let (code, report, stderr) = probe(&profile);
    assert_eq!(code, 0, "{report}\n{stderr}");
    let encoders: Vec<&Value> = report["devices"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["kind"] == "CTRE CANcoder")
        .collect();
    assert_eq!(encoders.len(), 4, "{report}");
    for d in &encoders {
        assert_eq!(d["status"], "present", "{d}");
        let fw = d["firmware"].as_str().unwrap();
        assert!(
            fw.split('.').next().unwrap().parse::<u32>().unwrap() >= 23,
            "{fw}"
        );
        assert_eq!(f(&d["magnet_offset_rotations"]), 0.0);
        assert_eq!(d["offset_agrees"], true);
        assert_eq!(d["offset_convention"], "profile");
        assert_eq!(d["inversion"], "none");
    }

    // Write the offsets into the devices through a copy of the profile: the devices now hold a
    // nonzero MagnetOffset that the original ("profile" convention) profile does not expect —
    // what a hand edit in Tuner X looks like.
    let copy = dir.path().join("copy.toml");
    std::fs::copy(&profile, &copy).unwrap();
    let (code, _, stderr) = swerve(
        dir.path(),
        &offsets_args(&copy, &scenario, &["--write", "--write-device"]),
    );
    assert!(code == 0 || code == 1, "{stderr}");
    let (code, report, stderr) = probe(&profile);
    assert_eq!(code, 1, "drift must be a problem: {report}\n{stderr}");
    let problems = report["problems"].to_string();
    for (name, truth) in TRUE {
        let d = report["devices"]
            .as_array()
            .unwrap()
            .iter()
            .find(|d| d["role"] == format!("{name}.encoder"))
            .unwrap();
        assert_eq!(d["offset_agrees"], false, "{d}");
        assert_eq!(f(&d["expected_magnet_offset_rotations"]), 0.0);
        let m = f(&d["magnet_offset_rotations"]);
        assert!(
            model::offsets_agree(m, model::device_offset_for_forward_reading(truth)),
            "{name}: {m}"
        );
        assert!(
            problems.contains(&format!("{name}.encoder")),
            "{name} not flagged: {problems}"
        );
    }
    assert!(problems.contains("MagnetOffset"), "{problems}");
    assert!(
        problems.contains("--write-device"),
        "says what to do: {problems}"
    );

    // The written ("device" convention) profile agrees with those devices...
    let (code, report, stderr) = probe(&copy);
    assert_eq!(code, 0, "{report}\n{stderr}");
    // ...and a factory reset (a fresh directory: MagnetOffset 0) shows up as drift for it.
    let fresh = tempfile::tempdir().unwrap();
    let (code, report, _) = probe_in(fresh.path(), &scenario, &copy);
    assert_eq!(code, 1, "{report}");
    assert!(
        report["problems"].to_string().contains("factory reset"),
        "{report}"
    );
}

#[test]
fn write_device_round_trip_sets_magnet_offset_records_the_convention_and_never_double_applies() {
    if !ctre_sim("write_device_round_trip") {
        return;
    }
    let (dir, profile, scenario) = robot();
    let (code, report, stderr) = swerve(
        dir.path(),
        &offsets_args(&profile, &scenario, &["--write", "--write-device"]),
    );
    assert!(code == 0 || code == 1, "{report}\n{stderr}");
    let written = report["device_written"].as_array().unwrap();
    assert_eq!(written.len(), 4, "{report}");
    for (name, truth) in TRUE {
        let w = written.iter().find(|w| w["corner"] == name).unwrap();
        let m = f(&w["magnet_offset_rotations"]);
        let want = model::device_offset_for_forward_reading(truth);
        assert!(model::offsets_agree(m, want), "{name}: {m} vs {want}");
        assert!((-1.0..=0.0).contains(&m), "{m}");
        assert_eq!(f(&w["previous_magnet_offset_rotations"]), 0.0);
        assert!(f(&w["reading_after_rotations"]).abs() <= COUNT, "{w}");
    }
    // The profile: the raw reading at forward, and the device convention, per module.
    let loaded = profile::load(&profile).unwrap().profile;
    for (name, truth) in TRUE {
        let c = loaded.corner(name).unwrap();
        assert_eq!(c.calibration.offset_convention, OffsetConvention::Device);
        let p = c.calibration.offset_rotations().unwrap();
        assert!(circular(p, truth) <= COUNT / 2.0 + 1e-6, "{name}: {p}");
        assert_eq!(c.calibration.software_offset_rad(), Some(0.0));
    }

    // A second run on the same devices: the CANcoders read ~0 facing forward, the raw reading
    // (and the profile's offset) is unchanged — the offset is applied once, not twice.
    let (code, report, stderr) = swerve(dir.path(), &offsets_args(&profile, &scenario, &[]));
    assert_eq!(code, 0, "no warnings expected: {report}\n{stderr}");
    for (name, truth) in TRUE {
        let c = corner(&report, name);
        assert!(f(&c["device_reading_rotations"]).abs() <= COUNT, "{c}");
        let raw = f(&c["offset_rotations"]);
        assert!(circular(raw, truth) <= COUNT / 2.0 + 1e-9, "{name}: {raw}");
        assert!(f(&c["change_deg"]).abs() < 0.1, "{c}");
        assert!(
            model::offsets_agree(
                f(&c["magnet_offset_rotations"]),
                model::device_offset_for_forward_reading(truth)
            ),
            "{c}"
        );
    }

    // The magnets move (a module rebuilt): `--write` alone records the new raw readings, and
    // says that the devices still hold the old offsets.
    let moved = dir.path().join("moved.toml");
    std::fs::write(
        &moved,
        "seed = 11\ndescription = \"moved\"\n[true_offset_rotations]\nfront_left = 0.7\n\
         front_right = 0.2\nback_left = 0.9\nback_right = 0.3\n",
    )
    .unwrap();
    let (_, _, stderr) = swerve(dir.path(), &offsets_args(&profile, &moved, &["--write"]));
    assert!(
        stderr.contains("front_left: offset_convention = \"device\"")
            && stderr.contains("--write --write-device"),
        "{stderr}"
    );
}

// ---------------------------------------------------------------------------------------------
// No CTRE runtime needed.

#[test]
fn write_device_without_write_is_refused() {
    let (dir, profile, _) = robot();
    let (code, _, stderr) = swerve(
        dir.path(),
        &[
            "offsets",
            "--sim",
            "--profile",
            profile.to_str().unwrap(),
            "--write-device",
        ],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("add --write"), "{stderr}");
}

#[test]
fn write_device_on_encoders_that_are_not_cancoders_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("redux.toml");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/redux-mk4i-example.toml"),
        &profile,
    )
    .unwrap();
    let before = std::fs::read(&profile).unwrap();
    let (code, _, stderr) = swerve(
        dir.path(),
        &[
            "offsets",
            "--sim",
            "--profile",
            profile.to_str().unwrap(),
            "--write",
            "--write-device",
        ],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("--write-device") && stderr.contains("CANcoder"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&profile).unwrap(), before);
    assert!(!dir.path().join("redux.toml.bak").exists());
}

/// The same round trip on the simulator's in-process CANcoders (runs everywhere).
#[test]
fn write_device_round_trip_on_the_in_process_model() {
    let (dir, profile, scenario) = robot();
    let args = |extra: &[&'static str]| {
        let mut v = vec![
            "offsets".to_string(),
            "--json".into(),
            "--sim".into(),
            "--scenario".into(),
            scenario.display().to_string(),
            "--profile".into(),
            profile.display().to_string(),
        ];
        v.extend(extra.iter().map(|s| (*s).to_string()));
        v
    };
    let a = args(&["--write", "--write-device"]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let (code, report, stderr) = swerve(dir.path(), &a);
    assert!(code == 0 || code == 1, "{report}\n{stderr}");
    assert_eq!(report["device_written"].as_array().unwrap().len(), 4);
    let loaded = profile::load(&profile).unwrap().profile;
    for (name, truth) in TRUE {
        let c = loaded.corner(name).unwrap();
        assert_eq!(c.calibration.offset_convention, OffsetConvention::Device);
        assert!(circular(c.calibration.offset_rotations().unwrap(), truth) <= COUNT);
    }
    // A new simulated robot built from the written profile holds the offsets in its CANcoders
    // (as they were written), so the second run measures the same raw readings, reading ~0.
    let a = args(&[]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let (code, report, stderr) = swerve(dir.path(), &a);
    assert_eq!(code, 0, "{report}\n{stderr}");
    for (name, truth) in TRUE {
        let c = corner(&report, name);
        assert!(f(&c["device_reading_rotations"]).abs() <= COUNT, "{c}");
        assert!(circular(f(&c["offset_rotations"]), truth) <= COUNT, "{c}");
    }
}

/// A `MagnetOffset` the profile does not expect (here: a hand edit on a "profile" convention
/// robot) is warned about and kept out of the measurement: `offsets` still reports the raw
/// reading, the device's reading minus its `MagnetOffset`. In-process, so it runs everywhere.
#[test]
fn offsets_measure_the_raw_reading_despite_an_unexpected_magnet_offset_and_warn() {
    use swerve_bringup::bringup::offsets::{self, OffsetsOptions};
    use swerve_bringup::bringup::rig::Rig;
    use swerve_bringup::bringup::safety::{ArmGuard, StopFlag};
    use swerve_bringup::devices::ctre_phoenix::CancoderBackend;
    use swerve_bringup::profile::Encoder;
    use swerve_bringup::sim::{self, Scenario};

    let (_dir, profile_path, scenario_path) = robot();
    let p = profile::load(&profile_path).unwrap().profile;
    let scenario = Scenario::load(&scenario_path).unwrap();
    let mut s = sim::in_process(
        swerve_bringup::cli::common::sim_spec(&p).unwrap(),
        &scenario,
    )
    .unwrap();
    s.sim.lock().align_wheels_forward_by_hand();
    let mut cc = s.sim.cancoders();
    let Encoder::Cancoder { id } = p.corner("front_left").unwrap().encoder else {
        panic!("the seed robot has CANcoders");
    };
    cc.write_magnet_offset(id, 0.3).unwrap();
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), StopFlag::new());
    let mut rig = Rig::new(guard, &p, Some(&mut cc));
    let report = offsets::offsets(
        &mut rig,
        &OffsetsOptions::default(),
        &mut swerve_bringup::bringup::Quiet,
    )
    .unwrap();
    let fl = report
        .corners
        .iter()
        .find(|c| c.corner == "front_left")
        .unwrap();
    assert!(
        circular(fl.offset_rotations, TRUE[0].1) <= COUNT,
        "{}",
        fl.offset_rotations
    );
    assert!(model::offsets_agree(
        fl.magnet_offset_rotations.unwrap(),
        0.3
    ));
    // What the device itself reads: the raw angle plus its MagnetOffset.
    assert!(circular(fl.device_reading_rotations.unwrap(), TRUE[0].1 + 0.3) <= COUNT);
    assert!(
        fl.warnings
            .iter()
            .any(|w| w.contains("MagnetOffset") && w.contains("--write-device")),
        "{:?}",
        fl.warnings
    );
    // The other corners hold MagnetOffset 0, as the profile convention needs: no such warning.
    let others: Vec<_> = report
        .corners
        .iter()
        .filter(|c| c.corner != "front_left")
        .collect();
    assert_eq!(others.len(), 3);
    for c in others {
        assert!(
            !c.warnings.iter().any(|w| w.contains("MagnetOffset")),
            "{}: {:?}",
            c.corner,
            c.warnings
        );
    }
}
