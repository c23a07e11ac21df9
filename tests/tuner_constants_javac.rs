//! The exported `TunerConstants` is Java that compiles: `javac` (JDK 17+, `default-jdk-headless`
//! in CI) builds `swerve profile export --format tuner-constants` of the shipped CTRE profile
//! against `tests/fixtures/java-stubs/`, minimal stand-ins written for this test with the
//! signatures of CTRE's Phoenix 6 (2026) and WPILib's units API that the file uses (no CTRE or
//! WPILib code). A broken file must fail to compile, so the check is real. No Java parser is
//! published on crates.io that covers Java 17 generics well enough, so javac is the parser.
//!
//! Without `javac` the test says it skipped; with env `CI` set it fails instead.

use std::path::Path;
use std::process::Command;

fn javac() -> Option<()> {
    match Command::new("javac").arg("-version").output() {
        Ok(o) if o.status.success() => Some(()),
        other => {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI must compile the exported TunerConstants, but javac is not usable: {other:?}"
            );
            eprintln!("SKIPPED: javac is not installed here ({other:?})");
            None
        }
    }
}

fn compile(dir: &Path, java: &str) -> std::process::Output {
    let src = dir.join("TunerConstants.java");
    std::fs::write(&src, java).unwrap();
    Command::new("javac")
        .args(["-Xlint:all", "-Werror", "-d"])
        .arg(dir.join("classes"))
        .arg("-sourcepath")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/java-stubs"))
        .arg(&src)
        .output()
        .unwrap()
}

#[test]
fn the_exported_tuner_constants_compile_against_ctre_and_wpilib_signatures() {
    if javac().is_none() {
        return;
    }
    let out = Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args([
            "profile",
            "export",
            "--format",
            "tuner-constants",
            "--profile",
        ])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/mk4i-kraken-pigeon2.toml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let java = String::from_utf8(out.stdout).unwrap();
    assert!(java.contains("public class TunerConstants"), "{java}");
    let dir = tempfile::tempdir().unwrap();
    let c = compile(dir.path(), &java);
    assert!(
        c.status.success(),
        "javac refused the export:\n{}\n{java}",
        String::from_utf8_lossy(&c.stderr)
    );
    assert!(
        dir.path()
            .join("classes/frc/robot/generated/TunerConstants.class")
            .is_file()
    );
    // The stubs are strict: a misspelt builder call does not compile.
    let broken = java.replace(".withSlipCurrent(", ".withSlipCurent(");
    let c = compile(dir.path(), &broken);
    assert!(!c.status.success(), "javac accepted a misspelt CTRE call");
    assert!(String::from_utf8_lossy(&c.stderr).contains("withSlipCurent"));
}
