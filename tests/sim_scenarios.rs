//! Every scenario fault, observed the way the tool would: through the bus (and, for CTRE
//! CANcoders, whose frames are not public, through the in-process `CancoderBackend`). The
//! simulated robot runs in-process on a manual clock, so nothing here sleeps.
#![allow(clippy::float_cmp)]

mod support;

use std::path::PathBuf;
use std::time::Duration;

use swerve_bringup::can::{Bus, Frame};
use swerve_bringup::devices::ctre_phoenix::CancoderBackend;
use swerve_bringup::sim::encoder::decode_canandmag_position;
use swerve_bringup::sim::gyro::decode_yaw;
use swerve_bringup::sim::spark::{SECONDARY_HEARTBEAT_ID, api, arb_id};
use swerve_bringup::sim::{
    Corner, EncoderSpec, GyroSpec, InProcessSim, Scenario, SimSpec, in_process,
};

const MS: Duration = Duration::from_millis(1);

fn scenario(name: &str) -> Scenario {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/scenarios")
        .join(format!("{name}.toml"));
    Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// The seed robot with wire encoders (Canandmag at the CANcoders' IDs 20–23) and a Canandgyro,
/// so encoder and gyro faults show on the bus.
fn wire_robot() -> SimSpec {
    SimSpec::seed_robot_with(
        |id| EncoderSpec::Canandmag { id },
        GyroSpec::Canandgyro { id: 0 },
    )
}

/// The robot as the scenario powers it up: its SPARKs factory-fresh (REV's default column).
fn start_fresh(spec: SimSpec, name: &str) -> InProcessSim {
    in_process(spec, &scenario(name)).unwrap()
}

/// The robot with its spin SPARKs configured for position control over the bus, as the tool
/// does before it moves anything.
fn start(spec: SimSpec, name: &str) -> InProcessSim {
    let spin: Vec<u8> = spec.modules.iter().map(|m| m.spin_id).collect();
    let mut s = start_fresh(spec, name);
    for id in spin {
        let answers = s
            .sim
            .lock()
            .sparks_with_id(id)
            .first()
            .is_some_and(|k| !k.firmware.is_legacy());
        if answers {
            support::configure_position_control(&mut s.bus, id);
        }
    }
    s
}

/// Receives everything for `dur` of simulated time; if `commands` is given, sends a secondary
/// heartbeat for all SPARKs and those frames every 20 ms (as a bring-up control loop does).
fn run(s: &mut InProcessSim, dur: Duration, commands: Option<&[Frame]>) -> Vec<(Duration, Frame)> {
    let end = s.bus.now() + dur;
    let mut next_cmd = s.bus.now();
    let mut got = Vec::new();
    while s.bus.now() < end {
        if let Some(cmds) = commands
            && s.bus.now() >= next_cmd
        {
            s.bus
                .send(&Frame::extended(SECONDARY_HEARTBEAT_ID, &[0xFF; 8]).unwrap())
                .unwrap();
            for c in cmds {
                s.bus.send(c).unwrap();
            }
            next_cmd += MS * 20;
        }
        let until = if commands.is_some() {
            next_cmd.min(end)
        } else {
            end
        };
        let wait = until.saturating_sub(s.bus.now()).max(MS);
        if let Some(f) = s.bus.recv(wait).unwrap() {
            got.push((s.bus.now(), f));
        }
    }
    got
}

fn setpoint(api_no: u16, id: u8, value: f32) -> Frame {
    let mut d = value.to_le_bytes().to_vec();
    d.extend_from_slice(&[0, 0, 0, 0]);
    Frame::extended(arb_id(api_no, id), &d).unwrap()
}

fn from(frames: &[(Duration, Frame)], id: u32) -> Vec<(Duration, Frame)> {
    frames
        .iter()
        .filter(|(_, f)| f.id() == id)
        .copied()
        .collect()
}

fn spark_ids_on_status0(frames: &[(Duration, Frame)]) -> Vec<u8> {
    let mut ids: Vec<u8> = frames
        .iter()
        .filter(|(_, f)| f.id() & !0x3F == arb_id(api::STATUS_0, 0))
        .map(|(_, f)| (f.id() & 0x3F) as u8)
        .collect();
    ids.sort_unstable();
    ids.dedup();
    ids
}

/// Canandmag absolute positions from device `id`.
fn canandmag_abs(frames: &[(Duration, Frame)], id: u8) -> Vec<f64> {
    from(frames, 0x070E_07C0 + u32::from(id))
        .iter()
        .map(|(_, f)| decode_canandmag_position(f.data()).2)
        .collect()
}

fn wrap_half(x: f64) -> f64 {
    (x + 0.5).rem_euclid(1.0) - 0.5
}

/// How far (rotations, signed) the Canandmag at `id` turns while spin SPARK `spin` is asked to
/// move its rotor +1.28 rotations (0.1 module rotation through 12.8:1).
fn encoder_delta_for_spin_command(s: &mut InProcessSim, spin: u8, id: u8) -> f64 {
    let before = canandmag_abs(&run(s, MS * 60, None), id);
    let cmd = [setpoint(api::POSITION_SETPOINT, spin, 1.28)];
    run(s, MS * 1500, Some(&cmd));
    let after = canandmag_abs(&run(s, MS * 60, None), id);
    wrap_half(after.last().unwrap() - before.last().unwrap())
}

#[test]
fn every_shipped_scenario_parses_and_builds_on_both_robots() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/scenarios");
    let mut kinds = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"));
            // Only the scenario about offsets sets them; the others are the robot as its
            // profile records it (a baseline that passes `check` on every profile).
            let stem = p.file_stem().unwrap().to_string_lossy();
            // offset_180 pins the one corner it is about (so a corrected profile stays wrong).
            let want = match stem.as_ref() {
                "stale_offsets" => 4,
                "offset_180" => 1,
                _ => 0,
            };
            assert_eq!(s.true_offset_rotations.len(), want, "{}", p.display());
            assert!(
                s.description.as_ref().is_some_and(|d| !d.is_empty()),
                "{}",
                p.display()
            );
            in_process(SimSpec::seed_robot(), &s).unwrap();
            let stem = p.file_stem().unwrap().to_string_lossy();
            if stem.starts_with("navx_") {
                // A navX fault on a robot whose gyro is a Canandgyro is a mistake, said so.
                let e = in_process(wire_robot(), &s).err().unwrap();
                assert!(
                    e.to_string().contains("needs a robot whose gyro is a navX"),
                    "{e}"
                );
            } else {
                in_process(wire_robot(), &s).unwrap();
            }
            kinds.push(p.file_stem().unwrap().to_string_lossy().to_string());
        }
    }
    kinds.sort();
    assert_eq!(
        kinds,
        [
            "adapter_unplugged",
            "bus_silent_after_ms",
            "duplicate",
            "frozen_encoder",
            "healthy",
            "inverted_drive",
            "inverted_encoder",
            "inverted_spin",
            "laptop_freeze",
            "legacy_firmware",
            "missing",
            "navx_calibrating",
            "navx_corrupt",
            "navx_unplugged",
            "noisy_encoder",
            "offset_180",
            "persisted_params",
            "roborio_present",
            "slipping_magnet",
            "stale_offsets",
            "swapped_corners",
            "swapped_encoders",
            "swapped_ids",
            "truth",
            "wrong_steer_ratio"
        ]
    );
}

#[test]
fn healthy_robot_announces_every_device_at_rev_periods() {
    let mut s = start(wire_robot(), "healthy");
    let frames = run(&mut s, Duration::from_secs(2), None);
    assert_eq!(spark_ids_on_status0(&frames), [1, 2, 3, 4, 5, 6, 7, 8]);
    for id in 1..=8 {
        let n = from(&frames, arb_id(api::STATUS_0, id)).len();
        assert!((199..=201).contains(&n), "spark {id}: {n} STATUS_0 in 2 s");
        assert_eq!(from(&frames, arb_id(api::UNIQUE_ID_BROADCAST, id)).len(), 1);
    }
    for id in 20..=23 {
        let n = canandmag_abs(&frames, id).len();
        assert!((99..=101).contains(&n), "canandmag {id}: {n}");
    }
    assert!(
        from(&frames, 0x040E_07C0).len() >= 199,
        "canandgyro yaw every 10 ms"
    );
    // Unique IDs differ.
    let mut uids: Vec<Vec<u8>> = frames
        .iter()
        .filter(|(_, f)| f.id() & !0x3F == arb_id(api::UNIQUE_ID_BROADCAST, 0))
        .map(|(_, f)| f.data().to_vec())
        .collect();
    uids.sort();
    uids.dedup();
    assert_eq!(uids.len(), 8);
}

#[test]
fn healthy_robot_is_deterministic_for_a_seed() {
    let a = run(&mut start(wire_robot(), "healthy"), MS * 300, None);
    let b = run(&mut start(wire_robot(), "healthy"), MS * 300, None);
    assert_eq!(a, b);
}

#[test]
fn missing_spark_never_answers() {
    let mut s = start(SimSpec::seed_robot(), "missing");
    s.bus
        .send(&Frame::remote(arb_id(api::GET_FIRMWARE_VERSION, 7), 8).unwrap())
        .unwrap();
    s.bus
        .send(&Frame::remote(arb_id(api::GET_FIRMWARE_VERSION, 1), 8).unwrap())
        .unwrap();
    let frames = run(&mut s, Duration::from_secs(3), None);
    assert_eq!(spark_ids_on_status0(&frames), [1, 2, 3, 4, 5, 6, 8]);
    assert!(
        frames
            .iter()
            .all(|(_, f)| f.id() & 0x3F != 7 || f.id() >> 16 != 0x0205)
    );
    assert_eq!(from(&frames, arb_id(api::GET_FIRMWARE_VERSION, 1)).len(), 1);
    assert!(from(&frames, arb_id(api::GET_FIRMWARE_VERSION, 7)).is_empty());
}

#[test]
fn duplicate_spark_shows_two_unique_ids_and_answers_twice() {
    let mut s = start(SimSpec::seed_robot(), "duplicate");
    s.bus
        .send(&Frame::remote(arb_id(api::GET_FIRMWARE_VERSION, 7), 8).unwrap())
        .unwrap();
    let frames = run(&mut s, MS * 2100, None);
    let mut uids: Vec<Vec<u8>> = from(&frames, arb_id(api::UNIQUE_ID_BROADCAST, 7))
        .iter()
        .map(|(_, f)| f.data().to_vec())
        .collect();
    uids.sort();
    uids.dedup();
    assert_eq!(uids.len(), 2, "two different unique IDs on CAN ID 7");
    assert_eq!(from(&frames, arb_id(api::GET_FIRMWARE_VERSION, 7)).len(), 2);
    let n = from(&frames, arb_id(api::STATUS_0, 7)).len();
    assert!(n >= 418, "STATUS_0 from both: {n}");
    let healthy = run(
        &mut start(SimSpec::seed_robot(), "healthy"),
        MS * 2100,
        None,
    );
    assert_eq!(uids_on(&healthy, 7), 1);
}

fn uids_on(frames: &[(Duration, Frame)], id: u8) -> usize {
    let mut u: Vec<Vec<u8>> = from(frames, arb_id(api::UNIQUE_ID_BROADCAST, id))
        .iter()
        .map(|(_, f)| f.data().to_vec())
        .collect();
    u.sort();
    u.dedup();
    u.len()
}

/// REV's factory column: P 0 = 0 and no closed-loop sensor. On a robot nobody configured, a
/// position setpoint with a fresh heartbeat turns nothing.
#[test]
fn a_factory_fresh_spin_spark_does_not_follow_a_position_setpoint() {
    let fresh = encoder_delta_for_spin_command(&mut start_fresh(wire_robot(), "healthy"), 8, 23);
    assert!(fresh.abs() < 1e-3, "factory-fresh FL moved {fresh} rot");
    let configured = encoder_delta_for_spin_command(&mut start(wire_robot(), "healthy"), 8, 23);
    assert!(
        (configured - 0.1).abs() < 0.01,
        "configured FL: {configured}"
    );
}

#[test]
fn inverted_spin_turns_the_encoder_the_other_way() {
    let healthy = encoder_delta_for_spin_command(&mut start(wire_robot(), "healthy"), 8, 23);
    let inverted = encoder_delta_for_spin_command(&mut start(wire_robot(), "inverted_spin"), 8, 23);
    assert!(
        (healthy - 0.1).abs() < 0.01,
        "healthy FL: +0.1 rot, got {healthy}"
    );
    assert!(
        (inverted + 0.1).abs() < 0.01,
        "inverted FL: -0.1 rot, got {inverted}"
    );
    // Another corner is unaffected.
    let other = encoder_delta_for_spin_command(&mut start(wire_robot(), "inverted_spin"), 2, 20);
    assert!((other - 0.1).abs() < 0.01);
}

#[test]
fn inverted_drive_yaws_the_robot_the_other_way() {
    // Drive only the back-right wheel forward (duty 0.3) with all modules facing forward: the
    // robot yaws counter-clockwise (BR is on the right); inverted, it yaws clockwise. The
    // Canandgyro reports it on the wire.
    let yaw_after_drive = |name: &str| {
        let mut s = start(wire_robot(), name);
        let t = s.sim.truth();
        let mut cmds = Vec::new();
        for (m, (d, sp)) in t.modules.iter().zip([(1, 2), (3, 4), (5, 6), (7, 8)]) {
            let _ = d;
            // Spin rotor target that brings the module to forward (angle 0) from where it is.
            let rotor = -m.angle_rad / std::f64::consts::TAU * 12.8;
            cmds.push(setpoint(api::POSITION_SETPOINT, sp, rotor as f32));
        }
        run(&mut s, MS * 1500, Some(&cmds));
        cmds.push(setpoint(api::DUTY_CYCLE_SETPOINT, 3, 0.3));
        let frames = run(&mut s, MS * 800, Some(&cmds));
        let yaw = from(&frames, 0x040E_07C0);
        decode_yaw(yaw.last().unwrap().1.data()) - decode_yaw(yaw.first().unwrap().1.data())
    };
    let healthy = yaw_after_drive("healthy");
    let inverted = yaw_after_drive("inverted_drive");
    assert!(healthy > 0.05, "healthy yaw {healthy}");
    assert!(inverted < -0.05, "inverted yaw {inverted}");
}

#[test]
fn swapped_corners_move_the_other_module() {
    // Commanding front-left's spin SPARK (8) turns the front-right module (Canandmag 20).
    let mut s = start(wire_robot(), "swapped_corners");
    let fr = encoder_delta_for_spin_command(&mut s, 8, 20);
    assert!((fr - 0.1).abs() < 0.01, "FR moved {fr}");
    let mut s = start(wire_robot(), "swapped_corners");
    let fl = encoder_delta_for_spin_command(&mut s, 8, 23);
    assert!(fl.abs() < 0.002, "FL must not move: {fl}");
}

/// The robot with every SPARK configured for position control (whatever it is wired to).
fn start_all(spec: SimSpec, sc: &Scenario) -> InProcessSim {
    let mut s = in_process(spec, sc).unwrap();
    for id in 1..=8 {
        support::configure_position_control(&mut s.bus, id);
    }
    s
}

#[test]
fn an_inversion_fault_is_relative_to_the_siblings_and_survives_a_corrected_profile() {
    // An MK4i-like robot: every spin motor recorded inverted (mounted upside down).
    let mk4i = |fl_recorded: bool| {
        let mut spec = wire_robot();
        for m in &mut spec.modules {
            m.spin_inverted = m.corner != Corner::FrontLeft || fl_recorded;
        }
        spec
    };
    let sc = scenario("inverted_spin");
    // The faulty front-left turns the other way from its siblings...
    let fl = encoder_delta_for_spin_command(&mut start_all(mk4i(true), &sc), 8, 23);
    let fr = encoder_delta_for_spin_command(&mut start_all(mk4i(true), &sc), 2, 20);
    assert!(
        (fl - 0.1).abs() < 0.01 && (fr + 0.1).abs() < 0.01,
        "{fl} {fr}"
    );
    // ...and still does once the profile records it as it is.
    let fixed = encoder_delta_for_spin_command(&mut start_all(mk4i(false), &sc), 8, 23);
    assert!((fixed - 0.1).abs() < 0.01, "{fixed}");
}

#[test]
fn inverted_encoder_reads_the_module_turning_the_other_way() {
    let mut s = start(wire_robot(), "inverted_encoder");
    let angle = |s: &InProcessSim| {
        s.sim
            .lock()
            .module_truth(Corner::FrontLeft)
            .unwrap()
            .angle_rad
    };
    let before = angle(&s);
    let fl = encoder_delta_for_spin_command(&mut s, 8, 23);
    assert!((fl + 0.1).abs() < 0.01, "FL encoder: -0.1 rot, got {fl}");
    // The module itself turned the commanded way (counter-clockwise, +36°).
    let turned = (angle(&s) - before).to_degrees();
    assert!((turned.rem_euclid(360.0) - 36.0).abs() < 2.0, "{turned}");
}

#[test]
fn swapped_ids_steer_with_the_profiles_drive_id() {
    let sc = scenario("swapped_ids");
    let fl = encoder_delta_for_spin_command(&mut start_all(wire_robot(), &sc), 7, 23);
    assert!((fl - 0.1).abs() < 0.01, "SPARK 7 steers FL: {fl}");
    let fl = encoder_delta_for_spin_command(&mut start_all(wire_robot(), &sc), 8, 23);
    assert!(fl.abs() < 0.002, "SPARK 8 drives, it does not steer: {fl}");
}

#[test]
fn swapped_encoders_read_the_other_module() {
    let fr = encoder_delta_for_spin_command(&mut start(wire_robot(), "swapped_encoders"), 8, 20);
    assert!(
        (fr - 0.1).abs() < 0.01,
        "FL's module carries encoder 20: {fr}"
    );
    let fl = encoder_delta_for_spin_command(&mut start(wire_robot(), "swapped_encoders"), 8, 23);
    assert!(fl.abs() < 0.002, "{fl}");
}

#[test]
fn wrong_steer_ratio_turns_each_module_by_the_true_ratio() {
    // 1.28 rotor rotations through 150/7 (SDS MK4i) instead of 12.8.
    let d = encoder_delta_for_spin_command(&mut start(wire_robot(), "wrong_steer_ratio"), 2, 20);
    assert!((d - 1.28 / (150.0 / 7.0)).abs() < 0.005, "{d}");
}

#[test]
fn offset_180_puts_forward_half_a_turn_from_the_recorded_offset() {
    let s = start(wire_robot(), "offset_180");
    let t = s.sim.lock().truth();
    let fl = t
        .modules
        .iter()
        .find(|m| m.corner == Corner::FrontLeft)
        .unwrap();
    assert!((fl.true_offset_rot - 0.6042).abs() < 1e-9, "{fl:?}");
}

/// Swapping a spec's front-left and front-right IDs, as `check --fix` edits a profile.
fn crossed(mut spec: SimSpec) -> SimSpec {
    let fl = spec
        .modules
        .iter()
        .position(|m| m.corner == Corner::FrontLeft)
        .unwrap();
    let fr = spec
        .modules
        .iter()
        .position(|m| m.corner == Corner::FrontRight)
        .unwrap();
    let (d, sp) = (spec.modules[fl].drive_id, spec.modules[fl].spin_id);
    spec.modules[fl].drive_id = spec.modules[fr].drive_id;
    spec.modules[fl].spin_id = spec.modules[fr].spin_id;
    spec.modules[fr].drive_id = d;
    spec.modules[fr].spin_id = sp;
    spec
}

#[test]
fn wiring_pins_the_robot_and_the_shorthand_follows_the_profile() {
    // Pinned: with the profile's IDs crossed to match, SPARK 2 steers the front-left module.
    let pinned = scenario("swapped_corners");
    let d = encoder_delta_for_spin_command(&mut start_all(crossed(wire_robot()), &pinned), 2, 23);
    assert!((d - 0.1).abs() < 0.01, "{d}");
    // The shorthand crosses whatever the profile says: crossed back, SPARK 8 steers FL again.
    let shorthand = Scenario::parse(
        "s.toml",
        "[[fault]]\nkind = \"swapped_corners\"\ncorners = [\"front_left\", \"front_right\"]\n",
    )
    .unwrap();
    let d =
        encoder_delta_for_spin_command(&mut start_all(crossed(wire_robot()), &shorthand), 8, 23);
    assert!((d - 0.1).abs() < 0.01, "{d}");
    // A wiring that puts one ID on two motors is an error at its table.
    let bad = Scenario::parse("s.toml", "[wiring.front_left]\nspin_id = 2\n").unwrap();
    let e = in_process(wire_robot(), &bad).err().unwrap().to_string();
    assert!(
        e.starts_with("s.toml:1:9: ") && e.contains("SPARK 2 on two motors"),
        "{e}"
    );
}

#[test]
fn frozen_encoder_does_not_follow_the_module() {
    let mut s = start(wire_robot(), "frozen_encoder");
    let before = s
        .sim
        .lock()
        .module_truth(Corner::BackLeft)
        .unwrap()
        .angle_rad;
    let d = encoder_delta_for_spin_command(&mut s, 6, 22);
    assert!(d.abs() < 1e-9, "frozen BL encoder moved {d}");
    let after = s
        .sim
        .lock()
        .module_truth(Corner::BackLeft)
        .unwrap()
        .angle_rad;
    // The module itself turned the commanded 0.1 rotation; only its encoder stood still.
    let turned = wrap_half((after - before) / std::f64::consts::TAU);
    assert!(
        (turned - 0.1).abs() < 0.01,
        "the module turned {turned} rot"
    );
    let ok = encoder_delta_for_spin_command(&mut start(wire_robot(), "frozen_encoder"), 4, 21);
    assert!((ok - 0.1).abs() < 0.01);
}

fn stddev(xs: &[f64]) -> f64 {
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt()
}

#[test]
fn noisy_encoder_scatters_by_sigma_on_the_wire() {
    let mut s = start(wire_robot(), "noisy_encoder");
    let frames = run(&mut s, Duration::from_secs(4), None);
    let fl = canandmag_abs(&frames, 23);
    let first = fl[0];
    let fl: Vec<f64> = fl.iter().map(|x| wrap_half(x - first)).collect();
    let sd = stddev(&fl) * 360.0;
    assert!((sd - 3.0).abs() < 0.5, "noise {sd} deg, want 3");
    let quiet: Vec<f64> = canandmag_abs(&frames, 20);
    assert!(stddev(&quiet) * 360.0 < 0.05);
}

#[test]
fn slipping_magnet_drifts_at_rest() {
    let mut s = start(wire_robot(), "slipping_magnet");
    let frames = run(&mut s, Duration::from_secs(5), None);
    let fr = canandmag_abs(&frames, 20);
    let drift = wrap_half(fr.last().unwrap() - fr[0]) * 360.0;
    assert!(
        (drift - 2.0 * 4.98).abs() < 0.3,
        "drift {drift} deg over 5 s"
    );
    let fl = canandmag_abs(&frames, 23);
    assert!(wrap_half(fl.last().unwrap() - fl[0]).abs() < 1e-4);
}

#[test]
fn roborio_appears_and_locks_the_sparks() {
    let mut s = start(SimSpec::seed_robot(), "roborio_present");
    let cmd = [setpoint(api::DUTY_CYCLE_SETPOINT, 1, 0.5)];
    let frames = run(&mut s, MS * 400, Some(&cmd));
    assert!(from(&frames, 0x0101_1840).is_empty());
    // Before the roboRIO: the secondary heartbeat enables, STATUS_0 shows applied output.
    let st0 = from(&frames, arb_id(api::STATUS_0, 1));
    let applied = |f: &Frame| i16::from_le_bytes([f.data()[0], f.data()[1]]);
    assert!(applied(&st0.last().unwrap().1) > 10_000);
    let frames = run(&mut s, MS * 600, Some(&cmd));
    let rio = from(&frames, 0x0101_1840);
    assert!(rio.first().unwrap().0 >= MS * 500);
    assert!((24..=26).contains(&rio.len()), "every 20 ms: {}", rio.len());
    let st0 = from(&frames, arb_id(api::STATUS_0, 1));
    let last = &st0.last().unwrap().1;
    assert_eq!(
        last.data()[6] >> 5 & 1,
        1,
        "PRIMARY_HEARTBEAT_LOCK (bit 53)"
    );
    assert_eq!(applied(last), 0, "secondary heartbeat ignored once locked");
}

#[test]
fn bus_goes_silent_after_ms() {
    let mut s = start(SimSpec::seed_robot(), "bus_silent_after_ms");
    let frames = run(&mut s, Duration::from_secs(3), None);
    let last = frames.last().unwrap().0;
    assert!(
        last < MS * 1500 && last >= MS * 1490,
        "last frame at {last:?}"
    );
    assert!(frames.len() > 1000);
}

#[test]
fn legacy_firmware_spark_speaks_only_legacy_frames() {
    let mut s = start(SimSpec::seed_robot(), "legacy_firmware");
    s.bus
        .send(&Frame::remote(arb_id(api::GET_FIRMWARE_VERSION, 3), 8).unwrap())
        .unwrap();
    let frames = run(&mut s, Duration::from_secs(1), None);
    assert_eq!(spark_ids_on_status0(&frames), [1, 2, 4, 5, 6, 7, 8]);
    let n = from(&frames, arb_id(api::LEGACY_STATUS_0, 3)).len();
    assert!((99..=101).contains(&n), "legacy status 0 every 10 ms: {n}");
    let fw = from(&frames, arb_id(api::GET_FIRMWARE_VERSION, 3));
    assert_eq!(fw[0].1.data()[0], 24);
}

#[test]
fn outputs_go_neutral_within_100_ms_of_the_last_heartbeat_on_the_bus() {
    let mut s = start(SimSpec::seed_robot(), "healthy");
    let cmd = [setpoint(api::DUTY_CYCLE_SETPOINT, 1, 0.5)];
    let frames = run(&mut s, MS * 300, Some(&cmd));
    let last_hb = (0..15)
        .map(|k| MS * 20 * k)
        .filter(|t| *t < MS * 300)
        .max()
        .unwrap();
    let st0 = from(&frames, arb_id(api::STATUS_0, 1));
    assert!(
        i16::from_le_bytes([
            st0.last().unwrap().1.data()[0],
            st0.last().unwrap().1.data()[1]
        ]) > 10_000
    );
    let after = run(&mut s, MS * 300, None);
    let late: Vec<(Duration, i16)> = from(&after, arb_id(api::STATUS_0, 1))
        .iter()
        .filter(|(t, _)| *t >= last_hb + MS * 101)
        .map(|(t, f)| (*t, i16::from_le_bytes([f.data()[0], f.data()[1]])))
        .collect();
    // STATUS_0 every 10 ms from 101 ms after the last heartbeat to the end of the window.
    assert!(
        late.len() >= 15,
        "{} STATUS_0 frames after the timeout",
        late.len()
    );
    for (t, applied) in late {
        assert_eq!(applied, 0, "still driving at {t:?}");
    }
}

#[test]
fn cancoder_backend_reads_true_offset_and_zeroing_makes_forward_read_zero() {
    let mut s = start(SimSpec::seed_robot(), "stale_offsets");
    run(&mut s, MS * 20, None);
    let mut cc = s.sim.cancoders();
    let fl = s.sim.lock().module_truth(Corner::FrontLeft).unwrap();
    let r = cc.read(23).unwrap();
    let expect = wrap_half(0.137 + fl.angle_rad / std::f64::consts::TAU);
    assert!(
        wrap_half(r.absolute_position_rotations - expect).abs() < 1.0 / 4096.0,
        "{r:?}"
    );
    // Writing MagnetOffset = -true offset makes the reading the module angle itself.
    cc.write_magnet_offset(23, -0.137).unwrap();
    let r = cc.read(23).unwrap();
    let angle = wrap_half(fl.angle_rad / std::f64::consts::TAU);
    assert!(wrap_half(r.absolute_position_rotations - angle).abs() < 2.0 / 4096.0);
    assert!(cc.read(42).is_err());
    let missing = in_process(
        SimSpec::seed_robot(),
        &Scenario::parse(
            "t.toml",
            "[[fault]]\nkind = \"missing\"\ndevice = \"encoder:front_left\"\n",
        )
        .unwrap(),
    )
    .unwrap();
    assert!(missing.sim.cancoders().read(23).is_err());
}

#[test]
fn navx_follows_the_chassis_heading() {
    let mut s = start(SimSpec::seed_robot(), "healthy");
    // Point every module tangentially and drive: the robot spins in place.
    let t = s.sim.truth();
    let mut cmds = Vec::new();
    for (m, (d, sp)) in t.modules.iter().zip([(1u8, 2u8), (3, 4), (5, 6), (7, 8)]) {
        let spec = SimSpec::seed_robot();
        let ms = spec.module(m.corner).unwrap();
        let tangent = ms.x_m.atan2(-ms.y_m);
        let delta = wrap_half((tangent - m.angle_rad) / std::f64::consts::TAU);
        cmds.push(setpoint(api::POSITION_SETPOINT, sp, (delta * 12.8) as f32));
        cmds.push(setpoint(api::DUTY_CYCLE_SETPOINT, d, 0.0));
    }
    run(&mut s, MS * 1500, Some(&cmds));
    for c in cmds.iter_mut().skip(1).step_by(2) {
        let id = (c.id() & 0x3F) as u8;
        *c = setpoint(api::DUTY_CYCLE_SETPOINT, id, 0.3);
    }
    run(&mut s, MS * 1000, Some(&cmds));
    let truth = s.sim.truth();
    let navx = s.sim.navx().unwrap();
    assert!(truth.pose.heading > 0.5, "spun CCW: {}", truth.pose.heading);
    assert!(
        (navx.angle_deg + truth.pose.heading.to_degrees()).abs() < 1e-6,
        "NavX is CW-positive"
    );
    assert!(
        truth.pose.x.hypot(truth.pose.y) < 0.05,
        "spin in place: {:?}",
        truth.pose
    );
}

/// Odometry from what the tool can see (drive `STATUS_2` positions with the conversion factor,
/// CANcoder angles minus the calibrated offsets, the `NavX` heading) against the simulator's truth.
#[test]
fn odometry_from_the_bus_matches_the_true_pose() {
    use swerve_bringup::devices::rev::{ParamValue, Parameter, SparkMessage};
    use swerve_bringup::swerve::{
        Pose2d, Rotation2d, SwerveKinematics, SwerveModulePosition, SwerveOdometry, Translation2d,
    };
    let spec = SimSpec::seed_robot();
    let mut s = start(spec.clone(), "stale_offsets");
    let offsets = scenario("stale_offsets").true_offset_rotations;
    // Module order and IDs: (corner, drive, spin, cancoder).
    let order: Vec<(Corner, u8, u8, u8)> = spec
        .modules
        .iter()
        .map(|m| {
            let EncoderSpec::Cancoder { id } = m.encoder else {
                unreachable!()
            };
            (m.corner, m.drive_id, m.spin_id, id)
        })
        .collect();
    let metres_per_rot = spec.metres_per_drive_rotation() as f32;
    let mut cc = s.sim.cancoders();
    let angle_of = |cc: &mut swerve_bringup::sim::SimCancoders, corner: Corner, id: u8| {
        let r = cc.read(id).unwrap().absolute_position_rotations;
        wrap_half(r - offsets[&corner]) * std::f64::consts::TAU
    };
    let target = 30f64.to_radians();
    let mut cmds = Vec::new();
    for &(corner, drive, spin, id) in &order {
        let f = SparkMessage::write_parameter(
            Parameter::PositionConversionFactor,
            ParamValue::Float(metres_per_rot),
        )
        .unwrap();
        s.bus.send(&f.encode(drive).unwrap()).unwrap();
        s.bus
            .send(&SparkMessage::enable_statuses(&[2]).encode(drive).unwrap())
            .unwrap();
        let delta = wrap_half((target - angle_of(&mut cc, corner, id)) / std::f64::consts::TAU);
        cmds.push(setpoint(
            api::POSITION_SETPOINT,
            spin,
            (delta * 12.8) as f32,
        ));
    }
    run(&mut s, MS * 1500, Some(&cmds));
    // Odometry starts here, at the true pose.
    let positions: Vec<Translation2d> = spec
        .modules
        .iter()
        .map(|m| Translation2d::new(m.x_m, m.y_m))
        .collect();
    let kin = SwerveKinematics::new(&positions).unwrap();
    let latest_drive = |frames: &[(Duration, Frame)], id: u8| {
        from(frames, arb_id(api::STATUS_0 + 2, id))
            .last()
            .map(|(_, f)| f64::from(f32::from_le_bytes(f.data()[4..8].try_into().unwrap())))
            .unwrap()
    };
    let frames = run(&mut s, MS * 40, Some(&cmds));
    let module_positions = |frames: &[(Duration, Frame)],
                            cc: &mut swerve_bringup::sim::SimCancoders| {
        order
            .iter()
            .map(|&(corner, drive, _, id)| SwerveModulePosition {
                distance_m: latest_drive(frames, drive),
                angle: Rotation2d::from_radians(angle_of(cc, corner, id)),
            })
            .collect::<Vec<_>>()
    };
    let truth0 = s.sim.truth().pose;
    let gyro = |s: &InProcessSim| Rotation2d::from_radians(s.sim.navx().unwrap().heading_rad);
    let mut odo = SwerveOdometry::new(
        &kin,
        gyro(&s),
        &module_positions(&frames, &mut cc),
        Pose2d::from_xy_radians(truth0.x, truth0.y, truth0.heading),
    );
    for &(_, drive, _, _) in &order {
        cmds.push(setpoint(api::DUTY_CYCLE_SETPOINT, drive, 0.3));
    }
    for _ in 0..50 {
        let frames = run(&mut s, MS * 20, Some(&cmds));
        odo.update(gyro(&s), &module_positions(&frames, &mut cc));
    }
    let truth = s.sim.truth().pose;
    let est = odo.pose();
    let travelled = (truth.x - truth0.x).hypot(truth.y - truth0.y);
    assert!(travelled > 1.0, "the robot drove {travelled} m");
    // The direction of travel (forward, not backwards: atan2 keeps the quadrant) is the 30°
    // the modules were steered to.
    let course = (truth.y - truth0.y).atan2(truth.x - truth0.x);
    assert!(
        (course - target).abs() < 2f64.to_radians(),
        "drove at {:.2}°, steered to 30°",
        course.to_degrees()
    );
    let err = (est.x() - truth.x).hypot(est.y() - truth.y);
    assert!(err < 0.03, "odometry {est:?} vs truth {truth:?}: {err} m");
}

#[test]
fn missing_wire_encoder_and_gyro_are_silent() {
    let s = Scenario::parse(
        "t.toml",
        "[[fault]]\nkind = \"missing\"\ndevice = \"encoder:back_right\"\n[[fault]]\nkind = \"missing\"\ndevice = \"gyro\"\n",
    )
    .unwrap();
    let mut sim = in_process(wire_robot(), &s).unwrap();
    let frames = run(&mut sim, MS * 500, None);
    assert!(
        canandmag_abs(&frames, 21).is_empty(),
        "BR Canandmag (21) must be silent"
    );
    assert_eq!(canandmag_abs(&frames, 20).len(), 25);
    assert!(from(&frames, 0x040E_07C0).is_empty(), "no Canandgyro");
    let navx = in_process(SimSpec::seed_robot(), &s)
        .unwrap()
        .sim
        .navx()
        .unwrap();
    assert!(!navx.connected);
}

#[test]
fn a_duplicate_can_be_readdressed_by_unique_id() {
    let mut s = start(SimSpec::seed_robot(), "duplicate");
    let frames = run(&mut s, MS * 2100, None);
    let uids: Vec<u32> = from(&frames, arb_id(api::UNIQUE_ID_BROADCAST, 7))
        .iter()
        .map(|(_, f)| u32::from_le_bytes(f.data().try_into().unwrap()))
        .collect();
    let other = *uids.iter().find(|u| **u != uids[0]).unwrap();
    // SET_CAN_ID (broadcast, device 0): unique ID + new CAN ID 9.
    let mut d = other.to_le_bytes().to_vec();
    d.push(9);
    s.bus
        .send(&Frame::extended(arb_id(api::SET_CAN_ID, 0), &d).unwrap())
        .unwrap();
    let frames = run(&mut s, MS * 2100, None);
    assert_eq!(uids_on(&frames, 7), 1);
    assert_eq!(uids_on(&frames, 9), 1);
    let on9 = from(&frames, arb_id(api::UNIQUE_ID_BROADCAST, 9));
    assert_eq!(
        u32::from_le_bytes(on9[0].1.data().try_into().unwrap()),
        other
    );
}

#[test]
fn events_tell_what_the_robot_is_doing() {
    use swerve_bringup::sim::SimEvent;
    use swerve_bringup::sim::spark::SparkEvent;
    let mut s = start_fresh(SimSpec::seed_robot(), "healthy");
    let ups: Vec<String> = s
        .sim
        .take_events()
        .iter()
        .map(ToString::to_string)
        .collect();
    assert_eq!(ups.len(), 13, "{ups:?}");
    assert!(
        ups.iter()
            .any(|e| e.starts_with("up: spark:7 (SPARK MAX, fw 26.1.5"))
    );
    assert!(
        ups.iter()
            .any(|e| e == "up: cancoder:23 (front_left, in-process)")
    );
    let cmd = [setpoint(api::DUTY_CYCLE_SETPOINT, 1, 0.25)];
    run(&mut s, MS * 100, Some(&cmd));
    run(&mut s, MS * 200, None);
    let ev = s.sim.take_events();
    let text: Vec<String> = ev.iter().map(ToString::to_string).collect();
    assert!(
        ev.iter()
            .any(|e| matches!(e, SimEvent::Spark(1, SparkEvent::Setpoint(sp)) if sp.value == 0.25))
    );
    let fresh = text
        .iter()
        .position(|t| t == "heartbeat fresh: outputs enabled on SPARK 1, 2, 3, 4, 5, 6, 7, 8");
    let stale = text
        .iter()
        .position(|t| t == "heartbeat stale: all SPARK outputs neutral");
    assert!(
        fresh.is_some() && stale.is_some() && fresh < stale,
        "{text:?}"
    );
}

#[test]
fn analog_encoder_reports_in_status_3() {
    let mut spec = SimSpec::seed_robot();
    for m in &mut spec.modules {
        m.encoder = EncoderSpec::SparkAnalog;
    }
    let mut s = start(spec, "stale_offsets");
    s.bus
        .send(&Frame::extended(arb_id(api::SET_STATUSES_ENABLED, 8), &[8, 0, 8, 0]).unwrap())
        .unwrap();
    let frames = run(&mut s, MS * 100, None);
    let st3 = from(&frames, arb_id(api::STATUS_0 + 3, 8));
    assert!((5..=6).contains(&st3.len()), "{}", st3.len());
    let w = u64::from_le_bytes(st3.last().unwrap().1.data().try_into().unwrap());
    let volts = (w & 0x3FF) as f64 * 0.004_897_360_704;
    let fl = s.sim.lock().module_truth(Corner::FrontLeft).unwrap();
    let raw = (0.137 + fl.angle_rad / std::f64::consts::TAU).rem_euclid(1.0);
    assert!(
        (volts - raw * 3.3).abs() < 0.01,
        "{volts} V vs {}",
        raw * 3.3
    );
}

#[test]
fn in_process_for_a_profile_and_scenario_file() {
    use swerve_bringup::sim::{SetupError, in_process_for};
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let profile = swerve_bringup::profile::load(&root.join("profiles/redux-mk4i-example.toml"))
        .unwrap()
        .profile;
    let (mut s, warnings) = in_process_for(
        Some(&profile),
        Some(&root.join("tests/scenarios/frozen_encoder.toml")),
    )
    .unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let frames = run(&mut s, MS * 200, None);
    // The Redux profile's Canandmags (11–14) and Canandgyro (1) are on the wire.
    for id in 11..=14 {
        assert!(!canandmag_abs(&frames, id).is_empty(), "canandmag {id}");
    }
    assert!(!from(&frames, 0x040E_07C1).is_empty());
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[[fault]]\nkind = \"inverted_spin\"\ndevice = \"spark:1\"\n",
    )
    .unwrap();
    let e = in_process_for(None, Some(&bad)).err().unwrap();
    assert!(matches!(e, SetupError::Robot(_)));
    assert!(
        e.to_string()
            .contains("bad.toml:3:10: SPARK 1 is not a spin motor"),
        "{e}"
    );
}

#[test]
fn wheels_aligned_by_hand_read_the_true_offsets() {
    // What `swerve offsets` discovers: with every wheel lined up forward, each CANcoder reads its
    // module's true offset (here the scenario's), quantised to 1/4096 rotation.
    let mut s = start(SimSpec::seed_robot(), "stale_offsets");
    run(&mut s, MS * 50, None);
    s.sim.lock().align_wheels_forward_by_hand();
    run(&mut s, MS * 5, None);
    let offsets = scenario("stale_offsets").true_offset_rotations;
    let mut cc = s.sim.cancoders();
    for m in SimSpec::seed_robot().modules {
        let EncoderSpec::Cancoder { id } = m.encoder else {
            unreachable!()
        };
        let truth = s.sim.lock().module_truth(m.corner).unwrap();
        assert!(truth.angle_rad.abs() < 1e-9);
        let r = cc.read(id).unwrap().absolute_position_rotations;
        assert!(
            wrap_half(r - offsets[&m.corner]).abs() <= 0.5 / 4096.0 + 1e-12,
            "{}: {r}",
            m.corner
        );
    }
    // Turning one wheel a quarter turn by hand moves only its reading.
    s.sim
        .lock()
        .turn_module_by_hand(Corner::BackRight, std::f64::consts::FRAC_PI_2);
    run(&mut s, MS * 5, None);
    let r = cc.read(21).unwrap().absolute_position_rotations;
    assert!(wrap_half(r - offsets[&Corner::BackRight] - 0.25).abs() < 1.0 / 4096.0);
}

#[test]
fn offsets_stored_in_the_device_make_forward_read_zero() {
    // The profile's `offset_convention = "device"`: the encoder itself holds the offset, so with
    // the wheels forward a CANcoder and a Canandmag both read 0.
    let mut spec = wire_robot();
    spec.modules[0].offset_in_device = true; // front right, Canandmag 20
    let mut seed = SimSpec::seed_robot();
    seed.modules[0].offset_in_device = true; // front right, CANcoder 20
    for (spec, wire) in [(spec, true), (seed, false)] {
        let mut s = start(spec, "stale_offsets");
        s.sim.lock().align_wheels_forward_by_hand();
        let frames = run(&mut s, MS * 50, None);
        let reading = if wire {
            *canandmag_abs(&frames, 20).last().unwrap()
        } else {
            s.sim
                .cancoders()
                .read(20)
                .unwrap()
                .absolute_position_rotations
        };
        assert!(
            wrap_half(reading).abs() < 1.0 / 4096.0,
            "wire {wire}: {reading}"
        );
        if wire {
            let other = *canandmag_abs(&frames, 21).last().unwrap();
            assert!(
                wrap_half(other - 0.618).abs() < 1.0 / 4096.0,
                "BR keeps its raw reading: {other}"
            );
        }
    }
}
