//! The simulated CTRE robot (`profiles/mk4i-kraken-pigeon2.toml`: Talon FX motors, CANcoders, a
//! Pigeon 2) through the project's own models, in-process on the manual clock: the Talons turn
//! the modules through the simulator's motor physics (Kraken X60 figures), they power up at
//! Phoenix 6's factory configuration, drive only while the enable is fed, and the scenario's
//! Talon faults (`tests/scenarios/talonfx/`) and robot-wide silence show as they would on the
//! robot. The Pigeon 2 follows the chassis, counter-clockwise positive, in degrees.

// Exact zeros and stored values are meant exactly (a disabled bridge is 0 V, not nearly).
#![allow(clippy::float_cmp)]

mod support;

use std::path::PathBuf;
use std::time::Duration;

use swerve_bringup::can::Bus;
use swerve_bringup::devices::ctre_phoenix::pigeon2::{MountPose, Pigeon2Backend};
use swerve_bringup::devices::ctre_phoenix::talonfx::{
    Control, FeedbackSource, FrcLock, Slot0, TalonFxBackend, TalonFxConfig,
};
use swerve_bringup::devices::ctre_phoenix::{CancoderBackend, CtreError};
use swerve_bringup::sim::{Corner, InProcessSim, Scenario, SimSpec, in_process};

const MS: Duration = Duration::from_millis(1);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn spec() -> SimSpec {
    let loaded =
        swerve_bringup::profile::load(&root().join("profiles/mk4i-kraken-pigeon2.toml")).unwrap();
    SimSpec::from_profile(&loaded.profile).unwrap().0
}

fn scenario(name: &str) -> Scenario {
    Scenario::load(&root().join(format!("tests/scenarios/talonfx/{name}.toml"))).unwrap()
}

fn robot(sc: &Scenario) -> InProcessSim {
    in_process(spec(), sc).unwrap()
}

/// Runs the simulated robot for `d` (its clock), calling `each` every 10 ms first (a control
/// loop: feed the enable, send requests).
fn run(s: &mut InProcessSim, d: Duration, mut each: impl FnMut(&mut dyn TalonFxBackend)) {
    let mut talons = s.sim.talons();
    let end = s.bus.now() + d;
    while s.bus.now() < end {
        each(&mut talons);
        let next = (s.bus.now() + MS * 10).min(end);
        while s.bus.now() < next {
            let _ = s.bus.recv(next.saturating_sub(s.bus.now())).unwrap();
        }
    }
}

fn fed(t: &mut dyn TalonFxBackend) {
    t.feed_enable(MS * 100).unwrap();
}

use support::ctre_robot::{angle_deg, wrap};

/// A position gain on spin Talon `id` (rotor feedback: mechanism = rotor rotations), then 2 rotor
/// rotations asked for, fed for 1.5 s: how far each corner's module turned, degrees.
fn turn_spin(s: &mut InProcessSim, id: u8) -> Vec<(Corner, f64)> {
    let mut t = s.sim.talons();
    t.apply_config(
        id,
        &TalonFxConfig {
            brake: true,
            slot0: Slot0 {
                kp: 2.0,
                kd: 0.05,
                ..Slot0::default()
            },
            ..TalonFxConfig::default()
        },
    )
    .unwrap();
    t.set_position(id, 0.0).unwrap();
    let before: Vec<(Corner, f64)> = Corner::ALL.iter().map(|c| (*c, angle_deg(s, *c))).collect();
    run(s, MS * 1500, |t| {
        fed(t);
        t.set_control(
            id,
            Control::PositionVoltage {
                position_rot: 2.0,
                velocity_rps: 0.0,
                feedforward_v: 0.0,
            },
        )
        .unwrap();
    });
    let st = t.status(id).unwrap();
    assert!((st.position_rot - 2.0).abs() < 0.05, "{st:?}");
    before
        .into_iter()
        .map(|(c, a)| (c, wrap(angle_deg(s, c) - a)))
        .collect()
}

fn turned(moves: &[(Corner, f64)], c: Corner) -> f64 {
    moves.iter().find(|m| m.0 == c).unwrap().1
}

/// 2 rotor rotations through the 150/7:1 steering of an `MK4i`.
const TWO_ROTATIONS_DEG: f64 = 2.0 * 360.0 / (150.0 / 7.0);

#[test]
fn a_spin_talon_turns_its_module_through_the_motor_physics() {
    let mut s = robot(&Scenario::default());
    let moves = turn_spin(&mut s, 2);
    let fl = turned(&moves, Corner::FrontLeft);
    assert!((fl.abs() - TWO_ROTATIONS_DEG).abs() < 1.0, "{moves:?}");
    for c in [Corner::FrontRight, Corner::BackLeft, Corner::BackRight] {
        assert!(turned(&moves, c).abs() < 1e-9, "{moves:?}");
    }
    // The MK4i's steering motor is mounted upside down (the profile: spin_inverted = true):
    // a counter-clockwise rotor turns the module clockwise.
    assert!(fl < 0.0, "{moves:?}");
}

#[test]
fn drive_talons_roll_the_wheels_at_the_kraken_free_speed_per_volt() {
    let mut s = robot(&Scenario::default());
    let ids = [1u8, 3, 5, 7];
    let mut t = s.sim.talons();
    for id in ids {
        let cfg = TalonFxConfig {
            brake: true,
            ..TalonFxConfig::default()
        };
        t.apply_config(id, &cfg).unwrap();
    }
    run(&mut s, MS * 3000, |t| {
        fed(t);
        for id in ids {
            t.set_control(id, Control::Voltage { volts: 6.0 }).unwrap();
        }
    });
    // 6 V of 12 on a Kraken X60 (6000 rpm free): 50 rot/s at the rotor, 6.75:1 to a 4 in wheel.
    let want = 50.0 / 6.75 * std::f64::consts::PI * 0.1016;
    for m in s.sim.truth().modules {
        assert!((m.speed_mps.abs() - want).abs() < 0.05 * want, "{m:?}");
    }
    let st = t.status(1).unwrap();
    assert!((st.velocity_rps - 50.0).abs() < 2.0, "{st:?}");
    assert!((st.motor_voltage_v - 6.0).abs() < 1e-9, "{st:?}");
    assert!(
        st.stator_current_a > 0.0 && st.supply_current_a > 0.0,
        "{st:?}"
    );
}

#[test]
fn every_talon_powers_up_at_factory_defaults_and_keeps_its_configuration() {
    let mut s = robot(&Scenario::default());
    let mut t = s.sim.talons();
    for id in 1..=8 {
        assert_eq!(t.read_config(id).unwrap(), TalonFxConfig::default(), "{id}");
        assert_eq!(t.firmware(id).unwrap().major, 26);
        assert!(matches!(t.frc_lock(id), FrcLock::Unknown(_)));
    }
    let cfg = TalonFxConfig {
        brake: true,
        feedback: FeedbackSource::RemoteCancoder { id: 11 },
        rotor_to_sensor_ratio: 150.0 / 7.0,
        ..TalonFxConfig::default()
    };
    t.apply_config(2, &cfg).unwrap();
    s.sim.lock().power_cycle();
    assert_eq!(t.read_config(2).unwrap(), cfg);
    // Its position is now the CANcoder's (absolute at power-up, continuous).
    run(&mut s, MS * 20, |_| {});
    let cc = s
        .sim
        .cancoders()
        .read(11)
        .unwrap()
        .absolute_position_rotations;
    let pos = t.status(2).unwrap().position_rot;
    assert!((pos - cc).abs() < 1e-9, "{pos} vs CANcoder {cc}");
    // Out of CTRE's range: refused, nothing written.
    let e = t
        .apply_config(
            2,
            &TalonFxConfig {
                rotor_to_sensor_ratio: 0.0,
                ..cfg
            },
        )
        .unwrap_err();
    assert!(matches!(e, CtreError::InvalidConfig(_)), "{e}");
    assert_eq!(t.read_config(2).unwrap(), cfg);
}

#[test]
fn a_stalled_loop_disables_the_talons_by_timeout_and_a_zero_feed_at_once() {
    let mut s = robot(&Scenario::default());
    let mut t = s.sim.talons();
    run(&mut s, MS * 300, |t| {
        fed(t);
        t.set_control(1, Control::DutyCycle { output: 0.5 })
            .unwrap();
    });
    let st = t.status(1).unwrap();
    assert!(
        st.device_enabled && (st.motor_voltage_v - 6.0).abs() < 1e-9,
        "{st:?}"
    );
    // The loop stalls: no more feeds. The last 100 ms feed lapses, the device follows
    // (ENABLE_LATENCY late, as CTRE's simulated Talon does).
    run(&mut s, MS * 250, |_| {});
    let st = t.status(1).unwrap();
    assert!(!st.device_enabled && st.motor_voltage_v == 0.0, "{st:?}");
    assert!(!t.enable_fed());
    // Fed again it drives again; a zero feed stops it without waiting for the timeout.
    run(&mut s, MS * 300, fed);
    assert!(t.status(1).unwrap().device_enabled);
    t.feed_enable(Duration::from_secs(10)).unwrap();
    t.feed_enable(Duration::ZERO).unwrap();
    assert!(!t.enable_fed());
    run(&mut s, MS * 100, |_| {});
    let st = t.status(1).unwrap();
    assert!(!st.device_enabled && st.motor_voltage_v == 0.0, "{st:?}");
}

#[test]
fn inverted_spin_turns_the_module_the_other_way_for_the_same_command() {
    let healthy = turned(
        &turn_spin(&mut robot(&Scenario::default()), 2),
        Corner::FrontLeft,
    );
    let faulty = turned(
        &turn_spin(&mut robot(&scenario("inverted_spin")), 2),
        Corner::FrontLeft,
    );
    assert!(
        (healthy + faulty).abs() < 1.0 && healthy.abs() > 10.0,
        "{healthy} vs {faulty}"
    );
}

#[test]
fn inverted_drive_rolls_the_wheel_backwards() {
    let speed = |sc: &Scenario| {
        let mut s = robot(sc);
        run(&mut s, MS * 1000, |t| {
            fed(t);
            t.set_control(7, Control::Voltage { volts: 3.0 }).unwrap();
        });
        let m = s.sim.truth().modules;
        m.iter()
            .find(|m| m.corner == Corner::BackRight)
            .unwrap()
            .speed_mps
    };
    let (healthy, faulty) = (
        speed(&Scenario::default()),
        speed(&scenario("inverted_drive")),
    );
    assert!(
        healthy > 0.5 && (healthy + faulty).abs() < 1e-6,
        "{healthy} vs {faulty}"
    );
}

#[test]
fn swapped_corners_move_the_other_module() {
    let moves = turn_spin(&mut robot(&scenario("swapped_corners")), 2);
    assert!(turned(&moves, Corner::FrontLeft).abs() < 1e-9, "{moves:?}");
    assert!(
        (turned(&moves, Corner::FrontRight).abs() - TWO_ROTATIONS_DEG).abs() < 1.0,
        "{moves:?}"
    );
}

#[test]
fn a_missing_talon_never_answers_and_its_requests_go_nowhere() {
    let mut s = robot(&scenario("missing"));
    let mut t = s.sim.talons();
    let e = t.status(3).unwrap_err();
    assert!(matches!(e, CtreError::NotResponding { id: 3, .. }), "{e}");
    assert!(t.read_config(3).is_err() && t.firmware(3).is_err());
    // Sending is fire-and-forget, as with CTRE's runtime: no error, no motion.
    run(&mut s, MS * 500, |t| {
        fed(t);
        t.set_control(3, Control::Voltage { volts: 6.0 }).unwrap();
    });
    let fr = s.sim.truth().modules;
    let fr = fr.iter().find(|m| m.corner == Corner::FrontRight).unwrap();
    assert_eq!(fr.speed_mps, 0.0);
    assert!(t.status(1).is_ok());
}

#[test]
fn a_persisted_configuration_is_what_the_talons_come_up_with() {
    let s = robot(&scenario("persisted_config"));
    let mut t = s.sim.talons();
    let left = t.read_config(2).unwrap();
    assert!(left.clockwise_positive && !left.brake, "{left:?}");
    assert_eq!(left.slot0.kp, 40.0);
    assert_eq!(left.stator_current_limit_a, Some(30.0));
    assert_eq!(left.supply_current_limit_a, None);
    // The drive Talons are factory-fresh; the spin ones keep it across a power cycle until the
    // tool writes its own.
    assert_eq!(t.read_config(1).unwrap(), TalonFxConfig::default());
    s.sim.lock().power_cycle();
    assert_eq!(t.read_config(4).unwrap(), left);
    t.apply_config(4, &TalonFxConfig::default()).unwrap();
    s.sim.lock().power_cycle();
    assert_eq!(t.read_config(4).unwrap(), TalonFxConfig::default());
}

#[test]
fn an_frc_locked_talon_never_enables_however_fed() {
    let mut s = robot(&scenario("frc_locked"));
    let mut t = s.sim.talons();
    run(&mut s, MS * 500, |t| {
        fed(t);
        t.set_control(6, Control::DutyCycle { output: 0.3 })
            .unwrap();
        t.set_control(5, Control::DutyCycle { output: 0.3 })
            .unwrap();
    });
    let locked = t.status(6).unwrap();
    assert!(
        !locked.device_enabled && !locked.robot_enabled,
        "{locked:?}"
    );
    assert_eq!(locked.motor_voltage_v, 0.0);
    assert!(t.status(5).unwrap().device_enabled);
    // The lock itself is not readable (CTRE's simulated Talon does not publish SPN 830 either).
    assert!(matches!(t.frc_lock(6), FrcLock::Unknown(_)));
    assert_eq!(s.sim.lock().talon_frc_locked(6), Some(true));
}

#[test]
fn the_pigeon_2_reads_the_chassis_yaw_ccw_positive_in_degrees() {
    let s = robot(&Scenario::default());
    let mut p = s.sim.pigeon2();
    assert_eq!(p.read(1).unwrap().yaw_deg, 0.0);
    s.sim.lock().turn_robot_by_hand(0.5);
    let r = p.read(1).unwrap();
    assert!((r.yaw_deg - 0.5f64.to_degrees()).abs() < 1e-9, "{r:?}");
    // Continuous past a full turn.
    s.sim.lock().turn_robot_by_hand(std::f64::consts::TAU);
    assert!((p.read(1).unwrap().yaw_deg - 360.0 - 0.5f64.to_degrees()).abs() < 1e-9);
    // Mount pose: kept in the device, across a power cycle; one that says upside down (while
    // it is mounted flat) negates the yaw.
    assert_eq!(p.mount_pose(1).unwrap(), MountPose::default());
    let flipped = MountPose {
        roll_deg: 180.0,
        ..MountPose::default()
    };
    p.set_mount_pose(1, flipped).unwrap();
    s.sim.lock().power_cycle();
    assert_eq!(p.mount_pose(1).unwrap(), flipped);
    s.sim.lock().turn_robot_by_hand(0.25);
    assert!((p.read(1).unwrap().yaw_deg + 0.25f64.to_degrees()).abs() < 1e-9);
    assert!(matches!(p.read(2), Err(CtreError::NotResponding { .. })));
    assert_eq!(p.firmware(1).unwrap().major, 26);
}

#[test]
fn a_driven_turn_shows_on_the_pigeon_2() {
    let mut s = robot(&Scenario::default());
    // Every wheel tangent (a person lines them up), then the drive Talons push: the robot spins.
    let corners: Vec<(Corner, f64, f64)> = s
        .sim
        .lock()
        .spec()
        .modules
        .iter()
        .map(|m| (m.corner, m.x_m, m.y_m))
        .collect();
    for (c, x, y) in &corners {
        s.sim
            .lock()
            .set_module_angle_by_hand(*c, y.atan2(*x) + std::f64::consts::FRAC_PI_2);
    }
    run(&mut s, MS * 1000, |t| {
        fed(t);
        for id in [1, 3, 5, 7] {
            t.set_control(id, Control::Voltage { volts: 2.0 }).unwrap();
        }
    });
    let truth = s.sim.truth();
    let yaw = s.sim.pigeon2().read(1).unwrap();
    assert!(truth.pose.heading.abs() > 0.5, "{truth:?}");
    assert!(
        (yaw.yaw_deg - truth.pose.heading.to_degrees()).abs() < 1e-6,
        "{yaw:?}"
    );
    assert!((yaw.yaw_rate_dps - truth.speeds.omega.to_degrees()).abs() < 1e-6);
}

#[test]
fn a_robot_wide_silence_silences_cancoders_talons_and_the_pigeon_2() {
    let sc = Scenario::parse(
        "silent.toml",
        "description = \"quiet\"\n[[fault]]\nkind = \"bus_silent_after_ms\"\nms = 500\n",
    )
    .unwrap();
    let mut s = robot(&sc);
    let (mut t, mut c, mut p) = (s.sim.talons(), s.sim.cancoders(), s.sim.pigeon2());
    assert!(t.status(2).is_ok() && c.read(11).is_ok() && c.config(11).is_ok());
    assert!(p.read(1).is_ok());
    run(&mut s, MS * 600, |_| {});
    for e in [
        t.status(2).map(|_| ()).unwrap_err(),
        t.read_config(2).map(|_| ()).unwrap_err(),
        c.read(11).map(|_| ()).unwrap_err(),
        c.config(11).map(|_| ()).unwrap_err(),
        p.read(1).map(|_| ()).unwrap_err(),
    ] {
        assert!(matches!(e, CtreError::NotResponding { .. }), "{e}");
    }
    // The seed robot's in-process CANcoders fall silent the same way.
    let mut seed = in_process(SimSpec::seed_robot(), &sc).unwrap();
    let mut cc = seed.sim.cancoders();
    assert!(cc.read(20).is_ok());
    let end = seed.bus.now() + MS * 600;
    while seed.bus.now() < end {
        let _ = seed.bus.recv(end.saturating_sub(seed.bus.now())).unwrap();
    }
    assert!(matches!(cc.read(20), Err(CtreError::NotResponding { .. })));
}

#[test]
fn every_talon_scenario_builds_on_the_ctre_robot_and_is_refused_on_a_spark_robot() {
    let dir = root().join("tests/scenarios/talonfx");
    let mut names = Vec::new();
    for p in std::fs::read_dir(&dir).unwrap() {
        let p = p.unwrap().path();
        let s = Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.description.is_some() && s.true_offset_rotations.is_empty());
        in_process(spec(), &s).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        if ["missing", "inverted_spin", "inverted_drive", "frc_locked"].contains(&name.as_str()) {
            let e = in_process(SimSpec::seed_robot(), &s)
                .err()
                .unwrap()
                .to_string();
            assert!(
                e.starts_with(&format!("{}:", p.display())) && e.contains("Talon FX"),
                "{e}"
            );
        }
        names.push(name);
    }
    names.sort();
    assert_eq!(
        names,
        [
            "frc_locked",
            "inverted_drive",
            "inverted_spin",
            "missing",
            "persisted_config",
            "swapped_corners"
        ]
    );
}

#[test]
fn talon_scenario_mistakes_name_file_line_and_column() {
    let err = |src: &str| Scenario::parse("s.toml", src).unwrap_err().to_string();
    let e = err(
        "[[fault]]\nkind = \"persisted_config\"\ndevice = \"talonfx:2\"\nconfig = { kq = 1.0 }\n",
    );
    assert!(
        e.starts_with("s.toml:4:12: ") && e.contains("unknown Talon FX setting `kq`"),
        "{e}"
    );
    let e = err(
        "[[fault]]\nkind = \"persisted_config\"\ndevice = \"talonfx:2\"\nconfig = { kp = -1.0 }\n",
    );
    assert!(e.starts_with("s.toml:4:10: ") && e.contains("kP"), "{e}");
    let e = err(
        "[[fault]]\nkind = \"persisted_config\"\ndevice = \"talonfx:2\"\nconfig = { brake = 1 }\n",
    );
    assert!(
        e.starts_with("s.toml:4:20: ") && e.contains("true or false"),
        "{e}"
    );
    let e = err("[[fault]]\nkind = \"persisted_config\"\ndevice = \"talonfx:2\"\n");
    assert!(
        e.starts_with("s.toml:2:8: ") && e.contains("needs `config`"),
        "{e}"
    );
    let e = err("[[fault]]\nkind = \"frc_locked\"\ndevice = \"spark:2\"\n");
    assert!(
        e.starts_with("s.toml:3:10: ") && e.contains("talonfx:N"),
        "{e}"
    );
    let e = err("[[fault]]\nkind = \"missing\"\ndevice = \"talonfx:63\"\n");
    assert!(e.starts_with("s.toml:3:10: ") && e.contains("0–62"), "{e}");
    let e =
        err("[[fault]]\nkind = \"frc_locked\"\ndevice = \"talonfx:2\"\nconfig = { kp = 1.0 }\n");
    assert!(
        e.starts_with("s.toml:4:10: ") && e.contains("only applies"),
        "{e}"
    );
    // A Talon fault on corners whose motors are SPARKs is a mistake, said so.
    let sc = Scenario::parse(
        "s.toml",
        "[[fault]]\nkind = \"frc_locked\"\ncorners = [\"front_left\"]\n",
    )
    .unwrap();
    let e = in_process(SimSpec::seed_robot(), &sc)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.starts_with("s.toml:3:11: ") && e.contains("Talon FX"),
        "{e}"
    );
}

#[test]
fn swerve_gyro_under_sim_reads_the_simulated_pigeon_2() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(["gyro", "--sim", "--json", "--duration", "0.5", "--profile"])
        .arg(root().join("profiles/mk4i-kraken-pigeon2.toml"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["kind"], "pigeon2", "{v}");
    assert_eq!(v["status"], "ok", "{v}");
    assert!(v["samples"].as_u64().unwrap() > 0, "{v}");
}

#[test]
fn a_spin_talon_on_its_remote_cancoder_turns_the_module_to_a_module_angle() {
    let mut s = robot(&Scenario::default());
    let mut t = s.sim.talons();
    let (turned, moved) = support::ctre_robot::remote_cancoder_turn(&mut s, &mut t, 150);
    // 0.1 module rotation counter-clockwise: 36°.
    assert!((turned - 36.0).abs() < 1.0, "turned {turned}°");
    assert!((moved - 0.1).abs() < 0.003, "{moved}");
}
