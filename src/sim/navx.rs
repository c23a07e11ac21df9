//! The simulated navX: a Kauai Labs navX that speaks its real USB serial protocol
//! ([`crate::devices::navx`]) on a pseudo-terminal, so the tool reads it through exactly the
//! code that reads a real one.
//!
//! [`NavxSim`] is the device (no I/O): it streams AHRSPos (`'p'`) updates at 50 Hz from power-up
//! (the firmware's USB default, GYRO.md §1.1), answers the stream command (`'S'`: rate clipped
//! to 4–200 Hz and realised as `200 / (200 / r)`, a stream response `'s'`), the zero-yaw
//! integration control (`'I'`, only once calibrated; always echoed with `'j'`) and the
//! board-identity request (`'D'` → `'i'`), and sends `'s'` unasked when its startup calibration
//! completes. Yaw is clockwise positive, ±180°, with hundredths truncated as the firmware does.
//! Scenario faults: `navx_calibrating` (not NORMAL for a while after power-up, yaw held at 0,
//! then zeroed), `navx_corrupt` (a fraction of packets with a bad checksum or torn), and
//! `navx_unplugged` (the port disappears).
//!
//! Two ways onto a pty:
//! * in-process ([`InProcessNavx`], what `--sim` and `cargo test` use): the simulated robot runs
//!   inside the tool's bus waits on a manual clock, and so does this pipe — but a pty hands bytes
//!   over through the kernel, later. To keep runs identical whatever the scheduling, both sides
//!   count the bytes they wrote into a shared [`Ledger`], and each reader reads until it has
//!   everything the other side wrote before (blocking briefly in the kernel, never guessing with
//!   a timeout). The simulated navX also never lets more than [`IN_FLIGHT_LIMIT`] bytes wait
//!   unread (like a USB device whose host stopped reading), so a write never depends on how far
//!   the kernel got;
//! * real time ([`serve_pty`], `swerve sim --navx-pty PATH`): a thread moves bytes as they come,
//!   and writes only while someone has the port open (a real navX's data is not queued for a
//!   host that is not reading).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use crate::devices::navx::driver::{Opener, ahrs_pos};
use crate::devices::navx::{
    BoardIdentity, DATA_BOARD_IDENTITY, Decoder, ImuStatus, Message, StreamResponse, cal, flags,
    id, integration, op, realised_rate_hz, sensor,
};
use crate::serial::pty::{PtyMaster, PtyPair, Waker};
use crate::serial::{Link, OpenOptions, Port, SerialError};

use super::rng::Rng;

/// The power-up stream rate (`DEFAULT_MPU_HZ`, KL `mpucontroller.h`).
pub const POWER_UP_HZ: u8 = 50;
/// At most this many bytes wait unread in the in-process pty (a few seconds of 100 Hz updates).
pub const IN_FLIGHT_LIMIT: u64 = 16 * 1024;
/// Packets kept for a pipe that is not collecting them (the oldest are dropped).
const MAX_QUEUED: usize = 256;

/// What the scenario does to the navX.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NavxFaults {
    /// Startup calibration lasts this long after power-up (otherwise: done before the tool
    /// started, as on a robot that has been on for a while).
    pub calibrating_for: Option<Duration>,
    /// This fraction of packets goes out corrupt (bad checksum, or torn: its tail lost).
    pub corrupt_fraction: Option<f64>,
    /// The port disappears at this time after power-up.
    pub unplugged_after: Option<Duration>,
    /// The navX stops sending (but its port stays) at this time.
    pub silent_after: Option<Duration>,
}

/// The simulated navX device.
#[derive(Debug, Clone)]
pub struct NavxSim {
    powered: Duration,
    faults: NavxFaults,
    stream_type: u8,
    rate_hz: u8,
    schedule_start: Duration,
    sent_in_schedule: u64,
    calibrated: bool,
    /// Clockwise yaw (degrees) of the board's zero, relative to the heading it is given.
    zero_cw_deg: f64,
    decoder: Decoder,
    rng: Rng,
    out: Vec<Vec<u8>>,
    unplugged: bool,
}

impl NavxSim {
    /// A navX powered up at `now`, with `faults`, its noise from `rng`.
    #[must_use]
    pub fn new(now: Duration, faults: NavxFaults, rng: Rng) -> Self {
        Self {
            powered: now,
            faults,
            stream_type: id::AHRS_POS,
            rate_hz: POWER_UP_HZ,
            schedule_start: now,
            sent_in_schedule: 0,
            calibrated: faults.calibrating_for.is_none(),
            zero_cw_deg: 0.0,
            decoder: Decoder::new(),
            rng,
            out: Vec::new(),
            unplugged: false,
        }
    }

    /// Whether the port has disappeared (`navx_unplugged`).
    #[must_use]
    pub const fn unplugged(&self) -> bool {
        self.unplugged
    }

    /// Whether packets are waiting to be sent.
    #[must_use]
    pub fn has_out(&self) -> bool {
        !self.out.is_empty()
    }

    /// Packets to send, oldest first.
    pub fn take_out(&mut self) -> Vec<Vec<u8>> {
        std::mem::take(&mut self.out)
    }

    fn queue(&mut self, m: &Message) {
        let bytes = m.encode();
        self.out.push(bytes);
        if self.out.len() > MAX_QUEUED {
            self.out.remove(0);
        }
    }

    fn status(&self) -> ImuStatus {
        if self.calibrated {
            ImuStatus {
                op_status: op::NORMAL,
                sensor_status: sensor::YAW_STABLE,
                cal_status: cal::IMU_CAL_COMPLETE,
                selftest_status: 0x8F,
            }
        } else {
            ImuStatus {
                op_status: op::IMU_AUTOCAL_IN_PROGRESS,
                sensor_status: 0,
                cal_status: cal::IMU_CAL_ACCUMULATE,
                selftest_status: 0x8F,
            }
        }
    }

    fn stream_response(&self) -> Message {
        let cal_state = if self.calibrated {
            flags::CAL_STATE_COMPLETE
        } else {
            1
        };
        // GYRO.md §1.9: flags = calibration state | OMNIMOUNT | VEL_AND_DISP | YAW_RESET |
        // AHRSPOS_TS.
        Message::StreamResponse(StreamResponse {
            stream_type: self.stream_type,
            gyro_fsr_dps: 2000,
            accel_fsr_g: 2,
            update_rate_hz: u16::from(self.rate_hz),
            yaw_offset_deg: 0.0,
            q_offsets: [0; 4],
            flags: cal_state
                | flags::OMNIMOUNT
                | flags::VEL_AND_DISP
                | flags::YAW_RESET
                | flags::AHRSPOS_TS,
        })
    }

    /// The clockwise yaw (±180°) the board reports for a chassis `heading` (rad, CCW).
    fn yaw_cw(&self, heading: f64) -> f64 {
        if !self.calibrated {
            return 0.0;
        }
        let cw = -heading.to_degrees() - self.zero_cw_deg;
        (cw + 180.0).rem_euclid(360.0) - 180.0
    }

    /// Takes bytes the host wrote, at `now`, with the chassis at `heading` (rad, CCW).
    pub fn receive(&mut self, bytes: &[u8], now: Duration, heading: f64) {
        for m in self.decoder.push(bytes) {
            match m {
                Message::StreamCommand {
                    stream_type,
                    rate_hz,
                } => {
                    // Anything but the known stream types leaves the type unchanged.
                    if crate::devices::navx::STREAM_TYPES.contains(&stream_type) {
                        self.stream_type = stream_type;
                    }
                    self.rate_hz = realised_rate_hz(rate_hz);
                    self.schedule_start = now;
                    self.sent_in_schedule = 0;
                    let sr = self.stream_response();
                    self.queue(&sr);
                }
                Message::IntegrationControl { action, parameter } => {
                    // Only once startup calibration is complete; echoed either way.
                    if action & integration::RESET_YAW != 0 && self.calibrated {
                        self.zero_cw_deg = -heading.to_degrees();
                    }
                    self.queue(&Message::IntegrationResponse { action, parameter });
                }
                Message::DataGet { datatype, .. } if datatype == DATA_BOARD_IDENTITY => {
                    self.queue(&Message::BoardIdentity(BoardIdentity {
                        board_type: 50,
                        hw_rev: 33,
                        fw_major: 3,
                        fw_minor: 1,
                        fw_revision: 400,
                        unique_id: *b"SWERVE-SIM01",
                    }));
                }
                _ => {}
            }
        }
    }

    /// The earliest time [`Self::periodic`] has something to do: the next update of the
    /// stream, the end of startup calibration, the unplug (`Duration::MAX`: nothing, ever).
    #[must_use]
    pub fn next_due(&self) -> Duration {
        if self.unplugged {
            return Duration::MAX;
        }
        let since = |t: Duration| self.powered.saturating_add(t);
        let mut due = self.faults.unplugged_after.map_or(Duration::MAX, since);
        if !self.calibrated
            && let Some(t) = self.faults.calibrating_for
        {
            due = due.min(since(t));
        }
        let silent = self.faults.silent_after.map(since);
        let period_ns = 1_000_000_000 / u64::from(self.rate_hz);
        let update =
            self.schedule_start + Duration::from_nanos(period_ns * (self.sent_in_schedule + 1));
        if silent.is_none_or(|s| update < s) {
            due = due.min(update);
        }
        due
    }

    /// Runs the device to `now`, the chassis at `heading` (rad, CCW): calibration, faults and
    /// the update stream.
    pub fn periodic(&mut self, now: Duration, heading: f64) {
        if self.unplugged {
            return;
        }
        let since = now.saturating_sub(self.powered);
        if self.faults.unplugged_after.is_some_and(|t| since >= t) {
            self.unplugged = true;
            self.out.clear();
            return;
        }
        if !self.calibrated && self.faults.calibrating_for.is_some_and(|t| since >= t) {
            // Calibration complete: the current yaw becomes zero, and the navX says so with a
            // stream response (navx-mxp.cpp).
            self.calibrated = true;
            self.zero_cw_deg = -heading.to_degrees();
            let sr = self.stream_response();
            self.queue(&sr);
        }
        if self.faults.silent_after.is_some_and(|t| since >= t) {
            return;
        }
        // Whole nanoseconds per period (100 Hz: exactly 10 ms), so the schedule never drifts.
        let period_ns = 1_000_000_000 / u64::from(self.rate_hz);
        let due =
            self.schedule_start + Duration::from_nanos(period_ns * (self.sent_in_schedule + 1));
        if now < due {
            return;
        }
        self.sent_in_schedule += 1;
        let yaw = self.yaw_cw(heading);
        let status = self.status();
        let update = match self.stream_type {
            id::YPR => Message::Ypr(crate::devices::navx::Ypr {
                yaw_deg: yaw,
                roll_deg: 0.0,
                pitch_deg: 0.0,
                compass_deg: 0.0,
            }),
            id::AHRS_POS_TS => Message::AhrsPosTs(crate::devices::navx::AhrsPosTs {
                pos: ahrs_pos(yaw, status),
                timestamp_ms: since.as_millis() as u32,
            }),
            _ => Message::AhrsPos(ahrs_pos(yaw, status)),
        };
        let mut bytes = update.encode();
        if let Some(f) = self.faults.corrupt_fraction
            && self.rng.uniform() < f
        {
            if self.rng.uniform() < 0.5 {
                // A bad checksum.
                let i = bytes.len() - 4;
                bytes[i] = if bytes[i] == b'0' { b'1' } else { b'0' };
            } else {
                // Torn: the tail lost.
                bytes.truncate(bytes.len() / 2);
            }
        }
        self.out.push(bytes);
        if self.out.len() > MAX_QUEUED {
            self.out.remove(0);
        }
    }
}

/// Byte counts both sides of the in-process pty keep (see the [module docs](self)).
#[derive(Debug, Default)]
pub struct Ledger {
    /// Written by the simulated navX into the master.
    to_tool_written: AtomicU64,
    /// Read by the tool from the slave.
    to_tool_read: AtomicU64,
    /// Written by the tool into the slave.
    from_tool_written: AtomicU64,
    /// Read by the simulated navX from the master.
    from_tool_read: AtomicU64,
    /// The simulated navX was unplugged: the master is closed.
    closed: AtomicBool,
}

/// How long a side waits for bytes the ledger says were written (the kernel hands them over in
/// microseconds; this only bounds a broken kernel).
const HANDOVER_TIMEOUT: Duration = Duration::from_secs(10);

/// The in-process navX's pty, the simulator's end.
#[derive(Debug)]
pub struct InProcessNavx {
    master: Option<PtyMaster>,
    ledger: Arc<Ledger>,
    buf: Vec<u8>,
}

/// The in-process navX's pty, the tool's end: where to open it.
#[derive(Debug, Clone)]
pub struct NavxPort {
    path: PathBuf,
    ledger: Arc<Ledger>,
}

impl InProcessNavx {
    /// A new pty pair for the in-process navX.
    pub fn open() -> Result<(Self, NavxPort), SerialError> {
        let (master, path) = PtyPair::open()?.into_parts();
        let ledger = Arc::new(Ledger::default());
        Ok((
            Self {
                master: Some(master),
                ledger: Arc::clone(&ledger),
                buf: Vec::new(),
            },
            NavxPort { path, ledger },
        ))
    }

    /// Moves bytes both ways: everything the tool wrote so far into `device`, then `device`'s
    /// packets out (those that fit under [`IN_FLIGHT_LIMIT`]). Closes the pty when the device
    /// was unplugged.
    pub fn pump(&mut self, device: &mut NavxSim, now: Duration, heading: f64) {
        let Some(master) = self.master.as_mut() else {
            device.take_out();
            return;
        };
        let l = &self.ledger;
        let target = l.from_tool_written.load(Ordering::SeqCst);
        let mut got = l.from_tool_read.load(Ordering::SeqCst);
        self.buf.clear();
        while got < target {
            match master.read_into(&mut self.buf, HANDOVER_TIMEOUT) {
                Ok(0) | Err(_) => break,
                Ok(n) => got += n as u64,
            }
        }
        l.from_tool_read.store(got, Ordering::SeqCst);
        if !self.buf.is_empty() {
            let bytes = std::mem::take(&mut self.buf);
            device.receive(&bytes, now, heading);
            self.buf = bytes;
        }
        if device.unplugged() {
            l.closed.store(true, Ordering::SeqCst);
            self.master = None;
            return;
        }
        for p in device.take_out() {
            let in_flight =
                l.to_tool_written.load(Ordering::SeqCst) - l.to_tool_read.load(Ordering::SeqCst);
            if in_flight + p.len() as u64 > IN_FLIGHT_LIMIT {
                continue;
            }
            if master.write_all(&p).is_ok() {
                l.to_tool_written
                    .fetch_add(p.len() as u64, Ordering::SeqCst);
            }
        }
    }
}

impl NavxPort {
    /// The slave's path (`/dev/pts/N`).
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Opens the tool's end, as a serial port.
    pub fn open(&self) -> Result<LedgerLink, SerialError> {
        if self.ledger.closed.load(Ordering::SeqCst) {
            return Err(SerialError::Open {
                path: self.path.display().to_string(),
                message: "no such port: is the device plugged in? (`ls /dev/ttyACM*`)".into(),
            });
        }
        // Nothing the simulated navX wrote may be flushed: the ledger counts it.
        let port = Port::open_with(
            &self.path,
            OpenOptions {
                flush_input: false,
                exclusive: true,
            },
        )?;
        Ok(LedgerLink {
            port,
            ledger: Arc::clone(&self.ledger),
        })
    }

    /// An opener for the navX driver.
    #[must_use]
    pub fn opener(&self) -> Opener {
        let me = self.clone();
        Box::new(move || Ok(Box::new(me.open()?) as Box<dyn Link>))
    }

    /// A maker of openers (what [`crate::bringup::heading::NavxHeading::new`] takes).
    #[must_use]
    pub fn make_opener(&self) -> Box<dyn FnMut() -> Opener + Send> {
        let me = self.clone();
        Box::new(move || me.opener())
    }
}

/// The tool's end of the in-process pty: a real serial port on the pty slave that reads exactly
/// what the simulated navX wrote before (see the [module docs](self)).
#[derive(Debug)]
pub struct LedgerLink {
    port: Port,
    ledger: Arc<Ledger>,
}

impl Link for LedgerLink {
    fn name(&self) -> &str {
        self.port.name()
    }

    fn write_all(&mut self, bytes: &[u8]) -> Result<(), SerialError> {
        self.port.write_all(bytes)?;
        self.ledger
            .from_tool_written
            .fetch_add(bytes.len() as u64, Ordering::SeqCst);
        Ok(())
    }

    fn read_into(&mut self, out: &mut Vec<u8>, _wait: Duration) -> Result<usize, SerialError> {
        let l = &self.ledger;
        if l.closed.load(Ordering::SeqCst) {
            // Unplugged: whatever the kernel still holds is lost with the device.
            let _ = self.port.read_into(&mut Vec::new(), Duration::ZERO);
            return Err(SerialError::Gone {
                path: self.port.name().to_string(),
                detail: "the simulated navX was unplugged".into(),
            });
        }
        let target = l.to_tool_written.load(Ordering::SeqCst);
        let start = out.len();
        let mut got = l.to_tool_read.load(Ordering::SeqCst);
        while got < target {
            let n = self.port.read_into(out, HANDOVER_TIMEOUT)?;
            if n == 0 {
                return Err(SerialError::Io {
                    path: self.port.name().to_string(),
                    op: "read",
                    message: format!(
                        "the simulated navX's bytes did not arrive within {} s",
                        HANDOVER_TIMEOUT.as_secs()
                    ),
                });
            }
            got += n as u64;
        }
        l.to_tool_read.store(got, Ordering::SeqCst);
        Ok(out.len() - start)
    }
}

/// The longest [`serve_pty`] waits without looking at its stop flag.
pub const SERVE_MAX_SLEEP: Duration = Duration::from_millis(100);

/// Plays `device` (shared with the robot that moves it) on the master of `pair` in real time
/// until `stop` is set or the device is unplugged: what the host writes goes to the device, the
/// device's packets go out while someone has the port open. `with_device` runs `f` on the
/// device with the chassis heading at the robot's time (it locks the robot).
///
/// It waits for an event, never polling: bytes from the host, or `waker`, which whoever steps
/// the robot wakes when the device has packets to send or was unplugged
/// ([`crate::sim::run_realtime`] does, through [`crate::sim::SimHandle::navx_waker`]). So it
/// costs one wake-up per packet, and takes the robot's lock only then.
pub fn serve_pty(
    pair: PtyPair,
    stop: &AtomicBool,
    waker: &Waker,
    mut with_device: impl FnMut(&mut dyn FnMut(&mut NavxSim, Duration, f64)),
) -> Result<(), SerialError> {
    let (mut master, _) = pair.into_parts();
    let mut buf = Vec::new();
    while !stop.load(Ordering::SeqCst) {
        let ready = master.wait(waker, SERVE_MAX_SLEEP)?;
        if !ready.input && !ready.woken {
            continue;
        }
        buf.clear();
        if ready.input {
            master.read_into(&mut buf, Duration::ZERO)?;
        }
        let mut packets = Vec::new();
        let mut unplugged = false;
        with_device(&mut |d: &mut NavxSim, now, heading| {
            if !buf.is_empty() {
                d.receive(&buf, now, heading);
            }
            packets = d.take_out();
            unplugged = d.unplugged();
        });
        if unplugged {
            return Ok(());
        }
        if !packets.is_empty() && master.has_reader() {
            for p in &packets {
                // A reader that went away mid-write loses the packet, as USB would.
                if master.write_all(p).is_err() {
                    break;
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::navx::driver::{Navx, NavxConfig};

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    #[test]
    fn streams_50_hz_from_power_up_and_answers_the_stream_command() {
        let mut d = NavxSim::new(Duration::ZERO, NavxFaults::default(), Rng::stream(0, 1));
        let mut dec = Decoder::new();
        let mut yaws = Vec::new();
        for t in 1..=100 {
            d.periodic(ms(t), 0.5);
            for p in d.take_out() {
                yaws.extend(dec.push(&p).iter().filter_map(Message::yaw_deg));
            }
        }
        assert_eq!(yaws.len(), 5, "50 Hz for 100 ms");
        // 0.5 rad counter-clockwise = −28.64° on the clockwise-positive navX, truncated.
        assert!((yaws[0] + 28.64).abs() < 1e-9, "{yaws:?}");
        d.receive(b"!Sp644E\r\n", ms(100), 0.5);
        let out = d.take_out();
        let m = dec.push(&out[0]);
        match &m[0] {
            Message::StreamResponse(s) => {
                assert_eq!(s.update_rate_hz, 100);
                assert!(s.calibrated());
            }
            other => panic!("{other:?}"),
        }
        let mut n = 0;
        for t in 101..=200 {
            d.periodic(ms(t), 0.5);
            n += d.take_out().len();
        }
        assert_eq!(n, 10, "100 Hz after the command");
        // 120 Hz is realised as 200 (GYRO.md §1.4).
        d.receive(
            &Message::StreamCommand {
                stream_type: b'p',
                rate_hz: 120,
            }
            .encode(),
            ms(200),
            0.5,
        );
        assert!(
            matches!(dec.push(&d.take_out()[0])[0], Message::StreamResponse(s) if s.update_rate_hz == 200)
        );
    }

    #[test]
    fn calibrating_holds_yaw_at_zero_then_zeroes_and_says_so() {
        let faults = NavxFaults {
            calibrating_for: Some(ms(500)),
            ..NavxFaults::default()
        };
        let mut d = NavxSim::new(Duration::ZERO, faults, Rng::stream(0, 1));
        let mut dec = Decoder::new();
        // The zero request is ignored while calibrating, but echoed.
        d.receive(
            &Message::IntegrationControl {
                action: integration::RESET_YAW,
                parameter: -1,
            }
            .encode(),
            ms(1),
            1.0,
        );
        let mut msgs = Vec::new();
        for t in 1..=700 {
            d.periodic(ms(t), 1.0);
            for p in d.take_out() {
                msgs.extend(dec.push(&p));
            }
        }
        assert!(matches!(
            msgs[0],
            Message::IntegrationResponse { action: 0x80, .. }
        ));
        let first = msgs.iter().find_map(Message::status).unwrap();
        assert_eq!(first.op_status, op::IMU_AUTOCAL_IN_PROGRESS);
        assert!(
            msgs.iter()
                .any(|m| matches!(m, Message::StreamResponse(s) if s.calibrated()))
        );
        let last = msgs.iter().rev().find(|m| m.yaw_deg().is_some()).unwrap();
        assert!(last.status().unwrap().ready());
        assert_eq!(last.yaw_deg(), Some(0.0), "zeroed at calibration");
    }

    #[test]
    fn in_process_pty_is_byte_exact_whatever_the_kernel_does() {
        let (mut pipe, port) = InProcessNavx::open().unwrap();
        let mut dev = NavxSim::new(Duration::ZERO, NavxFaults::default(), Rng::stream(0, 1));
        let mut navx =
            Navx::open(NavxConfig::default(), port.opener(), "sim", Duration::ZERO).unwrap();
        let mut heading = 0.0;
        for t in 1..=1000u64 {
            heading += 0.001;
            dev.periodic(ms(t), heading);
            pipe.pump(&mut dev, ms(t), heading);
            if t % 20 == 0 {
                navx.service(ms(t));
            }
        }
        let s = navx.state();
        // The stream command reaches the navX at 1 ms (before its first 50 Hz update), then
        // 100 Hz: updates at 11, 21, …, 991 ms.
        assert_eq!(s.updates, 99, "{s:?}");
        assert_eq!(s.bad_packets, 0);
        assert!(s.stream.is_some() && s.board.is_some(), "{s:?}");
        // The last update is at 0.991 rad, to the navX's truncated hundredth of a degree.
        let want = 0.991f64.to_degrees();
        assert!((s.heading_ccw_deg.unwrap() - want).abs() < 0.02, "{s:?}");
    }
}
