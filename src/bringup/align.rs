//! `align`: the seed's enable ritual — bring every wheel to 0 (facing forward, never reversed) so
//! a person can confirm at a glance that the offsets are right; and `identify`: blink a device.

use std::time::Duration;

use serde::Serialize;

use crate::devices::redux::{ReduxDevice, ReduxMessage};
use crate::profile::Encoder;
use crate::swerve::SpinMode;

use super::configure::{self, MotionConfig};
use super::motion::{self};
use super::rig::{MotorRef, Rig, RigError, wrap_pi};
use super::{Event, Observer};

/// Options.
#[derive(Debug, Clone)]
pub struct AlignOptions {
    pub corners: Vec<String>,
    /// Aligned when within this of 0, degrees.
    pub tolerance_deg: f64,
    /// Give up after this long.
    pub timeout: Duration,
    /// Hold the wheels at 0 this long once aligned (to look at them).
    pub hold: Duration,
    /// The user armed on purpose.
    pub arm: bool,
    /// Skip configuring the motor controllers first (`--no-configure`).
    pub no_configure: bool,
}

impl Default for AlignOptions {
    fn default() -> Self {
        Self {
            corners: Vec::new(),
            tolerance_deg: 2.0,
            timeout: Duration::from_secs(3),
            hold: Duration::from_millis(500),
            arm: false,
            no_configure: false,
        }
    }
}

/// One module.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlignCorner {
    pub corner: String,
    pub module: String,
    pub start_deg: f64,
    pub final_deg: f64,
    pub aligned: bool,
}

/// The report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlignReport {
    pub schema: u32,
    /// Whether the tool configured the motor controllers first (`--no-configure`: not).
    pub configuration: MotionConfig,
    pub tolerance_deg: f64,
    pub corners: Vec<AlignCorner>,
    /// Time until every wheel was within tolerance, seconds.
    pub aligned_after_s: Option<f64>,
}

impl AlignReport {
    #[must_use]
    pub fn ok(&self) -> bool {
        self.corners.iter().all(|c| c.aligned)
    }
}

/// Brings every selected wheel to 0.
pub fn align(
    rig: &mut Rig<'_>,
    opts: &AlignOptions,
    obs: &mut dyn Observer,
) -> Result<AlignReport, RigError> {
    if !opts.arm {
        return Err(RigError::Config(
            "align turns the wheels: stand clear and pass --arm".into(),
        ));
    }
    let configuration = configure::before_motion(rig, !opts.no_configure, obs)?;
    let mut modules = motion::seed(rig, &opts.corners, obs)?;
    let start: Vec<f64> = modules.iter().map(|m| m.seed_angle).collect();
    motion::arm(rig, &modules, false, obs)?;
    obs.event(&Event::Phase {
        name: "aligning",
        detail: "every wheel to 0° (forward)".into(),
    });
    for m in &mut modules {
        // Step 2, not Step 3: the wheel's front must face forward, not backward.
        m.command(0.0, SpinMode::SmallestAngle);
    }
    let t0 = rig.now();
    let tol = opts.tolerance_deg.to_radians();
    let mut aligned_at = None;
    let result = (|| -> Result<(), RigError> {
        loop {
            motion::cycle(rig, &mut modules)?;
            let now = rig.now();
            let all = modules
                .iter()
                .all(|m| wrap_pi(m.abs_unwrapped).abs() <= tol);
            if all && aligned_at.is_none() {
                aligned_at = Some(now);
            } else if !all {
                aligned_at = None;
            }
            if aligned_at.is_some_and(|t| now.saturating_sub(t) >= opts.hold) {
                return Ok(());
            }
            if now.saturating_sub(t0) >= opts.timeout {
                return Ok(());
            }
        }
    })();
    motion::disarm(rig, obs);
    result?;
    let corners = modules
        .iter()
        .zip(start)
        .map(|(m, s)| {
            let f = wrap_pi(m.abs_unwrapped);
            AlignCorner {
                corner: m.corner.name.clone(),
                module: m.corner.module.clone(),
                start_deg: s.to_degrees(),
                final_deg: f.to_degrees(),
                aligned: f.abs() <= tol,
            }
        })
        .collect();
    Ok(AlignReport {
        schema: 1,
        configuration,
        tolerance_deg: opts.tolerance_deg,
        corners,
        aligned_after_s: aligned_at.map(|t| t.saturating_sub(t0).as_secs_f64()),
    })
}

/// What `identify` blinked.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Identified {
    pub target: String,
    /// `front_left.spin`, or `null` for a raw ID not in the profile.
    pub role: Option<String>,
    pub device: String,
    pub id: u8,
    /// Whether the device showed it heard (a SPARK keeps sending status frames; a Redux device
    /// answers its party mode). `false`: nothing heard from that ID afterwards.
    pub heard: bool,
}

/// Blinks a device: `TARGET` is `CORNER.drive`, `CORNER.spin`, `CORNER.encoder` (Redux
/// Canandmag only; CANcoders blink from CTRE's Tuner X), `gyro` (Canandgyro), or a raw SPARK CAN
/// ID (`8`, `spark:8`). The LED blinks for a few seconds; nothing moves.
pub fn identify(
    rig: &mut Rig<'_>,
    target: &str,
    obs: &mut dyn Observer,
) -> Result<Identified, RigError> {
    enum Dev {
        Motor(MotorRef),
        Redux(ReduxDevice, u8),
    }
    let profile = rig.profile;
    let parse_id = |s: &str| -> Option<u8> { s.parse::<u8>().ok().filter(|&n| n <= 62) };
    let (dev, role) = if let Some(id) =
        parse_id(target).or_else(|| target.strip_prefix("spark:").and_then(parse_id))
    {
        let found = profile.corners.iter().find_map(|c| {
            if c.drive_id == id {
                Some((format!("{}.drive", c.name), MotorRef::drive(id)))
            } else if c.spin_id == id {
                Some((format!("{}.spin", c.name), MotorRef::spin(id)))
            } else {
                None
            }
        });
        // An ID the profile does not name is asked as the spin motors' kind of controller.
        let m = found.as_ref().map_or(MotorRef::spin(id), |f| f.1);
        (Dev::Motor(m), found.map(|f| f.0))
    } else if target == "gyro" {
        match profile.gyro.kind {
            crate::profile::GyroKind::Canandgyro { id } => {
                (Dev::Redux(ReduxDevice::Canandgyro, id), Some("gyro".into()))
            }
            k => {
                return Err(RigError::Config(format!(
                    "the profile's gyro is a {}, which this tool cannot blink",
                    k.name()
                )));
            }
        }
    } else {
        let Some((corner, part)) = target.split_once('.') else {
            return Err(RigError::Config(format!(
                "`{target}`: expected CORNER.drive, CORNER.spin, CORNER.encoder, gyro, or a CAN \
                 ID (0–62)"
            )));
        };
        let c = rig.corner(corner)?;
        let dev = match part {
            "drive" => Dev::Motor(MotorRef::drive(c.drive_id)),
            "spin" => Dev::Motor(MotorRef::spin(c.spin_id)),
            "encoder" => match c.encoder {
                Encoder::Canandmag { id } => Dev::Redux(ReduxDevice::Canandmag, id),
                Encoder::Cancoder { id } => {
                    return Err(RigError::Config(format!(
                        "{target} is CANcoder {id}: CTRE's protocol is not public; blink it \
                         from Tuner X"
                    )));
                }
                Encoder::SparkDutyCycle | Encoder::SparkAnalog => {
                    Dev::Motor(MotorRef::spin(c.spin_id))
                }
            },
            other => {
                return Err(RigError::Config(format!(
                    "`{other}`: expected drive, spin or encoder after `{corner}.`"
                )));
            }
        };
        (dev, Some(target.to_string()))
    };
    let (device, id) = match &dev {
        Dev::Motor(m) => (rig.motor_kind(m.role).to_string(), m.id),
        Dev::Redux(d, id) => (format!("Redux {}", d.name()), *id),
    };
    rig.telemetry = super::rig::Telemetry::default();
    let detail = match &dev {
        Dev::Motor(m) => rig.identify_motor(*m)?,
        Dev::Redux(d, id) => {
            let frame = ReduxMessage::PartyMode { level: 1 }
                .encode(*d, *id)
                .map_err(|e| RigError::Config(e.to_string()))?;
            rig.send(&frame)?;
            format!("{device} {id}: blinking its LED")
        }
    };
    obs.event(&Event::Phase {
        name: "identify",
        detail,
    });
    rig.pump(Duration::from_millis(300))?;
    let heard = match dev {
        Dev::Motor(m) => rig.motor_heard(m),
        Dev::Redux(_, id) => rig
            .telemetry
            .others
            .keys()
            .any(|r| r.device_number == Some(id) && r.vendor == crate::devices::Vendor::Redux),
    };
    Ok(Identified {
        target: target.to_string(),
        role,
        device,
        id,
        heard,
    })
}
