//! The project's own CTRE Talon FX: the device as CTRE ships and documents it, driven by the
//! simulator's motor physics ([`super::motor`]), behind the same
//! [`TalonFxBackend`](crate::devices::ctre_phoenix::talonfx::TalonFxBackend) as CTRE's runtime
//! (see [`super::node::SimTalons`]).
//!
//! What the model does, with CTRE's sources (`../shared/reference/TALONFX.md`, from CTRE's
//! `phoenix6` 26.x Python package and the Phoenix 6 documentation):
//! * **factory defaults at power-up** ([`TalonFxConfig::default`], `config_groups.py`): gains 0,
//!   coast, counter-clockwise positive, rotor sensor, ratios 1, stator 120 A / supply 70 A. A
//!   scenario's `persisted_config` fault is what earlier robot code left in the device instead.
//!   The configuration lives in the device and survives a power cycle (§1(a));
//! * **the non-FRC enable** (§2, `c_ctre_phoenix6_unmanaged_feed_enable`): the device drives only
//!   while the last feed's timeout has not run out; "a timeout of 0 disables actuators" at once.
//!   Disabled, the output is neutral with the configured neutral mode and `ControlMode` reads
//!   `DisabledOutput`. An **FRC-locked** device never enables however it is fed (§2: it needs a
//!   Driver Station's enable until a Tuner X factory default);
//! * **controls** (§1(b)), in the device's own (inverted) frame, clamped to ±`PeakForwardVoltage`
//!   and to the supply: `DutyCycleOut` (a fraction of the supply), `VoltageOut`,
//!   `PositionVoltage` and `VelocityVoltage` on slot 0, as CTRE defines the gains (Phoenix 6
//!   docs, `api-reference/device-specific/talonfx/closed-loop-requests`, and the gain units in
//!   `configs/config_groups.py` `Slot0Configs`): `kP` volts per rotation of error (per rotation
//!   per second of error for velocity), `kI` per rotation·second, `kD` per rotation per second
//!   of error derivative, `kS` volts with the sign of the velocity setpoint (the factory
//!   `StaticFeedforwardSign = UseVelocitySign`), `kV` volts per requested rotation per second,
//!   `kA` volts per requested rotation per second², plus the request's feedforward. `kG` is 0 (a
//!   swerve has no gravity load and [`TalonFxConfig`] does not carry it). `NeutralOut` applies the
//!   neutral mode;
//! * **inversion in the device** (`MotorOutput.Inverted`, SPN 1901): clockwise-positive negates
//!   both the output and the rotor sensor as the device reports them;
//! * **ratios** (§1(b)): mechanism rotations = sensor rotations / `SensorToMechanismRatio`; the
//!   sensor is the rotor, or the remote CANcoder's continuous position (`RemoteCANcoder`),
//!   heard only as often as the CANcoder sends it ([`REMOTE_FRAME_PERIOD`]: the loop acts on
//!   the last frame meanwhile); `RotorToSensorRatio` only matters to a fused sensor;
//! * **fused CANcoder needs Pro** (§2): this is an unlicensed device (what a team's Talons are
//!   unless they bought Pro), so `FusedCANcoder` falls back to the remote CANcoder and raises
//!   `UsingFusedCANcoderWhileUnlicensed`. (CTRE's simulation needs no license, so CTRE's
//!   simulated Talon does not raise it: the one place the two are meant to differ.) A remote
//!   CANcoder that is not on the bus raises `MissingRemoteSensor` and the closed loops give no
//!   output;
//! * **current limits**, as far as the first-order motor model allows: the stator current is
//!   `(V − back-EMF)/R` and the supply current `stator × |V| / V_supply`; a limit lowers the
//!   applied voltage until the current is within it and raises `StatorCurrLimit` /
//!   `SupplyCurrLimit` (the 26.x lower supply limit, 40 A after 1 s, is not modelled: the
//!   configuration does not carry it).

use std::collections::BTreeSet;
use std::time::Duration;

use crate::devices::ctre_phoenix::FirmwareVersion;
use crate::devices::ctre_phoenix::talonfx::{
    Control, FeedbackSource, TalonFxConfig, TalonFxFaults, TalonFxStatus,
};

/// The firmware the simulated Talons report (the season of the Phoenix 6 libraries, 26.x:
/// firmware must be the same year as the libraries, TALONFX.md "Version warning").
pub const FIRMWARE: FirmwareVersion = FirmwareVersion {
    major: 26,
    minor: 1,
    bugfix: 0,
    build: 0,
};

/// `ControlModeValue` numbers (`signals/spn_enums.py`, 26.x).
pub mod control_mode {
    pub const DISABLED_OUTPUT: i32 = 0;
    pub const NEUTRAL_OUT: i32 = 1;
    pub const DUTY_CYCLE_OUT: i32 = 3;
    pub const VOLTAGE_OUT: i32 = 11;
    pub const POSITION_VOLTAGE: i32 = 12;
    pub const VELOCITY_VOLTAGE: i32 = 13;
}

/// The motor behind the Talon, for its current figures: free speed and stall current at 12 V.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorFigures {
    pub free_speed_rpm: f64,
    pub stall_current_a: f64,
}

impl MotorFigures {
    /// Winding resistance, Ω (`12 V / I_stall`).
    #[must_use]
    pub fn resistance(&self) -> f64 {
        12.0 / self.stall_current_a
    }

    /// Back-EMF per rotor rotation per second, V.
    #[must_use]
    pub fn volts_per_rps(&self) -> f64 {
        12.0 / (self.free_speed_rpm / 60.0)
    }
}

/// How often a remote CANcoder's position reaches the Talon FX: the CANcoder's `Position` /
/// `Velocity` frames, 100 Hz by default on CAN 2.0 (CTRE's `core_cancoder.py`, "Default Rates").
/// A Talon closing its loop on a remote CANcoder sees the module's angle only this often (CTRE's
/// simulated Talon does too: `tests/sim_talonfx_conformance.rs`).
pub const REMOTE_FRAME_PERIOD: Duration = Duration::from_millis(10);

/// A remote CANcoder as the Talon hears it over CAN: its absolute position (rotations, after its
/// own offset and direction) and velocity; `None` when it is not on the bus.
pub type RemoteSample = Option<(f64, f64)>;

/// One simulated Talon FX (the device; the motor it turns is the robot's).
#[allow(clippy::struct_excessive_bools)] // independent facts of the device's state
#[derive(Debug, Clone)]
pub struct TalonFxSim {
    pub id: u8,
    motor: MotorFigures,
    /// What the device holds (in flash: kept across power cycles).
    config: TalonFxConfig,
    /// The runtime's repeated control request (the runtime re-sends it at 100 Hz, so it is still
    /// there after the device reboots).
    control: Control,
    pub frc_locked: bool,
    supply_v: f64,
    /// Rotor position and velocity as the physics has them, counter-clockwise positive seen from
    /// the front of the motor (CTRE's sim-state convention, TALONFX.md §3).
    raw_rotor_rot: f64,
    rotor_rps: f64,
    /// The (inverted) rotor reading that the device calls zero (power-up, `set_position`).
    rotor_zero: f64,
    /// The remote CANcoder's continuous position, unwrapped from its absolute readings, as its
    /// last frame carried it.
    remote: Option<(f64, f64)>,
    remote_missing: bool,
    /// When the remote CANcoder's next frame reaches the Talon ([`REMOTE_FRAME_PERIOD`]).
    remote_frame_due: Duration,
    integral: f64,
    last_mode: i32,
    enabled: bool,
    /// Output in the device's frame (what `MotorVoltage` reports), V.
    output_v: f64,
    neutral: bool,
    stator_a: f64,
    supply_a: f64,
    active: BTreeSet<&'static str>,
    sticky: BTreeSet<&'static str>,
}

fn inv(config: &TalonFxConfig) -> f64 {
    if config.clockwise_positive { -1.0 } else { 1.0 }
}

impl TalonFxSim {
    /// A Talon out of the box (factory defaults, no control request, not FRC-locked), on a
    /// `supply_v` battery.
    #[must_use]
    pub fn new(id: u8, motor: MotorFigures, supply_v: f64) -> Self {
        Self {
            id,
            motor,
            config: TalonFxConfig::default(),
            control: Control::Neutral,
            frc_locked: false,
            supply_v: supply_v.max(4.0),
            raw_rotor_rot: 0.0,
            rotor_rps: 0.0,
            rotor_zero: 0.0,
            remote: None,
            remote_missing: false,
            remote_frame_due: Duration::ZERO,
            integral: 0.0,
            last_mode: control_mode::DISABLED_OUTPUT,
            enabled: false,
            output_v: 0.0,
            neutral: true,
            stator_a: 0.0,
            supply_a: 0.0,
            active: BTreeSet::new(),
            sticky: BTreeSet::new(),
        }
    }

    /// The configuration the device holds.
    #[must_use]
    pub const fn config(&self) -> &TalonFxConfig {
        &self.config
    }

    /// Stores `config` (already validated).
    pub fn store_config(&mut self, config: &TalonFxConfig) {
        self.config = *config;
    }

    /// The stored configuration as earlier robot code left it (a scenario's `persisted_config`).
    pub fn left_config(&mut self, config: TalonFxConfig) {
        self.config = config;
    }

    /// Turns the device off and on: the configuration stays, the position restarts (the rotor
    /// sensor at 0, a remote CANcoder at its absolute position), the closed loop's state clears.
    pub fn power_cycle(&mut self) {
        self.rotor_zero = inv(&self.config) * self.raw_rotor_rot;
        self.remote = None;
        self.integral = 0.0;
        self.sticky.clear();
        self.active.clear();
    }

    /// The runtime's control request (already validated).
    pub fn set_control(&mut self, control: Control) {
        self.control = control;
    }

    /// `SupplyVoltage` (CTRE promotes anything below 4 V to 4 V).
    pub fn set_supply_voltage(&mut self, volts: f64) {
        self.supply_v = volts.max(4.0);
    }

    /// What the physics says the rotor does at `now` (counter-clockwise positive, rotor rotations
    /// and rotations per second), and what the remote CANcoder the configuration names reads.
    /// The rotor is the Talon's own sensor, seen at once; the CANcoder is another device on the
    /// bus, heard only when its next `Position` frame arrives ([`REMOTE_FRAME_PERIOD`]).
    pub fn observe(
        &mut self,
        now: Duration,
        raw_rotor_rot: f64,
        rotor_rps: f64,
        remote: RemoteSample,
    ) {
        self.raw_rotor_rot = raw_rotor_rot;
        self.rotor_rps = rotor_rps;
        match remote {
            Some(_) if self.remote.is_some() && now < self.remote_frame_due => {}
            Some((abs, vel)) => {
                self.remote_frame_due = now + REMOTE_FRAME_PERIOD;
                self.remote_missing = false;
                self.remote = Some(match self.remote {
                    None => (abs, vel),
                    Some((cont, _)) => {
                        let mut d = (abs - cont).rem_euclid(1.0);
                        if d > 0.5 {
                            d -= 1.0;
                        }
                        (cont + d, vel)
                    }
                });
            }
            None => self.remote_missing = true,
        }
    }

    fn uses_remote(&self) -> bool {
        !matches!(self.config.feedback, FeedbackSource::Rotor)
    }

    fn sensor_rotor(&self) -> f64 {
        inv(&self.config) * self.raw_rotor_rot - self.rotor_zero
    }

    /// Mechanism position and velocity (`Position`, `Velocity`).
    #[must_use]
    pub fn mechanism(&self) -> (f64, f64) {
        let s2m = self.config.sensor_to_mechanism_ratio;
        if self.uses_remote() {
            let (p, v) = self.remote.unwrap_or((0.0, 0.0));
            (p / s2m, v / s2m)
        } else {
            (
                self.sensor_rotor() / s2m,
                inv(&self.config) * self.rotor_rps / s2m,
            )
        }
    }

    /// `set_position`: the mechanism position the device reports from now on. With a remote
    /// sensor the position is the CANcoder's, so only the rotor's zero moves.
    pub fn set_position(&mut self, position_rot: f64) {
        let s2m = self.config.sensor_to_mechanism_ratio;
        let rotor_now = inv(&self.config) * self.raw_rotor_rot;
        self.rotor_zero = rotor_now - position_rot * s2m;
    }

    /// One control period (`dt_s`; the simulator ticks every millisecond, the Talon's own loop
    /// runs at 1 kHz): `fed` says whether the non-FRC enable is fresh. Returns the bridge's
    /// voltage in the physics' frame (counter-clockwise positive), `None` for neutral, and whether
    /// the neutral mode is brake.
    pub fn step(&mut self, dt_s: f64, fed: bool) -> (Option<f64>, bool) {
        self.enabled = fed && !self.frc_locked;
        let mut faults: BTreeSet<&'static str> = BTreeSet::new();
        if matches!(self.config.feedback, FeedbackSource::FusedCancoder { .. }) {
            faults.insert("UsingFusedCANcoderWhileUnlicensed");
        }
        if self.uses_remote() && self.remote_missing {
            faults.insert("MissingRemoteSensor");
        }
        let mode = if self.enabled {
            match self.control {
                Control::DutyCycle { .. } => control_mode::DUTY_CYCLE_OUT,
                Control::Voltage { .. } => control_mode::VOLTAGE_OUT,
                Control::PositionVoltage { .. } => control_mode::POSITION_VOLTAGE,
                Control::VelocityVoltage { .. } => control_mode::VELOCITY_VOLTAGE,
                Control::Neutral => control_mode::NEUTRAL_OUT,
            }
        } else {
            control_mode::DISABLED_OUTPUT
        };
        if mode != self.last_mode {
            self.integral = 0.0;
            self.last_mode = mode;
        }
        let closed_loop_blind = self.uses_remote() && self.remote_missing;
        let want = if self.enabled {
            self.control_law(dt_s, closed_loop_blind)
        } else {
            None
        };
        let brake = self.config.brake;
        let r = self.motor.resistance();
        // Back-EMF in the device's frame.
        let emf = inv(&self.config) * self.rotor_rps * self.motor.volts_per_rps();
        let out = want.map(|v| {
            let peak = self.config.peak_voltage_v.min(self.supply_v);
            let mut v = v.clamp(-peak, peak);
            if let Some(lim) = self.config.stator_current_limit_a
                && ((v - emf) / r).abs() > lim
            {
                v = emf + (v - emf).signum() * lim * r;
                faults.insert("StatorCurrLimit");
            }
            if let Some(lim) = self.config.supply_current_limit_a {
                let supply = |v: f64| ((v - emf) / r * v / self.supply_v).abs();
                if supply(v) > lim {
                    // Lower |V - emf| by bisection until the battery side is within the limit.
                    let (mut lo, mut hi) = (0.0, 1.0);
                    for _ in 0..30 {
                        let mid = f64::midpoint(lo, hi);
                        if supply(emf + (v - emf) * mid) > lim {
                            hi = mid;
                        } else {
                            lo = mid;
                        }
                    }
                    v = emf + (v - emf) * lo;
                    faults.insert("SupplyCurrLimit");
                }
            }
            v
        });
        self.neutral = out.is_none();
        self.output_v = out.unwrap_or(0.0);
        self.stator_a = match out {
            Some(v) => ((v - emf) / r).abs(),
            None if brake => (emf / r).abs(),
            None => 0.0,
        };
        self.supply_a = out.map_or(0.0, |v| self.stator_a * (v / self.supply_v).abs());
        self.sticky.extend(faults.iter().copied());
        self.active = faults;
        (out.map(|v| inv(&self.config) * v), brake)
    }

    /// The request's output before the limits, device frame (`None`: neutral).
    fn control_law(&mut self, dt_s: f64, closed_loop_blind: bool) -> Option<f64> {
        let (pos, vel) = self.mechanism();
        let g = self.config.slot0;
        match self.control {
            Control::Neutral => None,
            Control::DutyCycle { output } => Some(output * self.supply_v),
            Control::Voltage { volts } => Some(volts),
            Control::PositionVoltage { .. } | Control::VelocityVoltage { .. }
                if closed_loop_blind =>
            {
                None
            }
            Control::PositionVoltage {
                position_rot,
                velocity_rps,
                feedforward_v,
            } => {
                let err = position_rot - pos;
                self.integral += err * dt_s;
                // The error's derivative: the requested velocity less the measured one.
                let derr = velocity_rps - vel;
                Some(
                    g.kp * err
                        + g.ki * self.integral
                        + g.kd * derr
                        + g.ks * sign(velocity_rps)
                        + g.kv * velocity_rps
                        + feedforward_v,
                )
            }
            Control::VelocityVoltage {
                velocity_rps,
                acceleration_rps2,
                feedforward_v,
            } => {
                let err = velocity_rps - vel;
                self.integral += err * dt_s;
                // The error's derivative: the requested acceleration less the measured one,
                // which a first-order rotor makes small; kD acts on the requested part.
                Some(
                    g.kp * err
                        + g.ki * self.integral
                        + g.kd * acceleration_rps2
                        + g.ks * sign(velocity_rps)
                        + g.kv * velocity_rps
                        + g.ka * acceleration_rps2
                        + feedforward_v,
                )
            }
        }
    }

    /// The status signals now, stamped `at`.
    #[must_use]
    pub fn status(&self, at: Duration) -> TalonFxStatus {
        let (position_rot, velocity_rps) = self.mechanism();
        TalonFxStatus {
            position_rot,
            velocity_rps,
            motor_voltage_v: self.output_v,
            supply_current_a: self.supply_a,
            stator_current_a: self.stator_a,
            supply_voltage_v: self.supply_v,
            device_temp_c: 25.0,
            device_enabled: self.enabled,
            robot_enabled: self.enabled,
            control_mode: self.last_mode,
            timestamp: at,
        }
    }

    /// `MotorVoltage` in the physics' frame (what CTRE's sim state reports).
    #[must_use]
    pub fn bridge_voltage(&self) -> f64 {
        inv(&self.config) * self.output_v
    }

    /// Active and sticky faults, by CTRE's names.
    #[must_use]
    pub fn faults(&self) -> TalonFxFaults {
        let names = |set: &BTreeSet<&'static str>| {
            crate::devices::ctre_phoenix::talonfx::FAULTS
                .iter()
                .map(|(n, _, _)| *n)
                .filter(|n| set.contains(n))
                .collect()
        };
        TalonFxFaults {
            active: names(&self.active),
            sticky: names(&self.sticky),
        }
    }
}

fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// How long a feed keeps the runtime's enable on: until `fed_at + timeout`; a zero timeout turns
/// it off at once (TALONFX.md §2).
#[must_use]
pub fn enable_until(now: Duration, timeout: Duration) -> Option<Duration> {
    (!timeout.is_zero()).then_some(now + timeout)
}

/// How late a Talon FX follows the runtime's non-FRC enable, both ways. Measured against CTRE's
/// simulated Talon FX (26.3.0, `tests/sim_talonfx_conformance.rs`, three runs): the bridge came
/// on 102–119 ms after the first feed (the loop feeding every 10 ms), went off 186–190 ms after a
/// last 100 ms feed and 89–91 ms after a zero feed, while a new control request reached the
/// bridge within one 10 ms loop. CTRE documents the timeout, not this delay; the model keeps the
/// delay so that nothing stops sooner in simulation than on CTRE's device (the runtime's own
/// state, [`EnableLine::runtime_on`], changes at once, as `unmanaged_get_enable_state` does).
pub const ENABLE_LATENCY: Duration = Duration::from_millis(90);

/// The process's non-FRC enable as the runtime holds it and as the devices see it
/// ([`ENABLE_LATENCY`] late).
#[derive(Debug, Clone, Default)]
pub struct EnableLine {
    /// Each feed: when, and until when it enables (`None`: a zero feed), oldest first; only
    /// what the devices have yet to see, and the one they see now, are kept.
    feeds: std::collections::VecDeque<(Duration, Option<Duration>)>,
}

impl EnableLine {
    /// `feed_enable(timeout)` at `now`.
    pub fn feed(&mut self, now: Duration, timeout: Duration) {
        self.feeds.push_back((now, enable_until(now, timeout)));
        if self.feeds.len() > 4096 {
            self.feeds.pop_front();
        }
    }

    /// Whether the runtime's enable is on at `now`.
    #[must_use]
    pub fn runtime_on(&self, now: Duration) -> bool {
        self.feeds
            .back()
            .and_then(|f| f.1)
            .is_some_and(|until| now < until)
    }

    /// Whether the devices drive at `now`: the runtime's enable as it was [`ENABLE_LATENCY`] ago.
    pub fn device_on(&mut self, now: Duration) -> bool {
        let Some(seen) = now.checked_sub(ENABLE_LATENCY) else {
            return false;
        };
        while self.feeds.len() >= 2 && self.feeds[1].0 <= seen {
            self.feeds.pop_front();
        }
        self.feeds
            .front()
            .filter(|f| f.0 <= seen)
            .and_then(|f| f.1)
            .is_some_and(|until| seen < until)
    }
}

/// The project's Talon FX model on its own, in real time, fed by a caller playing the physics
/// exactly as CTRE's simulated Talon is ([`TalonFxSimInputs`]): the same conformance tests run
/// against this and against CTRE's device (`tests/sim_talonfx_conformance.rs`). Every call first
/// runs the devices' 1 kHz control loop up to now.
#[derive(Debug)]
pub struct TalonBench {
    clock: crate::can::clock::Clock,
    stepped: Duration,
    enable: EnableLine,
    talons: std::collections::BTreeMap<u8, TalonFxSim>,
    motor: MotorFigures,
}

impl TalonBench {
    /// Talons of `motor` (created on first use, at factory defaults), on the monotonic clock.
    #[must_use]
    pub fn new(motor: MotorFigures) -> Self {
        let clock = crate::can::clock::Clock::monotonic();
        Self {
            stepped: clock.now(),
            clock,
            enable: EnableLine::default(),
            talons: std::collections::BTreeMap::new(),
            motor,
        }
    }

    fn run(&mut self) {
        let now = self.clock.now();
        while self.stepped + Duration::from_millis(1) <= now {
            self.stepped += Duration::from_millis(1);
            let fed = self.enable.device_on(self.stepped);
            for t in self.talons.values_mut() {
                t.step(0.001, fed);
            }
        }
    }

    fn talon(
        &mut self,
        id: u8,
    ) -> Result<&mut TalonFxSim, crate::devices::ctre_phoenix::CtreError> {
        crate::devices::ctre_phoenix::check_id(id)?;
        self.run();
        let motor = self.motor;
        Ok(self
            .talons
            .entry(id)
            .or_insert_with(|| TalonFxSim::new(id, motor, 12.0)))
    }

    /// Turns Talon `id` off and on (its configuration stays).
    pub fn power_cycle(&mut self, id: u8) -> Result<(), crate::devices::ctre_phoenix::CtreError> {
        self.talon(id)?.power_cycle();
        Ok(())
    }
}

use crate::devices::ctre_phoenix::CtreError;
use crate::devices::ctre_phoenix::talonfx::{FrcLock, TalonFxBackend, TalonFxSimInputs};

impl TalonFxBackend for TalonBench {
    fn name(&self) -> &'static str {
        "talon model"
    }
    fn now(&self) -> Duration {
        self.clock.now()
    }
    fn apply_config(&mut self, id: u8, config: &TalonFxConfig) -> Result<(), CtreError> {
        config.validate()?;
        self.talon(id)?.store_config(config);
        Ok(())
    }
    fn read_config(&mut self, id: u8) -> Result<TalonFxConfig, CtreError> {
        Ok(*self.talon(id)?.config())
    }
    fn set_control(&mut self, id: u8, control: Control) -> Result<(), CtreError> {
        control.validate()?;
        self.talon(id)?.set_control(control);
        Ok(())
    }
    fn set_position(&mut self, id: u8, position_rot: f64) -> Result<(), CtreError> {
        if !position_rot.is_finite() {
            return Err(CtreError::InvalidConfig(format!(
                "Talon FX position {position_rot} is not a number"
            )));
        }
        self.talon(id)?.set_position(position_rot);
        Ok(())
    }
    fn status(&mut self, id: u8) -> Result<TalonFxStatus, CtreError> {
        let now = self.clock.now();
        Ok(self.talon(id)?.status(now))
    }
    fn faults(&mut self, id: u8) -> Result<TalonFxFaults, CtreError> {
        Ok(self.talon(id)?.faults())
    }
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.talon(id)?;
        Ok(FIRMWARE)
    }
    fn frc_lock(&mut self, id: u8) -> FrcLock {
        match self.talon(id) {
            Ok(_) => FrcLock::Unknown("the device does not publish FrcLock, SPN 830".into()),
            Err(e) => FrcLock::Unknown(e.to_string()),
        }
    }
    fn feed_enable(&mut self, timeout: Duration) -> Result<(), CtreError> {
        self.run();
        self.enable.feed(self.clock.now(), timeout);
        Ok(())
    }
    fn enable_fed(&self) -> bool {
        self.enable.runtime_on(self.clock.now())
    }
}

impl TalonFxSimInputs for TalonBench {
    fn set_supply_voltage(&mut self, id: u8, volts: f64) -> Result<(), CtreError> {
        self.talon(id)?.set_supply_voltage(volts);
        Ok(())
    }
    fn set_raw_rotor_position(&mut self, id: u8, rotations: f64) -> Result<(), CtreError> {
        let t = self.talon(id)?;
        let vel = t.rotor_rps;
        t.observe(Duration::ZERO, rotations, vel, None);
        Ok(())
    }
    fn set_rotor_velocity(&mut self, id: u8, rps: f64) -> Result<(), CtreError> {
        let t = self.talon(id)?;
        let pos = t.raw_rotor_rot;
        t.observe(Duration::ZERO, pos, rps, None);
        Ok(())
    }
    fn sim_motor_voltage(&mut self, id: u8) -> Result<f64, CtreError> {
        Ok(self.talon(id)?.bridge_voltage())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::ctre_phoenix::talonfx::Slot0;

    const KRAKEN: MotorFigures = MotorFigures {
        free_speed_rpm: 6000.0,
        stall_current_a: 366.0,
    };

    #[test]
    fn out_of_the_box_it_is_factory_default_and_drives_nothing_unfed() {
        let mut t = TalonFxSim::new(1, KRAKEN, 12.0);
        assert_eq!(*t.config(), TalonFxConfig::default());
        t.set_control(Control::Voltage { volts: 6.0 });
        assert_eq!(t.step(0.001, false), (None, false));
        assert_eq!(
            t.status(Duration::ZERO).control_mode,
            control_mode::DISABLED_OUTPUT
        );
        // Fed, at stall: the factory 120 A stator limit holds 6 V down to 120 A × R.
        let v = t.step(0.001, true).0.unwrap();
        assert!((v - 120.0 * 12.0 / 366.0).abs() < 1e-9, "{v}");
        assert_eq!(t.faults().active, vec!["StatorCurrLimit"]);
    }

    #[test]
    fn position_voltage_is_kp_times_error_plus_feedforwards() {
        let mut t = TalonFxSim::new(1, KRAKEN, 12.0);
        t.store_config(&TalonFxConfig {
            slot0: Slot0 {
                kp: 2.0,
                ks: 0.25,
                kv: 0.1,
                ..Slot0::default()
            },
            stator_current_limit_a: None,
            supply_current_limit_a: None,
            ..TalonFxConfig::default()
        });
        t.set_control(Control::PositionVoltage {
            position_rot: 1.0,
            velocity_rps: 2.0,
            feedforward_v: 0.5,
        });
        // 2 V/rot × 1 rot + kD 0 + kS 0.25 (velocity setpoint positive) + 0.1 × 2 + 0.5.
        let v = t.step(0.001, true).0.unwrap();
        assert!((v - 2.95).abs() < 1e-9, "{v}");
    }

    #[test]
    fn inverted_negates_the_bridge_and_the_sensor() {
        let mut t = TalonFxSim::new(1, KRAKEN, 12.0);
        t.store_config(&TalonFxConfig {
            clockwise_positive: true,
            ..TalonFxConfig::default()
        });
        t.set_control(Control::Voltage { volts: 3.0 });
        assert_eq!(t.step(0.001, true).0, Some(-3.0));
        assert!((t.status(Duration::ZERO).motor_voltage_v - 3.0).abs() < 1e-12);
        t.observe(Duration::ZERO, -2.0, -1.0, None);
        assert_eq!(t.mechanism(), (2.0, 1.0));
    }

    #[test]
    fn the_stator_limit_caps_the_current_at_stall() {
        let mut t = TalonFxSim::new(1, KRAKEN, 12.0);
        t.store_config(&TalonFxConfig {
            stator_current_limit_a: Some(40.0),
            supply_current_limit_a: None,
            ..TalonFxConfig::default()
        });
        t.set_control(Control::Voltage { volts: 12.0 });
        let v = t.step(0.001, true).0.unwrap();
        // At rest: 40 A × (12 V / 366 A).
        assert!((v - 40.0 * 12.0 / 366.0).abs() < 1e-9, "{v}");
        let s = t.status(Duration::ZERO);
        assert!((s.stator_current_a - 40.0).abs() < 1e-9);
        assert_eq!(t.faults().active, vec!["StatorCurrLimit"]);
    }

    #[test]
    fn an_unlicensed_fused_cancoder_falls_back_to_remote_and_says_so() {
        let mut t = TalonFxSim::new(1, KRAKEN, 12.0);
        t.store_config(&TalonFxConfig {
            feedback: FeedbackSource::FusedCancoder { id: 11 },
            ..TalonFxConfig::default()
        });
        t.observe(Duration::ZERO, 5.0, 0.0, Some((0.25, 0.0)));
        t.step(0.001, true);
        assert!((t.mechanism().0 - 0.25).abs() < 1e-12);
        assert!(
            t.faults()
                .active
                .contains(&"UsingFusedCANcoderWhileUnlicensed")
        );
        // The remote CANcoder unwraps across its discontinuity (at its next frame).
        t.observe(REMOTE_FRAME_PERIOD, 5.0, 0.0, Some((0.95, 0.0)));
        assert!((t.mechanism().0 + 0.05).abs() < 1e-9);
        t.observe(REMOTE_FRAME_PERIOD * 2, 5.0, 0.0, None);
        t.set_control(Control::PositionVoltage {
            position_rot: 1.0,
            velocity_rps: 0.0,
            feedforward_v: 0.0,
        });
        assert_eq!(t.step(0.001, true).0, None);
        assert!(t.faults().active.contains(&"MissingRemoteSensor"));
    }

    /// A Talon closing its loop on a remote CANcoder hears the module only when the CANcoder's
    /// next `Position` frame arrives (100 Hz by default on CAN 2.0): between frames the loop
    /// acts on the last one, as on the robot; its own rotor it sees at once.
    #[test]
    fn a_remote_cancoder_is_heard_only_at_its_frame_rate() {
        let ms = Duration::from_millis;
        let mut t = TalonFxSim::new(1, KRAKEN, 12.0);
        t.store_config(&TalonFxConfig {
            feedback: FeedbackSource::RemoteCancoder { id: 11 },
            slot0: Slot0 {
                kp: 10.0,
                ..Slot0::default()
            },
            ..TalonFxConfig::default()
        });
        t.set_control(Control::PositionVoltage {
            position_rot: 0.0,
            velocity_rps: 0.0,
            feedforward_v: 0.0,
        });
        t.observe(ms(0), 0.0, 0.0, Some((0.1, 0.0)));
        assert!((t.mechanism().0 - 0.1).abs() < 1e-12);
        for k in 1..10 {
            t.observe(ms(k), 3.0, 1.0, Some((0.1 + 0.01 * k as f64, 0.5)));
            assert!((t.mechanism().0 - 0.1).abs() < 1e-12, "{k} ms: heard early");
            let v = t.step(0.001, true).0.unwrap();
            assert!((v + 1.0).abs() < 1e-9, "acts on the last frame: {v}");
        }
        t.observe(REMOTE_FRAME_PERIOD, 3.0, 1.0, Some((0.2, 0.5)));
        assert!((t.mechanism().0 - 0.2).abs() < 1e-12);
        assert!((t.mechanism().1 - 0.5).abs() < 1e-12);
        // The rotor is the Talon's own sensor (seen at once): with the rotor as feedback it follows.
        let mut r = TalonFxSim::new(2, KRAKEN, 12.0);
        r.observe(ms(0), 0.0, 0.0, None);
        r.observe(ms(1), 3.0, 1.0, None);
        assert!((r.mechanism().0 - 3.0).abs() < 1e-12);
    }

    #[test]
    fn an_frc_locked_talon_never_enables() {
        let mut t = TalonFxSim::new(1, KRAKEN, 12.0);
        t.frc_locked = true;
        t.set_control(Control::DutyCycle { output: 0.5 });
        assert_eq!(t.step(0.001, true).0, None);
        assert!(!t.status(Duration::ZERO).device_enabled);
    }

    #[test]
    fn the_devices_follow_the_enable_late_and_a_zero_feed_turns_it_off() {
        assert_eq!(enable_until(Duration::from_secs(1), Duration::ZERO), None);
        let ms = Duration::from_millis;
        let mut e = EnableLine::default();
        e.feed(ms(1000), ms(100));
        assert!(e.runtime_on(ms(1000)) && !e.device_on(ms(1000)));
        assert!(e.device_on(ms(1090)) && e.device_on(ms(1189)));
        assert!(!e.runtime_on(ms(1100)) && !e.device_on(ms(1190)));
        e.feed(ms(2000), ms(1000));
        e.feed(ms(2050), Duration::ZERO);
        assert!(!e.runtime_on(ms(2050)));
        assert!(e.device_on(ms(2139)) && !e.device_on(ms(2140)));
    }
}
