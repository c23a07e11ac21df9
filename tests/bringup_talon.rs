//! Talon FX motors through the motor-controller seam and the arm guard: the enable is fed only
//! by the control loop's heartbeat, for `TALON_ENABLE_TIMEOUT`, so a stalled loop lets the
//! Talons disable themselves; every exit (quit, e-stop, signal, panic, a silent device) feeds 0
//! and sends `NeutralOut` at once; a roboRIO refuses arming; `probe`'s FRC-lock check feeds the
//! enable with nothing but `NeutralOut`.
//!
//! Two Talons: a fake [`TalonFxBackend`] that records every call and models CTRE's enable
//! (TALONFX.md §2: "`feed_enable(timeout)` … must be called periodically"; a device stays enabled
//! until `timeout` after the last feed, and a 0 feed disables at once; an FRC-locked device
//! never enables from it), on the bus's manual clock; and CTRE's own simulated Talon FX where
//! the Phoenix 6 runtime is installed (skipped without it, failing under `CI`).

mod support;

use std::sync::{Arc, Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

use swerve_bringup::bringup::configure::MotorRole;
use swerve_bringup::bringup::rig::{MotorRef, Rig};
use swerve_bringup::bringup::safety::{
    ARM_LISTEN, ArmGuard, DisarmReason, FRC_LOCK_WINDOW, HEARTBEAT_PERIOD, STALL_LIMIT,
    SafetyError, StopFlag, TALON_ENABLE_TIMEOUT, stale_limit,
};
use swerve_bringup::can::clock::ManualClock;
use swerve_bringup::can::mem::{MemBus, MemHub};
use swerve_bringup::can::{Bus, Frame};
use swerve_bringup::devices::ctre_phoenix::phoenix::PhoenixBackend;
use swerve_bringup::devices::ctre_phoenix::talonfx::{
    Control, FrcLock, TalonFxBackend, TalonFxConfig, TalonFxFaults, TalonFxSimInputs, TalonFxStatus,
};
use swerve_bringup::devices::ctre_phoenix::{CtreError, FirmwareVersion};
use swerve_bringup::devices::roborio;
use swerve_bringup::profile::{self, Profile};

/// One call the fake saw, with the clock's time.
#[derive(Debug, Clone, PartialEq)]
enum Call {
    Feed(Duration, Duration),
    Control(u8, Control, Duration),
}

#[derive(Debug, Default)]
struct State {
    calls: Vec<Call>,
    /// The enable lapses at this time (CTRE's model: last feed + its timeout).
    enabled_until: Option<Duration>,
    locked: bool,
    /// IDs whose status reads fail (a Talon gone quiet).
    silent: Vec<u8>,
    /// Position reported per ID (mechanism rotations).
    position: std::collections::BTreeMap<u8, f64>,
    /// Configuration held per ID (factory values until written).
    config: std::collections::BTreeMap<u8, TalonFxConfig>,
    applied: u32,
    /// What the lock signal says (`None`: unreadable, as from CTRE's runtime today).
    lock_signal: Option<bool>,
    /// Status reads asked of each ID.
    status_reads: std::collections::BTreeMap<u8, u32>,
    /// A module per spin Talon, when the test plays the physics ([`Fake::with_modules`]).
    modules: std::collections::BTreeMap<u8, Module>,
    last_step: Duration,
    /// Each drive Talon's speed while enabled, rotor rotations per second (from its request).
    drive_rps: std::collections::BTreeMap<u8, f64>,
    /// Drive Talons mounted the other way round (their rotor turns against the request).
    drive_reversed: Vec<u8>,
    /// Sets this stop flag during the n-th feed (counting from 1): a Ctrl-C mid-procedure.
    stop_at_feed: Option<(usize, StopFlag)>,
    /// The faults every Talon reports (none until a test sets some).
    faults: TalonFxFaults,
    /// Sends a roboRIO heartbeat from this endpoint during the n-th feed (counting from 1): a
    /// roboRIO powered up mid-procedure.
    rio_at_feed: Option<(usize, MemBus)>,
}

/// A Kraken X60's free speed, rotations per second (CTRE: 6000 rpm).
const FREE_RPS: f64 = 100.0;

/// One module as the fake plays it: its angle (module rotations, counter-clockwise), how its
/// spin motor is mounted, its CANcoder (reading `angle + raw_at_forward`, counter-clockwise),
/// and the spin Talon's position target (the CANcoder's frame: the loop closes on it).
#[derive(Debug, Clone)]
struct Module {
    angle: f64,
    /// Positive output with a factory-configured Talon turns the module clockwise.
    mounted_cw: bool,
    cancoder: u8,
    raw_at_forward: f64,
    target: Option<f64>,
    /// Open-loop speed from a duty or voltage request, module rotations per second at positive
    /// output (the Kraken's free speed through the `MK4i`'s steering).
    open_rps: f64,
    /// Where it started and the farthest it has been from there (module rotations): a
    /// runaway shows here.
    start: f64,
    excursion: f64,
}

/// The `MK4i`'s steering reduction (SDS: 150/7:1), as the fake's open-loop spin physics use it.
const FAKE_STEER_RATIO: f64 = 150.0 / 7.0;

/// How fast a fake module follows its position loop (first order).
const MODULE_TAU_S: f64 = 0.04;

impl State {
    /// Moves every module up to `now`: a module follows its spin Talon's position target only
    /// while the enable is fed, towards it when the configured inversion and the mounting agree
    /// (then positive output turns it counter-clockwise, the way its CANcoder counts) and away
    /// from it when they do not — a wrong inversion runs away, as on a robot.
    fn step(&mut self, now: Duration, enabled: bool) {
        let dt = now.saturating_sub(self.last_step).as_secs_f64();
        self.last_step = self.last_step.max(now);
        if !enabled || dt <= 0.0 {
            return;
        }
        for (id, rps) in &self.drive_rps {
            *self.position.entry(*id).or_default() += rps * dt;
        }
        let k = 1.0 - (-dt / MODULE_TAU_S).exp();
        for (id, m) in &mut self.modules {
            let cw = self.config.get(id).is_some_and(|c| c.clockwise_positive);
            let s = if cw == m.mounted_cw { 1.0 } else { -1.0 };
            if let Some(target) = m.target {
                let pos = m.angle + m.raw_at_forward;
                m.angle += s * (target - pos) * k;
            } else {
                m.angle += s * m.open_rps * dt;
            }
            m.excursion = m.excursion.max((m.angle - m.start).abs());
        }
    }
}

#[derive(Clone)]
struct Fake {
    clock: ManualClock,
    s: Arc<Mutex<State>>,
}

impl Fake {
    fn new(clock: &ManualClock) -> Self {
        Self {
            clock: clock.clone(),
            s: Arc::new(Mutex::new(State::default())),
        }
    }

    fn state(&self) -> MutexGuard<'_, State> {
        self.s
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Whether the modelled Talons are enabled now.
    fn enabled(&self) -> bool {
        let s = self.state();
        !s.locked && s.enabled_until.is_some_and(|t| self.clock.now() < t)
    }

    fn feeds(&self) -> Vec<(Duration, Duration)> {
        self.state()
            .calls
            .iter()
            .filter_map(|c| match c {
                Call::Feed(t, at) => Some((*t, *at)),
                Call::Control(..) => None,
            })
            .collect()
    }

    fn controls(&self) -> Vec<(u8, Control)> {
        self.state()
            .calls
            .iter()
            .filter_map(|c| match c {
                Call::Control(id, c, _) => Some((*id, *c)),
                Call::Feed(..) => None,
            })
            .collect()
    }

    /// The calls after the last non-zero feed: what an exit did.
    fn since_last_feed(&self) -> Vec<Call> {
        let s = self.state();
        let i = s
            .calls
            .iter()
            .rposition(|c| matches!(c, Call::Feed(t, _) if !t.is_zero()))
            .map_or(0, |i| i + 1);
        s.calls[i..].to_vec()
    }
}

fn not_responding(id: u8) -> CtreError {
    CtreError::NotResponding {
        device: "Talon FX",
        id,
        bus: "fake".into(),
        detail: "silent".into(),
    }
}

impl TalonFxBackend for Fake {
    fn name(&self) -> &'static str {
        "fake"
    }
    fn now(&self) -> Duration {
        self.clock.now()
    }
    fn apply_config(&mut self, id: u8, c: &TalonFxConfig) -> Result<(), CtreError> {
        c.validate()?;
        let mut s = self.state();
        s.config.insert(id, *c);
        s.applied += 1;
        Ok(())
    }
    fn read_config(&mut self, id: u8) -> Result<TalonFxConfig, CtreError> {
        let s = self.state();
        if s.silent.contains(&id) {
            return Err(not_responding(id));
        }
        Ok(s.config.get(&id).copied().unwrap_or_default())
    }
    fn set_control(&mut self, id: u8, control: Control) -> Result<(), CtreError> {
        let now = self.clock.now();
        let enabled = self.enabled();
        let mut s = self.state();
        s.step(now, enabled);
        s.calls.push(Call::Control(id, control, now));
        if let Some(m) = s.modules.get_mut(&id) {
            m.target = match control {
                Control::PositionVoltage { position_rot, .. } => Some(position_rot),
                _ => None,
            };
            m.open_rps = match control {
                Control::DutyCycle { output } => output * FREE_RPS / FAKE_STEER_RATIO,
                Control::Voltage { volts } => volts / 12.0 * FREE_RPS / FAKE_STEER_RATIO,
                _ => 0.0,
            };
        } else if !s.modules.is_empty() {
            // A drive Talon (when the fake plays the physics): it turns at its request.
            let rps = match control {
                Control::DutyCycle { output } => output * FREE_RPS,
                Control::Voltage { volts } => volts / 12.0 * FREE_RPS,
                Control::VelocityVoltage { velocity_rps, .. } => velocity_rps,
                Control::PositionVoltage { .. } | Control::Neutral => 0.0,
            };
            let sign = if s.drive_reversed.contains(&id) {
                -1.0
            } else {
                1.0
            };
            s.drive_rps.insert(id, sign * rps);
        }
        Ok(())
    }
    fn set_position(&mut self, id: u8, p: f64) -> Result<(), CtreError> {
        self.state().position.insert(id, p);
        Ok(())
    }
    fn status(&mut self, id: u8) -> Result<TalonFxStatus, CtreError> {
        let enabled = self.enabled();
        let mut s = self.state();
        s.step(self.clock.now(), enabled);
        *s.status_reads.entry(id).or_default() += 1;
        if s.silent.contains(&id) {
            return Err(not_responding(id));
        }
        let position = s.modules.get(&id).map_or_else(
            || s.position.get(&id).copied().unwrap_or(0.0),
            |m| m.angle + m.raw_at_forward,
        );
        Ok(TalonFxStatus {
            position_rot: position,
            velocity_rps: 0.0,
            motor_voltage_v: 0.0,
            supply_current_a: 0.0,
            stator_current_a: 0.0,
            supply_voltage_v: 12.0,
            device_temp_c: 25.0,
            device_enabled: enabled,
            robot_enabled: enabled,
            control_mode: 0,
            timestamp: self.clock.now(),
        })
    }
    fn faults(&mut self, _: u8) -> Result<TalonFxFaults, CtreError> {
        Ok(self.state().faults.clone())
    }
    fn firmware(&mut self, _: u8) -> Result<FirmwareVersion, CtreError> {
        Ok(FirmwareVersion::from_packed(0x1A03_0000))
    }
    fn frc_lock(&mut self, _: u8) -> FrcLock {
        match self.state().lock_signal {
            Some(true) => FrcLock::Locked,
            Some(false) => FrcLock::Unlocked,
            None => FrcLock::Unknown("the fake publishes no lock signal".into()),
        }
    }
    fn feed_enable(&mut self, timeout: Duration) -> Result<(), CtreError> {
        let now = self.clock.now();
        let mut s = self.state();
        s.calls.push(Call::Feed(timeout, now));
        s.enabled_until = Some(now + timeout);
        let feeds = s
            .calls
            .iter()
            .filter(|c| matches!(c, Call::Feed(..)))
            .count();
        if let Some((n, stop)) = &s.stop_at_feed
            && *n == feeds
        {
            stop.set();
        }
        if let Some((n, rio)) = &mut s.rio_at_feed
            && *n == feeds
        {
            rio.send(&roborio_heartbeat()).unwrap();
        }
        Ok(())
    }
    fn enable_fed(&self) -> bool {
        self.enabled()
    }
}

impl Fake {
    /// The fake plays `p`'s modules: each starts at `start` (module rotations), its spin motor
    /// mounted as `mounted_cw(corner)` says.
    fn with_modules(self, p: &Profile, start: f64, mounted_cw: impl Fn(&str) -> bool) -> Self {
        {
            let mut s = self.state();
            for c in &p.corners {
                let profile::Encoder::Cancoder { id } = c.encoder else {
                    panic!("a CANcoder robot")
                };
                s.modules.insert(
                    c.spin_id,
                    Module {
                        angle: start,
                        mounted_cw: mounted_cw(&c.name),
                        cancoder: id,
                        raw_at_forward: c.calibration.offset_rotations().unwrap(),
                        target: None,
                        open_rps: 0.0,
                        start,
                        excursion: 0.0,
                    },
                );
            }
        }
        self
    }
}

/// The fake's CANcoders: each reads its module's angle plus its raw reading at forward, in
/// `[0, 1)` (the profile's offset convention: nothing stored in the device).
struct FakeCancoders(Fake);

impl swerve_bringup::devices::ctre_phoenix::CancoderBackend for FakeCancoders {
    fn name(&self) -> &'static str {
        "fake CANcoders"
    }
    fn now(&self) -> Duration {
        self.0.clock.now()
    }
    fn read(
        &mut self,
        id: u8,
    ) -> Result<swerve_bringup::devices::ctre_phoenix::CancoderReading, CtreError> {
        let enabled = self.0.enabled();
        let now = self.0.clock.now();
        let mut s = self.0.state();
        s.step(now, enabled);
        let m = s
            .modules
            .values()
            .find(|m| m.cancoder == id)
            .ok_or_else(|| not_responding(id))?;
        Ok(swerve_bringup::devices::ctre_phoenix::CancoderReading {
            absolute_position_rotations: (m.angle + m.raw_at_forward).rem_euclid(1.0),
            velocity_rps: 0.0,
            magnet_health: swerve_bringup::devices::ctre_phoenix::MagnetHealth::Green,
            timestamp: now,
        })
    }
    fn config(
        &mut self,
        _: u8,
    ) -> Result<swerve_bringup::devices::ctre_phoenix::MagnetConfig, CtreError> {
        Ok(swerve_bringup::devices::ctre_phoenix::MagnetConfig::default())
    }
    fn write_config(
        &mut self,
        _: u8,
        _: &swerve_bringup::devices::ctre_phoenix::MagnetConfig,
    ) -> Result<(), CtreError> {
        Ok(())
    }
    fn firmware(&mut self, _: u8) -> Result<FirmwareVersion, CtreError> {
        Ok(FirmwareVersion::from_packed(0x1A03_0000))
    }
}

fn hub() -> (MemHub, MemBus, ManualClock) {
    let clock = ManualClock::new();
    let hub = MemHub::new(clock.clone());
    let tool = hub.endpoint("tool");
    (hub, tool, clock)
}

const IDS: [u8; 2] = [11, 12];

/// Arms a guard over `bus` with the fake's Talons and runs two on-time loop periods.
fn armed<'a>(bus: &'a mut MemBus, fake: &'a mut Fake, stop: StopFlag) -> ArmGuard<'a> {
    let clock = fake.clock.clone();
    let mut g = ArmGuard::new(bus, &[], stop).with_talons(fake, &IDS);
    g.arm().unwrap();
    for _ in 0..2 {
        clock.advance(HEARTBEAT_PERIOD);
        g.heartbeat().unwrap();
    }
    g
}

/// What every exit must leave: a 0 feed and `NeutralOut` to every Talon, at the exit's time,
/// and the modelled Talons disabled at once.
fn assert_disabled_at_once(fake: &Fake, at: Duration, what: &str) {
    let after = fake.since_last_feed();
    assert!(
        after.contains(&Call::Feed(Duration::ZERO, at)),
        "{what}: no zero feed at {at:?}: {after:?}"
    );
    for id in IDS {
        assert!(
            after.contains(&Call::Control(id, Control::Neutral, at)),
            "{what}: no NeutralOut to Talon {id}: {after:?}"
        );
    }
    assert!(!fake.enabled(), "{what}: the Talons are still enabled");
}

#[test]
fn the_enable_timeout_is_longer_than_the_stall_limit_and_within_the_spark_heartbeat_stale_limit() {
    // A loop called on time never lets the enable lapse; one that stopped is caught by the
    // Talons themselves no later than the watch catches a silent SPARK.
    assert!(TALON_ENABLE_TIMEOUT > STALL_LIMIT);
    assert!(TALON_ENABLE_TIMEOUT <= stale_limit(HEARTBEAT_PERIOD));
}

#[test]
fn the_enable_is_fed_only_by_the_loops_heartbeat() {
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    let mut g = ArmGuard::new(&mut bus, &[], StopFlag::new()).with_talons(&mut fake, &IDS);
    // Disarmed: nothing feeds, and a motion request is refused (neutral is always allowed).
    assert!(matches!(
        g.heartbeat(),
        Err(SafetyError::NotArmed(DisarmReason::NotArmed))
    ));
    assert!(matches!(
        g.talon_control(11, Control::Voltage { volts: 3.0 }),
        Err(SafetyError::NotArmed(_))
    ));
    g.talon_control(11, Control::Neutral).unwrap();
    assert!(probe.feeds().is_empty(), "fed while disarmed");
    g.arm().unwrap();
    assert_eq!(clock.now(), ARM_LISTEN);
    assert_eq!(probe.feeds(), vec![(TALON_ENABLE_TIMEOUT, ARM_LISTEN)]);
    // Reading the bus between heartbeats feeds nothing: only `heartbeat` does.
    let _ = g.recv(Duration::from_millis(15)).unwrap();
    assert_eq!(probe.feeds().len(), 1);
    clock.advance(Duration::from_millis(5));
    g.heartbeat().unwrap();
    g.talon_control(12, Control::Voltage { volts: 3.0 })
        .unwrap();
    assert_eq!(
        probe.feeds(),
        vec![
            (TALON_ENABLE_TIMEOUT, ARM_LISTEN),
            (TALON_ENABLE_TIMEOUT, ARM_LISTEN + Duration::from_millis(20)),
        ]
    );
    assert_eq!(g.enable_feeds(), 2);
    assert!(probe.enabled());
}

#[test]
fn a_stalled_loop_disables_the_talons_within_the_timeout() {
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    let mut g = armed(&mut bus, &mut fake, StopFlag::new());
    let (_, last) = *probe.feeds().last().unwrap();
    assert!(probe.enabled());
    // The loop stalls: nobody calls the guard. The Talons disable by themselves once the last
    // feed's timeout passes — not one feed more came.
    clock.advance(TALON_ENABLE_TIMEOUT.saturating_sub(Duration::from_millis(1)));
    assert!(probe.enabled(), "disabled before the timeout");
    clock.advance(Duration::from_millis(1));
    assert!(
        !probe.enabled(),
        "still enabled {TALON_ENABLE_TIMEOUT:?} after the last feed"
    );
    assert_eq!(probe.feeds().last().unwrap().1, last);
    // The loop wakes up late: the guard disarms instead of feeding again.
    assert!(matches!(
        g.heartbeat(),
        Err(SafetyError::NotArmed(DisarmReason::Stalled))
    ));
    assert_disabled_at_once(&probe, clock.now(), "stall");
    assert!(!probe.enabled());
}

#[test]
fn quit_and_estop_disable_at_once() {
    for reason in [
        DisarmReason::Requested,
        DisarmReason::EStop,
        DisarmReason::InputLost,
    ] {
        let (_hub, mut bus, clock) = hub();
        let mut fake = Fake::new(&clock);
        let probe = fake.clone();
        let mut g = armed(&mut bus, &mut fake, StopFlag::new());
        assert!(probe.enabled());
        g.disarm(reason);
        assert_disabled_at_once(&probe, clock.now(), &reason.to_string());
        assert!(matches!(g.heartbeat(), Err(SafetyError::NotArmed(r)) if r == reason));
        assert!(matches!(
            g.talon_control(11, Control::DutyCycle { output: 0.1 }),
            Err(SafetyError::NotArmed(_))
        ));
    }
}

#[test]
fn a_signal_disables_at_the_next_period() {
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    let stop = StopFlag::new();
    let mut g = armed(&mut bus, &mut fake, stop.clone());
    stop.set(); // what the Ctrl-C / SIGTERM handler does
    clock.advance(HEARTBEAT_PERIOD);
    assert!(matches!(
        g.heartbeat(),
        Err(SafetyError::NotArmed(DisarmReason::Signal))
    ));
    assert_disabled_at_once(&probe, clock.now(), "signal");
    drop(g);
    assert!(!probe.enabled());
}

#[test]
fn a_panic_disables_at_once() {
    let (_hub, mut bus, clock) = hub();
    let fake = Fake::new(&clock);
    let probe = fake.clone();
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut fake = fake;
        let _g = armed(&mut bus, &mut fake, StopFlag::new());
        assert!(probe.enabled());
        panic!("a bug in the loop");
    }));
    assert!(r.is_err());
    assert_disabled_at_once(&probe, clock.now(), "panic");
}

/// A roboRIO's heartbeat frame (its ID is all that marks it).
fn roborio_heartbeat() -> Frame {
    Frame::extended(roborio::HEARTBEAT_ID, &[0, 0, 0, 0, 0x10, 0, 0, 0]).unwrap()
}

#[test]
fn a_roborio_refuses_arming_and_nothing_is_fed() {
    let (hub, mut bus, clock) = hub();
    let mut rio = hub.endpoint("rio");
    rio.send(&roborio_heartbeat()).unwrap();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    let mut g = ArmGuard::new(&mut bus, &[], StopFlag::new()).with_talons(&mut fake, &IDS);
    assert!(matches!(g.arm(), Err(SafetyError::RoborioPresent)));
    assert!(matches!(
        g.probe_talon_enable(&IDS),
        Err(SafetyError::RoborioPresent)
    ));
    drop(g);
    assert!(probe.feeds().is_empty(), "{:?}", probe.feeds());
}

#[test]
fn the_frc_lock_check_feeds_the_enable_with_neutral_only_and_ends_disabled() {
    for locked in [false, true] {
        let (_hub, mut bus, clock) = hub();
        let mut fake = Fake::new(&clock);
        fake.state().locked = locked;
        fake.state().silent.push(12);
        let probe = fake.clone();
        let mut g = ArmGuard::new(&mut bus, &[], StopFlag::new()).with_talons(&mut fake, &IDS);
        let seen = g.probe_talon_enable(&IDS[..1]).unwrap();
        assert_eq!(seen, vec![Some(!locked)], "locked = {locked}");
        // The enable is process-wide: the Talon not tested is held in neutral too.
        assert!(probe.controls().contains(&(IDS[1], Control::Neutral)));
        let seen = g.probe_talon_enable(&IDS).unwrap();
        assert_eq!(seen, vec![Some(!locked), None], "locked = {locked}");
        assert!(
            probe.controls().iter().all(|(_, c)| *c == Control::Neutral),
            "{:?}",
            probe.controls()
        );
        assert!(probe.feeds().len() > 1, "fed once per period");
        assert_eq!(probe.feeds().last().unwrap().0, Duration::ZERO);
        assert!(!probe.enabled());
        assert!(!g.is_armed());
        // An armed guard never runs it (the loop owns the enable then).
        let mut g2 = g;
        g2.arm().unwrap();
        assert!(g2.probe_talon_enable(&IDS).is_err());
    }
}

/// The guard's Talon port hands every call but the enable to the backend unchanged: status,
/// faults, firmware, the lock signal, configuration and position, on the backend's clock and
/// under its name.
#[test]
fn the_talon_port_is_the_backend_without_its_enable() {
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    fake.state().faults = TalonFxFaults {
        active: vec!["Undervoltage"],
        sticky: vec!["BootDuringEnable"],
    };
    fake.state().lock_signal = Some(true);
    let probe = fake.clone();
    let mut g = ArmGuard::new(&mut bus, &[], StopFlag::new()).with_talons(&mut fake, &IDS);
    clock.advance(Duration::from_millis(7));
    let mut port = g.talon_port().expect("a guard with Talons has a port");
    assert_eq!(port.name(), "fake");
    assert_eq!(format!("{port:?}"), r#"TalonPort { backend: "fake" }"#);
    assert_eq!(port.now(), Duration::from_millis(7));
    let config = TalonFxConfig {
        clockwise_positive: true,
        brake: true,
        ..TalonFxConfig::default()
    };
    port.apply_config(11, &config).unwrap();
    assert_eq!(probe.state().applied, 1);
    assert_eq!(port.read_config(11).unwrap(), config);
    port.set_position(11, 2.5).unwrap();
    let st = port.status(11).unwrap();
    // Passed through, so bit for bit.
    assert_eq!(st.position_rot.to_bits(), 2.5_f64.to_bits());
    assert_eq!(st.timestamp, Duration::from_millis(7));
    assert_eq!(port.faults(11).unwrap(), probe.state().faults);
    assert_eq!(port.firmware(11).unwrap().packed(), 0x1A03_0000);
    assert_eq!(port.frc_lock(11), FrcLock::Locked);
    assert!(probe.feeds().is_empty(), "the port never feeds the enable");
    drop(g);
    assert!(
        ArmGuard::new(&mut bus, &[], StopFlag::new())
            .talon_port()
            .is_none(),
        "no Talon backend, no port"
    );
}

/// The FRC-lock check feeds the enable once a period for its whole window (bus clock) and
/// then 0, so a Talon gets all of [`FRC_LOCK_WINDOW`] to report `DeviceEnable`.
#[test]
fn the_frc_lock_check_feeds_once_a_period_for_its_whole_window() {
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    let mut g = ArmGuard::new(&mut bus, &[], StopFlag::new()).with_talons(&mut fake, &IDS);
    assert_eq!(g.probe_talon_enable(&IDS).unwrap(), vec![Some(true); 2]);
    assert_eq!(clock.now(), FRC_LOCK_WINDOW);
    let periods = (FRC_LOCK_WINDOW.as_millis() / HEARTBEAT_PERIOD.as_millis()) as u32;
    let mut expected: Vec<_> = (0..=periods)
        .map(|k| (TALON_ENABLE_TIMEOUT, HEARTBEAT_PERIOD * k))
        .collect();
    expected.push((Duration::ZERO, FRC_LOCK_WINDOW));
    assert_eq!(probe.feeds(), expected);
    assert_disabled_at_once(&probe, FRC_LOCK_WINDOW, "the end of the FRC-lock check");
}

/// A stop (Ctrl-C, SIGTERM) requested during the FRC-lock check's window ends it at once, not
/// at the window's end: no feed after the one during which the stop came, then the enable fed 0
/// and `NeutralOut` to every Talon at that moment. Once stopped, the check is refused.
#[test]
fn a_stop_during_the_frc_lock_check_ends_its_window_at_once() {
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let stop = StopFlag::new();
    // The second feed is one period into the window.
    fake.state().stop_at_feed = Some((2, stop.clone()));
    let probe = fake.clone();
    let mut g = ArmGuard::new(&mut bus, &[], stop).with_talons(&mut fake, &IDS);
    assert!(
        matches!(
            g.probe_talon_enable(&IDS),
            Err(SafetyError::Stopped(DisarmReason::Signal))
        ),
        "a window cut short gives no verdict"
    );
    let at = HEARTBEAT_PERIOD;
    assert!(at < FRC_LOCK_WINDOW);
    assert_eq!(clock.now(), at, "the window went on after the stop");
    assert_fed_at_the_first_two_periods_only(&probe, at);
    assert_disabled_at_once(&probe, at, "a stop during the FRC-lock check");
    assert!(matches!(
        g.probe_talon_enable(&IDS),
        Err(SafetyError::Stopped(DisarmReason::Signal))
    ));
    assert_eq!(probe.feeds().len(), 3, "a refused check feeds nothing");
}

/// The FRC-lock check cut short one period into its window (`at`): the enable was fed at its
/// start and at `at`, and never again but with 0.
fn assert_fed_at_the_first_two_periods_only(fake: &Fake, at: Duration) {
    let fed: Vec<_> = fake
        .feeds()
        .into_iter()
        .filter(|(t, _)| !t.is_zero())
        .collect();
    assert_eq!(
        fed,
        vec![
            (TALON_ENABLE_TIMEOUT, Duration::ZERO),
            (TALON_ENABLE_TIMEOUT, at)
        ]
    );
}

/// A roboRIO heard during the FRC-lock check's window ends it at once — no further feed (a
/// locked Talon would follow the roboRIO's Driver Station), then fed 0 and `NeutralOut` — and
/// the check gives no verdict.
#[test]
fn a_roborio_heard_during_the_frc_lock_check_ends_it_at_once_without_a_verdict() {
    let (hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    // Sent during the second feed, one period into the window.
    fake.state().rio_at_feed = Some((2, hub.endpoint("rio")));
    let probe = fake.clone();
    let mut g = ArmGuard::new(&mut bus, &[], StopFlag::new()).with_talons(&mut fake, &IDS);
    assert!(matches!(
        g.probe_talon_enable(&IDS),
        Err(SafetyError::RoborioPresent)
    ));
    let at = HEARTBEAT_PERIOD;
    assert_eq!(clock.now(), at, "the window went on after the roboRIO");
    assert_fed_at_the_first_two_periods_only(&probe, at);
    assert_disabled_at_once(&probe, at, "a roboRIO during the FRC-lock check");
    assert_eq!(g.roborio_seen(), Some(at));
}

/// `probe` on Talons that would read as locked: a stop during the enable test leaves their
/// lock unknown (no "FRC-locked" problem, no fix), saying why, instead of a verdict from a
/// window cut short (a real Talon reports `DeviceEnable` some tens of ms after the feed).
#[test]
fn probe_gives_no_frc_lock_verdict_from_an_interrupted_enable_test() {
    use swerve_bringup::bringup::probe::{self, ProbeOptions};
    let p = kraken();
    let talons = Rig::profile_talons(&p);
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    fake.state().locked = true;
    let stop = StopFlag::new();
    fake.state().stop_at_feed = Some((2, stop.clone()));
    let guard = ArmGuard::new(&mut bus, &[], stop).with_talons(&mut fake, &talons);
    let mut rig = Rig::new(guard, &p, None);
    let r = probe::probe(
        &mut rig,
        &ProbeOptions::default(),
        &mut swerve_bringup::bringup::Quiet,
    )
    .unwrap();
    let locks: Vec<_> = r
        .devices
        .iter()
        .filter_map(|d| d.frc_lock.as_ref())
        .collect();
    assert_eq!(locks.len(), 8, "{:?}", r.devices);
    for l in locks {
        assert_eq!(l.state, "unknown", "{l:?}");
        assert_eq!(l.fix, None, "{l:?}");
        assert!(
            l.detail.contains("no verdict from the enable test"),
            "{l:?}"
        );
    }
    assert!(
        !r.problems.iter().any(|m| m.contains("FRC-locked")),
        "{:?}",
        r.problems
    );
}

fn kraken() -> Profile {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    profile::load(&root.join("profiles/mk4i-kraken-pigeon2.toml"))
        .unwrap()
        .profile
}

#[test]
fn the_rig_drives_talons_through_the_seam_in_the_motors_terms() {
    let p = kraken();
    assert!(Rig::profile_sparks(&p).is_empty(), "a Talon is not a SPARK");
    assert_eq!(Rig::profile_talons(&p).len(), 8);
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    let c = p.corners[0].clone();
    let steer = p.drivetrain.steer_ratio;
    probe.state().position.insert(c.spin_id, 0.25);
    probe.state().position.insert(c.drive_id, 3.0);
    let guard = ArmGuard::new(&mut bus, &Rig::profile_sparks(&p), StopFlag::new())
        .with_talons(&mut fake, &Rig::profile_talons(&p));
    let mut rig = Rig::new(guard, &p, None);
    rig.enable_telemetry().unwrap();
    rig.pump(Duration::from_millis(20)).unwrap();
    assert!(rig.capabilities(MotorRole::Spin).frc_lock);
    assert!(!rig.capabilities(MotorRole::Spin).blink);
    // The spin loop closes on the CANcoder (`spin_feedback = "remote-cancoder"`): the Talon
    // reports module rotations, the rig motor rotations.
    let (spin, _) = rig.spin_position(&c).unwrap();
    assert!((spin - 0.25 * steer).abs() < 1e-9, "{spin}");
    let (drive, _) = rig.drive_position(&c).unwrap();
    let sign = if c.calibration.drive_inverted {
        -1.0
    } else {
        1.0
    };
    assert!((drive - sign * 3.0).abs() < 1e-9, "{drive}");
    // Disarmed: refused, nothing sent but neutral.
    assert!(rig.command_spin(&c, steer).is_err());
    rig.guard.arm().unwrap();
    rig.command_spin(&c, steer).unwrap();
    rig.command_drive_velocity(&c, 600.0).unwrap();
    let sent = probe.controls();
    assert!(
        sent.iter().any(|(id, ctl)| *id == c.spin_id
            && matches!(ctl, Control::PositionVoltage { position_rot, .. }
                if (position_rot - 1.0).abs() < 1e-9)),
        "one module rotation: {sent:?}"
    );
    assert!(
        sent.iter().any(|(id, ctl)| *id == c.drive_id
            && matches!(ctl, Control::VelocityVoltage { velocity_rps, .. }
                if (velocity_rps - sign * 10.0).abs() < 1e-9)),
        "600 rpm = 10 rps: {sent:?}"
    );
    assert_eq!(
        rig.motor_label(MotorRef::drive(c.drive_id)),
        format!("Talon FX {}", c.drive_id)
    );
    drop(rig);
    assert!(!probe.enabled());
}

#[test]
fn a_silent_talon_disarms_at_the_stale_limit_like_a_spark() {
    let p = kraken();
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    let c = p.corners[0].clone();
    let guard = ArmGuard::new(&mut bus, &[], StopFlag::new())
        .with_talons(&mut fake, &Rig::profile_talons(&p));
    let mut rig = Rig::new(guard, &p, None);
    rig.enable_telemetry().unwrap();
    rig.pump(Duration::from_millis(20)).unwrap();
    // Watch the motors only (this rig has no CANcoder backend: the encoders are not watched).
    let silent = rig.watch(&[&c], false);
    let motors: Vec<_> = silent
        .iter()
        .filter(|d| !d.device.contains("encoder"))
        .collect();
    assert!(motors.is_empty(), "{silent:?}");
    let limit = rig
        .stale_limit_of(&format!("{}.drive (Talon FX {})", c.name, c.drive_id))
        .unwrap();
    rig.guard.arm().unwrap();
    rig.pump(Duration::from_millis(10)).unwrap();
    probe.state().silent.push(c.drive_id);
    let last = rig.motor_sample(MotorRef::drive(c.drive_id)).unwrap().at;
    let t0 = rig.now();
    let err = loop {
        clock.advance(HEARTBEAT_PERIOD);
        match rig.guard.heartbeat() {
            Ok(()) => {}
            Err(e) => panic!("{e}"),
        }
        rig.pump(Duration::from_millis(1)).unwrap();
        let s: Vec<_> = rig
            .silent_devices()
            .into_iter()
            .filter(|d| !d.device.contains("encoder"))
            .collect();
        if !s.is_empty() {
            break s;
        }
        assert!(
            rig.now().saturating_sub(t0) < limit * 4,
            "never judged silent"
        );
    };
    assert_eq!(
        err[0].device,
        format!("{}.drive (Talon FX {})", c.name, c.drive_id)
    );
    // Judged at the stale limit, counted from its last good status.
    assert!(
        err[0].heard && err[0].silent_ms > err[0].limit_ms,
        "{err:?}"
    );
    assert!(rig.now().saturating_sub(last) > limit, "early: {err:?}");
    assert!(
        rig.now().saturating_sub(last) <= limit + HEARTBEAT_PERIOD * 2,
        "late: {err:?}"
    );
    rig.guard.disarm(DisarmReason::DeviceSilent);
    assert!(!probe.enabled());
}

/// `configure` on a Talon FX robot: the profile's Phoenix 6 configuration (`profile::talonfx`)
/// is applied through the backend, verified, and a second run writes nothing; a Talon that does
/// not answer fails by name and the procedures refuse to move.
#[test]
fn configure_applies_the_profiles_talon_configuration_through_the_backend() {
    use swerve_bringup::bringup::configure::{self, ConfigureOptions};
    let p = kraken();
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    let guard = ArmGuard::new(&mut bus, &[], StopFlag::new())
        .with_talons(&mut fake, &Rig::profile_talons(&p));
    let mut rig = Rig::new(guard, &p, None);
    let mut quiet = swerve_bringup::bringup::Quiet;
    let r = configure::configure(&mut rig, &ConfigureOptions::default(), &mut quiet).unwrap();
    assert!(r.ok(), "{:?}", r.failures());
    assert_eq!(r.sparks.len(), 8);
    assert!(r.sparks.iter().all(|c| c.kind == "CTRE Talon FX"));
    assert!(r.written > 0);
    let c = &p.corners[0];
    let held = probe.state().config[&c.spin_id];
    let want = swerve_bringup::profile::talonfx::spin_config(&p, c);
    assert!(want.differences(&held).is_empty(), "{held:?}");
    let again = configure::configure(&mut rig, &ConfigureOptions::default(), &mut quiet).unwrap();
    assert!(again.ok() && again.written == 0, "{again:?}");
    probe.state().silent.push(c.drive_id);
    let e = configure::before_motion(&mut rig, true, &mut quiet).unwrap_err();
    assert!(
        e.to_string()
            .contains(&format!("{}.drive (CTRE Talon FX {})", c.name, c.drive_id)),
        "{e}"
    );
}

/// `probe` reports each Talon's FRC lock: from the lock signal where it is readable, else by
/// the enable test (fed with `NeutralOut` only: nothing moves, and it ends disabled), with the
/// fix for a locked one, in the text problems and in the JSON.
#[test]
fn probe_reports_each_talons_frc_lock_and_the_fix() {
    use swerve_bringup::bringup::probe::{self, ProbeOptions, Status};
    let p = kraken();
    let talons = Rig::profile_talons(&p);
    for (signal, locked) in [
        (None, false),
        (None, true),
        (Some(true), true),
        (Some(false), false),
    ] {
        let (_hub, mut bus, clock) = hub();
        let mut fake = Fake::new(&clock);
        fake.state().lock_signal = signal;
        fake.state().locked = locked;
        let probe_fake = fake.clone();
        let guard = ArmGuard::new(&mut bus, &[], StopFlag::new()).with_talons(&mut fake, &talons);
        let mut rig = Rig::new(guard, &p, None);
        let r = probe::probe(
            &mut rig,
            &ProbeOptions::default(),
            &mut swerve_bringup::bringup::Quiet,
        )
        .unwrap();
        let what = format!("signal {signal:?}, locked {locked}");
        let entries: Vec<_> = r.devices.iter().filter(|d| d.frc_lock.is_some()).collect();
        assert_eq!(entries.len(), 8, "{what}: {:?}", r.devices);
        for d in &entries {
            assert_eq!(d.status, Status::Present, "{what}");
            let l = d.frc_lock.as_ref().unwrap();
            assert_eq!(
                l.state,
                if locked { "locked" } else { "unlocked" },
                "{what}"
            );
            assert_eq!(
                l.by,
                if signal.is_some() {
                    "lock signal"
                } else {
                    "enable test"
                },
                "{what}"
            );
            assert_eq!(l.fix, locked.then_some(FrcLock::FIX), "{what}");
        }
        let named = r
            .problems
            .iter()
            .filter(|m| m.contains("FRC-locked"))
            .count();
        assert_eq!(
            named,
            if locked { 8 } else { 0 },
            "{what}: {:?}",
            r.problems
        );
        if locked {
            assert!(
                r.problems.iter().any(|m| m.contains(FrcLock::FIX)),
                "{what}"
            );
        }
        // Nothing moved: NeutralOut was the only request, and the enable ends at 0.
        assert!(
            probe_fake
                .controls()
                .iter()
                .all(|(_, c)| *c == Control::Neutral),
            "{what}"
        );
        if signal.is_none() {
            assert_eq!(
                probe_fake.feeds().last().unwrap().0,
                Duration::ZERO,
                "{what}"
            );
        } else {
            assert!(probe_fake.feeds().is_empty(), "{what}: no test needed");
        }
        assert!(!probe_fake.enabled(), "{what}");
        let json = serde_json::to_value(&r).unwrap();
        let states: Vec<&str> = json["devices"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|d| d["frc_lock"]["state"].as_str())
            .collect();
        assert_eq!(states.len(), 8, "{what}: {json}");
        drop(rig);
    }
}

/// A Talon that does not answer is asked again only every `TALON_RETRY` while the rig pumps
/// (CTRE's runtime waits its first-read timeout for a device never heard: asking it every 5 ms
/// would stall every loop that reads the bus).
#[test]
fn a_talon_that_does_not_answer_is_not_asked_every_pump() {
    use swerve_bringup::bringup::motor::TALON_RETRY;
    let p = kraken();
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    let gone = p.corners[1].drive_id;
    let alive = p.corners[0].drive_id;
    probe.state().silent.push(gone);
    let guard = ArmGuard::new(&mut bus, &[], StopFlag::new())
        .with_talons(&mut fake, &Rig::profile_talons(&p));
    let mut rig = Rig::new(guard, &p, None);
    rig.enable_telemetry().unwrap();
    for _ in 0..100 {
        rig.pump(Duration::from_millis(10)).unwrap();
    }
    // One second of pumping: the answering Talon is read every service period, the silent one
    // once per retry period.
    let reads = probe.state().status_reads.clone();
    let per_second = (Duration::from_secs(1).as_millis() / TALON_RETRY.as_millis()) as u32;
    assert!(reads[&gone] <= per_second + 1, "{reads:?}");
    assert!(reads[&gone] >= 1, "{reads:?}");
    assert!(reads[&alive] > 10 * reads[&gone], "{reads:?}");
    assert!(!rig.motor_heard(MotorRef::drive(gone)));
    assert!(rig.motor_heard(MotorRef::drive(alive)));
}

/// `step` on a Talon FX robot, unchanged: the procedure configures the Talons (the spin loop on
/// the CANcoder, the device inverted as the `MK4i`'s mounting needs), seeds from the CANcoders,
/// steps every module through the seam and measures it; a module whose motor is mounted the
/// other way than the profile says runs away and fails, by name. Against the fake's physics.
#[test]
fn step_runs_unchanged_on_talons_and_names_a_mis_inverted_corner() {
    use swerve_bringup::bringup::step::{self, StepOptions};
    let p = kraken();
    for wrong in [None, Some("back_left")] {
        let (_hub, mut bus, clock) = hub();
        let mounted = |c: &str| {
            let sp = p.corner(c).unwrap().calibration.spin_inverted;
            if Some(c) == wrong { !sp } else { sp }
        };
        let mut fake = Fake::new(&clock).with_modules(&p, 0.1, mounted);
        let probe = fake.clone();
        let mut cc = FakeCancoders(fake.clone());
        let guard = ArmGuard::new(&mut bus, &[], StopFlag::new())
            .with_talons(&mut fake, &Rig::profile_talons(&p));
        let mut rig = Rig::new(guard, &p, Some(&mut cc));
        let opts = StepOptions {
            arm: true,
            ..StepOptions::default()
        };
        let r = step::step(&mut rig, &opts, &mut swerve_bringup::bringup::Quiet).unwrap();
        drop(rig);
        assert!(r.configuration.applied, "{:?}", r.configuration);
        for c in &r.corners {
            if Some(c.corner.as_str()) == wrong {
                assert!(!c.passed, "{c:#?}");
            } else {
                assert!(c.passed, "{wrong:?}: {c:#?}");
                assert_eq!(c.direction_ok, Some(true), "{c:#?}");
                let ratio = c.measured_ratio.unwrap();
                assert!(
                    (ratio - p.drivetrain.steer_ratio).abs() < 0.05 * p.drivetrain.steer_ratio,
                    "{ratio}"
                );
            }
        }
        assert_eq!(r.ok(), wrong.is_none());
        // The spin Talons were driven by the position loop on the CANcoder, and it all ended
        // disabled.
        let spin = p.corners[0].spin_id;
        assert!(
            probe
                .controls()
                .iter()
                .any(|(id, c)| *id == spin && matches!(c, Control::PositionVoltage { .. })),
            "{:?}",
            probe.controls()
        );
        assert!(!probe.enabled());
        assert_eq!(probe.feeds().last().unwrap().0, Duration::ZERO);
    }
}

/// `check --arm` on a Talon FX robot, unchanged, including the wiring map (motors moved one at a
/// time by ID in their own sense): a healthy robot passes every wiring, step and drive-direction
/// check; a spin motor mounted the other way fails at its corner's wiring as a sign
/// disagreement (`inverted_spin` or `inverted_encoder`: no gyro here to tell which), and that
/// corner's loop on the CANcoder is never closed (its step is not run, its drive check is
/// skipped, and the module stays within the wiring map's small moves); a drive motor
/// mounted the other way fails its drive check (`inverted_drive`). The profile's Pigeon 2 is not
/// played here: its checks fail for want of a reading, which is what they should do.
#[test]
#[allow(clippy::too_many_lines)] // three robots, every corner's rows asserted
fn check_runs_unchanged_on_talons_and_names_the_corner() {
    use swerve_bringup::bringup::check::{self, CheckStatus};
    let p = kraken();
    let spin_inv = |c: &str| p.corner(c).unwrap().calibration.spin_inverted;
    for fault in [None, Some("inverted_spin"), Some("inverted_drive")] {
        let (_hub, mut bus, clock) = hub();
        let bad = "back_left";
        let mut fake = Fake::new(&clock).with_modules(&p, 0.1, |c| {
            let m = spin_inv(c);
            if fault == Some("inverted_spin") && c == bad {
                !m
            } else {
                m
            }
        });
        if fault == Some("inverted_drive") {
            fake.state()
                .drive_reversed
                .push(p.corner(bad).unwrap().drive_id);
        }
        let probe = fake.clone();
        let mut cc = FakeCancoders(fake.clone());
        let guard = ArmGuard::new(&mut bus, &[], StopFlag::new())
            .with_talons(&mut fake, &Rig::profile_talons(&p));
        let mut rig = Rig::new(guard, &p, Some(&mut cc));
        let opts = check::CheckOptions {
            arm: true,
            ..check::CheckOptions::default()
        };
        let r = check::check(&mut rig, &opts, &mut swerve_bringup::bringup::Quiet).unwrap();
        drop(rig);
        let status = |name: &str| {
            r.checks
                .iter()
                .find(|c| c.name == name)
                .unwrap_or_else(|| panic!("no check {name}: {:?}", r.checks))
                .status
        };
        let what = format!("{fault:?}: {:#?}", r.checks);
        assert_eq!(status("configure"), CheckStatus::Pass, "{what}");
        if fault.is_none() {
            assert_eq!(status("module_order"), CheckStatus::Pass, "{what}");
        }
        for c in &p.corners {
            let n = c.name.as_str();
            let faulty = fault.is_some() && n == bad;
            let want = |hit: bool| {
                if faulty && hit {
                    CheckStatus::Fail
                } else {
                    CheckStatus::Pass
                }
            };
            assert_eq!(
                status(&format!("wiring.{n}")),
                want(fault == Some("inverted_spin")),
                "wiring.{n} {what}"
            );
            if fault != Some("inverted_spin") || !faulty {
                assert_eq!(
                    status(&format!("step.{n}")),
                    CheckStatus::Pass,
                    "step.{n} {what}"
                );
            }
            let drive_want = if faulty && fault == Some("inverted_spin") {
                CheckStatus::Skip
            } else {
                want(fault == Some("inverted_drive"))
            };
            assert_eq!(
                status(&format!("drive_direction.{n}")),
                drive_want,
                "drive_direction.{n} {what}"
            );
        }
        if let Some(f) = fault {
            let failing = if f == "inverted_spin" {
                "wiring"
            } else {
                "drive_direction"
            };
            let w = r
                .checks
                .iter()
                .find(|c| c.name == format!("{failing}.{bad}"))
                .unwrap();
            let detail = format!("{:?}", w.detail);
            // The failing check is the corner's own (`wiring.back_left`,
            // `drive_direction.back_left`); the spin finding names it in words too.
            if f == "inverted_spin" {
                assert!(detail.contains(bad), "{detail}");
            } else {
                assert!(detail.contains("drive_inverted"), "{detail}");
            }
            // A spin loop closed on the CANcoder runs away when the motor is mounted the other
            // way (positive feedback); the map moves that motor open-loop, so it sees the sign
            // disagreement (not a noisy encoder, as it did while it closed the loop), and check
            // never closes that loop: the module moved no more than the map's pulses (15° out,
            // 30° back, plus what it coasts), where a runaway turns it without end.
            if f == "inverted_spin" {
                assert!(
                    detail.contains("inverted_spin or inverted_encoder"),
                    "{detail}"
                );
                assert!(!detail.contains("noisy"), "{detail}");
                assert_loop_left_open(&r, &probe, p.corner(bad).unwrap());
            }
        }
        assert!(!probe.enabled(), "ends disabled");
        assert_eq!(probe.feeds().last().unwrap().0, Duration::ZERO);
    }
}

/// `check` did not close `corner`'s spin loop (its step "not run") and its module's true
/// excursion stayed under 40° (the wiring map's pulses: 15° out, 30° back, and their coast).
fn assert_loop_left_open(
    r: &swerve_bringup::bringup::check::CheckReport,
    fake: &Fake,
    corner: &profile::Corner,
) {
    let step_row = r
        .checks
        .iter()
        .find(|c| c.name == format!("step.{}", corner.name))
        .unwrap();
    assert_eq!(
        step_row.status,
        swerve_bringup::bringup::check::CheckStatus::Fail,
        "{step_row:?}"
    );
    assert!(step_row.detail.contains("not run"), "{step_row:?}");
    let excursion = fake.state().modules[&corner.spin_id].excursion;
    assert!(excursion < 40.0 / 360.0, "{} deg", excursion * 360.0);
}

/// The drive loop on a Talon FX robot, headless: armed by the script, it drives the wheels with
/// `VelocityVoltage` through the seam, its odometry follows the fake's wheels (2 s forward at
/// half stick: x grows, y stays), and the run ends with the Talons disabled (a 0 feed and
/// `NeutralOut`). The Pigeon 2 is not played: the loop drives robot-relative and says so.
#[test]
fn the_drive_loop_drives_talons_and_ends_disabled() {
    use swerve_bringup::bringup::drive::{DriveConfig, DriveLoop, Script};
    let p = kraken();
    let (_hub, mut bus, clock) = hub();
    let mut fake =
        Fake::new(&clock).with_modules(&p, 0.0, |c| p.corner(c).unwrap().calibration.spin_inverted);
    let probe = fake.clone();
    let mut cc = FakeCancoders(fake.clone());
    let guard = ArmGuard::new(&mut bus, &[], StopFlag::new())
        .with_talons(&mut fake, &Rig::profile_talons(&p));
    let mut rig = Rig::new(guard, &p, Some(&mut cc));
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(3)),
        ..DriveConfig::default()
    };
    let mut dl = DriveLoop::new(&p, cfg).unwrap();
    let mut src = Script::parse("0.2 arm\n0.5 drive 0.5 0 0\n2.5 stop\n", "test").unwrap();
    let report = dl
        .run(
            &mut rig,
            &mut src,
            &mut swerve_bringup::bringup::Quiet,
            &mut |_| {},
        )
        .unwrap();
    drop(rig);
    assert!(report.arms >= 1, "{report:#?}");
    assert!(report.heartbeats > 50, "{report:#?}");
    let pose = report.pose.unwrap_or_else(|| panic!("{report:#?}"));
    assert!(pose[0] > 0.5, "forward: {pose:?}");
    assert!(pose[1].abs() < 0.05 * pose[0], "straight: {pose:?}");
    let forward = probe.controls().iter().any(|(id, c)| {
        *id == p.corners[0].drive_id
            && matches!(c, Control::VelocityVoltage { velocity_rps, .. } if *velocity_rps > 1.0)
    });
    assert!(forward, "no forward VelocityVoltage");
    assert!(!probe.enabled());
    assert_eq!(probe.feeds().last().unwrap().0, Duration::ZERO);
    for id in Rig::profile_talons(&p) {
        assert!(probe.since_last_feed().contains(&Call::Control(
            id,
            Control::Neutral,
            probe.feeds().last().unwrap().1
        )));
    }
}

static BACKEND: OnceLock<Result<Mutex<PhoenixBackend>, String>> = OnceLock::new();

/// `configure` against CTRE's simulated Talon FXs: applied, verified through CTRE's own
/// serialisers and storage, and nothing left to write the second time.
#[test]
fn ctre_sim_configure_applies_and_verifies_the_profiles_talon_configuration() {
    use swerve_bringup::bringup::configure::{self, ConfigureOptions};
    let Some(mut b) = support::phoenix_sim(&BACKEND, "bringup_talon", "configure") else {
        return;
    };
    let p = kraken();
    for id in Rig::profile_talons(&p) {
        b.set_supply_voltage(id, 12.0).unwrap();
    }
    let (_hub, mut bus, _clock) = hub();
    let backend: &mut PhoenixBackend = &mut b;
    let guard = ArmGuard::new(&mut bus, &[], StopFlag::new())
        .with_talons(backend, &Rig::profile_talons(&p));
    let mut rig = Rig::new(guard, &p, None);
    let mut quiet = swerve_bringup::bringup::Quiet;
    let r = configure::configure(&mut rig, &ConfigureOptions::default(), &mut quiet).unwrap();
    assert!(r.ok(), "{:?}", r.failures());
    let again = configure::configure(&mut rig, &ConfigureOptions::default(), &mut quiet).unwrap();
    assert!(again.ok(), "{:?}", again.failures());
    assert_eq!(again.written, 0, "{again:?}");
    let c = &p.corners[0];
    let held = rig
        .guard
        .talon_port()
        .unwrap()
        .read_config(c.spin_id)
        .unwrap();
    let want = swerve_bringup::profile::talonfx::spin_config(&p, c);
    assert!(want.differences(&held).is_empty(), "{held:?}");
}

/// CTRE's simulated Talon FX behind the guard: a loop that stops feeding lets it disable by
/// itself within a generous bound (a loaded machine; never a speed assertion), and a disarm
/// disables it at once although a feed was pending.
#[test]
fn ctre_sim_talon_obeys_the_guards_enable() {
    let Some(mut b) = support::phoenix_sim(&BACKEND, "bringup_talon", "guard") else {
        return;
    };
    let id = 14;
    b.set_supply_voltage(id, 12.0).unwrap();
    b.apply_config(id, &TalonFxConfig::default()).unwrap();
    let (_hub, mut bus, clock) = hub();
    let backend: &mut PhoenixBackend = &mut b;
    let mut g = ArmGuard::new(&mut bus, &[], StopFlag::new()).with_talons(backend, &[id]);
    let enabled = |g: &mut ArmGuard<'_>| {
        g.talon_port()
            .unwrap()
            .status(id)
            .is_ok_and(|s| s.device_enabled)
    };
    g.arm().unwrap();
    g.talon_control(id, Control::DutyCycle { output: 0.25 })
        .unwrap();
    // The loop runs: one heartbeat per period, in real time.
    let t0 = Instant::now();
    while !enabled(&mut g) {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "never drove while fed"
        );
        clock.advance(HEARTBEAT_PERIOD);
        g.heartbeat().unwrap();
        std::thread::sleep(HEARTBEAT_PERIOD);
    }
    // The loop stalls: nobody feeds; the Talon must stop on its own.
    let stalled = Instant::now();
    while enabled(&mut g) {
        assert!(
            stalled.elapsed() < Duration::from_secs(5),
            "the simulated Talon kept driving 5 s after the loop stalled"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    eprintln!("disabled {:?} after the loop stalled", stalled.elapsed());
    clock.advance(STALL_LIMIT * 2);
    assert!(matches!(
        g.heartbeat(),
        Err(SafetyError::NotArmed(DisarmReason::Stalled))
    ));
    drop(g);
    // Armed again and driving, an e-stop disables at once (no waiting out a feed).
    let backend: &mut PhoenixBackend = &mut b;
    let mut g = ArmGuard::new(&mut bus, &[], StopFlag::new()).with_talons(backend, &[id]);
    g.arm().unwrap();
    g.talon_control(id, Control::DutyCycle { output: 0.25 })
        .unwrap();
    let t0 = Instant::now();
    while !enabled(&mut g) {
        assert!(t0.elapsed() < Duration::from_secs(5), "never drove again");
        clock.advance(HEARTBEAT_PERIOD);
        g.heartbeat().unwrap();
        std::thread::sleep(HEARTBEAT_PERIOD);
    }
    g.disarm(DisarmReason::EStop);
    drop(g);
    assert!(!b.enable_fed(), "the e-stop left the enable on");
    let t0 = Instant::now();
    while b.sim_motor_voltage(id).unwrap().abs() > 1e-6 {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "the e-stop did not disable the simulated Talon"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Issue 12's "done when", on the simulator's own CTRE robot: `swerve check --sim --arm` on the
/// shipped Talon FX profile passes on a clean robot (exit 0) and fails (exit 1) at the faulty
/// corner with the Talon scenarios `inverted_spin`, `inverted_drive` and `swapped_corners`.
#[test]
fn cli_check_on_the_simulated_ctre_robot_passes_clean_and_names_each_faulty_corner() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let profile = root.join("profiles/mk4i-kraken-pigeon2.toml");
    let run = |scenario: Option<&str>| {
        let dir = tempfile::tempdir().unwrap();
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_swerve"));
        c.current_dir(dir.path())
            .args(["check", "--sim", "--arm", "--json", "--profile"])
            .arg(&profile)
            .env("SWERVE_QUIET", "1")
            .env_remove("SWERVE_PROFILE");
        if let Some(s) = scenario {
            c.arg("--scenario").arg(
                root.join("tests/scenarios/talonfx")
                    .join(format!("{s}.toml")),
            );
        }
        let out = c.output().unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{scenario:?}: {e}: {out:?}"));
        let failed: Vec<String> = v["checks"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["status"] == "fail")
            .map(|c| c["name"].as_str().unwrap().to_string())
            .collect();
        (out.status.code(), failed)
    };
    let (code, failed) = run(None);
    assert_eq!(code, Some(0), "clean: {failed:?}");
    assert!(failed.is_empty(), "{failed:?}");
    for (scenario, corner) in [
        ("inverted_spin", "front_left"),
        ("inverted_drive", "back_right"),
        ("swapped_corners", "front_left"),
    ] {
        let (code, failed) = run(Some(scenario));
        assert_eq!(code, Some(1), "{scenario}: {failed:?}");
        assert!(
            failed.iter().any(|n| n.ends_with(&format!(".{corner}"))),
            "{scenario}: {failed:?}"
        );
    }
}

/// The guard keeps each Talon FX CAN ID once, and only 0–62 (the IDs `with_talons` documents;
/// 63 is not a device ID): arming and disarming talk to exactly those Talons. A guard without
/// a Talon FX backend says so (`probe` asks before it reads a Talon).
#[test]
fn the_guard_keeps_each_talon_id_once_and_only_0_to_62() {
    let (_hub, mut bus, clock) = hub();
    let mut fake = Fake::new(&clock);
    let probe = fake.clone();
    assert!(!ArmGuard::new(&mut bus, &[], StopFlag::new()).has_talons());
    let mut g = ArmGuard::new(&mut bus, &[], StopFlag::new())
        .with_talons(&mut fake, &[63, 12, 200, 0, 12, 62]);
    assert!(g.has_talons());
    assert_eq!(g.talon_ids(), [0, 12, 62]);
    g.arm().unwrap();
    g.disarm(DisarmReason::Requested);
    drop(g);
    let mut sent: Vec<u8> = probe.controls().iter().map(|c| c.0).collect();
    assert!(!sent.is_empty(), "a disarm sends NeutralOut");
    sent.sort_unstable();
    sent.dedup();
    assert_eq!(sent, [0, 12, 62]);
}

/// The worst overshoot (percent) and whether `swerve step --sim --arm` passed, on the shipped
/// CTRE profile with its `[spin]` section's `kd` replaced by `kd`.
fn own_model_step_with_spin_kd(kd: &str) -> (f64, bool) {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let shipped = std::fs::read_to_string(root.join("profiles/mk4i-kraken-pigeon2.toml")).unwrap();
    let spin = shipped.find("[spin]").unwrap();
    let at = spin + shipped[spin..].find("\nkd = ").unwrap() + 1;
    let end = at + shipped[at..].find('\n').unwrap();
    let text = format!("{}kd = {kd}{}", &shipped[..at], &shipped[end..]);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("robot.toml");
    std::fs::write(&p, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swerve"))
        .current_dir(dir.path())
        .args(["step", "--sim", "--arm", "--json", "--profile"])
        .arg(&p)
        .env("SWERVE_QUIET", "1")
        .env_remove("SWERVE_PROFILE")
        .output()
        .unwrap();
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("kd {kd}: {e}: {out:?}"));
    let worst = v["corners"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|c| c["steps"].as_array().unwrap())
        .filter_map(|s| s["overshoot_pct"].as_f64())
        .fold(0.0, f64::max);
    (worst, out.status.code() == Some(0))
}

/// The simulator is not kinder than the robot: a Talon FX closing its spin loop on a remote
/// CANcoder hears the module only at the CANcoder's frame rate (100 Hz, CTRE's
/// `core_cancoder.py` "Default Rates"), so the seed's P gain alone rings past `step`'s 25%
/// overshoot limit on the project's own Talon model, as it does (worse) on CTRE's simulated
/// Talon; the shipped profile's D gain damps it. (A model that heard the CANcoder every
/// millisecond overshot 20% with P alone and passed.)
#[test]
fn the_own_talon_model_rings_without_the_shipped_spin_kd_and_settles_with_it() {
    let (ringing, passed) = own_model_step_with_spin_kd("0.0");
    assert!(
        !passed && ringing > 25.0,
        "P alone: worst overshoot {ringing:.1}%"
    );
    let shipped = profile::load(
        &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("profiles/mk4i-kraken-pigeon2.toml"),
    )
    .unwrap()
    .profile;
    let kd = shipped.spin.kd;
    assert!(kd > 0.0, "the shipped profile has a spin D gain");
    let (damped, passed) = own_model_step_with_spin_kd(&kd.to_string());
    assert!(
        passed && damped < 10.0,
        "kd {kd}: worst overshoot {damped:.1}%"
    );
}
