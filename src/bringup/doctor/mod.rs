//! `doctor`: is this laptop, and the bus it is plugged into, ready for bring-up? Each check is
//! pass / warn / fail / skip with what was found and, for a problem, the exact command that fixes
//! it (and what `--fix` may apply itself).
//!
//! The checks are one pure function, [`diagnose`], over recorded [`Inputs`]: the kernel's
//! description of every interface ([`crate::can::netlink`]) before and after a short passive
//! listen (probe's own [`super::probe::listen`], summarised as a [`ListenSummary`]), the counters
//! the previous run recorded ([`Counters`]), where CTRE's runtime was found ([`RuntimeLookup`]),
//! the gyro's serial port ([`port::PortStatus`]) and the profile ([`ProfileSummary`]). Gathering
//! them is the face's job; every input is serialisable, so a run can be recorded and replayed
//! on any machine (`tests/doctor.rs`).
//!
//! The transmit queue the tool needs ([`tx_queue_need`]) is derived from the profile: each
//! control period the loops send one setpoint per motor controller plus the SPARK heartbeat, at
//! up to [`MAX_RATE_HZ`] (`drive --rate`'s limit); the queue must hold what is sent while the bus
//! is briefly blocked, up to the 100 ms after which the SPARKs disable themselves without a
//! heartbeat anyway (frc-docs, REV) — a frame older than that is worthless.

mod checks;
pub mod port;

pub use checks::{INTERFACE_CHECKS, diagnose};

use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::drive::MAX_RATE_HZ;
use super::probe::Heard;
use crate::can::netlink::LinkDescription;
use crate::profile::{self, Encoder, GyroKind, MotorController, Profile};

/// The JSON report's schema version.
pub const SCHEMA: u32 = 1;
/// Default passive listen: a roboRIO heartbeat comes every 20 ms and a SPARK's `STATUS_0` every
/// 10 ms (REV-Specs defaults), so one second hears both many times over.
pub const DEFAULT_LISTEN: Duration = Duration::from_secs(1);
/// The `restart-ms` the fixes set: a bus-off controller restarts itself after 100 ms.
pub const RESTART_MS: u32 = 100;
/// The txqueuelen the fixes set unless the profile needs more: the usual advice for CAN
/// adapters, with room for other programs on the same interface (CTRE's runtime sends through
/// it too).
pub const RECOMMENDED_TXQUEUELEN: u32 = 1000;
/// How long a queued frame stays useful: the SPARKs disable themselves 100 ms after the last
/// heartbeat (frc-docs "If 100 ms has passed…", REV), so a longer backlog only delays fresh
/// setpoints.
pub const QUEUE_HORIZON: Duration = Duration::from_millis(100);
/// Bus load (worst-case bit stuffing, which overstates real frames) above which frames queue up.
pub const BUS_LOAD_WARN: f64 = 0.8;
/// ISO 11898-1: a controller goes error-warning at 96 errors in either counter.
pub(crate) const ERROR_WARNING_LEVEL: u16 = 96;

// ---------------------------------------------------------------------------------------------
// Inputs

/// Everything a run looked at, recorded.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// The interface asked about.
    pub iface: String,
    /// Every interface the kernel listed (before the listen).
    pub links: Vec<LinkDescription>,
    /// The interface again after the listen (its counters moved during it).
    pub after_listen: Option<LinkDescription>,
    /// The counters the previous run recorded for this interface.
    pub previous: Option<Counters>,
    /// Wall-clock time of this run, seconds since the Unix epoch.
    pub now_unix_s: u64,
    /// What the passive listen heard; `None` when it did not run.
    pub listen: Option<ListenSummary>,
    /// Why the listen failed, if it was tried.
    pub listen_error: Option<String>,
    pub profile: ProfileSummary,
    /// Where CTRE's runtime was found; `None` when the profile has no CTRE device.
    pub phoenix: Option<RuntimeLookup>,
    /// The navX's serial port; `None` when the profile names no navX, or no port for it.
    pub gyro_port: Option<port::PortStatus>,
}

impl Inputs {
    /// The interface asked about, as the kernel described it before the listen.
    #[must_use]
    pub fn link(&self) -> Option<&LinkDescription> {
        self.links.iter().find(|l| l.name == self.iface)
    }
}

/// The counters a run records, to compare the next run with ("since the last check").
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    /// The interface's index: a recreated interface (a replugged adapter) counts from zero again.
    pub index: u32,
    pub at_unix_s: u64,
    pub rx_over_errors: u64,
    pub rx_fifo_errors: u64,
    pub bus_error: u32,
    pub error_warning: u32,
    pub error_passive: u32,
    pub bus_off: u32,
    pub restarts: u32,
}

impl Counters {
    /// The counters of `link` now.
    #[must_use]
    pub fn of(link: &LinkDescription, at_unix_s: u64) -> Self {
        let s = link.stats.unwrap_or_default();
        let d = link.can.and_then(|c| c.device_stats).unwrap_or_default();
        Self {
            index: link.index,
            at_unix_s,
            rx_over_errors: s.rx_over_errors,
            rx_fifo_errors: s.rx_fifo_errors,
            bus_error: d.bus_error,
            error_warning: d.error_warning,
            error_passive: d.error_passive,
            bus_off: d.bus_off,
            restarts: d.restarts,
        }
    }

    fn overruns(&self) -> u64 {
        self.rx_over_errors + self.rx_fifo_errors
    }

    /// `self − earlier`, or `None` when `earlier` is not of the same interface's life (another
    /// index, or a counter went backwards).
    fn minus(&self, earlier: &Self) -> Option<Self> {
        if self.index != earlier.index {
            return None;
        }
        Some(Self {
            index: self.index,
            at_unix_s: self.at_unix_s,
            rx_over_errors: self.rx_over_errors.checked_sub(earlier.rx_over_errors)?,
            rx_fifo_errors: self.rx_fifo_errors.checked_sub(earlier.rx_fifo_errors)?,
            bus_error: self.bus_error.checked_sub(earlier.bus_error)?,
            error_warning: self.error_warning.checked_sub(earlier.error_warning)?,
            error_passive: self.error_passive.checked_sub(earlier.error_passive)?,
            bus_off: self.bus_off.checked_sub(earlier.bus_off)?,
            restarts: self.restarts.checked_sub(earlier.restarts)?,
        })
    }
}

/// What probe's passive listen heard, in brief.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ListenSummary {
    pub seconds: f64,
    pub frames: u64,
    /// Fraction of the bit rate, worst-case bit stuffing.
    pub bus_load: f64,
    pub bitrate_bps: u32,
    /// A roboRIO heartbeat was heard.
    pub roborio: bool,
    /// SPARK CAN IDs heard.
    pub sparks: Vec<u8>,
    /// Every other device heard (`CTRE CANcoder #20`, `Redux Canandmag #3`).
    pub others: Vec<String>,
}

impl ListenSummary {
    /// The summary of a listen at `bitrate_bps`.
    #[must_use]
    pub fn from_heard(h: &Heard, bitrate_bps: u32) -> Self {
        Self {
            seconds: h.listened.as_secs_f64(),
            frames: h.telemetry.frames,
            bus_load: h.bus_load,
            bitrate_bps,
            roborio: h.telemetry.roborio.is_some(),
            sparks: h.telemetry.sparks.keys().copied().collect(),
            others: h.telemetry.others.keys().map(ToString::to_string).collect(),
        }
    }
}

/// Where CTRE's Phoenix 6 runtime was found (`devices::ctre_phoenix::phoenix::Search`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RuntimeLookup {
    /// The library file found.
    pub library: Option<String>,
    /// How it was found (`SWERVE_PHOENIX_LIB`, the phoenix6 Python package, CTRE's system
    /// install).
    pub source: Option<String>,
    pub version: Option<String>,
    /// Why it was not found (the search's own message, with the fix).
    pub error: Option<String>,
}

/// Whether the profile could be used.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProfileStatus {
    Loaded,
    #[default]
    NotFound,
    Invalid,
}

/// The profile, as far as the checks need it.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProfileSummary {
    pub status: ProfileStatus,
    /// The profile's path, or where doctor looked for one.
    pub path: Option<String>,
    /// Errors of an invalid profile, or the warnings of a loaded one (`file:line:col: message`).
    pub problems: Vec<String>,
    pub robot: Option<String>,
    pub interface: Option<String>,
    pub bitrate_bps: Option<u32>,
    /// Motor controllers by family (`None`: no profile).
    pub spark_controllers: Option<u32>,
    pub talon_controllers: Option<u32>,
    /// Devices read through CTRE's runtime (`front_left.encoder: CANcoder 20`).
    pub ctre_devices: Vec<String>,
    /// The gyro is a navX.
    pub navx: bool,
    /// Corners whose module has no calibration (`front_left (module MK4-01)`).
    pub uncalibrated: Vec<String>,
}

impl ProfileSummary {
    /// A loaded profile and its warnings.
    #[must_use]
    pub fn loaded(path: Option<String>, p: &Profile, warnings: Vec<String>) -> Self {
        let count = |f: fn(MotorController) -> bool| {
            let per_corner = u32::from(f(p.drivetrain.drive_controller))
                + u32::from(f(p.drivetrain.spin_controller));
            per_corner * u32::try_from(p.corners.len()).unwrap_or(u32::MAX)
        };
        let mut ctre = Vec::new();
        for c in &p.corners {
            if let Encoder::Cancoder { id } = c.encoder {
                ctre.push(format!("{}.encoder: CANcoder {id}", c.name));
            }
            for (role, mc, id) in [
                ("drive", p.drivetrain.drive_controller, c.drive_id),
                ("spin", p.drivetrain.spin_controller, c.spin_id),
            ] {
                if mc == MotorController::TalonFx {
                    ctre.push(format!("{}.{role}: Talon FX {id}", c.name));
                }
            }
        }
        if let GyroKind::Pigeon2 { id } = p.gyro.kind {
            ctre.push(format!("gyro: Pigeon 2 {id}"));
        }
        Self {
            status: ProfileStatus::Loaded,
            path,
            problems: warnings,
            robot: Some(p.robot.name.clone()),
            interface: Some(p.bus.interface.clone()),
            bitrate_bps: Some(p.bus.bitrate_bps),
            spark_controllers: Some(count(MotorController::is_spark)),
            talon_controllers: Some(count(|m| m == MotorController::TalonFx)),
            ctre_devices: ctre,
            navx: p.gyro.kind == GyroKind::Navx,
            uncalibrated: p
                .corners
                .iter()
                .filter(|c| !c.calibration.is_calibrated())
                .map(|c| format!("{} (module {})", c.name, c.module))
                .collect(),
        }
    }

    /// The outcome of [`profile::load`] for `path` (warnings and errors as `file:line:col:
    /// message`).
    #[must_use]
    pub fn from_load(
        path: &std::path::Path,
        r: &Result<profile::Loaded, profile::LoadError>,
    ) -> Self {
        let shown = Some(path.display().to_string());
        match r {
            Ok(l) => Self::loaded(shown, &l.profile, problem_lines(&l.report)),
            Err(profile::LoadError::Io { source, .. })
                if source.kind() == std::io::ErrorKind::NotFound =>
            {
                Self {
                    path: shown,
                    ..Self::default()
                }
            }
            Err(profile::LoadError::Io { source, .. }) => Self {
                status: ProfileStatus::Invalid,
                path: shown,
                problems: vec![format!("{}: cannot read it: {source}", path.display())],
                ..Self::default()
            },
            Err(profile::LoadError::Read(e)) => Self {
                status: ProfileStatus::Invalid,
                path: shown,
                problems: vec![e.to_string()],
                ..Self::default()
            },
            Err(profile::LoadError::Invalid(report)) => Self {
                status: ProfileStatus::Invalid,
                path: shown,
                problems: problem_lines(report),
                ..Self::default()
            },
        }
    }
}

/// Every diagnostic of a profile report as `file:line:col: message`.
fn problem_lines(r: &profile::Report) -> Vec<String> {
    r.to_json()
        .into_iter()
        .map(|d| match (d.line, d.column) {
            (Some(l), Some(c)) => format!("{}:{l}:{c}: {}", d.file, d.message),
            _ => format!("{}: {}", d.file, d.message),
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// The transmit queue

/// The transmit queue the tool's traffic needs, and how that number comes about.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TxQueueNeed {
    /// Frames the control loops send each period.
    pub frames_per_period: u32,
    /// The fastest control rate (`drive --rate`'s limit), Hz.
    pub rate_hz: f64,
    /// How long a queued frame stays useful, seconds.
    pub horizon_s: f64,
    /// The smallest txqueuelen that holds them.
    pub needed: u32,
    /// What the fix sets.
    pub recommended: u32,
    /// The derivation, in words.
    pub derivation: String,
}

/// The transmit queue the profile's traffic needs (see the module docs). Without a profile it
/// assumes the usual robot: four modules, eight SPARKs.
#[must_use]
pub fn tx_queue_need(p: &ProfileSummary) -> TxQueueNeed {
    let assumed = p.spark_controllers.is_none();
    let sparks = p.spark_controllers.unwrap_or(8);
    let talons = p.talon_controllers.unwrap_or(0);
    let heartbeat = u32::from(sparks > 0);
    let frames = sparks + talons + heartbeat;
    let horizon = QUEUE_HORIZON.as_secs_f64();
    let needed = (f64::from(frames) * MAX_RATE_HZ * horizon).ceil() as u32;
    let recommended = needed
        .div_ceil(100)
        .saturating_mul(100)
        .max(RECOMMENDED_TXQUEUELEN);
    let mut parts = Vec::new();
    if sparks > 0 {
        parts.push(format!("{sparks} SPARK setpoints"));
    }
    if talons > 0 {
        parts.push(format!("{talons} Talon FX control frames"));
    }
    if heartbeat > 0 {
        parts.push("the SPARK heartbeat".to_string());
    }
    let derivation = format!(
        "{frames} frames a control period ({}{}) × {MAX_RATE_HZ:.0} Hz (drive --rate's limit) × \
         {:.0} ms (after which the SPARKs disable themselves without a heartbeat, so an older \
         frame is worthless) = {needed}; {recommended} leaves room for other programs on the \
         interface",
        parts.join(" + "),
        if assumed {
            ", assuming four modules of SPARKs: no profile"
        } else {
            ""
        },
        horizon * 1000.0
    );
    TxQueueNeed {
        frames_per_period: frames,
        rate_hz: MAX_RATE_HZ,
        horizon_s: horizon,
        needed,
        recommended,
        derivation,
    }
}

// ---------------------------------------------------------------------------------------------
// The report

/// One check's outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Pass,
    Skip,
    Warn,
    Fail,
}

impl Status {
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Pass => "pass",
            Self::Skip => "skip",
            Self::Warn => "warn",
            Self::Fail => "fail",
        }
    }

    /// A warning or a failure.
    #[must_use]
    pub const fn is_problem(self) -> bool {
        matches!(self, Self::Warn | Self::Fail)
    }
}

/// What `--fix` can do about a problem itself (all need `CAP_NET_ADMIN`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FixAction {
    /// Take the interface down, set the bit rate and `restart-ms`, bring it up.
    ConfigureCan { bitrate: u32, restart_ms: u32 },
    /// Bring the interface up.
    BringUp,
    /// Set the transmit queue length.
    SetTxqueuelen { len: u32 },
    /// Restart a bus-off controller (`restart-ms` 0).
    RestartCan,
    /// Create the (missing) vcan interface and bring it up.
    CreateVcan,
}

impl FixAction {
    /// The order fixes are applied in: an interface must exist before it is configured, and be
    /// configured before it is up.
    #[must_use]
    pub const fn order(self) -> u8 {
        match self {
            Self::CreateVcan => 0,
            Self::ConfigureCan { .. } => 1,
            Self::BringUp => 2,
            Self::RestartCan => 3,
            Self::SetTxqueuelen { .. } => 4,
        }
    }
}

/// How to fix a problem.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Fix {
    /// The exact commands, in order (each one line a user can paste).
    pub commands: Vec<String>,
    /// What `--fix` can apply itself; `None`: by hand only.
    pub action: Option<FixAction>,
}

impl Fix {
    fn by_hand(commands: Vec<String>) -> Self {
        Self {
            commands,
            action: None,
        }
    }

    fn auto(action: FixAction, commands: Vec<String>) -> Self {
        Self {
            commands,
            action: Some(action),
        }
    }
}

/// One check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    pub name: &'static str,
    pub status: Status,
    /// What was found, in one line.
    pub summary: String,
    /// Why it matters, or what to look at (problems only, mostly).
    pub detail: Option<String>,
    pub fix: Option<Fix>,
}

impl Check {
    fn new(name: &'static str, status: Status, summary: impl Into<String>) -> Self {
        Self {
            name,
            status,
            summary: summary.into(),
            detail: None,
            fix: None,
        }
    }

    fn detail(mut self, d: impl Into<String>) -> Self {
        self.detail = Some(d.into());
        self
    }

    fn fix(mut self, f: Fix) -> Self {
        self.fix = Some(f);
        self
    }
}

/// The whole report (`--json` prints it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub schema: u32,
    pub interface: String,
    /// What the kernel says about the interface (`null`: it does not exist).
    pub link: Option<LinkDescription>,
    pub txqueuelen: TxQueueNeed,
    pub listen: Option<ListenSummary>,
    pub checks: Vec<Check>,
}

impl Report {
    /// Every check passed or was skipped.
    #[must_use]
    pub fn ok(&self) -> bool {
        !self.checks.iter().any(|c| c.status.is_problem())
    }

    /// The check called `name`.
    #[must_use]
    pub fn check(&self, name: &str) -> Option<&Check> {
        self.checks.iter().find(|c| c.name == name)
    }

    /// The fixes `--fix` could apply, one of each kind (the first check's), in the order to apply
    /// them. Setting the bit rate also brings the interface up, so it stands in for a plain
    /// bring-up.
    #[must_use]
    pub fn actions(&self) -> Vec<(FixAction, Vec<String>)> {
        let mut out: Vec<(FixAction, Vec<String>)> = Vec::new();
        for c in self.checks.iter().filter(|c| c.status.is_problem()) {
            if let Some(Fix {
                action: Some(a),
                commands,
            }) = &c.fix
                && !out
                    .iter()
                    .any(|(b, _)| std::mem::discriminant(b) == std::mem::discriminant(a))
            {
                out.push((*a, commands.clone()));
            }
        }
        if out
            .iter()
            .any(|(a, _)| matches!(a, FixAction::ConfigureCan { .. }))
        {
            out.retain(|(a, _)| *a != FixAction::BringUp);
        }
        out.sort_by_key(|(a, _)| a.order());
        out
    }
}

// ---------------------------------------------------------------------------------------------
// The checks

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seed_robot_needs_225_frames_of_queue() {
        let p = crate::profile::check_text(
            include_str!("../../../profiles/a05annex-mk4-2022.toml"),
            "seed",
        )
        .0
        .unwrap();
        let s = ProfileSummary::loaded(Some("seed.toml".into()), &p, Vec::new());
        assert_eq!(s.spark_controllers, Some(8));
        assert_eq!(
            s.ctre_devices.len(),
            4,
            "four CANcoders: {:?}",
            s.ctre_devices
        );
        let n = tx_queue_need(&s);
        // 8 setpoints + 1 heartbeat, 250 Hz, 100 ms.
        assert_eq!(n.frames_per_period, 9);
        assert_eq!(n.needed, 225);
        assert_eq!(n.recommended, 1000);
        assert!(
            n.derivation
                .contains("8 SPARK setpoints + the SPARK heartbeat"),
            "{}",
            n.derivation
        );
        // No profile: the same robot, said to be assumed.
        let none = tx_queue_need(&ProfileSummary::default());
        assert_eq!(none.needed, 225);
        assert!(none.derivation.contains("no profile"));
    }

    #[test]
    fn counters_from_another_life_of_the_interface_do_not_subtract() {
        let a = Counters {
            index: 3,
            bus_off: 2,
            rx_over_errors: 5,
            ..Counters::default()
        };
        let b = Counters {
            index: 3,
            bus_off: 3,
            rx_over_errors: 9,
            ..Counters::default()
        };
        let d = b.minus(&a).unwrap();
        assert_eq!((d.bus_off, d.rx_over_errors), (1, 4));
        assert!(
            a.minus(&b).is_none(),
            "counters went backwards: a new interface"
        );
        let other = Counters { index: 4, ..b };
        assert!(other.minus(&a).is_none());
    }
}
