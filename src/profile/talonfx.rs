//! What the tool will set on a Talon FX: the profile's `[spin]` / `[drive]` wants (in the
//! motor's own terms, like a SPARK's) translated into a Phoenix 6 [`TalonFxConfig`], the Talon
//! FX counterpart of `bringup::configure::spark`'s SPARK parameters. Pure arithmetic: nothing
//! here talks to a device.
//!
//! The translation, and why:
//! * **gains**: the profile's gains output duty cycle (−1..1); a Talon's `PositionVoltage` /
//!   `VelocityVoltage` loops output volts (TALONFX.md §1(b)), so every gain is multiplied by the
//!   reference voltage: `voltage_compensation_v` when set, else 12 V (a full battery's nominal).
//!   A spin loop on the rotor works in motor rotations, as a SPARK's does; a spin loop on the
//!   CANcoder (`spin_feedback = "remote-cancoder" | "fused-cancoder"`) works in module
//!   rotations, one of which is `steer_ratio` motor rotations, so its gains are multiplied by
//!   the steer ratio as well (same output for the same physical error);
//! * **ratios**: `SensorToMechanismRatio` 1 (mechanism = the sensor: motor rotations for the
//!   rotor, module rotations for the CANcoder); `RotorToSensorRatio` = the steer ratio for a
//!   CANcoder loop (CTRE's swerve API does the same, TALONFX.md §4), else 1;
//! * **inversion**: in software, as for a SPARK (the rig negates `spin_inverted` /
//!   `drive_inverted` motors' setpoints and readings), so `Inverted` = counter-clockwise
//!   positive — except for a spin loop on the CANcoder: the CANcoder's direction does not follow
//!   the motor's, so the device itself must turn the module counter-clockwise for positive
//!   output (the CANcoder reads counter-clockwise positive), i.e. `Inverted` = clockwise
//!   positive exactly when the module is `spin_inverted`. The tool's math then needs no
//!   negation for that motor;
//! * **continuous wrap off**: the tool's Step-3 spin control chooses the short way round itself
//!   (the SPARK's `PositionPidWrapEnable` is off for the same reason);
//! * **current limits**: stator = `current_limit_a`, supply = `supply_current_limit_a`, both
//!   enabled; **neutral mode** = `idle_mode`; **peak voltage** = `voltage_compensation_v` when
//!   set, else Phoenix 6's factory ±16 V.

use crate::devices::ctre_phoenix::talonfx::{FeedbackSource, Slot0, TalonFxConfig};

use super::model::{Corner, Encoder, IdleMode, MotorSettings, Profile, SpinFeedback};

/// Volts a duty cycle of 1 means when voltage compensation is off.
pub const NOMINAL_V: f64 = 12.0;

fn reference_v(m: &MotorSettings) -> f64 {
    if m.voltage_compensation_v > 0.0 {
        m.voltage_compensation_v
    } else {
        NOMINAL_V
    }
}

fn common(m: &MotorSettings, gain_scale: f64) -> TalonFxConfig {
    let v = reference_v(m) * gain_scale;
    TalonFxConfig {
        clockwise_positive: false,
        brake: m.idle_mode == IdleMode::Brake,
        slot0: Slot0 {
            kp: m.kp * v,
            ki: m.ki * v,
            kd: m.kd * v,
            ks: 0.0,
            kv: m.kv * v,
            ka: 0.0,
        },
        stator_current_limit_a: Some(f64::from(m.current_limit_a)),
        supply_current_limit_a: m.supply_current_limit_a.map(f64::from),
        peak_voltage_v: if m.voltage_compensation_v > 0.0 {
            m.voltage_compensation_v
        } else {
            16.0
        },
        feedback: FeedbackSource::Rotor,
        sensor_to_mechanism_ratio: 1.0,
        rotor_to_sensor_ratio: 1.0,
        continuous_wrap: false,
    }
}

/// The configuration of `corner`'s spin Talon FX.
#[must_use]
pub fn spin_config(p: &Profile, corner: &Corner) -> TalonFxConfig {
    let fb = p.drivetrain.spin_feedback;
    let cancoder = match corner.encoder {
        Encoder::Cancoder { id } if fb.uses_cancoder() => Some(id),
        _ => None,
    };
    match cancoder {
        None => common(&p.spin, 1.0),
        Some(id) => TalonFxConfig {
            clockwise_positive: corner.calibration.spin_inverted,
            feedback: if fb == SpinFeedback::FusedCancoder {
                FeedbackSource::FusedCancoder { id }
            } else {
                FeedbackSource::RemoteCancoder { id }
            },
            rotor_to_sensor_ratio: p.drivetrain.steer_ratio,
            ..common(&p.spin, p.drivetrain.steer_ratio)
        },
    }
}

/// The configuration of `corner`'s drive Talon FX (velocity loop on the rotor, in motor
/// rotations per second).
#[must_use]
pub fn drive_config(p: &Profile, _corner: &Corner) -> TalonFxConfig {
    common(&p.drive, 1.0)
}
