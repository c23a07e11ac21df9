//! `swerve identify`: blink a device's LED.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use anyhow::Result;
use clap::Args;

use super::common::{BusArgs, Session, print_json, status};
use crate::bringup::align;

/// Blink a device's LED: a corner's motor or encoder, or a CAN ID.
///
/// Blink a device so you can find it: a corner's motor (`front_left.spin`, `back_right.drive`),
/// its encoder (`front_left.encoder`, Redux Canandmag), the `gyro` (Canandgyro), or a raw SPARK
/// CAN ID (`8`). Nothing moves.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  swerve identify front_left.spin --profile robot.toml\n  swerve identify 8 -i can0 --profile robot.toml"
)]
pub struct IdentifyArgs {
    /// CORNER.drive, CORNER.spin, CORNER.encoder, gyro, or a CAN ID (0–62).
    pub target: String,

    #[command(flatten)]
    pub bus: BusArgs,
}

pub fn run(args: &IdentifyArgs) -> Result<u8> {
    let mut s = Session::open_moving(&args.bus, "identify")?;
    let mut progress = s.progress();
    let r = s.with_rig(|rig| align::identify(rig, &args.target, &mut progress))?;
    if s.output.is_json() {
        print_json(&r)?;
    } else {
        println!(
            "{} {} ({}): identify sent{}",
            r.device,
            r.id,
            r.role.as_deref().unwrap_or("not in the profile"),
            if r.heard {
                "; its LED blinks for a few seconds"
            } else {
                "; but nothing was heard from that ID: is it on the bus?"
            }
        );
    }
    Ok(status(r.heard))
}
