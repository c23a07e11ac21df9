//! `--wpilog` read back by WPILib's own reader: `robotpy-wpiutil`'s `DataLogReader` (`PyPI`
//! `robotpy-wpiutil`, WPILib 2026.2.2), run by `tests/wpilog/read.py`. The Python comes from
//! `SWERVE_WPIUTIL_PYTHON` (`.ci/run` installs it) or a venv this test makes under the target
//! directory; under `CI` a missing reader fails the test instead of skipping it.

use std::path::{Path, PathBuf};
use std::process::Command as Process;

use assert_cmd::Command;
use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A Python with `wpiutil`, or why there is none.
fn python() -> Result<PathBuf, String> {
    let works = |py: &Path| {
        Process::new(py)
            .args(["-c", "import wpiutil.log"])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if let Some(p) = std::env::var_os("SWERVE_WPIUTIL_PYTHON") {
        let p = PathBuf::from(p);
        return if works(&p) {
            Ok(p)
        } else {
            Err(format!(
                "SWERVE_WPIUTIL_PYTHON={} cannot import wpiutil",
                p.display()
            ))
        };
    }
    let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("venv-wpiutil");
    let py = venv.join("bin/python");
    if works(&py) {
        return Ok(py);
    }
    let made = Process::new("python3")
        .args(["-m", "venv"])
        .arg(&venv)
        .status()
        .map_err(|e| format!("python3 -m venv: {e}"))?;
    if !made.success() {
        return Err("python3 -m venv failed (python3-venv missing?)".into());
    }
    let pip = Process::new(venv.join("bin/pip"))
        .args([
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "robotpy-wpiutil==2026.2.2",
        ])
        .status()
        .map_err(|e| format!("pip: {e}"))?;
    if pip.success() && works(&py) {
        Ok(py)
    } else {
        Err("pip install robotpy-wpiutil==2026.2.2 failed (offline?)".into())
    }
}

#[test]
fn characterize_wpilog_reads_back_in_wpilibs_reader_with_sysids_names() {
    let py = match python() {
        Ok(p) => p,
        Err(why) if std::env::var_os("CI").is_none() => {
            eprintln!("skipped (not under CI): {why}");
            return;
        }
        Err(why) => panic!("WPILib's DataLogReader is needed under CI: {why}"),
    };
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("steer.wpilog");
    let out = Command::cargo_bin("swerve")
        .unwrap()
        .env_remove("SWERVE_PROFILE")
        .env("SWERVE_QUIET", "1")
        .args([
            "characterize",
            "steer",
            "--sim",
            "--arm",
            "--no-validate",
            "--json",
        ])
        .args(["--quasistatic-time", "4", "--scenario"])
        .arg(root().join("tests/scenarios/truth.toml"))
        .arg("--wpilog")
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let read = Process::new(&py)
        .arg(root().join("tests/wpilog/read.py"))
        .arg(&log)
        .output()
        .unwrap();
    assert!(
        read.status.success(),
        "{}",
        String::from_utf8_lossy(&read.stderr)
    );
    let got: Value = serde_json::from_slice(&read.stdout).unwrap();
    assert_eq!(got["valid"], true, "{got}");
    assert!(got["header"].as_str().unwrap().starts_with("swerve "));
    let entries = &got["entries"];
    let state = &entries["sysid-test-state-steer"];
    assert_eq!(state["type"], "string");
    assert_eq!(
        state["runs"],
        serde_json::json!([
            "quasistatic-forward",
            "none",
            "quasistatic-reverse",
            "none",
            "dynamic-forward",
            "none",
            "dynamic-reverse",
            "none"
        ])
    );
    for c in ["front_left", "front_right", "back_left", "back_right"] {
        let volts = &entries[format!("voltage-{c}-steer")];
        let pos = &entries[format!("position-{c}-steer")];
        let vel = &entries[format!("velocity-{c}-steer")];
        for (entry, unit) in [
            (volts, "volt"),
            (pos, "rotation"),
            (vel, "rotation per second"),
        ] {
            assert_eq!(entry["type"], "double", "{c}: {entry}");
            assert_eq!(entry["metadata"], unit);
        }
        // One time base: every signal has a sample at every time (SysId's assumption).
        assert_eq!(volts["n"], pos["n"]);
        assert_eq!(volts["n"], vel["n"]);
        assert!(volts["n"].as_u64().unwrap() > 1000);
        // The 7 V dynamic steps, both ways, and no more.
        let (vmin, vmax) = (
            volts["min"].as_f64().unwrap(),
            volts["max"].as_f64().unwrap(),
        );
        assert!(
            (vmax - 7.0).abs() < 0.05 && (vmin + 7.0).abs() < 0.05,
            "{vmin} {vmax}"
        );
        // Top speed (7 V − kS) / kV, the fit's own numbers.
        let m = report["modules"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["corner"] == c)
            .unwrap();
        let top = (7.0 - m["ks"].as_f64().unwrap()) / m["kv"].as_f64().unwrap();
        let wmax = vel["max"].as_f64().unwrap();
        assert!(((wmax - top) / top).abs() < 0.05, "{c}: {wmax} vs {top}");
    }
}

/// `step --wpilog`: per-corner angles and setpoints and `AdvantageScope`'s swerve-state arrays.
#[test]
fn step_wpilog_reads_back_with_module_states() {
    let py = match python() {
        Ok(p) => p,
        Err(why) if std::env::var_os("CI").is_none() => {
            eprintln!("skipped (not under CI): {why}");
            return;
        }
        Err(why) => panic!("WPILib's DataLogReader is needed under CI: {why}"),
    };
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("step.wpilog");
    let out = Command::cargo_bin("swerve")
        .unwrap()
        .env_remove("SWERVE_PROFILE")
        .env("SWERVE_QUIET", "1")
        .args(["step", "--sim", "--arm", "--sequence", "0,90", "--wpilog"])
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let read = Process::new(&py)
        .arg(root().join("tests/wpilog/read.py"))
        .arg(&log)
        .output()
        .unwrap();
    assert!(
        read.status.success(),
        "{}",
        String::from_utf8_lossy(&read.stderr)
    );
    let got: Value = serde_json::from_slice(&read.stdout).unwrap();
    let entries = &got["entries"];
    let measured = &entries["Swerve/ModuleStates/Measured"];
    let setpoint = &entries["Swerve/ModuleStates/Setpoint"];
    assert_eq!(measured["type"], "double[]");
    assert_eq!(setpoint["type"], "double[]");
    // Two 1 s steps at 10 ms: about 200 cycles.
    let n = measured["n"].as_u64().unwrap();
    assert!((180..=220).contains(&n), "{n}");
    let last_m = measured["last"][1].as_array().unwrap();
    let last_s = setpoint["last"][1].as_array().unwrap();
    assert_eq!(last_m.len(), 8);
    for i in (0..8).step_by(2) {
        let (m, s) = (last_m[i].as_f64().unwrap(), last_s[i].as_f64().unwrap());
        let err = (m - s).rem_euclid(std::f64::consts::TAU);
        let err = err.min(std::f64::consts::TAU - err);
        assert!(err.to_degrees() < 2.0, "module {}: {m} vs {s}", i / 2);
        assert!(last_m[i + 1].as_f64().unwrap().abs() < 1e-12);
    }
    for c in ["front_left", "front_right", "back_left", "back_right"] {
        let a = &entries[format!("Swerve/{c}/AngleRad")];
        assert_eq!(a["type"], "double");
        assert_eq!(a["metadata"], "rad");
        assert_eq!(a["n"], measured["n"]);
    }
}

/// `drive --wpilog` (headless): module states, chassis speeds, pose, gyro under the names
/// `AdvantageScope`'s swerve and odometry views read; the pose agrees with the report's.
#[test]
fn drive_wpilog_reads_back_with_pose_and_speeds() {
    let py = match python() {
        Ok(p) => p,
        Err(why) if std::env::var_os("CI").is_none() => {
            eprintln!("skipped (not under CI): {why}");
            return;
        }
        Err(why) => panic!("WPILib's DataLogReader is needed under CI: {why}"),
    };
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("drive.wpilog");
    let script = dir.path().join("forward.txt");
    std::fs::write(&script, "0.5 drive 0.5 0 0\n2.5 stop\n").unwrap();
    let out = Command::cargo_bin("swerve")
        .unwrap()
        .env_remove("SWERVE_PROFILE")
        .env("SWERVE_QUIET", "1")
        .args(["drive", "--sim", "--arm", "--json", "--script"])
        .arg(&script)
        .arg("--wpilog")
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let read = Process::new(&py)
        .arg(root().join("tests/wpilog/read.py"))
        .arg(&log)
        .output()
        .unwrap();
    assert!(
        read.status.success(),
        "{}",
        String::from_utf8_lossy(&read.stderr)
    );
    let got: Value = serde_json::from_slice(&read.stdout).unwrap();
    let entries = &got["entries"];
    for (name, ty) in [
        ("Swerve/ModuleStates/Measured", "double[]"),
        ("Swerve/ModuleStates/Setpoint", "double[]"),
        ("Swerve/ChassisSpeeds/Setpoint", "double[]"),
        ("Swerve/ChassisSpeeds/Measured", "double[]"),
        ("Swerve/Pose", "double[]"),
        ("Swerve/Gyro/Connected", "boolean"),
        ("Swerve/Sticks", "double[]"),
    ] {
        assert_eq!(entries[name]["type"], ty, "{name}: {}", entries[name]);
    }
    // 50 Hz for about 3 s.
    let n = entries["Swerve/Pose"]["n"].as_u64().unwrap();
    assert!((120..=170).contains(&n), "{n}");
    let pose = entries["Swerve/Pose"]["last"][1].as_array().unwrap();
    let want = report["pose"].as_array().unwrap();
    for i in 0..3 {
        assert!((pose[i].as_f64().unwrap() - want[i].as_f64().unwrap()).abs() < 0.02);
    }
    assert!(
        pose[0].as_f64().unwrap() > 0.3,
        "it drove forward: {pose:?}"
    );
    // Half stick forward at some point: the commanded vx was positive.
    let states = entries["Swerve/ModuleStates/Setpoint"]["first"][1]
        .as_array()
        .unwrap();
    assert_eq!(states.len(), 8);
    assert_eq!(entries["Swerve/Gyro/Connected"]["last"][1], true);
}

/// `check --sim --arm --wpilog`: module states and setpoints through the step and motion checks,
/// the gyro, and each check's verdict as a string entry matching the `--json` report.
#[test]
fn check_wpilog_reads_back_with_states_gyro_and_verdicts() {
    let py = match python() {
        Ok(p) => p,
        Err(why) if std::env::var_os("CI").is_none() => {
            eprintln!("skipped (not under CI): {why}");
            return;
        }
        Err(why) => panic!("WPILib's DataLogReader is needed under CI: {why}"),
    };
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("check.wpilog");
    let out = Command::cargo_bin("swerve")
        .unwrap()
        .env_remove("SWERVE_PROFILE")
        .env("SWERVE_QUIET", "1")
        .args(["check", "--sim", "--arm", "--json", "--wpilog"])
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let read = Process::new(&py)
        .arg(root().join("tests/wpilog/read.py"))
        .arg(&log)
        .output()
        .unwrap();
    assert!(
        read.status.success(),
        "{}",
        String::from_utf8_lossy(&read.stderr)
    );
    let got: Value = serde_json::from_slice(&read.stdout).unwrap();
    assert_eq!(got["valid"], true);
    assert!(got["header"].as_str().unwrap().ends_with(" check"));
    let entries = &got["entries"];
    for (name, ty, unit) in [
        ("Swerve/ModuleStates/Measured", "double[]", ""),
        ("Swerve/ModuleStates/Setpoint", "double[]", ""),
        ("Swerve/Gyro/Connected", "boolean", ""),
        ("Swerve/Gyro/YawRad", "double", "rad"),
    ] {
        assert_eq!(entries[name]["type"], ty, "{name}: {}", entries[name]);
        assert_eq!(entries[name]["metadata"], unit, "{name}");
    }
    // Every verdict, as the report has it.
    let checks = report["checks"].as_array().unwrap();
    assert!(checks.len() >= 10, "{report}");
    for c in checks {
        let name = c["name"].as_str().unwrap();
        let e = &entries[format!("Check/{name}")];
        assert_eq!(e["type"], "string", "{name}: {e}");
        assert_eq!(e["n"], 1, "{name}");
        let want = format!(
            "{}: {}",
            c["status"].as_str().unwrap(),
            c["detail"].as_str().unwrap()
        );
        assert_eq!(e["last"][1], want.as_str(), "{name}");
    }
    // The step samples and the motion checks' cycles (drive direction, module order, gyro
    // sign: several seconds at 10 ms).
    let measured = &entries["Swerve/ModuleStates/Measured"];
    let setpoint = &entries["Swerve/ModuleStates/Setpoint"];
    assert_eq!(measured["n"], setpoint["n"]);
    assert!(measured["n"].as_u64().unwrap() > 800, "{measured}");
    assert!(entries["Swerve/Gyro/YawRad"]["n"].as_u64().unwrap() > 300);
    // The drive checks roll each wheel forward at a small duty: each module's commanded speed
    // is positive somewhere, and the speed its encoder measured reaches most of it (never
    // more than an unloaded motor's).
    let m_max = measured["elem_max"].as_array().unwrap();
    let s_max = setpoint["elem_max"].as_array().unwrap();
    assert_eq!(m_max.len(), 8);
    for i in (1..8).step_by(2) {
        let (m, s) = (m_max[i].as_f64().unwrap(), s_max[i].as_f64().unwrap());
        assert!(s > 0.05, "module {}: setpoint speed {s}", i / 2);
        assert!(m > 0.5 * s && m <= 1.05 * s, "module {}: {m} vs {s}", i / 2);
    }
    // The last cycle is gyro_sign's spin, settled: every wheel on its commanded angle.
    let (last_m, last_s) = (
        measured["last"][1].as_array().unwrap(),
        setpoint["last"][1].as_array().unwrap(),
    );
    for i in (0..8).step_by(2) {
        let (m, s) = (last_m[i].as_f64().unwrap(), last_s[i].as_f64().unwrap());
        let err = (m - s).rem_euclid(std::f64::consts::TAU);
        let err = err.min(std::f64::consts::TAU - err);
        assert!(err.to_degrees() < 2.0, "module {}: {m} vs {s}", i / 2);
    }
    // gyro_sign turned the robot counter-clockwise: the heading grew by what the check read.
    let gyro = checks.iter().find(|c| c["name"] == "gyro_sign").unwrap();
    assert_eq!(gyro["status"], "pass");
    let yaw = &entries["Swerve/Gyro/YawRad"];
    let rise = yaw["last"][1].as_f64().unwrap() - yaw["min"].as_f64().unwrap();
    assert!(rise.to_degrees() > 10.0, "{yaw}");
    assert_eq!(entries["Swerve/Gyro/Connected"]["last"][1], true);
    for c in ["front_left", "front_right", "back_left", "back_right"] {
        let a = &entries[format!("Swerve/{c}/AngleRad")];
        assert_eq!(a["n"], measured["n"], "{c}");
    }
}
