//! What the simulator builds: the robot's description in the simulator's own terms (corners,
//! CAN IDs, sensors, mechanics). [`SimSpec::seed_robot`] is the seed document's robot (team
//! 6831's MK4 swerve); a profile converts to a `SimSpec` so the simulated robot is the robot the
//! user described.

use crate::profile::{Encoder as ProfileEncoder, GyroKind, Motor, OffsetConvention, Profile};

/// A corner of the robot, in the profile's spelling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Corner {
    FrontLeft,
    FrontRight,
    BackLeft,
    BackRight,
}

impl Corner {
    pub const ALL: [Self; 4] = [
        Self::FrontRight,
        Self::BackRight,
        Self::BackLeft,
        Self::FrontLeft,
    ];

    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::FrontLeft => "front_left",
            Self::FrontRight => "front_right",
            Self::BackLeft => "back_left",
            Self::BackRight => "back_right",
        }
    }

    /// Parses a corner name (`front_left`, `front_right`, `back_left`, `back_right`).
    #[must_use]
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == s)
    }
}

impl std::fmt::Display for Corner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Which absolute encoder reads a module's steering angle, and how it reaches the tool.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncoderSpec {
    /// CTRE CANcoder with this CAN ID: its frames are not public, so the simulator serves it
    /// in-process through the CANcoder backend trait only.
    Cancoder { id: u8 },
    /// Redux Canandmag with this CAN ID, on the wire.
    Canandmag { id: u8 },
    /// An absolute encoder on the spin SPARK's data port, duty-cycle input (STATUS_5).
    SparkDutyCycle,
    /// An absolute encoder on the spin SPARK's analog input (STATUS_3).
    SparkAnalog,
}

/// The robot's gyro.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GyroSpec {
    /// NavX (no CAN interface): on a pseudo-terminal, speaking its USB serial protocol
    /// ([`super::navx`]).
    NavX,
    /// Redux Canandgyro with this CAN ID, on the wire.
    Canandgyro {
        id: u8,
    },
    /// CTRE Pigeon 2 with this CAN ID: its frames are not public, so the simulator serves it
    /// in-process through the Pigeon 2 backend trait only ([`super::pigeon2`]).
    Pigeon2 {
        id: u8,
    },
    None,
}

/// Which motor controller turns a motor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControllerSpec {
    /// A REV SPARK, on the wire ([`super::spark`]).
    #[default]
    Spark,
    /// A CTRE Talon FX: no public protocol, so in-process through the Talon FX backend trait
    /// only ([`super::talonfx`]).
    TalonFx,
}

/// One swerve module as mounted on the robot.
#[allow(clippy::struct_excessive_bools)] // independent facts about the hardware, as the profile has them
#[derive(Debug, Clone, PartialEq)]
pub struct ModuleSpec {
    pub corner: Corner,
    /// CAN ID of the drive motor's controller (a SPARK or a Talon FX: [`SimSpec::drive_controller`]).
    pub drive_id: u8,
    /// CAN ID of the spin (steering) motor's controller.
    pub spin_id: u8,
    pub encoder: EncoderSpec,
    /// Module position from the robot centre, m, WPILib frame (+x forward, +y left).
    pub x_m: f64,
    pub y_m: f64,
    /// How the module is really built (the profile's calibration describes the real robot):
    /// a positive spin output turns it clockwise.
    pub spin_inverted: bool,
    /// A positive drive output rolls the wheel backwards.
    pub drive_inverted: bool,
    /// The encoder reading increases clockwise.
    pub encoder_inverted: bool,
    /// Where the encoder reads with the wheel forward, rotations, when the profile records it:
    /// the default true offset (a scenario's `[true_offset_rotations]` overrides it).
    pub recorded_offset_rot: Option<f64>,
    /// The offset has been written into the encoder (CANcoder `MagnetOffset`, SPARK duty-cycle
    /// offset): the simulated device starts with it stored.
    pub offset_in_device: bool,
}

/// A brushless motor's datasheet figures at 12 V.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorSpec {
    pub name: &'static str,
    /// Free speed, rpm.
    pub free_speed_rpm: f64,
    /// Stall current, A.
    pub stall_current: f64,
}

impl MotorSpec {
    /// REV NEO (REV-21-1650 datasheet: 5676 rpm, 105 A).
    pub const NEO: Self = Self {
        name: "NEO",
        free_speed_rpm: Motor::Neo.free_speed_rpm(),
        stall_current: 105.0,
    };
    /// REV NEO 550 (REV-21-1651 datasheet: 11000 rpm, 100 A).
    pub const NEO_550: Self = Self {
        name: "NEO 550",
        free_speed_rpm: Motor::Neo550.free_speed_rpm(),
        stall_current: 100.0,
    };
    /// REV NEO Vortex (REV-21-1652 datasheet: 6784 rpm, 211 A).
    pub const NEO_VORTEX: Self = Self {
        name: "NEO Vortex",
        free_speed_rpm: Motor::NeoVortex.free_speed_rpm(),
        stall_current: 211.0,
    };
    /// CTRE Kraken X60, trapezoidal commutation (no Pro: FOC falls back): 6000 rpm, 366 A
    /// ([`Motor::stall`] and [`Motor::free_speed_rpm`] cite CTRE's figures, as WPILib's
    /// `DCMotor.getKrakenX60` carries them).
    pub const KRAKEN_X60: Self = Self {
        name: "Kraken X60",
        free_speed_rpm: Motor::KrakenX60.free_speed_rpm(),
        stall_current: Motor::KrakenX60.stall().1,
    };
    /// CTRE Falcon 500: 6380 rpm, 257 A (WPILib `DCMotor.getFalcon500`).
    pub const FALCON_500: Self = Self {
        name: "Falcon 500",
        free_speed_rpm: Motor::Falcon500.free_speed_rpm(),
        stall_current: Motor::Falcon500.stall().1,
    };
}

/// The whole robot as the simulator needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSpec {
    pub modules: Vec<ModuleSpec>,
    pub gyro: GyroSpec,
    /// Spin motor rotations per module rotation (MK4: 12.8).
    pub steer_ratio: f64,
    /// Drive motor rotations per wheel rotation (MK4 L2: 6.75).
    pub drive_ratio: f64,
    /// Wheel diameter, m.
    pub wheel_diameter_m: f64,
    /// Battery (bus) voltage the SPARKs report, V.
    pub bus_voltage: f64,
    pub drive_motor: MotorSpec,
    pub spin_motor: MotorSpec,
    pub drive_controller: ControllerSpec,
    pub spin_controller: ControllerSpec,
}

impl SimSpec {
    /// The seed document's robot: CAN IDs RF 1/2/20, RR 3/4/21, LR 5/6/22, LF 7/8/23
    /// (drive/spin/CANcoder), 0.574 m wheelbase × 0.577 m track, MK4 12.8:1 steering, 6.75:1
    /// drive, 4 in (0.1016 m) wheels, NavX.
    #[must_use]
    pub fn seed_robot() -> Self {
        let hx = 0.574 / 2.0;
        let hy = 0.577 / 2.0;
        let m = |corner, drive_id, spin_id, cal, x_m, y_m| ModuleSpec {
            corner,
            drive_id,
            spin_id,
            encoder: EncoderSpec::Cancoder { id: cal },
            x_m,
            y_m,
            spin_inverted: false,
            drive_inverted: false,
            encoder_inverted: false,
            recorded_offset_rot: None,
            offset_in_device: false,
        };
        Self {
            modules: vec![
                m(Corner::FrontRight, 1, 2, 20, hx, -hy),
                m(Corner::BackRight, 3, 4, 21, -hx, -hy),
                m(Corner::BackLeft, 5, 6, 22, -hx, hy),
                m(Corner::FrontLeft, 7, 8, 23, hx, hy),
            ],
            gyro: GyroSpec::NavX,
            steer_ratio: 12.8,
            drive_ratio: 6.75,
            wheel_diameter_m: 0.1016,
            bus_voltage: 12.0,
            drive_motor: MotorSpec::NEO,
            spin_motor: MotorSpec::NEO,
            drive_controller: ControllerSpec::Spark,
            spin_controller: ControllerSpec::Spark,
        }
    }

    /// The robot a profile describes. Fails (with the reason) for corners other than the four
    /// named ones. SPARKs and Talon FXs, every motor the profile names, CTRE and Redux encoders
    /// and every gyro the profile names are simulated.
    pub fn from_profile(p: &Profile) -> Result<(Self, Vec<String>), String> {
        let warnings = Vec::new();
        let d = &p.drivetrain;
        let controller = |c: crate::profile::MotorController| {
            if c.is_spark() {
                ControllerSpec::Spark
            } else {
                ControllerSpec::TalonFx
            }
        };
        let motor = |m: Motor| match m {
            Motor::Neo => MotorSpec::NEO,
            Motor::Neo550 => MotorSpec::NEO_550,
            Motor::NeoVortex => MotorSpec::NEO_VORTEX,
            Motor::KrakenX60 => MotorSpec::KRAKEN_X60,
            Motor::Falcon500 => MotorSpec::FALCON_500,
        };
        let drive_motor = motor(d.drive_motor);
        let spin_motor = motor(d.spin_motor);
        let mut modules = Vec::new();
        for c in &p.corners {
            let corner = Corner::parse(&c.name).ok_or_else(|| {
                format!("the simulator knows the corners front_left, front_right, back_left and back_right, not `{}`", c.name)
            })?;
            let encoder = match c.encoder {
                ProfileEncoder::Cancoder { id } => EncoderSpec::Cancoder { id },
                ProfileEncoder::Canandmag { id } => EncoderSpec::Canandmag { id },
                ProfileEncoder::SparkDutyCycle => EncoderSpec::SparkDutyCycle,
                ProfileEncoder::SparkAnalog => EncoderSpec::SparkAnalog,
            };
            let cal = &c.calibration;
            modules.push(ModuleSpec {
                corner,
                drive_id: c.drive_id,
                spin_id: c.spin_id,
                encoder,
                x_m: c.position.x_m,
                y_m: c.position.y_m,
                spin_inverted: cal.spin_inverted,
                drive_inverted: cal.drive_inverted,
                encoder_inverted: cal.encoder_inverted,
                recorded_offset_rot: cal.offset_rotations(),
                offset_in_device: cal.offset_convention == OffsetConvention::Device,
            });
        }
        let gyro = match p.gyro.kind {
            GyroKind::Navx => GyroSpec::NavX,
            GyroKind::Canandgyro { id } => GyroSpec::Canandgyro { id },
            GyroKind::Pigeon2 { id } => GyroSpec::Pigeon2 { id },
            GyroKind::None => GyroSpec::None,
        };
        Ok((
            Self {
                modules,
                gyro,
                steer_ratio: d.steer_ratio,
                drive_ratio: d.drive_ratio,
                wheel_diameter_m: d.wheel_diameter_m,
                bus_voltage: 12.0,
                drive_motor,
                spin_motor,
                drive_controller: controller(d.drive_controller),
                spin_controller: controller(d.spin_controller),
            },
            warnings,
        ))
    }

    /// The seed robot with every module's encoder replaced by `encoder` (a CAN ID for
    /// wire encoders is taken from the seed's CANcoder IDs), and the gyro by `gyro`.
    #[must_use]
    pub fn seed_robot_with(encoder: fn(u8) -> EncoderSpec, gyro: GyroSpec) -> Self {
        let mut s = Self::seed_robot();
        for m in &mut s.modules {
            if let EncoderSpec::Cancoder { id } = m.encoder {
                m.encoder = encoder(id);
            }
        }
        s.gyro = gyro;
        s
    }

    /// The module at `corner`.
    #[must_use]
    pub fn module(&self, corner: Corner) -> Option<&ModuleSpec> {
        self.modules.iter().find(|m| m.corner == corner)
    }

    /// Every SPARK CAN ID in the robot, in module order (drive, spin).
    #[must_use]
    pub fn spark_ids(&self) -> Vec<u8> {
        let (d, s) = (
            self.drive_controller == ControllerSpec::Spark,
            self.spin_controller == ControllerSpec::Spark,
        );
        self.modules
            .iter()
            .flat_map(|m| [d.then_some(m.drive_id), s.then_some(m.spin_id)])
            .flatten()
            .collect()
    }

    /// Every Talon FX CAN ID in the robot, in module order (drive, spin).
    #[must_use]
    pub fn talon_ids(&self) -> Vec<u8> {
        let (d, s) = (
            self.drive_controller == ControllerSpec::TalonFx,
            self.spin_controller == ControllerSpec::TalonFx,
        );
        self.modules
            .iter()
            .flat_map(|m| [d.then_some(m.drive_id), s.then_some(m.spin_id)])
            .flatten()
            .collect()
    }

    /// Wheel travel per drive-motor rotation, m.
    #[must_use]
    pub fn metres_per_drive_rotation(&self) -> f64 {
        std::f64::consts::PI * self.wheel_diameter_m / self.drive_ratio
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_profile_converts_to_the_built_in_seed_robot() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("profiles/a05annex-mk4-2022.toml");
        let loaded = crate::profile::load(&path).unwrap();
        let (spec, warnings) = SimSpec::from_profile(&loaded.profile).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let seed = SimSpec::seed_robot();
        assert_eq!(spec.gyro, seed.gyro);
        assert_eq!((spec.steer_ratio, spec.drive_ratio), (12.8, 6.75));
        for m in &seed.modules {
            let p = spec.module(m.corner).unwrap();
            assert_eq!(
                (p.drive_id, p.spin_id, p.encoder),
                (m.drive_id, m.spin_id, m.encoder)
            );
            assert!(
                (p.x_m - m.x_m).abs() < 1e-9 && (p.y_m - m.y_m).abs() < 1e-9,
                "{}",
                m.corner
            );
            assert!(p.recorded_offset_rot.is_some());
        }
        assert_eq!(
            (spec.drive_motor, spec.spin_motor),
            (MotorSpec::NEO, MotorSpec::NEO)
        );
    }

    #[test]
    fn motors_come_from_the_profile() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("profiles/redux-mk4i-example.toml");
        let loaded = crate::profile::load(&path).unwrap();
        let (spec, warnings) = SimSpec::from_profile(&loaded.profile).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        assert_eq!(spec.drive_motor, MotorSpec::NEO_VORTEX);
        assert_eq!(spec.gyro, GyroSpec::Canandgyro { id: 1 });
    }

    #[test]
    fn a_ctre_profile_is_talons_krakens_and_a_pigeon_2() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("profiles/mk4i-kraken-pigeon2.toml");
        let loaded = crate::profile::load(&path).unwrap();
        let (spec, warnings) = SimSpec::from_profile(&loaded.profile).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        assert_eq!(
            (spec.drive_controller, spec.spin_controller),
            (ControllerSpec::TalonFx, ControllerSpec::TalonFx)
        );
        assert_eq!(spec.drive_motor, MotorSpec::KRAKEN_X60);
        assert!((spec.drive_motor.free_speed_rpm - 6000.0).abs() < 1e-9);
        assert_eq!(spec.gyro, GyroSpec::Pigeon2 { id: 1 });
        assert!(spec.spark_ids().is_empty());
        assert_eq!(spec.talon_ids().len(), 8);
    }
}
