//! The seed document's frame and its robot-relative formulas, mapped onto ours.
//!
//! The seed (FRC 6831 A05annex, "Swerve Programming", rev. 17 Jan 2022) works in its own frame:
//!
//! | quantity | seed | ours (WPILib) |
//! |---|---|---|
//! | robot axes | +Y (robot) forward, +X (robot) right | +x forward, +y left |
//! | module / heading angle | radians **clockwise** from +Y | radians counter-clockwise from +x |
//! | chassis command | `forward`, `strafe` (right), `rotation` (clockwise), normalised: 1.0 = top speed | `vx`, `vy` (left) m/s, `omega` (CCW) rad/s |
//! | field axes | +Y away from the driver, +X to the driver's right | +x away from the driver, +y left |
//!
//! So, with `v_max` the top wheel speed and `R` the centre-to-module distance (half the
//! diagonal, the seed's "centroid to module distance"):
//!
//! * `vx = forward · v_max`, `vy = −strafe · v_max`, `omega = −rotation · v_max / R`;
//! * a seed angle `a` is our angle `−a` (the same direction), for modules and for the heading;
//! * a seed module at `(X_right, Y_forward)` is ours at `(x, y) = (Y_forward, −X_right)`;
//! * a seed field point `(X, Y)` is ours at `(x, y) = (Y, −X)`.
//!
//! ## The a/b/c/d formulas
//!
//! The seed's `swerveDriveComponents` (from the 2011 Chief Delphi papers it cites), with
//! `L/D = LENGTH_OVER_DIAGONAL`, `W/D = WIDTH_OVER_DIAGONAL`:
//!
//! ```text
//! a = strafe − rotation·L/D      b = strafe + rotation·L/D
//! c = forward − rotation·W/D     d = forward + rotation·W/D
//! RF = (b, c)   LF = (b, d)   LR = (a, d)   RR = (a, c)      (strafe part, forward part)
//! speed = hypot(strafe part, forward part), angle = atan2(strafe part, forward part)
//! ```
//!
//! Why this is our inverse kinematics: a rigid body turning clockwise at `ω_cw` moves the point
//! `(X, Y)` (right, forward) at `(ω_cw·Y, −ω_cw·X)`. For RF at `(W/2, L/2)` that adds
//! `ω_cw·L/2` to the strafe part and `−ω_cw·W/2` to the forward part — `b` and `c` once
//! `rotation·L/D = ω_cw·L/2 / v_max`, i.e. `rotation = ω_cw·R / v_max` with `R = D/2`. Through the
//! mapping above that is `vᵢ = (vx − ω·yᵢ, vy + ω·xᵢ)` (SWERVE.md §2.2), and `atan2(strafe,
//! forward)` is the clockwise angle, the negative of ours. The seed then divides every speed (and
//! the saved command) by the largest when it exceeds 1.0 — [`super::desaturate`] at `v_max` —
//! and keeps a module's last angle when its speed is below `Constants.SMALL`.
//!
//! [`swerve_drive_components`] implements this in the seed's frame; `tests/seed_equivalence.rs`
//! transcribes the seed text independently and shows both agree with
//! [`super::SwerveKinematics`] through the mapping, on random inputs.

use super::geometry::{Rotation2d, Translation2d};
use super::kinematics::HEADING_HOLD_SPEED;
use super::state::ChassisSpeeds;

/// The seed's drivetrain: `length` front to back and `width` side to side (metres, between
/// module centres; the seed's `DRIVE_LENGTH = 0.574`, `DRIVE_WIDTH = 0.577`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedGeometry {
    pub length_m: f64,
    pub width_m: f64,
}

impl SeedGeometry {
    /// The seed's 2022 robot.
    pub const A05_2022: Self = Self {
        length_m: 0.574,
        width_m: 0.577,
    };

    /// The diagonal between opposite modules.
    #[must_use]
    pub fn diagonal(&self) -> f64 {
        self.length_m.hypot(self.width_m)
    }

    /// The centre-to-module distance, half the diagonal (0.407 m for the seed's robot).
    #[must_use]
    pub fn radius(&self) -> f64 {
        self.diagonal() / 2.0
    }

    /// The seed's `LENGTH_OVER_DIAGONAL`.
    #[must_use]
    pub fn length_over_diagonal(&self) -> f64 {
        self.length_m / self.diagonal()
    }

    /// The seed's `WIDTH_OVER_DIAGONAL`.
    #[must_use]
    pub fn width_over_diagonal(&self) -> f64 {
        self.width_m / self.diagonal()
    }

    /// The module positions in our frame, in the seed's order RF, LF, LR, RR.
    #[must_use]
    pub fn modules(&self) -> [Translation2d; 4] {
        let (x, y) = (self.length_m / 2.0, self.width_m / 2.0);
        [
            Translation2d::new(x, -y),  // RF
            Translation2d::new(x, y),   // LF
            Translation2d::new(-x, y),  // LR
            Translation2d::new(-x, -y), // RR
        ]
    }
}

/// A chassis command in the seed's normalised units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeedChassis {
    /// Forward, 1.0 = top speed.
    pub forward: f64,
    /// Right, 1.0 = top speed.
    pub strafe: f64,
    /// Clockwise, 1.0 = the rotation at which the modules move at top speed.
    pub rotation: f64,
}

impl SeedChassis {
    /// Our chassis speeds for this seed command.
    #[must_use]
    pub fn to_chassis_speeds(self, max_speed_mps: f64, radius_m: f64) -> ChassisSpeeds {
        ChassisSpeeds::new(
            self.forward * max_speed_mps,
            -self.strafe * max_speed_mps,
            -self.rotation * max_speed_mps / radius_m,
        )
    }

    /// The seed command for our chassis speeds.
    #[must_use]
    pub fn from_chassis_speeds(s: ChassisSpeeds, max_speed_mps: f64, radius_m: f64) -> Self {
        Self {
            forward: s.vx / max_speed_mps,
            strafe: -s.vy / max_speed_mps,
            rotation: -s.omega * radius_m / max_speed_mps,
        }
    }
}

/// A seed angle (clockwise from forward) as ours.
#[must_use]
pub fn seed_angle_to_rotation(seed_radians: f64) -> Rotation2d {
    Rotation2d::from_radians(-seed_radians)
}

/// Our angle as a seed angle (clockwise from forward), radians in `[-π, π]`.
#[must_use]
pub fn rotation_to_seed_angle(r: Rotation2d) -> f64 {
    -r.radians()
}

/// One module's output in the seed's terms: normalised speed (≥ 0) and seed angle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeedModule {
    pub speed: f64,
    pub radians: f64,
}

/// The seed's robot-relative drive, with its remembered module angles (`m_RF_lastRadians`, …).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedDrive {
    pub geometry: SeedGeometry,
    /// Last angles, seed order RF, LF, LR, RR.
    pub last_radians: [f64; 4],
}

/// What [`swerve_drive_components`] produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedOutput {
    /// Modules in the seed's order RF, LF, LR, RR.
    pub modules: [SeedModule; 4],
    /// The command after normalisation (saved by the seed for odometry).
    pub chassis: SeedChassis,
}

/// The seed's `swerveDriveComponents(forward, strafe, rotation)`: the a/b/c/d formulas, the
/// normalisation to a top speed of 1.0 (which also scales the saved command), and the
/// last-angle hold for near-zero module speeds.
pub fn swerve_drive_components(drive: &mut SeedDrive, cmd: SeedChassis) -> SeedOutput {
    let lod = drive.geometry.length_over_diagonal();
    let wod = drive.geometry.width_over_diagonal();
    let SeedChassis {
        mut forward,
        mut strafe,
        mut rotation,
    } = cmd;
    let a = strafe - rotation * lod;
    let b = strafe + rotation * lod;
    let c = forward - rotation * wod;
    let d = forward + rotation * wod;
    // (strafe component, forward component) per module, seed order RF, LF, LR, RR.
    let comps = [(b, c), (b, d), (a, d), (a, c)];
    let mut speeds = comps.map(|(s, f)| s.hypot(f));
    let max = speeds.iter().fold(0.0_f64, |m, &s| m.max(s));
    if max > 1.0 {
        for s in &mut speeds {
            *s /= max;
        }
        forward /= max;
        strafe /= max;
        rotation /= max;
    }
    let mut modules = [SeedModule::default(); 4];
    for i in 0..4 {
        if speeds[i] >= HEADING_HOLD_SPEED {
            drive.last_radians[i] = comps[i].0.atan2(comps[i].1);
        }
        modules[i] = SeedModule {
            speed: speeds[i],
            radians: drive.last_radians[i],
        };
    }
    SeedOutput {
        modules,
        chassis: SeedChassis {
            forward,
            strafe,
            rotation,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The seed measures angles clockwise from forward; ours are counter-clockwise: the seed's
    /// +90° (the wheel pointing right) is our −90°, and the two conversions undo each other.
    #[test]
    fn seed_angles_are_clockwise() {
        let right = seed_angle_to_rotation(core::f64::consts::FRAC_PI_2);
        assert!(right.approx_eq(Rotation2d::CW_90), "{right:?}");
        let a = seed_angle_to_rotation(0.3);
        assert!((a.radians() + 0.3).abs() < 1e-15);
        assert!((rotation_to_seed_angle(a) - 0.3).abs() < 1e-15);
    }

    /// The seed normalises to a top module speed of 1.0 and scales the saved command by the same
    /// factor (the odometry integrates what was sent): full forward and full strafe together
    /// give every module √2, so each is 1 and the command is (1/√2, 1/√2, 0).
    #[test]
    fn normalisation_scales_the_saved_command_too() {
        let mut drive = SeedDrive {
            geometry: SeedGeometry::A05_2022,
            last_radians: [0.0; 4],
        };
        let out = swerve_drive_components(
            &mut drive,
            SeedChassis {
                forward: 1.0,
                strafe: 1.0,
                rotation: 0.0,
            },
        );
        let h = core::f64::consts::FRAC_1_SQRT_2;
        for m in out.modules {
            assert!((m.speed - 1.0).abs() < 1e-15, "{m:?}");
        }
        assert!((out.chassis.forward - h).abs() < 1e-15, "{:?}", out.chassis);
        assert!((out.chassis.strafe - h).abs() < 1e-15, "{:?}", out.chassis);
        assert!(out.chassis.rotation.abs() < 1e-15, "{:?}", out.chassis);
        // Turning as well: the factor is the fastest module's unscaled speed, found from a
        // command a tenth as large (the formulas are linear, and that one is not scaled).
        let cmd = SeedChassis {
            forward: 0.8,
            strafe: -0.6,
            rotation: 0.7,
        };
        let small = swerve_drive_components(
            &mut drive,
            SeedChassis {
                forward: 0.08,
                strafe: -0.06,
                rotation: 0.07,
            },
        );
        let max = 10.0 * small.modules.iter().fold(0.0_f64, |m, x| m.max(x.speed));
        assert!(max > 1.0);
        let out = swerve_drive_components(&mut drive, cmd);
        assert!(
            (out.chassis.forward - 0.8 / max).abs() < 1e-12,
            "{:?}",
            out.chassis
        );
        assert!(
            (out.chassis.strafe + 0.6 / max).abs() < 1e-12,
            "{:?}",
            out.chassis
        );
        assert!(
            (out.chassis.rotation - 0.7 / max).abs() < 1e-12,
            "{:?}",
            out.chassis
        );
    }
}
