//! The simulator against the project's own vendor codecs (`devices::rev`, `devices::redux`,
//! `devices::describe`, each table-tested against the vendors' specs): every frame the simulated
//! robot sends decodes without error and carries the truth, and commands built with the codecs'
//! encoders are obeyed. This is what keeps the simulator and the bring-up procedures speaking
//! the same protocol.

use std::path::Path;
use std::time::Duration;

use swerve_bringup::can::{Bus, Frame};
use swerve_bringup::devices::redux::{self, ReduxMessage};
use swerve_bringup::devices::rev::{
    self, ParamValue, Parameter, ParameterWriteResult, SetpointKind, SparkMessage,
};
use swerve_bringup::devices::{DeviceKind, describe};
use swerve_bringup::sim::{
    Corner, EncoderSpec, GyroSpec, InProcessSim, Scenario, SimSpec, in_process,
};

const MS: Duration = Duration::from_millis(1);

fn send(s: &mut InProcessSim, id: u8, m: SparkMessage) {
    s.bus.send(&m.encode(id).unwrap()).unwrap();
}

fn collect(s: &mut InProcessSim, dur: Duration, every_20ms: &[(u8, SparkMessage)]) -> Vec<Frame> {
    let end = s.bus.now() + dur;
    let mut next = s.bus.now();
    let mut out = Vec::new();
    while s.bus.now() < end {
        if !every_20ms.is_empty() && s.bus.now() >= next {
            for (id, m) in every_20ms {
                send(s, *id, *m);
            }
            next += MS * 20;
        }
        let until = if every_20ms.is_empty() {
            end
        } else {
            next.min(end)
        };
        if let Some(f) = s
            .bus
            .recv(until.saturating_sub(s.bus.now()).max(MS))
            .unwrap()
        {
            out.push(f);
        }
    }
    out
}

fn spark_messages(frames: &[Frame], id: u8) -> Vec<SparkMessage> {
    frames
        .iter()
        .filter(|f| rev::is_spark_id(f.id()) && f.id() & 0x3F == u32::from(id))
        .map(|f| {
            rev::decode(f)
                .unwrap_or_else(|e| panic!("{f}: {e}"))
                .message
        })
        .collect()
}

#[test]
fn every_frame_the_robot_sends_decodes_cleanly() {
    let spec = SimSpec::seed_robot_with(
        |id| EncoderSpec::Canandmag { id },
        GyroSpec::Canandgyro { id: 0 },
    );
    let mut s = in_process(spec, &Scenario::default()).unwrap();
    for id in 1..=8 {
        send(
            &mut s,
            id,
            SparkMessage::enable_statuses(&[2, 3, 4, 5, 6, 7]),
        );
        send(&mut s, id, SparkMessage::FirmwareVersionRequest);
        send(
            &mut s,
            id,
            SparkMessage::ParameterPairRequest { first: 112 },
        );
        send(&mut s, id, SparkMessage::ParameterTypesRequest { first: 0 });
    }
    s.bus
        .send(&Frame::extended(0x000E_0000, &[0; 8]).unwrap())
        .unwrap(); // Redux enumerate
    let frames = collect(&mut s, Duration::from_millis(2500), &[]);
    assert!(frames.len() > 3000);
    let mut kinds = std::collections::BTreeSet::new();
    for f in &frames {
        let d = describe(f);
        assert!(d.error.is_none() && d.known, "{f}: {d:?}");
        if d.device.kind == DeviceKind::Spark {
            kinds.insert(d.frame.to_string());
        }
    }
    for name in [
        "STATUS_0",
        "STATUS_1",
        "STATUS_2",
        "STATUS_3",
        "STATUS_4",
        "STATUS_5",
        "STATUS_6",
        "STATUS_7",
        "UNIQUE_ID_BROADCAST",
        "LEGACY_STATUS_0",
        "SET_STATUSES_ENABLED_RESPONSE",
        "GET_FIRMWARE_VERSION",
    ] {
        assert!(kinds.iter().any(|k| k == name), "no {name} in {kinds:?}");
    }
    // Firmware 25+: LEGACY_STATUS_0 is REV's exact placeholder.
    let legacy = spark_messages(&frames, 1)
        .into_iter()
        .find_map(|m| match m {
            SparkMessage::LegacyStatus0(l) => Some(l),
            _ => None,
        })
        .unwrap();
    assert!(legacy.is_firmware_25_placeholder());
    let fw = spark_messages(&frames, 4)
        .into_iter()
        .find_map(|m| match m {
            SparkMessage::FirmwareVersion(v) => Some(v),
            _ => None,
        });
    assert_eq!(fw.unwrap().generation(), rev::FirmwareGeneration::Modern);
    let st0 = spark_messages(&frames, 4)
        .into_iter()
        .find_map(|m| match m {
            SparkMessage::Status0(st) => Some(st),
            _ => None,
        });
    let st0 = st0.unwrap();
    assert!((st0.voltage - 12.0).abs() < 0.01 && !st0.primary_heartbeat_lock);
    // Redux: enumerate answers and continuous yaw from the gyro.
    let redux: Vec<ReduxMessage> = frames
        .iter()
        .filter_map(|f| redux::decode(f).ok())
        .map(|r| r.message)
        .collect();
    assert_eq!(
        redux
            .iter()
            .filter(|m| matches!(m, ReduxMessage::Enumerate { .. }))
            .count(),
        5
    );
    assert!(redux.iter().any(|m| m.continuous_yaw() == Some(0.0)));
}

#[test]
fn parameter_writes_encoded_by_the_codec_get_rev_result_codes() {
    let mut s = in_process(SimSpec::seed_robot(), &Scenario::default()).unwrap();
    let w = |p, v| SparkMessage::write_parameter(p, v).unwrap();
    send(&mut s, 2, w(Parameter::IdleMode, ParamValue::Uint(0)));
    send(
        &mut s,
        2,
        w(Parameter::PositionConversionFactor, ParamValue::Float(0.5)),
    );
    send(&mut s, 2, w(Parameter::IdleMode, ParamValue::Uint(7)));
    send(
        &mut s,
        2,
        SparkMessage::ParameterWrite {
            parameter_id: 1,
            value: 0,
        },
    );
    send(
        &mut s,
        2,
        SparkMessage::ParameterWrite {
            parameter_id: 4,
            value: 0,
        },
    );
    send(&mut s, 2, SparkMessage::PersistParameters);
    let frames = collect(&mut s, MS * 300, &[]);
    let results: Vec<(u8, ParameterWriteResult)> = spark_messages(&frames, 2)
        .into_iter()
        .filter_map(|m| match m {
            SparkMessage::ParameterWriteResponse(r) => Some((r.parameter_id, r.result)),
            _ => None,
        })
        .collect();
    assert_eq!(
        results,
        [
            (6, ParameterWriteResult::Success),
            (112, ParameterWriteResult::Success),
            (6, ParameterWriteResult::Invalid),
            (1, ParameterWriteResult::AccessMode),
            (4, ParameterWriteResult::InvalidId),
        ]
    );
    let persisted = spark_messages(&frames, 2)
        .into_iter()
        .any(|m| m == SparkMessage::PersistParametersResponse { result: 0 });
    assert!(persisted);
}

#[test]
fn maxswerve_profile_reports_the_through_bore_in_status_5_with_factors() {
    // REV's MAXSwerve: the Through Bore on the turning SPARK's data port, read as duty cycle,
    // inverted (the profile says so), with the profile's recorded offset as the true offset.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/rev-maxswerve-example.toml");
    let profile = swerve_bringup::profile::load(&path).unwrap().profile;
    let (spec, _) = SimSpec::from_profile(&profile).unwrap();
    let corner = spec.modules[0].corner;
    let spin = spec.modules[0].spin_id;
    let offset = spec.modules[0].recorded_offset_rot.unwrap();
    let mut s = in_process(spec, &Scenario::default()).unwrap();
    send(&mut s, spin, SparkMessage::enable_statuses(&[5, 6]));
    send(
        &mut s,
        spin,
        SparkMessage::write_parameter(Parameter::DutyCycleInverted, ParamValue::Bool(true))
            .unwrap(),
    );
    let tau = std::f32::consts::TAU;
    send(
        &mut s,
        spin,
        SparkMessage::write_parameter(Parameter::DutyCyclePositionFactor, ParamValue::Float(tau))
            .unwrap(),
    );
    let frames = collect(&mut s, MS * 100, &[]);
    let truth = s.sim.lock().module_truth(corner).unwrap();
    let st5 = spark_messages(&frames, spin)
        .into_iter()
        .filter_map(|m| match m {
            SparkMessage::Status5(e) => Some(e),
            _ => None,
        })
        .next_back()
        .unwrap();
    let st6 = spark_messages(&frames, spin)
        .into_iter()
        .filter_map(|m| match m {
            SparkMessage::Status6(e) => Some(e),
            _ => None,
        })
        .next_back()
        .unwrap();
    assert!(!st6.no_signal);
    // The encoder reads clockwise (encoder_inverted): raw = offset − angle; the SPARK's
    // Duty Cycle Inverted flips it back, so position = (angle − offset) mod 1, times 2π.
    let raw = (offset - truth.angle_rad / std::f64::consts::TAU).rem_euclid(1.0);
    assert!(
        (st6.unadjusted_duty_cycle - raw).abs() < 1e-3,
        "{st6:?} vs {raw}"
    );
    let want = (1.0 - raw) * std::f64::consts::TAU;
    assert!(
        (f64::from(st5.position) - want).abs() < 1e-3,
        "{st5:?} vs {want}"
    );
}

#[test]
fn setpoints_and_heartbeat_built_by_the_codec_move_the_module() {
    let mut s = in_process(SimSpec::seed_robot(), &Scenario::default()).unwrap();
    let before = s
        .sim
        .lock()
        .module_truth(Corner::BackLeft)
        .unwrap()
        .angle_rad;
    let cmds = [
        (0, SparkMessage::secondary_heartbeat_for(&[6])),
        (6, SparkMessage::setpoint(SetpointKind::Position, -3.2)),
    ];
    collect(&mut s, MS * 1500, &cmds);
    let after = s
        .sim
        .lock()
        .module_truth(Corner::BackLeft)
        .unwrap()
        .angle_rad;
    let turned = (after - before).to_degrees();
    assert!(
        (turned + 3.2 / 12.8 * 360.0).abs() < 1.0,
        "turned {turned} deg"
    );
    // SPARK 5 was not in the heartbeat's bitfield: a setpoint alone does not move it.
    let drive_before = s
        .sim
        .lock()
        .module_truth(Corner::BackLeft)
        .unwrap()
        .distance_m;
    let cmds = [
        (0, SparkMessage::secondary_heartbeat_for(&[6])),
        (5, SparkMessage::setpoint(SetpointKind::DutyCycle, 0.5)),
    ];
    collect(&mut s, MS * 500, &cmds);
    let drive_after = s
        .sim
        .lock()
        .module_truth(Corner::BackLeft)
        .unwrap()
        .distance_m;
    assert!((drive_after - drive_before).abs() < 1e-9);
}

#[test]
fn missing_through_bore_shows_no_signal_in_status_6() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/rev-maxswerve-example.toml");
    let profile = swerve_bringup::profile::load(&path).unwrap().profile;
    let (spec, _) = SimSpec::from_profile(&profile).unwrap();
    let fl = spec.module(Corner::FrontLeft).unwrap().spin_id;
    let fr = spec.module(Corner::FrontRight).unwrap().spin_id;
    let scenario = Scenario::parse(
        "t.toml",
        "[[fault]]\nkind = \"missing\"\ndevice = \"encoder:front_left\"\n",
    )
    .unwrap();
    let mut s = in_process(spec, &scenario).unwrap();
    for id in [fl, fr] {
        send(&mut s, id, SparkMessage::enable_statuses(&[6]));
    }
    let frames = collect(&mut s, MS * 60, &[]);
    let no_signal = |id| {
        spark_messages(&frames, id)
            .into_iter()
            .filter_map(|m| match m {
                SparkMessage::Status6(st) => Some(st.no_signal),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    let (a, b) = (no_signal(fl), no_signal(fr));
    assert!(!a.is_empty() && a.iter().all(|x| *x), "FL: no PWM signal");
    assert!(!b.is_empty() && b.iter().all(|x| !*x), "FR: signal present");
}

#[test]
fn encoder_faults_reach_a_spark_attached_encoder() {
    // frozen_encoder and noisy_encoder on a MAXSwerve robot, seen in STATUS_5 of the spin SPARK.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/rev-maxswerve-example.toml");
    let profile = swerve_bringup::profile::load(&path).unwrap().profile;
    let (spec, _) = SimSpec::from_profile(&profile).unwrap();
    let fl = spec.module(Corner::FrontLeft).unwrap().spin_id;
    let br = spec.module(Corner::BackRight).unwrap().spin_id;
    let scenario = Scenario::parse(
        "t.toml",
        "[[fault]]\nkind = \"noisy_encoder\"\ndevice = \"encoder:front_left\"\nsigma_deg = 5.0\n\
         [[fault]]\nkind = \"frozen_encoder\"\ndevice = \"encoder:back_right\"\n",
    )
    .unwrap();
    let mut s = in_process(spec, &scenario).unwrap();
    for id in [fl, br] {
        send(&mut s, id, SparkMessage::enable_statuses(&[5]));
    }
    let positions = |frames: &[Frame], id| -> Vec<f64> {
        spark_messages(frames, id)
            .into_iter()
            .filter_map(|m| match m {
                SparkMessage::Status5(e) => Some(f64::from(e.position)),
                _ => None,
            })
            .collect()
    };
    let frames = collect(&mut s, MS * 1000, &[]);
    let noisy = positions(&frames, fl);
    let spread = noisy.iter().copied().fold(f64::MIN, f64::max)
        - noisy.iter().copied().fold(f64::MAX, f64::min);
    assert!(
        noisy.len() >= 49 && spread > 10.0 / 360.0,
        "FL spread {spread} rot over {} samples",
        noisy.len()
    );
    // Turn the back-right module; its (frozen) encoder does not follow.
    let before = positions(&frames, br);
    s.sim.lock().turn_module_by_hand(Corner::BackRight, 1.0);
    let after = positions(&collect(&mut s, MS * 100, &[]), br);
    assert!(
        before.len() >= 49 && after.len() >= 4,
        "STATUS_5 from BR: {} then {}",
        before.len(),
        after.len()
    );
    assert!(
        after
            .iter()
            .all(|p| p.to_bits() == before[before.len() - 1].to_bits()),
        "a frozen encoder reads its last value: {before:?} then {after:?}"
    );
}
