//! Export golden files: every shipped profile in every format, compared byte for byte with
//! `tests/fixtures/export/`. Set `SWERVE_BLESS=1` to rewrite them after an intended change, then
//! read the diff.
#![allow(clippy::float_cmp)] // exported numbers are rounded to fixed places: exact by design

use std::fs;
use std::path::Path;

use swerve_bringup::profile::{self, export};

fn golden(name: &str, got: &str, failures: &mut Vec<String>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/export")
        .join(name);
    if std::env::var_os("SWERVE_BLESS").is_some() {
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(&path, got).unwrap();
        return;
    }
    match fs::read_to_string(&path) {
        Ok(want) if want == got => {}
        Ok(want) => failures.push(format!("{name} differs:\n--- want\n{want}\n--- got\n{got}")),
        Err(e) => failures.push(format!("{name}: {e}")),
    }
}

#[test]
fn shipped_profiles_export_exactly_as_the_golden_files() {
    let mut failures = Vec::new();
    for stem in [
        "a05annex-mk4-2022",
        "rev-maxswerve-example",
        "redux-mk4i-example",
    ] {
        let origin = format!("profiles/{stem}.toml");
        let p = profile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(&origin))
            .unwrap()
            .profile;
        golden(
            &format!("{stem}.yagsl.json"),
            &export::yagsl_bundle(&p, export::YagslFormat::Current).unwrap(),
            &mut failures,
        );
        // Last season's layout, byte for byte what it was before YAGSL changed its format.
        golden(
            &format!("{stem}.yagsl-2025.json"),
            &export::yagsl_bundle(&p, export::YagslFormat::Classic2025).unwrap(),
            &mut failures,
        );
        golden(
            &format!("{stem}.java"),
            &export::wpilib_java(&p, &origin, "frc.robot", "SwerveConstants").unwrap(),
            &mut failures,
        );
        golden(
            &format!("{stem}.json"),
            &(serde_json::to_string_pretty(&export::json(&p)).unwrap() + "\n"),
            &mut failures,
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

fn seed() -> profile::Profile {
    profile::check_text(
        include_str!("../profiles/a05annex-mk4-2022.toml"),
        "seed.toml",
    )
    .0
    .unwrap()
}

#[test]
fn yagsl_offsets_are_degrees_and_locations_inches() {
    let p = seed();
    let files = export::yagsl(&p).unwrap();
    let fr = &files["modules/frontright.json"];
    // Seed RF: CANcoder 20, module MK4-01 at 0.3765 rotations = 135.54°.
    assert_eq!(fr["absoluteEncoder"]["type"], "cancoder_can");
    assert_eq!(fr["absoluteEncoder"]["id"], 20);
    assert_eq!(fr["absoluteEncoder"]["canbus"], "");
    assert_eq!(fr["absoluteEncoderOffset"].as_f64().unwrap(), 135.54);
    // (+wheelbase/2, −track/2) = (0.287 m, −0.2885 m) = (11.2992 in, −11.3583 in).
    assert_eq!(fr["location"]["front"].as_f64().unwrap(), 11.2992);
    assert_eq!(fr["location"]["left"].as_f64().unwrap(), -11.3583);
    assert_eq!(
        files["swervedrive.json"]["modules"],
        serde_json::json!([
            "frontleft.json",
            "frontright.json",
            "backleft.json",
            "backright.json"
        ])
    );
    assert_eq!(
        files["modules/physicalproperties.json"]["gearing"]["drive"]["diameter"]
            .as_f64()
            .unwrap(),
        4.0
    );
    // The 2025 layout keeps its names.
    let old = export::yagsl_2025(&p).unwrap();
    assert_eq!(old["modules/frontright.json"]["encoder"]["id"], 20);
    assert_eq!(
        old["modules/physicalproperties.json"]["conversionFactors"]["drive"]["diameter"],
        4.0
    );
}

/// The gains come from the profile, in YAMS's units (volts; module rotations for the angle
/// loop): the seed's spin kP 0.25 duty per NEO rotation × 12 V × 12.8 NEO rotations per
/// module rotation = 38.4 V per module rotation.
#[test]
fn yagsl_gains_are_the_profiles_in_yams_units() {
    let p = seed();
    let e = export::yagsl_export(&p, export::YagslFormat::Current).unwrap();
    let pidf = &e.files["modules/pidfproperties.json"];
    assert_eq!(pidf["angle"]["p"].as_f64().unwrap(), 38.4);
    assert_eq!(pidf["angle"]["i"].as_f64().unwrap(), 0.0);
    // The navX on USB is not a gyro YAGSL 2026 configures: "custom", and the export says so.
    assert_eq!(e.files["swervedrive.json"]["gyro"]["type"], "custom");
    assert!(e.notes.iter().any(|n| n.contains("navX")), "{:?}", e.notes);
    // A Falcon 500 is not in YAGSL 2026's motor types: refused, naming the way out.
    let falcon = include_str!("../profiles/a05annex-mk4-2022.toml")
        .replace(
            "drive_controller = \"spark-max\"",
            "drive_controller = \"talon-fx\"",
        )
        .replace("drive_motor = \"neo\"", "drive_motor = \"falcon-500\"");
    if let (Some(p), _) = profile::check_text(&falcon, "falcon.toml") {
        let err = export::yagsl(&p).unwrap_err().to_string();
        assert!(err.contains("--yagsl-format 2025"), "{err}");
        assert!(export::yagsl_2025(&p).is_ok());
    }
}

#[test]
fn an_offset_stored_on_the_device_exports_as_zero_so_it_is_not_applied_twice() {
    let text = include_str!("../profiles/a05annex-mk4-2022.toml").replace(
        "[modules.\"MK4-01\"]\noffset_rotations = 0.3765\n",
        "[modules.\"MK4-01\"]\noffset_rotations = 0.3765\noffset_convention = \"device\"\n",
    );
    let p = profile::check_text(&text, "x.toml").0.unwrap();
    let c = p.corner("front_right").unwrap();
    assert_eq!(c.calibration.software_offset_rad(), Some(0.0));
    assert!(
        c.calibration.offset_rotations().is_some(),
        "the measured value is still recorded"
    );
    assert_eq!(
        export::yagsl(&p).unwrap()["modules/frontright.json"]["absoluteEncoderOffset"]
            .as_f64()
            .unwrap(),
        0.0
    );
    let java = export::wpilib_java(&p, "x.toml", "frc.robot", "C").unwrap();
    assert!(
        java.contains("/** Corner front_right: encoder cancoder, offset stored on the encoder. */"),
        "{java}"
    );
}

#[test]
fn an_uncalibrated_installed_module_is_never_exported_with_a_default_offset() {
    let text = include_str!("../profiles/a05annex-mk4-2022.toml").replace("[modules.\"MK4-02\"]\noffset_rotations = 0.6211\n", "[modules.\"MK4-02\"]\n").replace(
        "[[modules.\"MK4-02\".history]]\nat = 2026-12-12T10:02:00Z\noffset_rotations = 0.6211\nspread_deg = 0.05\ncorner = \"back_right\"\n",
        "",
    );
    let p = profile::check_text(&text, "x.toml").0.unwrap();
    let e = export::yagsl(&p).unwrap_err();
    assert!(
        e.to_string()
            .contains("corner `back_right` has module \"MK4-02\", which has never been calibrated"),
        "{e}"
    );
    assert!(export::wpilib_java(&p, "x", "frc.robot", "C").is_err());
}

#[test]
fn java_offsets_are_radians_and_translations_metres() {
    let java = export::wpilib_java(&seed(), "seed.toml", "frc.robot", "SwerveConstants").unwrap();
    // MK4-04 at front_left: 0.1042 rotations = 0.654707909 rad; position (0.287, 0.2885) m.
    assert!(
        java.contains("          /* offsetRadians */ 0.654707909,\n"),
        "{java}"
    );
    assert!(java.contains("new Translation2d(0.287, 0.2885)"), "{java}");
    assert!(java.contains(
        "public static final Module[] kModules = {kFrontLeft, kFrontRight, kBackLeft, kBackRight};"
    ));
}
