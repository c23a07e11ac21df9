//! The Talon FX through the Phoenix 6 backend, against CTRE's own simulated Talon FX
//! (`libCTRE_SimProTalonFX.so`, which `libCTRE_PhoenixTools_Sim.so` needs and the dynamic loader
//! therefore loads first: the order TALONFX.md §1 asks for), as `tests/ctre_pigeon2_sim.rs` does
//! for the Pigeon 2: the configuration round trip, a voltage moving the simulated rotor when the
//! test plays the physics (TALONFX.md §3: read `MotorVoltage`, feed `RawRotorPosition` and
//! `RotorVelocity`), the non-FRC enable timing out, `NeutralOut`, status, faults, firmware.
//!
//! Needs CTRE's `phoenix6` (see `tests/ctre_phoenix_sim.rs`); without it each test prints that
//! it skipped and why; with env `CI` set it fails instead. Each test holds the one backend's
//! lock, so the process-wide enable is never fed by one test while another waits for it to lapse.

mod support;

use std::sync::{Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

use swerve_bringup::devices::ctre_phoenix::CtreError;
use swerve_bringup::devices::ctre_phoenix::phoenix::PhoenixBackend;
use swerve_bringup::devices::ctre_phoenix::talonfx::{
    Control, FeedbackSource, FrcLock, Slot0, TalonFxBackend, TalonFxConfig, TalonFxSimInputs,
};

static BACKEND: OnceLock<Result<Mutex<PhoenixBackend>, String>> = OnceLock::new();

fn sim(test: &str) -> Option<MutexGuard<'static, PhoenixBackend>> {
    support::phoenix_sim(&BACKEND, "ctre_talonfx_sim", test)
}

/// Waits (feeding the enable every 20 ms, as a control loop would) until `done` holds, for at
/// most `limit`; returns whether it did.
fn feeding_until(
    b: &mut PhoenixBackend,
    limit: Duration,
    mut done: impl FnMut(&mut PhoenixBackend) -> bool,
) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        b.feed_enable(Duration::from_millis(100)).unwrap();
        if done(b) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

fn bridge_volts(b: &mut PhoenixBackend, id: u8) -> f64 {
    b.sim_motor_voltage(id).unwrap()
}

#[test]
fn configuration_round_trips_through_ctres_serialisers() {
    let Some(mut b) = sim("config") else { return };
    let id = 11;
    b.set_supply_voltage(id, 12.0).unwrap();
    let before = b.read_config(id).unwrap();
    assert_eq!(
        before.feedback,
        FeedbackSource::Rotor,
        "factory value: {before:?}"
    );
    let want = TalonFxConfig {
        clockwise_positive: true,
        brake: true,
        slot0: Slot0 {
            kp: 64.3,
            ki: 0.0,
            kd: 0.5,
            ks: 0.1,
            kv: 0.124,
            ka: 0.0,
        },
        stator_current_limit_a: Some(60.0),
        supply_current_limit_a: None,
        peak_voltage_v: 12.0,
        feedback: FeedbackSource::RemoteCancoder { id: 21 },
        sensor_to_mechanism_ratio: 1.0,
        rotor_to_sensor_ratio: 150.0 / 7.0,
        continuous_wrap: false,
    };
    b.apply_config(id, &want).unwrap();
    let read = b.read_config(id).unwrap();
    assert!(want.differences(&read).is_empty(), "{read:?}");
    // And back: every field really moves (not a read of a cached copy).
    let other = TalonFxConfig {
        clockwise_positive: false,
        brake: false,
        feedback: FeedbackSource::Rotor,
        stator_current_limit_a: Some(80.0),
        supply_current_limit_a: Some(40.0),
        continuous_wrap: true,
        ..want
    };
    b.apply_config(id, &other).unwrap();
    let read = b.read_config(id).unwrap();
    assert!(other.differences(&read).is_empty(), "{read:?}");
    assert!(!want.differences(&read).is_empty());
    // Out of CTRE's range: refused before anything is written.
    let e = b
        .apply_config(
            id,
            &TalonFxConfig {
                rotor_to_sensor_ratio: 0.0,
                ..want
            },
        )
        .unwrap_err();
    assert!(matches!(e, CtreError::InvalidConfig(_)), "{e}");
    assert!(other.differences(&b.read_config(id).unwrap()).is_empty());
}

#[test]
fn a_voltage_moves_the_simulated_rotor_when_the_physics_are_fed() {
    let Some(mut b) = sim("voltage") else { return };
    let id = 12;
    b.set_supply_voltage(id, 12.0).unwrap();
    b.apply_config(id, &TalonFxConfig::default()).unwrap();
    b.set_raw_rotor_position(id, 0.0).unwrap();
    let start = b.status(id).unwrap().position_rot;
    b.set_control(id, Control::Voltage { volts: 6.0 }).unwrap();
    // The physics, played by the test: a free-running Kraken X60 turns at about 100 rot/s at
    // 12 V (6000 rpm), so rotor speed = volts / 12 × 100 (no load, no inertia).
    let mut rotor = 0.0;
    let mut last = Instant::now();
    let mut physics = |b: &mut PhoenixBackend| -> f64 {
        let v = bridge_volts(b, id);
        let dt = last.elapsed().as_secs_f64().min(0.05);
        last = Instant::now();
        let rps = v / 12.0 * 100.0;
        rotor += rps * dt;
        b.set_rotor_velocity(id, rps).unwrap();
        b.set_raw_rotor_position(id, rotor).unwrap();
        v
    };
    let mut max_volts = 0.0f64;
    let moved = feeding_until(&mut b, Duration::from_secs(10), |b| {
        max_volts = max_volts.max(physics(b));
        b.status(id).unwrap().position_rot - start > 2.0
    });
    let s = b.status(id).unwrap();
    assert!(
        moved,
        "6 V never turned the rotor 2 rotations: max bridge volts {max_volts}, {s:?}"
    );
    assert!(
        (max_volts - 6.0).abs() < 0.5,
        "VoltageOut 6 V: the bridge applied {max_volts} V"
    );
    assert!(s.velocity_rps > 10.0, "{s:?}");
    assert!(s.device_enabled, "{s:?}");
    // Negative volts turn it back (the physics keep running: a Talon limits its current, so a
    // reversal against a spinning rotor's back-EMF is gradual, as on a real motor).
    let turned_at = b.status(id).unwrap().position_rot;
    b.set_control(id, Control::Voltage { volts: -3.0 }).unwrap();
    let mut min_volts = 0.0f64;
    let back = feeding_until(&mut b, Duration::from_secs(10), |b| {
        min_volts = min_volts.min(physics(b));
        min_volts < -2.7 && b.status(id).unwrap().velocity_rps < -10.0
    });
    let s = b.status(id).unwrap();
    assert!(
        back,
        "-3 V never turned the rotor back: min bridge volts {min_volts}, {s:?}"
    );
    assert!(
        (min_volts + 3.0).abs() < 0.5,
        "VoltageOut -3 V: the bridge applied {min_volts} V"
    );
    assert!(s.position_rot < turned_at + 50.0, "{s:?}");
    b.set_control(id, Control::Neutral).unwrap();
    b.feed_enable(Duration::ZERO).unwrap();
}

#[test]
fn the_enable_times_out_when_no_longer_fed_and_zero_disables_at_once() {
    let Some(mut b) = sim("enable") else { return };
    let id = 13;
    b.set_supply_voltage(id, 12.0).unwrap();
    b.apply_config(id, &TalonFxConfig::default()).unwrap();
    b.set_control(id, Control::DutyCycle { output: 0.25 })
        .unwrap();
    assert!(
        feeding_until(&mut b, Duration::from_secs(5), |b| bridge_volts(b, id)
            > 2.5),
        "fed, DutyCycleOut 0.25 of 12 V never reached the bridge"
    );
    assert!(b.enable_fed());
    // Stop feeding: the device must disable on its own once the 100 ms lapse (observed with a
    // generous bound for a loaded machine; never a speed assertion).
    b.feed_enable(Duration::from_millis(100)).unwrap();
    let fed_at = Instant::now();
    let mut disabled_after = None;
    while fed_at.elapsed() < Duration::from_secs(5) {
        if bridge_volts(&mut b, id).abs() < 1e-6 {
            disabled_after = Some(fed_at.elapsed());
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let after = disabled_after.expect("the Talon kept driving 5 s after the last 100 ms feed");
    assert!(
        !b.enable_fed(),
        "the runtime still says enabled {after:?} after the last feed"
    );
    eprintln!("disabled {after:?} after the last 100 ms feed");
    // Fed again, it drives again (the request was never cancelled)…
    assert!(
        feeding_until(&mut b, Duration::from_secs(5), |b| bridge_volts(b, id)
            > 2.5),
        "fed again, the Talon did not drive again"
    );
    // …and a zero feed disables at once, without waiting for the timeout.
    b.feed_enable(Duration::from_secs(10)).unwrap();
    b.feed_enable(Duration::ZERO).unwrap();
    assert!(!b.enable_fed(), "feed_enable(0) left the enable on");
    let t0 = Instant::now();
    while bridge_volts(&mut b, id).abs() > 1e-6 {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "feed_enable(0) did not disable the Talon (a 10 s feed was pending)"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    b.set_control(id, Control::Neutral).unwrap();
}

#[test]
fn neutral_out_stops_the_output_while_enabled_and_closed_loops_answer() {
    let Some(mut b) = sim("neutral") else { return };
    let id = 14;
    b.set_supply_voltage(id, 12.0).unwrap();
    let cfg = TalonFxConfig {
        brake: true,
        slot0: Slot0 {
            kp: 2.0,
            ..Slot0::default()
        },
        ..TalonFxConfig::default()
    };
    b.apply_config(id, &cfg).unwrap();
    b.set_raw_rotor_position(id, 0.0).unwrap();
    b.set_position(id, 0.0).unwrap();
    // PositionVoltage: 1 rotation of error × kP 2 V/rot = 2 V.
    b.set_control(
        id,
        Control::PositionVoltage {
            position_rot: 1.0,
            velocity_rps: 0.0,
            feedforward_v: 0.0,
        },
    )
    .unwrap();
    assert!(
        feeding_until(&mut b, Duration::from_secs(5), |b| (bridge_volts(b, id)
            - 2.0)
            .abs()
            < 0.2),
        "PositionVoltage: 1 rotation of error at kP 2 did not give 2 V ({} V)",
        bridge_volts(&mut b, id)
    );
    let mode_position = b.status(id).unwrap().control_mode;
    b.set_control(id, Control::Neutral).unwrap();
    assert!(
        feeding_until(&mut b, Duration::from_secs(5), |b| bridge_volts(b, id)
            .abs()
            < 1e-6),
        "NeutralOut left the bridge driving"
    );
    // The control mode signal follows the request.
    assert!(
        feeding_until(&mut b, Duration::from_secs(5), |b| b
            .status(id)
            .unwrap()
            .control_mode
            != mode_position),
        "ControlMode still {mode_position} after NeutralOut"
    );
    // VelocityVoltage with only a feedforward: the bridge applies it.
    b.set_control(
        id,
        Control::VelocityVoltage {
            velocity_rps: 0.0,
            acceleration_rps2: 0.0,
            feedforward_v: 1.5,
        },
    )
    .unwrap();
    assert!(
        feeding_until(&mut b, Duration::from_secs(5), |b| (bridge_volts(b, id)
            - 1.5)
            .abs()
            < 0.2),
        "VelocityVoltage feedforward 1.5 V never reached the bridge"
    );
    b.set_control(id, Control::Neutral).unwrap();
    b.feed_enable(Duration::ZERO).unwrap();
    // Requests out of range are refused before they reach the device.
    let e = b
        .set_control(id, Control::DutyCycle { output: 1.5 })
        .unwrap_err();
    assert!(matches!(e, CtreError::InvalidConfig(_)), "{e}");
}

#[test]
fn status_faults_firmware_and_the_frc_lock_answer() {
    let Some(mut b) = sim("status") else { return };
    let id = 15;
    b.set_supply_voltage(id, 12.0).unwrap();
    // Supply voltage is a 4 Hz signal (TALONFX.md §1(c)): wait for the input to show.
    let t0 = Instant::now();
    let mut s = b.status(id).unwrap();
    while (s.supply_voltage_v - 12.0).abs() > 0.5 && t0.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(20));
        s = b.status(id).unwrap();
    }
    assert!((s.supply_voltage_v - 12.0).abs() < 0.5, "{s:?}");
    assert!(s.device_temp_c.is_finite(), "{s:?}");
    let fw = b.firmware(id).unwrap();
    assert!(fw.major >= 24, "{fw}");
    let faults = b.faults(id).unwrap();
    assert!(
        !faults.active.contains(&"Hardware"),
        "a simulated Talon has no hardware fault: {faults:?}"
    );
    // A simulated Talon has never seen a roboRIO: it is not locked (or the lock is unreadable,
    // which TALONFX.md leaves open). It must never claim to be locked.
    let lock = b.frc_lock(id);
    assert_ne!(lock, FrcLock::Locked, "{lock}");
    eprintln!("simulated Talon FX: {lock}");
    // An ID out of CTRE's range is refused without a call.
    assert!(matches!(b.status(63), Err(CtreError::InvalidId(63))));
}
