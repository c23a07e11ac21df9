//! Turning a profile into what robot code consumes.
//!
//! * [`yagsl`] — YAGSL's `src/main/deploy/swerve/` JSON directory in its current (2026) layout,
//!   the one YAGSL's own JSON Schemas describe (`Yet-Another-Software-Suite/YAGSL`,
//!   `vendordep/src/test/resources/schemas/`): `swervedrive.json` (`gyro`, `gyroAxis`,
//!   `gyroInvert`, `modules`), one `modules/<corner>.json` per corner (`absoluteEncoder`,
//!   `absoluteEncoderOffset` in degrees, `location` in inches from the robot centre),
//!   `modules/physicalproperties.json` (`gearing`, `statorCurrentLimit`) and
//!   `modules/pidfproperties.json` (the gains, in YAMS's units). [`yagsl_2025`] keeps the classic
//!   layout (SWERVE.md §4.1) for teams still on last season's YAGSL.
//! * [`wpilib_java`] — a Java constants class for WPILib robot code: offsets in radians, module
//!   translations in metres, a `SwerveDriveKinematics` in WPILib's FL, FR, BL, BR order.
//! * [`json`] — the resolved profile itself.
//! * [`super::tuner::tuner_constants`] — CTRE's Tuner X `TunerConstants` Java class.
//!
//! An offset is exported so that it is applied exactly once: a module whose offset lives on the
//! device (`offset_convention = "device"`) exports 0, because the encoder already reports
//! zero-at-forward. A corner whose module has never been calibrated is refused, never exported
//! with a default offset.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde_json::{Value, json};

use super::model::{
    Corner, Encoder, GyroKind, Motor, MotorController, MotorSettings, Profile, SCHEMA_VERSION,
};

const INCH_M: f64 = 0.0254;

/// Why a profile cannot be exported in a format.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExportError {
    #[error(
        "corner `{corner}` has module \"{module}\", which has never been calibrated; refusing to \
         export a made-up offset (with its wheel facing forward run `swerve offsets --corner \
         {corner} --write`, or swap in a calibrated module with `swerve profile swap {corner} \
         SERIAL`)"
    )]
    Uncalibrated { corner: String, module: String },
    #[error("YAGSL 2025 has no gyro type for `{0}`")]
    UnsupportedGyro(String),
    #[error(
        "YAGSL 2026 has no motor type for a {motor} on a {controller} (its module.json lists \
         talonfx_krakenx44/60, sparkmax_*, sparkflex_*, talonfxs_*, nova_*); \
         `--yagsl-format 2025` writes last season's layout"
    )]
    UnsupportedMotor {
        controller: &'static str,
        motor: &'static str,
    },
    /// The profile is not a robot CTRE's swerve API can run (`--format tuner-constants`).
    #[error("cannot export TunerConstants: {0}")]
    TunerConstants(String),
}

pub(crate) fn round(v: f64, places: i32) -> f64 {
    let k = 10f64.powi(places);
    let r = (v * k).round() / k;
    if r == 0.0 { 0.0 } else { r } // no "-0.0" in the output
}

fn exported_offset_rad(c: &Corner) -> Result<f64, ExportError> {
    c.calibration
        .software_offset_rad()
        .ok_or_else(|| ExportError::Uncalibrated {
            corner: c.name.clone(),
            module: c.module.clone(),
        })
}

/// Which YAGSL configuration layout to write (`--yagsl-format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum YagslFormat {
    /// YAGSL's current layout (January 2026, "Updated JSON to be sensibly named"): `gyro` and
    /// `gyroInvert`, `absoluteEncoder`, transport-suffixed types (`cancoder_can`), string
    /// `canbus`, `gearing` and `statorCurrentLimit` in `physicalproperties.json`, and
    /// `pidfproperties.json` with `s`/`v`/`a`. What YAGSL's own JSON Schemas describe.
    #[default]
    Current,
    /// The classic layout of YAGSL 2025 (`imu`, `invertedIMU`, `encoder`, `conversionFactors`),
    /// for teams still on last season's YAGSL.
    Classic2025,
}

/// A YAGSL configuration directory: relative file name → JSON document, and what the user must
/// know about it (a gyro YAGSL cannot configure, gains the profile does not give).
#[derive(Debug, Clone, PartialEq)]
pub struct YagslExport {
    pub files: BTreeMap<String, Value>,
    pub notes: Vec<String>,
}

/// The motor configuration an export carries, in the profile's own units (duty cycle out; the
/// motor's shaft in; see [`super::model`]): the one place every export takes gains and current
/// limits from, so a profile key added for them is read here and nowhere else.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorConfig {
    /// Proportional, integral, derivative gain and velocity feedforward (0 for a spin motor).
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    pub kv: f64,
    /// The stator (stall) current limit, A.
    pub current_limit_a: f64,
    /// Volts that full output means (the voltage compensation, else a 12 V battery).
    pub full_output_v: f64,
}

/// The spin and drive motors' configuration as the profile gives it: its `[spin]` and `[drive]`
/// tables (what `swerve configure` sets on the devices), whose gains already act on the motor's
/// shaft and output duty cycle. Every profile has both (each key has a default).
#[must_use]
pub fn motor_config(p: &Profile) -> (MotorConfig, MotorConfig) {
    (motor_config_of(&p.spin), motor_config_of(&p.drive))
}

fn motor_config_of(m: &MotorSettings) -> MotorConfig {
    MotorConfig {
        kp: m.kp,
        ki: m.ki,
        kd: m.kd,
        kv: m.kv,
        current_limit_a: f64::from(m.current_limit_a),
        // Voltage compensation 0 is off: full output is then the battery, nominally 12 V.
        full_output_v: if m.voltage_compensation_v > 0.0 {
            m.voltage_compensation_v
        } else {
            NOMINAL_V
        },
    }
}

/// The battery voltage full duty cycle means without voltage compensation.
const NOMINAL_V: f64 = 12.0;

/// YAGSL's configuration directory in `format`.
pub fn yagsl_export(p: &Profile, format: YagslFormat) -> Result<YagslExport, ExportError> {
    match format {
        YagslFormat::Current => yagsl_current(p),
        YagslFormat::Classic2025 => Ok(YagslExport {
            files: yagsl_2025(p)?,
            notes: Vec::new(),
        }),
    }
}

/// YAGSL's configuration directory in its current layout, as a map from relative file name to
/// JSON document.
pub fn yagsl(p: &Profile) -> Result<BTreeMap<String, Value>, ExportError> {
    Ok(yagsl_current(p)?.files)
}

/// The YAGSL files as one pretty-printed JSON object (file name → contents), for stdout.
pub fn yagsl_bundle(p: &Profile, format: YagslFormat) -> Result<String, ExportError> {
    Ok(bundle(&yagsl_export(p, format)?.files))
}

/// Files as one pretty-printed JSON object (file name → contents).
#[must_use]
pub fn bundle(files: &BTreeMap<String, Value>) -> String {
    let files: serde_json::Map<String, Value> =
        files.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    format!("{:#}\n", Value::Object(files))
}

/// YAGSL 2026's `type` for a controller + motor pair: `<controller>_<motor>` (YAGSL
/// `swervelib/parser/json/DeviceJson.java` `getSmartMotorController`/`getDCMotor`; the enum of
/// YAGSL's `module.json` schema). YAGSL 2026 has no Falcon 500.
fn yagsl_motor_2026(ctrl: MotorController, motor: Motor) -> Result<&'static str, ExportError> {
    Ok(match (ctrl, motor) {
        (MotorController::SparkMax, Motor::Neo) => "sparkmax_neo",
        (MotorController::SparkMax, Motor::Neo550) => "sparkmax_neo550",
        (MotorController::SparkMax, Motor::NeoVortex) => "sparkmax_vortex",
        (MotorController::SparkFlex, Motor::Neo) => "sparkflex_neo",
        (MotorController::SparkFlex, Motor::Neo550) => "sparkflex_neo550",
        (MotorController::SparkFlex, Motor::NeoVortex) => "sparkflex_vortex",
        (MotorController::TalonFx, Motor::KrakenX60) => "talonfx_krakenx60",
        (ctrl, motor) => {
            return Err(ExportError::UnsupportedMotor {
                controller: ctrl.name(),
                motor: motor.name(),
            });
        }
    })
}

/// The gains YAGSL 2026 takes, from the profile's. YAGSL hands them to YAMS
/// (`SmartMotorControllerConfig.withClosedLoopController`: "the units passed in are in Rotations
/// (or Meters if Mechanism Circumference is configured), the outputs are in Volts";
/// `withFeedforward`: "units are in Rotations"), after `withGearing` (and, for the drive,
/// `withWheelDiameter`): so the angle loop is volts per module rotation, the drive loop volts per
/// metre per second of wheel speed, and the drive feedforward volts per wheel rotation per
/// second. The profile's gains are duty cycle per motor rotation (per second), so each is scaled
/// by the volts full output means and by motor rotations per mechanism unit.
fn yagsl_pidf(m: &MotorConfig, per_loop_unit: f64, per_ff_unit: f64) -> Value {
    let k = |g: f64| round(g * m.full_output_v * per_loop_unit, 6);
    json!({
        "p": k(m.kp), "i": k(m.ki), "d": k(m.kd),
        "s": 0.0,
        "v": round(m.kv * m.full_output_v * per_ff_unit, 6),
        "a": 0.0,
    })
}

/// A CAN device in YAGSL 2026's form. `canbus` names the roboRIO's bus, not this laptop's
/// interface: "" is the default bus.
fn yagsl_can_device(ty: &str, id: u8) -> Value {
    json!({ "type": ty, "id": id, "canbus": "" })
}

/// `swervedrive.json`'s `gyro` (its schema's types: `navx3_can`, `pigeon2_can`, `canandgyro_can`,
/// `systemcore_internal`, `custom`), with a note when robot code must supply it.
fn yagsl_gyro(kind: GyroKind, notes: &mut Vec<String>) -> Value {
    match kind {
        GyroKind::Canandgyro { id } => yagsl_can_device("canandgyro_can", id),
        GyroKind::Pigeon2 { id } => yagsl_can_device("pigeon2_can", id),
        GyroKind::Navx => {
            notes.push(
                "swervedrive.json: gyro \"custom\": YAGSL 2026 configures a navX only as a navX3 \
                 on CAN (navx3_can), so give your navX to SwerveDriveConfig in robot code"
                    .to_string(),
            );
            yagsl_can_device("custom", 0)
        }
        GyroKind::None => {
            notes.push(
                "swervedrive.json: gyro \"custom\": the profile has no gyro; give one to \
                 SwerveDriveConfig in robot code"
                    .to_string(),
            );
            yagsl_can_device("custom", 0)
        }
    }
}

fn yagsl_current(p: &Profile) -> Result<YagslExport, ExportError> {
    let dt = &p.drivetrain;
    let mut files = BTreeMap::new();
    let mut notes = Vec::new();
    let can = yagsl_can_device;
    let gyro = yagsl_gyro(p.gyro.kind, &mut notes);
    let module_files: Vec<String> = p
        .corners
        .iter()
        .map(|c| yagsl_module_file(&c.name))
        .collect();
    files.insert(
        "swervedrive.json".to_string(),
        json!({
            "gyro": gyro,
            "gyroAxis": "yaw",
            "gyroInvert": p.gyro.yaw_inverted,
            "modules": module_files,
        }),
    );
    let drive_type = yagsl_motor_2026(dt.drive_controller, dt.drive_motor)?;
    let angle_type = yagsl_motor_2026(dt.spin_controller, dt.spin_motor)?;
    for (c, file) in p.corners.iter().zip(&module_files) {
        let offset_deg = round(exported_offset_rad(c)?.to_degrees(), 4);
        // YAGSL's absolute-encoder types (module.json schema; DeviceJson.getAbsoluteEncoder):
        // `_can` devices by CAN ID; `_attached` ones are read through the angle motor
        // controller (its data port), and their `id` is ignored: the spin SPARK's is given.
        let encoder =
            |ty: &str, id: u8| json!({ "type": ty, "id": id, "channel": 0, "canbus": "" });
        let absolute = match c.encoder {
            Encoder::Cancoder { id } => encoder("cancoder_can", id),
            Encoder::Canandmag { id } => encoder("canandmag_can", id),
            Encoder::SparkDutyCycle => encoder("dutycycle_attached", c.spin_id),
            Encoder::SparkAnalog => encoder("analog_attached", c.spin_id),
        };
        files.insert(
            format!("modules/{file}"),
            json!({
                "drive": can(drive_type, c.drive_id),
                "angle": can(angle_type, c.spin_id),
                "inverted": { "drive": c.calibration.drive_inverted, "angle": c.calibration.spin_inverted },
                "absoluteEncoder": absolute,
                "absoluteEncoderOffset": offset_deg,
                "absoluteEncoderInverted": c.calibration.encoder_inverted,
                "location": {
                    "front": round(c.position.x_m / INCH_M, 4),
                    "left": round(c.position.y_m / INCH_M, 4),
                },
            }),
        );
    }
    let (spin, drive) = motor_config(p);
    let mut physical = json!({
        "gearing": {
            "drive": { "gearRatio": round(dt.drive_ratio, 6), "diameter": round(dt.wheel_diameter_m / INCH_M, 4) },
            "angle": { "gearRatio": round(dt.steer_ratio, 6) },
        },
    });
    // YAGSL reads `statorCurrentLimit` at the top level (PhysicalPropertiesJson; its defaults
    // are 40 A drive, 20 A angle when absent): the profile's stall limits, what `swerve
    // configure` sets as the SPARKs' Smart Current Stall Limit.
    physical["statorCurrentLimit"] =
        json!({ "drive": drive.current_limit_a, "angle": spin.current_limit_a });
    files.insert("modules/physicalproperties.json".to_string(), physical);
    // Motor rotations per module rotation (angle); per metre and per wheel rotation (drive).
    let per_metre = dt.drive_ratio / (std::f64::consts::PI * dt.wheel_diameter_m);
    let drive_pidf = yagsl_pidf(&drive, per_metre, dt.drive_ratio);
    files.insert(
        "modules/pidfproperties.json".to_string(),
        json!({
            "drive": drive_pidf,
            "angle": yagsl_pidf(&spin, dt.steer_ratio, dt.steer_ratio),
        }),
    );
    Ok(YagslExport { files, notes })
}

/// YAGSL 2025's motor `type` for a controller + motor pair (YAGSL `DeviceJson`, SWERVE.md §4.2).
fn yagsl_motor(ctrl: MotorController, motor: Motor) -> &'static str {
    match (ctrl, motor) {
        (MotorController::SparkMax, Motor::Neo550) => "sparkmax_neo550",
        (MotorController::SparkMax, Motor::NeoVortex) => "sparkmax_vortex",
        (MotorController::SparkMax, _) => "sparkmax_neo",
        (MotorController::SparkFlex, Motor::Neo) => "sparkflex_neo",
        (MotorController::SparkFlex, Motor::Neo550) => "sparkflex_neo550",
        (MotorController::SparkFlex, _) => "sparkflex_vortex",
        (MotorController::TalonFx, Motor::KrakenX60) => "krakenx60",
        (MotorController::TalonFx, Motor::Falcon500) => "falcon",
        (MotorController::TalonFx, _) => "talonfx",
    }
}

/// The YAGSL file name for a corner: `front_left` → `frontleft.json` (YAGSL-Example's names).
#[must_use]
pub fn yagsl_module_file(corner: &str) -> String {
    let stem: String = corner
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .collect::<String>()
        .to_lowercase();
    format!("{stem}.json")
}

/// YAGSL 2025's (classic `swervelib`) configuration directory, as it was exported before YAGSL
/// changed its format: `imu`, `invertedIMU`, `encoder`, `conversionFactors`.
pub fn yagsl_2025(p: &Profile) -> Result<BTreeMap<String, Value>, ExportError> {
    let dt = &p.drivetrain;
    let mut files = BTreeMap::new();
    let imu = match p.gyro.kind {
        GyroKind::Navx => json!({ "type": "navx", "id": 0, "canbus": null }),
        GyroKind::Canandgyro { id } => json!({ "type": "canandgyro", "id": id, "canbus": null }),
        GyroKind::Pigeon2 { id } => json!({ "type": "pigeon2", "id": id, "canbus": null }),
        GyroKind::None => return Err(ExportError::UnsupportedGyro("none".into())),
    };
    let module_files: Vec<String> = p
        .corners
        .iter()
        .map(|c| yagsl_module_file(&c.name))
        .collect();
    files.insert(
        "swervedrive.json".to_string(),
        json!({ "imu": imu, "invertedIMU": p.gyro.yaw_inverted, "modules": module_files }),
    );
    for (c, file) in p.corners.iter().zip(&module_files) {
        let offset_deg = round(exported_offset_rad(c)?.to_degrees(), 4);
        let spark_type = |analog: bool| match (dt.spin_controller, analog) {
            (MotorController::SparkFlex, true) => "sparkflex_analog",
            (_, true) => "sparkmax_analog",
            (_, false) => "attached",
        };
        let encoder = match c.encoder {
            Encoder::Cancoder { id } => json!({ "type": "cancoder", "id": id, "canbus": null }),
            Encoder::Canandmag { id } => {
                json!({ "type": "canandmag_can", "id": id, "canbus": null })
            }
            // Read through the spin SPARK's data port: YAGSL names the host device's ID.
            Encoder::SparkDutyCycle => {
                json!({ "type": spark_type(false), "id": c.spin_id, "canbus": null })
            }
            Encoder::SparkAnalog => {
                json!({ "type": spark_type(true), "id": c.spin_id, "canbus": null })
            }
        };
        files.insert(
            format!("modules/{file}"),
            json!({
                "drive": { "type": yagsl_motor(dt.drive_controller, dt.drive_motor), "id": c.drive_id, "canbus": null },
                "angle": { "type": yagsl_motor(dt.spin_controller, dt.spin_motor), "id": c.spin_id, "canbus": null },
                "encoder": encoder,
                "inverted": { "drive": c.calibration.drive_inverted, "angle": c.calibration.spin_inverted },
                "absoluteEncoderOffset": offset_deg,
                "absoluteEncoderInverted": c.calibration.encoder_inverted,
                "location": {
                    "front": round(c.position.x_m / INCH_M, 4),
                    "left": round(c.position.y_m / INCH_M, 4),
                },
            }),
        );
    }
    files.insert(
        "modules/physicalproperties.json".to_string(),
        json!({
            "conversionFactors": {
                "angle": { "gearRatio": round(dt.steer_ratio, 6) },
                "drive": { "gearRatio": round(dt.drive_ratio, 6), "diameter": round(dt.wheel_diameter_m / INCH_M, 4) },
            },
        }),
    );
    Ok(files)
}

/// The resolved profile as JSON.
#[must_use]
pub fn json(p: &Profile) -> Value {
    json!({ "schema_version": SCHEMA_VERSION, "profile": p })
}

fn java_ident(corner: &str) -> String {
    let mut out = String::new();
    let mut upper = true;
    for ch in corner.chars() {
        if ch.is_ascii_alphanumeric() {
            if upper {
                out.extend(ch.to_uppercase());
            } else {
                out.push(ch);
            }
            upper = false;
        } else {
            upper = true;
        }
    }
    if out.starts_with(|c: char| c.is_ascii_digit()) || out.is_empty() {
        out.insert_str(0, "Corner");
    }
    out
}

pub(crate) fn java_double(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    }
}

pub(crate) fn java_string(s: &str) -> String {
    let mut out = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A WPILib Java constants class. `origin` names the profile in the header comment.
#[allow(clippy::too_many_lines)] // a template, line by line
pub fn wpilib_java(
    p: &Profile,
    origin: &str,
    package: &str,
    class: &str,
) -> Result<String, ExportError> {
    let dt = &p.drivetrain;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "// Generated by `swerve profile export --format wpilib-java` from {origin}."
    );
    let _ = writeln!(
        s,
        "// Do not edit by hand: recalibrate or swap modules with `swerve`, then export again."
    );
    let _ = writeln!(s, "package {package};");
    s.push('\n');
    s.push_str("import edu.wpi.first.math.geometry.Translation2d;\n");
    s.push_str("import edu.wpi.first.math.kinematics.SwerveDriveKinematics;\n\n");
    let _ = writeln!(
        s,
        "/** Swerve constants for {}. Units: metres, seconds, radians; WPILib robot frame (+x forward, +y left). */",
        p.robot.name.replace("*/", "* /")
    );
    let _ = writeln!(s, "public final class {class} {{");
    let _ = writeln!(s, "  private {class}() {{}}\n");
    let _ = writeln!(
        s,
        "  public static final String kRobotName = {};",
        java_string(&p.robot.name)
    );
    let _ = writeln!(
        s,
        "  public static final double kWheelbaseMeters = {};",
        java_double(p.robot.wheelbase_m)
    );
    let _ = writeln!(
        s,
        "  public static final double kTrackWidthMeters = {};",
        java_double(p.robot.track_width_m)
    );
    let _ = writeln!(
        s,
        "  public static final double kMaxSpeedMetersPerSecond = {};",
        java_double(p.robot.max_speed_mps)
    );
    let _ = writeln!(s, "  /** Spin-motor rotations per module rotation. */");
    let _ = writeln!(
        s,
        "  public static final double kSteerRatio = {};",
        java_double(dt.steer_ratio)
    );
    let _ = writeln!(s, "  /** Drive-motor rotations per wheel rotation. */");
    let _ = writeln!(
        s,
        "  public static final double kDriveRatio = {};",
        java_double(dt.drive_ratio)
    );
    let _ = writeln!(
        s,
        "  public static final double kWheelDiameterMeters = {};",
        java_double(dt.wheel_diameter_m)
    );
    let _ = writeln!(
        s,
        "  public static final String kGyroType = {};",
        java_string(p.gyro.kind.name())
    );
    let gyro_id = p.gyro.kind.can_device().map_or(-1, |(_, id)| i32::from(id));
    let _ = writeln!(
        s,
        "  /** CAN ID of the gyro, or -1 when it is not on CAN. */"
    );
    let _ = writeln!(s, "  public static final int kGyroId = {gyro_id};");
    let _ = writeln!(
        s,
        "  public static final boolean kGyroInverted = {};\n",
        p.gyro.yaw_inverted
    );
    s.push_str("  /**\n");
    s.push_str("   * One corner: CAN IDs, the installed module's calibration, and its location.\n");
    s.push_str("   *\n");
    s.push_str("   * <p>encoderId is -1 when the absolute encoder is read through the spin SPARK. offsetRadians is\n");
    s.push_str("   * subtracted from the absolute encoder's reading to get the module angle (0 when the offset is\n");
    s.push_str("   * stored on the encoder itself).\n");
    s.push_str("   */\n");
    s.push_str("  public record Module(\n");
    s.push_str("      String corner,\n      String serial,\n      int driveId,\n      int spinId,\n      int encoderId,\n");
    s.push_str(
        "      double offsetRadians,\n      boolean spinInverted,\n      boolean driveInverted,\n",
    );
    s.push_str("      boolean encoderInverted,\n      Translation2d location) {}\n\n");
    let mut names = Vec::new();
    for c in &p.corners {
        let offset = exported_offset_rad(c)?;
        let ident = format!("k{}", java_ident(&c.name));
        let encoder_id = c.encoder.can_device().map_or(-1, |(_, id)| i32::from(id));
        let _ = writeln!(
            s,
            "  /** Corner {}: encoder {}, offset {}. */",
            c.name,
            c.encoder.name(),
            match c.calibration.offset_convention {
                super::model::OffsetConvention::Profile => "applied here",
                super::model::OffsetConvention::Device => "stored on the encoder",
            }
        );
        let _ = writeln!(
            s,
            "  public static final Module {ident} =\n      new Module(\n          /* corner */ {},\n          /* serial */ {},\n          /* driveId */ {},\n          /* spinId */ {},\n          /* encoderId */ {encoder_id},\n          /* offsetRadians */ {},\n          /* spinInverted */ {},\n          /* driveInverted */ {},\n          /* encoderInverted */ {},\n          /* location */ new Translation2d({}, {}));\n",
            java_string(&c.name),
            java_string(&c.module),
            c.drive_id,
            c.spin_id,
            java_double(round(offset, 9)),
            c.calibration.spin_inverted,
            c.calibration.drive_inverted,
            c.calibration.encoder_inverted,
            java_double(c.position.x_m),
            java_double(c.position.y_m),
        );
        names.push(ident);
    }
    let _ = writeln!(s, "  /** Every corner, in kinematics order. */");
    let _ = writeln!(
        s,
        "  public static final Module[] kModules = {{{}}};\n",
        names.join(", ")
    );
    let locations: Vec<String> = names.iter().map(|n| format!("{n}.location()")).collect();
    let _ = writeln!(
        s,
        "  public static final SwerveDriveKinematics kKinematics =\n      new SwerveDriveKinematics(\n          {});",
        locations.join(",\n          ")
    );
    s.push_str("}\n");
    Ok(s)
}
