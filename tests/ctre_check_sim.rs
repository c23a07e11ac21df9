//! Issue 12's last "done when", against CTRE's own simulated devices: `swerve check --sim
//! --ctre-sim --arm --profile profiles/mk4i-kraken-pigeon2.toml` passes on a clean robot (exit
//! 0) and fails (exit 1, naming the corner) with the Talon FX scenarios `inverted_spin`,
//! `inverted_drive` and `swapped_corners` (`tests/scenarios/talonfx/`). Every Talon FX, CANcoder
//! and the Pigeon 2 is CTRE's (Phoenix 6 26.3.0 simulation), turned by the simulator's physics
//! (`sim::ctre_devices`); the same checks on the project's own device models are in
//! `tests/bringup_talon.rs`. And the drive loop on CTRE's devices: `swerve drive --sim --ctre-sim
//! --arm --script` ends where the simulator's true pose says, field-relative through CTRE's
//! Pigeon 2, within the tolerances of the own-model test in `tests/drive_sim.rs`.
//!
//! Needs CTRE's `phoenix6` package (see `tests/ctre_phoenix_sim.rs`): without it each test prints
//! SKIPPED and why; with env `CI` set it fails instead. Each run is a child process in its own
//! scratch directory (CTRE's simulation keeps every device's configuration in `./ctre_sim/`, as
//! real devices keep it in flash: a fresh directory is a factory-fresh robot). The runs take
//! one at a time: CTRE's simulation runs in real time, and two robots at once on a small machine
//! would only starve each other. Nothing here asserts speed; the one bound is a hang guard.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde_json::Value;

mod support;
use support::ctre_sim_available as ctre_sim;

/// One robot at a time (see the module docs).
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// A run that has not finished by then is hung (a clean run takes under a minute on a 2-core
/// machine; under load a few times that).
const HANG: Duration = Duration::from_secs(600);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// What one `swerve check` run said.
struct Run {
    code: Option<i32>,
    checks: Vec<(String, String)>,
    /// Each check's detail, by name.
    details: std::collections::BTreeMap<String, String>,
    stderr: String,
}

impl Run {
    fn with_status(&self, status: &str) -> Vec<&str> {
        self.checks
            .iter()
            .filter(|(_, s)| s == status)
            .map(|(n, _)| n.as_str())
            .collect()
    }
}

/// Runs `swerve check --sim --ctre-sim --arm --json` on the shipped CTRE profile with the Talon
/// scenario `scenario` (none: a clean robot) in a fresh directory.
fn check(scenario: Option<&str>) -> Run {
    let dir = tempfile::tempdir().unwrap();
    let mut c = Command::new(env!("CARGO_BIN_EXE_swerve"));
    c.current_dir(dir.path())
        .args([
            "check",
            "--sim",
            "--ctre-sim",
            "--arm",
            "--json",
            "--profile",
        ])
        .arg(root().join("profiles/mk4i-kraken-pigeon2.toml"))
        .env("SWERVE_QUIET", "1")
        .env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(s) = scenario {
        c.arg("--scenario").arg(
            root()
                .join("tests/scenarios/talonfx")
                .join(format!("{s}.toml")),
        );
    }
    let mut child = c.spawn().unwrap();
    let (stdout, stderr, code) = finish(&mut child, &format!("{scenario:?}"));
    let json: Value = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("{scenario:?}: {e}: stdout {stdout:?}; stderr:\n{stderr}"));
    let checks = json["checks"]
        .as_array()
        .unwrap_or_else(|| panic!("{scenario:?}: no checks: {json}"))
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap().to_owned(),
                c["status"].as_str().unwrap().to_owned(),
            )
        })
        .collect();
    let details = json["checks"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|c| {
            (
                c["name"].as_str().unwrap_or_default().to_owned(),
                c["detail"].as_str().unwrap_or_default().to_owned(),
            )
        })
        .collect();
    Run {
        code,
        checks,
        details,
        stderr,
    }
}

/// Waits for `child` (reading both pipes in threads: a full pipe would stall it), killing it
/// as hung after [`HANG`]; its stdout, stderr and exit code.
fn finish(child: &mut std::process::Child, what: &str) -> (String, String, Option<i32>) {
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let out = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out, &mut s).unwrap();
        s
    });
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut err, &mut s).unwrap();
        s
    });
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "{what}: `swerve` with --ctre-sim hung for {HANG:?}; stderr:\n{}",
                err.join().unwrap()
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    eprintln!("{what}: {:.1} s", t0.elapsed().as_secs_f64());
    (out.join().unwrap(), err.join().unwrap(), status.code())
}

/// Checks `scenario` fails with exit 1 and a failed check naming `corner`; each `(check,
/// words)` of `said` must fail with a detail containing `words`.
fn fails_at(test: &str, scenario: &str, corner: &str, said: &[(&str, &str)]) {
    if !ctre_sim(test) {
        return;
    }
    let _one = ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let r = check(Some(scenario));
    let failed = r.with_status("fail");
    assert_eq!(r.code, Some(1), "{scenario}: {failed:?}\n{}", r.stderr);
    assert!(
        failed.iter().any(|n| n.ends_with(&format!(".{corner}"))),
        "{scenario}: no failed check names {corner}: {failed:?}\n{}",
        r.stderr
    );
    for (name, words) in said {
        assert!(
            failed.contains(name),
            "{scenario}: {name} did not fail: {failed:?}"
        );
        let detail = r.details.get(*name).map_or("", String::as_str);
        assert!(
            detail.contains(words),
            "{scenario}: {name} does not say {words:?}: {detail}"
        );
    }
}

/// The clean robot: exit 0, nothing failed, and the motion checks really ran at every corner
/// (a pass by skipping would not count): the wiring, the spin steps, the drive directions.
#[test]
fn ctre_sim_check_passes_on_a_clean_robot() {
    if !ctre_sim("ctre_sim_check_passes_on_a_clean_robot") {
        return;
    }
    let _one = ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let r = check(None);
    let failed = r.with_status("fail");
    assert_eq!(r.code, Some(0), "clean: {failed:?}\n{}", r.stderr);
    assert!(failed.is_empty(), "{failed:?}");
    let passed = r.with_status("pass");
    for group in ["wiring", "step", "drive_direction"] {
        for corner in ["front_left", "front_right", "back_left", "back_right"] {
            let name = format!("{group}.{corner}");
            assert!(
                passed.contains(&name.as_str()),
                "{name} did not pass: {passed:?}"
            );
        }
    }
    for name in ["configure", "probe", "module_order", "gyro_sign"] {
        assert!(passed.contains(&name), "{name} did not pass: {passed:?}");
    }
    assert!(
        r.stderr.contains("CTRE's simulated Talon FXs") && r.stderr.contains("Pigeon 2: CTRE's"),
        "not CTRE's devices: {}",
        r.stderr
    );
}

#[test]
fn ctre_sim_check_names_the_corner_of_an_inverted_spin_motor() {
    fails_at(
        "ctre_sim_check_names_the_corner_of_an_inverted_spin_motor",
        "inverted_spin",
        "front_left",
        // The SPARK robot's verdict (the wiring map moves the spin Talon open-loop: its loop on
        // the CANcoder would run away), and that loop is not closed again.
        &[
            ("wiring.front_left", "inverted_spin at front_left"),
            ("step.front_left", "not run"),
        ],
    );
}

#[test]
fn ctre_sim_check_names_the_corner_of_an_inverted_drive_motor() {
    fails_at(
        "ctre_sim_check_names_the_corner_of_an_inverted_drive_motor",
        "inverted_drive",
        "back_right",
        &[],
    );
}

#[test]
fn ctre_sim_check_names_the_corner_of_swapped_talons() {
    fails_at(
        "ctre_sim_check_names_the_corner_of_swapped_talons",
        "swapped_corners",
        "front_left",
        &[("wiring.front_left", "swapped_corners")],
    );
}

/// `drive --sim --ctre-sim --arm --script` on the CTRE robot (the script of
/// `tests/drive_sim.rs`'s own-model test: forward, turn in place, forward again, stop): it turned
/// more than 30° and drove on along the field's +x, not the robot's, and its odometry (CTRE's
/// Talons' positions, CTRE's CANcoders' angles, CTRE's Pigeon 2's yaw) ends within 5 cm and 2°
/// of the simulator's true pose, the same bounds as the own-model test.
#[test]
fn ctre_sim_drive_script_ends_at_the_true_pose_field_relative_through_ctres_pigeon2() {
    if !ctre_sim("ctre_sim_drive_script_ends_at_the_true_pose_field_relative_through_ctres_pigeon2")
    {
        return;
    }
    let _one = ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("script.txt");
    std::fs::write(
        &script,
        "0 arm\n0.3 drive 0.6 0 0\n1.5 drive 0 0 0.5\n3.0 drive 0.6 0 0\n4.2 stop\n5.0 quit\n",
    )
    .unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_swerve"))
        .current_dir(dir.path())
        .args([
            "drive",
            "--sim",
            "--ctre-sim",
            "--arm",
            "--json",
            "--script",
        ])
        .arg(&script)
        .arg("--profile")
        .arg(root().join("profiles/mk4i-kraken-pigeon2.toml"))
        .env("SWERVE_QUIET", "1")
        .env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (stdout, stderr, code) = finish(&mut child, "drive");
    assert_eq!(code, Some(0), "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    assert_eq!(v["arms"], 1, "{v}");
    assert!(v["fault"].is_null(), "{v}");
    assert_eq!(v["field_relative"], true, "{v}");
    let xyz = |k: &str| -> [f64; 3] {
        let a = v[k].as_array().unwrap_or_else(|| panic!("no {k}: {v}"));
        [0, 1, 2].map(|i| a[i].as_f64().unwrap())
    };
    let (odo, truth) = (xyz("pose"), xyz("sim_truth"));
    assert!(truth[2].to_degrees() > 30.0, "truth {truth:?}");
    assert!(truth[0] > 1.0, "truth {truth:?}");
    assert!(
        truth[1].abs() < 0.15 * truth[0],
        "field-relative: {truth:?}"
    );
    let err = (odo[0] - truth[0]).hypot(odo[1] - truth[1]);
    assert!(err < 0.05, "odometry {odo:?} vs truth {truth:?}");
    let dh = (odo[2] - truth[2]).sin().abs().asin().to_degrees();
    assert!(dh < 2.0, "heading: odometry {odo:?} vs truth {truth:?}");
}

/// The scenarios named here exist (a renamed file must not turn a test into a no-op).
#[test]
fn the_talon_scenarios_exist() {
    for s in ["inverted_spin", "inverted_drive", "swapped_corners"] {
        let p = root()
            .join("tests/scenarios/talonfx")
            .join(format!("{s}.toml"));
        assert!(Path::new(&p).is_file(), "{}", p.display());
    }
}
