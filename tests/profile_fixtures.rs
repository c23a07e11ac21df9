//! Profile validation against fixture files.
//!
//! Every `tests/fixtures/profiles/invalid/NAME.toml` sits beside `NAME.expected`, the exact
//! rendered diagnostics. Set `SWERVE_BLESS=1` to rewrite the expected files that differ after an
//! intended change to the messages (the run still fails, naming them: read the diff before
//! committing, then run again without it).

use std::fs;
use std::path::{Path, PathBuf};

use swerve_bringup::profile::{self, Severity};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/profiles")
}

fn tomls(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_invalid_fixture_renders_exactly_its_expected_diagnostics() {
    let dir = fixtures().join("invalid");
    let files = tomls(&dir);
    assert!(
        files.len() >= 9,
        "expected at least 9 invalid fixtures, found {}",
        files.len()
    );
    let bless = std::env::var_os("SWERVE_BLESS").is_some();
    let mut failures = Vec::new();
    for path in files {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let text = fs::read_to_string(&path).unwrap();
        let (prof, report) = profile::check_text(&text, &format!("invalid/{name}"));
        assert!(prof.is_none(), "{name}: an invalid profile resolved");
        assert!(report.has_errors(), "{name}: no errors reported");
        let rendered = report.render();
        let expected_path = path.with_extension("expected");
        let expected = fs::read_to_string(&expected_path);
        if bless && expected.as_deref().ok() != Some(rendered.as_str()) {
            // Blessing rewrites the file but never passes: the change must be read and re-run.
            fs::write(&expected_path, &rendered).unwrap();
            failures.push(format!(
                "{name}: {} rewritten (SWERVE_BLESS); read the diff, then run without it",
                expected_path.display()
            ));
            continue;
        }
        let expected =
            expected.unwrap_or_else(|_| panic!("{name}: missing {}", expected_path.display()));
        if rendered != expected {
            failures.push(format!(
                "--- {name}: expected\n{expected}\n--- {name}: got\n{rendered}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_error_points_at_a_line_and_column() {
    // All fixture errors carry a span except ones about the file as a whole.
    for path in tomls(&fixtures().join("invalid")) {
        let text = fs::read_to_string(&path).unwrap();
        let (_, report) = profile::check_text(&text, "x.toml");
        for d in report.errors() {
            // A table that is missing altogether has no line to point at.
            if d.message.starts_with("missing table [") {
                continue;
            }
            assert!(
                d.span.is_some(),
                "{}: `{}` has no location",
                path.display(),
                d.message
            );
        }
    }
}

#[test]
fn every_valid_fixture_resolves_without_errors() {
    let files = tomls(&fixtures().join("valid"));
    assert!(!files.is_empty());
    for path in files {
        let text = fs::read_to_string(&path).unwrap();
        let (prof, report) = profile::check_text(&text, &path.display().to_string());
        assert!(!report.has_errors(), "{}", report.render());
        let prof = prof.unwrap();
        assert!(prof.corners.len() >= 2);
    }
}

#[test]
fn every_shipped_profile_loads_and_validates_cleanly() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
    let files = tomls(&dir);
    assert!(
        files.len() >= 3,
        "expected the three shipped profiles, found {files:?}"
    );
    for path in files {
        let loaded = profile::load(&path).unwrap_or_else(|e| panic!("{e}"));
        // Shipped profiles are what users copy: not even warnings.
        assert!(
            loaded
                .report
                .diagnostics
                .iter()
                .all(|d| d.severity != Severity::Error),
            "{}",
            loaded.report.render()
        );
        assert_eq!(
            loaded.report.warnings().count(),
            0,
            "{}",
            loaded.report.render()
        );
        assert!(
            loaded.profile.spares().count() >= 1,
            "{}: shipped profiles keep a spare module",
            path.display()
        );
    }
}
