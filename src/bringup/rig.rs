//! The robot as procedures see it: a [`Rig`] wraps the bus (through the [`ArmGuard`]), the
//! profile and the absolute-encoder backends, keeps the latest telemetry of every device, and
//! turns raw readings into module angles.
//!
//! Module angle from an absolute encoder (the profile's convention, `profile::model`):
//! `angle = (raw − offset) · 2π`, negated when `encoder_inverted`, wrapped to (−π, π]; `raw` is
//! the encoder's reading in rotations `[0, 1)` with no offset in the device (the `profile`
//! convention) — under the `device` convention the device already subtracts it, and the raw
//! reading is recovered as `reading + offset`.
//!
//! Spin-motor positions are kept in the *software* sense: positive turns the module
//! counter-clockwise. When the profile says `spin_inverted`, the motor's reported position is
//! negated on the way in and the target on the way out, so the core's [`SpinControl`] never knows
//! (unless its controller inverts in the device: [`MotorFamily::inverts_in_device`]).
//!
//! Motors are driven and read through the [`super::motor`] seam: the rig holds one
//! [`MotorFamily`] per role (REV SPARK over the wire, Talon FX through Phoenix 6) and no
//! procedure names a vendor.
//!
//! [`SpinControl`]: crate::swerve::SpinControl

use std::collections::{BTreeMap, BTreeSet};
use std::f64::consts::TAU;
use std::time::Duration;

use crate::can::{Bus, BusError, Frame};
use crate::devices::ctre_phoenix::{CancoderBackend, CtreError, MagnetHealth};
use crate::devices::redux::{self, ReduxDevice, ReduxMessage};
use crate::devices::rev::{self, EncoderStatus, SparkMessage, Status0};
use crate::devices::{self as dev, roborio};
use crate::profile::{Corner, Encoder, MotorController, OffsetConvention, Profile};

use super::configure::MotorRole;
use super::motor::{MotorFamily, MotorOutput, MotorRequest, MotorSample, family_for};
use super::safety::{ArmGuard, DisarmReason, SafetyError, SilentDevice, stale_limit};

// Angle wrapping is pure math: it lives in the swerve core.
pub use crate::swerve::geometry::{wrap_pi, wrap_unit};

pub use super::heading::HeadingSource;
use super::heading::{CanandgyroHeading, GyroDetails, GyroReading, GyroState};

/// How often (bus time) the heading source is given a chance to take in what arrived while a
/// procedure waits on the bus (a serial gyro's port would otherwise fill up).
pub const HEADING_SERVICE_EVERY: Duration = Duration::from_millis(5);

/// One absolute-encoder sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AbsSample {
    /// Raw reading, rotations `[0, 1)`, as if no offset were stored in the device.
    pub raw_rotations: f64,
    /// Magnet health where the encoder reports it.
    pub health: Option<MagnetHealth>,
    /// When it was taken (bus clock for wire encoders; backend clock for CANcoders).
    pub at: Duration,
}

/// What can stop a procedure.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error(transparent)]
    Safety(#[from] SafetyError),
    #[error("{corner}: absolute encoder: {source}")]
    Cancoder {
        corner: String,
        #[source]
        source: CtreError,
    },
    #[error("{corner}: {message}")]
    Encoder { corner: String, message: String },
    #[error("{0}")]
    Config(String),
    #[error("stopped: {0}")]
    Stopped(String),
    /// Watched devices went silent while armed: the procedure disarmed ([`Rig::heartbeat`]).
    #[error(
        "silent while armed — {}: disarmed, since nothing is driven blind (check the \
         device's wiring and power; a status period longer than the profile's \
         `status_period_ms` trips this too)",
        join_silent(.0)
    )]
    Silent(Vec<SilentDevice>),
}

fn join_silent(v: &[SilentDevice]) -> String {
    v.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Sample period of a Redux Canandmag's `POSITION_OUTPUT` (Redux docs: 20 ms by default).
const CANANDMAG_PERIOD: Duration = Duration::from_millis(20);
/// Sample period of a CANcoder's absolute position (Phoenix 6: 100 Hz).
const CANCODER_PERIOD: Duration = Duration::from_millis(10);
/// Sample period of the gyros the heading seam reads (every one sends at 100 Hz or more,
/// [`super::heading::STALE_AFTER`]).
const GYRO_PERIOD: Duration = Duration::from_millis(10);

/// What a watched device is.
#[derive(Debug, Clone)]
enum WatchedKind {
    /// A motor controller's motor-encoder reading (SPARK `STATUS_2`, Talon FX position).
    Motor(MotorRef),
    /// A corner's absolute encoder.
    Absolute(Box<Corner>),
    /// The heading source.
    Gyro,
}

/// One device a motion procedure watches.
#[derive(Debug, Clone)]
struct Watched {
    corner: Option<String>,
    device: String,
    kind: WatchedKind,
    limit: Duration,
}

/// The devices watched while armed, and since when ([`Rig::watch`]).
#[derive(Debug, Clone)]
struct Watch {
    since: Duration,
    devices: Vec<Watched>,
}

/// One motor controller of the profile: its role and CAN ID (a SPARK and a Talon FX may share an
/// ID, their ID spaces being separate, so the role says which family it is).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct MotorRef {
    pub role: MotorRole,
    pub id: u8,
}

impl MotorRef {
    #[must_use]
    pub const fn drive(id: u8) -> Self {
        Self {
            role: MotorRole::Drive,
            id,
        }
    }

    #[must_use]
    pub const fn spin(id: u8) -> Self {
        Self {
            role: MotorRole::Spin,
            id,
        }
    }
}

/// A command to one motor controller addressed by CAN ID ([`Rig::command_motor`]), in the
/// motor's own sense: what a procedure asks for, whatever the vendor's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotorCommand {
    /// Open-loop output, −1..1.
    Duty(f64),
    /// Closed-loop position, motor rotations.
    Position(f64),
}

/// Latest telemetry of one SPARK.
#[derive(Debug, Clone, Default)]
pub struct SparkSeen {
    pub frames: u64,
    pub first: Option<Duration>,
    pub last: Option<Duration>,
    pub unique_ids: BTreeSet<u32>,
    pub legacy: bool,
    pub status0: Option<(Status0, Duration)>,
    /// Primary (motor) encoder: position rotations, velocity rpm.
    pub status2: Option<(EncoderStatus, Duration)>,
    /// Duty-cycle absolute encoder, raw duty 0–1 (`STATUS_6`).
    pub duty: Option<(f64, bool, Duration)>,
    /// Analog input voltage (`STATUS_3`).
    pub analog_v: Option<(f64, Duration)>,
    pub firmware: Option<rev::FirmwareVersion>,
    pub param_responses: Vec<rev::ParameterWriteResponse>,
}

/// Telemetry of everything heard on the bus.
#[derive(Debug, Clone, Default)]
pub struct Telemetry {
    pub frames: u64,
    pub sparks: BTreeMap<u8, SparkSeen>,
    /// Canandmag `position_output` by ID: (absolute rotations, magnet in range, time).
    pub canandmag: BTreeMap<u8, (f64, bool, Duration)>,
    /// When a roboRIO heartbeat was first and last heard.
    pub roborio: Option<(Duration, Duration)>,
    /// Every other device heard, with frame counts.
    pub others: BTreeMap<dev::DeviceRef, (u64, Duration, Duration)>,
    /// Bits on the wire (worst-case stuffing) since this telemetry was started.
    pub load_bits: u64,
}

impl Telemetry {
    /// Takes in one received frame at `now`.
    pub fn observe(&mut self, f: &Frame, now: Duration) {
        self.frames += 1;
        self.load_bits += u64::from(crate::can::load::frame_bits(f));
        if roborio::is_heartbeat_frame(f) {
            let first = self.roborio.map_or(now, |r| r.0);
            self.roborio = Some((first, now));
            return;
        }
        if rev::is_spark_id(f.id()) && f.is_extended() {
            let Ok(d) = rev::decode(f) else {
                self.note_other(f, now);
                return;
            };
            let s = self.sparks.entry(d.device).or_default();
            s.frames += 1;
            s.first.get_or_insert(now);
            s.last = Some(now);
            if d.message.firmware_hint() == Some(rev::FirmwareGeneration::Legacy) {
                s.legacy = true;
            }
            match d.message {
                SparkMessage::UniqueIdBroadcast { unique_id } => {
                    s.unique_ids.insert(unique_id);
                }
                SparkMessage::Status0(st) => s.status0 = Some((st, now)),
                SparkMessage::Status2(e) => s.status2 = Some((e, now)),
                SparkMessage::Status3(a) => s.analog_v = Some((a.analog_voltage, now)),
                SparkMessage::Status6(d6) => {
                    s.duty = Some((d6.unadjusted_duty_cycle, !d6.no_signal, now));
                }
                SparkMessage::FirmwareVersion(v) => s.firmware = Some(v),
                SparkMessage::ParameterWriteResponse(r) => s.param_responses.push(r),
                _ => {}
            }
            return;
        }
        // (A Canandgyro's frames are the heading source's: `heading::CanandgyroHeading`.)
        if let Ok(r) = redux::decode(f)
            && let (ReduxDevice::Canandmag, ReduxMessage::Position(p)) = (r.device, r.message)
        {
            self.canandmag.insert(
                r.number,
                (p.absolute_rotations(), p.magnet_status.in_range(), now),
            );
        }
        self.note_other(f, now);
    }

    fn note_other(&mut self, f: &Frame, now: Duration) {
        let d = dev::identify(f);
        if matches!(
            d.kind,
            dev::DeviceKind::FrcBroadcast
                | dev::DeviceKind::ReduxBroadcast
                | dev::DeviceKind::Ctre(dev::ctre::CtreKind::Broadcast)
        ) {
            return;
        }
        let e = self.others.entry(d).or_insert((0, now, now));
        e.0 += 1;
        e.2 = now;
    }
}

/// The robot, for procedures.
pub struct Rig<'a> {
    pub guard: ArmGuard<'a>,
    pub profile: &'a Profile,
    cancoders: Option<&'a mut dyn CancoderBackend>,
    heading: Option<Box<dyn HeadingSource + 'a>>,
    heading_serviced: Option<Duration>,
    watch: Option<Watch>,
    silent: Vec<SilentDevice>,
    pub telemetry: Telemetry,
    drive_motors: Box<dyn MotorFamily>,
    spin_motors: Box<dyn MotorFamily>,
    motors_serviced: Option<Duration>,
    /// Each absolute encoder's last good sample, bus clock, by corner (a failing read later
    /// does not make it "never heard": silence is judged from here, as for motors).
    abs_last_good: BTreeMap<String, Duration>,
}

impl std::fmt::Debug for Rig<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Rig")
            .field("guard", &self.guard)
            .field("profile", &self.profile.robot.name)
            .finish_non_exhaustive()
    }
}

impl<'a> Rig<'a> {
    #[must_use]
    pub fn new(
        guard: ArmGuard<'a>,
        profile: &'a Profile,
        cancoders: Option<&'a mut dyn CancoderBackend>,
    ) -> Self {
        // A gyro on CAN is read from the frames the rig hears; any other needs its source
        // given (`with_heading`: a serial port, CTRE's runtime).
        let heading: Option<Box<dyn HeadingSource + 'a>> = match profile.gyro.kind {
            crate::profile::GyroKind::Canandgyro { id } => {
                Some(Box::new(CanandgyroHeading::new(id)))
            }
            _ => None,
        };
        Self {
            guard,
            profile,
            cancoders,
            heading,
            heading_serviced: None,
            watch: None,
            silent: Vec::new(),
            telemetry: Telemetry::default(),
            drive_motors: family_for(profile, MotorRole::Drive),
            spin_motors: family_for(profile, MotorRole::Spin),
            motors_serviced: None,
            abs_last_good: BTreeMap::new(),
        }
    }

    fn family(&self, role: MotorRole) -> &dyn MotorFamily {
        match role {
            MotorRole::Drive => self.drive_motors.as_ref(),
            MotorRole::Spin => self.spin_motors.as_ref(),
        }
    }

    /// The family of `role` and the guard, borrowed together.
    fn family_mut(&mut self, role: MotorRole) -> (&mut dyn MotorFamily, &mut ArmGuard<'a>) {
        let f = match role {
            MotorRole::Drive => self.drive_motors.as_mut(),
            MotorRole::Spin => self.spin_motors.as_mut(),
        };
        (f, &mut self.guard)
    }

    /// What the motor controllers of `role` can do ([`super::motor::Capabilities`]).
    #[must_use]
    pub fn capabilities(&self, role: MotorRole) -> super::motor::Capabilities {
        self.family(role).capabilities()
    }

    /// `REV SPARK`, `CTRE Talon FX`: what the `role` motors' controllers are.
    #[must_use]
    pub fn motor_kind(&self, role: MotorRole) -> &'static str {
        self.family(role).kind()
    }

    /// `SPARK 7`, `Talon FX 7`: a motor controller as messages name it.
    #[must_use]
    pub fn motor_label(&self, m: MotorRef) -> String {
        format!("{} {}", self.family(m.role).vendor(), m.id)
    }

    /// Brings the readings of motors read through a vendor runtime up to date (every
    /// [`HEADING_SERVICE_EVERY`] of bus time while the rig pumps).
    fn service_motors(&mut self, now: Duration) {
        if self
            .motors_serviced
            .is_some_and(|t| now.saturating_sub(t) < HEADING_SERVICE_EVERY)
        {
            return;
        }
        self.motors_serviced = Some(now);
        if self.drive_motors.capabilities().status_on_wire
            && self.spin_motors.capabilities().status_on_wire
        {
            return;
        }
        let drive: Vec<u8> = self.profile.corners.iter().map(|c| c.drive_id).collect();
        let spin: Vec<u8> = self.profile.corners.iter().map(|c| c.spin_id).collect();
        self.drive_motors.refresh(&mut self.guard, &drive, now);
        self.spin_motors.refresh(&mut self.guard, &spin, now);
    }

    /// The heading source of the profile's gyro (replacing the rig's own, if any).
    #[must_use]
    pub fn with_heading(mut self, h: impl HeadingSource + 'a) -> Self {
        self.heading = Some(Box::new(h));
        self
    }

    /// Whether the rig has a heading source.
    #[must_use]
    pub fn has_heading(&self) -> bool {
        self.heading.is_some()
    }

    fn service_heading(&mut self, now: Duration) {
        if let Some(h) = self.heading.as_mut()
            && self
                .heading_serviced
                .is_none_or(|t| now.saturating_sub(t) >= HEADING_SERVICE_EVERY)
        {
            self.heading_serviced = Some(now);
            h.service(now);
        }
    }

    #[must_use]
    pub fn now(&self) -> Duration {
        self.guard.now()
    }

    /// Whether a CANcoder backend is available.
    #[must_use]
    pub fn has_cancoders(&self) -> bool {
        self.cancoders.is_some()
    }

    /// The CANcoder backend, if any.
    pub fn cancoders(&mut self) -> Option<&mut (dyn CancoderBackend + 'a)> {
        self.cancoders.as_deref_mut()
    }

    /// Reads and records every frame until `deadline` (bus clock). Checks the stop flag.
    pub fn pump_until(&mut self, deadline: Duration) -> Result<(), RigError> {
        loop {
            let now = self.guard.now();
            if now >= deadline {
                return Ok(());
            }
            if self.guard.stop_flag().is_set() {
                return Err(RigError::Stopped("Ctrl-C / SIGTERM".into()));
            }
            let got = self.guard.recv(deadline.saturating_sub(now))?;
            let t = self.guard.now();
            let Some(f) = got else {
                self.service_heading(t);
                self.service_motors(t);
                return Ok(());
            };
            self.telemetry.observe(&f, t);
            if let Some(h) = self.heading.as_mut() {
                h.on_frame(&f, t);
            }
            self.service_heading(t);
            self.service_motors(t);
        }
    }

    /// Waits until `deadline` (bus clock) for one frame, records it and returns it (`None` when
    /// the deadline passed first). Checks the stop flag. For request/response exchanges that
    /// must see the answer itself, not only the telemetry.
    pub fn recv_until(&mut self, deadline: Duration) -> Result<Option<Frame>, RigError> {
        if self.guard.stop_flag().is_set() {
            return Err(RigError::Stopped("Ctrl-C / SIGTERM".into()));
        }
        let now = self.guard.now();
        if now >= deadline {
            return Ok(None);
        }
        let f = self.guard.recv(deadline.saturating_sub(now))?;
        if let Some(f) = &f {
            let t = self.guard.now();
            self.telemetry.observe(f, t);
        }
        Ok(f)
    }

    /// Reads and records frames for `d`.
    pub fn pump(&mut self, d: Duration) -> Result<(), RigError> {
        let deadline = self.now() + d;
        self.pump_until(deadline)
    }

    /// Sends a frame (any frame but the roboRIO heartbeat), ignoring a full transmit queue.
    pub fn send(&mut self, f: &Frame) -> Result<(), RigError> {
        match self.guard.send(f) {
            Ok(()) | Err(BusError::QueueFull { .. }) => Ok(()),
            Err(e) => Err(e.into()),
        }
    }

    /// Sends a SPARK message to `id`.
    pub fn send_spark(&mut self, id: u8, m: SparkMessage) -> Result<(), RigError> {
        let f = m
            .encode(id)
            .map_err(|e| RigError::Config(format!("SPARK {id}: {e}")))?;
        self.send(&f)
    }

    /// Turns on the reports procedures read from every profile motor controller (a SPARK's
    /// `STATUS_2` motor encoder, and `STATUS_3`/`STATUS_6` where the absolute encoder is on its
    /// data port; a Talon FX's status signals). This changes only what the controllers report,
    /// never what they do.
    pub fn enable_telemetry(&mut self) -> Result<(), RigError> {
        let profile = self.profile;
        for c in &profile.corners {
            let (f, g) = self.family_mut(MotorRole::Drive);
            f.start_reports(g, c.drive_id, None)?;
            let (f, g) = self.family_mut(MotorRole::Spin);
            f.start_reports(g, c.spin_id, Some(c.encoder))?;
        }
        Ok(())
    }

    /// The corner called `name`.
    pub fn corner(&self, name: &str) -> Result<&'a Corner, RigError> {
        self.profile.corner(name).ok_or_else(|| {
            let names: Vec<&str> = self
                .profile
                .corners
                .iter()
                .map(|c| c.name.as_str())
                .collect();
            RigError::Config(format!(
                "no corner `{name}` in the profile (corners: {})",
                names.join(", ")
            ))
        })
    }

    /// One absolute-encoder sample of `corner`: CANcoders are read through the backend, wire
    /// and data-port encoders from the latest telemetry.
    pub fn read_abs(&mut self, corner: &Corner) -> Result<Option<AbsSample>, RigError> {
        let s = self.read_abs_now(corner)?;
        if let Some(s) = &s {
            // On the bus clock (a CANcoder's stamp is on its backend's clock).
            let age = self.abs_clock(corner).saturating_sub(s.at);
            let at = self.now().saturating_sub(age);
            let e = self.abs_last_good.entry(corner.name.clone()).or_insert(at);
            *e = (*e).max(at);
        }
        Ok(s)
    }

    fn read_abs_now(&mut self, corner: &Corner) -> Result<Option<AbsSample>, RigError> {
        let cal = corner.calibration;
        let device_offset = match cal.offset_convention {
            OffsetConvention::Device => cal.offset_rotations().unwrap_or(0.0),
            OffsetConvention::Profile => 0.0,
        };
        match corner.encoder {
            Encoder::Cancoder { id } => {
                let Some(b) = self.cancoders.as_deref_mut() else {
                    return Err(RigError::Encoder {
                        corner: corner.name.clone(),
                        message: format!(
                            "CANcoder {id} cannot be read: no CANcoder backend (CTRE's Phoenix 6 \
                             runtime) is available"
                        ),
                    });
                };
                let r = b.read(id).map_err(|source| RigError::Cancoder {
                    corner: corner.name.clone(),
                    source,
                })?;
                Ok(Some(AbsSample {
                    raw_rotations: wrap_unit(r.absolute_position_rotations + device_offset),
                    health: Some(r.magnet_health),
                    at: r.timestamp,
                }))
            }
            Encoder::Canandmag { id } => {
                Ok(self
                    .telemetry
                    .canandmag
                    .get(&id)
                    .map(|&(rot, ok, at)| AbsSample {
                        raw_rotations: wrap_unit(rot + device_offset),
                        health: Some(if ok {
                            MagnetHealth::Green
                        } else {
                            MagnetHealth::Red
                        }),
                        at,
                    }))
            }
            // STATUS_6 is the duty cycle before the SPARK's own inversion, offset and factors
            // (REV-Specs: "unadjusted"), so it is the raw reading under either convention.
            Encoder::SparkDutyCycle => Ok(self
                .telemetry
                .sparks
                .get(&corner.spin_id)
                .and_then(|s| s.duty)
                .map(|(duty, signal, at)| AbsSample {
                    raw_rotations: wrap_unit(duty),
                    // A SPARK reports no magnet health (REV STATUS_6 has only
                    // DUTY_CYCLE_NO_SIGNAL): none is shown unless the signal itself is gone.
                    health: (!signal).then_some(MagnetHealth::Invalid),
                    at,
                })),
            Encoder::SparkAnalog => Ok(self
                .telemetry
                .sparks
                .get(&corner.spin_id)
                .and_then(|s| s.analog_v)
                // Analog absolute encoders on a SPARK span 0–3.3 V over one turn (REV docs,
                // "Analog Sensor": the data port's analog input is 0–3.3 V).
                .map(|(v, at)| AbsSample {
                    raw_rotations: wrap_unit(v / 3.3),
                    health: None,
                    at,
                })),
        }
    }

    /// The clock absolute samples of `corner` are stamped with.
    fn abs_clock(&self, corner: &Corner) -> Duration {
        match (corner.encoder, self.cancoders.as_deref()) {
            (Encoder::Cancoder { .. }, Some(b)) => b.now(),
            _ => self.now(),
        }
    }

    /// Waits (pumping the bus) for an absolute sample of `corner` taken after this call began —
    /// never a stale one from before the device booted or before the procedure started (the
    /// boot race). Errors after `timeout`.
    pub fn fresh_abs(&mut self, corner: &Corner, timeout: Duration) -> Result<AbsSample, RigError> {
        let since = self.abs_clock(corner);
        let deadline = self.now() + timeout;
        let mut last_err = None;
        loop {
            match self.read_abs(corner) {
                Ok(Some(s)) if s.at > since || (s.at == since && self.now() > deadline) => {
                    return Ok(s);
                }
                Ok(_) => {}
                Err(e @ RigError::Cancoder { .. }) => last_err = Some(e),
                Err(e) => return Err(e),
            }
            if self.now() >= deadline {
                return Err(last_err.unwrap_or_else(|| RigError::Encoder {
                    corner: corner.name.clone(),
                    message: format!(
                        "no fresh absolute-encoder reading within {} ms ({}): is it powered and \
                         wired?",
                        timeout.as_millis(),
                        corner.encoder.name()
                    ),
                }));
            }
            self.pump(Duration::from_millis(2))?;
        }
    }

    /// Module angle (radians, (−π, π], CCW) from a raw absolute reading, per the profile.
    /// `None` when the module is uncalibrated.
    #[must_use]
    pub fn abs_angle(corner: &Corner, raw_rotations: f64) -> Option<f64> {
        let offset = corner.calibration.offset_rotations()?;
        let mut a = (raw_rotations - offset) * TAU;
        if corner.calibration.encoder_inverted {
            a = -a;
        }
        Some(wrap_pi(a))
    }

    /// The sign that turns motor `m`'s own sense into the software sense (`inverted`: the
    /// profile's spin/drive inversion), unless its controller inverts in the device.
    fn sign(&self, m: MotorRef, inverted: bool) -> f64 {
        if inverted && !self.family(m.role).inverts_in_device(m.id) {
            -1.0
        } else {
            1.0
        }
    }

    fn spin_sign(&self, corner: &Corner) -> f64 {
        self.sign(
            MotorRef::spin(corner.spin_id),
            corner.calibration.spin_inverted,
        )
    }

    fn drive_sign(&self, corner: &Corner) -> f64 {
        self.sign(
            MotorRef::drive(corner.drive_id),
            corner.calibration.drive_inverted,
        )
    }

    /// Worst-case bits one request to a `role` motor puts on the wire.
    #[must_use]
    pub fn request_bits(&self, role: MotorRole) -> u64 {
        self.family(role).request_bits()
    }

    /// Motor `m`'s latest encoder reading in its own sense.
    #[must_use]
    pub fn motor_sample(&self, m: MotorRef) -> Option<MotorSample> {
        self.family(m.role).sample(&self.telemetry, m.id)
    }

    /// Whether motor `m` was heard at all.
    #[must_use]
    pub fn motor_heard(&self, m: MotorRef) -> bool {
        self.family(m.role).heard(&self.telemetry, m.id)
    }

    /// The spin motor position (software sense, rotations) and its time, if heard.
    #[must_use]
    pub fn spin_position(&self, corner: &Corner) -> Option<(f64, Duration)> {
        let sign = self.spin_sign(corner);
        self.motor_sample(MotorRef::spin(corner.spin_id))
            .map(|s| (sign * s.position_rot, s.at))
    }

    /// The drive motor position (software sense: positive rolls the wheel forward), rotations.
    #[must_use]
    pub fn drive_position(&self, corner: &Corner) -> Option<(f64, Duration)> {
        let sign = self.drive_sign(corner);
        self.motor_sample(MotorRef::drive(corner.drive_id))
            .map(|s| (sign * s.position_rot, s.at))
    }

    /// The drive motor velocity (software sense), motor rpm, if heard.
    #[must_use]
    pub fn drive_velocity_rpm(&self, corner: &Corner) -> Option<f64> {
        let sign = self.drive_sign(corner);
        self.motor_sample(MotorRef::drive(corner.drive_id))
            .map(|s| sign * s.velocity_rpm)
    }

    /// Waits for an encoder reading of `corner`'s spin motor newer than now.
    pub fn fresh_spin(&mut self, corner: &Corner, timeout: Duration) -> Result<(), RigError> {
        let m = MotorRef::spin(corner.spin_id);
        let since = self.now();
        let deadline = since + timeout;
        loop {
            if self.motor_sample(m).is_some_and(|s| s.at > since) {
                return Ok(());
            }
            if self.now() >= deadline {
                let what = if self.capabilities(m.role).status_on_wire {
                    "no motor-encoder status (STATUS_2)"
                } else {
                    "no position status"
                };
                return Err(RigError::Config(format!(
                    "{}: {what} within {} ms: is it on the bus{}?",
                    self.motor_label(m),
                    timeout.as_millis(),
                    if self.capabilities(m.role).status_on_wire {
                        " with firmware 25 or newer"
                    } else {
                        ", and is CTRE's Phoenix 6 runtime available"
                    }
                )));
            }
            self.pump(Duration::from_millis(5))?;
        }
    }

    /// Sends `request` to motor `m` (its own sense). Armed only. A full transmit queue drops
    /// this one request: the loop sends it again next cycle.
    fn request(&mut self, m: MotorRef, request: MotorRequest) -> Result<(), RigError> {
        match self.request_strict(m, request) {
            Ok(()) | Err(RigError::Safety(SafetyError::Bus(BusError::QueueFull { .. }))) => Ok(()),
            Err(e) => Err(e),
        }
    }

    /// [`Self::request`], reporting a full transmit queue as an error (the drive loop counts
    /// undelivered periods).
    fn request_strict(&mut self, m: MotorRef, request: MotorRequest) -> Result<(), RigError> {
        let (f, g) = self.family_mut(m.role);
        f.command(g, m.id, request)
    }

    /// Commands a spin motor's position (software-sense rotations). Armed only.
    pub fn command_spin(&mut self, corner: &Corner, motor_rotations: f64) -> Result<(), RigError> {
        let sign = self.spin_sign(corner);
        self.request(
            MotorRef::spin(corner.spin_id),
            MotorRequest::Position(sign * motor_rotations),
        )
    }

    /// Commands a spin motor's voltage (software sense: positive turns the module
    /// counter-clockwise). Armed only. For characterization: open loop, no position control.
    pub fn command_spin_voltage(&mut self, corner: &Corner, volts: f64) -> Result<(), RigError> {
        let sign = self.spin_sign(corner);
        self.request(
            MotorRef::spin(corner.spin_id),
            MotorRequest::Voltage(sign * volts),
        )
    }

    /// Commands a drive motor's voltage (software sense: positive rolls forward). Armed only.
    pub fn command_drive_voltage(&mut self, corner: &Corner, volts: f64) -> Result<(), RigError> {
        let sign = self.drive_sign(corner);
        self.request(
            MotorRef::drive(corner.drive_id),
            MotorRequest::Voltage(sign * volts),
        )
    }

    /// Commands a drive motor's velocity (software sense, motor rpm) on its own loop. Armed
    /// only. A full transmit queue is an error here: the drive loop counts it.
    pub fn command_drive_velocity(&mut self, corner: &Corner, rpm: f64) -> Result<(), RigError> {
        let sign = self.drive_sign(corner);
        self.request_strict(
            MotorRef::drive(corner.drive_id),
            MotorRequest::Velocity(sign * rpm),
        )
    }

    /// What a motor controller applies, software sense (`inverted`: the profile's
    /// spin/drive inversion): voltage (applied output × bus voltage, what `SysId` logs),
    /// current (A) and when it was reported.
    #[must_use]
    pub fn motor_output(&self, m: MotorRef, inverted: bool) -> Option<(f64, f64, Duration)> {
        let sign = self.sign(m, inverted);
        self.family(m.role)
            .output(&self.telemetry, m.id)
            .map(|MotorOutput { volts, amps, at }| (sign * volts, amps, at))
    }

    /// Commands a drive motor's duty cycle (software sense: positive rolls forward). Armed only.
    pub fn command_drive_duty(&mut self, corner: &Corner, duty: f64) -> Result<(), RigError> {
        let sign = self.drive_sign(corner);
        self.request(
            MotorRef::drive(corner.drive_id),
            MotorRequest::Duty(sign * duty),
        )
    }

    /// The sign that turns motor `m`'s device sense into its own (physical) sense: -1 for a
    /// controller that applies the profile's inversion itself (a Talon FX whose spin loop closes
    /// on the CANcoder) and was configured inverted, else 1. So "own sense" means the same for
    /// every vendor: the motor as mounted, before any inversion.
    fn own_sign(&self, m: MotorRef) -> f64 {
        if !self.family(m.role).inverts_in_device(m.id) {
            return 1.0;
        }
        let inverted = self.profile.corners.iter().any(|c| match m.role {
            MotorRole::Spin => c.spin_id == m.id && c.calibration.spin_inverted,
            MotorRole::Drive => c.drive_id == m.id && c.calibration.drive_inverted,
        });
        if inverted { -1.0 } else { 1.0 }
    }

    /// Commands motor `m` directly, in its own sense (no corner, no inversion): the wiring map
    /// moves one motor at a time before it knows which module a motor really turns. Armed only.
    pub fn command_motor(&mut self, m: MotorRef, command: MotorCommand) -> Result<(), RigError> {
        let k = self.own_sign(m);
        let request = match command {
            MotorCommand::Duty(x) => MotorRequest::Duty(k * x),
            MotorCommand::Position(rot) => MotorRequest::Position(k * rot),
        };
        self.request(m, request)
    }

    /// Whether motor `m`'s position loop closes on its corner's absolute encoder
    /// ([`super::motor::MotorFamily::position_loop_on_absolute_encoder`]): inverted against
    /// that encoder, such a loop runs away instead of holding.
    #[must_use]
    pub fn position_loop_on_absolute_encoder(&self, m: MotorRef) -> bool {
        self.family(m.role).position_loop_on_absolute_encoder(m.id)
    }

    /// Motor `m`'s position in its own sense (rotations), if heard.
    #[must_use]
    pub fn motor_position(&self, m: MotorRef) -> Option<f64> {
        let k = self.own_sign(m);
        self.motor_sample(m).map(|s| k * s.position_rot)
    }

    /// Blinks motor `m`'s LED where its controller can; says what was done.
    pub fn identify_motor(&mut self, m: MotorRef) -> Result<String, RigError> {
        let (f, g) = self.family_mut(m.role);
        f.identify(g, m.id)
    }

    /// The profile's gyro now: heading (radians, CCW, continuous, `yaw_inverted` applied) and
    /// how far to trust it ([`GyroReading`]).
    pub fn gyro(&mut self) -> GyroReading {
        let now = self.now();
        let kind = self.profile.gyro.kind;
        let Some(h) = self.heading.as_mut() else {
            return if kind == crate::profile::GyroKind::None {
                GyroReading::empty(
                    "none",
                    GyroState::None,
                    Some("the profile has no gyro (`[gyro] kind = \"none\"`)".into()),
                )
            } else {
                GyroReading::empty(
                    kind.name(),
                    GyroState::Disconnected,
                    Some(format!("no way to read the profile's {} here", kind.name())),
                )
            };
        };
        self.heading_serviced = Some(now);
        let r = h.read(now);
        if self.profile.gyro.yaw_inverted {
            r.inverted()
        } else {
            r
        }
    }

    /// The heading to steer by (radians, CCW, continuous, `yaw_inverted` applied): `None` unless
    /// the gyro is fresh and calibrated.
    pub fn heading(&mut self) -> Option<f64> {
        self.gyro().usable()
    }

    /// What the gyro says about itself, and where it is read from (for `probe`).
    pub fn gyro_details(&mut self) -> Option<(String, GyroDetails)> {
        let now = self.now();
        self.heading
            .as_mut()
            .map(|h| (h.describe(), h.details(now)))
    }

    /// Starts watching, from now, every device `corners` depend on — each one's drive and spin
    /// motor controller (their motor-encoder status) and absolute encoder — and the heading
    /// source when `heading` is set (a procedure that measures by it). While watching,
    /// [`Self::heartbeat`] disarms when one of them is silent longer than its stale limit
    /// ([`stale_limit`] of its configured status period: the profile's `status_period_ms` for
    /// motor controllers and data-port encoders, the vendor's default sample rate for CAN
    /// encoders and gyros). Every procedure that moves calls this before arming (`step`,
    /// `align`, `check`, `drive`, and `characterize` next): the one place silence is tracked.
    ///
    /// Returns the devices that are silent already (never heard, or not within their stale
    /// limit before now): the caller refuses to arm.
    pub fn watch(&mut self, corners: &[&Corner], heading: bool) -> Vec<SilentDevice> {
        let p = self.profile;
        let ms = |m: u32| Duration::from_millis(u64::from(m));
        let mut devices = Vec::new();
        for c in corners {
            for (m, period) in [
                (MotorRef::drive(c.drive_id), ms(p.drive.status_period_ms)),
                (MotorRef::spin(c.spin_id), ms(p.spin.status_period_ms)),
            ] {
                devices.push(Watched {
                    corner: Some(c.name.clone()),
                    device: format!("{}.{} ({})", c.name, m.role.name(), self.motor_label(m)),
                    kind: WatchedKind::Motor(m),
                    limit: stale_limit(period),
                });
            }
            let (what, period) = match c.encoder {
                Encoder::Cancoder { id } => (format!("CANcoder {id}"), CANCODER_PERIOD),
                Encoder::Canandmag { id } => (format!("Canandmag {id}"), CANANDMAG_PERIOD),
                Encoder::SparkDutyCycle => (
                    format!("duty-cycle encoder on SPARK {}", c.spin_id),
                    ms(p.spin.status_period_ms),
                ),
                Encoder::SparkAnalog => (
                    format!("analog encoder on SPARK {}", c.spin_id),
                    ms(p.spin.status_period_ms),
                ),
            };
            devices.push(Watched {
                corner: Some(c.name.clone()),
                device: format!("{}.encoder ({what})", c.name),
                kind: WatchedKind::Absolute(Box::new((*c).clone())),
                limit: stale_limit(period),
            });
        }
        if heading && self.heading.is_some() {
            devices.push(Watched {
                corner: None,
                device: format!("gyro ({})", p.gyro.kind.name()),
                kind: WatchedKind::Gyro,
                limit: stale_limit(GYRO_PERIOD),
            });
        }
        self.silent.clear();
        self.watch = Some(Watch {
            since: self.now(),
            devices,
        });
        self.silent_since(None)
    }

    /// Stops watching (the procedure disarmed).
    pub fn unwatch(&mut self) {
        self.watch = None;
    }

    /// The stale limit of the watched device whose name starts with `device` (tests, views).
    #[must_use]
    pub fn stale_limit_of(&self, device: &str) -> Option<Duration> {
        self.watch
            .as_ref()?
            .devices
            .iter()
            .find(|w| w.device.starts_with(device))
            .map(|w| w.limit)
    }

    /// When `w` was last heard, on the bus clock (`None`: never).
    fn last_heard(&mut self, w: &Watched) -> Option<Duration> {
        match &w.kind {
            WatchedKind::Motor(m) => self.motor_sample(*m).map(|s| s.at),
            WatchedKind::Absolute(c) => {
                // A read that fails now is not "never heard": the last good sample's time is
                // kept ([`Self::read_abs`]) and judged at the stale limit like every device's.
                let _ = self.read_abs(c);
                self.abs_last_good.get(&c.name).copied()
            }
            WatchedKind::Gyro => {
                let g = self.gyro();
                let age = Duration::try_from_secs_f64(g.age_s?).ok()?;
                Some(self.now().saturating_sub(age))
            }
        }
    }

    /// The watched devices silent longer than their stale limit now (empty when not watching).
    pub fn silent_devices(&mut self) -> Vec<SilentDevice> {
        let since = self.watch.as_ref().map(|w| w.since);
        since.map_or_else(Vec::new, |t| self.silent_since(Some(t)))
    }

    /// Watched devices not heard within their limit before now, counting from `since` (the
    /// watch's start; `None`: ever, and a device never heard is silent).
    fn silent_since(&mut self, since: Option<Duration>) -> Vec<SilentDevice> {
        let Some(watch) = self.watch.clone() else {
            return Vec::new();
        };
        let now = self.now();
        let mut out = Vec::new();
        for w in &watch.devices {
            let last = self.last_heard(w);
            let from = match (last, since) {
                (Some(l), Some(s)) => l.max(s),
                (Some(l), None) => l,
                (None, Some(s)) => s,
                (None, None) => Duration::ZERO,
            };
            let age = now.saturating_sub(from);
            if age > w.limit || (last.is_none() && since.is_none()) {
                out.push(SilentDevice {
                    corner: w.corner.clone(),
                    device: w.device.clone(),
                    silent_ms: u64::try_from(age.as_millis()).unwrap_or(u64::MAX),
                    limit_ms: u64::try_from(w.limit.as_millis()).unwrap_or(u64::MAX),
                    heard: last.is_some(),
                });
            }
        }
        out
    }

    /// The devices that made the rig disarm (empty unless it did).
    #[must_use]
    pub fn silenced(&self) -> &[SilentDevice] {
        &self.silent
    }

    /// Armed and watching: disarms (neutral, heartbeat off) if a watched device is silent, and
    /// says which. A stalled loop is left to the guard (it is the loop that was silent).
    pub fn check_alive(&mut self) -> Result<(), RigError> {
        if !self.guard.is_armed() || self.guard.stalled() {
            return Ok(());
        }
        let silent = self.silent_devices();
        if silent.is_empty() {
            return Ok(());
        }
        self.guard.disarm(DisarmReason::DeviceSilent);
        self.silent.clone_from(&silent);
        Err(RigError::Silent(silent))
    }

    /// One control-loop heartbeat through the guard, after [`Self::check_alive`]: every motion
    /// loop calls this instead of the guard's own, so silence is checked once per period.
    pub fn heartbeat(&mut self) -> Result<(), RigError> {
        self.check_alive()?;
        self.guard.heartbeat()?;
        Ok(())
    }

    /// Every SPARK ID the profile names, drive and spin (a Talon FX is not one: its ID is in
    /// another ID space, and it is enabled through Phoenix 6, not the SPARK heartbeat).
    #[must_use]
    pub fn profile_sparks(profile: &Profile) -> Vec<u8> {
        Self::profile_motors(profile)
            .into_iter()
            .filter(|m| Self::controller_of(profile, m.role).is_spark())
            .map(|m| m.id)
            .collect()
    }

    /// Every Talon FX ID the profile names, drive and spin.
    #[must_use]
    pub fn profile_talons(profile: &Profile) -> Vec<u8> {
        Self::profile_motors(profile)
            .into_iter()
            .filter(|m| Self::controller_of(profile, m.role) == MotorController::TalonFx)
            .map(|m| m.id)
            .collect()
    }

    /// Every motor controller of the profile, each corner's drive then spin.
    #[must_use]
    pub fn profile_motors(profile: &Profile) -> Vec<MotorRef> {
        profile
            .corners
            .iter()
            .flat_map(|c| [MotorRef::drive(c.drive_id), MotorRef::spin(c.spin_id)])
            .collect()
    }

    fn controller_of(profile: &Profile, role: MotorRole) -> MotorController {
        match role {
            MotorRole::Drive => profile.drivetrain.drive_controller,
            MotorRole::Spin => profile.drivetrain.spin_controller,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wraps() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert!((wrap_unit(-0.25) - 0.75).abs() < 1e-12);
        assert!(wrap_unit(1.0).abs() < 1e-12);
    }
}
