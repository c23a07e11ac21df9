//! The one seam procedures drive motors through: "a spin motor" and "a drive motor", whatever
//! the vendor. The [`Rig`](super::rig::Rig) holds one [`MotorFamily`] per role (the profile's
//! `drive_controller` and `spin_controller`) and every procedure talks to the rig's
//! vendor-neutral calls (`command_spin`, `spin_position`, `command_motor`, …); no procedure
//! names a vendor's frame or runtime call.
//!
//! Two families:
//! * [`SparkMotors`] — REV SPARK MAX / Flex over the wire: setpoint frames through the
//!   [`ArmGuard`] (refused while disarmed), readings from the status frames the rig hears
//!   (`STATUS_0` output, `STATUS_2` motor encoder), configuration by REV parameters
//!   (`configure::spark`), `Identify` to blink.
//! * [`TalonMotors`] — CTRE Talon FX through Phoenix 6 (`devices::ctre_phoenix::talonfx`): typed
//!   control requests through the guard (which alone feeds the enable), readings from the
//!   status signals (read as the rig pumps the bus), configuration through CTRE's serialisers
//!   (`configure::talonfx`).
//!
//! Where a feature exists on one vendor only, [`Capabilities`] says so, and a procedure asks the
//! capability, never the vendor.
//!
//! Units at the seam are the motor's own (what the profile's gains are written in): positions
//! in motor rotations, velocities in motor rpm, volts, amps; the sign is the motor's own unless
//! the family says it inverts in the device ([`MotorFamily::inverts_in_device`]); the rig
//! applies the profile's `spin_inverted` / `drive_inverted` otherwise.

use std::collections::BTreeMap;
use std::time::Duration;

use crate::devices::ctre_phoenix::talonfx::{Control, FeedbackSource, TalonFxStatus};
use crate::devices::rev::{SetpointKind, SparkMessage};
use crate::profile::{Encoder, Profile, SpinFeedback};

use super::configure::MotorRole;
use super::rig::{RigError, Telemetry};
use super::safety::{ArmGuard, SafetyError};

/// A request to one motor controller, in the motor's own terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotorRequest {
    /// Open-loop output, −1..1.
    Duty(f64),
    /// Open-loop volts.
    Voltage(f64),
    /// Closed-loop position on slot 0, motor rotations.
    Position(f64),
    /// Closed-loop velocity on slot 0, motor rpm.
    Velocity(f64),
}

/// One reading of a motor's encoder, motor's own sense.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorSample {
    /// Motor rotations.
    pub position_rot: f64,
    /// Motor rpm.
    pub velocity_rpm: f64,
    /// When it was taken, bus clock.
    pub at: Duration,
}

/// What a motor controller applies: volts (what `SysId` logs), amps, when (bus clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorOutput {
    pub volts: f64,
    pub amps: f64,
    pub at: Duration,
}

/// Features one vendor has and the other has not: procedures ask these, never the vendor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[allow(clippy::struct_excessive_bools)] // one flag per feature, by design
pub struct Capabilities {
    /// The controller hosts an absolute encoder on its own data port (SPARK duty-cycle or
    /// analog input).
    pub data_port_encoder: bool,
    /// The spin loop can close on the corner's CAN absolute encoder (Talon FX: remote or fused
    /// CANcoder, `spin_feedback`).
    pub closed_loop_on_absolute_encoder: bool,
    /// A loop on that encoder needs the device itself inverted (the encoder's direction does
    /// not follow the motor's), not the software inversion.
    pub hardware_inversion_required: bool,
    /// Fused rotor + CANcoder feedback (Phoenix Pro).
    pub fused_sensor: bool,
    /// A supply-side current limit beside the stator (motor) limit.
    pub supply_current_limit: bool,
    /// The device can be FRC-locked (Talon FX: it then obeys only a Driver Station's enable).
    pub frc_lock: bool,
    /// It can blink its LED on request (`identify`).
    pub blink: bool,
    /// Its status is heard on the tool's own bus as frames with a public layout (SPARK); else
    /// it is read through the vendor's runtime.
    pub status_on_wire: bool,
}

/// One vendor's motor controllers, as the rig drives and reads them.
pub trait MotorFamily: Send {
    /// What these are, for messages and reports (`SPARK`, `Talon FX`).
    fn vendor(&self) -> &'static str;

    /// The maker's name for them (`REV SPARK`, `CTRE Talon FX`).
    fn kind(&self) -> &'static str;

    /// What this family can do.
    fn capabilities(&self) -> Capabilities;

    /// Whether motor `id` applies the profile's inversion in the device (so the rig must not
    /// negate it again).
    fn inverts_in_device(&self, _id: u8) -> bool {
        false
    }

    /// Whether motor `id`'s position loop closes on the corner's absolute encoder (not on the
    /// motor's own encoder). Such a loop turns into positive feedback when the motor is inverted
    /// against that encoder (it runs away instead of holding), so a procedure judging an
    /// unknown motor's direction must move it open-loop.
    fn position_loop_on_absolute_encoder(&self, _id: u8) -> bool {
        false
    }

    /// Turns on the reports procedures read from `id` (its motor encoder; on a SPARK hosting
    /// `encoder` on its data port, that encoder too). Changes only what it reports.
    fn start_reports(
        &mut self,
        guard: &mut ArmGuard<'_>,
        id: u8,
        encoder: Option<Encoder>,
    ) -> Result<(), RigError>;

    /// Brings the readings of `ids` up to date at `now` (bus clock): a family read through a
    /// runtime reads here; a family heard on the wire has them from the telemetry already.
    fn refresh(&mut self, _guard: &mut ArmGuard<'_>, _ids: &[u8], _now: Duration) {}

    /// Sends a request (armed only).
    fn command(
        &mut self,
        guard: &mut ArmGuard<'_>,
        id: u8,
        request: MotorRequest,
    ) -> Result<(), RigError>;

    /// The latest encoder reading of `id`.
    fn sample(&self, telemetry: &Telemetry, id: u8) -> Option<MotorSample>;

    /// What `id` applies now.
    fn output(&self, telemetry: &Telemetry, id: u8) -> Option<MotorOutput>;

    /// Blinks `id`'s LED where it can ([`Capabilities::blink`]); returns what was done, in words.
    fn identify(&mut self, guard: &mut ArmGuard<'_>, id: u8) -> Result<String, RigError>;

    /// Whether `id` was heard at all (any frame, or a status read).
    fn heard(&self, telemetry: &Telemetry, id: u8) -> bool;

    /// Worst-case bits one request puts on the wire (for the drive screen's bus load).
    fn request_bits(&self) -> u64;
}

/// The family for a profile's controller kind and role.
#[must_use]
pub fn family_for(profile: &Profile, role: MotorRole) -> Box<dyn MotorFamily> {
    let dt = &profile.drivetrain;
    let controller = match role {
        MotorRole::Drive => dt.drive_controller,
        MotorRole::Spin => dt.spin_controller,
    };
    if controller.is_spark() {
        return Box::new(SparkMotors);
    }
    let mut scale = BTreeMap::new();
    let mut device_inverted = BTreeMap::new();
    for c in &profile.corners {
        // The configuration `configure` applies (`profile::talonfx`) says what the device's
        // mechanism is: one mechanism rotation is `RotorToSensorRatio × SensorToMechanismRatio`
        // motor rotations (the steer ratio for a spin loop on the CANcoder, whose mechanism is the
        // module; 1 on the rotor), and a loop on the CANcoder is inverted in the device itself.
        let (id, config) = match role {
            MotorRole::Drive => (
                c.drive_id,
                crate::profile::talonfx::drive_config(profile, c),
            ),
            MotorRole::Spin => (c.spin_id, crate::profile::talonfx::spin_config(profile, c)),
        };
        scale.insert(
            id,
            config.rotor_to_sensor_ratio * config.sensor_to_mechanism_ratio,
        );
        if config.feedback != FeedbackSource::Rotor {
            device_inverted.insert(id, true);
        }
    }
    Box::new(TalonMotors {
        scale,
        device_inverted,
        fused: dt.spin_feedback == SpinFeedback::FusedCancoder && role == MotorRole::Spin,
        status: BTreeMap::new(),
        failed: BTreeMap::new(),
    })
}

/// REV SPARK MAX / SPARK Flex over the wire (REV-Specs frames).
#[derive(Debug, Clone, Copy, Default)]
pub struct SparkMotors;

impl SparkMotors {
    fn send(guard: &mut ArmGuard<'_>, id: u8, m: &SparkMessage) -> Result<(), RigError> {
        let f = m
            .encode(id)
            .map_err(|e| RigError::Config(format!("SPARK {id}: {e}")))?;
        match crate::can::Bus::send(guard, &f) {
            Ok(()) | Err(crate::can::BusError::QueueFull { .. }) => Ok(()),
            Err(e) => Err(e.into()),
        }
    }
}

impl MotorFamily for SparkMotors {
    fn vendor(&self) -> &'static str {
        "SPARK"
    }

    fn kind(&self) -> &'static str {
        "REV SPARK"
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            data_port_encoder: true,
            blink: true,
            status_on_wire: true,
            ..Capabilities::default()
        }
    }

    fn start_reports(
        &mut self,
        guard: &mut ArmGuard<'_>,
        id: u8,
        encoder: Option<Encoder>,
    ) -> Result<(), RigError> {
        let frames: &[u8] = match encoder {
            Some(Encoder::SparkDutyCycle) => &[2, 5, 6],
            Some(Encoder::SparkAnalog) => &[2, 3],
            _ => &[2],
        };
        Self::send(guard, id, &SparkMessage::enable_statuses(frames))
    }

    fn command(
        &mut self,
        guard: &mut ArmGuard<'_>,
        id: u8,
        request: MotorRequest,
    ) -> Result<(), RigError> {
        let (kind, value) = match request {
            MotorRequest::Duty(x) => (SetpointKind::DutyCycle, x),
            MotorRequest::Voltage(v) => (SetpointKind::Voltage, v),
            MotorRequest::Position(p) => (SetpointKind::Position, p),
            MotorRequest::Velocity(rpm) => (SetpointKind::Velocity, rpm),
        };
        let f = SparkMessage::setpoint(kind, value as f32)
            .encode(id)
            .map_err(|e| RigError::Config(e.to_string()))?;
        // A full transmit queue (ENOBUFS) is the caller's to judge (the drive loop counts it).
        guard.command(&f)?;
        Ok(())
    }

    fn sample(&self, telemetry: &Telemetry, id: u8) -> Option<MotorSample> {
        telemetry
            .sparks
            .get(&id)
            .and_then(|s| s.status2)
            .map(|(e, at)| MotorSample {
                position_rot: f64::from(e.position),
                velocity_rpm: f64::from(e.velocity),
                at,
            })
    }

    fn output(&self, telemetry: &Telemetry, id: u8) -> Option<MotorOutput> {
        telemetry
            .sparks
            .get(&id)
            .and_then(|s| s.status0)
            .map(|(s0, at)| MotorOutput {
                volts: s0.applied_output * s0.voltage,
                amps: s0.current,
                at,
            })
    }

    fn identify(&mut self, guard: &mut ArmGuard<'_>, id: u8) -> Result<String, RigError> {
        Self::send(guard, id, &SparkMessage::Identify)?;
        Ok(format!("REV SPARK {id}: blinking its LED"))
    }

    fn heard(&self, telemetry: &Telemetry, id: u8) -> bool {
        telemetry.sparks.get(&id).is_some_and(|s| s.frames > 0)
    }

    fn request_bits(&self) -> u64 {
        SparkMessage::setpoint(SetpointKind::Velocity, 0.0)
            .encode(0)
            .map_or(EXTENDED_8_BITS, |f| {
                u64::from(crate::can::load::frame_bits(&f))
            })
    }
}

/// Worst-case bits of one 8-byte extended frame (80 + 10·8, `can::load`).
const EXTENDED_8_BITS: u64 = 160;

/// CTRE Talon FX through Phoenix 6 (the guard's backend). Positions and velocities are turned
/// from the Talon's mechanism rotations into motor rotations with each motor's `scale` (1 on
/// the rotor; the steer ratio for a spin loop on the CANcoder, whose mechanism is the module).
#[derive(Debug, Clone, Default)]
pub struct TalonMotors {
    scale: BTreeMap<u8, f64>,
    device_inverted: BTreeMap<u8, bool>,
    fused: bool,
    /// Latest status per ID, with its time on the bus clock.
    status: BTreeMap<u8, (TalonFxStatus, Duration)>,
    /// IDs whose last read failed, and when (bus clock): not asked again before
    /// [`TALON_RETRY`] (a Talon that was never heard makes Phoenix 6 wait its first-read
    /// timeout, which must not stall the loop that pumps the bus).
    failed: BTreeMap<u8, Duration>,
}

/// How long a Talon FX whose status read failed is left alone before it is asked again.
pub const TALON_RETRY: Duration = Duration::from_millis(500);

impl TalonMotors {
    fn scale(&self, id: u8) -> f64 {
        self.scale.get(&id).copied().unwrap_or(1.0)
    }
}

impl MotorFamily for TalonMotors {
    fn vendor(&self) -> &'static str {
        "Talon FX"
    }

    fn kind(&self) -> &'static str {
        "CTRE Talon FX"
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            closed_loop_on_absolute_encoder: true,
            hardware_inversion_required: !self.device_inverted.is_empty(),
            fused_sensor: self.fused,
            supply_current_limit: true,
            frc_lock: true,
            ..Capabilities::default()
        }
    }

    fn inverts_in_device(&self, id: u8) -> bool {
        self.device_inverted.get(&id).copied().unwrap_or(false)
    }

    /// `device_inverted` holds exactly the Talons whose feedback is the CANcoder (remote or
    /// fused): their `PositionVoltage` loop closes on it.
    fn position_loop_on_absolute_encoder(&self, id: u8) -> bool {
        self.device_inverted.contains_key(&id)
    }

    fn start_reports(
        &mut self,
        guard: &mut ArmGuard<'_>,
        id: u8,
        _encoder: Option<Encoder>,
    ) -> Result<(), RigError> {
        // Phoenix 6 publishes the status signals by itself (CTRE's default rates); the first
        // read waits for them. A Talon that cannot be read is the watch's to report.
        let now = crate::can::Bus::now(guard);
        self.refresh(guard, &[id], now);
        Ok(())
    }

    fn refresh(&mut self, guard: &mut ArmGuard<'_>, ids: &[u8], now: Duration) {
        let Some(mut port) = guard.talon_port() else {
            return;
        };
        for &id in ids {
            if self
                .failed
                .get(&id)
                .is_some_and(|&t| now.saturating_sub(t) < TALON_RETRY)
            {
                continue;
            }
            match port.status(id) {
                Ok(st) => {
                    self.failed.remove(&id);
                    // Stamped on the backend's clock: its age is measured there.
                    let age = port.now().saturating_sub(st.timestamp);
                    let at = now.saturating_sub(age);
                    if self.status.get(&id).is_none_or(|(_, t)| at >= *t) {
                        self.status.insert(id, (st, at));
                    }
                }
                Err(_) => {
                    self.failed.insert(id, now);
                }
            }
        }
    }

    fn command(
        &mut self,
        guard: &mut ArmGuard<'_>,
        id: u8,
        request: MotorRequest,
    ) -> Result<(), RigError> {
        let k = self.scale(id);
        let control = match request {
            MotorRequest::Duty(x) => Control::DutyCycle { output: x },
            MotorRequest::Voltage(v) => Control::Voltage { volts: v },
            MotorRequest::Position(p) => Control::PositionVoltage {
                position_rot: p / k,
                velocity_rps: 0.0,
                feedforward_v: 0.0,
            },
            MotorRequest::Velocity(rpm) => Control::VelocityVoltage {
                velocity_rps: rpm / 60.0 / k,
                acceleration_rps2: 0.0,
                feedforward_v: 0.0,
            },
        };
        control
            .validate()
            .map_err(|e| RigError::Config(format!("Talon FX {id}: {e}")))?;
        guard.talon_control(id, control).map_err(|e| match e {
            SafetyError::Talon(e) => RigError::Config(format!("Talon FX {id}: {e}")),
            e => e.into(),
        })
    }

    fn sample(&self, _telemetry: &Telemetry, id: u8) -> Option<MotorSample> {
        let k = self.scale(id);
        self.status.get(&id).map(|(st, at)| MotorSample {
            position_rot: st.position_rot * k,
            velocity_rpm: st.velocity_rps * k * 60.0,
            at: *at,
        })
    }

    fn output(&self, _telemetry: &Telemetry, id: u8) -> Option<MotorOutput> {
        self.status.get(&id).map(|(st, at)| MotorOutput {
            volts: st.motor_voltage_v,
            amps: st.stator_current_a,
            at: *at,
        })
    }

    fn identify(&mut self, guard: &mut ArmGuard<'_>, id: u8) -> Result<String, RigError> {
        let now = crate::can::Bus::now(guard);
        self.refresh(guard, &[id], now);
        Ok(format!(
            "Talon FX {id}: this tool has no blink request for a Talon FX (Tuner X's Blink is \
             the way); its status was read instead"
        ))
    }

    fn heard(&self, _telemetry: &Telemetry, id: u8) -> bool {
        self.status.contains_key(&id)
    }

    /// The runtime repeats each request as one control frame (its layout is not public;
    /// counted as a full 8-byte extended frame).
    fn request_bits(&self) -> u64 {
        EXTENDED_8_BITS
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_family_declares_what_only_it_has() {
        let s = SparkMotors.capabilities();
        assert!(s.data_port_encoder && s.blink && s.status_on_wire);
        assert!(!s.frc_lock && !s.closed_loop_on_absolute_encoder && !s.supply_current_limit);
        let t = TalonMotors::default().capabilities();
        assert!(t.frc_lock && t.closed_loop_on_absolute_encoder && t.supply_current_limit);
        assert!(!t.data_port_encoder && !t.blink && !t.status_on_wire);
    }
}
