//! Shared pieces of the procedures that move wheels (`step`, `align`, `check`): seeding each spin
//! controller from a fresh absolute-encoder sample, and one control cycle (heartbeat, setpoints,
//! wait, sample) on the bus clock.

use std::f64::consts::TAU;
use std::time::Duration;

use crate::profile::Corner;
use crate::swerve::{SpinCommand, SpinControl, SpinMode};

use super::rig::{MotorCommand, MotorRef, Rig, RigError, wrap_pi};
use super::safety::DisarmReason;
use super::{Event, Observer};

/// Control period of the bring-up motion loops (the spin SPARK runs its own 1 kHz position loop;
/// this is how often the tool re-sends setpoints, the heartbeat, and samples the encoders).
pub const CYCLE: Duration = Duration::from_millis(10);
/// How long seeding waits for a fresh motor-encoder and absolute-encoder sample.
pub const FRESH_TIMEOUT: Duration = Duration::from_millis(500);
/// The runaway stop's margin, degrees of module angle. A spin position loop is watched on its
/// own feedback: the absolute encoder for a loop that closes on it (a Talon FX on its
/// CANcoder), the motor's encoder otherwise (a SPARK). A healthy loop only closes in on its
/// setpoint (an overshoot is of the setpoint, so never farther than the start); a loop whose
/// feedback moves away from the setpoint is pushing the wrong way (positive feedback: the motor
/// is inverted against that sensor) and would keep turning, faster and faster. 30° past the
/// start is far outside the encoders' noise (`wiring::NOISY_DEG`, 1°) and the loop's ripple,
/// and stops a runaway within a twelfth of a turn of anywhere a healthy loop could be (the
/// module coasts on after neutral: about 40° more on the simulated `MK4i`, measured).
/// A loop on the motor's own encoder that turns the module the wrong way (an inverted spin
/// motor on a SPARK) still reaches its setpoint: that is not a runaway, and its steps fail.
pub const RUNAWAY_MARGIN_DEG: f64 = 30.0;

/// The runaway watch over one spin position loop, in module angle (radians, unwrapped): the
/// target it measures against (`reference`) and the feedback's distance from it that a healthy
/// loop may not exceed by more than [`RUNAWAY_MARGIN_DEG`] (`start`).
///
/// Two ways to follow the target:
/// * [`Self::reset`] (the bring-up procedures: a target held until the module settles, and the
///   module possibly moved open-loop between targets): each new target is watched from the
///   feedback's distance to it when it was set.
/// * [`Self::follow`] (`drive`: a new target every period, always under the loop). Restarting
///   from the current distance every period would never see a runaway (its error grows by
///   less than the margin per period while the start keeps up with it), so the start carries
///   over: `start' = min(distance now, start + |target' − target|)`. By the triangle inequality
///   the distance to the new target is at most the distance to the old one plus the move, so a
///   healthy loop (never farther from its target than `start`, but for its overshoot) keeps the
///   same bound, only tighter when the module has closed in; a loop turning away from the
///   target gains nothing from the target's moves but the moves themselves, and is stopped once
///   it is [`RUNAWAY_MARGIN_DEG`] farther than that.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunawayWatch {
    reference: f64,
    start: f64,
}

impl RunawayWatch {
    /// A watch on a module seeded at `angle` (target and feedback there).
    #[must_use]
    pub const fn new(angle: f64) -> Self {
        Self {
            reference: angle,
            start: 0.0,
        }
    }

    /// The target is `goal` and the feedback reads `feedback`: a new target is watched from
    /// the feedback's distance to it now.
    pub fn reset(&mut self, goal: f64, feedback: f64) {
        #[allow(clippy::float_cmp)] // a new target is a new value, bit for bit
        if goal != self.reference {
            *self = Self {
                reference: goal,
                start: (goal - feedback).abs(),
            };
        }
    }

    /// The target moved to `goal` under the loop (the feedback reads `feedback`): the start
    /// carries over, widened by the target's move (see the type's documentation).
    /// A target held (the same value) keeps its start, as [`Self::reset`]'s does.
    pub fn follow(&mut self, goal: f64, feedback: f64) {
        #[allow(clippy::float_cmp)] // a new target is a new value, bit for bit
        if goal != self.reference {
            let moved = (goal - self.reference).abs();
            self.start = (goal - feedback).abs().min(self.start + moved);
            self.reference = goal;
        }
    }

    /// The target watched, radians (unwrapped).
    #[must_use]
    pub const fn target(&self) -> f64 {
        self.reference
    }

    /// `Some((distance, start))` (radians) when the feedback at `feedback` is more than
    /// [`RUNAWAY_MARGIN_DEG`] farther from the target than the watch allows.
    #[must_use]
    pub fn runaway(&self, feedback: f64) -> Option<(f64, f64)> {
        let err = (self.reference - feedback).abs();
        (err > self.start + RUNAWAY_MARGIN_DEG.to_radians()).then_some((err, self.start))
    }
}

/// A runaway in words: the corner, its target (`goal`, radians), how far off the module got
/// (`err`) and started (`start`), and the fix. The caller adds what it did about it.
#[must_use]
pub fn runaway_text(corner: &str, goal: f64, err: f64, start: f64) -> String {
    format!(
        "runaway at {corner}: commanded to {:.0}°, the module turned away from it until it was \
         {:.0}° off (it started {:.0}° off): its spin loop pushes the wrong way (the spin motor \
         is inverted against its absolute encoder: spin_inverted, or the encoder's direction, \
         encoder_inverted)",
        wrap_pi(goal).to_degrees(),
        err.to_degrees(),
        start.to_degrees()
    )
}

/// A module under control: its corner, the core's Step 1–3 spin controller, and the readings it
/// was seeded from.
#[derive(Debug, Clone)]
pub struct Module<'p> {
    pub corner: &'p Corner,
    pub spin: SpinControl,
    /// Module angle (absolute encoder, offset applied) at seeding, radians.
    pub seed_angle: f64,
    /// Spin-motor position (software sense) at seeding, rotations.
    pub seed_motor: f64,
    /// Latest absolute angle, unwrapped (continuous from the seed).
    pub abs_unwrapped: f64,
    /// Latest relative-encoder angle (from the spin motor), unwrapped, radians.
    pub rel_unwrapped: Option<f64>,
    /// The latest spin-motor position, rotations (software sense).
    pub motor: f64,
    /// The current spin-motor target, rotations.
    pub target_motor: f64,
    /// Latest drive-motor position, rotations (software sense).
    pub drive: Option<f64>,
    /// Drive duty to send each cycle (software sense). 0 unless a test drives.
    pub drive_duty: f64,
    /// Why this module is no longer moved (a runaway [`cycle`] stopped, or a caller's reason
    /// given to [`Module::stop`]): from then on its spin and drive motors get neutral.
    pub stopped: Option<String>,
    /// The runaway watch on this module's spin loop.
    watch: RunawayWatch,
    /// The spin motor's position loop closes on the absolute encoder
    /// ([`Rig::position_loop_on_absolute_encoder`]): the runaway watch reads that encoder.
    loop_on_encoder: bool,
}

impl Module<'_> {
    /// Commands the module to `angle_rad` through the core's spin control.
    pub fn command(&mut self, angle_rad: f64, mode: SpinMode) -> SpinCommand {
        // Any non-zero speed asks the controller to steer; the drive is commanded separately.
        let cmd = self.spin.command(1.0, angle_rad, mode);
        self.target_motor = cmd.spin_motor_rotations;
        cmd
    }

    /// Stops moving this module for the rest of the procedure (`why`, in words): its spin and
    /// drive motors get neutral every [`cycle`] from now on.
    pub fn stop(&mut self, why: String) {
        if self.stopped.is_none() {
            self.stopped = Some(why);
        }
    }

    /// The module angle the spin target commands (unwrapped, continuous with
    /// [`Self::abs_unwrapped`]), radians.
    #[must_use]
    pub fn goal(&self) -> f64 {
        self.relative_angle(self.target_motor)
    }

    /// A runaway's description when the module is farther from its goal than a loop reaching
    /// its own setpoint can take it ([`RUNAWAY_MARGIN_DEG`]).
    fn runaway(&self) -> Option<String> {
        let fb = self.feedback_angle();
        self.watch.runaway(fb).map(|(err, start)| {
            format!(
                "{}; stopped at once (neutral)",
                runaway_text(&self.corner.name, self.goal(), err, start)
            )
        })
    }

    /// The module angle the spin loop's own feedback reads, radians (continuous with
    /// [`Self::goal`]): the absolute encoder's for a loop on it, the motor encoder's otherwise.
    fn feedback_angle(&self) -> f64 {
        if self.loop_on_encoder {
            self.abs_unwrapped
        } else {
            self.relative_angle(self.motor)
        }
    }

    /// The relative-encoder angle from a motor position.
    #[must_use]
    pub fn relative_angle(&self, motor: f64) -> f64 {
        self.seed_angle + (motor - self.seed_motor) / self.spin.steer_ratio() * TAU
    }
}

/// Seeds a spin controller for every corner in `names` (all when empty) from a *fresh*
/// absolute-encoder sample and a fresh spin-motor position — never from a reading taken before
/// the devices had booted (the boot race: a stale encoder value seeds every later target wrong).
pub fn seed<'p>(
    rig: &mut Rig<'p>,
    names: &[String],
    obs: &mut dyn Observer,
) -> Result<Vec<Module<'p>>, RigError> {
    let profile = rig.profile;
    let mut corners = Vec::new();
    if names.is_empty() {
        corners.extend(profile.corners.iter());
    } else {
        for n in names {
            corners.push(rig.corner(n)?);
        }
    }
    rig.enable_telemetry()?;
    obs.event(&Event::Phase {
        name: "seeding",
        detail: "waiting for fresh absolute-encoder and spin-motor readings".into(),
    });
    let mut out = Vec::new();
    for c in corners {
        if !c.calibration.is_calibrated() {
            return Err(RigError::Config(format!(
                "{}: module {} has no offset yet; run `swerve offsets --write` with the wheels \
                 facing forward first",
                c.name, c.module
            )));
        }
        rig.fresh_spin(c, FRESH_TIMEOUT)?;
        let s = rig.fresh_abs(c, FRESH_TIMEOUT)?;
        let angle = Rig::abs_angle(c, s.raw_rotations).unwrap_or(0.0);
        let (motor, _) = rig
            .spin_position(c)
            .ok_or_else(|| RigError::Config(format!("{}: no spin-motor position", c.name)))?;
        obs.event(&Event::EncoderSample {
            corner: &c.name,
            index: 1,
            of: 1,
            raw_rotations: s.raw_rotations,
            health: None,
        });
        let ratio = profile.drivetrain.steer_ratio;
        out.push(Module {
            corner: c,
            spin: SpinControl::seeded(ratio, angle, motor),
            seed_angle: angle,
            seed_motor: motor,
            abs_unwrapped: angle,
            rel_unwrapped: Some(angle),
            motor,
            target_motor: motor,
            drive: rig.drive_position(c).map(|d| d.0),
            drive_duty: 0.0,
            stopped: None,
            watch: RunawayWatch::new(angle),
            loop_on_encoder: rig.position_loop_on_absolute_encoder(MotorRef::spin(c.spin_id)),
        });
    }
    Ok(out)
}

/// Arms the rig's guard (listening for a roboRIO first), reporting it. First every device the
/// `modules` depend on is watched ([`Rig::watch`]; `heading`: the gyro too): one already silent
/// refuses arming, and one that falls silent later disarms at the next [`cycle`].
pub fn arm(
    rig: &mut Rig<'_>,
    modules: &[Module<'_>],
    heading: bool,
    obs: &mut dyn Observer,
) -> Result<(), RigError> {
    let corners: Vec<&Corner> = modules.iter().map(|m| m.corner).collect();
    arm_corners(rig, &corners, heading, obs)
}

/// [`arm`] for `corners` (whether or not they are seeded modules): every device they depend on
/// is watched (`heading`: the gyro too) before the guard arms; one already silent refuses.
pub fn arm_corners(
    rig: &mut Rig<'_>,
    corners: &[&Corner],
    heading: bool,
    obs: &mut dyn Observer,
) -> Result<(), RigError> {
    let silent = rig.watch(corners, heading);
    if !silent.is_empty() {
        rig.unwatch();
        return Err(RigError::Silent(silent));
    }
    if let Err(e) = rig.guard.arm() {
        rig.unwatch();
        return Err(e.into());
    }
    obs.event(&Event::Arm {
        armed: true,
        reason: String::new(),
    });
    Ok(())
}

/// Disarms (neutral setpoints, heartbeat off) and stops watching, reporting it (with the
/// devices that went silent, when that is why the guard disarmed).
pub fn disarm(rig: &mut Rig<'_>, obs: &mut dyn Observer) {
    let was = rig.guard.is_armed();
    rig.guard.disarm(DisarmReason::Requested);
    rig.unwatch();
    if was {
        obs.event(&Event::Arm {
            armed: false,
            reason: "done".into(),
        });
    } else if !rig.silenced().is_empty() {
        let why: Vec<String> = rig.silenced().iter().map(ToString::to_string).collect();
        obs.event(&Event::Arm {
            armed: false,
            reason: format!("{}: {}", DisarmReason::DeviceSilent, why.join("; ")),
        });
    }
}

/// One control cycle: heartbeat, every module's spin target and drive duty, then wait one
/// [`CYCLE`] reading the bus, then update every module's readings.
/// The heartbeat goes through [`Rig::heartbeat`], so a watched device silent past its stale
/// limit disarms here with [`RigError::Silent`].
///
/// The runaway stop: every module's distance from its spin target is watched from the cycle
/// the target was set (on the loop's own feedback); one farther than that start plus
/// [`RUNAWAY_MARGIN_DEG`] is
/// stopped at once ([`Module::stopped`] says why), and a stopped module's spin and drive motors
/// get neutral every cycle after.
pub fn cycle(rig: &mut Rig<'_>, modules: &mut [Module<'_>]) -> Result<(), RigError> {
    rig.heartbeat()?;
    for m in modules.iter_mut() {
        let (goal, fb) = (m.goal(), m.feedback_angle());
        m.watch.reset(goal, fb);
        send(rig, m)?;
    }
    rig.pump(CYCLE)?;
    for m in modules.iter_mut() {
        if let Ok(Some(s)) = rig.read_abs(m.corner)
            && let Some(a) = Rig::abs_angle(m.corner, s.raw_rotations)
        {
            m.abs_unwrapped += wrap_pi(a - wrap_pi(m.abs_unwrapped));
        }
        if let Some((p, _)) = rig.spin_position(m.corner) {
            m.motor = p;
            m.rel_unwrapped = Some(m.relative_angle(p));
        }
        m.drive = rig.drive_position(m.corner).map(|d| d.0);
        if m.stopped.is_none()
            && let Some(why) = m.runaway()
        {
            m.stopped = Some(why);
            send(rig, m)?;
        }
    }
    Ok(())
}

/// One module's commands for this cycle: its spin target and drive duty, or neutral to both
/// when it is stopped.
fn send(rig: &mut Rig<'_>, m: &Module<'_>) -> Result<(), RigError> {
    if m.stopped.is_some() {
        rig.command_motor(MotorRef::spin(m.corner.spin_id), MotorCommand::Duty(0.0))?;
        rig.command_drive_duty(m.corner, 0.0)
    } else {
        rig.command_spin(m.corner, m.target_motor)?;
        rig.command_drive_duty(m.corner, m.drive_duty)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEG: f64 = std::f64::consts::PI / 180.0;

    /// A target moving 5° a period while the module turns 25° a period the other way: restarting
    /// the watch at each target (as `reset` does) never sees it; `follow` stops it within a few
    /// periods. A module following the same target 10° behind, and one settling after a 90°
    /// step with a 20° overshoot, are never called runaways.
    #[test]
    fn following_a_moving_target_catches_a_runaway_that_restarting_misses() {
        let (mut reset, mut follow) = (RunawayWatch::new(0.0), RunawayWatch::new(0.0));
        let mut caught = None;
        for k in 1..=20 {
            let goal = f64::from(k) * 5.0 * DEG;
            let module = -f64::from(k - 1) * 25.0 * DEG;
            reset.reset(goal, module);
            follow.follow(goal, module);
            let after = module - 25.0 * DEG;
            assert!(reset.runaway(after).is_none(), "period {k}");
            if caught.is_none() && follow.runaway(after).is_some() {
                caught = Some(k);
            }
        }
        assert!(caught.is_some_and(|k| k <= 2), "caught at {caught:?}");

        let mut lag = RunawayWatch::new(0.0);
        for k in 1..=100 {
            let goal = f64::from(k) * 5.0 * DEG;
            lag.follow(goal, goal - 15.0 * DEG);
            assert!(lag.runaway(goal - 10.0 * DEG).is_none(), "period {k}");
        }

        let mut step = RunawayWatch::new(0.0);
        step.follow(90.0 * DEG, 0.0);
        for a in [0.0, 45.0, 90.0, 110.0, 95.0, 90.0] {
            assert!(step.runaway(a * DEG).is_none(), "at {a}°");
        }
        // The same watch, the module turning the other way: stopped past 30° beyond the start.
        assert!(step.runaway(-29.0 * DEG).is_none());
        assert!(step.runaway(-31.0 * DEG).is_some());
    }
}
