//! Issue 17 item 4: a recording is never silently lost, and output to a reader that went away
//! ends the process quietly. `/dev/full` is the full disk (every write fails with `ENOSPC`,
//! Linux `null(4)`/`full(4)`); a pipe whose reader is gone is `swerve … | head`.

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn swerve() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_swerve"));
    c.env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .current_dir(std::env::temp_dir());
    c
}

/// 128 + SIGPIPE: what a shell reports for a program SIGPIPE ended (`cli::EXIT_BROKEN_PIPE`).
const BROKEN_PIPE: i32 = 141;

#[test]
fn a_drive_recording_on_a_full_disk_is_reported_at_once_and_at_the_end_with_exit_1() {
    assert!(
        std::path::Path::new("/dev/full").exists(),
        "Linux provides /dev/full"
    );
    let out = swerve()
        .args([
            "drive",
            "--sim",
            "--arm",
            "--duration",
            "2",
            "--record",
            "/dev/full",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    let at_once = err
        .find("writing the recording failed (No space left on device")
        .unwrap_or_else(|| panic!("no immediate report: {err}"));
    let at_end = err
        .find("the recording is incomplete (No space left on device")
        .unwrap_or_else(|| panic!("no final report: {err}"));
    assert!(at_once < at_end, "{err}");
    assert!(err.contains("frames after that were not recorded"), "{err}");
    // Motion stayed safe and the drive itself ended normally: the recording is what failed.
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("ended normally"), "{text}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_good_recording_is_not_reported() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("drive.log");
    let out = swerve()
        .args(["drive", "--sim", "--arm", "--duration", "1", "--record"])
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("recording"), "{err}");
    let lines = std::fs::read_to_string(&log).unwrap().lines().count();
    assert!(lines > 1000, "{lines} lines recorded");
}

#[test]
fn a_failed_recording_raises_a_clean_exit_to_1_for_a_procedure_too() {
    // offsets on a healthy robot exits 0; with its recording lost it must not.
    let out = swerve()
        .args([
            "offsets",
            "--sim",
            "--samples",
            "50",
            "--record",
            "/dev/full",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--record /dev/full: the recording is incomplete"),
        "{err}"
    );
}

fn candump_log() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("probe.log");
    let st = swerve()
        .args(["probe", "--sim", "--record"])
        .arg(&log)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(st.code().is_some_and(|c| c <= 1), "{st}");
    (dir, log)
}

/// Runs `cmd` with stdout a pipe the test reads `keep` bytes from and then closes.
fn with_stdout_closed_after(mut cmd: Command, keep: usize) -> (Option<i32>, String) {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut got = vec![0u8; keep];
    if keep > 0 {
        stdout.read_exact(&mut got).unwrap();
    }
    drop(stdout);
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (child.wait().unwrap().code(), err)
}

#[test]
fn dump_into_a_closed_pipe_ends_quietly_with_141() {
    let (_dir, log) = candump_log();
    let mut cmd = swerve();
    cmd.arg("dump").arg("--log").arg(&log);
    let (code, err) = with_stdout_closed_after(cmd, 100);
    assert_eq!(code, Some(BROKEN_PIPE), "{err}");
    assert!(err.is_empty(), "quietly: {err}");
}

#[test]
fn a_procedure_printing_into_a_closed_pipe_ends_quietly_with_141() {
    // `step` prints its table with println! at the end, after the reader is gone (closed before
    // anything is read: a pipe whose buffer took the whole table would be no test).
    let mut cmd = swerve();
    cmd.args(["step", "--sim", "--arm", "--sequence", "0,30"])
        .env("SWERVE_QUIET", "1");
    let (code, err) = with_stdout_closed_after(cmd, 0);
    assert_eq!(code, Some(BROKEN_PIPE), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("failed printing"), "{err}");
}

#[test]
fn errors_into_a_closed_stderr_do_not_panic() {
    // A 10 MB line is an error (its echo is someone else's item): its report goes to a stderr
    // nobody reads.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.log");
    std::fs::write(&bad, "x".repeat(100_000)).unwrap();
    let mut child = swerve()
        .args(["dump", "--log"])
        .arg(&bad)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let st = child.wait().unwrap();
    // Exit 2 (the bad log) or 141 (the report could not be written), never 101 (a panic).
    assert!(matches!(st.code(), Some(2 | BROKEN_PIPE)), "{st}");
}
