//! The simulated robot: every device on its bus, the modules' mechanics, the chassis and the
//! scenario's faults, advanced in fixed 1 ms physics ticks on a clock it is handed.
//!
//! [`SimRobot`] does no I/O. Frames come in with [`SimRobot::receive`] (handled at the robot's
//! current time), time moves with [`SimRobot::advance_to`], and frames to transmit are taken
//! with [`SimRobot::take_outgoing`]. [`super::node`] attaches it to a bus.

use std::collections::BTreeSet;
use std::fmt;
use std::time::Duration;

use crate::can::Frame;
use crate::devices::ctre_phoenix::model::StoredMagnetConfig;
use crate::devices::ctre_phoenix::{
    CancoderReading, CtreError, FirmwareVersion, MagnetConfig, MagnetHealth, check_id, model,
};
use crate::devices::roborio::{Heartbeat, sim_only};

use super::chassis::{ChassisSpeeds, Pose};
use super::encoder::{AbsEncoder, CanandmagSim, EncoderFaults};
use super::gyro::{CanandgyroSim, NavxReading};
use super::motor::{Neo, NeoParams};
use super::navx::{NavxFaults, NavxSim};
use super::pigeon2::Pigeon2Sim;
use super::rng::Rng;
use super::scenario::{DeviceRef, FaultKind, Scenario, Target};
use super::spark::{Firmware, SparkEvent, SparkSim, param};
use super::spec::{ControllerSpec, Corner, EncoderSpec, GyroSpec, SimSpec};
use super::talonfx::{MotorFigures, TalonFxSim};
use crate::devices::ctre_phoenix::pigeon2::{MountPose, Pigeon2Faults, Pigeon2Reading};
use crate::devices::ctre_phoenix::talonfx::{Control, TalonFxConfig, TalonFxFaults, TalonFxStatus};
use crate::swerve::{Rotation2d, SwerveKinematics, SwerveModuleState, Translation2d};

/// Physics step.
pub const TICK: Duration = Duration::from_millis(1);
/// Events kept for [`SimRobot::take_events`] when nobody collects them.
pub const MAX_EVENTS: usize = 4096;
/// The roboRIO heartbeat period (frc-docs: every 20 ms).
pub const ROBORIO_PERIOD: Duration = Duration::from_millis(20);

/// A scenario that does not fit the robot (a fault naming a device the robot lacks).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{at}: {message}")]
pub struct SimError {
    pub at: String,
    pub message: String,
}

/// Something the simulated robot did, for `swerve sim`'s running commentary.
#[derive(Debug, Clone, PartialEq)]
pub enum SimEvent {
    /// A device came up on the bus (or, for in-process devices, in the process).
    DeviceUp(String),
    /// The set of SPARKs whose outputs are enabled by a fresh heartbeat changed.
    OutputsEnabled(Vec<u8>),
    /// A SPARK did something (setpoint received, parameter written, …).
    Spark(u8, SparkEvent),
    /// The simulated roboRIO started sending its heartbeat.
    RoborioAppeared,
    /// The scenario's `bus_silent_after_ms` took effect.
    Silent(String),
    /// A simulated CANcoder's configuration was written in-process.
    CancoderConfigured { id: u8, offset_rotations: f64 },
    /// The real-time runner fell behind the bus clock by this much (an overloaded machine):
    /// frames that arrived meanwhile are seen late, so heartbeat timeouts around it may be
    /// the simulator's, not the tool's.
    Stalled(Duration),
}

impl fmt::Display for SimEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::DeviceUp(d) => write!(f, "up: {d}"),
            Self::OutputsEnabled(ids) if ids.is_empty() => {
                write!(f, "heartbeat stale: all SPARK outputs neutral")
            }
            Self::OutputsEnabled(ids) => {
                let list: Vec<String> = ids.iter().map(u8::to_string).collect();
                write!(
                    f,
                    "heartbeat fresh: outputs enabled on SPARK {}",
                    list.join(", ")
                )
            }
            Self::Spark(id, e) => match e {
                SparkEvent::Setpoint(sp) => write!(
                    f,
                    "spark:{id}: {} setpoint {:.4} (slot {}, arb ff {:.3})",
                    sp.control.name(),
                    sp.value,
                    sp.slot,
                    sp.arb_ff
                ),
                SparkEvent::ParameterWritten { param, result } => {
                    let name = crate::devices::rev::Parameter::from_id(*param)
                        .map_or_else(String::new, |p| format!(" ({})", p.name()));
                    write!(
                        f,
                        "spark:{id}: parameter {param}{name} written, result {result} ({})",
                        crate::devices::rev::ParameterWriteResult::from_code(*result)
                    )
                }
                SparkEvent::Persisted => write!(f, "spark:{id}: parameters persisted to flash"),
                SparkEvent::Identify => write!(f, "spark:{id}: identify (LED blinking)"),
                SparkEvent::StatusesEnabled(bits) => {
                    write!(f, "spark:{id}: status frames enabled {bits:#06x}")
                }
                SparkEvent::CanIdChanged { from, to } => {
                    write!(f, "spark:{from}: CAN ID changed to {to}")
                }
                SparkEvent::LockedToRoborio => write!(
                    f,
                    "spark:{id}: roboRIO heartbeat seen: locked (PRIMARY_HEARTBEAT_LOCK) until power cycle"
                ),
                SparkEvent::Reset => write!(f, "spark:{id}: parameters reset"),
            },
            Self::RoborioAppeared => write!(f, "roboRIO heartbeat (0x01011840) now on the bus"),
            Self::Silent(who) => write!(f, "{who} went silent (scenario)"),
            Self::Stalled(d) => write!(
                f,
                "warning: the simulator fell {} ms behind real time (machine overloaded?); \
                 frames that arrived meanwhile are seen late",
                d.as_millis()
            ),
            Self::CancoderConfigured {
                id,
                offset_rotations,
            } => {
                write!(
                    f,
                    "cancoder:{id}: MagnetOffset written: {offset_rotations:.6} rot"
                )
            }
        }
    }
}

/// One simulated SPARK on the bus and what it is wired to.
#[derive(Debug, Clone)]
struct SparkSlot {
    spark: SparkSim,
    present: bool,
    silent_after: Option<Duration>,
    silenced: bool,
    /// The module whose data port this SPARK reads (its duty-cycle or analog encoder).
    sensor_of: Option<usize>,
    sensor_kind: Option<EncoderSpec>,
}

/// One simulated Talon FX and the motor it turns (in-process: a Talon FX has no public CAN
/// protocol).
#[derive(Debug, Clone)]
struct TalonSlot {
    talon: TalonFxSim,
    /// The rotor, counter-clockwise positive seen from the front of the motor.
    motor: Neo,
    present: bool,
    silent_after: Option<Duration>,
    /// Under `--ctre-sim`: the bridge voltage CTRE's simulated Talon applies (physics frame),
    /// which then replaces the model's own.
    external_volts: Option<f64>,
}

/// The physical module and which motors actually turn it (SPARK slots or Talon FX slots).
#[derive(Debug, Clone)]
struct ModuleSim {
    corner: Corner,
    drive_slot: Option<usize>,
    spin_slot: Option<usize>,
    drive_talon: Option<usize>,
    spin_talon: Option<usize>,
    spin_sign: f64,
    drive_sign: f64,
    /// Spin-motor rotations per module rotation, as built (`wrong_steer_ratio`).
    steer_ratio: f64,
    /// −1 when the encoder reads clockwise-positive.
    encoder_sign: f64,
    /// Module angle (rotations, CCW from forward) when the spin rotor is at zero.
    angle0_rot: f64,
    /// Drive rotor position at distance zero.
    drive0_rot: f64,
    encoder: AbsEncoder,
    encoder_spec: EncoderSpec,
    canandmag: Option<CanandmagSim>,
    /// A CANcoder's device-resident configuration (written in-process).
    cancoder_config: StoredMagnetConfig,
    encoder_silent_after: Option<Duration>,
}

/// The true state of one module.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModuleTruth {
    pub corner: Corner,
    /// Steering angle, rad, counter-clockwise from forward, wrapped to (−π, π].
    pub angle_rad: f64,
    /// Wheel surface speed along the module heading, m/s.
    pub speed_mps: f64,
    /// Wheel travel since power-up, m.
    pub distance_m: f64,
    /// The encoder's true offset right now (rotations): where it reads when facing forward.
    pub true_offset_rot: f64,
}

/// The simulator's ground truth, for tests and the drive view.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    pub time: Duration,
    pub pose: Pose,
    pub speeds: ChassisSpeeds,
    pub modules: Vec<ModuleTruth>,
}

/// The whole simulated robot.
#[derive(Debug, Clone)]
pub struct SimRobot {
    spec: SimSpec,
    scenario: Scenario,
    now: Duration,
    slots: Vec<SparkSlot>,
    talons: Vec<TalonSlot>,
    /// The process's non-FRC enable, robot clock.
    talon_enable: super::talonfx::EnableLine,
    modules: Vec<ModuleSim>,
    canandgyro: Option<CanandgyroSim>,
    pigeon: Option<Pigeon2Sim>,
    /// The navX on its USB serial port (a robot whose gyro is a navX, unless it is missing).
    navx: Option<NavxSim>,
    navx_faults: NavxFaults,
    gyro_present: bool,
    gyro_silent_after: Option<Duration>,
    kinematics: SwerveKinematics,
    pose: Pose,
    speeds: ChassisSpeeds,
    /// Heading the gyro was zeroed at.
    gyro_zero: f64,
    roborio_from: Option<Duration>,
    roborio_next: Duration,
    roborio_announced: bool,
    robot_silent_after: Option<Duration>,
    live: Vec<u8>,
    out: Vec<Frame>,
    events: Vec<SimEvent>,
}

/// A motor's dynamics under the scenario's `[truth]` (friction; inertia through the gearing).
fn truth_params(
    params: NeoParams,
    steer: bool,
    truth: &super::scenario::Truth,
    spec: &SimSpec,
) -> NeoParams {
    let (friction, inertia, ratio) = if steer {
        (
            truth.steer_friction_v,
            truth.steer_inertia_kg_m2,
            spec.steer_ratio,
        )
    } else {
        (
            truth.drive_friction_v,
            truth.drive_inertia_kg_m2,
            spec.drive_ratio,
        )
    };
    let mut p = params;
    if let Some(j) = inertia {
        p = p.with_inertia(j, ratio.abs());
    }
    if let Some(v) = friction {
        p = p.with_friction(v);
    }
    p
}

/// Whether a fault's target names `corner` (its `corners`, or `encoder:CORNER`).
fn names_corner(target: &Target, corner: Corner) -> bool {
    match target {
        Target::Corners(cs) => cs.contains(&corner),
        Target::Device(DeviceRef::Encoder(c)) => *c == corner,
        _ => false,
    }
}

/// What is physically wired at one module.
#[derive(Debug, Clone, Copy)]
struct Wired {
    drive_id: u8,
    spin_id: u8,
    encoder: EncoderSpec,
    /// The module whose data-port encoder is plugged into this module's spin SPARK.
    sensor_module: usize,
}

/// The robot's wiring as built: the profile's IDs, crossed by the scenario's shorthand swaps
/// (which therefore follow the profile), then pinned by its `[wiring.CORNER]` tables (which do
/// not).
struct Built(Vec<Wired>);

impl Built {
    #[allow(clippy::too_many_lines)] // one arm per swap kind, then the pins and their checks
    fn of(spec: &SimSpec, scenario: &Scenario) -> Result<Self, SimError> {
        let mut w: Vec<Wired> = spec
            .modules
            .iter()
            .enumerate()
            .map(|(i, m)| Wired {
                drive_id: m.drive_id,
                spin_id: m.spin_id,
                encoder: m.encoder,
                sensor_module: i,
            })
            .collect();
        let index = |c: Corner, at: &str| {
            spec.modules
                .iter()
                .position(|m| m.corner == c)
                .ok_or_else(|| {
                    let names: Vec<&str> = spec.modules.iter().map(|m| m.corner.name()).collect();
                    fault_err(
                        at,
                        format!(
                            "this robot has no `{c}` module (its corners: {}): adapt the \
                             scenario's corner names to this profile",
                            names.join(", ")
                        ),
                    )
                })
        };
        for f in &scenario.faults {
            let Target::Corners(cs) = &f.target else {
                continue;
            };
            let at = f.target_at.as_str();
            match f.kind {
                FaultKind::SwappedCorners => {
                    let (a, b) = (index(cs[0], at)?, index(cs[1], at)?);
                    let (da, sa) = (w[a].drive_id, w[a].spin_id);
                    (w[a].drive_id, w[a].spin_id) = (w[b].drive_id, w[b].spin_id);
                    (w[b].drive_id, w[b].spin_id) = (da, sa);
                }
                FaultKind::SwappedIds => {
                    for c in cs {
                        let i = index(*c, at)?;
                        (w[i].drive_id, w[i].spin_id) = (w[i].spin_id, w[i].drive_id);
                    }
                }
                FaultKind::SwappedEncoders => {
                    let (a, b) = (index(cs[0], at)?, index(cs[1], at)?);
                    let port = |e: EncoderSpec| {
                        matches!(e, EncoderSpec::SparkDutyCycle | EncoderSpec::SparkAnalog)
                    };
                    match (port(w[a].encoder), port(w[b].encoder)) {
                        // CAN encoders: each module carries the other's ID.
                        (false, false) => {
                            (w[a].encoder, w[b].encoder) = (w[b].encoder, w[a].encoder);
                        }
                        // Data-port encoders: the cables are crossed at the SPARKs.
                        (true, true) => {
                            (w[a].sensor_module, w[b].sensor_module) =
                                (w[b].sensor_module, w[a].sensor_module);
                        }
                        _ => {
                            return Err(fault_err(
                                at,
                                "one of these corners' encoders is on CAN and the other on a \
                                 SPARK's data port: they cannot be crossed",
                            ));
                        }
                    }
                }
                _ => {}
            }
        }
        for (corner, (pin, at)) in &scenario.wiring {
            let i = index(*corner, at)?;
            if let Some(id) = pin.drive_id {
                w[i].drive_id = id;
            }
            if let Some(id) = pin.spin_id {
                w[i].spin_id = id;
            }
            if let Some(id) = pin.encoder_id {
                w[i].encoder = match w[i].encoder {
                    EncoderSpec::Cancoder { .. } => EncoderSpec::Cancoder { id },
                    EncoderSpec::Canandmag { .. } => EncoderSpec::Canandmag { id },
                    _ => {
                        return Err(fault_err(
                            at,
                            format!(
                                "`encoder_id`: this robot's {corner} encoder is on the spin \
                                 SPARK's data port, not on CAN"
                            ),
                        ));
                    }
                };
            }
        }
        let mut sparks = BTreeSet::new();
        let mut encoders = BTreeSet::new();
        for (i, x) in w.iter().enumerate() {
            let corner = spec.modules[i].corner;
            let at = scenario
                .wiring
                .get(&corner)
                .map_or("scenario", |(_, at)| at.as_str());
            for id in [x.drive_id, x.spin_id] {
                if !sparks.insert(id) {
                    return Err(fault_err(
                        at,
                        format!(
                            "the wiring puts SPARK {id} on two motors (again at {corner}): a CAN \
                             ID is one device"
                        ),
                    ));
                }
            }
            if let EncoderSpec::Cancoder { id } | EncoderSpec::Canandmag { id } = x.encoder
                && !encoders.insert(id)
            {
                return Err(fault_err(
                    at,
                    format!("the wiring puts encoder {id} on two modules (again at {corner})"),
                ));
            }
        }
        Ok(Self(w))
    }
}

/// A fault names motor `what` in a role it does not have on this robot.
fn not_a_motor(at: &str, what: &str, spin: Option<bool>) -> SimError {
    let role = if spin == Some(true) { "spin" } else { "drive" };
    fault_err(at, format!("{what} is not a {role} motor on this robot"))
}

fn fault_err(at: &str, message: impl Into<String>) -> SimError {
    SimError {
        at: at.to_string(),
        message: message.into(),
    }
}

impl SimRobot {
    /// Builds the robot described by `spec` with `scenario`'s offsets and faults, powered up at
    /// time `now`. Fails when a fault names a device or corner the robot does not have.
    #[allow(clippy::too_many_lines)] // one block per fault kind
    pub fn new(mut spec: SimSpec, scenario: &Scenario, now: Duration) -> Result<Self, SimError> {
        // The wheels' true radius (worn tread) moves the robot; the profile's is only believed.
        if let Some(r) = scenario.truth.wheel_radius_m {
            spec.wheel_diameter_m = 2.0 * r;
        }
        let seed = scenario.seed;
        let built = Built::of(&spec, scenario)?;
        let mut slots: Vec<SparkSlot> = Vec::new();
        let mut talons: Vec<TalonSlot> = Vec::new();
        let mut modules = Vec::new();
        for (mi, m) in spec.modules.iter().enumerate() {
            let b = built.0[mi];
            let stream = mi as u64 * 16;
            let mut mk_talon = |id: u8, steer: bool| {
                let (motor, params) = if steer {
                    (spec.spin_motor, NeoParams::STEER)
                } else {
                    (spec.drive_motor, NeoParams::DRIVE)
                };
                let params = params.with_motor(motor.free_speed_rpm, motor.stall_current);
                let params = truth_params(params, steer, &scenario.truth, &spec);
                let figures = MotorFigures {
                    free_speed_rpm: motor.free_speed_rpm,
                    stall_current_a: motor.stall_current,
                };
                // Out of the box: Phoenix 6's factory configuration (a scenario's
                // `persisted_config` says what earlier robot code left instead).
                talons.push(TalonSlot {
                    talon: TalonFxSim::new(id, figures, spec.bus_voltage),
                    motor: Neo::new(params),
                    present: true,
                    silent_after: None,
                    external_volts: None,
                });
                talons.len() - 1
            };
            let drive_talon = (spec.drive_controller == ControllerSpec::TalonFx)
                .then(|| mk_talon(b.drive_id, false));
            let spin_talon = (spec.spin_controller == ControllerSpec::TalonFx)
                .then(|| mk_talon(b.spin_id, true));
            let mut mk = |id: u8, steer: bool, k: u64| {
                let mut rng = Rng::stream(seed, stream + k);
                let phase = Duration::from_micros(rng.next_u64() % 10_000);
                let params = if steer {
                    let m = spec.spin_motor;
                    NeoParams::STEER.with_motor(m.free_speed_rpm, m.stall_current)
                } else {
                    let m = spec.drive_motor;
                    NeoParams::DRIVE.with_motor(m.free_speed_rpm, m.stall_current)
                };
                let params = truth_params(params, steer, &scenario.truth, &spec);
                // Out of the box: REV's default column (P 0 = 0, Closed Loop Control Sensor =
                // NONE, Idle Mode = COAST, 80 A, conversion factors 1). Whatever a team left
                // behind comes from the scenario (`persisted_params`); the tool configures the
                // rest over the bus.
                let s = SparkSim::new(id, rng.nonzero_u32(), Firmware::CURRENT, params, now, phase);
                slots.push(SparkSlot {
                    spark: s,
                    present: true,
                    silent_after: None,
                    silenced: false,
                    sensor_of: None,
                    sensor_kind: None,
                });
                slots.len() - 1
            };
            let drive =
                (spec.drive_controller == ControllerSpec::Spark).then(|| mk(b.drive_id, false, 1));
            let spin =
                (spec.spin_controller == ControllerSpec::Spark).then(|| mk(b.spin_id, true, 2));
            if let Some(spin) = spin
                && matches!(
                    m.encoder,
                    EncoderSpec::SparkDutyCycle | EncoderSpec::SparkAnalog
                )
            {
                slots[spin].sensor_of = Some(b.sensor_module);
                slots[spin].sensor_kind = Some(m.encoder);
            }
            let mut rng = Rng::stream(seed, stream + 3);
            let random = rng.uniform();
            let base = scenario
                .true_offset_rotations
                .get(&m.corner)
                .copied()
                .or(m.recorded_offset_rot)
                .unwrap_or(random);
            // `offset_180`: calibrated with the wheel backwards, so forward reads half a turn on.
            let offset = if scenario
                .faults
                .iter()
                .any(|f| f.kind == FaultKind::Offset180 && names_corner(&f.target, m.corner))
            {
                (base + 0.5).rem_euclid(1.0)
            } else {
                base
            };
            let mut cancoder = MagnetConfig::FACTORY_DEFAULT;
            if m.offset_in_device {
                match m.encoder {
                    EncoderSpec::Cancoder { .. } => {
                        // As `offsets --write-device` would have written it (CTRE model).
                        cancoder.magnet_offset_rotations =
                            model::device_offset_for_forward_reading(base);
                    }
                    EncoderSpec::SparkDutyCycle => {
                        let Some(spin) = spin else {
                            return Err(fault_err(
                                "robot description",
                                "a duty-cycle encoder on the spin motor's data port needs a SPARK",
                            ));
                        };
                        slots[spin].spark.left_persisted_f32(
                            param::DUTY_CYCLE_OFFSET,
                            base.rem_euclid(1.0) as f32,
                        );
                    }
                    // Set below, once the Canandmag exists.
                    EncoderSpec::Canandmag { .. } | EncoderSpec::SparkAnalog => {}
                }
            }
            let angle0 = rng.uniform();
            let canandmag = match b.encoder {
                EncoderSpec::Canandmag { id } => {
                    let mut c = CanandmagSim::new(
                        id,
                        rng.next_u64() & 0xFFFF_FFFF_FFFF,
                        now + Duration::from_micros(rng.next_u64() % 20_000),
                    );
                    if m.offset_in_device {
                        c.zero_offset_rot = base.rem_euclid(1.0);
                    }
                    Some(c)
                }
                _ => None,
            };
            modules.push(ModuleSim {
                corner: m.corner,
                drive_slot: drive,
                spin_slot: spin,
                drive_talon,
                spin_talon,
                spin_sign: if m.spin_inverted { -1.0 } else { 1.0 },
                drive_sign: if m.drive_inverted { -1.0 } else { 1.0 },
                steer_ratio: spec.steer_ratio,
                encoder_sign: if m.encoder_inverted { -1.0 } else { 1.0 },
                angle0_rot: angle0,
                drive0_rot: 0.0,
                encoder: AbsEncoder::new(
                    offset,
                    EncoderFaults::default(),
                    Rng::stream(seed, stream + 4),
                ),
                encoder_spec: b.encoder,
                canandmag,
                cancoder_config: StoredMagnetConfig::from_written(&cancoder),
                encoder_silent_after: None,
            });
        }
        let mut gyro_rng = Rng::stream(seed, 9999);
        let canandgyro = match spec.gyro {
            GyroSpec::Canandgyro { id } => Some(CanandgyroSim::new(
                id,
                gyro_rng.next_u64() & 0xFFFF_FFFF_FFFF,
                now + Duration::from_micros(gyro_rng.next_u64() % 10_000),
            )),
            _ => None,
        };
        let pigeon = match spec.gyro {
            GyroSpec::Pigeon2 { id } => Some(Pigeon2Sim::new(id, 0.0)),
            _ => None,
        };
        let positions: Vec<Translation2d> = spec
            .modules
            .iter()
            .map(|m| Translation2d::new(m.x_m, m.y_m))
            .collect();
        let kinematics = SwerveKinematics::new(&positions)
            .map_err(|e| fault_err("robot description", e.to_string()))?;
        let mut robot = Self {
            kinematics,
            spec,
            scenario: scenario.clone(),
            now,
            slots,
            talons,
            talon_enable: super::talonfx::EnableLine::default(),
            modules,
            canandgyro,
            pigeon,
            navx: None,
            navx_faults: NavxFaults::default(),
            gyro_present: true,
            gyro_silent_after: None,
            pose: Pose::default(),
            speeds: ChassisSpeeds::default(),
            gyro_zero: 0.0,
            roborio_from: None,
            roborio_next: now,
            roborio_announced: false,
            robot_silent_after: None,
            live: Vec::new(),
            out: Vec::new(),
            events: Vec::new(),
        };
        for fault in &scenario.faults {
            robot.apply_fault(fault, now)?;
        }
        if robot.spec.gyro == GyroSpec::NavX && robot.gyro_present {
            let mut faults = robot.navx_faults;
            faults.silent_after = robot.gyro_silent_after.map(|t| t.saturating_sub(now));
            robot.navx = Some(NavxSim::new(now, faults, Rng::stream(seed, 9998)));
        }
        // Sensors read the modules from power-up (before the first physics tick).
        for i in 0..robot.modules.len() {
            let rot = robot.module_rot(&robot.modules[i]);
            let m = &mut robot.modules[i];
            m.encoder.observe(now, m.encoder_sign * rot);
        }
        robot.announce();
        Ok(robot)
    }

    fn module_index(&self, corner: Corner, at: &str) -> Result<usize, SimError> {
        self.modules
            .iter()
            .position(|m| m.corner == corner)
            .ok_or_else(|| {
                let names: Vec<String> =
                    self.modules.iter().map(|m| m.corner.to_string()).collect();
                fault_err(
                    at,
                    format!(
                        "this robot has no `{corner}` module (its corners: {}): adapt the \
                         scenario's corner names to this profile",
                        names.join(", ")
                    ),
                )
            })
    }

    fn spark_slot(&self, id: u8, at: &str) -> Result<usize, SimError> {
        self.slots
            .iter()
            .position(|s| s.spark.can_id() == id)
            .ok_or_else(|| {
                let mut ids: Vec<u8> = self.slots.iter().map(|s| s.spark.can_id()).collect();
                ids.sort_unstable();
                ids.dedup();
                let ids: Vec<String> = ids.iter().map(ToString::to_string).collect();
                fault_err(
                    at,
                    format!(
                        "this robot has no SPARK with CAN ID {id}: the scenario was written for \
                         another profile; adapt it with `device = \"spark:N\"` for one of this \
                         robot's SPARKs ({}), or name the module with `corners = [...]`",
                        ids.join(", ")
                    ),
                )
            })
    }

    /// Corners a fault applies to (its `corners`, or the corner of its `device`).
    fn fault_corners(
        &self,
        target: &Target,
        at: &str,
        spin: Option<bool>,
    ) -> Result<Vec<usize>, SimError> {
        match target {
            Target::Corners(cs) => cs.iter().map(|c| self.module_index(*c, at)).collect(),
            Target::Device(DeviceRef::Encoder(c)) => Ok(vec![self.module_index(*c, at)?]),
            Target::Device(DeviceRef::Spark(id)) => {
                let slot = Some(self.spark_slot(*id, at)?);
                self.module_of_motor(spin, |m| (m.spin_slot == slot, m.drive_slot == slot))
                    .ok_or_else(|| not_a_motor(at, &format!("SPARK {id}"), spin))
            }
            Target::Device(DeviceRef::TalonFx(id)) => {
                let slot = Some(self.talon_slot(*id, at)?);
                self.module_of_motor(spin, |m| (m.spin_talon == slot, m.drive_talon == slot))
                    .ok_or_else(|| not_a_motor(at, &format!("Talon FX {id}"), spin))
            }
            Target::Device(DeviceRef::Gyro) | Target::Robot => {
                Err(fault_err(at, "this fault needs corners or a module device"))
            }
        }
    }

    /// The module whose motor a fault names, as `[index]`: `is` says of a module whether the
    /// motor is its (spin, drive) motor; `spin` which of the two the fault needs (`None`: either).
    fn module_of_motor(
        &self,
        spin: Option<bool>,
        is: impl Fn(&ModuleSim) -> (bool, bool),
    ) -> Option<Vec<usize>> {
        self.modules
            .iter()
            .position(|m| {
                let (s, d) = is(m);
                match spin {
                    Some(true) => s,
                    Some(false) => d,
                    None => s || d,
                }
            })
            .map(|i| vec![i])
    }

    fn talon_slot(&self, id: u8, at: &str) -> Result<usize, SimError> {
        self.talons
            .iter()
            .position(|t| t.talon.id == id)
            .ok_or_else(|| {
                let mut ids: Vec<u8> = self.talons.iter().map(|t| t.talon.id).collect();
                ids.sort_unstable();
                let ids: Vec<String> = ids.iter().map(ToString::to_string).collect();
                fault_err(
                    at,
                    if ids.is_empty() {
                        format!(
                            "this robot has no Talon FX (CAN ID {id} or any): its motor \
                             controllers are SPARKs; use `device = \"spark:N\"` or `corners`"
                        )
                    } else {
                        format!(
                            "this robot has no Talon FX with CAN ID {id} (its Talons: {}): adapt \
                             the scenario with `device = \"talonfx:N\"`, or name the module \
                             with `corners = [...]`",
                            ids.join(", ")
                        )
                    },
                )
            })
    }

    /// The motor slots of the corners `target` names, by role (`spin`: `Some(true)` the spin
    /// motors, `Some(false)` the drive motors, `None` both); `slots` gives a module's (drive,
    /// spin) slot among one vendor's controllers.
    fn corner_slots(
        &self,
        target: &Target,
        at: &str,
        spin: Option<bool>,
        slots: impl Fn(&ModuleSim) -> (Option<usize>, Option<usize>),
    ) -> Result<Vec<usize>, SimError> {
        Ok(self
            .fault_corners(target, at, None)?
            .into_iter()
            .flat_map(|mi| {
                let (drive, spin_slot) = slots(&self.modules[mi]);
                match spin {
                    Some(true) => [spin_slot, None],
                    Some(false) => [drive, None],
                    None => [drive, spin_slot],
                }
            })
            .flatten()
            .collect())
    }

    /// The Talon slots a fault of a Talon kind names (`device`, or `corners` with a role).
    fn talon_slots_of(
        &self,
        target: &Target,
        at: &str,
        spin: Option<bool>,
    ) -> Result<Vec<usize>, SimError> {
        if let Target::Device(DeviceRef::TalonFx(id)) = target {
            return Ok(vec![self.talon_slot(*id, at)?]);
        }
        let slots = self.corner_slots(target, at, spin, |m| (m.drive_talon, m.spin_talon))?;
        if slots.is_empty() {
            return Err(fault_err(
                at,
                "this fault is for Talon FX motors, and these corners have none",
            ));
        }
        Ok(slots)
    }

    #[allow(clippy::too_many_lines)] // one arm per fault kind
    fn apply_fault(
        &mut self,
        fault: &super::scenario::Fault,
        now: Duration,
    ) -> Result<(), SimError> {
        let at = fault.target_at.as_str();
        match &fault.kind {
            FaultKind::Missing => match &fault.target {
                Target::Device(DeviceRef::Spark(id)) => {
                    let s = self.spark_slot(*id, at)?;
                    self.slots[s].present = false;
                }
                Target::Device(DeviceRef::TalonFx(id)) => {
                    let t = self.talon_slot(*id, at)?;
                    self.talons[t].present = false;
                }
                Target::Device(DeviceRef::Gyro) => self.gyro_present = false,
                t => {
                    for mi in self.fault_corners(t, at, None)? {
                        self.modules[mi].encoder.faults.missing = true;
                        if matches!(t, Target::Corners(_)) {
                            let m = &self.modules[mi];
                            for s in [m.drive_slot, m.spin_slot].into_iter().flatten() {
                                self.slots[s].present = false;
                            }
                            for t in [m.drive_talon, m.spin_talon].into_iter().flatten() {
                                self.talons[t].present = false;
                            }
                        }
                    }
                }
            },
            FaultKind::Duplicate => {
                let Target::Device(DeviceRef::Spark(id)) = fault.target else {
                    unreachable!()
                };
                let s = self.spark_slot(id, at)?;
                let mut rng = Rng::stream(self.scenario.seed, 5000 + u64::from(id));
                let mut twin = self.slots[s].clone();
                let mut uid = rng.nonzero_u32();
                while uid == twin.spark.unique_id {
                    uid = rng.nonzero_u32();
                }
                twin.spark = SparkSim::new(
                    id,
                    uid,
                    Firmware::CURRENT,
                    NeoParams::STEER,
                    now,
                    Duration::from_micros(rng.next_u64() % 10_000),
                );
                twin.sensor_of = None;
                twin.sensor_kind = None;
                self.slots.push(twin);
            }
            // Facts of the hardware, whatever the profile says about the faulty module (so a
            // profile edit can fix it): it is built the other way from its siblings, as the
            // profile records them ([`Self::as_built_inverted`]).
            FaultKind::InvertedSpin => {
                let built = self.as_built_inverted(&fault.kind, |m| m.spin_inverted);
                for mi in self.fault_corners(&fault.target, at, Some(true))? {
                    self.modules[mi].spin_sign = if built { -1.0 } else { 1.0 };
                }
            }
            FaultKind::InvertedDrive => {
                let built = self.as_built_inverted(&fault.kind, |m| m.drive_inverted);
                for mi in self.fault_corners(&fault.target, at, Some(false))? {
                    self.modules[mi].drive_sign = if built { -1.0 } else { 1.0 };
                }
            }
            FaultKind::InvertedEncoder => {
                let built = self.as_built_inverted(&fault.kind, |m| m.encoder_inverted);
                for mi in self.fault_corners(&fault.target, at, None)? {
                    self.modules[mi].encoder_sign = if built { -1.0 } else { 1.0 };
                }
            }
            FaultKind::WrongSteerRatio { ratio } => {
                let idx: Vec<usize> = match &fault.target {
                    Target::Robot => (0..self.modules.len()).collect(),
                    t => self.fault_corners(t, at, None)?,
                };
                for mi in idx {
                    self.modules[mi].steer_ratio = *ratio;
                }
            }
            // Wiring and offsets: applied as the robot is built ([`Built`]).
            FaultKind::SwappedCorners
            | FaultKind::SwappedIds
            | FaultKind::SwappedEncoders
            | FaultKind::Offset180 => {
                if let Target::Corners(cs) = &fault.target {
                    for c in cs {
                        self.module_index(*c, at)?;
                    }
                }
            }
            FaultKind::FrozenEncoder => {
                for mi in self.fault_corners(&fault.target, at, None)? {
                    self.modules[mi].encoder.faults.frozen = true;
                }
            }
            FaultKind::NoisyEncoder { sigma_deg } => {
                for mi in self.fault_corners(&fault.target, at, None)? {
                    self.modules[mi].encoder.faults.noise_sigma_rot = sigma_deg / 360.0;
                }
            }
            FaultKind::SlippingMagnet { drift_deg_per_s } => {
                for mi in self.fault_corners(&fault.target, at, None)? {
                    self.modules[mi].encoder.faults.drift_rot_per_s = drift_deg_per_s / 360.0;
                }
            }
            FaultKind::RoborioPresent { after_ms } => {
                let t = now + Duration::from_millis(*after_ms);
                self.roborio_from = Some(t);
                self.roborio_next = t;
            }
            FaultKind::BusSilentAfterMs { ms } => {
                let t = now + Duration::from_millis(*ms);
                match &fault.target {
                    Target::Robot => self.robot_silent_after = Some(t),
                    Target::Device(DeviceRef::Spark(id)) => {
                        for s in &mut self.slots {
                            if s.spark.can_id() == *id {
                                s.silent_after = Some(t);
                            }
                        }
                    }
                    Target::Device(DeviceRef::TalonFx(id)) => {
                        let s = self.talon_slot(*id, at)?;
                        self.talons[s].silent_after = Some(t);
                    }
                    Target::Device(DeviceRef::Gyro) => self.gyro_silent_after = Some(t),
                    Target::Device(DeviceRef::Encoder(c)) => {
                        let mi = self.module_index(*c, at)?;
                        self.modules[mi].encoder_silent_after = Some(t);
                    }
                    Target::Corners(cs) => {
                        for c in cs {
                            let mi = self.module_index(*c, at)?;
                            self.modules[mi].encoder_silent_after = Some(t);
                            for s in [self.modules[mi].drive_slot, self.modules[mi].spin_slot]
                                .into_iter()
                                .flatten()
                            {
                                self.slots[s].silent_after = Some(t);
                            }
                            for s in [self.modules[mi].drive_talon, self.modules[mi].spin_talon]
                                .into_iter()
                                .flatten()
                            {
                                self.talons[s].silent_after = Some(t);
                            }
                        }
                    }
                }
            }
            FaultKind::NavxUnplugged { after_ms } => {
                self.need_navx(at)?;
                self.navx_faults.unplugged_after = Some(Duration::from_millis(*after_ms));
            }
            FaultKind::NavxCalibrating { ms } => {
                self.need_navx(at)?;
                self.navx_faults.calibrating_for = Some(Duration::from_millis(*ms));
            }
            FaultKind::NavxCorrupt { fraction } => {
                self.need_navx(at)?;
                self.navx_faults.corrupt_fraction = Some(*fraction);
            }
            FaultKind::LegacyFirmware => {
                let slots: Vec<usize> = match &fault.target {
                    Target::Device(DeviceRef::Spark(id)) => vec![self.spark_slot(*id, at)?],
                    t => self.corner_slots(t, at, None, |m| (m.drive_slot, m.spin_slot))?,
                };
                for s in slots {
                    self.slots[s].spark.firmware = Firmware::LEGACY;
                }
            }
            FaultKind::PersistedParams { params, spin } => {
                let slots: Vec<usize> = match &fault.target {
                    Target::Device(DeviceRef::Spark(id)) => vec![self.spark_slot(*id, at)?],
                    t => self.corner_slots(t, at, *spin, |m| (m.drive_slot, m.spin_slot))?,
                };
                for s in slots {
                    for (p, v) in params {
                        self.slots[s].spark.left_persisted(p.id(), v.to_bits());
                    }
                }
            }
            FaultKind::PersistedConfig { config, spin } => {
                for t in self.talon_slots_of(&fault.target, at, *spin)? {
                    self.talons[t].talon.left_config(*config);
                }
            }
            FaultKind::FrcLocked { spin } => {
                for t in self.talon_slots_of(&fault.target, at, *spin)? {
                    self.talons[t].talon.frc_locked = true;
                }
            }
            // Faults of the tool's end of the bus: applied there (`sim::link`), not here.
            FaultKind::AdapterUnplugged { .. } | FaultKind::LaptopFreeze { .. } => {}
        }
        Ok(())
    }

    /// How a module named by an inversion fault of `kind` is built: the other way from its
    /// siblings — the modules no fault of that kind names — as the profile records them (most
    /// of them; on a tie, or when every module is named, the other way from not inverted). The
    /// faulty module's own flag plays no part, so correcting it in the profile fixes the robot,
    /// and on an MK4i (every spin motor recorded inverted) `inverted_spin` is one that is not.
    fn as_built_inverted(
        &self,
        kind: &FaultKind,
        flag: impl Fn(&super::spec::ModuleSpec) -> bool,
    ) -> bool {
        let spin = match kind {
            FaultKind::InvertedSpin => Some(true),
            FaultKind::InvertedDrive => Some(false),
            _ => None,
        };
        let named: BTreeSet<usize> = self
            .scenario
            .faults
            .iter()
            .filter(|f| f.kind == *kind)
            .filter_map(|f| self.fault_corners(&f.target, &f.target_at, spin).ok())
            .flatten()
            .collect();
        let (yes, no) = self
            .spec
            .modules
            .iter()
            .enumerate()
            .filter(|(i, _)| !named.contains(i))
            .fold(
                (0, 0),
                |(y, n), (_, m)| if flag(m) { (y + 1, n) } else { (y, n + 1) },
            );
        // The siblings' build, inverted.
        yes <= no
    }

    fn need_navx(&self, at: &str) -> Result<(), SimError> {
        if self.spec.gyro == GyroSpec::NavX {
            Ok(())
        } else {
            Err(fault_err(
                at,
                "this fault needs a robot whose gyro is a navX (`[gyro] kind = \"navx\"`)",
            ))
        }
    }

    fn announce(&mut self) {
        let mut ev = Vec::new();
        for s in &self.slots {
            if s.present {
                let fw = s.spark.firmware;
                ev.push(SimEvent::DeviceUp(format!(
                    "spark:{} (SPARK MAX, fw {}.{}.{}, unique ID {:#010x})",
                    s.spark.can_id(),
                    fw.major,
                    fw.minor,
                    fw.build,
                    s.spark.unique_id
                )));
            }
        }
        for m in &self.modules {
            if m.encoder.faults.missing {
                continue;
            }
            let d = match m.encoder_spec {
                EncoderSpec::Cancoder { id } => format!("cancoder:{id} ({}, in-process)", m.corner),
                EncoderSpec::Canandmag { id } => format!("canandmag:{id} ({})", m.corner),
                EncoderSpec::SparkDutyCycle => {
                    format!("duty-cycle encoder on the {} spin SPARK", m.corner)
                }
                EncoderSpec::SparkAnalog => {
                    format!("analog encoder on the {} spin SPARK", m.corner)
                }
            };
            ev.push(SimEvent::DeviceUp(d));
        }
        for t in &self.talons {
            if t.present {
                let fw = super::talonfx::FIRMWARE;
                ev.push(SimEvent::DeviceUp(format!(
                    "talonfx:{} (Talon FX, fw {}.{}.{}.{}, in-process{})",
                    t.talon.id,
                    fw.major,
                    fw.minor,
                    fw.bugfix,
                    fw.build,
                    if t.talon.frc_locked {
                        ", FRC-locked"
                    } else {
                        ""
                    }
                )));
            }
        }
        if self.gyro_present {
            match self.spec.gyro {
                GyroSpec::NavX => ev.push(SimEvent::DeviceUp("navx (USB serial)".into())),
                GyroSpec::Canandgyro { id } => {
                    ev.push(SimEvent::DeviceUp(format!("canandgyro:{id}")));
                }
                GyroSpec::Pigeon2 { id } => {
                    ev.push(SimEvent::DeviceUp(format!("pigeon2:{id} (in-process)")));
                }
                GyroSpec::None => {}
            }
        }
        self.events.extend(ev);
    }

    /// The robot's current time.
    #[must_use]
    pub const fn now(&self) -> Duration {
        self.now
    }

    #[must_use]
    pub const fn spec(&self) -> &SimSpec {
        &self.spec
    }

    #[must_use]
    pub const fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    fn silent(&self, own: Option<Duration>) -> bool {
        let past = |t: Option<Duration>| t.is_some_and(|t| self.now >= t);
        past(self.robot_silent_after) || past(own)
    }

    /// Handles one frame from the bus at the robot's current time.
    pub fn receive(&mut self, frame: &Frame) {
        let now = self.now;
        let mut out = Vec::new();
        let mut events = Vec::new();
        for s in &mut self.slots {
            if !s.present {
                continue;
            }
            s.spark.handle_broadcast(frame);
            let mut o = Vec::new();
            if let Some(e) = s.spark.handle(now, frame, &mut o) {
                events.push(SimEvent::Spark(s.spark.can_id(), e));
            }
            if let Some(e) = s.spark.settle() {
                events.push(SimEvent::Spark(s.spark.can_id(), e));
            }
            if s.silent_after.is_none_or(|t| now < t) {
                out.extend(o);
            }
        }
        for m in &mut self.modules {
            if let Some(c) = &mut m.canandmag
                && !m.encoder.faults.missing
                && m.encoder_silent_after.is_none_or(|t| now < t)
            {
                c.handle(frame, &mut out);
            }
        }
        if let Some(g) = &mut self.canandgyro
            && self.gyro_present
            && self.gyro_silent_after.is_none_or(|t| now < t)
        {
            g.handle(frame, &mut out);
        }
        if !self.silent(None) {
            self.out.extend(out);
        }
        self.events.extend(events);
    }

    /// Advances physics and periodic transmissions to `t` in [`TICK`] steps (a `t` in the past
    /// does nothing).
    pub fn advance_to(&mut self, t: Duration) {
        while self.now + TICK <= t {
            self.now += TICK;
            self.tick();
        }
    }

    /// The time of the next physics tick.
    #[must_use]
    pub fn next_tick(&self) -> Duration {
        self.now + TICK
    }

    /// The earliest physics tick at which the robot does something another process can see:
    /// a periodic frame or a deferred response falls due (every SPARK, Canandmag, Canandgyro,
    /// the scenario's roboRIO), or the navX has an update to stream. Between now and then the
    /// ticks change only the robot's own state, so a real-time runner can sleep until this time
    /// (or until a frame arrives) and catch up with [`Self::advance_to`]: the same 1 ms ticks
    /// run, only later, so the physics is identical. Always after [`Self::now`].
    #[must_use]
    pub fn next_wake(&self) -> Duration {
        let mut due = Duration::MAX;
        for s in self.slots.iter().filter(|s| s.present) {
            due = due.min(s.spark.next_due());
        }
        for m in &self.modules {
            if let Some(c) = &m.canandmag {
                due = due.min(c.next_due());
            }
        }
        if let Some(g) = &self.canandgyro
            && self.gyro_present
        {
            due = due.min(g.next_due());
        }
        if let Some(n) = &self.navx {
            due = due.min(n.next_due());
        }
        // In-process CTRE devices send no frames, but their status signals are CAN frames on a
        // real bus (Talon FX position 50 Hz, Pigeon 2 yaw 100 Hz, TALONFX.md §1(c)): wake at
        // least every 10 ms so a reader on the real-time runner sees them move.
        if self.talons.iter().any(|t| t.present) || (self.pigeon.is_some() && self.gyro_present) {
            due = due.min(self.now + Duration::from_millis(10));
        }
        if let Some(from) = self.roborio_from {
            due = due.min(from.max(self.roborio_next));
        }
        // Periodic work runs only on ticks: the first tick at or after `due` (a `due` that has
        // passed, such as a device whose schedule waits on a sensor, is the next tick).
        let after = due.saturating_sub(self.now);
        let ticks = after.as_nanos().div_ceil(TICK.as_nanos()).max(1);
        u32::try_from(ticks).map_or(Duration::MAX, |k| self.now + TICK * k)
    }

    /// The motor turning the module's steering (a SPARK's or a Talon's), if any.
    fn spin_motor(&self, m: &ModuleSim) -> Option<&Neo> {
        m.spin_slot
            .map(|s| &self.slots[s].spark.motor)
            .or_else(|| m.spin_talon.map(|t| &self.talons[t].motor))
    }

    /// The motor driving the module's wheel, if any.
    fn drive_motor(&self, m: &ModuleSim) -> Option<&Neo> {
        m.drive_slot
            .map(|s| &self.slots[s].spark.motor)
            .or_else(|| m.drive_talon.map(|t| &self.talons[t].motor))
    }

    fn module_rot(&self, m: &ModuleSim) -> f64 {
        let spin = self.spin_motor(m).map_or(0.0, |n| n.position_rot);
        m.angle0_rot + m.spin_sign * spin / m.steer_ratio
    }

    fn module_state(&self, m: &ModuleSim) -> (SwerveModuleState, f64) {
        let (rpm, pos) = self
            .drive_motor(m)
            .map_or((0.0, 0.0), |n| (n.velocity_rpm, n.position_rot));
        let per_rot = self.spec.metres_per_drive_rotation();
        let speed = m.drive_sign * rpm / 60.0 * per_rot;
        let distance = m.drive_sign * (pos - m.drive0_rot) * per_rot;
        let angle = self.module_rot(m) * std::f64::consts::TAU;
        (
            SwerveModuleState::new(speed, Rotation2d::from_radians(angle)),
            distance,
        )
    }

    fn tick(&mut self) {
        if self.events.len() > MAX_EVENTS {
            let excess = self.events.len() - MAX_EVENTS / 2;
            self.events.drain(..excess);
        }
        let now = self.now;
        let dt = TICK.as_secs_f64();
        let vbus = self.spec.bus_voltage;
        // 1. Controllers and motors.
        for s in &mut self.slots {
            if s.present {
                s.spark.control_step(now, dt, vbus);
            }
        }
        self.talon_step(now, dt);
        // 2. Modules, encoders, chassis.
        let mut states = Vec::with_capacity(self.modules.len());
        for i in 0..self.modules.len() {
            let rot = self.module_rot(&self.modules[i]);
            let (state, _) = self.module_state(&self.modules[i]);
            let m = &mut self.modules[i];
            m.encoder.observe(now, m.encoder_sign * rot);
            states.push(state);
        }
        self.speeds = self.kinematics.to_chassis_speeds(&states);
        self.pose.integrate(self.speeds, dt);
        // 3. Sensors on SPARK data ports.
        for si in 0..self.slots.len() {
            let Some(mi) = self.slots[si].sensor_of else {
                continue;
            };
            let kind = self.slots[si].sensor_kind;
            let m = &mut self.modules[mi];
            let sample = m
                .encoder
                .sample()
                .map(|raw| (raw.rem_euclid(1.0), m.encoder.sample_velocity()));
            let sensors = &mut self.slots[si].spark.sensors;
            match kind {
                Some(EncoderSpec::SparkAnalog) => {
                    sensors.analog = sample.map(|(r, v)| (r * 3.3, v * 3.3));
                }
                _ => sensors.duty_cycle = sample,
            }
        }
        // 4. Periodic frames.
        self.periodic(now);
        // 5. Heartbeat commentary.
        let live: Vec<u8> = {
            let set: BTreeSet<u8> = self
                .slots
                .iter()
                .filter(|s| s.present && s.spark.output_live())
                .map(|s| s.spark.can_id())
                .collect();
            set.into_iter().collect()
        };
        if live != self.live {
            self.events.push(SimEvent::OutputsEnabled(live.clone()));
            self.live = live;
        }
    }

    /// What a remote CANcoder with CAN ID `id` reads over CAN now (absolute position and
    /// velocity, with its own configuration), or `None` if no CANcoder answers on that ID.
    fn cancoder_on_can(&mut self, id: u8) -> Option<(f64, f64)> {
        let now = self.now;
        let silent = self.silent(None);
        let m = self.modules.iter_mut().find(|m| {
            m.encoder_spec == EncoderSpec::Cancoder { id } && !m.encoder.faults.missing
        })?;
        if silent || m.encoder_silent_after.is_some_and(|t| now >= t) {
            return None;
        }
        let raw = m.encoder.sample()?;
        let vel = m.encoder.sample_velocity();
        let cfg = m.cancoder_config;
        Some((
            cfg.absolute_position(raw),
            model::velocity(vel, cfg.sensor_direction),
        ))
    }

    /// One control period of every Talon FX and one step of its motor.
    fn talon_step(&mut self, now: Duration, dt: f64) {
        let fed = self.talon_enable.device_on(now);
        for i in 0..self.talons.len() {
            if !self.talons[i].present {
                continue;
            }
            self.talon_observe(i);
            let t = &mut self.talons[i];
            let (volts, brake) = t.talon.step(dt, fed);
            match t.external_volts {
                // CTRE's simulated Talon decides the bridge voltage; 0 V is a shorted (braking)
                // bridge, as CTRE's own DC-motor sim treats it.
                Some(v) => t.motor.step(dt, Some(v), true),
                None => t.motor.step(dt, volts, brake),
            }
            self.talon_observe(i);
        }
    }

    fn periodic(&mut self, now: Duration) {
        let robot_silent = self.silent(None);
        let mut out = Vec::new();
        for s in &mut self.slots {
            if !s.present {
                continue;
            }
            let mut o = Vec::new();
            s.spark.periodic(now, &mut o);
            let silent = s.silent_after.is_some_and(|t| now >= t);
            if silent && !s.silenced {
                s.silenced = true;
                self.events
                    .push(SimEvent::Silent(format!("spark:{}", s.spark.can_id())));
            }
            if !silent {
                out.extend(o);
            }
        }
        for i in 0..self.modules.len() {
            if self.modules[i].canandmag.is_none() {
                continue;
            }
            let silent = self.modules[i]
                .encoder_silent_after
                .is_some_and(|t| now >= t);
            let m = &mut self.modules[i];
            let sample = m.encoder.sample();
            let vel = m.encoder.sample_velocity();
            if let (Some(c), Some(raw)) = (&mut m.canandmag, sample) {
                let mut o = Vec::new();
                c.periodic(now, raw, vel, &mut o);
                if !silent {
                    out.extend(o);
                }
            }
        }
        let heading = self.pose.heading - self.gyro_zero;
        let rate = self.speeds.omega;
        if let Some(n) = &mut self.navx {
            n.periodic(now, heading);
        }
        if let Some(g) = &mut self.canandgyro
            && self.gyro_present
        {
            let mut o = Vec::new();
            g.periodic(now, heading, rate, &mut o);
            if self.gyro_silent_after.is_none_or(|t| now < t) {
                out.extend(o);
            }
        }
        if let Some(from) = self.roborio_from
            && now >= from
            && now >= self.roborio_next
        {
            if !self.roborio_announced {
                self.roborio_announced = true;
                self.events.push(SimEvent::RoborioAppeared);
            }
            self.roborio_next = now + ROBORIO_PERIOD;
            // A roboRIO with the Driver Station disabled (no Enabled / System watchdog bits),
            // outside a match (match time 255); encoded by the devices layer's simulation-only
            // heartbeat encoder (frc-docs RobotState, PROTOCOLS.md §1.6).
            let hb = Heartbeat {
                match_time_seconds: 255,
                ..Heartbeat::default()
            };
            {
                let f = sim_only::encode_heartbeat_for_simulation(&hb);
                out.push(f);
                // Every SPARK sees it too (it is on the same bus).
                let mut ev = Vec::new();
                for s in &mut self.slots {
                    if s.present
                        && let Some(e) = s.spark.handle(now, &f, &mut Vec::new())
                    {
                        ev.push(SimEvent::Spark(s.spark.can_id(), e));
                    }
                }
                self.events.extend(ev);
            }
        }
        if robot_silent {
            if self.robot_silent_after.is_some_and(|t| now == t) {
                self.events
                    .push(SimEvent::Silent("every simulated device".into()));
            }
        } else {
            self.out.extend(out);
        }
    }

    /// Records an event from outside the robot (the runner's stall warning).
    pub fn note(&mut self, e: SimEvent) {
        self.events.push(e);
    }

    /// Frames to transmit, oldest first.
    pub fn take_outgoing(&mut self) -> Vec<Frame> {
        std::mem::take(&mut self.out)
    }

    /// Whether frames are waiting to be transmitted.
    #[must_use]
    pub const fn has_outgoing(&self) -> bool {
        !self.out.is_empty()
    }

    /// What happened since the last call, oldest first (at most [`MAX_EVENTS`]: when nobody
    /// collects them, the oldest are dropped).
    pub fn take_events(&mut self) -> Vec<SimEvent> {
        std::mem::take(&mut self.events)
    }

    /// The ground truth: pose, chassis speeds, and every module's real angle and speed.
    #[must_use]
    pub fn truth(&self) -> Truth {
        let modules = self
            .modules
            .iter()
            .map(|m| {
                let (state, distance) = self.module_state(m);
                let a =
                    (self.module_rot(m) * std::f64::consts::TAU).rem_euclid(std::f64::consts::TAU);
                let angle = if a > std::f64::consts::PI {
                    a - std::f64::consts::TAU
                } else {
                    a
                };
                ModuleTruth {
                    corner: m.corner,
                    angle_rad: angle,
                    speed_mps: state.speed_mps,
                    distance_m: distance,
                    true_offset_rot: m.encoder.offset_at(self.now).rem_euclid(1.0),
                }
            })
            .collect();
        Truth {
            time: self.now,
            pose: self.pose,
            speeds: self.speeds,
            modules,
        }
    }

    /// The true feedforward (kS, kV, kA; rotor units) of SPARK `id`'s motor and its load.
    #[must_use]
    pub fn motor_feedforward(&self, id: u8) -> Option<super::motor::Feedforward> {
        self.slots
            .iter()
            .find(|s| s.present && s.spark.can_id() == id)
            .map(|s| s.spark.motor.params.feedforward())
    }

    /// The wheels' true radius, m.
    #[must_use]
    pub fn wheel_radius_m(&self) -> f64 {
        self.spec.wheel_diameter_m / 2.0
    }

    /// The true state of the module at `corner`.
    #[must_use]
    pub fn module_truth(&self, corner: Corner) -> Option<ModuleTruth> {
        self.truth()
            .modules
            .into_iter()
            .find(|m| m.corner == corner)
    }

    /// The (first) simulated SPARK with CAN ID `id`, present or not.
    #[must_use]
    pub fn spark(&self, id: u8) -> Option<&SparkSim> {
        self.slots
            .iter()
            .map(|s| &s.spark)
            .find(|s| s.can_id() == id)
    }

    /// Every SPARK answering on CAN ID `id` (two with the `duplicate` fault).
    #[must_use]
    pub fn sparks_with_id(&self, id: u8) -> Vec<&SparkSim> {
        self.slots
            .iter()
            .filter(|s| s.present)
            .map(|s| &s.spark)
            .filter(|s| s.can_id() == id)
            .collect()
    }

    /// Power-cycles every device at the robot's current time (persisted SPARK parameters come
    /// back; heartbeat locks, status enables and setpoints clear).
    pub fn power_cycle(&mut self) {
        let now = self.now;
        for s in &mut self.slots {
            s.spark.power_cycle(now);
        }
        // Talon FXs keep their configuration (it is in the device) and restart their position.
        for i in 0..self.talons.len() {
            self.talons[i].talon.power_cycle();
            self.talon_observe(i);
        }
        let heading = self.pose.heading;
        if let Some(p) = &mut self.pigeon {
            p.power_cycle(heading);
        }
    }

    /// Moves the robot by hand (a person turning a wheel on the bench): turns the module at
    /// `corner` by `delta_rad` without its motor.
    pub fn turn_module_by_hand(&mut self, corner: Corner, delta_rad: f64) {
        if let Some(m) = self.modules.iter_mut().find(|m| m.corner == corner) {
            m.angle0_rot += delta_rad / std::f64::consts::TAU;
        }
    }

    /// Sets the module at `corner` to `angle_rad` (counter-clockwise from forward) by hand, as a
    /// person lining the wheels up with a straightedge before `swerve offsets`.
    pub fn set_module_angle_by_hand(&mut self, corner: Corner, angle_rad: f64) {
        if let Some(i) = self.modules.iter().position(|m| m.corner == corner) {
            let now = self.module_rot(&self.modules[i]);
            self.modules[i].angle0_rot += angle_rad / std::f64::consts::TAU - now;
        }
    }

    /// Lines every wheel up facing forward by hand.
    pub fn align_wheels_forward_by_hand(&mut self) {
        let corners: Vec<Corner> = self.modules.iter().map(|m| m.corner).collect();
        for c in corners {
            self.set_module_angle_by_hand(c, 0.0);
        }
    }

    /// The NavX stand-in's reading, or `None` if the robot has no NavX.
    #[must_use]
    pub fn navx(&self) -> Option<NavxReading> {
        (self.spec.gyro == GyroSpec::NavX).then(|| {
            NavxReading::from_heading(
                self.pose.heading - self.gyro_zero,
                self.speeds.omega,
                self.gyro_present,
            )
        })
    }

    /// Runs `f` on the navX device (with the robot's time and the chassis heading, rad, CCW,
    /// relative to the gyro's zero), if the robot has one.
    pub fn with_navx<R>(&mut self, f: impl FnOnce(&mut NavxSim, Duration, f64) -> R) -> Option<R> {
        let (now, heading) = (self.now, self.pose.heading - self.gyro_zero);
        self.navx.as_mut().map(|n| f(n, now, heading))
    }

    /// Whether the robot has a navX device (a navX gyro that the scenario does not make
    /// missing).
    #[must_use]
    pub const fn has_navx(&self) -> bool {
        self.navx.is_some()
    }

    /// The navX's state for whoever serves its port: (packets waiting to be sent, unplugged).
    #[must_use]
    pub fn navx_pending(&self) -> (bool, bool) {
        self.navx
            .as_ref()
            .map_or((false, false), |n| (n.has_out(), n.unplugged()))
    }

    /// A person turns the whole robot by hand by `delta_rad` (counter-clockwise seen from above),
    /// as on the bench for `swerve gyro --expect-turn`.
    pub fn turn_robot_by_hand(&mut self, delta_rad: f64) {
        self.pose.heading += delta_rad;
    }

    /// Zeroes the gyro (NavX `zeroYaw()`; the Canandgyro's yaw likewise).
    pub fn zero_gyro(&mut self) {
        self.gyro_zero = self.pose.heading;
        if let Some(p) = &mut self.pigeon {
            p.zero(self.pose.heading);
        }
    }

    fn cancoder_module(&mut self, id: u8) -> Result<&mut ModuleSim, CtreError> {
        check_id(id)?;
        self.modules
            .iter_mut()
            .find(|m| m.encoder_spec == EncoderSpec::Cancoder { id } && !m.encoder.faults.missing)
            .ok_or_else(|| CtreError::NotResponding {
                device: crate::devices::ctre_phoenix::CANCODER,
                id,
                bus: "sim".into(),
                detail: "no simulated CANcoder with this ID".into(),
            })
    }

    /// A simulated CANcoder's reading, by CTRE's semantics ([`model`]).
    pub fn cancoder_read(&mut self, id: u8) -> Result<CancoderReading, CtreError> {
        let now = self.now;
        let robot_silent = self.silent(None);
        let m = self.cancoder_module(id)?;
        if robot_silent || m.encoder_silent_after.is_some_and(|t| now >= t) {
            return Err(CtreError::NotResponding {
                device: crate::devices::ctre_phoenix::CANCODER,
                id,
                bus: "sim".into(),
                detail: "CANcoder went silent".into(),
            });
        }
        let raw = m.encoder.sample().unwrap_or(0.0);
        let vel = m.encoder.sample_velocity();
        let cfg = m.cancoder_config;
        Ok(CancoderReading {
            absolute_position_rotations: cfg.absolute_position(raw),
            velocity_rps: model::velocity(vel, cfg.sensor_direction),
            magnet_health: MagnetHealth::Green,
            timestamp: now,
        })
    }

    /// A simulated CANcoder's stored configuration (read over CAN: a silent one does not answer).
    pub fn cancoder_config(&mut self, id: u8) -> Result<MagnetConfig, CtreError> {
        self.cancoder_answering(id)?;
        Ok(self.cancoder_module(id)?.cancoder_config.to_config())
    }

    /// `Ok` when CANcoder `id` exists and is not silent (the scenario's `bus_silent_after_ms`,
    /// robot-wide or its own).
    fn cancoder_answering(&mut self, id: u8) -> Result<(), CtreError> {
        let now = self.now;
        let robot_silent = self.silent(None);
        let m = self.cancoder_module(id)?;
        if robot_silent || m.encoder_silent_after.is_some_and(|t| now >= t) {
            return Err(CtreError::NotResponding {
                device: crate::devices::ctre_phoenix::CANCODER,
                id,
                bus: "sim".into(),
                detail: "CANcoder went silent".into(),
            });
        }
        Ok(())
    }

    /// Writes a simulated CANcoder's configuration (validated, stored quantised as CTRE does).
    pub fn cancoder_write_config(
        &mut self,
        id: u8,
        config: &MagnetConfig,
    ) -> Result<(), CtreError> {
        config.validate()?;
        self.cancoder_answering(id)?;
        let m = self.cancoder_module(id)?;
        m.cancoder_config = StoredMagnetConfig::from_written(config);
        let offset = m.cancoder_config.to_config().magnet_offset_rotations;
        self.events.push(SimEvent::CancoderConfigured {
            id,
            offset_rotations: offset,
        });
        Ok(())
    }

    /// The simulated CANcoders' firmware version.
    pub fn cancoder_firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.cancoder_answering(id)?;
        Ok(FirmwareVersion {
            major: 26,
            minor: 1,
            bugfix: 0,
            build: 0,
        })
    }

    /// The Talon FX with CAN ID `id` if it answers now (present, not silent).
    fn talon_answering(&mut self, id: u8) -> Result<&mut TalonSlot, CtreError> {
        let i = self.talon_heard(id)?;
        let now = self.now;
        let robot_silent = self.silent(None);
        let t = &mut self.talons[i];
        if robot_silent || t.silent_after.is_some_and(|s| now >= s) {
            return Err(CtreError::NotResponding {
                device: crate::devices::ctre_phoenix::TALONFX,
                id,
                bus: "sim".into(),
                detail: "Talon FX went silent".into(),
            });
        }
        Ok(t)
    }

    /// The slot of the present Talon FX `id` (it hears the bus, whether or not it answers).
    fn talon_heard(&self, id: u8) -> Result<usize, CtreError> {
        check_id(id)?;
        self.talons
            .iter()
            .position(|t| t.present && t.talon.id == id)
            .ok_or_else(|| CtreError::NotResponding {
                device: crate::devices::ctre_phoenix::TALONFX,
                id,
                bus: "sim".into(),
                detail: "no simulated Talon FX with this ID".into(),
            })
    }

    /// Every Talon FX CAN ID on the robot (present or not).
    #[must_use]
    pub fn talon_ids(&self) -> Vec<u8> {
        self.talons.iter().map(|t| t.talon.id).collect()
    }

    /// Writes a Talon FX's configuration into the device (validated; CTRE's `set_configs`).
    pub fn talon_apply_config(&mut self, id: u8, config: &TalonFxConfig) -> Result<(), CtreError> {
        config.validate()?;
        self.talon_answering(id)?.talon.store_config(config);
        let i = self.talon_heard(id)?;
        self.talon_observe(i);
        Ok(())
    }

    /// Hands Talon slot `i` its rotor and remote sensor as they are now (after a change of
    /// configuration or a power cycle its signals reflect the new sensor at once).
    fn talon_observe(&mut self, i: usize) {
        let remote = self
            .talon_remote_cancoder(self.talons[i].talon.id)
            .and_then(|id| self.cancoder_on_can(id));
        let now = self.now;
        let t = &mut self.talons[i];
        t.talon.observe(
            now,
            t.motor.position_rot,
            t.motor.velocity_rpm / 60.0,
            remote,
        );
    }

    /// What a Talon FX's configuration holds.
    pub fn talon_read_config(&mut self, id: u8) -> Result<TalonFxConfig, CtreError> {
        Ok(*self.talon_answering(id)?.talon.config())
    }

    /// The runtime's control request reaches the device if it is on the bus (a silent one still
    /// hears it); as with CTRE's runtime, sending it does not wait for an answer.
    pub fn talon_set_control(&mut self, id: u8, control: Control) -> Result<(), CtreError> {
        control.validate()?;
        check_id(id)?;
        if let Some(t) = self
            .talons
            .iter_mut()
            .find(|t| t.present && t.talon.id == id)
        {
            t.talon.set_control(control);
        }
        Ok(())
    }

    /// `set_position` (a configuration write: the device must answer).
    pub fn talon_set_position(&mut self, id: u8, position_rot: f64) -> Result<(), CtreError> {
        if !position_rot.is_finite() {
            return Err(CtreError::InvalidConfig(format!(
                "Talon FX position {position_rot} is not a number"
            )));
        }
        self.talon_answering(id)?.talon.set_position(position_rot);
        Ok(())
    }

    /// A Talon FX's status signals now.
    pub fn talon_status(&mut self, id: u8) -> Result<TalonFxStatus, CtreError> {
        let now = self.now;
        Ok(self.talon_answering(id)?.talon.status(now))
    }

    /// A Talon FX's faults.
    pub fn talon_faults(&mut self, id: u8) -> Result<TalonFxFaults, CtreError> {
        Ok(self.talon_answering(id)?.talon.faults())
    }

    /// A Talon FX's firmware version.
    pub fn talon_firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.talon_answering(id)?;
        Ok(super::talonfx::FIRMWARE)
    }

    /// Whether Talon FX `id` is FRC-locked (the truth, for tests; the device does not say).
    #[must_use]
    pub fn talon_frc_locked(&self, id: u8) -> Option<bool> {
        self.talons
            .iter()
            .find(|t| t.talon.id == id)
            .map(|t| t.talon.frc_locked)
    }

    /// Feeds the process's non-FRC enable for `timeout` from now (zero: disabled at once).
    pub fn talon_feed_enable(&mut self, timeout: Duration) {
        self.talon_enable.feed(self.now, timeout);
    }

    /// Whether the non-FRC enable is on now.
    #[must_use]
    pub fn talon_enable_fed(&self) -> bool {
        self.talon_enable.runtime_on(self.now)
    }

    /// The rotor of Talon FX `id` as the physics has it: position (rotations) and velocity
    /// (rotations per second), counter-clockwise positive; what CTRE's simulated Talon is fed
    /// under `--ctre-sim`.
    pub fn talon_rotor(&self, id: u8) -> Result<(f64, f64), CtreError> {
        let i = self.talon_heard(id)?;
        let m = &self.talons[i].motor;
        Ok((m.position_rot, m.velocity_rpm / 60.0))
    }

    /// The remote CANcoder Talon FX `id`'s stored configuration names as its feedback, if any.
    #[must_use]
    pub fn talon_remote_cancoder(&self, id: u8) -> Option<u8> {
        use crate::devices::ctre_phoenix::talonfx::FeedbackSource;
        let t = self.talons.iter().find(|t| t.talon.id == id)?;
        match t.talon.config().feedback {
            FeedbackSource::Rotor => None,
            FeedbackSource::RemoteCancoder { id } | FeedbackSource::FusedCancoder { id } => {
                Some(id)
            }
        }
    }

    /// Under `--ctre-sim`: the bridge voltage CTRE's simulated Talon `id` applies (physics
    /// frame); the model's own controller no longer drives that motor.
    pub fn talon_drive_externally(&mut self, id: u8, volts: f64) -> Result<(), CtreError> {
        let i = self.talon_heard(id)?;
        self.talons[i].external_volts = Some(volts);
        Ok(())
    }

    fn pigeon_answering(&mut self, id: u8) -> Result<&mut Pigeon2Sim, CtreError> {
        check_id(id)?;
        let silent = self.silent(self.gyro_silent_after);
        let present = self.gyro_present;
        let not = |detail: &str| CtreError::NotResponding {
            device: crate::devices::ctre_phoenix::PIGEON2,
            id,
            bus: "sim".into(),
            detail: detail.into(),
        };
        match &mut self.pigeon {
            Some(p) if p.id == id && present => {
                if silent {
                    Err(not("Pigeon 2 went silent"))
                } else {
                    Ok(p)
                }
            }
            _ => Err(not("no simulated Pigeon 2 with this ID")),
        }
    }

    /// The simulated Pigeon 2's yaw and rate now (CTRE's conventions: [`super::pigeon2`]).
    pub fn pigeon_read(&mut self, id: u8) -> Result<Pigeon2Reading, CtreError> {
        let (heading, omega, now) = (self.pose.heading, self.speeds.omega, self.now);
        let p = self.pigeon_answering(id)?;
        let (yaw_deg, yaw_rate_dps) = p.yaw(heading, omega);
        Ok(Pigeon2Reading {
            yaw_deg,
            yaw_rate_dps,
            timestamp: now,
        })
    }

    /// The chassis yaw since the Pigeon 2 booted (degrees, counter-clockwise positive,
    /// continuous) and its rate (degrees per second), whatever mount pose it holds: CTRE's
    /// `RawYaw` / `AngularVelocityZ` inputs under `--ctre-sim`. Fails as the device would when
    /// the scenario makes it missing or silent.
    pub fn pigeon_raw_yaw(&mut self, id: u8) -> Result<(f64, f64), CtreError> {
        let (heading, omega) = (self.pose.heading, self.speeds.omega);
        let p = self.pigeon_answering(id)?;
        let mut flat = p.clone();
        flat.mount = MountPose::default();
        Ok(flat.yaw(heading, omega))
    }

    /// The mount pose the simulated Pigeon 2 holds.
    pub fn pigeon_mount_pose(&mut self, id: u8) -> Result<MountPose, CtreError> {
        Ok(self.pigeon_answering(id)?.mount)
    }

    /// Writes the simulated Pigeon 2's mount pose (CTRE's range: −360..360 degrees).
    pub fn pigeon_set_mount_pose(&mut self, id: u8, pose: MountPose) -> Result<(), CtreError> {
        for v in [pose.yaw_deg, pose.pitch_deg, pose.roll_deg] {
            if !(v.is_finite() && (-360.0..=360.0).contains(&v)) {
                return Err(CtreError::InvalidConfig(format!(
                    "Pigeon 2 mount pose {pose:?}: each angle must be within -360..360 degrees"
                )));
            }
        }
        self.pigeon_answering(id)?.mount = pose;
        Ok(())
    }

    /// The simulated Pigeon 2's firmware.
    pub fn pigeon_firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.pigeon_answering(id)?;
        Ok(super::pigeon2::FIRMWARE)
    }

    /// The simulated Pigeon 2's faults (none: a healthy device).
    pub fn pigeon_faults(&mut self, id: u8) -> Result<Pigeon2Faults, CtreError> {
        self.pigeon_answering(id)?;
        Ok(Pigeon2Faults::default())
    }
}
