//! The project's own CTRE Pigeon 2, fed by the chassis' heading, behind the same
//! [`Pigeon2Backend`](crate::devices::ctre_phoenix::pigeon2::Pigeon2Backend) as CTRE's runtime
//! (see [`super::node::SimPigeon2`]).
//!
//! CTRE's conventions (`../shared/reference/GYRO.md` §3, from `phoenix6` 26.x): the yaw is in
//! degrees, **counter-clockwise positive** seen from above (NWU), continuous (not wrapped), and
//! starts at 0 when the device boots; the yaw rate is the world-frame Z angular velocity, degrees
//! per second. The mount pose (`MountPoseYaw/Pitch/Roll`, degrees, factory 0) lives in the
//! device and survives a power cycle; the device reports yaw in the frame the mount pose
//! describes. The simulated Pigeon is mounted flat and facing forward, so a configured mount pose
//! is applied against that: a mount yaw `ψ` shifts the reported yaw by `−ψ`, and a mount pose
//! that says "upside down" (pitch or roll of 180°) while it is flat negates it.

use crate::devices::ctre_phoenix::FirmwareVersion;
use crate::devices::ctre_phoenix::pigeon2::MountPose;

/// The firmware the simulated Pigeon 2 reports (26.x, the libraries' season).
pub const FIRMWARE: FirmwareVersion = FirmwareVersion {
    major: 26,
    minor: 1,
    bugfix: 0,
    build: 0,
};

/// One simulated Pigeon 2.
#[derive(Debug, Clone, PartialEq)]
pub struct Pigeon2Sim {
    pub id: u8,
    /// The mount pose the device holds (factory: all 0).
    pub mount: MountPose,
    /// The chassis heading (rad, CCW) when the device booted: its yaw 0.
    boot_heading_rad: f64,
}

impl Pigeon2Sim {
    #[must_use]
    pub fn new(id: u8, heading_rad: f64) -> Self {
        Self {
            id,
            mount: MountPose::default(),
            boot_heading_rad: heading_rad,
        }
    }

    /// Reboots: the yaw restarts at 0 (the mount pose stays).
    pub fn power_cycle(&mut self, heading_rad: f64) {
        self.boot_heading_rad = heading_rad;
    }

    fn sign(&self) -> f64 {
        let flipped = |deg: f64| ((deg.rem_euclid(360.0)) - 180.0).abs() < 45.0;
        if flipped(self.mount.roll_deg) == flipped(self.mount.pitch_deg) {
            1.0
        } else {
            -1.0
        }
    }

    /// Yaw (deg) and yaw rate (deg/s) for the chassis heading `heading_rad` (continuous, CCW) and
    /// rate `omega_rad_s`.
    #[must_use]
    pub fn yaw(&self, heading_rad: f64, omega_rad_s: f64) -> (f64, f64) {
        let s = self.sign();
        (
            s * (heading_rad - self.boot_heading_rad).to_degrees() - self.mount.yaw_deg,
            s * omega_rad_s.to_degrees(),
        )
    }

    /// Zeroes the yaw at `heading_rad` (`set_yaw(0)`).
    pub fn zero(&mut self, heading_rad: f64) {
        self.boot_heading_rad = heading_rad;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_is_ccw_positive_degrees_from_boot_and_continuous() {
        let p = Pigeon2Sim::new(1, 0.5);
        let (yaw, rate) = p.yaw(0.5 + std::f64::consts::TAU + 0.1, 1.0);
        assert!((yaw - (360.0 + 0.1f64.to_degrees())).abs() < 1e-9, "{yaw}");
        assert!((rate - 1.0f64.to_degrees()).abs() < 1e-9);
    }

    #[test]
    fn a_mount_pose_unlike_the_mounting_changes_the_reading() {
        let mut p = Pigeon2Sim::new(1, 0.0);
        p.mount.yaw_deg = 90.0;
        assert!((p.yaw(0.0, 0.0).0 + 90.0).abs() < 1e-9);
        p.mount = MountPose {
            roll_deg: 180.0,
            ..MountPose::default()
        };
        assert!((p.yaw(0.1, 0.2).0 + 0.1f64.to_degrees()).abs() < 1e-9);
    }
}
