//! `drive`: the full teleoperation loop, as a plain state machine over a [`Rig`].
//!
//! Each period (50 Hz by default, up to 250 Hz):
//! operator sticks → the seed's radial deadband and power curve ([`StickShaping`]) →
//! field-relative with the gyro (or robot-relative) → kinematics → desaturation → Step-3 spin
//! control ([`SpinControl`]) → SPARK setpoints (velocity for drive, position for spin) → the
//! SPARK secondary heartbeat (through [`ArmGuard`], sent only from here) → odometry.
//!
//! # Inputs as data, outputs as frames
//! The operator is an [`OperatorSource`] polled once per period for [`Operator`] commands (the
//! TUI forwards keys and gamepad state, a script replays a file, tests hand in closures). The
//! loop's only outputs are CAN frames on the rig's bus and a [`DriveSnapshot`] per period for the
//! face. Time is the bus clock: under the in-process simulator a whole session runs
//! deterministically without sleeping.
//!
//! # Scheduling
//! Periods are absolute deadlines `start + k·period` on the bus clock; between deadlines the loop
//! reads the bus (telemetry). A late wake-up skips the missed deadlines (counted as overruns)
//! instead of bursting to catch up (WPILib `TimedRobot`, RELIABILITY.md §5.2). The loop measures
//! its period, p99 jitter (|period − nominal| over the last 1000 periods), overruns and bus load.
//!
//! # Safety model
//! * Starts disarmed; only [`Operator::Arm`] arms, and arming first configures and verifies every
//!   motor controller (unless `no_configure`; refused if one does not take it), then seeds every
//!   spin motor from a *fresh* absolute-encoder sample (never one from before the device booted — the boot race),
//!   refuses when any corner's module has no calibration, when the e-stop is latched, and when a
//!   roboRIO heartbeat has been heard ([`ArmGuard::arm`] listens for one first).
//! * Armed with the sticks deflected (a key held, a stick pushed), the loop ignores them until
//!   they have come back to centre once, so arming never starts the robot moving by itself.
//! * [`Operator::EStop`] (Space) is latched: disarm, neutral setpoints, heartbeat mask 0, the FRC
//!   broadcast Disable frame; arming is refused until the tool is restarted.
//! * Operator silence longer than [`INPUT_TIMEOUT`] (no [`Operator::Sticks`]) stops motion
//!   (zero speeds, wheels hold their direction); [`Operator::InputLost`] (gamepad unplugged,
//!   terminal focus lost, the face gone) disarms.
//! * A period that starts more than [`STALL_LIMIT`] after the previous heartbeat disarms instead
//!   of commanding (the SPARKs would time out at 100 ms anyway).
//! * A roboRIO heartbeat appearing while armed disarms at once (the guard watches every frame).
//! * Every corner's drive and spin motor controller and absolute encoder is watched from arming
//!   ([`Rig::watch`]): one already silent refuses arming, one silent longer than its stale limit
//!   while armed disarms (`fault: device_silent`, the report's `silent` names each device and
//!   how long). The gyro is not: losing it drops to robot-relative (below), and every corner
//!   stays controlled and observed.
//! * Every spin position loop is watched for a runaway on its own feedback (the absolute encoder
//!   when the loop closes on it, [`Rig::position_loop_on_absolute_encoder`], else the motor's
//!   encoder), with the bring-up procedures' [`RunawayWatch`] following the target every period:
//!   a module turning more than [`RUNAWAY_MARGIN_DEG`](super::motion::RUNAWAY_MARGIN_DEG) away
//!   from where a healthy loop can be disarms at once (`fault: runaway`, the report's `runaway`
//!   names the corner and the fix). A loop on the motor's own encoder with the motor inverted
//!   still reaches its setpoint: that is no runaway (`check` finds it).
//! * Odometry integrates only fresh module positions: a module whose drive or spin status is
//!   older than its stale limit makes the odometry invalid (`pose: null`, `odometry_invalid`
//!   says why) until the pose is reset with every module heard again — never a pose made of
//!   stale positions.
//! * Ctrl-C / SIGTERM set the guard's [`StopFlag`](super::safety::StopFlag): the loop disarms
//!   and returns. So does a bus that fails mid-session (an adapter unplugged): the report's
//!   `fault` says `signal` / `bus_error`, armed or not. Every exit path — return, error, panic —
//!   drops the guard, which sends neutral setpoints and a zero heartbeat.
//! * The loop never builds the roboRIO heartbeat (`0x01011840`); the guard refuses it anyway.

use std::collections::VecDeque;
use std::f64::consts::TAU;
use std::time::Duration;

use serde::Serialize;

use crate::can::{BusError, Frame, load};
use crate::input::{excerpt, limits};
use crate::profile::{Corner, Profile};
use crate::swerve::{
    ChassisSpeeds, DriverInput, Pose2d, Rotation2d, SpinControl, SpinMode, StickShaping,
    SwerveKinematics, SwerveModulePosition, SwerveModuleState, SwerveOdometry, Translation2d,
    desaturate, driver_speeds,
};

use super::configure::{self, MotionConfig, MotorRole};
use super::heading::GyroReading;
use super::motion::{RunawayWatch, runaway_text};
use super::rig::{MotorRef, Rig, RigError, wrap_pi};
#[cfg(doc)]
use super::safety::ArmGuard;
use super::safety::{ArmState, DisarmReason, STALL_LIMIT, SafetyError, SilentDevice, stale_limit};
use super::{Event, Observer};

/// Default loop rate.
pub const DEFAULT_RATE_HZ: f64 = 50.0;
/// Fastest allowed loop rate.
pub const MAX_RATE_HZ: f64 = 250.0;
/// Slowest allowed loop rate: the SPARK heartbeat must come well inside 100 ms, and the guard
/// disarms a loop whose heartbeats are more than 60 ms apart.
pub const MIN_RATE_HZ: f64 = 20.0;
/// Operator silence after which motion stops (issue 6: "keyboard > 250 ms").
pub const INPUT_TIMEOUT: Duration = Duration::from_millis(250);
/// How long arming waits for each fresh absolute-encoder and motor-encoder sample.
pub const SEED_TIMEOUT: Duration = Duration::from_millis(500);
/// Periods kept for the jitter statistics.
pub const JITTER_WINDOW: usize = 1000;
/// The window the bus load is measured over.
pub const LOAD_WINDOW: Duration = Duration::from_secs(1);
/// Worst-case bits of one 8-byte extended frame on the wire (80 + 10·8, `can::load`).
const HEARTBEAT_BITS: u64 = 160;
/// Classic CAN bit rate assumed when the profile gives none.
pub const DEFAULT_BITRATE: u32 = 1_000_000;

/// How the loop is configured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveConfig {
    /// Loop rate, Hz ([`MIN_RATE_HZ`]..=[`MAX_RATE_HZ`]).
    pub rate_hz: f64,
    /// Start field-relative (when a gyro is available).
    pub field_relative: bool,
    /// Fraction of the profile's maximum speed and turn rate full stick asks for (0 < f ≤ 1).
    pub max_speed_fraction: f64,
    /// Deadband and power curve.
    pub shaping: StickShaping,
    /// Stop after this much bus time (headless runs).
    pub duration: Option<Duration>,
    /// Don't configure the motor controllers at arm (`--no-configure`: the team's robot code
    /// manages their configuration).
    pub no_configure: bool,
}

impl Default for DriveConfig {
    fn default() -> Self {
        Self {
            rate_hz: DEFAULT_RATE_HZ,
            field_relative: true,
            max_speed_fraction: 0.5,
            shaping: StickShaping::default(),
            duration: None,
            no_configure: false,
        }
    }
}

impl DriveConfig {
    /// Checks the ranges; the message names the option.
    pub fn validate(&self) -> Result<(), String> {
        if !(MIN_RATE_HZ..=MAX_RATE_HZ).contains(&self.rate_hz) {
            return Err(format!(
                "--rate {}: the loop runs at {MIN_RATE_HZ}–{MAX_RATE_HZ} Hz (SPARKs time out after \
                 100 ms without a heartbeat)",
                self.rate_hz
            ));
        }
        if !(self.max_speed_fraction > 0.0 && self.max_speed_fraction <= 1.0) {
            return Err(format!(
                "--max-speed {}: a fraction of the profile's max_speed_mps, greater than 0 and at \
                 most 1",
                self.max_speed_fraction
            ));
        }
        Ok(())
    }

    /// The loop period (the rate clamped to its range, so a config that skipped
    /// [`DriveConfig::validate`] cannot make an impossible period).
    #[must_use]
    pub fn period(&self) -> Duration {
        let hz = if self.rate_hz.is_finite() {
            self.rate_hz.clamp(MIN_RATE_HZ, MAX_RATE_HZ)
        } else {
            MIN_RATE_HZ
        };
        Duration::from_secs_f64(1.0 / hz)
    }
}

/// What the operator asks for. Faces turn keys, gamepad events and script lines into these.
#[derive(Debug, Clone, PartialEq)]
pub enum Operator {
    /// The operator's current sticks (robot axes, each −1..=1). Must keep coming: silence longer
    /// than [`INPUT_TIMEOUT`] stops motion.
    Sticks(DriverInput),
    /// Arm (deliberately): seed the spin motors, check for a roboRIO, start the heartbeat.
    Arm,
    /// Disarm (neutral, heartbeat stops); arming again is allowed.
    Disarm,
    /// Latched emergency stop: disarm, broadcast Disable, refuse to arm until restart.
    EStop,
    /// Field-relative on/off (ignored without a gyro).
    FieldRelative(bool),
    /// Toggle field-relative.
    ToggleFieldRelative,
    /// Zero the odometry pose and the field-relative heading here.
    ResetPose,
    /// The input device is gone (gamepad unplugged, terminal focus lost, face exited): disarm.
    InputLost(String),
    /// End the session.
    Quit,
}

/// Where operator commands come from: polled once per period with the bus time.
pub trait OperatorSource {
    fn poll(&mut self, now: Duration) -> Vec<Operator>;
}

impl<F: FnMut(Duration) -> Vec<Operator>> OperatorSource for F {
    fn poll(&mut self, now: Duration) -> Vec<Operator> {
        self(now)
    }
}

/// The drive script's commands (`drive` takes three stick values, the others none).
pub const SCRIPT_COMMANDS: [&str; 9] = [
    "arm",
    "disarm",
    "estop",
    "stop",
    "drive",
    "field-relative",
    "robot-relative",
    "reset-pose",
    "quit",
];

/// A timed list of commands (a parsed `--script`, a test): each is delivered at the first poll
/// at or after its time, measured from the first poll.
#[derive(Debug, Clone, Default)]
pub struct Script {
    steps: VecDeque<(Duration, Operator)>,
    start: Option<Duration>,
    /// The last sticks given, repeated every poll (a script holds the stick where it put it).
    hold: Option<DriverInput>,
}

impl Script {
    /// A script from `(time since start, command)` pairs (sorted by time here).
    #[must_use]
    pub fn new(mut steps: Vec<(Duration, Operator)>) -> Self {
        steps.sort_by_key(|s| s.0);
        Self {
            steps: steps.into(),
            start: None,
            hold: None,
        }
    }

    /// When the last command is due.
    #[must_use]
    pub fn length(&self) -> Duration {
        self.steps.back().map_or(Duration::ZERO, |s| s.0)
    }

    /// Parses the `--script` format: one command per line, `TIME COMMAND [ARGS]`, `#` comments.
    /// `TIME` is seconds from the start. Commands: `arm`, `disarm`, `estop`, `stop` (sticks to
    /// centre), `drive FORWARD LEFT ROTATE` (sticks, −1..=1, held until the next `drive`/`stop`),
    /// `field-relative`, `robot-relative`, `reset-pose`, `quit`. Errors name `name:line:column`.
    pub fn parse(text: &str, name: &str) -> Result<Self, String> {
        Self::parse_inner(text, name).map_err(|m| crate::input::excerpt_quoted(&m))
    }

    fn parse_inner(text: &str, name: &str) -> Result<Self, String> {
        let mut steps = Vec::new();
        for (ln, line) in text.lines().enumerate() {
            let body = line.split('#').next().unwrap_or("");
            let words: Vec<(usize, &str)> = split_words(body);
            if words.is_empty() {
                continue;
            }
            let at = |i: usize| {
                let col = line.get(..words[i].0).map_or(1, |s| s.chars().count() + 1);
                format!("{name}:{}:{col}", ln + 1)
            };
            let t = limits::SCRIPT_TIME_S
                .parse(words[0].1)
                .and_then(|t| limits::SCRIPT_TIME_S.duration(t))
                .map_err(|m| format!("{}: {m} (seconds from the start)", at(0)))?;
            let Some(&(_, cmd)) = words.get(1) else {
                return Err(format!("{}: a command must follow the time", at(0)));
            };
            let nargs = match cmd {
                "drive" => 3,
                c if SCRIPT_COMMANDS.contains(&c) => 0,
                other => {
                    return Err(format!(
                        "{}: unknown command `{}` ({})",
                        at(1),
                        excerpt(other),
                        SCRIPT_COMMANDS.join(", ").replace("drive", "drive F L R")
                    ));
                }
            };
            if words.len() != 2 + nargs {
                return Err(format!(
                    "{}: `{cmd}` takes {nargs} argument{}",
                    at(1),
                    if nargs == 1 { "" } else { "s" }
                ));
            }
            let op = match cmd {
                "arm" => Operator::Arm,
                "disarm" => Operator::Disarm,
                "estop" => Operator::EStop,
                "stop" => Operator::Sticks(DriverInput::default()),
                "field-relative" => Operator::FieldRelative(true),
                "robot-relative" => Operator::FieldRelative(false),
                "reset-pose" => Operator::ResetPose,
                "quit" => Operator::Quit,
                "drive" => {
                    let mut v = [0.0; 3];
                    for (k, slot) in v.iter_mut().enumerate() {
                        let (_, w) = words[2 + k];
                        *slot = limits::STICK
                            .parse(w)
                            .map_err(|m| format!("{}: {m}", at(2 + k)))?;
                    }
                    Operator::Sticks(DriverInput {
                        forward: v[0],
                        left: v[1],
                        rotate_ccw: v[2],
                    })
                }
                other => {
                    return Err(format!(
                        "{}: unknown command `{other}` (arm, disarm, estop, stop, drive F L R, \
                         field-relative, robot-relative, reset-pose, quit)",
                        at(1)
                    ));
                }
            };
            steps.push((t, op));
        }
        Ok(Self::new(steps))
    }

    /// The steps, in time order.
    #[must_use]
    pub fn into_steps(self) -> Vec<(Duration, Operator)> {
        self.steps.into()
    }

    /// Whether the script arms anywhere.
    #[must_use]
    pub fn contains_arm(&self) -> bool {
        self.steps.iter().any(|s| s.1 == Operator::Arm)
    }

    /// How many commands ask for motion (sticks off centre).
    #[must_use]
    pub fn motion_commands(&self) -> usize {
        self.steps
            .iter()
            .filter(|s| matches!(&s.1, Operator::Sticks(i) if *i != DriverInput::default()))
            .count()
    }

    /// The script without its `arm` commands.
    #[must_use]
    pub fn without_arm(self) -> Self {
        Self::new(
            self.steps
                .into_iter()
                .filter(|s| s.1 != Operator::Arm)
                .collect(),
        )
    }

    /// Whether every command has been delivered.
    #[must_use]
    pub fn is_done(&self) -> bool {
        self.steps.is_empty()
    }
}

fn queue_full(e: &RigError) -> bool {
    matches!(
        e,
        RigError::Bus(BusError::QueueFull { .. })
            | RigError::Safety(SafetyError::Bus(BusError::QueueFull { .. }))
    )
}

fn split_words(s: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in s.char_indices() {
        if c.is_whitespace() {
            if let Some(b) = start.take() {
                out.push((b, &s[b..i]));
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(b) = start {
        out.push((b, &s[b..]));
    }
    out
}

impl OperatorSource for Script {
    fn poll(&mut self, now: Duration) -> Vec<Operator> {
        let start = *self.start.get_or_insert(now);
        let mut out = Vec::new();
        while let Some((t, _)) = self.steps.front() {
            if start + *t > now {
                break;
            }
            let (_, op) = self.steps.pop_front().expect("front exists");
            if let Operator::Sticks(s) = op {
                self.hold = Some(s);
            } else {
                out.push(op);
            }
        }
        if let Some(s) = self.hold {
            out.push(Operator::Sticks(s));
        }
        out
    }
}

/// Loop timing statistics.
#[derive(Debug, Clone)]
pub struct LoopStats {
    nominal: Duration,
    last: Option<Duration>,
    periods: VecDeque<Duration>,
    /// Periods run.
    pub ticks: u64,
    /// Deadlines skipped because the loop woke too late.
    pub overruns: u64,
    /// Longest period seen.
    pub max_period: Duration,
}

/// Loop timing, for the view and the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoopTiming {
    pub rate_hz: f64,
    pub mean_period_ms: f64,
    pub p99_jitter_ms: f64,
    pub max_period_ms: f64,
    pub overruns: u64,
    pub ticks: u64,
}

impl LoopStats {
    #[must_use]
    pub fn new(nominal: Duration) -> Self {
        Self {
            nominal,
            last: None,
            periods: VecDeque::with_capacity(JITTER_WINDOW),
            ticks: 0,
            overruns: 0,
            max_period: Duration::ZERO,
        }
    }

    /// A period started at `now`.
    pub fn record(&mut self, now: Duration) {
        self.ticks += 1;
        if let Some(last) = self.last {
            let p = now.saturating_sub(last);
            if self.periods.len() == JITTER_WINDOW {
                self.periods.pop_front();
            }
            self.periods.push_back(p);
            self.max_period = self.max_period.max(p);
        }
        self.last = Some(now);
    }

    /// Forget the previous period start (after a deliberate pause such as arming).
    pub fn pause(&mut self) {
        self.last = None;
    }

    /// The 99th percentile of |period − nominal| over the window, ms.
    #[must_use]
    pub fn p99_jitter_ms(&self) -> f64 {
        if self.periods.is_empty() {
            return 0.0;
        }
        let mut j: Vec<f64> = self
            .periods
            .iter()
            .map(|p| (p.as_secs_f64() - self.nominal.as_secs_f64()).abs() * 1e3)
            .collect();
        j.sort_by(f64::total_cmp);
        let idx = ((j.len() as f64) * 0.99).ceil() as usize;
        j[idx.clamp(1, j.len()) - 1]
    }

    #[must_use]
    pub fn timing(&self) -> LoopTiming {
        let mean = if self.periods.is_empty() {
            0.0
        } else {
            self.periods.iter().map(Duration::as_secs_f64).sum::<f64>() / self.periods.len() as f64
        };
        LoopTiming {
            rate_hz: 1.0 / self.nominal.as_secs_f64(),
            mean_period_ms: mean * 1e3,
            p99_jitter_ms: self.p99_jitter_ms(),
            max_period_ms: self.max_period.as_secs_f64() * 1e3,
            overruns: self.overruns,
            ticks: self.ticks,
        }
    }
}

/// One module as the view shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModuleView {
    pub corner: String,
    /// Module position, m, robot frame.
    pub x_m: f64,
    pub y_m: f64,
    /// Commanded wheel speed (signed, m/s) and direction (rad, CCW, robot frame).
    pub cmd_speed_mps: f64,
    pub cmd_angle_rad: f64,
    /// Measured wheel speed (m/s, from the drive motor encoder) and direction (rad, from the
    /// seeded spin-motor encoder), when known.
    pub speed_mps: Option<f64>,
    pub angle_rad: Option<f64>,
}

/// What the loop shows each period.
#[allow(clippy::struct_excessive_bools)] // independent facts the view shows
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DriveSnapshot {
    /// Bus time, s.
    pub t_s: f64,
    pub state: ArmState,
    pub estop: bool,
    pub field_relative: bool,
    /// The loop steers by the gyro (fresh and calibrated).
    pub gyro: bool,
    /// The gyro's state in a line (`navX ok, 100 Hz`), when the profile has one.
    pub gyro_status: Option<String>,
    /// Operator input arrived within [`INPUT_TIMEOUT`].
    pub input_fresh: bool,
    /// Sticks in use this period (zero when stale or disarmed): forward, left, rotate.
    pub sticks: [f64; 3],
    /// Commanded chassis speeds, robot frame: vx, vy (m/s), omega (rad/s).
    pub chassis: [f64; 3],
    /// Measured chassis speeds from the modules (forward kinematics), when known.
    pub measured: Option<[f64; 3]>,
    pub modules: Vec<ModuleView>,
    /// Odometry pose: x, y (m), heading (rad) (meaningless while `odometry_invalid`).
    pub pose: [f64; 3],
    /// Why the odometry is invalid (a module went silent), when it is.
    pub odometry_invalid: Option<String>,
    pub timing: LoopTiming,
    /// Bus load over the last second (received + sent, worst-case stuffing), 0–1.
    pub bus_load: f64,
    /// The profile's maximum speed times `--max-speed`, m/s.
    pub max_speed_mps: f64,
    /// The last thing worth telling the operator.
    pub message: Option<String>,
}

/// The end-of-session report (`--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DriveReport {
    pub schema: u32,
    pub duration_s: f64,
    pub armed_s: f64,
    pub arms: u32,
    pub refused_arms: u32,
    /// Why the loop was disarmed at the end (or last disarmed).
    pub disarm_reason: Option<DisarmReason>,
    /// A safety stop that was not asked for (stall, roboRIO, input lost, bus error, signal);
    /// a signal or a bus failure that ended the session is recorded here even while disarmed.
    pub fault: Option<DisarmReason>,
    pub estop: bool,
    pub timing: LoopTiming,
    pub bus_load_max: f64,
    /// Odometry pose: x, y (m), heading (rad); `None` when the odometry is invalid.
    pub pose: Option<[f64; 3]>,
    /// Why the odometry is invalid (a module went silent), when it is.
    pub odometry_invalid: Option<String>,
    /// The devices that went silent while armed (the `device_silent` fault).
    pub silent: Vec<SilentDevice>,
    /// The spin loop that ran away (the `runaway` fault), in words: the corner and the fix.
    pub runaway: Option<String>,
    pub heartbeats: u64,
    /// The motor-controller configuration at the last arm (`null`: never armed).
    pub configuration: Option<MotionConfig>,
    /// Field-relative at the end of the session (it falls back to robot-relative when the gyro
    /// is lost).
    pub field_relative: bool,
    /// The gyro as last read (kind, state, samples, rate, bad packets).
    pub gyro: Option<GyroReading>,
    pub events: Vec<String>,
}

/// Why a session could not run at all.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    #[error("{0}")]
    Config(String),
    #[error(transparent)]
    Rig(#[from] RigError),
}

struct CornerCtl {
    corner: Corner,
    spin: SpinControl,
    /// (module angle rad, spin-motor rotations) when seeded from the absolute encoder.
    seed: Option<(f64, f64)>,
    cmd: SwerveModuleState,
    /// The runaway watch on the spin loop, from the last seeding.
    watch: Option<SpinWatch>,
}

/// What the runaway watch reads for one corner ([`RunawayWatch`], following the target).
struct SpinWatch {
    watch: RunawayWatch,
    /// The spin loop closes on the absolute encoder
    /// ([`Rig::position_loop_on_absolute_encoder`]): the watch reads it, else the motor's.
    loop_on_encoder: bool,
    /// The absolute encoder's module angle, unwrapped from the seed, radians.
    abs_unwrapped: f64,
    /// The feedback's module angle this period (read before the targets), radians.
    feedback: Option<f64>,
}

impl CornerCtl {
    /// The module angle a spin-motor position means (from the seed), radians, unwrapped.
    fn angle_at(&self, motor: f64) -> Option<f64> {
        let (a0, s0) = self.seed?;
        Some(a0 + (motor - s0) / self.spin.steer_ratio() * TAU)
    }

    /// The module angle the spin loop's own feedback reads now (and, for a loop on the
    /// absolute encoder, the latest sample folded into the unwrapped angle).
    fn read_feedback(&mut self, rig: &mut Rig<'_>) -> Option<f64> {
        let on_encoder = self.watch.as_ref()?.loop_on_encoder;
        let fb = if on_encoder {
            let w = self.watch.as_mut()?;
            if let Ok(Some(s)) = rig.read_abs(&self.corner)
                && let Some(a) = Rig::abs_angle(&self.corner, s.raw_rotations)
            {
                w.abs_unwrapped += wrap_pi(a - wrap_pi(w.abs_unwrapped));
            }
            Some(w.abs_unwrapped)
        } else {
            rig.spin_position(&self.corner)
                .and_then(|(p, _)| self.angle_at(p))
        };
        if let Some(w) = self.watch.as_mut() {
            w.feedback = fb;
        }
        fb
    }

    /// The runaway stop for this corner: its feedback read now against the target the watch
    /// follows; a runaway in words (what `drive` did about it included).
    fn runaway(&mut self, rig: &mut Rig<'_>) -> Option<String> {
        let fb = self.read_feedback(rig)?;
        let w = self.watch.as_ref()?;
        let (err, start) = w.watch.runaway(fb)?;
        Some(format!(
            "{}; the drive disarmed at once (neutral to every motor)",
            runaway_text(&self.corner.name, w.watch.target(), err, start)
        ))
    }
}

/// The drive loop's state: see the [module documentation](self).
#[allow(clippy::struct_excessive_bools)] // independent latches and modes
pub struct DriveLoop {
    cfg: DriveConfig,
    period: Duration,
    corners: Vec<CornerCtl>,
    kin: SwerveKinematics,
    odometry: Option<SwerveOdometry>,
    /// Heading estimate from the modules when there is no gyro (rad).
    est_heading: f64,
    last_positions: Vec<SwerveModulePosition>,
    heading_zero: f64,
    /// The last gyro heading steered by (relative to `heading_zero`).
    last_heading: f64,
    last_gyro: Option<GyroReading>,
    m_per_rot: f64,
    max_speed: f64,
    max_omega: f64,
    bitrate: u32,
    sticks: DriverInput,
    last_input: Option<Duration>,
    /// Armed with the sticks deflected: ignore them until they come back to centre.
    need_centre: bool,
    estop: bool,
    field_relative: bool,
    gyro: bool,
    stats: LoopStats,
    last_beat: Option<Duration>,
    chassis: ChassisSpeeds,
    load: VecDeque<(Duration, u64)>,
    sent_bits: u64,
    bus_load: f64,
    bus_load_max: f64,
    started: Option<Duration>,
    armed_since: Option<Duration>,
    armed_total: Duration,
    arms: u32,
    refused_arms: u32,
    last_reason: Option<DisarmReason>,
    fault: Option<DisarmReason>,
    message: Option<String>,
    events: Vec<String>,
    configuration: Option<MotionConfig>,
    quit: bool,
    /// Stale limits of the drive and spin motor-encoder status (odometry validity).
    drive_stale: Duration,
    spin_stale: Duration,
    odometry_invalid: Option<String>,
    silent: Vec<SilentDevice>,
    runaway: Option<String>,
}

impl std::fmt::Debug for DriveLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DriveLoop")
            .field("cfg", &self.cfg)
            .field("estop", &self.estop)
            .finish_non_exhaustive()
    }
}

impl DriveLoop {
    /// A loop for `profile` (every corner), disarmed.
    pub fn new(profile: &Profile, cfg: DriveConfig) -> Result<Self, DriveError> {
        cfg.validate().map_err(DriveError::Config)?;
        if profile.corners.is_empty() {
            return Err(DriveError::Config("the profile has no corners".into()));
        }
        let positions: Vec<Translation2d> = profile
            .corners
            .iter()
            .map(|c| Translation2d::new(c.position.x_m, c.position.y_m))
            .collect();
        let kin = SwerveKinematics::new(&positions)
            .map_err(|e| DriveError::Config(format!("module positions: {e}")))?;
        let steer = profile.drivetrain.steer_ratio;
        let corners = profile
            .corners
            .iter()
            .map(|c| CornerCtl {
                corner: c.clone(),
                spin: SpinControl::new(steer),
                seed: None,
                cmd: SwerveModuleState::default(),
                watch: None,
            })
            .collect();
        let max_speed = profile.robot.max_speed_mps * cfg.max_speed_fraction;
        let radius = positions.iter().map(|p| p.norm()).fold(0.0, f64::max);
        let max_omega = profile
            .robot
            .max_angular_speed_radps
            .unwrap_or(profile.robot.max_speed_mps / radius)
            * cfg.max_speed_fraction;
        let bitrate = if profile.bus.bitrate_bps > 0 {
            profile.bus.bitrate_bps
        } else {
            DEFAULT_BITRATE
        };
        let period = cfg.period();
        Ok(Self {
            cfg,
            period,
            corners,
            kin,
            odometry: None,
            est_heading: 0.0,
            last_positions: Vec::new(),
            heading_zero: 0.0,
            last_heading: 0.0,
            last_gyro: None,
            m_per_rot: profile.drivetrain.metres_per_drive_rotation(),
            max_speed,
            max_omega,
            bitrate,
            sticks: DriverInput::default(),
            last_input: None,
            need_centre: false,
            estop: false,
            field_relative: cfg.field_relative,
            gyro: false,
            stats: LoopStats::new(period),
            last_beat: None,
            chassis: ChassisSpeeds::ZERO,
            load: VecDeque::new(),
            sent_bits: 0,
            bus_load: 0.0,
            bus_load_max: 0.0,
            started: None,
            armed_since: None,
            armed_total: Duration::ZERO,
            arms: 0,
            refused_arms: 0,
            last_reason: None,
            fault: None,
            message: None,
            events: Vec::new(),
            configuration: None,
            quit: false,
            drive_stale: stale_limit(Duration::from_millis(u64::from(
                profile.drive.status_period_ms,
            ))),
            spin_stale: stale_limit(Duration::from_millis(u64::from(
                profile.spin.status_period_ms,
            ))),
            odometry_invalid: None,
            silent: Vec::new(),
            runaway: None,
        })
    }

    /// Whether the e-stop is latched.
    #[must_use]
    pub const fn estopped(&self) -> bool {
        self.estop
    }

    /// Corners whose installed module has no calibration (they must not be driven).
    #[must_use]
    pub fn uncalibrated(&self) -> Vec<String> {
        self.corners
            .iter()
            .filter(|c| !c.corner.calibration.is_calibrated())
            .map(|c| format!("{} (module {})", c.corner.name, c.corner.module))
            .collect()
    }

    fn note(&mut self, obs: &mut dyn Observer, rig: &Rig<'_>, e: &Event<'_>) {
        let line = format!("{:.3} s {e}", rig.now().as_secs_f64());
        self.message = Some(e.to_string());
        self.events.push(line);
        obs.event(e);
    }

    fn warn(&mut self, obs: &mut dyn Observer, rig: &Rig<'_>, message: String) {
        self.note(obs, rig, &Event::Warning { message });
    }

    fn disarmed(&mut self, obs: &mut dyn Observer, rig: &Rig<'_>, reason: DisarmReason) {
        let now = rig.now();
        if let Some(t) = self.armed_since.take() {
            self.armed_total += now.saturating_sub(t);
            self.last_reason = Some(reason);
            if !matches!(
                reason,
                DisarmReason::Requested | DisarmReason::EStop | DisarmReason::Dropped
            ) {
                self.fault = Some(reason);
            }
            self.last_beat = None;
            self.note(
                obs,
                rig,
                &Event::Arm {
                    armed: false,
                    reason: if reason == DisarmReason::Requested {
                        "on request".into()
                    } else {
                        reason.to_string()
                    },
                },
            );
        }
    }

    /// Ends the session on something the operator did not ask for (a signal, the bus failing):
    /// disarms, and records it as the session's fault even when it was not armed, so the
    /// session does not look like one that ended normally.
    fn end_on(&mut self, obs: &mut dyn Observer, rig: &mut Rig<'_>, reason: DisarmReason) {
        rig.guard.disarm(reason);
        self.disarmed(obs, rig, reason);
        self.fault.get_or_insert(reason);
    }

    /// Picks up a disarm the guard did by itself (a roboRIO frame seen while reading the bus).
    fn sync_guard(&mut self, obs: &mut dyn Observer, rig: &Rig<'_>) {
        if let ArmState::Disarmed(r) = rig.guard.state()
            && self.armed_since.is_some()
        {
            self.disarmed(obs, rig, r);
        }
    }

    /// Seeds every corner's spin controller from a fresh absolute-encoder sample and a fresh
    /// spin-motor position (the boot race: never trust a reading from before now).
    fn seed(&mut self, rig: &mut Rig<'_>) -> Result<(), String> {
        for i in 0..self.corners.len() {
            let corner = self.corners[i].corner.clone();
            let abs = rig
                .fresh_abs(&corner, SEED_TIMEOUT)
                .map_err(|e| e.to_string())?;
            let angle = Rig::abs_angle(&corner, abs.raw_rotations).ok_or_else(|| {
                format!(
                    "{}: module {} has no calibration",
                    corner.name, corner.module
                )
            })?;
            rig.fresh_spin(&corner, SEED_TIMEOUT)
                .map_err(|e| format!("{}: {e}", corner.name))?;
            let (spin_pos, _) = rig.spin_position(&corner).ok_or_else(|| {
                format!(
                    "{}: spin {} reports no position",
                    corner.name,
                    rig.motor_label(MotorRef::spin(corner.spin_id))
                )
            })?;
            let steer = self.corners[i].spin.steer_ratio();
            self.corners[i].spin = SpinControl::seeded(steer, angle, spin_pos);
            self.corners[i].seed = Some((angle, spin_pos));
            self.corners[i].watch = Some(SpinWatch {
                watch: RunawayWatch::new(angle),
                loop_on_encoder: rig
                    .position_loop_on_absolute_encoder(MotorRef::spin(corner.spin_id)),
                abs_unwrapped: angle,
                feedback: Some(angle),
            });
        }
        Ok(())
    }

    /// Prepares the rig: turns on the telemetry the loop reads and seeds the module angles for
    /// odometry (a failure here is only a warning: arming seeds again and refuses then).
    pub fn start(&mut self, rig: &mut Rig<'_>, obs: &mut dyn Observer) -> Result<(), DriveError> {
        rig.enable_telemetry()?;
        rig.pump(Duration::from_millis(50))?;
        self.started = Some(rig.now());
        let unc = self.uncalibrated();
        if !unc.is_empty() {
            self.warn(
                obs,
                rig,
                format!(
                    "no calibration for {}: arming is refused until `swerve offsets --write`",
                    unc.join(", ")
                ),
            );
        } else if let Err(e) = self.seed(rig) {
            self.warn(obs, rig, format!("cannot read the module angles yet: {e}"));
        }
        let g = rig.gyro();
        self.gyro = g.usable().is_some();
        if !self.gyro && self.field_relative {
            self.field_relative = false;
            self.warn(
                obs,
                rig,
                format!(
                    "no usable gyro heading ({}): driving robot-relative",
                    g.summary()
                ),
            );
        }
        if let Some(h) = g.usable() {
            self.heading_zero = h;
        }
        self.last_gyro = Some(g);
        self.reset_odometry(rig);
        Ok(())
    }

    fn module_positions(&self, rig: &Rig<'_>) -> Option<Vec<SwerveModulePosition>> {
        self.corners
            .iter()
            .map(|c| {
                let (angle0, spin0) = c.seed?;
                let (spin, _) = rig.spin_position(&c.corner)?;
                let (drive, _) = rig.drive_position(&c.corner)?;
                let angle = angle0 + (spin - spin0) / c.spin.steer_ratio() * TAU;
                Some(SwerveModulePosition::new(
                    drive * self.m_per_rot,
                    Rotation2d::from_radians(angle),
                ))
            })
            .collect()
    }

    /// The heading for odometry and field-relative: the gyro's while it is usable; when it is
    /// lost (stale, unplugged, calibrating), the loop says so once, drops to robot-relative and
    /// carries on from the wheels (never a silent wrong heading).
    fn heading(&mut self, rig: &mut Rig<'_>, obs: &mut dyn Observer) -> f64 {
        if !self.gyro {
            return self.est_heading;
        }
        let g = rig.gyro();
        let usable = g.usable();
        let summary = usable.is_none().then(|| g.summary());
        self.last_gyro = Some(g);
        if let Some(h) = usable {
            self.last_heading = h - self.heading_zero;
            return self.last_heading;
        }
        self.gyro = false;
        self.est_heading = self.last_heading;
        let was_field = self.field_relative;
        self.field_relative = false;
        self.warn(
            obs,
            rig,
            format!(
                "gyro lost ({}): {}",
                summary.unwrap_or_default(),
                if was_field {
                    "driving ROBOT-RELATIVE now (F for field-relative once it is back)"
                } else {
                    "odometry carries on from the wheels"
                }
            ),
        );
        self.est_heading
    }

    fn reset_odometry(&mut self, rig: &mut Rig<'_>) {
        if self.stale_module(rig).is_none() {
            self.odometry_invalid = None;
        }
        if let Some(h) = rig.heading() {
            self.heading_zero = h;
        }
        self.est_heading = 0.0;
        if let Some(p) = self.module_positions(rig) {
            self.odometry = Some(SwerveOdometry::new(
                &self.kin,
                Rotation2d::ZERO,
                &p,
                Pose2d::ZERO,
            ));
            self.last_positions = p;
        } else {
            self.odometry = None;
        }
    }

    /// The first module whose drive or spin position is older than its stale limit, in words.
    fn stale_module(&self, rig: &Rig<'_>) -> Option<String> {
        let now = rig.now();
        self.corners.iter().find_map(|c| {
            let parts = [
                (
                    MotorRef::drive(c.corner.drive_id),
                    rig.drive_position(&c.corner),
                    self.drive_stale,
                ),
                (
                    MotorRef::spin(c.corner.spin_id),
                    rig.spin_position(&c.corner),
                    self.spin_stale,
                ),
            ];
            parts.into_iter().find_map(|(m, pos, limit)| {
                let age = pos.map(|(_, t)| now.saturating_sub(t))?;
                (age > limit).then(|| {
                    format!(
                        "{}.{} ({}) silent for {} ms (stale limit {} ms)",
                        c.corner.name,
                        m.role.name(),
                        rig.motor_label(m),
                        age.as_millis(),
                        limit.as_millis()
                    )
                })
            })
        })
    }

    fn update_odometry(&mut self, rig: &mut Rig<'_>, obs: &mut dyn Observer) {
        if self.odometry_invalid.is_some() {
            return;
        }
        if self.odometry.is_some()
            && let Some(why) = self.stale_module(rig)
        {
            // A silent module's last position is not where it is: integrating it would report
            // a pose the robot is not at. Invalid until the pose is reset.
            self.odometry_invalid = Some(why.clone());
            self.warn(
                obs,
                rig,
                format!("odometry INVALID: {why} (Z / reset-pose once it is back)"),
            );
            return;
        }
        let Some(p) = self.module_positions(rig) else {
            return;
        };
        if self.odometry.is_none() || self.last_positions.len() != p.len() {
            self.reset_odometry(rig);
            return;
        }
        if !self.gyro {
            let deltas: Vec<SwerveModulePosition> = p
                .iter()
                .zip(&self.last_positions)
                .map(|(now, before)| {
                    SwerveModulePosition::new(now.distance_m - before.distance_m, now.angle)
                })
                .collect();
            self.est_heading += self.kin.to_twist(&deltas).dtheta;
        }
        let h = self.heading(rig, obs);
        if let Some(o) = self.odometry.as_mut() {
            o.update(Rotation2d::from_radians(h), &p);
        }
        self.last_positions = p;
    }

    fn arm(&mut self, rig: &mut Rig<'_>, obs: &mut dyn Observer) {
        if rig.guard.is_armed() {
            return;
        }
        let refuse = |this: &mut Self, rig: &Rig<'_>, obs: &mut dyn Observer, why: String| {
            this.refused_arms += 1;
            this.warn(obs, rig, format!("arming refused: {why}"));
        };
        if self.estop {
            refuse(
                self,
                rig,
                obs,
                "the emergency stop is latched; restart the tool to drive again".into(),
            );
            return;
        }
        let unc = self.uncalibrated();
        if !unc.is_empty() {
            refuse(
                self,
                rig,
                obs,
                format!(
                    "no calibration for {} (run `swerve offsets --write` with the wheels facing \
                     forward)",
                    unc.join(", ")
                ),
            );
            return;
        }
        if rig.telemetry.roborio.is_some() || rig.guard.roborio_seen().is_some() {
            refuse(self, rig, obs, SafetyError::RoborioPresent.to_string());
            return;
        }
        // The configuration before the first setpoint (its conversion factors decide what the
        // spin positions seeded next mean).
        match configure::before_motion(rig, !self.cfg.no_configure, obs) {
            Ok(c) => {
                let line = format!("{:.3} s configure: {}", rig.now().as_secs_f64(), c.detail);
                self.events.push(line);
                self.configuration = Some(c);
            }
            Err(e) => {
                refuse(self, rig, obs, e.to_string());
                return;
            }
        }
        self.note(
            obs,
            rig,
            &Event::Phase {
                name: "seeding",
                detail: "fresh absolute-encoder sample per module".into(),
            },
        );
        if let Err(e) = self.seed(rig) {
            refuse(self, rig, obs, e);
            return;
        }
        let corners: Vec<Corner> = self.corners.iter().map(|c| c.corner.clone()).collect();
        let silent = rig.watch(&corners.iter().collect::<Vec<_>>(), false);
        if !silent.is_empty() {
            rig.unwatch();
            refuse(self, rig, obs, RigError::Silent(silent).to_string());
            return;
        }
        match rig.guard.arm() {
            Ok(()) => {
                let now = rig.now();
                self.arms += 1;
                self.armed_since = Some(now);
                self.need_centre = self.input_fresh(now) && !self.centred(self.sticks);
                self.last_beat = Some(now);
                self.sent_bits += HEARTBEAT_BITS;
                self.reset_odometry_keep_pose(rig, obs);
                self.note(
                    obs,
                    rig,
                    &Event::Arm {
                        armed: true,
                        reason: String::new(),
                    },
                );
                if self.need_centre {
                    self.warn(
                        obs,
                        rig,
                        "armed with the sticks deflected: centre them to drive".into(),
                    );
                }
            }
            Err(e) => refuse(self, rig, obs, e.to_string()),
        }
    }

    /// After re-seeding, the module positions change basis: re-anchor odometry, keeping the pose.
    fn reset_odometry_keep_pose(&mut self, rig: &mut Rig<'_>, obs: &mut dyn Observer) {
        let pose = self.odometry.map_or(Pose2d::ZERO, |o| o.pose());
        if let Some(p) = self.module_positions(rig) {
            let h = self.heading(rig, obs);
            self.odometry = Some(SwerveOdometry::new(
                &self.kin,
                Rotation2d::from_radians(h),
                &p,
                pose,
            ));
            self.last_positions = p;
        }
    }

    /// Applies one operator command.
    pub fn apply(&mut self, rig: &mut Rig<'_>, obs: &mut dyn Observer, op: Operator) {
        let now = rig.now();
        match op {
            Operator::Sticks(s) => {
                self.sticks = s;
                self.last_input = Some(now);
            }
            Operator::Arm => {
                self.arm(rig, obs);
                self.stats.pause();
            }
            Operator::Disarm => {
                rig.guard.disarm(DisarmReason::Requested);
                self.disarmed(obs, rig, DisarmReason::Requested);
            }
            Operator::EStop => {
                let first = !self.estop;
                self.estop = true;
                rig.guard.disarm(DisarmReason::EStop);
                // The FRC broadcast Disable (arbitration ID 0, no data): "devices should disable
                // immediately" (frc-docs can-addressing, broadcast messages).
                if let Ok(f) = Frame::extended(0, &[]) {
                    let _ = rig.send(&f);
                }
                self.disarmed(obs, rig, DisarmReason::EStop);
                if first {
                    self.warn(
                        obs,
                        rig,
                        "EMERGENCY STOP latched: restart the tool to drive again".into(),
                    );
                }
            }
            Operator::FieldRelative(on) => self.set_field_relative(rig, obs, on),
            Operator::ToggleFieldRelative => {
                let on = !self.field_relative;
                self.set_field_relative(rig, obs, on);
            }
            Operator::ResetPose => {
                self.reset_odometry(rig);
                self.note(
                    obs,
                    rig,
                    &Event::Phase {
                        name: "pose reset",
                        detail: "odometry and field heading zeroed here".into(),
                    },
                );
            }
            Operator::InputLost(why) => {
                self.sticks = DriverInput::default();
                self.last_input = None;
                if rig.guard.is_armed() {
                    rig.guard.disarm(DisarmReason::InputLost);
                    self.disarmed(obs, rig, DisarmReason::InputLost);
                }
                self.warn(obs, rig, format!("input lost: {why}"));
            }
            Operator::Quit => self.quit = true,
        }
    }

    fn set_field_relative(&mut self, rig: &mut Rig<'_>, obs: &mut dyn Observer, on: bool) {
        if on && !self.gyro {
            let g = rig.gyro();
            let Some(h) = g.usable() else {
                self.warn(
                    obs,
                    rig,
                    format!(
                        "field-relative needs a gyro heading ({}); staying robot-relative",
                        g.summary()
                    ),
                );
                self.last_gyro = Some(g);
                return;
            };
            // The gyro is back: continue the heading from where the wheels carried it.
            self.heading_zero = h - self.est_heading;
            self.last_heading = self.est_heading;
            self.gyro = true;
            self.last_gyro = Some(g);
        }
        self.field_relative = on;
        self.message = Some(if on {
            "field-relative".into()
        } else {
            "robot-relative".into()
        });
    }

    /// Whether every stick is inside the deadband.
    fn centred(&self, s: DriverInput) -> bool {
        let db = self.cfg.shaping.deadband;
        s.forward.hypot(s.left) <= db && s.rotate_ccw.abs() <= db
    }

    fn input_fresh(&self, now: Duration) -> bool {
        self.last_input
            .is_some_and(|t| now.saturating_sub(t) <= INPUT_TIMEOUT)
    }

    /// Sends this period's setpoints (armed only). Errors mean the guard disarmed.
    /// Returns whether every setpoint went out: a full transmit queue (`ENOBUFS`) refuses some
    /// sends, and the loop then skips this period's heartbeat. The other setpoints are still
    /// tried, so a short burst costs one period, not one period per refused frame.
    fn command(&mut self, rig: &mut Rig<'_>, speeds: ChassisSpeeds) -> Result<bool, RigError> {
        let mut states = vec![SwerveModuleState::default(); self.corners.len()];
        self.kin.to_module_states(speeds, &mut states);
        desaturate(&mut states, self.max_speed);
        let rpm_per_mps = 60.0 / self.m_per_rot;
        let mut delivered = true;
        for (c, s) in self.corners.iter_mut().zip(&states) {
            let mut cmd = c.spin.command_state(*s, SpinMode::SmallestAngleReversible);
            if let Some(goal) = c.angle_at(cmd.spin_motor_rotations)
                && let Some(w) = c.watch.as_mut()
                && let Some(fb) = w.feedback
            {
                w.watch.follow(goal, fb);
            }
            // WPILib-style cosine scaling: a wheel still turning towards its target pushes less
            // in the wrong direction (SWERVE.md §2.3).
            if let (Some((a0, s0)), Some((spin, _))) = (c.seed, rig.spin_position(&c.corner)) {
                let measured = a0 + (spin - s0) / c.spin.steer_ratio() * TAU;
                cmd = cmd.cosine_scaled(Rotation2d::from_radians(measured));
            }
            c.cmd = cmd.state();
            let rpm = cmd.drive_speed_mps * rpm_per_mps;
            for (r, bits) in [
                (
                    rig.command_drive_velocity(&c.corner, rpm),
                    rig.request_bits(MotorRole::Drive),
                ),
                (
                    rig.command_spin(&c.corner, cmd.spin_motor_rotations),
                    rig.request_bits(MotorRole::Spin),
                ),
            ] {
                match r {
                    Ok(()) => self.sent_bits += bits,
                    Err(e) if queue_full(&e) => delivered = false,
                    Err(e) => return Err(e),
                }
            }
        }
        Ok(delivered)
    }

    /// One period at the rig's current time: input watchdog, stall check, setpoints, heartbeat,
    /// odometry, statistics.
    pub fn tick(&mut self, rig: &mut Rig<'_>, obs: &mut dyn Observer) -> DriveSnapshot {
        let now = rig.now();
        self.stats.record(now);
        self.sync_guard(obs, rig);
        self.update_odometry(rig, obs);
        let fresh = self.input_fresh(now);
        let armed = rig.guard.is_armed();
        if self.need_centre && fresh && self.centred(self.sticks) {
            self.need_centre = false;
            self.message = Some("sticks centred: driving".into());
        }
        let sticks = if fresh && armed && !self.estop && !self.need_centre {
            self.sticks
        } else {
            DriverInput::default()
        };
        let field = driver_speeds(sticks, &self.cfg.shaping, self.max_speed, self.max_omega);
        let heading = self.odometry.map_or(0.0, |o| o.pose().rotation.radians());
        let robot = if self.field_relative && self.gyro {
            field.from_field_relative(Rotation2d::from_radians(heading))
        } else {
            field
        };
        let robot = robot.discretize(self.period.as_secs_f64());
        self.chassis = if armed { robot } else { ChassisSpeeds::ZERO };
        if armed {
            if let Some(last) = self.last_beat
                && now.saturating_sub(last) > STALL_LIMIT
            {
                rig.guard.disarm(DisarmReason::Stalled);
                self.disarmed(obs, rig, DisarmReason::Stalled);
            } else if let Err(e) = rig.check_alive() {
                // A watched device went silent: the rig disarmed before this period commanded
                // anything.
                self.silent = rig.silenced().to_vec();
                self.disarmed(obs, rig, DisarmReason::DeviceSilent);
                self.warn(obs, rig, e.to_string());
            } else if let Some(why) = self.corners.iter_mut().find_map(|c| c.runaway(rig)) {
                // A spin loop pushing its module away from its target: nothing more is
                // commanded; every motor gets neutral now.
                rig.guard.disarm(DisarmReason::Runaway);
                self.disarmed(obs, rig, DisarmReason::Runaway);
                self.runaway = Some(why.clone());
                self.warn(obs, rig, why);
            } else {
                // Setpoints first, then the heartbeat that lets the SPARKs act on them.
                let sent = self.command(rig, robot).and_then(|delivered| {
                    if delivered {
                        rig.guard.heartbeat()?;
                    }
                    Ok(delivered)
                });
                match sent {
                    Ok(true) => {
                        self.last_beat = Some(now);
                        self.sent_bits += HEARTBEAT_BITS;
                    }
                    // A full transmit queue: no heartbeat this period, so the SPARKs never run on
                    // setpoints that were not delivered; if it stays full, the stall limit
                    // disarms within 60 ms (RELIABILITY.md §2: ENOBUFS while armed).
                    Ok(false) => {}
                    Err(RigError::Safety(SafetyError::NotArmed(r))) => {
                        self.disarmed(obs, rig, r);
                    }
                    Err(e) => {
                        rig.guard.disarm(DisarmReason::BusError);
                        self.disarmed(obs, rig, DisarmReason::BusError);
                        self.warn(obs, rig, format!("bus error: {e}"));
                    }
                }
            }
            self.sync_guard(obs, rig);
        }
        if !rig.guard.is_armed() {
            for c in &mut self.corners {
                c.cmd = SwerveModuleState::new(0.0, c.spin.module_angle());
            }
            self.chassis = ChassisSpeeds::ZERO;
        }
        self.measure_load(rig, now);
        self.snapshot(rig, now, fresh, sticks)
    }

    fn measure_load(&mut self, rig: &Rig<'_>, now: Duration) {
        let total = rig.telemetry.load_bits + self.sent_bits;
        self.load.push_back((now, total));
        while let Some(&(t, _)) = self.load.front() {
            if now.saturating_sub(t) <= LOAD_WINDOW || self.load.len() <= 2 {
                break;
            }
            self.load.pop_front();
        }
        if let (Some(&(t0, b0)), Some(&(t1, b1))) = (self.load.front(), self.load.back()) {
            let dt = t1.saturating_sub(t0);
            if dt >= Duration::from_millis(100) {
                self.bus_load = load::load_fraction(b1 - b0, dt, self.bitrate);
                self.bus_load_max = self.bus_load_max.max(self.bus_load);
            }
        }
    }

    fn snapshot(
        &self,
        rig: &Rig<'_>,
        now: Duration,
        fresh: bool,
        sticks: DriverInput,
    ) -> DriveSnapshot {
        let rpm_to_mps = self.m_per_rot / 60.0;
        let modules: Vec<ModuleView> = self
            .corners
            .iter()
            .map(|c| {
                let speed = rig
                    .drive_velocity_rpm(&c.corner)
                    .map(|rpm| rpm * rpm_to_mps);
                let angle = c.seed.and_then(|(a0, s0)| {
                    let (s, _) = rig.spin_position(&c.corner)?;
                    Some(crate::bringup::rig::wrap_pi(
                        a0 + (s - s0) / c.spin.steer_ratio() * TAU,
                    ))
                });
                ModuleView {
                    corner: c.corner.name.clone(),
                    x_m: c.corner.position.x_m,
                    y_m: c.corner.position.y_m,
                    cmd_speed_mps: c.cmd.speed_mps,
                    cmd_angle_rad: c.cmd.angle.radians(),
                    speed_mps: speed,
                    angle_rad: angle,
                }
            })
            .collect();
        let measured = modules
            .iter()
            .map(|m| {
                Some(SwerveModuleState::new(
                    m.speed_mps?,
                    Rotation2d::from_radians(m.angle_rad?),
                ))
            })
            .collect::<Option<Vec<_>>>()
            .map(|states| {
                let c = self.kin.to_chassis_speeds(&states);
                [c.vx, c.vy, c.omega]
            });
        let pose = self.odometry.map_or(Pose2d::ZERO, |o| o.pose());
        DriveSnapshot {
            t_s: now.as_secs_f64(),
            state: rig.guard.state(),
            estop: self.estop,
            field_relative: self.field_relative,
            gyro: self.gyro,
            gyro_status: self.last_gyro.as_ref().map(GyroReading::summary),
            input_fresh: fresh,
            sticks: [sticks.forward, sticks.left, sticks.rotate_ccw],
            chassis: [self.chassis.vx, self.chassis.vy, self.chassis.omega],
            measured,
            modules,
            pose: [pose.x(), pose.y(), pose.rotation.radians()],
            odometry_invalid: self.odometry_invalid.clone(),
            timing: self.stats.timing(),
            bus_load: self.bus_load,
            max_speed_mps: self.max_speed,
            message: self.message.clone(),
        }
    }

    /// The report so far.
    #[must_use]
    pub fn report(&self, rig: &Rig<'_>) -> DriveReport {
        let now = rig.now();
        let armed = self.armed_total
            + self
                .armed_since
                .map_or(Duration::ZERO, |t| now.saturating_sub(t));
        let pose = self.odometry.map_or(Pose2d::ZERO, |o| o.pose());
        DriveReport {
            schema: 1,
            duration_s: self
                .started
                .map_or(0.0, |t| now.saturating_sub(t).as_secs_f64()),
            armed_s: armed.as_secs_f64(),
            arms: self.arms,
            refused_arms: self.refused_arms,
            disarm_reason: self.last_reason,
            fault: self.fault,
            estop: self.estop,
            timing: self.stats.timing(),
            bus_load_max: self.bus_load_max,
            pose: self
                .odometry_invalid
                .is_none()
                .then(|| [pose.x(), pose.y(), pose.rotation.radians()]),
            odometry_invalid: self.odometry_invalid.clone(),
            silent: self.silent.clone(),
            runaway: self.runaway.clone(),
            heartbeats: rig.guard.heartbeats_sent(),
            configuration: self.configuration.clone(),
            field_relative: self.field_relative,
            gyro: self.last_gyro.clone(),
            events: self.events.clone(),
        }
    }

    /// Runs the session: [`Self::start`], then one period per deadline until [`Operator::Quit`],
    /// the configured duration, a stop signal or a bus failure (the last two end in a report
    /// whose `fault` says so); disarms before returning (and the guard's `Drop` sends neutral
    /// again when the rig goes). `on_tick` sees every period's snapshot. An error means the
    /// session could not start (the bus failed before the first period).
    pub fn run(
        &mut self,
        rig: &mut Rig<'_>,
        source: &mut dyn OperatorSource,
        obs: &mut dyn Observer,
        on_tick: &mut dyn FnMut(&DriveSnapshot),
    ) -> Result<DriveReport, DriveError> {
        self.start(rig, obs)?;
        let begin = rig.now();
        let mut next = begin + self.period;
        loop {
            match rig.pump_until(next) {
                Ok(()) => {}
                Err(RigError::Stopped(_)) => {
                    self.end_on(obs, rig, DisarmReason::Signal);
                    break;
                }
                Err(e) => {
                    // The bus failed mid-session (an adapter unplugged, the interface taken
                    // down): a safety stop, reported like the others, not a failure to start.
                    self.end_on(obs, rig, DisarmReason::BusError);
                    self.warn(obs, rig, format!("bus error, session ended: {e}"));
                    break;
                }
            }
            let now = rig.now();
            next += self.period;
            for op in source.poll(now) {
                let arming = op == Operator::Arm;
                self.apply(rig, obs, op);
                if arming {
                    // Arming waits on the bus (seeding, roboRIO listen): restart the schedule.
                    next = rig.now() + self.period;
                }
            }
            if rig.guard.stop_flag().is_set() {
                self.end_on(obs, rig, DisarmReason::Signal);
                break;
            }
            let snap = self.tick(rig, obs);
            on_tick(&snap);
            // Absolute deadlines: when this period's work ran past the next deadline, skip every
            // missed one (counted as overruns) rather than bursting to catch up.
            let now = rig.now();
            if now >= next {
                let behind = now.saturating_sub(next).as_nanos() / self.period.as_nanos() + 1;
                self.stats.overruns += behind as u64;
                next += self.period * behind as u32;
            }
            if self.quit
                || self
                    .cfg
                    .duration
                    .is_some_and(|d| rig.now().saturating_sub(begin) >= d)
            {
                break;
            }
        }
        rig.guard.disarm(DisarmReason::Requested);
        self.disarmed(obs, rig, DisarmReason::Requested);
        Ok(self.report(rig))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn script_parses_and_names_bad_lines() {
        let s = Script::parse(
            "# demo\n0 arm\n0.5 drive 0.5 0 0  # forward\n2 stop\n2.5 quit\n",
            "demo.txt",
        )
        .unwrap();
        assert_eq!(s.length(), Duration::from_millis(2500));
        let e = Script::parse("0 arm\n1 drive 2 0 0\n", "x.txt").unwrap_err();
        assert!(e.starts_with("x.txt:2:9:"), "{e}");
        let e = Script::parse("  zero arm\n", "x.txt").unwrap_err();
        assert!(e.starts_with("x.txt:1:3:"), "{e}");
        let e = Script::parse("1 fly\n", "x.txt").unwrap_err();
        assert!(e.contains("unknown command `fly`"), "{e}");
        let e = Script::parse("1 drive 0 0\n", "x.txt").unwrap_err();
        assert!(e.contains("takes 3 arguments"), "{e}");
    }

    #[test]
    fn script_holds_sticks_and_delivers_on_time() {
        let mut s = Script::parse("0 arm\n0.1 drive 1 0 0\n0.3 stop\n", "s").unwrap();
        let t = Duration::from_millis;
        assert_eq!(s.poll(t(1000)), vec![Operator::Arm]);
        assert!(s.poll(t(1050)).is_empty());
        let full = DriverInput {
            forward: 1.0,
            left: 0.0,
            rotate_ccw: 0.0,
        };
        assert_eq!(s.poll(t(1100)), vec![Operator::Sticks(full)]);
        assert_eq!(s.poll(t(1200)), vec![Operator::Sticks(full)]);
        assert_eq!(
            s.poll(t(1300)),
            vec![Operator::Sticks(DriverInput::default())]
        );
        assert!(s.is_done());
    }

    #[test]
    fn jitter_is_the_99th_percentile_of_the_period_error() {
        let mut st = LoopStats::new(Duration::from_millis(20));
        let mut t = Duration::ZERO;
        st.record(t);
        for i in 0..200 {
            // Three periods in two hundred are 5 ms late (more than 1 %), the rest on time.
            t += Duration::from_millis(if i % 100 == 99 || i == 50 { 25 } else { 20 });
            st.record(t);
        }
        assert!((st.p99_jitter_ms() - 5.0).abs() < 1e-9);
        assert!((st.timing().max_period_ms - 25.0).abs() < 1e-9);
        let mut st = LoopStats::new(Duration::from_millis(20));
        for k in 0..10 {
            st.record(Duration::from_millis(20 * k));
        }
        assert!(st.p99_jitter_ms().abs() < 1e-9);
        // Exactly 1 % late: the 99th percentile (nearest rank) is still on time.
        let mut st = LoopStats::new(Duration::from_millis(20));
        let mut t = Duration::ZERO;
        st.record(t);
        for i in 0..100 {
            t += Duration::from_millis(if i == 7 { 30 } else { 20 });
            st.record(t);
        }
        assert!(st.p99_jitter_ms().abs() < 1e-9);
    }

    #[test]
    fn config_ranges() {
        let ok = DriveConfig::default();
        assert!(ok.validate().is_ok());
        assert!(
            DriveConfig {
                rate_hz: 500.0,
                ..ok
            }
            .validate()
            .is_err()
        );
        assert!(
            DriveConfig {
                max_speed_fraction: 0.0,
                ..ok
            }
            .validate()
            .is_err()
        );
        assert_eq!(ok.period(), Duration::from_millis(20));
    }
}
