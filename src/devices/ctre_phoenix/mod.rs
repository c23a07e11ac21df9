//! CTRE CANcoders (absolute encoders), the Pigeon 2 (IMU, [`pigeon2`]) and the Talon FX (motor
//! controller, [`talonfx`]) through abstract backends.
//!
//! CTRE publishes no frame spec for Phoenix 6 devices (PROTOCOLS.md §3.1), so a CANcoder is read
//! through a *backend* rather than decoded from raw CAN:
//!
//! - [`phoenix`]: CTRE's own Phoenix 6 runtime, loaded at run time with `libloading` (the hardware
//!   libraries for real CANcoders on a SocketCAN interface, or CTRE's simulation libraries, which
//!   the integration tests use as the oracle).
//! - the project simulator's in-process CANcoder (in `src/sim/`), which implements the same
//!   [`CancoderBackend`] trait with [`model`]'s pure functions.
//!
//! Bring-up procedures (`offsets`, `step`, `probe`, `check`) take a `&mut dyn CancoderBackend` and
//! never know which one they hold.
//!
//! Units: CANcoder quantities stay in CTRE's units here — rotations and rotations per second —
//! because `MagnetOffset` and the discontinuity point are configured in rotations and must round-trip
//! exactly. Callers convert to radians at the boundary (`rotations * TAU`).

pub mod model;
pub mod phoenix;
pub mod pigeon2;
pub mod talonfx;

use std::fmt;
use std::time::Duration;

/// The device names in messages.
pub const CANCODER: &str = "CANcoder";
pub const PIGEON2: &str = "Pigeon 2";
pub const TALONFX: &str = "Talon FX";

/// The largest CANcoder (and any CTRE device) ID: CAN device numbers are 0..=62 (63 is broadcast).
pub const MAX_DEVICE_ID: u8 = 62;

/// Magnet health as the CANcoder measures it (CTRE `MagnetHealthValue`).
///
/// CTRE docs (`hardware-reference/cancoder`): red = magnet field out of range (below 25 mT or
/// above 135 mT); orange = reduced accuracy (25–45 mT or 75–135 mT); green = in range. Invalid = the
/// accuracy cannot be determined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MagnetHealth {
    /// Ideal field strength.
    Green,
    /// Adequate, with reduced accuracy.
    Orange,
    /// Magnet too close or too far: the position is not trustworthy.
    Red,
    /// The accuracy cannot be determined.
    Invalid,
}

impl MagnetHealth {
    /// Decodes CTRE's `MagnetHealthValue` integer (Invalid 0, Red 1, Orange 2, Green 3).
    /// Unknown values are reported as [`MagnetHealth::Invalid`].
    #[must_use]
    pub fn from_ctre(value: i64) -> Self {
        match value {
            1 => Self::Red,
            2 => Self::Orange,
            3 => Self::Green,
            _ => Self::Invalid,
        }
    }

    /// CTRE's `MagnetHealthValue` integer.
    #[must_use]
    pub fn to_ctre(self) -> i64 {
        match self {
            Self::Invalid => 0,
            Self::Red => 1,
            Self::Orange => 2,
            Self::Green => 3,
        }
    }

    /// Whether the position can be trusted for setting offsets (green or orange).
    #[must_use]
    pub fn is_usable(self) -> bool {
        matches!(self, Self::Green | Self::Orange)
    }
}

impl fmt::Display for MagnetHealth {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Green => "green",
            Self::Orange => "orange",
            Self::Red => "red",
            Self::Invalid => "invalid",
        })
    }
}

/// Which rotation of the magnet reads as positive, "as seen facing the LED side of the CANcoder"
/// (CTRE `SensorDirectionValue`, `MagnetSensorConfigs` docs).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum SensorDirection {
    /// CTRE's default (value 0).
    #[default]
    #[serde(rename = "counter_clockwise_positive")]
    CounterClockwisePositive,
    /// Value 1.
    #[serde(rename = "clockwise_positive")]
    ClockwisePositive,
}

impl SensorDirection {
    /// Decodes CTRE's `SensorDirectionValue` integer (0 CCW+, 1 CW+).
    #[must_use]
    pub fn from_ctre(value: i64) -> Option<Self> {
        match value {
            0 => Some(Self::CounterClockwisePositive),
            1 => Some(Self::ClockwisePositive),
            _ => None,
        }
    }

    /// CTRE's `SensorDirectionValue` integer.
    #[must_use]
    pub fn to_ctre(self) -> i64 {
        match self {
            Self::CounterClockwisePositive => 0,
            Self::ClockwisePositive => 1,
        }
    }
}

impl fmt::Display for SensorDirection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::CounterClockwisePositive => "CounterClockwise_Positive",
            Self::ClockwisePositive => "Clockwise_Positive",
        })
    }
}

/// A CANcoder's device-resident magnet-sensor configuration (CTRE `MagnetSensorConfigs`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MagnetConfig {
    /// `MagnetSensor.MagnetOffset`, rotations in [−1, 1]; **added** to the position (CTRE docs).
    pub magnet_offset_rotations: f64,
    /// `MagnetSensor.SensorDirection`.
    pub sensor_direction: SensorDirection,
    /// `MagnetSensor.AbsoluteSensorDiscontinuityPoint`, rotations in [0, 1]: the absolute position
    /// is kept in `[x − 1, x)`.
    pub discontinuity_point_rotations: f64,
}

impl MagnetConfig {
    /// CTRE's factory defaults: offset 0, counter-clockwise positive, discontinuity point 0.5
    /// (signed output, [−0.5, 0.5)) — the defaults of CTRE's `MagnetSensorConfigs` (phoenix6 26.3.0).
    pub const FACTORY_DEFAULT: Self = Self {
        magnet_offset_rotations: 0.0,
        sensor_direction: SensorDirection::CounterClockwisePositive,
        discontinuity_point_rotations: 0.5,
    };

    /// Checks the ranges CTRE accepts (offset in [−1, 1], discontinuity point in [0, 1], both
    /// finite), so a bad value is refused before anything is written to a device.
    pub fn validate(&self) -> Result<(), CtreError> {
        if !self.magnet_offset_rotations.is_finite()
            || !(-1.0..=1.0).contains(&self.magnet_offset_rotations)
        {
            return Err(CtreError::InvalidConfig(format!(
                "MagnetOffset {} rotations is outside CTRE's range [-1, 1]",
                self.magnet_offset_rotations
            )));
        }
        if !self.discontinuity_point_rotations.is_finite()
            || !(0.0..=1.0).contains(&self.discontinuity_point_rotations)
        {
            return Err(CtreError::InvalidConfig(format!(
                "AbsoluteSensorDiscontinuityPoint {} rotations is outside CTRE's range [0, 1]",
                self.discontinuity_point_rotations
            )));
        }
        Ok(())
    }
}

impl Default for MagnetConfig {
    fn default() -> Self {
        Self::FACTORY_DEFAULT
    }
}

/// One sample of a CANcoder's signals.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CancoderReading {
    /// `AbsolutePosition`: rotations, after `MagnetOffset`, `SensorDirection` and the discontinuity
    /// point, in `[x − 1, x)`; 1/4096-rotation resolution (see [`model`]).
    pub absolute_position_rotations: f64,
    /// `Velocity`: rotations per second, signed by `SensorDirection`.
    pub velocity_rps: f64,
    /// `MagnetHealth`.
    pub magnet_health: MagnetHealth,
    /// When the position sample was taken, on the backend's clock ([`CancoderBackend::now`]).
    pub timestamp: Duration,
}

/// A CTRE firmware version (`VersionMajor.VersionMinor.VersionBugfix.VersionBuild`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct FirmwareVersion {
    pub major: u8,
    pub minor: u8,
    pub bugfix: u8,
    pub build: u8,
}

impl FirmwareVersion {
    /// Decodes CTRE's packed `Version` signal: major in bits 31:24, minor 23:16, bugfix 15:8,
    /// build 7:0 (the four `Version*` signals are its bytes).
    #[must_use]
    pub fn from_packed(v: u32) -> Self {
        let [major, minor, bugfix, build] = v.to_be_bytes();
        Self {
            major,
            minor,
            bugfix,
            build,
        }
    }

    /// The packed form.
    #[must_use]
    pub fn packed(self) -> u32 {
        u32::from_be_bytes([self.major, self.minor, self.bugfix, self.build])
    }
}

impl fmt::Display for FirmwareVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{}.{}.{}",
            self.major, self.minor, self.bugfix, self.build
        )
    }
}

/// What can go wrong reading or configuring a CANcoder.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CtreError {
    /// CTRE's Phoenix 6 runtime could not be found or loaded. The message says what to install and
    /// how to point at it; every other feature of the tool keeps working.
    #[error("{0}")]
    RuntimeUnavailable(String),
    /// The device ID is not a CTRE CAN ID (0..=62).
    #[error("CTRE device ID {0} is out of range (CTRE device IDs are 0..=62)")]
    InvalidId(u8),
    /// No device with this ID answered in time.
    #[error(
        "{device} {id} on {bus}: no response ({detail}); check its CAN ID in Tuner X, wiring, power and termination"
    )]
    NotResponding {
        /// [`CANCODER`] or [`PIGEON2`].
        device: &'static str,
        id: u8,
        bus: String,
        detail: String,
    },
    /// A configuration value is out of CTRE's accepted range; nothing was written.
    #[error("invalid CANcoder configuration: {0}")]
    InvalidConfig(String),
    /// The Phoenix runtime returned an error status.
    #[error("{device} {id} on {bus}: Phoenix 6 error {code} ({name}) while {action}")]
    Phoenix {
        device: &'static str,
        id: u8,
        bus: String,
        code: i32,
        name: String,
        action: String,
    },
    /// A configuration write appeared to succeed but reading it back gave something else.
    #[error("CANcoder {id} on {bus}: wrote {wrote} but read back {read}")]
    VerifyFailed {
        id: u8,
        bus: String,
        wrote: String,
        read: String,
    },
    /// The backend does not offer this operation (e.g. setting sim inputs on real hardware).
    #[error("{0}")]
    Unsupported(String),
    /// A device's configuration, read back after a write, is not what was written.
    #[error("{device} {id} on {bus}: configuration not taken: {differences}")]
    NotTaken {
        device: &'static str,
        id: u8,
        bus: String,
        differences: String,
    },
}

/// An absolute-encoder backend for CTRE CANcoders, addressed by CAN device ID (0..=62) on the
/// backend's one bus.
///
/// Implemented by [`phoenix::PhoenixBackend`] (CTRE's runtime: real CANcoders, or CTRE's simulated
/// ones) and by the project simulator's in-process CANcoder. Implementations must follow CTRE's
/// semantics exactly (see [`model`]), so a procedure behaves the same on either.
///
/// Contract:
/// - Methods block at most for the backend's own timeout (the Phoenix backend: a few hundred ms
///   per call) and return [`CtreError::NotResponding`] rather than hang.
/// - `read` never changes the device. Only `write_config` / `write_magnet_offset` write, and they
///   write the device's persistent configuration (CTRE configs are saved on the device).
/// - After a successful write, `config` returns the written values (a backend verifies this
///   itself and reports [`CtreError::VerifyFailed`] otherwise).
pub trait CancoderBackend: Send {
    /// A short name for messages: `phoenix6 (can0)`, `phoenix6 simulation`, `sim`.
    fn name(&self) -> &str;

    /// The backend's monotonic clock, the one [`CancoderReading::timestamp`] is on; callers use it
    /// to tell how old a reading is.
    fn now(&self) -> Duration;

    /// Absolute position, velocity and magnet health of CANcoder `id`.
    fn read(&mut self, id: u8) -> Result<CancoderReading, CtreError>;

    /// The device-resident magnet configuration of CANcoder `id` (read from the device, not a
    /// cached copy), e.g. for `probe` to compare `MagnetOffset` with the profile.
    fn config(&mut self, id: u8) -> Result<MagnetConfig, CtreError>;

    /// Writes the whole magnet configuration (validated first; nothing is written if invalid) and
    /// verifies it by reading it back.
    fn write_config(&mut self, id: u8, config: &MagnetConfig) -> Result<(), CtreError>;

    /// Writes only `MagnetOffset` (rotations in [−1, 1]), leaving `SensorDirection` and the
    /// discontinuity point as they are, and verifies it by reading it back. This is what
    /// `offsets --write-device` uses.
    fn write_magnet_offset(&mut self, id: u8, offset_rotations: f64) -> Result<(), CtreError> {
        let mut config = self.config(id)?;
        config.magnet_offset_rotations = offset_rotations;
        self.write_config(id, &config)
    }

    /// The CANcoder's firmware version, for `probe`.
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError>;
}

/// Inputs of a simulated CANcoder: what the physics (or a test) sets. Implemented by the Phoenix
/// backend when it runs on CTRE's simulation libraries, and by the project simulator, so the same
/// tests can run against both.
pub trait CancoderSimInputs {
    /// Sets the magnet's raw position in rotations, **as seen by the sensor before** `MagnetOffset`,
    /// `SensorDirection` and the discontinuity point are applied (CTRE `CANcoderSimState.
    /// set_raw_position`; CTRE's sim state is counter-clockwise positive from the LED side
    /// regardless of `SensorDirection`).
    fn set_raw_position(&mut self, id: u8, rotations: f64) -> Result<(), CtreError>;

    /// Sets the raw velocity in rotations per second (same convention as the raw position).
    fn set_raw_velocity(&mut self, id: u8, rps: f64) -> Result<(), CtreError>;

    /// Sets the reported magnet health.
    fn set_magnet_health(&mut self, id: u8, health: MagnetHealth) -> Result<(), CtreError>;

    /// The raw position and velocity together, **without waiting** for the device to report
    /// them: as a magnet turns under a real CANcoder, its next frames carry it. (The default is
    /// the setters above; a backend whose setters wait overrides it.)
    fn feed_raw(&mut self, id: u8, rotations: f64, rps: f64) -> Result<(), CtreError> {
        self.set_raw_position(id, rotations)?;
        self.set_raw_velocity(id, rps)
    }
}

/// Checks a CTRE device ID.
pub fn check_id(id: u8) -> Result<(), CtreError> {
    if id > MAX_DEVICE_ID {
        Err(CtreError::InvalidId(id))
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magnet_health_round_trips_ctre_values() {
        for h in [
            MagnetHealth::Green,
            MagnetHealth::Orange,
            MagnetHealth::Red,
            MagnetHealth::Invalid,
        ] {
            assert_eq!(MagnetHealth::from_ctre(h.to_ctre()), h);
        }
        assert_eq!(MagnetHealth::from_ctre(7), MagnetHealth::Invalid);
        assert!(MagnetHealth::Orange.is_usable());
        assert!(!MagnetHealth::Red.is_usable());
    }

    #[test]
    fn sensor_direction_ctre_values() {
        assert_eq!(
            SensorDirection::from_ctre(0),
            Some(SensorDirection::CounterClockwisePositive)
        );
        assert_eq!(
            SensorDirection::from_ctre(1),
            Some(SensorDirection::ClockwisePositive)
        );
        assert_eq!(SensorDirection::from_ctre(2), None);
        assert_eq!(
            SensorDirection::ClockwisePositive.to_string(),
            "Clockwise_Positive"
        );
    }

    #[test]
    fn firmware_version_unpacks_bytes_major_first() {
        let v = FirmwareVersion::from_packed(0x1A_05_01_02);
        assert_eq!(
            v,
            FirmwareVersion {
                major: 26,
                minor: 5,
                bugfix: 1,
                build: 2
            }
        );
        assert_eq!(v.to_string(), "26.5.1.2");
        assert_eq!(v.packed(), 0x1A_05_01_02);
    }

    #[test]
    fn config_validation_refuses_out_of_range_values() {
        assert!(MagnetConfig::FACTORY_DEFAULT.validate().is_ok());
        let mut c = MagnetConfig::FACTORY_DEFAULT;
        c.magnet_offset_rotations = 1.0001;
        assert!(matches!(c.validate(), Err(CtreError::InvalidConfig(_))));
        c.magnet_offset_rotations = f64::NAN;
        assert!(c.validate().is_err());
        c.magnet_offset_rotations = -1.0;
        assert!(c.validate().is_ok());
        c.discontinuity_point_rotations = -0.1;
        assert!(c.validate().is_err());
        c.discontinuity_point_rotations = 1.0;
        assert!(c.validate().is_ok());
    }

    #[test]
    fn ids_above_62_are_refused() {
        assert!(check_id(0).is_ok());
        assert!(check_id(62).is_ok());
        assert_eq!(check_id(63), Err(CtreError::InvalidId(63)));
    }
}
