//! `swerve check`: the headless bring-up for CI.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use super::common::{BusArgs, Session, print_json, status};
use crate::bringup::check::{self, CheckOptions, CheckStatus, Plan};

/// Headless bring-up for CI: probe, offsets, steps, drive direction, module order, gyro.
///
/// Run the whole bring-up headless and report pass / fail / skip per check: probe, offsets
/// against the profile, step tests, drive direction, module order and gyro sign. The motion
/// checks run only with --arm (otherwise they are skipped); armed, the motor controllers are
/// configured from the profile and verified first (the `configure` check; --no-configure
/// skips it). The gyro checks read the profile's gyro (navX on USB, Pigeon 2, Canandgyro) as
/// drive does; a calibrating or silent gyro is waited for (up to 20 s, robot still), and one
/// that still cannot be read fails gyro_sign with the reason. Exit 0: nothing failed; 1: a
/// check failed; 2: could not run.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  swerve check --profile robot.toml --arm --junit check.xml\n  swerve check --sim --arm --json\n\nA plan (TOML) selects checks and settings:\n  checks = [\"probe\", \"offsets\", \"step\", \"drive_direction\", \"module_order\", \"gyro_sign\"]\n  [probe]   listen_s = 2.5\n  [offsets] samples = 20, aligned = false, tolerance_deg = 2.0\n  [step]    sequence_deg = [0, 90, -90, 179, -179, 0]\n  [drive]   duty = 0.1, time_s = 0.6"
)]
pub struct CheckArgs {
    #[command(flatten)]
    pub bus: BusArgs,

    /// A check plan (TOML).
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,

    /// Also write the results as JUnit XML to FILE.
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,

    /// Allow the motion checks to move the wheels.
    #[arg(long)]
    pub arm: bool,
    /// Don't configure the motor controllers first: for a team whose robot code manages their
    /// configuration. The robot then moves on whatever the controllers hold (see swerve
    /// configure --dry-run), and the report says so.
    #[arg(long)]
    pub no_configure: bool,
}

pub fn run(args: &CheckArgs) -> Result<u8> {
    let plan = match &args.plan {
        Some(p) => Plan::load(p).map_err(|e| anyhow::anyhow!("{e}"))?,
        None => Plan::default(),
    };
    let mut s = Session::open(&args.bus)?;
    let mut progress = s.progress();
    let opts = CheckOptions {
        plan,
        arm: args.arm,
        no_configure: args.no_configure,
    };
    let report = s.with_rig(|rig| check::check(rig, &opts, &mut progress))?;
    if let Some(path) = &args.junit {
        let xml = report.junit(&s.profile.robot.name);
        let tmp = path.with_extension("xml.tmp");
        std::fs::write(&tmp, xml)
            .and_then(|()| std::fs::rename(&tmp, path))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if s.output.is_json() {
        print_json(&report)?;
    } else {
        for c in &report.checks {
            let tag = match c.status {
                CheckStatus::Pass => "PASS",
                CheckStatus::Fail => "FAIL",
                CheckStatus::Skip => "skip",
            };
            println!("{tag}  {:<28} {}", c.name, c.detail);
        }
        let n = |st| report.checks.iter().filter(|c| c.status == st).count();
        println!(
            "{} passed, {} failed, {} skipped",
            n(CheckStatus::Pass),
            n(CheckStatus::Fail),
            n(CheckStatus::Skip)
        );
    }
    Ok(status(report.ok()))
}
