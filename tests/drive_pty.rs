//! The live drive screen end to end in a pseudo-terminal (util-linux `script` provides the pty),
//! read back through a terminal emulator (`vt100`) as a person would see it. The test plays the
//! terminal: it answers the screen's device-attributes query as xterm does (no kitty keyboard
//! protocol, so key releases come from the auto-repeat timeout), types keys as a person would —
//! Enter twice to arm, `w` repeated like key auto-repeat, Space for the e-stop, a focus-out
//! report, Esc to quit — and waits for what the screen shows after each, never for a fixed time
//! (every wait has a generous upper bound). The summary comes out after the terminal is
//! restored. Runs on the paced simulator, so each test takes a few real seconds.

use std::io::{Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

fn nz(n: u16) -> std::num::NonZeroU16 {
    std::num::NonZeroU16::new(n).unwrap()
}

/// Upper bound of every wait: far beyond anything a loaded machine needs.
const PATIENCE: Duration = Duration::from_secs(60);

fn have_script() -> bool {
    let ok = Command::new("script")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have util-linux `script` for the pty tests"
        );
        eprintln!("skipped: util-linux `script` (a pty) is not installed");
    }
    ok
}

/// What came out of the pty so far: the raw bytes, and the screen they draw.
struct Output {
    raw: Vec<u8>,
    screen: vt100::Parser,
}

/// A shell command line in a 100×34 pty, with the test as its terminal.
struct Pty {
    child: Child,
    stdin: Option<ChildStdin>,
    out: Arc<Mutex<Output>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Pty {
    /// Runs `command` (after `stty` gives the pty its size) under `script -e`.
    fn start(command: &str) -> Self {
        // script(1)'s pty starts 0×0: give it a size first.
        let cmd = format!("stty cols 100 rows 34; {command}");
        let mut child = Command::new("script")
            .args(["-qefc", &cmd, "/dev/null"])
            .env("TERM", "xterm-256color")
            .env_remove("SWERVE_PROFILE")
            .env_remove("SWERVE_IFACE")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start script(1)");
        let mut stdout = child.stdout.take().unwrap();
        let out = Arc::new(Mutex::new(Output {
            raw: Vec::new(),
            screen: vt100::Parser::new(nz(34), nz(100), 0),
        }));
        let shared = out.clone();
        let reader = std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = stdout.read(&mut buf) {
                if n == 0 {
                    break;
                }
                let mut o = shared.lock().unwrap();
                o.raw.extend_from_slice(&buf[..n]);
                o.screen.process(&buf[..n]);
            }
        });
        let mut pty = Self {
            child,
            stdin: None,
            out,
            reader: Some(reader),
        };
        pty.stdin = pty.child.stdin.take();
        pty
    }

    /// Runs `swerve drive --sim ARGS`, then prints its exit status.
    fn drive(args: &str) -> Self {
        let bin = env!("CARGO_BIN_EXE_swerve");
        Self::start(&format!("{bin} drive --sim {args}; echo EXIT=$?"))
    }

    fn send(&mut self, bytes: &[u8]) {
        // The pty may already be gone after a quit key; a test that cares waits for output.
        if let Some(s) = self.stdin.as_mut() {
            let _ = s.write_all(bytes);
            let _ = s.flush();
        }
    }

    fn screen(&self) -> String {
        self.out.lock().unwrap().screen.screen().contents()
    }

    fn raw(&self) -> String {
        String::from_utf8_lossy(&self.out.lock().unwrap().raw).into_owned()
    }

    /// Waits until `cond` holds for the screen; panics with `what` and the screen if it never
    /// does within [`PATIENCE`]. `tick` runs between looks (to keep a key auto-repeating).
    fn wait(&mut self, what: &str, cond: impl Fn(&str) -> bool, mut tick: impl FnMut(&mut Self)) {
        let deadline = Instant::now() + PATIENCE;
        loop {
            let screen = self.screen();
            if cond(&screen) {
                return;
            }
            assert!(
                Instant::now() < deadline,
                "never saw {what}; the screen:\n{screen}"
            );
            tick(self);
            std::thread::sleep(Duration::from_millis(30));
        }
    }

    fn wait_for(&mut self, text: &str) {
        self.wait(&format!("`{text}`"), |s| s.contains(text), |_| {});
    }

    /// Waits until the raw output contains `text` (lines printed after the screen is gone).
    fn wait_raw(&mut self, text: &str) {
        let deadline = Instant::now() + PATIENCE;
        while !self.raw().contains(text) {
            assert!(
                Instant::now() < deadline,
                "never saw `{text}` in:\n{}",
                self.raw()
            );
            std::thread::sleep(Duration::from_millis(30));
        }
    }

    /// The drive screen is up: answers the terminal queries as xterm does (primary device
    /// attributes, no kitty keyboard flags) and waits for the first frame.
    fn wait_started(&mut self) {
        let deadline = Instant::now() + PATIENCE;
        while !self.raw().contains("\x1b[c") {
            assert!(
                Instant::now() < deadline,
                "no terminal query: {}",
                self.raw()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        self.send(b"\x1b[?62;22c");
        self.wait_for("swerve drive");
        self.wait_for("DISARMED");
    }

    /// Enter twice, as the screen asks: waits for the prompt, then for ARMED in the status line.
    fn arm(&mut self) {
        self.send(b"\r");
        self.wait_for("press Enter again");
        self.send(b"\r");
        self.wait(
            "ARMED in the status line",
            |s| status(s).contains(" ARMED"),
            |_| {},
        );
    }

    /// Holds `w` (auto-repeat every 30 ms) until the odometry on the screen shows the robot
    /// more than `metres` forward.
    fn drive_forward(&mut self, metres: f64) {
        self.wait(
            &format!("the pose past x {metres} m"),
            |s| pose_x(s).is_some_and(|x| x > metres),
            |p| p.send(b"w"),
        );
    }

    /// Lets the session end (stdin closed) and returns everything the pty showed.
    fn finish(mut self) -> String {
        self.wait_raw("EXIT=");
        drop(self.stdin.take());
        let _ = self.child.wait();
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
        self.raw()
    }
}

impl Drop for Pty {
    fn drop(&mut self) {
        if self.reader.is_some() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The status line (the first row inside the frame).
fn status(screen: &str) -> String {
    screen.lines().nth(1).unwrap_or("").to_string()
}

/// The odometry x the Chassis panel shows (`pose   x +0.31 m`).
fn pose_x(screen: &str) -> Option<f64> {
    let at = screen.find("pose   x ")? + "pose   x ".len();
    screen[at..].split_whitespace().next()?.parse().ok()
}

/// The summary line printed after the terminal is restored.
fn summary(out: &str) -> String {
    out.lines()
        .find(|l| l.contains("drive: ") && l.contains("armed"))
        .unwrap_or_else(|| panic!("no summary in {out}"))
        .to_string()
}

fn truth_x(out: &str) -> f64 {
    let line = out
        .lines()
        .find(|l| l.starts_with("sim truth: x "))
        .unwrap_or_else(|| panic!("no sim truth line in {out}"));
    line["sim truth: x ".len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn arm_drive_and_quit_from_the_keyboard() {
    if !have_script() {
        return;
    }
    let mut pty = Pty::drive("");
    pty.wait_started();
    pty.arm();
    pty.drive_forward(0.3);
    // Let go: 250 ms without a repeat is a release, and the screen shows the sticks centred.
    pty.wait_for("sticks f +0.00");
    pty.send(b"\x1b");
    let out = pty.finish();
    let s = summary(&out);
    assert!(s.contains("(1 arm)"), "{s}");
    assert!(s.contains("ended normally"), "{s}");
    assert!(truth_x(&out) > 0.2, "the robot drove forward: {out}");
    assert!(out.contains("EXIT=0"), "exit status 0: {out}");
}

#[test]
fn space_is_a_latched_estop_on_screen() {
    if !have_script() {
        return;
    }
    let mut pty = Pty::drive("");
    pty.wait_started();
    pty.arm();
    pty.send(b" ");
    pty.wait(
        "the e-stop in the status line",
        |s| status(s).contains("E-STOP (latched"),
        |_| {},
    );
    let screen = pty.screen();
    assert!(!status(&screen).contains("ARMED"), "{screen}");
    assert!(screen.contains("EMERGENCY STOP latched"), "{screen}");
    // Trying to arm again, and to drive, after the e-stop.
    pty.send(b"\r");
    pty.wait_for("press Enter again");
    pty.send(b"\r");
    pty.wait_for("arming refused");
    for _ in 0..20 {
        pty.send(b"w");
        std::thread::sleep(Duration::from_millis(30));
    }
    assert!(status(&pty.screen()).contains("E-STOP"), "{}", pty.screen());
    pty.send(b"\x1b");
    let out = pty.finish();
    let s = summary(&out);
    assert!(s.contains("(1 arm, 1 refused)"), "re-arming refused: {s}");
    assert!(s.contains("EMERGENCY STOP"), "{s}");
    assert!(
        out.contains("sim truth: x +0.000 m"),
        "nothing moved: {out}"
    );
    assert!(
        out.contains("EXIT=0"),
        "the operator's e-stop is exit 0: {out}"
    );
}

/// The terminal reporting that it lost focus (`CSI O`, sent by xterm, GNOME Terminal, tmux with
/// `focus-events on`) while driving: the robot stops and disarms, and the session is a safety
/// stop (exit 1).
#[test]
fn focus_loss_while_driving_disarms_and_exits_1() {
    if !have_script() {
        return;
    }
    let mut pty = Pty::drive("");
    pty.wait_started();
    pty.arm();
    pty.drive_forward(0.1);
    pty.send(b"\x1b[O");
    // Only the focus loss disarms (key-repeat silence stops the robot but stays armed), and
    // nothing is typed meanwhile, so the loop's latest message stays the focus loss's.
    pty.wait(
        "disarmed because the terminal lost focus",
        |s| status(s).contains("DISARMED: input lost") && s.contains("the terminal lost focus"),
        |_| {},
    );
    pty.send(b"\x1b");
    let out = pty.finish();
    let s = summary(&out);
    assert!(s.contains("safety stop: input lost"), "{s}");
    assert!(out.contains("EXIT=1"), "exit status 1: {out}");
}

/// SIGHUP (the terminal window closed, an ssh session dropped) while armed: neutral, the terminal
/// restored to cooked mode, exit 1.
#[test]
fn sighup_while_armed_restores_the_terminal_and_exits_1() {
    if !have_script() {
        return;
    }
    let bin = env!("CARGO_BIN_EXE_swerve");
    // In the background with the pty as stdin, so the test can learn its PID; `stty -a` after it
    // shows the terminal's modes once it is gone.
    let mut pty = Pty::start(&format!(
        "{bin} drive --sim </dev/tty & echo PID=$!; wait $!; echo EXIT=$?; stty -a"
    ));
    pty.wait_started();
    pty.arm();
    let raw = pty.raw();
    let pid: u32 = raw[raw.find("PID=").unwrap() + 4..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let st = Command::new("kill")
        .args(["-HUP", &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    pty.wait_raw("speed ");
    let out = pty.finish();
    assert!(summary(&out).contains("safety stop: interrupted"), "{out}");
    assert!(out.contains("EXIT=1"), "exit status 1: {out}");
    let modes = &out[out.find("EXIT=1").unwrap()..];
    assert!(
        modes.contains(" icanon") && modes.contains(" echo"),
        "cooked mode again: {modes}"
    );
}

/// Marks the child run of the panic test.
const PANIC_CHILD: &str = "SWERVE_TEST_PANIC_CHILD";

/// A crash while the live screen is up: the panic hook restores the terminal (leaves the
/// alternate screen, cooked mode) before the panic message is printed.
#[test]
fn the_terminal_is_restored_after_a_panic() {
    if !have_script() {
        return;
    }
    let me = std::env::current_exe().unwrap();
    let pty = Pty::start(&format!(
        "{PANIC_CHILD}=1 {} --exact panics_with_the_live_screen_up --ignored --nocapture \
         --test-threads 1; echo EXIT=$?; stty -a",
        me.display()
    ));
    let mut pty = pty;
    pty.wait_raw("speed ");
    let out = pty.finish();
    let left = out
        .find("\x1b[?1049l")
        .unwrap_or_else(|| panic!("never left the alternate screen: {out:?}"));
    let msg = out
        .find("deliberate panic with the live screen up")
        .unwrap_or_else(|| panic!("no panic message: {out:?}"));
    assert!(
        left < msg,
        "the terminal was restored before the message: {out:?}"
    );
    assert!(!out.contains("EXIT=0"), "the child panicked: {out}");
    let modes = &out[out.find("EXIT=").unwrap()..];
    assert!(
        modes.contains(" icanon") && modes.contains(" echo"),
        "cooked mode again: {modes}"
    );
}

/// The child of [`the_terminal_is_restored_after_a_panic`] (run by it in a pty, never alone).
#[test]
#[ignore = "run in a pty by the_terminal_is_restored_after_a_panic"]
fn panics_with_the_live_screen_up() {
    assert!(
        std::env::var_os(PANIC_CHILD).is_some(),
        "only the_terminal_is_restored_after_a_panic runs this"
    );
    let _term = swerve_bringup::tui::Term::enter().expect("a terminal");
    panic!("deliberate panic with the live screen up");
}

/// A `.wpilog`'s entries by name: (type, payloads in order). A small reader of the `DataLog`
/// format (allwpilib `wpiutil/doc/datalog.adoc`); `tests/wpilog_roundtrip.rs` checks the same
/// writer against WPILib's own reader.
fn wpilog_entries(bytes: &[u8]) -> std::collections::BTreeMap<String, (String, Vec<Vec<u8>>)> {
    assert_eq!(&bytes[..6], b"WPILOG");
    let le = |b: &[u8]| b.iter().rev().fold(0u64, |a, &x| (a << 8) | u64::from(x));
    let extra = le(&bytes[8..12]) as usize;
    let mut at = 12 + extra;
    let mut names = std::collections::BTreeMap::new();
    let mut out = std::collections::BTreeMap::new();
    while at < bytes.len() {
        let bits = bytes[at] as usize;
        let (il, sl, tl) = ((bits & 3) + 1, ((bits >> 2) & 3) + 1, ((bits >> 4) & 7) + 1);
        at += 1;
        let id = le(&bytes[at..at + il]);
        let size = le(&bytes[at + il..at + il + sl]) as usize;
        at += il + sl + tl;
        let p = &bytes[at..at + size];
        at += size;
        if id == 0 {
            if p[0] == 0 {
                let entry = le(&p[1..5]);
                let mut q = 5;
                let mut s = Vec::new();
                for _ in 0..2 {
                    let n = le(&p[q..q + 4]) as usize;
                    s.push(String::from_utf8(p[q + 4..q + 4 + n].to_vec()).unwrap());
                    q += 4 + n;
                }
                names.insert(entry, s[0].clone());
                out.insert(s[0].clone(), (s[1].clone(), Vec::new()));
            }
        } else {
            out.get_mut(&names[&id]).unwrap().1.push(p.to_vec());
        }
    }
    out
}

/// `--wpilog` from the live screen: the session is recorded as the headless one is, and the
/// file is written when the screen closes.
#[test]
fn the_live_screen_writes_its_wpilog() {
    if !have_script() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("live.wpilog");
    let mut pty = Pty::drive(&format!("--wpilog {}", log.display()));
    pty.wait_started();
    pty.arm();
    pty.drive_forward(0.3);
    pty.send(b"\x1b");
    let out = pty.finish();
    assert!(out.contains("EXIT=0"), "exit status 0: {out}");
    let entries = wpilog_entries(&std::fs::read(&log).unwrap());
    for (name, ty) in [
        ("Swerve/ModuleStates/Measured", "double[]"),
        ("Swerve/ModuleStates/Setpoint", "double[]"),
        ("Swerve/ChassisSpeeds/Setpoint", "double[]"),
        ("Swerve/Pose", "double[]"),
        ("Swerve/Gyro/Connected", "boolean"),
        ("Swerve/Sticks", "double[]"),
    ] {
        assert_eq!(entries[name].0, ty, "{name}");
    }
    let poses = &entries["Swerve/Pose"].1;
    assert!(poses.len() > 10, "{} poses", poses.len());
    let last = poses.last().unwrap();
    assert_eq!(last.len(), 24);
    let x = f64::from_le_bytes(last[..8].try_into().unwrap());
    assert!(
        x > 0.3,
        "the log's last pose is past where the screen showed it: {x}"
    );
    // The sticks pushed forward at some period.
    assert!(
        entries["Swerve/Sticks"]
            .1
            .iter()
            .any(|p| f64::from_le_bytes(p[..8].try_into().unwrap()) > 0.1)
    );
}
