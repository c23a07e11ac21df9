//! `swerve align`: every wheel to 0°.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use crate::input::{self, limits};
use anyhow::{Result, bail};
use clap::Args;

use super::common::{BusArgs, CornerArgs, Session, print_json, status};
use crate::bringup::align::{self, AlignOptions};

/// Bring every wheel to 0° to confirm the offsets by eye (moves: needs --arm).
///
/// The enable ritual: bring every wheel to 0° (facing forward) so a person can confirm the
/// offsets at a glance. The motor controllers are configured from the profile first (as swerve
/// configure does, not persisted) unless --no-configure. THE WHEELS TURN: stand clear and pass
/// --arm.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  swerve align --profile robot.toml --arm\n  swerve align --corner front_left,back_right --profile robot.toml --arm"
)]
pub struct AlignArgs {
    #[command(flatten)]
    pub corners: CornerArgs,

    #[command(flatten)]
    pub bus: BusArgs,

    /// Aligned when within this many degrees of 0.
    #[arg(long, value_name = "DEG", default_value_t = 2.0, value_parser = input::flag(&limits::ALIGN_TOLERANCE_DEG))]
    pub tolerance: f64,

    /// Seconds to hold the wheels at 0 before letting go.
    #[arg(long, value_name = "SECS", default_value_t = 0.5, value_parser = input::flag(&limits::ALIGN_HOLD_S))]
    pub hold: f64,

    /// Allow the wheels to move.
    #[arg(long)]
    pub arm: bool,
    /// Don't configure the motor controllers first: for a team whose robot code manages their
    /// configuration. The robot then moves on whatever the controllers hold (see swerve
    /// configure --dry-run), and the report says so.
    #[arg(long)]
    pub no_configure: bool,
}

pub fn run(args: &AlignArgs) -> Result<u8> {
    if !args.arm {
        bail!("align turns the wheels: stand clear and pass --arm");
    }
    let mut s = Session::open_moving(&args.bus, "align")?;
    let mut progress = s.progress();
    let hold = limits::ALIGN_HOLD_S
        .duration(args.hold)
        .map_err(|e| anyhow::anyhow!("--hold: {e}"))?;
    let opts = AlignOptions {
        corners: args.corners.corners(),
        tolerance_deg: args.tolerance,
        hold,
        timeout: hold + std::time::Duration::from_secs(3),
        arm: true,
        no_configure: args.no_configure,
    };
    let report = s.with_rig(|rig| align::align(rig, &opts, &mut progress))?;
    if s.output.is_json() {
        print_json(&report)?;
    } else {
        for c in &report.corners {
            println!(
                "{:<12} {:<10} {:>7.1}° -> {:>6.2}°  {}",
                c.corner,
                c.module,
                c.start_deg,
                c.final_deg,
                if c.aligned { "aligned" } else { "NOT ALIGNED" }
            );
        }
        if report.ok() {
            println!("every wheel faces forward: check that each points straight ahead");
        }
    }
    Ok(status(report.ok()))
}
