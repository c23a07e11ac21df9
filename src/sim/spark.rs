//! A simulated REV SPARK MAX (firmware 25+ frame set, or the legacy 24.x set) driving a NEO.
//!
//! Behaviour follows REV's frame spec `spark-frames-2.0.0-dev.11` and parameter table
//! `SparkParameters-v0.1.2` (PROTOCOLS.md §2.1, §2.4–2.6; RELIABILITY.md §1.4):
//! * periodic STATUS_0 (10 ms), STATUS_1 (250 ms), UNIQUE_ID_BROADCAST (2000 ms) and
//!   LEGACY_STATUS_0 (1000 ms, all fault bits set, "to inform old software") from power-up;
//!   STATUS_2…7 (20 ms) only once enabled with SET_STATUSES_ENABLED or a
//!   "Force Enable Status N" parameter (186–193); periods are parameters 158–165 (ms);
//! * GET_FIRMWARE_VERSION (RTR) answers MAJOR, MINOR, BUILD (big-endian), DEBUG, HW_REV;
//! * PARAMETER_WRITE → PARAMETER_WRITE_RESPONSE `[id, type, current value, result]` with
//!   result 0 Success, 1 Invalid ID, 3 Access Mode (read-only), 4 Invalid (out-of-range value);
//!   READ_PARAMETER_n_AND_n+1 (RTR) → two u32; WRITE_PARAMETER_n_AND_n+1 → two responses;
//!   GET_PARAMETER_x_TO_y_TYPES; PERSIST_PARAMETERS (magic 15011) → PERSIST_PARAMETERS_RESPONSE;
//!   RESET_SAFE_PARAMETERS (36292) / COMPLETE_FACTORY_RESET (29741);
//! * IDENTIFY / IDENTIFY_UNIQUE_SPARK: the LED blinks for [`IDENTIFY_DURATION`] (visible through
//!   [`SparkSim::identifying`]); SET_CAN_ID re-addresses the SPARK whose unique ID matches;
//! * outputs only while a heartbeat is fresh (< 100 ms): the secondary heartbeat `0x02052C80`
//!   (bit n of the little-endian u64 enables CAN ID n) — ignored for good once a roboRIO
//!   universal heartbeat `0x01011840` has been seen (PRIMARY_HEARTBEAT_LOCK, STATUS_0 bit 53),
//!   after which only the roboRIO's `System watchdog` bit enables; the FRC broadcast Disable
//!   (arb ID 0) disables at once. Otherwise the output is neutral (brake or coast per
//!   parameter 6);
//! * every parameter starts at REV's default column (P 0 = 0, Closed Loop Control Sensor = NONE,
//!   Idle Mode = COAST, Smart Current Stall Limit 80 A, conversion factors 1, not inverted);
//!   writes last until [`SparkSim::power_cycle`], PERSIST_PARAMETERS keeps them across it;
//! * duty-cycle, velocity, position, voltage (and current, approximated) setpoints run through
//!   slot 0–3 PID at 1 kHz on the NEO model, closed on the sensor parameter 9 selects (NONE: no
//!   loop, no output), then the closed-loop ramp (114), nominal voltage compensation (74/75),
//!   Inverted (45, output and encoder) and the smart current limit (59–61, which caps the winding
//!   current and so the torque); a brushed Motor Type (2) does not turn a NEO; STATUS_2 reports
//!   the primary encoder with the conversion factors (112/113) applied; STATUS_5/STATUS_6 carry an attached duty-cycle
//!   absolute encoder (factors 139/140, inverted 141, offset 154) and STATUS_3 an analog sensor
//!   (factors 119/120).
//!
//! Frames in and out go through the devices layer's REV codec ([`crate::devices::rev`]), so the
//! simulator and the bring-up procedures share one reading of REV's spec; only the legacy
//! (fw 24.x) periodic frames, which that codec recognises but does not encode, are packed here.

use std::time::Duration;

use crate::can::Frame;
use crate::devices::rev::{
    self, EncoderStatus, SetpointKind, SparkMessage, Status0, Status1, Status3, Status6,
};

use super::bits;
use super::motor::{Neo, NeoParams, Pid, PidGains, wrapped_error};

/// The roboRIO universal heartbeat (frc-docs; PROTOCOLS.md §1.6).
pub const ROBORIO_HEARTBEAT_ID: u32 = crate::devices::roborio::HEARTBEAT_ID;
/// The FRC broadcast Disable frame (arb ID 0).
pub const BROADCAST_DISABLE_ID: u32 = 0x0000_0000;
/// The secondary ("non-roboRIO") heartbeat, device 0.
pub const SECONDARY_HEARTBEAT_ID: u32 = rev::spec::base_id(api::SECONDARY_HEARTBEAT);
/// How long a heartbeat keeps outputs enabled (frc-docs: "If 100 ms has passed…").
pub const HEARTBEAT_TIMEOUT: Duration = crate::devices::roborio::HEARTBEAT_TIMEOUT;
/// How long the LED blinks after IDENTIFY.
pub const IDENTIFY_DURATION: Duration = Duration::from_secs(5);
/// How long PERSIST_PARAMETERS takes before it answers (the spec: "may take up to 1 s").
pub const PERSIST_DELAY: Duration = Duration::from_millis(150);

/// REV API numbers (`class << 4 | index`): the devices layer's table (spark-frames-2.0.0-dev.11)
/// plus the legacy (fw ≤ 24) status frames the simulator sends for `legacy_firmware`.
pub mod api {
    pub use crate::devices::rev::spec::api::*;
    /// Legacy periodic status 1 and 2 (PROTOCOLS.md §2.3).
    pub const LEGACY_STATUS_1: u16 = 0x061;
    pub const LEGACY_STATUS_2: u16 = 0x062;
}

/// The arbitration ID of REV frame `api` for device `id`.
#[must_use]
pub const fn arb_id(api: u16, id: u8) -> u32 {
    rev::spec::base_id(api) | (id as u32 & 0x3F)
}

/// Parameter result codes (PARAMETER_WRITE_RESPONSE.RESULT_CODE).
pub mod result {
    pub const SUCCESS: u8 = 0;
    pub const INVALID_ID: u8 = 1;
    pub const MISMATCHED_TYPE: u8 = 2;
    pub const ACCESS_MODE: u8 = 3;
    pub const INVALID: u8 = 4;
    pub const NOT_IMPLEMENTED: u8 = 5;
}

/// Parameter type codes of the fw-25 protocol: 0 Unused, 1 Int, 2 Uint, 3 Float, 4 Boolean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    Int = 1,
    Uint = 2,
    Float = 3,
    Bool = 4,
}

/// One row of REV's parameter table: type, whether it is writable, default value bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamDef {
    pub ty: ParamType,
    pub writable: bool,
    pub default: u32,
}

const fn f(v: f32) -> ParamDef {
    ParamDef {
        ty: ParamType::Float,
        writable: true,
        default: v.to_bits(),
    }
}
const fn u(v: u32) -> ParamDef {
    ParamDef {
        ty: ParamType::Uint,
        writable: true,
        default: v,
    }
}
const fn b(v: bool) -> ParamDef {
    ParamDef {
        ty: ParamType::Bool,
        writable: true,
        default: v as u32,
    }
}
const fn ro(v: u32) -> ParamDef {
    ParamDef {
        ty: ParamType::Uint,
        writable: false,
        default: v,
    }
}

/// Parameter IDs the simulator acts on.
pub mod param {
    pub const CAN_ID: u8 = 0;
    pub const INPUT_MODE: u8 = 1;
    pub const MOTOR_TYPE: u8 = 2;
    pub const CONTROL_TYPE: u8 = 5;
    pub const IDLE_MODE: u8 = 6;
    pub const CLOSED_LOOP_SENSOR: u8 = 9;
    pub const P0: u8 = 13;
    pub const INVERTED: u8 = 45;
    pub const SMART_CURRENT_STALL_LIMIT: u8 = 59;
    pub const SMART_CURRENT_FREE_LIMIT: u8 = 60;
    pub const SMART_CURRENT_CONFIG: u8 = 61;
    pub const VOLTAGE_COMP_MODE: u8 = 74;
    pub const COMPENSATED_NOMINAL_VOLTAGE: u8 = 75;
    pub const POSITION_FACTOR: u8 = 112;
    pub const VELOCITY_FACTOR: u8 = 113;
    pub const CLOSED_LOOP_RAMP_RATE: u8 = 114;
    pub const ANALOG_POSITION_FACTOR: u8 = 119;
    pub const ANALOG_VELOCITY_FACTOR: u8 = 120;
    pub const ANALOG_INVERTED: u8 = 123;
    pub const DUTY_CYCLE_POSITION_FACTOR: u8 = 139;
    pub const DUTY_CYCLE_VELOCITY_FACTOR: u8 = 140;
    pub const DUTY_CYCLE_INVERTED: u8 = 141;
    pub const POSITION_WRAP_ENABLE: u8 = 149;
    pub const POSITION_WRAP_MIN: u8 = 150;
    pub const POSITION_WRAP_MAX: u8 = 151;
    pub const DUTY_CYCLE_ZERO_CENTERED: u8 = 152;
    pub const DUTY_CYCLE_OFFSET: u8 = 154;
    pub const DEVICE_MAJOR_VERSION: u8 = 156;
    pub const DEVICE_MINOR_VERSION: u8 = 157;
    pub const STATUS_0_PERIOD: u8 = 158;
    pub const FORCE_ENABLE_STATUS_0: u8 = 186;
}

/// REV's parameter table (SparkParameters-v0.1.2.md): `None` for reserved/unused IDs.
#[must_use]
#[allow(clippy::match_same_arms)] // grouped as REV's table lists them, not by value
pub const fn param_def(id: u8) -> Option<ParamDef> {
    Some(match id {
        0 => u(0),
        1 => ro(1), // Input Mode: CAN (the simulated SPARK is commanded over CAN)
        2 => u(1),  // Motor Type: BRUSHLESS
        3 => f(0.0),
        5 | 9 | 12 | 57 | 58 | 62 | 74 | 122 | 127 | 142 | 194 => u(0),
        6 => u(0), // Idle Mode: COAST
        7 => f(0.05),
        10 => u(7),
        11 => f(115.0),
        13..=44 => match (id - 13) % 8 {
            6 => f(-1.0),
            7 => f(1.0),
            _ => f(0.0),
        },
        45 | 50 | 51 | 54 | 55 | 72 | 123 | 131 | 141 | 149 | 152 | 195 => b(false),
        52 | 53 => b(true),
        56 | 75 | 96 | 100 | 104 | 108 | 114 | 115 | 116 | 145 | 150 | 151 | 154 | 196 | 197 => {
            f(0.0)
        }
        59 => u(80),
        60 => u(20),
        61 => u(10000),
        63 => u(480),
        69 | 128 => u(4096),
        70 | 121 | 129 => u(64),
        71 | 124 | 130 => u(200),
        76..=95 | 166..=185 => {
            let first = if id >= 166 { 166 } else { 76 };
            if (id - first) % 5 == 4 { u(0) } else { f(0.0) }
        }
        112 | 113 | 119 | 120 | 132 | 133 | 139 | 140 => f(1.0),
        136 => f(0.031_25),
        137 => u(3),
        138 => ro(137),
        143 => u(7),
        153 => u(17),
        155 | 198 => ro(0),
        156 | 157 => ro(0), // filled from the firmware version
        158 => u(10),
        159 => u(250),
        160..=165 => u(20),
        186..=193 => b(false),
        _ => return None,
    })
}

/// A SPARK firmware version as GET_FIRMWARE_VERSION reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Firmware {
    pub major: u8,
    pub minor: u8,
    pub build: u16,
    pub debug: bool,
    pub hw_rev: u8,
}

impl Firmware {
    /// Current SPARK MAX firmware (REV `SystemCoreTesting/REV.md`: v26.1.5).
    pub const CURRENT: Self = Self {
        major: 26,
        minor: 1,
        build: 5,
        debug: false,
        hw_rev: 0,
    };
    /// A 2024-season firmware that speaks only the legacy frame set.
    pub const LEGACY: Self = Self {
        major: 24,
        minor: 0,
        build: 1,
        debug: false,
        hw_rev: 0,
    };

    #[must_use]
    pub const fn is_legacy(&self) -> bool {
        self.major < 25
    }
}

/// The active control type (parameter 5's enum: DUTY_CYCLE 0, VELOCITY 1, VOLTAGE 2,
/// POSITION 3, SMARTMOTION 4, SMARTVELOCITY 5, MAXMOTION_POSITION 6, MAXMOTION_VELOCITY 7),
/// plus current control, which has a setpoint frame but no enum value in this table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlType {
    DutyCycle,
    Velocity,
    Voltage,
    Position,
    Current,
}

impl ControlType {
    /// What a setpoint frame selects, and parameter 5's value for it (MAXMotion and Smart
    /// modes run as plain position/velocity control here: no motion profile).
    const fn from_kind(kind: SetpointKind) -> (Self, u32) {
        match kind {
            SetpointKind::DutyCycle => (Self::DutyCycle, 0),
            SetpointKind::Velocity => (Self::Velocity, 1),
            SetpointKind::SmartVelocity => (Self::Velocity, 5),
            SetpointKind::MaxMotionVelocity => (Self::Velocity, 7),
            SetpointKind::Voltage => (Self::Voltage, 2),
            SetpointKind::Position => (Self::Position, 3),
            SetpointKind::SmartMotion => (Self::Position, 4),
            SetpointKind::MaxMotionPosition => (Self::Position, 6),
            SetpointKind::Current => (Self::Current, 0),
        }
    }

    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::DutyCycle => "duty cycle",
            Self::Velocity => "velocity",
            Self::Voltage => "voltage",
            Self::Position => "position",
            Self::Current => "current",
        }
    }
}

/// The last setpoint frame received.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    pub control: ControlType,
    /// In the frame's units: duty −1…1, V, A, or the converted position/velocity units.
    pub value: f64,
    /// Arbitrary feedforward, V (units 0) or duty (units 1).
    pub arb_ff: f64,
    pub arb_ff_is_duty: bool,
    pub slot: usize,
}

/// Something a SPARK did that a person watching `swerve sim` wants to know.
#[derive(Debug, Clone, PartialEq)]
pub enum SparkEvent {
    Setpoint(Setpoint),
    ParameterWritten { param: u8, result: u8 },
    Persisted,
    Identify,
    StatusesEnabled(u16),
    CanIdChanged { from: u8, to: u8 },
    LockedToRoborio,
    Reset,
}

/// Sensors wired to the SPARK's data port, set by the world each physics step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttachedSensors {
    /// Duty-cycle absolute encoder: raw position in `[0, 1)` and velocity (rot/s); `None` when
    /// nothing is plugged in (STATUS_6 reports no signal).
    pub duty_cycle: Option<(f64, f64)>,
    /// Analog sensor: voltage 0–3.3 V and its rate, V/s.
    pub analog: Option<(f64, f64)>,
}

/// Number of periodic schedules: STATUS_0..7, UNIQUE_ID_BROADCAST, LEGACY_STATUS_0.
const SCHEDULES: usize = 10;
const UNIQUE: usize = 8;

/// One simulated SPARK MAX with its NEO.
#[derive(Debug, Clone)]
pub struct SparkSim {
    can_id: u8,
    pub unique_id: u32,
    pub firmware: Firmware,
    params: [u32; 256],
    persisted: [u32; 256],
    statuses_enabled: u16,
    next_due: [Duration; SCHEDULES],
    last_secondary_hb: Option<Duration>,
    last_primary_hb: Option<(Duration, bool)>,
    primary_lock: bool,
    setpoint: Option<Setpoint>,
    pid: Pid,
    pub motor: Neo,
    /// Logical encoder position at rotor position zero (SET_PRIMARY_ENCODER_POSITION), rot.
    encoder_zero: f64,
    identify_until: Option<Duration>,
    has_reset: bool,
    persist_due: Option<Duration>,
    pending_can_id: Option<u8>,
    pub sensors: AttachedSensors,
    applied_duty: f64,
    /// The closed-loop output after the ramp (the ramp's memory).
    ramped_duty: f64,
    bus_voltage: f64,
    output_live: bool,
    /// Frames sent, for tests and status lines.
    pub frames_sent: u64,
}

impl SparkSim {
    /// A SPARK at `can_id` powered up at `now`, with REV's factory parameters.
    /// `phase` staggers its periodic frames (real devices are not in lock-step).
    #[must_use]
    pub fn new(
        can_id: u8,
        unique_id: u32,
        firmware: Firmware,
        motor: NeoParams,
        now: Duration,
        phase: Duration,
    ) -> Self {
        let mut params = [0u32; 256];
        for (i, p) in params.iter_mut().enumerate() {
            *p = param_def(i as u8).map_or(0, |d| d.default);
        }
        params[param::CAN_ID as usize] = u32::from(can_id);
        params[param::DEVICE_MAJOR_VERSION as usize] = u32::from(firmware.major);
        params[param::DEVICE_MINOR_VERSION as usize] = u32::from(firmware.minor);
        let mut next_due = [now + phase; SCHEDULES];
        next_due[UNIQUE] = now + phase + Duration::from_millis(1);
        Self {
            can_id,
            unique_id,
            firmware,
            params,
            persisted: params,
            statuses_enabled: 0b11,
            next_due,
            last_secondary_hb: None,
            last_primary_hb: None,
            primary_lock: false,
            setpoint: None,
            pid: Pid::default(),
            motor: Neo::new(motor),
            encoder_zero: 0.0,
            identify_until: None,
            has_reset: true,
            persist_due: None,
            pending_can_id: None,
            sensors: AttachedSensors::default(),
            applied_duty: 0.0,
            ramped_duty: 0.0,
            bus_voltage: 12.0,
            output_live: false,
            frames_sent: 0,
        }
    }

    /// Sets a parameter as if written and persisted before this power-up (what the last robot
    /// code, or `swerve offsets --write-device`, left in flash). Only the simulator's setup and
    /// scenario faults use this; the tool must go through the bus.
    pub fn left_persisted(&mut self, id: u8, value: u32) {
        self.params[id as usize] = value;
        self.persisted[id as usize] = value;
    }

    /// [`Self::left_persisted`] for a float parameter.
    pub fn left_persisted_f32(&mut self, id: u8, value: f32) {
        self.left_persisted(id, value.to_bits());
    }

    #[must_use]
    pub const fn can_id(&self) -> u8 {
        self.can_id
    }

    /// Current value bits of parameter `id`.
    #[must_use]
    pub const fn param(&self, id: u8) -> u32 {
        self.params[id as usize]
    }

    /// Persisted value bits of parameter `id` (what a power cycle restores).
    #[must_use]
    pub const fn persisted_param(&self, id: u8) -> u32 {
        self.persisted[id as usize]
    }

    fn pf(&self, id: u8) -> f64 {
        f64::from(f32::from_bits(self.params[id as usize]))
    }

    fn pb(&self, id: u8) -> bool {
        self.params[id as usize] != 0
    }

    /// Whether the LED is blinking the identify pattern.
    #[must_use]
    pub fn identifying(&self, now: Duration) -> bool {
        self.identify_until.is_some_and(|t| now < t)
    }

    /// Whether STATUS_0 reports PRIMARY_HEARTBEAT_LOCK.
    #[must_use]
    pub const fn heartbeat_locked(&self) -> bool {
        self.primary_lock
    }

    /// The enabled-status bitfield including the force-enable parameters (bit n = STATUS_n).
    #[must_use]
    pub fn effective_statuses(&self) -> u16 {
        let mut bits = self.statuses_enabled;
        for n in 0..8u8 {
            if self.pb(param::FORCE_ENABLE_STATUS_0 + n) {
                bits |= 1 << n;
            }
        }
        bits
    }

    /// Whether a heartbeat currently enables this SPARK's output.
    #[must_use]
    pub fn heartbeat_fresh(&self, now: Duration) -> bool {
        let fresh = |t: Duration| now.saturating_sub(t) < HEARTBEAT_TIMEOUT;
        if self.primary_lock {
            self.last_primary_hb
                .is_some_and(|(t, watchdog)| watchdog && fresh(t))
        } else {
            self.last_secondary_hb.is_some_and(fresh)
        }
    }

    /// Whether the output was driving the motor at the last control step.
    #[must_use]
    pub const fn output_live(&self) -> bool {
        self.output_live
    }

    /// The applied output (duty −1…1) at the last control step.
    #[must_use]
    pub const fn applied_output(&self) -> f64 {
        self.applied_duty
    }

    /// The setpoint last received.
    #[must_use]
    pub const fn setpoint(&self) -> Option<Setpoint> {
        self.setpoint
    }

    fn sign(&self) -> f64 {
        if self.pb(param::INVERTED) { -1.0 } else { 1.0 }
    }

    /// Primary encoder position in the converted units (STATUS_2).
    #[must_use]
    pub fn encoder_position(&self) -> f64 {
        (self.sign() * self.motor.position_rot - self.encoder_zero)
            * self.pf(param::POSITION_FACTOR)
    }

    /// Primary encoder velocity in the converted units (STATUS_2; native unit rpm).
    #[must_use]
    pub fn encoder_velocity(&self) -> f64 {
        self.sign() * self.motor.velocity_rpm * self.pf(param::VELOCITY_FACTOR)
    }

    /// The duty-cycle absolute encoder as the SPARK reports it (STATUS_5): position after
    /// inversion (141), offset (154), zero-centering (152) and factor (139); velocity in
    /// rpm × factor (140).
    #[must_use]
    pub fn duty_cycle_encoder(&self) -> Option<(f64, f64)> {
        let (raw, rps) = self.sensors.duty_cycle?;
        let inv = self.pb(param::DUTY_CYCLE_INVERTED);
        let mut pos = if inv { 1.0 - raw } else { raw };
        pos = (pos - self.pf(param::DUTY_CYCLE_OFFSET)).rem_euclid(1.0);
        if self.pb(param::DUTY_CYCLE_ZERO_CENTERED) && pos >= 0.5 {
            pos -= 1.0;
        }
        let vel = if inv { -rps } else { rps } * 60.0;
        Some((
            pos * self.pf(param::DUTY_CYCLE_POSITION_FACTOR),
            vel * self.pf(param::DUTY_CYCLE_VELOCITY_FACTOR),
        ))
    }

    /// The analog sensor as the SPARK reports it (STATUS_3): voltage, velocity and position
    /// (volts × factor 119; velocity V/s × 60 × factor 120, REV's "per minute" native unit).
    #[must_use]
    pub fn analog_sensor(&self) -> Option<(f64, f64, f64)> {
        let (volts, rate) = self.sensors.analog?;
        let inv = self.pb(param::ANALOG_INVERTED);
        let (pos_v, rate) = if inv {
            (3.3 - volts, -rate)
        } else {
            (volts, rate)
        };
        Some((
            volts,
            rate * 60.0 * self.pf(param::ANALOG_VELOCITY_FACTOR),
            pos_v * self.pf(param::ANALOG_POSITION_FACTOR),
        ))
    }

    fn send(&mut self, out: &mut Vec<Frame>, api: u16, data: &[u8]) {
        if let Ok(frame) = Frame::extended(arb_id(api, self.can_id), data) {
            out.push(frame);
            self.frames_sent += 1;
        }
    }

    /// Handles one frame seen on the bus at `now`; responses go to `out`.
    pub fn handle(
        &mut self,
        now: Duration,
        frame: &Frame,
        out: &mut Vec<Frame>,
    ) -> Option<SparkEvent> {
        if !frame.is_extended() {
            return None;
        }
        let id = frame.id();
        if id == ROBORIO_HEARTBEAT_ID {
            // "If the System watchdog flag is set, motor controllers are enabled" (frc-docs);
            // decoded by the devices layer (PROTOCOLS.md §1.6 byte order).
            let Ok(hb) = crate::devices::roborio::decode_heartbeat(frame) else {
                return None;
            };
            let watchdog = hb.motors_enabled();
            self.last_primary_hb = Some((now, watchdog));
            if !self.primary_lock && !self.firmware.is_legacy() {
                self.primary_lock = true;
                return Some(SparkEvent::LockedToRoborio);
            }
            return None;
        }
        if id == BROADCAST_DISABLE_ID {
            self.last_secondary_hb = None;
            self.last_primary_hb = self.last_primary_hb.map(|(t, _)| (t, false));
            return None;
        }
        if id == SECONDARY_HEARTBEAT_ID {
            if frame.len() == 8 && !frame.is_remote() {
                let mask = bits::load(frame.data());
                if mask >> self.can_id & 1 == 1 {
                    self.last_secondary_hb = Some(now);
                } else {
                    self.last_secondary_hb = None;
                }
            }
            return None;
        }
        let fid = frame.frc_id()?;
        if !rev::is_spark_id(id) || fid.device_number != self.can_id {
            return None;
        }
        let api = fid.api();
        if api == api::GET_FIRMWARE_VERSION && (frame.is_remote() || frame.is_empty()) {
            // Same frame and layout on both firmware generations (PROTOCOLS.md §2.0).
            let fw = self.firmware;
            let v = rev::FirmwareVersion {
                major: fw.major,
                minor: fw.minor,
                build: fw.build,
                debug_build: u8::from(fw.debug),
                hw_rev: fw.hw_rev,
            };
            self.emit(out, &SparkMessage::FirmwareVersion(v));
            return None;
        }
        if self.firmware.is_legacy() {
            // Firmware 24.x speaks the legacy frame set only: nothing else above is understood.
            return None;
        }
        self.handle_fw25(now, api, frame, out)
    }

    /// Sends a message encoded by the devices layer's REV codec.
    fn emit(&mut self, out: &mut Vec<Frame>, m: &SparkMessage) {
        if let Ok(frame) = m.encode(self.can_id) {
            out.push(frame);
            self.frames_sent += 1;
        }
    }

    /// Firmware 25+ commands, decoded by the devices layer's REV codec. A frame the codec
    /// rejects is ignored, as the firmware ignores malformed frames, except where REV specifies
    /// an error response (SET_STATUSES_ENABLED's result 1, a wrong magic number).
    #[allow(clippy::too_many_lines)] // one arm per REV frame; splitting would scatter the table
    fn handle_fw25(
        &mut self,
        now: Duration,
        api: u16,
        frame: &Frame,
        out: &mut Vec<Frame>,
    ) -> Option<SparkEvent> {
        use SparkMessage as M;
        // Requests: answered whether they come as RTR or as empty data frames.
        if frame.is_remote() || frame.is_empty() {
            match api {
                api::READ_PARAMETER_PAIR_FIRST..=api::READ_PARAMETER_PAIR_LAST => {
                    let first = ((api - api::READ_PARAMETER_PAIR_FIRST) * 2) as u8;
                    let values = [self.params[first as usize], self.params[first as usize + 1]];
                    self.emit(out, &M::ParameterPair { first, values });
                    return None;
                }
                api::GET_PARAMETER_TYPES_FIRST..=api::GET_PARAMETER_TYPES_LAST => {
                    let first = ((api - api::GET_PARAMETER_TYPES_FIRST) * 16) as u8;
                    let mut types = [0u8; 16];
                    for (k, t) in types.iter_mut().enumerate() {
                        *t = param_def(first + k as u8).map_or(0, |d| d.ty as u8);
                    }
                    self.emit(out, &M::ParameterTypes { first, types });
                    return None;
                }
                _ => {}
            }
        }
        let Ok(decoded) = rev::decode(frame) else {
            match api {
                api::SET_STATUSES_ENABLED => {
                    let enabled = self.effective_statuses();
                    let r = M::SetStatusesEnabledResponse {
                        result: 1,
                        mask: 0,
                        enabled,
                    };
                    self.emit(out, &r);
                }
                api::PERSIST_PARAMETERS => {
                    self.emit(out, &M::PersistParametersResponse { result: 1 });
                }
                api::RESET_SAFE_PARAMETERS => {
                    self.emit(out, &M::ResetSafeParametersResponse { result: 1 });
                }
                api::COMPLETE_FACTORY_RESET => {
                    self.emit(out, &M::CompleteFactoryResetResponse { result: 1 });
                }
                _ => {}
            }
            return None;
        };
        let msg = decoded.message;
        match msg {
            M::Setpoint(s) => {
                let (control, enum_value) = ControlType::from_kind(s.kind);
                let sp = Setpoint {
                    control,
                    value: f64::from(s.value),
                    arb_ff: s.arbitrary_feedforward,
                    arb_ff_is_duty: s.feedforward_units == rev::FeedforwardUnits::DutyCycle,
                    slot: usize::from(s.pid_slot & 3),
                };
                if self.setpoint.is_none_or(|old| old.control != control) {
                    self.pid.reset();
                }
                if control != ControlType::Current {
                    self.params[param::CONTROL_TYPE as usize] = enum_value;
                }
                let changed = self.setpoint != Some(sp);
                self.setpoint = Some(sp);
                changed.then_some(SparkEvent::Setpoint(sp))
            }
            M::SetStatusesEnabled { mask, enabled } => {
                let mask8 = mask & 0xFF;
                self.statuses_enabled = (self.statuses_enabled & !mask8) | (enabled & mask8);
                let eff = self.effective_statuses();
                self.emit(
                    out,
                    &M::SetStatusesEnabledResponse {
                        result: 0,
                        mask,
                        enabled: eff,
                    },
                );
                // A newly enabled frame starts at once.
                for n in 0..8 {
                    if mask8 >> n & 1 == 1 {
                        self.next_due[n] = self.next_due[n].min(now);
                    }
                }
                Some(SparkEvent::StatusesEnabled(eff))
            }
            M::ParameterWrite {
                parameter_id,
                value,
            } => {
                let result = self.write_param(parameter_id, value, out);
                Some(SparkEvent::ParameterWritten {
                    param: parameter_id,
                    result,
                })
            }
            M::ParameterPairWrite { first, values } => {
                let r0 = self.write_param(first, values[0], out);
                let r1 = self.write_param(first.wrapping_add(1), values[1], out);
                Some(SparkEvent::ParameterWritten {
                    param: first,
                    result: r0.max(r1),
                })
            }
            M::PersistParameters => {
                self.persisted = self.params;
                self.persist_due = Some(now + PERSIST_DELAY);
                Some(SparkEvent::Persisted)
            }
            M::ResetSafeParameters | M::CompleteFactoryReset => {
                let safe = msg == M::ResetSafeParameters;
                // "Safe" keeps CAN ID, motor type, idle mode, PWM deadband and duty-cycle offset.
                let keep: &[u8] = if safe { &[0, 2, 6, 7, 154] } else { &[] };
                for i in 0..=255u8 {
                    if let Some(d) = param_def(i)
                        && d.writable
                        && !keep.contains(&i)
                    {
                        self.params[i as usize] = d.default;
                    }
                }
                if safe {
                    self.emit(out, &M::ResetSafeParametersResponse { result: 0 });
                } else {
                    self.emit(out, &M::CompleteFactoryResetResponse { result: 0 });
                    self.pending_can_id = Some(0);
                }
                Some(SparkEvent::Reset)
            }
            M::Identify => {
                self.identify_until = Some(now + IDENTIFY_DURATION);
                Some(SparkEvent::Identify)
            }
            M::IdentifyUniqueSpark { unique_id } if unique_id == self.unique_id => {
                self.identify_until = Some(now + IDENTIFY_DURATION);
                Some(SparkEvent::Identify)
            }
            M::ClearFaults => {
                self.has_reset = false;
                None
            }
            M::SetPosition {
                target: rev::PositionTarget::PrimaryEncoder,
                value,
            } => {
                let factor = self.pf(param::POSITION_FACTOR);
                if factor != 0.0 {
                    self.encoder_zero =
                        self.sign() * self.motor.position_rot - f64::from(value) / factor;
                }
                None
            }
            M::SetPosition {
                target: rev::PositionTarget::IAccumulation,
                value,
            } => {
                self.pid.i_accum = f64::from(value);
                None
            }
            _ => None,
        }
    }

    /// Applies a parameter write and sends PARAMETER_WRITE_RESPONSE; returns the result code.
    fn write_param(&mut self, p: u8, value: u32, out: &mut Vec<Frame>) -> u8 {
        let def = param_def(p);
        let result = match def {
            None => result::INVALID_ID,
            Some(d) if !d.writable => result::ACCESS_MODE,
            Some(d) if !valid_value(p, d.ty, value) => result::INVALID,
            Some(_) => result::SUCCESS,
        };
        if result == result::SUCCESS {
            if p == param::CAN_ID {
                // The response still comes from the old ID; the new one applies right after.
                self.pending_can_id = Some(value as u8);
            } else {
                self.params[p as usize] = value;
            }
        }
        let parameter_type = def.map_or(0, |d| d.ty as u8);
        let value = if p == param::CAN_ID && result == result::SUCCESS {
            value
        } else {
            self.params[p as usize]
        };
        let r = rev::ParameterWriteResponse {
            parameter_id: p,
            parameter_type,
            value,
            result: rev::ParameterWriteResult::from_code(result),
        };
        self.emit(out, &SparkMessage::ParameterWriteResponse(r));
        result
    }

    /// Applies deferred effects (a CAN ID change after its response was sent).
    pub fn settle(&mut self) -> Option<SparkEvent> {
        let to = self.pending_can_id.take()?;
        let from = self.can_id;
        self.can_id = to;
        self.params[param::CAN_ID as usize] = u32::from(to);
        (from != to).then_some(SparkEvent::CanIdChanged { from, to })
    }

    /// Re-addresses this SPARK if `unique_id` matches (SET_CAN_ID, a broadcast frame).
    pub fn handle_broadcast(&mut self, frame: &Frame) {
        if frame.id() != arb_id(api::SET_CAN_ID, 0) || self.firmware.is_legacy() {
            return;
        }
        if let Ok(f) = rev::decode(frame)
            && let SparkMessage::SetCanId { unique_id, can_id } = f.message
            && unique_id == self.unique_id
            && can_id <= 62
        {
            self.pending_can_id = Some(can_id);
        }
    }

    /// Runs the SPARK's control loop for `dt` (1 ms steps), driving the NEO.
    ///
    /// What the parameters do to the output, in order: the control mode's duty (closed loop
    /// through the slot's gains on the sensor parameter 9 selects, nothing with `NONE`); the
    /// closed-loop ramp (114, duty cycle per second; 0 = none); nominal voltage compensation
    /// (74 = 2: duty × 75 / bus voltage); Inverted (45) flips it; the smart current limit
    /// (59–61) caps the winding current, and so the torque, by capping the voltage across the
    /// winding; a NEO on a SPARK set to a brushed Motor Type (2 = 0) is not commutated and does
    /// not turn. Neutral output brakes or coasts per Idle Mode (6).
    pub fn control_step(&mut self, now: Duration, dt: f64, bus_voltage: f64) {
        let live = self.heartbeat_fresh(now) && !self.firmware.is_legacy();
        if !live && self.output_live {
            self.pid.reset();
        }
        self.output_live = live;
        let mut duty = match (live, self.setpoint) {
            (true, Some(sp)) => self.compute_duty(&sp, bus_voltage),
            _ => 0.0,
        };
        let closed_loop = self
            .setpoint
            .is_some_and(|sp| matches!(sp.control, ControlType::Position | ControlType::Velocity));
        let ramp = self.pf(param::CLOSED_LOOP_RAMP_RATE);
        if live && closed_loop && ramp > 0.0 {
            let step = ramp * dt;
            duty = duty.clamp(self.ramped_duty - step, self.ramped_duty + step);
        }
        self.ramped_duty = if live { duty } else { 0.0 };
        let nominal = self.pf(param::COMPENSATED_NOMINAL_VOLTAGE);
        if self.params[param::VOLTAGE_COMP_MODE as usize] == 2 && nominal > 0.0 && bus_voltage > 0.0
        {
            duty = (duty * nominal / bus_voltage).clamp(-1.0, 1.0);
        }
        if self.params[param::MOTOR_TYPE as usize] == 0 {
            duty = 0.0;
        }
        let brake = self.params[param::IDLE_MODE as usize] == 1;
        self.bus_voltage = bus_voltage;
        let voltage =
            (live && duty != 0.0).then(|| self.limit_current(self.sign() * duty * bus_voltage));
        self.applied_duty = voltage.map_or(0.0, |v| self.sign() * v / bus_voltage);
        self.motor.step(dt, voltage, brake);
    }

    /// The smart current limit at the rotor's speed, A: the stall limit (59) below the speed in
    /// Smart Current Config (61), then linearly to the free limit (60) at free speed (REVLib,
    /// `setSmartCurrentLimit(stallLimit, freeLimit, limitRPM)`: "RPM less than this value will
    /// be set to the stallLimit, RPM values greater than limitRPM will scale linearly to
    /// freeLimit"). A free limit of 0 is taken as the stall limit.
    #[must_use]
    pub fn current_limit_a(&self) -> f64 {
        let stall = f64::from(self.params[param::SMART_CURRENT_STALL_LIMIT as usize]);
        let free = match self.params[param::SMART_CURRENT_FREE_LIMIT as usize] {
            0 => stall,
            f => f64::from(f),
        };
        let limit_rpm = f64::from(self.params[param::SMART_CURRENT_CONFIG as usize]);
        let free_rpm = self.motor.params.free_speed_rpm;
        let rpm = self.motor.velocity_rpm.abs();
        if rpm <= limit_rpm || limit_rpm >= free_rpm {
            stall
        } else {
            let k = ((rpm - limit_rpm) / (free_rpm - limit_rpm)).min(1.0);
            stall + (free - stall) * k
        }
    }

    /// Caps the voltage across the winding so the current `(V − back-EMF) / R` stays within
    /// [`Self::current_limit_a`] (the NEO model's resistance and back-EMF, motor frame).
    fn limit_current(&self, volts: f64) -> f64 {
        let p = self.motor.params;
        let resistance = p.nominal_voltage / p.stall_current;
        let back_emf = self.motor.velocity_rpm * p.nominal_voltage / p.free_speed_rpm;
        let headroom = self.current_limit_a() * resistance;
        volts.clamp(back_emf - headroom, back_emf + headroom)
    }

    fn compute_duty(&mut self, sp: &Setpoint, vbus: f64) -> f64 {
        let base = 13 + (sp.slot as u8 & 3) * 8;
        let g = PidGains {
            p: self.pf(base),
            i: self.pf(base + 1),
            d: self.pf(base + 2),
            f: self.pf(base + 3),
            i_zone: self.pf(base + 4),
            out_min: self.pf(base + 6),
            out_max: self.pf(base + 7),
        };
        let ff = if sp.arb_ff_is_duty {
            sp.arb_ff
        } else {
            sp.arb_ff / vbus
        };
        let duty = match sp.control {
            ControlType::DutyCycle => sp.value + ff,
            ControlType::Voltage => sp.value / vbus + ff,
            ControlType::Current => {
                // V = I·R + back-EMF, R = V_nom / I_stall, back-EMF = ω / Kv (logical direction).
                let p = self.motor.params;
                let resistance = p.nominal_voltage / p.stall_current;
                let back_emf =
                    self.sign() * self.motor.velocity_rpm * p.nominal_voltage / p.free_speed_rpm;
                (sp.value * resistance + back_emf) / vbus + ff
            }
            ControlType::Velocity => {
                let Some(measured) = self.closed_loop_velocity() else {
                    return 0.0;
                };
                let err = sp.value - measured;
                self.pid.update(&g, sp.value, err) + ff
            }
            ControlType::Position => {
                let Some(measured) = self.closed_loop_position() else {
                    return 0.0;
                };
                let err = if self.pb(param::POSITION_WRAP_ENABLE) {
                    wrapped_error(
                        sp.value,
                        measured,
                        self.pf(param::POSITION_WRAP_MIN),
                        self.pf(param::POSITION_WRAP_MAX),
                    )
                } else {
                    sp.value - measured
                };
                self.pid.update(&g, sp.value, err) + ff
            }
        };
        duty.clamp(-1.0, 1.0)
    }

    /// The position the PID reads: parameter 9 (REV's `Sensor` enum) selects MAIN_ENCODER (1),
    /// ANALOG (2), ALT_ENCODER (3: none is fitted here, so it reads 0) or DUTY_CYCLE (4).
    /// NONE (0, REV's factory value) gives the loop nothing to close on: `None`, and the
    /// closed-loop modes output nothing.
    fn closed_loop_position(&self) -> Option<f64> {
        Some(match self.params[param::CLOSED_LOOP_SENSOR as usize] {
            1 => self.encoder_position(),
            2 => self.analog_sensor().map_or(0.0, |a| a.2),
            4 => self.duty_cycle_encoder().map_or(0.0, |d| d.0),
            3 => 0.0,
            _ => return None,
        })
    }

    /// The velocity the PID reads, from the same sensor as [`Self::closed_loop_position`].
    fn closed_loop_velocity(&self) -> Option<f64> {
        Some(match self.params[param::CLOSED_LOOP_SENSOR as usize] {
            1 => self.encoder_velocity(),
            2 => self.analog_sensor().map_or(0.0, |a| a.1),
            4 => self.duty_cycle_encoder().map_or(0.0, |d| d.1),
            3 => 0.0,
            _ => return None,
        })
    }

    fn period(&self, schedule: usize) -> Duration {
        match schedule {
            0..=7 => Duration::from_millis(u64::from(
                self.params[param::STATUS_0_PERIOD as usize + schedule].max(1),
            )),
            UNIQUE => Duration::from_secs(2),
            _ => Duration::from_secs(1),
        }
    }

    /// Sends every periodic frame due at or before `now`.
    pub fn periodic(&mut self, now: Duration, out: &mut Vec<Frame>) {
        if let Some(t) = self.persist_due
            && now >= t
        {
            self.persist_due = None;
            self.emit(out, &SparkMessage::PersistParametersResponse { result: 0 });
        }
        if self.firmware.is_legacy() {
            self.periodic_legacy(now, out);
            return;
        }
        let enabled = self.effective_statuses();
        for s in 0..SCHEDULES {
            if self.next_due[s] > now {
                continue;
            }
            let on = match s {
                0..=7 => enabled >> s & 1 == 1,
                _ => true,
            };
            let period = self.period(s);
            // Catch up without bursting: the next frame is one period after the later of the
            // due time and now minus a period.
            self.next_due[s] = (self.next_due[s] + period).max(now + period / 2);
            if on {
                self.send_status(s, out);
            }
        }
    }

    fn send_status(&mut self, s: usize, out: &mut Vec<Frame>) {
        use SparkMessage as M;
        let msg = match s {
            0 => M::Status0(Status0 {
                applied_output: self.applied_duty,
                voltage: self.bus_voltage,
                current: self.motor.current_a,
                motor_temperature: 25,
                inverted: self.pb(param::INVERTED),
                primary_heartbeat_lock: self.primary_lock,
                ..Status0::default()
            }),
            1 => {
                // "has reset" warning (bit 6 of the warnings), active and sticky, from power-up
                // until CLEAR_FAULTS.
                let reset = if self.has_reset { 1 << 6 } else { 0 };
                M::Status1(Status1 {
                    warnings: reset,
                    sticky_warnings: reset,
                    ..Status1::default()
                })
            }
            2 => M::Status2(EncoderStatus {
                velocity: self.encoder_velocity() as f32,
                position: self.encoder_position() as f32,
            }),
            3 => {
                let (analog_voltage, analog_velocity, pos) =
                    self.analog_sensor().unwrap_or_default();
                M::Status3(Status3 {
                    analog_voltage,
                    analog_velocity,
                    analog_position: pos as f32,
                })
            }
            4 => M::Status4(EncoderStatus::default()),
            5 => {
                let (pos, vel) = self.duty_cycle_encoder().unwrap_or_default();
                M::Status5(EncoderStatus {
                    velocity: vel as f32,
                    position: pos as f32,
                })
            }
            6 => M::Status6(match self.sensors.duty_cycle {
                // A REV Through Bore's PWM period is 1025 μs (~975 Hz).
                Some((raw, _)) => Status6 {
                    unadjusted_duty_cycle: raw,
                    period_us: 1025,
                    no_signal: false,
                },
                None => Status6 {
                    no_signal: true,
                    ..Status6::default()
                },
            }),
            7 => M::Status7 {
                i_accumulation: self.pid.i_accum as f32,
            },
            UNIQUE => M::UniqueIdBroadcast {
                unique_id: self.unique_id,
            },
            // LEGACY_STATUS_0 from fw 25+: REV's placeholder, all fault bits set, output 0.
            _ => M::LegacyStatus0(rev::LegacyStatus0 {
                applied_output: 0,
                faults_and_sticky_faults: u32::MAX,
                other_signals: 0,
            }),
        };
        self.emit(out, &msg);
    }

    /// Firmware 24.x: legacy periodic status 0 (10 ms), 1 and 2 (20 ms), PROTOCOLS.md §2.3.
    fn periodic_legacy(&mut self, now: Duration, out: &mut Vec<Frame>) {
        for (s, ms) in [(0usize, 10u64), (1, 20), (2, 20)] {
            if self.next_due[s] > now {
                continue;
            }
            let period = Duration::from_millis(ms);
            self.next_due[s] = (self.next_due[s] + period).max(now + period / 2);
            let mut w = 0u64;
            match s {
                0 => bits::put(&mut w, 0, 16, 0),
                1 => {
                    bits::put_f32(&mut w, 0, self.motor.velocity_rpm as f32);
                    bits::put(&mut w, 32, 8, 25);
                    bits::put(&mut w, 40, 12, 12 * 128);
                }
                _ => bits::put_f32(&mut w, 0, self.motor.position_rot as f32),
            }
            self.send(out, api::LEGACY_STATUS_0 + s as u16, &bits::bytes(w, 8));
        }
    }

    /// The earliest time a periodic frame or a deferred response is due.
    #[must_use]
    pub fn next_due(&self) -> Duration {
        let mut t = self.next_due.iter().copied().min().unwrap_or(Duration::MAX);
        if let Some(p) = self.persist_due {
            t = t.min(p);
        }
        t
    }

    /// Power-cycles the SPARK at `now`: persisted parameters come back, runtime state clears
    /// (status enables, heartbeat lock, setpoint, encoder zero).
    pub fn power_cycle(&mut self, now: Duration) {
        self.params = self.persisted;
        self.can_id = self.params[param::CAN_ID as usize] as u8;
        self.statuses_enabled = 0b11;
        self.next_due = [now; SCHEDULES];
        self.last_secondary_hb = None;
        self.last_primary_hb = None;
        self.primary_lock = false;
        self.setpoint = None;
        self.pid.reset();
        self.ramped_duty = 0.0;
        self.encoder_zero = self.sign() * self.motor.position_rot;
        self.identify_until = None;
        self.has_reset = true;
        self.persist_due = None;
        self.pending_can_id = None;
    }
}

/// Whether a SPARK takes `bits` for parameter `id` (REV's table: a defined, writable parameter,
/// and a value in range), i.e. whether PARAMETER_WRITE would answer Success.
#[must_use]
pub fn accepts(id: u8, bits: u32) -> bool {
    param_def(id).is_some_and(|d| d.writable && valid_value(id, d.ty, bits))
}

/// Range checks a real SPARK applies (enumerations, booleans, CAN IDs, finite floats).
fn valid_value(p: u8, ty: ParamType, value: u32) -> bool {
    match ty {
        ParamType::Bool => value <= 1,
        ParamType::Float => f32::from_bits(value).is_finite(),
        ParamType::Int => true,
        ParamType::Uint => match p {
            param::CAN_ID => value <= 62,
            param::MOTOR_TYPE | param::IDLE_MODE => value <= 1,
            param::CONTROL_TYPE => value <= 7,
            param::CLOSED_LOOP_SENSOR => value <= 4,
            158..=165 => (1..=65_535).contains(&value),
            _ => true,
        },
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact binary fractions, compared exactly on purpose
mod tests {
    use super::*;

    const ID: u8 = 7;
    const MS: Duration = Duration::from_millis(1);

    fn spark() -> SparkSim {
        SparkSim::new(
            ID,
            0xDEAD_BEEF,
            Firmware::CURRENT,
            NeoParams::STEER,
            Duration::ZERO,
            Duration::ZERO,
        )
    }

    fn cmd(api: u16, data: &[u8]) -> Frame {
        Frame::extended(arb_id(api, ID), data).unwrap()
    }

    /// An 8-byte setpoint frame (REV: SETPOINT f32, no feedforward, slot 0).
    fn setpoint(api: u16, value: f32) -> Frame {
        let mut d = value.to_le_bytes().to_vec();
        d.extend_from_slice(&[0; 4]);
        cmd(api, &d)
    }

    fn hb() -> Frame {
        Frame::extended(SECONDARY_HEARTBEAT_ID, &(1u64 << ID).to_le_bytes()).unwrap()
    }

    /// Runs the SPARK for `ms` milliseconds, sending a secondary heartbeat every 20 ms while
    /// `heartbeat_until` has not passed; returns every frame it sent.
    fn run(
        s: &mut SparkSim,
        from: Duration,
        ms: u64,
        heartbeat_until: Option<Duration>,
    ) -> Vec<Frame> {
        let mut out = Vec::new();
        for k in 0..ms {
            let now = from + MS * k as u32;
            if heartbeat_until.is_some_and(|t| now < t) && k % 20 == 0 {
                s.handle(now, &hb(), &mut out);
            }
            s.control_step(now, 0.001, 12.0);
            s.periodic(now, &mut out);
        }
        out
    }

    fn count(frames: &[Frame], api: u16) -> usize {
        frames.iter().filter(|f| f.id() == arb_id(api, ID)).count()
    }

    // spark-frames-2.0.0-dev.11: STATUS_0 10 ms, STATUS_1 250 ms, UNIQUE_ID_BROADCAST 2000 ms and
    // LEGACY_STATUS_0 1000 ms are enabled by default; STATUS_2..7 are not.
    #[test]
    fn default_periodic_frames_at_rev_default_periods() {
        let mut s = spark();
        let out = run(&mut s, Duration::ZERO, 2000, None);
        assert_eq!(count(&out, api::STATUS_0), 200);
        assert_eq!(count(&out, api::STATUS_0 + 1), 8);
        assert_eq!(count(&out, api::UNIQUE_ID_BROADCAST), 1);
        assert_eq!(count(&out, api::LEGACY_STATUS_0), 2);
        for n in 2..8 {
            assert_eq!(
                count(&out, api::STATUS_0 + n),
                0,
                "STATUS_{n} must be off by default"
            );
        }
        let uid = out
            .iter()
            .find(|f| f.id() == arb_id(api::UNIQUE_ID_BROADCAST, ID))
            .unwrap();
        assert_eq!(uid.data(), &0xDEAD_BEEFu32.to_le_bytes());
        let legacy = out
            .iter()
            .find(|f| f.id() == arb_id(api::LEGACY_STATUS_0, ID))
            .unwrap();
        assert_eq!(&legacy.data()[2..6], &[0xFF; 4], "all fault bits set");
    }

    // PROTOCOLS.md §2.6: `02050401#24002400` enables STATUS_2 and STATUS_5; the response is
    // [result, specified mask u16, full enabled bitfield u16].
    #[test]
    fn set_statuses_enabled_response_bits() {
        let mut s = spark();
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &cmd(api::SET_STATUSES_ENABLED, &[0x24, 0, 0x24, 0]),
            &mut out,
        );
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].id(), 0x0205_0447);
        assert_eq!(out[0].data(), &[0, 0x24, 0x00, 0x27, 0x00]);
        let frames = run(&mut s, Duration::ZERO, 100, None);
        assert_eq!(count(&frames, api::STATUS_0 + 2), 5);
        assert_eq!(count(&frames, api::STATUS_0 + 5), 5);
        assert_eq!(count(&frames, api::STATUS_0 + 3), 0);
        // Turning STATUS_0 off and STATUS_2 off again: mask 0x05, values 0.
        out.clear();
        s.handle(
            Duration::ZERO,
            &cmd(api::SET_STATUSES_ENABLED, &[0x05, 0, 0, 0]),
            &mut out,
        );
        assert_eq!(out[0].data(), &[0, 0x05, 0x00, 0x22, 0x00]);
        // A malformed request (wrong length) is result 1, nothing changed.
        out.clear();
        s.handle(
            Duration::ZERO,
            &cmd(api::SET_STATUSES_ENABLED, &[0xFF, 0]),
            &mut out,
        );
        assert_eq!(out[0].data(), &[1, 0, 0, 0x22, 0x00]);
    }

    #[test]
    fn force_enable_parameter_pins_a_status_frame_on() {
        let mut s = spark();
        let mut out = Vec::new();
        // Param 188 = Force Enable Status 2 (BOOL) = true.
        s.handle(
            Duration::ZERO,
            &cmd(api::PARAMETER_WRITE, &[188, 1, 0, 0, 0]),
            &mut out,
        );
        assert_eq!(out[0].data(), &[188, 4, 1, 0, 0, 0, 0]);
        let frames = run(&mut s, Duration::ZERO, 100, None);
        assert_eq!(count(&frames, api::STATUS_0 + 2), 5);
        // Masking STATUS_2 off cannot override the force-enable.
        out.clear();
        s.handle(
            Duration::ZERO,
            &cmd(api::SET_STATUSES_ENABLED, &[0x04, 0, 0, 0]),
            &mut out,
        );
        assert_eq!(out[0].data()[3] & 0x04, 0x04);
    }

    // PROTOCOLS.md §2.1: result codes 0 Success, 1 Invalid ID, 3 Access Mode, 4 Invalid; the
    // response carries the *current* value, the old one on failure.
    #[test]
    fn parameter_write_result_codes() {
        let mut s = spark();
        let mut out = Vec::new();
        let mut write = |s: &mut SparkSim, p: u8, v: u32| {
            out.clear();
            let mut d = vec![p];
            d.extend_from_slice(&v.to_le_bytes());
            s.handle(Duration::ZERO, &cmd(api::PARAMETER_WRITE, &d), &mut out);
            assert_eq!(out.len(), 1);
            assert_eq!(out[0].id(), arb_id(api::PARAMETER_WRITE_RESPONSE, ID));
            out[0].data().to_vec()
        };
        // §2.6 worked example: idle mode = BRAKE → `06 02 01 00 00 00 00`.
        assert_eq!(write(&mut s, 6, 1), [6, 2, 1, 0, 0, 0, 0]);
        assert_eq!(write(&mut s, 4, 1), [4, 0, 0, 0, 0, 0, result::INVALID_ID]);
        assert_eq!(
            write(&mut s, 255, 1),
            [255, 0, 0, 0, 0, 0, result::INVALID_ID]
        );
        assert_eq!(write(&mut s, 1, 0), [1, 2, 1, 0, 0, 0, result::ACCESS_MODE]);
        assert_eq!(write(&mut s, 6, 9), [6, 2, 1, 0, 0, 0, result::INVALID]);
        assert_eq!(write(&mut s, 45, 2), [45, 4, 0, 0, 0, 0, result::INVALID]);
        let nan = f32::NAN.to_bits();
        let one = 1.0f32.to_bits().to_le_bytes();
        assert_eq!(
            write(&mut s, 112, nan),
            [112, 3, one[0], one[1], one[2], one[3], result::INVALID]
        );
        assert_eq!(write(&mut s, 0, 63)[6], result::INVALID);
        assert_eq!(s.param(6), 1);
    }

    #[test]
    fn read_pairs_and_types() {
        let mut s = spark();
        let mut out = Vec::new();
        // READ_PARAMETER_112_AND_113: api 0x0F0 + 56.
        s.handle(
            Duration::ZERO,
            &Frame::remote(arb_id(0x0F0 + 56, ID), 8).unwrap(),
            &mut out,
        );
        let one = 1.0f32.to_bits().to_le_bytes();
        assert_eq!(out[0].data(), [one, one].concat().as_slice());
        // GET_PARAMETER_0_TO_15_TYPES: 0 Uint, 1 Uint, 2 Uint, 3 Float, 4 unused, 13 Float.
        out.clear();
        s.handle(
            Duration::ZERO,
            &Frame::remote(arb_id(0x0D0, ID), 8).unwrap(),
            &mut out,
        );
        let w = bits::load(out[0].data());
        let ty = |k: u32| bits::get(w, k * 4, 4);
        assert_eq!((ty(0), ty(1), ty(3), ty(4), ty(13)), (2, 2, 3, 0, 3));
    }

    #[test]
    fn persist_answers_after_a_delay_and_survives_power_cycle() {
        let mut s = spark();
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &cmd(api::PARAMETER_WRITE, &[6, 1, 0, 0, 0]),
            &mut out,
        );
        s.handle(
            Duration::ZERO,
            &cmd(api::PARAMETER_WRITE, &[45, 1, 0, 0, 0]),
            &mut out,
        );
        s.handle(
            Duration::ZERO,
            &cmd(api::PERSIST_PARAMETERS, &[0xA3, 0x3A]),
            &mut out,
        );
        s.handle(
            Duration::ZERO,
            &cmd(api::PARAMETER_WRITE, &[112, 0, 0, 0, 0x40]),
            &mut out,
        );
        let frames = run(&mut s, Duration::ZERO, 300, None);
        let resp: Vec<_> = frames
            .iter()
            .filter(|f| f.id() == arb_id(api::PERSIST_PARAMETERS_RESPONSE, ID))
            .collect();
        assert_eq!(resp.len(), 1);
        assert_eq!(resp[0].data(), &[0]);
        s.power_cycle(Duration::from_secs(1));
        assert_eq!(s.param(6), 1);
        assert_eq!(s.param(45), 1);
        assert_eq!(
            s.param(112),
            1.0f32.to_bits(),
            "written after the persist: lost on power cycle"
        );
        out.clear();
        s.handle(
            Duration::ZERO,
            &cmd(api::PERSIST_PARAMETERS, &[0x00, 0x3A]),
            &mut out,
        );
        assert_eq!(out[0].data(), &[1], "wrong magic is refused");
    }

    #[test]
    fn firmware_version_answers_rtr_with_big_endian_build() {
        let mut s = spark();
        s.firmware = Firmware {
            major: 26,
            minor: 1,
            build: 0x0105,
            debug: false,
            hw_rev: 3,
        };
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &Frame::remote(arb_id(api::GET_FIRMWARE_VERSION, ID), 8).unwrap(),
            &mut out,
        );
        assert_eq!(out[0].id(), 0x0205_2607);
        assert_eq!(out[0].data(), &[26, 1, 0x01, 0x05, 0, 3, 0, 0]);
    }

    // PROTOCOLS.md §2.4 / frc-docs: outputs stop when the heartbeat is 100 ms old.
    #[test]
    fn heartbeat_timeout_disables_within_100_ms() {
        let mut s = spark();
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 0.5),
            &mut out,
        );
        // No heartbeat yet: neutral.
        run(&mut s, Duration::ZERO, 50, None);
        assert!(!s.output_live() && s.motor.velocity_rpm.abs() < 1e-9);
        // Heartbeats every 20 ms from 50 ms until t = 500 ms (the last one at 490 ms).
        run(&mut s, MS * 50, 450, Some(MS * 500));
        assert!(s.output_live());
        assert!((s.applied_output() - 0.5).abs() < 1e-9);
        assert!(s.motor.velocity_rpm > 2000.0);
        // Heartbeats stop: live at 589 ms, neutral from 590 ms (100 ms after the last).
        let mut t = MS * 500;
        while t < MS * 590 {
            s.control_step(t, 0.001, 12.0);
            assert!(s.output_live(), "still fresh at {t:?}");
            t += MS;
        }
        s.control_step(t, 0.001, 12.0);
        assert!(!s.output_live());
        assert_eq!(s.applied_output(), 0.0);
    }

    // PROTOCOLS.md §2.4: the secondary heartbeat is 0x02052C80; §1.6: the roboRIO's 0x01011840.
    #[test]
    fn heartbeat_ids_per_the_references() {
        assert_eq!(SECONDARY_HEARTBEAT_ID, 0x0205_2C80);
        assert_eq!(ROBORIO_HEARTBEAT_ID, 0x0101_1840);
        assert_eq!(HEARTBEAT_TIMEOUT, Duration::from_millis(100));
    }

    #[test]
    fn heartbeat_for_other_ids_does_not_enable() {
        let mut s = spark();
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 0.5),
            &mut out,
        );
        let other = Frame::extended(SECONDARY_HEARTBEAT_ID, &(1u64 << 3).to_le_bytes()).unwrap();
        s.handle(Duration::ZERO, &other, &mut out);
        s.control_step(Duration::ZERO, 0.001, 12.0);
        assert!(!s.output_live());
    }

    #[test]
    fn roborio_heartbeat_locks_out_the_secondary_heartbeat() {
        let mut s = spark();
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 0.2),
            &mut out,
        );
        // A disabled roboRIO (watchdog clear).
        let rio = Frame::extended(ROBORIO_HEARTBEAT_ID, &[0; 8]).unwrap();
        assert_eq!(
            s.handle(Duration::ZERO, &rio, &mut out),
            Some(SparkEvent::LockedToRoborio)
        );
        s.handle(Duration::ZERO, &hb(), &mut out);
        s.control_step(Duration::ZERO, 0.001, 12.0);
        assert!(
            !s.output_live(),
            "secondary heartbeat must be ignored once locked"
        );
        out.clear();
        s.periodic(Duration::ZERO, &mut out);
        let st0 = out
            .iter()
            .find(|f| f.id() == arb_id(api::STATUS_0, ID))
            .unwrap();
        assert_eq!(
            bits::get(bits::load(st0.data()), 53, 1),
            1,
            "PRIMARY_HEARTBEAT_LOCK"
        );
        // The roboRIO enables (watchdog bit, data[4] bit 4).
        let enabled = Frame::extended(ROBORIO_HEARTBEAT_ID, &[0, 0, 0, 0, 0x12, 0, 0, 0]).unwrap();
        s.handle(MS, &enabled, &mut out);
        s.control_step(MS, 0.001, 12.0);
        assert!(s.output_live());
        // Still locked after the roboRIO goes away, until a power cycle.
        s.control_step(MS * 200, 0.001, 12.0);
        assert!(!s.output_live() && s.heartbeat_locked());
        s.power_cycle(MS * 300);
        assert!(!s.heartbeat_locked());
    }

    #[test]
    fn broadcast_disable_stops_output_at_once() {
        let mut s = spark();
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 0.2),
            &mut out,
        );
        s.handle(Duration::ZERO, &hb(), &mut out);
        s.control_step(Duration::ZERO, 0.001, 12.0);
        assert!(s.output_live());
        s.handle(
            MS,
            &Frame::extended(BROADCAST_DISABLE_ID, &[]).unwrap(),
            &mut out,
        );
        s.control_step(MS, 0.001, 12.0);
        assert!(!s.output_live());
    }

    // The seed: "We set the Kp to 0.25 and the spin was very snappy."
    #[test]
    fn position_control_with_seed_kp_converges_and_reports_converted_units() {
        let mut s = spark();
        s.left_persisted_f32(param::P0, 0.25);
        s.left_persisted_f32(param::POSITION_FACTOR, 2.0);
        s.left_persisted(param::CLOSED_LOOP_SENSOR, 1);
        let mut out = Vec::new();
        // Target 10 converted units = 5 rotor rotations.
        s.handle(
            Duration::ZERO,
            &setpoint(api::POSITION_SETPOINT, 10.0),
            &mut out,
        );
        run(&mut s, Duration::ZERO, 2000, Some(MS * 2000));
        assert!(
            (s.encoder_position() - 10.0).abs() < 0.05,
            "{}",
            s.encoder_position()
        );
        assert!((s.motor.position_rot - 5.0).abs() < 0.03);
        assert_eq!(s.param(param::CONTROL_TYPE), 3);
        // STATUS_2 carries the converted position.
        out.clear();
        s.handle(
            Duration::ZERO,
            &cmd(api::SET_STATUSES_ENABLED, &[4, 0, 4, 0]),
            &mut out,
        );
        let frames = run(&mut s, MS * 2000, 30, Some(MS * 2100));
        let st2 = frames
            .iter()
            .find(|f| f.id() == arb_id(api::STATUS_0 + 2, ID))
            .unwrap();
        let pos = bits::get_f32(bits::load(st2.data()), 32);
        assert!((f64::from(pos) - 10.0).abs() < 0.05);
    }

    #[test]
    fn velocity_control_and_inversion() {
        let mut s = spark();
        s.left_persisted_f32(param::P0, 0.0002);
        s.left_persisted_f32(param::P0 + 3, 1.0 / 5676.0);
        s.left_persisted(param::INVERTED, 1);
        s.left_persisted(param::CLOSED_LOOP_SENSOR, 1);
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::VELOCITY_SETPOINT, 3000.0),
            &mut out,
        );
        run(&mut s, Duration::ZERO, 1000, Some(MS * 1000));
        assert!(
            (s.encoder_velocity() - 3000.0).abs() < 30.0,
            "{}",
            s.encoder_velocity()
        );
        assert!(
            s.motor.velocity_rpm < -2900.0,
            "inverted: the rotor turns the other way"
        );
    }

    /// REV's factory column (SparkParameters-v0.1.2): P 0 = 0 and Closed Loop Control Sensor =
    /// NONE. A position setpoint on a SPARK out of the box moves nothing; it takes both the
    /// gain and the sensor.
    #[test]
    fn factory_fresh_position_control_does_not_move_until_configured() {
        let mut s = spark();
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::POSITION_SETPOINT, 5.0),
            &mut out,
        );
        run(&mut s, Duration::ZERO, 500, Some(MS * 500));
        assert!(s.motor.position_rot.abs() < 1e-9, "factory P 0 = 0");
        // A gain but no sensor: still nothing to close the loop on.
        s.left_persisted_f32(param::P0, 0.25);
        run(&mut s, MS * 500, 500, Some(MS * 1000));
        assert!(s.motor.position_rot.abs() < 1e-9, "sensor NONE");
        s.left_persisted(param::CLOSED_LOOP_SENSOR, 1);
        run(&mut s, MS * 1000, 1500, Some(MS * 2500));
        assert!(
            (s.motor.position_rot - 5.0).abs() < 0.05,
            "{}",
            s.motor.position_rot
        );
    }

    #[test]
    fn smart_current_limit_caps_the_winding_current() {
        let mut s = spark();
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 1.0),
            &mut out,
        );
        // Factory limit 80 A, below the NEO's 105 A stall current.
        run(&mut s, Duration::ZERO, 1, Some(MS));
        assert!(
            (70.0..=80.0).contains(&s.motor.current_a),
            "{}",
            s.motor.current_a
        );
        assert!(s.applied_output() < 0.8, "{}", s.applied_output());
        let mut t = spark();
        t.left_persisted(param::SMART_CURRENT_STALL_LIMIT, 20);
        t.left_persisted(param::SMART_CURRENT_FREE_LIMIT, 20);
        t.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 1.0),
            &mut out,
        );
        let mut peak: f64 = 0.0;
        for k in 0..300 {
            run(&mut t, MS * k, 1, Some(MS * 300));
            peak = peak.max(t.motor.current_a);
        }
        assert!(peak <= 20.0 + 1e-6, "peak {peak} A");
        assert!(
            t.motor.velocity_rpm > 5000.0,
            "it still reaches speed, more slowly"
        );
        // Limited torque: slower to speed than with the factory limit.
        let mut u = spark();
        u.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 1.0),
            &mut out,
        );
        let mut t = spark();
        t.left_persisted(param::SMART_CURRENT_STALL_LIMIT, 20);
        t.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 1.0),
            &mut out,
        );
        run(&mut u, Duration::ZERO, 20, Some(MS * 20));
        run(&mut t, Duration::ZERO, 20, Some(MS * 20));
        assert!(
            t.motor.velocity_rpm < u.motor.velocity_rpm * 0.5,
            "{} vs {}",
            t.motor.velocity_rpm,
            u.motor.velocity_rpm
        );
    }

    #[test]
    fn closed_loop_ramp_and_voltage_compensation_shape_the_output() {
        // Ramp 2 duty cycle per second: a big position error reaches full output after 0.5 s.
        let mut s = spark();
        s.left_persisted_f32(param::P0, 1.0);
        s.left_persisted(param::CLOSED_LOOP_SENSOR, 1);
        s.left_persisted_f32(param::CLOSED_LOOP_RAMP_RATE, 2.0);
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::POSITION_SETPOINT, 100.0),
            &mut out,
        );
        run(&mut s, Duration::ZERO, 100, Some(MS * 100));
        assert!(
            (s.applied_output() - 0.2).abs() < 0.01,
            "{}",
            s.applied_output()
        );
        // Duty setpoints are open loop: no ramp (that is Open Loop Ramp Rate, not set here).
        let mut v = spark();
        v.left_persisted_f32(param::CLOSED_LOOP_RAMP_RATE, 2.0);
        v.left_persisted(param::VOLTAGE_COMP_MODE, 2);
        v.left_persisted_f32(param::COMPENSATED_NOMINAL_VOLTAGE, 6.0);
        v.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 0.5),
            &mut out,
        );
        run(&mut v, Duration::ZERO, 200, Some(MS * 200));
        // Half of 6 V on a 12 V bus: a quarter of the bus.
        assert!(
            (v.applied_output() - 0.25).abs() < 1e-9,
            "{}",
            v.applied_output()
        );
    }

    #[test]
    fn a_neo_on_a_spark_set_to_brushed_does_not_turn() {
        let mut s = spark();
        s.left_persisted(param::MOTOR_TYPE, 0);
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::DUTY_CYCLE_SETPOINT, 0.5),
            &mut out,
        );
        run(&mut s, Duration::ZERO, 200, Some(MS * 200));
        assert!(s.motor.velocity_rpm.abs() < 1e-9);
    }

    #[test]
    fn current_setpoint_holds_the_current_at_stall_and_while_turning() {
        let mut s = spark();
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &setpoint(api::CURRENT_SETPOINT, 10.0),
            &mut out,
        );
        run(&mut s, Duration::ZERO, 1, Some(MS));
        assert!(
            (s.motor.current_a - 10.0).abs() < 0.5,
            "{}",
            s.motor.current_a
        );
        run(&mut s, MS, 200, Some(MS * 201));
        assert!(s.motor.velocity_rpm > 100.0);
        assert!(
            (s.motor.current_a - 10.0).abs() < 0.5,
            "{}",
            s.motor.current_a
        );
    }

    #[test]
    fn identify_and_set_can_id_by_unique_id() {
        let mut s = spark();
        let mut out = Vec::new();
        assert!(!s.identifying(Duration::ZERO));
        s.handle(Duration::ZERO, &cmd(api::IDENTIFY, &[]), &mut out);
        assert!(s.identifying(Duration::from_secs(1)));
        assert!(!s.identifying(Duration::from_secs(6)));
        s.handle(
            Duration::ZERO,
            &cmd(api::IDENTIFY_UNIQUE_SPARK, &1u32.to_le_bytes()),
            &mut out,
        );
        assert!(
            !s.identifying(Duration::from_secs(6)),
            "another SPARK's unique ID"
        );
        let mut d = 0xDEAD_BEEFu32.to_le_bytes().to_vec();
        d.push(12);
        s.handle_broadcast(&Frame::extended(arb_id(api::SET_CAN_ID, 0), &d).unwrap());
        assert_eq!(
            s.settle(),
            Some(SparkEvent::CanIdChanged { from: 7, to: 12 })
        );
        assert_eq!(s.can_id(), 12);
    }

    #[test]
    fn legacy_firmware_speaks_only_the_legacy_frame_set() {
        let mut s = SparkSim::new(
            ID,
            1,
            Firmware::LEGACY,
            NeoParams::STEER,
            Duration::ZERO,
            Duration::ZERO,
        );
        let mut out = Vec::new();
        s.handle(
            Duration::ZERO,
            &cmd(api::PARAMETER_WRITE, &[6, 1, 0, 0, 0]),
            &mut out,
        );
        s.handle(
            Duration::ZERO,
            &cmd(api::SET_STATUSES_ENABLED, &[4, 0, 4, 0]),
            &mut out,
        );
        assert!(out.is_empty());
        s.handle(
            Duration::ZERO,
            &Frame::remote(arb_id(api::GET_FIRMWARE_VERSION, ID), 8).unwrap(),
            &mut out,
        );
        assert_eq!(out[0].data()[0], 24);
        let frames = run(&mut s, Duration::ZERO, 100, None);
        assert_eq!(count(&frames, api::STATUS_0), 0);
        assert_eq!(count(&frames, api::LEGACY_STATUS_0), 10);
        assert_eq!(count(&frames, api::LEGACY_STATUS_1), 5);
    }
}
