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
    ] {
        let origin = format!("profiles/{stem}.toml");
        let p = profile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(&origin))
            .unwrap()
            .profile;
        golden(
            &format!("{stem}.yagsl.json"),
            &export::yagsl_bundle(&p).unwrap(),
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
    assert_eq!(fr["encoder"]["id"], 20);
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
        files["modules/physicalproperties.json"]["conversionFactors"]["drive"]["diameter"]
            .as_f64()
            .unwrap(),
        4.0
    );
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
