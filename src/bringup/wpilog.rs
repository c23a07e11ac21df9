//! WPILib's DataLog file format (`.wpilog`), written in memory: the published specification,
//! allwpilib `wpiutil/doc/datalog.adoc` (version 1.0, 0x0100):
//! * header: `WPILOG`, the 16-bit version (little-endian 0x0100), a 32-bit length and an
//!   extra UTF-8 header string;
//! * records: a 1-byte bitfield of field lengths (entry ID 1–4 bytes in bits 0–1, payload size
//!   1–4 bytes in bits 2–3, timestamp 1–8 bytes in bits 4–6), then the entry ID, the payload
//!   size, the timestamp (integer microseconds) and the payload, all little-endian;
//! * entry 0 carries control records: Start (type 0, the entry's ID, name, type string and
//!   metadata, each string as a 32-bit length and UTF-8) before any record of that entry;
//! * payloads by type: `double` 8-byte IEEE-754, `int64`, `boolean` one byte, `string` the UTF-8
//!   bytes, `double[]` 8 bytes per element (the length is the payload's).
//!
//! Here, not in a face: procedures know what they measured and when; the faces only put the
//! bytes in a file. No I/O.

// Vendor and tool names (SysId, AdvantageKit, AdvantageScope) are quoted as prose.
#![allow(clippy::doc_markdown)]

use std::collections::BTreeMap;

/// An entry's ID.
pub type EntryId = u32;

/// A DataLog being built.
#[derive(Debug, Clone)]
pub struct DataLog {
    bytes: Vec<u8>,
    entries: BTreeMap<String, (EntryId, &'static str)>,
    next: EntryId,
}

fn width(v: u64) -> usize {
    let mut n = 1;
    while n < 8 && v >> (8 * n) != 0 {
        n += 1;
    }
    n
}

impl DataLog {
    /// An empty log with `extra_header` (e.g. the tool's name and version).
    #[must_use]
    pub fn new(extra_header: &str) -> Self {
        let mut bytes = Vec::with_capacity(1 << 16);
        bytes.extend_from_slice(b"WPILOG");
        bytes.extend_from_slice(&0x0100u16.to_le_bytes());
        bytes.extend_from_slice(&(extra_header.len() as u32).to_le_bytes());
        bytes.extend_from_slice(extra_header.as_bytes());
        Self {
            bytes,
            entries: BTreeMap::new(),
            next: 1,
        }
    }

    fn record(&mut self, id: EntryId, timestamp_us: u64, payload: &[u8]) {
        let id_len = width(u64::from(id)).min(4);
        let size_len = width(payload.len() as u64).min(4);
        let ts_len = width(timestamp_us);
        let bits = (id_len - 1) | ((size_len - 1) << 2) | ((ts_len - 1) << 4);
        self.bytes.push(bits as u8);
        self.bytes.extend_from_slice(&id.to_le_bytes()[..id_len]);
        self.bytes
            .extend_from_slice(&(payload.len() as u32).to_le_bytes()[..size_len]);
        self.bytes
            .extend_from_slice(&timestamp_us.to_le_bytes()[..ts_len]);
        self.bytes.extend_from_slice(payload);
    }

    /// The ID of entry `name` of `type_name`, started (a Start control record at
    /// `timestamp_us`) on first use.
    pub fn entry(
        &mut self,
        name: &str,
        type_name: &'static str,
        metadata: &str,
        timestamp_us: u64,
    ) -> EntryId {
        if let Some((id, _)) = self.entries.get(name) {
            return *id;
        }
        let id = self.next;
        self.next += 1;
        let mut p = vec![0u8];
        p.extend_from_slice(&id.to_le_bytes());
        for s in [name, type_name, metadata] {
            p.extend_from_slice(&(s.len() as u32).to_le_bytes());
            p.extend_from_slice(s.as_bytes());
        }
        self.record(0, timestamp_us, &p);
        self.entries.insert(name.to_string(), (id, type_name));
        id
    }

    /// Appends a `double`.
    pub fn double(&mut self, name: &str, metadata: &str, timestamp_us: u64, v: f64) {
        let id = self.entry(name, "double", metadata, timestamp_us);
        self.record(id, timestamp_us, &v.to_le_bytes());
    }

    /// Appends a `double[]`.
    pub fn doubles(&mut self, name: &str, metadata: &str, timestamp_us: u64, v: &[f64]) {
        let id = self.entry(name, "double[]", metadata, timestamp_us);
        let p: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.record(id, timestamp_us, &p);
    }

    /// Appends a `string`.
    pub fn string(&mut self, name: &str, metadata: &str, timestamp_us: u64, v: &str) {
        let id = self.entry(name, "string", metadata, timestamp_us);
        self.record(id, timestamp_us, v.as_bytes());
    }

    /// Appends a `boolean`.
    pub fn boolean(&mut self, name: &str, metadata: &str, timestamp_us: u64, v: bool) {
        let id = self.entry(name, "boolean", metadata, timestamp_us);
        self.record(id, timestamp_us, &[u8::from(v)]);
    }

    /// The file's bytes.
    #[must_use]
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }
}

/// Seconds to DataLog microseconds.
#[must_use]
pub fn micros(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e6).round() as u64
}

/// The corner order of AdvantageScope's swerve arrays (front left, front right, back left,
/// back right).
pub const ADVANTAGESCOPE_ORDER: [&str; 4] =
    ["front_left", "front_right", "back_left", "back_right"];

/// Records a motion procedure's samples (`step`'s [`super::Event::StepSample`]) as a DataLog,
/// under names AdvantageScope reads: per corner `Swerve/<corner>/AngleRad` (absolute encoder),
/// `Swerve/<corner>/RelativeAngleRad` (spin motor) and `Swerve/<corner>/SetpointRad`, and the
/// legacy swerve-state arrays `Swerve/ModuleStates/Measured` and `Swerve/ModuleStates/Setpoint`
/// (`double[]`: angle in radians and speed in m/s per module, front left, front right, back
/// left, back right — the wheels do not roll in `step`, so the speeds are 0).
#[derive(Debug, Clone)]
pub struct MotionLog {
    log: DataLog,
    /// Seconds added to each sample's time (a step's time starts at 0 again).
    offset_s: f64,
    last_t: f64,
    cycle: BTreeMap<String, (f64, f64)>,
    cycle_t: Option<f64>,
    /// Per corner, the last drive-encoder sample (its time in seconds, distance in metres) and
    /// the speed it gave.
    drive: BTreeMap<String, (f64, f64, f64)>,
}

impl MotionLog {
    #[must_use]
    pub fn new(what: &str) -> Self {
        Self {
            log: DataLog::new(&format!("swerve {} {what}", env!("CARGO_PKG_VERSION"))),
            offset_s: 0.0,
            last_t: 0.0,
            cycle: BTreeMap::new(),
            cycle_t: None,
            drive: BTreeMap::new(),
        }
    }

    fn flush(&mut self) {
        let Some(t) = self.cycle_t else { return };
        let us = micros(t);
        let mut measured = Vec::new();
        let mut setpoint = Vec::new();
        for c in ADVANTAGESCOPE_ORDER {
            if let Some(&(m, s)) = self.cycle.get(c) {
                measured.extend([m, 0.0]);
                setpoint.extend([s, 0.0]);
            }
        }
        if !measured.is_empty() {
            self.log
                .doubles("Swerve/ModuleStates/Measured", "", us, &measured);
            self.log
                .doubles("Swerve/ModuleStates/Setpoint", "", us, &setpoint);
        }
        self.cycle.clear();
        self.cycle_t = None;
    }

    /// A sample time on the log's one increasing time line: a time that goes back (each step's
    /// starts at 0) continues 10 ms after the last one.
    fn time(&mut self, t_s: f64) -> f64 {
        if t_s + self.offset_s < self.last_t - 1e-9 {
            self.offset_s = self.last_t + 0.01 - t_s;
        }
        t_s + self.offset_s
    }

    /// Takes in one event: step samples, `check`'s motion cycles
    /// ([`Self::motion_cycle`]) and verdicts (`Check/<name>`, a string `"<status>: <detail>"`).
    pub fn event(&mut self, e: &super::Event<'_>) {
        match e {
            super::Event::MotionCycle {
                t,
                modules,
                heading_rad,
            } => {
                self.motion_cycle(t.as_secs_f64(), modules, *heading_rad);
                return;
            }
            super::Event::Check {
                name,
                status,
                detail,
            } => {
                self.flush();
                let us = micros(self.last_t);
                self.log.string(
                    &format!("Check/{name}"),
                    "",
                    us,
                    &format!("{status}: {detail}"),
                );
                return;
            }
            _ => {}
        }
        let super::Event::StepSample {
            corner,
            t,
            target_rad,
            absolute_rad,
            relative_rad,
        } = e
        else {
            return;
        };
        let ts = self.time(t.as_secs_f64());
        if self.cycle_t.is_some_and(|c| (c - ts).abs() > 1e-9) || self.cycle.contains_key(*corner) {
            self.flush();
        }
        self.last_t = ts;
        self.cycle_t = Some(ts);
        self.cycle
            .insert((*corner).to_string(), (*absolute_rad, *target_rad));
        let us = micros(ts);
        self.log.double(
            &format!("Swerve/{corner}/AngleRad"),
            "rad",
            us,
            *absolute_rad,
        );
        self.log.double(
            &format!("Swerve/{corner}/SetpointRad"),
            "rad",
            us,
            *target_rad,
        );
        if let Some(r) = relative_rad {
            self.log
                .double(&format!("Swerve/{corner}/RelativeAngleRad"), "rad", us, *r);
        }
    }

    /// Takes in one cycle of `check`'s motion checks (wheels steered and driven open loop):
    /// `Swerve/ModuleStates/Measured` (absolute angle, and the speed from successive drive
    /// encoder positions; NaN for the first cycle or an unheard drive) and `…/Setpoint` (the
    /// commanded angle, and the duty times the drive motor's free speed at the wheel), per corner
    /// `Swerve/<corner>/AngleRad` and `…/SetpointRad`, `Swerve/Gyro/Connected` and, when the gyro
    /// reads, `Swerve/Gyro/YawRad`.
    pub fn motion_cycle(
        &mut self,
        t_s: f64,
        modules: &[super::ModuleState<'_>],
        heading_rad: Option<f64>,
    ) {
        self.flush();
        let ts = self.time(t_s);
        self.last_t = ts;
        let us = micros(ts);
        let mut measured = Vec::new();
        let mut setpoint = Vec::new();
        for c in ADVANTAGESCOPE_ORDER {
            let Some(m) = modules.iter().find(|m| m.corner == c) else {
                continue;
            };
            // Between two encoder samples (the status frame is slower than the loop): the
            // speed of the last pair, held until the next sample.
            let speed = match (m.drive, self.drive.get(c)) {
                (Some((d, at)), Some(&(at0, d0, v0))) => {
                    let dt = at.as_secs_f64() - at0;
                    if dt > 1e-6 { (d - d0) / dt } else { v0 }
                }
                _ => f64::NAN,
            };
            match m.drive {
                Some((d, at))
                    if self
                        .drive
                        .get(c)
                        .is_none_or(|p| at.as_secs_f64() - p.0 > 1e-6) =>
                {
                    self.drive
                        .insert(c.to_string(), (at.as_secs_f64(), d, speed));
                }
                Some(_) => {}
                None => {
                    self.drive.remove(c);
                }
            }
            measured.extend([m.angle_rad, speed]);
            setpoint.extend([m.setpoint_rad, m.setpoint_mps]);
            self.log
                .double(&format!("Swerve/{c}/AngleRad"), "rad", us, m.angle_rad);
            self.log.double(
                &format!("Swerve/{c}/SetpointRad"),
                "rad",
                us,
                m.setpoint_rad,
            );
        }
        if !measured.is_empty() {
            self.log
                .doubles("Swerve/ModuleStates/Measured", "", us, &measured);
            self.log
                .doubles("Swerve/ModuleStates/Setpoint", "", us, &setpoint);
        }
        self.log
            .boolean("Swerve/Gyro/Connected", "", us, heading_rad.is_some());
        if let Some(h) = heading_rad {
            self.log.double("Swerve/Gyro/YawRad", "rad", us, h);
        }
    }

    /// Takes in one period of the drive loop: `Swerve/ModuleStates/Measured` and `…/Setpoint`
    /// (angle, speed per module), `Swerve/ChassisSpeeds/Setpoint` and `…/Measured` (vx, vy m/s,
    /// ω rad/s, robot frame), `Swerve/Pose` (x, y m, θ rad: AdvantageScope's legacy Pose2d
    /// array), `Swerve/Gyro/Connected` and `Swerve/Sticks` (forward, left, rotate).
    pub fn drive(&mut self, s: &super::drive::DriveSnapshot) {
        let us = micros(s.t_s);
        let mut measured = Vec::new();
        let mut setpoint = Vec::new();
        for c in ADVANTAGESCOPE_ORDER {
            if let Some(m) = s.modules.iter().find(|m| m.corner == c) {
                measured.extend([
                    m.angle_rad.unwrap_or(f64::NAN),
                    m.speed_mps.unwrap_or(f64::NAN),
                ]);
                setpoint.extend([m.cmd_angle_rad, m.cmd_speed_mps]);
            }
        }
        self.log
            .doubles("Swerve/ModuleStates/Measured", "", us, &measured);
        self.log
            .doubles("Swerve/ModuleStates/Setpoint", "", us, &setpoint);
        self.log
            .doubles("Swerve/ChassisSpeeds/Setpoint", "", us, &s.chassis);
        if let Some(m) = s.measured {
            self.log
                .doubles("Swerve/ChassisSpeeds/Measured", "", us, &m);
        }
        self.log.doubles("Swerve/Pose", "", us, &s.pose);
        self.log.boolean("Swerve/Gyro/Connected", "", us, s.gyro);
        self.log.doubles("Swerve/Sticks", "", us, &s.sticks);
    }

    /// The finished log.
    #[must_use]
    pub fn finish(mut self) -> DataLog {
        self.flush();
        self.log
    }
}

/// Passes every event to `inner` and records it in `log`.
pub struct Tee<'a> {
    pub inner: &'a mut dyn super::Observer,
    pub log: &'a mut MotionLog,
}

impl super::Observer for Tee<'_> {
    fn event(&mut self, e: &super::Event<'_>) {
        self.log.event(e);
        self.inner.event(e);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The specification's own examples (datalog.adoc §Header, §Records, §Start).
    #[test]
    fn matches_the_specifications_examples() {
        let log = DataLog::new("");
        assert_eq!(
            log.bytes(),
            &[0x57, 0x50, 0x49, 0x4c, 0x4f, 0x47, 0x00, 0x01, 0, 0, 0, 0]
        );
        let mut log = DataLog::new("");
        let id = log.entry("test", "int64", "", 1_000_000);
        assert_eq!(id, 1);
        let start = &log.bytes()[12..];
        assert_eq!(
            start,
            &[
                0x20, 0x00, 0x1a, 0x40, 0x42, 0x0f, 0x00, 1, 0, 0, 0, 4, 0, 0, 0, b't', b'e', b's',
                b't', 5, 0, 0, 0, b'i', b'n', b't', b'6', b'4', 0, 0, 0, 0
            ]
        );
        let n = log.bytes().len();
        log.record(1, 1_000_000, &3i64.to_le_bytes());
        assert_eq!(
            &log.bytes()[n..],
            &[0x20, 0x01, 0x08, 0x40, 0x42, 0x0f, 3, 0, 0, 0, 0, 0, 0, 0]
        );
    }

    #[test]
    fn an_entry_starts_once_and_wide_fields_widen() {
        let mut log = DataLog::new("swerve");
        log.double("a", "", 0, 1.0);
        let n = log.bytes().len();
        log.double("a", "", 5_000_000_000, 2.0);
        // ID 1 byte, size 1 byte, timestamp 5e9 µs needs 5 bytes: bits 0b100_00_00.
        assert_eq!(log.bytes()[n], 0x40);
        assert_eq!(log.bytes().len() - n, 1 + 1 + 1 + 5 + 8);
    }
}
