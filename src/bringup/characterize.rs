//! `characterize`: feedforward and gains from the robot itself, by WPILib SysId's method, and
//! the wheel radius by AdvantageKit's (`../shared/reference/CHARACTERIZE.md` §1, §2; the math
//! is [`crate::swerve::sysid`]).
//!
//! * **steer** (on blocks is fine, §4): per module, SysId's four tests on the spin motor —
//!   quasistatic forward and reverse (a ramp, default 1 V/s), dynamic forward and reverse (a
//!   step, default 7 V) — with the drive motors at zero, each test bounded in time (SysId's
//!   10 s timeout), in travel (module turns) and in current (a stalled module ends its test).
//!   Every cycle logs the applied voltage (the controller's applied output × bus voltage, what
//!   SysId logs, not the command: a current limit shows in it) and the motor's position; the
//!   velocity is the position's central difference (the controller's own velocity is filtered:
//!   §1.5, 112 ms on a NEO). Then the fit, per module and the mean, and position gains from it
//!   ([`sysid::choose_position_gains`]).
//! * **drive** (on the floor): the modules held forward, the same tests on the drive motors
//!   (dynamic step default 4 V, CTRE's brownout-safe value, §2.3), the fit, and a velocity gain
//!   (SysId's velocity LQR) with kV as the velocity feedforward.
//! * **wheel radius** (on the floor): spin in place with AdvantageKit's ramp (0.05 rad/s² to
//!   0.25 rad/s), wait 1 s for the modules to turn tangent, then accumulate the heading
//!   source's |Δyaw| and each wheel's rotation: `r = Σ|Δyaw| · R / wheel rotation`.
//!
//! Procedures talk to the seams only: a spin motor and a drive motor (voltage, position,
//! applied output), an absolute encoder (seeding), a heading source. Nothing moves unarmed; the
//! shared safety layer's stop flag, heartbeat and disarm apply as in every motion procedure.

// Vendor and tool names (SysId, AdvantageKit, AdvantageScope) are quoted as prose.
#![allow(clippy::doc_markdown)]

use std::f64::consts::TAU;
use std::time::Duration;

use serde::Serialize;

use crate::profile::{Corner, Motor, Profile};
use crate::swerve::sysid::{self, Drive, Fit, Plant, Sample, TestData, TestKind};
use crate::swerve::{ChassisSpeeds, SpinMode, SwerveKinematics, SwerveModuleState, Translation2d};

use super::configure::{self, MotionConfig};
use super::motion::{self, Module};
use super::rig::{MotorRef, Rig, RigError};
use super::{Event, Observer};

/// How often a characterization cycle commands and samples.
pub const CYCLE: Duration = Duration::from_millis(5);
/// The motor-encoder status period asked for while characterizing, ms (REV's default 20 ms
/// gives too few points in a 7 V step of a light steering stage).
pub const SAMPLE_PERIOD_MS: u32 = 5;
/// Rest between tests (neutral output), so each starts from rest.
pub const REST: Duration = Duration::from_secs(1);

/// What is characterized.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    Steer,
    Drive,
    WheelRadius,
}

impl Kind {
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Steer => "steer",
            Self::Drive => "drive",
            Self::WheelRadius => "wheel-radius",
        }
    }
}

/// Options of the feedforward tests.
#[derive(Debug, Clone)]
pub struct Options {
    pub corners: Vec<String>,
    /// Quasistatic ramp, V/s (SysId: 1).
    pub ramp_v_per_s: f64,
    /// Dynamic step, V (SysId: 7; CTRE's drive translation: 4).
    pub step_v: f64,
    /// Longest quasistatic test (SysId's timeout: 10 s).
    pub quasistatic_time: Duration,
    /// Longest dynamic test.
    pub dynamic_time: Duration,
    /// Travel bound per test: module turns (steer) or metres (drive).
    pub max_travel: f64,
    /// The user armed on purpose.
    pub arm: bool,
    /// The robot is on the floor (`--on-floor`): required for drive and wheel radius.
    pub on_floor: bool,
    pub no_configure: bool,
}

impl Options {
    /// SysId's defaults for `kind`.
    #[must_use]
    pub fn defaults(kind: Kind) -> Self {
        Self {
            corners: Vec::new(),
            ramp_v_per_s: 1.0,
            step_v: if kind == Kind::Drive { 4.0 } else { 7.0 },
            quasistatic_time: Duration::from_secs(10),
            dynamic_time: Duration::from_millis(if kind == Kind::Drive { 2500 } else { 1500 }),
            max_travel: if kind == Kind::Drive { 4.0 } else { 40.0 },
            arm: false,
            on_floor: false,
            no_configure: false,
        }
    }
}

/// One module's fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModuleFit {
    pub corner: String,
    pub module: String,
    pub ks: f64,
    pub kv: f64,
    pub ka: f64,
    pub r2: f64,
    pub rmse: f64,
    /// Points the regression used.
    pub points: usize,
    /// SysId's sanity and excitation checks passed.
    pub valid: bool,
    pub warnings: Vec<String>,
    /// The logged tests (for `--wpilog` and `--report`).
    #[serde(skip)]
    pub tests: Vec<TestData>,
    #[serde(skip)]
    pub fit: Option<Fit>,
}

/// The mean of the modules' fits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mean {
    pub ks: f64,
    pub kv: f64,
    pub ka: f64,
}

/// Gains from the fit, in the profile's (and so the motor controller's) units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gains {
    /// Duty cycle per motor rotation of error (spin) or per motor rotation per second (drive).
    pub kp: f64,
    /// Duty per motor rotation per second of error rate (spin).
    pub kd: f64,
    /// Velocity feedforward, duty per motor rotation per second (drive; 0 for spin).
    pub kv: f64,
    /// What the units are.
    pub units: &'static str,
    pub method: String,
    /// The measurement delay assumed, ms.
    pub assumed_delay_ms: f64,
    /// Predicted worst settling time of the design steps, s (spin).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted_settling_s: Option<f64>,
    /// Predicted worst overshoot, % (spin).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted_overshoot_pct: Option<f64>,
}

/// Step-test figures before and after the new gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepFigures {
    pub kp: f64,
    pub kd: f64,
    /// Mean rise time of the timed steps, s.
    pub rise_s: Option<f64>,
    /// Worst overshoot, %.
    pub overshoot_pct: Option<f64>,
    /// Worst settling time, s; `None` when a step never settled.
    pub settling_s: Option<f64>,
    pub passed: bool,
}

/// The step test run with the old and the new gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Validation {
    pub before: StepFigures,
    pub after: StepFigures,
    /// The new gains settle at least as fast (or settle where the old never did) with at most
    /// 10 % overshoot.
    pub improved: bool,
}

/// The report (`--json`: schema 1).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub schema: u32,
    pub kind: Kind,
    pub configuration: Option<MotionConfig>,
    /// Units of kS, kV, kA.
    pub units: &'static str,
    pub modules: Vec<ModuleFit>,
    pub mean: Option<Mean>,
    pub gains: Option<Gains>,
    pub wheel_radius_m: Option<f64>,
    /// Per module, m (wheel radius).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub wheel_radius_per_module_m: Vec<(String, f64)>,
    /// The gyro's accumulated turn, rad (wheel radius).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gyro_turn_rad: Option<f64>,
    pub validation: Option<Validation>,
    pub warnings: Vec<String>,
    /// When each test began, seconds from the first (for `--wpilog`).
    #[serde(skip)]
    pub test_start_s: Vec<f64>,
}

impl Report {
    /// The tests as a WPILib DataLog with SysId's entry names (CHARACTERIZE.md §1.2:
    /// `SysIdRoutineLog` writes `<field>-<motor>-<mechanism>` doubles and the test state to
    /// `sysid-test-state-<mechanism>`, logged every sample and `none` when a test ends): here
    /// `voltage-front_left-steer` (V), `position-…` (motor rotations), `velocity-…`
    /// (rotations per second), with every signal sampled on one time base (SysId takes the
    /// voltage samples as its time base: AdvantageScope #335).
    #[must_use]
    pub fn to_wpilog(&self) -> super::wpilog::DataLog {
        use super::wpilog::{DataLog, micros};
        let mech = self.kind.name();
        let mut log = DataLog::new(&format!(
            "swerve {} characterize {mech}",
            env!("CARGO_PKG_VERSION")
        ));
        let state = format!("sysid-test-state-{mech}");
        for (k, start) in self.test_start_s.iter().enumerate() {
            let mut end = *start;
            for (mi, m) in self.modules.iter().enumerate() {
                let Some(test) = m.tests.get(k) else { continue };
                for smp in &test.samples {
                    let t = micros(start + smp.t);
                    if mi == 0 {
                        log.string(&state, "", t, test.kind.state_name());
                    }
                    log.double(
                        &format!("voltage-{}-{mech}", m.corner),
                        "volt",
                        t,
                        smp.voltage,
                    );
                    log.double(
                        &format!("position-{}-{mech}", m.corner),
                        "rotation",
                        t,
                        smp.position,
                    );
                    log.double(
                        &format!("velocity-{}-{mech}", m.corner),
                        "rotation per second",
                        t,
                        smp.velocity,
                    );
                    end = end.max(start + smp.t);
                }
            }
            log.string(&state, "", micros(end + 0.001), "none");
        }
        log
    }

    /// Every module fitted validly and gains (or a radius) came out.
    #[must_use]
    pub fn ok(&self) -> bool {
        match self.kind {
            Kind::WheelRadius => self.wheel_radius_m.is_some(),
            _ => {
                !self.modules.is_empty()
                    && self.modules.iter().all(|m| m.valid)
                    && self.gains.is_some()
                    && self.validation.is_none_or(|v| v.improved)
            }
        }
    }
}

/// The profile to characterize with: the motor-encoder status every [`SAMPLE_PERIOD_MS`] on
/// the motors under test (configured and verified like any other setting before motion).
#[must_use]
pub fn sampling_profile(p: &Profile, kind: Kind) -> Profile {
    let mut out = p.clone();
    match kind {
        Kind::Steer => out.spin.status_period_ms = out.spin.status_period_ms.min(SAMPLE_PERIOD_MS),
        _ => out.drive.status_period_ms = out.drive.status_period_ms.min(SAMPLE_PERIOD_MS),
    }
    out
}

/// Raw log of one motor in one test.
#[derive(Debug, Clone, Default)]
struct Log {
    volts: Vec<(f64, f64)>,
    pos: Vec<(f64, f64)>,
    last_volts_at: Option<Duration>,
    last_pos_at: Option<Duration>,
    stalled_for: f64,
    done: Option<String>,
}

impl Log {
    /// SysId's `ConvertToPrepared`, on the position samples' times (the faster stream here):
    /// the voltage interpolated linearly at each.
    fn samples(&self) -> Vec<Sample> {
        let mut out = Vec::new();
        if self.volts.is_empty() {
            return out;
        }
        for &(t, x) in &self.pos {
            let v = interpolate(&self.volts, t);
            out.push(Sample {
                t,
                voltage: v,
                position: x,
                velocity: 0.0,
            });
        }
        sysid::velocity_from_position(&mut out);
        out
    }
}

fn interpolate(series: &[(f64, f64)], t: f64) -> f64 {
    match series.iter().position(|s| s.0 >= t) {
        None => series.last().map_or(0.0, |s| s.1),
        Some(0) => series[0].1,
        Some(i) => {
            let (a, b) = (series[i - 1], series[i]);
            if b.0 > a.0 {
                a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
            } else {
                b.1
            }
        }
    }
}

fn motor_inverted(c: &Corner, kind: Kind) -> bool {
    if kind == Kind::Steer {
        c.calibration.spin_inverted
    } else {
        c.calibration.drive_inverted
    }
}

fn motor_id(c: &Corner, kind: Kind) -> MotorRef {
    if kind == Kind::Steer {
        MotorRef::spin(c.spin_id)
    } else {
        MotorRef::drive(c.drive_id)
    }
}

fn motor_position(rig: &Rig<'_>, c: &Corner, kind: Kind) -> Option<(f64, Duration)> {
    if kind == Kind::Steer {
        rig.spin_position(c)
    } else {
        rig.drive_position(c)
    }
}

/// Nominal voltage and stall current of a motor model, for its winding resistance (the
/// profile's datasheet figures at 12 V: [`Motor::stall`]).
fn stall(m: Motor) -> (f64, f64) {
    (12.0, m.stall().1)
}

/// One test on every module at once.
#[allow(clippy::too_many_lines)] // command, sample, bound, rest: one loop
fn run_test(
    rig: &mut Rig<'_>,
    modules: &mut [Module<'_>],
    kind: Kind,
    test: TestKind,
    opts: &Options,
    obs: &mut dyn Observer,
) -> Result<Vec<Log>, RigError> {
    obs.event(&Event::Phase {
        name: "characterize",
        detail: format!(
            "{} {}: {}",
            kind.name(),
            test.state_name(),
            if test.is_dynamic() {
                format!("{:+.1} V step", test.sign() * opts.step_v)
            } else {
                format!("{:+.1} V/s ramp", test.sign() * opts.ramp_v_per_s)
            }
        ),
    });
    let duration = if test.is_dynamic() {
        opts.dynamic_time
    } else {
        opts.quasistatic_time
    };
    let profile = rig.profile;
    let (limit_a, per_unit) = if kind == Kind::Steer {
        (
            f64::from(profile.spin.current_limit_a),
            1.0 / profile.drivetrain.steer_ratio.abs(),
        )
    } else {
        (
            f64::from(profile.drive.current_limit_a),
            profile.drivetrain.metres_per_drive_rotation(),
        )
    };
    let mut logs = vec![Log::default(); modules.len()];
    let start: Vec<Option<f64>> = modules
        .iter()
        .map(|m| motor_position(rig, m.corner, kind).map(|p| p.0))
        .collect();
    let t0 = rig.now();
    loop {
        let elapsed = rig.now().saturating_sub(t0);
        if elapsed >= duration || logs.iter().all(|l| l.done.is_some()) {
            break;
        }
        let volts = test.voltage(elapsed.as_secs_f64(), opts.ramp_v_per_s, opts.step_v);
        rig.heartbeat()?;
        for (m, log) in modules.iter().zip(&logs) {
            let v = if log.done.is_some() { 0.0 } else { volts };
            if kind == Kind::Steer {
                rig.command_spin_voltage(m.corner, v)?;
                rig.command_drive_duty(m.corner, 0.0)?;
            } else {
                rig.command_spin(m.corner, m.target_motor)?;
                rig.command_drive_voltage(m.corner, v)?;
            }
        }
        // Sample every millisecond of the cycle so no status frame is missed.
        let end = rig.now() + CYCLE;
        while rig.now() < end {
            rig.pump(Duration::from_millis(1))?;
            for ((m, log), s0) in modules.iter().zip(logs.iter_mut()).zip(&start) {
                let c = m.corner;
                let id = motor_id(c, kind);
                let t_of = |d: Duration| d.saturating_sub(t0).as_secs_f64();
                if let Some((v, amps, at)) = rig.motor_output(id, motor_inverted(c, kind))
                    && at > t0
                    && log.last_volts_at != Some(at)
                {
                    let since = log
                        .last_volts_at
                        .map_or(0.0, |p| at.saturating_sub(p).as_secs_f64());
                    log.last_volts_at = Some(at);
                    log.volts.push((t_of(at), v));
                    // A stalled mechanism: at the current limit and not moving, for 0.5 s.
                    let moving = log.pos.len().checked_sub(5).is_some_and(|i| {
                        (log.pos[log.pos.len() - 1].1 - log.pos[i].1).abs() > 0.02
                    });
                    if amps >= 0.9 * limit_a && !moving {
                        log.stalled_for += since;
                    } else {
                        log.stalled_for = 0.0;
                    }
                    if log.stalled_for >= 0.5 && log.done.is_none() {
                        log.done = Some(format!(
                            "{}: stalled at {amps:.0} A without moving: ended the test (is the \
                             module jammed?)",
                            test.state_name()
                        ));
                    }
                }
                if let Some((p, at)) = motor_position(rig, c, kind)
                    && at > t0
                    && log.last_pos_at != Some(at)
                {
                    log.last_pos_at = Some(at);
                    log.pos.push((t_of(at), p));
                    if let Some(s) = s0
                        && (p - s).abs() * per_unit > opts.max_travel
                        && log.done.is_none()
                    {
                        log.done = Some(String::new());
                    }
                }
            }
        }
    }
    // Rest: neutral until the next test.
    let rest_end = rig.now() + REST;
    while rig.now() < rest_end {
        rig.heartbeat()?;
        for m in modules.iter() {
            if kind == Kind::Steer {
                rig.command_spin_voltage(m.corner, 0.0)?;
            } else {
                rig.command_spin(m.corner, m.target_motor)?;
                rig.command_drive_voltage(m.corner, 0.0)?;
            }
            if kind == Kind::Steer {
                rig.command_drive_duty(m.corner, 0.0)?;
            }
        }
        rig.pump(motion::CYCLE)?;
    }
    Ok(logs)
}

/// The four tests and the fit on every selected module (steer or drive).
///
/// # Errors
/// Unarmed, drive without `on_floor`, a bus or safety stop.
#[allow(clippy::too_many_lines)] // refuse, configure, seed, four tests, fit, gains
pub fn feedforward(
    rig: &mut Rig<'_>,
    kind: Kind,
    opts: &Options,
    obs: &mut dyn Observer,
) -> Result<Report, RigError> {
    if !opts.arm {
        return Err(RigError::Config(format!(
            "characterize {} moves the robot: {}, stand clear, and pass --arm",
            kind.name(),
            if kind == Kind::Steer {
                "put it on blocks"
            } else {
                "put it on the floor with room to drive"
            }
        )));
    }
    if kind == Kind::Drive && !opts.on_floor {
        return Err(RigError::Config(
            "characterize drive needs the robot on the floor (--on-floor): on blocks the drive's \
             kS and kA are not valid (WPILib: \"The robot drive can not be accurately \
             characterized while on blocks\"); at least 10 ft of clear floor ahead"
                .into(),
        ));
    }
    let configuration = configure::before_motion(rig, !opts.no_configure, obs)?;
    let mut modules = motion::seed(rig, &opts.corners, obs)?;
    if kind == Kind::Drive {
        for m in &mut modules {
            // Held forward, never reversed (SysId needs every wheel driving the same way:
            // YAGSL-Example #174).
            m.command(0.0, SpinMode::SmallestAngle);
        }
    }
    motion::arm(rig, &modules, false, obs)?;
    let mut all: Vec<Vec<TestData>> = vec![Vec::new(); modules.len()];
    let mut notes: Vec<Vec<String>> = vec![Vec::new(); modules.len()];
    let mut result = Ok(());
    let mut test_start_s = Vec::new();
    let session_t0 = rig.now();
    for test in TestKind::ALL {
        test_start_s.push(rig.now().saturating_sub(session_t0).as_secs_f64());
        match run_test(rig, &mut modules, kind, test, opts, obs) {
            Ok(logs) => {
                for (i, l) in logs.iter().enumerate() {
                    if let Some(n) = &l.done
                        && !n.is_empty()
                    {
                        notes[i].push(n.clone());
                    }
                    all[i].push(TestData {
                        kind: test,
                        samples: l.samples(),
                    });
                }
            }
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    motion::disarm(rig, obs);
    result?;
    let mut fits = Vec::new();
    for ((m, tests), extra) in modules.iter().zip(all).zip(notes) {
        let (ks, kv, ka, r2, rmse, points, valid, mut warnings, fit) = match sysid::fit(&tests) {
            Ok(f) => (
                f.ks,
                f.kv,
                f.ka,
                f.r2,
                f.rmse,
                f.n,
                f.valid,
                f.warnings.clone(),
                Some(f),
            ),
            Err(e) => (
                f64::NAN,
                f64::NAN,
                f64::NAN,
                f64::NAN,
                f64::NAN,
                0,
                false,
                vec![e.to_string()],
                None,
            ),
        };
        warnings.extend(extra);
        fits.push(ModuleFit {
            corner: m.corner.name.clone(),
            module: m.corner.module.clone(),
            ks,
            kv,
            ka,
            r2,
            rmse,
            points,
            valid,
            warnings,
            tests,
            fit,
        });
    }
    let good: Vec<&ModuleFit> = fits.iter().filter(|f| f.valid).collect();
    let mean = (!good.is_empty()).then(|| {
        let n = good.len() as f64;
        Mean {
            ks: good.iter().map(|f| f.ks).sum::<f64>() / n,
            kv: good.iter().map(|f| f.kv).sum::<f64>() / n,
            ka: good.iter().map(|f| f.ka).sum::<f64>() / n,
        }
    });
    let mut warnings = Vec::new();
    if kind == Kind::Drive {
        warnings.push(
            "drive kS and kA are only valid measured on the floor (on blocks the wheels carry \
             no robot: kA → 0, kS too low)"
                .to_string(),
        );
    } else {
        warnings.push(
            "steer kS measured on blocks misses the tire's scrub on carpet (CHARACTERIZE.md §4): \
             check the gains on the floor"
                .to_string(),
        );
    }
    let gains = mean.and_then(|m| gains_for(rig.profile, kind, m));
    if mean.is_some() && gains.is_none() {
        warnings.push("no gains met the overshoot limits on the fitted model".into());
    }
    Ok(Report {
        schema: 1,
        kind,
        configuration: Some(configuration),
        units: "motor rotations: kS V, kV V/(rot/s), kA V/(rot/s²)",
        modules: fits,
        mean,
        gains,
        wheel_radius_m: None,
        wheel_radius_per_module_m: Vec::new(),
        gyro_turn_rad: None,
        validation: None,
        warnings,
        test_start_s,
    })
}

/// The design of the gains from the mean fit.
fn gains_for(profile: &Profile, kind: Kind, m: Mean) -> Option<Gains> {
    let plant = Plant {
        ks: m.ks,
        kv: m.kv,
        ka: m.ka,
    };
    let (settings, motor) = if kind == Kind::Steer {
        (&profile.spin, profile.drivetrain.spin_motor)
    } else {
        (&profile.drive, profile.drivetrain.drive_motor)
    };
    let (nominal, stall_a) = stall(motor);
    let full_v = if settings.voltage_compensation_v > 0.0 {
        settings.voltage_compensation_v
    } else {
        12.0
    };
    // A SPARK closes its loop at 1 kHz on its own encoder (REV, "SPARK MAX Closed Loop
    // Control"): one period from measurement to output.
    let drive = Drive {
        full_v,
        current_limit_a: f64::from(settings.current_limit_a),
        resistance_ohm: nominal / stall_a,
        period_s: 0.001,
        delay_s: 0.001,
    };
    if kind == Kind::Steer {
        let ratio = profile.drivetrain.steer_ratio.abs();
        let band = super::step::Thresholds::default().settle_band_deg / 360.0 * ratio;
        // Design steps: the largest the seed's Step 3 commands (90°), and smaller ones.
        let steps: Vec<f64> = [90.0, 30.0, 10.0]
            .iter()
            .map(|d| d / 360.0 * ratio)
            .collect();
        // kP from half the seed's to the community's top (≈ 2 duty per module radian,
        // CHARACTERIZE.md §3.1) in duty per motor rotation; kD up to a tenth of kP's top.
        let kp_top = 2.0 * TAU / ratio;
        let g =
            sysid::choose_position_gains(plant, drive, &steps, band, (0.1, kp_top), kp_top * 0.02)?;
        Some(Gains {
            kp: g.kp,
            kd: g.kd,
            kv: 0.0,
            units: "duty cycle per motor rotation (kp), per motor rotation per second (kd)",
            method: g.method,
            assumed_delay_ms: drive.delay_s * 1000.0,
            predicted_settling_s: Some(g.predicted_settling_s),
            predicted_overshoot_pct: Some(g.predicted_overshoot_pct),
        })
    } else {
        // SysId's velocity LQR: max velocity error ¼ of the estimated top speed
        // (`ConfigParamsOnFileSelect`: qv = 0.25·(12 − Ks)/Kv), max effort 7 V.
        let qv = 0.25 * (12.0 - m.ks) / m.kv;
        let kp_v = sysid::velocity_lqr_kp(plant, drive.period_s, qv, 7.0);
        Some(Gains {
            kp: kp_v / full_v,
            kd: 0.0,
            kv: m.kv / full_v,
            units: "duty cycle per motor rotation per second (kp, kv)",
            method: format!(
                "SysId's velocity LQR (qv = {qv:.1} rot/s, r = 7 V, 1 ms loop); kv = the fitted kV \
                 / {full_v} V"
            ),
            assumed_delay_ms: 0.0,
            predicted_settling_s: None,
            predicted_overshoot_pct: None,
        })
    }
}

/// The step test's figures, for before/after.
#[must_use]
pub fn step_figures(r: &super::step::StepReport, kp: f64, kd: f64) -> StepFigures {
    let steps: Vec<&super::step::StepResult> = r
        .corners
        .iter()
        .flat_map(|c| c.steps.iter())
        .filter(|s| s.rise_time_s.is_some())
        .collect();
    let rises: Vec<f64> = steps.iter().filter_map(|s| s.rise_time_s).collect();
    let settling = if steps.iter().any(|s| s.settling_time_s.is_none()) {
        None
    } else {
        steps
            .iter()
            .filter_map(|s| s.settling_time_s)
            .reduce(f64::max)
    };
    StepFigures {
        kp,
        kd,
        rise_s: (!rises.is_empty()).then(|| rises.iter().sum::<f64>() / rises.len() as f64),
        overshoot_pct: steps
            .iter()
            .filter_map(|s| s.overshoot_pct)
            .reduce(f64::max),
        settling_s: settling,
        passed: r.ok(),
    }
}

/// Before against after.
#[must_use]
pub fn validation(before: StepFigures, after: StepFigures) -> Validation {
    let settles = match (before.settling_s, after.settling_s) {
        (_, None) => false,
        (None, Some(_)) => true,
        (Some(b), Some(a)) => a <= b + 0.01,
    };
    Validation {
        before,
        after,
        improved: settles && after.overshoot_pct.unwrap_or(0.0) <= 10.0,
    }
}

/// Wheel-radius options (AdvantageKit's constants by default).
#[derive(Debug, Clone)]
pub struct WheelRadiusOptions {
    /// Top rotation rate, rad/s (AdvantageKit: 0.25).
    pub max_rate: f64,
    /// Ramp, rad/s² (AdvantageKit: 0.05).
    pub ramp: f64,
    /// Turns to measure before stopping.
    pub turns: f64,
    /// Give up after this long.
    pub timeout: Duration,
    pub arm: bool,
    pub on_floor: bool,
    pub no_configure: bool,
}

impl Default for WheelRadiusOptions {
    fn default() -> Self {
        Self {
            max_rate: 0.25,
            ramp: 0.05,
            turns: 1.25,
            timeout: Duration::from_secs(90),
            arm: false,
            on_floor: false,
            no_configure: false,
        }
    }
}

/// AdvantageKit's wheel-radius characterization (module documentation).
///
/// # Errors
/// Unarmed, not on the floor, no heading source, a bus or safety stop.
#[allow(clippy::too_many_lines)] // ramp, orient, measure, stop: one loop each
pub fn wheel_radius(
    rig: &mut Rig<'_>,
    opts: &WheelRadiusOptions,
    obs: &mut dyn Observer,
) -> Result<Report, RigError> {
    if !opts.arm {
        return Err(RigError::Config(
            "characterize wheel-radius spins the robot in place: put it on carpet, stand clear, \
             and pass --arm"
                .into(),
        ));
    }
    if !opts.on_floor {
        return Err(RigError::Config(
            "characterize wheel-radius needs the robot on the floor, on carpet (--on-floor): the \
             chassis must turn for the gyro to measure it (AdvantageKit: a hard floor gives \
             errors)"
                .into(),
        ));
    }
    if !rig.has_heading() {
        return Err(RigError::Config(
            "characterize wheel-radius needs a heading source (the profile's gyro)".into(),
        ));
    }
    let profile = rig.profile;
    let configuration = configure::before_motion(rig, !opts.no_configure, obs)?;
    let mut modules = motion::seed(rig, &[], obs)?;
    let positions: Vec<Translation2d> = modules
        .iter()
        .map(|m| Translation2d::new(m.corner.position.x_m, m.corner.position.y_m))
        .collect();
    let mut kin = SwerveKinematics::new(&positions).map_err(|e| RigError::Config(e.to_string()))?;
    let radii: Vec<f64> = positions.iter().map(|p| p.x.hypot(p.y)).collect();
    let per_rot = TAU / profile.drivetrain.drive_ratio.abs();
    let max_speed = profile.robot.max_speed_mps.max(0.1);
    motion::arm(rig, &modules, true, obs)?;
    obs.event(&Event::Phase {
        name: "characterize",
        detail: format!(
            "wheel radius: spinning in place, ramp {} rad/s² to {} rad/s",
            opts.ramp, opts.max_rate
        ),
    });
    let t0 = rig.now();
    let mut rate = 0.0f64;
    let mut start: Option<(Vec<f64>, f64)> = None;
    let mut last_yaw: Option<f64> = None;
    let mut gyro = 0.0f64;
    let mut result = Ok(());
    let mut states = vec![SwerveModuleState::default(); modules.len()];
    let dt = motion::CYCLE.as_secs_f64();
    loop {
        let elapsed = rig.now().saturating_sub(t0);
        if elapsed > opts.timeout {
            break;
        }
        rate = (rate + opts.ramp * dt).min(opts.max_rate);
        kin.to_module_states(ChassisSpeeds::new(0.0, 0.0, rate), &mut states);
        for (m, s) in modules.iter_mut().zip(&states) {
            let cmd = m.spin.command(
                s.speed_mps,
                s.angle.radians(),
                SpinMode::SmallestAngleReversible,
            );
            m.target_motor = cmd.spin_motor_rotations;
            m.drive_duty = (cmd.drive_speed_mps / max_speed).clamp(-1.0, 1.0);
        }
        if let Err(e) = motion::cycle(rig, &mut modules) {
            result = Err(e);
            break;
        }
        if elapsed >= Duration::from_secs(1) {
            let yaw = rig.heading();
            let wheels: Option<Vec<f64>> = modules.iter().map(|m| m.drive).collect();
            match (&start, yaw, wheels) {
                (None, Some(y), Some(w)) => {
                    start = Some((w, y));
                    last_yaw = Some(y);
                }
                (Some(_), Some(y), _) => {
                    if let Some(l) = last_yaw {
                        gyro += crate::swerve::wrap_radians(y - l).abs();
                    }
                    last_yaw = Some(y);
                    if gyro >= opts.turns * TAU {
                        break;
                    }
                }
                _ => {}
            }
        }
    }
    // Stop turning before disarming (neutral either way).
    for m in &mut modules {
        m.drive_duty = 0.0;
    }
    if result.is_ok() {
        result = motion::cycle(rig, &mut modules);
    }
    motion::disarm(rig, obs);
    result?;
    let mut warnings = Vec::new();
    let (radius, per_module, turn) = match &start {
        None => {
            warnings.push("no heading or wheel position to start from".to_string());
            (None, Vec::new(), None)
        }
        Some((w0, _)) => {
            let wheel: Vec<f64> = modules
                .iter()
                .zip(w0)
                .map(|(m, s)| (m.drive.unwrap_or(*s) - s).abs() * per_rot)
                .collect();
            // Each module by its own drive-base radius; the mean by AdvantageKit's (their mean).
            let base = radii.iter().sum::<f64>() / radii.len() as f64;
            match sysid::wheel_radius(gyro, base, &wheel) {
                Ok(r) => {
                    let per: Vec<(String, f64)> = modules
                        .iter()
                        .zip(&wheel)
                        .zip(&radii)
                        .map(|((m, w), rb)| (m.corner.name.clone(), gyro * rb / w))
                        .collect();
                    (Some(r.mean_m), per, Some(gyro))
                }
                Err(e) => {
                    warnings.push(e.to_string());
                    (None, Vec::new(), Some(gyro))
                }
            }
        }
    };
    Ok(Report {
        schema: 1,
        kind: Kind::WheelRadius,
        configuration: Some(configuration),
        units: "m",
        modules: Vec::new(),
        mean: None,
        gains: None,
        wheel_radius_m: radius,
        wheel_radius_per_module_m: per_module,
        gyro_turn_rad: turn,
        validation: None,
        warnings,
        test_start_s: Vec::new(),
    })
}
