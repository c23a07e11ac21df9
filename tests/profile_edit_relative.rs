//! Saving a profile named by a bare file name, relative to the working directory
//! (`swerve offsets --profile robot.toml --write` run from the profile's directory): the temp
//! file, the rename and the directory sync happen in `.`. Its own test binary, because it
//! changes the process's working directory.

use std::fs;

use swerve_bringup::profile::{ProfileEditor, utc_datetime};

const SEED: &str = include_str!("../profiles/a05annex-mk4-2022.toml");

#[test]
fn a_profile_named_by_a_bare_file_name_is_saved_in_the_working_directory() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("robot.toml"), SEED).unwrap();
    std::env::set_current_dir(dir.path()).unwrap();
    let mut ed = ProfileEditor::open(std::path::Path::new("robot.toml")).unwrap();
    ed.record_offset("front_left", 0.3, 0.05, &utc_datetime(0))
        .unwrap();
    assert!(ed.save().unwrap());
    let text = fs::read_to_string(dir.path().join("robot.toml")).unwrap();
    assert!(text.contains("offset_rotations = 0.3"), "{text}");
    let names: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains("swerve-tmp")), "{names:?}");
}
