//! `--sim --ctre-sim`: the simulated CTRE robot (`profiles/mk4i-kraken-pigeon2.toml`) with CTRE's
//! own simulated Talon FXs and Pigeon 2 (`sim::ctre_devices`), one Phoenix 6 runtime for all,
//! the simulator's physics turning them: CTRE's `MotorVoltage` drives the simulator's motor, whose
//! rotor goes back to CTRE's device as `RawRotorPosition` / `RotorVelocity`; the chassis yaw is
//! the Pigeon's `RawYaw`. The scenario's faults CTRE cannot show (a missing, an FRC-locked Talon)
//! are kept by the glue.
//!
//! Needs CTRE's `phoenix6` (see `tests/ctre_phoenix_sim.rs`); without it each test prints that
//! it skipped and why; with env `CI` set it fails instead.

// Exact zeros and stored values are meant exactly (a disabled bridge is 0 V, not nearly).
#![allow(clippy::float_cmp)]

mod support;

use std::sync::{Mutex, OnceLock};
use std::time::Duration;

use swerve_bringup::can::Bus;
use swerve_bringup::devices::ctre_phoenix::CtreError;
use swerve_bringup::devices::ctre_phoenix::phoenix::PhoenixBackend;
use swerve_bringup::devices::ctre_phoenix::pigeon2::Pigeon2Backend;
use swerve_bringup::devices::ctre_phoenix::talonfx::{
    Control, Slot0, TalonFxBackend, TalonFxConfig,
};
use swerve_bringup::sim::ctre_devices::{CtreSimPigeon2, CtreSimTalons};
use swerve_bringup::sim::{Corner, InProcessSim, Scenario, SimSpec, in_process};

static BACKEND: OnceLock<Result<Mutex<PhoenixBackend>, String>> = OnceLock::new();

const MS: Duration = Duration::from_millis(1);

fn robot(scenario: &str) -> InProcessSim {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let loaded =
        swerve_bringup::profile::load(&root.join("profiles/mk4i-kraken-pigeon2.toml")).unwrap();
    let spec = SimSpec::from_profile(&loaded.profile).unwrap().0;
    let sc = if scenario.is_empty() {
        Scenario::default()
    } else {
        Scenario::load(&root.join(format!("tests/scenarios/talonfx/{scenario}.toml"))).unwrap()
    };
    in_process(spec, &sc).unwrap()
}

use support::ctre_robot::angle_deg;

#[test]
fn ctres_talon_turns_the_simulated_module_through_our_motor_physics() {
    let Some(_runtime) = support::phoenix_sim(&BACKEND, "ctre_sim_robot", "talon") else {
        return;
    };
    let mut s = robot("");
    let mut t = CtreSimTalons::open(s.sim.clone()).unwrap();
    let id = 2;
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
    let before = angle_deg(&s, Corner::FrontLeft);
    // The control loop, one 10 ms simulated period per step (CTRE's device runs in real time
    // beside it; its input is the rotor the simulator reports).
    let mut st = t.status(id).unwrap();
    for _ in 0..400 {
        t.feed_enable(MS * 100).unwrap();
        t.set_control(
            id,
            Control::PositionVoltage {
                position_rot: 2.0,
                velocity_rps: 0.0,
                feedforward_v: 0.0,
            },
        )
        .unwrap();
        st = t.status(id).unwrap();
        if (st.position_rot - 2.0).abs() < 0.02 && st.velocity_rps.abs() < 0.05 {
            break;
        }
        let next = s.bus.now() + MS * 10;
        while s.bus.now() < next {
            let _ = s.bus.recv(next.saturating_sub(s.bus.now())).unwrap();
        }
    }
    assert!((st.position_rot - 2.0).abs() < 0.05, "{st:?}");
    let turned = angle_deg(&s, Corner::FrontLeft) - before;
    // 2 rotor rotations through 150/7:1, clockwise (the MK4i's spin motor is upside down).
    let want = -2.0 * 360.0 / (150.0 / 7.0);
    assert!(
        (turned - want).abs() < 1.5,
        "turned {turned}°, want {want}°"
    );
    t.set_control(id, Control::Neutral).unwrap();
    t.feed_enable(Duration::ZERO).unwrap();
}

#[test]
fn ctres_pigeon_2_reads_the_simulated_chassis_yaw() {
    let Some(_runtime) = support::phoenix_sim(&BACKEND, "ctre_sim_robot", "pigeon") else {
        return;
    };
    let s = robot("");
    let mut p = CtreSimPigeon2::open(s.sim.clone()).unwrap();
    let start = p.read(1).unwrap().yaw_deg;
    s.sim.lock().turn_robot_by_hand(0.5);
    let r = p.read(1).unwrap();
    assert!(
        (r.yaw_deg - start - 0.5f64.to_degrees()).abs() < 0.05,
        "CTRE's Pigeon 2 read {r:?} (started at {start})"
    );
    assert_eq!(p.firmware(1).unwrap().major, 26);
}

#[test]
fn faults_ctres_simulation_cannot_show_are_kept_by_the_glue() {
    let Some(_runtime) = support::phoenix_sim(&BACKEND, "ctre_sim_robot", "faults") else {
        return;
    };
    let s = robot("missing");
    let mut t = CtreSimTalons::open(s.sim.clone()).unwrap();
    assert!(matches!(
        t.status(3),
        Err(CtreError::NotResponding { id: 3, .. })
    ));
    t.set_control(3, Control::Voltage { volts: 1.0 }).unwrap();
    let s = robot("frc_locked");
    let mut t = CtreSimTalons::open(s.sim.clone()).unwrap();
    t.set_control(6, Control::DutyCycle { output: 0.3 })
        .unwrap();
    for _ in 0..30 {
        t.feed_enable(MS * 100).unwrap();
        std::thread::sleep(MS * 10);
    }
    let st = t.status(6).unwrap();
    assert!(!st.device_enabled && st.motor_voltage_v == 0.0, "{st:?}");
    t.set_control(6, Control::Neutral).unwrap();
    t.feed_enable(Duration::ZERO).unwrap();
}

fn swerve(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    std::process::Command::new(env!("CARGO_BIN_EXE_swerve"))
        .current_dir(dir)
        .args(args)
        .arg("--profile")
        .arg(root.join("profiles/mk4i-kraken-pigeon2.toml"))
        .output()
        .unwrap()
}

#[test]
fn swerve_gyro_with_ctre_sim_reads_ctres_simulated_pigeon_2() {
    // The runtime check only (a child process loads its own runtime, in its own directory).
    if support::phoenix_sim(&BACKEND, "ctre_sim_robot", "cli").is_none() {
        return;
    }
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("ctre_sim_robot_cli");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = swerve(
        &dir,
        &["gyro", "--sim", "--ctre-sim", "--json", "--duration", "0.5"],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stderr.contains("CTRE's simulated Pigeon 2"), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(
        (v["kind"].as_str(), v["status"].as_str()),
        (Some("pigeon2"), Some("ok")),
        "{v}"
    );
    // CTRE's simulated devices keep their configuration in the working directory.
    assert!(dir.join("ctre_sim").is_dir());
}

#[test]
fn ctre_sim_needs_sim() {
    let out = swerve(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")),
        &["gyro", "--ctre-sim"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--sim"));
}

#[test]
fn ctres_spin_talon_on_ctres_remote_cancoder_turns_the_module_to_a_module_angle() {
    let Some(_runtime) = support::phoenix_sim(&BACKEND, "ctre_sim_robot", "remote") else {
        return;
    };
    let mut s = robot("");
    let mut t = CtreSimTalons::open(s.sim.clone()).unwrap();
    let (turned, moved) = support::ctre_robot::remote_cancoder_turn(&mut s, &mut t, 300);
    // 0.1 module rotation counter-clockwise: 36° (CTRE's Talon reading CTRE's CANcoder, whose
    // magnet the simulator turns).
    assert!((turned - 36.0).abs() < 1.5, "turned {turned}°");
    assert!((moved - 0.1).abs() < 0.005, "{moved}");
    t.set_control(2, Control::Neutral).unwrap();
    t.feed_enable(Duration::ZERO).unwrap();
}
