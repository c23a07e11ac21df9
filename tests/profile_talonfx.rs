//! Talon FX robots in the profile: `talonfx` controllers, Kraken X60 / Falcon 500 motors, the
//! spin feedback sensor, the Talon-only and SPARK-only keys (each refused where it does not
//! apply, naming `file:line:col`), the shipped `profiles/mk4i-kraken-pigeon2.toml`, the
//! configuration the tool will apply (`profile::talonfx`), and the procedures that cannot drive
//! a Talon FX yet refusing clearly (exit 2).
#![allow(clippy::float_cmp)] // datasheet figures and ratios of 1: exact by design

use std::process::Command;

use swerve_bringup::devices::ctre_phoenix::talonfx::FeedbackSource;
use swerve_bringup::profile::{self, Motor, MotorController, Severity, SpinFeedback, talonfx};

const SHIPPED: &str = include_str!("../profiles/mk4i-kraken-pigeon2.toml");
/// The shipped profile's feedback line.
const FEEDBACK: &str = "spin_feedback = \"remote-cancoder\"";

/// `line:col` (1-based) of the first `needle` in `text`, or of its part after `=` and a space
/// when it is a `key = value` line.
fn loc(text: &str, needle: &str) -> String {
    let skip = needle.find("= ").map_or(0, |i| i + 2);
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} not in text"))
        + skip;
    let line = text[..at].matches('\n').count() + 1;
    let col = at - text[..at].rfind('\n').map_or(0, |i| i + 1) + 1;
    format!("{line}:{col}")
}

/// The rendered errors of `text` (which must not load).
fn refused(text: &str) -> String {
    let (p, report) = profile::check_text(text, "t.toml");
    assert!(p.is_none(), "loaded, but should not have");
    report.render()
}

fn shipped() -> profile::Profile {
    let (p, report) = profile::check_text(SHIPPED, "mk4i-kraken-pigeon2.toml");
    p.unwrap_or_else(|| panic!("{}", report.render()))
}

#[test]
fn the_shipped_ctre_profile_is_talonfx_kraken_cancoders_and_a_pigeon2() {
    let p = shipped();
    assert_eq!(p.drivetrain.drive_controller, MotorController::TalonFx);
    assert_eq!(p.drivetrain.spin_controller, MotorController::TalonFx);
    assert_eq!(p.drivetrain.drive_motor, Motor::KrakenX60);
    assert_eq!(p.drivetrain.spin_feedback, SpinFeedback::RemoteCancoder);
    assert_eq!(p.drivetrain.module_type.as_deref(), Some("sds-mk4i-l2"));
    assert_eq!(p.spin.current_limit_a, 60);
    assert_eq!(p.drive.current_limit_a, 120);
    assert_eq!(p.drive.supply_current_limit_a, Some(70));
    assert!(matches!(p.gyro.kind, profile::GyroKind::Pigeon2 { id: 1 }));
    // Talons share one ID space; CANcoders, the Pigeon 2 and Talons are separate ones.
    assert_eq!(p.can_devices().len(), 4 * 3 + 1);
    assert!(p.all_calibrated());
    assert_eq!(p.spares().count(), 1);
}

#[test]
fn talonfx_and_talon_fx_are_the_same_controller_and_defaults_follow_ctre() {
    let strip = |t: &str| {
        t.lines()
            .filter(|l| !l.starts_with("current_limit_a") && !l.starts_with("supply_current"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let a = profile::check_text(&strip(SHIPPED), "a.toml").0.unwrap();
    let b = profile::check_text(
        &strip(&SHIPPED.replace("\"talonfx\"", "\"talon-fx\"")),
        "b.toml",
    )
    .0
    .unwrap();
    assert_eq!(a, b);
    // Defaults on a Talon FX: Tuner X's generator (steer stator 60 A, drive kSlipCurrent 120 A,
    // supply 70 A), not the SPARK template's 20 / 50 A.
    assert_eq!((a.spin.current_limit_a, a.drive.current_limit_a), (60, 120));
    assert_eq!(
        (
            a.spin.supply_current_limit_a,
            a.drive.supply_current_limit_a
        ),
        (Some(70), Some(70))
    );
}

#[test]
fn motor_figures_are_the_datasheets() {
    // CTRE "Announcing Kraken X60" (trapezoidal), as WPILib's DCMotor.getKrakenX60 cites it;
    // Falcon 500: WPILib DCMotor.getFalcon500.
    assert_eq!(Motor::KrakenX60.free_speed_rpm(), 6000.0);
    assert_eq!(Motor::KrakenX60.stall(), (7.09, 366.0));
    assert_eq!(Motor::Falcon500.free_speed_rpm(), 6380.0);
    assert_eq!(Motor::Falcon500.stall(), (4.69, 257.0));
    let falcon = SHIPPED.replace("\"kraken-x60\"", "\"falcon-500\"");
    let p = profile::check_text(&falcon, "f.toml").0.unwrap();
    assert_eq!(p.drivetrain.spin_motor, Motor::Falcon500);
}

#[test]
fn the_configuration_the_tool_will_apply_translates_the_profile() {
    let p = shipped();
    let fl = p.corner("front_left").unwrap();
    let steer = 150.0 / 7.0;
    // Spin loop on the CANcoder: module rotations, rotor-to-sensor = the steer ratio, gains in
    // volts per module rotation, and the device itself inverted (the CANcoder does not follow
    // a software negation of the motor).
    let s = talonfx::spin_config(&p, fl);
    assert_eq!(s.feedback, FeedbackSource::RemoteCancoder { id: 11 });
    assert!((s.rotor_to_sensor_ratio - steer).abs() < 1e-12);
    assert_eq!(s.sensor_to_mechanism_ratio, 1.0);
    assert!((s.slot0.kp - 0.25 * 12.0 * steer).abs() < 1e-9, "{s:?}");
    assert!(s.clockwise_positive, "MK4i: spin_inverted");
    assert!(!s.continuous_wrap);
    assert!(s.brake);
    assert_eq!(s.stator_current_limit_a, Some(60.0));
    assert_eq!(s.supply_current_limit_a, Some(70.0));
    assert_eq!(s.peak_voltage_v, 16.0);
    s.validate().unwrap();
    // Drive: rotor, motor rotations per second, volts per rps; inversion in software.
    let d = talonfx::drive_config(&p, fl);
    assert_eq!(d.feedback, FeedbackSource::Rotor);
    assert_eq!(
        (d.sensor_to_mechanism_ratio, d.rotor_to_sensor_ratio),
        (1.0, 1.0)
    );
    assert!((d.slot0.kv - 0.01 * 12.0).abs() < 1e-12);
    assert!((d.slot0.kp - 0.0019 * 12.0).abs() < 1e-12);
    assert!(!d.clockwise_positive);
    assert_eq!(d.stator_current_limit_a, Some(120.0));
    // Rotor feedback for spin: motor rotations, like a SPARK; inversion back in software.
    let rotor = SHIPPED.replace(FEEDBACK, "spin_feedback = \"rotor\"");
    let p = profile::check_text(&rotor, "r.toml").0.unwrap();
    let s = talonfx::spin_config(&p, p.corner("back_right").unwrap());
    assert_eq!(s.feedback, FeedbackSource::Rotor);
    assert_eq!(s.rotor_to_sensor_ratio, 1.0);
    assert!((s.slot0.kp - 0.25 * 12.0).abs() < 1e-12);
    assert!(!s.clockwise_positive);
    // Voltage compensation sets the volts a duty of 1 means, and the peak.
    let comp = SHIPPED.replace("kv = 0.01 ", "voltage_compensation_v = 10.0\nkv = 0.01 ");
    let p = profile::check_text(&comp, "c.toml").0.unwrap();
    let d = talonfx::drive_config(&p, p.corner("front_left").unwrap());
    assert!((d.slot0.kv - 0.1).abs() < 1e-12);
    assert_eq!(d.peak_voltage_v, 10.0);
}

#[test]
fn fused_cancoder_needs_pro_and_says_it_falls_back() {
    let fused = SHIPPED.replace(FEEDBACK, "spin_feedback = \"fused-cancoder\"");
    let (p, report) = profile::check_text(&fused, "t.toml");
    let p = p.expect("fused-cancoder loads (with a warning)");
    assert_eq!(
        talonfx::spin_config(&p, p.corner("front_right").unwrap()).feedback,
        FeedbackSource::FusedCancoder { id: 12 }
    );
    let w: Vec<_> = report.warnings().collect();
    assert_eq!(w.len(), 1, "{}", report.render());
    let r = report.render();
    assert!(r.contains("Phoenix Pro"), "{r}");
    assert!(r.contains("falls back to remote-cancoder"), "{r}");
    assert!(
        r.contains(&format!(
            "t.toml:{}",
            loc(&fused, "spin_feedback = \"fused")
        )),
        "{r}"
    );
}

#[test]
#[allow(clippy::too_many_lines)] // one case per key
fn talon_and_spark_keys_are_refused_where_they_do_not_apply_naming_the_place() {
    // An unknown feedback: did-you-mean, at the value.
    let t = SHIPPED.replace(FEEDBACK, "spin_feedback = \"remote-cancodr\"");
    let r = refused(&t);
    assert!(r.contains("did you mean \"remote-cancoder\""), "{r}");
    assert!(
        r.contains(&format!(
            "t.toml:{}",
            loc(&t, "spin_feedback = \"remote-cancodr")
        )),
        "{r}"
    );
    // spin_feedback on a SPARK spin motor.
    let t = SHIPPED
        .replace(
            "spin_controller = \"talonfx\"",
            "spin_controller = \"spark-max\"",
        )
        .replace("spin_motor = \"kraken-x60\"", "spin_motor = \"neo\"")
        .replace(
            "supply_current_limit_a = 70  # supply limit: Phoenix",
            "# Phoenix",
        );
    let r = refused(&t);
    assert!(
        r.contains("`drivetrain.spin_feedback` is a Talon FX setting"),
        "{r}"
    );
    assert!(r.contains(&format!("t.toml:{}", loc(&t, FEEDBACK))), "{r}");
    // A supply limit on a SPARK.
    let t = SHIPPED
        .replace(
            "spin_controller = \"talonfx\"",
            "spin_controller = \"spark-max\"",
        )
        .replace("spin_motor = \"kraken-x60\"", "spin_motor = \"neo\"")
        .replace(FEEDBACK, "");
    let r = refused(&t);
    assert!(r.contains("a spark-max has no supply current limit"), "{r}");
    assert!(
        r.contains(&format!(
            "t.toml:{}",
            loc(&t, "supply_current_limit_a = 70")
        )),
        "{r}"
    );
    // A free-speed limit on a Talon.
    let t = SHIPPED.replace(
        "current_limit_a = 120 ",
        "free_current_limit_a = 40\ncurrent_limit_a = 120 ",
    );
    let r = refused(&t);
    assert!(
        r.contains("a Talon FX has no free-speed current limit"),
        "{r}"
    );
    assert!(
        r.contains(&format!("t.toml:{}", loc(&t, "free_current_limit_a = 40"))),
        "{r}"
    );
    // A closed-loop ramp the tool does not set on a Talon yet.
    let t = SHIPPED.replace(
        "kd = 0.008\nidle",
        "kd = 0.008\nclosed_loop_ramp_s = 0.2\nidle",
    );
    let r = refused(&t);
    assert!(r.contains("closed-loop ramp"), "{r}");
    assert!(
        r.contains(&format!("t.toml:{}", loc(&t, "closed_loop_ramp_s = 0.2"))),
        "{r}"
    );
    // A supply limit out of range.
    let t = SHIPPED.replace(
        "supply_current_limit_a = 70  # supply limit: Tuner",
        "supply_current_limit_a = 900  # supply limit: Tuner",
    );
    let r = refused(&t);
    assert!(
        r.contains("`drive.supply_current_limit_a` = 900 is out of range"),
        "{r}"
    );
    assert!(
        r.contains(&format!(
            "t.toml:{}",
            loc(&t, "supply_current_limit_a = 900")
        )),
        "{r}"
    );
    // The CANcoder loop needs a CANcoder at every corner.
    let t = SHIPPED.replace(
        "encoder = { kind = \"cancoder\", id = 13 }",
        "encoder = { kind = \"canandmag\", id = 13 }",
    );
    let r = refused(&t);
    assert!(
        r.contains("needs a CANcoder at every corner, but corner `back_left` reads a canandmag"),
        "{r}"
    );
    assert!(
        r.contains(&format!(
            "t.toml:{}",
            loc(&t, "encoder = { kind = \"canandmag\"")
        )),
        "{r}"
    );
    // A direction reversed in software only cannot be the Talon's CANcoder loop's: refused at
    // the module's encoder_inverted (positive feedback would run the module away).
    let t = SHIPPED.replacen("encoder_inverted = false", "encoder_inverted = true", 1);
    let r = refused(&t);
    assert!(
        r.contains(
            "has encoder_inverted = true, but drivetrain.spin_feedback = \"remote-cancoder\""
        ) && r.contains("positive feedback")
            && r.contains("SensorDirection"),
        "{r}"
    );
    assert!(
        r.contains(&format!("t.toml:{}", loc(&t, "encoder_inverted = true"))),
        "{r}"
    );
    // On the rotor, the tool's own loop reverses the encoder itself: allowed.
    let rotor = t.replace(FEEDBACK, "spin_feedback = \"rotor\"");
    let (p, report) = profile::check_text(&rotor, "t.toml");
    assert!(p.is_some(), "{}", report.render());
    // Every refusal above is an error, none a warning in disguise.
    let (_, report) = profile::check_text(&t, "t.toml");
    assert!(
        report
            .diagnostics
            .iter()
            .any(|d| d.severity == Severity::Error)
    );
}

#[test]
fn the_cli_checks_the_ctre_profile_and_exits_2_on_a_bad_key() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("ctre.toml");
    std::fs::write(&good, SHIPPED).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(["profile", "check"])
        .arg(&good)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bad = dir.path().join("bad.toml");
    let text = SHIPPED.replace(FEEDBACK, "spin_feedback = \"cancoder\"");
    std::fs::write(&bad, &text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(["profile", "check"])
        .arg(&bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!(
            "bad.toml:{}",
            loc(&text, "spin_feedback = \"cancoder\"")
        )),
        "{err}"
    );
}

/// The procedures that move motors drive a Talon FX through CTRE's Phoenix 6 runtime (the
/// motor-controller seam, `bringup::motor`); on a real robot where that runtime cannot be loaded
/// (here: `SWERVE_PHOENIX_LIB` names an empty folder) they refuse before anything is opened or
/// moves, exit 2, saying what is missing — no "not yet": the procedures drive Talons (under
/// `--sim` the simulator's own Talon FX models, `tests/drive_sim.rs`, `tests/bringup_talon.rs`).
#[test]
fn procedures_that_move_motors_refuse_a_talonfx_robot_without_the_phoenix_runtime_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ctre.toml");
    std::fs::write(&path, SHIPPED).unwrap();
    let empty = dir.path().join("no-phoenix");
    std::fs::create_dir(&empty).unwrap();
    for args in [
        &["step", "--arm"][..],
        &["align", "--arm"],
        &["configure"],
        &["check", "--arm"],
        &["drive", "--arm", "--duration", "1"],
        &["identify", "front_left.spin"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_swerve"))
            .args(args)
            .arg("--profile")
            .arg(&path)
            .env("SWERVE_QUIET", "1")
            .env("SWERVE_PHOENIX_LIB", &empty)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(&format!(
                "`swerve {}` drives this profile's drive and spin motors through CTRE's Phoenix 6 \
                 runtime (Talon FX), which is not available",
                args[0]
            )),
            "{args:?}: {err}"
        );
        assert!(err.contains("SWERVE_PHOENIX_LIB"), "says why: {err}");
        assert!(!err.contains("not yet"), "{err}");
    }
}
