//! The Phoenix 6 backend against CTRE's own simulated CANcoders (the `*_Sim` libraries that
//! `CTR_TARGET=Simulation` selects in CTRE's Python), compared with what `model.rs` predicts.
//!
//! Needs CTRE's `phoenix6` Python package (or CTRE's system install): set `SWERVE_PHOENIX_LIB` to
//! the package directory (e.g. `.venv-phoenix/lib/python3.11/site-packages/phoenix6`), or have a
//! `python3` on PATH that has `phoenix6`. Without it each test prints that it skipped and why;
//! with env `CI` set it fails instead.
//!
//! CTRE's runtime is one per process, so every test shares it; each test uses its own CANcoder
//! IDs so they can run in parallel. CTRE's simulation keeps device configs in `./ctre_sim/`, so
//! the process works in a scratch directory under the target dir, wiped first (factory-fresh
//! devices every run).

#![allow(clippy::float_cmp)] // exact on purpose: positions are whole 1/4096 counts

mod support;

use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::Duration;

use swerve_bringup::devices::ctre_phoenix::phoenix::PhoenixBackend;
use swerve_bringup::devices::ctre_phoenix::{
    CancoderBackend, CancoderSimInputs, CtreError, MagnetConfig, MagnetHealth, SensorDirection,
    model,
};

const C: f64 = model::ROTATIONS_PER_COUNT;
const CCW: SensorDirection = SensorDirection::CounterClockwisePositive;
const CW: SensorDirection = SensorDirection::ClockwisePositive;

static BACKEND: OnceLock<Result<Mutex<PhoenixBackend>, String>> = OnceLock::new();

fn sim(test: &str) -> Option<MutexGuard<'static, PhoenixBackend>> {
    support::phoenix_sim(&BACKEND, "ctre_phoenix_sim", test)
}

fn cfg(offset: f64, direction: SensorDirection, disc: f64) -> MagnetConfig {
    MagnetConfig {
        magnet_offset_rotations: offset,
        sensor_direction: direction,
        discontinuity_point_rotations: disc,
    }
}

/// Sets `raw`, reads, and checks CTRE's answer against the model, exactly.
fn check_position(b: &mut PhoenixBackend, id: u8, raw: f64, config: &MagnetConfig) {
    b.set_raw_position(id, raw).unwrap();
    let got = b.read(id).unwrap().absolute_position_rotations;
    let want = model::absolute_position(raw, config);
    assert!(
        got.to_bits() == want.to_bits(),
        "raw {raw} with {config:?}: CTRE reads {got} ({} counts), model predicts {want} ({} counts)",
        got * 4096.0,
        want * 4096.0
    );
}

const RAWS: [f64; 9] = [-0.2, 0.0, 0.1, 0.25, 0.3, 0.5, 0.9, 0.999_9, 1.3];
const OFFSETS: [f64; 8] = [-1.0, -0.7, -0.25, 0.0, 0.25, 0.654_321, 0.7, 1.0];

fn check_discontinuity_point(test: &str, id: u8, disc: f64) {
    let Some(mut b) = sim(test) else { return };
    for direction in [CCW, CW] {
        for offset in OFFSETS {
            let config = cfg(offset, direction, disc);
            b.write_config(id, &config).unwrap();
            assert_eq!(b.config(id).unwrap(), model::stored_config(&config));
            for raw in RAWS {
                check_position(&mut b, id, raw, &config);
            }
        }
    }
}

#[test]
fn ctre_measurement_raw_0_1_with_offset_0_25_reads_0_35009765625() {
    let Some(mut b) = sim("ctre_measurement") else {
        return;
    };
    let config = cfg(0.25, CCW, 0.5);
    b.write_config(1, &config).unwrap();
    b.set_raw_position(1, 0.1).unwrap();
    let got = b.read(1).unwrap().absolute_position_rotations;
    assert_eq!(got.to_bits(), 0.350_097_656_25f64.to_bits(), "{got}");
    assert_eq!(
        got.to_bits(),
        model::absolute_position(0.1, &config).to_bits()
    );
}

#[test]
fn discontinuity_point_0_both_directions_wrapping_offsets() {
    check_discontinuity_point("discontinuity_point_0", 10, 0.0);
}

#[test]
fn discontinuity_point_0_5_both_directions_wrapping_offsets() {
    check_discontinuity_point("discontinuity_point_0_5", 11, 0.5);
}

#[test]
fn discontinuity_point_1_both_directions_wrapping_offsets() {
    check_discontinuity_point("discontinuity_point_1", 12, 1.0);
}

#[test]
fn quantisation_edges_match_the_model() {
    let Some(mut b) = sim("quantisation_edges") else {
        return;
    };
    let id = 13;
    // Sensor rounding: halves away from zero, just below and above half a count.
    let config = cfg(0.0, CCW, 1.0);
    b.write_config(id, &config).unwrap();
    for raw in [
        0.5 * C,
        1.5 * C,
        2.5 * C,
        -0.5 * C,
        0.000_122_07,
        0.000_122_071,
    ] {
        check_position(&mut b, id, raw, &config);
    }
    // Per-term rounding, offset truncation, off-grid discontinuity points.
    for config in [
        cfg(0.0001, CCW, 0.5),
        cfg(0.000_15, CCW, 0.5),
        cfg(-1.5 * C, CW, 0.5),
        cfg(0.299_804_68, CCW, 1.0),
        cfg(0.0, CCW, 0.300_01),
        cfg(0.0, CCW, 0.3001),
        cfg(0.0, CW, 0.3003),
        cfg(0.123, CW, 1e-7),
    ] {
        b.write_config(id, &config).unwrap();
        assert_eq!(b.config(id).unwrap(), model::stored_config(&config));
        for raw in [0.0001, 0.000_15, 0.3, 1228.0 * C, 1229.0 * C, 0.7] {
            check_position(&mut b, id, raw, &config);
        }
    }
}

#[test]
fn config_reads_back_exactly_what_the_model_says_is_stored() {
    let Some(mut b) = sim("config_readback") else {
        return;
    };
    let id = 14;
    // Exact counts round-trip, including ones CTRE's 6-digit serialiser would lose a count on.
    for k in [-4095i32, -4092, -2867, -1, 1, 3, 9, 1228, 2680, 4092, 4095] {
        let config = cfg(f64::from(k) * C, CW, f64::from(k.abs()) * C);
        b.write_config(id, &config).unwrap();
        let read = b.config(id).unwrap();
        assert_eq!(read, config, "offset {k} counts");
        assert_eq!(read, model::stored_config(&config));
    }
    // Off-grid values read back quantised; +1 reads back as -1.
    for config in [
        cfg(0.654_321, CCW, 0.300_01),
        cfg(1.0, CW, 0.5),
        cfg(-0.7, CCW, 0.299_805),
    ] {
        b.write_config(id, &config).unwrap();
        assert_eq!(
            b.config(id).unwrap(),
            model::stored_config(&config),
            "{config:?}"
        );
    }
    assert_eq!(
        b.config(id).unwrap().discontinuity_point_rotations,
        1229.0 * C
    );
}

#[test]
fn invalid_config_is_refused_and_nothing_is_written() {
    let Some(mut b) = sim("invalid_config") else {
        return;
    };
    let id = 15;
    let good = cfg(0.125, CW, 0.75);
    b.write_config(id, &good).unwrap();
    for bad in [
        cfg(1.5, CCW, 0.5),
        cfg(f64::NAN, CCW, 0.5),
        cfg(0.0, CCW, -0.2),
    ] {
        assert!(matches!(
            b.write_config(id, &bad),
            Err(CtreError::InvalidConfig(_))
        ));
    }
    assert!(matches!(
        b.write_magnet_offset(id, -1.01),
        Err(CtreError::InvalidConfig(_))
    ));
    assert_eq!(b.config(id).unwrap(), good);
    assert_eq!(b.read(63).unwrap_err(), CtreError::InvalidId(63));
}

#[test]
fn write_magnet_offset_changes_only_the_offset() {
    let Some(mut b) = sim("write_magnet_offset") else {
        return;
    };
    let id = 16;
    b.write_config(id, &cfg(0.0, CW, 1.0)).unwrap();
    b.write_magnet_offset(id, -0.375).unwrap();
    assert_eq!(b.config(id).unwrap(), cfg(-0.375, CW, 1.0));
    // `probe`'s drift check: the profile's offset agrees with the device-resident one...
    assert!(model::offsets_agree(
        -0.375,
        b.config(id).unwrap().magnet_offset_rotations
    ));
    // ...until a factory reset (offset 0) or a hand edit.
    b.write_magnet_offset(id, 0.0).unwrap();
    assert_eq!(b.config(id).unwrap(), cfg(0.0, CW, 1.0));
    assert!(!model::offsets_agree(
        -0.375,
        b.config(id).unwrap().magnet_offset_rotations
    ));
}

/// What `offsets --write-device` does: measure, compute the zeroing offset, write it into the
/// device, and the same magnet angle then reads zero.
#[test]
fn zeroing_offset_written_to_the_device_makes_the_angle_read_zero() {
    let Some(mut b) = sim("zeroing_offset") else {
        return;
    };
    let id = 17;
    for (direction, disc, start_offset) in [(CCW, 0.5, 0.0), (CW, 1.0, 0.3), (CCW, 1.0, -0.9)] {
        for raw in [0.0, 0.137, 0.5, 0.861, -0.42] {
            let current = cfg(start_offset, direction, disc);
            b.write_config(id, &current).unwrap();
            b.set_raw_position(id, raw).unwrap();
            let measured = b.read(id).unwrap().absolute_position_rotations;
            let offset = model::zeroing_offset(measured, &current);
            b.write_magnet_offset(id, offset).unwrap();
            let after = b.read(id).unwrap().absolute_position_rotations;
            assert_eq!(after, 0.0, "raw {raw} {current:?} -> offset {offset}");

            // The profile's `device` convention: read with MagnetOffset 0, write minus that.
            b.write_magnet_offset(id, 0.0).unwrap();
            let forward = b.read(id).unwrap().absolute_position_rotations;
            let offset = model::device_offset_for_forward_reading(forward);
            b.write_magnet_offset(id, offset).unwrap();
            assert_eq!(b.read(id).unwrap().absolute_position_rotations, 0.0);
            assert!(model::offsets_agree(
                b.config(id).unwrap().magnet_offset_rotations,
                offset
            ));
        }
    }
}

#[test]
fn magnet_health_follows_the_simulated_magnet() {
    let Some(mut b) = sim("magnet_health") else {
        return;
    };
    let id = 18;
    for health in [
        MagnetHealth::Red,
        MagnetHealth::Orange,
        MagnetHealth::Invalid,
        MagnetHealth::Green,
    ] {
        b.set_magnet_health(id, health).unwrap();
        assert_eq!(b.read(id).unwrap().magnet_health, health);
    }
}

#[test]
fn velocity_is_signed_by_sensor_direction_within_one_step() {
    let Some(mut b) = sim("velocity") else { return };
    let id = 19;
    for direction in [CCW, CW] {
        b.write_config(id, &cfg(0.0, direction, 0.5)).unwrap();
        for rps in [0.1, 1.2345, -3.3, 25.0] {
            b.set_raw_velocity(id, rps).unwrap();
            let got = b.read(id).unwrap().velocity_rps;
            let want = model::velocity(rps, direction);
            assert!(
                (got - want).abs() <= model::VELOCITY_RESOLUTION_RPS,
                "{rps} rps {direction}: CTRE {got}, model {want}"
            );
        }
    }
}

#[test]
fn firmware_and_timestamps() {
    let Some(mut b) = sim("firmware") else { return };
    let id = 20;
    let fw = b.firmware(id).unwrap();
    // Phoenix 6 firmware is versioned by season year (23.x and later).
    assert!(fw.major >= 23, "{fw}");
    let reading = b.read(id).unwrap();
    let now = b.now();
    assert!(
        reading.timestamp <= now,
        "{:?} after {now:?}",
        reading.timestamp
    );
    assert!(now.saturating_sub(reading.timestamp) < Duration::from_secs(1));
    assert!(b.is_simulation());
    assert_eq!(b.name(), "phoenix6 simulation");
}

/// CTRE's runtime prints progress lines; they must reach standard error, never standard output
/// (where they would corrupt `--json`). Runs the runtime in a child process (this test binary,
/// re-run with a marker variable) and looks at both streams.
#[test]
fn phoenix_messages_go_to_stderr_not_stdout() {
    if sim("stdout_clean").is_none() {
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "child_reads_one_cancoder",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_MARKER, "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "child failed:\n{stdout}\n{stderr}");
    assert!(
        stdout.contains("CHILD READ"),
        "child did not run:\n{stdout}"
    );
    assert!(
        !stdout.contains("[phoenix"),
        "CTRE wrote to stdout:\n{stdout}"
    );
    assert!(
        stderr.contains("[phoenix"),
        "CTRE's messages vanished:\n{stderr}"
    );
}

const CHILD_MARKER: &str = "SWERVE_CTRE_STDOUT_CHILD";

/// Not a test of its own: the child process of `phoenix_messages_go_to_stderr_not_stdout`.
#[test]
#[ignore = "child process of phoenix_messages_go_to_stderr_not_stdout"]
fn child_reads_one_cancoder() {
    if std::env::var_os(CHILD_MARKER).is_none() {
        return;
    }
    let Some(mut b) = sim("child") else { return };
    let r = b.read(21).unwrap();
    println!("CHILD READ {}", r.absolute_position_rotations);
}
