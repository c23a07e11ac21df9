//! Module spin (steering) control: the seed's Steps 1–3 with a continuous spin-motor target.
//!
//! The seed ("Swerve Module Spin Control") steers with the SPARK MAX's on-motor position loop,
//! which does not wrap: the target must be an unbounded number of motor rotations, changed each
//! cycle by the module's turn × the steer ratio, so the motor never sees a 0/360° jump. The three
//! steps:
//!
//! 1. [`SpinMode::Naive`] — turn by `target − last` as is (up to ±360°).
//! 2. [`SpinMode::SmallestAngle`] — wrap the turn into ±180°: 179° → −179° is a 2° turn, not 358°.
//! 3. [`SpinMode::SmallestAngleReversible`] — additionally, when the turn is strictly more than
//!    90° (WPILib's `optimize` rule, SWERVE.md §2.3), turn 180° less and drive backwards, so no
//!    cycle turns more than 90°. The direction the wheel's front really points is tracked (the
//!    seed's `m_speedMultiplier` / `realLastForward`).
//!
//! [`SpinControl`] is one module's state; it is `Copy`, allocation-free and never panics.

use core::f64::consts::{FRAC_PI_2, PI, TAU};

use super::geometry::{Rotation2d, wrap_pi};
use super::kinematics::HEADING_HOLD_SPEED;
use super::state::SwerveModuleState;

/// Which of the seed's spin-control steps to apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum SpinMode {
    /// Step 1: turn straight to the target, however far (up to ±360°).
    Naive,
    /// Step 2: turn the smallest way (at most ±180°), always driving forwards.
    SmallestAngle,
    /// Step 3: turn at most ±90°, driving backwards when that is shorter.
    #[default]
    SmallestAngleReversible,
}

/// What one module should do this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpinCommand {
    /// Wheel speed to command, m/s, signed (negative = the wheel drives backwards).
    pub drive_speed_mps: f64,
    /// Spin-motor position target, motor rotations, continuous (never wraps).
    pub spin_motor_rotations: f64,
    /// Direction the wheel's front will point.
    pub module_angle: Rotation2d,
    /// Module turn commanded this cycle, radians (CCW positive).
    pub turn_rad: f64,
}

impl SpinCommand {
    /// WPILib-style cosine scaling (SWERVE.md §2.3): multiply the drive speed by
    /// `cos(module_angle − measured)`, so a wheel still turning towards its target pushes less in
    /// the wrong direction. Negative when the steering error exceeds 90°, as in WPILib.
    #[must_use]
    pub fn cosine_scaled(mut self, measured: Rotation2d) -> Self {
        self.drive_speed_mps *= (self.module_angle - measured).cos();
        self
    }

    /// The wheel velocity this command asks for, as a module state.
    #[must_use]
    pub fn state(self) -> SwerveModuleState {
        SwerveModuleState::new(self.drive_speed_mps, self.module_angle)
    }
}

/// One module's spin controller.
///
/// Life cycle, as the drive loop uses it: at enable, read the module's absolute angle and the
/// spin motor's encoder and [`SpinControl::reset`] (or build with [`SpinControl::seeded`]); then
/// every cycle call [`SpinControl::command`] with the desired state and send
/// `spin_motor_rotations` to the spin motor's position loop and `drive_speed_mps` to the drive
/// motor. Re-seed after any time the wheel could have been turned by hand (disabled, e-stopped).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpinControl {
    /// Spin-motor rotations per module rotation (MK4: 12.8).
    steer_ratio: f64,
    /// The last target direction, radians in (−π, π] (the seed's `m_lastAngle`). When
    /// `speed_multiplier` is −1 the wheel's front points the opposite way.
    last_target: f64,
    /// +1 driving forwards, −1 driving backwards (the seed's `m_speedMultiplier`).
    speed_multiplier: f64,
    /// The accumulated spin-motor target, motor rotations.
    motor_rotations: f64,
    /// Below this |speed| (m/s) the direction is held and the drive commanded to 0.
    hold_speed: f64,
}

impl SpinControl {
    /// A controller for a module whose wheel faces forward (0 rad) with the spin-motor encoder
    /// at 0 — the seed's state after calibration (`m_lastDirection = 0`, `m_lastEncoder = 0`).
    ///
    /// `steer_ratio` is spin-motor rotations per module rotation; it must be finite and
    /// non-zero (negative if the motor turns opposite to the module).
    #[must_use]
    pub const fn new(steer_ratio: f64) -> Self {
        Self {
            steer_ratio,
            last_target: 0.0,
            speed_multiplier: 1.0,
            motor_rotations: 0.0,
            hold_speed: HEADING_HOLD_SPEED,
        }
    }

    /// A controller seeded from the absolute encoder at startup: the module currently points at
    /// `module_angle_rad` and the spin-motor encoder reads `motor_rotations`. This replaces the
    /// seed's "set the spin motor encoder to the current spin position" without writing to the
    /// encoder: later targets are relative to the reading given here.
    #[must_use]
    pub fn seeded(steer_ratio: f64, module_angle_rad: f64, motor_rotations: f64) -> Self {
        let mut s = Self::new(steer_ratio);
        s.reset(module_angle_rad, motor_rotations);
        s
    }

    /// Re-seeds the controller (see [`SpinControl::seeded`]). Non-finite input is ignored.
    pub fn reset(&mut self, module_angle_rad: f64, motor_rotations: f64) {
        if module_angle_rad.is_finite() && motor_rotations.is_finite() {
            self.last_target = wrap_pi(module_angle_rad);
            self.speed_multiplier = 1.0;
            self.motor_rotations = motor_rotations;
        }
    }

    /// Sets the speed below which the direction is held (default 1e-6 m/s, WPILib's value;
    /// YAGSL's anti-jitter uses 1 % of the maximum speed).
    #[must_use]
    pub const fn with_hold_speed(mut self, hold_speed_mps: f64) -> Self {
        self.hold_speed = hold_speed_mps;
        self
    }

    /// Spin-motor rotations per module rotation.
    #[must_use]
    pub const fn steer_ratio(&self) -> f64 {
        self.steer_ratio
    }

    /// The current spin-motor target, motor rotations.
    #[must_use]
    pub const fn motor_rotations(&self) -> f64 {
        self.motor_rotations
    }

    /// +1 when the wheel drives forwards, −1 when reversed.
    #[must_use]
    pub const fn speed_multiplier(&self) -> f64 {
        self.speed_multiplier
    }

    /// The last target direction, radians (the seed's `m_lastAngle`).
    #[must_use]
    pub const fn last_target_rad(&self) -> f64 {
        self.last_target
    }

    /// The direction the wheel's front points, radians in [−π, π] (the seed's
    /// `realLastForward`, computed as the seed does: `last ± π` towards zero).
    #[must_use]
    pub fn real_forward_rad(&self) -> f64 {
        if self.speed_multiplier > 0.0 {
            self.last_target
        } else if self.last_target < 0.0 {
            self.last_target + PI
        } else {
            self.last_target - PI
        }
    }

    /// The direction the wheel's front points.
    #[must_use]
    pub fn module_angle(&self) -> Rotation2d {
        Rotation2d::from_radians(self.real_forward_rad())
    }

    /// One cycle: the module should move at `speed_mps` (signed) in direction `angle_rad`
    /// (robot frame, any value). Returns the drive speed (with sign), the continuous spin-motor
    /// target, and the module angle.
    ///
    /// When `|speed_mps|` is below the hold speed, or either input is not finite, the module
    /// keeps its direction and the drive speed is 0.
    pub fn command(&mut self, speed_mps: f64, angle_rad: f64, mode: SpinMode) -> SpinCommand {
        if !speed_mps.is_finite() || !angle_rad.is_finite() || speed_mps.abs() < self.hold_speed {
            return SpinCommand {
                drive_speed_mps: 0.0,
                spin_motor_rotations: self.motor_rotations,
                module_angle: self.module_angle(),
                turn_rad: 0.0,
            };
        }
        let target = wrap_pi(angle_rad);
        let real_last_forward = self.real_forward_rad();
        let mut delta = target - real_last_forward;
        let mut multiplier = 1.0;
        if mode != SpinMode::Naive {
            // Step 2: the smallest way round.
            if delta > PI {
                delta -= TAU;
            } else if delta < -PI {
                delta += TAU;
            }
        }
        if mode == SpinMode::SmallestAngleReversible {
            // Step 3: strictly more than 90° → turn the other way and drive backwards.
            if delta > FRAC_PI_2 {
                delta -= PI;
                multiplier = -1.0;
            } else if delta < -FRAC_PI_2 {
                delta += PI;
                multiplier = -1.0;
            }
        }
        self.last_target = target;
        self.speed_multiplier = multiplier;
        self.motor_rotations += delta / TAU * self.steer_ratio;
        SpinCommand {
            drive_speed_mps: speed_mps * multiplier,
            spin_motor_rotations: self.motor_rotations,
            module_angle: self.module_angle(),
            turn_rad: delta,
        }
    }

    /// [`SpinControl::command`] for a module state (for example from inverse kinematics).
    pub fn command_state(&mut self, desired: SwerveModuleState, mode: SpinMode) -> SpinCommand {
        self.command(desired.speed_mps, desired.angle.radians(), mode)
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values are the point of these tests
mod tests {
    use super::*;

    const R: f64 = 12.8;

    fn deg(d: f64) -> f64 {
        d.to_radians()
    }

    #[test]
    fn wrap_pi_edges() {
        assert_eq!(wrap_pi(PI), PI);
        assert_eq!(wrap_pi(-PI), PI);
        assert!((wrap_pi(3.0 * PI / 2.0) + FRAC_PI_2).abs() < 1e-15);
        assert_eq!(wrap_pi(0.25), 0.25);
    }

    #[test]
    fn exactly_ninety_degrees_does_not_flip() {
        let mut s = SpinControl::new(R);
        let c = s.command(1.0, deg(90.0), SpinMode::SmallestAngleReversible);
        assert_eq!(c.drive_speed_mps, 1.0);
        assert!((c.spin_motor_rotations - R / 4.0).abs() < 1e-12);
        let mut s = SpinControl::new(R);
        let c = s.command(1.0, deg(90.0001), SpinMode::SmallestAngleReversible);
        assert_eq!(c.drive_speed_mps, -1.0);
        assert!((c.module_angle.degrees() + 89.9999).abs() < 1e-9);
    }

    #[test]
    fn hold_below_threshold_and_on_nan() {
        let mut s = SpinControl::seeded(R, deg(30.0), 5.0);
        for (v, a) in [
            (0.0, 2.0),
            (5e-7, -1.0),
            (f64::NAN, 0.0),
            (1.0, f64::INFINITY),
        ] {
            let c = s.command(v, a, SpinMode::SmallestAngleReversible);
            assert_eq!(c.drive_speed_mps, 0.0);
            assert_eq!(c.spin_motor_rotations, 5.0);
            assert!((c.module_angle.degrees() - 30.0).abs() < 1e-9);
        }
    }

    /// SWERVE.md §2.3 (WPILib `cosineScale`): the drive speed times the cosine of the steering
    /// error, negative past 90°.
    #[test]
    fn cosine_scaling_uses_the_steering_error() {
        let mut s = SpinControl::new(R);
        let c = s.command(2.0, deg(60.0), SpinMode::SmallestAngleReversible);
        let at = |measured: f64| c.cosine_scaled(Rotation2d::from_radians(deg(measured)));
        assert!((at(0.0).drive_speed_mps - 1.0).abs() < 1e-12);
        assert!((at(30.0).drive_speed_mps - 2.0 * deg(30.0).cos()).abs() < 1e-12);
        assert!((at(60.0).drive_speed_mps - 2.0).abs() < 1e-12);
        assert!((at(-120.0).drive_speed_mps + 2.0).abs() < 1e-12);
        assert_eq!(at(30.0).module_angle, c.module_angle);
        assert_eq!(s.speed_multiplier(), 1.0);
        // 150° the other way from 60° is a reversal (Step 3): the multiplier says so.
        let back = s.command(2.0, deg(-150.0), SpinMode::SmallestAngleReversible);
        assert_eq!((back.drive_speed_mps, s.speed_multiplier()), (-2.0, -1.0));
    }

    /// A re-seed with either reading not finite changes nothing (a corrupt frame at enable).
    #[test]
    fn reset_ignores_a_reading_that_is_not_finite() {
        let mut s = SpinControl::seeded(R, deg(30.0), 5.0);
        assert_eq!(s.steer_ratio(), R);
        let before = s;
        s.reset(deg(90.0), f64::NAN);
        assert_eq!(s, before);
        s.reset(f64::INFINITY, 1.0);
        assert_eq!(s, before);
        s.reset(deg(90.0), 2.5);
        assert_eq!((s.motor_rotations(), s.last_target_rad()), (2.5, deg(90.0)));
    }

    /// The seed's `realLastForward` of a reversed module: `last ± π` towards zero, so it stays in
    /// [−π, π] whichever side the last target was on.
    #[test]
    fn real_forward_of_a_reversed_module_stays_in_range() {
        for (target, forward) in [(-150.0, 30.0), (150.0, -30.0)] {
            let mut s = SpinControl::new(R);
            let c = s.command(1.0, deg(target), SpinMode::SmallestAngleReversible);
            assert_eq!(c.drive_speed_mps, -1.0);
            assert!((s.last_target_rad() - deg(target)).abs() < 1e-12);
            assert!(
                (s.real_forward_rad() - deg(forward)).abs() < 1e-12,
                "{target}"
            );
        }
    }

    /// The seed's ties, exactly as written: Step 2 adjusts only `deltaDegrees > 180` or
    /// `< −180` (so exactly ±180° turns as computed), `realLastForward` is
    /// `(m_lastAngle < 0.0) ? m_lastAngle + 180 : m_lastAngle − 180` (so a last angle of 0 gives
    /// −180°), and the hold applies strictly below the hold speed.
    #[test]
    fn the_seeds_ties_exactly() {
        let mut s = SpinControl::new(R);
        let c = s.command(1.0, PI, SpinMode::SmallestAngle);
        assert_eq!((c.turn_rad, c.spin_motor_rotations), (PI, R / 2.0));
        let mut s = SpinControl::seeded(R, FRAC_PI_2, 0.0);
        let c = s.command(1.0, -FRAC_PI_2, SpinMode::SmallestAngle);
        assert_eq!((c.turn_rad, c.spin_motor_rotations), (-PI, -R / 2.0));
        // Reversed with a last target of 0: the front points at −180°.
        let mut s = SpinControl::seeded(R, PI, 0.0);
        let c = s.command(1.0, 0.0, SpinMode::SmallestAngleReversible);
        assert_eq!((c.drive_speed_mps, s.last_target_rad()), (-1.0, 0.0));
        assert_eq!(s.real_forward_rad(), -PI);
        // Step 3 flips only beyond ±90° (`deltaDegrees < -90.0`): exactly −90° drives forwards.
        let mut s = SpinControl::new(R);
        let c = s.command(1.0, -FRAC_PI_2, SpinMode::SmallestAngleReversible);
        assert_eq!((c.drive_speed_mps, c.turn_rad), (1.0, -FRAC_PI_2));
        // At exactly the hold speed the module is commanded, not held.
        let mut s = SpinControl::new(R);
        let c = s.command(
            HEADING_HOLD_SPEED,
            FRAC_PI_2,
            SpinMode::SmallestAngleReversible,
        );
        assert_eq!(
            (c.drive_speed_mps, c.turn_rad),
            (HEADING_HOLD_SPEED, FRAC_PI_2)
        );
    }
}
