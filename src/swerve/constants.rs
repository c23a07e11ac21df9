//! Drivetrain constants and unit conversions.
//!
//! Gear ratios are "input turns per output turn" (motor rotations per wheel or module
//! rotation). Sources: the seed document (MK2 and MK4 notes, NEO free speed) and SDS's published
//! MK4 ratios.

use core::f64::consts::{PI, TAU};

use super::geometry::{Rotation2d, Translation2d};

/// REV NEO free speed at 12 V, rpm (the seed; REV's spec).
pub const NEO_FREE_SPEED_RPM: f64 = 5676.0;
/// The seed's planning speed: "about 10 % lower than the free speed" for drag, load and voltage.
pub const SEED_MAX_MOTOR_RPM: f64 = 5000.0;

/// SDS MK4 steering ratio, 12.8:1 (SDS spec).
pub const MK4_STEER_RATIO: f64 = 12.8;
/// The seed's measurement of the MK4 steering ratio: 10 spins gave 127.999 motor rotations.
pub const MK4_STEER_RATIO_MEASURED: f64 = 127.999 / 10.0;
/// SDS MK4 drive ratios for the L1–L4 gearings (SDS spec).
pub const MK4_L1_DRIVE_RATIO: f64 = 8.14;
/// SDS MK4 L2.
pub const MK4_L2_DRIVE_RATIO: f64 = 6.75;
/// SDS MK4 L3.
pub const MK4_L3_DRIVE_RATIO: f64 = 6.12;
/// SDS MK4 L4.
pub const MK4_L4_DRIVE_RATIO: f64 = 5.14;
/// SDS MK2 steering: 18 NEO revolutions per module revolution (the seed: "a single NEO motor
/// revolution is equivalent to a 20° rotation").
pub const MK2_STEER_RATIO: f64 = 18.0;
/// SDS MK2 drive with the seed's 14:42, 26:18, 15:60 gearing: (42/14)·(18/26)·(60/15) = 8.31.
pub const MK2_DRIVE_RATIO: f64 = (42.0 / 14.0) * (18.0 / 26.0) * (60.0 / 15.0);
/// SDS MK2's specified free speed with that gearing, 11.9 ft/s (the seed).
pub const MK2_SPEC_FREE_SPEED_MPS: f64 = 11.9 * 0.3048;
/// SDS wheels: 4 in.
pub const SDS_WHEEL_DIAMETER_M: f64 = 4.0 * 0.0254;

/// The mechanical constants of one module type and its motors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drivetrain {
    /// Spin-motor rotations per module rotation.
    pub steer_ratio: f64,
    /// Drive-motor rotations per wheel rotation.
    pub drive_ratio: f64,
    /// Wheel diameter, metres.
    pub wheel_diameter_m: f64,
    /// Drive motor free speed, rpm.
    pub motor_free_speed_rpm: f64,
}

impl Drivetrain {
    /// SDS MK4 L1 with NEOs (the seed's 2022 robot uses MK4 + NEO).
    pub const MK4_L1_NEO: Self = Self {
        steer_ratio: MK4_STEER_RATIO,
        drive_ratio: MK4_L1_DRIVE_RATIO,
        wheel_diameter_m: SDS_WHEEL_DIAMETER_M,
        motor_free_speed_rpm: NEO_FREE_SPEED_RPM,
    };
    /// SDS MK4 L2 with NEOs.
    pub const MK4_L2_NEO: Self = Self {
        drive_ratio: MK4_L2_DRIVE_RATIO,
        ..Self::MK4_L1_NEO
    };
    /// SDS MK2 with NEOs and the seed's 8.31:1 gearing.
    pub const MK2_NEO: Self = Self {
        steer_ratio: MK2_STEER_RATIO,
        drive_ratio: MK2_DRIVE_RATIO,
        wheel_diameter_m: SDS_WHEEL_DIAMETER_M,
        motor_free_speed_rpm: NEO_FREE_SPEED_RPM,
    };

    /// Wheel circumference, metres.
    #[must_use]
    pub fn wheel_circumference_m(&self) -> f64 {
        PI * self.wheel_diameter_m
    }

    /// Drive-motor rpm for a wheel surface speed.
    #[must_use]
    pub fn wheel_mps_to_motor_rpm(&self, mps: f64) -> f64 {
        mps / self.wheel_circumference_m() * self.drive_ratio * 60.0
    }

    /// Wheel surface speed for a drive-motor rpm.
    #[must_use]
    pub fn motor_rpm_to_wheel_mps(&self, rpm: f64) -> f64 {
        rpm / 60.0 / self.drive_ratio * self.wheel_circumference_m()
    }

    /// Wheel travel for drive-motor rotations (odometry distance).
    #[must_use]
    pub fn motor_rotations_to_distance_m(&self, rotations: f64) -> f64 {
        rotations / self.drive_ratio * self.wheel_circumference_m()
    }

    /// Drive-motor rotations for a wheel travel.
    #[must_use]
    pub fn distance_m_to_motor_rotations(&self, metres: f64) -> f64 {
        metres / self.wheel_circumference_m() * self.drive_ratio
    }

    /// The wheel speed at the motor's free speed.
    #[must_use]
    pub fn free_speed_mps(&self) -> f64 {
        self.motor_rpm_to_wheel_mps(self.motor_free_speed_rpm)
    }

    /// Spin-motor rotations for a module angle (unwrapped: 2π rad = `steer_ratio` rotations).
    #[must_use]
    pub fn module_angle_to_spin_rotations(&self, radians: f64) -> f64 {
        radians / TAU * self.steer_ratio
    }

    /// Module angle (radians, unwrapped) for spin-motor rotations.
    #[must_use]
    pub fn spin_rotations_to_module_angle(&self, rotations: f64) -> f64 {
        rotations / self.steer_ratio * TAU
    }
}

/// A speed measured at one motor rpm, scaled to another (the seed: 11.9 ft/s at 5676 rpm is
/// 3.1951 m/s at 5000 rpm).
#[must_use]
pub fn scale_speed_to_rpm(speed_at: f64, rpm_at: f64, rpm: f64) -> f64 {
    speed_at * rpm / rpm_at
}

/// The robot's top rotation rate: top wheel speed over the distance from the centre to the
/// farthest module (the seed: 3.1951 m/s over 0.407 m is 7.8505 rad/s).
#[must_use]
pub fn max_angular_speed(max_wheel_mps: f64, drivebase_radius_m: f64) -> f64 {
    max_wheel_mps / drivebase_radius_m
}

/// The distance from the robot centre to the farthest module.
#[must_use]
pub fn drivebase_radius(modules: &[Translation2d]) -> f64 {
    modules.iter().fold(0.0, |m, p| p.norm().max(m))
}

/// The positions of four modules at the corners of a rectangle `length` (front to back) by
/// `width` (side to side), in the order front-left, front-right, back-left, back-right.
#[must_use]
pub fn rectangle_modules(length_m: f64, width_m: f64) -> [Translation2d; 4] {
    let (x, y) = (length_m / 2.0, width_m / 2.0);
    [
        Translation2d::new(x, y),
        Translation2d::new(x, -y),
        Translation2d::new(-x, y),
        Translation2d::new(-x, -y),
    ]
}

/// The module angle from an absolute encoder reading and that module's offset, both in
/// rotations (counter-clockwise positive seen from above; the offset is the reading with the
/// wheel facing forward). Normalised.
#[must_use]
pub fn absolute_to_module_angle(absolute_rotations: f64, offset_rotations: f64) -> Rotation2d {
    Rotation2d::from_radians((absolute_rotations - offset_rotations) * TAU)
}

/// The absolute encoder reading, in rotations within `[0, 1)`, expected for a module angle
/// (the inverse of [`absolute_to_module_angle`]).
#[must_use]
pub fn module_angle_to_absolute(angle: Rotation2d, offset_rotations: f64) -> f64 {
    let r = (angle.radians() / TAU + offset_rotations).rem_euclid(1.0);
    if r >= 1.0 { 0.0 } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    /// The gearing arithmetic by hand for an MK4 L2 (6.75:1, a 4 in wheel): one wheel turn is
    /// 6.75 motor turns and π·0.1016 m; 1 m/s is 60·6.75/(π·0.1016) motor rpm.
    #[test]
    fn drivetrain_conversions_by_hand() {
        let d = Drivetrain::MK4_L2_NEO;
        assert_eq!(
            (d.steer_ratio, d.drive_ratio, d.wheel_diameter_m),
            (MK4_STEER_RATIO, 6.75, 0.1016)
        );
        let c = PI * 0.1016;
        assert!(close(d.wheel_circumference_m(), c));
        assert!(close(d.motor_rotations_to_distance_m(6.75), c));
        assert!(close(d.motor_rotations_to_distance_m(-13.5), -2.0 * c));
        assert!(close(d.distance_m_to_motor_rotations(2.0 * c), 13.5));
        assert!(close(d.distance_m_to_motor_rotations(1.5), 1.5 / c * 6.75));
        assert!(close(d.wheel_mps_to_motor_rpm(1.0), 60.0 * 6.75 / c));
        assert!(close(d.wheel_mps_to_motor_rpm(-2.0), -120.0 * 6.75 / c));
        assert!(close(
            d.motor_rpm_to_wheel_mps(d.wheel_mps_to_motor_rpm(3.3)),
            3.3
        ));
        assert!(close(
            d.free_speed_mps(),
            NEO_FREE_SPEED_RPM / 60.0 / 6.75 * c
        ));
    }

    /// Front-left, front-right, back-left, back-right, in WPILib's frame (+x forward, +y left).
    #[test]
    fn rectangle_modules_are_at_the_corners_in_order() {
        let m = rectangle_modules(0.6, 0.5);
        let xy: Vec<(f64, f64)> = m.iter().map(|t| (t.x, t.y)).collect();
        assert_eq!(xy, [(0.3, 0.25), (0.3, -0.25), (-0.3, 0.25), (-0.3, -0.25)]);
    }
}
