//! Comment-preserving, atomic profile edits: round trips keep every untouched byte, failures
//! leave the original intact, concurrent changes are refused.

use std::fs;
use std::path::{Path, PathBuf};

use swerve_bringup::profile::{self, EditError, ProfileEditor, utc_datetime};

const SEED: &str = include_str!("../profiles/a05annex-mk4-2022.toml");

fn setup(text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot.toml");
    fs::write(&path, text).unwrap();
    (dir, path)
}

fn dir_names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

#[test]
fn record_offset_changes_only_the_offset_and_appends_history_after_the_modules_last_entry() {
    let (dir, path) = setup(SEED);
    let mut ed = ProfileEditor::open(&path).unwrap();
    let at = utc_datetime(1_797_156_000); // 2026-12-13T10:00:00Z
    let rec = ed.record_offset("back_left", 0.8201, 0.04, &at).unwrap();
    assert_eq!(rec.module, "MK4-03");
    assert_eq!(
        rec.previous_rotations.map(|r| (r * 1e4).round() / 1e4),
        Some(0.813)
    );
    assert!(ed.save().unwrap());

    // Expected: the module's offset line replaced, one history block inserted after its last
    // history entry; every other byte identical.
    let module_at = SEED
        .find("[modules.\"MK4-03\"]\noffset_rotations = 0.8130\n")
        .unwrap();
    let mut expected = SEED.to_string();
    let line = "offset_rotations = 0.8130\n";
    let off = module_at + "[modules.\"MK4-03\"]\n".len();
    expected.replace_range(off..off + line.len(), "offset_rotations = 0.8201\n");
    let next = expected.find("\n[modules.\"MK4-04\"]").unwrap();
    expected.insert_str(
        next,
        "\n[[modules.\"MK4-03\".history]]\nat = 2026-12-13T10:00:00Z\noffset_rotations = 0.8201\nspread_deg = 0.04\ncorner = \"back_left\"\n",
    );
    assert_eq!(fs::read_to_string(&path).unwrap(), expected);
    assert_eq!(
        fs::read_to_string(dir.path().join("robot.toml.bak")).unwrap(),
        SEED,
        "previous file kept as .bak"
    );
    assert_eq!(
        dir_names(dir.path()),
        ["robot.toml", "robot.toml.bak"],
        "no temp file left behind"
    );

    let loaded = profile::load(&path).unwrap();
    let c = loaded.profile.corner("back_left").unwrap();
    assert!((c.calibration.offset_rotations().unwrap() - 0.8201).abs() < 1e-12);
    let m = loaded.profile.module("MK4-03").unwrap();
    assert_eq!(m.history.len(), 2, "history appended, not rewritten");
    assert_eq!(m.history[0].at, "2026-12-12T10:04:00Z");
    assert_eq!(m.history[1].at, "2026-12-13T10:00:00Z");
    assert_eq!(
        loaded.report.warnings().count(),
        0,
        "{}",
        loaded.report.render()
    );
}

#[test]
fn replacing_a_value_keeps_its_trailing_comment() {
    let text = include_str!("fixtures/profiles/valid/minimal-two-corners.toml").replace(
        "[modules.A]\noffset_rotations = 0.25\n",
        "[modules.A]\noffset_rotations   = 0.25    # measured on the bench\n",
    );
    let (_dir, path) = setup(&text);
    let mut ed = ProfileEditor::open(&path).unwrap();
    ed.record_offset("front_left", -0.5, 0.1, &utc_datetime(0))
        .unwrap();
    ed.save().unwrap();
    let out = fs::read_to_string(&path).unwrap();
    assert!(
        out.contains("[modules.A]\noffset_rotations   = 0.5    # measured on the bench\n"),
        "{out}"
    );
    // A module without history gets a new [[…history]] section right after its table.
    assert!(out.contains("# measured on the bench\n\n[[modules.A.history]]\nat = 1970-01-01T00:00:00Z\noffset_rotations = 0.5\nspread_deg = 0.1\ncorner = \"front_left\"\n\n[modules.B]"), "{out}");
}

#[test]
fn repeated_records_append_in_order_and_never_touch_old_entries() {
    let (_dir, path) = setup(SEED);
    for (i, off) in [0.11, 0.12, 0.13].into_iter().enumerate() {
        let mut ed = ProfileEditor::open(&path).unwrap();
        ed.record_offset(
            "front_left",
            off,
            0.05,
            &utc_datetime(1_797_156_000 + i as i64 * 60),
        )
        .unwrap();
        ed.save().unwrap();
    }
    let text = fs::read_to_string(&path).unwrap();
    // The original entry is still there, byte for byte.
    assert!(text.contains("[[modules.\"MK4-04\".history]]\nat = 2026-12-12T10:06:00Z\noffset_rotations = 0.1042\nspread_deg = 0.07\ncorner = \"front_left\"\n"));
    let p = profile::load(&path).unwrap().profile;
    let h = &p.module("MK4-04").unwrap().history;
    let offs: Vec<f64> = h
        .iter()
        .map(|e| (e.offset_rad / std::f64::consts::TAU * 1e4).round() / 1e4)
        .collect();
    assert_eq!(offs, [0.1042, 0.11, 0.12, 0.13]);
}

#[test]
fn inline_module_tables_get_an_inline_history_array() {
    let text = include_str!("fixtures/profiles/valid/minimal-two-corners.toml").replace(
        "[modules.A]\noffset_rotations = 0.25\n\n[modules.B]\noffset_rotations = 0.75\n",
        "[modules]\nA = { offset_rotations = 0.25 }\nB = { offset_rotations = 0.75 }\n",
    );
    let (_dir, path) = setup(&text);
    let mut ed = ProfileEditor::open(&path).unwrap();
    ed.record_offset("back_right", 0.7, 0.0, &utc_datetime(0))
        .unwrap();
    ed.save().unwrap();
    let p = profile::load(&path).unwrap().profile;
    assert_eq!(p.module("B").unwrap().history.len(), 1);
    assert!(
        fs::read_to_string(&path)
            .unwrap()
            .contains("A = { offset_rotations = 0.25 }\n")
    );
}

#[test]
fn swap_installs_a_spare_and_its_calibration_applies_at_once() {
    let text = SEED.replace(
        "module = \"MK4-04\"\n",
        "module = \"MK4-04\"           # the one with the scratched plate\n",
    );
    let (dir, path) = setup(&text);
    let mut ed = ProfileEditor::open(&path).unwrap();
    let s = ed.swap("front_left", "MK4-05", false).unwrap();
    assert_eq!(s.previous, "MK4-04");
    assert_eq!(
        s.offset_rotations.map(|r| (r * 1e4).round() / 1e4),
        Some(0.5527)
    );
    assert_eq!(ed.changes().len(), 1);
    assert_eq!(
        ed.changes()[0].to_string(),
        "corners.front_left.module: \"MK4-04\" -> \"MK4-05\""
    );
    ed.save().unwrap();
    let out = fs::read_to_string(&path).unwrap();
    assert_eq!(
        out,
        text.replace(
            "module = \"MK4-04\"           #",
            "module = \"MK4-05\"           #"
        )
    );
    let p = profile::load(&path).unwrap().profile;
    let c = p.corner("front_left").unwrap();
    assert_eq!(c.module, "MK4-05");
    assert_eq!(c.calibration, p.module("MK4-05").unwrap().calibration);
    assert_eq!(
        p.spares().map(|m| m.serial.as_str()).collect::<Vec<_>>(),
        ["MK4-04"]
    );
    assert!(dir.path().join("robot.toml.bak").exists());
}

#[test]
fn swap_refuses_uncalibrated_modules_unless_forced() {
    let text = SEED.replace("[modules.\"MK4-05\"]           # the spare, calibrated on the bench so it can go in at any corner\noffset_rotations = 0.5527\n", "[modules.\"MK4-05\"]\n");
    // The spare now has history but no offset: still "never calibrated" for driving purposes.
    let text = text.replace("[[modules.\"MK4-05\".history]]\nat = 2026-12-12T10:30:00Z\noffset_rotations = 0.5527\nspread_deg = 0.06\ncorner = \"front_left\"\n", "");
    let (_dir, path) = setup(&text);
    let mut ed = ProfileEditor::open(&path).unwrap();
    let err = ed.swap("front_left", "MK4-05", false).unwrap_err();
    assert!(matches!(err, EditError::Uncalibrated { .. }), "{err}");
    assert!(err.to_string().contains("--force"));
    ed.swap("front_left", "MK4-05", true).unwrap();
    ed.save().unwrap();
    assert_eq!(
        profile::load(&path)
            .unwrap()
            .profile
            .corner("front_left")
            .unwrap()
            .calibration
            .offset_rad,
        None
    );
}

#[test]
fn swap_refuses_unknown_names_and_a_module_installed_elsewhere() {
    let (dir, path) = setup(SEED);
    let mut ed = ProfileEditor::open(&path).unwrap();
    let e = ed.swap("front_lft", "MK4-05", false).unwrap_err();
    assert_eq!(
        e.to_string(),
        "no corner `front_lft` in the profile; did you mean `front_left`?"
    );
    let e = ed.swap("front_left", "MK4-5", false).unwrap_err();
    assert_eq!(
        e.to_string(),
        "no module \"MK4-5\" in the module library; did you mean `MK4-05`?"
    );
    let e = ed.swap("front_left", "MK4-01", false).unwrap_err();
    assert!(
        matches!(e, EditError::AlreadyInstalled { ref corner, .. } if corner == "front_right"),
        "{e}"
    );
    // Swapping in what is already there changes nothing and writes nothing.
    ed.swap("front_left", "MK4-04", false).unwrap();
    assert!(!ed.save().unwrap());
    assert_eq!(dir_names(dir.path()), ["robot.toml"]);
}

#[test]
fn a_failure_between_temp_write_and_rename_leaves_the_original_intact_and_no_temp_file() {
    let (dir, path) = setup(SEED);
    let mut ed = ProfileEditor::open(&path).unwrap();
    ed.record_offset("front_right", 0.4, 0.05, &utc_datetime(0))
        .unwrap();
    let seen = std::sync::Arc::new(std::sync::Mutex::new(None));
    let seen2 = seen.clone();
    ed.set_before_rename_hook(Box::new(move |tmp| {
        // The temp file is complete and in the same directory as the profile.
        *seen2.lock().unwrap() = Some((tmp.to_path_buf(), fs::read_to_string(tmp).unwrap()));
        Err(std::io::Error::other("injected: power cut"))
    }));
    let err = ed.save().unwrap_err();
    assert!(err.to_string().contains("injected: power cut"), "{err}");
    let (tmp, tmp_text) = seen.lock().unwrap().clone().unwrap();
    assert_eq!(tmp.parent(), path.parent());
    assert!(tmp_text.contains("offset_rotations = 0.4\n"));
    assert_eq!(fs::read_to_string(&path).unwrap(), SEED);
    assert_eq!(
        dir_names(dir.path()),
        ["robot.toml"],
        "no temp file and no backup left behind"
    );
}

#[test]
fn refuses_to_write_when_the_file_changed_on_disk_after_it_was_read() {
    let (dir, path) = setup(SEED);
    let mut ed = ProfileEditor::open(&path).unwrap();
    ed.swap("front_left", "MK4-05", false).unwrap();
    let theirs = SEED.replace("name = \"A05annex 2022\"", "name = \"edited in vim\"");
    fs::write(&path, &theirs).unwrap();
    let err = ed.save().unwrap_err();
    assert!(matches!(err, EditError::ChangedOnDisk { .. }), "{err}");
    assert_eq!(
        fs::read_to_string(&path).unwrap(),
        theirs,
        "the other edit survives"
    );
    assert_eq!(dir_names(dir.path()), ["robot.toml"]);
}

#[test]
fn refuses_when_the_file_changes_between_temp_write_and_rename() {
    let (dir, path) = setup(SEED);
    let mut ed = ProfileEditor::open(&path).unwrap();
    ed.swap("front_left", "MK4-05", false).unwrap();
    let p2 = path.clone();
    ed.set_before_rename_hook(Box::new(move |_| fs::write(&p2, "# someone else\n")));
    assert!(matches!(
        ed.save().unwrap_err(),
        EditError::ChangedOnDisk { .. }
    ));
    assert_eq!(fs::read_to_string(&path).unwrap(), "# someone else\n");
    assert_eq!(dir_names(dir.path()), ["robot.toml"]);
}

#[test]
fn an_invalid_profile_cannot_be_opened_for_editing() {
    let (_dir, path) = setup(&SEED.replace("drive_id = 7", "drive_id = 70"));
    match ProfileEditor::open(&path).unwrap_err() {
        EditError::Invalid(report) => {
            assert!(report.render().contains("CAN ID 70 is out of range"));
        }
        e => panic!("{e}"),
    }
}

#[test]
fn bad_measurements_are_refused() {
    let (_dir, path) = setup(SEED);
    let mut ed = ProfileEditor::open(&path).unwrap();
    assert!(matches!(
        ed.record_offset("front_left", f64::NAN, 0.1, &utc_datetime(0)),
        Err(EditError::BadOffset(_))
    ));
    assert!(matches!(
        ed.record_offset("front_left", 0.1, -1.0, &utc_datetime(0)),
        Err(EditError::BadSpread(_))
    ));
    let local: toml_edit::Datetime = "2026-12-12T10:00:00".parse().unwrap();
    assert!(matches!(
        ed.record_offset("front_left", 0.1, 0.1, &local),
        Err(EditError::BadTimestamp(_))
    ));
    assert!(ed.changes().is_empty());
}

#[cfg(unix)]
#[test]
fn symlinks_are_followed_and_permissions_kept() {
    use std::os::unix::fs::PermissionsExt;
    let (dir, real) = setup(SEED);
    fs::set_permissions(&real, fs::Permissions::from_mode(0o640)).unwrap();
    let link = dir.path().join("link.toml");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let mut ed = ProfileEditor::open(&link).unwrap();
    ed.swap("front_left", "MK4-05", false).unwrap();
    ed.save().unwrap();
    assert!(
        fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink(),
        "the link is still a link"
    );
    assert!(
        fs::read_to_string(&real)
            .unwrap()
            .contains("module = \"MK4-05\"")
    );
    assert_eq!(
        fs::metadata(&real).unwrap().permissions().mode() & 0o777,
        0o640
    );
}

#[test]
fn set_inversions_and_convention_edit_the_installed_module_only() {
    let text = SEED.replace("[modules.\"MK4-02\"]\noffset_rotations = 0.6211\nspin_inverted = false\n", "[modules.\"MK4-02\"]\noffset_rotations = 0.6211\nspin_inverted = false   # checked by hand\n");
    let (_dir, path) = setup(&text);
    let mut ed = ProfileEditor::open(&path).unwrap();
    ed.set_inversions("back_right", Some(true), None, Some(false))
        .unwrap();
    assert_eq!(
        ed.changes().len(),
        1,
        "unchanged flags are not rewritten: {:?}",
        ed.changes()
    );
    ed.set_offset_convention("back_right", profile::OffsetConvention::Device)
        .unwrap();
    ed.save().unwrap();
    let out = fs::read_to_string(&path).unwrap();
    assert!(out.contains("[modules.\"MK4-02\"]\noffset_rotations = 0.6211\nspin_inverted = true   # checked by hand\ndrive_inverted = false\nencoder_inverted = false\noffset_convention = \"device\"\n"), "{out}");
    let p = profile::load(&path).unwrap().profile;
    let c = p.corner("back_right").unwrap();
    assert!(c.calibration.spin_inverted);
    assert_eq!(
        c.calibration.offset_convention,
        profile::OffsetConvention::Device
    );
}

/// `set_motor_gains` (what `characterize --write` uses) appends one top-level `[[history]]`
/// entry per changed key in the same save, after any entries already there (inline ones too),
/// and every untouched line stays.
#[test]
fn set_motor_gains_appends_top_level_history_entries() {
    let inline = SEED.replacen(
        "schema = 1",
        "schema = 1\nhistory = [{ at = 2026-12-01T09:00:00Z, command = \"by hand\", key = \"drive.kp\", to = 0.1 }]",
        1,
    );
    assert_ne!(inline, SEED, "the seed profile starts with schema = 1");
    let (_dir, path) = setup(&inline);
    let mut ed = ProfileEditor::open(&path).unwrap();
    let at = utc_datetime(1_797_156_000); // 2026-12-13T10:00:00Z
    ed.set_motor_gains(
        "drivetrain",
        &[("wheel_diameter_m", 0.099)],
        "swerve characterize wheel-radius",
        &at,
    )
    .unwrap();
    // The new entry is the inline array's second: its change says so.
    assert_eq!(ed.changes().last().unwrap().path, "history[1]");
    assert!(ed.save().unwrap());
    let text = fs::read_to_string(&path).unwrap();
    let p = profile::load(&path).unwrap().profile;
    assert_eq!(p.history.len(), 2, "{text}");
    assert_eq!(p.history[0].command, "by hand");
    let h = &p.history[1];
    assert_eq!(h.at, "2026-12-13T10:00:00Z");
    assert_eq!(h.command, "swerve characterize wheel-radius");
    assert_eq!(h.key, "drivetrain.wheel_diameter_m");
    assert_eq!(h.from, Some(0.1016));
    assert!((h.to - 0.099).abs() < 1e-12);
    assert!((p.drivetrain.wheel_diameter_m - 0.099).abs() < 1e-12);
    // Nothing else moved: every line of the original but the changed one is still there.
    let changed = text.lines().filter(|l| !inline.contains(*l)).count();
    assert!(changed <= 2, "{text}");
}

/// The first `set_motor_gains` on a profile without a top-level history creates `[[history]]`
/// tables, numbered from 0 in the changes it reports; an old integer value is recorded as its
/// number (`from`), and the changed line's comment says the command, the time and the old value.
#[test]
fn set_motor_gains_starts_the_history_and_records_integer_old_values() {
    assert!(!SEED.contains("[[history]]") && !SEED.contains("\nhistory"));
    let (_dir, path) = setup(&SEED.replacen("ki = 0.0 ", "ki = 1   ", 1));
    let mut ed = ProfileEditor::open(&path).unwrap();
    let at = utc_datetime(1_797_156_000); // 2026-12-13T10:00:00Z
    ed.set_motor_gains(
        "spin",
        &[("kp", 0.312_345_678), ("ki", 0.0)],
        "swerve characterize spin",
        &at,
    )
    .unwrap();
    let paths: Vec<&str> = ed.changes().iter().map(|c| c.path.as_str()).collect();
    assert_eq!(paths, ["spin.kp", "spin.ki", "history[0]", "history[1]"]);
    assert_eq!(ed.changes()[0].new, "0.3123457", "7 significant digits");
    assert!(
        ed.text()
            .contains("kp = 0.3123457 # swerve characterize spin 2026-12-13T10:00:00Z, was 0.25"),
        "{}",
        ed.text()
    );
    assert!(ed.save().unwrap());
    let text = fs::read_to_string(&path).unwrap();
    assert!(text.contains("[[history]]"), "{text}");
    let p = profile::load(&path).unwrap().profile;
    assert_eq!(p.history.len(), 2, "{text}");
    assert_eq!(
        (p.history[0].key.as_str(), p.history[0].from),
        ("spin.kp", Some(0.25))
    );
    assert_eq!(
        (p.history[1].key.as_str(), p.history[1].from),
        ("spin.ki", Some(1.0))
    );
    assert!(p.history[1].to.abs() < f64::MIN_POSITIVE);
}

/// A timestamp must have a date, a time and a UTC offset; any one missing is refused, whatever
/// the others.
#[test]
fn record_offset_refuses_a_timestamp_missing_any_part() {
    let (_dir, path) = setup(SEED);
    let mut ed = ProfileEditor::open(&path).unwrap();
    let full = utc_datetime(1_797_156_000);
    let parts = [
        toml_edit::Datetime { date: None, ..full },
        toml_edit::Datetime { time: None, ..full },
        toml_edit::Datetime {
            offset: None,
            ..full
        },
    ];
    for at in parts {
        assert!(
            matches!(
                ed.record_offset("front_left", 0.25, 0.1, &at),
                Err(EditError::BadTimestamp(_))
            ),
            "{at:?}"
        );
    }
    assert!(ed.changes().is_empty());
    assert!(ed.record_offset("front_left", 0.25, 0.1, &full).is_ok());
}

/// The history index in the reported change is the new entry's position (after the entry a
/// module already has); an inline module's history stays an inline array, written inline, and
/// a second record appends to it instead of replacing it.
#[test]
fn recorded_history_entries_are_appended_and_numbered() {
    let (_dir, path) = setup(SEED);
    let mut ed = ProfileEditor::open(&path).unwrap();
    ed.record_offset("front_left", 0.3, 0.05, &utc_datetime(0))
        .unwrap();
    let paths: Vec<&str> = ed.changes().iter().map(|c| c.path.as_str()).collect();
    assert_eq!(
        paths,
        [
            "modules.MK4-04.offset_rotations",
            "modules.MK4-04.history[1]"
        ]
    );

    let text = include_str!("fixtures/profiles/valid/minimal-two-corners.toml").replace(
        "[modules.A]\noffset_rotations = 0.25\n\n[modules.B]\noffset_rotations = 0.75\n",
        "[modules]\nA = { offset_rotations = 0.25 }\nB = { offset_rotations = 0.75 }\n",
    );
    let (_dir2, path) = setup(&text);
    for (i, off) in [0.7, 0.8].into_iter().enumerate() {
        let mut ed = ProfileEditor::open(&path).unwrap();
        ed.record_offset("back_right", off, 0.0, &utc_datetime(60 * i as i64))
            .unwrap();
        assert_eq!(
            ed.changes()[1].path,
            format!("modules.B.history[{i}]"),
            "{:?}",
            ed.changes()
        );
        ed.save().unwrap();
    }
    let out = fs::read_to_string(&path).unwrap();
    assert!(
        out.contains("B = { offset_rotations = 0.8 , history = [{ at = 1970-01-01T00:00:00Z, offset_rotations = 0.7, spread_deg = 0.0, corner = \"back_right\" }, { at = 1970-01-01T00:01:00Z, offset_rotations = 0.8, spread_deg = 0.0, corner = \"back_right\" }] }\n"),
        "{out}"
    );
    let p = profile::load(&path).unwrap().profile;
    assert_eq!(p.module("B").unwrap().history.len(), 2);
}

/// `replace_file` creates a file that is not there yet (exports, a first backup): the re-read
/// finding nothing is not an error, and with a backup asked for there is nothing to back up.
#[test]
fn replace_file_creates_a_missing_target() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("new.toml");
    swerve_bringup::profile::edit::replace_file(&target, b"schema = 1\n", None, true, None)
        .unwrap();
    assert_eq!(fs::read(&target).unwrap(), b"schema = 1\n");
    assert!(!dir.path().join("new.toml.bak").exists());
    let left: Vec<_> = fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "no temp file left: {left:?}");
}

/// A write killed between its temp file and the rename leaves `.NAME.swerve-tmp-PID-N`; the next
/// save removes those of processes that are gone (the backup's too), and leaves a live
/// process's, anything that is not a file, and other files. A temp name already taken (here,
/// by this process) is skipped, not an error.
#[test]
fn saving_cleans_up_after_dead_writers_only() {
    let (dir, path) = setup(SEED);
    let d = dir.path();
    let dead = (1_000_000..4_000_000)
        .find(|p| !Path::new(&format!("/proc/{p}")).exists())
        .unwrap();
    let me = std::process::id();
    let stale = [
        format!(".robot.toml.swerve-tmp-{dead}-0"),
        format!(".robot.toml.bak.swerve-tmp-{dead}-3"),
    ];
    let kept = [
        ".robot.toml.swerve-tmp-1-0".to_string(),
        format!(".other.toml.swerve-tmp-{dead}-0"),
        "notes.txt".to_string(),
    ];
    for f in stale.iter().chain(&kept) {
        fs::write(d.join(f), "x").unwrap();
    }
    fs::create_dir(d.join(format!(".robot.toml.swerve-tmp-{dead}-9"))).unwrap();
    // This process's own temp names, taken: the writer must step past them.
    let mine: Vec<PathBuf> = (0..400)
        .map(|n| d.join(format!(".robot.toml.swerve-tmp-{me}-{n}")))
        .collect();
    for f in &mine {
        fs::write(f, "x").unwrap();
    }
    let mut ed = ProfileEditor::open(&path).unwrap();
    ed.record_offset("front_left", 0.3, 0.05, &utc_datetime(0))
        .unwrap();
    assert!(ed.save().unwrap());
    for f in &stale {
        assert!(!d.join(f).exists(), "{f} was left");
    }
    for f in &kept {
        assert!(d.join(f).exists(), "{f} was removed");
    }
    assert!(d.join(format!(".robot.toml.swerve-tmp-{dead}-9")).is_dir());
    assert!(mine.iter().all(|f| fs::read(f).unwrap() == b"x"));
    assert!(
        fs::read_to_string(&path)
            .unwrap()
            .contains("offset_rotations = 0.3")
    );
}
