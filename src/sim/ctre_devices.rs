//! The simulated robot with CTRE's own simulated Talon FXs and Pigeon 2 (`--sim --ctre-sim`),
//! beside CTRE's simulated CANcoders ([`super::ctre_cancoders`]). One Phoenix 6 runtime serves
//! them all: the runtime is process-wide ([`PhoenixBackend::open_simulation`] hands out handles
//! to the one loaded library).
//!
//! **Talon FX** (TALONFX.md §3, CTRE's `simulation-intro` loop): CTRE's simulated Talon is the
//! device (configuration, controls, closed loops, enable, status); the simulator's motor physics
//! is the motor. Before every call on a Talon the glue reads CTRE's `MotorVoltage` output
//! ([`TalonFxSimInputs::sim_motor_voltage`]), hands it to the simulator's rotor for that Talon
//! (which then ignores the project's own Talon model), and feeds the rotor's position and
//! velocity back as `RawRotorPosition` / `RotorVelocity`. Both are in the rotor's
//! counter-clockwise-positive frame: CTRE's device applies its `Inverted` configuration itself,
//! and the sim state has no orientation of its own (the Python wrapper's `Orientation` is the
//! caller's business, TALONFX.md §3), so the glue negates nothing; the mechanical linkage (a
//! module built the other way) is the simulator's, as for every motor.
//!
//! After a device's first exchange nothing here waits on CTRE's clock: the rotor is handed over
//! with [`TalonFxSimInputs::feed_rotor`] (a real Talon's motor turns whether or not anyone
//! waits for the next status frame) and the status read is the latest frame, stamped as old on
//! the simulator's clock as it is on CTRE's; and the simulator's bus clock is kept from running
//! ahead of CTRE's real-time one ([`super::ctre_cancoders::Pace`]). (Waiting for two fresh
//! frames per exchange, as the setters do, cost 20–30 ms of real time per Talon per read: the
//! rig's 8 Talons every 5 ms of bus time made `check --ctre-sim` run about 40 times slower than
//! real time.) The Pigeon 2 and the CANcoders are read the same way: the input handed over
//! without waiting, the reading CTRE's latest frame, stamped when the physics was where the frame
//! says ([`super::ctre_cancoders::Handed`]).
//!
//! Where CTRE's simulation cannot show a fault the scenario sets, the glue keeps it: a Talon
//! the scenario makes missing or silent answers nothing (CTRE's sim would create it on demand),
//! an FRC-locked one is never driven (CTRE's simulated devices cannot be FRC-locked) and reports
//! itself disabled, and a `persisted_config` is applied to CTRE's device when it is first used.
//!
//! **Pigeon 2** (GYRO.md §3.4): the chassis yaw since power-up, degrees, counter-clockwise
//! positive, is CTRE's `RawYaw` input (its `AngularVelocityZ` the yaw rate); the yaw, mount pose
//! and firmware come back from CTRE's device.
//!
//! CTRE's simulated devices keep their configuration in `./ctre_sim/` in the current directory,
//! as real ones keep it in flash.

use std::collections::HashSet;
use std::time::Duration;

use crate::devices::ctre_phoenix::phoenix::{PhoenixBackend, Timeouts};
use crate::devices::ctre_phoenix::pigeon2::{
    MountPose, Pigeon2Backend, Pigeon2Faults, Pigeon2Reading, Pigeon2SimInputs,
};
use crate::devices::ctre_phoenix::talonfx::{
    Control, FrcLock, TalonFxBackend, TalonFxConfig, TalonFxFaults, TalonFxSimInputs, TalonFxStatus,
};
use crate::devices::ctre_phoenix::{CtreError, FirmwareVersion};

use super::SimHandle;

/// Timeouts for CTRE's simulation: it can be slow to start on a busy machine.
fn timeouts() -> Timeouts {
    Timeouts {
        signal: Duration::from_secs(2),
        version: Duration::from_secs(3),
        config: Duration::from_secs(2),
    }
}

/// CTRE's simulated Talon FXs, their motors the simulator's.
pub struct CtreSimTalons {
    ctre: PhoenixBackend,
    physics: SimHandle,
    started: HashSet<u8>,
    /// CTRE's simulated CANcoders, fed their magnets before a Talon whose feedback is a remote
    /// CANcoder is used (CTRE's Talon reads CTRE's CANcoder, not the simulator's).
    cancoders: super::ctre_cancoders::CtreSimCancoders,
    pace: super::ctre_cancoders::Pace,
}

impl std::fmt::Debug for CtreSimTalons {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CtreSimTalons")
            .field("ctre", &self.ctre)
            .finish_non_exhaustive()
    }
}

impl CtreSimTalons {
    /// Loads CTRE's simulation runtime (once per process) and puts `physics`' Talon FX motors
    /// under CTRE's simulated Talons.
    pub fn open(physics: SimHandle) -> Result<Self, CtreError> {
        let cancoders = super::ctre_cancoders::CtreSimCancoders::open(physics.cancoders())?;
        Self::open_sharing(physics, &cancoders)
    }

    /// [`Self::open`], the remote CANcoders fed through `cancoders` (the ones the tool reads:
    /// one record of what each CTRE CANcoder was handed).
    pub fn open_sharing(
        physics: SimHandle,
        cancoders: &super::ctre_cancoders::CtreSimCancoders,
    ) -> Result<Self, CtreError> {
        Ok(Self {
            ctre: PhoenixBackend::open_simulation()?.with_timeouts(timeouts()),
            cancoders: cancoders.clone(),
            physics,
            started: HashSet::new(),
            pace: super::ctre_cancoders::Pace::default(),
        })
    }

    /// Exchanges CTRE's bridge voltage and the simulator's rotor for Talon `id`; fails as the
    /// simulator's Talon would when the scenario makes it missing or silent (`answer`: the call
    /// needs the device to answer, not only to hear).
    fn sync(&mut self, id: u8, answer: bool) -> Result<(), CtreError> {
        let (pos, vel, locked, persisted, vbus) = {
            let mut r = self.physics.lock();
            let (pos, vel) = r.talon_rotor(id)?;
            // The scenario's view of the device: missing, silent, locked, persisted config.
            let cfg = if answer {
                Some(r.talon_read_config(id)?)
            } else {
                None
            };
            let locked = r.talon_frc_locked(id).unwrap_or(false);
            (pos, vel, locked, cfg, r.spec().bus_voltage)
        };
        // The remote CANcoder the Talon's configuration names (the simulator keeps a copy of
        // every configuration written through here) gets its magnet first; one the scenario
        // makes missing or silent is simply not updated.
        let remote = self.physics.lock().talon_remote_cancoder(id);
        if let Some(cc) = remote {
            match self.cancoders.feed(cc) {
                Ok(()) | Err(CtreError::NotResponding { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        let first = self.started.insert(id);
        if first {
            TalonFxSimInputs::set_supply_voltage(&mut self.ctre, id, vbus)?;
            // What the device came up with: the scenario's persisted configuration (a fresh
            // simulated Talon is at factory defaults, unless ./ctre_sim/ kept an earlier run's).
            if let Some(cfg) = persisted.filter(|c| *c != TalonFxConfig::default()) {
                self.ctre.apply_config(id, &cfg)?;
            }
        }
        let volts = if locked {
            0.0
        } else {
            self.ctre.sim_motor_voltage(id)?
        };
        self.physics.lock().talon_drive_externally(id, volts)?;
        if first {
            // The first status must already carry the rotor (the device waits for it).
            self.ctre.set_rotor_velocity(id, vel)?;
            self.ctre.set_raw_rotor_position(id, pos)?;
        } else {
            // Afterwards the rotor turns under the device as a real motor does: its next
            // status frame carries it, and nobody waits for that frame.
            self.ctre.feed_rotor(id, pos, vel)?;
        }
        let bus = self.physics.lock().now();
        self.pace.keep(bus, TalonFxBackend::now(&self.ctre));
        Ok(())
    }
}

impl TalonFxBackend for CtreSimTalons {
    fn name(&self) -> &str {
        TalonFxBackend::name(&self.ctre)
    }
    // The simulator's clock: a status is as fresh as the rotor it was made from.
    fn now(&self) -> Duration {
        self.physics.lock().now()
    }
    fn apply_config(&mut self, id: u8, config: &TalonFxConfig) -> Result<(), CtreError> {
        config.validate()?;
        self.sync(id, true)?;
        self.ctre.apply_config(id, config)?;
        // The simulator's record of the device follows (what a power cycle keeps).
        self.physics.lock().talon_apply_config(id, config)
    }
    fn read_config(&mut self, id: u8) -> Result<TalonFxConfig, CtreError> {
        self.sync(id, true)?;
        self.ctre.read_config(id)
    }
    fn set_control(&mut self, id: u8, control: Control) -> Result<(), CtreError> {
        control.validate()?;
        match self.sync(id, false) {
            // As on a bus without the device: the request goes out and nobody acts on it.
            Err(CtreError::NotResponding { .. }) => return Ok(()),
            r => r?,
        }
        self.physics.lock().talon_set_control(id, control)?;
        self.ctre.set_control(id, control)
    }
    fn set_position(&mut self, id: u8, position_rot: f64) -> Result<(), CtreError> {
        self.sync(id, true)?;
        self.ctre.set_position(id, position_rot)
    }
    fn status(&mut self, id: u8) -> Result<TalonFxStatus, CtreError> {
        self.sync(id, true)?;
        let mut s = self.ctre.status(id)?;
        let (now, locked) = {
            let r = self.physics.lock();
            (r.now(), r.talon_frc_locked(id).unwrap_or(false))
        };
        // As old on the bus clock as it is on CTRE's (the clocks are kept in step).
        let age = TalonFxBackend::now(&self.ctre).saturating_sub(s.timestamp);
        s.timestamp = now.saturating_sub(age);
        if locked {
            s.device_enabled = false;
            s.robot_enabled = false;
            s.motor_voltage_v = 0.0;
            s.control_mode = super::talonfx::control_mode::DISABLED_OUTPUT;
        }
        Ok(s)
    }
    fn faults(&mut self, id: u8) -> Result<TalonFxFaults, CtreError> {
        self.sync(id, true)?;
        TalonFxBackend::faults(&mut self.ctre, id)
    }
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.sync(id, true)?;
        TalonFxBackend::firmware(&mut self.ctre, id)
    }
    fn frc_lock(&mut self, id: u8) -> FrcLock {
        match self.sync(id, true) {
            Ok(()) => self.ctre.frc_lock(id),
            Err(e) => FrcLock::Unknown(e.to_string()),
        }
    }
    fn feed_enable(&mut self, timeout: Duration) -> Result<(), CtreError> {
        self.physics.lock().talon_feed_enable(timeout);
        self.ctre.feed_enable(timeout)
    }
    fn enable_fed(&self) -> bool {
        self.ctre.enable_fed()
    }
}

/// The Pigeon 2's yaw frame period (yaw 100 Hz by default, GYRO.md's Pigeon 2 rates).
const PIGEON2_FRAME: Duration = Duration::from_millis(10);

/// CTRE's simulated Pigeon 2, turned by the simulator's chassis.
pub struct CtreSimPigeon2 {
    ctre: PhoenixBackend,
    physics: SimHandle,
    started: HashSet<u8>,
    /// The raw yaw and yaw rate last handed to each CTRE device.
    inputs: std::collections::HashMap<u8, (f64, f64)>,
    /// When each was handed over (what CTRE's frames can carry).
    fed: std::collections::HashMap<u8, super::ctre_cancoders::Handed<()>>,
    pace: super::ctre_cancoders::Pace,
}

impl std::fmt::Debug for CtreSimPigeon2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CtreSimPigeon2")
            .field("ctre", &self.ctre)
            .finish_non_exhaustive()
    }
}

impl CtreSimPigeon2 {
    /// Loads CTRE's simulation runtime (once per process) and mounts its simulated Pigeon 2 on
    /// `physics`' chassis.
    pub fn open(physics: SimHandle) -> Result<Self, CtreError> {
        Ok(Self {
            ctre: PhoenixBackend::open_simulation()?.with_timeouts(timeouts()),
            physics,
            started: HashSet::new(),
            inputs: std::collections::HashMap::new(),
            fed: std::collections::HashMap::new(),
            pace: super::ctre_cancoders::Pace::default(),
        })
    }

    fn sync(&mut self, id: u8) -> Result<Duration, CtreError> {
        let (yaw, rate, now, vbus) = {
            let mut r = self.physics.lock();
            let (yaw, rate) = r.pigeon_raw_yaw(id)?;
            (yaw, rate, r.now(), r.spec().bus_voltage)
        };
        let first = self.started.insert(id);
        if first {
            Pigeon2SimInputs::set_supply_voltage(&mut self.ctre, id, vbus)?;
        }
        // Only what changed, as the CANcoder glue does. The first time the device is waited for
        // (its first frames must carry the chassis); afterwards the chassis turns under it as
        // under a real Pigeon 2, and its next frames carry it.
        let since = Pigeon2Backend::now(&self.ctre);
        let last = self.inputs.insert(id, (yaw, rate));
        let changed =
            last.is_none_or(|(y, r)| y.to_bits() != yaw.to_bits() || r.to_bits() != rate.to_bits());
        // A chassis turned in no bus time (by hand, between two reads at one instant): no
        // device could have reported it yet, so it is waited for, as the first time.
        let instant = self
            .fed
            .get(&id)
            .and_then(super::ctre_cancoders::Handed::last_bus)
            .is_some_and(|t| t == now);
        if first || (changed && instant) {
            self.ctre.set_angular_velocity_z(id, rate)?;
            self.ctre.set_raw_yaw(id, yaw)?;
        } else if changed {
            self.ctre.feed_yaw(id, yaw, rate)?;
        }
        if changed {
            self.fed
                .entry(id)
                .or_insert_with(super::ctre_cancoders::Handed::new)
                .push(since, now, ());
        }
        Ok(now)
    }
}

impl Pigeon2Backend for CtreSimPigeon2 {
    fn name(&self) -> &str {
        Pigeon2Backend::name(&self.ctre)
    }
    fn now(&self) -> Duration {
        self.physics.lock().now()
    }
    /// CTRE's latest frame (no waiting, as [`Pigeon2Backend::read`] promises), stamped on the
    /// simulator's clock when the chassis was where it says: the newest yaw handed over at least
    /// one frame period ([`PIGEON2_FRAME`]) before CTRE's device sent it
    /// — erring old, as the frame may carry an older one.
    fn read(&mut self, id: u8) -> Result<Pigeon2Reading, CtreError> {
        let at = self.sync(id)?;
        let ctre = Pigeon2Backend::now(&self.ctre);
        self.pace.keep(at, ctre);
        let mut r = self.ctre.read(id)?;
        let ctre = Pigeon2Backend::now(&self.ctre);
        let bus = self.physics.lock().now();
        let fed = self.fed.get(&id);
        let stamp = |frame| fed.and_then(|h| h.stamp(frame, |()| true, bus, ctre));
        // The first frames after the first (waited-for) input are only as old as it.
        r.timestamp = stamp(r.timestamp.saturating_sub(PIGEON2_FRAME))
            .or_else(|| stamp(r.timestamp))
            .unwrap_or(Duration::ZERO);
        Ok(r)
    }
    fn mount_pose(&mut self, id: u8) -> Result<MountPose, CtreError> {
        self.sync(id)?;
        self.ctre.mount_pose(id)
    }
    fn set_mount_pose(&mut self, id: u8, pose: MountPose) -> Result<(), CtreError> {
        self.sync(id)?;
        self.ctre.set_mount_pose(id, pose)
    }
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.sync(id)?;
        Pigeon2Backend::firmware(&mut self.ctre, id)
    }
    fn faults(&mut self, id: u8) -> Result<Pigeon2Faults, CtreError> {
        self.sync(id)?;
        Pigeon2Backend::faults(&mut self.ctre, id)
    }
}
