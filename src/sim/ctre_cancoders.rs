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

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::devices::ctre_phoenix::phoenix::{PhoenixBackend, Timeouts};
use crate::devices::ctre_phoenix::{
    CancoderBackend, CancoderReading, CancoderSimInputs, CtreError, FirmwareVersion, MagnetConfig,
    SensorDirection, model,
};

use super::SimCancoders;

/// CTRE's simulated CANcoders driven by the simulator's magnets. Clones are handles to the same
/// devices and the same record of what was handed to them (the tool reads the CANcoders, and
/// CTRE's simulated Talon FXs are fed the same magnets for their remote sensor).
#[derive(Clone)]
pub struct CtreSimCancoders {
    glue: Arc<Mutex<Glue>>,
    name: String,
}

struct Glue {
    ctre: PhoenixBackend,
    physics: SimCancoders,
    /// The raw count and raw velocity last handed to each CTRE device.
    inputs: HashMap<u8, (i64, f64)>,
    /// The raw counts handed to each CTRE device, newest last: what its frames can carry.
    fed: HashMap<u8, Handed<i64>>,
    /// The magnet configuration each CTRE device applies to its raw count (read from CTRE's
    /// device once, and again after a write).
    ctre_config: HashMap<u8, MagnetConfig>,
    pace: Pace,
}

/// Keeps the simulator's bus clock from running ahead of CTRE's runtime, which runs on real
/// time (its devices publish status and run their closed loops by the wall clock). On a manual
/// bus clock the tool's waits cost no real time, so without this a 5 ms wait on the bus would
/// let the simulator's motors turn 5 ms under a bridge voltage CTRE's Talon computed once —
/// a Talon whose loop answers many times slower than a real one — and a wait for a CANcoder's
/// next frame would end before CTRE's device had sent it. When the bus falls behind (a call
/// into CTRE's runtime waited in real time while the bus clock stood still, or the process was
/// not scheduled), the bus is not hurried to catch up: from then on it is kept in step again.
#[derive(Debug, Default)]
pub(super) struct Pace {
    /// A moment both clocks agreed on: (bus time, CTRE runtime time).
    anchor: Option<(Duration, Duration)>,
}

impl Pace {
    pub(super) fn keep(&mut self, bus: Duration, real: Duration) {
        match self.anchor {
            Some((b0, r0)) => {
                let (db, dr) = (bus.saturating_sub(b0), real.saturating_sub(r0));
                if db > dr {
                    std::thread::sleep(db.saturating_sub(dr));
                } else {
                    self.anchor = Some((bus, real));
                }
            }
            None => self.anchor = Some((bus, real)),
        }
    }
}

/// The inputs handed to one CTRE simulated device, oldest first: (CTRE's clock, the simulator's
/// clock, the value). A frame of CTRE's device carries one of them; which one, and so when (on
/// the simulator's clock) the physics was where the frame says, is found here — without waiting
/// for a frame made after the latest input, as nobody waits on a real robot either.
#[derive(Debug, Clone)]
pub(super) struct Handed<V> {
    inputs: VecDeque<(Duration, Duration, V)>,
}

/// How many inputs are remembered per device: at one input per millisecond, far longer than a
/// frame can be in flight.
const HANDED_KEPT: usize = 256;

impl<V: Copy> Handed<V> {
    pub(super) fn new() -> Self {
        Self {
            inputs: VecDeque::new(),
        }
    }

    /// Records `value` as handed over at `ctre` (CTRE's clock) and `bus` (the simulator's).
    pub(super) fn push(&mut self, ctre: Duration, bus: Duration, value: V) {
        if self.inputs.len() >= HANDED_KEPT {
            self.inputs.pop_front();
        }
        self.inputs.push_back((ctre, bus, value));
    }

    /// When (simulator's clock) the physics was as a frame says that CTRE's device sent at
    /// `frame_at` (CTRE's clock) and that `carries` an input: the newest input handed over
    /// before the frame that it carries, stamped no earlier than that input and no later than the
    /// next one (the physics changed then); within that, as old on the bus as the frame is on
    /// CTRE's clock (`bus_now`, `ctre_now`: the clocks now; the bus never runs ahead of CTRE's,
    /// [`Pace`], so this errs old). `None`: the frame carries none of the inputs remembered (it
    /// was made before them).
    pub(super) fn stamp(
        &self,
        frame_at: Duration,
        carries: impl Fn(V) -> bool,
        bus_now: Duration,
        ctre_now: Duration,
    ) -> Option<Duration> {
        let n = self.inputs.len();
        let k = (0..n).rev().find(|&i| {
            let (c, _, v) = self.inputs[i];
            c <= frame_at && carries(v)
        })?;
        let lower = self.inputs[k].1;
        let upper = self.inputs.get(k + 1).map_or(bus_now, |e| e.1).max(lower);
        let aged = bus_now.saturating_sub(ctre_now.saturating_sub(frame_at));
        Some(aged.clamp(lower, upper))
    }

    /// When (simulator's clock) the newest input was handed over.
    pub(super) fn last_bus(&self) -> Option<Duration> {
        self.inputs.back().map(|e| e.1)
    }

    /// Forgets every input (the device's frames mean something else from now on).
    pub(super) fn clear(&mut self) {
        self.inputs.clear();
    }
}

impl std::fmt::Debug for CtreSimCancoders {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CtreSimCancoders")
            .field("ctre", &self.lock().ctre)
            .finish_non_exhaustive()
    }
}

impl CtreSimCancoders {
    fn lock(&self) -> std::sync::MutexGuard<'_, Glue> {
        self.glue
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Hands the magnet of CANcoder `id` to CTRE's device without waiting for the device to
    /// report it (for a Talon FX reading this CANcoder as its remote sensor: on a real robot the
    /// magnet turns whether or not anyone reads the CANcoder, and the Talon sees its next frame).
    /// The first time, it waits as [`CancoderBackend::read`] does.
    pub(super) fn feed(&mut self, id: u8) -> Result<(), CtreError> {
        self.lock().feed(id)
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
        let ctre = PhoenixBackend::open_simulation()?.with_timeouts(timeouts);
        Ok(Self {
            name: ctre.name().to_owned(),
            glue: Arc::new(Mutex::new(Glue {
                ctre,
                physics,
                inputs: HashMap::new(),
                fed: HashMap::new(),
                ctre_config: HashMap::new(),
                pace: Pace::default(),
            })),
        })
    }
}

impl Glue {
    /// Hands the magnet's current raw angle and velocity of CANcoder `id` to CTRE's device (only
    /// when they changed: each input waits for CTRE's next samples). Returns when (simulator
    /// clock) the magnet was at that angle.
    fn sync(&mut self, id: u8) -> Result<Duration, CtreError> {
        let (raw, velocity, reading) = self.magnet(id)?;
        let since = CancoderBackend::now(&self.ctre);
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
        self.handed(id, since, raw);
        Ok(reading.timestamp)
    }

    /// Records raw count `raw` as handed to CTRE's device `id` at `ctre` (CTRE's clock, when the
    /// handing began) and now on the simulator's clock.
    fn handed(&mut self, id: u8, ctre: Duration, raw: i64) {
        let bus = self.physics.now();
        self.fed
            .entry(id)
            .or_insert_with(Handed::new)
            .push(ctre, bus, raw);
    }

    fn feed(&mut self, id: u8) -> Result<(), CtreError> {
        if !self.inputs.contains_key(&id) {
            return self.sync(id).map(|_| ());
        }
        let (raw, velocity, _) = self.magnet(id)?;
        if self.inputs.get(&id) != Some(&(raw, velocity)) {
            let since = CancoderBackend::now(&self.ctre);
            self.ctre
                .feed_raw(id, raw as f64 * model::ROTATIONS_PER_COUNT, velocity)?;
            self.inputs.insert(id, (raw, velocity));
            self.handed(id, since, raw);
        }
        Ok(())
    }

    /// CTRE's latest frame of CANcoder `id`, stamped on the simulator's clock when its magnet was
    /// where the frame says ([`Handed::stamp`]); `None` when the frame is older than every
    /// magnet position handed over.
    fn latest(&mut self, id: u8) -> Result<Option<CancoderReading>, CtreError> {
        let cfg = if let Some(c) = self.ctre_config.get(&id) {
            *c
        } else {
            let c = self.ctre.config(id)?;
            self.ctre_config.insert(id, c);
            c
        };
        let mut r = self.ctre.read_latest(id)?;
        let counts = model::COUNTS_PER_ROTATION;
        let frame = (r.absolute_position_rotations * counts as f64).round() as i64;
        // The frame carries a raw count when CTRE's configuration turns it into the frame's
        // position (to a count, either side of the wrap).
        let carries = |raw: i64| {
            let want = (model::absolute_position(raw as f64 * model::ROTATIONS_PER_COUNT, &cfg)
                * counts as f64)
                .round() as i64;
            let d = (want - frame).rem_euclid(counts);
            d <= 1 || d >= counts - 1
        };
        let stamped = self.fed.get(&id).and_then(|h| {
            h.stamp(
                r.timestamp,
                carries,
                self.physics.now(),
                CancoderBackend::now(&self.ctre),
            )
        });
        Ok(stamped.map(|at| {
            r.timestamp = at;
            r
        }))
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
        &self.name
    }

    // The simulator's clock: a sample is as fresh as the magnet angle it was made from.
    fn now(&self) -> Duration {
        self.lock().physics.now()
    }

    fn read(&mut self, id: u8) -> Result<CancoderReading, CtreError> {
        self.lock().read(id)
    }

    fn config(&mut self, id: u8) -> Result<MagnetConfig, CtreError> {
        self.lock().config(id)
    }

    fn write_config(&mut self, id: u8, config: &MagnetConfig) -> Result<(), CtreError> {
        self.lock().write_config(id, config)
    }

    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.lock().firmware(id)
    }
}

impl Glue {
    /// The magnet is handed to CTRE's device without waiting, and the reading is CTRE's latest
    /// frame, stamped when the magnet was where it says: as on a real robot, a reading is up to
    /// one frame period old (CANcoder `Position`: 100 Hz on CAN 2.0, CTRE's `core_cancoder.py`
    /// "Default Rates"), and a caller that needs a newer one waits on the bus for it
    /// ([`Pace`] lets CTRE's device publish meanwhile). Only the first read of a device, or a
    /// frame made before every magnet position remembered (a wheel turned by hand in no bus
    /// time), waits for CTRE's fresh frames.
    fn read(&mut self, id: u8) -> Result<CancoderReading, CtreError> {
        if !self.inputs.contains_key(&id) {
            let at = self.sync(id)?;
            let mut r = self.ctre.read(id)?;
            r.timestamp = at;
            return Ok(r);
        }
        self.feed(id)?;
        let (bus, ctre) = (self.physics.now(), CancoderBackend::now(&self.ctre));
        self.pace.keep(bus, ctre);
        if let Some(r) = self.latest(id)? {
            return Ok(r);
        }
        for _ in 0..4 {
            // Waits for CTRE's next frame (in real time: the bus clock stands still).
            self.ctre.read(id)?;
            if let Some(r) = self.latest(id)? {
                return Ok(r);
            }
        }
        // Never seen on CTRE's runtime; the value as the device has it, stamped as the input.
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
        // From the write on, the device's frames apply the new configuration (and `write_config`
        // waits until they do).
        self.ctre_config.remove(&id);
        let r = self.ctre.write_config(id, config);
        if let Some(h) = self.fed.get_mut(&id) {
            h.clear();
        }
        if let Some(&(raw, _)) = self.inputs.get(&id) {
            let now = CancoderBackend::now(&self.ctre);
            self.handed(id, now, raw);
        }
        r
    }

    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.sync(id)?;
        self.ctre.firmware(id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    /// Inputs 1, 2, 3 handed over at CTRE 10/20/30 ms (bus 5/10/15 ms).
    fn handed() -> Handed<i64> {
        let mut h = Handed::new();
        for (c, b, v) in [(10, 5, 1), (20, 10, 2), (30, 15, 3)] {
            h.push(ms(c), ms(b), v);
        }
        h
    }

    #[test]
    fn a_frame_is_stamped_within_the_time_its_input_was_true_erring_old() {
        let h = handed();
        // Carries 2, sent at CTRE 25 ms: 2 was true on the bus from 10 to 15 ms; 15 ms old on
        // CTRE's clock says bus 5 ms, so the earliest moment of 2.
        assert_eq!(h.stamp(ms(25), |v| v == 2, ms(20), ms(40)), Some(ms(10)));
        // Carries 3 (still the physics now), sent at CTRE 35 ms, 1 ms ago: bus 19 ms.
        assert_eq!(h.stamp(ms(35), |v| v == 3, ms(20), ms(36)), Some(ms(19)));
        // Never later than the next input (the physics changed then).
        assert_eq!(h.stamp(ms(29), |v| v == 2, ms(20), ms(29)), Some(ms(15)));
    }

    #[test]
    fn a_frame_older_than_its_value_or_than_every_input_carries_none() {
        let h = handed();
        // 3 was handed over at CTRE 30 ms: a frame sent at 25 ms cannot carry it.
        assert_eq!(h.stamp(ms(25), |v| v == 3, ms(20), ms(40)), None);
        assert_eq!(h.stamp(ms(5), |_| true, ms(20), ms(40)), None);
        let mut h = h;
        h.clear();
        assert_eq!(h.stamp(ms(35), |_| true, ms(20), ms(40)), None);
        assert_eq!(h.last_bus(), None);
    }

    #[test]
    fn only_the_newest_inputs_are_kept() {
        let mut h = Handed::new();
        for i in 0..(HANDED_KEPT as u64 + 10) {
            h.push(ms(i), ms(i), i);
        }
        assert_eq!(h.inputs.len(), HANDED_KEPT);
        assert_eq!(h.last_bus(), Some(ms(HANDED_KEPT as u64 + 9)));
        assert_eq!(h.stamp(ms(5), |v| v == 5, ms(500), ms(500)), None);
    }
}
