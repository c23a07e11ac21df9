//! The heading source: the one seam every procedure reads the robot's heading through, whichever
//! gyro the profile names — a Redux Canandgyro on CAN ([`CanandgyroHeading`]), a Kauai Labs navX
//! on USB serial ([`NavxHeading`]; the simulator's navX on a pseudo-terminal is the same code
//! over another link), a CTRE Pigeon 2 through CTRE's Phoenix 6 runtime ([`Pigeon2Heading`]).
//! Procedures never know which.
//!
//! A [`GyroReading`] is the heading (radians, counter-clockwise positive, continuous, as the
//! device reports it: the profile's `gyro.yaw_inverted` is applied by [`super::rig::Rig::gyro`])
//! *and* how much to trust it: a [`GyroState`] (ok, calibrating, stale, no data, disconnected)
//! with the sample count, update rate, age, bad packets and what the device says about itself.
//! Only an [`GyroState::Ok`] reading gives a heading to steer by ([`GyroReading::usable`]):
//! `drive` falls back to robot-relative with a notice otherwise, and `check` refuses its gyro
//! checks with the reason.

use std::collections::VecDeque;
use std::time::Duration;

use serde::Serialize;

use crate::can::Frame;
use crate::devices::ctre_phoenix::pigeon2::Pigeon2Backend;
use crate::devices::navx::ImuStatus;
use crate::devices::navx::driver::{Navx, NavxConfig, Opener};
use crate::devices::redux::{self, GYRO_FAULT_NAMES, ReduxDevice, ReduxMessage};

/// A sample older than this is stale: the gyro stopped answering (every supported gyro sends
/// at 100 Hz or more: navX as asked, Pigeon 2 yaw 100 Hz by default, Canandgyro yaw every 10 ms).
pub const STALE_AFTER: Duration = Duration::from_millis(200);

/// How far to trust a reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GyroState {
    /// Fresh samples from a calibrated gyro: steer by it.
    Ok,
    /// The gyro says it is calibrating (keep the robot still).
    Calibrating,
    /// It answered, but not for [`STALE_AFTER`].
    Stale,
    /// Connected, but nothing heard from it yet.
    NoData,
    /// Not connected (no port, the port went away, the runtime is missing).
    Disconnected,
    /// The profile has no gyro.
    None,
}

impl GyroState {
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Calibrating => "calibrating",
            Self::Stale => "stale",
            Self::NoData => "no data",
            Self::Disconnected => "disconnected",
            Self::None => "none",
        }
    }
}

/// One reading of the heading source (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GyroReading {
    /// `navx`, `pigeon2`, `canandgyro`, or `none`.
    pub kind: &'static str,
    pub state: GyroState,
    /// Heading, radians, counter-clockwise positive, continuous (the latest sample, whatever
    /// the state: use [`Self::usable`] to steer).
    pub heading_rad: Option<f64>,
    /// Turn rate, radians per second, counter-clockwise positive.
    pub rate_radps: Option<f64>,
    /// Samples received so far.
    pub samples: u64,
    /// Packets thrown away (serial gyros: bad checksum, torn frame).
    pub bad_packets: u64,
    /// Samples per second, measured.
    pub update_hz: Option<f64>,
    /// How old the latest sample is.
    pub age_s: Option<f64>,
    /// The gyro reports a magnetic disturbance (where it reports it).
    pub magnetic_disturbance: Option<bool>,
    /// The gyro reports its yaw stable (not drifting; where it reports it).
    pub yaw_stable: Option<bool>,
    /// What is wrong, in a sentence, when the state is not `ok`.
    pub detail: Option<String>,
}

impl GyroReading {
    /// A reading with nothing in it.
    #[must_use]
    pub fn empty(kind: &'static str, state: GyroState, detail: Option<String>) -> Self {
        Self {
            kind,
            state,
            heading_rad: None,
            rate_radps: None,
            samples: 0,
            bad_packets: 0,
            update_hz: None,
            age_s: None,
            magnetic_disturbance: None,
            yaw_stable: None,
            detail,
        }
    }

    /// What a person can do about a gyro that cannot be steered by (empty when it can). The
    /// advice that differs by device lives here, beside the sources, never in a procedure.
    #[must_use]
    pub fn hint(&self) -> &'static str {
        match self.state {
            GyroState::Calibrating => {
                "it did not finish calibrating: power it with the robot still and run again"
            }
            GyroState::Disconnected => match self.kind {
                "navx" => {
                    "plug the navX's USB cable into this laptop, or set `gyro.port`; see the \
                     README's gyro section for permissions"
                }
                "pigeon2" => "CTRE's Phoenix 6 runtime and the Pigeon 2's CAN ID (Tuner X)",
                _ => "check its wiring and the profile's gyro",
            },
            GyroState::Stale | GyroState::NoData => {
                "it stopped sending: check its cable and power (`swerve gyro` watches it live)"
            }
            GyroState::Ok | GyroState::None => "",
        }
    }

    /// The heading, only when it can be steered by.
    #[must_use]
    pub fn usable(&self) -> Option<f64> {
        match self.state {
            GyroState::Ok => self.heading_rad,
            _ => None,
        }
    }

    /// One line for people: `navX ok, 100 Hz` / `navX stale: …`.
    #[must_use]
    pub fn summary(&self) -> String {
        use std::fmt::Write as _;
        if self.state == GyroState::None {
            return self.detail.clone().unwrap_or_else(|| "no gyro".into());
        }
        let who = match self.kind {
            "navx" => "navX",
            "pigeon2" => "Pigeon 2",
            "canandgyro" => "Canandgyro",
            other => other,
        };
        let mut s = format!("{who} {}", self.state.name());
        if let Some(hz) = self.update_hz {
            let _ = write!(s, ", {hz:.0} Hz");
        }
        if self.bad_packets > 0 {
            let _ = write!(s, ", {} bad packets", self.bad_packets);
        }
        if let Some(d) = &self.detail {
            s += ": ";
            s += d;
        }
        s
    }

    /// The same reading with the heading and rate negated (the profile's `yaw_inverted`).
    #[must_use]
    pub fn inverted(mut self) -> Self {
        self.heading_rad = self.heading_rad.map(|h| -h);
        self.rate_radps = self.rate_radps.map(|r| -r);
        self
    }
}

/// What a gyro says about itself, for `probe`.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct GyroDetails {
    /// Where it is: a serial port, `CAN ID 1`.
    pub location: Option<String>,
    pub firmware: Option<String>,
    /// The mount pose configured in the device (Pigeon 2).
    pub mount_pose: Option<String>,
    /// Active faults.
    pub faults: Vec<String>,
    /// Sticky faults.
    pub sticky_faults: Vec<String>,
    /// Anything else worth a line (the navX's update rate, its calibration state).
    pub notes: Vec<String>,
}

/// The seam (see the [module docs](self)).
pub trait HeadingSource: Send {
    /// `navx`, `pigeon2`, `canandgyro`.
    fn kind(&self) -> &'static str;

    /// Where it is read from, for messages (`navX on /dev/ttyACM0`).
    fn describe(&self) -> String;

    /// A CAN frame heard at `now` (CAN gyros decode theirs; others ignore it).
    fn on_frame(&mut self, _frame: &Frame, _now: Duration) {}

    /// Takes in whatever arrived by `now` without returning a reading (serial gyros drain their
    /// port, so nothing piles up while a procedure is busy). Cheap; called often.
    fn service(&mut self, _now: Duration) {}

    /// The reading at `now` (after catching up with the device).
    fn read(&mut self, now: Duration) -> GyroReading;

    /// What the device says about itself (firmware, faults, mount pose), for `probe`.
    fn details(&mut self, _now: Duration) -> GyroDetails {
        GyroDetails::default()
    }
}

impl<H: HeadingSource + ?Sized> HeadingSource for &mut H {
    fn kind(&self) -> &'static str {
        (**self).kind()
    }
    fn describe(&self) -> String {
        (**self).describe()
    }
    fn on_frame(&mut self, frame: &Frame, now: Duration) {
        (**self).on_frame(frame, now);
    }
    fn service(&mut self, now: Duration) {
        (**self).service(now);
    }
    fn read(&mut self, now: Duration) -> GyroReading {
        (**self).read(now)
    }
    fn details(&mut self, now: Duration) -> GyroDetails {
        (**self).details(now)
    }
}

/// A gyro that is always fresh and calibrated, reading what `f` says (tests that are not about
/// the gyro; `None` from `f` reads as no data).
pub struct Ideal<F>(pub F);

/// An [`Ideal`] heading source.
pub fn ideal<F: FnMut() -> Option<f64> + Send>(f: F) -> Ideal<F> {
    Ideal(f)
}

impl<F: FnMut() -> Option<f64> + Send> HeadingSource for Ideal<F> {
    fn kind(&self) -> &'static str {
        "ideal"
    }
    fn describe(&self) -> String {
        "an ideal gyro (test)".into()
    }
    fn read(&mut self, _now: Duration) -> GyroReading {
        match (self.0)() {
            Some(h) => GyroReading {
                heading_rad: Some(h),
                samples: 1,
                age_s: Some(0.0),
                ..GyroReading::empty("ideal", GyroState::Ok, None)
            },
            None => GyroReading::empty("ideal", GyroState::NoData, None),
        }
    }
}

/// A gyro that cannot be read in this session (no runtime, not simulated): every reading says
/// why.
#[derive(Debug, Clone)]
pub struct Unavailable {
    pub kind: &'static str,
    pub why: String,
}

impl HeadingSource for Unavailable {
    fn kind(&self) -> &'static str {
        self.kind
    }
    fn describe(&self) -> String {
        format!("{} (unavailable)", self.kind)
    }
    fn read(&mut self, _now: Duration) -> GyroReading {
        GyroReading::empty(self.kind, GyroState::Disconnected, Some(self.why.clone()))
    }
}

/// Samples-per-second and age bookkeeping shared by the sources.
#[derive(Debug, Clone, Default)]
struct Rate {
    samples: u64,
    last: Option<Duration>,
    window: VecDeque<(Duration, u64)>,
}

impl Rate {
    fn sample(&mut self, at: Duration) {
        self.samples += 1;
        self.last = Some(at);
        self.window.push_back((at, self.samples));
        while self.window.len() > 2
            && self
                .window
                .get(1)
                .is_some_and(|&(t, _)| at.saturating_sub(t) >= Duration::from_secs(1))
        {
            self.window.pop_front();
        }
    }

    fn hz(&self) -> Option<f64> {
        let (&(t0, n0), &(t1, n1)) = (self.window.front()?, self.window.back()?);
        let dt = t1.saturating_sub(t0).as_secs_f64();
        (dt >= 0.2).then(|| (n1 - n0) as f64 / dt)
    }

    fn age(&self, now: Duration) -> Option<Duration> {
        self.last.map(|t| now.saturating_sub(t))
    }
}

/// The state a fresh-or-not sample is in.
fn freshness(age: Option<Duration>, calibrating: bool) -> (GyroState, Option<String>) {
    match age {
        None => (GyroState::NoData, Some("nothing heard from it yet".into())),
        Some(a) if a > STALE_AFTER => (
            GyroState::Stale,
            Some(format!("no sample for {} ms", a.as_millis())),
        ),
        Some(_) if calibrating => (
            GyroState::Calibrating,
            Some("calibrating: keep the robot still".into()),
        ),
        Some(_) => (GyroState::Ok, None),
    }
}

/// A Redux Canandgyro on CAN: decodes its `YAW_OUTPUT`, `ANGULAR_VELOCITY_OUTPUT` and status
/// frames (Redux's `canandgyro.dbc`; the status frame's fault bit 5 is "calibrating").
#[derive(Debug, Clone)]
pub struct CanandgyroHeading {
    id: u8,
    heading: Option<f64>,
    rate: Option<f64>,
    calibrating: bool,
    faults: u8,
    sticky: u8,
    samples: Rate,
}

impl CanandgyroHeading {
    #[must_use]
    pub fn new(id: u8) -> Self {
        Self {
            id,
            heading: None,
            rate: None,
            calibrating: false,
            faults: 0,
            sticky: 0,
            samples: Rate::default(),
        }
    }
}

fn fault_names(bits: u8) -> Vec<String> {
    (0..8)
        .filter(|i| bits & (1 << i) != 0)
        .map(|i| GYRO_FAULT_NAMES[i].to_string())
        .collect()
}

impl HeadingSource for CanandgyroHeading {
    fn kind(&self) -> &'static str {
        "canandgyro"
    }

    fn describe(&self) -> String {
        format!("Canandgyro {} on CAN", self.id)
    }

    fn on_frame(&mut self, frame: &Frame, now: Duration) {
        let Ok(r) = redux::decode(frame) else {
            return;
        };
        if r.device != ReduxDevice::Canandgyro || r.number != self.id {
            return;
        }
        match r.message {
            m @ ReduxMessage::Yaw { .. } => {
                self.heading = m.continuous_yaw();
                self.samples.sample(now);
            }
            // 2000/32767 °/s per count (canandgyro.dbc).
            ReduxMessage::AngularVelocity { yaw, .. } => {
                self.rate = Some((f64::from(yaw) * 2000.0 / 32767.0).to_radians());
            }
            ReduxMessage::Status(s) => {
                self.calibrating = s.faults & (1 << 5) != 0;
                self.faults = s.faults;
                self.sticky = s.sticky_faults;
            }
            _ => {}
        }
    }

    fn read(&mut self, now: Duration) -> GyroReading {
        let age = self.samples.age(now);
        let (state, detail) = freshness(age, self.calibrating);
        GyroReading {
            kind: "canandgyro",
            state,
            heading_rad: self.heading,
            rate_radps: self.rate,
            samples: self.samples.samples,
            bad_packets: 0,
            update_hz: self.samples.hz(),
            age_s: age.map(|a| a.as_secs_f64()),
            magnetic_disturbance: None,
            yaw_stable: None,
            detail,
        }
    }

    fn details(&mut self, _now: Duration) -> GyroDetails {
        GyroDetails {
            location: Some(format!("CAN ID {}", self.id)),
            faults: fault_names(self.faults),
            sticky_faults: fault_names(self.sticky),
            ..GyroDetails::default()
        }
    }
}

/// A Kauai Labs navX on a serial link ([`crate::devices::navx::driver`]): a real one on
/// `/dev/ttyACM*`, or the simulator's on a pseudo-terminal — the same code either way.
pub struct NavxHeading {
    cfg: NavxConfig,
    /// Makes the link's opener: for every try until the driver has one (it reopens the link
    /// itself after that).
    make_opener: Box<dyn FnMut() -> Opener + Send>,
    navx: Option<Navx>,
    port: String,
    error: Option<String>,
    next_try: Duration,
}

impl std::fmt::Debug for NavxHeading {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NavxHeading")
            .field("port", &self.port)
            .field("navx", &self.navx)
            .finish_non_exhaustive()
    }
}

impl NavxHeading {
    /// A navX whose link `make_opener` knows how to open, named `port` in messages, opened now
    /// (a failure is the reading's state, retried every second).
    #[must_use]
    pub fn new(
        cfg: NavxConfig,
        make_opener: Box<dyn FnMut() -> Opener + Send>,
        port: &str,
        now: Duration,
    ) -> Self {
        let mut h = Self {
            cfg,
            make_opener,
            navx: None,
            port: port.to_string(),
            error: None,
            next_try: now,
        };
        h.try_open(now);
        h
    }

    fn try_open(&mut self, now: Duration) {
        if self.navx.is_some() || now < self.next_try {
            return;
        }
        match Navx::open(self.cfg, (self.make_opener)(), &self.port, now) {
            Ok(n) => {
                self.navx = Some(n);
                self.error = None;
            }
            Err(e) => {
                self.error = Some(e.to_string());
                self.next_try = now + crate::devices::navx::driver::REOPEN_EVERY;
            }
        }
    }

    /// The driver, once open.
    #[must_use]
    pub const fn navx(&self) -> Option<&Navx> {
        self.navx.as_ref()
    }

    /// Why it is not open, if it is not.
    #[must_use]
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
}

impl HeadingSource for NavxHeading {
    fn kind(&self) -> &'static str {
        "navx"
    }

    fn describe(&self) -> String {
        format!("navX on {}", self.port)
    }

    fn service(&mut self, now: Duration) {
        self.try_open(now);
        if let Some(n) = self.navx.as_mut() {
            n.service(now);
        }
    }

    fn read(&mut self, now: Duration) -> GyroReading {
        self.service(now);
        let Some(n) = self.navx.as_ref() else {
            return GyroReading::empty("navx", GyroState::Disconnected, self.error.clone());
        };
        let s = n.state();
        let age = s.last_update.map(|t| now.saturating_sub(t));
        let (mut state, mut detail) = freshness(age, s.calibrating());
        if state == GyroState::Calibrating
            && let Some(st) = s.status
        {
            detail = Some(format!(
                "calibrating (op status {}, {}): keep the robot still",
                st.op_status,
                st.op_name()
            ));
        }
        if state == GyroState::NoData {
            detail = Some(format!(
                "no update from {} yet (asked {} times for the {} Hz stream)",
                s.port,
                s.stream_commands,
                n.expected_hz()
            ));
        }
        if !s.connected {
            state = GyroState::Disconnected;
            detail.clone_from(&s.error);
        }
        GyroReading {
            kind: "navx",
            state,
            heading_rad: s.heading_ccw_deg.map(f64::to_radians),
            rate_radps: s.rate_ccw_dps.map(f64::to_radians),
            samples: s.updates,
            bad_packets: s.bad_packets,
            update_hz: s.update_hz,
            age_s: age.map(|a| a.as_secs_f64()),
            magnetic_disturbance: s.status.map(ImuStatus::magnetic_disturbance),
            yaw_stable: s.status.map(ImuStatus::yaw_stable),
            detail,
        }
    }

    fn details(&mut self, now: Duration) -> GyroDetails {
        self.service(now);
        let mut d = GyroDetails {
            location: Some(self.port.clone()),
            ..GyroDetails::default()
        };
        if let Some(n) = &self.navx {
            let s = n.state();
            d.firmware = s.board.map(|b| b.to_string());
            d.notes.push(format!("updates {}", n.describe_rate()));
            if let Some(st) = s.status {
                d.notes.push(format!(
                    "op status {} ({}), sensor status {:#04x}, cal status {:#04x}",
                    st.op_status,
                    st.op_name(),
                    st.sensor_status,
                    st.cal_status
                ));
                if st.magnetic_disturbance() {
                    d.notes.push("magnetic disturbance".into());
                }
            }
        }
        d
    }
}

/// A CTRE Pigeon 2 through a [`Pigeon2Backend`] (CTRE's Phoenix 6 runtime).
pub struct Pigeon2Heading {
    id: u8,
    backend: Box<dyn Pigeon2Backend>,
    last_stamp: Option<Duration>,
    rate: Rate,
    error: Option<String>,
}

impl std::fmt::Debug for Pigeon2Heading {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pigeon2Heading")
            .field("id", &self.id)
            .field("backend", &self.backend.name())
            .finish_non_exhaustive()
    }
}

impl Pigeon2Heading {
    #[must_use]
    pub fn new(id: u8, backend: Box<dyn Pigeon2Backend>) -> Self {
        Self {
            id,
            backend,
            last_stamp: None,
            rate: Rate::default(),
            error: None,
        }
    }
}

impl HeadingSource for Pigeon2Heading {
    fn kind(&self) -> &'static str {
        "pigeon2"
    }

    fn describe(&self) -> String {
        format!("Pigeon 2 {} through {}", self.id, self.backend.name())
    }

    fn read(&mut self, now: Duration) -> GyroReading {
        match self.backend.read(self.id) {
            Ok(r) => {
                self.error = None;
                // Age on the backend's clock, where the sample was stamped; counted as a new
                // sample when its stamp moved.
                let age = self.backend.now().saturating_sub(r.timestamp);
                if self.last_stamp != Some(r.timestamp) {
                    self.last_stamp = Some(r.timestamp);
                    self.rate.sample(now.saturating_sub(age));
                }
                let (state, detail) = freshness(Some(age), false);
                GyroReading {
                    kind: "pigeon2",
                    state,
                    // CCW positive and continuous already (CTRE `hardware/pigeon2.py`).
                    heading_rad: Some(r.yaw_deg.to_radians()),
                    rate_radps: Some(r.yaw_rate_dps.to_radians()),
                    samples: self.rate.samples,
                    bad_packets: 0,
                    update_hz: self.rate.hz(),
                    age_s: Some(age.as_secs_f64()),
                    magnetic_disturbance: None,
                    yaw_stable: None,
                    detail,
                }
            }
            Err(e) => {
                let state = if self.rate.samples == 0 {
                    GyroState::Disconnected
                } else {
                    GyroState::Stale
                };
                self.error = Some(e.to_string());
                GyroReading {
                    samples: self.rate.samples,
                    ..GyroReading::empty("pigeon2", state, Some(e.to_string()))
                }
            }
        }
    }

    fn details(&mut self, _now: Duration) -> GyroDetails {
        let mut d = GyroDetails {
            location: Some(format!("CAN ID {} ({})", self.id, self.backend.name())),
            ..GyroDetails::default()
        };
        match self.backend.firmware(self.id) {
            Ok(v) => d.firmware = Some(v.to_string()),
            Err(e) => d.notes.push(e.to_string()),
        }
        match self.backend.mount_pose(self.id) {
            Ok(p) => d.mount_pose = Some(p.to_string()),
            Err(e) => d.notes.push(e.to_string()),
        }
        match self.backend.faults(self.id) {
            Ok(f) => {
                d.faults = f.active.iter().map(ToString::to_string).collect();
                d.sticky_faults = f.sticky.iter().map(ToString::to_string).collect();
            }
            Err(e) => d.notes.push(e.to_string()),
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::redux::ReduxStatus;

    #[test]
    fn a_canandgyro_is_fresh_then_stale_and_says_when_calibrating() {
        let mut g = CanandgyroHeading::new(1);
        let ms = Duration::from_millis;
        assert_eq!(g.read(ms(0)).state, GyroState::NoData);
        for k in 0..50u64 {
            let yaw = ReduxMessage::Yaw {
                yaw_rad: 0.5,
                wraparound: 1,
            }
            .encode(ReduxDevice::Canandgyro, 1)
            .unwrap();
            g.on_frame(&yaw, ms(10 * k));
        }
        // Another Canandgyro's frames are not ours.
        let other = ReduxMessage::Yaw {
            yaw_rad: -1.0,
            wraparound: 0,
        }
        .encode(ReduxDevice::Canandgyro, 2)
        .unwrap();
        g.on_frame(&other, ms(495));
        let r = g.read(ms(500));
        assert_eq!(r.state, GyroState::Ok);
        assert!((r.usable().unwrap() - (std::f64::consts::TAU + 0.5)).abs() < 1e-6);
        assert!((r.update_hz.unwrap() - 100.0).abs() < 1.0, "{r:?}");
        let status = ReduxMessage::Status(ReduxStatus {
            faults: 1 << 5,
            sticky_faults: 1 << 5,
            temperature_raw: 0,
        })
        .encode(ReduxDevice::Canandgyro, 1)
        .unwrap();
        g.on_frame(&status, ms(500));
        let r = g.read(ms(500));
        assert_eq!(r.state, GyroState::Calibrating);
        assert_eq!(r.usable(), None);
        assert_eq!(g.details(ms(500)).faults, ["calibrating"]);
        let r = g.read(ms(1000));
        assert_eq!(r.state, GyroState::Stale);
        assert!(
            r.summary().contains("no sample for 510 ms"),
            "{}",
            r.summary()
        );
    }
}
