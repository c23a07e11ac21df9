//! The resolved, typed robot profile: what the rest of the program consumes.
//!
//! Everything here is already validated: IDs are in 1–62, numbers are finite, geometry is
//! positive, every corner's module exists and each module is installed at most once. Units are SI
//! and radians; positions are in WPILib's robot frame (+x forward, +y left, counter-clockwise
//! positive). The file keeps offsets in rotations because that is what the encoders report; the
//! typed struct keeps radians and offers the rotations back through methods.

use std::f64::consts::TAU;

use serde::Serialize;

/// The schema version this program reads and writes.
pub const SCHEMA_VERSION: u32 = 1;

/// The four usual corner names, in WPILib's conventional module order (FL, FR, BL, BR).
pub const USUAL_CORNERS: [&str; 4] = ["front_left", "front_right", "back_left", "back_right"];

/// A whole robot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    pub schema: u32,
    pub robot: Robot,
    pub drivetrain: Drivetrain,
    /// What the tool sets on every spin motor controller before it moves anything (`[spin]`).
    pub spin: MotorSettings,
    /// What the tool sets on every drive motor controller before it moves anything (`[drive]`).
    pub drive: MotorSettings,
    pub bus: BusConfig,
    pub gyro: Gyro,
    /// Corners in a stable order: `front_left`, `front_right`, `back_left`, `back_right` (those present),
    /// then any others by name.
    pub corners: Vec<Corner>,
    /// The module library (installed modules and spares), in file order.
    pub modules: Vec<Module>,
    /// Changes tools recorded to the robot's settings outside a module's calibration
    /// (`[[history]]` at the top level: `characterize --write`), oldest first, append-only.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub history: Vec<SettingChange>,
}

/// One recorded change of a profile value (a top-level `[[history]]` entry).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SettingChange {
    /// RFC 3339 timestamp, as written in the file.
    pub at: String,
    /// The command that made the change (`swerve characterize steer`).
    pub command: String,
    /// The dotted key it changed (`spin.kp`).
    pub key: String,
    /// The value before (absent: the key was added).
    pub from: Option<f64>,
    pub to: f64,
}

impl Profile {
    /// The corner called `name`.
    #[must_use]
    pub fn corner(&self, name: &str) -> Option<&Corner> {
        self.corners.iter().find(|c| c.name == name)
    }

    /// Module centres in corner order (what a kinematics constructor takes).
    #[must_use]
    pub fn positions(&self) -> Vec<Translation> {
        self.corners.iter().map(|c| c.position).collect()
    }

    /// Whether every installed module has a calibration. Nothing may be driven otherwise.
    #[must_use]
    pub fn all_calibrated(&self) -> bool {
        self.corners.iter().all(|c| c.calibration.is_calibrated())
    }

    /// The library module with serial `serial`.
    #[must_use]
    pub fn module(&self, serial: &str) -> Option<&Module> {
        self.modules.iter().find(|m| m.serial == serial)
    }

    /// The corner where module `serial` is installed, if any.
    #[must_use]
    pub fn corner_of_module(&self, serial: &str) -> Option<&Corner> {
        self.corners.iter().find(|c| c.module == serial)
    }

    /// Library modules not installed at any corner.
    pub fn spares(&self) -> impl Iterator<Item = &Module> {
        self.modules
            .iter()
            .filter(|m| self.corner_of_module(&m.serial).is_none())
    }

    /// Every CAN device the profile expects on the bus (motor controllers, CAN encoders, a CAN
    /// gyro), in corner order.
    #[must_use]
    pub fn can_devices(&self) -> Vec<CanDevice> {
        let mut out = Vec::new();
        for c in &self.corners {
            out.push(CanDevice {
                corner: Some(c.name.clone()),
                role: DeviceRole::Drive,
                kind: self.drivetrain.drive_controller.device_kind(),
                id: c.drive_id,
            });
            out.push(CanDevice {
                corner: Some(c.name.clone()),
                role: DeviceRole::Spin,
                kind: self.drivetrain.spin_controller.device_kind(),
                id: c.spin_id,
            });
            if let Some((kind, id)) = c.encoder.can_device() {
                out.push(CanDevice {
                    corner: Some(c.name.clone()),
                    role: DeviceRole::Encoder,
                    kind,
                    id,
                });
            }
        }
        if let Some((kind, id)) = self.gyro.kind.can_device() {
            out.push(CanDevice {
                corner: None,
                role: DeviceRole::Gyro,
                kind,
                id,
            });
        }
        out
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Robot {
    pub name: String,
    /// Front-to-back distance between module centres (the seed's `DRIVE_LENGTH`).
    pub wheelbase_m: f64,
    /// Left-to-right distance between module centres (the seed's `DRIVE_WIDTH`).
    pub track_width_m: f64,
    /// Top wheel speed the drive loop scales to.
    pub max_speed_mps: f64,
    /// Top rotation rate; `None` means "derive from max speed and geometry".
    pub max_angular_speed_radps: Option<f64>,
    pub notes: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Drivetrain {
    /// The preset named in the file (see [`super::presets`]), if any.
    pub module_type: Option<String>,
    /// Spin-motor rotations per module rotation.
    pub steer_ratio: f64,
    /// Drive-motor rotations per wheel rotation.
    pub drive_ratio: f64,
    pub wheel_diameter_m: f64,
    pub drive_controller: MotorController,
    pub spin_controller: MotorController,
    pub drive_motor: Motor,
    pub spin_motor: Motor,
    /// What a `TalonFX` spin motor closes its position loop on (`drivetrain.spin_feedback`);
    /// always [`SpinFeedback::Rotor`] for a SPARK.
    pub spin_feedback: SpinFeedback,
}

/// The sensor a `TalonFX` spin motor's position loop uses (Phoenix 6 `FeedbackSensorSource`,
/// TALONFX.md §1(a), SPN 1920).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpinFeedback {
    /// The motor's own rotor sensor; positions in motor rotations (like a SPARK's encoder).
    Rotor,
    /// The corner's CANcoder, read by the Talon over CAN (no Pro license needed); positions
    /// in module rotations, the rotor-to-sensor ratio being the steer ratio.
    RemoteCancoder,
    /// The CANcoder fused with the rotor sensor. Needs Phoenix Pro on each Talon: an unlicensed
    /// Talon falls back to the remote CANcoder and raises
    /// `Fault_UsingFusedCANcoderWhileUnlicensed` (TALONFX.md §2, CTRE's licensing docs).
    FusedCancoder,
}

impl SpinFeedback {
    pub const NAMES: &'static [&'static str] = &["rotor", "remote-cancoder", "fused-cancoder"];

    #[must_use]
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "rotor" => Some(Self::Rotor),
            "remote-cancoder" => Some(Self::RemoteCancoder),
            "fused-cancoder" => Some(Self::FusedCancoder),
            _ => None,
        }
    }

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Rotor => "rotor",
            Self::RemoteCancoder => "remote-cancoder",
            Self::FusedCancoder => "fused-cancoder",
        }
    }

    /// Whether the loop reads the corner's CANcoder.
    #[must_use]
    pub fn uses_cancoder(self) -> bool {
        !matches!(self, Self::Rotor)
    }
}

impl Drivetrain {
    #[must_use]
    pub fn wheel_radius_m(&self) -> f64 {
        self.wheel_diameter_m / 2.0
    }

    /// Metres the wheel rolls per drive-motor rotation.
    #[must_use]
    pub fn metres_per_drive_rotation(&self) -> f64 {
        std::f64::consts::PI * self.wheel_diameter_m / self.drive_ratio
    }
}

/// What the neutral output does (SPARK "Idle Mode", `TalonFX` `NeutralMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum IdleMode {
    /// The windings are shorted: the motor resists turning.
    Brake,
    /// The motor turns freely.
    Coast,
}

impl IdleMode {
    pub const NAMES: &'static [&'static str] = &["brake", "coast"];

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Brake => "brake",
            Self::Coast => "coast",
        }
    }
}

/// What the tool wants of one kind of motor (every spin motor, or every drive motor), in terms
/// of the motor, not of any vendor's parameters: `bringup::configure` translates it for each
/// motor controller (REV SPARK parameters today). Gains act on the motor's own shaft, before
/// the module's reduction, and their output is duty cycle (−1…1: the fraction of the supply,
/// or of `voltage_compensation_v` when that is on):
///
/// | key | spin (position loop) | drive (velocity loop) |
/// |---|---|---|
/// | `kp` | duty per motor rotation of error | duty per motor rotation per second of error |
/// | `ki` | duty per (rotation × second) of accumulated error | duty per rotation of accumulated error |
/// | `kd` | duty per (rotation per second) of error change | duty per (rotation per second²) |
/// | `kv` | — (always 0) | duty per motor rotation per second of setpoint (feedforward) |
///
/// A SPARK runs its loop at 1 kHz in rotations and rpm (REV, "SPARK MAX Closed Loop Control":
/// `kP, kF: normalized/native`, `kI: normalized/(native*ms)`, `kD: normalized/(native/ms)`), so
/// with conversion factors of 1 a spin `kp` is its `P 0` as it is, and a drive `kp` or `kv` is
/// divided by 60 (rpm); `ki` is divided and `kd` multiplied by 1000 (ms).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotorSettings {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    /// Velocity feedforward (drive only; 0 for spin motors).
    pub kv: f64,
    pub idle_mode: IdleMode,
    /// Current limit at stall, A (SPARK "Smart Current Stall Limit"; a `TalonFX`'s stator limit).
    pub current_limit_a: u32,
    /// Current limit at free speed, A (SPARK "Smart Current Free Limit"; a `TalonFX` has none).
    pub free_current_limit_a: u32,
    /// Supply (battery-side) current limit, A (`TalonFX` `SupplyCurrentLimit`); `None` on a
    /// SPARK, which has none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub supply_current_limit_a: Option<u32>,
    /// Time from neutral to full output in closed loop, s; 0 = no ramp.
    pub closed_loop_ramp_s: f64,
    /// Voltage compensation: full output means this many volts whatever the battery; 0 = off.
    pub voltage_compensation_v: f64,
    /// Period of the motor-encoder status the tool reads (and, on a spin SPARK hosting the
    /// absolute encoder, of that encoder's status), ms.
    pub status_period_ms: u32,
}

/// Motor controller model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotorController {
    SparkMax,
    SparkFlex,
    TalonFx,
}

impl MotorController {
    /// Accepted names: `talonfx` (CTRE's and YAGSL's spelling) and `talon-fx` are the same.
    pub const NAMES: &'static [&'static str] = &["spark-max", "spark-flex", "talonfx", "talon-fx"];

    #[must_use]
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "spark-max" => Some(Self::SparkMax),
            "spark-flex" => Some(Self::SparkFlex),
            "talonfx" | "talon-fx" => Some(Self::TalonFx),
            _ => None,
        }
    }

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::SparkMax => "spark-max",
            Self::SparkFlex => "spark-flex",
            Self::TalonFx => "talon-fx",
        }
    }

    /// The word a user knows the controller by in messages (`SPARK 7`, `Talon FX 7`): REV's
    /// SPARK MAX and SPARK Flex speak the same protocol, so both are `SPARK`.
    #[must_use]
    pub const fn family_word(self) -> &'static str {
        match self {
            Self::SparkMax | Self::SparkFlex => "SPARK",
            Self::TalonFx => "Talon FX",
        }
    }

    /// Whether this is a REV SPARK (which can host an absolute encoder on its data port).
    #[must_use]
    pub fn is_spark(self) -> bool {
        matches!(self, Self::SparkMax | Self::SparkFlex)
    }

    #[must_use]
    pub fn device_kind(self) -> DeviceKind {
        match self {
            // SPARK MAX and SPARK Flex are both FRC device type 2 (motor controller) from
            // manufacturer 5 (REV), so they share one ID space.
            Self::SparkMax | Self::SparkFlex => DeviceKind::RevMotorController,
            Self::TalonFx => DeviceKind::CtreTalonFx,
        }
    }
}

/// Motor model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Motor {
    Neo,
    Neo550,
    NeoVortex,
    KrakenX60,
    Falcon500,
}

impl Motor {
    /// Free speed at 12 V, rpm (datasheets: REV NEO 5676, NEO 550 11000, NEO Vortex 6784;
    /// Kraken X60 6000 trapezoidal — CTRE, "Announcing Kraken X60", store.ctr-electronics.com,
    /// the source WPILib's `DCMotor.getKrakenX60` cites; CTRE Falcon 500 6380, WPILib
    /// `DCMotor.getFalcon500`).
    #[must_use]
    pub const fn free_speed_rpm(self) -> f64 {
        match self {
            Self::Neo => 5676.0,
            Self::Neo550 => 11000.0,
            Self::NeoVortex => 6784.0,
            Self::KrakenX60 => 6000.0,
            Self::Falcon500 => 6380.0,
        }
    }

    /// Stall torque at 12 V, N·m, and stall current, A (the same datasheets, as WPILib's
    /// `DCMotor` carries them: NEO 2.6 / 105, NEO 550 0.97 / 100, NEO Vortex 3.6 / 211,
    /// Kraken X60 7.09 / 366 trapezoidal (9.37 / 483 with FOC, which needs Pro), Falcon 500
    /// 4.69 / 257).
    #[must_use]
    pub const fn stall(self) -> (f64, f64) {
        match self {
            Self::Neo => (2.6, 105.0),
            Self::Neo550 => (0.97, 100.0),
            Self::NeoVortex => (3.6, 211.0),
            Self::KrakenX60 => (7.09, 366.0),
            Self::Falcon500 => (4.69, 257.0),
        }
    }

    /// Whether this is a REV brushless motor (driven by a SPARK).
    #[must_use]
    pub fn is_rev(self) -> bool {
        matches!(self, Self::Neo | Self::Neo550 | Self::NeoVortex)
    }

    pub const NAMES: &'static [&'static str] =
        &["neo", "neo-550", "neo-vortex", "kraken-x60", "falcon-500"];

    #[must_use]
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "neo" => Some(Self::Neo),
            "neo-550" => Some(Self::Neo550),
            "neo-vortex" => Some(Self::NeoVortex),
            "kraken-x60" => Some(Self::KrakenX60),
            "falcon-500" => Some(Self::Falcon500),
            _ => None,
        }
    }

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Neo => "neo",
            Self::Neo550 => "neo-550",
            Self::NeoVortex => "neo-vortex",
            Self::KrakenX60 => "kraken-x60",
            Self::Falcon500 => "falcon-500",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct BusConfig {
    /// SocketCAN interface name (`can0`, `vcan0`).
    pub interface: String,
    /// Nominal bit rate; FRC buses run 1 Mbit/s.
    pub bitrate_bps: u32,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Gyro {
    pub kind: GyroKind,
    /// True when the gyro's yaw increases clockwise seen from above and must be negated to be
    /// counter-clockwise positive (YAGSL's `invertedIMU`).
    pub yaw_inverted: bool,
    /// A navX's USB serial port (`/dev/ttyACM0`, or a stable `/dev/serial/by-id/…` link);
    /// `None`: found by its USB IDs (0483:5740) when needed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub port: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum GyroKind {
    /// Kauai Labs navX: not on CAN; read over its USB serial port (`gyro.port`).
    Navx,
    /// Redux Canandgyro on CAN.
    Canandgyro { id: u8 },
    /// CTRE Pigeon 2 on CAN.
    Pigeon2 { id: u8 },
    /// No gyro: robot-relative driving only.
    None,
}

impl GyroKind {
    pub const NAMES: &'static [&'static str] = &["navx", "canandgyro", "pigeon2", "none"];

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Navx => "navx",
            Self::Canandgyro { .. } => "canandgyro",
            Self::Pigeon2 { .. } => "pigeon2",
            Self::None => "none",
        }
    }

    #[must_use]
    pub fn can_device(self) -> Option<(DeviceKind, u8)> {
        match self {
            Self::Canandgyro { id } => Some((DeviceKind::ReduxGyro, id)),
            Self::Pigeon2 { id } => Some((DeviceKind::CtrePigeon2, id)),
            Self::Navx | Self::None => None,
        }
    }
}

/// One corner of the drivetrain: where a module is bolted in, and the CAN IDs wired there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Corner {
    pub name: String,
    pub drive_id: u8,
    pub spin_id: u8,
    pub encoder: Encoder,
    /// Serial of the module installed here (a key of the library).
    pub module: String,
    /// The installed module's calibration (copied from the library).
    pub calibration: Calibration,
    /// Module centre in the robot frame.
    pub position: Translation,
}

/// Where a corner's absolute (spin) encoder is read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Encoder {
    /// CTRE CANcoder on CAN.
    Cancoder { id: u8 },
    /// Redux Canandmag on CAN.
    Canandmag { id: u8 },
    /// An absolute encoder on the spin SPARK's data port, read as duty cycle (REV Through Bore in
    /// a `MAXSwerve`, or a Canandmag wired by PWM).
    SparkDutyCycle,
    /// An analog absolute encoder on the spin SPARK's data port (MK2-style).
    SparkAnalog,
}

impl Encoder {
    pub const NAMES: &'static [&'static str] =
        &["cancoder", "canandmag", "spark-duty-cycle", "spark-analog"];

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Cancoder { .. } => "cancoder",
            Self::Canandmag { .. } => "canandmag",
            Self::SparkDutyCycle => "spark-duty-cycle",
            Self::SparkAnalog => "spark-analog",
        }
    }

    /// The encoder's own CAN identity, if it is a CAN device.
    #[must_use]
    pub fn can_device(self) -> Option<(DeviceKind, u8)> {
        match self {
            Self::Cancoder { id } => Some((DeviceKind::CtreCancoder, id)),
            Self::Canandmag { id } => Some((DeviceKind::ReduxEncoder, id)),
            Self::SparkDutyCycle | Self::SparkAnalog => None,
        }
    }

    /// Whether the encoder itself can hold a zero offset (CANcoder `MagnetOffset`, Canandmag zero
    /// offset, SPARK absolute-encoder zero offset). A SPARK analog input cannot.
    #[must_use]
    pub fn supports_device_offset(self) -> bool {
        !matches!(self, Self::SparkAnalog)
    }
}

/// Where a module's zero offset is applied. It must be applied exactly once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum OffsetConvention {
    /// The encoder reports its raw reading (for a CANcoder: `MagnetOffset` = 0) and this program
    /// subtracts `offset_rotations` in software. The default.
    #[default]
    Profile,
    /// The offset has been written into the encoder itself (for a CANcoder, `MagnetOffset` =
    /// −`offset_rotations`), so the encoder already reads 0 with the wheel forward and software
    /// applies nothing. `offset_rotations` still records the raw reading at forward, so the
    /// device's stored offset can be checked against it (and rewritten after a factory reset).
    Device,
}

impl OffsetConvention {
    pub const NAMES: &'static [&'static str] = &["profile", "device"];

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Profile => "profile",
            Self::Device => "device",
        }
    }
}

/// A module's calibration: relative to the module, so it travels with the module (the seed's
/// lesson: a spare can be calibrated before it is needed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Calibration {
    /// Raw absolute-encoder reading with the wheel facing forward, in radians [0, 2π). `None`
    /// when the module has never been calibrated: such a module must not be driven.
    pub offset_rad: Option<f64>,
    pub offset_convention: OffsetConvention,
    /// True when positive spin-motor output turns the module clockwise seen from above.
    pub spin_inverted: bool,
    /// True when positive drive-motor output rolls the wheel backwards (at module angle 0).
    pub drive_inverted: bool,
    /// True when the absolute encoder's reading increases as the module turns clockwise seen
    /// from above (it must be negated to be counter-clockwise positive).
    pub encoder_inverted: bool,
}

impl Calibration {
    /// The raw reading at forward, in rotations [0, 1).
    #[must_use]
    pub fn offset_rotations(&self) -> Option<f64> {
        self.offset_rad.map(|r| r / TAU)
    }

    /// The offset software must subtract from the encoder's reading: the stored offset under the
    /// `profile` convention, zero under `device` (the encoder already applies it). `None` when
    /// uncalibrated.
    #[must_use]
    pub fn software_offset_rad(&self) -> Option<f64> {
        match self.offset_convention {
            OffsetConvention::Profile => self.offset_rad,
            OffsetConvention::Device => self.offset_rad.map(|_| 0.0),
        }
    }

    #[must_use]
    pub fn is_calibrated(&self) -> bool {
        self.offset_rad.is_some()
    }
}

/// A physical module in the library.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Module {
    /// The module's serial (the library key), as written on the module.
    pub serial: String,
    pub calibration: Calibration,
    pub notes: Option<String>,
    pub drive_serial: Option<String>,
    pub spin_serial: Option<String>,
    pub encoder_serial: Option<String>,
    /// Calibration history, oldest first (append-only in the file).
    pub history: Vec<HistoryEntry>,
}

/// One recorded calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HistoryEntry {
    /// RFC 3339 timestamp, as written in the file.
    pub at: String,
    pub offset_rad: f64,
    /// Spread of the samples that were averaged (radians), if recorded.
    pub spread_rad: Option<f64>,
    pub samples: Option<u32>,
    /// Corner the module was at when measured.
    pub corner: Option<String>,
    pub note: Option<String>,
}

/// A point in the robot frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Translation {
    pub x_m: f64,
    pub y_m: f64,
}

/// An ID space on the CAN bus: two devices conflict only when they share one (manufacturer and
/// device type; CTRE: same model).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DeviceKind {
    RevMotorController,
    CtreTalonFx,
    CtreCancoder,
    CtrePigeon2,
    ReduxEncoder,
    ReduxGyro,
}

impl DeviceKind {
    /// How the ID space is named in messages.
    #[must_use]
    pub fn describe(self) -> &'static str {
        match self {
            Self::RevMotorController => "REV motor controllers (SPARK MAX / SPARK Flex)",
            Self::CtreTalonFx => "CTRE Talon FX motor controllers",
            Self::CtreCancoder => "CTRE CANcoders",
            Self::CtrePigeon2 => "CTRE Pigeon 2 gyros",
            Self::ReduxEncoder => "Redux encoders (Canandmag)",
            Self::ReduxGyro => "Redux gyros (Canandgyro)",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DeviceRole {
    Drive,
    Spin,
    Encoder,
    Gyro,
}

/// One expected CAN device.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CanDevice {
    pub corner: Option<String>,
    pub role: DeviceRole,
    pub kind: DeviceKind,
    pub id: u8,
}
