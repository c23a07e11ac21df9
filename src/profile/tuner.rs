//! `profile export --format tuner-constants`: the Java `TunerConstants` class CTRE's 2026 Tuner X
//! Swerve Project Generator writes (TALONFX.md §4: CTRE's `Phoenix6-Examples`,
//! `SwerveWithPathPlanner/.../generated/TunerConstants.java`), filled from the profile, so a team
//! that brought its robot up with `swerve` can drop the file into a CTRE swerve project.
//!
//! The fields are the generator's; the values are the profile's, translated as the tool applies
//! them itself ([`super::talonfx`]): steer gains in volts per azimuth rotation (CTRE's steer loop
//! runs on the CANcoder, `RotorToSensorRatio` = the steer ratio), drive gains in volts per rotor
//! rotation per second (CTRE's drive loop runs on the rotor, ratios 1); the stator limits (the
//! drive's is `kSlipCurrent`) and supply limits in the initial configs; each module's encoder
//! offset as CTRE's `MagnetOffset`, −(the raw reading with the wheel forward); the steer and
//! encoder inverts per module, the drive inverts per side when every module of a side agrees
//! (else per module). What the profile does not hold is said in a comment beside the field
//! (`kCoupleRatio`; the simulation-only inertias and friction voltages are the generator's own).
//!
//! Refused (never guessed): a robot that is not four Talon FX corners with CANcoders and a
//! Pigeon 2 (CTRE's swerve API needs all three), and an uncalibrated module.

use std::fmt::Write as _;

use super::export::{ExportError, java_double, java_string, round};
use super::model::{Encoder, GyroKind, MotorController, Profile, SpinFeedback, USUAL_CORNERS};
use super::talonfx::{NOMINAL_V, drive_config};

const INCH_M: f64 = 0.0254;

/// CTRE's module names, in the generator's order, for the profile's usual corners.
const MODULES: [(&str, &str); 4] = [
    ("front_left", "FrontLeft"),
    ("front_right", "FrontRight"),
    ("back_left", "BackLeft"),
    ("back_right", "BackRight"),
];

fn refuse(why: String) -> ExportError {
    ExportError::TunerConstants(why)
}

fn num(v: f64) -> String {
    java_double(round(v, 9))
}

/// The `TunerConstants` Java class for `p`; `origin` names the profile in the header.
///
/// # Errors
/// [`ExportError::TunerConstants`] for a robot CTRE's swerve API cannot run, and
/// [`ExportError::Uncalibrated`] for a module without an offset.
///
/// # Panics
/// Never: the four corners it looks up are checked to exist first.
#[allow(clippy::too_many_lines)] // a template, line by line
pub fn tuner_constants(
    p: &Profile,
    origin: &str,
    package: &str,
    class: &str,
) -> Result<String, ExportError> {
    let dt = &p.drivetrain;
    for (role, c) in [("drive", dt.drive_controller), ("spin", dt.spin_controller)] {
        if c != MotorController::TalonFx {
            return Err(refuse(format!(
                "CTRE's swerve API drives Talon FX motors; this profile's {role} controller is {}",
                c.name()
            )));
        }
    }
    let GyroKind::Pigeon2 { id: pigeon } = p.gyro.kind else {
        return Err(refuse(format!(
            "CTRE's swerve API reads a Pigeon 2; this profile's gyro is {}",
            p.gyro.kind.name()
        )));
    };
    let names: Vec<&str> = p.corners.iter().map(|c| c.name.as_str()).collect();
    if names != USUAL_CORNERS {
        return Err(refuse(format!(
            "TunerConstants has four modules (front_left, front_right, back_left, back_right); \
             this profile's corners are {}",
            names.join(", ")
        )));
    }
    let mut corners = Vec::new();
    for (name, ctre) in MODULES {
        let c = p
            .corner(name)
            .expect("the four usual corners, checked above");
        let Encoder::Cancoder { id: encoder } = c.encoder else {
            return Err(refuse(format!(
                "CTRE's swerve API reads a CANcoder at each module; corner `{name}` has a {} encoder",
                c.encoder.name()
            )));
        };
        let Some(raw) = c.calibration.offset_rotations() else {
            return Err(ExportError::Uncalibrated {
                corner: c.name.clone(),
                module: c.module.clone(),
            });
        };
        corners.push((c, ctre, encoder, raw));
    }
    let vref = |m: &super::model::MotorSettings| {
        if m.voltage_compensation_v > 0.0 {
            m.voltage_compensation_v
        } else {
            NOMINAL_V
        }
    };
    // Steer gains act on azimuth rotations: one is `steer_ratio` motor rotations.
    let sv = vref(&p.spin) * dt.steer_ratio;
    let drive = drive_config(p, corners[0].0);
    let feedback = match dt.spin_feedback {
        SpinFeedback::FusedCancoder => "FusedCANcoder",
        SpinFeedback::RemoteCancoder | SpinFeedback::Rotor => "RemoteCANcoder",
    };
    let free_mps = dt.drive_motor.free_speed_rpm() / 60.0 * dt.metres_per_drive_rotation();
    let side = |left: bool| {
        let v: Vec<bool> = corners
            .iter()
            .filter(|(c, ..)| (c.position.y_m > 0.0) == left)
            .map(|(c, ..)| c.calibration.drive_inverted)
            .collect();
        (!v.is_empty() && v.iter().all(|&x| x == v[0])).then(|| v[0])
    };
    let (left, right) = (side(true), side(false));

    let mut s = String::new();
    let _ = writeln!(
        s,
        "// Generated by `swerve profile export --format tuner-constants` from {origin},"
    );
    s.push_str(
        "// in the layout of CTRE's 2026 Tuner X Swerve Project Generator (TunerConstants.java).\n",
    );
    s.push_str(
        "// Do not edit by hand: recalibrate or swap modules with `swerve`, then export again.\n",
    );
    let _ = writeln!(s, "package {package};\n");
    s.push_str("import static edu.wpi.first.units.Units.*;\n\n");
    s.push_str("import com.ctre.phoenix6.CANBus;\n");
    s.push_str("import com.ctre.phoenix6.configs.*;\n");
    s.push_str("import com.ctre.phoenix6.signals.*;\n");
    s.push_str("import com.ctre.phoenix6.swerve.*;\n");
    s.push_str("import com.ctre.phoenix6.swerve.SwerveModuleConstants.*;\n");
    s.push_str("import edu.wpi.first.units.measure.*;\n\n");
    s.push_str("/**\n");
    let _ = writeln!(
        s,
        " * {} — swerve constants for CTRE's swerve API.",
        p.robot.name.replace("*/", "* /")
    );
    s.push_str(" *\n");
    s.push_str(" * <p>Pass {@link #DrivetrainConstants} and the four modules to your drivetrain (the generator's\n");
    s.push_str(" * CommandSwerveDrivetrain).\n");
    s.push_str(" */\n");
    let _ = writeln!(s, "public class {class} {{");
    s.push_str("  // Steer: volts per azimuth rotation (the loop runs on the CANcoder); from the profile's [spin].\n");
    let _ = writeln!(
        s,
        "  private static final Slot0Configs steerGains =\n      new Slot0Configs()\n          .withKP({})\n          .withKI({})\n          .withKD({})\n          .withKS(0.0)\n          .withKV(0.0)\n          .withKA(0.0)\n          .withStaticFeedforwardSign(StaticFeedforwardSignValue.UseClosedLoopSign);",
        num(p.spin.kp * sv),
        num(p.spin.ki * sv),
        num(p.spin.kd * sv)
    );
    s.push_str("  // Drive: volts per rotor rotation per second (the loop runs on the rotor); from [drive].\n");
    let _ = writeln!(
        s,
        "  private static final Slot0Configs driveGains =\n      new Slot0Configs()\n          .withKP({})\n          .withKI({})\n          .withKD({})\n          .withKS(0.0)\n          .withKV({})\n          .withKA(0.0);\n",
        num(drive.slot0.kp),
        num(drive.slot0.ki),
        num(drive.slot0.kd),
        num(drive.slot0.kv)
    );
    s.push_str("  // Voltage output (TorqueCurrentFOC needs Phoenix Pro).\n");
    s.push_str("  private static final ClosedLoopOutputType kSteerClosedLoopOutput = ClosedLoopOutputType.Voltage;\n");
    s.push_str("  private static final ClosedLoopOutputType kDriveClosedLoopOutput = ClosedLoopOutputType.Voltage;\n\n");
    s.push_str("  private static final DriveMotorArrangement kDriveMotorType =\n      DriveMotorArrangement.TalonFX_Integrated;\n");
    s.push_str("  private static final SteerMotorArrangement kSteerMotorType =\n      SteerMotorArrangement.TalonFX_Integrated;\n\n");
    let _ = writeln!(
        s,
        "  // drivetrain.spin_feedback = \"{}\"; when not Pro-licensed, Fused* falls back to Remote*.",
        dt.spin_feedback.name()
    );
    let _ = writeln!(
        s,
        "  private static final SteerFeedbackType kSteerFeedbackType = SteerFeedbackType.{feedback};\n"
    );
    s.push_str("  // The drive stator limit: [drive] current_limit_a.\n");
    let _ = writeln!(
        s,
        "  private static final Current kSlipCurrent = Amps.of({});\n",
        num(f64::from(p.drive.current_limit_a))
    );
    let limits = |m: &super::model::MotorSettings, stator: bool| {
        let mut t = String::from(
            "new TalonFXConfiguration()\n          .withCurrentLimits(\n              new CurrentLimitsConfigs()",
        );
        if stator {
            let _ = write!(
                t,
                "\n                  .withStatorCurrentLimit(Amps.of({}))\n                  .withStatorCurrentLimitEnable(true)",
                num(f64::from(m.current_limit_a))
            );
        }
        if let Some(a) = m.supply_current_limit_a {
            let _ = write!(
                t,
                "\n                  .withSupplyCurrentLimit(Amps.of({}))\n                  .withSupplyCurrentLimitEnable(true)",
                num(f64::from(a))
            );
        }
        t.push(')');
        t
    };
    s.push_str("  // [drive] supply limit (CTRE's swerve API sets the drive stator limit from kSlipCurrent).\n");
    let _ = writeln!(
        s,
        "  private static final TalonFXConfiguration driveInitialConfigs =\n      {};",
        limits(&p.drive, false)
    );
    s.push_str("  // [spin] stator and supply limits.\n");
    let _ = writeln!(
        s,
        "  private static final TalonFXConfiguration steerInitialConfigs =\n      {};",
        limits(&p.spin, true)
    );
    s.push_str("  private static final CANcoderConfiguration encoderInitialConfigs = new CANcoderConfiguration();\n");
    s.push_str("  // Pigeon 2 configs; null skips applying them.\n");
    s.push_str("  private static final Pigeon2Configuration pigeonConfigs = null;\n\n");
    s.push_str("  // bus.interface: every swerve device must share this CAN bus.\n");
    let _ = writeln!(
        s,
        "  public static final CANBus kCANBus = new CANBus({}, \"./logs/example.hoot\");\n",
        java_string(&p.bus.interface)
    );
    let _ = writeln!(
        s,
        "  // Theoretical: the {}'s free speed ({} rpm) through the drive ratio; measure yours.",
        dt.drive_motor.name(),
        dt.drive_motor.free_speed_rpm()
    );
    let _ = writeln!(
        s,
        "  public static final LinearVelocity kSpeedAt12Volts = MetersPerSecond.of({});\n",
        num(free_mps)
    );
    s.push_str("  // Not in the profile: drive-motor turns per azimuth turn (SDS MK4/MK4i: 50/14); set it.\n");
    s.push_str("  private static final double kCoupleRatio = 0.0;\n\n");
    let _ = writeln!(
        s,
        "  private static final double kDriveGearRatio = {};",
        num(dt.drive_ratio)
    );
    let _ = writeln!(
        s,
        "  private static final double kSteerGearRatio = {};",
        num(dt.steer_ratio)
    );
    let _ = writeln!(
        s,
        "  private static final Distance kWheelRadius = Inches.of({});\n",
        num(dt.wheel_radius_m() / INCH_M)
    );
    if let Some(l) = left {
        let _ = writeln!(s, "  private static final boolean kInvertLeftSide = {l};");
    }
    if let Some(r) = right {
        let _ = writeln!(s, "  private static final boolean kInvertRightSide = {r};");
    }
    let _ = writeln!(s, "\n  private static final int kPigeonId = {pigeon};\n");
    s.push_str("  // Simulation only: the generator's values.\n");
    s.push_str(
        "  private static final MomentOfInertia kSteerInertia = KilogramSquareMeters.of(0.01);\n",
    );
    s.push_str(
        "  private static final MomentOfInertia kDriveInertia = KilogramSquareMeters.of(0.035);\n",
    );
    s.push_str("  private static final Voltage kSteerFrictionVoltage = Volts.of(0.2);\n");
    s.push_str("  private static final Voltage kDriveFrictionVoltage = Volts.of(0.2);\n\n");
    s.push_str("  public static final SwerveDrivetrainConstants DrivetrainConstants =\n      new SwerveDrivetrainConstants()\n          .withCANBusName(kCANBus.getName())\n          .withPigeon2Id(kPigeonId)\n          .withPigeon2Configs(pigeonConfigs);\n\n");
    let generic = "TalonFXConfiguration, TalonFXConfiguration, CANcoderConfiguration";
    let _ = writeln!(
        s,
        "  private static final SwerveModuleConstantsFactory<{generic}>\n      ConstantCreator =\n          new SwerveModuleConstantsFactory<{generic}>()\n              .withDriveMotorGearRatio(kDriveGearRatio)\n              .withSteerMotorGearRatio(kSteerGearRatio)\n              .withCouplingGearRatio(kCoupleRatio)\n              .withWheelRadius(kWheelRadius)\n              .withSteerMotorGains(steerGains)\n              .withDriveMotorGains(driveGains)\n              .withSteerMotorClosedLoopOutput(kSteerClosedLoopOutput)\n              .withDriveMotorClosedLoopOutput(kDriveClosedLoopOutput)\n              .withSlipCurrent(kSlipCurrent)\n              .withSpeedAt12Volts(kSpeedAt12Volts)\n              .withDriveMotorType(kDriveMotorType)\n              .withSteerMotorType(kSteerMotorType)\n              .withFeedbackSource(kSteerFeedbackType)\n              .withDriveMotorInitialConfigs(driveInitialConfigs)\n              .withSteerMotorInitialConfigs(steerInitialConfigs)\n              .withEncoderInitialConfigs(encoderInitialConfigs)\n              .withSteerInertia(kSteerInertia)\n              .withDriveInertia(kDriveInertia)\n              .withSteerFrictionVoltage(kSteerFrictionVoltage)\n              .withDriveFrictionVoltage(kDriveFrictionVoltage);\n"
    );
    for (c, m, encoder, raw) in &corners {
        let is_left = c.position.y_m > 0.0;
        let drive_inv = match (is_left, left, right) {
            (true, Some(_), _) => "kInvertLeftSide".to_string(),
            (false, _, Some(_)) => "kInvertRightSide".to_string(),
            _ => c.calibration.drive_inverted.to_string(),
        };
        let _ = writeln!(s, "  // {}: module {}", c.name, java_string(&c.module));
        let _ = writeln!(
            s,
            "  private static final int k{m}DriveMotorId = {};",
            c.drive_id
        );
        let _ = writeln!(
            s,
            "  private static final int k{m}SteerMotorId = {};",
            c.spin_id
        );
        let _ = writeln!(s, "  private static final int k{m}EncoderId = {encoder};");
        let _ = writeln!(
            s,
            "  // CTRE's MagnetOffset: minus the raw reading with the wheel forward ({} rotations).",
            num(*raw)
        );
        let _ = writeln!(
            s,
            "  private static final Angle k{m}EncoderOffset = Rotations.of({});",
            num(-raw)
        );
        let _ = writeln!(
            s,
            "  private static final boolean k{m}SteerMotorInverted = {};",
            c.calibration.spin_inverted
        );
        let _ = writeln!(
            s,
            "  private static final boolean k{m}EncoderInverted = {};",
            c.calibration.encoder_inverted
        );
        let _ = writeln!(
            s,
            "  private static final Distance k{m}XPos = Inches.of({});",
            num(c.position.x_m / INCH_M)
        );
        let _ = writeln!(
            s,
            "  private static final Distance k{m}YPos = Inches.of({});\n",
            num(c.position.y_m / INCH_M)
        );
        let _ = writeln!(
            s,
            "  public static final SwerveModuleConstants<{generic}> {m} =\n      ConstantCreator.createModuleConstants(\n          k{m}SteerMotorId,\n          k{m}DriveMotorId,\n          k{m}EncoderId,\n          k{m}EncoderOffset,\n          k{m}XPos,\n          k{m}YPos,\n          {drive_inv},\n          k{m}SteerMotorInverted,\n          k{m}EncoderInverted);\n"
        );
    }
    s.push_str("}\n");
    Ok(s)
}
