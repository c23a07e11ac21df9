//! Test support shared by the conformance tests: locating `../shared`, a small DBC parser, and
//! a deterministic byte generator.
#![allow(dead_code, clippy::float_cmp, clippy::trivially_copy_pass_by_ref)]

use std::path::PathBuf;

pub mod ctre_robot;

/// `$CARGO_MANIFEST_DIR/../shared/reference/<rel>`, or `None` (after saying why) when the
/// reference data is absent — a user's clone. Under `CI` a missing file is a failure.
pub fn reference(rel: &str) -> Option<PathBuf> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/reference")
        .join(rel);
    if path.is_file() {
        return Some(path);
    }
    let msg = format!(
        "{} is missing: the vendor reference data lives in ../shared beside the clone",
        path.display()
    );
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set, so this conformance test must run: {msg}"
    );
    eprintln!("SKIPPED (not failed): {msg}");
    None
}

/// A DBC signal (`SG_ name : start|len@order sign (scale,offset) [min|max] "unit"`).
#[derive(Debug, Clone, PartialEq)]
pub struct DbcSignal {
    pub name: String,
    pub start: u8,
    pub len: u8,
    /// `@0` = big-endian (Motorola), `@1` = little-endian (Intel).
    pub big_endian: bool,
    pub signed: bool,
    /// `SIG_VALTYPE_ … : 1` (IEEE single).
    pub float: bool,
    pub scale: f64,
    pub offset: f64,
    pub unit: String,
}

/// A DBC message (`BO_ id name: dlc node`).
#[derive(Debug, Clone, PartialEq)]
pub struct DbcMessage {
    /// 29-bit ID (the DBC's extended-ID flag, bit 31, removed).
    pub id: u32,
    pub name: String,
    pub dlc: u8,
    pub signals: Vec<DbcSignal>,
}

/// Parses the parts of a DBC file these tests need. Panics with file and line on bad syntax.
pub fn parse_dbc(path: &std::path::Path) -> Vec<DbcMessage> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out: Vec<DbcMessage> = Vec::new();
    let mut floats: Vec<(u32, String)> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let at = || format!("{}:{}", path.display(), n + 1);
        let t = line.trim();
        if let Some(rest) = t.strip_prefix("BO_ ") {
            let mut it = rest.split_whitespace();
            let id: u32 = it
                .next()
                .unwrap()
                .parse()
                .unwrap_or_else(|_| panic!("{}: BO_ id", at()));
            let name = it.next().unwrap().trim_end_matches(':').to_owned();
            let dlc = it
                .next()
                .unwrap()
                .parse()
                .unwrap_or_else(|_| panic!("{}: BO_ dlc", at()));
            out.push(DbcMessage {
                id: id & 0x1FFF_FFFF,
                name,
                dlc,
                signals: Vec::new(),
            });
        } else if let Some(rest) = t.strip_prefix("SG_ ") {
            let (name, rest) = rest
                .split_once(':')
                .unwrap_or_else(|| panic!("{}: SG_", at()));
            let rest = rest.trim();
            let (layout, rest) = rest.split_once(' ').unwrap();
            let (start, rest2) = layout.split_once('|').unwrap();
            let (len, order) = rest2.split_once('@').unwrap();
            let big_endian = order.starts_with('0');
            let signed = order.ends_with('-');
            let (factor, rest) = rest
                .trim()
                .strip_prefix('(')
                .unwrap()
                .split_once(')')
                .unwrap();
            let (scale, offset) = factor.split_once(',').unwrap();
            let unit = rest.split('"').nth(1).unwrap_or("").to_owned();
            let msg = out
                .last_mut()
                .unwrap_or_else(|| panic!("{}: SG_ outside BO_", at()));
            msg.signals.push(DbcSignal {
                name: name.trim().to_owned(),
                start: start.parse().unwrap(),
                len: len.parse().unwrap(),
                big_endian,
                signed,
                float: false,
                scale: scale.parse().unwrap(),
                offset: offset.parse().unwrap(),
                unit,
            });
        } else if let Some(rest) = t.strip_prefix("SIG_VALTYPE_ ") {
            let mut it = rest.split_whitespace();
            let id: u32 = it.next().unwrap().parse().unwrap();
            let name = it.next().unwrap().to_owned();
            if rest.trim_end_matches(';').trim().ends_with('1') {
                floats.push((id & 0x1FFF_FFFF, name));
            }
        }
    }
    for (id, name) in floats {
        let m = out
            .iter_mut()
            .find(|m| m.id == id)
            .expect("SIG_VALTYPE_ for a known message");
        m.signals
            .iter_mut()
            .find(|s| s.name == name)
            .expect("SIG_VALTYPE_ signal")
            .float = true;
    }
    out
}

/// Deterministic pseudo-random bytes (xorshift64*), so failures reproduce.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn bytes(&mut self) -> [u8; 8] {
        self.next_u64().to_le_bytes()
    }
}

/// Independent extraction of a REV-JSON signal's physical value from a payload (zero-padded to
/// 8 bytes): the signal's bit position, length, byte order, type, scale and offset as REV's
/// `spark-frames` JSON gives them.
pub fn json_value(s: &serde_json::Value, data: &[u8; 8]) -> f64 {
    let pos = s["bitPosition"].as_u64().unwrap() as u32;
    let len = s["lengthBits"].as_u64().unwrap() as u32;
    let mask = if len == 64 {
        u64::MAX
    } else {
        (1u64 << len) - 1
    };
    let raw = if s["isBigEndian"].as_bool().unwrap() {
        let first = (pos / 8) as usize;
        data[first..first + (len / 8) as usize]
            .iter()
            .fold(0u64, |a, &b| a << 8 | u64::from(b))
    } else {
        (u64::from_le_bytes(*data) >> pos) & mask
    };
    let scale = s["decodeScaleFactor"].as_f64().unwrap();
    let offset = s["offset"].as_f64().unwrap();
    let base = match s["type"].as_str().unwrap() {
        "int" => {
            let sign = 1u64 << (len - 1);
            (if raw & sign != 0 {
                (raw | !mask) as i64
            } else {
                raw as i64
            }) as f64
        }
        "float" => f64::from(f32::from_bits(raw as u32)),
        _ => raw as f64,
    };
    base * scale + offset
}

/// Relative float comparison for spec scales written with different digit counts.
pub fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

/// Configures SPARK `id` for position control over the bus, the way `swerve configure` does
/// before any motion (REV's factory P 0 is 0 and its Closed Loop Control Sensor NONE, so a
/// position setpoint moves nothing until then): P 0 = the seed's 0.25 and the sensor = the
/// primary encoder, each `PARAMETER_WRITE` answered with result Success.
pub fn configure_position_control(bus: &mut dyn swerve_bringup::can::Bus, id: u8) {
    use swerve_bringup::devices::rev::{
        self, ParamValue, Parameter, ParameterWriteResult, Sensor, SparkMessage,
    };
    for (p, v) in [
        (Parameter::P0, ParamValue::Float(0.25)),
        (
            Parameter::ClosedLoopControlSensor,
            ParamValue::Uint(Sensor::MainEncoder as u32),
        ),
    ] {
        let frame = SparkMessage::write_parameter(p, v)
            .unwrap()
            .encode(id)
            .unwrap();
        bus.send(&frame).unwrap();
        let deadline = bus.now() + std::time::Duration::from_millis(100);
        loop {
            let left = deadline.saturating_sub(bus.now());
            assert!(
                !left.is_zero(),
                "SPARK {id}: no PARAMETER_WRITE_RESPONSE for {p}"
            );
            let Some(f) = bus.recv(left).unwrap() else {
                continue;
            };
            if let Ok(d) = rev::decode(&f)
                && d.device == id
                && let SparkMessage::ParameterWriteResponse(r) = d.message
                && r.parameter_id == p.id()
            {
                assert_eq!(r.result, ParameterWriteResult::Success, "SPARK {id}: {p}");
                break;
            }
        }
    }
}

/// navX bytes built by hand from the protocol as `../shared/reference/GYRO.md` §1 gives it
/// (never from the project's encoder): the checksum rule, the AHRSPos layout, the stream
/// response layout.
#[allow(clippy::doc_markdown)] // Kauai Labs' field names (AHRSPos, op_status) as GYRO.md has them
pub mod navx_bytes {
    /// GYRO.md §1.2: "an 8-bit unsigned sum of every byte before the checksum … sent as two
    /// uppercase ASCII hex digits … Then comes the terminator \r\n".
    pub fn terminate(mut b: Vec<u8>) -> Vec<u8> {
        let sum = b.iter().fold(0u8, |a, x| a.wrapping_add(*x));
        b.extend_from_slice(format!("{sum:02X}\r\n").as_bytes());
        b
    }

    /// GYRO.md §1.6 'p' AHRSPos: 66 bytes, len byte 64; yaw i16/100 at 4, roll at 6, …,
    /// op_status at 58, sensor_status 59, cal_status 60, selftest 61, checksum 62, CR LF 64.
    pub fn ahrs_pos(yaw_hundredths: i16, roll_raw: i16, status: [u8; 4]) -> Vec<u8> {
        let mut b = vec![0u8; 62];
        b[0] = b'!';
        b[1] = b'#';
        b[2] = 64;
        b[3] = b'p';
        b[4..6].copy_from_slice(&yaw_hundredths.to_le_bytes());
        b[6..8].copy_from_slice(&roll_raw.to_le_bytes());
        // Displacement x (16:16 at 36) carries "\r\n!" in its bytes.
        b[36..40].copy_from_slice(&[0x0D, 0x0A, 0x21, 0x00]);
        // Quaternion w = 1.0 (16384 at 48).
        b[48..50].copy_from_slice(&16384i16.to_le_bytes());
        b[58..62].copy_from_slice(&status);
        let p = terminate(b);
        assert_eq!(p.len(), 66);
        p
    }

    /// op NORMAL (4), sensor YAW_STABLE (0x02), cal COMPLETE (2), self-test complete + passed.
    pub const NORMAL: [u8; 4] = [4, 0x02, 2, 0x8F];
    /// op IMU_AUTOCAL_IN_PROGRESS (3), cal INPROGRESS (0).
    pub const CALIBRATING: [u8; 4] = [3, 0x00, 0, 0x00];

    /// GYRO.md §1.5 's' stream response, 46 bytes: type at 2, gyro FSR (4 hex) 3, accel FSR 7,
    /// update rate 11, yaw offset (7-char float) 15, q1..q4 22/26/30/34, flags 38, checksum 42.
    pub fn stream_response(rate_hz: u16, flags: u16) -> Vec<u8> {
        let yaw_offset = " 000.00";
        let q_offsets = "0000".repeat(4);
        let s = format!(
            "!sp{:04X}{:04X}{rate_hz:04X}{yaw_offset}{q_offsets}{flags:04X}",
            2000, 2
        );
        let p = terminate(s.into_bytes());
        assert_eq!(p.len(), 46);
        p
    }

    /// A good packet with its checksum broken.
    pub fn with_bad_checksum(mut p: Vec<u8>) -> Vec<u8> {
        let i = p.len() - 3;
        p[i] = if p[i] == b'0' { b'1' } else { b'0' };
        p
    }
}

/// A `--record` file read back by the project's candump-log reader (every line must parse).
pub fn read_recording(path: &std::path::Path) -> Vec<swerve_bringup::can::LogRecord> {
    swerve_bringup::can::LogReader::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .collect::<Result<Vec<_>, _>>()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// How many transmitted (`Tx`) frames can-utils' `log2asc` finds in a candump log: an
/// independent reader of the format. `None` (after saying so) when can-utils is not installed;
/// under `CI` that is a failure.
pub fn can_utils_tx_frames(path: &std::path::Path) -> Option<usize> {
    let found = std::env::var_os("PATH").and_then(|p| {
        std::env::split_paths(&p)
            .map(|d| d.join("log2asc"))
            .find(|p| p.is_file())
    });
    let Some(log2asc) = found else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install the Debian package `can-utils` (provides `log2asc`)"
        );
        eprintln!("SKIPPED (can-utils check only): `log2asc` not found");
        return None;
    };
    let dir = tempfile::tempdir().unwrap();
    let asc = dir.path().join("rec.asc");
    let st = std::process::Command::new(log2asc)
        .arg("-I")
        .arg(path)
        .arg("-O")
        .arg(&asc)
        .arg("sim")
        .status()
        .unwrap();
    assert!(st.success(), "log2asc failed on {}", path.display());
    let text = std::fs::read_to_string(&asc).unwrap();
    Some(
        text.lines()
            .filter(|l| l.split_whitespace().nth(3) == Some("Tx"))
            .count(),
    )
}

/// The end of a recording is safe: the tool's last transmitted frames are a duty-cycle 0
/// setpoint to each of `sparks` and an all-zero heartbeat, and it never transmitted the roboRIO
/// heartbeat. Returns how many enabling (non-zero) heartbeats it sent.
pub fn assert_ends_neutral(recs: &[swerve_bringup::can::LogRecord], sparks: &[u8]) -> usize {
    use swerve_bringup::can::log::Direction;
    use swerve_bringup::devices::rev::{self, SetpointKind, SparkMessage};
    use swerve_bringup::devices::roborio;
    let sent: Vec<_> = recs
        .iter()
        .filter(|r| r.direction == Some(Direction::Tx))
        .filter_map(|r| r.frame().copied())
        .collect();
    assert!(!sent.is_empty(), "the tool sent nothing");
    assert!(
        sent.iter().all(|f| !roborio::is_heartbeat_frame(f)),
        "0x01011840 transmitted"
    );
    let heartbeat = |f: &swerve_bringup::can::Frame| match rev::decode(f).ok()?.message {
        SparkMessage::SecondaryHeartbeat { enabled_sparks } => Some(enabled_sparks),
        _ => None,
    };
    assert_eq!(
        sent.last().and_then(heartbeat),
        Some(0),
        "the last frame sent is the all-zero heartbeat"
    );
    let tail = &sent[sent.len().saturating_sub(sparks.len() + 1)..];
    let mut neutral: Vec<u8> = tail
        .iter()
        .filter_map(|f| match rev::decode(f).ok()? {
            rev::SparkFrame {
                device,
                message: SparkMessage::Setpoint(sp),
            } if sp.kind == SetpointKind::DutyCycle && sp.value == 0.0 => Some(device),
            _ => None,
        })
        .collect();
    neutral.sort_unstable();
    let mut want = sparks.to_vec();
    want.sort_unstable();
    assert_eq!(neutral, want, "duty 0 to every SPARK just before: {tail:?}");
    sent.iter()
        .filter(|f| heartbeat(f).is_some_and(|m| m != 0))
        .count()
}

/// The process's shared CTRE simulated Phoenix 6 backend (one per test binary: the runtime is
/// process-wide), opened once in a scratch directory named `scratch` under the target dir, or
/// `None` (after saying why) when CTRE's runtime is absent. Under `CI` that is a failure.
pub fn phoenix_sim(
    cell: &'static std::sync::OnceLock<
        Result<
            std::sync::Mutex<swerve_bringup::devices::ctre_phoenix::phoenix::PhoenixBackend>,
            String,
        >,
    >,
    scratch: &str,
    test: &str,
) -> Option<
    std::sync::MutexGuard<'static, swerve_bringup::devices::ctre_phoenix::phoenix::PhoenixBackend>,
> {
    use swerve_bringup::devices::ctre_phoenix::CtreError;
    use swerve_bringup::devices::ctre_phoenix::phoenix::{PhoenixBackend, Timeouts};
    let backend = cell.get_or_init(|| {
        let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(scratch);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        std::env::set_current_dir(&dir).expect("enter scratch dir");
        // Generous timeouts: CI machines are busy, and a fresh sample normally comes in 10 ms.
        let timeouts = Timeouts {
            signal: std::time::Duration::from_secs(2),
            version: std::time::Duration::from_secs(3),
            config: std::time::Duration::from_secs(2),
        };
        match PhoenixBackend::open_simulation() {
            Ok(b) => Ok(std::sync::Mutex::new(b.with_timeouts(timeouts))),
            Err(CtreError::RuntimeUnavailable(why)) => Err(why),
            Err(other) => panic!("CTRE's simulation runtime was found but failed: {other}"),
        }
    });
    match backend {
        Ok(m) => Some(m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)),
        Err(why) => {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI must run the CTRE simulation tests, but: {why}"
            );
            eprintln!("SKIPPED {test}: CTRE's Phoenix 6 runtime is not available here: {why}");
            None
        }
    }
}

/// Whether CTRE's Phoenix 6 simulation runtime is here; prints SKIPPED for `test` (or, under
/// `CI`, fails) when not.
pub fn ctre_sim_available(test: &str) -> bool {
    use swerve_bringup::devices::ctre_phoenix::phoenix::{Search, Target};
    match Search::from_environment().locate(Target::Simulation) {
        Ok(_) => true,
        Err(why) => {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI must run the CTRE simulation tests, but: {why}"
            );
            eprintln!("SKIPPED {test}: CTRE's Phoenix 6 runtime is not available here: {why}");
            false
        }
    }
}
