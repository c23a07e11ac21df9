//! `swerve kinematics ik|fk`: inspect the swerve core's inverse and forward kinematics.
//!
//! Pure computation, nothing is sent anywhere. The robot is given by `--module X,Y` once per
//! module (metres, +x forward, +y left, in module order).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use serde::Serialize;

use super::EXIT_OK;
use crate::input::{self, limits};
use crate::swerve::{
    ChassisSpeeds, Rotation2d, SwerveKinematics, SwerveModuleState, Translation2d, desaturate,
};

/// Inspect swerve kinematics: module speeds and angles for a chassis command (`ik`), or the
/// chassis motion for module states (`fk`).
///
/// Frame: +x forward, +y left, counter-clockwise positive (WPILib's). Module angles are degrees
/// counter-clockwise from forward.
#[derive(Debug, Args)]
#[command(arg_required_else_help = true)]
pub struct KinematicsArgs {
    #[command(subcommand)]
    pub command: KinematicsCommand,
}

#[derive(Debug, Subcommand)]
pub enum KinematicsCommand {
    /// Inverse kinematics: each module's speed (m/s) and angle (deg) for a chassis command.
    #[command(after_help = IK_EXAMPLES)]
    Ik(IkArgs),
    /// Forward kinematics: chassis vx, vy (m/s) and omega (rad/s) for each module's speed and
    /// angle (least squares, about the robot centre).
    #[command(after_help = FK_EXAMPLES)]
    Fk(FkArgs),
}

const IK_EXAMPLES: &str = "Examples (the seed's 0.574 m x 0.577 m robot):
  swerve kinematics ik --vx 1 --vy 0.5 --omega 1 --max-speed-mps 3.6 \\
    --module 0.287,0.2885 --module 0.287,-0.2885 --module -0.287,0.2885 --module -0.287,-0.2885
  swerve kinematics ik --vx 1 --field --heading-deg 90 --json \\
    --module 0.287,0.2885 --module 0.287,-0.2885 --module -0.287,0.2885 --module -0.287,-0.2885";

const FK_EXAMPLES: &str = "Example:
  swerve kinematics fk --state 1@0 --state 1@0 --state 1@0 --state 1@0 \\
    --module 0.287,0.2885 --module 0.287,-0.2885 --module -0.287,0.2885 --module -0.287,-0.2885";

/// The robot and output options both subcommands share.
#[derive(Debug, Args)]
pub struct RobotArgs {
    /// A module position X,Y in metres from the robot centre (+x forward, +y left). Give it once
    /// per module, in module order.
    #[arg(long = "module", value_name = "X,Y", value_parser = parse_xy, allow_hyphen_values = true)]
    pub modules: Vec<Translation2d>,

    /// Take the robot from a profile instead: its corners (in the profile's order) give the
    /// module positions and names, and its `robot.max_speed_mps` is the default `--max-speed-mps`.
    #[arg(
        long,
        env = "SWERVE_PROFILE",
        value_name = "PATH",
        value_parser = super::common::profile_path,
        conflicts_with = "modules"
    )]
    pub profile: Option<PathBuf>,

    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct IkArgs {
    /// Forward speed, m/s.
    #[arg(long, value_name = "M_S", default_value_t = 0.0, value_parser = input::flag(&limits::KIN_SPEED_MPS), allow_negative_numbers = true)]
    pub vx: f64,

    /// Leftward speed, m/s.
    #[arg(long, value_name = "M_S", default_value_t = 0.0, value_parser = input::flag(&limits::KIN_SPEED_MPS), allow_negative_numbers = true)]
    pub vy: f64,

    /// Rotation rate, rad/s, counter-clockwise positive.
    #[arg(long, value_name = "RAD_S", default_value_t = 0.0, value_parser = input::flag(&limits::KIN_OMEGA_RADPS), allow_negative_numbers = true)]
    pub omega: f64,

    /// Treat --vx/--vy as field-relative (x away from the driver, y left); needs --heading-deg.
    #[arg(long, requires = "heading_deg")]
    pub field: bool,

    /// The robot's heading on the field, degrees counter-clockwise (with --field).
    #[arg(long, value_name = "D", requires = "field", value_parser = input::flag(&limits::KIN_ANGLE_DEG), allow_negative_numbers = true)]
    pub heading_deg: Option<f64>,

    /// Centre of rotation X,Y in metres (robot frame; default: the robot centre).
    #[arg(long, value_name = "X,Y", value_parser = parse_xy, allow_hyphen_values = true)]
    pub cor: Option<Translation2d>,

    /// Skew correction for a control loop of this period, seconds (WPILib `discretize`):
    /// applied to the robot-relative command before inverse kinematics, e.g. 0.02.
    #[arg(long, value_name = "DT_S", value_parser = input::flag(&limits::KIN_DT_S))]
    pub discretize: Option<f64>,

    /// Desaturate so no module exceeds this speed, m/s (WPILib's simple desaturation: every
    /// module scaled by the same factor). Without it the speeds are printed as computed.
    /// (`--max-speed` is its old spelling; `drive --max-speed` is a fraction of full speed.)
    #[arg(
        long = "max-speed-mps",
        alias = "max-speed",
        value_name = "M_S",
        value_parser = input::flag(&limits::KIN_MAX_SPEED_MPS)
    )]
    pub max_speed: Option<f64>,

    #[command(flatten)]
    pub robot: RobotArgs,
}

#[derive(Debug, Args)]
pub struct FkArgs {
    /// A module state SPEED@DEG (m/s at degrees CCW from forward), once per module in module
    /// order, e.g. --state 2.5@-45.
    #[arg(long = "state", value_name = "SPEED@DEG", value_parser = parse_state, allow_hyphen_values = true)]
    pub states: Vec<SwerveModuleState>,

    #[command(flatten)]
    pub robot: RobotArgs,
}

/// Runs `swerve kinematics`.
pub fn run(args: &KinematicsArgs) -> Result<u8> {
    let mut out = std::io::stdout().lock();
    let text = match &args.command {
        KinematicsCommand::Ik(a) => ik(a)?,
        KinematicsCommand::Fk(a) => fk(a)?,
    };
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .context("writing to standard output")?;
    Ok(EXIT_OK)
}

/// The robot the math runs on: module positions and names, and the profile's top speed.
struct RobotModel {
    kinematics: SwerveKinematics,
    names: Vec<String>,
    max_speed_mps: Option<f64>,
}

fn robot_for(robot: &RobotArgs) -> Result<RobotModel> {
    // The one profile rule, unless the robot is given as --module positions.
    let choice = if robot.modules.is_empty() {
        super::common::choose_profile(robot.profile.as_deref(), false).ok()
    } else {
        None
    };
    if let Some(path) = choice.as_ref().and_then(super::common::ProfileChoice::path) {
        super::common::announce_profile(choice.as_ref().expect("chosen"));
        // A bad profile is reported with every problem at file:line:col (profile::LoadError).
        let loaded = crate::profile::load(path).map_err(|e| super::common::load_error(path, &e))?;
        let p = loaded.profile;
        let positions: Vec<Translation2d> = p
            .corners
            .iter()
            .map(|c| Translation2d::new(c.position.x_m, c.position.y_m))
            .collect();
        let kinematics = SwerveKinematics::new(&positions)
            .with_context(|| format!("invalid module positions in {}", path.display()))?;
        return Ok(RobotModel {
            kinematics,
            names: p.corners.iter().map(|c| c.name.clone()).collect(),
            max_speed_mps: Some(p.robot.max_speed_mps),
        });
    }
    if robot.modules.is_empty() {
        bail!(
            "no robot given: no --profile and no ./swerve.toml here; pass --profile PATH, or \
             --module X,Y once per module (metres from the robot centre, +x forward, +y left, in \
             module order)"
        );
    }
    let kinematics = SwerveKinematics::new(&robot.modules).context("invalid --module positions")?;
    Ok(RobotModel {
        names: (1..=kinematics.len()).map(|i| format!("m{i}")).collect(),
        kinematics,
        max_speed_mps: None,
    })
}

#[derive(Serialize)]
struct ModuleOut {
    name: String,
    x: f64,
    y: f64,
    speed_mps: f64,
    angle_deg: f64,
}

#[derive(Serialize)]
struct SpeedsOut {
    vx_mps: f64,
    vy_mps: f64,
    omega_rad_s: f64,
}

impl From<ChassisSpeeds> for SpeedsOut {
    fn from(s: ChassisSpeeds) -> Self {
        Self {
            vx_mps: s.vx,
            vy_mps: s.vy,
            omega_rad_s: s.omega,
        }
    }
}

#[derive(Serialize)]
struct PointOut {
    x: f64,
    y: f64,
}

#[derive(Serialize)]
struct IkOut {
    schema: u32,
    command: &'static str,
    requested: SpeedsOut,
    field_relative: bool,
    heading_deg: Option<f64>,
    discretize_s: Option<f64>,
    robot_relative: SpeedsOut,
    center_of_rotation: PointOut,
    max_speed_mps: Option<f64>,
    desaturation_scale: f64,
    modules: Vec<ModuleOut>,
}

#[derive(Serialize)]
struct FkOut {
    schema: u32,
    command: &'static str,
    modules: Vec<ModuleOut>,
    chassis: SpeedsOut,
}

fn module_rows(model: &RobotModel, states: &[SwerveModuleState]) -> Vec<ModuleOut> {
    model
        .kinematics
        .modules()
        .iter()
        .zip(states)
        .zip(&model.names)
        .map(|((p, s), name)| ModuleOut {
            name: name.clone(),
            x: p.x,
            y: p.y,
            // `+ 0.0` turns −0.0 into 0.0, so tables never show "-0.000".
            speed_mps: s.speed_mps + 0.0,
            angle_deg: s.angle.degrees() + 0.0,
        })
        .collect()
}

fn table(rows: &[ModuleOut]) -> Result<String, std::fmt::Error> {
    let w = rows
        .iter()
        .map(|r| r.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(8);
    let mut s = format!(
        "{:<w$} {:>9} {:>9} {:>12} {:>12}\n",
        "module", "x (m)", "y (m)", "speed (m/s)", "angle (deg)"
    );
    for r in rows {
        writeln!(
            s,
            "{:<w$} {:>9.4} {:>9.4} {:>12.4} {:>12.3}",
            r.name, r.x, r.y, r.speed_mps, r.angle_deg
        )?;
    }
    Ok(s)
}

fn json(value: &impl Serialize) -> Result<String> {
    Ok(serde_json::to_string(value)? + "\n")
}

fn ik(a: &IkArgs) -> Result<String> {
    let mut model = robot_for(&a.robot)?;
    let max_speed = a.max_speed.or(model.max_speed_mps);
    let requested = ChassisSpeeds::new(a.vx, a.vy, a.omega);
    let undiscretized = match a.heading_deg {
        Some(h) if a.field => requested.from_field_relative(Rotation2d::from_degrees(h)),
        _ => requested,
    };
    let robot = a
        .discretize
        .map_or(undiscretized, |dt| undiscretized.discretize(dt));
    let cor = a.cor.unwrap_or(Translation2d::ZERO);
    let n = model.kinematics.len();
    let mut states = vec![SwerveModuleState::default(); n];
    model
        .kinematics
        .to_module_states_about(robot, cor, &mut states);
    let scale = max_speed.map_or(1.0, |m| desaturate(&mut states, m));
    let rows = module_rows(&model, &states);
    if a.robot.json {
        return json(&IkOut {
            schema: 1,
            command: "ik",
            requested: requested.into(),
            field_relative: a.field,
            heading_deg: a.heading_deg,
            discretize_s: a.discretize,
            robot_relative: robot.into(),
            center_of_rotation: PointOut { x: cor.x, y: cor.y },
            max_speed_mps: max_speed,
            desaturation_scale: scale,
            modules: rows,
        });
    }
    let mut s = format!(
        "Inverse kinematics, {} modules: vx {} m/s, vy {} m/s, omega {} rad/s",
        n, a.vx, a.vy, a.omega
    );
    if let Some(h) = a.heading_deg {
        write!(
            s,
            " (field-relative at heading {h}°: robot vx {:.4} m/s, vy {:.4} m/s)",
            undiscretized.vx, undiscretized.vy
        )?;
    }
    if let Some(dt) = a.discretize {
        write!(
            s,
            ", discretized for {dt} s: vx {:.4} m/s, vy {:.4} m/s, omega {:.4} rad/s",
            robot.vx, robot.vy, robot.omega
        )?;
    }
    if a.cor.is_some() {
        write!(s, ", about ({}, {}) m", cor.x, cor.y)?;
    }
    s.push('\n');
    s += &table(&rows)?;
    match max_speed {
        Some(m) if scale < 1.0 => {
            writeln!(
                s,
                "Desaturated to {m} m/s: every speed scaled by {scale:.6}."
            )?;
        }
        Some(m) => writeln!(s, "Within the max speed {m} m/s: not scaled.")?,
        None => s += "Not desaturated (no --max-speed-mps given).\n",
    }
    Ok(s)
}

fn fk(a: &FkArgs) -> Result<String> {
    let model = robot_for(&a.robot)?;
    let kin = &model.kinematics;
    if a.states.len() != kin.len() {
        bail!(
            "got {} --state value(s) for {} --module position(s): give one SPEED@DEG per module, \
             in module order",
            a.states.len(),
            kin.len()
        );
    }
    let chassis = kin.to_chassis_speeds(&a.states);
    let rows = module_rows(&model, &a.states);
    if a.robot.json {
        return json(&FkOut {
            schema: 1,
            command: "fk",
            modules: rows,
            chassis: chassis.into(),
        });
    }
    let mut s = format!("Forward kinematics, {} modules:\n", kin.len());
    s += &table(&rows)?;
    writeln!(
        s,
        "Chassis: vx {:.6} m/s, vy {:.6} m/s, omega {:.6} rad/s ({:.3} deg/s)",
        chassis.vx,
        chassis.vy,
        chassis.omega,
        chassis.omega.to_degrees()
    )?;
    Ok(s)
}

fn parse_xy(s: &str) -> Result<Translation2d, String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}` is not X,Y (two numbers in metres separated by a comma)"))?;
    let l = &limits::KIN_POSITION_M;
    let x = l.parse(x).map_err(|e| format!("X in `{s}`: {e}"))?;
    let y = l.parse(y).map_err(|e| format!("Y in `{s}`: {e}"))?;
    Ok(Translation2d::new(x, y))
}

fn parse_state(s: &str) -> Result<SwerveModuleState, String> {
    let (v, d) = s
        .split_once('@')
        .ok_or_else(|| format!("`{s}` is not SPEED@DEG (for example 2.5@-45)"))?;
    let v = limits::KIN_SPEED_MPS
        .parse(v)
        .map_err(|e| format!("SPEED in `{s}`: {e}"))?;
    let d = limits::KIN_ANGLE_DEG
        .parse(d)
        .map_err(|e| format!("DEG in `{s}`: {e}"))?;
    Ok(SwerveModuleState::from_degrees(v, d))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsers_reject_bad_input() {
        assert!(parse_xy("0.3,-0.3").is_ok());
        assert!(parse_xy("0.3").unwrap_err().contains("X,Y"));
        assert!(parse_xy("a,1").unwrap_err().contains("X in `a,1`"));
        assert!(parse_xy("1,nan").unwrap_err().contains("finite"));
        assert!(parse_xy("1,1e300").unwrap_err().contains("[-10, 10] m"));
        assert!(parse_state("2@x").unwrap_err().contains("DEG"));
        assert!(limits::KIN_DT_S.parse("0").is_err());
    }
}
