//! Bring-up procedures (probe, identify, offsets, step, align, check) as plain Rust over a
//! [`crate::can::Bus`] and a [`crate::profile::Profile`], returning serde-serialisable reports.
//! No printing here: the faces (`src/cli/`, `src/tui/`) show progress through an [`Observer`].
//!
//! * [`probe`] — who is on the bus (and configuration drift); [`configure`] — the motor
//!   controllers' configuration, through a vendor-neutral seam; [`offsets`] — absolute-encoder
//!   offsets (and `--write`);
//!   [`step`] — spin step responses; [`wiring`] — which motor and encoder are really where; [`align`] — every wheel to 0, and `identify`; [`check`] —
//!   the headless bring-up (pass / fail / skip, `JUnit`); the drive loop is in `drive`;
//!   [`doctor`] — the laptop and the bus before bring-up, each problem with its fix.
//! * [`rig`] — the robot as procedures see it (telemetry, absolute-encoder reads with the
//!   fresh-sample wait, commands in the software sense); [`heading`] — the one seam every
//!   procedure reads the gyro through (Canandgyro, navX, Pigeon 2); [`motor`] — the one seam every
//!   procedure drives "a spin motor" and "a drive motor" through (REV SPARK over the wire, Talon
//!   FX through Phoenix 6); [`motion`] — seeding and one control
//!   cycle, shared by everything that moves; [`safety`] — the [`safety::ArmGuard`].
//!
//! # Progress: the [`Observer`] trait
//! Every procedure takes `&mut dyn Observer` and calls [`Observer::event`] as it goes, with an
//! [`Event`]: listening progress, each absolute-encoder sample per corner (for a dial per
//! module), each step-response sample (for a response plot), and phase / check results. The CLI
//! turns events into progress lines on stderr; the TUI renders them live. Events are borrowed and
//! short-lived: copy what you keep. An observer must not block for long (procedures call it from
//! their own loop, between bus reads), and it never changes what a procedure does — except
//! through the [`safety::StopFlag`] the procedure was given (the TUI's e-stop sets it).
//!
//! ```
//! use swerve_bringup::bringup::{Event, Observer};
//! let mut lines = Vec::new();
//! let mut obs = |e: &Event<'_>| lines.push(e.to_string());
//! obs.event(&Event::Phase { name: "listening", detail: "2.5 s".into() });
//! assert_eq!(lines, ["listening: 2.5 s"]);
//! ```
//!
//! # Time
//! Procedures never read the wall clock: they use `bus.now()` and wait with `bus.recv(timeout)`,
//! so the in-process simulator runs them deterministically without sleeping.
//!
//! # Safety
//! Anything that moves goes through [`safety::ArmGuard`]: disarmed until armed on purpose,
//! heartbeat only from the procedure's own loop, neutral on every exit, never the roboRIO
//! heartbeat, refuses to arm when a roboRIO is on the bus.

pub mod align;
pub mod characterize;
pub mod check;
pub mod configure;
pub mod diagnosis;
pub mod doctor;
pub mod drive;
pub mod gyro;
pub mod heading;
pub mod motion;
pub mod motor;
pub mod offsets;
pub mod probe;
pub mod rig;
pub mod safety;
pub mod step;
pub mod wiring;
pub mod wpilog;

use std::fmt;
use std::time::Duration;

/// What a procedure tells its face as it runs.
#[derive(Debug, Clone, PartialEq)]
pub enum Event<'a> {
    /// A phase begins (`listening`, `asking firmware`, `seeding`, `step`, …).
    Phase { name: &'a str, detail: String },
    /// Passive listening: `elapsed` of `total`, frames seen so far, devices seen so far.
    Listening {
        elapsed: Duration,
        total: Duration,
        frames: u64,
        devices: usize,
    },
    /// One absolute-encoder sample of a corner (`offsets`, seeding in `step`/`align`).
    EncoderSample {
        corner: &'a str,
        /// Sample number, from 1.
        index: usize,
        /// Samples planned.
        of: usize,
        /// The raw reading, rotations in `[0, 1)` (before the profile's offset).
        raw_rotations: f64,
        /// Magnet health where the encoder reports it (`green`, `orange`, `red`, `invalid`).
        health: Option<&'a str>,
    },
    /// One sample of a spin step response.
    StepSample {
        corner: &'a str,
        /// Time since the step was commanded.
        t: Duration,
        /// The step's target module angle, radians (WPILib frame, CCW positive).
        target_rad: f64,
        /// Module angle from the absolute encoder (offset applied), radians; unwrapped so a
        /// step across ±180° plots as a continuous line.
        absolute_rad: f64,
        /// Module angle from the spin motor's relative encoder, radians, unwrapped likewise.
        relative_rad: Option<f64>,
    },
    /// A step finished (one line per corner and target).
    StepDone {
        corner: &'a str,
        target_deg: f64,
        passed: bool,
        summary: String,
    },
    /// A check of `check` finished.
    Check {
        name: &'a str,
        status: &'a str,
        detail: &'a str,
    },
    /// Armed or disarmed (with the reason).
    Arm { armed: bool, reason: String },
    /// Something worth a warning line that is not itself a result.
    Warning { message: String },
    /// One reading of the gyro (`gyro`: the live dial), with the heading's range so far
    /// (degrees).
    GyroSample {
        elapsed: Duration,
        reading: &'a heading::GyroReading,
        min_deg: Option<f64>,
        max_deg: Option<f64>,
    },
    /// One control cycle of `check`'s motion checks (drive direction, module order, gyro
    /// sign): every module under control and the gyro's heading, for a `DataLog` (`--wpilog`).
    MotionCycle {
        /// The bus clock's time.
        t: Duration,
        modules: &'a [ModuleState<'a>],
        /// The gyro's heading, radians (CCW positive), when it can be read.
        heading_rad: Option<f64>,
    },
}

/// One module's state in an [`Event::MotionCycle`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModuleState<'a> {
    pub corner: &'a str,
    /// Module angle from the absolute encoder (offset applied), radians, wrapped to ±π.
    pub angle_rad: f64,
    /// The commanded module angle, radians, wrapped to ±π.
    pub setpoint_rad: f64,
    /// Distance the wheel has rolled by its drive motor's encoder, metres, and when the encoder
    /// was sampled (bus clock); None: unheard.
    pub drive: Option<(f64, Duration)>,
    /// The open-loop drive duty commanded, as a speed: duty × the drive motor's free speed at
    /// the wheel (what the duty would reach unloaded).
    pub setpoint_mps: f64,
}

impl fmt::Display for Event<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Phase { name, detail } if detail.is_empty() => write!(f, "{name}"),
            Self::Phase { name, detail } => write!(f, "{name}: {detail}"),
            Self::Listening {
                elapsed,
                total,
                frames,
                devices,
            } => write!(
                f,
                "listening {:.1}/{:.1} s: {frames} frames from {devices} devices",
                elapsed.as_secs_f64(),
                total.as_secs_f64()
            ),
            Self::EncoderSample {
                corner,
                index,
                of,
                raw_rotations,
                health,
            } => {
                write!(
                    f,
                    "{corner}: sample {index}/{of}: {raw_rotations:.4} rot ({:.2}°)",
                    raw_rotations * 360.0
                )?;
                if let Some(h) = health {
                    write!(f, ", magnet {h}")?;
                }
                Ok(())
            }
            Self::StepSample {
                corner,
                t,
                target_rad,
                absolute_rad,
                relative_rad,
            } => {
                write!(
                    f,
                    "{corner}: t={:.3} s target {:.1}° absolute {:.1}°",
                    t.as_secs_f64(),
                    target_rad.to_degrees(),
                    absolute_rad.to_degrees()
                )?;
                if let Some(r) = relative_rad {
                    write!(f, " relative {:.1}°", r.to_degrees())?;
                }
                Ok(())
            }
            Self::StepDone {
                corner,
                target_deg,
                passed,
                summary,
            } => write!(
                f,
                "{corner}: step to {target_deg:.0}°: {} — {summary}",
                if *passed { "ok" } else { "FAIL" }
            ),
            Self::Check {
                name,
                status,
                detail,
            } => write!(f, "{status:>4} {name}: {detail}"),
            Self::Arm { armed: true, .. } => write!(f, "ARMED"),
            Self::Arm {
                armed: false,
                reason,
            } => write!(f, "disarmed: {reason}"),
            Self::Warning { message } => write!(f, "warning: {message}"),
            Self::GyroSample {
                elapsed, reading, ..
            } => {
                write!(f, "t={:.1} s ", elapsed.as_secs_f64())?;
                match reading.heading_rad {
                    Some(h) => write!(f, "heading {:+.2}°", h.to_degrees())?,
                    None => write!(f, "heading —")?,
                }
                if let Some(r) = reading.rate_radps {
                    write!(f, ", {:+.1}°/s", r.to_degrees())?;
                }
                write!(f, " — {}", reading.summary())
            }
            Self::MotionCycle {
                t,
                modules,
                heading_rad,
            } => {
                write!(f, "t={:.2} s", t.as_secs_f64())?;
                for m in *modules {
                    write!(f, " {} {:.1}°", m.corner, m.angle_rad.to_degrees())?;
                }
                match heading_rad {
                    Some(h) => write!(f, ", heading {:+.2}°", h.to_degrees()),
                    None => write!(f, ", heading —"),
                }
            }
        }
    }
}

/// Receives a procedure's [`Event`]s. Closures `FnMut(&Event)` are observers.
pub trait Observer {
    fn event(&mut self, event: &Event<'_>);
}

impl<F: FnMut(&Event<'_>)> Observer for F {
    fn event(&mut self, event: &Event<'_>) {
        self(event);
    }
}

/// An observer that ignores everything (tests, `--json` without progress).
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;

impl Observer for Quiet {
    fn event(&mut self, _: &Event<'_>) {}
}
