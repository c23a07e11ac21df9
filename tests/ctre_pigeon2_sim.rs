//! The Pigeon 2 through the Phoenix 6 backend, against CTRE's own simulated Pigeon 2 (the
//! `*_Sim` libraries; `libCTRE_SimProPigeon2.so`), as `tests/ctre_phoenix_sim.rs` does for the
//! CANcoders: yaw (continuous, counter-clockwise positive: CTRE `hardware/pigeon2.py`), the
//! mount pose read back, firmware and faults, and the heading source every procedure reads.
//!
//! Needs CTRE's `phoenix6` (see `tests/ctre_phoenix_sim.rs`); without it each test prints that
//! it skipped and why; with env `CI` set it fails instead. The process works in a scratch
//! directory (CTRE's simulation keeps configs in `./ctre_sim/`), wiped first.

mod support;

use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::Duration;

use swerve_bringup::devices::ctre_phoenix::CtreError;
use swerve_bringup::devices::ctre_phoenix::phoenix::PhoenixBackend;
use swerve_bringup::devices::ctre_phoenix::pigeon2::{MountPose, Pigeon2Backend, Pigeon2SimInputs};

static BACKEND: OnceLock<Result<Mutex<PhoenixBackend>, String>> = OnceLock::new();

fn sim(test: &str) -> Option<MutexGuard<'static, PhoenixBackend>> {
    support::phoenix_sim(&BACKEND, "ctre_pigeon2_sim", test)
}

#[test]
fn yaw_follows_raw_yaw_counter_clockwise_and_continuous() {
    let Some(mut b) = sim("yaw") else { return };
    let id = 3;
    b.set_supply_voltage(id, 12.0).unwrap();
    let mut seen = Vec::new();
    // Steps under 180°: CTRE integrates RawYaw changes by the shortest way round, as a real
    // gyro samples fast enough never to see more between samples.
    for raw in [0.0, 90.0, 170.0, 250.0, 330.0, 400.0, 300.0, 150.0, -20.0] {
        b.set_raw_yaw(id, raw).unwrap();
        let r = b.read(id).unwrap();
        seen.push((raw, r.yaw_deg));
    }
    let base = seen[0].1;
    for (raw, yaw) in &seen {
        // The device integrates RawYaw changes: the reading moves with it, never wrapped.
        assert!(
            (yaw - base - raw).abs() < 0.05,
            "RawYaw {raw} read {yaw} (first read {base}): {seen:?}"
        );
    }
}

#[test]
fn mount_pose_reads_back_what_was_written_and_firmware_and_faults_answer() {
    let Some(mut b) = sim("mount_pose") else {
        return;
    };
    let id = 4;
    b.set_supply_voltage(id, 12.0).unwrap();
    assert_eq!(
        b.mount_pose(id).unwrap(),
        MountPose::default(),
        "factory default"
    );
    let pose = MountPose {
        yaw_deg: 90.0,
        pitch_deg: 0.0,
        roll_deg: -180.0,
    };
    b.set_mount_pose(id, pose).unwrap();
    let read = b.mount_pose(id).unwrap();
    // CTRE stores single precision.
    for (r, w) in [
        (read.yaw_deg, pose.yaw_deg),
        (read.pitch_deg, pose.pitch_deg),
        (read.roll_deg, pose.roll_deg),
    ] {
        assert!((r - w).abs() < 1e-3, "wrote {pose:?}, read {read:?}");
    }
    let e = b
        .set_mount_pose(
            id,
            MountPose {
                yaw_deg: 400.0,
                ..pose
            },
        )
        .unwrap_err();
    assert!(matches!(e, CtreError::InvalidConfig(_)), "{e}");
    let fw = b.firmware(id).unwrap();
    assert!(fw.major >= 24, "{fw}");
    let faults = b.faults(id).unwrap();
    assert!(
        !faults.active.contains(&"Hardware"),
        "a simulated Pigeon 2 has no hardware fault: {faults:?}"
    );
}

#[test]
fn the_heading_source_reads_the_pigeon2_ccw_and_continuous_through_the_runtime() {
    use swerve_bringup::bringup::heading::{GyroState, HeadingSource, Pigeon2Heading};
    let Some(mut inputs) = sim("heading_source") else {
        return;
    };
    let id = 5;
    inputs.set_supply_voltage(id, 12.0).unwrap();
    inputs.set_raw_yaw(id, 0.0).unwrap();
    // A second handle on the same (process-wide) runtime, owned by the heading source.
    let reader = PhoenixBackend::open_simulation().unwrap();
    let mut h = Pigeon2Heading::new(id, Box::new(reader));
    assert_eq!(h.kind(), "pigeon2");
    let first = h.read(Duration::ZERO);
    let base = first.heading_rad.unwrap_or_else(|| panic!("{first:?}"));
    for (k, raw) in [60.0, 120.0, 180.0, 240.0].into_iter().enumerate() {
        inputs.set_raw_yaw(id, raw).unwrap();
        let r = h.read(Duration::from_millis(100 * (k as u64 + 1)));
        assert_eq!(r.state, GyroState::Ok, "{r:?}");
        let got = (r.heading_rad.unwrap() - base).to_degrees();
        assert!((got - raw).abs() < 0.05, "RawYaw {raw} read {got}: {r:?}");
    }
    // probe's details: firmware, the mount pose read back, faults.
    let d = h.details(Duration::ZERO);
    assert!(d.firmware.is_some(), "{d:?}");
    assert!(
        d.mount_pose.as_deref().unwrap().starts_with("yaw 0.0°"),
        "{d:?}"
    );
    assert!(d.faults.is_empty(), "{d:?}");
}
