//! A simulated robot that answers on any [`crate::can::Bus`] exactly as the devices would.
//!
//! Built from a [`SimSpec`] (the seed robot built in, or converted from a profile) and a
//! [`Scenario`] (true encoder offsets, noise seed, faults; `tests/scenarios/*.toml`).
//!
//! # Two ways to run it
//!
//! Every simulated SPARK powers up from REV's default column (`SparkParameters-v0.1.2`: P 0 = 0,
//! Closed Loop Control Sensor = NONE, Idle Mode = COAST, 80 A, conversion factors 1): parameter
//! writes last until a power cycle, persisted ones survive it, and a scenario's
//! `persisted_params` fault says what earlier robot code left in flash. Nothing configures them
//! but the tool, over the bus.
//!
//! **In-process, deterministic** ([`in_process`]): the robot gets its own endpoint on an
//! in-memory hub with a manual clock and is installed as the [`Ticker`](crate::can::mem::Ticker)
//! of the tool's endpoint. Every `bus.recv(timeout)` the procedure makes steps the robot (answer
//! what was sent, else one 1 ms physics tick, never past the deadline), so a whole bring-up
//! procedure runs through the same code as on a real bus, single-threaded, without sleeping, and
//! gives the same result every time:
//!
//! ```
//! use std::time::Duration;
//! use swerve_bringup::can::Bus;
//! use swerve_bringup::devices::rev::{ParamValue, Parameter, Sensor, SetpointKind, SparkMessage};
//! use swerve_bringup::sim::{in_process, Corner, Scenario, SimSpec};
//!
//! let mut s = in_process(SimSpec::seed_robot(), &Scenario::default()).unwrap();
//! // The SPARKs power up as REV ships them (P 0 = 0, no closed-loop sensor): give spin SPARK 8
//! // (front left) a position gain and its primary encoder, as `swerve configure` would.
//! for (p, v) in [
//!     (Parameter::P0, ParamValue::Float(0.25)),
//!     (Parameter::ClosedLoopControlSensor, ParamValue::Uint(Sensor::MainEncoder as u32)),
//! ] {
//!     s.bus.send(&SparkMessage::write_parameter(p, v).unwrap().encode(8).unwrap()).unwrap();
//! }
//! // Enable it by secondary heartbeat and ask for 0.25 rotor rotations.
//! let pos = SparkMessage::setpoint(SetpointKind::Position, 0.25).encode(8).unwrap();
//! let heartbeat = SparkMessage::secondary_heartbeat_for(&[8]).encode(0).unwrap();
//! let before = s.sim.truth().modules.iter().find(|m| m.corner == Corner::FrontLeft).unwrap().angle_rad;
//! for _ in 0..25 {
//!     s.bus.send(&heartbeat).unwrap();
//!     s.bus.send(&pos).unwrap();
//!     let t = s.bus.now() + Duration::from_millis(20);
//!     while s.bus.now() < t {
//!         let _ = s.bus.recv(t - s.bus.now()).unwrap();
//!     }
//! }
//! let after = s.sim.truth().modules.iter().find(|m| m.corner == Corner::FrontLeft).unwrap().angle_rad;
//! // 0.25 motor rotations through the 12.8:1 steering = 7.03 degrees at the wheel.
//! assert!(((after - before).to_degrees() - 0.25 * 360.0 / 12.8).abs() < 0.5);
//! ```
//!
//! The tool reads CTRE CANcoders through [`SimHandle::cancoders`] (a
//! [`CancoderBackend`](crate::devices::ctre_phoenix::CancoderBackend)), drives Talon FX motors
//! through [`SimHandle::talons`] (a
//! [`TalonFxBackend`](crate::devices::ctre_phoenix::talonfx::TalonFxBackend): [`talonfx`]), reads
//! a Pigeon 2 through [`SimHandle::pigeon2`] ([`pigeon2`]), and reads the navX over its
//! real serial protocol on a pseudo-terminal ([`navx`]: [`InProcessSim::navx`] is where to open
//! it); [`SimHandle::navx`] is what the navX should read, and tests compare odometry with
//! [`SimHandle::truth`].
//!
//! For `--sim [--scenario S]` and end-to-end tests of the procedures:
//! * [`in_process_for`]`(Some(&profile), Some(path))` builds the profile's robot (or the seed
//!   robot with `None`) with a scenario file; give its `bus` to the procedure exactly as a
//!   SocketCAN bus, and its `sim.cancoders()` as the `CancoderBackend`.
//! * What a person does at the robot: `sim.lock().align_wheels_forward_by_hand()`,
//!   `set_module_angle_by_hand`, `turn_module_by_hand`, `power_cycle()`, `zero_gyro()`.
//! * What really happened: `sim.truth()` (pose, chassis speeds, each module's angle, speed,
//!   distance and current true offset), `sim.lock().spark(id)` (parameters, persisted
//!   parameters, setpoint, heartbeat lock, identify LED), `sim.take_events()`.
//! * Hold the lock only between bus calls: the robot steps inside the tool's `recv`.
//!
//! **Real time on any bus** ([`run_realtime`]): `swerve sim -i vcan0` plays the robot on an
//! interface until Ctrl-C, with the bus's own clock; [`RealtimeSim`] runs the same loop in a
//! thread on an in-memory hub with a monotonic clock (for the drive TUI's `--sim`).

// REV and Redux frame and signal names (STATUS_0, SET_STATUSES_ENABLED, POSITION_OUTPUT) are
// quoted as the vendors' specs write them, not as code.
#![allow(clippy::doc_markdown)]

pub mod bits;
pub mod chassis;
pub mod ctre_cancoders;
pub mod ctre_devices;
pub mod encoder;
pub mod gyro;
pub mod link;
pub mod motor;
pub mod navx;
pub mod node;
pub mod pigeon2;
pub mod rng;
pub mod robot;
pub mod scenario;
pub mod spark;
pub mod spec;
pub mod talonfx;

pub use node::{
    InProcessSim, RealtimeSim, SetupError, SimCancoders, SimHandle, SimNode, SimPigeon2, SimTalons,
    build, in_process, in_process_for, run_realtime, spec_for,
};
pub use robot::{ModuleTruth, SimError, SimEvent, SimRobot, Truth};
pub use scenario::{Scenario, ScenarioError};
pub use spec::{ControllerSpec, Corner, EncoderSpec, GyroSpec, ModuleSpec, SimSpec};
