//! The project's Talon FX model (`sim::talonfx`) against CTRE's own simulated Talon FX: the same
//! checks run against both (as `tests/ctre_phoenix_sim.rs` checks the CANcoder model against
//! CTRE's CANcoder), through the same two traits, [`TalonFxBackend`] and [`TalonFxSimInputs`],
//! with the test playing the physics (TALONFX.md §3: read `MotorVoltage`, feed
//! `RawRotorPosition` / `RotorVelocity`). Where they must agree: factory configuration, the
//! configuration round trip, the non-FRC enable (fed, lapsed, zeroed), `Inverted` applied in the
//! device, `SensorToMechanismRatio`, slot-0 gains as CTRE defines them, `DutyCycleOut` against
//! the supply, the peak voltage, control-mode numbers, firmware season.
//!
//! The CTRE half needs CTRE's `phoenix6` (see `tests/ctre_phoenix_sim.rs`); without it each
//! `ctre_*` test prints that it skipped and why; with env `CI` set it fails instead. Real time
//! on both: bounds are generous (a loaded machine), never speed assertions.

// Exact zeros and stored values are meant exactly (a disabled bridge is 0 V, not nearly).
#![allow(clippy::float_cmp)]

mod support;

use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use swerve_bringup::devices::ctre_phoenix::CtreError;
use swerve_bringup::devices::ctre_phoenix::phoenix::PhoenixBackend;
use swerve_bringup::devices::ctre_phoenix::talonfx::{
    Control, Slot0, TalonFxBackend, TalonFxConfig, TalonFxSimInputs,
};
use swerve_bringup::sim::talonfx::{MotorFigures, TalonBench, control_mode};

static BACKEND: OnceLock<Result<Mutex<PhoenixBackend>, String>> = OnceLock::new();

/// Kraken X60 figures (the profile's motor model: 6000 rpm, 366 A).
const KRAKEN: MotorFigures = MotorFigures {
    free_speed_rpm: 6000.0,
    stall_current_a: 366.0,
};

trait Talon: TalonFxBackend + TalonFxSimInputs {}
impl<T: TalonFxBackend + TalonFxSimInputs> Talon for T {}

/// Runs `check` against the model and (when CTRE's runtime is here) CTRE's simulated Talon;
/// `id` differs per check so CTRE's devices start fresh.
fn both(test: &str, id: u8, check: fn(&mut dyn Talon, u8)) {
    let mut model = TalonBench::new(KRAKEN);
    check(&mut model, id);
    if let Some(mut ctre) = support::phoenix_sim(&BACKEND, "sim_talonfx_conformance", test) {
        check(&mut *ctre, id);
        ctre.set_control(id, Control::Neutral).unwrap();
        ctre.feed_enable(Duration::ZERO).unwrap();
    }
}

/// Feeds the enable every 10 ms (a control loop's 100 ms timeout) until `done`, at most `limit`.
fn feeding_until(
    b: &mut dyn Talon,
    limit: Duration,
    mut done: impl FnMut(&mut dyn Talon) -> bool,
) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        b.feed_enable(Duration::from_millis(100)).unwrap();
        if done(b) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

/// Waits (not feeding) until `done`, at most `limit`; how long it took.
fn waiting_until(
    b: &mut dyn Talon,
    limit: Duration,
    mut done: impl FnMut(&mut dyn Talon) -> bool,
) -> Option<Duration> {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if done(b) {
            return Some(t0.elapsed());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    None
}

fn volts(b: &mut dyn Talon, id: u8) -> f64 {
    b.sim_motor_voltage(id).unwrap()
}

/// A rotor at rest at 0, 12 V supply, and `config`; the current limits off unless `config` has
/// them, so the bridge shows the control law alone.
fn start(b: &mut dyn Talon, id: u8, config: &TalonFxConfig) {
    b.set_supply_voltage(id, 12.0).unwrap();
    b.set_rotor_velocity(id, 0.0).unwrap();
    b.set_raw_rotor_position(id, 0.0).unwrap();
    b.apply_config(id, config).unwrap();
}

fn no_limits() -> TalonFxConfig {
    TalonFxConfig {
        stator_current_limit_a: None,
        supply_current_limit_a: None,
        ..TalonFxConfig::default()
    }
}

/// Within `tol` of `want` while fed, within 5 s.
/// Waits (feeding) until the reported `ControlMode` is `want`: the bridge can reach its new
/// voltage before CTRE's simulated Talon publishes the new mode (seen once in the full suite:
/// mode still `DutyCycleOut` 10 ms after the bridge followed a `VoltageOut`), so the mode is polled
/// with the same generous bound, never asserted on the first read.
fn mode_becomes(b: &mut dyn Talon, id: u8, want: i32) {
    let mut last = None;
    let ok = feeding_until(b, Duration::from_secs(5), |b| {
        last = b.status(id).ok().map(|s| s.control_mode);
        last == Some(want)
    });
    assert!(ok, "{}: control mode {last:?}, wanted {want}", b.name());
}

fn bridge_reaches(b: &mut dyn Talon, id: u8, want: f64, tol: f64) -> f64 {
    let mut last = f64::NAN;
    let t0 = Instant::now();
    let ok = feeding_until(b, Duration::from_secs(5), |b| {
        last = volts(b, id);
        (last - want).abs() < tol
    });
    eprintln!("{}: bridge at {want} V after {:?}", b.name(), t0.elapsed());
    assert!(ok, "{}: bridge {last} V, wanted {want} V", b.name());
    last
}

#[test]
fn factory_configuration_at_power_up() {
    both("factory", 31, |b, id| {
        b.set_supply_voltage(id, 12.0).unwrap();
        let read = b.read_config(id).unwrap();
        let diff = TalonFxConfig::default().differences(&read);
        assert!(diff.is_empty(), "{}: {diff:?}", b.name());
        assert_eq!(b.firmware(id).unwrap().major, 26, "{}", b.name());
    });
}

#[test]
fn configuration_round_trips_and_bad_values_are_refused() {
    both("config", 32, |b, id| {
        let want = TalonFxConfig {
            clockwise_positive: true,
            brake: true,
            slot0: Slot0 {
                kp: 30.0,
                ki: 0.5,
                kd: 0.25,
                ks: 0.1,
                kv: 0.12,
                ka: 0.01,
            },
            stator_current_limit_a: Some(60.0),
            supply_current_limit_a: None,
            peak_voltage_v: 11.0,
            sensor_to_mechanism_ratio: 6.75,
            ..TalonFxConfig::default()
        };
        start(b, id, &want);
        let read = b.read_config(id).unwrap();
        assert!(want.differences(&read).is_empty(), "{}: {read:?}", b.name());
        let e = b
            .apply_config(
                id,
                &TalonFxConfig {
                    sensor_to_mechanism_ratio: 0.0,
                    ..want
                },
            )
            .unwrap_err();
        assert!(matches!(e, CtreError::InvalidConfig(_)), "{e}");
        assert!(want.differences(&b.read_config(id).unwrap()).is_empty());
    });
}

#[test]
fn unfed_it_drives_nothing_fed_it_drives_and_zero_disables_at_once() {
    both("enable", 33, |b, id| {
        start(b, id, &no_limits());
        b.feed_enable(Duration::ZERO).unwrap();
        b.set_control(id, Control::Voltage { volts: 6.0 }).unwrap();
        std::thread::sleep(Duration::from_millis(300));
        assert_eq!(volts(b, id), 0.0, "{}: unfed, the bridge drove", b.name());
        let s = b.status(id).unwrap();
        assert!(!s.device_enabled, "{}: {s:?}", b.name());
        let t0 = Instant::now();
        bridge_reaches(b, id, 6.0, 0.05);
        eprintln!(
            "{}: bridge on {:?} after the first feed",
            b.name(),
            t0.elapsed()
        );
        let s = b.status(id).unwrap();
        assert!(s.device_enabled, "{}: {s:?}", b.name());
        assert!((s.motor_voltage_v - 6.0).abs() < 0.1, "{}: {s:?}", b.name());
        // One 100 ms feed, then none: it stops by itself (how long it takes is measured).
        b.feed_enable(Duration::from_millis(100)).unwrap();
        let lapsed = waiting_until(b, Duration::from_secs(5), |b| volts(b, id) == 0.0)
            .unwrap_or_else(|| panic!("{}: still driving 5 s after a 100 ms feed", b.name()));
        eprintln!("{}: bridge off {lapsed:?} after a 100 ms feed", b.name());
        assert!(
            lapsed >= Duration::from_millis(90),
            "{}: off after {lapsed:?}",
            b.name()
        );
        // A long feed cancelled by a zero feed.
        bridge_reaches(b, id, 6.0, 0.05);
        b.feed_enable(Duration::from_secs(10)).unwrap();
        b.feed_enable(Duration::ZERO).unwrap();
        assert!(!b.enable_fed());
        let off = waiting_until(b, Duration::from_secs(5), |b| volts(b, id) == 0.0)
            .unwrap_or_else(|| panic!("{}: a zero feed left it driving", b.name()));
        eprintln!("{}: bridge off {off:?} after a zero feed", b.name());
    });
}

#[test]
fn inverted_is_applied_in_the_device_to_output_and_sensor() {
    both("inverted", 34, |b, id| {
        start(
            b,
            id,
            &TalonFxConfig {
                clockwise_positive: true,
                ..no_limits()
            },
        );
        b.set_position(id, 0.0).unwrap();
        b.set_control(id, Control::Voltage { volts: 3.0 }).unwrap();
        // The sim state is the rotor's own frame: a clockwise-positive Talon drives it negative…
        bridge_reaches(b, id, -3.0, 0.05);
        // …while its own signals say +3 V.
        let s = b.status(id).unwrap();
        assert!((s.motor_voltage_v - 3.0).abs() < 0.1, "{}: {s:?}", b.name());
        // A rotor turned 2 rotations counter-clockwise reads −2.
        b.set_raw_rotor_position(id, 2.0).unwrap();
        let ok = feeding_until(b, Duration::from_secs(5), |b| {
            (b.status(id).unwrap().position_rot + 2.0).abs() < 0.01
        });
        let s = b.status(id).unwrap();
        assert!(ok, "{}: {s:?}", b.name());
        b.set_control(id, Control::Neutral).unwrap();
    });
}

#[test]
fn position_is_rotor_over_sensor_to_mechanism_ratio_and_kp_acts_on_it() {
    both("ratio", 35, |b, id| {
        start(
            b,
            id,
            &TalonFxConfig {
                sensor_to_mechanism_ratio: 4.0,
                slot0: Slot0 {
                    kp: 2.0,
                    ..Slot0::default()
                },
                ..no_limits()
            },
        );
        b.set_position(id, 0.0).unwrap();
        b.set_raw_rotor_position(id, 2.0).unwrap();
        let ok = feeding_until(b, Duration::from_secs(5), |b| {
            (b.status(id).unwrap().position_rot - 0.5).abs() < 0.01
        });
        let s = b.status(id).unwrap();
        assert!(ok, "{}: 2 rotor rotations / 4 = 0.5: {s:?}", b.name());
        // PositionVoltage to 1.5 mechanism rotations: 1 rotation of error × kP 2 V/rot.
        b.set_control(
            id,
            Control::PositionVoltage {
                position_rot: 1.5,
                velocity_rps: 0.0,
                feedforward_v: 0.0,
            },
        )
        .unwrap();
        bridge_reaches(b, id, 2.0, 0.1);
        mode_becomes(b, id, control_mode::POSITION_VOLTAGE);
        b.set_control(id, Control::Neutral).unwrap();
    });
}

#[test]
fn velocity_voltage_feedforward_is_ks_plus_kv_times_the_target() {
    both("velocity", 36, |b, id| {
        start(
            b,
            id,
            &TalonFxConfig {
                slot0: Slot0 {
                    ks: 0.25,
                    kv: 0.5,
                    ..Slot0::default()
                },
                ..no_limits()
            },
        );
        b.set_control(
            id,
            Control::VelocityVoltage {
                velocity_rps: 4.0,
                acceleration_rps2: 0.0,
                feedforward_v: 0.0,
            },
        )
        .unwrap();
        // kS 0.25 V (sign of the target) + kV 0.5 V/rps × 4 rps; kP 0 so the rotor at rest adds
        // nothing.
        bridge_reaches(b, id, 2.25, 0.05);
        mode_becomes(b, id, control_mode::VELOCITY_VOLTAGE);
        b.set_control(id, Control::Neutral).unwrap();
    });
}

#[test]
fn duty_cycle_is_a_fraction_of_the_supply_and_voltage_is_capped_by_the_peak() {
    both("duty", 37, |b, id| {
        start(
            b,
            id,
            &TalonFxConfig {
                peak_voltage_v: 4.0,
                ..no_limits()
            },
        );
        b.set_control(id, Control::DutyCycle { output: 0.25 })
            .unwrap();
        bridge_reaches(b, id, 3.0, 0.1);
        mode_becomes(b, id, control_mode::DUTY_CYCLE_OUT);
        b.set_supply_voltage(id, 10.0).unwrap();
        bridge_reaches(b, id, 2.5, 0.1);
        b.set_supply_voltage(id, 12.0).unwrap();
        b.set_control(id, Control::Voltage { volts: 6.0 }).unwrap();
        bridge_reaches(b, id, 4.0, 0.05);
        mode_becomes(b, id, control_mode::VOLTAGE_OUT);
        b.set_control(id, Control::Neutral).unwrap();
        bridge_reaches(b, id, 0.0, 1e-9);
        let ok = feeding_until(b, Duration::from_secs(5), |b| {
            b.status(id).unwrap().control_mode == control_mode::NEUTRAL_OUT
        });
        let s = b.status(id).unwrap();
        assert!(ok, "{}: {s:?}", b.name());
    });
}

#[test]
fn the_model_keeps_its_configuration_across_a_power_cycle() {
    // The model alone: CTRE's simulation has no power cycle to call.
    let mut b = TalonBench::new(KRAKEN);
    let cfg = TalonFxConfig {
        brake: true,
        slot0: Slot0 {
            kp: 3.0,
            ..Slot0::default()
        },
        ..TalonFxConfig::default()
    };
    b.apply_config(5, &cfg).unwrap();
    b.set_raw_rotor_position(5, 7.0).unwrap();
    b.power_cycle(5).unwrap();
    assert_eq!(b.read_config(5).unwrap(), cfg);
    assert_eq!(
        b.status(5).unwrap().position_rot,
        0.0,
        "position restarts at 0"
    );
}

#[test]
fn the_stator_limit_holds_a_stalled_rotor_to_its_current() {
    both("stator", 38, |b, id| {
        start(
            b,
            id,
            &TalonFxConfig {
                stator_current_limit_a: Some(40.0),
                ..no_limits()
            },
        );
        b.set_control(id, Control::Voltage { volts: 12.0 }).unwrap();
        let mut s = b.status(id).unwrap();
        let ok = feeding_until(b, Duration::from_secs(5), |b| {
            s = b.status(id).unwrap();
            s.device_enabled && s.stator_current_a > 1.0
        });
        assert!(ok, "{}: {s:?}", b.name());
        std::thread::sleep(Duration::from_millis(300));
        feeding_until(b, Duration::from_millis(200), |_| false);
        let s = b.status(id).unwrap();
        let v = volts(b, id);
        eprintln!(
            "{}: stalled at 12 V asked, 40 A stator limit: bridge {v} V, {s:?}",
            b.name()
        );
        // Both hold it at 40 A through the Kraken's 12 V / 366 A winding (measured: CTRE's
        // simulated Talon 1.343 V, 40.9 A; the model 1.311 V, 40 A).
        assert!(
            (v - 40.0 * 12.0 / 366.0).abs() < 0.15,
            "{}: bridge {v} V",
            b.name()
        );
        assert!(
            (s.stator_current_a - 40.0).abs() < 4.0,
            "{}: {s:?}",
            b.name()
        );
        b.set_control(id, Control::Neutral).unwrap();
    });
}
