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
#[command(after_help = after_help())]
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

    /// Every wheel faces forward now: compare each measured offset with the profile's (the
    /// offsets rows are skipped otherwise). The same as aligned = true under [offsets] in a plan.
    #[arg(long)]
    pub aligned: bool,
}

/// The heading that introduces the plan example in `--help` (a test finds the example by it).
pub const PLAN_HEADING: &str =
    "A plan (--plan FILE, TOML) selects checks and settings; every key is optional:";

fn after_help() -> String {
    let example: String = check::PLAN_EXAMPLE
        .lines()
        .map(|l| {
            if l.is_empty() {
                "\n".to_string()
            } else {
                format!("  {l}\n")
            }
        })
        .collect();
    format!(
        "Examples:\n  swerve check --profile robot.toml --arm --junit check.xml\n  swerve check --sim --arm --json\n  swerve check --sim --arm --aligned --scenario tests/scenarios/healthy.toml\n\n{PLAN_HEADING}\n\n{example}"
    )
}

pub fn run(args: &CheckArgs) -> Result<u8> {
    let mut plan = match &args.plan {
        Some(p) => Plan::load(p).map_err(|e| anyhow::anyhow!("{e}"))?,
        None => Plan::default(),
    };
    plan.offsets.aligned |= args.aligned;
    let mut s = Session::open_moving(&args.bus, "check")?;
    if plan.offsets.aligned && s.sim.is_some() {
        eprintln!("simulated: every wheel is turned to face forward by hand first (--aligned)");
        s.sim_align_by_hand();
    }
    let mut progress = s.progress();
    let opts = CheckOptions {
        plan,
        arm: args.arm,
        no_configure: args.no_configure,
    };
    let report = s.with_rig(|rig| check::check(rig, &opts, &mut progress))?;
    if let Some(path) = &args.junit {
        let xml = report.junit(&s.profile.robot.name);
        // The profile's atomic writer: a regular file or a missing path only (a device node,
        // FIFO or directory is refused and left alone), no half-written report.
        crate::profile::edit::replace_file(path, xml.as_bytes(), None, false, None)
            .with_context(|| format!("--junit {}", path.display()))?;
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
