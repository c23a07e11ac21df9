//! `check`: the headless bring-up a team's CI runs, as one list of pass / fail / skip results.
//!
//! 1. `probe` — every expected device present, no duplicates, no legacy firmware, no roboRIO.
//! 2. `offsets.CORNER` — each module calibrated and consistent (spread, magnet, the encoder's own
//!    offset vs the convention); when the plan says the wheels are aligned forward (a jig), the
//!    measured offset must match the profile within a tolerance.
//! 3. `wiring.CORNER` — what is really wired where ([`super::wiring`]): one spin motor at a
//!    time turns a little both ways while every absolute encoder is watched, one drive motor at
//!    a time pushes forward and back; [`super::diagnosis`] names the fault (swapped IDs,
//!    corners or encoders, an inverted spin motor or encoder — told apart by the gyro — a wrong
//!    steering ratio) and the fix as profile edits. The checks after it depend on it: where a
//!    corner's wiring is wrong their advice is left out (a crossed module is never reported as
//!    an inversion).
//! 4. `step.CORNER` — the step test (direction, ratio, response) per module.
//! 5. `drive_direction.CORNER` — wheels at 0, one drive at a small duty at a time: its encoder
//!    must count forward, and the gyro must turn the way a forward push at that corner turns the
//!    robot (a forward push on the left turns it clockwise) — a drive motor that is inverted
//!    physically still counts "forward" on its own encoder; the gyro tells.
//! 6. `module_order` — a distinct angle per corner, read back from the absolute encoders: each
//!    encoder must read its own corner's angle (swapped CAN IDs or cables read another's).
//! 7. `gyro_sign` — a commanded counter-clockwise spin must read counter-clockwise.
//!
//! The motion checks (3–7) need `--arm`; without it they are skipped, with a reason. Armed, a
//! `configure` check comes first: the motor controllers are configured and verified before
//! anything else (so the probe sees them as the tool drives them), or the motion checks are
//! skipped; `--no-configure` skips it, and says so.
//!
//! The gyro checks read the heading through the rig's one heading source, whatever the gyro.
//! Before them `check` waits (robot still, nothing moving) up to [`GYRO_READY_TIMEOUT`] for a
//! calibrating or silent gyro; a gyro the profile names that still cannot be read — stale,
//! unplugged, calibrating — fails `gyro_sign` with the reason, rather than skipping it.
//!
//! A failing check may carry a [`Fix`]: profile edits and one sentence (`swerve check --fix`
//! applies the edits). A check whose cause is another failed check carries none.

use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::input::{Limit, LineIndex, excerpt_n, excerpt_quoted, limits};
use crate::swerve::SpinMode;

use super::configure;
use super::diagnosis::{self, module_path};
pub use super::diagnosis::{Edit, EditValue, Fix};
use super::heading::{GyroReading, GyroState};
use super::motion::{self, Module};
use super::offsets::{self, OffsetsOptions};
use super::probe::{self, ProbeOptions};
use super::rig::{MotorRef, Rig, RigError, wrap_pi};
use super::step::{self, StepOptions};
use super::wiring::{self, WiringOptions};
use super::{Event, ModuleState, Observer};

/// How long `check` waits for the profile's gyro to answer and finish calibrating before the
/// gyro checks: the navX gives its startup calibration 20 s (`yaw_offset_startup_timeout_ms`,
/// navx-mxp.cpp).
pub const GYRO_READY_TIMEOUT: Duration = Duration::from_secs(20);

/// Waits (pumping the bus, nothing armed) until the gyro is usable or can no longer become so
/// by waiting; returns the last reading and how long it waited.
fn wait_for_gyro(
    rig: &mut Rig<'_>,
    obs: &mut dyn Observer,
) -> Result<(GyroReading, Duration), RigError> {
    let t0 = rig.now();
    let mut g = rig.gyro();
    let mut said = false;
    while matches!(g.state, GyroState::Calibrating | GyroState::NoData)
        && rig.now().saturating_sub(t0) < GYRO_READY_TIMEOUT
    {
        if !said {
            said = true;
            obs.event(&Event::Phase {
                name: "gyro",
                detail: format!(
                    "waiting up to {} s for it ({}); keep the robot still",
                    GYRO_READY_TIMEOUT.as_secs(),
                    g.summary()
                ),
            });
        }
        rig.pump(Duration::from_millis(50))?;
        g = rig.gyro();
    }
    Ok((g, rig.now().saturating_sub(t0)))
}

/// A check's outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CheckStatus {
    Pass,
    Fail,
    Skip,
}

impl CheckStatus {
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Pass => "pass",
            Self::Fail => "fail",
            Self::Skip => "skip",
        }
    }
}

/// One check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckResult {
    pub name: String,
    pub status: CheckStatus,
    pub detail: String,
    /// Bus time the check took, seconds.
    pub time_s: f64,
    /// How to fix it (failing checks whose cause is known; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fix: Option<Fix>,
}

/// The report (`--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    pub schema: u32,
    pub checks: Vec<CheckResult>,
    /// What the procedures measured, for the HTML report (not in `--json`: its schema is the
    /// rows).
    #[serde(skip)]
    pub measured: Measured,
}

/// The procedures' own reports, kept for `--report`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Measured {
    pub probe: Option<probe::ProbeReport>,
    pub wiring: Option<wiring::WiringMap>,
    pub step: Option<step::StepReport>,
    /// Each `drive_direction` push, sampled every cycle.
    pub drive: Vec<DriveTrace>,
}

/// Smallest forward count of a drive encoder, rotations, for `drive_direction` to pass.
pub const DRIVE_MIN_ROTATIONS: f64 = 0.05;
/// Smallest yaw, degrees, that `drive_direction` reads as a turn (less: on blocks).
pub const YAW_MIN_DEG: f64 = 0.5;

/// One sample of a push: seconds since it started, the drive encoder's rotations since then,
/// and the yaw since then (degrees; `None` without a usable heading).
pub type DriveSample = (f64, Option<f64>, Option<f64>);

/// One corner's `drive_direction` push as it happened, for the report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DriveTrace {
    pub corner: String,
    /// From the start of the push, through its coast at neutral.
    pub samples: Vec<DriveSample>,
    /// When the push ended (the drive went to neutral and the check read both sensors), s.
    pub push_s: f64,
    /// The sign of the yaw a forward push at this corner causes: −sign(y), WPILib's
    /// counter-clockwise-positive frame (torque z = x·Fy − y·Fx).
    pub expected_yaw_sign: f64,
}

impl CheckReport {
    #[must_use]
    pub fn ok(&self) -> bool {
        self.checks.iter().all(|c| c.status != CheckStatus::Fail)
    }

    /// `JUnit` XML: one `<testcase>` per check, `<failure>` / `<skipped>` with the detail.
    #[must_use]
    pub fn junit(&self, suite: &str) -> String {
        use std::fmt::Write as _;
        let esc = |s: &str| {
            s.replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;")
                .replace('"', "&quot;")
        };
        let count = |st: CheckStatus| self.checks.iter().filter(|c| c.status == st).count();
        let (failures, skipped) = (count(CheckStatus::Fail), count(CheckStatus::Skip));
        let total: f64 = self.checks.iter().map(|c| c.time_s).sum();
        let n = self.checks.len();
        let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        let _ = writeln!(
            x,
            "<testsuites name=\"swerve check\" tests=\"{n}\" failures=\"{failures}\" skipped=\"{skipped}\" time=\"{total:.3}\">"
        );
        let _ = writeln!(
            x,
            "  <testsuite name=\"{}\" tests=\"{n}\" failures=\"{failures}\" skipped=\"{skipped}\" time=\"{total:.3}\">",
            esc(suite)
        );
        for c in &self.checks {
            let _ = writeln!(
                x,
                "    <testcase classname=\"swerve.check\" name=\"{}\" time=\"{:.3}\">",
                esc(&c.name),
                c.time_s
            );
            let d = esc(&c.detail);
            let _ = match c.status {
                CheckStatus::Pass => writeln!(x, "      <system-out>{d}</system-out>"),
                CheckStatus::Fail => writeln!(x, "      <failure message=\"{d}\"/>"),
                CheckStatus::Skip => writeln!(x, "      <skipped message=\"{d}\"/>"),
            };
            x.push_str("    </testcase>\n");
        }
        x.push_str("  </testsuite>\n</testsuites>\n");
        x
    }
}

/// The plan: which checks to run and their settings (`--plan FILE`, TOML). Every key is
/// optional; [`PLAN_EXAMPLE`] is a complete one (what `swerve check --help` shows).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Plan {
    pub checks: Vec<String>,
    pub probe: ProbePlan,
    pub offsets: OffsetsPlan,
    pub step: StepPlan,
    pub drive: DrivePlan,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProbePlan {
    pub listen_s: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OffsetsPlan {
    pub samples: usize,
    pub aligned: bool,
    pub tolerance_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepPlan {
    pub sequence_deg: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrivePlan {
    pub duty: f64,
    pub time_s: f64,
}

/// A complete plan with every key at its default, but with the wheels declared aligned: shown by
/// `swerve check --help` (a test parses it from there).
pub const PLAN_EXAMPLE: &str = "\
checks = [\"probe\", \"offsets\", \"wiring\", \"step\", \"drive_direction\", \"module_order\", \"gyro_sign\"]

[probe]
listen_s = 2.5

[offsets]
samples = 20
aligned = true        # the wheels face forward now: compare with the profile (= --aligned)
tolerance_deg = 2.0

[step]
sequence_deg = [0, 90, -90, 179, -179, 0]

[drive]
duty = 0.1
time_s = 0.6
";

/// A plan's seconds as a [`Duration`]: [`Plan::parse`] has checked the range, so the conversion
/// cannot fail for a parsed plan; a plan built in code with a bad value waits no time at all
/// rather than panicking.
fn secs_or_zero(v: f64) -> Duration {
    crate::input::secs(v).unwrap_or(Duration::ZERO)
}

/// Every check, in order.
pub const ALL_CHECKS: [&str; 7] = [
    "probe",
    "offsets",
    "wiring",
    "step",
    "drive_direction",
    "module_order",
    "gyro_sign",
];

impl Default for Plan {
    fn default() -> Self {
        Self {
            checks: ALL_CHECKS.iter().map(ToString::to_string).collect(),
            probe: ProbePlan::default(),
            offsets: OffsetsPlan::default(),
            step: StepPlan::default(),
            drive: DrivePlan::default(),
        }
    }
}

impl Default for ProbePlan {
    fn default() -> Self {
        Self {
            listen_s: probe::DEFAULT_LISTEN.as_secs_f64(),
        }
    }
}

impl Default for OffsetsPlan {
    fn default() -> Self {
        Self {
            samples: 20,
            aligned: false,
            tolerance_deg: 2.0,
        }
    }
}

impl Default for StepPlan {
    fn default() -> Self {
        Self {
            sequence_deg: step::DEFAULT_SEQUENCE.to_vec(),
        }
    }
}

impl Default for DrivePlan {
    fn default() -> Self {
        Self {
            duty: 0.1,
            time_s: 0.6,
        }
    }
}

impl Plan {
    /// Reads and validates a plan file; errors name the file, line and column.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = crate::input::file::read_text(path, &crate::input::file::PLAN)
            .map_err(|e| e.to_string())?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses plan text (`name` is used in messages; what the user wrote is quoted as an
    /// excerpt).
    pub fn parse(text: &str, name: &str) -> Result<Self, String> {
        Self::parse_inner(text, name).map_err(|m| excerpt_quoted(&m))
    }

    fn parse_inner(text: &str, name: &str) -> Result<Self, String> {
        let lines = LineIndex::new(text);
        let plan: Self = toml::from_str(text).map_err(|e| {
            let at = e.span().map_or_else(
                || name.to_string(),
                |s| lines.source(name, s.start).to_string(),
            );
            format!("{at}: {}", excerpt_n(e.message().trim(), 200))
        })?;
        // Where a key was written, for range errors: `file:line:col` of its value.
        let doc = toml_edit::Document::parse(text).ok();
        let at = |table: &str, key: &str| -> String {
            doc.as_ref()
                .and_then(|d| d.get(table))
                .and_then(|t| t.get(key))
                .and_then(toml_edit::Item::span)
                .map_or_else(
                    || format!("{name}: [{table}] {key}"),
                    |s| format!("{}: [{table}] {key}", lines.source(name, s.start)),
                )
        };
        let ranged = |table: &str, key: &str, l: &Limit, v: f64| {
            l.check(v)
                .map(|_| ())
                .map_err(|m| format!("{}: {m}", at(table, key)))
        };
        for c in &plan.checks {
            if !ALL_CHECKS.contains(&c.as_str()) {
                return Err(format!(
                    "{name}: unknown check `{c}` (known: {})",
                    ALL_CHECKS.join(", ")
                ));
            }
        }
        // The same ranges as the command line's flags (input::limits): a plan cannot ask for
        // what `swerve probe --listen`, `offsets --samples` or `step --sequence` refuse.
        ranged(
            "probe",
            "listen_s",
            &limits::PROBE_LISTEN_S,
            plan.probe.listen_s,
        )?;
        ranged(
            "offsets",
            "samples",
            &limits::OFFSETS_SAMPLES,
            plan.offsets.samples as f64,
        )?;
        ranged(
            "offsets",
            "tolerance_deg",
            &limits::ALIGN_TOLERANCE_DEG,
            plan.offsets.tolerance_deg,
        )?;
        for &d in &plan.step.sequence_deg {
            ranged("step", "sequence_deg", &limits::STEP_ANGLE_DEG, d)?;
        }
        ranged("drive", "duty", &limits::PLAN_DRIVE_DUTY, plan.drive.duty)
            .map_err(|m| format!("{m} (this is a bench test)"))?;
        ranged(
            "drive",
            "time_s",
            &limits::PLAN_DRIVE_TIME_S,
            plan.drive.time_s,
        )?;
        Ok(plan)
    }

    fn wants(&self, check: &str) -> bool {
        self.checks.iter().any(|c| c == check)
    }
}

/// Options.
#[derive(Debug, Clone, Default)]
pub struct CheckOptions {
    pub plan: Plan,
    /// The user armed on purpose: the motion checks may run.
    pub arm: bool,
    /// Skip configuring the motor controllers before the motion checks (`--no-configure`).
    pub no_configure: bool,
}

struct Runner<'o> {
    checks: Vec<CheckResult>,
    obs: &'o mut dyn Observer,
    measured: Measured,
}

impl Runner<'_> {
    /// Which of `names` (checks this run already made) failed.
    fn failed_among(&self, names: &[String]) -> Vec<String> {
        self.checks
            .iter()
            .filter(|c| c.status == CheckStatus::Fail && names.contains(&c.name))
            .map(|c| c.name.clone())
            .collect()
    }

    /// Fails `name` with its findings (each what was seen, and the advice for it); when a check
    /// it depends on already failed, the advice is left out: the cause is most likely that
    /// failure, so the detail names it instead.
    fn fail_with(
        &mut self,
        name: &str,
        findings: &[(String, String)],
        depends_on: &[String],
        time: Duration,
        fix: Option<Fix>,
    ) {
        let failed = self.failed_among(depends_on);
        let fix = if failed.is_empty() { fix } else { None };
        let detail = if failed.is_empty() {
            findings
                .iter()
                .map(|(what, advice)| {
                    if advice.is_empty() {
                        what.clone()
                    } else {
                        format!("{what}: {advice}")
                    }
                })
                .collect::<Vec<_>>()
                .join("; ")
        } else {
            let what: Vec<&str> = findings.iter().map(|(w, _)| w.as_str()).collect();
            format!(
                "{}; depends on {}, which failed: fix that first (this result follows from it)",
                what.join("; "),
                failed.join(", ")
            )
        };
        self.push_fix(name, CheckStatus::Fail, detail, time, fix);
    }

    fn push(&mut self, name: &str, status: CheckStatus, detail: String, time: Duration) {
        self.push_fix(name, status, detail, time, None);
    }

    fn push_fix(
        &mut self,
        name: &str,
        status: CheckStatus,
        detail: String,
        time: Duration,
        fix: Option<Fix>,
    ) {
        self.obs.event(&Event::Check {
            name,
            status: status.name(),
            detail: &detail,
        });
        self.checks.push(CheckResult {
            name: name.to_string(),
            status,
            detail,
            time_s: time.as_secs_f64(),
            fix,
        });
    }
}

/// Runs the plan.
#[allow(clippy::too_many_lines)] // the checks in order, each a few lines
pub fn check(
    rig: &mut Rig<'_>,
    opts: &CheckOptions,
    obs: &mut dyn Observer,
) -> Result<CheckReport, RigError> {
    let plan = &opts.plan;
    let mut r = Runner {
        checks: Vec::new(),
        obs,
        measured: Measured::default(),
    };
    let mut roborio = false;
    let motion_checks = [
        "wiring",
        "step",
        "drive_direction",
        "module_order",
        "gyro_sign",
    ];
    // Offsets measured with every wheel facing forward, by corner (the wiring verdicts use them).
    let mut aligned_offsets: BTreeMap<String, offsets::CornerOffset> = BTreeMap::new();
    let wanted: Vec<&str> = motion_checks
        .iter()
        .copied()
        .filter(|c| plan.wants(c))
        .collect();
    // Armed for motion checks: configure the motor controllers first, so everything after
    // (probe's drift check included) sees the robot as the tool will drive it.
    let mut configured = None;
    if opts.arm && !wanted.is_empty() {
        let t0 = rig.now();
        match configure::before_motion(rig, !opts.no_configure, r.obs) {
            Ok(c) if c.applied => {
                r.push(
                    "configure",
                    CheckStatus::Pass,
                    c.detail,
                    rig.now().saturating_sub(t0),
                );
                configured = Some(true);
            }
            Ok(c) => r.push("configure", CheckStatus::Skip, c.detail, Duration::ZERO),
            Err(e @ (RigError::Safety(_) | RigError::Stopped(_) | RigError::Bus(_))) => {
                return Err(e);
            }
            Err(e) => {
                r.push(
                    "configure",
                    CheckStatus::Fail,
                    e.to_string(),
                    rig.now().saturating_sub(t0),
                );
                configured = Some(false);
            }
        }
    }
    if plan.wants("probe") {
        let t0 = rig.now();
        let p = probe::probe(
            rig,
            &ProbeOptions {
                listen: secs_or_zero(plan.probe.listen_s),
            },
            r.obs,
        )?;
        roborio = p.roborio;
        r.measured.probe = Some(p.clone());
        let present = p
            .devices
            .iter()
            .filter(|d| d.status == probe::Status::Present)
            .count();
        if p.ok() {
            r.push(
                "probe",
                CheckStatus::Pass,
                format!(
                    "{present} devices present, bus load {:.0}%",
                    p.bus_load * 100.0
                ),
                rig.now().saturating_sub(t0),
            );
        } else {
            r.push(
                "probe",
                CheckStatus::Fail,
                p.problems.join("; "),
                rig.now().saturating_sub(t0),
            );
        }
    }
    if plan.wants("offsets") {
        let t0 = rig.now();
        let rep = offsets::offsets(
            rig,
            &OffsetsOptions {
                samples: plan.offsets.samples,
                corners: Vec::new(),
            },
            r.obs,
        )?;
        let dt = rig.now().saturating_sub(t0);
        for e in &rep.errors {
            r.push("offsets", CheckStatus::Fail, e.clone(), dt);
        }
        for c in &rep.corners {
            let name = format!("offsets.{}", c.corner);
            let corner = rig.corner(&c.corner)?;
            let mut problems: Vec<String> = c
                .warnings
                .iter()
                .filter(|w| !w.contains("from the profile's offset"))
                .cloned()
                .collect();
            if !corner.calibration.is_calibrated() {
                problems.push(format!(
                    "module {} has never been calibrated: with the wheel facing forward run \
                     `swerve offsets --corner {} --write`",
                    c.module, c.corner
                ));
            }
            let mut detail = format!("reads {:.2}° (spread {:.2}°)", c.offset_deg, c.spread_deg);
            let mut compared = false;
            let mut fix = None;
            if plan.offsets.aligned {
                if let Some(d) = c.change_deg {
                    compared = true;
                    aligned_offsets.insert(c.corner.clone(), c.clone());
                    detail = format!("{detail}, {d:+.2}° from the profile");
                    if d.abs() > plan.offsets.tolerance_deg {
                        let half_turn = (d.abs() - 180.0).abs() <= plan.offsets.tolerance_deg * 5.0;
                        problems.push(if half_turn {
                            format!(
                                "offset_180 at {}: the measured offset is {d:+.2}° from the \
                                 profile's, half a turn: it was recorded with the wheel facing \
                                 backwards (bevel gear on the wrong side), so the wheel drives \
                                 backwards everywhere",
                                c.corner
                            )
                        } else {
                            format!(
                                "measured offset is {d:+.2}° from the profile's (tolerance ±{}°): \
                                 with the wheels facing forward run `swerve offsets --corner {} \
                                 --write`, or check for a slipped magnet",
                                plan.offsets.tolerance_deg, c.corner
                            )
                        });
                        fix = Some(Fix {
                            edits: vec![Edit {
                                path: module_path(&c.module, "offset_rotations"),
                                from: c.profile_offset_rotations.map(EditValue::Float),
                                to: EditValue::Float(crate::profile::edit::normalise_rotations(
                                    c.offset_rotations,
                                )),
                            }],
                            advice: format!(
                                "Record module {}'s offset as measured with the wheel facing \
                                 forward (what `swerve offsets --corner {} --write` does).",
                                c.module, c.corner
                            ),
                        });
                    }
                }
            } else {
                detail.push_str(
                    "; not compared with the profile: turn every wheel to face forward and pass \
                     --aligned (or set aligned = true under [offsets] in the plan)",
                );
            }
            if !problems.is_empty() {
                r.push_fix(&name, CheckStatus::Fail, problems.join("; "), dt, fix);
            } else if compared {
                r.push(&name, CheckStatus::Pass, detail, dt);
            } else {
                // A reading that was compared with nothing has not passed anything.
                r.push(&name, CheckStatus::Skip, detail, dt);
            }
        }
    }
    if wanted.is_empty() {
        return Ok(CheckReport {
            schema: 1,
            checks: r.checks,
            measured: r.measured,
        });
    }
    let skip_all = |r: &mut Runner<'_>, why: &str| {
        for c in &wanted {
            r.push(c, CheckStatus::Skip, why.to_string(), Duration::ZERO);
        }
    };
    if !opts.arm {
        skip_all(
            &mut r,
            "moves the wheels: not armed (pass --arm with the robot on blocks or clear)",
        );
        return Ok(CheckReport {
            schema: 1,
            checks: r.checks,
            measured: r.measured,
        });
    }
    if roborio || rig.guard.roborio_seen().is_some() {
        skip_all(&mut r, "a roboRIO heartbeat is on the bus: arming refused");
        return Ok(CheckReport {
            schema: 1,
            checks: r.checks,
            measured: r.measured,
        });
    }
    if configured == Some(false) {
        skip_all(
            &mut r,
            "the motor controllers did not take the configuration (see the configure check)",
        );
        return Ok(CheckReport {
            schema: 1,
            checks: r.checks,
            measured: r.measured,
        });
    }
    // The gyro (robot still) before anything that reads it: the wiring map asks it which of a
    // spin motor and an encoder is inverted.
    let gyro_wanted = wanted
        .iter()
        .any(|c| matches!(*c, "gyro_sign" | "drive_direction" | "wiring"));
    let gyro = if gyro_wanted && rig.profile.gyro.kind != crate::profile::GyroKind::None {
        Some(wait_for_gyro(rig, r.obs)?)
    } else {
        None
    };
    if plan.wants("wiring") {
        let t0 = rig.now();
        // Every corner's motors and encoder are watched (and the gyro when it can be read: the
        // wiring map asks it): one silent already refuses arming, one falling silent disarms.
        let heading = gyro.as_ref().is_some_and(|g| g.0.usable().is_some());
        let result = arm_all(rig, heading, r.obs).and_then(|()| {
            wiring_stage(rig, plan, &aligned_offsets, r.obs, &mut r.measured.wiring)
        });
        motion::disarm(rig, r.obs);
        let dt = rig.now().saturating_sub(t0);
        match result {
            Ok(verdicts) => {
                for v in verdicts {
                    let status = if v.ok {
                        CheckStatus::Pass
                    } else {
                        CheckStatus::Fail
                    };
                    // An offset read through a crossed encoder is another module's: its row
                    // loses its fix (recording it would make two wrongs).
                    if !v.ok
                        && let Some(o) = r.checks.iter_mut().find(|c| {
                            c.name == format!("offsets.{}", v.corner)
                                && c.status == CheckStatus::Fail
                        })
                        && o.fix.take().is_some()
                    {
                        let _ = write!(
                            o.detail,
                            "; wiring.{} failed: this encoder may be another module's, so \
                             fix the wiring first",
                            v.corner
                        );
                    }
                    r.push_fix(&format!("wiring.{}", v.corner), status, v.detail, dt, v.fix);
                }
            }
            Err(e @ (RigError::Safety(_) | RigError::Stopped(_) | RigError::Bus(_))) => {
                return Err(e);
            }
            Err(e @ RigError::Silent(_)) => {
                r.push("wiring", CheckStatus::Fail, format!("not run: {e}"), dt);
            }
            Err(e) => r.push("wiring", CheckStatus::Fail, e.to_string(), dt),
        }
    }
    // Corners whose spin loop must not be closed again in this run (the wiring map predicts a
    // runaway): they are not stepped, and the later motion checks leave them at neutral.
    let not_closed = runaway_corners(rig, r.measured.wiring.as_ref());
    let step_corners: Vec<String> = if not_closed.is_empty() {
        Vec::new()
    } else {
        rig.profile
            .corners
            .iter()
            .filter(|c| !not_closed.contains_key(&c.name))
            .map(|c| c.name.clone())
            .collect()
    };
    if plan.wants("step") {
        for (corner, why) in &not_closed {
            let deps = [format!("wiring.{corner}"), "wiring".to_string()];
            r.fail_with(
                &format!("step.{corner}"),
                &[(format!("not run: {why}"), String::new())],
                &deps,
                Duration::ZERO,
                None,
            );
        }
    }
    if plan.wants("step") && (not_closed.is_empty() || !step_corners.is_empty()) {
        let t0 = rig.now();
        match step::step(
            rig,
            &StepOptions {
                corners: step_corners,
                sequence: plan.step.sequence_deg.clone(),
                arm: true,
                no_configure: opts.no_configure,
                ..StepOptions::default()
            },
            r.obs,
        ) {
            Ok(rep) => {
                let dt = rig.now().saturating_sub(t0);
                r.measured.step = Some(rep.clone());
                for c in &rep.corners {
                    let name = format!("step.{}", c.corner);
                    if c.passed {
                        let worst = c
                            .steps
                            .iter()
                            .map(|s| s.final_error_deg.abs())
                            .fold(0.0, f64::max);
                        r.push(
                            &name,
                            CheckStatus::Pass,
                            format!(
                                "{} steps, worst final error {worst:.2}°, ratio {}",
                                c.steps.len(),
                                c.measured_ratio
                                    .map_or_else(|| "not measured".into(), |m| format!("{m:.2}"))
                            ),
                            dt,
                        );
                    } else {
                        // A module whose wiring is wrong fails its steps because of that: the
                        // step's own guesses (an inversion) would be advice against the fix.
                        let deps = [format!("wiring.{}", c.corner), "wiring".to_string()];
                        let mut findings: Vec<(String, String)> =
                            if r.failed_among(&deps).is_empty() {
                                c.problems
                                    .iter()
                                    .map(|p| (p.clone(), String::new()))
                                    .collect()
                            } else {
                                let failed = c.steps.iter().filter(|s| !s.passed).count();
                                vec![(
                                    format!("{failed} of {} steps failed", c.steps.len()),
                                    String::new(),
                                )]
                            };
                        // A runaway the step stopped is said whatever else failed: it is what
                        // the module did.
                        if let Some(run) = c.problems.iter().find(|p| p.starts_with("runaway at"))
                            && !findings.iter().any(|(w, _)| w == run)
                        {
                            findings.insert(0, (run.clone(), String::new()));
                        }
                        r.fail_with(&name, &findings, &deps, dt, None);
                    }
                }
            }
            // A stop, a safety refusal or a dead bus ends the run (exit 2): they say nothing
            // about the robot, so they are not a failed check.
            Err(e @ (RigError::Safety(_) | RigError::Stopped(_) | RigError::Bus(_))) => {
                return Err(e);
            }
            Err(e) => r.push("step", CheckStatus::Fail, e.to_string(), Duration::ZERO),
        }
    }
    let later: Vec<&str> = wanted
        .iter()
        .copied()
        .filter(|c| *c != "step" && *c != "wiring")
        .collect();
    if later.is_empty() {
        return Ok(CheckReport {
            schema: 1,
            checks: r.checks,
            measured: r.measured,
        });
    }
    let mut modules = match motion::seed(rig, &[], r.obs) {
        Ok(m) => m,
        Err(e @ (RigError::Safety(_) | RigError::Stopped(_) | RigError::Bus(_))) => {
            return Err(e);
        }
        Err(e) => {
            for c in &later {
                r.push(
                    c,
                    CheckStatus::Fail,
                    format!("cannot seed: {e}"),
                    Duration::ZERO,
                );
            }
            return Ok(CheckReport {
                schema: 1,
                checks: r.checks,
                measured: r.measured,
            });
        }
    };
    for m in &mut modules {
        if let Some(why) = not_closed.get(&m.corner.name) {
            m.stop(format!("not moved: {why}"));
        }
    }
    // The gyro is watched too when it can be read: gyro_sign and drive_direction measure by it.
    let heading = gyro.as_ref().is_some_and(|g| g.0.usable().is_some());
    let result = motion::arm(rig, &modules, heading, r.obs)
        .and_then(|()| motion_tests(rig, &mut modules, plan, &mut r, gyro.as_ref()));
    motion::disarm(rig, r.obs);
    match result {
        // A device that went silent says something about the robot: the checks it stopped
        // fail with its name (exit 1), like any other finding.
        Err(RigError::Silent(devices)) => {
            let why = format!("not run: {}", RigError::Silent(devices));
            for c in &later {
                let dot = format!("{c}.");
                if !r
                    .checks
                    .iter()
                    .any(|x| x.name == *c || x.name.starts_with(&dot))
                {
                    r.push(c, CheckStatus::Fail, why.clone(), Duration::ZERO);
                }
            }
        }
        r => r?,
    }
    Ok(CheckReport {
        schema: 1,
        checks: r.checks,
        measured: r.measured,
    })
}

/// The corners whose spin loop would run away if closed, from the wiring map, with why. A
/// position loop that closes on the absolute encoder is closed only on an encoder the wiring
/// map saw follow that motor the right way: when they disagree in sign (one of them inverted
/// against the profile) its feedback is positive, and when the encoder does not follow the
/// motor at all (it turns another module, or the encoder is frozen) nothing stops it. (A loop
/// on the motor's own encoder still reaches its setpoint, if the wrong way: that corner is
/// stepped, and its steps fail.)
fn runaway_corners(rig: &Rig<'_>, map: Option<&wiring::WiringMap>) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let Some(map) = map else {
        return out;
    };
    for c in &rig.profile.corners {
        let Some(link) = map.spin_of(&c.name) else {
            continue;
        };
        if !rig.position_loop_on_absolute_encoder(MotorRef::spin(c.spin_id)) {
            continue;
        }
        let own = link.turns.as_deref() == Some(c.name.as_str());
        if own && link.rad_per_rotation.is_some_and(|k| k < 0.0) {
            out.insert(
                c.name.clone(),
                format!(
                    "its spin motor turns the module the other way from its absolute encoder \
                     (wiring.{}), and its position loop closes on that encoder: closed, it would \
                     run the module away",
                    c.name
                ),
            );
        } else if !own && link.motor_rotations.is_some() {
            out.insert(
                c.name.clone(),
                format!(
                    "its spin motor turned but its own absolute encoder did not follow it \
                     (wiring.{}), and its position loop closes on that encoder: closed, it would \
                     drive the motor without end",
                    c.name
                ),
            );
        }
    }
    out
}

/// Arms with every profile corner's devices watched (`heading`: the gyro too), as
/// [`motion::arm`] does for the modules it seeds.
fn arm_all(rig: &mut Rig<'_>, heading: bool, obs: &mut dyn Observer) -> Result<(), RigError> {
    let profile = rig.profile;
    let corners: Vec<&crate::profile::Corner> = profile.corners.iter().collect();
    motion::arm_corners(rig, &corners, heading, obs)
}

/// The wiring map, the gyro's answer for every module whose spin motor and encoder disagree,
/// and the verdicts (armed by the caller).
fn wiring_stage(
    rig: &mut Rig<'_>,
    plan: &Plan,
    aligned: &BTreeMap<String, offsets::CornerOffset>,
    obs: &mut dyn Observer,
    keep: &mut Option<wiring::WiringMap>,
) -> Result<Vec<diagnosis::Verdict>, RigError> {
    let map = wiring::map(rig, &WiringOptions::default(), obs)?;
    *keep = Some(map.clone());
    let mut probes = BTreeMap::new();
    if rig.heading().is_some() {
        let profile = rig.profile;
        for c in &profile.corners {
            if let Some(link) = map.spin_of(&c.name)
                && link.turns.as_deref() == Some(c.name.as_str())
                && link.rad_per_rotation.is_some_and(|k| k < 0.0)
            {
                let p = wiring::which_is_inverted(rig, c, link, plan.drive.duty, obs)?;
                probes.insert(c.name.clone(), p);
            }
        }
    }
    Ok(diagnosis::judge_wiring(
        rig.profile,
        &map,
        &probes,
        aligned,
        plan.offsets.tolerance_deg,
    ))
}

/// Holds the current targets for `d`, cycling the loop; each cycle's module states and heading
/// go to `obs` ([`Event::MotionCycle`]: the `DataLog` of `check --wpilog`).
fn hold(
    rig: &mut Rig<'_>,
    modules: &mut [Module<'_>],
    d: Duration,
    obs: &mut dyn Observer,
) -> Result<(), RigError> {
    let t0 = rig.now();
    let m_per_rot = rig.profile.drivetrain.metres_per_drive_rotation();
    // An open-loop duty as a speed: the fraction of the drive motor's free speed at the wheel.
    let free_speed = rig.profile.drivetrain.drive_motor.free_speed_rpm() / 60.0 * m_per_rot;
    while rig.now().saturating_sub(t0) < d {
        motion::cycle(rig, modules)?;
        let states: Vec<ModuleState<'_>> = modules
            .iter()
            .map(|m| ModuleState {
                corner: &m.corner.name,
                angle_rad: wrap_pi(m.abs_unwrapped),
                setpoint_rad: wrap_pi(m.relative_angle(m.target_motor)),
                drive: rig
                    .drive_position(m.corner)
                    .map(|(r, at)| (r * m_per_rot, at)),
                setpoint_mps: m.drive_duty * free_speed,
            })
            .collect();
        let heading_rad = rig.heading();
        obs.event(&Event::MotionCycle {
            t: rig.now(),
            modules: &states,
            heading_rad,
        });
    }
    Ok(())
}

fn steer_all(modules: &mut [Module<'_>], angles: &[f64]) {
    for (m, a) in modules.iter_mut().zip(angles) {
        m.command(*a, SpinMode::SmallestAngle);
        m.drive_duty = 0.0;
    }
}

#[allow(clippy::too_many_lines)]
fn motion_tests(
    rig: &mut Rig<'_>,
    modules: &mut [Module<'_>],
    plan: &Plan,
    r: &mut Runner<'_>,
    gyro: Option<&(GyroReading, Duration)>,
) -> Result<(), RigError> {
    let settle = Duration::from_millis(600);
    if plan.wants("drive_direction") {
        let t0 = rig.now();
        steer_all(modules, &vec![0.0; modules.len()]);
        hold(rig, modules, settle, &mut *r.obs)?;
        for i in 0..modules.len() {
            let name = format!("drive_direction.{}", modules[i].corner.name);
            // A module held at neutral cannot steer forward first: its push would say nothing.
            if let Some(why) = &modules[i].stopped {
                r.push(
                    &name,
                    CheckStatus::Skip,
                    format!("not run (its wheel cannot be steered forward first): {why}"),
                    Duration::ZERO,
                );
                continue;
            }
            let y = modules[i].corner.position.y_m;
            let before_drive = modules[i].drive;
            let before_heading = rig.heading();
            let push_t0 = rig.now();
            let mut trace = DriveTrace {
                corner: modules[i].corner.name.clone(),
                samples: Vec::new(),
                push_s: 0.0,
                expected_yaw_sign: -y.signum(),
            };
            let sample = |rig: &mut Rig<'_>, m: &Module<'_>, trace: &mut DriveTrace| {
                trace.samples.push((
                    rig.now().saturating_sub(push_t0).as_secs_f64(),
                    m.drive.zip(before_drive).map(|(b, a)| b - a),
                    rig.heading()
                        .zip(before_heading)
                        .map(|(b, a)| (b - a).to_degrees()),
                ));
            };
            sample(rig, &modules[i], &mut trace);
            modules[i].drive_duty = plan.drive.duty;
            // One loop cycle at a time (each recorded, as `hold` does), sampled after each.
            let push = secs_or_zero(plan.drive.time_s);
            while rig.now().saturating_sub(push_t0) < push {
                hold(rig, modules, motion::CYCLE, &mut *r.obs)?;
                sample(rig, &modules[i], &mut trace);
            }
            modules[i].drive_duty = 0.0;
            let after_drive = modules[i].drive;
            let after_heading = rig.heading();
            trace.push_s = rig.now().saturating_sub(push_t0).as_secs_f64();
            let coast_t0 = rig.now();
            while rig.now().saturating_sub(coast_t0) < Duration::from_millis(300) {
                hold(rig, modules, motion::CYCLE, &mut *r.obs)?;
                sample(rig, &modules[i], &mut trace);
            }
            r.measured.drive.push(trace);
            let dt = rig.now().saturating_sub(t0);
            let counted = match (before_drive, after_drive) {
                (Some(a), Some(b)) => Some(b - a),
                _ => None,
            };
            let yaw = match (before_heading, after_heading) {
                (Some(a), Some(b)) => Some(b - a),
                _ => None,
            };
            let corner = modules[i].corner.name.clone();
            let mut problems: Vec<(String, String)> = Vec::new();
            let mut notes = Vec::new();
            let mut fix = None;
            match counted {
                None => problems.push((
                    "no drive-motor position (STATUS_2) heard".to_string(),
                    String::new(),
                )),
                Some(c) if c <= DRIVE_MIN_ROTATIONS => problems.push((
                    format!("the drive encoder counted {c:+.2} rotations for a forward command"),
                    "the motor is not turning forward (drive_inverted, wiring, or not enabled)"
                        .to_string(),
                )),
                Some(c) => notes.push(format!("encoder {c:+.2} rot")),
            }
            // A forward push at (x, y) turns the robot by −y (torque z = x·Fy − y·Fx).
            let expected = -y.signum();
            match yaw {
                Some(w) if w.to_degrees().abs() >= YAW_MIN_DEG && w * expected < 0.0 => {
                    problems.push((
                        format!(
                            "the robot turned {:+.1}° ({}), the opposite of a forward push at \
                             this corner",
                            w.to_degrees(),
                            if w > 0.0 {
                                "counter-clockwise"
                            } else {
                                "clockwise"
                            }
                        ),
                        format!(
                            "inverted_drive at {corner}: the wheel rolls backwards (flip \
                             drive_inverted), or offset_180: its offset was recorded with the \
                             wheel facing backwards (with every wheel facing forward, --aligned \
                             tells which)"
                        ),
                    ));
                    let cal = modules[i].corner.calibration;
                    fix = Some(Fix {
                        edits: vec![Edit {
                            path: module_path(&modules[i].corner.module, "drive_inverted"),
                            from: Some(EditValue::Bool(cal.drive_inverted)),
                            to: EditValue::Bool(!cal.drive_inverted),
                        }],
                        advice: format!(
                            "Flip module {}'s drive_inverted; if its bevel gear faces the other \
                             way from the other modules' with the wheels forward, record its \
                             offset again instead (offset_180).",
                            modules[i].corner.module
                        ),
                    });
                }
                Some(w) if w.to_degrees().abs() >= YAW_MIN_DEG => {
                    notes.push(format!("gyro {:+.1}° as expected", w.to_degrees()));
                }
                Some(_) => notes.push(
                    "the gyro saw no turn (robot on blocks?): watch the wheel roll forward".into(),
                ),
                None => notes.push(format!(
                    "no usable gyro heading ({}): watch the wheel roll forward",
                    rig.gyro().summary()
                )),
            }
            if problems.is_empty() {
                r.push(&name, CheckStatus::Pass, notes.join("; "), dt);
            } else {
                // A wheel that cannot steer to 0° (its step failed) is not pointing forward.
                let deps = [
                    format!("step.{corner}"),
                    "step".to_string(),
                    format!("offsets.{corner}"),
                    format!("wiring.{corner}"),
                    "wiring".to_string(),
                ];
                r.fail_with(&name, &problems, &deps, dt, fix);
            }
        }
    }
    // `step` alone is the row of a step test that could not run at all.
    let steps: Vec<String> = modules
        .iter()
        .flat_map(|m| {
            [
                format!("step.{}", m.corner.name),
                format!("wiring.{}", m.corner.name),
            ]
        })
        .chain(["step".to_string(), "wiring".to_string()])
        .collect();
    if plan.wants("module_order") {
        let t0 = rig.now();
        let n = modules.len();
        // Distinct angles 30° apart, within ±90° of forward so no wheel reverses.
        let angles: Vec<f64> = (0..n)
            .map(|i| (-60.0 + 120.0 * i as f64 / (n.max(2) - 1) as f64).to_radians())
            .collect();
        steer_all(modules, &angles);
        hold(rig, modules, settle, &mut *r.obs)?;
        let mut problems: Vec<(String, String)> = Vec::new();
        let mut readings = Vec::new();
        for (i, m) in modules.iter().enumerate() {
            let got = wrap_pi(m.abs_unwrapped);
            readings.push(format!("{} {:.0}°", m.corner.name, got.to_degrees()));
            if wrap_pi(got - angles[i]).abs().to_degrees() > 5.0 {
                let other = angles
                    .iter()
                    .position(|a| wrap_pi(got - a).abs().to_degrees() <= 5.0)
                    .filter(|&j| j != i)
                    .map(|j| modules[j].corner.name.clone());
                problems.push(match other {
                    Some(o) => (
                        format!(
                            "{}'s encoder reads the angle commanded to {o}",
                            m.corner.name
                        ),
                        "the two corners' motors (CAN IDs or cables) are swapped".to_string(),
                    ),
                    None => (
                        format!(
                            "{} commanded {:.0}°, its encoder reads {:.0}°",
                            m.corner.name,
                            angles[i].to_degrees(),
                            got.to_degrees()
                        ),
                        String::new(),
                    ),
                });
            }
        }
        let dt = rig.now().saturating_sub(t0);
        if problems.is_empty() {
            r.push("module_order", CheckStatus::Pass, readings.join(", "), dt);
        } else {
            r.fail_with("module_order", &problems, &steps, dt, None);
        }
    }
    if plan.wants("gyro_sign") && rig.profile.gyro.kind == crate::profile::GyroKind::None {
        r.push(
            "gyro_sign",
            CheckStatus::Skip,
            "the profile has no gyro (`[gyro] kind = \"none\"`)".into(),
            Duration::ZERO,
        );
    } else if plan.wants("gyro_sign")
        && let Some(g) = gyro.map(|g| &g.0).filter(|g| g.usable().is_none())
    {
        // Honest: the profile names a gyro, and it cannot be read.
        r.push(
            "gyro_sign",
            CheckStatus::Fail,
            format!("cannot check the gyro: {} ({})", g.summary(), g.hint()),
            Duration::ZERO,
        );
    } else if plan.wants("gyro_sign") {
        let t0 = rig.now();
        // Pure counter-clockwise rotation: each wheel perpendicular to its radius.
        let angles: Vec<f64> = modules
            .iter()
            .map(|m| {
                let p = m.corner.position;
                p.y_m.atan2(p.x_m) + FRAC_PI_2
            })
            .collect();
        steer_all(modules, &angles);
        hold(rig, modules, settle, &mut *r.obs)?;
        let before = rig.heading();
        for m in modules.iter_mut() {
            m.drive_duty = plan.drive.duty;
        }
        hold(rig, modules, secs_or_zero(plan.drive.time_s), &mut *r.obs)?;
        for m in modules.iter_mut() {
            m.drive_duty = 0.0;
        }
        let after = rig.heading();
        hold(rig, modules, Duration::from_millis(300), &mut *r.obs)?;
        let dt = rig.now().saturating_sub(t0);
        if let (Some(a), Some(b)) = (before, after) {
            let d = (b - a).to_degrees();
            if d.abs() < 0.5 {
                r.push(
                    "gyro_sign",
                    CheckStatus::Skip,
                    format!("the gyro saw {d:+.2}° during a commanded spin (robot on blocks?)"),
                    dt,
                );
            } else if d > 0.0 {
                r.push(
                    "gyro_sign",
                    CheckStatus::Pass,
                    format!("commanded counter-clockwise spin read {d:+.1}°"),
                    dt,
                );
            } else {
                // A spin that turned the wrong way because a module steers or drives wrongly
                // says nothing about the gyro.
                let mut deps = steps.clone();
                deps.extend(
                    modules
                        .iter()
                        .map(|m| format!("drive_direction.{}", m.corner.name)),
                );
                deps.push("module_order".to_string());
                let now = rig.profile.gyro.yaw_inverted;
                r.fail_with(
                    "gyro_sign",
                    &[(
                        format!("commanded counter-clockwise spin read {d:+.1}°"),
                        "the gyro is clockwise-positive; flip gyro.yaw_inverted in the profile"
                            .to_string(),
                    )],
                    &deps,
                    dt,
                    Some(Fix {
                        edits: vec![Edit {
                            path: "gyro.yaw_inverted".into(),
                            from: Some(EditValue::Bool(now)),
                            to: EditValue::Bool(!now),
                        }],
                        advice: "Flip gyro.yaw_inverted: the gyro counts clockwise.".into(),
                    }),
                );
            }
        } else {
            let g = rig.gyro();
            r.push(
                "gyro_sign",
                CheckStatus::Fail,
                format!(
                    "the gyro stopped giving a usable heading during the spin: {} ({})",
                    g.summary(),
                    g.hint()
                ),
                dt,
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_parses_and_rejects_with_location() {
        let p = Plan::parse("checks = [\"probe\"]\n[drive]\nduty = 0.05\n", "p.toml").unwrap();
        assert_eq!(p.checks, ["probe"]);
        assert!((p.drive.duty - 0.05).abs() < 1e-12);
        let e = Plan::parse("[drive]\nbogus = 1\n", "p.toml").unwrap_err();
        assert!(e.starts_with("p.toml:2:1"), "{e}");
        let e = Plan::parse("checks = [\"nope\"]\n", "p.toml").unwrap_err();
        assert!(e.contains("unknown check `nope`"), "{e}");
        let e = Plan::parse("[drive]\nduty = 0.9\n", "p.toml").unwrap_err();
        assert!(e.contains("bench test"), "{e}");
    }

    #[test]
    fn junit_escapes_and_counts() {
        let r = CheckReport {
            schema: 1,
            measured: Measured::default(),
            checks: vec![
                CheckResult {
                    name: "probe".into(),
                    status: CheckStatus::Pass,
                    detail: "ok".into(),
                    time_s: 2.5,
                    fix: None,
                },
                CheckResult {
                    name: "step.front_left".into(),
                    status: CheckStatus::Fail,
                    detail: "a < b & \"c\"".into(),
                    time_s: 1.0,
                    fix: None,
                },
                CheckResult {
                    name: "gyro_sign".into(),
                    status: CheckStatus::Skip,
                    detail: "not armed".into(),
                    time_s: 0.0,
                    fix: None,
                },
            ],
        };
        let x = r.junit("robot");
        assert!(x.contains("tests=\"3\" failures=\"1\" skipped=\"1\""));
        assert!(x.contains("<failure message=\"a &lt; b &amp; &quot;c&quot;\"/>"));
        assert!(x.contains("<skipped message=\"not armed\"/>"));
        assert!(!r.ok());
    }
}
