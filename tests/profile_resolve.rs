//! The typed profile: ordering, defaults from geometry, presets, units.
#![allow(clippy::float_cmp)] // positions are halves of decimal inputs: exact

use std::f64::consts::TAU;

use swerve_bringup::profile::{
    self, DeviceKind, DeviceRole, Encoder, GyroKind, MotorController, OffsetConvention, presets,
};

fn six() -> profile::Profile {
    let (p, report) = profile::check_text(
        include_str!("fixtures/profiles/valid/six-corners.toml"),
        "six.toml",
    );
    p.unwrap_or_else(|| panic!("{}", report.render()))
}

#[test]
fn corners_are_in_wpilib_order_then_by_name() {
    let names: Vec<String> = six().corners.iter().map(|c| c.name.clone()).collect();
    assert_eq!(
        names,
        [
            "front_left",
            "front_right",
            "back_left",
            "back_right",
            "middle_left",
            "middle_right"
        ]
    );
    // The seed lists RF, RR, LR, LF in the file; the typed profile is FL, FR, BL, BR.
    let seed = profile::check_text(include_str!("../profiles/a05annex-mk4-2022.toml"), "s")
        .0
        .unwrap();
    let ids: Vec<(u8, u8)> = seed
        .corners
        .iter()
        .map(|c| (c.drive_id, c.spin_id))
        .collect();
    assert_eq!(ids, [(7, 8), (1, 2), (5, 6), (3, 4)]);
}

#[test]
fn default_positions_come_from_wheelbase_and_track_width_in_wpilib_frame() {
    let p = six();
    let pos = |n: &str| {
        let c = p.corner(n).unwrap();
        (c.position.x_m, c.position.y_m)
    };
    // +x forward, +y left: front_left is (+wheelbase/2, +track/2).
    assert_eq!(pos("front_left"), (0.5, 0.3));
    assert_eq!(pos("front_right"), (0.5, -0.3));
    assert_eq!(pos("back_left"), (-0.5, 0.3));
    assert_eq!(pos("back_right"), (-0.5, -0.3));
    assert_eq!(pos("middle_right"), (0.0, -0.3));
}

#[test]
fn presets_fill_ratios_and_explicit_values_win() {
    let p = six();
    let mk4i = presets::preset("sds-mk4i-l3").unwrap();
    assert_eq!(p.drivetrain.steer_ratio, mk4i.steer_ratio);
    assert_eq!(p.drivetrain.drive_ratio, 6.12);
    assert_eq!(
        p.drivetrain.wheel_diameter_m, 0.098,
        "explicit wheel diameter wins"
    );
    assert_eq!(p.drivetrain.drive_controller, MotorController::TalonFx);
    assert_eq!(
        p.drivetrain.spin_controller,
        MotorController::SparkMax,
        "default controller"
    );
    assert!(
        (p.drivetrain.metres_per_drive_rotation() - std::f64::consts::PI * 0.098 / 6.12).abs()
            < 1e-15
    );
}

#[test]
fn offsets_are_radians_and_conventions_are_kept() {
    let p = six();
    let fl = p.corner("front_left").unwrap();
    assert_eq!(fl.encoder, Encoder::Cancoder { id: 22 });
    assert!((fl.calibration.offset_rad.unwrap() - 0.2 * TAU).abs() < 1e-15);
    assert!((fl.calibration.offset_rotations().unwrap() - 0.2).abs() < 1e-15);
    assert_eq!(fl.calibration.offset_convention, OffsetConvention::Device);
    assert_eq!(fl.calibration.software_offset_rad(), Some(0.0));
    let fr = p.corner("front_right").unwrap();
    assert_eq!(fr.calibration.offset_convention, OffsetConvention::Profile);
    assert!((fr.calibration.software_offset_rad().unwrap() - 0.4 * TAU).abs() < 1e-15);
}

#[test]
fn can_devices_list_every_expected_device_with_its_id_space() {
    let p = six();
    let devs = p.can_devices();
    assert_eq!(devs.len(), 6 * 3 + 1);
    assert_eq!(p.gyro.kind, GyroKind::Pigeon2 { id: 1 });
    let gyro = devs.iter().find(|d| d.role == DeviceRole::Gyro).unwrap();
    assert_eq!((gyro.kind, gyro.id), (DeviceKind::CtrePigeon2, 1));
    // Talon FX 1 (drive at middle_right) and Pigeon 2 id 1 coexist: different CTRE models.
    assert!(
        devs.iter()
            .any(|d| d.kind == DeviceKind::CtreTalonFx && d.id == 1)
    );
}

#[test]
fn the_seed_reuses_numbers_across_device_types_without_error() {
    // SPARKs 1–8 and CANcoders 20–23 in the seed; the minimal fixture reuses 1 and 2 for both a
    // SPARK and a CANcoder, which is fine because they are different device types.
    let (p, r) = profile::check_text(
        include_str!("fixtures/profiles/valid/minimal-two-corners.toml"),
        "m",
    );
    assert!(p.is_some(), "{}", r.render());
}

#[test]
fn positions_follow_corner_order_and_calibration_is_reported() {
    let p = six();
    let pos = p.positions();
    assert_eq!(pos.len(), 6);
    assert_eq!((pos[0].x_m, pos[0].y_m), (0.5, 0.3));
    assert!(p.all_calibrated());
    let text = include_str!("fixtures/profiles/valid/minimal-two-corners.toml")
        .replace("[modules.B]\noffset_rotations = 0.75\n", "[modules.B]\n");
    let (q, r) = profile::check_text(&text, "m.toml");
    let q = q.unwrap();
    assert!(!q.all_calibrated());
    assert_eq!(r.warnings().count(), 1);
}

/// `[spin]` and `[drive]`: every key optional, the defaults as `MotorDefaults` cites them (the
/// seed's Kp 0.25; REV's `MAXSwerve` template for the rest, converted to motor units), and the
/// older `drivetrain.spin_kp` still read as `[spin] kp`.
#[test]
fn motor_settings_defaults_and_the_older_spin_kp() {
    use swerve_bringup::profile::IdleMode;
    let text = include_str!("fixtures/profiles/valid/minimal-two-corners.toml");
    assert!(text.contains("spin_kp = 0.25") && !text.contains("[spin]"));
    let (p, report) = profile::check_text(text, "min.toml");
    let p = p.unwrap_or_else(|| panic!("{}", report.render()));
    assert_eq!(p.spin.kp, 0.25);
    assert_eq!((p.spin.ki, p.spin.kd, p.spin.kv), (0.0, 0.0, 0.0));
    assert_eq!(p.spin.idle_mode, IdleMode::Brake);
    assert_eq!(
        (p.spin.current_limit_a, p.spin.free_current_limit_a),
        (20, 20)
    );
    assert_eq!(
        (p.drive.current_limit_a, p.drive.free_current_limit_a),
        (50, 50)
    );
    assert_eq!(p.drive.status_period_ms, 20);
    // 0.04 duty per m/s of wheel speed (REV template), per motor rotation per second.
    let m_per_rot = std::f64::consts::PI * p.drivetrain.wheel_diameter_m / p.drivetrain.drive_ratio;
    assert!((p.drive.kp - 0.04 * m_per_rot).abs() < 1e-15);
    // Full output at the NEO's free speed (5676 rpm).
    assert!((p.drive.kv - 60.0 / 5676.0).abs() < 1e-15);
    // Given explicitly, a key wins; free_current_limit_a follows current_limit_a.
    let text2 = text.replace("spin_kp = 0.25\n", "")
        + "\n[spin]\nkp = 0.4\ncurrent_limit_a = 30\nidle_mode = \"coast\"\n";
    let (p2, report) = profile::check_text(&text2, "min2.toml");
    let p2 = p2.unwrap_or_else(|| panic!("{}", report.render()));
    assert_eq!(p2.spin.kp, 0.4);
    assert_eq!(
        (p2.spin.current_limit_a, p2.spin.free_current_limit_a),
        (30, 30)
    );
    assert_eq!(p2.spin.idle_mode, IdleMode::Coast);
    // Without either, the seed's 0.25.
    let text3 = text.replace("spin_kp = 0.25\n", "");
    assert_eq!(
        profile::check_text(&text3, "min3.toml").0.unwrap().spin.kp,
        0.25
    );
}
