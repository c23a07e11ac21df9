//! `step`: spin-motor step responses through the core's Step-3 spin control, drive motors at
//! zero. Each spin controller is seeded from a fresh absolute-encoder sample first; then every
//! selected module runs the sequence (default 0, 90, −90, 179, −179, 0 degrees — the last pair
//! crosses ±180° and checks the wrap) together. Measured against the absolute encoder: rise
//! time, overshoot, settling time and final error; per module: the direction (an inverted spin
//! motor or encoder turns the module the wrong way), the ratio (motor rotations per module
//! rotation against the profile) and the agreement of the relative (motor) and absolute angles.

use std::f64::consts::TAU;
use std::time::Duration;

use serde::Serialize;

use crate::swerve::SpinMode;

use super::configure::{self, MotionConfig};
use super::motion::{self, Module};
use super::rig::{Rig, RigError, wrap_pi};
use super::{Event, Observer};

/// The default sequence, degrees.
pub const DEFAULT_SEQUENCE: [f64; 6] = [0.0, 90.0, -90.0, 179.0, -179.0, 0.0];

/// Steps smaller than this are too small to time (rise, overshoot): only their final error counts.
pub const TIMED_STEP_DEG: f64 = 5.0;
/// Steps at least this large are used for the direction and ratio checks.
pub const CHECK_STEP_DEG: f64 = 20.0;

/// Pass/fail thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// Largest final error against the absolute encoder, degrees.
    pub final_error_deg: f64,
    /// Settling band, degrees: settled once the error stays inside it.
    pub settle_band_deg: f64,
    /// Longest settling time, seconds.
    pub settling_s: f64,
    /// Largest overshoot, percent of the step.
    pub overshoot_pct: f64,
    /// Largest relative error of the measured ratio against the profile's, percent.
    pub ratio_error_pct: f64,
    /// Largest disagreement between relative and absolute angle, degrees.
    pub agreement_deg: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            final_error_deg: 2.0,
            settle_band_deg: 2.0,
            settling_s: 0.5,
            overshoot_pct: 25.0,
            ratio_error_pct: 5.0,
            agreement_deg: 3.0,
        }
    }
}

/// Options.
#[derive(Debug, Clone)]
pub struct StepOptions {
    /// Corners (empty: all).
    pub corners: Vec<String>,
    /// Targets, degrees.
    pub sequence: Vec<f64>,
    /// How long each step is watched.
    pub step_time: Duration,
    pub thresholds: Thresholds,
    /// The user armed on purpose (`--arm`). Without it nothing moves and `step` refuses.
    pub arm: bool,
    /// Skip configuring the motor controllers first (`--no-configure`: the team's robot code
    /// manages their configuration).
    pub no_configure: bool,
}

impl Default for StepOptions {
    fn default() -> Self {
        Self {
            corners: Vec::new(),
            sequence: DEFAULT_SEQUENCE.to_vec(),
            step_time: Duration::from_secs(1),
            thresholds: Thresholds::default(),
            arm: false,
            no_configure: false,
        }
    }
}

/// One step of one module.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepResult {
    /// The sequence's target, degrees.
    pub target_deg: f64,
    /// Where the wheel's front is commanded to point after Step 3 (the target, or the target
    /// ± 180° with the drive reversed), degrees in (−180, 180].
    pub commanded_deg: f64,
    /// The turn Step 3 commanded, degrees (at most ±90).
    pub turn_deg: f64,
    /// The turn the absolute encoder saw, degrees.
    pub measured_turn_deg: f64,
    pub rise_time_s: Option<f64>,
    pub overshoot_pct: Option<f64>,
    pub settling_time_s: Option<f64>,
    pub final_error_deg: f64,
    /// Relative (motor) minus absolute angle at the end, degrees.
    pub agreement_deg: Option<f64>,
    pub passed: bool,
    pub problems: Vec<String>,
}

/// One module's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CornerStep {
    pub corner: String,
    pub module: String,
    /// Module angle the controller was seeded from, degrees.
    pub seed_deg: f64,
    pub steps: Vec<StepResult>,
    /// The module turned the commanded way (per the absolute encoder). `None`: no step was large
    /// enough to tell.
    pub direction_ok: Option<bool>,
    /// Spin-motor rotations per module rotation, measured.
    pub measured_ratio: Option<f64>,
    pub profile_ratio: f64,
    pub ratio_ok: Option<bool>,
    pub passed: bool,
    pub problems: Vec<String>,
}

/// The report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepReport {
    pub schema: u32,
    /// Whether the tool configured the motor controllers first (`--no-configure`: not).
    pub configuration: MotionConfig,
    pub sequence_deg: Vec<f64>,
    pub thresholds: Thresholds,
    pub corners: Vec<CornerStep>,
}

impl StepReport {
    #[must_use]
    pub fn ok(&self) -> bool {
        self.corners.iter().all(|c| c.passed)
    }
}

#[derive(Debug, Clone)]
struct Trace {
    start: f64,
    target: f64,
    samples: Vec<(f64, f64)>,
    motor_start: f64,
    motor_end: f64,
}

/// Runs the step test.
pub fn step(
    rig: &mut Rig<'_>,
    opts: &StepOptions,
    obs: &mut dyn Observer,
) -> Result<StepReport, RigError> {
    if !opts.arm {
        return Err(RigError::Config(
            "step turns the wheels: put the robot on blocks, stand clear, and pass --arm".into(),
        ));
    }
    let configuration = configure::before_motion(rig, !opts.no_configure, obs)?;
    let mut modules = motion::seed(rig, &opts.corners, obs)?;
    motion::arm(rig, &modules, false, obs)?;
    let result = run_steps(rig, &mut modules, opts, obs);
    motion::disarm(rig, obs);
    let traces = result?;
    let th = opts.thresholds;
    let mut corners = Vec::new();
    for (mi, m) in modules.iter().enumerate() {
        corners.push(assess(
            m,
            &traces[mi],
            &opts.sequence,
            th,
            rig.profile.drivetrain.steer_ratio,
        ));
    }
    Ok(StepReport {
        schema: 1,
        configuration,
        sequence_deg: opts.sequence.clone(),
        thresholds: th,
        corners,
    })
}

type Traces = Vec<Vec<(Trace, f64, f64, Option<f64>)>>;

fn run_steps(
    rig: &mut Rig<'_>,
    modules: &mut [Module<'_>],
    opts: &StepOptions,
    obs: &mut dyn Observer,
) -> Result<Traces, RigError> {
    let mut traces: Traces = vec![Vec::new(); modules.len()];
    for &target_deg in &opts.sequence {
        obs.event(&Event::Phase {
            name: "step",
            detail: format!("to {target_deg:.0}°"),
        });
        let mut current = Vec::new();
        for m in modules.iter_mut() {
            let cmd = m.command(target_deg.to_radians(), SpinMode::SmallestAngleReversible);
            let start = m.abs_unwrapped;
            let goal = start + wrap_pi(cmd.module_angle.radians() - wrap_pi(start));
            current.push((
                Trace {
                    start,
                    target: goal,
                    samples: Vec::new(),
                    motor_start: m.motor,
                    motor_end: m.motor,
                },
                cmd.module_angle.radians(),
                cmd.turn_rad,
            ));
        }
        let t0 = rig.now();
        while rig.now().saturating_sub(t0) < opts.step_time {
            motion::cycle(rig, modules)?;
            let t = rig.now().saturating_sub(t0);
            for (m, (tr, _, _)) in modules.iter().zip(current.iter_mut()) {
                tr.samples.push((t.as_secs_f64(), m.abs_unwrapped));
                tr.motor_end = m.motor;
                obs.event(&Event::StepSample {
                    corner: &m.corner.name,
                    t,
                    target_rad: tr.target,
                    absolute_rad: m.abs_unwrapped,
                    relative_rad: m.rel_unwrapped,
                });
            }
        }
        for (mi, (m, (tr, commanded, turn))) in modules.iter().zip(current).enumerate() {
            let agreement = m.rel_unwrapped.map(|r| wrap_pi(r - m.abs_unwrapped));
            traces[mi].push((tr, commanded, turn, agreement));
        }
        for (mi, m) in modules.iter().enumerate() {
            let (tr, _, turn, _) = traces[mi].last().expect("just pushed");
            let r = step_metrics(tr, *turn, target_deg, 0.0, None, opts.thresholds);
            obs.event(&Event::StepDone {
                corner: &m.corner.name,
                target_deg,
                passed: r.passed,
                summary: format!(
                    "final error {:+.2}°{}",
                    r.final_error_deg,
                    r.settling_time_s
                        .map(|s| format!(", settled in {:.0} ms", s * 1000.0))
                        .unwrap_or_default()
                ),
            });
        }
    }
    Ok(traces)
}

fn step_metrics(
    tr: &Trace,
    turn_rad: f64,
    target_deg: f64,
    commanded_rad: f64,
    agreement: Option<f64>,
    th: Thresholds,
) -> StepResult {
    let last = tr.samples.last().map_or(tr.start, |s| s.1);
    let final_error_deg = (tr.target - last).to_degrees();
    let span = tr.target - tr.start;
    let mut rise = None;
    let mut overshoot = None;
    let mut problems = Vec::new();
    if span.abs().to_degrees() >= TIMED_STEP_DEG {
        let progress = |x: f64| (x - tr.start) / span;
        let t10 = tr
            .samples
            .iter()
            .find(|s| progress(s.1) >= 0.1)
            .map(|s| s.0);
        let t90 = tr
            .samples
            .iter()
            .find(|s| progress(s.1) >= 0.9)
            .map(|s| s.0);
        if let (Some(a), Some(b)) = (t10, t90) {
            rise = Some(b - a);
        }
        let peak = tr
            .samples
            .iter()
            .map(|s| progress(s.1))
            .fold(f64::NEG_INFINITY, f64::max);
        overshoot = Some(((peak - 1.0) * 100.0).max(0.0));
    }
    let band = th.settle_band_deg.to_radians();
    let settling = {
        let last_out = tr
            .samples
            .iter()
            .rposition(|s| (tr.target - s.1).abs() > band);
        match last_out {
            None => Some(0.0),
            Some(i) if i + 1 < tr.samples.len() => Some(tr.samples[i + 1].0),
            Some(_) => None,
        }
    };
    if final_error_deg.abs() > th.final_error_deg {
        problems.push(format!(
            "final error {final_error_deg:+.1}° (limit {}°)",
            th.final_error_deg
        ));
    }
    match settling {
        None => problems.push(format!("never settled within ±{}°", th.settle_band_deg)),
        Some(s) if s > th.settling_s => problems.push(format!(
            "settled in {:.0} ms (limit {:.0} ms)",
            s * 1000.0,
            th.settling_s * 1000.0
        )),
        _ => {}
    }
    if let Some(o) = overshoot
        && o > th.overshoot_pct
    {
        problems.push(format!("overshoot {o:.0}% (limit {}%)", th.overshoot_pct));
    }
    if let Some(a) = agreement
        && a.to_degrees().abs() > th.agreement_deg
    {
        problems.push(format!(
            "relative and absolute angles disagree by {:+.1}° (limit {}°)",
            a.to_degrees(),
            th.agreement_deg
        ));
    }
    StepResult {
        target_deg,
        commanded_deg: commanded_rad.to_degrees(),
        turn_deg: turn_rad.to_degrees(),
        measured_turn_deg: (last - tr.start).to_degrees(),
        rise_time_s: rise,
        overshoot_pct: overshoot,
        settling_time_s: settling,
        final_error_deg,
        agreement_deg: agreement.map(f64::to_degrees),
        passed: problems.is_empty(),
        problems,
    }
}

fn assess(
    m: &Module<'_>,
    traces: &[(Trace, f64, f64, Option<f64>)],
    sequence: &[f64],
    th: Thresholds,
    profile_ratio: f64,
) -> CornerStep {
    let mut steps = Vec::new();
    let mut wrong_way = 0;
    let mut right_way = 0;
    let mut frozen = 0;
    let mut still = 0;
    let mut motor_turns = 0.0;
    let mut module_turns = 0.0;
    for ((tr, commanded, turn, agreement), &target) in traces.iter().zip(sequence) {
        steps.push(step_metrics(tr, *turn, target, *commanded, *agreement, th));
        if turn.abs().to_degrees() >= CHECK_STEP_DEG {
            let moved = tr.samples.last().map_or(tr.start, |s| s.1) - tr.start;
            let motor = tr.motor_end - tr.motor_start;
            // A module step of at least 20° is more than half a spin-motor rotation on any
            // module type; under 0.05 rotations the motor itself did not turn.
            if moved.abs().to_degrees() < 2.0 && motor.abs() < 0.05 {
                still += 1;
            } else if moved.abs().to_degrees() < 2.0 {
                frozen += 1;
            } else if moved * turn < 0.0 {
                wrong_way += 1;
            } else {
                right_way += 1;
            }
            motor_turns += motor.abs();
            module_turns += moved.abs() / TAU;
        }
    }
    let mut problems = Vec::new();
    if let Some(why) = &m.stopped {
        problems.push(why.clone());
    }
    let direction_ok = if wrong_way + right_way == 0 {
        None
    } else {
        Some(wrong_way == 0)
    };
    if wrong_way > 0 {
        problems.push(
            "the module turned the opposite way to the command (absolute encoder): the spin \
             motor is inverted (set spin_inverted) or the encoder is (encoder_inverted); watch \
             the wheel during a +90° step — counter-clockwise from above is correct"
                .to_string(),
        );
    }
    if frozen > 0 {
        problems.push(format!(
            "the absolute encoder did not move during {frozen} large step(s) while the motor \
             turned: a frozen or disconnected encoder, or a slipping magnet"
        ));
    }
    if still > 0 {
        problems.push(format!(
            "neither the module nor its spin motor moved during {still} large step(s): the \
             spin controller did not drive the motor (not configured for position control: \
             see `swerve configure --dry-run`; or not enabled, or the motor is unplugged)"
        ));
    }
    let measured_ratio = (module_turns > 1e-3).then(|| motor_turns / module_turns);
    let ratio_ok = measured_ratio
        .map(|r| ((r / profile_ratio.abs()) - 1.0).abs() * 100.0 <= th.ratio_error_pct);
    if ratio_ok == Some(false) {
        problems.push(format!(
            "measured {:.2} spin-motor rotations per module rotation, the profile says {:.2}: \
             wrong steer_ratio or module type",
            measured_ratio.unwrap_or(0.0),
            profile_ratio
        ));
    }
    let failed_steps = steps.iter().filter(|s| !s.passed).count();
    if failed_steps > 0 {
        problems.push(format!("{failed_steps} of {} steps failed", steps.len()));
    }
    CornerStep {
        corner: m.corner.name.clone(),
        module: m.corner.module.clone(),
        seed_deg: m.seed_angle.to_degrees(),
        passed: problems.is_empty(),
        steps,
        direction_ok,
        measured_ratio,
        profile_ratio,
        ratio_ok,
        problems,
    }
}
