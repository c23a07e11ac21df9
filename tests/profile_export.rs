//! Export golden files: every shipped profile in every format, compared byte for byte with
//! `tests/fixtures/export/`. Set `SWERVE_BLESS=1` to rewrite the files that differ after an
//! intended change (the run still fails, naming them: read the diff, then run again without it).
#![allow(clippy::float_cmp)] // exported numbers are rounded to fixed places: exact by design

use std::fs;
use std::path::Path;

use swerve_bringup::profile::{self, export};

fn golden(name: &str, got: &str, failures: &mut Vec<String>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/export")
        .join(name);
    let want = fs::read_to_string(&path);
    if want.as_deref().is_ok_and(|w| w == got) {
        return;
    }
    if std::env::var_os("SWERVE_BLESS").is_some() {
        // Blessing rewrites the file but never passes: the change must be read and re-run.
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(&path, got).unwrap();
        failures.push(format!(
            "{name}: rewritten (SWERVE_BLESS); read the diff, then run without SWERVE_BLESS"
        ));
        return;
    }
    match want {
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
        "mk4i-kraken-pigeon2",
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
        // CTRE's TunerConstants, for the robots CTRE's swerve API can run.
        if p.drivetrain.drive_controller == profile::MotorController::TalonFx {
            golden(
                &format!("{stem}.TunerConstants.java"),
                &profile::tuner::tuner_constants(
                    &p,
                    &origin,
                    "frc.robot.generated",
                    "TunerConstants",
                )
                .unwrap(),
                &mut failures,
            );
        }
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

/// An oracle the exporter does not share: each shipped profile read as plain TOML (not through
/// `profile::load`), its corners' CAN IDs, modules, offsets and default positions (±wheelbase/2,
/// ±track/2) recomputed here and compared with the JSON and YAGSL exports — so a golden file
/// written wrong by the code under test cannot pass.
#[test]
fn exports_carry_the_profile_as_plain_toml_reads_it() {
    for stem in [
        "a05annex-mk4-2022",
        "rev-maxswerve-example",
        "redux-mk4i-example",
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("profiles/{stem}.toml"));
        let raw: toml::Table = toml::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
        let p = profile::load(&path).unwrap().profile;
        let json = export::json(&p);
        let yagsl = export::yagsl(&p).unwrap();
        let robot = raw["robot"].as_table().unwrap();
        let (wb, tw) = (
            robot["wheelbase_m"].as_float().unwrap(),
            robot["track_width_m"].as_float().unwrap(),
        );
        let corners = raw["corners"].as_table().unwrap();
        assert_eq!(corners.len(), 4, "{stem}");
        for (name, corner) in corners {
            let corner = corner.as_table().unwrap();
            let module = corner["module"].as_str().unwrap();
            let offset = raw["modules"][module]["offset_rotations"]
                .as_float()
                .unwrap();
            let (sx, sy) = match name.as_str() {
                "front_left" => (1.0, 1.0),
                "front_right" => (1.0, -1.0),
                "back_left" => (-1.0, 1.0),
                "back_right" => (-1.0, -1.0),
                other => panic!("{stem}: corner {other}"),
            };
            let (x, y) = (sx * wb / 2.0, sy * tw / 2.0);
            let at = format!("{stem} {name}");
            let in_json = json["profile"]["corners"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| c["name"] == name.as_str())
                .unwrap_or_else(|| panic!("{at}: not in the JSON export"));
            assert_eq!(
                in_json["drive_id"],
                corner["drive_id"].as_integer().unwrap(),
                "{at}"
            );
            assert_eq!(
                in_json["spin_id"],
                corner["spin_id"].as_integer().unwrap(),
                "{at}"
            );
            assert_eq!(in_json["module"], module, "{at}");
            let rad = in_json["calibration"]["offset_rad"].as_f64().unwrap();
            assert!(
                (rad - offset * std::f64::consts::TAU).abs() < 1e-9,
                "{at}: {rad}"
            );
            assert!(
                (in_json["position"]["x_m"].as_f64().unwrap() - x).abs() < 1e-12,
                "{at}"
            );
            assert!(
                (in_json["position"]["y_m"].as_f64().unwrap() - y).abs() < 1e-12,
                "{at}"
            );
            let in_yagsl = &yagsl[&format!("modules/{}.json", name.replace('_', ""))];
            assert_eq!(
                in_yagsl["drive"]["id"],
                corner["drive_id"].as_integer().unwrap(),
                "{at}"
            );
            assert_eq!(
                in_yagsl["angle"]["id"],
                corner["spin_id"].as_integer().unwrap(),
                "{at}"
            );
            let deg = in_yagsl["absoluteEncoderOffset"].as_f64().unwrap();
            assert!((deg - offset * 360.0).abs() < 1e-3, "{at}: {deg}°");
            let inch = |metres: f64| metres / 0.0254;
            assert!(
                (in_yagsl["location"]["front"].as_f64().unwrap() - inch(x)).abs() < 1e-3,
                "{at}"
            );
            assert!(
                (in_yagsl["location"]["left"].as_f64().unwrap() - inch(y)).abs() < 1e-3,
                "{at}"
            );
        }
    }
}

#[test]
fn yagsl_names_the_talonfx_types_of_a_ctre_robot() {
    let p = profile::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/mk4i-kraken-pigeon2.toml"),
    )
    .unwrap()
    .profile;
    let files = export::yagsl(&p).unwrap();
    let fl = &files["modules/frontleft.json"];
    let text = fl.to_string();
    // YAGSL 2026's module.json: `talonfx_krakenx60` for a Kraken X60 on its Talon FX.
    assert!(text.contains("\"talonfx_krakenx60\""), "{text}");
    assert!(text.contains("\"cancoder_can\""), "{text}");
    let sd = files["swervedrive.json"].to_string();
    assert!(sd.contains("pigeon2"), "{sd}");
    // YAGSL 2025 names them its own way (`krakenx60`; a Falcon 500 is `falcon`).
    let old = export::yagsl_2025(&p).unwrap();
    let t = old["modules/frontleft.json"].to_string();
    assert!(t.contains("\"krakenx60\""), "{t}");
}

#[test]
fn tuner_constants_carry_the_profile_in_ctres_terms_and_refuse_what_ctre_cannot_run() {
    let text = include_str!("../profiles/mk4i-kraken-pigeon2.toml");
    let p = profile::check_text(text, "k.toml").0.unwrap();
    let java =
        profile::tuner::tuner_constants(&p, "k.toml", "frc.robot.generated", "TunerConstants")
            .unwrap();
    // MagnetOffset = −(raw reading at forward); the steer gain per azimuth rotation.
    assert!(
        java.contains("kFrontLeftEncoderOffset = Rotations.of(-0.1523)"),
        "{java}"
    );
    assert!(java.contains(".withKP(64.285714286)"), "{java}");
    assert!(java.contains("kSlipCurrent = Amps.of(120.0)"), "{java}");
    assert!(java.contains("SteerFeedbackType.RemoteCANcoder"), "{java}");
    assert!(java.contains("kPigeonId = 1;"), "{java}");
    assert!(java.contains("kBackRightEncoderId = 14;"), "{java}");
    // A side whose modules disagree gets per-module drive inverts.
    let mixed = text.replacen(
        "offset_rotations = 0.8711\nspin_inverted = true\ndrive_inverted = false",
        "offset_rotations = 0.8711\nspin_inverted = true\ndrive_inverted = true",
        1,
    );
    let p = profile::check_text(&mixed, "m.toml").0.unwrap();
    let java = profile::tuner::tuner_constants(&p, "m.toml", "x", "T").unwrap();
    assert!(java.contains("kInvertLeftSide = false"), "{java}");
    assert!(!java.contains("kInvertRightSide"), "{java}");
    // A SPARK robot, a navX or an uncalibrated module: refused, saying why.
    let spark = profile::check_text(include_str!("../profiles/a05annex-mk4-2022.toml"), "s.toml")
        .0
        .unwrap();
    let e = profile::tuner::tuner_constants(&spark, "s", "x", "T").unwrap_err();
    assert!(e.to_string().contains("drives Talon FX motors"), "{e}");
    let uncal = text.replacen("offset_rotations = 0.1523\n", "", 1);
    let p = profile::check_text(&uncal, "u.toml").0.unwrap();
    let e = profile::tuner::tuner_constants(&p, "u", "x", "T").unwrap_err();
    assert!(e.to_string().contains("never been calibrated"), "{e}");
}
