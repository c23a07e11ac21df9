//! `probe`: who is on the bus. Listen passively (default 2.5 s — the SPARK's unique-ID broadcast
//! comes every 2 s, and duplicate detection needs it), then ask every seen or expected SPARK its
//! firmware, and every expected CANcoder through the backend. Report each expected device as
//! present / missing / wrong type / duplicate, every unexpected device, legacy firmware, a
//! roboRIO heartbeat, per-device frame rates and the bus load. Then read, from every motor
//! controller present, the settings that decide what the tool's setpoints mean
//! ([`configure::drift`]: conversion factors, Inverted, closed-loop sensor, motor type, PID wrap,
//! a spin P gain of 0) and report any that differ as a problem, with what to do.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;

use serde::Serialize;

use crate::can::{Bus, load};
use crate::devices::ctre_phoenix::talonfx::FrcLock;
use crate::devices::ctre_phoenix::{CancoderBackend, SensorDirection, model};
use crate::devices::{self as dev, rev::SparkMessage};
use crate::profile::{CanDevice, Corner, DeviceKind, DeviceRole, OffsetConvention, Profile};

use super::configure::{self, DriftEntry, Want};
use super::heading::GyroState;
use super::rig::{Rig, RigError, Telemetry};
use super::{Event, Observer};

/// Default passive listening time.
pub const DEFAULT_LISTEN: Duration = Duration::from_millis(2500);
/// How long to wait for firmware answers after asking.
pub const FIRMWARE_WAIT: Duration = Duration::from_millis(100);
/// A device heard while listening but silent for this long at the end (and not answering) has
/// dropped off the bus.
pub const SILENT_AFTER: Duration = Duration::from_millis(500);
/// SPARK firmware older than this speaks the legacy frame set (REV: 25.0 changed the protocol).
pub const MODERN_FIRMWARE_MAJOR: u8 = 25;

/// A device's status in the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Present,
    Missing,
    Duplicate,
    Unexpected,
    WrongType,
}

impl Status {
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Present => "present",
            Self::Missing => "missing",
            Self::Duplicate => "duplicate",
            Self::Unexpected => "unexpected",
            Self::WrongType => "wrong_type",
        }
    }
}

/// One device line of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeviceReport {
    /// `front_left.spin`, `gyro`, or `null` for an unexpected device.
    pub role: Option<String>,
    pub id: u8,
    /// `rev`, `ctre`, `redux`, …
    pub vendor: String,
    /// What it is (`REV SPARK`, `CTRE CANcoder`, …).
    pub kind: String,
    pub status: Status,
    /// Firmware version as the device reports it, if asked and answered.
    pub firmware: Option<String>,
    /// Firmware older than the frame set this tool speaks (SPARK < 25).
    pub legacy_firmware: bool,
    /// Frames per second heard while listening (`null` for devices not on the wire, such as
    /// CANcoders read through CTRE's runtime).
    pub hz: Option<f64>,
    /// SPARK unique IDs heard on this CAN ID (two or more: a duplicate).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unique_ids: Vec<u32>,
    /// What is wrong, and what to do, in a sentence.
    pub detail: Option<String>,
    /// A CANcoder read through CTRE's runtime: its device-resident configuration against the
    /// profile (flattened into this entry; absent for other devices).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub cancoder: Option<CancoderCheck>,
    /// A motor controller of the profile: the settings it holds that change what the tool's
    /// setpoints mean (conversion factors, Inverted, closed-loop sensor, motor type, PID wrap,
    /// a spin P gain of 0), each with what the tool expects; empty when none. Absent for other
    /// devices, and for controllers that are missing or on legacy firmware.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub config_drift: Option<Vec<DriftEntry>>,
    /// The gyro as its heading source reads it (only on the gyro's entry).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gyro: Option<GyroCheck>,
    /// A motor controller that can be FRC-locked (a Talon FX read through Phoenix 6): whether
    /// it is, how that was told, and the fix (absent for other devices).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frc_lock: Option<FrcLockCheck>,
}

/// A Talon FX's FRC lock (TALONFX.md §2): a device that has seen a roboRIO obeys only the
/// Driver Station's enable, so nothing this tool does can move it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FrcLockCheck {
    /// `locked`, `unlocked` or `unknown`.
    pub state: &'static str,
    /// How it was told: `lock signal` (the device's `FrcLock` signal), `enable test` (the
    /// enable was fed with `NeutralOut` as the only request: `DeviceEnable` followed or not),
    /// or `none`.
    pub by: &'static str,
    /// What was seen, in words.
    pub detail: String,
    /// What to do about a lock (`FrcLock::FIX`), when locked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fix: Option<&'static str>,
}

impl FrcLockCheck {
    fn from_signal(lock: &FrcLock) -> Self {
        match lock {
            FrcLock::Locked => Self {
                state: "locked",
                by: "lock signal",
                detail: "the device reports FrcLock = locked".into(),
                fix: Some(FrcLock::FIX),
            },
            FrcLock::Unlocked => Self {
                state: "unlocked",
                by: "lock signal",
                detail: "the device reports FrcLock = unlocked".into(),
                fix: None,
            },
            FrcLock::Unknown(why) => Self {
                state: "unknown",
                by: "none",
                detail: format!("the lock signal cannot be read ({why})"),
                fix: None,
            },
        }
    }
}

/// Reads each present Talon FX's FRC lock; where the signal cannot be read, the behavioural
/// check: feed the enable with `NeutralOut` as the only request and see whether `DeviceEnable`
/// follows ([`crate::bringup::safety::ArmGuard::probe_talon_enable`] — nothing can move: a
/// Talon enabled with `NeutralOut` applies no output, and the guard sends nothing else).
fn probe_frc_locks(rig: &mut Rig<'_>, devices: &mut [DeviceReport], problems: &mut Vec<String>) {
    let talons: Vec<usize> = devices
        .iter()
        .enumerate()
        .filter(|(_, d)| d.frc_lock.is_some() && d.status == Status::Present)
        .map(|(i, _)| i)
        .collect();
    let unknown: Vec<usize> = talons
        .iter()
        .copied()
        .filter(|&i| {
            devices[i]
                .frc_lock
                .as_ref()
                .is_some_and(|l| l.state == "unknown")
        })
        .collect();
    if !unknown.is_empty() {
        let ids: Vec<u8> = unknown.iter().map(|&i| devices[i].id).collect();
        match rig.guard.probe_talon_enable(&ids) {
            Ok(seen) => {
                for (&i, enabled) in unknown.iter().zip(seen) {
                    let l = devices[i].frc_lock.as_mut().expect("a Talon's entry");
                    match enabled {
                        Some(true) => {
                            l.state = "unlocked";
                            l.by = "enable test";
                            l.detail =
                                "fed the enable (NeutralOut only): DeviceEnable followed".into();
                        }
                        Some(false) => {
                            l.state = "locked";
                            l.by = "enable test";
                            l.detail = "fed the enable (NeutralOut only) and the device did not \
                                        enable: FRC-locked (or disabled by a fault)"
                                .into();
                            l.fix = Some(FrcLock::FIX);
                        }
                        None => {
                            l.detail = format!(
                                "{}; its status could not be read for the enable test",
                                l.detail
                            );
                        }
                    }
                }
            }
            Err(e) => {
                for &i in &unknown {
                    let l = devices[i].frc_lock.as_mut().expect("a Talon's entry");
                    l.detail = format!("{}; no verdict from the enable test: {e}", l.detail);
                }
            }
        }
    }
    for &i in &talons {
        let d = &devices[i];
        if let Some(l) = &d.frc_lock
            && l.state == "locked"
        {
            problems.push(format!(
                "{} ({} {}): FRC-locked ({}): it obeys only a Driver Station's enable, so no \
                 procedure can move it. Fix: {}",
                d.role.as_deref().unwrap_or("-"),
                d.kind,
                d.id,
                l.detail,
                FrcLock::FIX
            ));
        }
    }
}

/// The profile's gyro read through the rig's heading source, the one every procedure uses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GyroCheck {
    /// Where it is read from (`navX on /dev/ttyACM0`).
    pub source: String,
    pub state: GyroState,
    /// Continuous degrees, counter-clockwise positive (`gyro.yaw_inverted` applied).
    pub heading_deg: Option<f64>,
    pub update_hz: Option<f64>,
    pub samples: u64,
    pub bad_packets: u64,
    /// The mount pose configured in the device (Pigeon 2).
    pub mount_pose: Option<String>,
    pub faults: Vec<String>,
    pub sticky_faults: Vec<String>,
    pub notes: Vec<String>,
    /// Why the state is not `ok`.
    pub detail: Option<String>,
}

/// Reads the gyro through the rig; puts what it says into the gyro's entry (adding one for a
/// gyro not on CAN: a navX on USB) and its problems into `problems`.
fn probe_gyro(rig: &mut Rig<'_>, devices: &mut Vec<DeviceReport>, problems: &mut Vec<String>) {
    if rig.profile.gyro.kind == crate::profile::GyroKind::None || !rig.has_heading() {
        return;
    }
    let g = rig.gyro();
    let Some((source, det)) = rig.gyro_details() else {
        return;
    };
    let check = GyroCheck {
        source,
        state: g.state,
        heading_deg: g.heading_rad.map(f64::to_degrees),
        update_hz: g.update_hz,
        samples: g.samples,
        bad_packets: g.bad_packets,
        mount_pose: det.mount_pose.clone(),
        faults: det.faults.clone(),
        sticky_faults: det.sticky_faults.clone(),
        notes: det.notes.clone(),
        detail: g.detail.clone(),
    };
    let i = if let Some(i) = devices
        .iter()
        .position(|d| d.role.as_deref() == Some("gyro"))
    {
        i
    } else {
        // Not on CAN: its own entry, present when it answers.
        let answers = g.samples > 0 && g.state != GyroState::Disconnected;
        devices.push(DeviceReport {
            role: Some("gyro".into()),
            id: 0,
            vendor: "kauai".into(),
            kind: "Kauai Labs navX (USB serial)".into(),
            status: if answers {
                Status::Present
            } else {
                Status::Missing
            },
            firmware: None,
            legacy_firmware: false,
            hz: g.update_hz,
            unique_ids: Vec::new(),
            detail: (!answers).then(|| g.summary()),
            cancoder: None,
            gyro: None,
            frc_lock: None,
            config_drift: None,
        });
        if !answers {
            problems.push(format!("gyro: missing: {}", g.summary()));
        }
        devices.len() - 1
    };
    let d = &mut devices[i];
    // A CAN gyro read through its vendor's runtime (a Pigeon 2 through Phoenix 6) answers there
    // even when none of its frames reached the tool's own socket (the simulator's): present.
    let answers = g.samples > 0 && g.state != GyroState::Disconnected;
    if d.status == Status::Missing && answers {
        let missing = format!(
            "{} (ID {}): missing",
            d.role.as_deref().unwrap_or("gyro"),
            d.id
        );
        problems.retain(|m| !m.starts_with(&missing));
        d.status = Status::Present;
        d.detail = None;
    }
    if d.firmware.is_none() {
        d.firmware.clone_from(&det.firmware);
    }
    // Calibrating is a freshly powered gyro doing its job (reported, not a problem); stale or
    // silent is not.
    if d.status == Status::Present && !matches!(g.state, GyroState::Ok | GyroState::Calibrating) {
        problems.push(format!("gyro: {}", g.summary()));
    }
    if !det.faults.is_empty() {
        problems.push(format!("gyro: active faults: {}", det.faults.join(", ")));
    }
    // More than 1 in 100 packets thrown away: a bad USB cable, or a noisy port.
    if g.bad_packets > 0 && g.bad_packets * 100 > g.samples {
        problems.push(format!(
            "gyro: {} bad packets for {} good ones: check its USB cable and connector",
            g.bad_packets, g.samples
        ));
    }
    d.gyro = Some(check);
}

/// A CANcoder's device-resident configuration checked against the profile, so the offset and the
/// inversion are each applied exactly once.
///
/// Under `offset_convention = "profile"` the device's `MagnetOffset` must be 0 (software subtracts
/// `offset_rotations`); under `"device"` it must be `model::device_offset_for_forward_reading(
/// offset_rotations)` (the device already reads 0 with the wheel forward). A factory reset or a
/// hand edit in Tuner X shows up as disagreement. The reading is taken as the device reports it
/// (after `SensorDirection`) and then negated in software when `encoder_inverted`, so the two must
/// not both invert.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CancoderCheck {
    /// `MagnetOffset` as stored in the device, rotations.
    pub magnet_offset_rotations: f64,
    /// What the profile's convention needs it to be (`null`: the module is uncalibrated under
    /// the `device` convention, so nothing can be expected).
    pub expected_magnet_offset_rotations: Option<f64>,
    /// The module's `offset_convention` (`profile` or `device`).
    pub offset_convention: String,
    /// Whether the device's `MagnetOffset` agrees with the profile (within one count, modulo a
    /// rotation: [`model::offsets_agree`]); `null` when nothing can be expected.
    pub offset_agrees: Option<bool>,
    /// `SensorDirection` as stored in the device.
    pub sensor_direction: SensorDirection,
    /// The profile's `encoder_inverted`.
    pub encoder_inverted: bool,
    /// Where the encoder's inversion is applied: `none`, `software` (`encoder_inverted`),
    /// `device` (`SensorDirection` `Clockwise_Positive`) or `both` (they cancel: a problem).
    pub inversion: &'static str,
    /// `AbsoluteSensorDiscontinuityPoint`, rotations (informational: readings are wrapped).
    pub discontinuity_point_rotations: f64,
}

/// Reads CANcoder `id`'s configuration and checks it against `corner`'s calibration; returns the
/// check and the problems found (each says what to do).
fn check_cancoder(
    b: &mut dyn CancoderBackend,
    id: u8,
    role: &str,
    corner: &Corner,
) -> Result<(CancoderCheck, Vec<String>), String> {
    let cfg = b
        .config(id)
        .map_err(|e| format!("{role} (CANcoder {id}): cannot read its configuration: {e}"))?;
    let cal = &corner.calibration;
    let m = cfg.magnet_offset_rotations;
    let expected = match cal.offset_convention {
        OffsetConvention::Profile => Some(0.0),
        OffsetConvention::Device => cal
            .offset_rotations()
            .map(model::device_offset_for_forward_reading),
    };
    let agrees = expected.map(|e| model::offsets_agree(m, e));
    let device_inverts = cfg.sensor_direction == SensorDirection::ClockwisePositive;
    let inversion = match (device_inverts, cal.encoder_inverted) {
        (false, false) => "none",
        (false, true) => "software",
        (true, false) => "device",
        (true, true) => "both",
    };
    let mut problems = Vec::new();
    let rewrite = format!(
        "with the wheel facing forward, `swerve offsets --write --write-device --corner {}`",
        corner.name
    );
    match (cal.offset_convention, agrees, expected) {
        (OffsetConvention::Profile, Some(false), _) => problems.push(format!(
            "{role} (CANcoder {id}): its MagnetOffset is {m:.4} rot, but the profile's \
             offset_convention = \"profile\" needs 0 (software subtracts offset_rotations), so \
             the offset would be applied twice (a hand edit in Tuner X?): set MagnetOffset to 0 \
             in Tuner X and run `swerve offsets` again, or keep the offset in the device: {rewrite}"
        )),
        (OffsetConvention::Device, Some(false), Some(e)) => problems.push(format!(
            "{role} (CANcoder {id}): its MagnetOffset is {m:.4} rot, but the profile \
             (offset_convention = \"device\", offset_rotations = {:.4}) expects {e:.4}, so its \
             angle is wrong (a factory reset or a hand edit in Tuner X?): measure and write it \
             again, {rewrite}",
            cal.offset_rotations().unwrap_or(0.0)
        )),
        (OffsetConvention::Device, None, _) => problems.push(format!(
            "{role} (CANcoder {id}): offset_convention = \"device\" but the module has no \
             offset_rotations to check MagnetOffset ({m:.4} rot) against: {rewrite}"
        )),
        _ => {}
    }
    if inversion == "both" {
        problems.push(format!(
            "{role} (CANcoder {id}): its SensorDirection is Clockwise_Positive (the device \
             inverts) and the profile's encoder_inverted = true (software inverts again): the two \
             cancel. Keep one: set SensorDirection to CounterClockwise_Positive in Tuner X (then \
             encoder_inverted applies), or set encoder_inverted = false; then check the direction \
             with `swerve step`"
        ));
    }
    Ok((
        CancoderCheck {
            magnet_offset_rotations: m,
            expected_magnet_offset_rotations: expected,
            offset_convention: cal.offset_convention.name().to_string(),
            offset_agrees: agrees,
            sensor_direction: cfg.sensor_direction,
            encoder_inverted: cal.encoder_inverted,
            inversion,
            discontinuity_point_rotations: cfg.discontinuity_point_rotations,
        },
        problems,
    ))
}

/// The whole report (`--json` prints it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeReport {
    pub schema: u32,
    pub interface: String,
    pub listen_s: f64,
    pub devices: Vec<DeviceReport>,
    /// A roboRIO heartbeat was heard: SPARKs that saw it ignore the bench heartbeat.
    pub roborio: bool,
    /// Bus load while listening, fraction of capacity (0–1), worst-case bit stuffing.
    pub bus_load: f64,
    pub frames: u64,
    /// One line per problem found; empty when all is well.
    pub problems: Vec<String>,
}

impl ProbeReport {
    #[must_use]
    pub fn ok(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Probe options.
#[derive(Debug, Clone)]
pub struct ProbeOptions {
    pub listen: Duration,
}

impl Default for ProbeOptions {
    fn default() -> Self {
        Self {
            listen: DEFAULT_LISTEN,
        }
    }
}

fn role_name(d: &CanDevice) -> String {
    let r = match d.role {
        DeviceRole::Drive => "drive",
        DeviceRole::Spin => "spin",
        DeviceRole::Encoder => "encoder",
        DeviceRole::Gyro => "gyro",
    };
    match &d.corner {
        Some(c) => format!("{c}.{r}"),
        None => r.to_string(),
    }
}

fn kind_label(k: DeviceKind) -> (&'static str, &'static str) {
    match k {
        DeviceKind::RevMotorController => ("rev", "REV SPARK"),
        DeviceKind::CtreTalonFx => ("ctre", "CTRE Talon FX"),
        DeviceKind::CtreCancoder => ("ctre", "CTRE CANcoder"),
        DeviceKind::CtrePigeon2 => ("ctre", "CTRE Pigeon 2"),
        DeviceKind::ReduxEncoder => ("redux", "Redux Canandmag"),
        DeviceKind::ReduxGyro => ("redux", "Redux Canandgyro"),
    }
}

/// Counts the expected device `kind` `id` present when its own frames are among `others` (a
/// real bus): the rate it was heard at, and its frames claimed so they are not listed again as
/// an unexpected device. Whether it was heard.
fn heard_on_wire(
    others: &BTreeMap<dev::DeviceRef, (u64, Duration, Duration)>,
    kind: DeviceKind,
    id: u8,
    secs: f64,
    rep: &mut DeviceReport,
    claimed: &mut BTreeSet<dev::DeviceRef>,
) -> bool {
    let Some((other, n)) = others
        .iter()
        .find(|(r, _)| r.device_number == Some(id) && matches_kind(kind, r))
    else {
        return false;
    };
    rep.status = Status::Present;
    rep.hz = Some(n.0 as f64 / secs);
    claimed.insert(*other);
    true
}

/// Whether a device heard on the wire is of the profile's kind.
#[allow(clippy::trivially_copy_pass_by_ref)] // used as a filter over `&DeviceRef`s
fn matches_kind(k: DeviceKind, d: &dev::DeviceRef) -> bool {
    use dev::DeviceKind as K;
    use dev::ctre::CtreKind as C;
    use dev::redux::ReduxDevice as R;
    matches!(
        (k, d.kind),
        (DeviceKind::RevMotorController, K::Spark)
            | (DeviceKind::CtreTalonFx, K::Ctre(C::Talon))
            | (DeviceKind::CtreCancoder, K::Ctre(C::Cancoder))
            | (DeviceKind::CtrePigeon2, K::Ctre(C::Pigeon))
            | (DeviceKind::ReduxEncoder, K::Redux(R::Canandmag))
            | (DeviceKind::ReduxGyro, K::Redux(R::Canandgyro))
    )
}

fn vendor_name(v: dev::Vendor) -> String {
    match v {
        dev::Vendor::Frc => "frc".into(),
        dev::Vendor::Ni => "ni".into(),
        dev::Vendor::Ctre => "ctre".into(),
        dev::Vendor::Rev => "rev".into(),
        dev::Vendor::Redux => "redux".into(),
        dev::Vendor::Other(m) => format!("manufacturer {m}"),
    }
}

/// What a passive listen heard: `probe`'s first phase, and `doctor`'s look at the bus.
#[derive(Debug, Clone)]
pub struct Heard {
    /// Everything heard during the listen (and only that).
    pub telemetry: Telemetry,
    /// Bus time the listen started, and when it was planned to end.
    pub start: Duration,
    pub end: Duration,
    /// How long it listened (at least 1 ms).
    pub listened: Duration,
    /// Bus load over the listen at `bitrate`, fraction of capacity (worst-case bit stuffing).
    pub bus_load: f64,
}

/// Listens passively for `duration` on the rig's bus, reporting progress; sends nothing. The
/// rig's telemetry restarts with the listen.
pub fn listen(
    rig: &mut Rig<'_>,
    duration: Duration,
    bitrate: u32,
    obs: &mut dyn Observer,
) -> Result<Heard, RigError> {
    obs.event(&Event::Phase {
        name: "listening",
        detail: format!(
            "{:.1} s on {} (passive)",
            duration.as_secs_f64(),
            rig.guard.name()
        ),
    });
    let start = rig.now();
    rig.telemetry = Telemetry::default();
    let end = start + duration;
    while rig.now() < end {
        let step = (end.saturating_sub(rig.now())).min(Duration::from_millis(100));
        rig.pump(step)?;
        let t = &rig.telemetry;
        obs.event(&Event::Listening {
            elapsed: rig.now().saturating_sub(start),
            total: duration,
            frames: t.frames,
            devices: t.sparks.len() + t.others.len() + usize::from(t.roborio.is_some()),
        });
    }
    let listened = rig
        .now()
        .saturating_sub(start)
        .max(Duration::from_millis(1));
    let telemetry = rig.telemetry.clone();
    let bus_load = load::load_fraction(telemetry.load_bits, listened, bitrate);
    Ok(Heard {
        telemetry,
        start,
        end,
        listened,
        bus_load,
    })
}

/// Runs the probe on `rig`.
#[allow(clippy::too_many_lines)] // one pass per device family; splitting scatters the report
pub fn probe(
    rig: &mut Rig<'_>,
    opts: &ProbeOptions,
    obs: &mut dyn Observer,
) -> Result<ProbeReport, RigError> {
    let profile: &Profile = rig.profile;
    let expected = profile.can_devices();
    let Heard {
        telemetry: passive,
        start,
        end,
        listened,
        bus_load,
    } = listen(rig, opts.listen, profile.bus.bitrate_bps, obs)?;
    let secs = listened.as_secs_f64();

    // Ask firmware of every SPARK seen or expected.
    let mut ask: BTreeSet<u8> = passive.sparks.keys().copied().collect();
    for d in &expected {
        if d.kind == DeviceKind::RevMotorController {
            ask.insert(d.id);
        }
    }
    obs.event(&Event::Phase {
        name: "asking firmware",
        detail: format!("{} SPARKs", ask.len()),
    });
    for &id in &ask {
        rig.send_spark(id, SparkMessage::FirmwareVersionRequest)?;
    }
    rig.pump(FIRMWARE_WAIT)?;
    let firmware = |id: u8, rig: &Rig<'_>| rig.telemetry.sparks.get(&id).and_then(|s| s.firmware);

    let mut devices = Vec::new();
    let mut problems = Vec::new();
    let mut claimed_sparks = BTreeSet::new();
    let mut claimed_others = BTreeSet::new();
    for d in &expected {
        let role = role_name(d);
        let (vendor, kind) = kind_label(d.kind);
        let mut rep = DeviceReport {
            role: Some(role.clone()),
            id: d.id,
            vendor: vendor.into(),
            kind: kind.into(),
            status: Status::Missing,
            firmware: None,
            legacy_firmware: false,
            hz: None,
            unique_ids: Vec::new(),
            detail: None,
            cancoder: None,
            config_drift: None,
            gyro: None,
            frc_lock: None,
        };
        match d.kind {
            DeviceKind::RevMotorController => {
                claimed_sparks.insert(d.id);
                let seen = passive.sparks.get(&d.id);
                let fw = firmware(d.id, rig);
                if let Some(s) = seen {
                    rep.hz = Some(s.frames as f64 / secs);
                    rep.unique_ids = s.unique_ids.iter().copied().collect();
                }
                if seen.is_some() || fw.is_some() {
                    rep.status = Status::Present;
                }
                // A SPARK sends STATUS_0 every 10 ms (REV-Specs default): one that was heard
                // and then fell silent, and did not answer the firmware request, is gone.
                if let Some(last) = seen.and_then(|s| s.last)
                    && fw.is_none()
                    && end.saturating_sub(last) > SILENT_AFTER
                {
                    rep.status = Status::Missing;
                    rep.detail = Some(format!(
                        "heard until {:.1} s into the listen, then silent (power, a loose CAN \
                         connector, or the bus went bus-off)",
                        last.saturating_sub(start).as_secs_f64()
                    ));
                }
                if let Some(v) = fw {
                    rep.firmware = Some(v.to_string());
                    rep.legacy_firmware = v.major < MODERN_FIRMWARE_MAJOR;
                }
                rep.legacy_firmware |= seen.is_some_and(|s| s.legacy)
                    || rig.telemetry.sparks.get(&d.id).is_some_and(|s| s.legacy);
                if rep.unique_ids.len() > 1 {
                    rep.status = Status::Duplicate;
                    rep.detail = Some(format!(
                        "{} SPARKs answer on CAN ID {} (unique IDs {}): give each its own ID in \
                         REV Hardware Client",
                        rep.unique_ids.len(),
                        d.id,
                        rep.unique_ids
                            .iter()
                            .map(|u| format!("{u:#010x}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ));
                }
            }
            DeviceKind::CtreTalonFx if rig.guard.has_talons() => {
                if let Some(mut port) = rig.guard.talon_port() {
                    match port.firmware(d.id) {
                        Ok(v) => {
                            rep.status = Status::Present;
                            rep.firmware = Some(v.to_string());
                            let lock = port.frc_lock(d.id);
                            rep.frc_lock = Some(FrcLockCheck::from_signal(&lock));
                            if let Ok(f) = port.faults(d.id)
                                && !f.active.is_empty()
                            {
                                problems.push(format!(
                                    "{role} ({kind} {}): active faults: {}",
                                    d.id,
                                    f.active.join(", ")
                                ));
                            }
                        }
                        Err(e) => rep.detail = Some(e.to_string()),
                    }
                }
                // Its frames on the wire (a real bus) also count as present.
                heard_on_wire(
                    &passive.others,
                    d.kind,
                    d.id,
                    secs,
                    &mut rep,
                    &mut claimed_others,
                );
            }
            DeviceKind::CtreCancoder if rig.has_cancoders() => {
                match rig.cancoders().map(|b| b.firmware(d.id)) {
                    Some(Ok(v)) => {
                        rep.status = Status::Present;
                        rep.firmware = Some(v.to_string());
                        // Its MagnetOffset and SensorDirection against the profile.
                        let corner = d.corner.as_deref().and_then(|n| profile.corner(n));
                        if let (Some(c), Some(b)) = (corner, rig.cancoders()) {
                            match check_cancoder(b, d.id, &role, c) {
                                Ok((check, found)) => {
                                    rep.cancoder = Some(check);
                                    problems.extend(found);
                                }
                                Err(e) => problems.push(e),
                            }
                        }
                    }
                    Some(Err(e)) => rep.detail = Some(e.to_string()),
                    None => {}
                }
                // CANcoder frames on the wire (a real bus) also count as present.
                heard_on_wire(
                    &passive.others,
                    d.kind,
                    d.id,
                    secs,
                    &mut rep,
                    &mut claimed_others,
                );
            }
            _ => {
                // On-wire devices of other kinds (Redux, CTRE without a backend).
                let heard = heard_on_wire(
                    &passive.others,
                    d.kind,
                    d.id,
                    secs,
                    &mut rep,
                    &mut claimed_others,
                );
                if !heard && d.kind == DeviceKind::CtreCancoder {
                    rep.detail = Some(format!(
                        "not heard on the bus, and CTRE's Phoenix 6 runtime is not available \
                         to ask it{}",
                        if rig.has_cancoders() {
                            ""
                        } else {
                            " (see `swerve probe --help`)"
                        }
                    ));
                }
            }
        }
        if rep.status == Status::Missing {
            // Something else at this ID? A wrong device type (a SPARK where a Canandmag
            // belongs, …) is a wiring or configuration mistake worth naming.
            let other = passive.others.keys().find(|r| {
                r.device_number == Some(d.id)
                    && !matches_kind(d.kind, r)
                    && !expected
                        .iter()
                        .any(|e| e.id == d.id && matches_kind(e.kind, r))
            });
            let spark_here = d.kind != DeviceKind::RevMotorController
                && passive.sparks.contains_key(&d.id)
                && !expected
                    .iter()
                    .any(|e| e.id == d.id && e.kind == DeviceKind::RevMotorController);
            if let Some(o) = other {
                rep.status = Status::WrongType;
                rep.detail = Some(format!("expected a {kind} at ID {}, heard {o}", d.id));
                claimed_others.insert(*o);
            } else if spark_here {
                rep.status = Status::WrongType;
                rep.detail = Some(format!(
                    "expected a {kind} at ID {}, heard a REV SPARK",
                    d.id
                ));
                claimed_sparks.insert(d.id);
            } else if rep.detail.is_none() {
                rep.detail = Some(format!(
                    "nothing answered: check its CAN ID, power, and the CAN wiring to {role}"
                ));
            }
        }
        if rep.legacy_firmware {
            problems.push(format!(
                "{role} (SPARK {}): legacy firmware {}: update to 25 or newer with REV Hardware \
                 Client",
                d.id,
                rep.firmware.as_deref().unwrap_or("≤ 24")
            ));
        }
        if rep.status != Status::Present {
            problems.push(format!(
                "{role} (ID {}): {}{}",
                d.id,
                rep.status.name(),
                rep.detail
                    .as_ref()
                    .map(|d| format!(": {d}"))
                    .unwrap_or_default()
            ));
        }
        devices.push(rep);
    }
    probe_frc_locks(rig, &mut devices, &mut problems);
    // Configuration drift: what the present motor controllers hold that would change the
    // meaning of the tool's setpoints (for the kinds this tool can read a configuration from).
    let wants: Vec<Want<'_>> = configure::wants(profile)
        .into_iter()
        .filter(|w| configure::controllers_for(w.controller, profile).is_some())
        .filter(|w| {
            devices.iter().any(|d| {
                d.id == w.id
                    && d.role.as_deref() == Some(w.role_name().as_str())
                    && d.status == Status::Present
                    && !d.legacy_firmware
            })
        })
        .collect();
    if !wants.is_empty() {
        obs.event(&Event::Phase {
            name: "reading configuration",
            detail: format!("{} motor controllers", wants.len()),
        });
    }
    // Controllers that drifted the same way are one problem line (a factory-fresh robot: two).
    let mut drifted: Vec<(String, Vec<String>)> = Vec::new();
    for (w, found) in wants.iter().zip(configure::drift(rig, &wants)?) {
        let role = w.role_name();
        let Some(rep) = devices
            .iter_mut()
            .find(|d| d.id == w.id && d.role.as_deref() == Some(role.as_str()))
        else {
            continue;
        };
        match found {
            Ok(entries) => {
                if !entries.is_empty() {
                    let list: Vec<String> = entries.iter().map(DriftEntry::describe).collect();
                    let what = list.join("; ");
                    let who = format!("{role} ({} {})", rep.kind, w.id);
                    match drifted.iter_mut().find(|d| d.0 == what) {
                        Some(d) => d.1.push(who),
                        None => drifted.push((what, vec![who])),
                    }
                }
                rep.config_drift = Some(entries);
            }
            Err(e) => problems.push(format!("{role} ({} {}): {e}", rep.kind, w.id)),
        }
    }
    for (what, who) in drifted {
        problems.push(format!(
            "{}: the configuration changes what the tool's setpoints mean: {what}. Run `swerve \
             configure` (`--persist` keeps it for the robot code too); step, align, check --arm \
             and drive configure it themselves unless --no-configure",
            who.join(", ")
        ));
    }
    // Unexpected SPARKs.
    for (id, s) in &passive.sparks {
        if claimed_sparks.contains(id) {
            continue;
        }
        let fw = firmware(*id, rig);
        devices.push(DeviceReport {
            role: None,
            id: *id,
            vendor: "rev".into(),
            kind: "REV SPARK".into(),
            status: Status::Unexpected,
            firmware: fw.map(|v| v.to_string()),
            legacy_firmware: s.legacy || fw.is_some_and(|v| v.major < MODERN_FIRMWARE_MAJOR),
            hz: Some(s.frames as f64 / secs),
            unique_ids: s.unique_ids.iter().copied().collect(),
            detail: Some("not in the profile".into()),
            cancoder: None,
            config_drift: None,
            gyro: None,
            frc_lock: None,
        });
        problems.push(format!("SPARK {id}: unexpected (not in the profile)"));
    }
    for (r, n) in &passive.others {
        if claimed_others.contains(r) || r.kind == dev::DeviceKind::RoboRio {
            continue;
        }
        // A device of a kind the drivetrain uses (an encoder, a gyro, a motor controller) that
        // the profile does not list is a wiring or ID mistake; anything else (a power
        // distribution hub, a pneumatics hub, another mechanism's devices) is simply listed.
        let swerve_kind = expected.iter().any(|e| matches_kind(e.kind, r));
        devices.push(DeviceReport {
            role: None,
            id: r.device_number.unwrap_or(0),
            vendor: vendor_name(r.vendor),
            kind: r.to_string(),
            status: Status::Unexpected,
            firmware: None,
            legacy_firmware: false,
            hz: Some(n.0 as f64 / secs),
            unique_ids: Vec::new(),
            detail: Some(if swerve_kind {
                "not in the profile".into()
            } else {
                "not in the profile (not a drivetrain device: listed only)".into()
            }),
            cancoder: None,
            config_drift: None,
            gyro: None,
            frc_lock: None,
        });
        if swerve_kind {
            problems.push(format!("{r}: unexpected (not in the profile)"));
        }
    }
    probe_gyro(rig, &mut devices, &mut problems);
    let roborio = rig.telemetry.roborio.is_some();
    if roborio {
        problems.push(
            "a roboRIO heartbeat (0x01011840) is on the bus: SPARKs that saw it ignore this \
             tool's heartbeat until power-cycled; disconnect the roboRIO and power-cycle them"
                .into(),
        );
    }
    Ok(ProbeReport {
        schema: 1,
        interface: rig.guard.name().to_string(),
        listen_s: secs,
        devices,
        roborio,
        bus_load,
        frames: passive.frames,
        problems,
    })
}

#[cfg(test)]
mod cancoder_check_tests {
    use super::*;
    use crate::devices::ctre_phoenix::{CancoderReading, CtreError, FirmwareVersion, MagnetConfig};

    /// A CANcoder that only has a configuration.
    struct Fake(MagnetConfig);

    impl CancoderBackend for Fake {
        fn name(&self) -> &'static str {
            "fake"
        }
        fn now(&self) -> Duration {
            Duration::ZERO
        }
        fn read(&mut self, _: u8) -> Result<CancoderReading, CtreError> {
            Err(CtreError::Unsupported("fake".into()))
        }
        fn config(&mut self, _: u8) -> Result<MagnetConfig, CtreError> {
            Ok(self.0)
        }
        fn write_config(&mut self, _: u8, c: &MagnetConfig) -> Result<(), CtreError> {
            self.0 = *c;
            Ok(())
        }
        fn firmware(&mut self, _: u8) -> Result<FirmwareVersion, CtreError> {
            Ok(FirmwareVersion::from_packed(0x1A03_0000))
        }
    }

    fn seed_corner() -> Corner {
        let text = include_str!("../../profiles/a05annex-mk4-2022.toml");
        let (p, report) = crate::profile::check_text(text, "seed");
        p.unwrap_or_else(|| panic!("{report}")).corners[0].clone()
    }

    fn config(offset: f64, direction: SensorDirection) -> MagnetConfig {
        MagnetConfig {
            magnet_offset_rotations: offset,
            sensor_direction: direction,
            ..MagnetConfig::FACTORY_DEFAULT
        }
    }

    #[test]
    fn profile_convention_needs_magnet_offset_zero() {
        let c = seed_corner();
        let mut b = Fake(config(0.0, SensorDirection::CounterClockwisePositive));
        let (check, problems) = check_cancoder(&mut b, 1, "x.encoder", &c).unwrap();
        assert_eq!(check.offset_agrees, Some(true));
        assert!(problems.is_empty(), "{problems:?}");
        b.0.magnet_offset_rotations = -0.25;
        let (check, problems) = check_cancoder(&mut b, 1, "x.encoder", &c).unwrap();
        assert_eq!(check.offset_agrees, Some(false));
        assert_eq!(problems.len(), 1);
        assert!(problems[0].contains("applied twice"), "{problems:?}");
    }

    #[test]
    fn device_convention_needs_minus_the_forward_reading() {
        let mut c = seed_corner();
        c.calibration.offset_convention = OffsetConvention::Device;
        let p = c.calibration.offset_rotations().unwrap();
        let want = model::device_offset_for_forward_reading(p);
        let mut b = Fake(config(want, SensorDirection::CounterClockwisePositive));
        let (check, problems) = check_cancoder(&mut b, 1, "x.encoder", &c).unwrap();
        assert_eq!(check.expected_magnet_offset_rotations, Some(want));
        assert!(problems.is_empty(), "{problems:?}");
        // A factory reset.
        b.0.magnet_offset_rotations = 0.0;
        let (_, problems) = check_cancoder(&mut b, 1, "x.encoder", &c).unwrap();
        assert!(problems[0].contains("factory reset"), "{problems:?}");
    }

    #[test]
    fn inversion_in_both_places_is_a_problem_in_one_is_not() {
        let mut c = seed_corner();
        for (device_cw, software, inversion, problem) in [
            (false, false, "none", false),
            (false, true, "software", false),
            (true, false, "device", false),
            (true, true, "both", true),
        ] {
            c.calibration.encoder_inverted = software;
            let direction = if device_cw {
                SensorDirection::ClockwisePositive
            } else {
                SensorDirection::CounterClockwisePositive
            };
            let mut b = Fake(config(0.0, direction));
            let (check, problems) = check_cancoder(&mut b, 1, "x.encoder", &c).unwrap();
            assert_eq!(check.inversion, inversion);
            assert_eq!(!problems.is_empty(), problem, "{problems:?}");
        }
    }
}
