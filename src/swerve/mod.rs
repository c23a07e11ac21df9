//! The pure swerve core: no I/O, no clock, no allocation (but for the characterization fits of
//! [`sysid`], which work on whole logs).
//!
//! Units are SI and radians, in WPILib's frame: +x forward, +y left, counter-clockwise positive
//! (the seed document's clockwise-from-+Y frame is mapped in [`seed`]). The math follows WPILib's
//! `wpimath` (2026 branch) exactly where WPILib defines it, with WPILib's own test vectors in
//! `tests/swerve_wpilib_vectors.rs`; module spin control follows the seed's Steps 1–3.
//!
//! A control cycle, as the drive loop runs it:
//!
//! ```
//! use swerve_bringup::swerve::*;
//!
//! let mut kin = SwerveKinematics::new(&rectangle_modules(0.574, 0.577)).unwrap();
//! let mut spin = [SpinControl::new(MK4_STEER_RATIO); 4];
//! let stick = DriverInput { forward: 0.8, left: 0.0, rotate_ccw: 0.2 };
//! let heading = Rotation2d::from_degrees(30.0);
//!
//! let field = driver_speeds(stick, &StickShaping::default(), 3.6, 8.8);
//! let robot = field.from_field_relative(heading).discretize(0.02);
//! let mut states = [SwerveModuleState::default(); 4];
//! kin.to_module_states(robot, &mut states);
//! desaturate(&mut states, 3.6);
//! for (s, c) in states.iter().zip(spin.iter_mut()) {
//!     let cmd = c.command_state(*s, SpinMode::SmallestAngleReversible);
//!     assert!(cmd.turn_rad.abs() <= core::f64::consts::FRAC_PI_2);
//! }
//! ```

pub mod constants;
pub mod geometry;
pub mod input;
pub mod kinematics;
pub mod odometry;
pub mod seed;
pub mod spin;
pub mod state;
pub mod sysid;

pub use constants::*;
pub use geometry::{
    EQ_EPSILON, Pose2d, Rotation2d, Translation2d, Twist2d, wrap_degrees, wrap_radians,
};
pub use input::{DriverInput, StickShaping, driver_speeds, field_to_robot_direction};
pub use kinematics::{
    HEADING_HOLD_SPEED, KinematicsError, MAX_MODULES, SwerveKinematics, desaturate,
    desaturate_smooth,
};
pub use odometry::{SeedOdometry, SwerveOdometry};
pub use spin::{SpinCommand, SpinControl, SpinMode};
pub use state::{ChassisSpeeds, SwerveModulePosition, SwerveModuleState, cosine_scale, optimize};
