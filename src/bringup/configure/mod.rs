//! `configure`: the tool owns its motor controllers' configuration.
//!
//! What the tool wants of "a spin motor" and "a drive motor" is in the profile
//! ([`MotorSettings`]: gains, idle mode, current limits, ramp, voltage compensation, status
//! period), in the motor's own terms. On top of that the tool fixes what its own arithmetic
//! depends on:
//! * **units**: positions in motor rotations and velocities in motor rpm (REV: conversion
//!   factors 1), measured by the motor's own encoder (closed-loop sensor = the primary
//!   encoder), with no position wrapping (the core's Step-3 spin control does that);
//! * **inversion in software, never in the device**: the rig negates `spin_inverted` and
//!   `drive_inverted` motors' setpoints and readings ([`super::rig`]), so the device's own
//!   Inverted is set to false. Whatever the device held before, the inversion is applied
//!   exactly once.
//!
//! One procedure for every vendor: for each motor controller of the profile, read the current
//! value of every setting the tool wants, write the ones that differ (waiting for each write's
//! response and its result), read everything back and verify; with `persist`, ask each device
//! to keep it across power cycles. The procedure talks to the devices only through the
//! [`MotorControllers`] seam, which a vendor implements: [`spark`] translates the wants into REV
//! SPARK parameters written over the wire; [`talonfx`] applies `profile::talonfx`'s Phoenix 6
//! configuration through CTRE's runtime (where a Talon's spin loop closes on the CANcoder, the
//! device itself is inverted: the rig then does not negate it, `bringup::motor`).
//!
//! [`before_motion`] is what `step`, `align`, `check --arm` and `drive` (at arm) call before
//! their first setpoint: configure (not persisted), verify, and refuse to move if any controller
//! does not hold it — unless the team manages the configuration in its own robot code
//! (`--no-configure`), which the reports then say.

pub mod spark;
pub mod talonfx;

use std::fmt;
use std::time::Duration;

use serde::{Serialize, Serializer};

use crate::profile::{Corner, Motor, MotorController, MotorSettings, Profile};

use super::rig::{Rig, RigError};
use super::{Event, Observer};

/// A device setting's value, typed as the device stores it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SettingValue {
    Float(f64),
    Uint(u32),
    Int(i32),
    Bool(bool),
}

impl SettingValue {
    /// Whether a value read from the device is the wanted one (floats to the device's f32
    /// precision).
    #[must_use]
    pub fn agrees(self, other: Self) -> bool {
        match (self, other) {
            (Self::Float(a), Self::Float(b)) => {
                let (a, b) = (a as f32, b as f32);
                a.to_bits() == b.to_bits() || (a - b).abs() <= 1e-6 * a.abs().max(b.abs())
            }
            (a, b) => a == b,
        }
    }

    /// The value as a number (bools as 0/1), for comparisons.
    #[must_use]
    pub fn as_f64(self) -> f64 {
        match self {
            Self::Float(v) => v,
            Self::Uint(v) => f64::from(v),
            Self::Int(v) => f64::from(v),
            Self::Bool(v) => f64::from(u8::from(v)),
        }
    }
}

impl fmt::Display for SettingValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Float(v) => write!(f, "{}", *v as f32),
            Self::Uint(v) => write!(f, "{v}"),
            Self::Int(v) => write!(f, "{v}"),
            Self::Bool(v) => write!(f, "{v}"),
        }
    }
}

impl Serialize for SettingValue {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            // The device's f32, printed without binary noise (0.25, not 0.2500000001).
            Self::Float(v) => {
                let short: f64 = format!("{}", v as f32).parse().unwrap_or(v);
                s.serialize_f64(short)
            }
            Self::Uint(v) => s.serialize_u32(v),
            Self::Int(v) => s.serialize_i32(v),
            Self::Bool(v) => s.serialize_bool(v),
        }
    }
}

/// When `probe` reports a setting as drift: a value that changes what the tool's setpoints
/// mean (units, direction, sensor), or a zero gain that leaves a motor without a loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drift {
    /// Not checked by `probe` (the tool sets it before moving; a different value changes how
    /// well it moves, not what its setpoints mean).
    Ignore,
    /// Any difference is drift.
    IfDifferent,
    /// Drift when the device holds 0 and the tool wants something else (no gain at all).
    IfZero,
}

/// One setting the tool wants on one motor controller, in the vendor's terms.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The vendor's ID for it (REV parameter ID).
    pub id: u32,
    /// The vendor's name for it (REV's table: `P 0`, `Idle Mode`).
    pub name: &'static str,
    pub wanted: SettingValue,
    pub drift: Drift,
    /// For an enumerated setting, the vendor's value names (index = value).
    pub values: Option<&'static [&'static str]>,
}

impl Setting {
    /// `value` as a person reads it (`1 (brake)`, `0.25`).
    #[must_use]
    pub fn describe(&self, value: SettingValue) -> String {
        match (self.values, value) {
            (Some(names), SettingValue::Uint(i)) => match names.get(i as usize) {
                Some(n) => format!("{i} ({n})"),
                None => format!("{i}"),
            },
            _ => value.to_string(),
        }
    }

    /// Whether `value`, read from the device, is drift per [`Drift`].
    #[must_use]
    pub fn drifted(&self, value: SettingValue) -> bool {
        match self.drift {
            Drift::Ignore => false,
            Drift::IfDifferent => !value.agrees(self.wanted),
            Drift::IfZero => value.as_f64() == 0.0 && self.wanted.as_f64() != 0.0,
        }
    }
}

/// Which motor of a module a controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MotorRole {
    Spin,
    Drive,
}

impl MotorRole {
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Spin => "spin",
            Self::Drive => "drive",
        }
    }
}

/// What the tool wants of one motor controller, vendor-neutral: which motor it drives, where,
/// and the profile's settings for that kind of motor.
#[derive(Debug, Clone, Copy)]
pub struct Want<'p> {
    pub corner: &'p Corner,
    pub role: MotorRole,
    /// CAN ID of the controller.
    pub id: u8,
    pub controller: MotorController,
    pub motor: Motor,
    pub settings: &'p MotorSettings,
}

impl Want<'_> {
    /// `front_left.spin`.
    #[must_use]
    pub fn role_name(&self) -> String {
        format!("{}.{}", self.corner.name, self.role.name())
    }
}

/// Every motor controller of the profile with what the tool wants of it, in corner order
/// (drive, then spin).
#[must_use]
pub fn wants(profile: &Profile) -> Vec<Want<'_>> {
    let dt = &profile.drivetrain;
    let mut out = Vec::new();
    for c in &profile.corners {
        out.push(Want {
            corner: c,
            role: MotorRole::Drive,
            id: c.drive_id,
            controller: dt.drive_controller,
            motor: dt.drive_motor,
            settings: &profile.drive,
        });
        out.push(Want {
            corner: c,
            role: MotorRole::Spin,
            id: c.spin_id,
            controller: dt.spin_controller,
            motor: dt.spin_motor,
            settings: &profile.spin,
        });
    }
    out
}

/// The outcome of one read or write of one setting: the value the device now holds, or why
/// there is none (no response, a refusal and its result code, legacy firmware, …).
pub type Outcome = Result<SettingValue, String>;

/// Settings to read or write on one device.
#[derive(Debug, Clone)]
pub struct Job {
    pub device: u8,
    pub settings: Vec<Setting>,
}

/// The seam: a family of motor controllers (one vendor's protocol) the procedures configure.
/// Each call covers many devices at once so an implementation can talk to all of them
/// concurrently (a SPARK answers one request at a time, but eight SPARKs answer in parallel).
pub trait MotorControllers {
    /// What these are, for reports (`REV SPARK`).
    fn kind(&self) -> &'static str;
    /// The device settings that make a controller behave as `want` says, in the order they
    /// are written.
    fn settings(&self, want: &Want<'_>) -> Vec<Setting>;
    /// Reads every job's settings; one outcome per setting, in order.
    fn read(&mut self, rig: &mut Rig<'_>, jobs: &[Job]) -> Result<Vec<Vec<Outcome>>, RigError>;
    /// Writes every job's settings to their `wanted` values, waiting for each to be taken;
    /// one outcome per setting (the value the device reports holding after the write).
    fn write(&mut self, rig: &mut Rig<'_>, jobs: &[Job]) -> Result<Vec<Vec<Outcome>>, RigError>;
    /// Asks each device to keep its current settings across power cycles, waiting for each
    /// to confirm.
    fn persist(
        &mut self,
        rig: &mut Rig<'_>,
        devices: &[u8],
    ) -> Result<Vec<Result<(), String>>, RigError>;
}

/// The implementation for a kind of motor controller of `profile`, if this tool has one.
#[must_use]
pub fn controllers_for(c: MotorController, profile: &Profile) -> Option<Box<dyn MotorControllers>> {
    match c {
        MotorController::SparkMax | MotorController::SparkFlex => Some(Box::new(spark::Sparks)),
        MotorController::TalonFx => Some(Box::new(talonfx::Talons::new(profile))),
    }
}

/// Controller models that share one implementation (a SPARK MAX and a SPARK Flex) are one
/// family, so all of them are talked to at once.
fn merge_families(
    families: Vec<(MotorController, Vec<usize>)>,
) -> Vec<(MotorController, Vec<usize>)> {
    let kind = |c: MotorController| match c {
        MotorController::SparkMax | MotorController::SparkFlex => Some("REV SPARK"),
        MotorController::TalonFx => Some("CTRE Talon FX"),
    };
    let mut out: Vec<(MotorController, Vec<usize>)> = Vec::new();
    for (c, members) in families {
        match out
            .iter_mut()
            .find(|(o, _)| kind(*o).is_some() && kind(*o) == kind(c))
        {
            Some((_, m)) => {
                m.extend(members);
                m.sort_unstable();
            }
            None => out.push((c, members)),
        }
    }
    out
}

/// Options.
#[derive(Debug, Clone, Copy, Default)]
pub struct ConfigureOptions {
    /// Only read and report what differs; write nothing.
    pub dry_run: bool,
    /// After verifying, make each controller keep the configuration across power cycles.
    pub persist: bool,
}

/// What happened to one setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ParamStatus {
    /// It already held the wanted value.
    Unchanged,
    /// It differed; written and verified.
    Written,
    /// It differs (`--dry-run`: not written).
    Differs,
    /// It could not be read, written or verified.
    Failed,
}

/// One setting of one controller in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamReport {
    pub id: u32,
    /// The vendor's name (REV's parameter table).
    pub name: &'static str,
    pub before: Option<SettingValue>,
    pub wanted: SettingValue,
    /// Read back after writing (`null` in a dry run, or when it could not be read).
    pub after: Option<SettingValue>,
    pub status: ParamStatus,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub problem: Option<String>,
    #[serde(skip)]
    pub setting: Setting,
}

/// One controller in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerReport {
    /// `front_left.spin`.
    pub role: String,
    pub id: u8,
    /// `REV SPARK`, …
    pub kind: String,
    /// Holds the wanted configuration (verified), or in a dry run: already holds it.
    pub ok: bool,
    /// Persisted to the device's flash (only with `persist`).
    pub persisted: bool,
    pub params: Vec<ParamReport>,
    /// What went wrong, and why, one line each.
    pub problems: Vec<String>,
}

/// The report (`--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConfigureReport {
    pub schema: u32,
    pub dry_run: bool,
    /// Every controller of the profile (the field keeps the name `sparks` the issue gave it;
    /// `kind` says what each is).
    pub sparks: Vec<ControllerReport>,
    /// `persist` was asked and every controller confirmed it.
    pub persisted: bool,
    /// Settings written.
    pub written: usize,
    /// Bus time the whole configuration took, seconds.
    pub duration_s: f64,
}

impl ConfigureReport {
    /// Every controller holds the wanted configuration (and, with persist, kept it).
    #[must_use]
    pub fn ok(&self) -> bool {
        self.sparks.iter().all(|c| c.ok)
    }

    /// One line per distinct reason a controller does not hold the configuration, naming the
    /// controllers it applies to (eight SPARKs that do not answer are one line).
    #[must_use]
    pub fn failures(&self) -> Vec<String> {
        let mut lines: Vec<(String, Vec<String>)> = Vec::new();
        for c in self.sparks.iter().filter(|c| !c.ok) {
            let why = if c.problems.is_empty() {
                "does not hold the wanted configuration".to_string()
            } else {
                c.problems.join("; ")
            };
            let who = format!("{} ({} {})", c.role, c.kind, c.id);
            match lines.iter_mut().find(|l| l.0 == why) {
                Some(l) => l.1.push(who),
                None => lines.push((why, vec![who])),
            }
        }
        lines
            .into_iter()
            .map(|(why, who)| format!("{}: {why}", who.join(", ")))
            .collect()
    }
}

/// Configures every motor controller of the profile (see the [module documentation](self)).
///
/// # Panics
/// Never: every setting written or verified comes from the plan it is looked up in.
#[allow(clippy::too_many_lines)] // read, diff, write, verify, persist: one pass each
pub fn configure(
    rig: &mut Rig<'_>,
    opts: &ConfigureOptions,
    obs: &mut dyn Observer,
) -> Result<ConfigureReport, RigError> {
    let t0 = rig.now();
    let profile = rig.profile;
    let wants = wants(profile);
    let mut reports: Vec<ControllerReport> = Vec::new();
    // Group the controllers by family, keeping the profile's order in the report.
    let mut families: Vec<(MotorController, Vec<usize>)> = Vec::new();
    for (i, w) in wants.iter().enumerate() {
        match families.iter_mut().find(|f| f.0 == w.controller) {
            Some(f) => f.1.push(i),
            None => families.push((w.controller, vec![i])),
        }
        reports.push(ControllerReport {
            role: w.role_name(),
            id: w.id,
            kind: w.controller.name().to_string(),
            ok: false,
            persisted: false,
            params: Vec::new(),
            problems: Vec::new(),
        });
    }
    let mut written = 0;
    for (controller, members) in merge_families(families) {
        let Some(mut family) = controllers_for(controller, rig.profile) else {
            for &i in &members {
                reports[i].problems.push(format!(
                    "this tool cannot configure a {} yet: configure it in its vendor's tool, \
                     or pass --no-configure to the procedures",
                    controller.name()
                ));
            }
            continue;
        };
        let jobs: Vec<Job> = members
            .iter()
            .map(|&i| Job {
                device: wants[i].id,
                settings: family.settings(&wants[i]),
            })
            .collect();
        for (&i, job) in members.iter().zip(&jobs) {
            reports[i].kind = family.kind().to_string();
            reports[i].params = job
                .settings
                .iter()
                .map(|s| ParamReport {
                    id: s.id,
                    name: s.name,
                    before: None,
                    wanted: s.wanted,
                    after: None,
                    status: ParamStatus::Failed,
                    problem: None,
                    setting: s.clone(),
                })
                .collect();
        }
        obs.event(&Event::Phase {
            name: "configure",
            detail: format!(
                "reading {} settings from {} {}s",
                jobs.iter().map(|j| j.settings.len()).sum::<usize>(),
                jobs.len(),
                family.kind()
            ),
        });
        let before = family.read(rig, &jobs)?;
        let mut to_write = Vec::new();
        for ((&i, job), outcomes) in members.iter().zip(&jobs).zip(&before) {
            let mut differing = Vec::new();
            for (p, o) in reports[i].params.iter_mut().zip(outcomes) {
                match o {
                    Ok(v) => {
                        p.before = Some(*v);
                        if v.agrees(p.wanted) {
                            p.status = ParamStatus::Unchanged;
                            p.after = Some(*v);
                        } else {
                            p.status = ParamStatus::Differs;
                            differing.push(p.setting.clone());
                        }
                    }
                    Err(e) => {
                        p.status = ParamStatus::Failed;
                        p.problem = Some(format!("cannot read it: {e}"));
                    }
                }
            }
            if !differing.is_empty() {
                to_write.push((
                    i,
                    Job {
                        device: job.device,
                        settings: differing,
                    },
                ));
            }
        }
        if opts.dry_run {
            continue;
        }
        if !to_write.is_empty() {
            obs.event(&Event::Phase {
                name: "configure",
                detail: format!(
                    "writing {} settings to {} {}s",
                    to_write
                        .iter()
                        .map(|(_, j)| j.settings.len())
                        .sum::<usize>(),
                    to_write.len(),
                    family.kind()
                ),
            });
            let jobs: Vec<Job> = to_write.iter().map(|(_, j)| j.clone()).collect();
            let results = family.write(rig, &jobs)?;
            for ((i, job), outcomes) in to_write.iter().zip(&results) {
                for (s, o) in job.settings.iter().zip(outcomes) {
                    let p = reports[*i]
                        .params
                        .iter_mut()
                        .find(|p| p.id == s.id)
                        .expect("written settings come from the plan");
                    match o {
                        Ok(_) => written += 1,
                        Err(e) => {
                            p.status = ParamStatus::Failed;
                            p.problem = Some(format!("write failed: {e}"));
                        }
                    }
                }
            }
        }
        // Verify: read back what was written (and what could not be read the first time);
        // what already held the wanted value was just read.
        let recheck: Vec<(usize, Job)> = members
            .iter()
            .zip(&jobs)
            .filter_map(|(&i, job)| {
                let settings: Vec<Setting> = reports[i]
                    .params
                    .iter()
                    .filter(|p| {
                        p.status == ParamStatus::Differs
                            || (p.status == ParamStatus::Failed && p.before.is_none())
                            || p.problem
                                .as_deref()
                                .is_some_and(|w| w.starts_with("write failed"))
                    })
                    .map(|p| p.setting.clone())
                    .collect();
                (!settings.is_empty()).then_some((
                    i,
                    Job {
                        device: job.device,
                        settings,
                    },
                ))
            })
            .collect();
        let verify_jobs: Vec<Job> = recheck.iter().map(|(_, j)| j.clone()).collect();
        let after = family.read(rig, &verify_jobs)?;
        for ((i, job), outcomes) in recheck.iter().zip(&after) {
            for (s, o) in job.settings.iter().zip(outcomes) {
                let p = reports[*i]
                    .params
                    .iter_mut()
                    .find(|p| p.id == s.id)
                    .expect("verified settings come from the plan");
                match o {
                    Ok(v) => {
                        p.after = Some(*v);
                        if v.agrees(p.wanted) {
                            match p.status {
                                ParamStatus::Differs => p.status = ParamStatus::Written,
                                // The first read failed, this one shows the wanted value.
                                ParamStatus::Failed if p.before.is_none() => {
                                    p.status = ParamStatus::Unchanged;
                                    p.problem = None;
                                }
                                _ => {}
                            }
                        } else {
                            p.status = ParamStatus::Failed;
                            p.problem.get_or_insert_with(|| {
                                format!(
                                    "reads back {}, wanted {}",
                                    p.setting.describe(*v),
                                    p.setting.describe(p.wanted)
                                )
                            });
                        }
                    }
                    Err(e) => {
                        p.status = ParamStatus::Failed;
                        p.problem
                            .get_or_insert_with(|| format!("cannot read it back: {e}"));
                    }
                }
            }
        }
        if opts.persist {
            let ok: Vec<usize> = members
                .iter()
                .copied()
                .filter(|&i| {
                    reports[i]
                        .params
                        .iter()
                        .all(|p| p.status != ParamStatus::Failed)
                })
                .collect();
            if !ok.is_empty() {
                obs.event(&Event::Phase {
                    name: "configure",
                    detail: format!(
                        "persisting on {} {}s (kept across power cycles)",
                        ok.len(),
                        family.kind()
                    ),
                });
                let devices: Vec<u8> = ok.iter().map(|&i| wants[i].id).collect();
                let results = family.persist(rig, &devices)?;
                for (&i, r) in ok.iter().zip(results) {
                    match r {
                        Ok(()) => reports[i].persisted = true,
                        Err(e) => reports[i].problems.push(format!("persist failed: {e}")),
                    }
                }
            }
        }
    }
    for r in &mut reports {
        let failed: Vec<String> = r
            .params
            .iter()
            .filter(|p| p.status == ParamStatus::Failed)
            .map(|p| {
                format!(
                    "{}: {}",
                    p.name,
                    p.problem
                        .as_deref()
                        .unwrap_or("does not hold the wanted value")
                )
            })
            .collect();
        // A device that answers nothing fails every setting the same way: say it once, for
        // the device.
        let whys: Vec<&str> = r
            .params
            .iter()
            .filter(|p| p.status == ParamStatus::Failed)
            .filter_map(|p| p.problem.as_deref())
            .collect();
        if !whys.is_empty() && whys.len() == r.params.len() && whys.iter().all(|w| *w == whys[0]) {
            let why = whys[0].strip_prefix("cannot read it: ").map_or_else(
                || whys[0].to_string(),
                |rest| format!("cannot read its configuration: {rest}"),
            );
            r.problems.insert(0, why);
        } else {
            r.problems.splice(0..0, failed);
        }
        let differs = r.params.iter().any(|p| p.status == ParamStatus::Differs);
        r.ok = !r.params.is_empty()
            && r.problems.is_empty()
            && !differs
            && (!opts.persist || opts.dry_run || r.persisted);
    }
    for r in &reports {
        obs.event(&Event::Phase {
            name: "configure",
            detail: format!(
                "{} ({} {}): {}",
                r.role,
                r.kind,
                r.id,
                if r.ok {
                    let n = r
                        .params
                        .iter()
                        .filter(|p| p.status == ParamStatus::Written)
                        .count();
                    if opts.dry_run {
                        "holds the configuration".to_string()
                    } else {
                        format!("ok ({n} written)")
                    }
                } else if opts.dry_run && r.problems.is_empty() {
                    let n = r
                        .params
                        .iter()
                        .filter(|p| p.status == ParamStatus::Differs)
                        .count();
                    format!("{n} settings differ")
                } else {
                    format!("FAILED: {}", r.problems.join("; "))
                }
            ),
        });
    }
    let persisted = opts.persist && !opts.dry_run && reports.iter().all(|r| r.persisted);
    Ok(ConfigureReport {
        schema: 1,
        dry_run: opts.dry_run,
        sparks: reports,
        persisted,
        written,
        duration_s: rig.now().saturating_sub(t0).as_secs_f64(),
    })
}

/// What a moving procedure's report says about the configuration it ran on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotionConfig {
    /// The tool configured and verified every motor controller before moving.
    pub applied: bool,
    /// Settings it had to write (0: they already held the configuration).
    pub written: usize,
    /// Bus time configuring took, seconds.
    pub duration_s: f64,
    pub detail: String,
}

/// Before the first setpoint of a moving procedure: configure every motor controller (not
/// persisted), verify it, and refuse to go on if any does not take it. With `enabled` false
/// (`--no-configure`) nothing is written and the returned summary says so.
pub fn before_motion(
    rig: &mut Rig<'_>,
    enabled: bool,
    obs: &mut dyn Observer,
) -> Result<MotionConfig, RigError> {
    if !enabled {
        let detail = "not configured (--no-configure): the motor controllers run on whatever \
                      configuration they hold (the team's robot code manages it)"
            .to_string();
        obs.event(&Event::Warning {
            message: detail.clone(),
        });
        return Ok(MotionConfig {
            applied: false,
            written: 0,
            duration_s: 0.0,
            detail,
        });
    }
    let report = configure(rig, &ConfigureOptions::default(), obs)?;
    if !report.ok() {
        return Err(RigError::Config(format!(
            "refusing to move: not every motor controller took the configuration: {}. Run \
             `swerve configure` for the details (or --no-configure if the robot code manages \
             it)",
            report.failures().join("; ")
        )));
    }
    Ok(MotionConfig {
        applied: true,
        written: report.written,
        duration_s: report.duration_s,
        detail: format!(
            "{} motor controllers configured and verified ({} settings written) in {:.0} ms",
            report.sparks.len(),
            report.written,
            report.duration_s * 1000.0
        ),
    })
}

/// One setting the device holds that changes what the tool's setpoints mean (`probe`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DriftEntry {
    pub id: u32,
    pub name: &'static str,
    pub value: SettingValue,
    pub expected: SettingValue,
    #[serde(skip)]
    pub setting: Setting,
}

impl DriftEntry {
    /// `Closed Loop Control Sensor is 0 (none), the tool expects 1 (main_encoder)`.
    #[must_use]
    pub fn describe(&self) -> String {
        if self.setting.drift == Drift::IfZero {
            format!(
                "{} is {} (no gain: it will not move)",
                self.name, self.value
            )
        } else {
            format!(
                "{} is {} (the tool expects {})",
                self.name,
                self.setting.describe(self.value),
                self.setting.describe(self.expected)
            )
        }
    }
}

/// Reads the settings `probe` checks ([`Drift`]) from the controllers `wanted` (those present
/// and on firmware the tool speaks); per controller, the drift found, or why it could not be
/// read.
pub fn drift(
    rig: &mut Rig<'_>,
    wanted: &[Want<'_>],
) -> Result<Vec<Result<Vec<DriftEntry>, String>>, RigError> {
    let mut out: Vec<Result<Vec<DriftEntry>, String>> = vec![Ok(Vec::new()); wanted.len()];
    let mut families: Vec<(MotorController, Vec<usize>)> = Vec::new();
    for (i, w) in wanted.iter().enumerate() {
        match families.iter_mut().find(|f| f.0 == w.controller) {
            Some(f) => f.1.push(i),
            None => families.push((w.controller, vec![i])),
        }
    }
    for (controller, members) in merge_families(families) {
        let Some(mut family) = controllers_for(controller, rig.profile) else {
            for &i in &members {
                out[i] = Err(format!(
                    "its configuration cannot be read: this tool has no {} support yet",
                    controller.name()
                ));
            }
            continue;
        };
        let jobs: Vec<Job> = members
            .iter()
            .map(|&i| Job {
                device: wanted[i].id,
                settings: family
                    .settings(&wanted[i])
                    .into_iter()
                    .filter(|s| s.drift != Drift::Ignore)
                    .collect(),
            })
            .collect();
        let read = family.read(rig, &jobs)?;
        for ((&i, job), outcomes) in members.iter().zip(&jobs).zip(read) {
            let mut entries = Vec::new();
            for (s, o) in job.settings.iter().zip(outcomes) {
                match o {
                    Ok(v) if s.drifted(v) => entries.push(DriftEntry {
                        id: s.id,
                        name: s.name,
                        value: v,
                        expected: s.wanted,
                        setting: s.clone(),
                    }),
                    Ok(_) => {}
                    Err(e) => {
                        out[i] = Err(format!("cannot read its configuration ({}: {e})", s.name));
                        break;
                    }
                }
            }
            if out[i].is_ok() {
                out[i] = Ok(entries);
            }
        }
    }
    Ok(out)
}

/// How long one request may go unanswered before it is sent again. A SPARK answers within a few
/// milliseconds; the margin is for a loaded bus or host (a simulator in a TCG virtual machine
/// answers 100 ms late and more).
pub const REQUEST_TIMEOUT: Duration = Duration::from_millis(250);
/// Attempts per request before the device counts as not answering (so a silent device is given
/// up after about a second, and its remaining requests at once).
pub const ATTEMPTS: u32 = 4;
