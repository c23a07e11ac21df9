//! Vendor device protocols: one module per vendor, typed frames in, typed frames out.
//!
//! * [`rev`] — REV SPARK MAX / SPARK Flex (firmware 25+; legacy recognised).
//! * [`roborio`] — the roboRIO universal heartbeat (decoded, never sent) and FRC broadcasts.
//! * [`redux`] — Redux Canandmag and Canandgyro.
//! * [`ctre`] — CTRE devices, identified but not decoded.
//! * [`ctre_phoenix`] — CTRE CANcoders and the Pigeon 2 through a backend (Phoenix 6 runtime,
//!   or the simulator).
//! * [`navx`] — the Kauai Labs navX's USB serial protocol (over [`crate::serial`]), and a driver
//!   that keeps its heading, rate and status.
//!
//! [`identify`] names the device a frame came from; [`describe`] adds the frame name and every
//! decoded signal with its unit, for `swerve dump`.

pub mod ctre;
pub mod ctre_phoenix;
pub mod error;
pub mod navx;
pub mod redux;
pub mod rev;
pub mod roborio;
pub mod signal;

use std::borrow::Cow;
use std::fmt;

use crate::can::{DeviceType, Frame, FrcId, Manufacturer};

pub use error::{DecodeError, DecodeProblem, EncodeError};
pub use signal::{SignalValue, Value};

/// Who made a device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Vendor {
    /// FRC-wide broadcasts (manufacturer 0).
    Frc,
    /// NI (the roboRIO).
    Ni,
    Ctre,
    Rev,
    Redux,
    /// Any other manufacturer code.
    Other(u8),
}

/// What kind of device sent (or is addressed by) a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DeviceKind {
    FrcBroadcast,
    RoboRio,
    Spark,
    Redux(redux::ReduxDevice),
    ReduxBroadcast,
    Ctre(ctre::CtreKind),
    /// A frame with an 11-bit ID (not an FRC device).
    StandardId,
    Unknown {
        device_type: u8,
        manufacturer: u8,
    },
}

/// A device on the bus, as far as one frame tells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DeviceRef {
    pub vendor: Vendor,
    pub kind: DeviceKind,
    /// The FRC device number, for devices that have one (not broadcasts or the roboRIO).
    pub device_number: Option<u8>,
}

impl fmt::Display for DeviceRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.device_number.unwrap_or(0);
        match self.kind {
            DeviceKind::FrcBroadcast => write!(f, "FRC broadcast"),
            DeviceKind::RoboRio => write!(f, "roboRIO"),
            DeviceKind::Spark => write!(f, "REV SPARK #{n}"),
            DeviceKind::Redux(d) => write!(f, "Redux {} #{n}", d.name()),
            DeviceKind::ReduxBroadcast => write!(f, "Redux broadcast"),
            DeviceKind::Ctre(ctre::CtreKind::Broadcast) => write!(f, "CTRE broadcast"),
            DeviceKind::Ctre(ctre::CtreKind::Other(t)) => write!(f, "CTRE device type {t} #{n}"),
            DeviceKind::Ctre(k) => write!(f, "CTRE {} #{n}", k.label()),
            DeviceKind::StandardId => write!(f, "non-FRC (11-bit ID)"),
            DeviceKind::Unknown {
                device_type,
                manufacturer,
            } => {
                // Names from the FRC tables (frc-docs); numbers for reserved codes.
                match Manufacturer::from_code(manufacturer) {
                    Manufacturer::Reserved(m) => write!(f, "manufacturer {m} ")?,
                    m => write!(f, "{} ", m.short_name())?,
                }
                match DeviceType::from_code(device_type) {
                    DeviceType::Reserved(t) => write!(f, "device type {t} #{n}"),
                    t => write!(f, "{} #{n}", t.name().to_lowercase()),
                }
            }
        }
    }
}

impl serde::Serialize for DeviceRef {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

/// Names the device a frame belongs to.
#[must_use]
pub fn identify(frame: &Frame) -> DeviceRef {
    let Some(id) = frame.frc_id() else {
        return DeviceRef {
            vendor: Vendor::Other(0),
            kind: DeviceKind::StandardId,
            device_number: None,
        };
    };
    identify_id(id)
}

/// Names the device an FRC ID belongs to.
#[must_use]
pub fn identify_id(id: FrcId) -> DeviceRef {
    let n = Some(id.device_number);
    let (vendor, kind, number) = match (id.manufacturer, id.device_type) {
        (0, 0) => (Vendor::Frc, DeviceKind::FrcBroadcast, None),
        (1, 1) if roborio::is_roborio_heartbeat(id.raw()) => {
            (Vendor::Ni, DeviceKind::RoboRio, None)
        }
        (1, 1) => (Vendor::Ni, DeviceKind::RoboRio, None),
        (rev::spec::MANUFACTURER, rev::spec::DEVICE_TYPE) => (Vendor::Rev, DeviceKind::Spark, n),
        (redux::MANUFACTURER, 0) => (Vendor::Redux, DeviceKind::ReduxBroadcast, None),
        (redux::MANUFACTURER, t) if redux::ReduxDevice::from_device_type(t).is_some() => (
            Vendor::Redux,
            DeviceKind::Redux(
                redux::ReduxDevice::from_device_type(t).unwrap_or(redux::ReduxDevice::Canandmag),
            ),
            n,
        ),
        (ctre::MANUFACTURER, 0) => (
            Vendor::Ctre,
            DeviceKind::Ctre(ctre::CtreKind::Broadcast),
            None,
        ),
        (ctre::MANUFACTURER, t) => (
            Vendor::Ctre,
            DeviceKind::Ctre(ctre::CtreKind::from_device_type(t)),
            n,
        ),
        (m, t) => (
            match m {
                0 => Vendor::Frc,
                1 => Vendor::Ni,
                5 => Vendor::Rev,
                14 => Vendor::Redux,
                m => Vendor::Other(m),
            },
            DeviceKind::Unknown {
                device_type: t,
                manufacturer: m,
            },
            n,
        ),
    };
    DeviceRef {
        vendor,
        kind,
        device_number: number,
    }
}

/// One frame, described for a human or a script.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    pub device: DeviceRef,
    /// The vendor's frame name (`STATUS_0`, `position_output`, `rio_heartbeat`), or a
    /// placeholder such as `api 0x041` when the frame is not decoded.
    pub frame: Cow<'static, str>,
    /// Decoded signals with units (empty for requests and undecoded frames).
    pub signals: Vec<SignalValue>,
    /// Extra context (legacy SPARK firmware, CTRE payloads not being public).
    pub note: Option<Cow<'static, str>>,
    /// Why the frame could not be decoded, if it could not.
    pub error: Option<DecodeError>,
    /// Whether the frame's vendor and frame are known.
    pub known: bool,
}

impl Description {
    fn new(device: DeviceRef, frame: impl Into<Cow<'static, str>>) -> Self {
        Self {
            device,
            frame: frame.into(),
            signals: Vec::new(),
            note: None,
            error: None,
            known: true,
        }
    }
    fn unknown(device: DeviceRef, id: Option<FrcId>) -> Self {
        let name = id.map_or(Cow::Borrowed("unknown"), |i| {
            Cow::Owned(format!("api {:#05X}", i.api()))
        });
        Self {
            known: false,
            ..Self::new(device, name)
        }
    }
    fn failed(device: DeviceRef, e: DecodeError) -> Self {
        let name = e
            .name
            .map_or_else(|| Cow::Owned(problem_name(&e)), Cow::Borrowed);
        Self {
            error: Some(e),
            known: false,
            ..Self::new(device, name)
        }
    }
}

fn problem_name(e: &DecodeError) -> String {
    match e.problem {
        DecodeProblem::UnknownApi { api } => format!("api {api:#05X}"),
        _ => "undecodable".to_owned(),
    }
}

/// Describes any frame: device, frame name and decoded signals with units.
#[must_use]
pub fn describe(frame: &Frame) -> Description {
    let device = identify(frame);
    let id = frame.frc_id();
    match device.kind {
        DeviceKind::StandardId => Description::unknown(device, None),
        DeviceKind::Spark => match rev::decode(frame) {
            Ok(d) => {
                let mut out = Description::new(device, d.message.name());
                out.signals = d.message.signals(frame);
                if let rev::SparkMessage::Legacy(_) = d.message {
                    out.note = Some(
                        "legacy SPARK firmware (24 or older): payload not decoded; update to 25+"
                            .into(),
                    );
                } else if let rev::SparkMessage::LegacyStatus0(s) = d.message
                    && !s.is_firmware_25_placeholder()
                {
                    out.note = Some("legacy SPARK firmware (24 or older)".into());
                } else {
                    out.note = d.message.summary().map(Cow::Owned);
                }
                out
            }
            Err(e) => Description::failed(device, e),
        },
        DeviceKind::RoboRio => {
            if roborio::is_heartbeat_frame(frame) {
                match roborio::decode_heartbeat(frame) {
                    Ok(_) => {
                        let mut out = Description::new(device, roborio::HEARTBEAT.name);
                        out.signals = roborio::HEARTBEAT.decode_signals(frame.data());
                        out
                    }
                    Err(e) => Description::failed(device, e),
                }
            } else {
                Description::unknown(device, id)
            }
        }
        DeviceKind::FrcBroadcast => match roborio::decode_broadcast(frame) {
            Ok(m) => Description::new(device, m.name()),
            Err(e) => Description::failed(device, e),
        },
        DeviceKind::Redux(_) => match redux::decode(frame) {
            Ok(d) => {
                let name = d.spec().map_or("unknown", |s| s.frame.name);
                let mut out = Description::new(device, name);
                out.signals = d.signals(frame);
                out
            }
            Err(e) => Description::failed(device, e),
        },
        DeviceKind::ReduxBroadcast => match redux::broadcast_spec(frame.id()) {
            Some(s) => Description::new(device, s.name),
            None => Description::unknown(device, id),
        },
        DeviceKind::Ctre(_) => {
            if let Some(on) = ctre::non_frc_enable(frame) {
                let mut out = Description::new(device, "NON_FRC_ENABLE");
                out.signals.push(SignalValue {
                    name: "enable",
                    value: Value::Bool(on),
                    unit: "",
                });
                out
            } else {
                let mut out = Description::unknown(device, id);
                out.known = true;
                out.note = Some("CTRE payload (protocol not public)".into());
                out
            }
        }
        DeviceKind::Unknown { .. } => Description::unknown(device, id),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_devices_like_the_issue_does() {
        let spark = Frame::extended(0x0205_B802, &[0; 8]).unwrap();
        assert_eq!(identify(&spark).to_string(), "REV SPARK #2");
        let rio = Frame::extended(roborio::HEARTBEAT_ID, &[0; 8]).unwrap();
        assert_eq!(identify(&rio).to_string(), "roboRIO");
        let cc = Frame::extended(FrcId::with_api(7, 4, 0x050, 20).raw(), &[0; 8]).unwrap();
        assert_eq!(identify(&cc).to_string(), "CTRE encoder #20");
        let mag = Frame::extended(0x070E_07C3, &[0; 6]).unwrap();
        assert_eq!(identify(&mag).to_string(), "Redux Canandmag #3");
        assert_eq!(
            identify(&Frame::extended(0, &[]).unwrap()).to_string(),
            "FRC broadcast"
        );
    }

    #[test]
    fn describes_with_units() {
        let raw: u64 = 1638 << 16 | 273 << 28;
        let f = Frame::extended(0x0205_B802, &raw.to_le_bytes()).unwrap();
        let d = describe(&f);
        assert_eq!(d.frame, "STATUS_0");
        let v = d.signals.iter().find(|s| s.name == "VOLTAGE").unwrap();
        assert_eq!(v.to_string(), "VOLTAGE=12 V");
        assert!(d.error.is_none() && d.known);
        let hb = describe(
            &Frame::extended(roborio::HEARTBEAT_ID, &[0, 0, 0, 0, 0x12, 0, 0, 0]).unwrap(),
        );
        assert_eq!(hb.frame, "rio_heartbeat");
        assert!(
            hb.signals
                .iter()
                .any(|s| s.name == "system_watchdog" && s.value == Value::Uint(1))
        );
    }

    #[test]
    fn describes_errors_and_unknowns() {
        let d = describe(&Frame::extended(0x0205_B802, &[0; 2]).unwrap());
        assert_eq!(d.frame, "STATUS_0");
        assert!(d.error.is_some() && !d.known);
        let d = describe(&Frame::extended(FrcId::with_api(10, 8, 0x123, 4).raw(), &[]).unwrap());
        assert_eq!(d.device.to_string(), "Team Use miscellaneous #4");
        let r = identify(&Frame::extended(FrcId::with_api(20, 99, 0, 1).raw(), &[]).unwrap());
        assert_eq!(r.to_string(), "manufacturer 99 device type 20 #1");
        assert_eq!(d.frame, "api 0x123");
        assert!(!d.known);
        let d = describe(&Frame::extended(FrcId::with_api(2, 4, 0x041, 1).raw(), &[0; 8]).unwrap());
        assert!(d.known && d.note.is_some());
        let d = describe(&Frame::extended(0x0205_1841, &[0; 8]).unwrap());
        assert!(d.note.unwrap().contains("legacy"));
        let d = describe(&Frame::extended(0x0205_3841, &[6, 2, 1, 0, 0, 0, 0]).unwrap());
        assert_eq!(d.note.as_deref(), Some("Idle Mode = 1: success"));
    }
}
