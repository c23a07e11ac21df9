//! A navX on a serial link: asks for the stream, decodes it, and keeps the latest state — the
//! continuous heading (unwrapped from the ±180° yaw and turned counter-clockwise positive), the
//! update rate and age, the status bytes and the bad-packet count. No printing, no clock of its
//! own: the caller says what time it is ([`Navx::service`]).
//!
//! What it sends, as Kauai Labs' own host library does (navxmxp `SerialIO.cpp`):
//! * on open, the stream command for the configured type and rate (`'S'`), then a data-get for
//!   the board identity (`'D'`, datatype 2) once the navX answered the stream command;
//! * the stream command again if no stream response came within 3 s, or no valid packet for 1 s.
//!
//! A port that goes away (USB unplugged) leaves the state disconnected with the reason; the
//! driver tries to open it again once a second and, once back, asks for the stream again.

use std::collections::VecDeque;
use std::time::Duration;

use super::{
    AhrsPos, BoardIdentity, DATA_BOARD_IDENTITY, Decoder, ImuStatus, Message, StreamResponse, id,
    realised_rate_hz,
};
use crate::serial::{Link, SerialError};

/// Re-send the stream command when no stream response came for this long (`SerialIO.cpp`).
pub const STREAM_RESPONSE_TIMEOUT: Duration = Duration::from_secs(3);
/// Re-send the stream command when no valid packet came for this long (`SerialIO.cpp`).
pub const NO_DATA_RESEND: Duration = Duration::from_secs(1);
/// How often a port that went away is tried again.
pub const REOPEN_EVERY: Duration = Duration::from_secs(1);
/// The window the update rate is measured over.
pub const RATE_WINDOW: Duration = Duration::from_secs(1);
/// The shortest span the yaw rate is measured over.
pub const YAW_RATE_SPAN: Duration = Duration::from_millis(50);

/// What to ask the navX for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NavxConfig {
    /// The update message type (`'p'`, `AHRSPos`, the USB default, carries yaw and status).
    pub stream_type: u8,
    /// Updates per second, 4–200 (realised as `200 / (200 / r)`: 100 and 200 are exact).
    pub update_hz: u8,
}

impl Default for NavxConfig {
    fn default() -> Self {
        Self {
            stream_type: id::AHRS_POS,
            update_hz: 100,
        }
    }
}

/// Opens (or re-opens) the navX's link.
pub type Opener = Box<dyn FnMut() -> Result<Box<dyn Link>, SerialError> + Send>;

/// The navX as last heard.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NavxState {
    /// The port's name.
    pub port: String,
    /// The port is open.
    pub connected: bool,
    /// Why the port is not open (or the last error on it).
    pub error: Option<String>,
    /// The latest yaw as the navX sends it: degrees, clockwise positive, ±180.
    pub yaw_cw_deg: Option<f64>,
    /// The heading: degrees, counter-clockwise positive, continuous from the navX's own zero
    /// (set by its startup calibration), or from where [`Navx::zero`] put it.
    pub heading_ccw_deg: Option<f64>,
    /// Turn rate, degrees per second, counter-clockwise positive.
    pub rate_ccw_dps: Option<f64>,
    /// Updates (messages carrying a yaw) decoded since the port was first opened.
    pub updates: u64,
    /// When the latest update was read.
    pub last_update: Option<Duration>,
    /// Updates per second over the last [`RATE_WINDOW`].
    pub update_hz: Option<f64>,
    /// The status bytes of the latest update that has them.
    pub status: Option<ImuStatus>,
    /// The latest stream response (sent at start, on rate changes, and when startup
    /// calibration completes).
    pub stream: Option<StreamResponse>,
    /// The board identity, once asked and answered.
    pub board: Option<BoardIdentity>,
    /// Packets thrown away (bad checksum, terminator, length or field).
    pub bad_packets: u64,
    /// Stream commands sent.
    pub stream_commands: u64,
}

impl NavxState {
    /// Startup calibration still running: the latest status is not NORMAL with the IMU
    /// calibration complete, or the latest stream response says calibration is not complete.
    #[must_use]
    pub fn calibrating(&self) -> bool {
        self.status.is_some_and(|s| !s.ready()) || self.stream.is_some_and(|s| !s.calibrated())
    }
}

/// A navX on a serial link (see the [module docs](self)).
pub struct Navx {
    cfg: NavxConfig,
    opener: Opener,
    link: Option<Box<dyn Link>>,
    decoder: Decoder,
    state: NavxState,
    bad_before: u64,
    stream_sent_at: Option<Duration>,
    stream_answered: bool,
    board_asked: bool,
    last_valid: Option<Duration>,
    next_reopen: Duration,
    /// Unwrapping: the last clockwise yaw and the whole turns added to it.
    unwrap: Option<(f64, i64)>,
    /// The continuous clockwise angle that reads as heading 0.
    zero_cw: Option<f64>,
    history: VecDeque<(Duration, u64, f64)>,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Navx {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Navx")
            .field("cfg", &self.cfg)
            .field("state", &self.state)
            .finish_non_exhaustive()
    }
}

impl Navx {
    /// Opens the navX with `opener` at `now` and asks for the stream. Fails only when the first
    /// open fails (later losses are state: [`NavxState::connected`]).
    pub fn open(
        cfg: NavxConfig,
        mut opener: Opener,
        port: &str,
        now: Duration,
    ) -> Result<Self, SerialError> {
        let link = opener()?;
        let mut n = Self {
            cfg: NavxConfig {
                update_hz: cfg.update_hz.clamp(super::MIN_RATE_HZ, super::MAX_RATE_HZ),
                ..cfg
            },
            opener,
            link: None,
            decoder: Decoder::new(),
            state: NavxState {
                port: port.to_string(),
                ..NavxState::default()
            },
            bad_before: 0,
            stream_sent_at: None,
            stream_answered: false,
            board_asked: false,
            last_valid: None,
            next_reopen: now,
            unwrap: None,
            zero_cw: None,
            history: VecDeque::new(),
            buf: Vec::new(),
        };
        n.attach(link, now);
        Ok(n)
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> NavxConfig {
        self.cfg
    }

    /// The rate the navX will stream at.
    #[must_use]
    pub fn expected_hz(&self) -> u8 {
        realised_rate_hz(self.cfg.update_hz)
    }

    /// The state as of the last [`Self::service`].
    #[must_use]
    pub const fn state(&self) -> &NavxState {
        &self.state
    }

    fn attach(&mut self, link: Box<dyn Link>, now: Duration) {
        self.state.port = link.name().to_string();
        self.link = Some(link);
        self.state.connected = true;
        self.state.error = None;
        self.decoder.reset();
        self.stream_answered = false;
        self.board_asked = false;
        self.last_valid = None;
        self.send_stream_command(now);
    }

    fn lose(&mut self, e: &SerialError, now: Duration) {
        self.link = None;
        self.state.connected = false;
        self.state.error = Some(e.to_string());
        self.next_reopen = now + REOPEN_EVERY;
    }

    fn send(&mut self, m: &Message, now: Duration) -> bool {
        let Some(link) = self.link.as_mut() else {
            return false;
        };
        match link.write_all(&m.encode()) {
            Ok(()) => true,
            Err(e) => {
                if e.is_gone() {
                    self.lose(&e, now);
                } else {
                    self.state.error = Some(e.to_string());
                }
                false
            }
        }
    }

    fn send_stream_command(&mut self, now: Duration) {
        let m = Message::StreamCommand {
            stream_type: self.cfg.stream_type,
            rate_hz: self.cfg.update_hz,
        };
        if self.send(&m, now) {
            self.stream_sent_at = Some(now);
            self.state.stream_commands += 1;
        }
    }

    /// Makes the current heading read zero (host-side: the navX's own yaw is left alone, so the
    /// zero cannot be lost to the navX's calibration state, GYRO.md §1.7).
    pub fn zero(&mut self) {
        if let Some((yaw, turns)) = self.unwrap {
            self.zero_cw = Some(yaw + 360.0 * turns as f64);
            self.state.heading_ccw_deg = Some(0.0);
            self.history.clear();
        }
    }

    /// Reads and decodes whatever has arrived, at `now` (the caller's clock), re-sending the
    /// stream command or re-opening the port when due. Returns the new state.
    pub fn service(&mut self, now: Duration) -> &NavxState {
        if self.link.is_none() && now >= self.next_reopen {
            match (self.opener)() {
                Ok(link) => self.attach(link, now),
                Err(e) => {
                    self.state.error = Some(e.to_string());
                    self.next_reopen = now + REOPEN_EVERY;
                }
            }
        }
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        if let Some(link) = self.link.as_mut() {
            loop {
                match link.read_into(&mut buf, Duration::ZERO) {
                    Ok(0) => break,
                    Ok(_) => {}
                    Err(e) if e.is_gone() => {
                        self.lose(&e, now);
                        break;
                    }
                    Err(e) => {
                        self.state.error = Some(e.to_string());
                        break;
                    }
                }
            }
        }
        let msgs = self.decoder.push(&buf);
        self.buf = buf;
        let updates_before = self.state.updates;
        for m in msgs {
            self.take(&m, now);
        }
        self.state.bad_packets = self.bad_before + self.decoder.bad_packets();
        if self.state.updates > updates_before {
            self.record(now);
        }
        self.state.update_hz = self.measured_hz();
        if self.link.is_some() {
            let no_answer = !self.stream_answered
                && self
                    .stream_sent_at
                    .is_some_and(|t| now.saturating_sub(t) >= STREAM_RESPONSE_TIMEOUT);
            let silent = self
                .last_valid
                .or(self.stream_sent_at)
                .is_some_and(|t| now.saturating_sub(t) >= NO_DATA_RESEND)
                && self
                    .stream_sent_at
                    .is_some_and(|t| now.saturating_sub(t) >= NO_DATA_RESEND);
            if no_answer || silent {
                self.send_stream_command(now);
            }
        }
        &self.state
    }

    fn take(&mut self, m: &Message, now: Duration) {
        self.last_valid = Some(now);
        match m {
            Message::StreamResponse(s) => {
                self.state.stream = Some(*s);
                self.stream_answered = true;
                if !self.board_asked {
                    self.board_asked = true;
                    let ask = Message::DataGet {
                        datatype: DATA_BOARD_IDENTITY,
                        var_id: 0,
                    };
                    self.send(&ask, now);
                }
            }
            Message::BoardIdentity(b) => self.state.board = Some(*b),
            _ => {}
        }
        if let Some(s) = m.status() {
            self.state.status = Some(s);
        }
        if let Some(yaw) = m.yaw_deg() {
            self.state.updates += 1;
            self.state.last_update = Some(now);
            self.state.yaw_cw_deg = Some(yaw);
            // The nearest angle to the last one that reads `yaw` (±180 wrap): whole turns are
            // counted, so a heading is exact to the navX's hundredths however far it turned.
            let turns = match self.unwrap {
                Some((last_yaw, t)) if yaw - last_yaw > 180.0 => t - 1,
                Some((last_yaw, t)) if yaw - last_yaw < -180.0 => t + 1,
                Some((_, t)) => t,
                None => 0,
            };
            self.unwrap = Some((yaw, turns));
            let cw = yaw + 360.0 * turns as f64;
            let zero = self.zero_cw.unwrap_or(0.0);
            // Clockwise positive on the navX; counter-clockwise positive everywhere else.
            // (`+ 0.0`: never a negative zero in reports.)
            self.state.heading_ccw_deg = Some(-(cw - zero) + 0.0);
        }
    }

    fn record(&mut self, now: Duration) {
        let h = self.state.heading_ccw_deg.unwrap_or(0.0);
        self.history.push_back((now, self.state.updates, h));
        while self.history.len() > 2
            && self
                .history
                .get(1)
                .is_some_and(|&(t, _, _)| now.saturating_sub(t) >= RATE_WINDOW)
        {
            self.history.pop_front();
        }
        // Turn rate over the newest span of at least YAW_RATE_SPAN.
        self.state.rate_ccw_dps = self
            .history
            .iter()
            .rev()
            .find(|&&(t, _, _)| now.saturating_sub(t) >= YAW_RATE_SPAN)
            .map(|&(t, _, h0)| (h - h0) / now.saturating_sub(t).as_secs_f64());
    }

    fn measured_hz(&self) -> Option<f64> {
        let (&(t0, n0, _), &(t1, n1, _)) = (self.history.front()?, self.history.back()?);
        let dt = t1.saturating_sub(t0).as_secs_f64();
        (dt >= 0.2).then(|| (n1 - n0) as f64 / dt)
    }

    /// The measured update rate beside the one asked for, for messages.
    #[must_use]
    pub fn describe_rate(&self) -> String {
        match self.state.update_hz {
            Some(hz) => format!("{hz:.0} Hz (asked {} Hz)", self.expected_hz()),
            None => format!("asked {} Hz", self.expected_hz()),
        }
    }
}

/// An `AHRSPos` update with only yaw and status set (what the simulator's navX sends, and what
/// tests build).
#[must_use]
pub fn ahrs_pos(yaw_cw_deg: f64, status: ImuStatus) -> AhrsPos {
    AhrsPos {
        yaw_deg: yaw_cw_deg,
        roll_deg: 0.0,
        pitch_deg: 0.0,
        compass_deg: 0.0,
        altitude_m: 0.0,
        fused_heading_deg: 0.0,
        linear_accel_g: [0.0, 0.0, 1.0],
        velocity_mps: [0.0; 3],
        displacement_m: [0.0; 3],
        quaternion: [1.0, 0.0, 0.0, 0.0],
        mpu_temp_c: 30.0,
        status,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::navx::{cal, op, sensor};
    use std::sync::{Arc, Mutex};

    /// A link fed by the test: what the "navX" sent, and what the driver wrote.
    #[derive(Clone, Default)]
    struct Pipe {
        rx: Arc<Mutex<Vec<u8>>>,
        tx: Arc<Mutex<Vec<u8>>>,
        gone: Arc<Mutex<bool>>,
    }

    impl Link for Pipe {
        fn name(&self) -> &'static str {
            "pipe"
        }
        fn write_all(&mut self, bytes: &[u8]) -> Result<(), SerialError> {
            self.tx.lock().unwrap().extend_from_slice(bytes);
            Ok(())
        }
        fn read_into(&mut self, out: &mut Vec<u8>, _: Duration) -> Result<usize, SerialError> {
            if *self.gone.lock().unwrap() {
                return Err(SerialError::Gone {
                    path: "pipe".into(),
                    detail: "test".into(),
                });
            }
            let mut rx = self.rx.lock().unwrap();
            let n = rx.len();
            out.append(&mut rx);
            Ok(n)
        }
    }

    fn ok() -> ImuStatus {
        ImuStatus {
            op_status: op::NORMAL,
            sensor_status: sensor::YAW_STABLE,
            cal_status: cal::IMU_CAL_COMPLETE,
            selftest_status: 0x8F,
        }
    }

    fn navx(pipe: &Pipe) -> Navx {
        let p = pipe.clone();
        Navx::open(
            NavxConfig::default(),
            Box::new(move || Ok(Box::new(p.clone()) as Box<dyn Link>)),
            "pipe",
            Duration::ZERO,
        )
        .unwrap()
    }

    fn feed(pipe: &Pipe, yaw: f64) {
        let m = Message::AhrsPos(ahrs_pos(yaw, ok()));
        pipe.rx.lock().unwrap().extend(m.encode());
    }

    #[test]
    fn asks_for_the_stream_and_unwraps_clockwise_yaw_into_a_ccw_heading() {
        let pipe = Pipe::default();
        let mut n = navx(&pipe);
        assert_eq!(&pipe.tx.lock().unwrap()[..], b"!Sp644E\r\n".as_slice());
        let ms = Duration::from_millis;
        // Turning counter-clockwise: the navX's clockwise yaw goes down through -180 → +180.
        for (i, yaw) in [10.0, -90.0, -170.0, 170.0, 90.0].into_iter().enumerate() {
            feed(&pipe, yaw);
            n.service(ms(20 * i as u64));
        }
        let s = n.state();
        // Clockwise 10 is counter-clockwise −10; then a 280° counter-clockwise turn.
        assert!((s.heading_ccw_deg.unwrap() - 270.0).abs() < 1e-9, "{s:?}");
        assert_eq!(s.updates, 5);
        assert!(s.rate_ccw_dps.unwrap() > 0.0);
        n.zero();
        feed(&pipe, 80.0);
        n.service(ms(100));
        assert!((n.state().heading_ccw_deg.unwrap() - 10.0).abs() < 1e-9);
    }

    #[test]
    fn the_stream_response_brings_a_board_identity_request_and_silence_a_resend() {
        let pipe = Pipe::default();
        let mut n = navx(&pipe);
        pipe.tx.lock().unwrap().clear();
        let sr = Message::StreamResponse(StreamResponse {
            stream_type: b'p',
            gyro_fsr_dps: 2000,
            accel_fsr_g: 2,
            update_rate_hz: 100,
            yaw_offset_deg: 0.0,
            q_offsets: [0; 4],
            flags: 2,
        });
        pipe.rx.lock().unwrap().extend(sr.encode());
        n.service(Duration::from_millis(5));
        assert_eq!(
            &pipe.tx.lock().unwrap()[..],
            b"!#\x08D\x02\x0092\r\n".as_slice(),
            "GYRO.md §1.4: the board identity request"
        );
        pipe.tx.lock().unwrap().clear();
        // No packet for a second: the stream command again.
        n.service(Duration::from_millis(1005));
        assert!(pipe.tx.lock().unwrap().starts_with(b"!Sp"));
        assert_eq!(n.state().stream_commands, 2);
    }

    #[test]
    fn an_unplug_is_state_and_the_port_is_reopened() {
        let pipe = Pipe::default();
        let mut n = navx(&pipe);
        feed(&pipe, 0.0);
        n.service(Duration::from_millis(10));
        *pipe.gone.lock().unwrap() = true;
        let s = n.service(Duration::from_millis(20));
        assert!(!s.connected);
        assert!(s.error.as_deref().unwrap().contains("went away"), "{s:?}");
        *pipe.gone.lock().unwrap() = false;
        // Not before REOPEN_EVERY.
        assert!(!n.service(Duration::from_millis(500)).connected);
        assert!(n.service(Duration::from_millis(1020)).connected);
    }
}
