//! REV SPARK MAX / SPARK Flex over CAN, firmware 25+ (REV-Specs `spark-frames-2.0.0-dev.11`).
//!
//! One enum, [`SparkMessage`], covers every frame of REV's spec in both directions: the tool
//! encodes setpoints and commands and decodes statuses and responses; the simulator does the
//! reverse with the same two functions ([`decode`] and [`SparkMessage::encode`]).
//!
//! Firmware 24 and older speak a different ("legacy") frame set (PROTOCOLS.md §2.3). Those
//! frames are recognised and reported as [`SparkMessage::Legacy`] so that a probe can say
//! "update this SPARK's firmware"; their payloads are not decoded, because PROTOCOLS.md rates
//! their layouts only M. The one legacy-ID frame REV's own spec defines, `LEGACY_STATUS_0`, is
//! decoded per that spec (rated H).
//!
//! Acceptance rules, applied the same way to every frame:
//! * the ID must be an extended ID with device type 2 and manufacturer 5;
//! * a data frame must carry at least the spec's DLC (extra trailing bytes are ignored: some host
//!   libraries pad every frame to 8 bytes);
//! * for the frames REV reads with a remote request (`GET_FIRMWARE_VERSION`, the parameter reads
//!   and type queries, temperatures, motor interface), a remote frame or an empty data frame is
//!   the request and a data frame of the spec's length is the reply;
//! * magic numbers and `DATA_TYPE` bytes must hold the value REV specifies.

pub mod params;
pub mod spec;

use std::fmt;

use crate::can::{Frame, FrcId};
use crate::devices::error::{DecodeError, DecodeProblem, EncodeError};
use crate::devices::signal::{FrameSpec, Payload, PayloadWriter, SignalValue, Value};

pub use params::{
    Access, ControlType, DutyCycleMode, IdleMode, MotorType, ParamError, ParamValue, Parameter,
    ParameterType, Sensor, VoltageCompMode,
};
use spec::api;

/// Which closed-loop or open-loop mode a setpoint frame selects (sending one selects it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SetpointKind {
    /// RPM by default (× Velocity Conversion Factor).
    Velocity,
    /// −1…1.
    DutyCycle,
    SmartVelocity,
    /// Rotations by default (× Position Conversion Factor).
    Position,
    /// Volts.
    Voltage,
    /// Amps.
    Current,
    SmartMotion,
    MaxMotionPosition,
    MaxMotionVelocity,
}

impl SetpointKind {
    pub const ALL: [SetpointKind; 9] = [
        Self::Velocity,
        Self::DutyCycle,
        Self::SmartVelocity,
        Self::Position,
        Self::Voltage,
        Self::Current,
        Self::SmartMotion,
        Self::MaxMotionPosition,
        Self::MaxMotionVelocity,
    ];

    #[must_use]
    pub const fn spec(self) -> &'static FrameSpec {
        match self {
            Self::Velocity => &spec::VELOCITY_SETPOINT,
            Self::DutyCycle => &spec::DUTY_CYCLE_SETPOINT,
            Self::SmartVelocity => &spec::SMART_VELOCITY_SETPOINT,
            Self::Position => &spec::POSITION_SETPOINT,
            Self::Voltage => &spec::VOLTAGE_SETPOINT,
            Self::Current => &spec::CURRENT_SETPOINT,
            Self::SmartMotion => &spec::SMART_MOTION_SETPOINT,
            Self::MaxMotionPosition => &spec::MAXMOTION_POSITION_SETPOINT,
            Self::MaxMotionVelocity => &spec::MAXMOTION_VELOCITY_SETPOINT,
        }
    }

    const fn from_api(a: u16) -> Option<Self> {
        Some(match a {
            api::VELOCITY_SETPOINT => Self::Velocity,
            api::DUTY_CYCLE_SETPOINT => Self::DutyCycle,
            api::SMART_VELOCITY_SETPOINT => Self::SmartVelocity,
            api::POSITION_SETPOINT => Self::Position,
            api::VOLTAGE_SETPOINT => Self::Voltage,
            api::CURRENT_SETPOINT => Self::Current,
            api::SMART_MOTION_SETPOINT => Self::SmartMotion,
            api::MAXMOTION_POSITION_SETPOINT => Self::MaxMotionPosition,
            api::MAXMOTION_VELOCITY_SETPOINT => Self::MaxMotionVelocity,
            _ => return None,
        })
    }
}

/// Units of a setpoint's arbitrary feedforward (REV: "0: Voltage, 1: Duty Cycle (-1 to 1)").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FeedforwardUnits {
    #[default]
    Voltage = 0,
    DutyCycle = 1,
}

/// Largest arbitrary feedforward the 16-bit field carries (32767 × 0.000 976 592 3 ≈ 32.0).
pub const MAX_ARBITRARY_FEEDFORWARD: f64 = 32767.0 * 0.000_976_592_3;

/// A setpoint command (any of the nine setpoint frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    pub kind: SetpointKind,
    /// In the kind's units (see [`SetpointKind`]).
    pub value: f32,
    /// Added by the SPARK to its output, in `feedforward_units`; ±32 at most.
    pub arbitrary_feedforward: f64,
    pub feedforward_units: FeedforwardUnits,
    /// Closed-loop gain slot 0–3.
    pub pid_slot: u8,
}

impl Setpoint {
    /// A setpoint with slot 0 and no feedforward.
    #[must_use]
    pub const fn new(kind: SetpointKind, value: f32) -> Self {
        Self {
            kind,
            value,
            arbitrary_feedforward: 0.0,
            feedforward_units: FeedforwardUnits::Voltage,
            pid_slot: 0,
        }
    }
}

/// `STATUS_0`: applied output, bus voltage, current, temperature, limits (10 ms by default).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[allow(clippy::struct_excessive_bools)] // one field per flag of REV's frame
pub struct Status0 {
    /// Duty cycle −1…1.
    pub applied_output: f64,
    /// Bus voltage, V.
    pub voltage: f64,
    /// Motor current, A.
    pub current: f64,
    /// °C.
    pub motor_temperature: u8,
    pub hard_forward_limit_reached: bool,
    pub hard_reverse_limit_reached: bool,
    pub soft_forward_limit_reached: bool,
    pub soft_reverse_limit_reached: bool,
    pub inverted: bool,
    /// "The SPARK is in competition mode and will ignore the Secondary Heartbeat until it is
    /// power cycled" (REV-Specs).
    pub primary_heartbeat_lock: bool,
}

/// Names of the eight fault bits of `STATUS_1` (bit 0 first); sticky faults use the same.
pub const FAULT_NAMES: [&str; 8] = [
    "other",
    "motor type",
    "sensor",
    "CAN",
    "temperature",
    "DRV",
    "ESC EEPROM",
    "firmware",
];
/// Names of the eight warning bits of `STATUS_1` (bit 0 first); sticky warnings use the same.
pub const WARNING_NAMES: [&str; 8] = [
    "brownout",
    "overcurrent",
    "ESC EEPROM",
    "external EEPROM",
    "sensor",
    "stall",
    "has reset",
    "other",
];

/// The names of the bits set in `bits`, from `names`.
pub fn flag_names(
    bits: u8,
    names: &'static [&'static str; 8],
) -> impl Iterator<Item = &'static str> {
    (0..8)
        .filter(move |i| bits & (1 << i) != 0)
        .map(move |i| names[i])
}

/// `STATUS_1`: faults and warnings, active and sticky (250 ms by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Status1 {
    /// Bit *i* is [`FAULT_NAMES`]`[i]`.
    pub faults: u8,
    /// Bit *i* is [`WARNING_NAMES`]`[i]`.
    pub warnings: u8,
    pub sticky_faults: u8,
    pub sticky_warnings: u8,
    pub is_follower: bool,
}

/// Velocity and position of an encoder (`STATUS_2` primary, `STATUS_4` external/alternate,
/// `STATUS_5` duty-cycle absolute). Units are RPM and rotations times the matching conversion
/// factor parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EncoderStatus {
    pub velocity: f32,
    pub position: f32,
}

/// `STATUS_3`: analog sensor.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Status3 {
    /// V, 0–5.
    pub analog_voltage: f64,
    /// RPM × analog velocity conversion factor.
    pub analog_velocity: f64,
    pub analog_position: f32,
}

/// `STATUS_6`: the duty-cycle absolute encoder's raw signal.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Status6 {
    /// 0–1, before inversion, offset or conversion factor.
    pub unadjusted_duty_cycle: f64,
    /// Period of the PWM signal, μs.
    pub period_us: u16,
    /// No PWM signal: the absolute encoder is unplugged or dead.
    pub no_signal: bool,
}

/// `LEGACY_STATUS_0`: on firmware 25+ a placeholder "purely to inform old software … that the
/// SPARK is present" (all faults set, output 0); on older firmware the real status 0, whose
/// layout this module does not decode further.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LegacyStatus0 {
    pub applied_output: u16,
    pub faults_and_sticky_faults: u32,
    pub other_signals: u16,
}

impl LegacyStatus0 {
    /// The exact placeholder firmware 25+ sends (REV-Specs: applied output always 0, all fault
    /// bits set, other signals 0). Anything else comes from firmware 24 or older.
    #[must_use]
    pub const fn is_firmware_25_placeholder(&self) -> bool {
        self.applied_output == 0
            && self.faults_and_sticky_faults == u32::MAX
            && self.other_signals == 0
    }
}

/// The reply to `GET_FIRMWARE_VERSION`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FirmwareVersion {
    pub major: u8,
    pub minor: u8,
    /// Big-endian on the wire (bytes 2–3).
    pub build: u16,
    pub debug_build: u8,
    pub hw_rev: u8,
}

impl FirmwareVersion {
    /// Which frame set this firmware speaks.
    #[must_use]
    pub const fn generation(&self) -> FirmwareGeneration {
        if self.major >= 25 {
            FirmwareGeneration::Modern
        } else {
            FirmwareGeneration::Legacy
        }
    }
}

impl fmt::Display for FirmwareVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}.{}", self.major, self.minor, self.build)?;
        if self.debug_build != 0 {
            write!(f, " (debug build)")?;
        }
        Ok(())
    }
}

/// Firmware 25+ (REV-Specs frames) or 24 and older (legacy frames).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FirmwareGeneration {
    Modern,
    Legacy,
}

/// The reply to `GET_TEMPERATURES`, °C. `valid_mask` bit *i* says whether field *i*
/// (motor, microcontroller, FET, motor 2, dock, …) is valid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Temperatures {
    pub motor: u8,
    pub microcontroller: u8,
    pub fet: u8,
    pub motor_2: u8,
    pub dock: u8,
    pub valid_mask: u8,
}

/// What a `SET_*_POSITION` command sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PositionTarget {
    PrimaryEncoder,
    IAccumulation,
    Analog,
    ExternalOrAltEncoder,
    DutyCycle,
}

impl PositionTarget {
    pub const ALL: [PositionTarget; 5] = [
        Self::PrimaryEncoder,
        Self::IAccumulation,
        Self::Analog,
        Self::ExternalOrAltEncoder,
        Self::DutyCycle,
    ];
    #[must_use]
    pub const fn spec(self) -> &'static FrameSpec {
        match self {
            Self::PrimaryEncoder => &spec::SET_PRIMARY_ENCODER_POSITION,
            Self::IAccumulation => &spec::SET_I_ACCUMULATION,
            Self::Analog => &spec::SET_ANALOG_POSITION,
            Self::ExternalOrAltEncoder => &spec::SET_EXT_OR_ALT_ENCODER_POSITION,
            Self::DutyCycle => &spec::SET_DUTY_CYCLE_POSITION,
        }
    }
}

/// `PARAMETER_WRITE_RESPONSE` result codes (REV-Specs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParameterWriteResult {
    Success,
    InvalidId,
    MismatchedType,
    AccessMode,
    Invalid,
    NotImplemented,
    /// A code REV does not define.
    Other(u8),
}

impl ParameterWriteResult {
    #[must_use]
    pub const fn from_code(c: u8) -> Self {
        match c {
            0 => Self::Success,
            1 => Self::InvalidId,
            2 => Self::MismatchedType,
            3 => Self::AccessMode,
            4 => Self::Invalid,
            5 => Self::NotImplemented,
            c => Self::Other(c),
        }
    }
    #[must_use]
    pub const fn code(self) -> u8 {
        match self {
            Self::Success => 0,
            Self::InvalidId => 1,
            Self::MismatchedType => 2,
            Self::AccessMode => 3,
            Self::Invalid => 4,
            Self::NotImplemented => 5,
            Self::Other(c) => c,
        }
    }
}

impl fmt::Display for ParameterWriteResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Success => f.write_str("success"),
            Self::InvalidId => f.write_str("invalid parameter ID"),
            Self::MismatchedType => f.write_str("mismatched type"),
            Self::AccessMode => f.write_str("access mode (read-only parameter)"),
            Self::Invalid => f.write_str("invalid value"),
            Self::NotImplemented => f.write_str("not implemented"),
            Self::Other(c) => write!(f, "unknown result code {c}"),
        }
    }
}

/// `PARAMETER_WRITE_RESPONSE`: the parameter's type and *current* value (the old one when the
/// write failed) and the result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParameterWriteResponse {
    pub parameter_id: u8,
    /// Wire type code; see [`ParameterType::from_code`].
    pub parameter_type: u8,
    pub value: u32,
    pub result: ParameterWriteResult,
}

impl ParameterWriteResponse {
    /// The value, typed by the reported type.
    #[must_use]
    pub fn typed_value(&self) -> Option<ParamValue> {
        ParameterType::from_code(self.parameter_type)
            .and_then(|t| ParamValue::from_bits(t, self.value))
    }
}

/// A parameter-range frame whose ID encodes the first parameter it covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LegacyFrame {
    /// REV's legacy API number.
    pub api: u16,
    /// Our name for it (`LEGACY_STATUS_1`, `LEGACY_PARAMETER`, …).
    pub name: &'static str,
}

/// A bit for `STATUS_n` in `SET_STATUSES_ENABLED` masks.
#[must_use]
pub const fn status_bit(n: u8) -> u16 {
    1 << n
}

/// Every message of REV's SPARK frame spec, in either direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SparkMessage {
    // ---- periodic, device → host ----
    LegacyStatus0(LegacyStatus0),
    Status0(Status0),
    Status1(Status1),
    /// Primary encoder (the NEO's built-in one).
    Status2(EncoderStatus),
    Status3(Status3),
    /// External (Flex) or alternate (MAX) encoder.
    Status4(EncoderStatus),
    /// Duty-cycle absolute encoder, after inversion, offset and conversion factors.
    Status5(EncoderStatus),
    Status6(Status6),
    Status7 {
        i_accumulation: f32,
    },
    UniqueIdBroadcast {
        unique_id: u32,
    },

    // ---- setpoints, host → device ----
    Setpoint(Setpoint),

    // ---- commands and responses ----
    /// Bit *n* of `mask` selects `STATUS_n`; the same bit of `enabled` is its new state.
    SetStatusesEnabled {
        mask: u16,
        enabled: u16,
    },
    SetStatusesEnabledResponse {
        /// 0 ok, 1 "non-existent or unavailable frames were specified".
        result: u8,
        mask: u16,
        /// The full set of enabled status frames.
        enabled: u16,
    },
    PersistParameters,
    PersistParametersResponse {
        result: u8,
    },
    ResetSafeParameters,
    ResetSafeParametersResponse {
        result: u8,
    },
    CompleteFactoryReset,
    CompleteFactoryResetResponse {
        result: u8,
    },
    ClearFaults,
    IdentifyUniqueSpark {
        unique_id: u32,
    },
    /// Blink this SPARK's LED.
    Identify,
    Nack,
    Ack,
    LedSync,
    SetCanId {
        unique_id: u32,
        can_id: u8,
    },
    FirmwareVersionRequest,
    FirmwareVersion(FirmwareVersion),
    SwdlData {
        data: u64,
    },
    SwdlChecksum {
        checksum: u64,
    },
    SwdlRetransmit,
    SetPosition {
        target: PositionTarget,
        value: f32,
    },
    /// Bit *n* enables the SPARK with CAN ID *n* (bench use, no roboRIO).
    SecondaryHeartbeat {
        enabled_sparks: u64,
    },
    UsbOnlyIdentify,
    UsbOnlyEnterDfuBootloader,
    TemperaturesRequest,
    Temperatures(Temperatures),
    MotorInterfaceRequest,
    MotorInterface {
        /// 0 none, 1 SPARK Flex dock / SPARK MAX, 2 SPARK Flex standard motor interface.
        interface: u16,
        /// 0 UVW, 1 quadrature, 2 quadrature (integrated).
        primary_sensor_type: u8,
    },
    /// Ask for the types of parameters `first..first+16` (`first` a multiple of 16).
    ParameterTypesRequest {
        first: u8,
    },
    ParameterTypes {
        first: u8,
        /// Wire type codes; see [`ParameterType::from_code`].
        types: [u8; 16],
    },
    ParameterWrite {
        parameter_id: u8,
        value: u32,
    },
    ParameterWriteResponse(ParameterWriteResponse),
    /// Ask for parameters `first` and `first + 1` (`first` even).
    ParameterPairRequest {
        first: u8,
    },
    ParameterPair {
        first: u8,
        values: [u32; 2],
    },
    ParameterPairWrite {
        first: u8,
        values: [u32; 2],
    },
    StartFollowerMode,
    StartFollowerModeResponse {
        status: u8,
    },
    StopFollowerMode,
    StopFollowerModeResponse,
    EnterSwdlCanBootloader,

    /// A frame of the legacy (firmware ≤ 24) set: recognised, not decoded.
    Legacy(LegacyFrame),
}

/// A decoded SPARK frame: which SPARK, and what it says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SparkFrame {
    pub device: u8,
    pub message: SparkMessage,
}

impl SparkFrame {
    pub fn encode(&self) -> Result<Frame, EncodeError> {
        self.message.encode(self.device)
    }
}

const VENDOR: &str = "REV SPARK";

/// Whether a 29-bit ID belongs to a REV SPARK (device type 2, manufacturer 5).
#[must_use]
pub const fn is_spark_id(raw: u32) -> bool {
    let id = FrcId::from_raw(raw);
    id.device_type == spec::DEVICE_TYPE && id.manufacturer == spec::MANUFACTURER
}

/// Classifies and decodes any SPARK frame.
pub fn decode(frame: &Frame) -> Result<SparkFrame, DecodeError> {
    if !frame.is_extended() {
        return Err(DecodeError::new(frame, None, DecodeProblem::StandardId));
    }
    if !is_spark_id(frame.id()) {
        return Err(DecodeError::new(
            frame,
            None,
            DecodeProblem::NotThisDevice { expected: VENDOR },
        ));
    }
    let id = FrcId::from_raw(frame.id());
    let message = decode_api(frame, id.api())?;
    Ok(SparkFrame {
        device: id.device_number,
        message,
    })
}

/// Checks remote flag and length against `spec`, returning the payload.
fn data(frame: &Frame, spec: &FrameSpec) -> Result<Payload, DecodeError> {
    if frame.is_remote() {
        return Err(DecodeError::new(
            frame,
            Some(spec.name),
            DecodeProblem::UnexpectedRemote,
        ));
    }
    if frame.len() < usize::from(spec.dlc) {
        return Err(DecodeError::new(
            frame,
            Some(spec.name),
            DecodeProblem::BadDlc {
                expected: spec.dlc,
                got: frame.len(),
            },
        ));
    }
    Ok(Payload::new(frame.data()))
}

/// For RTR-read frames: `Ok(None)` for the request, `Ok(Some(payload))` for the reply.
fn request_or_reply(frame: &Frame, spec: &FrameSpec) -> Result<Option<Payload>, DecodeError> {
    if frame.is_remote() || frame.is_empty() {
        Ok(None)
    } else {
        data(frame, spec).map(Some)
    }
}

fn check_magic(
    frame: &Frame,
    spec: &FrameSpec,
    p: &Payload,
    magic: u16,
) -> Result<(), DecodeError> {
    let got = spec.signals[0].raw(p);
    if got == u64::from(magic) {
        Ok(())
    } else {
        Err(DecodeError::new(
            frame,
            Some(spec.name),
            DecodeProblem::BadValue {
                signal: "MAGIC_NUMBER",
                detail: format!("must be {magic}, got {got}"),
            },
        ))
    }
}

fn sig(spec: &FrameSpec, i: usize) -> &crate::devices::signal::SignalSpec {
    &spec.signals[i]
}

fn u8_of(spec: &FrameSpec, i: usize, p: &Payload) -> u8 {
    spec.signals[i].raw(p) as u8
}

fn encoder_status(spec: &FrameSpec, p: &Payload) -> EncoderStatus {
    EncoderStatus {
        velocity: sig(spec, 0).f32(p),
        position: sig(spec, 1).f32(p),
    }
}

#[allow(clippy::too_many_lines)]
fn decode_api(frame: &Frame, a: u16) -> Result<SparkMessage, DecodeError> {
    use SparkMessage as M;
    use spec as s;
    Ok(match a {
        api::STATUS_0 => {
            let p = data(frame, &s::STATUS_0)?;
            let g = s::STATUS_0.signals;
            M::Status0(Status0 {
                applied_output: g[0].physical(&p),
                voltage: g[1].physical(&p),
                current: g[2].physical(&p),
                motor_temperature: g[3].raw(&p) as u8,
                hard_forward_limit_reached: g[4].bit(&p),
                hard_reverse_limit_reached: g[5].bit(&p),
                soft_forward_limit_reached: g[6].bit(&p),
                soft_reverse_limit_reached: g[7].bit(&p),
                inverted: g[8].bit(&p),
                primary_heartbeat_lock: g[9].bit(&p),
            })
        }
        0x2E1 => {
            let p = data(frame, &s::STATUS_1)?;
            // Faults, warnings, sticky faults and sticky warnings are whole bytes 0, 2, 3, 5.
            let byte = |b: u32| p.bits_le(b * 8, 8) as u8;
            M::Status1(Status1 {
                faults: byte(0),
                warnings: byte(2),
                sticky_faults: byte(3),
                sticky_warnings: byte(5),
                is_follower: s::STATUS_1.signal("IS_FOLLOWER").is_some_and(|x| x.bit(&p)),
            })
        }
        0x2E2 => M::Status2(encoder_status(&s::STATUS_2, &data(frame, &s::STATUS_2)?)),
        0x2E3 => {
            let p = data(frame, &s::STATUS_3)?;
            let g = s::STATUS_3.signals;
            M::Status3(Status3 {
                analog_voltage: g[0].physical(&p),
                analog_velocity: g[1].physical(&p),
                analog_position: g[2].f32(&p),
            })
        }
        0x2E4 => M::Status4(encoder_status(&s::STATUS_4, &data(frame, &s::STATUS_4)?)),
        0x2E5 => M::Status5(encoder_status(&s::STATUS_5, &data(frame, &s::STATUS_5)?)),
        0x2E6 => {
            let p = data(frame, &s::STATUS_6)?;
            let g = s::STATUS_6.signals;
            M::Status6(Status6 {
                unadjusted_duty_cycle: g[0].physical(&p),
                period_us: g[1].raw(&p) as u16,
                no_signal: g[2].bit(&p),
            })
        }
        api::STATUS_7 => {
            let p = data(frame, &s::STATUS_7)?;
            M::Status7 {
                i_accumulation: s::STATUS_7.signals[0].f32(&p),
            }
        }
        api::UNIQUE_ID_BROADCAST => {
            let p = data(frame, &s::UNIQUE_ID_BROADCAST)?;
            M::UniqueIdBroadcast {
                unique_id: s::UNIQUE_ID_BROADCAST.signals[0].raw(&p) as u32,
            }
        }
        api::LEGACY_STATUS_0 => {
            let p = data(frame, &s::LEGACY_STATUS_0)?;
            let g = s::LEGACY_STATUS_0.signals;
            M::LegacyStatus0(LegacyStatus0 {
                applied_output: g[0].raw(&p) as u16,
                faults_and_sticky_faults: g[1].raw(&p) as u32,
                other_signals: g[2].raw(&p) as u16,
            })
        }
        a if SetpointKind::from_api(a).is_some() => {
            let kind = SetpointKind::from_api(a).unwrap_or(SetpointKind::DutyCycle);
            let sp = kind.spec();
            let p = data(frame, sp)?;
            let g = sp.signals;
            M::Setpoint(Setpoint {
                kind,
                value: g[0].f32(&p),
                arbitrary_feedforward: g[1].physical(&p),
                pid_slot: g[2].raw(&p) as u8,
                feedforward_units: if g[3].bit(&p) {
                    FeedforwardUnits::DutyCycle
                } else {
                    FeedforwardUnits::Voltage
                },
            })
        }
        api::SET_STATUSES_ENABLED => {
            let p = data(frame, &s::SET_STATUSES_ENABLED)?;
            let g = s::SET_STATUSES_ENABLED.signals;
            M::SetStatusesEnabled {
                mask: g[0].raw(&p) as u16,
                enabled: g[1].raw(&p) as u16,
            }
        }
        api::SET_STATUSES_ENABLED_RESPONSE => {
            let sp = &s::SET_STATUSES_ENABLED_RESPONSE;
            let p = data(frame, sp)?;
            M::SetStatusesEnabledResponse {
                result: u8_of(sp, 0, &p),
                mask: sp.signals[1].raw(&p) as u16,
                enabled: sp.signals[2].raw(&p) as u16,
            }
        }
        api::PERSIST_PARAMETERS => {
            let p = data(frame, &s::PERSIST_PARAMETERS)?;
            check_magic(
                frame,
                &s::PERSIST_PARAMETERS,
                &p,
                s::magic::PERSIST_PARAMETERS,
            )?;
            M::PersistParameters
        }
        api::PERSIST_PARAMETERS_RESPONSE => {
            let p = data(frame, &s::PERSIST_PARAMETERS_RESPONSE)?;
            M::PersistParametersResponse {
                result: u8_of(&s::PERSIST_PARAMETERS_RESPONSE, 0, &p),
            }
        }
        api::RESET_SAFE_PARAMETERS => {
            let p = data(frame, &s::RESET_SAFE_PARAMETERS)?;
            check_magic(
                frame,
                &s::RESET_SAFE_PARAMETERS,
                &p,
                s::magic::RESET_SAFE_PARAMETERS,
            )?;
            M::ResetSafeParameters
        }
        api::RESET_SAFE_PARAMETERS_RESPONSE => {
            let p = data(frame, &s::RESET_SAFE_PARAMETERS_RESPONSE)?;
            M::ResetSafeParametersResponse {
                result: u8_of(&s::RESET_SAFE_PARAMETERS_RESPONSE, 0, &p),
            }
        }
        api::COMPLETE_FACTORY_RESET => {
            let p = data(frame, &s::COMPLETE_FACTORY_RESET)?;
            check_magic(
                frame,
                &s::COMPLETE_FACTORY_RESET,
                &p,
                s::magic::COMPLETE_FACTORY_RESET,
            )?;
            M::CompleteFactoryReset
        }
        api::COMPLETE_FACTORY_RESET_RESPONSE => {
            let p = data(frame, &s::COMPLETE_FACTORY_RESET_RESPONSE)?;
            M::CompleteFactoryResetResponse {
                result: u8_of(&s::COMPLETE_FACTORY_RESET_RESPONSE, 0, &p),
            }
        }
        api::CLEAR_FAULTS => {
            data(frame, &s::CLEAR_FAULTS)?;
            M::ClearFaults
        }
        // Legacy firmware's Identify used this API with no payload (PROTOCOLS.md §2.3).
        api::IDENTIFY_UNIQUE_SPARK if frame.is_empty() && !frame.is_remote() => {
            M::Legacy(LegacyFrame {
                api: a,
                name: "LEGACY_IDENTIFY",
            })
        }
        api::IDENTIFY_UNIQUE_SPARK => {
            let p = data(frame, &s::IDENTIFY_UNIQUE_SPARK)?;
            M::IdentifyUniqueSpark {
                unique_id: s::IDENTIFY_UNIQUE_SPARK.signals[0].raw(&p) as u32,
            }
        }
        api::IDENTIFY => {
            data(frame, &s::IDENTIFY)?;
            M::Identify
        }
        api::NACK => {
            data(frame, &s::NACK)?;
            M::Nack
        }
        api::ACK => {
            data(frame, &s::ACK)?;
            M::Ack
        }
        api::LED_SYNC => {
            data(frame, &s::LED_SYNC)?;
            M::LedSync
        }
        api::SET_CAN_ID => {
            let p = data(frame, &s::SET_CAN_ID)?;
            M::SetCanId {
                unique_id: s::SET_CAN_ID.signals[0].raw(&p) as u32,
                can_id: u8_of(&s::SET_CAN_ID, 1, &p),
            }
        }
        api::GET_FIRMWARE_VERSION => match request_or_reply(frame, &s::GET_FIRMWARE_VERSION)? {
            None => M::FirmwareVersionRequest,
            Some(p) => {
                let sp = &s::GET_FIRMWARE_VERSION;
                M::FirmwareVersion(FirmwareVersion {
                    major: u8_of(sp, 0, &p),
                    minor: u8_of(sp, 1, &p),
                    build: sp.signals[2].raw(&p) as u16,
                    debug_build: u8_of(sp, 3, &p),
                    hw_rev: u8_of(sp, 4, &p),
                })
            }
        },
        api::SWDL_DATA => {
            let p = data(frame, &s::SWDL_DATA)?;
            M::SwdlData {
                data: s::SWDL_DATA.signals[0].raw(&p),
            }
        }
        api::SWDL_CHECKSUM => {
            let p = data(frame, &s::SWDL_CHECKSUM)?;
            M::SwdlChecksum {
                checksum: s::SWDL_CHECKSUM.signals[0].raw(&p),
            }
        }
        api::SWDL_RETRANSMIT => {
            data(frame, &s::SWDL_RETRANSMIT)?;
            M::SwdlRetransmit
        }
        api::SET_PRIMARY_ENCODER_POSITION..=api::SET_DUTY_CYCLE_POSITION
            if a != api::SET_PRIMARY_ENCODER_POSITION + 1 =>
        {
            let target = match a {
                api::SET_PRIMARY_ENCODER_POSITION => PositionTarget::PrimaryEncoder,
                api::SET_I_ACCUMULATION => PositionTarget::IAccumulation,
                api::SET_ANALOG_POSITION => PositionTarget::Analog,
                api::SET_EXT_OR_ALT_ENCODER_POSITION => PositionTarget::ExternalOrAltEncoder,
                _ => PositionTarget::DutyCycle,
            };
            let sp = target.spec();
            let p = data(frame, sp)?;
            let data_type = u8_of(sp, 1, &p);
            if data_type != s::SET_POSITION_DATA_TYPE {
                return Err(DecodeError::new(
                    frame,
                    Some(sp.name),
                    DecodeProblem::BadValue {
                        signal: "DATA_TYPE",
                        detail: format!("must be {}, got {data_type}", s::SET_POSITION_DATA_TYPE),
                    },
                ));
            }
            M::SetPosition {
                target,
                value: sp.signals[0].f32(&p),
            }
        }
        api::SECONDARY_HEARTBEAT => {
            let p = data(frame, &s::SECONDARY_HEARTBEAT)?;
            M::SecondaryHeartbeat {
                enabled_sparks: s::SECONDARY_HEARTBEAT.signals[0].raw(&p),
            }
        }
        api::USB_ONLY_IDENTIFY => M::UsbOnlyIdentify,
        api::USB_ONLY_ENTER_DFU_BOOTLOADER => {
            let p = data(frame, &s::USB_ONLY_ENTER_DFU_BOOTLOADER)?;
            check_magic(
                frame,
                &s::USB_ONLY_ENTER_DFU_BOOTLOADER,
                &p,
                s::magic::USB_ONLY_ENTER_DFU_BOOTLOADER,
            )?;
            M::UsbOnlyEnterDfuBootloader
        }
        api::GET_TEMPERATURES => match request_or_reply(frame, &s::GET_TEMPERATURES)? {
            None => M::TemperaturesRequest,
            Some(p) => {
                let sp = &s::GET_TEMPERATURES;
                M::Temperatures(Temperatures {
                    motor: u8_of(sp, 0, &p),
                    microcontroller: u8_of(sp, 1, &p),
                    fet: u8_of(sp, 2, &p),
                    motor_2: u8_of(sp, 3, &p),
                    dock: u8_of(sp, 4, &p),
                    valid_mask: u8_of(sp, 7, &p),
                })
            }
        },
        api::GET_MOTOR_INTERFACE => match request_or_reply(frame, &s::GET_MOTOR_INTERFACE)? {
            None => M::MotorInterfaceRequest,
            Some(p) => M::MotorInterface {
                interface: s::GET_MOTOR_INTERFACE.signals[0].raw(&p) as u16,
                primary_sensor_type: u8_of(&s::GET_MOTOR_INTERFACE, 1, &p),
            },
        },
        api::GET_PARAMETER_TYPES_FIRST..=api::GET_PARAMETER_TYPES_LAST => {
            let first = ((a - api::GET_PARAMETER_TYPES_FIRST) * 16) as u8;
            let sp = s::get_parameter_types(first);
            match request_or_reply(frame, &sp)? {
                None => M::ParameterTypesRequest { first },
                Some(p) => {
                    let mut types = [0u8; 16];
                    for (t, g) in types.iter_mut().zip(sp.signals) {
                        *t = g.raw(&p) as u8;
                    }
                    M::ParameterTypes { first, types }
                }
            }
        }
        api::PARAMETER_WRITE => {
            let p = data(frame, &s::PARAMETER_WRITE)?;
            M::ParameterWrite {
                parameter_id: u8_of(&s::PARAMETER_WRITE, 0, &p),
                value: s::PARAMETER_WRITE.signals[1].raw(&p) as u32,
            }
        }
        api::PARAMETER_WRITE_RESPONSE => {
            let sp = &s::PARAMETER_WRITE_RESPONSE;
            let p = data(frame, sp)?;
            M::ParameterWriteResponse(ParameterWriteResponse {
                parameter_id: u8_of(sp, 0, &p),
                parameter_type: u8_of(sp, 1, &p),
                value: sp.signals[2].raw(&p) as u32,
                result: ParameterWriteResult::from_code(u8_of(sp, 3, &p)),
            })
        }
        api::READ_PARAMETER_PAIR_FIRST..=api::READ_PARAMETER_PAIR_LAST => {
            let first = ((a - api::READ_PARAMETER_PAIR_FIRST) * 2) as u8;
            let sp = s::read_parameter_pair(first);
            match request_or_reply(frame, &sp)? {
                None => M::ParameterPairRequest { first },
                Some(p) => M::ParameterPair {
                    first,
                    values: [sp.signals[0].raw(&p) as u32, sp.signals[1].raw(&p) as u32],
                },
            }
        }
        api::WRITE_PARAMETER_PAIR_FIRST..=api::WRITE_PARAMETER_PAIR_LAST => {
            let first = ((a - api::WRITE_PARAMETER_PAIR_FIRST) * 2) as u8;
            let sp = s::write_parameter_pair(first);
            let p = data(frame, &sp)?;
            M::ParameterPairWrite {
                first,
                values: [sp.signals[0].raw(&p) as u32, sp.signals[1].raw(&p) as u32],
            }
        }
        api::START_FOLLOWER_MODE => {
            data(frame, &s::START_FOLLOWER_MODE)?;
            M::StartFollowerMode
        }
        api::START_FOLLOWER_MODE_RESPONSE => {
            let p = data(frame, &s::START_FOLLOWER_MODE_RESPONSE)?;
            M::StartFollowerModeResponse {
                status: u8_of(&s::START_FOLLOWER_MODE_RESPONSE, 0, &p),
            }
        }
        api::STOP_FOLLOWER_MODE => {
            data(frame, &s::STOP_FOLLOWER_MODE)?;
            M::StopFollowerMode
        }
        api::STOP_FOLLOWER_MODE_RESPONSE => {
            data(frame, &s::STOP_FOLLOWER_MODE_RESPONSE)?;
            M::StopFollowerModeResponse
        }
        api::ENTER_SWDL_CAN_BOOTLOADER => {
            data(frame, &s::ENTER_SWDL_CAN_BOOTLOADER)?;
            M::EnterSwdlCanBootloader
        }
        a => match legacy_name(a) {
            Some(name) => M::Legacy(LegacyFrame { api: a, name }),
            None => {
                return Err(DecodeError::new(
                    frame,
                    None,
                    DecodeProblem::UnknownApi { api: a },
                ));
            }
        },
    })
}

/// Legacy (firmware ≤ 24) API numbers that firmware 25+ does not use, from REV's legacy
/// `CANSparkMaxFrames` header and `SPARK-MAX-Server` (PROTOCOLS.md §2.3: IDs rated H).
#[must_use]
pub const fn legacy_name(a: u16) -> Option<&'static str> {
    Some(match a {
        0x001 => "LEGACY_SETPOINT",
        0x012 => "LEGACY_VELOCITY_SETPOINT",
        0x013 => "LEGACY_SMART_VELOCITY_SETPOINT",
        0x032 => "LEGACY_POSITION_SETPOINT",
        0x042 => "LEGACY_VOLTAGE_SETPOINT",
        0x043 => "LEGACY_CURRENT_SETPOINT",
        0x052 => "LEGACY_SMART_MOTION_SETPOINT",
        0x061 => "LEGACY_STATUS_1",
        0x062 => "LEGACY_STATUS_2",
        0x063 => "LEGACY_STATUS_3",
        0x064 => "LEGACY_STATUS_4",
        0x065 => "LEGACY_STATUS_5",
        0x066 => "LEGACY_STATUS_6",
        0x06A => "LEGACY_DRV_STATUS",
        0x072 => "LEGACY_BURN_FLASH",
        0x073 => "LEGACY_SET_FOLLOWER",
        0x074 => "LEGACY_FACTORY_DEFAULTS",
        0x075 => "LEGACY_FACTORY_RESET",
        0x090 => "LEGACY_BROADCAST",
        0x092 => "LEGACY_HEARTBEAT",
        0x094 => "LEGACY_ID_QUERY",
        0x099 => "LEGACY_ENUMERATE",
        0x09B => "LEGACY_LOCK",
        0x0B1 => "LEGACY_LOCK_B",
        0x300..=0x3FE => "LEGACY_PARAMETER",
        _ => return None,
    })
}

fn check_finite(frame: &'static str, signal: &'static str, v: f64) -> Result<(), EncodeError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(EncodeError::NotFinite {
            frame,
            signal,
            value: v,
        })
    }
}

fn out_of_range(
    frame: &'static str,
    signal: &'static str,
    value: f64,
    range: &'static str,
) -> EncodeError {
    EncodeError::OutOfRange {
        frame,
        signal,
        value,
        range,
    }
}

impl SparkMessage {
    /// Convenience: a setpoint with slot 0 and no feedforward.
    #[must_use]
    pub const fn setpoint(kind: SetpointKind, value: f32) -> Self {
        Self::Setpoint(Setpoint::new(kind, value))
    }

    /// `SET_STATUSES_ENABLED` turning on exactly the listed status frames (others unchanged).
    #[must_use]
    pub fn enable_statuses(frames: &[u8]) -> Self {
        let bits = frames
            .iter()
            .filter(|&&n| n < 16)
            .fold(0u16, |m, &n| m | status_bit(n));
        Self::SetStatusesEnabled {
            mask: bits,
            enabled: bits,
        }
    }

    /// A type-checked `PARAMETER_WRITE`.
    pub fn write_parameter(param: Parameter, value: ParamValue) -> Result<Self, ParamError> {
        param.check_write(value)?;
        Ok(Self::ParameterWrite {
            parameter_id: param.id(),
            value: value.to_bits(),
        })
    }

    /// The dual-parameter read request that returns `param` (with its even/odd neighbour).
    /// REV-Specs notes that early SPARK MAX 25.0.0 prereleases did not answer it.
    #[must_use]
    pub const fn read_parameter(param: Parameter) -> Self {
        Self::ParameterPairRequest {
            first: param.id() & !1,
        }
    }

    /// For a `ParameterPair` reply, the typed value of `param` if the reply covers it.
    #[must_use]
    pub fn parameter_value(&self, param: Parameter) -> Option<ParamValue> {
        let Self::ParameterPair { first, values } = *self else {
            return None;
        };
        let bits = match param.id().checked_sub(first)? {
            0 => values[0],
            1 => values[1],
            _ => return None,
        };
        ParamValue::from_bits(param.param_type(), bits)
    }

    /// `SECONDARY_HEARTBEAT` enabling exactly the listed CAN IDs.
    #[must_use]
    pub fn secondary_heartbeat_for(devices: &[u8]) -> Self {
        let bits = devices
            .iter()
            .filter(|&&d| d < 64)
            .fold(0u64, |m, &d| m | (1u64 << d));
        Self::SecondaryHeartbeat {
            enabled_sparks: bits,
        }
    }

    /// The spec of the frame this message travels in.
    #[must_use]
    pub fn spec(&self) -> FrameSpec {
        use SparkMessage as M;
        use spec as s;
        *match self {
            M::LegacyStatus0(_) => &s::LEGACY_STATUS_0,
            M::Status0(_) => &s::STATUS_0,
            M::Status1(_) => &s::STATUS_1,
            M::Status2(_) => &s::STATUS_2,
            M::Status3(_) => &s::STATUS_3,
            M::Status4(_) => &s::STATUS_4,
            M::Status5(_) => &s::STATUS_5,
            M::Status6(_) => &s::STATUS_6,
            M::Status7 { .. } => &s::STATUS_7,
            M::UniqueIdBroadcast { .. } => &s::UNIQUE_ID_BROADCAST,
            M::Setpoint(sp) => sp.kind.spec(),
            M::SetStatusesEnabled { .. } => &s::SET_STATUSES_ENABLED,
            M::SetStatusesEnabledResponse { .. } => &s::SET_STATUSES_ENABLED_RESPONSE,
            M::PersistParameters => &s::PERSIST_PARAMETERS,
            M::PersistParametersResponse { .. } => &s::PERSIST_PARAMETERS_RESPONSE,
            M::ResetSafeParameters => &s::RESET_SAFE_PARAMETERS,
            M::ResetSafeParametersResponse { .. } => &s::RESET_SAFE_PARAMETERS_RESPONSE,
            M::CompleteFactoryReset => &s::COMPLETE_FACTORY_RESET,
            M::CompleteFactoryResetResponse { .. } => &s::COMPLETE_FACTORY_RESET_RESPONSE,
            M::ClearFaults => &s::CLEAR_FAULTS,
            M::IdentifyUniqueSpark { .. } => &s::IDENTIFY_UNIQUE_SPARK,
            M::Identify => &s::IDENTIFY,
            M::Nack => &s::NACK,
            M::Ack => &s::ACK,
            M::LedSync => &s::LED_SYNC,
            M::SetCanId { .. } => &s::SET_CAN_ID,
            M::FirmwareVersionRequest | M::FirmwareVersion(_) => &s::GET_FIRMWARE_VERSION,
            M::SwdlData { .. } => &s::SWDL_DATA,
            M::SwdlChecksum { .. } => &s::SWDL_CHECKSUM,
            M::SwdlRetransmit => &s::SWDL_RETRANSMIT,
            M::SetPosition { target, .. } => target.spec(),
            M::SecondaryHeartbeat { .. } => &s::SECONDARY_HEARTBEAT,
            M::UsbOnlyIdentify => &s::USB_ONLY_IDENTIFY,
            M::UsbOnlyEnterDfuBootloader => &s::USB_ONLY_ENTER_DFU_BOOTLOADER,
            M::TemperaturesRequest | M::Temperatures(_) => &s::GET_TEMPERATURES,
            M::MotorInterfaceRequest | M::MotorInterface { .. } => &s::GET_MOTOR_INTERFACE,
            M::ParameterTypesRequest { first } | M::ParameterTypes { first, .. } => {
                return s::get_parameter_types(*first);
            }
            M::ParameterWrite { .. } => &s::PARAMETER_WRITE,
            M::ParameterWriteResponse(_) => &s::PARAMETER_WRITE_RESPONSE,
            M::ParameterPairRequest { first } | M::ParameterPair { first, .. } => {
                return s::read_parameter_pair(*first);
            }
            M::ParameterPairWrite { first, .. } => return s::write_parameter_pair(*first),
            M::StartFollowerMode => &s::START_FOLLOWER_MODE,
            M::StartFollowerModeResponse { .. } => &s::START_FOLLOWER_MODE_RESPONSE,
            M::StopFollowerMode => &s::STOP_FOLLOWER_MODE,
            M::StopFollowerModeResponse => &s::STOP_FOLLOWER_MODE_RESPONSE,
            M::EnterSwdlCanBootloader => &s::ENTER_SWDL_CAN_BOOTLOADER,
            M::Legacy(l) => {
                return FrameSpec {
                    name: l.name,
                    base_id: s::base_id(l.api),
                    dlc: 0,
                    rtr: false,
                    signals: &[],
                };
            }
        }
    }

    /// The frame name (REV's, e.g. `STATUS_0`; ranged frames get a generic name).
    #[must_use]
    pub fn name(&self) -> &'static str {
        self.spec().name
    }

    /// What this message says about the SPARK's firmware, if anything.
    #[must_use]
    pub fn firmware_hint(&self) -> Option<FirmwareGeneration> {
        match self {
            Self::Status0(_)
            | Self::Status1(_)
            | Self::Status2(_)
            | Self::Status3(_)
            | Self::Status4(_)
            | Self::Status5(_)
            | Self::Status6(_)
            | Self::Status7 { .. }
            | Self::UniqueIdBroadcast { .. } => Some(FirmwareGeneration::Modern),
            Self::LegacyStatus0(s) if !s.is_firmware_25_placeholder() => {
                Some(FirmwareGeneration::Legacy)
            }
            Self::Legacy(_) => Some(FirmwareGeneration::Legacy),
            Self::FirmwareVersion(v) => Some(v.generation()),
            _ => None,
        }
    }

    /// A one-line human summary of what the signals mean, where the raw signals alone don't
    /// say it (parameter names and typed values, fault names, firmware version).
    #[must_use]
    pub fn summary(&self) -> Option<String> {
        fn param(id: u8, bits: u32, ty: Option<ParameterType>) -> String {
            let p = Parameter::from_id(id);
            let name = p.map_or_else(|| format!("parameter {id}"), |p| p.name().to_owned());
            let ty = ty.or(p.map(Parameter::param_type));
            match ty.and_then(|t| ParamValue::from_bits(t, bits)) {
                Some(v) => format!("{name} = {v}"),
                None => format!("{name} = {bits:#010X}"),
            }
        }
        match *self {
            Self::ParameterWrite {
                parameter_id,
                value,
            } => Some(param(parameter_id, value, None)),
            Self::ParameterWriteResponse(r) => Some(format!(
                "{}: {}",
                param(
                    r.parameter_id,
                    r.value,
                    ParameterType::from_code(r.parameter_type)
                ),
                r.result
            )),
            Self::ParameterPair { first, values } | Self::ParameterPairWrite { first, values } => {
                Some(format!(
                    "{}, {}",
                    param(first, values[0], None),
                    param(first.wrapping_add(1), values[1], None)
                ))
            }
            Self::Status1(s) => {
                let mut parts = Vec::new();
                for (label, bits, names) in [
                    ("faults", s.faults, &FAULT_NAMES),
                    ("warnings", s.warnings, &WARNING_NAMES),
                    ("sticky faults", s.sticky_faults, &FAULT_NAMES),
                    ("sticky warnings", s.sticky_warnings, &WARNING_NAMES),
                ] {
                    let set: Vec<_> = flag_names(bits, names).collect();
                    if !set.is_empty() {
                        parts.push(format!("{label}: {}", set.join(", ")));
                    }
                }
                (!parts.is_empty()).then(|| parts.join("; "))
            }
            Self::FirmwareVersion(v) => Some(format!("firmware {v}")),
            _ => None,
        }
    }

    /// Whether the host sends this message with a remote-transmission request.
    #[must_use]
    pub const fn is_request(&self) -> bool {
        matches!(
            self,
            Self::FirmwareVersionRequest
                | Self::TemperaturesRequest
                | Self::MotorInterfaceRequest
                | Self::ParameterTypesRequest { .. }
                | Self::ParameterPairRequest { .. }
                | Self::UsbOnlyIdentify
        )
    }

    /// Builds the CAN frame for device `device` (0–63).
    ///
    /// # Panics
    /// Never: SPARK IDs always fit in 29 bits and payloads in 8 bytes.
    #[allow(clippy::too_many_lines)]
    pub fn encode(&self, device: u8) -> Result<Frame, EncodeError> {
        use SparkMessage as M;
        if device > 63 {
            return Err(EncodeError::DeviceNumber(device));
        }
        let sp = self.spec();
        let id = sp.base_id | u32::from(device);
        if self.is_request() {
            return Ok(Frame::remote(id, usize::from(sp.dlc)).expect("SPARK IDs fit in 29 bits"));
        }
        let g = sp.signals;
        let mut w = PayloadWriter::new();
        match *self {
            M::LegacyStatus0(s) => {
                g[0].put_raw(&mut w, u64::from(s.applied_output));
                g[1].put_raw(&mut w, u64::from(s.faults_and_sticky_faults));
                g[2].put_raw(&mut w, u64::from(s.other_signals));
            }
            M::Status0(s) => {
                g[0].put_physical(&mut w, s.applied_output);
                g[1].put_physical(&mut w, s.voltage);
                g[2].put_physical(&mut w, s.current);
                g[3].put_raw(&mut w, u64::from(s.motor_temperature));
                g[4].put_bool(&mut w, s.hard_forward_limit_reached);
                g[5].put_bool(&mut w, s.hard_reverse_limit_reached);
                g[6].put_bool(&mut w, s.soft_forward_limit_reached);
                g[7].put_bool(&mut w, s.soft_reverse_limit_reached);
                g[8].put_bool(&mut w, s.inverted);
                g[9].put_bool(&mut w, s.primary_heartbeat_lock);
            }
            M::Status1(s) => {
                w.put_bits_le(0, 8, u64::from(s.faults));
                w.put_bits_le(16, 8, u64::from(s.warnings));
                w.put_bits_le(24, 8, u64::from(s.sticky_faults));
                w.put_bits_le(40, 8, u64::from(s.sticky_warnings));
                if let Some(f) = sp.signal("IS_FOLLOWER") {
                    f.put_bool(&mut w, s.is_follower);
                }
            }
            M::Status2(e) | M::Status4(e) | M::Status5(e) => {
                g[0].put_f32(&mut w, e.velocity);
                g[1].put_f32(&mut w, e.position);
            }
            M::Status3(s) => {
                g[0].put_physical(&mut w, s.analog_voltage);
                g[1].put_physical(&mut w, s.analog_velocity);
                g[2].put_f32(&mut w, s.analog_position);
            }
            M::Status6(s) => {
                g[0].put_physical(&mut w, s.unadjusted_duty_cycle);
                g[1].put_raw(&mut w, u64::from(s.period_us));
                g[2].put_bool(&mut w, s.no_signal);
            }
            M::Status7 { i_accumulation } => g[0].put_f32(&mut w, i_accumulation),
            M::UniqueIdBroadcast { unique_id } | M::IdentifyUniqueSpark { unique_id } => {
                g[0].put_raw(&mut w, u64::from(unique_id));
            }
            M::Setpoint(s) => {
                check_finite(sp.name, "SETPOINT", f64::from(s.value))?;
                check_finite(sp.name, "ARBITRARY_FEEDFORWARD", s.arbitrary_feedforward)?;
                if s.arbitrary_feedforward.abs() > MAX_ARBITRARY_FEEDFORWARD + 1e-9 {
                    return Err(out_of_range(
                        sp.name,
                        "ARBITRARY_FEEDFORWARD",
                        s.arbitrary_feedforward,
                        "−32…32",
                    ));
                }
                if s.kind == SetpointKind::DutyCycle && !(-1.0..=1.0).contains(&s.value) {
                    return Err(out_of_range(
                        sp.name,
                        "SETPOINT",
                        f64::from(s.value),
                        "−1…1",
                    ));
                }
                if s.pid_slot > 3 {
                    return Err(out_of_range(
                        sp.name,
                        "PID_SLOT",
                        f64::from(s.pid_slot),
                        "0–3",
                    ));
                }
                g[0].put_f32(&mut w, s.value);
                g[1].put_physical(&mut w, s.arbitrary_feedforward);
                g[2].put_raw(&mut w, u64::from(s.pid_slot));
                g[3].put_raw(&mut w, s.feedforward_units as u64);
            }
            M::SetStatusesEnabled { mask, enabled } => {
                g[0].put_raw(&mut w, u64::from(mask));
                g[1].put_raw(&mut w, u64::from(enabled));
            }
            M::SetStatusesEnabledResponse {
                result,
                mask,
                enabled,
            } => {
                g[0].put_raw(&mut w, u64::from(result));
                g[1].put_raw(&mut w, u64::from(mask));
                g[2].put_raw(&mut w, u64::from(enabled));
            }
            M::PersistParameters => {
                g[0].put_raw(&mut w, u64::from(spec::magic::PERSIST_PARAMETERS));
            }
            M::ResetSafeParameters => {
                g[0].put_raw(&mut w, u64::from(spec::magic::RESET_SAFE_PARAMETERS));
            }
            M::CompleteFactoryReset => {
                g[0].put_raw(&mut w, u64::from(spec::magic::COMPLETE_FACTORY_RESET));
            }
            M::UsbOnlyEnterDfuBootloader => {
                g[0].put_raw(
                    &mut w,
                    u64::from(spec::magic::USB_ONLY_ENTER_DFU_BOOTLOADER),
                );
            }
            M::PersistParametersResponse { result }
            | M::ResetSafeParametersResponse { result }
            | M::CompleteFactoryResetResponse { result }
            | M::StartFollowerModeResponse { status: result } => {
                g[0].put_raw(&mut w, u64::from(result));
            }
            M::SetCanId { unique_id, can_id } => {
                if can_id > 63 {
                    return Err(out_of_range(sp.name, "CAN_ID", f64::from(can_id), "0–63"));
                }
                g[0].put_raw(&mut w, u64::from(unique_id));
                g[1].put_raw(&mut w, u64::from(can_id));
            }
            M::FirmwareVersion(v) => {
                g[0].put_raw(&mut w, u64::from(v.major));
                g[1].put_raw(&mut w, u64::from(v.minor));
                g[2].put_raw(&mut w, u64::from(v.build));
                g[3].put_raw(&mut w, u64::from(v.debug_build));
                g[4].put_raw(&mut w, u64::from(v.hw_rev));
            }
            M::SwdlData { data: x } | M::SwdlChecksum { checksum: x } => g[0].put_raw(&mut w, x),
            M::SetPosition { value, .. } => {
                check_finite(sp.name, g[0].name, f64::from(value))?;
                g[0].put_f32(&mut w, value);
                g[1].put_raw(&mut w, u64::from(spec::SET_POSITION_DATA_TYPE));
            }
            M::SecondaryHeartbeat { enabled_sparks } => g[0].put_raw(&mut w, enabled_sparks),
            M::Temperatures(t) => {
                for (i, v) in [t.motor, t.microcontroller, t.fet, t.motor_2, t.dock]
                    .into_iter()
                    .enumerate()
                {
                    g[i].put_raw(&mut w, u64::from(v));
                }
                g[7].put_raw(&mut w, u64::from(t.valid_mask));
            }
            M::MotorInterface {
                interface,
                primary_sensor_type,
            } => {
                g[0].put_raw(&mut w, u64::from(interface));
                g[1].put_raw(&mut w, u64::from(primary_sensor_type));
            }
            M::ParameterTypes { first, types } => {
                if first % 16 != 0 {
                    return Err(out_of_range(
                        sp.name,
                        "first parameter",
                        f64::from(first),
                        "a multiple of 16",
                    ));
                }
                for (t, s) in types.iter().zip(g) {
                    s.put_raw(&mut w, u64::from(*t));
                }
            }
            M::ParameterWrite {
                parameter_id,
                value,
            } => {
                g[0].put_raw(&mut w, u64::from(parameter_id));
                g[1].put_raw(&mut w, u64::from(value));
            }
            M::ParameterWriteResponse(r) => {
                g[0].put_raw(&mut w, u64::from(r.parameter_id));
                g[1].put_raw(&mut w, u64::from(r.parameter_type));
                g[2].put_raw(&mut w, u64::from(r.value));
                g[3].put_raw(&mut w, u64::from(r.result.code()));
            }
            M::ParameterPair { first, values } | M::ParameterPairWrite { first, values } => {
                if first % 2 != 0 {
                    return Err(out_of_range(
                        sp.name,
                        "first parameter",
                        f64::from(first),
                        "even",
                    ));
                }
                g[0].put_raw(&mut w, u64::from(values[0]));
                g[1].put_raw(&mut w, u64::from(values[1]));
            }
            M::ClearFaults
            | M::Identify
            | M::Nack
            | M::Ack
            | M::LedSync
            | M::SwdlRetransmit
            | M::StartFollowerMode
            | M::StopFollowerMode
            | M::StopFollowerModeResponse
            | M::EnterSwdlCanBootloader
            | M::Legacy(_) => {}
            M::FirmwareVersionRequest
            | M::TemperaturesRequest
            | M::MotorInterfaceRequest
            | M::ParameterTypesRequest { .. }
            | M::ParameterPairRequest { .. }
            | M::UsbOnlyIdentify => unreachable!("requests return above"),
        }
        Ok(Frame::extended(id, w.bytes(usize::from(sp.dlc))).expect("SPARK IDs fit in 29 bits"))
    }

    /// The decoded signals of this message's frame, named as REV names them, for dumps.
    #[must_use]
    pub fn signals(&self, frame: &Frame) -> Vec<SignalValue> {
        let mut out = Vec::new();
        match self {
            Self::ParameterTypesRequest { first }
            | Self::ParameterTypes { first, .. }
            | Self::ParameterPairRequest { first }
            | Self::ParameterPair { first, .. }
            | Self::ParameterPairWrite { first, .. } => out.push(SignalValue {
                name: "FIRST_PARAMETER",
                value: Value::Uint(u64::from(*first)),
                unit: "",
            }),
            Self::Legacy(l) if l.name == "LEGACY_PARAMETER" => out.push(SignalValue {
                name: "PARAMETER_ID",
                value: Value::Uint(u64::from(l.api - 0x300)),
                unit: "",
            }),
            _ => {}
        }
        if !self.is_request() && !frame.is_remote() {
            out.extend(self.spec().decode_signals(frame.data()));
        }
        out
    }
}

#[cfg(test)]
mod tests;
