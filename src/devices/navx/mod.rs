//! Kauai Labs navX (navX-MXP, navX-Micro, navX2) over its USB serial port: the protocol.
//!
//! Every fact here is from Kauai Labs' own protocol headers — `IMUProtocol.h`, `AHRSProtocol.h`,
//! `IMURegisters.h` in github.com/kauailabs/navxmxp (firmware and host libraries share them) —
//! and their serial-protocol page (pdocs.kauailabs.com/navx-mxp/advanced/serial-protocol/), as
//! summarised in `../shared/reference/GYRO.md` §1. The code is ours.
//!
//! # Framing
//! * ASCII: `'!' <id> <body> <checksum: 2 hex> '\r' '\n'`, a fixed length per message id.
//! * Binary: `'!' '#' <len> <id> <body> <checksum> '\r' '\n'`, where `len` is the total length
//!   minus 2 (it counts from itself through the CR LF). Binary bodies may contain `!`, CR and LF,
//!   so a binary packet is always sized by `len`, never by looking for CR LF.
//! * The checksum is the 8-bit sum of every byte before it (from `!`), written as two uppercase
//!   hex digits (`IMUProtocol.h` `encodeTermination`); decoding accepts `0-9A-F` only, as the
//!   firmware's `decodeUint8` does.
//!
//! # Numbers
//! ASCII floats are 7 characters: a sign (`-` or a space), `%03d.%02d`, hundredths truncated.
//! ASCII integers are uppercase hex (`%04X`, `%02X`). Binary values are little-endian two's
//! complement: hundredths (`i16/100`), thousandths (`i16/1000`), 16:16 fixed point
//! (`i32/65536`), quaternion components `/16384`.
//!
//! # Direction
//! The navX's yaw is **clockwise positive**, in degrees, wrapped to ±180 (Kauai Labs orientation
//! page: "Z (Yaw) … + Clockwise"); [`driver`] unwraps it and turns it counter-clockwise positive.
//!
//! [`Decoder`] takes bytes as they arrive (packets torn across reads, noise between packets) and
//! counts the packets it had to throw away; [`Message::encode`] writes every message (the
//! simulator's navX speaks through it; the decoder's tests use hand-built bytes instead).

pub mod driver;

use std::fmt;

/// The navX's USB vendor ID (`STMicroelectronics`), as sysfs writes it (KL `usbd_desc.c`).
pub const USB_VENDOR_ID: &str = "0483";
/// The navX's USB product ID (STM32 virtual COM port), as sysfs writes it.
pub const USB_PRODUCT_ID: &str = "5740";

/// Every message starts with this (`PACKET_START_CHAR`).
pub const START: u8 = b'!';
/// The second byte of a binary message (`BINARY_PACKET_INDICATOR_CHAR`).
pub const BINARY: u8 = b'#';
/// The update rates the firmware accepts (`MIN_SAMPLE_RATE_HZ`, `MAX_SAMPLE_RATE_HZ`).
pub const MIN_RATE_HZ: u8 = 4;
pub const MAX_RATE_HZ: u8 = 200;
/// The motion processor's sample clock: a requested rate is realised as `200 / (200 / r)`
/// (KL `AHRS.cpp` `GetActualUpdateRateInternal`).
pub const SAMPLE_CLOCK_HZ: u8 = 200;
/// The longest message a decoder accepts: `len` is one byte, so `255 + 2`.
pub const MAX_MESSAGE: usize = 257;
/// The longest ASCII message (`'s'` and `'g'`, 46 bytes).
const MAX_ASCII: usize = 46;

/// Message ids (`IMUProtocol.h`, `AHRSProtocol.h`).
pub mod id {
    /// Yaw/pitch/roll update (ASCII).
    pub const YPR: u8 = b'y';
    /// Raw gyro/accel/mag update (ASCII).
    pub const RAW: u8 = b'g';
    /// AHRS update (binary).
    pub const AHRS: u8 = b'a';
    /// AHRS + position update (binary): the USB stream's power-up type.
    pub const AHRS_POS: u8 = b'p';
    /// AHRS + position + timestamp update (binary).
    pub const AHRS_POS_TS: u8 = b't';
    /// Stream configuration command (host → navX, ASCII).
    pub const STREAM_CMD: u8 = b'S';
    /// Stream configuration response (navX → host, ASCII; also sent unasked).
    pub const STREAM_RESPONSE: u8 = b's';
    /// Data get request (host → navX, binary).
    pub const DATA_GET: u8 = b'D';
    /// Board identity response (binary).
    pub const BOARD_ID: u8 = b'i';
    /// Integration control command (host → navX, binary): reset yaw, velocity, displacement.
    pub const INTEGRATION_CTL: u8 = b'I';
    /// Integration control response (binary).
    pub const INTEGRATION_RESP: u8 = b'j';
    /// Data-set response (binary).
    pub const DATA_SET_RESPONSE: u8 = b'v';
    /// Magnetometer calibration data (binary).
    pub const MAG_CAL: u8 = b'M';
    /// Tuning variable data (binary).
    pub const TUNING: u8 = b'T';
}

/// The stream types a stream command may ask for (the firmware accepts these, navx-mxp.cpp).
pub const STREAM_TYPES: [u8; 6] = [
    id::YPR,
    b'q',
    id::RAW,
    id::AHRS,
    id::AHRS_POS,
    id::AHRS_POS_TS,
];

/// Total lengths of the fixed-size messages (`*_MESSAGE_LENGTH`).
#[must_use]
pub const fn message_length(msg_id: u8, binary: bool) -> Option<usize> {
    match (binary, msg_id) {
        (false, id::STREAM_CMD) => Some(9),
        (false, id::STREAM_RESPONSE | id::RAW) => Some(46),
        (false, id::YPR) => Some(34),
        (true, id::AHRS | id::AHRS_POS) => Some(66),
        (true, id::AHRS_POS_TS) => Some(94),
        (true, id::DATA_GET) => Some(10),
        (true, id::BOARD_ID) => Some(26),
        (true, id::INTEGRATION_CTL | id::INTEGRATION_RESP) => Some(13),
        _ => None,
    }
}

/// The rate the navX actually streams at when asked for `requested` Hz.
#[must_use]
pub fn realised_rate_hz(requested: u8) -> u8 {
    let r = requested.clamp(MIN_RATE_HZ, MAX_RATE_HZ);
    SAMPLE_CLOCK_HZ / (SAMPLE_CLOCK_HZ / r)
}

/// `op_status` values (`IMURegisters.h` `NAVX_OP_STATUS_*`).
pub mod op {
    pub const INITIALIZING: u8 = 0;
    pub const SELFTEST_IN_PROGRESS: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const IMU_AUTOCAL_IN_PROGRESS: u8 = 3;
    pub const NORMAL: u8 = 4;
}

/// `sensor_status` bits (`NAVX_SENSOR_STATUS_*`).
pub mod sensor {
    pub const MOVING: u8 = 0x01;
    pub const YAW_STABLE: u8 = 0x02;
    pub const MAG_DISTURBANCE: u8 = 0x04;
    pub const ALTITUDE_VALID: u8 = 0x08;
    pub const SEALEVEL_PRESS_SET: u8 = 0x10;
    pub const FUSED_HEADING_VALID: u8 = 0x20;
}

/// `cal_status` values (`NAVX_CAL_STATUS_*`): bits 0–1 the IMU calibration state.
pub mod cal {
    pub const IMU_CAL_STATE_MASK: u8 = 0x03;
    pub const IMU_CAL_INPROGRESS: u8 = 0;
    pub const IMU_CAL_ACCUMULATE: u8 = 1;
    pub const IMU_CAL_COMPLETE: u8 = 2;
    pub const MAG_CAL_COMPLETE: u8 = 0x04;
    pub const BARO_CAL_COMPLETE: u8 = 0x08;
}

/// Stream-response `flags` (`IMUProtocol.h`, capability flags from `IMURegisters.h`).
pub mod flags {
    /// Bits 0–1: `NAV6_CALIBRATION_STATE_*` (0 wait, 1 accumulate, 2 complete).
    pub const CAL_STATE_MASK: u16 = 0x0003;
    pub const CAL_STATE_COMPLETE: u16 = 0x0002;
    pub const OMNIMOUNT: u16 = 0x0004;
    pub const OMNIMOUNT_CONFIG_MASK: u16 = 0x0038;
    pub const VEL_AND_DISP: u16 = 0x0040;
    pub const YAW_RESET: u16 = 0x0080;
    pub const AHRSPOS_TS: u16 = 0x0100;
}

/// Integration-control actions (`NAVX_INTEGRATION_CTL_*`).
pub mod integration {
    pub const RESET_VEL_X: u8 = 0x01;
    pub const RESET_VEL_Y: u8 = 0x02;
    pub const RESET_VEL_Z: u8 = 0x04;
    pub const RESET_DISP_X: u8 = 0x08;
    pub const RESET_DISP_Y: u8 = 0x10;
    pub const RESET_DISP_Z: u8 = 0x20;
    pub const RESET_YAW: u8 = 0x80;
}

/// The four status bytes at the end of the AHRS updates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ImuStatus {
    pub op_status: u8,
    pub sensor_status: u8,
    pub cal_status: u8,
    pub selftest_status: u8,
}

impl ImuStatus {
    /// Running normally (`op_status` NORMAL) with the IMU calibration complete.
    #[must_use]
    pub const fn ready(self) -> bool {
        self.op_status == op::NORMAL
            && self.cal_status & cal::IMU_CAL_STATE_MASK == cal::IMU_CAL_COMPLETE
    }

    #[must_use]
    pub const fn yaw_stable(self) -> bool {
        self.sensor_status & sensor::YAW_STABLE != 0
    }

    #[must_use]
    pub const fn moving(self) -> bool {
        self.sensor_status & sensor::MOVING != 0
    }

    #[must_use]
    pub const fn magnetic_disturbance(self) -> bool {
        self.sensor_status & sensor::MAG_DISTURBANCE != 0
    }

    /// `op_status` in words.
    #[must_use]
    pub const fn op_name(self) -> &'static str {
        match self.op_status {
            op::INITIALIZING => "initializing",
            op::SELFTEST_IN_PROGRESS => "self-test in progress",
            op::ERROR => "error",
            op::IMU_AUTOCAL_IN_PROGRESS => "calibrating",
            op::NORMAL => "normal",
            _ => "unknown",
        }
    }
}

/// Stream configuration response `'s'`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamResponse {
    pub stream_type: u8,
    pub gyro_fsr_dps: u16,
    pub accel_fsr_g: u16,
    pub update_rate_hz: u16,
    pub yaw_offset_deg: f64,
    /// Quaternion offsets (deprecated; the firmware sends 0).
    pub q_offsets: [u16; 4],
    pub flags: u16,
}

impl StreamResponse {
    /// Startup calibration complete (flags bits 0–1 = 2).
    #[must_use]
    pub const fn calibrated(&self) -> bool {
        self.flags & flags::CAL_STATE_MASK == flags::CAL_STATE_COMPLETE
    }
}

/// Yaw/pitch/roll update `'y'`. The field at 9 is roll and at 16 pitch in the C++ headers (the
/// firmware's); Kauai Labs' Java headers and web page swap them. Yaw and compass agree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ypr {
    pub yaw_deg: f64,
    pub roll_deg: f64,
    pub pitch_deg: f64,
    pub compass_deg: f64,
}

/// Raw gyro/accel/mag update `'g'`: device units (int16), temperature °C.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawImu {
    pub gyro: [i16; 3],
    pub accel: [i16; 3],
    pub mag: [i16; 3],
    pub temp_c: f64,
}

/// AHRS update `'a'`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ahrs {
    pub yaw_deg: f64,
    pub roll_deg: f64,
    pub pitch_deg: f64,
    pub compass_deg: f64,
    pub altitude_m: f64,
    pub fused_heading_deg: f64,
    pub linear_accel_g: [f64; 3],
    pub cal_mag: [i16; 3],
    pub mag_norm_ratio: f64,
    pub mag_scalar: f64,
    pub mpu_temp_c: f64,
    pub raw_mag: [i16; 3],
    pub quaternion: [f64; 4],
    pub baro_pressure_mbar: f64,
    pub baro_temp_c: f64,
    pub status: ImuStatus,
}

/// AHRS + position update `'p'` (the USB stream's power-up type).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AhrsPos {
    pub yaw_deg: f64,
    pub roll_deg: f64,
    pub pitch_deg: f64,
    pub compass_deg: f64,
    pub altitude_m: f64,
    pub fused_heading_deg: f64,
    pub linear_accel_g: [f64; 3],
    pub velocity_mps: [f64; 3],
    pub displacement_m: [f64; 3],
    pub quaternion: [f64; 4],
    pub mpu_temp_c: f64,
    pub status: ImuStatus,
}

/// AHRS + position + timestamp update `'t'` (every value 16:16).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AhrsPosTs {
    pub pos: AhrsPos,
    /// The sensor's clock, ms.
    pub timestamp_ms: u32,
}

/// Board identity response `'i'`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardIdentity {
    pub board_type: u8,
    pub hw_rev: u8,
    pub fw_major: u8,
    pub fw_minor: u8,
    pub fw_revision: u16,
    pub unique_id: [u8; 12],
}

impl fmt::Display for BoardIdentity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{}.{}",
            self.fw_major, self.fw_minor, self.fw_revision
        )
    }
}

/// One message, either direction.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// `'S'`: stream `stream_type` at `rate_hz` (host → navX).
    StreamCommand {
        stream_type: u8,
        rate_hz: u8,
    },
    StreamResponse(StreamResponse),
    Ypr(Ypr),
    Raw(RawImu),
    Ahrs(Ahrs),
    AhrsPos(AhrsPos),
    AhrsPosTs(AhrsPosTs),
    /// `'D'`: ask for data of `datatype` (0 tuning, 1 mag cal, 2 board identity).
    DataGet {
        datatype: u8,
        var_id: u8,
    },
    BoardIdentity(BoardIdentity),
    /// `'I'`: integration control (host → navX).
    IntegrationControl {
        action: u8,
        parameter: i32,
    },
    /// `'j'`: the navX's echo of an integration control.
    IntegrationResponse {
        action: u8,
        parameter: i32,
    },
    /// A well-formed message this tool does not decode (`'v'`, `'M'`, `'T'`, or an unknown
    /// id): framing and checksum were right.
    Other {
        id: u8,
        binary: bool,
        body: Vec<u8>,
    },
}

/// Datatype of a data-get request for the board identity.
pub const DATA_BOARD_IDENTITY: u8 = 2;

impl Message {
    /// The yaw (degrees, clockwise positive, ±180) an update carries.
    #[must_use]
    pub fn yaw_deg(&self) -> Option<f64> {
        match self {
            Self::Ypr(m) => Some(m.yaw_deg),
            Self::Ahrs(m) => Some(m.yaw_deg),
            Self::AhrsPos(m) => Some(m.yaw_deg),
            Self::AhrsPosTs(m) => Some(m.pos.yaw_deg),
            _ => None,
        }
    }

    /// The status bytes an update carries.
    #[must_use]
    pub fn status(&self) -> Option<ImuStatus> {
        match self {
            Self::Ahrs(m) => Some(m.status),
            Self::AhrsPos(m) => Some(m.status),
            Self::AhrsPosTs(m) => Some(m.pos.status),
            _ => None,
        }
    }

    /// The message's id byte.
    #[must_use]
    pub const fn id(&self) -> u8 {
        match self {
            Self::StreamCommand { .. } => id::STREAM_CMD,
            Self::StreamResponse(_) => id::STREAM_RESPONSE,
            Self::Ypr(_) => id::YPR,
            Self::Raw(_) => id::RAW,
            Self::Ahrs(_) => id::AHRS,
            Self::AhrsPos(_) => id::AHRS_POS,
            Self::AhrsPosTs(_) => id::AHRS_POS_TS,
            Self::DataGet { .. } => id::DATA_GET,
            Self::BoardIdentity(_) => id::BOARD_ID,
            Self::IntegrationControl { .. } => id::INTEGRATION_CTL,
            Self::IntegrationResponse { .. } => id::INTEGRATION_RESP,
            Self::Other { id, .. } => *id,
        }
    }

    /// The bytes on the wire, checksum and CR LF included.
    #[must_use]
    #[allow(clippy::too_many_lines)] // one arm per message type, each its layout
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::default();
        match self {
            Self::StreamCommand {
                stream_type,
                rate_hz,
            } => {
                w.ascii(id::STREAM_CMD);
                w.b.push(*stream_type);
                w.hex8(*rate_hz);
            }
            Self::StreamResponse(s) => {
                w.ascii(id::STREAM_RESPONSE);
                w.b.push(s.stream_type);
                w.hex16(s.gyro_fsr_dps);
                w.hex16(s.accel_fsr_g);
                w.hex16(s.update_rate_hz);
                w.float(s.yaw_offset_deg);
                for q in s.q_offsets {
                    w.hex16(q);
                }
                w.hex16(s.flags);
            }
            Self::Ypr(m) => {
                w.ascii(id::YPR);
                for v in [m.yaw_deg, m.roll_deg, m.pitch_deg, m.compass_deg] {
                    w.float(v);
                }
            }
            Self::Raw(m) => {
                w.ascii(id::RAW);
                for v in m.gyro.iter().chain(&m.accel).chain(&m.mag) {
                    w.hex16(*v as u16);
                }
                w.hex16(hundredths_u(m.temp_c));
            }
            Self::Ahrs(m) => {
                w.binary(id::AHRS, 66);
                for v in [m.yaw_deg, m.roll_deg, m.pitch_deg] {
                    w.i16(hundredths(v));
                }
                w.u16(hundredths_u(m.compass_deg));
                w.i32(q16(m.altitude_m));
                w.u16(hundredths_u(m.fused_heading_deg));
                for a in m.linear_accel_g {
                    w.i16(thousandths(a));
                }
                for c in m.cal_mag {
                    w.i16(c);
                }
                w.u16(hundredths_u(m.mag_norm_ratio));
                w.i32(q16(m.mag_scalar));
                w.i16(hundredths(m.mpu_temp_c));
                for c in m.raw_mag {
                    w.i16(c);
                }
                for q in m.quaternion {
                    w.i16(quat16(q));
                }
                w.i32(q16(m.baro_pressure_mbar));
                w.i16(hundredths(m.baro_temp_c));
                w.status(m.status);
            }
            Self::AhrsPos(m) => {
                w.binary(id::AHRS_POS, 66);
                for v in [m.yaw_deg, m.roll_deg, m.pitch_deg] {
                    w.i16(hundredths(v));
                }
                w.u16(hundredths_u(m.compass_deg));
                w.i32(q16(m.altitude_m));
                w.u16(hundredths_u(m.fused_heading_deg));
                for a in m.linear_accel_g {
                    w.i16(thousandths(a));
                }
                for v in m.velocity_mps.iter().chain(&m.displacement_m) {
                    w.i32(q16(*v));
                }
                for q in m.quaternion {
                    w.i16(quat16(q));
                }
                w.i16(hundredths(m.mpu_temp_c));
                w.status(m.status);
            }
            Self::AhrsPosTs(t) => {
                let m = &t.pos;
                w.binary(id::AHRS_POS_TS, 94);
                for v in [
                    m.yaw_deg,
                    m.roll_deg,
                    m.pitch_deg,
                    m.compass_deg,
                    m.altitude_m,
                    m.fused_heading_deg,
                ] {
                    w.i32(q16(v));
                }
                for v in m
                    .linear_accel_g
                    .iter()
                    .chain(&m.velocity_mps)
                    .chain(&m.displacement_m)
                {
                    w.i32(q16(*v));
                }
                for q in m.quaternion {
                    w.i32(q16(q * 16384.0));
                }
                w.i16(hundredths(m.mpu_temp_c));
                w.status(m.status);
                w.b.extend_from_slice(&t.timestamp_ms.to_le_bytes());
            }
            Self::DataGet { datatype, var_id } => {
                w.binary(id::DATA_GET, 10);
                w.b.push(*datatype);
                w.b.push(*var_id);
            }
            Self::BoardIdentity(b) => {
                w.binary(id::BOARD_ID, 26);
                w.b.extend_from_slice(&[b.board_type, b.hw_rev, b.fw_major, b.fw_minor]);
                w.u16(b.fw_revision);
                w.b.extend_from_slice(&b.unique_id);
            }
            Self::IntegrationControl { action, parameter }
            | Self::IntegrationResponse { action, parameter } => {
                w.binary(self.id(), 13);
                w.b.push(*action);
                w.i32(*parameter);
            }
            Self::Other { id, binary, body } => {
                if *binary {
                    w.binary(*id, (body.len() + 8).min(MAX_MESSAGE));
                } else {
                    w.ascii(*id);
                }
                w.b.extend_from_slice(body);
            }
        }
        w.finish()
    }
}

/// Truncating conversions, as the firmware's encoders do (`(int16_t)(x * 100.0f)`).
fn hundredths(v: f64) -> i16 {
    (v * 100.0) as i16
}
fn hundredths_u(v: f64) -> u16 {
    (v * 100.0) as u16
}
fn thousandths(v: f64) -> i16 {
    (v * 1000.0) as i16
}
fn q16(v: f64) -> i32 {
    (v * 65536.0) as i32
}
fn quat16(v: f64) -> i16 {
    (v * 16384.0) as i16
}

/// The 8-bit sum of `bytes` (`IMUProtocol.h`).
#[must_use]
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0u8, |a, b| a.wrapping_add(*b))
}

const HEX: &[u8; 16] = b"0123456789ABCDEF";

#[derive(Default)]
struct Writer {
    b: Vec<u8>,
}

impl Writer {
    fn ascii(&mut self, msg_id: u8) {
        self.b.extend_from_slice(&[START, msg_id]);
    }
    fn binary(&mut self, msg_id: u8, total: usize) {
        self.b
            .extend_from_slice(&[START, BINARY, (total - 2) as u8, msg_id]);
    }
    fn hex8(&mut self, v: u8) {
        self.b.push(HEX[usize::from(v >> 4)]);
        self.b.push(HEX[usize::from(v & 15)]);
    }
    fn hex16(&mut self, v: u16) {
        self.hex8((v >> 8) as u8);
        self.hex8(v as u8);
    }
    /// `'-'` or `' '`, `%03d.%02d`, hundredths truncated (IMUProtocol.h `encodeProtocolFloat`).
    fn float(&mut self, v: f64) {
        let whole = v.trunc();
        let frac = ((v - whole) * 100.0).trunc().abs() as u32;
        let s = format!(
            "{}{:03}.{:02}",
            if v < 0.0 { '-' } else { ' ' },
            (whole.abs() as u32).min(999),
            frac.min(99)
        );
        self.b.extend_from_slice(s.as_bytes());
    }
    fn i16(&mut self, v: i16) {
        self.b.extend_from_slice(&v.to_le_bytes());
    }
    fn u16(&mut self, v: u16) {
        self.b.extend_from_slice(&v.to_le_bytes());
    }
    fn i32(&mut self, v: i32) {
        self.b.extend_from_slice(&v.to_le_bytes());
    }
    fn status(&mut self, s: ImuStatus) {
        self.b.extend_from_slice(&[
            s.op_status,
            s.sensor_status,
            s.cal_status,
            s.selftest_status,
        ]);
    }
    fn finish(mut self) -> Vec<u8> {
        if self.b.get(1) == Some(&BINARY) {
            // Pad a binary body to its declared length (len + 2 = body + 4 of trailer).
            let total = usize::from(self.b[2]) + 2;
            self.b.resize(total.saturating_sub(4).max(self.b.len()), 0);
        }
        let c = checksum(&self.b);
        self.hex8(c);
        self.b.extend_from_slice(b"\r\n");
        self.b
    }
}

/// Why a packet was thrown away.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BadPacket {
    /// The checksum did not match the bytes.
    Checksum,
    /// No CR LF where the length says the packet ends.
    Terminator,
    /// A binary length byte too small to hold a message, or not the known message's length.
    Length,
    /// A field did not parse (an ASCII number, a hex digit).
    Field,
}

impl fmt::Display for BadPacket {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Checksum => "bad checksum",
            Self::Terminator => "no CR LF where the packet should end",
            Self::Length => "impossible length",
            Self::Field => "a field does not parse",
        })
    }
}

/// Decodes a navX byte stream (see the [module docs](self)).
///
/// Bytes go in as they arrive ([`Decoder::push`]); complete messages come out. A packet split
/// across reads waits for its rest. A packet that fails its checksum, terminator or length is
/// counted once in [`Decoder::bad_packets`] and the decoder looks for the next `!` after its
/// start; a `!` inside the bytes the bad packet claimed is not counted again (those bytes are
/// counted in [`Decoder::skipped_bytes`]), one after them is.
#[derive(Debug, Clone, Default)]
pub struct Decoder {
    buf: Vec<u8>,
    /// Stream offset of `buf[0]`.
    base: u64,
    bad: u64,
    skipped: u64,
    /// Stream offset where the last bad packet's claimed bytes end.
    bad_until: u64,
    last_bad: Option<BadPacket>,
    good: u64,
}

impl Decoder {
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Packets thrown away so far.
    #[must_use]
    pub const fn bad_packets(&self) -> u64 {
        self.bad
    }

    /// Good packets decoded so far.
    #[must_use]
    pub const fn good_packets(&self) -> u64 {
        self.good
    }

    /// Bytes outside any packet (noise, the rest of a bad packet).
    #[must_use]
    pub const fn skipped_bytes(&self) -> u64 {
        self.skipped
    }

    /// Why the last bad packet was thrown away.
    #[must_use]
    pub const fn last_bad(&self) -> Option<BadPacket> {
        self.last_bad
    }

    /// Bytes waiting for the rest of their packet.
    #[must_use]
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// Forgets a partial packet (the port was reopened).
    pub fn reset(&mut self) {
        self.base += self.buf.len() as u64;
        self.buf.clear();
        self.bad_until = self.base;
    }

    fn count_bad(&mut self, at: usize, claimed: usize, why: BadPacket) {
        let start = self.base + at as u64;
        if start >= self.bad_until {
            self.bad += 1;
            self.last_bad = Some(why);
        }
        self.bad_until = self.bad_until.max(start + claimed.max(2) as u64);
    }

    /// Takes `bytes` and returns every message completed by them, in order.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Message> {
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        let mut at = 0;
        loop {
            // Skip to the next start character.
            let Some(p) = self.buf[at..].iter().position(|&b| b == START) else {
                self.skipped += (self.buf.len() - at) as u64;
                at = self.buf.len();
                break;
            };
            self.skipped += p as u64;
            at += p;
            match frame(&self.buf[at..]) {
                Framed::Incomplete => break,
                Framed::Bad(why, claimed) => {
                    self.count_bad(at, claimed, why);
                    // Look for the next start after this one.
                    self.skipped += 1;
                    at += 1;
                }
                Framed::Packet(len) => match decode(&self.buf[at..at + len]) {
                    Ok(m) => {
                        self.good += 1;
                        out.push(m);
                        at += len;
                    }
                    Err(why) => {
                        self.count_bad(at, len, why);
                        self.skipped += 1;
                        at += 1;
                    }
                },
            }
        }
        self.buf.drain(..at);
        self.base += at as u64;
        out
    }
}

enum Framed {
    Incomplete,
    /// Not a packet; it claimed this many bytes.
    Bad(BadPacket, usize),
    /// A whole packet of this length, terminator and checksum verified.
    Packet(usize),
}

/// Frames the packet starting at `b[0] == '!'`.
fn frame(b: &[u8]) -> Framed {
    let Some(&second) = b.get(1) else {
        return Framed::Incomplete;
    };
    let len = if second == BINARY {
        let Some(&l) = b.get(2) else {
            return Framed::Incomplete;
        };
        let total = usize::from(l) + 2;
        // '!' '#' len id, checksum (2), CR LF (2): at least 8 bytes.
        if total < 8 {
            return Framed::Bad(BadPacket::Length, 3);
        }
        if let Some(&msg_id) = b.get(3)
            && let Some(known) = message_length(msg_id, true)
            && known != total
        {
            return Framed::Bad(BadPacket::Length, 4);
        }
        total
    } else if let Some(known) = message_length(second, false) {
        known
    } else {
        // An ASCII message of unknown length: ASCII bodies are printable, so here (and only
        // here) the CR LF ends it.
        match b.windows(2).position(|w| w == b"\r\n") {
            Some(p) if p + 2 >= 6 => p + 2,
            Some(p) => return Framed::Bad(BadPacket::Length, p + 2),
            None if b.len() >= MAX_ASCII => return Framed::Bad(BadPacket::Terminator, MAX_ASCII),
            None => return Framed::Incomplete,
        }
    };
    if b.len() < len {
        return Framed::Incomplete;
    }
    let p = &b[..len];
    if &p[len - 2..] != b"\r\n" {
        return Framed::Bad(BadPacket::Terminator, len);
    }
    match unhex8(p[len - 4], p[len - 3]) {
        Some(c) if c == checksum(&p[..len - 4]) => Framed::Packet(len),
        Some(_) => Framed::Bad(BadPacket::Checksum, len),
        None => Framed::Bad(BadPacket::Field, len),
    }
}

fn unhex(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

fn unhex8(hi: u8, lo: u8) -> Option<u8> {
    Some(unhex(hi)? << 4 | unhex(lo)?)
}

/// Field readers over one framed packet.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn hex8(&self, at: usize) -> Result<u8, BadPacket> {
        unhex8(self.0[at], self.0[at + 1]).ok_or(BadPacket::Field)
    }
    fn hex16(&self, at: usize) -> Result<u16, BadPacket> {
        Ok(u16::from(self.hex8(at)?) << 8 | u16::from(self.hex8(at + 2)?))
    }
    fn float(&self, at: usize) -> Result<f64, BadPacket> {
        let s = std::str::from_utf8(&self.0[at..at + 7]).map_err(|_| BadPacket::Field)?;
        s.trim().parse::<f64>().map_err(|_| BadPacket::Field)
    }
    fn i16(&self, at: usize) -> i16 {
        i16::from_le_bytes([self.0[at], self.0[at + 1]])
    }
    fn u16(&self, at: usize) -> u16 {
        u16::from_le_bytes([self.0[at], self.0[at + 1]])
    }
    fn i32(&self, at: usize) -> i32 {
        i32::from_le_bytes([self.0[at], self.0[at + 1], self.0[at + 2], self.0[at + 3]])
    }
    fn u32(&self, at: usize) -> u32 {
        u32::from_le_bytes([self.0[at], self.0[at + 1], self.0[at + 2], self.0[at + 3]])
    }
    fn hundredths(&self, at: usize) -> f64 {
        f64::from(self.i16(at)) / 100.0
    }
    fn hundredths_u(&self, at: usize) -> f64 {
        f64::from(self.u16(at)) / 100.0
    }
    fn thousandths(&self, at: usize) -> f64 {
        f64::from(self.i16(at)) / 1000.0
    }
    fn q16(&self, at: usize) -> f64 {
        f64::from(self.i32(at)) / 65536.0
    }
    fn i16x3(&self, at: usize) -> [i16; 3] {
        [self.i16(at), self.i16(at + 2), self.i16(at + 4)]
    }
    fn status(&self, at: usize) -> ImuStatus {
        ImuStatus {
            op_status: self.0[at],
            sensor_status: self.0[at + 1],
            cal_status: self.0[at + 2],
            selftest_status: self.0[at + 3],
        }
    }
}

/// Decodes one framed packet (terminator and checksum already verified).
#[allow(clippy::too_many_lines)] // one arm per message type, each its layout
fn decode(p: &[u8]) -> Result<Message, BadPacket> {
    let r = Reader(p);
    let binary = p[1] == BINARY;
    let msg_id = if binary { p[3] } else { p[1] };
    let m = match (binary, msg_id) {
        (false, id::STREAM_CMD) => Message::StreamCommand {
            stream_type: p[2],
            rate_hz: r.hex8(3)?,
        },
        (false, id::STREAM_RESPONSE) => Message::StreamResponse(StreamResponse {
            stream_type: p[2],
            gyro_fsr_dps: r.hex16(3)?,
            accel_fsr_g: r.hex16(7)?,
            update_rate_hz: r.hex16(11)?,
            yaw_offset_deg: r.float(15)?,
            q_offsets: [r.hex16(22)?, r.hex16(26)?, r.hex16(30)?, r.hex16(34)?],
            flags: r.hex16(38)?,
        }),
        (false, id::YPR) => Message::Ypr(Ypr {
            yaw_deg: r.float(2)?,
            roll_deg: r.float(9)?,
            pitch_deg: r.float(16)?,
            compass_deg: r.float(23)?,
        }),
        (false, id::RAW) => {
            let h = |at| r.hex16(at).map(|v| v as i16);
            Message::Raw(RawImu {
                gyro: [h(2)?, h(6)?, h(10)?],
                accel: [h(14)?, h(18)?, h(22)?],
                mag: [h(26)?, h(30)?, h(34)?],
                temp_c: f64::from(r.hex16(38)?) / 100.0,
            })
        }
        (true, id::AHRS) => Message::Ahrs(Ahrs {
            yaw_deg: r.hundredths(4),
            roll_deg: r.hundredths(6),
            pitch_deg: r.hundredths(8),
            compass_deg: r.hundredths_u(10),
            altitude_m: r.q16(12),
            fused_heading_deg: r.hundredths_u(16),
            linear_accel_g: [r.thousandths(18), r.thousandths(20), r.thousandths(22)],
            cal_mag: r.i16x3(24),
            mag_norm_ratio: r.hundredths_u(30),
            mag_scalar: r.q16(32),
            mpu_temp_c: r.hundredths(36),
            raw_mag: r.i16x3(38),
            quaternion: [44, 46, 48, 50].map(|i| f64::from(r.i16(i)) / 16384.0),
            baro_pressure_mbar: r.q16(52),
            baro_temp_c: r.hundredths(56),
            status: r.status(58),
        }),
        (true, id::AHRS_POS) => Message::AhrsPos(AhrsPos {
            yaw_deg: r.hundredths(4),
            roll_deg: r.hundredths(6),
            pitch_deg: r.hundredths(8),
            compass_deg: r.hundredths_u(10),
            altitude_m: r.q16(12),
            fused_heading_deg: r.hundredths_u(16),
            linear_accel_g: [r.thousandths(18), r.thousandths(20), r.thousandths(22)],
            velocity_mps: [r.q16(24), r.q16(28), r.q16(32)],
            displacement_m: [r.q16(36), r.q16(40), r.q16(44)],
            quaternion: [48, 50, 52, 54].map(|i| f64::from(r.i16(i)) / 16384.0),
            mpu_temp_c: r.hundredths(56),
            status: r.status(58),
        }),
        (true, id::AHRS_POS_TS) => Message::AhrsPosTs(AhrsPosTs {
            pos: AhrsPos {
                yaw_deg: r.q16(4),
                roll_deg: r.q16(8),
                pitch_deg: r.q16(12),
                compass_deg: r.q16(16),
                altitude_m: r.q16(20),
                fused_heading_deg: r.q16(24),
                linear_accel_g: [r.q16(28), r.q16(32), r.q16(36)],
                velocity_mps: [r.q16(40), r.q16(44), r.q16(48)],
                displacement_m: [r.q16(52), r.q16(56), r.q16(60)],
                quaternion: [64, 68, 72, 76].map(|i| r.q16(i) / 16384.0),
                mpu_temp_c: r.hundredths(80),
                status: r.status(82),
            },
            timestamp_ms: r.u32(86),
        }),
        (true, id::DATA_GET) => Message::DataGet {
            datatype: p[4],
            var_id: p[5],
        },
        (true, id::BOARD_ID) => {
            let mut unique_id = [0u8; 12];
            unique_id.copy_from_slice(&p[10..22]);
            Message::BoardIdentity(BoardIdentity {
                board_type: p[4],
                hw_rev: p[5],
                fw_major: p[6],
                fw_minor: p[7],
                fw_revision: r.u16(8),
                unique_id,
            })
        }
        (true, id::INTEGRATION_CTL) => Message::IntegrationControl {
            action: p[4],
            parameter: r.i32(5),
        },
        (true, id::INTEGRATION_RESP) => Message::IntegrationResponse {
            action: p[4],
            parameter: r.i32(5),
        },
        (binary, msg_id) => {
            let start = if binary { 4 } else { 2 };
            Message::Other {
                id: msg_id,
                binary,
                body: p[start..p.len() - 4].to_vec(),
            }
        }
    };
    Ok(m)
}

#[cfg(test)]
mod tests {
    //! Round trips through our own encoder (the decoder's tests against hand-built bytes from
    //! GYRO.md are in `tests/navx_protocol.rs`).
    use super::*;

    fn status() -> ImuStatus {
        ImuStatus {
            op_status: op::NORMAL,
            sensor_status: sensor::YAW_STABLE,
            cal_status: cal::IMU_CAL_COMPLETE,
            selftest_status: 0x8F,
        }
    }

    fn pos(yaw: f64) -> AhrsPos {
        AhrsPos {
            yaw_deg: yaw,
            roll_deg: 1.5,
            pitch_deg: -2.25,
            compass_deg: 123.45,
            altitude_m: 12.5,
            fused_heading_deg: 200.0,
            linear_accel_g: [0.001, -0.002, 0.998],
            velocity_mps: [0.5, -0.25, 0.0],
            displacement_m: [1.0, 2.0, -3.0],
            quaternion: [1.0, 0.0, 0.0, 0.0],
            mpu_temp_c: 31.25,
            status: status(),
        }
    }

    #[test]
    fn every_message_round_trips_through_encode_and_decode() {
        let msgs = vec![
            Message::StreamCommand {
                stream_type: b'p',
                rate_hz: 100,
            },
            Message::StreamResponse(StreamResponse {
                stream_type: b'p',
                gyro_fsr_dps: 2000,
                accel_fsr_g: 2,
                update_rate_hz: 100,
                yaw_offset_deg: -12.5,
                q_offsets: [0; 4],
                flags: flags::CAL_STATE_COMPLETE | flags::YAW_RESET | flags::AHRSPOS_TS,
            }),
            Message::Ypr(Ypr {
                yaw_deg: -12.25,
                roll_deg: 1.5,
                pitch_deg: -0.25,
                compass_deg: 123.5,
            }),
            Message::Raw(RawImu {
                gyro: [1, -2, 300],
                accel: [0, 16384, -16384],
                mag: [7, 8, 9],
                temp_c: 30.25,
            }),
            Message::AhrsPos(pos(-179.5)),
            Message::AhrsPosTs(AhrsPosTs {
                pos: pos(90.0),
                timestamp_ms: 123_456,
            }),
            Message::DataGet {
                datatype: DATA_BOARD_IDENTITY,
                var_id: 0,
            },
            Message::BoardIdentity(BoardIdentity {
                board_type: 50,
                hw_rev: 33,
                fw_major: 3,
                fw_minor: 1,
                fw_revision: 400,
                unique_id: *b"0123456789AB",
            }),
            Message::IntegrationControl {
                action: integration::RESET_YAW,
                parameter: -1,
            },
            Message::IntegrationResponse {
                action: integration::RESET_YAW,
                parameter: -1,
            },
        ];
        let mut stream = Vec::new();
        for m in &msgs {
            let bytes = m.encode();
            if let Some(l) = message_length(m.id(), bytes[1] == BINARY) {
                assert_eq!(bytes.len(), l, "{m:?}");
            }
            stream.extend(bytes);
        }
        let mut d = Decoder::new();
        // One byte at a time: every packet is torn.
        let mut got = Vec::new();
        for b in &stream {
            got.extend(d.push(std::slice::from_ref(b)));
        }
        assert_eq!(d.bad_packets(), 0);
        assert_eq!(got.len(), msgs.len());
        for (g, m) in got.iter().zip(&msgs) {
            match (g, m) {
                (Message::AhrsPos(a), Message::AhrsPos(b)) => {
                    assert!((a.yaw_deg - b.yaw_deg).abs() < 0.011);
                    assert_eq!(a.status, b.status);
                    assert!((a.displacement_m[2] - b.displacement_m[2]).abs() < 1e-4);
                }
                (Message::AhrsPosTs(a), Message::AhrsPosTs(b)) => {
                    assert!((a.pos.yaw_deg - b.pos.yaw_deg).abs() < 1e-4);
                    assert_eq!(a.timestamp_ms, b.timestamp_ms);
                }
                _ => assert_eq!(g, m),
            }
        }
    }

    #[test]
    fn realised_rates_follow_the_200_hz_sample_clock() {
        assert_eq!(realised_rate_hz(200), 200);
        assert_eq!(realised_rate_hz(100), 100);
        assert_eq!(realised_rate_hz(60), 66);
        assert_eq!(realised_rate_hz(120), 200);
        assert_eq!(realised_rate_hz(1), 4);
        assert_eq!(realised_rate_hz(255), 200);
    }

    #[test]
    fn status_helpers() {
        let mut s = status();
        assert!(s.ready() && s.yaw_stable() && !s.moving());
        s.op_status = op::IMU_AUTOCAL_IN_PROGRESS;
        assert!(!s.ready());
        assert_eq!(s.op_name(), "calibrating");
        s.op_status = op::NORMAL;
        s.cal_status = cal::IMU_CAL_ACCUMULATE;
        assert!(!s.ready());
    }
}
