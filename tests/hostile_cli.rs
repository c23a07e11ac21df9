//! Issue 17 through the binary: a bounded set of hostile command lines and files, one test per
//! class the sweep found — panics, hangs and unbounded reads, clobbered files, false passes and
//! unclear errors. The bulk of the random values go through the library's parsers in
//! `tests/hostile_props.rs`; here every numeric flag gets the worst values once.

use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn swerve() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_swerve"));
    c.env_remove("SWERVE_IFACE")
        .env_remove("SWERVE_PROFILE")
        .env("SWERVE_QUIET", "1")
        .stdin(Stdio::null());
    c
}

/// Runs with a generous deadline (a hang is a failure, not a stuck test run).
fn run(mut c: Command) -> Output {
    let mut child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "still running after 60 s: {c:?}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 2, no panic, no doubled prefix, a short message containing `names`.
fn refused(o: &Output, names: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "not exit 2: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!e.contains("error: error:"), "doubled prefix: {e}");
    assert!(e.contains(names), "does not name `{names}`: {e}");
    assert!(e.len() < 2000, "a long error: {} bytes", e.len());
}

const HOSTILE: &[&str] = &[
    "nan", "NaN", "inf", "-inf", "1e300", "-1e300", "", "abc", "0x10", "1;5",
];

/// Every numeric flag, with every hostile value: refused by the flag's name, exit 2.
#[test]
fn every_numeric_flag_refuses_hostile_values() {
    let long = "9".repeat(301);
    let flags: &[(&[&str], &str)] = &[
        (&["probe", "--sim"], "--listen"),
        (&["doctor"], "--listen"),
        (&["offsets", "--sim"], "--samples"),
        (&["align", "--sim", "--arm"], "--tolerance"),
        (&["align", "--sim", "--arm"], "--hold"),
        (&["step", "--sim", "--arm"], "--sequence"),
        (&["step", "--sim", "--arm"], "--step-time"),
        (&["step", "--sim", "--arm"], "--max-error"),
        (&["step", "--sim", "--arm"], "--max-settling"),
        (&["drive", "--sim"], "--rate"),
        (&["drive", "--sim"], "--max-speed"),
        (&["drive", "--sim", "--arm"], "--duration"),
        (&["gyro", "--sim"], "--duration"),
        (&["gyro", "--sim"], "--expect-turn"),
        (&["gyro", "--sim"], "--tolerance"),
        (&["gyro", "--sim"], "--navx-rate"),
        (&["dump", "-i", "vcan0"], "--duration"),
        (&["dump", "--log", "-"], "--count"),
        (&["sim", "-i", "vcan0"], "--duration"),
        (&["kinematics"], "--vx"),
        (&["kinematics"], "--discretize"),
        (&["characterize", "steer", "--sim", "--arm"], "--ramp"),
        (&["characterize", "steer", "--sim", "--arm"], "--step"),
        (
            &["characterize", "steer", "--sim", "--arm"],
            "--quasistatic-time",
        ),
        (&["characterize", "steer", "--sim", "--arm"], "--max-travel"),
        (&["characterize", "wheel-radius", "--sim"], "--turns"),
    ];
    for (cmd, flag) in flags {
        for v in HOSTILE.iter().copied().chain([long.as_str()]) {
            let mut c = swerve();
            c.args(*cmd).arg(format!("{flag}={v}"));
            let o = run(c);
            refused(&o, flag);
            // The error quotes the value at most once in full (clap's own `invalid value`),
            // and our reason never repeats a 301-digit value.
            assert!(stderr(&o).matches(&long).count() <= 1, "{}", stderr(&o));
        }
    }
}

/// Class "panic": the examples that panicked in `Duration::from_secs_f64`.
#[test]
fn no_float_reaches_a_duration_unchecked() {
    let d = tempfile::tempdir().unwrap();
    let o = run({
        let mut c = swerve();
        c.args(["drive", "--sim", "--arm", "--duration", "1e300"]);
        c
    });
    refused(&o, "--duration");
    let script = d.path().join("s.txt");
    std::fs::write(&script, "1e300 quit\n").unwrap();
    let o = run({
        let mut c = swerve();
        c.args(["drive", "--sim", "--script"]).arg(&script);
        c
    });
    refused(&o, "s.txt:1:1:");
    let plan = d.path().join("p.toml");
    std::fs::write(&plan, "checks = [\"probe\"]\n[probe]\nlisten_s = 1e300\n").unwrap();
    let o = run({
        let mut c = swerve();
        c.args(["check", "--sim", "--plan"]).arg(&plan);
        c
    });
    refused(&o, "p.toml:3:12:");
}

/// Class "false pass": a NaN threshold, and plan values the command line refuses.
#[test]
fn nan_thresholds_and_plan_bypasses_are_refused() {
    let o = run({
        let mut c = swerve();
        c.args([
            "step",
            "--sim",
            "--arm",
            "front_left",
            "--sequence",
            "0,10",
            "--max-error",
            "nan",
        ]);
        c
    });
    refused(&o, "--max-error");
    let d = tempfile::tempdir().unwrap();
    for (text, at) in [
        ("[offsets]\ntolerance_deg = nan\n", "p.toml:2:17:"),
        ("[offsets]\nsamples = 1000000000\n", "p.toml:2:11:"),
        ("[probe]\nlisten_s = 10000\n", "p.toml:2:12:"),
        ("[step]\nsequence_deg = [0, 720]\n", "p.toml:2:16:"),
    ] {
        let plan = d.path().join("p.toml");
        std::fs::write(&plan, text).unwrap();
        let o = run({
            let mut c = swerve();
            c.args(["check", "--sim", "--plan"]).arg(&plan);
            c
        });
        refused(&o, at);
    }
}

/// Class "hang / unbounded": devices and FIFOs are refused at once, not read forever.
#[test]
fn special_files_fail_fast() {
    let d = tempfile::tempdir().unwrap();
    let fifo = d.path().join("fifo");
    nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
    let zero = PathBuf::from("/dev/zero");
    for special in [&zero, &fifo] {
        let cases: Vec<Vec<std::ffi::OsString>> = vec![
            vec!["profile".into(), "check".into(), special.into()],
            vec!["dump".into(), "--log".into(), special.into()],
            vec![
                "probe".into(),
                "--sim".into(),
                "--scenario".into(),
                special.into(),
            ],
            vec![
                "check".into(),
                "--sim".into(),
                "--plan".into(),
                special.into(),
            ],
            vec![
                "drive".into(),
                "--sim".into(),
                "--script".into(),
                special.into(),
            ],
            vec![
                "probe".into(),
                "--profile".into(),
                special.into(),
                "--sim".into(),
            ],
        ];
        for args in cases {
            let o = run({
                let mut c = swerve();
                c.args(&args);
                c
            });
            let what = if special == &zero {
                "character device"
            } else {
                "FIFO"
            };
            refused(&o, what);
        }
    }
}

/// Class "hang / unbounded": `-` reads stdin, with the same limits (`/dev/zero` on stdin is a
/// refusal, not an endless read).
#[test]
fn stdin_is_bounded_too() {
    let seed = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/a05annex-mk4-2022.toml");
    for (args, input, code, says) in [
        (&["profile", "check", "-"][..], seed.as_path(), 0, ""),
        (
            &["profile", "check", "-"][..],
            Path::new("/dev/zero"),
            2,
            "larger than",
        ),
        (
            &["dump", "--log", "-"][..],
            Path::new("/dev/zero"),
            2,
            "line longer than",
        ),
    ] {
        let o = run({
            let mut c = swerve();
            c.args(args).stdin(std::fs::File::open(input).unwrap());
            c
        });
        assert_eq!(o.status.code(), Some(code), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).len() < 2000);
    }
}

/// Class "unbounded / unclear": a 10 MB candump line is one short error (`dump` stops at the
/// first bad line, exit 2); the reader itself skips it without storing it and reads on.
#[test]
fn a_huge_candump_line_is_excerpted() {
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("big.log");
    let mut text = String::from("(1.000000) can0 ");
    text.push_str(&"A".repeat(10 << 20));
    text.push_str("\n(1.000100) can0 02051841#00\n");
    std::fs::write(&log, text).unwrap();
    let o = run({
        let mut c = swerve();
        c.args(["dump", "--log"]).arg(&log);
        c
    });
    refused(&o, "big.log:1:1: line longer than 1024 bytes");
    assert!(stderr(&o).contains('…'), "{}", stderr(&o));
    let mut r = swerve_bringup::can::LogReader::open(&log).unwrap();
    let e = r.next_record().unwrap_err().to_string();
    assert!(e.len() < 300, "{} bytes", e.len());
    let next = r
        .next_record()
        .unwrap()
        .expect("the line after the long one");
    assert_eq!(r.line_number(), 2);
    assert!(matches!(
        next.event,
        swerve_bringup::can::log::LogEvent::Frame(_)
    ));
}

/// Class "unclear error": invalid UTF-8 at line:col in every text input.
#[test]
fn invalid_utf8_is_located() {
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("bad");
    std::fs::write(&bad, b"# ok\nx = \"\xff\"\n").unwrap();
    for args in [
        vec!["profile", "check"],
        vec!["probe", "--sim", "--scenario"],
        vec!["check", "--sim", "--plan"],
        vec!["drive", "--sim", "--script"],
        vec!["dump", "--log"],
    ] {
        let o = run({
            let mut c = swerve();
            c.args(&args).arg(&bad);
            c
        });
        let e = stderr(&o);
        assert!(!e.contains("panicked"), "{e}");
        assert!(e.contains("bad:2:6"), "{args:?}: {e}");
        assert!(e.contains("UTF-8"), "{args:?}: {e}");
        assert_ne!(o.status.code(), Some(0), "{args:?}");
    }
}

/// Class "unclear error": an empty variable is named; one `error:` prefix; an unknown script
/// command is an unknown command.
#[test]
fn errors_name_their_source_once() {
    let o = run({
        let mut c = swerve();
        c.args(["probe", "--sim"]).env("SWERVE_IFACE", "");
        c
    });
    refused(&o, "SWERVE_IFACE");
    let o = run({
        let mut c = swerve();
        c.args(["probe", "--sim"]).env("SWERVE_PROFILE", "");
        c
    });
    refused(&o, "SWERVE_PROFILE");
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("bad.toml");
    std::fs::write(&bad, "ofset = 1\n").unwrap();
    for args in [
        vec!["probe", "--sim", "--profile"],
        vec!["profile", "check"],
        vec!["profile", "show", "--profile"],
    ] {
        let o = run({
            let mut c = swerve();
            c.args(&args).arg(&bad);
            c
        });
        refused(&o, "bad.toml:1:1");
    }
    let script = d.path().join("s.txt");
    std::fs::write(&script, "0 arm\n0.5 drvie 0.2 0 0\n").unwrap();
    let o = run({
        let mut c = swerve();
        c.args(["drive", "--sim", "--script"]).arg(&script);
        c
    });
    refused(&o, "s.txt:2:5: unknown command `drvie`");
    // Huge geometry: refused at profile check, at its key.
    let seed = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/a05annex-mk4-2022.toml"),
    )
    .unwrap();
    let big = d.path().join("big.toml");
    let text = seed
        .lines()
        .map(|l| {
            if l.starts_with("wheelbase_m") {
                "wheelbase_m = 1e200".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&big, text).unwrap();
    let o = run({
        let mut c = swerve();
        c.args(["profile", "check"]).arg(&big);
        c
    });
    refused(&o, "`robot.wheelbase_m` = 1e200 is out of range");
    assert!(!stderr(&o).contains("same point"));
}

/// What a write target looks like, to show it was left alone.
fn describe(p: &Path) -> String {
    match std::fs::symlink_metadata(p) {
        Err(_) => "missing".into(),
        Ok(m) => {
            let t = m.file_type();
            format!(
                "dir={} fifo={} char={} symlink={} len={}",
                t.is_dir(),
                t.is_fifo(),
                t.is_char_device(),
                t.is_symlink(),
                if t.is_file() { m.len() } else { 0 }
            )
        }
    }
}

/// A character device node to write at: our own (`mknod`, as root) in a temp dir, so a bug
/// could only replace that node; without the privilege, a symlink to `/dev/null` (and the test
/// checks `/dev/null` is still a character device afterwards).
fn device_node(dir: &Path) -> PathBuf {
    let p = dir.join("null");
    let made = nix::sys::stat::mknod(
        &p,
        nix::sys::stat::SFlag::S_IFCHR,
        nix::sys::stat::Mode::from_bits_truncate(0o666),
        nix::sys::stat::makedev(1, 3),
    );
    if made.is_err() {
        std::os::unix::fs::symlink("/dev/null", &p).unwrap();
    }
    p
}

/// Class "clobber": every writer refuses a device node, a FIFO or a directory, exit 2, and
/// leaves it as it was.
#[test]
fn writers_refuse_what_is_not_a_regular_file() {
    let d = tempfile::tempdir().unwrap();
    let fifo = d.path().join("fifo");
    nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
    let dir = d.path().join("adir");
    std::fs::create_dir(&dir).unwrap();
    let dev = device_node(d.path());
    let profile = d.path().join("robot.toml");
    let o = run({
        let mut c = swerve();
        c.args(["profile", "new", "--from", "a05annex-mk4", "--name", "T"])
            .arg(&profile);
        c
    });
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let plan = d.path().join("plan.toml");
    std::fs::write(&plan, "checks = [\"probe\"]\n[probe]\nlisten_s = 0.3\n").unwrap();
    for target in [&fifo, &dir, &dev] {
        let before = describe(target);
        let writers: Vec<Vec<std::ffi::OsString>> = vec![
            vec![
                "profile".into(),
                "new".into(),
                "--force".into(),
                "--from".into(),
                "a05annex-mk4".into(),
                "--name".into(),
                "T".into(),
                target.into(),
            ],
            vec![
                "profile".into(),
                "--profile".into(),
                profile.clone().into(),
                "export".into(),
                "--format".into(),
                "json".into(),
                "--out".into(),
                target.into(),
            ],
            vec![
                "check".into(),
                "--sim".into(),
                "--plan".into(),
                plan.clone().into(),
                "--junit".into(),
                target.into(),
            ],
            vec![
                "offsets".into(),
                "--sim".into(),
                "--write".into(),
                "--profile".into(),
                target.into(),
            ],
        ];
        for args in writers {
            let o = run({
                let mut c = swerve();
                c.args(&args);
                c
            });
            assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
            assert!(!stderr(&o).contains("panicked"));
            assert_eq!(
                describe(target),
                before,
                "{args:?} changed {}",
                target.display()
            );
        }
    }
    let null = std::fs::metadata("/dev/null").unwrap();
    assert!(null.file_type().is_char_device(), "/dev/null was replaced");
    // Nothing was left behind in the directory either.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

/// Class "clobber": no silent parent directories; stale temp files of a killed writer are
/// removed by the next write; CRLF and a BOM survive an edit.
#[test]
fn writes_create_no_parents_clean_up_and_keep_line_endings() {
    let d = tempfile::tempdir().unwrap();
    let nested = d.path().join("no/such/robot.toml");
    let o = run({
        let mut c = swerve();
        c.args(["profile", "new", "--from", "a05annex-mk4", "--name", "T"])
            .arg(&nested);
        c
    });
    refused(&o, "does not exist");
    assert!(
        !d.path().join("no").exists(),
        "a parent directory was created"
    );

    let profile = d.path().join("robot.toml");
    let o = run({
        let mut c = swerve();
        c.args(["profile", "new", "--from", "a05annex-mk4", "--name", "T"])
            .arg(&profile);
        c
    });
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // A writer that was killed: its process (this finished child) is gone.
    let dead = Command::new("true").spawn().unwrap();
    let pid = dead.id();
    let mut dead = dead;
    dead.wait().unwrap();
    let stale = d.path().join(format!(".robot.toml.swerve-tmp-{pid}-0"));
    std::fs::write(&stale, "half a profile").unwrap();
    let text = std::fs::read_to_string(&profile).unwrap();
    let crlf = format!("\u{feff}{}", text.replace('\n', "\r\n"));
    std::fs::write(&profile, &crlf).unwrap();
    let o = run({
        let mut c = swerve();
        c.args(["offsets", "--sim", "--write", "--profile"])
            .arg(&profile);
        c
    });
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stale.exists(), "the stale temp file is still there");
    let after = std::fs::read(&profile).unwrap();
    assert!(
        after.starts_with("\u{feff}".as_bytes()),
        "the BOM was dropped"
    );
    let after = String::from_utf8(after).unwrap();
    assert_ne!(after, crlf, "offsets --write changed nothing");
    let lf = after.matches('\n').count();
    assert_eq!(after.matches("\r\n").count(), lf, "a line lost its CRLF");
}
