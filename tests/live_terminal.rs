//! Issue 17 item 5: every face ends with its terminal. Each live view (and the one prompt) runs
//! in a pseudo-terminal the test owns; the test then closes the pty (the terminal of a killed
//! tmux or a dropped ssh: no signal, only a hang-up on the line — the child has no controlling
//! terminal, so the kernel sends no SIGHUP) or sends SIGTERM / SIGHUP / SIGINT, and checks the
//! process is gone within 2 s (the issue's bound), in the running state and in "done — press
//! any key". Every wait before that is for something on the screen, with a generous bound.
//!
//! The test plays the terminal: it answers the primary device-attributes query as xterm does
//! (no kitty keyboard protocol).

use std::ffi::OsStr;
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::OwnedFd;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rustix::event::{PollFd, PollFlags, Timespec};
use rustix::pty::OpenptFlags;

/// Upper bound of every wait for the screen: far beyond what a loaded machine needs.
const PATIENCE: Duration = Duration::from_secs(60);
/// How soon the process must be gone once its terminal is, or a signal came (issue 17).
const GONE_WITHIN: Duration = Duration::from_secs(2);

fn nz(n: u16) -> std::num::NonZeroU16 {
    std::num::NonZeroU16::new(n).unwrap()
}

enum ToPty {
    Write(Vec<u8>),
    Close,
}

/// A process on a pty whose master only the test holds.
struct Pty {
    child: Child,
    screen: Arc<Mutex<vt100::Parser>>,
    tx: Sender<ToPty>,
    io: Option<std::thread::JoinHandle<()>>,
}

fn io_loop(master: OwnedFd, screen: &Mutex<vt100::Parser>, rx: &Receiver<ToPty>) {
    let mut file = File::from(master);
    let mut raw: Vec<u8> = Vec::new();
    let mut answered = false;
    let mut buf = [0u8; 4096];
    loop {
        match rx.try_recv() {
            Ok(ToPty::Write(b)) => {
                let _ = file.write_all(&b);
            }
            // Dropping the only master descriptor hangs up the line.
            Ok(ToPty::Close) | Err(std::sync::mpsc::TryRecvError::Disconnected) => return,
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
        }
        let ready = {
            let mut fds = [PollFd::new(&file, PollFlags::IN)];
            let ts = Timespec {
                tv_sec: 0,
                tv_nsec: 20_000_000,
            };
            rustix::event::poll(&mut fds, Some(&ts)).unwrap_or(0) > 0
                && fds[0].revents().contains(PollFlags::IN)
        };
        if !ready {
            continue;
        }
        let n = match file.read(&mut buf) {
            Ok(0) | Err(_) => {
                // The child closed its side (EIO on a pty master): keep holding the master
                // until told to close, so "closing" stays the test's act.
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            Ok(n) => n,
        };
        screen.lock().unwrap().process(&buf[..n]);
        raw.extend_from_slice(&buf[..n]);
        if !answered && raw.windows(3).any(|w| w == b"\x1b[c") {
            answered = true;
            let _ = file.write_all(b"\x1b[?62;22c");
        }
    }
}

impl Pty {
    fn start(args: &[&str]) -> Self {
        let master =
            rustix::pty::openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY | OpenptFlags::CLOEXEC)
                .unwrap();
        rustix::pty::grantpt(&master).unwrap();
        rustix::pty::unlockpt(&master).unwrap();
        let name = rustix::pty::ptsname(&master, Vec::new()).unwrap();
        rustix::termios::tcsetwinsize(
            &master,
            rustix::termios::Winsize {
                ws_row: 34,
                ws_col: 100,
                ws_xpixel: 0,
                ws_ypixel: 0,
            },
        )
        .unwrap();
        let slave: OwnedFd = rustix::fs::open(
            OsStr::new(name.to_str().unwrap()),
            rustix::fs::OFlags::RDWR | rustix::fs::OFlags::NOCTTY | rustix::fs::OFlags::CLOEXEC,
            rustix::fs::Mode::empty(),
        )
        .unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_swerve"))
            .args(args)
            .env("TERM", "xterm-256color")
            .env_remove("SWERVE_PROFILE")
            .env_remove("SWERVE_IFACE")
            .current_dir(std::env::temp_dir())
            .stdin(Stdio::from(slave.try_clone().unwrap()))
            .stdout(Stdio::from(slave.try_clone().unwrap()))
            .stderr(Stdio::from(slave))
            .spawn()
            .unwrap();
        let screen = Arc::new(Mutex::new(vt100::Parser::new(nz(34), nz(100), 0)));
        let (tx, rx) = channel();
        let shared = screen.clone();
        let io = std::thread::spawn(move || io_loop(master, &shared, &rx));
        Self {
            child,
            screen,
            tx,
            io: Some(io),
        }
    }

    fn contents(&self) -> String {
        self.screen.lock().unwrap().screen().contents()
    }

    fn wait_for(&mut self, text: &str) {
        let deadline = Instant::now() + PATIENCE;
        loop {
            let s = self.contents();
            if s.contains(text) {
                return;
            }
            if let Some(st) = self.child.try_wait().unwrap() {
                panic!("exited ({st}) before showing `{text}`; the screen:\n{s}");
            }
            assert!(
                Instant::now() < deadline,
                "never saw `{text}`; the screen:\n{s}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn send(&self, bytes: &[u8]) {
        let _ = self.tx.send(ToPty::Write(bytes.to_vec()));
    }

    /// Hangs the terminal up: the test's master descriptor, the only one, is closed.
    fn close(&mut self) {
        let _ = self.tx.send(ToPty::Close);
        if let Some(io) = self.io.take() {
            io.join().unwrap();
        }
    }

    fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([sig, &self.child.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill {sig}");
    }

    /// Asserts the process ends within [`GONE_WITHIN`]; returns its exit status.
    fn gone(&mut self, what: &str) -> std::process::ExitStatus {
        let t0 = Instant::now();
        loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                return st;
            }
            if t0.elapsed() > GONE_WITHIN {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!(
                    "still running {:?} after {what}; the screen was:\n{}",
                    GONE_WITHIN,
                    self.contents()
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Pty {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = self.tx.send(ToPty::Close);
        if let Some(io) = self.io.take() {
            let _ = io.join();
        }
    }
}

fn scenario(name: &str) -> String {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/scenarios")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

/// How to end a view.
#[derive(Clone, Copy, Debug)]
enum End {
    Close,
    Signal(&'static str),
}

fn end(p: &mut Pty, how: End) -> std::process::ExitStatus {
    match how {
        End::Close => {
            p.close();
            p.gone("the terminal closed")
        }
        End::Signal(s) => {
            p.signal(s);
            p.gone(s)
        }
    }
}

const ENDS: [End; 4] = [
    End::Close,
    End::Signal("-TERM"),
    End::Signal("-HUP"),
    End::Signal("-INT"),
];

#[test]
fn offsets_live_view_ends_with_its_terminal_while_sampling_and_when_done() {
    let noisy = scenario("noisy_encoder");
    for how in ENDS {
        // Running: 400 samples take a while on the paced simulator; it is on screen sampling.
        let mut p = Pty::start(&[
            "offsets",
            "--sim",
            "--samples",
            "100000",
            "--scenario",
            &noisy,
        ]);
        p.wait_for("front_left");
        let st = end(&mut p, how);
        assert!(!st.success() || matches!(how, End::Close), "{how:?}: {st}");
        // Done — press any key.
        let mut p = Pty::start(&["offsets", "--sim", "--samples", "3"]);
        p.wait_for("any key");
        end(&mut p, how);
    }
}

#[test]
fn step_probe_and_gyro_live_views_end_with_their_terminal() {
    for how in [End::Close, End::Signal("-TERM")] {
        let mut p = Pty::start(&["step", "--sim", "--arm", "--step-time", "10"]);
        p.wait_for("step");
        end(&mut p, how);
        let mut p = Pty::start(&["probe", "--sim"]);
        p.wait_for("any key");
        end(&mut p, how);
        // The gyro view runs until q (a day under --sim).
        let mut p = Pty::start(&["gyro", "--sim"]);
        p.wait_for("navX");
        end(&mut p, how);
    }
}

#[test]
fn the_drive_screen_ends_with_its_terminal_disarmed_and_armed() {
    for how in ENDS {
        let mut p = Pty::start(&["drive", "--sim"]);
        p.wait_for("DISARMED");
        end(&mut p, how);
        let mut p = Pty::start(&["drive", "--sim"]);
        p.wait_for("DISARMED");
        p.send(b"\r");
        p.wait_for("press Enter again");
        p.send(b"\r");
        p.wait_for(" ARMED");
        end(&mut p, how);
    }
}

#[test]
fn the_robot_name_prompt_ends_with_its_terminal() {
    for how in [End::Close, End::Signal("-TERM"), End::Signal("-HUP")] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("robot.toml");
        let mut p = Pty::start(&["profile", "new", path.to_str().unwrap()]);
        p.wait_for("robot name");
        let st = end(&mut p, how);
        assert!(!st.success(), "{how:?}: {st}");
        assert!(
            !path.exists(),
            "{how:?}: no profile written without an answer"
        );
    }
}

#[test]
fn the_pty_harness_sees_a_view_that_keeps_running() {
    // The assertion above could fail: a view left alone keeps its terminal (the harness is
    // not what ends it).
    let mut p = Pty::start(&["gyro", "--sim"]);
    p.wait_for("navX");
    let t0 = Instant::now();
    while t0.elapsed() < GONE_WITHIN + Duration::from_millis(500) {
        assert!(p.child.try_wait().unwrap().is_none(), "ended by itself");
        std::thread::sleep(Duration::from_millis(50));
    }
    p.send(b"q");
    p.gone("q");
}
