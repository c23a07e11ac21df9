//! `swerve characterize` as a user runs it on the simulated seed robot: the done-when of issue
//! 14 (steer kS/kV within 5 %, kA within 15 % of the simulator's truth; gains that settle at
//! least as fast as the seed's Kp 0.25 with at most 10 % overshoot), the refusals, and
//! `--write`.

use std::path::PathBuf;

use assert_cmd::Command;
use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn swerve() -> Command {
    let mut c = Command::cargo_bin("swerve").unwrap();
    c.env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .env("SWERVE_QUIET", "1");
    c
}

fn json(out: &[u8]) -> Value {
    serde_json::from_slice(out)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(out)))
}

fn truth_scenario() -> String {
    root()
        .join("tests/scenarios/truth.toml")
        .display()
        .to_string()
}

/// The simulator's truth for the seed robot's spin motors under `truth.toml`, from the motor
/// model (`sim::motor`): a NEO (5676 rpm at 12 V) turning 0.015 kg·m² through 12.8:1.
fn steer_truth() -> (f64, f64, f64) {
    use swerve_bringup::sim::motor::NeoParams;
    let ff = NeoParams::STEER
        .with_inertia(0.015, 12.8)
        .with_friction(0.25)
        .feedforward();
    (ff.ks, ff.kv, ff.ka)
}

fn pct(got: f64, want: f64) -> f64 {
    ((got - want) / want).abs() * 100.0
}

#[test]
fn steer_sim_json_recovers_the_truth_and_its_gains_beat_the_seeds() {
    let out = swerve()
        .args([
            "characterize",
            "steer",
            "--sim",
            "--arm",
            "--json",
            "--scenario",
        ])
        .arg(truth_scenario())
        .output()
        .unwrap();
    let r = json(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{r:#}");
    assert_eq!(r["schema"], 1);
    assert_eq!(r["kind"], "steer");
    assert!(r["wheel_radius_m"].is_null());
    let (ks, kv, ka) = steer_truth();
    let modules = r["modules"].as_array().unwrap();
    assert_eq!(modules.len(), 4);
    for m in modules {
        let f = |k: &str| m[k].as_f64().unwrap();
        assert!(pct(f("ks"), ks) <= 5.0, "{m:#}");
        assert!(pct(f("kv"), kv) <= 5.0, "{m:#}");
        assert!(pct(f("ka"), ka) <= 15.0, "{m:#}");
        assert!(f("r2") > 0.9 && m["warnings"].is_array() && m["corner"].is_string());
    }
    let g = &r["gains"];
    assert!(g["kp"].as_f64().unwrap() > 0.0, "{g:#}");
    let v = &r["validation"];
    assert_eq!(v["before"]["kp"], 0.25);
    // With 0.25 V of friction the seed's Kp 0.25 stops kS/(0.25·12 V) = 0.083 rotations (2.3°)
    // short: it never settles in the 2° band; the new gains do.
    assert!(v["before"]["settling_s"].is_null(), "{v:#}");
    assert!(v["after"]["settling_s"].as_f64().unwrap() < 0.5, "{v:#}");
    assert!(
        v["after"]["overshoot_pct"].as_f64().unwrap() <= 10.0,
        "{v:#}"
    );
    assert_eq!(v["improved"], true);
}

#[test]
fn steer_gains_on_the_frictionless_default_sim_settle_faster_than_the_seeds() {
    let out = swerve()
        .args(["characterize", "steer", "--sim", "--arm", "--json"])
        .output()
        .unwrap();
    let r = json(&out.stdout);
    let v = &r["validation"];
    let before = v["before"]["settling_s"].as_f64().unwrap();
    let after = v["after"]["settling_s"].as_f64().unwrap();
    assert!(after <= before, "{v:#}");
    assert!(
        v["after"]["overshoot_pct"].as_f64().unwrap() <= 10.0,
        "{v:#}"
    );
    assert_eq!(out.status.code(), Some(0), "{r:#}");
}

#[test]
fn refusals_exit_2_and_say_why() {
    for (args, needle) in [
        (vec!["characterize", "steer", "--sim"], "--arm"),
        (
            vec!["characterize", "drive", "--sim", "--arm"],
            "--on-floor",
        ),
        (
            vec!["characterize", "wheel-radius", "--sim", "--arm"],
            "--on-floor",
        ),
        (
            vec!["characterize", "steer", "--sim", "--arm", "--write"],
            "--profile",
        ),
        (
            vec![
                "characterize",
                "wheel-radius",
                "--sim",
                "--arm",
                "--on-floor",
                "--wpilog",
                "x.wpilog",
            ],
            "--wpilog",
        ),
        (
            vec!["characterize", "steer", "--sim", "--arm", "--ramp=-1"],
            "--ramp",
        ),
    ] {
        let out = swerve().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn write_records_the_gains_keeping_comments() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot.toml");
    let original = std::fs::read_to_string(root().join("profiles/a05annex-mk4-2022.toml")).unwrap();
    std::fs::write(&path, &original).unwrap();
    let out = swerve()
        .args([
            "characterize",
            "steer",
            "--sim",
            "--arm",
            "--write",
            "--scenario",
        ])
        .arg(truth_scenario())
        .arg("--profile")
        .arg(&path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("wrote "), "{stdout}");
    let text = std::fs::read_to_string(&path).unwrap();
    let p = swerve_bringup::profile::load(&path).unwrap().profile;
    assert!(p.spin.kp > 0.25 && p.spin.kd > 0.0, "{text}");
    assert!(text.contains("# swerve characterize steer"), "{text}");
    assert!(text.contains("was 0.25"), "{text}");
    // Every other comment survives.
    assert!(text.contains("# \"brake\" | \"coast\" (template: kBrake)"));
    assert!(text.contains("# REV template's 1/free speed"));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("robot.toml.bak")).unwrap(),
        original
    );
    // The history entry: one per changed key, at the top level, parsed back.
    assert!(text.contains("\n[[history]]\n"), "{text}");
    assert_eq!(p.history.len(), 2, "{text}");
    let (kp, kd) = (&p.history[0], &p.history[1]);
    assert_eq!(kp.command, "swerve characterize steer");
    assert_eq!((kp.key.as_str(), kd.key.as_str()), ("spin.kp", "spin.kd"));
    assert_eq!(kp.from, Some(0.25));
    assert_eq!((kp.to, kd.to), (p.spin.kp, p.spin.kd));
    assert!(kp.at.ends_with('Z') && kp.at == kd.at, "{}", kp.at);
    // A second --write appends (nothing before it rewritten): from is the first run's value.
    let out = swerve()
        .args(["characterize", "steer", "--sim", "--arm", "--write"])
        .arg("--scenario")
        .arg(truth_scenario())
        .arg("--profile")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let again = swerve_bringup::profile::load(&path).unwrap().profile;
    assert_eq!(again.history.len(), 4);
    assert_eq!(again.history[..2], p.history[..]);
    assert_eq!(again.history[2].from, Some(p.spin.kp));
}

#[test]
fn report_plots_every_module_inline() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("steer.html");
    let out = swerve()
        .args(["characterize", "steer", "--sim", "--arm", "--no-validate"])
        .args(["--quasistatic-time", "4", "--report"])
        .arg(&html)
        .arg("--scenario")
        .arg(truth_scenario())
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(text.starts_with("<!DOCTYPE html>") && text.trim_end().ends_with("</html>"));
    // Three plots per module: velocity against voltage, acceleration, residuals.
    assert_eq!(text.matches("<svg ").count(), 12);
    assert_eq!(text.matches("</svg>").count(), 12);
    for c in ["front_left", "front_right", "back_left", "back_right"] {
        assert!(text.contains(&format!("<h2>{c}</h2>")), "{c}");
    }
    assert!(text.contains("velocity against voltage") && text.contains("residuals"));
    assert!(!text.contains("NaN") && !text.contains("inf"));
    assert!(
        !text.contains("http://") || text.matches("http://").count() == 12,
        "no external links but the SVG namespace"
    );
}
