//! The simulated robot with CTRE's own simulated CANcoders (`--sim --cancoders ctre-sim`).
//!
//! The simulator's physics decides where each magnet is (the scenario's true offset plus the
//! module angle, with its faults); CTRE's simulation runtime (the Phoenix 6 `*_Sim` libraries,
//! [`PhoenixBackend::open_simulation`]) is the CANcoder: before every read the magnet's raw
//! angle is handed to CTRE's simulated device through [`CancoderSimInputs`], and the position,
//! configuration (`MagnetOffset`, `SensorDirection`, discontinuity point) and firmware come back
//! from CTRE's device model. The SPARKs stay on the project simulator.
//!
//! The raw angle is recovered from the simulator's in-process CANcoder ([`SimCancoders`]): its
//! reading is a whole count under a known configuration, so undoing that configuration gives the
//! magnet's count exactly (modulo a rotation, all a CANcoder can see). A CANcoder the scenario
//! makes missing stays missing.
//!
//! CTRE's simulated devices keep their configuration in `./ctre_sim/` in the current directory,
//! as a real CANcoder keeps it in flash: a `MagnetOffset` written by `offsets --write-device` is
//! still there in the next run from the same directory.

use std::collections::HashMap;
use std::time::Duration;

use crate::devices::ctre_phoenix::phoenix::{PhoenixBackend, Timeouts};
use crate::devices::ctre_phoenix::{
    CancoderBackend, CancoderReading, CancoderSimInputs, CtreError, FirmwareVersion, MagnetConfig,
    SensorDirection, model,
};

use super::SimCancoders;

/// CTRE's simulated CANcoders driven by the simulator's magnets.
pub struct CtreSimCancoders {
    ctre: PhoenixBackend,
    physics: SimCancoders,
    /// The raw count and raw velocity last handed to each CTRE device.
    inputs: HashMap<u8, (i64, f64)>,
}

impl std::fmt::Debug for CtreSimCancoders {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CtreSimCancoders")
            .field("ctre", &self.ctre)
            .finish_non_exhaustive()
    }
}

impl CtreSimCancoders {
    /// Loads CTRE's simulation runtime (once per process; its first call can take seconds) and
    /// puts `physics`' magnets under CTRE's simulated CANcoders.
    pub fn open(physics: SimCancoders) -> Result<Self, CtreError> {
        // Generous timeouts: CTRE's simulation can be slow to start on a busy machine, and a
        // fresh sample normally arrives in 10 ms.
        let timeouts = Timeouts {
            signal: Duration::from_secs(2),
            version: Duration::from_secs(3),
            config: Duration::from_secs(2),
        };
        Ok(Self {
            ctre: PhoenixBackend::open_simulation()?.with_timeouts(timeouts),
            physics,
            inputs: HashMap::new(),
        })
    }

    /// Hands the magnet's current raw angle and velocity of CANcoder `id` to CTRE's device (only
    /// when they changed: each input waits for CTRE's next samples). Returns when (simulator
    /// clock) the magnet was at that angle.
    fn sync(&mut self, id: u8) -> Result<Duration, CtreError> {
        let (raw, velocity, reading) = self.magnet(id)?;
        let last = self.inputs.get(&id).copied();
        if last.is_none_or(|(r, _)| r != raw) {
            self.ctre
                .set_raw_position(id, raw as f64 * model::ROTATIONS_PER_COUNT)?;
        }
        if last.is_none_or(|(_, v)| (v - velocity).abs() > model::VELOCITY_RESOLUTION_RPS / 2.0) {
            self.ctre.set_raw_velocity(id, velocity)?;
        }
        if last.is_none() {
            self.ctre.set_magnet_health(id, reading.magnet_health)?;
        }
        self.inputs.insert(id, (raw, velocity));
        Ok(reading.timestamp)
    }

    /// Hands the magnet of CANcoder `id` to CTRE's device without waiting for the device to
    /// report it (for a Talon FX reading this CANcoder as its remote sensor: on a real robot the
    /// magnet turns whether or not anyone reads the CANcoder, and the Talon sees its next frame).
    /// The first time, it waits as [`CancoderBackend::read`] does.
    pub(super) fn feed(&mut self, id: u8) -> Result<(), CtreError> {
        if !self.inputs.contains_key(&id) {
            return self.sync(id).map(|_| ());
        }
        let (raw, velocity, _) = self.magnet(id)?;
        if self.inputs.get(&id) != Some(&(raw, velocity)) {
            self.ctre
                .feed_raw(id, raw as f64 * model::ROTATIONS_PER_COUNT, velocity)?;
            self.inputs.insert(id, (raw, velocity));
        }
        Ok(())
    }

    /// The raw count and raw velocity of CANcoder `id`'s magnet now, and the simulator's reading
    /// they come from.
    fn magnet(&mut self, id: u8) -> Result<(i64, f64, CancoderReading), CtreError> {
        let reading = self.physics.read(id)?;
        let cfg = self.physics.config(id)?;
        let sign = match cfg.sensor_direction {
            SensorDirection::CounterClockwisePositive => 1,
            SensorDirection::ClockwisePositive => -1,
        };
        let counts = model::COUNTS_PER_ROTATION;
        let without_offset = ((reading.absolute_position_rotations - cfg.magnet_offset_rotations)
            * counts as f64)
            .round() as i64;
        let wrapped = (sign * without_offset).rem_euclid(counts);
        // A CANcoder counts whole turns since power-up (its `Position` is continuous; only
        // `AbsolutePosition` wraps), so the magnet is handed over continuous: the turn nearest
        // the last count handed over. Wrapping it would make CTRE's `Position` jump a rotation
        // each time the wheel crosses the wrap (and a Talon FX reading it as its remote sensor
        // would chase the jump).
        let raw = match self.inputs.get(&id) {
            Some(&(last, _)) => {
                let step = (wrapped - last).rem_euclid(counts);
                let step = if step >= counts / 2 {
                    step - counts
                } else {
                    step
                };
                last + step
            }
            None => wrapped,
        };
        let velocity = if sign < 0 {
            -reading.velocity_rps
        } else {
            reading.velocity_rps
        };
        Ok((raw, velocity, reading))
    }
}

impl CancoderBackend for CtreSimCancoders {
    fn name(&self) -> &str {
        self.ctre.name()
    }

    // The simulator's clock: a sample is as fresh as the magnet angle it was made from.
    fn now(&self) -> Duration {
        self.physics.now()
    }

    fn read(&mut self, id: u8) -> Result<CancoderReading, CtreError> {
        let at = self.sync(id)?;
        let mut r = self.ctre.read(id)?;
        r.timestamp = at;
        Ok(r)
    }

    fn config(&mut self, id: u8) -> Result<MagnetConfig, CtreError> {
        self.sync(id)?;
        self.ctre.config(id)
    }

    fn write_config(&mut self, id: u8, config: &MagnetConfig) -> Result<(), CtreError> {
        self.sync(id)?;
        self.ctre.write_config(id, config)
    }

    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.sync(id)?;
        self.ctre.firmware(id)
    }
}
