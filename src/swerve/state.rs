//! Chassis speeds and module states, with WPILib's per-module helpers.
//!
//! WPILib `ChassisSpeeds`, `SwerveModuleState` and `SwerveModulePosition` (2026 branch;
//! SWERVE.md §2.3–§2.4).

use super::geometry::{EQ_EPSILON, Pose2d, Rotation2d, Translation2d, Twist2d};

/// The robot's velocity in its own frame: forward `vx`, left `vy` (m/s), counter-clockwise
/// `omega` (rad/s). The same type carries field-relative speeds before
/// [`ChassisSpeeds::from_field_relative`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChassisSpeeds {
    pub vx: f64,
    pub vy: f64,
    pub omega: f64,
}

impl ChassisSpeeds {
    /// Standing still.
    pub const ZERO: Self = Self {
        vx: 0.0,
        vy: 0.0,
        omega: 0.0,
    };

    /// Speeds from their components.
    #[must_use]
    pub const fn new(vx: f64, vy: f64, omega: f64) -> Self {
        Self { vx, vy, omega }
    }

    /// Field-relative speeds turned into robot-relative ones, given the robot's heading on the
    /// field: the translation is rotated by `−heading`, `omega` is unchanged (WPILib
    /// `fromFieldRelativeSpeeds`; the seed's `chassisDirection = fieldDirection − heading`).
    #[must_use]
    pub fn from_field_relative(self, heading: Rotation2d) -> Self {
        let t = Translation2d::new(self.vx, self.vy).rotate_by(heading.inverse());
        Self::new(t.x, t.y, self.omega)
    }

    /// Robot-relative speeds turned into field-relative ones: the translation is rotated by
    /// `+heading` (WPILib `fromRobotRelativeSpeeds`).
    #[must_use]
    pub fn to_field_relative(self, heading: Rotation2d) -> Self {
        let t = Translation2d::new(self.vx, self.vy).rotate_by(heading);
        Self::new(t.x, t.y, self.omega)
    }

    /// Skew correction (WPILib `ChassisSpeeds.discretize`, SWERVE.md §2.4): the constant speeds
    /// that, held for `dt` seconds and integrated along an arc, end at the pose the robot would
    /// reach by translating and rotating at `self` independently. Apply before desaturating is
    /// the order WPILib documents (desaturating afterwards re-adds skew, allwpilib #7332).
    ///
    /// `dt` must be positive; otherwise the speeds are returned unchanged.
    #[must_use]
    pub fn discretize(self, dt: f64) -> Self {
        if dt <= 0.0 || !dt.is_finite() {
            return self;
        }
        let desired = Pose2d::from_xy_radians(self.vx * dt, self.vy * dt, self.omega * dt);
        let twist = Pose2d::ZERO.log(desired);
        Self::new(twist.dx / dt, twist.dy / dt, twist.dtheta / dt)
    }

    /// The twist travelled in `dt` seconds at these speeds (a plain multiplication).
    #[must_use]
    pub fn to_twist(self, dt: f64) -> Twist2d {
        Twist2d::new(self.vx * dt, self.vy * dt, self.omega * dt)
    }

    /// Translational speed `hypot(vx, vy)`.
    #[must_use]
    pub fn translation_speed(self) -> f64 {
        self.vx.hypot(self.vy)
    }

    /// Every component finite.
    #[must_use]
    pub fn is_finite(self) -> bool {
        self.vx.is_finite() && self.vy.is_finite() && self.omega.is_finite()
    }
}

/// One module's commanded (or measured) wheel speed and direction.
///
/// The speed is signed: a negative speed with angle θ is the same wheel velocity as the positive
/// speed at θ + π.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SwerveModuleState {
    /// Wheel surface speed, m/s (signed).
    pub speed_mps: f64,
    /// Direction the wheel's front points, in the robot frame.
    pub angle: Rotation2d,
}

impl SwerveModuleState {
    /// A state from speed and angle.
    #[must_use]
    pub const fn new(speed_mps: f64, angle: Rotation2d) -> Self {
        Self { speed_mps, angle }
    }

    /// A state from speed and an angle in degrees.
    #[must_use]
    pub fn from_degrees(speed_mps: f64, degrees: f64) -> Self {
        Self::new(speed_mps, Rotation2d::from_degrees(degrees))
    }

    /// The wheel's velocity vector in the robot frame, `speed · (cos θ, sin θ)`.
    #[must_use]
    pub fn velocity(self) -> Translation2d {
        Translation2d::from_polar(self.speed_mps, self.angle)
    }

    /// WPILib's equality: `|Δspeed| < 1e-9` and equal angles.
    #[must_use]
    pub fn approx_eq(self, other: Self) -> bool {
        (self.speed_mps - other.speed_mps).abs() < EQ_EPSILON && self.angle.approx_eq(other.angle)
    }
}

/// WPILib `SwerveModuleState.optimize(currentAngle)` (SWERVE.md §2.3): if the wheel would have to
/// turn strictly more than 90° to reach `desired.angle`, reverse the speed and aim at the opposite
/// direction instead. The wheel velocity vector is unchanged; the turn is at most 90°.
///
/// This assumes a continuous (wrapping) steering controller; [`super::spin::SpinControl`] gives
/// the unwrapped spin-motor target a position-controlled SPARK needs.
#[must_use]
pub fn optimize(desired: SwerveModuleState, current_angle: Rotation2d) -> SwerveModuleState {
    let delta = desired.angle - current_angle;
    if delta.degrees().abs() > 90.0 {
        SwerveModuleState::new(-desired.speed_mps, desired.angle.rotate_by(Rotation2d::PI))
    } else {
        desired
    }
}

/// WPILib `SwerveModuleState.cosineScale(currentAngle)` (SWERVE.md §2.3): scale the speed by the
/// cosine of the steering error, so a wheel that is still turning pushes less in the wrong
/// direction. The result is negative when the error exceeds 90° (WPILib's behaviour; YAGSL
/// clamps it instead).
#[must_use]
pub fn cosine_scale(desired: SwerveModuleState, current_angle: Rotation2d) -> SwerveModuleState {
    SwerveModuleState::new(
        desired.speed_mps * (desired.angle - current_angle).cos(),
        desired.angle,
    )
}

/// One module's accumulated drive distance and current direction (odometry input).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SwerveModulePosition {
    /// Accumulated wheel travel, metres (signed).
    pub distance_m: f64,
    /// Direction the wheel's front points, in the robot frame.
    pub angle: Rotation2d,
}

impl SwerveModulePosition {
    /// A position from distance and angle.
    #[must_use]
    pub const fn new(distance_m: f64, angle: Rotation2d) -> Self {
        Self { distance_m, angle }
    }

    /// A position from distance and an angle in degrees.
    #[must_use]
    pub fn from_degrees(distance_m: f64, degrees: f64) -> Self {
        Self::new(distance_m, Rotation2d::from_degrees(degrees))
    }

    /// WPILib `SwerveModulePosition.interpolate`: linear in distance, shortest path in angle.
    #[must_use]
    pub fn interpolate(self, end: Self, t: f64) -> Self {
        let t = t.clamp(0.0, 1.0);
        let d = end.angle - self.angle;
        Self::new(
            self.distance_m + (end.distance_m - self.distance_m) * t,
            self.angle
                .rotate_by(Rotation2d::from_radians(d.radians() * t)),
        )
    }

    /// WPILib's equality: `|Δdistance| < 1e-9` and equal angles.
    #[must_use]
    pub fn approx_eq(self, other: Self) -> bool {
        (self.distance_m - other.distance_m).abs() < EQ_EPSILON && self.angle.approx_eq(other.angle)
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact: bad dt returns the input unchanged
mod tests {
    use super::*;

    /// RELIABILITY.md §4.1 edge cases: exactly ±180° flips (|Δ| > 90°), the wrap at ±π, and a
    /// negative input speed.
    #[test]
    fn optimize_edges() {
        for current in [0.0, 180.0, -180.0] {
            let o = optimize(
                SwerveModuleState::from_degrees(1.5, current + 180.0),
                Rotation2d::from_degrees(current),
            );
            assert!((o.speed_mps + 1.5).abs() < 1e-12);
            assert!(o.angle.approx_eq(Rotation2d::from_degrees(current)));
        }
        let o = optimize(
            SwerveModuleState::from_degrees(-3.0, -170.0),
            Rotation2d::from_degrees(175.0),
        );
        assert!(
            (o.speed_mps + 3.0).abs() < 1e-12,
            "15° across the seam: no flip"
        );
        let o = optimize(
            SwerveModuleState::from_degrees(-3.0, 0.0),
            Rotation2d::from_degrees(120.0),
        );
        assert!((o.speed_mps - 3.0).abs() < 1e-12);
        assert!(o.angle.approx_eq(Rotation2d::from_degrees(180.0)));
    }

    #[test]
    fn discretize_rejects_bad_dt() {
        let s = ChassisSpeeds::new(1.0, 2.0, 3.0);
        assert_eq!(s.discretize(0.0), s);
        assert_eq!(s.discretize(-1.0), s);
        assert_eq!(s.discretize(f64::NAN), s);
    }

    #[test]
    fn interpolate_takes_the_short_way() {
        let a = SwerveModulePosition::from_degrees(0.0, 170.0);
        let b = SwerveModulePosition::from_degrees(2.0, -170.0);
        let m = a.interpolate(b, 0.5);
        assert!((m.distance_m - 1.0).abs() < 1e-12);
        assert!(m.angle.approx_eq(Rotation2d::from_degrees(180.0)));
    }

    /// WPILib's `SwerveModuleState.equals`: speeds within 1e-9 (strictly) and equal angles.
    #[test]
    fn module_state_equality_is_wpilibs() {
        let a = SwerveModuleState::from_degrees(0.0, 30.0);
        assert!(a.approx_eq(SwerveModuleState::from_degrees(5e-10, 30.0)));
        assert!(!a.approx_eq(SwerveModuleState::from_degrees(EQ_EPSILON, 30.0)));
        assert!(!a.approx_eq(SwerveModuleState::from_degrees(0.0, 31.0)));
        assert!(!a.approx_eq(SwerveModuleState::from_degrees(1.0, 30.0)));
    }

    /// WPILib `SwerveModulePosition.interpolate`: distance linear from the start's, angle along
    /// the shorter arc, `t` clamped to [0, 1].
    #[test]
    fn module_position_interpolates_from_a_nonzero_start() {
        let a = SwerveModulePosition::from_degrees(1.0, 0.0);
        let b = SwerveModulePosition::from_degrees(3.0, 90.0);
        assert!(
            a.interpolate(b, 0.5)
                .approx_eq(SwerveModulePosition::from_degrees(2.0, 45.0))
        );
        assert!(
            a.interpolate(b, 0.25)
                .approx_eq(SwerveModulePosition::from_degrees(1.5, 22.5))
        );
        assert!(a.interpolate(b, 2.0).approx_eq(b));
        assert!(a.interpolate(b, -1.0).approx_eq(a));
    }

    /// WPILib's `SwerveModulePosition.equals`: distances within 1e-9 (strictly) and equal angles.
    #[test]
    fn module_position_equality_is_wpilibs() {
        let a = SwerveModulePosition::from_degrees(1.0, 30.0);
        assert!(a.approx_eq(SwerveModulePosition::from_degrees(1.0 + 5e-10, 30.0)));
        assert!(!a.approx_eq(SwerveModulePosition::from_degrees(1.0 + 2e-9, 30.0)));
        assert!(!a.approx_eq(SwerveModulePosition::from_degrees(1.0, 31.0)));
        assert!(!a.approx_eq(SwerveModulePosition::from_degrees(-1.0, 30.0)));
        let z = SwerveModulePosition::from_degrees(0.0, 30.0);
        assert!(!z.approx_eq(SwerveModulePosition::from_degrees(EQ_EPSILON, 30.0)));
    }
}
