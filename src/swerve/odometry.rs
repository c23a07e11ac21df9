//! Wheel odometry, two ways.
//!
//! * [`SwerveOdometry`] — WPILib's (`Odometry` + `SwerveDriveOdometry`, SWERVE.md §2.6): the twist
//!   from the modules' distance deltas, with the gyro overriding its rotation, integrated with
//!   the pose exponential.
//! * [`SeedOdometry`] — the seed's ("Swerve Odometry"): the average of the last and current
//!   heading and of the last and current chassis speeds, times the interval `dt`.
//!
//! Neither reads a clock: the caller passes readings (and `dt` for the seed's).

use super::geometry::{Pose2d, Rotation2d, Translation2d};
use super::kinematics::{MAX_MODULES, SwerveKinematics};
use super::state::{ChassisSpeeds, SwerveModulePosition};

/// WPILib's swerve odometry over a [`SwerveKinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwerveOdometry {
    kinematics: SwerveKinematics,
    pose: Pose2d,
    gyro_offset: Rotation2d,
    previous_angle: Rotation2d,
    previous: [SwerveModulePosition; MAX_MODULES],
}

impl SwerveOdometry {
    /// Odometry starting at `initial` with the gyro reading `gyro` and the modules at
    /// `positions` (accumulated distance and angle, module order).
    ///
    /// # Panics
    /// If `positions.len()` differs from the module count (WPILib throws).
    #[must_use]
    pub fn new(
        kinematics: &SwerveKinematics,
        gyro: Rotation2d,
        positions: &[SwerveModulePosition],
        initial: Pose2d,
    ) -> Self {
        let mut o = Self {
            kinematics: *kinematics,
            pose: initial,
            gyro_offset: Rotation2d::ZERO,
            previous_angle: initial.rotation,
            previous: [SwerveModulePosition::default(); MAX_MODULES],
        };
        o.reset_position(gyro, positions, initial);
        o
    }

    /// The current pose estimate.
    #[must_use]
    pub const fn pose(&self) -> Pose2d {
        self.pose
    }

    /// Resets the pose, the gyro offset and the remembered module positions
    /// (WPILib `resetPosition`).
    ///
    /// # Panics
    /// If `positions.len()` differs from the module count.
    pub fn reset_position(
        &mut self,
        gyro: Rotation2d,
        positions: &[SwerveModulePosition],
        pose: Pose2d,
    ) {
        let n = self.kinematics.len();
        assert_eq!(positions.len(), n, "one module position per module");
        self.pose = pose;
        self.previous_angle = pose.rotation;
        self.gyro_offset = pose.rotation - gyro;
        self.previous[..n].copy_from_slice(positions);
    }

    /// Moves the estimate to `pose` without touching the module positions (WPILib `resetPose`).
    pub fn reset_pose(&mut self, pose: Pose2d) {
        self.gyro_offset = self.gyro_offset + (pose.rotation - self.pose.rotation);
        self.pose = pose;
        self.previous_angle = pose.rotation;
    }

    /// Replaces only the translation (WPILib `resetTranslation`).
    pub fn reset_translation(&mut self, translation: Translation2d) {
        self.pose = Pose2d::new(translation, self.pose.rotation);
    }

    /// Replaces only the heading (WPILib `resetRotation`).
    pub fn reset_rotation(&mut self, rotation: Rotation2d) {
        self.gyro_offset = self.gyro_offset + (rotation - self.pose.rotation);
        self.pose = Pose2d::new(self.pose.translation, rotation);
        self.previous_angle = rotation;
    }

    /// One update from the gyro and the modules' accumulated positions; returns the new pose.
    ///
    /// A reading that is not finite (a corrupt frame, a sensor fault) is skipped: the pose and
    /// the remembered positions stay as they were, so one bad sample cannot poison the estimate.
    ///
    /// # Panics
    /// If `positions.len()` differs from the module count.
    pub fn update(&mut self, gyro: Rotation2d, positions: &[SwerveModulePosition]) -> Pose2d {
        let n = self.kinematics.len();
        assert_eq!(positions.len(), n, "one module position per module");
        if !gyro.is_finite()
            || !positions
                .iter()
                .all(|p| p.distance_m.is_finite() && p.angle.is_finite())
        {
            return self.pose;
        }
        let angle = gyro + self.gyro_offset;
        let mut twist = self
            .kinematics
            .to_twist_between(&self.previous[..n], positions);
        twist.dtheta = (angle - self.previous_angle).radians();
        let moved = self.pose.exp(twist);
        self.pose = Pose2d::new(moved.translation, angle);
        self.previous[..n].copy_from_slice(positions);
        self.previous_angle = angle;
        self.pose
    }
}

/// The seed's odometry: average heading and average robot-relative speeds over each interval.
///
/// The seed averages headings arithmetically (`(last + current)/2`) on the `NavX`'s continuous
/// heading; here the average is taken along the shorter arc, which is the same thing away from
/// the ±180° seam and right across it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedOdometry {
    pose: Pose2d,
    gyro_offset: Rotation2d,
    last_heading: Rotation2d,
    last_speeds: ChassisSpeeds,
}

impl SeedOdometry {
    /// Odometry starting at `initial` with the gyro reading `gyro`, standing still.
    #[must_use]
    pub fn new(gyro: Rotation2d, initial: Pose2d) -> Self {
        Self {
            pose: initial,
            gyro_offset: initial.rotation - gyro,
            last_heading: initial.rotation,
            last_speeds: ChassisSpeeds::ZERO,
        }
    }

    /// The current pose estimate.
    #[must_use]
    pub const fn pose(&self) -> Pose2d {
        self.pose
    }

    /// One update: the gyro now, the robot-relative chassis speeds commanded for this interval
    /// (the seed saves the forward/strafe it sent the modules), and the interval `dt` seconds.
    /// Non-finite or negative `dt`, or non-finite speeds, leave the position where it is (the
    /// heading still follows the gyro); a non-finite gyro reading is skipped entirely.
    pub fn update(&mut self, gyro: Rotation2d, speeds: ChassisSpeeds, dt: f64) -> Pose2d {
        if !gyro.is_finite() {
            return self.pose;
        }
        let heading = gyro + self.gyro_offset;
        if dt.is_finite() && dt >= 0.0 && speeds.is_finite() {
            let half = (heading - self.last_heading).radians() * 0.5;
            let ave = self.last_heading + Rotation2d::from_radians(half);
            let vx = (self.last_speeds.vx + speeds.vx) * 0.5;
            let vy = (self.last_speeds.vy + speeds.vy) * 0.5;
            let d = Translation2d::new(vx * dt, vy * dt).rotate_by(ave);
            self.pose = Pose2d::new(self.pose.translation + d, heading);
            self.last_speeds = speeds;
        } else {
            self.pose = Pose2d::new(self.pose.translation, heading);
        }
        self.last_heading = heading;
        self.pose
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::swerve::constants::rectangle_modules;
    use crate::swerve::geometry::wrap_degrees;

    #[test]
    fn non_finite_readings_are_skipped() {
        let k = SwerveKinematics::new(&rectangle_modules(0.6, 0.6)).unwrap();
        let zero = [SwerveModulePosition::default(); 4];
        let mut o = SwerveOdometry::new(&k, Rotation2d::ZERO, &zero, Pose2d::ZERO);
        let one = [SwerveModulePosition::from_degrees(1.0, 0.0); 4];
        o.update(Rotation2d::ZERO, &one);
        let mut bad = one;
        bad[2].distance_m = f64::NAN;
        let p = o.update(Rotation2d::ZERO, &bad);
        assert!((p.x() - 1.0).abs() < 1e-12);
        let p = o.update(Rotation2d::from_radians(f64::NAN), &one);
        assert!((p.x() - 1.0).abs() < 1e-12);
        // The next good reading continues from the last good one.
        let two = [SwerveModulePosition::from_degrees(2.0, 0.0); 4];
        let p = o.update(Rotation2d::ZERO, &two);
        assert!((p.x() - 2.0).abs() < 1e-12 && p.y().abs() < 1e-12);

        let mut s = SeedOdometry::new(Rotation2d::ZERO, Pose2d::ZERO);
        s.update(Rotation2d::ZERO, ChassisSpeeds::new(1.0, 0.0, 0.0), 1.0);
        let p = s.update(
            Rotation2d::from_radians(f64::INFINITY),
            ChassisSpeeds::ZERO,
            1.0,
        );
        assert!((p.x() - 0.5).abs() < 1e-12 && p.rotation.is_finite());
        let p = s.update(
            Rotation2d::ZERO,
            ChassisSpeeds::new(f64::NAN, 0.0, 0.0),
            1.0,
        );
        assert!(p.x().is_finite());
    }

    fn at(distance_m: f64) -> [SwerveModulePosition; 4] {
        [SwerveModulePosition::from_degrees(distance_m, 0.0); 4]
    }

    fn near(p: Pose2d, x: f64, y: f64, deg: f64) -> bool {
        (p.x() - x).abs() < 1e-9
            && (p.y() - y).abs() < 1e-9
            && wrap_degrees(p.rotation.degrees() - deg).abs() < 1e-9
    }

    /// WPILib `SwerveDrivePoseEstimatorTest.testReset` without its vision measurements (SWERVE.md
    /// §3.6), on the odometry it wraps: resetRotation, resetTranslation and resetPose move the
    /// estimate and adjust the gyro offset so later updates continue from the new heading, while
    /// the remembered wheel positions stay (the gyro here never moves).
    #[test]
    fn wpilib_test_reset_without_vision() {
        let k = SwerveKinematics::new(&rectangle_modules(0.6, 0.6)).unwrap();
        let mut o = SwerveOdometry::new(&k, Rotation2d::ZERO, &at(0.0), Pose2d::ZERO);
        o.reset_position(
            Rotation2d::ZERO,
            &at(1.0),
            Pose2d::from_xy_radians(1.0, 0.0, 0.0),
        );
        assert!(near(o.update(Rotation2d::ZERO, &at(2.0)), 2.0, 0.0, 0.0));
        // resetRotation(90°): the wheels' next metre is along the new heading, +y on the field.
        o.reset_rotation(Rotation2d::CCW_90);
        assert!(near(o.pose(), 2.0, 0.0, 90.0));
        assert!(near(o.update(Rotation2d::ZERO, &at(3.0)), 2.0, 1.0, 90.0));
        // From a heading that is not zero: the offset grows by the difference (90° → 180°).
        o.reset_rotation(Rotation2d::from_degrees(180.0));
        assert!(near(o.update(Rotation2d::ZERO, &at(4.0)), 1.0, 1.0, 180.0));
        // resetTranslation keeps the heading and the gyro offset.
        o.reset_translation(Translation2d::new(-1.0, -1.0));
        assert!(near(o.pose(), -1.0, -1.0, 180.0));
        assert!(near(
            o.update(Rotation2d::ZERO, &at(5.0)),
            -2.0,
            -1.0,
            180.0
        ));
        // resetPose from 180° to (0.5, 0.5, −90°): the next metre goes to field −y.
        o.reset_pose(Pose2d::new(
            Translation2d::new(0.5, 0.5),
            Rotation2d::from_degrees(-90.0),
        ));
        assert!(near(o.pose(), 0.5, 0.5, -90.0));
        assert!(near(o.update(Rotation2d::ZERO, &at(6.0)), 0.5, -0.5, -90.0));
        // The gyro turning still turns the estimate, from the reset heading.
        assert!(near(o.update(Rotation2d::CCW_90, &at(6.0)), 0.5, -0.5, 0.0));
        // resetPose from a heading that is neither 0 nor 180° (where adding and subtracting the
        // difference agree): from 45° to −30°, the same gyro keeps −30°.
        let gyro = Rotation2d::from_degrees(135.0);
        assert!(near(o.update(gyro, &at(6.0)), 0.5, -0.5, 45.0));
        o.reset_pose(Pose2d::from_xy_radians(0.0, 0.0, (-30.0_f64).to_radians()));
        assert!(near(o.update(gyro, &at(6.0)), 0.0, 0.0, -30.0));
    }

    /// The seed's odometry ("Swerve Odometry") from a start heading the gyro does not read: the
    /// offset carries the gyro reading onto the field heading, and each interval moves by the
    /// mean of the last and current speeds along the mean of the last and current heading.
    #[test]
    fn seed_odometry_follows_the_gyro_from_its_offset() {
        let start = Pose2d::from_xy_radians(1.0, 2.0, core::f64::consts::FRAC_PI_2);
        let mut s = SeedOdometry::new(Rotation2d::from_degrees(30.0), start);
        let forward = ChassisSpeeds::new(1.0, 0.0, 0.0);
        // From standing: mean speed 0.5 m/s for 1 s, along the field heading 90° (+y).
        let p = s.update(Rotation2d::from_degrees(30.0), forward, 1.0);
        assert!(near(p, 1.0, 2.5, 90.0), "{p:?}");
        // The gyro turns 20°: heading 110°, the interval along the mean 100° at 1 m/s.
        let p = s.update(Rotation2d::from_degrees(50.0), forward, 1.0);
        let mean = 100.0_f64.to_radians();
        assert!(near(p, 1.0 + mean.cos(), 2.5 + mean.sin(), 110.0), "{p:?}");
    }
}
