//! `check` names the fault and `check --fix` fixes the profile: for every shipped scenario,
//! `swerve check --sim --arm --aligned --json` on a copy of the seed profile names the fault
//! and its corners in a failing check's detail; where the profile can express the fix,
//! `check --fix --yes` writes it and the next `check` on the same scenario passes (the simulated
//! robot does not follow the profile: the scenarios pin it). Plus seeded random pairs of faults
//! on different corners. `--aligned` (every wheel turned forward by hand first) is what tells
//! crossed motors from crossed encoders, and an offset recorded backwards from an inverted drive.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh copy of the seed profile in its own directory (the `.bak` lands beside it).
fn profile_copy(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swerve-check-fix-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("robot.toml");
    std::fs::copy(root().join("profiles/a05annex-mk4-2022.toml"), &p).unwrap();
    p
}

fn check(profile: &Path, scenario: &Path, fix: bool) -> (i32, Value) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_swerve"));
    cmd.args([
        "check",
        "--sim",
        "--arm",
        "--aligned",
        "--json",
        "--profile",
    ])
    .arg(profile)
    .arg("--scenario")
    .arg(scenario);
    if fix {
        cmd.args(["--fix", "--yes"]);
    }
    let out = cmd.output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!(
            "{e}: {text}\nstderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code().unwrap_or(-1), v)
}

fn failing(v: &Value) -> Vec<&Value> {
    v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["status"] == "fail")
        .collect()
}

/// Runs the loop: the fault named with its corners, then (when `fixable`) fixed and passing.
fn round_trip(tag: &str, scenario: &Path, fault: &str, corners: &[&str], fixable: bool) {
    let p = profile_copy(tag);
    let (rc, v) = check(&p, scenario, fixable);
    assert_eq!(rc, 1, "{tag}: the check must fail: {v:#}");
    let named = failing(&v).into_iter().any(|c| {
        let d = c["detail"].as_str().unwrap();
        d.contains(fault) && corners.iter().all(|k| d.contains(k))
    });
    assert!(
        named,
        "{tag}: no failing check names {fault} at {corners:?}: {v:#}"
    );
    if !fixable {
        assert!(v.get("applied").is_none());
        return;
    }
    assert_eq!(v["applied"]["written"], true, "{tag}: {v:#}");
    assert!(!v["applied"]["edits"].as_array().unwrap().is_empty());
    assert!(
        p.with_extension("toml.bak").exists(),
        "{tag}: the previous profile is kept"
    );
    let (rc, v) = check(&p, scenario, false);
    assert_eq!(rc, 0, "{tag}: after --fix the same robot must pass: {v:#}");
    let _ = std::fs::remove_dir_all(p.parent().unwrap());
}

fn shipped(name: &str) -> PathBuf {
    root().join("tests/scenarios").join(format!("{name}.toml"))
}

macro_rules! loops {
    ($($test:ident: $name:literal, $fault:literal, [$($corner:literal),*], $fixable:literal;)*) => {
        $(
            #[test]
            fn $test() {
                round_trip($name, &shipped($name), $fault, &[$($corner),*], $fixable);
            }
        )*
    };
}

loops! {
    swapped_corners_named_and_fixed: "swapped_corners", "swapped_corners", ["front_left", "front_right"], true;
    swapped_ids_named_and_fixed: "swapped_ids", "swapped_ids", ["front_left"], true;
    swapped_encoders_named_and_fixed: "swapped_encoders", "swapped_encoders", ["front_left", "front_right"], true;
    inverted_spin_named_and_fixed: "inverted_spin", "inverted_spin", ["front_left"], true;
    inverted_encoder_named_and_fixed: "inverted_encoder", "inverted_encoder", ["front_left"], true;
    inverted_drive_named_and_fixed: "inverted_drive", "inverted_drive", ["back_right"], true;
    wrong_steer_ratio_named_and_fixed: "wrong_steer_ratio", "wrong_steer_ratio", ["12.80"], true;
    offset_180_named_and_fixed: "offset_180", "offset_180", ["front_left"], true;
    stale_offsets_named_and_fixed: "stale_offsets", "from the profile's", [], true;
    frozen_encoder_named: "frozen_encoder", "frozen_encoder", ["back_left"], false;
    noisy_encoder_named: "noisy_encoder", "noisy_encoder", ["front_left"], false;
    slipping_magnet_named: "slipping_magnet", "slipping_magnet", ["front_right"], false;
    missing_named: "missing", "missing", ["front_left"], false;
    duplicate_named: "duplicate", "duplicate", ["front_left"], false;
    legacy_firmware_named: "legacy_firmware", "legacy firmware", ["back_right"], false;
    roborio_present_named: "roborio_present", "roboRIO heartbeat", [], false;
}

#[test]
fn crossed_modules_are_never_reported_as_inversions() {
    for name in ["swapped_corners", "swapped_encoders", "swapped_ids"] {
        let p = profile_copy(&format!("never-{name}"));
        let (_, v) = check(&p, &shipped(name), false);
        for c in failing(&v) {
            let d = c["detail"].as_str().unwrap();
            for word in [
                "inverted_spin",
                "inverted_encoder",
                "spin_inverted",
                "encoder_inverted",
            ] {
                assert!(!d.contains(word), "{name}: {}: {d}", c["name"]);
            }
            if let Some(f) = c.get("fix") {
                assert!(
                    !f.to_string().contains("_inverted"),
                    "{name}: {}: {f}",
                    c["name"]
                );
            }
        }
        let _ = std::fs::remove_dir_all(p.parent().unwrap());
    }
}

#[test]
fn a_fix_the_profile_cannot_express_changes_nothing() {
    let p = profile_copy("frozen");
    let before = std::fs::read_to_string(&p).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_swerve"));
    let out = cmd
        .args(["check", "--sim", "--arm", "--fix", "--yes", "--profile"])
        .arg(&p)
        .arg("--scenario")
        .arg(shipped("frozen_encoder"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("frozen_encoder"), "{text}");
    assert!(
        text.contains("fix: Check back_left's absolute encoder"),
        "{text}"
    );
    assert!(
        text.contains("--fix: the failing checks' fixes are not profile edits"),
        "{text}"
    );
    assert_eq!(std::fs::read_to_string(&p).unwrap(), before);
    assert!(!p.with_extension("toml.bak").exists());
    let _ = std::fs::remove_dir_all(p.parent().unwrap());
}

/// One corner's fault, pinned for the seed profile (IDs drive/spin/encoder, recorded offset).
fn corner_fault(kind: &str, corner: &str) -> String {
    let (drive, spin, offset) = match corner {
        "front_right" => (1, 2, 0.3765),
        "back_right" => (3, 4, 0.6211),
        "back_left" => (5, 6, 0.8130),
        _ => (7, 8, 0.1042),
    };
    match kind {
        "swapped_ids" => format!("[wiring.{corner}]\ndrive_id = {spin}\nspin_id = {drive}\n"),
        "offset_180" => format!(
            "[true_offset_rotations]\n{corner} = {offset}\n[[fault]]\nkind = \"offset_180\"\n\
             corners = [\"{corner}\"]\n"
        ),
        k => format!("[[fault]]\nkind = \"{k}\"\ncorners = [\"{corner}\"]\n"),
    }
}

#[test]
fn seeded_pairs_of_faults_on_different_corners_are_named_and_fixed() {
    const KINDS: [&str; 5] = [
        "inverted_spin",
        "inverted_encoder",
        "inverted_drive",
        "swapped_ids",
        "offset_180",
    ];
    const CORNERS: [&str; 4] = ["front_left", "front_right", "back_left", "back_right"];
    // A fixed-seed linear congruential generator (Knuth's MMIX constants): the same pairs on
    // every run.
    let mut state: u64 = 13;
    let mut next = |below: usize| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 33) % below as u64) as usize
    };
    for round in 0..3 {
        let (k1, k2) = (next(KINDS.len()), next(KINDS.len()));
        let c1 = next(4);
        let c2 = (c1 + 1 + next(3)) % 4;
        let (first, second) = ((KINDS[k1], CORNERS[c1]), (KINDS[k2], CORNERS[c2]));
        // Two `[true_offset_rotations]` tables cannot both be written: merge them.
        let mut text = format!("seed = {}\ndescription = \"pair\"\n", 100 + round);
        let (f1, f2) = (
            corner_fault(first.0, first.1),
            corner_fault(second.0, second.1),
        );
        if first.0 == "offset_180" && second.0 == "offset_180" {
            let off = |s: &str| s.lines().nth(1).unwrap().to_string();
            let tail = |s: &str| s.lines().skip(2).collect::<Vec<_>>().join("\n");
            text += &[
                "[true_offset_rotations]".to_string(),
                off(&f1),
                off(&f2),
                tail(&f1),
                tail(&f2),
            ]
            .join("\n");
            text.push('\n');
        } else if second.0 == "offset_180" {
            // Tables before the array of tables.
            text.push_str(&f2);
            text.push_str(&f1);
        } else {
            text.push_str(&f1);
            text.push_str(&f2);
        }
        let tag = format!("pair{round}");
        let dir =
            std::env::temp_dir().join(format!("swerve-check-fix-sc-{}-{tag}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let sc = dir.join("pair.toml");
        std::fs::write(&sc, &text).unwrap();
        for (kind, corner) in [first, second] {
            // Both named, each at its corner.
            let p = profile_copy(&format!("{tag}-probe"));
            let (_, v) = check(&p, &sc, false);
            let named = failing(&v).into_iter().any(|c| {
                let d = c["detail"].as_str().unwrap();
                d.contains(kind) && d.contains(corner)
            });
            assert!(named, "{tag} ({text}): {kind} at {corner} not named: {v:#}");
            let _ = std::fs::remove_dir_all(p.parent().unwrap());
        }
        round_trip(&tag, &sc, first.0, &[first.1], true);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
