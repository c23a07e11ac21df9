//! The largest value each numeric profile key may take (the lower ends — positive, not
//! negative, 1–100 ms — are checked key by key in the schema, with their own messages). Upper
//! bounds keep every quantity far from where the math overflows or a SPARK's 32-bit float
//! saturates: a wheelbase of 1e200 m is refused at `profile check`, not discovered as "the
//! modules are all at the same point" when the kinematics squares it. README "Input limits"
//! lists them.

use crate::input::Limit;

/// A robot dimension between module centres, metres: an FRC robot is about 0.5–1 m across; 5 cm
/// to 10 m allows any rig (and keeps the corners apart for the kinematics).
const METRES: Limit = Limit::closed("a robot dimension", 0.05, 10.0, "m");

/// `(key, limit)`: the key as the schema names it (`robot.wheelbase_m`, `spin.kp`).
pub const PROFILE_LIMITS: &[(&str, Limit)] = &[
    ("robot.wheelbase_m", METRES),
    ("robot.track_width_m", METRES),
    (
        "robot.max_speed_mps",
        Limit::above("the top speed", 0.0, 30.0, "m/s"),
    ),
    (
        "robot.max_angular_speed_radps",
        Limit::above("the top turn rate", 0.0, 200.0, "rad/s"),
    ),
    (
        "drivetrain.steer_ratio",
        Limit::above("a gear ratio", 0.0, 1000.0, ""),
    ),
    (
        "drivetrain.drive_ratio",
        Limit::above("a gear ratio", 0.0, 1000.0, ""),
    ),
    (
        "drivetrain.wheel_diameter_m",
        Limit::above("the wheel diameter", 0.0, 1.0, "m"),
    ),
    ("drivetrain.spin_kp", GAIN),
    ("spin.kp", GAIN),
    ("spin.ki", GAIN),
    ("spin.kd", GAIN),
    ("drive.kp", GAIN),
    ("drive.ki", GAIN),
    ("drive.kd", GAIN),
    ("drive.kv", GAIN),
];

/// A closed-loop gain (duty cycle per unit of error): 1000 is already a bang-bang controller.
const GAIN: Limit = Limit::closed("a gain", 0.0, 1000.0, "");

/// A module position's coordinate, metres from the robot's centre.
pub const POSITION_M: Limit = Limit::closed("a module position", -10.0, 10.0, "m");

/// The limit of a key, if it has one.
#[must_use]
pub fn of(key: &str) -> Option<&'static Limit> {
    PROFILE_LIMITS
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, l)| l)
}
