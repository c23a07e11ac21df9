//! Worked frames from PROTOCOLS.md §2.6 (device 1, firmware 25+) and decode-error cases.

use super::*;

/// Parses `cansend` notation (`02050081#CDCC…`, `02052601#R8`) for test vectors.
pub(crate) fn cansend(s: &str) -> Frame {
    let (id, data) = s.split_once('#').expect("ID#DATA");
    let id = u32::from_str_radix(id, 16).expect("hex ID");
    if let Some(len) = data.strip_prefix('R') {
        return Frame::remote(id, len.parse().unwrap_or(0)).unwrap();
    }
    let bytes: Vec<u8> = (0..data.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&data[i..i + 2], 16).unwrap())
        .collect();
    Frame::extended(id, &bytes).unwrap()
}

fn enc(m: SparkMessage, dev: u8) -> String {
    m.encode(dev).unwrap().to_string()
}

#[test]
fn setpoints_match_the_worked_frames() {
    assert_eq!(
        enc(SparkMessage::setpoint(SetpointKind::DutyCycle, 0.1), 1),
        "02050081#CDCCCC3D00000000"
    );
    assert_eq!(
        enc(SparkMessage::setpoint(SetpointKind::Velocity, 1000.0), 1),
        "02050001#00007A4400000000"
    );
    assert_eq!(
        enc(SparkMessage::setpoint(SetpointKind::Position, 0.25), 1),
        "02050101#0000803E00000000"
    );
    assert_eq!(
        enc(SparkMessage::setpoint(SetpointKind::Voltage, 3.0), 1),
        "02050141#0000404000000000"
    );
}

#[test]
fn commands_match_the_worked_frames() {
    assert_eq!(enc(SparkMessage::Identify, 1), "02051DC1#");
    assert_eq!(
        enc(SparkMessage::enable_statuses(&[2, 5]), 1),
        "02050401#24002400"
    );
    let brake = SparkMessage::write_parameter(Parameter::IdleMode, IdleMode::Brake.into()).unwrap();
    assert_eq!(enc(brake, 1), "02053801#0601000000");
    assert_eq!(enc(SparkMessage::PersistParameters, 1), "0205FFC1#A33A");
    assert_eq!(
        enc(SparkMessage::secondary_heartbeat_for(&[1]), 0),
        "02052C80#0200000000000000"
    );
    assert_eq!(
        enc(
            SparkMessage::SecondaryHeartbeat {
                enabled_sparks: u64::MAX
            },
            0
        ),
        "02052C80#FFFFFFFFFFFFFFFF"
    );
    assert_eq!(enc(SparkMessage::FirmwareVersionRequest, 1), "02052601#R8");
    assert_eq!(
        enc(SparkMessage::ParameterPairRequest { first: 0 }, 1),
        "02053C01#R8"
    );
    assert_eq!(enc(SparkMessage::ClearFaults, 2), "02051B82#");
    assert_eq!(
        enc(
            SparkMessage::SetPosition {
                target: PositionTarget::PrimaryEncoder,
                value: 0.0
            },
            1
        ),
        "02052801#0000000003"
    );
    assert_eq!(
        enc(
            SparkMessage::SetPosition {
                target: PositionTarget::DutyCycle,
                value: 0.0
            },
            1
        ),
        "02052941#0000000003"
    );
}

#[test]
fn parameter_write_response_decodes_with_result() {
    let f = decode(&cansend("02053841#06020100000000")).unwrap();
    assert_eq!(f.device, 1);
    let SparkMessage::ParameterWriteResponse(r) = f.message else {
        panic!("{f:?}")
    };
    assert_eq!(r.parameter_id, 6);
    assert_eq!(r.result, ParameterWriteResult::Success);
    assert_eq!(r.typed_value(), Some(ParamValue::Uint(1)));
    let f = decode(&cansend("02053841#9D030000000003")).unwrap();
    let SparkMessage::ParameterWriteResponse(r) = f.message else {
        panic!()
    };
    assert_eq!(r.result, ParameterWriteResult::AccessMode);
}

#[test]
fn responses_decode() {
    assert_eq!(
        decode(&cansend("02050501#00")).unwrap().message,
        SparkMessage::PersistParametersResponse { result: 0 }
    );
    assert_eq!(
        decode(&cansend("02050441#0024002600")).unwrap().message,
        SparkMessage::SetStatusesEnabledResponse {
            result: 0,
            mask: 0x24,
            enabled: 0x26
        }
    );
}

// PROTOCOLS.md §2.6: applied = i16/32442, Vbus = raw × 30/4095, I = raw × 150/4095.
#[test]
fn status_0_decodes_with_revs_scales() {
    let applied: u64 = 16221; // 0.5
    let volts: u64 = 1638; // 12.0 V
    let amps: u64 = 273; // 10.0 A
    let raw = applied | volts << 16 | amps << 28 | 41 << 40 | 1 << 52 | 1 << 53;
    let f = Frame::extended(0x0205_B802, &raw.to_le_bytes()).unwrap();
    let SparkFrame {
        device,
        message: SparkMessage::Status0(s),
    } = decode(&f).unwrap()
    else {
        panic!()
    };
    assert_eq!(device, 2);
    assert!(
        (s.applied_output - 0.5).abs() < 1e-4,
        "{}",
        s.applied_output
    );
    assert!((s.voltage - 12.0).abs() < 0.01, "{}", s.voltage);
    assert!((s.current - 10.0).abs() < 0.02, "{}", s.current);
    assert_eq!(s.motor_temperature, 41);
    assert!(s.inverted && s.primary_heartbeat_lock && !s.hard_forward_limit_reached);
}

#[test]
fn status_1_flags_by_name() {
    // CAN fault, stall warning, sticky brownout warning, follower.
    let f = cansend("0205B841#0800200000010100");
    let SparkMessage::Status1(s) = decode(&f).unwrap().message else {
        panic!()
    };
    assert_eq!(
        flag_names(s.faults, &FAULT_NAMES).collect::<Vec<_>>(),
        ["CAN"]
    );
    assert_eq!(
        flag_names(s.warnings, &WARNING_NAMES).collect::<Vec<_>>(),
        ["stall"]
    );
    assert_eq!(
        flag_names(s.sticky_warnings, &WARNING_NAMES).collect::<Vec<_>>(),
        ["brownout"]
    );
    assert!(s.is_follower);
}

#[test]
fn status_5_is_two_floats() {
    let mut d = 120.0f32.to_le_bytes().to_vec();
    d.extend(0.75f32.to_le_bytes());
    let f = Frame::extended(0x0205_B941, &d).unwrap();
    assert_eq!(
        decode(&f).unwrap().message,
        SparkMessage::Status5(EncoderStatus {
            velocity: 120.0,
            position: 0.75
        })
    );
}

#[test]
fn firmware_version_build_is_big_endian() {
    let f = decode(&cansend("02052601#19000102000100FF")).unwrap();
    let SparkMessage::FirmwareVersion(v) = f.message else {
        panic!()
    };
    assert_eq!((v.major, v.minor, v.build, v.hw_rev), (25, 0, 0x0102, 1));
    assert_eq!(v.to_string(), "25.0.258");
    assert_eq!(v.generation(), FirmwareGeneration::Modern);
    assert_eq!(
        decode(&cansend("02052601#R")).unwrap().message,
        SparkMessage::FirmwareVersionRequest
    );
    assert_eq!(
        decode(&cansend("02052601#")).unwrap().message,
        SparkMessage::FirmwareVersionRequest
    );
}

#[test]
fn ranged_parameter_frames_carry_their_first_parameter() {
    // READ_PARAMETER_154_AND_155: api 0x0F0 + 77 = 0x13D.
    let id = spec::base_id(0x13D) | 3;
    let f = Frame::remote(id, 8).unwrap();
    assert_eq!(
        decode(&f).unwrap().message,
        SparkMessage::ParameterPairRequest { first: 154 }
    );
    let m = SparkMessage::ParameterPair {
        first: 154,
        values: [1, 2],
    };
    assert_eq!(decode(&m.encode(3).unwrap()).unwrap().message, m);
    let m = SparkMessage::ParameterTypes {
        first: 240,
        types: [4; 16],
    };
    assert_eq!(m.encode(3).unwrap().id(), spec::base_id(0x0DF) | 3);
    assert!(
        SparkMessage::ParameterPair {
            first: 3,
            values: [0, 0]
        }
        .encode(1)
        .is_err()
    );
}

#[test]
fn errors_name_the_frame_and_the_problem() {
    let e = decode(&cansend("0205B801#0011")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "frame 0205B801#0011 (STATUS_0): expected 8 data bytes (DLC 8), got 2"
    );
    let e = decode(&cansend("0205FFC1#0000")).unwrap_err();
    assert!(
        e.to_string().contains("MAGIC_NUMBER: must be 15011, got 0"),
        "{e}"
    );
    let e = decode(&cansend("0205B801#R8")).unwrap_err();
    assert_eq!(e.problem, DecodeProblem::UnexpectedRemote);
    let e = decode(&cansend("02040001#00")).unwrap_err();
    assert!(e.to_string().contains("not a REV SPARK frame"), "{e}");
    let e = decode(&cansend("02052801#0000000001")).unwrap_err();
    assert!(e.to_string().contains("DATA_TYPE"), "{e}");
    let e = decode(&cansend("020537C1#R8")).map(|f| f.message);
    assert_eq!(e, Ok(SparkMessage::ParameterTypesRequest { first: 240 }));
    let e = decode(&Frame::extended(spec::base_id(0x2F5) | 1, &[]).unwrap()).unwrap_err();
    assert_eq!(e.problem, DecodeProblem::UnknownApi { api: 0x2F5 });
}

#[test]
fn encode_refuses_unsafe_values() {
    assert!(
        SparkMessage::setpoint(SetpointKind::DutyCycle, f32::NAN)
            .encode(1)
            .is_err()
    );
    assert!(
        SparkMessage::setpoint(SetpointKind::DutyCycle, 0.0)
            .encode(64)
            .is_err()
    );
    let mut s = Setpoint::new(SetpointKind::Velocity, 1.0);
    s.pid_slot = 4;
    assert!(SparkMessage::Setpoint(s).encode(1).is_err());
    s.pid_slot = 0;
    s.arbitrary_feedforward = 40.0;
    assert!(SparkMessage::Setpoint(s).encode(1).is_err());
}

#[test]
fn legacy_frames_are_recognised_not_decoded() {
    let m = decode(&cansend("02051841#0011223344556677"))
        .unwrap()
        .message;
    assert_eq!(
        m,
        SparkMessage::Legacy(LegacyFrame {
            api: 0x061,
            name: "LEGACY_STATUS_1"
        })
    );
    assert_eq!(m.firmware_hint(), Some(FirmwareGeneration::Legacy));
    // Firmware 25+'s placeholder LEGACY_STATUS_0 says nothing about the generation.
    let m = decode(&cansend("02051801#0000FFFFFFFF0000"))
        .unwrap()
        .message;
    assert_eq!(m.firmware_hint(), None);
    let m = decode(&cansend("02051801#CD00000000000000"))
        .unwrap()
        .message;
    assert_eq!(m.firmware_hint(), Some(FirmwareGeneration::Legacy));
    let m = decode(&cansend("0205C0C1#")).unwrap();
    assert_eq!(m.message.name(), "LEGACY_PARAMETER");
    assert_eq!(
        decode(&cansend("02051D81#")).unwrap().message.name(),
        "LEGACY_IDENTIFY"
    );
}

#[test]
fn summaries_name_parameters_and_faults() {
    let w =
        SparkMessage::write_parameter(Parameter::DutyCycleOffset, ParamValue::Float(0.25)).unwrap();
    assert_eq!(w.summary().as_deref(), Some("Duty Cycle Offset = 0.25"));
    let r = decode(&cansend("02053841#9D030000000003")).unwrap().message;
    assert_eq!(
        r.summary().as_deref(),
        Some("Device Minor Version = 0: access mode (read-only parameter)")
    );
    let s = decode(&cansend("0205B841#0800200000010100"))
        .unwrap()
        .message;
    assert_eq!(
        s.summary().as_deref(),
        Some("faults: CAN; warnings: stall; sticky warnings: brownout")
    );
    let p = SparkMessage::ParameterPair {
        first: 0,
        values: [3, 1],
    };
    assert_eq!(p.summary().as_deref(), Some("CAN ID = 3, Input Mode = 1"));
}

#[test]
fn parameter_reads_pick_the_right_half() {
    let req = SparkMessage::read_parameter(Parameter::DutyCycleOffset);
    assert_eq!(req, SparkMessage::ParameterPairRequest { first: 154 });
    // 0x0F0 + 77 = 0x13D, device 4.
    assert_eq!(req.encode(4).unwrap().id(), 0x0205_4F44);
    let reply = SparkMessage::ParameterPair {
        first: 154,
        values: [0.5f32.to_bits(), 7],
    };
    assert_eq!(
        reply.parameter_value(Parameter::DutyCycleOffset),
        Some(ParamValue::Float(0.5))
    );
    assert_eq!(
        reply.parameter_value(Parameter::ProductId),
        Some(ParamValue::Uint(7))
    );
    assert_eq!(reply.parameter_value(Parameter::CanId), None);
}

/// The setpoint encoder's limits, at their edges (REV-Specs SETPOINT: duty cycle −1…1, the
/// arbitrary feedforward ±32, PID slot 0–3): what is allowed is encoded exactly, one step past
/// is refused.
#[test]
fn setpoint_limits_hold_at_their_edges() {
    for v in [-1.0f32, 1.0] {
        let f = SparkMessage::setpoint(SetpointKind::DutyCycle, v)
            .encode(8)
            .unwrap();
        assert_eq!(&f.data()[..4], &v.to_le_bytes());
    }
    for v in [1.000_001f32, -1.000_001, f32::INFINITY, f32::NEG_INFINITY] {
        assert!(
            SparkMessage::setpoint(SetpointKind::DutyCycle, v)
                .encode(8)
                .is_err(),
            "{v}"
        );
    }
    // Velocity and position setpoints have no such bound (rpm, rotations), only finiteness.
    assert!(
        SparkMessage::setpoint(SetpointKind::Velocity, 5000.0)
            .encode(8)
            .is_ok()
    );
    assert!(
        SparkMessage::setpoint(SetpointKind::Position, f32::INFINITY)
            .encode(8)
            .is_err()
    );
    let mut s = Setpoint::new(SetpointKind::Velocity, 1.0);
    // The limit itself, and a hair above it (1e-9: rounding in the caller's arithmetic).
    for ff in [
        MAX_ARBITRARY_FEEDFORWARD,
        -MAX_ARBITRARY_FEEDFORWARD,
        MAX_ARBITRARY_FEEDFORWARD + 1e-9,
    ] {
        s.arbitrary_feedforward = ff;
        let back = decode(&SparkMessage::Setpoint(s).encode(8).unwrap()).unwrap();
        let SparkMessage::Setpoint(got) = back.message else {
            panic!("{back:?}")
        };
        assert!((got.arbitrary_feedforward - ff).abs() < 1e-3, "{got:?}");
    }
    for ff in [
        MAX_ARBITRARY_FEEDFORWARD + 0.01,
        -MAX_ARBITRARY_FEEDFORWARD - 0.01,
        f64::NAN,
    ] {
        s.arbitrary_feedforward = ff;
        assert!(SparkMessage::Setpoint(s).encode(8).is_err(), "{ff}");
    }
    s.arbitrary_feedforward = 1.5;
    s.pid_slot = 3;
    s.feedforward_units = FeedforwardUnits::DutyCycle;
    let back = decode(&SparkMessage::Setpoint(s).encode(8).unwrap()).unwrap();
    assert_eq!(back.device, 8);
    let SparkMessage::Setpoint(got) = back.message else {
        panic!("{back:?}")
    };
    assert_eq!(
        (got.kind, got.value, got.pid_slot, got.feedforward_units),
        (s.kind, s.value, 3, FeedforwardUnits::DutyCycle),
        "every field round-trips"
    );
    assert!((got.arbitrary_feedforward - 1.5).abs() < 1e-3, "{got:?}");
}

/// `SECONDARY_HEARTBEAT`: bit n enables the SPARK with CAN ID n (REV-Specs), IDs above 63 do
/// not exist and are left out; an empty list enables nothing.
#[test]
fn the_heartbeat_mask_has_one_bit_per_listed_can_id() {
    let mask = |ids: &[u8]| match SparkMessage::secondary_heartbeat_for(ids) {
        SparkMessage::SecondaryHeartbeat { enabled_sparks } => enabled_sparks,
        m => panic!("{m:?}"),
    };
    assert_eq!(mask(&[]), 0);
    assert_eq!(mask(&[0]), 1);
    assert_eq!(mask(&[63]), 1 << 63);
    assert_eq!(mask(&[3, 3, 5]), (1 << 3) | (1 << 5));
    assert_eq!(mask(&[2, 64, 200]), 1 << 2);
    assert_eq!(
        enc(SparkMessage::secondary_heartbeat_for(&[1, 8, 62]), 0),
        "02052C80#0201000000000040"
    );
}
