//! `swerve drive`: the teleoperation loop, live on a terminal or headless from a script.

use crate::input::{self, limits};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};
use crossbeam_channel::{Receiver, Sender, TryRecvError};

use super::common::{BusArgs, Session, arm_guard};
use super::{EXIT_OK, EXIT_PROBLEMS};
use crate::bringup::drive::{
    DEFAULT_RATE_HZ, DriveConfig, DriveLoop, DriveReport, DriveSnapshot, Operator, Script,
};
use crate::bringup::rig::Rig;
use crate::bringup::safety::ArmGuard;
use crate::can::{Bus, BusError, Frame};
use crate::devices::ctre_phoenix::talonfx::TalonFxBackend;
use crate::sim::SimHandle;
use crate::tui::drive::DriveScreen;
use crate::tui::gamepad::Gamepad;
use crate::tui::keyboard::{KeyAction, Keyboard};

pub const LONG_ABOUT: &str = "\
Drive the robot: sticks → the seed's radial deadband and power curve → field-relative with the \
gyro (or robot-relative) → kinematics → desaturation → Step-3 spin control → SPARK setpoints \
(velocity for drive, position for spin), the SPARK heartbeat and odometry, 50 times a second.

The gyro is the profile's (a navX on USB serial, a Pigeon 2 through CTRE's Phoenix 6, a \
Canandgyro on CAN). Field-relative needs it fresh and calibrated: a gyro that is calibrating, \
silent or unplugged at the start — or lost while driving — drops the loop to robot-relative \
with a notice on screen and in the report (F turns field-relative back on once it is back).

On a terminal this is a live screen: four wheel vectors, chassis velocity, a field plot with \
the odometry trail (and the simulator's true pose under --sim), loop timing, bus load and the \
arm state. Keys: Enter twice to ARM, Space for a latched EMERGENCY STOP, X to disarm, WASD or \
arrows to translate, Q/E to turn, Shift for slow, F field/robot-relative, Z zero the pose, \
Esc or Ctrl-C to quit. With --input gamepad: left stick translates, right stick turns, a held \
shoulder button is the dead-man switch, Start (with the dead-man held) arms, B is the e-stop.

Safety: the robot starts disarmed and arming is deliberate. Arming configures every motor \
controller from the profile and verifies it (as `swerve configure` does, not persisted; refused \
if one does not take it; --no-configure skips this), reads a fresh absolute-encoder sample per \
module, refuses uncalibrated modules, and refuses when a roboRIO heartbeat is on the \
bus. Space latches an e-stop until restart. Ctrl-C, SIGTERM, a crash, the terminal losing focus, \
a gamepad disconnect or the loop stalling past 60 ms all stop the motors; input silence (no key \
repeat for 250 ms) stops motion. The enable heartbeat comes only from the loop, so if the loop \
stops the SPARKs stop within 100 ms. Every exit sends neutral setpoints.

Headless (scripts, CI): --arm --duration SECS holds the wheels armed at zero speed; \
--arm --script FILE replays a timed script, one command per line (`TIME COMMAND`):
  0     arm            (implied by --arm)
  0.5   drive 0.5 0 0  (forward, left, rotate-ccw stick values, -1..1, held)
  2.0   stop
  2.5   quit
Nothing moves without --arm. Under --sim a headless run is deterministic and runs as fast as \
the machine allows; with --sim on a terminal it runs in real time.

Examples:
  swerve drive --sim
  swerve drive --profile robot.toml -i can0 --input gamepad --max-speed 0.3
  swerve drive --sim --arm --script scripts/drive-square.txt --json";

/// Where the sticks come from on the live screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InputKind {
    Keyboard,
    Gamepad,
}

#[derive(Debug, Clone, Args)]
pub struct DriveArgs {
    #[command(flatten)]
    pub bus: BusArgs,

    /// Control-loop rate, Hz (20–250).
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_RATE_HZ, value_parser = input::flag(&limits::DRIVE_RATE_HZ))]
    pub rate: f64,

    /// Operator input on the live screen.
    #[arg(long, value_enum, default_value_t = InputKind::Keyboard)]
    pub input: InputKind,

    /// Start robot-relative instead of field-relative (toggle with F).
    #[arg(long)]
    pub robot_relative: bool,

    /// Fraction of the profile's `max_speed_mps` (and turn rate) full stick asks for, 0–1.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.5, value_parser = input::flag(&limits::DRIVE_MAX_SPEED))]
    pub max_speed: f64,

    /// Headless: arm at the start (nothing moves without it).
    #[arg(long)]
    pub arm: bool,

    /// Headless: replay this timed script of commands (see --help).
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,

    /// Headless: stop after this many seconds (default: the script's length + 0.5 s).
    #[arg(long, value_name = "SECS", value_parser = input::flag(&limits::RUN_DURATION_S))]
    pub duration: Option<f64>,
    /// Don't configure the motor controllers first: for a team whose robot code manages their
    /// configuration. The robot then moves on whatever the controllers hold (see swerve
    /// configure --dry-run), and the report says so.
    #[arg(long)]
    pub no_configure: bool,
    /// Also write the session as a WPILib .wpilog (module states, chassis speeds, pose, gyro,
    /// sticks every period), headless or from the live screen (written when it closes).
    #[arg(long, value_name = "FILE")]
    pub wpilog: Option<std::path::PathBuf>,
}

/// Runs `swerve drive`.
pub fn run(args: &DriveArgs) -> Result<u8> {
    let mut cfg = DriveConfig {
        rate_hz: args.rate,
        field_relative: !args.robot_relative,
        max_speed_fraction: args.max_speed,
        no_configure: args.no_configure,
        ..DriveConfig::default()
    };
    cfg.validate().map_err(|e| anyhow!(e))?;
    let script = match &args.script {
        Some(p) => {
            let text = crate::input::file::read_text(p, &crate::input::file::SCRIPT)?;
            Some(Script::parse(&text, &p.display().to_string()).map_err(|e| anyhow!(e))?)
        }
        None => None,
    };
    // The navX streams at 100 Hz, or 200 Hz for a loop faster than 100 Hz (the realisable rates
    // at or above the loop's, GYRO.md §1.4).
    let navx = crate::devices::navx::driver::NavxConfig {
        update_hz: if args.rate > 100.0 { 200 } else { 100 },
        ..Default::default()
    };
    let session = Session::open_moving_with(&args.bus, navx, "drive")?;
    let terminal = session.output.interactive() && std::io::stdin().is_terminal();
    let headless = args.arm || script.is_some() || args.duration.is_some();
    if terminal && !headless {
        return interactive(session, args, cfg);
    }
    let mut script = script.unwrap_or_default();
    let demo = !headless;
    if demo {
        eprintln!(
            "swerve drive: stdin/stdout is not a terminal, so there is no live drive screen. \
             Running the loop disarmed for 1 s to check the robot answers (nothing moves).\n\
             For the live screen run it in a terminal; to drive headless use \
             --arm --script FILE or --arm --duration SECS (see swerve drive --help)."
        );
    }
    let len = script.length();
    cfg.duration = Some(match args.duration {
        Some(d) => limits::RUN_DURATION_S
            .duration(d)
            .map_err(|e| anyhow!("--duration: {e}"))?,
        None if demo => Duration::from_secs(1),
        None if args.script.is_some() => len + Duration::from_millis(500),
        None => bail!("--arm without --script needs --duration SECS (how long to stay armed)"),
    });
    if args.arm {
        script = Script::new(
            std::iter::once((Duration::ZERO, Operator::Arm))
                .chain(script.into_steps())
                .collect(),
        );
    } else if args.script.is_some() {
        // Nothing moves without --arm: say so, or a script that "worked" moved nothing silently.
        let moves = script.motion_commands();
        eprintln!(
            "warning: --arm was not given, so motion was ignored: the script runs disarmed \
             ({moves} drive command{} ignored{}, nothing moves); add --arm to drive it",
            if moves == 1 { "" } else { "s" },
            if script.contains_arm() {
                ", its `arm` too"
            } else {
                ""
            }
        );
        script = script.without_arm();
    }
    headless_run(session, cfg, script, args.arm, args.wpilog.as_deref())
}

fn pose3(sim: Option<&SimHandle>) -> Option<[f64; 3]> {
    sim.map(|s| {
        let p = s.truth().pose;
        // The simulator's heading is continuous; show it wrapped like the odometry's.
        [p.x, p.y, crate::bringup::rig::wrap_pi(p.heading)]
    })
}

#[derive(serde::Serialize)]
struct JsonOut<'a> {
    #[serde(flatten)]
    report: &'a DriveReport,
    sim_truth: Option<[f64; 3]>,
}

fn finish(report: &DriveReport, truth: Option<[f64; 3]>, json: bool, wanted_arm: bool) -> u8 {
    // A terminal that went away must not turn the summary into a panic.
    let mut out = std::io::stdout().lock();
    macro_rules! println {
        ($($t:tt)*) => {{ let _ = writeln!(out, $($t)*); }};
    }
    if json {
        let doc = JsonOut {
            report,
            sim_truth: truth,
        };
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
        );
    } else {
        let t = &report.timing;
        println!(
            "drive: {:.1} s, armed {:.1} s ({} arm{}{}), {}",
            report.duration_s,
            report.armed_s,
            report.arms,
            if report.arms == 1 { "" } else { "s" },
            if report.refused_arms > 0 {
                format!(", {} refused", report.refused_arms)
            } else {
                String::new()
            },
            match (report.estop, report.fault) {
                (true, _) => "ended by the EMERGENCY STOP".to_string(),
                (false, Some(f)) => format!("safety stop: {f}"),
                (false, None) => "ended normally".to_string(),
            }
        );
        println!(
            "loop: {:.0} Hz, mean period {:.2} ms, p99 jitter {:.2} ms, max {:.1} ms, {} overruns; bus load max {:.0}%",
            t.rate_hz,
            t.mean_period_ms,
            t.p99_jitter_ms,
            t.max_period_ms,
            t.overruns,
            report.bus_load_max * 100.0
        );
        if let Some(c) = &report.configuration {
            println!("configuration: {}", c.detail);
        }
        for d in &report.silent {
            println!("silent: {d}");
        }
        if let Some(why) = &report.runaway {
            println!("{why}");
        }
        match (report.pose, &report.odometry_invalid) {
            (Some(p), _) => println!(
                "odometry: x {:+.3} m, y {:+.3} m, heading {:+.1}°",
                p[0],
                p[1],
                p[2].to_degrees()
            ),
            (None, why) => println!(
                "odometry: INVALID ({}): no pose",
                why.as_deref().unwrap_or("a module went silent")
            ),
        }
        if let Some(p) = truth {
            println!(
                "sim truth: x {:+.3} m, y {:+.3} m, heading {:+.1}°",
                p[0],
                p[1],
                p[2].to_degrees()
            );
        }
    }
    let refused = wanted_arm && report.arms == 0;
    if report.fault.is_some() || refused {
        EXIT_PROBLEMS
    } else {
        EXIT_OK
    }
}

fn headless_run(
    session: Session,
    cfg: DriveConfig,
    mut script: Script,
    arm: bool,
    wpilog: Option<&std::path::Path>,
) -> Result<u8> {
    let mut log = crate::bringup::wpilog::MotionLog::new("drive");
    let mut progress = session.progress();
    let Session {
        profile,
        mut bus,
        mut cancoders,
        mut heading,
        mut talons,
        sim,
        output,
        stop,
        ..
    } = session;
    let report = {
        let guard = arm_guard(
            &mut *bus,
            &profile,
            talons.as_deref_mut().map(|t| t as &mut dyn TalonFxBackend),
            stop,
        );
        let mut rig = rig(
            guard,
            &profile,
            cancoders.as_deref_mut(),
            heading.as_deref_mut(),
        );
        let mut dl = DriveLoop::new(&profile, cfg).map_err(|e| anyhow!("{e}"))?;
        dl.run(&mut rig, &mut script, &mut progress, &mut |snap| {
            if wpilog.is_some() {
                log.drive(snap);
            }
        })
        .map_err(|e| anyhow!("{e}"))?
    };
    if let Some(path) = wpilog {
        super::characterize::write_file(path, log.finish().bytes())?;
    }
    Ok(finish(&report, pose3(sim.as_ref()), output.is_json(), arm))
}

fn rig<'a>(
    guard: ArmGuard<'a>,
    profile: &'a crate::profile::Profile,
    cancoders: Option<&'a mut (dyn crate::devices::ctre_phoenix::CancoderBackend + 'static)>,
    heading: Option<&'a mut (dyn crate::bringup::heading::HeadingSource + 'static)>,
) -> Rig<'a> {
    // Re-borrow the boxed backend for the rig's lifetime (`&mut dyn` is invariant in its bound).
    let cc = cancoders.map(|c| -> &'a mut dyn crate::devices::ctre_phoenix::CancoderBackend { c });
    let rig = Rig::new(guard, profile, cc);
    match heading {
        Some(h) => rig.with_heading(h),
        None => rig,
    }
}

/// Runs an in-process simulated bus no faster than the wall clock: every wait on the bus lets
/// the simulator step (as in a headless run), then sleeps until wall time catches up, so the
/// live screen under `--sim` moves in real time.
struct Paced {
    inner: Box<dyn Bus>,
    wall0: Instant,
    bus0: Duration,
}

impl Paced {
    fn new(inner: Box<dyn Bus>) -> Self {
        let bus0 = inner.now();
        Self {
            inner,
            wall0: Instant::now(),
            bus0,
        }
    }
}

impl Bus for Paced {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        self.inner.send(frame)
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
        let f = self.inner.recv(timeout)?;
        let ahead = self
            .inner
            .now()
            .saturating_sub(self.bus0)
            .saturating_sub(self.wall0.elapsed());
        if ahead > Duration::from_millis(1) {
            std::thread::sleep(ahead);
        }
        Ok(f)
    }

    fn now(&self) -> Duration {
        self.inner.now()
    }

    fn name(&self) -> &str {
        self.inner.name()
    }
}

type Latest = Arc<Mutex<Option<(DriveSnapshot, Option<[f64; 3]>)>>>;

fn interactive(session: Session, args: &DriveArgs, cfg: DriveConfig) -> Result<u8> {
    let Session {
        profile,
        bus,
        mut cancoders,
        mut heading,
        mut talons,
        sim,
        stop,
        ..
    } = session;
    let gamepad = match args.input {
        InputKind::Gamepad => Some(Gamepad::open().map_err(|e| anyhow!(e))?),
        InputKind::Keyboard => None,
    };
    let mut bus: Box<dyn Bus> = if sim.is_some() {
        Box::new(Paced::new(bus))
    } else {
        bus
    };
    let bus_name = if sim.is_some() {
        "simulated robot (--sim)".to_string()
    } else {
        bus.name().to_string()
    };
    // Everything that can fail before driving fails before the terminal changes mode.
    let mut dl = DriveLoop::new(&profile, cfg).map_err(|e| anyhow!("{e}"))?;
    let mut log = crate::bringup::wpilog::MotionLog::new("drive");
    let term = crate::tui::Term::enter().context("cannot start the live screen")?;
    let (tx, rx) = crossbeam_channel::unbounded::<Operator>();
    let latest: Latest = Arc::new(Mutex::new(None));
    let done = Arc::new(AtomicBool::new(false));
    let screen = DriveScreen {
        robot: profile.robot.name.clone(),
        bus: bus_name,
        input: match &gamepad {
            Some(g) => format!("gamepad {}", g.take().name),
            None if term.key_release => "keyboard".into(),
            None => "keyboard (repeat timeout)".into(),
        },
        ..DriveScreen::default()
    };
    let (exit_tx, exit_rx) = crossbeam_channel::bounded::<std::io::Result<()>>(1);
    {
        let latest = latest.clone();
        let done = done.clone();
        std::thread::Builder::new()
            .name("drive-ui".into())
            .spawn(move || {
                let r = ui_loop(term, screen, &tx, &latest, &done, gamepad.as_ref());
                let _ = exit_tx.send(r);
            })
            .context("cannot start the screen thread")?;
    }
    let result = {
        let guard = arm_guard(
            &mut *bus,
            &profile,
            talons.as_deref_mut().map(|t| t as &mut dyn TalonFxBackend),
            stop,
        );
        let mut rig = rig(
            guard,
            &profile,
            cancoders.as_deref_mut(),
            heading.as_deref_mut(),
        );
        let mut source = ChannelSource { rx, closed: false };
        let simh = sim.clone();
        dl.run(
            &mut rig,
            &mut source,
            &mut crate::bringup::Quiet,
            &mut |s| {
                if args.wpilog.is_some() {
                    log.drive(s);
                }
                let truth = pose3(simh.as_ref());
                *latest.lock().unwrap_or_else(PoisonError::into_inner) = Some((s.clone(), truth));
            },
        )
    };
    // The recording is the loop's, not the screen's: written even when the session ended in a
    // fault (what led up to it is the point of a log).
    let written = match &args.wpilog {
        Some(path) => super::characterize::write_file(path, log.finish().bytes()),
        None => Ok(()),
    };
    // The robot is stopped (the rig is gone: neutral sent). Let the screen thread restore the
    // terminal, but never wait on it for long: a terminal that went away (SIGHUP, a closed
    // window) can leave it stuck reading input, and the process must still exit.
    done.store(true, Ordering::SeqCst);
    let report = result.map_err(|e| anyhow!("{e}"));
    match exit_rx.recv_timeout(Duration::from_secs(1)) {
        Ok(Ok(())) => {}
        Ok(Err(e)) => eprintln!("warning: the screen failed: {e}"),
        Err(crossbeam_channel::RecvTimeoutError::Disconnected) => {
            crate::tui::restore();
            eprintln!("warning: the screen crashed (the robot was stopped)");
        }
        Err(crossbeam_channel::RecvTimeoutError::Timeout) => crate::tui::restore(),
    }
    let report = report?;
    written?;
    Ok(finish(&report, pose3(sim.as_ref()), false, false))
}

/// Operator commands from the screen thread; the screen gone means input lost.
struct ChannelSource {
    rx: Receiver<Operator>,
    closed: bool,
}

impl crate::bringup::drive::OperatorSource for ChannelSource {
    fn poll(&mut self, _now: Duration) -> Vec<Operator> {
        let mut out = Vec::new();
        // The screen thread checks the terminal too, but it may be stuck in the terminal
        // library when the terminal goes: the loop looks for itself every period.
        if !self.closed && crate::serial::terminal_gone() {
            self.closed = true;
            out.push(Operator::InputLost("the terminal went away".into()));
            out.push(Operator::Quit);
            return out;
        }
        loop {
            match self.rx.try_recv() {
                Ok(op) => out.push(op),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    if !self.closed {
                        self.closed = true;
                        out.push(Operator::InputLost("the screen closed".into()));
                        out.push(Operator::Quit);
                    }
                    break;
                }
            }
        }
        out
    }
}

/// What the screen forwards for the gamepad each frame: its button commands, then its sticks
/// while it is connected — or, once, input lost when it is gone (which disarms).
fn pad_ops(
    st: &crate::tui::gamepad::PadState,
    lost: &mut bool,
) -> (Vec<Operator>, Option<crate::swerve::DriverInput>) {
    let mut ops = st.pending.clone();
    if st.connected {
        return (ops, Some(st.sticks()));
    }
    if !*lost {
        *lost = true;
        ops.push(Operator::InputLost("gamepad disconnected".into()));
    }
    (ops, None)
}

fn ui_loop(
    mut term: crate::tui::Term,
    mut screen: DriveScreen,
    tx: &Sender<Operator>,
    latest: &Latest,
    done: &AtomicBool,
    gamepad: Option<&Gamepad>,
) -> std::io::Result<()> {
    use crate::serial::TerminalWait;
    use ratatui::crossterm::event::{self, Event as TermEvent};
    let mut kb = Keyboard::new(term.key_release);
    let mut last_draw: Option<Instant> = None;
    let mut pad_lost = false;
    let mut quitting = false;
    while !done.load(Ordering::SeqCst) {
        let now = Instant::now();
        // Wait on the terminal ourselves and ask crossterm only for input that is there: its
        // reader cannot survive a hung-up terminal (`serial::wait_terminal`).
        let input = match crate::serial::wait_terminal(Duration::from_millis(10)) {
            TerminalWait::Gone => {
                // The terminal went away (a closed window, a killed tmux, an ssh drop): nobody
                // holds the sticks or sees the screen. Disarm and end the session.
                let _ = tx.send(Operator::InputLost("the terminal went away".into()));
                let _ = tx.send(Operator::Quit);
                return Ok(());
            }
            TerminalWait::Quiet => false,
            TerminalWait::Input => true,
        };
        while input && event::poll(Duration::ZERO)? {
            match event::read()? {
                TermEvent::Key(k) => match kb.key(k, Instant::now()) {
                    KeyAction::Op(op) => {
                        if op == Operator::EStop {
                            kb.release_all();
                        }
                        if op == Operator::ResetPose {
                            screen.trail.clear();
                        }
                        screen.notice = None;
                        let _ = tx.send(op);
                    }
                    KeyAction::ConfirmArm => {
                        screen.notice = Some(
                            "press Enter again within 2 s to ARM (seeds the modules, checks for \
                             a roboRIO)"
                                .into(),
                        );
                    }
                    KeyAction::Quit => {
                        quitting = true;
                        screen.notice = Some("stopping…".into());
                        let _ = tx.send(Operator::Quit);
                    }
                    KeyAction::None => {}
                },
                TermEvent::FocusLost => {
                    kb.release_all();
                    let _ = tx.send(Operator::InputLost("the terminal lost focus".into()));
                }
                _ => {}
            }
        }
        if !kb.arm_pending(now) && screen.notice.as_deref().is_some_and(|n| n.contains("ARM")) {
            screen.notice = None;
        }
        let sticks = match gamepad {
            None => Some(kb.sticks(now)),
            Some(g) => {
                let (ops, sticks) = pad_ops(&g.take(), &mut pad_lost);
                for op in ops {
                    let _ = tx.send(op);
                }
                sticks
            }
        };
        if let Some(s) = sticks
            && !quitting
            && tx.send(Operator::Sticks(s)).is_err()
        {
            break;
        }
        if last_draw.is_none_or(|t| t.elapsed() >= Duration::from_millis(33)) {
            last_draw = Some(Instant::now());
            if let Some(n) = crate::tui::take_notices().pop() {
                screen.notice = Some(n);
            }
            if let Some((snap, truth)) =
                latest.lock().unwrap_or_else(PoisonError::into_inner).take()
            {
                screen.update(snap, truth);
            }
            term.terminal
                .draw(|f| crate::tui::drive::render(f, f.area(), &screen))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bringup::drive::OperatorSource;

    #[test]
    fn the_screen_going_away_is_input_lost_then_quit_once() {
        let (tx, rx) = crossbeam_channel::unbounded();
        let mut src = ChannelSource { rx, closed: false };
        tx.send(Operator::Arm).unwrap();
        assert_eq!(src.poll(Duration::ZERO), vec![Operator::Arm]);
        assert!(src.poll(Duration::ZERO).is_empty());
        tx.send(Operator::EStop).unwrap();
        drop(tx);
        let ops = src.poll(Duration::ZERO);
        assert_eq!(ops[0], Operator::EStop);
        assert!(matches!(ops[1], Operator::InputLost(_)));
        assert_eq!(ops[2], Operator::Quit);
        assert!(src.poll(Duration::ZERO).is_empty());
    }

    /// The gamepad path end to end without hardware: a synthetic evdev stream (dead-man and
    /// Start to arm, the left stick forward, then the pad unplugged) read by the pad's reader,
    /// forwarded as the screen does, drives the loop on the simulated robot; the disconnect
    /// disarms it.
    #[test]
    fn a_synthetic_gamepad_arms_drives_and_its_disconnect_disarms() {
        use crate::tui::gamepad::{AxisRanges, EventSource, PadState, read_batch};
        use evdev::{AbsoluteAxisCode, EventType, InputEvent, KeyCode};
        struct Stream(Vec<(u32, std::io::Result<Vec<InputEvent>>)>, u32);
        impl EventSource for Stream {
            fn fetch(&mut self) -> std::io::Result<Vec<InputEvent>> {
                self.1 += 1;
                match self.0.iter().position(|(at, _)| *at == self.1) {
                    Some(i) => self.0.remove(i).1,
                    None => Ok(Vec::new()),
                }
            }
        }
        let key = |k: KeyCode, v| InputEvent::new(EventType::KEY.0, k.0, v);
        let abs = |a: AbsoluteAxisCode, v| InputEvent::new(EventType::ABSOLUTE.0, a.0, v);
        let mut stream = Stream(
            vec![
                (
                    5,
                    Ok(vec![key(KeyCode::BTN_TL, 1), key(KeyCode::BTN_START, 1)]),
                ),
                (20, Ok(vec![abs(AbsoluteAxisCode::ABS_Y, -32768)])),
                (90, Err(std::io::Error::from_raw_os_error(19))),
            ],
            0,
        );
        let state = std::sync::Mutex::new(PadState {
            connected: true,
            ..PadState::default()
        });
        let mut lost = false;
        let mut source = |_now: Duration| {
            read_batch(&mut stream, &AxisRanges::default(), &state);
            let st = {
                let mut s = state.lock().unwrap();
                let out = s.clone();
                s.pending.clear();
                out
            };
            let (mut ops, sticks) = pad_ops(&st, &mut lost);
            ops.extend(sticks.map(Operator::Sticks));
            ops
        };
        let p = crate::profile::check_text(
            crate::cli::common::SEED_PROFILE,
            crate::cli::common::SEED_PROFILE_NAME,
        )
        .0
        .unwrap();
        let spec = crate::cli::common::sim_spec(&p).unwrap();
        let mut s = crate::sim::in_process(spec, &crate::sim::Scenario::default()).unwrap();
        let mut cc = s.sim.cancoders();
        let sparks = Rig::profile_sparks(&p);
        let guard = ArmGuard::new(&mut s.bus, &sparks, crate::bringup::safety::StopFlag::new());
        let mut rig = Rig::new(guard, &p, Some(&mut cc));
        let cfg = DriveConfig {
            duration: Some(Duration::from_secs(3)),
            ..DriveConfig::default()
        };
        let mut dl = DriveLoop::new(&p, cfg).unwrap();
        let report = dl
            .run(
                &mut rig,
                &mut source,
                &mut crate::bringup::Quiet,
                &mut |_| {},
            )
            .unwrap();
        drop(rig);
        assert_eq!(report.arms, 1, "{:?}", report.events);
        assert_eq!(
            report.fault,
            Some(crate::bringup::safety::DisarmReason::InputLost),
            "{:?}",
            report.events
        );
        assert!(
            report
                .events
                .iter()
                .any(|e| e.contains("input lost: gamepad disconnected")),
            "{:?}",
            report.events
        );
        assert_eq!(
            report
                .events
                .iter()
                .filter(|e| e.contains("input lost: gamepad"))
                .count(),
            1,
            "input lost once: {:?}",
            report.events
        );
        let x = s.sim.truth().pose.x;
        assert!(x > 0.3, "the left stick drove it forward: {x}");
        // Armed at poll 5, unplugged at poll 90: about 1.7 s armed of the 3 s session.
        assert!(
            report.armed_s > 1.4 && report.armed_s < 2.0,
            "{}",
            report.armed_s
        );
    }

    #[test]
    fn paced_bus_keeps_the_simulator_behind_the_wall_clock() {
        // Functional, not a speed test: the simulated clock must never run ahead of wall time
        // by more than the pacing slack.
        let s = crate::sim::in_process(
            crate::sim::SimSpec::seed_robot(),
            &crate::sim::Scenario::default(),
        )
        .unwrap();
        let mut bus = Paced::new(Box::new(s.bus));
        let wall = Instant::now();
        while bus.now() < Duration::from_millis(60) {
            let _ = bus.recv(Duration::from_millis(5)).unwrap();
            assert!(bus.now() <= wall.elapsed() + Duration::from_millis(3));
        }
    }
}
