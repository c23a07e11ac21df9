//! Conformance of `devices::rev` with REV's machine-readable spec
//! (REV-Specs `spark-frames-2.0.0-dev.11.json`) and parameter table
//! (`SparkParameters-v0.1.2.md`), read from `../shared/reference/rev/`.
//!
//! For every frame the module defines: arbitration ID, DLC, RTR, and every signal's bit
//! position, length, type (signedness/float/bool), byte order, scale, offset and unit. Then the
//! typed decoder is checked field by field against values extracted from random payloads with
//! an independent reading of REV's JSON.

#![allow(
    clippy::too_many_lines,
    clippy::float_cmp,
    clippy::match_same_arms,
    clippy::trivially_copy_pass_by_ref
)]

mod support;

use serde_json::Value as Json;
use swerve_bringup::can::Frame;
use swerve_bringup::devices::rev::{self, Parameter, ParameterType, SparkMessage, spec};
use swerve_bringup::devices::signal::{ByteOrder, FrameSpec, SignalKind, SignalSpec};

use support::{Rng, close, reference};

fn load() -> Option<Json> {
    let path = reference("rev/spark-frames-2.0.0-dev.11.json")?;
    Some(serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap())
}

/// All JSON frames, periodic and not, by name.
fn json_frames(doc: &Json) -> Vec<(String, Json)> {
    let mut out = Vec::new();
    for section in ["periodicFrames", "nonPeriodicFrames"] {
        for (k, v) in doc[section].as_object().unwrap() {
            out.push((k.clone(), v.clone()));
        }
    }
    out
}

/// REV's big-endian `bitPosition` names the first (most significant) byte's lowest bit; our
/// tables use DBC Motorola numbering (the MSB's position). Only byte-aligned BE fields exist.
fn rev_start_in_our_numbering(pos: u64, len: u64, big_endian: bool) -> u64 {
    if big_endian {
        assert!(
            pos.is_multiple_of(8) && len.is_multiple_of(8),
            "REV big-endian signals are byte-aligned"
        );
        pos + 7
    } else {
        pos
    }
}

fn check_frame(ours: &FrameSpec, theirs: &Json, what: &str) {
    assert_eq!(
        u64::from(ours.base_id),
        theirs["arbId"].as_u64().unwrap(),
        "{what}: arbId"
    );
    assert_eq!(
        u64::from(ours.dlc),
        theirs["lengthBytes"].as_u64().unwrap(),
        "{what}: lengthBytes"
    );
    assert_eq!(
        ours.rtr,
        theirs["rtr"].as_bool().unwrap_or(false),
        "{what}: rtr"
    );
    let sigs = theirs["signals"].as_object().unwrap();
    assert_eq!(ours.signals.len(), sigs.len(), "{what}: signal count");
    for (name, s) in sigs {
        let o = ours
            .signal(name)
            .unwrap_or_else(|| panic!("{what}: signal {name} is in REV's spec but not ours"));
        let len = s["lengthBits"].as_u64().unwrap();
        let be = s["isBigEndian"].as_bool().unwrap();
        let pos = s["bitPosition"].as_u64().unwrap();
        assert_eq!(u64::from(o.len), len, "{what}.{name}: lengthBits");
        assert_eq!(
            o.order == ByteOrder::BigEndian,
            be,
            "{what}.{name}: isBigEndian"
        );
        assert_eq!(
            u64::from(o.start),
            rev_start_in_our_numbering(pos, len, be),
            "{what}.{name}: bitPosition"
        );
        let kind = match s["type"].as_str().unwrap() {
            "uint" => SignalKind::Uint,
            "int" => SignalKind::Int,
            "float" => SignalKind::Float,
            "boolean" => SignalKind::Bool,
            t => panic!("{what}.{name}: unknown type {t}"),
        };
        assert_eq!(o.kind, kind, "{what}.{name}: type");
        let scale = s["decodeScaleFactor"].as_f64().unwrap();
        assert!(
            close(o.scale, scale),
            "{what}.{name}: scale {} vs REV {scale}",
            o.scale
        );
        assert!(
            close(o.offset, s["offset"].as_f64().unwrap()),
            "{what}.{name}: offset"
        );
        assert_eq!(
            o.unit,
            s["unit"].as_str().unwrap_or(""),
            "{what}.{name}: unit"
        );
    }
}

fn ranged_spec(name: &str) -> Option<FrameSpec> {
    let num = |s: &str| s.parse::<u8>().ok();
    if let Some(rest) = name.strip_prefix("READ_PARAMETER_") {
        let (a, b) = rest.split_once("_AND_")?;
        assert_eq!(num(b)?, num(a)? + 1);
        return Some(spec::read_parameter_pair(num(a)?));
    }
    if let Some(rest) = name.strip_prefix("WRITE_PARAMETER_") {
        let (a, b) = rest.split_once("_AND_")?;
        assert_eq!(num(b)?, num(a)? + 1);
        return Some(spec::write_parameter_pair(num(a)?));
    }
    if let Some(rest) = name.strip_prefix("GET_PARAMETER_") {
        let (a, rest) = rest.split_once("_TO_")?;
        let b = rest.strip_suffix("_TYPES")?;
        assert_eq!(num(b)?, num(a)? + 15);
        return Some(spec::get_parameter_types(num(a)?));
    }
    None
}

#[test]
fn every_defined_frame_matches_revs_json_and_every_json_frame_is_defined() {
    let Some(doc) = load() else { return };
    assert_eq!(doc["framesVersion"], "2.0.0-dev.11");
    assert_eq!(
        doc["deviceInfo"]["deviceTypeNumber"],
        u64::from(spec::DEVICE_TYPE)
    );
    assert_eq!(
        doc["deviceInfo"]["manufacturerNumber"],
        u64::from(spec::MANUFACTURER)
    );
    let frames = json_frames(&doc);
    let mut checked = 0;
    for (name, theirs) in &frames {
        if let Some(ours) = spec::FIXED_FRAMES.iter().find(|f| f.name == name) {
            check_frame(ours, theirs, name);
        } else if let Some(ours) = ranged_spec(name) {
            check_frame(&ours, theirs, name);
        } else {
            panic!("REV frame {name} is not defined in devices::rev::spec");
        }
        checked += 1;
    }
    for ours in spec::FIXED_FRAMES {
        assert!(
            frames.iter().any(|(n, _)| n == ours.name),
            "{} is not in REV's JSON",
            ours.name
        );
    }
    // 55 fixed frames + 128 reads + 128 writes + 16 type queries.
    assert_eq!(checked, spec::FIXED_FRAMES.len() + 128 + 128 + 16);
}

/// Independent extraction of a JSON signal's physical value from a payload.
fn json_value(s: &Json, data: &[u8; 8]) -> f64 {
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

/// The typed fields of a decoded message, keyed by REV's signal names (written from the
/// JSON's names, independently of the module's tables).
fn typed_fields(m: &SparkMessage) -> Vec<(&'static str, f64)> {
    use SparkMessage as M;
    let b = |x: bool| f64::from(u8::from(x));
    match *m {
        M::Status0(s) => vec![
            ("APPLIED_OUTPUT", s.applied_output),
            ("VOLTAGE", s.voltage),
            ("CURRENT", s.current),
            ("MOTOR_TEMPERATURE", f64::from(s.motor_temperature)),
            (
                "HARD_FORWARD_LIMIT_REACHED",
                b(s.hard_forward_limit_reached),
            ),
            (
                "HARD_REVERSE_LIMIT_REACHED",
                b(s.hard_reverse_limit_reached),
            ),
            (
                "SOFT_FORWARD_LIMIT_REACHED",
                b(s.soft_forward_limit_reached),
            ),
            (
                "SOFT_REVERSE_LIMIT_REACHED",
                b(s.soft_reverse_limit_reached),
            ),
            ("INVERTED", b(s.inverted)),
            ("PRIMARY_HEARTBEAT_LOCK", b(s.primary_heartbeat_lock)),
        ],
        M::Status1(s) => {
            let names = [
                ("OTHER_FAULT", s.faults, 0),
                ("MOTOR_TYPE_FAULT", s.faults, 1),
                ("SENSOR_FAULT", s.faults, 2),
                ("CAN_FAULT", s.faults, 3),
                ("TEMPERATURE_FAULT", s.faults, 4),
                ("DRV_FAULT", s.faults, 5),
                ("ESC_EEPROM_FAULT", s.faults, 6),
                ("FIRMWARE_FAULT", s.faults, 7),
                ("BROWNOUT_WARNING", s.warnings, 0),
                ("OVERCURRENT_WARNING", s.warnings, 1),
                ("ESC_EEPROM_WARNING", s.warnings, 2),
                ("EXT_EEPROM_WARNING", s.warnings, 3),
                ("SENSOR_WARNING", s.warnings, 4),
                ("STALL_WARNING", s.warnings, 5),
                ("HAS_RESET_WARNING", s.warnings, 6),
                ("OTHER_WARNING", s.warnings, 7),
                ("OTHER_STICKY_FAULT", s.sticky_faults, 0),
                ("MOTOR_TYPE_STICKY_FAULT", s.sticky_faults, 1),
                ("SENSOR_STICKY_FAULT", s.sticky_faults, 2),
                ("CAN_STICKY_FAULT", s.sticky_faults, 3),
                ("TEMPERATURE_STICKY_FAULT", s.sticky_faults, 4),
                ("DRV_STICKY_FAULT", s.sticky_faults, 5),
                ("ESC_EEPROM_STICKY_FAULT", s.sticky_faults, 6),
                ("FIRMWARE_STICKY_FAULT", s.sticky_faults, 7),
                ("BROWNOUT_STICKY_WARNING", s.sticky_warnings, 0),
                ("OVERCURRENT_STICKY_WARNING", s.sticky_warnings, 1),
                ("ESC_EEPROM_STICKY_WARNING", s.sticky_warnings, 2),
                ("EXT_EEPROM_STICKY_WARNING", s.sticky_warnings, 3),
                ("SENSOR_STICKY_WARNING", s.sticky_warnings, 4),
                ("STALL_STICKY_WARNING", s.sticky_warnings, 5),
                ("HAS_RESET_STICKY_WARNING", s.sticky_warnings, 6),
                ("OTHER_STICKY_WARNING", s.sticky_warnings, 7),
            ];
            let mut v: Vec<_> = names
                .iter()
                .map(|&(n, byte, bit)| (n, b(byte >> bit & 1 != 0)))
                .collect();
            v.push(("IS_FOLLOWER", b(s.is_follower)));
            v
        }
        M::Status2(e) => vec![
            ("PRIMARY_ENCODER_VELOCITY", f64::from(e.velocity)),
            ("PRIMARY_ENCODER_POSITION", f64::from(e.position)),
        ],
        M::Status3(s) => vec![
            ("ANALOG_VOLTAGE", s.analog_voltage),
            ("ANALOG_VELOCITY", s.analog_velocity),
            ("ANALOG_POSITION", f64::from(s.analog_position)),
        ],
        M::Status4(e) => vec![
            ("EXTERNAL_OR_ALT_ENCODER_VELOCITY", f64::from(e.velocity)),
            ("EXTERNAL_OR_ALT_ENCODER_POSITION", f64::from(e.position)),
        ],
        M::Status5(e) => vec![
            ("DUTY_CYCLE_ENCODER_VELOCITY", f64::from(e.velocity)),
            ("DUTY_CYCLE_ENCODER_POSITION", f64::from(e.position)),
        ],
        M::Status6(s) => vec![
            ("UNADJUSTED_DUTY_CYCLE", s.unadjusted_duty_cycle),
            ("DUTY_CYCLE_PERIOD", f64::from(s.period_us)),
            ("DUTY_CYCLE_NO_SIGNAL", b(s.no_signal)),
        ],
        M::Status7 { i_accumulation } => vec![("I_ACCUMULATION", f64::from(i_accumulation))],
        M::UniqueIdBroadcast { unique_id } => vec![("UNIQUE_ID", f64::from(unique_id))],
        M::LegacyStatus0(s) => vec![
            ("APPLIED_OUTPUT", f64::from(s.applied_output)),
            (
                "FAULTS_AND_STICKY_FAULTS",
                f64::from(s.faults_and_sticky_faults),
            ),
            ("OTHER_SIGNALS", f64::from(s.other_signals)),
        ],
        M::Setpoint(s) => vec![
            ("SETPOINT", f64::from(s.value)),
            ("ARBITRARY_FEEDFORWARD", s.arbitrary_feedforward),
            ("PID_SLOT", f64::from(s.pid_slot)),
            (
                "ARBITRARY_FEEDFORWARD_UNITS",
                f64::from(s.feedforward_units as u8),
            ),
        ],
        M::SetStatusesEnabled { mask, enabled } => {
            vec![
                ("MASK", f64::from(mask)),
                ("ENABLED_BITFIELD", f64::from(enabled)),
            ]
        }
        M::SetStatusesEnabledResponse {
            result,
            mask,
            enabled,
        } => vec![
            ("RESULT_CODE", f64::from(result)),
            ("SPECIFIED_MASK", f64::from(mask)),
            ("ENABLED_BITFIELD", f64::from(enabled)),
        ],
        M::PersistParametersResponse { result }
        | M::ResetSafeParametersResponse { result }
        | M::CompleteFactoryResetResponse { result } => vec![("RESULT_CODE", f64::from(result))],
        M::StartFollowerModeResponse { status } => vec![("STATUS", f64::from(status))],
        M::IdentifyUniqueSpark { unique_id } => vec![("UNIQUE_ID", f64::from(unique_id))],
        M::SetCanId { unique_id, can_id } => {
            vec![
                ("UNIQUE_ID", f64::from(unique_id)),
                ("CAN_ID", f64::from(can_id)),
            ]
        }
        M::FirmwareVersion(v) => vec![
            ("MAJOR", f64::from(v.major)),
            ("MINOR", f64::from(v.minor)),
            ("BUILD", f64::from(v.build)),
            ("DEBUG_BUILD", f64::from(v.debug_build)),
            ("HW_REV", f64::from(v.hw_rev)),
        ],
        M::SwdlData { data } => vec![("DATA", data as f64)],
        M::SwdlChecksum { checksum } => vec![("CHECKSUM", checksum as f64)],
        M::SetPosition { target, value } => {
            let name = if target == rev::PositionTarget::IAccumulation {
                "I_ACCUMULATION"
            } else {
                "POSITION"
            };
            vec![(name, f64::from(value)), ("DATA_TYPE", 3.0)]
        }
        M::SecondaryHeartbeat { enabled_sparks } => {
            vec![("ENABLED_SPARKS_BITFIELD", enabled_sparks as f64)]
        }
        M::Temperatures(t) => vec![
            ("MOTOR_TEMPERATURE", f64::from(t.motor)),
            ("MICROCONTROLLER_TEMPERATURE", f64::from(t.microcontroller)),
            ("FET_TEMPERATURE", f64::from(t.fet)),
            ("MOTOR_TEMPERATURE_2", f64::from(t.motor_2)),
            ("DOCK_TEMPERATURE", f64::from(t.dock)),
            ("VALID_TEMPERATURES_BITMASK", f64::from(t.valid_mask)),
        ],
        M::MotorInterface {
            interface,
            primary_sensor_type,
        } => vec![
            ("MOTOR_INTERFACE", f64::from(interface)),
            ("PRIMARY_SENSOR_TYPE", f64::from(primary_sensor_type)),
        ],
        M::ParameterTypes { types, .. } => {
            const NAMES: [&str; 16] = [
                "TYPE_0", "TYPE_1", "TYPE_2", "TYPE_3", "TYPE_4", "TYPE_5", "TYPE_6", "TYPE_7",
                "TYPE_8", "TYPE_9", "TYPE_10", "TYPE_11", "TYPE_12", "TYPE_13", "TYPE_14",
                "TYPE_15",
            ];
            NAMES
                .iter()
                .zip(types)
                .map(|(n, t)| (*n, f64::from(t)))
                .collect()
        }
        M::ParameterWrite {
            parameter_id,
            value,
        } => {
            vec![
                ("PARAMETER_ID", f64::from(parameter_id)),
                ("VALUE", f64::from(value)),
            ]
        }
        M::ParameterWriteResponse(r) => vec![
            ("PARAMETER_ID", f64::from(r.parameter_id)),
            ("PARAMETER_TYPE", f64::from(r.parameter_type)),
            ("VALUE", f64::from(r.value)),
            ("RESULT_CODE", f64::from(r.result.code())),
        ],
        M::ParameterPair { values, .. } | M::ParameterPairWrite { values, .. } => vec![
            ("FIRST_PARAMETER_VALUE", f64::from(values[0])),
            ("SECOND_PARAMETER_VALUE", f64::from(values[1])),
        ],
        _ => vec![],
    }
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

#[test]
fn typed_decoder_agrees_with_an_independent_reading_of_the_json() {
    let Some(doc) = load() else { return };
    let mut rng = Rng(0x5EED_1234_ABCD_0001);
    let mut fields_checked = 0usize;
    let mut reencoded = 0usize;
    for (name, theirs) in json_frames(&doc) {
        let base = theirs["arbId"].as_u64().unwrap() as u32;
        let dlc = theirs["lengthBytes"].as_u64().unwrap() as usize;
        let sigs = theirs["signals"].as_object().unwrap().clone();
        for round in 0..64 {
            let mut data = rng.bytes();
            // Fixed-value fields (magic numbers, DATA_TYPE) must hold REV's value.
            for (sn, s) in &sigs {
                let min = s["encodedMin"].as_u64();
                if let Some(min) =
                    min.filter(|m| Some(*m) == s["encodedMax"].as_u64() && sn != "APPLIED_OUTPUT")
                {
                    let pos = s["bitPosition"].as_u64().unwrap() as u32;
                    let len = s["lengthBits"].as_u64().unwrap() as u32;
                    let mask = ((1u64 << len) - 1) << pos;
                    let le = (u64::from_le_bytes(data) & !mask) | (min << pos);
                    data = le.to_le_bytes();
                }
            }
            for b in &mut data[dlc..] {
                *b = 0;
            }
            let device = (round % 63) as u32;
            let frame = Frame::extended(base | device, &data[..dlc]).unwrap();
            let decoded = rev::decode(&frame).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(u32::from(decoded.device), device, "{name}: device number");
            for (field, value) in typed_fields(&decoded.message) {
                let s = &sigs[field];
                let want = json_value(s, &data);
                assert!(
                    same(value, want),
                    "{name}.{field}: typed {value} vs REV layout {want} ({frame})"
                );
                fields_checked += 1;
            }
            // The typed message re-encodes to the same bytes in every specified field.
            if let Ok(again) = decoded.encode() {
                reencoded += 1;
                let again_data: [u8; 8] = {
                    let mut b = [0u8; 8];
                    b[..again.len()].copy_from_slice(again.data());
                    b
                };
                for (field, _) in typed_fields(&decoded.message) {
                    let s = &sigs[field];
                    assert!(
                        same(json_value(s, &again_data), json_value(s, &data)),
                        "{name}.{field}: re-encode"
                    );
                }
            }
        }
    }
    assert!(fields_checked > 10_000, "checked {fields_checked}");
    // Random payloads may hold values an encoder refuses (a duty cycle above 1, say), but most
    // frames must re-encode, or the re-encode check above checked nothing.
    assert!(reencoded > 2_000, "re-encoded {reencoded} frames");
}

#[test]
fn table_extraction_agrees_with_the_json_on_random_payloads() {
    let Some(doc) = load() else { return };
    let mut rng = Rng(0xC0FF_EE00_1234_5678);
    for (name, theirs) in json_frames(&doc) {
        let ours = spec::FIXED_FRAMES
            .iter()
            .copied()
            .find(|f| f.name == name)
            .or_else(|| ranged_spec(&name))
            .unwrap();
        for _ in 0..32 {
            let data = rng.bytes();
            let p = swerve_bringup::devices::signal::Payload::new(&data);
            for (sn, s) in theirs["signals"].as_object().unwrap() {
                let o: &SignalSpec = ours.signal(sn).unwrap();
                assert!(same(o.physical(&p), json_value(s, &data)), "{name}.{sn}");
            }
        }
    }
}

/// Parses REV's parameter table rows: `| Name | ID | Type | Mode | Default | Description |`.
fn parameter_rows() -> Option<Vec<(String, u8, String, String)>> {
    let path = reference("rev/SparkParameters-v0.1.2.md")?;
    let text = std::fs::read_to_string(path).unwrap();
    let mut rows = Vec::new();
    for line in text.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 6 {
            continue;
        }
        let Ok(id) = cells[2].parse::<u8>() else {
            continue;
        };
        rows.push((
            cells[1].to_owned(),
            id,
            cells[3].to_owned(),
            cells[4].to_owned(),
        ));
    }
    Some(rows)
}

#[test]
fn parameters_match_revs_table() {
    let Some(rows) = parameter_rows() else { return };
    assert!(rows.len() > 190, "parsed {} rows", rows.len());
    for p in Parameter::ALL {
        let (name, _, ty, mode) = rows
            .iter()
            .find(|r| r.1 == p.id())
            .unwrap_or_else(|| panic!("parameter {} not in REV's table", p.id()));
        assert_eq!(p.name(), name, "parameter {}: name", p.id());
        let want = match ty.as_str() {
            "UINT32" => ParameterType::Uint,
            "INT32" => ParameterType::Int,
            "FLOAT" => ParameterType::Float,
            "BOOL" => ParameterType::Bool,
            t => panic!("parameter {}: type {t}", p.id()),
        };
        assert_eq!(p.param_type(), want, "{name}: type");
        let writable = mode == "RW";
        assert_eq!(
            p.access() == rev::Access::ReadWrite,
            writable,
            "{name}: mode {mode}"
        );
    }
}

#[test]
fn worked_frames_from_the_protocol_notes_decode() {
    // PROTOCOLS.md §2.6, read back through the public decoder.
    let f = Frame::extended(0x0205_0081, &[0xCD, 0xCC, 0xCC, 0x3D, 0, 0, 0, 0]).unwrap();
    let SparkMessage::Setpoint(s) = rev::decode(&f).unwrap().message else {
        panic!()
    };
    assert_eq!(s.kind, rev::SetpointKind::DutyCycle);
    assert!((s.value - 0.1).abs() < 1e-7);
}

#[test]
fn missing_reference_data_skips_here_and_fails_under_ci() {
    let r = std::panic::catch_unwind(|| reference("no/such/reference.json"));
    if std::env::var_os("CI").is_some() {
        assert!(
            r.is_err(),
            "under CI a missing reference must fail the test"
        );
    } else {
        assert_eq!(r.ok(), Some(None));
    }
}
