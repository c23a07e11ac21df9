//! The one table of ranges: every number the tool takes from a user, where it can be given, and
//! what is allowed. A flag and a file key for the same quantity share one entry, so a check plan
//! cannot ask for what the command line refuses. README "Input limits" shows [`ALL`]
//! (`tests/hostile_input.rs` checks the README matches it).
//!
//! The robot profile's own keys (ratios, gains, positions, current limits) are validated by the
//! profile's schema with the same rules (finite, in range, `file:line:col`); their ranges are in
//! [`crate::profile`]'s limits and listed in the README beside this table.

use super::Limit;

// --- probe, doctor, offsets, align --------------------------------------------------------

/// How long `probe` (and a check plan's probe) listens before asking.
pub const PROBE_LISTEN_S: Limit = Limit::above("the listen time", 0.0, 600.0, "s")
    .given_as(&["probe --listen", "plan [probe] listen_s"]);

/// How long `doctor` listens passively.
pub const DOCTOR_LISTEN_S: Limit =
    Limit::above("the listen time", 0.0, 60.0, "s").given_as(&["doctor --listen"]);

/// Absolute-encoder samples per corner.
pub const OFFSETS_SAMPLES: Limit = Limit::count("the samples per corner", 1, 100_000, "")
    .given_as(&["offsets --samples", "plan [offsets] samples"]);

/// How far from forward a wheel may point and still count as aligned.
pub const ALIGN_TOLERANCE_DEG: Limit = Limit::above("the tolerance", 0.0, 45.0, "°")
    .given_as(&["align --tolerance", "plan [offsets] tolerance_deg"]);

/// How long `align` holds the wheels at 0.
pub const ALIGN_HOLD_S: Limit =
    Limit::closed("the hold time", 0.0, 60.0, "s").given_as(&["align --hold"]);

// --- step -----------------------------------------------------------------------------------

/// A step target.
pub const STEP_ANGLE_DEG: Limit = Limit::closed("a step angle", -360.0, 360.0, "°")
    .given_as(&["step --sequence", "plan [step] sequence_deg"]);

/// How long each step is watched.
pub const STEP_TIME_S: Limit =
    Limit::above("the step time", 0.0, 10.0, "s").given_as(&["step --step-time"]);

/// The largest final error that passes (a threshold: never NaN).
pub const STEP_MAX_ERROR_DEG: Limit =
    Limit::above("the error threshold", 0.0, 180.0, "°").given_as(&["step --max-error"]);

/// The longest settling time that passes (a threshold: never NaN).
pub const STEP_MAX_SETTLING_S: Limit =
    Limit::above("the settling threshold", 0.0, 10.0, "s").given_as(&["step --max-settling"]);

// --- drive ----------------------------------------------------------------------------------

/// The control-loop rate (SPARKs time out after 100 ms without a heartbeat).
pub const DRIVE_RATE_HZ: Limit =
    Limit::closed("the loop rate", 20.0, 250.0, "Hz").given_as(&["drive --rate"]);

/// The fraction of the profile's top speed full stick asks for.
pub const DRIVE_MAX_SPEED: Limit =
    Limit::above("the speed fraction", 0.0, 1.0, "").given_as(&["drive --max-speed"]);

/// How long a headless command runs (a week at most).
pub const RUN_DURATION_S: Limit = Limit::above("the duration", 0.0, 604_800.0, "s").given_as(&[
    "drive --duration",
    "gyro --duration",
    "dump --duration",
    "sim --duration",
]);

/// A drive script line's time.
pub const SCRIPT_TIME_S: Limit =
    Limit::closed("a script time", 0.0, 86_400.0, "s").given_as(&["drive script: the time"]);

/// A stick value in a drive script.
pub const STICK: Limit =
    Limit::closed("a stick value", -1.0, 1.0, "").given_as(&["drive script: drive F L R"]);

// --- check plan (bench motion) --------------------------------------------------------------

/// The duty cycle of the plan's drive checks: a bench test.
pub const PLAN_DRIVE_DUTY: Limit =
    Limit::above("the drive duty", 0.0, 0.3, "").given_as(&["plan [drive] duty"]);

/// How long the plan's drive checks drive.
pub const PLAN_DRIVE_TIME_S: Limit =
    Limit::above("the drive time", 0.0, 5.0, "s").given_as(&["plan [drive] time_s"]);

// --- gyro -----------------------------------------------------------------------------------

/// A hand turn to check the gyro by (and at least 30° either way: `gyro` says so).
pub const GYRO_TURN_DEG: Limit =
    Limit::closed("the turn", -360.0, 360.0, "°").given_as(&["gyro --expect-turn"]);

/// How far the measured turn may be off.
pub const GYRO_TOLERANCE_DEG: Limit = Limit::above("the tolerance", 0.0, 90.0, "°")
    .open_max()
    .given_as(&["gyro --tolerance"]);

/// The navX update rate to ask for (GYRO.md §1.4: 4–200 Hz).
pub const NAVX_RATE_HZ: Limit =
    Limit::count("the navX rate", 4, 200, "Hz").given_as(&["gyro --navx-rate"]);

// --- characterize ---------------------------------------------------------------------------

/// The quasistatic ramp (`SysId`: 1 V/s).
pub const CHAR_RAMP_V_S: Limit =
    Limit::above("the ramp rate", 0.0, 6.0, "V/s").given_as(&["characterize --ramp"]);

/// The dynamic step (`SysId`: 7 V; never more than the battery).
pub const CHAR_STEP_V: Limit =
    Limit::above("the step voltage", 0.0, 12.0, "V").given_as(&["characterize --step"]);

/// How long a quasistatic test may run (`SysId`'s timeout: 10 s).
pub const CHAR_QUASISTATIC_S: Limit =
    Limit::above("the test time", 0.0, 30.0, "s").given_as(&["characterize --quasistatic-time"]);

/// How long a dynamic test may run.
pub const CHAR_DYNAMIC_S: Limit =
    Limit::above("the test time", 0.0, 10.0, "s").given_as(&["characterize --dynamic-time"]);

/// The travel bound of a test: module turns (steer) or metres (drive).
pub const CHAR_MAX_TRAVEL: Limit =
    Limit::above("the travel bound", 0.0, 1000.0, "").given_as(&["characterize --max-travel"]);

/// The wheel-radius spin's top rate (`AdvantageKit`: 0.25 rad/s).
pub const CHAR_SPIN_RATE_RADPS: Limit = Limit::above("the rotation rate", 0.0, 3.0, "rad/s")
    .given_as(&["characterize wheel-radius --max-rate"]);

/// The wheel-radius spin's ramp (`AdvantageKit`: 0.05 rad/s²).
pub const CHAR_SPIN_RAMP: Limit =
    Limit::above("the ramp", 0.0, 3.0, "rad/s²").given_as(&["characterize wheel-radius --ramp"]);

/// Turns to measure (at least one: 6328's rule).
pub const CHAR_TURNS: Limit =
    Limit::closed("the turns", 1.0, 20.0, "").given_as(&["characterize wheel-radius --turns"]);

// --- scenario -------------------------------------------------------------------------------

/// The wheels' true radius.
pub const SCENARIO_WHEEL_RADIUS_M: Limit =
    Limit::above("the wheel radius", 0.0, 0.2, "m").given_as(&["scenario [truth] wheel_radius_m"]);

/// A motor's friction as a voltage (kS).
pub const SCENARIO_FRICTION_V: Limit = Limit::closed("the friction", 0.0, 6.0, "V")
    .given_as(&["scenario [truth] steer_friction_v, drive_friction_v"]);

/// An inertia a motor turns.
pub const SCENARIO_INERTIA_KG_M2: Limit = Limit::above("the inertia", 0.0, 1.0, "kg·m²")
    .given_as(&["scenario [truth] steer_inertia_kg_m2, drive_inertia_kg_m2"]);

/// A written true offset (folded into `[0, 1)`).
pub const SCENARIO_OFFSET_ROT: Limit = Limit::closed("a true offset", -1.0, 1.0, "rotations")
    .given_as(&["scenario [true_offset_rotations]"]);

/// An encoder's noise.
pub const SCENARIO_SIGMA_DEG: Limit =
    Limit::above("the noise", 0.0, 180.0, "°").given_as(&["scenario noisy_encoder sigma_deg"]);

/// A slipping magnet's drift.
pub const SCENARIO_DRIFT_DEG_S: Limit = Limit::closed("the drift", -3600.0, 3600.0, "°/s")
    .not_zero()
    .given_as(&["scenario slipping_magnet drift_deg_per_s"]);

/// A fault's delay or length in milliseconds (a day at most).
pub const SCENARIO_MS: Limit =
    Limit::count("a fault time", 0, 86_400_000, "ms").given_as(&["scenario after_ms, ms"]);

/// A fraction of packets.
pub const SCENARIO_FRACTION: Limit =
    Limit::above("the fraction", 0.0, 1.0, "").given_as(&["scenario navx_corrupt fraction"]);

// --- kinematics (the math inspector) -------------------------------------------------------

/// A chassis or wheel speed.
pub const KIN_SPEED_MPS: Limit = Limit::closed("a speed", -100.0, 100.0, "m/s")
    .given_as(&["kinematics --vx, --vy", "kinematics fk --state SPEED"]);

/// A top speed to desaturate to.
pub const KIN_MAX_SPEED_MPS: Limit =
    Limit::above("the top speed", 0.0, 100.0, "m/s").given_as(&["kinematics --max-speed-mps"]);

/// A rotation rate.
pub const KIN_OMEGA_RADPS: Limit =
    Limit::closed("a rotation rate", -1000.0, 1000.0, "rad/s").given_as(&["kinematics --omega"]);

/// A heading or wheel angle.
pub const KIN_ANGLE_DEG: Limit = Limit::closed("an angle", -3600.0, 3600.0, "°")
    .given_as(&["kinematics --heading-deg", "kinematics fk --state DEG"]);

/// A loop period for skew correction.
pub const KIN_DT_S: Limit =
    Limit::above("the loop period", 0.0, 1.0, "s").given_as(&["kinematics --discretize"]);

/// A position on the robot, metres from its centre.
pub const KIN_POSITION_M: Limit = Limit::closed("a position", -10.0, 10.0, "m")
    .given_as(&["kinematics --module X,Y", "kinematics --cor X,Y"]);

/// Every limit, in the README's order.
pub const ALL: &[&Limit] = &[
    &PROBE_LISTEN_S,
    &DOCTOR_LISTEN_S,
    &OFFSETS_SAMPLES,
    &ALIGN_TOLERANCE_DEG,
    &ALIGN_HOLD_S,
    &STEP_ANGLE_DEG,
    &STEP_TIME_S,
    &STEP_MAX_ERROR_DEG,
    &STEP_MAX_SETTLING_S,
    &DRIVE_RATE_HZ,
    &DRIVE_MAX_SPEED,
    &RUN_DURATION_S,
    &SCRIPT_TIME_S,
    &STICK,
    &PLAN_DRIVE_DUTY,
    &PLAN_DRIVE_TIME_S,
    &GYRO_TURN_DEG,
    &GYRO_TOLERANCE_DEG,
    &NAVX_RATE_HZ,
    &CHAR_RAMP_V_S,
    &CHAR_STEP_V,
    &CHAR_QUASISTATIC_S,
    &CHAR_DYNAMIC_S,
    &CHAR_MAX_TRAVEL,
    &CHAR_SPIN_RATE_RADPS,
    &CHAR_SPIN_RAMP,
    &CHAR_TURNS,
    &SCENARIO_OFFSET_ROT,
    &SCENARIO_SIGMA_DEG,
    &SCENARIO_DRIFT_DEG_S,
    &SCENARIO_MS,
    &SCENARIO_FRACTION,
    &SCENARIO_WHEEL_RADIUS_M,
    &SCENARIO_FRICTION_V,
    &SCENARIO_INERTIA_KG_M2,
    &KIN_SPEED_MPS,
    &KIN_MAX_SPEED_MPS,
    &KIN_OMEGA_RADPS,
    &KIN_ANGLE_DEG,
    &KIN_DT_S,
    &KIN_POSITION_M,
];

/// The table as Markdown rows (`| where | range |`), as the README shows it.
#[must_use]
pub fn markdown() -> String {
    use std::fmt::Write as _;
    let mut out = String::from("| given as | allowed |\n|---|---|\n");
    for l in ALL {
        let _ = writeln!(
            out,
            "| {} | {} |",
            l.inputs
                .iter()
                .map(|i| format!("`{i}`"))
                .collect::<Vec<_>>()
                .join(", "),
            l.range_text()
        );
    }
    out
}
