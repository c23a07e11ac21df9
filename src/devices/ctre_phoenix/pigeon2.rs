//! CTRE Pigeon 2 (IMU) through a backend, like the CANcoders: CTRE's Phoenix 6 runtime
//! ([`super::phoenix::PhoenixBackend`]) for a real one or CTRE's simulated one.
//!
//! Facts from CTRE's `phoenix6` Python package (26.3.0; `../shared/reference/GYRO.md` §3):
//! * the yaw is signal SPN 949 (`PIGEON2_YAW`), degrees, **continuous** (±368640), and
//!   **counter-clockwise positive** ("The angle increases as the Pigeon 2 turns
//!   counterclockwise when looked at from the top. This follows the NWU axis convention",
//!   `hardware/pigeon2.py`), 100 Hz by default on CAN 2.0;
//! * the yaw rate is `ANGULAR_VELOCITY_Z_WORLD` (SPN 969), degrees per second;
//! * the mount pose is configs 934/935/936 (`MountPoseYaw/Pitch/Roll`, degrees, −360..360);
//! * the simulated device takes `SupplyVoltage`, `RawYaw` and `AngularVelocityZ` inputs
//!   (`sim/pigeon2_sim_state.py`).

use std::fmt;
use std::time::Duration;

use super::{CtreError, FirmwareVersion};

/// One yaw sample.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Pigeon2Reading {
    /// Yaw, degrees, counter-clockwise positive, continuous.
    pub yaw_deg: f64,
    /// Yaw rate (world frame), degrees per second, counter-clockwise positive.
    pub yaw_rate_dps: f64,
    /// When the yaw was received, on the backend's clock ([`Pigeon2Backend::now`]).
    pub timestamp: Duration,
}

/// The mount pose configured in the device (`MountPoseConfigs`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct MountPose {
    pub yaw_deg: f64,
    pub pitch_deg: f64,
    pub roll_deg: f64,
}

impl fmt::Display for MountPose {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "yaw {:.1}°, pitch {:.1}°, roll {:.1}°",
            self.yaw_deg, self.pitch_deg, self.roll_deg
        )
    }
}

/// The Pigeon 2's fault flags, by CTRE's names (`Fault_*` / `StickyFault_*` signals).
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize)]
pub struct Pigeon2Faults {
    /// Faults active now.
    pub active: Vec<&'static str>,
    /// Faults seen since the sticky faults were last cleared.
    pub sticky: Vec<&'static str>,
}

/// Each fault: CTRE's name, its signal and its sticky signal (`spns/spn_value.py`).
pub const FAULTS: [(&str, u32, u32); 13] = [
    ("Hardware", 10001, 10002),
    ("Undervoltage", 10010, 10011),
    ("BootDuringEnable", 10013, 10014),
    ("UnlicensedFeatureInUse", 10016, 10017),
    ("BootupAccelerometer", 10019, 10020),
    ("BootupGyroscope", 10022, 10023),
    ("BootupMagnetometer", 10025, 10026),
    ("BootIntoMotion", 10028, 10029),
    ("DataAcquiredLate", 10031, 10032),
    ("LoopTimeSlow", 10034, 10035),
    ("SaturatedMagnetometer", 10037, 10038),
    ("SaturatedAccelerometer", 10040, 10041),
    ("SaturatedGyroscope", 10043, 10044),
];

/// A Pigeon 2 backend, addressed by CAN device ID (0..=62) on the backend's bus. The contract of
/// [`super::CancoderBackend`] holds: calls block at most for the backend's timeout and say
/// [`CtreError::NotResponding`] rather than hang; nothing here writes the device except
/// [`Self::set_mount_pose`].
pub trait Pigeon2Backend: Send {
    /// A short name for messages.
    fn name(&self) -> &str;

    /// The backend's clock, the one [`Pigeon2Reading::timestamp`] is on.
    fn now(&self) -> Duration;

    /// The latest yaw and rate, without waiting (CTRE's `refresh()`); the first read of a
    /// device waits for its first sample.
    fn read(&mut self, id: u8) -> Result<Pigeon2Reading, CtreError>;

    /// The mount pose stored in the device.
    fn mount_pose(&mut self, id: u8) -> Result<MountPose, CtreError>;

    /// Writes the mount pose (and reads it back).
    fn set_mount_pose(&mut self, id: u8, pose: MountPose) -> Result<(), CtreError>;

    /// The firmware version.
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError>;

    /// Active and sticky faults.
    fn faults(&mut self, id: u8) -> Result<Pigeon2Faults, CtreError>;
}

/// Inputs of a simulated Pigeon 2 (CTRE's `Pigeon2SimState`).
pub trait Pigeon2SimInputs {
    /// `SupplyVoltage`, volts (CTRE promotes anything below 4 V to 4 V).
    fn set_supply_voltage(&mut self, id: u8, volts: f64) -> Result<(), CtreError>;

    /// `RawYaw`, degrees: the yaw the physics says, continuous; the device integrates it
    /// (so a `set_yaw` on the device is accounted for). Returns once the device has reported
    /// twice since (so a read after it sees the new yaw).
    fn set_raw_yaw(&mut self, id: u8, deg: f64) -> Result<(), CtreError>;

    /// `AngularVelocityZ`, degrees per second.
    fn set_angular_velocity_z(&mut self, id: u8, dps: f64) -> Result<(), CtreError>;

    /// `RawYaw` and `AngularVelocityZ` together, **without waiting** for the device to report
    /// them: as a chassis turns under a real Pigeon 2, its next frames carry it. (The default is
    /// the setters above; a backend whose setters wait overrides it.)
    fn feed_yaw(&mut self, id: u8, deg: f64, dps: f64) -> Result<(), CtreError> {
        self.set_angular_velocity_z(id, dps)?;
        self.set_raw_yaw(id, deg)
    }
}
