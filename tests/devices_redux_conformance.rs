//! Conformance of `devices::redux` and `devices::roborio` with Redux's published DBC files
//! (`../shared/reference/redux/*.dbc`): every message the modules define — ID, DLC, and every
//! signal's start bit, length, signedness / float type, byte order, scale and offset — and,
//! conversely, every DBC message is defined. Then the typed decoders are cross-checked with an
//! independent DBC extraction on random payloads.

#![allow(
    clippy::too_many_lines,
    clippy::float_cmp,
    clippy::trivially_copy_pass_by_ref
)]

mod support;

use swerve_bringup::can::Frame;
use swerve_bringup::devices::redux::{self, ReduxDevice, ReduxMessage};
use swerve_bringup::devices::roborio;
use swerve_bringup::devices::signal::{ByteOrder, FrameSpec, SignalKind};

use support::{DbcMessage, DbcSignal, Rng, close, parse_dbc, reference};

fn dbc(name: &str) -> Option<Vec<DbcMessage>> {
    reference(&format!("redux/{name}")).map(|p| parse_dbc(&p))
}

fn check(ours: &FrameSpec, theirs: &DbcMessage, what: &str) {
    assert_eq!(ours.base_id, theirs.id, "{what}: ID");
    assert_eq!(ours.dlc, theirs.dlc, "{what}: DLC");
    assert!(!ours.rtr, "{what}: DBC frames are data frames");
    assert_eq!(
        ours.signals.len(),
        theirs.signals.len(),
        "{what}: signal count"
    );
    for t in &theirs.signals {
        let o = ours
            .signal(&t.name)
            .unwrap_or_else(|| panic!("{what}: DBC signal {} missing", t.name));
        let w = format!("{what}.{}", t.name);
        assert_eq!(o.start, t.start, "{w}: start bit");
        assert_eq!(o.len, t.len, "{w}: length");
        assert_eq!(
            o.order == ByteOrder::BigEndian,
            t.big_endian,
            "{w}: byte order"
        );
        let kind = if t.float {
            SignalKind::Float
        } else if t.signed {
            SignalKind::Int
        } else if o.kind == SignalKind::Bool {
            SignalKind::Bool // not produced by these DBCs, but allowed for 1-bit unsigned
        } else {
            SignalKind::Uint
        };
        assert_eq!(o.kind, kind, "{w}: signedness/type");
        assert!(
            close(o.scale, t.scale),
            "{w}: scale {} vs DBC {}",
            o.scale,
            t.scale
        );
        assert!(close(o.offset, t.offset), "{w}: offset");
        if !t.unit.is_empty() {
            assert_eq!(o.unit, t.unit, "{w}: unit");
        }
    }
}

fn device_frames(device: ReduxDevice) -> Vec<FrameSpec> {
    device
        .frames()
        .iter()
        .map(|s| s.for_device(device))
        .collect()
}

#[test]
fn canandmag_and_canandgyro_match_their_dbcs_both_ways() {
    for (file, device) in [
        ("canandmag.dbc", ReduxDevice::Canandmag),
        ("canandgyro.dbc", ReduxDevice::Canandgyro),
    ] {
        let Some(msgs) = dbc(file) else { return };
        let ours = device_frames(device);
        for m in &msgs {
            let o = ours
                .iter()
                .find(|o| o.name == m.name)
                .unwrap_or_else(|| panic!("{file}: {} not defined", m.name));
            check(o, m, &format!("{file}:{}", m.name));
        }
        for o in &ours {
            assert!(
                msgs.iter().any(|m| m.name == o.name),
                "{file}: we define {} but the DBC does not",
                o.name
            );
        }
        assert_eq!(msgs.len(), ours.len(), "{file}");
    }
}

#[test]
fn common_frames_match_cananddevice_dbc() {
    let Some(msgs) = dbc("cananddevice.dbc") else {
        return;
    };
    assert!(
        msgs.len() >= 5,
        "cananddevice.dbc: parsed {} messages",
        msgs.len()
    );
    // cananddevice.dbc is the template (device type 31); compare by API index.
    for m in &msgs {
        let api = ((m.id >> 6) & 0x3FF) as u16;
        let ours = redux::MAG_FRAMES
            .iter()
            .find(|s| s.api == api && s.frame.name == m.name)
            .unwrap_or_else(|| panic!("cananddevice.dbc: {} (api {api:#x}) not defined", m.name));
        let mut f = ours.frame;
        f.base_id = m.id; // device type differs by design
        if m.name == "status" {
            // The template leaves the payload device-specific.
            assert_eq!(m.signals.len(), 1);
            assert_eq!(m.signals[0].name, "dev_specific");
            continue;
        }
        check(&f, m, &format!("cananddevice.dbc:{}", m.name));
    }
}

#[test]
fn roborio_heartbeat_matches_roborio_dbc() {
    let Some(msgs) = dbc("roborio.dbc") else {
        return;
    };
    assert_eq!(msgs.len(), 1);
    check(&roborio::HEARTBEAT, &msgs[0], "roborio.dbc:rio_heartbeat");
}

#[test]
fn broadcasts_match_reduxbroadcast_dbc() {
    let Some(msgs) = dbc("reduxbroadcast.dbc") else {
        return;
    };
    for m in &msgs {
        let ours = redux::broadcast_spec(m.id).unwrap_or_else(|| panic!("{} not defined", m.name));
        check(ours, m, &format!("reduxbroadcast.dbc:{}", m.name));
    }
    assert_eq!(msgs.len(), 2);
}

/// Independent DBC extraction (Intel: LSB at start; Motorola: MSB at start, sawtooth).
fn dbc_value(s: &DbcSignal, data: &[u8; 8]) -> f64 {
    let len = u32::from(s.len);
    let mut raw: u64 = 0;
    if s.big_endian {
        let mut pos = u32::from(s.start);
        for _ in 0..len {
            let bit = (data[(pos / 8) as usize] >> (pos % 8)) & 1;
            raw = raw << 1 | u64::from(bit);
            pos = if pos % 8 == 0 { pos + 15 } else { pos - 1 };
        }
    } else {
        for i in 0..len {
            let pos = u32::from(s.start) + i;
            raw |= u64::from((data[(pos / 8) as usize] >> (pos % 8)) & 1) << i;
        }
    }
    let base = if s.float {
        f64::from(f32::from_bits(raw as u32))
    } else if s.signed && len < 64 && raw >> (len - 1) & 1 == 1 {
        (raw | !((1u64 << len) - 1)) as i64 as f64
    } else {
        raw as f64
    };
    base * s.scale + s.offset
}

/// Typed fields keyed by the DBC's signal names.
fn typed_fields(m: &ReduxMessage) -> Vec<(&'static str, f64)> {
    use ReduxMessage as M;
    let pos = 1.0 / 16384.0;
    match *m {
        M::Position(p) => vec![
            ("relative_position", f64::from(p.relative_counts) * pos),
            ("magnet_status", f64::from(p.magnet_status.0)),
            ("absolute_position", f64::from(p.absolute_counts) * pos),
        ],
        M::Velocity(v) => vec![
            ("velocity", f64::from(v.counts) / 1024.0),
            ("magnet_status", f64::from(v.magnet_status.0)),
        ],
        M::RawPosition {
            counts,
            magnet_status,
            timestamp_us,
        } => vec![
            ("raw_position", f64::from(counts) * pos),
            ("magnet_status", f64::from(magnet_status.0)),
            ("timestamp", f64::from(timestamp_us)),
        ],
        M::Yaw {
            yaw_rad,
            wraparound,
        } => vec![
            ("yaw_yaw", f64::from(yaw_rad)),
            ("yaw_wraparound", f64::from(wraparound)),
        ],
        M::AngularPosition { w, x, y, z } => {
            let q = 0.000_030_518_509_475_997_19;
            vec![
                ("w", f64::from(w) * q),
                ("x", f64::from(x) * q),
                ("y", f64::from(y) * q),
                ("z", f64::from(z) * q),
            ]
        }
        M::AngularVelocity { yaw, pitch, roll } => {
            let k = 0.061_037_018_951_994_385;
            vec![
                ("yaw", f64::from(yaw) * k),
                ("pitch", f64::from(pitch) * k),
                ("roll", f64::from(roll) * k),
            ]
        }
        M::Acceleration { z, y, x } => {
            let k = 1.0 / 2048.0;
            vec![
                ("z", f64::from(z) * k),
                ("y", f64::from(y) * k),
                ("x", f64::from(x) * k),
            ]
        }
        M::Calibrate { calibration_type } => {
            vec![("calibration_type", f64::from(calibration_type))]
        }
        M::CalibrationStatus { raw } => vec![("reserved", raw as f64)],
        M::Status(s) => vec![
            ("faults_power_cycle", f64::from(s.faults & 1)),
            ("sticky_faults_power_cycle", f64::from(s.sticky_faults & 1)),
        ],
        M::Enumerate {
            serial,
            is_bootloader,
        } => vec![
            ("serial", serial as f64),
            ("is_bootloader", f64::from(u8::from(is_bootloader))),
        ],
        M::PartyMode { level } => vec![("party_level", f64::from(level))],
        M::SettingCommand {
            control_flag,
            setting_index,
        } => {
            vec![
                ("control_flag", f64::from(control_flag)),
                ("setting_index", f64::from(setting_index)),
            ]
        }
        M::SetSetting {
            address,
            value,
            ephemeral,
            synch_hold,
            synch_msg_count,
        } => vec![
            ("address", f64::from(address)),
            ("value", value as f64),
            ("setting_flags_ephemeral", f64::from(u8::from(ephemeral))),
            ("setting_flags_synch_hold", f64::from(u8::from(synch_hold))),
            ("setting_flags_synch_msg_count", f64::from(synch_msg_count)),
        ],
        M::ReportSetting {
            address,
            value,
            set_success,
            commit_success,
        } => vec![
            ("address", f64::from(address)),
            ("value", value as f64),
            ("flags_set_success", f64::from(u8::from(set_success))),
            ("flags_commit_success", f64::from(u8::from(commit_success))),
        ],
        M::CanIdError { addr_value } | M::CanIdArbitrate { addr_value } => {
            vec![("addr_value", addr_value as f64)]
        }
        M::AtomicBondSpecification {
            device_serial,
            max_supported_rate,
            current_rate,
        } => vec![
            ("device_serial", device_serial as f64),
            ("max_supported_rate", f64::from(max_supported_rate)),
            ("current_rate", f64::from(current_rate)),
        ],
        M::AtomicBondAnnouncement {
            gateway_serial,
            flags,
            rate,
        } => vec![
            ("gateway_serial", gateway_serial as f64),
            ("flags_negotiation", f64::from(flags & 1)),
            ("flags_bus_interrupt", f64::from(flags >> 4 & 1)),
            ("rate", f64::from(rate)),
        ],
        M::ClearStickyFaults | M::Ota { .. } => vec![],
    }
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan()) || close(a, b)
}

#[test]
fn typed_decoders_agree_with_an_independent_dbc_reading() {
    let mut rng = Rng(0x0DBC_0DBC_1234_0001);
    let mut checked = 0;
    for (file, device) in [
        ("canandmag.dbc", ReduxDevice::Canandmag),
        ("canandgyro.dbc", ReduxDevice::Canandgyro),
    ] {
        let Some(msgs) = dbc(file) else { return };
        for m in &msgs {
            for n in 0..32u32 {
                let mut data = rng.bytes();
                for b in &mut data[usize::from(m.dlc)..] {
                    *b = 0;
                }
                let frame = Frame::extended(m.id | (n % 63), &data[..usize::from(m.dlc)]).unwrap();
                let d = redux::decode(&frame).unwrap_or_else(|e| panic!("{file}:{}: {e}", m.name));
                assert_eq!(d.device, device);
                assert_eq!(u32::from(d.number), n % 63);
                for (field, v) in typed_fields(&d.message) {
                    let s = m.signals.iter().find(|s| s.name == field).unwrap();
                    let want = dbc_value(s, &data);
                    assert!(
                        same(v, want),
                        "{file}:{}.{field}: typed {v} vs DBC {want} ({frame})",
                        m.name
                    );
                    checked += 1;
                }
                // Re-encoding preserves every DBC signal.
                let again = d.encode().unwrap();
                let mut ad = [0u8; 8];
                ad[..again.len()].copy_from_slice(again.data());
                for s in &m.signals {
                    if s.name.contains("reserved") {
                        continue;
                    }
                    assert!(
                        same(dbc_value(s, &ad), dbc_value(s, &data)),
                        "{file}:{}.{}: re-encode",
                        m.name,
                        s.name
                    );
                }
            }
        }
    }
    let Some(rio) = dbc("roborio.dbc") else {
        return;
    };
    for _ in 0..256 {
        let data = rng.bytes();
        let f = Frame::extended(roborio::HEARTBEAT_ID, &data).unwrap();
        let hb = roborio::decode_heartbeat(&f).unwrap();
        let get = |n: &str| dbc_value(rio[0].signals.iter().find(|s| s.name == n).unwrap(), &data);
        assert_eq!(f64::from(hb.hours), get("time_hours"));
        assert_eq!(f64::from(hb.minutes), get("time_minutes"));
        assert_eq!(f64::from(hb.seconds), get("time_seconds"));
        assert_eq!(f64::from(hb.day), get("time_day"));
        assert_eq!(f64::from(hb.month), get("time_month"));
        assert_eq!(f64::from(hb.year), get("time_year"));
        assert_eq!(f64::from(hb.tournament_type), get("tournament_type"));
        assert_eq!(
            f64::from(u8::from(hb.system_watchdog)),
            get("system_watchdog")
        );
        assert_eq!(f64::from(u8::from(hb.test_mode)), get("test_mode"));
        assert_eq!(f64::from(u8::from(hb.autonomous)), get("autonomous_mode"));
        assert_eq!(f64::from(u8::from(hb.enabled)), get("enabled"));
        assert_eq!(f64::from(u8::from(hb.red_alliance)), get("red_alliance"));
        assert_eq!(f64::from(hb.replay_number), get("replay_number"));
        assert_eq!(f64::from(hb.match_number), get("match_number"));
        assert_eq!(f64::from(hb.match_time_seconds), get("match_time_seconds"));
        checked += 15;
    }
    assert!(checked > 3000, "{checked}");
}
